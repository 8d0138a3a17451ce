//! coop-sim: the typed scenario, plants, integrators, disturbances, faults, the simulation loop and its
//! metrics.
//!
//! - [`Simulation`]: a scenario's plant and controller, stepped by the caller, with [`Sink`]s for
//!   traces ([`TraceSink`]) and the user's own (coop-runs adds the MCAP log and `run_scenario`,
//!   the whole run as `coop run` does it).
//! - [`CooperativeController`]: the controller alone — measured joints in, joint torques out —
//!   for a robot's loop or another simulator.
//! - [`setup`]: what every run builds from a scenario (chains, objects, the nominal model, the
//!   start state).
//! - [`scenario`]: the typed, resolved scenario ([`ScenarioSpec`]; coop-scenario reads the TOML
//!   files into it).
//! - [`integrator`]: fixed-step RK4 (substeps per control period, zero-order hold on the joint
//!   torques) and adaptive Dormand–Prince 5(4), allocation-free per step.
//! - [`disturbance`]: the environment wrench F_d(t) (constants, sinusoids, steps, seeded noise).
//! - [`distribution`]: the `[distribution]` section, pseudo-inverse or the per-step conic program.
//! - [`faults`]: actuator effectiveness loss / lock-in-place, torque limits, sensor noise.
//! - [`rng`]: counter-based deterministic random numbers.
//! - [`validate`]: scenario validation shared by the loader, the setup, `coop check` and `coop run`.

// Numerical kernels index several equally long buffers in one loop; iterator chains hide that.
#![allow(clippy::needless_range_loop)]

mod check;
pub mod controllers;
pub mod cooperative;
pub mod distribution;
pub mod disturbance;
mod error;
pub mod faults;
pub mod grasp_events;
pub mod hold;
pub mod integrator;
pub mod joint;
pub mod metrics;
pub mod plant;
pub mod pose;
pub mod rng;
pub mod scenario;
pub mod setup;
pub mod simulation;
pub mod validate;

pub use controllers::{controller_kinds, register_controller, ControllerKind};
pub use cooperative::CooperativeController;
pub use error::{ScenarioError, SimError};
pub use joint::{JointController, Measurement};
pub use metrics::{Event, EventKind, Summary};

pub use scenario::{log_interval, LoadRecord, ScenarioSpec};
pub use simulation::{AsAny, SimState, Simulation, Sink, SinkId, StepView, Trace, TraceSink};
