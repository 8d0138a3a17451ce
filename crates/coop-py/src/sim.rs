//! `coop.Scenario`, `coop.Simulation` and `coop.CooperativeController`: coop-sim's step API.
//!
//! The Rust objects sit behind a mutex (PyO3 classes must be `Sync`; the simulation is `Send`),
//! so [`PySimulation::run`] can release the GIL for the whole run.

use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};

use coop_runs::McapSink;
use coop_scenario::{Override, Scenario, ScenarioValue};
use coop_sim::disturbance::Disturbance;
use coop_sim::{CooperativeController, SimError, Simulation, SinkId, TraceSink};
use coop_system::ObjectSpace;
use nalgebra::DMatrix;
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::arrays::{out_matrix, out_vector, vector, with_slice};
use crate::errors::{scenario_err, sim_err};

/// Wall time between two looks at Python's signal handlers (Ctrl-C) in [`PySimulation::run`]
/// and `coop.Sweep.run`, whatever a step costs.
pub(crate) const SIGNAL_CHECK_INTERVAL: std::time::Duration = std::time::Duration::from_millis(50);

/// A scenario file with its includes, validated (the same checks as `coop check` and `coop run`).
#[pyclass(name = "Scenario", module = "coop", frozen)]
pub struct PyScenario {
    pub(crate) inner: Scenario,
}

/// `obj` as a `coop.Scenario` (the first argument of `what`); a path given instead (a `str` or an
/// `os.PathLike`) is refused with the call that loads it.
fn scenario_arg<'py>(obj: &Bound<'py, PyAny>, what: &str) -> PyResult<PyRef<'py, PyScenario>> {
    if let Ok(s) = obj.cast::<PyScenario>() {
        return Ok(s.borrow());
    }
    let kind = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into());
    let path_like = obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__").unwrap_or(false);
    let msg = if path_like {
        let path = obj.str().map(|s| s.to_string()).unwrap_or_default();
        format!(
            "{what}: expected a coop.Scenario, got a {kind} (a path?): load the file first, \
             coop.{what}(coop.Scenario.load({path:?}))"
        )
    } else {
        format!("{what}: expected a coop.Scenario (coop.Scenario.load(path)), got a {kind}")
    };
    Err(PyTypeError::new_err(msg))
}

/// A Python value as a TOML value of an override (`origin` names it in errors): bools, ints
/// (also numpy integers, by `__index__`; outside i64 a ValueError naming the key), floats (also
/// numpy floats), strings, lists / tuples and dicts, nested at most
/// `Override::MAX_VALUE_DEPTH` deep (deeper is a ValueError, not a stack overflow).
fn scenario_value(obj: &Bound<'_, PyAny>, origin: &str) -> PyResult<ScenarioValue> {
    scenario_value_at(obj, origin, 1)
}

fn scenario_value_at(
    obj: &Bound<'_, PyAny>,
    origin: &str,
    depth: usize,
) -> PyResult<ScenarioValue> {
    if depth > Override::MAX_VALUE_DEPTH {
        return Err(PyValueError::new_err(format!(
            "{origin}: the value is nested more than {} levels deep",
            Override::MAX_VALUE_DEPTH
        )));
    }
    let integer = |obj: &Bound<'_, PyAny>| {
        obj.extract::<i64>()
            .map(ScenarioValue::integer)
            .map_err(|_| {
                PyValueError::new_err(format!(
                    "{origin}: the integer is outside the 64-bit range a scenario integer has \
                 (-2**63 .. 2**63-1)"
                ))
            })
    };
    if obj.is_instance_of::<PyBool>() {
        return Ok(ScenarioValue::boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return integer(obj);
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(ScenarioValue::float(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(ScenarioValue::string(obj.extract::<String>()?));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<ScenarioValue>> = obj
            .try_iter()?
            .map(|x| scenario_value_at(&x?, origin, depth + 1))
            .collect();
        return Ok(ScenarioValue::array(items?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut t = Vec::new();
        for (k, v) in d.iter() {
            let k: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("{origin}: a table's keys must be str"))
            })?;
            t.push((k, scenario_value_at(&v, origin, depth + 1)?));
        }
        return Ok(ScenarioValue::table(t));
    }
    if let Ok(b) = obj.extract::<bool>() {
        // numpy.bool_.
        return Ok(ScenarioValue::boolean(b));
    }
    if obj.hasattr("__index__")? {
        // numpy integers (np.int64(2) is the integer 2, not the float 2.0).
        return integer(obj);
    }
    if let Ok(x) = obj.extract::<f64>() {
        // Other floats.
        return Ok(ScenarioValue::float(x));
    }
    Err(PyTypeError::new_err(format!(
        "{origin}: a value must be a bool, int, float, str, list or dict, got {}",
        obj.get_type().name()?
    )))
}

/// `overrides`: a dict `{dotted key: value}` or a list of `"KEY=VALUE"` texts (as `--set`).
fn parse_overrides(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Override>> {
    let Some(obj) = obj else {
        return Ok(Vec::new());
    };
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut out = Vec::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err("overrides: the keys must be str (dotted scenario keys)")
            })?;
            let origin = if key.len() > 80 {
                let cut = key.char_indices().nth(80).map_or(key.len(), |(i, _)| i);
                format!("overrides[{:?}...] ({} bytes)", &key[..cut], key.len())
            } else {
                format!("overrides[{key:?}]")
            };
            out.push(Override::new(key, scenario_value(&v, &origin)?, origin));
        }
        return Ok(out);
    }
    let texts: Vec<String> = obj.extract().map_err(|_| {
        PyTypeError::new_err("overrides: expected a dict {key: value} or a list of \"KEY=VALUE\"")
    })?;
    texts
        .iter()
        .map(|t| Override::parse(t).map_err(scenario_err))
        .collect()
}

#[pymethods]
impl PyScenario {
    /// Reads `path` and its includes. `controller` replaces the file's `controller` key (as
    /// `--controller`); `overrides` sets keys by their dotted path after the includes (as `--set`).
    #[staticmethod]
    #[pyo3(signature = (path, controller=None, overrides=None))]
    fn load(
        path: PathBuf,
        controller: Option<&str>,
        overrides: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyScenario> {
        let sets = parse_overrides(overrides)?;
        let options = coop_scenario::LoadOptions {
            controller,
            sets: &sets,
            relocate: None,
        };
        let inner = Scenario::load_with(&path, &options).map_err(scenario_err)?;
        Ok(PyScenario { inner })
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The top file, absolute.
    #[getter]
    fn path(&self) -> PathBuf {
        self.inner.path.clone()
    }

    /// Every file read (includes first, the top file last).
    #[getter]
    fn files(&self) -> Vec<PathBuf> {
        self.inner.files.clone()
    }

    /// The selected controller entry.
    #[getter]
    fn controller(&self) -> String {
        self.inner.controller.clone()
    }

    /// Every controller entry's name.
    #[getter]
    fn controllers(&self) -> Vec<String> {
        self.inner.controllers.keys().cloned().collect()
    }

    /// The arms' names, in order (the order of every flat joint array).
    #[getter]
    fn arm_names(&self) -> Vec<String> {
        self.inner.arms.iter().map(|a| a.name.clone()).collect()
    }

    /// The arms as the scenario gives them (after includes and overrides; paths absolute): a
    /// list of dicts with `name`, `urdf`, `base_link`, `tip_link`, `base_position`, `base_rpy`,
    /// `grasp`, `grasp_kind`, `initial_joints`, `posture`.
    #[getter]
    fn arms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.arms)
    }

    /// The `[distribution]` section as a dict: `kind` (`"pseudo_inverse"` or `"qp"`) and the
    /// keys the file or the overrides set.
    #[getter]
    fn distribution<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.distribution)
    }

    /// Gravity in the world frame, m/s².
    #[getter]
    fn gravity(&self) -> [f64; 3] {
        self.inner.gravity
    }

    /// The control period, s.
    #[getter]
    fn control_period(&self) -> f64 {
        self.inner.simulation.control_period
    }

    /// The run's duration, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.simulation.duration
    }

    fn __repr__(&self) -> String {
        format!(
            "coop.Scenario({:?}, controller={:?})",
            self.inner.name, self.inner.controller
        )
    }
}

/// A simulation and the sinks the Python side attached.
struct SimState {
    sim: Simulation,
    trace: Option<SinkId>,
    /// The scenario's environment wrench F_d(t), for an external plant to apply.
    disturbance: Disturbance,
    /// With a Python controller (`controller=`): the exception it raised, to re-raise.
    user_error: Option<crate::user::ErrorSlot>,
}

impl SimState {
    /// The exception the Python controller raised (the run has stopped with its message).
    fn take_user_error(&self) -> Option<PyErr> {
        self.user_error.as_ref()?.lock().ok()?.take()
    }
}

/// A scenario's plant and controller, stepped from Python (or run to the end, GIL released).
#[pyclass(name = "Simulation", module = "coop")]
pub struct PySimulation {
    state: Mutex<SimState>,
}

/// A summary (or any serialisable value) as the Python object `json.loads` makes of it.
pub(crate) fn to_python<'py, T: serde::Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

thread_local! {
    /// The simulations this thread is stepping (their addresses): a Python controller that calls
    /// back into its own simulation mid-step gets an error instead of a deadlock on its lock.
    static STEPPING: std::cell::RefCell<Vec<usize>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Marks a simulation as being stepped by this thread while it lives.
struct Stepping(usize);

impl Stepping {
    fn new(sim: &PySimulation) -> Stepping {
        let me = sim as *const PySimulation as usize;
        STEPPING.with(|s| s.borrow_mut().push(me));
        Stepping(me)
    }
}

impl Drop for Stepping {
    fn drop(&mut self) {
        STEPPING.with(|s| {
            let mut s = s.borrow_mut();
            if let Some(i) = s.iter().rposition(|&p| p == self.0) {
                s.remove(i);
            }
        });
    }
}

impl PySimulation {
    /// [`PySimulation::run`] with a Python controller: the GIL stays held (every step calls
    /// into Python); its exception finishes the sinks and is raised.
    fn run_with_python_controller<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        loop {
            // Exceptions are made with the lock released (see `read`).
            let (r, user_error, done) = {
                let mut g = self.lock()?;
                let stepping = Stepping::new(self);
                let r = step_chunk(&mut g.sim, SIGNAL_CHECK_INTERVAL);
                drop(stepping);
                let user_error = g.take_user_error();
                if user_error.is_some() {
                    let _ = g.sim.finish();
                }
                (r, user_error, g.sim.finished())
            };
            if let Some(e) = user_error {
                return Err(e);
            }
            r.map_err(sim_err)?;
            if let Err(interrupt) = py.check_signals() {
                let mut g = self.lock()?;
                g.sim.stop("interrupted");
                let _ = g.sim.finish();
                return Err(interrupt);
            }
            if done {
                break;
            }
        }
        self.finish(py)
    }

    fn lock(&self) -> PyResult<MutexGuard<'_, SimState>> {
        let me = self as *const PySimulation as usize;
        if STEPPING.with(|s| s.borrow().contains(&me)) {
            return Err(PyRuntimeError::new_err(
                "coop.Simulation: called from inside its own controller's step(m), in the middle \
                 of a step; read the measurement m instead",
            ));
        }
        self.state.lock().map_err(|_| {
            PyRuntimeError::new_err("coop.Simulation: an earlier call failed inside a step")
        })
    }

    /// A flat state vector of the simulation, copied under the lock into a new array made after
    /// the lock is released: making a numpy array runs Python code, which may switch threads,
    /// and a thread that then waits for the lock while holding the GIL would never get it.
    fn read<'py>(
        &self,
        py: Python<'py>,
        f: impl FnOnce(&Simulation) -> &[f64],
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let copy = f(&self.lock()?.sim).to_vec();
        Ok(out_vector(py, &copy))
    }
}

/// Steps `sim` for about `budget` of wall time (at least one step) or to its end; a stop
/// (singularity, divergence) ends the run, as in `coop run`.
fn step_chunk(sim: &mut Simulation, budget: std::time::Duration) -> Result<(), SimError> {
    let start = std::time::Instant::now();
    while !sim.finished() {
        match sim.step() {
            Ok(()) | Err(SimError::Stopped { .. }) => {}
            Err(e) => return Err(e),
        }
        if start.elapsed() >= budget {
            break;
        }
    }
    Ok(())
}

#[pymethods]
impl PySimulation {
    /// Builds the plant, the controller and the start state of `scenario` (writes no file).
    /// `trace=True` keeps per-step traces for [`Self::trace`]; `log` is a path for an MCAP log
    /// (the `coop run` log, Foxglove-ready) at `log_rate` Hz (default: the scenario's rate).
    ///
    /// `controller` is a joint-level controller of the user's in place of the scenario's: an
    /// object whose `step(m)` returns the (N,) joint torques from a `coop.Measurement` `m`
    /// (`m.t`, `m.q`, `m.qd`, `m.object_pose`, `m.object_velocity`, read-only arrays) once per
    /// control period (and whose `reset()`, if any, is called first). An exception in it ends the
    /// run with its message as the reason and is raised again by `step()` / `run()`.
    #[new]
    #[pyo3(signature = (scenario, trace=false, log=None, log_rate=None, controller=None))]
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        trace: bool,
        log: Option<PathBuf>,
        log_rate: Option<f64>,
        controller: Option<Py<PyAny>>,
    ) -> PyResult<PySimulation> {
        let mut sc = scenario_arg(scenario, "Simulation")?.inner.clone();
        if let Some(rate) = log_rate {
            sc.set_log_rate(rate).map_err(scenario_err)?;
        }
        let (mut sim, user_error) = match controller {
            None => (Simulation::new(&sc).map_err(sim_err)?, None),
            Some(obj) => {
                let slot = crate::user::ErrorSlot::default();
                let user = crate::user::PyJointController::new(obj.into_bound(py), slot.clone())?;
                let sim = Simulation::with_controller(&sc, Box::new(user)).map_err(sim_err)?;
                if let Some(e) = slot.lock().ok().and_then(|mut s| s.take()) {
                    return Err(e);
                }
                (sim, Some(slot))
            }
        };
        if let Some(path) = log {
            let rate = sc.logging.rate;
            if rate <= 0.0 {
                return Err(sim_err(SimError::Config(
                    "log: the log rate is 0 (logging.rate or log_rate); give a positive rate"
                        .into(),
                )));
            }
            // The log's folder is created, as `coop run --out DIR` creates DIR.
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| {
                    sim_err(SimError::Output(format!(
                        "log: cannot create the folder {}: {e}",
                        dir.display()
                    )))
                })?;
            }
            let sink = McapSink::create(&path, &sim, rate).map_err(sim_err)?;
            sim.add_sink(Box::new(sink));
        }
        let trace = trace.then(|| sim.add_sink(Box::new(TraceSink::default())));
        let disturbance =
            Disturbance::new(&sc.disturbance, sim.system().object_dim()).map_err(sim_err)?;
        Ok(PySimulation {
            state: Mutex::new(SimState {
                sim,
                trace,
                disturbance,
                user_error,
            }),
        })
    }

    /// True once the run reached its duration or stopped early.
    #[getter]
    fn finished(&self) -> PyResult<bool> {
        Ok(self.lock()?.sim.finished())
    }

    /// Time of the current sample, s.
    #[getter]
    fn time(&self) -> PyResult<f64> {
        Ok(self.lock()?.sim.time())
    }

    /// (control steps taken, in all).
    #[getter]
    fn steps(&self) -> PyResult<(u64, u64)> {
        Ok(self.lock()?.sim.steps())
    }

    /// The control period, s.
    #[getter]
    fn control_period(&self) -> PyResult<f64> {
        Ok(self.lock()?.sim.control_period())
    }

    /// Total joint count N (all arms).
    #[getter]
    fn dof(&self) -> PyResult<usize> {
        Ok(self.lock()?.sim.joint_positions().len())
    }

    /// Joint angles of all arms at the current sample (N,), rad (arm order).
    #[getter]
    fn joint_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read(py, Simulation::joint_positions)
    }

    /// Joint velocities (N,), rad/s.
    #[getter]
    fn joint_velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read(py, Simulation::joint_velocities)
    }

    /// True object pose (planar `[x, y, θ]`; spatial `[x, y, z, qx, qy, qz, qw]`).
    #[getter]
    fn object_pose<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read(py, Simulation::object_pose)
    }

    /// True object velocity v0 (d,).
    #[getter]
    fn object_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read(py, Simulation::object_velocity)
    }

    /// The controller's joint torques of the last step (N,), before faults and limits, N m.
    #[getter]
    fn commanded_torques<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read(py, Simulation::commanded_torques)
    }

    /// The joint torques the plant received in the last step (N,), after faults and limits.
    #[getter]
    fn applied_torques<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read(py, Simulation::applied_torques)
    }

    /// The scenario's disturbance F_d(t) (d,): planar `[Fx, Fy, Mz]`, spatial `[f; τ]`, world
    /// axes, at the object frame's origin. It enters the object's equation as −F_d
    /// (M0 v̇0 + C0 v0 + g0 = Σ Gᵀλ − F_d), so the wrench an external plant applies is −F_d(t).
    fn disturbance<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut out = [0.0; 6];
        let d = {
            let g = self.lock()?;
            let d = g.disturbance.dim();
            g.disturbance.eval(t, &mut out[..d]);
            d
        };
        Ok(out_vector(py, &out[..d]))
    }

    /// The controller's nominal object: a dict with `name`, `kind` ("planar" / "spatial"),
    /// `mass`, `com` (3,), `inertia` (3, 3) about the centre of mass, `size` (3,) and `grasps`
    /// (grasp name → object_T_grasp, 4×4).
    #[getter]
    fn object<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        // A copy under the lock; the Python objects are made after it is released (see `read`).
        let o = self.lock()?.sim.system().object().clone();
        let d = PyDict::new(py);
        d.set_item("name", &o.name)?;
        let kind = match o.kind {
            ObjectSpace::Planar => "planar",
            ObjectSpace::Spatial => "spatial",
        };
        d.set_item("kind", kind)?;
        d.set_item("mass", o.mass)?;
        d.set_item("com", out_vector(py, o.com.as_slice()))?;
        let inertia = DMatrix::from_fn(3, 3, |i, j| o.inertia[(i, j)]);
        d.set_item("inertia", out_matrix(py, &inertia))?;
        d.set_item("size", out_vector(py, o.size.as_slice()))?;
        let grasps = PyDict::new(py);
        for gr in &o.grasps {
            let h = gr.pose.to_homogeneous();
            grasps.set_item(
                &gr.name,
                out_matrix(py, &DMatrix::from_fn(4, 4, |i, j| h[(i, j)])),
            )?;
        }
        d.set_item("grasps", grasps)?;
        Ok(d)
    }

    /// One control period. Raises `coop.SimulationStopped` when the run stops early at this step
    /// (the summary then says why); after the duration, a `coop.ConfigError`. With `tau`, a
    /// float64 array (N,) of joint torques, N m, the plant steps with those torques in place of
    /// the controller's (the controller is not called; faults and torque limits apply). The
    /// exception a Python `controller` raised is raised here (the run has stopped).
    #[pyo3(signature = (tau=None))]
    fn step(&self, tau: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        // `tau` is converted, and the exception made, with the lock released (see `read`):
        // either can run Python code.
        let tau = match tau {
            None => None,
            Some(tau) => {
                let n = self.lock()?.sim.joint_positions().len();
                Some(vector(tau, "tau", n)?)
            }
        };
        let mut g = self.lock()?;
        let stepping = Stepping::new(self);
        let r = match &tau {
            None => g.sim.step(),
            Some(v) => with_slice(v, |s| g.sim.step_with_torques(s)),
        };
        drop(stepping);
        let user_error = g.take_user_error();
        drop(g);
        if let Some(e) = user_error {
            return Err(e);
        }
        r.map_err(sim_err)
    }

    /// Runs to the end with the GIL released, finishes the sinks (closes the log) and returns
    /// the summary (the dict of summary.json). An early stop is not an exception here: the
    /// summary has ok = False and its reason, as `coop run --json`. Ctrl-C stops the run with
    /// reason "interrupted", closes the log and raises KeyboardInterrupt.
    fn run<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        if self.lock()?.user_error.is_some() {
            return self.run_with_python_controller(py);
        }
        loop {
            // The error becomes a Python exception once the lock is released (raising one runs
            // Python code, which must never happen under the lock: another thread could then
            // wait for the lock while holding the GIL).
            let done = py
                .detach(|| -> Result<Result<bool, SimError>, PyErr> {
                    let mut g = self.lock()?;
                    Ok(step_chunk(&mut g.sim, SIGNAL_CHECK_INTERVAL).map(|()| g.sim.finished()))
                })?
                .map_err(sim_err)?;
            if let Err(interrupt) = py.check_signals() {
                {
                    let mut g = self.lock()?;
                    g.sim.stop("interrupted");
                    // The interrupt is what the caller sees; the log is closed either way.
                    let _ = g.sim.finish();
                }
                return Err(interrupt);
            }
            if done {
                break;
            }
        }
        self.finish(py)
    }

    /// The wrench-distribution program's report of the last step as a dict (`solve_us`,
    /// `iterations`, `programs`, `infeasible`, `fallback_pseudo_inverse`, `active_cones`, `active_torques`,
    /// `slack`), or None: the scenario's `[distribution]` is the pseudo-inverse, or no step of the
    /// built-in controller ran yet.
    fn distribution_report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let report = self.lock()?.sim.distribution_report().copied();
        to_python(py, &report)
    }

    /// The summary so far (final once finished), as a dict.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.lock()?.sim.summary();
        to_python(py, &s)
    }

    /// Ends the run: every sink finishes (the MCAP log is closed) and the final summary is
    /// returned as a dict. Idempotent.
    fn finish<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let finished = self.lock()?.sim.finish();
        to_python(py, &finished.map_err(sim_err)?)
    }

    /// A snapshot of the run between two control steps (a `coop.SimState`, picklable):
    /// `set_state` on this or a fresh simulation of the same scenario continues the run bit for
    /// bit from here. With a Python controller, its `get_state()` is pickled into the snapshot (a
    /// controller without `get_state` / `set_state` methods: a `coop.ConfigError`, no snapshot).
    fn state(&self) -> PyResult<crate::state::PySimState> {
        let r = {
            let g = self.lock()?;
            let stepping = Stepping::new(self);
            let r = g.sim.state();
            drop(stepping);
            r
        };
        Ok(crate::state::PySimState {
            inner: r.map_err(sim_err)?,
        })
    }

    /// Restores a `coop.SimState` of a simulation of the same scenario (a `coop.ConfigError`,
    /// nothing changed, for one of another scenario).
    fn set_state(&self, state: &Bound<'_, PyAny>) -> PyResult<()> {
        let state = state.cast::<crate::state::PySimState>().map_err(|_| {
            PyTypeError::new_err("set_state: expected a coop.SimState (from Simulation.state())")
        })?;
        let r = {
            let mut g = self.lock()?;
            let stepping = Stepping::new(self);
            let r = g.sim.set_state(&state.get().inner);
            drop(stepping);
            r
        };
        r.map_err(sim_err)
    }

    /// Stops the run here (the summary then has ok = False and `reason`).
    fn stop(&self, reason: &str) -> PyResult<()> {
        self.lock()?.sim.stop(reason);
        Ok(())
    }

    /// The per-step traces so far (needs `trace=True`): a dict of arrays `t` (K,), `pose` (K, 3
    /// or 7), `error` and `u` (K, d), `internal_force` (K,), `q` and `qd` (K, N).
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        // A copy under the lock; the arrays are made after it is released (see `read`).
        let copied = {
            let g = self.lock()?;
            g.trace
                .and_then(|id| g.sim.sink::<TraceSink>(id))
                .map(|s| s.trace.clone())
        };
        let Some(tr) = copied else {
            return Err(PyRuntimeError::new_err(
                "coop.Simulation.trace: this simulation keeps no trace; build it with trace=True",
            ));
        };
        let d = PyDict::new(py);
        d.set_item("t", out_vector(py, &tr.t))?;
        d.set_item("pose", rows(py, &tr.pose)?)?;
        d.set_item("error", rows(py, &tr.error)?)?;
        d.set_item("u", rows(py, &tr.u)?)?;
        d.set_item("internal_force", out_vector(py, &tr.internal_force))?;
        d.set_item("q", rows(py, &tr.q)?)?;
        d.set_item("qd", rows(py, &tr.qd)?)?;
        Ok(d)
    }

    fn __repr__(&self) -> PyResult<String> {
        let g = self.lock()?;
        let (k, n) = g.sim.steps();
        Ok(format!(
            "coop.Simulation({:?}, controller={:?}, step {k} of {n})",
            g.sim.scenario().name,
            g.sim.scenario().controller
        ))
    }
}

/// Equal-length rows as a (K, width) array (K = 0: shape (0, 0)).
fn rows<'py>(py: Python<'py>, rows: &[Vec<f64>]) -> PyResult<Bound<'py, PyAny>> {
    let width = rows.first().map_or(0, Vec::len);
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let arr = PyArray1::from_vec(py, flat);
    arr.call_method1("reshape", (rows.len(), width))
}

/// A new 1-D float64 array.
type Array<'py> = Bound<'py, PyArray1<f64>>;

/// coop's cooperative controller alone: measured joints in, joint torques out, one call per
/// control period (for a robot's loop or another simulator, e.g. MuJoCo).
#[pyclass(name = "CooperativeController", module = "coop")]
pub struct PyController {
    inner: Mutex<CooperativeController>,
    control_period: f64,
}

impl PyController {
    fn lock(&self) -> PyResult<MutexGuard<'_, CooperativeController>> {
        self.inner.lock().map_err(|_| {
            PyRuntimeError::new_err("coop.CooperativeController: an earlier call failed")
        })
    }
}

#[pymethods]
impl PyController {
    /// Builds the controller of `scenario`'s selected entry (arms, object, grasps, nominal
    /// parameters, reference, internal-force and posture tasks; the plant sections are unused).
    #[new]
    fn new(scenario: &Bound<'_, PyAny>) -> PyResult<PyController> {
        let scenario = scenario_arg(scenario, "CooperativeController")?;
        let inner = CooperativeController::new(&scenario.inner).map_err(sim_err)?;
        Ok(PyController {
            inner: Mutex::new(inner),
            control_period: scenario.inner.simulation.control_period,
        })
    }

    /// Total joint count N (the length of q, qd and the torques).
    #[getter]
    fn dof(&self) -> PyResult<usize> {
        Ok(self.lock()?.dof())
    }

    /// Object dimension d (3 planar, 6 spatial).
    #[getter]
    fn object_dim(&self) -> PyResult<usize> {
        Ok(self.lock()?.object_dim())
    }

    /// The period the controller's internal states advance by per step, s.
    #[getter]
    fn control_period(&self) -> f64 {
        self.control_period
    }

    /// Joint torques (N,) at time `t` from the measured joint angles `q` and velocities `qd`
    /// (N,), the object state estimated from the arms' kinematics and the grasps.
    fn step<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        // The arguments are read and the result made without the lock held (see
        // `PySimulation::read`).
        let n = self.lock()?.dof();
        let (q, qd) = (vector(q, "q", n)?, vector(qd, "qd", n)?);
        let tau = with_slice(&q, |q| {
            with_slice(&qd, |qd| -> PyResult<_> {
                let mut c = self.lock()?;
                Ok(c.step(t, q, qd).map(<[f64]>::to_vec))
            })
        })?;
        Ok(out_vector(py, &tau.map_err(sim_err)?))
    }

    /// [`Self::step`] with a measured object pose (planar `[x, y, θ]`; spatial `[x, y, z, qx,
    /// qy, qz, qw]`) and velocity (d,).
    fn step_with_object<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        pose: &Bound<'py, PyAny>,
        velocity: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (n, d) = {
            let c = self.lock()?;
            (c.dof(), c.object_dim())
        };
        let pose_len = if d == 3 { 3 } else { 7 };
        let (q, qd) = (vector(q, "q", n)?, vector(qd, "qd", n)?);
        let (pose, vel) = (
            vector(pose, "pose", pose_len)?,
            vector(velocity, "velocity", d)?,
        );
        let tau = with_slice(&q, |q| {
            with_slice(&qd, |qd| {
                with_slice(&pose, |p| {
                    with_slice(&vel, |v| -> PyResult<_> {
                        let mut c = self.lock()?;
                        Ok(c.step_with_object(t, q, qd, p, v).map(<[f64]>::to_vec))
                    })
                })
            })
        })?;
        Ok(out_vector(py, &tau.map_err(sim_err)?))
    }

    /// The tracking error e = x0 − x0d of the last step (d,).
    fn tracking_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let e = self.lock()?.tracking_error().to_vec();
        Ok(out_vector(py, &e))
    }

    /// The last object pose and velocity the controller estimated, as two arrays.
    fn object_estimate<'py>(&self, py: Python<'py>) -> PyResult<(Array<'py>, Array<'py>)> {
        let (p, v) = self.lock()?.object_estimate();
        Ok((out_vector(py, &p), out_vector(py, &v)))
    }

    /// Restarts the internal states (integrals, observer, differentiators) and the estimate.
    fn reset(&self) -> PyResult<()> {
        self.lock()?.reset();
        Ok(())
    }
}
