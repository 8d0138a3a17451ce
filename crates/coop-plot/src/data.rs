//! A run read back from its MCAP log (coop-log's reader) into plain time series.

use std::path::{Path, PathBuf};

use coop_log::{topics, LogFile, ObjectSpace};
use serde_json::Value;

use crate::PlotError;

/// One named time series: times in s and values.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Field name (e.g. `x`, `fx`, `joint1`).
    pub name: String,
    /// Times in s (from the messages' log times).
    pub t: Vec<f64>,
    /// Values (NaN where a message lacked the field).
    pub v: Vec<f64>,
}

impl Series {
    /// Keeps the samples with t0 ≤ t ≤ t1.
    fn window(&mut self, t0: f64, t1: f64) {
        (self.t, self.v) = self
            .t
            .iter()
            .zip(&self.v)
            .filter(|(t, _)| (t0..=t1).contains(*t))
            .map(|(t, v)| (*t, *v))
            .unzip();
    }
}

/// Everything the figures need from one run.
#[derive(Debug, Clone)]
pub struct RunData {
    /// Label used in legends and file names (the scenario name from the log's summary, or the
    /// log's directory name).
    pub label: String,
    /// The MCAP file.
    pub path: PathBuf,
    /// Planar (d = 3) or spatial (d = 6) object, from the pose channel's fields.
    pub space: ObjectSpace,
    /// Controller name from the summary (empty if the log has none).
    pub controller: String,
    /// Object pose fields (planar `x, y, theta`; spatial `x, y, z, qx, qy, qz, qw`).
    pub pose: Vec<Series>,
    /// Reference pose fields (same names).
    pub reference: Vec<Series>,
    /// Tracking error per object axis (pose part).
    pub error: Vec<Series>,
    /// Control wrench u per component.
    pub control: Vec<Series>,
    /// Sliding variable σ per axis, when the controller has one (FTISMC).
    pub sigma: Option<Vec<Series>>,
    /// Observer estimate Θ̂ and true Θ per axis, when an observer ran.
    pub disturbance: Option<(Vec<Series>, Vec<Series>)>,
    /// Joint efforts per arm: (arm name, one series per joint).
    pub joint_torques: Vec<(String, Vec<Series>)>,
    /// Internal forces per arm: (arm name, one series per component).
    pub internal_forces: Vec<(String, Vec<Series>)>,
    /// The controller's own signals (`/controller/signals`, named by the controller), in the
    /// order of the log's fields; empty when the log has none.
    pub controller_signals: Vec<Series>,
}

/// The topic of a controller's own signals (coop-sim's `CONTROLLER_SIGNALS_TOPIC`): one flat
/// JSON object of numbers per message, its keys the names the controller declared.
pub const CONTROLLER_SIGNALS_TOPIC: &str = "/controller/signals";

/// The keys of a flat JSON object, in the order of the text (serde_json's map sorts them).
fn object_keys(text: &[u8]) -> Vec<String> {
    let mut keys = Vec::new();
    let (mut depth, mut i) = (0usize, 0usize);
    while i < text.len() {
        match text[i] {
            b'{' | b'[' => depth += 1,
            b'}' | b']' => depth = depth.saturating_sub(1),
            b'"' => {
                let start = i + 1;
                i += 1;
                while i < text.len() && text[i] != b'"' {
                    i += if text[i] == b'\\' { 2 } else { 1 };
                }
                let end = i.min(text.len());
                let next = text[end.saturating_add(1).min(text.len())..]
                    .iter()
                    .find(|c| !c.is_ascii_whitespace());
                if depth == 1 && next == Some(&b':') {
                    // The key as JSON decodes it (escapes included).
                    let quoted = &text[start - 1..(end + 1).min(text.len())];
                    if let Ok(k) = serde_json::from_slice::<String>(quoted) {
                        keys.push(k);
                    }
                }
            }
            _ => {}
        }
        i += 1;
    }
    keys
}

/// The controller's signals of `log`: the fields of the first message, every message read.
fn controller_signals(log: &LogFile) -> Result<Vec<Series>, PlotError> {
    if log.channel(CONTROLLER_SIGNALS_TOPIC).is_none() {
        return Ok(Vec::new());
    }
    let mut names = None;
    log.for_each_raw(CONTROLLER_SIGNALS_TOPIC, |_, data| {
        if names.is_none() {
            names = Some(object_keys(data));
        }
        Ok(())
    })
    .map_err(|source| PlotError::Log {
        path: log.path().to_path_buf(),
        source,
    })?;
    match names {
        Some(n) if !n.is_empty() => read_fields(log, CONTROLLER_SIGNALS_TOPIC, None, &n),
        _ => Ok(Vec::new()),
    }
}

const FORCE_ORDER: [&str; 6] = ["fx", "fy", "fz", "tx", "ty", "tz"];

fn field<'a>(v: &'a Value, group: Option<&str>, name: &str) -> Option<&'a Value> {
    match group {
        Some(g) => v.get(g)?.get(name),
        None => v.get(name),
    }
}

/// Reads `group.name` for each name on `topic` into series.
fn read_fields(
    log: &LogFile,
    topic: &str,
    group: Option<&str>,
    names: &[String],
) -> Result<Vec<Series>, PlotError> {
    let msgs = log.messages(topic).map_err(|source| PlotError::Log {
        path: log.path().to_path_buf(),
        source,
    })?;
    let mut out: Vec<Series> = names
        .iter()
        .map(|n| Series {
            name: n.clone(),
            t: Vec::with_capacity(msgs.len()),
            v: Vec::with_capacity(msgs.len()),
        })
        .collect();
    for m in &msgs {
        let t = m.log_time as f64 * 1e-9;
        for s in &mut out {
            let x = field(&m.value, group, &s.name)
                .and_then(Value::as_f64)
                .unwrap_or(f64::NAN);
            s.t.push(t);
            s.v.push(x);
        }
    }
    Ok(out)
}

fn strings(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// The keys of `group` in the first message on `topic`, in the canonical force order.
fn force_fields(log: &LogFile, topic: &str, group: &str) -> Result<Vec<String>, PlotError> {
    let mut first = None;
    log.for_each_raw(topic, |_, data| {
        if first.is_none() {
            first = serde_json::from_slice::<Value>(data).ok();
        }
        Ok(())
    })
    .map_err(|source| PlotError::Log {
        path: log.path().to_path_buf(),
        source,
    })?;
    let Some(obj) = first
        .as_ref()
        .and_then(|v| v.get(group))
        .and_then(Value::as_object)
    else {
        return Ok(Vec::new());
    };
    Ok(FORCE_ORDER
        .iter()
        .filter(|k| obj.contains_key(**k))
        .map(|k| k.to_string())
        .collect())
}

impl RunData {
    /// Keeps only the samples with t0 ≤ t ≤ t1 (s) in every series.
    pub fn window(&mut self, t0: f64, t1: f64) {
        let groups = [
            &mut self.pose,
            &mut self.reference,
            &mut self.error,
            &mut self.control,
        ];
        for g in groups {
            g.iter_mut().for_each(|s| s.window(t0, t1));
        }
        for g in self.sigma.iter_mut() {
            g.iter_mut().for_each(|s| s.window(t0, t1));
        }
        if let Some((est, truth)) = &mut self.disturbance {
            est.iter_mut()
                .chain(truth.iter_mut())
                .for_each(|s| s.window(t0, t1));
        }
        for (_, g) in self
            .joint_torques
            .iter_mut()
            .chain(self.internal_forces.iter_mut())
        {
            g.iter_mut().for_each(|s| s.window(t0, t1));
        }
        self.controller_signals
            .iter_mut()
            .for_each(|s| s.window(t0, t1));
    }

    /// Reads the run at `path`.
    pub fn load(path: &Path) -> Result<RunData, PlotError> {
        let log = coop_log::read(path).map_err(|source| PlotError::Log {
            path: path.to_path_buf(),
            source,
        })?;
        let missing = |topic: &str| PlotError::MissingChannel {
            path: path.to_path_buf(),
            topic: topic.to_string(),
        };
        for t in [
            topics::OBJECT_POSE,
            topics::REFERENCE,
            topics::TRACKING_ERROR,
            topics::CONTROL_WRENCH,
        ] {
            if log.channel(t).is_none() {
                return Err(missing(t));
            }
        }
        let summary: Option<Value> = log
            .attachment("summary.json")
            .and_then(|a| serde_json::from_slice(&a.data).ok());
        let text = |k: &str| {
            summary
                .as_ref()
                .and_then(|s| s.get(k))
                .and_then(Value::as_str)
                .map(str::to_string)
        };
        let dir_name = path
            .parent()
            .and_then(Path::file_name)
            .map(|n| n.to_string_lossy().into_owned());
        let stem = path
            .file_stem()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into());
        let label = text("scenario")
            .filter(|s| !s.is_empty())
            .or(dir_name)
            .unwrap_or(stem);
        let controller = text("controller").unwrap_or_default();
        let has_sigma = summary
            .as_ref()
            .and_then(|s| s.get("max_abs_sigma"))
            .is_some_and(|v| !v.is_null());

        let pose_channel = log
            .channel(topics::OBJECT_POSE)
            .ok_or_else(|| missing(topics::OBJECT_POSE))?;
        let space = if pose_channel.schema.contains("\"qw\"") {
            ObjectSpace::Spatial
        } else {
            ObjectSpace::Planar
        };
        let pose_names = strings(space.pose_names());
        let axes = strings(space.axis_names());
        let wrench = strings(space.wrench_names());

        let pose = read_fields(&log, topics::OBJECT_POSE, None, &pose_names)?;
        let reference = read_fields(&log, topics::REFERENCE, Some("pose"), &pose_names)?;
        let error = read_fields(&log, topics::TRACKING_ERROR, Some("pose"), &axes)?;
        let control = read_fields(&log, topics::CONTROL_WRENCH, Some("u"), &wrench)?;
        let sigma = if has_sigma && log.channel(topics::SIGMA).is_some() {
            Some(read_fields(&log, topics::SIGMA, None, &axes)?)
        } else {
            None
        };
        let disturbance = if log.channel(topics::OBSERVER).is_some() {
            Some((
                read_fields(&log, topics::OBSERVER, Some("estimate"), &axes)?,
                read_fields(&log, topics::OBSERVER, Some("true"), &axes)?,
            ))
        } else {
            None
        };
        let mut joint_torques = Vec::new();
        let mut arm_names = Vec::new();
        for ch in log.channels() {
            if ch.topic.starts_with("/arms/") && ch.topic.ends_with("/joint_state") {
                let arm = ch.metadata.get("arm").cloned().unwrap_or_else(|| {
                    ch.topic["/arms/".len()..ch.topic.len() - "/joint_state".len()].to_string()
                });
                let joints: Vec<String> = ch
                    .metadata
                    .get("joints")
                    .map(|j| {
                        j.split(',')
                            .filter(|s| !s.is_empty())
                            .map(str::to_string)
                            .collect()
                    })
                    .unwrap_or_default();
                let s = read_fields(&log, &ch.topic, Some("effort"), &joints)?;
                arm_names.push(arm.clone());
                joint_torques.push((arm, s));
            }
        }
        let mut internal_forces = Vec::new();
        if log.channel(topics::INTERNAL_FORCES).is_some() {
            for arm in &arm_names {
                let names = force_fields(&log, topics::INTERNAL_FORCES, arm)?;
                if !names.is_empty() {
                    let s = read_fields(&log, topics::INTERNAL_FORCES, Some(arm), &names)?;
                    internal_forces.push((arm.clone(), s));
                }
            }
        }
        let controller_signals = controller_signals(&log)?;
        if pose.first().map_or(true, |s| s.t.is_empty()) {
            return Err(PlotError::Empty {
                path: path.to_path_buf(),
            });
        }
        Ok(RunData {
            label,
            path: path.to_path_buf(),
            space,
            controller,
            pose,
            reference,
            error,
            control,
            sigma,
            disturbance,
            joint_torques,
            internal_forces,
            controller_signals,
        })
    }
}
