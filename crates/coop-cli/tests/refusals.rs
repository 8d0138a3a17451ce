//! `coop check` and `coop run` refuse the same inputs, naming the same key (one validation path:
//! coop_sim::validate, through `Scenario::load` and the shared setup), and command-line values are
//! checked as their scenario keys are.
use std::path::PathBuf;

use crate::common;
use common::coop;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir(&format!("refusals-{name}"))
}

/// tests/data/common.toml with absolute paths, `edits` applied (each `from` must occur), a reachable
/// reference and `extra` appended; written to a fresh directory.
fn scenario(name: &str, edits: &[(&str, &str)], extra: &str) -> (PathBuf, PathBuf) {
    let mut text = std::fs::read_to_string(data("common.toml"))
        .unwrap()
        .replace(
            "../../../../robots/two_link.urdf",
            &format!("{}/../../robots/two_link.urdf", env!("CARGO_MANIFEST_DIR")),
        )
        .replace(
            "\"bar.toml\"",
            &format!("\"{}\"", data("bar.toml").display()),
        );
    for (from, to) in edits {
        assert!(text.contains(from), "{from} not in common.toml");
        text = text.replacen(from, to, 1);
    }
    text.push_str("\n[reference]\nkind = \"waypoints\"\nstart = [0.0, 0.2, 0.0]\nsegments = [{ to = [0.05, 0.2, 0.0], duration = 2.0 }]\n");
    text.push_str(extra);
    let d = tmp(name);
    let p = d.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    (p, d)
}

/// Both commands exit with status 1 and name every one of `says`.
fn both_refuse(name: &str, edits: &[(&str, &str)], extra: &str, says: &[&str]) {
    let (p, d) = scenario(name, edits, extra);
    let p = p.display().to_string();
    let out = d.join("out").display().to_string();
    let check = coop(&["check", &p]);
    let run = coop(&["run", &p, "--quiet", "--out", &out]);
    for (cmd, o) in [("check", &check), ("run", &run)] {
        let t = common::all_text(o);
        assert_eq!(o.status.code(), Some(1), "{name}: coop {cmd}:\n{t}");
        for s in says {
            assert!(t.contains(s), "{name}: coop {cmd} does not say {s:?}:\n{t}");
        }
        assert!(!t.contains("panicked"), "{t}");
    }
    assert!(
        !d.join("out").join("summary.json").exists(),
        "{name}: a refused run wrote a summary"
    );
}

#[test]
fn a_good_scenario_passes_both() {
    let (p, d) = scenario("good", &[], "");
    let p = p.display().to_string();
    let o = coop(&["check", &p]);
    assert!(o.status.success(), "{}", common::all_text(&o));
    let out = d.join("out").display().to_string();
    let o = coop(&["run", &p, "--quiet", "--out", &out, "--log-rate", "0"]);
    assert!(o.status.success(), "{}", common::all_text(&o));
}

#[test]
fn file_values_are_refused_by_both() {
    both_refuse(
        "rpy",
        &[(
            "base_position = [-0.4, 0.0, 0.0]",
            "base_position = [-0.4, 0.0, 0.0]\nbase_rpy = [nan, 0.0, 0.0]",
        )],
        "",
        &["`arms.left.base_rpy`", "not finite"],
    );
    both_refuse(
        "q0",
        &[(
            "initial_joints = [0.5, -1.0]",
            "initial_joints = [0.5, nan]",
        )],
        "",
        &["`arms.left.initial_joints`", "entry 1 is not finite"],
    );
    both_refuse(
        "baumgarte",
        &[("duration = 2.0", "duration = 2.0\nbaumgarte = [nan, 100.0]")],
        "",
        &["`simulation.baumgarte`"],
    );
    both_refuse(
        "noise",
        &[],
        "[disturbance]\nnoise = { std = [0.0, -1.0, 0.0], sample_rate = 10.0 }\n",
        &["`disturbance.noise.std`", "negative"],
    );
}

#[test]
fn model_values_are_refused_by_both() {
    both_refuse(
        "posture",
        &[(
            "initial_joints = [0.5, -1.0]",
            "initial_joints = [0.5, -1.0]\nposture = { kp = 1.0, kd = 0.1 }",
        )],
        "",
        &["`arms.left.posture`", "not redundant"],
    );
    both_refuse(
        "q0len",
        &[("initial_joints = [0.5, -1.0]", "initial_joints = [0.5]")],
        "",
        &["`arms.left.initial_joints`", "has 1 values"],
    );
    both_refuse(
        "tip",
        &[("tip_link = \"tool\"", "tip_link = \"hand\"")],
        "",
        &[
            "arm `left`",
            "tip link 'hand' does not exist",
            "its links: base_link, link1, link2, tool",
        ],
    );
}

#[test]
fn log_rate_flag_is_checked_as_the_file_key() {
    let (p, d) = scenario("rate", &[], "");
    let p = p.display().to_string();
    let out = d.join("out").display().to_string();
    for bad in ["nan", "-5", "inf"] {
        let flag = format!("--log-rate={bad}");
        let o = coop(&["run", &p, "--quiet", "--out", &out, &flag]);
        let t = common::all_text(&o);
        assert_eq!(o.status.code(), Some(1), "{flag}: {t}");
        assert!(
            t.contains("--log-rate: must be a finite number >= 0"),
            "{flag}: {t}"
        );
        assert!(!d.join("out").exists(), "{flag}: wrote output");
    }
    // The file key says the same.
    let (p, _) = scenario("filerate", &[], "[logging]\nrate = -5.0\n");
    let o = coop(&["check", &p.display().to_string()]);
    let t = common::all_text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("`logging.rate`: must be a finite number >= 0"),
        "{t}"
    );
}

#[test]
fn check_sample_count_is_bounded() {
    let (p, _) = scenario("samples", &[], "");
    let t0 = std::time::Instant::now();
    let o = coop(&["check", &p.display().to_string(), "--samples", "100000000"]);
    let t = common::all_text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("--samples: 100000000 is more than the limit of 1000000 samples"),
        "{t}"
    );
    assert!(
        t0.elapsed().as_secs() < 30,
        "refused at once, not after a sweep"
    );
}

/// Bounded work: a run of more than `simulation.max_plant_steps` (default 10⁹) plant steps is
/// refused at load by both commands, with the number, at once; `--allow-long` lifts the limit.
#[test]
fn unbounded_work_is_refused_by_both() {
    for (name, edit, steps) in [
        ("duration", "duration = 1e12", "1.000e15 plant steps"),
        (
            "period",
            "duration = 2.0\ncontrol_period = 1e-12",
            "2.000e12 plant steps",
        ),
        (
            "substeps",
            "duration = 2.0\nsubsteps = 1000000000",
            "2.000e12 plant steps",
        ),
    ] {
        let t0 = std::time::Instant::now();
        both_refuse(
            name,
            &[("duration = 2.0", edit)],
            "",
            &[
                "`simulation`",
                steps,
                "more than the limit of 1.000e9",
                "--allow-long",
            ],
        );
        assert!(t0.elapsed().as_secs() < 30, "{name}: not refused at once");
    }
    // The key lowers (or raises) the limit; --allow-long lifts it for check as for run.
    let (p, _) = scenario(
        "limit",
        &[("duration = 2.0", "duration = 2.0\nmax_plant_steps = 100")],
        "",
    );
    let o = coop(&["check", &p.display().to_string()]);
    let t = common::all_text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("2.000e3 plant steps, more than the limit of 1.000e2"),
        "{t}"
    );
    let o = coop(&["check", &p.display().to_string(), "--allow-long"]);
    assert!(o.status.success(), "{}", common::all_text(&o));
}

/// Bounded reads: a URDF, object file, include, scenario or `coop inspect` argument that is
/// `/dev/zero`, a FIFO, a directory or a (sparse) 5 GiB file is refused at once with an error
/// naming the file (coop_dynamics::read_text, the one reader of input text files); a run log
/// given to `coop export` must be a regular file.
#[test]
fn unbounded_inputs_are_refused_naming_the_file() {
    let d = tmp("inputs");
    let big = d.join("big.urdf");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(5 << 30)
        .unwrap();
    let fifo = d.join("fifo.toml");
    let c = std::ffi::CString::new(fifo.display().to_string()).unwrap();
    // SAFETY: mkfifo(3) with a NUL-terminated path this test owns.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let dir = d.join("a_directory");
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = format!("{}/../../robots/two_link.urdf", env!("CARGO_MANIFEST_DIR"));
    let bar = data("bar.toml").display().to_string();
    let cases = [
        (
            "zero",
            PathBuf::from("/dev/zero"),
            "a character device, not a regular file",
        ),
        ("fifo", fifo, "a FIFO, not a regular file"),
        ("dir", dir, "a directory, not a regular file"),
        ("big", big, "5368709120 bytes, more than the 64 MiB limit"),
    ];
    for (name, bad, says) in &cases {
        let t0 = std::time::Instant::now();
        let b = bad.display().to_string();
        let quoted = format!("\"{b}\"");
        both_refuse(
            &format!("urdf-{name}"),
            &[(&format!("\"{urdf}\""), &quoted)],
            "",
            &["arm `left`", &b, says],
        );
        both_refuse(
            &format!("object-{name}"),
            &[(&format!("\"{bar}\""), &quoted)],
            "",
            &["object file", &b, says],
        );
        both_refuse(
            &format!("include-{name}"),
            &[("gravity = ", &format!("include = {quoted}\ngravity = "))],
            "",
            &["include", &b, says],
        );
        for args in [
            vec!["check", &b],
            vec!["run", &b, "--quiet", "--out"],
            vec!["inspect", &b],
        ] {
            let out = d.join("out").display().to_string();
            let mut args = args.clone();
            if args[0] == "run" {
                args.push(&out);
            }
            let o = coop(&args);
            let t = common::all_text(&o);
            assert_eq!(o.status.code(), Some(1), "{args:?}: {t}");
            assert!(t.contains(&b) && t.contains(says), "{args:?}: {t}");
        }
        if *name != "big" {
            let csv = d.join("csv").display().to_string();
            let o = coop(&["export", &b, "--csv", &csv]);
            let t = common::all_text(&o);
            assert_eq!(o.status.code(), Some(1), "export: {t}");
            assert!(
                t.contains(&b) && t.contains("not a regular file"),
                "export: {t}"
            );
        }
        assert!(t0.elapsed().as_secs() < 60, "{name}: not refused at once");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Confined outputs: a scenario `name` (or controller) that is not one path component is refused
/// at load, so `coop run` without `--out` cannot write outside `runs/`.
#[test]
fn names_that_escape_the_output_directory_are_refused() {
    for (case, name) in [
        ("up", "../escaped"),
        ("abs", "/tmp/coop-escaped"),
        ("sep", "a/b"),
        ("dotdot", ".."),
        ("empty", ""),
        ("back", "a\\\\b"),
    ] {
        let (p, d) = scenario(case, &[], &format!("name = \"{name}\"\n"));
        // `name` must be a top-level key: put it first.
        let text = std::fs::read_to_string(&p).unwrap();
        let (body, _) = text.rsplit_once("name = ").unwrap();
        std::fs::write(&p, format!("name = \"{name}\"\n{body}")).unwrap();
        for cmd in ["check", "run"] {
            let o = std::process::Command::new(env!("CARGO_BIN_EXE_coop"))
                .args([cmd, &p.display().to_string()])
                .current_dir(&d)
                .output()
                .unwrap();
            let t = common::all_text(&o);
            assert_eq!(o.status.code(), Some(1), "{case}: coop {cmd}: {t}");
            assert!(t.contains("`name`"), "{case}: coop {cmd}: {t}");
        }
        assert!(!d.join("runs").exists(), "{case}: wrote runs/");
        assert!(!d.join("escaped").exists() && !d.parent().unwrap().join("escaped").exists());
        assert!(!std::path::Path::new("/tmp/coop-escaped").exists());
    }
}

#[test]
fn distribution_values_are_refused_by_both() {
    both_refuse(
        "dist-fmax",
        &[],
        "[distribution]\nkind = \"qp\"\nf_min = 2.0\nf_max = 1.0\n",
        &["`distribution.f_max`", "greater than f_min"],
    );
    both_refuse(
        "dist-limit",
        &[],
        "[distribution]\nkind = \"qp\"\ntorque_limit = \"effort\"\n",
        &["`distribution.torque_limit`", "\"urdf\" or \"none\""],
    );
    both_refuse(
        "dist-key",
        &[],
        "[distribution]\nkind = \"qp\"\nobjectve = \"least_squeeze\"\n",
        &["distribution.objectve", "unknown field"],
    );
}
