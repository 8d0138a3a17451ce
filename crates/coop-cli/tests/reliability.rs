//! Nonsense is never ok, and errors name the right thing (docs/reliability.md): `coop dynamics` of
//! a URDF whose inertias overflow, `coop inspect` of an XML entity bomb, a missing URDF; runs whose
//! grasps are not held, whose numbers blow up, or whose duration is not whole control periods.
use std::path::PathBuf;
use std::process::Output;

use crate::common;
use common::{coop, repo, short_scenario};

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir(&format!("reliability-{name}"))
}

/// robots/two_link.urdf with link2's mass and inertia at 1e300 (finite, but M overflows).
fn overflowing_urdf(d: &std::path::Path) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("robots/two_link.urdf"))
        .unwrap()
        .replace("<mass value=\"1.0\"/>", "<mass value=\"1e300\"/>")
        .replace("iyy=\"0.0021\"", "iyy=\"1e300\"")
        .replace("izz=\"0.0021\"", "izz=\"1e300\"");
    let p = d.join("heavy.urdf");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn dynamics_with_overflowing_inertias_is_an_error_naming_the_links() {
    let d = tmp("heavy");
    let urdf = overflowing_urdf(&d).display().to_string();
    for json in [true, false] {
        let mut args = vec![
            "dynamics",
            "--urdf",
            &urdf,
            "--base",
            "base_link",
            "--tip",
            "tool",
            "--q",
            "0.3,0.2",
            "--qd",
            "1e200,1e200",
        ];
        if json {
            args.push("--json");
        }
        let o = coop(&args);
        let t = common::all_text(&o);
        assert_eq!(o.status.code(), Some(1), "{t}");
        assert!(t.contains("is not finite"), "{t}");
        assert!(t.contains("link2 (1.0e300)"), "{t}");
        assert!(!t.contains("null"), "{t}");
    }
}

#[test]
fn an_entity_bomb_is_refused_naming_the_dtd() {
    let d = tmp("bomb");
    let bomb = d.join("bomb.urdf");
    let mut text =
        String::from("<?xml version=\"1.0\"?>\n<!DOCTYPE robot [\n<!ENTITY a \"aaaaaaaaaa\">\n");
    for i in 1..10 {
        let prev = if i == 1 {
            "a".to_string()
        } else {
            format!("e{}", i - 1)
        };
        text.push_str(&format!(
            "<!ENTITY e{i} \"{}\">\n",
            format!("&{prev};").repeat(10)
        ));
    }
    text.push_str("]>\n<robot name=\"&e9;\"><link name=\"base_link\"/></robot>\n");
    std::fs::write(&bomb, text).unwrap();
    let b = bomb.display().to_string();
    for args in [
        vec!["inspect", b.as_str()],
        vec![
            "dynamics",
            "--urdf",
            &b,
            "--base",
            "base_link",
            "--tip",
            "base_link",
            "--q",
            "",
        ],
    ] {
        let t0 = std::time::Instant::now();
        let o = coop(&args);
        let t = common::all_text(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {t}");
        assert!(t.contains("DOCTYPE") || t.contains("DTD"), "{args:?}: {t}");
        assert!(t.contains("entit"), "{args:?}: {t}");
        assert!(!t.contains("root element is <>"), "{args:?}: {t}");
        assert!(t0.elapsed().as_secs() < 30);
    }
}

#[test]
fn a_missing_urdf_says_why_with_its_path() {
    let missing = "/nonexistent/coop/robot.urdf";
    for args in [
        vec!["inspect", missing],
        vec![
            "dynamics", "--urdf", missing, "--base", "a", "--tip", "b", "--q", "",
        ],
    ] {
        let o = coop(&args);
        let t = common::all_text(&o);
        assert_eq!(o.status.code(), Some(1), "{t}");
        assert!(t.contains(missing), "{t}");
        assert!(t.contains("No such file or directory"), "{t}");
    }
}

/// The dual two-link FTISMC (tuned) for `duration` s with `extra` lines appended to its
/// `[simulation]` table (or after it); returns (scenario, output directory).
fn dual(name: &str, duration: f64, extra: &str) -> (PathBuf, PathBuf) {
    let d = tmp(name);
    let p = short_scenario(&d, name, "dual_two_link", Some("ftismc_tuned"), duration);
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, format!("{text}{extra}\n")).unwrap();
    (p, d.join("out"))
}

fn summary(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// `coop run p --quiet --log-rate 0 --out out`.
fn run_unlogged(p: &std::path::Path, out: &std::path::Path) -> Output {
    coop(&[
        "run",
        &p.display().to_string(),
        "--quiet",
        "--log-rate",
        "0",
        "--out",
        &out.display().to_string(),
    ])
}

#[test]
fn a_grasp_violation_above_the_tolerance_is_not_ok() {
    // 20-ms control periods hold the grasps to about 1e-7 m: within the default 1e-3 m, not
    // within a tolerance of 1e-9 m.
    let (p, out) = dual("viol", 1.0, "control_period = 0.02");
    let o = run_unlogged(&p, &out);
    assert!(o.status.success(), "{}", common::all_text(&o));
    let (p, out) = dual(
        "viol_tight",
        1.0,
        "control_period = 0.02\nconstraint_tolerance = 1e-9",
    );
    let o = run_unlogged(&p, &out);
    let t = common::all_text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    let s = summary(&out);
    assert_eq!(s["ok"], false);
    let reason = s["reason"].as_str().unwrap();
    assert!(
        reason.contains("grasp constraint violation reached"),
        "{reason}"
    );
    assert!(
        reason.contains("simulation.constraint_tolerance = 1e-9 m"),
        "{reason}"
    );
    assert!(s["max_constraint_violation"].as_f64().unwrap() > 1e-9);
}

/// The fields the docs say may be null ("none": never settled, no observer, not reached).
const MAY_BE_NULL: &[&str] = &[
    "settling_time_s",
    "final_error",
    "final_error_norm_position",
    "observer",
    "observer_rms_error",
    "observer_relative_rms_error",
    "observer_rms_error_lumped",
    "observer_relative_rms_error_lumped",
    "max_abs_sigma",
    "max_abs_sigma_first_second",
    "reason",
    "mcap",
];

#[test]
fn blown_up_runs_are_not_ok_and_their_summary_holds_no_nan() {
    for (name, extra) in [
        ("gravity", "[simulation]\n".to_string()),
        (
            "force",
            "[disturbance]\nconstant = [1e12, 0.0, 0.0]\n".to_string(),
        ),
    ] {
        let (p, out) = dual(name, 1.0, "");
        let mut text = std::fs::read_to_string(&p).unwrap();
        if name == "gravity" {
            text = text.replacen("name = ", "gravity = [0.0, -1e300, 0.0]\nname = ", 1);
        } else {
            text.push_str(&extra);
        }
        std::fs::write(&p, text).unwrap();
        let o = coop(&[
            "run",
            &p.display().to_string(),
            "--quiet",
            "--out",
            &out.display().to_string(),
        ]);
        let t = common::all_text(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {t}");
        assert!(
            !t.contains("singular"),
            "{name}: blamed on a singularity: {t}"
        );
        let s = summary(&out);
        assert_eq!(s["ok"], false, "{name}");
        for (k, v) in s.as_object().unwrap() {
            let null_inside =
                v.is_null() || v.as_array().is_some_and(|a| a.iter().any(|x| x.is_null()));
            assert!(
                !null_inside || MAY_BE_NULL.contains(&k.as_str()),
                "{name}: {k} is {v}"
            );
        }
        if name == "force" {
            assert!(t.contains("diverged"), "{name}: {t}");
        }
    }
}

#[test]
fn a_duration_that_is_not_whole_control_periods_is_refused() {
    let (p, _) = dual("period", 1.0, "control_period = 0.3");
    for cmd in ["check", "run"] {
        let o = coop(&[cmd, &p.display().to_string()]);
        let t = common::all_text(&o);
        assert_eq!(o.status.code(), Some(1), "{t}");
        assert!(t.contains("`simulation.control_period`"), "{t}");
        assert!(t.contains("3.3333 control periods of 0.3 s, not a whole number: the run would end at 0.900000 s"), "{t}");
    }
}
