//! Compiles and exercises coop-cli's `cmd_run` module (`coop run`) from here.
#[path = "../../coop-cli/src/cmd_run.rs"]
#[allow(dead_code)]
mod cmd_run;
mod common;

#[test]
fn coop_run_writes_mcap_and_summary() {
    let (s, dir) = common::scenario("cli", "[simulation]\nduration = 0.5\n", None);
    let out = dir.join("out");
    let args = cmd_run::RunArgs {
        scenario: s.path.clone(),
        out: Some(out.clone()),
        controller: Some("ctc".into()),
        log_rate: None,
        quiet: true,
        json: false,
    };
    cmd_run::run(args).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["controller"], "ctc");
    assert_eq!(summary["ok"], true);
    assert_eq!(summary["control_steps"], 500);
    let log = coop_log::read(out.join("run.mcap")).unwrap();
    assert!(log.is_complete());
    assert_eq!(log.message_counts()["/object/pose"], 50, "0.5 s at 100 Hz");
    assert!(
        !log.message_counts().contains_key("/observer/theta"),
        "CTC runs no observer"
    );
    // With an observer, both observer channels are there.
    let out2 = dir.join("out-ftismc");
    let args = cmd_run::RunArgs {
        scenario: s.path.clone(),
        out: Some(out2.clone()),
        controller: Some("ftismc_tuned".into()),
        log_rate: Some(20.0),
        quiet: true,
        json: true,
    };
    cmd_run::run(args).unwrap();
    let counts = coop_log::read(out2.join("run.mcap"))
        .unwrap()
        .message_counts();
    assert_eq!(counts["/observer/theta"], 10, "0.5 s at 20 Hz: {counts:?}");
    assert_eq!(counts[coop_sim::run::LUMPED_TOPIC], 10);
    assert_eq!(counts["/control/sigma"], 10);
}

#[test]
fn coop_run_reports_bad_files() {
    let d = common::tmp("cli-bad");
    let p = d.join("bad.toml");
    std::fs::write(&p, "nonsense = 1\n").unwrap();
    let args = cmd_run::RunArgs {
        scenario: p,
        out: None,
        controller: None,
        log_rate: None,
        quiet: true,
        json: false,
    };
    let e = cmd_run::run(args).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml:1:1") && e.contains("unknown field `nonsense`"),
        "{e}"
    );
}
