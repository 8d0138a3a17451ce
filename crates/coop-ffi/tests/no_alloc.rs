//! `coop_controller_step` allocates nothing: counted on the calling thread over 200 steps of the
//! paper case and of the dual UR5 case, fed a simulation's states.

use coop_ffi::*;

#[global_allocator]
static GLOBAL: coop_testkit::alloc::Counting = coop_testkit::alloc::Counting;

fn example(case: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../examples/{case}/common.toml"))
}

#[test]
fn step_allocates_nothing() {
    for (case, controller) in [
        ("dual_two_link", "ftismc_tuned"),
        ("dual_arm_spatial", "ftismc"),
    ] {
        let path = example(case);
        let s = coop_scenario::Scenario::load(&path, Some(controller)).unwrap();
        let mut sim = coop_sim::Simulation::new(&s).unwrap();
        let cpath = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
        let cname = std::ffi::CString::new(controller).unwrap();
        let c = unsafe { coop_controller_new(cpath.as_ptr(), cname.as_ptr()) };
        assert!(!c.is_null());
        let n = unsafe { coop_controller_dof(c) };
        let (mut q, mut qd, mut tau) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut total = 0;
        for k in 0..210 {
            q.copy_from_slice(sim.joint_positions());
            qd.copy_from_slice(sim.joint_velocities());
            let t = sim.time();
            let before = coop_testkit::alloc::thread_allocations();
            let status =
                unsafe { coop_controller_step(c, t, q.as_ptr(), qd.as_ptr(), n, tau.as_mut_ptr()) };
            let after = coop_testkit::alloc::thread_allocations();
            assert_eq!(status, CoopStatus::Ok);
            if k >= 10 {
                total += after - before;
            }
            sim.step().unwrap();
        }
        unsafe { coop_controller_free(c) };
        assert_eq!(
            total, 0,
            "{case}: coop_controller_step allocated {total} times in 200 steps"
        );
    }
}
