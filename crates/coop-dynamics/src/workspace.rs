//! Preallocated outputs and scratch of the algorithms.
use nalgebra::{DMatrix, DVector, Isometry3, Vector6};

use crate::Chain;

/// Outputs (public fields, world frame) and private scratch for one chain.
#[derive(Debug, Clone)]
pub struct Workspace {
    /// Tip pose `world_T_tip` (after `forward_kinematics`, `jacobian`).
    pub tip_pose: Isometry3<f64>,
    /// Pose of every moving body's joint frame in the world, base → tip.
    pub body_poses: Vec<Isometry3<f64>>,
    /// Tip geometric Jacobian 6×n, LOCAL_WORLD_ALIGNED, linear rows first (after `jacobian`).
    pub jacobian: DMatrix<f64>,
    /// Time derivative J̇ of `jacobian`, 6×n (after `jacobian_dot`).
    pub jacobian_dot: DMatrix<f64>,
    /// J̇ q̇: the tip's classical acceleration at q̈ = 0, linear first (after `jacobian_dot`).
    pub jdot_qdot: Vector6<f64>,
    /// Joint torques from `rnea`.
    pub tau: DVector<f64>,
    /// Joint-space inertia matrix M(q) from `crba`, full symmetric.
    pub mass_matrix: DMatrix<f64>,
    /// Coriolis matrix C(q, q̇) from `coriolis_matrix` (Ṁ − 2C skew-symmetric).
    pub coriolis: DMatrix<f64>,
    /// Generalised gravity G(q) from `gravity`.
    pub gravity_torque: DVector<f64>,
    /// Joint accelerations from `aba`.
    pub qdd: DVector<f64>,
}

impl Workspace {
    /// Allocates a workspace sized for `chain`.
    pub fn new(chain: &Chain) -> Workspace {
        let _ = chain;
        todo!()
    }
}
