"""coop.Sweep from Python: one run per call, rows joined into results.csv; the Dask example on a
local cluster of two worker processes gives `coop sweep`'s results.csv (apart from wall_time_s)."""

import csv
import subprocess
import sys

import pytest

import coop
from conftest import REPO

SWEEP = """scenario = "{scenario}"
[set]
"simulation.duration" = 0.3
[grid]
controller = ["ctc", "pd_g"]
[random]
samples = 2
seed = 11
"mismatch.object_mass_scale" = {{ uniform = [0.8, 1.2] }}
"""


@pytest.fixture
def sweep_file(tmp_path):
    p = tmp_path / "sweep.toml"
    p.write_text(SWEEP.format(scenario=REPO / "examples" / "dual_two_link" / "ctc.toml"))
    return p


def table(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    k = rows[0].index("wall_time_s")
    return [r[:k] + r[k + 1 :] for r in rows]


def test_rows_from_python_equal_coop_sweep(sweep_file, tmp_path, coop_bin):
    subprocess.run([coop_bin, "sweep", str(sweep_file), "--out", str(tmp_path / "cli"), "--quiet"], check=True)
    sw = coop.Sweep.load(sweep_file)
    assert sw.run_ids == ["g0-s0", "g0-s1", "g1-s0", "g1-s1"]
    rows = [sw.run(r, tmp_path / "py" / "runs" / r) for r in reversed(sw.run_ids)]
    sw.write_results(tmp_path / "py" / "results.csv", rows)
    assert table(tmp_path / "py" / "results.csv") == table(tmp_path / "cli" / "results.csv")
    assert (tmp_path / "py" / "runs" / "g1-s1" / "summary.json").exists()
    with pytest.raises(KeyError, match="no run `g9`"):
        sw.run("g9", tmp_path / "x")
    with pytest.raises(KeyError, match="no row for run `g0-s0`"):
        sw.write_results(tmp_path / "partial.csv", rows[:3])


def test_bad_sweep_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(SWEEP.format(scenario=REPO / "examples" / "dual_two_link" / "ctc.toml").replace("duration", "duraton"))
    with pytest.raises(coop.ScenarioError, match="duraton"):
        coop.Sweep.load(p)
    with pytest.raises(coop.FileError):
        coop.Sweep.load(tmp_path / "missing.toml")


def test_dask_example_on_a_local_two_worker_cluster(sweep_file, tmp_path, coop_bin):
    subprocess.run([coop_bin, "sweep", str(sweep_file), "--out", str(tmp_path / "cli"), "--quiet"], check=True)
    out = subprocess.run(
        [sys.executable, str(REPO / "examples" / "python" / "sweep_dask.py"), str(sweep_file),
         "--out", str(tmp_path / "dask"), "--workers", "2"],
        capture_output=True, text=True, timeout=600,
    )
    assert out.returncode == 0, out.stderr
    assert "4 runs (0 not ok)" in out.stdout, out.stdout
    assert table(tmp_path / "dask" / "results.csv") == table(tmp_path / "cli" / "results.csv")
