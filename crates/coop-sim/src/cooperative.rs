//! The controller-only path: coop's nominal model, controller and wrench distribution, fed measured
//! joint states, returning joint torques — for a real robot's loop or another simulator
//! (docs/library.md).
//!
//! `ControlCore` is the one implementation of "object state in, joint torques out" (docs/paper.md
//! "order of one control step": nominal model at the sample → controller → distribution);
//! [`crate::Simulation`] calls it with the plant's object state, [`CooperativeController`] with
//! the object state it estimates from the arms' forward kinematics (or one measured by the user).

use coop_control::{
    Controller, DisturbanceObserver, ObjectState, ObserverState, ReferenceSample, Signals,
    Trajectory,
};
use coop_dynamics::{jacobian, Workspace};
use coop_linalg::check_vector;
use coop_system::{grasp_error, CooperativeSystem, ObjectSpace, QpDistributor, SystemError};
use nalgebra::{DMatrix, DVector, Isometry3, SMatrix, SVector, Vector3};

use crate::controllers::{build_controller, ControllerInfo};
use crate::joint::{JointController, Measurement};
use crate::metrics::EventKind;
use crate::pose::{svec, SimPose};
use crate::scenario::ScenarioSpec;
use crate::setup::{build, nominal_system, start_state, Built, StartState};
use crate::SimError;

/// Why a control step produced no torques. `event` names the summary event kind the simulation
/// records (`singularity`, `divergence`, `controller`), None for a stop without an event.
#[derive(Debug, Clone)]
pub(crate) struct ControlFailure {
    pub event: Option<EventKind>,
    pub message: String,
}

impl std::fmt::Display for ControlFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ControlFailure {}

/// The controllers' view of the nominal coupled model at its last update,
/// `Ω v̇0 + Ψ v0 + Γ = u − F_d` (docs/paper.md eq. 16), as coop-control's fixed-size
/// [`coop_control::CoupledModel`]; `D` must be the object dimension (3 planar, 6 spatial). Here,
/// not in coop-system, so that the model crate does not depend on the controllers.
fn control_model<const D: usize>(
    sys: &CooperativeSystem,
) -> Result<coop_control::CoupledModel<D>, SystemError> {
    let md = sys.model();
    if md.dim != D {
        return Err(SystemError::CountMismatch {
            what: "object dimension of the control model",
            got: D,
            expected: md.dim,
        });
    }
    Ok(coop_control::CoupledModel {
        omega: coop_linalg::fixed::load::<D, D>(md.omega.as_slice()),
        psi_v0: coop_linalg::fixed::load::<D, 1>(md.psi_v0.as_slice()),
        gamma: coop_linalg::fixed::load::<D, 1>(md.gamma.as_slice()),
    })
}

impl From<ControlFailure> for SimError {
    fn from(f: ControlFailure) -> SimError {
        SimError::Control(f.message)
    }
}

/// The nominal model, the controller with its state, the reference and the distribution, for
/// one object dimension. Allocation-free per step.
pub(crate) struct ControlCore<P: SimPose<D>, const D: usize> {
    pub nominal: CooperativeSystem,
    pub controller: Box<dyn Controller<P, D> + Send>,
    pub info: ControllerInfo,
    pub traj: Box<dyn Trajectory<P, D> + Send>,
    pub dt: f64,
    arm_names: Vec<String>,
    /// The reference of the last step.
    pub reference: ReferenceSample<P, D>,
    /// The control wrench u of the last step.
    pub u: SVector<f64, D>,
    /// The controller's internal signals of the last step.
    pub signals: Signals<D>,
    /// Joint torques of the last step (flat, arm order), before faults and limits.
    pub tau: Vec<f64>,
    /// The distribution program (`[distribution] kind = "qp"`), None for the pseudo-inverse.
    qp: Option<QpDistributor>,
    /// Whether the program ran in the last step (not in one whose torques came from elsewhere).
    qp_ran: bool,
    /// The distribution's own disturbance observer (`distribution.observer`), None: the
    /// controller's estimate feeds the distribution.
    dist_observer: Option<ObserverState<D>>,
}

impl<P: SimPose<D>, const D: usize> ControlCore<P, D> {
    /// Builds the nominal system and the controller; returns the start state too (which also
    /// installs the posture tasks on the nominal system).
    pub fn new(
        s: &ScenarioSpec,
        built: &Built,
    ) -> Result<(ControlCore<P, D>, StartState<P>), SimError> {
        let traj = P::trajectory(&s.reference)?;
        let (controller, info) = build_controller::<P, D>(s.controller_entry())?;
        let mut nominal = nominal_system(s, built)?;
        let start = start_state::<P, D>(s, &mut nominal, traj.as_ref())?;
        let reference = traj
            .sample(0.0)
            .map_err(|e| SimError::Control(format!("reference: {e}")))?;
        let nq = nominal.total_dof();
        let qp = crate::setup::qp_distributor(s, &nominal, &built.nominal_object)?;
        let dist_observer = match &s.distribution.observer {
            Some(c) => Some(
                ObserverState::from_config(c)
                    .map_err(|e| SimError::Config(format!("distribution.observer: {e}")))?,
            ),
            None => None,
        };
        let core = ControlCore {
            nominal,
            controller,
            info,
            traj,
            dt: s.simulation.control_period,
            arm_names: s.arms.iter().map(|a| a.name.clone()).collect(),
            reference,
            u: SVector::zeros(),
            signals: Signals::default(),
            tau: vec![0.0; nq],
            qp,
            qp_ran: false,
            dist_observer,
        };
        Ok((core, start))
    }

    /// The nominal model at the sample (`q`, `qd`, the object state) and the reference at `t`,
    /// without the controller: what the simulation's metrics need of a step whose torques come
    /// from elsewhere (a user's joint-level controller, [`crate::Simulation::step_with_torques`]).
    /// The wrench u and the signals stay zero.
    pub fn observe(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        pose: &P,
        velocity: &[f64],
    ) -> Result<(), ControlFailure> {
        self.model_at(q, qd, pose, velocity)?;
        self.reference = self.traj.sample(t).map_err(|e| ControlFailure {
            event: None,
            message: format!("reference: {e}"),
        })?;
        self.u = SVector::zeros();
        self.signals = Signals::default();
        self.qp_ran = false;
        Ok(())
    }

    /// The distribution program, when the last step ran it (`kind = "qp"`).
    pub fn qp(&self) -> Option<&QpDistributor> {
        self.qp.as_ref().filter(|_| self.qp_ran)
    }

    /// Whether the distribution is the conic program (`kind = "qp"`).
    pub fn has_qp(&self) -> bool {
        self.qp.is_some()
    }

    /// The nominal model at the sample; a singular arm or a failed evaluation is the failure.
    fn model_at(
        &mut self,
        q: &[f64],
        qd: &[f64],
        pose: &P,
        velocity: &[f64],
    ) -> Result<(), ControlFailure> {
        if let Err(e) = self.nominal.update(q, qd, &pose.to_system(), velocity) {
            let (kind, message) = match &e {
                SystemError::SingularArm {
                    arm,
                    sigma_min,
                    bound,
                } => (
                    EventKind::Singularity,
                    format!(
                        "arm `{}` singular: smallest singular value {sigma_min:.3e} < {bound:.1e}",
                        self.arm_names[*arm]
                    ),
                ),
                other => (
                    EventKind::Divergence,
                    format!("model evaluation failed: {other}"),
                ),
            };
            return Err(ControlFailure {
                event: Some(kind),
                message,
            });
        }
        Ok(())
    }

    /// One control step at time `t` from joint states `q`, `qd` (flat) and the object state
    /// (`pose`, `velocity`, d numbers): nominal model at the sample, reference, controller (its
    /// state advances by the control period), wrench distribution; the torques land in `self.tau`.
    pub fn step(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        pose: &P,
        velocity: &[f64],
    ) -> Result<(), ControlFailure> {
        self.model_at(q, qd, pose, velocity)?;
        let cm = control_model::<D>(&self.nominal).map_err(|e| ControlFailure {
            event: Some(EventKind::Divergence),
            message: format!("model evaluation failed: {e}"),
        })?;
        self.reference = self.traj.sample(t).map_err(|e| ControlFailure {
            event: None,
            message: format!("reference: {e}"),
        })?;
        let state = ObjectState {
            pose: *pose,
            velocity: svec::<D>(velocity),
        };
        self.u = self
            .controller
            .step(t, self.dt, &state, &self.reference, &cm)
            .map_err(|e| ControlFailure {
                event: Some(EventKind::Controller),
                message: format!("controller `{}` failed: {e}", self.info.name),
            })?;
        self.signals = *self.controller.signals();
        let theta_hat = match &mut self.dist_observer {
            // The distribution's own observer: Θ̂ at the sample, then its state advances over
            // the period under this step's u (eq. 17's v̇0 = Ω⁻¹ u + Υ + Θ).
            Some(obs) => {
                let fail = |e: coop_control::ControlError| ControlFailure {
                    event: Some(EventKind::Controller),
                    message: format!("distribution observer failed: {e}"),
                };
                let pm = cm.prepare().map_err(fail)?;
                Some(
                    obs.observe(self.dt, &state.velocity, &pm, &self.u)
                        .map_err(fail)?,
                )
            }
            None => self.info.observer.map(|_| self.signals.theta_hat),
        };
        let theta = theta_hat.as_ref().map(|v| v.as_slice());
        self.qp_ran = false;
        let res = match &mut self.qp {
            Some(qp) => self.nominal.distribute_qp(self.u.as_slice(), theta, qp),
            None => self.nominal.distribute(self.u.as_slice(), theta),
        };
        res.map_err(|e| ControlFailure {
            event: None,
            message: format!("wrench distribution failed: {e}"),
        })?;
        self.qp_ran = self.qp.is_some();
        self.tau
            .copy_from_slice(self.nominal.distribution().joint_torques.as_slice());
        Ok(())
    }

    /// Resets the controller and the distribution's observer.
    pub fn reset_state(&mut self) {
        self.controller.reset();
        if let Some(o) = &mut self.dist_observer {
            o.reset();
        }
    }

    /// Appends the distribution observer's state (nothing without one).
    pub fn save_distribution_state(&self, out: &mut Vec<f64>) {
        if let Some(o) = &self.dist_observer {
            o.save(out);
        }
    }

    /// Reads what [`Self::save_distribution_state`] wrote.
    pub fn load_distribution_state(&mut self, state: &[f64]) -> Result<(), SimError> {
        let Some(o) = &mut self.dist_observer else {
            return if state.is_empty() {
                Ok(())
            } else {
                Err(SimError::Config(
                    "set_state: the state has a distribution observer, the simulation none".into(),
                ))
            };
        };
        let mut r = coop_control::snapshot::StateReader::new(state, "distribution observer");
        o.load(&mut r)
            .and_then(|()| r.finish())
            .map_err(|e| SimError::Config(format!("set_state: {e}")))
    }

    /// The observer's estimate Θ̂ of the last step, when the controller runs an observer.
    pub fn theta_hat(&self) -> Option<&SVector<f64, D>> {
        self.info.observer.map(|_| &self.signals.theta_hat)
    }
}

/// coop's built-in controller as the simulation calls it: the object-level controller of the
/// scenario and the wrench distribution, as a joint-level controller. A failure is the
/// [`ControlFailure`] (the simulation reads its event kind back).
impl<P: SimPose<D> + Send, const D: usize> JointController for ControlCore<P, D> {
    fn step(
        &mut self,
        m: &Measurement<'_>,
        tau: &mut [f64],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let pose = P::read_flat(m.object_pose);
        ControlCore::step(self, m.t, m.q, m.qd, &pose, m.object_velocity)?;
        tau.copy_from_slice(&self.tau);
        Ok(())
    }

    fn reset(&mut self) {
        self.reset_state();
    }

    fn signal_names(&self) -> Vec<String> {
        self.controller.signal_names()
    }

    fn signals(&self) -> &[f64] {
        self.controller.signal_values()
    }
}

/// Estimates the object's pose and velocity from the arms' joint states through forward
/// kinematics and the grasps: Gauss–Newton on `Σ_i ‖tip_i(q) − grasp_i(x0)‖²` (the residual's
/// Jacobian in x0 is −G, the stacked grasp Jacobian) warm-started at the last estimate, then
/// `v0 = (GᵀG)⁻¹ Gᵀ J q̇` (eq. 6: ẋ = G v0). Observable when G has full column rank d: one rigid
/// grasp, two distinct point grasps (planar) or three non-collinear point grasps (spatial).
struct Estimator<P: SimPose<D>, const D: usize> {
    ws: Vec<Workspace>,
    pose: P,
    g: DMatrix<f64>,
    gdot: DMatrix<f64>,
    v0: DVector<f64>,
    e: Vec<f64>,
    xd: Vec<f64>,
    velocity: [f64; 6],
}

/// Relative bound on the smallest Cholesky pivot of GᵀG (against its largest diagonal entry)
/// below which the object state is not observable from the grasps.
const OBSERVABILITY_BOUND: f64 = 1e-10;

impl<P: SimPose<D>, const D: usize> Estimator<P, D> {
    fn new(sys: &CooperativeSystem, start: P) -> Estimator<P, D> {
        let asm = sys.assembly();
        Estimator {
            ws: asm.arms.iter().map(|a| Workspace::new(&a.chain)).collect(),
            pose: start,
            g: DMatrix::zeros(asm.total_task, D),
            gdot: DMatrix::zeros(asm.total_task, D),
            v0: DVector::zeros(D),
            e: vec![0.0; asm.total_task],
            xd: vec![0.0; asm.total_task],
            velocity: [0.0; 6],
        }
    }

    /// GᵀG and Gᵀ b, or None when GᵀG is (numerically) singular.
    fn normal_solve(&self, b: &[f64]) -> Option<SVector<f64, D>> {
        let mut a = SMatrix::<f64, D, D>::zeros();
        let mut rhs = SVector::<f64, D>::zeros();
        for r in 0..self.g.nrows() {
            for i in 0..D {
                rhs[i] += self.g[(r, i)] * b[r];
                for j in 0..D {
                    a[(i, j)] += self.g[(r, i)] * self.g[(r, j)];
                }
            }
        }
        // Cholesky pivots l_ii² are bounded below by λ_min(GᵀG) and multiply to det(GᵀG): a rank
        // deficient G gives a (near) zero pivot.
        let scale = (0..D).fold(0.0f64, |m, i| m.max(a[(i, i)]));
        let chol = a.cholesky()?;
        let l = chol.l_dirty();
        let pivot = (0..D).fold(f64::INFINITY, |m, i| m.min(l[(i, i)] * l[(i, i)]));
        if pivot.is_nan() || pivot <= OBSERVABILITY_BOUND * scale {
            return None;
        }
        Some(chol.solve(&rhs))
    }

    /// Tip kinematics of every arm at `q` and the grasp residuals at the current estimate.
    fn residuals(&mut self, sys: &CooperativeSystem) {
        let asm = sys.assembly();
        let x0 = self.pose.to_system();
        let (e, ws) = (&mut self.e, &self.ws);
        let frames = sys.grasp_frames();
        asm.grasp_kinematics(
            frames,
            &x0,
            &self.v0,
            &mut self.g,
            &mut self.gdot,
            |i, target| {
                let slot = &asm.arms[i];
                let r = slot.task_offset;
                grasp_error(
                    asm.object.kind,
                    slot.grasp.kind,
                    &ws[i].tip_pose,
                    target,
                    &mut e[r..r + slot.task_dim],
                );
            },
        );
    }

    fn estimate(
        &mut self,
        sys: &CooperativeSystem,
        q: &[f64],
        qd: &[f64],
    ) -> Result<(P, &[f64]), SimError> {
        let asm = sys.assembly();
        for (i, slot) in asm.arms.iter().enumerate() {
            let jo = slot.joint_offset;
            jacobian(&slot.chain, &mut self.ws[i], &q[jo..jo + slot.dof]).map_err(|source| {
                SimError::Dynamics {
                    arm: format!("#{i}"),
                    source,
                }
            })?;
        }
        let unobservable = || {
            SimError::Config(
                "the object pose is not observable from the grasps (GᵀG is singular): it needs one rigid grasp, two distinct point grasps (planar) or three non-collinear point grasps (spatial); pass the measured object state to `step_with_object`".to_string(),
            )
        };
        for _ in 0..30 {
            self.residuals(sys);
            let dx = self.normal_solve(&self.e).ok_or_else(unobservable)?;
            self.pose = self.pose.perturbed(dx.as_slice());
            if dx.amax() < 1e-14 {
                break;
            }
        }
        self.residuals(sys);
        // ẋ_i = J_i q̇_i on the task rows.
        for (i, slot) in asm.arms.iter().enumerate() {
            let jo = slot.joint_offset;
            for (k, &src) in slot.rows.iter().enumerate() {
                let mut s = 0.0;
                for c in 0..slot.dof {
                    s += self.ws[i].jacobian[(src, c)] * qd[jo + c];
                }
                self.xd[slot.task_offset + k] = s;
            }
        }
        let v = self.normal_solve(&self.xd).ok_or_else(unobservable)?;
        self.velocity[..D].copy_from_slice(v.as_slice());
        Ok((self.pose, &self.velocity[..D]))
    }
}

/// A control engine of either object dimension (planar d = 3, spatial d = 6).
trait ControlEngine: Send {
    fn step(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<&[f64], SimError>;
    fn step_with_object(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        pose: &[f64],
        velocity: &[f64],
    ) -> Result<&[f64], SimError>;
    fn object_estimate(&self) -> (Vec<f64>, Vec<f64>);
    fn write_object_estimate(&self, pose: &mut [f64], velocity: &mut [f64]);
    fn tracking_error(&self) -> &[f64];
    fn dims(&self) -> (usize, usize, usize);
    fn reset(&mut self);
}

/// The [`ControlEngine`] of one object dimension: the controller core (nominal model, reference,
/// built-in controller) with the estimator of the object state from the measured joints.
struct EstimatedControl<P: SimPose<D>, const D: usize> {
    core: ControlCore<P, D>,
    est: Estimator<P, D>,
    start: P,
}

impl<P: SimPose<D>, const D: usize> EstimatedControl<P, D> {
    fn check_joints(&self, q: &[f64], qd: &[f64]) -> Result<(), SimError> {
        let n = self.core.nominal.total_dof();
        check_vector("q", q, n)?;
        Ok(check_vector("qd", qd, n)?)
    }
}

impl<P: SimPose<D>, const D: usize> ControlEngine for EstimatedControl<P, D>
where
    P: Send,
{
    fn step(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<&[f64], SimError> {
        self.check_joints(q, qd)?;
        let (pose, v) = self.est.estimate(&self.core.nominal, q, qd)?;
        let mut vv = [0.0; 6];
        vv[..D].copy_from_slice(v);
        self.core.step(t, q, qd, &pose, &vv[..D])?;
        Ok(&self.core.tau)
    }

    fn step_with_object(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        pose: &[f64],
        velocity: &[f64],
    ) -> Result<&[f64], SimError> {
        self.check_joints(q, qd)?;
        check_vector("object pose", pose, P::FLAT)?;
        check_vector("object velocity", velocity, D)?;
        let p = P::read_flat(pose);
        self.core.step(t, q, qd, &p, velocity)?;
        Ok(&self.core.tau)
    }

    fn object_estimate(&self) -> (Vec<f64>, Vec<f64>) {
        let mut flat = vec![0.0; P::FLAT];
        self.est.pose.write_flat(&mut flat);
        (flat, self.est.velocity[..D].to_vec())
    }

    fn write_object_estimate(&self, pose: &mut [f64], velocity: &mut [f64]) {
        self.est.pose.write_flat(&mut pose[..P::FLAT]);
        velocity[..D].copy_from_slice(&self.est.velocity[..D]);
    }

    fn tracking_error(&self) -> &[f64] {
        self.core.signals.e.as_slice()
    }

    fn dims(&self) -> (usize, usize, usize) {
        (self.core.nominal.total_dof(), D, P::FLAT)
    }

    fn reset(&mut self) {
        self.core.reset_state();
        self.est.pose = self.start;
    }
}

/// coop's cooperative controller on its own: measured joint states in, joint torques out.
///
/// Built from a scenario (its arms, object, grasps, nominal parameters, the selected controller
/// entry, reference trajectory, internal force and posture tasks); the plant, disturbance, faults
/// and mismatch sections are not used (a scenario with `[[grasp_events]]` is refused). Call
/// [`CooperativeController::step`] once per control
/// period (`simulation.control_period`; the controller's internal states advance by that period).
/// A step allocates nothing.
pub struct CooperativeController {
    engine: Box<dyn ControlEngine>,
}

impl CooperativeController {
    /// Builds the controller of `scenario`'s selected controller entry.
    pub fn new(scenario: &ScenarioSpec) -> Result<CooperativeController, SimError> {
        if !scenario.grasp_events.is_empty() {
            return Err(SimError::Config(
                "grasp events ([[grasp_events]]) are simulated by `Simulation` only: the \
                 controller alone has no plant to release the grasps of"
                    .into(),
            ));
        }
        let built = build(scenario)?;
        let engine: Box<dyn ControlEngine> = match built.nominal_object.kind {
            ObjectSpace::Planar => Box::new(engine::<Vector3<f64>, 3>(scenario, &built)?),
            ObjectSpace::Spatial => Box::new(engine::<Isometry3<f64>, 6>(scenario, &built)?),
        };
        Ok(CooperativeController { engine })
    }

    /// One control step at time `t` (s) from the measured joint angles `q` and velocities `qd` of
    /// all arms (flat, arm order, rad and rad/s): the object state is estimated from the arms'
    /// forward kinematics and the grasps. Returns the joint torques (flat, N m).
    pub fn step(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<&[f64], SimError> {
        self.engine.step(t, q, qd)
    }

    /// [`Self::step`] with a measured object state (motion capture): `pose` flat (planar
    /// `[x, y, θ]`; spatial `[x, y, z, qx, qy, qz, qw]`) and `velocity` (planar `[ẋ, ẏ, θ̇]`;
    /// spatial `[ṗ; ω]`, world axes).
    pub fn step_with_object(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        pose: &[f64],
        velocity: &[f64],
    ) -> Result<&[f64], SimError> {
        self.engine.step_with_object(t, q, qd, pose, velocity)
    }

    /// The last object pose (flat) and velocity estimated by [`Self::step`].
    pub fn object_estimate(&self) -> (Vec<f64>, Vec<f64>) {
        self.engine.object_estimate()
    }

    /// [`Self::object_estimate`] into the caller's buffers, without allocating: `pose` needs the
    /// flat pose's length (planar 3, spatial 7), `velocity` d entries (panics when shorter).
    pub fn write_object_estimate(&self, pose: &mut [f64], velocity: &mut [f64]) {
        self.engine.write_object_estimate(pose, velocity)
    }

    /// The tracking error e = x0 − x0d of the last step (d; spatial: tangent space), from the
    /// object state the controller used.
    pub fn tracking_error(&self) -> &[f64] {
        self.engine.tracking_error()
    }

    /// Total joint count (the length of `q`, `qd` and the torques).
    pub fn dof(&self) -> usize {
        self.engine.dims().0
    }

    /// Object dimension d (3 planar, 6 spatial).
    pub fn object_dim(&self) -> usize {
        self.engine.dims().1
    }

    /// Restarts the controller's internal state (integrals, observer, differentiators) and the
    /// pose estimate at the scenario's start pose.
    pub fn reset(&mut self) {
        self.engine.reset();
    }
}

fn engine<P: SimPose<D> + Send, const D: usize>(
    s: &ScenarioSpec,
    built: &Built,
) -> Result<EstimatedControl<P, D>, SimError> {
    let (core, start) = ControlCore::<P, D>::new(s, built)?;
    let est = Estimator::new(&core.nominal, start.pose);
    Ok(EstimatedControl {
        core,
        est,
        start: start.pose,
    })
}

impl JointController for CooperativeController {
    /// coop's controller with the measured object state ([`Self::step_with_object`]).
    fn step(
        &mut self,
        m: &Measurement<'_>,
        tau: &mut [f64],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let out = self.step_with_object(m.t, m.q, m.qd, m.object_pose, m.object_velocity)?;
        if out.len() != tau.len() {
            return Err(format!(
                "the controller's scenario has {} joints, the simulation {}",
                out.len(),
                tau.len()
            )
            .into());
        }
        tau.copy_from_slice(out);
        Ok(())
    }

    fn reset(&mut self) {
        CooperativeController::reset(self);
    }
}
