//! coop-plot: figures of coop simulation runs, read back from their MCAP logs through coop-log's
//! reader, as PNG (bitmap backend; text drawn with the DejaVu Sans font embedded from `assets/`, so no
//! system font is needed) and SVG.
//!
//! [`plot_runs`] writes the equivalents of the paper's Figs. 3–11 (Van, Ge & Ceglarek, Section 6)
//! plus joint torques and internal forces; see [`FIGURES`] for the list and docs/cli.md (`coop plot`).

#![warn(missing_docs)]

mod data;
mod figure;
mod results;

use std::path::{Path, PathBuf};

pub use data::{RunData, Series};
use figure::{decimate, render, Figure, Line, Panel, Stroke, PALETTE};
use plotters::style::RGBColor;
pub use results::{plot_results, ResultsError, ResultsPlot};

/// Errors of [`plot_runs`].
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No run was given.
    #[error("no MCAP file given: pass at least one run.mcap")]
    NoRuns,
    /// The log could not be read.
    #[error("cannot read the run log `{}`: {source}", path.display())]
    Log {
        /// The MCAP file.
        path: PathBuf,
        /// coop-log's error.
        #[source]
        source: coop_log::LogError,
    },
    /// A channel every run log has is missing (not a coop run log?).
    #[error("`{}` has no channel {topic}: is it a log written by `coop run`?", path.display())]
    MissingChannel {
        /// The MCAP file.
        path: PathBuf,
        /// The topic.
        topic: String,
    },
    /// The log has no samples.
    #[error("`{}` holds no samples (the run stopped before its first log step?)", path.display())]
    Empty {
        /// The MCAP file.
        path: PathBuf,
    },
    /// `labels` was given with a count other than the runs'.
    #[error("{labels} label(s) for {runs} run(s): give one label per run, in the runs' order")]
    LabelCount {
        /// Labels given.
        labels: usize,
        /// Runs given.
        runs: usize,
    },
    /// A figure name [`PlotOptions::only`] does not know.
    #[error("no figure `{name}`: the figures are {known}")]
    UnknownFigure {
        /// The name given.
        name: String,
        /// The names there are.
        known: String,
    },
    /// A time window that is empty or not finite.
    #[error("time window {t0}:{t1}: give finite times with t0 < t1 (s)")]
    BadWindow {
        /// Start (s).
        t0: f64,
        /// End (s).
        t1: f64,
    },
    /// A run with no sample inside the time window.
    #[error("`{}` has no sample between {t0} s and {t1} s", path.display())]
    EmptyWindow {
        /// The MCAP file.
        path: PathBuf,
        /// Start (s).
        t0: f64,
        /// End (s).
        t1: f64,
    },
    /// Planar and spatial runs in one call: their axes differ (x, y, θ against x, y, z, rx, ry, rz).
    #[error(
        "`{}` is a planar run and `{}` a spatial one: plot planar and spatial runs in separate calls",
        planar.display(),
        spatial.display()
    )]
    MixedObjectSpaces {
        /// A planar run's log.
        planar: PathBuf,
        /// A spatial run's log.
        spatial: PathBuf,
    },
    /// The output directory could not be created.
    #[error("cannot create the output directory `{}`: {source}", path.display())]
    OutputDir {
        /// The directory.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The embedded font could not be registered.
    #[error("internal: the embedded font assets/DejaVuSans.ttf could not be loaded")]
    Font,
    /// Drawing or writing a figure failed.
    #[error("cannot draw `{}`: {message}", file.display())]
    Draw {
        /// The figure file.
        file: PathBuf,
        /// The backend's message.
        message: String,
    },
}

/// The figures [`plot_runs`] writes (file stem, what, paper figure), each as `.png` and `.svg`.
/// `<run>` is the run's legend label ([`legend_labels`]), file-safe and unique.
pub const FIGURES: &[(&str, &str, &str)] = &[
    (
        "path",
        "object path in the x–y plane against the reference, all runs",
        "Fig. 4",
    ),
    (
        "pose",
        "object pose per axis over time against the reference, all runs",
        "Fig. 4",
    ),
    (
        "tracking_error",
        "tracking error per axis, all runs overlaid",
        "Figs. 5–7",
    ),
    (
        "<run>_tracking_error",
        "tracking error per axis of one run",
        "Figs. 5–7",
    ),
    (
        "<run>_disturbance",
        "observer estimate Θ̂ against the true Θ = −Ω⁻¹F_d (runs with an observer)",
        "Fig. 3",
    ),
    (
        "<run>_sigma",
        "sliding variable σ per axis (FTISMC runs)",
        "Fig. 8",
    ),
    (
        "<run>_control",
        "object-space control wrench u per component",
        "Figs. 9–11",
    ),
    (
        "<run>_joint_torques",
        "applied joint torques, one panel per arm",
        "—",
    ),
    (
        "<run>_internal_forces",
        "internal (squeeze) grasp forces, one panel per arm",
        "—",
    ),
];

const WIDTH: u32 = 1200;
const PANEL_H: u32 = 300;
/// Min/max buckets per series (at most about twice as many points are drawn).
const BUCKETS: usize = 1500;
const REF_COLOR: RGBColor = RGBColor(0, 0, 0);

fn axis_label(name: &str) -> &str {
    match name {
        "theta" => "θ",
        other => other,
    }
}

/// Unit of an object-space axis: `m` for linear axes, `rad` for angular ones.
fn axis_unit(name: &str) -> &'static str {
    match name {
        "theta" | "rx" | "ry" | "rz" => "rad",
        _ => "m",
    }
}

fn is_angular(name: &str) -> bool {
    axis_unit(name) == "rad"
}

/// Unit of a wrench / grasp-force component.
fn force_unit(name: &str) -> &'static str {
    if name.starts_with('t') {
        "N·m"
    } else {
        "N"
    }
}

fn points(s: &Series) -> Vec<(f64, f64)> {
    decimate(&s.t, &s.v, BUCKETS)
}

fn line(name: impl Into<String>, color: RGBColor, stroke: Stroke, s: &Series) -> Line {
    Line {
        name: name.into(),
        color,
        stroke,
        width: 2,
        points: points(s),
    }
}

fn time_panel(y_label: String, lines: Vec<Line>) -> Panel {
    Panel {
        x_label: "time t (s)".into(),
        y_label,
        lines,
        equal_aspect: false,
        robust: false,
    }
}

/// File-safe, unique labels.
fn unique_slugs(labels: &[String]) -> Vec<String> {
    let slug = |s: &str| -> String {
        // Other characters become '_', a run of them one '_' ("cli / ctc" → "cli_ctc").
        let mut v = String::with_capacity(s.len());
        for c in s.chars() {
            let c = if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            };
            if !(c == '_' && v.ends_with('_')) {
                v.push(c);
            }
        }
        let v = v.trim_end_matches('_').to_string();
        if v.is_empty() {
            "run".into()
        } else {
            v
        }
    };
    let mut out: Vec<String> = Vec::with_capacity(labels.len());
    for l in labels {
        let base = slug(l);
        let mut s = base.clone();
        let mut k = 2;
        while out.contains(&s) {
            s = format!("{base}_{k}");
            k += 1;
        }
        out.push(s);
    }
    out
}

/// Reads every run log in `mcaps` (written by `coop run` / coop-sim) and writes the figures listed
/// in [`FIGURES`] into `out_dir` (created), each as PNG and SVG. Returns the files written, in order.
///
/// Runs are labelled as [`legend_labels`] says. Planar and spatial runs are refused together.
pub fn plot_runs<P: AsRef<Path>>(
    mcaps: &[P],
    out_dir: impl AsRef<Path>,
) -> Result<Vec<PathBuf>, PlotError> {
    plot_runs_with(mcaps, &PlotOptions::default(), out_dir)
}

/// The figure names [`PlotOptions::only`] takes: [`FIGURES`]' stems, `run_` for `<run>_`.
pub const FIGURE_NAMES: &[&str] = &[
    "path",
    "pose",
    "tracking_error",
    "run_tracking_error",
    "disturbance",
    "sigma",
    "control",
    "joint_torques",
    "internal_forces",
];

/// Options of [`plot_runs_with`]; the default draws every figure of every sample.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlotOptions {
    /// Legend labels, one per run in order (empty: [`legend_labels`]).
    pub labels: Vec<String>,
    /// Only the samples with t0 ≤ t ≤ t1 (s).
    pub window: Option<(f64, f64)>,
    /// Only these figures (names from [`FIGURE_NAMES`]; empty: all).
    pub only: Vec<String>,
}

/// [`plot_runs`] with options: legend labels, a time window, a choice of figures.
pub fn plot_runs_with<P: AsRef<Path>>(
    mcaps: &[P],
    opts: &PlotOptions,
    out_dir: impl AsRef<Path>,
) -> Result<Vec<PathBuf>, PlotError> {
    plot_runs_reporting(mcaps, opts, out_dir, &mut |_| {})
}

/// [`plot_runs_with`] that says what it does as it goes: `report` gets "reading FILE" before each
/// log is read and "drawing the figures of RUN" before each run's figures (a progress display for
/// large logs).
pub fn plot_runs_reporting<P: AsRef<Path>>(
    mcaps: &[P],
    opts: &PlotOptions,
    out_dir: impl AsRef<Path>,
    report: &mut dyn FnMut(&str),
) -> Result<Vec<PathBuf>, PlotError> {
    if mcaps.is_empty() {
        return Err(PlotError::NoRuns);
    }
    let labels = &opts.labels;
    if !labels.is_empty() && labels.len() != mcaps.len() {
        return Err(PlotError::LabelCount {
            labels: labels.len(),
            runs: mcaps.len(),
        });
    }
    if let Some(bad) = opts
        .only
        .iter()
        .find(|n| !FIGURE_NAMES.contains(&n.as_str()))
    {
        return Err(PlotError::UnknownFigure {
            name: bad.clone(),
            known: FIGURE_NAMES.join(", "),
        });
    }
    if let Some((t0, t1)) = opts.window {
        if !(t0.is_finite() && t1.is_finite() && t0 < t1) {
            return Err(PlotError::BadWindow { t0, t1 });
        }
    }
    let mut runs = mcaps
        .iter()
        .map(|p| {
            report(&format!("reading {}", p.as_ref().display()));
            RunData::load(p.as_ref())
        })
        .collect::<Result<Vec<_>, _>>()?;
    if let (Some(p), Some(s)) = (
        runs.iter().find(|r| !r.spatial),
        runs.iter().find(|r| r.spatial),
    ) {
        return Err(PlotError::MixedObjectSpaces {
            planar: p.path.clone(),
            spatial: s.path.clone(),
        });
    }
    if let Some((t0, t1)) = opts.window {
        for r in &mut runs {
            r.window(t0, t1);
            if r.error.iter().all(|s| s.t.is_empty()) {
                return Err(PlotError::EmptyWindow {
                    path: r.path.clone(),
                    t0,
                    t1,
                });
            }
        }
    }
    let labels = if labels.is_empty() {
        legend_labels(&runs)
    } else {
        labels.to_vec()
    };
    draw_runs(&runs, &labels, &opts.only, out_dir.as_ref(), report)
}

/// True when `name` is among the chosen figures (all when none are chosen).
fn keep(only: &[String], name: &str) -> bool {
    only.is_empty() || only.iter().any(|n| n == name)
}

/// Legend labels of runs plotted together: each run's scenario name; where runs share it,
/// "scenario / controller" (when the controller name says more than the scenario's); where that
/// is shared too, the log's directory name in brackets, or its file name when the directories
/// are the same ("scenario / controller (dir)").
pub fn legend_labels(runs: &[RunData]) -> Vec<String> {
    let shared =
        |labels: &[String], i: usize| labels.iter().filter(|x| **x == labels[i]).count() > 1;
    let names: Vec<String> = runs.iter().map(|r| r.label.clone()).collect();
    let labels: Vec<String> = (0..runs.len())
        .map(|i| {
            let c = &runs[i].controller;
            if shared(&names, i) && !c.is_empty() && *c != names[i] {
                format!("{} / {c}", names[i])
            } else {
                names[i].clone()
            }
        })
        .collect();
    let dir = |r: &RunData| {
        r.path
            .parent()
            .and_then(Path::file_name)
            .map(|d| d.to_owned())
    };
    let stem = |r: &RunData| r.path.file_stem().map(|d| d.to_owned());
    (0..runs.len())
        .map(|i| {
            if !shared(&labels, i) {
                return labels[i].clone();
            }
            // The path part that tells this run from the others with its label.
            let group: Vec<&RunData> = (0..runs.len())
                .filter(|&j| labels[j] == labels[i])
                .map(|j| &runs[j])
                .collect();
            let dirs_differ = group.iter().any(|r| dir(r) != dir(&runs[i]));
            let part = if dirs_differ {
                dir(&runs[i])
            } else {
                stem(&runs[i])
            };
            match part {
                Some(p) => format!("{} ({})", labels[i], p.to_string_lossy()),
                None => labels[i].clone(),
            }
        })
        .collect()
}

/// The figures of [`plot_runs_with`] for loaded runs.
fn draw_runs(
    runs: &[RunData],
    labels: &[String],
    only: &[String],
    out_dir: &Path,
    report: &mut dyn FnMut(&str),
) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(out_dir).map_err(|source| PlotError::OutputDir {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let slugs = unique_slugs(labels);
    let mut files = Vec::new();
    let color = |i: usize| PALETTE[i % PALETTE.len()];

    report("drawing the figures of all runs");
    // Fig. 4: path in the plane, all runs.
    {
        let mut lines = vec![Line {
            name: "reference".into(),
            color: REF_COLOR,
            stroke: Stroke::Dashed,
            width: 2,
            points: xy(&runs[0].reference),
        }];
        for (i, r) in runs.iter().enumerate() {
            lines.push(Line {
                name: labels[i].clone(),
                color: color(i),
                stroke: Stroke::Solid,
                width: 2,
                points: xy(&r.pose),
            });
        }
        let fig = Figure {
            title: "Object path in the x–y plane".into(),
            panels: vec![Panel {
                x_label: "x (m)".into(),
                y_label: "y (m)".into(),
                lines,
                equal_aspect: true,
                robust: false,
            }],
            width: 900,
            panel_height: 820,
        };
        if keep(only, "path") {
            files.extend(render(&fig, out_dir, "path")?);
        }
    }
    // Fig. 4 over time: each pose coordinate (positions, and θ for planar objects).
    {
        // Planar x, y, θ; spatial x, y, z (the quaternion is left to the error figures).
        let mut panels = Vec::new();
        for k in 0..3.min(runs[0].pose.len()) {
            let name = runs[0].pose[k].name.clone();
            let mut lines = vec![line(
                "reference",
                REF_COLOR,
                Stroke::Dashed,
                &runs[0].reference[k],
            )];
            for (i, r) in runs.iter().enumerate() {
                if let Some(s) = r.pose.get(k) {
                    lines.push(line(labels[i].clone(), color(i), Stroke::Solid, s));
                }
            }
            panels.push(time_panel(
                format!("{} ({})", axis_label(&name), axis_unit(&name)),
                lines,
            ));
        }
        let fig = Figure {
            title: "Object pose against the reference".into(),
            panels,
            width: WIDTH,
            panel_height: PANEL_H,
        };
        if keep(only, "pose") {
            files.extend(render(&fig, out_dir, "pose")?);
        }
    }
    // Figs. 5–7 overlaid.
    {
        let d = runs[0].error.len();
        let mut panels = Vec::new();
        for k in 0..d {
            let name = runs[0].error[k].name.clone();
            let lines = runs
                .iter()
                .enumerate()
                .filter_map(|(i, r)| {
                    r.error
                        .get(k)
                        .map(|s| line(labels[i].clone(), color(i), Stroke::Solid, s))
                })
                .collect();
            panels.push(time_panel(
                format!("e_{} ({})", axis_label(&name), axis_unit(&name)),
                lines,
            ));
        }
        let fig = Figure {
            title: "Tracking error e = x0 − x0d, all runs".into(),
            panels,
            width: WIDTH,
            panel_height: PANEL_H,
        };
        if keep(only, "tracking_error") {
            files.extend(render(&fig, out_dir, "tracking_error")?);
        }
    }
    for (i, r) in runs.iter().enumerate() {
        report(&format!("drawing the figures of {}", labels[i]));
        files.extend(run_figures(r, &labels[i], &slugs[i], out_dir, only)?);
    }
    Ok(files)
}

/// (x, y) points of a pose (fields 0 and 1), decimated.
fn xy(pose: &[Series]) -> Vec<(f64, f64)> {
    let (Some(x), Some(y)) = (pose.first(), pose.get(1)) else {
        return Vec::new();
    };
    let pts: Vec<(f64, f64)> =
        x.v.iter()
            .zip(&y.v)
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|(a, b)| (*a, *b))
            .collect();
    let step = pts.len().div_ceil(3 * BUCKETS).max(1);
    pts.into_iter().step_by(step).collect()
}

fn per_component(
    title: String,
    series: &[Series],
    y_label: impl Fn(&str) -> String,
    robust: bool,
) -> Figure {
    let panels = series
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let mut p = time_panel(
                y_label(&s.name),
                vec![line("", PALETTE[k % PALETTE.len()], Stroke::Solid, s)],
            );
            p.robust = robust;
            p
        })
        .collect();
    Figure {
        title,
        panels,
        width: WIDTH,
        panel_height: PANEL_H,
    }
}

fn run_figures(
    r: &RunData,
    label: &str,
    slug: &str,
    out: &Path,
    only: &[String],
) -> Result<Vec<PathBuf>, PlotError> {
    let mut files = Vec::new();
    let ctl = if r.controller.is_empty()
        || label == r.controller
        || label.contains(&format!(" / {}", r.controller))
    {
        String::new()
    } else {
        format!(" ({})", r.controller)
    };
    // Figs. 5–7.
    let fig = per_component(
        format!("Tracking error e = x0 − x0d: {label}{ctl}"),
        &r.error,
        |n| format!("e_{} ({})", axis_label(n), axis_unit(n)),
        false,
    );
    if keep(only, "run_tracking_error") {
        files.extend(render(&fig, out, &format!("{slug}_tracking_error"))?);
    }
    // Fig. 3.
    if let Some((est, truth)) = &r.disturbance {
        let panels = est
            .iter()
            .zip(truth)
            .map(|(e, t)| {
                let unit = if is_angular(&e.name) {
                    "rad/s²"
                } else {
                    "m/s²"
                };
                time_panel(
                    format!("Θ_{} ({unit})", axis_label(&e.name)),
                    vec![
                        line("true Θ = −Ω⁻¹F_d", REF_COLOR, Stroke::Dashed, t),
                        line("observer estimate", PALETTE[0], Stroke::Solid, e),
                    ],
                )
            })
            .collect();
        let fig = Figure {
            title: format!("Disturbance estimate against the true Θ: {label}{ctl}"),
            panels,
            width: WIDTH,
            panel_height: PANEL_H,
        };
        if keep(only, "disturbance") {
            files.extend(render(&fig, out, &format!("{slug}_disturbance"))?);
        }
    }
    // Fig. 8.
    if let Some(sigma) = &r.sigma {
        let fig = per_component(
            format!("Sliding variable σ: {label}{ctl}"),
            sigma,
            |n| format!("σ_{} ({}/s)", axis_label(n), axis_unit(n)),
            false,
        );
        if keep(only, "sigma") {
            files.extend(render(&fig, out, &format!("{slug}_sigma"))?);
        }
    }
    // Figs. 9–11.
    let fig = per_component(
        format!("Control wrench u on the object: {label}{ctl}"),
        &r.control,
        |n| format!("u_{n} ({})", force_unit(n)),
        true,
    );
    if keep(only, "control") {
        files.extend(render(&fig, out, &format!("{slug}_control"))?);
    }
    // Joint torques and internal forces.
    let arms_fig = |title: String,
                    what: &str,
                    arms: &[(String, Vec<Series>)],
                    unit: &dyn Fn(&[Series]) -> String| {
        let panels = arms
            .iter()
            .map(|(arm, s)| {
                let lines = s
                    .iter()
                    .enumerate()
                    .map(|(k, j)| {
                        line(j.name.clone(), PALETTE[k % PALETTE.len()], Stroke::Solid, j)
                    })
                    .collect();
                let mut p = time_panel(format!("{what} {arm} ({})", unit(s)), lines);
                p.robust = true;
                p
            })
            .collect();
        Figure {
            title,
            panels,
            width: WIDTH,
            panel_height: PANEL_H,
        }
    };
    if !r.joint_torques.is_empty() {
        let fig = arms_fig(
            format!("Joint torques τ: {label}{ctl}"),
            "τ",
            &r.joint_torques,
            &|_| "N·m or N".to_string(),
        );
        if keep(only, "joint_torques") {
            files.extend(render(&fig, out, &format!("{slug}_joint_torques"))?);
        }
    }
    if !r.internal_forces.is_empty() {
        let fig = arms_fig(
            format!("Internal (squeeze) grasp forces: {label}{ctl}"),
            "f_int",
            &r.internal_forces,
            &|s| {
                if s.iter().any(|c| c.name.starts_with('t')) {
                    "N, N·m".to_string()
                } else {
                    "N".to_string()
                }
            },
        );
        if keep(only, "internal_forces") {
            files.extend(render(&fig, out, &format!("{slug}_internal_forces"))?);
        }
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_unique_and_file_safe() {
        let l = vec![
            "ftismc paper".to_string(),
            "ftismc_paper".into(),
            "a/b".into(),
            "".into(),
        ];
        assert_eq!(
            unique_slugs(&l),
            vec!["ftismc_paper", "ftismc_paper_2", "a_b", "run"]
        );
    }

    #[test]
    fn units() {
        assert_eq!(axis_unit("theta"), "rad");
        assert_eq!(axis_unit("y"), "m");
        assert_eq!(force_unit("tz"), "N·m");
        assert_eq!(force_unit("fx"), "N");
    }
}
