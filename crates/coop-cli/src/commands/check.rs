//! `coop check SCENARIO.toml`: everything a run needs, checked without running it.
//!
//! The checks are coop-sim's [`coop_runs::feasibility::check`] (files, chains, grasps, gains, the
//! start pose, a sweep of the reference for reach, singularity, torque headroom and the friction
//! margin of contact grasps); this command prints its findings for a person, or the whole report
//! as JSON with `--json`.
//!
//! Problems (exit status 1) are what would make a run fail or be meaningless: a load error, an
//! unreachable grasp, a start outside the URDF joint position limits, a singular configuration, a
//! torque above its limit. Joint position limits along the path and a squeeze below the one the
//! reference needs are warnings.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;
use coop_runs::feasibility::{self, Feasibility, Level};
use coop_sim::SimError;

use crate::error::CliError;
use crate::output::print;

/// Arguments of `coop check`.
#[derive(Debug, Args)]
#[command(after_help = "\
Checks files, links, chains, grasp names and gains, then sweeps the reference trajectory and reports
reachability (inverse kinematics per arm and sample), the smallest singular value of each arm's task
Jacobian along the path, torque-limit headroom under the nominal model and, for contact grasps, the
friction margin along the path and the squeeze it needs (a warning when `simulation.squeeze` is
less). Exits with status 1 and names the problem when something would make the run fail.

Example:
  coop check examples/dual_two_link/ftismc_tuned.toml
  coop check my_scenario.toml --samples 1000
  coop check my_scenario.toml --json")]
pub struct CheckArgs {
    /// Scenario file (TOML; see docs/scenario.md).
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// Samples of the reference over the run's duration (2 to 1000000).
    #[arg(long, default_value_t = 200)]
    pub samples: usize,
    /// Check with this controller entry selected (as `coop run --controller`).
    #[arg(long)]
    pub controller: Option<String>,
    /// Override a scenario key by its dotted path (repeatable; as `coop run --set`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Check a run beyond the plant-step limit (`simulation.max_plant_steps`) as `coop run
    /// --allow-long` would run it.
    #[arg(long)]
    pub allow_long: bool,
    /// Print the whole report as JSON (findings, and per arm the start joints, reach, σ_min and
    /// per-joint torque headroom; per contact grasp the friction margins and the squeeze needed)
    /// instead of the text.
    #[arg(long)]
    pub json: bool,
}

/// The report for a person: one line per finding, then the verdict.
fn text(f: &Feasibility) -> String {
    let mut out = String::new();
    for x in &f.findings {
        let tag = match x.level {
            Level::Ok => "ok   ",
            Level::Info => "     ",
            Level::Warn => "warn ",
            Level::Fail => "FAIL ",
        };
        let _ = writeln!(out, "{tag} {}", x.message);
    }
    if f.ok() {
        let _ = writeln!(out, "\n{}: no problems ({} warning(s))", f.file, f.warnings);
    } else {
        let _ = writeln!(
            out,
            "\n{}: {} problem(s), {} warning(s)",
            f.file, f.problems, f.warnings
        );
    }
    out
}

/// Runs `coop check`.
pub fn run(args: &CheckArgs) -> Result<(), CliError> {
    feasibility::check_samples(args.samples).map_err(|message| CliError::BadOption {
        arg: "--samples",
        message,
    })?;
    let s = crate::cmd_run::load_scenario(
        &args.scenario,
        args.controller.as_deref(),
        &args.set,
        args.allow_long,
    )
    .map_err(SimError::from)?;
    let f = feasibility::check(&s, args.samples)?;
    if args.json {
        let json = serde_json::to_string_pretty(&f)
            .map_err(|e| CliError::Output(std::io::Error::other(e)))?;
        print(&(json + "\n"))?;
    } else {
        print(&text(&f))?;
    }
    match f.first_problem() {
        None => Ok(()),
        Some(first) => Err(CliError::Problems {
            file: f.file.clone(),
            count: f.problems,
            first: first.to_string(),
        }),
    }
}
