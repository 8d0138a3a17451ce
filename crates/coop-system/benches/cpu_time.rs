//! On-CPU time per call of the hot paths, from the thread's scheduler statistics
//! (/proc/thread-self/schedstat, Linux): unlike criterion's wall-clock figures it excludes the time the
//! thread waits for a core, which matters on a shared 2-core machine. Run:
//! `cargo bench -p coop-system --bench cpu_time [-- LABEL/NAME]` (one row only, e.g.
//! `paper_dual_two_link/update`); `COOP_FIXED_CALLS=N` makes exactly N calls (for callgrind).

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use coop_system::SystemOptions;
use std::hint::black_box;

fn on_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Best of 3 runs, each calling `f` until the thread has spent ≥ 200 ms on a CPU (the kernel's
/// accounting may be tick-based, ~4 ms, so short runs would be coarse).
fn per_call(f: &mut dyn FnMut()) -> Option<f64> {
    // COOP_FIXED_CALLS=N: exactly N calls, no warm-up (for instruction counting with `perf stat`).
    if let Some(n) = std::env::var("COOP_FIXED_CALLS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        let t0 = on_cpu_ns()?;
        for _ in 0..n {
            f();
        }
        return Some((on_cpu_ns()? - t0) as f64 / n.max(1) as f64);
    }
    for _ in 0..2000 {
        f();
    }
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t0 = on_cpu_ns()?;
        let mut n = 0u64;
        let mut t1 = t0;
        while t1 - t0 < 200_000_000 {
            for _ in 0..1000 {
                f();
            }
            n += 1000;
            t1 = on_cpu_ns()?;
        }
        best = best.min((t1 - t0) as f64 / n as f64);
    }
    Some(best)
}

fn run(label: &str, case: Case) {
    let mut sys = system(&case, SystemOptions::default());
    let mut lean = system(
        &case,
        SystemOptions {
            psi_matrix: false,
            ..SystemOptions::default()
        },
    );
    let mut plant = plant(&case);
    let (s, u, fd, tau) = bench_inputs(&case, &mut sys);
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with("--"));
    let want = |name: &str| {
        filter
            .as_ref()
            .map_or(true, |f| format!("{label}/{name}") == *f)
    };
    let mut rows: Vec<(&str, f64)> = Vec::new();
    let mut time = |name: &'static str, f: &mut dyn FnMut()| {
        if want(name) {
            match per_call(f) {
                Some(ns) => rows.push((name, ns)),
                None => println!("{label}/{name}: /proc/thread-self/schedstat not available"),
            }
        }
    };
    time("update", &mut || {
        sys.update(
            black_box(&s.q),
            black_box(&s.qd),
            black_box(&s.x0),
            black_box(&s.v0),
        )
        .unwrap()
    });
    time("update_without_psi_matrix", &mut || {
        lean.update(
            black_box(&s.q),
            black_box(&s.qd),
            black_box(&s.x0),
            black_box(&s.v0),
        )
        .unwrap()
    });
    // The coop-dynamics call `update` makes (`arm_terms`), for all arms, alone; and the four
    // separate algorithms it replaces.
    let chains: Vec<_> = sys
        .assembly()
        .arms
        .iter()
        .map(|a| (a.chain.clone(), a.joint_offset, a.dof))
        .collect();
    let mut wss: Vec<_> = chains
        .iter()
        .map(|(c, _, _)| coop_dynamics::Workspace::new(c))
        .collect();
    time("dynamics_calls", &mut || {
        for ((c, o, n), ws) in chains.iter().zip(wss.iter_mut()) {
            let (q, qd) = (&s.q[*o..o + n], &s.qd[*o..o + n]);
            coop_dynamics::arm_terms(c, ws, black_box(q), black_box(qd)).unwrap();
        }
    });
    // The plant's coop-dynamics call (`plant_terms`: J, J̇q̇, M, h), for all arms, alone.
    time("plant_dynamics_calls", &mut || {
        for ((c, o, n), ws) in chains.iter().zip(wss.iter_mut()) {
            let (q, qd) = (&s.q[*o..o + n], &s.qd[*o..o + n]);
            coop_dynamics::plant_terms(c, ws, black_box(q), black_box(qd)).unwrap();
        }
    });
    time("separate_dynamics_calls", &mut || {
        for ((c, o, n), ws) in chains.iter().zip(wss.iter_mut()) {
            let (q, qd) = (&s.q[*o..o + n], &s.qd[*o..o + n]);
            coop_dynamics::jacobian_dot(c, ws, black_box(q), black_box(qd)).unwrap();
            coop_dynamics::crba(c, ws, q).unwrap();
            coop_dynamics::gravity(c, ws, q).unwrap();
            coop_dynamics::coriolis_matrix(c, ws, q, qd).unwrap();
        }
    });
    time("distribute", &mut || {
        sys.distribute(black_box(&u), None).unwrap();
    });
    time("constrained_accelerations", &mut || {
        plant
            .constrained_accelerations(&s.q, &s.qd, &s.x0, &s.v0, tau.as_slice(), &fd)
            .unwrap();
    });
    for (name, ns) in rows {
        println!(
            "{label}/{name}: {:.3} µs on-CPU per call (best of 3 runs of ≥ 200 ms)",
            ns / 1000.0
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    run("paper_dual_two_link", paper_pair());
    run("dual_panda_box", panda_pair());
}
