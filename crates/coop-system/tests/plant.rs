//! The constrained plant's solution satisfies its defining equations at arbitrary (also inconsistent)
//! states: each arm's joint-space dynamics with the grasp reaction, the object's Newton–Euler
//! equation with the grasp forces and F_d, and the Baumgarte-stabilised constraint acceleration.

use crate::common;

use common::*;
use coop_system::SystemOptions;
use nalgebra::DVector;

#[test]
fn constrained_solution_satisfies_its_equations() {
    for case in [paper_pair(), three_arm(), ur5_pair(), panda_pair()] {
        let mut sys = system(&case, SystemOptions::default());
        let mut plant = plant(&case);
        let (alpha, beta) = (
            plant.options().baumgarte_velocity_gain,
            plant.options().baumgarte_position_gain,
        );
        let qn = nominal_q(&case, &mut sys);
        let mut rng = Lcg(21);
        let (d, nq) = (sys.object_dim(), sys.total_dof());
        for _ in 0..5 {
            let s = random_state(&case, &mut sys, &qn, &mut rng);
            // Make the state inconsistent: joint offsets and extra joint rates.
            let q: Vec<f64> = s.q.iter().map(|v| v + 0.01 * rng.next()).collect();
            let qd: Vec<f64> = s.qd.iter().map(|v| v + 0.05 * rng.next()).collect();
            let tau = rng.vec(nq, 5.0);
            let f_d = rng.vec(d, 1.0);
            let sol = plant
                .constrained_accelerations(&q, &qd, &s.x0, &s.v0, &tau, &f_d)
                .unwrap()
                .clone();
            // Reference terms from the coupled-model side (same state, its own workspaces).
            sys.update(&q, &qd, &s.x0, &s.v0).unwrap();
            let m = sys.model();
            assert!(
                sol.position_violation.norm() > 1e-4,
                "{}: the state should violate the grasps",
                case.name
            );
            assert!((&sol.position_violation - &m.grasp_position_error).norm() < 1e-12);
            assert!((&sol.velocity_violation - &m.grasp_velocity_error).norm() < 1e-12);
            // Object: M0 v̇0 + C0 v0 + g0 = Gᵀ λ − F_d.
            let lhs = &m.object.m0 * &sol.vd0 + &m.object.c0_v0 + &m.object.g0;
            let rhs =
                m.grasp_jacobian.transpose() * &sol.grasp_forces - DVector::from_vec(f_d.clone());
            assert!(
                (&lhs - &rhs).norm() < 1e-9 * (1.0 + lhs.norm()),
                "{}: object equation",
                case.name
            );
            let v0 = DVector::from_vec(s.v0.clone());
            for (i, a) in sys.assembly().arms.iter().enumerate() {
                let (o, n, r, t) = (a.joint_offset, a.dof, a.task_offset, a.task_dim);
                let ws = sys.workspace(i);
                let am = sys.arm_model(i);
                let qdd = sol.qdd.rows(o, n);
                let qdi = DVector::from_column_slice(&qd[o..o + n]);
                let lam = sol.grasp_forces.rows(r, t);
                // Arm: M q̈ + C q̇ + g = τ − Jᵀ λ.
                let lhs = &ws.mass_matrix * qdd + &ws.coriolis * &qdi + &ws.gravity_torque;
                let rhs =
                    DVector::from_column_slice(&tau[o..o + n]) - am.jacobian.transpose() * lam;
                assert!(
                    (&lhs - &rhs).norm() < 1e-9 * (1.0 + lhs.norm()),
                    "{} arm {i}: joint equation",
                    case.name
                );
                // Constraint: J q̈ + J̇ q̇ − G v̇0 − Ġ v0 = −α ċ − β c.
                let c_dd = &am.jacobian * qdd + &am.jdot_qdot
                    - m.grasp_jacobian.rows(r, t) * &sol.vd0
                    - m.grasp_jacobian_dot.rows(r, t) * &v0;
                let target = -(sol.velocity_violation.rows(r, t) * alpha
                    + sol.position_violation.rows(r, t) * beta);
                assert!(
                    (&c_dd - &target).norm() < 1e-8 * (1.0 + c_dd.norm()),
                    "{} arm {i}: constraint",
                    case.name
                );
            }
        }
    }
}

/// `ConstrainedPlant::project` puts a perturbed state back on the grasp constraints (positions to
/// the Gauss–Newton tolerance, joint rates so that J q̇ = G v0), leaves a consistent state where it
/// is, and refuses bad input with an error.
#[test]
fn projection_restores_the_grasp_constraints() {
    for case in [paper_pair(), three_arm(), ur5_pair(), panda_pair()] {
        let mut sys = system(&case, SystemOptions::default());
        let mut plant = plant(&case);
        let qn = nominal_q(&case, &mut sys);
        let mut rng = Lcg(33);
        let (d, nq) = (sys.object_dim(), sys.total_dof());
        let (tau, f_d) = (vec![0.0; nq], vec![0.0; d]);
        for _ in 0..5 {
            let s = random_state(&case, &mut sys, &qn, &mut rng);
            // A consistent state stays (up to rounding).
            let (mut q, mut qd) = (s.q.clone(), s.qd.clone());
            let drift = plant.project(&mut q, &mut qd, &s.x0, &s.v0).unwrap();
            assert!(
                drift < 1e-9,
                "{}: drift {drift} of a consistent state",
                case.name
            );
            let moved = q
                .iter()
                .zip(&s.q)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(moved < 1e-9, "{}: consistent q moved by {moved}", case.name);
            // A drifted state comes back.
            let mut q: Vec<f64> = s.q.iter().map(|v| v + 1e-3 * rng.next()).collect();
            let mut qd: Vec<f64> = s.qd.iter().map(|v| v + 1e-2 * rng.next()).collect();
            let before = plant
                .constrained_accelerations(&q, &qd, &s.x0, &s.v0, &tau, &f_d)
                .unwrap()
                .position_violation
                .amax();
            let drift = plant.project(&mut q, &mut qd, &s.x0, &s.v0).unwrap();
            assert!(
                (drift - before).abs() <= 1e-12 * (1.0 + before),
                "{}: reported drift {drift} against the violation {before}",
                case.name
            );
            let sol = plant
                .constrained_accelerations(&q, &qd, &s.x0, &s.v0, &tau, &f_d)
                .unwrap();
            let (pos, vel) = (sol.position_violation.amax(), sol.velocity_violation.amax());
            assert!(pos < 1e-12, "{}: position violation {pos} after", case.name);
            assert!(vel < 1e-10, "{}: velocity violation {vel} after", case.name);
        }
        // Bad input: an error naming it, never a panic.
        let s = random_state(&case, &mut sys, &qn, &mut rng);
        let (mut q, mut qd) = (s.q.clone(), s.qd.clone());
        let err = plant
            .project(&mut q[..nq - 1], &mut qd, &s.x0, &s.v0)
            .unwrap_err();
        assert!(err.to_string().contains("q has length"), "{err}");
        qd[0] = f64::NAN;
        let err = plant.project(&mut q, &mut qd, &s.x0, &s.v0).unwrap_err();
        assert!(err.to_string().contains("qd[0] is not finite"), "{err}");
    }
}
