//! What can go wrong in a sweep, and the limits its errors name (the bottom of `sweep`: every
//! other part uses it).

use std::path::PathBuf;

use coop_scenario::SweepFileError;
use coop_sim::ScenarioError;

/// Most runs a sweep may expand to (guards memory against a typo'd grid).
pub const MAX_RUNS: usize = 10_000_000;

/// Most worker threads a sweep starts (`--jobs`): far beyond any machine's cores, far below what
/// exhausts the threads a process may have.
pub const MAX_JOBS: usize = 1024;

/// What can go wrong in a sweep (single runs failing are rows, not errors).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A file could not be read or written.
    #[error("{what} `{}`: {source}", path.display())]
    Io {
        /// What the file is.
        what: &'static str,
        /// The path.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The sweep file is malformed or names a bad key or value.
    #[error("{}:{line}: {key}{message}", file.display(), key = if key.is_empty() { String::new() } else { format!("key `{key}`: ") })]
    File {
        /// The sweep file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// Dotted key (empty for the whole file).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The scenario cannot be loaded with the sweep's `[set]` keys.
    #[error("{}: scenario: {source}", file.display())]
    Scenario {
        /// The sweep file.
        file: PathBuf,
        /// The loader's error.
        #[source]
        source: ScenarioError,
    },
    /// `--shard` or the shard environment variables are malformed.
    #[error("shard: {0}")]
    Shard(String),
    /// The output directory holds another sweep, or shards do not fit together.
    #[error("{}: {message}", path.display())]
    Mismatch {
        /// The directory or file.
        path: PathBuf,
        /// What does not match.
        message: String,
    },
    /// Another coop sweep is running into the same output directory (or the same part of it).
    #[error("{}: {message}", path.display())]
    Locked {
        /// The output directory.
        path: PathBuf,
        /// Who holds it.
        message: String,
    },
    /// `jobs` is more worker threads than [`MAX_JOBS`].
    #[error("--jobs {jobs}: at most {MAX_JOBS} worker threads (0: one per core)")]
    Jobs {
        /// The jobs asked for.
        jobs: usize,
    },
    /// results.csv could not be read or written.
    #[error("{}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The csv crate's message.
        message: String,
    },
}

impl From<SweepFileError> for SweepError {
    fn from(e: SweepFileError) -> SweepError {
        match e {
            SweepFileError::Io { path, source } => SweepError::Io {
                what: "cannot read sweep file",
                path,
                source,
            },
            SweepFileError::File {
                file,
                line,
                key,
                message,
            } => SweepError::File {
                file,
                line,
                key,
                message,
            },
        }
    }
}
