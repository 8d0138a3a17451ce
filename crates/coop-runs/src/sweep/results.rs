//! What a sweep leaves on disk: the results.csv columns and rows, the manifest `sweep.json`, and
//! the atomic writes, CSV reading and file names that the runs and the merge share.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

use std::sync::OnceLock;

use serde::de::{Deserialize, Deserializer, MapAccess, Visitor};
use serde::Serialize;

use super::error::SweepError;
use super::plan::{RunSpec, Sweep};
use coop_scenario::ScenarioValue;
use coop_sim::metrics::ContactSummary;
use coop_sim::Summary;

/// Summary fields that are no column of results.csv: `scenario_file` and `mcap` (paths of where
/// the run ran) and `realtime_factor` (`duration_s / wall_time_s`).
pub const LEFT_OUT: &[&str] = &["scenario_file", "mcap", "realtime_factor"];

/// The columns that lead the summary's: whether the run reached its end, and why not.
const FIRST: &[&str] = &["ok", "reason"];

/// A summary with every optional part present (each `Option` field set, the contact grasps'
/// fields included), so that its serialisation names every field a run's summary.json can hold.
/// An `Option` field added to [`Summary`] and not set here stays null and fails the unit test
/// `every_summary_field_is_sorted` until it is.
fn every_field_present() -> Summary {
    Summary {
        gains: serde_json::json!({}),
        settling_time_s: Some(0.0),
        final_error: Some(Vec::new()),
        final_error_norm_position: Some(0.0),
        observer: Some(String::new()),
        observer_rms_error: Some(Vec::new()),
        observer_relative_rms_error: Some(0.0),
        observer_rms_error_lumped: Some(Vec::new()),
        observer_relative_rms_error_lumped: Some(0.0),
        max_abs_sigma: Some(Vec::new()),
        max_abs_sigma_first_second: Some(Vec::new()),
        reason: Some(String::new()),
        mcap: Some(String::new()),
        contact: Some(ContactSummary {
            max_slip_distance: Vec::new(),
            slip_time: 0.0,
            min_friction_margin: Some(0.0),
            contact_lost: Some(0.0),
        }),
        max_qp_solve_us: Some(0.0),
        joint_limit_time: Some(0.0),
        qp_infeasible_steps: Some(0),
        ..Summary::blank()
    }
}

/// The top-level keys of a JSON object in the order they are written (serde_json's `Map` sorts
/// them unless its `preserve_order` feature is on), with their values.
struct OrderedFields(Vec<(String, serde_json::Value)>);

impl<'de> Deserialize<'de> for OrderedFields {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Fields;
        impl<'de> Visitor<'de> for Fields {
            type Value = OrderedFields;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<OrderedFields, A::Error> {
                let mut v = Vec::new();
                while let Some(entry) = map.next_entry::<String, serde_json::Value>()? {
                    v.push(entry);
                }
                Ok(OrderedFields(v))
            }
        }
        d.deserialize_map(Fields)
    }
}

/// The fields of [`every_field_present`]'s summary.json, in [`Summary`]'s field order (the
/// contact fields where `contact` is declared).
fn summary_fields() -> Vec<(String, serde_json::Value)> {
    let text = serde_json::to_string(&every_field_present()).unwrap_or_default();
    serde_json::from_str::<OrderedFields>(&text).map_or_else(|_| Vec::new(), |f| f.0)
}

/// The columns of results.csv taken from summary.json (docs/sweeps.md), derived from
/// [`Summary`]: `ok` and `reason`, then every other field whose value is a scalar (a number, a
/// string or a boolean; not a list or an object) in field order, less [`LEFT_OUT`]. A field that
/// only some runs have (the contact grasps', the QP's, `joint_limit_time`) is a column in every
/// sweep, empty where a run's summary lacks it.
pub fn summary_columns() -> &'static [String] {
    static COLUMNS: OnceLock<Vec<String>> = OnceLock::new();
    COLUMNS.get_or_init(|| {
        let scalars: Vec<String> = summary_fields()
            .into_iter()
            .filter(|(k, v)| {
                !LEFT_OUT.contains(&k.as_str())
                    && !matches!(
                        v,
                        serde_json::Value::Null
                            | serde_json::Value::Array(_)
                            | serde_json::Value::Object(_)
                    )
            })
            .map(|(k, _)| k)
            .collect();
        FIRST
            .iter()
            .map(|s| s.to_string())
            .chain(scalars.into_iter().filter(|k| !FIRST.contains(&k.as_str())))
            .collect()
    })
}

/// A cell of results.csv for a swept value (`[a, b]` for arrays): [`ScenarioValue::cell`].
pub fn toml_cell(v: &ScenarioValue) -> String {
    v.cell()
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

/// A run's summary.json as a sweep writes and reads it: the run's [`Summary`], or the
/// `{ok, reason}` of a run that could not be set up or panicked.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum RunSummary {
    /// The run ran (to its end or not: [`Summary::ok`]).
    Ran(Box<Summary>),
    /// The run could not start.
    Failed {
        /// Always false.
        ok: bool,
        /// Why.
        reason: String,
    },
}

impl RunSummary {
    /// A run that could not start, and why.
    pub fn failed(reason: String) -> RunSummary {
        RunSummary::Failed { ok: false, reason }
    }

    /// Whether the run reached its end.
    pub fn ok(&self) -> bool {
        match self {
            RunSummary::Ran(s) => s.ok,
            RunSummary::Failed { ok, .. } => *ok,
        }
    }

    /// Why the run stopped early or did not start (empty when ok).
    pub fn reason(&self) -> &str {
        match self {
            RunSummary::Ran(s) => s.reason.as_deref().unwrap_or(""),
            RunSummary::Failed { reason, .. } => reason,
        }
    }

    /// Wall time of the run loop, s (none for a run that did not start).
    pub fn wall_time_s(&self) -> Option<f64> {
        match self {
            RunSummary::Ran(s) => Some(s.wall_time_s),
            RunSummary::Failed { .. } => None,
        }
    }

    /// The cells of [`summary_columns`] (`""` where the summary has no such field or a `null`
    /// there), formatted from the summary's JSON form (the form summary.json holds).
    pub fn cells(&self) -> Vec<String> {
        let json = serde_json::to_value(self).unwrap_or_default();
        summary_columns()
            .iter()
            .map(|c| json_cell(json.get(c.as_str())))
            .collect()
    }
}

impl Sweep {
    /// The header of results.csv: `run`, the swept keys, `seed`, then [`summary_columns`] (less any
    /// named like a swept key, e.g. `controller`, whose value the swept column already has).
    pub fn columns(&self) -> Vec<String> {
        let swept = self.swept_keys();
        let mut c = vec!["run".to_string()];
        c.extend(swept.iter().cloned());
        c.push("seed".into());
        c.extend(
            summary_columns()
                .iter()
                .filter(|s| !swept.iter().any(|k| k == *s))
                .map(|s| s.to_string()),
        );
        c
    }

    /// The results.csv row of a run from its summary.json (a summary, or `{ok, reason}` for a
    /// run that could not be set up).
    pub fn row(&self, run: &RunSpec, summary: &RunSummary) -> Vec<String> {
        let swept = self.swept_keys();
        let mut row = vec![run.id.clone()];
        row.extend(run.values.iter().map(|(_, v)| toml_cell(v)));
        row.push(run.seed.to_string());
        row.extend(
            summary_columns()
                .iter()
                .zip(summary.cells())
                .filter(|(c, _)| !swept.iter().any(|k| k == *c))
                .map(|(_, cell)| cell),
        );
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
        "samples": sweep.file.samples,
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

    /// The cells results.csv had when rows were read as untyped JSON: each column's value in the
    /// summary.json text.
    fn untyped_cells(text: &str) -> Vec<String> {
        let v: serde_json::Value = serde_json::from_str(text).unwrap();
        summary_columns()
            .iter()
            .map(|c| json_cell(v.get(c.as_str())))
            .collect()
    }

    /// A summary.json read as a typed [`RunSummary`] gives the cells its text gives: non-finite
    /// numbers (written `null`), the optional and the flattened contact fields, integers, a run
    /// that could not start.
    #[test]
    fn typed_rows_have_the_text_cells() {
        let mut nan = Summary {
            controller: "ctc".into(),
            duration_s: 1.0,
            wall_time_s: 0.123456789,
            control_steps: 1000,
            rms_error_norm_position: f64::NAN,
            max_abs_joint_torque: f64::INFINITY,
            rms_error: vec![0.5, f64::NAN],
            final_error_norm_position: Some(f64::NAN),
            reason: Some("diverged".into()),
            ok: false,
            ..Summary::blank()
        };
        nan.events.push(coop_sim::Event {
            t: f64::NAN,
            kind: coop_sim::EventKind::Stopped,
            message: "x".into(),
        });
        for s in [
            RunSummary::Ran(Box::new(every_field_present())),
            RunSummary::Ran(Box::new(Summary::blank())),
            RunSummary::Ran(Box::new(nan)),
            RunSummary::failed("no such file".into()),
        ] {
            let text = serde_json::to_string_pretty(&serde_json::to_value(&s).unwrap()).unwrap();
            let typed: RunSummary = serde_json::from_str(&text).unwrap();
            assert_eq!(
                std::mem::discriminant(&typed),
                std::mem::discriminant(&s),
                "{text}"
            );
            assert_eq!(typed.cells(), untyped_cells(&text), "{text}");
            assert_eq!(typed.ok(), s.ok());
            assert_eq!(typed.reason(), s.reason());
        }
        // Not a summary: no typed row (a resumed sweep runs it again).
        assert!(serde_json::from_str::<RunSummary>(r#"{"ok": true}"#).is_err());
        assert!(serde_json::from_str::<RunSummary>(r#"{"reason": "x"}"#).is_err());
    }

    /// Every field of summary.json is present in the probe summary and sorted into a column or
    /// not: a field added to `Summary` becomes a column (a scalar) or stays out (a list, an
    /// object) by its type; an `Option` field must be set in `every_field_present`.
    #[test]
    fn every_summary_field_is_sorted() {
        let fields = summary_fields();
        let full = serde_json::to_value(every_field_present()).unwrap();
        assert_eq!(fields.len(), full.as_object().unwrap().len());
        for (k, v) in &fields {
            assert!(
                !v.is_null(),
                "optional summary field `{k}`: give it a value in every_field_present"
            );
        }
        // Every field of a blank summary (no optional part) is among them.
        let blank = serde_json::to_value(Summary::blank()).unwrap();
        for k in blank.as_object().unwrap().keys() {
            assert!(fields.iter().any(|(f, _)| f == k), "`{k}` missing");
        }
        let cols = summary_columns();
        assert_eq!(cols[..2], ["ok", "reason"]);
        for (k, v) in &fields {
            let scalar = !(v.is_array() || v.is_object());
            let col = cols.contains(k);
            assert_eq!(
                col,
                scalar && !LEFT_OUT.contains(&k.as_str()),
                "`{k}` = {v}: column {col}"
            );
        }
        // The fields only some runs have are columns, in field order after the others.
        for k in [
            "slip_time",
            "min_friction_margin",
            "contact_lost",
            "max_qp_solve_us",
            "joint_limit_time",
            "qp_infeasible_steps",
        ] {
            assert!(cols.iter().any(|c| c == k), "`{k}` is no column");
        }
        let at = |k: &str| cols.iter().position(|c| c == k).unwrap();
        assert!(at("scenario") < at("duration_s") && at("duration_s") < at("mcap_messages"));
        assert!(at("mcap_messages") < at("slip_time"));
        for k in ["max_slip_distance", "gains", "events", "axes", "rms_error"] {
            assert!(!cols.iter().any(|c| c == k), "`{k}` is a list or an object");
        }
    }
}
