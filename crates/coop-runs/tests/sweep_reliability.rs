//! Sweeps and overrides under hostile use (docs/reliability.md, "What is tested"): resuming
//! after an input changed, scratch files shared by threads, a shard of a huge sweep, deep keys,
//! typo'd grid keys, overflowing draws, merges of tampered parts, a log listing 10⁵ inputs.
use crate::common;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use coop_runs::sweep::{merge, run_entry, run_sweep, Shard, Sweep, SweepError, SweepOptions};
use coop_scenario::{LoadOptions, Override, Scenario, ScenarioValue};
use coop_sim::ScenarioError;

/// A sweep of 2 × `samples` runs of 0.02 s whose object file is a copy in `dir` (so that a
/// test can edit it).
fn sweep_with_own_object(dir: &Path, samples: usize) -> PathBuf {
    let object = dir.join("object.toml");
    std::fs::copy(common::example_dir().join("object.toml"), &object).unwrap();
    let ctc = common::example_dir().join("ctc.toml");
    let text = format!(
        "scenario = {:?}\n[set]\n\"simulation.duration\" = 0.02\n\"object.file\" = {:?}\n\
         [grid]\ncontroller = [\"ctc\", \"pd_g\"]\n[random]\nsamples = {samples}\nseed = 3\n\
         \"mismatch.object_mass_scale\" = {{ uniform = [0.9, 1.1] }}\n",
        ctc.display().to_string(),
        object.display().to_string()
    );
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn jobs(n: usize) -> SweepOptions<'static> {
    SweepOptions {
        jobs: n,
        ..SweepOptions::default()
    }
}

/// Class 1: results never mixed across models. An interrupted sweep whose object file is then
/// edited refuses to resume, naming the file; `--redo` starts afresh; a `runs/` folder without
/// its sweep.json is not adopted.
#[test]
fn a_changed_input_file_refuses_to_resume_naming_it() {
    let dir = common::tmp("sweep-changed-input");
    let path = sweep_with_own_object(&dir, 2);
    let sweep = Sweep::load(&path).unwrap();
    assert!(
        sweep.inputs.iter().any(|(f, _)| f.ends_with("object.toml"))
            && sweep
                .inputs
                .iter()
                .any(|(f, _)| f.ends_with("two_link.urdf")),
        "the inputs are every file read: {:?}",
        sweep.inputs
    );
    let out = dir.join("out");
    let cancel = AtomicBool::new(false);
    let stop = |_: &coop_runs::sweep::RunRecord| cancel.store(true, Ordering::SeqCst);
    let first = run_sweep(
        &sweep,
        &out,
        &SweepOptions {
            cancel: Some(&cancel),
            on_run: Some(&stop),
            ..jobs(1)
        },
    )
    .unwrap();
    assert!(first.results.is_none() && !first.records.is_empty());
    // The object's mass changes: the rows already there are of another model.
    let object = dir.join("object.toml");
    let text = std::fs::read_to_string(&object).unwrap();
    std::fs::write(&object, format!("{text}\n# edited\n")).unwrap();
    let edited = Sweep::load(&path).unwrap();
    assert_ne!(edited.fingerprint, sweep.fingerprint);
    let e = run_sweep(&edited, &out, &jobs(1)).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SweepError::Mismatch { .. }), "{msg}");
    assert!(
        msg.contains("object.toml") && msg.contains("changed") && msg.contains("--redo"),
        "{msg}"
    );
    let redone = run_sweep(
        &edited,
        &out,
        &SweepOptions {
            redo: true,
            ..jobs(1)
        },
    )
    .unwrap();
    assert!(redone.results.is_some());
    assert!(
        redone.records.iter().all(|r| !r.resumed),
        "--redo runs every run again"
    );
    // sweep.json gone, runs/ left: an unknown sweep's results, not adopted.
    std::fs::remove_file(out.join("sweep.json")).unwrap();
    let e = run_sweep(&edited, &out, &jobs(1)).unwrap_err().to_string();
    assert!(e.contains("no sweep.json"), "{e}");
}

/// Class 2: two sweeps on one directory. A second sweep (or the same part twice) refuses while
/// the first holds the directory, naming its pid; and eight threads running the same run into
/// the same directory all succeed (unique scratch names).
#[test]
fn a_locked_out_refuses_and_threads_share_no_scratch_file() {
    let dir = common::tmp("sweep-lock");
    let sweep = Sweep::load(sweep_with_own_object(&dir, 2)).unwrap();
    let out = dir.join("out");
    let inner = AtomicUsize::new(0);
    let second: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);
    let try_again = |_: &coop_runs::sweep::RunRecord| {
        if inner.fetch_add(1, Ordering::SeqCst) == 0 {
            let e = run_sweep(&sweep, &out, &jobs(1)).unwrap_err();
            *second.lock().unwrap() = Some(e.to_string());
        }
    };
    run_sweep(
        &sweep,
        &out,
        &SweepOptions {
            on_run: Some(&try_again),
            ..jobs(1)
        },
    )
    .unwrap();
    let msg = second.lock().unwrap().clone().unwrap();
    assert!(
        msg.contains(&format!("pid {}", std::process::id())),
        "names the holder: {msg}"
    );
    // Parts: the same part twice refuses, another part may share the directory.
    let parts = dir.join("parts");
    let again: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let calls = AtomicUsize::new(0);
    let during = |_: &coop_runs::sweep::RunRecord| {
        if calls.fetch_add(1, Ordering::SeqCst) == 0 {
            let same = SweepOptions {
                shard: Some(Shard::new(0, 2).unwrap()),
                ..jobs(1)
            };
            let other = SweepOptions {
                shard: Some(Shard::new(1, 2).unwrap()),
                ..jobs(1)
            };
            let mut v = again.lock().unwrap();
            v.push(run_sweep(&sweep, &parts, &same).unwrap_err().to_string());
            v.push(format!(
                "{:?}",
                run_sweep(&sweep, &parts, &other).map(|r| r.total)
            ));
            v.push(run_sweep(&sweep, &parts, &jobs(1)).unwrap_err().to_string());
        }
    };
    run_sweep(
        &sweep,
        &parts,
        &SweepOptions {
            shard: Some(Shard::new(0, 2).unwrap()),
            on_run: Some(&during),
            ..jobs(1)
        },
    )
    .unwrap();
    let v = again.lock().unwrap();
    assert!(v[0].contains("part 0 of 2 is already running"), "{}", v[0]);
    assert_eq!(v[1], "Ok(2)", "another part shares the directory");
    assert!(v[2].contains("part 0 of 2"), "{}", v[2]);
    // Eight threads, one run, one directory.
    let run = sweep.run(0).unwrap();
    let same = dir.join("same-run");
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..8)
            .map(|_| s.spawn(|| run_entry(&sweep, &run, &same, false)))
            .collect();
        for h in handles {
            let r = h.join().unwrap();
            assert!(r.is_ok(), "{:?}", r.err().map(|e| e.to_string()));
        }
    });
    let left: Vec<_> = std::fs::read_dir(&same)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["summary.json"], "no scratch file left behind");
}

/// Class 4 (the library half; the memory limit is checked on `coop sweep` in coop-cli's
/// reliability tests): a shard of a 10⁷-run sweep enumerates its own runs only, at once.
#[test]
fn a_shard_of_a_huge_sweep_enumerates_only_its_runs() {
    let dir = common::tmp("sweep-huge-shard");
    let ctc = common::example_dir().join("ctc.toml");
    let p = dir.join("sweep.toml");
    std::fs::write(
        &p,
        format!(
            "scenario = {:?}\n[random]\nsamples = 10000000\n\"mismatch.object_mass_scale\" = {{ uniform = [0.9, 1.1] }}\n",
            ctc.display().to_string()
        ),
    )
    .unwrap();
    let t = Instant::now();
    let sweep = Sweep::load(&p).unwrap();
    assert_eq!(sweep.run_count(), 10_000_000);
    let mine = sweep.shard_runs(Some(Shard::new(3, 1_000_000).unwrap()));
    assert_eq!(mine.len(), 10);
    assert_eq!(mine[1].index, 1_000_003);
    assert_eq!(sweep.run_by_id(&mine[1].id).unwrap(), mine[1]);
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "took {:?}",
        t.elapsed()
    );
}

/// Class 5: keys of 12 000 and 50 000 parts (from `--set`, a sweep's `[set]`, `Override::new`)
/// and values nested past the cap are errors naming the cap, not stack overflows.
#[test]
fn deep_keys_and_values_are_refused_not_overflowed() {
    let ctc = common::example_dir().join("ctc.toml");
    let load = |sets: &[Override]| {
        Scenario::load_with(
            &ctc,
            &LoadOptions {
                controller: None,
                sets,
                relocate: None,
            },
        )
    };
    for parts in [12_000, 50_000] {
        let key = format!("simulation{}", ".a".repeat(parts - 1));
        let e = Override::parse(&format!("{key}=1"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(&format!("{parts} dotted parts")), "{e}");
        assert!(
            e.len() < 400,
            "the key is shortened in the message: {}",
            e.len()
        );
        let e = load(&[Override::new(
            key.clone(),
            ScenarioValue::integer(1),
            "test",
        )])
        .unwrap_err();
        assert!(
            matches!(&e, ScenarioError::Override { message, .. } if message.contains("more than the 32")),
            "{e}"
        );
        let dir = common::tmp("sweep-deep-key");
        let p = dir.join("sweep.toml");
        std::fs::write(
            &p,
            format!(
                "scenario = {:?}\n[set]\n{key:?} = 1\n",
                ctc.display().to_string()
            ),
        )
        .unwrap();
        let e = Sweep::load(&p).unwrap_err().to_string();
        assert!(e.contains("dotted parts"), "{e}");
    }
    let mut v = ScenarioValue::float(1.0);
    for _ in 0..100 {
        v = ScenarioValue::array([v]);
    }
    let e = load(&[Override::new("gravity", v, "test")])
        .unwrap_err()
        .to_string();
    assert!(e.contains("nested more than 32"), "{e}");
}

/// Class 9: wrong or silent answers. A typo'd grid key is refused before any run; bounds whose
/// draws overflow are refused; `scenario = 5` names the key; `OUT/runs` a file is named.
#[test]
fn silent_answers_are_refused_naming_the_key() {
    let dir = common::tmp("sweep-silent");
    let ctc = common::example_dir().join("ctc.toml");
    let load = |body: &str| {
        let p = dir.join("s.toml");
        std::fs::write(
            &p,
            format!("scenario = {:?}\n{body}", ctc.display().to_string()),
        )
        .unwrap();
        Sweep::load(&p).map(|_| ()).map_err(|e| e.to_string())
    };
    let e = load("[grid]\n\"controllers.ctcc.kp\" = [1.0, 2.0]\n").unwrap_err();
    assert!(
        e.contains("controllers.ctcc.kp") && e.contains("no controller entry `ctcc`"),
        "{e}"
    );
    let e = load(
        "[random]\nsamples = 2\n\"mismatch.object_mass_scale\" = { uniform = [-1e308, 1e308] }\n",
    )
    .unwrap_err();
    assert!(e.contains("overflows"), "{e}");
    let e = load("[random]\nsamples = 2\n\"mismatch.object_mass_scale\" = { normal = { mean = 1e308, std = 1e308 } }\n")
        .unwrap_err();
    assert!(e.contains("overflow"), "{e}");
    let p = dir.join("five.toml");
    std::fs::write(&p, "scenario = 5\n").unwrap();
    let e = Sweep::load(&p).unwrap_err().to_string();
    assert!(e.contains("five.toml:1: key `scenario`"), "{e}");
    // A new entry with its kind is still fine.
    load("[set]\n\"controllers.mine.kind\" = \"ctc\"\n\"controllers.mine.kp\" = 3.0\n[grid]\n\"controllers.mine.kd\" = [1.0]\n")
        .unwrap();
    let sweep = Sweep::load(sweep_with_own_object(&dir, 1)).unwrap();
    let out = dir.join("runs-is-a-file");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("runs"), "x").unwrap();
    let e = run_sweep(&sweep, &out, &jobs(1)).unwrap_err().to_string();
    assert!(
        e.contains("runs-is-a-file/runs"),
        "names runs, not the directory: {e}"
    );
}

/// Class 9: `merge` checks each part's row ids and blames the part at fault.
#[test]
fn merge_checks_row_ids_and_blames_the_bad_part() {
    let dir = common::tmp("sweep-merge-ids");
    let sweep = Sweep::load(sweep_with_own_object(&dir, 2)).unwrap();
    let parts: Vec<PathBuf> = (0..2)
        .map(|i| {
            let d = dir.join(format!("p{i}"));
            run_sweep(
                &sweep,
                &d,
                &SweepOptions {
                    shard: Some(Shard::new(i, 2).unwrap()),
                    ..jobs(1)
                },
            )
            .unwrap();
            d
        })
        .collect();
    merge(&parts, &dir.join("ok")).unwrap();
    let p0 = parts[0].join("results.shard-0-of-2.csv");
    let good = std::fs::read_to_string(&p0).unwrap();
    // g0-s0 renamed g1-s1 (a run of part 1): the merge would lack g0-s0.
    std::fs::write(&p0, good.replacen("g0-s0,", "g1-s1,", 1)).unwrap();
    let e = merge(&parts, &dir.join("bad")).unwrap_err().to_string();
    assert!(
        e.contains("p0/results.shard-0-of-2.csv") && e.contains("g1-s1"),
        "{e}"
    );
    // An empty part 1: blamed, not part 0.
    std::fs::write(&p0, &good).unwrap();
    std::fs::write(parts[1].join("results.shard-1-of-2.csv"), "").unwrap();
    let e = merge(&parts, &dir.join("bad2")).unwrap_err().to_string();
    assert!(e.contains("p1/results.shard-1-of-2.csv"), "{e}");
}

/// Class 8: a crafted log listing 10⁵ inputs is refused at once (each input was found by a
/// linear search: quadratic work, 78 000 files written after 120 s).
#[test]
fn a_log_listing_a_hundred_thousand_inputs_is_refused_at_once() {
    let dir = common::tmp("inputs-many");
    let log = dir.join("many.mcap");
    let mut w = coop_log::Logger::create(&log).unwrap();
    let mut meta = std::collections::BTreeMap::new();
    for i in 0..100_000 {
        let name = format!("f{i}.toml");
        w.attach(&name, "text/plain", b"x = 1\n").unwrap();
        meta.insert(format!("file:{name}"), format!("/w/f{i}.toml"));
    }
    meta.insert("scenario".into(), "f0.toml".into());
    meta.insert("sets".into(), "[]".into());
    w.add_metadata("inputs", &meta).unwrap();
    w.finish().unwrap();
    let t = Instant::now();
    let e = coop_runs::inputs::extract(&log, &dir.join("x"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than 4096 input files"), "{e}");
    eprintln!("a log listing 10^5 inputs: refused in {:?}", t.elapsed());
    assert!(
        t.elapsed() < Duration::from_secs(20),
        "took {:?}",
        t.elapsed()
    );
    assert!(!dir.join("x").exists(), "nothing written");
}
