//! coop-sim: scenarios, plants, integrators, disturbances, faults, the run loop and its metrics.
//!
//! - [`Simulation`]: a scenario's plant and controller, stepped by the caller, with [`Sink`]s for
//!   logging ([`McapSink`]), traces ([`TraceSink`]) and the user's own; [`run_scenario`] is the
//!   whole run as `coop run` does it.
//! - [`CooperativeController`]: the controller alone — measured joints in, joint torques out —
//!   for a robot's loop or another simulator.
//! - [`setup`]: what every run builds from a scenario (chains, objects, the nominal model, the
//!   start state).
//! - [`feasibility`]: what `coop check` reports: a run's setup and a sweep of its reference.
//! - [`scenario`]: TOML scenario files with includes and line-accurate errors.
//! - [`integrator`]: fixed-step RK4 (substeps per control period, zero-order hold on the joint
//!   torques) and adaptive Dormand–Prince 5(4), allocation-free per step.
//! - [`disturbance`]: the environment wrench F_d(t) (constants, sinusoids, steps, seeded noise).
//! - [`distribution`]: the `[distribution]` section, pseudo-inverse or the per-step conic program.
//! - [`faults`]: actuator effectiveness loss / lock-in-place, torque limits, sensor noise.
//! - [`rng`]: counter-based deterministic random numbers.
//! - [`validate`]: scenario validation shared by the loader, the setup, `coop check` and `coop run`.
//! - [`ring`]: generated rings of m arms around one object (the scaling benchmark).
//! - [`sweep`]: sweeps and Monte Carlo over scenario keys, in parallel, sharded, resumable.

// Numerical kernels index several equally long buffers in one loop; iterator chains hide that.
#![allow(clippy::needless_range_loop)]

pub mod controllers;
pub mod cooperative;
pub mod distribution;
pub mod disturbance;
mod error;
pub mod faults;
pub mod feasibility;
pub mod inputs;
pub mod integrator;
pub mod joint;
pub mod mcap_sink;
pub mod metrics;
pub mod plant;
pub mod pose;
pub mod ring;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod setup;
pub mod simulation;
pub mod sweep;
pub mod validate;

pub use controllers::{controller_kinds, register_controller, ControllerKind};
pub use cooperative::CooperativeController;
pub use error::{ScenarioError, SimError};
pub use joint::{JointController, Measurement};
pub use mcap_sink::{log_interval, McapSink, CONTROLLER_SIGNALS_TOPIC, LUMPED_TOPIC};
pub use metrics::{Event, EventKind, Summary};
pub use run::{run_scenario, RunOptions, RunOutcome};

pub use scenario::{LoadOptions, LoadRecord, Override, Relocation, Scenario};
pub use simulation::{AsAny, SimState, Simulation, Sink, SinkId, StepView, Trace, TraceSink};
