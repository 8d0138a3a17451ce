//! The holding set (grasp events at run time): a released arm applies no force on the object in
//! the constrained plant (both solves) and moves under its own torques alone, the others' grasps
//! still hold; the distribution's split with the holding set sums to the object wrench and gives
//! the released arm nothing; a holding set that loses the grasp map's rank is refused.

use crate::common;

use common::*;
use coop_system::{PlantSolver, SystemError, SystemOptions};
use nalgebra::DVector;

#[test]
fn a_released_arm_applies_no_force_in_the_plant() {
    for case in [three_arm(), ur5_pair(), panda_pair()] {
        let mut sys = system(&case, SystemOptions::default());
        let qn = nominal_q(&case, &mut sys);
        let mut rng = Lcg(5);
        let (d, nq, m) = (sys.object_dim(), sys.total_dof(), sys.arm_count());
        let s = random_state(&case, &mut sys, &qn, &mut rng);
        let tau = rng.vec(nq, 5.0);
        let f_d = rng.vec(d, 1.0);
        // A two-arm case keeps one rigid grasp, which determines the object's motion.
        let released = m - 1;
        let mut sols = Vec::new();
        for solver in [PlantSolver::Structured, PlantSolver::Dense] {
            let mut p = plant(&case);
            p.set_solver(solver);
            p.set_holding(released, false).unwrap();
            assert!(!p.holds(released) && p.holds(0));
            let sol = p
                .constrained_accelerations(&s.q, &s.qd, &s.x0, &s.v0, &tau, &f_d)
                .unwrap()
                .clone();
            sols.push(sol);
        }
        sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
        let a = &sys.assembly().arms[released];
        let (o, n, r, t) = (a.joint_offset, a.dof, a.task_offset, a.task_dim);
        for sol in &sols {
            assert!(
                sol.grasp_forces.rows(r, t).iter().all(|&v| v == 0.0),
                "{}: λ of the released arm",
                case.name
            );
            assert_eq!(sol.position_violation.rows(r, t).amax(), 0.0);
            // The released arm moves under its torques alone: M q̈ + C q̇ + g = τ.
            let ws = sys.workspace(released);
            let qdi = DVector::from_column_slice(&s.qd[o..o + n]);
            let lhs =
                &ws.mass_matrix * sol.qdd.rows(o, n) + &ws.coriolis * &qdi + &ws.gravity_torque;
            let rhs = DVector::from_column_slice(&tau[o..o + n]);
            assert!(
                (&lhs - &rhs).norm() < 1e-9 * (1.0 + lhs.norm()),
                "{}: free arm's equation",
                case.name
            );
            // The object sees only the holding arms: M0 v̇0 + C0 v0 + g0 = Gᵀ λ − F_d.
            let md = sys.model();
            let lhs = &md.object.m0 * &sol.vd0 + &md.object.c0_v0 + &md.object.g0;
            let rhs =
                md.grasp_jacobian.transpose() * &sol.grasp_forces - DVector::from_vec(f_d.clone());
            assert!(
                (&lhs - &rhs).norm() < 1e-9 * (1.0 + lhs.norm()),
                "{}",
                case.name
            );
        }
        // The two solves agree.
        let (a, b) = (&sols[0], &sols[1]);
        let e = (&a.qdd - &b.qdd).amax()
            + (&a.vd0 - &b.vd0).amax()
            + (&a.grasp_forces - &b.grasp_forces).amax();
        assert!(e < 1e-8, "{}: structured vs dense {e:e}", case.name);
        // Holding again: the plant as before the release, to every digit.
        let mut p = plant(&case);
        let before = p
            .constrained_accelerations(&s.q, &s.qd, &s.x0, &s.v0, &tau, &f_d)
            .unwrap()
            .clone();
        p.set_holding(released, false).unwrap();
        p.set_holding(released, true).unwrap();
        let again = p
            .constrained_accelerations(&s.q, &s.qd, &s.x0, &s.v0, &tau, &f_d)
            .unwrap();
        assert_eq!(before.qdd, again.qdd);
        assert_eq!(before.grasp_forces, again.grasp_forces);
    }
}

#[test]
fn the_holding_sets_split_sums_to_the_wrench() {
    let case = three_arm();
    let mut sys = system(
        &case,
        SystemOptions {
            internal_force: Some(vec![0.0, -5.0, 0.0, 4.33, 2.5, -4.33, 2.5]),
            ..SystemOptions::default()
        },
    );
    let qn = nominal_q(&case, &mut sys);
    let mut rng = Lcg(9);
    let s = random_state(&case, &mut sys, &qn, &mut rng);
    sys.set_holding(2, false).unwrap();
    assert!(!sys.holds(2) && sys.holds(0) && sys.holds(1));
    sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
    let u = [1.5, -3.0, 0.2];
    // Arms: a rigid (3 rows), b and c point (2 rows each); c is released.
    let dist = sys.distribute(&u, None).unwrap().clone();
    let md = sys.model();
    let sum = md.grasp_jacobian.transpose() * &dist.grasp_forces;
    for k in 0..3 {
        assert!((sum[k] - u[k]).abs() < 1e-10, "Gᵀ f = u: {sum} vs {u:?}");
    }
    let a = &sys.assembly().arms[2];
    let (o, n, r, t) = (a.joint_offset, a.dof, a.task_offset, a.task_dim);
    assert!(dist.grasp_forces.rows(r, t).iter().all(|&v| v == 0.0));
    assert!(dist.internal_force.rows(r, t).iter().all(|&v| v == 0.0));
    assert!(dist.joint_torques.rows(o, n).iter().all(|&v| v == 0.0));
    assert!(md.grasp_position_error.rows(r, t).iter().all(|&v| v == 0.0));
    // The holding arms' internal force is internal for them: G_Hᵀ f_int = 0.
    let fi = md.grasp_jacobian.transpose() * &dist.internal_force;
    assert!(fi.amax() < 1e-10, "{fi}");
    // The coupled model's Ω sums over the holding arms only: against a two-arm system.
    let mut two = case.clone();
    two.chains.truncate(2);
    two.grasps.truncate(2);
    let two_n = qn.len() - sys.assembly().arms[2].dof;
    let mut sys2 = system(&two, SystemOptions::default());
    sys2.update(&s.q[..two_n], &s.qd[..two_n], &s.x0, &s.v0)
        .unwrap();
    let e = (&sys.model().omega - &sys2.model().omega).amax();
    assert!(
        e < 1e-12 * sys2.model().omega.amax(),
        "Ω with the holding set {e:e}"
    );
    // The released arm's free-motion torques τ = Jᵀ (M ẍ* + C ẋ + g) (eqs. 9–10's model).
    let acc = [0.7, -0.4];
    let mut tau = vec![0.0; n];
    sys.free_arm_torques(2, &acc, &mut tau).unwrap();
    let am = sys.arm_model(2);
    let want = am.jacobian.transpose()
        * (&am.mass * DVector::from_column_slice(&acc) + &am.bias + &am.gravity);
    let e = (DVector::from_column_slice(&tau) - &want).amax();
    assert!(e < 1e-12 * (1.0 + want.amax()), "free-arm torques {e:e}");
    // Releasing a second arm leaves one rigid grasp: still rank 3 (planar rigid). Releasing
    // all three is refused.
    sys.set_holding(1, false).unwrap();
    match sys.set_holding(0, false) {
        Err(SystemError::GraspRankDeficient { .. }) => {}
        other => panic!("{other:?}"),
    }
    assert!(sys.holds(0));
}
