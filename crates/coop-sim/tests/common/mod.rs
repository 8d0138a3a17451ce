//! Helpers: scenario files that include the shipped example's common part.
#![allow(dead_code)]
use std::path::{Path, PathBuf};

use coop_sim::Scenario;

/// The example directory.
pub fn example_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/dual_two_link")
}

/// A fresh temporary directory, distinct for every call (the tests of all files run in one
/// process, so two files may use the same name).
pub fn tmp(name: &str) -> PathBuf {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("coop-sim-test-{n}-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `body` after an include of the example's common.toml and loads it.
pub fn scenario(name: &str, body: &str, controller: Option<&str>) -> (Scenario, PathBuf) {
    let d = tmp(name);
    let common = example_dir().join("common.toml");
    let text = format!(
        "include = {:?}\nname = {name:?}\n{body}\n",
        common.display().to_string()
    );
    let p = d.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    (Scenario::load(&p, controller).unwrap(), d)
}
