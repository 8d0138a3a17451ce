//! The package's integration tests as one test binary (README, Development): a binary per
//! file would compile and link the library's generic code once per file. Each file is a module;
//! `cargo test -p coop --test integration <file>::` runs one file's tests.
//! A new test file is added here (tests/test_targets.rs at the repository root checks that
//! every file under tests/ is compiled).
mod beyond_redundant;
mod beyond_spatial;
mod beyond_three_arm;
mod dynamics_two_link;
mod function_length;
mod module_cycles;
mod test_targets;
mod walkthrough;
mod walkthrough_spatial;
