//! A scenario file as written: the sections with every key optional (merged over includes and
//! overrides by [`crate::load`]), the sections whose keys another crate's types decode still as TOML
//! tables, and the file-level helpers — paths resolved against the file that names them, byte
//! offsets turned into line, column and dotted key.

use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

use coop_sim::distribution::DistributionSpec;
use coop_sim::disturbance::DisturbanceSpec;
use coop_sim::faults::FaultSpec;
use coop_sim::integrator::IntegratorKind;
use coop_sim::scenario::{
    ArmSpec, ControllerEntry, MismatchSpec, ObjectSpec, PlantKind, RawSection, Table,
};
use coop_sim::ScenarioError;
use serde::{Deserialize, Serialize};

/// Input files moved from the tree under `from` to `to` (a log's attachments extracted with
/// their layout, coop-runs' `inputs`): a path the files name absolutely, lexically inside `from`,
/// is read at the same place under `to`. Relative references need nothing (the layout is kept).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Relocation {
    /// The original tree (absolute, without `.` or `..`).
    pub from: PathBuf,
    /// Where it is now.
    pub to: PathBuf,
}

impl Relocation {
    /// `p` moved, when it is an absolute path inside `from`.
    pub(crate) fn apply(&self, p: &Path) -> Option<PathBuf> {
        if !p.is_absolute() {
            return None;
        }
        let rest = normalize(p).strip_prefix(&self.from).ok()?.to_path_buf();
        Some(self.to.join(rest))
    }
}

/// `p` made absolute (against the working directory) with `.` and `..` removed lexically.
pub fn normalize(p: &Path) -> PathBuf {
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// `include = "a.toml"` or `include = ["a.toml", "b.toml"]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(untagged)]
pub(crate) enum Includes {
    #[default]
    None,
    One(String),
    Many(Vec<String>),
}

/// `[simulation]` as written (all keys optional; merged key by key over includes).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpecFile {
    /// Run length in s.
    pub duration: Option<f64>,
    /// Control period in s.
    pub control_period: Option<f64>,
    /// Plant.
    pub plant: Option<PlantKind>,
    /// Integrator.
    pub integrator: Option<IntegratorKind>,
    /// RK4 steps per control period.
    pub substeps: Option<usize>,
    /// Dormand–Prince relative tolerance.
    pub rtol: Option<f64>,
    /// Dormand–Prince absolute tolerance.
    pub atol: Option<f64>,
    /// Position-error-norm tolerance for `settling_time_s`, m.
    pub settling_tolerance: Option<f64>,
    /// Smallest singular value of an arm's grasp Jacobian rows below which the arm is singular.
    pub singularity_threshold: Option<f64>,
    /// Tracking error norm beyond which the run is declared diverged (m or rad).
    pub divergence_bound: Option<f64>,
    /// Internal (squeeze) force f_int added in the null space of G_graspᵀ, stacked over the grasps.
    pub internal_force: Option<Vec<f64>>,
    /// Baumgarte gains [α, β] of the constrained plant's constraint stabilisation.
    pub baumgarte: Option<[f64; 2]>,
    /// Project the constrained plant's joints back onto the grasps after every step.
    pub projection: Option<bool>,
    /// The most plant steps the run may take (bounded work; default
    /// [`coop_sim::validate::MAX_PLANT_STEPS`]).
    pub max_plant_steps: Option<u64>,
    /// The largest grasp constraint violation (m) a run may show and be ok.
    pub constraint_tolerance: Option<f64>,
    /// The URDF position limits as hard stops in the constrained plant (default on there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_limits: Option<bool>,
    /// The URDF velocity limits as constraints on the joint speeds of the constrained plant
    /// (default off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_limits: Option<bool>,
    /// Squeeze f (N) of contact grasps: the internal force pushing every contact with f along
    /// its normal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub squeeze: Option<f64>,
}

/// `[logging]` as written.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoggingSpecFile {
    /// Log rate in Hz (0 = no MCAP file).
    pub rate: Option<f64>,
    /// Write `foxglove.FrameTransforms` for every link and the object.
    pub frame_transforms: Option<bool>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ScenarioFile {
    #[serde(default)]
    pub(crate) include: Includes,
    pub(crate) name: Option<String>,
    pub(crate) description: Option<String>,
    pub(crate) gravity: Option<[f64; 3]>,
    pub(crate) object: Option<ObjectSpec>,
    pub(crate) arms: Option<Vec<ArmSpec>>,
    pub(crate) reference: Option<toml::Spanned<toml::Table>>,
    pub(crate) controller: Option<String>,
    pub(crate) controllers: Option<BTreeMap<String, toml::Spanned<toml::Table>>>,
    pub(crate) disturbance: Option<DisturbanceSpec>,
    pub(crate) mismatch: Option<MismatchSpec>,
    pub(crate) faults: Option<FaultSpec>,
    pub(crate) grasp_events: Option<Vec<coop_sim::scenario::GraspEventSpec>>,
    pub(crate) simulation: Option<SimulationSpecFile>,
    pub(crate) logging: Option<LoggingSpecFile>,
    pub(crate) distribution: Option<DistributionSpec>,
}

/// `[reference]` as read, before its keys become serde data ([`RawSection`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RawToml {
    /// The keys.
    pub table: toml::Table,
    /// File the section comes from.
    pub file: PathBuf,
    /// 1-based line of the section's header.
    pub line: usize,
    /// (key, origin) of each key an override set.
    pub overridden: Vec<(String, String)>,
}

/// A `[controllers.NAME]` entry as read, before its keys become serde data ([`ControllerEntry`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ControllerToml {
    /// Name of the entry.
    pub name: String,
    /// Its `kind` (empty until a file or an override gives one).
    pub kind: String,
    /// The other keys.
    pub params: toml::Table,
    /// File the entry comes from.
    pub file: PathBuf,
    /// 1-based line of the entry's header.
    pub line: usize,
}

/// A TOML table as serde data. A value JSON cannot hold (a `nan` or `inf` float) is refused:
/// the error is its dotted key (below `at`, the table's) and the message.
fn table_data(t: &toml::Table, at: &str) -> Result<Table, (String, String)> {
    let mut stack: Vec<(&toml::Value, String)> =
        t.iter().map(|(k, v)| (v, format!("{at}.{k}"))).collect();
    while let Some((v, key)) = stack.pop() {
        match v {
            toml::Value::Float(x) if !x.is_finite() => {
                return Err((key, format!("not a finite number ({x})")))
            }
            toml::Value::Array(a) => {
                stack.extend(a.iter().enumerate().map(|(i, x)| (x, format!("{key}.{i}"))))
            }
            toml::Value::Table(t) => stack.extend(t.iter().map(|(k, x)| (x, format!("{key}.{k}")))),
            _ => {}
        }
    }
    match serde_json::to_value(t) {
        Ok(serde_json::Value::Object(m)) => Ok(m),
        Ok(_) => Err((at.to_string(), "not a table".to_string())),
        Err(e) => Err((at.to_string(), e.to_string())),
    }
}

/// The error for `key` of a section read from `file` (header at `line`): located at the key's
/// line, as a file error is.
fn located(file: &Path, line: usize, key: String, message: String) -> ScenarioError {
    let last = key.rsplit('.').next().unwrap_or("").to_string();
    let (line, column) = coop_sim::scenario::locate_key(file, line, "", &last);
    ScenarioError::Toml {
        file: file.to_path_buf(),
        line,
        column,
        key,
        message,
    }
}

impl RawToml {
    /// The section as coop-sim takes it (`at`: its name). A refused value an override set is
    /// blamed on the override.
    pub(crate) fn data(&self, at: &str) -> Result<RawSection, ScenarioError> {
        let table = table_data(&self.table, at).map_err(|(key, message)| {
            let first = key
                .strip_prefix(&format!("{at}."))
                .and_then(|k| k.split('.').next());
            match first.and_then(|k| self.overridden.iter().rev().find(|(o, _)| o == k)) {
                Some((_, origin)) => ScenarioError::Override {
                    origin: origin.clone(),
                    key: key.clone(),
                    message: message.clone(),
                },
                None => located(&self.file, self.line, key, message),
            }
        })?;
        Ok(RawSection {
            table,
            file: self.file.clone(),
            line: self.line,
            overridden: self.overridden.clone(),
        })
    }
}

impl ControllerToml {
    /// The entry as coop-sim takes it.
    pub(crate) fn data(&self) -> Result<ControllerEntry, ScenarioError> {
        let at = format!("controllers.{}", self.name);
        let params = table_data(&self.params, &at)
            .map_err(|(key, message)| located(&self.file, self.line, key, message))?;
        Ok(ControllerEntry {
            name: self.name.clone(),
            kind: self.kind.clone(),
            params,
            file: self.file.clone(),
            line: self.line,
        })
    }
}

pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(offset, |p| offset - p - 1) + 1;
    (line, col)
}

/// The dotted key at byte `offset`: the last table header above it plus the key on its line.
pub(crate) fn key_at(text: &str, offset: usize) -> String {
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |p| p + 1);
    let line_end = text[offset..].find('\n').map_or(text.len(), |p| offset + p);
    let line = text[line_start..line_end].trim();
    let header = |l: &str| -> Option<String> {
        let l = l.trim();
        if l.starts_with('[') {
            let inner = l.trim_start_matches('[');
            let end = inner.find(']')?;
            Some(inner[..end].trim().to_string())
        } else {
            None
        }
    };
    if let Some(h) = header(line) {
        return h;
    }
    let key = line.split('=').next().unwrap_or("").trim().to_string();
    let table = text[..line_start].lines().rev().find_map(header);
    match (table, key.is_empty() || !line.contains('=')) {
        (Some(t), false) => format!("{t}.{key}"),
        (None, false) => key,
        (Some(t), true) => t,
        (None, true) => String::new(),
    }
}

pub(crate) fn toml_error(file: &Path, text: &str, e: &toml::de::Error) -> ScenarioError {
    let (line, column, key) = match e.span() {
        Some(s) => {
            let (l, c) = line_col(text, s.start);
            (l, c, key_at(text, s.start))
        }
        None => (1, 1, String::new()),
    };
    ScenarioError::Toml {
        file: file.to_path_buf(),
        line,
        column,
        key,
        message: e.message().trim().to_string(),
    }
}

pub(crate) fn resolve(base: &Path, p: &Path, relocate: Option<&Relocation>) -> PathBuf {
    if let Some(moved) = relocate.and_then(|r| r.apply(p)) {
        moved
    } else if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_at_finds_table_and_key() {
        let t = "a = 1\n[simulation]\nduration = \"x\"\n";
        let off = t.find("\"x\"").unwrap();
        assert_eq!(key_at(t, off), "simulation.duration");
        assert_eq!(line_col(t, off), (3, 12));
        assert_eq!(key_at(t, 0), "a");
    }

    #[test]
    fn relocation_moves_absolute_paths_inside_its_tree_only() {
        let r = Relocation {
            from: PathBuf::from("/w"),
            to: PathBuf::from("out/inputs"),
        };
        let moved = |p: &str| resolve(Path::new("base"), Path::new(p), Some(&r));
        assert_eq!(
            moved("/w/ex/../robots/r.urdf"),
            PathBuf::from("out/inputs/robots/r.urdf")
        );
        assert_eq!(
            moved("/elsewhere/r.urdf"),
            PathBuf::from("/elsewhere/r.urdf")
        );
        assert_eq!(moved("rel/r.urdf"), PathBuf::from("base/rel/r.urdf"));
    }
}
