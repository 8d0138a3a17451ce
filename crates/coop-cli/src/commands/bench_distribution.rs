//! `coop bench distribution`: µs per call of the wrench distribution as a conic program
//! (`CooperativeSystem::distribute_qp`) beside the pseudo-inverse's (`distribute`), over the
//! states of a generated ring of m arms (coop_runs::ring) as it runs (docs/performance.md,
//! "Wrench distribution"): wall-clock quantiles (`p50_us`, `p99_us`, `max_us`) and the
//! thread's on-CPU time per call (`cpu_p50_us`, `cpu_p99_us`; without the waits for a core on a
//! shared machine). With `--instances N --out FILE`, instead writes N random feasible
//! instances of the program with this solver's answers, for a cross-check by another solver.

use std::f64::consts::TAU;
use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use coop_runs::ring::{ring_scenario, RingKind, RingSpec};
use coop_system::{
    ContactCone, CooperativeSystem, ObjectPose, QpContact, QpDistributionOptions, QpObjective,
    SplitMix, WrenchQpInstance, WrenchQpSettings,
};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde_json::{json, Value};

use crate::error::CliError;
use crate::output::{ordered_json_object, print};

/// Which ring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Ring {
    /// Planar 3-joint arms around a disk.
    Planar,
    /// UR5 arms around a box.
    Spatial,
}

/// The program's objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Objective {
    /// Least squeeze (virtual-inertia metric).
    LeastSqueeze,
    /// Nearest the pseudo-inverse's split with the ring's squeeze set-point.
    TrackInternal,
}

/// Arguments of `coop bench distribution`.
#[derive(Debug, Args)]
pub struct BenchDistributionArgs {
    /// Number of arms m (≥ 2).
    #[arg(long, default_value_t = 2)]
    pub arms: usize,
    /// Treat every grasp as a frictional contact (μ = 0.5, f_min = 1 N, its normal towards the
    /// object's centre; spatial grasps soft fingers with μ_t = 0.01 m, planar ones hard): the
    /// program gets its cones. Without it, the grasps are bilateral (torque bounds only).
    #[arg(long)]
    pub contact: bool,
    /// Planar or spatial (UR5) ring.
    #[arg(long, value_enum, default_value_t = Ring::Spatial)]
    pub ring: Ring,
    /// The objective.
    #[arg(long, value_enum, default_value_t = Objective::TrackInternal)]
    pub objective: Objective,
    /// Control steps timed (one call of each distribution per step; ≥ 100).
    #[arg(long, default_value_t = 10_000)]
    pub steps: usize,
    /// Directory holding the ring's URDFs (the repository's `robots/`).
    #[arg(long, value_name = "DIR", default_value = "robots")]
    pub robots: PathBuf,
    /// Write this many random feasible instances with the solver's answers (JSON) to --out,
    /// instead of timing.
    #[arg(long, value_name = "N")]
    pub instances: Option<usize>,
    /// The instances' output file (with --instances).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Seed of the instances.
    #[arg(long, default_value_t = 25)]
    pub seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Removes the ring's scratch directory when dropped.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn bad(arg: &'static str, message: String) -> CliError {
    CliError::BadOption { arg, message }
}

/// The pose slice of `Simulation::object_pose` as an [`ObjectPose`].
fn pose(kind: RingKind, p: &[f64]) -> ObjectPose {
    match kind {
        RingKind::Planar => ObjectPose::planar(p[0], p[1], p[2]),
        RingKind::Spatial => ObjectPose::Spatial(Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(p[6], p[3], p[4], p[5])),
        )),
    }
}

/// The program's options for the ring: torque bounds ± the URDF efforts, contacts if asked.
fn qp_options(sys: &CooperativeSystem, args: &BenchDistributionArgs) -> QpDistributionOptions {
    let asm = sys.assembly();
    let mut tau_max = Vec::new();
    for a in &asm.arms {
        for l in a.chain.joint_limits() {
            tau_max.push(l.effort.unwrap_or(f64::INFINITY));
        }
    }
    let tau_min = tau_max.iter().map(|t| -t).collect();
    let contacts = if args.contact {
        asm.arms
            .iter()
            .zip(sys.grasp_frames())
            .map(|(a, frame)| {
                let p = frame.translation.vector;
                let dir = -Vector3::new(p.x, p.y, p.z).normalize();
                let spatial = a.task_dim == 6;
                Some(QpContact {
                    normal: frame.rotation.inverse() * dir,
                    cone: ContactCone {
                        mu: 0.5,
                        torsional_mu: spatial.then_some(0.01),
                        f_min: 1.0,
                        f_max: f64::INFINITY,
                    },
                })
            })
            .collect()
    } else {
        Vec::new()
    };
    QpDistributionOptions {
        objective: match args.objective {
            Objective::LeastSqueeze => QpObjective::LeastSqueeze,
            Objective::TrackInternal => QpObjective::TrackInternal,
        },
        contacts,
        normal_force: [0.0, f64::INFINITY],
        tau_min,
        tau_max,
        settings: WrenchQpSettings::default(),
    }
}

/// The sorted sample's value at quantile `q` (nearest rank).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

/// Times both distributions over the ring's states; returns the JSON entries.
fn time(args: &BenchDistributionArgs) -> Result<Vec<(&'static str, Value)>, CliError> {
    let kind = match args.ring {
        Ring::Planar => RingKind::Planar,
        Ring::Spatial => RingKind::Spatial,
    };
    let dir = std::env::temp_dir().join(format!("coop-bench-distribution-{}", std::process::id()));
    let _temp = TempDir(dir.clone());
    let spec = RingSpec {
        kind,
        arms: args.arms,
        duration: 1e5,
        robots_dir: args.robots.clone(),
    };
    let sim_err = |e: coop_sim::SimError| {
        bad(
            "--arms/--robots",
            format!("ring of {} {} arms: {e}", args.arms, kind.name()),
        )
    };
    let scenario = ring_scenario(&spec, &dir).map_err(sim_err)?;
    let mut sim = coop_sim::Simulation::new(&scenario).map_err(sim_err)?;
    let mut sys = sim.system().clone();
    let sys_err =
        |e: coop_system::SystemError| bad("--arms", format!("ring of {} arms: {e}", args.arms));
    let mut qp = sys
        .qp_distributor(qp_options(&sys, args))
        .map_err(sys_err)?;
    let d = sys.object_dim();
    let (mut t_qp, mut t_pi, mut iters) = (Vec::new(), Vec::new(), Vec::new());
    let (mut c_qp, mut c_pi) = (Vec::new(), Vec::new());
    let (mut infeasible, mut shortcut) = (0usize, 0usize);
    let mut u = vec![0.0; d];
    for step in 0..args.steps {
        sim.step().map_err(sim_err)?;
        let x0 = pose(kind, sim.object_pose());
        sys.update(
            sim.joint_positions(),
            sim.joint_velocities(),
            &x0,
            sim.object_velocity(),
        )
        .map_err(sys_err)?;
        // u = Ω a + Ψ v0 + Γ: hold the object and accelerate it by a rotating 1 m/s² (1 rad/s²).
        let md = sys.model();
        let phase = TAU * step as f64 / 2000.0;
        let a: Vec<f64> = (0..d).map(|k| (phase + k as f64).sin()).collect();
        for (r, ur) in u.iter_mut().enumerate() {
            *ur = md.psi_v0[r] + md.gamma[r] + (0..d).map(|c| md.omega[(r, c)] * a[c]).sum::<f64>();
        }
        let (start, cpu) = (Instant::now(), super::thread_cpu_ns() * 1e-3);
        sys.distribute(&u, None).map_err(sys_err)?;
        t_pi.push(start.elapsed().as_secs_f64() * 1e6);
        c_pi.push(super::thread_cpu_ns() * 1e-3 - cpu);
        let (start, cpu) = (Instant::now(), super::thread_cpu_ns() * 1e-3);
        sys.distribute_qp(&u, None, &mut qp).map_err(sys_err)?;
        t_qp.push(start.elapsed().as_secs_f64() * 1e6);
        c_qp.push(super::thread_cpu_ns() * 1e-3 - cpu);
        iters.push(qp.report().iterations as f64);
        infeasible += qp.report().infeasible as usize;
        shortcut += qp.program().solution().shortcut as usize;
    }
    for v in [&mut t_qp, &mut t_pi, &mut iters, &mut c_qp, &mut c_pi] {
        v.sort_by(f64::total_cmp);
    }
    Ok(vec![
        ("p50_us", json!(quantile(&t_qp, 0.5))),
        ("p99_us", json!(quantile(&t_qp, 0.99))),
        ("max_us", json!(t_qp[t_qp.len() - 1])),
        ("iterations_p50", json!(quantile(&iters, 0.5))),
        ("pseudo_inverse_p50_us", json!(quantile(&t_pi, 0.5))),
        ("pseudo_inverse_p99_us", json!(quantile(&t_pi, 0.99))),
        ("cpu_p50_us", json!(quantile(&c_qp, 0.5))),
        ("cpu_p99_us", json!(quantile(&c_qp, 0.99))),
        ("pseudo_inverse_cpu_p50_us", json!(quantile(&c_pi, 0.5))),
        ("infeasible_steps", json!(infeasible)),
        ("shortcut_steps", json!(shortcut)),
        ("steps", json!(args.steps)),
        ("arms", json!(args.arms)),
        ("ring", json!(kind.name())),
        ("contact", json!(args.contact)),
    ])
}

/// Writes `n` random feasible instances (m = 2, 3, 4; planar and spatial; contact and bilateral)
/// and this solver's split of each to `out`.
fn write_instances(n: usize, out: &PathBuf, seed: u64) -> Result<(), CliError> {
    let mut rng = SplitMix::new(seed);
    let mut items = Vec::with_capacity(n);
    for k in 0..n {
        let inst = WrenchQpInstance::random(
            &mut rng,
            2 + k % 3,
            (k / 3) % 2 == 0,
            (k / 6) % 2 == 0,
            false,
        );
        let mut qp = inst
            .build(WrenchQpSettings::default())
            .map_err(|e| bad("--instances", format!("instance {k}: {e}")))?;
        let sol = qp
            .solve()
            .map_err(|e| bad("--instances", format!("instance {k}: {e}")))?;
        items.push(json!({
            "instance": serde_json::to_value(&inst).map_err(|e| bad("--instances", e.to_string()))?,
            "forces": sol.forces.as_slice(),
            "infeasible": sol.infeasible,
        }));
    }
    let text =
        serde_json::to_string(&Value::Array(items)).map_err(|e| bad("--out", e.to_string()))?;
    std::fs::write(out, text)
        .map_err(|e| bad("--out", format!("cannot write {}: {e}", out.display())))
}

/// Runs `coop bench distribution`.
pub fn run(args: &BenchDistributionArgs) -> Result<(), CliError> {
    if let Some(n) = args.instances {
        let Some(out) = &args.out else {
            return Err(bad("--out", "--instances needs --out FILE".into()));
        };
        if n == 0 {
            return Err(bad("--instances", "must be at least 1".into()));
        }
        return write_instances(n, out, args.seed);
    }
    if args.out.is_some() {
        return Err(bad("--out", "only with --instances".into()));
    }
    if args.arms < 2 {
        return Err(bad(
            "--arms",
            format!("must be at least 2, got {}", args.arms),
        ));
    }
    if args.steps < 100 {
        return Err(bad(
            "--steps",
            format!("must be at least 100, got {}", args.steps),
        ));
    }
    if cfg!(debug_assertions) {
        eprintln!("warning: this is a debug build; time a release build (cargo run --release -p coop-cli -- bench distribution …)");
    }
    let entries = time(args)?;
    if args.json {
        return print(&format!("{}\n", ordered_json_object(&entries)));
    }
    let mut text = String::new();
    for (k, v) in &entries {
        text.push_str(&format!("{k:<24} {v}\n"));
    }
    print(&text)
}
