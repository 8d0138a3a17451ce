//! The constrained and the reduced plant agree; the constrained plant keeps its grasps.
use crate::common;

fn run(body: &str, name: &str, controller: &str) -> coop_runs::RunOutcome {
    let (s, _) = common::scenario(name, body, Some(controller));
    common::run_traced(&s).unwrap()
}

#[test]
fn constrained_and_reduced_plants_give_the_same_object_trajectory() {
    for controller in ["ftismc_tuned", "ctc"] {
        let sim = "[simulation]\nduration = 4.0\nsubsteps = 2\n";
        let mut a = run(
            &format!("{sim}plant = \"constrained\"\n"),
            &format!("constrained-{controller}"),
            controller,
        );
        let mut b = run(
            &format!("{sim}plant = \"reduced\"\n"),
            &format!("reduced-{controller}"),
            controller,
        );
        let (ta, tb) = crate::common::ok_traces(&mut a, &mut b);
        assert_eq!(ta.t.len(), tb.t.len());
        let mut worst = 0.0f64;
        for (pa, pb) in ta.pose.iter().zip(&tb.pose) {
            let d = ((pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2)).sqrt();
            worst = worst.max(d);
        }
        eprintln!(
            "{controller}: max object position difference {worst:.3e} m, constraint violation {:.3e} m",
            a.summary.max_constraint_violation
        );
        assert!(
            worst < 1e-6,
            "{controller}: object positions differ by {worst:.3e} m"
        );
        // Both plants produce the internal forces of the same motion.
        let fi = ta
            .internal_force
            .iter()
            .zip(&tb.internal_force)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            fi < 1e-3,
            "{controller}: internal forces differ by {fi:.3e} N"
        );
        assert!(
            a.summary.max_constraint_violation < 1e-8,
            "{controller}: constraint violation {:.3e} m",
            a.summary.max_constraint_violation
        );
        // Baumgarte stabilisation alone (no post-step projection) also keeps the grasps.
        let c = run(
            &format!("{sim}plant = \"constrained\"\nprojection = false\n"),
            &format!("baumgarte-{controller}"),
            controller,
        );
        eprintln!(
            "{controller}: Baumgarte only: constraint violation {:.3e} m",
            c.summary.max_constraint_violation
        );
        assert!(c.summary.max_constraint_violation < 1e-8);
        // The run did something: the start error was corrected.
        assert!(a.summary.max_error_norm_position > 0.02);
        assert!(a.summary.final_error_norm_position.unwrap() < 0.01);
    }
}

#[test]
fn dormand_prince_agrees_with_rk4() {
    let a = run("[simulation]\nduration = 2.0\nsubsteps = 2\n", "rk4", "ctc");
    let b = run(
        "[simulation]\nduration = 2.0\nintegrator = \"dopri5\"\nrtol = 1e-10\natol = 1e-12\n",
        "dopri5",
        "ctc",
    );
    let (ta, tb) = (a.trace.unwrap(), b.trace.unwrap());
    let worst = ta
        .pose
        .iter()
        .zip(&tb.pose)
        .map(|(p, q)| (p[0] - q[0]).abs().max((p[1] - q[1]).abs()))
        .fold(0.0, f64::max);
    eprintln!("RK4 vs Dormand–Prince: {worst:.3e} m");
    assert!(
        worst < 1e-7,
        "RK4 and Dormand–Prince differ by {worst:.3e} m"
    );
}

#[test]
fn squeeze_setpoint_is_the_internal_force_the_plant_produces() {
    // No disturbance, so the distribution's compensation of the arms' own dynamics is exact and
    // the plant's internal grasp force equals the squeeze set-point (5 N along the grasp line).
    let body =
        "[disturbance]\n[simulation]\nduration = 1.0\ninternal_force = [5.0, 0.0, -5.0, 0.0]\n";
    for plant in ["constrained", "reduced"] {
        let o = run(
            &format!("{body}plant = \"{plant}\"\n"),
            &format!("squeeze-{plant}"),
            "ctc",
        );
        let tr = o.trace.unwrap();
        let expected = 50f64.sqrt();
        let worst = tr
            .internal_force
            .iter()
            .map(|f| (f - expected).abs())
            .fold(0.0, f64::max);
        eprintln!("{plant}: internal force norm within {worst:.3e} N of {expected:.4} N");
        assert!(worst < 1e-6, "{plant}: {worst}");
    }
}
