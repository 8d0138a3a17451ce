//! Gains and trajectory configs: defaults are the paper's, invalid gains are typed errors naming the
//! gain, unknown keys are rejected; NaN inputs give errors, not NaN output.

use coop_control::*;
use nalgebra::{Matrix3, Vector3};

#[test]
fn defaults_are_the_papers_values_and_valid() {
    let g = FtismcGains::default();
    g.validate().unwrap();
    assert_eq!(g.switching.rho, 0.5);
    assert_eq!(g.switching.c, 2.5);
    assert_eq!(g.switching.k, 10.0);
    assert_eq!(g.switching.gamma1, 0.75);
    assert_eq!(g.switching.l, 12.0);
    assert_eq!(
        g.backstepping,
        BacksteppingGains {
            kappa1: 0.2,
            kappa2: 0.2,
            l1: 100.0,
            l2: 100.0,
            gamma2: 0.75
        }
    );
    let ObserverConfig::Ftdo(o) = g.observer else {
        panic!("default observer is the FTDO")
    };
    assert_eq!(
        (o.phi, o.delta_nu, o.l, o.gamma1, o.beta, o.k1, o.k2),
        (5.0, 15.0, 10.0, 0.75, 0.8, 20.0, 210.0)
    );
    assert_eq!(PdGains::default(), PdGains { kp: 10.0, kd: 20.0 });
    FtismcGains::tuned().validate().unwrap();
    assert_eq!(FtdoGains::tuned().delta_nu, 0.3);
    assert_eq!(BacksteppingGains::smooth().l1, 10.0);
}

#[test]
fn invalid_gains_name_the_gain() {
    let mut g = FtismcGains::default();
    g.switching.c = -1.0;
    assert_eq!(
        g.validate(),
        Err(GainError::NotPositive {
            gain: "ftismc.switching.c",
            value: -1.0
        })
    );

    let mut g = FtismcGains::default();
    g.backstepping.gamma2 = 1.0;
    assert_eq!(
        g.validate(),
        Err(GainError::ExponentOutOfRange {
            gain: "ftismc.backstepping.gamma2",
            value: 1.0
        })
    );

    let mut g = FtismcGains::default();
    g.switching.k = -0.1;
    assert_eq!(
        g.validate(),
        Err(GainError::Negative {
            gain: "ftismc.switching.k",
            value: -0.1
        })
    );

    let mut f = FtdoGains::paper();
    f.beta = 0.4;
    assert_eq!(
        f.validate(),
        Err(GainError::BetaOutOfRange {
            gain: "ftdo.beta",
            value: 0.4
        })
    );
    f.beta = 1.0;
    assert!(matches!(
        f.validate(),
        Err(GainError::BetaOutOfRange { .. })
    ));

    let mut f = FtdoGains::paper();
    f.k2 = -210.0;
    assert!(matches!(
        f.validate(),
        Err(GainError::NotPositive {
            gain: "ftdo.k2",
            ..
        })
    ));
    assert!(matches!(
        NonRecursiveDifferentiator::<3>::new(20.0, 0.0, 0.8),
        Err(GainError::NonHurwitz { .. })
    ));

    let mut f = FtdoGains::paper();
    f.gamma1 = f64::NAN;
    assert!(matches!(
        f.validate(),
        Err(GainError::NonFinite {
            gain: "ftdo.gamma1",
            ..
        })
    ));

    let g = FtismcGains {
        alpha1_derivative: Alpha1Derivative::Levant { l1: 1.0, l2: 0.0 },
        ..Default::default()
    };
    assert!(matches!(
        g.validate(),
        Err(GainError::NotPositive {
            gain: "ftismc.alpha1_derivative.l2",
            ..
        })
    ));
    assert!(Ftismc::<3>::new(g).is_err());
    assert!(PdGravity::<3>::new(PdGains { kp: -1.0, kd: 1.0 }).is_err());

    // The error message names the gain for a person.
    let msg = GainError::NotPositive {
        gain: "ftismc.switching.c",
        value: -1.0,
    }
    .to_string();
    assert!(msg.contains("ftismc.switching.c"), "{msg}");
}

#[test]
fn gains_from_toml_with_defaults_and_unknown_keys_rejected() {
    let g: FtismcGains = toml::from_str(
        r#"
        lambda = 2.0
        [switching]
        c = 1.0
        [alpha1_derivative]
        kind = "levant"
        l1 = 15.0
        l2 = 110.0
        [observer]
        kind = "ftdo"
        delta_nu = 0.3
        "#,
    )
    .unwrap();
    assert_eq!(g.lambda, 2.0);
    assert_eq!(g.switching.c, 1.0);
    assert_eq!(g.switching.k, 10.0);
    assert_eq!(
        g.alpha1_derivative,
        Alpha1Derivative::Levant {
            l1: 15.0,
            l2: 110.0
        }
    );
    assert_eq!(g.observer, ObserverConfig::Ftdo(FtdoGains::tuned()));

    let off: FtismcGains = toml::from_str("[observer]\nkind = \"off\"\n").unwrap();
    assert_eq!(off.observer, ObserverConfig::Off {});

    for bad in [
        "lambdaa = 1.0",
        "[switching]\ncc = 1.0",
        "[observer]\nkind = \"ftdo\"\nphi_typo = 1.0",
        "[alpha1_derivative]\nkind = \"analytic\"\nepsilon = 1e-4\nextra = 1",
        "[observer]\nkind = \"kalman\"",
        "[observer]\nkind = \"off\"\nphi = 5.0",
        "[observer]\nkind = \"linear\"\nphi = 5.0\nbeta = 0.8",
    ] {
        let r: Result<FtismcGains, _> = toml::from_str(bad);
        assert!(r.is_err(), "accepted: {bad}");
    }

    // Round trip.
    let s = toml::to_string(&FtismcGains::tuned()).unwrap();
    let back: FtismcGains = toml::from_str(&s).unwrap();
    assert_eq!(back, FtismcGains::tuned());
}

#[test]
fn trajectory_configs_from_toml() {
    let c: PlanarTrajectoryConfig =
        toml::from_str("kind = \"circle\"\nradius = 0.2\nrate = 0.1\n").unwrap();
    assert_eq!(c, PlanarTrajectoryConfig::paper());
    let w: PlanarTrajectoryConfig = toml::from_str(
        "kind = \"waypoints\"\nstart = [0.0, 0.0, 0.0]\n[[segments]]\nto = [0.1, 0.0, 0.5]\nduration = 2.0\n",
    )
    .unwrap();
    PlanarTrajectory::new(w).unwrap();
    assert!(toml::from_str::<PlanarTrajectoryConfig>(
        "kind = \"circle\"\nradius = 0.2\nrate = 0.1\nradiuss = 1\n"
    )
    .is_err());
    let s: SpatialTrajectoryConfig = toml::from_str(
        "kind = \"waypoints\"\nstart = { position = [0, 0, 0] }\n[[segments]]\nposition = [0.1, 0.0, 0.0]\nrotation = [0.0, 0.0, 1.0]\nduration = 1.5\n",
    )
    .unwrap();
    SpatialTrajectory::new(&s).unwrap();
    let bad = PlanarTrajectoryConfig::Waypoints {
        start: [0.0; 3],
        segments: vec![PlanarSegment {
            to: [1.0, 0.0, 0.0],
            duration: 0.0,
        }],
    };
    assert!(matches!(
        PlanarTrajectory::new(bad),
        Err(TrajectoryError::OutOfRange {
            field: "waypoints.segments.duration",
            ..
        })
    ));
    let deg = SpatialTrajectoryConfig::Circle {
        center: [0.0; 3],
        radius: 1.0,
        rate: 1.0,
        phase: 0.0,
        axis_u: [1.0, 0.0, 0.0],
        axis_v: [2.0, 0.0, 0.0],
        rotation: [0.0; 3],
    };
    assert_eq!(
        SpatialTrajectory::new(&deg),
        Err(TrajectoryError::DegeneratePlane)
    );
    let t = PlanarTrajectory::new(PlanarTrajectoryConfig::paper()).unwrap();
    assert!(matches!(
        t.sample(f64::NAN),
        Err(TrajectoryError::NonFiniteTime { .. })
    ));
}

fn good_inputs() -> (
    ObjectState<Vector3<f64>, 3>,
    ReferenceSample<Vector3<f64>, 3>,
    CoupledModel<3>,
) {
    (
        ObjectState {
            pose: Vector3::new(0.1, 0.0, 0.0),
            velocity: Vector3::zeros(),
        },
        ReferenceSample {
            pose: Vector3::zeros(),
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
        },
        CoupledModel {
            omega: Matrix3::identity() * 2.0,
            psi_v0: Vector3::zeros(),
            gamma: Vector3::new(0.0, 9.8, 0.0),
        },
    )
}

#[test]
fn nan_inputs_are_errors_and_leave_state_untouched() {
    let mut ctrls: Vec<Box<dyn Controller<Vector3<f64>, 3>>> = vec![
        Box::new(Ftismc::<3>::new(FtismcGains::tuned()).unwrap()),
        Box::new(PdGravity::<3>::new(PdGains::default()).unwrap()),
        Box::new(ComputedTorque::<3>::new(PdGains::default()).unwrap()),
        Box::new(
            FiniteTimeBackstepping::<3>::new(
                BacksteppingGains::smooth(),
                Alpha1Derivative::default(),
            )
            .unwrap(),
        ),
    ];
    for c in ctrls.iter_mut() {
        let (s, r, m) = good_inputs();
        c.step(0.0, 1e-3, &s, &r, &m).unwrap();
        let before = *c.signals();

        let mut s2 = s;
        s2.velocity.y = f64::NAN;
        assert!(matches!(
            c.step(1e-3, 1e-3, &s2, &r, &m),
            Err(ControlError::Input(InputError::NotFinite {
                what: "state.velocity",
                index: 1,
                ..
            }))
        ));
        let mut m2 = m;
        m2.omega[(2, 1)] = f64::INFINITY;
        assert!(matches!(
            c.step(1e-3, 1e-3, &s, &r, &m2),
            Err(ControlError::Input(InputError::NotFinite {
                what: "model.omega",
                index: 5,
                ..
            }))
        ));
        let mut r2 = r;
        r2.acceleration.x = f64::NAN;
        assert!(matches!(
            c.step(1e-3, 1e-3, &s, &r2, &m),
            Err(ControlError::Input(InputError::NotFinite {
                what: "reference.acceleration",
                ..
            }))
        ));
        let mut s3 = s;
        s3.pose.z = f64::NAN;
        assert!(matches!(
            c.step(1e-3, 1e-3, &s3, &r, &m),
            Err(ControlError::Input(InputError::NotFinite {
                what: "state.pose",
                ..
            }))
        ));
        assert_eq!(
            c.step(1e-3, 0.0, &s, &r, &m),
            Err(ControlError::BadTimeStep { dt: 0.0 })
        );
        let singular = CoupledModel {
            omega: Matrix3::zeros(),
            ..m
        };
        assert_eq!(
            c.step(1e-3, 1e-3, &s, &r, &singular),
            Err(ControlError::NonPositiveInertia {
                index: 0,
                value: 0.0
            })
        );
        assert_eq!(
            *c.signals(),
            before,
            "{} changed its signals on an error",
            c.name()
        );
    }
}

#[test]
fn prepare_rejects_a_singular_omega() {
    // Only the stand-alone observer path inverts Ω; a rank-deficient Ω with a positive diagonal is
    // caught there.
    let m = CoupledModel::from_omega(Matrix3::new(1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0));
    assert_eq!(m.prepare().unwrap_err(), ControlError::SingularInertia);
    assert!(m.check().is_ok());
}

#[test]
fn reset_restores_first_sample_behaviour_and_clone_is_independent() {
    let (s, r, m) = good_inputs();
    let mut a = Ftismc::<3>::new(FtismcGains::tuned()).unwrap();
    let u_first = Controller::<Vector3<f64>, 3>::step(&mut a, 0.0, 1e-3, &s, &r, &m).unwrap();
    let snapshot = a.clone();
    let mut s2 = s;
    s2.pose.x = 0.2;
    for k in 1..50 {
        Controller::<Vector3<f64>, 3>::step(&mut a, k as f64 * 1e-3, 1e-3, &s2, &r, &m).unwrap();
    }
    assert_ne!(a, snapshot);
    a.reset();
    let u_again = Controller::<Vector3<f64>, 3>::step(&mut a, 0.0, 1e-3, &s, &r, &m).unwrap();
    assert_eq!(u_first, u_again);
    assert_eq!(a, snapshot);
    assert_eq!(a.signals().sigma, Vector3::zeros());
    assert_eq!(SIGNAL_NAMES.len(), a.signals().values().len());
    assert_eq!(a.signals().named().count(), SIGNAL_COUNT);
}

#[test]
fn observer_sees_the_true_nominal_acceleration_of_u_spatial() {
    // FTISMC feeds the observer Ω⁻¹u + Υ through an identity that avoids a second solve; check it
    // against a direct solve after one step, at a large rotation error (H ≠ I).
    use nalgebra::{Isometry3, SMatrix, SVector, Translation3, UnitQuaternion};
    let mut omega = SMatrix::<f64, 6, 6>::identity() * 2.0;
    omega[(0, 4)] = 0.3;
    omega[(4, 0)] = 0.3;
    omega[(5, 1)] = -0.2;
    let mut psi_v0 = SVector::<f64, 6>::zeros();
    psi_v0[3] = 0.7;
    let model = CoupledModel {
        omega,
        psi_v0,
        gamma: SVector::<f64, 6>::from_element(0.4),
    };
    let mut v = SVector::<f64, 6>::zeros();
    v[0] = 0.1;
    v[5] = -0.3;
    let state = ObjectState {
        pose: Isometry3::from_parts(
            Translation3::new(0.1, 0.0, 0.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 2.9, 0.4)),
        ),
        velocity: v,
    };
    let mut rv = SVector::<f64, 6>::zeros();
    rv[4] = 0.2;
    let reference = ReferenceSample {
        pose: Isometry3::identity(),
        velocity: rv,
        acceleration: rv * 0.5,
    };
    let mut c = Ftismc::<6>::new(FtismcGains::tuned()).unwrap();
    let dt = 1e-3;
    let u = c.step(0.0, dt, &state, &reference, &model).unwrap();
    let pm = model.prepare().unwrap();
    let a = pm.solve(&u) + pm.upsilon;
    let ObserverState::Ftdo(ftdo) = c.observer() else {
        panic!("tuned gains use the FTDO")
    };
    let want = v + dt * a; // Θ̂ = 0 at the first sample
    assert!(
        (ftdo.velocity_estimate() - want).amax() < 1e-12,
        "{}",
        ftdo.velocity_estimate() - want
    );
}

#[test]
fn step_kinematics_rejects_a_tangent_block_outside_the_dimension() {
    let (s, r, m) = good_inputs();
    let mut ek = s.pose.error_kinematics(&s.velocity, &r);
    ek.block = Some(TangentBlock {
        offset: 1,
        h: Matrix3::identity(),
        h_inv: Matrix3::identity(),
    });
    let mut c = Ftismc::<3>::new(FtismcGains::tuned()).unwrap();
    assert_eq!(
        c.step_kinematics(1e-3, &s.velocity, &ek, &m),
        Err(ControlError::InvalidTangentBlock { offset: 1, dim: 3 })
    );
    // The matrix helpers never panic on it either.
    assert_eq!(ek.h_matrix(), Matrix3::identity());
}
