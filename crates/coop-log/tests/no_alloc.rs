//! Logging a simulation step allocates nothing on the caller's thread (a counting global
//! allocator; allocations of the writer thread, which belong to the mcap crate, are not counted).
//! This test binary has its own global allocator, so it lives in a file of its own.

use coop_log::{LogLevel, RunLog};

mod common;

#[global_allocator]
static GLOBAL: coop_testkit::alloc::Counting = coop_testkit::alloc::Counting;

/// The allocations on this thread of 5000 steps (`step(log, k)` logs step k) after 100 to warm up.
fn steady_allocations(log: &mut RunLog, mut step: impl FnMut(&mut RunLog, u64)) -> u64 {
    for k in 0..100 {
        step(log, k);
    }
    let ((), allocations) = coop_testkit::alloc::count(|| {
        for k in 100..5100 {
            step(log, k);
        }
    });
    allocations
}

#[test]
fn logging_a_step_does_not_allocate() {
    let layout = common::two_arm_layout();
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-log-noalloc.mcap");
    let mut log = RunLog::create(&path, &layout).unwrap();
    let mut poses = Vec::with_capacity(9);
    let step = |log: &mut RunLog, k: u64| {
        common::log_step(log, k, &mut poses);
        let t = k * 1_000_000;
        if k % 500 == 0 {
            log.event(t, LogLevel::Warning, "saturation on left/joint2")
                .unwrap();
        }
    };
    // Several thousand steps: many batches go round the pool.
    let allocations = steady_allocations(&mut log, step);
    let stats = log.finish().unwrap();
    assert!(
        stats.chunks > 5,
        "the run must span many chunks and batches"
    );
    // The only allowed allocations are one-offs inside std's channels, the first time the caller
    // has to wait for the writer thread: the thread's wait context (once per thread), and the
    // waker list of the command queue and of the buffer pool (once each; they keep their
    // capacity). Anything per message or per batch would show as thousands.
    assert!(
        allocations <= 3,
        "logging 5000 steps (70000 messages) allocated {allocations} times"
    );
    let _ = std::fs::remove_file(&path);
}

/// `/scene` with contact arrows (`RunLayout::contacts`, `RunLog::frames_with_contacts`) allocates
/// nothing per step either: the arrows go into the log's own buffer.
#[test]
fn logging_contact_arrows_does_not_allocate() {
    use coop_log::{SceneContact, SceneContactMode};
    let mut layout = common::two_arm_layout();
    layout.contacts = vec![0, 1];
    let path =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-log-noalloc-arrows.mcap");
    let mut log = RunLog::create(&path, &layout).unwrap();
    let poses = vec![coop_log::planar_isometry(0.0, 0.0, 0.0); 9];
    let modes = [
        SceneContactMode::Stick,
        SceneContactMode::Slip,
        SceneContactMode::Open,
    ];
    let step = |log: &mut RunLog, k: u64| {
        let s = k as f64 * 1e-3;
        let contacts = [0, 1].map(|i| SceneContact {
            point: [s, 0.1 * i as f64, 0.0],
            force: [2.0 + s.sin(), -1.0, 0.0],
            mode: modes[(k as usize + i) % 3],
        });
        log.frames_with_contacts(k * 1_000_000, &poses, &contacts)
            .unwrap();
    };
    let allocations = steady_allocations(&mut log, step);
    // A wrong count of contacts is an error, not a panic.
    assert!(log.frames_with_contacts(0, &poses, &[]).is_err());
    log.finish().unwrap();
    // As above: at most the one-offs inside std's channels.
    assert!(
        allocations <= 3,
        "logging 5000 scenes with arrows allocated {allocations} times"
    );
    let _ = std::fs::remove_file(&path);
}
