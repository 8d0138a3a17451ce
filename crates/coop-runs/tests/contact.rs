//! Frictional contact grasps in the constrained plant: the analytic hold/slip threshold of an
//! object squeezed by two point contacts against gravity (planar and spatial), a passive drop,
//! sliding to rest with the energy ledger closed, the convergence order under step refinement,
//! the structured solve against the stacked oracle with contacts, and
//! the scenario keys' refusals.

// Index loops over the two contacts' arrays at once are the clearest form here.
#![allow(clippy::needless_range_loop)]

use std::path::PathBuf;

use coop_dynamics::{crba, gravity, jacobian, Chain, Workspace};
use coop_sim::disturbance::{Disturbance, DisturbanceSpec};
use coop_sim::integrator::Rk4;
use coop_sim::plant::ConstrainedPlantOde;
use coop_sim::pose::SimPose;
use coop_system::{
    ConstrainedPlant, ContactGrasp, ContactMode, GraspSpec, Object, ObjectPose, ObjectSpace,
    PlantOptions,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

pub(crate) fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Arms, object, gravity, object pose and a joint guess.
pub(crate) struct Setup {
    pub(crate) chains: Vec<Chain>,
    pub(crate) object: Object,
    pub(crate) gravity: Vector3<f64>,
    pub(crate) x0: ObjectPose,
    pub(crate) q_guess: Vec<f64>,
}

/// The paper's planar pair (two-link arms, the 0.2 kg bar, gravity −y).
fn planar() -> Setup {
    let urdf = repo().join("robots/two_link.urdf");
    let chain = |x: f64| {
        let mut c = Chain::from_urdf_file(&urdf, "base_link", "tool").unwrap();
        c.set_base_pose(Isometry3::translation(x, 0.0, 0.0));
        c
    };
    Setup {
        chains: vec![chain(-0.25), chain(0.25)],
        object: Object::from_toml_file(repo().join("objects/paper_bar.toml")).unwrap(),
        gravity: Vector3::new(0.0, -9.81, 0.0),
        x0: ObjectPose::planar(0.0, 0.35, 0.0),
        q_guess: vec![0.6, 1.2, 2.5, -1.2],
    }
}

/// Two UR5 arms at the end faces of the 2 kg box (gravity −z).
pub(crate) fn spatial() -> Setup {
    let urdf = repo().join("robots/ur5.urdf");
    let mut left = Chain::from_urdf_file(&urdf, "base_link", "tool0").unwrap();
    left.set_base_pose(Isometry3::translation(-0.6, 0.0, 0.0));
    let mut right = Chain::from_urdf_file(&urdf, "base_link", "tool0").unwrap();
    right.set_base_pose(Isometry3::from_parts(
        Translation3::new(0.6, 0.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
    ));
    let q1 = [0.0, -1.0, 1.6, -2.2, -1.57, 0.3];
    Setup {
        chains: vec![left, right],
        object: Object::from_toml_file(repo().join("objects/box.toml")).unwrap(),
        gravity: Vector3::new(0.0, 0.0, -9.81),
        x0: ObjectPose::Spatial(Isometry3::translation(0.0, 0.0, 0.3)),
        q_guess: [q1, q1].concat(),
    }
}

pub(crate) const MU: f64 = 0.5;

/// The plant with point grasps on `left`/`right` made contacts with friction `mu` (default
/// normals), the arms placed on the grasps at rest.
fn contact_plant(s: &Setup, mu: f64) -> (ConstrainedPlant, Vec<f64>) {
    contact_plant_with(s, mu, None)
}

/// [`contact_plant`] with torsional friction `mu_t` (soft fingers) or none.
pub(crate) fn contact_plant_with(
    s: &Setup,
    mu: f64,
    mu_t: Option<f64>,
) -> (ConstrainedPlant, Vec<f64>) {
    let options = PlantOptions {
        gravity: s.gravity,
        ..PlantOptions::default()
    };
    let grasps = vec![GraspSpec::point("left"), GraspSpec::point("right")];
    let kind = s.object.kind;
    let contacts: Vec<Option<ContactGrasp>> = ["left", "right"]
        .iter()
        .map(|g| {
            let pose = s.object.grasp(g).unwrap().pose;
            let n = ContactGrasp::default_normal(kind, &pose).unwrap();
            Some(ContactGrasp::new(kind, mu, mu_t, n).unwrap())
        })
        .collect();
    let mut plant = ConstrainedPlant::with_contacts(
        s.chains.clone(),
        s.object.clone(),
        grasps,
        &contacts,
        options,
    )
    .unwrap();
    let q = plant.place_arms(&s.x0, &s.q_guess).unwrap();
    (plant, q)
}

/// The test's arm controller: τ_i = g_i(q) + J_iᵀ (λ_i − K (p_i − p_i⁰) − D ṗ_i) − D_q q̇_i,
/// applying the forces `lambda[i]` (world, on the object) at rest at the tips' start positions
/// p_i⁰, with a stiffness that holds the tips (a squeeze with constant forces is unstable: the
/// compressed object turns away).
pub(crate) struct Holder {
    chains: Vec<Chain>,
    ws: Vec<Workspace>,
    pub(crate) lambda: Vec<Vector3<f64>>,
    p0: Vec<Vector3<f64>>,
    rows: usize,
    /// Soft fingers: the torques (world, on the object) the tips apply, and their start
    /// orientations held with [`ROT_STIFFNESS`] (none: the tips' orientations are free).
    pub(crate) torque: Option<HeldTorques>,
}

/// A soft-finger holder's torques on the object and its tips' start orientations.
type HeldTorques = (Vec<Vector3<f64>>, Vec<UnitQuaternion<f64>>);

/// The soft-finger holder's orientation stiffness (N m/rad) and damping (N m s/rad).
const ROT_STIFFNESS: f64 = 50.0;
const ROT_DAMPING: f64 = 2.0;

const STIFFNESS: f64 = 2000.0;
const DAMPING: f64 = 60.0;
const JOINT_DAMPING: f64 = 0.5;

impl Holder {
    pub(crate) fn new(plant: &ConstrainedPlant, q: &[f64], lambda: Vec<Vector3<f64>>) -> Holder {
        let asm = plant.assembly();
        let chains: Vec<Chain> = asm.arms.iter().map(|a| Chain::clone(&a.chain)).collect();
        let mut ws: Vec<Workspace> = chains.iter().map(Workspace::new).collect();
        let mut p0 = Vec::new();
        for (i, a) in asm.arms.iter().enumerate() {
            jacobian(
                &chains[i],
                &mut ws[i],
                &q[a.joint_offset..a.joint_offset + a.dof],
            )
            .unwrap();
            p0.push(ws[i].tip_pose.translation.vector);
        }
        let rows = if asm.object.kind == ObjectSpace::Planar {
            2
        } else {
            3
        };
        Holder {
            chains,
            ws,
            lambda,
            p0,
            rows,
            torque: None,
        }
    }

    /// Holds the tips' orientations too, applying the torques `torque` (world, on the object).
    pub(crate) fn hold_orientation(&mut self, torque: Vec<Vector3<f64>>) {
        let r0 = self.ws.iter().map(|w| w.tip_pose.rotation).collect();
        self.torque = Some((torque, r0));
    }

    pub(crate) fn torques(&mut self, q: &[f64], qd: &[f64], tau: &mut [f64]) {
        let mut o = 0;
        for (i, c) in self.chains.iter().enumerate() {
            let n = c.dof();
            let ws = &mut self.ws[i];
            gravity(c, ws, &q[o..o + n]).unwrap();
            jacobian(c, ws, &q[o..o + n]).unwrap();
            let mut v = Vector3::zeros();
            for k in 0..3 {
                for j in 0..n {
                    v[k] += ws.jacobian[(k, j)] * qd[o + j];
                }
            }
            let f = self.lambda[i]
                - STIFFNESS * (ws.tip_pose.translation.vector - self.p0[i])
                - DAMPING * v;
            for j in 0..n {
                let mut t = ws.gravity_torque[j] - JOINT_DAMPING * qd[o + j];
                for k in 0..self.rows {
                    t += ws.jacobian[(k, j)] * f[k];
                }
                tau[o + j] = t;
            }
            if let Some((torque, r0)) = &self.torque {
                let mut w = Vector3::zeros();
                for k in 0..3 {
                    for j in 0..n {
                        w[k] += ws.jacobian[(3 + k, j)] * qd[o + j];
                    }
                }
                let err = (ws.tip_pose.rotation * r0[i].inverse()).scaled_axis();
                let m = torque[i] - ROT_STIFFNESS * err - ROT_DAMPING * w;
                for j in 0..n {
                    for k in 0..3 {
                        tau[o + j] += ws.jacobian[(3 + k, j)] * m[k];
                    }
                }
            }
            o += n;
        }
    }
}

/// The tip's position in the object frame (where it touches the object).
pub(crate) fn tip_on_object(plant: &ConstrainedPlant, i: usize, x0: &ObjectPose) -> Vector3<f64> {
    let p = plant.workspace(i).tip_pose.translation.vector;
    x0.to_isometry()
        .inverse_transform_point(&nalgebra::Point3::from(p))
        .coords
}

/// Runs the squeeze test for `seconds` at step `h`: each contact pushes with `f` along its normal
/// and carries half the weight tangentially. Returns the largest displacement of a tip on the
/// object and the plant's slip distance.
fn squeeze<P: SimPose<D>, const D: usize>(s: &Setup, f: f64, seconds: f64, h: f64) -> (f64, f64) {
    let (plant, q) = contact_plant(s, MU);
    let m = s.object.mass;
    let up = -s.gravity / s.gravity.norm();
    let normals: Vec<Vector3<f64>> = (0..2)
        .map(|i| plant.contact_status(i).unwrap().normal)
        .collect();
    let lambda: Vec<Vector3<f64>> = normals
        .iter()
        .map(|n| f * n + 0.5 * m * s.gravity.norm() * up)
        .collect();
    let mut holder = Holder::new(&plant, &q, lambda);
    let start: Vec<Vector3<f64>> = (0..2).map(|i| tip_on_object(&plant, i, &s.x0)).collect();
    let nq = q.len();
    let pose = P::from_system(&s.x0).unwrap();
    let dist = Disturbance::new(&DisturbanceSpec::default(), D).unwrap();
    let mut sim = ConstrainedPlantOde::<P, D>::new(plant, dist, true);
    let mut x = vec![0.0; sim.state_len()];
    sim.init_state(&q, &vec![0.0; nq], &pose, &[0.0; D], &mut x);
    let mut rk = Rk4::new(x.len());
    let steps = (seconds / h).round() as usize;
    let mut worst = 0.0f64;
    for k in 0..steps {
        let (qk, qdk, _, _) = sim.split(&x);
        holder.torques(qk, qdk, &mut sim.tau);
        rk.step(&mut sim, k as f64 * h, h, &mut x).unwrap();
        let (_, _, flat, _) = sim.split(&x);
        let x0 = P::read_flat(flat).to_system();
        for (i, st) in start.iter().enumerate() {
            worst = worst.max((tip_on_object(sim.plant(), i, &x0) - st).norm());
        }
        if std::env::var("CONTACT_DEBUG").is_ok() && k % 100 == 0 {
            let st = sim.plant().contact_status(0).unwrap();
            eprintln!(
                "t {:.3} worst {worst:.3e} {:?} fn {:.4} ft {:.4} v {:.3e} x {:?}",
                k as f64 * h,
                st.mode,
                st.normal_force,
                st.tangential_force,
                st.slip_speed,
                &x[2 * nq..]
            );
        }
    }
    let slip = (0..2)
        .map(|i| sim.plant().contact_status(i).unwrap().slip_distance)
        .fold(0.0, f64::max);
    (worst, slip)
}

/// The threshold f* = m g / (2 μ): holds at 1.01 f* (tip on the object moves < 1e-5 m over 5 s),
/// slips at 0.99 f*.
fn threshold<P: SimPose<D>, const D: usize>(s: &Setup) {
    let fstar = s.object.mass * s.gravity.norm() / (2.0 * MU);
    let (moved, slip) = squeeze::<P, D>(s, 1.01 * fstar, 5.0, 1e-3);
    eprintln!(
        "1.01 f*: tip moved {moved:.3e} m on the object, slip distance {slip:.3e} m over 5 s"
    );
    assert!(
        moved < 1e-5 && slip < 1e-5,
        "holds at 1.01 f*: moved {moved:.3e} m, slip {slip:.3e} m"
    );
    let (moved, slip) = squeeze::<P, D>(s, 0.99 * fstar, 1.0, 1e-3);
    eprintln!(
        "0.99 f*: tip moved {moved:.3e} m on the object, slip distance {slip:.3e} m over 1 s"
    );
    assert!(
        moved > 1e-3 && slip > 1e-3,
        "slips at 0.99 f*: moved {moved:.3e} m, slip {slip:.3e} m"
    );
}

#[test]
fn planar_contacts_hold_above_and_slip_below_the_analytic_threshold() {
    threshold::<Vector3<f64>, 3>(&planar());
}

#[test]
fn spatial_contacts_hold_above_and_slip_below_the_analytic_threshold() {
    threshold::<Isometry3<f64>, 6>(&spatial());
}

#[test]
fn contacts_on_a_rigid_grasp_or_with_torsion_are_refused() {
    let s = spatial();
    let options = PlantOptions {
        gravity: s.gravity,
        ..PlantOptions::default()
    };
    let grasps = vec![GraspSpec::rigid("left"), GraspSpec::point("right")];
    let mut plant =
        ConstrainedPlant::new(s.chains.clone(), s.object.clone(), grasps, options).unwrap();
    let c = ContactGrasp::new(ObjectSpace::Spatial, 0.5, None, Vector3::x()).unwrap();
    let e = plant
        .set_contacts(&[Some(c), None])
        .unwrap_err()
        .to_string();
    assert!(e.contains("arm 0") && e.contains("rigid"), "{e}");
    assert!(ContactGrasp::new(ObjectSpace::Spatial, 0.0, None, Vector3::x()).is_err());
    assert!(ContactGrasp::new(ObjectSpace::Spatial, 0.5, None, Vector3::zeros()).is_err());
    assert!(ContactGrasp::new(ObjectSpace::Planar, 0.5, Some(0.01), Vector3::x()).is_err());
    assert_eq!(
        ContactGrasp::new(ObjectSpace::Spatial, 0.5, None, Vector3::x())
            .unwrap()
            .normal,
        Vector3::x()
    );
    let _ = ContactMode::Open;
}

/// A planar run with the contacts' normal forces `f(t)` (N), the weight replaced by a constant
/// environment force F_d = m g (up the y axis as −F_d enters) on the object only, zero gravity
/// (so that the ledger has no potential energy): returns the per-step states and the plant.
struct Ledger {
    /// Kinetic energy of arms + object at the end, J.
    kinetic: f64,
    /// Work of the joint torques (held over each step: τᵀ Δq), J.
    work_tau: f64,
    /// Work of the environment force (−F_dᵀ Δx0), J.
    work_env: f64,
    /// Friction dissipation Σ μ f_n Δs (trapezoidal f_n), J.
    dissipated: f64,
    /// Largest slip distance of a contact, m.
    slip: f64,
    /// Final modes and slip speeds.
    modes: Vec<(ContactMode, f64)>,
}

fn kinetic_energy(chains: &[Chain], ws: &mut [Workspace], s: &Setup, x: &[f64], nq: usize) -> f64 {
    let (q, qd) = (&x[..nq], &x[nq..2 * nq]);
    let mut e = 0.0;
    let mut o = 0;
    for (c, w) in chains.iter().zip(ws.iter_mut()) {
        let n = c.dof();
        crba(c, w, &q[o..o + n]).unwrap();
        for a in 0..n {
            for b in 0..n {
                e += 0.5 * qd[o + a] * w.mass_matrix[(a, b)] * qd[o + b];
            }
        }
        o += n;
    }
    let v0 = &x[2 * nq + 3..];
    let m = s.object.mass;
    let izz = s.object.inertia[(2, 2)];
    e + 0.5 * m * (v0[0] * v0[0] + v0[1] * v0[1]) + 0.5 * izz * v0[2] * v0[2]
}

fn ledger(f: impl Fn(f64) -> f64, seconds: f64, h: f64) -> Ledger {
    let mut s = planar();
    let weight = s.object.mass * 9.81;
    s.gravity = Vector3::zeros();
    let (plant, q) = contact_plant(&s, MU);
    let normals: Vec<Vector3<f64>> = (0..2)
        .map(|i| plant.contact_status(i).unwrap().normal)
        .collect();
    let up = Vector3::y();
    let mut holder = Holder::new(&plant, &q, vec![Vector3::zeros(); 2]);
    let chains = holder.chains.clone();
    let mut ws: Vec<Workspace> = chains.iter().map(Workspace::new).collect();
    let nq = q.len();
    let spec = DisturbanceSpec {
        constant: Some(vec![0.0, weight, 0.0]),
        ..Default::default()
    };
    let dist = Disturbance::new(&spec, 3).unwrap();
    let mut sim = ConstrainedPlantOde::<Vector3<f64>, 3>::new(plant, dist, true);
    let mut x = vec![0.0; sim.state_len()];
    sim.init_state(
        &q,
        &vec![0.0; nq],
        &<Vector3<f64> as SimPose<3>>::from_system(&s.x0).unwrap(),
        &[0.0; 3],
        &mut x,
    );
    let mut rk = Rk4::new(x.len());
    let e0 = kinetic_energy(&chains, &mut ws, &s, &x, nq);
    let (mut work_tau, mut work_env, mut dissipated) = (0.0, 0.0, 0.0);
    let mut fn_prev = [0.0f64; 2];
    let steps = (seconds / h).round() as usize;
    for k in 0..steps {
        let t = k as f64 * h;
        for i in 0..2 {
            holder.lambda[i] = f(t) * normals[i] + 0.5 * weight * up;
        }
        let (qk, qdk, _, _) = sim.split(&x);
        holder.torques(qk, qdk, &mut sim.tau);
        let before = x.clone();
        let slip_before: Vec<f64> = (0..2)
            .map(|i| sim.plant().contact_status(i).unwrap().slip_distance)
            .collect();
        rk.step(&mut sim, t, h, &mut x).unwrap();
        for j in 0..nq {
            work_tau += sim.tau[j] * (x[j] - before[j]);
        }
        work_env -= weight * (x[2 * nq + 1] - before[2 * nq + 1]);
        for i in 0..2 {
            let st = sim.plant().contact_status(i).unwrap();
            let ds = st.slip_distance - slip_before[i];
            dissipated += MU * 0.5 * (fn_prev[i] + st.normal_force.max(0.0)) * ds;
            fn_prev[i] = st.normal_force.max(0.0);
        }
    }
    let kinetic = kinetic_energy(&chains, &mut ws, &s, &x, nq) - e0;
    let p = sim.plant();
    Ledger {
        kinetic,
        work_tau,
        work_env,
        dissipated,
        slip: (0..2)
            .map(|i| p.contact_status(i).unwrap().slip_distance)
            .fold(0.0, f64::max),
        modes: (0..2)
            .map(|i| {
                let st = p.contact_status(i).unwrap();
                (st.mode, st.slip_speed)
            })
            .collect(),
    }
}

/// Sliding to rest: the squeeze is below the threshold for 0.1 s (the object slides down between
/// the tips), then 1.5 f* (friction stops it). The contacts end sticking at rest, and the energy
/// ledger closes: ΔT = W_τ + W_env − D with the friction dissipation D = ∫ μ f_n |v_t| dt > 0 (no
/// energy gained or lost besides).
#[test]
fn sliding_to_rest_closes_the_energy_ledger() {
    let fstar = 0.2 * 9.81 / (2.0 * MU);
    let l = ledger(
        |t| if t < 0.1 { 0.8 * fstar } else { 1.5 * fstar },
        1.0,
        1e-4,
    );
    let residual = l.kinetic - (l.work_tau + l.work_env - l.dissipated);
    eprintln!(
        "ΔT {:.6e} J, W_τ {:.6e} J, W_env {:.6e} J, D {:.6e} J, residual {:.3e} J, slip {:.4e} m, modes {:?}",
        l.kinetic, l.work_tau, l.work_env, l.dissipated, residual, l.slip, l.modes
    );
    assert!(l.slip > 1e-3, "the object slid: {:.3e} m", l.slip);
    assert!(l.dissipated > 0.0);
    for (mode, speed) in &l.modes {
        assert_eq!(*mode, ContactMode::Stick);
        assert!(*speed < 1e-6, "at rest on the tips: {speed:.3e} m/s");
    }
    assert!(
        residual.abs() < 1e-3 * l.dissipated,
        "ledger residual {residual:.3e} J against dissipation {:.3e} J",
        l.dissipated
    );
}

/// A passive drop: the arms pull away, both contacts open and the object falls freely — its
/// energy ½ v0ᵀ M0 v0 + m g y stays (no contact force acts), and y follows y0 − g t²/2.
#[test]
fn a_dropped_object_falls_freely_with_its_energy_kept() {
    let s = planar();
    let (plant, q) = contact_plant(&s, MU);
    let normals: Vec<Vector3<f64>> = (0..2)
        .map(|i| plant.contact_status(i).unwrap().normal)
        .collect();
    let mut holder = Holder::new(&plant, &q, normals.iter().map(|n| -0.5 * n).collect());
    let nq = q.len();
    let dist = Disturbance::new(&DisturbanceSpec::default(), 3).unwrap();
    let mut sim = ConstrainedPlantOde::<Vector3<f64>, 3>::new(plant, dist, true);
    let mut x = vec![0.0; sim.state_len()];
    let pose = <Vector3<f64> as SimPose<3>>::from_system(&s.x0).unwrap();
    sim.init_state(&q, &vec![0.0; nq], &pose, &[0.0; 3], &mut x);
    let mut rk = Rk4::new(x.len());
    let (m, g, izz) = (s.object.mass, 9.81, s.object.inertia[(2, 2)]);
    let energy = |x: &[f64]| {
        let v0 = &x[2 * nq + 3..];
        0.5 * m * (v0[0] * v0[0] + v0[1] * v0[1])
            + 0.5 * izz * v0[2] * v0[2]
            + m * g * x[2 * nq + 1]
    };
    let e0 = energy(&x);
    let h = 1e-3;
    let mut worst_e = 0.0f64;
    let mut worst_y = 0.0f64;
    for k in 0..300 {
        let (qk, qdk, _, _) = sim.split(&x);
        holder.torques(qk, qdk, &mut sim.tau);
        rk.step(&mut sim, k as f64 * h, h, &mut x).unwrap();
        let t = (k + 1) as f64 * h;
        worst_e = worst_e.max((energy(&x) - e0).abs());
        worst_y = worst_y.max((x[2 * nq + 1] - (0.35 - 0.5 * g * t * t)).abs());
    }
    eprintln!("drop: |ΔE| ≤ {worst_e:.3e} J, |y − y0 + g t²/2| ≤ {worst_y:.3e} m over 0.3 s");
    for i in 0..2 {
        assert_eq!(
            sim.plant().contact_status(i).unwrap().mode,
            ContactMode::Open
        );
    }
    assert!(worst_e < 1e-12 * m * g, "energy drift {worst_e:.3e} J");
    assert!(worst_y < 1e-12, "free fall {worst_y:.3e} m");
}

/// Sliding to rest under step refinement: the squeeze below the threshold for 0.1 s, then 1.5 f*
/// (the contacts stop slipping at a time inside some step). The controller's period is fixed
/// (1 ms) and the plant's step h = 1 ms / k; the object's pose and the joint angles at 0.5 s
/// converge at first order in h: a slip → stick transition is taken at the end of the step in
/// which the relative velocity reverses, and the contact point moves at step ends.
#[test]
fn sliding_to_rest_converges_at_first_order() {
    let s = planar();
    let weight = s.object.mass * 9.81;
    let fstar = weight / (2.0 * MU);
    let run = |k: usize| {
        let (plant, q) = contact_plant(&s, MU);
        let normals: Vec<Vector3<f64>> = (0..2)
            .map(|i| plant.contact_status(i).unwrap().normal)
            .collect();
        let mut holder = Holder::new(&plant, &q, vec![Vector3::zeros(); 2]);
        let nq = q.len();
        let dist = Disturbance::new(&DisturbanceSpec::default(), 3).unwrap();
        let mut sim = ConstrainedPlantOde::<Vector3<f64>, 3>::new(plant, dist, true);
        let mut x = vec![0.0; sim.state_len()];
        let pose = <Vector3<f64> as SimPose<3>>::from_system(&s.x0).unwrap();
        sim.init_state(&q, &vec![0.0; nq], &pose, &[0.0; 3], &mut x);
        let mut rk = Rk4::new(x.len());
        let period = 1e-3;
        let h = period / k as f64;
        for p in 0..500 {
            let t = p as f64 * period;
            let f = if t < 0.1 { 0.8 * fstar } else { 1.5 * fstar };
            for i in 0..2 {
                holder.lambda[i] = f * normals[i] + 0.5 * weight * Vector3::y();
            }
            let (qk, qdk, _, _) = sim.split(&x);
            holder.torques(qk, qdk, &mut sim.tau);
            for j in 0..k {
                rk.step(&mut sim, t + j as f64 * h, h, &mut x).unwrap();
            }
        }
        let mut out = x[..nq].to_vec();
        out.extend_from_slice(&x[2 * nq..2 * nq + 3]);
        out
    };
    let reference = run(256);
    let err = |k: usize| {
        run(k)
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let ks = [1, 2, 4, 8, 16, 32];
    let e: Vec<f64> = ks.iter().map(|&k| err(k)).collect();
    // Least-squares slope of log e against log h: the transition is found at the end of the
    // step in which it happens, so the error per h is erratic (the detection delay is anywhere in
    // [0, h)) while its bound falls as h.
    let slope = order_of(&ks, &e);
    eprintln!("errors {e:?} at h = 1 ms / {ks:?}: least-squares order {slope:.2}");
    assert!(
        e[0] > 1e-9,
        "the transition leaves an error to measure: {:.3e}",
        e[0]
    );
    assert!(
        slope > 0.9,
        "observed order {slope:.2} (at least first order expected)"
    );
    assert!(e[5] < e[0] / 32.0, "the error falls at least as h: {e:?}");
}

/// The least-squares slope of log₂ e against log₂ h for the errors `e` at h = h₀ / k: the
/// observed order of convergence.
pub(crate) fn order_of(ks: &[usize], e: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = ks
        .iter()
        .zip(e)
        .map(|(&k, &v)| (-(k as f64).log2(), v.log2()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>()
}

/// With contacts in every mode, the structured solve equals the stacked (dense) oracle.
#[test]
fn structured_and_dense_solves_agree_with_contacts() {
    for s in [planar(), spatial()] {
        let (mut plant, q) = contact_plant(&s, MU);
        let nq = q.len();
        let d = plant.assembly().dim;
        let normals: Vec<Vector3<f64>> = (0..2)
            .map(|i| plant.contact_status(i).unwrap().normal)
            .collect();
        let m = s.object.mass * s.gravity.norm();
        let up = -s.gravity / s.gravity.norm();
        let qd: Vec<f64> = (0..nq).map(|j| 0.01 * (j as f64).sin()).collect();
        let v0 = vec![0.0; d];
        // Sticking (1.5 f*), slipping (0.5 f*), one contact pulling (opens).
        for (fl, fr) in [(1.5, 1.5), (0.5, 0.5), (-1.0, 1.5)] {
            let fstar = m / (2.0 * MU);
            let lambda = vec![
                fl * fstar * normals[0] + 0.5 * m * up,
                fr * fstar * normals[1] + 0.5 * m * up,
            ];
            let holder = Holder::new(&plant, &q, lambda);
            let mut h2 = holder;
            let mut tau = vec![0.0; nq];
            h2.torques(&q, &vec![0.0; nq], &mut tau);
            let fd = vec![0.0; d];
            plant.set_solver(coop_system::PlantSolver::Structured);
            let a = plant
                .constrained_accelerations(&q, &qd, &s.x0, &v0, &tau, &fd)
                .unwrap()
                .clone();
            plant.set_solver(coop_system::PlantSolver::Dense);
            let b = plant
                .constrained_accelerations(&q, &qd, &s.x0, &v0, &tau, &fd)
                .unwrap()
                .clone();
            let scale = 1.0 + a.qdd.amax() + a.grasp_forces.amax();
            assert!((&a.qdd - &b.qdd).amax() < 1e-9 * scale, "q̈ ({fl}, {fr})");
            assert!((&a.vd0 - &b.vd0).amax() < 1e-9 * scale, "v̇0 ({fl}, {fr})");
            assert!(
                (&a.grasp_forces - &b.grasp_forces).amax() < 1e-9 * scale,
                "λ ({fl}, {fr})"
            );
        }
    }
}

/// examples/friction_grasp/common.toml with `edit(text)` applied, written to a fresh directory
/// (paths made absolute), with its object file's `extra` grasp keys; the loader's or the
/// setup's error text.
fn scenario_error(name: &str, edit: impl Fn(String) -> String, object_extra: &str) -> String {
    let root = repo();
    let ex = root.join("examples/friction_grasp");
    let d = std::env::temp_dir().join(format!("coop-contact-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let obj = std::fs::read_to_string(root.join("examples/dual_two_link/object.toml")).unwrap();
    let obj = obj.replace(
        "[grasps.right]\n",
        &format!("{object_extra}\n[grasps.right]\n"),
    );
    std::fs::write(d.join("object.toml"), obj).unwrap();
    let text = std::fs::read_to_string(ex.join("common.toml"))
        .unwrap()
        .replace("../../robots/", &format!("{}/robots/", root.display()))
        .replace("\"../dual_two_link/object.toml\"", "\"object.toml\"")
        .replace("duration = 10.0", "duration = 0.01");
    let p = d.join("s.toml");
    std::fs::write(&p, edit(text)).unwrap();
    let loaded = coop_scenario::Scenario::load(&p, Some("ctc"));
    let r = loaded.as_ref().map_err(|e| e.to_string()).and_then(|s| {
        coop_sim::Simulation::new(s)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    let e = match r {
        Ok(()) => panic!("{name}: accepted"),
        Err(e) => e,
    };
    // `coop check` refuses what `coop run` refuses.
    if let Ok(s) = &loaded {
        let f = coop_runs::feasibility::check(s, 20).unwrap();
        assert!(
            f.problems > 0,
            "{name}: coop check passed what coop run refuses: {e}"
        );
    }
    e
}

#[test]
fn contact_keys_are_refused_with_the_key_named() {
    let once = |from: &'static str, to: &'static str| move |t: String| t.replacen(from, to, 1);
    let e = scenario_error("nofriction", once("friction = 0.5\n", ""), "");
    assert!(
        e.contains("`arms.left.friction`") && e.contains("needs its friction"),
        "{e}"
    );
    let e = scenario_error("zerofriction", once("friction = 0.5", "friction = 0.0"), "");
    assert!(
        e.contains("`arms.left.friction`") && e.contains("> 0"),
        "{e}"
    );
    let e = scenario_error(
        "pointfriction",
        once("grasp_kind = \"contact\"", "grasp_kind = \"point\""),
        "",
    );
    assert!(
        e.contains("`arms.left.friction`") && e.contains("only a contact grasp"),
        "{e}"
    );
    let e = scenario_error(
        "torsion",
        once(
            "friction = 0.5",
            "friction = 0.5\ntorsional_friction = 0.01",
        ),
        "",
    );
    assert!(
        e.contains("`arms.left.torsional_friction`") && e.contains("spatial object"),
        "{e}"
    );
    let e = scenario_error(
        "reduced",
        once("plant = \"constrained\"", "plant = \"reduced\""),
        "",
    );
    assert!(
        e.contains("`arms.left.grasp_kind`") && e.contains("constrained"),
        "{e}"
    );
    let e = scenario_error(
        "both",
        once(
            "squeeze = 5.0",
            "squeeze = 5.0\ninternal_force = [0.0, 0.0, 0.0, 0.0]",
        ),
        "",
    );
    assert!(
        e.contains("`simulation.squeeze`") && e.contains("not both"),
        "{e}"
    );
    let e = scenario_error("negative", once("squeeze = 5.0", "squeeze = -1.0"), "");
    assert!(
        e.contains("`simulation.squeeze`") && e.contains(">= 0"),
        "{e}"
    );
    let e = scenario_error(
        "nocontacts",
        |t: String| t.replace("grasp_kind = \"contact\"\nfriction = 0.5\n", ""),
        "",
    );
    assert!(
        e.contains("`simulation.squeeze`") && e.contains("no arm has one"),
        "{e}"
    );
    // Both normals along −x (the left one set so, the right one the default): pushing along
    // them moves the cube.
    let e = scenario_error("parallel", |t| t, "normal = [-1.0, 0.0]");
    assert!(
        e.contains("`simulation.squeeze`") && e.contains("cannot squeeze") && e.contains("`left`"),
        "{e}"
    );
    let e = scenario_error("zeronormal", |t| t, "normal = [0.0, 0.0]");
    assert!(
        e.contains("grasps.left.normal") && e.contains("non-zero"),
        "{e}"
    );
}

/// What a run with contact grasps reports (examples/friction_grasp, CTC): held at 6 N nothing
/// slips; at 1 N the contacts slip from the first step, open, and the object drops — as events
/// and summary fields, which a run without contacts does not have.
#[test]
fn contact_runs_report_slip_opening_and_drop() {
    let file = repo().join("examples/friction_grasp/ctc.toml");
    let run = |f: f64| {
        let sets = [coop_scenario::Override::parse(&format!("simulation.squeeze={f:?}")).unwrap()];
        let options = coop_scenario::LoadOptions {
            sets: &sets,
            ..Default::default()
        };
        let mut s = coop_scenario::Scenario::load_with(&file, &options).unwrap();
        s.simulation.duration = 2.0;
        coop_runs::run_scenario(&s, coop_runs::RunOptions::default())
            .unwrap()
            .summary
    };
    let held = run(6.0);
    assert!(held.ok, "{:?}", held.reason);
    let c = held.contact.clone().unwrap();
    assert_eq!(c.max_slip_distance, vec![0.0, 0.0]);
    assert_eq!((c.slip_time, c.contact_lost), (0.0, None));
    assert!(c.min_friction_margin.unwrap() > 0.3, "{c:?}");
    let dropped = run(1.0);
    assert!(!dropped.ok);
    let kinds: Vec<&str> = dropped.events.iter().map(|e| e.kind.name()).collect();
    for k in ["slip_start", "contact_open", "drop"] {
        assert!(kinds.contains(&k), "{k} in {kinds:?}");
    }
    let c = dropped.contact.clone().unwrap();
    assert!(c.max_slip_distance.iter().all(|&d| d > 0.05), "{c:?}");
    assert!(c.slip_time > 0.1 && c.contact_lost.is_some(), "{c:?}");
    let json = serde_json::to_value(&dropped).unwrap();
    assert!(json.get("slip_time").is_some() && json.get("contact").is_none());
    // Without contact grasps the summary has none of these fields.
    let s = coop_scenario::Scenario::load(repo().join("examples/dual_two_link/ctc.toml"), None)
        .unwrap();
    let mut s = s;
    s.simulation.duration = 0.1;
    let plain = coop_runs::run_scenario(&s, coop_runs::RunOptions::default())
        .unwrap()
        .summary;
    let json = serde_json::to_value(&plain).unwrap();
    for k in [
        "max_slip_distance",
        "slip_time",
        "min_friction_margin",
        "contact_lost",
    ] {
        assert!(json.get(k).is_none(), "{k} in a summary without contacts");
    }
}

/// The distribution program with the contacts' friction cones (`[distribution] kind = "qp"`,
/// examples/friction_grasp, CTC): at a squeeze of 2 N the pseudo-inverse's split lets the cube
/// slip and drop; the program with the cones and a least normal force of 3 N (its bound binds:
/// the cones reach the program) carries it for the whole run without a slip.
#[test]
fn the_programs_cones_hold_where_the_pseudo_inverse_drops() {
    let file = repo().join("examples/friction_grasp/ctc.toml");
    let load = |sets: &[&str]| {
        let mut s = crate::common::load_with_sets(&file, None, sets).unwrap();
        s.simulation.duration = 2.0;
        s
    };
    let pinv = load(&["simulation.squeeze=2.0"]);
    let dropped = coop_runs::run_scenario(&pinv, coop_runs::RunOptions::default())
        .unwrap()
        .summary;
    assert!(dropped.contact.unwrap().contact_lost.is_some());
    let qp = load(&[
        "simulation.squeeze=2.0",
        "distribution.kind=\"qp\"",
        "distribution.objective=\"least_squeeze\"",
        "distribution.f_min=3.0",
    ]);
    let mut sim = coop_sim::Simulation::new(&qp).unwrap();
    let mut cones_bound = 0;
    while !sim.finished() {
        sim.step().unwrap();
        let r = sim.distribution_report().expect("the program ran");
        assert!(!r.infeasible, "t = {}", sim.time());
        cones_bound += (r.active_cones > 0) as usize;
    }
    let held = sim.finish().unwrap();
    assert!(held.ok, "{:?}", held.reason);
    let c = held.contact.unwrap();
    assert_eq!(c.max_slip_distance, vec![0.0, 0.0]);
    assert_eq!((c.slip_time, c.contact_lost), (0.0, None));
    assert!(c.min_friction_margin.unwrap() > 0.1, "{c:?}");
    assert!(cones_bound > 0, "the normal-force bound never bound");
}

/// The program's friction safety factor (`distribution.friction_scale`): examples/friction_grasp's
/// CTC pair with μ = 0.2 on both contacts, the 0.4-kg payload of its Monte Carlo and the
/// disturbance doubled. With the program's cones as the plant's (scale 1) the least squeeze puts
/// the commanded forces on the cones' edges, the plant's leave them and the cube drops; with the
/// cones at 0.8 μ it is carried for the whole run without a slip.
#[test]
fn a_friction_safety_factor_holds_where_the_plants_cones_drop() {
    let file = repo().join("examples/friction_grasp/ctc.toml");
    let run = |scale: f64| {
        let sets = [
            "arms.left.friction=0.2".to_string(),
            "arms.right.friction=0.2".to_string(),
            "object.file=\"payloads/cube_0.40.toml\"".to_string(),
            "disturbance.sinusoids.0.amplitude=[0.4, 0.4, 0.0]".to_string(),
            "distribution.kind=\"qp\"".to_string(),
            "distribution.objective=\"least_squeeze\"".to_string(),
            "distribution.f_min=1.0".to_string(),
            format!("distribution.friction_scale={scale:?}"),
        ];
        let mut s = crate::common::load_with_sets(&file, None, &sets).unwrap();
        s.simulation.duration = 2.0;
        coop_runs::run_scenario(&s, coop_runs::RunOptions::default())
            .unwrap()
            .summary
    };
    let dropped = run(1.0);
    assert!(!dropped.ok);
    let kinds: Vec<&str> = dropped.events.iter().map(|e| e.kind.name()).collect();
    assert!(kinds.contains(&"drop"), "{kinds:?}");
    let held = run(0.8);
    assert!(held.ok, "{:?}", held.reason);
    let c = held.contact.unwrap();
    assert_eq!(c.max_slip_distance, vec![0.0, 0.0]);
    assert_eq!((c.slip_time, c.contact_lost), (0.0, None));
    assert!(c.min_friction_margin.unwrap() > 0.0, "{c:?}");
    assert_eq!(held.qp_infeasible_steps, Some(0));
}

/// `coop check` on examples/friction_grasp (CTC): the squeeze the reference needs, from the
/// feed-forward wrench. The contacts face each other along the cube's x axis, so each carries half
/// of the wrench W = m ẍ0d + m g ŷ + F_d the arms apply (the pseudo-inverse split): tangential
/// W_y / 2, normal s ∓ W_x / 2 (left, right). The least squeeze at t is |W_y| / (2μ) + |W_x| / 2:
/// the static m g / (2μ) = 1.96 N plus, from F_d = [0.2 sin t, 0.2 cos t], up to √(0.2² + 0.1²)
/// = 0.2236 N (at tan t = 1/2), and the circle's ±4e-4 N; 2.1836 N in all. Evaluated here at the
/// check's sample times; a 2 N squeeze is reported as too small, a 0.05 N one as pulling.
#[test]
fn check_reports_the_squeeze_the_reference_needs() {
    let file = repo().join("examples/friction_grasp/ctc.toml");
    let check = |f: f64| {
        let sets = [coop_scenario::Override::parse(&format!("simulation.squeeze={f:?}")).unwrap()];
        let options = coop_scenario::LoadOptions {
            sets: &sets,
            ..Default::default()
        };
        let s = coop_scenario::Scenario::load_with(&file, &options).unwrap();
        coop_runs::feasibility::check(&s, 200).unwrap()
    };
    let (m, g, mu, r, w) = (0.2, 9.8, 0.5, 0.2, 0.1);
    let expected = (0..200)
        .map(|k| {
            let t = 10.0 * k as f64 / 199.0;
            let wx = -m * r * w * w * (w * t).cos() + 0.2 * t.sin();
            let wy = -m * r * w * w * (w * t).sin() + m * g + 0.2 * t.cos();
            wy.abs() / (2.0 * mu) + wx.abs() / 2.0
        })
        .fold(0.0, f64::max);
    assert!(
        (expected - (1.96 + 0.05f64.sqrt())).abs() < 1e-3,
        "{expected}"
    );
    let f = check(5.0);
    assert_eq!(f.problems, 0, "{:?}", f.findings);
    let sq = f.squeeze.clone().unwrap();
    let need = sq.required.unwrap().value;
    assert!((need - expected).abs() < 1e-6, "{need} vs {expected}");
    assert!(sq.suffices && sq.squeeze == Some(5.0), "{sq:?}");
    assert_eq!(f.contacts.len(), 2);
    for c in &f.contacts {
        // At 5 N: normal ≥ 5 − 0.1, tangential ≤ (1.96 + 0.2) / 2 + …: margin ≥ 0.55.
        let margin = c.min_friction_margin.unwrap().value;
        assert!(margin > 0.55 && margin < 0.6, "{c:?}");
        assert!(
            (c.min_normal_force.unwrap().value - 4.9).abs() < 1e-3,
            "{c:?}"
        );
    }
    let msg = |f: &coop_runs::feasibility::Feasibility, level, text: &str| {
        f.findings
            .iter()
            .any(|x| x.level == level && x.message.contains(text))
    };
    use coop_runs::feasibility::Level;
    assert!(msg(&f, Level::Ok, "simulation.squeeze = 5 N suffices"));
    // Below the need: warnings, not problems (the run works; the cube slips).
    let low = check(2.0);
    assert_eq!(low.problems, 0, "{:?}", low.findings);
    let sq = low.squeeze.clone().unwrap();
    assert!(!sq.suffices && (sq.required.unwrap().value - need).abs() < 1e-9);
    assert!(msg(&low, Level::Warn, "simulation.squeeze = 2 N is less"));
    assert!(msg(&low, Level::Warn, "it would slip"));
    assert!(low.contacts.iter().all(|c| {
        let m = c.min_friction_margin.unwrap().value;
        m < 0.0 && m > -0.2
    }));
    // 0.05 N cannot even keep the contacts closed against F_d's ±0.1 N along x.
    let pull = check(0.05);
    assert!(msg(&pull, Level::Warn, "the contact would pull"));
    assert!(pull
        .contacts
        .iter()
        .all(|c| c.min_normal_force.unwrap().value < 0.0));
    // Without contact grasps the report has no friction part.
    let plain = coop_scenario::Scenario::load(repo().join("examples/dual_two_link/ctc.toml"), None)
        .unwrap();
    let p = coop_runs::feasibility::check(&plain, 20).unwrap();
    assert!(p.contacts.is_empty() && p.squeeze.is_none());
    let json = serde_json::to_value(&p).unwrap();
    assert!(json.get("contacts").is_none() && json.get("squeeze").is_none());
}

/// examples/friction_grasp (CTC) at squeeze `f` for `seconds`, logged (with `/tf` and `/scene`,
/// as the example logs) into `dir`.
fn logged_friction_run(dir: &std::path::Path, f: f64, seconds: f64) -> coop_log::LogFile {
    let file = repo().join("examples/friction_grasp/ctc.toml");
    let sets = [coop_scenario::Override::parse(&format!("simulation.squeeze={f:?}")).unwrap()];
    let options = coop_scenario::LoadOptions {
        sets: &sets,
        ..Default::default()
    };
    let mut s = coop_scenario::Scenario::load_with(&file, &options).unwrap();
    s.simulation.duration = seconds;
    assert!(s.logging.frame_transforms);
    let _ = std::fs::remove_dir_all(dir);
    let options = coop_runs::RunOptions {
        out_dir: Some(dir.to_path_buf()),
        ..Default::default()
    };
    coop_runs::run_scenario(&s, options).unwrap();
    coop_log::read(dir.join("run.mcap")).unwrap()
}

/// A `foxglove.ArrowPrimitive` as JSON → (tail, vector from the tail to the head's tip, rgba).
fn arrow_of(a: &serde_json::Value) -> ([f64; 3], [f64; 3], [f64; 4]) {
    let num = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    let p = &a["pose"]["position"];
    let o = &a["pose"]["orientation"];
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        num(o, "w"),
        num(o, "x"),
        num(o, "y"),
        num(o, "z"),
    ));
    let length = num(a, "shaft_length") + num(a, "head_length");
    let v = q * Vector3::x() * length;
    let c = &a["color"];
    (
        [num(p, "x"), num(p, "y"), num(p, "z")],
        [v.x, v.y, v.z],
        [num(c, "r"), num(c, "g"), num(c, "b"), num(c, "a")],
    )
}

/// `/scene` of a run with contact grasps draws each contact's force as an arrow (entity
/// `<arm>/contact`): its head's tip at the arm's tip (the last point of the arm's line strip),
/// its vector the plant's grasp force on the object (`/grasp/forces`) × `CONTACT_ARROW_SCALE`,
/// green while the contact sticks and red while it slips (`/contacts`' mode), and no arrow once
/// it is open. At 6 N the contacts stick, at 1 N they slip and open (the object drops). The
/// channel's schema spells out `foxglove.ArrowPrimitive`; a run without contact grasps keeps
/// the schema without it and no arrow entity.
#[test]
fn scene_draws_each_contacts_force_as_an_arrow() {
    let base = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let mut seen = std::collections::BTreeMap::<&str, usize>::new();
    for (f, name) in [(6.0, "held"), (1.0, "dropped")] {
        let log = logged_friction_run(&base.join(format!("coop-scene-arrows-{name}")), f, 0.3);
        let schema = &log.channel(coop_log::topics::SCENE).unwrap().schema;
        assert_eq!(
            schema,
            &coop_log::foxglove::scene_update_schema_with_arrows().to_string()
        );
        let scene = log.messages(coop_log::topics::SCENE).unwrap();
        let forces = log.messages(coop_log::topics::GRASP_FORCES).unwrap();
        let contacts = log.messages(coop_runs::mcap_sink::CONTACTS_TOPIC).unwrap();
        assert_eq!(
            (scene.len(), forces.len()),
            (contacts.len(), contacts.len())
        );
        assert!(scene.len() >= 30, "{}", scene.len());
        for ((m, fm), cm) in scene.iter().zip(&forces).zip(&contacts) {
            assert_eq!((m.log_time, fm.log_time), (cm.log_time, cm.log_time));
            let entities = m.value["entities"].as_array().unwrap();
            for arm in ["left", "right"] {
                let id = coop_log::contact_entity(arm);
                let e = entities.iter().find(|e| e["id"] == id.as_str()).unwrap();
                assert_eq!(e["frame_id"], "world");
                let arrows = e["arrows"].as_array().unwrap();
                let mode = cm.value[arm]["mode"].as_f64().unwrap();
                if mode == 2.0 {
                    assert!(arrows.is_empty(), "an open contact has no arrow: {e}");
                    *seen.entry("open").or_default() += 1;
                    continue;
                }
                assert_eq!(arrows.len(), 1, "{e}");
                let (tail, v, rgba) = arrow_of(&arrows[0]);
                let (want, what) = match mode {
                    0.0 => (coop_log::STICK_COLOR, "stick"),
                    _ => (coop_log::SLIP_COLOR, "slip"),
                };
                *seen.entry(what).or_default() += 1;
                for k in 0..4 {
                    assert!((rgba[k] - want[k]).abs() < 1e-6, "{what}: {rgba:?}");
                }
                let fv = &fm.value[arm];
                let force = [fv["fx"].as_f64().unwrap(), fv["fy"].as_f64().unwrap(), 0.0];
                let strip = entities.iter().find(|e| e["id"] == arm).unwrap();
                let tip = strip["lines"][0]["points"]
                    .as_array()
                    .unwrap()
                    .last()
                    .unwrap();
                let tip =
                    [tip["x"].as_f64(), tip["y"].as_f64(), tip["z"].as_f64()].map(Option::unwrap);
                let scale = coop_log::CONTACT_ARROW_SCALE;
                for k in 0..3 {
                    // f32 text in /scene: 1e-6 relative, a few mm of arrow.
                    assert!(
                        (v[k] - scale * force[k]).abs() < 1e-6,
                        "{arm}: {v:?} vs {force:?}"
                    );
                    assert!(
                        (tail[k] + v[k] - tip[k]).abs() < 1e-6,
                        "{arm}: head {:?} vs tip {tip:?}",
                        tail[k] + v[k]
                    );
                }
            }
        }
    }
    eprintln!("contact arrows: {seen:?}");
    for what in ["stick", "slip", "open"] {
        assert!(seen.get(what).copied().unwrap_or(0) > 5, "{what}: {seen:?}");
    }
    // Without contact grasps: the schema without arrows, no arrow entity, every arrows list empty.
    let mut s = coop_scenario::Scenario::load(repo().join("examples/dual_two_link/ctc.toml"), None)
        .unwrap();
    s.simulation.duration = 0.05;
    s.logging.frame_transforms = true;
    let dir = base.join("coop-scene-arrows-bilateral");
    let _ = std::fs::remove_dir_all(&dir);
    let options = coop_runs::RunOptions {
        out_dir: Some(dir.clone()),
        ..Default::default()
    };
    coop_runs::run_scenario(&s, options).unwrap();
    let log = coop_log::read(dir.join("run.mcap")).unwrap();
    let schema = &log.channel(coop_log::topics::SCENE).unwrap().schema;
    assert_eq!(
        schema,
        &coop_log::foxglove::scene_update_schema().to_string()
    );
    assert!(!schema.contains("ArrowPrimitive"));
    let scene = log.messages(coop_log::topics::SCENE).unwrap();
    assert!(!scene.is_empty());
    for m in &scene {
        let entities = m.value["entities"].as_array().unwrap();
        assert_eq!(entities.len(), 3, "two arms and the object");
        assert!(entities
            .iter()
            .all(|e| e["arrows"].as_array().unwrap().is_empty()));
    }
}

/// The spatial ring of three UR5 arms around the 4 kg box (coop_runs::ring, `RingKind::Spatial`)
/// with its rigid grasps made frictional point contacts (μ = 0.5; the default normals, each grasp
/// frame's z axis, point at the box's centre, horizontal) and `simulation.squeeze = f` in place
/// of its internal force; `hold = true` keeps the box still at its start (zero reference
/// amplitudes, no start error).
fn spatial_contact_ring(dir: &std::path::Path, f: f64, hold: bool) -> coop_scenario::Scenario {
    spatial_contact_ring_with(dir, f, hold, "")
}

/// [`spatial_contact_ring`] with `extra` after each arm's `friction` line (a
/// `torsional_friction`, say).
pub(crate) fn spatial_contact_ring_with(
    dir: &std::path::Path,
    f: f64,
    hold: bool,
    extra: &str,
) -> coop_scenario::Scenario {
    let spec = coop_runs::ring::RingSpec {
        kind: coop_runs::ring::RingKind::Spatial,
        arms: 3,
        duration: 2.0,
        robots_dir: repo().join("robots"),
    };
    let path = coop_runs::ring::write_ring(&spec, dir).unwrap();
    let mut text = std::fs::read_to_string(&path).unwrap();
    text = text.replace(
        "grasp_kind = \"rigid\"",
        &format!("grasp_kind = \"contact\"\nfriction = {MU:?}{extra}"),
    );
    let line = text
        .lines()
        .find(|l| l.starts_with("internal_force = "))
        .unwrap()
        .to_string();
    text = text.replace(&line, &format!("squeeze = {f:?}"));
    if hold {
        text = text
            .replace(
                "amplitude = [0.05, 0.0, 0.05]",
                "amplitude = [0.0, 0.0, 0.0]",
            )
            .replace("rotation_amplitude = 0.3", "rotation_amplitude = 0.0")
            // The squeeze pushes along the normals of the start pose (world axes): a start off
            // the reference would tilt it against the reference's normals.
            .replace(
                "initial_pose_error = [0.02, 0.0, -0.02, 0.0, 0.1, 0.0]",
                "initial_pose_error = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
            );
    }
    std::fs::write(&path, text).unwrap();
    coop_scenario::Scenario::load(&path, None).unwrap()
}

/// `coop check`'s friction margin on a spatial object (`feasibility::check`): three contacts at
/// 120° around the box's vertical axis, normals horizontal, gravity −z. Held still, each contact
/// carries m g / 3 tangentially (the pseudo-inverse's split is symmetric), so the squeeze the
/// reference needs is m g / (3 μ) = 26.16 N and the margin at f is 1 − m g / (3 μ f), for every
/// contact, to rounding. With the ring's moving reference (±5 cm, ±0.3 rad about y) the need is
/// above the static one, by less than 10 %; a squeeze below it is a warning with negative margins.
#[test]
fn check_reports_the_friction_margin_of_a_spatial_contact_grasp() {
    use coop_runs::feasibility::Level;
    let base = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("coop-check-spatial-contacts");
    let (m, g) = (4.0, 9.81);
    let need = m * g / (3.0 * MU);
    let f = 40.0;
    let s = spatial_contact_ring(&base.join("held"), f, true);
    let still = coop_runs::feasibility::check(&s, 50).unwrap();
    assert_eq!(still.problems, 0, "{:?}", still.findings);
    let sq = still.squeeze.clone().unwrap();
    let required = sq.required.unwrap().value;
    eprintln!("held still: the reference needs {required:.6} N (m g / (3 mu) = {need:.6} N)");
    assert!(
        (required - need).abs() < 1e-6 * need,
        "{required} vs {need}"
    );
    assert!(sq.suffices && sq.squeeze == Some(f), "{sq:?}");
    assert_eq!(still.contacts.len(), 3);
    for c in &still.contacts {
        let margin = c.min_friction_margin.unwrap().value;
        let normal = c.min_normal_force.unwrap().value;
        eprintln!(
            "  {}: margin {margin:.6}, normal force {normal:.6} N",
            c.arm
        );
        assert!((margin - (1.0 - need / f)).abs() < 1e-6, "{c:?}");
        assert!((normal - f).abs() < 1e-6 * f, "{c:?}");
        assert_eq!(c.friction, MU);
    }
    let moving =
        coop_runs::feasibility::check(&spatial_contact_ring(&base.join("moving"), f, false), 200)
            .unwrap();
    assert_eq!(moving.problems, 0, "{:?}", moving.findings);
    let sq = moving.squeeze.clone().unwrap();
    let moving_need = sq.required.unwrap().value;
    eprintln!(
        "moving: the reference needs {moving_need:.4} N at t = {:.3} s ({:?})",
        sq.required.unwrap().t,
        sq.required_by
    );
    assert!(
        moving_need > need * (1.0 + 1e-6) && moving_need < 1.1 * need,
        "{moving_need}"
    );
    assert!(sq.suffices);
    let low = 0.9 * need;
    let weak =
        coop_runs::feasibility::check(&spatial_contact_ring(&base.join("weak"), low, false), 200)
            .unwrap();
    let sq = weak.squeeze.clone().unwrap();
    assert!(!sq.suffices && (sq.required.unwrap().value - moving_need).abs() < 1e-9);
    assert!(
        weak.findings
            .iter()
            .any(|x| x.level == Level::Warn && x.message.contains("it would slip")),
        "{:?}",
        weak.findings
    );
    assert!(weak
        .contacts
        .iter()
        .all(|c| c.min_friction_margin.unwrap().value < 0.0));
}
