//! The package's integration tests as one test binary (README, Development). Each file is a
//! module; `cargo test -p coop-scenario --test integration <file>::` runs one file's tests.
//! A new test file is added here (tests/test_targets.rs at the repository root checks that
//! every file under tests/ is compiled).
mod scenario_files;
