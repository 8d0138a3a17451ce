"""coop's controller driving a MuJoCo plant (examples/mujoco): the model starts on the grasps at
coop's start state, and on a 5-s run the paper's ordering FTISMC < CTC < PD+G holds in MuJoCo."""

import sys

import numpy as np
import pytest

import coop
from conftest import REPO

sys.path.insert(0, str(REPO / "examples" / "mujoco"))
from coop_mujoco import MujocoPlant, run_mujoco  # noqa: E402

DUAL = REPO / "examples" / "dual_two_link" / "common.toml"


def scenario(controller, duration=5.0):
    return coop.Scenario.load(DUAL, controller=controller, overrides={"simulation.duration": duration})


def test_model_starts_at_coops_start_state_on_the_grasps():
    sc = scenario("ctc")
    plant = MujocoPlant(sc)
    sim = coop.Simulation(sc)
    np.testing.assert_array_equal(plant.joint_positions, sim.joint_positions)
    np.testing.assert_allclose(plant.object_position()[:2], sim.object_pose[:2], atol=1e-15)
    assert plant.constraint_violation() < 1e-12
    # Two point grasps: `connect` constraints, 3 rows each; the arms' inertias are coop's.
    assert plant.model.neq == 2
    assert plant.model.nv == 4 + 3
    assert plant.model.body_mass.sum() == pytest.approx(2 * (2.0 + 1.0) + 0.2, rel=1e-14)


def test_ordering_holds_in_mujoco():
    results = {c: run_mujoco(scenario(c)) for c in ["ftismc_tuned", "ctc", "pd_g"]}
    rms = {c: r["rms_error_norm_position"] for c, r in results.items()}
    assert all(r["ok"] for r in results.values()), results
    assert rms["ftismc_tuned"] < rms["ctc"] < rms["pd_g"], rms
    # The grasps hold to well under a millimetre.
    assert max(r["max_constraint_violation"] for r in results.values()) < 1e-3, results


def test_run_py_shows_progress_on_stderr():
    import subprocess

    out = subprocess.run(
        [sys.executable, str(REPO / "examples" / "mujoco" / "run.py"), "--duration", "0.05", "--controller", "ctc"],
        capture_output=True, text=True,
    )
    assert out.returncode == 0, out.stderr
    assert "dual_two_link 1/1 ctc: coop's plant, 0.05 s simulated ..." in out.stderr, out.stderr
    assert "MuJoCo ..." in out.stderr and "| ctc" in out.stdout, (out.stdout, out.stderr)


FRICTION = REPO / "examples" / "friction_grasp" / "ctc.toml"


def friction(squeeze, duration=2.0):
    return coop.Scenario.load(FRICTION, overrides={"simulation.squeeze": squeeze, "simulation.duration": duration})


def test_contact_grasps_are_frictional_contacts_in_mujoco():
    import mujoco

    plant = MujocoPlant(friction(3.0))
    m = plant.model
    # No equality constraint: two explicit contact pairs, condim 3, elliptic cones, coop's μ.
    assert m.neq == 0
    assert m.npair == 2
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert list(m.pair_dim) == [3, 3]
    np.testing.assert_array_equal(m.pair_friction[:, :2], 0.5)
    # Each tip sphere touches the cube's face at the grasp point at the start.
    mujoco.mj_forward(m, plant.data)
    d = plant.data
    box = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object_geom")
    for arm in ("left", "right"):
        tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{arm}_tip_geom")
        assert abs(mujoco.mj_geomDistance(m, d, tip, box, 0.01, None)) < 1e-12, arm


def test_mujoco_drops_below_and_carries_above_the_threshold():
    from coop_mujoco import run_mujoco_contact

    low = run_mujoco_contact(friction(1.5))
    assert low["dropped"] is not None and not low["ok"], low
    high = run_mujoco_contact(friction(4.0))
    assert high["ok"] and high["dropped"] is None, high
    # MuJoCo's soft contacts creep while they stick: a bounded slip, far from the face's edge.
    assert 0.0 < max(high["max_slip_distance"]) < 0.045, high
