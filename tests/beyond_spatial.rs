//! Spatial orientation error at large angles, through the simulator: the dual-UR5 scenario of
//! examples/dual_arm_spatial/ started 100° off about the box's long axis (plus 2 cm), FTISMC + FTDO,
//! constrained plant. The rotation-vector error must start at its full size (no wrap to a smaller
//! angle) and converge; a 160° start must too (past π/2, where a sin-based error would weaken).

use std::path::Path;

use coop::sim::{run_scenario, RunOptions, Scenario};

fn run(start_error: [f64; 6], duration: f64) -> coop::sim::RunOutcome {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/dual_arm_spatial/common.toml");
    let mut s = Scenario::load(&file, Some("ftismc")).expect("scenario loads");
    s.object.initial_pose_error = Some(start_error.to_vec());
    s.simulation.duration = duration;
    run_scenario(
        &s,
        RunOptions {
            keep_trace: true,
            ..RunOptions::default()
        },
    )
    .expect("run starts")
}

fn rot_norm(e: &[f64]) -> f64 {
    (e[3] * e[3] + e[4] * e[4] + e[5] * e[5]).sqrt()
}

fn check(angle: f64) {
    let out = run([0.0, 0.0, 0.02, angle, 0.0, 0.0], 2.5);
    let s = &out.summary;
    assert!(s.ok, "{angle} rad start: stopped: {:?}", s.reason);
    let tr = out.trace.expect("trace");
    let e0 = rot_norm(&tr.error[0]);
    assert!(
        (e0 - angle).abs() < 1e-6,
        "initial rotation error {e0} != {angle} (the tangent-space error must keep the full angle)"
    );
    // Converges: below 1e-4 rad (and 1e-5 m) over the last 0.5 s.
    for (t, e) in tr.t.iter().zip(&tr.error) {
        if *t >= 2.0 {
            assert!(
                rot_norm(e) < 1e-4,
                "{angle} rad start: ‖e_R‖ = {} at t = {t}",
                rot_norm(e)
            );
            let p = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
            assert!(p < 1e-5, "{angle} rad start: ‖e_p‖ = {p} at t = {t}");
        }
    }
    // The rotation error never grows past its start (no reaching overshoot beyond the start angle).
    let max = tr.error.iter().map(|e| rot_norm(e)).fold(0.0f64, f64::max);
    assert!(max <= angle + 1e-6, "{angle} rad start: max ‖e_R‖ = {max}");
    eprintln!(
        "start {angle} rad: final max |e| {:?}, max ‖e_R‖ {max}",
        s.final_error
    );
}

#[test]
fn hundred_degrees_off_converges() {
    check(100f64.to_radians());
}

#[test]
fn hundred_sixty_degrees_off_converges() {
    check(160f64.to_radians());
}
