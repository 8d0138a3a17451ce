//! Logging a simulation step allocates nothing on the caller's thread (a counting global
//! allocator; allocations of the writer thread, which belong to the mcap crate, are not counted).
//! This test binary has its own global allocator, so it lives in a file of its own.
//! This test binary has its own global allocator, so it lives in a file of its own.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use coop_log::{LogLevel, RunLog};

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
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-log-noalloc.mcap");
    let mut log = RunLog::create(&path, &layout).unwrap();
    let mut poses = Vec::with_capacity(9);
    let mut step = |log: &mut RunLog, k: u64| {
        common::log_step(log, k, &mut poses);
        let t = k * 1_000_000;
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
