//! State snapshots (`Simulation::state` / `set_state`): run A to the end; run B to T/2, take
//! its state, send it through serde_json and restore it into a fresh `Simulation` of the same
//! scenario, run that to the end: its summary equals A's bit for bit, for every shipped
//! controller and for faults, delay, noise, disturbances, the adaptive integrator, the reduced
//! plant, joint stops, slips, contact grasps that hold, slip and drop, a spatial scenario and a
//! user controller with a state. A state of
//! another scenario is refused, and so is the snapshot of a controller that cannot save one.
use std::path::Path;

use crate::common;
use crate::common::UserResult;

use coop_scenario::Scenario;
use coop_sim::{JointController, Measurement, SimState, Simulation, Summary};

/// The summary as JSON text without the timing fields: serde_json prints every f64 so that it
/// reads back to the same bits (the workspace enables `float_roundtrip`), so equal texts are
/// equal bits.
fn physics(s: &Summary) -> String {
    let mut v = serde_json::to_value(s).unwrap();
    let m = v.as_object_mut().unwrap();
    // max_qp_solve_us is wall clock too.
    for k in [
        "wall_time_s",
        "realtime_factor",
        "mcap",
        "mcap_messages",
        "max_qp_solve_us",
    ] {
        m.remove(k);
    }
    serde_json::to_string(&v).unwrap()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn dual(name: &str, controller: &str, body: &str) -> Scenario {
    common::scenario(&format!("snap-{name}"), body, Some(controller)).0
}

fn load(file: &Path, controller: Option<&str>, duration: f64) -> Scenario {
    let mut s = Scenario::load(file, controller).unwrap();
    s.simulation.duration = duration;
    s
}

/// The state of `s`'s run at T/2, sent through serde_json.
fn state_at_half(mut sim: Simulation) -> SimState {
    let (_, steps) = sim.steps();
    while sim.steps().0 < steps / 2 {
        sim.step().unwrap();
    }
    let state = sim.state().unwrap();
    assert_eq!(state.steps_taken(), steps / 2);
    let text = serde_json::to_string(&state).unwrap();
    let back: SimState = serde_json::from_str(&text).unwrap();
    assert_eq!(back, state, "the serde_json round trip changed the state");
    back
}

/// Runs `make()` straight to the end and from a restored state at T/2; asserts the two agree bit
/// for bit and returns the straight run's summary and the state.
fn resume_equals_straight(
    label: &str,
    make: impl Fn() -> Simulation,
) -> (Summary, SimState, Simulation) {
    let (straight, state, a) = resume_equals_straight_any(label, make);
    assert!(straight.ok, "{label}: {:?}", straight.reason);
    assert!(a.finished(), "{label}");
    (straight, state, a)
}

/// [`resume_equals_straight`] of a run that may end ok = false after T/2 (a dropped object):
/// both runs end alike (the same error from `run`, or none).
fn resume_equals_straight_any(
    label: &str,
    make: impl Fn() -> Simulation,
) -> (Summary, SimState, Simulation) {
    let mut a = make();
    let run_a = a.run().map_err(|e| e.to_string());
    let straight = a.summary();
    let state = state_at_half(make());
    let mut c = make();
    c.set_state(&state).unwrap();
    assert_eq!(c.steps().0, state.steps_taken());
    let run_c = c.run().map_err(|e| e.to_string());
    assert_eq!(run_c, run_a, "{label}");
    let resumed = c.summary();
    assert_eq!(physics(&resumed), physics(&straight), "{label}");
    assert_eq!(
        bits(c.joint_positions()),
        bits(a.joint_positions()),
        "{label}"
    );
    assert_eq!(
        bits(c.joint_velocities()),
        bits(a.joint_velocities()),
        "{label}"
    );
    assert_eq!(bits(c.object_pose()), bits(a.object_pose()), "{label}");
    assert_eq!(
        bits(c.applied_torques()),
        bits(a.applied_torques()),
        "{label}"
    );
    eprintln!(
        "{label}: resumed at step {} of {}: summary equal bit for bit",
        state.steps_taken(),
        straight.control_steps
    );
    (straight, state, a)
}

fn builtin(s: &Scenario, label: &str) -> (Summary, SimState) {
    let (summary, state, _) = resume_equals_straight(label, || Simulation::new(s).unwrap());
    (summary, state)
}

/// The state with `key`'s numbers replaced by `value`.
fn replaced(state: &SimState, key: &str, value: f64) -> SimState {
    let mut v = serde_json::to_value(state).unwrap();
    match v.get_mut(key).unwrap() {
        serde_json::Value::Array(a) => a.iter_mut().for_each(|n| *n = serde_json::json!(value)),
        other => *other = serde_json::json!(value),
    }
    serde_json::from_value(v).unwrap()
}

/// The state with `key`'s numbers replaced by zeros.
fn zeroed(state: &SimState, key: &str) -> SimState {
    replaced(state, key, 0.0)
}

#[test]
fn every_shipped_controller_resumes_bit_for_bit() {
    for c in ["ftismc_tuned", "ftismc_paper", "ctc", "pd_g"] {
        let s = dual(c, c, "[simulation]\nduration = 2.0\n");
        let (straight, state) = builtin(&s, &format!("dual_two_link {c}"));
        if c.starts_with("ftismc") {
            // The controller's part of the state matters: without it (σ integral, FTDO,
            // differentiators zeroed) the resumed run is another run.
            let mut sim = Simulation::new(&s).unwrap();
            sim.set_state(&zeroed(&state, "controller")).unwrap();
            sim.run().unwrap();
            assert_ne!(physics(&sim.summary()), physics(&straight), "{c}");
        }
    }
}

#[test]
fn faults_delay_noise_and_disturbances_resume_bit_for_bit() {
    let body = "[simulation]\nduration = 1.0\n\
        [faults]\ntorque_limit = 12.0\ndelay = 0.003\n\
        joint_noise = { position_std = 1e-5, velocity_std = 1e-3, seed = 3 }\n\
        sensor_noise = { position_std = [1e-5, 1e-5, 1e-5], velocity_std = [1e-3, 1e-3, 1e-3], seed = 4 }\n\
        grasp_slip = [{ arm = \"right\", from = 0.2, offset = [0.0, 0.003, 0.0] }]\n\
        [[faults.actuator]]\narm = \"left\"\njoint = 1\nkind = \"lock\"\nfrom = 0.45\n\
        [[faults.actuator]]\narm = \"right\"\njoint = 0\nkind = \"effectiveness\"\neffectiveness = 0.6\nfrom = 0.7\n\
        [disturbance]\nsteps = [{ time = 0.4, value = [0.2, -0.1, 0.01] }]\n\
        noise = { std = [0.1, 0.1, 0.01], sample_rate = 200.0, seed = 5 }\n";
    for c in ["ftismc_tuned", "ctc"] {
        let s = dual(&format!("faults-{c}"), c, body);
        let (straight, state) = builtin(&s, &format!("faults, delay, noise, slip: {c}"));
        let kinds: Vec<&str> = straight.events.iter().map(|e| e.kind.name()).collect();
        assert!(kinds.contains(&"fault"), "{c}: no fault event: {kinds:?}");
        if c == "ftismc_tuned" {
            assert!(straight.saturated_steps > 0, "{c}: no torque clipped");
        }
        // The delay line matters: zeroed, the controller sees other samples.
        let mut sim = Simulation::new(&s).unwrap();
        sim.set_state(&zeroed(&state, "delay")).unwrap();
        let _ = sim.run();
        assert_ne!(physics(&sim.summary()), physics(&straight), "{c}");
    }
}

#[test]
fn adaptive_integrator_and_reduced_plant_resume_bit_for_bit() {
    let s = dual(
        "dopri5",
        "ftismc_tuned",
        "[simulation]\nduration = 1.0\nintegrator = \"dopri5\"\nrtol = 1e-13\natol = 1e-15\n",
    );
    let (straight, state) = builtin(&s, "dopri5 ftismc");
    // The step size the integrator carries from one period to the next is in the state: the
    // run from another one is another run.
    let mut sim = Simulation::new(&s).unwrap();
    sim.set_state(&replaced(&state, "integrator_step", 1e-5))
        .unwrap();
    sim.run().unwrap();
    assert_ne!(
        physics(&sim.summary()),
        physics(&straight),
        "dopri5 from another step size"
    );
    let s = dual(
        "reduced",
        "ftismc_tuned",
        "[simulation]\nduration = 1.0\nplant = \"reduced\"\n",
    );
    builtin(&s, "reduced plant ftismc");
}

#[test]
fn joint_stops_resume_bit_for_bit() {
    let free = crate::joint_limits::pair_with_elbow("snap-stop-free", -3.2, 3.2, 3.0, "");
    let (q0, lo, hi) = crate::joint_limits::elbow_range(&free);
    // A stop the elbow reaches early, before the snapshot at T/2.
    let (lower, upper) = if hi - q0 > q0 - lo {
        (-3.2, q0 + 0.2 * (hi - q0))
    } else {
        (q0 - 0.2 * (q0 - lo), 3.2)
    };
    let s = crate::joint_limits::pair_with_elbow("snap-stop-on", lower, upper, 3.0, "");
    assert!(s.simulation.joint_stops());
    let (straight, _) = builtin(&s, "joint stops, ctc");
    let hit: Vec<f64> = straight
        .events
        .iter()
        .filter(|e| e.kind == coop_sim::EventKind::JointLimit)
        .map(|e| e.t)
        .collect();
    assert!(
        hit.first().is_some_and(|&t| t < 1.5),
        "the elbow reaches its stop before T/2: {hit:?}"
    );
    // The time at the stop is part of the state (the resumed summary equals the straight one).
    assert!(
        straight.joint_limit_time.is_some_and(|t| t > 0.0),
        "{:?}",
        straight.joint_limit_time
    );
}

/// examples/friction_grasp's CTC scenario with squeeze `f` (N), `duration` s long.
fn friction_grasp(f: f64, duration: f64) -> Scenario {
    let mut s = load(
        &common::example_dir().join("../friction_grasp/ctc.toml"),
        None,
        duration,
    );
    s.simulation.squeeze = Some(f);
    s
}

/// `state` with the parts `keys` (paths of object keys in its JSON) as in `fresh`, the state of
/// the same scenario at its start: those parts of the state left out.
fn left_out(state: &SimState, fresh: &SimState, keys: &[&[&str]]) -> SimState {
    let mut v = serde_json::to_value(state).unwrap();
    let f = serde_json::to_value(fresh).unwrap();
    for path in keys {
        let (mut dst, mut src) = (&mut v, &f);
        for k in *path {
            dst = dst.get_mut(*k).unwrap();
            src = src.get(*k).unwrap();
        }
        assert_ne!(dst, src, "{path:?}: the part changed by T/2");
        *dst = src.clone();
    }
    serde_json::from_value(v).unwrap()
}

/// Each contact grasp's memory (mode, slip direction, status and slip distance), the contacts'
/// statistics (slip time, friction margin, contact lost, modes) and the contact events' counts.
const CONTACT_MEMORY: &[&str] = &["plant", "Constrained", "contacts"];
const CONTACT_STATS: &[&str] = &["plant", "Constrained", "contact_stats"];
const CONTACT_DROPPED: &[&str] = &["contact_dropped"];
const DROP_TIME: &[&str] = &["drop_time"];
const HOLD_TARGET: &[&str] = &["hold_target"];

/// The resumed run from `state` with `keys` left out differs from the straight one.
fn differs_without(s: &Scenario, state: &SimState, straight: &Summary, keys: &[&[&str]]) {
    let fresh = Simulation::new(s).unwrap().state().unwrap();
    let mut sim = Simulation::new(s).unwrap();
    sim.set_state(&left_out(state, &fresh, keys)).unwrap();
    let _ = sim.run();
    assert_ne!(
        physics(&sim.summary()),
        physics(straight),
        "{}: the resumed run without {keys:?} equals the straight one",
        s.name
    );
}

/// examples/friction_grasp (CTC; the contact plant: stick, slip, open): the cube held
/// (squeeze 3 N, 2 s), slipping at T/2 (1 N, 0.12 s: the contacts slip from the first step and
/// open at 0.132 s) and dropped before T/2 (1 N, 0.3 s: both contacts open at 0.141 s, the run
/// goes on to its end, the arms held) resume bit for bit; without the contact part of the state
/// (or the hold's) they do not.
#[test]
fn contact_grasps_resume_bit_for_bit() {
    let modes = |st: &SimState| -> Vec<String> {
        let v = serde_json::to_value(st).unwrap();
        v["plant"]["Constrained"]["contacts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["mode"].as_str().unwrap().to_string())
            .collect()
    };
    // Holds: the contacts stick throughout; the friction margin is an accumulator.
    let hold = friction_grasp(3.0, 2.0);
    let (straight, state) = builtin(&hold, "friction_grasp ctc, squeeze 3 N (holds)");
    let c = straight.contact.as_ref().unwrap();
    assert_eq!(c.slip_time, 0.0);
    assert!(c.contact_lost.is_none());
    assert_eq!(modes(&state), ["Stick", "Stick"]);
    differs_without(&hold, &state, &straight, &[CONTACT_STATS]);
    // A tampered state (one contact's memory missing) is an error naming it, nothing changed.
    let mut v = serde_json::to_value(&state).unwrap();
    v["plant"]["Constrained"]["contacts"]
        .as_array_mut()
        .unwrap()
        .pop();
    let bad: SimState = serde_json::from_value(v).unwrap();
    let mut sim = Simulation::new(&hold).unwrap();
    let e = sim.set_state(&bad).unwrap_err().to_string();
    assert!(e.contains("contact grasp list has 1 entries"), "{e}");
    assert_eq!(sim.steps().0, 0);

    // Slips: at T/2 both contacts slip, their points have moved.
    let slip = friction_grasp(1.0, 0.12);
    let (straight, state) = builtin(&slip, "friction_grasp ctc, squeeze 1 N (slips)");
    let c = straight.contact.as_ref().unwrap();
    assert!(c.slip_time > 0.1 && c.contact_lost.is_none(), "{c:?}");
    assert!(c.max_slip_distance.iter().all(|&d| d > 0.01), "{c:?}");
    assert_eq!(modes(&state), ["Slip", "Slip"]);
    differs_without(&slip, &state, &straight, &[CONTACT_MEMORY]);
    differs_without(&slip, &state, &straight, &[CONTACT_STATS]);

    // Drops: both contacts open before T/2, the object falls, and the run goes on to its end.
    let drop = friction_grasp(1.0, 0.3);
    let (straight, state, _) =
        resume_equals_straight_any("friction_grasp ctc, squeeze 1 N (drops)", || {
            Simulation::new(&drop).unwrap()
        });
    // ok = false for the drop, but the run reaches its end, the arms held.
    let reason = straight.reason.clone().unwrap_or_default();
    assert!(
        !straight.ok && (straight.duration_s - 0.3).abs() < 1e-9 && reason.contains("held"),
        "the dropped run reaches its end: {reason}"
    );
    let drops: Vec<f64> = straight
        .events
        .iter()
        .filter(|e| e.kind == coop_sim::EventKind::Drop)
        .map(|e| e.t)
        .collect();
    assert!(
        drops.len() == 1 && drops[0] < 0.15,
        "one drop, before T/2: {drops:?}"
    );
    assert_eq!(modes(&state), ["Open", "Open"]);
    differs_without(&drop, &state, &straight, &[CONTACT_MEMORY]);
    differs_without(&drop, &state, &straight, &[CONTACT_DROPPED]);
    // The joint hold after the drop: its start time and the pose it holds are in the state.
    differs_without(&drop, &state, &straight, &[DROP_TIME]);
    differs_without(&drop, &state, &straight, &[HOLD_TARGET]);
}

#[test]
fn spatial_scenarios_resume_bit_for_bit() {
    let dir = common::example_dir().join("../dual_arm_spatial");
    for c in ["ftismc", "ctc", "pd_g"] {
        let s = load(&dir.join(format!("{c}.toml")), None, 0.6);
        builtin(&s, &format!("dual_arm_spatial {c}"));
    }
}

/// A joint PD with an integral term: a user controller with a state, saved as JSON.
struct Pid {
    integral: Vec<f64>,
    q_ref: Vec<f64>,
    dt: f64,
}

impl JointController for Pid {
    fn step(&mut self, m: &Measurement<'_>, tau: &mut [f64]) -> UserResult {
        for (i, t) in tau.iter_mut().enumerate() {
            let e = self.q_ref[i] - m.q[i];
            self.integral[i] += e * self.dt;
            *t = 40.0 * e - 8.0 * m.qd[i] + 5.0 * self.integral[i];
        }
        Ok(())
    }
    fn save_state(&self) -> UserResult<Vec<u8>> {
        Ok(serde_json::to_vec(&self.integral)?)
    }
    fn load_state(&mut self, state: &[u8]) -> UserResult {
        let v: Vec<f64> = serde_json::from_slice(state)?;
        if v.len() != self.integral.len() {
            return Err(format!("{} integrals, expected {}", v.len(), self.integral.len()).into());
        }
        self.integral = v;
        Ok(())
    }
}

/// The same law without save_state.
struct PidNoState(Pid);

impl JointController for PidNoState {
    fn step(&mut self, m: &Measurement<'_>, tau: &mut [f64]) -> UserResult {
        self.0.step(m, tau)
    }
}

fn pid(s: &Scenario) -> Pid {
    let q0 = Simulation::new(s).unwrap().joint_positions().to_vec();
    Pid {
        integral: vec![0.0; q0.len()],
        q_ref: q0.iter().map(|q| q + 0.05).collect(),
        dt: s.simulation.control_period,
    }
}

#[test]
fn a_user_controller_with_a_state_resumes_bit_for_bit() {
    let s = dual("user", "ctc", "[simulation]\nduration = 1.0\n");
    let (_, state, _) = resume_equals_straight("user PID", || {
        Simulation::with_controller(&s, Box::new(pid(&s))).unwrap()
    });
    // Its state is the controller's: not restorable into the built-in controller's run.
    let mut builtin = Simulation::new(&s).unwrap();
    let e = builtin.set_state(&state).unwrap_err().to_string();
    assert!(e.contains("user controller"), "{e}");
    // A controller that cannot save its state: the snapshot is refused, with the reason.
    let mut sim = Simulation::with_controller(&s, Box::new(PidNoState(pid(&s)))).unwrap();
    sim.step().unwrap();
    let e = sim.state().unwrap_err().to_string();
    assert!(
        e.contains("cannot save its state") && e.contains("JointController::save_state"),
        "{e}"
    );
    // Restoring into it fails the same way, and leaves the run stopped (not half restored).
    let mut sim = Simulation::with_controller(&s, Box::new(PidNoState(pid(&s)))).unwrap();
    let e = sim.set_state(&state).unwrap_err().to_string();
    assert!(e.contains("cannot restore its state"), "{e}");
    assert!(sim.step().is_err());
}

#[test]
fn a_state_of_another_scenario_is_refused() {
    let ctc = dual("refuse-ctc", "ctc", "[simulation]\nduration = 0.2\n");
    let pdg = dual("refuse-pdg", "pd_g", "[simulation]\nduration = 0.2\n");
    let longer = dual("refuse-long", "ctc", "[simulation]\nduration = 0.4\n");
    let mut a = Simulation::new(&ctc).unwrap();
    for _ in 0..10 {
        a.step().unwrap();
    }
    let state = a.state().unwrap();
    for (other, label) in [(&pdg, "another controller"), (&longer, "another duration")] {
        let mut b = Simulation::new(other).unwrap();
        let before = b.summary();
        let e = b.set_state(&state).unwrap_err().to_string();
        assert!(
            e.contains("another scenario") && e.contains("refuse-ctc"),
            "{label}: {e}"
        );
        // Nothing changed.
        assert_eq!(b.steps().0, 0, "{label}");
        assert_eq!(physics(&b.summary()), physics(&before), "{label}");
    }
    // A spatial state into a planar simulation.
    let spatial = load(
        &common::example_dir().join("../dual_arm_spatial/ctc.toml"),
        None,
        0.2,
    );
    let sp = Simulation::new(&spatial).unwrap().state().unwrap();
    let e = Simulation::new(&ctc).unwrap().set_state(&sp).unwrap_err();
    assert!(e.to_string().contains("another scenario"), "{e}");
    // The same scenario from another file restores (the fingerprint is of the physics).
    let copy = dual("refuse-copy", "ctc", "[simulation]\nduration = 0.2\n");
    let mut c = Simulation::new(&copy).unwrap();
    c.set_state(&state).unwrap();
    assert_eq!(c.steps().0, 10);
    // A tampered state (a plant state of another length) is an error, not a panic.
    let mut v = serde_json::to_value(&state).unwrap();
    v["x"].as_array_mut().unwrap().pop();
    let bad: SimState = serde_json::from_value(v).unwrap();
    let e = Simulation::new(&ctc).unwrap().set_state(&bad).unwrap_err();
    assert!(e.to_string().contains("plant state has"), "{e}");
    // A finished simulation takes no state.
    let mut done = Simulation::new(&ctc).unwrap();
    done.finish().unwrap();
    assert!(done.set_state(&state).is_err());
}

/// What a snapshot costs (docs/library.md, "Snapshots"): `state()`, `set_state()` and the
/// serde_json text of a state, on the planar pair and the spatial UR5 pair with FTISMC and the
/// planar pair with contact grasps (CTC), each
/// timed over 2000 calls at T/2 (the run then continues from the restored state, checked).
#[test]
fn snapshot_cost() {
    let spatial = load(
        &common::example_dir().join("../dual_arm_spatial/ftismc.toml"),
        None,
        0.2,
    );
    let planar = dual("cost", "ftismc_tuned", "[simulation]\nduration = 0.2\n");
    for (label, s) in [
        ("dual_two_link ftismc_tuned", planar),
        ("dual_arm_spatial ftismc", spatial),
        ("friction_grasp ctc, squeeze 3 N", friction_grasp(3.0, 0.2)),
    ] {
        let mut sim = Simulation::new(&s).unwrap();
        for _ in 0..100 {
            sim.step().unwrap();
        }
        let n = 2000;
        let t0 = std::time::Instant::now();
        let mut state = sim.state().unwrap();
        for _ in 1..n {
            state = sim.state().unwrap();
        }
        let save_us = t0.elapsed().as_secs_f64() * 1e6 / n as f64;
        let mut fresh = Simulation::new(&s).unwrap();
        let t0 = std::time::Instant::now();
        for _ in 0..n {
            fresh.set_state(&state).unwrap();
        }
        let load_us = t0.elapsed().as_secs_f64() * 1e6 / n as f64;
        let t0 = std::time::Instant::now();
        let text = serde_json::to_string(&state).unwrap();
        let back: SimState = serde_json::from_str(&text).unwrap();
        let json_us = t0.elapsed().as_secs_f64() * 1e6;
        assert_eq!(back, state);
        let t0 = std::time::Instant::now();
        for _ in 0..100 {
            fresh.step().unwrap();
        }
        let step_us = t0.elapsed().as_secs_f64() * 1e6 / 100.0;
        sim.run().unwrap();
        fresh.run().unwrap();
        assert_eq!(
            physics(&fresh.summary()),
            physics(&sim.summary()),
            "{label}"
        );
        eprintln!(
            "{label}: state() {save_us:.2} µs, set_state() {load_us:.2} µs, serde_json round \
             trip {json_us:.0} µs ({} bytes of JSON); one control step {step_us:.1} µs",
            text.len()
        );
    }
}

/// The conic distribution (`[distribution] kind = "qp"`). A run whose program stays feasible
/// (friction_grasp, CTC, the contacts' cones with f_min = 3 N) resumes bit for bit. A run with
/// infeasible steps (dual_two_link CTC at |τ| ≤ 6 N m: the nearest split from the first step on)
/// resumes to rounding only: the slacked program equilibrates from the values of its first
/// infeasible step, which a fresh simulation restored at T/2 sees later (docs/library.md,
/// "Snapshots"); the infeasible-step count is part of the state.
#[test]
fn the_distribution_program_resumes() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/friction_grasp/ctc.toml");
    let mut s = load(&file, None, 1.0);
    s.simulation.squeeze = Some(2.0);
    s.distribution.kind = coop_sim::distribution::DistributionKind::Qp;
    s.distribution.f_min = Some(3.0);
    let (held, _) = builtin(&s, "qp, contact cones");
    assert_eq!(held.contact.unwrap().slip_time, 0.0);
    assert_eq!(held.qp_infeasible_steps, Some(0));

    // The distribution's own observer (its state is part of the snapshot) and robust cones.
    s.distribution.observer = Some(coop_control::ObserverConfig::Linear(
        coop_control::LinearDobGains { phi: 50.0 },
    ));
    s.distribution.disturbance_force_bound = Some(0.4);
    let (held, state) = builtin(&s, "qp, robust cones, distribution observer");
    assert_eq!(held.contact.as_ref().unwrap().slip_time, 0.0);
    let fresh = Simulation::new(&s).unwrap().state().unwrap();
    differs_without(&s, &state, &held, &[&["distribution_observer"]]);
    assert_eq!(
        serde_json::to_value(&fresh).unwrap()["distribution_observer"]
            .as_array()
            .map(Vec::len),
        Some(2 * 3 + 1)
    );

    let body = "[simulation]\nduration = 1.0\n[faults]\ntorque_limit = 6.0\n\
        [distribution]\nkind = \"qp\"\n";
    let s = dual("qp-torque", "ctc", body);
    let mut a = Simulation::new(&s).unwrap();
    a.run().unwrap();
    let straight = a.summary();
    let n = straight.qp_infeasible_steps.unwrap();
    assert!(n > 0, "no infeasible step");
    let state = state_at_half(Simulation::new(&s).unwrap());
    let mut c = Simulation::new(&s).unwrap();
    c.set_state(&state).unwrap();
    c.run().unwrap();
    let resumed = c.summary();
    assert_eq!(resumed.qp_infeasible_steps, straight.qp_infeasible_steps);
    let mut worst = 0.0f64;
    for (x, y) in a.joint_positions().iter().zip(c.joint_positions()) {
        worst = worst.max((x - y).abs() / x.abs().max(1e-3));
    }
    for (x, y) in straight.rms_error.iter().zip(&resumed.rms_error) {
        worst = worst.max((x - y).abs() / x.abs().max(1e-12));
    }
    eprintln!("qp, infeasible steps: resumed at T/2, largest relative difference {worst:.1e}");
    assert!(worst < 1e-9, "largest relative difference {worst:e}");
    let mut sim = Simulation::new(&s).unwrap();
    let mut v = serde_json::to_value(&state).unwrap();
    v["qp_infeasible_steps"] = serde_json::json!(0);
    sim.set_state(&serde_json::from_value(v).unwrap()).unwrap();
    sim.run().unwrap();
    assert_ne!(
        sim.summary().qp_infeasible_steps,
        straight.qp_infeasible_steps
    );
}
