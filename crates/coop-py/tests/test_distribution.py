"""`[distribution] kind = "qp"` from Python: coop.Scenario shows the section, coop.Simulation runs
the conic program (its per-step report, the summary's qp fields), coop.CooperativeController gets
its torques, coop.Sweep overrides the kind per run."""

import csv

import numpy as np

import coop
from conftest import REPO, write_sweep

CTC = REPO / "examples" / "dual_two_link" / "ctc.toml"
LIMITED = {"simulation.duration": 1.0, "faults.torque_limit": 6.0}


def test_simulation_runs_the_program_within_the_torque_limit():
    sc = coop.Scenario.load(CTC, overrides={**LIMITED, "distribution.kind": "qp"})
    assert sc.distribution["kind"] == "qp"
    sim = coop.Simulation(sc)
    assert sim.distribution_report() is None
    sim.step()
    r = sim.distribution_report()
    assert r["programs"] >= 1 and r["solve_us"] > 0.0
    assert set(r) == {
        "solve_us", "iterations", "programs", "infeasible", "fallback_pseudo_inverse", "active_cones",
        "active_torques", "slack",
    }
    s = sim.run()
    assert s["ok"], s["reason"]
    assert s["saturated_steps"] == 0
    assert s["max_abs_joint_torque"] <= 6.0
    assert s["qp_infeasible_steps"] > 0 and s["max_qp_solve_us"] > 0.0
    # The pseudo-inverse's summary has no qp fields.
    pi = coop.Simulation(coop.Scenario.load(CTC, overrides=LIMITED))
    assert pi.distribution_report() is None
    assert "qp_infeasible_steps" not in pi.run()


def test_controller_torques_stay_within_the_program_bound():
    sc = coop.Scenario.load(
        CTC, overrides={"distribution.kind": "qp", "distribution.torque_limit": 6.0}
    )
    sim = coop.Simulation(sc)
    ctl = coop.CooperativeController(sc)
    for _ in range(200):
        tau = ctl.step(sim.time, sim.joint_positions, sim.joint_velocities)
        assert np.all(np.abs(tau) <= 6.0)
        sim.step()


def test_sweep_over_the_distribution_kind(tmp_path):
    p = write_sweep(
        tmp_path / "sweep.toml",
        CTC,
        set={"simulation.duration": "1.0", "faults.torque_limit": "6.0"},
        grid={"distribution.kind": '["pseudo_inverse", "qp"]'},
    )
    sw = coop.Sweep.load(p)
    rows = [sw.run(r, tmp_path / "runs" / r) for r in sw.run_ids]
    sw.write_results(tmp_path / "results.csv", rows)
    with open(tmp_path / "results.csv", newline="") as f:
        table = list(csv.DictReader(f))
    by_kind = {r["distribution.kind"]: r for r in table}
    assert int(by_kind["pseudo_inverse"]["saturated_steps"]) > 0
    assert int(by_kind["qp"]["saturated_steps"]) == 0
