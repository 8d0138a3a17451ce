//! `coop sweep SWEEP.toml --out DIR [--jobs N] [--shard I/N] [--log]` and
//! `coop sweep merge DIR... --out DIR`: parses the arguments, shows progress and prints what the
//! library (coop_runs::sweep) did. docs/sweeps.md describes the file format and the outputs.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use clap::{Args, Subcommand};
use coop_runs::sweep::{merge, run_sweep, RunRecord, Shard, Sweep, SweepOptions};
use indicatif::{ProgressBar, ProgressStyle};

use crate::error::CliError;
use crate::output::print;

/// Arguments of `coop sweep`.
#[derive(Debug, Args)]
#[command(
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_help = "\
Writes DIR/results.csv (one row per run: run id, swept keys, seed, the summary's scalar fields),
DIR/runs/<run>/summary.json and DIR/sweep.json. Run again with the same --out to finish an
interrupted sweep (runs with a complete summary.json are skipped; refused when a file the sweep
reads changed since, unless --redo). DIR is locked while the sweep runs: a second sweep into it
refuses, naming the pid of the first. Without --shard the part is
taken from SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT or JOB_COMPLETION_INDEX/COOP_SHARD_COUNT;
a part writes DIR/results.shard-I-of-N.csv, joined by `coop sweep merge`. See docs/sweeps.md.

Examples:
  coop sweep examples/dual_two_link/sweep_robustness.toml --out runs/sweeps/robustness
  coop sweep SWEEP.toml --out runs/part0 --shard 0/2
  coop sweep merge runs/part0 runs/part1 --out runs/all"
)]
pub struct SweepArgs {
    #[command(subcommand)]
    command: Option<SweepSubcommand>,
    /// Sweep file (TOML; docs/sweeps.md).
    #[arg(value_name = "SWEEP.toml", required = true)]
    pub(crate) sweep: Option<PathBuf>,
    /// Output directory (created; reused to resume).
    #[arg(long, value_name = "DIR", required = true)]
    out: Option<PathBuf>,
    /// Runs at a time (default: one per core).
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Run only part I of N (0 <= I < N): the runs whose index is I modulo N.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Keep each run's MCAP log (DIR/runs/<run>/run.mcap, at the scenario's logging.rate).
    #[arg(long)]
    log: bool,
    /// When DIR holds the results of another sweep, or of this one before a file it reads
    /// changed: remove them (runs/, results files, sweep.json) and start afresh (refused without).
    #[arg(long)]
    redo: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Subcommand)]
enum SweepSubcommand {
    /// Join the parts of a sharded sweep into one results.csv (equal to the unsharded one).
    Merge {
        /// Directories written by the parts (`coop sweep ... --shard I/N --out DIR`).
        #[arg(value_name = "DIR", required = true)]
        dirs: Vec<PathBuf>,
        /// Directory for results.csv and sweep.json (may be one of the parts').
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
}

/// Runs `coop sweep`.
pub fn run(args: &SweepArgs) -> Result<(), CliError> {
    if let Some(SweepSubcommand::Merge { dirs, out }) = &args.command {
        let path = merge(dirs, out)?;
        print(&format!("written      {}\n", path.display()))?;
        return Ok(());
    }
    let (Some(file), Some(out)) = (&args.sweep, &args.out) else {
        return Err(CliError::BadOption {
            arg: "SWEEP.toml",
            message: "give a sweep file and --out DIR".into(),
        });
    };
    let shard = match &args.shard {
        Some(s) => Some(Shard::parse(s)?),
        None => Shard::from_env(|k| std::env::var(k).ok())?,
    };
    let sweep = Sweep::load(file)?;
    let cancel = Arc::new(AtomicBool::new(false));
    for sig in signal_hook::consts::TERM_SIGNALS {
        // A second signal while the first is being honoured exits at once (status 130).
        signal_hook::flag::register_conditional_shutdown(*sig, 130, Arc::clone(&cancel))
            .map_err(CliError::SweepSignal)?;
        signal_hook::flag::register(*sig, Arc::clone(&cancel)).map_err(CliError::SweepSignal)?;
    }
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(0);
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} sweep [{bar:40}] {pos}/{len} runs {msg} ({elapsed} / ~{eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    };
    let failed = AtomicUsize::new(0);
    let on_start = |done: usize, todo: usize| {
        bar.set_length(todo as u64);
        if done > 0 {
            bar.println(format!("{done} runs already done in {}", out.display()));
        }
    };
    let on_run = |r: &RunRecord| {
        if !r.resumed {
            if !r.ok {
                failed.fetch_add(1, Ordering::Relaxed);
                bar.set_message(format!("({} failed)", failed.load(Ordering::Relaxed)));
            }
            bar.inc(1);
        }
    };
    let opts = SweepOptions {
        jobs: args.jobs.unwrap_or(0),
        shard,
        log: args.log,
        redo: args.redo,
        cancel: Some(&cancel),
        on_start: Some(&on_start),
        on_run: Some(&on_run),
    };
    let report = run_sweep(&sweep, out, &opts)?;
    bar.finish_and_clear();
    if report.results.is_none() {
        return Err(CliError::SweepInterrupted {
            done: report.records.len(),
            total: report.total,
            left: report.not_run(),
            out: out.display().to_string(),
        });
    }
    print(&summary_text(&report))?;
    Ok(())
}

/// What `coop sweep` prints at the end.
fn summary_text(report: &coop_runs::sweep::SweepReport) -> String {
    let recs = &report.records;
    let ok = recs.iter().filter(|r| r.ok).count();
    let resumed = recs.iter().filter(|r| r.resumed).count();
    let mut t = format!(
        "runs         {} ({ok} ok, {} not ok; {resumed} found done, {} run now)\n",
        recs.len(),
        recs.len() - ok,
        recs.len() - resumed
    );
    let over: Vec<f64> = recs.iter().filter_map(RunRecord::overhead_s).collect();
    if !over.is_empty() {
        let mean = over.iter().sum::<f64>() / over.len() as f64;
        let max = over.iter().cloned().fold(0.0, f64::max);
        t.push_str(&format!(
            "overhead     {:.2} ms mean, {:.2} ms max per run beyond the simulation loop (loading, setup, writing)\n",
            1e3 * mean,
            1e3 * max
        ));
    }
    for r in recs.iter().filter(|r| !r.ok).take(10) {
        t.push_str(&format!("not ok       {}: {}\n", r.id, r.reason));
    }
    if recs.len() - ok > 10 {
        t.push_str(&format!(
            "             ... and {} more (column `reason`)\n",
            recs.len() - ok - 10
        ));
    }
    if let Some(p) = &report.results {
        t.push_str(&format!("written      {}\n", p.display()));
    }
    t
}
