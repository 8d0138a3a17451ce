//! The controller seams of `Simulation`: a user's `JointController` (`Simulation::with_controller`)
//! and caller-given torques (`Simulation::step_with_torques`).
//!
//! - coop's own controller delegated to through the joint-level seam (a `CooperativeController`
//!   fed the measurement) reproduces the built-in run's physics, faults included;
//! - an `Err` from a user controller ends the run with its message;
//! - the torques a run commanded, fed back through `step_with_torques`, reproduce its states bit
//!   for bit, for every shipped controller, planar and spatial.
use std::path::Path;

use crate::common;
use crate::common::UserResult;

use coop_scenario::Scenario;
use coop_sim::{
    CooperativeController, EventKind, JointController, Measurement, SimError, Simulation, Summary,
};

/// The summary fields the plant and the metrics of the true state decide (not the controller's
/// wrench u, observer or sliding variable, which a joint-level controller does not have).
const PHYSICS: &[&str] = &[
    "duration_s",
    "control_steps",
    "plant_evaluations",
    "rms_error",
    "max_error",
    "rms_error_norm_position",
    "max_error_norm_position",
    "settling_time_s",
    "final_error",
    "final_error_norm_position",
    "theta_rms",
    "max_abs_joint_torque",
    "max_internal_force",
    "max_constraint_violation",
    "max_velocity_violation",
    "saturated_steps",
    "events",
    "ok",
    "reason",
];

/// Whether two JSON values agree, numbers to `rel` relative (exact when `rel` = 0).
fn close(a: &serde_json::Value, b: &serde_json::Value, rel: f64) -> bool {
    use serde_json::Value as V;
    match (a, b) {
        (V::Number(x), V::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            x == y || (x - y).abs() <= rel * x.abs().max(y.abs())
        }
        (V::Array(x), V::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| close(p, q, rel))
        }
        (V::Object(x), V::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, p)| y.get(k).is_some_and(|q| close(p, q, rel)))
        }
        _ => a == b,
    }
}

/// Asserts the physics fields of two summaries agree to `rel`.
fn assert_physics(what: &str, a: &Summary, b: &Summary, rel: f64) {
    let (a, b) = (
        serde_json::to_value(a).unwrap(),
        serde_json::to_value(b).unwrap(),
    );
    for k in PHYSICS {
        assert!(
            close(&a[k], &b[k], rel),
            "{what}: `{k}` differs: {} vs {}",
            a[k],
            b[k]
        );
    }
}

/// A shipped example's scenario file with a shorter duration.
fn shortened(example: &str, file: &str, duration: f64) -> Scenario {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(example)
        .join(file);
    let d = common::tmp(&format!("user-{example}-{file}"));
    let p = d.join("scenario.toml");
    std::fs::write(
        &p,
        format!(
            "include = {:?}\n[simulation]\nduration = {duration}\n",
            src.display().to_string()
        ),
    )
    .unwrap();
    Scenario::load(&p, None).unwrap()
}

/// dual_two_link's CTC with an actuator fault from 0.3 s, URDF torque limits, a two-period
/// measurement delay and seeded encoder and object sensor noise.
fn faulty(duration: f64) -> Scenario {
    let body = format!(
        "[simulation]\nduration = {duration}\n[faults]\ntorque_limit = \"urdf\"\ndelay = 0.002\n\
         joint_noise = {{ position_std = 1e-5, velocity_std = 1e-3, seed = 3 }}\n\
         sensor_noise = {{ position_std = [1e-5, 1e-5, 1e-5], velocity_std = [1e-3, 1e-3, 1e-3], seed = 4 }}\n\
         [[faults.actuator]]\narm = \"left\"\njoint = 1\nkind = \"effectiveness\"\n\
         effectiveness = 0.5\nfrom = 0.3\n"
    );
    common::scenario(&format!("user-faulty-{duration}"), &body, Some("ctc")).0
}

/// The states of a run, flat per step.
fn states(sim: &Simulation) -> Vec<f64> {
    [
        sim.joint_positions(),
        sim.joint_velocities(),
        sim.object_pose(),
        sim.object_velocity(),
        sim.applied_torques(),
    ]
    .concat()
}

#[test]
fn coops_controller_through_the_joint_seam_reproduces_the_built_in_run() {
    for (example, file) in [
        ("dual_two_link", "ctc.toml"),
        ("dual_two_link", "pd_g.toml"),
        ("dual_two_link", "faulty"),
        ("dual_arm_spatial", "ctc.toml"),
    ] {
        let s = if file == "faulty" {
            faulty(1.0)
        } else {
            shortened(example, file, 1.0)
        };
        let mut a = Simulation::new(&s).unwrap();
        a.run().unwrap();
        let ctl = CooperativeController::new(&s).unwrap();
        let mut b = Simulation::with_controller(&s, Box::new(ctl)).unwrap();
        b.run().unwrap();
        let (sa, sb) = (a.summary(), b.summary());
        assert!(sa.ok, "{example}/{file}: {:?}", sa.reason);
        assert_eq!(sb.controller_kind, "user");
        assert_physics(&format!("{example}/{file}"), &sa, &sb, 1e-9);
        assert_eq!(states(&a), states(&b), "{example}/{file}: final states");
    }
}

/// Zero torques until `fail_at`, then an error.
struct Failing {
    fail_at: f64,
}

impl JointController for Failing {
    fn step(&mut self, m: &Measurement<'_>, tau: &mut [f64]) -> UserResult {
        assert_eq!((m.q.len(), m.qd.len(), tau.len()), (4, 4, 4));
        assert_eq!((m.object_pose.len(), m.object_velocity.len()), (3, 3));
        if m.t >= self.fail_at {
            return Err(format!("gave up at t = {}", m.t).into());
        }
        tau.fill(0.0);
        Ok(())
    }
}

#[test]
fn an_error_from_a_user_controller_ends_the_run_with_its_message() {
    let s = shortened("dual_two_link", "ctc.toml", 1.0);
    let mut sim = Simulation::with_controller(&s, Box::new(Failing { fail_at: 0.05 })).unwrap();
    let err = sim.run().unwrap_err();
    assert!(matches!(err, SimError::Stopped { .. }), "{err}");
    let summary = sim.summary();
    assert!(!summary.ok);
    assert_eq!(summary.reason.as_deref(), Some("gave up at t = 0.05"));
    let last = summary.events.last().unwrap();
    assert_eq!(
        (last.kind, last.message.as_str()),
        (EventKind::Controller, "gave up at t = 0.05")
    );
    assert_eq!(summary.control_steps, 50);
}

/// Constant torques, far past the limits `faults.torque_limit` sets.
struct Constant(f64);

impl JointController for Constant {
    fn step(&mut self, _m: &Measurement<'_>, tau: &mut [f64]) -> UserResult {
        tau.fill(self.0);
        Ok(())
    }
}

#[test]
fn torque_limits_act_on_a_user_controllers_torques() {
    let (s, _) = common::scenario(
        "user-limits",
        "[simulation]\nduration = 0.01\n[faults]\ntorque_limit = 5.0\n",
        Some("ctc"),
    );
    let mut sim = Simulation::with_controller(&s, Box::new(Constant(50.0))).unwrap();
    sim.step().unwrap();
    assert!(sim.commanded_torques().iter().all(|&v| v == 50.0));
    assert!(sim.applied_torques().iter().all(|&v| v == 5.0));
    assert_eq!(sim.summary().saturated_steps, 1);
}

/// Runs `s` with its controller, then replays the commanded torques into a fresh simulation.
fn replay(what: &str, s: &Scenario) {
    let mut a = Simulation::new(s).unwrap();
    let (mut torques, mut traj_a) = (Vec::new(), Vec::new());
    while !a.finished() {
        a.step().unwrap();
        torques.push(a.commanded_torques().to_vec());
        traj_a.push(states(&a));
    }
    let mut b = Simulation::new(s).unwrap();
    for (k, tau) in torques.iter().enumerate() {
        b.step_with_torques(tau).unwrap();
        let sb = states(&b);
        // Bit for bit: compare the bits, so that a NaN would not pass as equal to itself either.
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&traj_a[k]), bits(&sb), "{what}: step {k}");
    }
    assert!(b.finished());
    assert_physics(what, &a.summary(), &b.summary(), 0.0);
}

#[test]
fn step_with_torques_replays_a_run_bit_for_bit() {
    for controller in ["ftismc_paper", "ftismc_tuned", "ctc", "pd_g"] {
        let (s, _) = common::scenario(
            &format!("replay-{controller}"),
            "[simulation]\nduration = 0.5\n",
            Some(controller),
        );
        replay(controller, &s);
    }
    replay("faulty", &faulty(0.5));
    for file in ["ftismc.toml", "ctc.toml", "pd_g.toml"] {
        replay(file, &shortened("dual_arm_spatial", file, 0.3));
    }
}

#[test]
fn step_with_torques_refuses_bad_torques() {
    let (s, _) = common::scenario("replay-bad", "[simulation]\nduration = 0.01\n", Some("ctc"));
    let mut sim = Simulation::new(&s).unwrap();
    let e = sim.step_with_torques(&[0.0; 3]).unwrap_err().to_string();
    assert!(
        e.contains("tau has 3 entries") && e.contains("4 joints"),
        "{e}"
    );
    let e = sim
        .step_with_torques(&[0.0, f64::NAN, 0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("tau[1] is not finite"), "{e}");
    assert_eq!(sim.steps().0, 0);
    sim.step_with_torques(&[0.0; 4]).unwrap();
    assert_eq!(sim.steps().0, 1);
}

/// A joint PD law that logs its own signals: the two spring torques of the left arm.
struct Logged {
    q0: Vec<f64>,
    values: [f64; 2],
}

impl JointController for Logged {
    fn step(&mut self, m: &Measurement<'_>, tau: &mut [f64]) -> UserResult {
        for (i, t) in tau.iter_mut().enumerate() {
            *t = 50.0 * (self.q0[i] - m.q[i]) - 5.0 * m.qd[i];
        }
        self.values = [tau[0], tau[1]];
        Ok(())
    }
    fn signal_names(&self) -> Vec<String> {
        vec!["tau_left_0".into(), "tau_left_1".into()]
    }
    fn signals(&self) -> &[f64] {
        &self.values
    }
}

#[test]
fn a_user_controllers_signals_are_logged_under_its_names() {
    let (s, dir) = common::scenario(
        "user-signals",
        "[simulation]\nduration = 0.05\n",
        Some("ctc"),
    );
    let q0 = Simulation::new(&s).unwrap().joint_positions().to_vec();
    let ctl = Logged {
        q0,
        values: [0.0; 2],
    };
    let mut sim = Simulation::with_controller(&s, Box::new(ctl)).unwrap();
    assert_eq!(sim.controller_signal_names(), ["tau_left_0", "tau_left_1"]);
    let path = dir.join("run.mcap");
    let sink = coop_runs::McapSink::create(&path, &sim, 1000.0).unwrap();
    sim.add_sink(Box::new(sink));
    let mut commanded = Vec::new();
    while !sim.finished() {
        sim.step().unwrap();
        commanded.push(sim.commanded_torques()[..2].to_vec());
    }
    sim.finish().unwrap();
    let log = coop_log::read(&path).unwrap();
    let msgs = log.messages(coop_runs::CONTROLLER_SIGNALS_TOPIC).unwrap();
    // Steps 0 … 49 and the final sample.
    assert_eq!(msgs.len(), 51);
    for (k, m) in msgs.iter().take(50).enumerate() {
        let v = &m.value;
        let got = [
            v["tau_left_0"].as_f64().unwrap(),
            v["tau_left_1"].as_f64().unwrap(),
        ];
        for j in 0..2 {
            assert!(
                (got[j] - commanded[k][j]).abs() <= 1e-9 * commanded[k][j].abs().max(1.0),
                "step {k}: {got:?} vs {:?}",
                commanded[k]
            );
        }
    }
    // coop's own controllers declare none: their logs have no such channel.
    let mut sim = Simulation::new(&s).unwrap();
    assert!(sim.controller_signal_names().is_empty());
    let path = dir.join("builtin.mcap");
    let sink = coop_runs::McapSink::create(&path, &sim, 1000.0).unwrap();
    sim.add_sink(Box::new(sink));
    sim.run().unwrap();
    sim.finish().unwrap();
    let log = coop_log::read(&path).unwrap();
    assert!(log.channel(coop_runs::CONTROLLER_SIGNALS_TOPIC).is_none());
}
