//! Runs that cannot start give clear errors; runs that blow up stop with `ok: false`, a reason and a
//! readable MCAP file.
use crate::common;

use coop_runs::{run_scenario, RunOptions};
use coop_sim::{EventKind, SimError};

#[test]
fn diverging_run_stops_with_reason_and_valid_mcap() {
    let body = "controller = \"wild\"\n[controllers.wild]\nkind = \"pd_g\"\nkp = 1e7\nkd = 0.0\n[simulation]\nduration = 5.0\n";
    let (s, dir) = common::scenario("diverge", body, None);
    let out = dir.join("out");
    let o = run_scenario(
        &s,
        RunOptions {
            out_dir: Some(out.clone()),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let sm = &o.summary;
    assert!(!sm.ok);
    let reason = sm.reason.clone().unwrap();
    assert!(!reason.is_empty());
    assert!(sm.duration_s < 1.0, "stopped early, at {}", sm.duration_s);
    assert!(
        sm.events.iter().any(|e| e.kind == EventKind::Divergence
            || e.kind == EventKind::Singularity
            || e.kind == EventKind::Controller),
        "{:?}",
        sm.events
    );
    // summary.json says the same.
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(js["ok"], false);
    assert_eq!(js["reason"], reason.as_str());
    // The MCAP file is complete and holds what was logged up to the stop, the event and the summary.
    let log = coop_log::read(out.join("run.mcap")).unwrap();
    assert!(log.is_complete());
    let counts = log.message_counts();
    assert!(counts["/object/pose"] >= 1);
    assert!(counts["/events"] >= 1, "{counts:?}");
    assert!(log.attachment("summary.json").is_some());
    eprintln!("stopped at t = {} s: {reason}", sm.duration_s);
}

#[test]
fn unreachable_start_is_an_error_naming_the_arm() {
    let urdf = common::example_dir()
        .join("../../robots/two_link.urdf")
        .display()
        .to_string();
    let arm = |name: &str, x: f64| {
        format!(
            "[[arms]]\nname = \"{name}\"\nurdf = {urdf:?}\nbase_link = \"base_link\"\ntip_link = \"tool\"\nbase_position = [{x}, 0.0, 0.0]\ngrasp = \"{name}\"\n"
        )
    };
    let body = format!("{}{}", arm("left", -0.375), arm("right", 3.0));
    let (s, _) = common::scenario("unreachable", &body, None);
    match run_scenario(&s, RunOptions::default()) {
        Err(SimError::Unreachable { arm, grasp, detail }) => {
            assert_eq!(arm, "right");
            assert_eq!(grasp, "right");
            assert!(detail.contains("residual"), "{detail}");
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("ran"),
    }
}

#[test]
fn missing_urdf_and_object_files() {
    let (s, _) = common::scenario("nourdf", "[[arms]]\nname = \"a\"\nurdf = \"nothere.urdf\"\nbase_link = \"base_link\"\ntip_link = \"tool\"\ngrasp = \"left\"\n", None);
    let e = run_scenario(&s, RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cannot read URDF") && e.contains("nothere.urdf") && e.contains("arm `a`"),
        "{e}"
    );
    // The OS's reason, once (issue: it used to say only "named by arm `a`").
    assert!(e.contains("No such file or directory"), "{e}");
    let (s, _) = common::scenario("noobject", "[object]\nfile = \"nothere.toml\"\n", None);
    let e = run_scenario(&s, RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("nothere.toml"), "{e}");
}

#[test]
fn bad_controller_entries() {
    let (s, _) = common::scenario(
        "badgain",
        "controller = \"x\"\n[controllers.x]\nkind = \"ctc\"\nkp = -1.0\n",
        None,
    );
    let e = run_scenario(&s, RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("controllers.x") && e.contains("pd.kp"), "{e}");
    let (s, _) = common::scenario(
        "badkey",
        "controller = \"x\"\n[controllers.x]\nkind = \"ftismc\"\nlamda = 1.0\n",
        None,
    );
    let e = run_scenario(&s, RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("controllers.x") && e.contains("lamda"), "{e}");
    assert!(e.contains("badkey.toml:6:1:"), "the line of `lamda`: {e}");
    let (s, _) = common::scenario(
        "badkind",
        "controller = \"x\"\n[controllers.x]\nkind = \"lqr\"\n",
        None,
    );
    let e = run_scenario(&s, RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown controller kind \"lqr\""), "{e}");
    let (s, _) = common::scenario(
        "badpreset",
        "controller = \"x\"\n[controllers.x]\nkind = \"ftismc\"\npreset = \"fast\"\n",
        None,
    );
    let e = run_scenario(&s, RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown preset \"fast\""), "{e}");
    let (s, _) = common::scenario(
        "badref",
        "[reference]\nkind = \"circle\"\nradius = \"big\"\nrate = 0.1\n",
        None,
    );
    let e = run_scenario(&s, RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("reference") && e.contains("radius") || e.contains("invalid type"),
        "{e}"
    );
}

/// A 1e12 N disturbance throws the object ~1e21 m in the first period: the run stops as diverged,
/// saying the state is out of range, not blaming a singular Gᵀ S G (whose grasp offsets the
/// position's rounding erased).
#[test]
fn blown_up_state_is_reported_as_divergence() {
    let (s, _) = common::scenario(
        "blowup",
        "[disturbance]\nconstant = [1e12, 0.0, 0.0]\n",
        None,
    );
    let o = run_scenario(&s, RunOptions::default()).unwrap();
    assert!(!o.summary.ok);
    let reason = o.summary.reason.clone().unwrap();
    assert!(
        reason.contains("out of range") && reason.contains("diverged"),
        "{reason}"
    );
    assert!(!reason.contains("singular"), "{reason}");
    assert!(
        o.summary
            .events
            .iter()
            .any(|e| e.kind == EventKind::Divergence),
        "{:?}",
        o.summary.events
    );
}
