//! An interrupted `coop run` keeps its log (docs/reliability.md):
//! - SIGINT / SIGTERM: the run stops at its next control step, finishes run.mcap (summary section,
//!   indexes) and writes summary.json with ok = false, reason "interrupted"; exit status 130 / 143.
//! - SIGKILL: the file up to the last complete record reads in the official Python reader's
//!   streaming mode (only a clean end of file at the cut), and `coop log recover` rewrites it as a
//!   valid indexed file that this crate's reader and the official indexed reader both read.
//!
//! The official reader is `$COOP_PYTHON` or `python3` with the `mcap` package
//! (.ci/requirements.txt); without it the Python half is skipped with a message, and FAILS when
//! `CI=true`.
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::common;
use common::{coop, repo, short_scenario};

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir(&format!("interrupt-{name}"))
}

/// Starts a 10-minute `coop run` (the dual two-link CTC) writing to `dir/out`; returns once its
/// run.mcap holds at least `bytes`.
fn start_long_run(dir: &Path, bytes: u64) -> (Child, PathBuf) {
    let p = short_scenario(dir, "long", "dual_two_link", Some("ctc"), 600.0);
    let out = dir.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_coop"))
        .args(["run", &p.display().to_string(), "--quiet", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let log = out.join("run.mcap");
    let t0 = Instant::now();
    while std::fs::metadata(&log).map_or(0, |m| m.len()) < bytes {
        assert!(
            t0.elapsed() < Duration::from_secs(180),
            "run.mcap did not reach {bytes} bytes"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    (child, out)
}

fn pose_messages(log: &coop_log::LogFile) -> u64 {
    log.message_counts()
        .get("/object/pose")
        .copied()
        .unwrap_or(0)
}

fn send(child: &Child, signal: i32) {
    // SAFETY: kill(2) on the child this test spawned and still owns (not yet waited for).
    let rc = unsafe { libc::kill(child.id() as i32, signal) };
    assert_eq!(rc, 0, "kill failed");
}

/// The official reader's full check (summary, indexes, linear read), crates/coop-log/tests.
fn python_full_check(py: &str, file: &Path) -> serde_json::Value {
    let script = repo().join("crates/coop-log/tests/mcap_python_check.py");
    let o = Command::new(py).arg(script).arg(file).output().unwrap();
    assert!(
        o.status.success(),
        "official reader rejects {}: {}",
        file.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

/// The official reader's streaming mode over a cut file: every record up to the cut reads, and
/// the only exception is a clean end of file there. Returns the messages read.
fn python_stream_prefix(py: &str, file: &Path) -> u64 {
    let code = r#"
import sys
from mcap.stream_reader import StreamReader
from mcap.exceptions import EndOfFile
from mcap.records import Message
n = 0
try:
    for r in StreamReader(open(sys.argv[1], "rb")).records:
        if isinstance(r, Message):
            n += 1
except EndOfFile:
    pass
print(n)
"#;
    let o = Command::new(py)
        .args(["-c", code])
        .arg(file)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "the streaming reader fails on the cut file: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).trim().parse().unwrap()
}

fn interrupted_run_finishes_its_log(signal: i32, status: i32) {
    let dir = tmp(&format!("sig{signal}"));
    let (child, out) = start_long_run(&dir, 1);
    std::thread::sleep(Duration::from_millis(500));
    send(&child, signal);
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(status), "{stderr}");
    assert!(stderr.contains("interrupted by signal"), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["ok"], false);
    assert_eq!(summary["reason"], "interrupted");
    let t = summary["duration_s"].as_f64().unwrap();
    assert!(t > 0.0 && t < 600.0, "stopped at {t}");
    // The log is complete: summary section found, the embedded summary says the same.
    let log = coop_log::read(out.join("run.mcap")).unwrap();
    assert!(log.is_complete(), "run.mcap has no summary section");
    assert!(pose_messages(&log) > 0);
    if let Some(py) = common::python_with_mcap() {
        let report = python_full_check(&py, &out.join("run.mcap"));
        assert!(report["message_count"].as_u64().unwrap() > 0, "{report}");
    }
}

#[test]
fn sigint_finishes_the_log_and_exits_130() {
    interrupted_run_finishes_its_log(libc::SIGINT, 130);
}

#[test]
fn sigterm_finishes_the_log_and_exits_143() {
    interrupted_run_finishes_its_log(libc::SIGTERM, 143);
}

#[test]
fn sigkill_leaves_a_readable_prefix_that_recover_makes_whole() {
    let dir = tmp("kill");
    // Several chunks on disk (each ~1 MiB of JSON, zstd-compressed).
    let (mut child, out) = start_long_run(&dir, 600_000);
    send(&child, libc::SIGKILL);
    let _ = child.wait().unwrap();
    let cut = out.join("run.mcap");
    assert!(!out.join("summary.json").exists());
    // This crate's reader reads what is there (a linear scan: no summary section).
    let partial = coop_log::read(&cut).unwrap();
    assert!(partial.is_truncated());
    let before = pose_messages(&partial);
    assert!(before > 0, "no complete chunk in the cut file");
    let streamed = common::python_with_mcap().map(|py| python_stream_prefix(&py, &cut));
    // coop log recover: a valid indexed file with every message of the complete chunks.
    let fixed = out.join("fixed.mcap");
    let o = coop(&[
        "log",
        "recover",
        &cut.display().to_string(),
        "--out",
        &fixed.display().to_string(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("cut short"), "{text}");
    let log = coop_log::read(&fixed).unwrap();
    assert!(
        log.is_complete(),
        "the recovered file has no summary section"
    );
    assert_eq!(pose_messages(&log), before);
    assert!(log.attachments().iter().any(|a| a.name.ends_with(".urdf")));
    if let (Some(py), Some(streamed)) = (common::python_with_mcap(), streamed) {
        let report = python_full_check(&py, &fixed);
        assert_eq!(
            report["message_count"].as_u64().unwrap(),
            streamed,
            "{report}"
        );
    }
}
