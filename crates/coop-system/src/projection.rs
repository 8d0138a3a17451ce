//! Gauss–Newton on the grasp constraints: [`GraspNewton`], the least-norm step of one arm, and the
//! post-step projection of a constrained state onto the grasps that an integrator of
//! [`crate::ConstrainedPlant`] runs after each accepted step ([`crate::ConstrainedPlant::project`],
//! docs/simulation.md). coop-sim's reduced plant runs its inverse kinematics with the same step.

use coop_dynamics::{jacobian, DynamicsError, Workspace};
use coop_linalg::dense::{lu_in_place, lu_solve_in_slice as lu_solve};
use nalgebra::{DMatrix, DVector, Isometry3};

use crate::assembly::{ArmSlot, Assembly};
use crate::error::SystemError;
use crate::grasp::{grasp_error, grasp_world_pose};
use crate::pose::{ObjectPose, ObjectSpace};

/// The least-norm Gauss–Newton step of one arm on its grasp constraint: the arm's task Jacobian
/// J (its grasp rows), a right-hand side e and `dq = Jᵀ (J Jᵀ)⁻¹ e`, the smallest joint change
/// with J dq = e. Sized at construction; no allocation per call.
#[derive(Debug, Clone)]
pub struct GraspNewton {
    ws: Workspace,
    jt: DMatrix<f64>,
    a: DMatrix<f64>,
    piv: Vec<usize>,
    e: Vec<f64>,
    y: Vec<f64>,
    dq: Vec<f64>,
}

impl GraspNewton {
    /// Scratch for the arm in `slot`.
    pub fn new(slot: &ArmSlot) -> GraspNewton {
        GraspNewton {
            ws: Workspace::new(&slot.chain),
            jt: DMatrix::zeros(slot.task_dim, slot.dof),
            a: DMatrix::zeros(slot.task_dim, slot.task_dim),
            piv: vec![0; slot.task_dim],
            e: vec![0.0; slot.task_dim],
            y: vec![0.0; slot.task_dim],
            dq: vec![0.0; slot.dof],
        }
    }

    /// At the arm's joints `q`: J (the grasp rows of the tip Jacobian) and the grasp error
    /// e = tip − `target` (as [`grasp_error`] for an object of `kind`); returns max |e_k|.
    pub fn linearize(
        &mut self,
        kind: ObjectSpace,
        slot: &ArmSlot,
        q: &[f64],
        target: &Isometry3<f64>,
    ) -> Result<f64, DynamicsError> {
        jacobian(&slot.chain, &mut self.ws, q)?;
        grasp_error(
            kind,
            slot.grasp.kind,
            &self.ws.tip_pose,
            target,
            &mut self.e,
        );
        for (k, &src) in slot.rows.iter().enumerate() {
            for c in 0..slot.dof {
                self.jt[(k, c)] = self.ws.jacobian[(src, c)];
            }
        }
        Ok(self.e.iter().fold(0.0f64, |m, v| m.max(v.abs())))
    }

    /// J from the last [`Self::linearize`] (task rows × joints).
    pub fn jacobian(&self) -> &DMatrix<f64> {
        &self.jt
    }

    /// The right-hand side e (the grasp error after [`Self::linearize`]; overwrite it to solve for
    /// another one).
    pub fn rhs_mut(&mut self) -> &mut [f64] {
        &mut self.e
    }

    /// `dq = Jᵀ (J Jᵀ)⁻¹ e`; `None` when J Jᵀ is singular (coop-linalg's policy).
    pub fn solve(&mut self) -> Option<&[f64]> {
        gram(&self.jt, &mut self.a);
        if !lu_in_place(&mut self.a, &mut self.piv) {
            return None;
        }
        self.y.copy_from_slice(&self.e);
        lu_solve(&self.a, &self.piv, &mut self.y);
        let (t, n) = self.jt.shape();
        for c in 0..n {
            let mut s = 0.0;
            for k in 0..t {
                s += self.jt[(k, c)] * self.y[k];
            }
            self.dq[c] = s;
        }
        Some(&self.dq)
    }
}

/// `a = j jᵀ` without temporaries.
fn gram(j: &DMatrix<f64>, a: &mut DMatrix<f64>) {
    let (t, n) = j.shape();
    for k in 0..t {
        for l in 0..t {
            let mut s = 0.0;
            for c in 0..n {
                s += j[(k, c)] * j[(l, c)];
            }
            a[(k, l)] = s;
        }
    }
}

/// Gauss–Newton position corrections per arm and projection (the first evaluation measures the
/// drift).
const ITERATIONS: usize = 4;

/// Workspace of [`crate::ConstrainedPlant::project`].
#[derive(Debug, Clone)]
pub(crate) struct DriftProjection {
    arms: Vec<GraspNewton>,
    g: DMatrix<f64>,
    gdot: DMatrix<f64>,
    v0: DVector<f64>,
    xd: DVector<f64>,
}

impl DriftProjection {
    pub(crate) fn new(asm: &Assembly) -> DriftProjection {
        let (nb, d) = (asm.total_task, asm.dim);
        DriftProjection {
            arms: asm.arms.iter().map(GraspNewton::new).collect(),
            g: DMatrix::zeros(nb, d),
            gdot: DMatrix::zeros(nb, d),
            v0: DVector::zeros(d),
            xd: DVector::zeros(nb),
        }
    }

    /// See [`crate::ConstrainedPlant::project`] (inputs checked there); `grasps` is the assembly
    /// and its grasp frames (one per arm).
    pub(crate) fn project(
        &mut self,
        grasps: (&Assembly, &[Isometry3<f64>]),
        q: &mut [f64],
        qd: &mut [f64],
        x0: &ObjectPose,
        v0: &[f64],
        mask: &[bool],
    ) -> Result<f64, SystemError> {
        let (asm, frames) = grasps;
        self.v0.copy_from_slice(v0);
        asm.grasp_jacobian(frames, x0, &self.v0, &mut self.g, &mut self.gdot);
        self.g.mul_to(&self.v0, &mut self.xd);
        let mut drift = 0.0f64;
        for (i, slot) in asm.arms.iter().enumerate() {
            if mask.get(i) == Some(&false) {
                continue;
            }
            let gn = &mut self.arms[i];
            let (jo, dof, r) = (slot.joint_offset, slot.dof, slot.task_offset);
            let qi = &mut q[jo..jo + dof];
            let target = grasp_world_pose(x0, &frames[i]);
            for iter in 0..ITERATIONS {
                let norm = gn
                    .linearize(asm.object.kind, slot, qi, &target)
                    .map_err(|source| SystemError::Dynamics { arm: i, source })?;
                if iter == 0 {
                    drift = drift.max(norm);
                }
                if norm < 1e-15 || iter == ITERATIONS - 1 {
                    break;
                }
                let dq = gn
                    .solve()
                    .ok_or(SystemError::ProjectionSingular { arm: i })?;
                for (qc, d) in qi.iter_mut().zip(dq) {
                    *qc -= d;
                }
            }
            // q̇ ← q̇ − J⁺ (J q̇ − G v0), with J at the corrected joints.
            let qdi = &mut qd[jo..jo + dof];
            for k in 0..slot.task_dim {
                let mut s = -self.xd[r + k];
                for c in 0..dof {
                    s += gn.jt[(k, c)] * qdi[c];
                }
                gn.e[k] = s;
            }
            let dqd = gn
                .solve()
                .ok_or(SystemError::ProjectionSingular { arm: i })?;
            for (v, d) in qdi.iter_mut().zip(dqd) {
                *v -= d;
            }
        }
        Ok(drift)
    }
}
