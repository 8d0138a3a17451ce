//! Reading a log back: channels and message counts, a channel's JSON messages, attachments and
//! metadata. Files without a summary section (a process killed mid-run) are read linearly up to
//! the last complete record.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use crate::LogError;

/// One channel of a log file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// MCAP channel id.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Schema name (e.g. `foxglove.FrameTransforms`), empty without a schema.
    pub schema_name: String,
    /// Schema encoding (`jsonschema` here).
    pub schema_encoding: String,
    /// Schema text.
    pub schema: String,
    /// Message encoding (`json` here).
    pub message_encoding: String,
    /// Channel metadata.
    pub metadata: BTreeMap<String, String>,
    /// Messages on the channel.
    pub message_count: u64,
}

/// An attachment read back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttachmentRecord {
    /// Name.
    pub name: String,
    /// Media type.
    pub media_type: String,
    /// Log time (ns).
    pub log_time: u64,
    /// Bytes.
    pub data: Vec<u8>,
}

/// A metadata record read back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataRecord {
    /// Name.
    pub name: String,
    /// Key/values.
    pub values: BTreeMap<String, String>,
}

/// A message read back: log time (ns) and the decoded JSON.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonMessage {
    /// Log time in nanoseconds.
    pub log_time: u64,
    /// The message.
    pub value: serde_json::Value,
}

/// An MCAP log loaded into memory.
#[derive(Debug)]
pub struct LogFile {
    path: PathBuf,
    data: Vec<u8>,
    summary: Option<mcap::Summary>,
    channels: Vec<ChannelInfo>,
    attachments: Vec<AttachmentRecord>,
    metadata: Vec<MetadataRecord>,
    truncated: bool,
}

/// The bytes of the log at `path`, which must be a regular file (checked before it is opened:
/// `/dev/zero` or a FIFO given to `coop plot` is refused, not read without end). A log has no
/// size cap (a long run writes a large one); it is read whole.
pub(crate) fn read_log_file(path: &Path) -> std::io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    std::fs::read(path)
}

/// The longest record the reader accepts, inside a chunk or outside: 1 GiB. The mcap crate's
/// high-level readers allocate a record's declared length before reading it, so a damaged length
/// field (found by the reader fuzz test: 7.4e18 bytes, inside a chunk) aborted the process.
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// The record length limit for a file of `len` bytes: 16 times its size (a chunk decompresses to
/// more than it takes), at least 64 MiB, at most [`MAX_CHUNK_BYTES`].
fn record_limit(len: usize) -> usize {
    len.saturating_mul(16)
        .clamp(64 << 20, MAX_CHUNK_BYTES as usize)
}

/// Where the first record (in file order, chunks decompressed) longer than [`record_limit`] is,
/// with why; None when there is none before the end or the first other damage (which the readers
/// report or stop at themselves). A pass of mcap's sans-io reader, which checks every length
/// against the limit before it allocates.
pub(crate) fn implausible_chunk(data: &[u8]) -> Option<(u64, String)> {
    // mcap 0.26's sans-io reader subtracts a record's length from its uncompressed chunk's
    // remaining size without a check (an arithmetic-overflow panic in debug builds, found by the
    // reader fuzz test): a panic in the pass is a damaged file too.
    match std::panic::catch_unwind(|| implausible_chunk_pass(data)) {
        Ok(r) => r,
        Err(_) => Some((0, "a record's length overruns its chunk".into())),
    }
}

fn implausible_chunk_pass(data: &[u8]) -> Option<(u64, String)> {
    match drive(data, |_, _| true) {
        Err((
            pos,
            e @ (mcap::McapError::RecordTooLarge { .. } | mcap::McapError::ChunkTooLarge(_)),
        )) => Some((pos as u64, e.to_string())),
        _ => None,
    }
}

/// Feeds `data` to mcap's sans-io reader (end magic not required, every length checked against
/// [`record_limit`] before it allocates) and calls `on_record` with each record's opcode and body
/// in file order, chunks decompressed, until it returns false or the file ends (`Ok`), or the
/// reader fails (`Err` with the bytes fed so far).
fn drive(
    data: &[u8],
    mut on_record: impl FnMut(u8, &[u8]) -> bool,
) -> Result<(), (usize, mcap::McapError)> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let options = LinearReaderOptions::default()
        .with_skip_end_magic(true)
        .with_record_length_limit(record_limit(data.len()));
    let mut reader = LinearReader::new_with_options(options);
    let mut pos = 0usize;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = need.min(data.len() - pos);
                reader.insert(n).copy_from_slice(&data[pos..pos + n]);
                reader.notify_read(n);
                pos += n;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                if !on_record(opcode, data) {
                    return Ok(());
                }
            }
            Err(e) => return Err((pos, e)),
        }
    }
    Ok(())
}

/// Whether the range `offset .. offset + length` of a summary index lies inside a file of `len`
/// bytes. mcap 0.26's `read::attachment` and `read::metadata` add the two unchecked (an overflow
/// panic in debug builds, a slice panic in release, found by the reader fuzz test), so every
/// index is checked here first.
fn index_in_file(offset: u64, length: u64, len: usize) -> Result<(), ()> {
    match offset.checked_add(length) {
        Some(end) if end <= len as u64 => Ok(()),
        _ => Err(()),
    }
}

/// Calls `f` with every record of `data` in file order, chunks decompressed, each length checked
/// against [`record_limit`] before anything is allocated (mcap's sans-io reader), until `f`
/// returns false, the file ends, or a record is damaged or cut; returns the reader's error in the
/// last two cases (None at a clean end).
pub(crate) fn for_each_record(
    data: &[u8],
    mut f: impl FnMut(mcap::records::Record<'_>) -> bool,
) -> Option<String> {
    // A panic inside the mcap crate's reader (see `implausible_chunk`) ends the pass as damage.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        for_each_record_pass(data, &mut f)
    }))
    .unwrap_or_else(|_| Some("a record's length overruns its chunk".into()))
}

fn for_each_record_pass(
    data: &[u8],
    f: &mut impl FnMut(mcap::records::Record<'_>) -> bool,
) -> Option<String> {
    let mut damage = None;
    let end = drive(data, |opcode, body| {
        match mcap::parse_record(opcode, body) {
            Ok(r) => f(r),
            Err(e) => {
                damage = Some(e.to_string());
                false
            }
        }
    });
    match end {
        Ok(()) => damage,
        Err((_, e)) => Some(e.to_string()),
    }
}

/// Reads the MCAP file at `path` (see [`LogFile`]).
pub fn read(path: impl AsRef<Path>) -> Result<LogFile, LogError> {
    LogFile::open(path)
}

fn channel_info(ch: &mcap::Channel<'_>, count: u64) -> ChannelInfo {
    let (schema_name, schema_encoding, schema) = match &ch.schema {
        Some(s) => (
            s.name.clone(),
            s.encoding.clone(),
            String::from_utf8_lossy(&s.data).into_owned(),
        ),
        None => (String::new(), String::new(), String::new()),
    };
    ChannelInfo {
        id: ch.id,
        topic: ch.topic.clone(),
        schema_name,
        schema_encoding,
        schema,
        message_encoding: ch.message_encoding.clone(),
        metadata: ch.metadata.clone(),
        message_count: count,
    }
}

impl LogFile {
    /// Loads the file and its summary; without a summary, scans it linearly.
    pub fn open(path: impl AsRef<Path>) -> Result<LogFile, LogError> {
        let path = path.as_ref().to_path_buf();
        let data = read_log_file(&path).map_err(|source| LogError::Io {
            action: "read",
            path: path.clone(),
            source,
        })?;
        LogFile::from_bytes(data, path)
    }

    /// Reads a log already in memory (a download, a buffer), as [`LogFile::open`] reads a file:
    /// `path` names it in errors and is what [`LogFile::path`] returns.
    pub fn from_bytes(data: Vec<u8>, path: impl Into<PathBuf>) -> Result<LogFile, LogError> {
        let path = path.into();
        let mcap_err = |action: &str, source| LogError::Mcap {
            action: action.to_string(),
            path: path.clone(),
            source,
        };
        if !data.starts_with(mcap::MAGIC) {
            return Err(mcap_err(
                "checking the start magic",
                mcap::McapError::BadMagic,
            ));
        }
        if let Some((offset, message)) = implausible_chunk(&data) {
            return Err(LogError::Damaged {
                path: path.clone(),
                offset,
                message,
            });
        }
        // A file cut short has no footer: Summary::read then fails or finds nothing.
        // A panic inside the mcap crate's summary reader (offsets from a damaged footer) is a
        // summary that cannot be used, as an error is.
        let summary = std::panic::catch_unwind(|| mcap::Summary::read(&data).ok().flatten())
            .ok()
            .flatten();
        let mut file = LogFile {
            path: path.clone(),
            data,
            summary: None,
            channels: Vec::new(),
            attachments: Vec::new(),
            metadata: Vec::new(),
            truncated: false,
        };
        match summary {
            Some(summary) => {
                let counts = summary
                    .stats
                    .as_ref()
                    .map(|s| s.channel_message_counts.clone())
                    .unwrap_or_default();
                let mut channels: Vec<ChannelInfo> = summary
                    .channels
                    .values()
                    .map(|c| channel_info(c, counts.get(&c.id).copied().unwrap_or(0)))
                    .collect();
                channels.sort_by_key(|c| c.id);
                let len = file.data.len();
                // An index record's range must lie inside the file before it is read.
                let in_file = |what: &str, offset, length| {
                    index_in_file(offset, length, len)
                        .map_err(|_| mcap_err(what, mcap::McapError::BadIndex))
                };
                for index in &summary.attachment_indexes {
                    let what = format!("reading attachment {}", index.name);
                    in_file(&what, index.offset, index.length)?;
                    let a = mcap::read::attachment(&file.data, index)
                        .map_err(|e| mcap_err(&what, e))?;
                    file.attachments.push(AttachmentRecord {
                        name: a.name,
                        media_type: a.media_type,
                        log_time: a.log_time,
                        data: a.data.into_owned(),
                    });
                }
                for index in &summary.metadata_indexes {
                    let what = format!("reading metadata {}", index.name);
                    in_file(&what, index.offset, index.length)?;
                    let m =
                        mcap::read::metadata(&file.data, index).map_err(|e| mcap_err(&what, e))?;
                    file.metadata.push(MetadataRecord {
                        name: m.name,
                        values: m.metadata,
                    });
                }
                file.channels = channels;
                file.summary = Some(summary);
            }
            None => file.scan_linearly(),
        }
        Ok(file)
    }

    /// Reads records from the start up to the first damaged or missing one.
    fn scan_linearly(&mut self) {
        use mcap::records::Record;
        self.truncated = true;
        let mut channels: BTreeMap<u16, ChannelInfo> = BTreeMap::new();
        let mut schemas: BTreeMap<u16, (String, String, String)> = BTreeMap::new();
        let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
        let opts = mcap::read::Options::IgnoreEndMagic.into();
        let Ok(reader) = mcap::read::LinearReader::new_with_options(&self.data, opts) else {
            return;
        };
        let mut visit = |record: Record<'_>,
                         channels: &mut BTreeMap<u16, ChannelInfo>,
                         counts: &mut BTreeMap<u16, u64>| match record {
            Record::Schema { header, data } => {
                schemas.insert(
                    header.id,
                    (
                        header.name,
                        header.encoding,
                        String::from_utf8_lossy(&data).into_owned(),
                    ),
                );
            }
            Record::Channel(c) => {
                let (schema_name, schema_encoding, schema) =
                    schemas.get(&c.schema_id).cloned().unwrap_or_default();
                channels.entry(c.id).or_insert(ChannelInfo {
                    id: c.id,
                    topic: c.topic,
                    schema_name,
                    schema_encoding,
                    schema,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                    message_count: 0,
                });
            }
            Record::Message { header, .. } => *counts.entry(header.channel_id).or_insert(0) += 1,
            Record::Attachment { header, data, .. } => self.attachments.push(AttachmentRecord {
                name: header.name,
                media_type: header.media_type,
                log_time: header.log_time,
                data: data.into_owned(),
            }),
            Record::Metadata(m) => self.metadata.push(MetadataRecord {
                name: m.name,
                values: m.metadata,
            }),
            _ => {}
        };
        for record in reader {
            match record {
                Ok(Record::Chunk { header, data }) => {
                    if !visit_chunk(header, &data, &mut |r| visit(r, &mut channels, &mut counts)) {
                        break;
                    }
                }
                Ok(other) => visit(other, &mut channels, &mut counts),
                Err(_) => break,
            }
        }
        for (id, n) in counts {
            if let Some(c) = channels.get_mut(&id) {
                c.message_count = n;
            }
        }
        self.channels = channels.into_values().collect();
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// True when the file has a summary section (it was finished, normally or on drop).
    pub fn is_complete(&self) -> bool {
        self.summary.is_some()
    }

    /// True when the file had no summary and was read linearly up to its last complete record.
    pub fn is_truncated(&self) -> bool {
        self.truncated
    }

    /// The channels, by channel id.
    pub fn channels(&self) -> &[ChannelInfo] {
        &self.channels
    }

    /// The channel with topic `topic`.
    pub fn channel(&self, topic: &str) -> Option<&ChannelInfo> {
        self.channels.iter().find(|c| c.topic == topic)
    }

    /// Messages per topic.
    pub fn message_counts(&self) -> BTreeMap<String, u64> {
        self.channels
            .iter()
            .map(|c| (c.topic.clone(), c.message_count))
            .collect()
    }

    /// Message time range (first, last) in ns, from the summary statistics (None without them).
    pub fn time_range(&self) -> Option<(u64, u64)> {
        let s = self.summary.as_ref()?.stats.as_ref()?;
        Some((s.message_start_time, s.message_end_time))
    }

    /// Attachments in file order.
    pub fn attachments(&self) -> &[AttachmentRecord] {
        &self.attachments
    }

    /// The first attachment named `name`.
    pub fn attachment(&self, name: &str) -> Option<&AttachmentRecord> {
        self.attachments.iter().find(|a| a.name == name)
    }

    /// Metadata records in file order.
    pub fn metadata(&self) -> &[MetadataRecord] {
        &self.metadata
    }

    /// The first metadata record named `name`.
    pub fn metadata_named(&self, name: &str) -> Option<&MetadataRecord> {
        self.metadata.iter().find(|m| m.name == name)
    }

    /// Calls `f(log_time, bytes)` for every message on `topic`, in file order (log-time order for
    /// our writer). Stops at the first damaged record of a truncated file.
    pub fn for_each_raw(
        &self,
        topic: &str,
        mut f: impl FnMut(u64, &[u8]) -> Result<(), LogError>,
    ) -> Result<(), LogError> {
        let Some(ch) = self.channel(topic) else {
            return Err(LogError::UnknownTopic {
                path: self.path.clone(),
                topic: topic.to_string(),
            });
        };
        let id = ch.id;
        let stream = self.raw_messages(|| format!("reading messages on {topic}"))?;
        for m in stream {
            match m {
                Ok(m) if m.header.channel_id == id => f(m.header.log_time, &m.data)?,
                Ok(_) => {}
                Err(source) if !self.truncated => {
                    return Err(LogError::Mcap {
                        action: format!("reading messages on {topic}"),
                        path: self.path.clone(),
                        source,
                    })
                }
                Err(_) => break,
            }
        }
        Ok(())
    }

    /// The messages of several topics, decoded as JSON, in one pass over the file (cheaper
    /// than one [`LogFile::messages`] call per topic: every call decompresses every chunk).
    pub fn messages_of(
        &self,
        topics: &[&str],
    ) -> Result<BTreeMap<String, Vec<JsonMessage>>, LogError> {
        let mut ids: BTreeMap<u16, &str> = BTreeMap::new();
        for topic in topics {
            let ch = self.channel(topic).ok_or_else(|| LogError::UnknownTopic {
                path: self.path.clone(),
                topic: topic.to_string(),
            })?;
            ids.insert(ch.id, topic);
        }
        let mut out: BTreeMap<String, Vec<JsonMessage>> =
            topics.iter().map(|t| (t.to_string(), Vec::new())).collect();
        let stream = self.raw_messages(|| "reading messages".into())?;
        for m in stream {
            let m = match m {
                Ok(m) => m,
                Err(_) if self.truncated => break,
                Err(source) => {
                    return Err(LogError::Mcap {
                        action: "reading messages".into(),
                        path: self.path.clone(),
                        source,
                    })
                }
            };
            let Some(topic) = ids.get(&m.header.channel_id) else {
                continue;
            };
            let list = out.entry(topic.to_string()).or_default();
            let value = serde_json::from_slice(&m.data).map_err(|source| LogError::BadMessage {
                path: self.path.clone(),
                topic: topic.to_string(),
                index: list.len() as u64,
                log_time: m.header.log_time,
                source,
            })?;
            list.push(JsonMessage {
                log_time: m.header.log_time,
                value,
            });
        }
        Ok(out)
    }

    /// The file's messages in file order (a cut-short file without its end magic); an error names
    /// `action`.
    fn raw_messages(
        &self,
        action: impl FnOnce() -> String,
    ) -> Result<mcap::read::RawMessageStream<'_>, LogError> {
        let opts = if self.truncated {
            mcap::read::Options::IgnoreEndMagic.into()
        } else {
            Default::default()
        };
        mcap::read::RawMessageStream::new_with_options(&self.data, opts).map_err(|source| {
            LogError::Mcap {
                action: action(),
                path: self.path.clone(),
                source,
            }
        })
    }

    /// All messages on `topic`, decoded as JSON.
    pub fn messages(&self, topic: &str) -> Result<Vec<JsonMessage>, LogError> {
        Ok(self
            .messages_as::<serde_json::Value>(topic)?
            .into_iter()
            .map(|(log_time, value)| JsonMessage { log_time, value })
            .collect())
    }

    /// All messages on `topic`, decoded as `T`, with their log times.
    pub fn messages_as<T: DeserializeOwned>(&self, topic: &str) -> Result<Vec<(u64, T)>, LogError> {
        let mut out = Vec::new();
        self.for_each_raw(topic, |log_time, data| {
            let value = serde_json::from_slice(data).map_err(|source| LogError::BadMessage {
                path: self.path.clone(),
                topic: topic.to_string(),
                index: out.len() as u64,
                log_time,
                source,
            })?;
            out.push((log_time, value));
            Ok(())
        })?;
        Ok(out)
    }
}

/// Decompresses one chunk and visits its records; false if the chunk is damaged.
fn visit_chunk(
    header: mcap::records::ChunkHeader,
    data: &[u8],
    visit: &mut dyn FnMut(mcap::records::Record<'_>),
) -> bool {
    let Ok(reader) = mcap::read::ChunkReader::new(header, data) else {
        return false;
    };
    for r in reader {
        match r {
            Ok(r) => visit(r),
            Err(_) => return false,
        }
    }
    true
}
