//! `Scenario::load_with` overrides (`KEY=VALUE` texts, a sweep's keys).
use crate::common;

use coop_scenario::Scenario;
use coop_scenario::{LoadOptions, Override};
use coop_sim::ScenarioError;

fn ctc() -> std::path::PathBuf {
    common::example_dir().join("ctc.toml")
}

fn load(sets: &[&str]) -> Result<Scenario, ScenarioError> {
    common::load_with_sets(&ctc(), None, sets)
}

fn message(e: ScenarioError) -> (String, String) {
    match e {
        ScenarioError::Override { key, message, .. } => (key, message),
        ScenarioError::Toml { key, message, .. } => (key, message),
        other => panic!("unexpected error {other}"),
    }
}

#[test]
fn overrides_set_one_key_and_keep_the_rest() {
    let base = load(&[]).unwrap();
    let s = load(&[
        "simulation.duration=5",
        "controllers.ctc.kp=20.5",
        "mismatch.object_mass_scale=1.3",
        "object.initial_pose_error=[0.0, 0.01, 0.02]",
        "arms.right.initial_joints=[2.5, 1.1]",
        "controller=pd_g",
        "disturbance.sinusoids.0.omega=2.0",
        "reference.radius=0.25",
    ])
    .unwrap();
    assert_eq!(s.simulation.duration, 5.0);
    assert_eq!(s.simulation.control_period, base.simulation.control_period);
    assert_eq!(s.controllers["ctc"].params["kp"].as_f64(), Some(20.5));
    assert_eq!(
        s.controllers["ctc"].params["kd"],
        base.controllers["ctc"].params["kd"]
    );
    assert_eq!(s.mismatch.object_mass_scale, 1.3);
    assert_eq!(s.mismatch.object_inertia_scale, 1.0);
    assert_eq!(s.object.initial_pose_error, Some(vec![0.0, 0.01, 0.02]));
    assert_eq!(
        s.object.file, base.object.file,
        "untouched path stays as resolved"
    );
    assert_eq!(s.arms[1].initial_joints, Some(vec![2.5, 1.1]));
    assert_eq!(s.arms[0], base.arms[0]);
    assert_eq!(s.arms[1].urdf, base.arms[1].urdf);
    assert_eq!(s.controller, "pd_g");
    assert_eq!(s.disturbance.sinusoids[0].omega, 2.0);
    assert_eq!(
        s.disturbance.sinusoids[0].amplitude,
        base.disturbance.sinusoids[0].amplitude
    );
    assert_eq!(s.reference.table["radius"].as_f64(), Some(0.25));
    assert_eq!(s.reference.table["rate"], base.reference.table["rate"]);
    // Later overrides win; the controller option still wins over the file's key.
    let sets = [
        Override::parse("simulation.duration=5").unwrap(),
        Override::parse("simulation.duration=2.5").unwrap(),
    ];
    let s = Scenario::load_with(
        ctc(),
        &LoadOptions {
            controller: Some("ftismc_tuned"),
            sets: &sets,
            relocate: None,
        },
    )
    .unwrap();
    assert_eq!(s.simulation.duration, 2.5);
    assert_eq!(s.controller, "ftismc_tuned");
}

#[test]
fn a_new_path_is_relative_to_the_top_file() {
    let s = load(&["object.file=\"paper_object.toml\""]).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        s.object.file,
        ctc().parent().unwrap().join("paper_object.toml")
    );
}

/// A typo'd key or a wrong type gets the message the same key gets in a file.
#[test]
fn typos_and_wrong_types_are_the_file_errors() {
    let dir = common::tmp("override-typos");
    for (set, file_body) in [
        ("simulation.durration=5", "[simulation]\ndurration = 5\n"),
        (
            "simulation.duration=\"long\"",
            "[simulation]\nduration = \"long\"\n",
        ),
        ("mismatch.object_mass=2", "[mismatch]\nobject_mass = 2\n"),
        ("object.initial_pose_eror=[0, 0, 0]", ""),
    ] {
        let (key, msg) = message(load(&[set]).unwrap_err());
        assert_eq!(key, set.split('=').next().unwrap());
        if file_body.is_empty() {
            assert!(msg.contains("unknown field `initial_pose_eror`"), "{msg}");
            continue;
        }
        let p = dir.join("typo.toml");
        std::fs::write(
            &p,
            format!("include = {:?}\n{file_body}", ctc().display().to_string()),
        )
        .unwrap();
        let (file_key, file_msg) = message(Scenario::load(&p, None).unwrap_err());
        assert_eq!(file_key, key);
        assert_eq!(msg, file_msg, "--set {set}");
    }
    let e = load(&["simulation.durration=5"]).unwrap_err().to_string();
    assert!(
        e.starts_with(
            "--set simulation.durration=5: key `simulation.durration`: unknown field `durration`"
        ),
        "{e}"
    );
    let (_, msg) = message(load(&["nosuchsection.x=1"]).unwrap_err());
    assert!(msg.contains("unknown field `nosuchsection`"), "{msg}");
    let (_, msg) = message(load(&["arms.middle.grasp=\"x\""]).unwrap_err());
    assert!(msg.contains("names: left, right"), "{msg}");
    let (_, msg) = message(load(&["include=\"x.toml\""]).unwrap_err());
    assert!(msg.contains("cannot be overridden"), "{msg}");
}

/// Controller keys are checked against the kind's gains when the scenario loads (in a file they are
/// checked when the controller is built): same message.
#[test]
fn controller_typos_are_caught_at_load() {
    let (key, msg) = message(load(&["controllers.ctc.kpp=20"]).unwrap_err());
    assert_eq!(key, "controllers.ctc.kpp");
    assert!(msg.contains("unknown field `kpp`"), "{msg}");
    let dir = common::tmp("override-ctl-typo");
    let p = dir.join("typo.toml");
    std::fs::write(
        &p,
        format!(
            "include = {:?}\n[controllers.ctc]\nkpp = 20\n",
            ctc().display().to_string()
        ),
    )
    .unwrap();
    let s = Scenario::load(&p, None).unwrap();
    let file_err = coop_runs::run_scenario(&s, Default::default())
        .unwrap_err()
        .to_string();
    assert!(file_err.contains(&msg), "{file_err} vs {msg}");
    let (_, msg) = message(load(&["controllers.ftismc_tuned.observer.kind=\"nope\""]).unwrap_err());
    assert!(msg.contains("nope"), "{msg}");
    // A new entry needs its kind, like in a file; given by overrides only (a typo'd entry name,
    // `controllers.ctcc.kp`), it is refused naming the override, so a sweep refuses it at load.
    let e = load(&["controllers.mine.kp=1"]).unwrap_err();
    assert!(
        matches!(&e, ScenarioError::Override { key, message, .. }
            if key == "controllers.mine.kp" && message.contains("controllers.mine.kind")),
        "{e}"
    );
    let s = load(&[
        "controllers.mine={ kind = \"ctc\", kp = 3.0 }",
        "controller=mine",
    ])
    .unwrap();
    assert_eq!(s.controller_entry().kind, "ctc");
}

/// What validation rejects in a file it rejects from an override.
#[test]
fn overridden_values_are_validated() {
    let e = load(&["mismatch.object_mass_scale=-1.0"]).unwrap_err();
    assert!(
        matches!(e, ScenarioError::Invalid { ref key, .. } if key == "mismatch.object_mass_scale"),
        "{e}"
    );
    let e = load(&["controller=nope"]).unwrap_err().to_string();
    assert!(e.contains("no entry [controllers.nope]"), "{e}");
}

/// The `[controllers.NAME]` and `[reference]` keys reach coop-sim as serde data, which holds no
/// `nan` or `inf`: such a value is refused when the scenario loads, naming the key and blaming the
/// override that set it.
#[test]
fn non_finite_controller_and_reference_values_are_refused_naming_the_key() {
    for (set, key) in [
        ("controllers.ctc.kp=nan", "controllers.ctc.kp"),
        ("controllers.ctc.kd=-inf", "controllers.ctc.kd"),
        ("reference.radius=inf", "reference.radius"),
    ] {
        match load(&[set]).unwrap_err() {
            ScenarioError::Override {
                origin,
                key: k,
                message,
            } => {
                assert!(origin.contains(set), "{origin}");
                assert_eq!(k, key);
                assert!(message.contains("not a finite number"), "{message}");
            }
            other => panic!("{set}: unexpected error {other}"),
        }
    }
}
