//! coop-plot: figures of coop simulation runs, read back from their MCAP logs through coop-log's
//! reader, as PNG (bitmap backend; text drawn with the DejaVu Sans font embedded from `assets/`, so no
//! system font is needed) and SVG.
//!
//! [`plot_runs`] writes the equivalents of the paper's Figs. 3–11 (Van, Ge & Ceglarek, Section 6)
//! plus joint torques and internal forces; see [`FIGURES`] for the list and docs/cli.md (`coop plot`).

#![warn(missing_docs)]

mod data;
mod draw;
mod figure;
mod layout;
mod results;

use std::path::{Path, PathBuf};

use coop_log::ObjectSpace;
pub use data::{RunData, Series, CONTROLLER_SIGNALS_TOPIC};
use draw::render;
use figure::{
    Figure, Line, Look, Panel, Stroke, PALETTE, PAPER_MARKERS, PAPER_PALETTE, PAPER_STROKES,
};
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
    /// A zoom window that is empty or not finite.
    #[error("zoom window {t0}:{t1}: give finite times with t0 < t1 (s)")]
    BadZoom {
        /// Start (s).
        t0: f64,
        /// End (s).
        t1: f64,
    },
    /// A zoom window with no plotted sample of a run inside.
    #[error(
        "zoom window {t0}:{t1} s holds no sample of `{}` (its plotted samples run from {first} s to {last} s)",
        path.display()
    )]
    ZoomOutside {
        /// The MCAP file.
        path: PathBuf,
        /// Start (s).
        t0: f64,
        /// End (s).
        t1: f64,
        /// The run's first plotted sample time (s).
        first: f64,
        /// Its last (s).
        last: f64,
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
    (
        "<run>_controller_signals",
        "the controller's own signals (/controller/signals), one panel per name prefix",
        "—",
    ),
];

const WIDTH: u32 = 1200;
const PANEL_H: u32 = 300;
/// Points of a path in the plane kept (every k-th sample).
const PATH_POINTS: usize = 4500;
const REF_COLOR: RGBColor = RGBColor(0, 0, 0);

/// How the figures look.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Style {
    /// For a screen: 1200 px wide, 300 px per panel, a title, a legend in each panel, colours.
    #[default]
    Screen,
    /// For a journal's single column: 3.5 in wide at 300 dpi (1050 px); tick labels and legend
    /// 8 pt, axis labels 9 pt; no title (the caption's job); one legend strip above the panels;
    /// lines told apart by lightness, dashes and markers (greyscale print); |e| on a log axis
    /// for tracking-error panels whose values span more than two decades; a zoom panel beside
    /// each time panel.
    Paper,
}

impl std::str::FromStr for Style {
    type Err = String;
    fn from_str(s: &str) -> Result<Style, String> {
        match s {
            "screen" => Ok(Style::Screen),
            "paper" => Ok(Style::Paper),
            other => Err(format!("no style `{other}`: the styles are screen, paper")),
        }
    }
}

/// The zoom panel beside each time panel.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum Zoom {
    /// Paper style: the first second of the plotted samples, when they span more than 2 s;
    /// screen style: none.
    #[default]
    Auto,
    /// No zoom panel.
    Off,
    /// The samples with t0 ≤ t ≤ t1 (s).
    Window(f64, f64),
}

/// What every figure of one call shares: style, zoom, the figures chosen, the directory.
struct Ctx<'a> {
    style: Style,
    zoom: Option<(f64, f64)>,
    only: &'a [String],
    out: &'a Path,
}

impl Ctx<'_> {
    /// Renders `fig` as `stem` if the figure `name` is among those chosen.
    fn render(&self, name: &str, fig: &Figure, stem: &str) -> Result<Vec<PathBuf>, PlotError> {
        if keep(self.only, name) {
            render(fig, self.out, stem, self.style, self.zoom)
        } else {
            Ok(Vec::new())
        }
    }

    /// The look of run (or component) `i` of several.
    fn look(&self, i: usize) -> Look {
        match self.style {
            Style::Screen => Look {
                color: PALETTE[i % PALETTE.len()],
                stroke: Stroke::Solid,
                width: 2,
                marker: None,
            },
            Style::Paper => Look {
                color: PAPER_PALETTE[i % PAPER_PALETTE.len()],
                stroke: PAPER_STROKES[i % PAPER_STROKES.len()],
                width: 4,
                marker: Some(PAPER_MARKERS[i % PAPER_MARKERS.len()]),
            },
        }
    }

    /// The look of the one line of a per-component panel (`k`: the component).
    fn single(&self, k: usize) -> Look {
        match self.style {
            Style::Screen => self.look(k),
            Style::Paper => Look {
                marker: None,
                ..self.look(0)
            },
        }
    }

    /// References and true values: black, dashed.
    fn reference(&self) -> Look {
        Look {
            color: REF_COLOR,
            stroke: Stroke::Dashed,
            width: if self.style == Style::Paper { 3 } else { 2 },
            marker: None,
        }
    }
}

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

/// The finite samples of `s` (decimated when drawn, per time range).
fn points(s: &Series) -> Vec<(f64, f64)> {
    s.t.iter()
        .zip(&s.v)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect()
}

fn line(name: impl Into<String>, look: Look, s: &Series) -> Line {
    Line {
        name: name.into(),
        look,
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
        magnitude_label: None,
    }
}

/// A tracking-error panel of axis `name`: e on a linear axis, or |e| on a log one (paper style,
/// when its values span decades).
fn error_panel(name: &str, lines: Vec<Line>) -> Panel {
    let (a, u) = (axis_label(name), axis_unit(name));
    let mut p = time_panel(format!("e_{{{a}}} ({u})"), lines);
    p.magnitude_label = Some(format!("|e_{{{a}}}| ({u}, log)"));
    p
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
    "controller_signals",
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
    /// How the figures look.
    pub style: Style,
    /// The zoom panel beside each time panel.
    pub zoom: Zoom,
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
        runs.iter().find(|r| r.space == ObjectSpace::Planar),
        runs.iter().find(|r| r.space == ObjectSpace::Spatial),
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
    let ctx = Ctx {
        style: opts.style,
        zoom: zoom_window(&runs, opts.zoom, opts.style)?,
        only: &opts.only,
        out: out_dir.as_ref(),
    };
    draw_runs(&runs, &labels, &ctx, report)
}

/// First and last plotted tracking-error sample time of a run.
fn time_span(r: &RunData) -> Option<(f64, f64)> {
    let s = r.error.iter().find(|s| !s.t.is_empty())?;
    Some((s.t[0], s.t[s.t.len() - 1]))
}

/// The zoom's time range: checked against every run when given; for [`Zoom::Auto`] in the paper
/// style the first second of the plotted samples, when they span more than 2 s.
fn zoom_window(
    runs: &[RunData],
    zoom: Zoom,
    style: Style,
) -> Result<Option<(f64, f64)>, PlotError> {
    match zoom {
        Zoom::Off => Ok(None),
        Zoom::Auto if style == Style::Screen => Ok(None),
        Zoom::Auto => {
            let span = runs
                .iter()
                .filter_map(time_span)
                .fold(None, |a: Option<(f64, f64)>, b| {
                    Some(a.map_or(b, |a| (a.0.min(b.0), a.1.max(b.1))))
                });
            Ok(span.filter(|s| s.1 - s.0 > 2.0).map(|s| (s.0, s.0 + 1.0)))
        }
        Zoom::Window(t0, t1) => {
            if !(t0.is_finite() && t1.is_finite() && t0 < t1) {
                return Err(PlotError::BadZoom { t0, t1 });
            }
            for r in runs {
                let inside = r
                    .error
                    .iter()
                    .any(|s| s.t.iter().any(|t| (t0..=t1).contains(t)));
                if !inside {
                    let (first, last) = time_span(r).unwrap_or((f64::NAN, f64::NAN));
                    return Err(PlotError::ZoomOutside {
                        path: r.path.clone(),
                        t0,
                        t1,
                        first,
                        last,
                    });
                }
            }
            Ok(Some((t0, t1)))
        }
    }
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
    ctx: &Ctx,
    report: &mut dyn FnMut(&str),
) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(ctx.out).map_err(|source| PlotError::OutputDir {
        path: ctx.out.to_path_buf(),
        source,
    })?;
    let slugs = unique_slugs(labels);
    let mut files = Vec::new();

    report("drawing the figures of all runs");
    // Fig. 4: path in the plane, all runs.
    let mut lines = vec![Line {
        name: "reference".into(),
        look: ctx.reference(),
        points: xy(&runs[0].reference),
    }];
    for (i, r) in runs.iter().enumerate() {
        lines.push(Line {
            name: labels[i].clone(),
            look: ctx.look(i),
            points: xy(&r.pose),
        });
    }
    // A figure of one run names it (several runs are named by the legend).
    let of_run = match labels {
        [one] => format!(": {one}"),
        _ => String::new(),
    };
    let fig = Figure {
        title: format!("Object path in the x–y plane{of_run}"),
        panels: vec![Panel {
            x_label: "x (m)".into(),
            y_label: "y (m)".into(),
            lines,
            equal_aspect: true,
            robust: false,
            magnitude_label: None,
        }],
        width: 900,
        panel_height: 820,
    };
    files.extend(ctx.render("path", &fig, "path")?);
    // Fig. 4 over time: each pose coordinate (positions, and θ for planar objects).
    // Planar x, y, θ; spatial x, y, z (the quaternion is left to the error figures).
    let mut panels = Vec::new();
    for k in 0..3.min(runs[0].pose.len()) {
        let name = runs[0].pose[k].name.clone();
        let mut lines = vec![line("reference", ctx.reference(), &runs[0].reference[k])];
        lines.extend(run_lines(runs, labels, ctx, |r| &r.pose, k));
        panels.push(time_panel(
            format!("{} ({})", axis_label(&name), axis_unit(&name)),
            lines,
        ));
    }
    let fig = figure(format!("Object pose against the reference{of_run}"), panels);
    files.extend(ctx.render("pose", &fig, "pose")?);
    // Figs. 5–7 overlaid.
    let panels = (0..runs[0].error.len())
        .map(|k| {
            let lines = run_lines(runs, labels, ctx, |r| &r.error, k);
            error_panel(&runs[0].error[k].name, lines)
        })
        .collect();
    let fig = figure(
        if of_run.is_empty() {
            "Tracking error e = x0 − x0d, all runs".into()
        } else {
            format!("Tracking error e = x0 − x0d{of_run}")
        },
        panels,
    );
    files.extend(ctx.render("tracking_error", &fig, "tracking_error")?);
    for (i, r) in runs.iter().enumerate() {
        report(&format!("drawing the figures of {}", labels[i]));
        files.extend(run_figures(r, &labels[i], &slugs[i], ctx)?);
    }
    Ok(files)
}

/// One line per run of coordinate `k` of the series `of` picks (a run without it is left out).
fn run_lines(
    runs: &[RunData],
    labels: &[String],
    ctx: &Ctx,
    of: impl Fn(&RunData) -> &Vec<Series>,
    k: usize,
) -> Vec<Line> {
    runs.iter()
        .enumerate()
        .filter_map(|(i, r)| {
            of(r)
                .get(k)
                .map(|s| line(labels[i].clone(), ctx.look(i), s))
        })
        .collect()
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
    let step = pts.len().div_ceil(PATH_POINTS).max(1);
    pts.into_iter().step_by(step).collect()
}

/// One panel per component of `series`, one line each; `panel` makes a component's panel.
fn per_component(
    title: String,
    series: &[Series],
    ctx: &Ctx,
    panel: impl Fn(&str, Vec<Line>) -> Panel,
) -> Figure {
    let panels = series
        .iter()
        .enumerate()
        .map(|(k, s)| panel(&s.name, vec![line("", ctx.single(k), s)]))
        .collect();
    figure(title, panels)
}

/// The controller's signals grouped into panels: the names sharing the part before their last
/// `_` (`spring_x`, `spring_y` → `spring`) share a panel, in the order of their first name;
/// the others have one each. (group name, the signals' indices.)
fn signal_groups(signals: &[Series]) -> Vec<(String, Vec<usize>)> {
    let prefix = |n: &str| n.rsplit_once('_').map(|(p, _)| p.to_string());
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for (i, s) in signals.iter().enumerate() {
        let shared = prefix(&s.name).filter(|p| {
            signals
                .iter()
                .filter(|o| prefix(&o.name).as_deref() == Some(p))
                .count()
                > 1
        });
        match shared {
            Some(p) => match groups.iter_mut().find(|(g, _)| *g == p) {
                Some((_, members)) => members.push(i),
                None => groups.push((p, vec![i])),
            },
            None => groups.push((s.name.clone(), vec![i])),
        }
    }
    groups
}

/// The controller's own signals, one panel per [`signal_groups`] group (units are the
/// controller's: the log does not carry them).
fn signals_figure(title: String, signals: &[Series], ctx: &Ctx) -> Figure {
    let panels = signal_groups(signals)
        .into_iter()
        .map(|(group, members)| {
            let lines = members
                .iter()
                .enumerate()
                .map(|(k, &i)| line(signals[i].name.clone(), ctx.look(k), &signals[i]))
                .collect();
            robust_panel(group, lines)
        })
        .collect();
    figure(title, panels)
}

/// A figure of `panels` at the standard size.
fn figure(title: String, panels: Vec<Panel>) -> Figure {
    Figure {
        title,
        panels,
        width: WIDTH,
        panel_height: PANEL_H,
    }
}

/// A time panel that clips start-up peaks ([`Panel::robust`]).
fn robust_panel(y_label: String, lines: Vec<Line>) -> Panel {
    let mut p = time_panel(y_label, lines);
    p.robust = true;
    p
}

/// The unit of a panel, from its series.
type UnitOf<'a> = &'a dyn Fn(&[Series]) -> String;

/// One panel per arm, one line per joint or component.
fn arms_figure(
    title: String,
    what: &str,
    arms: &[(String, Vec<Series>)],
    unit: UnitOf,
    ctx: &Ctx,
) -> Figure {
    let panels = arms
        .iter()
        .map(|(arm, s)| {
            let lines = s
                .iter()
                .enumerate()
                .map(|(k, j)| line(j.name.clone(), ctx.look(k), j))
                .collect();
            robust_panel(format!("{what} {arm} ({})", unit(s)), lines)
        })
        .collect();
    figure(title, panels)
}

fn run_figures(r: &RunData, label: &str, slug: &str, ctx: &Ctx) -> Result<Vec<PathBuf>, PlotError> {
    let mut files = Vec::new();
    // Renders the figure `name` (if chosen) as `{slug}_{stem}`.
    let mut emit = |name: &str, stem: &str, fig: &Figure| -> Result<(), PlotError> {
        files.extend(ctx.render(name, fig, &format!("{slug}_{stem}"))?);
        Ok(())
    };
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
        ctx,
        error_panel,
    );
    emit("run_tracking_error", "tracking_error", &fig)?;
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
                    format!("Θ_{{{}}} ({unit})", axis_label(&e.name)),
                    vec![
                        line("true Θ = −Ω⁻¹F_d", ctx.reference(), t),
                        line("observer estimate", ctx.single(0), e),
                    ],
                )
            })
            .collect();
        let fig = figure(
            format!("Disturbance estimate against the true Θ: {label}{ctl}"),
            panels,
        );
        emit("disturbance", "disturbance", &fig)?;
    }
    // Fig. 8.
    if let Some(sigma) = &r.sigma {
        let fig = per_component(
            format!("Sliding variable σ: {label}{ctl}"),
            sigma,
            ctx,
            |n, lines| {
                time_panel(
                    format!("σ_{{{}}} ({}/s)", axis_label(n), axis_unit(n)),
                    lines,
                )
            },
        );
        emit("sigma", "sigma", &fig)?;
    }
    // Figs. 9–11.
    let fig = per_component(
        format!("Control wrench u on the object: {label}{ctl}"),
        &r.control,
        ctx,
        |n, lines| robust_panel(format!("u_{{{n}}} ({})", force_unit(n)), lines),
    );
    emit("control", "control", &fig)?;
    // Joint torques and internal forces: (figure, title, symbol, series per arm, unit).
    let joint_unit = |_: &[Series]| "N·m or N".to_string();
    let force_units = |s: &[Series]| {
        if s.iter().any(|c| c.name.starts_with('t')) {
            "N, N·m".to_string()
        } else {
            "N".to_string()
        }
    };
    let per_arm: [(&str, &str, &str, _, UnitOf); 2] = [
        (
            "joint_torques",
            "Joint torques τ",
            "τ",
            &r.joint_torques,
            &joint_unit,
        ),
        (
            "internal_forces",
            "Internal (squeeze) grasp forces",
            "f_{int}",
            &r.internal_forces,
            &force_units,
        ),
    ];
    for (name, title, symbol, arms, unit) in per_arm {
        if !arms.is_empty() {
            let fig = arms_figure(format!("{title}: {label}{ctl}"), symbol, arms, unit, ctx);
            emit(name, name, &fig)?;
        }
    }
    // The controller's own signals, whatever it names them.
    if !r.controller_signals.is_empty() {
        let fig = signals_figure(
            format!("Controller signals: {label}{ctl}"),
            &r.controller_signals,
            ctx,
        );
        emit("controller_signals", "controller_signals", &fig)?;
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
