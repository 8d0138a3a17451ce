//! `coop bench scaling`: µs per control step of generated rings of m arms (coop_runs::ring), per
//! arm, and the fitted exponent of cost against m (docs/performance.md, "Many arms").
use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use coop_runs::ring::{fitted_exponent, time_ring, write_ring, RingKind, RingSpec, RingTiming};
use coop_system::PlantSolver;
use serde_json::{json, Value};

use crate::error::CliError;
use crate::output::print;

/// Which rings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Rings {
    /// Planar 3-joint arms around a disk.
    Planar,
    /// UR5 arms around a large box.
    Spatial,
    /// Both.
    Both,
}

/// The constrained plant's grasp-force solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Solver {
    /// Block elimination onto the object, O(m) (the default of every run).
    Structured,
    /// The stacked n̄×n̄ system, O(m³) (the test oracle).
    Dense,
}

/// Arguments of `coop bench scaling`.
#[derive(Debug, Args)]
pub struct BenchScalingArgs {
    /// Rings to time.
    #[arg(long, value_enum, default_value_t = Rings::Both)]
    pub rings: Rings,
    /// Numbers of arms, comma-separated (each ≥ 2).
    #[arg(long, value_name = "M,…", default_value = "2,3,4,8,16,32,64")]
    pub arms: String,
    /// Wall-clock length of a timed batch, s (as many control steps as fit).
    #[arg(long, default_value_t = 0.2)]
    pub batch_seconds: f64,
    /// Timed batches per ring (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub batches: usize,
    /// Untimed control steps before the first batch.
    #[arg(long, default_value_t = 20)]
    pub warmup: usize,
    /// Grasp-force solve of the constrained plant.
    #[arg(long, value_enum, default_value_t = Solver::Structured)]
    pub solver: Solver,
    /// Directory holding three_link.urdf and ur5.urdf.
    #[arg(long, value_name = "DIR", default_value = "robots")]
    pub robots: PathBuf,
    /// Also write every ring's scenario files, with `--duration`, into DIR (e.g. to `coop run`
    /// one). The timed runs always use a temporary directory, removed at the end.
    #[arg(long, value_name = "DIR")]
    pub keep: Option<PathBuf>,
    /// Duration of the scenarios written by `--keep`, s.
    #[arg(long, default_value_t = 1.0)]
    pub duration: f64,
    /// Print one JSON object instead of the tables.
    #[arg(long)]
    pub json: bool,
}

fn parse_arms(text: &str) -> Result<Vec<usize>, CliError> {
    let mut out = Vec::new();
    for (index, item) in text.split(',').map(str::trim).enumerate() {
        match item.parse::<usize>() {
            Ok(m) if m >= 2 => out.push(m),
            _ => {
                return Err(CliError::BadOption {
                    arg: "--arms",
                    message: format!("entry {index} ('{item}') is not a whole number ≥ 2"),
                })
            }
        }
    }
    Ok(out)
}

/// A directory of our own under the system's temporary directory, removed on drop.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Times every ring of one kind.
fn time_kind(
    args: &BenchScalingArgs,
    kind: RingKind,
    arms: &[usize],
    dir: &std::path::Path,
) -> Result<Vec<RingTiming>, CliError> {
    let solver = match args.solver {
        Solver::Structured => PlantSolver::Structured,
        Solver::Dense => PlantSolver::Dense,
    };
    let mut out = Vec::new();
    for &m in arms {
        let spec = RingSpec {
            kind,
            arms: m,
            duration: 1e-3,
            robots_dir: args.robots.clone(),
        };
        let err = |source| CliError::Ring {
            kind: kind.name(),
            arms: m,
            source: Box::new(source),
        };
        if let Some(keep) = &args.keep {
            let kept = RingSpec {
                duration: args.duration,
                ..spec.clone()
            };
            write_ring(&kept, keep).map_err(err)?;
        }
        let t = time_ring(
            &spec,
            dir,
            solver,
            args.warmup,
            args.batch_seconds,
            args.batches,
        )
        .map_err(err)?;
        out.push(t);
    }
    Ok(out)
}

/// Per-arm cost at the largest m over that at m = 4 (when both were timed).
fn per_arm_ratio(timings: &[RingTiming], wall: bool) -> Option<f64> {
    let at4 = timings.iter().find(|t| t.arms == 4)?;
    let last = timings.iter().max_by_key(|t| t.arms)?;
    Some((cost(last, wall)? / last.arms as f64) / (cost(at4, wall)? / 4.0))
}

fn table(kind: RingKind, timings: &[RingTiming], s: &mut String) {
    let _ = writeln!(s, "{} ring", kind.name());
    let _ = writeln!(
        s,
        "{:>6} {:>12} {:>12} {:>13} {:>12} {:>16}",
        "arms", "µs/step", "min µs/step", "µs/step/arm", "on-CPU µs", "on-CPU µs/arm"
    );
    for t in timings {
        let cpu = |v: Option<f64>, w: usize, p: usize| {
            v.map_or(format!("{:>w$}", "-"), |c| format!("{c:>w$.p$}"))
        };
        let _ = writeln!(
            s,
            "{:>6} {:>12.1} {:>12.1} {:>13.2} {} {}",
            t.arms,
            t.us_per_step,
            t.min_us_per_step,
            t.us_per_arm(),
            cpu(t.cpu_us_per_step, 12, 1),
            cpu(t.cpu_us_per_step.map(|c| c / t.arms as f64), 16, 2)
        );
    }
    let m = timings.iter().map(|t| t.arms).max().unwrap_or(0);
    for (what, wall) in [("wall clock", true), ("on-CPU", false)] {
        let (p, r) = (exponent(timings, wall), per_arm_ratio(timings, wall));
        if let (Some(p), Some(r)) = (p, r) {
            let _ = writeln!(
                s,
                "{what}: fitted exponent of µs/step against m {p:.2}; per-arm cost at m = {m} / at m = 4: {r:.2}"
            );
        } else if let Some(p) = p {
            let _ = writeln!(s, "{what}: fitted exponent of µs/step against m {p:.2}");
        }
    }
}

/// µs per step, wall clock or on-CPU.
fn cost(t: &RingTiming, wall: bool) -> Option<f64> {
    if wall {
        Some(t.us_per_step)
    } else {
        t.cpu_us_per_step
    }
}

fn exponent(timings: &[RingTiming], wall: bool) -> Option<f64> {
    let pts: Option<Vec<(usize, f64)>> = timings
        .iter()
        .map(|t| cost(t, wall).map(|c| (t.arms, c)))
        .collect();
    fitted_exponent(&pts?)
}

fn json_kind(timings: &[RingTiming]) -> Value {
    json!({
        "arms": timings.iter().map(|t| t.arms).collect::<Vec<_>>(),
        "us_per_step": timings.iter().map(|t| t.us_per_step).collect::<Vec<_>>(),
        "min_us_per_step": timings.iter().map(|t| t.min_us_per_step).collect::<Vec<_>>(),
        "us_per_step_per_arm": timings.iter().map(|t| t.us_per_arm()).collect::<Vec<_>>(),
        "cpu_us_per_step": timings.iter().map(|t| t.cpu_us_per_step).collect::<Vec<_>>(),
        "exponent": exponent(timings, true),
        "per_arm_ratio_to_m4": per_arm_ratio(timings, true),
        "cpu_exponent": exponent(timings, false),
        "cpu_per_arm_ratio_to_m4": per_arm_ratio(timings, false),
    })
}

/// Runs `coop bench scaling`.
pub fn run(args: &BenchScalingArgs) -> Result<(), CliError> {
    if cfg!(debug_assertions) {
        eprintln!("warning: this is a debug build; time a release build (cargo run --release -p coop-cli -- bench scaling …)");
    }
    let arms = parse_arms(&args.arms)?;
    if args.batches == 0 || !(args.batch_seconds.is_finite() && args.batch_seconds > 0.0) {
        return Err(CliError::BadOption {
            arg: "--batches/--batch-seconds",
            message: "need at least one batch of a positive finite length".into(),
        });
    }
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(CliError::BadOption {
            arg: "--duration",
            message: format!("must be a finite number > 0, got {}", args.duration),
        });
    }
    let kinds: &[RingKind] = match args.rings {
        Rings::Planar => &[RingKind::Planar],
        Rings::Spatial => &[RingKind::Spatial],
        Rings::Both => &[RingKind::Planar, RingKind::Spatial],
    };
    let dir = std::env::temp_dir().join(format!("coop-bench-scaling-{}", std::process::id()));
    let _temp = TempDir(dir.clone());
    let mut text = String::new();
    let mut json_out = serde_json::Map::new();
    for &kind in kinds {
        let timings = time_kind(args, kind, &arms, &dir)?;
        if args.json {
            json_out.insert(kind.name().to_string(), json_kind(&timings));
        } else {
            table(kind, &timings, &mut text);
            text.push('\n');
        }
    }
    if args.json {
        return print(&format!("{}\n", Value::Object(json_out)));
    }
    let _ = writeln!(
        text,
        "median of {} batches of ≥ {} s after {} warm-up steps, {:?} solve; per control step",
        args.batches, args.batch_seconds, args.warmup, args.solver
    );
    print(&text)
}
