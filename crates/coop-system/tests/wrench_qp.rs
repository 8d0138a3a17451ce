//! The wrench-distribution conic program (`WrenchQp`) on random feasible instances: KKT residual,
//! constraint violations, the wrench equality, the analytic minimiser where nothing binds,
//! determinism, infeasible steps, bad input.

use coop_system::{
    ContactCone, GraspCone, QpGrasp, QpStatus, SplitMix, SystemError, WrenchQp, WrenchQpInstance,
    WrenchQpSettings, WrenchQpSpec,
};
use nalgebra::{DMatrix, DVector, Vector3};

/// Largest violation of the instance's inequalities and zero-torque equalities by `f`
/// (positive = violated; negative = the least margin), absolute.
fn violation(inst: &WrenchQpInstance, f: &[f64]) -> f64 {
    let mut worst = f64::NEG_INFINITY;
    let mut o = 0;
    for g in &inst.grasps {
        let t = g.force_dim + g.torque_dim;
        let fi = &f[o..o + t];
        if let Some(c) = &g.contact {
            let n = Vector3::from(c.normal);
            let force = if g.force_dim == 2 {
                Vector3::new(fi[0], fi[1], 0.0)
            } else {
                Vector3::new(fi[0], fi[1], fi[2])
            };
            let fnorm = n.dot(&force);
            let ft = (force - n * fnorm).norm();
            worst = worst.max(c.f_min - fnorm).max(ft - c.mu * fnorm);
            if let Some(fm) = c.f_max {
                worst = worst.max(fnorm - fm);
            }
            let tau = &fi[g.force_dim..];
            match c.torsional_mu {
                Some(mt) => {
                    let tv = Vector3::new(tau[0], tau[1], tau[2]);
                    let tn = n.dot(&tv);
                    worst = worst.max(tn.abs() - mt * fnorm);
                    // tangential torques are equalities: |.| counts fully
                    worst = worst.max((tv - n * tn).norm());
                }
                None => {
                    for x in tau {
                        worst = worst.max(x.abs());
                    }
                }
            }
        }
        let nj = g.offset.len();
        for j in 0..nj {
            let tau: f64 = g.offset[j] + (0..t).map(|k| g.jacobian[k][j] * fi[k]).sum::<f64>();
            if let Some(lo) = g.tau_min[j] {
                worst = worst.max(lo - tau);
            }
            if let Some(hi) = g.tau_max[j] {
                worst = worst.max(tau - hi);
            }
        }
        o += t;
    }
    worst
}

fn wrench_error(inst: &WrenchQpInstance, f: &[f64]) -> f64 {
    inst.grasp_map
        .iter()
        .zip(&inst.wrench)
        .map(|(row, w)| (row.iter().zip(f).map(|(a, b)| a * b).sum::<f64>() - w).abs())
        .fold(0.0, f64::max)
}

/// The minimiser of ½ (f − f_ref)ᵀ W (f − f_ref) subject to G f = w and the contacts' zero-torque
/// equalities only (the KKT system, solved by SVD: G may be rank-deficient).
fn analytic_minimiser(inst: &WrenchQpInstance) -> DVector<f64> {
    let nbar = inst.reference.len();
    let mut rows: Vec<(Vec<f64>, f64)> = inst
        .grasp_map
        .iter()
        .zip(&inst.wrench)
        .map(|(r, w)| (r.clone(), *w))
        .collect();
    let mut w = DMatrix::zeros(nbar, nbar);
    let mut o = 0;
    for g in &inst.grasps {
        let t = g.force_dim + g.torque_dim;
        for r in 0..t {
            for c in 0..t {
                w[(o + r, o + c)] = g.weight[r][c];
            }
        }
        if let Some(c) = &g.contact {
            let n = Vector3::from(c.normal);
            let c0 = o + g.force_dim;
            if c.torsional_mu.is_some() {
                // τ − (n·τ) n = 0: three rows of rank two (the SVD handles the redundancy).
                for k in 0..3 {
                    let mut row = vec![0.0; nbar];
                    for j in 0..3 {
                        row[c0 + j] = if k == j { 1.0 } else { 0.0 } - n[k] * n[j];
                    }
                    rows.push((row, 0.0));
                }
            } else {
                for k in 0..g.torque_dim {
                    let mut row = vec![0.0; nbar];
                    row[c0 + k] = 1.0;
                    rows.push((row, 0.0));
                }
            }
        }
        o += t;
    }
    let ne = rows.len();
    let mut k = DMatrix::zeros(nbar + ne, nbar + ne);
    let mut rhs = DVector::zeros(nbar + ne);
    k.view_mut((0, 0), (nbar, nbar)).copy_from(&w);
    let fref = DVector::from_column_slice(&inst.reference);
    rhs.rows_mut(0, nbar).copy_from(&(&w * &fref));
    for (i, (row, b)) in rows.iter().enumerate() {
        for c in 0..nbar {
            k[(nbar + i, c)] = row[c];
            k[(c, nbar + i)] = row[c];
        }
        rhs[nbar + i] = *b;
    }
    let sol = k.svd(true, true).solve(&rhs, 1e-12).expect("SVD solve");
    sol.rows(0, nbar).into_owned()
}

/// The 10⁴ instances: m = 2, 3, 4; planar and spatial; contact and bilateral; a quarter with
/// loose bounds (nothing expected to bind).
fn instance(k: usize, rng: &mut SplitMix) -> WrenchQpInstance {
    let m = 2 + k % 3;
    let planar = (k / 3) % 2 == 0;
    let contact = (k / 6) % 2 == 0;
    let loose = (k / 12) % 4 == 0;
    WrenchQpInstance::random(rng, m, planar, contact, loose)
}

#[test]
fn random_feasible_instances_meet_kkt_bounds_and_wrench() {
    let mut rng = SplitMix::new(25);
    let (mut worst_kkt, mut worst_viol, mut worst_eq, mut worst_an) =
        (0.0f64, f64::MIN, 0.0f64, 0.0f64);
    let mut unconstrained = 0;
    let mut active_instances = 0;
    for k in 0..10_000 {
        let inst = instance(k, &mut rng);
        let mut qp = inst.build(WrenchQpSettings::default()).expect("build");
        let sol = qp.solve().expect("solve").clone();
        assert!(
            !sol.infeasible,
            "instance {k}: flagged infeasible ({:?})",
            sol.status
        );
        let kkt = qp.kkt_residual();
        assert!(kkt.max() <= 1e-8, "instance {k}: KKT residual {kkt:?}");
        let f = sol.forces.as_slice();
        let viol = violation(&inst, f);
        assert!(viol <= 1e-9, "instance {k}: a bound violated by {viol:e}");
        let eq = wrench_error(&inst, f);
        assert!(eq <= 1e-9, "instance {k}: |G f − w| = {eq:e}");
        worst_kkt = worst_kkt.max(kkt.max());
        worst_viol = worst_viol.max(viol);
        worst_eq = worst_eq.max(eq);
        if sol.cone_active.iter().chain(&sol.torque_active).any(|a| *a) {
            active_instances += 1;
        }
        // Where the analytic minimiser keeps a margin to every inequality, the QP must equal it.
        let fa = analytic_minimiser(&inst);
        if violation(&inst, fa.as_slice()) < -1e-4 && wrench_error(&inst, fa.as_slice()) < 1e-9 {
            unconstrained += 1;
            let scale = 1.0 + fa.amax();
            let diff = (&sol.forces - &fa).amax() / scale;
            assert!(
                diff <= 1e-8,
                "instance {k}: QP differs from the analytic minimiser by {diff:e}"
            );
            worst_an = worst_an.max(diff);
        }
    }
    eprintln!(
        "10⁴ instances: KKT ≤ {worst_kkt:.2e}, violation ≤ {worst_viol:.2e}, |Gf − w| ≤ \
         {worst_eq:.2e}; {unconstrained} unconstrained (analytic ≤ {worst_an:.2e}), \
         {active_instances} with an active bound"
    );
    assert!(
        unconstrained >= 1500,
        "only {unconstrained} instances with nothing binding"
    );
    assert!(
        active_instances >= 3000,
        "only {active_instances} instances with a binding bound"
    );
}

/// ½ (f − f_ref)ᵀ W (f − f_ref), W block-diagonal per grasp.
fn objective(inst: &WrenchQpInstance, f: &[f64]) -> f64 {
    let mut o = 0;
    let mut total = 0.0;
    for g in &inst.grasps {
        let t = g.force_dim + g.torque_dim;
        let d: Vec<f64> = (0..t).map(|r| f[o + r] - inst.reference[o + r]).collect();
        for r in 0..t {
            for c in 0..t {
                total += 0.5 * d[r] * g.weight[r][c] * d[c];
            }
        }
        o += t;
    }
    total
}

/// The reduced program's active-set candidate (kept only when it satisfies the program's KKT
/// conditions) is the minimiser clarabel approximates: on the 10⁴ instances, its KKT residual
/// far below clarabel's tolerances, every bound kept, an objective not above clarabel's split's.
#[test]
fn the_active_set_shortcut_is_clarabels_split() {
    let mut rng = SplitMix::new(25);
    let (mut taken, mut apart, mut worst_diff, mut worst_kkt) = (0, 0, 0.0f64, 0.0f64);
    let plain = WrenchQpSettings {
        shortcut: false,
        ..WrenchQpSettings::default()
    };
    for k in 0..10_000 {
        let inst = instance(k, &mut rng);
        let mut qp = inst.build(WrenchQpSettings::default()).expect("build");
        let sol = qp.solve().expect("solve").clone();
        let mut reference = inst.build(plain.clone()).expect("build");
        let expected = reference.solve().expect("solve").clone();
        assert!(
            !expected.shortcut,
            "instance {k}: shortcut taken with it off"
        );
        if !sol.shortcut {
            continue;
        }
        taken += 1;
        // The candidate solves the KKT equations by Newton's method: far below clarabel's
        // tolerances (1e-10 on the reduced program).
        let kkt = qp.kkt_residual().max();
        assert!(
            kkt <= 1e-10,
            "instance {k}: the candidate's KKT residual {kkt:e}"
        );
        let f = sol.forces.as_slice();
        let viol = violation(&inst, f);
        assert!(viol <= 1e-9, "instance {k}: a bound violated by {viol:e}");
        let eq = wrench_error(&inst, f);
        assert!(eq <= 1e-9, "instance {k}: |G f − w| = {eq:e}");
        // Both splits are feasible: the minimiser's objective is not above clarabel's.
        let (oc, oe) = (
            objective(&inst, f),
            objective(&inst, expected.forces.as_slice()),
        );
        assert!(
            oc <= oe + 1e-10 * (1.0 + oe.abs()),
            "instance {k}: objective {oc:e} above clarabel's {oe:e}"
        );
        // clarabel's split is accurate to its tolerances only: where a constraint is nearly
        // degenerate, its gap of about 1e-12 moves the split by about the square root.
        let diff = (&sol.forces - &expected.forces).amax() / (1.0 + expected.forces.amax());
        if diff > 1e-8 {
            apart += 1;
        }
        worst_diff = worst_diff.max(diff);
        worst_kkt = worst_kkt.max(kkt);
    }
    eprintln!(
        "10⁴ instances: the candidate held in {taken}; KKT ≤ {worst_kkt:.2e}, ≤ {worst_diff:.2e} \
         from clarabel's split ({apart} more than 1e-8 apart)"
    );
    assert!(
        taken >= 1000,
        "the candidate held in only {taken} instances"
    );
}

#[test]
fn solves_are_deterministic_and_independent_of_the_previous_step() {
    let mut rng = SplitMix::new(7);
    for k in 0..60 {
        let a = instance(k, &mut rng);
        // Same structure, other values: the same layout with a new objective and wrench.
        let mut b = a.clone();
        for x in &mut b.reference {
            *x += rng.uniform(-5.0, 5.0);
        }
        // The first solve sets the solver up (its equilibration from these values); later solves
        // update its data: they agree with the first to the solver's accuracy, and exactly with
        // each other whatever was solved in between.
        let mut qp = a.build(WrenchQpSettings::default()).unwrap();
        let first = qp.solve().unwrap().forces.clone();
        let second = qp.solve().unwrap().forces.clone();
        b.fill(&mut qp);
        qp.solve().unwrap();
        a.fill(&mut qp);
        let again = qp.solve().unwrap().forces.clone();
        assert_eq!(second, again, "instance {k}: a repeated solve differs");
        let d = (&first - &second).amax() / (1.0 + first.amax());
        assert!(
            d <= 1e-8,
            "instance {k}: setup and update solves differ by {d:e}"
        );
    }
}

#[test]
fn an_infeasible_wrench_returns_a_feasible_split_and_the_flag() {
    let mut rng = SplitMix::new(3);
    let mut seen = 0;
    for k in 0..40 {
        let mut inst = WrenchQpInstance::random(&mut rng, 2 + k % 3, k % 2 == 0, true, false);
        // A wrench far beyond what the torque bounds and normal-force caps let the grasps deliver.
        for w in &mut inst.wrench {
            *w *= 1e3;
        }
        let mut qp = inst.build(WrenchQpSettings::default()).unwrap();
        let sol = qp.solve().unwrap().clone();
        let kkt = qp.kkt_residual();
        assert!(
            kkt.max() <= 1e-8,
            "instance {k}: the fallback's KKT residual {kkt:?}"
        );
        assert!(sol.infeasible, "instance {k}: not flagged");
        assert!(
            sol.wrench_error.amax() > 1.0,
            "instance {k}: wrench error {}",
            sol.wrench_error.amax()
        );
        let viol = violation(&inst, sol.forces.as_slice());
        assert!(
            viol <= 1e-7,
            "instance {k}: the split violates a bound by {viol:e}"
        );
        seen += 1;
    }
    assert_eq!(seen, 40);
}

#[test]
fn bounds_that_admit_no_split_fall_back_to_the_reference() {
    let mut rng = SplitMix::new(4);
    let mut inst = WrenchQpInstance::random(&mut rng, 3, false, false, false);
    // A joint whose offset alone exceeds its upper bound by far more than any force can cancel.
    let g = &mut inst.grasps[0];
    g.tau_min[0] = Some(-1.0);
    g.tau_max[0] = Some(1.0);
    g.offset[0] = 1e9;
    let mut qp = inst.build(WrenchQpSettings::default()).unwrap();
    let sol = qp.solve().unwrap();
    assert!(sol.infeasible);
    assert!(!matches!(sol.status, QpStatus::Solved), "{:?}", sol.status);
    assert_eq!(sol.forces.as_slice(), inst.reference.as_slice());
}

#[test]
fn bad_specs_are_named_errors() {
    let g = |cone| QpGrasp {
        force_dim: 3,
        torque_dim: 0,
        cone,
        tau_min: vec![-1.0],
        tau_max: vec![1.0],
    };
    let spec = |grasps| WrenchQpSpec {
        dim: 6,
        grasps,
        settings: WrenchQpSettings::default(),
    };
    let contact = |mu, f_min, f_max, torsional_mu| {
        GraspCone::Contact(ContactCone {
            mu,
            torsional_mu,
            f_min,
            f_max,
        })
    };
    let cases = [
        (
            spec(vec![g(contact(0.0, 0.0, 1.0, None))]),
            "friction coefficient",
        ),
        (
            spec(vec![g(contact(f64::NAN, 0.0, 1.0, None))]),
            "friction coefficient",
        ),
        (
            spec(vec![g(contact(0.5, 2.0, 1.0, None))]),
            "normal-force bounds",
        ),
        (
            spec(vec![g(contact(0.5, 0.0, 1.0, Some(0.01)))]),
            "torsional",
        ),
        (spec(vec![]), "grasps"),
    ];
    for (s, what) in cases {
        let e = WrenchQp::new(s).expect_err(what);
        assert!(matches!(e, SystemError::InvalidOption { .. }), "{e}");
        assert!(e.to_string().contains(what), "{e} (expected `{what}`)");
    }
    let mut bounds = g(GraspCone::Bilateral);
    bounds.tau_min = vec![1.0];
    let e = WrenchQp::new(spec(vec![bounds])).unwrap_err();
    assert!(e.to_string().contains("τ_min < τ_max"), "{e}");
    // A non-finite wrench is an error, not a solve.
    let mut rng = SplitMix::new(1);
    let inst = WrenchQpInstance::random(&mut rng, 2, false, true, false);
    let mut qp = inst.build(WrenchQpSettings::default()).unwrap();
    qp.data.wrench[0] = f64::NAN;
    let e = qp.solve().unwrap_err();
    assert!(e.to_string().contains("non-finite"), "{e}");
}

/// Three point contacts on one line, exactly (G has rank 5: no moment about the line; the
/// equalities cannot be eliminated and the full program solves the step) and to 1e-11 m
/// (numerically rank 5): the split keeps the bounds and delivers the wrench (consistent: G times
/// a feasible split).
#[test]
fn collinear_point_contacts_still_meet_the_bounds_and_the_wrench() {
    let mut rng = SplitMix::new(9);
    let mut solved = 0;
    while solved < 10 {
        let mut inst = WrenchQpInstance::random(&mut rng, 3, false, true, false);
        if inst.grasps.iter().any(|g| g.torque_dim != 0) {
            continue;
        }
        // Grasp i at (x_i, y_i, 0): the object wrench of force f_i is [f_i; r_i × f_i].
        let xs = [-0.3, 0.1, 0.4];
        let off = if solved % 2 == 0 { 0.0 } else { 1e-11 };
        let ys = [0.0, off, -off];
        for (row, map) in inst.grasp_map.iter_mut().enumerate() {
            for (i, (x, y)) in xs.iter().zip(ys).enumerate() {
                for k in 0..3 {
                    let r = nalgebra::Vector3::new(*x, y, 0.0);
                    let mut e = nalgebra::Vector3::zeros();
                    e[k] = 1.0;
                    let w = r.cross(&e);
                    map[3 * i + k] = match row {
                        0..=2 => f64::from(row == k),
                        _ => w[row - 3],
                    };
                }
            }
        }
        for (r, w) in inst.wrench.iter_mut().enumerate() {
            *w = inst.grasp_map[r]
                .iter()
                .zip(&inst.interior_point)
                .map(|(a, b)| a * b)
                .sum();
        }
        let mut qp = inst.build(WrenchQpSettings::default()).unwrap();
        let sol = qp.solve().unwrap().clone();
        assert!(!sol.infeasible, "{:?}", sol.status);
        let kkt = qp.kkt_residual();
        assert!(kkt.max() <= 1e-8, "KKT residual {kkt:?}");
        let f = sol.forces.as_slice();
        let viol = violation(&inst, f);
        assert!(viol <= 1e-9, "a bound violated by {viol:e}");
        let eq = wrench_error(&inst, f);
        assert!(eq <= 1e-9, "|G f − w| = {eq:e}");
        solved += 1;
    }
}
