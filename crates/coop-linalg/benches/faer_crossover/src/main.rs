//! Median time of one LU factorisation and solve of an n×n system (a random diagonally dominant
//! matrix, like the plant's positive definite Schur complement) by coop-linalg's `dense` loops,
//! nalgebra's `LU` and faer's partial-pivoting LU (sequential, preallocated scratch).
use std::hint::black_box;
use std::time::Instant;

use coop_linalg::dense::{lu_in_place, lu_solve_vector};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{Mat, Par};
use nalgebra::{DMatrix, DVector};

fn matrix(n: usize) -> DMatrix<f64> {
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    let mut a = DMatrix::from_fn(n, n, |_, _| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    });
    for i in 0..n {
        a[(i, i)] += n as f64;
    }
    a
}

/// Median ns per call of `f` over `reps` batches of `iters` calls.
fn time(iters: usize, reps: usize, mut f: impl FnMut()) -> f64 {
    let mut v: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..iters {
                f();
            }
            t.elapsed().as_secs_f64() * 1e9 / iters as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[reps / 2]
}

fn main() {
    println!(
        "{:>5} {:>14} {:>14} {:>14}",
        "n", "coop-linalg µs", "nalgebra µs", "faer µs"
    );
    for n in [6, 12, 24, 48, 96, 192, 384] {
        let a = matrix(n);
        let b = DVector::from_fn(n, |i, _| i as f64 - 1.0);
        let iters = (2_000_000 / (n * n * n / 3 + 50)).clamp(5, 100_000);
        // coop-linalg: in place on preallocated storage.
        let (mut lu, mut piv, mut x) = (a.clone(), vec![0usize; n], b.clone());
        let coop = time(iters, 7, || {
            lu.copy_from(&a);
            assert!(lu_in_place(&mut lu, &mut piv));
            x.copy_from(&b);
            lu_solve_vector(&lu, &piv, &mut x);
            black_box(&x);
        });
        let reference = x.clone();
        // nalgebra: its LU takes the matrix by value (one copy per call).
        let mut y = b.clone();
        let na = time(iters, 7, || {
            let f = a.clone().lu();
            y.copy_from(&b);
            assert!(f.solve_mut(&mut y));
            black_box(&y);
        });
        // faer: partial-pivoting LU in place, scratch allocated once.
        let fa = Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
        let (mut m, mut rhs) = (fa.clone(), Mat::<f64>::zeros(n, 1));
        let (mut perm, mut perm_inv) = (vec![0usize; n], vec![0usize; n]);
        let req = factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq));
        let mut buf = MemBuffer::new(req);
        let fe = time(iters, 7, || {
            m.copy_from(&fa);
            let stack = MemStack::new(&mut buf);
            let (_, p) = factor::lu_in_place(
                m.as_mut(),
                &mut perm,
                &mut perm_inv,
                Par::Seq,
                stack,
                Default::default(),
            );
            for i in 0..n {
                rhs[(i, 0)] = b[i];
            }
            solve::solve_in_place_with_conj(
                m.as_ref(),
                m.as_ref(),
                p,
                faer::Conj::No,
                rhs.as_mut(),
                Par::Seq,
                MemStack::new(&mut buf),
            );
            black_box(&rhs);
        });
        for i in 0..n {
            let e = (rhs[(i, 0)] - reference[i])
                .abs()
                .max((y[i] - reference[i]).abs());
            assert!(
                e < 1e-9 * reference.amax().max(1.0),
                "n = {n}: the solves disagree"
            );
        }
        println!(
            "{n:>5} {:>14.2} {:>14.2} {:>14.2}",
            coop / 1e3,
            na / 1e3,
            fe / 1e3
        );
    }
}
