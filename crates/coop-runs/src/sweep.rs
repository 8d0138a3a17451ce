//! Sweeps and Monte Carlo: many runs of one scenario with overridden keys (docs/sweeps.md).
//!
//! A sweep file names a scenario, keys set for every run (`[set]`), a grid whose cartesian product
//! gives the grid points (`[grid]`), and random draws (`[random]`: `samples` draws per grid point of
//! `uniform = [a, b]` or `normal = { mean, std }` keys, scalars or vectors). [`Sweep::load`] expands
//! it into [`RunSpec`]s with stable ids (`g<grid point>` or `g<grid point>-s<sample>`, zero-padded so
//! that their string order is the expansion order). A run's random draws are a pure function of the
//! sweep seed, the sample number and the key ([`coop_sim::rng`]), so they do not depend on the number of
//! jobs or on the sharding; sample `s` draws the same values at every grid point (common random
//! numbers: controllers and gains are compared on the same draws).
//!
//! [`run_sweep`] runs the runs of one shard on a rayon pool, writes `runs/<id>/summary.json` for each
//! (atomically: a run counts as done, and is skipped by a restarted sweep, once its summary.json
//! parses) and `results.csv` (or `results.shard-I-of-N.csv`) with one row per run; [`merge`] joins
//! shards. A run that cannot be set up, fails, diverges or panics is a row with `ok = false` and its
//! reason.

use std::collections::BTreeMap;
use std::io::Write;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;
use serde::Deserialize;

mod lock;

use crate::{run_scenario, RunOptions};
use coop_scenario::Scenario;
use coop_scenario::{LoadOptions, Override};
use coop_sim::rng;
use coop_sim::ScenarioError;

/// Most runs a sweep may expand to (guards memory against a typo'd grid).
pub const MAX_RUNS: usize = 10_000_000;

/// Most worker threads a sweep starts (`--jobs`): far beyond any machine's cores, far below what
/// exhausts the threads a process may have.
pub const MAX_JOBS: usize = 1024;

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

/// A distribution of a `[random]` key, per component (a scalar key has one).
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Uniform on `[lo, hi]`.
    Uniform {
        /// Lower bounds.
        lo: Vec<f64>,
        /// Upper bounds.
        hi: Vec<f64>,
    },
    /// Normal with this mean and standard deviation.
    Normal {
        /// Means.
        mean: Vec<f64>,
        /// Standard deviations (≥ 0).
        std: Vec<f64>,
    },
}

/// One `[random]` key.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomKey {
    /// Dotted scenario key.
    pub key: String,
    /// Its distribution.
    pub dist: Dist,
    /// Draw a scalar (false: a vector, even of length 1).
    pub scalar: bool,
    /// Line in the sweep file.
    pub line: usize,
}

/// One `[grid]` key with its values.
#[derive(Debug, Clone, PartialEq)]
pub struct GridKey {
    /// Dotted scenario key.
    pub key: String,
    /// Values, in file order.
    pub values: Vec<toml::Value>,
    /// Line in the sweep file.
    pub line: usize,
}

/// One run of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Position in the expansion (grid points in order, samples inside).
    pub index: usize,
    /// Stable id: `g<grid point>` or `g<grid point>-s<sample>`.
    pub id: String,
    /// Grid point number.
    pub grid_point: usize,
    /// Sample number (None without `[random]`).
    pub sample: Option<usize>,
    /// The run's seed (from the sweep seed and the sample number).
    pub seed: u64,
    /// The swept keys' values, in column order (grid keys, then random keys).
    pub values: Vec<(String, toml::Value)>,
}

/// `--shard I/N`: the runs whose index is I modulo N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 0-based part number.
    pub index: usize,
    /// Number of parts (≥ 1).
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` (0 ≤ I < N).
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let bad = || SweepError::Shard(format!("`{text}`: expected I/N with 0 <= I < N"));
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index = i.trim().parse::<usize>().map_err(|_| bad())?;
        let count = n.trim().parse::<usize>().map_err(|_| bad())?;
        Shard::new(index, count).map_err(|_| bad())
    }

    /// Part `index` of `count`.
    pub fn new(index: usize, count: usize) -> Result<Shard, SweepError> {
        if count == 0 || index >= count {
            return Err(SweepError::Shard(format!(
                "part {index} of {count}: need 0 <= I < N"
            )));
        }
        Ok(Shard { index, count })
    }

    /// The shard given by a cluster's environment (`var` reads a variable): Slurm job arrays
    /// (`SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN` of `SLURM_ARRAY_TASK_COUNT`), else a
    /// Kubernetes Indexed Job (`JOB_COMPLETION_INDEX` of `COOP_SHARD_COUNT`); None outside both.
    pub fn from_env(var: impl Fn(&str) -> Option<String>) -> Result<Option<Shard>, SweepError> {
        let num = |name: &str| -> Result<Option<usize>, SweepError> {
            match var(name) {
                None => Ok(None),
                Some(v) => v.trim().parse::<usize>().map(Some).map_err(|_| {
                    SweepError::Shard(format!("{name}=`{v}` is not a non-negative integer"))
                }),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let count = num("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                SweepError::Shard(
                    "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not".into(),
                )
            })?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let index = id.checked_sub(min).ok_or_else(|| {
                SweepError::Shard(format!(
                    "SLURM_ARRAY_TASK_ID {id} < SLURM_ARRAY_TASK_MIN {min}"
                ))
            })?;
            return Shard::new(index, count).map(Some).map_err(|_| {
                SweepError::Shard(format!(
                    "Slurm task {id} (min {min}) is not one of {count}: use a contiguous --array range"
                ))
            });
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let count = num("COOP_SHARD_COUNT")?.ok_or_else(|| {
                SweepError::Shard(
                    "JOB_COMPLETION_INDEX is set: set COOP_SHARD_COUNT to the Job's completions"
                        .into(),
                )
            })?;
            return Shard::new(index, count).map(Some);
        }
        Ok(None)
    }

    /// The results file of this shard (`results.shard-I-of-N.csv`).
    pub fn results_name(&self) -> String {
        format!("results.shard-{}-of-{}.csv", self.index, self.count)
    }
}

/// A loaded sweep: the scenario, the shared keys and the expanded runs.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep file.
    pub path: PathBuf,
    /// The scenario file, resolved against the sweep file.
    pub scenario: PathBuf,
    /// `[set]`, applied to every run first.
    pub set: Vec<Override>,
    /// `[grid]`.
    pub grid: Vec<GridKey>,
    /// `[random]` keys.
    pub random: Vec<RandomKey>,
    /// `[random] samples` (1 without `[random]`).
    pub samples: usize,
    /// `[random] seed`.
    pub seed: u64,
    /// `[random] seed_keys`: scenario keys set to each run's seed (noise seeds).
    pub seed_keys: Vec<String>,
    /// Fingerprint of everything that determines the results (the content of the sweep file and
    /// of every file the scenario reads, the number of runs), to refuse resuming or merging a
    /// different sweep.
    pub fingerprint: String,
    /// Every file the sweep reads (the sweep file first, then the scenario, its includes, object
    /// files and URDFs, with each grid value) and the hash of its content.
    pub inputs: Vec<(PathBuf, String)>,
    /// Grid points (the product of the grid keys' lengths).
    points: usize,
    /// Runs in all (`points × samples`, at most [`MAX_RUNS`]); the runs themselves are computed
    /// from their index on demand ([`Sweep::run`]), so a shard holds only its own.
    total: usize,
    /// 1-based lines of the keys in the sweep file (for error messages).
    lines: BTreeMap<String, usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    scenario: String,
    #[serde(default)]
    set: BTreeMap<String, toml::Spanned<toml::Value>>,
    #[serde(default)]
    grid: BTreeMap<String, toml::Spanned<toml::Value>>,
    #[serde(default)]
    random: Option<BTreeMap<String, toml::Spanned<toml::Value>>>,
}

/// The sweep file's top-level keys, each kept as a bare value to check its type first (so that
/// `scenario = 5` is an error naming the key, not only the line).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepShape {
    scenario: toml::Spanned<toml::Value>,
    set: Option<toml::Spanned<toml::Value>>,
    grid: Option<toml::Spanned<toml::Value>>,
    random: Option<toml::Spanned<toml::Value>>,
}

/// Checks the types of the sweep file's top-level keys: `(line, key, message)` of the first
/// wrong one.
fn check_shape(text: &str) -> Result<(), (usize, String, String)> {
    let shape: SweepShape = toml::from_str(text).map_err(|e| {
        let line = e.span().map_or(1, |s| line_of(text, s.start));
        (line, String::new(), e.message().trim().to_string())
    })?;
    let want = |v: &toml::Spanned<toml::Value>, key: &str, table: bool| {
        let ok = if table {
            v.get_ref().is_table()
        } else {
            v.get_ref().is_str()
        };
        if ok {
            Ok(())
        } else {
            Err((
                line_of(text, v.span().start),
                key.to_string(),
                format!(
                    "expected {}, found {}",
                    if table {
                        "a table"
                    } else {
                        "a string (a path)"
                    },
                    v.get_ref().type_str()
                ),
            ))
        }
    };
    want(&shape.scenario, "scenario", false)?;
    for (v, key) in [
        (&shape.set, "set"),
        (&shape.grid, "grid"),
        (&shape.random, "random"),
    ] {
        if let Some(v) = v {
            want(v, key, true)?;
        }
    }
    Ok(())
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// FNV-1a, 64 bits: a stable hash of text (run ids, fingerprints).
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xCBF2_9CE4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01B3)
    })
}

/// `entries` sorted by their place in the file, with lines.
fn in_file_order(
    text: &str,
    entries: BTreeMap<String, toml::Spanned<toml::Value>>,
) -> Vec<(String, toml::Value, usize)> {
    let mut v: Vec<_> = entries
        .into_iter()
        .map(|(k, s)| {
            let at = s.span().start;
            (at, k, s.into_inner())
        })
        .collect();
    v.sort_by_key(|e| e.0);
    v.into_iter()
        .map(|(at, k, val)| (k, val, line_of(text, at)))
        .collect()
}

/// A number or a list of numbers, and whether it was a scalar.
fn numbers(v: &toml::Value) -> Option<(Vec<f64>, bool)> {
    let num = |v: &toml::Value| match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    match v {
        toml::Value::Array(a) => Some((a.iter().map(num).collect::<Option<Vec<_>>>()?, false)),
        other => num(other).map(|x| (vec![x], true)),
    }
}

/// Two number lists of the same length, a scalar broadcast to the other's length.
fn pair(a: (Vec<f64>, bool), b: (Vec<f64>, bool)) -> Result<(Vec<f64>, Vec<f64>, bool), String> {
    let scalar = a.1 && b.1;
    let (mut x, mut y) = (a.0, b.0);
    if a.1 && !b.1 {
        x = vec![x[0]; y.len()];
    } else if b.1 && !a.1 {
        y = vec![y[0]; x.len()];
    }
    if x.len() != y.len() || x.is_empty() {
        return Err(format!(
            "the two bounds have {} and {} entries",
            x.len(),
            y.len()
        ));
    }
    Ok((x, y, scalar))
}

/// Parses `{ uniform = [a, b] }` or `{ normal = { mean = m, std = s } }`.
fn parse_dist(v: &toml::Value) -> Result<(Dist, bool), String> {
    let shape = "expected `{ uniform = [a, b] }` or `{ normal = { mean = m, std = s } }` (numbers or lists of numbers)";
    let t = v.as_table().filter(|t| t.len() == 1).ok_or(shape)?;
    let (kind, body) = t.iter().next().ok_or(shape)?;
    let finite = |x: &[f64], what: &str| {
        if x.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(format!("{what} must be finite"))
        }
    };
    match kind.as_str() {
        "uniform" => {
            let a = body.as_array().filter(|a| a.len() == 2).ok_or(shape)?;
            let (lo, hi, scalar) =
                pair(numbers(&a[0]).ok_or(shape)?, numbers(&a[1]).ok_or(shape)?)?;
            finite(&lo, "uniform bounds")?;
            finite(&hi, "uniform bounds")?;
            if lo.iter().zip(&hi).any(|(l, h)| l > h) {
                return Err("uniform = [a, b] needs a <= b".into());
            }
            if let Some((l, h)) = lo.iter().zip(&hi).find(|(l, h)| !(*h - *l).is_finite()) {
                return Err(format!(
                    "uniform = [{l:e}, {h:e}]: the width b - a overflows f64 (every draw would be \
                     inf or NaN); give bounds less than 1.7e308 apart"
                ));
            }
            Ok((Dist::Uniform { lo, hi }, scalar))
        }
        "normal" => {
            let n = body.as_table().ok_or(shape)?;
            if let Some(k) = n.keys().find(|k| *k != "mean" && *k != "std") {
                return Err(format!("unknown field `{k}`, expected `mean` or `std`"));
            }
            let get = |k: &str| {
                n.get(k)
                    .and_then(numbers)
                    .ok_or(format!("normal needs `{k}` (a number or a list)"))
            };
            let (mean, std, scalar) = pair(get("mean")?, get("std")?)?;
            finite(&mean, "mean")?;
            finite(&std, "std")?;
            if std.iter().any(|s| *s < 0.0) {
                return Err("std must be >= 0".into());
            }
            // A draw is mean + std × z with |z| < 8.6 (Box–Muller of uniforms >= 2^-53).
            if let Some((m, s)) = mean
                .iter()
                .zip(&std)
                .find(|(m, s)| !(m.abs() + 9.0 * *s).is_finite())
            {
                return Err(format!(
                    "normal = {{ mean = {m:e}, std = {s:e} }}: draws overflow f64 (|mean| + 9 std \
                     must be finite)"
                ));
            }
            Ok((Dist::Normal { mean, std }, scalar))
        }
        _ => Err(shape.into()),
    }
}

/// The seed of sample `sample` (53 bits: exact as a float in any CSV reader).
pub fn sample_seed(sweep_seed: u64, sample: usize) -> u64 {
    rng::hash3(sweep_seed, sample as u64, 0x5EED) >> 11
}

impl RandomKey {
    /// This key's draw for the run seeded `seed`: a pure function of the seed and the key.
    pub fn draw(&self, seed: u64) -> toml::Value {
        let channel = fnv1a(self.key.as_bytes());
        let x: Vec<f64> = match &self.dist {
            Dist::Uniform { lo, hi } => lo
                .iter()
                .zip(hi)
                .enumerate()
                .map(|(c, (l, h))| {
                    l + (h - l) * rng::unit_open(rng::hash3(seed, channel, c as u64))
                })
                .collect(),
            Dist::Normal { mean, std } => mean
                .iter()
                .zip(std)
                .enumerate()
                .map(|(c, (m, s))| m + s * rng::gaussian(seed, channel, c as u64))
                .collect(),
        };
        if self.scalar {
            toml::Value::Float(x[0])
        } else {
            toml::Value::Array(x.into_iter().map(toml::Value::Float).collect())
        }
    }
}

/// The id of sample `s` at grid point `g` (`g<point>` or `g<point>-s<sample>`, zero-padded to
/// the widths of `points` and `samples` so that string order is run order).
fn format_id(g: usize, s: usize, points: usize, samples: usize, sampled: bool) -> String {
    let digits = |n: usize| (n.max(2) - 1).to_string().len();
    let (wg, ws) = (digits(points), digits(samples));
    if sampled {
        format!("g{g:0wg$}-s{s:0ws$}")
    } else {
        format!("g{g:0wg$}")
    }
}

/// The run index of `id` (the inverse of [`format_id`]), None for a text that is no run's id.
fn parse_id(id: &str, points: usize, samples: usize, sampled: bool) -> Option<usize> {
    let rest = id.strip_prefix('g')?;
    let (g, s) = match rest.split_once("-s") {
        Some((g, s)) => (g, Some(s)),
        None => (rest, None),
    };
    let digits = |t: &str| !t.is_empty() && t.len() <= 20 && t.bytes().all(|b| b.is_ascii_digit());
    if !digits(g) || !s.map_or(true, digits) {
        return None;
    }
    let g: usize = g.parse().ok()?;
    let s: usize = s.map_or(Some(0), |s| s.parse().ok())?;
    if g >= points || s >= samples || format_id(g, s, points, samples, sampled) != id {
        return None;
    }
    Some(g * samples + s)
}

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
    /// Reads a sweep file, expands its runs and checks every key against the scenario (an unknown
    /// key or a wrong type is an error naming the sweep file's line; a value the scenario rejects,
    /// e.g. a negative mass scale, is left to that run's row).
    pub fn load(path: impl AsRef<Path>) -> Result<Sweep, SweepError> {
        let path = path.as_ref().to_path_buf();
        let text = coop_dynamics::read_text(&path).map_err(|source| SweepError::Io {
            what: "cannot read sweep file",
            path: path.clone(),
            source,
        })?;
        let file_err = |line: usize, key: &str, message: String| SweepError::File {
            file: path.clone(),
            line,
            key: key.to_string(),
            message,
        };
        check_shape(&text).map_err(|(line, key, message)| file_err(line, &key, message))?;
        let f: SweepFile = toml::from_str(&text).map_err(|e| {
            let line = e.span().map_or(1, |s| line_of(&text, s.start));
            file_err(line, "", e.message().trim().to_string())
        })?;
        let dir = path.parent().unwrap_or(Path::new(""));
        let scenario = dir.join(&f.scenario);
        let mut lines = BTreeMap::new();
        let origin = |line: usize| format!("{}:{line}", path.display());
        let mut set = Vec::new();
        for (k, v, line) in in_file_order(&text, f.set) {
            lines.insert(k.clone(), line);
            set.push(Override::new(k, v, origin(line)));
        }
        let mut grid = Vec::new();
        for (key, v, line) in in_file_order(&text, f.grid) {
            let values = match v {
                toml::Value::Array(a) if !a.is_empty() => a,
                _ => {
                    return Err(file_err(
                        line,
                        &format!("grid.{key}"),
                        "expected a non-empty list of values".into(),
                    ))
                }
            };
            lines.insert(key.clone(), line);
            grid.push(GridKey { key, values, line });
        }
        let (random, samples, seed, seed_keys) = parse_random(&text, f.random, &file_err)?;
        for r in &random {
            lines.insert(r.key.clone(), r.line);
        }
        let mut sweep = Sweep {
            path: path.clone(),
            scenario,
            set,
            grid,
            random,
            samples,
            seed,
            seed_keys,
            fingerprint: String::new(),
            inputs: Vec::new(),
            points: 0,
            total: 0,
            lines,
        };
        (sweep.points, sweep.total) = sweep.size()?;
        let read = sweep.check_keys()?;
        sweep.fingerprint_of(&text, read)?;
        Ok(sweep)
    }

    /// Runs in all.
    pub fn run_count(&self) -> usize {
        self.total
    }

    /// Run `index` of the expansion (None past the end), computed from the index alone.
    pub fn run(&self, index: usize) -> Option<RunSpec> {
        (index < self.total).then(|| self.spec(index))
    }

    /// The run named `id` (`g<point>` or `g<point>-s<sample>`, as [`RunSpec::id`]).
    pub fn run_by_id(&self, id: &str) -> Option<RunSpec> {
        parse_id(id, self.points, self.samples, self.sampled()).map(|i| self.spec(i))
    }

    /// Run ids carry a sample number (`-s<sample>`).
    fn sampled(&self) -> bool {
        !self.random.is_empty() || self.samples > 1
    }

    /// Every run, in expansion order (computed: memory in the number of runs).
    pub fn runs(&self) -> Vec<RunSpec> {
        (0..self.total).map(|i| self.spec(i)).collect()
    }

    /// The runs of one shard (all without one), enumerated alone: memory and time in the runs of
    /// the shard, not of the sweep.
    pub fn shard_runs(&self, shard: Option<Shard>) -> Vec<RunSpec> {
        let (start, step) = shard.map_or((0, 1), |s| (s.index, s.count));
        (start..self.total)
            .step_by(step)
            .map(|i| self.spec(i))
            .collect()
    }

    /// The swept keys (grid keys, then random keys), as in results.csv.
    pub fn swept_keys(&self) -> Vec<String> {
        self.grid
            .iter()
            .map(|g| g.key.clone())
            .chain(self.random.iter().map(|r| r.key.clone()))
            .collect()
    }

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

    /// The overrides of one run: `[set]`, then its swept values, then its seed keys.
    pub fn overrides(&self, run: &RunSpec) -> Vec<Override> {
        let origin = |k: &str| {
            format!(
                "{}:{} (run {})",
                self.path.display(),
                self.lines.get(k).copied().unwrap_or(1),
                run.id
            )
        };
        let mut v = self.set.clone();
        for (k, val) in &run.values {
            v.push(Override::new(k.clone(), val.clone(), origin(k)));
        }
        for k in &self.seed_keys {
            v.push(Override::new(
                k.clone(),
                toml::Value::Integer(run.seed as i64),
                origin("seed_keys"),
            ));
        }
        v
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

    /// (grid points, runs in all), or an error past [`MAX_RUNS`].
    fn size(&self) -> Result<(usize, usize), SweepError> {
        let too_many = || SweepError::File {
            file: self.path.clone(),
            line: 1,
            key: String::new(),
            message: format!("the sweep expands to more than {MAX_RUNS} runs"),
        };
        let points = self
            .grid
            .iter()
            .try_fold(1usize, |n, g| n.checked_mul(g.values.len()))
            .ok_or_else(too_many)?;
        let total = points
            .checked_mul(self.samples)
            .filter(|n| *n <= MAX_RUNS)
            .ok_or_else(too_many)?;
        Ok((points, total))
    }

    /// Run `index` (< `total`): its grid point (first key slowest), sample, seed, draws and id.
    fn spec(&self, index: usize) -> RunSpec {
        let (g, s) = (index / self.samples, index % self.samples);
        let mut picks = vec![0; self.grid.len()];
        let mut rest = g;
        for (i, key) in self.grid.iter().enumerate().rev() {
            picks[i] = rest % key.values.len();
            rest /= key.values.len();
        }
        let mut values: Vec<(String, toml::Value)> = self
            .grid
            .iter()
            .zip(&picks)
            .map(|(key, &p)| (key.key.clone(), key.values[p].clone()))
            .collect();
        let random = self.sampled();
        let seed = sample_seed(self.seed, s);
        values.extend(self.random.iter().map(|r| (r.key.clone(), r.draw(seed))));
        RunSpec {
            index,
            id: format_id(g, s, self.points, self.samples, random),
            grid_point: g,
            sample: random.then_some(s),
            seed,
            values,
        }
    }

    /// Loads the scenario with `[set]` and the first value of every swept key, then with each
    /// grid value in turn: an override error (unknown key, wrong type, a controller entry that is
    /// not in the scenario) fails the sweep here, before any run. Returns every file those loads
    /// read (the scenario, its includes, object files, URDFs; each once, in order).
    fn check_keys(&self) -> Result<Vec<PathBuf>, SweepError> {
        let mut read: Vec<PathBuf> = Vec::new();
        let mut load = |sets: &[Override], base: bool| -> Result<(), SweepError> {
            let loaded = Scenario::load_with(
                &self.scenario,
                &LoadOptions {
                    controller: None,
                    sets,
                    relocate: None,
                },
            );
            let s = match loaded {
                Ok(s) => s,
                Err(
                    e @ (ScenarioError::Override { .. }
                    | ScenarioError::Io { .. }
                    | ScenarioError::Toml { .. }
                    | ScenarioError::IncludeCycle { .. }),
                ) => {
                    return Err(SweepError::Scenario {
                        file: self.path.clone(),
                        source: e,
                    })
                }
                // The scenario with `[set]` alone must load; a swept value it rejects is left to
                // that run's row.
                Err(e) if base => {
                    return Err(SweepError::Scenario {
                        file: self.path.clone(),
                        source: e,
                    })
                }
                Err(_) => return Ok(()),
            };
            let urdfs = s.arms.iter().map(|a| a.urdf.clone());
            for f in s
                .files
                .iter()
                .cloned()
                .chain([s.object.file.clone()])
                .chain(urdfs)
            {
                let f = crate::inputs::normalize(&f);
                if !read.contains(&f) {
                    read.push(f);
                }
            }
            Ok(())
        };
        load(&self.set, true)?;
        let origin = |k: &str| {
            format!(
                "{}:{}",
                self.path.display(),
                self.lines.get(k).copied().unwrap_or(1)
            )
        };
        let seed = sample_seed(self.seed, 0);
        let mut first: Vec<Override> = self.set.clone();
        let grid_at = first.len();
        first.extend(
            self.grid
                .iter()
                .map(|g| Override::new(g.key.clone(), g.values[0].clone(), origin(&g.key))),
        );
        first.extend(
            self.random
                .iter()
                .map(|r| Override::new(r.key.clone(), r.draw(seed), origin(&r.key))),
        );
        first.extend(self.seed_keys.iter().map(|k| {
            Override::new(
                k.clone(),
                toml::Value::Integer(seed as i64),
                origin("seed_keys"),
            )
        }));
        load(&first, false)?;
        for (i, g) in self.grid.iter().enumerate() {
            for v in g.values.iter().skip(1) {
                let mut sets = first.clone();
                sets[grid_at + i].value = v.clone();
                load(&sets, false)?;
            }
        }
        Ok(read)
    }

    /// Hashes the sweep file's text and every file in `read` into [`Sweep::inputs`] and
    /// [`Sweep::fingerprint`].
    fn fingerprint_of(&mut self, text: &str, read: Vec<PathBuf>) -> Result<(), SweepError> {
        let own = fnv1a(text.as_bytes());
        let mut h = own;
        self.inputs = vec![(self.path.clone(), format!("{own:016x}"))];
        for f in read {
            let bytes = coop_dynamics::read_text(&f).map_err(|source| SweepError::Io {
                what: "cannot read scenario file",
                path: f.clone(),
                source,
            })?;
            let fh = fnv1a(bytes.as_bytes());
            h = rng::splitmix64(h ^ fh);
            self.inputs.push((f, format!("{fh:016x}")));
        }
        h = rng::splitmix64(h ^ self.total as u64);
        self.fingerprint = format!("{h:016x}");
        Ok(())
    }
}

type FileErr<'a> = dyn Fn(usize, &str, String) -> SweepError + 'a;

/// `[random]`: `samples`, `seed`, `seed_keys` and the distributions.
fn parse_random(
    text: &str,
    random: Option<BTreeMap<String, toml::Spanned<toml::Value>>>,
    err: &FileErr,
) -> Result<(Vec<RandomKey>, usize, u64, Vec<String>), SweepError> {
    let Some(table) = random else {
        return Ok((Vec::new(), 1, 0, Vec::new()));
    };
    let (mut keys, mut samples, mut seed, mut seed_keys) = (Vec::new(), None, 0u64, Vec::new());
    for (key, v, line) in in_file_order(text, table) {
        match key.as_str() {
            "samples" => match v.as_integer() {
                Some(n) if n >= 1 => samples = Some(n as usize),
                _ => {
                    return Err(err(
                        line,
                        "random.samples",
                        "expected an integer >= 1".into(),
                    ))
                }
            },
            "seed" => match v.as_integer() {
                Some(n) if n >= 0 => seed = n as u64,
                _ => return Err(err(line, "random.seed", "expected an integer >= 0".into())),
            },
            "seed_keys" => {
                seed_keys = v
                    .as_array()
                    .and_then(|a| {
                        a.iter()
                            .map(|k| k.as_str().map(str::to_string))
                            .collect::<Option<Vec<_>>>()
                    })
                    .ok_or_else(|| {
                        err(
                            line,
                            "random.seed_keys",
                            "expected a list of dotted keys".into(),
                        )
                    })?;
            }
            _ => {
                let (dist, scalar) =
                    parse_dist(&v).map_err(|m| err(line, &format!("random.{key}"), m))?;
                keys.push(RandomKey {
                    key,
                    dist,
                    scalar,
                    line,
                });
            }
        }
    }
    let samples =
        samples.ok_or_else(|| err(1, "random.samples", "missing (draws per grid point)".into()))?;
    Ok((keys, samples, seed, seed_keys))
}

/// How to run a sweep.
#[derive(Default)]
pub struct SweepOptions<'a> {
    /// Worker threads (0: one per core).
    pub jobs: usize,
    /// Run only this part.
    pub shard: Option<Shard>,
    /// Keep each run's MCAP log (`runs/<id>/run.mcap`, at the scenario's `logging.rate`).
    pub log: bool,
    /// When the output directory holds the results of another sweep (or of this one before a
    /// file it reads changed), remove them (`runs/`, the results files, `sweep.json`) and start
    /// afresh instead of refusing.
    pub redo: bool,
    /// When set (e.g. by Ctrl-C), no further run starts; runs under way finish.
    pub cancel: Option<&'a AtomicBool>,
    /// Called once before the runs start with (runs already done, runs to do).
    pub on_start: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Called after each run (from the worker thread that ran it) and for each run skipped as done.
    pub on_run: Option<&'a (dyn Fn(&RunRecord) + Sync)>,
}

/// One run's result.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Index in the expansion.
    pub index: usize,
    /// Run id.
    pub id: String,
    /// The results.csv row.
    pub row: Vec<String>,
    /// The run reached its duration.
    pub ok: bool,
    /// Why not (empty when ok).
    pub reason: String,
    /// Found done in the output directory (not run again).
    pub resumed: bool,
    /// Wall time of the whole run (loading, setup, simulation, writing), s (None when resumed).
    pub total_s: Option<f64>,
    /// Of it, the simulation loop (summary's `wall_time_s`), s.
    pub loop_s: Option<f64>,
}

impl RunRecord {
    /// Time beyond the simulation loop (loading the scenario, building the model, writing), s.
    pub fn overhead_s(&self) -> Option<f64> {
        Some(self.total_s? - self.loop_s.unwrap_or(0.0))
    }
}

/// What [`run_sweep`] did.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// Runs of this shard, in expansion order (those not run because of the cancel flag are absent).
    pub records: Vec<RunRecord>,
    /// Runs of this shard in total.
    pub total: usize,
    /// The results file written (None when cancelled before the end).
    pub results: Option<PathBuf>,
}

impl SweepReport {
    /// Runs that were not run because the sweep was cancelled.
    pub fn not_run(&self) -> usize {
        self.total - self.records.len()
    }
}

fn io<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> SweepError + 'a {
    move |source| SweepError::Io {
        what,
        path: path.to_path_buf(),
        source,
    }
}

/// `.<name>.<pid>-<n>.tmp`: unique per process and per call, so that threads (or processes)
/// writing the same file at once never share a scratch file (the last rename wins, each with a
/// complete file).
fn scratch_name(name: &str) -> String {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    format!(".{name}.{}-{n}.tmp", std::process::id())
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename, so that
/// `path` is either absent or complete.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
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

/// summary.json of a finished run, or None when absent or incomplete.
fn read_done(path: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.get("ok")?.as_bool()?;
    Some(v)
}

/// The manifest `DIR/sweep.json`: the sweep's fingerprint, its inputs' content hashes, its size
/// and how its run ids are made.
fn manifest(sweep: &Sweep) -> serde_json::Value {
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

/// What differs between the manifest `old` and `sweep`, for the refusal: the input files whose
/// content changed, appeared or went, else the number of runs.
fn difference(old: &serde_json::Value, sweep: &Sweep) -> String {
    let Some(before) = old.get("inputs").and_then(|v| v.as_array()) else {
        return "the results of another sweep (its sweep.json lists no input hashes)".into();
    };
    let before: BTreeMap<&str, &str> = before
        .iter()
        .filter_map(|e| Some((e.get("file")?.as_str()?, e.get("hash")?.as_str()?)))
        .collect();
    let mut said = Vec::new();
    for (f, h) in &sweep.inputs {
        let name = f.display().to_string();
        match before.get(name.as_str()) {
            Some(old) if old == h => {}
            Some(old) => said.push(format!(
                "`{name}` changed (content hash {old} then, {h} now)"
            )),
            None => said.push(format!("`{name}` was not read then")),
        }
    }
    for f in before.keys() {
        if !sweep
            .inputs
            .iter()
            .any(|(p, _)| p.display().to_string() == *f)
        {
            said.push(format!("`{f}` is no longer read"));
        }
    }
    if said.is_empty() {
        let runs = old.get("runs").and_then(|r| r.as_u64()).unwrap_or(0);
        said.push(format!(
            "it had {runs} runs, this sweep has {}",
            sweep.total
        ));
    }
    format!(
        "the results of another sweep, or of this one before its inputs changed: {}",
        said.join("; ")
    )
}

/// Results files a sweep leaves in `out` (results.csv, results.shard-I-of-N.csv).
fn results_files(out: &Path) -> Vec<PathBuf> {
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

/// Removes the previous results in `out` (`--redo`).
fn clear_out(out: &Path) -> Result<(), SweepError> {
    let runs = out.join("runs");
    if runs.is_dir() {
        std::fs::remove_dir_all(&runs).map_err(io("cannot remove", &runs))?;
    }
    for f in results_files(out)
        .into_iter()
        .chain([out.join("sweep.json")])
        .filter(|f| f.is_file())
    {
        std::fs::remove_file(&f).map_err(io("cannot remove", &f))?;
    }
    Ok(())
}

/// Creates `out` and its manifest, or checks that the manifest there is this sweep's (refusing,
/// or with `redo` clearing, the results of another sweep). Called with `out` locked.
fn prepare_out(
    sweep: &Sweep,
    out: &Path,
    redo: bool,
    lock: &mut lock::OutLock,
) -> Result<(), SweepError> {
    let path = out.join("sweep.json");
    let runs = out.join("runs");
    let mismatch = |message: String| SweepError::Mismatch {
        path: out.to_path_buf(),
        message,
    };
    let stale = match std::fs::read_to_string(&path) {
        Ok(text) => {
            let old: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| SweepError::Mismatch {
                    path: path.clone(),
                    message: format!("not a sweep manifest ({e})"),
                })?;
            let same =
                old.get("fingerprint").and_then(|f| f.as_str()) == Some(sweep.fingerprint.as_str());
            (!same).then(|| difference(&old, sweep))
        }
        Err(_) => {
            let left = std::fs::read_dir(&runs).is_ok_and(|mut d| d.next().is_some())
                || !results_files(out).is_empty();
            left.then(|| {
                "results of an unknown sweep (runs/ or results files, but no sweep.json)".into()
            })
        }
    };
    if let Some(what) = stale {
        if !redo {
            return Err(mismatch(format!(
                "holds {what}; resuming would mix their rows with this sweep's: use another                  --out, or --redo to remove them and start afresh"
            )));
        }
        lock.exclusive_for_redo()?;
        clear_out(out)?;
    }
    if runs.exists() && !runs.is_dir() {
        return Err(SweepError::Io {
            what: "cannot create the runs folder",
            path: runs.clone(),
            source: std::io::Error::other("it exists and is not a directory"),
        });
    }
    std::fs::create_dir_all(&runs).map_err(io("cannot create the runs folder", &runs))?;
    if path.exists() {
        return lock.shared_again();
    }
    // Created only if absent (a hard link does not replace), so two parts starting at once
    // cannot both write theirs: the second compares with the first's.
    let text = serde_json::to_string_pretty(&manifest(sweep)).unwrap_or_default();
    let tmp = out.join(scratch_name("sweep.json.new"));
    write_atomic(&tmp, text.as_bytes())?;
    let linked = std::fs::hard_link(&tmp, &path);
    let _ = std::fs::remove_file(&tmp);
    match linked {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            let there = read_manifest(out)?;
            if there.get("fingerprint").and_then(|f| f.as_str()) != Some(sweep.fingerprint.as_str())
            {
                return Err(mismatch(format!(
                    "holds {}: another sweep started there at the same time; use another --out",
                    difference(&there, sweep)
                )));
            }
        }
        Err(e) => return Err(io("cannot write", &path)(e)),
    }
    lock.shared_again()
}

/// Runs one run of the sweep into `dir` (created): loads the scenario with the run's overrides,
/// runs it, and writes `dir/summary.json`. Never fails: a run that cannot be set up, fails or panics
/// gets a summary `{ "ok": false, "reason": ... }`; only writing can fail.
pub fn run_entry(
    sweep: &Sweep,
    run: &RunSpec,
    dir: &Path,
    log: bool,
) -> Result<RunRecord, SweepError> {
    run_entry_interruptible(sweep, run, dir, log, None)?.ok_or_else(|| SweepError::Io {
        what: "run interrupted",
        path: dir.to_path_buf(),
        source: std::io::Error::other("interrupted"),
    })
}

/// [`run_entry`] that stops at the next control step once `interrupt` is set (a Ctrl-C seen by
/// the caller): the log, if any, is finished, no summary.json is written (the run is not done,
/// so a resumed sweep runs it again) and the result is None.
pub fn run_entry_interruptible(
    sweep: &Sweep,
    run: &RunSpec,
    dir: &Path,
    log: bool,
    interrupt: Option<&AtomicBool>,
) -> Result<Option<RunRecord>, SweepError> {
    run_entry_with(sweep, run, dir, log, interrupt, None)
}

/// Makes a run's joint-level controller from the run and its loaded scenario
/// ([`run_entry_with`]); an error fails the run (a row with ok = false and the reason).
pub type ControllerFactory<'a> =
    &'a mut dyn FnMut(
        &RunSpec,
        &Scenario,
    ) -> Result<Box<dyn coop_sim::JointController>, coop_sim::SimError>;

/// [`run_entry_interruptible`] with the run's controller made by `factory` (coop.Sweep's
/// controller factory) in place of the scenario's, when given.
pub fn run_entry_with(
    sweep: &Sweep,
    run: &RunSpec,
    dir: &Path,
    log: bool,
    interrupt: Option<&AtomicBool>,
    mut factory: Option<ControllerFactory<'_>>,
) -> Result<Option<RunRecord>, SweepError> {
    let start = Instant::now();
    std::fs::create_dir_all(dir).map_err(io("cannot create", dir))?;
    let sets = sweep.overrides(run);
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let scenario = Scenario::load_with(
            &sweep.scenario,
            &LoadOptions {
                controller: None,
                sets: &sets,
                relocate: None,
            },
        )?;
        let controller = match factory.as_mut() {
            Some(make) => Some(make(run, &scenario)?),
            None => None,
        };
        let opts = RunOptions {
            out_dir: log.then(|| dir.to_path_buf()),
            interrupt,
            controller,
            ..RunOptions::default()
        };
        run_scenario(&scenario, opts)
    }));
    if interrupt.is_some_and(|i| i.load(Ordering::SeqCst)) {
        return Ok(None);
    }
    let failed = |reason: String| serde_json::json!({ "ok": false, "reason": reason });
    let summary = match outcome {
        Ok(Ok(o)) => {
            serde_json::to_value(&o.summary).unwrap_or_else(|e| failed(format!("summary: {e}")))
        }
        Ok(Err(e)) => failed(e.to_string()),
        Err(p) => failed(format!(
            "panic: {}",
            p.downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| p.downcast_ref::<&str>().copied())
                .unwrap_or("?")
        )),
    };
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    let path = dir.join("summary.json");
    write_atomic(&path, text.as_bytes())?;
    // The row comes from the text as written, exactly as a resumed sweep reads it back.
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap_or(summary);
    let mut rec = record(sweep, run, &summary, false);
    rec.total_s = Some(start.elapsed().as_secs_f64());
    Ok(Some(rec))
}

fn record(sweep: &Sweep, run: &RunSpec, summary: &serde_json::Value, resumed: bool) -> RunRecord {
    RunRecord {
        index: run.index,
        id: run.id.clone(),
        row: sweep.row(run, summary),
        ok: summary.get("ok").and_then(|v| v.as_bool()).unwrap_or(false),
        reason: summary
            .get("reason")
            .and_then(|v| v.as_str())
            .unwrap_or("")
            .to_string(),
        resumed,
        total_s: None,
        loop_s: summary.get("wall_time_s").and_then(|v| v.as_f64()),
    }
}

/// Runs the sweep's runs of `opts.shard` into `out` (see the module docs), skipping those already
/// done there, and writes the results file once all of them are.
pub fn run_sweep(
    sweep: &Sweep,
    out: &Path,
    opts: &SweepOptions,
) -> Result<SweepReport, SweepError> {
    if opts.jobs > MAX_JOBS {
        return Err(SweepError::Jobs { jobs: opts.jobs });
    }
    if out.exists() && !out.is_dir() {
        return Err(SweepError::Io {
            what: "cannot create the output directory",
            path: out.to_path_buf(),
            source: std::io::Error::other("it exists and is not a directory"),
        });
    }
    std::fs::create_dir_all(out).map_err(io("cannot create the output directory", out))?;
    // Held until the sweep returns: a second sweep into `out` (or into the same part) refuses.
    let mut lock = lock::OutLock::acquire(out, opts.shard)?;
    prepare_out(sweep, out, opts.redo, &mut lock)?;
    let mine = sweep.shard_runs(opts.shard);
    let mut records: Vec<RunRecord> = Vec::with_capacity(mine.len());
    let mut todo = Vec::new();
    for run in &mine {
        match read_done(&out.join("runs").join(&run.id).join("summary.json")) {
            Some(s) => records.push(record(sweep, run, &s, true)),
            None => todo.push(run),
        }
    }
    if let Some(f) = opts.on_start {
        f(records.len(), todo.len());
    }
    if let Some(f) = opts.on_run {
        records.iter().for_each(f);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs)
        .build()
        .map_err(|e| SweepError::Io {
            what: "cannot start the worker threads",
            path: out.to_path_buf(),
            source: std::io::Error::other(format!("--jobs {}: {e}", opts.jobs)),
        })?;
    let done = Mutex::new(Vec::with_capacity(todo.len()));
    let first_error = Mutex::new(None);
    pool.install(|| {
        todo.par_iter().with_max_len(1).for_each(|run| {
            if opts.cancel.is_some_and(|c| c.load(Ordering::SeqCst)) {
                return;
            }
            match run_entry(sweep, run, &out.join("runs").join(&run.id), opts.log) {
                Ok(rec) => {
                    if let Some(f) = opts.on_run {
                        f(&rec);
                    }
                    done.lock().unwrap_or_else(|e| e.into_inner()).push(rec);
                }
                Err(e) => {
                    first_error
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .get_or_insert(e);
                }
            }
        })
    });
    if let Some(e) = first_error.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    records.extend(done.into_inner().unwrap_or_else(|e| e.into_inner()));
    records.sort_by_key(|r| r.index);
    let mut report = SweepReport {
        records,
        total: mine.len(),
        results: None,
    };
    if report.not_run() == 0 {
        let name = opts
            .shard
            .map_or("results.csv".to_string(), |s| s.results_name());
        let path = out.join(name);
        let rows: Vec<&[String]> = report.records.iter().map(|r| r.row.as_slice()).collect();
        write_csv(&path, &sweep.columns(), &rows)?;
        report.results = Some(path);
    }
    drop(lock);
    Ok(report)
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

fn read_manifest(dir: &Path) -> Result<serde_json::Value, SweepError> {
    let path = dir.join("sweep.json");
    let text = std::fs::read_to_string(&path).map_err(io("cannot read sweep manifest", &path))?;
    serde_json::from_str(&text).map_err(|e| SweepError::Mismatch {
        path,
        message: format!("not a sweep manifest ({e})"),
    })
}

/// `results.shard-I-of-N.csv` → (I, N).
fn shard_of_name(name: &str) -> Option<(usize, usize)> {
    let rest = name.strip_prefix("results.shard-")?.strip_suffix(".csv")?;
    let (i, n) = rest.split_once("-of-")?;
    Some((i.parse().ok()?, n.parse().ok()?))
}

/// Joins the shard results found in `dirs` (every `results.shard-I-of-N.csv` there; the same sweep,
/// all N parts once each) into `out/results.csv`, rows in run order: the file an unsharded sweep
/// writes. Also writes `out/sweep.json`. The runs' directories stay where the shards wrote them.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<PathBuf, SweepError> {
    let mut manifest: Option<serde_json::Value> = None;
    let mut parts: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut count: Option<usize> = None;
    for dir in dirs {
        let m = read_manifest(dir)?;
        if let Some(first) = &manifest {
            if first.get("fingerprint") != m.get("fingerprint") {
                return Err(SweepError::Mismatch {
                    path: dir.clone(),
                    message: "holds a different sweep than the directories before it".into(),
                });
            }
        }
        manifest.get_or_insert(m);
        let entries = std::fs::read_dir(dir).map_err(io("cannot list", dir))?;
        for e in entries {
            let e = e.map_err(io("cannot list", dir))?;
            let Some((i, n)) = shard_of_name(&e.file_name().to_string_lossy()) else {
                continue;
            };
            if *count.get_or_insert(n) != n {
                return Err(SweepError::Mismatch {
                    path: e.path(),
                    message: format!("is one of {n} parts, others are of {}", count.unwrap_or(0)),
                });
            }
            let path = e.path();
            let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
            if let Some(prev) = parts.get(&i) {
                if canon(prev) != canon(&path) {
                    return Err(SweepError::Mismatch {
                        path,
                        message: format!("part {i} is also in {}", prev.display()),
                    });
                }
            }
            parts.insert(i, path);
        }
    }
    let manifest = manifest.ok_or_else(|| SweepError::Shard("no directories to merge".into()))?;
    let n = count.ok_or_else(|| SweepError::Mismatch {
        path: dirs[0].clone(),
        message: "no results.shard-I-of-N.csv files".into(),
    })?;
    if let Some(missing) = (0..n).find(|i| !parts.contains_key(i)) {
        return Err(SweepError::Mismatch {
            path: dirs[0].clone(),
            message: format!(
                "part {missing} of {n} (results.shard-{missing}-of-{n}.csv) is missing"
            ),
        });
    }
    let expected = manifest.get("runs").and_then(|r| r.as_u64()).unwrap_or(0) as usize;
    let ids = id_format(&manifest);
    let mut header: Option<Vec<String>> = None;
    let mut rows: Vec<Vec<String>> = Vec::new();
    for (&i, path) in &parts {
        let (h, r) = read_csv(path)?;
        // Compared with the sweep's columns (sweep.json), not with another part, so that the
        // part at fault is the one named.
        let columns: Option<Vec<String>> = manifest
            .get("columns")
            .and_then(|c| serde_json::from_value(c.clone()).ok());
        let reference = columns.as_ref().or(header.as_ref());
        if h.first().map(String::as_str) != Some("run") || reference.is_some_and(|c| *c != h) {
            return Err(SweepError::Mismatch {
                path: path.clone(),
                message: if h.is_empty() {
                    "is empty, not a results file".into()
                } else {
                    "has other columns than the sweep's (sweep.json)".into()
                },
            });
        }
        header.get_or_insert(h);
        check_part(path, &r, i, n, expected, ids)?;
        rows.extend(r);
    }
    rows.sort_by(|a, b| a.first().cmp(&b.first()));
    if let Some(w) = rows.windows(2).find(|w| w[0].first() == w[1].first()) {
        return Err(SweepError::Mismatch {
            path: out.to_path_buf(),
            message: format!(
                "run {} is in two parts",
                w[0].first().map_or("", |s| s.as_str())
            ),
        });
    }
    if rows.len() != expected {
        return Err(SweepError::Mismatch {
            path: out.to_path_buf(),
            message: format!(
                "the parts hold {} runs, the sweep has {expected}",
                rows.len()
            ),
        });
    }
    std::fs::create_dir_all(out).map_err(io("cannot create", out))?;
    let mpath = out.join("sweep.json");
    match std::fs::read_to_string(&mpath) {
        Ok(_) => {
            if read_manifest(out)?.get("fingerprint") != manifest.get("fingerprint") {
                return Err(SweepError::Mismatch {
                    path: out.to_path_buf(),
                    message: "holds a different sweep".into(),
                });
            }
        }
        Err(_) => write_atomic(
            &mpath,
            serde_json::to_string_pretty(&manifest)
                .unwrap_or_default()
                .as_bytes(),
        )?,
    }
    let path = out.join("results.csv");
    let refs: Vec<&[String]> = rows.iter().map(Vec::as_slice).collect();
    write_csv(&path, &header.unwrap_or_default(), &refs)?;
    Ok(path)
}

/// (grid points, samples, sampled) of a manifest, None for one written before they were kept.
fn id_format(manifest: &serde_json::Value) -> Option<(usize, usize, bool)> {
    let num = |k: &str| manifest.get(k)?.as_u64().map(|n| n as usize);
    Some((
        num("grid_points")?,
        num("samples")?,
        manifest.get("sampled")?.as_bool()?,
    ))
}

/// Part `i` of `n` holds exactly its own runs (the indices that are `i` modulo `n`), each a run
/// id of the sweep: a row whose id was changed, or a part with rows missing, is blamed on
/// that part's file.
fn check_part(
    path: &Path,
    rows: &[Vec<String>],
    i: usize,
    n: usize,
    runs: usize,
    ids: Option<(usize, usize, bool)>,
) -> Result<(), SweepError> {
    let bad = |message: String| SweepError::Mismatch {
        path: path.to_path_buf(),
        message,
    };
    let want = if i < runs { (runs - i).div_ceil(n) } else { 0 };
    if rows.len() != want {
        return Err(bad(format!(
            "part {i} of {n} holds {} rows, its runs are {want}",
            rows.len()
        )));
    }
    let Some((points, samples, sampled)) = ids else {
        return Ok(());
    };
    for r in rows {
        let id = r.first().map_or("", String::as_str);
        match parse_id(id, points, samples, sampled) {
            Some(k) if k % n == i => {}
            Some(k) => {
                return Err(bad(format!(
                    "row `{id}` is run {k}, which belongs to part {} of {n}, not to part {i}",
                    k % n
                )))
            }
            None => return Err(bad(format!("row `{id}` is no run id of this sweep"))),
        }
    }
    Ok(())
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

    #[test]
    fn draws_are_pure_functions_of_seed_and_key() {
        let k = RandomKey {
            key: "mismatch.object_mass_scale".into(),
            dist: Dist::Uniform {
                lo: vec![0.5],
                hi: vec![1.5],
            },
            scalar: true,
            line: 1,
        };
        let s = sample_seed(7, 3);
        assert_eq!(k.draw(s), k.draw(s));
        assert_ne!(k.draw(s), k.draw(sample_seed(7, 4)));
        assert_ne!(k.draw(s), k.draw(sample_seed(8, 3)));
        let mut sum = 0.0;
        for i in 0..2000 {
            let x = k.draw(sample_seed(1, i)).as_float().unwrap();
            assert!((0.5..=1.5).contains(&x));
            sum += x;
        }
        assert!((sum / 2000.0 - 1.0).abs() < 0.03, "mean {}", sum / 2000.0);
        let n = RandomKey {
            key: "object.initial_pose_error".into(),
            dist: Dist::Normal {
                mean: vec![1.0, 0.0],
                std: vec![0.0, 2.0],
            },
            scalar: false,
            line: 1,
        };
        let d = n.draw(s);
        let a = d.as_array().unwrap();
        assert_eq!(a[0].as_float(), Some(1.0));
        assert!(a[1].as_float().unwrap().abs() < 20.0);
        assert!(sample_seed(u64::MAX, usize::MAX) < 1 << 53);
    }

    #[test]
    fn distributions_parse_scalars_vectors_and_broadcast() {
        let v = |s: &str| {
            toml::from_str::<toml::Table>(&format!("v = {s}"))
                .unwrap()
                .remove("v")
                .unwrap()
        };
        assert_eq!(
            parse_dist(&v("{ uniform = [1, 2.5] }")).unwrap(),
            (
                Dist::Uniform {
                    lo: vec![1.0],
                    hi: vec![2.5]
                },
                true
            )
        );
        assert_eq!(
            parse_dist(&v("{ normal = { mean = [0.0, 1.0], std = 0.1 } }")).unwrap(),
            (
                Dist::Normal {
                    mean: vec![0.0, 1.0],
                    std: vec![0.1, 0.1]
                },
                false
            )
        );
        for bad in [
            "{ uniform = [1.0] }",
            "{ uniform = [[1.0, 2.0], [3.0]] }",
            "{ normal = { mean = 0.0 } }",
            "{ normal = { mean = 0.0, std = -1.0 } }",
            "{ poisson = 3 }",
            "1.0",
        ] {
            assert!(parse_dist(&v(bad)).is_err(), "{bad}");
        }
    }
}
