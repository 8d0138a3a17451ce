//! The handover table of `handover.toml` (arm c lets go at 1 s, retreats, takes hold again at
//! 2.5 s): tracking error and forces before, while two arms carry, and after, read back from the
//! run's MCAP log (logged at every control step).

use std::path::Path;

use coop::sim::{run_scenario, RunOptions, Scenario};

use crate::internal_force::report::{fields, messages};

/// (label, from, to) of the windows, s.
const WINDOWS: [(&str, f64, f64); 3] = [
    ("before (0.5–1 s, three hold)", 0.5, 1.0),
    ("two carry (1–2.5 s)", 1.0, 2.5),
    ("after (2.5–4 s, three hold)", 2.5, 4.0 + 1e-9),
];

/// Runs `handover.toml` with each controller of `controllers` under `out_root`, prints the
/// table; false when a run failed.
pub fn handover(here: &Path, out_root: &Path, controllers: &[&str]) -> bool {
    let file = here.join("handover.toml");
    println!("\nHandover (handover.toml): arm c releases at 1 s, re-grasps at 2.5 s\n");
    println!("| run | window | RMS ‖e_p‖, m | max ‖e_p‖, m | max |e_θ|, rad | RMS ‖f_int,plant‖, N | max ‖λ_c‖, N |");
    println!("|---|---|---|---|---|---|---|");
    let mut ok = true;
    let mut notes = Vec::new();
    for c in controllers {
        let s = match Scenario::load(&file, Some(c)) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("handover {c}: {e}");
                ok = false;
                continue;
            }
        };
        let dir = out_root.join(format!("handover_{c}"));
        let opts = RunOptions {
            out_dir: Some(dir.clone()),
            log_rate: Some(1000.0),
            ..RunOptions::default()
        };
        let out = match run_scenario(&s, opts) {
            Ok(o) => o,
            Err(e) => {
                eprintln!("handover {c}: {e}");
                ok = false;
                continue;
            }
        };
        match windows(&dir.join("run.mcap")) {
            Ok(rows) => {
                for (label, r) in WINDOWS.iter().zip(rows) {
                    println!(
                        "| {c} | {} | {:.3e} | {:.3e} | {:.3e} | {:.3} | {:.3} |",
                        label.0, r[0], r[1], r[2], r[3], r[4]
                    );
                }
            }
            Err(e) => {
                eprintln!("handover {c}: {e}");
                ok = false;
            }
        }
        let sm = &out.summary;
        ok &= sm.ok;
        for e in &sm.events {
            if matches!(e.kind.name(), "release" | "grasp" | "grasp_failed") {
                notes.push(format!("{c}, t = {} s, {}: {}", e.t, e.kind, e.message));
            }
        }
        notes.push(format!(
            "{c}: max constraint violation {:.3e} m, ok = {}",
            sm.max_constraint_violation, sm.ok
        ));
    }
    println!();
    for n in notes {
        println!("- {n}");
    }
    ok
}

/// Per window: RMS and max ‖e_p‖, max |e_θ|, RMS of the internal-force norm, max ‖λ_c‖.
fn windows(mcap: &Path) -> Result<Vec<[f64; 5]>, String> {
    let err = messages(mcap, "/tracking_error")?;
    let fint = messages(mcap, "/grasp/internal_forces")?;
    let lam = messages(mcap, "/grasp/forces")?;
    let mut out = Vec::new();
    for (_, from, to) in WINDOWS {
        let inside = |t: f64| t >= from - 1e-9 && t < to - 1e-9;
        let (mut s2, mut n, mut max_p, mut max_th) = (0.0, 0usize, 0.0f64, 0.0f64);
        for (t, v) in err.iter().filter(|(t, _)| inside(*t)) {
            let _ = t;
            let e = fields(&v["pose"], &["x", "y", "theta"]);
            let p = (e[0] * e[0] + e[1] * e[1]).sqrt();
            s2 += p * p;
            n += 1;
            max_p = max_p.max(p);
            max_th = max_th.max(e[2].abs());
        }
        let (mut f2, mut nf) = (0.0, 0usize);
        for (_, v) in fint.iter().filter(|(t, _)| inside(*t)) {
            let mut sq = 0.0;
            for a in ["a", "b", "c"] {
                sq += fields(&v[a], &["fx", "fy", "tz"])
                    .iter()
                    .map(|x| x * x)
                    .sum::<f64>();
            }
            f2 += sq;
            nf += 1;
        }
        let mut max_c = 0.0f64;
        for (_, v) in lam.iter().filter(|(t, _)| inside(*t)) {
            let f = fields(&v["c"], &["fx", "fy", "tz"]);
            max_c = max_c.max(f.iter().map(|x| x * x).sum::<f64>().sqrt());
        }
        if n == 0 || nf == 0 {
            return Err(format!("no samples in [{from}, {to}) s"));
        }
        out.push([
            (s2 / n as f64).sqrt(),
            max_p,
            max_th,
            (f2 / nf as f64).sqrt(),
            max_c,
        ]);
    }
    Ok(out)
}
