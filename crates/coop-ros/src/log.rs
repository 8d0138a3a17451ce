//! The node's MCAP log (`--out DIR`: `DIR/run.mcap`), written on the publisher thread: coop's
//! run-log channels (coop-log's `RunLog`: each arm's measured joint state with the commanded
//! torques, the object pose the controller used, events, the scenario's files as attachments, the
//! report as the summary) and the ROS messages the node exchanged, as JSON under their ROS 2
//! schema names (`sensor_msgs/msg/JointState`, `std_msgs/msg/Float64MultiArray`,
//! `diagnostic_msgs/msg/DiagnosticArray`) on their ROS topics.

use std::path::Path;

use coop_log::{ArmSpec, ChannelId, LogLevel, RunLayout, RunLog};
use serde_json::json;

use crate::node::Setup;

/// The ROS 2 schema names of the logged ROS messages.
pub const JOINT_STATE_SCHEMA: &str = "sensor_msgs/msg/JointState";
/// See [`JOINT_STATE_SCHEMA`].
pub const COMMAND_SCHEMA: &str = "std_msgs/msg/Float64MultiArray";
/// See [`JOINT_STATE_SCHEMA`].
pub const DIAGNOSTICS_SCHEMA: &str = "diagnostic_msgs/msg/DiagnosticArray";

const TIME_SCHEMA: &str =
    r#"{"type":"object","properties":{"sec":{"type":"integer"},"nanosec":{"type":"integer"}}}"#;

fn header_schema() -> serde_json::Value {
    json!({"type": "object", "properties": {
        "stamp": serde_json::from_str::<serde_json::Value>(TIME_SCHEMA).expect("schema"),
        "frame_id": {"type": "string"}}})
}

fn num_array() -> serde_json::Value {
    json!({"type": "array", "items": {"type": "number"}})
}

pub(crate) struct NodeLog {
    run: RunLog,
    every: u64,
    k: u64,
    joint_states: Vec<ChannelId>,
    commands: Vec<ChannelId>,
    diagnostics: ChannelId,
}

fn err(e: coop_log::LogError) -> String {
    e.to_string()
}

/// `{"sec", "nanosec"}` of a time in seconds.
pub(crate) fn stamp(t: f64) -> serde_json::Value {
    let (sec, nanosec) = crate::cdr::split_time(t);
    json!({"sec": sec, "nanosec": nanosec})
}

impl NodeLog {
    /// Creates `path` for the setup, logging every `every`-th period.
    pub fn create(path: &Path, setup: &Setup, diagnostics_topic: &str) -> Result<NodeLog, String> {
        let space = setup.space;
        let arms = setup
            .arms
            .iter()
            .zip(&setup.rigid)
            .map(|(a, &rigid)| {
                let joints: Vec<&str> = a.joints.iter().map(String::as_str).collect();
                ArmSpec::serial(&a.name, &joints, &[], space.grasp_force_names(rigid))
            })
            .collect();
        let layout = RunLayout {
            space,
            arms,
            observer: false,
            object_size: setup.object_size,
            contacts: Vec::new(),
        };
        let mut run = RunLog::create(path, &layout).map_err(err)?;
        coop_runs::inputs::attach(&mut run, &setup.scenario).map_err(|e| e.to_string())?;
        let js_schema = json!({"type": "object", "properties": {
            "header": header_schema(), "name": {"type": "array", "items": {"type": "string"}},
            "position": num_array(), "velocity": num_array(), "effort": num_array()}})
        .to_string();
        let cmd_schema = json!({"type": "object", "properties": {
            "layout": {"type": "object", "properties": {
                "dim": {"type": "array"}, "data_offset": {"type": "integer"}}},
            "data": num_array()}})
        .to_string();
        let diag_schema = json!({"type": "object", "properties": {
            "header": header_schema(), "status": {"type": "array", "items": {"type": "object"}}}})
        .to_string();
        let mut joint_states = Vec::new();
        let mut commands = Vec::new();
        let logger = run.logger();
        for a in &setup.arms {
            joint_states.push(
                logger
                    .add_channel(&a.state_topic, JOINT_STATE_SCHEMA, &js_schema)
                    .map_err(err)?,
            );
            commands.push(
                logger
                    .add_channel(&a.command_topic, COMMAND_SCHEMA, &cmd_schema)
                    .map_err(err)?,
            );
        }
        let diagnostics = logger
            .add_channel(diagnostics_topic, DIAGNOSTICS_SCHEMA, &diag_schema)
            .map_err(err)?;
        Ok(NodeLog {
            run,
            every: coop_sim::log_interval(setup.scenario.logging.rate, setup.period).max(1),
            k: 0,
            joint_states,
            commands,
            diagnostics,
        })
    }

    /// Logs one period (every `every`-th one, and always the last).
    #[allow(clippy::too_many_arguments)]
    pub fn period(
        &mut self,
        setup: &Setup,
        t: f64,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        stamps: &[f64],
        pose: &[f64; 7],
        last: bool,
    ) -> Result<(), String> {
        let k = self.k;
        self.k += 1;
        if !k.is_multiple_of(self.every) && !last {
            return Ok(());
        }
        let tn = to_ns(t);
        for (i, a) in setup.arms.iter().enumerate() {
            let r = a.offset..a.offset + a.joints.len();
            self.run
                .joint_state(tn, i, &q[r.clone()], &qd[r.clone()], &tau[r.clone()])
                .map_err(err)?;
            let js = json!({"header": {"stamp": stamp(stamps[i]), "frame_id": ""}, "name": a.joints,
                "position": &q[r.clone()], "velocity": &qd[r.clone()], "effort": []});
            self.run
                .logger()
                .log(self.joint_states[i], tn, &js)
                .map_err(err)?;
            let cmd = json!({"layout": {"dim": [], "data_offset": 0}, "data": &tau[r]});
            self.run
                .logger()
                .log(self.commands[i], tn, &cmd)
                .map_err(err)?;
        }
        let n = setup.space.pose_names().len();
        self.run.object_pose(tn, &pose[..n]).map_err(err)
    }

    /// Logs an event.
    pub fn event(&mut self, t: f64, level: LogLevel, text: &str) -> Result<(), String> {
        self.run.event(to_ns(t), level, text).map_err(err)
    }

    /// Logs a DiagnosticArray (as JSON).
    pub fn diagnostics(&mut self, t: f64, message: &serde_json::Value) -> Result<(), String> {
        let ch = self.diagnostics;
        self.run.logger().log(ch, to_ns(t), message).map_err(err)
    }

    /// Writes the report as the log's summary and finishes the file.
    pub fn finish(mut self, report: &serde_json::Value) -> Result<(), String> {
        self.run.summary(report).map_err(err)?;
        self.run.finish().map_err(err).map(|_| ())
    }
}

fn to_ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

/// The log's level for a node event.
pub(crate) fn level(error: bool) -> LogLevel {
    if error {
        LogLevel::Error
    } else {
        LogLevel::Info
    }
}
