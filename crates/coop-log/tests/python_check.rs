//! Independent read of a run log with the official Python `mcap` package
//! (tests/mcap_python_check.py): message counts per channel, the summary and its indexes,
//! attachments and metadata must agree with what was written and with this crate's reader.
//!
//! The interpreter is `$COOP_PYTHON` or `python3`. If it cannot `import mcap`, the test FAILS when
//! `CI=true` (CI installs .ci/requirements.txt) and is skipped with a message otherwise.

use std::path::{Path, PathBuf};
use std::process::Command;

use coop_log::{read, topics, LogLevel, LoggerOptions, RunLog};

use crate::common;

fn python() -> String {
    std::env::var("COOP_PYTHON").unwrap_or_else(|_| "python3".to_string())
}

fn mcap_importable(py: &str) -> Result<(), String> {
    match Command::new(py).args(["-c", "import mcap"]).output() {
        Ok(out) if out.status.success() => Ok(()),
        Ok(out) => Err(String::from_utf8_lossy(&out.stderr).trim().to_string()),
        Err(e) => Err(format!("cannot run {py}: {e}")),
    }
}

fn write_run(path: &Path, steps: u64) {
    let layout = common::two_arm_layout();
    // With chunk CRCs, so that the Python reader validates them too.
    let options = LoggerOptions {
        chunk_crcs: true,
        ..LoggerOptions::default()
    };
    let mut log = RunLog::create_with(path, &layout, &options).unwrap();
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/two_link.urdf");
    log.attach_urdf("left.urdf", &urdf).unwrap();
    log.attach_urdf("right.urdf", &urdf).unwrap();
    let mut poses = Vec::new();
    for k in 0..steps {
        common::log_step(&mut log, k, &mut poses);
        let t = k * 1_000_000;
        if k % 1000 == 0 {
            log.event(t, LogLevel::Warning, "checkpoint").unwrap();
        }
    }
    log.summary(&serde_json::json!({"ok": true, "control_steps": steps}))
        .unwrap();
    // No finish(): the drop writes the summary, as after an early return.
}

#[test]
fn official_python_reader_agrees() {
    let py = python();
    if let Err(why) = mcap_importable(&py) {
        let msg = format!(
            "the Python `mcap` package is not importable with {py} ({why}); \
             install it with `{py} -m pip install -r .ci/requirements.txt` or set COOP_PYTHON"
        );
        if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
            panic!("CI=true: {msg}");
        }
        eprintln!("SKIPPED official_python_reader_agrees: {msg}");
        return;
    }
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-log-py");
    std::fs::create_dir_all(&dir).unwrap();
    let path: PathBuf = dir.join("run.mcap");
    let steps = 3000;
    write_run(&path, steps);

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mcap_python_check.py");
    let out = Command::new(&py).arg(&script).arg(&path).output().unwrap();
    assert!(
        out.status.success(),
        "python checker failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["chunk_crcs_checked"], true, "{report}");

    let file = read(&path).unwrap();
    let ours = file.message_counts();
    let theirs = report["counts"].as_object().unwrap();
    assert_eq!(theirs.len(), ours.len(), "channel sets differ: {report}");
    for (topic, n) in &ours {
        assert_eq!(theirs[topic].as_u64(), Some(*n), "{topic}");
        let expected = if topic == topics::EVENTS { 3 } else { steps };
        assert_eq!(*n, expected, "{topic}");
    }
    assert_eq!(report["schemas"][topics::TF], "foxglove.FrameTransforms");
    assert_eq!(report["schemas"][topics::EVENTS], "foxglove.Log");
    assert_eq!(report["schemas"][topics::SCENE], "foxglove.SceneUpdate");
    assert_eq!(
        report["schemas"][topics::CONTROL_WRENCH],
        "coop.ControlWrench"
    );
    assert!(report["chunk_count"].as_u64().unwrap() >= 1);
    let names: Vec<&str> = report["attachments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["left.urdf", "right.urdf", "summary.json"]);
    assert_eq!(report["metadata"]["summary"]["control_steps"], "3000");
    assert!(report["library"].as_str().unwrap().starts_with("coop-log/"));
}
