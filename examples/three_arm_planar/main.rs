//! Three planar 3-joint arms (robots/three_link.urdf) hold a triangular plate
//! (objects/triangle_plate.toml) rigidly at its vertices and carry it along a planar reference under
//! a disturbance, squeezing it with a non-zero internal-force set-point (5 N per grasp towards the
//! centre). FTISMC + FTDO against CTC and PD+G; the internal force the plant's grasp forces actually
//! contain is compared with its set-point.
//!
//! `cargo run --release --example three_arm_planar [-- NAME...]` writes
//! `runs/three_arm_planar/<name>/run.mcap` and `summary.json` and prints the tables; the name
//! `handover` selects the handover runs (`handover.toml` with FTISMC and stiff CTC: arm c lets go
//! at 1 s and takes hold again at 2.5 s, `handover.rs`).
//!
//! Internal-force error: the sim logs `/grasp/internal_forces`, the internal part
//! `(I − (Gᵀ)⁺ Gᵀ) λ` of the plant's grasp forces λ. Its target is the internal part of the
//! set-point, `(I − (Gᵀ)⁺ Gᵀ) f_int`, with G (9×3) the grasp map at the logged object angle θ
//! (rows per grasp: [1, 0, −r_y], [0, 1, r_x], [0, 0, 1], r = R(θ) p_grasp; equal load shares).

use std::path::{Path, PathBuf};

#[path = "handover.rs"]
mod handover;
#[path = "internal_force.rs"]
mod internal_force;

use coop::system::Object;
use internal_force::internal_force_error;
use internal_force::report::{print_tables, run_all, RunSpec};

const CONTROLLERS: [&str; 5] = ["ftismc", "ctc", "pd_g", "ctc_stiff", "pd_g_stiff"];
const GROUP: &str = "Three arms, nominal plant, internal-force set-point 5 N per grasp";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let no_log = args.iter().any(|a| a == "--no-log");
    let only: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/three_arm_planar");
    let file = here.join("common.toml");
    let mut specs: Vec<RunSpec> = CONTROLLERS
        .iter()
        .map(|c| RunSpec {
            group: GROUP,
            name: c.to_string(),
            file: file.clone(),
            controller: Some(c.to_string()),
        })
        .collect();
    specs.retain(|s| only.is_empty() || only.iter().any(|o| **o == s.name));
    let out_root = PathBuf::from("runs/three_arm_planar");
    let (done, mut ok) = run_all(specs, &out_root, no_log);
    print_tables(&done, &[GROUP], &["x", "y", "theta"], 2, 2.0);

    let scenario = coop::sim::Scenario::load(&file, None).expect("scenario loads");
    let object = Object::from_toml_file(&scenario.object.file).expect("object loads");
    let f_int = scenario
        .simulation
        .internal_force
        .clone()
        .unwrap_or_else(|| vec![0.0; 9]);
    let norm = f_int.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !done.is_empty() {
        println!("\nInternal force against its set-point (‖f_int‖ = {norm:.3} N; error ‖f_int,plant − (I − (Gᵀ)⁺Gᵀ) f_int‖)\n");
        println!("| run | RMS error, N | RMS error t ≥ 1 s, N | max error t ≥ 1 s, N | max ‖f_int,plant‖ (summary), N |");
        println!("|---|---|---|---|---|");
        for d in &done {
            let Some(p) = &d.mcap else {
                println!(
                    "| {} | - (no MCAP: --no-log) | - | - | {:.3} |",
                    d.spec.name, d.summary.max_internal_force
                );
                continue;
            };
            match internal_force_error(p, &object, &f_int, 1.0) {
                Ok((a, b, c)) => println!(
                    "| {} | {a:.3e} | {b:.3e} | {c:.3e} | {:.3} |",
                    d.spec.name, d.summary.max_internal_force
                ),
                Err(e) => {
                    eprintln!("{}: {e}", d.spec.name);
                    ok = false;
                }
            }
        }
    }
    println!("\ne_p in m, e_R = e_θ in rad; final: max over the last 10 %; settle: last time ‖e_p‖ ≥ 1 mm; forces read back from the MCAP logs (100 Hz).");
    if only.is_empty() || only.iter().any(|o| o.as_str() == "handover") {
        ok &= handover::handover(&here, &out_root, &["ftismc", "ctc_stiff"]);
    }
    println!("Runs written under {}/", out_root.display());
    if !ok {
        std::process::exit(1);
    }
}
