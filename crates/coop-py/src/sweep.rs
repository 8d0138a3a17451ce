//! `coop.Sweep`: a sweep file's runs, for running them on an engine the user already has (Dask,
//! Ray, a process pool): each run is `Sweep.run(run_id, dir)`, the same function `coop sweep`
//! runs on its worker threads, and the rows join into the same results.csv.

use std::path::PathBuf;

use coop_sim::sweep::{run_entry, write_csv, RunSpec, Sweep, SweepError};
use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;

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
    fn spec(&self, run_id: &str) -> PyResult<&RunSpec> {
        self.inner
            .runs()
            .iter()
            .find(|r| r.id == run_id)
            .ok_or_else(|| PyKeyError::new_err(format!("no run `{run_id}` in this sweep")))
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
        self.inner.runs().iter().map(|r| r.id.clone()).collect()
    }

    /// The header of results.csv.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.inner.columns()
    }

    /// Runs the run `run_id` into `dir` (created; `dir/summary.json`, and `dir/run.mcap` with
    /// `log=True`) with the GIL released, and returns its results.csv row (strings, in
    /// [`Self::columns`] order). A run that fails is a row with ok = false and its reason.
    #[pyo3(signature = (run_id, dir, log=false))]
    fn run(&self, py: Python<'_>, run_id: &str, dir: PathBuf, log: bool) -> PyResult<Vec<String>> {
        let spec = self.spec(run_id)?;
        let rec = py
            .detach(|| run_entry(&self.inner, spec, &dir, log))
            .map_err(sweep_err)?;
        Ok(rec.row)
    }

    /// Writes results.csv at `path` from rows in any order (sorted back into expansion order by
    /// their run id); every run must have its row once.
    fn write_results(&self, path: PathBuf, rows: Vec<Vec<String>>) -> PyResult<()> {
        let ids = self.run_ids();
        let mut ordered: Vec<Option<Vec<String>>> = vec![None; ids.len()];
        for row in rows {
            let id = row.first().cloned().unwrap_or_default();
            let Some(i) = ids.iter().position(|x| *x == id) else {
                return Err(PyKeyError::new_err(format!(
                    "a row for `{id}`, which is no run of this sweep"
                )));
            };
            if ordered[i].replace(row).is_some() {
                return Err(PyKeyError::new_err(format!("two rows for run `{id}`")));
            }
        }
        if let Some(i) = ordered.iter().position(Option::is_none) {
            return Err(PyKeyError::new_err(format!("no row for run `{}`", ids[i])));
        }
        let rows: Vec<Vec<String>> = ordered.into_iter().flatten().collect();
        let refs: Vec<&[String]> = rows.iter().map(Vec::as_slice).collect();
        write_csv(&path, &self.inner.columns(), &refs).map_err(sweep_err)
    }

    fn __repr__(&self) -> String {
        format!("coop.Sweep({} runs)", self.inner.runs().len())
    }
}
