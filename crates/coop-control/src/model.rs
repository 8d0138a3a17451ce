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

    /// Checks the entries are finite, inverts Ω and forms `Υ = −Ω⁻¹(Ψ v0 + Γ)` (eq. 17).
    pub fn prepare(&self) -> Result<PreparedModel<D>, ControlError> {
        check_finite("model.omega", self.omega.as_slice())?;
        check_finite("model.psi_v", self.psi_v.as_slice())?;
        check_finite("model.gamma", self.gamma.as_slice())?;
        let omega_inv = self
            .omega
            .try_inverse()
            .ok_or(ControlError::SingularInertia)?;
        if omega_inv.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::SingularInertia);
        }
        // Reject numerically singular Ω: ‖Ω‖‖Ω⁻¹‖ (Frobenius) beyond 1e12.
        if self.omega.norm() * omega_inv.norm() > 1e12 {
            return Err(ControlError::SingularInertia);
        }
        let upsilon = -(omega_inv * (self.psi_v + self.gamma));
        Ok(PreparedModel {
            omega: self.omega,
            omega_inv,
            psi_v: self.psi_v,
            gamma: self.gamma,
            upsilon,
        })
    }
}

/// A validated model with Ω⁻¹ and Υ computed once per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreparedModel<const D: usize> {
    /// Ω.
    pub omega: SMatrix<f64, D, D>,
    /// Ω⁻¹.
    pub omega_inv: SMatrix<f64, D, D>,
    /// Ψ v0.
    pub psi_v: SVector<f64, D>,
    /// Γ.
    pub gamma: SVector<f64, D>,
    /// `Υ = −Ω⁻¹(Ψ v0 + Γ)` (eq. 17, the known drift of v̇0).
    pub upsilon: SVector<f64, D>,
}

impl<const D: usize> PreparedModel<D> {
    /// The known part of v̇0 under the wrench u: `Ω⁻¹ u + Υ` (eq. 17 without Θ).
    #[inline]
    pub fn nominal_acceleration(&self, u: &SVector<f64, D>) -> SVector<f64, D> {
        self.omega_inv * u + self.upsilon
    }
}

/// Error if any entry of `xs` is NaN or infinite.
pub(crate) fn check_finite(what: &'static str, xs: &[f64]) -> Result<(), ControlError> {
    match xs.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(ControlError::NonFiniteInput { what, index }),
        None => Ok(()),
    }
}
