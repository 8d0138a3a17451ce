//! `coop bench distribution`: its JSON (every key, plausible values) on a short run, the
//! instances it writes for the cross-check, and its refusals.
use crate::common;
use common::{coop, repo};

#[test]
fn distribution_bench_reports_quantiles_beside_the_pseudo_inverse() {
    let robots = repo().join("robots").display().to_string();
    let o = coop(&[
        "bench",
        "distribution",
        "--arms",
        "3",
        "--contact",
        "--ring",
        "planar",
        "--steps",
        "200",
        "--robots",
        &robots,
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "p50_us",
        "p99_us",
        "max_us",
        "pseudo_inverse_p50_us",
        "cpu_p50_us",
    ] {
        assert!(v[key].as_f64().is_some_and(|x| x > 0.0), "{key}: {v}");
    }
    assert!(v["p50_us"].as_f64() <= v["p99_us"].as_f64());
    assert!(v["p99_us"].as_f64() <= v["max_us"].as_f64());
    assert_eq!(v["steps"], 200);
    assert_eq!(v["infeasible_steps"], 0, "{v}");
    // On this ring the exact active-set candidate holds (no clarabel iteration on those steps).
    let shortcut = v["shortcut_steps"].as_u64().unwrap_or(0);
    assert!(shortcut > 0 && shortcut <= 200, "{v}");
    assert!(
        v["iterations_p50"].as_f64().is_some_and(|x| x >= 0.0),
        "{v}"
    );
}

#[test]
fn distribution_bench_writes_instances_and_refuses_bad_options() {
    let out =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-cli-test-qp-instances.json");
    let out_s = out.display().to_string();
    let o = coop(&["bench", "distribution", "--instances", "6", "--out", &out_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v.as_array().map(|a| a.len()), Some(6));
    assert!(v[0]["forces"].as_array().is_some_and(|f| !f.is_empty()));
    let _ = std::fs::remove_file(&out);
    for (args, needle) in [
        (vec!["--instances", "3"], "--out"),
        (vec!["--instances", "0", "--out", &out_s], "at least 1"),
        (vec!["--arms", "1"], "--arms"),
        (vec!["--steps", "10"], "--steps"),
        (vec!["--out", &out_s], "only with --instances"),
    ] {
        let mut a = vec!["bench", "distribution"];
        a.extend(args.iter().copied());
        let o = coop(&a);
        assert!(!o.status.success(), "{a:?} succeeded");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{a:?}: {err}");
    }
}
