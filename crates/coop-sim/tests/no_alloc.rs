//! The run loop allocates nothing per control step: a run twice as long makes exactly as many heap
//! allocations (setup and summary are the same; logging off, no trace).
mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;
static ALLOCS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(duration: f64, plant: &str, controller: &str) -> u64 {
    let body = format!(
        "[simulation]\nduration = {duration}\nplant = \"{plant}\"\n[logging]\nrate = 0.0\n"
    );
    let (s, _) = common::scenario(
        &format!("alloc-{plant}-{controller}-{duration}"),
        &body,
        Some(controller),
    );
    let before = ALLOCS.load(Ordering::Relaxed);
    let o = coop_sim::run_scenario(&s, coop_sim::RunOptions::default()).unwrap();
    let after = ALLOCS.load(Ordering::Relaxed);
    assert!(o.summary.ok);
    after - before
}

#[test]
fn no_allocation_per_control_step() {
    // One test function: the counter is global, tests in parallel would disturb it.
    for (plant, controller) in [
        ("constrained", "ftismc_tuned"),
        ("reduced", "ctc"),
        ("constrained", "pd_g"),
    ] {
        let a = count(0.2, plant, controller);
        let b = count(0.4, plant, controller);
        assert_eq!(
            a, b,
            "{plant}/{controller}: 200 steps made {a} allocations, 400 steps {b}"
        );
    }
}
