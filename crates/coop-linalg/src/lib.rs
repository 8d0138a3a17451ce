//! Small dense linear algebra for coop's per-step hot paths, with one singularity policy.
//!
//! nalgebra's decompositions take their matrix by value (and drop it on failure) and its runtime
//! sized products hand sizes above 5 to matrixmultiply, which allocates packing buffers; neither fits
//! a preallocated per-step workspace. The routines here work in place on storage the caller owns and
//! allocate nothing:
//!
//! - [`dense`]: runtime-sized (`DMatrix`) products `c = α a b + β c` and `c = α aᵀ b + β c`,
//!   Cholesky and LU factorisations with their solves, and the smallest eigenvalue of a small
//!   symmetric matrix (cyclic Jacobi);
//! - [`fixed`]: the same factorisations for compile-time sizes (`SMatrix`), unrolled and free of
//!   bounds checks, and [`fixed::Lu`], an LU factorisation held by value (the controllers' Ω).
//!
//! coop-system (arm task models, object terms, the constrained plant), coop-sim (the reduced plant)
//! and coop-control (Ω⁻¹ in the observer) all factorise through this crate.
//!
//! # The singularity policy
//!
//! One test, [`negligible_pivot`], for every factorisation: a pivot of the elimination of an n×n
//! matrix A (LU's |u_kk|, Cholesky's l_kk² before its square root) is numerically zero when it is
//! NaN or at most `n · ε · s`, with `s` the largest |a_ij| (for Cholesky, the largest diagonal
//! entry, which bounds every entry of a positive definite matrix) and ε the machine epsilon. A
//! factorisation that meets such a pivot reports failure (`false`); a non-finite input always fails.
//!
//! # Fixed-size paths
//!
//! [`fixed`] exists because the sizes are small and known per call site (an arm's 2–7 joints, the
//! object's 3 or 6 coordinates): `cargo bench -p coop-system --features bench --bench update`
//! measures the update with both paths (the runtime-sized path is what a size outside the
//! dispatched set takes).

// Index loops over several arrays at once are the clearest form for these small dense kernels.
#![allow(clippy::needless_range_loop)]

pub mod dense;
pub mod fixed;
pub mod input;
pub mod space;

pub use input::{check_finite, check_len, check_vector, InputError};
pub use space::ObjectSpace;

/// The singularity policy shared by every factorisation in this crate: `true` when `pivot` (LU's
/// |u_kk| or Cholesky's l_kk²) of an `n`×`n` elimination is NaN or at most `n · ε · scale`, with
/// `scale` the largest magnitude of the matrix's entries (Cholesky: of its diagonal). A zero or
/// non-finite `scale` makes every pivot negligible.
#[inline(always)]
pub fn negligible_pivot(pivot: f64, scale: f64, n: usize) -> bool {
    below_floor(pivot, pivot_floor(scale, n))
}

/// The bound of [`negligible_pivot`], computed once per factorisation: `n · ε · scale`, or +∞ when
/// `scale` is not finite (then every pivot is negligible).
#[inline(always)]
pub(crate) fn pivot_floor(scale: f64, n: usize) -> f64 {
    if scale.is_finite() {
        scale * (n as f64) * f64::EPSILON
    } else {
        f64::INFINITY
    }
}

/// [`negligible_pivot`] against a bound from [`pivot_floor`]: NaN or at most `floor`.
#[inline(always)]
pub(crate) fn below_floor(pivot: f64, floor: f64) -> bool {
    pivot.is_nan() || pivot <= floor
}

/// The largest magnitude in `values` (0 for none); NaN when any value is NaN, so that
/// [`negligible_pivot`] refuses a matrix with a NaN anywhere, not only in a pivot position.
#[inline(always)]
pub(crate) fn max_abs<'a>(values: impl IntoIterator<Item = &'a f64>) -> f64 {
    // Branch-free: `f64::max` skips NaN, so a NaN is caught by the sum of the magnitudes instead
    // (a sum of non-negative terms is NaN only when a term is).
    let (max, sum) = values
        .into_iter()
        .fold((0.0f64, 0.0f64), |(m, s), v| (m.max(v.abs()), s + v.abs()));
    if sum.is_nan() {
        f64::NAN
    } else {
        max
    }
}

#[cfg(test)]
mod tests {
    use super::{max_abs, negligible_pivot};

    #[test]
    fn the_policy_is_relative_to_the_scale_and_size() {
        assert!(negligible_pivot(0.0, 1.0, 3));
        assert!(negligible_pivot(f64::NAN, 1.0, 3));
        assert!(negligible_pivot(1.0, f64::INFINITY, 3));
        assert!(negligible_pivot(0.0, 0.0, 3));
        assert!(negligible_pivot(3.0 * f64::EPSILON, 1.0, 3));
        assert!(!negligible_pivot(4.0 * f64::EPSILON, 1.0, 3));
        assert!(negligible_pivot(1e-10, 1e6, 6));
        assert!(!negligible_pivot(1e-8, 1e6, 6));
        assert!(max_abs(&[1.0, f64::NAN, 3.0]).is_nan());
        assert_eq!(max_abs(&[1.0, -4.0, 3.0]), 4.0);
    }
}
