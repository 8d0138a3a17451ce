//! `coop run` then `coop plot` on a short test scenario, as a user would.
use std::path::{Path, PathBuf};

mod common;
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
    let dir = std::env::temp_dir().join(format!("coop-plot-cli-{}", std::process::id()));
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
        s.contains("u_fx (N)") && s.contains("u_tz (N·m)") && s.contains("time t (s)"),
        "axis labels"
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
    let dir = std::env::temp_dir().join(format!("coop-plot-mixed-{}", std::process::id()));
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
