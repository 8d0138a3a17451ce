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

/// An empty scratch folder `coop-<name>` under cargo's folder for integration-test files (what a
/// previous run left there is removed first).
pub fn fresh_dir(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("coop-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A finished command's stdout, then its stderr, as text.
pub fn all_text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `$COOP_PYTHON` (or python3) with the official `mcap` package; None (skipped, said on stderr)
/// without it, a failure when `CI=true`.
pub fn python_with_mcap() -> Option<String> {
    let py = std::env::var("COOP_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let ok = Command::new(&py)
        .args(["-c", "import mcap"])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return Some(py);
    }
    let msg = format!("the Python `mcap` package is not importable with {py}; install .ci/requirements.txt or set COOP_PYTHON");
    assert!(
        std::env::var("CI").map_or(true, |v| v != "true"),
        "CI=true: {msg}"
    );
    eprintln!("skipping the official reader's half: {msg}");
    None
}

/// The repository root (robots/, examples/, objects/).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The layout.json beside a run log: every plotted path names a number field of a message on its
/// topic, and the panels cover each arm's joints; returns the number of paths.
pub fn check_layout(run_dir: &std::path::Path) -> usize {
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("layout.json")).unwrap())
            .unwrap();
    let log = coop_log::read(run_dir.join("run.mcap")).unwrap();
    let mut n = 0;
    for (id, panel) in layout["configById"].as_object().unwrap() {
        for p in panel["paths"].as_array().into_iter().flatten() {
            let path = p["value"].as_str().unwrap();
            let (topic, field) = path.split_once('.').unwrap();
            let msgs = log
                .messages(topic)
                .unwrap_or_else(|e| panic!("{id}: {path}: {e}"));
            let first = &msgs
                .first()
                .unwrap_or_else(|| panic!("{path}: no message"))
                .value;
            let v = field.split('.').try_fold(first, |v, k| v.get(k));
            assert!(
                v.is_some_and(|v| v.is_number()),
                "{id}: {path} is not a number field"
            );
            n += 1;
        }
    }
    for c in log.channels() {
        if c.topic.ends_with("/joint_state") {
            for j in c.metadata["joints"].split(',') {
                let want = format!("{}.effort.{j}", c.topic);
                assert!(
                    layout["configById"]["Plot!torques"]["paths"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .any(|p| p["value"] == want.as_str()),
                    "{want} not plotted"
                );
            }
        }
    }
    n
}

/// The samples a complete run of `duration` s logs at `rate` Hz when the duration is a whole
/// number of log periods (docs/mcap.md): t = 0, 1/rate, … up to T, both ends included.
pub fn logged_samples(duration: f64, rate: f64) -> u64 {
    (duration * rate).round() as u64 + 1
}

/// A scenario file `dir/<name>.toml` that includes `examples/<example>/common.toml`, named `name`,
/// running `controller` (or the example's default) for `duration` s.
pub fn short_scenario(
    dir: &std::path::Path,
    name: &str,
    example: &str,
    controller: Option<&str>,
    duration: f64,
) -> PathBuf {
    let common = repo().join("examples").join(example).join("common.toml");
    let controller = controller.map_or(String::new(), |c| format!("controller = \"{c}\"\n"));
    let text = format!(
        "include = {:?}\nname = \"{name}\"\n{controller}[simulation]\nduration = {duration:?}\n",
        common.display().to_string()
    );
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}
