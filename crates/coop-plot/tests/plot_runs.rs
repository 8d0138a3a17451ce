//! plot_runs on logs written with coop-log's RunLog (no simulator needed): the right files, sizes,
//! labels, and errors that name the file.
use std::path::{Path, PathBuf};

use coop_log::{ArmSpec, ObjectSpace, RunLayout, RunLog};

/// A test's scratch folder under `CARGO_TARGET_TMPDIR`, removed when the test ends (passed or
/// not), so that the tests leave no figures behind in target/tmp.
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tmp(name: &str) -> Scratch {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("coop-plot-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

/// A planar two-arm run of `n` samples at 100 Hz; `observer` adds Θ̂/Θ and σ.
fn write_log(path: &Path, scenario: &str, observer: bool, n: usize) {
    write_log_full(path, scenario, scenario, observer, n)
}

/// [`write_log`] without an observer, with a controller name of its own.
fn write_log_as(path: &Path, scenario: &str, controller: &str, n: usize) {
    write_log_full(path, scenario, controller, false, n)
}

fn write_log_full(path: &Path, scenario: &str, controller: &str, observer: bool, n: usize) {
    let arm =
        |name: &str| ArmSpec::serial(name, &["j1", "j2"], &["base", "l1", "l2"], &["fx", "fy"]);
    let layout = RunLayout {
        space: ObjectSpace::Planar,
        arms: vec![arm("left"), arm("right")],
        observer,
        object_size: [0.1, 0.1, 0.1],
        contacts: Vec::new(),
    };
    let mut log = RunLog::create(path, &layout).unwrap();
    for k in 0..n {
        let t = k as f64 * 0.01;
        let tn = (t * 1e9).round() as u64;
        let refp = [0.2 * (0.1 * t).cos(), 0.2 * (0.1 * t).sin(), 0.0];
        let e = [0.02 * (-t).exp(), -0.02 * (-t).exp(), 0.0];
        let pose = [refp[0] + e[0], refp[1] + e[1], 0.0];
        log.object_pose(tn, &pose).unwrap();
        log.object_velocity(tn, &[0.0; 3]).unwrap();
        log.reference(tn, &refp, &[0.0; 3], &[0.0; 3]).unwrap();
        log.tracking_error(tn, &e, &[0.0; 3]).unwrap();
        // A start-up spike, then a few newtons.
        let u = if k == 0 {
            [3000.0, -2000.0, 50.0]
        } else {
            [t.sin(), 2.0 + t.cos(), 0.1]
        };
        log.control(tn, &u, &u, &[0.0; 3], &[0.0; 3]).unwrap();
        log.sigma(tn, &[1e-4 * t.sin(); 3]).unwrap();
        if observer {
            let th = [0.1 * t.sin(), 0.1 * t.cos(), 0.0];
            log.observer(tn, &[th[0] + 0.01, th[1], th[2]], &th)
                .unwrap();
        }
        for a in 0..2 {
            log.joint_state(tn, a, &[0.1, 0.2], &[0.0, 0.0], &[5.0 + t, -1.0])
                .unwrap();
        }
        log.grasp_forces(tn, &[1.0, 2.0, -1.0, 2.0]).unwrap();
        log.internal_forces(tn, &[1.0, 0.0, -1.0, 0.0]).unwrap();
    }
    log.summary(&serde_json::json!({
        "scenario": scenario,
        "controller": controller,
        "max_abs_sigma": if observer { serde_json::json!([1e-4, 1e-4, 1e-4]) } else { serde_json::Value::Null },
    }))
    .unwrap();
    log.finish().unwrap();
}

fn png_size(p: &Path) -> (u32, u32) {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", p.display());
    (
        u32::from_be_bytes(b[16..20].try_into().unwrap()),
        u32::from_be_bytes(b[20..24].try_into().unwrap()),
    )
}

#[test]
fn figures_for_two_runs() {
    let d = tmp("two");
    let a = d.join("a.mcap");
    let b = d.join("b.mcap");
    write_log(&a, "ftismc", true, 600);
    write_log(&b, "ctc", false, 600);
    let out = d.join("figs");
    let files = coop_plot::plot_runs(&[&a, &b], &out).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for stem in [
        "path",
        "pose",
        "tracking_error",
        "ftismc_tracking_error",
        "ftismc_disturbance",
        "ftismc_sigma",
        "ftismc_control",
        "ftismc_joint_torques",
        "ftismc_internal_forces",
        "ctc_tracking_error",
        "ctc_control",
        "ctc_joint_torques",
        "ctc_internal_forces",
    ] {
        for ext in ["png", "svg"] {
            let n = format!("{stem}.{ext}");
            assert!(names.contains(&n), "{n} missing from {names:?}");
            assert!(out.join(&n).exists());
        }
    }
    assert!(!names
        .iter()
        .any(|n| n.starts_with("ctc_sigma") || n.starts_with("ctc_disturbance")));
    assert_eq!(files.len(), 26);
    // Three panels (x, y, θ) of 300 px under a 48 px title, 1200 px wide.
    assert_eq!(
        png_size(&out.join("ftismc_tracking_error.png")),
        (1200, 948)
    );
    let svg = std::fs::read_to_string(out.join("ftismc_control.svg")).unwrap();
    assert!(
        coop_testkit::svg::has_label(&svg, "u_{fx} (N)")
            && coop_testkit::svg::has_label(&svg, "u_{tz} (N·m)"),
        "axis labels with units"
    );
    assert!(
        svg.contains("y axis clipped"),
        "the start-up spike is called out"
    );
    let svg = std::fs::read_to_string(out.join("tracking_error.svg")).unwrap();
    assert!(
        svg.contains("ftismc") && svg.contains("ctc"),
        "legend names both runs"
    );
    assert!(
        coop_testkit::svg::has_label(&svg, "e_{θ} (rad)")
            && coop_testkit::svg::has_label(&svg, "e_{x} (m)")
    );
    let svg = std::fs::read_to_string(out.join("ftismc_disturbance.svg")).unwrap();
    assert!(
        coop_testkit::svg::has_label(&svg, "Θ_{x} (m/s²)") && svg.contains("observer estimate")
    );
}

#[test]
fn same_scenario_twice_gets_unique_names() {
    let d = tmp("dup");
    let a = d.join("a.mcap");
    let b = d.join("b.mcap");
    write_log(&a, "same", false, 100);
    write_log(&b, "same", false, 100);
    let files = coop_plot::plot_runs(&[&a, &b], d.join("f")).unwrap();
    // Same scenario, same controller, same directory: the file names tell them apart.
    assert!(files.iter().any(|f| f.ends_with("same_a_control.png")));
    assert!(files.iter().any(|f| f.ends_with("same_b_control.png")));
    let svg = std::fs::read_to_string(d.join("f/tracking_error.svg")).unwrap();
    assert!(
        svg.contains("same (a)") && svg.contains("same (b)"),
        "legend"
    );
    // The same file twice still gets two file names.
    let files = coop_plot::plot_runs(&[&a, &a], d.join("g")).unwrap();
    assert!(files.iter().any(|f| f.ends_with("same_a_control.png")));
    assert!(files.iter().any(|f| f.ends_with("same_a_2_control.png")));
}

/// Three controllers of one scenario: the legends say which is which ("scenario / controller"),
/// and labels given by the caller replace them (one per run, or an error).
#[test]
fn runs_of_one_scenario_are_labelled_by_controller() {
    let d = tmp("ctl");
    let mut paths = Vec::new();
    for c in ["ftismc", "ctc", "pd_g"] {
        let p = d.join(c).join("run.mcap");
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        write_log_as(&p, "paper", c, 100);
        paths.push(p);
    }
    let files = coop_plot::plot_runs(&paths, d.join("f")).unwrap();
    let svg = std::fs::read_to_string(d.join("f/tracking_error.svg")).unwrap();
    for l in ["paper / ftismc", "paper / ctc", "paper / pd_g"] {
        assert!(svg.contains(l), "legend lacks {l}");
    }
    assert!(files.iter().any(|f| f.ends_with("paper_pd_g_control.png")));
    let svg = std::fs::read_to_string(d.join("f/paper_ctc_control.svg")).unwrap();
    assert!(
        svg.contains("paper / ctc") && !svg.contains("(ctc)"),
        "title names it once"
    );
    let labels: Vec<String> = ["A", "B", "C"].map(String::from).to_vec();
    let with = |labels: &[String]| coop_plot::PlotOptions {
        labels: labels.to_vec(),
        ..Default::default()
    };
    coop_plot::plot_runs_with(&paths, &with(&labels), d.join("g")).unwrap();
    let svg = std::fs::read_to_string(d.join("g/tracking_error.svg")).unwrap();
    assert!(
        svg.contains("\nA\n") && svg.contains("\nC\n"),
        "given labels in the legend"
    );
    let e = coop_plot::plot_runs_with(&paths, &with(&labels[..2]), d.join("h"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("2 label(s) for 3 run(s)"), "{e}");
}

#[test]
fn errors_name_the_file() {
    let d = tmp("err");
    let none: [&Path; 0] = [];
    assert!(matches!(
        coop_plot::plot_runs(&none, &d),
        Err(coop_plot::PlotError::NoRuns)
    ));
    let missing = d.join("missing.mcap");
    let e = coop_plot::plot_runs(&[&missing], &d)
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.mcap"), "{e}");
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    let e = coop_plot::plot_runs(&[&junk], &d).unwrap_err().to_string();
    assert!(e.contains("junk.mcap"), "{e}");
    // A valid MCAP that is not a run log.
    let other = d.join("other.mcap");
    let mut l = coop_log::Logger::create(&other).unwrap();
    l.finish().unwrap();
    drop(l);
    let e = coop_plot::plot_runs(&[&other], &d).unwrap_err().to_string();
    assert!(
        e.contains("other.mcap") && e.contains("/object/pose"),
        "{e}"
    );
}

/// `window` keeps the samples in [t0, t1] in every figure, `only` draws the figures named; bad
/// values are errors that say what is allowed.
#[test]
fn window_and_only() {
    let d = tmp("window");
    let a = d.join("a.mcap");
    write_log(&a, "w", true, 600); // 6 s at 100 Hz
    let opts = coop_plot::PlotOptions {
        window: Some((1.0, 2.0)),
        only: vec!["tracking_error".into(), "control".into()],
        ..Default::default()
    };
    let files = coop_plot::plot_runs_with(&[&a], &opts, d.join("f")).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "tracking_error.png",
            "tracking_error.svg",
            "w_control.png",
            "w_control.svg"
        ]
    );
    // The time axis covers the window, not the run: ticks of 1.x s, none of 3 or 5 s.
    let svg = std::fs::read_to_string(d.join("f/tracking_error.svg")).unwrap();
    assert!(svg.contains("\n1.4\n"), "ticks inside the window");
    assert!(
        !svg.contains("\n5\n") && !svg.contains("\n3\n"),
        "no tick outside it"
    );
    let mut r = coop_plot::RunData::load(&a).unwrap();
    r.window(1.0, 2.0);
    assert_eq!(r.error[0].t.len(), 101, "1.00 … 2.00 s at 100 Hz");
    assert_eq!(r.error[0].t.len(), r.error[0].v.len());
    assert!(r.error[0].t.iter().all(|&t| (1.0..=2.0).contains(&t)));
    let bad = |opts: coop_plot::PlotOptions| {
        coop_plot::plot_runs_with(&[&a], &opts, d.join("g"))
            .unwrap_err()
            .to_string()
    };
    let e = bad(coop_plot::PlotOptions {
        only: vec!["nope".into()],
        ..Default::default()
    });
    assert!(
        e.contains("no figure `nope`") && e.contains("run_tracking_error"),
        "{e}"
    );
    let e = bad(coop_plot::PlotOptions {
        window: Some((2.0, 1.0)),
        ..Default::default()
    });
    assert!(e.contains("time window 2:1"), "{e}");
    let e = bad(coop_plot::PlotOptions {
        window: Some((100.0, 200.0)),
        ..Default::default()
    });
    assert!(e.contains("no sample between 100 s and 200 s"), "{e}");
}

/// `plot_runs_reporting` says what it reads and draws, in order.
#[test]
fn reporting_says_what_it_does() {
    let d = tmp("report");
    let (a, b) = (d.join("a.mcap"), d.join("b.mcap"));
    write_log(&a, "one", false, 50);
    write_log(&b, "two", false, 50);
    let mut said = Vec::new();
    coop_plot::plot_runs_reporting(&[&a, &b], &Default::default(), d.join("f"), &mut |m| {
        said.push(m.to_string())
    })
    .unwrap();
    assert_eq!(said.len(), 5, "{said:?}");
    assert!(said[0].starts_with("reading ") && said[0].ends_with("a.mcap"));
    assert!(said[1].ends_with("b.mcap"));
    assert_eq!(said[2], "drawing the figures of all runs");
    assert_eq!(
        said[3..],
        ["drawing the figures of one", "drawing the figures of two"]
    );
}

fn paper(zoom: coop_plot::Zoom) -> coop_plot::PlotOptions {
    coop_plot::PlotOptions {
        style: coop_plot::Style::Paper,
        zoom,
        ..Default::default()
    }
}

/// The paper style: 3.5 in at 300 dpi, rows of a fixed height (a figure of three panels is one
/// unlabelled row taller than one of two), a zoom on the first second, no title; |e| on a log axis
/// when the error decays over decades (10 s of e^−t), a linear e when it does not (3 s).
#[test]
fn paper_style() {
    let d = tmp("paper");
    let (a, b) = (d.join("a.mcap"), d.join("b.mcap"));
    write_log(&a, "ftismc", true, 1000); // 10 s at 100 Hz
    write_log(&b, "ctc", false, 1000);
    let out = d.join("f");
    let files = coop_plot::plot_runs_with(&[&a, &b], &paper(Default::default()), &out).unwrap();
    assert_eq!(files.len(), 26, "the same figures as on screen");
    for f in files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        assert_eq!(png_size(f).0, 1050, "{}: 3.5 in at 300 dpi", f.display());
        // The file says so (pHYs), so that a document places it at 3.5 in, and decodes whole.
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(f).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let dims = reader.info().pixel_dims.expect("a pHYs chunk");
        assert_eq!(
            (dims.xppu, dims.yppu, dims.unit),
            (11811, 11811, png::Unit::Meter)
        );
        let mut pixels = vec![0; reader.output_buffer_size()];
        let frame = reader.next_frame(&mut pixels).unwrap();
        assert_eq!(frame.color_type, png::ColorType::Rgb);
        assert!(
            pixels.chunks(3).any(|p| p != [255, 255, 255]),
            "{}: blank",
            f.display()
        );
    }
    // Three time panels (x, y, θ) against two (two arms), the same two-entry legend strip.
    let (_, h3) = png_size(&out.join("tracking_error.png"));
    let (_, h2) = png_size(&out.join("ftismc_joint_torques.png"));
    assert_eq!(h3 - h2, 367, "an unlabelled row: 3 + 79 + 6 pt at 300 dpi");
    let svg = std::fs::read_to_string(out.join("tracking_error.svg")).unwrap();
    assert!(
        !svg.contains("Tracking error e = x0"),
        "no title in the paper style"
    );
    assert!(
        coop_testkit::svg::has_label(&svg, "|e_{x}| (m, log)")
            && coop_testkit::svg::has_label(&svg, "|e_{y}| (m, log)"),
        "log axes"
    );
    assert!(
        coop_testkit::svg::has_label(&svg, "e_{θ} (rad)"),
        "e_θ = 0 stays linear"
    );
    assert!(svg.contains("10⁻⁴"), "decade tick labels");
    assert!(svg.contains("zoom, t (s)"), "a zoom panel");
    assert_eq!(
        svg.matches("\nftismc\n").count(),
        1,
        "one legend, not one per panel"
    );
    // 3 s of e^−t spans a factor 20: linear, and no zoom (the samples span less than 2 s … 3 s).
    let c = d.join("c.mcap");
    write_log(&c, "short", false, 300);
    coop_plot::plot_runs_with(&[&c], &paper(Default::default()), d.join("g")).unwrap();
    let svg = std::fs::read_to_string(d.join("g/tracking_error.svg")).unwrap();
    assert!(
        coop_testkit::svg::has_label(&svg, "e_{x} (m)") && !svg.contains("log)"),
        "linear"
    );
    assert!(
        svg.contains("zoom, t (s)"),
        "2.99 s of samples: zoom on the first second"
    );
    let c2 = d.join("c2.mcap");
    write_log(&c2, "shorter", false, 150);
    coop_plot::plot_runs_with(&[&c2], &paper(Default::default()), d.join("h")).unwrap();
    let svg = std::fs::read_to_string(d.join("h/tracking_error.svg")).unwrap();
    assert!(
        !svg.contains("zoom, t (s)"),
        "1.49 s of samples: nothing to zoom into"
    );
    // `Zoom::Off` and an explicit window.
    coop_plot::plot_runs_with(&[&a], &paper(coop_plot::Zoom::Off), d.join("i")).unwrap();
    let svg = std::fs::read_to_string(d.join("i/tracking_error.svg")).unwrap();
    assert!(!svg.contains("zoom, t (s)"));
    let w = paper(coop_plot::Zoom::Window(0.0, 0.25));
    coop_plot::plot_runs_with(&[&a], &w, d.join("j")).unwrap();
    let svg = std::fs::read_to_string(d.join("j/tracking_error.svg")).unwrap();
    assert!(
        svg.contains("zoom, t (s)") && svg.contains("\n0.1\n"),
        "zoom ticks of 0.1 s"
    );
    assert!(!svg.contains("\n0.5\n"), "none past 0.25 s");
}

/// A zoom window that is empty, reversed, not finite, or holds no plotted sample of a run is an
/// error saying so (naming the run and its time span), in either style.
#[test]
fn zoom_window_refused() {
    let d = tmp("zoom");
    let a = d.join("a.mcap");
    write_log(&a, "z", false, 300); // 0 … 2.99 s
    let err = |zoom, window| {
        let opts = coop_plot::PlotOptions {
            zoom,
            window,
            ..Default::default()
        };
        coop_plot::plot_runs_with(&[&a], &opts, d.join("f"))
            .unwrap_err()
            .to_string()
    };
    use coop_plot::Zoom::Window;
    let e = err(Window(1.0, 1.0), None);
    assert!(
        e.contains("zoom window 1:1: give finite times with t0 < t1"),
        "{e}"
    );
    let e = err(Window(2.0, 1.0), None);
    assert!(e.contains("zoom window 2:1"), "{e}");
    let e = err(Window(f64::NAN, 1.0), None);
    assert!(e.contains("zoom window NaN:1"), "{e}");
    let e = err(Window(5.0, 6.0), None);
    assert!(
        e.contains("zoom window 5:6 s holds no sample of")
            && e.contains("a.mcap")
            && e.contains("from 0 s to 2.99 s"),
        "{e}"
    );
    // Inside the run but outside the plotted window.
    let e = err(Window(0.0, 0.5), Some((1.0, 2.0)));
    assert!(
        e.contains("holds no sample") && e.contains("from 1 s to 2 s"),
        "{e}"
    );
    // Inside: fine, on screen too.
    let opts = coop_plot::PlotOptions {
        zoom: Window(0.0, 0.5),
        only: vec!["tracking_error".into()],
        ..Default::default()
    };
    coop_plot::plot_runs_with(&[&a], &opts, d.join("g")).unwrap();
    assert_eq!(png_size(&d.join("g/tracking_error.png")), (1200, 948));
}

/// A controller's own signals (`/controller/signals`, names coop does not know) are a figure
/// of their own: the names sharing a prefix in one panel, in the log's order, the others alone.
#[test]
fn a_controllers_own_signals_are_plotted() {
    let d = tmp("signals");
    let a = d.join("imp.mcap");
    let arm =
        |name: &str| ArmSpec::serial(name, &["j1", "j2"], &["base", "l1", "l2"], &["fx", "fy"]);
    let layout = RunLayout {
        space: ObjectSpace::Planar,
        arms: vec![arm("left"), arm("right")],
        observer: false,
        object_size: [0.1, 0.1, 0.1],
        contacts: Vec::new(),
    };
    let mut log = RunLog::create(&a, &layout).unwrap();
    let names = ["spring_x", "spring_y", "spring_theta", "stiffness"];
    let ch = log
        .logger()
        .add_signal(
            coop_plot::CONTROLLER_SIGNALS_TOPIC,
            "coop.ControllerSignals",
            "test",
            &coop_log::SignalLayout::flat(&names),
        )
        .unwrap();
    for k in 0..200 {
        let t = k as f64 * 0.01;
        let tn = (t * 1e9).round() as u64;
        log.object_pose(tn, &[0.0; 3]).unwrap();
        log.reference(tn, &[0.0; 3], &[0.0; 3], &[0.0; 3]).unwrap();
        log.tracking_error(tn, &[0.0; 3], &[0.0; 3]).unwrap();
        log.control(tn, &[0.0; 3], &[0.0; 3], &[0.0; 3], &[0.0; 3])
            .unwrap();
        log.logger()
            .log_signal(&ch, tn, &[t.sin(), t.cos(), 0.1 * t, 42.0 + t])
            .unwrap();
    }
    log.summary(&serde_json::json!({ "scenario": "imp", "controller": "impedance" }))
        .unwrap();
    log.finish().unwrap();
    let run = coop_plot::RunData::load(&a).unwrap();
    let got: Vec<&str> = run
        .controller_signals
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(got, names, "in the log's order");
    assert_eq!(run.controller_signals[3].v[10], 42.1);
    let out = d.join("figs");
    let files = coop_plot::plot_runs(&[&a], &out).unwrap();
    assert!(
        files
            .iter()
            .any(|f| f.ends_with("imp_controller_signals.png")),
        "{files:?}"
    );
    // Two panels (spring_*, stiffness) of 300 px under a 48 px title.
    assert_eq!(
        png_size(&out.join("imp_controller_signals.png")),
        (1200, 648)
    );
    let svg = std::fs::read_to_string(out.join("imp_controller_signals.svg")).unwrap();
    for n in ["spring", "stiffness", "spring_x", "spring_theta"] {
        assert!(svg.contains(n), "{n} missing");
    }
    // --only picks it by name; a run without the channel has no such figure.
    let only = coop_plot::PlotOptions {
        only: vec!["controller_signals".into()],
        ..Default::default()
    };
    let files = coop_plot::plot_runs_with(&[&a], &only, d.join("only")).unwrap();
    assert_eq!(files.len(), 2, "{files:?}");
    let b = d.join("plain.mcap");
    write_log(&b, "plain", false, 50);
    let files = coop_plot::plot_runs_with(&[&b], &only, d.join("none")).unwrap();
    assert!(files.is_empty(), "{files:?}");
}
