//! Export of a run log's signal channels to CSV, for users who plot elsewhere (`coop export`).
//!
//! One file per signal channel (every channel whose schema is a `coop.*` JSON schema; the
//! Foxglove channels `/tf`, `/scene` and `/events` are nested records, not columns, and the robot
//! descriptions are text), named after
//! its topic (`/arms/left/joint_state` → `arms_left_joint_state.csv`). The first column is the log
//! time `t` in s, then one column per number field in the channel's own order, named by its path
//! (`position.joint1`). A field a message lacks is an empty cell.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::error::LogError;
use crate::reader::{ChannelInfo, LogFile};

/// Writes one CSV per signal channel of `log` into `dir` (created; files of the same names are
/// replaced) and returns the files written, in topic order.
pub fn export_csv(log: &LogFile, dir: &Path) -> Result<Vec<PathBuf>, LogError> {
    let channels: Vec<&ChannelInfo> = log
        .channels()
        .iter()
        .filter(|c| c.schema_name.starts_with("coop.") && c.schema_encoding == "jsonschema")
        .collect();
    std::fs::create_dir_all(dir).map_err(|source| LogError::Io {
        action: "create the directory",
        path: dir.to_path_buf(),
        source,
    })?;
    let topics: Vec<&str> = channels.iter().map(|c| c.topic.as_str()).collect();
    let messages = log.messages_of(&topics)?;
    let mut files = Vec::with_capacity(channels.len());
    for c in channels {
        let schema: Value =
            serde_json::from_str(&c.schema).map_err(|e| LogError::InvalidChannel {
                path: log.path().to_path_buf(),
                topic: c.topic.clone(),
                reason: format!("the JSON Schema is not valid JSON: {e}"),
            })?;
        let mut columns = Vec::new();
        number_fields(&schema, &mut Vec::new(), &mut columns);
        let path = dir.join(format!("{}.csv", file_stem(&c.topic)));
        let rows = messages.get(&c.topic).map(Vec::as_slice).unwrap_or(&[]);
        write_csv(&path, &columns, rows).map_err(|source| LogError::Io {
            action: "write",
            path: path.clone(),
            source,
        })?;
        files.push(path);
    }
    Ok(files)
}

/// The number fields of a JSON schema as paths, in the schema's `required` order (which is the
/// order coop-log writes the fields in).
pub(crate) fn number_fields(schema: &Value, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match schema.get("type").and_then(Value::as_str) {
        Some("number") => out.push(prefix.clone()),
        Some("object") => {
            let names = schema.get("required").and_then(Value::as_array);
            for name in names.into_iter().flatten().filter_map(Value::as_str) {
                if let Some(sub) = schema.get("properties").and_then(|p| p.get(name)) {
                    prefix.push(name.to_string());
                    number_fields(sub, prefix, out);
                    prefix.pop();
                }
            }
        }
        _ => {}
    }
}

/// `/arms/left/joint_state` → `arms_left_joint_state`.
fn file_stem(topic: &str) -> String {
    let s: String = topic
        .trim_start_matches('/')
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "channel".into()
    } else {
        s
    }
}

fn write_csv(
    path: &Path,
    columns: &[Vec<String>],
    rows: &[crate::reader::JsonMessage],
) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    write!(w, "t")?;
    for c in columns {
        write!(w, ",{}", c.join("."))?;
    }
    writeln!(w)?;
    for m in rows {
        // Nanoseconds as seconds with all nine decimals: exact, and the same text every time.
        write!(
            w,
            "{}.{:09}",
            m.log_time / 1_000_000_000,
            m.log_time % 1_000_000_000
        )?;
        for c in columns {
            let v = c.iter().try_fold(&m.value, |v, k| v.get(k));
            match v.and_then(Value::as_f64) {
                Some(x) => write!(w, ",{x}")?,
                None => write!(w, ",")?,
            }
        }
        writeln!(w)?;
    }
    w.flush()
}
