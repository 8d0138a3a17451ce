//! [`SimState`]: a snapshot of a running [`Simulation`] ([`Simulation::state`]) and its restore
//! ([`Simulation::set_state`]).
//!
//! A state holds everything the rest of the run depends on: the plant's ODE state and what the
//! plant keeps beside it (joint-stop impacts and the time of its last step, the joints that
//! reached a stop, the grasp frames slips moved; each contact grasp's mode, slip direction,
//! status and slip distance, the contacts' statistics; the reduced plant's IK warm start), the
//! integrator's (the adaptive step size, the counters), the object-level controller's
//! (`Controller::save_state`: σ integral, differentiators, observer) or the user's joint-level
//! controller's (`JointController::save_state`), the measurement delay line, the fault stage's
//! (active faults, locked torques, slips done), the metrics accumulators and events (with the
//! contact events' counts: slip events listed per arm, whether a drop was reported), the time
//! and step counters. The noise and disturbance streams are counter-based (keyed on the step and
//! the time), so the step counter is their position. Sinks are not in it.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::{Integ, PlantOde, SimCore, Simulation};
use crate::faults::FaultState;
use crate::metrics::{Accumulator, Event, EventKind};
use crate::plant::PlantState;
use crate::pose::SimPose;
use crate::scenario::ScenarioSpec;
use crate::SimError;

/// The format of [`SimState`] (a state of another format is refused).
const FORMAT: u32 = 3;

/// A snapshot of a [`Simulation`] between two control steps ([`Simulation::state`]): `Clone`,
/// and serde `Serialize` / `Deserialize` (every number exact through serde_json, whose
/// `float_roundtrip` feature the workspace enables). Restored by [`Simulation::set_state`] into
/// a simulation of the same scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimState {
    format: u32,
    scenario: String,
    fingerprint: String,
    user_controller: bool,
    k: u64,
    t: f64,
    k_done: u64,
    t_reached: f64,
    wall_s: f64,
    x: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    pose: Vec<f64>,
    velocity: Vec<f64>,
    commanded: Vec<f64>,
    applied: Vec<f64>,
    plant: PlantState,
    integrator_step: f64,
    integrator_stats: crate::integrator::IntegratorStats,
    controller: Vec<f64>,
    /// The distribution's own observer (`distribution.observer`; empty without one).
    #[serde(default)]
    distribution_observer: Vec<f64>,
    user: Option<Vec<u8>>,
    faults: FaultState,
    delay: Vec<f64>,
    metrics: Accumulator,
    events: Vec<Event>,
    events_seen: usize,
    stop_reason: Option<String>,
    saturation_reported: bool,
    contact_slip_events: Vec<usize>,
    contact_dropped: bool,
    /// When the object was first dropped, and the pose of the joint hold that followed (once it
    /// started).
    #[serde(default)]
    drop_time: Option<f64>,
    #[serde(default)]
    hold_target: Option<Vec<f64>>,
    /// The distribution program's largest solve time (µs), its infeasible steps, and whether the
    /// `qp_infeasible` event was recorded (`[distribution] kind = "qp"`).
    qp_max_us: f64,
    qp_infeasible_steps: u64,
    qp_infeasible_reported: bool,
    /// The grasp events' state (`[[grasp_events]]`: events done, holding set, the released
    /// arms' paths, the nominal model's grasp frames); none without grasp events.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    grasp_events: Option<crate::grasp_events::GraspEventsState>,
}

impl SimState {
    /// Time of the sample the state is at, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Control steps taken.
    pub fn steps_taken(&self) -> u64 {
        self.k
    }

    /// The name of the scenario the state was taken from.
    pub fn scenario_name(&self) -> &str {
        &self.scenario
    }

    /// The fingerprint of that scenario (what [`Simulation::set_state`] compares).
    pub fn fingerprint(&self) -> &str {
        &self.fingerprint
    }
}

/// A fingerprint of what a run depends on in a resolved scenario (every section but the names,
/// the file paths and the logging; of the controllers, the selected one): FNV-1a of its text,
/// hashed as it is written (no text is kept, so the count of allocations of a run does not depend
/// on the scenario's values).
pub(super) fn fingerprint(s: &ScenarioSpec) -> String {
    use std::fmt::Write;
    let mut h = Fnv1a(0xCBF2_9CE4_8422_2325);
    // Writing into the hasher cannot fail.
    let _ = write!(
        h,
        "{:?}\n{:?}\n{:?}\n{:?}\n{}\n{:?}\n{:?}\n{:?}\n{:?}\n{:?}",
        s.gravity,
        s.object,
        s.arms,
        s.reference,
        s.controller,
        s.controller_entry(),
        s.disturbance,
        s.mismatch,
        s.faults,
        s.simulation,
    );
    if !s.grasp_events.is_empty() {
        let _ = write!(h, "\n{:?}", s.grasp_events);
    }
    // Sized up front: `format!` would grow the text once or not depending on the hash's leading
    // zeros (a value-dependent allocation in `Simulation::new`).
    let mut text = String::with_capacity(16);
    let _ = write!(text, "{:016x}", h.0);
    text
}

/// FNV-1a over the bytes written to it (the same value as coop-runs' `sweep::fnv1a` of their
/// concatenation).
struct Fnv1a(u64);

impl std::fmt::Write for Fnv1a {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        for &b in s.as_bytes() {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01B3);
        }
        Ok(())
    }
}

fn check_len(what: &str, got: usize, expected: usize) -> Result<(), SimError> {
    if got == expected {
        return Ok(());
    }
    Err(SimError::Config(format!(
        "set_state: the state's {what} has {got} entries, the simulation's {expected}"
    )))
}

impl<P: SimPose<D> + Send, const D: usize> SimCore<P, D> {
    /// The state of the run ([`SimState`]); `scenario` and `fingerprint` name it.
    pub(super) fn save(&self, scenario: &str, fingerprint: &str) -> Result<SimState, SimError> {
        let mut controller = Vec::new();
        let user = match &self.user {
            Some(u) => Some(u.save_state().map_err(|e| {
                SimError::Config(format!(
                    "state: the user controller cannot save its state: {e}"
                ))
            })?),
            None => {
                if !self.ctl.controller.save_state(&mut controller) {
                    return Err(SimError::Config(format!(
                        "state: controller `{}` (kind `{}`) cannot save its state \
                         (it does not implement Controller::save_state)",
                        self.ctl.info.name, self.ctl.info.kind
                    )));
                }
                None
            }
        };
        let mut distribution_observer = Vec::new();
        self.ctl.save_distribution_state(&mut distribution_observer);
        let (integrator_step, integrator_stats) = match &self.integ {
            Integ::Rk4(r, _) => (0.0, r.stats),
            Integ::Dp(d) => (d.step_size(), d.stats),
        };
        Ok(SimState {
            format: FORMAT,
            scenario: scenario.to_string(),
            fingerprint: fingerprint.to_string(),
            user_controller: self.user.is_some(),
            k: self.k,
            t: self.k as f64 * self.dt,
            k_done: self.k_done,
            t_reached: self.t_reached,
            wall_s: self.wall.as_secs_f64(),
            x: self.x.clone(),
            q: self.q.clone(),
            qd: self.qd.clone(),
            pose: self.pose.clone(),
            velocity: self.v0[..D].to_vec(),
            commanded: self.buf.cmd.clone(),
            applied: self.buf.tau.clone(),
            plant: match &self.plant {
                PlantOde::Constrained(c) => c.save(),
                PlantOde::Reduced(r) => r.save(),
            },
            integrator_step,
            integrator_stats,
            controller,
            distribution_observer,
            user,
            faults: self.faults.save(),
            delay: self.delay.ring().to_vec(),
            metrics: self.metrics.acc.clone(),
            events: self.events.clone(),
            events_seen: self.events_seen,
            stop_reason: self.stop_reason.clone(),
            saturation_reported: self.saturation_reported,
            contact_slip_events: self.slip_events.clone(),
            contact_dropped: self.dropped,
            drop_time: self.drop_time,
            hold_target: self
                .hold
                .as_ref()
                .and_then(|h| h.target().map(<[f64]>::to_vec)),
            qp_max_us: self.metrics.qp_max_us,
            qp_infeasible_steps: self.metrics.qp_infeasible,
            qp_infeasible_reported: self.qp_infeasible_reported,
            grasp_events: self.grasp_events.as_ref().map(|g| g.save()),
        })
    }

    /// Every check of a state against this simulation that needs no change to it.
    fn check(&self, s: &SimState) -> Result<(), SimError> {
        if s.user_controller != self.user.is_some() {
            let which = |u: bool| {
                if u {
                    "a user controller"
                } else {
                    "the scenario's controller"
                }
            };
            return Err(SimError::Config(format!(
                "set_state: the state is of a run with {}, the simulation runs {}",
                which(s.user_controller),
                which(self.user.is_some())
            )));
        }
        check_len("plant state", s.x.len(), self.x.len())?;
        check_len("joint positions", s.q.len(), self.q.len())?;
        check_len("joint velocities", s.qd.len(), self.qd.len())?;
        check_len("object pose", s.pose.len(), self.pose.len())?;
        check_len("object velocity", s.velocity.len(), D)?;
        check_len("commanded torques", s.commanded.len(), self.buf.cmd.len())?;
        check_len("applied torques", s.applied.len(), self.buf.tau.len())?;
        check_len("delay line", s.delay.len(), self.delay.ring().len())?;
        check_len(
            "contact slip event counts",
            s.contact_slip_events.len(),
            self.slip_events.len(),
        )?;
        if let Some(t) = &s.hold_target {
            if self.hold.is_none() {
                return Err(SimError::Config(
                    "set_state: the state holds the arms after a drop; this simulation has no joint hold (no contact grasps, or a user controller)".into(),
                ));
            }
            check_len("joint hold pose", t.len(), self.q.len())?;
        }
        if s.grasp_events.is_some() != self.grasp_events.is_some() {
            return Err(SimError::Config(
                "set_state: the state's grasp events do not fit the simulation's".into(),
            ));
        }
        if s.k > self.steps || s.k_done > s.k {
            return Err(SimError::Config(format!(
                "set_state: the state is at step {} (of {} done), the run has {} steps",
                s.k, s.k_done, self.steps
            )));
        }
        if s.events_seen > s.events.len() {
            return Err(SimError::Config(
                "set_state: the state's event list is shorter than its seen count".into(),
            ));
        }
        if !s.metrics.fits(D, P::POSITION_DIM) {
            return Err(SimError::Config(format!(
                "set_state: the state's metrics are not of a {D}-axis object"
            )));
        }
        if !(s.wall_s.is_finite() && s.wall_s >= 0.0) {
            return Err(SimError::Config(format!(
                "set_state: the state's wall time {} s is not a duration",
                s.wall_s
            )));
        }
        Ok(())
    }

    /// Restores a state of this simulation's scenario: checks first; a failure after the
    /// checks (a controller refusing its state) leaves the run stopped with the reason.
    pub(super) fn load(&mut self, s: &SimState) -> Result<(), SimError> {
        self.check(s)?;
        if let Err(e) = self.load_parts(s) {
            let t = self.k as f64 * self.dt;
            self.halt(t, Some(EventKind::Stopped), format!("{e}"));
            return Err(e);
        }
        Ok(())
    }

    fn load_parts(&mut self, s: &SimState) -> Result<(), SimError> {
        match &mut self.plant {
            PlantOde::Constrained(c) => c.load(&s.plant)?,
            PlantOde::Reduced(r) => r.load(&s.plant)?,
        }
        self.faults.load(&s.faults)?;
        if let (Some(g), Some(saved), PlantOde::Constrained(c)) =
            (&mut self.grasp_events, &s.grasp_events, &mut self.plant)
        {
            g.load(saved, &mut self.ctl.nominal, c.plant_mut())?;
        }
        match &mut self.user {
            Some(u) => u
                .load_state(s.user.as_deref().unwrap_or(&[]))
                .map_err(|e| {
                    SimError::Config(format!(
                        "set_state: the user controller cannot restore its state: {e}"
                    ))
                })?,
            None => self
                .ctl
                .controller
                .load_state(&s.controller)
                .map_err(|e| SimError::Config(format!("set_state: {e}")))?,
        }
        self.ctl.load_distribution_state(&s.distribution_observer)?;
        match &mut self.integ {
            Integ::Rk4(r, _) => r.stats = s.integrator_stats,
            Integ::Dp(d) => {
                d.set_step_size(s.integrator_step);
                d.stats = s.integrator_stats;
            }
        }
        self.delay.set_ring(&s.delay)?;
        self.x.copy_from_slice(&s.x);
        self.q.copy_from_slice(&s.q);
        self.qd.copy_from_slice(&s.qd);
        self.pose.copy_from_slice(&s.pose);
        self.v0[..D].copy_from_slice(&s.velocity);
        self.buf.cmd.copy_from_slice(&s.commanded);
        self.buf.tau.copy_from_slice(&s.applied);
        self.metrics.acc = s.metrics.clone();
        self.events = s.events.clone();
        self.events_seen = s.events_seen;
        self.stop_reason = s.stop_reason.clone();
        self.saturation_reported = s.saturation_reported;
        self.slip_events.copy_from_slice(&s.contact_slip_events);
        self.dropped = s.contact_dropped;
        self.drop_time = s.drop_time;
        if let Some(h) = &mut self.hold {
            h.restore(s.hold_target.as_deref());
        }
        self.metrics.qp_max_us = s.qp_max_us;
        self.metrics.qp_infeasible = s.qp_infeasible_steps;
        self.qp_infeasible_reported = s.qp_infeasible_reported;
        self.k = s.k;
        self.k_done = s.k_done;
        self.t_reached = s.t_reached;
        self.wall = Duration::from_secs_f64(s.wall_s);
        Ok(())
    }
}

impl Simulation {
    /// A snapshot of the run between two control steps ([`SimState`]): restored by
    /// [`Simulation::set_state`] into this or a fresh simulation of the same scenario, the run
    /// continues bit for bit as it would have from here. An error when the controller cannot
    /// save its state (a registered object-level controller without `Controller::save_state`,
    /// a user joint-level controller without `JointController::save_state`). Allocates; not for
    /// the control step.
    pub fn state(&self) -> Result<SimState, SimError> {
        self.engine.save(&self.scenario.name, &self.fingerprint)
    }

    /// Restores a [`Simulation::state`] of a simulation of the same scenario (the same resolved
    /// sections, controller and dimensions; the scenario's file and name may differ). Refused,
    /// with the reason and nothing changed, for a state of another scenario, another format or
    /// another kind of controller, or once the simulation was finished. Sinks are not part of the
    /// state: attached ones see the following steps.
    pub fn set_state(&mut self, state: &SimState) -> Result<(), SimError> {
        if state.format != FORMAT {
            return Err(SimError::Config(format!(
                "set_state: the state is of format {}, this coop reads format {FORMAT}",
                state.format
            )));
        }
        if state.fingerprint != self.fingerprint {
            return Err(SimError::Config(format!(
                "set_state: the state is of another scenario (`{}`, fingerprint {}); this \
                 simulation runs `{}` (fingerprint {}): a state restores only into a simulation \
                 of the same scenario",
                state.scenario, state.fingerprint, self.scenario.name, self.fingerprint
            )));
        }
        if self.closed.is_some() {
            return Err(SimError::Config(
                "set_state: the simulation was finished (its sinks are closed)".into(),
            ));
        }
        self.engine.load(state)
    }
}
