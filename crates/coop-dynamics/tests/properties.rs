//! Identities of the rigid-body algorithms (proptest), on the shipped arms and the mixed test
//! chain (prismatic, continuous, fixed mid-chain, skew axes, lumped branches), with the base
//! placed at a general pose in the world.
use std::sync::OnceLock;

use coop_dynamics::{
    aba, coriolis_matrix, crba, forward_kinematics, gravity, jacobian, jacobian_dot,
    nonlinear_effects, rnea, Chain, Workspace,
};
use nalgebra::{DMatrix, DVector, Isometry3, Vector3};
use proptest::prelude::*;

fn chains() -> &'static Vec<(&'static str, Chain)> {
    static CHAINS: OnceLock<Vec<(&'static str, Chain)>> = OnceLock::new();
    CHAINS.get_or_init(|| {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let specs = [
            ("two_link", "robots/two_link.urdf", "base_link", "tool"),
            ("ur5", "robots/ur5.urdf", "base_link", "tool0"),
            ("panda", "robots/panda.urdf", "panda_link0", "panda_hand"),
            (
                "mixed",
                "tests/fixtures/urdf/mixed.urdf",
                "base_link",
                "tool",
            ),
        ];
        specs
            .iter()
            .map(|&(name, file, base, tip)| {
                let mut c = Chain::from_urdf_file(root.join(file), base, tip).unwrap();
                c.set_base_pose(Isometry3::new(
                    Vector3::new(0.4, -0.3, 0.8),
                    Vector3::new(0.5, -0.7, 1.1),
                ));
                c.set_gravity(Vector3::new(0.3, -1.0, -9.7));
                (name, c)
            })
            .collect()
    })
}

/// max |a − b| / max(1, max |b|)
fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    (a - b).iter().fold(0.0f64, |m, x| m.max(x.abs())) / scale
}

fn col(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_column_slice(v.len(), 1, v)
}

fn state() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Vec<f64>)> {
    let v = |r: f64| prop::collection::vec(-r..r, 7);
    (v(1.5), v(1.0), v(1.0))
}

fn moved(q: &[f64], dir: &[f64], eps: f64) -> Vec<f64> {
    q.iter().zip(dir).map(|(a, b)| a + eps * b).collect()
}

/// Step of the finite differences.
const H: f64 = 1e-4;

/// d/dt f(q + t q̇) at t = 0 by the fourth-order central difference
/// (−f(2h) + 8 f(h) − 8 f(−h) + f(−2h)) / 12h: truncation ~h⁴, rounding ~1e-16/h.
fn derivative(q: &[f64], qd: &[f64], mut f: impl FnMut(&[f64]) -> DMatrix<f64>) -> DMatrix<f64> {
    let p2 = f(&moved(q, qd, 2.0 * H));
    let p1 = f(&moved(q, qd, H));
    let m1 = f(&moved(q, qd, -H));
    let m2 = f(&moved(q, qd, -2.0 * H));
    ((p1 - m1) * 8.0 - p2 + m2) / (12.0 * H)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    #[test]
    fn mass_matrix_is_symmetric_positive_definite((q, _, _) in state()) {
        for (name, chain) in chains() {
            let n = chain.dof();
            let mut ws = Workspace::new(chain);
            crba(chain, &mut ws, &q[..n]).unwrap();
            let m = ws.mass_matrix.clone();
            prop_assert_eq!(&m, &m.transpose(), "{} M not symmetric", name);
            prop_assert!(m.clone().cholesky().is_some(), "{} M not positive definite", name);
        }
    }

    #[test]
    fn rnea_is_m_qdd_plus_c_qd_plus_g((q, qd, qdd) in state()) {
        for (name, chain) in chains() {
            let n = chain.dof();
            let (q, qd, qdd) = (&q[..n], &qd[..n], &qdd[..n]);
            let mut ws = Workspace::new(chain);
            rnea(chain, &mut ws, q, qd, qdd).unwrap();
            crba(chain, &mut ws, q).unwrap();
            coriolis_matrix(chain, &mut ws, q, qd).unwrap();
            gravity(chain, &mut ws, q).unwrap();
            nonlinear_effects(chain, &mut ws, q, qd).unwrap();
            let tau = col(ws.tau.as_slice());
            let model = &ws.mass_matrix * col(qdd) + &ws.coriolis * col(qd) + col(ws.gravity_torque.as_slice());
            prop_assert!(rel_err(&model, &tau) < 1e-12, "{} rnea vs M qdd + C qd + G: {:e}", name, rel_err(&model, &tau));
            let nle = &ws.coriolis * col(qd) + col(ws.gravity_torque.as_slice());
            prop_assert!(rel_err(&nle, &col(ws.nonlinear.as_slice())) < 1e-12, "{} nonlinear effects", name);
            // G is RNEA at rest.
            let zeros = vec![0.0; n];
            rnea(chain, &mut ws, q, &zeros, &zeros).unwrap();
            prop_assert!(rel_err(&col(ws.gravity_torque.as_slice()), &col(ws.tau.as_slice())) < 1e-12, "{} G", name);
        }
    }

    #[test]
    fn mdot_minus_2c_is_skew((q, qd, _) in state()) {
        for (name, chain) in chains() {
            let n = chain.dof();
            let (q, qd) = (&q[..n], &qd[..n]);
            let mut ws = Workspace::new(chain);
            let mdot = derivative(q, qd, |x| {
                crba(chain, &mut ws, x).unwrap();
                ws.mass_matrix.clone()
            });
            coriolis_matrix(chain, &mut ws, q, qd).unwrap();
            let c = ws.coriolis.clone();
            let nmat = &mdot - &c * 2.0;
            let skew_err = rel_err(&(&nmat + nmat.transpose()), &DMatrix::zeros(n, n));
            prop_assert!(skew_err < 1e-9, "{} Ṁ − 2C not skew: {:e}", name, skew_err);
        }
    }

    #[test]
    fn aba_inverts_rnea((q, qd, qdd) in state()) {
        for (name, chain) in chains() {
            let n = chain.dof();
            let (q, qd, qdd) = (&q[..n], &qd[..n], &qdd[..n]);
            let mut ws = Workspace::new(chain);
            rnea(chain, &mut ws, q, qd, qdd).unwrap();
            let tau = ws.tau.as_slice().to_vec();
            aba(chain, &mut ws, q, qd, &tau).unwrap();
            let err = rel_err(&col(ws.qdd.as_slice()), &col(qdd));
            prop_assert!(err < 1e-9, "{} aba(rnea(qdd)) != qdd: {:e}", name, err);
            // And agrees with M⁻¹(τ − C q̇ − G).
            crba(chain, &mut ws, q).unwrap();
            nonlinear_effects(chain, &mut ws, q, qd).unwrap();
            let rhs = DVector::from_column_slice(&tau) - &ws.nonlinear;
            let solved = ws.mass_matrix.clone().cholesky().unwrap().solve(&rhs);
            let err = rel_err(&col(ws.qdd.as_slice()), &col(solved.as_slice()));
            prop_assert!(err < 1e-9, "{} aba vs M⁻¹(τ − C q̇ − G): {:e}", name, err);
        }
    }

    #[test]
    fn jacobian_matches_finite_differences((q, qd, _) in state()) {
        for (name, chain) in chains() {
            let n = chain.dof();
            let (q, qd) = (&q[..n], &qd[..n]);
            let mut ws = Workspace::new(chain);
            forward_kinematics(chain, &mut ws, q).unwrap();
            let at = ws.tip_pose;
            // Position and the rotation vector of R(t) R(0)ᵀ (smooth near t = 0).
            let fd = derivative(q, qd, |x| {
                forward_kinematics(chain, &mut ws, x).unwrap();
                let p = ws.tip_pose.translation.vector;
                let w = (ws.tip_pose.rotation * at.rotation.inverse()).scaled_axis();
                DMatrix::from_column_slice(6, 1, &[p.x, p.y, p.z, w.x, w.y, w.z])
            });
            jacobian(chain, &mut ws, q).unwrap();
            let jv = &ws.jacobian * col(qd);
            let err = rel_err(&jv, &fd);
            prop_assert!(err < 1e-9, "{} J q̇ vs finite differences: {:e}", name, err);
        }
    }

    #[test]
    fn jacobian_dot_matches_finite_differences((q, qd, _) in state()) {
        for (name, chain) in chains() {
            let n = chain.dof();
            let (q, qd) = (&q[..n], &qd[..n]);
            let mut ws = Workspace::new(chain);
            let jdot_fd = derivative(q, qd, |x| {
                jacobian(chain, &mut ws, x).unwrap();
                ws.jacobian.clone()
            });
            jacobian_dot(chain, &mut ws, q, qd).unwrap();
            let err = rel_err(&ws.jacobian_dot, &jdot_fd);
            prop_assert!(err < 1e-9, "{} J̇ vs finite differences: {:e}", name, err);
            let jdqd = &ws.jacobian_dot * col(qd);
            let err = rel_err(&col(ws.jdot_qdot.as_slice()), &jdqd);
            prop_assert!(err < 1e-12, "{} J̇q̇ vs J̇ q̇: {:e}", name, err);
        }
    }

    #[test]
    fn base_pose_rotates_outputs_and_gravity((q, qd, qdd) in state()) {
        for (name, placed) in chains() {
            let n = placed.dof();
            let (q, qd, qdd) = (&q[..n], &qd[..n], &qdd[..n]);
            // The same chain at the identity pose, with gravity expressed in its base frame.
            let mut local = placed.clone();
            local.set_base_pose(Isometry3::identity());
            local.set_gravity(placed.base_pose().rotation.inverse() * placed.gravity());
            let mut wa = Workspace::new(placed);
            let mut wb = Workspace::new(&local);
            rnea(placed, &mut wa, q, qd, qdd).unwrap();
            rnea(&local, &mut wb, q, qd, qdd).unwrap();
            prop_assert!(rel_err(&col(wa.tau.as_slice()), &col(wb.tau.as_slice())) < 1e-12, "{} tau", name);
            jacobian(placed, &mut wa, q).unwrap();
            jacobian(&local, &mut wb, q).unwrap();
            let pose = placed.base_pose() * wb.tip_pose;
            prop_assert!((pose.translation.vector - wa.tip_pose.translation.vector).norm() < 1e-12, "{} pose", name);
            prop_assert!(pose.rotation.angle_to(&wa.tip_pose.rotation) < 1e-12, "{} pose rotation", name);
            let r = placed.base_pose().rotation.to_rotation_matrix();
            for i in 0..n {
                let lin = r * Vector3::new(wb.jacobian[(0, i)], wb.jacobian[(1, i)], wb.jacobian[(2, i)]);
                let ang = r * Vector3::new(wb.jacobian[(3, i)], wb.jacobian[(4, i)], wb.jacobian[(5, i)]);
                for k in 0..3 {
                    prop_assert!((lin[k] - wa.jacobian[(k, i)]).abs() < 1e-12, "{} J lin", name);
                    prop_assert!((ang[k] - wa.jacobian[(k + 3, i)]).abs() < 1e-12, "{} J ang", name);
                }
            }
            // Body poses are world poses too.
            forward_kinematics(&local, &mut wb, q).unwrap();
            forward_kinematics(placed, &mut wa, q).unwrap();
            for i in 0..n {
                let p = placed.base_pose() * wb.body_poses[i];
                prop_assert!((p.translation.vector - wa.body_poses[i].translation.vector).norm() < 1e-12);
            }
        }
    }
}
