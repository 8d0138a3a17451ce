"""coop.Simulation and coop.CooperativeController: the whole run against `coop run --json`, the
stepping loop of the README, the controller fed the simulator's joint states, traces and logs."""

import json
import subprocess

import numpy as np
import pytest

import coop
from conftest import REPO

DUAL = REPO / "examples" / "dual_two_link"
TIMING = ("wall_time_s", "realtime_factor", "mcap", "mcap_messages")


def physics(summary):
    return {k: v for k, v in summary.items() if k not in TIMING}


def load(controller, duration):
    return coop.Scenario.load(
        DUAL / "common.toml",
        controller=controller,
        overrides={"simulation.duration": duration},
    )


@pytest.mark.parametrize("controller", ["ctc", "pd_g", "ftismc_tuned"])
def test_run_equals_coop_run_json(controller, coop_bin, tmp_path):
    out = subprocess.run(
        [
            coop_bin, "run", str(DUAL / "common.toml"), "--controller", controller,
            "--set", "simulation.duration=2.0", "--json", "--out", str(tmp_path / "run"),
        ],
        capture_output=True, text=True, check=True,
    )
    cli = json.loads(out.stdout)
    py = coop.Simulation(load(controller, 2.0)).run()
    assert py["ok"], py["reason"]
    assert physics(py) == physics(cli)


def test_stepping_loop_as_in_the_readme():
    sc = coop.Scenario.load(DUAL / "ctc.toml", controller=None, overrides={"simulation.duration": 0.5})
    sim = coop.Simulation(sc)
    n = 0
    while not sim.finished:
        assert sim.time == pytest.approx(n * sc.control_period, abs=1e-12)
        q, qd = sim.joint_positions, sim.joint_velocities
        assert q.shape == (4,) and qd.shape == (4,) and q.dtype == np.float64
        sim.step()
        assert sim.commanded_torques.shape == (4,)
        n += 1
    assert n == 500 and sim.steps == (500, 500)
    by_hand = sim.summary()
    whole = coop.Simulation(sc).run()
    assert physics(by_hand) == physics(whole)
    with pytest.raises(coop.ConfigError, match="no further step"):
        sim.step()


def test_controller_commands_the_simulators_torques():
    sc = load("ctc", 1.0)
    sim = coop.Simulation(sc)
    ctl = coop.CooperativeController(sc)
    with_object = coop.CooperativeController(sc)
    assert (ctl.dof, ctl.object_dim, ctl.control_period) == (4, 3, sc.control_period)
    worst, worst_obj = 0.0, 0.0
    while not sim.finished:
        t, q, qd = sim.time, sim.joint_positions, sim.joint_velocities
        tau = ctl.step(t, q, qd)
        tau_obj = with_object.step_with_object(t, q, qd, sim.object_pose, sim.object_velocity)
        sim.step()
        ref = sim.commanded_torques
        worst = max(worst, float(np.max(np.abs(tau - ref) / np.maximum(1, np.abs(ref)))))
        worst_obj = max(worst_obj, float(np.max(np.abs(tau_obj - ref))))
    # From the arms' forward kinematics to 1e-9 (as the Rust test); with the object state, exactly.
    assert worst <= 1e-9, worst
    assert worst_obj == 0.0
    assert ctl.tracking_error().shape == (3,)
    pose, vel = ctl.object_estimate()
    assert pose.shape == (3,) and vel.shape == (3,)


def test_trace_and_log(tmp_path):
    log = tmp_path / "run.mcap"
    sim = coop.Simulation(load("pd_g", 0.5), trace=True, log=log, log_rate=100)
    summary = sim.run()
    tr = sim.trace()
    assert tr["t"].shape == (500,)
    assert tr["error"].shape == (500, 3) and tr["q"].shape == (500, 4)
    assert tr["pose"].shape == (500, 3)
    rms = float(np.sqrt(np.mean(np.sum(tr["error"][:, :2] ** 2, axis=1))))
    assert rms == pytest.approx(summary["rms_error_norm_position"], rel=1e-9)
    assert summary["mcap_messages"] > 0
    data = log.read_bytes()
    assert data[:8] == b"\x89MCAP0\r\n" and data[-8:] == b"\x89MCAP0\r\n"
    with pytest.raises(RuntimeError, match="trace=True"):
        coop.Simulation(load("pd_g", 0.1)).trace()


def test_early_stop_is_a_summary_in_run_and_an_exception_in_step():
    sc = coop.Scenario.load(
        DUAL / "common.toml",
        controller="pd_g",
        overrides={"simulation.duration": 1.0, "simulation.divergence_bound": 1e-6},
    )
    summary = coop.Simulation(sc).run()
    assert summary["ok"] is False and summary["reason"]
    sim = coop.Simulation(sc)
    with pytest.raises(coop.SimulationStopped) as e:
        while not sim.finished:
            sim.step()
    assert isinstance(e.value, RuntimeError)
    assert sim.finished and sim.summary()["ok"] is False


def test_no_step_after_finish(tmp_path):
    sim = coop.Simulation(load("ctc", 0.1), log=tmp_path / "run.mcap")
    sim.step()
    assert sim.finish()["control_steps"] == 1
    with pytest.raises(coop.ConfigError, match="was finished"):
        sim.step()
    assert sim.steps[0] == 1 and sim.summary()["control_steps"] == 1
