//! Tangent-space error kinematics: `ė` is the exact derivative of `e` and `ë = H v̇0 + h`, checked by
//! central differences at rotation errors near π; planar θ wrapping; SO(3) identities (proptest).

use coop_control::math::{exp_quat, left_jacobian, left_jacobian_inv, log_quat};
use coop_control::*;
use nalgebra::{Isometry3, Matrix3, SVector, Translation3, UnitQuaternion, Vector3, Vector6};
use proptest::prelude::*;

/// Object motion: `R(t) = Exp(n1 θ1) Exp(n2 θ2) R_c`, `p(t)` smooth; returns pose, twist, twist rate.
fn object(t: f64, rc: &UnitQuaternion<f64>) -> (Isometry3<f64>, Vector6<f64>, Vector6<f64>) {
    let n1 = Vector3::new(0.3, 0.4, 0.866).normalize();
    let n2 = Vector3::new(-0.7, 0.1, 0.2).normalize();
    let (th1, th1d, th1dd) = (
        0.1 * (1.3 * t).sin(),
        0.13 * (1.3 * t).cos(),
        -0.169 * (1.3 * t).sin(),
    );
    let (th2, th2d, th2dd) = (0.08 * t * t, 0.16 * t, 0.16);
    let a = exp_quat(&(n1 * th1));
    let b = exp_quat(&(n2 * th2));
    let r = a * b * rc;
    let w1 = n1 * th1d;
    let w2 = a * (n2 * th2d);
    let w = w1 + w2;
    let wdot = n1 * th1dd + w1.cross(&w2) + a * (n2 * th2dd);
    let p = Vector3::new(t.sin(), 0.5 * t * t, -t);
    let pd = Vector3::new(t.cos(), t, -1.0);
    let pdd = Vector3::new(-t.sin(), 1.0, 0.0);
    let pose = Isometry3::from_parts(Translation3::from(p), r);
    let v = Vector6::new(pd.x, pd.y, pd.z, w.x, w.y, w.z);
    let vd = Vector6::new(pdd.x, pdd.y, pdd.z, wdot.x, wdot.y, wdot.z);
    (pose, v, vd)
}

fn reference() -> SpatialTrajectory {
    SpatialTrajectory::new(&SpatialTrajectoryConfig::Sinusoid {
        offset: [0.1, 0.0, 0.0],
        amplitude: [0.2, 0.1, 0.3],
        frequency: [0.5, 0.9, 0.3],
        phase: [0.0, 1.0, 0.0],
        rotation: [0.2, -0.1, 0.0],
        rotation_axis: [0.0, 1.0, 1.0],
        rotation_amplitude: 0.4,
        rotation_frequency: 0.8,
        rotation_phase: 0.3,
    })
    .unwrap()
}

fn ek_at(
    t: f64,
    rc: &UnitQuaternion<f64>,
    traj: &SpatialTrajectory,
) -> (ErrorKinematics<6>, Vector6<f64>) {
    let (pose, v, vd) = object(t, rc);
    let r = traj.sample(t).unwrap();
    (pose.error_kinematics(&v, &r), vd)
}

#[test]
fn spatial_error_derivatives_match_finite_differences_near_pi() {
    let traj = reference();
    let h = 1e-5;
    let mut checked = 0;
    // Base rotations putting the error angle between about 2.6 and 3.1 rad.
    for (k, angle) in [2.7, 2.95, 3.05, 3.1].iter().enumerate() {
        let rc = exp_quat(&(Vector3::new(0.2, -0.5, 0.84).normalize() * *angle))
            * exp_quat(&Vector3::new(0.2, -0.1, 0.0));
        for &t in &[0.1, 0.37 + 0.1 * k as f64, 0.9] {
            let (ek, vd) = ek_at(t, &rc, &traj);
            let th = ek.e.fixed_rows::<3>(3).norm();
            if !(2.5..3.13).contains(&th) {
                continue;
            }
            let (ep, _) = ek_at(t + h, &rc, &traj);
            let (em, _) = ek_at(t - h, &rc, &traj);
            let fd_e = (ep.e - em.e) / (2.0 * h);
            let fd_edot = (ep.e_dot - em.e_dot) / (2.0 * h);
            let pred_eddot = ek.h_matrix() * vd + ek.h_vec;
            assert!((ek.apply_h(&vd) - ek.h_matrix() * vd).amax() < 1e-14);
            let err1 = (fd_e - ek.e_dot).amax();
            let err2 = (fd_edot - pred_eddot).amax();
            assert!(err1 < 1e-6, "angle {th}: ė mismatch {err1}");
            assert!(err2 < 1e-5, "angle {th}: ë mismatch {err2}");
            // H⁻¹ is the inverse of H.
            assert!(
                (ek.h_matrix() * ek.h_inv_matrix() - nalgebra::SMatrix::<f64, 6, 6>::identity())
                    .amax()
                    < 1e-9
            );
            checked += 1;
        }
    }
    assert!(checked >= 8, "only {checked} samples near pi");
}

#[test]
fn spatial_error_is_the_rotation_vector_of_r_rd_transpose() {
    let rd = exp_quat(&Vector3::new(0.1, 0.2, -0.3));
    let phi = Vector3::new(-1.0, 2.0, 0.5).normalize() * 3.1;
    let r = exp_quat(&phi) * rd;
    let pose = Isometry3::from_parts(Translation3::new(1.0, 2.0, 3.0), r);
    let refs = ReferenceSample {
        pose: Isometry3::from_parts(Translation3::new(0.5, 2.0, 2.0), rd),
        velocity: SVector::<f64, 6>::zeros(),
        acceleration: SVector::<f64, 6>::zeros(),
    };
    let ek = pose.error_kinematics(&SVector::zeros(), &refs);
    assert!((ek.e - Vector6::new(0.5, 0.0, 1.0, phi.x, phi.y, phi.z)).amax() < 1e-12);
}

#[test]
fn planar_theta_error_is_wrapped() {
    let x0 = Vector3::new(0.0, 0.0, 3.0);
    let refs = ReferenceSample {
        pose: Vector3::new(0.0, 0.0, -3.0),
        velocity: Vector3::zeros(),
        acceleration: Vector3::new(1.0, 2.0, 3.0),
    };
    let ek = x0.error_kinematics(&Vector3::new(0.1, 0.2, 0.3), &refs);
    assert!((ek.e.z - (6.0 - std::f64::consts::TAU)).abs() < 1e-12);
    assert_eq!(ek.e_dot, Vector3::new(0.1, 0.2, 0.3));
    assert_eq!(ek.h_vec, -refs.acceleration);
    assert!(ek.block.is_none());
}

proptest! {
    #[test]
    fn so3_log_exp_and_jacobians(x in -1.0f64..1.0, y in -1.0f64..1.0, z in -1.0f64..1.0, th in 0.0f64..3.13) {
        let n = Vector3::new(x, y, z);
        prop_assume!(n.norm() > 1e-3);
        let phi = n.normalize() * th;
        let back = log_quat(&exp_quat(&phi));
        prop_assert!((back - phi).norm() < 1e-9);
        let p = left_jacobian(&phi) * left_jacobian_inv(&phi);
        prop_assert!((p - Matrix3::identity()).norm() < 1e-8 * (1.0 + left_jacobian_inv(&phi).norm()));
        // J_l(φ) φ = φ (the rotation axis is fixed by both).
        prop_assert!((left_jacobian(&phi) * phi - phi).norm() < 1e-12);
    }
}
