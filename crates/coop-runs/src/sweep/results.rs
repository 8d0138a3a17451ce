//! What a sweep leaves on disk: the results.csv columns and rows, the manifest `sweep.json`, and
//! the atomic writes, CSV reading and file names that the runs and the merge share.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

use super::error::SweepError;
use super::plan::{RunSpec, Sweep};

/// Columns of results.csv taken from summary.json, in order (docs/sweeps.md). Every scalar field of
/// the summary except `scenario_file` and `mcap` (paths of where it ran) and `realtime_factor`
/// (`duration_s / wall_time_s`): all of them, bar `wall_time_s`, are the same whatever the jobs and
/// shards.
pub const SUMMARY_COLUMNS: &[&str] = &[
    "ok",
    "reason",
    "rms_error_norm_position",
    "max_error_norm_position",
    "final_error_norm_position",
    "settling_time_s",
    "observer_relative_rms_error",
    "observer_relative_rms_error_lumped",
    "control_chatter",
    "max_abs_joint_torque",
    "max_internal_force",
    "max_constraint_violation",
    "max_velocity_violation",
    "saturated_steps",
    "duration_s",
    "control_steps",
    "plant_evaluations",
    "wall_time_s",
    "scenario",
    "controller",
    "controller_kind",
    "observer",
    "plant",
    "integrator",
    "substeps",
    "object_model",
    "requested_duration_s",
    "control_period_s",
    "settling_tolerance_m",
    "mcap_messages",
];

/// A cell of results.csv for a TOML value (`[a, b]` for arrays).
pub fn toml_cell(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::Array(a) => format!(
            "[{}]",
            a.iter().map(toml_cell).collect::<Vec<_>>().join(", ")
        ),
        other => other.to_string(),
    }
}

fn json_cell(v: Option<&serde_json::Value>) -> String {
    match v {
        None | Some(serde_json::Value::Null) => String::new(),
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(serde_json::Value::Number(n)) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.to_string(),
            (_, Some(i), _) => i.to_string(),
            (_, _, Some(f)) => format!("{f}"),
            _ => n.to_string(),
        },
        Some(other) => other.to_string(),
    }
}

impl Sweep {
    /// The header of results.csv: `run`, the swept keys, `seed`, then [`SUMMARY_COLUMNS`] (less any
    /// named like a swept key, e.g. `controller`, whose value the swept column already has).
    pub fn columns(&self) -> Vec<String> {
        let swept = self.swept_keys();
        let mut c = vec!["run".to_string()];
        c.extend(swept.iter().cloned());
        c.push("seed".into());
        c.extend(
            SUMMARY_COLUMNS
                .iter()
                .filter(|s| !swept.iter().any(|k| k == *s))
                .map(|s| s.to_string()),
        );
        c
    }

    /// The results.csv row of a run from its summary.json text (a summary, or `{ok, reason}` for a
    /// run that could not be set up).
    pub fn row(&self, run: &RunSpec, summary: &serde_json::Value) -> Vec<String> {
        let swept = self.swept_keys();
        let mut row = vec![run.id.clone()];
        row.extend(run.values.iter().map(|(_, v)| toml_cell(v)));
        row.push(run.seed.to_string());
        for c in SUMMARY_COLUMNS
            .iter()
            .filter(|s| !swept.iter().any(|k| k == *s))
        {
            row.push(json_cell(summary.get(*c)));
        }
        row
    }
}

pub(super) fn io<'a>(
    what: &'static str,
    path: &'a Path,
) -> impl FnOnce(std::io::Error) -> SweepError + 'a {
    move |source| SweepError::Io {
        what,
        path: path.to_path_buf(),
        source,
    }
}

/// `.<name>.<pid>-<n>.tmp`: unique per process and per call, so that threads (or processes)
/// writing the same file at once never share a scratch file (the last rename wins, each with a
/// complete file).
pub(super) fn scratch_name(name: &str) -> String {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    format!(".{name}.{}-{n}.tmp", std::process::id())
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename, so that
/// `path` is either absent or complete.
pub(super) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(scratch_name(&name));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp).map_err(io("cannot write", &tmp))?;
        f.write_all(bytes).map_err(io("cannot write", &tmp))?;
        f.sync_all().map_err(io("cannot write", &tmp))?;
        std::fs::rename(&tmp, path).map_err(io("cannot write", path))
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// The manifest `DIR/sweep.json`: the sweep's fingerprint, its inputs' content hashes, its size
/// and how its run ids are made.
pub(super) fn manifest(sweep: &Sweep) -> serde_json::Value {
    let inputs: Vec<serde_json::Value> = sweep
        .inputs
        .iter()
        .map(|(f, h)| serde_json::json!({ "file": f.display().to_string(), "hash": h }))
        .collect();
    serde_json::json!({
        "sweep": sweep.path.display().to_string(),
        "fingerprint": sweep.fingerprint,
        "runs": sweep.total,
        "grid_points": sweep.points,
        "samples": sweep.samples,
        "sampled": sweep.sampled(),
        "inputs": inputs,
        "columns": sweep.columns(),
    })
}

/// Results files a sweep leaves in `out` (results.csv, results.shard-I-of-N.csv).
pub(super) fn results_files(out: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(out) else {
        return Vec::new();
    };
    entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            let n = p.file_name().map(|n| n.to_string_lossy().into_owned());
            n.is_some_and(|n| n == "results.csv" || shard_of_name(&n).is_some())
        })
        .collect()
}

fn csv_err(path: &Path) -> impl Fn(csv::Error) -> SweepError + '_ {
    move |e| SweepError::Csv {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes a results file (atomically).
pub fn write_csv(path: &Path, header: &[String], rows: &[&[String]]) -> Result<(), SweepError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(csv_err(path))?;
    for r in rows {
        w.write_record(*r).map_err(csv_err(path))?;
    }
    let bytes = w.into_inner().map_err(|e| SweepError::Csv {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(path, &bytes)
}

/// Reads a results file: its header and rows.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), SweepError> {
    let mut r = csv::Reader::from_path(path).map_err(csv_err(path))?;
    let header = r
        .headers()
        .map_err(csv_err(path))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        rows.push(
            rec.map_err(csv_err(path))?
                .iter()
                .map(str::to_string)
                .collect(),
        );
    }
    Ok((header, rows))
}

pub(super) fn read_manifest(dir: &Path) -> Result<serde_json::Value, SweepError> {
    let path = dir.join("sweep.json");
    let text = std::fs::read_to_string(&path).map_err(io("cannot read sweep manifest", &path))?;
    serde_json::from_str(&text).map_err(|e| SweepError::Mismatch {
        path,
        message: format!("not a sweep manifest ({e})"),
    })
}

/// `results.shard-I-of-N.csv` → (I, N).
pub(super) fn shard_of_name(name: &str) -> Option<(usize, usize)> {
    let rest = name.strip_prefix("results.shard-")?.strip_suffix(".csv")?;
    let (i, n) = rest.split_once("-of-")?;
    Some((i.parse().ok()?, n.parse().ok()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every scalar field of summary.json is a column or deliberately left out; a field added to
    /// `Summary` fails this until it is sorted into one or the other.
    #[test]
    fn summary_columns_cover_the_scalar_fields() {
        let left_out = ["scenario_file", "mcap", "realtime_factor"];
        // Fields that are null in a blank summary but scalar when set.
        let optional_scalars = [
            "settling_time_s",
            "final_error_norm_position",
            "observer",
            "observer_relative_rms_error",
            "observer_relative_rms_error_lumped",
            "reason",
            "mcap",
        ];
        // Null in a blank summary and lists or objects when set.
        let optional_lists = [
            "gains",
            "final_error",
            "observer_rms_error",
            "observer_rms_error_lumped",
            "max_abs_sigma",
            "max_abs_sigma_first_second",
        ];
        let v = serde_json::to_value(coop_sim::metrics::Summary::blank()).unwrap();
        for (k, val) in v.as_object().unwrap() {
            let scalar = match val {
                serde_json::Value::Null => {
                    assert!(
                        optional_scalars.contains(&k.as_str())
                            || optional_lists.contains(&k.as_str()),
                        "new optional summary field `{k}`: scalar or list?"
                    );
                    optional_scalars.contains(&k.as_str())
                }
                serde_json::Value::Array(_) | serde_json::Value::Object(_) => false,
                _ => true,
            };
            let listed = SUMMARY_COLUMNS.contains(&k.as_str());
            if scalar {
                assert!(
                    listed || left_out.contains(&k.as_str()),
                    "scalar `{k}` is not a column"
                );
            } else {
                assert!(!listed, "`{k}` is not a scalar");
            }
        }
        for c in SUMMARY_COLUMNS {
            assert!(v.get(*c).is_some(), "column `{c}` is no summary field");
        }
    }
}
