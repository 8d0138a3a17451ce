//! The `[distribution]` section: the pseudo-inverse by default (summaries and channels as
//! before), the conic program with `kind = "qp"` in `Simulation`, `CooperativeController` and
//! sweeps' overrides; its per-step report, summary fields and events; the loader's refusals.
use crate::common;

use coop_runs::{run_scenario, RunOptions};
use coop_scenario::Scenario;
use coop_sim::{Simulation, TraceSink};

/// The example's scenario with `body` after it (controller ctc), loaded with the overrides.
fn load(name: &str, body: &str, sets: &[&str]) -> Result<Scenario, String> {
    let d = common::tmp(name);
    let include = common::example_dir().join("common.toml");
    let p = d.join(format!("{name}.toml"));
    std::fs::write(
        &p,
        format!(
            "include = {:?}\nname = {name:?}\n[simulation]\nduration = 2.0\n{body}\n",
            include.display().to_string()
        ),
    )
    .unwrap();
    common::load_with_sets(&p, Some("ctc"), sets).map_err(|e| e.to_string())
}

fn summary_json(s: &Scenario) -> serde_json::Value {
    let o = run_scenario(s, RunOptions::default()).unwrap();
    serde_json::to_value(&o.summary).unwrap()
}

#[test]
fn the_default_is_the_pseudo_inverse_and_its_summary_keeps_its_keys() {
    let plain = load("dist-default", "", &[]).unwrap();
    let explicit = load(
        "dist-explicit",
        "[distribution]\nkind = \"pseudo_inverse\"\nobjective = \"least_squeeze\"\n",
        &[],
    )
    .unwrap();
    let (a, b) = (summary_json(&plain), summary_json(&explicit));
    for s in [&a, &b] {
        assert!(s.get("max_qp_solve_us").is_none(), "{s}");
        assert!(s.get("qp_infeasible_steps").is_none(), "{s}");
    }
    // The same run bit for bit (the QP's keys are read only with kind = "qp").
    for k in [
        "rms_error",
        "max_error",
        "max_abs_joint_torque",
        "max_internal_force",
    ] {
        assert_eq!(a[k], b[k], "{k}");
    }
}

/// The trajectory (pose, error, joint angles) of `s` over its duration.
fn trace(s: &Scenario) -> coop_sim::Trace {
    let mut sim = Simulation::new(s).unwrap();
    let id = sim.add_sink(Box::<TraceSink>::default());
    sim.run().unwrap();
    sim.remove_sink::<TraceSink>(id).unwrap().trace
}

#[test]
fn qp_without_binding_bounds_follows_the_pseudo_inverse_and_repeats_bit_for_bit() {
    let pi = load("dist-pi", "", &[]).unwrap();
    let qp = load(
        "dist-qp",
        "",
        &["distribution.kind=qp", "distribution.torque_limit=none"],
    )
    .unwrap();
    let (a, b, c) = (trace(&pi), trace(&qp), trace(&qp));
    assert_eq!(a.t.len(), b.t.len());
    // Same split to the solver's accuracy where nothing binds (track_internal).
    let mut worst = 0.0f64;
    for (x, y) in a.q.iter().zip(&b.q) {
        for (u, v) in x.iter().zip(y) {
            worst = worst.max((u - v).abs());
        }
    }
    assert!(worst < 1e-8, "joint angles differ by {worst:e}");
    assert!(worst > 0.0, "the QP path was not taken");
    // Deterministic: the same run twice gives the same bits.
    assert_eq!(b.q, c.q);
    assert_eq!(b.pose, c.pose);
    assert_eq!(b.u, c.u);
}

#[test]
fn qp_keeps_the_torques_within_the_limit_where_clipping_fails() {
    // |τ| ≤ 6 N m on every joint (the pseudo-inverse's split needs 7.5): clipped after the
    // fact, the object wrench is no longer u and the run drives an arm into a singularity.
    let body = "[faults]\ntorque_limit = 6.0\n";
    let clipped = summary_json(&load("dist-clip", body, &[]).unwrap());
    assert_eq!(clipped["ok"], false, "{clipped}");
    assert!(clipped["saturated_steps"].as_u64().unwrap() > 0);
    let s = load("dist-qp-limit", body, &["distribution.kind=qp"]).unwrap();
    let sum = summary_json(&s);
    assert_eq!(sum["ok"], true, "{sum}");
    // The program's torques are feasible by construction: the limit never clips.
    assert_eq!(sum["saturated_steps"], 0);
    let tau = sum["max_abs_joint_torque"].as_f64().unwrap();
    assert!(tau <= 6.0 && tau > 5.9, "{tau}");
    // Some steps cannot deliver u within the limit: the nearest split, counted, one event.
    let infeasible = sum["qp_infeasible_steps"].as_u64().unwrap();
    assert!(infeasible > 0 && infeasible < 2000, "{infeasible}");
    let events = sum["events"].as_array().unwrap();
    let qp_events: Vec<_> = events
        .iter()
        .filter(|e| e["kind"] == "qp_infeasible")
        .collect();
    assert_eq!(qp_events.len(), 1, "{events:?}");
    let solve = sum["max_qp_solve_us"].as_f64().unwrap();
    assert!(solve > 0.0 && solve.is_finite());
}

#[test]
fn the_distribution_limit_overrides_the_faults_limit_and_the_controller_path_uses_it() {
    // The program bounds at 6.5, the plant clips at 6: the clip bites.
    let s = load(
        "dist-own-limit",
        "[faults]\ntorque_limit = 6.0\n[distribution]\nkind = \"qp\"\ntorque_limit = 6.5\n",
        &[],
    )
    .unwrap();
    let sum = summary_json(&s);
    assert!(sum["saturated_steps"].as_u64().unwrap() > 0, "{sum}");
    // CooperativeController (a robot's loop) gets the program's torques, within its bound.
    let s = load(
        "dist-controller",
        "[distribution]\nkind = \"qp\"\ntorque_limit = 6.0\n",
        &[],
    )
    .unwrap();
    let mut sim = Simulation::new(&s).unwrap();
    let mut ctl = coop_sim::CooperativeController::new(&s).unwrap();
    for _ in 0..300 {
        let tau = ctl
            .step(sim.time(), sim.joint_positions(), sim.joint_velocities())
            .unwrap();
        assert!(tau.iter().all(|t| t.abs() <= 6.0), "{tau:?}");
        sim.step().unwrap();
    }
}

#[test]
fn the_qp_channel_is_logged_only_with_kind_qp() {
    for (name, sets) in [
        ("dist-log-pi", vec![]),
        ("dist-log-qp", vec!["distribution.kind=qp"]),
    ] {
        let s = load(name, "[logging]\nrate = 100.0\n", &sets).unwrap();
        let dir = common::tmp(name).join("out");
        let o = run_scenario(
            &s,
            RunOptions {
                out_dir: Some(dir.clone()),
                ..Default::default()
            },
        )
        .unwrap();
        let log = coop_log::LogFile::open(dir.join("run.mcap")).unwrap();
        let qp = log
            .channels()
            .iter()
            .any(|c| c.topic == coop_sim::distribution::QP_TOPIC);
        assert_eq!(qp, !sets.is_empty(), "{name}");
        if qp {
            let msgs = log.messages(coop_sim::distribution::QP_TOPIC).unwrap();
            // Every logged control step (100 Hz over 2 s) and the final sample.
            assert_eq!(msgs.len(), 201);
            let v = &msgs[10].value;
            assert!(v["solve_us"].as_f64().unwrap() > 0.0, "{v}");
            // Bounds far from binding: the program without torque rows suffices (it has no
            // inequality here, so it is solved at its start point).
            assert_eq!(v["programs"], 1.0, "{v}");
            assert_eq!(v["iterations"], 0.0, "{v}");
            assert_eq!(v["infeasible"], 0.0);
            assert_eq!(v["cone_active"]["left"], 0.0);
            assert_eq!(v["torque_active"]["left_joint1"], 0.0);
        }
        assert!(o.summary.ok);
    }
}

#[test]
fn bad_distribution_keys_and_values_are_refused_with_their_key() {
    for (body, sets, want) in [
        (
            "[distribution]\nkind = \"lp\"\n",
            vec![],
            "unknown variant `lp`",
        ),
        ("[distribution]\nkindd = \"qp\"\n", vec![], "kindd"),
        (
            "[distribution]\nf_min = -1.0\n",
            vec![],
            "`distribution.f_min`",
        ),
        (
            "[distribution]\nf_min = 5.0\nf_max = 2.0\n",
            vec![],
            "`distribution.f_max`",
        ),
        (
            "[distribution]\ntorque_limit = \"effort\"\n",
            vec![],
            "`distribution.torque_limit`",
        ),
        (
            "[distribution]\ntorque_limit = -3.0\n",
            vec![],
            "`distribution.torque_limit`",
        ),
        (
            "[distribution]\ntolerance = 0.0\n",
            vec![],
            "`distribution.tolerance`",
        ),
        (
            "[distribution]\nmax_iter = 0\n",
            vec![],
            "`distribution.max_iter`",
        ),
        (
            "[distribution]\nslack_weight = nan\n",
            vec![],
            "`distribution.slack_weight`",
        ),
        (
            "[distribution]\nfriction_scale = 0.0\n",
            vec![],
            "`distribution.friction_scale`",
        ),
        (
            "[distribution]\nfriction_scale = 1.5\n",
            vec![],
            "`distribution.friction_scale`",
        ),
        (
            "",
            vec!["distribution.friction_scale=nan"],
            "`distribution.friction_scale`",
        ),
        (
            "",
            vec!["distribution.kind=lp"],
            "--set distribution.kind=lp",
        ),
        ("", vec!["distribution.objectiv=least_squeeze"], "objectiv"),
        ("", vec!["distribution.f_max=-1"], "`distribution.f_max`"),
        (
            "",
            vec!["distribution.disturbance_force_bound=-0.1"],
            "`distribution.disturbance_force_bound`",
        ),
        (
            "[distribution]\ndisturbance_torque_bound = inf\n",
            vec![],
            "`distribution.disturbance_torque_bound`",
        ),
        (
            "[distribution]\nobserver = { kind = \"linear\", phi = -1.0 }\n",
            vec![],
            "`distribution.observer`",
        ),
    ] {
        let e = load("dist-bad", body, &sets).unwrap_err();
        assert!(e.contains(want), "{body} {sets:?}: {e}");
    }
    // The file error is located: file, line and key.
    let e = load(
        "dist-bad-line",
        "[distribution]\nkind = \"qp\"\nfmin = 1\n",
        &[],
    )
    .unwrap_err();
    assert!(e.contains("dist-bad-line.toml:7:1"), "{e}");
}

/// examples/friction_grasp's Monte Carlo run that slipped with the program's 40 % friction
/// safety factor (`g0-s14`: the 0.1-kg payload, μ = 0.643 / 0.273, the disturbance's amplitude
/// [0.030, 0.320] N, which the CTC controller and its model do not know), first 2 s.
fn unknown_disturbance_run(extra: &[&str]) -> coop_sim::Summary {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let file = root.join("examples/friction_grasp/ctc.toml");
    let mut sets = vec![
        "object.file=\"payloads/cube_0.10.toml\"",
        "arms.left.friction=0.6433921415600843",
        "arms.right.friction=0.27280947904593916",
        "disturbance.sinusoids.0.amplitude=[0.029563684427804705, 0.3199507240685056, 0.0]",
        "distribution.kind=\"qp\"",
        "distribution.objective=\"least_squeeze\"",
    ];
    sets.extend_from_slice(extra);
    let mut s = common::load_with_sets(&file, None, &sets).unwrap();
    s.simulation.duration = 2.0;
    run_scenario(&s, RunOptions::default()).unwrap().summary
}

/// The largest slip of the two contacts, m.
fn max_slip(s: &coop_sim::Summary) -> f64 {
    let c = s.contact.as_ref().unwrap();
    c.max_slip_distance.iter().copied().fold(0.0, f64::max)
}

/// The plant's contact forces differ from the commanded ones by the disturbance the program does
/// not know: with a friction safety factor of 0.6 the right contact slips (14 mm); with the cones
/// made robust to a disturbance force of at most 0.4 N (the Monte Carlo's bound; the program's
/// cones otherwise the plant's) nothing slips, with a bound below the drawn 0.32 N it does; the
/// distribution's own observer (its Θ̂ in the predicted acceleration) removes the gap once it has
/// an estimate, and the safety factor's margin then holds.
#[test]
fn robust_cones_hold_the_disturbance_the_program_does_not_know() {
    let scaled =
        unknown_disturbance_run(&["distribution.f_min=1.0", "distribution.friction_scale=0.6"]);
    assert!(max_slip(&scaled) > 1e-3, "{:?}", scaled.contact);
    let robust = unknown_disturbance_run(&["distribution.disturbance_force_bound=0.4"]);
    assert_eq!(max_slip(&robust), 0.0, "{:?}", robust.contact);
    let c = robust.contact.as_ref().unwrap();
    assert!(c.min_friction_margin.unwrap() > 0.05, "{c:?}");
    assert_eq!(robust.qp_infeasible_steps, Some(0));
    let short = unknown_disturbance_run(&["distribution.disturbance_force_bound=0.2"]);
    assert!(max_slip(&short) > 1e-3, "{:?}", short.contact);
    let observed = unknown_disturbance_run(&[
        "distribution.f_min=1.0",
        "distribution.friction_scale=0.6",
        "distribution.observer={ kind = \"linear\", phi = 50.0 }",
    ]);
    assert_eq!(max_slip(&observed), 0.0, "{:?}", observed.contact);
}

/// `coop check` with `[distribution] kind = "qp"` reports the program's split (examples/
/// friction_grasp, CTC, least squeeze): with the program's cones at 0.6 μ the smallest friction
/// margin along the path is the program's own 1 − 0.6 (its split sits on its cones, and the check
/// knows the disturbance, so the contact forces are the commanded ones); with robust cones for a
/// 0.4 N disturbance it lies between; no squeeze is required of `simulation.squeeze`, and the
/// program is feasible at every sample. The pseudo-inverse's figures stay as they were.
#[test]
fn check_reports_the_programs_friction_margins() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let file = root.join("examples/friction_grasp/ctc.toml");
    let check = |extra: &[&str]| {
        let mut sets = vec![
            "distribution.kind=\"qp\"",
            "distribution.objective=\"least_squeeze\"",
        ];
        sets.extend_from_slice(extra);
        let s = common::load_with_sets(&file, None, &sets).unwrap();
        coop_runs::feasibility::check(&s, 200).unwrap()
    };
    use coop_runs::feasibility::Level;
    let has = |f: &coop_runs::feasibility::Feasibility, level, text: &str| {
        f.findings
            .iter()
            .any(|x| x.level == level && x.message.contains(text))
    };
    let scaled = check(&["distribution.friction_scale=0.6"]);
    assert_eq!(scaled.problems, 0, "{:?}", scaled.findings);
    assert_eq!(scaled.contacts.len(), 2);
    for c in &scaled.contacts {
        let m = c.min_friction_margin.unwrap().value;
        assert!((m - 0.4).abs() < 1e-6, "{c:?}");
    }
    assert!(has(
        &scaled,
        Level::Ok,
        "feasible at every evaluated sample"
    ));
    assert!(has(
        &scaled,
        Level::Info,
        "the distribution program's split"
    ));
    assert!(!has(&scaled, Level::Ok, "squeeze the reference needs"));
    let sq = scaled.squeeze.clone().unwrap();
    assert!(sq.suffices && sq.required.is_none(), "{sq:?}");
    let robust = check(&["distribution.disturbance_force_bound=0.4"]);
    for c in &robust.contacts {
        let m = c.min_friction_margin.unwrap().value;
        assert!(m > 0.1 && m < 0.4, "{c:?}");
    }
    // The program's cones as the plant's: the split on their edges.
    let edge = check(&[]);
    for c in &edge.contacts {
        let m = c.min_friction_margin.unwrap().value;
        assert!(m.abs() < 1e-6, "{c:?}");
    }
}
