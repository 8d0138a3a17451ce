//! Three planar 3-joint arms around a triangular plate with a 5 N-per-grasp squeeze: the internal
//! force in the plant's grasp forces follows its set-point (read back from the run's MCAP log), and
//! the plate tracks.

use std::path::Path;

use coop::sim::{run_scenario, RunOptions, Scenario};
use coop::system::Object;

#[path = "../examples/three_arm_planar/internal_force.rs"]
mod internal_force;

fn run(controller: &str, squeeze: f64) -> (coop::sim::RunOutcome, Scenario, std::path::PathBuf) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/three_arm_planar/common.toml");
    let mut s = Scenario::load(&file, Some(controller)).expect("scenario loads");
    s.simulation.duration = 2.0;
    if let Some(f) = &mut s.simulation.internal_force {
        for v in f.iter_mut() {
            *v *= squeeze;
        }
    }
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("coop_beyond_three_arm_{controller}_{squeeze}"));
    let out = run_scenario(
        &s,
        RunOptions {
            out_dir: Some(dir.clone()),
            log_rate: Some(100.0),
            ..RunOptions::default()
        },
    )
    .expect("run starts");
    (out, s, dir)
}

#[test]
fn internal_force_follows_its_set_point() {
    for squeeze in [1.0, 2.0] {
        let (out, s, dir) = run("ftismc", squeeze);
        assert!(out.summary.ok, "stopped: {:?}", out.summary.reason);
        let object = Object::from_toml_file(&s.object.file).unwrap();
        let f_int = s.simulation.internal_force.clone().unwrap();
        let norm = f_int.iter().map(|v| v * v).sum::<f64>().sqrt();
        let (rms_all, rms_after, max_after) =
            internal_force::internal_force_error(&dir.join("run.mcap"), &object, &f_int, 1.0)
                .unwrap();
        eprintln!(
            "squeeze ×{squeeze}: ‖f_int‖ = {norm:.3} N, internal-force error RMS {rms_all:.3e} N, after 1 s RMS {rms_after:.3e} N, max {max_after:.3e} N; RMS ‖e_p‖ {:.3e} m",
            out.summary.rms_error_norm_position
        );
        // Within 1 % of the set-point's size after the start transient.
        assert!(
            max_after < 0.01 * norm,
            "max error {max_after} N against ‖f_int‖ = {norm} N"
        );
        // Final tracking below 1e-6 m.
        let fin = out.summary.final_error_norm_position.expect("final error");
        assert!(fin < 1e-6, "final ‖e_p‖ = {fin}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
