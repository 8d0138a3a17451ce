//! Loading: each file is deserialized on its own (serde, `deny_unknown_fields` everywhere), so a
//! syntax error, unknown key or wrong type is reported with that file's path, line, column and
//! dotted key. `include = "common.toml"` (or a list) pulls in other files, relative to the
//! including file; includes are read first, in order, and the including file wins. Sections
//! replace the included section as a whole, except `[simulation]`, `[logging]` and
//! `[controllers.NAME]` entries, which merge key by key (controllers by name). Relative paths
//! (URDFs, object files) are resolved against the file that names them. The overrides then apply
//! ([`crate::overrides`]) and the result is checked ([`coop_sim::validate`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use coop_sim::scenario::{LoadRecord, LoggingSpec, ObjectReader, ScenarioSpec, SimulationSpec};
use coop_sim::ScenarioError;
use coop_system::Object;

use crate::file::{
    line_col, resolve, toml_error, ControllerToml, Includes, LoggingSpecFile, RawToml, Relocation,
    ScenarioFile, SimulationSpecFile,
};
use crate::overrides::Override;

/// How to load a scenario ([`crate::Scenario::load_with`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct LoadOptions<'a> {
    /// Replaces the file's `controller` key (the CLI's `--controller`).
    pub controller: Option<&'a str>,
    /// Overrides applied in order after the includes are merged (a sweep's keys, `KEY=VALUE` texts).
    pub sets: &'a [Override],
    /// Where a run's input files were extracted to (`coop run --from`): absolute references into
    /// the original tree read the extracted copies instead.
    pub relocate: Option<&'a Relocation>,
}

struct Loaded {
    file: ScenarioFile,
    path: PathBuf,
    text: String,
}

/// Merges one file's `[controllers.*]` entries into `controllers`: a later file's keys replace an
/// earlier one's, and the entry remembers the file and line it was last given in.
fn merge_controllers(
    l: &Loaded,
    controllers: &mut BTreeMap<String, ControllerToml>,
) -> Result<(), ScenarioError> {
    for (name, t) in l.file.controllers.iter().flatten() {
        let (line, _) = line_col(&l.text, t.span().start);
        let mut params = t.get_ref().clone();
        let kind = params.remove("kind");
        let entry = controllers
            .entry(name.clone())
            .or_insert_with(|| ControllerToml {
                name: name.clone(),
                kind: String::new(),
                params: toml::Table::new(),
                file: l.path.clone(),
                line,
            });
        entry.file = l.path.clone();
        entry.line = line;
        match kind {
            Some(toml::Value::String(k)) => entry.kind = k,
            Some(other) => {
                return Err(ScenarioError::Toml {
                    file: l.path.clone(),
                    line,
                    column: 1,
                    key: format!("controllers.{name}.kind"),
                    message: format!("expected a string, found {}", other.type_str()),
                })
            }
            None => {}
        }
        for (k, v) in params {
            entry.params.insert(k, v);
        }
    }
    Ok(())
}

fn read_file(
    path: &Path,
    what: &'static str,
    relocate: Option<&Relocation>,
    stack: &mut Vec<PathBuf>,
    out: &mut Vec<Loaded>,
) -> Result<(), ScenarioError> {
    let text = coop_dynamics::read_text(path).map_err(|source| ScenarioError::Io {
        what,
        path: path.to_path_buf(),
        source,
    })?;
    let canon = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    if stack.contains(&canon) {
        return Err(ScenarioError::IncludeCycle {
            file: stack.last().cloned().unwrap_or_default(),
            again: path.to_path_buf(),
        });
    }
    let mut file: ScenarioFile = toml::from_str(&text).map_err(|e| toml_error(path, &text, &e))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    if let Some(o) = &mut file.object {
        o.file = resolve(&dir, &o.file, relocate);
    }
    if let Some(arms) = &mut file.arms {
        for a in arms {
            a.urdf = resolve(&dir, &a.urdf, relocate);
        }
    }
    let includes = match std::mem::take(&mut file.include) {
        Includes::None => vec![],
        Includes::One(s) => vec![s],
        Includes::Many(v) => v,
    };
    stack.push(canon);
    for inc in includes {
        let inc = resolve(&dir, Path::new(&inc), relocate);
        read_file(&inc, "include", relocate, stack, out)?;
    }
    stack.pop();
    out.push(Loaded {
        file,
        path: path.to_path_buf(),
        text,
    });
    Ok(())
}

macro_rules! merge_fields {
    ($dst:expr, $src:expr; $($f:ident),*) => { $( if $src.$f.is_some() { $dst.$f = $src.$f.clone(); } )* };
}

/// Reads a scenario file and its includes, then applies `options` (the controller override and
/// the `--set` overrides, see [`Override`]) before validating.
pub(crate) fn load_with(path: &Path, options: &LoadOptions) -> Result<ScenarioSpec, ScenarioError> {
    let controller_override = options.controller;
    let mut loaded = Vec::new();
    read_file(
        path,
        "scenario",
        options.relocate,
        &mut Vec::new(),
        &mut loaded,
    )?;
    let top = path.to_path_buf();
    let mut m = ScenarioFile::default();
    let mut sim = SimulationSpecFile::default();
    let mut log = LoggingSpecFile::default();
    let mut controllers: BTreeMap<String, ControllerToml> = BTreeMap::new();
    let mut reference: Option<RawToml> = None;
    for l in &loaded {
        let f = &l.file;
        merge_fields!(m, f; name, description, gravity, object, arms, controller, disturbance, mismatch, faults, distribution, grasp_events);
        if let Some(r) = &f.reference {
            let (line, _) = line_col(&l.text, r.span().start);
            reference = Some(RawToml {
                table: r.get_ref().clone(),
                file: l.path.clone(),
                line,
                overridden: Vec::new(),
            });
        }
        if let Some(s) = &f.simulation {
            merge_fields!(sim, s; duration, control_period, plant, integrator, substeps, rtol, atol,
                settling_tolerance, singularity_threshold, divergence_bound, internal_force, baumgarte,
                projection, max_plant_steps, constraint_tolerance, joint_limits, velocity_limits, squeeze
            );
        }
        if let Some(s) = &f.logging {
            merge_fields!(log, s; rate, frame_transforms);
        }
        merge_controllers(l, &mut controllers)?;
    }
    let mut merged = crate::overrides::Merged {
        top: &top,
        file: &mut m,
        simulation: &mut sim,
        logging: &mut log,
        controllers: &mut controllers,
        reference: &mut reference,
        relocate: options.relocate,
    };
    crate::overrides::apply(&mut merged, options.sets)?;
    let missing = |key: &str| ScenarioError::Missing {
        file: top.clone(),
        key: key.to_string(),
    };
    let invalid = |key: &str, message: String| ScenarioError::Invalid {
        file: top.clone(),
        key: key.to_string(),
        message,
    };
    for (name, c) in &controllers {
        if c.kind.is_empty() {
            return Err(ScenarioError::Missing {
                file: c.file.clone(),
                key: format!("controllers.{name}.kind"),
            });
        }
    }
    let controller = match controller_override {
        Some(o) => o.to_string(),
        None => m.controller.clone().ok_or_else(|| missing("controller"))?,
    };
    if !controllers.contains_key(&controller) {
        let names: Vec<_> = controllers.keys().cloned().collect();
        return Err(invalid(
            "controller",
            format!(
                "no entry [controllers.{controller}] (entries: {})",
                names.join(", ")
            ),
        ));
    }
    let object = m.object.clone().ok_or_else(|| missing("object"))?;
    let arms = m.arms.clone().ok_or_else(|| missing("arms"))?;
    let mismatch = m.mismatch.clone().unwrap_or_default();
    let duration = sim.duration.ok_or_else(|| missing("simulation.duration"))?;
    let simulation = simulation_spec(&sim, duration);
    let logging = LoggingSpec {
        rate: log.rate.unwrap_or(100.0),
        frame_transforms: log.frame_transforms.unwrap_or(true),
    };
    let gravity = m.gravity.unwrap_or([0.0, -9.81, 0.0]);
    let reference = reference
        .ok_or_else(|| missing("reference"))?
        .data("reference")?;
    let controllers = controllers
        .iter()
        .map(|(name, c)| Ok((name.clone(), c.data()?)))
        .collect::<Result<BTreeMap<_, _>, ScenarioError>>()?;
    let name = m.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    let scenario = ScenarioSpec {
        path: top.clone(),
        files: loaded.iter().map(|l| l.path.clone()).collect(),
        name,
        description: m.description.clone(),
        gravity,
        object,
        object_reader: ObjectReader::new(|p: &Path| Object::from_toml_file(p)),
        arms,
        reference,
        controller,
        controllers,
        disturbance: m.disturbance.clone().unwrap_or_default(),
        mismatch,
        faults: m.faults.clone().unwrap_or_default(),
        simulation,
        logging,
        distribution: m.distribution.clone().unwrap_or_default(),
        grasp_events: m.grasp_events.clone().unwrap_or_default(),
        loaded_with: LoadRecord {
            controller: controller_override.map(str::to_string),
            sets: options
                .sets
                .iter()
                .map(|o| format!("{}={}", o.key, o.value))
                .collect(),
        },
    };
    coop_sim::validate::scenario_values(&scenario)?;
    Ok(scenario)
}

/// `[simulation]` as merged, with the defaults (docs/scenario.md) for the keys no file gave.
fn simulation_spec(sim: &SimulationSpecFile, duration: f64) -> SimulationSpec {
    SimulationSpec {
        duration,
        control_period: sim.control_period.unwrap_or(1e-3),
        plant: sim.plant.unwrap_or_default(),
        integrator: sim.integrator.unwrap_or_default(),
        substeps: sim.substeps.unwrap_or(1),
        rtol: sim.rtol.unwrap_or(1e-9),
        atol: sim.atol.unwrap_or(1e-12),
        settling_tolerance: sim.settling_tolerance.unwrap_or(1e-3),
        singularity_threshold: sim.singularity_threshold.unwrap_or(1e-3),
        divergence_bound: sim.divergence_bound.unwrap_or(10.0),
        internal_force: sim.internal_force.clone(),
        baumgarte: sim.baumgarte.unwrap_or([20.0, 100.0]),
        projection: sim.projection.unwrap_or(true),
        max_plant_steps: sim
            .max_plant_steps
            .unwrap_or(coop_sim::validate::MAX_PLANT_STEPS),
        constraint_tolerance: sim.constraint_tolerance.unwrap_or(1e-3),
        joint_limits: sim.joint_limits,
        velocity_limits: sim.velocity_limits,
        squeeze: sim.squeeze,
    }
}

/// `logging.rate` replaced by `rate` (the command line's `--log-rate`), checked as the file key is
/// and recorded among the scenario's overrides.
pub(crate) fn set_log_rate(s: &mut ScenarioSpec, rate: f64) -> Result<(), ScenarioError> {
    coop_sim::validate::log_rate(rate).map_err(|message| ScenarioError::Invalid {
        file: s.path.clone(),
        key: "logging.rate".into(),
        message,
    })?;
    s.logging.rate = rate;
    let value = toml::Value::Float(rate);
    s.loaded_with.sets.push(format!("logging.rate={value}"));
    Ok(())
}
