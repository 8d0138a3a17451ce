//! Helpers: scenario files that include the shipped example's common part.
#![allow(dead_code)]
use std::path::{Path, PathBuf};

use coop_runs::{run_scenario, RunOptions, RunOutcome};
use coop_scenario::{LoadOptions, Override, Scenario};
use coop_sim::{ScenarioError, SimError};

/// What a user controller's methods return (`coop_sim::JointController`).
pub type UserResult<T = ()> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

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

/// Loads `file` with the entry `controller` (None: the file's) and the overrides `sets`
/// (`KEY=VALUE` texts, as `coop run --set` takes them).
pub fn load_with_sets(
    file: &Path,
    controller: Option<&str>,
    sets: &[impl AsRef<str>],
) -> Result<Scenario, ScenarioError> {
    let sets: Vec<Override> = sets
        .iter()
        .map(|s| Override::parse(s.as_ref()).unwrap())
        .collect();
    let options = LoadOptions {
        controller,
        sets: &sets,
        relocate: None,
    };
    Scenario::load_with(file, &options)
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

/// Runs `s` with the default sinks and keeps the trace of the control steps.
pub fn run_traced(s: &Scenario) -> Result<RunOutcome, SimError> {
    run_scenario(
        s,
        RunOptions {
            keep_trace: true,
            ..RunOptions::default()
        },
    )
}

/// The traces of two runs that must both have ended ok (taken out of the outcomes).
pub fn ok_traces(a: &mut RunOutcome, b: &mut RunOutcome) -> (coop_sim::Trace, coop_sim::Trace) {
    assert!(
        a.summary.ok && b.summary.ok,
        "{:?} {:?}",
        a.summary.reason,
        b.summary.reason
    );
    (a.trace.take().unwrap(), b.trace.take().unwrap())
}

/// An `[[arms]]` table of the dual two-link layout: arm `name` (grasp of the same name) from the
/// URDF `urdf` (base_link → tool), its base at x = `base_x` on the x axis, starting at `joints`,
/// with `extra` lines (a posture task, …).
pub fn two_link_arm(name: &str, urdf: &str, base_x: f64, joints: &str, extra: &str) -> String {
    format!(
        "[[arms]]\nname = \"{name}\"\nurdf = {urdf:?}\nbase_link = \"base_link\"\ntip_link = \"tool\"\n\
         base_position = [{base_x:?}, 0.0, 0.0]\ngrasp = \"{name}\"\ninitial_joints = {joints}\n{extra}\n"
    )
}
