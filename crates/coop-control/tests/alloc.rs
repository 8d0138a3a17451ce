//! No heap allocation per control step: a counting global allocator around FTISMC + FTDO steps
//! (d = 3 and d = 6), the baselines, trajectory sampling and a stand-alone FTDO.

use coop_control::*;
use nalgebra::{Isometry3, Matrix3, SMatrix, SVector, Vector3};

// Counted per thread, so the test harness's own threads (result channel, timers) do not count.
#[global_allocator]
static GLOBAL: coop_testkit::alloc::Counting = coop_testkit::alloc::Counting;

#[test]
fn control_steps_do_not_allocate() {
    let planar = PlanarTrajectory::new(PlanarTrajectoryConfig::Waypoints {
        start: [0.0; 3],
        segments: vec![PlanarSegment {
            to: [0.1, 0.2, 0.3],
            duration: 1.0,
        }],
    })
    .unwrap();
    let spatial = SpatialTrajectory::new(&SpatialTrajectoryConfig::Circle {
        center: [0.0; 3],
        radius: 0.2,
        rate: 0.1,
        phase: 0.0,
        axis_u: [1.0, 0.0, 0.0],
        axis_v: [0.0, 1.0, 0.0],
        rotation: [0.0, 0.0, 0.5],
    })
    .unwrap();
    let mut f3 = Ftismc::<3>::new(FtismcGains::tuned()).unwrap();
    let mut levant = FtismcGains::tuned();
    levant.alpha1_derivative = Alpha1Derivative::Levant {
        l1: 15.0,
        l2: 110.0,
    };
    let mut f3l = Ftismc::<3>::new(levant).unwrap();
    let mut f6 = Ftismc::<6>::new(FtismcGains::paper()).unwrap();
    let mut pd = PdGravity::<6>::new(PdGains::default()).unwrap();
    let mut ctc = ComputedTorque::<6>::new(PdGains::default()).unwrap();
    let mut ftdo = Ftdo::<3>::new(FtdoGains::tuned()).unwrap();
    let m3 = CoupledModel {
        omega: Matrix3::identity() * 2.0,
        psi_v0: Vector3::zeros(),
        gamma: Vector3::new(0.0, 9.8, 0.0),
    };
    let m6 = CoupledModel::<6>::from_omega(SMatrix::<f64, 6, 6>::identity() * 1.5);
    let s3 = ObjectState {
        pose: Vector3::new(0.05, 0.0, 0.1),
        velocity: Vector3::zeros(),
    };
    let s6 = ObjectState {
        pose: Isometry3::translation(0.25, 0.0, 0.0),
        velocity: SVector::<f64, 6>::zeros(),
    };
    let pm3 = m3.prepare().unwrap();

    let before = coop_testkit::alloc::thread_allocations();
    let mut acc = 0.0;
    for k in 0..200 {
        let t = k as f64 * 1e-3;
        let r3 = planar.sample(t).unwrap();
        let r6 = spatial.sample(t).unwrap();
        acc += f3.step(t, 1e-3, &s3, &r3, &m3).unwrap()[0];
        acc += f3l.step(t, 1e-3, &s3, &r3, &m3).unwrap()[0];
        acc += f6.step(t, 1e-3, &s6, &r6, &m6).unwrap()[0];
        acc += Controller::<Isometry3<f64>, 6>::step(&mut pd, t, 1e-3, &s6, &r6, &m6).unwrap()[0];
        acc += Controller::<Isometry3<f64>, 6>::step(&mut ctc, t, 1e-3, &s6, &r6, &m6).unwrap()[0];
        acc += ftdo
            .observe(1e-3, &s3.velocity, &pm3, &Vector3::new(0.0, 9.8, 0.0))
            .unwrap()[1];
        for (_, v) in f6.signals().named() {
            acc += v[0];
        }
    }
    let after = coop_testkit::alloc::thread_allocations();
    assert!(acc.is_finite());
    // The counter works: a Vec allocates.
    let v: Vec<f64> = Vec::with_capacity(4);
    assert_eq!(coop_testkit::alloc::thread_allocations(), after + 1);
    drop(v);
    assert_eq!(
        after - before,
        0,
        "{} allocations in 200 steps",
        after - before
    );
}
