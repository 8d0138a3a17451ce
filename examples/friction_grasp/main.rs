//! The paper's pair carrying the cube by friction: both grasps are frictional point contacts
//! (μ = 0.5, `grasp_kind = "contact"`), and `simulation.squeeze` presses them on. For FTISMC
//! (tuned gains), CTC and PD+G and a range of squeeze forces, one 10 s run each (no logging):
//! the slip distance, the time slipping, the smallest friction margin, when a contact opened,
//! and the tracking error — the hold/slip threshold as the controllers see it. Then the speed of
//! the contact plant beside the bilateral plant (the same pair with point grasps), measured in
//! this process.
//!
//! `cargo run --release --example friction_grasp`

use std::path::PathBuf;

use coop::sim::metrics::Summary;
use coop::sim::scenario::{LoadOptions, Override};
use coop::sim::{run_scenario, RunOptions, Scenario};

const CONTROLLERS: [(&str, &str); 3] = [
    ("ftismc_tuned", "FTISMC (tuned)"),
    ("ctc", "CTC"),
    ("pd_g", "PD+G"),
];
const SQUEEZE: [f64; 7] = [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0];

fn load(file: &PathBuf, sets: &[Override]) -> Scenario {
    let options = LoadOptions {
        sets,
        ..LoadOptions::default()
    };
    Scenario::load_with(file, &options).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    })
}

fn run(s: &Scenario) -> Summary {
    match run_scenario(s, RunOptions::default()) {
        Ok(o) => o.summary,
        // A run that stops early (the object dropped, the controller failed) still has its
        // summary; only the machinery failing has none.
        Err(e) => {
            eprintln!("{}: {e}", s.name);
            std::process::exit(1)
        }
    }
}

/// The time of the run's first `drop` event (every contact open), if any.
fn first_drop(s: &Summary) -> Option<f64> {
    s.events
        .iter()
        .find(|e| e.kind.name() == "drop")
        .map(|e| e.t)
}

fn set(text: &str) -> Override {
    Override::parse(text).expect("a valid override")
}

fn squeeze(f: f64) -> Override {
    set(&format!("simulation.squeeze={f:?}"))
}

fn main() {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/friction_grasp");
    let mass = 0.2;
    let g = 9.8;
    let mu = 0.5;
    println!(
        "Static hold threshold m g / (2 μ) = {:.3} N (m = {mass} kg, g = {g} m/s², μ = {mu})\n",
        mass * g / (2.0 * mu)
    );
    println!("| controller | squeeze (N) | max slip left / right (mm) | slip time (s) | min friction margin | contact lost (s) | RMS ‖e_pos‖ (mm) | run |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, label) in CONTROLLERS {
        let file = here.join(format!("{name}.toml"));
        for f in SQUEEZE {
            let s = run(&load(&file, &[squeeze(f)]));
            let c = s.contact.clone().expect("contact grasps");
            let slip = c
                .max_slip_distance
                .iter()
                .map(|d| format!("{:.3}", 1e3 * d))
                .collect::<Vec<_>>()
                .join(" / ");
            println!(
                "| {label} | {f:.1} | {slip} | {:.3} | {} | {} | {:.3} | {} |",
                c.slip_time,
                c.min_friction_margin
                    .map_or("—".into(), |m| format!("{m:.3}")),
                c.contact_lost.map_or("never".into(), |t| format!("{t:.3}")),
                1e3 * s.rms_error_norm_position,
                match (s.ok, first_drop(&s)) {
                    (true, _) => "ok".to_string(),
                    // A dropped run goes on to its duration, the arms held (ok = false).
                    (false, Some(t)) if s.duration_s >= s.requested_duration_s - 1e-9 => {
                        format!("dropped at {t:.3} s, arms held to {:.0} s", s.duration_s)
                    }
                    (false, _) => format!("stopped at {:.3} s", s.duration_s),
                }
            );
        }
    }
    // Speed: the same controller and pair, contact grasps (squeeze 6 N, holding) beside point
    // grasps, in this process, best of three.
    let contact = load(&here.join("ftismc_tuned.toml"), &[squeeze(6.0)]);
    let bilateral = load(
        &here.join("../dual_two_link/ftismc_tuned.toml"),
        &[set("simulation.duration=10.0")],
    );
    let best = |s: &Scenario| {
        (0..3)
            .map(|_| run(s).realtime_factor)
            .fold(0.0f64, f64::max)
    };
    let (rc, rb) = (best(&contact), best(&bilateral));
    println!(
        "\nSpeed (FTISMC tuned, 10 s, no logging, best of 3): contact plant x{rc:.0} real time, bilateral plant x{rb:.0} real time"
    );
}
