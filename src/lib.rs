//! coop: cooperative control of several robot arms that hold and carry one object.
//!
//! This facade re-exports the workspace crates:
//! - [`dynamics`]: URDF chains and rigid-body algorithms (FK, Jacobians, RNEA, CRBA, Coriolis, ABA).
//! - [`system`]: objects, grasps, task-space arm models and the coupled object-space model.
//! - [`control`]: FTISMC with finite-time backstepping and the FTDO, PD+G and CTC baselines.
//! - [`sim`]: scenario files (coop-scenario), plants, integrators and the simulation loop
//!   (coop-sim), whole runs with their MCAP logs, sweeps and feasibility checks (coop-runs), under
//!   one path.
//! - [`log`]: MCAP logging and reading.
//! - [`plot`]: figures (PNG, SVG) of runs read back from their MCAP logs.

pub use coop_control as control;
pub use coop_dynamics as dynamics;
pub use coop_log as log;
pub use coop_plot as plot;
pub use coop_system as system;

/// Scenario files (coop-scenario), plants, integrators and the simulation loop (coop-sim), and
/// whole runs with their MCAP logs, `--from` inputs, feasibility checks, sweeps and generated rings
/// (coop-runs): every public item of the three crates under one path (`coop::sim::Scenario`,
/// `coop::sim::Simulation`, `coop::sim::run_scenario`, …).
pub mod sim {
    pub use coop_runs::*;
    pub use coop_scenario::*;
    pub use coop_sim::*;

    /// coop-sim's typed scenario sections with coop-scenario's loading options beside them, at
    /// the path they had before the split (`coop::sim::scenario::LoadOptions`).
    pub mod scenario {
        pub use coop_scenario::file::{LoggingSpecFile, SimulationSpecFile};
        pub use coop_scenario::{normalize, LoadOptions, Override, Relocation, Scenario};
        pub use coop_sim::scenario::*;
    }
}
