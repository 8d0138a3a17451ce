//! Building what a run needs from a loaded [`ScenarioSpec`]: the arms' chains and the object (nominal
//! and true, with the mismatch applied), the controller's nominal [`CooperativeSystem`], and the
//! start state (object pose and velocity, the arms placed on the grasps by inverse kinematics,
//! posture tasks). [`crate::Simulation`], [`crate::CooperativeController`] and `coop check` all
//! build through here, so they accept and refuse the same scenarios.

use std::sync::Arc;

use coop_dynamics::{Chain, UrdfError};
use coop_system::{
    Assembly, ContactGrasp, CooperativeSystem, GraspSpec, IkOptions, Object, ObjectModel,
    QpContact, QpDistributor, SystemError, SystemOptions,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::metrics::{Event, EventKind};
use crate::pose::SimPose;
use crate::scenario::{ArmSpec, GraspKindSpec, ObjectModelKind, ScenarioSpec};
use crate::{ScenarioError, SimError};

/// Everything built from a scenario that does not depend on the object's dimension.
pub struct Built {
    /// Arms' chains with the nominal parameters (base pose and gravity set).
    pub nominal_chains: Vec<Arc<Chain>>,
    /// Arms' chains with the true parameters: the nominal chain itself (`Arc::clone`, one copy
    /// shared by the nominal model and the plant) on an arm without `mismatch.link_mass_scale`.
    pub true_chains: Vec<Arc<Chain>>,
    /// Nominal object.
    pub nominal_object: Object,
    /// True object.
    pub true_object: Object,
    /// Grasps, one per arm.
    pub grasps: Vec<GraspSpec>,
    /// Gravity.
    pub gravity: Vector3<f64>,
    /// Per arm, its frictional contact (`grasp_kind = "contact"`) on the true object, or none.
    pub contacts: Vec<Option<ContactGrasp>>,
}

fn invalid(s: &ScenarioSpec, key: &str, message: String) -> SimError {
    SimError::Scenario(ScenarioError::Invalid {
        file: s.path.clone(),
        key: key.into(),
        message,
    })
}

/// Loads URDFs and the object, applies the mismatch and checks the values that need the chains and
/// the object ([`crate::validate::against_model`]).
pub fn build(s: &ScenarioSpec) -> Result<Built, SimError> {
    let mut nominal_chains = Vec::new();
    let mut true_chains = Vec::new();
    for a in &s.arms {
        let c = arm_chains(s, a)?;
        let nominal = Arc::new(c.nominal);
        let truth = if s.mismatch.link_mass_scale.contains_key(&a.name) {
            Arc::new(c.truth)
        } else {
            Arc::clone(&nominal)
        };
        nominal_chains.push(nominal);
        true_chains.push(truth);
    }
    let (nominal_object, true_object) = objects(s)?;
    let dofs: Vec<usize> = nominal_chains.iter().map(|c| c.dof()).collect();
    crate::validate::against_model(s, &dofs, nominal_object.kind)?;
    let contacts = contact_grasps(s, &true_object)?;
    Ok(Built {
        contacts,
        nominal_chains,
        true_chains,
        nominal_object,
        true_object,
        grasps: grasp_specs(s),
        gravity: Vector3::from(s.gravity),
    })
}

/// Each arm's frictional contact on `object` (`grasp_kind = "contact"`: its `friction`, and the
/// normal of the object file's grasp or the default), or none, in arm order. Errors name the arm.
pub fn contact_grasps(
    s: &ScenarioSpec,
    object: &Object,
) -> Result<Vec<Option<ContactGrasp>>, SimError> {
    s.arms
        .iter()
        .map(|a| {
            if a.grasp_kind != GraspKindSpec::Contact {
                return Ok(None);
            }
            let key = format!("arms.{}.grasp", a.name);
            let Some(frame) = object.grasp(&a.grasp) else {
                return Ok(None); // the assembly names the unknown grasp
            };
            let normal = match frame.normal {
                Some(n) => n,
                None => ContactGrasp::default_normal(object.kind, &frame.pose)
                    .map_err(|e| invalid(s, &key, format!("grasp `{}`: {e}", a.grasp)))?,
            };
            let mu = a.friction.unwrap_or(0.0);
            ContactGrasp::new(object.kind, mu, a.torsional_friction, normal)
                .map(Some)
                .map_err(|e| invalid(s, &key, format!("grasp `{}`: {e}", a.grasp)))
        })
        .collect()
}

/// The internal-force set-point of `simulation.squeeze = f`: every contact pushing with f along
/// its normal (world axes at the start pose `x0`, zero on bilateral grasps), projected into the
/// null space of Gᵀ (the grasp map at the last [`CooperativeSystem::update`]). Errors (key
/// `simulation.squeeze`) when the projection keeps less than 99 % of some contact's push: its
/// normals cannot squeeze (pushing along them would move the object).
pub fn squeeze_setpoint(
    s: &ScenarioSpec,
    nominal: &CooperativeSystem,
    x0: &coop_system::ObjectPose,
    f: f64,
) -> Result<Vec<f64>, SimError> {
    let asm = nominal.assembly();
    let contacts = contact_grasps(s, &asm.object)?;
    let rot = x0.to_isometry().rotation;
    let nb = asm.total_task;
    let mut push = nalgebra::DVector::zeros(nb);
    for (a, c) in asm.arms.iter().zip(&contacts) {
        if let Some(c) = c {
            let n = rot * c.normal;
            for k in 0..a.task_dim {
                push[a.task_offset + k] = f * n[k];
            }
        }
    }
    let f_int = nominal.internal_projector() * &push;
    for ((a, c), spec) in asm.arms.iter().zip(&contacts).zip(&s.arms) {
        if let Some(c) = c {
            let n = rot * c.normal;
            let kept: f64 = (0..a.task_dim)
                .map(|k| n[k] * f_int[a.task_offset + k])
                .sum();
            if f > 0.0 && kept < 0.99 * f {
                return Err(invalid(
                    s,
                    "simulation.squeeze",
                    format!(
                        "the contact normals cannot squeeze: pushing with {f} N along every normal is not an internal force (arm `{}` keeps {kept:.4} N of it in the grasp map's null space)",
                        spec.name
                    ),
                ));
            }
        }
    }
    Ok(f_int.as_slice().to_vec())
}

/// Each arm's grasp (frame and kind) as coop-system takes it, in arm order.
pub fn grasp_specs(s: &ScenarioSpec) -> Vec<GraspSpec> {
    s.arms
        .iter()
        .map(|a| GraspSpec {
            frame: a.grasp.clone(),
            kind: a.grasp_kind.into(),
        })
        .collect()
}

/// One arm's chain as the controller's model has it and as the plant has it.
#[derive(Debug, Clone)]
pub struct ArmChains {
    /// Nominal parameters, base pose and gravity set.
    pub nominal: Chain,
    /// True parameters (`mismatch.link_mass_scale`).
    pub truth: Chain,
}

/// Loads arm `a`'s chain base → tip from its URDF, places its base (`base_position`, `base_rpy`),
/// sets the scenario's gravity and applies the link mass mismatch.
/// Errors name the arm: a URDF that cannot be read (with the OS's reason), one that does not
/// build (with the links it has when a link name is wrong).
pub fn arm_chains(s: &ScenarioSpec, a: &ArmSpec) -> Result<ArmChains, SimError> {
    let mut c = Chain::from_urdf_file(&a.urdf, &a.base_link, &a.tip_link).map_err(|e| match e {
        UrdfError::Io { path, source } => SimError::UrdfFile {
            arm: a.name.clone(),
            path,
            source,
        },
        source => SimError::Urdf {
            arm: a.name.clone(),
            path: a.urdf.clone(),
            source,
        },
    })?;
    let [r, p, y] = a.base_rpy;
    let [bx, by, bz] = a.base_position;
    c.set_base_pose(Isometry3::from_parts(
        Translation3::new(bx, by, bz),
        UnitQuaternion::from_euler_angles(r, p, y),
    ));
    c.set_gravity(Vector3::from(s.gravity));
    let mut truth = c.clone();
    if let Some(f) = s.mismatch.link_mass_scale.get(&a.name) {
        truth
            .scale_body_inertias(*f)
            .map_err(|source| SimError::Dynamics {
                arm: a.name.clone(),
                source,
            })?;
    }
    Ok(ArmChains { nominal: c, truth })
}

/// The object file, with `object.model` applied and validated: (nominal, true), the true one with
/// `mismatch.object_mass_scale` and `object_inertia_scale`.
pub fn objects(s: &ScenarioSpec) -> Result<(Object, Object), SimError> {
    let context = || format!("object file `{}`", s.object.file.display());
    let mut nominal = s
        .object_reader
        .read(&s.object.file)
        .map_err(|source| SimError::System {
            context: context(),
            source,
        })?;
    match s.object.model {
        Some(ObjectModelKind::Paper) => nominal.model = ObjectModel::Paper,
        Some(ObjectModelKind::Physical) => nominal.model = ObjectModel::Physical,
        None => {}
    }
    nominal.validate().map_err(|source| SimError::System {
        context: context(),
        source,
    })?;
    let mut truth = nominal.clone();
    truth.mass *= s.mismatch.object_mass_scale;
    truth.inertia *= s.mismatch.object_inertia_scale;
    Ok((nominal, truth))
}

pub(crate) fn sys_err(context: &str) -> impl Fn(SystemError) -> SimError + '_ {
    move |source| SimError::System {
        context: context.to_string(),
        source,
    }
}

/// The controller's nominal cooperative system (Ω, Ψ v0, Γ, the distribution) for a scenario.
pub fn nominal_system(s: &ScenarioSpec, built: &Built) -> Result<CooperativeSystem, SimError> {
    CooperativeSystem::new(
        built.nominal_chains.clone(),
        built.nominal_object.clone(),
        built.grasps.clone(),
        SystemOptions {
            gravity: built.gravity,
            singular_value_bound: s.simulation.singularity_threshold,
            internal_force: s.simulation.internal_force.clone(),
            // The controllers use Ψ v0 only, which is exact without forming Ψ (cheaper).
            psi_matrix: false,
            ..SystemOptions::default()
        },
    )
    .map_err(sys_err("nominal model"))
}

/// The nominal model's assembly when the plant's model is the nominal one — every arm's true chain
/// the nominal chain (no `mismatch.link_mass_scale`) and the true object the nominal one
/// (`mismatch.object_mass_scale` and `object_inertia_scale` 1) — so that the plant shares it (one
/// copy of chains, object and grasps; each keeps its own grasp frames in its data); else `None`
/// (the plant builds its own).
pub fn shared_assembly(built: &Built, nominal: &CooperativeSystem) -> Option<Arc<Assembly>> {
    let asm = nominal.shared_assembly();
    let same_chains = asm.arms.len() == built.true_chains.len()
        && asm
            .arms
            .iter()
            .zip(&built.true_chains)
            .all(|(a, c)| Arc::ptr_eq(&a.chain, c));
    (same_chains && asm.object == built.true_object).then(|| Arc::clone(asm))
}

/// Where a run starts.
#[derive(Debug, Clone)]
pub struct StartState<P> {
    /// Object pose (the configured pose or the reference at t = 0, plus `initial_pose_error`).
    pub pose: P,
    /// Object velocity v0 (d).
    pub velocity: Vec<f64>,
    /// Joint angles placing every arm on its grasp (flat, arm order).
    pub q: Vec<f64>,
    /// Least-norm joint velocities consistent with v0 (flat).
    pub qd: Vec<f64>,
    /// Warnings found at the start (a redundant arm without a posture task).
    pub events: Vec<Event>,
}

/// The start pose of the object (`object.initial_pose`, else the reference at t = 0, plus
/// `object.initial_pose_error`) and its start velocity (`object.initial_velocity`, else the
/// reference's). The lengths were checked by [`build`] (validate::against_model).
pub fn start_pose<P: SimPose<D>, const D: usize>(
    s: &ScenarioSpec,
    traj: &dyn coop_control::Trajectory<P, D>,
) -> Result<(P, Vec<f64>), SimError> {
    let r0 = traj
        .sample(0.0)
        .map_err(|e| invalid(s, "reference", e.to_string()))?;
    let mut pose = match &s.object.initial_pose {
        Some(v) => P::from_numbers(v).ok_or_else(|| {
            invalid(
                s,
                "object.initial_pose",
                format!("needs {} numbers", if D == 3 { 3 } else { 6 }),
            )
        })?,
        None => r0.pose,
    };
    if let Some(e) = &s.object.initial_pose_error {
        if e.len() != D {
            return Err(invalid(
                s,
                "object.initial_pose_error",
                format!("needs {D} numbers, got {}", e.len()),
            ));
        }
        pose = pose.perturbed(e);
    }
    let velocity = match &s.object.initial_velocity {
        Some(v) if v.len() == D => v.clone(),
        Some(v) => {
            return Err(invalid(
                s,
                "object.initial_velocity",
                format!("needs {D} numbers, got {}", v.len()),
            ))
        }
        None => r0.velocity.as_slice().to_vec(),
    };
    Ok((pose, velocity))
}

/// The inverse kinematics' start guess, flat in arm order: each arm's `initial_joints`, else 0.1
/// per joint (`dofs[i]` joints for arm i).
pub fn joint_guess(s: &ScenarioSpec, dofs: &[usize]) -> Vec<f64> {
    let mut q = Vec::with_capacity(dofs.iter().sum());
    for (a, &n) in s.arms.iter().zip(dofs) {
        match &a.initial_joints {
            Some(v) if v.len() == n => q.extend_from_slice(v),
            _ => q.extend(std::iter::repeat(0.1).take(n)),
        }
    }
    q
}

/// The warning about a redundant arm without a posture task: the event a run logs and the
/// warning `coop check` prints.
pub fn redundancy_message(arm: &str, dof: usize, task_dim: usize) -> String {
    format!(
        "arm `{arm}` is redundant ({dof} joints, task dimension {task_dim}) and has no posture task: its self-motion is not actuated (set arms.posture)"
    )
}

/// A start-pose inverse kinematics error ([`coop_system::CooperativeSystem::place_arm_in_limits`])
/// as `coop run` and `coop check` report it, naming the arm.
pub fn start_ik_error(s: &ScenarioSpec, e: SystemError) -> SimError {
    match e {
        SystemError::OutOfReach {
            arm,
            grasp,
            residual,
            iterations,
        } => SimError::Unreachable {
            arm: s.arms[arm].name.clone(),
            grasp,
            detail: format!(
                "inverse kinematics stopped at residual {residual:.3e} m after {iterations} iterations"
            ),
        },
        SystemError::OutsideJointLimits {
            arm,
            joint,
            value,
            lower,
            upper,
            guesses,
        } => SimError::OutsideJointLimits {
            arm: s.arms[arm].name.clone(),
            joint,
            value,
            lower,
            upper,
            guesses,
        },
        other => SimError::System {
            context: "inverse kinematics at the start pose".into(),
            source: other,
        },
    }
}

/// Computes the start state, installs the posture tasks on `nominal` and checks that the start is
/// not singular.
pub fn start_state<P: SimPose<D>, const D: usize>(
    s: &ScenarioSpec,
    nominal: &mut CooperativeSystem,
    traj: &dyn coop_control::Trajectory<P, D>,
) -> Result<StartState<P>, SimError> {
    let dofs: Vec<usize> = (0..nominal.arm_count())
        .map(|i| nominal.arm_model(i).dof)
        .collect();
    let nq = nominal.total_dof();
    let (pose0, v00) = start_pose::<P, D>(s, traj)?;
    let q_guess = joint_guess(s, &dofs);
    debug_assert_eq!(q_guess.len(), nq);
    let x0_sys = pose0.to_system();
    let mut q0 = q_guess;
    for i in 0..dofs.len() {
        let off = nominal.assembly().arms[i].joint_offset;
        let qi = &mut q0[off..off + dofs[i]];
        nominal
            .place_arm_in_limits(i, &x0_sys, qi, &IkOptions::default())
            .map_err(|e| start_ik_error(s, e))?;
    }
    let qd0 = nominal
        .consistent_joint_velocities(&q0, &x0_sys, &v00)
        .map_err(sys_err("initial joint velocities"))?;
    // Posture tasks (`arms.posture`): q defaults to the start configuration just found.
    nominal
        .set_posture(s.posture_tasks(&dofs, &q0))
        .map_err(sys_err("nominal model with posture tasks"))?;
    // A posture task needs a null space; a redundant arm without one has unactuated self-motion.
    let mut start_events = Vec::new();
    for (i, a) in s.arms.iter().enumerate() {
        let am = nominal.arm_model(i);
        // (A posture on an arm that is not redundant was refused by build: validate::against_model.)
        if a.posture.is_none() && am.redundant {
            start_events.push(Event {
                t: 0.0,
                kind: EventKind::Redundancy,
                message: redundancy_message(&a.name, am.dof, am.task_dim),
            });
        }
    }
    // Reject a singular start with a clear message.
    nominal.update(&q0, &qd0, &x0_sys, &v00).map_err(|e| match e {
        SystemError::SingularArm { arm, sigma_min, bound } => SimError::Unreachable {
            arm: s.arms[arm].name.clone(),
            grasp: s.arms[arm].grasp.clone(),
            detail: format!("the start configuration is singular (smallest singular value {sigma_min:.2e} < {bound:.1e})"),
        },
        other => SimError::System { context: "model at the start pose".into(), source: other },
    })?;
    if let Some(f) = s.simulation.squeeze {
        let f_int = squeeze_setpoint(s, nominal, &x0_sys, f)?;
        nominal
            .set_internal_force(&f_int)
            .map_err(sys_err("simulation.squeeze"))?;
    }

    Ok(StartState {
        pose: pose0,
        velocity: v00,
        q: q0,
        qd: qd0,
        events: start_events,
    })
}

/// The distribution program of scenario `s` for `sys` (None with `kind = "pseudo_inverse"`):
/// [`crate::distribution::DistributionSpec::qp_options`] with the scenario's contact grasps on `object` (the nominal
/// one) and the robust cones' disturbance bounds. `coop run`'s control step and `coop check`
/// build it alike.
pub fn qp_distributor(
    s: &ScenarioSpec,
    sys: &CooperativeSystem,
    object: &Object,
) -> Result<Option<QpDistributor>, SimError> {
    let grasps = contact_grasps(s, object)?;
    let contacts: Vec<Option<QpContact>> = grasps
        .iter()
        .zip(&s.arms)
        .map(|(c, a)| {
            let c = c.as_ref()?;
            let frame = object.grasp(&a.grasp)?;
            Some(c.qp_contact(&frame.pose))
        })
        .collect();
    let Some(options) = s
        .distribution
        .qp_options(sys, s.faults.torque_limit.as_ref(), &contacts)
    else {
        return Ok(None);
    };
    let bad = |e: coop_system::SystemError| SimError::Config(format!("[distribution]: {e}"));
    let mut qp = sys.qp_distributor(options).map_err(bad)?;
    let [force, torque] = s.distribution.disturbance_bound();
    qp.set_disturbance_bound(force, torque).map_err(bad)?;
    Ok(Some(qp))
}
