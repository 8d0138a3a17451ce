//! Scenario validation (coop_sim::validate): bad values are refused when the file loads, with the
//! dotted key and the arm, never as an internal name (`q_guess[0]`, `x0[0]`) from deeper down.
use crate::common;

use coop_runs::{run_scenario, RunOptions};
use coop_scenario::Scenario;
use coop_sim::{ScenarioError, SimError};

/// Loads the example's common.toml with `body` after it and returns the load error's text.
fn load_error(name: &str, body: &str) -> String {
    let d = common::tmp(name);
    let include = common::example_dir().join("common.toml");
    let p = d.join(format!("{name}.toml"));
    std::fs::write(
        &p,
        format!("include = {:?}\n{body}\n", include.display().to_string()),
    )
    .unwrap();
    match Scenario::load(&p, None) {
        Ok(_) => panic!("{name}: loaded"),
        Err(e) => {
            assert!(
                matches!(e, ScenarioError::Invalid { .. }),
                "{name}: not an Invalid error: {e:?}"
            );
            e.to_string()
        }
    }
}

/// An `[object]` section naming the example's object (absolute path), plus `extra` keys.
fn object(extra: &str) -> String {
    let f = common::example_dir().join("object.toml");
    format!("[object]\nfile = {:?}\n{extra}\n", f.display().to_string())
}

/// The example's two arms, with `edit` applied to the text of the first.
fn arms_with(edit: &str) -> String {
    let urdf = common::example_dir()
        .join("../../robots/two_link.urdf")
        .display()
        .to_string();
    let arm = |name: &str, x: f64, extra: &str| {
        format!(
            "[[arms]]\nname = \"{name}\"\nurdf = {urdf:?}\nbase_link = \"base_link\"\ntip_link = \"tool\"\nbase_position = [{x}, 0.0, 0.0]\ngrasp = \"{name}\"\n{extra}\n"
        )
    };
    format!("{}{}", arm("left", -0.375, edit), arm("right", 0.375, ""))
}

#[test]
fn nan_base_rpy_is_reported_as_base_rpy() {
    let e = load_error("rpy", &arms_with("base_rpy = [0.0, nan, 0.0]"));
    assert!(e.contains("`arms.left.base_rpy`"), "{e}");
    assert!(e.contains("entry 1 is not finite"), "{e}");
    assert!(!e.contains("base_position"), "{e}");
}

#[test]
fn nan_initial_joints_name_the_arm_and_the_key() {
    let e = load_error("q0", &arms_with("initial_joints = [nan, 0.1]"));
    assert!(e.contains("`arms.left.initial_joints`"), "{e}");
    assert!(!e.contains("q_guess"), "{e}");
}

#[test]
fn nan_initial_pose_error_names_the_key() {
    let e = load_error("x0", &object("initial_pose_error = [0.01, inf, 0.0]"));
    assert!(e.contains("`object.initial_pose_error`"), "{e}");
    assert!(!e.contains("x0["), "{e}");
}

#[test]
fn negative_noise_std_is_refused() {
    let e = load_error(
        "dnoise",
        "[disturbance]\nnoise = { std = [0.1, -0.2, 0.0], sample_rate = 10.0 }\n",
    );
    assert!(
        e.contains("`disturbance.noise.std`") && e.contains("negative"),
        "{e}"
    );
    let e = load_error(
        "snoise",
        "[faults]\nsensor_noise = { position_std = [0.0, 0.0, 0.0], velocity_std = [0.0, -1e-3, 0.0] }\n",
    );
    assert!(
        e.contains("`faults.sensor_noise.velocity_std`") && e.contains("negative"),
        "{e}"
    );
}

#[test]
fn nan_baumgarte_gains_and_internal_force_are_refused() {
    let e = load_error("baum", "[simulation]\nbaumgarte = [nan, 100.0]\n");
    assert!(e.contains("`simulation.baumgarte`"), "{e}");
    let e = load_error("baumneg", "[simulation]\nbaumgarte = [20.0, -1.0]\n");
    assert!(e.contains("`simulation.baumgarte`"), "{e}");
    let e = load_error("fint", "[simulation]\ninternal_force = [0.0, nan]\n");
    assert!(e.contains("`simulation.internal_force`"), "{e}");
}

#[test]
fn object_vectors_are_checked_against_the_object() {
    // Vectors that disagree in length load (each is 3 or 6 long): the object decides which one is
    // wrong, and the check with the model blames that one, whichever the file gives first.
    let body = format!(
        "[disturbance]\nconstant = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n{}",
        object("initial_pose_error = [0.01, 0.0, 0.0]")
    );
    let (s, _) = common::scenario("dims", &body, None);
    let planar = coop_sim::validate::against_model(&s, &[2, 2], coop_system::ObjectSpace::Planar)
        .unwrap_err()
        .to_string();
    assert!(
        planar.contains("`disturbance.constant`") && planar.contains("the object has d = 3"),
        "{planar}"
    );
    // On a spatial object the 3-value start error is the short one (not the disturbance).
    let spatial = coop_sim::validate::against_model(&s, &[2, 2], coop_system::ObjectSpace::Spatial)
        .unwrap_err()
        .to_string();
    assert!(
        spatial.contains("`object.initial_pose_error`")
            && spatial.contains("has 3 components, the object has d = 6"),
        "{spatial}"
    );
    let e = load_error("dim4", "[disturbance]\nconstant = [0.0, 0.0, 0.0, 0.0]\n");
    assert!(e.contains("3 (planar) or 6 (spatial)"), "{e}");
}

#[test]
fn fault_values_are_checked_at_load() {
    let e = load_error(
        "fault",
        "[[faults.actuator]]\narm = \"middle\"\njoint = 0\nkind = \"lock\"\nfrom = 1.0\n",
    );
    assert!(
        e.contains("`faults.actuator[0].arm`") && e.contains("names no arm"),
        "{e}"
    );
    let e = load_error("tlim", "[faults]\ntorque_limit = -3.0\n");
    assert!(e.contains("`faults.torque_limit`"), "{e}");
}

#[test]
fn log_rate_override_is_checked_as_the_file_key() {
    let (mut s, _) = common::scenario("rate", "", None);
    for bad in [f64::NAN, -5.0, f64::INFINITY] {
        let e = s.set_log_rate(bad).unwrap_err().to_string();
        assert!(e.contains("`logging.rate`") && e.contains(">= 0"), "{e}");
    }
    s.set_log_rate(20.0).unwrap();
    assert_eq!(s.logging.rate, 20.0);
    let e = load_error("filerate", "[logging]\nrate = nan\n");
    assert!(e.contains("`logging.rate`"), "{e}");
}

#[test]
fn posture_on_a_non_redundant_arm_is_refused_with_the_model() {
    let (s, _) = common::scenario(
        "posture",
        &arms_with("posture = { kp = 1.0, kd = 0.1 }"),
        None,
    );
    let e = coop_sim::validate::against_model(&s, &[2, 2], coop_system::ObjectSpace::Planar)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`arms.left.posture`") && e.contains("not redundant"),
        "{e}"
    );
    // And the run refuses it the same way.
    match run_scenario(&s, RunOptions::default()) {
        Err(SimError::Scenario(ScenarioError::Invalid { key, .. })) => {
            assert_eq!(key, "arms.left.posture")
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("ran"),
    }
}

#[test]
fn initial_joints_of_the_wrong_length_name_the_chain() {
    let (s, _) = common::scenario("q0len", &arms_with("initial_joints = [0.1]"), None);
    let e = coop_sim::validate::against_model(&s, &[2, 2], coop_system::ObjectSpace::Planar)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`arms.left.initial_joints`")
            && e.contains("has 1 values, the chain `base_link` → `tool` has 2 joints"),
        "{e}"
    );
}
