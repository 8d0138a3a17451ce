//! Table helpers shared by the `dual_arm_spatial` and `three_arm_planar` examples: run a list of
//! scenarios through `coop::sim::run_scenario`, then print one comparison table per group with the
//! summary's figures and, read back from each run's MCAP log, the RMS error after the start
//! transient.

use std::path::{Path, PathBuf};

use coop::sim::metrics::Summary;
use coop::sim::{run_scenario, RunOptions, Scenario};

/// One run: group title, run name, scenario file, controller override.
pub struct RunSpec {
    /// Group (table) the run belongs to.
    pub group: &'static str,
    /// Run name (output directory under the example's runs/ folder).
    pub name: String,
    /// Scenario file.
    pub file: PathBuf,
    /// `--controller` override.
    pub controller: Option<String>,
}

/// A finished run.
pub struct Done {
    /// The spec.
    pub spec: RunSpec,
    /// Its summary.
    pub summary: Summary,
    /// Its MCAP file, when logging was on.
    pub mcap: Option<PathBuf>,
}

/// Runs every spec (errors are printed and make the result false).
pub fn run_all(specs: Vec<RunSpec>, out_root: &Path, no_log: bool) -> (Vec<Done>, bool) {
    let mut done = Vec::new();
    let mut ok = true;
    for spec in specs {
        let scenario = match Scenario::load(&spec.file, spec.controller.as_deref()) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{}: {e}", spec.name);
                ok = false;
                continue;
            }
        };
        let opts = RunOptions {
            out_dir: Some(out_root.join(&spec.name)),
            log_rate: no_log.then_some(0.0),
            ..RunOptions::default()
        };
        match run_scenario(&scenario, opts) {
            Ok(out) => {
                let s = out.summary;
                eprintln!(
                    "{}: {} steps in {:.3} s wall (realtime x{:.1}){}",
                    spec.name,
                    s.control_steps,
                    s.wall_time_s,
                    s.realtime_factor,
                    if s.ok {
                        String::new()
                    } else {
                        format!(", STOPPED: {}", s.reason.clone().unwrap_or_default())
                    }
                );
                let mcap = s.mcap.as_ref().map(PathBuf::from);
                done.push(Done {
                    spec,
                    summary: s,
                    mcap,
                });
            }
            Err(e) => {
                eprintln!("{}: {e}", spec.name);
                ok = false;
            }
        }
    }
    (done, ok)
}

/// Messages of `topic` as (time s, JSON) pairs.
pub fn messages(mcap: &Path, topic: &str) -> Result<Vec<(f64, serde_json::Value)>, String> {
    let log = coop::log::read(mcap).map_err(|e| e.to_string())?;
    let msgs = log.messages(topic).map_err(|e| e.to_string())?;
    Ok(msgs
        .into_iter()
        .map(|m| (m.log_time as f64 * 1e-9, m.value))
        .collect())
}

/// The numbers of a flat JSON object, in the given key order.
pub fn fields(v: &serde_json::Value, keys: &[&str]) -> Vec<f64> {
    keys.iter()
        .map(|k| {
            v.get(*k)
                .and_then(serde_json::Value::as_f64)
                .unwrap_or(f64::NAN)
        })
        .collect()
}

/// RMS of ‖e_pos‖ and of ‖e_rot‖ (position = the first `npos` axes) over the logged samples with
/// t ≥ `from`, read from `/tracking_error`.
pub fn rms_after(mcap: &Path, axes: &[&str], npos: usize, from: f64) -> Result<(f64, f64), String> {
    let msgs = messages(mcap, "/tracking_error")?;
    let (mut sp, mut sr, mut n) = (0.0, 0.0, 0usize);
    for (t, v) in msgs.iter().filter(|(t, _)| *t >= from - 1e-9) {
        let _ = t;
        let e = fields(&v["pose"], axes);
        sp += e[..npos].iter().map(|x| x * x).sum::<f64>();
        sr += e[npos..].iter().map(|x| x * x).sum::<f64>();
        n += 1;
    }
    if n == 0 {
        return Err(format!("no /tracking_error samples after {from} s"));
    }
    Ok(((sp / n as f64).sqrt(), (sr / n as f64).sqrt()))
}

/// RMS of the norm of the rotation part (axes `npos..`) of a per-axis RMS vector.
pub fn rot_norm(per_axis: &[f64], npos: usize) -> f64 {
    per_axis[npos..].iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Prints one table per group.
pub fn print_tables(done: &[Done], groups: &[&str], axes: &[&str], npos: usize, after: f64) {
    for g in groups {
        let rows: Vec<&Done> = done.iter().filter(|d| d.spec.group == *g).collect();
        if rows.is_empty() {
            continue;
        }
        println!("\n{g}\n");
        println!(
            "| run | RMS ‖e_p‖ | RMS ‖e_R‖ | RMS ‖e_p‖ t≥{after} s | RMS ‖e_R‖ t≥{after} s | max ‖e_p‖ | final ‖e_p‖ | final max|e_R,i| | settle s | observer RMS err | step µs | RTF | ok |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for d in rows {
            let s = &d.summary;
            let (ap, ar) = match &d.mcap {
                Some(p) => match rms_after(p, axes, npos, after) {
                    Ok((a, b)) => (format!("{a:.3e}"), format!("{b:.3e}")),
                    Err(e) => {
                        eprintln!("{}: {e}", d.spec.name);
                        ("-".into(), "-".into())
                    }
                },
                None => ("-".into(), "-".into()),
            };
            let obs = match (&s.observer_rms_error, s.observer_relative_rms_error) {
                (Some(e), Some(r)) => format!(
                    "{:.2e} ({:.0} %)",
                    e.iter().map(|v| v * v).sum::<f64>().sqrt(),
                    100.0 * r
                ),
                _ => "-".into(),
            };
            let fin_r = s.final_error.as_ref().map_or("-".into(), |f| {
                format!("{:.3e}", f[npos..].iter().fold(0.0f64, |m, x| m.max(*x)))
            });
            let fin_p = s
                .final_error_norm_position
                .map_or("-".into(), |f| format!("{f:.3e}"));
            println!(
                "| {} | {:.3e} | {:.3e} | {ap} | {ar} | {:.3e} | {fin_p} | {fin_r} | {} | {obs} | {:.1} | {:.1} | {} |",
                d.spec.name,
                s.rms_error_norm_position,
                rot_norm(&s.rms_error, npos),
                s.max_error_norm_position,
                s.settling_time_s
                    .map_or("never".into(), |x| format!("{x:.3}")),
                1e6 * s.wall_time_s / s.control_steps.max(1) as f64,
                s.realtime_factor,
                if s.ok {
                    "yes".to_string()
                } else {
                    format!("NO ({})", s.reason.clone().unwrap_or_default())
                },
            );
        }
    }
}
