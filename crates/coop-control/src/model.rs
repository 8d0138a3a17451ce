//! The object-space view of the coupled arms + object dynamics that the controllers see.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::error::ControlError;

/// Coupled object-space model of PAPER_NOTES eq. (16): `Ω v̇0 + Ψ v0 + Γ = u − F_d`.
///
/// coop-sim copies coop-system's Ω, Ψ v0 and Γ into this view once per control sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CoupledModel<const D: usize> {
    /// Ω (d × d): `G_graspᵀ M G_grasp + M0`.
    pub omega: SMatrix<f64, D, D>,
    /// The product Ψ v0 (d): `G_graspᵀ (M Ġ_grasp + C G_grasp) v0 + C0 v0`.
    pub psi_v: SVector<f64, D>,
    /// Γ (d): `G_graspᵀ g + g0`.
    pub gamma: SVector<f64, D>,
}

impl<const D: usize> CoupledModel<D> {
    /// A model with the given Ω and zero Ψ v0, Γ.
    pub fn from_omega(omega: SMatrix<f64, D, D>) -> Self {
        Self {
            omega,
            psi_v: SVector::zeros(),
            gamma: SVector::zeros(),
        }
    }

    /// What the controllers check before a step: all entries finite and every diagonal entry of Ω
    /// positive. (They never invert Ω; only [`CoupledModel::prepare`] does, for the stand-alone
    /// observer.)
    #[inline]
    pub fn check(&self) -> Result<(), ControlError> {
        check_finite("model.omega", self.omega.as_slice())?;
        check_finite("model.psi_v", self.psi_v.as_slice())?;
        check_finite("model.gamma", self.gamma.as_slice())?;
        for i in 0..D {
            let value = self.omega[(i, i)];
            if value <= 0.0 {
                return Err(ControlError::NonPositiveInertia { index: i, value });
            }
        }
        Ok(())
    }

    /// Checks the entries are finite, factorises Ω (LU with partial pivoting, on the stack) and forms
    /// `Υ = −Ω⁻¹(Ψ v0 + Γ)` (eq. 17). Ω need not be symmetric (the paper's M0 is not).
    #[inline]
    pub fn prepare(&self) -> Result<PreparedModel<D>, ControlError> {
        check_finite("model.omega", self.omega.as_slice())?;
        check_finite("model.psi_v", self.psi_v.as_slice())?;
        check_finite("model.gamma", self.gamma.as_slice())?;
        let lu = SmallLu::new(&self.omega).ok_or(ControlError::SingularInertia)?;
        let upsilon = -lu.solve(&(self.psi_v + self.gamma));
        if upsilon.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::SingularInertia);
        }
        Ok(PreparedModel {
            omega: self.omega,
            lu,
            psi_v: self.psi_v,
            gamma: self.gamma,
            upsilon,
        })
    }
}

/// A validated model with the LU factors of Ω and Υ computed once per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreparedModel<const D: usize> {
    /// Ω.
    pub omega: SMatrix<f64, D, D>,
    /// LU factors of Ω.
    lu: SmallLu<D>,
    /// Ψ v0.
    pub psi_v: SVector<f64, D>,
    /// Γ.
    pub gamma: SVector<f64, D>,
    /// `Υ = −Ω⁻¹(Ψ v0 + Γ)` (eq. 17, the known drift of v̇0).
    pub upsilon: SVector<f64, D>,
}

impl<const D: usize> PreparedModel<D> {
    /// `Ω⁻¹ b`.
    #[inline]
    pub fn solve(&self, b: &SVector<f64, D>) -> SVector<f64, D> {
        self.lu.solve(b)
    }

    /// Ω⁻¹ as a matrix (d solves).
    pub fn omega_inverse(&self) -> SMatrix<f64, D, D> {
        let mut m = SMatrix::<f64, D, D>::identity();
        for j in 0..D {
            let c = self.lu.solve(&m.column(j).into_owned());
            m.set_column(j, &c);
        }
        m
    }

    /// The known part of v̇0 under the wrench u: `Ω⁻¹ u + Υ` (eq. 17 without Θ).
    #[inline]
    pub fn nominal_acceleration(&self, u: &SVector<f64, D>) -> SVector<f64, D> {
        self.solve(u) + self.upsilon
    }
}

/// Error if any entry of `xs` is NaN or infinite.
#[inline]
pub(crate) fn check_finite(what: &'static str, xs: &[f64]) -> Result<(), ControlError> {
    // Fast path: if the sum is finite every element is. A non-finite sum (NaN/±∞, or overflow of
    // huge finite values) falls through to the exact elementwise search.
    if xs.iter().sum::<f64>().is_finite() {
        return Ok(());
    }
    match xs.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(ControlError::NonFiniteInput { what, index }),
        None => Ok(()),
    }
}

/// LU factorisation with partial pivoting of a fixed-size square matrix, on the stack, row-major
/// arrays so that the loops over `0..D` compile without bounds checks (nalgebra's `LU` needs typenum
/// bounds that a generic `const D` cannot name).
#[derive(Debug, Clone, Copy, PartialEq)]
struct SmallLu<const D: usize> {
    /// Row-major L (unit diagonal, below) and U (on and above the diagonal).
    lu: [[f64; D]; D],
    perm: [usize; D],
    /// 1 / U_kk (multiplications instead of divisions in `solve`).
    inv_diag: [f64; D],
}

impl<const D: usize> SmallLu<D> {
    /// Factorises `a`; `None` if a pivot is zero or the smallest |U_kk| is below 1e-12 of the largest
    /// (numerically singular). `a` must be finite.
    #[inline(always)]
    fn new(a: &SMatrix<f64, D, D>) -> Option<Self> {
        // Columns of aᵀ are the rows of a: a row-major copy.
        let mut lu: [[f64; D]; D] = a.transpose().data.0;
        let mut perm = [0usize; D];
        let mut inv_diag = [0.0f64; D];
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        #[allow(clippy::needless_range_loop)]
        for k in 0..D {
            let mut p = k;
            let mut best = lu[k][k].abs();
            for i in k + 1..D {
                let v = lu[i][k].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if best == 0.0 {
                return None;
            }
            lo = if best < lo { best } else { lo };
            hi = if best > hi { best } else { hi };
            perm[k] = p;
            if p != k {
                lu.swap(p, k);
            }
            let inv = 1.0 / lu[k][k];
            inv_diag[k] = inv;
            for i in k + 1..D {
                let l = lu[i][k] * inv;
                lu[i][k] = l;
                for j in k + 1..D {
                    lu[i][j] -= l * lu[k][j];
                }
            }
        }
        if lo <= 1e-12 * hi {
            return None;
        }
        Some(Self { lu, perm, inv_diag })
    }

    /// Solves `A x = b`.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    fn solve(&self, b: &SVector<f64, D>) -> SVector<f64, D> {
        let mut x = [0.0f64; D];
        x.copy_from_slice(b.as_slice());
        for k in 0..D {
            x.swap(k, self.perm[k]);
        }
        for i in 1..D {
            let mut s = x[i];
            for j in 0..i {
                s -= self.lu[i][j] * x[j];
            }
            x[i] = s;
        }
        for i in (0..D).rev() {
            let mut s = x[i];
            for j in i + 1..D {
                s -= self.lu[i][j] * x[j];
            }
            x[i] = s * self.inv_diag[i];
        }
        SVector::from(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn small_lu_solves_non_symmetric_and_pivoting_systems() {
        // The paper's (non-symmetric) M0 plus a row swap case.
        let a = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0);
        let b = Matrix3::new(0.0, 2.0, 1.0, 1.0, 0.0, 3.0, 4.0, 1.0, 0.0);
        for m in [a, b, a * b + Matrix3::identity()] {
            let lu = SmallLu::new(&m).unwrap();
            let x = nalgebra::Vector3::new(0.3, -1.2, 2.0);
            assert!((lu.solve(&(m * x)) - x).amax() < 1e-12);
        }
        assert!(SmallLu::new(&Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0)).is_none());
        let m = CoupledModel::from_omega(b);
        let pm = m.prepare().unwrap();
        assert!((pm.omega_inverse() * b - Matrix3::identity()).amax() < 1e-12);
    }
}
