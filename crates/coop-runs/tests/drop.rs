//! A dropped object and the joints' velocity limits: a run whose contacts all open goes on to its
//! duration with a finite state (the object falls freely, the arms go on under their controller
//! inside their URDF velocity and position limits, `drop` once), and a joint driven past its URDF
//! velocity limit stays at it.
use std::path::{Path, PathBuf};

use coop_scenario::{LoadOptions, Override, Scenario};
use coop_sim::{EventKind, Simulation};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("coop-sim-drop-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// examples/friction_grasp with `controller`, the squeeze `squeeze` and `sets`.
fn friction_grasp(controller: &str, squeeze: f64, sets: &[&str]) -> Scenario {
    let file = root().join(format!("examples/friction_grasp/{controller}.toml"));
    let mut all = vec![Override::parse(&format!("simulation.squeeze={squeeze:?}")).unwrap()];
    all.extend(sets.iter().map(|s| Override::parse(s).unwrap()));
    let options = LoadOptions {
        sets: &all,
        ..LoadOptions::default()
    };
    Scenario::load_with(&file, &options).unwrap()
}

/// The URDF velocity limits of the scenario's arms, flat.
fn velocity_limits(sim: &Simulation) -> Vec<Option<f64>> {
    sim.system()
        .assembly()
        .arms
        .iter()
        .flat_map(|a| a.chain.joint_limits().iter().map(|l| l.velocity))
        .collect()
}

/// CTC at a squeeze of 1 N (below the hold threshold) without the disturbance, for 1.5 s: both
/// contacts slip and open (the drop is logged at t = 0.155 s), the object falls, and the arms, which the controller
/// drives after it at full speed, go on at their URDF velocity limit (10 rad/s) and into their
/// position stops. The run reaches its duration; after the drop the object's pose follows free
/// fall under gravity alone, x(t) = x_d + v_d (t − t_d) + g (t − t_d)²/2, to rounding (1e-9 m;
/// measured 7.6e-13 m over 1345 steps); `drop` is logged once.
///
/// The controller's torques on the unloaded arms reach 3.9e3 N m (39× the URDF effort limit,
/// which this scenario does not apply), so the joints' locks are met only as well as the
/// locks' relative compliance (1e-9, `stops.rs`) and one step's change of acceleration allow: no
/// joint is faster than its limit by more than 1e-6 rad/s (measured 7.8e-8 rad/s) or beyond a
/// position stop by more than 1e-3 rad (measured 2.0e-4 rad; under moderate torques the stop
/// holds to 1e-6 rad, `joint_limits::a_joint_pushed_into_its_stop_stays_within_1e_6_rad_of_it`).
#[test]
fn a_dropped_run_reaches_its_duration_and_the_object_falls_freely() {
    let mut s = friction_grasp("ctc", 1.0, &["simulation.duration=1.5"]);
    s.disturbance = Default::default();
    let mut sim = Simulation::new(&s).unwrap();
    let vmax = velocity_limits(&sim);
    let limits: Vec<(Option<f64>, Option<f64>)> = sim
        .system()
        .assembly()
        .arms
        .iter()
        .flat_map(|a| a.chain.joint_limits().iter().map(|l| (l.lower, l.upper)))
        .collect();
    let g = [0.0, -9.8, 0.0];
    let dt = sim.control_period();
    // (t_d, pose, velocity) at the first sample with every contact open.
    let mut dropped: Option<(f64, Vec<f64>, Vec<f64>)> = None;
    let (mut worst_fall, mut fall_steps) = (0.0f64, 0usize);
    let (mut worst_speed, mut worst_stop, mut at_speed, mut at_stop) = (0.0f64, 0.0f64, 0, 0);
    let (mut top_tau, mut stopped_samples) = (0.0f64, 0usize);
    while !sim.finished() {
        sim.step().unwrap();
        top_tau = sim
            .applied_torques()
            .iter()
            .fold(top_tau, |m, t| m.max(t.abs()));
        let t = sim.time();
        let (q, qd) = (sim.joint_positions(), sim.joint_velocities());
        let mut any_stopped = false;
        assert!(
            q.iter().chain(qd).all(|v| v.is_finite()),
            "t = {t}: {q:?} {qd:?}"
        );
        for (j, (&v, &(lo, hi))) in qd.iter().zip(&limits).enumerate() {
            let v_lim = vmax[j].unwrap();
            worst_speed = worst_speed.max(v.abs() - v_lim);
            if v.abs() >= v_lim - 1e-6 {
                at_speed += 1;
            }
            let beyond = (q[j] - hi.unwrap()).max(lo.unwrap() - q[j]);
            worst_stop = worst_stop.max(beyond);
            if beyond >= -1e-6 {
                at_stop += 1;
                any_stopped = true;
            }
        }
        if any_stopped {
            stopped_samples += 1;
        }
        let open = sim
            .summary()
            .events
            .iter()
            .filter(|e| e.kind == EventKind::Drop)
            .count();
        match &dropped {
            None if open > 0 => {
                dropped = Some((
                    t,
                    sim.object_pose().to_vec(),
                    sim.object_velocity().to_vec(),
                ))
            }
            Some((td, p, v)) => {
                let tau = t - td;
                for k in 0..3 {
                    let free = p[k] + v[k] * tau + 0.5 * g[k] * tau * tau;
                    worst_fall = worst_fall.max((sim.object_pose()[k] - free).abs());
                }
                fall_steps += 1;
            }
            None => {}
        }
    }
    let summary = sim.finish().unwrap();
    let (td, _, _) = dropped.expect("the object dropped");
    let drops = summary
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Drop)
        .count();
    eprintln!(
        "drop at t = {td:.3} s; free fall to {worst_fall:.3e} over {fall_steps} steps; speed beyond \
         the limit ≤ {worst_speed:.3e} rad/s ({at_speed} joint-steps at it); beyond a stop ≤ \
         {worst_stop:.3e} rad ({at_stop} joint-steps at one); largest torque {top_tau:.3e} N m; \
         run to {:.4} s, ok {} ({:?})",
        summary.duration_s, summary.ok, summary.reason
    );
    assert!(summary.ok, "{:?}", summary.reason);
    assert!((summary.duration_s - 1.5).abs() < 0.5 * dt);
    assert_eq!(drops, 1, "{:?}", summary.events);
    assert!(fall_steps > 1000, "{fall_steps}");
    assert!(worst_fall < 1e-9, "free fall off by {worst_fall:.3e}");
    assert!(
        worst_speed <= 1e-6,
        "a joint {worst_speed:.3e} rad/s beyond its limit"
    );
    assert!(at_speed > 100, "the limit was not reached: {at_speed}");
    assert!(
        worst_stop <= 1e-3,
        "a joint {worst_stop:.3e} rad beyond its stop"
    );
    assert!(at_stop > 10, "no joint reached a stop: {at_stop}");
    let kinds: Vec<&str> = summary.events.iter().map(|e| e.kind.name()).collect();
    assert!(kinds.contains(&"joint_limit"), "{kinds:?}");
    // joint_limit_time: the samples with some joint at a stop, one control period each (one
    // plant step per period here), against the plant's count per step.
    let stopped_samples = stopped_samples as f64 * dt;
    let jlt = summary
        .joint_limit_time
        .expect("joint_limit_time in the summary");
    eprintln!("joint_limit_time {jlt:.4} s, samples at a stop {stopped_samples:.4} s");
    assert!(
        (jlt - stopped_samples).abs() < 1e-9,
        "{jlt} vs {stopped_samples}"
    );
}

/// The paper's two-link URDF with every joint's velocity limit set to `v` (rad/s).
fn two_link_with_velocity_limit(d: &Path, v: f64) -> PathBuf {
    let text = std::fs::read_to_string(root().join("robots/two_link.urdf"))
        .unwrap()
        .replace("velocity=\"10\"", &format!("velocity=\"{v}\""));
    assert!(text.contains(&format!("velocity=\"{v}\"")));
    let p = d.join("two_link.urdf");
    std::fs::write(&p, text).unwrap();
    p
}

/// The paper's pair (examples/dual_two_link, CTC, 3 s) with `urdf` for both arms and `extra`
/// appended to its `[simulation]`.
fn pair(name: &str, v: Option<f64>, extra: &str) -> Scenario {
    let d = tmp(name);
    let urdf = match v {
        Some(v) => two_link_with_velocity_limit(&d, v),
        None => root().join("robots/two_link.urdf"),
    };
    let base = root().join("examples/dual_two_link");
    let text = std::fs::read_to_string(base.join("common.toml"))
        .unwrap()
        .replace("../../robots/two_link.urdf", &urdf.display().to_string())
        .replace(
            "file = \"object.toml\"",
            &format!("file = \"{}\"", base.join("object.toml").display()),
        );
    let text = text
        .replace("controller = \"ftismc_paper\"", "controller = \"ctc\"")
        .replace("[simulation]\n", &format!("[simulation]\n{extra}\n"));
    let p = d.join("pair.toml");
    std::fs::write(&p, &text).unwrap();
    let mut s = Scenario::load(&p, None).unwrap();
    s.simulation.duration = 3.0;
    s
}

/// Largest |q̇_j| of each joint over a run of `s`, the steps with some joint within 1e-6 rad/s
/// of `limit`, how many times a joint left the limit again (at it, then below it by more than
/// 1e-3 rad/s: the lock released), and the RMS position error.
fn speeds(s: &Scenario, limit: f64) -> (Vec<f64>, usize, usize, f64) {
    let mut sim = Simulation::new(s).unwrap();
    let mut top = vec![0.0f64; sim.joint_velocities().len()];
    let mut at_limit = vec![false; top.len()];
    let (mut at, mut left) = (0, 0);
    while !sim.finished() {
        sim.step().unwrap();
        let mut any = false;
        for ((m, v), on) in top
            .iter_mut()
            .zip(sim.joint_velocities())
            .zip(&mut at_limit)
        {
            *m = m.max(v.abs());
            if (v.abs() - limit).abs() < 1e-6 {
                any = true;
                *on = true;
            } else if *on && v.abs() < limit - 1e-3 {
                *on = false;
                left += 1;
            }
        }
        if any {
            at += 1;
        }
    }
    let s = sim.finish().unwrap();
    assert!(s.ok, "{:?}", s.reason);
    (top, at, left, s.rms_error_norm_position)
}

/// The paper's pair under CTC with the arms' URDF velocity limits lowered below the speed the
/// run needs (the fastest joint's peak speed × 0.8) and `simulation.velocity_limits = true`: that
/// joint goes at its limit for a while and never beyond it (1e-9 rad/s), and leaves it when the
/// controller slows it (the lock only brakes); without the key (off by default) the run is the
/// one without limits, bit for bit.
#[test]
fn a_joint_driven_past_its_velocity_limit_stays_at_it() {
    let free = pair("vfree", None, "");
    let (top, _, _, e_free) = speeds(&free, f64::NAN);
    let peak = top.iter().cloned().fold(0.0, f64::max);
    let limit = (0.8 * peak * 1e3).round() / 1e3;
    let limited = pair("vlimited", Some(limit), "velocity_limits = true");
    let (top_l, at, left, e_l) = speeds(&limited, limit);
    let worst = top_l.iter().cloned().fold(0.0, f64::max) - limit;
    eprintln!(
        "peak joint speed {peak:.4} rad/s without limit; limit {limit} rad/s: peak − limit = \
         {worst:.3e} rad/s, {at} steps at the limit, left it {left} times; RMS ‖e_pos‖ {e_free:.4e} → {e_l:.4e} m"
    );
    assert!(worst <= 1e-9, "{worst:.3e} rad/s beyond the limit");
    assert!(at > 10, "the limit was reached at {at} steps");
    // The lock is unilateral: the joint leaves the limit when its torque slows it.
    assert!(left >= 1, "the joint never left its limit");
    let off = pair("voff", Some(limit), "");
    assert!(!off.simulation.joint_speed_limits());
    let (top_off, _, _, _) = speeds(&off, limit);
    assert_eq!(
        top_off, top,
        "velocity_limits off (the default): the limits do nothing"
    );
}

/// The velocity-limited run of [`a_joint_driven_past_its_velocity_limit_stays_at_it`] under step
/// refinement: the plant step Δt / k (k = 1, 2, 4, 8 RK4 substeps of the fixed 1 ms control
/// period) against k = 64; the object's final pose and the joint angles converge at least at
/// first order (a lock engages within the evaluation whose speed reaches the limit, and the
/// impact after a step takes back the overshoot, so the lock's onset is resolved to a step;
/// measured: errors 3.0e-8, 1.9e-8, 2.5e-9, 5.5e-11, least-squares slope 3.0).
#[test]
fn a_velocity_limited_run_converges_under_step_refinement() {
    let free = pair("vconv-free", None, "");
    let (top, _, _, _) = speeds(&free, f64::NAN);
    let peak = top.iter().cloned().fold(0.0, f64::max);
    let limit = (0.8 * peak * 1e3).round() / 1e3;
    let end = |k: usize| {
        let mut s = pair(&format!("vconv-{k}"), Some(limit), "velocity_limits = true");
        s.simulation.substeps = k;
        let mut sim = Simulation::new(&s).unwrap();
        while !sim.finished() {
            sim.step().unwrap();
        }
        let mut v = sim.object_pose().to_vec();
        v.extend_from_slice(sim.joint_positions());
        v
    };
    let fine = end(64);
    let errors: Vec<f64> = [1, 2, 4, 8]
        .iter()
        .map(|&k| {
            end(k)
                .iter()
                .zip(&fine)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    // Least-squares slope of log(error) against log(h).
    let xs: Vec<f64> = [1.0f64, 2.0, 4.0, 8.0].iter().map(|k| -k.ln()).collect();
    let ys: Vec<f64> = errors.iter().map(|e| e.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / 4.0, ys.iter().sum::<f64>() / 4.0);
    let slope = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / xs.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>();
    eprintln!("velocity-limited run, error against k = 64 for k = 1, 2, 4, 8: {errors:?}; slope {slope:.2}");
    assert!(slope >= 0.9, "order {slope:.2}: {errors:?}");
    assert!(errors[3] < errors[0], "{errors:?}");
}

/// `velocity_limits = true` with the reduced plant is refused at load, naming the key.
#[test]
fn velocity_limits_with_the_reduced_plant_are_refused() {
    let file = root().join("examples/dual_two_link/ctc.toml");
    let sets = [
        Override::parse("simulation.plant=\"reduced\"").unwrap(),
        Override::parse("simulation.velocity_limits=true").unwrap(),
    ];
    let options = LoadOptions {
        sets: &sets,
        ..LoadOptions::default()
    };
    let e = Scenario::load_with(&file, &options)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("simulation.velocity_limits") && e.contains("reduced plant"),
        "{e}"
    );
}

/// Without the velocity limits the same dropped run (examples/friction_grasp's CTC at 1 N) ends
/// when the unloaded arms' state is no longer finite, and the reason names the key that bounds
/// them.
#[test]
fn a_dropped_run_without_velocity_limits_names_the_key() {
    let s = friction_grasp("ctc", 1.0, &["simulation.velocity_limits=false"]);
    let summary = coop_runs::run_scenario(&s, coop_runs::RunOptions::default())
        .unwrap()
        .summary;
    let reason = summary.reason.clone().unwrap_or_default();
    eprintln!("{reason}");
    assert!(!summary.ok);
    assert!(
        reason.contains("not finite")
            && reason.contains("the object was dropped")
            && reason.contains("simulation.velocity_limits = true"),
        "{reason}"
    );
}
