//! `coop plot RUN.mcap [more.mcap …] --out DIR`: the figures of one or more runs (coop-plot).

use std::path::PathBuf;

use clap::Args;

use crate::error::CliError;
use crate::output::print_paths;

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
  <run>_controller_signals the controller's own signals (/controller/signals), when it logs any
<run> is the run's scenario name.

Example:
  coop plot runs/dual_two_link/ftismc_tuned/run.mcap runs/dual_two_link/ctc/run.mcap \\
            runs/dual_two_link/pd_g/run.mcap --out runs/dual_two_link/figures
  for a paper (single column, zoom on the first second):
  coop plot runs/dual_two_link/ftismc_tuned/run.mcap runs/dual_two_link/ctc/run.mcap \\
            --style paper --label 'FTISMC (tuned gains)' --label CTC --out figures

A sweep's results.csv (coop sweep; docs/sweeps.md) instead: <FIELD>_by_<KEY> (lines for a grid, box
plots for Monte Carlo samples):
  coop plot runs/sweeps/robustness/results.csv --x controller --y rms_error_norm_position --log-y \\
            --out runs/sweeps/robustness/figures")]
pub struct PlotArgs {
    /// Run logs written by `coop run` (run.mcap), one or more; or one results.csv of `coop sweep`.
    #[arg(value_name = "RUN.mcap|results.csv", required = true)]
    pub runs: Vec<PathBuf>,
    /// Directory for the figures (created).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Legend label of a run, once per run in the runs' order (default: the scenario name, with
    /// the controller and the log's directory where runs share it).
    #[arg(long = "label", value_name = "NAME")]
    pub labels: Vec<String>,
    /// Only the samples between T0 and T1 s (e.g. 0:1 for the transients of the first second).
    #[arg(long, value_name = "T0:T1", value_parser = parse_window)]
    pub window: Option<(f64, f64)>,
    /// Only these figures, comma-separated (path, pose, tracking_error, run_tracking_error,
    /// disturbance, sigma, control, joint_torques, internal_forces, controller_signals).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub only: Vec<String>,
    /// How the figures look: screen (1200 px wide, a legend in each panel) or paper (a journal's
    /// single column: 3.5 in at 300 dpi, 8/9-pt text, one legend strip above the panels, lines
    /// told apart in greyscale, |e| on a log axis where the error spans decades, a zoom panel).
    #[arg(long, value_name = "STYLE", default_value = "screen")]
    pub style: coop_plot::Style,
    /// A zoom panel of the samples between T0 and T1 s beside each time panel, or `off` (default:
    /// with --style paper the first second of the plotted samples, none on screen).
    #[arg(long, value_name = "T0:T1|off", value_parser = parse_zoom)]
    pub zoom: Option<coop_plot::Zoom>,
    /// With a sweep's results.csv (`coop sweep`; docs/sweeps.md): the column on the x axis.
    #[arg(long, value_name = "KEY")]
    pub x: Option<String>,
    /// With a results.csv: the metric on the y axis (e.g. rms_error_norm_position).
    #[arg(long, value_name = "FIELD")]
    pub y: Option<String>,
    /// With a results.csv: one colour per value of this column.
    #[arg(long, value_name = "KEY")]
    pub group: Option<String>,
    /// With a results.csv: logarithmic y axis.
    #[arg(long)]
    pub log_y: bool,
}

/// `coop plot DIR/results.csv --x KEY --y FIELD`: lines or box plots of a sweep (coop-plot results).
fn plot_sweep(args: &PlotArgs) -> Result<Vec<PathBuf>, CliError> {
    let (Some(x), Some(y), [csv]) = (&args.x, &args.y, args.runs.as_slice()) else {
        return Err(CliError::Usage(
            "a results.csv is plotted alone, with --x KEY and --y FIELD".into(),
        ));
    };
    if !args.labels.is_empty()
        || args.window.is_some()
        || !args.only.is_empty()
        || args.zoom.is_some()
        || args.style != coop_plot::Style::Screen
    {
        return Err(CliError::Usage(
            "--label, --window, --only, --style and --zoom are for run logs (a sweep's lines are \
             named by --group)"
                .into(),
        ));
    }
    let spec = coop_plot::ResultsPlot {
        x: x.clone(),
        y: y.clone(),
        group: args.group.clone(),
        log_y: args.log_y,
    };
    Ok(coop_plot::plot_results(csv, &spec, &args.out)?)
}

/// Runs `coop plot`: writes the figures and lists them on stdout.
pub fn run(args: &PlotArgs) -> Result<(), CliError> {
    let csv = args
        .runs
        .iter()
        .any(|p| p.extension().is_some_and(|e| e == "csv"));
    let files = if csv {
        plot_sweep(args)?
    } else if args.x.is_some() || args.y.is_some() || args.group.is_some() || args.log_y {
        return Err(CliError::Usage(
            "--x, --y, --group and --log-y are for a sweep's results.csv".into(),
        ));
    } else {
        let opts = coop_plot::PlotOptions {
            labels: args.labels.clone(),
            window: args.window,
            only: args.only.clone(),
            style: args.style,
            zoom: args.zoom.unwrap_or_default(),
        };
        // A spinner with what is being read or drawn (large logs take a while); indicatif draws
        // nothing when stderr is not a terminal.
        let bar = indicatif::ProgressBar::new_spinner();
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        let files = coop_plot::plot_runs_reporting(&args.runs, &opts, &args.out, &mut |m| {
            bar.set_message(m.to_string())
        });
        bar.finish_and_clear();
        files?
    };
    print_paths(&files)?;
    Ok(())
}

/// `T0:T1` in seconds, or `off`.
fn parse_zoom(text: &str) -> Result<coop_plot::Zoom, String> {
    if text == "off" {
        return Ok(coop_plot::Zoom::Off);
    }
    let (t0, t1) = parse_window(text).map_err(|e| format!("{e}, or off"))?;
    Ok(coop_plot::Zoom::Window(t0, t1))
}

/// `T0:T1` in seconds.
fn parse_window(text: &str) -> Result<(f64, f64), String> {
    let bad = || format!("`{text}`: give T0:T1 in seconds, e.g. 0:1.5");
    let (a, b) = text.split_once(':').ok_or_else(bad)?;
    let t0: f64 = a.trim().parse().map_err(|_| bad())?;
    let t1: f64 = b.trim().parse().map_err(|_| bad())?;
    Ok((t0, t1))
}
