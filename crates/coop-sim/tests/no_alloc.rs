//! The run loop allocates nothing per control step: a run twice as long makes exactly as many heap
//! allocations on the running thread (setup and summary are the same; logging off, no trace), and
//! with MCAP logging at every step only a handful more (per chunk, not per step).
mod common;

use std::alloc::{GlobalAlloc, Layout, System};

struct Counting;

thread_local! {
    // Allocations of the current thread only (the test harness's own threads allocate too).
    static MINE: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

fn bump() {
    let _ = MINE.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        bump();
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        bump();
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(duration: f64, plant: &str, controller: &str, rate: f64) -> u64 {
    let body = format!(
        "[simulation]\nduration = {duration}\nplant = \"{plant}\"\n[logging]\nrate = {rate:.1}\n"
    );
    let name = format!("alloc-{plant}-{controller}-{duration}-{rate}");
    let (s, dir) = common::scenario(&name, &body, Some(controller));
    let opts = coop_sim::RunOptions {
        out_dir: (rate > 0.0).then(|| dir.join("out")),
        ..Default::default()
    };
    let before = MINE.with(|c| c.get());
    let o = coop_sim::run_scenario(&s, opts).unwrap();
    let after = MINE.with(|c| c.get());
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
        let a = count(0.2, plant, controller, 0.0);
        let b = count(0.4, plant, controller, 0.0);
        assert_eq!(
            a, b,
            "{plant}/{controller}: 200 steps made {a} allocations, 400 steps {b}"
        );
    }
    // With MCAP logging at every step (coop-log's writer on this thread).
    let a = count(0.2, "constrained", "ftismc_tuned", 1000.0);
    let b = count(0.4, "constrained", "ftismc_tuned", 1000.0);
    eprintln!("with logging: 200 steps {a} allocations, 400 steps {b}");
    // The 200 extra steps write about 3 400 more messages; the MCAP writer may allocate per chunk
    // (compression), never per message or step.
    assert!(
        b.abs_diff(a) < 20,
        "with logging: 200 steps {a}, 400 steps {b}"
    );
}
