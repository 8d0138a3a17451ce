"""The Python module under hostile use (docs/reliability.md): getters read from threads while
another steps (no deadlock), Ctrl-C honoured within a fraction of a second in Simulation.run()
and Sweep.run(), override values that name their key when refused (10**30, numpy integers,
nesting), 50 000-part keys refused instead of crashing the interpreter."""

import _thread
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import coop
from conftest import REPO, write_sweep

CTC = REPO / "examples" / "dual_two_link" / "ctc.toml"

# Run in fresh interpreters: the deadlock this guards against showed in 1 of 1-9 of them.
THREADS = r"""
import sys, threading
import coop
sc = coop.Scenario.load(sys.argv[1], overrides={"simulation.duration": 0.4})
sim = coop.Simulation(sc, trace=True)
stop = threading.Event()
errors = []

def read():
    try:
        while not stop.is_set():
            for name in ("finished", "time", "steps", "control_period", "dof", "joint_positions",
                         "joint_velocities", "object_pose", "object_velocity",
                         "commanded_torques", "applied_torques", "object"):
                getattr(sim, name)
            sim.disturbance(0.1)
            sim.summary()
            sim.trace()
            repr(sim)
    except Exception as e:  # noqa: BLE001 - reported below
        errors.append(repr(e))

readers = [threading.Thread(target=read) for _ in range(3)]
for r in readers:
    r.start()
while not sim.finished:
    sim.step()
stop.set()
for r in readers:
    r.join()
sim.finish()
assert not errors, errors
print("ok")
"""


def test_getters_from_threads_while_another_steps():
    for _ in range(6):
        out = subprocess.run(
            [sys.executable, "-c", THREADS, str(CTC)],
            capture_output=True,
            text=True,
            timeout=120,
            env=os.environ,
        )
        assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_run_from_a_thread_while_others_read():
    sc = coop.Scenario.load(CTC, overrides={"simulation.duration": 0.3})
    sim = coop.Simulation(sc)
    result = {}
    t = threading.Thread(target=lambda: result.setdefault("s", sim.run()))
    t.start()
    while t.is_alive():
        sim.object_pose, sim.object, sim.time
    t.join(60)
    assert result["s"]["ok"] is True


def interrupt_after(seconds):
    # A process started as a shell's background job inherits SIGINT ignored, and Python then
    # installs no handler, so interrupt_main() would do nothing: install Python's own.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(seconds, _thread.interrupt_main)
    timer.start()
    return timer


def test_ctrl_c_stops_simulation_run_within_a_fraction_of_a_second():
    # 4000 plant substeps per control step: a step is ~20 ms, 500 of them 11 s.
    sc = coop.Scenario.load(
        CTC, overrides={"simulation.substeps": 4000, "simulation.duration": 60.0}
    )
    sim = coop.Simulation(sc)
    interrupt_after(0.3)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        sim.run()
    late = time.monotonic() - t0 - 0.3
    assert late < 1.0, f"KeyboardInterrupt {late:.2f} s after Ctrl-C"
    assert sim.summary()["reason"] == "interrupted"


def test_ctrl_c_stops_sweep_run_within_a_fraction_of_a_second(tmp_path):
    s = write_sweep(
        tmp_path / "sweep.toml",
        CTC,
        set={"simulation.duration": "600.0"},
        grid={"controller": '["ctc"]'},
    )
    sweep = coop.Sweep.load(s)
    interrupt_after(0.5)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        sweep.run(sweep.run_ids[0], str(tmp_path / "run"))
    late = time.monotonic() - t0 - 0.5
    assert late < 1.0, f"KeyboardInterrupt {late:.2f} s after Ctrl-C"
    assert not (tmp_path / "run" / "summary.json").exists(), "an interrupted run is not done"


def test_override_values_name_their_key():
    with pytest.raises(ValueError, match=r"simulation.substeps.*64-bit"):
        coop.Scenario.load(CTC, overrides={"simulation.substeps": 10**30})
    sc = coop.Scenario.load(CTC, overrides={"simulation.substeps": np.int64(2)})
    assert coop.Simulation(sc).dof == 4
    deep = 1.0
    for _ in range(100_000):
        deep = [deep]
    with pytest.raises(ValueError, match="nested more than 32"):
        coop.Scenario.load(CTC, overrides={"gravity": deep})
    nested = {}
    d = nested
    for _ in range(100_000):
        d["a"] = {}
        d = d["a"]
    with pytest.raises(ValueError, match="nested more than 32"):
        coop.Scenario.load(CTC, overrides={"reference": nested})
    for parts in (12_000, 50_000):
        key = "simulation" + ".a" * (parts - 1)
        with pytest.raises(coop.ScenarioError, match=f"{parts} dotted parts"):
            coop.Scenario.load(CTC, overrides={key: 1})
        with pytest.raises(coop.ScenarioError, match=f"{parts} dotted parts"):
            coop.Scenario.load(CTC, overrides=[f"{key}=1"])
