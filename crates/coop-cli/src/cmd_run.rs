//! `coop run SCENARIO.toml [--out DIR] [--controller NAME] [--force]`: runs a scenario with a
//! progress bar, writes `DIR/run.mcap` and `DIR/summary.json` (default `DIR` =
//! `runs/<scenario>/<controller>`), and prints a short summary. A `DIR` that holds a previous run
//! is refused unless `--force`. `coop run --from RUN.mcap` re-runs the scenario attached to a log
//! (coop-sim's `inputs`: its files extracted into `DIR/inputs/`, its recorded options applied). The run itself is coop-sim's `run_scenario` (a `Simulation` with
//! the default sinks).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use clap::Args;
use coop_runs::{run_scenario, RunOptions};
use coop_scenario::{LoadOptions, Override, Relocation, Scenario};
use coop_sim::{ScenarioError, SimError};
use indicatif::{ProgressBar, ProgressStyle};
use signal_hook::consts::{SIGINT, SIGTERM};

use crate::error::CliError;

/// Arguments of `coop run`.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// Scenario file (TOML; see docs/scenario.md).
    #[arg(
        value_name = "SCENARIO.toml",
        required_unless_present = "from",
        conflicts_with = "from"
    )]
    pub scenario: Option<PathBuf>,
    /// Re-run the scenario attached to a run log (its input files, `--controller` and overrides),
    /// extracted into DIR/inputs/; further --set / --controller / --log-rate apply on top.
    #[arg(long, value_name = "RUN.mcap")]
    pub from: Option<PathBuf>,
    /// Output directory for run.mcap and summary.json (default: runs/<scenario name>/<controller>;
    /// with --from, `rerun` beside the log).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace a previous run in the output directory (refused without it).
    #[arg(long)]
    pub force: bool,
    /// Controller entry to run (`[controllers.NAME]`), overriding the file's `controller`.
    #[arg(long)]
    pub controller: Option<String>,
    /// Logging rate in Hz (overrides `logging.rate`; 0 writes no MCAP file).
    #[arg(long)]
    pub log_rate: Option<f64>,
    /// Override a scenario key by its dotted path after includes (repeatable), e.g.
    /// `--set controllers.ctc.kp=20 --set simulation.duration=5`; type-checked as in the file.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Run even beyond the plant-step limit (`simulation.max_plant_steps`, default 10⁹ steps).
    #[arg(long)]
    pub allow_long: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Print the whole summary as JSON instead of the short table.
    #[arg(long)]
    pub json: bool,
}

fn fmt_axes(names: &[String], v: &[f64]) -> String {
    names
        .iter()
        .zip(v)
        .map(|(n, x)| format!("{n} {x:.3e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Loads `path` with the `--controller`, `--set KEY=VALUE` and `--allow-long` options of `coop run` and `coop
/// check` (one path: `Scenario::load_with` validates both as it validates the file).
pub fn load_scenario(
    path: &Path,
    controller: Option<&str>,
    sets: &[String],
    allow_long: bool,
) -> Result<Scenario, ScenarioError> {
    load_with(path, controller, Vec::new(), sets, allow_long, None)
}

/// [`load_scenario`] after the overrides `first` (a log's recorded ones), reading moved inputs
/// through `relocate`.
fn load_with(
    path: &Path,
    controller: Option<&str>,
    mut first: Vec<Override>,
    sets: &[String],
    allow_long: bool,
    relocate: Option<&Relocation>,
) -> Result<Scenario, ScenarioError> {
    for s in sets {
        first.push(Override::parse(s)?);
    }
    if allow_long {
        first.push(Override::allow_long());
    }
    let options = LoadOptions {
        controller,
        sets: &first,
        relocate,
    };
    Scenario::load_with(path, &options)
}

/// A directory that holds a previous run is refused unless `force`.
fn check_previous(out: &Path, force: bool) -> Result<(), CliError> {
    if force {
        return Ok(());
    }
    match ["summary.json", "run.mcap", "inputs"]
        .into_iter()
        .find(|f| out.join(f).exists())
    {
        Some(file) => Err(CliError::PreviousRun {
            dir: out.display().to_string(),
            file,
        }),
        None => Ok(()),
    }
}

/// `coop run --from LOG`: the log's inputs extracted into `<out>/inputs/`, loaded with the
/// recorded `--controller` and overrides (then the command line's), checked to read nothing
/// else. Returns the scenario and the output directory.
fn from_log(args: &RunArgs, log: &Path) -> Result<(Scenario, PathBuf), CliError> {
    let inputs_err = |message: String| {
        CliError::Sim(SimError::Inputs {
            file: log.to_path_buf(),
            message,
        })
    };
    if !log.is_file() {
        return Err(inputs_err("no such file".into()));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| log.parent().unwrap_or(Path::new("")).join("rerun"));
    let same = |a: &Path, b: &Path| {
        std::fs::canonicalize(a)
            .ok()
            .is_some_and(|a| std::fs::canonicalize(b).ok() == Some(a))
    };
    if same(&out.join("run.mcap"), log) {
        return Err(inputs_err(format!(
            "the output directory `{}` is the log's own: choose another --out",
            out.display()
        )));
    }
    check_previous(&out, args.force)?;
    let dir = out.join("inputs");
    // `--force` replaces `inputs/`: never when it holds the log this command reads.
    let inside = |d: &Path| {
        std::fs::canonicalize(d)
            .ok()
            .zip(std::fs::canonicalize(log).ok())
            .is_some_and(|(d, l)| l.starts_with(d))
    };
    if args.force && inside(&dir) {
        return Err(inputs_err(format!(
            "the log is inside `{}`, which --force would remove before reading it: choose another \
             --out (or copy the log out of it first)",
            dir.display()
        )));
    }
    if args.force && dir.exists() {
        std::fs::remove_dir_all(&dir)
            .map_err(|e| inputs_err(format!("cannot remove `{}`: {e}", dir.display())))?;
    }
    // What this creates it removes again when the log cannot be re-run.
    let made = from_inputs(args, log, &dir);
    if made.is_err() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok((made?, out))
}

/// The scenario of the log `log`, extracted into `dir` and loaded (see [`from_log`]).
fn from_inputs(args: &RunArgs, log: &Path, dir: &Path) -> Result<Scenario, CliError> {
    let ex = coop_runs::inputs::extract(log, dir)?;
    let recorded = ex
        .loaded_with
        .sets
        .iter()
        .map(|t| {
            Override::parse(t).map(|mut o| {
                o.origin = format!("{}: recorded override {t}", log.display());
                o
            })
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(SimError::from)?;
    let controller = args
        .controller
        .as_deref()
        .or(ex.loaded_with.controller.as_deref());
    let s = load_with(
        &ex.scenario,
        controller,
        recorded,
        &args.set,
        args.allow_long,
        Some(&ex.relocation),
    )
    .map_err(SimError::from)?;
    let root = coop_runs::inputs::normalize(dir);
    let read = s.files.iter().chain([&s.object.file]);
    if let Some(f) = read
        .chain(s.arms.iter().map(|a| &a.urdf))
        .find(|f| !coop_runs::inputs::normalize(f).starts_with(&root))
    {
        return Err(CliError::Sim(SimError::Inputs {
            file: log.to_path_buf(),
            message: format!(
                "its scenario reads `{}`, which is not among the attached inputs",
                f.display()
            ),
        }));
    }
    Ok(s)
}

/// SIGINT and SIGTERM set the returned flag (the run stops at its next control step and finishes
/// its log and summary) and record which signal came; a second signal while the first is being
/// honoured exits at once with 128 + its number.
fn interrupt_handlers() -> Result<(Arc<AtomicBool>, Arc<AtomicUsize>), CliError> {
    let stop = Arc::new(AtomicBool::new(false));
    let which = Arc::new(AtomicUsize::new(0));
    for sig in [SIGINT, SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&stop))
            .map_err(CliError::Signal)?;
        signal_hook::flag::register_usize(sig, Arc::clone(&which), sig as usize)
            .map_err(CliError::Signal)?;
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(CliError::Signal)?;
    }
    Ok((stop, which))
}

/// Runs `coop run`.
pub fn run(args: RunArgs) -> Result<(), CliError> {
    let (mut scenario, out) = match (&args.from, &args.scenario) {
        (Some(log), _) => from_log(&args, log)?,
        (None, Some(path)) => {
            let s = load_scenario(path, args.controller.as_deref(), &args.set, args.allow_long)
                .map_err(SimError::from)?;
            let out = args
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("runs").join(&s.name).join(&s.controller));
            check_previous(&out, args.force)?;
            (s, out)
        }
        (None, None) => {
            return Err(CliError::Flag {
                flag: "SCENARIO",
                message: "give a scenario file or --from RUN.mcap".into(),
            })
        }
    };
    if let Some(rate) = args.log_rate {
        scenario.set_log_rate(rate).map_err(|e| match e {
            ScenarioError::Invalid { message, .. } => CliError::Flag {
                flag: "--log-rate",
                message,
            },
            other => CliError::Sim(other.into()),
        })?;
    }
    if let Some(w) = scenario.log_rate_warning() {
        eprintln!("warning: {w}");
    }
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(1);
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} {msg} [{bar:40}] {percent:>3}% ({elapsed} / ~{eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b.set_message(format!("{} / {}", scenario.name, scenario.controller));
        b
    };
    let mut progress = |done: u64, total: u64| {
        if done == 1 {
            bar.set_length(total);
        }
        if done % 256 == 0 || done == total {
            bar.set_position(done);
        }
    };
    let (stop, signal) = interrupt_handlers()?;
    let opts = RunOptions {
        out_dir: Some(out.clone()),
        log_rate: None,
        progress: Some(&mut progress),
        interrupt: Some(&stop),
        ..RunOptions::default()
    };
    let outcome = run_scenario(&scenario, opts)?;
    bar.finish_and_clear();
    let s = &outcome.summary;
    if args.json {
        println!("{}", serde_json::to_string_pretty(s).unwrap_or_default());
    } else {
        println!("scenario     {} ({})", s.scenario, s.scenario_file);
        println!(
            "controller   {} ({}), plant {}, {} ×{}",
            s.controller, s.controller_kind, s.plant, s.integrator, s.substeps
        );
        println!(
            "time         {:.3} s simulated in {} steps, {:.3} s wall (×{:.1} real time)",
            s.duration_s, s.control_steps, s.wall_time_s, s.realtime_factor
        );
        println!(
            "RMS error    {}; position norm {:.3e} m",
            fmt_axes(&s.axes, &s.rms_error),
            s.rms_error_norm_position
        );
        println!(
            "max error    {}; position norm {:.3e} m",
            fmt_axes(&s.axes, &s.max_error),
            s.max_error_norm_position
        );
        println!(
            "settling     {} (tolerance {} m); final position error {}",
            s.settling_time_s
                .map_or("never".into(), |t| format!("{t:.3} s")),
            s.settling_tolerance_m,
            s.final_error_norm_position
                .map_or("- (not reached)".into(), |v| format!("{v:.3e} m"))
        );
        if let (Some(e), Some(r)) = (&s.observer_rms_error, s.observer_relative_rms_error) {
            println!(
                "observer     RMS(Θ̂ − Θ) {} ({:.1} % of RMS Θ)",
                fmt_axes(&s.axes, e),
                100.0 * r
            );
        }
        if let Some(sig) = &s.max_abs_sigma {
            println!("max |σ|      {}", fmt_axes(&s.axes, sig));
        }
        println!(
            "control      max |u| {}; chatter {:.3e} N/s; max internal force {:.3e} N",
            fmt_axes(&s.axes, &s.max_abs_u),
            s.control_chatter,
            s.max_internal_force
        );
        println!(
            "constraints  max violation {:.3e} m",
            s.max_constraint_violation
        );
        for e in &s.events {
            println!("event        t = {:.3} s  {}: {}", e.t, e.kind, e.message);
        }
        println!("written      {}", out.display());
    }
    let signal = signal.load(Ordering::Relaxed) as i32;
    if !s.ok && signal != 0 && s.reason.as_deref() == Some("interrupted") {
        return Err(CliError::RunInterrupted {
            signal,
            t: s.duration_s,
            summary: out.join("summary.json").display().to_string(),
        });
    }
    if !s.ok {
        return Err(CliError::Stopped {
            t: s.duration_s,
            reason: s.reason.clone().unwrap_or_default(),
            summary: out.join("summary.json").display().to_string(),
        });
    }
    Ok(())
}
