//! `[[arms]] posture = { q, kp, kd }`: the null-space posture task of redundant arms through the
//! scenario file (Baxter's two 7-joint arms holding a box rigidly, t = 6 < n = 7).
use std::path::{Path, PathBuf};

use coop_dynamics::{jacobian, Chain, Workspace};
use coop_scenario::Scenario;
use coop_sim::{EventKind, ScenarioError, SimError};
use nalgebra::DVector;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("coop-sim-posture-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const LEFT_Q: &str = "[-0.5302, -0.9038, -0.6543, 1.4794, 0.4271, 1.1405, -2.0455]";
const RIGHT_Q: &str = "[0.2576, -0.5558, 1.2414, 1.4402, -0.9632, 1.3656, -0.8177]";

/// A Baxter scenario (1.5 s, FTISMC, no logging) with `left_extra` / `right_extra` lines added to
/// the two `[[arms]]` tables.
fn baxter(name: &str, left_extra: &str, right_extra: &str) -> PathBuf {
    let r = root();
    let urdf = r.join("robots/baxter.urdf").display().to_string();
    let object = r.join("objects/box_top_grasps.toml").display().to_string();
    // Each arm: the torso to its gripper, rigidly on the box's grasp of its side.
    let arm = |side: &str, q: &str, extra: &str| {
        format!(
            "[[arms]]\nname = \"{side}\"\nurdf = {urdf:?}\nbase_link = \"torso\"\n\
             tip_link = \"{side}_gripper\"\ngrasp = \"{side}\"\ngrasp_kind = \"rigid\"\n\
             initial_joints = {q}\n{extra}\n"
        )
    };
    let (left, right) = (
        arm("left", LEFT_Q, left_extra),
        arm("right", RIGHT_Q, right_extra),
    );
    let text = format!(
        r#"
gravity = [0.0, 0.0, -9.81]
controller = "ftismc"

[object]
file = {object:?}
initial_pose_error = [0.01, 0.0, -0.01, 0.0, 0.0, 0.05]

{left}
{right}

[reference]
kind = "sinusoid"
offset = [0.7, 0.0, 0.0]
amplitude = [0.05, 0.05, 0.05]
frequency = [0.5, 0.5, 1.0]
rotation = [0.0, 0.0, -1.5707963267948966]
rotation_axis = [1.0, 0.0, 0.0]
rotation_amplitude = 0.4
rotation_frequency = 0.5

[controllers.ftismc]
kind = "ftismc"
preset = "tuned"
lambda = 1.0

[simulation]
duration = 1.5
control_period = 0.001

[logging]
rate = 0.0
"#
    );
    let d = tmp(name);
    let p = d.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// Per arm, the largest ‖q(t) − q(0)‖ over the run (7 joints each).
fn max_drift(trace: &coop_sim::Trace) -> [f64; 2] {
    let q0 = &trace.q[0];
    let mut out = [0.0f64; 2];
    for q in &trace.q {
        for (arm, o) in out.iter_mut().enumerate() {
            let d: f64 = (0..7)
                .map(|j| (q[7 * arm + j] - q0[7 * arm + j]).powi(2))
                .sum::<f64>()
                .sqrt();
            *o = o.max(d);
        }
    }
    out
}

/// Baxter's two chains (torso → each gripper).
fn chains() -> [Chain; 2] {
    let urdf = root().join("robots/baxter.urdf");
    ["left_gripper", "right_gripper"].map(|tip| Chain::from_urdf_file(&urdf, "torso", tip).unwrap())
}

/// Self-motion of arm `arm` at joints `q` (its 7) relative to `qp`: ‖(I − J⁺J)(q − qp)‖, the part
/// of the displacement in the null space of the 6×7 tip Jacobian J (which does not move the grasp).
fn self_motion(chain: &Chain, q: &[f64], qp: &[f64]) -> f64 {
    let mut ws = Workspace::new(chain);
    jacobian(chain, &mut ws, q).unwrap();
    let j = &ws.jacobian;
    let dq = DVector::from_iterator(7, q.iter().zip(qp).map(|(a, b)| a - b));
    let jjt = j * j.transpose();
    let y = jjt.cholesky().unwrap().solve(&(j * &dq));
    (&dq - j.transpose() * y).norm()
}

/// Per arm, the largest self-motion relative to `qp` (flat, 14) over the run.
fn max_self_motion(trace: &coop_sim::Trace, qp: &[f64]) -> [f64; 2] {
    let ch = chains();
    let mut out = [0.0f64; 2];
    for q in &trace.q {
        for (arm, o) in out.iter_mut().enumerate() {
            let r = 7 * arm..7 * arm + 7;
            *o = o.max(self_motion(&ch[arm], &q[r.clone()], &qp[r]));
        }
    }
    out
}

fn run(p: &Path) -> Result<coop_runs::RunOutcome, SimError> {
    let s = Scenario::load(p, None)?;
    crate::common::run_traced(&s)
}

const GAINS: &str = "posture = { kp = 100.0, kd = 20.0 }";

/// With the posture key the self-motion stays small and the box tracks; without it the unactuated
/// self-motion runs away within the same 1.5 s (and the run says why at t = 0).
#[test]
fn posture_key_bounds_the_self_motion() {
    let with = run(&baxter("with", GAINS, GAINS)).unwrap();
    let sw = &with.summary;
    assert!(sw.ok, "with posture: {:?}", sw.reason);
    assert!(
        !sw.events.iter().any(|e| e.kind == EventKind::Redundancy),
        "{:?}",
        sw.events
    );
    let tw = with.trace.as_ref().unwrap();
    let smw = max_self_motion(tw, &tw.q[0]);
    let without = run(&baxter("without", "", "")).unwrap();
    let tn = without.trace.as_ref().unwrap();
    let smn = max_self_motion(tn, &tn.q[0]);
    let e_last = tw.error.last().unwrap();
    let e_norm = e_last.iter().map(|v| v * v).sum::<f64>().sqrt();
    eprintln!(
        "self-motion with posture {smw:?} rad (max ‖q − q0‖ {:?}), without {smn:?} rad (max ‖q − q0‖ {:?}); final ‖e‖ with {e_norm:.3e}",
        max_drift(tw),
        max_drift(tn)
    );
    let redundancy: Vec<_> = without
        .summary
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Redundancy)
        .collect();
    assert_eq!(redundancy.len(), 2, "{:?}", without.summary.events);
    assert!(redundancy[0].message.contains("arm `left`"));
    for (i, d) in smw.iter().enumerate() {
        assert!(
            *d < 0.1,
            "arm {i}: self-motion {d} rad with the posture task"
        );
    }
    assert!(
        smn.iter().any(|d| *d > 1.0),
        "without a posture task the self-motion should run away: {smn:?}"
    );
    assert!(e_norm < 1e-4, "final tracking error {e_norm:e}");
}

/// `q` absent = the start configuration: giving the start joints explicitly reproduces the run
/// exactly. A different `q` is what the arm is pulled to: the self-motion towards it shrinks.
#[test]
fn explicit_posture_q_is_used() {
    let default = run(&baxter("default", GAINS, GAINS)).unwrap();
    let td = default.trace.as_ref().unwrap();
    let q0 = td.q[0].clone();
    let left = format!("posture = {{ q = {:?}, kp = 100.0, kd = 20.0 }}", &q0[..7]);
    let same = run(&baxter("same", &left, GAINS)).unwrap();
    let ts = same.trace.as_ref().unwrap();
    assert_eq!(
        ts.q, td.q,
        "explicit start joints must give the default posture's run"
    );
    assert_eq!(ts.error, td.error);

    // A posture 0.3 rad away from the start along the left arm's self-motion direction there
    // (the unit null vector of its 6×7 Jacobian).
    let ch = chains();
    let mut ws = Workspace::new(&ch[0]);
    jacobian(&ch[0], &mut ws, &q0[..7]).unwrap();
    // SVD of J padded to 7×7 with a zero row: the right singular vector of the zero singular value.
    let full =
        nalgebra::DMatrix::<f64>::from_fn(
            7,
            7,
            |r, c| if r < 6 { ws.jacobian[(r, c)] } else { 0.0 },
        )
        .svd(false, true);
    let vt = full.v_t.as_ref().unwrap();
    let k = (0..7)
        .min_by(|&a, &b| full.singular_values[a].total_cmp(&full.singular_values[b]))
        .unwrap();
    let n = vt.row(k).transpose();
    assert!((&ws.jacobian * &n).norm() < 1e-9);
    let qp: Vec<f64> = (0..7).map(|j| q0[j] + 0.3 * n[j]).collect();
    let left = format!("posture = {{ q = {qp:?}, kp = 100.0, kd = 20.0 }}");
    let out = run(&baxter("offset", &left, GAINS)).unwrap();
    assert!(out.summary.ok, "{:?}", out.summary.reason);
    let tr = out.trace.as_ref().unwrap();
    let start = self_motion(&ch[0], &tr.q[0][..7], &qp);
    let end = self_motion(&ch[0], &tr.q.last().unwrap()[..7], &qp);
    let end_default = self_motion(&ch[0], &td.q.last().unwrap()[..7], &qp);
    eprintln!(
        "left arm, self-motion relative to the offset posture: {start:.4} rad at t = 0, {end:.4} rad at the end ({end_default:.4} rad with the default posture)"
    );
    assert!(
        end < 0.5 * start && end < 0.5 * end_default,
        "the left arm did not move towards its posture in the null space: {start} → {end} (default {end_default})"
    );
    let e = tr.error.last().unwrap();
    let e_norm = e.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(e_norm < 1e-3, "final tracking error {e_norm:e}");
}

fn invalid_key(e: SimError) -> (String, String) {
    match e {
        SimError::Scenario(ScenarioError::Invalid { key, message, .. }) => (key, message),
        other => panic!("expected an Invalid scenario error, got {other}"),
    }
}

#[test]
fn posture_of_wrong_length_is_rejected() {
    let p = baxter(
        "short",
        "posture = { q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], kp = 100.0, kd = 20.0 }",
        "",
    );
    let e = run(&p).unwrap_err();
    let text = e.to_string();
    let (key, message) = invalid_key(e);
    assert_eq!(key, "arms.left.posture.q", "{text}");
    assert!(
        message.contains("has 6 values") && message.contains("7 joints"),
        "{text}"
    );
}

#[test]
fn negative_gain_unknown_key_and_non_finite_q_are_rejected() {
    let p = baxter("neg", "", "posture = { kp = 100.0, kd = -1.0 }");
    let e = Scenario::load(&p, None).unwrap_err();
    match &e {
        ScenarioError::Invalid { key, .. } => assert_eq!(key, "arms.right.posture.kd", "{e}"),
        other => panic!("{other}"),
    }
    let p = baxter(
        "nan",
        "posture = { q = [0.0, 0.0, nan, 0.0, 0.0, 0.0, 0.0], kp = 1.0, kd = 1.0 }",
        "",
    );
    let e = Scenario::load(&p, None).unwrap_err();
    match &e {
        ScenarioError::Invalid { key, message, .. } => {
            assert_eq!(key, "arms.left.posture.q", "{e}");
            assert!(message.contains("entry 2"), "{e}");
        }
        other => panic!("{other}"),
    }
    let p = baxter("unknown", "posture = { kp = 1.0, kd = 1.0, ki = 1.0 }", "");
    let e = Scenario::load(&p, None).unwrap_err();
    let text = e.to_string();
    assert!(
        matches!(e, ScenarioError::Toml { .. }) && text.contains("ki"),
        "{text}"
    );
    let p = baxter(
        "missing",
        "posture = { q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] }",
        "",
    );
    let e = Scenario::load(&p, None).unwrap_err();
    assert!(e.to_string().contains("kp"), "{e}");
}

/// A posture on an arm without a null space (planar two-link arm on a point grasp: n = t = 2) is an
/// error, not silently ignored.
#[test]
fn posture_on_a_non_redundant_arm_is_rejected() {
    let d = tmp("nonredundant");
    let common = root().join("examples/dual_two_link/common.toml");
    let urdf = root().join("robots/two_link.urdf").display().to_string();
    let left = crate::common::two_link_arm(
        "left",
        &urdf,
        -0.375,
        "[0.5, -1.0]",
        "posture = { kp = 10.0, kd = 1.0 }",
    );
    let right = crate::common::two_link_arm("right", &urdf, 0.375, "[2.6, 1.0]", "");
    let text = format!(
        r#"include = {:?}
{left}
{right}
[simulation]
duration = 0.01
[logging]
rate = 0.0
"#,
        common.display().to_string()
    );
    let p = d.join("nonredundant.toml");
    std::fs::write(&p, text).unwrap();
    let e = run(&p).unwrap_err();
    let text = e.to_string();
    let (key, message) = invalid_key(e);
    assert_eq!(key, "arms.left.posture", "{text}");
    assert!(message.contains("not redundant"), "{text}");
}
