//! Errors of the `coop` binary, printed for a person on stderr: one enum for every command, so that
//! `main` tells a closed stdout from a failure, and picks the exit status, in one match.
use std::path::PathBuf;

use coop_dynamics::InputError;
use coop_runs::sweep::SweepError;
use coop_sim::{ScenarioError, SimError};
use thiserror::Error;

use crate::kinds::WrongKind;

/// Anything that makes a `coop` command fail.
#[derive(Debug, Error)]
pub enum CliError {
    /// An input file of the wrong kind (a run log given as a scenario, ...).
    #[error(transparent)]
    WrongKind(#[from] WrongKind),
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
    /// A comma-separated list has an entry that is NaN or infinite, or the wrong number of entries
    /// (the shared check; its `what` is the option).
    #[error("{}", list_message(.source, .expected))]
    List {
        /// The check that failed.
        source: InputError,
        /// What the expected count is, e.g. "one per joint of base_link → tool: joint1, joint2".
        expected: String,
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

    // `coop run` and `coop check`.
    /// The scenario could not be loaded, built or written.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The scenario did not load (`coop ros`).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A command-line value is refused (by the check its scenario key has).
    #[error("{flag}: {message}")]
    Flag {
        /// The flag.
        flag: &'static str,
        /// Why.
        message: String,
    },
    /// The output directory holds a previous run and `--force` was not given.
    #[error(
        "{dir} holds a previous run ({file}): pass --force to replace it, or choose another --out"
    )]
    PreviousRun {
        /// The output directory.
        dir: String,
        /// The file found there.
        file: &'static str,
    },
    /// SIGINT or SIGTERM stopped the run; the log and the summary (ok = false, reason
    /// "interrupted") were still finished. The exit status is 128 + the signal (130, 143).
    #[error("interrupted by signal {signal} at t = {t:.3} s; the log and the summary are complete (summary: {summary})")]
    RunInterrupted {
        /// The signal number (SIGINT 2, SIGTERM 15).
        signal: i32,
        /// Time reached.
        t: f64,
        /// Path of summary.json.
        summary: String,
    },
    /// The SIGINT/SIGTERM handlers could not be installed (`coop run`, `coop ros`).
    #[error("cannot install the SIGINT/SIGTERM handlers: {0}")]
    Signal(std::io::Error),
    /// The run started but stopped early (`ok: false` in the summary, which is still written).
    #[error("the run stopped at t = {t:.3} s: {reason} (summary: {summary})")]
    Stopped {
        /// Time reached.
        t: f64,
        /// Why.
        reason: String,
        /// Path of summary.json.
        summary: String,
    },
    /// The checks of `coop check` found problems (listed on stdout).
    #[error("{file}: {count} problem(s); the first: {first}")]
    Problems {
        /// The scenario file.
        file: String,
        /// How many.
        count: usize,
        /// The first problem.
        first: String,
    },

    // `coop sweep`.
    /// The sweep file, the output directory or the shards are bad.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// Ctrl-C (or SIGTERM) stopped the sweep before every run was done.
    #[error("interrupted: {done} of {total} runs done (in {out}); run the same command again to do the other {left}")]
    SweepInterrupted {
        /// Runs done (this time or before).
        done: usize,
        /// Runs of this shard.
        total: usize,
        /// Runs left.
        left: usize,
        /// The output directory.
        out: String,
    },
    /// The sweep's signal handler could not be installed.
    #[error("cannot handle Ctrl-C: {0}")]
    SweepSignal(std::io::Error),

    // `coop plot`, `coop export`, `coop log`.
    /// Reading a log or drawing a figure failed.
    #[error(transparent)]
    Plot(#[from] coop_plot::PlotError),
    /// A sweep's results.csv could not be drawn.
    #[error(transparent)]
    Results(#[from] coop_plot::ResultsError),
    /// A run log could not be read, exported or recovered.
    #[error(transparent)]
    Log(#[from] coop_log::LogError),
    /// Options that do not go together (`--x`/`--y` missing for a results.csv, or given for
    /// run logs), or an option out of range (`coop ros`).
    #[error("{0}")]
    Usage(String),

    // `coop ros`.
    /// The node could not start, or stopped on an error (after publishing the safe command).
    #[error("{0}")]
    Ros(String),

    // `coop inspect`.
    /// The URDF could not be read or parsed.
    #[error("cannot read the URDF `{}`: {message}", path.display())]
    UrdfRead {
        /// The file.
        path: PathBuf,
        /// urdf-rs's message.
        message: String,
    },
    /// A link named on the command line is not in the URDF.
    #[error("{option} {link}: no link of that name in `{}` (links: {available})", path.display())]
    UnknownLink {
        /// `--base` or `--tip`.
        option: &'static str,
        /// The name given.
        link: String,
        /// The file.
        path: PathBuf,
        /// The links it has.
        available: String,
    },

    // `coop bench scaling`.
    /// A ring did not generate, load or run.
    #[error("ring of {arms} {kind} arms: {source}")]
    Ring {
        /// Planar or spatial.
        kind: &'static str,
        /// m.
        arms: usize,
        /// Why.
        source: Box<SimError>,
    },
}

impl CliError {
    /// The exit status: 128 + the signal for an interrupted run (130 for SIGINT, 143 for
    /// SIGTERM, as a shell reports a process the signal ended), 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::RunInterrupted { signal, .. } => (128 + signal).clamp(0, 255) as u8,
            _ => 1,
        }
    }
}

/// The text of [`CliError::List`]: `--q: entry 1 is not finite (NaN)`, or
/// `--q has 1 values, expected 2 (one per joint …)`.
fn list_message(source: &InputError, expected: &str) -> String {
    match *source {
        InputError::NotFinite { what, index, value } => {
            format!("{what}: entry {index} is not finite ({value})")
        }
        InputError::WrongLength {
            what,
            got,
            expected: n,
        } => format!("{what} has {got} values, expected {n} ({expected})"),
    }
}
