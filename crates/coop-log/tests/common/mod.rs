//! The layout the coop-log tests log: a planar pair of two-link arms (`left`, `right`) with an
//! observer, as the paper's dual two-link case.

#![allow(dead_code)] // each test crate uses its own subset

use coop_log::{planar_isometry, ArmSpec, ObjectSpace, RunLayout, RunLog};

pub fn two_arm_layout() -> RunLayout {
    let arm = |name: &str| {
        ArmSpec::serial(
            name,
            &["joint1", "joint2"],
            &["base_link", "link1", "link2", "tool"],
            ObjectSpace::Planar.grasp_force_names(false),
        )
    };
    RunLayout {
        space: ObjectSpace::Planar,
        arms: vec![arm("left"), arm("right")],
        observer: true,
        object_size: [0.3, 0.05, 0.05],
        contacts: Vec::new(),
    }
}

/// Logs step `k` (1 ms apart) on every channel of [`two_arm_layout`] but the events: the object
/// moves as (sin s, cos s, s) with s = k·1e-3 and the arms' frames follow a two-link pose. `poses`
/// is the caller's buffer (cleared here), so that a step allocates nothing once it has grown.
pub fn log_step(log: &mut RunLog, k: u64, poses: &mut Vec<nalgebra::Isometry3<f64>>) {
    let t = k * 1_000_000;
    let s = k as f64 * 1e-3;
    let v = [s.sin(), s.cos(), s];
    log.object_pose(t, &v).unwrap();
    log.object_velocity(t, &v).unwrap();
    log.reference(t, &v, &v, &v).unwrap();
    log.tracking_error(t, &v, &v).unwrap();
    log.control(t, &v, &v, &v, &v).unwrap();
    log.sigma(t, &v).unwrap();
    log.observer(t, &v, &v).unwrap();
    for arm in 0..2 {
        log.joint_state(t, arm, &v[..2], &v[..2], &v[..2]).unwrap();
    }
    log.grasp_forces(t, &[1.0, 2.0, 3.0, 4.0]).unwrap();
    log.internal_forces(t, &[1.0, 0.0, -1.0, 0.0]).unwrap();
    poses.clear();
    poses.push(planar_isometry(v[0], v[1], s));
    for bx in [0.0, 0.6] {
        let b = planar_isometry(bx, 0.0, 0.0);
        let l1 = b * planar_isometry(0.0, 0.0, s);
        let l2 = l1 * planar_isometry(0.3, 0.0, -s);
        poses.extend([b, l1, l2, l2 * planar_isometry(0.3, 0.0, 0.0)]);
    }
    log.frames(t, poses).unwrap();
}
