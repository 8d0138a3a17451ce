//! A run's input files in its log and back: [`attach`] writes every file the scenario read (the
//! scenario, its includes, the object file, the URDFs) as attachments and the metadata record
//! `inputs` (where each came from, how the scenario was loaded); [`extract`] writes them out again
//! with their layout for `coop run --from` (docs/mcap.md).

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::{Component, Path, PathBuf};

use coop_log::{LogFile, RunLog};

use coop_scenario::Relocation;
use coop_sim::scenario::LoadRecord;
use coop_sim::ScenarioSpec;
use coop_sim::SimError;

/// Name of the metadata record that lists the inputs.
pub const METADATA: &str = "inputs";
/// Key of the top scenario file's attachment name.
const SCENARIO_KEY: &str = "scenario";
/// Key prefix of an input's original path: `file:<attachment name>`.
const FILE_PREFIX: &str = "file:";
/// Key of the `--controller` given, if any.
const CONTROLLER_KEY: &str = "controller";
/// Key of the overrides, a JSON array of `KEY=VALUE` texts.
const SETS_KEY: &str = "sets";
/// Most input files a log may list (a scenario reads a handful: its includes, object files and
/// URDFs); a crafted `inputs` record listing more is refused before anything is written.
pub const MAX_INPUTS: usize = 4096;

/// A log's attachments by name (the first of each name), built once: every input is then found
/// in constant time.
type ByName<'a> = HashMap<&'a str, &'a coop_log::AttachmentRecord>;

fn by_name(file: &LogFile) -> ByName<'_> {
    let mut m = HashMap::new();
    for a in file.attachments() {
        m.entry(a.name.as_str()).or_insert(a);
    }
    m
}

pub use coop_scenario::normalize;

/// Attaches every input file of `s` to `log`, each once, under its file name (made unique: `_2`,
/// `_3`, … before the extension), and writes the metadata record [`METADATA`].
pub fn attach(log: &mut RunLog, s: &ScenarioSpec) -> Result<(), SimError> {
    let out_err = |e: coop_log::LogError| SimError::Output(e.to_string());
    let mut names: Vec<String> = Vec::new();
    let mut seen: Vec<PathBuf> = Vec::new();
    let mut meta = BTreeMap::new();
    let tomls = s.files.iter().chain([&s.object.file]);
    let urdfs = s.arms.iter().map(|a| &a.urdf);
    for (f, urdf) in tomls.map(|f| (f, false)).chain(urdfs.map(|f| (f, true))) {
        let abs = normalize(f);
        if seen.contains(&abs) {
            continue;
        }
        let name = attachment_name(&mut names, f);
        if urdf {
            log.attach_urdf(&name, f).map_err(out_err)?;
        } else {
            log.attach_scenario(&name, f).map_err(out_err)?;
        }
        if normalize(&s.path) == abs {
            meta.insert(SCENARIO_KEY.to_string(), name.clone());
        }
        meta.insert(format!("{FILE_PREFIX}{name}"), abs.display().to_string());
        seen.push(abs);
    }
    let l = &s.loaded_with;
    if let Some(c) = &l.controller {
        meta.insert(CONTROLLER_KEY.to_string(), c.clone());
    }
    let sets = serde_json::to_string(&l.sets).map_err(|e| SimError::Output(e.to_string()))?;
    meta.insert(SETS_KEY.to_string(), sets);
    log.logger().add_metadata(METADATA, &meta).map_err(out_err)
}

/// The file name of `path`, with `_2`, `_3`, … before the extension when `taken` has it already
/// (two includes named `common.toml` in different folders); recorded in `taken`.
fn attachment_name(taken: &mut Vec<String>, path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".into());
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let mut name = format!("{stem}{ext}");
    let mut k = 2;
    while taken.contains(&name) {
        name = format!("{stem}_{k}{ext}");
        k += 1;
    }
    taken.push(name.clone());
    name
}

/// A log's inputs, written out by [`extract`]: load `scenario` with `relocation` and the options
/// of `loaded_with` to run what the log ran.
#[derive(Debug, Clone)]
pub struct Extracted {
    /// The top scenario file, extracted.
    pub scenario: PathBuf,
    /// The original tree → the extracted one (for absolute references in the files).
    pub relocation: Relocation,
    /// `--controller` and the overrides of the original run.
    pub loaded_with: LoadRecord,
}

/// Writes the input files attached to the log `log` under `dir` (created; it must not exist or be
/// empty), each at its original path relative to the deepest folder holding them all, so that
/// relative includes, object files and URDF paths resolve. The names in the log are untrusted:
/// an attachment name or recorded path that could reach outside `dir` (`..`, a root, a
/// separator in a name) is refused, and nothing is written outside `dir`. The record is checked
/// whole before anything is written.
pub fn extract(log: &Path, dir: &Path) -> Result<Extracted, SimError> {
    let bad = |message: String| SimError::Inputs {
        file: log.to_path_buf(),
        message,
    };
    let file = coop_log::read(log).map_err(|e| bad(format!("not a readable MCAP log: {e}")))?;
    let meta = file.metadata_named(METADATA).ok_or_else(|| {
        bad(format!(
            "no `{METADATA}` metadata record (a log written before coop-sim recorded its inputs, or \
             not a coop run log): it cannot be re-run"
        ))
    })?;
    let v = &meta.values;
    let top = v.get(SCENARIO_KEY).ok_or_else(|| {
        bad(format!(
            "the `{METADATA}` record names no `{SCENARIO_KEY}` file"
        ))
    })?;
    let attached = by_name(&file);
    let files = recorded_files(&attached, v).map_err(&bad)?;
    if !files.iter().any(|(n, _)| n == top) {
        return Err(bad(format!(
            "the scenario `{top}` is not among the recorded inputs"
        )));
    }
    let loaded_with = LoadRecord {
        controller: v.get(CONTROLLER_KEY).cloned(),
        sets: match v.get(SETS_KEY) {
            Some(text) => serde_json::from_str(text).map_err(|e| {
                bad(format!(
                    "`{METADATA}` key `{SETS_KEY}` is not a JSON array of strings: {e}"
                ))
            })?,
            None => {
                return Err(bad(format!(
                    "the `{METADATA}` record has no `{SETS_KEY}` key"
                )))
            }
        },
    };
    let root = common_root(files.iter().map(|(_, p)| p.as_path()));
    create_empty_dir(dir).map_err(&bad)?;
    let mut scenario = None;
    for (name, original) in &files {
        let rel = original
            .strip_prefix(&root)
            .map_err(|_| bad(format!("`{name}`: path outside the common folder")))?;
        let target = dir.join(rel);
        write_new(&target, &attachment(&attached, name).map_err(&bad)?.data)
            .map_err(|e| bad(format!("cannot write `{}`: {e}", target.display())))?;
        if name == top {
            scenario = Some(target);
        }
    }
    Ok(Extracted {
        scenario: scenario.unwrap_or_default(),
        relocation: Relocation {
            from: root,
            to: dir.to_path_buf(),
        },
        loaded_with,
    })
}

/// The (attachment name, original path) of every `file:` key, checked: a name is one plain file
/// name, a path absolute with no `.` or `..`, and every attachment is there.
fn recorded_files(
    file: &ByName,
    v: &BTreeMap<String, String>,
) -> Result<Vec<(String, PathBuf)>, String> {
    let mut out = Vec::new();
    for (key, path) in v {
        let Some(name) = key.strip_prefix(FILE_PREFIX) else {
            continue;
        };
        if out.len() == MAX_INPUTS {
            return Err(format!(
                "the `{METADATA}` record lists more than {MAX_INPUTS} input files: refused"
            ));
        }
        let plain = Path::new(name).components().collect::<Vec<_>>();
        if !matches!(plain.as_slice(), [Component::Normal(n)] if *n == std::ffi::OsStr::new(name)) {
            return Err(format!(
                "attachment name `{name}` is not a plain file name: refused"
            ));
        }
        let p = PathBuf::from(path);
        let clean = p.is_absolute()
            && p.components().all(|c| {
                matches!(
                    c,
                    Component::RootDir | Component::Prefix(_) | Component::Normal(_)
                )
            });
        if !clean || p.file_name().is_none() {
            return Err(format!(
                "`{name}`: recorded path `{path}` is not an absolute path without `.` or `..`: refused"
            ));
        }
        attachment(file, name)?;
        out.push((name.to_string(), p));
    }
    if out.is_empty() {
        return Err(format!("the `{METADATA}` record lists no input files"));
    }
    Ok(out)
}

fn attachment<'a>(file: &ByName<'a>, name: &str) -> Result<&'a coop_log::AttachmentRecord, String> {
    file.get(name)
        .copied()
        .ok_or_else(|| format!("the input `{name}` is listed in `{METADATA}` but not attached"))
}

/// The deepest folder holding every one of `paths` (absolute files).
fn common_root<'a>(mut paths: impl Iterator<Item = &'a Path>) -> PathBuf {
    let first = paths
        .next()
        .and_then(Path::parent)
        .unwrap_or(Path::new("/"));
    let mut root = first.to_path_buf();
    for p in paths {
        while !p.starts_with(&root) {
            if !root.pop() {
                break;
            }
        }
    }
    root
}

/// Creates `dir` (and its parents); an existing `dir` must be empty.
fn create_empty_dir(dir: &Path) -> Result<(), String> {
    if let Ok(mut entries) = std::fs::read_dir(dir) {
        if entries.next().is_some() {
            return Err(format!(
                "`{}` exists and is not empty: the inputs are extracted into a fresh folder",
                dir.display()
            ));
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create `{}`: {e}", dir.display()))
}

/// Writes a new file at `path` (its folders created), refusing to replace anything.
fn write_new(path: &Path, data: &[u8]) -> std::io::Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)?;
    f.write_all(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_removes_dots_lexically() {
        assert_eq!(
            normalize(Path::new("/a/b/../c/./d.toml")),
            PathBuf::from("/a/c/d.toml")
        );
        assert!(normalize(Path::new("x.toml")).is_absolute());
    }

    #[test]
    fn common_root_is_the_deepest_shared_folder() {
        let ps = [
            PathBuf::from("/w/ex/a/s.toml"),
            PathBuf::from("/w/ex/a/common.toml"),
            PathBuf::from("/w/robots/r.urdf"),
        ];
        assert_eq!(
            common_root(ps.iter().map(PathBuf::as_path)),
            PathBuf::from("/w")
        );
        let one = [PathBuf::from("/w/ex/s.toml")];
        assert_eq!(
            common_root(one.iter().map(PathBuf::as_path)),
            PathBuf::from("/w/ex")
        );
        let apart = [PathBuf::from("/a/s.toml"), PathBuf::from("/b/r.urdf")];
        assert_eq!(
            common_root(apart.iter().map(PathBuf::as_path)),
            PathBuf::from("/")
        );
    }
}
