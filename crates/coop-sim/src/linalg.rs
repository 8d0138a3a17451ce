//! Small allocation-free dense solves for the per-step hot paths.
use nalgebra::DMatrix;

/// LU factorisation with partial pivoting of the square `a` in place; `piv` receives the row
/// permutation. Returns false when a pivot is (numerically) zero.
pub(crate) fn lu_in_place(a: &mut DMatrix<f64>, piv: &mut [usize]) -> bool {
    let n = a.nrows();
    let scale = a
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    for k in 0..n {
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for r in k + 1..n {
            if a[(r, k)].abs() > best {
                best = a[(r, k)].abs();
                p = r;
            }
        }
        piv[k] = p;
        if best.is_nan() || best <= 1e-14 * scale {
            return false;
        }
        if p != k {
            a.swap_rows(k, p);
        }
        let d = a[(k, k)];
        for r in k + 1..n {
            let f = a[(r, k)] / d;
            a[(r, k)] = f;
            for c in k + 1..n {
                a[(r, c)] -= f * a[(k, c)];
            }
        }
    }
    true
}

/// Solves `A x = b` in place in `b` from the factors of [`lu_in_place`].
pub(crate) fn lu_solve(lu: &DMatrix<f64>, piv: &[usize], b: &mut [f64]) {
    let n = lu.nrows();
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for r in 0..n {
        let mut s = b[r];
        for c in 0..r {
            s -= lu[(r, c)] * b[c];
        }
        b[r] = s;
    }
    for r in (0..n).rev() {
        let mut s = b[r];
        for c in r + 1..n {
            s -= lu[(r, c)] * b[c];
        }
        b[r] = s / lu[(r, r)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn lu_solves_well_conditioned_systems(vals in proptest::collection::vec(-1.0f64..1.0, 16), rhs in proptest::collection::vec(-1.0f64..1.0, 4)) {
            let mut a = DMatrix::from_row_slice(4, 4, &vals);
            for i in 0..4 { a[(i, i)] += 5.0; }
            let orig = a.clone();
            let mut piv = [0usize; 4];
            prop_assert!(lu_in_place(&mut a, &mut piv));
            let mut x = rhs.clone();
            lu_solve(&a, &piv, &mut x);
            let r = &orig * nalgebra::DVector::from_vec(x) - nalgebra::DVector::from_vec(rhs);
            prop_assert!(r.norm() < 1e-12);
        }
    }

    #[test]
    fn singular_is_refused() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert!(!lu_in_place(&mut a, &mut [0, 0]));
    }
}
