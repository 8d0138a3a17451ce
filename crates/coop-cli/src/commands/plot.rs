//! `coop plot RUN.mcap [more.mcap …] --out DIR`: the figures of one or more runs (coop-plot).

use std::path::PathBuf;

use clap::Args;

use crate::error::CliError;
use crate::output::print;

/// What can go wrong in `coop plot`.
#[derive(Debug, thiserror::Error)]
pub enum PlotCommandError {
    /// Reading a log or drawing a figure failed.
    #[error(transparent)]
    Plot(#[from] coop_plot::PlotError),
    /// Writing the list of files failed.
    #[error(transparent)]
    Cli(#[from] CliError),
}

/// Arguments of `coop plot`.
#[derive(Debug, Args)]
#[command(after_help = "\
Figures (each as PNG and SVG; paper figure numbers of Van, Ge & Ceglarek, Section 6):
  path, pose              object path against the reference, all runs (Fig. 4)
  tracking_error          tracking errors of all runs overlaid (Figs. 5-7)
  <run>_tracking_error    tracking error per axis of one run (Figs. 5-7)
  <run>_disturbance       observer estimate against the true disturbance (Fig. 3)
  <run>_sigma             sliding variable (FTISMC runs; Fig. 8)
  <run>_control           control wrench u (Figs. 9-11)
  <run>_joint_torques     joint torques per arm
  <run>_internal_forces   internal (squeeze) grasp forces per arm
<run> is the run's scenario name.

Example:
  coop plot runs/dual_two_link/ftismc_tuned/run.mcap runs/dual_two_link/ctc/run.mcap \\
            runs/dual_two_link/pd_g/run.mcap --out runs/dual_two_link/figures")]
pub struct PlotArgs {
    /// Run logs written by `coop run` (run.mcap), one or more.
    #[arg(value_name = "RUN.mcap", required = true)]
    pub runs: Vec<PathBuf>,
    /// Directory for the figures (created).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// Runs `coop plot`: writes the figures and lists them on stdout.
pub fn run(args: &PlotArgs) -> Result<(), PlotCommandError> {
    let files = coop_plot::plot_runs(&args.runs, &args.out)?;
    let mut text = String::new();
    for f in &files {
        text.push_str(&f.display().to_string());
        text.push('\n');
    }
    print(&text)?;
    Ok(())
}
