//! A global allocator that counts allocations (and reallocations), per thread and in all.
//!
//! A test binary installs it with
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: coop_testkit::alloc::Counting = coop_testkit::alloc::Counting;
//! ```
//!
//! and compares [`thread_allocations`] (or [`all_allocations`]) before and after the code under
//! test. The per-thread count leaves out the test harness's own threads (result channel, timers);
//! the count of all threads is for code that may allocate on threads it starts.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

/// The counting allocator (the system allocator underneath).
pub struct Counting;

thread_local! {
    static MINE: Cell<u64> = const { Cell::new(0) };
}

static ALL: AtomicU64 = AtomicU64::new(0);

fn bump() {
    // `try_with`: a thread being torn down has no thread-locals left (its allocations are then
    // counted in all only).
    let _ = MINE.try_with(|c| c.set(c.get() + 1));
    ALL.fetch_add(1, Ordering::Relaxed);
}

// SAFETY: every call is forwarded to `System` unchanged; counting touches neither the pointer nor
// the layout.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations made so far on the calling thread (0 unless [`Counting`] is the global allocator).
pub fn thread_allocations() -> u64 {
    MINE.with(|c| c.get())
}

/// Allocations made so far on every thread (0 unless [`Counting`] is the global allocator).
pub fn all_allocations() -> u64 {
    ALL.load(Ordering::Relaxed)
}

/// The value of `f` and the allocations it made on the calling thread.
pub fn count<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = thread_allocations();
    let r = f();
    (r, thread_allocations() - before)
}
