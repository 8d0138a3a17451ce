//! Builds the selected controller from its `[controllers.NAME]` entry (coop-control's gain
//! structs; unknown keys rejected, errors naming the file, the entry's line and the key).
//!
//! `kind` = `"ftismc"` (FtismcGains), `"backstepping"` (the nominal finite-time backstepping law
//! alone), `"ctc"` or `"pd_g"` (PdGains). An optional `preset` (`"paper"`, default, or `"tuned"` for
//! FTISMC; `"smooth"` for backstepping) gives the starting values; every other key overrides the
//! preset key by key (nested tables merge, a table with a different `kind` replaces the preset's).
//!
//! The kinds form a registry ([`register_controller`]): the built-ins are registered the same way a
//! user's binary registers its own object-level controller, and scenario loading, `coop check`,
//! coop-runs' `run_scenario` and the sweeps accept `kind = "<registered>"`.

use std::sync::{Arc, OnceLock, RwLock};

use coop_control::{
    Alpha1Derivative, BacksteppingGains, ComputedTorque, Controller, FiniteTimeBackstepping,
    Ftismc, FtismcGains, ObserverConfig, PdGains, PdGravity, PoseSpace,
};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

use nalgebra::{Isometry3, Vector3};

use crate::scenario::{ControllerEntry, Table};
use crate::{ScenarioError, SimError};

/// What the run needs to know about the controller beyond the trait.
#[derive(Debug, Clone)]
pub struct ControllerInfo {
    /// The entry's name (`[controllers.NAME]`).
    pub name: String,
    /// Its kind.
    pub kind: String,
    /// Which observer runs: `"ftdo"`, `"linear"` or `None`.
    pub observer: Option<&'static str>,
    /// Whether the controller has a sliding variable σ (FTISMC).
    pub has_sigma: bool,
    /// The resolved gains, for the summary.
    pub gains: serde_json::Value,
}

fn merge(base: &mut Table, over: &Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(Value::Object(b)), Value::Object(o))
                if b.get("kind") == o.get("kind") || o.get("kind").is_none() =>
            {
                merge(b, o)
            }
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The TOML name of a value's type, as a file's error names it.
pub fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(n) if n.is_f64() => "float",
        Value::Number(_) => "integer",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "table",
    }
}

fn err(entry: &ControllerEntry, key: &str, message: String) -> SimError {
    let (line, column) = crate::scenario::locate_key(&entry.file, entry.line, &message, key);
    SimError::Scenario(ScenarioError::Toml {
        file: entry.file.clone(),
        line,
        column,
        key: if key.is_empty() {
            format!("controllers.{}", entry.name)
        } else {
            format!("controllers.{}.{key}", entry.name)
        },
        message,
    })
}

/// Decodes a `[controllers.NAME]` table into `T` (a serde struct; `#[serde(deny_unknown_fields)]`
/// refuses unknown keys): the entry's `preset` key (default: the first of `presets`) gives the
/// starting values, every other key overrides them key by key. Errors name the file, the line of
/// the key and the key. What a registered kind's constructor uses for its own gains.
pub fn resolve<T: Serialize + DeserializeOwned>(
    entry: &ControllerEntry,
    presets: &[(&str, T)],
) -> Result<T, SimError> {
    let mut params = entry.params.clone();
    let preset = match params.remove("preset") {
        None => presets[0].0.to_string(),
        Some(Value::String(s)) => s,
        Some(other) => {
            return Err(err(
                entry,
                "preset",
                format!("expected a string, found {}", type_name(&other)),
            ))
        }
    };
    let Some((_, base)) = presets.iter().find(|(n, _)| *n == preset) else {
        let names: Vec<_> = presets.iter().map(|(n, _)| *n).collect();
        return Err(err(
            entry,
            "preset",
            format!("unknown preset \"{preset}\" (known: {})", names.join(", ")),
        ));
    };
    let mut table = match serde_json::to_value(base) {
        Ok(Value::Object(t)) => t,
        Ok(_) => Table::new(),
        Err(e) => {
            return Err(err(
                entry,
                "",
                format!("internal: preset does not serialise: {e}"),
            ))
        }
    };
    merge(&mut table, &params);
    serde_json::from_value::<T>(Value::Object(table))
        .map_err(|e| err(entry, "", e.to_string().trim().replace('\n', "; ")))
}

/// `kind = "backstepping"`'s keys.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Bs {
    #[serde(default)]
    gains: BacksteppingGains,
    #[serde(default)]
    alpha1_derivative: Alpha1Derivative,
}

fn bs_presets() -> [(&'static str, Bs); 2] {
    let with = |gains| Bs {
        gains,
        alpha1_derivative: Alpha1Derivative::default(),
    };
    [
        ("paper", with(BacksteppingGains::paper())),
        ("smooth", with(BacksteppingGains::smooth())),
    ]
}

fn ftismc_presets() -> [(&'static str, FtismcGains); 2] {
    [
        ("paper", FtismcGains::paper()),
        ("tuned", FtismcGains::tuned()),
    ]
}

/// A built controller and what the run needs to know of it.
pub type Built<P, const D: usize> = (Box<dyn Controller<P, D> + Send>, ControllerInfo);

/// A constructor of a kind for one object dimension.
pub type Constructor<P, const D: usize> =
    Box<dyn Fn(&ControllerEntry) -> Result<Built<P, D>, SimError> + Send + Sync>;

/// The check of a kind's keys when a scenario loads (no dimension known yet).
pub type Check = Box<dyn Fn(&ControllerEntry) -> Result<(), SimError> + Send + Sync>;

/// A controller kind: its constructors for planar (d = 3) and spatial (d = 6) objects, each
/// receiving the `[controllers.NAME]` entry (decode its keys with [`resolve`]), and the check of
/// the entry's keys that scenario loading runs on an override (decode them with [`resolve`] and
/// drop the result).
pub struct ControllerKind {
    /// Decodes the entry's keys (errors located as [`resolve`]'s), without building.
    pub check: Check,
    /// For planar objects.
    pub planar: Constructor<Vector3<f64>, 3>,
    /// For spatial objects.
    pub spatial: Constructor<Isometry3<f64>, 6>,
}

/// A built-in kind: one constructor generic over the dimension, and the check that decodes its
/// keys without building.
macro_rules! built_in {
    ($f:ident, $check:expr) => {
        ControllerKind {
            check: Box::new($check),
            planar: Box::new($f::<Vector3<f64>, 3>),
            spatial: Box::new($f::<Isometry3<f64>, 6>),
        }
    };
}

type Registry = RwLock<Vec<(String, Arc<ControllerKind>)>>;

fn registry() -> &'static Registry {
    static REGISTRY: OnceLock<Registry> = OnceLock::new();
    REGISTRY.get_or_init(|| {
        let pd = |e: &ControllerEntry| resolve(e, &[("paper", PdGains::default())]).map(drop);
        let built_in: [(&str, ControllerKind); 4] = [
            (
                "ftismc",
                built_in!(ftismc, |e: &ControllerEntry| resolve(e, &ftismc_presets())
                    .map(drop)),
            ),
            (
                "backstepping",
                built_in!(backstepping, |e: &ControllerEntry| resolve(
                    e,
                    &bs_presets()
                )
                .map(drop)),
            ),
            ("ctc", built_in!(ctc, pd)),
            ("pd_g", built_in!(pd_g, pd)),
        ];
        RwLock::new(
            built_in
                .into_iter()
                .map(|(n, k)| (n.to_string(), Arc::new(k)))
                .collect(),
        )
    })
}

/// Registers the controller kind `name` for this process: scenario files may then say
/// `kind = "name"` in a `[controllers.X]` table, and loading, validation (`coop check`'s
/// coop-runs' `feasibility`), coop-runs' `run_scenario`, [`crate::Simulation`] and the sweeps build it
/// with `kind`'s constructor. Refused for a name already registered (the built-ins `ftismc`,
/// `backstepping`, `ctc` and `pd_g` among them) or one that is not a plain identifier.
pub fn register_controller(name: &str, kind: ControllerKind) -> Result<(), SimError> {
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(SimError::Config(format!(
            "register_controller: \"{name}\" is not a kind name (letters, digits, _ and -)"
        )));
    }
    let mut reg = registry()
        .write()
        .map_err(|_| SimError::Config("the controller registry is poisoned".into()))?;
    if reg.iter().any(|(n, _)| n == name) {
        return Err(SimError::Config(format!(
            "register_controller: the controller kind \"{name}\" is already registered"
        )));
    }
    reg.push((name.to_string(), Arc::new(kind)));
    Ok(())
}

/// The registered controller kinds, in registration order (the built-ins first).
pub fn controller_kinds() -> Vec<String> {
    registry()
        .read()
        .map(|r| r.iter().map(|(n, _)| n.clone()).collect())
        .unwrap_or_default()
}

fn lookup(entry: &ControllerEntry) -> Result<Arc<ControllerKind>, SimError> {
    let reg = registry()
        .read()
        .map_err(|_| SimError::Config("the controller registry is poisoned".into()))?;
    if let Some((_, k)) = reg.iter().find(|(n, _)| *n == entry.kind) {
        return Ok(k.clone());
    }
    let names: Vec<&str> = reg.iter().map(|(n, _)| n.as_str()).collect();
    Err(err(
        entry,
        "kind",
        format!(
            "unknown controller kind \"{}\" (known: {})",
            entry.kind,
            names.join(", ")
        ),
    ))
}

/// Decodes the entry's keys with its kind's check, without building the controller (no
/// dimension needed): a scenario override is checked when the scenario loads.
pub fn check_params(entry: &ControllerEntry) -> Result<(), SimError> {
    let kind = lookup(entry)?;
    (kind.check)(entry)
}

/// Builds the controller of `entry` for configuration space `P`, with its kind's constructor.
pub fn build_controller<P: Construct<D>, const D: usize>(
    entry: &ControllerEntry,
) -> Result<Built<P, D>, SimError> {
    let kind = lookup(entry)?;
    P::construct(&kind, entry)
}

/// A configuration space a controller kind has a constructor for: planar (`Vector3<f64>`, D = 3)
/// or spatial (`Isometry3<f64>`, D = 6); every `SimPose` is one.
pub trait Construct<const D: usize>: PoseSpace<D> + Sized {
    /// Builds a controller of `kind` for this configuration space (its planar or spatial
    /// constructor).
    fn construct(
        kind: &ControllerKind,
        entry: &ControllerEntry,
    ) -> Result<Built<Self, D>, SimError>;
}

impl Construct<3> for Vector3<f64> {
    fn construct(
        kind: &ControllerKind,
        entry: &ControllerEntry,
    ) -> Result<Built<Self, 3>, SimError> {
        (kind.planar)(entry)
    }
}

impl Construct<6> for Isometry3<f64> {
    fn construct(
        kind: &ControllerKind,
        entry: &ControllerEntry,
    ) -> Result<Built<Self, 6>, SimError> {
        (kind.spatial)(entry)
    }
}

fn info(
    entry: &ControllerEntry,
    observer: Option<&'static str>,
    has_sigma: bool,
    gains: serde_json::Value,
) -> ControllerInfo {
    ControllerInfo {
        name: entry.name.clone(),
        kind: entry.kind.clone(),
        observer,
        has_sigma,
        gains,
    }
}

fn gain_err(entry: &ControllerEntry) -> impl Fn(coop_control::GainError) -> SimError + '_ {
    move |e| err(entry, "", e.to_string())
}

fn json(v: &dyn erased::Json) -> serde_json::Value {
    v.json()
}

/// `kind = "ftismc"`: FtismcGains with the `paper` / `tuned` presets.
fn ftismc<P: PoseSpace<D>, const D: usize>(
    entry: &ControllerEntry,
) -> Result<Built<P, D>, SimError> {
    let g: FtismcGains = resolve(entry, &ftismc_presets())?;
    let observer = match g.observer {
        ObserverConfig::Ftdo(_) => Some("ftdo"),
        ObserverConfig::Linear(_) => Some("linear"),
        _ => None,
    };
    let c = Ftismc::<D>::new(g).map_err(gain_err(entry))?;
    Ok((Box::new(c), info(entry, observer, true, json(&g))))
}

/// `kind = "backstepping"`: the nominal finite-time backstepping law alone.
fn backstepping<P: PoseSpace<D>, const D: usize>(
    entry: &ControllerEntry,
) -> Result<Built<P, D>, SimError> {
    let g: Bs = resolve(entry, &bs_presets())?;
    let c =
        FiniteTimeBackstepping::<D>::new(g.gains, g.alpha1_derivative).map_err(gain_err(entry))?;
    Ok((Box::new(c), info(entry, None, false, json(&g))))
}

/// `kind = "ctc"`: computed torque in object space (PdGains).
fn ctc<P: PoseSpace<D>, const D: usize>(entry: &ControllerEntry) -> Result<Built<P, D>, SimError> {
    let g: PdGains = resolve(entry, &[("paper", PdGains::default())])?;
    let c = ComputedTorque::<D>::new(g).map_err(gain_err(entry))?;
    Ok((Box::new(c), info(entry, None, false, json(&g))))
}

/// `kind = "pd_g"`: PD plus gravity compensation (PdGains).
fn pd_g<P: PoseSpace<D>, const D: usize>(entry: &ControllerEntry) -> Result<Built<P, D>, SimError> {
    let g: PdGains = resolve(entry, &[("paper", PdGains::default())])?;
    let c = PdGravity::<D>::new(g).map_err(gain_err(entry))?;
    Ok((Box::new(c), info(entry, None, false, json(&g))))
}

mod erased {
    /// Serialises anything serde can into JSON (for the summary).
    pub trait Json {
        fn json(&self) -> serde_json::Value;
    }
    impl<T: serde::Serialize> Json for T {
        fn json(&self) -> serde_json::Value {
            serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
        }
    }
}
