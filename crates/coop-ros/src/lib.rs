//! coop-ros: coop's cooperative controller as a ROS 2 node (`coop ros SCENARIO`), in pure Rust —
//! DDS through RustDDS with ROS 2's topic and type naming (`rt/<topic>`,
//! `sensor_msgs::msg::dds_::JointState_`) and CDR, so no ROS install is needed to build, run or
//! test it (docs/ros2.md).
//!
//! Every control period the node takes each arm's latest `sensor_msgs/JointState` (joints by
//! name, in the URDF chain's order), optionally the object's `PoseStamped` + `TwistStamped`,
//! steps [`coop_sim::CooperativeController`], applies the torque limits and publishes each arm's
//! `std_msgs/Float64MultiArray` effort command, the object estimate on `/tf` and its loop
//! figures on `diagnostic_msgs/DiagnosticArray`. A stale-input watchdog, the safe command on a
//! stop, and the MCAP log of `coop run` (`--out`) come with it.
//!
//! Threads: the control loop runs on the caller's thread and allocates nothing per period after
//! start; a reader thread and a publisher thread do the DDS work on either side of it.

pub mod cdr;
mod control;
pub mod dds;
mod io;
pub mod log;
mod node;
pub mod stats;

pub use node::{NodeOptions, NodeReport, SafeCommand, TorqueLimits, Trigger, WatchdogTrip};

use coop_scenario::Scenario;

use crate::dds::{RawAdapter, RawCdr, Reader, Writer};

/// Runs the node for `scenario` until its duration, a stop or an error. `Err` is a setup
/// failure (bad scenario or options, DDS unavailable, output directory); a failure while running
/// (a missing joint, the controller) ends the node with the safe command published and is in
/// [`NodeReport::error`].
pub fn run_node(scenario: &Scenario, mut opts: NodeOptions) -> Result<NodeReport, String> {
    let (setup, ctl) = node::setup(scenario, &opts)?;
    // Before any thread starts, so that RustDDS's threads and the node's inherit it.
    if opts.rt_priority > 0 {
        control::realtime(opts.rt_priority)?;
    }
    let dp = dds::loopback_participant(opts.domain_id)?;
    let qos = dds::ros_default_qos(10);
    let dds_err =
        |what: &str, e: rustdds::dds::CreateError| format!("cannot create the DDS {what}: {e:?}");
    let publisher = dp
        .create_publisher(&qos)
        .map_err(|e| dds_err("publisher", e))?;
    let subscriber = dp
        .create_subscriber(&qos)
        .map_err(|e| dds_err("subscriber", e))?;
    let reader = |name: &str, type_name: &str| -> Result<Reader, String> {
        let topic = dds::topic(&dp, name, type_name, &qos)?;
        subscriber
            .create_datareader_no_key::<RawCdr, RawAdapter>(&topic, None)
            .map_err(|e| dds_err(&format!("reader of `{name}`"), e))
    };
    let writer = |name: &str, type_name: &str, depth: i32| -> Result<Writer, String> {
        let q = dds::ros_default_qos(depth);
        let topic = dds::topic(&dp, name, type_name, &q)?;
        publisher
            .create_datawriter_no_key::<RawCdr, RawAdapter>(&topic, Some(q))
            .map_err(|e| dds_err(&format!("writer of `{name}`"), e))
    };
    let mut readers = Vec::new();
    let mut commands = Vec::new();
    for (i, a) in setup.arms.iter().enumerate() {
        readers.push((
            io::Input::Arm(i),
            a.state_topic.clone(),
            reader(&a.state_topic, cdr::types::JOINT_STATE)?,
        ));
        commands.push(writer(
            &a.command_topic,
            cdr::types::FLOAT64_MULTI_ARRAY,
            10,
        )?);
    }
    if let Some((pose, twist)) = &opts.object_topics {
        readers.push((
            io::Input::Pose,
            pose.clone(),
            reader(pose, cdr::types::POSE_STAMPED)?,
        ));
        readers.push((
            io::Input::Twist,
            twist.clone(),
            reader(twist, cdr::types::TWIST_STAMPED)?,
        ));
    }
    let writers = io::Writers {
        commands,
        tf: writer("/tf", cdr::types::TF_MESSAGE, 100)?,
        diagnostics: writer(&opts.diagnostics_topic, cdr::types::DIAGNOSTIC_ARRAY, 10)?,
    };
    let log = match &opts.out_dir {
        Some(d) => {
            std::fs::create_dir_all(d)
                .map_err(|e| format!("cannot create `{}`: {e}", d.display()))?;
            match scenario.logging.rate > 0.0 {
                true => Some(log::NodeLog::create(
                    &d.join("run.mcap"),
                    &setup,
                    &opts.diagnostics_topic,
                )?),
                false => None,
            }
        }
        None => None,
    };
    let shared = setup.shared();
    let k = opts.watchdog_periods;
    let mut control = control::Control::new(&setup, ctl, opts.object_topics.is_some());
    let (mut report, published) = std::thread::scope(|s| {
        let reader = s.spawn(|| io::read_loop(&setup, &shared, readers));
        let publisher = s.spawn(|| io::publish_loop(&setup, &shared, writers, log, k));
        let report = control.run(&shared, &mut opts);
        shared
            .done
            .store(true, std::sync::atomic::Ordering::Relaxed);
        let out = publisher.join().unwrap_or(io::Published {
            log: None,
            error: Some("the publisher thread panicked".into()),
            superseded: 0,
        });
        let _ = reader.join();
        (report, out)
    });
    if report.error.is_none() {
        report.error = published.error;
    }
    report.superseded_periods = published.superseded;
    if opts.rt_priority > 0 {
        report.scheduler = format!("SCHED_FIFO {} (every thread of the node)", opts.rt_priority);
    }
    let log = published.log;
    let json = serde_json::to_value(&report).map_err(|e| e.to_string())?;
    if let Some(l) = log {
        l.finish(&json)?;
    }
    if let Some(d) = &opts.out_dir {
        let p = d.join("node_report.json");
        let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())? + "\n";
        std::fs::write(&p, text).map_err(|e| format!("cannot write `{}`: {e}", p.display()))?;
    }
    Ok(report)
}
