//! Task-space dynamics of one arm at its grasp (eqs. 9–10 corrected; dynamically consistent
//! operational-space form for redundant arms).

use coop_dynamics::Workspace;
use nalgebra::{DMatrix, DVector, SMatrix};

use crate::error::SystemError;
use coop_linalg::{dense as linalg, fixed};

/// Task-space model of one arm, `M_i ẍ_i + C_i ẋ_i + g_i = f_ee_i + F_i` (eq. 9), filled by
/// [`crate::CooperativeSystem::update`].
///
/// * Square arm (t_i = n_i), eq. 10 as corrected in docs/paper.md: `M_i = J⁻ᵀ M_r J⁻¹`,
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
    /// Task-space velocity ẋ_i = J_i q̇_i (t).
    pub velocity: DVector<f64>,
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
            velocity: DVector::zeros(t),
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
    /// value against `bound` (for the square sizes with fixed-size code, [`Self::compute`] does).
    /// Needs `jacobian_dot` to have run on `ws`.
    pub(crate) fn load_jacobian(
        &mut self,
        ws: &Workspace,
        rows: &[usize],
        arm: usize,
        bound: f64,
    ) -> Result<(), SystemError> {
        // Column-major copies, column by column (ws: 6 rows; self: t rows).
        let t = rows.len();
        let (js, jds) = (ws.jacobian.as_slice(), ws.jacobian_dot.as_slice());
        let cols = self.jacobian.as_mut_slice().chunks_exact_mut(t);
        let dcols = self.jacobian_dot.as_mut_slice().chunks_exact_mut(t);
        for ((col, dcol), (src, dsrc)) in cols
            .zip(dcols)
            .zip(js.chunks_exact(6).zip(jds.chunks_exact(6)))
        {
            for (r, &k) in rows.iter().enumerate() {
                col[r] = src[k];
                dcol[r] = dsrc[k];
            }
        }
        for (r, &src) in rows.iter().enumerate() {
            self.jdot_qdot[r] = ws.jdot_qdot[src];
        }
        match (self.dof, self.task_dim) {
            // Square fixed sizes: `compute` takes the certificate from the J⁻¹ it forms anyway.
            (2, 2) | (3, 3) | (6, 6) => Ok(()),
            (3, 2) => self.check_singularity_fixed::<3, 2>(arm, bound),
            (7, 6) => self.check_singularity_fixed::<7, 6>(arm, bound),
            _ => self.check_singularity(arm, bound),
        }
    }

    /// The cheap certificate of [`Self::check_singularity`] for sizes known at compile time; when it
    /// does not clear the bound, the runtime-sized test decides (exact σ_min).
    fn check_singularity_fixed<const N: usize, const T: usize>(
        &mut self,
        arm: usize,
        bound: f64,
    ) -> Result<(), SystemError> {
        let j = fixed::load::<T, N>(self.jacobian.as_slice());
        let mut l = j * j.transpose();
        if fixed::cholesky(&mut l) {
            // ‖L⁻¹‖_F² = trace(A⁻¹)
            let mut x = SMatrix::<f64, T, T>::identity();
            fixed::forward_solve(&l, &mut x);
            let lower = 1.0 / x.norm_squared().sqrt();
            if lower.is_finite() && lower >= bound {
                self.sigma_min = lower;
                self.sigma_min_exact = false;
                return Ok(());
            }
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
        arm: usize,
        bound: f64,
    ) -> Result<(), SystemError> {
        match (self.dof, self.task_dim) {
            (2, 2) => self.compute_square::<2>(ws, qd, coriolis_matrix, arm, bound),
            (3, 3) => self.compute_square::<3>(ws, qd, coriolis_matrix, arm, bound),
            (6, 6) => self.compute_square::<6>(ws, qd, coriolis_matrix, arm, bound),
            (3, 2) => self.compute_redundant::<3, 2>(ws, qd, coriolis_matrix),
            (7, 6) => self.compute_redundant::<7, 6>(ws, qd, coriolis_matrix),
            _ => self.compute_dyn(ws, qd, coriolis_matrix),
        }
    }

    /// [`Self::compute`] for a square arm of size N known at compile time, with the singularity
    /// test of [`Self::check_singularity`]: its certificate `1 / trace((J Jᵀ)⁻¹)^½` is `1 / ‖J⁻¹‖_F`
    /// here, from the J⁻¹ that M_i needs anyway.
    fn compute_square<const N: usize>(
        &mut self,
        ws: &Workspace,
        qd: &[f64],
        coriolis_matrix: bool,
        arm: usize,
        bound: f64,
    ) -> Result<(), SystemError> {
        let mr = fixed::load::<N, N>(ws.mass_matrix.as_slice());
        let qd = fixed::load::<N, 1>(qd);
        let gr = fixed::load::<N, 1>(ws.gravity_torque.as_slice());
        let mut lu = fixed::load::<N, N>(self.jacobian.as_slice());
        fixed::store(self.velocity.as_mut_slice(), &(lu * qd));
        let mut piv = [0usize; N];
        if !fixed::lu(&mut lu, &mut piv) {
            // Exactly singular: the exact σ_min reports it as a singular arm.
            self.check_singularity(arm, bound)?;
            return Err(SystemError::SingularMatrix {
                what: "task Jacobian",
            });
        }
        let mut jinv = SMatrix::<f64, N, N>::identity();
        fixed::lu_solve(&lu, &piv, &mut jinv);
        let lower = 1.0 / jinv.norm();
        if lower.is_finite() && lower >= bound {
            self.sigma_min = lower;
            self.sigma_min_exact = false;
        } else {
            self.check_singularity(arm, bound)?;
        }
        // M_i = J⁻ᵀ M_r J⁻¹
        let mass = jinv.tr_mul(&(mr * jinv));
        // C_i ẋ = J⁻ᵀ (C_r q̇ − M_r J⁻¹ J̇ q̇), g_i = J⁻ᵀ g_r
        let cr = fixed::load::<N, N>(ws.coriolis.as_slice());
        let jdqd = fixed::load::<N, 1>(self.jdot_qdot.as_slice());
        let bias = jinv.tr_mul(&(cr * qd - mr * (jinv * jdqd)));
        let gravity = jinv.tr_mul(&gr);
        if coriolis_matrix {
            // C_i = J⁻ᵀ (C_r − M_r J⁻¹ J̇) J⁻¹
            let jd = fixed::load::<N, N>(self.jacobian_dot.as_slice());
            let c = jinv.tr_mul(&((cr - mr * (jinv * jd)) * jinv));
            fixed::store(self.coriolis.as_mut_slice(), &c);
        }
        fixed::store(self.jacobian_inverse.as_mut_slice(), &jinv);
        fixed::store(self.mass.as_mut_slice(), &mass);
        fixed::store(self.bias.as_mut_slice(), &bias);
        fixed::store(self.gravity.as_mut_slice(), &gravity);
        Ok(())
    }

    /// [`Self::compute`] for a redundant arm (N joints, task size T) known at compile time.
    fn compute_redundant<const N: usize, const T: usize>(
        &mut self,
        ws: &Workspace,
        qd: &[f64],
        coriolis_matrix: bool,
    ) -> Result<(), SystemError> {
        let mr = fixed::load::<N, N>(ws.mass_matrix.as_slice());
        let qd = fixed::load::<N, 1>(qd);
        let gr = fixed::load::<N, 1>(ws.gravity_torque.as_slice());
        let cr = fixed::load::<N, N>(ws.coriolis.as_slice());
        let j = fixed::load::<T, N>(self.jacobian.as_slice());
        fixed::store(self.velocity.as_mut_slice(), &(j * qd));
        // M_r = L Lᵀ; X = M_r⁻¹ Jᵀ.
        let mut l = mr;
        if !fixed::cholesky(&mut l) {
            return Err(SystemError::SingularMatrix {
                what: "joint-space mass matrix",
            });
        }
        let mut x: SMatrix<f64, N, T> = j.transpose();
        fixed::cholesky_solve(&l, &mut x);
        // Λ = (J X)⁻¹
        let mut lam_inv = j * x;
        if !fixed::cholesky(&mut lam_inv) {
            return Err(SystemError::SingularMatrix {
                what: "J M⁻¹ Jᵀ"
            });
        }
        let lam = fixed::cholesky_inverse(&lam_inv);
        // J̄ = X Λ
        let jbar = x * lam;
        // μ = J̄ᵀ C_r q̇ − Λ J̇ q̇, p = J̄ᵀ g_r
        let jdqd = fixed::load::<T, 1>(self.jdot_qdot.as_slice());
        let bias = jbar.tr_mul(&(cr * qd)) - lam * jdqd;
        let gravity = jbar.tr_mul(&gr);
        if coriolis_matrix {
            // C_i = J̄ᵀ C_r J̄ − Λ J̇ J̄ = (J̄ᵀ C_r − Λ J̇) J̄
            let jd = fixed::load::<T, N>(self.jacobian_dot.as_slice());
            let c = (jbar.tr_mul(&cr) - lam * jd) * jbar;
            fixed::store(self.coriolis.as_mut_slice(), &c);
        }
        fixed::store(self.jacobian_inverse.as_mut_slice(), &jbar);
        fixed::store(self.mass.as_mut_slice(), &lam);
        fixed::store(self.bias.as_mut_slice(), &bias);
        fixed::store(self.gravity.as_mut_slice(), &gravity);
        Ok(())
    }

    /// [`Self::compute`] for any size (runtime-sized loops).
    fn compute_dyn(
        &mut self,
        ws: &Workspace,
        qd: &[f64],
        coriolis_matrix: bool,
    ) -> Result<(), SystemError> {
        let n = self.dof;
        let qd = nalgebra::DVectorView::from_slice(qd, n);
        self.cqd.gemv(1.0, &ws.coriolis, &qd, 0.0);
        self.velocity.gemv(1.0, &self.jacobian, &qd, 0.0);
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

#[cfg(test)]
mod tests {
    use super::*;
    use coop_dynamics::{arm_terms, Chain};
    use coop_testkit::compare::max_rel;

    /// The fixed-size paths give what the runtime-sized one gives, for every size they cover.
    #[test]
    fn fixed_size_paths_match_the_runtime_sized_path() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let cases: [(&str, &str, &str, &[usize]); 5] = [
            ("robots/two_link.urdf", "base_link", "tool", &[0, 1]),
            ("robots/three_link.urdf", "base_link", "tool", &[0, 1, 5]),
            ("robots/three_link.urdf", "base_link", "tool", &[0, 1]),
            ("robots/ur5.urdf", "base_link", "tool0", &[0, 1, 2, 3, 4, 5]),
            (
                "robots/panda.urdf",
                "panda_link0",
                "panda_hand",
                &[0, 1, 2, 3, 4, 5],
            ),
        ];
        for (file, base, tip, rows) in cases {
            let chain = Chain::from_urdf_file(root.join(file), base, tip).unwrap();
            let n = chain.dof();
            let mut ws = Workspace::new(&chain);
            let q: Vec<f64> = (0..n).map(|i| 0.4 + 0.3 * i as f64).collect();
            let qd: Vec<f64> = (0..n).map(|i| 0.7 - 0.25 * i as f64).collect();
            arm_terms(&chain, &mut ws, &q, &qd).unwrap();
            for coriolis in [true, false] {
                let mut fast = ArmTaskModel::new(n, rows.len());
                fast.load_jacobian(&ws, rows, 0, 0.0).unwrap();
                let mut slow = fast.clone();
                slow.check_singularity(0, 0.0).unwrap();
                fast.compute(&ws, &qd, coriolis, 0, 0.0).unwrap();
                // The certificate (from J Jᵀ, or from J⁻¹ for square arms) is the same number.
                assert!(!fast.sigma_min_exact && !slow.sigma_min_exact);
                let e = (fast.sigma_min - slow.sigma_min).abs() / slow.sigma_min;
                assert!(
                    e < 1e-12,
                    "{file} rows {rows:?}: sigma_min differs by {e:e}"
                );
                slow.compute_dyn(&ws, &qd, coriolis).unwrap();
                let pairs = [
                    (
                        "velocity",
                        fast.velocity.as_slice(),
                        slow.velocity.as_slice(),
                    ),
                    ("mass", fast.mass.as_slice(), slow.mass.as_slice()),
                    (
                        "coriolis",
                        fast.coriolis.as_slice(),
                        slow.coriolis.as_slice(),
                    ),
                    ("bias", fast.bias.as_slice(), slow.bias.as_slice()),
                    ("gravity", fast.gravity.as_slice(), slow.gravity.as_slice()),
                    (
                        "jacobian_inverse",
                        fast.jacobian_inverse.as_slice(),
                        slow.jacobian_inverse.as_slice(),
                    ),
                ];
                for (what, a, b) in pairs {
                    let e = max_rel(a, b);
                    assert!(e < 1e-12, "{file} rows {rows:?}: {what} differs by {e:e}");
                }
            }
        }
    }
}
