//! Soft fingers (`torsional_friction = μ_t`) in the constrained plant: the analytic hold/spin
//! threshold of a box held by two soft fingers against its weight and a torque about their
//! normals, spinning to rest at the time the cone predicts with the energy ledger closed, the
//! order of convergence under step refinement, and a run's contact channel and summary.
//!
//! The friction set is the wrench program's: ‖f_t‖ ≤ μ f_n and |τ_n| ≤ μ_t f_n.

// Index loops over the two fingers' arrays at once are the clearest form here.
#![allow(clippy::needless_range_loop)]

use coop_dynamics::{crba, jacobian, Workspace};
use coop_sim::disturbance::{Disturbance, DisturbanceSpec};
use coop_sim::integrator::Rk4;
use coop_sim::plant::ConstrainedPlantOde;
use coop_sim::pose::SimPose;
use coop_system::{ConstrainedPlant, ContactMode, ObjectPose};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::contact::{contact_plant_with, order_of, spatial, tip_on_object, Holder, Setup, MU};

const MU_T: f64 = 0.01;

type Ode = ConstrainedPlantOde<Isometry3<f64>, 6>;

/// A run of the spatial pair on soft fingers: the holder squeezes with `f` along the normals,
/// carries half the weight each and applies the torque `t_each` about +x on the object at each
/// tip (holding the tips' orientations), and the object takes the torque −2 `t_each` about x
/// (F_d), so that each finger carries `t_each` about its normal.
struct Twist {
    sim: Ode,
    x: Vec<f64>,
    holder: Holder,
    rk: Rk4,
    nq: usize,
    /// Each tip's orientation in the object frame at the start, and its normal (object frame).
    rel0: Vec<(UnitQuaternion<f64>, Vector3<f64>)>,
    start: Vec<Vector3<f64>>,
}

impl Twist {
    fn new(s: &Setup, f: f64, t_each: f64, v0: [f64; 6]) -> Twist {
        let (plant, q) = contact_plant_with(s, MU, Some(MU_T));
        let weight = s.object.mass * s.gravity.norm();
        let up = if weight > 0.0 {
            -s.gravity / s.gravity.norm()
        } else {
            Vector3::zeros()
        };
        let normals: Vec<Vector3<f64>> = (0..2)
            .map(|i| plant.contact_status(i).unwrap().normal)
            .collect();
        let lambda = normals.iter().map(|n| f * n + 0.5 * weight * up).collect();
        let mut holder = Holder::new(&plant, &q, lambda);
        holder.hold_orientation(vec![t_each * Vector3::x(); 2]);
        let rot0 = s.x0.to_isometry().rotation;
        let mut rel0 = Vec::new();
        for (i, a) in plant.assembly().arms.iter().enumerate() {
            let (mut ws, qa) = (Workspace::new(&a.chain), &q[a.joint_offset..][..a.dof]);
            jacobian(&a.chain, &mut ws, qa).unwrap();
            rel0.push((
                rot0.inverse() * ws.tip_pose.rotation,
                rot0.inverse() * normals[i],
            ));
        }
        let start = (0..2).map(|i| tip_on_object(&plant, i, &s.x0)).collect();
        let spec = DisturbanceSpec {
            constant: Some(vec![0.0, 0.0, 0.0, 2.0 * t_each, 0.0, 0.0]),
            ..Default::default()
        };
        let dist = Disturbance::new(&spec, 6).unwrap();
        let nq = q.len();
        let sim = Ode::new(plant, dist, true);
        let mut x = vec![0.0; sim.state_len()];
        let pose = <Isometry3<f64> as SimPose<6>>::from_system(&s.x0).unwrap();
        sim.init_state(&q, &vec![0.0; nq], &pose, &v0, &mut x);
        let rk = Rk4::new(x.len());
        Twist {
            sim,
            x,
            holder,
            rk,
            nq,
            rel0,
            start,
        }
    }

    /// The holder's torques at the current state, then `k` plant steps of `h` from `t`.
    fn step(&mut self, t: f64, h: f64, k: usize) {
        let (qk, qdk, _, _) = self.sim.split(&self.x);
        self.holder.torques(qk, qdk, &mut self.sim.tau);
        for j in 0..k {
            self.rk
                .step(&mut self.sim, t + j as f64 * h, h, &mut self.x)
                .unwrap();
        }
    }

    fn pose(&self) -> ObjectPose {
        let (_, _, flat, _) = self.sim.split(&self.x);
        <Isometry3<f64> as SimPose<6>>::read_flat(flat).to_system()
    }

    /// The largest rotation of a tip against the object about its normal since the start (rad),
    /// and the largest displacement of a tip on the object (m).
    fn moved(&self) -> (f64, f64) {
        let x0 = self.pose();
        let rot = x0.to_isometry().rotation;
        let (mut spin, mut moved) = (0.0f64, 0.0f64);
        for (i, (rel0, n)) in self.rel0.iter().enumerate() {
            let rel = rot.inverse() * self.sim.plant().workspace(i).tip_pose.rotation;
            let q = (rel * rel0.inverse()).into_inner();
            let sgn = if q.w < 0.0 { -1.0 } else { 1.0 };
            spin = spin.max((2.0 * (sgn * q.imag().dot(n)).atan2(sgn * q.w)).abs());
            moved = moved.max((tip_on_object(self.sim.plant(), i, &x0) - self.start[i]).norm());
        }
        (spin, moved)
    }
}

/// Runs [`Twist`] for `seconds` at step `h`: the largest tip spin and tip displacement on the
/// object over the run.
fn twist_run(s: &Setup, f: f64, t_each: f64, seconds: f64, h: f64) -> (f64, f64) {
    let mut run = Twist::new(s, f, t_each, [0.0; 6]);
    let (mut spin, mut moved) = (0.0f64, 0.0f64);
    for k in 0..(seconds / h).round() as usize {
        run.step(k as f64 * h, h, 1);
        let (a, b) = run.moved();
        spin = spin.max(a);
        moved = moved.max(b);
    }
    (spin, moved)
}

/// The threshold with the weight on the tangential part and the torque on the torsional one:
/// f* = max(m g / (2 μ), τ / μ_t) (the product cone: each part holds on its own), with τ chosen so
/// that the torsion decides (τ / μ_t = 2 m g / (2 μ)). At 1.01 f* nothing moves (a tip's spin on the
/// object < 1e-5 rad and its displacement < 1e-5 m over 5 s); at 0.99 f* the object spins on the
/// tips (> 1e-3 rad within 1 s) while the tangential friction still holds.
#[test]
fn soft_fingers_hold_above_and_spin_below_the_analytic_threshold() {
    let s = spatial();
    let weight = s.object.mass * s.gravity.norm();
    let t_each = 2.0 * MU_T * weight / (2.0 * MU);
    let fstar = (weight / (2.0 * MU)).max(t_each / MU_T);
    let (spin, moved) = twist_run(&s, 1.01 * fstar, t_each, 5.0, 1e-3);
    eprintln!("1.01 f*: spin {spin:.3e} rad, tip moved {moved:.3e} m over 5 s");
    assert!(
        spin < 1e-5 && moved < 1e-5,
        "holds at 1.01 f*: spin {spin:.3e} rad, moved {moved:.3e} m"
    );
    let (spin, moved) = twist_run(&s, 0.99 * fstar, t_each, 1.0, 1e-3);
    eprintln!("0.99 f*: spin {spin:.3e} rad, tip moved {moved:.3e} m over 1 s");
    assert!(spin > 1e-3, "spins at 0.99 f*: {spin:.3e} rad");
    assert!(
        moved < 1e-5,
        "the tangential part holds: moved {moved:.3e} m"
    );
}

/// Kinetic energy of arms + object (J).
fn kinetic_energy(run: &mut Twist, ws: &mut [Workspace]) -> f64 {
    let (q, qd, _, v0) = run.sim.split(&run.x);
    let asm = run.sim.plant().assembly();
    let mut e = 0.0;
    for (a, w) in asm.arms.iter().zip(ws.iter_mut()) {
        let (o, n) = (a.joint_offset, a.dof);
        crba(&a.chain, w, &q[o..o + n]).unwrap();
        for i in 0..n {
            for j in 0..n {
                e += 0.5 * qd[o + i] * w.mass_matrix[(i, j)] * qd[o + j];
            }
        }
    }
    let obj = &asm.object;
    let r = run.pose().to_isometry().rotation.to_rotation_matrix();
    let inertia = r.matrix() * obj.inertia * r.matrix().transpose();
    let (v, w) = (
        Vector3::new(v0[0], v0[1], v0[2]),
        Vector3::new(v0[3], v0[4], v0[5]),
    );
    e + 0.5 * obj.mass * v.norm_squared() + 0.5 * w.dot(&(inertia * w))
}

/// Spinning to rest without gravity: the box starts spinning at ω0 about the fingers' axis x
/// between two soft fingers squeezing with f; both spin-slip, each with |τ_n| = μ_t f against
/// the spin, so the box stops at t* = I_xx ω0 / (2 μ_t f) (the held tips' small rotation under the
/// friction torque aside), and the torsion sticks. The energy ledger closes: ΔT = W_τ − D with
/// D = ∫ μ_t f_n |ψ̇| dt (no energy gained at any step, nothing lost besides friction).
#[test]
fn spinning_to_rest_stops_when_the_cone_says_and_gains_no_energy() {
    let mut s = spatial();
    s.gravity = Vector3::zeros();
    let (f, w0, h) = (20.0, 3.0, 1e-4);
    let ixx = s.object.inertia[(0, 0)];
    let t_star = ixx * w0 / (2.0 * MU_T * f);
    let mut run = Twist::new(&s, f, 0.0, [0.0, 0.0, 0.0, w0, 0.0, 0.0]);
    let mut ws: Vec<Workspace> = run
        .sim
        .plant()
        .assembly()
        .arms
        .iter()
        .map(|a| Workspace::new(&a.chain))
        .collect();
    let e0 = kinetic_energy(&mut run, &mut ws);
    let nq = run.nq;
    let (mut work_tau, mut dissipated, mut worst_gain) = (0.0, 0.0, f64::NEG_INFINITY);
    let mut prev = [0.0f64; 2];
    let mut t_rest = None;
    for k in 0..(2.0 * t_star / h).round() as usize {
        let before = run.x[..nq].to_vec();
        run.step(k as f64 * h, h, 1);
        for j in 0..nq {
            work_tau += run.sim.tau[j] * (run.x[j] - before[j]);
        }
        let mut sticking = true;
        for i in 0..2 {
            let st = run.sim.plant().contact_status(i).unwrap();
            let tor = st.torsion.expect("a soft finger");
            let p = MU_T * st.normal_force.max(0.0) * tor.spin_rate.abs();
            if tor.mode == ContactMode::Slip {
                dissipated += 0.5 * (prev[i] + p) * h;
            }
            prev[i] = p;
            sticking &= tor.mode == ContactMode::Stick;
            assert_ne!(st.mode, ContactMode::Open, "the contacts stay closed");
        }
        if sticking && t_rest.is_none() && k > 0 {
            t_rest = Some((k + 1) as f64 * h);
        }
        let gain = kinetic_energy(&mut run, &mut ws) - e0 - work_tau + dissipated;
        worst_gain = worst_gain.max(gain);
    }
    let t_rest = t_rest.expect("the spin stops");
    let de = kinetic_energy(&mut run, &mut ws) - e0;
    eprintln!(
        "t* {t_star:.5} s, stopped at {t_rest:.5} s; ΔT {de:.6e} J, W_τ {work_tau:.6e} J, D {dissipated:.6e} J, \
         worst ledger residual {worst_gain:.3e} J (½ I ω0² = {:.6e} J)",
        0.5 * ixx * w0 * w0
    );
    assert!(
        (t_rest - t_star).abs() < 0.02 * t_star,
        "stops at {t_rest:.5} s, t* = {t_star:.5} s"
    );
    let scale = 0.5 * ixx * w0 * w0;
    assert!(
        (de - work_tau + dissipated).abs() < 0.01 * scale,
        "ledger: ΔT {de:.6e} = W_τ {work_tau:.6e} − D {dissipated:.6e}"
    );
    assert!(
        worst_gain < 0.01 * scale,
        "no energy gained: worst residual {worst_gain:.3e} J"
    );
}

/// Spinning to rest under step refinement: the controller's period fixed (1 ms), the plant's
/// step h = 1 ms / k; the joint angles and the object's pose at 0.3 s (the spin stopped at about
/// 98.3 ms, off the controller's 1 ms grid so that the steps' ends do not all meet it at once)
/// converge at first order in h, as the point contact's do: a spin-slip → stick transition is
/// taken at the end of the step in which the spin reverses or falls below its threshold.
#[test]
fn spinning_to_rest_converges_at_first_order() {
    let mut s = spatial();
    s.gravity = Vector3::zeros();
    let run = |k: usize| {
        let mut r = Twist::new(&s, 20.0, 0.0, [0.0, 0.0, 0.0, 3.0126, 0.0, 0.0]);
        let period = 1e-3;
        for p in 0..300 {
            r.step(p as f64 * period, period / k as f64, k);
        }
        let (q, _, flat, _) = r.sim.split(&r.x);
        let mut out = q.to_vec();
        out.extend_from_slice(flat);
        out
    };
    // The reference's step (1 ms / 300) is off the others' grid: a reference whose step end met
    // the transition together with some k's would hide that k's error.
    let reference = run(300);
    let ks = [1, 2, 4, 8, 16, 32];
    let largest_difference = |v: Vec<f64>| -> f64 {
        let d = v.iter().zip(&reference).map(|(a, b)| (a - b).abs());
        d.fold(0.0, f64::max)
    };
    let e: Vec<f64> = ks.iter().map(|&k| largest_difference(run(k))).collect();
    let slope = order_of(&ks, &e);
    eprintln!("errors {e:?} at h = 1 ms / {ks:?}: least-squares order {slope:.2}");
    assert!(e[0] > 1e-9, "an error to measure: {:.3e}", e[0]);
    assert!(
        slope > 0.9,
        "observed order {slope:.2} (first order expected)"
    );
    assert!(e[5] < e[0] / 32.0, "the error falls at least as h: {e:?}");
}

/// The plant refuses the stacked solve with soft fingers (it does not model them), naming why.
#[test]
fn the_stacked_solve_refuses_soft_fingers() {
    let s = spatial();
    let (mut plant, q) = contact_plant_with(&s, MU, Some(MU_T));
    plant.set_solver(coop_system::PlantSolver::Dense);
    let nq = q.len();
    let e = plant
        .constrained_accelerations(
            &q,
            &vec![0.0; nq],
            &s.x0,
            &[0.0; 6],
            &vec![0.0; nq],
            &[0.0; 6],
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("soft fingers"), "{e}");
    let _: &ConstrainedPlant = &plant;
}

/// A run of the spatial ring (three UR5 arms around the 4 kg box, moving reference, squeeze
/// 40 N) on soft fingers: `/contacts` keeps its fields, `/contacts/torsion` (only with soft
/// fingers) carries each finger's torque, spin rate and torsion mode, and the summary's
/// `min_friction_margin` is the soft-finger cone's, no more than (μ_t f_n − |τ_n|) / (μ_t f_n)
/// at any logged sample. With a torsional friction too small for the reference's rotation the
/// fingers spin: slip events and slip time count the torsional slip.
#[test]
fn a_soft_finger_run_logs_its_torsion_and_reports_the_cone_margin() {
    use crate::contact::spatial_contact_ring_with;
    use coop_runs::mcap_sink::{CONTACTS_TOPIC, TORSION_TOPIC};
    let base = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("coop-soft-finger-run");
    let run = |name: &str, mu_t: Option<f64>| {
        let extra = mu_t.map_or(String::new(), |m| format!("\ntorsional_friction = {m:?}"));
        let mut s = spatial_contact_ring_with(&base.join(name), 40.0, false, &extra);
        s.simulation.duration = 1.0;
        s.logging.rate = 50.0;
        let out = base.join(name).join("out");
        let _ = std::fs::remove_dir_all(&out);
        let options = coop_runs::RunOptions {
            out_dir: Some(out.clone()),
            ..Default::default()
        };
        let summary = coop_runs::run_scenario(&s, options).unwrap().summary;
        let arms: Vec<String> = s.arms.iter().map(|a| a.name.clone()).collect();
        (summary, coop_log::read(out.join("run.mcap")).unwrap(), arms)
    };
    let (_, point_log, _) = run("point", None);
    assert!(point_log.channel(TORSION_TOPIC).is_none());
    let (soft, log, arms) = run("soft", Some(0.01));
    assert!(soft.ok, "{:?}", soft.reason);
    assert_eq!(
        log.channel(CONTACTS_TOPIC).unwrap().schema,
        point_log.channel(CONTACTS_TOPIC).unwrap().schema
    );
    let torsion = log.messages(TORSION_TOPIC).unwrap();
    let contacts = log.messages(CONTACTS_TOPIC).unwrap();
    assert_eq!(torsion.len(), contacts.len());
    assert!(torsion.len() > 10);
    let mut margin = f64::INFINITY;
    let mut torque = 0.0f64;
    for (tm, cm) in torsion.iter().zip(&contacts) {
        assert_eq!(tm.log_time, cm.log_time);
        for a in &arms {
            let tau = tm.value[a]["torsional_torque"].as_f64().unwrap();
            let rate = tm.value[a]["spin_rate"].as_f64().unwrap();
            let mode = tm.value[a]["torsion_mode"].as_f64().unwrap();
            let f_n = cm.value[a]["normal_force"].as_f64().unwrap();
            assert!(tau.is_finite() && rate.is_finite() && (mode == 0.0 || mode == 1.0));
            if f_n > 0.0 {
                margin = margin.min((MU_T * f_n - tau.abs()) / (MU_T * f_n));
            }
            torque = torque.max(tau.abs());
        }
    }
    let c = soft.contact.clone().unwrap();
    let reported = c.min_friction_margin.unwrap();
    eprintln!(
        "soft fingers: largest |τ_n| {torque:.4e} N m, torsional margin at the logged samples \
         {margin:.4}, summary margin {reported:.4}, slip time {:.3} s",
        c.slip_time
    );
    assert!(torque > 0.0, "the fingers carry torque");
    assert!(reported <= margin + 1e-12, "{reported} vs {margin}");
    let (weak, _, _) = run("weak", Some(1e-5));
    let c = weak.contact.clone().unwrap();
    let kinds: Vec<&str> = weak.events.iter().map(|e| e.kind.name()).collect();
    eprintln!(
        "μ_t = 1e-5 m: slip time {:.3} s, margin {:?}, events {kinds:?}",
        c.slip_time, c.min_friction_margin
    );
    assert!(
        c.slip_time > 0.0 && kinds.contains(&"slip_start"),
        "{c:?} {kinds:?}"
    );
}
