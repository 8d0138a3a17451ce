//! Grasp events at run time (`[[grasp_events]]`): an arm lets go of the object (`release`) and
//! takes hold again (`grasp`), e.g. a handover or a regrasp while the other arms carry
//! (docs/simulation.md, "Grasp events").
//!
//! - The holding set is a mask on the nominal model ([`coop_system::CooperativeSystem::set_holding`]:
//!   eq. 16's sums, the pseudo-inverse and the distribution run over the holding arms) and on the
//!   constrained plant ([`coop_system::ConstrainedPlant::set_holding`]: a released arm's
//!   constraint rows leave the solve, λ_i = 0). The object-level controller keeps its state.
//! - A released arm is driven by an operational-space tracking law of its own
//!   (`GraspEvents::free_arm_torques`): `τ = Jᵀ (M ẍ* + C ẋ + g)` with
//!   `ẍ* = −K_p e − K_d (ẋ − ẋ_d)` (K_p = ω², K_d = 2ω, ω = [`FREE_ARM_NATURAL_FREQUENCY`]), on a
//!   path that retreats from the grasp by `approach` against the contact normal, moves (object
//!   frame) to the target grasp frame and arrives on it at the grasp event's time, each of the
//!   three legs a third of the time between the events with a minimum-jerk profile. Without a
//!   later grasp the tip retreats within [`RETREAT_TIME`] and stays there (world frame).
//! - At a `grasp` event the grasp re-forms where the tip is (its object-frame pose becomes the
//!   grasp frame, of the plant with the true chain and of the nominal model with its own) when
//!   the tip is within `tolerance` (and, rigid, `angle_tolerance`) of the target frame; the
//!   state is then projected onto the grasps (the arm's joint rates take the object's velocity
//!   at its grasp; the object's state is kept). Otherwise a `grasp_failed` event and the arm
//!   stays on its path's end.
//!
//! Allocation: none per step; an event allocates its event message and, for a release, the
//! nominal model's rank check of the new holding set.

use coop_system::{
    grasp_error, ConstrainedPlant, ContactGrasp, CooperativeSystem, GraspKind, Object, ObjectPose,
    ObjectSpace,
};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::check::Invalid;
use crate::distribution::DistributionKind;
use crate::scenario::{
    GraspAction, GraspEventSpec, GraspKindSpec, PlantKind, ScenarioSpec, DEFAULT_ANGLE_TOLERANCE,
    DEFAULT_APPROACH, DEFAULT_GRASP_TOLERANCE,
};
use crate::SimError;

/// Natural frequency ω (rad/s) of a released arm's tracking law: K_p = ω², K_d = 2ω.
pub const FREE_ARM_NATURAL_FREQUENCY: f64 = 30.0;

/// How long (s) a released arm without a later grasp event takes to retreat.
pub const RETREAT_TIME: f64 = 0.5;

/// The checks of `[[grasp_events]]` the scenario file alone decides (the loader's
/// [`crate::validate::scenario_values`]): numbers, arm names, the order of each arm's events,
/// keys that belong to the other action, and the combinations the simulation does not support.
pub(crate) fn check(s: &ScenarioSpec) -> Result<(), Invalid> {
    if s.grasp_events.is_empty() {
        return Ok(());
    }
    let whole = |m: &str| Invalid::new("grasp_events", m.to_string());
    if s.simulation.plant != PlantKind::Constrained {
        return Err(whole(
            "needs simulation.plant = \"constrained\" (the reduced plant's arms follow the object \
             by inverse kinematics: an arm cannot let go)",
        ));
    }
    if s.distribution.kind != DistributionKind::PseudoInverse {
        return Err(whole(
            "needs the pseudo-inverse distribution ([distribution] kind = \"pseudo_inverse\"); \
             the conic program's holding set is not re-formed at run time",
        ));
    }
    if let Some(a) = s
        .arms
        .iter()
        .find(|a| a.grasp_kind == GraspKindSpec::Contact)
    {
        return Err(whole(&format!(
            "arm `{}` has a contact grasp: grasp events are for point and rigid grasps (a \
             contact opens and closes by itself)",
            a.name
        )));
    }
    let duration = s.simulation.duration;
    let mut holding = vec![true; s.arms.len()];
    let mut last = vec![f64::NEG_INFINITY; s.arms.len()];
    for (k, e) in s.grasp_events.iter().enumerate() {
        let key = |f: &str| format!("grasp_events[{k}].{f}");
        // The event happens at the nearest control step; the last one starts at T − Δt.
        let last_step = duration - s.simulation.control_period;
        if !(e.at.is_finite()
            && e.at >= 0.0
            && e.at <= last_step + 0.5 * s.simulation.control_period)
        {
            return Err(Invalid::new(
                key("at"),
                format!(
                    "must be a time in [0, {last_step}] s (a control step of the run: the last starts at \
                     simulation.duration − control_period), got {}",
                    e.at
                ),
            ));
        }
        let Some(i) = s.arms.iter().position(|a| a.name == e.arm) else {
            let names: Vec<&str> = s.arms.iter().map(|a| a.name.as_str()).collect();
            return Err(Invalid::new(
                key("arm"),
                format!("no arm \"{}\" (arms: {})", e.arm, names.join(", ")),
            ));
        };
        if e.at <= last[i] {
            return Err(Invalid::new(
                key("at"),
                format!(
                    "{} s is not after arm `{}`'s previous event at {} s (each arm's events in time order)",
                    e.at, e.arm, last[i]
                ),
            ));
        }
        last[i] = e.at;
        let other = |f: &str, v: bool| -> Result<(), Invalid> {
            match v {
                true => Err(Invalid::new(
                    key(f),
                    format!("is not a key of a {:?} event", e.action).to_lowercase(),
                )),
                false => Ok(()),
            }
        };
        match e.action {
            GraspAction::Release => {
                if !holding[i] {
                    return Err(Invalid::new(
                        key("action"),
                        format!(
                            "arm `{}` does not hold the object at {} s: released already",
                            e.arm, e.at
                        ),
                    ));
                }
                other("frame", e.frame.is_some())?;
                other("tolerance", e.tolerance.is_some())?;
                other("angle_tolerance", e.angle_tolerance.is_some())?;
                let a = e.approach.unwrap_or(DEFAULT_APPROACH);
                if !(a.is_finite() && a >= 0.0) {
                    return Err(Invalid::new(
                        key("approach"),
                        format!("must be a finite distance >= 0 (m), got {a}"),
                    ));
                }
                holding[i] = false;
                if holding.iter().all(|h| !h) {
                    return Err(Invalid::new(
                        key("action"),
                        "releases the last arm that holds the object (the object would fall: \
                         not modelled with bilateral grasps)",
                    ));
                }
            }
            GraspAction::Grasp => {
                if holding[i] {
                    return Err(Invalid::new(
                        key("action"),
                        format!(
                            "arm `{}` holds the object at {} s: only a released arm can grasp",
                            e.arm, e.at
                        ),
                    ));
                }
                other("approach", e.approach.is_some())?;
                for (f, v) in [
                    ("tolerance", e.tolerance),
                    ("angle_tolerance", e.angle_tolerance),
                ] {
                    if let Some(v) = v {
                        if !(v.is_finite() && v > 0.0) {
                            return Err(Invalid::new(
                                key(f),
                                format!("must be a finite number > 0, got {v}"),
                            ));
                        }
                    }
                }
                holding[i] = true;
            }
        }
    }
    Ok(())
}

/// One event as the run applies it, in time order.
#[derive(Debug, Clone)]
struct Planned {
    /// Index in `[[grasp_events]]`.
    index: usize,
    at: f64,
    arm: usize,
    action: GraspAction,
    /// The target grasp frame's name and pose (`object_T_grasp`) of a grasp event, the arm's
    /// own grasp for a release (the path's end is the next grasp's target).
    frame: String,
    target: Isometry3<f64>,
    /// The outward direction (object frame, against the contact normal) of the target frame (a
    /// grasp), of the arm's grasp at the release (a release).
    outward: Vector3<f64>,
    approach: f64,
    tolerance: f64,
    angle_tolerance: f64,
}

/// A released arm's path: from its grasp frame at the release (object frame) back by `approach`,
/// across to the target frame and onto it at `t1`; or (no later grasp) back within
/// [`RETREAT_TIME`] and held in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FreePath {
    /// Release time, s.
    pub t0: f64,
    /// Time of the grasp it ends at (s), or `None`.
    pub t1: Option<f64>,
    /// Grasp frame at the release (object frame).
    pub from: Isometry3<f64>,
    /// Target grasp frame (object frame).
    pub to: Isometry3<f64>,
    /// Outward unit directions at `from` and `to` (object frame).
    pub out_from: Vector3<f64>,
    pub out_to: Vector3<f64>,
    /// Retreat distance, m.
    pub approach: f64,
    /// Without a later grasp: the object's world pose at the release (the path is held there).
    pub anchor: Option<Isometry3<f64>>,
}

/// Minimum-jerk blend s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on [0, 1] (clamped) and its derivative in τ.
fn blend(tau: f64) -> (f64, f64) {
    if tau <= 0.0 {
        return (0.0, 0.0);
    }
    if tau >= 1.0 {
        return (1.0, 0.0);
    }
    let t2 = tau * tau;
    (
        t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - 2.0 * tau + t2),
    )
}

impl FreePath {
    /// The desired tip frame at `t` in the object frame (or, with an anchor, relative to it), and
    /// its velocity there: linear (object axes) and angular (object axes).
    fn at(&self, t: f64) -> (Isometry3<f64>, Vector3<f64>, Vector3<f64>) {
        let (s, sd, b, bd) = match self.t1 {
            Some(t1) => {
                let leg = (t1 - self.t0) / 3.0;
                let (up, upd) = blend((t - self.t0) / leg);
                let (down, downd) = blend((t - (t1 - leg)) / leg);
                let (b, bd) = blend((t - self.t0 - leg) / leg);
                (up - down, (upd - downd) / leg, b, bd / leg)
            }
            None => {
                let (s, sd) = blend((t - self.t0) / RETREAT_TIME);
                (s, sd / RETREAT_TIME, 0.0, 0.0)
            }
        };
        let (s, sd) = (s * self.approach, sd * self.approach);
        let (pf, pt) = (self.from.translation.vector, self.to.translation.vector);
        let u = self.out_from + (self.out_to - self.out_from) * b;
        let p = pf + (pt - pf) * b + u * s;
        let pd = (pt - pf) * bd + u * sd + (self.out_to - self.out_from) * (s * bd);
        let (qf, qt) = (self.from.rotation, self.to.rotation);
        let phi = (qf.inverse() * qt).scaled_axis();
        let q = qf * UnitQuaternion::from_scaled_axis(phi * b);
        let w = qf * (phi * bd);
        (Isometry3::from_parts(p.into(), q), pd, w)
    }
}

/// Per arm: whether it is released, and its path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspEventsState {
    /// Events applied (index in time order).
    pub done: Vec<bool>,
    /// Per arm: released.
    pub released: Vec<bool>,
    /// Per arm: the free path while released.
    pub paths: Vec<Option<FreePath>>,
    /// The nominal model's grasp frames (object frame), per arm.
    pub nominal_frames: Vec<Isometry3<f64>>,
}

/// The run's grasp events and the released arms' law (allocation-free per step).
pub(crate) struct GraspEvents {
    events: Vec<Planned>,
    state: GraspEventsState,
    names: Vec<String>,
    kind: ObjectSpace,
    /// Scratch: task error and acceleration (≤ 6), torques (largest arm).
    err: [f64; 6],
    accel: [f64; 6],
    tau: Vec<f64>,
}

/// The outward direction of a grasp frame (object frame): against its contact normal (the
/// object file's `normal`, else [`ContactGrasp::default_normal`]); zero where none is defined.
fn outward(kind: ObjectSpace, frame: &coop_system::GraspFrame) -> Vector3<f64> {
    let n = match frame.normal {
        Some(n) => Some(n),
        None => ContactGrasp::default_normal(kind, &frame.pose).ok(),
    };
    n.map_or(Vector3::zeros(), |n| -n.normalize())
}

impl GraspEvents {
    /// The events of `s` against the nominal model `sys` (its object's grasp frames; the holding
    /// set's rank after each release). None without events.
    pub(crate) fn new(
        s: &ScenarioSpec,
        sys: &CooperativeSystem,
        object: &Object,
    ) -> Result<Option<GraspEvents>, SimError> {
        if s.grasp_events.is_empty() {
            return Ok(None);
        }
        let invalid = |k: usize, f: &str, message: String| {
            SimError::Scenario(crate::ScenarioError::Invalid {
                file: s.path.clone(),
                key: format!("grasp_events[{k}].{f}"),
                message,
            })
        };
        let kind = object.kind;
        let mut order: Vec<usize> = (0..s.grasp_events.len()).collect();
        order.sort_by(|&a, &b| s.grasp_events[a].at.total_cmp(&s.grasp_events[b].at));
        let mut holding = vec![true; s.arms.len()];
        // The outward direction of each arm's grasp as the events leave it.
        let mut current = Vec::with_capacity(s.arms.len());
        for a in sys.assembly().arms.iter() {
            current.push(
                object
                    .grasp(&a.grasp.frame)
                    .map_or(Vector3::zeros(), |f| outward(kind, f)),
            );
        }
        let mut events = Vec::with_capacity(order.len());
        for k in order {
            let e: &GraspEventSpec = &s.grasp_events[k];
            let arm = s
                .arms
                .iter()
                .position(|a| a.name == e.arm)
                .ok_or_else(|| invalid(k, "arm", format!("no arm \"{}\"", e.arm)))?;
            let name = e.frame.clone().unwrap_or_else(|| s.arms[arm].grasp.clone());
            let frame = object.grasp(&name).ok_or_else(|| {
                invalid(
                    k,
                    "frame",
                    format!(
                        "no grasp \"{name}\" on object `{}` (grasps: {})",
                        object.name,
                        object.grasp_names()
                    ),
                )
            })?;
            holding[arm] = e.action == GraspAction::Grasp;
            let out = match e.action {
                GraspAction::Release => current[arm],
                GraspAction::Grasp => {
                    current[arm] = outward(kind, frame);
                    current[arm]
                }
            };
            if !sys.assembly().holding_rank_ok(sys.grasp_frames(), &holding) {
                return Err(invalid(
                    k,
                    "action",
                    format!(
                        "the arms that still hold the object at {} s do not determine its motion \
                         (their grasp map has rank < {})",
                        e.at,
                        sys.object_dim()
                    ),
                ));
            }
            events.push(Planned {
                index: k,
                at: e.at,
                arm,
                action: e.action,
                frame: name,
                target: frame.pose,
                outward: out,
                approach: e.approach.unwrap_or(DEFAULT_APPROACH),
                tolerance: e.tolerance.unwrap_or(DEFAULT_GRASP_TOLERANCE),
                angle_tolerance: e.angle_tolerance.unwrap_or(DEFAULT_ANGLE_TOLERANCE),
            });
        }
        let asm = sys.assembly();
        let largest = asm.arms.iter().map(|a| a.dof).max().unwrap_or(0);
        Ok(Some(GraspEvents {
            state: GraspEventsState {
                done: vec![false; events.len()],
                released: vec![false; asm.arms.len()],
                paths: vec![None; asm.arms.len()],
                nominal_frames: sys.grasp_frames().to_vec(),
            },
            events,
            names: s.arms.iter().map(|a| a.name.clone()).collect(),
            kind,
            err: [0.0; 6],
            accel: [0.0; 6],
            tau: vec![0.0; largest],
        }))
    }

    /// The next event due at `t` (within half a control period `dt`), marked done: its index in
    /// time order.
    pub(crate) fn next_due(&mut self, t: f64, dt: f64) -> Option<usize> {
        let k = (0..self.events.len())
            .find(|&k| !self.state.done[k] && t >= self.events[k].at - 0.5 * dt)?;
        self.state.done[k] = true;
        Some(k)
    }

    /// Applies event `k` at `t` to the nominal model and the plant (state `q` joints, `pose` the
    /// object's world pose): returns the event kind and its message.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn apply(
        &mut self,
        k: usize,
        t: f64,
        sys: &mut CooperativeSystem,
        plant: &mut ConstrainedPlant,
        q: &[f64],
        pose: &ObjectPose,
    ) -> Result<(crate::EventKind, String), SimError> {
        let e = self.events[k].clone();
        let arm = e.arm;
        let name = self.names[arm].clone();
        let sys_err = |source| SimError::System {
            context: format!("grasp event {} at t = {t:.6} s", e.index),
            source,
        };
        let slot = &sys.assembly().arms[arm];
        let (o, n, grasp_kind) = (slot.joint_offset, slot.dof, slot.grasp.kind);
        let qa = &q[o..o + n];
        match e.action {
            GraspAction::Release => {
                let from = sys.grasp_frames()[arm];
                let next = self.events[k + 1..]
                    .iter()
                    .find(|f| f.arm == arm && f.action == GraspAction::Grasp);
                let out_from = e.outward;
                let path = FreePath {
                    t0: t,
                    t1: next.map(|f| f.at),
                    from,
                    to: next.map_or(from, |f| f.target),
                    out_from,
                    out_to: next.map_or(out_from, |f| f.outward),
                    approach: e.approach,
                    anchor: next.is_none().then(|| pose.to_isometry()),
                };
                sys.set_holding(arm, false).map_err(sys_err)?;
                plant.set_holding(arm, false).map_err(sys_err)?;
                self.state.released[arm] = true;
                self.state.paths[arm] = Some(path);
                let msg = match next {
                    Some(f) => format!(
                        "arm `{name}` released the object; it re-grasps at grasp `{}` at t = {} s",
                        f.frame, f.at
                    ),
                    None => format!(
                        "arm `{name}` released the object and retreats {} m",
                        e.approach
                    ),
                };
                Ok((crate::EventKind::Release, msg))
            }
            GraspAction::Grasp => {
                let tip = plant
                    .tip_in_object(arm, qa, pose, &e.target.rotation)
                    .map_err(sys_err)?;
                let dist = (tip.translation.vector - e.target.translation.vector).norm();
                let angle = match grasp_kind {
                    GraspKind::Rigid => tip.rotation.angle_to(&e.target.rotation),
                    GraspKind::Point => 0.0,
                };
                if dist > e.tolerance || angle > e.angle_tolerance {
                    return Ok((
                        crate::EventKind::GraspFailed,
                        format!(
                            "arm `{name}` could not grasp `{}`: its tip is {dist:.3e} m and \
                             {angle:.3e} rad from it (tolerance {} m, {} rad); the arm stays free",
                            e.frame, e.tolerance, e.angle_tolerance
                        ),
                    ));
                }
                let own = sys
                    .tip_in_object(arm, qa, pose, &e.target.rotation)
                    .map_err(sys_err)?;
                plant.set_grasp_frame(arm, &tip).map_err(sys_err)?;
                plant.set_holding(arm, true).map_err(sys_err)?;
                sys.set_grasp_frame(arm, &own).map_err(sys_err)?;
                sys.set_holding(arm, true).map_err(sys_err)?;
                self.state.released[arm] = false;
                self.state.paths[arm] = None;
                self.state.nominal_frames[arm] = own;
                Ok((
                    crate::EventKind::Grasp,
                    format!(
                        "arm `{name}` grasped `{}` with its tip {dist:.3e} m and {angle:.3e} rad \
                         from it",
                        e.frame
                    ),
                ))
            }
        }
    }

    /// The released arms' torques at `t` into `tau` (flat; the holding arms' entries untouched),
    /// from the nominal model updated at the measurement (object pose `pose`, velocity `v0`).
    pub(crate) fn free_arm_torques(
        &mut self,
        t: f64,
        sys: &mut CooperativeSystem,
        pose: &ObjectPose,
        v0: &[f64],
        tau: &mut [f64],
    ) -> Result<(), coop_system::SystemError> {
        let w = FREE_ARM_NATURAL_FREQUENCY;
        let (kp, kd) = (w * w, 2.0 * w);
        let world_t_object = pose.to_isometry();
        for arm in 0..self.state.released.len() {
            let Some(path) = self.state.paths[arm].filter(|_| self.state.released[arm]) else {
                continue;
            };
            let (o_t_d, pd, wd) = path.at(t);
            let base = path.anchor.unwrap_or(world_t_object);
            let desired = base * o_t_d;
            // Desired velocity (world): the object's motion at the desired point plus the path's.
            let r = desired.translation.vector - base.translation.vector;
            let (mut lin, mut ang) = (base.rotation * pd, base.rotation * wd);
            if path.anchor.is_none() {
                let (v, om) = match self.kind {
                    ObjectSpace::Planar => (
                        Vector3::new(v0[0], v0[1], 0.0),
                        Vector3::new(0.0, 0.0, v0[2]),
                    ),
                    ObjectSpace::Spatial => (
                        Vector3::new(v0[0], v0[1], v0[2]),
                        Vector3::new(v0[3], v0[4], v0[5]),
                    ),
                };
                lin += v + om.cross(&r);
                ang += om;
            }
            let slot = &sys.assembly().arms[arm];
            let (t_dim, n, gk) = (slot.task_dim, slot.dof, slot.grasp.kind);
            let tip = sys.workspace(arm).tip_pose;
            grasp_error(self.kind, gk, &tip, &desired, &mut self.err[..t_dim]);
            let xd_des: [f64; 6] = match (self.kind, gk) {
                (ObjectSpace::Planar, GraspKind::Point) => [lin.x, lin.y, 0.0, 0.0, 0.0, 0.0],
                (ObjectSpace::Planar, GraspKind::Rigid) => [lin.x, lin.y, ang.z, 0.0, 0.0, 0.0],
                (ObjectSpace::Spatial, GraspKind::Point) => [lin.x, lin.y, lin.z, 0.0, 0.0, 0.0],
                (ObjectSpace::Spatial, GraspKind::Rigid) => {
                    [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]
                }
            };
            let xd = &sys.arm_model(arm).velocity;
            for k in 0..t_dim {
                self.accel[k] = -kp * self.err[k] - kd * (xd[k] - xd_des[k]);
            }
            let o = slot.joint_offset;
            sys.free_arm_torques(arm, &self.accel[..t_dim], &mut self.tau[..n])?;
            tau[o..o + n].copy_from_slice(&self.tau[..n]);
        }
        Ok(())
    }

    /// The state a snapshot keeps.
    pub(crate) fn save(&self) -> GraspEventsState {
        self.state.clone()
    }

    /// Restores a saved state: the holding set and grasp frames of the nominal model (the
    /// plant's frames are in its own state) and the released arms' paths.
    pub(crate) fn load(
        &mut self,
        s: &GraspEventsState,
        sys: &mut CooperativeSystem,
        plant: &mut ConstrainedPlant,
    ) -> Result<(), SimError> {
        let m = self.state.released.len();
        if s.done.len() != self.events.len()
            || s.released.len() != m
            || s.paths.len() != m
            || s.nominal_frames.len() != m
        {
            return Err(SimError::Config(
                "set_state: the state's grasp events do not fit the simulation's".into(),
            ));
        }
        let err = |source| SimError::System {
            context: "set_state: grasp events".into(),
            source,
        };
        for i in 0..m {
            sys.set_grasp_frame(i, &s.nominal_frames[i]).map_err(err)?;
            sys.set_holding(i, true).map_err(err)?;
            plant.set_holding(i, true).map_err(err)?;
        }
        for i in (0..m).filter(|&i| s.released[i]) {
            sys.set_holding(i, false).map_err(err)?;
            plant.set_holding(i, false).map_err(err)?;
        }
        self.state = s.clone();
        Ok(())
    }
}
