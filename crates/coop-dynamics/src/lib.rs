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
//!
//! The joint-space model is the paper's eq. (8), `M(q) q̈ + C(q, q̇) q̇ + G(q) = τ` (+ Jᵀ F), with a
//! Christoffel-consistent C, so that Ṁ − 2C is skew-symmetric (its Property 2).

mod args;
mod chain;
mod error;
pub mod input;
mod links;
mod passes;
mod spatial;
mod urdf;
mod workspace;

mod aba;
mod arm_terms;
mod coriolis_matrix;
mod crba;
mod forward_kinematics;
mod gravity;
mod jacobian;
mod plant_terms;
mod rnea;

pub use aba::aba;
pub use arm_terms::arm_terms;
pub use chain::{Chain, JointKind, JointLimits};
/// The input check every layer shares (wrong length, non-finite entry), from coop-linalg.
pub use coop_linalg::{check_finite, check_len, check_vector, InputError};
pub use coriolis_matrix::coriolis_matrix;
pub use crba::crba;
pub use error::{DynamicsError, UrdfError};
pub use forward_kinematics::forward_kinematics;
pub use gravity::gravity;
pub use input::{read_text, MAX_INPUT_BYTES};
pub use jacobian::{jacobian, jacobian_dot};
pub use links::ChainLinks;
pub use plant_terms::plant_terms;
pub use rnea::{nonlinear_effects, rnea};
pub use spatial::SpatialInertia;
pub use urdf::check_document as check_urdf_document;
pub use urdf::joint_type_name as urdf_joint_type_name;
pub use workspace::Workspace;

/// What every dynamics algorithm returns: `Ok(())` with its outputs in the [`Workspace`], or the
/// [`DynamicsError`] naming the input it refused.
pub type Result<T> = std::result::Result<T, DynamicsError>;
