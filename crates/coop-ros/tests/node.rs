//! The node over DDS (loopback) against the Rust fake robot of tests/common: in lockstep its
//! commands are CooperativeController's torques for the states the robot sent, joint by joint in
//! the URDF chain's order; bad inputs stop it with an error naming what and where.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use coop_ros::{run_node, NodeOptions, TorqueLimits, Trigger};

use crate::common;

#[test]
fn lockstep_commands_equal_cooperative_controllers_torques() {
    let s = coop_scenario::Scenario::load(common::example("dual_two_link"), Some("ftismc_tuned"))
        .unwrap();
    let domain = common::domain();
    let steps = 300;
    let stop = Arc::new(AtomicBool::new(false));
    let robot = {
        let (s, stop) = (s.clone(), Arc::clone(&stop));
        std::thread::spawn(move || common::lockstep(s, domain, steps, stop))
    };
    let report = run_node(
        &s,
        NodeOptions {
            domain_id: domain,
            trigger: Trigger::JointStates,
            duration: Some(steps as f64 * 1e-3),
            watchdog_periods: 5000,
            torque_limits: TorqueLimits::None,
            ..NodeOptions::default()
        },
    )
    .unwrap();
    let got = robot.join().unwrap();
    assert!(
        report.error.is_none() && report.watchdog.is_none(),
        "{report:?}"
    );
    assert_eq!(report.periods, steps as u64);
    // The same states through CooperativeController in process.
    let mut sim = coop_sim::Simulation::new(&s).unwrap();
    let mut ctl = coop_sim::CooperativeController::new(&s).unwrap();
    for (k, cmd) in got.iter().enumerate() {
        let want = ctl
            .step(sim.time(), sim.joint_positions(), sim.joint_velocities())
            .unwrap();
        let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for (g, w) in cmd.iter().zip(want) {
            assert!(
                (g - w).abs() <= 1e-12 * scale,
                "step {k}: {cmd:?} vs {want:?}"
            );
        }
        assert_eq!(cmd.len(), want.len());
        sim.step().unwrap();
    }
}

#[test]
fn a_missing_joint_stops_the_node_naming_it() {
    let s = coop_scenario::Scenario::load(common::example("dual_two_link"), None).unwrap();
    let domain = common::domain();
    let stop = Arc::new(AtomicBool::new(false));
    let robot = {
        let (s, stop) = (s.clone(), Arc::clone(&stop));
        std::thread::spawn(move || common::free_running(s, domain, stop, Some("joint2".into())))
    };
    let report = run_node(
        &s,
        NodeOptions {
            domain_id: domain,
            duration: Some(5.0),
            wait_timeout: 10.0,
            ..NodeOptions::default()
        },
    )
    .unwrap();
    stop.store(true, Ordering::Relaxed);
    robot.join().unwrap();
    let e = report.error.expect("an error");
    assert!(
        // Either arm's message may be read first.
        e.contains("no joint `joint2`") && e.contains("/joint_states`: "),
        "{e}"
    );
    assert_eq!(report.stop_reason, "error");
    assert_eq!(report.periods, 0);
}

#[test]
fn no_joint_state_is_an_error_naming_the_topics() {
    let s = coop_scenario::Scenario::load(common::example("dual_two_link"), None).unwrap();
    let report = run_node(
        &s,
        NodeOptions {
            domain_id: common::domain(),
            wait_timeout: 0.3,
            ..NodeOptions::default()
        },
    )
    .unwrap();
    let e = report.error.expect("an error");
    assert!(
        e.contains("no JointState within 0.3 s")
            && e.contains("arm `left` on `/left/joint_states`")
            && e.contains("`/right/joint_states`"),
        "{e}"
    );
}

#[test]
fn bad_topic_patterns_are_refused() {
    let s = coop_scenario::Scenario::load(common::example("dual_two_link"), None).unwrap();
    for (pattern, want) in [
        ("/joint_states", "has no `{arm}`"),
        ("{arm}/js", "not a ROS 2 topic name"),
        ("/{arm}//js", "not a ROS 2 topic name"),
    ] {
        let e = run_node(
            &s,
            NodeOptions {
                joint_state_topic: pattern.into(),
                ..NodeOptions::default()
            },
        )
        .unwrap_err();
        assert!(e.contains(want), "{pattern}: {e}");
    }
}
