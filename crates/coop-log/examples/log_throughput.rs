//! Timed logging benchmark: writes what the simulator logs for a two-arm planar run (every
//! `RunLog` channel: 13 signal channels, /tf with 9 frames, /scene) and reports messages/s.
//!
//! ```text
//! cargo run --release -p coop-log --example log_throughput -- \
//!     [--steps 60000] [--every 1] [--frames-every 1] [--compression zstd|lz4|none] [--level 1] [--threads 0] [--f32] [--crcs] [--no-frames]
//! ```
//! `--steps`: control steps (1 kHz: 60000 = a 60-s run); `--every K`: log every K-th step
//! (the logging rate is 1 kHz / K); `--frames-every F`: log /tf and /scene every F-th logged
//! step only; `--level`, `--threads`: zstd level and zstd worker threads;
//! `--f32`: signal numbers at f32 precision; `--crcs`: chunk and data-section CRCs; `--no-frames`: leave out /tf and /scene.

use std::time::Instant;

use coop_log::{
    planar_isometry, read, Compression, LogLevel, LoggerOptions, Precision, RunLog, SignalLayout,
};

// The tests' two-arm planar layout (the paper's pair).
#[path = "../tests/common/mod.rs"]
mod common;

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// CPU time of the calling thread in ns (Linux: /proc/thread-self/schedstat), 0 if unknown.
fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let steps: u64 = arg(&args, "--steps", 60_000);
    let every: u64 = arg(&args, "--every", 1).max(1);
    let frames_every: u64 = arg(&args, "--frames-every", 1).max(1);
    let threads: u32 = arg(
        &args,
        "--threads",
        LoggerOptions::default().compression_threads,
    );
    let level: u32 = arg(&args, "--level", LoggerOptions::default().compression_level);
    let frames = !args.iter().any(|a| a == "--no-frames");
    let chunk_crcs = args.iter().any(|a| a == "--crcs");
    let precision = if args.iter().any(|a| a == "--f32") {
        Precision::F32
    } else {
        Precision::F64
    };
    let compression = match arg(&args, "--compression", "zstd".to_string()).as_str() {
        "lz4" => Compression::Lz4,
        "none" => Compression::None,
        _ => Compression::Zstd,
    };
    let options = LoggerOptions {
        compression,
        compression_level: level,
        compression_threads: threads,
        precision,
        chunk_crcs,
        ..LoggerOptions::default()
    };
    let dir = std::env::temp_dir().join(format!("coop-log-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;

    // 1. One 3-value signal channel: the per-message floor.
    let path = dir.join("signal.mcap");
    let n = 1_000_000u64;
    let cpu0 = thread_cpu_ns();
    let start = Instant::now();
    {
        let mut log = coop_log::Logger::create_with(&path, &options)?;
        let ch = log.add_signal(
            "/v",
            "coop.V",
            "",
            &SignalLayout::flat(&["x", "y", "theta"]),
        )?;
        for k in 0..n {
            let s = k as f64 * 1e-3;
            log.log_signal(&ch, k * 1_000_000, &[s.sin(), s.cos(), s])?;
        }
        log.finish()?;
    }
    let dt = start.elapsed().as_secs_f64();
    let caller = (thread_cpu_ns() - cpu0) as f64 * 1e-9;
    println!(
        "signal (3 fields): {n} messages in {dt:.3} s wall = {:.2} M msg/s; caller thread CPU {caller:.3} s \
         ({:.0} ns/msg); file {:.1} MB",
        n as f64 / dt / 1e6,
        caller / n as f64 * 1e9,
        std::fs::metadata(&path)?.len() as f64 / 1e6
    );

    // 2. A whole run.
    let layout = common::two_arm_layout();
    let path = dir.join("run.mcap");
    let mut poses = Vec::with_capacity(9);
    let cpu0 = thread_cpu_ns();
    let start = Instant::now();
    let stats = {
        let mut log = RunLog::create_with(&path, &layout, &options)?;
        for k in (0..steps).step_by(every as usize) {
            let t = k * 1_000_000;
            let s = k as f64 * 1e-3;
            let v = [0.3 + 0.1 * s.sin(), 0.4 + 0.1 * s.cos(), 0.05 * s];
            let w = [1.5 * s.cos(), -9.81 + s.sin(), 0.01 * s];
            log.object_pose(t, &v)?;
            log.object_velocity(t, &w)?;
            log.reference(t, &v, &w, &v)?;
            log.tracking_error(t, &[1e-4 * s, -2e-4 * s, 3e-5], &w)?;
            log.control(t, &w, &v, &w, &v)?;
            log.sigma(t, &[1e-6 * s, 2e-6, -3e-6 * s])?;
            log.observer(t, &v, &w)?;
            for a in 0..2 {
                log.joint_state(t, a, &v[..2], &w[..2], &v[1..])?;
            }
            log.grasp_forces(t, &[w[0], w[1], -w[0], w[1]])?;
            log.internal_forces(t, &[0.5 * s, 0.0, -0.5 * s, 0.0])?;
            if frames && (k / every) % frames_every == 0 {
                poses.clear();
                poses.push(planar_isometry(v[0], v[1], v[2]));
                for bx in [0.0, 0.6] {
                    let b = planar_isometry(bx, 0.0, 0.0);
                    let l1 = b * planar_isometry(0.0, 0.0, 0.7 + 0.1 * s.sin());
                    let l2 = l1 * planar_isometry(0.3, 0.0, -1.2 + 0.1 * s.cos());
                    poses.extend([b, l1, l2, l2 * planar_isometry(0.3, 0.0, 0.0)]);
                }
                log.frames(t, &poses)?;
            }
            if k % 10_000 == 0 {
                log.event(t, LogLevel::Info, "checkpoint")?;
            }
        }
        log.finish()?
    };
    let dt = start.elapsed().as_secs_f64();
    let caller = (thread_cpu_ns() - cpu0) as f64 * 1e-9;
    println!(
        "run: {steps} steps logged every {every} ({} Hz), frames {frames} every {frames_every}, {:?} level {level} threads {threads} {:?} crcs {chunk_crcs}: \
         {} messages on {} channels in {dt:.3} s wall = {:.2} M msg/s; caller thread CPU {caller:.3} s \
         ({:.0} ns/msg); file {:.1} MB, {} chunks",
        1000 / every,
        compression,
        precision,
        stats.messages,
        stats.channels,
        stats.messages as f64 / dt / 1e6,
        caller / stats.messages as f64 * 1e9,
        stats.file_bytes as f64 / 1e6,
        stats.chunks
    );
    let start = Instant::now();
    let file = read(&path)?;
    let pose = file.messages(coop_log::topics::OBJECT_POSE)?;
    println!(
        "read back: {} channels, {} /object/pose messages decoded in {:.3} s",
        file.channels().len(),
        pose.len(),
        start.elapsed().as_secs_f64()
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
