//! coop-system: the cooperative system of m arms holding one object (the paper's Section 3 in
//! general form, with the corrections of docs/paper.md).
//!
//! * [`Object`]: planar or spatial rigid object from TOML, its dynamics M0, C0 v0, g0 (eq. 12), named
//!   grasp frames; [`ObjectModel::Paper`] holds the paper's printed Section 6 matrices verbatim.
//! * Grasps ([`GraspSpec`], point or rigid) and the stacked grasp Jacobian G_grasp with Ġ_grasp v0
//!   (eq. 6 in the direction ẋ = G_grasp v0).
//! * [`ArmTaskModel`]: task-space arm dynamics (eqs. 9–10 corrected; operational-space form for
//!   redundant arms), singularity detection.
//! * [`CooperativeSystem`]: the coupled object-space model Ω, Ψ, Ψ v0, Γ, Υ (eqs. 16–17) and the wrench
//!   distribution to joint torques with an internal-force set-point, allocation-free per update.
//! * [`ConstrainedPlant`]: arms + object as one constrained multibody system (KKT with Baumgarte
//!   stabilisation), the simulation plant, with its own parameters.
//! * Inverse kinematics placing the arms on the grasps.
//!
//! Conventions (docs/system.md): planar x0 = [x, y, θ], v0 = [ẋ, ẏ, θ̇]; spatial pose
//! `world_T_object`, v0 = [ṗ; ω] in world axes; wrenches [force; torque] in world axes about the object
//! origin; flat joint vectors arm by arm.

// Index loops over several arrays at once are the clearest form for the small dense kernels here.
#![allow(clippy::needless_range_loop)]

mod arm;
mod assembly;
mod contact;
mod error;
mod grasp;
pub mod limits;
mod object;
mod plant;
mod pose;
mod projection;
mod stops;
mod system;
mod wrench_qp;
mod wrench_qp_random;

pub use arm::ArmTaskModel;
pub use assembly::{ArmSlot, Assembly, IkOptions, IkReport};
/// clarabel's solver status, as [`WrenchQpSolution::status`] reports it.
pub use clarabel::solver::SolverStatus as QpStatus;
pub use contact::{
    ContactGrasp, ContactMemory, ContactMode, ContactStatus, TorsionMemory, TorsionStatus,
    STICK_SPEED, STICK_SPIN,
};
/// The shared input check (wrong length, non-finite entry) that [`SystemError::Input`] wraps.
pub use coop_linalg::InputError;
pub use error::{fmt_limit, SystemError};
pub use grasp::{
    attachment_jacobian, grasp_error, grasp_offset, grasp_world_pose, task_dimension, task_rows,
    GraspKind, GraspSpec,
};
pub use object::{GraspFrame, Object, ObjectModel, ObjectTerms};
pub use plant::{ConstrainedPlant, ConstrainedSolution, PlantOptions, PlantSolver};
#[allow(deprecated)]
pub use pose::ObjectKind;
pub use pose::{ObjectPose, ObjectSpace};
pub use projection::GraspNewton;
pub use stops::STOP_TOLERANCE;
pub use system::{
    CooperativeSystem, CoupledTerms, Distribution, Posture, QpContact, QpDistributionOptions,
    QpDistributor, QpObjective, QpStepReport, SystemOptions,
};
pub use wrench_qp::{
    ContactCone, GraspCone, KktResidual, QpGrasp, WrenchQp, WrenchQpData, WrenchQpSettings,
    WrenchQpSolution, WrenchQpSpec,
};
pub use wrench_qp_random::{InstanceContact, InstanceGrasp, SplitMix, WrenchQpInstance};
