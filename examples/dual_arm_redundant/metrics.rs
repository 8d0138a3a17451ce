//! Runs a Baxter scenario of this example through `coop_runs::run_scenario` (the posture task comes
//! from the scenario's `[[arms]] posture` key) and measures, from the run's trace, the tracking
//! errors and how far each redundant arm drifts through its self-motion. Shared by `main.rs` and
//! `tests/beyond_redundant.rs`.

use std::path::Path;

use coop::dynamics::{jacobian, Chain, Workspace};
use coop::sim::scenario::PostureSpec;
use coop::sim::{run_scenario, RunOptions, Scenario};
use nalgebra::{DMatrix, DVector};

/// Which posture task the arms get.
#[derive(Debug, Clone, Copy)]
pub enum PostureChoice {
    /// The scenario file's `posture` keys as written.
    AsInFile,
    /// The file's posture on every arm, with these gains (kp N m/rad, kd N m s/rad).
    Gains(f64, f64),
    /// No posture task on any arm (the keys removed).
    Off,
}

/// What a run measured.
#[derive(Debug, Clone)]
pub struct RedundantOutcome {
    /// Simulated time reached, s.
    pub duration_s: f64,
    /// True when the whole requested duration ran.
    pub ok: bool,
    /// Why the run stopped early.
    pub reason: Option<String>,
    /// RMS of ‖e_p‖ over the samples, m.
    pub rms_position: f64,
    /// RMS of ‖e_R‖ (rotation vector), rad.
    pub rms_orientation: f64,
    /// Max of ‖e_p‖ over the last 10 % of the requested duration, m (NaN when not reached).
    pub final_position: f64,
    /// Max of ‖e_R‖ over the last 10 %, rad (NaN when not reached).
    pub final_orientation: f64,
    /// Per arm: max over the run of ‖q − q(0)‖, rad (q(0): the start joints, the default posture).
    pub max_drift: Vec<f64>,
    /// Per arm: ‖q − q(0)‖ at the last sample, rad.
    pub final_drift: Vec<f64>,
    /// Per arm: max over the run of ‖(I − J⁺J)(q − q(0))‖, the self-motion part of the drift, rad.
    pub max_self_motion: Vec<f64>,
    /// Per arm: max over the run of ‖(I − J⁺J) q̇‖, rad/s.
    pub max_self_motion_rate: Vec<f64>,
    /// The run's realtime factor (simulated s per wall s of the loop; no logging).
    pub realtime_factor: f64,
    /// First sample time at which an arm's ‖q − q(0)‖ exceeds 2π rad (the self-motion ran away), s.
    pub drift_beyond_2pi_at: Option<f64>,
    /// Kinds of the run's events (e.g. `redundancy` for an arm without a posture task).
    pub event_kinds: Vec<String>,
}

/// ‖(I − J⁺J) v‖ with J⁺ = Jᵀ(JJᵀ)⁻¹: the part of `v` in the null space of J (6×n, full row rank).
/// None when JJᵀ is singular.
fn null_part(j: &DMatrix<f64>, v: &DVector<f64>) -> Option<f64> {
    let y = (j * j.transpose()).cholesky()?.solve(&(j * v));
    Some((v - j.transpose() * y).norm())
}

/// Runs `file` with controller `controller` (None: the file's) for `duration` (None: the file's).
pub fn run_redundant(
    file: &Path,
    controller: Option<&str>,
    duration: Option<f64>,
    posture: PostureChoice,
) -> Result<RedundantOutcome, Box<dyn std::error::Error>> {
    let mut s = Scenario::load(file, controller)?;
    if let Some(d) = duration {
        s.simulation.duration = d;
    }
    for a in &mut s.arms {
        match posture {
            PostureChoice::AsInFile => {}
            PostureChoice::Gains(kp, kd) => {
                let q = a.posture.as_ref().and_then(|p| p.q.clone());
                a.posture = Some(PostureSpec { q, kp, kd });
            }
            PostureChoice::Off => a.posture = None,
        }
    }
    let built = coop::sim::setup::build(&s)?;
    let out = run_scenario(
        &s,
        RunOptions {
            keep_trace: true,
            ..RunOptions::default()
        },
    )?;
    let sm = &out.summary;
    let tr = out.trace.as_ref().ok_or("no trace")?;
    let chains: Vec<&Chain> = built.nominal_chains.iter().map(|c| c.as_ref()).collect();
    let dofs: Vec<usize> = chains.iter().map(|c| c.dof()).collect();
    let mut ws: Vec<Workspace> = chains.iter().map(|c| Workspace::new(c)).collect();
    let m = chains.len();
    let (mut max_drift, mut final_drift) = (vec![0.0f64; m], vec![0.0f64; m]);
    let (mut max_sm, mut max_smr) = (vec![0.0f64; m], vec![0.0f64; m]);
    let (mut sum_p, mut sum_r, mut fin_p, mut fin_r) = (0.0, 0.0, f64::NAN, f64::NAN);
    let t_final = 0.9 * s.simulation.duration;
    let mut beyond = None;
    let q0 = tr.q.first().ok_or("empty trace")?.clone();
    for (k, (q, qd)) in tr.q.iter().zip(&tr.qd).enumerate() {
        let e = &tr.error[k];
        let p2: f64 = e[..3].iter().map(|v| v * v).sum();
        let r2: f64 = e[3..].iter().map(|v| v * v).sum();
        sum_p += p2;
        sum_r += r2;
        if sm.ok && tr.t[k] >= t_final {
            fin_p = if fin_p.is_nan() {
                p2.sqrt()
            } else {
                fin_p.max(p2.sqrt())
            };
            fin_r = if fin_r.is_nan() {
                r2.sqrt()
            } else {
                fin_r.max(r2.sqrt())
            };
        }
        let mut o = 0;
        for i in 0..m {
            let n = dofs[i];
            let dq = DVector::from_fn(n, |j, _| q[o + j] - q0[o + j]);
            max_drift[i] = max_drift[i].max(dq.norm());
            final_drift[i] = dq.norm();
            if beyond.is_none() && dq.norm() > std::f64::consts::TAU {
                beyond = Some(tr.t[k]);
            }
            if q[o..o + n].iter().all(|v| v.is_finite()) {
                jacobian(chains[i], &mut ws[i], &q[o..o + n])?;
                let j = &ws[i].jacobian;
                if let Some(v) = null_part(j, &dq) {
                    max_sm[i] = max_sm[i].max(v);
                }
                let qdi = DVector::from_column_slice(&qd[o..o + n]);
                if let Some(v) = null_part(j, &qdi) {
                    max_smr[i] = max_smr[i].max(v);
                }
            }
            o += n;
        }
    }
    let ns = tr.q.len().max(1) as f64;
    Ok(RedundantOutcome {
        duration_s: sm.duration_s,
        ok: sm.ok,
        reason: sm.reason.clone(),
        rms_position: (sum_p / ns).sqrt(),
        rms_orientation: (sum_r / ns).sqrt(),
        final_position: fin_p,
        final_orientation: fin_r,
        max_drift,
        final_drift,
        max_self_motion: max_sm,
        max_self_motion_rate: max_smr,
        realtime_factor: sm.realtime_factor,
        drift_beyond_2pi_at: beyond,
        event_kinds: sm.events.iter().map(|e| e.kind.to_string()).collect(),
    })
}
