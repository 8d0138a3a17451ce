//! The typed, resolved description of a scenario: what to simulate (docs/scenario.md names every
//! key). [`ScenarioSpec`] and its sections are plain serde data with no file format: coop-scenario
//! reads the TOML files (includes, overrides, errors with file, line and key) into it, and the
//! value checks that need no file position are [`crate::validate`]'s. Paths are absolute.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use coop_system::{Object, SystemError};

use serde::{Deserialize, Serialize};

use crate::distribution::DistributionSpec;
use crate::disturbance::DisturbanceSpec;
use crate::faults::FaultSpec;
use crate::integrator::IntegratorKind;

/// Reads an object file into an [`Object`] when a run is set up ([`crate::setup::objects`]): the
/// simulation takes objects without knowing their file format; coop-scenario's loader gives the
/// TOML reader (coop-system's `Object::from_toml_file`).
#[derive(Clone)]
pub struct ObjectReader(Arc<ReadObject>);

/// What an [`ObjectReader`] calls.
type ReadObject = dyn Fn(&Path) -> Result<Object, SystemError> + Send + Sync;

impl ObjectReader {
    /// A reader from a function.
    pub fn new(
        read: impl Fn(&Path) -> Result<Object, SystemError> + Send + Sync + 'static,
    ) -> Self {
        ObjectReader(Arc::new(read))
    }

    /// The object of the file at `path`.
    pub fn read(&self, path: &Path) -> Result<Object, SystemError> {
        (self.0)(path)
    }
}

impl std::fmt::Debug for ObjectReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ObjectReader")
    }
}

/// The keys of a section decoded later by another crate's serde types ([`RawSection`],
/// [`ControllerEntry`]).
pub type Table = serde_json::Map<String, serde_json::Value>;

/// How a [`ScenarioSpec`] was loaded beyond its files: the options that change it, recorded in the
/// run's log (`coop run --from` applies them again).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadRecord {
    /// The `--controller` given, if any.
    pub controller: Option<String>,
    /// Every override applied, in order, as `KEY=VALUE` (VALUE a TOML value): `--set`,
    /// `--allow-long`, a sweep's keys, `--log-rate` (as `logging.rate`).
    pub sets: Vec<String>,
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

/// What a grasp event does (`action` of a `[[grasp_events]]` entry).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspAction {
    /// The arm lets go of the object: it leaves the grasp map, the object-space model and the
    /// wrench distribution, and its tip follows a retreat path of its own.
    Release,
    /// A released arm takes hold again at its tip's pose, if that is within the tolerance of the
    /// target grasp frame; otherwise a `grasp_failed` event and the arm stays free.
    Grasp,
}

/// One grasp event at run time (`[[grasp_events]]`, docs/scenario.md "Grasp events").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspEventSpec {
    /// Time of the event, s (in [0, duration − control_period]; it happens at the start of the
    /// control step nearest to it).
    pub at: f64,
    /// Name of the arm (an `[[arms]]` entry).
    pub arm: String,
    /// `"release"` or `"grasp"`.
    pub action: GraspAction,
    /// `grasp` only: the object file's grasp frame to take hold at (default: the arm's own
    /// `grasp`). The released arm's path ends on it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<String>,
    /// `release` only: how far (m, ≥ 0) the tip retreats from the object, against the grasp's
    /// contact normal, before it moves on (default [`DEFAULT_APPROACH`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub approach: Option<f64>,
    /// `grasp` only: the largest distance (m, > 0) of the tip from the target frame at which the
    /// grasp forms (default [`DEFAULT_GRASP_TOLERANCE`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// `grasp` only, rigid grasps: the largest angle (rad, > 0) between the tip's and the target
    /// frame's orientation (default [`DEFAULT_ANGLE_TOLERANCE`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_tolerance: Option<f64>,
}

/// Default `approach` of a release event, m.
pub const DEFAULT_APPROACH: f64 = 0.03;
/// Default `tolerance` of a grasp event, m.
pub const DEFAULT_GRASP_TOLERANCE: f64 = 0.005;
/// Default `angle_tolerance` of a grasp event, rad.
pub const DEFAULT_ANGLE_TOLERANCE: f64 = 0.05;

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
    /// The keys (the TOML section's values as serde data: tables, arrays, strings, numbers,
    /// booleans; coop-scenario refuses a value JSON cannot hold, such as `nan`).
    pub table: Table,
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
    /// `velocity_limits` as written (None: off, [`SimulationSpec::joint_speed_limits`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_limits: Option<bool>,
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

    /// Whether the URDF velocity limits constrain the joint speeds: `velocity_limits` as
    /// written, else off (`true` with the reduced plant is refused at load).
    pub fn joint_speed_limits(&self) -> bool {
        self.velocity_limits == Some(true)
    }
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
/// 1 / (interval · control_period); [`ScenarioSpec::log_rate_warning`] says when it differs.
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
    pub params: Table,
    /// File the entry comes from.
    pub file: PathBuf,
    /// 1-based line of the entry's header.
    pub line: usize,
}

/// A scenario as the simulation takes it: every section resolved and typed, paths absolute.
/// coop-scenario's `Scenario` loads one from files (TOML, includes, overrides) and derefs to it.
#[derive(Debug, Clone)]
pub struct ScenarioSpec {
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
    /// Reads `object.file` when the run is set up.
    pub object_reader: ObjectReader,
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
    /// Grasp events at run time (`[[grasp_events]]`; default none).
    pub grasp_events: Vec<GraspEventSpec>,
    /// The load options that shaped it.
    pub loaded_with: LoadRecord,
}

/// For an error inside a section decoded after loading (`[reference]`, `[controllers.NAME]`):
/// the 1-based line and column of the key the message names (`unknown field `k``, or `key`),
/// searched from the section's header line to the next header; the header itself otherwise.
pub fn locate_key(file: &Path, header_line: usize, message: &str, key: &str) -> (usize, usize) {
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

impl ScenarioSpec {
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
