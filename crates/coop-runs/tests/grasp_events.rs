//! Grasp events at run time (`[[grasp_events]]`): the three-arm handover of
//! examples/three_arm_planar/handover.toml (arm c lets go at 1 s, retreats, takes hold again at
//! 2.5 s) records its events at their times, applies no force through the released arm, keeps
//! tracking while two arms carry, and holds with all three afterwards; a grasp out of reach is a
//! `grasp_failed` event; bad event lists are refused with the file, the event and the key; a
//! resumed run stays bit for bit.
use std::path::{Path, PathBuf};

use coop_scenario::{LoadOptions, Override, Scenario};
use coop_sim::{EventKind, Simulation, Sink, StepView};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn handover(sets: &[&str]) -> Scenario {
    let file = root().join("examples/three_arm_planar/handover.toml");
    let all: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let options = LoadOptions {
        sets: &all,
        ..LoadOptions::default()
    };
    Scenario::load_with(&file, &options).unwrap()
}

/// Per step: t, ‖e_p‖, |e_θ|, arm c's grasp force (its three rows), the largest constraint
/// violation and whether every number of the state is finite.
#[derive(Default)]
struct Record {
    rows: Vec<(f64, f64, f64, [f64; 3], f64, bool)>,
}

impl Sink for Record {
    fn record(&mut self, s: &StepView<'_>) -> Result<(), coop_sim::SimError> {
        let f = &s.grasp_forces[6..9];
        let finite =
            s.q.iter()
                .chain(s.qd)
                .chain(s.pose)
                .chain(s.torques)
                .all(|v| v.is_finite());
        self.rows.push((
            s.t,
            (s.error[0] * s.error[0] + s.error[1] * s.error[1]).sqrt(),
            s.error[2].abs(),
            [f[0], f[1], f[2]],
            s.constraint_violation,
            finite,
        ));
        Ok(())
    }
}

fn max_in(
    r: &Record,
    from: f64,
    to: f64,
    pick: impl Fn(&(f64, f64, f64, [f64; 3], f64, bool)) -> f64,
) -> f64 {
    r.rows
        .iter()
        .filter(|row| row.0 >= from && row.0 < to)
        .map(pick)
        .fold(0.0, f64::max)
}

#[test]
fn the_three_arm_handover_releases_carries_and_regrasps() {
    let s = handover(&[]);
    let mut sim = Simulation::new(&s).unwrap();
    let id = sim.add_sink(Box::<Record>::default());
    sim.run().unwrap();
    let summary = sim.finish().unwrap();
    let rec = sim.remove_sink::<Record>(id).unwrap();
    assert!(summary.ok, "{:?}", summary.reason);
    let ev: Vec<_> = summary
        .events
        .iter()
        .filter(|e| {
            matches!(
                e.kind,
                EventKind::Release | EventKind::Grasp | EventKind::GraspFailed
            )
        })
        .collect();
    assert_eq!(ev.len(), 2, "{ev:?}");
    assert_eq!((ev[0].kind, ev[0].t), (EventKind::Release, 1.0));
    assert_eq!(ev[1].kind, EventKind::Grasp);
    assert!((ev[1].t - 2.5).abs() < 1e-9, "{}", ev[1].t);
    assert!(rec.rows.iter().all(|r| r.5), "a non-finite state");
    // While released, arm c applies no force on the plate (the plant's λ_c = 0 exactly).
    let fc = max_in(&rec, 1.0, 2.5, |r| {
        r.3.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    });
    assert_eq!(fc, 0.0, "released arm's grasp force");
    // ... and it does before and after.
    assert!(max_in(&rec, 0.5, 1.0, |r| r.3[1].abs()) > 1.0);
    assert!(max_in(&rec, 2.6, 4.0, |r| r.3[1].abs()) > 1.0);
    // Tracking: before, while two carry, after (position m, angle rad).
    let before = max_in(&rec, 0.5, 1.0, |r| r.1);
    let during = max_in(&rec, 1.0, 2.5, |r| r.1);
    let after = max_in(&rec, 2.5, 4.0, |r| r.1);
    let during_th = max_in(&rec, 1.0, 2.5, |r| r.2);
    let after_th = max_in(&rec, 2.5, 4.0, |r| r.2);
    eprintln!(
        "max ‖e_p‖ before {before:.3e}, during {during:.3e}, after {after:.3e} m; \
         max |e_θ| during {during_th:.3e}, after {after_th:.3e} rad"
    );
    assert!(during < 1e-4 && after < 1e-4, "{during} {after}");
    assert!(
        during_th < 1e-3 && after_th < 1e-3,
        "{during_th} {after_th}"
    );
    // All three hold afterwards: the grasp constraints stay satisfied.
    let viol = max_in(&rec, 2.5, 4.0, |r| r.4);
    assert!(viol < 1e-9, "constraint violation after the grasp {viol}");
}

#[test]
fn a_grasp_out_of_tolerance_fails_and_the_arm_stays_free() {
    // The tip arrives within about half a millimetre of its target; a tolerance of 1 µm refuses it.
    let s = handover(&["simulation.duration=3.0"]);
    let mut s = s;
    s.grasp_events[1].tolerance = Some(1e-6);
    let mut sim = Simulation::new(&s).unwrap();
    let id = sim.add_sink(Box::<Record>::default());
    sim.run().unwrap();
    let summary = sim.finish().unwrap();
    let rec = sim.remove_sink::<Record>(id).unwrap();
    let ev: Vec<_> = summary
        .events
        .iter()
        .filter(|e| {
            matches!(
                e.kind,
                EventKind::Release | EventKind::Grasp | EventKind::GraspFailed
            )
        })
        .collect();
    assert_eq!(ev.len(), 2, "{ev:?}");
    assert_eq!(ev[1].kind, EventKind::GraspFailed);
    assert!(
        ev[1].message.contains("tolerance 0.000001 m"),
        "{}",
        ev[1].message
    );
    // The arm stays free: no force through it after the failed grasp either.
    let fc = max_in(&rec, 1.0, 3.0, |r| {
        r.3.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    });
    assert_eq!(fc, 0.0);
    assert!(summary.ok, "{:?}", summary.reason);
}

#[test]
fn bad_grasp_events_are_refused_naming_the_event_and_key() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-grasp-events-bad");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let common = root().join("examples/three_arm_planar/common.toml");
    let cases = [
        (
            "at = 9.0\narm = \"c\"\naction = \"release\"",
            "grasp_events[0].at",
        ),
        (
            "at = 1.0\narm = \"z\"\naction = \"release\"",
            "grasp_events[0].arm",
        ),
        (
            "at = 1.0\narm = \"c\"\naction = \"grasp\"",
            "grasp_events[0].action",
        ),
        (
            "at = 1.0\narm = \"c\"\naction = \"release\"\nframe = \"a\"",
            "grasp_events[0].frame",
        ),
        (
            "at = 1.0\narm = \"c\"\naction = \"release\"\napproach = -1.0",
            "grasp_events[0].approach",
        ),
    ];
    for (k, (body, key)) in cases.iter().enumerate() {
        let f = dir.join(format!("bad{k}.toml"));
        std::fs::write(
            &f,
            format!(
                "include = \"{}\"\n[simulation]\nduration = 4.0\n[[grasp_events]]\n{body}\n",
                common.display()
            ),
        )
        .unwrap();
        let e = Scenario::load(&f, None).unwrap_err().to_string();
        assert!(e.contains(key), "{body}: {e}");
        assert!(e.contains(&format!("bad{k}.toml")), "{e}");
    }
    // Releasing every arm that holds is refused (the object would fall).
    let f = dir.join("all.toml");
    let mut text = format!(
        "include = \"{}\"\n[simulation]\nduration = 4.0\n",
        common.display()
    );
    for (i, a) in ["a", "b", "c"].iter().enumerate() {
        text += &format!(
            "[[grasp_events]]\nat = {}.5\narm = \"{a}\"\naction = \"release\"\n",
            i
        );
    }
    std::fs::write(&f, text).unwrap();
    let e = Scenario::load(&f, None).unwrap_err().to_string();
    assert!(e.contains("grasp_events[2].action"), "{e}");
    // The reduced plant cannot let go.
    let e = Scenario::load_with(
        root().join("examples/three_arm_planar/handover.toml"),
        &LoadOptions {
            sets: &[Override::parse("simulation.plant=\"reduced\"").unwrap()],
            ..LoadOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("grasp_events") && e.contains("constrained"),
        "{e}"
    );
    // An event after the last control step's start would never happen.
    let mut s = handover(&[]);
    s.grasp_events[1].at = 3.9996;
    let e = coop_sim::validate::scenario_values(&s)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("grasp_events[1].at") && e.contains("3.999"),
        "{e}"
    );
    // The controller alone and a user's joint-level controller cannot release a grasp.
    let s = handover(&[]);
    let e = coop_sim::CooperativeController::new(&s)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("grasp_events"), "{e}");
    let e = Simulation::with_controller(&s, Box::new(Zero))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("grasp_events") && e.contains("user"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A user joint-level controller commanding zero torques.
struct Zero;

impl coop_sim::JointController for Zero {
    fn step(
        &mut self,
        _m: &coop_sim::Measurement<'_>,
        tau: &mut [f64],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        tau.fill(0.0);
        Ok(())
    }
}

#[test]
fn a_handover_resumed_from_a_snapshot_stays_bit_for_bit() {
    let s = handover(&["simulation.duration=3.0"]);
    let mut whole = Simulation::new(&s).unwrap();
    whole.run().unwrap();
    // Snapshots while released (1.6 s) and before the release (0.5 s).
    for at in [500u64, 1600] {
        let mut first = Simulation::new(&s).unwrap();
        for _ in 0..at {
            first.step().unwrap();
        }
        let state = first.state().unwrap();
        let json = serde_json::to_string(&state).unwrap();
        let state: coop_sim::SimState = serde_json::from_str(&json).unwrap();
        let mut resumed = Simulation::new(&s).unwrap();
        resumed.set_state(&state).unwrap();
        resumed.run().unwrap();
        assert_eq!(
            resumed.joint_positions(),
            whole.joint_positions(),
            "from step {at}"
        );
        assert_eq!(resumed.object_pose(), whole.object_pose(), "from step {at}");
        assert_eq!(
            resumed.applied_torques(),
            whole.applied_torques(),
            "from step {at}"
        );
    }
}

/// A handover to another grasp frame (`frame`): arm c lets go of its vertex and takes hold of a
/// frame at the middle of the plate's lower edge (an object file with one grasp more), then all
/// three carry.
#[test]
fn a_released_arm_grasps_another_frame() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-grasp-events-frame");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let plate = std::fs::read_to_string(root().join("objects/triangle_plate.toml")).unwrap();
    // Lower edge's middle, 0.05 m below the centre; x axis up, to the centre.
    let object = dir.join("plate_c2.toml");
    std::fs::write(
        &object,
        format!("{plate}\n[grasps.c2]\nposition = [0.0, -0.05]\nangle = 1.5707963267948966\n"),
    )
    .unwrap();
    let mut s = handover(&[]);
    s.object.file = object;
    s.grasp_events[1].frame = Some("c2".into());
    let mut sim = Simulation::new(&s).unwrap();
    let id = sim.add_sink(Box::<Record>::default());
    sim.run().unwrap();
    let summary = sim.finish().unwrap();
    let rec = sim.remove_sink::<Record>(id).unwrap();
    assert!(summary.ok, "{:?}", summary.reason);
    let grasp = summary
        .events
        .iter()
        .find(|e| e.kind == EventKind::Grasp)
        .unwrap_or_else(|| panic!("{:?}", summary.events));
    eprintln!("{}", grasp.message);
    assert!(grasp.message.contains("`c2`"), "{}", grasp.message);
    // The new grasp frame is where the tip was: 5 cm from the vertex (object frame).
    let frame = sim.system().grasp_frames()[2];
    let p = frame.translation.vector;
    assert!((p.x.powi(2) + (p.y + 0.05).powi(2)).sqrt() < 5e-3, "{p}");
    let after = max_in(&rec, 2.5, 4.0, |r| r.1);
    let viol = max_in(&rec, 2.5, 4.0, |r| r.4);
    eprintln!("after the grasp at c2: max ‖e_p‖ {after:.3e} m, constraint violation {viol:.3e}");
    assert!(after < 1e-4 && viol < 1e-9, "{after} {viol}");
    assert!(
        max_in(&rec, 2.6, 4.0, |r| r.3[1].abs()) > 0.1,
        "c carries again"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
