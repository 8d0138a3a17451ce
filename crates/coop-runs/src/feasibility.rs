//! Feasibility of a scenario without running it: what `coop check` reports (`--json` prints the
//! [`Feasibility`] itself).
//!
//! 1. The scenario loaded (the caller did: [`coop_scenario::Scenario::load`] and its validation).
//! 2. Every arm's chain builds ([`coop_sim::setup::arm_chains`], as a run builds it); the object file loads; every arm's
//!    grasp is on the object and its task space fits the arm; the values that need the model
//!    ([`coop_sim::validate::against_model`]).
//! 3. Every `[controllers.NAME]` entry builds (gains), the disturbance and the faults resolve, the
//!    reference builds, the nominal cooperative system assembles.
//! 4. The start pose: inverse kinematics as `coop run` does it (coop-system's
//!    `CooperativeSystem::place_arm_in_limits`, arm by arm so that one unreachable arm does not hide the
//!    others); the joints found are in [`ArmFeasibility::start_joints`].
//! 5. A sweep of the reference over the run (`samples` of them): per arm and sample, inverse
//!    kinematics onto its grasp (warm-started from the previous sample, so the arm stays on one
//!    branch), the smallest singular value of its task Jacobian against
//!    `simulation.singularity_threshold`, joint position limits, and the joint torques the nominal
//!    model needs to follow the reference: `u = Ω ẍ0d + Ψ v0 + Γ + F_d(t)` (eq. 16 solved for u with
//!    v̇0 = ẍ0d, i.e. gravity, inertia, velocity terms and the disturbance, no tracking error),
//!    distributed to the joints as in a run, against the torque limits (`faults.torque_limit`, else
//!    the URDF `effort` limits).
//!
//! Problems ([`Level::Fail`]) are what would make a run fail or be meaningless: a load error, an
//! unreachable grasp, a start pose outside the URDF joint position limits (the error `coop run`
//! gives), a singular configuration, a torque above its limit. Joint position limits along the
//! path are warnings (with `simulation.joint_limits` the plant's stops hold a joint there). A redundant arm without a posture task is a warning, with the text of the
//! `redundancy` event a run logs.

use std::path::{Component, Path, PathBuf};

use coop_control::Trajectory;
use coop_dynamics::{Chain, JointLimits};
use coop_system::{
    task_dimension, CooperativeSystem, GraspKind, IkOptions, Object, ObjectModel, ObjectSpace,
    SystemError, SystemOptions,
};
use nalgebra::{DVector, Isometry3, Vector3};
use serde::Serialize;

use coop_sim::controllers::build_controller;
use coop_sim::disturbance::Disturbance;
use coop_sim::faults::{Faults, TorqueLimit};
use coop_sim::pose::SimPose;
use coop_sim::setup::{
    arm_chains, joint_guess, objects, redundancy_message, start_ik_error, start_pose,
};
use coop_sim::ScenarioSpec;
use coop_sim::SimError;

mod friction;
use friction::FrictionSweep;
pub use friction::{least_squeeze, ContactFeasibility, SqueezeFeasibility};

/// The most reference samples a check sweeps (each costs an inverse kinematics per arm and a model
/// evaluation). `coop check crates/coop-cli/tests/data/reachable.toml --samples 100000` (two
/// 2-joint arms) takes 1.6 s in the workspace's dev profile, so the limit bounds a check of such a
/// scenario to about 16 s.
pub const MAX_SAMPLES: usize = 1_000_000;

/// `samples` must be in 2..=[`MAX_SAMPLES`].
pub fn check_samples(samples: usize) -> Result<(), String> {
    if samples < 2 {
        Err(format!("must be at least 2, got {samples}"))
    } else if samples > MAX_SAMPLES {
        Err(format!(
            "{samples} is more than the limit of {MAX_SAMPLES} samples (a check must end in bounded time)"
        ))
    } else {
        Ok(())
    }
}

/// How serious a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    /// Checked and fine.
    Ok,
    /// For information.
    Info,
    /// Worth a look; the run works.
    Warn,
    /// A problem: the run would fail or be meaningless.
    Fail,
}

/// One line of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// How serious.
    pub level: Level,
    /// What was found, for a person.
    pub message: String,
}

/// Where an arm first could not reach its grasp.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FirstUnreachable {
    /// Time of the sample, s.
    pub t: f64,
    /// Inverse kinematics residual, m (none when the chain rejected the configuration).
    pub residual: Option<f64>,
    /// The reference pose there (flat: planar x, y, θ; spatial x, y, z, qx, qy, qz, qw).
    pub reference_pose: Vec<f64>,
}

/// A value and the time it was reached.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AtTime {
    /// The value.
    pub value: f64,
    /// Time, s.
    pub t: f64,
}

/// One joint along the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointFeasibility {
    /// Joint name (URDF).
    pub name: String,
    /// Largest |τ| the nominal model needs and when (0 at t = 0 when no sample was evaluated).
    pub max_abs_torque: AtTime,
    /// Torque limit, if any.
    pub torque_limit: Option<f64>,
    /// Where the limit comes from (`faults.torque_limit` or `URDF effort`).
    pub torque_limit_source: Option<&'static str>,
    /// `100 (1 − max|τ| / limit)`, %.
    pub headroom_percent: Option<f64>,
    /// The first sample outside the URDF position limits: the joint value and when.
    pub outside_position_limits: Option<AtTime>,
}

/// One arm: where it starts and what the sweep found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmFeasibility {
    /// Arm name.
    pub name: String,
    /// Grasp it holds.
    pub grasp: String,
    /// Joint angles the inverse kinematics chose at the start pose (rad or m), when it reached.
    pub start_joints: Option<Vec<f64>>,
    /// Samples at which the grasp was out of reach.
    pub unreachable_samples: usize,
    /// The first of them.
    pub first_unreachable: Option<FirstUnreachable>,
    /// Smallest σ_min of the task Jacobian along the path and when (none if never reached).
    pub min_sigma: Option<AtTime>,
    /// Per joint.
    pub joints: Vec<JointFeasibility>,
}

/// Everything `coop check` found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Feasibility {
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub file: String,
    /// Selected controller entry.
    pub controller: String,
    /// Reference samples swept (0 when the checks stopped before the sweep).
    pub samples: usize,
    /// The report, in order.
    pub findings: Vec<Finding>,
    /// Per arm (empty when the checks stopped before the start pose).
    pub arms: Vec<ArmFeasibility>,
    /// Number of [`Level::Fail`] findings.
    pub problems: usize,
    /// Number of [`Level::Warn`] findings.
    pub warnings: usize,
    /// Per contact grasp (`grasp_kind = "contact"`): the friction margins along the path and the
    /// squeeze each needs (empty without contact grasps or when the checks stopped before the
    /// sweep).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ContactFeasibility>,
    /// The squeeze the reference needs against `simulation.squeeze` (contact grasps only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub squeeze: Option<SqueezeFeasibility>,
}

impl Feasibility {
    /// True when nothing would make the run fail.
    pub fn ok(&self) -> bool {
        self.problems == 0
    }

    /// The first problem found.
    pub fn first_problem(&self) -> Option<&str> {
        self.findings
            .iter()
            .find(|f| f.level == Level::Fail)
            .map(|f| f.message.as_str())
    }

    fn push(&mut self, level: Level, message: impl Into<String>) {
        match level {
            Level::Fail => self.problems += 1,
            Level::Warn => self.warnings += 1,
            _ => {}
        }
        self.findings.push(Finding {
            level,
            message: message.into(),
        });
    }
    fn ok_(&mut self, m: impl Into<String>) {
        self.push(Level::Ok, m);
    }
    fn info(&mut self, m: impl Into<String>) {
        self.push(Level::Info, m);
    }
    fn warn(&mut self, m: impl Into<String>) {
        self.push(Level::Warn, m);
    }
    fn fail(&mut self, m: impl Into<String>) {
        self.push(Level::Fail, m);
    }
}

/// The path with `a/../` pairs removed lexically (for display: `examples/x/../../robots/a.urdf`
/// reads `robots/a.urdf`).
pub fn short_path(p: &Path) -> String {
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out.iter().collect::<PathBuf>().display().to_string()
}

/// Checks a loaded scenario with `samples` samples of its reference ([`check_samples`]).
/// Errors only for an impossible `samples`; everything the checks find is in the report.
pub fn check(s: &ScenarioSpec, samples: usize) -> Result<Feasibility, SimError> {
    check_samples(samples).map_err(|m| SimError::Config(format!("samples: {m}")))?;
    let mut r = Feasibility {
        scenario: s.name.clone(),
        file: s.path.display().to_string(),
        controller: s.controller.clone(),
        samples: 0,
        findings: Vec::new(),
        arms: Vec::new(),
        problems: 0,
        warnings: 0,
        contacts: Vec::new(),
        squeeze: None,
    };
    let files: Vec<String> = s.files.iter().map(|f| short_path(f)).collect();
    r.ok_(format!(
        "scenario `{}` loads ({} file(s): {})",
        s.name,
        files.len(),
        files.join(", ")
    ));
    if let Some(w) = s.log_rate_warning() {
        r.warn(w);
    }
    if !s.grasp_events.is_empty() {
        r.info(format!(
            "{} grasp event(s) ([[grasp_events]]): the checks below take every arm as holding \
             along the whole path; the released arms' motion and the split over the holding set \
             are `coop run`'s",
            s.grasp_events.len()
        ));
    }
    let Some((chains, object)) = arms_and_object(s, &mut r) else {
        r.info("(further checks need the arms and the object)");
        return Ok(r);
    };
    match object.kind {
        ObjectSpace::Planar => check_typed::<Vector3<f64>, 3>(s, chains, object, samples, &mut r),
        ObjectSpace::Spatial => {
            check_typed::<Isometry3<f64>, 6>(s, chains, object, samples, &mut r)
        }
    }
    Ok(r)
}

/// Stage 2: chains, object, grasps, the values that need them. None when something failed.
fn arms_and_object(s: &ScenarioSpec, r: &mut Feasibility) -> Option<(Vec<Chain>, Object)> {
    let mut chains: Vec<Option<Chain>> = Vec::new();
    for a in &s.arms {
        match arm_chains(s, a) {
            Ok(c) => {
                let c = c.nominal;
                r.ok_(format!(
                    "arm `{}`: chain {} → {} of `{}`: {} joints ({}), {:.4} kg moving",
                    a.name,
                    a.base_link,
                    a.tip_link,
                    short_path(&a.urdf),
                    c.dof(),
                    c.joint_names().join(", "),
                    c.total_mass()
                ));
                chains.push(Some(c));
            }
            Err(e) => {
                r.fail(e.to_string());
                chains.push(None);
            }
        }
    }
    let object = match objects(s) {
        Ok((o, _)) => {
            r.ok_(format!(
                "object `{}` from `{}`: {} ({} model), {} kg, grasps {}",
                o.name,
                short_path(&s.object.file),
                o.kind.name(),
                match o.model {
                    ObjectModel::Physical => "physical",
                    ObjectModel::Paper => "paper",
                },
                o.mass,
                o.grasp_names()
            ));
            Some(o)
        }
        Err(SimError::System { source, .. }) => {
            r.fail(format!(
                "object file `{}`: {source}",
                short_path(&s.object.file)
            ));
            None
        }
        Err(e) => {
            r.fail(e.to_string());
            None
        }
    };
    let o = object?;
    for (a, c) in s.arms.iter().zip(&chains) {
        if o.grasp(&a.grasp).is_none() {
            r.fail(format!(
                "arm `{}`: grasp `{}` is not on object `{}` (its grasps: {}; key arms.grasp)",
                a.name,
                a.grasp,
                o.name,
                o.grasp_names()
            ));
        }
        if let Some(c) = c {
            let kind = GraspKind::from(a.grasp_kind);
            let t = task_dimension(o.kind, kind);
            if t > c.dof() {
                r.fail(format!(
                    "arm `{}`: a {} grasp on a {} object needs {t} task coordinates, the chain has only {} joints",
                    a.name,
                    kind.name(),
                    o.kind.name(),
                    c.dof()
                ));
            }
        }
    }
    if r.problems > 0 {
        return None;
    }
    let chains: Vec<Chain> = chains.into_iter().flatten().collect();
    let dofs: Vec<usize> = chains.iter().map(Chain::dof).collect();
    if let Err(e) = coop_sim::validate::against_model(s, &dofs, o.kind) {
        r.fail(e.to_string());
        return None;
    }
    Some((chains, o))
}

/// Stage 3: controllers, disturbance, faults, reference, the nominal system; then the start pose
/// and the sweep.
fn check_typed<P: SimPose<D>, const D: usize>(
    s: &ScenarioSpec,
    chains: Vec<Chain>,
    object: Object,
    samples: usize,
    r: &mut Feasibility,
) {
    for (name, entry) in &s.controllers {
        let sel = if *name == s.controller {
            " (selected)"
        } else {
            ""
        };
        match build_controller::<P, D>(entry) {
            Ok((_, info)) => r.ok_(format!(
                "controller `{name}`{sel}: kind {}, gains accepted{}",
                info.kind,
                info.observer
                    .map_or(String::new(), |o| format!(", observer {o}"))
            )),
            Err(e) => r.fail(format!("controller `{name}`{sel}: {e}")),
        }
    }
    let disturbance = match Disturbance::new(&s.disturbance, D) {
        Ok(d) => {
            r.ok_("disturbance F_d(t) resolves");
            Some(d)
        }
        Err(e) => {
            r.fail(format!("disturbance: {e}"));
            None
        }
    };
    let arm_names: Vec<String> = s.arms.iter().map(|a| a.name.clone()).collect();
    let dofs: Vec<usize> = chains.iter().map(|c| c.dof()).collect();
    let efforts: Vec<Vec<Option<f64>>> = chains
        .iter()
        .map(|c| c.joint_limits().iter().map(|l| l.effort).collect())
        .collect();
    match Faults::new(&s.faults, &arm_names, &dofs, &efforts, D) {
        Ok(_) => r.ok_("faults and torque limits resolve"),
        Err(e) => r.fail(format!("faults: {e}")),
    }
    let traj = match P::trajectory(&s.reference) {
        Ok(t) => {
            r.ok_(format!(
                "reference (`{}` line {}) builds",
                short_path(&s.reference.file),
                s.reference.line
            ));
            t
        }
        Err(e) => {
            r.fail(format!("reference: {e}"));
            return;
        }
    };
    let grasps = coop_sim::setup::grasp_specs(s);
    let mut sys = match CooperativeSystem::new(
        chains,
        object,
        grasps,
        SystemOptions {
            gravity: Vector3::from(s.gravity),
            // σ_min is compared with the threshold here, so that the sweep goes on past a singularity.
            singular_value_bound: 0.0,
            internal_force: s.simulation.internal_force.clone(),
            ..SystemOptions::default()
        },
    ) {
        Ok(sys) => {
            r.ok_(format!(
                "cooperative system: {} arms, {} joints, object dimension {D}, grasp map {}×{D}",
                sys.arm_count(),
                sys.total_dof(),
                sys.total_task_dim()
            ));
            sys
        }
        Err(e) => {
            r.fail(format!("cooperative system: {e}"));
            return;
        }
    };
    if r.problems > 0 {
        return;
    }
    let Some((q_start, unit)) = place_at_start::<P, D>(s, traj.as_ref(), &mut sys, r) else {
        return;
    };
    let friction = FrictionSweep::new(s, &sys, unit);
    let sweep = Sweep {
        s,
        traj: traj.as_ref(),
        disturbance: disturbance.as_ref(),
        samples,
    };
    sweep.run(&mut sys, q_start, friction, r);
}

/// Stage 4: the start pose as `coop run` computes it; the arms' joints there, or None after a
/// problem that stops the checks.
fn place_at_start<P: SimPose<D>, const D: usize>(
    s: &ScenarioSpec,
    traj: &dyn Trajectory<P, D>,
    sys: &mut CooperativeSystem,
    r: &mut Feasibility,
) -> Option<(Vec<f64>, Option<Vec<f64>>)> {
    let pose0 = match start_pose::<P, D>(s, traj) {
        Ok((p, _)) => p,
        Err(e) => {
            r.fail(format!("start pose: {e}"));
            return None;
        }
    };
    let x_start = pose0.to_system();
    let opts = IkOptions::default();
    let dofs: Vec<usize> = sys.assembly().arms.iter().map(|a| a.dof).collect();
    let mut q = joint_guess(s, &dofs);
    let mut all = true;
    for (i, a) in s.arms.iter().enumerate() {
        let off = sys.assembly().arms[i].joint_offset;
        let mut qi = q[off..off + dofs[i]].to_vec();
        let joints = sys.assembly().arms[i].chain.joint_names().join(", ");
        match sys.place_arm_in_limits(i, &x_start, &mut qi, &opts) {
            Ok(_) => {
                r.info(format!(
                    "arm `{}` starts at q = {} ({joints})",
                    a.name,
                    fmt_numbers(&qi)
                ));
                r.arms.push(arm_entry(s, i, Some(qi.clone()), sys));
            }
            Err(SystemError::OutOfReach {
                grasp, residual, ..
            }) => {
                all = false;
                r.fail(format!(
                    "start pose: arm `{}` cannot reach grasp `{grasp}` (inverse kinematics residual {residual:.3e} m); move its base_position, the reference or object.initial_pose_error, or set arms.initial_joints closer",
                    a.name
                ));
                r.arms.push(arm_entry(s, i, None, sys));
            }
            Err(e @ SystemError::OutsideJointLimits { .. }) => {
                all = false;
                r.fail(format!("start pose: {}", start_ik_error(s, e)));
                r.arms.push(arm_entry(s, i, None, sys));
            }
            Err(e) => {
                all = false;
                r.fail(format!("start pose: arm `{}`: {e}", a.name));
                r.arms.push(arm_entry(s, i, None, sys));
            }
        }
        q[off..off + dofs[i]].copy_from_slice(&qi);
    }
    if all {
        r.ok_("start pose: every arm reaches its grasp (inverse kinematics as in coop run)");
    }
    // The warning `coop run` logs as a `redundancy` event at t = 0, with the same text.
    for (i, a) in s.arms.iter().enumerate() {
        let am = &sys.assembly().arms[i];
        if a.posture.is_none() && am.dof > am.task_dim {
            r.warn(redundancy_message(&a.name, am.dof, am.task_dim));
        }
    }
    // Posture tasks of redundant arms as `coop run` sets them (q defaults to the start
    // configuration), so that the torque sweep includes their null-space torque.
    let postures = s.posture_tasks(&dofs, &q);
    let with_posture: Vec<String> = postures
        .iter()
        .enumerate()
        .filter(|(_, p)| p.is_some())
        .map(|(i, _)| format!("`{}`", s.arms[i].name))
        .collect();
    if let Err(e) = sys.set_posture(postures) {
        r.fail(format!("posture tasks: {e}"));
        return None;
    }
    if !with_posture.is_empty() {
        r.info(format!(
            "posture tasks of {} are in the torque sweep (null-space torque at the IK joints)",
            with_posture.join(", ")
        ));
    }
    if !all {
        return Some((q, None));
    }
    let unit = start_squeeze::<D>(s, sys, &q, &x_start, r).ok()?;
    Some((q, unit))
}

/// `simulation.squeeze` as `coop run` sets it (setup::squeeze_setpoint at the start pose), so
/// that a squeeze the normals cannot make is refused here too and the torque sweep includes it.
/// Returns the set-point of a 1 N squeeze for the friction sweep (none without contact grasps or
/// when their normals cannot squeeze); `Err` after a problem that stops the checks.
fn start_squeeze<const D: usize>(
    s: &ScenarioSpec,
    sys: &mut CooperativeSystem,
    q: &[f64],
    x_start: &coop_system::ObjectPose,
    r: &mut Feasibility,
) -> Result<Option<Vec<f64>>, ()> {
    let contacts = s
        .arms
        .iter()
        .any(|a| a.grasp_kind == coop_sim::scenario::GraspKindSpec::Contact);
    if s.simulation.squeeze.is_none() && !contacts {
        return Ok(None);
    }
    let zeros_q = vec![0.0; q.len()];
    let zeros_v = vec![0.0; D];
    if let Err(e) = sys.update(q, &zeros_q, x_start, &zeros_v) {
        r.fail(e.to_string());
        return Err(());
    }
    if let Some(f) = s.simulation.squeeze {
        let set = coop_sim::setup::squeeze_setpoint(s, sys, x_start, f)
            .map_err(|e| e.to_string())
            .and_then(|f_int| sys.set_internal_force(&f_int).map_err(|e| e.to_string()));
        match set {
            Ok(()) => r.ok_(format!(
                "squeeze {f} N along the contact normals is an internal force (in the torque sweep)"
            )),
            Err(e) => {
                r.fail(e);
                return Err(());
            }
        }
    }
    Ok(coop_sim::setup::squeeze_setpoint(s, sys, x_start, 1.0).ok())
}

fn arm_entry(
    s: &ScenarioSpec,
    i: usize,
    start_joints: Option<Vec<f64>>,
    sys: &CooperativeSystem,
) -> ArmFeasibility {
    let chain = &sys.assembly().arms[i].chain;
    let limits = torque_limits(s, chain);
    ArmFeasibility {
        name: s.arms[i].name.clone(),
        grasp: s.arms[i].grasp.clone(),
        start_joints,
        unreachable_samples: 0,
        first_unreachable: None,
        min_sigma: None,
        joints: chain
            .joint_names()
            .iter()
            .zip(limits)
            .map(|(name, lim)| JointFeasibility {
                name: name.clone(),
                max_abs_torque: AtTime { value: 0.0, t: 0.0 },
                torque_limit: lim.map(|l| l.0),
                torque_limit_source: lim.map(|l| l.1),
                headroom_percent: None,
                outside_position_limits: None,
            })
            .collect(),
    }
}

/// `[a, b, c]` with 4 decimals.
fn fmt_numbers(v: &[f64]) -> String {
    let p: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
    format!("[{}]", p.join(", "))
}

/// A flat object pose with its coordinates named: planar `x 0.1000 m, y …, θ … rad`; spatial
/// (position, then the quaternion [x, y, z, w]) as the scenario writes a pose, position in m and
/// roll, pitch, yaw in rad.
fn fmt_pose(flat: &[f64]) -> String {
    match flat {
        [x, y, th] => format!("x {x:.4} m, y {y:.4} m, θ {th:.4} rad"),
        [x, y, z, qx, qy, qz, qw] => {
            let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                *qw, *qx, *qy, *qz,
            ));
            // `+ 0.0` prints -0.0 as 0.0000.
            let (roll, pitch, yaw) = q.euler_angles();
            let (roll, pitch, yaw) = (roll + 0.0, pitch + 0.0, yaw + 0.0);
            format!(
                "x {x:.4} m, y {y:.4} m, z {z:.4} m, roll {roll:.4} rad, pitch {pitch:.4} rad, yaw {yaw:.4} rad"
            )
        }
        other => fmt_numbers(other),
    }
}

/// Torque limit per joint of one arm, with where it comes from.
fn torque_limits(s: &ScenarioSpec, chain: &Chain) -> Vec<Option<(f64, &'static str)>> {
    chain
        .joint_limits()
        .iter()
        .map(|l| match &s.faults.torque_limit {
            Some(TorqueLimit::Uniform(v)) => Some((*v, "faults.torque_limit")),
            _ => l.effort.map(|e| (e, "URDF effort")),
        })
        .collect()
}

/// Stage 5: the sweep of the reference.
struct Sweep<'a, P, const D: usize> {
    s: &'a ScenarioSpec,
    traj: &'a dyn Trajectory<P, D>,
    disturbance: Option<&'a Disturbance>,
    samples: usize,
}

impl<P: SimPose<D>, const D: usize> Sweep<'_, P, D> {
    fn run(
        &self,
        sys: &mut CooperativeSystem,
        mut q: Vec<f64>,
        mut friction: Option<FrictionSweep>,
        r: &mut Feasibility,
    ) {
        let (s, samples) = (self.s, self.samples);
        let sim = &s.simulation;
        let slots: Vec<(usize, usize)> = sys
            .assembly()
            .arms
            .iter()
            .map(|a| (a.joint_offset, a.dof))
            .collect();
        let mut fd = vec![0.0; D];
        let mut theta = DVector::zeros(D);
        // `[distribution] kind = "qp"`: the program's split, as a run's control step makes it.
        let mut qp = match coop_sim::setup::qp_distributor(s, sys, &sys.assembly().object) {
            Ok(qp) => qp,
            Err(e) => {
                r.fail(format!("distribution program: {e}"));
                return;
            }
        };
        let mut qp_infeasible: Vec<f64> = Vec::new();
        let mut model_failures: Vec<(f64, String)> = Vec::new();
        let mut singular_samples = 0usize;
        for k in 0..samples {
            let t = sim.duration * k as f64 / (samples - 1) as f64;
            let rs = match self.traj.sample(t) {
                Ok(x) => x,
                Err(e) => {
                    r.fail(format!("reference at t = {t:.3} s: {e}"));
                    return;
                }
            };
            let x0 = rs.pose.to_system();
            let Some(singular_here) = self.place_arms(sys, &mut q, &slots, &rs.pose, t, r) else {
                continue;
            };
            if singular_here {
                // The task-space model (J⁻¹) and so the torques are undefined there.
                singular_samples += 1;
                continue;
            }
            let v0 = rs.velocity.as_slice();
            let result = sys
                .consistent_joint_velocities(&q, &x0, v0)
                .and_then(|qd| sys.update(&q, &qd, &x0, v0));
            if let Err(e) = result {
                model_failures.push((t, e.to_string()));
                continue;
            }
            // u = Ω ẍ0d + Ψ v0 + Γ + F_d (eq. 16 with v̇0 = ẍ0d).
            let md = sys.model();
            let a = DVector::from_column_slice(rs.acceleration.as_slice());
            let mut u = &md.omega * &a + &md.psi_v0 + &md.gamma;
            if let Some(d) = self.disturbance {
                d.eval(t, &mut fd);
                for k in 0..D {
                    u[k] += fd[k];
                }
                let _ = sys.disturbance_term(&fd, &mut theta);
            }
            let split = match qp.as_mut() {
                Some(qp) => sys.distribute_qp(u.as_slice(), Some(theta.as_slice()), qp),
                None => sys.distribute(u.as_slice(), Some(theta.as_slice())),
            };
            if let Err(e) = split {
                model_failures.push((t, e.to_string()));
                continue;
            }
            if qp.as_ref().is_some_and(|qp| qp.report().infeasible) {
                qp_infeasible.push(t);
            }
            let tau = &sys.distribution().joint_torques;
            for (i, &(off, _)) in slots.iter().enumerate() {
                for (j, jf) in r.arms[i].joints.iter_mut().enumerate() {
                    let v = tau[off + j].abs();
                    if v > jf.max_abs_torque.value {
                        jf.max_abs_torque = AtTime { value: v, t };
                    }
                }
            }
            if let Some(fr) = friction.as_mut() {
                fr.sample(sys, &x0, &a, t);
            }
        }
        r.samples = samples;
        let dt = sim.duration / (samples - 1) as f64;
        r.info(format!(
            "sweep: {samples} samples of the reference over {} s (every {dt:.4} s)",
            sim.duration
        ));
        if singular_samples > 0 {
            r.info(format!(
                "torques are not evaluated at the {singular_samples} sample(s) where an arm is singular"
            ));
        }
        for i in 0..slots.len() {
            self.report_arm(i, sys.assembly().arms[i].chain.joint_limits(), r);
        }
        if qp.is_some() {
            match qp_infeasible.first() {
                None => r.ok_(
                    "distribution program (distribution.kind = \"qp\"): feasible at every evaluated sample",
                ),
                Some(t) => r.warn(format!(
                    "distribution program (distribution.kind = \"qp\"): infeasible at {} sample(s), first at t = {t:.3} s (the nearest split there)",
                    qp_infeasible.len()
                )),
            }
        }
        if let Some(fr) = friction {
            fr.report(s, r);
        }
        if let Some((t, e)) = model_failures.first() {
            r.fail(format!(
                "the nominal model fails at {} sample(s), first at t = {t:.3} s: {e}",
                model_failures.len()
            ));
        }
    }

    /// Places every arm on its grasp of the reference pose `pose` at `t` (stage 5's inverse
    /// kinematics from the previous sample's `q`), recording σ_min, joints outside their limits
    /// and unreachable samples in `r`. `None` when some arm does not reach (its `q` kept);
    /// else whether some arm is singular there.
    fn place_arms(
        &self,
        sys: &mut CooperativeSystem,
        q: &mut [f64],
        slots: &[(usize, usize)],
        pose: &P,
        t: f64,
        r: &mut Feasibility,
    ) -> Option<bool> {
        let x0 = pose.to_system();
        let mut all = true;
        let mut singular_here = false;
        for (i, &(off, n)) in slots.iter().enumerate() {
            let qi = &mut q[off..off + n];
            let saved = qi.to_vec();
            let arm = &mut r.arms[i];
            match sys.place_arm(i, &x0, qi, &IkOptions::default()) {
                Ok(_) => {
                    // σ_min of the task Jacobian at the solution (the rows the grasp uses).
                    let sm = sys.task_sigma_min(i, qi).unwrap_or(0.0);
                    if arm.min_sigma.map_or(true, |m| sm < m.value) {
                        arm.min_sigma = Some(AtTime { value: sm, t });
                    }
                    singular_here |= sm < self.s.simulation.singularity_threshold;
                    let lim = sys.assembly().arms[i].chain.joint_limits();
                    for (j, jf) in arm.joints.iter_mut().enumerate() {
                        let v = qi[j];
                        let out = lim[j].lower.is_some_and(|lo| v < lo - 1e-9)
                            || lim[j].upper.is_some_and(|hi| v > hi + 1e-9);
                        if out && jf.outside_position_limits.is_none() {
                            jf.outside_position_limits = Some(AtTime { value: v, t });
                        }
                    }
                }
                Err(e) => {
                    all = false;
                    qi.copy_from_slice(&saved);
                    arm.unreachable_samples += 1;
                    if arm.first_unreachable.is_none() {
                        let mut flat = vec![0.0; P::FLAT];
                        pose.write_flat(&mut flat);
                        arm.first_unreachable = Some(FirstUnreachable {
                            t,
                            residual: match e {
                                SystemError::OutOfReach { residual, .. }
                                    if residual.is_finite() =>
                                {
                                    Some(residual)
                                }
                                _ => None,
                            },
                            reference_pose: flat,
                        });
                    }
                }
            }
        }
        all.then_some(singular_here)
    }

    /// The findings of arm `i` after the sweep.
    fn report_arm(&self, i: usize, pos_limits: &[JointLimits], r: &mut Feasibility) {
        let sim = &self.s.simulation;
        let samples = self.samples;
        let arm = r.arms[i].clone();
        match &arm.first_unreachable {
            None => r.ok_(format!(
                "arm `{}`: reaches grasp `{}` at every sample",
                arm.name, arm.grasp
            )),
            Some(fu) => {
                let res = fu
                    .residual
                    .map_or("not finite".into(), |v| format!("{v:.3e} m"));
                r.fail(format!(
                    "arm `{}`: out of reach of grasp `{}` at {} of {samples} samples, first at t = {:.3} s (reference pose {}, inverse kinematics residual {res}); move the arm's base_position or the reference",
                    arm.name, arm.grasp, arm.unreachable_samples, fu.t, fmt_pose(&fu.reference_pose)
                ));
            }
        }
        if let Some(AtTime { value: sm, t }) = arm.min_sigma {
            let msg = format!(
                "arm `{}`: smallest singular value of the task Jacobian along the path {sm:.3e} (at t = {t:.3} s; singularity_threshold {:.1e})",
                arm.name, sim.singularity_threshold
            );
            if sm < sim.singularity_threshold {
                r.fail(format!(
                    "{msg}: singular configuration; keep the grasp away from full stretch and from the base"
                ));
            } else if sm < 10.0 * sim.singularity_threshold {
                r.warn(format!("{msg}: close to singular"));
            } else {
                r.ok_(msg);
            }
        }
        for (j, jf) in arm.joints.iter().enumerate() {
            let (tau, t) = (jf.max_abs_torque.value, jf.max_abs_torque.t);
            let name = &jf.name;
            match (jf.torque_limit, jf.torque_limit_source) {
                (Some(l), Some(src)) => {
                    let head = 100.0 * (1.0 - tau / l);
                    r.arms[i].joints[j].headroom_percent = Some(head);
                    let msg = format!(
                        "arm `{}` joint {name}: max |τ| {tau:.3} at t = {t:.3} s, limit {l} ({src}), headroom {head:.1} %",
                        arm.name
                    );
                    if tau > l {
                        r.fail(format!(
                            "{msg}: the nominal model needs more than the limit"
                        ));
                    } else if head < 10.0 {
                        r.warn(msg);
                    } else {
                        r.ok_(msg);
                    }
                }
                _ => r.info(format!(
                    "arm `{}` joint {name}: max |τ| {tau:.3} at t = {t:.3} s (no torque limit)",
                    arm.name
                )),
            }
        }
        for (j, jf) in arm.joints.iter().enumerate() {
            if let Some(AtTime { value: v, t }) = jf.outside_position_limits {
                let l = pos_limits[j];
                let consequence = if sim.joint_stops() {
                    "the plant's joint stop will hold the joint there and the object will not follow the reference (simulation.joint_limits)"
                } else {
                    "the simulator does not enforce them: simulation.joint_limits is off"
                };
                r.warn(format!(
                    "arm `{}` joint {}: {v:.4} at t = {t:.3} s is outside its URDF position limits [{}, {}] ({consequence})",
                    arm.name,
                    jf.name,
                    l.lower.map_or("-".into(), |x| format!("{x:.4}")),
                    l.upper.map_or("-".into(), |x| format!("{x:.4}"))
                ));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_paths() {
        assert_eq!(
            short_path(Path::new("examples/x/../../robots/a.urdf")),
            "robots/a.urdf"
        );
        assert_eq!(short_path(Path::new("../a/./b.toml")), "../a/b.toml");
        assert_eq!(short_path(Path::new("/r/s/../t")), "/r/t");
    }

    #[test]
    fn sample_counts_are_bounded() {
        assert!(check_samples(1).is_err());
        assert!(check_samples(2).is_ok());
        assert!(check_samples(MAX_SAMPLES).is_ok());
        let e = check_samples(100_000_000).unwrap_err();
        assert!(e.contains("limit of 1000000"), "{e}");
    }
}
