//! Shared by `arm_terms.rs` and `plant_terms.rs`: the chains the one-pass functions are checked on
//! and the error measure.
#![allow(dead_code)]

use coop_dynamics::Chain;
use nalgebra::{Isometry3, Vector3};

/// The shipped arms and the mixed test chain (with a prismatic joint), each twice: base at a general
/// pose, and base translated only (whose rotation the algorithms skip); gravity off the axes.
pub fn chains() -> Vec<Chain> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    [
        ("robots/two_link.urdf", "base_link", "tool"),
        ("robots/ur5.urdf", "base_link", "tool0"),
        ("robots/panda.urdf", "panda_link0", "panda_hand"),
        ("tests/fixtures/urdf/mixed.urdf", "base_link", "tool"),
    ]
    .iter()
    .flat_map(|&(file, base, tip)| {
        let mut c = Chain::from_urdf_file(root.join(file), base, tip).unwrap();
        c.set_gravity(Vector3::new(0.3, -1.0, -9.7));
        let mut rotated = c.clone();
        rotated.set_base_pose(Isometry3::new(
            Vector3::new(0.4, -0.3, 0.8),
            Vector3::new(0.5, -0.7, 1.1),
        ));
        c.set_base_pose(Isometry3::translation(0.4, -0.3, 0.8));
        [rotated, c]
    })
    .collect()
}

/// max |a − b| / max(1, max |b|), over two equally long slices.
pub fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}
