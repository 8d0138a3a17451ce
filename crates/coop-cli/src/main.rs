//! `coop`: the command-line front end of the coop workspace.
//!
//! Subcommands live in [`commands`], one module each (`run` in [`cmd_run`]); they parse and format,
//! and the library computes.

mod cmd_run;
mod commands;
mod error;
#[cfg(test)]
mod fuzz_args;
mod kinds;
mod output;
mod vectors;

use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

use crate::error::CliError;

/// Cooperative control of several robot arms carrying one object.
#[derive(Debug, Parser)]
#[command(name = "coop", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a scenario: writes DIR/run.mcap and DIR/summary.json and prints a summary.
    #[command(
        after_help = "Example:\n  coop run examples/dual_two_link/ftismc_tuned.toml --out runs/dual_two_link/ftismc_tuned\n  coop run --from runs/dual_two_link/ftismc_tuned/run.mcap   # again, into .../ftismc_tuned/rerun"
    )]
    Run(cmd_run::RunArgs),
    /// Figures (PNG and SVG) of one or more runs, read back from their MCAP logs.
    Plot(commands::plot::PlotArgs),
    /// Sweeps and Monte Carlo: many runs of one scenario over keys, in parallel; results.csv.
    Sweep(commands::sweep::SweepArgs),
    /// Check a scenario without running it: files, chains, grasps, gains, reach, singularity, torques.
    Check(commands::check::CheckArgs),
    /// A URDF's link tree, a chain's joints (type, axis, limits), masses and total mass.
    Inspect(commands::inspect::InspectArgs),
    /// Joint-space dynamics (M, C, G, τ), tip pose and tip Jacobian of a URDF chain at one state.
    Dynamics(commands::dynamics::DynamicsArgs),
    /// A run log's signal channels as CSV files, one per channel.
    Export(commands::export::ExportArgs),
    /// Run-log tools: `coop log recover RUN.mcap` rebuilds a log cut short by a killed run.
    Log(commands::log::LogArgs),
    /// The scenario's controller as a ROS 2 node: JointState in, effort commands out (DDS, loopback).
    Ros(commands::ros::RosArgs),
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// Shell completion script for coop, on stdout.
    #[command(
        after_help = "Example (bash):\n  coop completions bash > ~/.local/share/bash-completion/completions/coop"
    )]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
    /// Median time per call of the rigid-body algorithms on a URDF chain.
    Dynamics(commands::bench_dynamics::BenchDynamicsArgs),
    /// µs per control step of generated rings of m arms, per arm, and the fitted exponent in m.
    Scaling(commands::bench_scaling::BenchScalingArgs),
    /// µs per call of the wrench distribution as a conic program (friction cones, torque bounds)
    /// beside the pseudo-inverse's, over the states of a ring of m arms.
    Distribution(commands::bench_distribution::BenchDistributionArgs),
}

/// Refuses an input file of the wrong kind (a run log given as a scenario, ...) before the command
/// reads it, with the command that takes it (`kinds`).
fn check_input_kinds(command: &Command) -> Result<(), kinds::WrongKind> {
    use kinds::Want;
    let (inputs, name): (Vec<(&std::path::PathBuf, Want)>, &str) = match command {
        Command::Run(a) => (
            a.scenario
                .iter()
                .map(|p| (p, Want::Scenario))
                .chain(a.from.iter().map(|p| (p, Want::RunLog)))
                .collect(),
            if a.from.is_some() {
                "run --from"
            } else {
                "run"
            },
        ),
        Command::Check(a) => (vec![(&a.scenario, Want::Scenario)], "check"),
        Command::Plot(a) => (
            a.runs
                .iter()
                .filter(|p| !p.extension().is_some_and(|e| e == "csv"))
                .map(|p| (p, Want::RunLog))
                .collect(),
            "plot",
        ),
        Command::Sweep(a) => (a.sweep.iter().map(|p| (p, Want::Sweep)).collect(), "sweep"),
        Command::Inspect(a) => (vec![(&a.urdf, Want::Urdf)], "inspect"),
        Command::Dynamics(a) => (
            a.chain
                .urdf()
                .into_iter()
                .map(|p| (p, Want::Urdf))
                .collect(),
            "dynamics",
        ),
        Command::Export(a) => (vec![(&a.log, Want::RunLog)], "export"),
        Command::Log(a) => match &a.what {
            commands::log::LogCommand::Recover { file, .. } => {
                (vec![(file, Want::RunLog)], "log recover")
            }
        },
        _ => (Vec::new(), ""),
    };
    kinds::expect_all(&inputs, name)
}

fn run(cli: Cli) -> Result<(), CliError> {
    check_input_kinds(&cli.command)?;
    match cli.command {
        Command::Run(args) => cmd_run::run(args)?,
        Command::Plot(args) => commands::plot::run(&args)?,
        Command::Sweep(args) => commands::sweep::run(&args)?,
        Command::Check(args) => commands::check::run(&args)?,
        Command::Inspect(args) => commands::inspect::run(&args)?,
        Command::Dynamics(args) => commands::dynamics::run(&args)?,
        Command::Export(args) => commands::export::run(&args)?,
        Command::Log(args) => commands::log::run(&args)?,
        Command::Ros(args) => commands::ros::run(&args)?,
        Command::Bench {
            what: BenchCommand::Dynamics(args),
        } => commands::bench_dynamics::run(&args)?,
        Command::Bench {
            what: BenchCommand::Scaling(args),
        } => commands::bench_scaling::run(&args)?,
        Command::Bench {
            what: BenchCommand::Distribution(args),
        } => commands::bench_distribution::run(&args)?,
        Command::Completions { shell } => {
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "coop", &mut script);
            output::print(&String::from_utf8_lossy(&script))?;
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // A closed stdout (`| head`) is not an error for the user.
        Err(CliError::BrokenPipe) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
