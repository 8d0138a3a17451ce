//! coop-runs: whole runs and studies built on coop-sim's [`coop_sim::Simulation`].
//!
//! - [`run_scenario`]: the whole run as `coop run` does it, with the MCAP log ([`McapSink`]).
//! - [`inputs`]: a run's input files attached to its log, and `coop run --from` extracting them.
//! - [`feasibility`]: what `coop check` reports: a run's setup and a sweep of its reference.
//! - [`ring`]: generated rings of m arms around one object (the scaling benchmark).
//! - [`sweep`]: sweeps and Monte Carlo over scenario keys, in parallel, sharded, resumable.

// Numerical kernels index several equally long buffers in one loop; iterator chains hide that.
#![allow(clippy::needless_range_loop)]

pub mod feasibility;
pub mod inputs;
pub mod mcap_sink;
pub mod ring;
pub mod run;
pub mod sweep;

pub use mcap_sink::{McapSink, CONTROLLER_SIGNALS_TOPIC, LUMPED_TOPIC};
pub use run::{run_scenario, RunOptions, RunOutcome};
