//! Baxter (robots/baxter.urdf, ONE description for both arms): two 7-joint chains from the torso to
//! each gripper hold a box rigidly (n = 7 > t = 6: redundant). Redundancy is resolved with the
//! dynamically consistent operational-space model (coop-system) and a null-space posture task that
//! holds each arm near its start configuration (`[[arms]] posture` in `common.toml`); the example
//! reports tracking errors for FTISMC + FTDO, CTC and PD+G and the joint-space drift from the
//! posture, and shows what happens without the posture task.
//!
//! `cargo run --release --example dual_arm_redundant [-- --kp KP --kd KD]`
//!
//! Every run is `coop_runs::run_scenario` on the scenario files of this directory (what
//! `coop run examples/dual_arm_redundant/<file>.toml` runs); `metrics.rs` measures the drift from the
//! run's trace.

use std::path::Path;

#[path = "metrics.rs"]
#[allow(dead_code)]
mod metrics;

use metrics::{run_redundant, PostureChoice, RedundantOutcome};

fn arg(args: &[String], name: &str, default: f64) -> f64 {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn row(name: &str, o: &RedundantOutcome) -> String {
    let fmt_arms = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.3e}"))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    format!(
        "| {name:<22} | {:>9.3e} | {:>9.3e} | {:>9.3e} | {:>9.3e} | {:>13} | {:>13} | {:>13} | {:>13} | {:>6.1} | {:>5.1} | {}{} |",
        o.rms_position,
        o.rms_orientation,
        o.final_position,
        o.final_orientation,
        fmt_arms(&o.max_drift),
        fmt_arms(&o.final_drift),
        fmt_arms(&o.max_self_motion),
        fmt_arms(&o.max_self_motion_rate),
        o.duration_s,
        o.realtime_factor,
        if o.ok {
            "yes".to_string()
        } else {
            format!("NO: {}", o.reason.clone().unwrap_or_default())
        },
        match o.drift_beyond_2pi_at {
            Some(t) => format!(" (an arm's ‖q−q_p‖ > 2π rad from t = {t:.3} s)"),
            None => String::new(),
        },
    )
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (kp, kd) = (arg(&args, "--kp", 100.0), arg(&args, "--kd", 20.0));
    let gains = PostureChoice::Gains(kp, kd);
    let file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/dual_arm_redundant/common.toml");
    let mut failed = false;
    println!(
        "\nBaxter, two 7-joint arms, posture task kp = {} N m/rad, kd = {} N m s/rad\n",
        kp, kd
    );
    println!("| run                    | RMS ‖e_p‖ | RMS ‖e_R‖ | final ‖e_p‖ | final ‖e_R‖ | max ‖q−q_p‖ L/R | final ‖q−q_p‖ L/R | max self-motion L/R | max self-motion rate L/R | sim s | RTF | ok |");
    println!("|------------------------|-----------|-----------|-----------|-----------|---------------|---------------|---------------|---------------|--------|-------|----|");
    let runs: [(&str, &str, PostureChoice); 6] = [
        ("ftismc", "ftismc", gains),
        ("ctc", "ctc", gains),
        ("pd_g", "pd_g", gains),
        ("ctc_stiff", "ctc_stiff", gains),
        ("pd_g_stiff", "pd_g_stiff", gains),
        ("ftismc_no_posture", "ftismc", PostureChoice::Off),
    ];
    for (name, c, p) in runs {
        match run_redundant(&file, Some(c), None, p) {
            Ok(o) => println!("{}", row(name, &o)),
            Err(e) => {
                eprintln!("{name}: {e}");
                failed = true;
            }
        }
    }
    println!("\nErrors: e_p in m, e_R (rotation vector) in rad; final: max over the last 10 %; q_p = the start joints (posture);");
    println!("drift per arm (left / right) in rad: ‖q − q_p‖ includes the joint motion the task needs; self-motion = ‖(I − J⁺J)(q − q_p)‖ (rad), its rate ‖(I − J⁺J)q̇‖ (rad/s), J the arm's 6×7 task Jacobian;");
    println!(
        "RTF: simulated s per wall s (no logging); NaN: the run stopped before the last 10 %."
    );
    if failed {
        std::process::exit(1);
    }
}
