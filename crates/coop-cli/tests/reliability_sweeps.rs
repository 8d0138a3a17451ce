//! The new surfaces under hostile use, as a user runs them (docs/reliability.md): two `coop
//! sweep` processes on one `--out`, a shard of a 10⁷-sample sweep under a memory limit, `--from
//! ... --force` and `log recover` never destroying their input, `--jobs 100000`.
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common;
use common::{coop, repo, short_scenario};

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir(&format!("reliability-sweeps-{name}"))
}

/// A sweep file `dir/name` of 2 × `samples` runs of `duration` s of the dual two-link case.
fn sweep(dir: &Path, name: &str, samples: usize, duration: f64, seed: u64) -> PathBuf {
    let ctc = repo().join("examples/dual_two_link/ctc.toml");
    let body = format!(
        "scenario = {:?}\n[set]\n\"simulation.duration\" = {duration:?}\n[grid]\ncontroller = [\"ctc\", \"pd_g\"]\n[random]\nsamples = {samples}\nseed = {seed}\n\"mismatch.object_mass_scale\" = {{ uniform = [0.8, 1.2] }}\n",
        ctc.display().to_string()
    );
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

/// Class 2: two sweeps started together on one `--out` (different sweeps, with `--log`):
/// exactly one runs, the other refuses naming the first's pid, and every MCAP file left reads in
/// the official reader's full check.
#[test]
fn two_sweeps_on_one_out_exactly_one_runs_and_every_log_reads() {
    let d = tmp("two");
    let (a, b) = (
        sweep(&d, "a.toml", 4, 1.0, 1),
        sweep(&d, "b.toml", 4, 1.0, 2),
    );
    let out = d.join("out");
    let start = |s: &Path| {
        Command::new(env!("CARGO_BIN_EXE_coop"))
            .arg("sweep")
            .arg(s)
            .arg("--out")
            .arg(&out)
            .args(["--log", "--quiet", "--jobs", "1"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (pa, pb) = (start(&a), start(&b));
    let (oa, ob) = (
        pa.wait_with_output().unwrap(),
        pb.wait_with_output().unwrap(),
    );
    let ok: Vec<&Output> = [&oa, &ob]
        .into_iter()
        .filter(|o| o.status.success())
        .collect();
    assert_eq!(
        ok.len(),
        1,
        "exactly one runs:\n--- a\n{}\n--- b\n{}",
        common::all_text(&oa),
        common::all_text(&ob)
    );
    let refused = if oa.status.success() { &ob } else { &oa };
    let msg = common::all_text(refused);
    assert!(
        msg.contains("another coop sweep is running into this directory (pid "),
        "{msg}"
    );
    let logs: Vec<PathBuf> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path().join("run.mcap"))
        .collect();
    assert_eq!(logs.len(), 8, "{logs:?}");
    if let Some(py) = common::python_with_mcap() {
        let script = repo().join("crates/coop-log/tests/mcap_python_check.py");
        for log in &logs {
            let o = Command::new(&py).arg(&script).arg(log).output().unwrap();
            assert!(
                o.status.success(),
                "official reader rejects {}: {}",
                log.display(),
                String::from_utf8_lossy(&o.stderr)
            );
        }
    }
}

/// Class 4: a shard of 10 runs of a 10⁷-sample sweep (the documented maximum) runs under a
/// 1 GiB address-space limit and peaks below 100 MB resident (it built all 10⁷ runs: 3.8 GB).
#[cfg(target_os = "linux")]
#[test]
fn a_shard_of_a_ten_million_sample_sweep_runs_in_under_100_mb() {
    use std::os::unix::process::CommandExt;
    let d = tmp("huge-shard");
    let ctc = repo().join("examples/dual_two_link/ctc.toml");
    let s = d.join("huge.toml");
    std::fs::write(
        &s,
        format!(
            "scenario = {:?}\n[set]\n\"simulation.duration\" = 0.01\n[random]\nsamples = 10000000\n\"mismatch.object_mass_scale\" = {{ uniform = [0.9, 1.1] }}\n",
            ctc.display().to_string()
        ),
    )
    .unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_coop"));
    cmd.arg("sweep")
        .arg(&s)
        .arg("--out")
        .arg(d.join("out"))
        .args(["--shard", "0/1000000", "--jobs", "1", "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    // SAFETY: setrlimit(2) between fork and exec, touching no memory of the parent.
    unsafe {
        cmd.pre_exec(|| {
            let limit = libc::rlimit {
                rlim_cur: 1 << 30,
                rlim_max: 1 << 30,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    // Reaped by wait4 below (which also gives its peak resident memory), not by Child::wait.
    #[allow(clippy::zombie_processes)]
    let child = cmd.spawn().unwrap();
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid value for wait4 to fill.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: wait4 on the child this test spawned (not waited for elsewhere).
    let rc = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(rc, pid, "wait4");
    let peak_mb = usage.ru_maxrss as f64 / 1024.0;
    eprintln!("shard 0/1000000 of a 10^7-sample sweep: peak resident {peak_mb:.1} MB");
    let runs = std::fs::read_dir(d.join("out/runs")).map_or(0, |r| r.count());
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "coop sweep failed (status {status}, {runs} runs written)"
    );
    assert_eq!(runs, 10);
    assert!(peak_mb < 100.0, "peak resident {peak_mb:.1} MB");
}

/// Class 3: `--force` never deletes the log the same command reads, and `log recover` refuses
/// an output that is a hard link to its input (both left byte for byte).
#[test]
fn force_and_recover_never_destroy_their_input() {
    let d = tmp("inputs");
    let sc = short_scenario(&d, "short", "dual_two_link", None, 0.05);
    let o = coop(&[
        "run",
        sc.to_str().unwrap(),
        "--quiet",
        "--out",
        d.join("a").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::all_text(&o));
    let inputs = d.join("b/inputs");
    std::fs::create_dir_all(&inputs).unwrap();
    let log = inputs.join("run.mcap");
    std::fs::copy(d.join("a/run.mcap"), &log).unwrap();
    let before = std::fs::read(&log).unwrap();
    let o = coop(&[
        "run",
        "--from",
        log.to_str().unwrap(),
        "--out",
        d.join("b").to_str().unwrap(),
        "--force",
        "--quiet",
    ]);
    assert!(!o.status.success());
    assert!(
        common::all_text(&o).contains("--force would remove"),
        "{}",
        common::all_text(&o)
    );
    assert_eq!(std::fs::read(&log).unwrap(), before, "the log is kept");
    let link = d.join("link.mcap");
    std::fs::hard_link(d.join("a/run.mcap"), &link).unwrap();
    let o = coop(&[
        "log",
        "recover",
        d.join("a/run.mcap").to_str().unwrap(),
        "--out",
        link.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        common::all_text(&o).contains("recover into itself"),
        "{}",
        common::all_text(&o)
    );
    assert_eq!(std::fs::read(d.join("a/run.mcap")).unwrap(), before);
}

/// Class 8: `--jobs 100000` is refused at once with a `--jobs` error (it started 100 000 threads
/// for 12–56 s, then failed with a "shard" error).
#[test]
fn jobs_beyond_the_bound_are_refused_at_once() {
    let d = tmp("jobs");
    let s = sweep(&d, "s.toml", 1, 0.01, 0);
    let t = Instant::now();
    let o = coop(&[
        "sweep",
        s.to_str().unwrap(),
        "--out",
        d.join("out").to_str().unwrap(),
        "--jobs",
        "100000",
        "--quiet",
    ]);
    assert!(!o.status.success());
    let msg = common::all_text(&o);
    assert!(msg.contains("--jobs 100000: at most 1024"), "{msg}");
    assert!(!msg.contains("shard"), "{msg}");
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
}
