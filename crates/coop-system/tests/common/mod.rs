//! Test cases shared by the integration tests: the paper's planar pair, a planar three-arm case, a
//! spatial pair of UR5 arms (rigid grasps) and a spatial pair of Panda arms (redundant, rigid grasps).
#![allow(dead_code)]

use std::path::PathBuf;

use coop_dynamics::{jacobian, Chain, Workspace};
use coop_system::{
    ConstrainedPlant, ContactCone, CooperativeSystem, GraspSpec, Object, ObjectPose, ObjectSpace,
    PlantOptions, QpContact, SystemOptions,
};
use nalgebra::{DMatrix, DVector, Isometry3, Translation3, UnitQuaternion, Vector3};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A system to test: arms, object, grasps, gravity, a nominal object pose and a joint guess.
#[derive(Clone)]
pub struct Case {
    pub name: &'static str,
    pub chains: Vec<Chain>,
    pub object: Object,
    pub grasps: Vec<GraspSpec>,
    pub gravity: Vector3<f64>,
    pub x0: ObjectPose,
    pub q_guess: Vec<f64>,
    pub pose_scale: f64,
}

fn planar_chain(urdf: &std::path::Path, base: [f64; 2]) -> Chain {
    let mut c = Chain::from_urdf_file(urdf, "base_link", "tool").unwrap();
    c.set_base_pose(Isometry3::translation(base[0], base[1], 0.0));
    c
}

/// The paper's dual two-link arms (Table 1) holding the 0.1 m bar with point grasps.
pub fn paper_pair() -> Case {
    let urdf = repo().join("robots/two_link.urdf");
    let object = Object::from_toml_file(repo().join("objects/paper_bar.toml")).unwrap();
    Case {
        name: "paper pair",
        chains: vec![
            planar_chain(&urdf, [-0.25, 0.0]),
            planar_chain(&urdf, [0.25, 0.0]),
        ],
        object,
        grasps: vec![GraspSpec::point("left"), GraspSpec::point("right")],
        gravity: Vector3::new(0.0, -9.81, 0.0),
        x0: ObjectPose::planar(0.0, 0.35, 0.0),
        q_guess: vec![0.6, 1.2, 2.5, -1.2],
        pose_scale: 0.05,
    }
}

const TRI: &str = r#"
name = "triangle"
kind = "planar"
mass = 0.6
com = [0.01, -0.005]
[inertia]
izz = 0.004
[grasps.a]
position = [0.0, 0.08]
angle = -1.5707963267948966
[grasps.b]
position = [-0.06928203230275509, -0.04]
[grasps.c]
position = [0.06928203230275509, -0.04]
"#;

/// Three planar 3-joint arms around a triangular plate: arm 0 holds grasp `a` rigidly (square,
/// t = n = 3), arms 1 and 2 hold `b`, `c` by point grasps (redundant, n = 3 > t = 2).
pub fn three_arm() -> Case {
    let urdf = data("three_link.urdf");
    let object = Object::from_toml_str(TRI).unwrap();
    let r = 0.5;
    let a = [90f64.to_radians(), 210f64.to_radians(), 330f64.to_radians()];
    let chains = a
        .iter()
        .map(|t| planar_chain(&urdf, [r * t.cos(), r * t.sin()]))
        .collect();
    Case {
        name: "three arms",
        chains,
        object,
        grasps: vec![
            GraspSpec::rigid("a"),
            GraspSpec::point("b"),
            GraspSpec::point("c"),
        ],
        gravity: Vector3::new(0.0, -9.81, 0.0),
        x0: ObjectPose::planar(0.0, 0.0, 0.0),
        q_guess: vec![
            a[0] + std::f64::consts::PI - 0.5,
            0.8,
            0.3,
            a[1] + std::f64::consts::PI - 0.5,
            0.8,
            0.3,
            a[2] + std::f64::consts::PI - 0.5,
            0.8,
            0.3,
        ],
        pose_scale: 0.03,
    }
}

fn spatial_pair(
    name: &'static str,
    urdf: &str,
    base: &str,
    tip: &str,
    sep: f64,
    z: f64,
    q1: &[f64],
) -> Case {
    let urdf = repo().join(urdf);
    let object = Object::from_toml_file(repo().join("objects/box.toml")).unwrap();
    let mut left = Chain::from_urdf_file(&urdf, base, tip).unwrap();
    left.set_base_pose(Isometry3::translation(-sep, 0.0, 0.0));
    let mut right = Chain::from_urdf_file(&urdf, base, tip).unwrap();
    right.set_base_pose(Isometry3::from_parts(
        Translation3::new(sep, 0.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
    ));
    let mut q_guess = q1.to_vec();
    q_guess.extend_from_slice(q1);
    Case {
        name,
        chains: vec![left, right],
        object,
        grasps: vec![GraspSpec::rigid("left"), GraspSpec::rigid("right")],
        gravity: Vector3::new(0.0, 0.0, -9.81),
        x0: ObjectPose::Spatial(Isometry3::translation(0.0, 0.0, z)),
        q_guess,
        pose_scale: 0.04,
    }
}

/// Two UR5 arms (6 joints, square) holding the box rigidly at its end faces.
pub fn ur5_pair() -> Case {
    spatial_pair(
        "ur5 pair",
        "robots/ur5.urdf",
        "base_link",
        "tool0",
        0.6,
        0.3,
        &[0.0, -1.0, 1.6, -2.2, -1.57, 0.3],
    )
}

/// Two Panda arms (7 joints, redundant) holding the box rigidly.
pub fn panda_pair() -> Case {
    spatial_pair(
        "panda pair",
        "robots/panda.urdf",
        "panda_link0",
        "panda_hand",
        0.65,
        0.45,
        &[0.0, 0.3, 0.0, -1.8, 0.0, 2.1, 0.8],
    )
}

pub fn system(case: &Case, mut options: SystemOptions) -> CooperativeSystem {
    options.gravity = case.gravity;
    CooperativeSystem::new(
        case.chains.clone(),
        case.object.clone(),
        case.grasps.clone(),
        options,
    )
    .unwrap()
}

pub fn plant(case: &Case) -> ConstrainedPlant {
    let options = PlantOptions {
        gravity: case.gravity,
        ..PlantOptions::default()
    };
    ConstrainedPlant::new(
        case.chains.clone(),
        case.object.clone(),
        case.grasps.clone(),
        options,
    )
    .unwrap()
}

/// Deterministic generator of numbers in [−1, 1).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    pub fn vec(&mut self, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| self.next() * scale).collect()
    }
}

/// Nominal joint angles for the case's nominal pose (IK from the guess).
/// A contact at each grasp of a two-arm system, with the cone `cone`, its normal (grasp frame)
/// pointing from the grasp towards the other one in the world.
pub fn facing_contacts(sys: &CooperativeSystem, cone: ContactCone) -> Vec<Option<QpContact>> {
    let poses = sys.grasp_frames();
    let centre = (poses[0].translation.vector + poses[1].translation.vector) / 2.0;
    poses
        .iter()
        .map(|p| {
            let dir = (centre - p.translation.vector).normalize();
            Some(QpContact {
                normal: p.rotation.inverse() * dir,
                cone: cone.clone(),
            })
        })
        .collect()
}

/// The case's system with the default options and its arms placed at the nominal pose (the
/// joints [`nominal_q`] finds).
pub fn at_nominal(case: &Case) -> (CooperativeSystem, Vec<f64>) {
    let mut sys = system(case, SystemOptions::default());
    let qn = nominal_q(case, &mut sys);
    (sys, qn)
}

pub fn nominal_q(case: &Case, sys: &mut CooperativeSystem) -> Vec<f64> {
    sys.place_arms(&case.x0, &case.q_guess)
        .unwrap_or_else(|e| panic!("{}: {e}", case.name))
}

/// A random consistent state near the nominal pose: IK puts the tips on the grasps, the joint rates
/// satisfy J q̇ = G v0 (plus a random null-space rate for redundant arms).
pub struct State {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub x0: ObjectPose,
    pub v0: Vec<f64>,
}

/// The benches' inputs: the system updated at a random state (seed 42) around the nominal
/// joints, a random wrench `u`, a zero `f_d` and the torques `distribute(u)` gives:
/// `(state, u, f_d, tau)`.
pub fn bench_inputs(
    case: &Case,
    sys: &mut CooperativeSystem,
) -> (State, Vec<f64>, Vec<f64>, DVector<f64>) {
    let qn = nominal_q(case, sys);
    let mut rng = Lcg(42);
    let state = random_state(case, sys, &qn, &mut rng);
    let u = rng.vec(sys.object_dim(), 2.0);
    let fd = vec![0.0; sys.object_dim()];
    sys.update(&state.q, &state.qd, &state.x0, &state.v0)
        .unwrap();
    let tau = sys.distribute(&u, None).unwrap().joint_torques.clone();
    (state, u, fd, tau)
}

pub fn random_state(
    case: &Case,
    sys: &mut CooperativeSystem,
    q_nominal: &[f64],
    rng: &mut Lcg,
) -> State {
    let s = case.pose_scale;
    let x0 = match case.x0 {
        ObjectPose::Planar(p) => ObjectPose::planar(
            p.x + s * rng.next(),
            p.y + s * rng.next(),
            p.z + 4.0 * s * rng.next(),
        ),
        ObjectPose::Spatial(iso) => {
            let dp = Vector3::new(rng.next(), rng.next(), rng.next()) * s;
            let dr = Vector3::new(rng.next(), rng.next(), rng.next()) * (4.0 * s);
            let mut out = iso;
            out.translation.vector += dp;
            out.rotation = UnitQuaternion::from_scaled_axis(dr) * iso.rotation;
            ObjectPose::Spatial(out)
        }
    };
    let d = case.object.kind.dim();
    let v0 = rng.vec(d, 0.5);
    let q = sys
        .place_arms(&x0, q_nominal)
        .unwrap_or_else(|e| panic!("{}: {e}", case.name));
    let mut qd = sys.consistent_joint_velocities(&q, &x0, &v0).unwrap();
    // Null-space joint rates for redundant arms.
    let asm = sys.assembly();
    for a in &asm.arms {
        if a.dof > a.task_dim {
            let mut ws = Workspace::new(&a.chain);
            jacobian(
                &a.chain,
                &mut ws,
                &q[a.joint_offset..a.joint_offset + a.dof],
            )
            .unwrap();
            let j = DMatrix::from_fn(a.task_dim, a.dof, |r, c| ws.jacobian[(a.rows[r], c)]);
            let jp = j.clone().pseudo_inverse(1e-12).unwrap();
            let nproj = DMatrix::identity(a.dof, a.dof) - &jp * &j;
            let z = DVector::from_vec(rng.vec(a.dof, 0.5));
            let dz = nproj * z;
            for k in 0..a.dof {
                qd[a.joint_offset + k] += dz[k];
            }
        }
    }
    let _ = ObjectSpace::Planar;
    State { q, qd, x0, v0 }
}
