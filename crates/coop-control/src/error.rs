//! Typed errors of the controllers, observers, gains and trajectories.

use coop_linalg::InputError;
use thiserror::Error;

/// A gain or option that fails validation; `gain` is the dotted path of the field
/// (e.g. `ftismc.switching.c`).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GainError {
    /// The gain is NaN or infinite.
    #[error("gain `{gain}` is not finite ({value})")]
    NonFinite {
        /// Dotted path of the gain.
        gain: &'static str,
        /// The offending value.
        value: f64,
    },
    /// The gain must be strictly positive.
    #[error("gain `{gain}` must be > 0, got {value}")]
    NotPositive {
        /// Dotted path of the gain.
        gain: &'static str,
        /// The offending value.
        value: f64,
    },
    /// The gain must be non-negative.
    #[error("gain `{gain}` must be >= 0, got {value}")]
    Negative {
        /// Dotted path of the gain.
        gain: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A fractional-power exponent outside the open interval (0, 1).
    #[error("exponent `{gain}` must lie in (0, 1), got {value}")]
    ExponentOutOfRange {
        /// Dotted path of the exponent.
        gain: &'static str,
        /// The offending value.
        value: f64,
    },
    /// β of the differentiator (25) outside (0.5, 1), so that β2 = 2β − 1 is not in (0, 1).
    #[error("`{gain}` must lie in (0.5, 1) so that beta2 = 2*beta - 1 is in (0, 1), got {value}")]
    BetaOutOfRange {
        /// Dotted path of β.
        gain: &'static str,
        /// The offending value.
        value: f64,
    },
    /// The differentiator matrix A = [[-k1, 1], [-k2, 0]] of eq. (26) is not Hurwitz.
    #[error("differentiator gains `{gain}` give a non-Hurwitz A = [[-k1, 1], [-k2, 0]] (k1 = {k1}, k2 = {k2}); need k1 > 0 and k2 > 0")]
    NonHurwitz {
        /// Dotted path of the gain pair.
        gain: &'static str,
        /// k1 as given.
        k1: f64,
        /// k2 as given.
        k2: f64,
    },
}

/// Errors of one control step.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    /// An input (state, reference or model, e.g. `state.velocity`, `model.omega`) holds NaN or an
    /// infinity: [`InputError::NotFinite`] with the flat (column-major) index of the first bad
    /// element.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The control period is not a positive finite number.
    #[error("control period dt = {dt} must be finite and > 0")]
    BadTimeStep {
        /// The offending period.
        dt: f64,
    },
    /// A diagonal entry of Ω is not positive (Ω of a physical system is positive definite).
    #[error("model.omega[({index}, {index})] = {value} is not positive: not an inertia")]
    NonPositiveInertia {
        /// Row/column of the entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Ω of the coupled model (eq. 16) cannot be inverted.
    #[error("the coupled inertia Omega is singular or badly conditioned")]
    SingularInertia,
    /// A computed signal came out NaN or infinite (the state is left unchanged).
    #[error("controller `{controller}` produced a non-finite `{signal}`")]
    NonFiniteOutput {
        /// Controller name.
        controller: &'static str,
        /// Which internal signal.
        signal: &'static str,
    },
    /// An `ErrorKinematics` whose tangent block does not fit in the dimension.
    #[error("tangent block at offset {offset} does not fit in dimension {dim}")]
    InvalidTangentBlock {
        /// The block's first row/column.
        offset: usize,
        /// The dimension d.
        dim: usize,
    },
    /// Gains failed validation.
    #[error(transparent)]
    Gain(#[from] GainError),
    /// A controller state (a snapshot of a run) that does not fit the controller, or a controller
    /// that cannot save or restore its state.
    #[error("controller `{controller}` state: {message}")]
    State {
        /// Controller name.
        controller: &'static str,
        /// What is wrong.
        message: String,
    },
}

/// Errors building or sampling a reference trajectory.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TrajectoryError {
    /// A number in the trajectory config is NaN or infinite.
    #[error("trajectory field `{field}` is not finite")]
    NonFinite {
        /// Field name.
        field: &'static str,
    },
    /// A field that must be positive (radius ≥ 0, durations > 0) is not.
    #[error("trajectory field `{field}` = {value} is out of range ({reason})")]
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// Value given.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// The two in-plane axes of a spatial circle are parallel or zero.
    #[error("circle plane axes `axis_u` and `axis_v` are zero or parallel")]
    DegeneratePlane,
    /// A waypoint trajectory with no segments.
    #[error("waypoint trajectory has no segments")]
    NoSegments,
    /// The time at which a sample was requested is NaN or infinite.
    #[error("trajectory sampled at non-finite time {t}")]
    NonFiniteTime {
        /// Requested time.
        t: f64,
    },
}
