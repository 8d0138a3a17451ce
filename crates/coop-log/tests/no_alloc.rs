//! Logging a simulation step allocates nothing on the caller's thread (a counting global
//! allocator; allocations of the writer thread, which belong to the mcap crate, are not counted).
//! This test binary has its own global allocator, so it lives in a file of its own.
//! This test binary has its own global allocator, so it lives in a file of its own.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use coop_log::{planar_isometry, LogLevel, RunLog};

mod common;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = COUNTING.try_with(|c| {
            if c.get() {
                COUNT.with(|n| n.set(n.get() + 1));
            }
        });
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = COUNTING.try_with(|c| {
            if c.get() {
                COUNT.with(|n| n.set(n.get() + 1));
            }
        });
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn logging_a_step_does_not_allocate() {
    let layout = common::two_arm_layout();
    let path = std::env::temp_dir().join(format!("coop-log-noalloc-{}.mcap", std::process::id()));
    let mut log = RunLog::create(&path, &layout).unwrap();
    let mut poses = Vec::with_capacity(9);
    let mut step = |log: &mut RunLog, k: u64| {
        let t = k * 1_000_000;
        let s = k as f64 * 1e-3;
        let v = [s.sin(), s.cos(), s];
        log.object_pose(t, &v).unwrap();
        log.object_velocity(t, &v).unwrap();
        log.reference(t, &v, &v, &v).unwrap();
        log.tracking_error(t, &v, &v).unwrap();
        log.control(t, &v, &v, &v, &v).unwrap();
        log.sigma(t, &v).unwrap();
        log.observer(t, &v, &v).unwrap();
        log.joint_state(t, 0, &v[..2], &v[..2], &v[..2]).unwrap();
        log.joint_state(t, 1, &v[..2], &v[..2], &v[..2]).unwrap();
        log.grasp_forces(t, &[1.0, 2.0, 3.0, 4.0]).unwrap();
        log.internal_forces(t, &[1.0, 0.0, -1.0, 0.0]).unwrap();
        poses.clear();
        poses.push(planar_isometry(v[0], v[1], s));
        for bx in [0.0, 0.6] {
            let b = planar_isometry(bx, 0.0, 0.0);
            let l1 = b * planar_isometry(0.0, 0.0, s);
            let l2 = l1 * planar_isometry(0.3, 0.0, -s);
            poses.extend([b, l1, l2, l2 * planar_isometry(0.3, 0.0, 0.0)]);
        }
        log.frames(t, &poses).unwrap();
        if k % 500 == 0 {
            log.event(t, LogLevel::Warning, "saturation on left/joint2")
                .unwrap();
        }
    };
    for k in 0..100 {
        step(&mut log, k);
    }
    COUNTING.with(|c| c.set(true));
    // Several thousand steps: many batches go round the pool.
    for k in 100..5100 {
        step(&mut log, k);
    }
    COUNTING.with(|c| c.set(false));
    let allocations = COUNT.with(|n| n.get());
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
