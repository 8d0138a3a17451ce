//! What every test of the `coop` binary needs: running it, and the repository root.
#![allow(dead_code)] // each test crate uses its own subset

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `coop` binary built for the tests with `args`.
pub fn coop(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_coop"))
        .args(args)
        .output()
        .expect("run coop")
}

/// The repository root (robots/, examples/, objects/).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}
