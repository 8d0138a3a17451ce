//! `coop run`, run as a user would: the files it writes and the errors it prints.
use std::path::{Path, PathBuf};

use crate::common;
use common::{coop, repo};

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir(&format!("cli-run-{name}"))
}

/// A 0.5-s scenario including the dual_two_link example's common part.
fn scenario(dir: &Path) -> PathBuf {
    common::short_scenario(dir, "cli", "dual_two_link", None, 0.5)
}

fn counts(mcap: &Path) -> std::collections::BTreeMap<String, u64> {
    let log = coop_log::read(mcap).unwrap();
    assert!(log.is_complete());
    // In one file a schema name stands for one schema.
    let mut by_name = std::collections::BTreeMap::new();
    for c in log.channels() {
        if let Some(prev) = by_name.insert(c.schema_name.clone(), c.schema.clone()) {
            assert_eq!(prev, c.schema, "schema `{}` defined twice", c.schema_name);
        }
    }
    log.message_counts()
}

#[test]
fn coop_run_writes_mcap_and_summary() {
    let dir = tmp("ok");
    let s = scenario(&dir);
    let out = dir.join("out");
    let o = coop(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--controller",
        "ctc",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["controller"], "ctc");
    assert_eq!(summary["ok"], true);
    assert_eq!(summary["control_steps"], 500);
    let c = counts(&out.join("run.mcap"));
    assert_eq!(
        c["/object/pose"],
        common::logged_samples(0.5, 100.0),
        "0.5 s at 100 Hz, 0 to 0.5 s"
    );
    // The log is self-contained: every input file attached, and the summary inside it is the
    // summary on disk (message count included).
    let log = coop_log::read(out.join("run.mcap")).unwrap();
    let names: Vec<&str> = log.attachments().iter().map(|a| a.name.as_str()).collect();
    for f in [
        "cli.toml",
        "common.toml",
        "object.toml",
        "two_link.urdf",
        "summary.json",
    ] {
        assert!(names.contains(&f), "{f} not attached: {names:?}");
    }
    let embedded: serde_json::Value =
        serde_json::from_slice(&log.attachment("summary.json").unwrap().data).unwrap();
    assert_eq!(embedded, summary);
    assert_eq!(embedded["mcap_messages"], c.values().sum::<u64>());
    assert!(common::check_layout(&out) > 20);
    assert!(!c.contains_key("/observer/theta"), "CTC runs no observer");
    // With an observer, both observer channels are there.
    let out2 = dir.join("out-ftismc");
    let o = coop(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
        "--controller",
        "ftismc_tuned",
        "--log-rate",
        "20",
        "--quiet",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(printed["controller"], "ftismc_tuned");
    let c = counts(&out2.join("run.mcap"));
    let n = common::logged_samples(0.5, 20.0);
    assert_eq!(c["/observer/theta"], n, "0.5 s at 20 Hz: {c:?}");
    assert_eq!(c["/observer/theta_lumped"], n);
    assert_eq!(c["/control/sigma"], n);
}

#[test]
fn coop_run_reports_bad_files() {
    let d = tmp("bad");
    let p = d.join("bad.toml");
    std::fs::write(&p, "nonsense = 1\n").unwrap();
    let o = coop(&["run", p.to_str().unwrap(), "--quiet"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("bad.toml:1:1") && e.contains("unknown field `nonsense`"),
        "{e}"
    );
}

/// Every summary field but the timing and output ones.
fn physics(mut v: serde_json::Value) -> serde_json::Value {
    let m = v.as_object_mut().unwrap();
    for k in ["wall_time_s", "realtime_factor", "mcap", "mcap_messages"] {
        m.remove(k);
    }
    v
}

#[test]
fn coop_run_json_is_the_stepped_simulation() {
    // The whole 60-s runs of the paper case: `coop run --json` prints what stepping
    // coop_sim::Simulation by hand gives, field for field.
    for controller in ["ctc", "pd_g", "ftismc_tuned"] {
        let file = repo().join(format!("examples/dual_two_link/{controller}.toml"));
        let out = tmp(&format!("json-{controller}"));
        let o = coop(&[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--log-rate",
            "0",
            "--quiet",
            "--json",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let printed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let s = coop_scenario::Scenario::load(&file, None).unwrap();
        let mut sim = coop_sim::Simulation::new(&s).unwrap();
        while !sim.finished() {
            sim.step().unwrap();
        }
        let stepped = serde_json::to_value(sim.summary()).unwrap();
        assert_eq!(physics(printed), physics(stepped), "{controller}");
    }
}

/// Runs do not overwrite each other: the default directory is runs/<scenario>/<controller>, and a
/// directory that holds a previous run is refused (naming it) unless `--force`.
#[test]
fn coop_run_keeps_previous_runs() {
    let dir = tmp("keep");
    let s = scenario(&dir);
    let s = s.to_str().unwrap();
    let in_dir = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_coop"))
            .args(args)
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    for controller in ["ctc", "pd_g"] {
        let o = in_dir(&[
            "run",
            s,
            "--controller",
            controller,
            "--quiet",
            "--log-rate",
            "0",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for controller in ["ctc", "pd_g"] {
        let p = dir.join("runs/cli").join(controller).join("summary.json");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(v["controller"], controller, "{}", p.display());
    }
    // Again into ctc's directory: refused, the first run left as it was.
    let summary = dir.join("runs/cli/ctc/summary.json");
    let before = std::fs::read(&summary).unwrap();
    let o = in_dir(&[
        "run",
        s,
        "--controller",
        "ctc",
        "--quiet",
        "--log-rate",
        "0",
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("holds a previous run (summary.json)") && e.contains("--force"),
        "{e}"
    );
    assert_eq!(std::fs::read(&summary).unwrap(), before);
    // With --force it is replaced.
    let o = in_dir(&["run", s, "--controller", "ctc", "--quiet", "--force"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.join("runs/cli/ctc/run.mcap").exists());
}

/// `--log-rate` the control rate cannot honour runs, with a warning that says the rate logged.
#[test]
fn coop_run_warns_of_a_log_rate_it_cannot_honour() {
    let dir = tmp("rate-warn");
    let s = scenario(&dir);
    let out = dir.join("out");
    let args = [
        "run",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    let o = coop(&[&args[..], &["--log-rate", "333"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("warning: logging.rate 333 Hz is logged at 333.333333 Hz"),
        "{e}"
    );
    let c = counts(&out.join("run.mcap"));
    // Steps 0, 3, …, 498 (⌈500 / 3⌉ of them) and the final state at 0.5 s.
    assert_eq!(
        c["/object/pose"],
        500u64.div_ceil(3) + 1,
        "0.5 s, every 3rd of 500 steps and T: {c:?}"
    );
    let o = coop(&[&args[..], &["--log-rate", "250", "--force"]].concat());
    assert!(o.status.success());
    assert!(!String::from_utf8_lossy(&o.stderr).contains("warning"));
}

/// `--set KEY=VALUE` overrides a key after the includes, checked as the file's key is: a typo
/// names the key, a wrong type is refused, and `coop check` takes the same flags.
#[test]
fn coop_run_set_overrides_keys_as_the_file_would() {
    let d = tmp("set");
    let file = repo().join("examples/dual_two_link/ctc.toml");
    let f = file.to_str().unwrap();
    let out = d.join("run");
    let o = coop(&[
        "run",
        f,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--json",
        "--log-rate",
        "0",
        "--set",
        "simulation.duration=0.25",
        "--set",
        "controllers.ctc.kp=20",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["duration_s"], 0.25);
    assert_eq!(v["control_steps"], 250);
    assert_eq!(v["gains"]["kp"], 20.0, "{}", v["gains"]);

    for (set, needle) in [
        ("controllers.ctc.kpp=20", "kpp"),
        ("simulation.duraton=1", "duraton"),
        ("simulation.duration=long", "simulation.duration"),
        ("nokey", "expected KEY=VALUE"),
    ] {
        let run = ["run", f, "--set", set, "--out", out.to_str().unwrap()];
        for args in [&run[..], &["check", f, "--set", set][..]] {
            let o = coop(args);
            let cmd = args[0];
            assert!(!o.status.success(), "{cmd} --set {set}");
            let e = String::from_utf8_lossy(&o.stderr);
            assert!(
                e.contains(&format!("--set {set}")) && e.contains(needle),
                "{cmd} --set {set}: {e}"
            );
        }
    }
    let o = coop(&["check", f, "--set", "simulation.duration=2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
