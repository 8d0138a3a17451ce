//! The joint-level controller seam: a law that writes every arm's joint torques from the measured
//! state, stepped by [`crate::Simulation`] in place of coop's own controller
//! ([`crate::Simulation::with_controller`]; docs/library.md, "Your own controller").
//!
//! coop's own controller goes through the same seam: [`crate::CooperativeController`] (the
//! object-level controller of the scenario plus the wrench distribution) is a [`JointController`],
//! and the simulation calls its built-in controller through this trait with the same
//! [`Measurement`] a user controller gets. Faults, measurement delay, sensor noise and torque
//! limits act on the torques a controller writes, whichever controller it is.

/// What a joint-level controller measures at one control sample: the sample of `faults.delay`
/// ago, with the scenario's encoder and object sensor noise. Slices are flat: all arms in arm
/// order (N joints), the object pose as [`crate::Simulation::object_pose`] (planar `[x, y, θ]`;
/// spatial `[x, y, z, qx, qy, qz, qw]`) and its velocity (planar `[ẋ, ẏ, θ̇]`; spatial `[ṗ; ω]`,
/// world axes).
#[derive(Debug, Clone, Copy)]
pub struct Measurement<'a> {
    /// Sample time, s.
    pub t: f64,
    /// Joint angles, rad (N).
    pub q: &'a [f64],
    /// Joint velocities, rad/s (N).
    pub qd: &'a [f64],
    /// The measured object pose (3 planar, 7 spatial).
    pub object_pose: &'a [f64],
    /// The measured object velocity (d = 3 planar, 6 spatial).
    pub object_velocity: &'a [f64],
}

/// A joint-level controller: every arm's joint torques from the measured state, once per control
/// period (decentralised per-arm laws, joint impedance, whole-body controllers).
///
/// `step` writes the N joint torques (N m, flat, arm order) into `tau`; the simulation holds them
/// over the period. An `Err` ends the run (ok = false, the error's message as its reason). To stay
/// within the simulation's no-allocation guarantee, `step` should not allocate.
pub trait JointController: Send {
    /// One control step from the measurement `m`; writes the joint torques into `tau` (N).
    fn step(
        &mut self,
        m: &Measurement<'_>,
        tau: &mut [f64],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>>;
    /// Forgets the controller's state; the next step is a first sample. Called when a simulation
    /// takes the controller.
    fn reset(&mut self) {}
    /// Names of the controller's logged signals, one per entry of [`JointController::signals`].
    fn signal_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// The values of the signals of the last step, in the order of `signal_names`.
    fn signals(&self) -> &[f64] {
        &[]
    }
    /// The controller's state — everything its following steps depend on — as bytes in a
    /// format of its choosing (serde_json, bincode, a Python pickle…), for a snapshot of the run
    /// ([`crate::Simulation::state`]); a stateless controller returns an empty vector. The
    /// default is an error: a simulation whose controller cannot save its state refuses the
    /// snapshot with that error, instead of resuming later with a controller in another state.
    /// Never called in a control step.
    fn save_state(&self) -> Result<Vec<u8>, Box<dyn std::error::Error + Send + Sync>> {
        Err(NO_STATE.into())
    }
    /// Restores a state [`JointController::save_state`] returned ([`crate::Simulation::set_state`]).
    /// The default is an error.
    fn load_state(
        &mut self,
        _state: &[u8],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        Err(NO_STATE.into())
    }
}

/// The error of the default [`JointController::save_state`] and `load_state`.
pub const NO_STATE: &str =
    "the controller does not implement JointController::save_state / load_state";
