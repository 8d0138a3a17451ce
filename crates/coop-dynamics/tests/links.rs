//! `ChainLinks`: every link's world pose is its URDF parent's pose times the joint's origin and
//! motion (moving path joints at the chain's q, every other joint at zero), and the chain's own
//! links are exactly the forward kinematics' poses.

use coop_dynamics::{forward_kinematics, Chain, ChainLinks, Workspace};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

fn repo() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn check(file: &str, base: &str, tip: &str, expected_links: usize) {
    let path = repo().join("robots").join(file);
    let mut chain = Chain::from_urdf_file(&path, base, tip).unwrap();
    chain.set_base_pose(Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 0.1),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7),
    ));
    let links = ChainLinks::from_urdf_file(&path, base, tip).unwrap();
    assert_eq!(links.len(), expected_links, "{file}");
    let robot = urdf_rs::read_file(&path).unwrap();
    let q: Vec<f64> = (0..chain.dof()).map(|i| 0.3 + 0.17 * i as f64).collect();
    let mut ws = Workspace::new(&chain);
    forward_kinematics(&chain, &mut ws, &q).unwrap();
    let mut poses = vec![Isometry3::identity(); links.len()];
    links.world_poses(&chain, &ws, &mut poses).unwrap();

    let names = links.names();
    assert_eq!(names[0], base);
    assert_eq!(
        poses[0],
        *chain.base_pose(),
        "{file}: the base link at the base pose"
    );
    let q_of = |joint: &str| {
        chain
            .joint_names()
            .iter()
            .position(|n| n == joint)
            .map(|i| q[i])
    };
    for (i, parent) in links.parents().iter().enumerate().skip(1) {
        let p = parent.unwrap();
        let j = robot
            .joints
            .iter()
            .find(|j| j.child.link == names[i])
            .unwrap();
        assert_eq!(j.parent.link, names[p], "{file}: {}'s parent", names[i]);
        let want = coop_testkit::urdf::joint_transform(j, q_of(&j.name).unwrap_or(0.0));
        let got = poses[p].inv_mul(&poses[i]);
        let dp = (got.translation.vector - want.translation.vector).norm();
        let dr = got.rotation.angle_to(&want.rotation);
        assert!(
            dp < 1e-12 && dr < 1e-12,
            "{file}: {} ({dp:.1e} m, {dr:.1e} rad)",
            j.name
        );
    }
    let chain_links = links.chain_indices();
    assert_eq!(
        chain_links.len(),
        chain.dof()
            + 1
            + usize::from(chain.body_link_names().last().map(String::as_str) != Some(tip))
    );
    for (b, link) in chain.body_link_names().iter().enumerate() {
        let i = names.iter().position(|n| n == link).unwrap();
        assert_eq!(chain_links[b + 1], i);
        assert_eq!(
            poses[i], ws.body_poses[b],
            "{file}: {link} is the forward kinematics' pose"
        );
    }
    let t = *chain_links.last().unwrap();
    assert_eq!(names[t], tip);
    let dp = (poses[t].translation.vector - ws.tip_pose.translation.vector).norm();
    let dr = poses[t].rotation.angle_to(&ws.tip_pose.rotation);
    assert!(
        dp < 1e-12 && dr < 1e-12,
        "{file}: tip ({dp:.1e} m, {dr:.1e} rad)"
    );
}

#[test]
fn link_poses_follow_the_urdf_joints() {
    check("two_link.urdf", "base_link", "tool", 4);
    // base_link, six moving links, ee_link and tool0 (not `world` above the base, nor `base`).
    check("ur5.urdf", "base_link", "tool0", 9);
    check("panda.urdf", "panda_link0", "panda_hand_tcp", 13);
    // The left arm from the torso: its mount, arm, hand, sensors, gripper and fingers.
    check("baxter.urdf", "torso", "left_gripper", 23);
}

#[test]
fn world_poses_refuse_a_wrong_buffer_or_chain() {
    let path = repo().join("robots/ur5.urdf");
    let chain = Chain::from_urdf_file(&path, "base_link", "tool0").unwrap();
    let links = ChainLinks::from_urdf_file(&path, "base_link", "tool0").unwrap();
    let ws = Workspace::new(&chain);
    let mut short = vec![Isometry3::identity(); links.len() - 1];
    let e = links
        .world_poses(&chain, &ws, &mut short)
        .unwrap_err()
        .to_string();
    assert!(e.contains("link poses"), "{e}");
    let other = Chain::from_urdf_file(&path, "base_link", "wrist_1_link").unwrap();
    let ws = Workspace::new(&other);
    let mut out = vec![Isometry3::identity(); links.len()];
    assert!(links.world_poses(&other, &ws, &mut out).is_err());
}
