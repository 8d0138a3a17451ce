//! `coop sweep`, `coop sweep merge` and `coop plot results.csv`, run as a user (or a cluster) would.
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common;
use common::{coop, repo};

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir(&format!("cli-sweep-{name}"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A sweep of `runs` runs (2 controllers × runs/2 draws) of `duration` s of the dual two-link case.
fn sweep_file(dir: &Path, runs: usize, duration: f64) -> PathBuf {
    let ctc = repo().join("examples/dual_two_link/ctc.toml");
    let body = format!(
        "scenario = {:?}\n[set]\n\"simulation.duration\" = {duration:?}\n[grid]\ncontroller = [\"ctc\", \"pd_g\"]\n[random]\nsamples = {}\nseed = 5\n\"mismatch.object_mass_scale\" = {{ uniform = [0.8, 1.2] }}\n",
        ctc.display().to_string(),
        runs / 2
    );
    let p = dir.join("sweep.toml");
    std::fs::write(&p, body).unwrap();
    p
}

/// results.csv without its wall_time_s column.
fn rows(path: &Path) -> Vec<Vec<String>> {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let lines: Vec<Vec<String>> = t
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let w = lines[0].iter().position(|c| c == "wall_time_s").unwrap();
    lines
        .into_iter()
        .map(|mut r| {
            r.remove(w);
            r
        })
        .collect()
}

fn summaries(out: &Path) -> Vec<(String, std::time::SystemTime)> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(out.join("runs"))
        .into_iter()
        .flatten()
        .flatten()
    {
        let p = e.path().join("summary.json");
        if let Ok(m) = std::fs::metadata(&p) {
            v.push((
                e.file_name().to_string_lossy().into_owned(),
                m.modified().unwrap(),
            ));
        }
    }
    v.sort();
    v
}

/// Ctrl-C (SIGINT) stops `coop sweep`; the same command again does only the runs left.
#[test]
fn sigint_then_restart_finishes_without_redoing_runs() {
    let dir = tmp("sigint");
    let sweep = sweep_file(&dir, 40, 1.0);
    let out = dir.join("out");
    let args = [
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "1",
    ];
    let child = Command::new(env!("CARGO_BIN_EXE_coop"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while summaries(&out).len() < 2 {
        assert!(t0.elapsed() < Duration::from_secs(120), "no run finished");
        std::thread::sleep(Duration::from_millis(5));
    }
    // SAFETY: kill(2) on the child we spawned and still own.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let o = child.wait_with_output().unwrap();
    assert!(!o.status.success(), "stdout {}", text(&o.stdout));
    assert!(
        text(&o.stderr).contains("interrupted:"),
        "{}",
        text(&o.stderr)
    );
    assert!(!out.join("results.csv").exists());
    let done = summaries(&out);
    assert!(done.len() >= 2 && done.len() < 40, "{} done", done.len());
    let o = coop(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    assert!(
        stdout.contains(&format!(
            "{} found done, {} run now",
            done.len(),
            40 - done.len()
        )),
        "{stdout}"
    );
    let after = summaries(&out);
    assert_eq!(after.len(), 40);
    for d in &done {
        assert!(after.contains(d), "{} was run again", d.0);
    }
    assert_eq!(rows(&out.join("results.csv")).len(), 41);
}

/// The first bash block after `heading` in docs/sweeps.md.
fn doc_block(heading: &str) -> String {
    let doc = std::fs::read_to_string(repo().join("docs/sweeps.md")).unwrap();
    let from = doc.find(heading).unwrap();
    let start = doc[from..].find("```bash\n").unwrap() + from + 8;
    let end = doc[start..].find("```").unwrap() + start;
    doc[start..end].to_string()
}

/// The Slurm script of docs/sweeps.md, run by bash as each task of a 2-task array would run it,
/// then merged: the unsharded results.
#[test]
fn the_documented_slurm_script_shards_and_merges() {
    let dir = tmp("slurm");
    let sweep = sweep_file(&dir, 6, 0.05);
    let script = doc_block("### Slurm job array");
    assert!(script.contains("#SBATCH --array="), "{script}");
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_coop"))
        .parent()
        .unwrap()
        .to_path_buf();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let shared = dir.join("shared");
    for task in 0..2 {
        let o = Command::new("bash")
            .arg("-c")
            .arg(&script)
            .current_dir(repo())
            .env("PATH", &path)
            .env("SWEEP", &sweep)
            .env("OUT", &shared)
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "2")
            .env("SLURM_CPUS_PER_TASK", "1")
            .output()
            .unwrap();
        assert!(o.status.success(), "task {task}: {}", text(&o.stderr));
        assert!(shared
            .join(format!("results.shard-{task}-of-2.csv"))
            .is_file());
    }
    let o = coop(&[
        "sweep",
        "merge",
        shared.to_str().unwrap(),
        "--out",
        shared.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let whole = dir.join("whole");
    let o = coop(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        whole.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(
        rows(&shared.join("results.csv")),
        rows(&whole.join("results.csv"))
    );
    // A Kubernetes Indexed Job's pods: JOB_COMPLETION_INDEX with COOP_SHARD_COUNT.
    let k8s = dir.join("k8s");
    for index in 0..2 {
        let o = Command::new(env!("CARGO_BIN_EXE_coop"))
            .args([
                "sweep",
                sweep.to_str().unwrap(),
                "--out",
                k8s.to_str().unwrap(),
                "--quiet",
            ])
            .env("JOB_COMPLETION_INDEX", index.to_string())
            .env("COOP_SHARD_COUNT", "2")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o.stderr));
    }
    let o = coop(&[
        "sweep",
        "merge",
        k8s.to_str().unwrap(),
        "--out",
        dir.join("k8s-merged").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(
        rows(&dir.join("k8s-merged/results.csv")),
        rows(&whole.join("results.csv"))
    );
    // The figures of a results.csv.
    let figs = dir.join("figs");
    let o = coop(&[
        "plot",
        whole.join("results.csv").to_str().unwrap(),
        "--x",
        "controller",
        "--y",
        "rms_error_norm_position",
        "--log-y",
        "--out",
        figs.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for ext in ["png", "svg"] {
        let f = figs.join(format!("rms_error_norm_position_by_controller.{ext}"));
        assert!(
            std::fs::metadata(&f)
                .map(|m| m.len() > 1000)
                .unwrap_or(false),
            "{}",
            f.display()
        );
    }
    let o = coop(&[
        "plot",
        whole.join("results.csv").to_str().unwrap(),
        "--x",
        "nope",
        "--y",
        "ok",
        "--out",
        figs.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o.stderr).contains("no column `nope`"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tmp("bad");
    let sweep = sweep_file(&dir, 2, 0.05);
    let out = dir.join("out");
    let o = coop(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--shard",
        "2/2",
    ]);
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("shard"), "{}", text(&o.stderr));
    let typo = std::fs::read_to_string(&sweep)
        .unwrap()
        .replace("[grid]\ncontroller", "[grid]\ncontroler");
    std::fs::write(&sweep, typo).unwrap();
    let o = coop(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = text(&o.stderr);
    assert!(
        e.contains("sweep.toml:5") && e.contains("unknown field `controler`"),
        "{e}"
    );
    assert!(!out.exists(), "nothing written for a bad sweep");
    let o = coop(&[
        "sweep",
        "merge",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o.stderr).contains("sweep.json"),
        "{}",
        text(&o.stderr)
    );
}
