//! `coop ros SCENARIO`: the scenario's cooperative controller as a ROS 2 node (coop-ros; topics,
//! QoS, the watchdog and the figures it prints: docs/ros2.md).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use clap::{Args, ValueEnum};
use coop_ros::{NodeOptions, NodeReport, SafeCommand, TorqueLimits, Trigger};
use coop_scenario::Scenario;

use crate::error::CliError;
use crate::output::print;

/// When the node steps.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum TriggerArg {
    /// At the control period, on the node's own clock.
    Timer,
    /// Once per complete set of the arms' JointStates with the same header.stamp (t = stamp).
    #[value(name = "joint_states")]
    JointStates,
}

/// The safe command.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SafeArg {
    /// Zero torque.
    Zero,
    /// Each arm's gravity torque at its last measured joints.
    Gravity,
}

/// Arguments of `coop ros`.
#[derive(Debug, Args)]
#[command(after_help = "\
Subscribes to each arm's sensor_msgs/JointState (default /<arm>/joint_states; joints by name),
publishes each arm's std_msgs/Float64MultiArray effort command (default
/<arm>/effort_controller/commands, joints in the URDF chain's order), the object estimate on /tf and
the loop figures on /diagnostics. ROS 2's default QoS (RELIABLE, KEEP_LAST 10, VOLATILE), DDS on the
loopback interface only. SIGINT / SIGTERM stop it after publishing the safe command.

Example:
  coop ros examples/dual_arm_spatial/common.toml --out runs/ros
  coop ros examples/dual_two_link/common.toml --controller ftismc_tuned --trigger joint_states")]
pub struct RosArgs {
    /// Scenario file (TOML; see docs/scenario.md).
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// Use this controller entry instead of the file's `controller`.
    #[arg(long, value_name = "NAME")]
    pub controller: Option<String>,
    /// DDS domain id (ROS_DOMAIN_ID), 0 to 232.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=232))]
    pub domain_id: u16,
    /// When to step.
    #[arg(long, value_enum, default_value_t = TriggerArg::Timer)]
    pub trigger: TriggerArg,
    /// Directory for run.mcap and node_report.json (created).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Stop after this many seconds of control (default: run until SIGINT / SIGTERM).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Watchdog: control periods without a new JointState from an arm before the safe command.
    #[arg(long, default_value_t = 10, value_name = "K")]
    pub watchdog_periods: u32,
    /// The safe command (watchdog, failure, stop).
    #[arg(long, value_enum, default_value_t = SafeArg::Zero)]
    pub safe: SafeArg,
    /// Torque limit per joint before publishing: `urdf` (each joint's <limit effort>), `none`,
    /// or N m for every joint.
    #[arg(long, default_value = "urdf", value_name = "urdf|none|N")]
    pub torque_limit: String,
    /// Seconds to wait for the first JointState of every arm.
    #[arg(long, default_value_t = 30.0, value_name = "S")]
    pub wait_timeout: f64,
    /// JointState topic ({arm}: the arm's name).
    #[arg(long, default_value = "/{arm}/joint_states", value_name = "TOPIC")]
    pub joint_states: String,
    /// Effort command topic ({arm}: the arm's name).
    #[arg(
        long,
        default_value = "/{arm}/effort_controller/commands",
        value_name = "TOPIC"
    )]
    pub commands: String,
    /// The object's measured geometry_msgs/PoseStamped (with --object-twist): used instead of the
    /// estimate from the arms' kinematics.
    #[arg(long, value_name = "TOPIC", requires = "object_twist")]
    pub object_pose: Option<String>,
    /// The object's measured geometry_msgs/TwistStamped (world axes; with --object-pose).
    #[arg(long, value_name = "TOPIC", requires = "object_pose")]
    pub object_twist: Option<String>,
    /// Run the control thread under SCHED_FIFO at this priority (1 to 99; needs root or
    /// CAP_SYS_NICE). 0: the default scheduler.
    #[arg(long, default_value_t = 0, value_name = "P")]
    pub rt_priority: u8,
    /// Print the report as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

fn positive(what: &str, v: f64) -> Result<f64, CliError> {
    match v.is_finite() && v > 0.0 {
        true => Ok(v),
        false => Err(CliError::Usage(format!(
            "{what} {v}: must be a positive number of seconds"
        ))),
    }
}

fn torque_limits(text: &str) -> Result<TorqueLimits, CliError> {
    match text {
        "urdf" => Ok(TorqueLimits::Urdf),
        "none" => Ok(TorqueLimits::None),
        _ => match text.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(TorqueLimits::Uniform(v)),
            _ => Err(CliError::Usage(format!(
                "--torque-limit '{text}': expected `urdf`, `none` or a positive number of N m"
            ))),
        },
    }
}

/// The report as the node prints it.
pub fn report_text(r: &NodeReport, period: f64) -> String {
    let per_arm = |v: &[String]| v.join(", ");
    let fmt = |xs: &[u64]| {
        per_arm(
            &r.arms
                .iter()
                .zip(xs)
                .map(|(a, x)| format!("{a} {x}"))
                .collect::<Vec<_>>(),
        )
    };
    let gaps: Vec<u64> = r.longest_gap.iter().map(|&g| g as u64).collect();
    let mut s = format!(
        "periods {} ({:.3} s of control at {:.0} Hz), stop: {}; scheduler: {}\n",
        r.periods,
        r.periods as f64 * period,
        1.0 / period,
        r.stop_reason,
        r.scheduler
    );
    s += &format!(
        "loop time (take samples, step, serialise, hand to the publisher): p50 {:.0} us, p99 {:.0} us, mean {:.1} us, max {:.1} us\n",
        r.loop_p50_us, r.loop_p99_us, r.loop_mean_us, r.loop_max_us
    );
    s += &format!(
        "missed periods {}; superseded (unsent) periods {}; saturated periods {}\n",
        r.missed_periods, r.superseded_periods, r.saturated_periods
    );
    s += &format!("JointStates received: {}\n", fmt(&r.samples));
    s += &format!(
        "stale periods (no new JointState): {}; longest gap (periods): {}\n",
        fmt(&r.stale_periods),
        fmt(&gaps)
    );
    match &r.watchdog {
        None => s += "watchdog: did not fire\n",
        Some(w) => {
            s += &format!("watchdog: FIRED at t = {:.3} s: no new sample from {} for {} periods; safe command published\n", w.t, w.input, w.periods)
        }
    }
    if let Some(e) = &r.error {
        s += &format!("error: {e}\n");
    }
    s
}

/// Runs `coop ros`.
pub fn run(args: &RosArgs) -> Result<(), CliError> {
    let duration = args
        .duration
        .map(|d| positive("--duration", d))
        .transpose()?;
    let wait_timeout = positive("--wait-timeout", args.wait_timeout)?;
    let torque_limits = torque_limits(&args.torque_limit)?;
    let scenario = Scenario::load(&args.scenario, args.controller.as_deref())?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in signal_hook::consts::TERM_SIGNALS {
        signal_hook::flag::register_conditional_shutdown(*sig, 128 + *sig, Arc::clone(&stop))
            .map_err(CliError::Signal)?;
        signal_hook::flag::register(*sig, Arc::clone(&stop)).map_err(CliError::Signal)?;
    }
    let opts = NodeOptions {
        domain_id: args.domain_id,
        trigger: match args.trigger {
            TriggerArg::Timer => Trigger::Timer,
            TriggerArg::JointStates => Trigger::JointStates,
        },
        out_dir: args.out.clone(),
        duration,
        watchdog_periods: args.watchdog_periods,
        safe: match args.safe {
            SafeArg::Zero => SafeCommand::Zero,
            SafeArg::Gravity => SafeCommand::Gravity,
        },
        torque_limits,
        wait_timeout,
        joint_state_topic: args.joint_states.clone(),
        command_topic: args.commands.clone(),
        object_topics: args.object_pose.clone().zip(args.object_twist.clone()),
        rt_priority: args.rt_priority,
        stop: Some(&stop),
        ..NodeOptions::default()
    };
    eprintln!(
        "coop ros: {} ({} arms, controller {}), domain {}, trigger {:?}, period {} s",
        scenario.name,
        scenario.arms.len(),
        scenario.controller,
        args.domain_id,
        args.trigger,
        scenario.simulation.control_period
    );
    let report = coop_ros::run_node(&scenario, opts).map_err(CliError::Ros)?;
    match args.json {
        true => print(&(serde_json::to_string_pretty(&report).unwrap_or_default() + "\n"))?,
        false => print(&report_text(&report, scenario.simulation.control_period))?,
    }
    if let Some(e) = &report.error {
        return Err(CliError::Ros(e.clone()));
    }
    if let Some(w) = &report.watchdog {
        return Err(CliError::Ros(format!(
            "the watchdog fired at t = {:.3} s (no new sample from {} for {} periods)",
            w.t, w.input, w.periods
        )));
    }
    Ok(())
}
