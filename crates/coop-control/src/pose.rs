//! Object configuration spaces and the tracking error in them.
//!
//! * Planar (d = 3): `x0 = [x, y, θ]` is a `Vector3`; `e = x0 − x0d` with the θ component wrapped to
//!   (−π, π]; `ė = v0 − ẋ0d`, `ë = v̇0 − ẍ0d`.
//! * Spatial (d = 6): `x0` is an `Isometry3` (world_T_object), `v0 = [ṗ; ω]` in world axes. The error
//!   lives in the tangent space: `e = [p − p_d; φ]` with `φ = Log(R R_dᵀ)` (world-frame rotation vector,
//!   |φ| ≤ π). Its exact time derivative is `φ̇ = J_l⁻¹(φ)(ω − R_e ω_d)` with `R_e = R R_dᵀ`, and
//!   `ë = H v̇0 + h` with `H = diag(I, J_l⁻¹(φ))`.
//!
//! The controllers work on the error system `ë = H(Ω⁻¹u + Υ + Θ) + h`, i.e. with the error-space model
//! `Ω_e = Ω H⁻¹`, `Υ_e = H Υ + h`; for the planar case `H = I`, `h = −ẍ0d`, which is exactly the paper.

use nalgebra::{Isometry3, Matrix3, SMatrix, SVector, Vector3, Vector6};

use crate::error::ControlError;
use crate::math::{log_quat, wrap_angle, So3Jacobians};
use crate::model::check_finite;

/// The measured object state: pose `x0` and velocity `v0` (paper's χ1, χ2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectState<P, const D: usize> {
    /// Pose x0.
    pub pose: P,
    /// Velocity v0 (planar `[ẋ, ẏ, θ̇]`, spatial `[ṗ; ω]` world axes).
    pub velocity: SVector<f64, D>,
}

/// One sample of the reference: `x0d`, `ẋ0d`, `ẍ0d` (spatial: pose, `[ṗ_d; ω_d]`, `[p̈_d; ω̇_d]`, world axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceSample<P, const D: usize> {
    /// Desired pose x0d.
    pub pose: P,
    /// Desired velocity ẋ0d.
    pub velocity: SVector<f64, D>,
    /// Desired acceleration ẍ0d.
    pub acceleration: SVector<f64, D>,
}

/// The tracking error and its kinematics: `e`, `ė` (exact derivative of `e`) and the affine map
/// `ë = H v̇0 + h`. H is the identity except, for spatial objects, the 3×3 block `J_l⁻¹(φ)` on the
/// rotation rows and columns ([`TangentBlock`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorKinematics<const D: usize> {
    /// Tracking error e (eq. 30, 42: `e = z1 = x0 − x0d` in the tangent space).
    pub e: SVector<f64, D>,
    /// Its time derivative ė.
    pub e_dot: SVector<f64, D>,
    /// h in `ë = H v̇0 + h`.
    pub h_vec: SVector<f64, D>,
    /// The non-identity block of H (`None`: H = I, the planar case).
    pub block: Option<TangentBlock>,
}

/// The 3×3 block of H = diag(I, J_l⁻¹(φ)) at rows/columns `offset..offset + 3`, and of H⁻¹.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentBlock {
    /// First row/column of the block.
    pub offset: usize,
    /// The block of H: J_l⁻¹(φ).
    pub h: Matrix3<f64>,
    /// The block of H⁻¹: J_l(φ).
    pub h_inv: Matrix3<f64>,
}

impl<const D: usize> ErrorKinematics<D> {
    /// The block if it fits in D (an out-of-range block is rejected by [`ErrorKinematics::check`]).
    #[inline]
    fn valid_block(&self) -> Option<&TangentBlock> {
        self.block.as_ref().filter(|b| b.offset + 3 <= D)
    }

    /// Errors if the tangent block does not fit in D or any entry is NaN/∞.
    pub fn check(&self) -> Result<(), ControlError> {
        if let Some(b) = &self.block {
            if b.offset + 3 > D {
                return Err(ControlError::InvalidTangentBlock {
                    offset: b.offset,
                    dim: D,
                });
            }
            check_finite("error_kinematics.block", b.h.as_slice())?;
            check_finite("error_kinematics.block", b.h_inv.as_slice())?;
        }
        check_finite("error_kinematics.e", self.e.as_slice())?;
        check_finite("error_kinematics.e_dot", self.e_dot.as_slice())?;
        check_finite("error_kinematics.h_vec", self.h_vec.as_slice())
    }

    /// H as a dense matrix.
    pub fn h_matrix(&self) -> SMatrix<f64, D, D> {
        let mut m = SMatrix::<f64, D, D>::identity();
        if let Some(b) = self.valid_block() {
            m.fixed_view_mut::<3, 3>(b.offset, b.offset).copy_from(&b.h);
        }
        m
    }

    /// H⁻¹ as a dense matrix.
    pub fn h_inv_matrix(&self) -> SMatrix<f64, D, D> {
        let mut m = SMatrix::<f64, D, D>::identity();
        if let Some(b) = self.valid_block() {
            m.fixed_view_mut::<3, 3>(b.offset, b.offset)
                .copy_from(&b.h_inv);
        }
        m
    }

    /// `H x` using the block structure.
    #[inline]
    pub fn apply_h(&self, x: &SVector<f64, D>) -> SVector<f64, D> {
        let mut y = *x;
        if let Some(b) = self.valid_block() {
            let r = b.h * x.fixed_rows::<3>(b.offset);
            y.fixed_rows_mut::<3>(b.offset).copy_from(&r);
        }
        y
    }

    /// `H⁻¹ x` using the block structure.
    #[inline]
    pub fn apply_h_inv(&self, x: &SVector<f64, D>) -> SVector<f64, D> {
        let mut y = *x;
        if let Some(b) = self.valid_block() {
            let r = b.h_inv * x.fixed_rows::<3>(b.offset);
            y.fixed_rows_mut::<3>(b.offset).copy_from(&r);
        }
        y
    }

    /// `M H⁻¹` using the block structure (only the block's 3 columns change).
    #[inline]
    pub fn mul_h_inv(&self, m: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
        let mut y = *m;
        if let Some(b) = self.valid_block() {
            let cols = m.fixed_columns::<3>(b.offset) * b.h_inv;
            y.fixed_columns_mut::<3>(b.offset).copy_from(&cols);
        }
        y
    }
}

/// An object configuration space: computes the tracking error kinematics from the state and reference.
pub trait PoseSpace<const D: usize>: Clone + std::fmt::Debug {
    /// `e`, `ė` and the map `ë = H v̇0 + h` at (x0, v0) for the reference sample.
    fn error_kinematics(
        &self,
        v0: &SVector<f64, D>,
        reference: &ReferenceSample<Self, D>,
    ) -> ErrorKinematics<D>;

    /// Error naming `what` if the pose holds NaN or an infinity.
    fn check_finite(&self, what: &'static str) -> Result<(), ControlError>;
}

/// Planar pose `[x, y, θ]` (d = 3). θ error is wrapped to (−π, π].
impl PoseSpace<3> for Vector3<f64> {
    fn error_kinematics(
        &self,
        v0: &SVector<f64, 3>,
        reference: &ReferenceSample<Self, 3>,
    ) -> ErrorKinematics<3> {
        let mut e = self - reference.pose;
        e.z = wrap_angle(e.z);
        ErrorKinematics {
            e,
            e_dot: v0 - reference.velocity,
            h_vec: -reference.acceleration,
            block: None,
        }
    }

    fn check_finite(&self, what: &'static str) -> Result<(), ControlError> {
        check_finite(what, self.as_slice())
    }
}

/// Spatial pose (d = 6), error in the tangent space (module docs).
impl PoseSpace<6> for Isometry3<f64> {
    fn error_kinematics(
        &self,
        v0: &SVector<f64, 6>,
        reference: &ReferenceSample<Self, 6>,
    ) -> ErrorKinematics<6> {
        let ep = self.translation.vector - reference.pose.translation.vector;
        let re = self.rotation * reference.pose.rotation.inverse();
        let phi = log_quat(&re);
        let w = Vector3::new(v0[3], v0[4], v0[5]);
        let wd = Vector3::new(
            reference.velocity[3],
            reference.velocity[4],
            reference.velocity[5],
        );
        let wd_dot = Vector3::new(
            reference.acceleration[3],
            reference.acceleration[4],
            reference.acceleration[5],
        );
        let re_m = re.to_rotation_matrix();
        let wd_w = re_m * wd; // reference angular velocity seen through R_e
        let we = w - wd_w;
        let jac = So3Jacobians::new(&phi);
        let phi_dot = jac.jl_inv * we;
        // ω̇_e = ω̇ − ω_e × (R_e ω_d) − R_e ω̇_d ; φ̈ = J_l⁻¹ ω̇_e + (d/dt J_l⁻¹) ω_e
        let h_rot = jac.jl_inv_dot_times(&phi, &phi_dot, &we)
            - jac.jl_inv * (we.cross(&wd_w) + re_m * wd_dot);
        let mut e = Vector6::zeros();
        let mut e_dot = Vector6::zeros();
        let mut h_vec = Vector6::zeros();
        for i in 0..3 {
            e[i] = ep[i];
            e[i + 3] = phi[i];
            e_dot[i] = v0[i] - reference.velocity[i];
            e_dot[i + 3] = phi_dot[i];
            h_vec[i] = -reference.acceleration[i];
            h_vec[i + 3] = h_rot[i];
        }
        ErrorKinematics {
            e,
            e_dot,
            h_vec,
            block: Some(TangentBlock {
                offset: 3,
                h: jac.jl_inv,
                h_inv: jac.jl,
            }),
        }
    }

    fn check_finite(&self, what: &'static str) -> Result<(), ControlError> {
        check_finite(what, self.translation.vector.as_slice())?;
        check_finite(what, self.rotation.as_ref().coords.as_slice())
    }
}

/// Checks state and reference for NaN/∞ (used by every controller before it touches its state).
pub(crate) fn check_inputs<P: PoseSpace<D>, const D: usize>(
    state: &ObjectState<P, D>,
    reference: &ReferenceSample<P, D>,
) -> Result<(), ControlError> {
    state.pose.check_finite("state.pose")?;
    check_finite("state.velocity", state.velocity.as_slice())?;
    reference.pose.check_finite("reference.pose")?;
    check_finite("reference.velocity", reference.velocity.as_slice())?;
    check_finite("reference.acceleration", reference.acceleration.as_slice())
}

/// The coupled model seen in error coordinates: `ë = Ω_e⁻¹ u + Υ_e + H Θ` with `Ω_e = Ω H⁻¹`,
/// `Υ_e = H Υ + h`. Planar: `Ω_e = Ω`, `Υ_e = Υ − ẍ0d`.
///
/// The wrench that gives a desired nominal `ë` is `u = Ω_e(ë − Υ_e) = Ω_e(ë − h) + Ψ v0 + Γ`
/// (since `Ω_e Υ_e = −(Ψ v0 + Γ) + Ω_e h`), so no controller needs Ω⁻¹.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorSpaceModel<const D: usize> {
    /// Ω_e = Ω H⁻¹.
    pub omega_e: SMatrix<f64, D, D>,
    /// h of `ë = H v̇0 + h`.
    pub h: SVector<f64, D>,
    /// Ψ v0 + Γ.
    pub bias: SVector<f64, D>,
}

impl<const D: usize> ErrorSpaceModel<D> {
    /// Transforms the model by the error kinematics.
    #[inline]
    pub fn new(model: &crate::model::CoupledModel<D>, ek: &ErrorKinematics<D>) -> Self {
        Self {
            omega_e: ek.mul_h_inv(&model.omega),
            h: ek.h_vec,
            bias: model.psi_v0 + model.gamma,
        }
    }

    /// The wrench `u = Ω_e(ë − Υ_e) = Ω_e(ë − h) + Ψ v0 + Γ` that produces the nominal error
    /// acceleration `ë` (eq. 49 and B3 in error coordinates).
    #[inline]
    pub fn wrench_for(&self, e_ddot: &SVector<f64, D>) -> SVector<f64, D> {
        self.omega_e * (e_ddot - self.h) + self.bias
    }
}
