//! `coop`: the command-line front end of the coop workspace.
//!
//! Subcommands live in [`commands`], one module each, so that `run`, `check`, `plot` and
//! `inspect` can be added beside `dynamics` and `bench` without touching the others.

mod commands;
mod error;
mod output;
mod vectors;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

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
    /// Joint-space dynamics (M, C, G, τ), tip pose and tip Jacobian of a URDF chain at one state.
    Dynamics(commands::dynamics::DynamicsArgs),
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
    /// Median time per call of the rigid-body algorithms on a URDF chain.
    Dynamics(commands::bench_dynamics::BenchDynamicsArgs),
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Dynamics(args) => commands::dynamics::run(&args),
        Command::Bench {
            what: BenchCommand::Dynamics(args),
        } => commands::bench_dynamics::run(&args),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::BrokenPipe) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
