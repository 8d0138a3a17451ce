//! Sweeps and Monte Carlo: many runs of one scenario with overridden keys (docs/sweeps.md).
//!
//! A sweep file names a scenario, keys set for every run (`[set]`), a grid whose cartesian product
//! gives the grid points (`[grid]`), and random draws (`[random]`: `samples` draws per grid point of
//! `uniform = [a, b]` or `normal = { mean, std }` keys, scalars or vectors). [`Sweep::load`] expands
//! it into [`RunSpec`]s with stable ids (`g<grid point>` or `g<grid point>-s<sample>`, zero-padded so
//! that their string order is the expansion order). A run's random draws are a pure function of the
//! sweep seed, the sample number and the key ([`coop_sim::rng`]), so they do not depend on the number of
//! jobs or on the sharding; sample `s` draws the same values at every grid point (common random
//! numbers: controllers and gains are compared on the same draws).
//!
//! [`run_sweep`] runs the runs of one shard on a rayon pool, writes `runs/<id>/summary.json` for each
//! (atomically: a run counts as done, and is skipped by a restarted sweep, once its summary.json
//! parses) and `results.csv` (or `results.shard-I-of-N.csv`) with one row per run; [`merge()`] joins
//! shards. A run that cannot be set up, fails, diverges or panics is a row with `ok = false` and its
//! reason.
//!
//! The parts, each using only those listed before it: [`error`] (what can go wrong), [`parse`]
//! (the sweep file), [`plan`] (the runs, shards, overrides and the fingerprint), [`results`]
//! (results.csv and sweep.json), `lock` (the output directory's lock), [`execute`] (running the
//! runs) and [`mod@merge`] (joining shards).

pub mod error;
pub mod execute;
mod lock;
pub mod merge;
/// The sweep file's parsing (coop-scenario's, at the path it had here).
pub use coop_scenario::sweep_file as parse;
pub mod plan;
pub mod results;

pub use coop_scenario::sweep_file::{Dist, GridKey, RandomKey, SweepFile};
pub use error::{SweepError, MAX_JOBS, MAX_RUNS};
pub use execute::{
    run_entry, run_entry_interruptible, run_entry_with, run_sweep, ControllerFactory, RunRecord,
    SweepOptions, SweepReport,
};
pub use merge::merge;
pub use plan::{draw, sample_seed, RunSpec, Shard, Sweep};
pub use results::{read_csv, summary_columns, toml_cell, write_csv, RunSummary, LEFT_OUT};
