//! Criterion benches: a full `CooperativeSystem::update` (task-space arms, G, Ġ v0, Ω, Ψ, Ψ v0, Γ, Υ,
//! (Gᵀ)⁺ and the internal-force projector), `distribute`, and the constrained plant's
//! `constrained_accelerations`, for the paper's dual two-link case and for two 7-joint Panda arms
//! holding the spatial box rigidly.

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use coop_system::SystemOptions;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench_case(c: &mut Criterion, label: &str, case: Case) {
    let mut sys = system(&case, SystemOptions::default());
    let mut plant = plant(&case);
    let (s, u, fd, tau) = bench_inputs(&case, &mut sys);
    c.bench_function(&format!("{label}/update"), |b| {
        b.iter(|| {
            sys.update(
                black_box(&s.q),
                black_box(&s.qd),
                black_box(&s.x0),
                black_box(&s.v0),
            )
            .unwrap()
        })
    });
    let mut lean = system(
        &case,
        SystemOptions {
            psi_matrix: false,
            ..SystemOptions::default()
        },
    );
    c.bench_function(&format!("{label}/update_without_psi_matrix"), |b| {
        b.iter(|| {
            lean.update(
                black_box(&s.q),
                black_box(&s.qd),
                black_box(&s.x0),
                black_box(&s.v0),
            )
            .unwrap()
        })
    });
    c.bench_function(&format!("{label}/distribute"), |b| {
        b.iter(|| {
            sys.distribute(black_box(&u), None).unwrap();
        })
    });
    c.bench_function(&format!("{label}/constrained_accelerations"), |b| {
        b.iter(|| {
            plant
                .constrained_accelerations(
                    black_box(&s.q),
                    black_box(&s.qd),
                    black_box(&s.x0),
                    black_box(&s.v0),
                    black_box(tau.as_slice()),
                    black_box(&fd),
                )
                .unwrap();
        })
    });
}

/// The coop-dynamics call `update` makes per arm (`arm_terms`) and the separate algorithms it
/// replaces, to see where the time goes.
fn bench_arm_terms(c: &mut Criterion, label: &str, case: Case) {
    use coop_dynamics::{arm_terms, coriolis_matrix, crba, gravity, jacobian_dot, rnea, Workspace};
    let mut sys = system(&case, SystemOptions::default());
    let qn = nominal_q(&case, &mut sys);
    let mut rng = Lcg(42);
    let s = random_state(&case, &mut sys, &qn, &mut rng);
    let a = &sys.assembly().arms[0];
    let chain = a.chain.clone();
    let (q, qd) = (&s.q[..a.dof], &s.qd[..a.dof]);
    let zeros = vec![0.0; a.dof];
    let mut ws = Workspace::new(&chain);
    c.bench_function(&format!("{label}/arm0_arm_terms"), |b| {
        b.iter(|| arm_terms(&chain, &mut ws, black_box(q), black_box(qd)).unwrap())
    });
    c.bench_function(&format!("{label}/arm0_jacobian_dot"), |b| {
        b.iter(|| jacobian_dot(&chain, &mut ws, black_box(q), black_box(qd)).unwrap())
    });
    c.bench_function(&format!("{label}/arm0_crba"), |b| {
        b.iter(|| crba(&chain, &mut ws, black_box(q)).unwrap())
    });
    c.bench_function(&format!("{label}/arm0_coriolis_matrix"), |b| {
        b.iter(|| coriolis_matrix(&chain, &mut ws, black_box(q), black_box(qd)).unwrap())
    });
    c.bench_function(&format!("{label}/arm0_gravity"), |b| {
        b.iter(|| gravity(&chain, &mut ws, black_box(q)).unwrap())
    });
    c.bench_function(&format!("{label}/arm0_rnea"), |b| {
        b.iter(|| {
            rnea(
                &chain,
                &mut ws,
                black_box(q),
                black_box(qd),
                black_box(&zeros),
            )
            .unwrap()
        })
    });
}

fn benches(c: &mut Criterion) {
    bench_arm_terms(c, "paper_dual_two_link", paper_pair());
    bench_arm_terms(c, "dual_panda_box", panda_pair());
    bench_case(c, "paper_dual_two_link", paper_pair());
    bench_case(c, "dual_panda_box", panda_pair());
}

criterion_group!(benches_group, benches);
criterion_main!(benches_group);
