//! The library step API: `Simulation` stepped by hand gives the summary `run_scenario` (and so
//! `coop run`) gives, and `CooperativeController` fed the simulator's joint states commands the
//! simulator's torques.
use crate::common;

use coop_scenario::Scenario;
use coop_sim::{CooperativeController, Simulation, TraceSink};

/// Every summary field but the timing ones, as JSON.
fn physics(s: &coop_sim::Summary) -> serde_json::Value {
    let mut v = serde_json::to_value(s).unwrap();
    let m = v.as_object_mut().unwrap();
    for k in ["wall_time_s", "realtime_factor", "mcap", "mcap_messages"] {
        m.remove(k);
    }
    v
}

fn example(file: &str, duration: f64) -> Scenario {
    let (s, _) = common::scenario(
        &format!("step-{file}-{duration}"),
        &format!("[simulation]\nduration = {duration}\n"),
        Some(file),
    );
    s
}

#[test]
fn stepping_by_hand_gives_the_run_summary() {
    for controller in ["ctc", "pd_g", "ftismc_tuned"] {
        let s = example(controller, 2.0);
        let mut sim = Simulation::new(&s).unwrap();
        let mut steps = 0u64;
        while !sim.finished() {
            let t = sim.time();
            assert_eq!(t, steps as f64 * s.simulation.control_period);
            assert_eq!(sim.joint_positions().len(), 4);
            assert_eq!(sim.joint_velocities().len(), 4);
            sim.step().unwrap();
            assert_eq!(sim.commanded_torques().len(), 4);
            steps += 1;
        }
        assert_eq!(steps, 2000);
        let by_hand = sim.summary();
        let whole = coop_runs::run_scenario(&s, Default::default())
            .unwrap()
            .summary;
        assert!(by_hand.ok, "{controller}: {:?}", by_hand.reason);
        assert_eq!(physics(&by_hand), physics(&whole), "{controller}");
        // Stepping past the end is an error, not a silent no-op.
        assert!(sim.step().is_err());
    }
}

#[test]
fn sinks_do_not_change_the_physics() {
    let s = example("ftismc_tuned", 0.5);
    let dir = common::tmp("sinks-physics");
    let plain = coop_runs::run_scenario(&s, Default::default()).unwrap();
    let logged = coop_runs::run_scenario(
        &s,
        coop_runs::RunOptions {
            out_dir: Some(dir.clone()),
            log_rate: Some(1000.0),
            keep_trace: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(physics(&plain.summary), physics(&logged.summary));
    // The trace holds the control steps; the log them and the final state at T.
    let steps = (s.simulation.duration / s.simulation.control_period).round() as u64;
    assert_eq!(logged.trace.unwrap().t.len() as u64, steps);
    let log = coop_log::read(dir.join("run.mcap")).unwrap();
    assert!(log.is_complete());
    assert_eq!(log.message_counts()["/object/pose"], steps + 1);
    // A trace sink attached by hand and taken back.
    let mut sim = Simulation::new(&s).unwrap();
    let id = sim.add_sink(Box::new(TraceSink::default()));
    sim.step().unwrap();
    // Read in place while attached (and only as its own type).
    assert_eq!(sim.sink::<TraceSink>(id).unwrap().trace.t.len(), 1);
    assert!(sim.sink::<coop_runs::McapSink>(id).is_none());
    sim.run().unwrap();
    assert_eq!(sim.sink::<TraceSink>(id).unwrap().trace.t.len(), 500);
    let tr = sim.remove_sink::<TraceSink>(id).unwrap().trace;
    assert_eq!(tr.q.len(), 500);
    assert!(sim.remove_sink::<TraceSink>(id).is_none(), "taken once");
    assert!(sim.sink::<TraceSink>(id).is_none(), "gone");
}

/// Largest |a − b| / max(1, |b|) over the entries.
fn rel(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / y.abs().max(1.0))
        .fold(0.0, f64::max)
}

/// Steps the simulator; feeds its joint states to a CooperativeController and returns the largest
/// relative torque difference over the run (joint states only, and with the true object state).
fn controller_vs_simulator(s: &Scenario) -> (f64, f64) {
    let mut sim = Simulation::new(s).unwrap();
    let mut ctl = CooperativeController::new(s).unwrap();
    let mut with_object = CooperativeController::new(s).unwrap();
    let (mut worst, mut worst_obj) = (0.0f64, 0.0f64);
    while !sim.finished() {
        let (t, q, qd) = (
            sim.time(),
            sim.joint_positions().to_vec(),
            sim.joint_velocities().to_vec(),
        );
        let (pose, v) = (sim.object_pose().to_vec(), sim.object_velocity().to_vec());
        let tau = ctl.step(t, &q, &qd).unwrap().to_vec();
        let tau_obj = with_object
            .step_with_object(t, &q, &qd, &pose, &v)
            .unwrap()
            .to_vec();
        sim.step().unwrap();
        worst = worst.max(rel(&tau, sim.commanded_torques()));
        worst_obj = worst_obj.max(rel(&tau_obj, sim.commanded_torques()));
    }
    (worst, worst_obj)
}

#[test]
fn controller_commands_the_simulators_torques() {
    // The smooth controllers to 1e-9 from the arms' forward kinematics alone; with the object
    // state given, every controller exactly.
    for controller in ["ctc", "pd_g"] {
        let (fk, obj) = controller_vs_simulator(&example(controller, 1.0));
        eprintln!("{controller}: from joints {fk:.2e}, with the object state {obj:.2e}");
        assert!(fk <= 1e-9, "{controller}: {fk:e}");
        assert_eq!(obj, 0.0, "{controller}");
    }
    let (fk, obj) = controller_vs_simulator(&example("ftismc_tuned", 1.0));
    eprintln!("ftismc_tuned: from joints {fk:.2e}, with the object state {obj:.2e}");
    assert_eq!(obj, 0.0);
    // FTISMC's fractional powers |x|^γ (γ < 1) amplify the ~1e-13 estimation difference near
    // x = 0: measured 3.1e-5 relative over the first second (docs/library.md).
    assert!(fk <= 1e-4, "ftismc_tuned: {fk:e}");
}

#[test]
fn spatial_controller_matches_the_simulator() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/dual_arm_spatial/ctc.toml");
    let mut s = Scenario::load(&p, None).unwrap();
    s.simulation.duration = 0.2;
    let (fk, obj) = controller_vs_simulator(&s);
    eprintln!("dual_arm_spatial ctc: from joints {fk:.2e}, with the object state {obj:.2e}");
    assert!(fk <= 1e-9, "{fk:e}");
    assert_eq!(obj, 0.0);
}

#[test]
fn controller_refuses_bad_input() {
    let s = example("ctc", 0.1);
    let mut ctl = CooperativeController::new(&s).unwrap();
    assert_eq!((ctl.dof(), ctl.object_dim()), (4, 3));
    let e = ctl.step(0.0, &[0.0; 3], &[0.0; 4]).unwrap_err().to_string();
    assert!(e.contains("q has length 3, expected 4"), "{e}");
    let e = ctl
        .step(0.0, &[0.1, f64::NAN, 0.0, 0.0], &[0.0; 4])
        .unwrap_err()
        .to_string();
    assert!(e.contains("q[1] is not finite"), "{e}");
    let e = ctl
        .step_with_object(0.0, &[0.0; 4], &[0.0; 4], &[0.0; 2], &[0.0; 3])
        .unwrap_err()
        .to_string();
    assert!(e.contains("object pose has length 2, expected 3"), "{e}");
}

#[test]
fn one_point_grasp_is_refused() {
    // One planar arm holding the cube at a point: the pose has a free rotation about the point.
    let arm = common::two_link_arm(
        "left",
        "../../robots/two_link.urdf",
        -0.375,
        "[0.5, -1.0]",
        "",
    );
    let (s, _) = common::scenario(
        "unobservable",
        &format!("[simulation]\nduration = 0.1\n{arm}"),
        Some("ctc"),
    );
    let mut s = s;
    let ex = common::example_dir();
    for a in &mut s.arms {
        a.urdf = ex.join("../../robots/two_link.urdf");
    }
    // Such grasps do not determine the object's motion (rank G < d): refused when the controller
    // is built, with the reason, so the estimate from the joints never runs unobservable.
    let e = CooperativeController::new(&s)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("the grasps do not determine the object's motion") && e.contains("rank 2 < 3"),
        "{e}"
    );
}

#[test]
fn no_step_after_finish() {
    let s = example("ctc", 0.1);
    let mut sim = Simulation::new(&s).unwrap();
    sim.step().unwrap();
    let summary = sim.finish().unwrap();
    assert_eq!(summary.control_steps, 1);
    let e = sim.step().unwrap_err().to_string();
    assert!(e.contains("was finished"), "{e}");
    assert_eq!(sim.steps().0, 1);
    assert_eq!(sim.summary().control_steps, 1);
}

/// The samples logged at `rate` Hz over a complete run of N control steps, by the documented rule
/// (docs/mcap.md): the steps k = 0, e, 2e, … below N (e = the log interval), and the final state.
fn logged_samples(s: &Scenario, rate: f64) -> u64 {
    let dt = s.simulation.control_period;
    let n = (s.simulation.duration / dt).round() as u64;
    let e = coop_sim::log_interval(rate, dt);
    n.div_ceil(e) + 1
}

#[test]
fn the_log_ends_with_the_final_state() {
    // T = 0.5 s on the 100-Hz grid (T logged once), and T = 0.505 s off it (the grid's last
    // sample at 0.5 s, then T); with and without the frame transforms.
    for (duration, frames) in [(0.5f64, true), (0.505, false)] {
        let (s, _) = common::scenario(
            &format!("final-{duration}"),
            &format!(
                "[simulation]\nduration = {duration}\n[logging]\nrate = 100\nframe_transforms = {frames}\n"
            ),
            Some("ftismc_tuned"),
        );
        let dir = common::tmp(&format!("final-out-{duration}"));
        let run = coop_runs::run_scenario(
            &s,
            coop_runs::RunOptions {
                out_dir: Some(dir.clone()),
                ..Default::default()
            },
        )
        .unwrap();
        assert!(run.summary.ok, "{:?}", run.summary.reason);
        let mut sim = Simulation::new(&s).unwrap();
        sim.run().unwrap();
        let t_ns = (duration * 1e9).round() as u64;
        assert_eq!(sim.time(), s.simulation.duration);
        let log = coop_log::read(dir.join("run.mcap")).unwrap();
        let counts = log.message_counts();
        let want = logged_samples(&s, 100.0);
        for topic in [
            "/object/pose",
            "/object/velocity",
            "/reference",
            "/tracking_error",
            "/control/wrench",
            "/control/sigma",
            "/observer/theta",
            "/observer/theta_lumped",
            "/arms/left/joint_state",
            "/arms/right/joint_state",
            "/grasp/forces",
            "/grasp/internal_forces",
        ] {
            assert_eq!(counts.get(topic), Some(&want), "{topic}: {counts:?}");
            let msgs = log.messages(topic).unwrap();
            let times: Vec<u64> = msgs.iter().map(|m| m.log_time).collect();
            assert_eq!(times.last(), Some(&t_ns), "{topic}");
            assert!(times.windows(2).all(|w| w[0] < w[1]), "{topic}: {times:?}");
        }
        let tf = counts.get("/tf").copied().unwrap_or(0);
        assert_eq!(tf, if frames { want } else { 0 });
        if frames {
            let last = log.messages("/tf").unwrap().pop().unwrap();
            assert_eq!(last.log_time, t_ns);
        }
        // The last pose logged is the state the stepped simulation ends in, bit for bit.
        let last = log.messages("/object/pose").unwrap().pop().unwrap().value;
        let logged: Vec<f64> = ["x", "y", "theta"]
            .iter()
            .map(|k| last[*k].as_f64().unwrap())
            .collect();
        assert_eq!(logged, sim.object_pose(), "T = {duration}");
        let mut q = Vec::new();
        for arm in ["left", "right"] {
            let topic = format!("/arms/{arm}/joint_state");
            let ch = log.channels().iter().find(|c| c.topic == topic).unwrap();
            let js = log.messages(&topic).unwrap().pop().unwrap().value;
            for j in ch.metadata["joints"].split(',') {
                q.push(js["position"][j].as_f64().unwrap());
            }
        }
        assert_eq!(q, sim.joint_positions());
        // The embedded summary counts the final sample too.
        let embedded: serde_json::Value =
            serde_json::from_slice(&log.attachment("summary.json").unwrap().data).unwrap();
        assert_eq!(embedded["mcap_messages"], counts.values().sum::<u64>());
        assert_eq!(embedded["mcap_messages"], run.summary.mcap_messages);
    }
}
