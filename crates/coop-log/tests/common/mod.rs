//! The layout the coop-log tests log: a planar pair of two-link arms (`left`, `right`) with an
//! observer, as the paper's dual two-link case.

use coop_log::{ArmSpec, ObjectSpace, RunLayout};

pub fn two_arm_layout() -> RunLayout {
    let arm = |name: &str| ArmSpec {
        name: name.into(),
        joints: vec!["joint1".into(), "joint2".into()],
        links: vec![
            "base_link".into(),
            "link1".into(),
            "link2".into(),
            "tool".into(),
        ],
        grasp_force: ObjectSpace::Planar
            .grasp_force_names(false)
            .iter()
            .map(|s| s.to_string())
            .collect(),
    };
    RunLayout {
        space: ObjectSpace::Planar,
        arms: vec![arm("left"), arm("right")],
        observer: true,
        object_size: [0.3, 0.05, 0.05],
    }
}
