//! `QpDistributor::set_disturbance_bound`: the program's contact cones made robust to an object
//! disturbance it does not know. The plant's grasp forces are the commanded ones plus
//! `K_i ΔF`, `K_i = M_i G_i Ω⁻¹`; with the bound D every ΔF with ‖ΔF‖ ≤ D keeps each contact's
//! force in its cone, the object wrench stays u, and without the bound some ΔF leaves the cone.

use crate::common::*;
use coop_system::{
    ContactCone, CooperativeSystem, QpDistributionOptions, QpDistributor, QpObjective,
    SystemOptions, WrenchQpSettings,
};
use nalgebra::{DMatrix, DVector, Vector3};

const MU: f64 = 0.5;

/// The program with point contacts whose normals point from each grasp towards the other.
fn distributor(sys: &CooperativeSystem, objective: QpObjective) -> QpDistributor {
    let cone = ContactCone {
        mu: MU,
        torsional_mu: None,
        f_min: 0.0,
        f_max: f64::INFINITY,
    };
    let contacts = facing_contacts(sys, cone);
    sys.qp_distributor(QpDistributionOptions {
        objective,
        contacts,
        normal_force: [0.0, f64::INFINITY],
        tau_min: Vec::new(),
        tau_max: Vec::new(),
        settings: WrenchQpSettings::default(),
    })
    .unwrap()
}

/// The largest cone violation max_i (‖T f_i‖ − μ nᵀ f_i) over disturbance forces of norm `d`
/// in 360 directions (torque 0), for the commanded forces on the object λ = λ' + c n.
fn worst_violation(sys: &CooperativeSystem, qp: &QpDistributor, d: f64) -> f64 {
    let md = sys.model();
    let sol = qp.program().solution();
    let dim = sys.object_dim();
    let mut worst = f64::NEG_INFINITY;
    for (i, a) in sys.assembly().arms.iter().enumerate() {
        let (r, t) = (a.task_offset, a.task_dim);
        let gi = md.grasp_jacobian.rows(r, t);
        let k: DMatrix<f64> = &sys.arm_model(i).mass * gi * &md.omega_inv;
        let n = qp.program().data.normals[i];
        let c = qp.cone_margins()[i];
        let lambda = Vector3::new(sol.forces[r], sol.forces[r + 1], 0.0) + c * n;
        for step in 0..360 {
            let a = (step as f64).to_radians();
            let mut df = DVector::zeros(dim);
            df[0] = d * a.cos();
            df[1] = d * a.sin();
            let dl = &k * &df;
            let f = lambda + Vector3::new(dl[0], dl[1], 0.0);
            let fnorm = n.dot(&f);
            let ft = (f - n * fnorm).norm();
            worst = worst.max(ft - MU * fnorm);
        }
    }
    worst
}

#[test]
fn robust_cones_hold_every_disturbance_within_the_bound() {
    let case = paper_pair();
    let (mut sys, qn) = at_nominal(&case);
    let mut rng = Lcg(11);
    const BOUND: f64 = 0.5;
    let mut unbounded_left_the_cone = 0;
    for objective in [QpObjective::LeastSqueeze, QpObjective::TrackInternal] {
        let mut plain = distributor(&sys, objective);
        let mut robust = distributor(&sys, objective);
        robust.set_disturbance_bound(BOUND, 0.0).unwrap();
        assert_eq!(robust.disturbance_bound(), [BOUND, 0.0]);
        for _ in 0..20 {
            let s = random_state(&case, &mut sys, &qn, &mut rng);
            sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
            // Hold against gravity plus a random wrench.
            let extra = rng.vec(sys.object_dim(), 1.0);
            let u: Vec<f64> = sys
                .model()
                .gamma
                .iter()
                .zip(&extra)
                .map(|(g, e)| g + e)
                .collect();
            sys.distribute_qp(&u, None, &mut plain).unwrap();
            assert!(!plain.report().infeasible, "{objective:?}");
            assert!(plain.cone_margins().iter().all(|c| *c == 0.0));
            if worst_violation(&sys, &plain, BOUND) > 1e-6 {
                unbounded_left_the_cone += 1;
            }
            let got = sys.distribute_qp(&u, None, &mut robust).unwrap().clone();
            assert!(!robust.report().infeasible, "{objective:?}");
            assert!(robust.cone_margins().iter().all(|c| *c > 0.0));
            let v = worst_violation(&sys, &robust, BOUND);
            assert!(
                v <= 1e-9,
                "{objective:?}: a disturbance within the bound leaves a cone by {v}"
            );
            // The object wrench is still u: Gᵀ f_ee = u.
            let w = sys.model().grasp_jacobian.tr_mul(&got.grasp_forces);
            for k in 0..u.len() {
                assert!(
                    (w[k] - u[k]).abs() <= 1e-9 * (1.0 + u[k].abs()),
                    "{objective:?}"
                );
            }
        }
    }
    assert!(
        unbounded_left_the_cone > 0,
        "the test never needed the bound: the plain program's cones held every disturbance"
    );
}

#[test]
fn a_bad_disturbance_bound_is_a_named_error() {
    let case = paper_pair();
    let sys = system(&case, SystemOptions::default());
    let mut qp = distributor(&sys, QpObjective::LeastSqueeze);
    for (f, t) in [(-1.0, 0.0), (f64::NAN, 0.0), (0.0, f64::INFINITY)] {
        let e = qp.set_disturbance_bound(f, t).unwrap_err().to_string();
        assert!(e.contains("disturbance bound"), "{e}");
    }
    assert_eq!(qp.disturbance_bound(), [0.0, 0.0]);
}
