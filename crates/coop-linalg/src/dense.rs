//! Runtime-sized dense products and factorisations in place on preallocated storage (the matrices
//! are small, ≤ 20 or so, so plain loops are as fast as blocked code). All routines are
//! allocation-free; the factorisations follow the crate's singularity policy
//! ([`crate::negligible_pivot`]).

use nalgebra::{DMatrix, DVector};

/// `c = alpha · a · b + beta · c` on contiguous column-major storage (nalgebra's `gemm` hands sizes
/// > 5 to matrixmultiply, which allocates packing buffers). `beta == 0` overwrites `c`.
pub fn mm(c: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64) {
    let (m, k) = (a.nrows(), a.ncols());
    debug_assert_eq!(b.nrows(), k);
    debug_assert_eq!((c.nrows(), c.ncols()), (m, b.ncols()));
    let (a_s, b_s) = (a.as_slice(), b.as_slice());
    for (cj, bj) in c
        .as_mut_slice()
        .chunks_exact_mut(m.max(1))
        .zip(b_s.chunks_exact(k.max(1)))
    {
        if beta == 0.0 {
            cj.fill(0.0);
        } else if beta != 1.0 {
            cj.iter_mut().for_each(|x| *x *= beta);
        }
        for (al, &blj) in a_s.chunks_exact(m.max(1)).zip(bj) {
            let f = alpha * blj;
            if f != 0.0 {
                for (x, y) in cj.iter_mut().zip(al) {
                    *x += f * y;
                }
            }
        }
    }
}

/// `c = alpha · aᵀ · b + beta · c` on contiguous column-major storage.
// The column loop is written out as in `mm` rather than shared through an `#[inline(always)]`
// iterator helper: the helper measured one instruction more per `mm` + `mtm` pair at n = 3, 7
// and 14 (callgrind).
pub fn mtm(c: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64) {
    let (k, m) = (a.nrows(), a.ncols());
    debug_assert_eq!(b.nrows(), k);
    debug_assert_eq!((c.nrows(), c.ncols()), (m, b.ncols()));
    let (a_s, b_s) = (a.as_slice(), b.as_slice());
    for (cj, bj) in c
        .as_mut_slice()
        .chunks_exact_mut(m.max(1))
        .zip(b_s.chunks_exact(k.max(1)))
    {
        for (x, ai) in cj.iter_mut().zip(a_s.chunks_exact(k.max(1))) {
            let s: f64 = ai.iter().zip(bj).map(|(p, q)| p * q).sum();
            *x = if beta == 0.0 {
                alpha * s
            } else {
                alpha * s + beta * *x
            };
        }
    }
}

/// In-place Cholesky factorisation `A = L Lᵀ` of the symmetric matrix `a` (only the lower triangle is
/// read). On success the lower triangle holds `L` and the strict upper triangle is zeroed.
/// Returns `false` when `a` is not (numerically) positive definite.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    debug_assert_eq!(n, a.ncols());
    let floor = crate::pivot_floor(crate::max_abs((0..n).map(|i| &a.as_slice()[i * n + i])), n);
    let data = a.as_mut_slice();
    // Right-looking, column by column on the contiguous columns of the lower triangle.
    for j in 0..n {
        let (left, right) = data.split_at_mut((j + 1) * n);
        let cj = &mut left[j * n..];
        let d = cj[j];
        if crate::below_floor(d, floor) {
            return false;
        }
        let ljj = d.sqrt();
        let inv = 1.0 / ljj;
        cj[j] = ljj;
        for v in &mut cj[j + 1..] {
            *v *= inv;
        }
        for (kk, ck) in right.chunks_exact_mut(n).enumerate() {
            let k = j + 1 + kk;
            let lkj = cj[k];
            if lkj != 0.0 {
                for (x, l) in ck[k..].iter_mut().zip(&cj[k..]) {
                    *x -= lkj * l;
                }
            }
        }
        for v in &mut cj[..j] {
            *v = 0.0;
        }
    }
    true
}

const STACK: usize = 64;

/// The reciprocals of the diagonal of the column-major n×n factor `ls`, on the stack, for solves
/// against several right-hand sides (multiplications instead of divisions); None above `STACK`.
fn diagonal_reciprocals(ls: &[f64], n: usize) -> Option<[f64; STACK]> {
    (n <= STACK).then(|| {
        let mut inv = [0.0f64; STACK];
        for k in 0..n {
            inv[k] = 1.0 / ls[k * n + k];
        }
        inv
    })
}

/// Solves `L Lᵀ x = b` in place for every column of `b`, with `l` from [`cholesky_in_place`].
pub fn cholesky_solve_columns(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = l.nrows();
    if n == 0 {
        return;
    }
    let ls = l.as_slice();
    let inv = diagonal_reciprocals(ls, n);
    for col in b.as_mut_slice().chunks_exact_mut(n) {
        cholesky_solve_slice(ls, n, inv.as_ref().map(|v| &v[..n]), col);
    }
}

/// `L Lᵀ x = b` for one right-hand side held in a slice (column-major `ls`, n×n); `inv` holds the
/// reciprocals of L's diagonal when the caller has them.
fn cholesky_solve_slice(ls: &[f64], n: usize, inv: Option<&[f64]>, x: &mut [f64]) {
    let x = &mut x[..n];
    // Forward: L y = b, column-oriented (L's columns are contiguous).
    for (k, lk) in ls.chunks_exact(n).enumerate().take(n) {
        let r = match inv {
            Some(v) => v[k],
            None => 1.0 / lk[k],
        };
        let (head, tail) = x.split_at_mut(k + 1);
        let yk = head[k] * r;
        head[k] = yk;
        if yk != 0.0 {
            for (xi, li) in tail.iter_mut().zip(&lk[k + 1..]) {
                *xi -= li * yk;
            }
        }
    }
    // Backward: Lᵀ x = y; row i of Lᵀ is column i of L.
    for (i, li) in ls.chunks_exact(n).enumerate().take(n).rev() {
        let r = match inv {
            Some(v) => v[i],
            None => 1.0 / li[i],
        };
        let (head, tail) = x.split_at_mut(i + 1);
        let s: f64 = li[i + 1..]
            .iter()
            .zip(tail.iter())
            .map(|(a, b)| a * b)
            .sum();
        head[i] = (head[i] - s) * r;
    }
}

/// Solves `L Lᵀ x = b` in place for a vector `b`.
pub fn cholesky_solve_vector(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows();
    cholesky_solve_slice(l.as_slice(), n, None, b.as_mut_slice());
}

/// In-place LU factorisation with partial pivoting, `P A = L U` (unit lower `L` below the diagonal,
/// `U` on and above it); `piv[k]` is the row swapped with row `k` at step `k`.
/// Returns `false` when a pivot is zero or not finite (singular matrix).
pub fn lu_in_place(a: &mut DMatrix<f64>, piv: &mut [usize]) -> bool {
    let n = a.nrows();
    debug_assert_eq!(n, a.ncols());
    debug_assert!(piv.len() >= n);
    let floor = crate::pivot_floor(crate::max_abs(a.iter()), n);
    for k in 0..n {
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for i in (k + 1)..n {
            let v = a[(i, k)].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        piv[k] = p;
        if crate::below_floor(best, floor) {
            return false;
        }
        if p != k {
            a.swap_rows(k, p);
        }
        let akk = a[(k, k)];
        for i in (k + 1)..n {
            let f = a[(i, k)] / akk;
            a[(i, k)] = f;
            if f != 0.0 {
                for j in (k + 1)..n {
                    let v = a[(k, j)];
                    a[(i, j)] -= f * v;
                }
            }
        }
    }
    true
}

/// Solves `A x = b` in place for every column of `b`, with `lu`, `piv` from [`lu_in_place`].
pub fn lu_solve_columns(lu: &DMatrix<f64>, piv: &[usize], b: &mut DMatrix<f64>) {
    let n = lu.nrows();
    if n == 0 {
        return;
    }
    let ls = lu.as_slice();
    let inv = diagonal_reciprocals(ls, n);
    for col in b.as_mut_slice().chunks_exact_mut(n) {
        lu_solve_slice(ls, n, piv, inv.as_ref().map(|v| &v[..n]), col);
    }
}

/// Solves `A x = b` in place for a right-hand side held in a slice, with `lu`, `piv` from
/// [`lu_in_place`].
pub fn lu_solve_in_slice(lu: &DMatrix<f64>, piv: &[usize], b: &mut [f64]) {
    lu_solve_slice(lu.as_slice(), lu.nrows(), piv, None, b);
}

/// `A x = b` for one right-hand side in a slice (column-major LU factors).
fn lu_solve_slice(ls: &[f64], n: usize, piv: &[usize], inv: Option<&[f64]>, x: &mut [f64]) {
    for k in 0..n {
        let p = piv[k];
        if p != k {
            x.swap(k, p);
        }
    }
    // L y = P b (unit lower), column-oriented.
    for k in 0..n {
        let xk = x[k];
        if xk != 0.0 {
            let lk = &ls[k * n..(k + 1) * n];
            for (xi, li) in x[k + 1..].iter_mut().zip(&lk[k + 1..]) {
                *xi -= li * xk;
            }
        }
    }
    // U x = y, column-oriented from the bottom.
    for k in (0..n).rev() {
        let uk = &ls[k * n..(k + 1) * n];
        let xk = match inv {
            Some(v) => x[k] * v[k],
            None => x[k] / uk[k],
        };
        x[k] = xk;
        if xk != 0.0 {
            for (xi, ui) in x[..k].iter_mut().zip(&uk[..k]) {
                *xi -= ui * xk;
            }
        }
    }
}

/// Solves `A x = b` in place for a vector `b`, with `lu`, `piv` from [`lu_in_place`].
pub fn lu_solve_vector(lu: &DMatrix<f64>, piv: &[usize], b: &mut DVector<f64>) {
    let n = lu.nrows();
    lu_solve_slice(lu.as_slice(), n, piv, None, b.as_mut_slice());
}

/// Smallest eigenvalue of the symmetric matrix held in `a` (destroyed), by cyclic Jacobi rotations.
/// Accurate to a few ulps of the largest eigenvalue; `a` is small (≤ 6 here).
pub fn symmetric_min_eigenvalue(a: &mut DMatrix<f64>) -> f64 {
    let n = a.nrows();
    if n == 0 {
        return f64::INFINITY;
    }
    if n == 1 {
        return a[(0, 0)];
    }
    if n == 2 {
        let (p, q, r) = (a[(0, 0)], a[(0, 1)], a[(1, 1)]);
        let m = 0.5 * (p + r);
        let d = (0.25 * (p - r) * (p - r) + q * q).sqrt();
        // Smaller root computed stably from the product of the roots when they have the same sign.
        let big = if m >= 0.0 { m + d } else { m - d };
        let det = p * r - q * q;
        return if m >= 0.0 {
            if big != 0.0 {
                det / big
            } else {
                0.0
            }
        } else {
            big
        };
    }
    for _sweep in 0..30 {
        let mut rotated = false;
        for p in 0..n {
            for q in (p + 1)..n {
                let apq = a[(p, q)];
                let app = a[(p, p)];
                let aqq = a[(q, q)];
                // Negligible against both diagonal entries: drop it (Numerical Recipes' test).
                let g = 100.0 * apq.abs();
                if app.abs() + g == app.abs() && aqq.abs() + g == aqq.abs() {
                    a[(p, q)] = 0.0;
                    a[(q, p)] = 0.0;
                    continue;
                }
                rotated = true;
                let theta = (aqq - app) / (2.0 * apq);
                let t = if theta == 0.0 {
                    1.0
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let akp = a[(k, p)];
                    let akq = a[(k, q)];
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[(p, k)];
                    let aqk = a[(q, k)];
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
            }
        }
        if !rotated {
            break;
        }
    }
    let mut m = f64::INFINITY;
    for i in 0..n {
        m = m.min(a[(i, i)]);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn spd(n: usize, seed: &[f64]) -> DMatrix<f64> {
        let b = DMatrix::from_iterator(n, n, seed.iter().copied().cycle().take(n * n));
        &b * b.transpose() + DMatrix::identity(n, n) * 0.5
    }

    proptest! {
        #[test]
        fn cholesky_solves(seed in proptest::collection::vec(-1.0f64..1.0, 36), rhs in proptest::collection::vec(-1.0f64..1.0, 6)) {
            for n in 1..=6 {
                let a = spd(n, &seed);
                let mut l = a.clone();
                prop_assert!(cholesky_in_place(&mut l));
                let b = DVector::from_column_slice(&rhs[..n]);
                let mut x = b.clone();
                cholesky_solve_vector(&l, &mut x);
                prop_assert!((&a * &x - &b).norm() < 1e-10);
                let mut xm = DMatrix::identity(n, n);
                cholesky_solve_columns(&l, &mut xm);
                prop_assert!((&a * &xm - DMatrix::identity(n, n)).norm() < 1e-9);
            }
        }

        #[test]
        fn lu_solves(seed in proptest::collection::vec(-1.0f64..1.0, 36), rhs in proptest::collection::vec(-1.0f64..1.0, 6)) {
            for n in 1..=6 {
                let a = DMatrix::from_iterator(n, n, seed.iter().copied().take(n * n)) + DMatrix::identity(n, n) * 3.0;
                let mut lu = a.clone();
                let mut piv = [0usize; 6];
                prop_assert!(lu_in_place(&mut lu, &mut piv));
                let b = DVector::from_column_slice(&rhs[..n]);
                let mut x = b.clone();
                lu_solve_vector(&lu, &piv, &mut x);
                prop_assert!((&a * &x - &b).norm() < 1e-10);
                let mut xm = DMatrix::identity(n, n);
                lu_solve_columns(&lu, &piv, &mut xm);
                prop_assert!((&a * &xm - DMatrix::identity(n, n)).norm() < 1e-9);
            }
        }

        #[test]
        fn min_eigenvalue_matches_nalgebra(seed in proptest::collection::vec(-1.0f64..1.0, 36)) {
            for n in 1..=6 {
                let a = spd(n, &seed);
                let expected = a.clone().symmetric_eigenvalues().min();
                let mut s = a.clone();
                let got = symmetric_min_eigenvalue(&mut s);
                prop_assert!((got - expected).abs() < 1e-12 * a.norm().max(1.0), "n={} got {} expected {}", n, got, expected);
            }
        }
    }

    #[test]
    fn products_match_nalgebra() {
        let a = DMatrix::from_fn(7, 6, |i, j| (i as f64 * 0.3 - j as f64 * 0.7).sin());
        let b = DMatrix::from_fn(6, 8, |i, j| (i as f64 * 0.5 + j as f64 * 0.2).cos());
        let b2 = DMatrix::from_fn(7, 8, |i, j| (i as f64 * 0.9 - j as f64 * 0.1).cos());
        let mut c = DMatrix::from_element(7, 8, 1.0);
        mm(&mut c, 2.0, &a, &b, 0.5);
        assert!((&c - (&a * &b * 2.0 + DMatrix::from_element(7, 8, 0.5))).norm() < 1e-13);
        let mut c = DMatrix::from_element(6, 8, f64::NAN);
        mtm(&mut c, -1.0, &a, &b2, 0.0);
        assert!((&c + a.transpose() * &b2).norm() < 1e-13);
    }

    #[test]
    fn singular_matrices_are_refused() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let mut piv = [0usize; 2];
        assert!(!lu_in_place(&mut a.clone(), &mut piv));
        assert!(!cholesky_in_place(&mut a));
        let mut nan = DMatrix::from_row_slice(2, 2, &[f64::NAN, 0.0, 0.0, 1.0]);
        assert!(!cholesky_in_place(&mut nan.clone()));
        assert!(!lu_in_place(&mut nan, &mut piv));
    }
}
