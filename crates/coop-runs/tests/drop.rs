//! A dropped object and the joints' velocity limits: a run whose contacts all open goes on to its
//! duration with a finite state (the object falls freely, the built-in controller holds the arms
//! where they were, `drop` once, ok = false for the drop), and a joint driven past its URDF
//! velocity limit stays at it.
use std::path::{Path, PathBuf};

use coop_scenario::Scenario;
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
    let mut all = vec![format!("simulation.squeeze={squeeze:?}")];
    all.extend(sets.iter().map(|s| s.to_string()));
    crate::common::load_with_sets(&file, None, &all).unwrap()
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

/// What a dropped run of examples/friction_grasp with `controller` at `squeeze` (below the hold
/// threshold) without the disturbance does over `seconds`: it returns the first drop time, the
/// largest deviation of the object's pose from free fall after the last drop (x(t) = x_d + v_d (t − t_d) +
/// g (t − t_d)²/2), the number of steps after that, the joints' largest distance from the pose
/// they measured at the first control step after the drop (the hold's) over the last 0.5 s and
/// their largest speed at the end, the largest speed beyond a URDF velocity limit, and the
/// summary.
struct Dropped {
    t_drop: f64,
    worst_fall: f64,
    fall_steps: usize,
    hold_error: f64,
    final_speed: f64,
    beyond_speed: f64,
    summary: coop_sim::Summary,
}

fn dropped_run(controller: &str, squeeze: f64, seconds: f64, sets: &[&str]) -> Dropped {
    let mut all = vec![format!("simulation.duration={seconds:?}")];
    all.extend(sets.iter().map(|s| s.to_string()));
    let all: Vec<&str> = all.iter().map(String::as_str).collect();
    let mut s = friction_grasp(controller, squeeze, &all);
    s.disturbance = Default::default();
    let mut sim = Simulation::new(&s).unwrap();
    let vmax = velocity_limits(&sim);
    let g = [0.0, -9.8, 0.0];
    // (t_d, pose, velocity) at the first sample with every contact open after the last `drop`
    // (the falling object may touch a held tip again and leave it: another `drop`), and the
    // joints held (those at the first drop).
    let mut dropped: Option<(f64, Vec<f64>, Vec<f64>)> = None;
    let mut held: Option<(f64, Vec<f64>)> = None;
    let mut drops_seen = 0;
    let (mut worst_fall, mut fall_steps, mut hold_error, mut beyond_speed) =
        (0.0f64, 0, 0.0f64, 0.0f64);
    while !sim.finished() {
        sim.step().unwrap();
        let t = sim.time();
        let (q, qd) = (sim.joint_positions(), sim.joint_velocities());
        assert!(
            q.iter().chain(qd).all(|v| v.is_finite()),
            "t = {t}: {q:?} {qd:?}"
        );
        for (j, &v) in qd.iter().enumerate() {
            if let Some(v_lim) = vmax[j] {
                beyond_speed = beyond_speed.max(v.abs() - v_lim);
            }
        }
        let drops = sim
            .summary()
            .events
            .iter()
            .filter(|e| e.kind == EventKind::Drop)
            .count();
        if drops > drops_seen {
            drops_seen = drops;
            dropped = Some((
                t,
                sim.object_pose().to_vec(),
                sim.object_velocity().to_vec(),
            ));
            (worst_fall, fall_steps) = (0.0, 0);
            held.get_or_insert((t, q.to_vec()));
            continue;
        }
        let Some((td, p, v)) = &dropped else {
            continue;
        };
        let tau = t - td;
        for k in 0..3 {
            let free = p[k] + v[k] * tau + 0.5 * g[k] * tau * tau;
            worst_fall = worst_fall.max((sim.object_pose()[k] - free).abs());
        }
        fall_steps += 1;
        if t > seconds - 0.5 {
            for (a, b) in q.iter().zip(&held.as_ref().unwrap().1) {
                hold_error = hold_error.max((a - b).abs());
            }
        }
    }
    let final_speed = sim
        .joint_velocities()
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let summary = sim.finish().unwrap();
    let (t_drop, _) = held.expect("the object dropped");
    Dropped {
        t_drop,
        worst_fall,
        fall_steps,
        hold_error,
        final_speed,
        beyond_speed,
        summary,
    }
}

/// After a drop (every contact open) the built-in controllers hold the arms (crate coop-sim's
/// `hold`: a gravity-compensated joint hold at the pose measured at the first control step
/// after the drop), the object falls freely, and the run reaches its duration with ok = false
/// and a reason that says the object was dropped — for FTISMC, CTC and PD+G alike
/// (examples/friction_grasp at a squeeze of 1 N, no disturbance, 2 s). The object's pose after
/// the last `drop` is free fall to rounding (1e-9 m) for over 1 s (the falling object may touch
/// a held tip again on its way down, FTISMC's does: a second `drop`); over the last 0.5 s every
/// joint is within 1e-3 rad of the held pose and it ends slower than 1e-3 rad/s; no joint
/// exceeds its URDF velocity limit.
#[test]
fn after_a_drop_the_arms_hold_and_the_run_reaches_its_duration() {
    for controller in ["ftismc_tuned", "ctc", "pd_g"] {
        let d = dropped_run(controller, 1.0, 2.0, &[]);
        let s = &d.summary;
        let drops = s
            .events
            .iter()
            .filter(|e| e.kind == EventKind::Drop)
            .count();
        eprintln!(
            "{controller}: drop at t = {:.3} s; free fall to {:.3e} m over {} steps; held to {:.3e} rad over the last 0.5 s, \
             final speed {:.3e} rad/s, beyond a velocity limit {:.3e} rad/s; run to {:.4} s, ok {} ({:?})",
            d.t_drop, d.worst_fall, d.fall_steps, d.hold_error, d.final_speed, d.beyond_speed, s.duration_s, s.ok, s.reason
        );
        assert!(
            (s.duration_s - 2.0).abs() < 1e-9,
            "{controller}: {:?}",
            s.reason
        );
        assert!(!s.ok);
        let reason = s.reason.clone().unwrap_or_default();
        assert!(
            reason.starts_with(&format!("the object was dropped at t = {:.3} s", d.t_drop))
                && reason.contains("the arms held their pose"),
            "{controller}: {reason}"
        );
        assert!(s.contact.as_ref().unwrap().contact_lost.is_some());
        assert!((1..=2).contains(&drops), "{:?}", s.events);
        assert!(d.fall_steps > 1000, "{}", d.fall_steps);
        assert!(
            d.worst_fall < 1e-9,
            "{controller}: free fall off by {:.3e}",
            d.worst_fall
        );
        assert!(
            d.hold_error < 1e-3,
            "{controller}: {:.3e} rad from the hold",
            d.hold_error
        );
        assert!(
            d.final_speed < 1e-3,
            "{controller}: {:.3e} rad/s",
            d.final_speed
        );
        assert!(
            d.beyond_speed <= 1e-6,
            "{controller}: {:.3e} rad/s",
            d.beyond_speed
        );
        assert!(!s
            .events
            .iter()
            .any(|e| e.kind == EventKind::Divergence || e.kind == EventKind::Singularity));
    }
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
        "simulation.plant=\"reduced\"",
        "simulation.velocity_limits=true",
    ];
    let e = crate::common::load_with_sets(&file, None, &sets)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("simulation.velocity_limits") && e.contains("reduced plant"),
        "{e}"
    );
}

/// Without the velocity limits the same dropped run (examples/friction_grasp's CTC at 1 N) holds
/// the arms too: it reaches its duration with a finite state, ok = false for the drop.
#[test]
fn a_dropped_run_without_velocity_limits_holds_too() {
    let d = dropped_run("ctc", 1.0, 2.0, &["simulation.velocity_limits=false"]);
    let reason = d.summary.reason.clone().unwrap_or_default();
    eprintln!("{reason}; held to {:.3e} rad", d.hold_error);
    assert!(!d.summary.ok);
    assert!((d.summary.duration_s - 2.0).abs() < 1e-9, "{reason}");
    assert!(reason.contains("the object was dropped"), "{reason}");
    assert!(
        d.hold_error < 1e-3 && d.final_speed < 1e-3,
        "{:.3e} {:.3e}",
        d.hold_error,
        d.final_speed
    );
}
