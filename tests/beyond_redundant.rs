//! Redundant arms (Baxter, two 7-joint chains from one URDF, rigid grasps): the null-space posture
//! torque does not reach the object, and the posture task keeps the self-motion bounded.

use std::path::{Path, PathBuf};

use coop::sim::Scenario;
use coop::system::{
    ConstrainedPlant, CooperativeSystem, IkOptions, PlantOptions, Posture, SystemOptions,
};

#[path = "../examples/dual_arm_redundant/metrics.rs"]
#[allow(dead_code)]
mod metrics;

use metrics::{run_redundant, PostureChoice};

fn scenario_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/dual_arm_redundant/common.toml")
}

/// At a moving, consistent state of the Baxter pair, distribute one object wrench with and without a
/// (large) posture torque: the constrained plant's object acceleration must be the same, the joint
/// accelerations must not (the posture torque does act, in the null space).
#[test]
fn posture_torque_does_not_move_the_object() {
    let s = Scenario::load(scenario_file(), Some("ftismc")).unwrap();
    let built = coop::sim::setup::build(&s).unwrap();
    let base = SystemOptions {
        gravity: built.gravity,
        ..SystemOptions::default()
    };
    let mk = |opts: SystemOptions| {
        CooperativeSystem::new(
            built.nominal_chains.clone(),
            built.nominal_object.clone(),
            built.grasps.clone(),
            opts,
        )
        .unwrap()
    };
    let mut plain = mk(base.clone());
    let x0 = coop::system::ObjectPose::Spatial(nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(0.7, 0.0, 0.0),
        nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::new(
            0.0,
            0.0,
            -std::f64::consts::FRAC_PI_2,
        )),
    ));
    let guess: Vec<f64> = s
        .arms
        .iter()
        .flat_map(|a| a.initial_joints.clone().unwrap())
        .collect();
    let q = plain
        .place_arms_with(&x0, &guess, &IkOptions::default())
        .unwrap();
    let v0 = [0.05, -0.03, 0.02, 0.2, -0.1, 0.15];
    let mut qd = plain.consistent_joint_velocities(&q, &x0, &v0).unwrap();
    // Add a self-motion rate: a joint velocity in the null space of each arm's task Jacobian.
    plain.update(&q, &qd, &x0, &v0).unwrap();
    for i in 0..2 {
        let am = plain.arm_model(i);
        let o = 7 * i;
        let z = nalgebra::DVector::from_fn(7, |k, _| 0.3 * (k as f64 + 1.0).sin());
        let nz = am.null_projector().transpose() * &z; // (I − J̄ J) z: J (I − J̄ J) z = 0
        let jn = &am.jacobian * &nz;
        assert!(
            jn.norm() < 1e-9,
            "null-space rate moves the tip: {}",
            jn.norm()
        );
        for k in 0..7 {
            qd[o + k] += nz[k];
        }
    }
    let posture: Vec<Option<Posture>> = (0..2)
        .map(|i| {
            Some(Posture {
                q: q[7 * i..7 * i + 7].iter().map(|v| v + 0.4).collect(),
                kp: 200.0,
                kd: 30.0,
            })
        })
        .collect();
    let mut with = mk(SystemOptions {
        posture,
        ..base.clone()
    });
    let u = [3.0, -2.0, 25.0, 0.4, -0.3, 0.2];
    let mut taus = Vec::new();
    for sys in [&mut plain, &mut with] {
        sys.update(&q, &qd, &x0, &v0).unwrap();
        sys.distribute(&u, None).unwrap();
        taus.push(sys.distribution().joint_torques.clone());
    }
    let dtau = (&taus[1] - &taus[0]).norm();
    assert!(dtau > 10.0, "posture torque too small to test: {dtau}");
    let mut plant = ConstrainedPlant::new(
        built.true_chains.clone(),
        built.true_object.clone(),
        built.grasps.clone(),
        PlantOptions {
            gravity: built.gravity,
            ..PlantOptions::default()
        },
    )
    .unwrap();
    let fd = [0.0; 6];
    let mut res = Vec::new();
    for tau in &taus {
        let sol = plant
            .constrained_accelerations(&q, &qd, &x0, &v0, tau.as_slice(), &fd)
            .unwrap();
        res.push((sol.vd0.clone(), sol.qdd.clone()));
    }
    let dv = (&res[1].0 - &res[0].0).norm();
    let dqdd = (&res[1].1 - &res[0].1).norm();
    eprintln!(
        "‖Δτ‖ = {dtau:.3} N m, ‖Δv̇0‖ = {dv:.3e}, ‖Δq̈‖ = {dqdd:.3}, ‖v̇0‖ = {:.3}",
        res[0].0.norm()
    );
    assert!(
        dv < 1e-8 * (1.0 + res[0].0.norm()),
        "posture torque moved the object: ‖Δv̇0‖ = {dv:e}"
    );
    assert!(
        dqdd > 1.0,
        "posture torque did nothing in the joints: ‖Δq̈‖ = {dqdd}"
    );
}

/// Closed loop, 1.5 s, through `coop_runs::run_scenario` on the example's scenario file: with its
/// `posture` keys the self-motion stays small and the box tracks; without them, the unactuated
/// self-motion (gravity's null-space part) runs away and the run reports the arms as redundant.
#[test]
fn posture_task_bounds_self_motion() {
    let with = run_redundant(
        &scenario_file(),
        Some("ftismc"),
        Some(1.5),
        PostureChoice::AsInFile,
    )
    .unwrap();
    assert!(with.ok, "with posture: {:?}", with.reason);
    assert!(
        !with.event_kinds.iter().any(|k| k == "redundancy"),
        "{:?}",
        with.event_kinds
    );
    let without = run_redundant(
        &scenario_file(),
        Some("ftismc"),
        Some(1.5),
        PostureChoice::Off,
    )
    .unwrap();
    eprintln!(
        "with posture: self-motion {:?} rad, drift {:?} rad, final e_p {:.3e} m, e_R {:.3e} rad; without: self-motion {:?}, ok {} ({:?})",
        with.max_self_motion,
        with.max_drift,
        with.final_position,
        with.final_orientation,
        without.max_self_motion,
        without.ok,
        without.reason
    );
    for (i, sm) in with.max_self_motion.iter().enumerate() {
        assert!(
            *sm < 0.1,
            "arm {i}: self-motion {sm} rad with the posture task"
        );
    }
    // The scenario starts 1.4 cm and 0.05 rad off; over the last 10 % (t ≥ 1.35 s) it tracks.
    assert!(
        with.final_position < 1e-6 && with.final_orientation < 1e-5,
        "final errors {} m, {} rad",
        with.final_position,
        with.final_orientation
    );
    let worst = without
        .max_self_motion
        .iter()
        .fold(0.0f64, |m, v| m.max(*v));
    assert!(
        worst > 1.0,
        "without the posture task the self-motion should run away, got {worst} rad"
    );
    assert_eq!(
        without
            .event_kinds
            .iter()
            .filter(|k| *k == "redundancy")
            .count(),
        2,
        "{:?}",
        without.event_kinds
    );
}
