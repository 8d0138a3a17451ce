//! The paper's findings on a shortened run of the shipped example (the full 60-s numbers are in
//! examples/dual_two_link/README.md): FTISMC tracks better than CTC, CTC better than PD+G; σ stays
//! near zero from t = 0; the tuned FTDO estimates Θ within 10 %; halving the plant step does not
//! change FTISMC's RMS error.
use crate::common;

use coop_runs::{run_scenario, RunOptions};

fn rms(controller: &str, body: &str) -> coop_sim::metrics::Summary {
    let (s, _) = common::scenario(
        &format!("paper-{controller}-{}", body.len()),
        body,
        Some(controller),
    );
    let o = run_scenario(&s, RunOptions::default()).unwrap();
    assert!(o.summary.ok, "{controller}: {:?}", o.summary.reason);
    o.summary
}

#[test]
fn ordering_sigma_observer_and_step_halving() {
    let body = "[simulation]\nduration = 10.0\n[logging]\nrate = 0.0\n";
    let f = rms("ftismc_paper", body);
    let c = rms("ctc", body);
    let p = rms("pd_g", body);
    eprintln!(
        "10 s: RMS ‖e_p‖ FTISMC {:.3e}, CTC {:.3e}, PD+G {:.3e}",
        f.rms_error_norm_position, c.rms_error_norm_position, p.rms_error_norm_position
    );
    assert!(f.rms_error_norm_position < c.rms_error_norm_position);
    assert!(c.rms_error_norm_position < p.rms_error_norm_position);
    // σ(0) = 0 and it stays small from the start (no reaching phase).
    let sigma = f.max_abs_sigma.unwrap();
    assert!(sigma.iter().all(|s| *s < 0.05), "max |σ| {sigma:?}");
    // Tuned observer: RMS of ‖Θ̂ − Θ‖ under 10 % of the RMS of ‖Θ‖.
    let t = rms("ftismc_tuned", body);
    let rel = t.observer_relative_rms_error.unwrap();
    eprintln!(
        "tuned FTDO relative RMS error {rel:.3}, paper FTDO {:.3}",
        f.observer_relative_rms_error.unwrap()
    );
    assert!(rel < 0.10, "tuned FTDO relative error {rel}");
    // Halving the plant step (1 → 2 RK4 substeps per 1-ms period).
    let f2 = rms(
        "ftismc_paper",
        "[simulation]\nduration = 10.0\nsubsteps = 2\n[logging]\nrate = 0.0\n",
    );
    let change =
        (f2.rms_error_norm_position - f.rms_error_norm_position).abs() / f.rms_error_norm_position;
    eprintln!(
        "halving the plant step changes FTISMC's RMS by {:.3e} (relative)",
        change
    );
    assert!(change < 0.05);
}
