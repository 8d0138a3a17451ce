//! `coop run --from RUN.mcap`: the scenario attached to a log runs again and reproduces its
//! summary; logs that cannot be re-run are refused, naming the file and what is missing.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::common;
use common::coop;

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir(&format!("cli-rerun-{name}"))
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The summary fields a re-run changes: the timing and the paths (docs/cli.md).
const DIFFER: [&str; 4] = ["wall_time_s", "realtime_factor", "scenario_file", "mcap"];

fn without_differing(mut v: serde_json::Value) -> serde_json::Value {
    let m = v.as_object_mut().unwrap();
    for k in DIFFER {
        assert!(m.remove(k).is_some(), "{k}");
    }
    v
}

fn run_ok(args: &[&str]) {
    let o = coop(args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn from_reproduces_the_summary_with_includes_objects_and_overrides() {
    let dir = tmp("ok");
    // A scenario that includes the example's common part (by an absolute path through `..`),
    // which names its object file and URDFs relative to itself.
    let s = common::short_scenario(&dir, "re", "dual_two_link", None, 0.3);
    let first = dir.join("first");
    run_ok(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        first.to_str().unwrap(),
        "--controller",
        "ftismc_tuned",
        "--set",
        "controllers.ftismc_tuned.lambda=2.0",
        "--set",
        "disturbance.sinusoids=[{ amplitude = [0.3, 0.1, 0.0], omega = 2.0, phase = [0.0, 0.5, 0.0] }]",
        "--log-rate",
        "50",
        "--quiet",
    ]);
    let log = first.join("run.mcap");
    // Default output: `rerun` beside the log.
    run_ok(&["run", "--from", log.to_str().unwrap(), "--quiet"]);
    let again = first.join("rerun");
    let (a, b) = (summary(&first), summary(&again));
    assert_eq!(a["ok"], true, "{a}");
    for k in DIFFER
        .iter()
        .filter(|k| k.ends_with("_file") || **k == "mcap")
    {
        assert_ne!(a[k], b[k], "{k} names the new run's files");
    }
    assert_eq!(without_differing(a.clone()), without_differing(b.clone()));
    assert_eq!(b["mcap_messages"], a["mcap_messages"], "the log rate too");
    // Every input was extracted inside the output directory, and only there.
    let inputs = again.join("inputs");
    let mut found = Vec::new();
    for e in walk(&inputs) {
        found.push(e.file_name().unwrap().to_string_lossy().into_owned());
    }
    found.sort();
    assert_eq!(
        found,
        ["common.toml", "object.toml", "re.toml", "two_link.urdf"]
    );
    assert!(b["scenario_file"]
        .as_str()
        .unwrap()
        .starts_with(inputs.to_str().unwrap()));
    // The re-run records the same options, so it can be re-run in turn.
    let meta = |p: &Path| {
        coop_log::read(p)
            .unwrap()
            .metadata_named("inputs")
            .unwrap()
            .values
            .clone()
    };
    let (ma, mb) = (meta(&log), meta(&again.join("run.mcap")));
    assert_eq!(ma["sets"], mb["sets"]);
    assert_eq!(ma["controller"], "ftismc_tuned");
    assert_eq!(mb["controller"], "ftismc_tuned");
    // A second re-run into the same place is refused without --force, replaced with it.
    let o = coop(&["run", "--from", log.to_str().unwrap(), "--quiet"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("holds a previous run") && e.contains("--force"),
        "{e}"
    );
    run_ok(&["run", "--from", log.to_str().unwrap(), "--quiet", "--force"]);
    assert_eq!(
        without_differing(summary(&again)),
        without_differing(a.clone())
    );
    // The command line's options apply on top of the recorded ones.
    let other = dir.join("other");
    run_ok(&[
        "run",
        "--from",
        log.to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
        "--set",
        "controllers.ftismc_tuned.lambda=3.0",
        "--quiet",
    ]);
    let c = summary(&other);
    assert_eq!(c["control_steps"], a["control_steps"]);
    assert_ne!(c["rms_error"], a["rms_error"], "lambda = 3 is another run");
}

/// Every file under `d`.
fn walk(d: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// A log holding `attachments` and, when given, the `inputs` metadata record `meta`.
fn crafted(path: &Path, attachments: &[(&str, &str)], meta: Option<&[(String, String)]>) {
    let mut l = coop_log::Logger::create(path).unwrap();
    for (name, text) in attachments {
        l.attach(name, "application/toml", text.as_bytes()).unwrap();
    }
    if let Some(m) = meta {
        let values: BTreeMap<String, String> = m.iter().cloned().collect();
        l.add_metadata("inputs", &values).unwrap();
    }
    l.finish().unwrap();
}

/// Metadata pairs, owned.
fn pairs(p: &[(&str, &str)]) -> Vec<(String, String)> {
    p.iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// The `inputs` record of a log whose scenario `name` was read from `path`, with no overrides.
fn inputs(name: &str, path: &str) -> Vec<(String, String)> {
    pairs(&[
        ("scenario", name),
        (&format!("file:{name}"), path),
        ("sets", "[]"),
    ])
}

/// `coop run --from log --out out` fails, without a panic, with an error naming `log` and
/// holding `what`.
fn refused(log: &Path, out: &Path, what: &str) {
    let o = coop(&[
        "run",
        "--from",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(
        e.contains(log.to_str().unwrap()) && e.contains(what),
        "expected `{what}` naming {}: {e}",
        log.display()
    );
}

#[test]
fn from_refuses_logs_it_cannot_rerun() {
    let dir = tmp("bad");
    let out = dir.join("out");
    // Not there; not an MCAP file.
    refused(&dir.join("none.mcap"), &out, "no such file");
    let text = dir.join("text.mcap");
    std::fs::write(&text, "not a log\n").unwrap();
    refused(&text, &out, "not a readable MCAP log");
    let path_refused = "is not an absolute path without `.` or `..`";
    // Crafted logs: (file, attachments, `inputs` record, what the refusal says).
    type Case<'a> = (
        &'a str,
        Vec<(&'a str, &'a str)>,
        Option<Vec<(String, String)>>,
        &'a str,
    );
    let cases: Vec<Case> = vec![
        // Without the record of its inputs (a log of an older coop, or another tool's).
        (
            "old",
            vec![("s.toml", "name = \"s\"\n")],
            None,
            "no `inputs` metadata record",
        ),
        // The record names a scenario that is not attached, or none; it lacks the overrides.
        (
            "missing",
            vec![],
            Some(inputs("s.toml", "/x/s.toml")),
            "`s.toml` is listed in `inputs` but not attached",
        ),
        (
            "noscenario",
            vec![("s.toml", "")],
            Some(pairs(&[("file:s.toml", "/x/s.toml")])),
            "names no `scenario` file",
        ),
        (
            "nosets",
            vec![("s.toml", "")],
            Some(pairs(&[
                ("scenario", "s.toml"),
                ("file:s.toml", "/x/s.toml"),
            ])),
            "has no `sets` key",
        ),
        // Names and paths that would write outside the extraction folder.
        (
            "evil-name",
            vec![("../evil.toml", "x")],
            Some(inputs("../evil.toml", "/x/evil.toml")),
            "is not a plain file name",
        ),
        (
            "separator",
            vec![("a/b.toml", "x")],
            Some(inputs("a/b.toml", "/x/a/b.toml")),
            "is not a plain file name",
        ),
        (
            "dotdot",
            vec![("evil.toml", "x")],
            Some(inputs("evil.toml", "/x/../../../evil.toml")),
            path_refused,
        ),
        (
            "relative",
            vec![("evil.toml", "x")],
            Some(inputs("evil.toml", "x/evil.toml")),
            path_refused,
        ),
        (
            "root",
            vec![("evil.toml", "x")],
            Some(inputs("evil.toml", "/")),
            path_refused,
        ),
    ];
    for (file, attachments, meta, what) in &cases {
        let log = dir.join(format!("{file}.mcap"));
        crafted(&log, attachments, meta.as_deref());
        refused(&log, &out, what);
    }
    assert!(!out.exists(), "nothing was written");
    assert!(!dir.join("evil.toml").exists());
    // A scenario that reads a file the log does not hold.
    let outside = dir.join("outside.mcap");
    let body = format!(
        "include = {:?}\n",
        common::repo()
            .join("examples/dual_two_link/common.toml")
            .display()
            .to_string()
    );
    crafted(
        &outside,
        &[("s.toml", &body)],
        Some(&inputs("s.toml", "/x/s.toml")),
    );
    refused(&outside, &out, "which is not among the attached inputs");
    assert!(
        !out.join("inputs").exists(),
        "the extracted files are removed again"
    );
    // Refused: writing the re-run over the log it reads.
    let s = common::short_scenario(&dir, "own", "dual_two_link", Some("ctc"), 0.05);
    let own = dir.join("own");
    run_ok(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        own.to_str().unwrap(),
        "--quiet",
    ]);
    let o = coop(&[
        "run",
        "--from",
        own.join("run.mcap").to_str().unwrap(),
        "--out",
        own.to_str().unwrap(),
        "--force",
        "--quiet",
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(e.contains("is the log's own"), "{e}");
    // A scenario file and --from together.
    let o = coop(&["run", s.to_str().unwrap(), "--from", "x.mcap"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot be used with"));
}
