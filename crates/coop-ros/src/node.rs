//! The node: options, what it reports, and its setup — the scenario's controller, the arms' joint
//! names, torque limits, the DDS entities — before the control loop ([`crate::control`]) runs on
//! the calling thread with a reader thread and a publisher thread beside it ([`crate::io`]).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Condvar, Mutex};

use coop_log::ObjectSpace;
use coop_scenario::Scenario;
use coop_sim::CooperativeController;

/// When the node steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trigger {
    /// At the control period on the node's own clock (t = periods since the first complete set of
    /// JointStates × period).
    Timer,
    /// Once per complete set of the arms' JointStates carrying the same `header.stamp`, with t =
    /// that stamp: lockstep with a simulator.
    JointStates,
}

/// What the node commands when it cannot control (watchdog, failure, stop).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SafeCommand {
    /// Zero torque on every joint.
    Zero,
    /// Each arm's own gravity torque g(q) at its last measured joints (the nominal model).
    Gravity,
}

/// Per-joint torque limits applied before publishing.
#[derive(Debug, Clone, PartialEq)]
pub enum TorqueLimits {
    /// Each joint's URDF `<limit effort>` (joints without one: unlimited).
    Urdf,
    /// |τ| ≤ this on every joint.
    Uniform(f64),
    /// No limit.
    None,
}

/// How the node runs (`coop ros` flags).
pub struct NodeOptions<'a> {
    /// DDS domain id (ROS_DOMAIN_ID).
    pub domain_id: u16,
    /// When to step.
    pub trigger: Trigger,
    /// Directory for `run.mcap` and `node_report.json` (created). None: write nothing.
    pub out_dir: Option<PathBuf>,
    /// Stop after this much control time (s). None: run until `stop` is set.
    pub duration: Option<f64>,
    /// The watchdog: K control periods without a new JointState from an arm (or pose, when
    /// subscribed) → the safe command, latched until the node stops.
    pub watchdog_periods: u32,
    /// The safe command.
    pub safe: SafeCommand,
    /// Torque limits.
    pub torque_limits: TorqueLimits,
    /// Seconds to wait for the first JointState of every arm before giving up.
    pub wait_timeout: f64,
    /// JointState topic, `{arm}` replaced by each arm's name.
    pub joint_state_topic: String,
    /// Effort command topic, `{arm}` replaced by each arm's name.
    pub command_topic: String,
    /// The object's measured pose (`geometry_msgs/PoseStamped`) and twist (`TwistStamped`)
    /// topics; None: the object state is estimated from the arms' kinematics.
    pub object_topics: Option<(String, String)>,
    /// `diagnostic_msgs/DiagnosticArray` topic.
    pub diagnostics_topic: String,
    /// Run the control thread under SCHED_FIFO at this priority (1 to 99; Linux, needs
    /// CAP_SYS_NICE or root). 0: the default scheduler.
    pub rt_priority: u8,
    /// Set to stop (SIGINT / SIGTERM): the node publishes the safe command and ends.
    pub stop: Option<&'a AtomicBool>,
    /// Called on the control thread after each period with the number of periods done (tests:
    /// the allocation counter).
    pub on_period: Option<&'a mut dyn FnMut(u64)>,
}

impl Default for NodeOptions<'_> {
    fn default() -> Self {
        NodeOptions {
            domain_id: 0,
            trigger: Trigger::Timer,
            out_dir: None,
            duration: None,
            watchdog_periods: 10,
            safe: SafeCommand::Zero,
            torque_limits: TorqueLimits::Urdf,
            wait_timeout: 30.0,
            joint_state_topic: "/{arm}/joint_states".into(),
            command_topic: "/{arm}/effort_controller/commands".into(),
            object_topics: None,
            diagnostics_topic: "/diagnostics".into(),
            rt_priority: 0,
            stop: None,
            on_period: None,
        }
    }
}

/// The watchdog's trip.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WatchdogTrip {
    /// Control time (s) of the period it fired in.
    pub t: f64,
    /// The input that went stale: an arm's name or `object`.
    pub input: String,
    /// Periods without a new sample when it fired (= K).
    pub periods: u32,
}

/// What the node did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct NodeReport {
    /// Control periods run (each published one command per arm).
    pub periods: u64,
    /// Loop time of the control path (take the sample, step, serialise, hand to the publisher)
    /// in µs: median, 99th percentile, mean and largest.
    pub loop_p50_us: f64,
    /// See `loop_p50_us`.
    pub loop_p99_us: f64,
    /// See `loop_p50_us`.
    pub loop_mean_us: f64,
    /// See `loop_p50_us`.
    pub loop_max_us: f64,
    /// Timer trigger: periods skipped because the loop woke a whole period late.
    pub missed_periods: u64,
    /// Per arm: JointStates received.
    pub samples: Vec<u64>,
    /// Per arm: periods that found no new JointState (and reused the last one).
    pub stale_periods: Vec<u64>,
    /// Per arm: the longest run of periods without a new JointState.
    pub longest_gap: Vec<u32>,
    /// Periods whose commands were not sent: the publisher thread got to them only after the
    /// next period had replaced them (the robot gets the newest command, never a queue).
    pub superseded_periods: u64,
    /// Periods in which a torque limit clamped a command.
    pub saturated_periods: u64,
    /// The watchdog's trip, if it fired.
    pub watchdog: Option<WatchdogTrip>,
    /// Why the node stopped: `duration`, `signal`, `watchdog` (then `duration` or `signal`
    /// after it), or `error`.
    pub stop_reason: String,
    /// The error that stopped it.
    pub error: Option<String>,
    /// Arm names, in the order of the per-arm lists.
    pub arms: Vec<String>,
    /// The control thread's scheduler: `SCHED_FIFO <priority>` or `default`.
    pub scheduler: String,
}

/// The latest sample of one input, written by the reader thread.
pub(crate) struct InSlot {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub stamp: f64,
    pub seq: u64,
}

/// What the reader thread hands to the control thread.
pub(crate) struct Inbox {
    pub arms: Vec<InSlot>,
    /// Object pose (flat as the controller reads it) and velocity, when subscribed.
    pub object: InSlot,
    pub error: Option<String>,
}

/// What the control thread hands to the publisher thread (latest period only).
pub(crate) struct Outbox {
    pub seq: u64,
    /// The last seq the publisher took.
    pub published: u64,
    pub t: f64,
    /// Each arm's Float64MultiArray, serialised.
    pub commands: Vec<Vec<u8>>,
    pub tf: Vec<u8>,
    pub tau: Vec<f64>,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub stamps: Vec<f64>,
    pub pose: [f64; 7],
    pub diag: Diag,
    /// Events of the period (fixed capacity, never grown).
    pub events: Vec<ControlEvent>,
    /// Set with the last period: the publisher writes it, waits for acknowledgements and ends.
    pub last: bool,
}

/// Figures the diagnostics message carries.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Diag {
    pub periods: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
    pub missed: u64,
    pub stale_total: u64,
    pub longest_gap: u32,
    pub saturated: u64,
    pub tripped: bool,
}

/// Something the control thread reports (formatted on the publisher thread).
#[derive(Debug, Clone, Copy)]
pub(crate) enum ControlEvent {
    Started,
    Watchdog { input: usize, periods: u32 },
    StepFailed,
    Stopped,
}

pub(crate) const EVENT_CAPACITY: usize = 8;

pub(crate) struct Shared {
    pub inbox: Mutex<Inbox>,
    pub inbox_cv: Condvar,
    pub outbox: Mutex<Outbox>,
    pub outbox_cv: Condvar,
    /// Set by the control thread when it ends: the reader thread ends too.
    pub done: AtomicBool,
}

/// One arm as the node sees it.
pub(crate) struct ArmIo {
    pub name: String,
    pub joints: Vec<String>,
    pub offset: usize,
    pub state_topic: String,
    pub command_topic: String,
}

/// The node's setup, shared by its threads.
pub(crate) struct Setup {
    pub scenario: Scenario,
    pub arms: Vec<ArmIo>,
    pub dof: usize,
    pub space: ObjectSpace,
    pub period: f64,
    pub limits: Vec<f64>,
    pub chains: Vec<std::sync::Arc<coop_dynamics::Chain>>,
    pub object_size: [f64; 3],
    /// Per arm: a rigid grasp (else a point grasp).
    pub rigid: Vec<bool>,
}

fn topic_for(pattern: &str, arm: &str) -> Result<String, String> {
    let t = pattern.replace("{arm}", arm);
    if !t.starts_with('/')
        || t.contains("//")
        || t.ends_with('/')
        || t.contains(char::is_whitespace)
    {
        return Err(format!(
            "topic `{t}` (from `{pattern}`) is not a ROS 2 topic name: it must start with `/`, not end with one and have no empty part or space"
        ));
    }
    Ok(t)
}

/// Builds the setup: the controller, each arm's joints (URDF chain order) and topics, limits.
pub(crate) fn setup(
    scenario: &Scenario,
    opts: &NodeOptions,
) -> Result<(Setup, CooperativeController), String> {
    let built = coop_sim::setup::build(scenario).map_err(|e| e.to_string())?;
    let ctl = CooperativeController::new(scenario).map_err(|e| e.to_string())?;
    let mut arms = Vec::new();
    let mut offset = 0;
    let mut limits = Vec::new();
    for (a, chain) in scenario.arms.iter().zip(&built.nominal_chains) {
        arms.push(ArmIo {
            name: a.name.clone(),
            joints: chain.joint_names().to_vec(),
            offset,
            state_topic: topic_for(&opts.joint_state_topic, &a.name)?,
            command_topic: topic_for(&opts.command_topic, &a.name)?,
        });
        offset += chain.dof();
        for l in chain.joint_limits() {
            limits.push(match opts.torque_limits {
                TorqueLimits::Urdf => l.effort.unwrap_or(f64::INFINITY),
                TorqueLimits::Uniform(v) => v,
                TorqueLimits::None => f64::INFINITY,
            });
        }
    }
    if let TorqueLimits::Uniform(v) = opts.torque_limits {
        if !(v > 0.0 && v.is_finite()) {
            return Err(format!(
                "--torque-limit {v}: must be a positive number of N m"
            ));
        }
    }
    if opts.watchdog_periods == 0 {
        return Err("--watchdog-periods 0: the watchdog needs at least one period".into());
    }
    for (what, t) in [
        ("state", &opts.joint_state_topic),
        ("command", &opts.command_topic),
    ] {
        if scenario.arms.len() > 1 && !t.contains("{arm}") {
            return Err(format!(
                "the {what} topic `{t}` has no `{{arm}}`: every arm would share it"
            ));
        }
    }
    let setup = Setup {
        scenario: scenario.clone(),
        arms,
        dof: offset,
        space: if ctl.object_dim() == 3 {
            ObjectSpace::Planar
        } else {
            ObjectSpace::Spatial
        },
        period: scenario.simulation.control_period,
        limits,
        object_size: {
            let z = built.nominal_object.size;
            [z.x, z.y, z.z]
        },
        rigid: built
            .grasps
            .iter()
            .map(|g| g.kind == coop_system::GraspKind::Rigid)
            .collect(),
        chains: built.nominal_chains,
    };
    Ok((setup, ctl))
}

impl Setup {
    /// The shared state, preallocated for this setup.
    pub(crate) fn shared(&self) -> Arc<Shared> {
        let slot = |n: usize| InSlot {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            stamp: 0.0,
            seq: 0,
        };
        let m = self.arms.len();
        let cmd_bytes = 16 + 8 * self.dof + 8;
        Arc::new(Shared {
            inbox: Mutex::new(Inbox {
                arms: self.arms.iter().map(|a| slot(a.joints.len())).collect(),
                object: slot(7),
                error: None,
            }),
            inbox_cv: Condvar::new(),
            outbox: Mutex::new(Outbox {
                seq: 0,
                published: 0,
                t: 0.0,
                commands: (0..m).map(|_| Vec::with_capacity(cmd_bytes)).collect(),
                tf: Vec::with_capacity(256),
                tau: vec![0.0; self.dof],
                q: vec![0.0; self.dof],
                qd: vec![0.0; self.dof],
                stamps: vec![0.0; m],
                pose: [0.0; 7],
                diag: Diag::default(),
                events: Vec::with_capacity(EVENT_CAPACITY),
                last: false,
            }),
            outbox_cv: Condvar::new(),
            done: AtomicBool::new(false),
        })
    }
}
