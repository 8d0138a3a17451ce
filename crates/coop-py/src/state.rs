//! `coop.SimState`: a snapshot of a `coop.Simulation` (`sim.state()`, `sim.set_state(state)`),
//! picklable: its bytes are the serde_json text of coop-sim's `SimState` (every float exact).

use std::borrow::Cow;

use coop_sim::SimState;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};

use crate::errors::raise;

/// A snapshot of a simulation between two control steps (docs/python.md, "Snapshots").
#[pyclass(name = "SimState", module = "coop", frozen)]
pub struct PySimState {
    pub(crate) inner: SimState,
}

#[pymethods]
impl PySimState {
    /// A state from the bytes [`Self::to_bytes`] gave (what pickle stores); bytes that are no
    /// state are a `coop.ConfigError`.
    #[new]
    fn new(data: Cow<'_, [u8]>) -> PyResult<PySimState> {
        let inner = serde_json::from_slice(&data).map_err(|e| {
            raise(
                "ConfigError",
                format!("coop.SimState: the bytes are not a simulation state: {e}"),
            )
        })?;
        Ok(PySimState { inner })
    }

    /// The state as bytes (JSON text).
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let data = serde_json::to_vec(&self.inner)
            .map_err(|e| raise("CoopError", format!("coop.SimState: {e}")))?;
        Ok(PyBytes::new(py, &data))
    }

    /// Pickle support: `coop.SimState(state.to_bytes())`.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let bytes = slf.get().to_bytes(py)?;
        Ok((
            slf.get_type().into_any(),
            PyTuple::new(py, [bytes.into_any()])?,
        ))
    }

    /// Time of the sample the state is at, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// Control steps taken.
    #[getter]
    fn steps(&self) -> u64 {
        self.inner.steps_taken()
    }

    /// The scenario's name.
    #[getter]
    fn scenario(&self) -> String {
        self.inner.scenario_name().to_string()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PySimState>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "coop.SimState(scenario={:?}, steps={}, time={})",
            self.inner.scenario_name(),
            self.inner.steps_taken(),
            self.inner.time()
        )
    }
}
