//! A Python object as coop-sim's joint-level controller (`coop.Simulation(sc, controller=obj)`):
//! `obj.step(m)` gets a `coop.Measurement` (`t`, and read-only float64 arrays `q`, `qd`,
//! `object_pose`, `object_velocity`) and returns the (N,) joint torques.
//!
//! An exception in `obj.step` (or torques of the wrong shape) ends the run with its message as the
//! reason; the exception itself is kept in the shared slot for `coop.Simulation` to raise.

use std::sync::{Arc, Mutex};

use coop_sim::{JointController, Measurement};
use numpy::{PyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::arrays::{vector, with_slice};

/// The exception a Python controller raised, for the simulation to re-raise.
pub type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

/// What a Python controller measures at one control sample (`coop.Measurement`).
#[pyclass(name = "Measurement", module = "coop", frozen)]
pub struct PyMeasurement {
    /// Sample time, s.
    #[pyo3(get)]
    t: f64,
    /// Joint angles of all arms (N,), rad (arm order; read-only).
    #[pyo3(get)]
    q: Py<PyArray1<f64>>,
    /// Joint velocities (N,), rad/s.
    #[pyo3(get)]
    qd: Py<PyArray1<f64>>,
    /// The measured object pose (planar `[x, y, θ]`; spatial `[x, y, z, qx, qy, qz, qw]`).
    #[pyo3(get)]
    object_pose: Py<PyArray1<f64>>,
    /// The measured object velocity (d,).
    #[pyo3(get)]
    object_velocity: Py<PyArray1<f64>>,
}

#[pymethods]
impl PyMeasurement {
    fn __repr__(&self) -> String {
        format!("coop.Measurement(t={})", self.t)
    }
}

/// A new read-only float64 array holding `data`.
fn read_only<'py>(py: Python<'py>, data: &[f64]) -> Py<PyArray1<f64>> {
    let a = PyArray1::from_slice(py, data);
    // SAFETY: the array was just made here and nothing borrows it; clearing the WRITEABLE flag
    // only makes numpy refuse writes through it.
    unsafe {
        (*a.as_array_ptr()).fields.flags &= !numpy::npyffi::NPY_ARRAY_WRITEABLE;
    }
    a.unbind()
}

/// Why a Python controller cannot be snapshot.
const NO_STATE: &str = "a Python controller's state is saved by its get_state() method (any \
     picklable value) and restored by set_state(value); this controller has no such methods";

/// The Python object behind `controller=`.
pub struct PyJointController {
    obj: Py<PyAny>,
    error: ErrorSlot,
    /// `obj.signal_names` (a list of str, or a method returning one), read once.
    signal_names: Vec<String>,
    /// `obj.signals()` after the last step (one number per name).
    signal_values: Vec<f64>,
}

impl PyJointController {
    /// The controller `obj` (it must have `step`); its signal names are read here.
    pub fn new(obj: Bound<'_, PyAny>, error: ErrorSlot) -> PyResult<PyJointController> {
        if !obj.hasattr("step")? {
            return Err(PyTypeError::new_err(format!(
                "controller: expected an object with a step(m) method, got {}",
                obj.get_type().name()?
            )));
        }
        let signal_names: Vec<String> = match obj.getattr("signal_names") {
            Err(_) => Vec::new(),
            Ok(names) => {
                let names = if names.is_callable() {
                    names.call0()?
                } else {
                    names
                };
                names.extract().map_err(|_| {
                    PyTypeError::new_err(
                        "controller.signal_names: expected a list of str (or a method returning one)",
                    )
                })?
            }
        };
        Ok(PyJointController {
            obj: obj.unbind(),
            error,
            signal_values: vec![0.0; signal_names.len()],
            signal_names,
        })
    }

    /// `obj.signals()` into `signal_values` (when the controller names signals).
    fn read_signals(&mut self, py: Python<'_>) -> PyResult<()> {
        if self.signal_names.is_empty() {
            return Ok(());
        }
        let n = self.signal_names.len();
        let v: Vec<f64> = self
            .obj
            .bind(py)
            .call_method0("signals")?
            .extract()
            .map_err(|_| {
                PyTypeError::new_err(format!(
                    "controller.signals() must return {n} floats (one per signal_names entry)"
                ))
            })?;
        if v.len() != n {
            return Err(PyValueError::new_err(format!(
                "controller.signals() returned {} values, signal_names has {n}",
                v.len()
            )));
        }
        self.signal_values.copy_from_slice(&v);
        Ok(())
    }

    /// `obj.step(m)` into `tau`; a Python error as is.
    fn call(&self, py: Python<'_>, m: &Measurement<'_>, tau: &mut [f64]) -> PyResult<()> {
        let meas = PyMeasurement {
            t: m.t,
            q: read_only(py, m.q),
            qd: read_only(py, m.qd),
            object_pose: read_only(py, m.object_pose),
            object_velocity: read_only(py, m.object_velocity),
        };
        let out = self.obj.bind(py).call_method1("step", (meas,))?;
        let n = tau.len();
        if out.cast::<PyArray1<f64>>().is_ok() {
            let v = vector(&out, "controller.step(m) returned", n)?;
            with_slice(&v, |s| tau.copy_from_slice(s));
            return Ok(());
        }
        let v: Vec<f64> = out.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "controller.step(m) must return the {n} joint torques (a float64 array of shape ({n},)), got {}",
                out.get_type().name().map(|s| s.to_string()).unwrap_or_default()
            ))
        })?;
        if v.len() != n {
            return Err(PyValueError::new_err(format!(
                "controller.step(m) returned {} torques, expected {n}",
                v.len()
            )));
        }
        tau.copy_from_slice(&v);
        Ok(())
    }
}

impl JointController for PyJointController {
    fn step(
        &mut self,
        m: &Measurement<'_>,
        tau: &mut [f64],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        Python::attach(
            |py| match self.call(py, m, tau).and_then(|()| self.read_signals(py)) {
                Ok(()) => Ok(()),
                Err(e) => {
                    let message = e.to_string();
                    if let Ok(mut slot) = self.error.lock() {
                        slot.get_or_insert(e);
                    }
                    Err(message.into())
                }
            },
        )
    }

    fn signal_names(&self) -> Vec<String> {
        self.signal_names.clone()
    }

    fn signals(&self) -> &[f64] {
        &self.signal_values
    }

    /// `pickle.dumps(obj.get_state())`.
    fn save_state(&self) -> Result<Vec<u8>, Box<dyn std::error::Error + Send + Sync>> {
        Python::attach(|py| -> PyResult<Vec<u8>> {
            let obj = self.obj.bind(py);
            if !obj.hasattr("get_state")? {
                return Err(PyTypeError::new_err(NO_STATE));
            }
            let state = obj.call_method0("get_state")?;
            py.import("pickle")?
                .call_method1("dumps", (state,))?
                .extract()
        })
        .map_err(|e| e.to_string().into())
    }

    /// `obj.set_state(pickle.loads(state))`.
    fn load_state(&mut self, state: &[u8]) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        Python::attach(|py| -> PyResult<()> {
            let obj = self.obj.bind(py);
            if !obj.hasattr("set_state")? {
                return Err(PyTypeError::new_err(NO_STATE));
            }
            let value = py
                .import("pickle")?
                .call_method1("loads", (pyo3::types::PyBytes::new(py, state),))?;
            obj.call_method1("set_state", (value,))?;
            Ok(())
        })
        .map_err(|e| e.to_string().into())
    }

    fn reset(&mut self) {
        // `reset()` on the Python object when it has one (its errors are the object's business
        // and surface at its first step).
        Python::attach(|py| {
            let obj = self.obj.bind(py);
            if obj.hasattr("reset").unwrap_or(false) {
                if let Err(e) = obj.call_method0("reset") {
                    if let Ok(mut slot) = self.error.lock() {
                        slot.get_or_insert(e);
                    }
                }
            }
        });
    }
}
