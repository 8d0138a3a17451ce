"""The README's Python example runs as printed (from the repository root, as a user would)."""

import os
import re
import subprocess
import sys

from conftest import REPO


def readme_example():
    text = (REPO / "README.md").read_text()
    section = text.split("## From Python", 1)[1]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert blocks, "no python block in the README's 'From Python' section"
    return blocks[0]


def test_readme_python_example_runs():
    code = readme_example()
    assert 8 <= len(code.strip().splitlines()) <= 12, "the README promises a ten-line example"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, env=dict(os.environ)
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert "(6, 7)" in lines[0], out.stdout
    rms = float(lines[-1])
    assert 0 < rms < 0.03, rms


def test_tracking_error_script_draws_the_figure(tmp_path):
    out = tmp_path / "e.png"
    run = subprocess.run(
        [sys.executable, str(REPO / "examples" / "python" / "tracking_error.py"), "--duration", "1", "--out", str(out)],
        cwd=tmp_path, capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The traces give summary.json's RMS: each controller's two printed figures agree.
    lines = [l for l in run.stdout.splitlines() if "RMS" in l]
    assert len(lines) == 8, run.stdout
    for a, b in zip(lines[:4], lines[4:]):
        assert a.split()[0] == b.split()[0] and a.split("=")[1].strip() == b.split("=")[1].strip(), (a, b)
