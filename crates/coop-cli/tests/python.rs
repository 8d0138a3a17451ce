//! The Python front, run from `cargo test`: builds and installs the `coop` Python package with
//! `pip install ./crates/coop-py` (maturin, the user's command) into `target/python/site`, then
//! runs its pytest suite (crates/coop-py/tests: the bindings against the Pinocchio fixtures, the
//! simulation against this crate's `coop run --json`, the controller path, the errors, MuJoCo, the
//! Dask sweep against `coop sweep`).
//!
//! The interpreter is `$COOP_PYTHON` or `python3`; it needs the packages of .ci/requirements.txt
//! (maturin, numpy, pytest, mujoco, dask). Without them the test FAILS, naming the command that
//! installs them: the README's test command runs the Python tests too. `COOP_SKIP_PYTHON=1`
//! skips it explicitly (and says so).
//!
//! The wheel builds in its own target directory (`target/python/cargo`), so that it never waits
//! on the lock of the build that runs this test; rebuilds are incremental.

use std::path::{Path, PathBuf};
use std::process::Command;

fn python() -> String {
    std::env::var("COOP_PYTHON").unwrap_or_else(|_| "python3".to_string())
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs `cmd`, panicking with its output when it fails.
fn run(cmd: &mut Command, what: &str) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    assert!(
        out.status.success(),
        "{what} failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    // pytest's report (pass counts, durations) in `cargo test -- --nocapture`.
    eprintln!("{}", String::from_utf8_lossy(&out.stdout));
}

#[test]
fn python_bindings_pytest() {
    if std::env::var("COOP_SKIP_PYTHON").is_ok_and(|v| v == "1") {
        eprintln!("SKIPPED python_bindings_pytest: COOP_SKIP_PYTHON=1");
        return;
    }
    let py = python();
    let probe = Command::new(&py)
        .args([
            "-c",
            "import maturin, numpy, pytest, mujoco, dask.distributed",
        ])
        .output();
    match probe {
        Ok(out) if out.status.success() => {}
        Ok(out) => panic!(
            "the Python tests need maturin, numpy, pytest, mujoco and dask[distributed] ({}); install them with \
             `{py} -m pip install -r .ci/requirements.txt` (or set COOP_SKIP_PYTHON=1 to skip)",
            String::from_utf8_lossy(&out.stderr).trim()
        ),
        Err(e) => panic!("cannot run {py}: {e} (set COOP_PYTHON, or COOP_SKIP_PYTHON=1)"),
    }
    let repo = repo();
    let site = repo.join("target/python/site");
    run(
        Command::new(&py)
            .current_dir(&repo)
            .env("CARGO_TARGET_DIR", repo.join("target/python/cargo"))
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .args(["--no-deps", "--no-build-isolation", "--upgrade", "--target"])
            .arg(&site)
            .arg("./crates/coop-py"),
        "pip install ./crates/coop-py",
    );
    run(
        Command::new(&py)
            .current_dir(&repo)
            .env("PYTHONPATH", &site)
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .env("COOP_BIN", env!("CARGO_BIN_EXE_coop"))
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg("crates/coop-py/tests"),
        "pytest crates/coop-py/tests",
    );
}
