//! Running a sweep: each run into its own directory (summary.json written atomically, a run that
//! fails or panics a row with its reason), the runs of a shard on a rayon pool with resume and the
//! output lock, and the results file once all of them are done.

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use super::error::{SweepError, MAX_JOBS};
use super::lock;
use super::plan::{RunSpec, Shard, Sweep};
use super::results::{
    io, manifest, read_manifest, results_files, scratch_name, write_atomic, write_csv, RunSummary,
};
use crate::{run_scenario, RunOptions};
use coop_scenario::{LoadOptions, Scenario};

/// How to run a sweep.
#[derive(Default)]
pub struct SweepOptions<'a> {
    /// Worker threads (0: one per core).
    pub jobs: usize,
    /// Run only this part.
    pub shard: Option<Shard>,
    /// Keep each run's MCAP log (`runs/<id>/run.mcap`, at the scenario's `logging.rate`).
    pub log: bool,
    /// When the output directory holds the results of another sweep (or of this one before a
    /// file it reads changed), remove them (`runs/`, the results files, `sweep.json`) and start
    /// afresh instead of refusing.
    pub redo: bool,
    /// When set (e.g. by Ctrl-C), no further run starts; runs under way finish.
    pub cancel: Option<&'a AtomicBool>,
    /// Called once before the runs start with (runs already done, runs to do).
    pub on_start: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Called after each run (from the worker thread that ran it) and for each run skipped as done.
    pub on_run: Option<&'a (dyn Fn(&RunRecord) + Sync)>,
}

/// One run's result.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Index in the expansion.
    pub index: usize,
    /// Run id.
    pub id: String,
    /// The results.csv row.
    pub row: Vec<String>,
    /// The run reached its duration.
    pub ok: bool,
    /// Why not (empty when ok).
    pub reason: String,
    /// Found done in the output directory (not run again).
    pub resumed: bool,
    /// Wall time of the whole run (loading, setup, simulation, writing), s (None when resumed).
    pub total_s: Option<f64>,
    /// Of it, the simulation loop (summary's `wall_time_s`), s.
    pub loop_s: Option<f64>,
}

impl RunRecord {
    /// Time beyond the simulation loop (loading the scenario, building the model, writing), s.
    pub fn overhead_s(&self) -> Option<f64> {
        Some(self.total_s? - self.loop_s.unwrap_or(0.0))
    }
}

/// What [`run_sweep`] did.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// Runs of this shard, in expansion order (those not run because of the cancel flag are absent).
    pub records: Vec<RunRecord>,
    /// Runs of this shard in total.
    pub total: usize,
    /// The results file written (None when cancelled before the end).
    pub results: Option<PathBuf>,
}

impl SweepReport {
    /// Runs that were not run because the sweep was cancelled.
    pub fn not_run(&self) -> usize {
        self.total - self.records.len()
    }
}

/// summary.json of a finished run, or None when absent or incomplete.
fn read_done(path: &Path) -> Option<RunSummary> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

/// What differs between the manifest `old` and `sweep`, for the refusal: the input files whose
/// content changed, appeared or went, else the number of runs.
fn difference(old: &serde_json::Value, sweep: &Sweep) -> String {
    let Some(before) = old.get("inputs").and_then(|v| v.as_array()) else {
        return "the results of another sweep (its sweep.json lists no input hashes)".into();
    };
    let before: BTreeMap<&str, &str> = before
        .iter()
        .filter_map(|e| Some((e.get("file")?.as_str()?, e.get("hash")?.as_str()?)))
        .collect();
    let mut said = Vec::new();
    for (f, h) in &sweep.inputs {
        let name = f.display().to_string();
        match before.get(name.as_str()) {
            Some(old) if old == h => {}
            Some(old) => said.push(format!(
                "`{name}` changed (content hash {old} then, {h} now)"
            )),
            None => said.push(format!("`{name}` was not read then")),
        }
    }
    for f in before.keys() {
        if !sweep
            .inputs
            .iter()
            .any(|(p, _)| p.display().to_string() == *f)
        {
            said.push(format!("`{f}` is no longer read"));
        }
    }
    if said.is_empty() {
        let runs = old.get("runs").and_then(|r| r.as_u64()).unwrap_or(0);
        said.push(format!(
            "it had {runs} runs, this sweep has {}",
            sweep.total
        ));
    }
    format!(
        "the results of another sweep, or of this one before its inputs changed: {}",
        said.join("; ")
    )
}

/// Removes the previous results in `out` (`--redo`).
fn clear_out(out: &Path) -> Result<(), SweepError> {
    let runs = out.join("runs");
    if runs.is_dir() {
        std::fs::remove_dir_all(&runs).map_err(io("cannot remove", &runs))?;
    }
    for f in results_files(out)
        .into_iter()
        .chain([out.join("sweep.json")])
        .filter(|f| f.is_file())
    {
        std::fs::remove_file(&f).map_err(io("cannot remove", &f))?;
    }
    Ok(())
}

/// Creates `out` and its manifest, or checks that the manifest there is this sweep's (refusing,
/// or with `redo` clearing, the results of another sweep). Called with `out` locked.
fn prepare_out(
    sweep: &Sweep,
    out: &Path,
    redo: bool,
    lock: &mut lock::OutLock,
) -> Result<(), SweepError> {
    let path = out.join("sweep.json");
    let runs = out.join("runs");
    let mismatch = |message: String| SweepError::Mismatch {
        path: out.to_path_buf(),
        message,
    };
    let stale = match std::fs::read_to_string(&path) {
        Ok(text) => {
            let old: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| SweepError::Mismatch {
                    path: path.clone(),
                    message: format!("not a sweep manifest ({e})"),
                })?;
            let same =
                old.get("fingerprint").and_then(|f| f.as_str()) == Some(sweep.fingerprint.as_str());
            (!same).then(|| difference(&old, sweep))
        }
        Err(_) => {
            let left = std::fs::read_dir(&runs).is_ok_and(|mut d| d.next().is_some())
                || !results_files(out).is_empty();
            left.then(|| {
                "results of an unknown sweep (runs/ or results files, but no sweep.json)".into()
            })
        }
    };
    if let Some(what) = stale {
        if !redo {
            return Err(mismatch(format!(
                "holds {what}; resuming would mix their rows with this sweep's: use another                  --out, or --redo to remove them and start afresh"
            )));
        }
        lock.exclusive_for_redo()?;
        clear_out(out)?;
    }
    if runs.exists() && !runs.is_dir() {
        return Err(SweepError::Io {
            what: "cannot create the runs folder",
            path: runs.clone(),
            source: std::io::Error::other("it exists and is not a directory"),
        });
    }
    std::fs::create_dir_all(&runs).map_err(io("cannot create the runs folder", &runs))?;
    if path.exists() {
        return lock.shared_again();
    }
    // Created only if absent (a hard link does not replace), so two parts starting at once
    // cannot both write theirs: the second compares with the first's.
    let text = serde_json::to_string_pretty(&manifest(sweep)).unwrap_or_default();
    let tmp = out.join(scratch_name("sweep.json.new"));
    write_atomic(&tmp, text.as_bytes())?;
    let linked = std::fs::hard_link(&tmp, &path);
    let _ = std::fs::remove_file(&tmp);
    match linked {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            let there = read_manifest(out)?;
            if there.get("fingerprint").and_then(|f| f.as_str()) != Some(sweep.fingerprint.as_str())
            {
                return Err(mismatch(format!(
                    "holds {}: another sweep started there at the same time; use another --out",
                    difference(&there, sweep)
                )));
            }
        }
        Err(e) => return Err(io("cannot write", &path)(e)),
    }
    lock.shared_again()
}

/// Runs one run of the sweep into `dir` (created): loads the scenario with the run's overrides,
/// runs it, and writes `dir/summary.json`. Never fails: a run that cannot be set up, fails or panics
/// gets a summary `{ "ok": false, "reason": ... }`; only writing can fail.
pub fn run_entry(
    sweep: &Sweep,
    run: &RunSpec,
    dir: &Path,
    log: bool,
) -> Result<RunRecord, SweepError> {
    run_entry_interruptible(sweep, run, dir, log, None)?.ok_or_else(|| SweepError::Io {
        what: "run interrupted",
        path: dir.to_path_buf(),
        source: std::io::Error::other("interrupted"),
    })
}

/// [`run_entry`] that stops at the next control step once `interrupt` is set (a Ctrl-C seen by
/// the caller): the log, if any, is finished, no summary.json is written (the run is not done,
/// so a resumed sweep runs it again) and the result is None.
pub fn run_entry_interruptible(
    sweep: &Sweep,
    run: &RunSpec,
    dir: &Path,
    log: bool,
    interrupt: Option<&AtomicBool>,
) -> Result<Option<RunRecord>, SweepError> {
    run_entry_with(sweep, run, dir, log, interrupt, None)
}

/// Makes a run's joint-level controller from the run and its loaded scenario
/// ([`run_entry_with`]); an error fails the run (a row with ok = false and the reason).
pub type ControllerFactory<'a> =
    &'a mut dyn FnMut(
        &RunSpec,
        &Scenario,
    ) -> Result<Box<dyn coop_sim::JointController>, coop_sim::SimError>;

/// [`run_entry_interruptible`] with the run's controller made by `factory` (coop.Sweep's
/// controller factory) in place of the scenario's, when given.
pub fn run_entry_with(
    sweep: &Sweep,
    run: &RunSpec,
    dir: &Path,
    log: bool,
    interrupt: Option<&AtomicBool>,
    mut factory: Option<ControllerFactory<'_>>,
) -> Result<Option<RunRecord>, SweepError> {
    let start = Instant::now();
    std::fs::create_dir_all(dir).map_err(io("cannot create", dir))?;
    let sets = sweep.overrides(run);
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let scenario = Scenario::load_with(
            &sweep.file.scenario,
            &LoadOptions {
                controller: None,
                sets: &sets,
                relocate: None,
            },
        )?;
        let controller = match factory.as_mut() {
            Some(make) => Some(make(run, &scenario)?),
            None => None,
        };
        let opts = RunOptions {
            out_dir: log.then(|| dir.to_path_buf()),
            interrupt,
            controller,
            ..RunOptions::default()
        };
        run_scenario(&scenario, opts)
    }));
    if interrupt.is_some_and(|i| i.load(Ordering::SeqCst)) {
        return Ok(None);
    }
    let failed = RunSummary::failed;
    let summary = match outcome {
        Ok(Ok(o)) => RunSummary::Ran(Box::new(o.summary)),
        Ok(Err(e)) => failed(e.to_string()),
        Err(p) => failed(format!(
            "panic: {}",
            p.downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| p.downcast_ref::<&str>().copied())
                .unwrap_or("?")
        )),
    };
    // Written through `serde_json::Value` (keys sorted), as sweeps have always written it.
    let text = serde_json::to_value(&summary)
        .and_then(|v| serde_json::to_string_pretty(&v))
        .unwrap_or_default();
    let path = dir.join("summary.json");
    write_atomic(&path, text.as_bytes())?;
    // The row comes from the text as written, exactly as a resumed sweep reads it back.
    let summary: RunSummary = serde_json::from_str(&text).unwrap_or(summary);
    let mut rec = record(sweep, run, &summary, false);
    rec.total_s = Some(start.elapsed().as_secs_f64());
    Ok(Some(rec))
}

fn record(sweep: &Sweep, run: &RunSpec, summary: &RunSummary, resumed: bool) -> RunRecord {
    RunRecord {
        index: run.index,
        id: run.id.clone(),
        row: sweep.row(run, summary),
        ok: summary.ok(),
        reason: summary.reason().to_string(),
        resumed,
        total_s: None,
        loop_s: summary.wall_time_s(),
    }
}

/// Runs the sweep's runs of `opts.shard` into `out` (see the module docs), skipping those already
/// done there, and writes the results file once all of them are.
pub fn run_sweep(
    sweep: &Sweep,
    out: &Path,
    opts: &SweepOptions,
) -> Result<SweepReport, SweepError> {
    if opts.jobs > MAX_JOBS {
        return Err(SweepError::Jobs { jobs: opts.jobs });
    }
    if out.exists() && !out.is_dir() {
        return Err(SweepError::Io {
            what: "cannot create the output directory",
            path: out.to_path_buf(),
            source: std::io::Error::other("it exists and is not a directory"),
        });
    }
    std::fs::create_dir_all(out).map_err(io("cannot create the output directory", out))?;
    // Held until the sweep returns: a second sweep into `out` (or into the same part) refuses.
    let mut lock = lock::OutLock::acquire(out, opts.shard)?;
    prepare_out(sweep, out, opts.redo, &mut lock)?;
    let mine = sweep.shard_runs(opts.shard);
    let mut records: Vec<RunRecord> = Vec::with_capacity(mine.len());
    let mut todo = Vec::new();
    for run in &mine {
        match read_done(&out.join("runs").join(&run.id).join("summary.json")) {
            Some(s) => records.push(record(sweep, run, &s, true)),
            None => todo.push(run),
        }
    }
    if let Some(f) = opts.on_start {
        f(records.len(), todo.len());
    }
    if let Some(f) = opts.on_run {
        records.iter().for_each(f);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs)
        .build()
        .map_err(|e| SweepError::Io {
            what: "cannot start the worker threads",
            path: out.to_path_buf(),
            source: std::io::Error::other(format!("--jobs {}: {e}", opts.jobs)),
        })?;
    let done = Mutex::new(Vec::with_capacity(todo.len()));
    let first_error = Mutex::new(None);
    pool.install(|| {
        todo.par_iter().with_max_len(1).for_each(|run| {
            if opts.cancel.is_some_and(|c| c.load(Ordering::SeqCst)) {
                return;
            }
            match run_entry(sweep, run, &out.join("runs").join(&run.id), opts.log) {
                Ok(rec) => {
                    if let Some(f) = opts.on_run {
                        f(&rec);
                    }
                    done.lock().unwrap_or_else(|e| e.into_inner()).push(rec);
                }
                Err(e) => {
                    first_error
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .get_or_insert(e);
                }
            }
        })
    });
    if let Some(e) = first_error.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    records.extend(done.into_inner().unwrap_or_else(|e| e.into_inner()));
    records.sort_by_key(|r| r.index);
    let mut report = SweepReport {
        records,
        total: mine.len(),
        results: None,
    };
    if report.not_run() == 0 {
        let name = opts
            .shard
            .map_or("results.csv".to_string(), |s| s.results_name());
        let path = out.join(name);
        let rows: Vec<&[String]> = report.records.iter().map(|r| r.row.as_slice()).collect();
        write_csv(&path, &sweep.columns(), &rows)?;
        report.results = Some(path);
    }
    drop(lock);
    Ok(report)
}
