//! [`Simulation`]: a scenario's plant and controller, stepped by the user one control period at a
//! time (docs/library.md); logging, metrics and traces are [`Sink`]s attached to it.
//!
//! One control step (docs/paper.md §7; the data flow of docs/architecture.md): plant state →
//! (sensor noise) → `ControlCore`: arm terms and coupled model of the NOMINAL system at the
//! sample, controller (Θ̂, u, then its internal state advances), wrench distribution to joint
//! torques → faults and torque limits → the plant integrates over the period with those torques
//! held (zero-order hold) and F_d(t) continuous → the sinks see the step. Metrics use the TRUE
//! state at each sample.

use std::any::Any;
use std::sync::Arc;
use std::time::{Duration, Instant};

use coop_system::{
    Assembly, ConstrainedPlant, CooperativeSystem, ObjectModel, ObjectSpace, PlantOptions,
    PlantSolver, SystemOptions,
};
use nalgebra::{DVector, Isometry3, Vector3};

use crate::controllers::ControllerInfo;
use crate::cooperative::{ControlCore, ControlFailure};
use crate::disturbance::Disturbance;
use crate::faults::{Faults, MeasurementDelay};
use crate::grasp_events::GraspEvents;
use crate::hold::JointHold;
use crate::integrator::{DormandPrince, IntegratorKind, OdeSystem, Rk4};
use crate::joint::{JointController, Measurement};
use crate::metrics::{Accumulator, Event, EventKind, Summary};
use crate::plant::{ConstrainedPlantOde, ReducedPlantOde};
use crate::pose::{svec, SimPose};
use crate::scenario::{PlantKind, ScenarioSpec};
use crate::setup::{build, sys_err, Built};
use crate::SimError;

mod snapshot;
pub use snapshot::SimState;

/// What a [`Sink`] sees of one control step: the sample at time `t` (the state before the plant
/// advanced), what the controller made of it, and the plant's response over the period. Slices
/// are flat: d = object dimension (3 planar, 6 spatial), N = total joints, n̄ = stacked task rows.
pub struct StepView<'a> {
    /// Index of the step (0-based).
    pub k: u64,
    /// Sample time, s.
    pub t: f64,
    /// Control period, s.
    pub dt: f64,
    /// True object pose (planar `[x, y, θ]`; spatial `[x, y, z, qx, qy, qz, qw]`).
    pub pose: &'a [f64],
    /// The true pose as an isometry (planar: rotation about z).
    pub pose_isometry: Isometry3<f64>,
    /// True object velocity v0 (d).
    pub velocity: &'a [f64],
    /// Reference pose (flat, as `pose`), velocity and acceleration (d).
    pub reference_pose: &'a [f64],
    /// Reference velocity ẋ0d.
    pub reference_velocity: &'a [f64],
    /// Reference acceleration ẍ0d.
    pub reference_acceleration: &'a [f64],
    /// Tracking error e of the true state (d).
    pub error: &'a [f64],
    /// ė.
    pub error_rate: &'a [f64],
    /// Control wrench u and its parts u0, us, ud (d each).
    pub u: &'a [f64],
    /// Nominal control u0.
    pub u0: &'a [f64],
    /// Switching term us.
    pub us: &'a [f64],
    /// Disturbance compensation ud.
    pub ud: &'a [f64],
    /// Integral sliding variable σ (zeros for controllers without one).
    pub sigma: &'a [f64],
    /// Observer estimate Θ̂ (None without an observer).
    pub theta_hat: Option<&'a [f64]>,
    /// True Θ = −Ω⁻¹ F_d with the nominal Ω at the sample.
    pub theta: &'a [f64],
    /// Θ_lumped = v̇0 (true) − (Ω⁻¹ u + Υ) (nominal model at the sample).
    pub theta_lumped: &'a [f64],
    /// Joint angles and velocities at the sample (true state).
    pub q: &'a [f64],
    /// Joint velocities.
    pub qd: &'a [f64],
    /// The controller's joint torques (before faults and limits).
    pub commanded_torques: &'a [f64],
    /// The joint torques applied to the plant (after faults and limits).
    pub torques: &'a [f64],
    /// Whether a torque limit clipped a joint this step.
    pub saturated: bool,
    /// Grasp forces λ the plant produced at the period start (n̄).
    pub grasp_forces: &'a [f64],
    /// Internal part of λ: λ − (Gᵀ)⁺ Gᵀ λ with the nominal pseudo-inverse (n̄).
    pub internal_forces: &'a [f64],
    /// Its norm, N.
    pub internal_force_norm: f64,
    /// Largest grasp constraint violation (incl. the drift before projection), m or rad.
    pub constraint_violation: f64,
    /// Largest grasp velocity violation.
    pub velocity_violation: f64,
    /// The contact grasps at the sample, four numbers each in arm order: normal force f_n (N),
    /// tangential force ‖f_t‖ (N), slip speed (m/s), mode (0 stick, 1 slip, 2 open); empty
    /// without contact grasps.
    pub contacts: &'a [f64],
    /// The soft fingers (contacts with `torsional_friction` > 0) at the sample, three numbers each
    /// in arm order ([`Simulation::soft_finger_arm_names`]): torsional torque τ_n (N m, on the
    /// object about the normal), relative spin rate of the tip on the object about the normal
    /// (rad/s), torsion mode (0 stick, 1 slip); empty without soft fingers.
    pub torsion: &'a [f64],
    /// Events raised since the previous step (start warnings at step 0, faults, saturation).
    pub events: &'a [Event],
    /// The controller's own signals of the step, in the order of
    /// [`Simulation::controller_signal_names`] (empty when it declares none).
    pub controller_signals: &'a [f64],
    /// The distribution program's report of the step, in the layout of
    /// coop-runs' `mcap_sink::qp_signal_layout` (solve time, iterations, infeasible, slack, the
    /// active cones and torque bounds); None unless `[distribution] kind = "qp"` and the built-in
    /// controller ran this step.
    pub qp: Option<&'a [f64]>,
    /// The controller's nominal system at the sample; its link poses are current when the sink's
    /// [`Sink::wants_link_poses`] said so for this step.
    pub system: &'a CooperativeSystem,
}

/// A consumer of simulation steps (a log, metrics, traces, a live plot…). Sinks run inside
/// [`Simulation::step`], after the plant advanced; an error from a sink stops the step with it.
pub trait Sink: AsAny + Send {
    /// Whether this sink reads the link poses of [`StepView::system`] at step `k` (the simulation
    /// computes them first only when some sink asks).
    fn wants_link_poses(&self, _k: u64) -> bool {
        false
    }
    /// One control step.
    fn record(&mut self, step: &StepView<'_>) -> Result<(), SimError>;
    /// The final sample: the state the run reached at its duration T (after the last step, at
    /// `k` = the number of steps), with what the controller commands there and the plant's grasp
    /// forces for it; no plant step follows. Seen once, at the end of the last [`Simulation::step`]
    /// of a run that reached its duration (not of one that stopped early). Not a control step:
    /// the metrics leave it out, and so does [`TraceSink`].
    fn record_final(&mut self, _step: &StepView<'_>) -> Result<(), SimError> {
        Ok(())
    }
    /// After the last step, with the run's summary (a sink may fill its own fields, as the MCAP
    /// sink does with `mcap` and `mcap_messages`) and the event that stopped the run, if any.
    fn finish(
        &mut self,
        _summary: &mut Summary,
        _stop_event: Option<&Event>,
    ) -> Result<(), SimError> {
        Ok(())
    }
}

/// Lets [`Simulation::remove_sink`] hand a sink back as its own type; implemented for every type.
pub trait AsAny: Any {
    /// The sink as `Any`, for a type test.
    fn as_any(&self) -> &dyn Any;
    /// The boxed sink as `Any`, for the downcast.
    fn into_any(self: Box<Self>) -> Box<dyn Any>;
}

impl<T: Any> AsAny for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn into_any(self: Box<Self>) -> Box<dyn Any> {
        self
    }
}

/// Per-sample traces kept by a [`TraceSink`].
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Sample times.
    pub t: Vec<f64>,
    /// Flat object pose (3 planar, 7 spatial) per sample, true state.
    pub pose: Vec<Vec<f64>>,
    /// Tracking error per sample.
    pub error: Vec<Vec<f64>>,
    /// Control wrench per sample.
    pub u: Vec<Vec<f64>>,
    /// Internal-force norm per sample.
    pub internal_force: Vec<f64>,
    /// Joint positions per sample (true state; all arms, flat in arm order), rad.
    pub q: Vec<Vec<f64>>,
    /// Joint velocities per sample (true state, flat), rad/s.
    pub qd: Vec<Vec<f64>>,
}

/// Keeps a [`Trace`] of every step (allocates per step: for tests, plots and notebooks).
#[derive(Debug, Clone, Default)]
pub struct TraceSink {
    /// What was recorded so far.
    pub trace: Trace,
}

impl Sink for TraceSink {
    fn record(&mut self, s: &StepView<'_>) -> Result<(), SimError> {
        let tr = &mut self.trace;
        tr.t.push(s.t);
        tr.pose.push(s.pose.to_vec());
        tr.error.push(s.error.to_vec());
        tr.u.push(s.u.to_vec());
        tr.internal_force.push(s.internal_force_norm);
        tr.q.push(s.q.to_vec());
        tr.qd.push(s.qd.to_vec());
        Ok(())
    }
}

/// The metrics of summary.json, accumulated from the steps (always attached).
struct Metrics {
    acc: Accumulator,
    has_sigma: bool,
    /// The distribution program's largest solve time (µs) and infeasible steps.
    qp_max_us: f64,
    qp_infeasible: u64,
}

impl Metrics {
    fn record(&mut self, s: &StepView<'_>) {
        if let Some(q) = s.qp {
            // solve_us, then infeasible (crate::distribution::QP_FIELDS).
            self.qp_max_us = self.qp_max_us.max(q[0]);
            self.qp_infeasible += (q[3] != 0.0) as u64;
        }
        let acc = &mut self.acc;
        // A sample holding a non-finite number (the step the state blew up in) is counted, not
        // added: the metrics stay those of the finite samples, and the summary says the run is
        // not ok (Summary::judge).
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let all_finite = finite(s.error)
            && s.theta_hat.map_or(true, finite)
            && finite(s.theta)
            && finite(s.theta_lumped)
            && (!self.has_sigma || finite(s.sigma))
            && finite(s.u)
            && finite(s.torques)
            && finite(&[
                s.internal_force_norm,
                s.constraint_violation,
                s.velocity_violation,
            ]);
        if !all_finite {
            acc.non_finite_samples += 1;
            return;
        }
        acc.error(s.t, s.error);
        acc.observer(s.theta_hat, s.theta);
        acc.observer_lumped(s.theta_hat, s.theta_lumped);
        if self.has_sigma {
            acc.sigma(s.t, s.sigma);
        }
        acc.control(s.u, s.dt, s.k == 0);
        let max_tau = s.torques.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        acc.plant(
            max_tau,
            s.internal_force_norm,
            s.constraint_violation,
            s.velocity_violation,
            s.saturated,
        );
    }
}

/// Handle of an attached sink ([`Simulation::add_sink`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SinkId(usize);

type Sinks = Vec<Option<Box<dyn Sink>>>;

/// The stepping engine of one object dimension (implemented by [`SimCore`] for d = 3 and d = 6).
trait StepEngine: Send {
    fn step(&mut self, sinks: &mut Sinks, src: Source<'_>) -> Result<(), SimError>;
    fn stop(&mut self, reason: &str);
    fn state(&self) -> EngineState<'_>;
    fn summary(&self, s: &ScenarioSpec, built: &BuiltInfo) -> Summary;
    fn stop_event(&self) -> Option<&Event>;
    fn set_plant_solver(&mut self, solver: PlantSolver) -> bool;
    fn signal_names(&self) -> Vec<String>;
    fn save(&self, scenario: &str, fingerprint: &str) -> Result<SimState, SimError>;
    fn load(&mut self, state: &SimState) -> Result<(), SimError>;
    fn qp_report(&self) -> Option<&coop_system::QpStepReport>;
}

/// Borrowed views of an engine's current state.
struct EngineState<'a> {
    k: u64,
    steps: u64,
    dt: f64,
    stopped: Option<&'a str>,
    q: &'a [f64],
    qd: &'a [f64],
    pose: &'a [f64],
    velocity: &'a [f64],
    commanded: &'a [f64],
    applied: &'a [f64],
    system: &'a CooperativeSystem,
    has_observer: bool,
}

/// Where a step's joint torques come from.
#[derive(Clone, Copy)]
enum Source<'a> {
    /// The simulation's controller (the built-in or the user's joint-level controller).
    Controller,
    /// The caller's torques ([`Simulation::step_with_torques`]).
    Torques(&'a [f64]),
    /// The torques of the previous step, held (the final sample after caller-given torques).
    Held,
}

/// What the summary needs of the built scenario.
struct BuiltInfo {
    object_model: ObjectModel,
}

/// A scenario's constrained (or reduced) plant driven by its controller, stepped by the caller.
///
/// ```no_run
/// let scenario = coop_scenario::Scenario::load("examples/dual_two_link/ctc.toml", None)?;
/// let mut sim = coop_sim::Simulation::new(&scenario)?; // writes no files
/// while !sim.finished() {
///     let _q = sim.joint_positions();
///     sim.step()?;
///     let _tau = sim.commanded_torques();
/// }
/// let summary = sim.summary();
/// # Ok::<(), coop_sim::SimError>(())
/// ```
pub struct Simulation {
    engine: Box<dyn StepEngine>,
    sinks: Sinks,
    scenario: ScenarioSpec,
    info: BuiltInfo,
    closed: Option<Summary>,
    /// The scenario's fingerprint ([`SimState`]).
    fingerprint: String,
}

impl Simulation {
    /// Builds the plant, the controller and the start state of `scenario`. Writes no files.
    pub fn new(scenario: &ScenarioSpec) -> Result<Simulation, SimError> {
        Self::build(scenario, None)
    }

    /// [`Simulation::new`] with the user's joint-level controller in place of the scenario's
    /// controller: it is called once per control period with the measured state (after delay and
    /// sensor noise), and its torques go through the scenario's faults and torque limits as the
    /// built-in controller's do. An `Err` from it ends the run (ok = false, its message the
    /// reason). The scenario's reference still defines the tracking error of the metrics. The
    /// summary names the controller `user` (kind `user`).
    pub fn with_controller(
        scenario: &ScenarioSpec,
        mut controller: Box<dyn JointController>,
    ) -> Result<Simulation, SimError> {
        controller.reset();
        Self::build(scenario, Some(controller))
    }

    fn build(
        scenario: &ScenarioSpec,
        user: Option<Box<dyn JointController>>,
    ) -> Result<Simulation, SimError> {
        let built = build(scenario)?;
        let info = BuiltInfo {
            object_model: built.nominal_object.model,
        };
        let engine: Box<dyn StepEngine> = match built.nominal_object.kind {
            ObjectSpace::Planar => {
                Box::new(SimCore::<Vector3<f64>, 3>::new(scenario, built, user)?)
            }
            ObjectSpace::Spatial => {
                Box::new(SimCore::<Isometry3<f64>, 6>::new(scenario, built, user)?)
            }
        };
        Ok(Simulation {
            engine,
            sinks: Vec::new(),
            scenario: scenario.clone(),
            info,
            closed: None,
            fingerprint: snapshot::fingerprint(scenario),
        })
    }

    /// Attaches a sink; it sees every following step.
    pub fn add_sink(&mut self, sink: Box<dyn Sink>) -> SinkId {
        self.sinks.push(Some(sink));
        SinkId(self.sinks.len() - 1)
    }

    /// Detaches a sink and hands it back as its own type (None if the id or the type is wrong).
    pub fn remove_sink<T: Sink>(&mut self, id: SinkId) -> Option<Box<T>> {
        let slot = self.sinks.get_mut(id.0)?;
        if !slot
            .as_ref()
            .is_some_and(|s| (s.as_ref() as &dyn Any).is::<T>())
        {
            return None;
        }
        let b: Box<dyn Any> = slot.take()?;
        b.downcast::<T>().ok()
    }

    /// The attached sink `id` as its own type, left in place (None if the id or the type is
    /// wrong): a [`TraceSink`]'s traces so far, say.
    pub fn sink<T: Sink>(&self, id: SinkId) -> Option<&T> {
        let sink = self.sinks.get(id.0)?.as_ref()?;
        (sink.as_ref() as &dyn Any).downcast_ref::<T>()
    }

    /// True once the run reached its duration or stopped early.
    pub fn finished(&self) -> bool {
        let s = self.engine.state();
        s.stopped.is_some() || s.k >= s.steps
    }

    /// Time of the current sample, s.
    pub fn time(&self) -> f64 {
        let s = self.engine.state();
        s.k as f64 * s.dt
    }

    /// Control steps taken, and in all.
    pub fn steps(&self) -> (u64, u64) {
        let s = self.engine.state();
        (s.k, s.steps)
    }

    /// The control period, s.
    pub fn control_period(&self) -> f64 {
        self.engine.state().dt
    }

    /// Joint angles of all arms at the current sample (flat, arm order; as `Trace::q`), rad.
    pub fn joint_positions(&self) -> &[f64] {
        self.engine.state().q
    }

    /// Joint velocities at the current sample (flat), rad/s.
    pub fn joint_velocities(&self) -> &[f64] {
        self.engine.state().qd
    }

    /// True object pose at the current sample (planar `[x, y, θ]`; spatial
    /// `[x, y, z, qx, qy, qz, qw]`).
    pub fn object_pose(&self) -> &[f64] {
        self.engine.state().pose
    }

    /// True object velocity v0 at the current sample (d).
    pub fn object_velocity(&self) -> &[f64] {
        self.engine.state().velocity
    }

    /// The controller's joint torques of the last step (flat, before faults and limits), N m.
    pub fn commanded_torques(&self) -> &[f64] {
        self.engine.state().commanded
    }

    /// The joint torques the plant received in the last step (after faults and limits), N m.
    pub fn applied_torques(&self) -> &[f64] {
        self.engine.state().applied
    }

    /// The controller's nominal cooperative system (its model at the last sample).
    pub fn system(&self) -> &CooperativeSystem {
        self.engine.state().system
    }

    /// The names of the controller's own signals ([`crate::JointController::signal_names`], or
    /// the object-level controller's `Controller::signal_names`): the fields of the MCAP log's
    /// `/controller/signals` channel and of [`StepView::controller_signals`].
    pub fn controller_signal_names(&self) -> Vec<String> {
        self.engine.signal_names()
    }

    /// The arms whose grasps are frictional contacts (`grasp_kind = "contact"`), in arm order:
    /// the order of [`StepView::contacts`].
    pub fn contact_arm_names(&self) -> Vec<String> {
        self.scenario
            .arms
            .iter()
            .filter(|a| a.grasp_kind == crate::scenario::GraspKindSpec::Contact)
            .map(|a| a.name.clone())
            .collect()
    }

    /// The arms whose contact grasps are soft fingers (`torsional_friction` > 0), in arm order:
    /// the order of [`StepView::torsion`].
    pub fn soft_finger_arm_names(&self) -> Vec<String> {
        self.scenario
            .arms
            .iter()
            .filter(|a| a.grasp_kind == crate::scenario::GraspKindSpec::Contact)
            .filter(|a| a.torsional_friction.is_some_and(|m| m > 0.0))
            .map(|a| a.name.clone())
            .collect()
    }

    /// The wrench-distribution program's report of the last step (`[distribution] kind = "qp"`;
    /// None with the pseudo-inverse, before the first step, and after a step whose torques did
    /// not come from the built-in controller).
    pub fn distribution_report(&self) -> Option<&coop_system::QpStepReport> {
        self.engine.qp_report()
    }

    /// Whether the controller runs a disturbance observer.
    pub fn has_observer(&self) -> bool {
        self.engine.state().has_observer
    }

    /// The scenario this simulation was built from.
    pub fn scenario(&self) -> &ScenarioSpec {
        &self.scenario
    }

    /// Selects how the constrained plant solves for its grasp forces (default
    /// [`PlantSolver::Structured`], O(m); [`PlantSolver::Dense`] is the stacked O(m³) oracle, for
    /// tests and the scaling benchmark). `false` (and nothing changes) with the reduced plant.
    pub fn set_plant_solver(&mut self, solver: PlantSolver) -> bool {
        self.engine.set_plant_solver(solver)
    }

    /// One control period. `Err(SimError::Stopped)` when the run stops early (singularity,
    /// divergence, controller failure, [`Simulation::stop`]); the summary then says why. After the
    /// duration or after [`Simulation::finish`], an `Err(SimError::Config)`.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.check_steppable()?;
        self.engine.step(&mut self.sinks, Source::Controller)
    }

    /// One control period with the caller's joint torques `tau` (N, flat, arm order, N m) in
    /// place of the controller's (MuJoCo's step1/step2 seam): the controller is not called (its
    /// state does not advance); faults, torque limits and the plant act on `tau` as on a
    /// controller's torques, and the metrics and sinks see the step (with a zero control wrench).
    /// Fed the torques a run's controller commanded ([`Simulation::commanded_torques`] after each
    /// step), it reproduces that run's states bit for bit. Errors as [`Simulation::step`], and a
    /// `SimError::Config` for a `tau` of the wrong length, a `SimError::Input` for a non-finite entry.
    pub fn step_with_torques(&mut self, tau: &[f64]) -> Result<(), SimError> {
        let n = self.joint_positions().len();
        if tau.len() != n {
            return Err(SimError::Config(format!(
                "step_with_torques: tau has {} entries, the scenario's arms have {n} joints",
                tau.len()
            )));
        }
        coop_linalg::check_finite("step_with_torques: tau", tau)?;
        self.check_steppable()?;
        self.engine.step(&mut self.sinks, Source::Torques(tau))
    }

    /// Err when no further step can be taken (stopped, at the duration, finished).
    fn check_steppable(&self) -> Result<(), SimError> {
        if let Some(r) = self.engine.state().stopped {
            return Err(SimError::Stopped {
                t: self.time(),
                reason: r.to_string(),
            });
        }
        if self.finished() {
            return Err(SimError::Config(
                "the simulation has reached its duration; there is no further step".into(),
            ));
        }
        if self.closed.is_some() {
            return Err(SimError::Config(
                "the simulation was finished (its sinks are closed); there is no further step"
                    .into(),
            ));
        }
        Ok(())
    }

    /// Steps to the end. Stops at the first error (as [`Simulation::step`]).
    pub fn run(&mut self) -> Result<(), SimError> {
        while !self.finished() {
            self.step()?;
        }
        Ok(())
    }

    /// Stops the run here (ok = false with `reason`), e.g. on an interrupt.
    pub fn stop(&mut self, reason: &str) {
        self.engine.stop(reason);
    }

    /// The summary so far (the fields and values of summary.json; final once finished).
    pub fn summary(&self) -> Summary {
        match &self.closed {
            Some(s) => s.clone(),
            None => self.engine.summary(&self.scenario, &self.info),
        }
    }

    /// Ends the run: every sink finishes (the MCAP sink closes its file), and the final summary
    /// is returned. Idempotent.
    pub fn finish(&mut self) -> Result<Summary, SimError> {
        if let Some(s) = &self.closed {
            return Ok(s.clone());
        }
        let mut summary = self.engine.summary(&self.scenario, &self.info);
        let stop_event = self.engine.stop_event().cloned();
        let mut first_err = None;
        for sink in self.sinks.iter_mut().flatten() {
            if let Err(e) = sink.finish(&mut summary, stop_event.as_ref()) {
                first_err.get_or_insert(e);
            }
        }
        self.closed = Some(summary.clone());
        match first_err {
            Some(e) => Err(e),
            None => Ok(summary),
        }
    }
}

enum Integ {
    Rk4(Rk4, usize),
    Dp(DormandPrince),
}

impl Integ {
    fn advance<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), SimError> {
        match self {
            Integ::Rk4(r, n) => r.advance(sys, t0, t1, *n, x),
            Integ::Dp(d) => d.advance(sys, t0, t1, x),
        }
    }
    fn evaluations(&self) -> u64 {
        match self {
            Integ::Rk4(r, _) => r.stats.evaluations,
            Integ::Dp(d) => d.stats.evaluations,
        }
    }
}

#[allow(clippy::large_enum_variant)] // one per run, never moved in the loop
enum PlantOde<P, const D: usize> {
    Constrained(ConstrainedPlantOde<P, D>),
    Reduced(ReducedPlantOde<P, D>),
}

/// Buffers of one step, preallocated.
struct StepBuffers {
    /// [`StepView::contacts`].
    contacts: Vec<f64>,
    /// [`StepView::torsion`].
    torsion: Vec<f64>,
    fd: Vec<f64>,
    theta: DVector<f64>,
    fint: Vec<f64>,
    tau_arms: Vec<DVector<f64>>,
    tau: Vec<f64>,
    /// The controller's (or the caller's) joint torques of the step, before faults and limits.
    cmd: Vec<f64>,
    lumped: [f64; 6],
    meas_q: Vec<f64>,
    meas_qd: Vec<f64>,
    meas_pose: Vec<f64>,
    meas_v: [f64; 6],
    ref_pose: [f64; 7],
    /// The plant's state derivative of the final sample (evaluated, not integrated).
    dx: Vec<f64>,
    /// The last step's commanded and applied torques, kept across the final sample.
    last_commanded: Vec<f64>,
    last_applied: Vec<f64>,
    /// The distribution program's report of the step (empty without it).
    qp: Vec<f64>,
    /// Whether `qp` holds this step's report.
    qp_ran: bool,
}

/// The simulation of one object dimension.
struct SimCore<P: SimPose<D>, const D: usize> {
    /// The nominal model, the reference and the built-in controller.
    ctl: ControlCore<P, D>,
    /// The user's joint-level controller, which replaces the built-in one.
    user: Option<Box<dyn JointController>>,
    arm_names: Vec<String>,
    faults: Faults,
    delay: MeasurementDelay,
    disturbance: Disturbance,
    plant: PlantOde<P, D>,
    integ: Integ,
    x: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    pose: Vec<f64>,
    v0: [f64; 6],
    buf: StepBuffers,
    metrics: Metrics,
    events: Vec<Event>,
    events_seen: usize,
    stop_reason: Option<String>,
    saturation_reported: bool,
    /// Slip start/stop events seen per arm ([`Self::contact_events`]).
    slip_events: Vec<usize>,
    /// Every contact is open (a `drop` event was recorded).
    dropped: bool,
    /// When the object was first dropped (the first `drop` event), latched for the run.
    drop_time: Option<f64>,
    /// The built-in controller's joint hold after a drop (with contact grasps and no user
    /// controller).
    hold: Option<JointHold>,
    qp_infeasible_reported: bool,
    /// The run's grasp events (`[[grasp_events]]`) and the released arms' law; none without.
    grasp_events: Option<GraspEvents>,
    k: u64,
    steps: u64,
    dt: f64,
    k_done: u64,
    t_reached: f64,
    divergence_bound: f64,
    wall: Duration,
}

impl<P: SimPose<D>, const D: usize> SimCore<P, D>
where
    P: Send,
{
    fn new(
        s: &ScenarioSpec,
        built: Built,
        user: Option<Box<dyn JointController>>,
    ) -> Result<SimCore<P, D>, SimError> {
        let sim = &s.simulation;
        let dt = sim.control_period;
        let steps = (sim.duration / dt).round() as u64;
        let (mut ctl, start) = ControlCore::<P, D>::new(s, &built)?;
        if user.is_some() {
            ctl.info = ControllerInfo {
                name: "user".into(),
                kind: "user".into(),
                observer: None,
                has_sigma: false,
                gains: serde_json::Value::Null,
            };
        }
        let grasp_events = GraspEvents::new(s, &ctl.nominal, &built.nominal_object)?;
        if grasp_events.is_some() && user.is_some() {
            return Err(SimError::Config(
                "grasp events ([[grasp_events]]) need the scenario's controller: a user's \
                 joint-level controller drives every arm itself"
                    .into(),
            ));
        }
        let disturbance = Disturbance::new(&s.disturbance, D)?;
        let arm_names: Vec<String> = s.arms.iter().map(|a| a.name.clone()).collect();
        let dofs: Vec<usize> = built.nominal_chains.iter().map(|c| c.dof()).collect();
        let efforts: Vec<Vec<Option<f64>>> = built
            .nominal_chains
            .iter()
            .map(|c| c.joint_limits().iter().map(|l| l.effort).collect())
            .collect();
        let faults = Faults::new(&s.faults, &arm_names, &dofs, &efforts, D)?;
        let delay_periods = (s.faults.delay.unwrap_or(0.0) / dt).round();
        if !(0.0..=crate::validate::MAX_DELAY_PERIODS).contains(&delay_periods) {
            return Err(SimError::Config(format!(
                "faults.delay: {delay_periods} control periods, outside 0 to {}",
                crate::validate::MAX_DELAY_PERIODS
            )));
        }
        let shared = crate::setup::shared_assembly(&built, &ctl.nominal);
        let (plant, x) = make_plant::<P, D>(s, &built, shared, &disturbance, &start)?;
        let integ = match sim.integrator {
            IntegratorKind::Rk4 => Integ::Rk4(Rk4::new(x.len()), sim.substeps),
            IntegratorKind::Dopri5 => {
                Integ::Dp(DormandPrince::new(x.len(), sim.rtol, sim.atol, dt))
            }
        };
        let nx = x.len();
        let nq = ctl.nominal.total_dof();
        let nb = ctl.nominal.total_task_dim();
        let contact_count = built.contacts.iter().flatten().count();
        let hold =
            (contact_count > 0 && user.is_none()).then(|| JointHold::new(&built.nominal_chains));
        let delay = MeasurementDelay::new(delay_periods as u64, [nq, nq, P::FLAT, D]);
        let metrics = Metrics {
            acc: Accumulator::new(
                D,
                P::POSITION_DIM,
                sim.settling_tolerance,
                0.9 * sim.duration,
            ),
            has_sigma: ctl.info.has_sigma,
            qp_max_us: 0.0,
            qp_infeasible: 0,
        };
        let qp_len = if ctl.has_qp() {
            crate::distribution::QP_FIELDS.len() + dofs.len() + nq
        } else {
            0
        };
        let mut core = SimCore {
            ctl,
            user,
            arm_names,
            faults,
            delay,
            disturbance,
            plant,
            integ,
            x,
            q: start.q.clone(),
            qd: start.qd.clone(),
            pose: vec![0.0; P::FLAT],
            v0: [0.0; 6],
            buf: StepBuffers {
                fd: vec![0.0; D],
                theta: DVector::zeros(D),
                fint: vec![0.0; nb],
                contacts: vec![0.0; 4 * contact_count],
                torsion: vec![
                    0.0;
                    3 * built
                        .contacts
                        .iter()
                        .flatten()
                        .filter(|c| c.torsional_mu.is_some())
                        .count()
                ],
                tau_arms: dofs.iter().map(|&n| DVector::zeros(n)).collect(),
                tau: vec![0.0; nq],
                cmd: vec![0.0; nq],
                lumped: [0.0; 6],
                meas_q: vec![0.0; nq],
                meas_qd: vec![0.0; nq],
                meas_pose: vec![0.0; P::FLAT],
                meas_v: [0.0; 6],
                ref_pose: [0.0; 7],
                dx: vec![0.0; nx],
                last_commanded: vec![0.0; nq],
                last_applied: vec![0.0; nq],
                qp: vec![0.0; qp_len],
                qp_ran: false,
            },
            metrics,
            events: start.events,
            events_seen: 0,
            stop_reason: None,
            saturation_reported: false,
            slip_events: vec![0; s.arms.len()],
            dropped: false,
            drop_time: None,
            hold,
            qp_infeasible_reported: false,
            grasp_events,
            k: 0,
            steps,
            dt,
            k_done: 0,
            t_reached: 0.0,
            divergence_bound: sim.divergence_bound,
            wall: Duration::ZERO,
        };
        core.read_state(0.0)?;
        Ok(core)
    }

    /// Reads q, q̇, the object pose and velocity at time `t` out of the plant state.
    fn read_state(&mut self, t: f64) -> Result<(), SimError> {
        let (pf, v) = match &mut self.plant {
            PlantOde::Constrained(c) => {
                let (qq, qqd, pf, v) = c.split(&self.x);
                self.q.copy_from_slice(qq);
                self.qd.copy_from_slice(qqd);
                (pf, v)
            }
            PlantOde::Reduced(r) => {
                let (qq, qqd) = r.sync(t, &self.x)?;
                self.q.copy_from_slice(qq);
                self.qd.copy_from_slice(qqd);
                (&self.x[..P::FLAT], &self.x[P::FLAT..])
            }
        };
        self.pose.copy_from_slice(pf);
        self.v0[..D].copy_from_slice(v);
        Ok(())
    }

    fn halt(&mut self, t: f64, kind: Option<EventKind>, message: String) {
        if let Some(kind) = kind {
            self.events.push(Event {
                t,
                kind,
                message: message.clone(),
            });
        }
        self.stop_reason = Some(message);
    }

    /// What the controller measures — the sample of `faults.delay` ago, with encoder noise on
    /// the joints and sensor noise on the object — then the control step through the
    /// [`JointController`] seam (the built-in or the user's controller), or the caller's torques;
    /// the torques land in `buf.cmd`.
    fn control(&mut self, t: f64, src: Source<'_>) -> Result<(), ControlFailure> {
        let b = &mut self.buf;
        let seen = self.delay.sample(
            self.k,
            [&self.q, &self.qd, &self.pose, &self.v0[..D]],
            [
                &mut b.meas_q,
                &mut b.meas_qd,
                &mut b.meas_pose,
                &mut b.meas_v[..D],
            ],
        );
        self.faults
            .add_joint_noise(seen, &mut b.meas_q, &mut b.meas_qd);
        let pose = P::read_flat(&b.meas_pose);
        let mut noisy = [0.0; 6];
        self.faults
            .add_sensor_noise(seen, &mut noisy[..D], &mut b.meas_v[..D]);
        let meas = if noisy[..D].iter().any(|v| *v != 0.0) {
            let p = pose.perturbed(&noisy[..D]);
            p.write_flat(&mut b.meas_pose);
            p
        } else {
            pose
        };
        let StepBuffers {
            meas_q,
            meas_qd,
            meas_pose,
            meas_v,
            cmd,
            ..
        } = b;
        let m = Measurement {
            t,
            q: meas_q,
            qd: meas_qd,
            object_pose: &meas_pose[..P::FLAT],
            object_velocity: &meas_v[..D],
        };
        let holding = self.drop_time.is_some();
        let res = match (src, &mut self.user, &mut self.hold) {
            // After a drop: the joint hold (crate::hold) in place of the object-space law.
            (Source::Controller, None, Some(h)) if holding => {
                self.ctl.observe(t, meas_q, meas_qd, &meas, &meas_v[..D])?;
                h.start(meas_q);
                h.torques(meas_q, meas_qd, cmd).map_err(Into::into)
            }
            (Source::Controller, None, _) => JointController::step(&mut self.ctl, &m, cmd)
                .and_then(|()| match &mut self.grasp_events {
                    // The released arms' own law in place of the distribution's zero torques.
                    Some(g) => g
                        .free_arm_torques(
                            t,
                            &mut self.ctl.nominal,
                            &meas.to_system(),
                            &meas_v[..D],
                            cmd,
                        )
                        .map_err(Into::into),
                    None => Ok(()),
                }),
            (Source::Controller, Some(c), _) => {
                self.ctl.observe(t, meas_q, meas_qd, &meas, &meas_v[..D])?;
                c.step(&m, cmd)
            }
            (Source::Torques(tau), _, _) => {
                self.ctl.observe(t, meas_q, meas_qd, &meas, &meas_v[..D])?;
                cmd.copy_from_slice(tau);
                Ok(())
            }
            (Source::Held, _, _) => self
                .ctl
                .observe(t, meas_q, meas_qd, &meas, &meas_v[..D])
                .map_err(Into::into),
        };
        res.map_err(|e| match e.downcast::<ControlFailure>() {
            Ok(f) => *f,
            Err(e) => ControlFailure {
                event: Some(EventKind::Controller),
                message: e.to_string(),
            },
        })?;
        if self.user.is_some() {
            if let Some(i) = cmd.iter().position(|v| !v.is_finite()) {
                return Err(ControlFailure {
                    event: Some(EventKind::Controller),
                    message: format!(
                        "the user controller's torque {i} is not finite ({}) at t = {t} s",
                        cmd[i]
                    ),
                });
            }
        }
        Ok(())
    }

    /// The distribution program's report of the step into `buf.qp`; an infeasible step (the
    /// nearest split, not the wrench u) raises a `qp_infeasible` event, the first time only
    /// (`qp_infeasible_steps` counts them all).
    fn qp_report(&mut self, t: f64) {
        self.buf.qp_ran = false;
        let Some(qp) = self.ctl.qp() else {
            return;
        };
        crate::distribution::write_qp_signals(qp, &mut self.buf.qp);
        self.buf.qp_ran = true;
        let r = qp.report();
        if r.infeasible && !self.qp_infeasible_reported {
            self.qp_infeasible_reported = true;
            let what = if r.fallback_pseudo_inverse {
                "the bounds alone admit no split: the pseudo-inverse's split was used"
            } else {
                "the cones and torque bounds do not admit the controller's wrench: the nearest split was used"
            };
            self.events.push(Event {
                t,
                kind: EventKind::QpInfeasible,
                message: format!(
                    "wrench distribution: {what} (wrench error {:.3e}; first occurrence, see qp_infeasible_steps)",
                    r.slack
                ),
            });
        }
    }

    /// Grasp slips due at `t`: the plant's grasp frame moves and the state is projected onto it
    /// (an event per slip). Returns whether one did.
    fn apply_slips(&mut self, t: f64) -> Result<bool, SimError> {
        let PlantOde::Constrained(c) = &mut self.plant else {
            return Ok(false);
        };
        let mut slipped = false;
        for (arm, offset) in self.faults.due_slips(t) {
            let jump = c.slip_grasp(t, arm, &offset, &mut self.x)?;
            self.events.push(Event {
                t,
                kind: EventKind::Fault,
                message: format!(
                    "grasp of arm `{}` slipped by [{:.3e}, {:.3e}, {:.3e}] m (object frame); \
                     the arm moved {jump:.3e} m onto it",
                    self.arm_names[arm], offset.x, offset.y, offset.z
                ),
            });
            slipped = true;
        }
        Ok(slipped)
    }

    /// Grasp events due at `t` ([`crate::grasp_events`]): the holding set and grasp frames of
    /// the nominal model and the plant re-form, an event each; after a grasp the state is
    /// projected onto the grasps. Returns whether the state changed.
    fn apply_grasp_events(&mut self, t: f64) -> Result<bool, SimError> {
        let (Some(g), PlantOde::Constrained(c)) = (&mut self.grasp_events, &mut self.plant) else {
            return Ok(false);
        };
        let mut changed = false;
        while let Some(k) = g.next_due(t, self.dt) {
            let pose = P::read_flat(&self.pose).to_system();
            let (kind, message) =
                g.apply(k, t, &mut self.ctl.nominal, c.plant_mut(), &self.q, &pose)?;
            if kind == EventKind::Grasp {
                c.project_state(t, &mut self.x)?;
                changed = true;
            }
            self.events.push(Event { t, kind, message });
        }
        Ok(changed)
    }

    /// Faults and limits on the commanded torques → `buf.tau`; returns whether a limit clipped.
    fn apply_faults(&mut self, t: f64) -> bool {
        let asm = self.ctl.nominal.assembly();
        for (i, slot) in asm.arms.iter().enumerate() {
            self.buf.tau_arms[i]
                .copy_from_slice(&self.buf.cmd[slot.joint_offset..slot.joint_offset + slot.dof]);
        }
        let rep = self.faults.apply_torques(t, &mut self.buf.tau_arms);
        if let Some((a, j)) = rep.activated {
            self.events.push(Event {
                t,
                kind: EventKind::Fault,
                message: format!(
                    "actuator fault on arm `{}` joint {j} active",
                    self.arm_names[a]
                ),
            });
        }
        if rep.saturated > 0 && !self.saturation_reported {
            self.saturation_reported = true;
            self.events.push(Event {
                t,
                kind: EventKind::Saturation,
                message: format!(
                    "{} joint torque(s) clipped (first occurrence)",
                    rep.saturated
                ),
            });
        }
        for (i, slot) in self.ctl.nominal.assembly().arms.iter().enumerate() {
            self.buf.tau[slot.joint_offset..slot.joint_offset + slot.dof]
                .copy_from_slice(self.buf.tau_arms[i].as_slice());
        }
        rep.saturated > 0
    }

    /// A `joint_limit` event for each joint that reached its URDF limit (a stop of the
    /// constrained plant, `simulation.joint_limits`) for the first time in the period.
    fn joint_stop_events(&mut self) {
        let PlantOde::Constrained(c) = &mut self.plant else {
            return;
        };
        if !c.has_reached() {
            return;
        }
        let asm = self.ctl.nominal.assembly();
        let limits = c.joint_limits().to_vec();
        for (j, side, t) in c.take_reached() {
            let Some(i) = asm
                .arms
                .iter()
                .position(|a| (a.joint_offset..a.joint_offset + a.dof).contains(&j))
            else {
                continue;
            };
            let a = &asm.arms[i];
            let (lo, hi) = limits[j];
            let (which, v) = if side > 0 {
                ("upper", hi)
            } else {
                ("lower", lo)
            };
            self.events.push(Event {
                t,
                kind: EventKind::JointLimit,
                message: format!(
                    "arm `{}` joint `{}` reached its URDF {which} limit {:.4} (a hard stop of the plant; first occurrence)",
                    self.arm_names[i],
                    a.chain.joint_names()[j - a.joint_offset],
                    v.unwrap_or(f64::NAN)
                ),
            });
        }
    }

    /// Events for the contacts' mode changes of the period: `slip_start`, `slip_stop`,
    /// `contact_open`, `contact_close`, and `drop` when every contact is open. Slip starts and
    /// stops are listed for their first [`CONTACT_SLIP_EVENTS`] occurrences per arm (a contact at
    /// the cone's edge can change every step); `slip_time` and `max_slip_distance` count them all.
    fn contact_events(&mut self) {
        let PlantOde::Constrained(c) = &mut self.plant else {
            return;
        };
        let Some(changes) = c.take_contact_changes() else {
            return;
        };
        use coop_system::ContactMode as M;
        let mut last_t = 0.0;
        for (i, from, to, t) in changes {
            last_t = t;
            let arm = &self.arm_names[i];
            let (kind, message) = match (from, to) {
                (_, M::Open) => (
                    EventKind::ContactOpen,
                    format!("arm `{arm}`'s contact opened (its normal force would pull)"),
                ),
                (M::Open, _) => (
                    EventKind::ContactClose,
                    format!("arm `{arm}`'s contact closed ({})", to.name()),
                ),
                (_, M::Slip) => (
                    EventKind::SlipStart,
                    format!(
                        "arm `{arm}`'s contact started to slip (its force left the friction cone)"
                    ),
                ),
                _ => (
                    EventKind::SlipStop,
                    format!("arm `{arm}`'s contact stopped slipping"),
                ),
            };
            if matches!(kind, EventKind::SlipStart | EventKind::SlipStop) {
                let n = &mut self.slip_events[i];
                *n += 1;
                if *n > CONTACT_SLIP_EVENTS {
                    continue;
                }
            }
            self.events.push(Event { t, kind, message });
        }
        if let Some(st) = c.contact_stats() {
            let all_open = st.modes.iter().all(|&m| m == M::Open);
            if all_open && !self.dropped {
                self.dropped = true;
                self.drop_time.get_or_insert(last_t);
                self.events.push(Event {
                    t: last_t,
                    kind: EventKind::Drop,
                    message: "every contact is open: the object falls".into(),
                });
            } else if !all_open {
                self.dropped = false;
            }
        }
    }

    /// The contacts' part of the summary (none without contact grasps).
    fn contact_summary(&self) -> Option<crate::metrics::ContactSummary> {
        let PlantOde::Constrained(c) = &self.plant else {
            return None;
        };
        let st = c.contact_stats()?;
        let p = c.plant();
        Some(crate::metrics::ContactSummary {
            max_slip_distance: st
                .arms
                .iter()
                .map(|&i| p.contact_status(i).map_or(0.0, |s| s.slip_distance))
                .collect(),
            slip_time: st.slip_time,
            min_friction_margin: st
                .min_friction_margin
                .is_finite()
                .then_some(st.min_friction_margin),
            contact_lost: st.contact_lost,
        })
    }

    /// The plant over one period with the held torques; returns the integration result and the
    /// pre-projection drift.
    fn advance(&mut self, t: f64) -> (Result<(), SimError>, f64) {
        match &mut self.plant {
            PlantOde::Constrained(c) => {
                c.tau.copy_from_slice(&self.buf.tau);
                c.record_next();
                let res = self.integ.advance(c, t, t + self.dt, &mut self.x);
                (res, c.take_drift())
            }
            PlantOde::Reduced(r) => {
                r.tau.copy_from_slice(&self.buf.tau);
                r.record_next();
                (self.integ.advance(r, t, t + self.dt, &mut self.x), 0.0)
            }
        }
    }

    /// Θ_lumped and the internal part of the plant's grasp forces at the sample; returns the norm
    /// of the latter.
    fn plant_side_terms(&mut self) -> Result<f64, SimError> {
        let sample = match &self.plant {
            PlantOde::Constrained(c) => &c.sample,
            PlantOde::Reduced(r) => &r.sample,
        };
        // Θ_lumped = v̇0 (true) − (Ω⁻¹ u + Υ), and the internal part of the plant's grasp forces,
        // against the nominal model at the sample.
        let nominal = &self.ctl.nominal;
        nominal
            .lumped_disturbance(
                &sample.vd0[..D],
                self.ctl.u.as_slice(),
                &mut self.buf.lumped[..D],
            )
            .map_err(sys_err("lumped disturbance"))?;
        nominal
            .internal_part(&sample.grasp_forces, &mut self.buf.fint)
            .map_err(sys_err("internal forces"))
    }

    /// One control period: control, faults, plant, the sinks, the divergence checks. A stop is
    /// recorded in `stop_reason` (Ok); Err is a failure of the machinery (a sink, the model).
    fn step_inner(&mut self, sinks: &mut Sinks, src: Source<'_>) -> Result<(), SimError> {
        let k = self.k;
        let t = k as f64 * self.dt;
        if self.apply_slips(t)? | self.apply_grasp_events(t)? {
            self.read_state(t)?;
        }
        let Some(saturated) = self.act(t, src)? else {
            return Ok(());
        };
        let (res, drift) = self.advance(t);
        self.joint_stop_events();
        self.contact_events();
        let internal_force_norm = self.plant_side_terms()?;
        let ek = self.error_kinematics();
        self.record(sinks, t, saturated, drift, internal_force_norm, &ek, false)?;
        self.k_done = k + 1;
        self.t_reached = t;
        self.k = k + 1;
        self.check_divergence(t, res, ek.e.norm())
    }

    /// The controller at the sample `t`, the true Θ there, faults and limits on its torques.
    /// Returns whether a limit clipped, or None when the controller failed (the run halted).
    fn act(&mut self, t: f64, src: Source<'_>) -> Result<Option<bool>, SimError> {
        if let Err(f) = self.control(t, src) {
            self.halt(t, f.event, f.message);
            return Ok(None);
        }
        self.qp_report(t);
        // True Θ = −Ω⁻¹ F_d at the sample (nominal Ω, the one the observer works with).
        self.disturbance.eval(t, &mut self.buf.fd);
        self.ctl
            .nominal
            .disturbance_term(&self.buf.fd, &mut self.buf.theta)
            .map_err(sys_err("disturbance term"))?;
        Ok(Some(self.apply_faults(t)))
    }

    /// The tracking error of the true state against the controller's reference.
    fn error_kinematics(&self) -> coop_control::ErrorKinematics<D> {
        let true_pose = P::read_flat(&self.pose);
        let v0 = svec::<D>(&self.v0);
        true_pose.error_kinematics(&v0, &self.ctl.reference)
    }

    /// The final sample at T = steps · dt, after the last step ([`Sink::record_final`]): the
    /// controller acts on the state reached, the plant's grasp forces are evaluated for those
    /// torques (one derivative, no integration), and the sinks see it. The accessors keep the
    /// last step's torques.
    fn final_sample(&mut self, sinks: &mut Sinks, src: Source<'_>) -> Result<(), SimError> {
        let t = self.k as f64 * self.dt;
        self.buf.last_commanded.copy_from_slice(&self.buf.cmd);
        self.buf.last_applied.copy_from_slice(&self.buf.tau);
        let Some(saturated) = self.act(t, src)? else {
            return Ok(());
        };
        let b = &mut self.buf;
        match &mut self.plant {
            PlantOde::Constrained(c) => {
                c.tau.copy_from_slice(&b.tau);
                c.record_next();
                c.derivative(t, &self.x, &mut b.dx)?;
            }
            PlantOde::Reduced(r) => {
                r.tau.copy_from_slice(&b.tau);
                r.record_next();
                r.derivative(t, &self.x, &mut b.dx)?;
            }
        }
        let internal_force_norm = self.plant_side_terms()?;
        let ek = self.error_kinematics();
        self.record(sinks, t, saturated, 0.0, internal_force_norm, &ek, true)?;
        self.buf.cmd.copy_from_slice(&self.buf.last_commanded);
        self.buf.tau.copy_from_slice(&self.buf.last_applied);
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn record(
        &mut self,
        sinks: &mut Sinks,
        t: f64,
        saturated: bool,
        drift: f64,
        internal_force_norm: f64,
        ek: &coop_control::ErrorKinematics<D>,
        final_sample: bool,
    ) -> Result<(), SimError> {
        let k = self.k;
        if sinks.iter().flatten().any(|s| s.wants_link_poses(k)) {
            self.ctl
                .nominal
                .update_body_poses()
                .map_err(sys_err("link poses for the sinks"))?;
        }
        let sample = match &self.plant {
            PlantOde::Constrained(c) => &c.sample,
            PlantOde::Reduced(r) => &r.sample,
        };
        if let PlantOde::Constrained(c) = &self.plant {
            contact_samples(c, &mut self.buf.contacts, &mut self.buf.torsion);
        }
        let r = &self.ctl.reference;
        r.pose.write_flat(&mut self.buf.ref_pose);
        let sig = &self.ctl.signals;
        let theta_hat = self.ctl.theta_hat();
        let view = StepView {
            k,
            t,
            dt: self.dt,
            pose: &self.pose,
            pose_isometry: P::read_flat(&self.pose).to_system().to_isometry(),
            velocity: &self.v0[..D],
            reference_pose: &self.buf.ref_pose[..P::FLAT],
            reference_velocity: r.velocity.as_slice(),
            reference_acceleration: r.acceleration.as_slice(),
            error: ek.e.as_slice(),
            error_rate: ek.e_dot.as_slice(),
            u: self.ctl.u.as_slice(),
            u0: sig.u0.as_slice(),
            us: sig.us.as_slice(),
            ud: sig.ud.as_slice(),
            sigma: sig.sigma.as_slice(),
            theta_hat: theta_hat.map(|v| v.as_slice()),
            theta: self.buf.theta.as_slice(),
            theta_lumped: &self.buf.lumped[..D],
            q: &self.q,
            qd: &self.qd,
            commanded_torques: &self.buf.cmd,
            torques: &self.buf.tau,
            saturated,
            grasp_forces: &sample.grasp_forces,
            internal_forces: &self.buf.fint,
            internal_force_norm,
            constraint_violation: sample.constraint_violation.max(drift),
            velocity_violation: sample.velocity_violation,
            contacts: &self.buf.contacts,
            torsion: &self.buf.torsion,
            events: &self.events[self.events_seen..],
            controller_signals: match &self.user {
                Some(u) => u.signals(),
                None => JointController::signals(&self.ctl),
            },
            qp: self.buf.qp_ran.then_some(&self.buf.qp[..]),
            system: &self.ctl.nominal,
        };
        if final_sample {
            for s in sinks.iter_mut().flatten() {
                s.record_final(&view)?;
            }
        } else {
            self.metrics.record(&view);
            for s in sinks.iter_mut().flatten() {
                s.record(&view)?;
            }
        }
        self.events_seen = self.events.len();
        Ok(())
    }

    /// What a plant failure after a drop without velocity limits likely is (appended to its
    /// message), else nothing.
    fn drop_hint(&self) -> &'static str {
        match &self.plant {
            PlantOde::Constrained(c)
                if self.dropped && self.hold.is_none() && !c.plant().velocity_limits() =>
            {
                " (the object was dropped, so the controller drives unloaded arms: \
                 simulation.velocity_limits = true bounds their speeds)"
            }
            _ => "",
        }
    }

    /// Step 7: the integration result, a non-finite state, the divergence bound; then the state
    /// at the next sample.
    fn check_divergence(
        &mut self,
        t: f64,
        res: Result<(), SimError>,
        enorm: f64,
    ) -> Result<(), SimError> {
        if let Err(e) = res {
            let msg = format!("{e}{}", self.drop_hint());
            self.halt(t, Some(EventKind::Divergence), msg);
            return Ok(());
        }
        self.t_reached = t + self.dt;
        if let Some(i) = self.x.iter().position(|v| !v.is_finite()) {
            let msg = format!(
                "plant state entry {i} is not finite after t = {:.6} s{}",
                t + self.dt,
                self.drop_hint()
            );
            self.halt(t + self.dt, Some(EventKind::Divergence), msg);
            return Ok(());
        }
        // After a drop nothing tracks the falling object: its error is no divergence.
        let tracked = self.drop_time.is_none() || self.hold.is_none();
        if enorm.is_nan() || (tracked && enorm > self.divergence_bound) {
            let msg = format!(
                "tracking error norm {enorm:.3e} exceeds the divergence bound {}",
                self.divergence_bound
            );
            self.halt(t, Some(EventKind::Divergence), msg);
            return Ok(());
        }
        // The state at the next sample (after the last step: the final state, at T).
        self.read_state(self.k as f64 * self.dt)
    }
}

/// The contact grasps' numbers of [`StepView::contacts`] and the soft fingers' of
/// [`StepView::torsion`] from the plant's contact status.
fn contact_samples<P: SimPose<D>, const D: usize>(
    c: &ConstrainedPlantOde<P, D>,
    contacts: &mut [f64],
    torsion: &mut [f64],
) {
    let Some(st) = c.contact_stats() else {
        return;
    };
    let code = |m: coop_system::ContactMode| match m {
        coop_system::ContactMode::Stick => 0.0,
        coop_system::ContactMode::Slip => 1.0,
        coop_system::ContactMode::Open => 2.0,
    };
    let mut soft = 0;
    for (k, &i) in st.arms.iter().enumerate() {
        if let Some(cs) = c.plant().contact_status(i) {
            contacts[4 * k..4 * k + 4].copy_from_slice(&[
                cs.normal_force,
                cs.tangential_force,
                cs.slip_speed,
                code(cs.mode),
            ]);
            if let Some(tr) = &cs.torsion {
                torsion[3 * soft..3 * soft + 3].copy_from_slice(&[
                    tr.torque,
                    tr.spin_rate,
                    code(tr.mode),
                ]);
                soft += 1;
            }
        }
    }
}

/// Slip start/stop events listed per arm in a summary (further ones are counted in `slip_time`).
pub const CONTACT_SLIP_EVENTS: usize = 10;

/// The plant of a run: on `shared`, the nominal model's assembly, when
/// [`crate::setup::shared_assembly`] found the plant's model to be the nominal one, else on its own
/// (the true chains and object).
fn make_plant<P: SimPose<D>, const D: usize>(
    s: &ScenarioSpec,
    built: &Built,
    shared: Option<Arc<Assembly>>,
    disturbance: &Disturbance,
    start: &crate::setup::StartState<P>,
) -> Result<(PlantOde<P, D>, Vec<f64>), SimError> {
    let sim = &s.simulation;
    match sim.plant {
        PlantKind::Constrained => {
            let options = PlantOptions {
                gravity: built.gravity,
                baumgarte_velocity_gain: sim.baumgarte[0],
                baumgarte_position_gain: sim.baumgarte[1],
            };
            let p = match shared {
                Some(asm) => ConstrainedPlant::from_assembly(asm, &built.contacts, options),
                None => ConstrainedPlant::with_contacts(
                    built.true_chains.clone(),
                    built.true_object.clone(),
                    built.grasps.clone(),
                    &built.contacts,
                    options,
                ),
            }
            .map_err(sys_err("constrained plant"))?;
            let mut p = p;
            p.set_joint_stops(sim.joint_stops());
            p.set_velocity_limits(sim.joint_speed_limits());
            let c = ConstrainedPlantOde::new(p, disturbance.clone(), sim.projection);
            let mut x = vec![0.0; c.state_len()];
            c.init_state(&start.q, &start.qd, &start.pose, &start.velocity, &mut x);
            Ok((PlantOde::Constrained(c), x))
        }
        PlantKind::Reduced => {
            let options = SystemOptions {
                gravity: built.gravity,
                singular_value_bound: 0.0,
                psi_matrix: false,
                ..SystemOptions::default()
            };
            let sys = match shared {
                Some(asm) => CooperativeSystem::from_assembly(asm, options),
                None => CooperativeSystem::new(
                    built.true_chains.clone(),
                    built.true_object.clone(),
                    built.grasps.clone(),
                    options,
                ),
            }
            .map_err(sys_err("reduced plant"))?;
            let r = ReducedPlantOde::new(sys, disturbance.clone(), &start.q);
            let mut x = vec![0.0; r.state_len()];
            r.init_state(&start.pose, &start.velocity, &mut x);
            Ok((PlantOde::Reduced(r), x))
        }
    }
}

impl<P: SimPose<D> + Send, const D: usize> StepEngine for SimCore<P, D> {
    fn save(&self, scenario: &str, fingerprint: &str) -> Result<SimState, SimError> {
        SimCore::save(self, scenario, fingerprint)
    }

    fn load(&mut self, state: &SimState) -> Result<(), SimError> {
        SimCore::load(self, state)
    }

    fn signal_names(&self) -> Vec<String> {
        match &self.user {
            Some(u) => u.signal_names(),
            None => JointController::signal_names(&self.ctl),
        }
    }

    fn qp_report(&self) -> Option<&coop_system::QpStepReport> {
        self.ctl.qp().map(|q| q.report())
    }

    fn set_plant_solver(&mut self, solver: PlantSolver) -> bool {
        match &mut self.plant {
            PlantOde::Constrained(c) => {
                c.set_solver(solver);
                true
            }
            PlantOde::Reduced(_) => false,
        }
    }

    fn step(&mut self, sinks: &mut Sinks, src: Source<'_>) -> Result<(), SimError> {
        let started = Instant::now();
        let mut r = self.step_inner(sinks, src);
        if r.is_ok() && self.stop_reason.is_none() && self.k == self.steps {
            let final_src = match src {
                Source::Controller => Source::Controller,
                Source::Torques(_) | Source::Held => Source::Held,
            };
            r = self.final_sample(sinks, final_src);
        }
        self.wall += started.elapsed();
        r?;
        match &self.stop_reason {
            Some(reason) => Err(SimError::Stopped {
                t: self.t_reached,
                reason: reason.clone(),
            }),
            None => Ok(()),
        }
    }

    fn stop(&mut self, reason: &str) {
        if self.stop_reason.is_none() {
            let t = self.k as f64 * self.dt;
            self.halt(t, Some(EventKind::Stopped), reason.to_string());
        }
    }

    fn state(&self) -> EngineState<'_> {
        EngineState {
            k: self.k,
            steps: self.steps,
            dt: self.dt,
            stopped: self.stop_reason.as_deref(),
            q: &self.q,
            qd: &self.qd,
            pose: &self.pose,
            velocity: &self.v0[..D],
            commanded: &self.buf.cmd,
            applied: &self.buf.tau,
            system: &self.ctl.nominal,
            has_observer: self.ctl.info.observer.is_some(),
        }
    }

    fn stop_event(&self) -> Option<&Event> {
        self.stop_reason.as_ref().and(self.events.last())
    }

    fn summary(&self, s: &ScenarioSpec, built: &BuiltInfo) -> Summary {
        let sim = &s.simulation;
        let info = &self.ctl.info;
        let mut summary = Summary::blank();
        self.metrics
            .acc
            .finish(&mut summary, info.observer.is_some(), info.has_sigma);
        summary.contact = self.contact_summary();
        if let PlantOde::Constrained(c) = &self.plant {
            summary.joint_limit_time = Some(c.stop_time()).filter(|&t| t > 0.0);
        }
        summary.scenario = s.name.clone();
        summary.scenario_file = s.path.display().to_string();
        summary.controller = info.name.clone();
        summary.controller_kind = info.kind.clone();
        summary.gains = info.gains.clone();
        summary.plant = match sim.plant {
            PlantKind::Constrained => "constrained".into(),
            PlantKind::Reduced => "reduced".into(),
        };
        summary.integrator = match sim.integrator {
            IntegratorKind::Rk4 => "rk4".into(),
            IntegratorKind::Dopri5 => "dopri5".into(),
        };
        summary.substeps = sim.substeps;
        summary.object_model = match built.object_model {
            ObjectModel::Physical => "physical".into(),
            ObjectModel::Paper => "paper".into(),
        };
        // The object-space axes, named as the log's channels name them (coop-log
        // `ObjectSpace::axis_names`; coop-runs' tests check the two agree).
        let axes: &[&str] = if D == 3 {
            &["x", "y", "theta"]
        } else {
            &["x", "y", "z", "rx", "ry", "rz"]
        };
        summary.axes = axes.iter().map(|a| a.to_string()).collect();
        summary.duration_s = self.t_reached;
        summary.requested_duration_s = sim.duration;
        summary.control_period_s = self.dt;
        summary.control_steps = self.k_done;
        let wall_s = self.wall.as_secs_f64();
        summary.wall_time_s = wall_s;
        summary.realtime_factor = if wall_s > 0.0 {
            self.t_reached / wall_s
        } else {
            0.0
        };
        summary.plant_evaluations = self.integ.evaluations();
        summary.observer = info.observer.map(str::to_string);
        summary.events = self.events.clone();
        if self.ctl.has_qp() {
            summary.max_qp_solve_us = Some(self.metrics.qp_max_us);
            summary.qp_infeasible_steps = Some(self.metrics.qp_infeasible);
        }
        let dropped = self.drop_time.map(|td| {
            format!(
                "the object was dropped at t = {td:.3} s (every contact open){}",
                match self.hold.as_ref().is_some_and(JointHold::active) {
                    true => "; the arms held their pose from then on",
                    false => "",
                }
            )
        });
        summary.ok = self.stop_reason.is_none() && dropped.is_none();
        summary.reason = match (dropped, &self.stop_reason) {
            (Some(d), Some(r)) => Some(format!("{d}; then {r}")),
            (d, r) => d.or_else(|| r.clone()),
        };
        summary.judge(
            sim.constraint_tolerance,
            self.metrics.acc.non_finite_samples,
        );
        summary
    }
}
