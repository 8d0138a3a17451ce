//! [`run_scenario`]: a whole run as `coop run` does it — build the [`Simulation`], attach the
//! default sinks (the MCAP log when an output directory and a log rate are given, a trace when
//! asked), step to the end, finish the sinks and write `summary.json` (docs/simulation.md).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::mcap_sink::McapSink;
use coop_sim::joint::JointController;
use coop_sim::metrics::Summary;
use coop_sim::simulation::{Simulation, Trace, TraceSink};
use coop_sim::ScenarioSpec;
use coop_sim::SimError;

/// How to run.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Directory for `run.mcap` and `summary.json` (created). None: write nothing.
    pub out_dir: Option<PathBuf>,
    /// Override `logging.rate` (Hz; 0 disables the MCAP file).
    pub log_rate: Option<f64>,
    /// Called every control step with (steps done, steps total).
    pub progress: Option<&'a mut dyn FnMut(u64, u64)>,
    /// Keep per-sample traces in the outcome (for tests and plots).
    pub keep_trace: bool,
    /// Checked once per control step: when set, the run stops there with ok = false and reason
    /// "interrupted" (the log and the summary are still finished and written).
    pub interrupt: Option<&'a AtomicBool>,
    /// A joint-level controller in place of the scenario's ([`Simulation::with_controller`]).
    pub controller: Option<Box<dyn JointController>>,
}

/// The result of a run that got past setup (it may still have stopped early: `summary.ok`).
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The summary (also written to `summary.json`).
    pub summary: Summary,
    /// Traces when asked for.
    pub trace: Option<Trace>,
}

/// Loads, builds and runs a scenario to its end (or its early stop).
pub fn run_scenario(s: &ScenarioSpec, mut opts: RunOptions) -> Result<RunOutcome, SimError> {
    let mut sim = match opts.controller.take() {
        Some(c) => Simulation::with_controller(s, c)?,
        None => Simulation::new(s)?,
    };
    let rate = opts.log_rate.unwrap_or(s.logging.rate);
    if let Some(d) = &opts.out_dir {
        std::fs::create_dir_all(d)
            .map_err(|e| SimError::Output(format!("cannot create `{}`: {e}", d.display())))?;
        if rate > 0.0 {
            let sink = McapSink::create(&d.join("run.mcap"), &sim, rate)?;
            sim.add_sink(Box::new(sink));
        }
    }
    let trace = opts
        .keep_trace
        .then(|| sim.add_sink(Box::new(TraceSink::default())));
    let (_, total) = sim.steps();
    while !sim.finished() {
        if opts.interrupt.is_some_and(|f| f.load(Ordering::Relaxed)) {
            sim.stop("interrupted");
            break;
        }
        match sim.step() {
            Ok(()) | Err(SimError::Stopped { .. }) => {}
            Err(e) => return Err(e),
        }
        if let Some(p) = opts.progress.as_mut() {
            p(sim.steps().0, total);
        }
    }
    let summary = sim.finish()?;
    let trace = trace
        .and_then(|id| sim.remove_sink::<TraceSink>(id))
        .map(|t| t.trace);
    if let Some(d) = &opts.out_dir {
        let text =
            serde_json::to_string_pretty(&summary).map_err(|e| SimError::Output(e.to_string()))?;
        let p = d.join("summary.json");
        std::fs::write(&p, text + "\n")
            .map_err(|e| SimError::Output(format!("cannot write `{}`: {e}", p.display())))?;
    }
    Ok(RunOutcome { summary, trace })
}
