"""A Python joint-level controller in coop's loop (`coop.Simulation(sc, controller=obj)`) and the
plant stepped with the caller's torques (`sim.step(tau=...)`)."""

import json
import subprocess

import numpy as np
import pytest

import coop
from conftest import REPO

DUAL = REPO / "examples" / "dual_two_link"

# The summary fields the plant and the true state decide (a joint-level controller has no object
# wrench u, observer or sliding variable).
PHYSICS = (
    "duration_s", "control_steps", "plant_evaluations", "rms_error", "max_error",
    "rms_error_norm_position", "max_error_norm_position", "settling_time_s", "final_error",
    "final_error_norm_position", "theta_rms", "max_abs_joint_torque", "max_internal_force",
    "max_constraint_violation", "max_velocity_violation", "saturated_steps", "events", "ok",
    "reason",
)


def close(a, b, rel):
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return a == b or abs(a - b) <= rel * max(abs(a), abs(b))
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(close(x, y, rel) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(close(a[k], b[k], rel) for k in a)
    return a == b


class Delegating:
    """coop's controller, called from Python with the measured object state."""

    def __init__(self, scenario):
        self.inner = coop.CooperativeController(scenario)

    def reset(self):
        self.inner.reset()

    def step(self, m):
        assert not m.q.flags.writeable and m.q.dtype == np.float64
        return self.inner.step_with_object(m.t, m.q, m.qd, m.object_pose, m.object_velocity)


@pytest.mark.parametrize("controller", ["ctc", "pd_g"])
def test_a_delegating_python_controller_reproduces_coop_run_json(controller, coop_bin, tmp_path):
    out = subprocess.run(
        [
            coop_bin, "run", str(DUAL / f"{controller}.toml"), "--set", "simulation.duration=5.0",
            "--json", "--out", str(tmp_path / "run"),
        ],
        capture_output=True, text=True, check=True,
    )
    cli = json.loads(out.stdout)
    sc = coop.Scenario.load(DUAL / f"{controller}.toml", overrides={"simulation.duration": 5.0})
    py = coop.Simulation(sc, controller=Delegating(sc)).run()
    assert py["ok"], py["reason"]
    assert py["controller_kind"] == "user"
    for k in PHYSICS:
        assert close(py[k], cli[k], 1e-9), (k, py[k], cli[k])


def short(duration=0.2):
    return coop.Scenario.load(DUAL / "ctc.toml", overrides={"simulation.duration": duration})


class Failing:
    def step(self, m):
        if m.t >= 0.05:
            raise ValueError(f"gave up at t = {m.t}")
        return np.zeros(len(m.q))


def test_an_exception_in_step_ends_the_run_and_is_raised_again():
    sim = coop.Simulation(short(), controller=Failing())
    with pytest.raises(ValueError, match="gave up at t = 0.05"):
        sim.run()
    s = sim.summary()
    assert not s["ok"] and s["reason"] == "ValueError: gave up at t = 0.05"
    assert s["control_steps"] == 50
    # Stepping by hand: the same exception from step().
    sim = coop.Simulation(short(), controller=Failing())
    for _ in range(50):
        sim.step()
    with pytest.raises(ValueError, match="gave up"):
        sim.step()
    with pytest.raises(coop.SimulationStopped):
        sim.step()


class Returns:
    def __init__(self, value):
        self.value = value

    def step(self, m):
        return self.value


@pytest.mark.parametrize(
    "value, error, text",
    [
        (np.zeros(3), ValueError, r"expected shape \(4,\), got \(3,\)"),
        ([0.0, 0.0, 0.0], ValueError, "returned 3 torques, expected 4"),
        ("four", TypeError, "must return the 4 joint torques"),
    ],
)
def test_torques_of_the_wrong_shape_end_the_run(value, error, text):
    sim = coop.Simulation(short(), controller=Returns(value))
    with pytest.raises(error, match=text):
        sim.step()
    assert not sim.summary()["ok"]


def test_a_list_of_torques_is_accepted_and_a_controller_needs_step():
    sim = coop.Simulation(short(0.01), controller=Returns([0.0, 0.0, 0.0, 0.0]))
    sim.run()
    assert sim.summary()["ok"]
    with pytest.raises(TypeError, match="step"):
        coop.Simulation(short(), controller=object())


def test_step_with_torques_replays_a_run_bit_for_bit():
    sc = short(0.3)
    a = coop.Simulation(sc)
    torques, states = [], []
    while not a.finished:
        a.step()
        torques.append(a.commanded_torques)
        states.append(np.concatenate([a.joint_positions, a.joint_velocities, a.object_pose]))
    b = coop.Simulation(sc)
    for k, tau in enumerate(torques):
        b.step(tau=tau)
        got = np.concatenate([b.joint_positions, b.joint_velocities, b.object_pose])
        assert np.array_equal(got.view(np.uint64), states[k].view(np.uint64)), k
    sa, sb = a.summary(), b.summary()
    for k in PHYSICS:
        assert sa[k] == sb[k], k
    c = coop.Simulation(sc)
    with pytest.raises(ValueError, match=r"tau: expected shape \(4,\)"):
        c.step(tau=np.zeros(3))
    with pytest.raises(coop.ConfigError, match=r"tau\[2\] is not finite"):
        c.step(tau=np.array([0.0, 0.0, np.nan, 0.0]))
    assert c.steps == (0, 300)


class CallsBack:
    """Reads its own simulation from inside step(m): refused with an error, not a deadlock."""

    def __init__(self):
        self.sim = None

    def step(self, m):
        self.sim.time
        return np.zeros(len(m.q))


def test_a_controller_calling_its_own_simulation_mid_step_gets_an_error():
    ctl = CallsBack()
    sim = coop.Simulation(short(), controller=ctl)
    ctl.sim = sim
    with pytest.raises(RuntimeError, match="inside its own controller"):
        sim.step()
    assert not sim.summary()["ok"]
    ctl = CallsBack()
    sim = coop.Simulation(short(), controller=ctl)
    ctl.sim = sim
    with pytest.raises(RuntimeError, match="inside its own controller"):
        sim.run()
    # Another simulation may be stepped from inside a controller (a rollout, say).
    other = coop.Simulation(short(0.01))

    class Rollout:
        def step(self, m):
            if not other.finished:
                other.step()
            return np.zeros(len(m.q))

    s = coop.Simulation(short(0.02), controller=Rollout()).run()
    assert s["ok"] and other.finished


class Named:
    """A joint PD that names two signals of its own."""

    signal_names = ["gain_kp", "error_norm"]

    def __init__(self, q0):
        self.q0 = q0
        self.e = 0.0

    def step(self, m):
        e = self.q0 - m.q
        self.e = float(np.linalg.norm(e))
        return 50.0 * e - 5.0 * m.qd

    def signals(self):
        return [50.0, self.e]


def test_a_python_controllers_signals_are_logged_and_plotted(coop_bin, tmp_path):
    sc = coop.Scenario.load(DUAL / "ctc.toml", overrides={"simulation.duration": 0.5})
    q0 = coop.Simulation(sc).joint_positions + 0.02
    log = tmp_path / "run" / "run.mcap"
    sim = coop.Simulation(sc, controller=Named(q0), log=log, log_rate=100.0)
    assert sim.run()["ok"]
    out = subprocess.run(
        [coop_bin, "plot", str(log), "--only", "controller_signals", "--out", str(tmp_path / "figs")],
        capture_output=True, text=True,
    )
    assert out.returncode == 0, out.stderr
    svg = (tmp_path / "figs" / f"{sc.name}_controller_signals.svg").read_text()
    assert "gain_kp" in svg and "error_norm" in svg

    class Wrong(Named):
        def signals(self):
            return [1.0]
    with pytest.raises(ValueError, match="signals\\(\\) returned 1 values, signal_names has 2"):
        coop.Simulation(sc, controller=Wrong(q0)).run()

    class BadNames(Named):
        signal_names = 3
    with pytest.raises(TypeError, match="signal_names"):
        coop.Simulation(sc, controller=BadNames(q0))
