//! The two plants, as ODEs over flat state vectors (see docs/simulation.md):
//!
//! * [`ConstrainedPlantOde`]: coop-system's constrained multibody plant (arms + object, grasps as
//!   Baumgarte-stabilised constraints). State `[q (Σn), q̇ (Σn), pose (3 | 7), v0 (d)]`.
//! * [`ReducedPlantOde`]: the coupled object-space model `Ω v̇0 + Ψ v0 + Γ = u_applied − F_d` (docs/paper.md
//!   eq. 16) integrated directly. State `[pose, v0]`; the joints follow from inverse kinematics at every
//!   evaluation (Newton, warm-started), and `u_applied = Σ G_iᵀ J̄_iᵀ τ_i` from the held joint torques,
//!   so both plants see the same inputs.
//!
//! Both hold the joint torques τ constant over a control period (zero-order hold) and evaluate
//! F_d(t) continuously. Neither allocates per evaluation.
//!
//! Names: coop-system's [`ConstrainedPlant`] is the multibody model; a `…PlantOde` here is a plant as
//! the integrator steps it (with the disturbance, the held torques and what a run records);
//! [`crate::scenario::PlantKind`] is the scenario's choice between the two, [`PlantState`] what of a
//! plant a saved simulation state keeps, [`PlantSample`] what it reports per control period.

use std::marker::PhantomData;

use coop_system::{
    grasp_world_pose, ConstrainedPlant, ContactMemory, ContactMode, CooperativeSystem, GraspNewton,
    SystemError,
};
use nalgebra::{DMatrix, DVector, Isometry3};
use serde::{Deserialize, Serialize};

use crate::disturbance::Disturbance;
use crate::integrator::OdeSystem;
use crate::pose::SimPose;
use crate::SimError;

/// What a plant reports at the start of each control period (its first evaluation).
#[derive(Debug, Clone)]
pub struct PlantSample {
    /// Grasp forces λ the arms apply on the object (n̄, world axes).
    pub grasp_forces: Vec<f64>,
    /// Largest |grasp constraint violation| (constrained plant: tip − grasp; reduced plant: the IK
    /// residual), m (or rad for rigid grasps).
    pub constraint_violation: f64,
    /// Largest |constraint velocity violation| J q̇ − G v0.
    pub velocity_violation: f64,
    /// The object's true acceleration v̇0 at the period start (d).
    pub vd0: Vec<f64>,
}

impl PlantSample {
    fn new(nb: usize, d: usize) -> PlantSample {
        PlantSample {
            grasp_forces: vec![0.0; nb],
            constraint_violation: 0.0,
            velocity_violation: 0.0,
            vd0: vec![0.0; d],
        }
    }
}

/// What of a plant changes in a run beyond its ODE state (a part of a simulation's state).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum PlantState {
    /// [`ConstrainedPlantOde`]: the joint-stop impacts so far, the time of the last accepted step's
    /// end, the joints that reached a stop, every arm's grasp frame (grasp slips and slipping
    /// contacts move them), and the contact grasps' memories and statistics.
    Constrained {
        /// Inelastic impacts at the joint stops.
        impacts: u64,
        /// The end of the last accepted step, s.
        last_t: f64,
        /// Joints that have reached a stop (flat).
        reached: Vec<bool>,
        /// The grasp frames on the object, arm order.
        grasp_frames: Vec<Isometry3<f64>>,
        /// Per arm, what its contact grasp keeps between steps (mode, slip direction, status
        /// with the slip distance) or `None` (a bilateral grasp); empty without contact grasps.
        contacts: Vec<Option<ContactMemory>>,
        /// What the contact grasps did so far ([`ContactStats`]); none without contact grasps.
        contact_stats: Option<ContactStatsState>,
        /// Time at a position stop so far, s ([`ConstrainedPlantOde::stop_time`]; 0 in a state saved
        /// before it was kept).
        #[serde(default)]
        stop_time: f64,
    },
    /// [`ReducedPlantOde`]: the joint angles of the last accepted solution (the IK's warm start).
    Reduced {
        /// Flat joint angles, rad.
        q: Vec<f64>,
    },
}

/// [`ContactStats`] in a [`PlantState`]: every field but the arm list (the model's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactStatsState {
    /// [`ContactStats::slip_time`].
    pub slip_time: f64,
    /// [`ContactStats::min_friction_margin`]; `None` while it is +∞ (no contact pressed yet).
    pub min_friction_margin: Option<f64>,
    /// [`ContactStats::contact_lost`].
    pub contact_lost: Option<f64>,
    /// [`ContactStats::modes`].
    pub modes: Vec<ContactMode>,
    /// [`ContactStats::changes`] not yet taken.
    pub changes: Vec<(usize, ContactMode, ContactMode, f64)>,
    /// [`ContactStats::dropped`].
    pub dropped: u64,
    /// The end of the last step the statistics counted, s.
    pub last_t: f64,
}

impl ContactStats {
    fn save(&self) -> ContactStatsState {
        ContactStatsState {
            slip_time: self.slip_time,
            min_friction_margin: Some(self.min_friction_margin).filter(|m| m.is_finite()),
            contact_lost: self.contact_lost,
            modes: self.modes.clone(),
            changes: self.changes.clone(),
            dropped: self.dropped,
            last_t: self.last_t,
        }
    }

    /// Whether a saved state fits these statistics (the checks of [`Self::load`]).
    fn fits(&self, s: &ContactStatsState) -> Result<(), SimError> {
        if s.modes.len() != self.modes.len() {
            return Err(state_mismatch(
                "contact mode list",
                s.modes.len(),
                self.modes.len(),
            ));
        }
        if s.changes.len() > CONTACT_CHANGES {
            return Err(SimError::Config(format!(
                "set_state: the state holds {} contact mode changes, at most {CONTACT_CHANGES} \
                 are kept per period",
                s.changes.len()
            )));
        }
        let numbers = [s.slip_time, s.last_t, s.min_friction_margin.unwrap_or(0.0)];
        if numbers.iter().any(|v| !v.is_finite()) || s.contact_lost.is_some_and(|t| !t.is_finite())
        {
            return Err(SimError::Config(
                "set_state: the state's contact statistics are not finite".into(),
            ));
        }
        Ok(())
    }

    /// Restores a saved state that [`Self::fits`] (the `changes` buffer keeps its capacity).
    fn load(&mut self, s: &ContactStatsState) {
        self.slip_time = s.slip_time;
        self.min_friction_margin = s.min_friction_margin.unwrap_or(f64::INFINITY);
        self.contact_lost = s.contact_lost;
        self.modes.copy_from_slice(&s.modes);
        self.changes.clear();
        self.changes.extend_from_slice(&s.changes);
        self.dropped = s.dropped;
        self.last_t = s.last_t;
    }
}

fn state_mismatch(what: &str, got: usize, expected: usize) -> SimError {
    SimError::Config(format!(
        "set_state: the state's {what} has {got} entries, the simulation's {expected}"
    ))
}

/// The constrained multibody plant as an ODE.
pub struct ConstrainedPlantOde<P, const D: usize> {
    plant: ConstrainedPlant,
    n: usize,
    /// Held joint torques (flat).
    pub tau: Vec<f64>,
    fd: Vec<f64>,
    dist: Disturbance,
    record: bool,
    /// Values at the last period start.
    pub sample: PlantSample,
    projection: bool,
    /// Largest grasp constraint violation found after a step, before the projection, since the
    /// last [`ConstrainedPlantOde::take_drift`].
    drift: f64,
    /// Inelastic impacts at the joint stops.
    impacts: u64,
    /// Time of the last accepted step's end (the step length for the impact prediction).
    last_t: f64,
    /// URDF position limits, flat per joint (lower, upper).
    limits: Vec<(Option<f64>, Option<f64>)>,
    /// Joints that have reached a stop at least once.
    reached: Vec<bool>,
    /// Time during which at least one joint was at a stop ([`Self::stop_time`]).
    stop_time: f64,
    /// Joints that reached a stop for the first time since the last [`ConstrainedPlantOde::take_reached`]
    /// (flat index, +1 upper, −1 lower, time).
    pending: Vec<(usize, i8, f64)>,
    /// What the contact grasps did (none without contacts).
    contacts: Option<ContactStats>,
    _p: PhantomData<P>,
}

/// What the contact grasps did over a run (accumulated per accepted step, allocation-free).
#[derive(Debug, Clone)]
pub struct ContactStats {
    /// The arms whose grasps are contacts.
    pub arms: Vec<usize>,
    /// Time (s) during which at least one contact slipped (per step: its mode after the step).
    pub slip_time: f64,
    /// Smallest (μ f_n − ‖f_t‖) / (μ f_n) of a closed contact with f_n > 0 (none yet: +∞).
    pub min_friction_margin: f64,
    /// First time a contact was open.
    pub contact_lost: Option<f64>,
    /// Each contact's mode after the last step (arm order of `arms`).
    pub modes: Vec<ContactMode>,
    /// Mode changes since the last [`ConstrainedPlantOde::take_contact_changes`]: (arm, from, to,
    /// time); at most [`CONTACT_CHANGES`] per period (further ones are counted in `dropped`).
    pub changes: Vec<(usize, ContactMode, ContactMode, f64)>,
    /// Mode changes not kept in `changes` (the buffer was full).
    pub dropped: u64,
    last_t: f64,
}

/// The mode changes [`ContactStats::changes`] keeps per period.
pub const CONTACT_CHANGES: usize = 64;

impl<P: SimPose<D>, const D: usize> ConstrainedPlantOde<P, D> {
    /// Wraps a plant built with the TRUE parameters. With `projection`, every accepted step ends
    /// with [`ConstrainedPlant::project`] (the joints back onto the grasp constraints), on top of
    /// the plant's Baumgarte stabilisation.
    pub fn new(plant: ConstrainedPlant, dist: Disturbance, projection: bool) -> Self {
        let asm = plant.assembly();
        let n = asm.total_dof;
        let nb = asm.total_task;
        let limits: Vec<(Option<f64>, Option<f64>)> = asm
            .arms
            .iter()
            .flat_map(|a| a.chain.joint_limits().iter().map(|l| (l.lower, l.upper)))
            .collect();
        let contact_arms: Vec<usize> = (0..asm.arms.len())
            .filter(|&i| plant.contact_status(i).is_some())
            .collect();
        let contacts = (!contact_arms.is_empty()).then(|| ContactStats {
            modes: vec![ContactMode::Stick; contact_arms.len()],
            arms: contact_arms,
            slip_time: 0.0,
            min_friction_margin: f64::INFINITY,
            contact_lost: None,
            changes: Vec::with_capacity(CONTACT_CHANGES),
            dropped: 0,
            last_t: 0.0,
        });
        ConstrainedPlantOde {
            contacts,
            limits,
            reached: vec![false; n],
            stop_time: 0.0,
            pending: Vec::with_capacity(n),
            plant,
            n,
            tau: vec![0.0; n],
            fd: vec![0.0; D],
            dist,
            record: false,
            sample: PlantSample::new(nb, D),
            projection,
            drift: 0.0,
            impacts: 0,
            last_t: 0.0,
            _p: PhantomData,
        }
    }
    /// The largest pre-projection constraint violation since the last call, and resets it.
    pub fn take_drift(&mut self) -> f64 {
        std::mem::take(&mut self.drift)
    }
    /// State length.
    pub fn state_len(&self) -> usize {
        2 * self.n + P::FLAT + D
    }
    /// Writes the initial state.
    pub fn init_state(&self, q: &[f64], qd: &[f64], pose: &P, v0: &[f64], x: &mut [f64]) {
        let n = self.n;
        x[..n].copy_from_slice(q);
        x[n..2 * n].copy_from_slice(qd);
        pose.write_flat(&mut x[2 * n..2 * n + P::FLAT]);
        x[2 * n + P::FLAT..].copy_from_slice(v0);
    }
    /// (q, q̇, flat pose, v0) views of a state.
    pub fn split<'a>(&self, x: &'a [f64]) -> (&'a [f64], &'a [f64], &'a [f64], &'a [f64]) {
        let n = self.n;
        let (q, r) = x.split_at(n);
        let (qd, r) = r.split_at(n);
        let (pose, v0) = r.split_at(P::FLAT);
        (q, qd, pose, v0)
    }
    /// Asks the next evaluation to record [`PlantSample`].
    pub fn record_next(&mut self) {
        self.record = true;
    }
    /// Selects the plant's grasp-force solve ([`ConstrainedPlant::set_solver`]).
    pub fn set_solver(&mut self, solver: coop_system::PlantSolver) {
        self.plant.set_solver(solver);
    }
    /// The wrapped plant (its workspaces hold the tip kinematics of the last evaluation).
    pub fn plant(&self) -> &ConstrainedPlant {
        &self.plant
    }

    /// The plant's state beyond the ODE state, between two control periods ([`PlantState`]).
    /// The stops' active sets are not in it: each evaluation selects them from q.
    pub fn save(&self) -> PlantState {
        PlantState::Constrained {
            impacts: self.impacts,
            last_t: self.last_t,
            reached: self.reached.clone(),
            grasp_frames: self.plant.grasp_frames().to_vec(),
            contacts: if self.plant.has_contacts() {
                (0..self.plant.assembly().arms.len())
                    .map(|i| self.plant.contact_memory(i))
                    .collect()
            } else {
                Vec::new()
            },
            contact_stats: self.contacts.as_ref().map(ContactStats::save),
            stop_time: self.stop_time,
        }
    }

    /// Restores a [`PlantState`] of the same scenario (and the time, [`Self::set_time`]).
    pub fn load(&mut self, s: &PlantState) -> Result<(), SimError> {
        let PlantState::Constrained {
            impacts,
            last_t,
            reached,
            grasp_frames,
            contacts,
            contact_stats,
            stop_time,
        } = s
        else {
            return Err(SimError::Config(
                "set_state: the state is of the reduced plant, the simulation's is constrained"
                    .into(),
            ));
        };
        if reached.len() != self.reached.len() {
            return Err(state_mismatch("joint-stop list", reached.len(), self.n));
        }
        let arms = self.plant.assembly().arms.len();
        if grasp_frames.len() != arms {
            return Err(state_mismatch("grasp frame list", grasp_frames.len(), arms));
        }
        self.check_contacts(contacts, contact_stats.as_ref())?;
        for (i, f) in grasp_frames.iter().enumerate() {
            self.plant
                .set_grasp_frame(i, f)
                .map_err(|source| SimError::System {
                    context: "set_state: grasp frame".into(),
                    source,
                })?;
        }
        for (i, m) in contacts.iter().enumerate() {
            if let Some(m) = m {
                self.plant
                    .set_contact_memory(i, m)
                    .map_err(|source| SimError::System {
                        context: "set_state: contact grasp".into(),
                        source,
                    })?;
            }
        }
        if !stop_time.is_finite() || *stop_time < 0.0 {
            return Err(SimError::Config(format!(
                "set_state: the state's time at a joint stop {stop_time} is not a finite time ≥ 0"
            )));
        }
        self.reached.copy_from_slice(reached);
        self.stop_time = *stop_time;
        self.impacts = *impacts;
        self.set_time(*last_t);
        if let (Some(st), Some(saved)) = (self.contacts.as_mut(), contact_stats) {
            st.load(saved);
        }
        self.pending.clear();
        self.drift = 0.0;
        Ok(())
    }
}

impl<P: SimPose<D>, const D: usize> ConstrainedPlantOde<P, D> {
    /// A state's contact part fits this plant: a memory exactly for the arms whose grasps are
    /// contacts, statistics exactly with contacts.
    fn check_contacts(
        &self,
        contacts: &[Option<ContactMemory>],
        stats: Option<&ContactStatsState>,
    ) -> Result<(), SimError> {
        let arms = self.plant.assembly().arms.len();
        let expected = if self.plant.has_contacts() { arms } else { 0 };
        if contacts.len() != expected {
            return Err(state_mismatch(
                "contact grasp list",
                contacts.len(),
                expected,
            ));
        }
        for (i, m) in contacts.iter().enumerate() {
            if m.is_some() != self.plant.contact_status(i).is_some() {
                return Err(SimError::Config(format!(
                    "set_state: arm #{i}'s grasp is {} in the state, {} in the simulation",
                    if m.is_some() {
                        "a contact"
                    } else {
                        "bilateral"
                    },
                    if m.is_some() {
                        "bilateral"
                    } else {
                        "a contact"
                    },
                )));
            }
        }
        match (&self.contacts, stats) {
            (Some(st), Some(saved)) => st.fits(saved),
            (None, None) => Ok(()),
            _ => Err(SimError::Config(
                "set_state: the state's contact statistics do not fit the simulation's grasps"
                    .into(),
            )),
        }
    }
}

impl<P: SimPose<D>, const D: usize> OdeSystem for ConstrainedPlantOde<P, D> {
    fn dim(&self) -> usize {
        self.state_len()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        let n = self.n;
        let f = P::FLAT;
        let (q, qd, pose, v0) = {
            let (q, r) = x.split_at(n);
            let (qd, r) = r.split_at(n);
            let (pose, v0) = r.split_at(f);
            (q, qd, pose, v0)
        };
        let x0 = P::read_flat(pose).to_system();
        self.dist.eval(t, &mut self.fd);
        let sol = self
            .plant
            .constrained_accelerations(q, qd, &x0, v0, &self.tau, &self.fd)
            .map_err(|source| SimError::System {
                context: format!("constrained plant at t = {t:.6} s"),
                source,
            })?;
        dx[..n].copy_from_slice(qd);
        dx[n..2 * n].copy_from_slice(sol.qdd.as_slice());
        P::flat_rate(pose, v0, &mut dx[2 * n..2 * n + f]);
        dx[2 * n + f..].copy_from_slice(sol.vd0.as_slice());
        if self.record {
            self.record = false;
            self.sample
                .grasp_forces
                .copy_from_slice(sol.grasp_forces.as_slice());
            self.sample.constraint_violation = sol.position_violation.amax();
            self.sample.velocity_violation = sol.velocity_violation.amax();
            self.sample.vd0.copy_from_slice(sol.vd0.as_slice());
        }
        Ok(())
    }
    fn after_step(&mut self, t: f64, x: &mut [f64]) -> Result<(), SimError> {
        let n = self.n;
        let o = 2 * n;
        P::normalize_flat(&mut x[o..o + P::FLAT]);
        let h = t - self.last_t;
        if self.plant.joint_stops() || self.plant.velocity_limits() {
            self.stop_impact(t, x)?;
        }
        if self.plant.joint_stops() {
            self.note_stops(t, h, x);
        }
        if self.plant.has_contacts() {
            self.contact_step(t, x)?;
        }
        if !self.projection {
            return Ok(());
        }
        let drift = self.project(t, x)?;
        self.drift = self.drift.max(drift);
        Ok(())
    }
}

impl<P: SimPose<D>, const D: usize> ConstrainedPlantOde<P, D> {
    /// A grasp slipping (`[[faults.grasp_slip]]`): arm `arm`'s grasp frame moves by `offset` on
    /// the object (object frame, m), and the state `x` is projected onto the moved grasp — the
    /// object's pose and velocity stay as they are, arm `arm`'s joints jump onto the new grasp
    /// point and its joint velocities onto J q̇ = G v0. Returns the size of the jump
    /// (the constraint violation the move made, m).
    pub fn slip_grasp(
        &mut self,
        t: f64,
        arm: usize,
        offset: &nalgebra::Vector3<f64>,
        x: &mut [f64],
    ) -> Result<f64, SimError> {
        self.plant
            .shift_grasp(arm, offset)
            .map_err(|source| SimError::System {
                context: format!("grasp slip at t = {t:.6} s"),
                source,
            })?;
        self.project(t, x)
    }

    /// [`ConstrainedPlant::stop_impact`] of the state `x` in place (an inelastic impact where a
    /// joint reached a URDF limit moving into it); counts the impacts.
    fn stop_impact(&mut self, t: f64, x: &mut [f64]) -> Result<(), SimError> {
        let n = self.n;
        let (q, rest) = x.split_at_mut(n);
        let (qd, rest) = rest.split_at_mut(n);
        let (pose, v0) = rest.split_at_mut(P::FLAT);
        let x0 = P::read_flat(pose).to_system();
        // The next step is taken as long as the last one (fixed-step RK4: exact).
        let h = t - self.last_t;
        self.last_t = t;
        if self
            .plant
            .stop_impact(q, qd, &x0, v0, h)
            .map_err(|source| SimError::System {
                context: format!("joint stop impact at t = {t:.6} s"),
                source,
            })?
        {
            self.impacts += 1;
        }
        Ok(())
    }

    /// [`ConstrainedPlant::contact_step`] of the state `x` in place (the contacts' velocity-level
    /// transitions: slip → stick, open → closed, the slipping contact points moved).
    fn contact_step(&mut self, t: f64, x: &mut [f64]) -> Result<(), SimError> {
        let n = self.n;
        let (q, rest) = x.split_at_mut(n);
        let (qd, rest) = rest.split_at_mut(n);
        let (pose, v0) = rest.split_at_mut(P::FLAT);
        let x0 = P::read_flat(pose).to_system();
        self.plant
            .contact_step(q, qd, &x0, v0)
            .map_err(|source| SimError::System {
                context: format!("contact step at t = {t:.6} s"),
                source,
            })?;
        let Some(st) = self.contacts.as_mut() else {
            return Ok(());
        };
        let h = t - st.last_t;
        st.last_t = t;
        let mut slipping = false;
        for (k, &i) in st.arms.iter().enumerate() {
            let Some(c) = self.plant.contact_status(i) else {
                continue;
            };
            let mu = self.plant.contact_friction(i).unwrap_or(0.0);
            match c.mode {
                ContactMode::Open => {
                    st.contact_lost.get_or_insert(t);
                }
                mode => {
                    slipping |= mode == ContactMode::Slip;
                    if c.normal_force > 0.0 && mu > 0.0 {
                        let mut margin =
                            (mu * c.normal_force - c.tangential_force) / (mu * c.normal_force);
                        // A soft finger's cone: |τ_n| ≤ μ_t f_n beside ‖f_t‖ ≤ μ f_n.
                        if let Some(tr) = &c.torsion {
                            let cap = tr.mu * c.normal_force;
                            margin = margin.min((cap - tr.torque.abs()) / cap);
                        }
                        st.min_friction_margin = st.min_friction_margin.min(margin);
                    }
                }
            }
            if c.mode != st.modes[k] {
                if st.changes.len() < CONTACT_CHANGES {
                    st.changes.push((i, st.modes[k], c.mode, t));
                } else {
                    st.dropped += 1;
                }
                st.modes[k] = c.mode;
            }
        }
        if slipping {
            st.slip_time += h;
        }
        Ok(())
    }

    /// What the contact grasps did so far (none without contacts).
    pub fn contact_stats(&self) -> Option<&ContactStats> {
        self.contacts.as_ref()
    }

    /// The contact mode changes since the last call: (arm, from, to, time).
    pub fn take_contact_changes(
        &mut self,
    ) -> Option<std::vec::Drain<'_, (usize, ContactMode, ContactMode, f64)>> {
        self.contacts.as_mut().map(|c| c.changes.drain(..))
    }

    /// Mutable access to the wrapped plant (contact grasps are set on it before a run).
    pub fn plant_mut(&mut self) -> &mut ConstrainedPlant {
        &mut self.plant
    }

    /// Notes the joints that reach a stop (within 1e-6) for the first time, and adds the step's
    /// length `h` to the time at a stop when some joint is at one.
    fn note_stops(&mut self, t: f64, h: f64, x: &[f64]) {
        let mut any = false;
        for (j, (&(lo, hi), seen)) in self.limits.iter().zip(&mut self.reached).enumerate() {
            let side = if hi.is_some_and(|hi| x[j] >= hi - 1e-6) {
                1
            } else if lo.is_some_and(|lo| x[j] <= lo + 1e-6) {
                -1
            } else {
                continue;
            };
            any = true;
            if *seen {
                continue;
            }
            *seen = true;
            self.pending.push((j, side, t));
        }
        if any {
            self.stop_time += h;
        }
    }

    /// Time during which at least one joint was at a position stop (within 1e-6 of its URDF
    /// limit at the end of a plant step; each such step counts its length), s.
    pub fn stop_time(&self) -> f64 {
        self.stop_time
    }

    /// The joints that reached a URDF limit for the first time since the last call: (flat joint
    /// index, +1 upper / −1 lower, time).
    pub fn take_reached(&mut self) -> std::vec::Drain<'_, (usize, i8, f64)> {
        self.pending.drain(..)
    }

    /// Sets the time the plant's state is at (the start of the next step): the joint stops predict
    /// a step as long as the last one, measured from here. A state restored at t ≠ 0 calls it.
    pub fn set_time(&mut self, t: f64) {
        self.last_t = t;
        if let Some(c) = self.contacts.as_mut() {
            c.last_t = t;
        }
    }

    /// Whether [`Self::take_reached`] has anything.
    pub fn has_reached(&self) -> bool {
        !self.pending.is_empty()
    }

    /// The URDF position limits (lower, upper) of the joints, flat.
    pub fn joint_limits(&self) -> &[(Option<f64>, Option<f64>)] {
        &self.limits
    }

    /// Inelastic impacts at the joint stops since the start.
    pub fn stop_impacts(&self) -> u64 {
        self.impacts
    }

    /// [`ConstrainedPlant::project`] of the state `x` in place (e.g. after a grasp re-formed);
    /// returns the violation before.
    pub fn project_state(&mut self, t: f64, x: &mut [f64]) -> Result<f64, SimError> {
        self.project(t, x)
    }

    /// [`ConstrainedPlant::project`] of the state `x` in place; returns the violation before.
    fn project(&mut self, t: f64, x: &mut [f64]) -> Result<f64, SimError> {
        let n = self.n;
        let o = 2 * n;
        let x0 = P::read_flat(&x[o..o + P::FLAT]).to_system();
        let (q, rest) = x.split_at_mut(n);
        let (qd, rest) = rest.split_at_mut(n);
        let v0 = &rest[P::FLAT..];
        let drift = self.plant.project(q, qd, &x0, v0).map_err(|e| match e {
            SystemError::Dynamics { arm, source } => SimError::Dynamics {
                arm: format!("#{arm}"),
                source,
            },
            SystemError::ProjectionSingular { arm } => SimError::Diverged(format!(
                "constrained plant: arm #{arm} singular in the projection at t = {t:.6} s"
            )),
            source => SimError::System {
                context: format!("constrained plant projection at t = {t:.6} s"),
                source,
            },
        })?;
        Ok(drift)
    }
}

/// The former name of [`ConstrainedPlantOde`].
#[deprecated(note = "renamed to ConstrainedPlantOde")]
pub type ConstrainedSim<P, const D: usize> = ConstrainedPlantOde<P, D>;

/// The reduced (object-space) plant as an ODE.
pub struct ReducedPlantOde<P, const D: usize> {
    sys: CooperativeSystem,
    arms: Vec<GraspNewton>,
    q_acc: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    g: DMatrix<f64>,
    gdot: DMatrix<f64>,
    v0: DVector<f64>,
    xd: DVector<f64>,
    xdd: DVector<f64>,
    /// J̄_iᵀ τ_i of every arm, stacked (n̄).
    f_task: Vec<f64>,
    rhs: DVector<f64>,
    acc: DVector<f64>,
    /// Held joint torques (flat).
    pub tau: Vec<f64>,
    fd: Vec<f64>,
    dist: Disturbance,
    record: bool,
    ik_residual: f64,
    /// Values at the last period start.
    pub sample: PlantSample,
    _p: PhantomData<P>,
}

/// The former name of [`ReducedPlantOde`].
#[deprecated(note = "renamed to ReducedPlantOde")]
pub type ReducedSim<P, const D: usize> = ReducedPlantOde<P, D>;

impl<P: SimPose<D>, const D: usize> ReducedPlantOde<P, D> {
    /// Wraps a cooperative system built with the TRUE parameters; `q0` places the arms on the
    /// grasps at the initial pose (the warm start of the first IK).
    pub fn new(sys: CooperativeSystem, dist: Disturbance, q0: &[f64]) -> Self {
        let asm = sys.assembly();
        let (nq, nb) = (asm.total_dof, asm.total_task);
        let arms = asm.arms.iter().map(GraspNewton::new).collect();
        ReducedPlantOde {
            arms,
            q_acc: q0.to_vec(),
            q: q0.to_vec(),
            qd: vec![0.0; nq],
            g: DMatrix::zeros(nb, D),
            gdot: DMatrix::zeros(nb, D),
            v0: DVector::zeros(D),
            xd: DVector::zeros(nb),
            xdd: DVector::zeros(nb),
            f_task: vec![0.0; nb],
            rhs: DVector::zeros(D),
            acc: DVector::zeros(D),
            tau: vec![0.0; nq],
            fd: vec![0.0; D],
            dist,
            record: false,
            ik_residual: 0.0,
            sample: PlantSample::new(nb, D),
            sys,
            _p: PhantomData,
        }
    }
    /// State length.
    pub fn state_len(&self) -> usize {
        P::FLAT + D
    }
    /// Writes the initial state.
    pub fn init_state(&self, pose: &P, v0: &[f64], x: &mut [f64]) {
        pose.write_flat(&mut x[..P::FLAT]);
        x[P::FLAT..].copy_from_slice(v0);
    }
    /// Asks the next evaluation to record [`PlantSample`].
    pub fn record_next(&mut self) {
        self.record = true;
    }
    /// Joint angles and rates consistent with the state `x` (IK from the last accepted solution);
    /// call after each accepted period. Also makes them the next warm start.
    pub fn sync(&mut self, t: f64, x: &[f64]) -> Result<(&[f64], &[f64]), SimError> {
        self.q.copy_from_slice(&self.q_acc);
        self.joints_at(t, x)?;
        self.q_acc.copy_from_slice(&self.q);
        Ok((&self.q, &self.qd))
    }
    /// The true cooperative system at the last evaluation.
    pub fn system(&self) -> &CooperativeSystem {
        &self.sys
    }

    /// The plant's state beyond the ODE state ([`PlantState::Reduced`]).
    pub fn save(&self) -> PlantState {
        PlantState::Reduced {
            q: self.q_acc.clone(),
        }
    }

    /// Restores a [`PlantState`] of the same scenario.
    pub fn load(&mut self, s: &PlantState) -> Result<(), SimError> {
        let PlantState::Reduced { q } = s else {
            return Err(SimError::Config(
                "set_state: the state is of the constrained plant, the simulation's is reduced"
                    .into(),
            ));
        };
        if q.len() != self.q_acc.len() {
            return Err(state_mismatch("joint list", q.len(), self.q_acc.len()));
        }
        self.q_acc.copy_from_slice(q);
        self.q.copy_from_slice(q);
        Ok(())
    }

    /// IK + velocity projection at state `x`, warm-started from `self.q`.
    fn joints_at(&mut self, t: f64, x: &[f64]) -> Result<(), SimError> {
        let pose = P::read_flat(&x[..P::FLAT]);
        let x0 = pose.to_system();
        self.v0.copy_from_slice(&x[P::FLAT..]);
        let asm = self.sys.assembly();
        let frames = self.sys.grasp_frames();
        asm.grasp_jacobian(frames, &x0, &self.v0, &mut self.g, &mut self.gdot);
        self.g.mul_to(&self.v0, &mut self.xd);
        let kind = asm.object.kind;
        let mut worst = 0.0f64;
        for (i, slot) in asm.arms.iter().enumerate() {
            let gn = &mut self.arms[i];
            let (o, n, r, tdim) = (slot.joint_offset, slot.dof, slot.task_offset, slot.task_dim);
            let target = grasp_world_pose(&x0, &frames[i]);
            let qi = &mut self.q[o..o + n];
            let mut norm = f64::INFINITY;
            for _ in 0..40 {
                norm =
                    gn.linearize(kind, slot, qi, &target)
                        .map_err(|source| SimError::Dynamics {
                            arm: format!("#{i}"),
                            source,
                        })?;
                if norm < 1e-14 {
                    break;
                }
                // q ← q − Jᵀ (J Jᵀ)⁻¹ e
                let dq = gn.solve().ok_or_else(|| {
                    SimError::Diverged(format!(
                        "reduced plant: arm #{i} singular in IK at t = {t:.6} s"
                    ))
                })?;
                for (qc, d) in qi.iter_mut().zip(dq) {
                    *qc -= d;
                }
            }
            if norm.is_nan() || norm >= 1e-9 {
                return Err(SimError::Diverged(format!(
                    "reduced plant: IK of arm #{i} did not converge at t = {t:.6} s (residual {norm:.3e})"
                )));
            }
            worst = worst.max(norm);
            // q̇ = Jᵀ (J Jᵀ)⁻¹ G v0 (exact for square arms).
            gn.rhs_mut()
                .copy_from_slice(&self.xd.as_slice()[r..r + tdim]);
            let qd = gn.solve().ok_or_else(|| {
                SimError::Diverged(format!("reduced plant: arm #{i} singular at t = {t:.6} s"))
            })?;
            self.qd[o..o + n].copy_from_slice(qd);
        }
        self.ik_residual = worst;
        Ok(())
    }
}

impl<P: SimPose<D>, const D: usize> OdeSystem for ReducedPlantOde<P, D> {
    fn dim(&self) -> usize {
        self.state_len()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        self.q.copy_from_slice(&self.q_acc);
        self.joints_at(t, x)?;
        let x0 = P::read_flat(&x[..P::FLAT]).to_system();
        let v0 = &x[P::FLAT..];
        self.sys
            .update(&self.q, &self.qd, &x0, v0)
            .map_err(|source| SimError::System {
                context: format!("reduced plant at t = {t:.6} s"),
                source,
            })?;
        self.dist.eval(t, &mut self.fd);
        // rhs = Σ G_iᵀ J̄_iᵀ τ_i − Ψ v0 − Γ − F_d
        let model = self.sys.model();
        for k in 0..D {
            self.rhs[k] = -model.psi_v0[k] - model.gamma[k] - self.fd[k];
        }
        let asm = self.sys.assembly();
        for (i, slot) in asm.arms.iter().enumerate() {
            let am = self.sys.arm_model(i);
            let (o, n, r, tdim) = (slot.joint_offset, slot.dof, slot.task_offset, slot.task_dim);
            for k in 0..tdim {
                let mut s = 0.0;
                for c in 0..n {
                    s += am.jacobian_inverse[(c, k)] * self.tau[o + c];
                }
                self.f_task[r + k] = s;
            }
            for j in 0..D {
                let mut s = 0.0;
                for k in 0..tdim {
                    s += model.grasp_jacobian[(r + k, j)] * self.f_task[r + k];
                }
                self.rhs[j] += s;
            }
        }
        self.acc.gemv(1.0, &model.omega_inv, &self.rhs, 0.0);
        P::flat_rate(&x[..P::FLAT], v0, &mut dx[..P::FLAT]);
        dx[P::FLAT..].copy_from_slice(self.acc.as_slice());
        if self.record {
            self.record = false;
            // λ_i = J̄ᵀ τ_i − (M_i ẍ_i + C_i ẋ_i + g_i), ẍ = G v̇0 + Ġ v0.
            self.xdd.copy_from(&model.gdot_v0);
            self.xdd.gemv(1.0, &model.grasp_jacobian, &self.acc, 1.0);
            for (i, slot) in asm.arms.iter().enumerate() {
                let am = self.sys.arm_model(i);
                let (r, tdim) = (slot.task_offset, slot.task_dim);
                for k in 0..tdim {
                    let mut m = 0.0;
                    for c in 0..tdim {
                        m += am.mass[(k, c)] * self.xdd[r + c];
                    }
                    self.sample.grasp_forces[r + k] =
                        self.f_task[r + k] - m - am.bias[k] - am.gravity[k];
                }
            }
            self.sample.constraint_violation = self.ik_residual;
            self.sample.vd0.copy_from_slice(self.acc.as_slice());
            self.sample.velocity_violation = 0.0;
        }
        Ok(())
    }
    fn after_step(&mut self, _t: f64, x: &mut [f64]) -> Result<(), SimError> {
        P::normalize_flat(&mut x[..P::FLAT]);
        Ok(())
    }
}
