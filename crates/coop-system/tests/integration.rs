//! The package's integration tests as one test binary (README, Development): a binary per
//! file would compile and link the library's generic code once per file. Each file is a module;
//! `cargo test -p coop-system --test integration <file>::` runs one file's tests.
//! A new test file is added here (tests/test_targets.rs at the repository root checks that
//! every file under tests/ is compiled).
mod common;
mod coupled;
mod errors;
mod holding;
mod plant;
mod qp_distribution;
mod robust_cones;
mod wrench_qp;
