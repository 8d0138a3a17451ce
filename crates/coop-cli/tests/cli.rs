//! The `coop` binary, run as a user would.
#![allow(clippy::needless_range_loop)] // matrices read clearer with (i, j) loops

use std::process::Output;

use coop_dynamics::{coriolis_matrix, crba, gravity, jacobian, rnea, Chain, Workspace};
use nalgebra::Vector3;
use serde_json::Value;

use crate::common;
use common::{coop, repo};

fn two_link() -> String {
    repo().join("robots/two_link.urdf").display().to_string()
}

/// `coop dynamics` of robots/two_link.urdf from `base_link` to `tool`, with `rest` after.
fn two_link_dynamics(rest: &[&str]) -> Output {
    let urdf = two_link();
    coop(&chain_args(&["dynamics"], &urdf, "base_link", "tool", rest))
}

/// `cmd --urdf URDF --base BASE --tip TIP rest…`: the chain selection every `dynamics` call
/// starts with, then the rest of the arguments.
fn chain_args<'a>(
    cmd: &[&'a str],
    urdf: &'a str,
    base: &'a str,
    tip: &'a str,
    rest: &[&'a str],
) -> Vec<&'a str> {
    let mut v = cmd.to_vec();
    v.extend(["--urdf", urdf, "--base", base, "--tip", tip]);
    v.extend_from_slice(rest);
    v
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).unwrap()
}

/// Parses stdout as exactly one JSON object.
fn one_json_object(o: &Output) -> serde_json::Map<String, Value> {
    assert!(o.status.success(), "coop failed: {}", stderr(o));
    let text = stdout(o);
    let mut stream = serde_json::Deserializer::from_str(&text).into_iter::<Value>();
    let first = stream.next().expect("no JSON on stdout").expect("bad JSON");
    assert!(
        stream.next().is_none(),
        "more than one JSON value on stdout: {text}"
    );
    match first {
        Value::Object(m) => m,
        other => panic!("not an object: {other}"),
    }
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

fn vector(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn dynamics_json_matches_the_library() {
    let urdf = two_link();
    let o = two_link_dynamics(&[
        "--q",
        "-0.5,1.2",
        "--qd",
        "0.3,-0.1",
        "--qdd",
        "1,2",
        "--gravity",
        "0,-9.81,0",
        "--json",
    ]);
    let obj = one_json_object(&o);
    let keys: Vec<&str> = obj.keys().map(|k| k.as_str()).collect();
    for k in ["joints", "M", "C", "G", "tau", "pose", "jacobian"] {
        assert!(keys.contains(&k), "missing key {k} in {keys:?}");
    }
    assert_eq!(keys.len(), 7, "{keys:?}");
    assert_eq!(obj["joints"], serde_json::json!(["joint1", "joint2"]));

    let mut chain = Chain::from_urdf_file(&urdf, "base_link", "tool").unwrap();
    chain.set_gravity(Vector3::new(0.0, -9.81, 0.0));
    let mut ws = Workspace::new(&chain);
    let (q, qd, qdd) = ([-0.5, 1.2], [0.3, -0.1], [1.0, 2.0]);
    crba(&chain, &mut ws, &q).unwrap();
    coriolis_matrix(&chain, &mut ws, &q, &qd).unwrap();
    gravity(&chain, &mut ws, &q).unwrap();
    rnea(&chain, &mut ws, &q, &qd, &qdd).unwrap();
    jacobian(&chain, &mut ws, &q).unwrap();
    let m = matrix(&obj["M"]);
    let c = matrix(&obj["C"]);
    for i in 0..2 {
        for j in 0..2 {
            assert_eq!(m[i][j], ws.mass_matrix[(i, j)]);
            assert_eq!(c[i][j], ws.coriolis[(i, j)]);
        }
    }
    assert_eq!(vector(&obj["G"]), ws.gravity_torque.as_slice());
    assert_eq!(vector(&obj["tau"]), ws.tau.as_slice());
    let pose = matrix(&obj["pose"]);
    let h = ws.tip_pose.to_homogeneous();
    assert_eq!(pose.len(), 4);
    for i in 0..4 {
        for j in 0..4 {
            assert_eq!(pose[i][j], h[(i, j)]);
        }
    }
    let jac = matrix(&obj["jacobian"]);
    assert_eq!((jac.len(), jac[0].len()), (6, 2));
    for i in 0..6 {
        for j in 0..2 {
            assert_eq!(jac[i][j], ws.jacobian[(i, j)]);
        }
    }
}

#[test]
fn defaults_are_zero_rates_and_gravity_along_minus_z() {
    let o = two_link_dynamics(&["--q", "0.3,0.2", "--json"]);
    let obj = one_json_object(&o);
    // The arm moves in the x–y plane: gravity along −z does no work, and q̇ = q̈ = 0.
    assert_eq!(vector(&obj["G"]), vec![0.0, 0.0]);
    assert_eq!(vector(&obj["tau"]), vec![0.0, 0.0]);
    assert!(matrix(&obj["C"]).iter().flatten().all(|&x| x == 0.0));
}

#[test]
fn negative_values_both_spellings() {
    let urdf = two_link();
    let base = chain_args(&["dynamics"], &urdf, "base_link", "tool", &["--json"]);
    let mut a = base.to_vec();
    a.extend(["--q", "-0.5,1.2", "--qd", "-1,-2", "--gravity", "0,-9.81,0"]);
    let mut b = base.to_vec();
    b.extend(["--q=-0.5,1.2", "--qd=-1,-2", "--gravity=0,-9.81,0"]);
    let (oa, ob) = (coop(&a), coop(&b));
    assert!(oa.status.success(), "{}", stderr(&oa));
    assert_eq!(stdout(&oa), stdout(&ob));
    let obj = one_json_object(&oa);
    assert!(vector(&obj["G"])[0] != 0.0);
}

#[test]
fn chain_without_joints_takes_an_empty_q() {
    let urdf = two_link();
    let o = coop(&[
        "dynamics", "--urdf", &urdf, "--base", "link2", "--tip", "tool", "--q", "", "--json",
    ]);
    let obj = one_json_object(&o);
    assert_eq!(obj["joints"], serde_json::json!([]));
    assert_eq!(obj["M"], serde_json::json!([]));
    let pose = matrix(&obj["pose"]);
    assert_eq!(pose[0][3], 0.3, "tool sits 0.3 m along link2's x");
}

#[test]
fn table_output_is_readable() {
    let o = two_link_dynamics(&["--q", "0.1,0.2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for s in [
        "joints (base → tip): joint1, joint2",
        "M(q)",
        "C(q, qd)",
        "G(q)",
        "tau",
        "tip pose",
        "Jacobian",
    ] {
        assert!(text.contains(s), "table lacks '{s}':\n{text}");
    }
}

/// Runs a failing command with and without --json: non-zero exit, nothing on stdout, the message
/// on stderr.
fn fails_with(args: &[&str], message: &str) {
    for json in [false, true] {
        let mut a = args.to_vec();
        if json {
            a.push("--json");
        }
        let o = coop(&a);
        assert!(!o.status.success(), "{a:?} should fail");
        assert!(
            stdout(&o).is_empty(),
            "{a:?} printed on stdout: {}",
            stdout(&o)
        );
        let err = stderr(&o);
        assert!(
            err.contains(message),
            "{a:?}: stderr '{err}' lacks '{message}'"
        );
    }
}

#[test]
fn bad_inputs_are_clear_errors() {
    let urdf = two_link();
    let chain = chain_args(&["dynamics"], &urdf, "base_link", "tool", &[]);
    let with = |extra: &[&'static str]| {
        let mut v: Vec<&str> = chain.to_vec();
        v.extend_from_slice(extra);
        v
    };
    fails_with(&with(&["--q", "1,2,3"]), "--q has 3 values, expected 2");
    fails_with(&with(&["--q", "1"]), "joint1, joint2");
    fails_with(
        &with(&["--q", "1,abc"]),
        "--q: entry 1 ('abc') is not a number",
    );
    fails_with(&with(&["--q", "1,,2"]), "is not a number");
    fails_with(&with(&["--q", "nan,0"]), "--q: entry 0 is not finite");
    fails_with(
        &with(&["--q", "0,0", "--qd", "inf,0"]),
        "--qd: entry 0 is not finite",
    );
    fails_with(&with(&["--q", "0,0", "--qdd", "1"]), "--qdd has 1 values");
    fails_with(
        &with(&["--q", "0,0", "--gravity", "0,-9.81"]),
        "--gravity has 2 values, expected 3",
    );
    fails_with(&with(&["--q", ""]), "--q has 0 values, expected 2");
    let bad_tip = chain_args(
        &["dynamics"],
        &urdf,
        "base_link",
        "nowhere",
        &["--q", "0,0"],
    );
    fails_with(&bad_tip, "tip link 'nowhere' does not exist");
    let bad_base = chain_args(&["dynamics"], &urdf, "link2", "link1", &["--q", "0"]);
    fails_with(&bad_base, "tip link 'link1' is not below base link 'link2'");
    fails_with(
        &chain_args(&["dynamics"], "/no/such.urdf", "a", "b", &["--q", "0"]),
        "cannot read URDF file",
    );
}

#[test]
fn a_broken_urdf_file_is_named() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-cli-test");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("negative_mass.urdf");
    let text = std::fs::read_to_string(two_link())
        .unwrap()
        .replace("<mass value=\"1.0\"/>", "<mass value=\"-1.0\"/>");
    std::fs::write(&path, text).unwrap();
    let p = path.display().to_string();
    fails_with(
        &chain_args(&["dynamics"], &p, "base_link", "tool", &["--q", "0,0"]),
        "negative_mass.urdf",
    );
    fails_with(
        &chain_args(&["dynamics"], &p, "base_link", "tool", &["--q", "0,0"]),
        "link 'link2' has negative mass",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bench_dynamics_json_is_one_flat_object() {
    let urdf = two_link();
    let o = coop(&chain_args(
        &["bench", "dynamics"],
        &urdf,
        "base_link",
        "tool",
        &["--iters", "200", "--reps", "3", "--json"],
    ));
    let obj = one_json_object(&o);
    // Exactly the six algorithms (serde_json's map is sorted by key), each a positive number.
    let keys: Vec<&str> = obj.keys().map(|k| k.as_str()).collect();
    assert_eq!(
        keys.join(" "),
        "aba coriolis_matrix crba fk_jacobian gravity rnea"
    );
    for (k, v) in &obj {
        let v = v
            .as_f64()
            .unwrap_or_else(|| panic!("no number for {k}: {v}"));
        assert!(v > 0.0 && v.is_finite(), "{k} = {v}");
    }
}

#[test]
fn bench_dynamics_rejects_bad_options() {
    let urdf = two_link();
    let base = chain_args(&["bench", "dynamics"], &urdf, "base_link", "tool", &[]);
    let mut a = base.to_vec();
    a.extend(["--iters", "0"]);
    fails_with(&a, "--iters: must be at least 1");
    let mut b = base.to_vec();
    b[7] = "tip_missing";
    fails_with(&b, "tip link 'tip_missing' does not exist");
}

/// `coop completions SHELL` prints a completion script that knows the subcommands and flags;
/// an unknown shell is refused.
#[test]
fn completions_for_each_shell() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let o = coop(&["completions", shell]);
        assert!(
            o.status.success(),
            "{shell}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let s = String::from_utf8_lossy(&o.stdout);
        for word in ["sweep", "check", "controller", "force"] {
            assert!(s.contains(word), "{shell} script lacks {word}");
        }
    }
    let o = coop(&["completions", "tcsh"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("invalid value 'tcsh'"));
}
