//! Scenario validation: one path for the scenario files, the command line's overrides, `coop check`,
//! `coop run` and the bindings, so that they all refuse the same things with the same message.
//!
//! Two stages:
//! - [`scenario_values`]: what the scenario files alone decide — finite numbers, signs, ranges, arm
//!   names, and the lengths of object-coordinate vectors, which must agree among themselves (3
//!   planar, 6 spatial). coop-scenario's loader calls it after merging the includes and overrides.
//! - [`against_model`]: what needs the loaded chains and object — `initial_joints` and `posture.q`
//!   against each chain's joint count, object-coordinate vectors against the object's dimension, a
//!   posture task on an arm that is not redundant. The setup step that `coop check` and `coop run`
//!   share calls it once the chains and the object are built.
//!
//! The section checks ([`disturbance`], [`faults`]) take the object dimension and the arms' joint
//! counts as options: the loader passes what the file decides, [`crate::disturbance::Disturbance`]
//! and [`crate::faults::Faults`] pass the full model.

use coop_system::{task_dimension, GraspKind, ObjectSpace};

use crate::check::{finite, ObjectDim};
use crate::disturbance::DisturbanceSpec;
use crate::faults::FaultSpec;
use crate::integrator::IntegratorKind;
use crate::scenario::{GraspKindSpec, PlantKind, ScenarioSpec, SimulationSpec};
use crate::ScenarioError;

pub use crate::check::Invalid;

impl Invalid {
    /// As the loader's error, for the scenario file `s`.
    pub fn in_file(self, s: &ScenarioSpec) -> ScenarioError {
        ScenarioError::Invalid {
            file: s.path.clone(),
            key: self.key,
            message: self.message,
        }
    }
}

/// The default limit on a run's plant steps (control steps × RK4 substeps), `simulation.max_plant_steps`:
/// 10⁹ steps are hours of work even for the smallest shipped scenario (docs/reliability.md), so a
/// scenario beyond it is a typo (`duration = 1e12`, `control_period = 1e-12`, `substeps = 1e9`) more
/// often than a wish.
/// `coop run --allow-long` / `coop check --allow-long` (or the key) lift it.
pub const MAX_PLANT_STEPS: u64 = 1_000_000_000;

/// The plant steps a run takes: round(duration / control_period) control steps, times `substeps`
/// with RK4 (Dormand–Prince takes at least one per control step). As f64, so that an absurd value
/// cannot overflow.
pub fn plant_steps(sim: &SimulationSpec) -> f64 {
    let control = (sim.duration / sim.control_period).round();
    match sim.integrator {
        IntegratorKind::Rk4 => control * sim.substeps as f64,
        IntegratorKind::Dopri5 => control,
    }
}

/// Bounded work: [`plant_steps`] within `simulation.max_plant_steps`.
fn work(sim: &SimulationSpec) -> Result<(), Invalid> {
    let steps = plant_steps(sim);
    if steps > sim.max_plant_steps as f64 {
        let per = match sim.integrator {
            IntegratorKind::Rk4 => format!(" × substeps {}", sim.substeps),
            IntegratorKind::Dopri5 => String::new(),
        };
        return Err(Invalid::new(
            "simulation",
            format!(
                "duration {} s / control_period {} s{per} = {steps:.3e} plant steps, more than the limit of {:.3e} \
                 (simulation.max_plant_steps; pass --allow-long to lift it)",
                sim.duration, sim.control_period, sim.max_plant_steps as f64
            ),
        ));
    }
    Ok(())
}

/// A log rate (`logging.rate`, `coop run --log-rate`), Hz: finite and ≥ 0 (0 writes no MCAP file).
/// Shared by the file key and the command-line flag.
pub fn log_rate(rate: f64) -> Result<(), String> {
    if rate.is_finite() && rate >= 0.0 {
        Ok(())
    } else {
        Err(format!(
            "must be a finite number >= 0 (Hz; 0 writes no MCAP file), got {rate}"
        ))
    }
}

/// `[disturbance]`: every vector finite with the object's dimension (`d`, or agreeing among
/// themselves when `d` is not known yet), frequencies and step times finite, noise standard
/// deviations ≥ 0, noise sample rate > 0.
pub fn disturbance(spec: &DisturbanceSpec, d: Option<usize>) -> Result<(), Invalid> {
    crate::disturbance::check_in(spec, &mut ObjectDim::new(d))
}

/// `[faults]`: actuator faults name an arm of `arm_names` (and, with `dofs`, a joint it has), start
/// at a finite time, `effectiveness` in [0, 1]; a torque limit > 0 or `"urdf"`; sensor noise
/// standard deviations finite, ≥ 0, with the object's dimension (`d`, or agreeing with the other
/// object-coordinate vectors when `d` is not known yet).
pub fn faults(
    spec: &FaultSpec,
    arm_names: &[String],
    dofs: Option<&[usize]>,
    d: Option<usize>,
) -> Result<(), Invalid> {
    crate::faults::check_in(spec, arm_names, dofs, &mut ObjectDim::new(d))
}

/// What the scenario files alone decide (see the module docs). Called by coop-scenario's loader.
pub fn scenario_values(s: &ScenarioSpec) -> Result<(), ScenarioError> {
    values(s).map_err(|e| e.in_file(s))
}

/// A name that becomes one component of an output path (`runs/<name>/<controller>`): not empty,
/// not `.` or `..`, and no path separator (`/`, `\`), NUL or other control character — so that it
/// can neither be absolute nor climb out of the output directory. Refused, not rewritten: the
/// summary and the directory then carry the name as written.
pub fn path_name(key: &str, name: &str) -> Result<(), Invalid> {
    if name.is_empty() {
        return Err(Invalid::new(key, "is empty"));
    }
    if name == "." || name == ".." {
        return Err(Invalid::new(
            key,
            format!("\"{name}\" is not a name (`.` and `..` are a directory and its parent)"),
        ));
    }
    match name
        .chars()
        .find(|c| matches!(c, '/' | '\\') || c.is_control())
    {
        Some(c) => Err(Invalid::new(
            key,
            format!(
                "\"{}\" holds {c:?}: a name is one path component (it names the output directory \
                 runs/<name>/<controller>), without path separators or control characters",
                name.escape_debug()
            ),
        )),
        None => Ok(()),
    }
}

fn values(s: &ScenarioSpec) -> Result<(), Invalid> {
    path_name("name", &s.name)?;
    path_name("controller", &s.controller)?;
    arms(s)?;
    simulation(s)?;
    log_rate(s.logging.rate).map_err(|m| Invalid::new("logging.rate", m))?;
    finite("gravity", &s.gravity)?;
    mismatch(s)?;
    fault_timing(s)?;
    s.distribution.check()?;
    crate::grasp_events::check(s)?;
    object_vectors(s, None, ObjectDim::new(None))
}

/// The most control periods `faults.delay` may span (the delay line holds one sample per period).
pub const MAX_DELAY_PERIODS: f64 = 1e4;

/// `faults.delay` against the control period, and grasp slips against the plant.
fn fault_timing(s: &ScenarioSpec) -> Result<(), Invalid> {
    let dt = s.simulation.control_period;
    if let Some(delay) = s.faults.delay {
        let periods = delay / dt;
        if !(delay.is_finite() && delay >= 0.0) {
            return Err(Invalid::new(
                "faults.delay",
                format!("must be a finite number >= 0 (s), got {delay}"),
            ));
        }
        if (periods - periods.round()).abs() > 1e-6 {
            return Err(Invalid::new(
                "faults.delay",
                format!(
                    "{delay} s is {periods:.4} control periods of {dt} s: the delay must be a whole number of them"
                ),
            ));
        }
        if periods.round() > MAX_DELAY_PERIODS {
            return Err(Invalid::new(
                "faults.delay",
                format!(
                    "{delay} s is {:.0} control periods, more than the limit of {MAX_DELAY_PERIODS:.0}",
                    periods.round()
                ),
            ));
        }
    }
    if !s.faults.grasp_slip.is_empty() && s.simulation.plant != PlantKind::Constrained {
        return Err(Invalid::new(
            "faults.grasp_slip",
            "needs simulation.plant = \"constrained\" (the reduced plant has no grasps to slip)",
        ));
    }
    Ok(())
}

/// The lengths of the object-space vectors (initial state, disturbance, faults) agree with each
/// other, and with the object's dimension when `dim` knows it; fault arms and joints exist
/// (joint indices checked against `dofs` when given).
fn object_vectors(
    s: &ScenarioSpec,
    dofs: Option<&[usize]>,
    mut dim: ObjectDim,
) -> Result<(), Invalid> {
    let o = &s.object;
    for (key, v) in [
        ("object.initial_pose", &o.initial_pose),
        ("object.initial_pose_error", &o.initial_pose_error),
        ("object.initial_velocity", &o.initial_velocity),
    ] {
        if let Some(v) = v {
            dim.check(key, v)?;
        }
    }
    crate::disturbance::check_in(&s.disturbance, &mut dim)?;
    let names: Vec<String> = s.arms.iter().map(|a| a.name.clone()).collect();
    crate::faults::check_in(&s.faults, &names, dofs, &mut dim)
}

fn arms(s: &ScenarioSpec) -> Result<(), Invalid> {
    if s.arms.is_empty() {
        return Err(Invalid::new("arms", "at least one arm is needed"));
    }
    for (i, a) in s.arms.iter().enumerate() {
        if s.arms[..i].iter().any(|b| b.name == a.name) {
            return Err(Invalid::new(
                format!("arms[{i}].name"),
                format!("duplicate arm name \"{}\"", a.name),
            ));
        }
        let key = |k: &str| format!("arms.{}.{k}", a.name);
        finite(&key("base_position"), &a.base_position)?;
        finite(&key("base_rpy"), &a.base_rpy)?;
        if let Some(q) = &a.initial_joints {
            finite(&key("initial_joints"), q)?;
        }
        contact_keys(s, a)?;
        if let Some(p) = &a.posture {
            for (k, v) in [("kp", p.kp), ("kd", p.kd)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(Invalid::new(
                        key(&format!("posture.{k}")),
                        format!("must be a finite number >= 0, got {v}"),
                    ));
                }
            }
            if let Some(q) = &p.q {
                finite(&key("posture.q"), q)?;
            }
        }
    }
    Ok(())
}

/// An arm's contact keys: `friction` (required with `grasp_kind = "contact"`, finite > 0) and
/// `torsional_friction` (finite ≥ 0; > 0 a soft finger, which needs a spatial object: checked
/// against the model), both only on a contact grasp, which needs the constrained plant.
fn contact_keys(s: &ScenarioSpec, a: &crate::scenario::ArmSpec) -> Result<(), Invalid> {
    let key = |k: &str| format!("arms.{}.{k}", a.name);
    let contact = a.grasp_kind == GraspKindSpec::Contact;
    if !contact {
        for (k, v) in [
            ("friction", a.friction),
            ("torsional_friction", a.torsional_friction),
        ] {
            if v.is_some() {
                return Err(Invalid::new(
                    key(k),
                    format!(
                        "only a contact grasp has friction (grasp_kind = \"contact\"; this arm's is \"{}\")",
                        coop_system::GraspKind::from(a.grasp_kind).name()
                    ),
                ));
            }
        }
        return Ok(());
    }
    match a.friction {
        None => {
            return Err(Invalid::new(
                key("friction"),
                "a contact grasp needs its friction coefficient μ (friction = 0.5, say)",
            ))
        }
        Some(mu) if !(mu.is_finite() && mu > 0.0) => {
            return Err(Invalid::new(
                key("friction"),
                format!("must be a finite number > 0, got {mu}"),
            ))
        }
        Some(_) => {}
    }
    if let Some(mt) = a.torsional_friction {
        if !(mt.is_finite() && mt >= 0.0) {
            return Err(Invalid::new(
                key("torsional_friction"),
                format!("must be a finite number >= 0, got {mt}"),
            ));
        }
    }
    if s.simulation.plant == PlantKind::Reduced {
        return Err(Invalid::new(
            key("grasp_kind"),
            "a contact grasp needs plant = \"constrained\" (the reduced plant holds every grasp bilaterally)",
        ));
    }
    Ok(())
}

fn simulation(s: &ScenarioSpec) -> Result<(), Invalid> {
    let sim = &s.simulation;
    for (k, v) in [
        ("simulation.duration", sim.duration),
        ("simulation.control_period", sim.control_period),
        ("simulation.rtol", sim.rtol),
        ("simulation.atol", sim.atol),
        ("simulation.settling_tolerance", sim.settling_tolerance),
        ("simulation.divergence_bound", sim.divergence_bound),
        ("simulation.constraint_tolerance", sim.constraint_tolerance),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Invalid::new(
                k,
                format!("must be a finite number > 0, got {v}"),
            ));
        }
    }
    if sim.substeps == 0 {
        return Err(Invalid::new("simulation.substeps", "must be >= 1"));
    }
    if !(sim.singularity_threshold.is_finite() && sim.singularity_threshold >= 0.0) {
        return Err(Invalid::new(
            "simulation.singularity_threshold",
            format!(
                "must be a finite number >= 0, got {}",
                sim.singularity_threshold
            ),
        ));
    }
    if sim.control_period > sim.duration {
        return Err(Invalid::new(
            "simulation.control_period",
            "is longer than the duration",
        ));
    }
    work(sim)?;
    let periods = sim.duration / sim.control_period;
    if (periods - periods.round()).abs() > 1e-6 {
        return Err(Invalid::new(
            "simulation.control_period",
            format!(
                "duration {} s is {periods:.4} control periods of {} s, not a whole number: the run would end at {:.6} s",
                sim.duration,
                sim.control_period,
                periods.round() * sim.control_period
            ),
        ));
    }
    let [alpha, beta] = sim.baumgarte;
    if !(alpha.is_finite() && beta.is_finite() && alpha >= 0.0 && beta >= 0.0) {
        return Err(Invalid::new(
            "simulation.baumgarte",
            format!("[{alpha}, {beta}]: both gains must be finite numbers >= 0"),
        ));
    }
    if let Some(f) = &sim.internal_force {
        finite("simulation.internal_force", f)?;
    }
    if let Some(f) = sim.squeeze {
        if !(f.is_finite() && f >= 0.0) {
            return Err(Invalid::new(
                "simulation.squeeze",
                format!("must be a finite number >= 0 (N), got {f}"),
            ));
        }
        if sim.internal_force.is_some() {
            return Err(Invalid::new(
                "simulation.squeeze",
                "sets the internal force of the contact grasps: give it or simulation.internal_force, not both",
            ));
        }
        if !s
            .arms
            .iter()
            .any(|a| a.grasp_kind == GraspKindSpec::Contact)
        {
            return Err(Invalid::new(
                "simulation.squeeze",
                "needs contact grasps (grasp_kind = \"contact\"): no arm has one",
            ));
        }
    }
    if sim.joint_limits == Some(true) && sim.plant == PlantKind::Reduced {
        return Err(Invalid::new(
            "simulation.joint_limits",
            "the reduced plant has no joint stops (its joints follow the object by inverse kinematics): use plant = \"constrained\" or drop the key",
        ));
    }
    if sim.velocity_limits == Some(true) && sim.plant == PlantKind::Reduced {
        return Err(Invalid::new(
            "simulation.velocity_limits",
            "the reduced plant has no joint speed limits (its joints follow the object by inverse kinematics): use plant = \"constrained\" or drop the key",
        ));
    }
    Ok(())
}

fn mismatch(s: &ScenarioSpec) -> Result<(), Invalid> {
    let m = &s.mismatch;
    for (k, v) in [
        ("mismatch.object_mass_scale", m.object_mass_scale),
        ("mismatch.object_inertia_scale", m.object_inertia_scale),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Invalid::new(k, format!("must be > 0, got {v}")));
        }
    }
    for (arm, v) in &m.link_mass_scale {
        let key = format!("mismatch.link_mass_scale.{arm}");
        if !s.arms.iter().any(|a| &a.name == arm) {
            return Err(Invalid::new(key, "names no arm"));
        }
        if !(v.is_finite() && *v > 0.0) {
            return Err(Invalid::new(key, format!("must be > 0, got {v}")));
        }
    }
    Ok(())
}

/// What needs the built model (see the module docs): `dofs[i]` is arm i's joint count, `object`
/// the object's kind. Called by the setup step that `coop check` and `coop run` share.
pub fn against_model(
    s: &ScenarioSpec,
    dofs: &[usize],
    object: ObjectSpace,
) -> Result<(), ScenarioError> {
    model_values(s, dofs, object).map_err(|e| e.in_file(s))
}

fn model_values(s: &ScenarioSpec, dofs: &[usize], object: ObjectSpace) -> Result<(), Invalid> {
    let d = match object {
        ObjectSpace::Planar => 3,
        ObjectSpace::Spatial => 6,
    };
    for (a, &n) in s.arms.iter().zip(dofs) {
        let key = |k: &str| format!("arms.{}.{k}", a.name);
        if object == ObjectSpace::Planar && a.torsional_friction.is_some_and(|mt| mt > 0.0) {
            return Err(Invalid::new(
                key("torsional_friction"),
                "torsional friction (a soft finger) needs a spatial object: a planar contact has no torsion (0 is a point contact)",
            ));
        }
        let chain = format!(
            "the chain `{}` → `{}` has {n} joints",
            a.base_link, a.tip_link
        );
        if let Some(q) = &a.initial_joints {
            if q.len() != n {
                return Err(Invalid::new(
                    key("initial_joints"),
                    format!("has {} values, {chain}", q.len()),
                ));
            }
        }
        if let Some(p) = &a.posture {
            if let Some(q) = &p.q {
                if q.len() != n {
                    return Err(Invalid::new(
                        key("posture.q"),
                        format!("has {} values, {chain}", q.len()),
                    ));
                }
            }
            let kind = GraspKind::from(a.grasp_kind);
            let t = task_dimension(object, kind);
            if n <= t {
                return Err(Invalid::new(
                    key("posture"),
                    format!(
                        "the arm is not redundant ({n} joints, task dimension {t} of its {} grasp): a posture task has no null space to act in",
                        kind.name()
                    ),
                ));
            }
        }
    }
    object_vectors(s, Some(dofs), ObjectDim::new(Some(d)))
}
