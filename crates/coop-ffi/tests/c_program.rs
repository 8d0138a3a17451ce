//! A C program (tests/c/drive.c, compiled here with `cc` against include/coop_ffi.h and the
//! cdylib this build made) steps the C ABI over a simulation's joint states; its torques equal
//! `CooperativeController`'s fed the same states to 1e-12 (relative to the torques' size), and its
//! failure paths report what went wrong.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The shipped example's common scenario file.
fn example(case: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{case}/common.toml"))
}

/// Compiles drive.c once per test process; the executable's path.
fn drive() -> PathBuf {
    static BUILT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BUILT
        .get_or_init(|| {
            let krate = Path::new(env!("CARGO_MANIFEST_DIR"));
            let exe = std::env::current_exe().unwrap();
            let deps = exe.parent().unwrap().to_path_buf();
            let lib = deps.join("libcoop_ffi.so");
            assert!(lib.is_file(), "the cdylib {} was not built", lib.display());
            let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-ffi-drive");
            let status = Command::new("cc")
                .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1"])
                .arg("-I")
                .arg(krate.join("include"))
                .arg(krate.join("tests/c/drive.c"))
                .arg("-o")
                .arg(&out)
                .arg("-L")
                .arg(&deps)
                .arg("-lcoop_ffi")
                .arg(format!("-Wl,-rpath,{}", deps.display()))
                .status()
                .expect("cc runs");
            assert!(status.success(), "cc failed on tests/c/drive.c");
            out
        })
        .clone()
}

/// The states of `steps` control steps of the scenario's simulation, and the torques
/// `CooperativeController` computes from them.
fn states_and_torques(path: &Path, controller: &str, steps: usize) -> (String, Vec<Vec<f64>>) {
    let s = coop_scenario::Scenario::load(path, Some(controller)).unwrap();
    let mut sim = coop_sim::Simulation::new(&s).unwrap();
    let mut ctl = coop_sim::CooperativeController::new(&s).unwrap();
    let mut input = String::new();
    let mut torques = Vec::new();
    for _ in 0..steps {
        let (t, q, qd) = (
            sim.time(),
            sim.joint_positions().to_vec(),
            sim.joint_velocities().to_vec(),
        );
        // `{}` prints the shortest decimal that reads back to the same double.
        input.push_str(&format!("{t}"));
        for v in q.iter().chain(&qd) {
            input.push_str(&format!(" {v}"));
        }
        input.push('\n');
        torques.push(ctl.step(t, &q, &qd).unwrap().to_vec());
        sim.step().unwrap();
    }
    (input, torques)
}

#[test]
fn c_torques_equal_cooperative_controllers() {
    for (case, controller, steps) in [
        ("dual_two_link", "ftismc_tuned", 500),
        ("dual_arm_spatial", "ftismc", 200),
    ] {
        let path = example(case);
        let (input, expected) = states_and_torques(&path, controller, steps);
        let mut child = Command::new(drive())
            .arg(&path)
            .arg(controller)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        child
            .stdin
            .take()
            .unwrap()
            .write_all(input.as_bytes())
            .unwrap();
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{case}: drive failed: {stderr}");
        let lines: Vec<&str> = std::str::from_utf8(&out.stdout).unwrap().lines().collect();
        assert_eq!(lines.len(), steps, "{case}: one torque line per step");
        let mut worst = 0.0f64;
        for (k, (line, want)) in lines.iter().zip(&expected).enumerate() {
            let got: Vec<f64> = line.split(' ').map(|v| v.parse().unwrap()).collect();
            assert_eq!(got.len(), want.len(), "{case}: step {k}");
            let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (g, w) in got.iter().zip(want) {
                worst = worst.max((g - w).abs() / scale);
            }
        }
        assert!(
            worst <= 1e-12,
            "{case}: C torques differ from CooperativeController's by {worst:e} (relative)"
        );
        let s = coop_scenario::Scenario::load(&path, Some(controller)).unwrap();
        for arm in &s.arms {
            assert!(
                stderr.contains(&format!("arm {}:", arm.name)),
                "{case}: {stderr}"
            );
        }
        eprintln!("{case}/{controller}: {steps} steps, largest relative difference {worst:e}");
    }
}

#[test]
fn c_failure_paths_report_what_went_wrong() {
    let path = example("dual_two_link");
    let out = Command::new(drive())
        .arg("--errors")
        .arg(&path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for want in [
        "missing file: ",
        "/nonexistent/scenario.toml",
        "null path: scenario_path is NULL",
        "no_such_controller",
        "wrong length: status 2: n = 5, the controller has 4 joints",
        "null q: status 1",
        "nan: status 3: q[0] is not finite (NaN)",
        "errors ok",
    ] {
        assert!(stdout.contains(want), "missing `{want}` in:\n{stdout}");
    }
}
