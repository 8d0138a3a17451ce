//! The object-space view of the coupled arms + object dynamics that the controllers see.

use coop_linalg::fixed::Lu;
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::error::ControlError;

/// Coupled object-space model of docs/paper.md eq. (16): `Ω v̇0 + Ψ v0 + Γ = u − F_d`.
///
/// coop-sim copies coop-system's Ω, Ψ v0 and Γ into this view once per control sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CoupledModel<const D: usize> {
    /// Ω (d × d): `G_graspᵀ M G_grasp + M0`.
    pub omega: SMatrix<f64, D, D>,
    /// The product Ψ v0 (d): `G_graspᵀ (M Ġ_grasp + C G_grasp) v0 + C0 v0`.
    pub psi_v0: SVector<f64, D>,
    /// Γ (d): `G_graspᵀ g + g0`.
    pub gamma: SVector<f64, D>,
}

impl<const D: usize> CoupledModel<D> {
    /// A model with the given Ω and zero Ψ v0, Γ.
    pub fn from_omega(omega: SMatrix<f64, D, D>) -> Self {
        Self {
            omega,
            psi_v0: SVector::zeros(),
            gamma: SVector::zeros(),
        }
    }

    /// What the controllers check before a step: all entries finite and every diagonal entry of Ω
    /// positive. (They never invert Ω; only [`CoupledModel::prepare`] does, for the stand-alone
    /// observer.)
    #[inline]
    pub fn check(&self) -> Result<(), ControlError> {
        check_finite("model.omega", self.omega.as_slice())?;
        check_finite("model.psi_v0", self.psi_v0.as_slice())?;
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
        check_finite("model.psi_v0", self.psi_v0.as_slice())?;
        check_finite("model.gamma", self.gamma.as_slice())?;
        let lu = Lu::new(&self.omega).ok_or(ControlError::SingularInertia)?;
        let upsilon = -lu.solve(&(self.psi_v0 + self.gamma));
        if upsilon.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::SingularInertia);
        }
        Ok(PreparedModel {
            omega: self.omega,
            lu,
            psi_v0: self.psi_v0,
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
    lu: Lu<D>,
    /// Ψ v0.
    pub psi_v0: SVector<f64, D>,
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
        self.lu.inverse()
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
    Ok(coop_linalg::check_finite(what, xs)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn prepare_inverts_a_non_symmetric_omega_and_refuses_a_singular_one() {
        let b = Matrix3::new(0.0, 2.0, 1.0, 1.0, 0.0, 3.0, 4.0, 1.0, 0.0);
        let pm = CoupledModel::from_omega(b).prepare().unwrap();
        assert!((pm.omega_inverse() * b - Matrix3::identity()).amax() < 1e-12);
        let singular = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0);
        assert!(matches!(
            CoupledModel::from_omega(singular).prepare(),
            Err(ControlError::SingularInertia)
        ));
    }
}
