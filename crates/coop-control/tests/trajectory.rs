//! Reference trajectories: analytic derivatives agree with central differences (proptest over t),
//! the paper's circle (52), waypoint continuity and rest at waypoints.

use coop_control::math::log_quat;
use coop_control::*;
use nalgebra::Vector3;
use proptest::prelude::*;

const H: f64 = 1e-5;

fn planar_configs() -> Vec<PlanarTrajectoryConfig> {
    vec![
        PlanarTrajectoryConfig::Circle {
            center: [0.1, -0.2],
            radius: 0.3,
            rate: -0.7,
            phase: 0.4,
            theta: 0.2,
        },
        PlanarTrajectoryConfig::Sinusoid {
            offset: [0.1, 0.2, 0.0],
            amplitude: [0.1, 0.05, 0.5],
            frequency: [1.0, 2.0, 0.5],
            phase: [0.0, 0.3, 1.0],
        },
        PlanarTrajectoryConfig::Waypoints {
            start: [0.0, 0.0, 0.0],
            segments: vec![
                PlanarSegment {
                    to: [0.2, 0.1, 1.0],
                    duration: 2.0,
                },
                PlanarSegment {
                    to: [-0.1, 0.3, -0.5],
                    duration: 1.5,
                },
                PlanarSegment {
                    to: [0.0, 0.0, 0.0],
                    duration: 3.0,
                },
            ],
        },
    ]
}

fn spatial_configs() -> Vec<SpatialTrajectoryConfig> {
    vec![
        SpatialTrajectoryConfig::Circle {
            center: [0.1, 0.2, 0.3],
            radius: 0.2,
            rate: 0.5,
            phase: 0.1,
            axis_u: [1.0, 1.0, 0.0],
            axis_v: [0.0, 0.3, 1.0],
            rotation: [0.1, 0.2, 0.3],
        },
        SpatialTrajectoryConfig::Sinusoid {
            offset: [0.0; 3],
            amplitude: [0.1, 0.2, 0.3],
            frequency: [1.0, 0.5, 2.0],
            phase: [0.0; 3],
            rotation: [0.3, 0.0, -0.2],
            rotation_axis: [1.0, 2.0, 2.0],
            rotation_amplitude: 0.8,
            rotation_frequency: 1.2,
            rotation_phase: 0.2,
        },
        SpatialTrajectoryConfig::Waypoints {
            start: SpatialWaypoint {
                position: [0.0; 3],
                rotation: [0.0; 3],
            },
            segments: vec![
                SpatialSegment {
                    position: [0.3, 0.0, 0.1],
                    rotation: [0.0, 0.0, 2.5],
                    duration: 2.0,
                },
                SpatialSegment {
                    position: [0.0, 0.2, 0.0],
                    rotation: [1.0, -1.0, 0.5],
                    duration: 1.0,
                },
            ],
        },
    ]
}

proptest! {
    #[test]
    fn planar_derivatives_match_finite_differences(t in -0.5f64..8.0, which in 0usize..3) {
        let tr = PlanarTrajectory::new(planar_configs()[which].clone()).unwrap();
        let (a, b, c) = (tr.sample(t - H).unwrap(), tr.sample(t).unwrap(), tr.sample(t + H).unwrap());
        prop_assert!(((c.pose - a.pose) / (2.0 * H) - b.velocity).amax() < 1e-6);
        prop_assert!(((c.velocity - a.velocity) / (2.0 * H) - b.acceleration).amax() < 1e-5);
    }

    #[test]
    fn spatial_derivatives_match_finite_differences(t in -0.5f64..5.0, which in 0usize..3) {
        let tr = SpatialTrajectory::new(&spatial_configs()[which]).unwrap();
        let (a, b, c) = (tr.sample(t - H).unwrap(), tr.sample(t).unwrap(), tr.sample(t + H).unwrap());
        let dp = (c.pose.translation.vector - a.pose.translation.vector) / (2.0 * H);
        // World angular velocity: Log(R(t+h) R(t−h)ᵀ) / 2h.
        let w = log_quat(&(c.pose.rotation * a.pose.rotation.inverse())) / (2.0 * H);
        let v = Vector3::new(b.velocity[0], b.velocity[1], b.velocity[2]);
        let wb = Vector3::new(b.velocity[3], b.velocity[4], b.velocity[5]);
        prop_assert!((dp - v).amax() < 1e-6);
        prop_assert!((w - wb).amax() < 1e-6, "w {} vs {}", w, wb);
        prop_assert!(((c.velocity - a.velocity) / (2.0 * H) - b.acceleration).amax() < 1e-5);
    }
}

#[test]
fn paper_circle_is_eq_52() {
    let tr = PlanarTrajectory::new(PlanarTrajectoryConfig::paper()).unwrap();
    for &t in &[0.0, 1.0, 17.3, 62.8] {
        let s = tr.sample(t).unwrap();
        let want = Vector3::new(0.2 * (0.1 * t).cos(), 0.2 * (0.1 * t).sin(), 0.0);
        assert!((s.pose - want).amax() < 1e-15);
    }
}

#[test]
fn waypoints_pass_through_and_rest_at_each_waypoint() {
    let tr = PlanarTrajectory::new(planar_configs()[2].clone()).unwrap();
    for (t, p) in [
        (0.0, [0.0, 0.0, 0.0]),
        (2.0, [0.2, 0.1, 1.0]),
        (3.5, [-0.1, 0.3, -0.5]),
        (6.5, [0.0, 0.0, 0.0]),
        (9.0, [0.0, 0.0, 0.0]),
    ] {
        let s = tr.sample(t).unwrap();
        assert!((s.pose - Vector3::from(p)).amax() < 1e-12, "t = {t}");
        assert!(
            s.velocity.amax() < 1e-12 && s.acceleration.amax() < 1e-9,
            "t = {t}"
        );
    }
    let sp = SpatialTrajectory::new(&spatial_configs()[2]).unwrap();
    let end = sp.sample(2.0).unwrap();
    let want = nalgebra::UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 2.5));
    assert!(end.pose.rotation.angle_to(&want) < 1e-12);
    assert!(end.velocity.amax() < 1e-12);
}
