//! The controller interface and the named internal signals every controller exposes for logging.

use nalgebra::SVector;

use crate::error::ControlError;
use crate::model::CoupledModel;
use crate::pose::{ObjectState, PoseSpace, ReferenceSample};
use crate::snapshot::{push, StateReader};

/// Number of logged signals (length of [`SIGNAL_NAMES`]).
pub const SIGNAL_COUNT: usize = 14;

/// Names of the fields of [`Signals`], in the order [`Signals::values`] returns them.
pub const SIGNAL_NAMES: [&str; SIGNAL_COUNT] = [
    "e",
    "e_dot",
    "s",
    "sigma",
    "z1",
    "z2",
    "alpha1",
    "alpha1_dot",
    "theta_hat",
    "u0",
    "us",
    "ud",
    "u",
    "alpha1_dot_analytic",
];

/// Internal signals of the last step, all d-vectors (zeros where a controller has no such signal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signals<const D: usize> {
    /// Tracking error e = x0 − x0d (tangent space for spatial objects).
    pub e: SVector<f64, D>,
    /// ė.
    pub e_dot: SVector<f64, D>,
    /// s = ė + λe (eq. 30).
    pub s: SVector<f64, D>,
    /// Integral sliding variable σ (eq. 32); σ = 0 at the first sample.
    pub sigma: SVector<f64, D>,
    /// Backstepping z1 = e (eq. 42).
    pub z1: SVector<f64, D>,
    /// Backstepping z2 = ė − α1 (eq. 45, in error coordinates).
    pub z2: SVector<f64, D>,
    /// Virtual control α1 in error coordinates, `−κ1 z1 − l1 z1^[γ2]` (the paper's α1 (44) minus ẋ0d).
    pub alpha1: SVector<f64, D>,
    /// The α̇1 the controller used (Levant estimate or regularised analytic), error coordinates.
    pub alpha1_dot: SVector<f64, D>,
    /// Disturbance estimate Θ̂ (eq. 28), velocity coordinates.
    pub theta_hat: SVector<f64, D>,
    /// Nominal control u0 (eq. 49 corrected).
    pub u0: SVector<f64, D>,
    /// Switching term us (eq. 40 with Ω on every term).
    pub us: SVector<f64, D>,
    /// Disturbance compensation ud = −Ω Θ̂ (eq. 36).
    pub ud: SVector<f64, D>,
    /// Total wrench u.
    pub u: SVector<f64, D>,
    /// The regularised analytic α̇1, always computed (for comparison with the Levant estimate).
    pub alpha1_dot_analytic: SVector<f64, D>,
}

impl<const D: usize> Default for Signals<D> {
    fn default() -> Self {
        let z = SVector::zeros();
        Self {
            e: z,
            e_dot: z,
            s: z,
            sigma: z,
            z1: z,
            z2: z,
            alpha1: z,
            alpha1_dot: z,
            theta_hat: z,
            u0: z,
            us: z,
            ud: z,
            u: z,
            alpha1_dot_analytic: z,
        }
    }
}

impl<const D: usize> Signals<D> {
    /// References to the signals, in the order of [`SIGNAL_NAMES`].
    pub fn values(&self) -> [&SVector<f64, D>; SIGNAL_COUNT] {
        [
            &self.e,
            &self.e_dot,
            &self.s,
            &self.sigma,
            &self.z1,
            &self.z2,
            &self.alpha1,
            &self.alpha1_dot,
            &self.theta_hat,
            &self.u0,
            &self.us,
            &self.ud,
            &self.u,
            &self.alpha1_dot_analytic,
        ]
    }

    /// Appends every signal to a state ([`Controller::save_state`]), in the order of
    /// [`SIGNAL_NAMES`].
    pub fn save(&self, out: &mut Vec<f64>) {
        for v in self.values() {
            push(out, v);
        }
    }

    /// Reads the signals [`Signals::save`] wrote.
    pub fn load(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError> {
        for v in [
            &mut self.e,
            &mut self.e_dot,
            &mut self.s,
            &mut self.sigma,
            &mut self.z1,
            &mut self.z2,
            &mut self.alpha1,
            &mut self.alpha1_dot,
            &mut self.theta_hat,
            &mut self.u0,
            &mut self.us,
            &mut self.ud,
            &mut self.u,
            &mut self.alpha1_dot_analytic,
        ] {
            *v = r.vector()?;
        }
        Ok(())
    }

    /// `(name, value)` pairs for loggers, without allocation.
    pub fn named(&self) -> impl Iterator<Item = (&'static str, &SVector<f64, D>)> {
        SIGNAL_NAMES.into_iter().zip(self.values())
    }
}

/// An object-space controller, called once per control period.
///
/// `P` is the object's configuration space (`Vector3<f64>` planar, `Isometry3<f64>` spatial) and `D`
/// its dimension. Implementations keep their state internally (reset-able, `Clone`), do not allocate
/// in `step`, and return an error — leaving their state untouched — for NaN/∞ in any input.
pub trait Controller<P: PoseSpace<D>, const D: usize> {
    /// Short name for logs (`ftismc`, `pd_g`, `ctc`, …).
    fn name(&self) -> &'static str;

    /// Forgets all state (σ integral, s(0), differentiators, observer); the next step is a first sample.
    fn reset(&mut self);

    /// One control step at time `t` for the period `dt`: returns the object wrench u (held over `dt`).
    fn step(
        &mut self,
        t: f64,
        dt: f64,
        state: &ObjectState<P, D>,
        reference: &ReferenceSample<P, D>,
        model: &CoupledModel<D>,
    ) -> Result<SVector<f64, D>, ControlError>;

    /// The internal signals of the last step.
    fn signals(&self) -> &Signals<D>;

    /// Names of the controller's own logged signals, one number each (a run's MCAP log carries
    /// them on `/controller/signals`); none by default.
    fn signal_names(&self) -> Vec<String> {
        Vec::new()
    }

    /// The values of those signals at the last step, in the order of
    /// [`Controller::signal_names`].
    fn signal_values(&self) -> &[f64] {
        &[]
    }

    /// Appends the controller's internal state — everything its following steps depend on (σ
    /// integral, differentiators, observer, the signals of the last step) — to `out`, for a
    /// snapshot of a run (coop-sim's `Simulation::state`). `false` when the controller cannot
    /// snapshot its state (the default): a snapshot of a run with it is then refused, not taken
    /// without it. Not called in a control step.
    fn save_state(&self, _out: &mut Vec<f64>) -> bool {
        false
    }

    /// Restores a state [`Controller::save_state`] wrote (of a controller of the same kind and
    /// gains). The default refuses ([`ControlError::State`]).
    fn load_state(&mut self, _state: &[f64]) -> Result<(), ControlError> {
        Err(ControlError::State {
            controller: self.name(),
            message: "the controller does not implement Controller::load_state".into(),
        })
    }
}
