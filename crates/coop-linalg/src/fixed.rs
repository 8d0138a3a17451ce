//! Fixed-size versions of the factorisations in [`crate::dense`], for the arm and object sizes
//! that occur in practice (dispatched at run time by the callers): with the sizes known at compile
//! time the loops are unrolled and free of bounds checks. Same algorithms and the same singularity
//! policy ([`crate::negligible_pivot`]) as the runtime-sized routines. Allocation-free (everything
//! on the stack).
//!
//! Why both exist: with coop-system's fixed-size dispatch removed (every size through
//! [`crate::dense`]), the paper pair's `CooperativeSystem::update` takes 28 789 instead of 10 615
//! instructions and the Panda pair's 151 150 instead of 49 722; `constrained_accelerations` 16 837
//! instead of 9 602 and 82 931 instead of 48 177 (callgrind, `cpu_time` bench; docs/performance.md,
//! "System").

use nalgebra::SMatrix;

/// A fixed-size matrix from the first R·C entries (column-major) of a runtime-sized buffer. The copy
/// has a compile-time length, so it is a few vector moves rather than a `memcpy` call.
#[inline(always)]
pub fn load<const R: usize, const C: usize>(src: &[f64]) -> SMatrix<f64, R, C> {
    debug_assert_eq!(src.len(), R * C);
    let mut m = SMatrix::<f64, R, C>::zeros();
    m.as_mut_slice().copy_from_slice(&src[..R * C]);
    m
}

/// Rows `r..r+R` of a runtime-sized matrix with C columns as a fixed-size matrix (one copy of
/// compile-time length per column).
#[inline(always)]
pub fn load_rows<const R: usize, const C: usize>(
    src: &nalgebra::DMatrix<f64>,
    r: usize,
) -> SMatrix<f64, R, C> {
    debug_assert_eq!(src.ncols(), C);
    let (nr, s) = (src.nrows(), src.as_slice());
    let mut m = SMatrix::<f64, R, C>::zeros();
    for c in 0..C {
        let o = c * nr + r;
        m.column_mut(c).as_mut_slice().copy_from_slice(&s[o..o + R]);
    }
    m
}

/// Writes a fixed-size matrix into rows `r..r+R` of a runtime-sized matrix with C columns.
#[inline(always)]
pub fn store_rows<const R: usize, const C: usize>(
    dst: &mut nalgebra::DMatrix<f64>,
    r: usize,
    m: &SMatrix<f64, R, C>,
) {
    debug_assert_eq!(dst.ncols(), C);
    let nr = dst.nrows();
    let s = dst.as_mut_slice();
    for c in 0..C {
        let o = c * nr + r;
        s[o..o + R].copy_from_slice(m.column(c).as_slice());
    }
}

/// Stores a fixed-size matrix into a runtime-sized buffer of R·C entries (column-major), with a
/// compile-time length as in [`load`].
#[inline(always)]
pub fn store<const R: usize, const C: usize>(dst: &mut [f64], m: &SMatrix<f64, R, C>) {
    debug_assert_eq!(dst.len(), R * C);
    dst[..R * C].copy_from_slice(m.as_slice());
}

/// In-place Cholesky factorisation `A = L Lᵀ` (lower triangle read; strict upper zeroed), as
/// [`crate::dense::cholesky_in_place`]. `false` when not (numerically) positive definite.
#[inline(always)]
pub fn cholesky<const N: usize>(a: &mut SMatrix<f64, N, N>) -> bool {
    let floor = crate::pivot_floor(crate::max_abs((0..N).map(|i| &a.as_slice()[i * N + i])), N);
    for j in 0..N {
        let d = a[(j, j)];
        if crate::below_floor(d, floor) {
            return false;
        }
        let ljj = d.sqrt();
        let inv = 1.0 / ljj;
        a[(j, j)] = ljj;
        for i in j + 1..N {
            a[(i, j)] *= inv;
        }
        for k in j + 1..N {
            let lkj = a[(k, j)];
            for i in k..N {
                let v = a[(i, j)];
                a[(i, k)] -= lkj * v;
            }
        }
        for i in 0..j {
            a[(i, j)] = 0.0;
        }
    }
    true
}

/// `L y = b` in place for every column of `b` (L lower triangular from [`cholesky`]).
#[inline(always)]
pub fn forward_solve<const N: usize, const K: usize>(
    l: &SMatrix<f64, N, N>,
    b: &mut SMatrix<f64, N, K>,
) {
    let inv: [f64; N] = std::array::from_fn(|k| 1.0 / l[(k, k)]);
    for c in 0..K {
        for k in 0..N {
            let yk = b[(k, c)] * inv[k];
            b[(k, c)] = yk;
            for i in k + 1..N {
                b[(i, c)] -= l[(i, k)] * yk;
            }
        }
    }
}

/// `L Lᵀ x = b` in place for every column of `b`, with `l` from [`cholesky`].
#[inline(always)]
pub fn cholesky_solve<const N: usize, const K: usize>(
    l: &SMatrix<f64, N, N>,
    b: &mut SMatrix<f64, N, K>,
) {
    forward_solve(l, b);
    let inv: [f64; N] = std::array::from_fn(|k| 1.0 / l[(k, k)]);
    for c in 0..K {
        for i in (0..N).rev() {
            let mut s = b[(i, c)];
            for k in i + 1..N {
                s -= l[(k, i)] * b[(k, c)];
            }
            b[(i, c)] = s * inv[i];
        }
    }
}

/// `(L Lᵀ)⁻¹` with `l` from [`cholesky`], as `L⁻ᵀ L⁻¹` from the triangular `L⁻¹` (about a third of
/// the work of solving against the identity); symmetric by construction.
#[inline(always)]
pub fn cholesky_inverse<const N: usize>(l: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    // Y = L⁻¹, lower triangular: column c is zero above row c.
    let mut y = SMatrix::<f64, N, N>::zeros();
    let inv: [f64; N] = std::array::from_fn(|k| 1.0 / l[(k, k)]);
    for c in 0..N {
        y[(c, c)] = inv[c];
        for i in c + 1..N {
            let mut s = 0.0;
            for k in c..i {
                s -= l[(i, k)] * y[(k, c)];
            }
            y[(i, c)] = s * inv[i];
        }
    }
    // (Yᵀ Y)_ij = Σ_{k ≥ max(i, j)} Y_ki Y_kj
    let mut out = SMatrix::<f64, N, N>::zeros();
    for j in 0..N {
        for i in j..N {
            let mut s = 0.0;
            for k in i..N {
                s += y[(k, i)] * y[(k, j)];
            }
            out[(i, j)] = s;
            out[(j, i)] = s;
        }
    }
    out
}

/// In-place LU factorisation with partial pivoting and the relative singularity test of
/// [`crate::dense::lu_in_place`]. `false` when singular.
// Not one kernel with `dense::lu_in_place` (generic over nalgebra's `Dim`): the two round
// differently — this one multiplies by the pivot's reciprocal, the dense one divides by the pivot
// and skips zero multipliers — so sharing either loop would change the other path's results.
#[inline(always)]
pub fn lu<const N: usize>(a: &mut SMatrix<f64, N, N>, piv: &mut [usize; N]) -> bool {
    let floor = crate::pivot_floor(crate::max_abs(a.iter()), N);
    for k in 0..N {
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for i in (k + 1)..N {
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
        let rkk = 1.0 / a[(k, k)];
        for i in (k + 1)..N {
            let f = a[(i, k)] * rkk;
            a[(i, k)] = f;
            for j in (k + 1)..N {
                let v = a[(k, j)];
                a[(i, j)] -= f * v;
            }
        }
    }
    true
}

/// `A x = b` in place for every column of `b`, with `lu`, `piv` from [`lu`].
#[inline(always)]
pub fn lu_solve<const N: usize, const K: usize>(
    lu: &SMatrix<f64, N, N>,
    piv: &[usize; N],
    b: &mut SMatrix<f64, N, K>,
) {
    for k in 0..N {
        if piv[k] != k {
            b.swap_rows(k, piv[k]);
        }
    }
    let inv: [f64; N] = std::array::from_fn(|k| 1.0 / lu[(k, k)]);
    for c in 0..K {
        for k in 0..N {
            let xk = b[(k, c)];
            for i in k + 1..N {
                b[(i, c)] -= lu[(i, k)] * xk;
            }
        }
        for k in (0..N).rev() {
            let xk = b[(k, c)] * inv[k];
            b[(k, c)] = xk;
            for i in 0..k {
                b[(i, c)] -= lu[(i, k)] * xk;
            }
        }
    }
}

/// An LU factorisation (partial pivoting) of a fixed-size square matrix held by value, for a
/// matrix factorised once and solved against several times (the controllers' Ω, which need not be
/// symmetric: the paper's M0 is not). Generic over a `const D` (nalgebra's `LU` needs typenum
/// bounds that a generic const cannot name).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lu<const D: usize> {
    factors: SMatrix<f64, D, D>,
    piv: [usize; D],
}

impl<const D: usize> Lu<D> {
    /// Factorises `a`; `None` when it is singular under [`crate::negligible_pivot`] or not finite.
    #[inline(always)]
    pub fn new(a: &SMatrix<f64, D, D>) -> Option<Self> {
        let mut factors = *a;
        let mut piv = [0usize; D];
        lu(&mut factors, &mut piv).then_some(Self { factors, piv })
    }

    /// `A⁻¹ b`.
    #[inline(always)]
    pub fn solve(&self, b: &nalgebra::SVector<f64, D>) -> nalgebra::SVector<f64, D> {
        let mut x = *b;
        lu_solve(&self.factors, &self.piv, &mut x);
        x
    }

    /// `A⁻¹` (D solves).
    pub fn inverse(&self) -> SMatrix<f64, D, D> {
        let mut m = SMatrix::<f64, D, D>::identity();
        lu_solve(&self.factors, &self.piv, &mut m);
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, Matrix4, Matrix4x3};

    #[test]
    fn match_the_runtime_sized_routines() {
        let b = Matrix4::from_fn(|i, j| ((i * 4 + j) as f64 * 0.7).sin());
        let spd = b * b.transpose() + Matrix4::identity() * 0.5;
        let rhs = Matrix4x3::from_fn(|i, j| (i as f64 - 0.3 * j as f64).cos());
        let mut l = spd;
        assert!(cholesky(&mut l));
        let mut x = rhs;
        cholesky_solve(&l, &mut x);
        assert!((spd * x - rhs).amax() < 1e-12);
        let inv = cholesky_inverse(&l);
        assert!((spd * inv - Matrix4::identity()).amax() < 1e-12);
        assert_eq!(inv, inv.transpose());
        let mut ld = DMatrix::from_column_slice(4, 4, spd.as_slice());
        assert!(crate::dense::cholesky_in_place(&mut ld));
        assert!((ld - DMatrix::from_column_slice(4, 4, l.as_slice())).amax() < 1e-14);

        let a = b + Matrix4::identity() * 0.2;
        let mut f = a;
        let mut piv = [0; 4];
        assert!(lu(&mut f, &mut piv));
        let mut x = rhs;
        lu_solve(&f, &piv, &mut x);
        assert!((a * x - rhs).amax() < 1e-12);

        let mut singular = Matrix4::from_fn(|i, j| (i + j) as f64);
        assert!(!lu(&mut singular, &mut piv));
        let mut not_pd = -spd;
        assert!(!cholesky(&mut not_pd));
        let mut nan = spd;
        nan[(0, 0)] = f64::NAN;
        assert!(!cholesky(&mut nan.clone()));
        assert!(!lu(&mut nan, &mut piv));
    }

    #[test]
    fn lu_by_value_solves_non_symmetric_and_pivoting_systems() {
        use nalgebra::{Matrix3, Vector3};
        // The paper's (non-symmetric) M0 shape, a matrix that needs row swaps, and their product.
        let a = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0);
        let b = Matrix3::new(0.0, 2.0, 1.0, 1.0, 0.0, 3.0, 4.0, 1.0, 0.0);
        for m in [a, b, a * b + Matrix3::identity()] {
            let f = Lu::new(&m).unwrap();
            let x = Vector3::new(0.3, -1.2, 2.0);
            assert!((f.solve(&(m * x)) - x).amax() < 1e-12);
            assert!((f.inverse() * m - Matrix3::identity()).amax() < 1e-12);
        }
        assert!(Lu::new(&Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0)).is_none());
        assert!(Lu::new(&Matrix3::from_element(f64::NAN)).is_none());
    }
}
