//! Python bindings of coop: the extension module `coop._coop`, re-exported by the Python package
//! `coop` (crates/coop-py/python/coop). docs/python.md is the user's page.
//!
//! - `chain::PyChain` (`coop.Chain`): a URDF chain and its workspace; RNEA, CRBA, the Coriolis
//!   matrix, gravity, ABA, FK and the tip Jacobian, numpy in and out (names as Pinocchio's).
//! - `sim::PyScenario`, `sim::PySimulation`, `sim::PyController` (`coop.Scenario`,
//!   `coop.Simulation`, `coop.CooperativeController`): coop-sim's step API.
//! - `sweep::PySweep` (`coop.Sweep`): a sweep's runs, one call each, for Dask, Ray or a pool.
//!
//! Every error is a Python exception with the message the CLI prints (`errors`); wrong shapes
//! and dtypes are refused with the expected and the actual shape (`arrays`).

use pyo3::prelude::*;

mod arrays;
mod chain;
mod errors;
mod sim;
mod state;
mod sweep;
mod user;

/// The extension module. The exception classes live in `coop._errors` (pure Python, for their
/// multiple bases such as `ValueError`); this module raises them.
#[pymodule]
fn _coop(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<chain::PyChain>()?;
    m.add_class::<sim::PyScenario>()?;
    m.add_class::<sim::PySimulation>()?;
    m.add_class::<sim::PyController>()?;
    m.add_class::<sweep::PySweep>()?;
    m.add_class::<user::PyMeasurement>()?;
    m.add_class::<state::PySimState>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
