//! The node's control path (take the samples, step, serialise, hand to the publisher) allocates
//! nothing per period after start: counted on the control thread (the caller's) over 1.1 s
//! (1100 periods, less those a timer run skips) of the dual UR5 case, in lockstep with a fake robot over DDS (loopback) and with the
//! timer trigger.
mod common;

use std::cell::Cell;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use coop_ros::{run_node, NodeOptions, Trigger};

#[global_allocator]
static GLOBAL: coop_testkit::alloc::Counting = coop_testkit::alloc::Counting;

fn allocations_per_period(trigger: Trigger) -> (u64, coop_ros::NodeReport) {
    let s =
        coop_scenario::Scenario::load(common::example("dual_arm_spatial"), Some("ftismc")).unwrap();
    let domain = common::domain();
    let stop = Arc::new(AtomicBool::new(false));
    let robot = {
        let (s, stop) = (s.clone(), Arc::clone(&stop));
        std::thread::spawn(move || match trigger {
            Trigger::JointStates => drop(common::lockstep(s, domain, 1100, stop)),
            Trigger::Timer => common::free_running(s, domain, stop, None),
        })
    };
    let (at_100, at_end) = (Cell::new(0), Cell::new(0));
    let mut hook = |k: u64| {
        let n = coop_testkit::alloc::thread_allocations();
        if k == 100 {
            at_100.set(n);
        }
        at_end.set(n);
    };
    let report = run_node(
        &s,
        NodeOptions {
            domain_id: domain,
            trigger,
            duration: Some(1.1),
            // Lockstep with a simulator slower than real time: the watchdog's K periods of wall time.
            watchdog_periods: 5000,
            on_period: Some(&mut hook),
            ..NodeOptions::default()
        },
    )
    .unwrap();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    robot.join().unwrap();
    (at_end.get() - at_100.get(), report)
}

#[test]
fn control_path_allocates_nothing_per_period() {
    // One test function: both runs count on this thread.
    for trigger in [Trigger::JointStates, Trigger::Timer] {
        let (n, r) = allocations_per_period(trigger);
        assert!(
            r.error.is_none() && r.watchdog.is_none(),
            "{trigger:?}: {r:?}"
        );
        // The timer skips the periods the loop woke a whole period late for (a loaded machine).
        assert!(
            r.periods + r.missed_periods >= 1000 && r.periods > 300,
            "{trigger:?}: {r:?}"
        );
        assert_eq!(
            n,
            0,
            "{trigger:?}: {n} allocations on the control thread in {} periods",
            r.periods - 100
        );
        eprintln!(
            "{trigger:?}: {} periods, 0 allocations after period 100; loop p50 {} us, p99 {} us; saturated {}",
            r.periods, r.loop_p50_us, r.loop_p99_us, r.saturated_periods
        );
    }
}
