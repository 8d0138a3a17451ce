//! Errors of the `coop` binary, printed for a person on stderr.
use thiserror::Error;

/// Anything that makes a `coop` command fail.
#[derive(Debug, Error)]
pub enum CliError {
    /// Loading the URDF chain failed.
    #[error(transparent)]
    Urdf(#[from] coop_dynamics::UrdfError),
    /// An algorithm rejected its inputs.
    #[error(transparent)]
    Dynamics(#[from] coop_dynamics::DynamicsError),
    /// An entry of a comma-separated list is not a number.
    #[error("{arg}: entry {index} ('{text}') is not a number")]
    NotANumber {
        /// The option, e.g. "--q".
        arg: &'static str,
        /// 0-based index of the entry.
        index: usize,
        /// The text found.
        text: String,
    },
    /// An entry of a comma-separated list is NaN or infinite.
    #[error("{arg}: entry {index} is not finite ({value})")]
    NotFinite {
        /// The option.
        arg: &'static str,
        /// 0-based index of the entry.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A list has the wrong number of entries.
    #[error("{arg} has {got} values, expected {expected} ({what})")]
    WrongLength {
        /// The option.
        arg: &'static str,
        /// Number of entries given.
        got: usize,
        /// Number expected.
        expected: usize,
        /// What the expected count is, e.g. "one per joint of base_link → tool: joint1, joint2".
        what: String,
    },
    /// A numeric option is out of range.
    #[error("{arg}: {message}")]
    BadOption {
        /// The option.
        arg: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A computed quantity is not finite although every input was: the chain's inertial
    /// parameters are too large for f64 (they overflow when summed or multiplied by lever arms).
    #[error("{what} is not finite: the inertial parameters overflow f64; the links with the largest ones: {links}")]
    Overflow {
        /// Which outputs (`M`, `C`, `G`, `tau`, `jacobian`, `pose`).
        what: String,
        /// The links with the largest |mass|, |m c| or |I| entries, with that value.
        links: String,
    },
    /// Writing the output failed.
    #[error("cannot write output: {0}")]
    Output(std::io::Error),
    /// stdout was closed by the reader (e.g. `| head`): not an error for the user.
    #[error("broken pipe")]
    BrokenPipe,
}
