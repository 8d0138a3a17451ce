//! `coop check` on test scenarios (tests/data/): it passes a good one and names the problem in a
//! bad one, with exit status 1.
use std::path::PathBuf;
use std::process::Output;

use crate::common;
use common::coop;

fn data(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
        .display()
        .to_string()
}

/// tests/data/common.toml with its relative paths (the URDF, the object file) made absolute, so
/// that a variant of it can be written anywhere.
fn common_toml() -> String {
    std::fs::read_to_string(data("common.toml"))
        .unwrap()
        .replace(
            "../../../../robots/two_link.urdf",
            &format!("{}/../../robots/two_link.urdf", env!("CARGO_MANIFEST_DIR")),
        )
        .replace("\"bar.toml\"", &format!("\"{}\"", data("bar.toml")))
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `coop check` of `common` (a scenario's common part) with a circle reference, written as
/// `dir/file`: it must fail (exit 1); returns stdout.
fn check_fails(dir: &str, file: &str, common: &str) -> String {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(file);
    std::fs::write(
        &p,
        format!("{common}\n[reference]\nkind = \"circle\"\nradius = 0.1\nrate = 0.1\n"),
    )
    .unwrap();
    let o = coop(&["check", &p.display().to_string()]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    out
}

#[test]
fn a_good_scenario_passes() {
    let o = coop(&["check", &data("reachable.toml")]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("no problems"), "{out}");
    // The start pose the inverse kinematics chose, per arm, with the joint names.
    let start = out
        .lines()
        .find(|l| l.contains("arm `left` starts at q = ["))
        .unwrap_or_else(|| panic!("no start pose:\n{out}"));
    assert!(start.ends_with("(joint1, joint2)"), "{start}");
    assert!(out.contains("arm `right` starts at q = ["), "{out}");
    assert!(
        out.contains("arm `left`: reaches grasp `left` at every sample"),
        "{out}"
    );
    assert!(out.contains("smallest singular value"), "{out}");
    assert!(out.contains("headroom"), "{out}");
    assert!(!out.contains("FAIL"), "{out}");
}

#[test]
fn the_paper_example_passes() {
    let ex = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/dual_two_link/ftismc_tuned.toml");
    let o = coop(&["check", &ex.display().to_string()]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
}

#[test]
fn catches_an_out_of_reach_trajectory() {
    let o = coop(&["check", &data("out_of_reach.toml")]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    assert!(
        out.contains("FAIL  arm `left`: out of reach of grasp `left`"),
        "{out}"
    );
    // The right arm is fine and is said to be.
    assert!(
        out.contains("arm `right`: reaches grasp `right` at every sample"),
        "{out}"
    );
    assert!(
        err.contains("out_of_reach.toml") && err.contains("out of reach"),
        "{err}"
    );
}

#[test]
fn catches_a_singular_configuration() {
    let o = coop(&["check", &data("singular.toml")]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    let line = out
        .lines()
        .find(|l| l.starts_with("FAIL  arm `right`: smallest singular value"))
        .unwrap_or_else(|| panic!("no singularity reported:\n{out}"));
    assert!(line.contains("singular configuration"), "{line}");
    // Both arms reach their grasps: the problem is the singularity, not the reach.
    assert!(
        out.contains("arm `right`: reaches grasp `right` at every sample"),
        "{out}"
    );
    assert!(!out.contains("out of reach"), "{out}");
}

#[test]
fn names_a_bad_grasp_and_a_missing_urdf() {
    let common = common_toml()
        .replacen("grasp = \"right\"", "grasp = \"rihgt\"", 1)
        .replacen("robots/two_link.urdf", "robots/missing.urdf", 1);
    let out = check_fails("coop-check", "bad.toml", &common);
    // The URDF's path, the key and the OS's reason.
    let line = out
        .lines()
        .find(|l| l.starts_with("FAIL  arm `left`: cannot read URDF"))
        .unwrap_or_else(|| panic!("no missing URDF reported:\n{out}"));
    assert!(
        line.contains("missing.urdf")
            && line.contains("key arms.urdf")
            && line.contains("No such file or directory"),
        "{line}"
    );
    assert!(
        out.contains("grasp `rihgt` is not on object `test_bar` (its grasps: left, right"),
        "{out}"
    );
}

#[test]
fn reports_file_and_line_of_a_bad_key() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-check-key");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("typo.toml");
    std::fs::write(&p, "include = \"x.toml\"\nnme = 1\n").unwrap();
    let o = coop(&["check", &p.display().to_string()]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("typo.toml:2:1") && err.contains("unknown field `nme`"),
        "{err}"
    );
}

#[test]
fn help_has_an_example() {
    let o = coop(&["check", "--help"]);
    let (out, _) = text(&o);
    assert!(o.status.success());
    assert!(
        out.contains("Example:")
            && out.contains("coop check examples/dual_two_link/ftismc_tuned.toml"),
        "{out}"
    );
}

/// The torque sweep includes the posture tasks of redundant arms. The Baxter example needs more than
/// left_s1's URDF effort (50 N m) along its path once the posture torque is counted (its run, which
/// sets no torque limit, reaches 50.8 N m there after the start transient: examples/dual_arm_redundant).
#[test]
fn posture_torques_are_in_the_sweep() {
    let ex = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/dual_arm_redundant/ftismc.toml");
    let o = coop(&["check", &ex.display().to_string()]);
    let (out, err) = text(&o);
    assert!(
        out.contains("posture tasks of `left`, `right` are in the torque sweep"),
        "{out}"
    );
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    assert!(
        out.lines().any(|l| l.starts_with("FAIL")
            && l.contains("joint left_s1")
            && l.contains("limit 50")),
        "{out}"
    );
}

/// `--json` prints the report as one JSON object: the findings the text shows, and per arm the
/// start joints (which put the tip on the grasp), the reach, σ_min and per-joint headroom.
#[test]
fn json_report() {
    let o = coop(&["check", &data("reachable.toml"), "--json"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("one JSON object");
    assert_eq!(v["problems"], 0);
    assert_eq!(v["samples"], 200);
    assert_eq!(v["scenario"], "reachable");
    let findings = v["findings"].as_array().unwrap();
    assert!(findings.iter().any(|f| f["level"] == "ok"
        && f["message"] == "arm `left`: reaches grasp `left` at every sample"));
    let arms = v["arms"].as_array().unwrap();
    assert_eq!(arms.len(), 2);
    for a in arms {
        let q = a["start_joints"].as_array().unwrap();
        assert_eq!(q.len(), 2, "{a}");
        assert_eq!(a["unreachable_samples"], 0);
        assert!(a["min_sigma"]["value"].as_f64().unwrap() > 1e-3, "{a}");
        for j in a["joints"].as_array().unwrap() {
            assert!(j["max_abs_torque"]["value"].as_f64().unwrap() > 0.0, "{j}");
            assert!(j["headroom_percent"].as_f64().is_some(), "{j}");
        }
    }
    // The left arm's start joints put its tip on the left grasp, (-0.05, 0.2): the bar
    // (tests/data/bar.toml) starts at (0, 0.2); the two-link arm (0.3 m links) has its base at
    // (-0.4, 0).
    let q: Vec<f64> = arms[0]["start_joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let (x, y) = (
        -0.4 + 0.3 * q[0].cos() + 0.3 * (q[0] + q[1]).cos(),
        0.3 * q[0].sin() + 0.3 * (q[0] + q[1]).sin(),
    );
    assert!(
        (x + 0.05).abs() < 1e-9 && (y - 0.2).abs() < 1e-9,
        "tip at ({x}, {y})"
    );
    // A failing check prints JSON too, and exits 1.
    let o = coop(&["check", &data("out_of_reach.toml"), "--json"]);
    let (out, _) = text(&o);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_str(&out).expect("one JSON object");
    assert!(v["problems"].as_u64().unwrap() >= 1);
    assert!(v["arms"][0]["first_unreachable"]["t"].as_f64().unwrap() > 0.0);
}

/// A wrong link name lists the links the URDF has, as `coop inspect` does.
#[test]
fn a_wrong_link_name_lists_the_links() {
    let common = common_toml().replacen("base_link = \"base_link\"", "base_link = \"base\"", 1);
    let out = check_fails("coop-check-link", "link.toml", &common);
    let line = out
        .lines()
        .find(|l| l.starts_with("FAIL  arm `left`"))
        .unwrap_or_else(|| panic!("no link error:\n{out}"));
    assert!(
        line.contains("base link 'base' does not exist")
            && line.contains("its links: base_link, link1, link2, tool"),
        "{line}"
    );
}

/// Contact grasps (examples/friction_grasp, CTC): the text and `--json` report the squeeze the
/// reference needs (2.1835 N: m g / (2μ) = 1.96 N plus F_d's share; the analytic figure is
/// asserted in coop-runs' contact tests) and warn, with exit status 0, when `simulation.squeeze`
/// is less.
#[test]
fn contact_grasps_report_the_squeeze_the_reference_needs() {
    let file = common::repo()
        .join("examples/friction_grasp/ctc.toml")
        .display()
        .to_string();
    let o = coop(&["check", &file]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        out.contains("ok    squeeze the reference needs: 2.1835 N")
            && out.contains("simulation.squeeze = 5 N suffices"),
        "{out}"
    );
    let o = coop(&["check", &file, "--set", "simulation.squeeze=2.0", "--json"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let sq = &v["squeeze"];
    assert_eq!(sq["squeeze"], 2.0);
    assert_eq!(sq["suffices"], false);
    let need = sq["required"]["value"].as_f64().unwrap();
    assert!((need - 2.1835).abs() < 1e-3, "{sq}");
    assert_eq!(v["contacts"].as_array().unwrap().len(), 2);
    let warned = v["findings"].as_array().unwrap().iter().any(|f| {
        f["level"] == "warn"
            && f["message"]
                .as_str()
                .unwrap()
                .contains("simulation.squeeze = 2 N is less")
    });
    assert!(warned, "{out}");
    let o = coop(&["check", &file, "--set", "simulation.squeeze=2.0"]);
    let (out, _) = text(&o);
    assert!(
        out.contains("warn  squeeze the reference needs: 2.1835 N")
            && out.contains("no problems (3 warning(s))"),
        "{out}"
    );
}
