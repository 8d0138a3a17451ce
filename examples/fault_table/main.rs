//! The fault table of docs/reliability.md ("Faults survived, in numbers"): the dual two-link FTISMC
//! (tuned) run of the paper's Section 6 (examples/dual_two_link/ftismc_tuned.toml, 60 s) under each
//! fault or mismatch coop models, one run each, as a Markdown table on stdout.
//!
//! `cargo run --example fault_table` (add `--release` for speed)
//!
//! Each case is a set of overrides (the `KEY=VALUE` form of docs/sweeps.md) applied by
//! `Scenario::load_with`, so every value goes through the scenario loader's checks. Faults coop has
//! no model of yet are listed with "not modelled".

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
];

/// Faults the issue asks for that coop has no model of.
const NOT_MODELLED: &[&str] = &[
    "joint encoder noise on q and q̇ (coop's sensor noise is on the measured object pose and velocity)",
    "a 5-ms control delay",
    "a grasp slipping (a step change of the grasp offset)",
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/dual_two_link/ftismc_tuned.toml");
    println!(
        "| case | ok | RMS ‖e_pos‖ (m) | max ‖e_pos‖ (m) | max constraint violation (m) | reason |"
    );
    println!("|---|---|---|---|---|---|");
    for (case, sets) in CASES {
        let sets = sets
            .iter()
            .map(|s| Override::parse(s))
            .collect::<Result<Vec<_>, _>>()?;
        let options = LoadOptions {
            controller: None,
            sets: &sets,
        };
        let s = Scenario::load_with(&file, &options)?;
        let out = run_scenario(&s, RunOptions::default())?;
        let m = &out.summary;
        println!(
            "| {case} | {} | {:.3e} | {:.3e} | {:.1e} | {} |",
            m.ok,
            m.rms_error_norm_position,
            m.max_error_norm_position,
            m.max_constraint_violation,
            m.reason.as_deref().unwrap_or("")
        );
    }
    for case in NOT_MODELLED {
        println!("| {case} | not modelled | | | | |");
    }
    Ok(())
}
