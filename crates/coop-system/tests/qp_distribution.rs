//! `CooperativeSystem::distribute_qp` on the test systems: the pseudo-inverse's split where
//! nothing binds (track_internal), torque bounds and friction cones respected with the object
//! wrench unchanged, least squeeze, bad options.

use crate::common::*;
use coop_system::{
    ContactCone, CooperativeSystem, QpContact, QpDistributionOptions, QpObjective, SystemOptions,
    WrenchQpSettings,
};
use nalgebra::{DVector, Vector3};

fn options(objective: QpObjective) -> QpDistributionOptions {
    QpDistributionOptions {
        objective,
        contacts: Vec::new(),
        normal_force: [0.0, f64::INFINITY],
        tau_min: Vec::new(),
        tau_max: Vec::new(),
        settings: WrenchQpSettings::default(),
    }
}

/// ‖G_graspᵀ f_ee − u‖∞ relative to 1 + ‖u‖∞: the object wrench the split delivers.
fn wrench_error(sys: &CooperativeSystem, f: &DVector<f64>, u: &[f64]) -> f64 {
    let g = &sys.model().grasp_jacobian;
    let w = g.tr_mul(f);
    let un = u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    (0..u.len())
        .map(|k| (w[k] - u[k]).abs())
        .fold(0.0, f64::max)
        / (1.0 + un)
}

fn cases() -> Vec<Case> {
    vec![paper_pair(), three_arm(), ur5_pair(), panda_pair()]
}

#[test]
fn track_internal_without_bounds_is_the_pseudo_inverse_split() {
    for case in cases() {
        let (mut sys, qn) = at_nominal(&case);
        let nb = sys.total_task_dim();
        let mut rng = Lcg(5);
        let f_int = rng.vec(nb, 3.0);
        sys.set_internal_force(&f_int).unwrap();
        let mut qp = sys
            .qp_distributor(options(QpObjective::TrackInternal))
            .unwrap();
        for _ in 0..5 {
            let s = random_state(&case, &mut sys, &qn, &mut rng);
            sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
            let u = rng.vec(sys.object_dim(), 5.0);
            let reference = sys.distribute(&u, None).unwrap().clone();
            let got = sys.distribute_qp(&u, None, &mut qp).unwrap();
            let scale = 1.0 + reference.grasp_forces.amax();
            let df = (&got.grasp_forces - &reference.grasp_forces).amax() / scale;
            let dt = (&got.joint_torques - &reference.joint_torques).amax()
                / (1.0 + reference.joint_torques.amax());
            assert!(
                df <= 1e-8 && dt <= 1e-8,
                "{}: forces differ {df:e}, torques {dt:e}",
                case.name
            );
            assert!(!qp.report().infeasible, "{}", case.name);
        }
    }
}

#[test]
fn torque_bounds_hold_and_the_object_wrench_is_kept() {
    let mut held = 0;
    for case in cases() {
        let (mut sys, qn) = at_nominal(&case);
        let mut rng = Lcg(9);
        let s = random_state(&case, &mut sys, &qn, &mut rng);
        sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
        let u = rng.vec(sys.object_dim(), 5.0);
        let f_int = rng.vec(sys.total_task_dim(), 20.0);
        sys.set_internal_force(&f_int).unwrap();
        let tau_pinv = sys.distribute(&u, None).unwrap().joint_torques.clone();
        // Bounds that the pseudo-inverse's split breaks at its largest joint torque: the squeeze
        // set-point must give way.
        let (j, big) = tau_pinv.iter().enumerate().fold((0, 0.0f64), |a, (k, t)| {
            if t.abs() > a.1.abs() {
                (k, *t)
            } else {
                a
            }
        });
        let n = sys.total_dof();
        let mut tau_max = vec![f64::INFINITY; n];
        let mut tau_min = vec![f64::NEG_INFINITY; n];
        if big > 0.0 {
            tau_max[j] = 0.8 * big;
        } else {
            tau_min[j] = 0.8 * big;
        }
        let mut o = options(QpObjective::TrackInternal);
        o.tau_min = tau_min.clone();
        o.tau_max = tau_max.clone();
        let mut qp = sys.qp_distributor(o).unwrap();
        let got = sys.distribute_qp(&u, None, &mut qp).unwrap().clone();
        let rep = *qp.report();
        if rep.infeasible {
            // The other joints' effort cannot take over: then the wrench error is reported.
            assert!(rep.slack > 0.0, "{}", case.name);
            continue;
        }
        for k in 0..n {
            let t = got.joint_torques[k];
            assert!(
                t <= tau_max[k] + 1e-9 * (1.0 + big.abs())
                    && t >= tau_min[k] - 1e-9 * (1.0 + big.abs()),
                "{}: joint {k} torque {t} outside [{}, {}]",
                case.name,
                tau_min[k],
                tau_max[k]
            );
        }
        assert!(
            rep.active_torques >= 1,
            "{}: no torque bound reported active",
            case.name
        );
        let e = wrench_error(&sys, &got.grasp_forces, &u);
        assert!(e <= 1e-9, "{}: object wrench error {e:e}", case.name);
        held += 1;
    }
    assert!(
        held >= 3,
        "only {held} of the cases could redistribute the torque"
    );
}

#[test]
fn friction_cones_hold_for_contact_grasps() {
    // The UR5 pair's rigid grasps as soft-finger contacts pushing along ±y of the world at the
    // nominal pose: squeeze set-point 0, so every normal force comes from the cone.
    let case = ur5_pair();
    let (mut sys, qn) = at_nominal(&case);
    let mut rng = Lcg(2);
    let s = random_state(&case, &mut sys, &qn, &mut rng);
    sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
    let u = sys.model().gamma.iter().copied().collect::<Vec<_>>(); // hold against gravity
    let cone = ContactCone {
        mu: 0.5,
        torsional_mu: Some(0.02),
        f_min: 1.0,
        f_max: f64::INFINITY,
    };
    let contacts = facing_contacts(&sys, cone);
    for objective in [QpObjective::TrackInternal, QpObjective::LeastSqueeze] {
        let mut o = options(objective);
        o.contacts = contacts.clone();
        let mut qp = sys.qp_distributor(o).unwrap();
        let got = sys.distribute_qp(&u, None, &mut qp).unwrap().clone();
        let rep = *qp.report();
        assert!(!rep.infeasible, "{objective:?}: {rep:?}");
        let sol = qp.program().solution();
        // λ = the program's forces: check each cone directly.
        for (i, c) in contacts.iter().enumerate() {
            let c = c.as_ref().unwrap();
            let n = qp.program().data.normals[i];
            let f = Vector3::new(
                sol.forces[6 * i],
                sol.forces[6 * i + 1],
                sol.forces[6 * i + 2],
            );
            let fnorm = n.dot(&f);
            let ft = (f - n * fnorm).norm();
            assert!(
                fnorm >= c.cone.f_min - 1e-9,
                "{objective:?} grasp {i}: f_n = {fnorm}"
            );
            assert!(
                ft <= c.cone.mu * fnorm + 1e-9,
                "{objective:?} grasp {i}: |f_t| = {ft} > μ f_n = {}",
                c.cone.mu * fnorm
            );
        }
        assert!(wrench_error(&sys, &got.grasp_forces, &u) <= 1e-9);
        assert!(
            rep.active_cones >= 1,
            "{objective:?}: holding by friction needs a binding cone: {rep:?}"
        );
    }
}

#[test]
fn bad_distribution_options_are_named_errors() {
    let case = paper_pair();
    let sys = system(&case, SystemOptions::default());
    let mut o = options(QpObjective::LeastSqueeze);
    o.tau_max = vec![1.0; 3];
    let e = sys.qp_distributor(o).unwrap_err();
    assert!(e.to_string().contains("tau_max"), "{e}");
    let mut o = options(QpObjective::LeastSqueeze);
    o.contacts = vec![None];
    let e = sys.qp_distributor(o).unwrap_err();
    assert!(e.to_string().contains("contacts"), "{e}");
    let mut o = options(QpObjective::LeastSqueeze);
    let cone = ContactCone {
        mu: 0.5,
        torsional_mu: None,
        f_min: 0.0,
        f_max: f64::INFINITY,
    };
    o.contacts = vec![
        Some(QpContact {
            normal: Vector3::new(0.0, 0.0, 1.0),
            cone: cone.clone(),
        }),
        None,
    ];
    let e = sys.qp_distributor(o).unwrap_err();
    assert!(e.to_string().contains("in the plane"), "{e}");
    let mut sys = sys;
    let mut qp = sys
        .qp_distributor(options(QpObjective::TrackInternal))
        .unwrap();
    let e = sys.distribute_qp(&[0.0; 3], None, &mut qp).unwrap_err();
    assert!(e.to_string().contains("update"), "{e}");
}

#[test]
fn the_programs_grasp_list_comes_from_the_systems_grasps() {
    use coop_system::GraspCone;
    for case in cases() {
        let sys = system(&case, SystemOptions::default());
        let m = sys.assembly().arms.len();
        // Point and rigid grasps are bilateral: no cone.
        let own = sys.qp_contacts(&[]);
        assert_eq!(own.len(), m, "{}", case.name);
        assert!(own.iter().all(Option::is_none), "{}", case.name);
        let qp = sys
            .qp_distributor(options(QpObjective::TrackInternal))
            .unwrap();
        assert!(qp
            .program()
            .spec()
            .grasps
            .iter()
            .all(|g| g.cone == GraspCone::Bilateral));
        // A contact in the program's own terms replaces arm 0's grasp; the others stay bilateral.
        let contact = QpContact {
            normal: Vector3::x(),
            cone: ContactCone {
                mu: 0.5,
                torsional_mu: None,
                f_min: 0.0,
                f_max: f64::INFINITY,
            },
        };
        let mut given = vec![None; m];
        given[0] = Some(contact.clone());
        let list = sys.qp_contacts(&given);
        assert_eq!(list[0].as_ref(), Some(&contact));
        assert!(list[1..].iter().all(Option::is_none));
        let mut o = options(QpObjective::TrackInternal);
        o.contacts = given;
        let qp = sys.qp_distributor(o).unwrap();
        let grasps = &qp.program().spec().grasps;
        assert_eq!(grasps[0].cone, GraspCone::Contact(contact.cone.clone()));
        assert!(grasps[1..].iter().all(|g| g.cone == GraspCone::Bilateral));
        assert_eq!(qp.contacts()[0].as_ref(), Some(&contact));
        // Impossible normal-force bounds are refused by name.
        let mut o = options(QpObjective::TrackInternal);
        o.normal_force = [2.0, 1.0];
        let e = sys.qp_distributor(o).unwrap_err().to_string();
        assert!(e.contains("normal-force bounds"), "{e}");
    }
}
