//! coop: cooperative control of several robot arms that hold and carry one object.
//!
//! This facade re-exports the workspace crates:
//! - [`dynamics`]: URDF chains and rigid-body algorithms (FK, Jacobians, RNEA, CRBA, Coriolis, ABA).
//! - [`system`]: objects, grasps, task-space arm models and the coupled object-space model.
//! - [`control`]: FTISMC with finite-time backstepping and the FTDO, PD+G and CTC baselines.
//! - [`sim`]: scenarios, plants, integrators and the run loop.
//! - [`log`]: MCAP logging and reading.
//! - [`plot`]: figures (PNG, SVG) of runs read back from their MCAP logs.

pub use coop_control as control;
pub use coop_dynamics as dynamics;
pub use coop_log as log;
pub use coop_plot as plot;
pub use coop_sim as sim;
pub use coop_system as system;
