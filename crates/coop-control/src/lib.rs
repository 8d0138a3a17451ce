//! coop-control: object-space controllers and observers of Van, Ge & Ceglarek (FTISMC with
//! finite-time backstepping and the finite-time disturbance observer) and the PD+G / CTC baselines,
//! corrected as docs/paper.md says (see `docs/control.md`).
//!
//! Controllers see only object-space quantities: the state (x0, v0) as [`ObjectState`], the
//! reference as [`ReferenceSample`] and the coupled model (Ω, Ψ v0, Γ) as [`CoupledModel`]. They are
//! generic over the dimension `D` (3 planar, 6 spatial) and the configuration space ([`PoseSpace`]:
//! `Vector3<f64>` planar, `Isometry3<f64>` spatial with a tangent-space error). No heap allocation per
//! step.

#![warn(missing_docs)]

pub mod baselines;
pub mod controller;
pub mod differentiator;
pub mod error;
pub mod ftismc;
pub mod gains;
pub mod law;
pub mod math;
pub mod model;
pub mod observer;
pub mod pose;
pub mod snapshot;
pub mod trajectory;

pub use baselines::{ComputedTorque, ComputedTorqueLaw, GravityCompensation, Pd, PdGravity, PdLaw};
pub use controller::{Controller, Signals, SIGNAL_COUNT, SIGNAL_NAMES};
/// The shared input check that [`ControlError::Input`] wraps.
pub use coop_linalg::InputError;
pub use differentiator::{LevantDifferentiator, NonRecursiveDifferentiator};
pub use error::{ControlError, GainError, TrajectoryError};
pub use ftismc::{FiniteTimeBackstepping, Ftismc};
pub use gains::{
    Alpha1Derivative, BacksteppingGains, FtdoGains, FtismcGains, LinearDobGains, ObserverConfig,
    PdGains, SwitchingGains,
};
pub use law::{ErrorLaw, LawInput};
pub use model::{CoupledModel, PreparedModel};
pub use observer::{DisturbanceObserver, Ftdo, LinearDob, ObserverState};
pub use pose::{
    ErrorKinematics, ErrorSpaceModel, ObjectState, PoseSpace, ReferenceSample, TangentBlock,
};
pub use trajectory::{
    PlanarSegment, PlanarTrajectory, PlanarTrajectoryConfig, SpatialSegment, SpatialTrajectory,
    SpatialTrajectoryConfig, SpatialWaypoint, Trajectory,
};

/// Planar object pose `[x, y, θ]` (d = 3).
pub type PlanarPose = nalgebra::Vector3<f64>;
/// Spatial object pose world_T_object (d = 6).
pub type SpatialPose = nalgebra::Isometry3<f64>;
