//! A sweep file (docs/sweeps.md): its TOML read, its shape checked and its `[set]`, `[grid]` and
//! `[random]` tables parsed into keys and distributions, each with its line (nothing is loaded or
//! drawn here; coop-runs plans and runs the sweep).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::{Override, ScenarioValue};

/// What is wrong with a sweep file.
#[derive(Debug)]
pub enum SweepFileError {
    /// It could not be read.
    Io {
        /// The sweep file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Its TOML or one of its keys is wrong.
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
}

impl std::fmt::Display for SweepFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SweepFileError::Io { path, source } => {
                write!(f, "cannot read sweep file `{}`: {source}", path.display())
            }
            SweepFileError::File {
                file,
                line,
                key,
                message,
            } => write!(f, "{}:{line}: `{key}`: {message}", file.display()),
        }
    }
}

impl std::error::Error for SweepFileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SweepFileError::Io { source, .. } => Some(source),
            SweepFileError::File { .. } => None,
        }
    }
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
    pub values: Vec<ScenarioValue>,
    /// Line in the sweep file.
    pub line: usize,
}

/// A sweep file as written: its keys, parsed and in file order, nothing loaded or drawn.
#[derive(Debug, Clone)]
pub struct SweepFile {
    /// The file's text (hashed into the fingerprint).
    pub text: String,
    /// The scenario file, resolved against the sweep file.
    pub scenario: PathBuf,
    /// `[set]`.
    pub set: Vec<Override>,
    /// `[grid]`.
    pub grid: Vec<GridKey>,
    /// `[random]` keys.
    pub random: Vec<RandomKey>,
    /// `[random] samples` (1 without `[random]`).
    pub samples: usize,
    /// `[random] seed`.
    pub seed: u64,
    /// `[random] seed_keys`.
    pub seed_keys: Vec<String>,
    /// 1-based lines of the keys.
    pub lines: BTreeMap<String, usize>,
}

/// Reads and parses the sweep file `path` (errors name its line and key).
pub fn read_sweep_file(path: &Path) -> Result<SweepFile, SweepFileError> {
    let text = coop_dynamics::read_text(path).map_err(|source| SweepFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file_err = |line: usize, key: &str, message: String| SweepFileError::File {
        file: path.to_path_buf(),
        line,
        key: key.to_string(),
        message,
    };
    check_shape(&text).map_err(|(line, key, message)| file_err(line, &key, message))?;
    let f: SweepToml = toml::from_str(&text).map_err(|e| {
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
        set.push(Override::new(k, ScenarioValue(v), origin(line)));
    }
    let mut grid = Vec::new();
    for (key, v, line) in in_file_order(&text, f.grid) {
        let values = match v {
            toml::Value::Array(a) if !a.is_empty() => a.into_iter().map(ScenarioValue).collect(),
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
    Ok(SweepFile {
        text,
        scenario,
        set,
        grid,
        random,
        samples,
        seed,
        seed_keys,
        lines,
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepToml {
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

type FileErr<'a> = dyn Fn(usize, &str, String) -> SweepFileError + 'a;

/// `[random]`: `samples`, `seed`, `seed_keys` and the distributions.
fn parse_random(
    text: &str,
    random: Option<BTreeMap<String, toml::Spanned<toml::Value>>>,
    err: &FileErr,
) -> Result<(Vec<RandomKey>, usize, u64, Vec<String>), SweepFileError> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
