//! `coop bench dynamics`: median ns per call of the rigid-body algorithms.
use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

use clap::Args;
use coop_dynamics::{
    aba, coriolis_matrix, crba, gravity, jacobian, rnea, Chain, DynamicsError, Workspace,
};
use serde_json::Value;

use super::ChainArgs;
use crate::error::CliError;
use crate::output::{ordered_json_object, print};

/// Arguments of `coop bench dynamics`.
#[derive(Debug, Args)]
pub struct BenchDynamicsArgs {
    #[command(flatten)]
    pub chain: ChainArgs,
    /// Calls per timed batch.
    #[arg(long, default_value_t = 200_000)]
    pub iters: usize,
    /// Timed batches per algorithm (the median over them is reported).
    #[arg(long, default_value_t = 7)]
    pub reps: usize,
    /// Number of random states cycled through.
    #[arg(long, default_value_t = 256)]
    pub pool: usize,
    /// Seed of the random states.
    #[arg(long, default_value_t = 42)]
    pub seed: u64,
    /// Time only these algorithms (comma-separated names from: rnea, crba, coriolis_matrix,
    /// gravity, aba, fk_jacobian).
    #[arg(long, value_name = "ALGO,…")]
    pub only: Option<String>,
    /// Print one flat JSON object of median ns per call.
    #[arg(long)]
    pub json: bool,
}

/// The algorithms timed, in output order.
pub const ALGORITHMS: [&str; 6] = [
    "rnea",
    "crba",
    "coriolis_matrix",
    "gravity",
    "aba",
    "fk_jacobian",
];

/// splitmix64: small, seedable, good enough for benchmark inputs.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

/// Random states like the Pinocchio harness: q ~ U(−1.5, 1.5), q̇, q̈ ~ U(−1, 1), τ ~ U(−5, 5).
struct Pool {
    n: usize,
    len: usize,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    tau: Vec<f64>,
}

impl Pool {
    fn new(n: usize, len: usize, seed: u64) -> Pool {
        let mut rng = Rng(seed);
        let mut fill = |lo, hi| {
            (0..n * len)
                .map(|_| rng.uniform(lo, hi))
                .collect::<Vec<_>>()
        };
        let q = fill(-1.5, 1.5);
        let qd = fill(-1.0, 1.0);
        let qdd = fill(-1.0, 1.0);
        let tau = fill(-5.0, 5.0);
        Pool {
            n,
            len,
            q,
            qd,
            qdd,
            tau,
        }
    }
    #[inline(always)]
    fn get(&self, k: usize) -> (&[f64], &[f64], &[f64], &[f64]) {
        let i = (k % self.len) * self.n;
        let r = i..i + self.n;
        (
            &self.q[r.clone()],
            &self.qd[r.clone()],
            &self.qdd[r.clone()],
            &self.tau[r],
        )
    }
}

/// One algorithm call on sample k.
fn call(
    name: &str,
    chain: &Chain,
    ws: &mut Workspace,
    pool: &Pool,
    k: usize,
) -> Result<(), DynamicsError> {
    let (q, qd, qdd, tau) = pool.get(k);
    match name {
        "rnea" => {
            rnea(chain, ws, q, qd, qdd)?;
            black_box(&ws.tau);
        }
        "crba" => {
            crba(chain, ws, q)?;
            black_box(&ws.mass_matrix);
        }
        "coriolis_matrix" => {
            coriolis_matrix(chain, ws, q, qd)?;
            black_box(&ws.coriolis);
        }
        "gravity" => {
            gravity(chain, ws, q)?;
            black_box(&ws.gravity_torque);
        }
        "aba" => {
            aba(chain, ws, q, qd, tau)?;
            black_box(&ws.qdd);
        }
        _ => {
            jacobian(chain, ws, q)?;
            black_box(&ws.jacobian);
        }
    }
    Ok(())
}

/// (algorithm, timing) pairs in [`ALGORITHMS`] order.
pub type Timings = Vec<(&'static str, Timing)>;

/// Median and minimum ns per call of one algorithm, wall clock and this thread's CPU time.
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    pub median_ns: f64,
    pub min_ns: f64,
    /// Median over the batches of thread CPU time per call (leaves out descheduled time).
    pub cpu_median_ns: f64,
}

fn time_algorithm(
    name: &str,
    chain: &Chain,
    ws: &mut Workspace,
    pool: &Pool,
    iters: usize,
    reps: usize,
) -> Result<Timing, DynamicsError> {
    // Dispatch once per batch: a closure per algorithm keeps the match out of the timed loop.
    macro_rules! batch {
        ($body:expr) => {{
            let mut f = $body;
            for k in 0..iters / 10 + 1 {
                f(k)?;
            }
            let mut per_call = Vec::with_capacity(reps);
            let mut cpu = Vec::with_capacity(reps);
            for _ in 0..reps {
                let c0 = super::thread_cpu_ns();
                let t0 = Instant::now();
                for k in 0..iters {
                    f(k)?;
                }
                per_call.push(t0.elapsed().as_nanos() as f64 / iters as f64);
                cpu.push((super::thread_cpu_ns() - c0) / iters as f64);
            }
            (per_call, cpu)
        }};
    }
    let (mut per_call, mut cpu): (Vec<f64>, Vec<f64>) = match name {
        "rnea" => batch!(|k| {
            let (q, qd, qdd, _) = pool.get(k);
            rnea(chain, ws, black_box(q), black_box(qd), black_box(qdd))
                .map(|_| black_box(&ws.tau))
                .map(drop)
        }),
        "crba" => batch!(|k| {
            let (q, _, _, _) = pool.get(k);
            crba(chain, ws, black_box(q))
                .map(|_| black_box(&ws.mass_matrix))
                .map(drop)
        }),
        "coriolis_matrix" => batch!(|k| {
            let (q, qd, _, _) = pool.get(k);
            coriolis_matrix(chain, ws, black_box(q), black_box(qd))
                .map(|_| black_box(&ws.coriolis))
                .map(drop)
        }),
        "gravity" => batch!(|k| {
            let (q, _, _, _) = pool.get(k);
            gravity(chain, ws, black_box(q))
                .map(|_| black_box(&ws.gravity_torque))
                .map(drop)
        }),
        "aba" => batch!(|k| {
            let (q, qd, _, tau) = pool.get(k);
            aba(chain, ws, black_box(q), black_box(qd), black_box(tau))
                .map(|_| black_box(&ws.qdd))
                .map(drop)
        }),
        _ => batch!(|k| {
            let (q, _, _, _) = pool.get(k);
            jacobian(chain, ws, black_box(q))
                .map(|_| black_box(&ws.jacobian))
                .map(drop)
        }),
    };
    per_call.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    Ok(Timing {
        median_ns: median(&per_call),
        min_ns: per_call[0],
        cpu_median_ns: median(&cpu),
    })
}

fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

/// Times every algorithm; returns (name, timing) in [`ALGORITHMS`] order.
pub fn measure(args: &BenchDynamicsArgs) -> Result<(Chain, Timings), CliError> {
    if args.iters == 0 {
        return Err(CliError::BadOption {
            arg: "--iters",
            message: "must be at least 1".into(),
        });
    }
    if args.reps == 0 {
        return Err(CliError::BadOption {
            arg: "--reps",
            message: "must be at least 1".into(),
        });
    }
    if args.pool == 0 {
        return Err(CliError::BadOption {
            arg: "--pool",
            message: "must be at least 1".into(),
        });
    }
    let chain = args.chain.load()?;
    let pool = Pool::new(chain.dof(), args.pool, args.seed);
    let mut ws = Workspace::new(&chain);
    // Check every algorithm once on every sample before timing (e.g. a massless joint for aba).
    for name in ALGORITHMS {
        for k in 0..args.pool {
            call(name, &chain, &mut ws, &pool, k)?;
        }
    }
    let selected: Vec<&'static str> = match &args.only {
        None => ALGORITHMS.to_vec(),
        Some(list) => {
            let mut v = Vec::new();
            for item in list.split(',').map(str::trim) {
                match ALGORITHMS.iter().find(|a| **a == item) {
                    Some(a) => v.push(*a),
                    None => {
                        return Err(CliError::BadOption {
                            arg: "--only",
                            message: format!(
                                "unknown algorithm '{item}' (known: {})",
                                ALGORITHMS.join(", ")
                            ),
                        })
                    }
                }
            }
            v
        }
    };
    let mut out = Vec::new();
    for name in selected {
        out.push((
            name,
            time_algorithm(name, &chain, &mut ws, &pool, args.iters, args.reps)?,
        ));
    }
    Ok((chain, out))
}

/// Runs `coop bench dynamics`.
pub fn run(args: &BenchDynamicsArgs) -> Result<(), CliError> {
    if cfg!(debug_assertions) {
        eprintln!("warning: this is a debug build; time a release build (cargo run --release -p coop-cli -- bench dynamics …)");
    }
    let (chain, timings) = measure(args)?;
    if args.json {
        let entries: Vec<(&str, Value)> = timings
            .iter()
            .map(|(name, t)| (*name, Value::from((t.median_ns * 10.0).round() / 10.0)))
            .collect();
        return print(&format!("{}\n", ordered_json_object(&entries)));
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} → {} ({} joints), {} calls × {} batches, {} random states (seed {})",
        chain.base_link(),
        chain.tip_link(),
        chain.dof(),
        args.iters,
        args.reps,
        args.pool,
        args.seed
    );
    let _ = writeln!(
        s,
        "{:<16} {:>12} {:>12} {:>14}",
        "algorithm", "median ns", "min ns", "cpu median ns"
    );
    for (name, t) in &timings {
        let _ = writeln!(
            s,
            "{:<16} {:>12.1} {:>12.1} {:>14.1}",
            name, t.median_ns, t.min_ns, t.cpu_median_ns
        );
    }
    print(&s)
}
