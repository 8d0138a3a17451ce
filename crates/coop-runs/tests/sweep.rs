//! Sweeps: the file format, results.csv, determinism across jobs and shards, resume, failures.
use crate::common;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use coop_runs::sweep::{
    merge, read_csv, run_sweep, RunRecord, Shard, Sweep, SweepError, SweepOptions,
};

/// The issue's example, made short: 2 controllers × 3 gains × 2 draws = 12 runs of 0.05 s.
fn issue_sweep(dir: &Path) -> PathBuf {
    let ctc = common::example_dir().join("ctc.toml");
    let text = format!(
        r#"scenario = {:?}   # relative to this file (absolute here)
[set]                                             # applied to every run
"simulation.duration" = 0.05
[grid]                                            # the cartesian product of these
controller = ["ctc", "pd_g"]
"controllers.ctc.kp" = [5.0, 10.0, 20.0]
[random]                                          # Monte Carlo: `samples` draws per grid point
samples = 2
seed = 7
"mismatch.object_mass_scale" = {{ uniform = [0.8, 1.5] }}
"object.initial_pose_error" = {{ normal = {{ mean = [0.0, 0.0, 0.0], std = [0.01, 0.01, 0.02] }} }}
"#,
        ctc.display().to_string()
    );
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn opts(jobs: usize) -> SweepOptions<'static> {
    SweepOptions {
        jobs,
        ..SweepOptions::default()
    }
}

/// results.csv with the wall_time_s column blanked.
fn without_wall_time(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let (h, mut rows) = read_csv(path).unwrap();
    let w = h.iter().position(|c| c == "wall_time_s").unwrap();
    for r in &mut rows {
        r[w].clear();
    }
    (h, rows)
}

#[test]
fn the_issue_format_expands_and_runs() {
    let dir = common::tmp("sweep-format");
    let sweep = Sweep::load(issue_sweep(&dir)).unwrap();
    assert_eq!(sweep.runs().len(), 12);
    let runs = sweep.runs();
    let ids: Vec<&str> = runs.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(&ids[..3], ["g0-s0", "g0-s1", "g1-s0"]);
    let mut sorted = ids.clone();
    sorted.sort();
    assert_eq!(sorted, ids, "string order of ids is the expansion order");
    // First grid key slowest; the draws of sample s are the same at every grid point.
    let r = &sweep.runs()[3]; // g1-s1: ctc, kp 10, sample 1
    assert_eq!(r.values[0].1.as_str(), Some("ctc"));
    assert_eq!(r.values[1].1.as_float(), Some(10.0));
    assert_eq!(r.values[2], sweep.runs()[1].values[2]);
    assert_ne!(sweep.runs()[0].values[2], sweep.runs()[1].values[2]);
    let m = r.values[2].1.as_float().unwrap();
    assert!((0.8..=1.5).contains(&m), "{m}");
    assert_eq!(r.values[3].1.items().map(|v| v.len()), Some(3));
    assert_eq!(
        sweep.columns()[..6],
        [
            "run",
            "controller",
            "controllers.ctc.kp",
            "mismatch.object_mass_scale",
            "object.initial_pose_error",
            "seed"
        ]
    );
    let out = dir.join("out");
    let report = run_sweep(&sweep, &out, &opts(2)).unwrap();
    assert_eq!(report.records.len(), 12);
    let (h, rows) = read_csv(&out.join("results.csv")).unwrap();
    assert_eq!(h, sweep.columns());
    assert_eq!(rows.len(), 12);
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    for (row, run) in rows.iter().zip(sweep.runs()) {
        assert_eq!(row[0], run.id);
        assert_eq!(row[col("ok")], "true", "{row:?}");
        assert_eq!(row[col("duration_s")], "0.05");
        assert!(row[col("rms_error_norm_position")].parse::<f64>().unwrap() > 0.0);
        assert!(out
            .join("runs")
            .join(&run.id)
            .join("summary.json")
            .is_file());
        assert!(
            !out.join("runs").join(&run.id).join("run.mcap").exists(),
            "no MCAP without log"
        );
    }
    assert_eq!(rows[0][col("controller_kind")], "ctc");
    assert_eq!(rows[6][col("controller_kind")], "pd_g");
    // The drawn mass scale is what the run simulated (summary `scenario` shows the run used it
    // only indirectly; check the cell round-trips to the draw).
    assert_eq!(
        rows[3][col("mismatch.object_mass_scale")]
            .parse::<f64>()
            .unwrap(),
        sweep.runs()[3].values[2].1.as_float().unwrap()
    );
}

#[test]
fn results_do_not_depend_on_jobs_or_shards() {
    let dir = common::tmp("sweep-determinism");
    let sweep = Sweep::load(issue_sweep(&dir)).unwrap();
    run_sweep(&sweep, &dir.join("j1"), &opts(1)).unwrap();
    run_sweep(&sweep, &dir.join("j2"), &opts(2)).unwrap();
    let j1 = without_wall_time(&dir.join("j1/results.csv"));
    assert_eq!(j1, without_wall_time(&dir.join("j2/results.csv")));
    // Two shards into two directories, merged.
    for i in 0..2 {
        let o = SweepOptions {
            shard: Some(Shard::new(i, 2).unwrap()),
            ..opts(1)
        };
        let rep = run_sweep(&sweep, &dir.join(format!("part{i}")), &o).unwrap();
        assert_eq!(rep.records.len(), 6);
        assert!(rep
            .results
            .unwrap()
            .ends_with(format!("results.shard-{i}-of-2.csv")));
    }
    // A missing part is an error naming it.
    let e = merge(&[dir.join("part0")], &dir.join("merged"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("part 1 of 2"), "{e}");
    let merged = merge(&[dir.join("part1"), dir.join("part0")], &dir.join("merged")).unwrap();
    assert_eq!(j1, without_wall_time(&merged));
    // The wall times are the shards' own: merged rows are the parts' rows, unchanged.
    let (_, parts) = read_csv(&dir.join("part0/results.shard-0-of-2.csv")).unwrap();
    let (_, all) = read_csv(&merged).unwrap();
    assert_eq!(all[0], parts[0]);
    // Another sweep cannot be merged in.
    let other_dir = common::tmp("sweep-determinism-other");
    let text = std::fs::read_to_string(issue_sweep(&other_dir))
        .unwrap()
        .replace("seed = 7", "seed = 8");
    std::fs::write(other_dir.join("sweep.toml"), text).unwrap();
    let other = Sweep::load(other_dir.join("sweep.toml")).unwrap();
    assert_ne!(other.fingerprint, sweep.fingerprint);
    let o = SweepOptions {
        shard: Some(Shard::new(1, 2).unwrap()),
        ..opts(1)
    };
    run_sweep(&other, &other_dir.join("part1"), &o).unwrap();
    let e = merge(
        &[dir.join("part0"), other_dir.join("part1")],
        &dir.join("merged2"),
    )
    .unwrap_err();
    assert!(matches!(e, SweepError::Mismatch { .. }), "{e}");
    // ... nor resumed into a directory of this one.
    let e = run_sweep(&other, &dir.join("j1"), &opts(1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("another sweep"), "{e}");
}

/// A sweep cancelled part-way (as Ctrl-C does) and restarted does only the runs left.
#[test]
fn a_cancelled_sweep_resumes_without_redoing_runs() {
    let dir = common::tmp("sweep-resume");
    let sweep = Sweep::load(issue_sweep(&dir)).unwrap();
    let out = dir.join("out");
    let cancel = AtomicBool::new(false);
    let ran = AtomicUsize::new(0);
    let stop_after_three = |r: &RunRecord| {
        if !r.resumed && ran.fetch_add(1, Ordering::SeqCst) + 1 == 3 {
            cancel.store(true, Ordering::SeqCst);
        }
    };
    let first = run_sweep(
        &sweep,
        &out,
        &SweepOptions {
            cancel: Some(&cancel),
            on_run: Some(&stop_after_three),
            ..opts(1)
        },
    )
    .unwrap();
    assert_eq!(first.records.len(), 3);
    assert_eq!(first.not_run(), 9);
    assert!(first.results.is_none());
    assert!(
        !out.join("results.csv").exists(),
        "no results.csv before every run is done"
    );
    let done: Vec<String> = first.records.iter().map(|r| r.id.clone()).collect();
    let mtime = |id: &str| {
        std::fs::metadata(out.join("runs").join(id).join("summary.json"))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before: Vec<_> = done.iter().map(|id| mtime(id)).collect();
    // A half-written summary (a kill during the write) does not count as done.
    let torn = &sweep.runs()[5].id;
    std::fs::create_dir_all(out.join("runs").join(torn)).unwrap();
    std::fs::write(
        out.join("runs").join(torn).join("summary.json"),
        "{\"ok\": tr",
    )
    .unwrap();
    let started = AtomicUsize::new(usize::MAX);
    let on_start = |done: usize, _todo: usize| started.store(done, Ordering::SeqCst);
    let second = run_sweep(
        &sweep,
        &out,
        &SweepOptions {
            on_start: Some(&on_start),
            ..opts(2)
        },
    )
    .unwrap();
    assert_eq!(started.load(Ordering::SeqCst), 3);
    let resumed: Vec<&str> = second
        .records
        .iter()
        .filter(|r| r.resumed)
        .map(|r| r.id.as_str())
        .collect();
    assert_eq!(resumed, done.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(
        done.iter().map(|id| mtime(id)).collect::<Vec<_>>(),
        before,
        "finished runs not redone"
    );
    assert!(second.records.iter().any(|r| &r.id == torn && !r.resumed));
    let uninterrupted = dir.join("straight");
    run_sweep(&sweep, &uninterrupted, &opts(2)).unwrap();
    assert_eq!(
        without_wall_time(&out.join("results.csv")),
        without_wall_time(&uninterrupted.join("results.csv"))
    );
}

/// A run the scenario rejects or that fails is a row with ok = false and its reason.
#[test]
fn failing_runs_are_rows() {
    let dir = common::tmp("sweep-failures");
    let ctc = common::example_dir().join("ctc.toml");
    let text = format!(
        "scenario = {:?}\n[set]\n\"simulation.duration\" = 0.05\n[grid]\n\"mismatch.object_mass_scale\" = [1.0, -1.0]\n\"arms.left.base_position\" = [[-0.375, 0.0, 0.0], [-5.0, 0.0, 0.0]]\n",
        ctc.display().to_string()
    );
    std::fs::write(dir.join("s.toml"), text).unwrap();
    let sweep = Sweep::load(dir.join("s.toml")).unwrap();
    let rep = run_sweep(&sweep, &dir.join("out"), &opts(2)).unwrap();
    let (h, rows) = read_csv(&rep.results.unwrap()).unwrap();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let oks: Vec<&str> = rows.iter().map(|r| r[col("ok")].as_str()).collect();
    assert_eq!(oks, ["true", "false", "false", "false"]);
    assert!(
        rows[1][col("reason")].contains("cannot reach"),
        "{:?}",
        rows[1]
    );
    assert!(
        rows[2][col("reason")].contains("object_mass_scale"),
        "{:?}",
        rows[2]
    );
    assert_eq!(
        rows[2][col("rms_error_norm_position")],
        "",
        "no metrics without a run"
    );
}

#[test]
fn bad_sweep_files_name_the_line() {
    let dir = common::tmp("sweep-bad");
    let ctc = common::example_dir().join("ctc.toml").display().to_string();
    for (body, line, what) in [
        (
            "[grid]\n\"controllers.ctc.kpp\" = [1.0]\n",
            3,
            "unknown field `kpp`",
        ),
        (
            "[grid]\n\"simulation.duration\" = 1.0\n",
            3,
            "non-empty list",
        ),
        (
            "[random]\nsamples = 2\nx = { uniform = [2.0, 1.0] }\n",
            4,
            "a <= b",
        ),
        (
            "[random]\nsamples = 2\nx = { normal = { mean = 0.0, sd = 1.0 } }\n",
            4,
            "unknown field `sd`",
        ),
        ("[random]\nseed = 1\n", 1, "random.samples"),
        ("[grids]\n", 2, "unknown field `grids`"),
        (
            "[set]\n\"simulation.duration\" = \"x\"\n",
            3,
            "invalid type",
        ),
    ] {
        let p = dir.join("bad.toml");
        std::fs::write(&p, format!("scenario = {ctc:?}\n{body}")).unwrap();
        let e = Sweep::load(&p).unwrap_err().to_string();
        assert!(e.contains(what), "{body}: {e}");
        assert!(e.contains(&format!("bad.toml:{line}")), "{body}: {e}");
    }
}

#[test]
fn shards_come_from_the_cluster_environment() {
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    };
    assert_eq!(Shard::from_env(env(&[])).unwrap(), None);
    let s = Shard::from_env(env(&[
        ("SLURM_ARRAY_TASK_ID", "3"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
    ]))
    .unwrap();
    assert_eq!(s, Some(Shard { index: 3, count: 4 }));
    let s = Shard::from_env(env(&[
        ("SLURM_ARRAY_TASK_ID", "4"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
    ]))
    .unwrap();
    assert_eq!(s, Some(Shard { index: 3, count: 4 }));
    let s = Shard::from_env(env(&[
        ("JOB_COMPLETION_INDEX", "1"),
        ("COOP_SHARD_COUNT", "2"),
    ]))
    .unwrap();
    assert_eq!(s, Some(Shard { index: 1, count: 2 }));
    assert!(Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "1")])).is_err());
    assert!(Shard::from_env(env(&[
        ("SLURM_ARRAY_TASK_ID", "4"),
        ("SLURM_ARRAY_TASK_COUNT", "4")
    ]))
    .is_err());
    assert!(Shard::parse("2/2").is_err());
    assert_eq!(Shard::parse("1/2").unwrap(), Shard { index: 1, count: 2 });
}

/// The columns taken from the summary follow `Summary`'s fields: a sweep of a scenario with
/// contact grasps fills the contact columns, one without leaves them empty, and both have the
/// same header (the QP's and `joint_limit_time` empty in both: neither has them).
#[test]
fn optional_summary_fields_are_columns_empty_where_absent() {
    let dir = common::tmp("sweep-optional-columns");
    let examples = common::example_dir().parent().unwrap().to_path_buf();
    let mut headers = Vec::new();
    for (name, scenario, contact) in [
        ("contact", examples.join("friction_grasp/ctc.toml"), true),
        ("plain", common::example_dir().join("ctc.toml"), false),
    ] {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(
            &p,
            format!(
                "scenario = {:?}\n[set]\n\"simulation.duration\" = 0.05\n[grid]\n\
                 \"mismatch.object_mass_scale\" = [1.0, 1.2]\n",
                scenario.display().to_string()
            ),
        )
        .unwrap();
        let sweep = Sweep::load(&p).unwrap();
        let out = dir.join(name);
        run_sweep(&sweep, &out, &opts(1)).unwrap();
        let (h, rows) = read_csv(&out.join("results.csv")).unwrap();
        assert_eq!(h, sweep.columns());
        assert_eq!(
            &h[3..],
            coop_runs::sweep::summary_columns(),
            "run, the swept key, seed, then the summary's columns"
        );
        let col = |n: &str| h.iter().position(|c| c == n).unwrap();
        for r in &rows {
            assert_eq!(r[col("ok")], "true", "{}", r[col("reason")]);
            for k in ["slip_time", "min_friction_margin"] {
                assert_eq!(
                    !r[col(k)].is_empty(),
                    contact,
                    "{name}: `{k}` = {:?}",
                    r[col(k)]
                );
            }
            for k in ["max_qp_solve_us", "qp_infeasible_steps", "joint_limit_time"] {
                assert!(r[col(k)].is_empty(), "{name}: `{k}` = {:?}", r[col(k)]);
            }
            if contact {
                let margin: f64 = r[col("min_friction_margin")].parse().unwrap();
                assert!((0.0..=1.0).contains(&margin), "{margin}");
            }
        }
        headers.push(h);
    }
    assert_eq!(headers[0], headers[1]);
}
