//! `coop export RUN.mcap --csv DIR`, run as a user would: one CSV per signal channel, in the
//! channel's field order, with the logged values.
use std::path::PathBuf;

use crate::common;
use common::coop;

#[test]
fn export_writes_one_csv_per_signal_channel() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-export");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = common::short_scenario(&dir, "e", "dual_two_link", Some("ftismc_tuned"), 0.2);
    let run = dir.join("run");
    let o = coop(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mcap = run.join("run.mcap");
    let csv = dir.join("csv");
    let o = coop(&[
        "export",
        mcap.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let listed: Vec<PathBuf> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(PathBuf::from)
        .collect();
    let log = coop_log::read(&mcap).unwrap();
    let signals: Vec<_> = log
        .channels()
        .iter()
        .filter(|c| c.schema_name.starts_with("coop."))
        .collect();
    assert_eq!(listed.len(), signals.len(), "{listed:?}");
    assert!(!listed
        .iter()
        .any(|p| p.ends_with("tf.csv") || p.ends_with("events.csv")));
    // The object pose: header in the channel's order, one row per message, the logged values.
    let text = std::fs::read_to_string(csv.join("object_pose.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,x,y,theta"));
    let rows: Vec<&str> = lines.collect();
    let msgs = log.messages("/object/pose").unwrap();
    assert_eq!(rows.len(), msgs.len());
    assert_eq!(
        rows.len() as u64,
        common::logged_samples(0.2, 100.0),
        "0.2 s at 100 Hz"
    );
    for (row, m) in rows.iter().zip(&msgs) {
        let cells: Vec<f64> = row.split(',').map(|c| c.parse().unwrap()).collect();
        assert_eq!(
            (cells[0] * 1e9).round() as u64,
            m.log_time,
            "t in s, to the ns"
        );
        for (k, name) in ["x", "y", "theta"].iter().enumerate() {
            assert_eq!(cells[k + 1], m.value[name].as_f64().unwrap(), "{name}");
        }
    }
    let joints = std::fs::read_to_string(csv.join("arms_left_joint_state.csv")).unwrap();
    assert!(joints.starts_with(
        "t,position.joint1,position.joint2,velocity.joint1,velocity.joint2,effort.joint1,effort.joint2\n"
    ));
    // A file that is not there: an error naming it.
    let o = coop(&[
        "export",
        "/no/such/run.mcap",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/no/such/run.mcap"));
}
