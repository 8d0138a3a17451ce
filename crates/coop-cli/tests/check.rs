//! `coop check` on test scenarios (tests/data/): it passes a good one and names the problem in a
//! bad one, with exit status 1.
use std::path::PathBuf;
use std::process::{Command, Output};

fn data(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
        .display()
        .to_string()
}

fn coop(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_coop"))
        .args(args)
        .output()
        .expect("run coop")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_good_scenario_passes() {
    let o = coop(&["check", &data("reachable.toml")]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("no problems"), "{out}");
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
    let dir = std::env::temp_dir().join(format!("coop-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let common = std::fs::read_to_string(data("common.toml"))
        .unwrap()
        .replace(
            "../../../../robots/two_link.urdf",
            &format!("{}/../../robots/two_link.urdf", env!("CARGO_MANIFEST_DIR")),
        )
        .replace("\"bar.toml\"", &format!("\"{}\"", data("bar.toml")))
        .replacen("grasp = \"right\"", "grasp = \"rihgt\"", 1)
        .replacen("robots/two_link.urdf", "robots/missing.urdf", 1);
    let p = dir.join("bad.toml");
    std::fs::write(
        &p,
        format!("{common}\n[reference]\nkind = \"circle\"\nradius = 0.1\nrate = 0.1\n"),
    )
    .unwrap();
    let o = coop(&["check", &p.display().to_string()]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    assert!(
        out.contains("FAIL  arm `left`: URDF") && out.contains("missing.urdf"),
        "{out}"
    );
    assert!(
        out.contains("grasp `rihgt` is not on object `test_bar` (its grasps: left, right"),
        "{out}"
    );
}

#[test]
fn reports_file_and_line_of_a_bad_key() {
    let dir = std::env::temp_dir().join(format!("coop-check-key-{}", std::process::id()));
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
