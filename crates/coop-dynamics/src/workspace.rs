//! Preallocated outputs and scratch of the algorithms.
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Vector3, Vector6};

use crate::Chain;

/// Per-body scratch of the recursions (struct of arrays, sized at construction).
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    /// Local rotation `parent_R_i(q)` of each body's internal frame.
    pub(crate) rot: Vec<Matrix3<f64>>,
    /// Local position of each body's origin in its parent's internal frame.
    pub(crate) pos: Vec<Vector3<f64>>,
    /// Base-frame rotation of each body's internal frame.
    pub(crate) w_rot: Vec<Matrix3<f64>>,
    /// Base-frame position of each body's origin.
    pub(crate) w_pos: Vec<Vector3<f64>>,
    /// Tip rotation in the base frame.
    pub(crate) tip_rot: Matrix3<f64>,
    /// Tip position in the base frame.
    pub(crate) tip_pos: Vector3<f64>,
    /// Angular parts of per-body 6-vectors (velocities, forces, axes…).
    pub(crate) v1: Vec<Vector3<f64>>,
    /// Linear parts.
    pub(crate) v2: Vec<Vector3<f64>>,
    /// More angular parts.
    pub(crate) v3: Vec<Vector3<f64>>,
    /// More linear parts.
    pub(crate) v4: Vec<Vector3<f64>>,
    /// More 3-vectors.
    pub(crate) v5: Vec<Vector3<f64>>,
    /// More 3-vectors.
    pub(crate) v6: Vec<Vector3<f64>>,
    /// Composite or articulated inertia blocks.
    pub(crate) m1: Vec<Matrix3<f64>>,
    /// Composite or articulated inertia blocks.
    pub(crate) m2: Vec<Matrix3<f64>>,
    /// Composite or articulated inertia blocks.
    pub(crate) m3: Vec<Matrix3<f64>>,
    /// Scalars per body (masses, articulated inertias about the axis).
    pub(crate) s1: Vec<f64>,
    /// Scalars per body.
    pub(crate) s2: Vec<f64>,
}

impl Scratch {
    fn new(n: usize) -> Self {
        let v = || vec![Vector3::zeros(); n];
        let m = || vec![Matrix3::zeros(); n];
        Scratch {
            rot: m(),
            pos: v(),
            w_rot: m(),
            w_pos: v(),
            tip_rot: Matrix3::identity(),
            tip_pos: Vector3::zeros(),
            v1: v(),
            v2: v(),
            v3: v(),
            v4: v(),
            v5: v(),
            v6: v(),
            m1: m(),
            m2: m(),
            m3: m(),
            s1: vec![0.0; n],
            s2: vec![0.0; n],
        }
    }
}

/// Outputs (public fields, world frame) and private scratch for one chain.
///
/// Sized for one chain by [`Workspace::new`]; the algorithms then allocate nothing. A workspace
/// used with a chain of another size is refused with
/// [`DynamicsError::WorkspaceMismatch`](crate::DynamicsError::WorkspaceMismatch).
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
    /// Nonlinear effects C(q, q̇) q̇ + G(q) from [`nonlinear_effects`](crate::nonlinear_effects).
    pub nonlinear: DVector<f64>,
    pub(crate) scratch: Scratch,
}

impl Workspace {
    /// Allocates a workspace sized for `chain`.
    pub fn new(chain: &Chain) -> Workspace {
        let n = chain.dof();
        Workspace {
            tip_pose: Isometry3::identity(),
            body_poses: vec![Isometry3::identity(); n],
            jacobian: DMatrix::zeros(6, n),
            jacobian_dot: DMatrix::zeros(6, n),
            jdot_qdot: Vector6::zeros(),
            tau: DVector::zeros(n),
            mass_matrix: DMatrix::zeros(n, n),
            coriolis: DMatrix::zeros(n, n),
            gravity_torque: DVector::zeros(n),
            qdd: DVector::zeros(n),
            nonlinear: DVector::zeros(n),
            scratch: Scratch::new(n),
        }
    }

    /// Number of joints this workspace is sized for.
    pub fn dof(&self) -> usize {
        self.tau.len()
    }
}
