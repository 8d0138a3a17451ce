//! `coop export RUN.mcap --out DIR`: the run log's signal channels as CSV files, one per channel
//! (coop-log's `export_csv`), for users who plot elsewhere; lists the files on stdout.

use std::path::PathBuf;

use clap::Args;

use crate::output::print_paths;

/// Arguments of `coop export`.
#[derive(Debug, Args)]
#[command(after_help = "\
One CSV per signal channel, named after its topic (/arms/left/joint_state → arms_left_joint_state.csv):
the log time t in s, then one column per field in the channel's order (position.joint1, ...).

Example:
  coop export runs/dual_two_link/ctc/run.mcap --out runs/dual_two_link/ctc/csv")]
pub struct ExportArgs {
    /// A run log written by `coop run` (run.mcap).
    #[arg(value_name = "RUN.mcap")]
    pub log: PathBuf,
    /// Directory for the CSV files (created; files of the same names are replaced).
    // `--csv DIR`, the old spelling, is a hidden alias (kept for one release).
    #[arg(long = "out", alias = "csv", value_name = "DIR")]
    pub out: PathBuf,
}

/// Runs `coop export`.
pub fn run(args: &ExportArgs) -> Result<(), crate::error::CliError> {
    let log = coop_log::read(&args.log)?;
    let files = coop_log::export_csv(&log, &args.out)?;
    print_paths(&files)?;
    Ok(())
}
