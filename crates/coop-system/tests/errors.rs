//! Typed errors: out-of-reach grasps, singular arms, unknown grasp names, task spaces larger than the
//! arm, grasps that leave the object free, bad inputs.

use crate::common;

use common::*;
use coop_system::InputError;
use coop_system::{
    ConstrainedPlant, CooperativeSystem, GraspSpec, ObjectPose, PlantOptions, SystemError,
    SystemOptions,
};
use nalgebra::Isometry3;

#[test]
fn out_of_reach_grasp_names_arm_and_grasp() {
    let case = paper_pair();
    let mut sys = system(&case, SystemOptions::default());
    // The two-link arms reach 0.6 m; put the bar 1 m above the bases.
    let e = sys
        .place_arms(&ObjectPose::planar(0.0, 1.0, 0.0), &case.q_guess)
        .unwrap_err();
    match &e {
        SystemError::OutOfReach {
            arm,
            grasp,
            residual,
            ..
        } => {
            assert_eq!(*arm, 0);
            assert_eq!(grasp, "left");
            assert!(*residual > 0.3, "residual {residual}");
        }
        other => panic!("expected OutOfReach, got {other}"),
    }
    assert!(e.to_string().contains("left"));
    // The plant's IK reports the same.
    let mut plant = plant(&case);
    assert!(matches!(
        plant.place_arms(&ObjectPose::planar(0.0, 1.0, 0.0), &case.q_guess),
        Err(SystemError::OutOfReach { arm: 0, .. })
    ));
}

#[test]
fn singular_arm_is_reported_not_turned_into_nan() {
    let case = paper_pair();
    let mut sys = system(&case, SystemOptions::default());
    // Arm 0 stretched (q2 = 0): its 2×2 Jacobian is singular.
    let q = [0.3, 0.0, 2.5, -1.2];
    let e = sys.update(&q, &[0.0; 4], &case.x0, &[0.0; 3]).unwrap_err();
    match e {
        SystemError::SingularArm {
            arm,
            sigma_min,
            bound,
        } => {
            assert_eq!(arm, 0);
            // σ_min from λ_min(J Jᵀ): round-off of order sqrt(ε)·|J| at an exact singularity.
            assert!(sigma_min < 1e-7, "{sigma_min}");
            assert_eq!(bound, 1e-3);
        }
        other => panic!("expected SingularArm, got {other}"),
    }
    // Near-singular: below a larger configured bound.
    let options = SystemOptions {
        singular_value_bound: 0.05,
        ..SystemOptions::default()
    };
    let mut sys = system(&case, options);
    let e = sys
        .update(&[0.3, 0.1, 2.5, -1.2], &[0.0; 4], &case.x0, &[0.0; 3])
        .unwrap_err();
    assert!(matches!(e, SystemError::SingularArm { arm: 0, .. }), "{e}");
    // distribute refuses to run on a failed update.
    assert!(matches!(
        sys.distribute(&[0.0; 3], None),
        Err(SystemError::NotUpdated)
    ));
}

#[test]
fn unknown_grasp_name() {
    let case = paper_pair();
    let e = CooperativeSystem::new(
        case.chains.clone(),
        case.object.clone(),
        vec![GraspSpec::point("left"), GraspSpec::point("middle")],
        SystemOptions::default(),
    )
    .unwrap_err();
    match &e {
        SystemError::UnknownGrasp {
            arm,
            grasp,
            available,
            ..
        } => {
            assert_eq!(*arm, 1);
            assert_eq!(grasp, "middle");
            assert!(available.contains("left") && available.contains("right"));
        }
        other => panic!("expected UnknownGrasp, got {other}"),
    }
}

#[test]
fn task_space_larger_than_joint_count() {
    let case = paper_pair();
    // A planar rigid grasp needs 3 task coordinates; the two-link arm has 2 joints.
    let e = ConstrainedPlant::new(
        case.chains.clone(),
        case.object.clone(),
        vec![GraspSpec::rigid("left"), GraspSpec::point("right")],
        PlantOptions::default(),
    )
    .unwrap_err();
    match e {
        SystemError::TaskSpaceTooLarge {
            arm, task_dim, dof, ..
        } => assert_eq!((arm, task_dim, dof), (0, 3, 2)),
        other => panic!("expected TaskSpaceTooLarge, got {other}"),
    }
}

#[test]
fn grasps_that_leave_the_object_free() {
    let case = paper_pair();
    // One point grasp cannot fix the bar's rotation: G is 2×3.
    let e = CooperativeSystem::new(
        vec![case.chains[0].clone()],
        case.object.clone(),
        vec![GraspSpec::point("left")],
        SystemOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            SystemError::GraspRankDeficient {
                rows: 2,
                cols: 3,
                rank: 2
            }
        ),
        "{e}"
    );
    // Arm and grasp counts must agree.
    let e = CooperativeSystem::new(
        case.chains.clone(),
        case.object.clone(),
        vec![GraspSpec::point("left")],
        SystemOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, SystemError::CountMismatch { .. }), "{e}");
}

#[test]
fn bad_inputs_are_typed_errors() {
    let case = paper_pair();
    let (mut sys, q) = at_nominal(&case);
    let e = sys
        .update(&q[..3], &[0.0; 4], &case.x0, &[0.0; 3])
        .unwrap_err();
    assert!(
        matches!(
            e,
            SystemError::Input(InputError::WrongLength {
                what: "q",
                got: 3,
                expected: 4
            })
        ),
        "{e}"
    );
    let mut qn = q.clone();
    qn[2] = f64::NAN;
    let e = sys.update(&qn, &[0.0; 4], &case.x0, &[0.0; 3]).unwrap_err();
    assert!(
        matches!(
            e,
            SystemError::Input(InputError::NotFinite {
                what: "q",
                index: 2,
                ..
            })
        ),
        "{e}"
    );
    let e = sys
        .update(
            &q,
            &[0.0; 4],
            &ObjectPose::Spatial(Isometry3::identity()),
            &[0.0; 3],
        )
        .unwrap_err();
    assert!(matches!(e, SystemError::WrongPoseKind { .. }), "{e}");
    let e = sys
        .update(
            &q,
            &[0.0; 4],
            &ObjectPose::planar(0.0, f64::INFINITY, 0.0),
            &[0.0; 3],
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            SystemError::Input(InputError::NotFinite {
                what: "x0",
                index: 1,
                ..
            })
        ),
        "{e}"
    );
    sys.update(&q, &[0.0; 4], &case.x0, &[0.0; 3]).unwrap();
    let e = sys.distribute(&[0.0, f64::NAN, 0.0], None).unwrap_err();
    assert!(
        matches!(
            e,
            SystemError::Input(InputError::NotFinite {
                what: "u",
                index: 1,
                ..
            })
        ),
        "{e}"
    );
    assert!(sys.set_internal_force(&[0.0; 3]).is_err());
    let options = SystemOptions {
        load_share: Some(vec![1.0, 0.0]),
        ..SystemOptions::default()
    };
    assert!(CooperativeSystem::new(
        case.chains.clone(),
        case.object.clone(),
        case.grasps.clone(),
        options
    )
    .is_err());
    let mut plant = plant(&case);
    let e = plant
        .constrained_accelerations(&q, &[0.0; 4], &case.x0, &[0.0; 3], &[0.0; 3], &[0.0; 3])
        .unwrap_err();
    assert!(
        matches!(
            e,
            SystemError::Input(InputError::WrongLength { what: "tau", .. })
        ),
        "{e}"
    );
}
