//! Typed errors of the simulator.
use std::path::PathBuf;

use thiserror::Error;

/// Errors raised while reading a scenario file.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// A file (scenario, include, URDF, object) could not be read.
    #[error("cannot read {what} `{}`: {source}", path.display())]
    Io {
        /// What the file is ("scenario", "include", "URDF", ...).
        what: &'static str,
        /// The path as resolved.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax error, unknown key or wrong type, with its place in the file.
    #[error("{}:{line}:{column}: key `{key}`: {message}", file.display())]
    Toml {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Dotted key at that place (table header plus key).
        key: String,
        /// What went wrong (the toml crate's message).
        message: String,
    },
    /// A required key is missing after all includes are merged.
    #[error("{}: missing key `{key}` (also not in any included file)", file.display())]
    Missing {
        /// The top scenario file.
        file: PathBuf,
        /// The dotted key.
        key: String,
    },
    /// A value is present and well-typed but impossible (negative duration, unknown arm, ...).
    #[error("{}: `{key}`: {message}", file.display())]
    Invalid {
        /// The file the value comes from.
        file: PathBuf,
        /// The dotted key.
        key: String,
        /// Why it is rejected.
        message: String,
    },
    /// An override (a `KEY=VALUE` text, a sweep's keys) names no key of the scenario, has
    /// the wrong type or is malformed; `origin` says where it was given.
    #[error("{origin}: key `{key}`: {message}")]
    Override {
        /// Where the override comes from (`--set KEY=VALUE`, or a sweep file and line).
        origin: String,
        /// The dotted key.
        key: String,
        /// What went wrong (the same message a scenario file gets for that key).
        message: String,
    },
    /// Includes form a cycle.
    #[error("{}: include cycle through `{}`", file.display(), again.display())]
    IncludeCycle {
        /// The including file.
        file: PathBuf,
        /// The file included twice.
        again: PathBuf,
    },
}

/// Errors of setting up or running a simulation.
#[derive(Debug, Error)]
pub enum SimError {
    /// The scenario file is bad.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A configuration value is impossible (found while building the simulation).
    #[error("configuration: {0}")]
    Config(String),
    /// A URDF could not be loaded into a chain.
    #[error("arm `{arm}`: URDF `{}`: {source}", path.display())]
    Urdf {
        /// Arm name.
        arm: String,
        /// URDF path.
        path: PathBuf,
        /// The dynamics crate's error.
        #[source]
        source: coop_dynamics::UrdfError,
    },
    /// An arm's URDF file could not be read.
    #[error("arm `{arm}`: cannot read URDF `{}` (key arms.urdf, relative to the file that names it): {source}", path.display())]
    UrdfFile {
        /// Arm name.
        arm: String,
        /// URDF path.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A dynamics algorithm rejected its input (non-finite state, ...).
    #[error("dynamics of arm `{arm}`: {source}")]
    Dynamics {
        /// Arm name.
        arm: String,
        /// The dynamics crate's error.
        #[source]
        source: coop_dynamics::DynamicsError,
    },
    /// Inverse kinematics found no configuration placing an arm on its grasp.
    #[error("arm `{arm}` cannot reach its grasp `{grasp}` at the start pose: {detail}")]
    Unreachable {
        /// Arm name.
        arm: String,
        /// Grasp name.
        grasp: String,
        /// Residual or reason.
        detail: String,
    },
    /// The start pose puts a joint outside its URDF position limits (no start guess of the inverse
    /// kinematics found joints inside them).
    #[error("arm `{arm}` joint `{joint}` would start at {value:.4}, outside its URDF limits [{}, {}] (inverse kinematics from {guesses} start guesses, angles wrapped by whole turns, found no start inside them); set arms.initial_joints to joints inside the limits near the grasp, or move the arm's base_position or the reference", coop_system::fmt_limit(*lower), coop_system::fmt_limit(*upper))]
    OutsideJointLimits {
        /// Arm name.
        arm: String,
        /// Joint name (URDF).
        joint: String,
        /// The joint's value at the start (rad or m).
        value: f64,
        /// URDF lower limit.
        lower: Option<f64>,
        /// URDF upper limit.
        upper: Option<f64>,
        /// Start guesses tried.
        guesses: usize,
    },
    /// An arm is at (or numerically near) a singular configuration.
    #[error("arm `{arm}` is singular at t = {t:.4} s (smallest singular value {sigma_min:.3e} < {threshold:.1e})")]
    Singular {
        /// Arm name.
        arm: String,
        /// Time.
        t: f64,
        /// Smallest singular value of its grasp Jacobian rows.
        sigma_min: f64,
        /// Configured bound.
        threshold: f64,
    },
    /// The simulated state became non-finite or exceeded the divergence bound.
    #[error("diverged: {0}")]
    Diverged(String),
    /// The cooperative-system model or the constrained plant rejected a state or a setting.
    #[error("{context}: {source}")]
    System {
        /// Where (e.g. "nominal model", "constrained plant").
        context: String,
        /// coop-system's error.
        #[source]
        source: coop_system::SystemError,
    },
    /// The controller failed.
    #[error("controller: {0}")]
    Control(String),
    /// The run stopped early (singularity, divergence, controller failure, interrupt); the
    /// simulation's summary says so too (ok = false, reason).
    #[error("the run stopped at t = {t:.3} s: {reason}")]
    Stopped {
        /// Simulated time reached, s.
        t: f64,
        /// Why.
        reason: String,
    },
    /// Writing the log or the summary failed.
    #[error("output: {0}")]
    Output(String),
    /// A run log's inputs cannot be extracted or re-run (`coop run --from`).
    #[error("{}: {message}", file.display())]
    Inputs {
        /// The log.
        file: std::path::PathBuf,
        /// What is missing or refused.
        message: String,
    },
    /// An input vector handed to a step (joint states, the object state, torques) has the wrong
    /// length or a non-finite entry: the shared input check's error.
    #[error(transparent)]
    Input(#[from] coop_linalg::InputError),
}
