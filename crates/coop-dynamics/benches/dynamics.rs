//! Criterion benches of the algorithms on the shipped arms (those whose URDF exists).
//! `cargo bench -p coop-dynamics --features bench`; `coop bench dynamics` is the quicker
//! command-line equivalent.
use std::hint::black_box;
use std::path::Path;

use coop_dynamics::{aba, coriolis_matrix, crba, gravity, jacobian, rnea, Chain, Workspace};
use criterion::{criterion_group, criterion_main, Criterion};

/// 64 deterministic states: q ∈ (−1.5, 1.5), q̇, q̈ ∈ (−1, 1), τ ∈ (−5, 5).
fn states(n: usize) -> Vec<[Vec<f64>; 4]> {
    let mut x: u64 = 42;
    let mut next = move |lo: f64, hi: f64| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
    };
    (0..64)
        .map(|_| {
            [
                (0..n).map(|_| next(-1.5, 1.5)).collect(),
                (0..n).map(|_| next(-1.0, 1.0)).collect(),
                (0..n).map(|_| next(-1.0, 1.0)).collect(),
                (0..n).map(|_| next(-5.0, 5.0)).collect(),
            ]
        })
        .collect()
}

fn bench_chain(c: &mut Criterion, name: &str, file: &str, base: &str, tip: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(file);
    if !path.exists() {
        eprintln!("skipping {name}: {} not found", path.display());
        return;
    }
    let chain = Chain::from_urdf_file(&path, base, tip).expect("chain");
    let mut ws = Workspace::new(&chain);
    let xs = states(chain.dof());
    let mut g = c.benchmark_group(name);
    let mut k = 0usize;
    let mut pick = || {
        k = (k + 1) % xs.len();
        &xs[k]
    };
    g.bench_function("rnea", |b| {
        b.iter(|| {
            let [q, qd, qdd, _] = pick();
            rnea(&chain, &mut ws, black_box(q), black_box(qd), black_box(qdd)).unwrap();
            black_box(&ws.tau);
        })
    });
    g.bench_function("crba", |b| {
        b.iter(|| {
            let [q, _, _, _] = pick();
            crba(&chain, &mut ws, black_box(q)).unwrap();
            black_box(&ws.mass_matrix);
        })
    });
    g.bench_function("coriolis_matrix", |b| {
        b.iter(|| {
            let [q, qd, _, _] = pick();
            coriolis_matrix(&chain, &mut ws, black_box(q), black_box(qd)).unwrap();
            black_box(&ws.coriolis);
        })
    });
    g.bench_function("gravity", |b| {
        b.iter(|| {
            let [q, _, _, _] = pick();
            gravity(&chain, &mut ws, black_box(q)).unwrap();
            black_box(&ws.gravity_torque);
        })
    });
    g.bench_function("aba", |b| {
        b.iter(|| {
            let [q, qd, _, tau] = pick();
            aba(&chain, &mut ws, black_box(q), black_box(qd), black_box(tau)).unwrap();
            black_box(&ws.qdd);
        })
    });
    g.bench_function("fk_jacobian", |b| {
        b.iter(|| {
            let [q, _, _, _] = pick();
            jacobian(&chain, &mut ws, black_box(q)).unwrap();
            black_box(&ws.jacobian);
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_chain(c, "panda", "robots/panda.urdf", "panda_link0", "panda_hand");
    bench_chain(c, "ur5", "robots/ur5.urdf", "base_link", "tool0");
    bench_chain(c, "two_link", "robots/two_link.urdf", "base_link", "tool");
}

criterion_group!(dynamics, benches);
criterion_main!(dynamics);
