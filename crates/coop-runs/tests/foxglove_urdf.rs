//! The robot descriptions a run publishes match its `/tf` (issue 16, item 4): for the two-link
//! pair, the two UR5s and Baxter's two arms (one URDF), every link each arm's description names
//! has a transform in `/tf` whose parents reach `world`, each joint's transform is the joint's
//! origin and motion at the logged position, and the moving links' composed transforms are the
//! chain's forward kinematics of the logged joint positions.

use std::collections::HashMap;
use std::path::Path;

use coop_dynamics::{forward_kinematics, Workspace};
use coop_log::topics;
use coop_runs::{run_scenario, RunOptions};
use coop_scenario::Scenario;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use crate::common;

/// `/tf` is written at f32 precision (docs/mcap.md): each number is within 6e-8 (relative) of
/// the f64 pose, and a link's world pose composes up to a dozen transforms of ~0.1–1 m.
const TF_TOLERANCE: f64 = 2e-6;

/// Runs `examples/<example>/common.toml` for 0.05 s (6 logged samples at 100 Hz) into a fresh
/// directory and returns the scenario and the directory.
fn short_run(example: &str) -> (Scenario, std::path::PathBuf) {
    let d = common::tmp(&format!("fox-{example}"));
    let common = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(example)
        .join("common.toml");
    let text = format!(
        "include = {:?}\nname = \"fox\"\n[simulation]\nduration = 0.05\n",
        common.display().to_string()
    );
    let p = d.join("fox.toml");
    std::fs::write(&p, text).unwrap();
    let s = Scenario::load(&p, None).unwrap();
    let out = run_scenario(
        &s,
        RunOptions {
            out_dir: Some(d.clone()),
            ..RunOptions::default()
        },
    )
    .unwrap();
    assert!(out.summary.ok, "{example}: the short run stopped early");
    (s, d)
}

/// One `/tf` message as child frame → (parent frame, transform).
fn transforms(msg: &serde_json::Value) -> HashMap<String, (String, Isometry3<f64>)> {
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    msg["transforms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            let (p, r) = (&t["translation"], &t["rotation"]);
            let iso = Isometry3::from_parts(
                Translation3::new(f(&p["x"]), f(&p["y"]), f(&p["z"])),
                UnitQuaternion::from_quaternion(Quaternion::new(
                    f(&r["w"]),
                    f(&r["x"]),
                    f(&r["y"]),
                    f(&r["z"]),
                )),
            );
            let child = t["child_frame_id"].as_str().unwrap().to_string();
            (
                child,
                (t["parent_frame_id"].as_str().unwrap().to_string(), iso),
            )
        })
        .collect()
}

/// The world pose of `frame` through its `/tf` parents; panics when a parent is missing or the
/// walk does not reach `world`.
fn world_pose(tf: &HashMap<String, (String, Isometry3<f64>)>, frame: &str) -> Isometry3<f64> {
    let mut pose = Isometry3::identity();
    let mut cur = frame.to_string();
    for _ in 0..=tf.len() {
        if cur == "world" {
            return pose;
        }
        let (parent, t) = tf
            .get(&cur)
            .unwrap_or_else(|| panic!("{frame}: frame {cur} has no transform in /tf"));
        pose = t * pose;
        cur = parent.clone();
    }
    panic!("{frame}: its /tf parents do not reach world");
}

fn assert_close(what: &str, got: &Isometry3<f64>, want: &Isometry3<f64>) {
    let dp = (got.translation.vector - want.translation.vector).norm();
    let dr = got.rotation.angle_to(&want.rotation);
    assert!(
        dp < TF_TOLERANCE && dr < TF_TOLERANCE,
        "{what}: /tf is {dp:.2e} m and {dr:.2e} rad from the forward kinematics"
    );
}

/// Checks every arm of the run in `dir`; returns the number of (link, sample) poses compared
/// with the forward kinematics.
fn check_descriptions_against_tf(s: &Scenario, dir: &Path) -> usize {
    let log = coop_log::read(dir.join("run.mcap")).unwrap();
    let tf_msgs = log.messages(topics::TF).unwrap();
    assert!(tf_msgs.len() >= 3, "{} /tf messages", tf_msgs.len());
    let mut compared = 0;
    for a in &s.arms {
        let topic = topics::robot_description(&a.name);
        let ch = log.channel(&topic).unwrap_or_else(|| panic!("no {topic}"));
        assert_eq!(ch.schema_name, "std_msgs/msg/String");
        let msgs = log.messages(&topic).unwrap();
        assert_eq!(msgs.len(), 1, "{topic}: one (latched) message");
        assert_eq!(msgs[0].log_time, 0, "{topic}: at t = 0");
        let robot = urdf_rs::read_from_string(msgs[0].value["data"].as_str().unwrap()).unwrap();
        let prefix = format!("{}/", a.name);
        assert!(robot
            .links
            .iter()
            .any(|l| l.name == format!("{prefix}{}", a.tip_link)));
        for j in &robot.joints {
            assert!(j.parent.link.starts_with(&prefix) && j.child.link.starts_with(&prefix));
        }
        let chain = coop_sim::setup::arm_chains(s, a).unwrap().nominal;
        let mut ws = Workspace::new(&chain);
        let states = log.messages(&topics::joint_state(&a.name)).unwrap();
        for tf_msg in [
            &tf_msgs[0],
            &tf_msgs[tf_msgs.len() / 2],
            tf_msgs.last().unwrap(),
        ] {
            let tf = transforms(&tf_msg.value);
            // Every link of the description: a transform whose parents reach world, under the
            // parent its joint names.
            for l in &robot.links {
                world_pose(&tf, &l.name);
            }
            let state = states
                .iter()
                .find(|m| m.log_time == tf_msg.log_time)
                .expect("a joint state at the /tf time");
            // Each joint's transform is what the description says: its origin, then its motion
            // at the logged position (joints off the chain, e.g. fingers, at zero).
            for j in &robot.joints {
                let (parent, t) = &tf[&j.child.link];
                assert_eq!(parent, &j.parent.link, "{}", j.name);
                let q = match chain.joint_names().contains(&j.name) {
                    true => state.value["position"][&j.name].as_f64().unwrap(),
                    false => 0.0,
                };
                let what = format!("{}: joint {} at {} ns", a.name, j.name, tf_msg.log_time);
                assert_close(&what, t, &coop_testkit::urdf::joint_transform(j, q));
            }
            // The moving links, base and tip: the forward kinematics of the logged q.
            let q: Vec<f64> = chain
                .joint_names()
                .iter()
                .map(|n| state.value["position"][n].as_f64().unwrap())
                .collect();
            forward_kinematics(&chain, &mut ws, &q).unwrap();
            for (link, want) in chain.body_link_names().iter().zip(&ws.body_poses) {
                let got = world_pose(&tf, &format!("{prefix}{link}"));
                assert_close(
                    &format!("{}/{link} at {} ns", a.name, tf_msg.log_time),
                    &got,
                    want,
                );
                compared += 1;
            }
            let tip = world_pose(&tf, &format!("{prefix}{}", a.tip_link));
            assert_close(&format!("{} tip", a.name), &tip, &ws.tip_pose);
            assert_close(
                &format!("{} base", a.name),
                &world_pose(&tf, &format!("{prefix}{}", a.base_link)),
                chain.base_pose(),
            );
            compared += 2;
        }
    }
    compared
}

#[test]
fn two_link_descriptions_match_tf() {
    let (s, d) = short_run("dual_two_link");
    let n = check_descriptions_against_tf(&s, &d);
    assert_eq!(
        n,
        2 * 3 * 4,
        "2 arms × 3 samples × (2 moving links + tip + base)"
    );
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn ur5_descriptions_match_tf() {
    let (s, d) = short_run("dual_arm_spatial");
    assert!(s.arms.iter().all(|a| a.urdf.ends_with("robots/ur5.urdf")));
    let n = check_descriptions_against_tf(&s, &d);
    assert_eq!(n, 2 * 3 * 8);
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn baxter_descriptions_match_tf() {
    let (s, d) = short_run("dual_arm_redundant");
    assert!(s
        .arms
        .iter()
        .all(|a| a.urdf.ends_with("robots/baxter.urdf")));
    let n = check_descriptions_against_tf(&s, &d);
    assert_eq!(n, 2 * 3 * 9);
    // One URDF, two arms: each description holds its own arm only (no link of the other arm).
    let log = coop_log::read(d.join("run.mcap")).unwrap();
    let left = &log.messages(&topics::robot_description("left")).unwrap()[0].value["data"];
    let left = urdf_rs::read_from_string(left.as_str().unwrap()).unwrap();
    assert!(left.links.iter().any(|l| l.name == "left/left_arm_mount"));
    assert!(!left.links.iter().any(|l| l.name.contains("right_")));
    let _ = std::fs::remove_dir_all(d);
}
