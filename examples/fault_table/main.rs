//! The fault table of docs/reliability.md ("Faults survived, in numbers"): the dual two-link FTISMC
//! (tuned) run of the paper's Section 6 (examples/dual_two_link/ftismc_tuned.toml, 60 s) under each
//! fault or mismatch coop models, one run each, as a Markdown table on stdout.
//!
//! `cargo run --example fault_table` (add `--release` for speed)
//!
//! Each case is a set of overrides (the `KEY=VALUE` form of docs/sweeps.md) applied by
//! `Scenario::load_with`, so every value goes through the scenario loader's checks.

use std::path::Path;

use coop::sim::{run_scenario, LoadOptions, Override, RunOptions, Scenario};

/// (case, overrides)
const CASES: &[(&str, &[&str])] = &[
    ("nominal", &[]),
    (
        "actuator effectiveness 50 % (left joint 0)",
        &["faults.actuator=[{ arm = \"left\", joint = 0, kind = \"effectiveness\", effectiveness = 0.5, from = 0.0 }]"],
    ),
    (
        "actuator effectiveness 10 % (left joint 0)",
        &["faults.actuator=[{ arm = \"left\", joint = 0, kind = \"effectiveness\", effectiveness = 0.1, from = 0.0 }]"],
    ),
    (
        "torque saturation at 50 % of the URDF limit (50 of 100 N m)",
        &["faults.torque_limit=50.0"],
    ),
    ("object mass +100 %", &["mismatch.object_mass_scale=2.0"]),
    (
        "link masses +20 % (both arms)",
        &["mismatch.link_mass_scale={ left = 1.2, right = 1.2 }"],
    ),
    (
        "link masses −20 % (both arms)",
        &["mismatch.link_mass_scale={ left = 0.8, right = 0.8 }"],
    ),
    (
        "measured object pose noise σ = 1e-5 m / rad, velocity σ = 1e-3 m/s / rad/s",
        &["faults.sensor_noise={ position_std = [1e-5, 1e-5, 1e-5], velocity_std = [1e-3, 1e-3, 1e-3], seed = 1 }"],
    ),
    (
        "17-bit joint encoders: σ_q = 1.4e-5 rad (quantisation), σ_q̇ = 2e-2 rad/s (1-kHz difference)",
        &["faults.joint_noise={ position_std = 1.4e-5, velocity_std = 2e-2, seed = 1 }"],
    ),
    (
        "12-bit joint encoders: σ_q = 4.4e-4 rad, σ_q̇ = 0.63 rad/s",
        &["faults.joint_noise={ position_std = 4.4e-4, velocity_std = 0.63, seed = 1 }"],
    ),
    ("a 5-ms control delay (5 periods)", &["faults.delay=0.005"]),
    (
        "the right grasp slips 5 mm along the object's y axis at t = 30 s",
        &["faults.grasp_slip=[{ arm = \"right\", from = 30.0, offset = [0.0, 0.005, 0.0] }]"],
    ),
    (
        "the right grasp slips 5 mm along the object's x axis at t = 30 s",
        &["faults.grasp_slip=[{ arm = \"right\", from = 30.0, offset = [0.005, 0.0, 0.0] }]"],
    ),
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/dual_two_link/ftismc_tuned.toml");
    println!(
        "| case | ok | RMS ‖e_pos‖ (m) | max ‖e_pos‖ (m) | RMS e_θ (rad) | max abs(e_θ) (rad) | max internal force (N) | max constraint violation (m) | reason |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (case, sets) in CASES {
        let sets = sets
            .iter()
            .map(|s| Override::parse(s))
            .collect::<Result<Vec<_>, _>>()?;
        let options = LoadOptions {
            controller: None,
            sets: &sets,
            relocate: None,
        };
        let s = Scenario::load_with(&file, &options)?;
        let out = run_scenario(&s, RunOptions::default())?;
        let m = &out.summary;
        // The planar object's coordinates are (x, y, θ): θ is the last.
        let theta = m.rms_error.len() - 1;
        println!(
            "| {case} | {} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.1e} | {} |",
            m.ok,
            m.rms_error_norm_position,
            m.max_error_norm_position,
            m.rms_error[theta],
            m.max_error[theta],
            m.max_internal_force,
            m.max_constraint_violation,
            m.reason.as_deref().unwrap_or("")
        );
    }
    Ok(())
}
