//! The constrained multibody model of arms + object: the simulation plant.
//!
//! Generalised coordinates: every arm's joints and the object's pose; grasps are holonomic
//! constraints c_i(q_i, x0) = tip − grasp = 0 (point: position; rigid: full pose). Each evaluation
//! solves
//!
//! ```text
//! M_r,i q̈_i + h_i(q_i, q̇_i)        = τ_i − J_iᵀ λ_i          (each arm; h = C q̇ + g)
//! M0 v̇0 + C0 v0 + g0               = Σ G_iᵀ λ_i − F_d         (object, eq. 12)
//! J_i q̈_i + J̇_i q̇_i − G_i v̇0 − Ġ_i v0 = −α ċ_i − β c_i       (grasp constraints, Baumgarte)
//! ```
//!
//! for (q̈, v̇0, λ), λ_i being the force (rigid: wrench) arm i applies on the object at its grasp, in
//! world axes. The KKT system is solved by its Schur complement: with the block-diagonal M_big,
//! `(A M_big⁻¹ Aᵀ) λ = …` is n̄×n̄, then the accelerations follow. The plant owns its chains and object,
//! so it can carry parameters that differ from the controller's model.

use coop_dynamics::{plant_terms, Chain, Workspace};
use nalgebra::{DMatrix, DVector, Isometry3, SMatrix, SVector, Vector3};

use crate::assembly::{Assembly, IkOptions};
use crate::error::{check_vector, SystemError};
use crate::grasp::{grasp_error, GraspSpec};
use crate::object::{Object, ObjectPose, ObjectTerms};
use crate::projection::DriftProjection;
use coop_linalg::dense as linalg;
use coop_linalg::fixed;

/// Options of the constrained plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOptions {
    /// Gravity (world), applied to the object and set on every chain. Default `[0, 0, −9.81]`.
    pub gravity: Vector3<f64>,
    /// Baumgarte velocity gain α (1/s) on ċ. Default 20.
    pub baumgarte_velocity_gain: f64,
    /// Baumgarte position gain β (1/s²) on c. Default 100 (critically damped with α = 20).
    pub baumgarte_position_gain: f64,
}

impl Default for PlantOptions {
    fn default() -> PlantOptions {
        PlantOptions {
            gravity: Vector3::new(0.0, 0.0, -9.81),
            baumgarte_velocity_gain: 20.0,
            baumgarte_position_gain: 100.0,
        }
    }
}

/// Output of [`ConstrainedPlant::constrained_accelerations`].
#[derive(Debug, Clone)]
pub struct ConstrainedSolution {
    /// Joint accelerations q̈, flat (Σ n_i, arm by arm).
    pub qdd: DVector<f64>,
    /// Object acceleration v̇0 (d).
    pub vd0: DVector<f64>,
    /// Grasp forces λ (n̄): what each arm applies on the object at its grasp, world axes.
    pub grasp_forces: DVector<f64>,
    /// Constraint violation c = tip − grasp (n̄; position, and rotation for rigid grasps).
    pub position_violation: DVector<f64>,
    /// Constraint velocity violation ċ = J q̇ − G v0 (n̄).
    pub velocity_violation: DVector<f64>,
}

#[derive(Debug, Clone)]
struct PlantArm {
    j: DMatrix<f64>,
    l: DMatrix<f64>,
    y: DMatrix<f64>,
    tt: DMatrix<f64>,
    qdd_free: DVector<f64>,
    jdq: DVector<f64>,
    err: Vec<f64>,
    /// World pose of the arm's grasp frame at the current evaluation.
    target: Isometry3<f64>,
}

/// Arms + object as one constrained multibody system (see the module documentation).
#[derive(Debug, Clone)]
pub struct ConstrainedPlant {
    asm: Assembly,
    options: PlantOptions,
    ws: Vec<Workspace>,
    arms: Vec<PlantArm>,
    obj: ObjectTerms,
    sol: ConstrainedSolution,
    g: DMatrix<f64>,
    gdot: DMatrix<f64>,
    m0_lu: DMatrix<f64>,
    m0_piv: Vec<usize>,
    m0inv_gt: DMatrix<f64>,
    vd0_free: DVector<f64>,
    s: DMatrix<f64>,
    s_piv: Vec<usize>,
    rhs: DVector<f64>,
    v0: DVector<f64>,
    nb: DVector<f64>,
    projection: DriftProjection,
}

impl ConstrainedPlant {
    /// Builds the plant from its own ("true") chains and object; `arms[i]` holds `grasps[i]`.
    pub fn new(
        arms: Vec<Chain>,
        object: Object,
        grasps: Vec<GraspSpec>,
        options: PlantOptions,
    ) -> Result<ConstrainedPlant, SystemError> {
        let (alpha, beta) = (
            options.baumgarte_velocity_gain,
            options.baumgarte_position_gain,
        );
        if !(alpha.is_finite() && beta.is_finite() && alpha >= 0.0 && beta >= 0.0) {
            return Err(SystemError::InvalidOption {
                what: "Baumgarte gains",
                message: format!(
                    "velocity gain {alpha} and position gain {beta} must be finite and ≥ 0"
                ),
            });
        }
        let asm = Assembly::new(arms, object, grasps, options.gravity)?;
        let (nb, d, nq) = (asm.total_task, asm.dim, asm.total_dof);
        let ws = asm.arms.iter().map(|a| Workspace::new(&a.chain)).collect();
        let arms = asm
            .arms
            .iter()
            .map(|a| PlantArm {
                j: DMatrix::zeros(a.task_dim, a.dof),
                l: DMatrix::zeros(a.dof, a.dof),
                y: DMatrix::zeros(a.dof, a.task_dim),
                tt: DMatrix::zeros(a.task_dim, a.task_dim),
                qdd_free: DVector::zeros(a.dof),
                jdq: DVector::zeros(a.task_dim),
                err: vec![0.0; a.task_dim],
                target: Isometry3::identity(),
            })
            .collect();
        Ok(ConstrainedPlant {
            options,
            ws,
            arms,
            obj: ObjectTerms::new(d),
            sol: ConstrainedSolution {
                qdd: DVector::zeros(nq),
                vd0: DVector::zeros(d),
                grasp_forces: DVector::zeros(nb),
                position_violation: DVector::zeros(nb),
                velocity_violation: DVector::zeros(nb),
            },
            g: DMatrix::zeros(nb, d),
            gdot: DMatrix::zeros(nb, d),
            m0_lu: DMatrix::zeros(d, d),
            m0_piv: vec![0; d],
            m0inv_gt: DMatrix::zeros(d, nb),
            vd0_free: DVector::zeros(d),
            s: DMatrix::zeros(nb, nb),
            s_piv: vec![0; nb],
            rhs: DVector::zeros(nb),
            v0: DVector::zeros(d),
            nb: DVector::zeros(nb),
            projection: DriftProjection::new(&asm),
            asm,
        })
    }

    /// The validated arms, object and grasps.
    pub fn assembly(&self) -> &Assembly {
        &self.asm
    }
    /// The plant's options.
    pub fn options(&self) -> &PlantOptions {
        &self.options
    }
    /// Dynamics workspace of arm `i` after the last evaluation (tip kinematics, M, h; not the
    /// per-body poses, which `forward_kinematics` gives).
    pub fn workspace(&self, i: usize) -> &Workspace {
        &self.ws[i]
    }
    /// The last solution.
    pub fn solution(&self) -> &ConstrainedSolution {
        &self.sol
    }

    /// Projects a state (flat `q`, `qd`; object `x0`, `v0`) onto the grasp constraints, in place:
    /// what an integrator runs after each accepted step, on top of the Baumgarte stabilisation, to
    /// keep the drift of a long run bounded. The object state stays as it is; each arm's joints take
    /// Gauss–Newton least-norm corrections toward its grasp pose (up to three, stopping below
    /// 1e-15), then q̇_i ← q̇_i − J_i⁺ (J_i q̇_i − G_i v0) so that J q̇ = G v0. Returns the largest
    /// |grasp constraint violation| before the projection (m, or rad for rigid grasps).
    /// Allocation-free. Errors: a bad state as in [`Self::constrained_accelerations`],
    /// [`SystemError::ProjectionSingular`] where an arm's J Jᵀ is singular.
    pub fn project(
        &mut self,
        q: &mut [f64],
        qd: &mut [f64],
        x0: &ObjectPose,
        v0: &[f64],
    ) -> Result<f64, SystemError> {
        self.asm.check_state(q, qd, x0, v0)?;
        self.projection.project(&self.asm, q, qd, x0, v0)
    }

    /// Solves the constrained dynamics at the state (flat `q`, `qd`; object `x0`, `v0`) under joint
    /// torques `tau` (flat) and the environment force `f_d` on the object (d, enters as −F_d as in eq.
    /// 12). Allocation-free.
    #[allow(clippy::too_many_arguments)]
    pub fn constrained_accelerations(
        &mut self,
        q: &[f64],
        qd: &[f64],
        x0: &ObjectPose,
        v0: &[f64],
        tau: &[f64],
        f_d: &[f64],
    ) -> Result<&ConstrainedSolution, SystemError> {
        self.asm.check_state(q, qd, x0, v0)?;
        check_vector("tau", tau, self.asm.total_dof)?;
        check_vector("f_d", f_d, self.asm.dim)?;
        let kind = self.asm.object.kind;
        let (alpha, beta) = (
            self.options.baumgarte_velocity_gain,
            self.options.baumgarte_position_gain,
        );
        self.v0.copy_from_slice(v0);
        // Object: M0, C0 v0 + g0 + F_d, M0⁻¹; grasp matrix G and Ġ.
        self.asm
            .object
            .dynamics(x0, &self.v0, &self.options.gravity, &mut self.obj);
        let arms = &mut self.arms;
        self.asm
            .grasp_kinematics(x0, &self.v0, &mut self.g, &mut self.gdot, |i, pose| {
                arms[i].target = *pose
            });
        let ok = match (self.asm.dim, self.asm.total_task) {
            (3, 4) => self.object_block_fixed::<3, 4>(f_d),
            (3, 6) => self.object_block_fixed::<3, 6>(f_d),
            (6, 6) => self.object_block_fixed::<6, 6>(f_d),
            (6, 12) => self.object_block_fixed::<6, 12>(f_d),
            _ => self.object_block_dynamic(f_d),
        };
        if !ok {
            return Err(SystemError::SingularMatrix { what: "object M0" });
        }
        for (i, a) in self.asm.arms.iter().enumerate() {
            let (o, n, r, t) = (a.joint_offset, a.dof, a.task_offset, a.task_dim);
            let (qi, qdi) = (&q[o..o + n], &qd[o..o + n]);
            let ws = &mut self.ws[i];
            let pa = &mut self.arms[i];
            let e = |source| SystemError::Dynamics { arm: i, source };
            // One kinematics pass: J, J̇ q̇, M and h = C q̇ + G.
            plant_terms(&a.chain, ws, qi, qdi).map_err(e)?;
            for (k, &src) in a.rows.iter().enumerate() {
                for c in 0..n {
                    pa.j[(k, c)] = ws.jacobian[(src, c)];
                }
                pa.jdq[k] = ws.jdot_qdot[src];
            }
            // q̈_free = M⁻¹ (τ − C q̇ − G)
            for k in 0..n {
                pa.qdd_free[k] = tau[o + k] - ws.nonlinear[k];
            }
            // Y = M⁻¹ Jᵀ, q̈_free, and the S block J M⁻¹ Jᵀ; fixed-size for the common sizes.
            let ok = match (n, t) {
                (2, 2) => arm_block_fixed::<2, 2>(&ws.mass_matrix, pa),
                (3, 2) => arm_block_fixed::<3, 2>(&ws.mass_matrix, pa),
                (3, 3) => arm_block_fixed::<3, 3>(&ws.mass_matrix, pa),
                (6, 3) => arm_block_fixed::<6, 3>(&ws.mass_matrix, pa),
                (6, 6) => arm_block_fixed::<6, 6>(&ws.mass_matrix, pa),
                (7, 3) => arm_block_fixed::<7, 3>(&ws.mass_matrix, pa),
                (7, 6) => arm_block_fixed::<7, 6>(&ws.mass_matrix, pa),
                _ => arm_block_dynamic(&ws.mass_matrix, pa),
            };
            if !ok {
                return Err(SystemError::SingularMatrix {
                    what: "arm mass matrix",
                });
            }
            for c in 0..t {
                for k in 0..t {
                    self.s[(r + k, r + c)] += pa.tt[(k, c)];
                }
            }
            // constraint residuals and rhs
            grasp_error(kind, a.grasp.kind, &ws.tip_pose, &pa.target, &mut pa.err);
            for k in 0..t {
                let mut jq = 0.0;
                let mut jqdd = 0.0;
                for c in 0..n {
                    jq += pa.j[(k, c)] * qdi[c];
                    jqdd += pa.j[(k, c)] * pa.qdd_free[c];
                }
                let cdot = jq - self.nb[r + k];
                self.sol.position_violation[r + k] = pa.err[k];
                self.sol.velocity_violation[r + k] = cdot;
                self.rhs[r + k] += jqdd + pa.jdq[k] + alpha * cdot + beta * pa.err[k];
            }
        }
        let ok = match self.asm.total_task {
            4 => self.grasp_forces_fixed::<4>(),
            6 => self.grasp_forces_fixed::<6>(),
            12 => self.grasp_forces_fixed::<12>(),
            _ => self.grasp_forces_dynamic(),
        };
        if !ok {
            return Err(SystemError::SingularMatrix {
                what: "constraint system A M⁻¹ Aᵀ (singular arm or redundant grasps)",
            });
        }
        // Accelerations.
        self.sol.vd0.copy_from(&self.vd0_free);
        self.sol
            .vd0
            .gemv(1.0, &self.m0inv_gt, &self.sol.grasp_forces, 1.0);
        for (i, a) in self.asm.arms.iter().enumerate() {
            let (o, n, r, t) = (a.joint_offset, a.dof, a.task_offset, a.task_dim);
            let pa = &self.arms[i];
            let mut qdd = self.sol.qdd.rows_mut(o, n);
            qdd.copy_from(&pa.qdd_free);
            qdd.gemv(-1.0, &pa.y, &self.sol.grasp_forces.rows(r, t), 1.0);
        }
        Ok(&self.sol)
    }

    /// Object part of the Schur complement, runtime-sized: LU of M0, `vd0_free` = M0⁻¹ (−C0 v0 − g0 −
    /// F_d), `m0inv_gt` = M0⁻¹ Gᵀ, S = G M0⁻¹ Gᵀ, rhs = −(G v̇0_free + Ġ v0), `nb` = G v0. `false`
    /// when M0 is singular.
    fn object_block_dynamic(&mut self, f_d: &[f64]) -> bool {
        self.m0_lu.copy_from(&self.obj.m0);
        if !linalg::lu_in_place(&mut self.m0_lu, &mut self.m0_piv) {
            return false;
        }
        for k in 0..self.asm.dim {
            self.vd0_free[k] = -self.obj.c0_v0[k] - self.obj.g0[k] - f_d[k];
        }
        linalg::lu_solve_vector(&self.m0_lu, &self.m0_piv, &mut self.vd0_free);
        self.m0inv_gt.tr_copy_from(&self.g);
        linalg::lu_solve_columns(&self.m0_lu, &self.m0_piv, &mut self.m0inv_gt);
        linalg::mm(&mut self.s, 1.0, &self.g, &self.m0inv_gt, 0.0);
        self.rhs.gemv(-1.0, &self.g, &self.vd0_free, 0.0);
        self.rhs.gemv(-1.0, &self.gdot, &self.v0, 1.0);
        self.g.mul_to(&self.v0, &mut self.nb);
        true
    }

    /// [`Self::object_block_dynamic`] with the object dimension D and the number of grasp rows NB
    /// known at compile time: same algorithm, on the stack.
    fn object_block_fixed<const D: usize, const NB: usize>(&mut self, f_d: &[f64]) -> bool {
        let mut lu = SMatrix::<f64, D, D>::from_fn(|i, j| self.obj.m0[(i, j)]);
        let mut piv = [0usize; D];
        if !fixed::lu(&mut lu, &mut piv) {
            return false;
        }
        let g = SMatrix::<f64, NB, D>::from_fn(|i, j| self.g[(i, j)]);
        let gdot = SMatrix::<f64, NB, D>::from_fn(|i, j| self.gdot[(i, j)]);
        let v0 = SVector::<f64, D>::from_fn(|i, _| self.v0[i]);
        let mut vf =
            SVector::<f64, D>::from_fn(|k, _| -self.obj.c0_v0[k] - self.obj.g0[k] - f_d[k]);
        fixed::lu_solve(&lu, &piv, &mut vf);
        let mut mg = g.transpose();
        fixed::lu_solve(&lu, &piv, &mut mg);
        self.vd0_free.copy_from(&vf);
        self.m0inv_gt.copy_from(&mg);
        self.s.copy_from(&(g * mg));
        self.rhs.copy_from(&(-(g * vf) - gdot * v0));
        self.nb.copy_from(&(g * v0));
        true
    }

    /// λ = S⁻¹ rhs by LU, runtime-sized. `false` when S is singular.
    fn grasp_forces_dynamic(&mut self) -> bool {
        if !linalg::lu_in_place(&mut self.s, &mut self.s_piv) {
            return false;
        }
        self.sol.grasp_forces.copy_from(&self.rhs);
        linalg::lu_solve_vector(&self.s, &self.s_piv, &mut self.sol.grasp_forces);
        true
    }

    /// [`Self::grasp_forces_dynamic`] with NB known at compile time.
    fn grasp_forces_fixed<const NB: usize>(&mut self) -> bool {
        let mut lu = SMatrix::<f64, NB, NB>::from_fn(|i, j| self.s[(i, j)]);
        let mut piv = [0usize; NB];
        if !fixed::lu(&mut lu, &mut piv) {
            return false;
        }
        let mut x = SVector::<f64, NB>::from_fn(|i, _| self.rhs[i]);
        fixed::lu_solve(&lu, &piv, &mut x);
        self.sol.grasp_forces.copy_from(&x);
        true
    }

    /// Inverse kinematics placing every arm on its grasp for object pose `x0`, from `q_guess` (flat).
    pub fn place_arms(
        &mut self,
        x0: &ObjectPose,
        q_guess: &[f64],
    ) -> Result<Vec<f64>, SystemError> {
        self.asm
            .inverse_kinematics(&mut self.ws, x0, q_guess, &IkOptions::default())
    }

    /// Least-norm joint velocities with J_i q̇_i = G_i v0 at joint angles `q`.
    pub fn consistent_joint_velocities(
        &mut self,
        q: &[f64],
        x0: &ObjectPose,
        v0: &[f64],
    ) -> Result<Vec<f64>, SystemError> {
        self.asm.consistent_velocities(&mut self.ws, q, x0, v0)
    }
}

/// Runtime-sized arm block: from M (Cholesky) and `pa.j`, sets `pa.qdd_free` ← M⁻¹ `pa.qdd_free`,
/// `pa.y` = M⁻¹ Jᵀ and `pa.tt` = J M⁻¹ Jᵀ. `false` when M is not positive definite.
fn arm_block_dynamic(m: &DMatrix<f64>, pa: &mut PlantArm) -> bool {
    pa.l.copy_from(m);
    if !linalg::cholesky_in_place(&mut pa.l) {
        return false;
    }
    linalg::cholesky_solve_vector(&pa.l, &mut pa.qdd_free);
    pa.y.tr_copy_from(&pa.j);
    linalg::cholesky_solve_columns(&pa.l, &mut pa.y);
    linalg::mm(&mut pa.tt, 1.0, &pa.j, &pa.y, 0.0);
    true
}

/// [`arm_block_dynamic`] with the sizes known at compile time (N joints, T task rows): same
/// algorithm, on the stack.
fn arm_block_fixed<const N: usize, const T: usize>(m: &DMatrix<f64>, pa: &mut PlantArm) -> bool {
    let mut l = SMatrix::<f64, N, N>::from_fn(|i, j| m[(i, j)]);
    if !fixed::cholesky(&mut l) {
        return false;
    }
    let mut x = SMatrix::<f64, N, 1>::from_fn(|i, _| pa.qdd_free[i]);
    fixed::cholesky_solve(&l, &mut x);
    let j = SMatrix::<f64, T, N>::from_fn(|i, c| pa.j[(i, c)]);
    let mut y = j.transpose();
    fixed::cholesky_solve(&l, &mut y);
    let tt = j * y;
    pa.qdd_free.copy_from(&x);
    pa.y.copy_from(&y);
    pa.tt.copy_from(&tt);
    true
}
