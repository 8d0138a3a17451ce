//! Overrides: `KEY=VALUE` texts (the form of a `--set` option) and a sweep's keys (docs/sweeps.md).
//!
//! An override sets one key of the scenario by its dotted path (`simulation.duration`,
//! `controllers.ctc.kp`, `mismatch.link_mass_scale.left`, `arms.left.posture.kp`,
//! `object.initial_pose_error`) after the includes are merged, key by key: the rest of its section
//! stays. The section is then decoded again by the same serde types as a file's, so an unknown key or
//! a wrong type gets the message a file gets for it (`unknown field `kpp`, expected ...`), naming the
//! key and where the override came from. Entries of an array of tables (`[[arms]]`,
//! `disturbance.sinusoids`) are addressed by index (`arms.0`) or, when they have a `name`, by name
//! (`arms.left`). A path value (`object.file`, `arms.X.urdf`) given by an override is relative to
//! the top scenario file, as if written in it.

use std::collections::BTreeMap;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Serialize;

use coop_sim::scenario::{ArmSpec, ObjectSpec};
use coop_sim::ScenarioError;

use crate::file::{
    resolve, ControllerToml, LoggingSpecFile, RawToml, Relocation, ScenarioFile, SimulationSpecFile,
};
use crate::value::ScenarioValue;

/// One override: a dotted key, the value it gets, and where it was given (for error messages).
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Dotted key, e.g. `controllers.ctc.kp`.
    pub key: String,
    /// The value, typed as in a TOML file.
    pub value: ScenarioValue,
    /// Where it comes from, e.g. `--set controllers.ctc.kp=20` or `sweep.toml:7`.
    pub origin: String,
}

/// The top-level keys of a scenario file (for the unknown-key message).
const TOP_KEYS: &[&str] = &[
    "include",
    "name",
    "description",
    "gravity",
    "object",
    "arms",
    "reference",
    "controller",
    "controllers",
    "disturbance",
    "mismatch",
    "faults",
    "simulation",
    "logging",
    "distribution",
];

impl Override {
    /// Most dotted parts a key may have (the deepest key of a scenario has 5: a longer one is a
    /// typo or hostile, and refused before it is walked).
    pub const MAX_KEY_PARTS: usize = 32;
    /// Most nesting levels of an override's value (arrays and tables inside one another).
    pub const MAX_VALUE_DEPTH: usize = 32;

    /// An override of `key` by `value`, given at `origin`.
    pub fn new(
        key: impl Into<String>,
        value: ScenarioValue,
        origin: impl Into<String>,
    ) -> Override {
        Override {
            key: key.into(),
            value,
            origin: origin.into(),
        }
    }

    /// `simulation.max_plant_steps` without limit: the CLI's `--allow-long`, for a run meant to
    /// exceed [`coop_sim::validate::MAX_PLANT_STEPS`].
    pub fn allow_long() -> Override {
        Override::new(
            "simulation.max_plant_steps",
            ScenarioValue::integer(i64::MAX),
            "--allow-long",
        )
    }

    /// Parses the CLI's `KEY=VALUE`. VALUE is a TOML value (`20`, `5.0`, `true`, `[0.0, 0.1]`,
    /// `"text"`, `{ left = 1.1 }`); text that is not one is taken as a string (`controller=ctc`).
    pub fn parse(arg: &str) -> Result<Override, ScenarioError> {
        let origin = format!("--set {}", short_key(arg));
        let bad = |key: &str, message: &str| ScenarioError::Override {
            origin: origin.clone(),
            key: key.to_string(),
            message: message.to_string(),
        };
        let Some((key, text)) = arg.split_once('=') else {
            return Err(bad(arg, "expected KEY=VALUE"));
        };
        let key = key.trim();
        check_key(key).map_err(|m| bad(&short_key(key), &m))?;
        let text = text.trim();
        let value = parse_value(text).map_or_else(|| ScenarioValue::string(text), ScenarioValue);
        Ok(Override::new(key, value, origin))
    }
}

/// `key` with at most [`Override::MAX_KEY_PARTS`] parts, none empty.
fn check_key(key: &str) -> Result<(), String> {
    let parts = key.split('.').count();
    if parts > Override::MAX_KEY_PARTS {
        return Err(format!(
            "{parts} dotted parts, more than the {} a key may have",
            Override::MAX_KEY_PARTS
        ));
    }
    if key.is_empty() || key.split('.').any(|s| s.trim().is_empty()) {
        return Err("empty key or key part".into());
    }
    Ok(())
}

/// A key (or `KEY=VALUE`) for a message: itself, or its first 80 characters and its length.
fn short_key(key: &str) -> String {
    match key.char_indices().nth(80) {
        None => key.to_string(),
        Some((at, _)) => format!("{}... ({} bytes)", &key[..at], key.len()),
    }
}

/// `value` nested at most [`Override::MAX_VALUE_DEPTH`] deep (walked without recursion).
fn check_depth(value: &toml::Value) -> Result<(), String> {
    let mut stack = vec![(value, 1usize)];
    while let Some((v, depth)) = stack.pop() {
        if depth > Override::MAX_VALUE_DEPTH {
            return Err(format!(
                "the value is nested more than {} levels deep",
                Override::MAX_VALUE_DEPTH
            ));
        }
        match v {
            toml::Value::Array(a) => stack.extend(a.iter().map(|x| (x, depth + 1))),
            toml::Value::Table(t) => stack.extend(t.values().map(|x| (x, depth + 1))),
            _ => {}
        }
    }
    Ok(())
}

/// `text` as one TOML value, or None when it is not one.
fn parse_value(text: &str) -> Option<toml::Value> {
    let mut doc: toml::Table = toml::from_str(&format!("v = {text}")).ok()?;
    if doc.len() != 1 {
        return None;
    }
    doc.remove("v")
}

/// The merged scenario file that overrides apply to (borrowed from `Scenario::load_with`).
pub(crate) struct Merged<'a> {
    /// The top scenario file (relative paths in override values are resolved against it).
    pub top: &'a Path,
    /// Sections that replace as a whole in files, and the top-level scalars.
    pub file: &'a mut ScenarioFile,
    /// `[simulation]`.
    pub simulation: &'a mut SimulationSpecFile,
    /// `[logging]`.
    pub logging: &'a mut LoggingSpecFile,
    /// `[controllers.NAME]`.
    pub controllers: &'a mut BTreeMap<String, ControllerToml>,
    /// `[reference]`.
    pub reference: &'a mut Option<RawToml>,
    /// Where the input files were moved ([`Relocation`]).
    pub relocate: Option<&'a Relocation>,
}

/// Applies `sets` in order. A key with more than [`Override::MAX_KEY_PARTS`] parts or a value
/// nested more than [`Override::MAX_VALUE_DEPTH`] deep is refused before it is applied; a
/// controller entry that only overrides name (`controllers.ctcc.kp`, a typo) and that gets no
/// `kind` is refused naming that override.
pub(crate) fn apply(merged: &mut Merged, sets: &[Override]) -> Result<(), ScenarioError> {
    let existing: Vec<String> = merged.controllers.keys().cloned().collect();
    for o in sets {
        let err = |message| ScenarioError::Override {
            origin: o.origin.clone(),
            key: short_key(&o.key),
            message,
        };
        check_key(&o.key).map_err(err)?;
        check_depth(&o.value.0).map_err(err)?;
        apply_one(merged, o).map_err(err)?;
    }
    for (name, entry) in merged.controllers.iter() {
        if !entry.kind.is_empty() || existing.contains(name) {
            continue;
        }
        let Some(o) = sets.iter().find(|o| {
            let mut parts = o.key.split('.').map(str::trim);
            parts.next() == Some("controllers") && parts.next() == Some(name.as_str())
        }) else {
            continue;
        };
        return Err(ScenarioError::Override {
            origin: o.origin.clone(),
            key: o.key.clone(),
            message: format!(
                "no controller entry `{name}` in the scenario (entries: {}); a new entry needs \
                 `controllers.{name}.kind`",
                existing.join(", ")
            ),
        });
    }
    Ok(())
}

fn apply_one(m: &mut Merged, o: &Override) -> Result<(), String> {
    let path: Vec<&str> = o.key.split('.').map(str::trim).collect();
    let (head, rest) = (path[0], &path[1..]);
    let value = o.value.0.clone();
    let dir = m.top.parent().unwrap_or(Path::new(""));
    let f = &mut *m.file;
    match head {
        "include" => Err("cannot be overridden (includes are read before the overrides)".into()),
        "name" => set_typed(f.name.as_ref(), rest, value).map(|v| f.name = Some(v)),
        "description" => {
            set_typed(f.description.as_ref(), rest, value).map(|v| f.description = Some(v))
        }
        "controller" => {
            set_typed(f.controller.as_ref(), rest, value).map(|v| f.controller = Some(v))
        }
        "gravity" => set_typed(f.gravity.as_ref(), rest, value).map(|v| f.gravity = Some(v)),
        "disturbance" => {
            set_typed(f.disturbance.as_ref(), rest, value).map(|v| f.disturbance = Some(v))
        }
        "mismatch" => set_typed(f.mismatch.as_ref(), rest, value).map(|v| f.mismatch = Some(v)),
        "faults" => set_typed(f.faults.as_ref(), rest, value).map(|v| f.faults = Some(v)),
        "distribution" => {
            set_typed(f.distribution.as_ref(), rest, value).map(|v| f.distribution = Some(v))
        }
        "object" => {
            let mut new: ObjectSpec = set_typed(f.object.as_ref(), rest, value)?;
            if f.object.as_ref().map(|o| &o.file) != Some(&new.file) {
                new.file = resolve(dir, &new.file, m.relocate);
            }
            f.object = Some(new);
            Ok(())
        }
        "arms" => {
            let mut new: Vec<ArmSpec> = set_typed(f.arms.as_ref(), rest, value)?;
            let old = f.arms.as_deref().unwrap_or(&[]);
            for (i, a) in new.iter_mut().enumerate() {
                if old.get(i).map(|o| &o.urdf) != Some(&a.urdf) {
                    a.urdf = resolve(dir, &a.urdf, m.relocate);
                }
            }
            f.arms = Some(new);
            Ok(())
        }
        "simulation" => set_typed(Some(&*m.simulation), rest, value).map(|v| *m.simulation = v),
        "logging" => set_typed(Some(&*m.logging), rest, value).map(|v| *m.logging = v),
        "reference" => {
            let r = m.reference.get_or_insert_with(|| RawToml {
                table: toml::Table::new(),
                file: m.top.to_path_buf(),
                line: 1,
                overridden: Vec::new(),
            });
            let mut root = toml::Value::Table(std::mem::take(&mut r.table));
            let result = set_path(&mut root, rest, value, "reference");
            if let Some(key) = rest.first() {
                r.overridden.push((key.to_string(), o.origin.clone()));
            }
            r.table = match root {
                toml::Value::Table(t) => t,
                other => return Err(format!("expected a table, found {}", other.type_str())),
            };
            result
        }
        "controllers" => set_controller(m, rest, value),
        other => Err(format!(
            "unknown field `{other}`, expected one of {}",
            TOP_KEYS
                .iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

/// `controllers.NAME[.KEY...]`: sets a key of an entry (creating the entry if needed), then checks
/// the entry's keys against its kind's gains as building the controller would.
fn set_controller(m: &mut Merged, rest: &[&str], value: toml::Value) -> Result<(), String> {
    let Some((name, keys)) = rest.split_first() else {
        return Err("name an entry: `controllers.NAME.KEY`".into());
    };
    let entry = m
        .controllers
        .entry(name.to_string())
        .or_insert_with(|| ControllerToml {
            name: name.to_string(),
            kind: String::new(),
            params: toml::Table::new(),
            file: m.top.to_path_buf(),
            line: 1,
        });
    let mut root = toml::Value::Table(std::mem::take(&mut entry.params));
    if !entry.kind.is_empty() {
        if let toml::Value::Table(t) = &mut root {
            t.insert("kind".into(), toml::Value::String(entry.kind.clone()));
        }
    }
    let result = set_path(&mut root, keys, value, &format!("controllers.{name}"));
    let mut table = match root {
        toml::Value::Table(t) => t,
        other => return Err(format!("expected a table, found {}", other.type_str())),
    };
    match table.remove("kind") {
        Some(toml::Value::String(k)) => entry.kind = k,
        Some(other) => return Err(format!("expected a string, found {}", other.type_str())),
        None => {}
    }
    entry.params = table;
    result?;
    if entry.kind.is_empty() {
        return Ok(()); // reported as a missing `kind` once everything is applied
    }
    let entry = entry.data().map_err(|e| match e {
        ScenarioError::Toml { message, .. } => message,
        other => other.to_string(),
    })?;
    coop_sim::controllers::check_params(&entry).map_err(|e| match e {
        coop_sim::SimError::Scenario(ScenarioError::Toml { message, .. }) => message,
        other => other.to_string(),
    })
}

/// `current` (or an empty table) with the key at `rest` set to `value`, decoded again as `T`.
fn set_typed<T: Serialize + DeserializeOwned>(
    current: Option<&T>,
    rest: &[&str],
    value: toml::Value,
) -> Result<T, String> {
    let mut root = match current {
        Some(c) => toml::Value::try_from(c).map_err(|e| format!("internal: {e}"))?,
        None => toml::Value::Table(toml::Table::new()),
    };
    set_path(&mut root, rest, value, "")?;
    root.try_into::<T>()
        .map_err(|e| e.message().trim().replace('\n', "; "))
}

/// Sets the value at `path` below `root`, creating tables on the way. `at` is the dotted path of
/// `root` (for messages). Walks down without recursion.
fn set_path(
    root: &mut toml::Value,
    path: &[&str],
    value: toml::Value,
    at: &str,
) -> Result<(), String> {
    let mut node = root;
    for (depth, first) in path.iter().enumerate() {
        node = match node {
            toml::Value::Table(t) => t
                .entry(first.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new())),
            toml::Value::Array(a) => {
                let i = array_index(a, first)?;
                &mut a[i]
            }
            other => {
                let mut here: Vec<&str> = Vec::with_capacity(depth + 1);
                if !at.is_empty() {
                    here.push(at);
                }
                here.extend(&path[..depth]);
                return Err(format!(
                    "`{}` is {}, which has no key `{first}`",
                    if here.is_empty() {
                        "the value".to_string()
                    } else {
                        here.join(".")
                    },
                    other.type_str()
                ));
            }
        };
    }
    *node = value;
    Ok(())
}

/// The entry of an array of tables named by `seg`: an index, or the value of the entries' `name`.
fn array_index(a: &[toml::Value], seg: &str) -> Result<usize, String> {
    if let Ok(i) = seg.parse::<usize>() {
        return if i < a.len() {
            Ok(i)
        } else {
            Err(format!("index {i} is past the end ({} entries)", a.len()))
        };
    }
    let name_of = |v: &toml::Value| v.get("name").and_then(|n| n.as_str()).map(str::to_string);
    if let Some(i) = a.iter().position(|v| name_of(v).as_deref() == Some(seg)) {
        return Ok(i);
    }
    let names: Vec<String> = a.iter().filter_map(name_of).collect();
    Err(if names.is_empty() {
        format!(
            "no entry `{seg}`: give an index 0..{}",
            a.len().saturating_sub(1)
        )
    } else {
        format!(
            "no entry named `{seg}` (names: {}; or an index)",
            names.join(", ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_reads_toml_values_and_bare_words() {
        let o = Override::parse("controllers.ctc.kp=20").unwrap();
        assert_eq!(o.key, "controllers.ctc.kp");
        assert_eq!(o.value, ScenarioValue::integer(20));
        assert_eq!(o.origin, "--set controllers.ctc.kp=20");
        let o = Override::parse("object.initial_pose_error = [0.0, 0.1, 0]").unwrap();
        assert_eq!(o.value.items().map(|v| v.len()), Some(3));
        assert_eq!(
            Override::parse("controller=ctc").unwrap().value,
            ScenarioValue::string("ctc")
        );
        assert_eq!(
            Override::parse("name=\"a b\"").unwrap().value,
            ScenarioValue::string("a b")
        );
        assert!(Override::parse("simulation.duration").is_err());
        assert!(Override::parse("simulation..duration=1").is_err());
        assert!(Override::parse("=1").is_err());
    }

    #[test]
    fn set_path_addresses_arrays_by_index_and_name() {
        let mut v: toml::Value = toml::from_str::<toml::Table>(
            "arms = [{ name = \"left\", k = 1 }, { name = \"right\", k = 2 }]",
        )
        .unwrap()
        .into();
        set_path(&mut v, &["arms", "right", "k"], toml::Value::Integer(5), "").unwrap();
        set_path(&mut v, &["arms", "0", "k"], toml::Value::Integer(7), "").unwrap();
        assert_eq!(v["arms"][1]["k"].as_integer(), Some(5));
        assert_eq!(v["arms"][0]["k"].as_integer(), Some(7));
        let e = set_path(
            &mut v,
            &["arms", "middle", "k"],
            toml::Value::Integer(1),
            "",
        )
        .unwrap_err();
        assert!(e.contains("left, right"), "{e}");
        let e = set_path(&mut v, &["arms", "2"], toml::Value::Integer(1), "").unwrap_err();
        assert!(e.contains("2 entries"), "{e}");
        let e = set_path(
            &mut v,
            &["arms", "0", "k", "x"],
            toml::Value::Integer(1),
            "",
        )
        .unwrap_err();
        assert!(e.contains("arms.0.k"), "{e}");
    }
}
