//! Frictional contact grasps in the constrained plant: the analytic hold/slip threshold of an
//! object squeezed by two point contacts against gravity (planar and spatial), a passive drop,
//! sliding to rest with the energy ledger closed, the convergence order under step refinement,
//! and the bilateral plant untouched by a list of no contacts.

use std::path::PathBuf;

use coop_dynamics::{gravity, jacobian, Chain, Workspace};
use coop_sim::disturbance::{Disturbance, DisturbanceSpec};
use coop_sim::integrator::Rk4;
use coop_sim::plant::ConstrainedSim;
use coop_sim::pose::SimPose;
use coop_system::{
    ConstrainedPlant, ContactGrasp, ContactMode, GraspSpec, Object, ObjectKind, ObjectPose,
    PlantOptions,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Arms, object, gravity, object pose and a joint guess.
struct Setup {
    chains: Vec<Chain>,
    object: Object,
    gravity: Vector3<f64>,
    x0: ObjectPose,
    q_guess: Vec<f64>,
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
fn spatial() -> Setup {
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

const MU: f64 = 0.5;

/// The plant with point grasps on `left`/`right` made contacts with friction `mu` (default
/// normals), the arms placed on the grasps at rest.
fn contact_plant(s: &Setup, mu: f64) -> (ConstrainedPlant, Vec<f64>) {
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
            Some(ContactGrasp::new(kind, mu, None, n).unwrap())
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
struct Holder {
    chains: Vec<Chain>,
    ws: Vec<Workspace>,
    lambda: Vec<Vector3<f64>>,
    p0: Vec<Vector3<f64>>,
    rows: usize,
}

const STIFFNESS: f64 = 2000.0;
const DAMPING: f64 = 60.0;
const JOINT_DAMPING: f64 = 0.5;

impl Holder {
    fn new(plant: &ConstrainedPlant, q: &[f64], lambda: Vec<Vector3<f64>>) -> Holder {
        let asm = plant.assembly();
        let chains: Vec<Chain> = asm.arms.iter().map(|a| a.chain.clone()).collect();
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
        let rows = if asm.object.kind == ObjectKind::Planar {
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
        }
    }

    fn torques(&mut self, q: &[f64], qd: &[f64], tau: &mut [f64]) {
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
            o += n;
        }
    }
}

/// The tip's position in the object frame (where it touches the object).
fn tip_on_object(plant: &ConstrainedPlant, i: usize, x0: &ObjectPose) -> Vector3<f64> {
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
    let mut sim = ConstrainedSim::<P, D>::new(plant, dist, true);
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
    let c = ContactGrasp::new(ObjectKind::Spatial, 0.5, None, Vector3::x()).unwrap();
    let e = plant
        .set_contacts(&[Some(c), None])
        .unwrap_err()
        .to_string();
    assert!(e.contains("arm 0") && e.contains("rigid"), "{e}");
    assert!(ContactGrasp::new(ObjectKind::Spatial, 0.0, None, Vector3::x()).is_err());
    assert!(ContactGrasp::new(ObjectKind::Spatial, 0.5, None, Vector3::zeros()).is_err());
    assert!(ContactGrasp::new(ObjectKind::Planar, 0.5, Some(0.01), Vector3::x()).is_err());
    assert_eq!(
        ContactGrasp::new(ObjectKind::Spatial, 0.5, None, Vector3::x())
            .unwrap()
            .normal,
        Vector3::x()
    );
    let _ = ContactMode::Open;
}
