//! coop's errors as Python exceptions: the classes of `coop._errors`, with the message the CLI
//! prints (`error: <Display>`, without the prefix).

use coop_dynamics::{DynamicsError, UrdfError};
use coop_sim::{ScenarioError, SimError};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// An exception of class `coop._errors.<class>` carrying `message`.
pub fn raise(class: &'static str, message: String) -> PyErr {
    Python::attach(|py| {
        let made = py
            .import("coop._errors")
            .and_then(|m| m.getattr(class))
            .and_then(|cls| cls.call1((message.clone(),)));
        match made {
            Ok(exc) => PyErr::from_value(exc),
            // The package is broken (coop._errors missing): still an exception, not a crash.
            Err(_) => PyRuntimeError::new_err(message),
        }
    })
}

fn scenario_class(e: &ScenarioError) -> &'static str {
    match e {
        ScenarioError::Io { .. } => "FileError",
        _ => "ScenarioError",
    }
}

fn urdf_class(e: &UrdfError) -> &'static str {
    match e.root_cause() {
        UrdfError::Io { .. } => "FileError",
        _ => "UrdfError",
    }
}

/// The class a [`SimError`] is raised as.
fn sim_class(e: &SimError) -> &'static str {
    match e {
        SimError::Scenario(s) => scenario_class(s),
        SimError::UrdfFile { .. } => "FileError",
        SimError::Urdf { .. } => "UrdfError",
        SimError::Dynamics { .. } => "DynamicsError",
        SimError::Config(_)
        | SimError::Input(_)
        | SimError::Unreachable { .. }
        | SimError::OutsideJointLimits { .. } => "ConfigError",
        SimError::Stopped { .. } | SimError::Singular { .. } | SimError::Diverged(_) => {
            "SimulationStopped"
        }
        SimError::Output(_) => "FileError",
        _ => "CoopError",
    }
}

/// A simulation-side error as its Python exception.
pub fn sim_err(e: SimError) -> PyErr {
    raise(sim_class(&e), e.to_string())
}

/// A scenario-loading error as its Python exception.
pub fn scenario_err(e: ScenarioError) -> PyErr {
    raise(scenario_class(&e), e.to_string())
}

/// A URDF-loading error as its Python exception.
pub fn urdf_err(e: UrdfError) -> PyErr {
    raise(urdf_class(&e), e.to_string())
}

/// A dynamics algorithm's refusal as its Python exception.
pub fn dynamics_err(e: DynamicsError) -> PyErr {
    raise("DynamicsError", e.to_string())
}
