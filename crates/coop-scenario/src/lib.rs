//! coop-scenario: scenario files (TOML) read into coop-sim's typed [`ScenarioSpec`]. See
//! docs/scenario.md for every key.
//!
//! - [`Scenario`]: a loaded scenario ([`Scenario::load`], [`Scenario::load_with`]); it derefs to
//!   the [`ScenarioSpec`] that coop-sim's `Simulation` and `CooperativeController` take.
//! - [`load`]: files with includes, merged section by section, errors with file, line, column and
//!   dotted key.
//! - [`overrides`]: `KEY=VALUE` overrides (`--set`, a sweep's keys) applied after the includes.
//! - [`file`](mod@file): a file's sections as written, paths resolved against the file that names them.
//!
//! The only crate of the workspace's simulation path that reads TOML: coop-sim holds the typed
//! description and checks its values, without a file format.

pub mod file;
pub mod load;
pub mod overrides;
pub mod sweep_file;
mod value;

use std::ops::{Deref, DerefMut};
use std::path::Path;

use coop_sim::scenario::ScenarioSpec;
use coop_sim::ScenarioError;

pub use file::{normalize, Relocation};
pub use load::LoadOptions;
pub use overrides::Override;
pub use sweep_file::{read_sweep_file, SweepFile, SweepFileError};
pub use value::ScenarioValue;

/// A scenario read from its files: coop-sim's [`ScenarioSpec`] (it derefs to it, so
/// `Simulation::new(&scenario)` and `scenario.simulation.duration` work on it), with the loading
/// that only this crate can do.
#[derive(Debug, Clone)]
pub struct Scenario(ScenarioSpec);

impl Scenario {
    /// Reads a scenario file and its includes. `controller_override` (the CLI's `--controller`)
    /// replaces the file's `controller` key.
    pub fn load(
        path: impl AsRef<Path>,
        controller_override: Option<&str>,
    ) -> Result<Scenario, ScenarioError> {
        let options = LoadOptions {
            controller: controller_override,
            ..LoadOptions::default()
        };
        Scenario::load_with(path, &options)
    }

    /// Reads a scenario file and its includes, then applies `options` (the controller override and
    /// the `--set` overrides, see [`Override`]) before validating.
    pub fn load_with(
        path: impl AsRef<Path>,
        options: &LoadOptions,
    ) -> Result<Scenario, ScenarioError> {
        load::load_with(path.as_ref(), options).map(Scenario)
    }

    /// Replaces `logging.rate` (the command line's `--log-rate`), checked as the file key is.
    pub fn set_log_rate(&mut self, rate: f64) -> Result<(), ScenarioError> {
        load::set_log_rate(&mut self.0, rate)
    }

    /// The typed description.
    pub fn spec(&self) -> &ScenarioSpec {
        &self.0
    }

    /// The typed description, owned.
    pub fn into_spec(self) -> ScenarioSpec {
        self.0
    }
}

impl Deref for Scenario {
    type Target = ScenarioSpec;
    fn deref(&self) -> &ScenarioSpec {
        &self.0
    }
}

impl DerefMut for Scenario {
    fn deref_mut(&mut self) -> &mut ScenarioSpec {
        &mut self.0
    }
}

impl AsRef<ScenarioSpec> for Scenario {
    fn as_ref(&self) -> &ScenarioSpec {
        &self.0
    }
}

impl From<Scenario> for ScenarioSpec {
    fn from(s: Scenario) -> ScenarioSpec {
        s.0
    }
}
