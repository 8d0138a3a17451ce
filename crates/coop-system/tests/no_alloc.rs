//! `CooperativeSystem::update`, `distribute`, `ConstrainedPlant::constrained_accelerations` and `project` allocate
//! nothing, `WrenchQp::solve` once (inside clarabel): counted by a global allocator (this test
//! binary holds a single test so that no other thread allocates while counting).

mod common;

use common::*;
use coop_system::{Posture, SystemOptions};

#[global_allocator]
static GLOBAL: coop_testkit::alloc::Counting = coop_testkit::alloc::Counting;

/// The value of `f` and the allocations made while it ran, on every thread.
fn count<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = coop_testkit::alloc::all_allocations();
    let r = f();
    (r, coop_testkit::alloc::all_allocations() - before)
}

fn sys_posture(case: &Case, qn: &[f64]) -> Vec<Option<Posture>> {
    let mut out = Vec::new();
    let mut o = 0;
    for c in &case.chains {
        let n = c.dof();
        out.push(Some(Posture {
            q: qn[o..o + n].to_vec(),
            kp: 10.0,
            kd: 1.0,
        }));
        o += n;
    }
    out
}

/// Point contacts (μ = 0.5) whose normals point from each grasp towards the other.
fn robust_contacts(sys: &coop_system::CooperativeSystem) -> Vec<Option<coop_system::QpContact>> {
    let poses = sys.grasp_frames();
    let centre = (poses[0].translation.vector + poses[1].translation.vector) / 2.0;
    poses
        .iter()
        .map(|p| {
            Some(coop_system::QpContact {
                normal: p.rotation.inverse() * (centre - p.translation.vector).normalize(),
                cone: coop_system::ContactCone {
                    mu: 0.5,
                    torsional_mu: None,
                    f_min: 0.0,
                    f_max: f64::INFINITY,
                },
            })
        })
        .collect()
}

#[test]
fn hot_paths_do_not_allocate() {
    for case in [paper_pair(), three_arm(), ur5_pair(), panda_pair()] {
        let qn = nominal_q(&case, &mut system(&case, SystemOptions::default()));
        // A posture task on every arm, so the null-space torque path runs for the redundant ones.
        let posture = sys_posture(&case, &qn);
        let mut sys = system(
            &case,
            SystemOptions {
                posture,
                ..SystemOptions::default()
            },
        );
        let mut plant = plant(&case);
        let mut rng = Lcg(3);
        let s = random_state(&case, &mut sys, &qn, &mut rng);
        let u = rng.vec(sys.object_dim(), 2.0);
        let fd = vec![0.1; sys.object_dim()];
        // Warm up once, then count.
        sys.update(&s.q, &s.qd, &s.x0, &s.v0).unwrap();
        let tau = sys.distribute(&u, None).unwrap().joint_torques.clone();
        plant
            .constrained_accelerations(&s.q, &s.qd, &s.x0, &s.v0, tau.as_slice(), &fd)
            .unwrap();
        let (r, n) = count(|| sys.update(&s.q, &s.qd, &s.x0, &s.v0));
        r.unwrap();
        assert_eq!(n, 0, "{}: update allocated {n} times", case.name);
        let (r, n) = count(|| sys.distribute(&u, Some(&fd)).map(|_| ()));
        r.unwrap();
        assert_eq!(n, 0, "{}: distribute allocated {n} times", case.name);
        // The conic program's distribution: the one allocation inside clarabel's solve (below).
        let options = coop_system::QpDistributionOptions {
            objective: coop_system::QpObjective::TrackInternal,
            contacts: Vec::new(),
            normal_force: [0.0, f64::INFINITY],
            tau_min: Vec::new(),
            tau_max: vec![1e3; sys.total_dof()],
            settings: coop_system::WrenchQpSettings::default(),
        };
        let mut qp = sys.qp_distributor(options).unwrap();
        sys.distribute_qp(&u, Some(&fd), &mut qp).unwrap();
        let (r, n) = count(|| sys.distribute_qp(&u, Some(&fd), &mut qp).map(|_| ()));
        r.unwrap();
        let solves = qp.program().solution().solves as u64;
        assert!(
            n <= solves,
            "{}: distribute_qp allocated {n} times in {solves} clarabel solve(s)",
            case.name
        );
        if sys.object_dim() == 3 && sys.arm_count() == 2 {
            // Robust contact cones (a disturbance bound): the margins' path allocates nothing.
            let contacts = robust_contacts(&sys);
            let options = coop_system::QpDistributionOptions {
                objective: coop_system::QpObjective::LeastSqueeze,
                contacts,
                normal_force: [0.0, f64::INFINITY],
                tau_min: Vec::new(),
                tau_max: Vec::new(),
                settings: coop_system::WrenchQpSettings::default(),
            };
            let mut qp = sys.qp_distributor(options).unwrap();
            qp.set_disturbance_bound(0.5, 0.01).unwrap();
            let hold: Vec<f64> = sys.model().gamma.iter().copied().collect();
            sys.distribute_qp(&hold, Some(&fd), &mut qp).unwrap();
            let (r, n) = count(|| sys.distribute_qp(&hold, Some(&fd), &mut qp).map(|_| ()));
            r.unwrap();
            assert!(qp.cone_margins().iter().all(|c| *c > 0.0));
            let solves = qp.program().solution().solves as u64;
            assert!(
                n <= solves,
                "{}: distribute_qp with robust cones allocated {n} times in {solves} solve(s)",
                case.name
            );
        }
        let (r, n) = count(|| {
            plant
                .constrained_accelerations(&s.q, &s.qd, &s.x0, &s.v0, tau.as_slice(), &fd)
                .map(|_| ())
        });
        r.unwrap();
        assert_eq!(
            n, 0,
            "{}: constrained_accelerations allocated {n} times",
            case.name
        );
        let (mut q, mut qd) = (s.q.clone(), s.qd.clone());
        let (r, n) = count(|| plant.project(&mut q, &mut qd, &s.x0, &s.v0).map(|_| ()));
        r.unwrap();
        assert_eq!(n, 0, "{}: project allocated {n} times", case.name);
    }
    wrench_qp_allocations_per_solve();
}

/// The wrench-distribution QP (`WrenchQp::solve`): clarabel's `solve` clears its map of named
/// timers and inserts the top-level one again (`SubTimersMap::start_subtimer`), one allocation of
/// about 400 bytes per call (freed at the next). Everything else in a solve, coop's own part
/// (filling the program's values, reading the solution) and clarabel's data update and
/// interior-point iterations, allocates nothing: at most one allocation per clarabel solve
/// (`WrenchQpSolution::solves`: the relaxed program, then the exact and the slacked one only
/// when needed, the first two twice when their reduced form fell through to the full one; the
/// block belongs to the timers of the iterations, so a program without inequalities, solved at
/// its start point, allocates none).
fn wrench_qp_allocations_per_solve() {
    use coop_system::{SplitMix, WrenchQpInstance, WrenchQpSettings};
    let mut rng = SplitMix::new(11);
    for (m, planar, contact) in [(2, false, true), (4, true, true), (3, false, false)] {
        let a = WrenchQpInstance::random(&mut rng, m, planar, contact, false);
        let mut b = a.clone();
        for x in &mut b.reference {
            *x += 1.0;
        }
        let mut qp = a.build(WrenchQpSettings::default()).unwrap();
        // The setup solves (each program is set up at its first solve).
        for inst in [&a, &b] {
            inst.fill(&mut qp);
            qp.solve().unwrap();
        }
        let mut counts = Vec::new();
        for k in 0..20 {
            if k % 2 == 0 {
                b.fill(&mut qp)
            } else {
                a.fill(&mut qp)
            }
            let (r, n) = count(|| qp.solve().map(|s| (s.infeasible, s.solves)));
            let (infeasible, solves) = r.unwrap();
            assert!(!infeasible);
            counts.push((n, solves as u64));
        }
        assert!(
            counts.iter().all(|&(n, p)| n <= p),
            "(allocations, clarabel solves) per solve: {counts:?}"
        );
    }
}
