//! Scenario files (TOML): what to simulate. See docs/scenario.md for every key.
//!
//! Loading: each file is deserialized on its own (serde, `deny_unknown_fields` everywhere), so a
//! syntax error, unknown key or wrong type is reported with that file's path, line, column and
//! dotted key. `include = "common.toml"` (or a list) pulls in other files, relative to the
//! including file; includes are read first, in order, and the including file wins. Sections
//! replace the included section as a whole, except `[simulation]`, `[logging]` and
//! `[controllers.NAME]` entries, which merge key by key (controllers by name). Relative paths
//! (URDFs, object files) are resolved against the file that names them.

use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::distribution::DistributionSpec;
use crate::disturbance::DisturbanceSpec;
use crate::faults::FaultSpec;
use crate::integrator::IntegratorKind;
use crate::ScenarioError;

mod overrides;
pub use overrides::Override;

/// How to load a scenario ([`Scenario::load_with`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct LoadOptions<'a> {
    /// Replaces the file's `controller` key (the CLI's `--controller`).
    pub controller: Option<&'a str>,
    /// Overrides applied in order after the includes are merged (a sweep's keys, `KEY=VALUE` texts).
    pub sets: &'a [Override],
    /// Where a run's input files were extracted to (`coop run --from`): absolute references into
    /// the original tree read the extracted copies instead.
    pub relocate: Option<&'a Relocation>,
}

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
    fn apply(&self, p: &Path) -> Option<PathBuf> {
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

/// How a [`Scenario`] was loaded beyond its files: the options that change it, recorded in the
/// run's log (`coop run --from` applies them again).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadRecord {
    /// The `--controller` given, if any.
    pub controller: Option<String>,
    /// Every override applied, in order, as `KEY=VALUE` (VALUE a TOML value): `--set`,
    /// `--allow-long`, a sweep's keys, `--log-rate` (as `logging.rate`).
    pub sets: Vec<String>,
}

/// `include = "a.toml"` or `include = ["a.toml", "b.toml"]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(untagged)]
enum Includes {
    #[default]
    None,
    One(String),
    Many(Vec<String>),
}

/// One arm (`[[arms]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// Unique name of the arm (used in logs, faults and mismatch).
    pub name: String,
    /// URDF file, relative to the scenario file that names it (made absolute on load).
    pub urdf: PathBuf,
    /// Base link of the chain in the URDF.
    pub base_link: String,
    /// Tip link (the end effector that holds the grasp).
    pub tip_link: String,
    /// Position of the base link in the world, m.
    #[serde(default)]
    pub base_position: [f64; 3],
    /// Orientation of the base link in the world, roll-pitch-yaw in rad.
    #[serde(default)]
    pub base_rpy: [f64; 3],
    /// Name of the grasp on the object this arm holds (from the object file).
    pub grasp: String,
    /// `"point"` (tip position only, the paper's case; default), `"rigid"` (full pose) or
    /// `"contact"` (a frictional point contact in the constrained plant: it can slip and open).
    #[serde(default)]
    pub grasp_kind: GraspKindSpec,
    /// Coulomb friction coefficient μ (> 0) of a contact grasp (required with
    /// `grasp_kind = "contact"`, refused otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<f64>,
    /// Torsional friction coefficient μ_t (m, ≥ 0) of a contact grasp on a spatial object (a soft
    /// finger); default 0 (a point contact).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torsional_friction: Option<f64>,
    /// Initial joint guess for inverse kinematics (length = the chain's dof; default zeros).
    #[serde(default)]
    pub initial_joints: Option<Vec<f64>>,
    /// Null-space posture task of a redundant arm (n > t), passed to coop-system's
    /// `SystemOptions::posture`; default none.
    #[serde(default)]
    pub posture: Option<PostureSpec>,
}

/// `posture = { q, kp, kd }` on an `[[arms]]` entry: the null-space posture task
/// `τ_posture = kp (q − q_joints) − kd q̇`, applied through `(I − Jᵀ J̄ᵀ)` so that it does not reach
/// the grasp (coop-system `Posture`; docs/system.md). Only for redundant arms (joints > task
/// dimension of the grasp).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PostureSpec {
    /// Preferred joint angles, rad (length = the chain's dof); default: the arm's start
    /// configuration (the inverse-kinematics solution at the start pose).
    #[serde(default)]
    pub q: Option<Vec<f64>>,
    /// Stiffness, N m/rad (≥ 0).
    pub kp: f64,
    /// Damping, N m s/rad (≥ 0).
    pub kd: f64,
}

/// How an arm holds the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GraspKindSpec {
    /// The tip origin sits on the grasp point; its orientation is free.
    #[default]
    Point,
    /// The tip frame coincides with the grasp frame.
    Rigid,
    /// A frictional point contact (the controller's model: a point grasp).
    Contact,
}

impl From<GraspKindSpec> for coop_system::GraspKind {
    fn from(g: GraspKindSpec) -> coop_system::GraspKind {
        match g {
            GraspKindSpec::Point => coop_system::GraspKind::Point,
            GraspKindSpec::Rigid => coop_system::GraspKind::Rigid,
            GraspKindSpec::Contact => coop_system::GraspKind::Point,
        }
    }
}

/// Which object dynamics the plant and the nominal model use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObjectModelKind {
    /// M0 = diag(m, m, I) (planar) or the Newton–Euler rigid body (spatial), from the object file.
    #[default]
    Physical,
    /// The paper's printed Section 6 matrices M0 = C0 = `[[1,0,0],[0,1,1],[0,0,1]]`, g0 = `[0, −9.8, 0]`
    /// (planar only; not symmetric, not physical — docs/paper.md §3).
    Paper,
}

/// `[object]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Object config file (`objects/*.toml`), relative to the scenario file.
    pub file: PathBuf,
    /// Object dynamics model; overrides the object file's `model` when given.
    #[serde(default)]
    pub model: Option<ObjectModelKind>,
    /// Start pose in object coordinates (planar `[x, y, θ]`); default: the reference at t = 0.
    #[serde(default)]
    pub initial_pose: Option<Vec<f64>>,
    /// Added to the start pose (the initial tracking error e(0) = this).
    #[serde(default)]
    pub initial_pose_error: Option<Vec<f64>>,
    /// Start velocity; default: the reference velocity at t = 0.
    #[serde(default)]
    pub initial_velocity: Option<Vec<f64>>,
}

/// A section whose keys are decoded later by another crate's serde type (the reference by
/// coop-control's trajectory configs, controllers by its gain structs), with where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct RawSection {
    /// The keys.
    pub table: toml::Table,
    /// File the section comes from.
    pub file: PathBuf,
    /// 1-based line of the section's header.
    pub line: usize,
    /// (key, origin) of each key of the section an override set (`reference.foo` by `--set
    /// reference.foo=1`): an error naming such a key is located at the override, not in the file.
    pub overridden: Vec<(String, String)>,
}

/// `[mismatch]`: how the TRUE plant differs from the controller's nominal model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MismatchSpec {
    /// True object mass = nominal × this.
    #[serde(default = "one")]
    pub object_mass_scale: f64,
    /// True object rotational inertia = nominal × this.
    #[serde(default = "one")]
    pub object_inertia_scale: f64,
    /// Per arm (by name): true link masses and inertias = nominal × this.
    #[serde(default)]
    pub link_mass_scale: BTreeMap<String, f64>,
}

fn one() -> f64 {
    1.0
}

impl Default for MismatchSpec {
    fn default() -> Self {
        MismatchSpec {
            object_mass_scale: 1.0,
            object_inertia_scale: 1.0,
            link_mass_scale: BTreeMap::new(),
        }
    }
}

/// Which plant integrates the motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// Arms and object as one constrained multibody system (joint torques in, grasp forces out).
    #[default]
    Constrained,
    /// The coupled object-space model Ω v̇0 + Ψ v0 + Γ = u − F_d integrated directly.
    Reduced,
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
    /// [`crate::validate::MAX_PLANT_STEPS`]).
    pub max_plant_steps: Option<u64>,
    /// The largest grasp constraint violation (m) a run may show and be ok.
    pub constraint_tolerance: Option<f64>,
    /// The URDF position limits as hard stops in the constrained plant (default on there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_limits: Option<bool>,
    /// Squeeze f (N) of contact grasps: the internal force pushing every contact with f along
    /// its normal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub squeeze: Option<f64>,
}

/// `[simulation]` resolved with defaults.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulationSpec {
    /// Run length in s (required).
    pub duration: f64,
    /// Control period in s (default 0.001).
    pub control_period: f64,
    /// Plant (default constrained).
    pub plant: PlantKind,
    /// Integrator (default rk4).
    pub integrator: IntegratorKind,
    /// RK4 steps per control period (default 1).
    pub substeps: usize,
    /// Dormand–Prince relative tolerance (default 1e-9).
    pub rtol: f64,
    /// Dormand–Prince absolute tolerance (default 1e-12).
    pub atol: f64,
    /// Settling tolerance on the position error norm, m (default 1e-3).
    pub settling_tolerance: f64,
    /// Singularity bound on σ_min of each arm's grasp Jacobian rows (default 1e-3).
    pub singularity_threshold: f64,
    /// Divergence bound on the tracking error norm (default 10).
    pub divergence_bound: f64,
    /// Internal force f_int, stacked (default zeros).
    pub internal_force: Option<Vec<f64>>,
    /// Baumgarte gains [α, β] (default [20, 100]).
    pub baumgarte: [f64; 2],
    /// Post-step projection onto the grasp constraints (default true).
    pub projection: bool,
    /// The most plant steps (control steps × RK4 substeps) the run may take; a scenario beyond it
    /// is refused at load (default [`crate::validate::MAX_PLANT_STEPS`]).
    pub max_plant_steps: u64,
    /// The largest grasp constraint violation, m, of a run that is ok (default 1e-3; summary
    /// `max_constraint_violation` above it makes the run ok = false with a reason).
    pub constraint_tolerance: f64,
    /// `joint_limits` as written (None: the default, [`SimulationSpec::joint_stops`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_limits: Option<bool>,
    /// Squeeze f (N) of contact grasps (the internal-force set-point pushing every contact with f
    /// along its normal); none by default.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub squeeze: Option<f64>,
}

impl SimulationSpec {
    /// Whether the URDF position limits act as hard stops: `joint_limits` as written, else on
    /// with the constrained plant (the reduced plant has none: its joints follow from inverse
    /// kinematics; `joint_limits = true` with it is refused at load).
    pub fn joint_stops(&self) -> bool {
        self.joint_limits
            .unwrap_or(self.plant == PlantKind::Constrained)
    }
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

/// `[logging]` resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoggingSpec {
    /// Log rate in Hz (default 100; 0 disables the MCAP file).
    pub rate: f64,
    /// Frame transforms on (default true).
    pub frame_transforms: bool,
}

/// Control steps between two logged samples at `rate` Hz (> 0) with the control period
/// `control_period` s: the nearest whole number, at least 1. The rate honoured is
/// 1 / (interval · control_period); [`Scenario::log_rate_warning`] says when it differs.
pub fn log_interval(rate: f64, control_period: f64) -> u64 {
    ((1.0 / (rate * control_period)).round() as u64).max(1)
}

/// One `[controllers.NAME]` entry: its `kind` and the rest of its keys, decoded by the
/// controller factory (coop-control's gain structs) at build time.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerEntry {
    /// Name of the entry (the table key).
    pub name: String,
    /// `kind = "ftismc" | "ctc" | "pdg"`.
    pub kind: String,
    /// The other keys of the table.
    pub params: toml::Table,
    /// File the entry comes from.
    pub file: PathBuf,
    /// 1-based line of the entry's header.
    pub line: usize,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    #[serde(default)]
    include: Includes,
    name: Option<String>,
    description: Option<String>,
    gravity: Option<[f64; 3]>,
    object: Option<ObjectSpec>,
    arms: Option<Vec<ArmSpec>>,
    reference: Option<toml::Spanned<toml::Table>>,
    controller: Option<String>,
    controllers: Option<BTreeMap<String, toml::Spanned<toml::Table>>>,
    disturbance: Option<DisturbanceSpec>,
    mismatch: Option<MismatchSpec>,
    faults: Option<FaultSpec>,
    simulation: Option<SimulationSpecFile>,
    logging: Option<LoggingSpecFile>,
    distribution: Option<DistributionSpec>,
}

/// A fully loaded scenario: every section resolved, paths absolute.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The top file.
    pub path: PathBuf,
    /// Every file read (top file last), for attachments.
    pub files: Vec<PathBuf>,
    /// Name (default: the file stem).
    pub name: String,
    /// Free text.
    pub description: Option<String>,
    /// Gravity in the world frame, m/s² (default [0, −9.81, 0]).
    pub gravity: [f64; 3],
    /// Object.
    pub object: ObjectSpec,
    /// Arms.
    pub arms: Vec<ArmSpec>,
    /// `[reference]`: a coop-control trajectory config (planar `kind = "circle" | "sinusoid" |
    /// "waypoints"`; spatial likewise), decoded when the object's kind is known.
    pub reference: RawSection,
    /// Name of the selected controller entry.
    pub controller: String,
    /// All controller entries by name.
    pub controllers: BTreeMap<String, ControllerEntry>,
    /// Disturbance F_d(t) (default none).
    pub disturbance: DisturbanceSpec,
    /// Plant mismatch (default none).
    pub mismatch: MismatchSpec,
    /// Faults (default none).
    pub faults: FaultSpec,
    /// Simulation settings.
    pub simulation: SimulationSpec,
    /// Logging settings.
    pub logging: LoggingSpec,
    /// How the object wrench is split over the arms (default: the pseudo-inverse).
    pub distribution: DistributionSpec,
    /// The load options that shaped it.
    pub loaded_with: LoadRecord,
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(offset, |p| offset - p - 1) + 1;
    (line, col)
}

/// The dotted key at byte `offset`: the last table header above it plus the key on its line.
fn key_at(text: &str, offset: usize) -> String {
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

/// For an error inside a section decoded after loading (`[reference]`, `[controllers.NAME]`):
/// the 1-based line and column of the key the message names (`unknown field `k``, or `key`),
/// searched from the section's header line to the next header; the header itself otherwise.
pub(crate) fn locate_key(
    file: &Path,
    header_line: usize,
    message: &str,
    key: &str,
) -> (usize, usize) {
    let named = message
        .split("unknown field `")
        .nth(1)
        .and_then(|r| r.split('`').next())
        .map(str::to_string)
        .or_else(|| (!key.is_empty()).then(|| key.to_string()));
    let (Some(name), Ok(text)) = (named, coop_dynamics::read_text(file)) else {
        return (header_line, 1);
    };
    for (i, line) in text.lines().enumerate().skip(header_line) {
        let t = line.trim_start();
        if t.starts_with('[') && !t.starts_with("[[") && i + 1 > header_line {
            break;
        }
        let mut from = 0;
        while let Some(p) = line[from..].find(name.as_str()) {
            let at = from + p;
            let before = line[..at].chars().next_back();
            let after = line[at + name.len()..].trim_start().chars().next();
            let starts = before.map_or(true, |c| {
                c.is_whitespace() || c == '{' || c == ',' || c == '.'
            });
            if starts && matches!(after, Some('=') | Some('.')) {
                return (i + 1, line[..at].chars().count() + 1);
            }
            from = at + name.len();
        }
    }
    (header_line, 1)
}

fn toml_error(file: &Path, text: &str, e: &toml::de::Error) -> ScenarioError {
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

struct Loaded {
    file: ScenarioFile,
    path: PathBuf,
    text: String,
}

/// Merges one file's `[controllers.*]` entries into `controllers`: a later file's keys replace an
/// earlier one's, and the entry remembers the file and line it was last given in.
fn merge_controllers(
    l: &Loaded,
    controllers: &mut BTreeMap<String, ControllerEntry>,
) -> Result<(), ScenarioError> {
    for (name, t) in l.file.controllers.iter().flatten() {
        let (line, _) = line_col(&l.text, t.span().start);
        let mut params = t.get_ref().clone();
        let kind = params.remove("kind");
        let entry = controllers
            .entry(name.clone())
            .or_insert_with(|| ControllerEntry {
                name: name.clone(),
                kind: String::new(),
                params: toml::Table::new(),
                file: l.path.clone(),
                line,
            });
        entry.file = l.path.clone();
        entry.line = line;
        match kind {
            Some(toml::Value::String(k)) => entry.kind = k,
            Some(other) => {
                return Err(ScenarioError::Toml {
                    file: l.path.clone(),
                    line,
                    column: 1,
                    key: format!("controllers.{name}.kind"),
                    message: format!("expected a string, found {}", other.type_str()),
                })
            }
            None => {}
        }
        for (k, v) in params {
            entry.params.insert(k, v);
        }
    }
    Ok(())
}

fn read_file(
    path: &Path,
    what: &'static str,
    relocate: Option<&Relocation>,
    stack: &mut Vec<PathBuf>,
    out: &mut Vec<Loaded>,
) -> Result<(), ScenarioError> {
    let text = coop_dynamics::read_text(path).map_err(|source| ScenarioError::Io {
        what,
        path: path.to_path_buf(),
        source,
    })?;
    let canon = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    if stack.contains(&canon) {
        return Err(ScenarioError::IncludeCycle {
            file: stack.last().cloned().unwrap_or_default(),
            again: path.to_path_buf(),
        });
    }
    let mut file: ScenarioFile = toml::from_str(&text).map_err(|e| toml_error(path, &text, &e))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    if let Some(o) = &mut file.object {
        o.file = resolve(&dir, &o.file, relocate);
    }
    if let Some(arms) = &mut file.arms {
        for a in arms {
            a.urdf = resolve(&dir, &a.urdf, relocate);
        }
    }
    let includes = match std::mem::take(&mut file.include) {
        Includes::None => vec![],
        Includes::One(s) => vec![s],
        Includes::Many(v) => v,
    };
    stack.push(canon);
    for inc in includes {
        let inc = resolve(&dir, Path::new(&inc), relocate);
        read_file(&inc, "include", relocate, stack, out)?;
    }
    stack.pop();
    out.push(Loaded {
        file,
        path: path.to_path_buf(),
        text,
    });
    Ok(())
}

macro_rules! merge_fields {
    ($dst:expr, $src:expr; $($f:ident),*) => { $( if $src.$f.is_some() { $dst.$f = $src.$f.clone(); } )* };
}

impl Scenario {
    /// The `[[arms]] posture` keys as coop-system posture tasks, one entry per arm (empty when no
    /// arm has one). A posture without `q` takes the arm's part of `q_start` (flat joint angles, arm
    /// by arm, `dofs[i]` each), the start configuration.
    pub fn posture_tasks(
        &self,
        dofs: &[usize],
        q_start: &[f64],
    ) -> Vec<Option<coop_system::Posture>> {
        if self.arms.iter().all(|a| a.posture.is_none()) {
            return Vec::new();
        }
        let mut offset = 0;
        let mut out = Vec::with_capacity(self.arms.len());
        for (a, &n) in self.arms.iter().zip(dofs) {
            out.push(a.posture.as_ref().map(|p| {
                coop_system::Posture {
                    q: p.q
                        .clone()
                        .unwrap_or_else(|| q_start[offset..offset + n].to_vec()),
                    kp: p.kp,
                    kd: p.kd,
                }
            }));
            offset += n;
        }
        out
    }

    /// Reads a scenario file and its includes. `controller_override` (the CLI's `--controller`)
    /// replaces the file's `controller` key.
    pub fn load(
        path: impl AsRef<Path>,
        controller_override: Option<&str>,
    ) -> Result<Scenario, ScenarioError> {
        let options = LoadOptions {
            controller: controller_override,
            ..LoadOptions::default()
        };
        Scenario::load_with(path, &options)
    }

    /// Reads a scenario file and its includes, then applies `options` (the controller override and
    /// the `--set` overrides, see [`Override`]) before validating.
    pub fn load_with(
        path: impl AsRef<Path>,
        options: &LoadOptions,
    ) -> Result<Scenario, ScenarioError> {
        let controller_override = options.controller;
        let path = path.as_ref();
        let mut loaded = Vec::new();
        read_file(
            path,
            "scenario",
            options.relocate,
            &mut Vec::new(),
            &mut loaded,
        )?;
        let top = path.to_path_buf();
        let mut m = ScenarioFile::default();
        let mut sim = SimulationSpecFile::default();
        let mut log = LoggingSpecFile::default();
        let mut controllers: BTreeMap<String, ControllerEntry> = BTreeMap::new();
        let mut reference: Option<RawSection> = None;
        for l in &loaded {
            let f = &l.file;
            merge_fields!(m, f; name, description, gravity, object, arms, controller, disturbance, mismatch, faults, distribution);
            if let Some(r) = &f.reference {
                let (line, _) = line_col(&l.text, r.span().start);
                reference = Some(RawSection {
                    table: r.get_ref().clone(),
                    file: l.path.clone(),
                    line,
                    overridden: Vec::new(),
                });
            }
            if let Some(s) = &f.simulation {
                merge_fields!(sim, s; duration, control_period, plant, integrator, substeps, rtol, atol,
                    settling_tolerance, singularity_threshold, divergence_bound, internal_force, baumgarte,
                    projection, max_plant_steps, constraint_tolerance, joint_limits, squeeze
                );
            }
            if let Some(s) = &f.logging {
                merge_fields!(log, s; rate, frame_transforms);
            }
            merge_controllers(l, &mut controllers)?;
        }
        let mut merged = overrides::Merged {
            top: &top,
            file: &mut m,
            simulation: &mut sim,
            logging: &mut log,
            controllers: &mut controllers,
            reference: &mut reference,
            relocate: options.relocate,
        };
        overrides::apply(&mut merged, options.sets)?;
        let missing = |key: &str| ScenarioError::Missing {
            file: top.clone(),
            key: key.to_string(),
        };
        let invalid = |key: &str, message: String| ScenarioError::Invalid {
            file: top.clone(),
            key: key.to_string(),
            message,
        };
        for (name, c) in &controllers {
            if c.kind.is_empty() {
                return Err(ScenarioError::Missing {
                    file: c.file.clone(),
                    key: format!("controllers.{name}.kind"),
                });
            }
        }
        let controller = match controller_override {
            Some(o) => o.to_string(),
            None => m.controller.clone().ok_or_else(|| missing("controller"))?,
        };
        if !controllers.contains_key(&controller) {
            let names: Vec<_> = controllers.keys().cloned().collect();
            return Err(invalid(
                "controller",
                format!(
                    "no entry [controllers.{controller}] (entries: {})",
                    names.join(", ")
                ),
            ));
        }
        let object = m.object.clone().ok_or_else(|| missing("object"))?;
        let arms = m.arms.clone().ok_or_else(|| missing("arms"))?;
        let mismatch = m.mismatch.clone().unwrap_or_default();
        let duration = sim.duration.ok_or_else(|| missing("simulation.duration"))?;
        let simulation = SimulationSpec {
            duration,
            control_period: sim.control_period.unwrap_or(1e-3),
            plant: sim.plant.unwrap_or_default(),
            integrator: sim.integrator.unwrap_or_default(),
            substeps: sim.substeps.unwrap_or(1),
            rtol: sim.rtol.unwrap_or(1e-9),
            atol: sim.atol.unwrap_or(1e-12),
            settling_tolerance: sim.settling_tolerance.unwrap_or(1e-3),
            singularity_threshold: sim.singularity_threshold.unwrap_or(1e-3),
            divergence_bound: sim.divergence_bound.unwrap_or(10.0),
            internal_force: sim.internal_force.clone(),
            baumgarte: sim.baumgarte.unwrap_or([20.0, 100.0]),
            projection: sim.projection.unwrap_or(true),
            max_plant_steps: sim
                .max_plant_steps
                .unwrap_or(crate::validate::MAX_PLANT_STEPS),
            constraint_tolerance: sim.constraint_tolerance.unwrap_or(1e-3),
            joint_limits: sim.joint_limits,
            squeeze: sim.squeeze,
        };
        let logging = LoggingSpec {
            rate: log.rate.unwrap_or(100.0),
            frame_transforms: log.frame_transforms.unwrap_or(true),
        };
        let gravity = m.gravity.unwrap_or([0.0, -9.81, 0.0]);
        let reference = reference.ok_or_else(|| missing("reference"))?;
        let name = m.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
        let scenario = Scenario {
            path: top.clone(),
            files: loaded.iter().map(|l| l.path.clone()).collect(),
            name,
            description: m.description.clone(),
            gravity,
            object,
            arms,
            reference,
            controller,
            controllers,
            disturbance: m.disturbance.clone().unwrap_or_default(),
            mismatch,
            faults: m.faults.clone().unwrap_or_default(),
            simulation,
            logging,
            distribution: m.distribution.clone().unwrap_or_default(),
            loaded_with: LoadRecord {
                controller: controller_override.map(str::to_string),
                sets: options
                    .sets
                    .iter()
                    .map(|o| format!("{}={}", o.key, o.value))
                    .collect(),
            },
        };
        crate::validate::scenario_values(&scenario)?;
        Ok(scenario)
    }

    /// Replaces `logging.rate` (the command line's `--log-rate`), checked as the file key is.
    pub fn set_log_rate(&mut self, rate: f64) -> Result<(), ScenarioError> {
        crate::validate::log_rate(rate).map_err(|message| ScenarioError::Invalid {
            file: self.path.clone(),
            key: "logging.rate".into(),
            message,
        })?;
        self.logging.rate = rate;
        let value = toml::Value::Float(rate);
        self.loaded_with.sets.push(format!("logging.rate={value}"));
        Ok(())
    }

    /// A warning when `logging.rate` is not a whole fraction of the control rate and the log
    /// therefore samples at another rate (333 Hz at 1 kHz logs every 3rd step, at 333.33 Hz;
    /// 5000 Hz logs every step, at 1000 Hz); `None` when the rate is honoured or logging is off.
    pub fn log_rate_warning(&self) -> Option<String> {
        let (rate, dt) = (self.logging.rate, self.simulation.control_period);
        if rate <= 0.0 {
            return None;
        }
        let every = log_interval(rate, dt);
        let honoured = 1.0 / (every as f64 * dt);
        ((honoured - rate).abs() > 1e-9 * rate).then(|| {
            format!(
                "logging.rate {rate} Hz is logged at {honoured:.6} Hz (every {every} control step(s) of {dt} s): \
                 the log samples whole control steps, so choose {} Hz / k (k = 1, 2, …)",
                1.0 / dt
            )
        })
    }

    /// The selected controller entry.
    pub fn controller_entry(&self) -> &ControllerEntry {
        &self.controllers[&self.controller]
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
