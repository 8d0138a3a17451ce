//! The MCAP writer: chunked, compressed, JSON messages on JSON-schema channels, attachments and
//! metadata, finished on `finish()` or on drop.
//!
//! The caller's thread only encodes messages (JSON text, appended to a batch buffer); a writer
//! thread owns the `mcap::Writer` and does the framing, indexing and chunk compression, so that
//! compression runs on another core while the simulation goes on.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;
use std::time::{SystemTime, UNIX_EPOCH};

use serde::Serialize;

use crate::LogError;

/// Message encoding written on every channel (the MCAP well-known name).
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding written for every schema (the MCAP well-known name).
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// MCAP profile written in the header. Empty: the file follows no ROS profile.
pub const PROFILE: &str = "";

/// Size at which a batch of encoded messages is handed to the writer thread.
const BATCH_BYTES: usize = 128 * 1024;
/// Batch buffers in circulation between the caller and the writer thread. They are allocated
/// once; the caller waits for one to come back when the writer falls this far behind, so memory
/// stays bounded and logging never allocates a new one.
const BATCH_POOL: usize = 8;
/// Bytes of the frame header of each message inside a batch: channel index, log time, length.
const FRAME_HEADER: usize = 4 + 8 + 4;

/// Chunk compression. Foxglove (and the official readers) decompress both zstd and lz4.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Zstandard: the smallest files.
    Zstd,
    /// LZ4: faster to write, larger files.
    Lz4,
    /// No compression.
    None,
}

/// How numbers of signal channels are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// The shortest text that reads back as the same f64 (up to 17 significant digits).
    F64,
    /// The shortest text that reads back as the same f32 (up to 9 significant digits, relative
    /// error below 6e-8): about half the bytes, for plotting.
    F32,
}

/// How a [`Logger`] writes its file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoggerOptions {
    /// Chunk compression.
    pub compression: Compression,
    /// Compression level; 0 selects the compressor's default (zstd: 3).
    pub compression_level: u32,
    /// Zstd's own worker threads inside the writer thread (0: none).
    pub compression_threads: u32,
    /// Target uncompressed chunk size in bytes.
    pub chunk_size: u64,
    /// Number text of signal channels ([`crate::SignalChannel`]). Transforms and scene
    /// geometry are always written at [`Precision::F32`] (they are for display).
    pub precision: Precision,
    /// Compute the CRC-32 of every chunk and of the data section. MCAP makes them optional
    /// (0 = not computed; readers then skip the check); the summary section's and the
    /// attachments' CRCs are always written. Off by default: they cost about a third of the
    /// writer thread's time (docs/performance.md).
    pub chunk_crcs: bool,
}

impl Default for LoggerOptions {
    /// Zstd at level 1 (as fast to write as LZ4 here, files a third smaller), 1 MiB chunks,
    /// full f64 precision, no chunk CRCs (see the "MCAP logging" section of
    /// docs/performance.md for the measurements behind the choice).
    fn default() -> Self {
        Self {
            compression: Compression::Zstd,
            compression_level: 1,
            compression_threads: 0,
            chunk_size: 1024 * 1024,
            precision: Precision::F64,
            chunk_crcs: false,
        }
    }
}

/// A handle to a channel registered with [`Logger::add_channel`]. Cheap to copy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ChannelId {
    index: usize,
}

impl ChannelId {
    /// Position of the channel in registration order, from 0.
    pub fn index(&self) -> usize {
        self.index
    }
}

/// What [`Logger::finish`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriteStats {
    /// Messages written, all channels.
    pub messages: u64,
    /// Messages written per topic.
    pub messages_per_topic: BTreeMap<String, u64>,
    /// Channels registered.
    pub channels: usize,
    /// Attachments written.
    pub attachments: u32,
    /// Metadata records written.
    pub metadata: u32,
    /// Chunks written.
    pub chunks: u32,
    /// Size of the finished file in bytes.
    pub file_bytes: u64,
}

/// Converts a time in seconds (simulation time) to an MCAP log time in nanoseconds, rounding to
/// the nearest nanosecond. Errors on NaN, infinities, negative times and times past the u64 range.
pub fn time_ns(seconds: f64) -> Result<u64, LogError> {
    let ns = (seconds * 1e9).round();
    if !(0.0..1.8e19).contains(&ns) {
        return Err(LogError::BadTime { seconds });
    }
    Ok(ns as u64)
}

/// Work for the writer thread, in file order.
enum Command {
    AddChannel {
        topic: String,
        schema_name: String,
        schema: String,
        metadata: BTreeMap<String, String>,
    },
    /// Framed messages: per message channel index (u32), log time (u64), length (u32), bytes.
    Messages(Vec<u8>),
    Attach {
        name: String,
        media_type: String,
        log_time: u64,
        data: Vec<u8>,
    },
    Metadata {
        name: String,
        values: BTreeMap<String, String>,
    },
}

/// Writes one MCAP file: chunked and compressed, JSON messages on JSON-schema channels, plus
/// attachments and metadata records. The summary section (statistics, chunk, attachment and
/// metadata indexes) is written by [`Logger::finish`], or by `Drop` when the logger goes out of
/// scope unfinished (an early error return or a panic unwinding), so the file is always readable
/// and indexed.
///
/// Logging appends the message's JSON to a batch buffer; full batches go to a writer thread,
/// which compresses them into chunks, and come back for reuse. The buffers are allocated once,
/// at creation: logging a message allocates nothing (a test counts), unless one message is
/// larger than a batch. Errors of the writer thread (a full disk) are
/// reported by the next logging call or by `finish()`.
pub struct Logger {
    path: PathBuf,
    topics: Vec<String>,
    /// The JSON Schema of each channel, as registered (same order as `topics`).
    schemas: Vec<serde_json::Value>,
    batch: Vec<u8>,
    commands: Option<SyncSender<Command>>,
    recycled: Receiver<Vec<u8>>,
    thread: Option<JoinHandle<Result<WriteStats, LogError>>>,
    last_log_time: u64,
    /// Messages handed to the writer so far (what [`WriteStats::messages`] will say).
    messages: u64,
    precision: Precision,
    stats: Option<WriteStats>,
    /// Start of the message being encoded: set while an encoder runs, so that a panic inside it
    /// leaves no half-written message behind for `Drop` to flush.
    open_frame: Option<usize>,
}

impl std::fmt::Debug for Logger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Logger")
            .field("path", &self.path)
            .field("topics", &self.topics)
            .field("finished", &self.commands.is_none())
            .finish_non_exhaustive()
    }
}

impl Logger {
    /// Creates (or truncates) `path` and writes the MCAP header, with [`LoggerOptions::default`].
    pub fn create(path: impl AsRef<Path>) -> Result<Logger, LogError> {
        Self::create_with(path, &LoggerOptions::default())
    }

    /// Creates (or truncates) `path` and writes the MCAP header, with the given options.
    pub fn create_with(
        path: impl AsRef<Path>,
        options: &LoggerOptions,
    ) -> Result<Logger, LogError> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|source| LogError::Io {
            action: "create",
            path: path.clone(),
            source,
        })?;
        let compression = match options.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        let write_options = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(concat!("coop-log/", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .compression_level(options.compression_level)
            .compression_threads(options.compression_threads)
            .chunk_size(Some(options.chunk_size.max(1)))
            .calculate_chunk_crcs(options.chunk_crcs)
            .calculate_data_section_crc(options.chunk_crcs)
            // Each chunk is compressed into memory and written whole: with seeking, the mcap
            // writer streams a chunk out behind a placeholder length and seeks back to fill it
            // in, so a run killed mid-chunk (SIGKILL, power loss) left a record whose length the
            // official readers reject (`RecordLengthLimitExceeded`). Now the file is, at any
            // moment, whole records followed by at most one cut one: every complete chunk reads
            // in a streaming reader, and `coop_log::recover` rebuilds an indexed file from them.
            .disable_seeking(true);
        let writer = write_options
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(|source| LogError::Mcap {
                action: "writing the header".into(),
                path: path.clone(),
                source,
            })?;
        let (commands, inbox) = mpsc::sync_channel(BATCH_POOL);
        let (give_back, recycled) = mpsc::sync_channel(BATCH_POOL);
        for _ in 1..BATCH_POOL {
            // Cannot fail: the channel has room for the whole pool.
            let _ = give_back.try_send(Vec::with_capacity(BATCH_BYTES + 4096));
        }
        let thread_path = path.clone();
        let thread = std::thread::Builder::new()
            .name("coop-log writer".into())
            .spawn(move || writer_thread(thread_path, writer, inbox, give_back))
            .map_err(|source| LogError::Io {
                action: "start the writer thread for",
                path: path.clone(),
                source,
            })?;
        Ok(Logger {
            path,
            topics: Vec::new(),
            schemas: Vec::new(),
            batch: Vec::with_capacity(BATCH_BYTES + 4096),
            commands: Some(commands),
            recycled,
            thread: Some(thread),
            last_log_time: 0,
            messages: 0,
            precision: options.precision,
            stats: None,
            open_frame: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The channels registered so far: topic and JSON Schema, in registration order.
    pub fn channels(&self) -> impl Iterator<Item = (&str, &serde_json::Value)> {
        self.topics.iter().map(String::as_str).zip(&self.schemas)
    }

    /// Messages logged so far, all channels: before [`Logger::finish`], the count its
    /// [`WriteStats::messages`] will report (so that a summary written before the end can say it).
    pub fn messages_logged(&self) -> u64 {
        self.messages
    }

    /// True once [`Logger::finish`] has run.
    pub fn is_finished(&self) -> bool {
        self.commands.is_none()
    }

    /// The number precision of signal channels.
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// The topic of a registered channel.
    pub fn topic(&self, channel: ChannelId) -> Option<&str> {
        self.topics.get(channel.index).map(|t| t.as_str())
    }

    /// [`coop_linalg::check_len`] of `got` values given to `channel` against the `expected` of its
    /// layout, as a [`LogError::Input`] naming the file and the topic.
    pub(crate) fn check_len(
        &self,
        channel: ChannelId,
        what: &'static str,
        expected: usize,
        got: usize,
    ) -> Result<(), LogError> {
        coop_linalg::check_len(what, got, expected).map_err(|source| LogError::Input {
            path: self.path.clone(),
            topic: self.topic(channel).unwrap_or("?").to_string(),
            source,
        })
    }

    /// Hands `command` to the writer thread; if that thread has stopped, returns its error.
    fn send(&mut self, command: Command, action: impl FnOnce() -> String) -> Result<(), LogError> {
        if self.commands.is_none() {
            return Err(LogError::Finished {
                path: self.path.clone(),
                action: action(),
            });
        }
        let sent = self
            .commands
            .as_ref()
            .map(|c| c.send(command).is_ok())
            .unwrap_or(false);
        if sent {
            Ok(())
        } else {
            // The writer thread stopped on an error: report it.
            Err(self.join_writer().err().unwrap_or(LogError::Finished {
                path: self.path.clone(),
                action: action(),
            }))
        }
    }

    /// Sends the pending batch, if any, and takes a recycled buffer for the next one.
    fn flush_batch(&mut self) -> Result<(), LogError> {
        if let Some(start) = self.open_frame.take() {
            self.batch.truncate(start);
        }
        if self.batch.is_empty() {
            return Ok(());
        }
        // Wait for a buffer of the pool; if the writer thread has stopped, report its error.
        let next = match self.recycled.recv() {
            Ok(buf) => buf,
            Err(_) => {
                return Err(self.join_writer().err().unwrap_or(LogError::Finished {
                    path: self.path.clone(),
                    action: "log messages".into(),
                }))
            }
        };
        let full = std::mem::replace(&mut self.batch, next);
        self.send(Command::Messages(full), || "log messages".into())
    }

    /// Registers a channel: `topic`, JSON messages, with a JSON Schema named `schema_name`
    /// (`schema` is the schema's JSON text; use Foxglove's exact names, e.g.
    /// `foxglove.FrameTransforms`, for Foxglove's panels to recognise the messages).
    pub fn add_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> Result<ChannelId, LogError> {
        self.add_channel_with_metadata(topic, schema_name, schema, &BTreeMap::new())
    }

    /// Like [`Logger::add_channel`], with channel metadata (key/value strings stored in the
    /// channel record, e.g. the joint names of a joint-state channel).
    pub fn add_channel_with_metadata(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<ChannelId, LogError> {
        let invalid = |reason: String| LogError::InvalidChannel {
            path: self.path.clone(),
            topic: topic.to_string(),
            reason,
        };
        if topic.is_empty() {
            return Err(invalid("empty topic".into()));
        }
        if schema_name.is_empty() {
            return Err(invalid("empty schema name".into()));
        }
        if self.topics.iter().any(|t| t == topic) {
            return Err(invalid("topic registered twice".into()));
        }
        if self.topics.len() >= usize::from(u16::MAX) - 1 {
            return Err(invalid("too many channels".into()));
        }
        let parsed = match serde_json::from_str::<serde_json::Value>(schema) {
            Ok(v @ serde_json::Value::Object(_)) => v,
            Ok(_) => return Err(invalid("the JSON Schema is not a JSON object".into())),
            Err(e) => return Err(invalid(format!("the JSON Schema is not valid JSON: {e}"))),
        };
        self.flush_batch()?;
        self.send(
            Command::AddChannel {
                topic: topic.to_string(),
                schema_name: schema_name.to_string(),
                schema: schema.to_string(),
                metadata: metadata.clone(),
            },
            || format!("register channel {topic}"),
        )?;
        self.topics.push(topic.to_string());
        self.schemas.push(parsed);
        Ok(ChannelId {
            index: self.topics.len() - 1,
        })
    }

    /// Logs `message` (any serde-serializable value) on `channel` at log time `log_time_ns`.
    pub fn log<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        message: &T,
    ) -> Result<(), LogError> {
        let mut failure = None;
        self.log_encoded(channel, log_time_ns, |buf| {
            if let Err(e) = serde_json::to_writer(&mut *buf, message) {
                failure = Some(e);
            }
        })?;
        match failure {
            None => Ok(()),
            Some(source) => Err(LogError::Serialize {
                path: self.path.clone(),
                topic: self.topic(channel).unwrap_or("?").to_string(),
                source,
            }),
        }
    }

    /// Logs prepared message bytes (already JSON-encoded) on `channel` at `log_time_ns`.
    pub fn log_bytes(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        data: &[u8],
    ) -> Result<(), LogError> {
        self.log_encoded(channel, log_time_ns, |buf| buf.extend_from_slice(data))
    }

    /// Logs a message that `encode` appends to the logger's batch buffer (it must only append).
    /// The way to write JSON by hand without allocating. If `encode` leaves nothing, no message
    /// is written.
    pub fn log_encoded(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(), LogError> {
        if channel.index >= self.topics.len() {
            return Err(LogError::ForeignChannel {
                path: self.path.clone(),
                index: channel.index,
            });
        }
        if self.commands.is_none() {
            return Err(LogError::Finished {
                path: self.path.clone(),
                action: format!("log on {}", self.topics[channel.index]),
            });
        }
        let start = self.batch.len();
        self.batch
            .extend_from_slice(&(channel.index as u32).to_le_bytes());
        self.batch.extend_from_slice(&log_time_ns.to_le_bytes());
        self.batch.extend_from_slice(&[0; 4]);
        self.open_frame = Some(start);
        encode(&mut self.batch);
        self.open_frame = None;
        let len = self.batch.len() - start - FRAME_HEADER;
        if len == 0 || len > u32::MAX as usize {
            self.batch.truncate(start);
            return Ok(());
        }
        self.batch[start + 12..start + 16].copy_from_slice(&(len as u32).to_le_bytes());
        self.last_log_time = self.last_log_time.max(log_time_ns);
        self.messages += 1;
        if self.batch.len() >= BATCH_BYTES {
            self.flush_batch()?;
        }
        Ok(())
    }

    /// Writes an attachment (a URDF, the scenario file, ...) with the given media type
    /// (e.g. `application/xml`, `application/toml`, `application/json`).
    pub fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<(), LogError> {
        self.flush_batch()?;
        let log_time = self.last_log_time;
        self.send(
            Command::Attach {
                name: name.to_string(),
                media_type: media_type.to_string(),
                log_time,
                data: data.to_vec(),
            },
            || format!("attach {name}"),
        )
    }

    /// Reads the file at `file` and writes it as an attachment named `name`.
    pub fn attach_file(
        &mut self,
        name: &str,
        media_type: &str,
        file: impl AsRef<Path>,
    ) -> Result<(), LogError> {
        let data = std::fs::read(file.as_ref()).map_err(|source| LogError::Io {
            action: "read the attachment",
            path: file.as_ref().to_path_buf(),
            source,
        })?;
        self.attach(name, media_type, &data)
    }

    /// Writes a metadata record: a name and string key/values.
    pub fn add_metadata(
        &mut self,
        name: &str,
        values: &BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        self.flush_batch()?;
        self.send(
            Command::Metadata {
                name: name.to_string(),
                values: values.clone(),
            },
            || format!("write metadata {name}"),
        )
    }

    /// Writes a metadata record from a JSON object (e.g. a run summary): each top-level key
    /// becomes a metadata key; strings are stored as they are, other values as their JSON text.
    /// A value that is not an object is stored under the key `value`.
    pub fn add_metadata_json(
        &mut self,
        name: &str,
        value: &serde_json::Value,
    ) -> Result<(), LogError> {
        let to_text = |v: &serde_json::Value| match v {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        let values: BTreeMap<String, String> = match value {
            serde_json::Value::Object(map) => {
                map.iter().map(|(k, v)| (k.clone(), to_text(v))).collect()
            }
            other => BTreeMap::from([("value".to_string(), to_text(other))]),
        };
        self.add_metadata(name, &values)
    }

    /// Stops the writer thread and returns what it reports.
    fn join_writer(&mut self) -> Result<WriteStats, LogError> {
        self.commands = None;
        match self.thread.take() {
            Some(handle) => match handle.join() {
                Ok(result) => result,
                Err(_) => Err(LogError::Finished {
                    path: self.path.clone(),
                    action: "finish: the writer thread panicked".into(),
                }),
            },
            None => Err(LogError::Finished {
                path: self.path.clone(),
                action: "finish (an earlier finish failed)".into(),
            }),
        }
    }

    /// Finishes the file: writes the pending messages, closes the open chunk, writes the summary
    /// section (schemas, channels, statistics, chunk/attachment/metadata indexes) and the
    /// footer, and flushes it to disk. Later calls return the same statistics; logging after it
    /// is an error.
    pub fn finish(&mut self) -> Result<WriteStats, LogError> {
        if let Some(stats) = &self.stats {
            return Ok(stats.clone());
        }
        let flushed = self.flush_batch();
        let joined = self.join_writer();
        let stats = match (flushed, joined) {
            (_, Err(e)) | (Err(e), _) => return Err(e),
            (Ok(()), Ok(stats)) => stats,
        };
        self.stats = Some(stats.clone());
        Ok(stats)
    }
}

impl Drop for Logger {
    /// Finishes the file if [`Logger::finish`] was not called (an error return or a panic
    /// unwinding), so that it still has its summary section and is readable.
    fn drop(&mut self) {
        if self.commands.is_some() {
            let _ = self.finish();
        }
    }
}

/// The writer thread: turns commands into MCAP records, then finishes the file when the logger
/// hangs up. After an error it drops further work but still finishes the file.
fn writer_thread(
    path: PathBuf,
    mut writer: mcap::Writer<BufWriter<File>>,
    inbox: Receiver<Command>,
    give_back: SyncSender<Vec<u8>>,
) -> Result<WriteStats, LogError> {
    let mut channels: Vec<(u16, u32)> = Vec::new();
    let mut topics: Vec<String> = Vec::new();
    let mut first_error: Option<LogError> = None;
    let mcap_err = |action: String, source| LogError::Mcap {
        action,
        path: path.clone(),
        source,
    };
    for command in inbox.iter() {
        if first_error.is_some() {
            continue;
        }
        let result = match command {
            Command::AddChannel {
                topic,
                schema_name,
                schema,
                metadata,
            } => writer
                .add_schema(&schema_name, SCHEMA_ENCODING, schema.as_bytes())
                .and_then(|sid| writer.add_channel(sid, &topic, MESSAGE_ENCODING, &metadata))
                .map(|id| {
                    channels.push((id, 0));
                    topics.push(topic.clone());
                })
                .map_err(|e| mcap_err(format!("registering channel {topic}"), e)),
            Command::Messages(batch) => {
                let r = write_batch(&mut writer, &mut channels, &batch)
                    .map_err(|(i, e)| mcap_err(format!("writing a message on {}", topics[i]), e));
                let mut batch = batch;
                batch.clear();
                let _ = give_back.try_send(batch);
                r
            }
            Command::Attach {
                name,
                media_type,
                log_time,
                data,
            } => writer
                .attach(&mcap::Attachment {
                    log_time,
                    create_time: now_ns(),
                    name: name.clone(),
                    media_type,
                    data: std::borrow::Cow::Owned(data),
                })
                .map_err(|e| mcap_err(format!("writing attachment {name}"), e)),
            Command::Metadata { name, values } => writer
                .write_metadata(&mcap::records::Metadata {
                    name: name.clone(),
                    metadata: values,
                })
                .map_err(|e| mcap_err(format!("writing metadata {name}"), e)),
        };
        if let Err(e) = result {
            first_error = Some(e);
        }
    }
    // Finish whatever was written, even after an error, so the file keeps its index.
    let finished = writer.finish();
    let file = writer.into_inner();
    let flushed = file.into_inner().map_err(|e| e.into_error());
    if let Some(e) = first_error {
        return Err(e);
    }
    let summary = finished.map_err(|e| mcap_err("writing the summary section".into(), e))?;
    let file = flushed.map_err(|source| LogError::Io {
        action: "flush",
        path: path.clone(),
        source,
    })?;
    let file_bytes = file
        .metadata()
        .map_err(|source| LogError::Io {
            action: "stat",
            path: path.clone(),
            source,
        })?
        .len();
    let st = summary.stats.unwrap_or_default();
    let messages_per_topic = channels
        .iter()
        .zip(&topics)
        .map(|((id, _), topic)| {
            let n = st.channel_message_counts.get(id).copied().unwrap_or(0);
            (topic.clone(), n)
        })
        .collect();
    Ok(WriteStats {
        messages: st.message_count,
        messages_per_topic,
        channels: channels.len(),
        attachments: st.attachment_count,
        metadata: st.metadata_count,
        chunks: st.chunk_count,
        file_bytes,
    })
}

/// Writes the framed messages of one batch; on error returns the channel index concerned.
fn write_batch(
    writer: &mut mcap::Writer<BufWriter<File>>,
    channels: &mut [(u16, u32)],
    batch: &[u8],
) -> Result<(), (usize, mcap::McapError)> {
    let mut rest = batch;
    while rest.len() >= FRAME_HEADER {
        let index = u32::from_le_bytes([rest[0], rest[1], rest[2], rest[3]]) as usize;
        let mut t = [0u8; 8];
        t.copy_from_slice(&rest[4..12]);
        let log_time = u64::from_le_bytes(t);
        let len = u32::from_le_bytes([rest[12], rest[13], rest[14], rest[15]]) as usize;
        let end = (FRAME_HEADER + len).min(rest.len());
        let data = &rest[FRAME_HEADER..end];
        rest = &rest[end..];
        let Some((id, sequence)) = channels.get_mut(index) else {
            continue;
        };
        let header = mcap::records::MessageHeader {
            channel_id: *id,
            sequence: *sequence,
            log_time,
            publish_time: log_time,
        };
        *sequence = sequence.wrapping_add(1);
        writer
            .write_to_known_channel(&header, data)
            .map_err(|e| (index, e))?;
    }
    Ok(())
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos().min(u128::from(u64::MAX)) as u64)
        .unwrap_or(0)
}
