//! Task-space dynamics of one arm at its grasp (eqs. 9–10 corrected; dynamically consistent
//! operational-space form for redundant arms).

use coop_dynamics::Workspace;
use nalgebra::{DMatrix, DVector};

use crate::error::SystemError;
use crate::linalg;

/// Task-space model of one arm, `M_i ẍ_i + C_i ẋ_i + g_i = f_ee_i + F_i` (eq. 9), filled by
/// [`crate::CooperativeSystem::update`].
///
/// * Square arm (t_i = n_i), eq. 10 as corrected in PAPER_NOTES: `M_i = J⁻ᵀ M_r J⁻¹`,
///   `C_i = J⁻ᵀ (C_r − M_r J⁻¹ J̇) J⁻¹`, `g_i = J⁻ᵀ g_r`; joint torque `J_iᵀ f_ee_i` gives the model
///   exactly.
/// * Redundant arm (n_i > t_i), not in the paper: operational-space inertia `Λ = (J M_r⁻¹ Jᵀ)⁻¹`,
///   dynamically consistent inverse `J̄ = M_r⁻¹ Jᵀ Λ`, `μ = J̄ᵀ C_r q̇ − Λ J̇ q̇`, `p = J̄ᵀ g_r`; the model is
///   exact for any joint torque `Jᵀ f_ee + (I − Jᵀ J̄ᵀ) τ_posture`.
#[derive(Debug, Clone)]
pub struct ArmTaskModel {
    /// Task dimension t_i.
    pub task_dim: usize,
    /// Joint count n_i.
    pub dof: usize,
    /// True when n_i > t_i (operational-space form).
    pub redundant: bool,
    /// Task Jacobian J_i (t×n): the grasp's rows of the world-aligned tip Jacobian.
    pub jacobian: DMatrix<f64>,
    /// Its time derivative J̇_i (t×n).
    pub jacobian_dot: DMatrix<f64>,
    /// J̇_i q̇_i (t).
    pub jdot_qdot: DVector<f64>,
    /// Task-space inertia M_i (t×t) (Λ for redundant arms), symmetric positive definite.
    pub mass: DMatrix<f64>,
    /// Task-space Coriolis matrix C_i (t×t), formed only with `SystemOptions::psi_matrix`. Square arms: eq. 10, with Ṁ_i − 2C_i skew-symmetric.
    /// Redundant arms: `J̄ᵀ C_r J̄ − Λ J̇ J̄`, which gives μ only when the null-space velocity is zero.
    pub coriolis: DMatrix<f64>,
    /// Velocity-product force C_i ẋ_i (t), exact from the actual q̇ (μ for redundant arms).
    pub bias: DVector<f64>,
    /// Gravity force g_i (t) (p for redundant arms).
    pub gravity: DVector<f64>,
    /// J⁻¹ (square) or J̄ (redundant), n×t.
    pub jacobian_inverse: DMatrix<f64>,
    /// Smallest singular value of the task Jacobian, or a lower bound on it that clears the
    /// singularity bound (see `sigma_min_exact`).
    pub sigma_min: f64,
    /// True when `sigma_min` is exact (computed because the cheap lower bound did not clear the
    /// singularity bound); false when it is the lower bound `1 / ‖(J Jᵀ)⁻¹ᐟ²‖_F`.
    pub sigma_min_exact: bool,
    // scratch
    pub(crate) lu: DMatrix<f64>,
    pub(crate) piv: Vec<usize>,
    nn: DMatrix<f64>,
    nn2: DMatrix<f64>,
    nt: DMatrix<f64>,
    tt: DMatrix<f64>,
    tt2: DMatrix<f64>,
    vt: DVector<f64>,
    vn: DVector<f64>,
    vn2: DVector<f64>,
    cqd: DVector<f64>,
}

impl ArmTaskModel {
    /// Allocates a model for an arm with `dof` joints and a `task_dim`-dimensional task space.
    pub fn new(dof: usize, task_dim: usize) -> ArmTaskModel {
        let (n, t) = (dof, task_dim);
        ArmTaskModel {
            task_dim: t,
            dof: n,
            redundant: n > t,
            jacobian: DMatrix::zeros(t, n),
            jacobian_dot: DMatrix::zeros(t, n),
            jdot_qdot: DVector::zeros(t),
            mass: DMatrix::zeros(t, t),
            coriolis: DMatrix::zeros(t, t),
            bias: DVector::zeros(t),
            gravity: DVector::zeros(t),
            jacobian_inverse: DMatrix::zeros(n, t),
            sigma_min: 0.0,
            sigma_min_exact: false,
            lu: DMatrix::zeros(n, n),
            piv: vec![0; n],
            nn: DMatrix::zeros(n, n),
            nn2: DMatrix::zeros(n, n),
            nt: DMatrix::zeros(n, t),
            tt: DMatrix::zeros(t, t),
            tt2: DMatrix::zeros(t, t),
            vt: DVector::zeros(t),
            vn: DVector::zeros(n),
            vn2: DVector::zeros(n),
            cqd: DVector::zeros(n),
        }
    }

    /// Copies the task rows of the workspace's Jacobian, J̇ and J̇q̇ and checks the smallest singular
    /// value against `bound`. Needs `jacobian_dot` to have run on `ws`.
    pub(crate) fn load_jacobian(
        &mut self,
        ws: &Workspace,
        rows: &[usize],
        arm: usize,
        bound: f64,
    ) -> Result<(), SystemError> {
        for (r, &src) in rows.iter().enumerate() {
            for c in 0..self.dof {
                self.jacobian[(r, c)] = ws.jacobian[(src, c)];
                self.jacobian_dot[(r, c)] = ws.jacobian_dot[(src, c)];
            }
            self.jdot_qdot[r] = ws.jdot_qdot[src];
        }
        self.check_singularity(arm, bound)
    }

    /// Singularity test on A = J Jᵀ (t×t): a Cholesky factor L gives the certificate
    /// `σ_min² = λ_min(A) ≥ 1 / trace(A⁻¹) = 1 / ‖L⁻¹‖_F²` (at most a factor t pessimistic). When the
    /// certificate clears the bound, `sigma_min` holds that lower bound; otherwise σ_min is computed
    /// exactly (Jacobi eigenvalues of A) and compared with the bound.
    pub(crate) fn check_singularity(&mut self, arm: usize, bound: f64) -> Result<(), SystemError> {
        let t = self.task_dim;
        for i in 0..t {
            for j in 0..=i {
                let mut s = 0.0;
                for k in 0..self.dof {
                    s += self.jacobian[(i, k)] * self.jacobian[(j, k)];
                }
                self.tt[(i, j)] = s;
                self.tt[(j, i)] = s;
            }
        }
        self.tt2.copy_from(&self.tt);
        if linalg::cholesky_in_place(&mut self.tt2) {
            // ‖L⁻¹‖_F² by forward substitution, column by column of the identity.
            let mut trace_inv = 0.0;
            for c in 0..t {
                for i in 0..t {
                    let mut s = if i == c { 1.0 } else { 0.0 };
                    for k in c..i {
                        s -= self.tt2[(i, k)] * self.vt[k];
                    }
                    let x = if i < c { 0.0 } else { s / self.tt2[(i, i)] };
                    self.vt[i] = x;
                    trace_inv += x * x;
                }
            }
            let lower = 1.0 / trace_inv.sqrt();
            if lower.is_finite() && lower >= bound {
                self.sigma_min = lower;
                self.sigma_min_exact = false;
                return Ok(());
            }
        }
        let lmin = linalg::symmetric_min_eigenvalue(&mut self.tt);
        let sigma = if lmin.is_nan() {
            f64::NAN
        } else {
            lmin.max(0.0).sqrt()
        };
        self.sigma_min = sigma;
        self.sigma_min_exact = true;
        if sigma.is_nan() || sigma < bound {
            return Err(SystemError::SingularArm {
                arm,
                sigma_min: sigma,
                bound,
            });
        }
        Ok(())
    }

    /// The null-space torque projector `I − Jᵀ J̄ᵀ` (n×n; zero for square arms). Allocates: the hot
    /// path applies it to a vector without forming it ([`crate::CooperativeSystem::distribute`]).
    pub fn null_projector(&self) -> DMatrix<f64> {
        let n = self.dof;
        if !self.redundant {
            return DMatrix::zeros(n, n);
        }
        DMatrix::identity(n, n) - self.jacobian.transpose() * self.jacobian_inverse.transpose()
    }

    /// `out += (I − Jᵀ J̄ᵀ) tau0` without forming the projector (`tmp`: t entries of scratch).
    pub(crate) fn add_null_space_torque<S: nalgebra::StorageMut<f64, nalgebra::Dyn>>(
        &self,
        tau0: &DVector<f64>,
        tmp: &mut DVector<f64>,
        out: &mut nalgebra::Matrix<f64, nalgebra::Dyn, nalgebra::U1, S>,
    ) {
        if !self.redundant {
            return;
        }
        tmp.gemv_tr(1.0, &self.jacobian_inverse, tau0, 0.0); // J̄ᵀ τ0
        *out += tau0;
        out.gemv_tr(-1.0, &self.jacobian, &*tmp, 1.0); // − Jᵀ (J̄ᵀ τ0)
    }

    /// The exact smallest singular value of the task Jacobian (SVD; allocates — not for the hot path).
    pub fn exact_sigma_min(&self) -> f64 {
        self.jacobian.singular_values().min()
    }

    /// Computes M_i, C_i ẋ_i, g_i and (with `coriolis_matrix`) C_i from the joint-space terms in `ws`
    /// (M_r, C_r, g_r, as `coop_dynamics::arm_terms` leaves them) and the Jacobian loaded by
    /// [`Self::load_jacobian`]. Without `coriolis_matrix`, C_i is not formed.
    pub(crate) fn compute(
        &mut self,
        ws: &Workspace,
        qd: &[f64],
        coriolis_matrix: bool,
    ) -> Result<(), SystemError> {
        let n = self.dof;
        let qd = nalgebra::DVectorView::from_slice(qd, n);
        self.cqd.gemv(1.0, &ws.coriolis, &qd, 0.0);
        if !self.redundant {
            // J⁻¹ by LU.
            self.lu.copy_from(&self.jacobian);
            if !linalg::lu_in_place(&mut self.lu, &mut self.piv) {
                return Err(SystemError::SingularMatrix {
                    what: "task Jacobian",
                });
            }
            self.jacobian_inverse.fill_with_identity();
            linalg::lu_solve_columns(&self.lu, &self.piv, &mut self.jacobian_inverse);
            let jinv = &self.jacobian_inverse;
            // M_i = J⁻ᵀ M_r J⁻¹
            linalg::mm(&mut self.nn, 1.0, &ws.mass_matrix, jinv, 0.0);
            linalg::mtm(&mut self.mass, 1.0, jinv, &self.nn, 0.0);
            // C_i = J⁻ᵀ (C_r − M_r J⁻¹ J̇) J⁻¹
            if coriolis_matrix {
                linalg::mm(&mut self.nn2, 1.0, jinv, &self.jacobian_dot, 0.0); // J⁻¹ J̇
                self.nn.copy_from(&ws.coriolis);
                linalg::mm(&mut self.nn, -1.0, &ws.mass_matrix, &self.nn2, 1.0); // C_r − M_r J⁻¹ J̇
                linalg::mm(&mut self.nn2, 1.0, &self.nn, jinv, 0.0);
                linalg::mtm(&mut self.coriolis, 1.0, jinv, &self.nn2, 0.0);
            }
            // C_i ẋ = J⁻ᵀ (C_r q̇ − M_r J⁻¹ J̇ q̇)
            self.vn.gemv(1.0, jinv, &self.jdot_qdot, 0.0);
            self.vn2.copy_from(&self.cqd);
            self.vn2.gemv(-1.0, &ws.mass_matrix, &self.vn, 1.0);
            self.bias.gemv_tr(1.0, jinv, &self.vn2, 0.0);
            // g_i = J⁻ᵀ g_r
            self.gravity.gemv_tr(1.0, jinv, &ws.gravity_torque, 0.0);
        } else {
            // M_r = L Lᵀ; X = M_r⁻¹ Jᵀ.
            self.lu.copy_from(&ws.mass_matrix);
            if !linalg::cholesky_in_place(&mut self.lu) {
                return Err(SystemError::SingularMatrix {
                    what: "joint-space mass matrix",
                });
            }
            self.nt.tr_copy_from(&self.jacobian);
            linalg::cholesky_solve_columns(&self.lu, &mut self.nt);
            // Λ = (J X)⁻¹
            linalg::mm(&mut self.tt, 1.0, &self.jacobian, &self.nt, 0.0);
            if !linalg::cholesky_in_place(&mut self.tt) {
                return Err(SystemError::SingularMatrix {
                    what: "J M⁻¹ Jᵀ"
                });
            }
            self.mass.fill_with_identity();
            linalg::cholesky_solve_columns(&self.tt, &mut self.mass);
            // J̄ = X Λ
            linalg::mm(&mut self.jacobian_inverse, 1.0, &self.nt, &self.mass, 0.0);
            let jbar = &self.jacobian_inverse;
            // μ = J̄ᵀ C_r q̇ − Λ J̇ q̇
            self.bias.gemv_tr(1.0, jbar, &self.cqd, 0.0);
            self.bias.gemv(-1.0, &self.mass, &self.jdot_qdot, 1.0);
            // p = J̄ᵀ g_r
            self.gravity.gemv_tr(1.0, jbar, &ws.gravity_torque, 0.0);
            // C_i = J̄ᵀ C_r J̄ − Λ J̇ J̄
            if coriolis_matrix {
                linalg::mm(&mut self.nt, 1.0, &ws.coriolis, jbar, 0.0);
                linalg::mtm(&mut self.coriolis, 1.0, jbar, &self.nt, 0.0);
                linalg::mm(&mut self.tt, 1.0, &self.jacobian_dot, jbar, 0.0);
                linalg::mm(&mut self.coriolis, -1.0, &self.mass, &self.tt, 1.0);
            }
        }
        Ok(())
    }
}
