//! Joint position limits at the start: every shipped example starts and stays inside its URDF
//! limits; the start-pose inverse kinematics wraps angles by whole turns and tries more start
//! guesses inside the limits; a start that needs a joint outside them is an error in `coop run`
//! (`Simulation::new`) and in `coop check`, naming arm, joint, value and limit; `coop check` warns
//! about a redundant arm without a posture task with the text of the event a run logs.
use std::path::{Path, PathBuf};

use coop_runs::feasibility::{check, Level};
use coop_scenario::Scenario;
use coop_sim::{EventKind, SimError, Simulation};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("coop-sim-limits-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The shipped scenario files (not the sweep files, which name a `scenario`), each with the
/// controllers it declares.
fn shipped_scenarios() -> Vec<(PathBuf, Vec<String>)> {
    let mut out = Vec::new();
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root().join("examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        // A crate of its own (examples/impedance) registers its controller kinds in its own
        // binary, which this test cannot load; its arms and references are the shipped ones.
        .filter(|p| !p.join("Cargo.toml").exists())
        .collect();
    dirs.sort();
    for d in dirs {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            let v: toml::Table = text.parse().unwrap();
            if v.contains_key("scenario") || !(v.contains_key("include") || v.contains_key("arms"))
            {
                continue;
            }
            let s = Scenario::load(&f, None).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            out.push((f, s.controllers.keys().cloned().collect()));
        }
    }
    out
}

/// Runs `s` to its end; the first (arm, joint, value, t) outside the URDF position limits.
fn first_outside(s: &Scenario) -> Option<(usize, String, f64, f64)> {
    let mut sim = Simulation::new(s).unwrap();
    let arms: Vec<_> = sim.system().assembly().arms.to_vec();
    loop {
        let q = sim.joint_positions();
        for (i, a) in arms.iter().enumerate() {
            let qa = &q[a.joint_offset..a.joint_offset + a.dof];
            if let Some((j, v)) = coop_system::limits::first_violation(&a.chain, qa) {
                return Some((i, a.chain.joint_names()[j].clone(), v, sim.time()));
            }
        }
        if sim.finished() {
            return None;
        }
        if sim.step().is_err() {
            return None;
        }
    }
}

/// Every file `coop run` takes under examples/, with the controller it selects (and, for each
/// directory's common.toml, every controller it declares), starts and stays inside its URDF's
/// position limits, at every control step of the whole run.
#[test]
fn every_shipped_example_starts_and_stays_inside_its_urdf_limits() {
    let scenarios = shipped_scenarios();
    assert!(scenarios.len() >= 20, "{} scenario files", scenarios.len());
    let mut runs = 0;
    for (f, controllers) in scenarios {
        let mut which: Vec<Option<String>> = vec![None];
        if f.file_name().is_some_and(|n| n == "common.toml") {
            which.extend(controllers.into_iter().map(Some));
        }
        for c in which {
            let s = Scenario::load(&f, c.as_deref()).unwrap();
            let found = first_outside(&s);
            assert!(
                found.is_none(),
                "{} (controller {}): arm {:?}",
                f.display(),
                s.controller,
                found
            );
            runs += 1;
        }
    }
    eprintln!("{runs} runs inside their URDF limits");
}

/// robots/two_link.urdf with joint 2's limits replaced by `[lower, upper]`.
fn two_link_with_elbow_limits(d: &Path, lower: f64, upper: f64) -> PathBuf {
    let text = std::fs::read_to_string(root().join("robots/two_link.urdf")).unwrap();
    let marker = r#"<joint name="joint2""#;
    let at = text.find(marker).unwrap();
    let (head, tail) = text.split_at(at);
    let old = r#"<limit lower="-3.141592653589793" upper="3.141592653589793""#;
    let tail = tail.replacen(
        old,
        &format!(r#"<limit lower="{lower}" upper="{upper}""#),
        1,
    );
    assert_ne!(tail, text[at..], "joint2's limit element");
    let p = d.join("two_link.urdf");
    std::fs::write(&p, format!("{head}{tail}")).unwrap();
    p
}

/// The paper's pair (examples/dual_two_link) for 0.2 s with the left arm on `urdf` and its start
/// guess `left_q`.
fn pair(d: &Path, urdf: &Path, left_q: &str) -> Scenario {
    let ex = root().join("examples/dual_two_link");
    let object = ex.join("object.toml").display().to_string();
    let shipped = root().join("robots/two_link.urdf").display().to_string();
    let urdf = urdf.display().to_string();
    let left = crate::common::two_link_arm("left", &urdf, -0.375, left_q, "");
    let right = crate::common::two_link_arm("right", &shipped, 0.375, "[2.6, 1.0]", "");
    let text = format!(
        r#"
gravity = [0.0, -9.8, 0.0]
controller = "ctc"

[object]
file = {object:?}

{left}
{right}
[reference]
kind = "circle"
center = [0.0, 0.0]
radius = 0.2
rate = 0.1

[controllers.ctc]
kind = "ctc"
kp = 10.0
kd = 20.0

[simulation]
duration = 0.2
control_period = 0.001
"#
    );
    let p = d.join("pair.toml");
    std::fs::write(&p, text).unwrap();
    Scenario::load(&p, None).unwrap()
}

/// A start guess a whole turn away: the start is the same configuration, wrapped into the limits.
#[test]
fn start_angles_are_wrapped_into_the_limits_by_whole_turns() {
    let d = tmp("wrap");
    let urdf = root().join("robots/two_link.urdf");
    let plain = Simulation::new(&pair(&d, &urdf, "[0.5, -1.0]")).unwrap();
    let q_plain = plain.joint_positions().to_vec();
    let turned = format!(
        "[{}, {}]",
        0.5 + std::f64::consts::TAU,
        -1.0 - 2.0 * std::f64::consts::TAU
    );
    let wrapped = Simulation::new(&pair(&d, &urdf, &turned)).unwrap();
    let q = wrapped.joint_positions();
    for (a, b) in q.iter().zip(&q_plain) {
        assert!((a - b).abs() < 1e-9, "{q:?} vs {q_plain:?}");
    }
    assert!(q.iter().all(|v| v.abs() <= std::f64::consts::PI), "{q:?}");
}

/// The guess leads to the elbow branch the limits exclude; another start guess inside the limits
/// finds the other branch, in `coop run` and in `coop check` alike.
#[test]
fn start_guesses_inside_the_limits_find_the_allowed_branch() {
    let d = tmp("branch");
    // Elbow (joint 2) only positive: the shipped guess [0.5, -1.0] converges to a negative elbow.
    let urdf = two_link_with_elbow_limits(&d, 0.0, 3.0);
    let s = pair(&d, &urdf, "[0.5, -1.0]");
    let sim = Simulation::new(&s).unwrap();
    let q = sim.joint_positions();
    assert!(q[1] > 0.0 && q[1] <= 3.0, "{q:?}");
    let f = check(&s, 11).unwrap();
    assert!(f.ok(), "{:?}", f.first_problem());
    let start = f.arms[0].start_joints.as_ref().unwrap();
    assert_eq!(start.as_slice(), &q[..2]);
    // And the elbow stays inside the limits along the run.
    assert!(first_outside(&s).is_none());
}

/// No start inside the limits: `coop run` (Simulation::new) and `coop check` refuse it with the
/// same message, naming arm, joint, value, the limits and the key that fixes it.
#[test]
fn a_start_outside_the_limits_is_refused_by_run_and_check() {
    let d = tmp("outside");
    let urdf = two_link_with_elbow_limits(&d, 0.0, 0.05);
    let s = pair(&d, &urdf, "[0.5, -1.0]");
    let e = match Simulation::new(&s) {
        Err(e @ SimError::OutsideJointLimits { .. }) => e.to_string(),
        Err(e) => panic!("expected OutsideJointLimits, got {e}"),
        Ok(_) => panic!("a start outside the joint limits was accepted"),
    };
    for part in [
        "arm `left`",
        "joint `joint2`",
        "outside its URDF limits [0.0000, 0.0500]",
        "arms.initial_joints",
    ] {
        assert!(e.contains(part), "{part:?} not in: {e}");
    }
    // The value: the elbow of the solution from the guess (negative, about -1 rad).
    let value: f64 = e
        .split("would start at ")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no value in: {e}"));
    assert!(value < -0.5, "{e}");
    let f = check(&s, 11).unwrap();
    assert!(!f.ok());
    let problem = f.first_problem().unwrap();
    assert_eq!(problem, format!("start pose: {e}"));
}

/// `coop check` warns about a redundant arm without a posture task with the text of the
/// `redundancy` event `coop run` logs at t = 0.
#[test]
fn check_warns_about_a_redundant_arm_without_posture_with_the_run_text() {
    let d = tmp("redundant");
    let text = std::fs::read_to_string(root().join("examples/dual_arm_redundant/common.toml"))
        .unwrap()
        .replace("posture = { kp = 100.0, kd = 20.0 }\n", "")
        .replace("../../", &format!("{}/", root().display()))
        .replace("duration = 12.0", "duration = 0.01");
    let p = d.join("no_posture.toml");
    std::fs::write(&p, text).unwrap();
    let s = Scenario::load(&p, None).unwrap();
    let sim = Simulation::new(&s).unwrap();
    let events: Vec<String> = sim
        .summary()
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Redundancy)
        .map(|e| e.message.clone())
        .collect();
    assert_eq!(events.len(), 2, "{events:?}");
    let f = check(&s, 3).unwrap();
    let warnings: Vec<&str> = f
        .findings
        .iter()
        .filter(|x| x.level == Level::Warn)
        .map(|x| x.message.as_str())
        .collect();
    for e in &events {
        assert!(warnings.contains(&e.as_str()), "{e:?} not in {warnings:?}");
    }
}

/// The left elbow's values over a run of `s`: (start, min, max).
pub(crate) fn elbow_range(s: &Scenario) -> (f64, f64, f64) {
    let mut sim = Simulation::new(s).unwrap();
    let q0 = sim.joint_positions()[1];
    let (mut lo, mut hi) = (q0, q0);
    while !sim.finished() {
        sim.step().unwrap();
        let q = sim.joint_positions()[1];
        lo = lo.min(q);
        hi = hi.max(q);
    }
    (q0, lo, hi)
}

/// The paper's pair for `duration` s with the left elbow limited to `[lower, upper]`.
pub(crate) fn pair_with_elbow(
    name: &str,
    lower: f64,
    upper: f64,
    duration: f64,
    extra: &str,
) -> Scenario {
    let d = tmp(name);
    let urdf = two_link_with_elbow_limits(&d, lower, upper);
    let s = pair(&d, &urdf, "[0.5, -1.0]");
    let text = std::fs::read_to_string(&s.path)
        .unwrap()
        .replace("duration = 0.2", &format!("duration = {duration}\n{extra}"));
    std::fs::write(&s.path, text).unwrap();
    Scenario::load(&s.path, None).unwrap()
}

/// A joint the controller drives into its stop stays there: the reference moves the left elbow
/// over a range, the stop sits inside that range, and from the first contact on the elbow never
/// passes the stop by more than 1e-6 rad and rests on it (within 1e-6 rad) while pushed.
#[test]
fn a_joint_pushed_into_its_stop_stays_within_1e_6_rad_of_it() {
    // Unlimited (±π) first: where the elbow goes.
    let free = pair_with_elbow("stop-free", -3.2, 3.2, 5.0, "");
    let (q0, lo, hi) = elbow_range(&free);
    eprintln!("left elbow without a stop: start {q0:.4}, range [{lo:.4}, {hi:.4}] rad");
    assert!(hi - lo > 0.02, "the elbow hardly moves: [{lo}, {hi}]");
    // A stop between the start and the far end of the range the elbow travels.
    let (lower, upper) = if hi - q0 > q0 - lo {
        (-3.2, q0 + 0.5 * (hi - q0))
    } else {
        (q0 - 0.5 * (q0 - lo), 3.2)
    };
    let stop = if upper < 3.2 { upper } else { lower };
    let s = pair_with_elbow("stop-on", lower, upper, 5.0, "");
    assert!(s.simulation.joint_stops());
    // coop check sees the path cross the limit and says what the stop will do.
    let f = check(&s, 51).unwrap();
    assert!(
        f.findings.iter().any(|x| x.level == Level::Warn
            && x.message.contains("arm `left` joint joint2")
            && x.message.contains("joint stop will hold the joint there")),
        "{:?}",
        f.findings
    );
    let mut sim = Simulation::new(&s).unwrap();
    let (mut first_contact, mut worst_beyond, mut resting) = (None, 0.0f64, 0usize);
    let mut steps_after = 0usize;
    while !sim.finished() {
        sim.step().unwrap();
        let q = sim.joint_positions()[1];
        let beyond = if upper < 3.2 { q - stop } else { stop - q };
        if first_contact.is_none() && beyond > -1e-6 {
            first_contact = Some(sim.time());
        }
        if first_contact.is_some() {
            steps_after += 1;
            worst_beyond = worst_beyond.max(beyond);
            if beyond.abs() <= 1e-6 {
                resting += 1;
            }
        }
    }
    let t_contact = first_contact.expect("the elbow never reached its stop");
    eprintln!(
        "stop at {stop:.4} rad, reached at t = {t_contact:.3} s; then at most {worst_beyond:.3e} rad beyond it, within 1e-6 rad of it at {resting} of {steps_after} steps"
    );
    assert!(
        worst_beyond < 1e-6,
        "{worst_beyond:.3e} rad beyond the stop"
    );
    // The reference keeps pushing: the elbow rests on the stop most of the time after contact.
    assert!(resting * 2 > steps_after, "{resting} of {steps_after}");
    let summary = sim.summary();
    assert!(summary.ok, "{:?}", summary.reason);
    // One event, when the elbow first reached the stop.
    let events: Vec<_> = summary
        .events
        .iter()
        .filter(|e| e.kind == EventKind::JointLimit)
        .collect();
    assert_eq!(events.len(), 1, "{:?}", summary.events);
    assert!(
        events[0].message.contains("arm `left` joint `joint2`")
            && events[0].message.contains(&format!("{stop:.4}")),
        "{}",
        events[0].message
    );
    assert!(
        (events[0].t - t_contact).abs() <= 2e-3,
        "{} vs {t_contact}",
        events[0].t
    );
}

/// `simulation.joint_limits = false` gives the plant of before (the elbow passes the stop), and
/// the reduced plant refuses `joint_limits = true`.
#[test]
fn joint_limits_false_lets_the_joint_pass_and_the_reduced_plant_refuses_true() {
    let free = pair_with_elbow("pass-free", -3.2, 3.2, 5.0, "");
    let (q0, lo, hi) = elbow_range(&free);
    let (lower, upper) = if hi - q0 > q0 - lo {
        (-3.2, q0 + 0.5 * (hi - q0))
    } else {
        (q0 - 0.5 * (q0 - lo), 3.2)
    };
    let s = pair_with_elbow("pass-off", lower, upper, 5.0, "joint_limits = false");
    assert!(!s.simulation.joint_stops());
    let (_, lo2, hi2) = elbow_range(&s);
    assert_eq!(
        (lo2, hi2),
        (lo, hi),
        "the plant without stops is the plant of before"
    );
    let d = tmp("reduced-true");
    let urdf = root().join("robots/two_link.urdf");
    let s = pair(&d, &urdf, "[0.5, -1.0]");
    let text = std::fs::read_to_string(&s.path).unwrap().replace(
        "duration = 0.2",
        "duration = 0.2\nplant = \"reduced\"\njoint_limits = true",
    );
    std::fs::write(&s.path, text).unwrap();
    let e = Scenario::load(&s.path, None).unwrap_err().to_string();
    assert!(
        e.contains("simulation.joint_limits") && e.contains("reduced"),
        "{e}"
    );
}

/// The stops go through the structured (O(m)) solve and through the stacked oracle alike: the
/// same run at the stop with `PlantSolver::Dense` gives the same joints.
#[test]
fn stops_agree_between_the_structured_and_the_dense_solve() {
    let s = pair_with_elbow("stop-dense", -1.0614, 3.2, 4.0, "");
    let mut a = Simulation::new(&s).unwrap();
    let mut b = Simulation::new(&s).unwrap();
    assert!(b.set_plant_solver(coop_system::PlantSolver::Dense));
    let mut worst = 0.0f64;
    while !a.finished() {
        a.step().unwrap();
        b.step().unwrap();
        for (x, y) in a.joint_positions().iter().zip(b.joint_positions()) {
            worst = worst.max((x - y).abs());
        }
    }
    let q = a.joint_positions()[1];
    assert!((q + 1.0614).abs() < 1e-6, "elbow at {q}: not on its stop");
    eprintln!("structured vs dense at a stop: max joint difference {worst:.3e} rad");
    assert!(worst < 1e-9, "{worst:.3e} rad");
}
