//! coop-dynamics: kinematic chains loaded from URDF and the rigid-body algorithms on them.
//!
//! Model/data split as in Pinocchio: a [`Chain`] is immutable once built; every algorithm is a
//! free function over `(chain, workspace, inputs)` that writes into a preallocated [`Workspace`]
//! and allocates nothing.
//!
//! Frames: every output is expressed in the **world** frame, i.e. the chain's base pose
//! (`world_T_base`, identity by default) is applied, and gravity is a world-frame vector.
//! The tip Jacobian is Pinocchio's `LOCAL_WORLD_ALIGNED`: linear rows first, world axes,
//! reference point at the tip origin.

mod chain;
mod error;
mod workspace;

mod aba;
mod coriolis_matrix;
mod crba;
mod forward_kinematics;
mod gravity;
mod jacobian;
mod rnea;

pub use aba::aba;
pub use chain::{Chain, JointKind, JointLimits};
pub use coriolis_matrix::coriolis_matrix;
pub use crba::crba;
pub use error::{DynamicsError, UrdfError};
pub use forward_kinematics::forward_kinematics;
pub use gravity::gravity;
pub use jacobian::{jacobian, jacobian_dot};
pub use rnea::rnea;
pub use workspace::Workspace;
