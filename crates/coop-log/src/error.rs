//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong while writing or reading a coop MCAP log. Every variant names the
/// file and, where there is one, the topic.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file could not be created, written, or read.
    #[error("cannot {action} {path}: {source}")]
    Io {
        /// What was being done ("create", "write", "read", ...).
        action: &'static str,
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A record of the file is damaged in a way that reading it would not survive (a length field
    /// beyond [`crate::MAX_CHUNK_BYTES`]: reading the record would allocate that much).
    #[error("{path}: damaged record (read up to byte {offset}): {message}")]
    Damaged {
        /// The file concerned.
        path: PathBuf,
        /// How far the file had been read when the damage showed.
        offset: u64,
        /// What is wrong.
        message: String,
    },
    /// The mcap crate reported an error.
    #[error("MCAP error in {path} while {action}: {source}")]
    Mcap {
        /// What was being done, naming the topic, attachment or metadata record where there is one.
        action: String,
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: mcap::McapError,
    },
    /// A message could not be serialized to JSON.
    #[error("{path}: cannot serialize a message for topic {topic} to JSON: {source}")]
    Serialize {
        /// The file concerned.
        path: PathBuf,
        /// The channel's topic.
        topic: String,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
    /// A message given to a typed channel had the wrong number of values.
    #[error("{path}: topic {topic}: {source}")]
    Input {
        /// The file concerned.
        path: PathBuf,
        /// The channel's topic.
        topic: String,
        /// What the values are, how many the channel's layout has and how many were given.
        #[source]
        source: coop_linalg::InputError,
    },
    /// A time in seconds could not be turned into a log time (negative, NaN, infinite, or too large).
    #[error("invalid log time {seconds} s (must be finite, >= 0 and < 1.8e10 s)")]
    BadTime {
        /// The offending value.
        seconds: f64,
    },
    /// Something was written after `finish()`.
    #[error("{path}: the log is already finished; cannot {action}")]
    Finished {
        /// The file concerned.
        path: PathBuf,
        /// What was attempted.
        action: String,
    },
    /// A channel's layout, schema or name is unusable.
    #[error("{path}: invalid channel {topic}: {reason}")]
    InvalidChannel {
        /// The file concerned.
        path: PathBuf,
        /// The channel's topic.
        topic: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A channel handle does not belong to this logger.
    #[error("{path}: channel handle #{index} does not belong to this logger")]
    ForeignChannel {
        /// The file concerned.
        path: PathBuf,
        /// The handle's index.
        index: usize,
    },
    /// The file holds no channel with the requested topic.
    #[error("{path}: no channel with topic {topic}")]
    UnknownTopic {
        /// The file concerned.
        path: PathBuf,
        /// The topic asked for.
        topic: String,
    },
    /// A message in the file is not valid JSON, or does not match the type asked for.
    #[error("{path}: message {index} on topic {topic} (log time {log_time} ns) cannot be decoded: {source}")]
    BadMessage {
        /// The file concerned.
        path: PathBuf,
        /// The channel's topic.
        topic: String,
        /// The message's position within its channel, from 0.
        index: u64,
        /// The message's log time.
        log_time: u64,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
}
