"""examples/friction_grasp/monte_carlo.py on a small sample: one draw per payload (7 runs per
variant, the sweep's sample 0), the table's claims checked on it (the full 210-run table is in
examples/friction_grasp/README.md, printed by the same script without --samples)."""

import json
import subprocess
import sys

from conftest import REPO


def test_the_monte_carlo_script_runs_and_its_claims_hold_on_a_sample(coop_bin, tmp_path):
    out = tmp_path / "mc"
    run = subprocess.run(
        [sys.executable, str(REPO / "examples" / "friction_grasp" / "monte_carlo.py"), "--out", str(out),
         "--samples", "1", "--jobs", "2", "--coop", coop_bin, "--json", str(tmp_path / "mc.json")],
        cwd=tmp_path, capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    assert (out / "monte_carlo.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    result = json.loads((tmp_path / "mc.json").read_text())
    rows = {r["variant"]: r for r in result["table"]}
    assert set(rows) == {"qp_fmin3", "pinv_qp_fmin3", "qp_scale06", "pinv_qp_scale06", "qp_bound04", "pinv_qp_bound04"}
    assert all(r["runs"] == 7 for r in rows.values()), rows
    for qp in ("qp_fmin3", "qp_scale06", "qp_bound04"):
        pinv = rows[f"pinv_{qp}"]
        # The pseudo-inverse gets the QP's mean squeeze, and its plant's contacts press with it.
        assert f"squeeze = {round(rows[qp]['squeeze'], 3):.3f} N" in pinv["label"], pinv["label"]
        assert abs(pinv["squeeze"] / rows[qp]["squeeze"] - 1.0) < 0.05, (qp, pinv["squeeze"], rows[qp]["squeeze"])
    # The cones robust to the sweep's disturbance bound (0.4 N): no slip or drop in this sample,
    # where the pseudo-inverse with the same mean squeeze slips.
    assert rows["qp_bound04"]["feasible"] == 7 and rows["qp_bound04"]["fail"] == 0, rows["qp_bound04"]
    assert rows["pinv_qp_bound04"]["fail"] >= 1, rows["pinv_qp_bound04"]
    # Tracking where neither slips: within 10 % run by run.
    for name, pname, k, a, b, worst in result["pairs"]:
        if k:
            assert worst < 0.10, (name, worst)
    assert result["pairs"][2][2] >= 2, result["pairs"]
