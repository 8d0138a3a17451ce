//! `coop run` then `coop plot` on a short test scenario, as a user would.
use std::path::{Path, PathBuf};

use crate::common;
use common::coop;

fn png_size(p: &Path) -> (u32, u32) {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", p.display());
    let w = u32::from_be_bytes(b[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(b[20..24].try_into().unwrap());
    (w, h)
}

#[test]
fn run_then_plot() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-plot-cli");
    let _scratch = RemovedAtEnd(dir.clone());
    let _ = std::fs::remove_dir_all(&dir);
    let scenario = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/reachable.toml");
    let run_dir = dir.join("run");
    let o = coop(&[
        "run",
        &scenario.display().to_string(),
        "--out",
        &run_dir.display().to_string(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mcap = run_dir.join("run.mcap");
    let figs = dir.join("figs");
    let o = coop(&[
        "plot",
        &mcap.display().to_string(),
        "--out",
        &figs.display().to_string(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let listed: Vec<&str> = out.lines().collect();
    for stem in [
        "path",
        "pose",
        "tracking_error",
        "reachable_tracking_error",
        "reachable_control",
        "reachable_joint_torques",
        "reachable_internal_forces",
    ] {
        let png = figs.join(format!("{stem}.png"));
        let svg = figs.join(format!("{stem}.svg"));
        assert!(
            listed.contains(&png.display().to_string().as_str()),
            "{stem} not listed:\n{out}"
        );
        let (w, h) = png_size(&png);
        assert!(w >= 800 && h >= 300, "{stem}: {w}×{h}");
        let s = std::fs::read_to_string(&svg).unwrap();
        assert!(s.starts_with("<svg") && s.contains("</svg>"), "{stem}.svg");
    }
    // CTC has neither σ nor an observer.
    assert!(!figs.join("reachable_sigma.png").exists());
    assert!(!figs.join("reachable_disturbance.png").exists());
    let s = std::fs::read_to_string(figs.join("reachable_control.svg")).unwrap();
    assert!(
        coop_testkit::svg::has_label(&s, "u_{fx} (N)")
            && coop_testkit::svg::has_label(&s, "u_{tz} (N·m)")
            && s.contains("time t (s)"),
        "axis labels"
    );
    // One run: the figures of all runs name it too.
    let s = std::fs::read_to_string(figs.join("path.svg")).unwrap();
    assert!(
        s.contains("Object path in the x–y plane: reachable"),
        "run name in the title"
    );
}

#[test]
fn plot_names_a_bad_file() {
    let o = coop(&["plot", "/no/such/run.mcap", "--out", "/tmp/never"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("/no/such/run.mcap"), "{err}");
    let o = coop(&["plot", "--out", "/tmp/never"]);
    assert!(!o.status.success(), "no run given");
}

/// A planar and a spatial run in one `coop plot`: refused, naming both (their axes differ), and
/// `--label` once per run names the legends.
#[test]
fn plot_refuses_mixed_object_spaces_and_takes_labels() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-plot-mixed");
    let _scratch = RemovedAtEnd(dir.clone());
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut logs = Vec::new();
    for (name, example) in [("planar", "dual_two_link"), ("spatial", "dual_arm_spatial")] {
        let p = common::short_scenario(&dir, name, example, Some("ctc"), 0.1);
        let out = dir.join(name);
        let o = coop(&[
            "run",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(common::check_layout(&out) > 20, "{name}");
        logs.push(out.join("run.mcap").display().to_string());
    }
    let figs = dir.join("figs").display().to_string();
    let o = coop(&["plot", &logs[0], &logs[1], "--out", &figs]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("planar/run.mcap` is a planar run")
            && e.contains("spatial/run.mcap` a spatial one"),
        "{e}"
    );
    let o = coop(&[
        "plot", &logs[0], &logs[0], "--out", &figs, "--label", "first", "--label", "second",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(dir.join("figs/tracking_error.svg")).unwrap();
    assert!(
        svg.contains("first") && svg.contains("second"),
        "legend labels"
    );
    let o = coop(&[
        "plot",
        &logs[0],
        "--out",
        &figs,
        "--window",
        "0:0.05",
        "--only",
        "pose,control",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let listed = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        listed.lines().count(),
        4,
        "pose and planar_control, png and svg: {listed}"
    );
    let o = coop(&["plot", &logs[0], "--out", &figs, "--window", "1..2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("give T0:T1 in seconds"));
    let o = coop(&[
        "plot", &logs[0], "--out", &figs, "--label", "a", "--label", "b",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("2 label(s) for 1 run(s)"));
}

/// `--style paper` writes 3.5-in figures at 300 dpi with a zoom; `--style bogus` and a malformed
/// `--zoom` are usage errors (exit 2) naming what is allowed; a zoom outside the run is refused
/// naming the log; `--zoom off` drops the zoom; style and zoom are refused for a results.csv.
#[test]
fn plot_style_and_zoom() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-plot-style");
    let _scratch = RemovedAtEnd(dir.clone());
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = common::short_scenario(&dir, "short", "dual_two_link", Some("ctc"), 0.5);
    let run = dir.join("run");
    let o = coop(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mcap = run.join("run.mcap").display().to_string();
    let figs = dir.join("figs");
    let f = figs.to_str().unwrap();
    let plot = |extra: &[&str]| {
        let mut a = vec![
            "plot",
            mcap.as_str(),
            "--out",
            f,
            "--only",
            "tracking_error",
        ];
        a.extend_from_slice(extra);
        coop(&a)
    };
    let o = plot(&["--style", "paper", "--zoom", "0:0.1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(png_size(&figs.join("tracking_error.png")).0, 1050);
    let svg = std::fs::read_to_string(figs.join("tracking_error.svg")).unwrap();
    assert!(svg.contains("zoom, t (s)"), "a zoom panel");
    let o = plot(&["--style", "paper", "--zoom", "off"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(figs.join("tracking_error.svg")).unwrap();
    assert!(!svg.contains("zoom, t (s)"), "--zoom off");
    let o = plot(&[]);
    assert!(o.status.success());
    assert_eq!(
        png_size(&figs.join("tracking_error.png")),
        (1200, 948),
        "screen"
    );
    let o = plot(&["--style", "bogus"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("no style `bogus`: the styles are screen, paper"),
        "{e}"
    );
    let o = plot(&["--zoom", "soon"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("give T0:T1 in seconds") && e.contains("or off"),
        "{e}"
    );
    let o = plot(&["--style", "paper", "--zoom", "3:4"]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("zoom window 3:4 s holds no sample of") && e.contains("run.mcap"),
        "{e}"
    );
    let o = plot(&["--zoom", "0.2:0.1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("zoom window 0.2:0.1: give finite times"));
    let csv = dir.join("results.csv");
    std::fs::write(&csv, "controller,rms\nctc,1\n").unwrap();
    let o = coop(&[
        "plot",
        csv.to_str().unwrap(),
        "--x",
        "controller",
        "--y",
        "rms",
        "--style",
        "paper",
        "--out",
        f,
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--style and --zoom are for run logs"));
}

/// Removes a test's scratch folder when the test ends (passed or not): no figures left in
/// target/tmp.
struct RemovedAtEnd(std::path::PathBuf);

impl Drop for RemovedAtEnd {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
