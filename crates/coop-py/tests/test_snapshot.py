"""Snapshots from Python (`sim.state()`, `sim.set_state(state)`, picklable `coop.SimState`) and
`coop.Sweep.run(..., controller=factory)`."""

import pickle

import numpy as np
import pytest

import coop
from conftest import REPO

DUAL = REPO / "examples" / "dual_two_link"
SPATIAL = REPO / "examples" / "dual_arm_spatial"


def physics(summary):
    return {k: v for k, v in summary.items() if k not in ("wall_time_s", "realtime_factor")}


def resumed(sc, make):
    """The straight run's summary and the one resumed at T/2 from a pickled state."""
    straight = make()
    straight.run()
    half = make()
    _, total = half.steps
    while half.steps[0] < total // 2:
        half.step()
    state = pickle.loads(pickle.dumps(half.state()))
    assert state.steps == total // 2 and state.scenario == sc.name
    fresh = make()
    fresh.set_state(state)
    assert fresh.steps == (total // 2, total)
    fresh.run()
    return straight.summary(), fresh.summary()


@pytest.mark.parametrize(
    "path,duration",
    [(DUAL / "ctc.toml", 1.0), (DUAL / "pd_g.toml", 1.0), (DUAL / "ftismc_tuned.toml", 1.0),
     (SPATIAL / "ftismc.toml", 0.4)],
)
def test_a_resumed_run_equals_the_straight_run_exactly(path, duration):
    sc = coop.Scenario.load(path, overrides={"simulation.duration": duration})
    straight, again = resumed(sc, lambda: coop.Simulation(sc))
    assert straight["ok"], straight["reason"]
    # Exactly: the summary's floats come through JSON as the same doubles.
    assert physics(again) == physics(straight)


class JointPidLaw:
    """A joint PID in numpy; its integral is its state."""

    def __init__(self, q_ref, dt):
        self.q_ref = np.asarray(q_ref)
        self.dt = dt
        self.integral = np.zeros_like(self.q_ref)

    def step(self, m):
        e = self.q_ref - m.q
        self.integral += e * self.dt
        return 40.0 * e - 8.0 * m.qd + 5.0 * self.integral


class NoState(JointPidLaw):
    """The law without get_state / set_state."""


class JointPid(JointPidLaw):
    """The law with its state saved and restored."""

    def get_state(self):
        return self.integral.copy()

    def set_state(self, s):
        self.integral = np.array(s)


def test_a_python_controller_with_a_state_resumes_exactly():
    sc = coop.Scenario.load(DUAL / "ctc.toml", overrides={"simulation.duration": 0.6})
    q0 = coop.Simulation(sc).joint_positions + 0.05
    dt = sc.control_period
    straight, again = resumed(sc, lambda: coop.Simulation(sc, controller=JointPid(q0, dt)))
    assert straight["ok"], straight["reason"]
    assert physics(again) == physics(straight)


def test_snapshot_errors_are_python_exceptions():
    sc = coop.Scenario.load(DUAL / "ctc.toml", overrides={"simulation.duration": 0.2})
    other = coop.Scenario.load(DUAL / "pd_g.toml", overrides={"simulation.duration": 0.2})
    sim = coop.Simulation(sc)
    sim.step()
    state = sim.state()
    with pytest.raises(coop.ConfigError, match="another scenario"):
        coop.Simulation(other).set_state(state)
    with pytest.raises(TypeError, match="coop.SimState"):
        sim.set_state(b"not a state")
    with pytest.raises(coop.ConfigError, match="not a simulation state"):
        coop.SimState(b"{}")
    # A Python controller without get_state / set_state: no snapshot, with the reason.
    q0 = sim.joint_positions
    user = coop.Simulation(sc, controller=NoState(q0, sc.control_period))
    user.step()
    with pytest.raises(coop.ConfigError, match="get_state"):
        user.state()
    # A state of the built-in controller's run does not go into a user controller's.
    with pytest.raises(coop.ConfigError, match="user controller"):
        user.set_state(state)
    # get_state raising: its message, as a ConfigError.
    class Broken(JointPid):
        def get_state(self):
            raise RuntimeError("no state today")
    b = coop.Simulation(sc, controller=Broken(q0, sc.control_period))
    with pytest.raises(coop.ConfigError, match="no state today"):
        b.state()


SWEEP = """scenario = "{scenario}"
[set]
"simulation.duration" = 0.3
[grid]
controller = ["ctc", "pd_g"]
"""

COMPARED = (
    "ok", "reason", "rms_error_norm_position", "max_error_norm_position",
    "final_error_norm_position", "settling_time_s", "max_abs_joint_torque", "max_internal_force",
    "max_constraint_violation", "max_velocity_violation", "saturated_steps", "duration_s",
    "control_steps", "plant_evaluations",
)


class Delegating:
    def __init__(self, scenario):
        self.inner = coop.CooperativeController(scenario)

    def step(self, m):
        return self.inner.step_with_object(m.t, m.q, m.qd, m.object_pose, m.object_velocity)


def close(a, b, rel=1e-9):
    try:
        x, y = float(a), float(b)
    except ValueError:
        return a == b
    return x == y or abs(x - y) <= rel * max(abs(x), abs(y))


def test_sweep_runs_take_a_controller_factory(tmp_path):
    p = tmp_path / "sweep.toml"
    base = DUAL / "ctc.toml"
    p.write_text(SWEEP.format(scenario=base))
    sw = coop.Sweep.load(p)
    cols = sw.columns
    seen = []

    def factory(run):
        seen.append(run)
        sc = coop.Scenario.load(base, controller=run["values"]["controller"],
                                overrides={"simulation.duration": 0.3})
        return Delegating(sc)

    for r in sw.run_ids:
        plain = dict(zip(cols, sw.run(r, tmp_path / "plain" / r)))
        mine = dict(zip(cols, sw.run(r, tmp_path / "mine" / r, controller=factory)))
        assert mine["ok"] == "true", mine["reason"]
        assert mine["controller_kind"] == "user"
        for k in COMPARED:
            assert close(mine[k], plain[k]), (r, k, mine[k], plain[k])
        assert (tmp_path / "mine" / r / "summary.json").exists()
    assert [s["id"] for s in seen] == sw.run_ids
    assert [s["values"] for s in seen] == [{"controller": "ctc"}, {"controller": "pd_g"}]
    assert all(isinstance(s["seed"], int) for s in seen)

    # The factory's exception is raised; the controller's ends the run (a row, ok = false).
    def bad_factory(run):
        raise ValueError("cannot make it")
    with pytest.raises(ValueError, match="cannot make it"):
        sw.run("g0", tmp_path / "bad", controller=bad_factory)

    class Raising:
        def step(self, m):
            raise RuntimeError("step failed at t = %g" % m.t)
    row = dict(zip(cols, sw.run("g0", tmp_path / "raising", controller=lambda run: Raising())))
    assert row["ok"] == "false" and "step failed at t = 0" in row["reason"], row
    with pytest.raises(TypeError, match="step"):
        sw.run("g0", tmp_path / "nostep", controller=lambda run: 42)
    with pytest.raises(TypeError, match="factory"):
        sw.run("g0", tmp_path / "notcallable", controller=42)
