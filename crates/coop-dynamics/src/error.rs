//! Typed errors.
use thiserror::Error;

/// Errors raised while building a chain from a URDF.
#[derive(Debug, Error)]
pub enum UrdfError {
    /// Placeholder variant; the implementation adds one variant per failure, naming link/joint.
    #[error("{0}")]
    Other(String),
}

/// Errors raised by the algorithms on bad inputs.
#[derive(Debug, Error)]
pub enum DynamicsError {
    /// An input vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    WrongLength {
        /// Which input ("q", "qd", "qdd", "tau").
        what: &'static str,
        /// Its length.
        got: usize,
        /// The chain's dof.
        expected: usize,
    },
    /// An input holds NaN or an infinite value.
    #[error("{what}[{index}] is not finite ({value})")]
    NotFinite {
        /// Which input.
        what: &'static str,
        /// Index of the bad entry.
        index: usize,
        /// The value.
        value: f64,
    },
}
