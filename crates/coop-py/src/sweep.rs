//! `coop.Sweep`: a sweep file's runs, for running them on an engine the user already has (Dask,
//! Ray, a process pool): each run is `Sweep.run(run_id, dir)`, the same function `coop sweep`
//! runs on its worker threads, and the rows join into the same results.csv.

use std::path::PathBuf;

use std::sync::atomic::{AtomicBool, Ordering};

use coop_runs::sweep::{
    run_entry_interruptible, run_entry_with, write_csv, RunRecord, RunSpec, Sweep, SweepError,
};
use coop_scenario::Scenario;
use coop_sim::{JointController, SimError};
use pyo3::exceptions::{PyKeyError, PyKeyboardInterrupt, PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::user::{ErrorSlot, PyJointController};

use crate::errors::raise;

fn sweep_err(e: SweepError) -> PyErr {
    let class = match &e {
        SweepError::Io { .. } => "FileError",
        _ => "ScenarioError",
    };
    raise(class, e.to_string())
}

/// A sweep file (docs/sweeps.md) expanded into its runs; every key already checked against the
/// scenario, as `coop sweep` checks them.
#[pyclass(name = "Sweep", module = "coop", frozen)]
pub struct PySweep {
    inner: Sweep,
}

impl PySweep {
    fn spec(&self, run_id: &str) -> PyResult<RunSpec> {
        self.inner
            .run_by_id(run_id)
            .ok_or_else(|| PyKeyError::new_err(format!("no run `{run_id}` in this sweep")))
    }

    /// What `factory` is called with for a run: a dict of its `id`, `seed` and `values` (the
    /// swept keys' values by key).
    fn run_dict<'py>(py: Python<'py>, run: &RunSpec) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("id", &run.id)?;
        d.set_item("seed", run.seed)?;
        let values: serde_json::Map<String, serde_json::Value> = run
            .values
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::to_value(v).unwrap_or_default()))
            .collect();
        d.set_item("values", crate::sim::to_python(py, &values)?)?;
        Ok(d)
    }

    /// The run `spec` with the controller `factory(run)` makes, on this thread with the GIL
    /// held (every step calls into Python). An exception of the factory is raised; one of the
    /// controller's step ends the run (a row with ok = false and its message), except an
    /// interrupt (Ctrl-C), which is raised.
    fn run_with_factory(
        &self,
        py: Python<'_>,
        spec: &RunSpec,
        dir: &std::path::Path,
        log: bool,
        factory: &Bound<'_, PyAny>,
    ) -> PyResult<Option<RunRecord>> {
        let slot = ErrorSlot::default();
        let mut factory_err: Option<PyErr> = None;
        let r = {
            let mut make =
                |run: &RunSpec, _s: &Scenario| -> Result<Box<dyn JointController>, SimError> {
                    let made = (|| -> PyResult<Box<dyn JointController>> {
                        let obj = factory.call1((Self::run_dict(py, run)?,))?;
                        Ok(Box::new(PyJointController::new(obj, slot.clone())?))
                    })();
                    made.map_err(|e| {
                        let message = format!("controller factory: {e}");
                        factory_err = Some(e);
                        SimError::Config(message)
                    })
                };
            run_entry_with(&self.inner, spec, dir, log, None, Some(&mut make))
        };
        if let Some(e) = factory_err {
            return Err(e);
        }
        let raised = slot.lock().ok().and_then(|mut s| s.take());
        if let Some(e) = raised.filter(|e| e.is_instance_of::<PyKeyboardInterrupt>(py)) {
            return Err(e);
        }
        r.map_err(sweep_err)
    }
}

#[pymethods]
impl PySweep {
    /// Reads and expands the sweep file `path`.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<PySweep> {
        Ok(PySweep {
            inner: Sweep::load(&path).map_err(sweep_err)?,
        })
    }

    /// Every run's stable id, in expansion order (the order of results.csv).
    #[getter]
    fn run_ids(&self) -> Vec<String> {
        self.inner.runs().into_iter().map(|r| r.id).collect()
    }

    /// The header of results.csv.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.inner.columns()
    }

    /// Runs the run `run_id` into `dir` (created; `dir/summary.json`, and `dir/run.mcap` with
    /// `log=True`) with the GIL released, and returns its results.csv row (strings, in
    /// [`Self::columns`] order). A run that fails is a row with ok = false and its reason.
    ///
    /// `controller` is a controller factory: a callable that gets the run as a dict (`id`,
    /// `seed`, `values`: the swept keys' values by key) and returns the run's joint-level
    /// controller (an object with `step(m)`, as `coop.Simulation(sc, controller=obj)` takes), in
    /// place of the scenario's. The run then goes on this thread with the GIL held.
    #[pyo3(signature = (run_id, dir, log=false, controller=None))]
    fn run(
        &self,
        py: Python<'_>,
        run_id: &str,
        dir: PathBuf,
        log: bool,
        controller: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Vec<String>> {
        let spec = self.spec(run_id)?;
        if let Some(factory) = controller {
            if !factory.is_callable() {
                return Err(PyTypeError::new_err(
                    "controller: expected a controller factory (a callable taking the run's dict)",
                ));
            }
            return match self.run_with_factory(py, &spec, &dir, log, &factory)? {
                Some(rec) => Ok(rec.row),
                None => Err(PyRuntimeError::new_err(format!(
                    "coop.Sweep.run: run `{run_id}` was interrupted"
                ))),
            };
        }
        let (interrupt, done) = (AtomicBool::new(false), AtomicBool::new(false));
        // The run goes on a thread of its own; this one looks at Python's signal handlers every
        // SIGNAL_CHECK_INTERVAL (GIL released in between), so Ctrl-C stops the run at its next
        // control step and raises KeyboardInterrupt (no summary.json is written: not done).
        let outcome = std::thread::scope(|scope| {
            let worker = scope.spawn(|| {
                let r = run_entry_interruptible(&self.inner, &spec, &dir, log, Some(&interrupt));
                done.store(true, Ordering::SeqCst);
                r
            });
            let mut signal = None;
            while !done.load(Ordering::SeqCst) {
                py.detach(|| {
                    let start = std::time::Instant::now();
                    while !done.load(Ordering::SeqCst)
                        && start.elapsed() < crate::sim::SIGNAL_CHECK_INTERVAL
                    {
                        std::thread::sleep(std::time::Duration::from_millis(2));
                    }
                });
                if signal.is_none() {
                    if let Err(e) = py.check_signals() {
                        interrupt.store(true, Ordering::SeqCst);
                        signal = Some(e);
                    }
                }
            }
            let joined = worker.join();
            (joined, signal)
        });
        match outcome {
            (_, Some(signal)) => Err(signal),
            (Ok(Ok(Some(rec))), None) => Ok(rec.row),
            (Ok(Ok(None)), None) => Err(PyRuntimeError::new_err(format!(
                "coop.Sweep.run: run `{run_id}` was interrupted"
            ))),
            (Ok(Err(e)), None) => Err(sweep_err(e)),
            (Err(_), None) => Err(PyRuntimeError::new_err(format!(
                "coop.Sweep.run: run `{run_id}` panicked outside the run"
            ))),
        }
    }

    /// Writes results.csv at `path` from rows in any order (sorted back into expansion order by
    /// their run id); every run must have its row once.
    fn write_results(&self, path: PathBuf, rows: Vec<Vec<String>>) -> PyResult<()> {
        let mut ordered: Vec<Option<Vec<String>>> = vec![None; self.inner.run_count()];
        for row in rows {
            let id = row.first().cloned().unwrap_or_default();
            let Some(i) = self.inner.run_by_id(&id).map(|r| r.index) else {
                return Err(PyKeyError::new_err(format!(
                    "a row for `{id}`, which is no run of this sweep"
                )));
            };
            if ordered[i].replace(row).is_some() {
                return Err(PyKeyError::new_err(format!("two rows for run `{id}`")));
            }
        }
        if let Some(i) = ordered.iter().position(Option::is_none) {
            let id = self.inner.run(i).map(|r| r.id).unwrap_or_default();
            return Err(PyKeyError::new_err(format!("no row for run `{id}`")));
        }
        let rows: Vec<Vec<String>> = ordered.into_iter().flatten().collect();
        let refs: Vec<&[String]> = rows.iter().map(Vec::as_slice).collect();
        write_csv(&path, &self.inner.columns(), &refs).map_err(sweep_err)
    }

    fn __repr__(&self) -> String {
        format!("coop.Sweep({} runs)", self.inner.run_count())
    }
}
