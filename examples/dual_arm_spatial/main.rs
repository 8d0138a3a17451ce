//! Two UR5 arms (robots/ur5.urdf, base_link → tool0, 6 joints each) carry a 2-kg box with rigid
//! grasps along an SE(3) reference that moves and pitches ±0.6 rad (34°) about the world y axis,
//! under a sinusoidal disturbance wrench, with FTISMC + FTDO and the CTC and PD+G baselines (the
//! paper's gains and stiffer ones), nominal and with plant mismatch.
//!
//! `cargo run --release --example dual_arm_spatial [-- --no-log] [NAME...]` writes
//! `runs/dual_arm_spatial/<name>/run.mcap` and `summary.json` and prints one table per group.

use std::path::{Path, PathBuf};

#[path = "report.rs"]
mod report;

use report::{print_tables, run_all, RunSpec};

const CONTROLLERS: [&str; 5] = ["ftismc", "ctc", "pd_g", "ctc_stiff", "pd_g_stiff"];
const NOMINAL: &str = "Nominal plant (the controllers' model is exact)";
const MISMATCH: &str =
    "Plant mismatch: box mass and inertia +50 %, link masses +10 % (left) / -10 % (right)";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let no_log = args.iter().any(|a| a == "--no-log");
    let only: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/dual_arm_spatial");
    let mut specs = Vec::new();
    for (group, file, prefix) in [
        (NOMINAL, "common.toml", ""),
        (MISMATCH, "mismatch.toml", "mismatch_"),
    ] {
        for c in CONTROLLERS {
            specs.push(RunSpec {
                group,
                name: format!("{prefix}{c}"),
                file: here.join(file),
                controller: Some(c.to_string()),
            });
        }
    }
    specs.retain(|s| only.is_empty() || only.iter().any(|o| **o == s.name));
    let out_root = PathBuf::from("runs/dual_arm_spatial");
    let (done, ok) = run_all(specs, &out_root, no_log);
    let axes = ["x", "y", "z", "rx", "ry", "rz"];
    print_tables(&done, &[NOMINAL, MISMATCH], &axes, 3, 2.0);
    println!("\ne_p in m, e_R (rotation-vector error) in rad; final: max over the last 10 %; settle: last time ‖e_p‖ ≥ 1 mm;");
    println!("t≥2 s columns read back from each run's MCAP (100 Hz); observer: RMS ‖Θ̂ − Θ‖ and its ratio to RMS ‖Θ‖;");
    println!("step µs: wall time per control step (plant, model, controller, logging); RTF: simulated s per wall s.");
    println!("Runs written under {}/", out_root.display());
    if !ok {
        std::process::exit(1);
    }
}
