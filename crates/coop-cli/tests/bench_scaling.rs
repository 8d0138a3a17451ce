//! `coop bench scaling`: its JSON, the scenarios `--keep` writes (which `coop run` runs) and its
//! refusals.
use crate::common;
use common::{coop, repo};

#[test]
fn scaling_bench_reports_every_ring_and_keeps_runnable_scenarios() {
    let robots = repo().join("robots").display().to_string();
    let keep = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-cli-test-scaling");
    let _ = std::fs::remove_dir_all(&keep);
    let keep_s = keep.display().to_string();
    let o = coop(&[
        "bench",
        "scaling",
        "--arms",
        "2,4",
        "--batches",
        "1",
        "--batch-seconds",
        "0.01",
        "--warmup",
        "2",
        "--robots",
        &robots,
        "--keep",
        &keep_s,
        "--duration",
        "0.02",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for kind in ["planar", "spatial"] {
        assert_eq!(v[kind]["arms"], serde_json::json!([2, 4]), "{kind}");
        let us = v[kind]["us_per_step"].as_array().unwrap();
        assert!(
            us.iter().all(|x| x.as_f64().unwrap() > 0.0),
            "{kind}: {us:?}"
        );
        assert!(v[kind]["exponent"].as_f64().is_some(), "{kind}");
    }
    let scenario = keep.join("ring_planar_4.toml").display().to_string();
    let out = keep.join("run").display().to_string();
    let r = coop(&[
        "run",
        &scenario,
        "--out",
        &out,
        "--log-rate",
        "0",
        "--quiet",
        "--json",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(s["control_steps"], 20);
    assert_eq!(s["ok"], true);
    let _ = std::fs::remove_dir_all(&keep);
}

#[test]
fn scaling_bench_refuses_bad_options() {
    for (args, what) in [
        (&["--arms", "1,4"][..], "--arms"),
        (&["--arms", "two"][..], "--arms"),
        (
            &["--arms", "2", "--batch-seconds", "0"][..],
            "--batch-seconds",
        ),
        (&["--arms", "2", "--duration", "nan"][..], "--duration"),
        (
            &["--arms", "2", "--robots", "/nonexistent/robots"][..],
            "URDF",
        ),
    ] {
        let mut v = vec!["bench", "scaling", "--rings", "planar"];
        v.extend_from_slice(args);
        let o = coop(&v);
        assert!(!o.status.success(), "{args:?} accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(what), "{args:?}: {err}");
    }
}
