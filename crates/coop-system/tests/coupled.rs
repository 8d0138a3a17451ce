//! The coupled object-space model (eq. 16/17) against an independent route: the constrained multibody
//! dynamics of arms + object driven by the distributed joint torques; task-space arm models against
//! their definitions; Ω symmetric positive definite and Ω̇ − 2Ψ skew-symmetric.

use crate::common;

use common::*;
use coop_system::{CooperativeSystem, ObjectPose, Posture, SystemOptions};
use nalgebra::{DMatrix, DVector};

const STATES: usize = 12;

fn max_abs(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// For random consistent states, random u and random f_int: v̇0 from Ω⁻¹(u − Ψv0 − Γ) equals the
/// constrained plant's v̇0 under the distributed torques, and the internal part of the plant's grasp
/// forces equals the requested internal force.
fn coupled_equals_constrained(case: &Case, options: SystemOptions, seed: u64) -> (f64, f64) {
    let mut sys = system(case, options);
    let mut plant = plant(case);
    let qn = nominal_q(case, &mut sys);
    let mut rng = Lcg(seed);
    let (d, nb) = (sys.object_dim(), sys.total_task_dim());
    let (mut worst_vd, mut worst_int) = (0.0f64, 0.0f64);
    for _ in 0..STATES {
        let s = random_state(case, &mut sys, &qn, &mut rng);
        sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
        let u = DVector::from_vec(rng.vec(d, 5.0));
        let f_int = rng.vec(nb, 3.0);
        sys.set_internal_force(&f_int).unwrap();
        let m = sys.model().clone();
        assert!(
            m.grasp_position_error.norm() < 1e-11,
            "{}: state not consistent",
            case.name
        );
        assert!(
            m.grasp_velocity_error.norm() < 1e-11,
            "{}: state not consistent",
            case.name
        );
        let vd_model = &m.omega_inv * &u + &m.upsilon;
        // Same through the explicit formula Ω⁻¹(u − Ψ v0 − Γ).
        let vd_formula = m
            .omega
            .clone()
            .lu()
            .solve(&(&u - &m.psi_v0 - &m.gamma))
            .unwrap();
        assert!((&vd_model - &vd_formula).norm() < 1e-9 * (1.0 + vd_model.norm()));
        let dist = sys.distribute(u.as_slice(), None).unwrap().clone();
        let tau = dist.joint_torques.clone();
        let nproj = sys.internal_projector();
        // Gᵀ f_ee = u.
        let gt_f = m.grasp_jacobian.transpose() * &dist.grasp_forces;
        assert!((gt_f - &u).norm() < 1e-9 * (1.0 + u.norm()));
        assert!(
            (&nproj * &dist.grasp_forces - &dist.internal_force).norm()
                < 1e-9 * (1.0 + dist.grasp_forces.norm())
        );
        let sol = plant
            .constrained_accelerations(&s.q, &s.qd, &s.x0, &s.v0, tau.as_slice(), &vec![0.0; d])
            .unwrap();
        let err_vd = max_abs(&(&sol.vd0 - &vd_model));
        let int_plant = &nproj * &sol.grasp_forces;
        let int_req = &nproj * DVector::from_vec(f_int.clone());
        let err_int = max_abs(&(&int_plant - &int_req));
        worst_vd = worst_vd.max(err_vd);
        worst_int = worst_int.max(err_int);
        assert!(
            err_vd < 1e-9,
            "{}: |v̇0 model − v̇0 plant| = {err_vd:e} (v̇0 = {})",
            case.name,
            vd_model.transpose()
        );
        assert!(
            err_int < 1e-9,
            "{}: internal force off by {err_int:e}",
            case.name
        );
    }
    (worst_vd, worst_int)
}

#[test]
fn paper_pair_coupled_model_matches_constrained_plant() {
    let (a, b) = coupled_equals_constrained(&paper_pair(), SystemOptions::default(), 1);
    eprintln!("paper pair: max |Δv̇0| = {a:e}, max |Δf_int| = {b:e}");
}

#[test]
fn three_arm_coupled_model_matches_constrained_plant() {
    let case = three_arm();
    let posture = (0..3)
        .map(|_| {
            Some(Posture {
                q: vec![0.5, 0.4, 0.3],
                kp: 5.0,
                kd: 1.0,
            })
        })
        .collect();
    let options = SystemOptions {
        posture,
        load_share: Some(vec![1.0, 2.0, 0.5]),
        ..SystemOptions::default()
    };
    let (a, b) = coupled_equals_constrained(&case, options, 2);
    eprintln!("three arms: max |Δv̇0| = {a:e}, max |Δf_int| = {b:e}");
}

#[test]
fn ur5_pair_coupled_model_matches_constrained_plant() {
    let (a, b) = coupled_equals_constrained(&ur5_pair(), SystemOptions::default(), 3);
    eprintln!("ur5 pair: max |Δv̇0| = {a:e}, max |Δf_int| = {b:e}");
}

#[test]
fn panda_pair_coupled_model_matches_constrained_plant() {
    let case = panda_pair();
    let qn = {
        let mut s = system(&case, SystemOptions::default());
        nominal_q(&case, &mut s)
    };
    let posture = (0..2)
        .map(|i| {
            Some(Posture {
                q: qn[7 * i..7 * i + 7].to_vec(),
                kp: 20.0,
                kd: 2.0,
            })
        })
        .collect();
    let options = SystemOptions {
        posture,
        ..SystemOptions::default()
    };
    let (a, b) = coupled_equals_constrained(&case, options, 4);
    eprintln!("panda pair: max |Δv̇0| = {a:e}, max |Δf_int| = {b:e}");
}

/// Without the compensation the internal force is f_int minus the internal part of the arms' own
/// task-space dynamics h = M ẍ + C ẋ + g; v̇0 is unaffected.
#[test]
fn uncompensated_distribution_adds_arm_dynamics_to_internal_force() {
    let case = paper_pair();
    let options = SystemOptions {
        compensate_internal_force: false,
        ..SystemOptions::default()
    };
    let mut sys = system(&case, options);
    let mut plant = plant(&case);
    let qn = nominal_q(&case, &mut sys);
    let mut rng = Lcg(11);
    for _ in 0..4 {
        let s = random_state(&case, &mut sys, &qn, &mut rng);
        sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
        let u = DVector::from_vec(rng.vec(3, 5.0));
        let dist = sys.distribute(u.as_slice(), None).unwrap().clone();
        let (tau, nproj, f_ee) = (
            dist.joint_torques.clone(),
            sys.internal_projector(),
            dist.grasp_forces.clone(),
        );
        let m = sys.model();
        let vd = &m.omega_inv * &u + &m.upsilon;
        let xdd = &m.grasp_jacobian * &vd + &m.gdot_v0;
        let mut h = DVector::zeros(4);
        for i in 0..2 {
            let am = sys.arm_model(i);
            let hi = &am.mass * xdd.rows(2 * i, 2) + &am.bias + &am.gravity;
            h.rows_mut(2 * i, 2).copy_from(&hi);
        }
        let sol = plant
            .constrained_accelerations(&s.q, &s.qd, &s.x0, &s.v0, tau.as_slice(), &[0.0; 3])
            .unwrap();
        assert!(max_abs(&(&sol.vd0 - &vd)) < 1e-9);
        // λ = f_ee − h exactly.
        assert!(max_abs(&(&sol.grasp_forces - (&f_ee - &h))) < 1e-9);
        let expected_internal = &nproj * (DVector::zeros(4) - &h);
        assert!(max_abs(&(&nproj * &sol.grasp_forces - &expected_internal)) < 1e-9);
        assert!(
            expected_internal.norm() > 1e-3,
            "the arms' own dynamics do load the bar internally"
        );
    }
}

/// Task-space models against their definitions computed with nalgebra inverses, and the task-space
/// equation of motion against the joint-space one.
#[test]
fn task_space_models_match_definitions() {
    for case in [paper_pair(), three_arm(), ur5_pair(), panda_pair()] {
        let (mut sys, qn) = at_nominal(&case);
        let mut rng = Lcg(5);
        for _ in 0..4 {
            let s = random_state(&case, &mut sys, &qn, &mut rng);
            sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
            for (i, a) in sys.assembly().arms.iter().enumerate() {
                let am = sys.arm_model(i);
                let ws = sys.workspace(i);
                let (n, o) = (a.dof, a.joint_offset);
                // σ_min: the reported value is the exact one or a lower bound within √t of it.
                let exact = am.exact_sigma_min();
                assert!(
                    am.sigma_min <= exact * (1.0 + 1e-12),
                    "{} arm {i}: σ bound above σ_min",
                    case.name
                );
                assert!(am.sigma_min * (a.task_dim as f64).sqrt() >= exact * (1.0 - 1e-12));
                if am.sigma_min_exact {
                    assert!((am.sigma_min - exact).abs() < 1e-9 * exact.max(1e-3));
                }
                let qd = DVector::from_column_slice(&s.qd[o..o + n]);
                let mr = &ws.mass_matrix;
                let mrinv = mr.clone().try_inverse().unwrap();
                let j = &am.jacobian;
                let lambda = (j * &mrinv * j.transpose()).try_inverse().unwrap();
                let tol = 1e-9 * (1.0 + lambda.norm());
                assert!(
                    (&am.mass - &lambda).norm() < tol,
                    "{} arm {i}: M_i",
                    case.name
                );
                let jbar = &mrinv * j.transpose() * &lambda;
                let mu = jbar.transpose() * &ws.coriolis * &qd - &lambda * &am.jdot_qdot;
                assert!(
                    (&am.bias - &mu).norm() < 1e-9 * (1.0 + mu.norm()),
                    "{} arm {i}: μ",
                    case.name
                );
                let p = jbar.transpose() * &ws.gravity_torque;
                assert!(
                    (&am.gravity - &p).norm() < 1e-9 * (1.0 + p.norm()),
                    "{} arm {i}: p",
                    case.name
                );
                // Joint-space dynamics under τ = Jᵀ f + (I − Jᵀ J̄ᵀ) τ0 give Λ ẍ + μ + p = f.
                let f = DVector::from_vec(rng.vec(a.task_dim, 10.0));
                let tau0 = DVector::from_vec(rng.vec(n, 10.0));
                let tau = j.transpose() * &f + &am.null_projector() * &tau0;
                let qdd = &mrinv * (tau - &ws.coriolis * &qd - &ws.gravity_torque);
                let xdd = j * qdd + &am.jdot_qdot;
                let lhs = &am.mass * xdd + &am.bias + &am.gravity;
                assert!(
                    (lhs - &f).norm() < 1e-8 * (1.0 + f.norm()),
                    "{} arm {i}: task-space EOM",
                    case.name
                );
                if !am.redundant {
                    // Square: eq. 10 as corrected, C_i ẋ = C_i J q̇.
                    let jinv = j.clone().try_inverse().unwrap();
                    let ci =
                        jinv.transpose() * (&ws.coriolis - mr * &jinv * &am.jacobian_dot) * &jinv;
                    assert!(
                        (&am.coriolis - &ci).norm() < 1e-8 * (1.0 + ci.norm()),
                        "{} arm {i}: C_i",
                        case.name
                    );
                    assert!(
                        (&am.coriolis * (j * &qd) - &am.bias).norm() < 1e-8 * (1.0 + mu.norm())
                    );
                    assert!(am.null_projector().norm() == 0.0);
                } else {
                    assert!((&am.jacobian_inverse - &jbar).norm() < 1e-8 * (1.0 + jbar.norm()));
                }
            }
        }
    }
}

fn omega_at(
    sys: &mut CooperativeSystem,
    q: &[f64],
    qd: &[f64],
    x0: &ObjectPose,
    v0: &[f64],
) -> DMatrix<f64> {
    sys.update(q, qd, x0, v0).unwrap();
    sys.model().omega.clone()
}

/// Ω is symmetric positive definite, and Ω̇ − 2Ψ is skew-symmetric for square arms, planar and spatial
/// (world-frame twist): Ω̇ by central differences along (q̇, v0).
#[test]
fn omega_spd_and_omega_dot_minus_two_psi_skew() {
    for case in [paper_pair(), ur5_pair()] {
        let (mut sys, qn) = at_nominal(&case);
        let mut rng = Lcg(7);
        for _ in 0..6 {
            let s = random_state(&case, &mut sys, &qn, &mut rng);
            sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
            let om = sys.model().omega.clone();
            let psi = sys.model().psi.clone();
            assert!(
                (&om - om.transpose()).norm() < 1e-12 * om.norm(),
                "{}: Ω not symmetric",
                case.name
            );
            assert!(
                om.clone().symmetric_eigenvalues().min() > 0.0,
                "{}: Ω not positive definite",
                case.name
            );
            // Ψ v0 from the matrix equals the exact Ψ v0 on consistent states.
            let v0 = DVector::from_vec(s.v0.clone());
            assert!((&psi * &v0 - &sys.model().psi_v0).norm() < 1e-9 * (1.0 + psi.norm()));
            let h = 1e-6;
            let shift = |k: f64| {
                let q: Vec<f64> = s.q.iter().zip(&s.qd).map(|(a, b)| a + k * h * b).collect();
                (q, s.x0.integrate(&s.v0, k * h).unwrap())
            };
            let (qp, xp) = shift(1.0);
            let (qm, xm) = shift(-1.0);
            let omp = omega_at(&mut sys, &qp, &s.qd, &xp, &s.v0);
            let omm = omega_at(&mut sys, &qm, &s.qd, &xm, &s.v0);
            let omdot = (omp - omm) / (2.0 * h);
            let k = &omdot - &psi * 2.0;
            let sym = (&k + k.transpose()).norm();
            assert!(
                sym < 1e-6 * (1.0 + omdot.norm()),
                "{}: Ω̇ − 2Ψ not skew (|sym| = {sym:e}, |Ω̇| = {:e})",
                case.name,
                omdot.norm()
            );
        }
    }
}

/// The paper's object model: Ω = Gᵀ M G + M0 with the printed non-symmetric M0; the plant still agrees.
#[test]
fn paper_object_model_runs_through_both_routes() {
    let mut case = paper_pair();
    case.object =
        coop_system::Object::from_toml_file(repo().join("objects/paper_bar_paper_model.toml"))
            .unwrap();
    let (a, _) = coupled_equals_constrained(&case, SystemOptions::default(), 9);
    eprintln!("paper model: max |Δv̇0| = {a:e}");
}

/// Without the Ψ matrix (C_r q̇ from RNEA instead of the Coriolis matrix) every other term is the same.
#[test]
fn psi_matrix_off_changes_nothing_else() {
    for case in [paper_pair(), three_arm(), panda_pair()] {
        let mut with = system(&case, SystemOptions::default());
        let mut without = system(
            &case,
            SystemOptions {
                psi_matrix: false,
                ..SystemOptions::default()
            },
        );
        let qn = nominal_q(&case, &mut with);
        let mut rng = Lcg(13);
        for _ in 0..4 {
            let s = random_state(&case, &mut with, &qn, &mut rng);
            with.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
            without.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
            let (a, b) = (with.model(), without.model());
            for (x, y, what) in [
                (&a.psi_v0, &b.psi_v0, "Ψv0"),
                (&a.gamma, &b.gamma, "Γ"),
                (&a.upsilon, &b.upsilon, "Υ"),
            ] {
                assert!(
                    (x - y).norm() < 1e-10 * (1.0 + x.norm()),
                    "{}: {what}",
                    case.name
                );
            }
            assert!((&a.omega - &b.omega).norm() < 1e-12 * a.omega.norm());
            assert!(b.psi.norm() == 0.0 && a.psi.norm() > 0.0);
        }
    }
}

/// Off the constraint manifold the residuals are the grasp error (tip − grasp frame, from forward
/// kinematics) and J q̇ − G v0, arm by arm; `update_body_poses` gives forward_kinematics' link poses.
#[test]
fn residuals_and_body_poses_off_the_manifold() {
    use coop_dynamics::{forward_kinematics, Workspace};
    use coop_system::{grasp_error, grasp_world_pose};
    for case in [paper_pair(), three_arm(), ur5_pair(), panda_pair()] {
        let mut sys = system(&case, SystemOptions::default());
        assert!(sys.update_body_poses().is_err(), "before any update");
        let qn = nominal_q(&case, &mut sys);
        let mut rng = Lcg(29);
        let s = random_state(&case, &mut sys, &qn, &mut rng);
        let q: Vec<f64> = s.q.iter().map(|v| v + 0.05 * rng.next()).collect();
        let qd: Vec<f64> = s.qd.iter().map(|v| v + 0.3 * rng.next()).collect();
        sys.update(&q, &qd, &s.x0, &s.v0).unwrap();
        sys.update_body_poses().unwrap();
        let m = sys.model().clone();
        assert!(m.grasp_position_error.norm() > 1e-4, "{}", case.name);
        let v0 = DVector::from_vec(s.v0.clone());
        let gv = &m.grasp_jacobian * &v0;
        for (i, a) in sys.assembly().arms.iter().enumerate() {
            let (o, n, r, t) = (a.joint_offset, a.dof, a.task_offset, a.task_dim);
            let mut ws = Workspace::new(&a.chain);
            forward_kinematics(&a.chain, &mut ws, &q[o..o + n]).unwrap();
            let target = grasp_world_pose(&s.x0, &sys.grasp_frames()[i]);
            let mut e = vec![0.0; t];
            grasp_error(
                case.object.kind,
                a.grasp.kind,
                &ws.tip_pose,
                &target,
                &mut e,
            );
            let am = sys.arm_model(i);
            let jqd = &am.jacobian * DVector::from_column_slice(&qd[o..o + n]);
            for k in 0..t {
                let pe = (m.grasp_position_error[r + k] - e[k]).abs();
                assert!(pe < 1e-12, "{} arm {i}: position residual {k}", case.name);
                let ve = (m.grasp_velocity_error[r + k] - (jqd[k] - gv[r + k])).abs();
                assert!(ve < 1e-12, "{} arm {i}: velocity residual {k}", case.name);
            }
            let got = &sys.workspace(i).body_poses;
            for (b, (p, p0)) in got.iter().zip(&ws.body_poses).enumerate() {
                let err = (p.to_homogeneous() - p0.to_homogeneous()).amax();
                assert!(err < 1e-12, "{} arm {i}: body pose {b}", case.name);
            }
        }
    }
}
