//! Scenario loading: includes, overrides and the errors a person gets for bad files.
use std::path::{Path, PathBuf};

use coop_scenario::Scenario;
use coop_sim::scenario::PlantKind;
use coop_sim::ScenarioError;

fn dir(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("coop-sim-scn-{name}"));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(d: &Path, f: &str, text: &str) -> PathBuf {
    let p = d.join(f);
    std::fs::write(&p, text).unwrap();
    p
}

const COMMON: &str = r#"
gravity = [0.0, -9.8, 0.0]
controller = "ftismc"

[object]
file = "cube.toml"
initial_pose_error = [0.02, -0.01, 0.0]

[[arms]]
name = "left"
urdf = "arm.urdf"
base_link = "base_link"
tip_link = "tool"
base_position = [-0.3, 0.0, 0.0]
grasp = "left"

[[arms]]
name = "right"
urdf = "sub/arm.urdf"
base_link = "base_link"
tip_link = "tool"
base_position = [0.3, 0.0, 0.0]
grasp = "right"

[reference]
kind = "circle"
radius = 0.2
rate = 0.1

[controllers.ftismc]
kind = "ftismc"

[controllers.ctc]
kind = "ctc"
kp = 10.0

[simulation]
duration = 60.0
control_period = 0.001
substeps = 2
"#;

#[test]
fn include_merges_and_file_wins() {
    let d = dir("merge");
    write(&d, "common.toml", COMMON);
    let p = write(
        &d,
        "run.toml",
        "include = \"common.toml\"\nname = \"x\"\ncontroller = \"ctc\"\n[controllers.ctc]\nkd = 20.0\n[simulation]\nduration = 5.0\nplant = \"reduced\"\n",
    );
    let s = Scenario::load(&p, None).unwrap();
    assert_eq!(s.name, "x");
    assert_eq!(s.controller, "ctc");
    let ctc = s.controller_entry();
    assert_eq!(ctc.kind, "ctc");
    assert_eq!(ctc.params.get("kp").and_then(|v| v.as_f64()), Some(10.0));
    assert_eq!(ctc.params.get("kd").and_then(|v| v.as_f64()), Some(20.0));
    assert_eq!(s.simulation.duration, 5.0);
    assert_eq!(s.simulation.substeps, 2, "kept from the include");
    assert_eq!(s.simulation.plant, PlantKind::Reduced);
    assert_eq!(
        s.arms[1].urdf,
        d.join("sub/arm.urdf"),
        "relative to the file naming it"
    );
    assert_eq!(s.object.file, d.join("cube.toml"));
    assert_eq!(s.files.len(), 2);
    // --controller overrides the file.
    let s = Scenario::load(&p, Some("ftismc")).unwrap();
    assert_eq!(s.controller, "ftismc");
    let e = Scenario::load(&p, Some("nope")).unwrap_err().to_string();
    assert!(
        e.contains("no entry [controllers.nope]") && e.contains("ctc, ftismc"),
        "{e}"
    );
}

#[test]
fn unknown_key_names_file_line_and_key() {
    let d = dir("unknown");
    let text = COMMON.replace("substeps = 2", "substeps = 2\nsubstep = 3");
    let p = write(&d, "bad.toml", &text);
    let e = Scenario::load(&p, None).unwrap_err();
    match &e {
        ScenarioError::Toml {
            file,
            line,
            key,
            message,
            ..
        } => {
            assert_eq!(file, &p);
            let expected_line = text
                .lines()
                .position(|l| l.starts_with("substep ="))
                .unwrap()
                + 1;
            assert_eq!(*line, expected_line);
            assert_eq!(key, "simulation.substep");
            assert!(message.contains("unknown field `substep`"), "{message}");
        }
        other => panic!("wrong error {other:?}"),
    }
    assert!(e.to_string().contains("bad.toml:"), "{e}");
}

#[test]
fn unknown_key_in_an_arm_and_in_an_include() {
    let d = dir("unknown-arm");
    write(
        &d,
        "common.toml",
        &COMMON.replace("grasp = \"right\"", "grasp = \"right\"\ncolour = \"red\""),
    );
    let p = write(&d, "top.toml", "include = \"common.toml\"\n");
    let e = Scenario::load(&p, None).unwrap_err().to_string();
    assert!(
        e.contains("common.toml:")
            && e.contains("arms.colour")
            && e.contains("unknown field `colour`"),
        "{e}"
    );
}

#[test]
fn wrong_type_names_the_key() {
    let d = dir("type");
    let p = write(
        &d,
        "bad.toml",
        &COMMON.replace("duration = 60.0", "duration = \"long\""),
    );
    let e = Scenario::load(&p, None).unwrap_err();
    let ScenarioError::Toml { key, message, .. } = &e else {
        panic!("{e:?}")
    };
    assert_eq!(key, "simulation.duration");
    assert!(message.contains("invalid type"), "{message}");
}

#[test]
fn missing_file_and_missing_keys() {
    let d = dir("missing");
    let e = Scenario::load(d.join("absent.toml"), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cannot read scenario") && e.contains("absent.toml"),
        "{e}"
    );
    let p = write(&d, "inc.toml", "include = \"nothere.toml\"\n");
    let e = Scenario::load(&p, None).unwrap_err().to_string();
    assert!(
        e.contains("cannot read include") && e.contains("nothere.toml"),
        "{e}"
    );
    let p = write(&d, "nodur.toml", &COMMON.replace("duration = 60.0", ""));
    let e = Scenario::load(&p, None).unwrap_err().to_string();
    assert!(e.contains("missing key `simulation.duration`"), "{e}");
    let p = write(
        &d,
        "noarmurdf.toml",
        &COMMON.replace("urdf = \"arm.urdf\"", ""),
    );
    let e = Scenario::load(&p, None).unwrap_err().to_string();
    assert!(e.contains("missing field `urdf`"), "{e}");
}

#[test]
fn impossible_values_and_cycles() {
    let d = dir("invalid");
    let p = write(
        &d,
        "neg.toml",
        &COMMON.replace("duration = 60.0", "duration = -1.0"),
    );
    let e = Scenario::load(&p, None).unwrap_err().to_string();
    assert!(
        e.contains("simulation.duration") && e.contains("> 0"),
        "{e}"
    );
    let p = write(
        &d,
        "dup.toml",
        &COMMON.replace("name = \"right\"", "name = \"left\""),
    );
    let e = Scenario::load(&p, None).unwrap_err().to_string();
    assert!(e.contains("duplicate arm name"), "{e}");
    write(&d, "a.toml", "include = \"b.toml\"\n");
    let p = write(&d, "b.toml", "include = \"a.toml\"\n");
    let e = Scenario::load(&p, None).unwrap_err().to_string();
    assert!(e.contains("include cycle"), "{e}");
}

/// A logging rate the control rate cannot honour is said, with the rate the log will have; a rate
/// it honours, or logging off, says nothing.
#[test]
fn log_rate_the_control_rate_cannot_honour_is_said() {
    let d = dir("lograte");
    write(&d, "common.toml", COMMON);
    let p = write(
        &d,
        "run.toml",
        "include = \"common.toml\"\nname = \"x\"\n[simulation]\ncontrol_period = 0.001\n",
    );
    let mut s = Scenario::load(&p, None).unwrap();
    for ok in [0.0, 1000.0, 500.0, 100.0, 250.0] {
        s.set_log_rate(ok).unwrap();
        assert_eq!(s.log_rate_warning(), None, "{ok} Hz");
    }
    s.set_log_rate(333.0).unwrap();
    let w = s.log_rate_warning().unwrap();
    assert!(
        w.contains("logging.rate 333 Hz is logged at 333.333333 Hz (every 3 control step(s)"),
        "{w}"
    );
    s.set_log_rate(5000.0).unwrap();
    let w = s.log_rate_warning().unwrap();
    assert!(
        w.contains("5000 Hz is logged at 1000.000000 Hz (every 1"),
        "{w}"
    );
    assert!(w.contains("choose 1000 Hz / k"), "{w}");
}

/// A `nan` or `inf` in a section coop-sim takes as serde data (`[controllers.NAME]`,
/// `[reference]`) is refused at load, at the key's line.
#[test]
fn non_finite_values_of_decoded_sections_name_the_line_and_key() {
    let d = dir("nonfinite");
    for (from, to, key) in [
        ("kp = 10.0", "kp = nan", "controllers.ctc.kp"),
        ("rate = 0.1", "rate = inf", "reference.rate"),
    ] {
        let text = COMMON.replace(from, to);
        let p = write(&d, "bad.toml", &text);
        let e = Scenario::load(&p, None).unwrap_err();
        let ScenarioError::Toml {
            key: k,
            line: l,
            message,
            ..
        } = &e
        else {
            panic!("{e:?}")
        };
        assert_eq!(k, key);
        assert_eq!(text.lines().nth(l - 1), Some(to), "line {l} of {e}");
        assert!(message.contains("not a finite number"), "{message}");
    }
}
