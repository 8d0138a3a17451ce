//! coop-log: MCAP logs of coop simulation runs that Foxglove opens directly.
//!
//! - [`Logger`]: a chunked, compressed MCAP writer with JSON messages on JSON-schema channels,
//!   attachments and metadata; it finishes the file (summary section and indexes) on
//!   [`Logger::finish`] or on drop, so a run that fails part-way still leaves a valid file.
//! - [`SignalLayout`] / [`Logger::log_signal`]: numeric channels as plain JSON objects with named
//!   fields (what Foxglove's Plot panel reads best), written without per-message allocation.
//! - [`foxglove`]: Foxglove's `foxglove.FrameTransforms`, `foxglove.Log` and
//!   `foxglove.SceneUpdate` under their exact schema names, for the 3D and Log panels.
//! - [`RunLog`]: the typed channels of a simulation run (object pose and velocity, reference,
//!   tracking error, control wrench and its parts, σ, Θ̂ beside Θ, joint states, grasp and
//!   internal forces, events, transforms of every link and the object).
//! - [`recover`]: an indexed file rebuilt from a log cut short (a killed run).
//! - [`read`]: per-channel message counts, a channel's JSON messages, attachments and metadata.
//!
//! Channels, schemas and topics are documented in docs/mcap.md.

#![warn(missing_docs)]

mod error;
mod export;
pub mod foxglove;
mod layout;
mod reader;
mod recover;
pub mod run;
mod signal;
pub mod topics;
mod writer;

pub use error::LogError;
pub use export::export_csv;
pub use foxglove::{FrameTree, LogLevel, SceneArrow, SceneLayout, Timestamp};
pub use layout::foxglove_layout;
pub use reader::{
    read, AttachmentRecord, ChannelInfo, JsonMessage, LogFile, MetadataRecord, MAX_CHUNK_BYTES,
};
pub use recover::{recover, recovered_path, Recovered};
pub use run::{
    contact_entity, frame_prefix, link_frame, planar_isometry, spatial_pose_fields, ArmSpec,
    ObjectSpace, RunLayout, RunLog, SceneContact, SceneContactMode, CONTACT_ARROW_SCALE,
    ROBOT_DESCRIPTION_SCHEMA, SLIP_COLOR, STICK_COLOR,
};
pub use signal::{SignalChannel, SignalLayout};
pub use writer::{
    time_ns, ChannelId, Compression, Logger, LoggerOptions, Precision, WriteStats,
    MESSAGE_ENCODING, SCHEMA_ENCODING,
};
