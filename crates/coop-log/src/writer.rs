//! The MCAP writer: chunked, compressed, JSON messages on JSON-schema channels, attachments and
//! metadata, finished on `finish()` or on drop.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::Serialize;

use crate::LogError;

/// Message encoding written on every channel (the MCAP well-known name).
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding written for every schema (the MCAP well-known name).
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// MCAP profile written in the header. Empty: the file follows no ROS profile.
pub const PROFILE: &str = "";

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

/// How a [`Logger`] writes its file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoggerOptions {
    /// Chunk compression.
    pub compression: Compression,
    /// Compression level; 0 selects the compressor's default (zstd: 3).
    pub compression_level: u32,
    /// Zstd worker threads. 0 compresses on the logging thread; 1 or more hand chunks to worker
    /// threads so compression overlaps with the caller's work.
    pub compression_threads: u32,
    /// Target uncompressed chunk size in bytes.
    pub chunk_size: u64,
}

impl Default for LoggerOptions {
    /// Zstd at its default level with one worker thread and 1 MiB chunks (see docs/mcap.md and the
    /// "MCAP logging" section of docs/performance.md for the measurements behind the choice).
    fn default() -> Self {
        Self {
            compression: Compression::Zstd,
            compression_level: 0,
            compression_threads: 1,
            chunk_size: 1024 * 1024,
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

#[derive(Debug)]
struct ChannelEntry {
    topic: String,
    mcap_id: u16,
    sequence: u32,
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
    if !(ns.is_finite() && ns >= 0.0 && ns < 1.8e19) {
        return Err(LogError::BadTime { seconds });
    }
    Ok(ns as u64)
}

/// Writes one MCAP file: chunked and compressed, JSON messages on JSON-schema channels, plus
/// attachments and metadata records. The summary section (statistics, chunk, attachment and
/// metadata indexes) is written by [`Logger::finish`], or by `Drop` when the logger goes out of
/// scope unfinished (an early error return or a panic unwinding), so the file is always readable
/// and indexed.
///
/// Logging reuses one internal buffer: after the first message on each channel no call allocates
/// beyond what the mcap crate does to grow its chunk buffer.
pub struct Logger {
    path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: Vec<ChannelEntry>,
    buf: Vec<u8>,
    last_log_time: u64,
    stats: Option<WriteStats>,
}

impl std::fmt::Debug for Logger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Logger")
            .field("path", &self.path)
            .field("channels", &self.channels)
            .field("finished", &self.writer.is_none())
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
            .chunk_size(Some(options.chunk_size.max(1)));
        let writer = write_options
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(|source| LogError::Mcap {
                action: "writing the header".into(),
                path: path.clone(),
                source,
            })?;
        Ok(Logger {
            path,
            writer: Some(writer),
            channels: Vec::new(),
            buf: Vec::with_capacity(4096),
            last_log_time: 0,
            stats: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// True once [`Logger::finish`] has run.
    pub fn is_finished(&self) -> bool {
        self.writer.is_none()
    }

    /// The topic of a registered channel.
    pub fn topic(&self, channel: ChannelId) -> Option<&str> {
        self.channels.get(channel.index).map(|c| c.topic.as_str())
    }

    fn writer(
        &mut self,
        action: impl FnOnce() -> String,
    ) -> Result<&mut mcap::Writer<BufWriter<File>>, LogError> {
        match self.writer.as_mut() {
            Some(w) => Ok(w),
            None => Err(LogError::Finished {
                path: self.path.clone(),
                action: action(),
            }),
        }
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
        if self.channels.iter().any(|c| c.topic == topic) {
            return Err(invalid("topic registered twice".into()));
        }
        match serde_json::from_str::<serde_json::Value>(schema) {
            Ok(serde_json::Value::Object(_)) => {}
            Ok(_) => return Err(invalid("the JSON Schema is not a JSON object".into())),
            Err(e) => return Err(invalid(format!("the JSON Schema is not valid JSON: {e}"))),
        }
        let path = self.path.clone();
        let writer = self.writer(|| format!("register channel {topic}"))?;
        let mcap_err = |source| LogError::Mcap {
            action: format!("registering channel {topic}"),
            path: path.clone(),
            source,
        };
        let schema_id = writer
            .add_schema(schema_name, SCHEMA_ENCODING, schema.as_bytes())
            .map_err(mcap_err)?;
        let mcap_id = writer
            .add_channel(schema_id, topic, MESSAGE_ENCODING, metadata)
            .map_err(mcap_err)?;
        self.channels.push(ChannelEntry {
            topic: topic.to_string(),
            mcap_id,
            sequence: 0,
        });
        Ok(ChannelId {
            index: self.channels.len() - 1,
        })
    }

    /// Logs `message` (any serde-serializable value) on `channel` at log time `log_time_ns`.
    pub fn log<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        message: &T,
    ) -> Result<(), LogError> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        let result = match serde_json::to_writer(&mut buf, message) {
            Ok(()) => self.write_message(channel, log_time_ns, &buf),
            Err(source) => Err(LogError::Serialize {
                path: self.path.clone(),
                topic: self.topic(channel).unwrap_or("?").to_string(),
                source,
            }),
        };
        self.buf = buf;
        result
    }

    /// Logs prepared message bytes (already JSON-encoded) on `channel` at `log_time_ns`.
    pub fn log_bytes(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        data: &[u8],
    ) -> Result<(), LogError> {
        self.write_message(channel, log_time_ns, data)
    }

    /// Logs a message that `encode` writes into the logger's reusable buffer (which it receives
    /// empty). The way to write JSON by hand without allocating.
    pub fn log_encoded(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(), LogError> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        encode(&mut buf);
        let result = self.write_message(channel, log_time_ns, &buf);
        self.buf = buf;
        result
    }

    fn write_message(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        data: &[u8],
    ) -> Result<(), LogError> {
        let Some(entry) = self.channels.get_mut(channel.index) else {
            return Err(LogError::ForeignChannel {
                path: self.path.clone(),
                index: channel.index,
            });
        };
        let header = mcap::records::MessageHeader {
            channel_id: entry.mcap_id,
            sequence: entry.sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        entry.sequence = entry.sequence.wrapping_add(1);
        let Some(writer) = self.writer.as_mut() else {
            return Err(LogError::Finished {
                path: self.path.clone(),
                action: format!("log on {}", self.channels[channel.index].topic),
            });
        };
        writer
            .write_to_known_channel(&header, data)
            .map_err(|source| LogError::Mcap {
                action: format!(
                    "writing a message on {}",
                    self.channels[channel.index].topic
                ),
                path: self.path.clone(),
                source,
            })?;
        self.last_log_time = self.last_log_time.max(log_time_ns);
        Ok(())
    }

    /// Writes an attachment (a URDF, the scenario file, ...) with the given media type
    /// (e.g. `application/xml`, `application/toml`, `application/json`).
    pub fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<(), LogError> {
        let log_time = self.last_log_time;
        let path = self.path.clone();
        let writer = self.writer(|| format!("attach {name}"))?;
        writer
            .attach(&mcap::Attachment {
                log_time,
                create_time: now_ns(),
                name: name.to_string(),
                media_type: media_type.to_string(),
                data: std::borrow::Cow::Borrowed(data),
            })
            .map_err(|source| LogError::Mcap {
                action: format!("writing attachment {name}"),
                path,
                source,
            })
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
        let path = self.path.clone();
        let writer = self.writer(|| format!("write metadata {name}"))?;
        writer
            .write_metadata(&mcap::records::Metadata {
                name: name.to_string(),
                metadata: values.clone(),
            })
            .map_err(|source| LogError::Mcap {
                action: format!("writing metadata {name}"),
                path,
                source,
            })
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

    /// Finishes the file: closes the open chunk, writes the summary section (schemas, channels,
    /// statistics, chunk/attachment/metadata indexes) and the footer, and flushes it to disk.
    /// Later calls return the same statistics; logging after it is an error.
    pub fn finish(&mut self) -> Result<WriteStats, LogError> {
        if let Some(stats) = &self.stats {
            return Ok(stats.clone());
        }
        let Some(mut writer) = self.writer.take() else {
            return Err(LogError::Finished {
                path: self.path.clone(),
                action: "finish (an earlier finish failed)".into(),
            });
        };
        let summary = writer.finish().map_err(|source| LogError::Mcap {
            action: "writing the summary section".into(),
            path: self.path.clone(),
            source,
        })?;
        let mut file = writer.into_inner();
        file.flush().map_err(|source| LogError::Io {
            action: "flush",
            path: self.path.clone(),
            source,
        })?;
        let file = file.into_inner().map_err(|e| LogError::Io {
            action: "flush",
            path: self.path.clone(),
            source: e.into_error(),
        })?;
        let file_bytes = file
            .metadata()
            .map_err(|source| LogError::Io {
                action: "stat",
                path: self.path.clone(),
                source,
            })?
            .len();
        let st = summary.stats.unwrap_or_default();
        let messages_per_topic = self
            .channels
            .iter()
            .map(|c| {
                let n = st
                    .channel_message_counts
                    .get(&c.mcap_id)
                    .copied()
                    .unwrap_or(0);
                (c.topic.clone(), n)
            })
            .collect();
        let stats = WriteStats {
            messages: st.message_count,
            messages_per_topic,
            channels: self.channels.len(),
            attachments: st.attachment_count,
            metadata: st.metadata_count,
            chunks: st.chunk_count,
            file_bytes,
        };
        self.stats = Some(stats.clone());
        Ok(stats)
    }
}

impl Drop for Logger {
    /// Finishes the file if [`Logger::finish`] was not called (an error return or a panic
    /// unwinding), so that it still has its summary section and is readable.
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = self.finish();
        }
    }
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos().min(u128::from(u64::MAX)) as u64)
        .unwrap_or(0)
}
