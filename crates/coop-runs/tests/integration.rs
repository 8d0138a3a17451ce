//! The package's integration tests as one test binary (README, Development): a binary per
//! file would compile and link the library's generic code once per file. Each file is a module;
//! `cargo test -p coop-runs --test integration <file>::` runs one file's tests.
//! A new test file is added here (tests/test_targets.rs at the repository root checks that
//! every file under tests/ is compiled).
mod common;
mod contact;
mod distribution;
mod drop;
mod failures;
mod foxglove_urdf;
mod fuzz_scenario;
mod fuzz_sweep;
mod grasp_events;
mod joint_limits;
mod overrides;
mod paper_case;
mod plants;
mod posture;
mod registry;
mod ring;
mod sensor_faults;
mod snapshot;
mod soft_finger;
mod spatial;
mod step_api;
mod sweep;
mod sweep_reliability;
mod user_controller;
mod validation;
