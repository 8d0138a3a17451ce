//! The run loop allocates nothing per control step: a run twice as long makes exactly as many heap
//! allocations on the running thread (setup and summary are the same; logging off, no trace), and
//! with MCAP logging at every step only a handful more (per chunk, not per step).
mod common;

#[global_allocator]
static GLOBAL: coop_testkit::alloc::Counting = coop_testkit::alloc::Counting;

fn count(duration: f64, plant: &str, controller: &str, rate: f64) -> u64 {
    let body = format!(
        "[simulation]\nduration = {duration}\nplant = \"{plant}\"\n[logging]\nrate = {rate:.1}\n"
    );
    let name = format!("alloc-{plant}-{controller}-{duration}-{rate}");
    let (s, dir) = common::scenario(&name, &body, Some(controller));
    let opts = coop_runs::RunOptions {
        out_dir: (rate > 0.0).then(|| dir.join("out")),
        ..Default::default()
    };
    let before = coop_testkit::alloc::thread_allocations();
    let o = coop_runs::run_scenario(&s, opts).unwrap();
    let after = coop_testkit::alloc::thread_allocations();
    assert!(o.summary.ok);
    after - before
}

#[test]
fn no_allocation_per_control_step() {
    // One test function: the counter is global, tests in parallel would disturb it.
    // The controller registry is built once per process, at its first use: before the counts.
    assert!(coop_sim::controller_kinds().len() >= 4);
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

/// Allocations on this thread while `f` runs.
fn allocations(f: impl FnOnce()) -> u64 {
    let before = coop_testkit::alloc::thread_allocations();
    f();
    coop_testkit::alloc::thread_allocations() - before
}

#[test]
fn simulation_and_controller_steps_allocate_nothing() {
    for (plant, controller) in [("constrained", "ftismc_tuned"), ("reduced", "ctc")] {
        let body = format!("[simulation]\nduration = 1.0\nplant = \"{plant}\"\n");
        let (s, dir) = common::scenario(&format!("alloc-step-{plant}"), &body, Some(controller));
        let mut sim = coop_sim::Simulation::new(&s).unwrap();
        for _ in 0..10 {
            sim.step().unwrap();
        }
        let n = allocations(|| {
            for _ in 0..200 {
                sim.step().unwrap();
            }
        });
        assert_eq!(n, 0, "{plant}/{controller}: Simulation::step without sinks");
        // After a snapshot restored into a fresh simulation (state() and set_state() allocate;
        // the steps that follow do not).
        let state = sim.state().unwrap();
        let mut restored = coop_sim::Simulation::new(&s).unwrap();
        restored.set_state(&state).unwrap();
        let n = allocations(|| {
            for _ in 0..200 {
                restored.step().unwrap();
            }
        });
        assert_eq!(n, 0, "{plant}/{controller}: steps after set_state");
        // With the MCAP sink at every step: per chunk (compression), never per step.
        let mut sim = coop_sim::Simulation::new(&s).unwrap();
        let sink = coop_runs::McapSink::create(&dir.join("alloc.mcap"), &sim, 1000.0).unwrap();
        sim.add_sink(Box::new(sink));
        for _ in 0..10 {
            sim.step().unwrap();
        }
        let n = allocations(|| {
            for _ in 0..200 {
                sim.step().unwrap();
            }
        });
        assert!(
            n < 20,
            "{plant}/{controller}: 200 steps with the MCAP sink made {n} allocations"
        );
        // The controller alone, fed the simulator's states.
        let mut sim = coop_sim::Simulation::new(&s).unwrap();
        let mut ctl = coop_sim::CooperativeController::new(&s).unwrap();
        let (mut q, mut qd) = (vec![0.0; ctl.dof()], vec![0.0; ctl.dof()]);
        let mut total = 0;
        for k in 0..210 {
            q.copy_from_slice(sim.joint_positions());
            qd.copy_from_slice(sim.joint_velocities());
            let t = sim.time();
            let n = allocations(|| {
                ctl.step(t, &q, &qd).unwrap();
            });
            if k >= 10 {
                total += n;
            }
            sim.step().unwrap();
        }
        assert_eq!(
            total, 0,
            "{plant}/{controller}: CooperativeController::step"
        );
    }
}

/// With `[distribution] kind = "qp"` a step allocates at most what the conic program's solver
/// does: clarabel's `solve` re-creates its iterations' timer map, one block of about 400 bytes per
/// clarabel solve (`QpStepReport::solves`; coop-system's `wrench_qp_allocations_per_solve`; a
/// program without inequalities is solved at its start point and allocates none). With |τ| ≤ 6 N m some steps
/// solve the relaxed, the exact and the slacked program. Everything else — filling the program,
/// the report, the summary's counters — allocates nothing.
#[test]
fn qp_distribution_steps_allocate_only_the_solvers_blocks() {
    let body = "[simulation]\nduration = 1.0\n[distribution]\nkind = \"qp\"\ntorque_limit = 6.0\n";
    let (s, _) = common::scenario("alloc-qp", body, Some("ctc"));
    let mut sim = coop_sim::Simulation::new(&s).unwrap();
    for _ in 0..300 {
        sim.step().unwrap();
    }
    let (mut programs, mut solves) = (0, 0);
    let n = allocations(|| {
        for _ in 0..200 {
            sim.step().unwrap();
            let report = sim.distribution_report().unwrap();
            programs += report.programs;
            solves += report.solves;
        }
    });
    assert!(
        n <= solves as u64,
        "Simulation::step with kind = qp: {n} allocations in 200 steps of {solves} clarabel solves"
    );
    assert!(programs > 200, "no step solved more than one program");
    let mut ctl = coop_sim::CooperativeController::new(&s).unwrap();
    let (q, qd) = (
        sim.joint_positions().to_vec(),
        sim.joint_velocities().to_vec(),
    );
    ctl.step(sim.time(), &q, &qd).unwrap();
    let n = allocations(|| {
        for _ in 0..100 {
            ctl.step(sim.time(), &q, &qd).unwrap();
        }
    });
    assert!(
        n <= 300,
        "CooperativeController::step with kind = qp: {n} allocations in 100 steps"
    );
}

/// The many-arm path (structured plant solve, per-arm blocks) allocates nothing per step either:
/// generated rings of 8 planar and 4 spatial arms.
#[test]
fn ring_steps_allocate_nothing() {
    use coop_runs::ring::{ring_scenario, RingKind, RingSpec};
    let robots = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    for (kind, m) in [(RingKind::Planar, 8), (RingKind::Spatial, 4)] {
        let spec = RingSpec {
            kind,
            arms: m,
            duration: 1.0,
            robots_dir: robots.clone(),
        };
        let s = ring_scenario(&spec, &common::tmp(&format!("alloc-ring-{m}"))).unwrap();
        let mut sim = coop_sim::Simulation::new(&s).unwrap();
        for _ in 0..10 {
            sim.step().unwrap();
        }
        let n = allocations(|| {
            for _ in 0..100 {
                sim.step().unwrap();
            }
        });
        assert_eq!(n, 0, "{kind:?} ring of {m}: Simulation::step without sinks");
    }
}

/// Steps with a joint on its stop (locked joints eliminated in the plant, impacts) allocate
/// nothing: the paper's pair with the left elbow's lower limit at -1.0614 rad, which the
/// reference drives it onto from t = 3.49 s (tests/joint_limits.rs).
#[test]
fn steps_at_a_joint_stop_allocate_nothing() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let d = common::tmp("alloc-stop");
    let urdf = std::fs::read_to_string(root.join("robots/two_link.urdf")).unwrap();
    let at = urdf.find(r#"<joint name="joint2""#).unwrap();
    let (head, tail) = urdf.split_at(at);
    let tail = tail.replacen(
        r#"<limit lower="-3.141592653589793""#,
        r#"<limit lower="-1.0614""#,
        1,
    );
    std::fs::write(d.join("arm.urdf"), format!("{head}{tail}")).unwrap();
    let ex = root.join("examples/dual_two_link");
    let text = std::fs::read_to_string(ex.join("common.toml"))
        .unwrap()
        .replacen(
            "../../robots/two_link.urdf",
            &d.join("arm.urdf").display().to_string(),
            1,
        )
        .replace("../../robots/", &format!("{}/robots/", root.display()))
        .replace(
            "\"object.toml\"",
            &format!("{:?}", ex.join("object.toml").display().to_string()),
        )
        .replace("duration = 60.0", "duration = 5.0")
        .replace("controller = \"ftismc_paper\"", "controller = \"ctc\"");
    std::fs::write(d.join("stop.toml"), text).unwrap();
    let s = coop_scenario::Scenario::load(d.join("stop.toml"), None).unwrap();
    let mut sim = coop_sim::Simulation::new(&s).unwrap();
    while sim.time() < 3.6 {
        sim.step().unwrap();
    }
    let q = sim.joint_positions()[1];
    assert!(
        (q + 1.0614).abs() < 1e-6,
        "the elbow is at {q}, not on its stop"
    );
    let n = allocations(|| {
        for _ in 0..500 {
            sim.step().unwrap();
        }
    });
    assert_eq!(n, 0, "500 steps at a joint stop");
}

/// A joint-space PD law on every joint (allocation-free), for the user-controller path.
struct JointPd {
    q0: Vec<f64>,
}

impl coop_sim::JointController for JointPd {
    fn step(
        &mut self,
        m: &coop_sim::Measurement<'_>,
        tau: &mut [f64],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        for (i, t) in tau.iter_mut().enumerate() {
            *t = 50.0 * (self.q0[i] - m.q[i]) - 5.0 * m.qd[i];
        }
        Ok(())
    }
}

/// `Simulation::step` with a Rust user controller (coop's own through the joint-level seam, and a
/// joint PD law) and `Simulation::step_with_torques` allocate nothing per step.
#[test]
fn user_controller_and_torque_steps_allocate_nothing() {
    for (plant, controller) in [("constrained", "ftismc_tuned"), ("reduced", "ctc")] {
        let body = format!("[simulation]\nduration = 1.0\nplant = \"{plant}\"\n");
        let (s, _) = common::scenario(&format!("alloc-user-{plant}"), &body, Some(controller));
        let start = coop_sim::Simulation::new(&s).unwrap();
        let q0 = start.joint_positions().to_vec();
        let users: [Box<dyn coop_sim::JointController>; 2] = [
            Box::new(coop_sim::CooperativeController::new(&s).unwrap()),
            Box::new(JointPd { q0 }),
        ];
        for (i, user) in users.into_iter().enumerate() {
            let mut sim = coop_sim::Simulation::with_controller(&s, user).unwrap();
            for _ in 0..10 {
                sim.step().unwrap();
            }
            let n = allocations(|| {
                for _ in 0..200 {
                    sim.step().unwrap();
                }
            });
            assert_eq!(n, 0, "{plant}/{controller}: user controller #{i}");
        }
        // The torques of a normal run, replayed.
        let mut sim = coop_sim::Simulation::new(&s).unwrap();
        let mut torques = Vec::new();
        for _ in 0..210 {
            sim.step().unwrap();
            torques.push(sim.commanded_torques().to_vec());
        }
        let mut sim = coop_sim::Simulation::new(&s).unwrap();
        for tau in &torques[..10] {
            sim.step_with_torques(tau).unwrap();
        }
        let n = allocations(|| {
            for tau in &torques[10..] {
                sim.step_with_torques(tau).unwrap();
            }
        });
        assert_eq!(n, 0, "{plant}/{controller}: step_with_torques");
    }
}

/// Steps with contact grasps (examples/friction_grasp): holding (squeeze 6 N) and slipping
/// (squeeze 1 N, between the slip's start and the contacts opening) allocate nothing.
#[test]
fn steps_with_contact_grasps_allocate_nothing() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let file = root.join("examples/friction_grasp/ctc.toml");
    for (squeeze, warm, steps) in [(6.0, 100, 500), (1.0, 20, 100)] {
        let sets =
            [coop_scenario::Override::parse(&format!("simulation.squeeze={squeeze:?}")).unwrap()];
        let options = coop_scenario::LoadOptions {
            sets: &sets,
            ..Default::default()
        };
        let s = coop_scenario::Scenario::load_with(&file, &options).unwrap();
        let mut sim = coop_sim::Simulation::new(&s).unwrap();
        for _ in 0..warm {
            sim.step().unwrap();
        }
        let n = allocations(|| {
            for _ in 0..steps {
                sim.step().unwrap();
            }
        });
        let c = sim.summary().contact.unwrap();
        eprintln!(
            "squeeze {squeeze} N: {steps} steps, {n} allocations, slip time {:.3} s",
            c.slip_time
        );
        if squeeze < 2.0 {
            assert!(
                c.slip_time > 0.1,
                "the contacts slipped through the counted steps"
            );
            assert!(c.contact_lost.is_none(), "and stayed closed");
        } else {
            assert_eq!(c.slip_time, 0.0);
        }
        assert_eq!(
            n, 0,
            "{steps} steps with contact grasps at squeeze {squeeze} N"
        );
    }
}

/// Steps of a dropped object (examples/friction_grasp, CTC, squeeze 1 N, no disturbance; the
/// contacts are open from 0.155 s on): the built-in controller's joint hold after the drop
/// allocates nothing; nor do the velocity locks, their impacts and the stops when the caller's
/// torques (±30 N m on the shoulders, the sign flipped every 700 steps; the elbows held) swing
/// the unloaded arms at their URDF velocity limit into their position stops.
#[test]
fn dropped_steps_at_the_velocity_limits_allocate_nothing() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let file = root.join("examples/friction_grasp/ctc.toml");
    let sets = [coop_scenario::Override::parse("simulation.squeeze=1.0").unwrap()];
    let options = coop_scenario::LoadOptions {
        sets: &sets,
        ..Default::default()
    };
    let mut s = coop_scenario::Scenario::load_with(&file, &options).unwrap();
    s.disturbance = Default::default();
    let mut sim = coop_sim::Simulation::new(&s).unwrap();
    for _ in 0..300 {
        sim.step().unwrap();
    }
    let events = sim.summary().events.len();
    let held = allocations(|| {
        for _ in 0..300 {
            sim.step().unwrap();
        }
    });
    assert_eq!(
        sim.summary().events.len(),
        events,
        "no event in the held steps"
    );
    let nq = sim.joint_positions().len();
    // Each arm's shoulder swung, its elbow held where it is (crossing the elbow's singularity
    // would stop the run: the controller's model refuses a singular arm).
    let elbows: Vec<f64> = sim.joint_positions().to_vec();
    let mut tau = vec![0.0; nq];
    let mut sign = -1.0;
    let mut k = 0usize;
    let mut swing = |sim: &mut coop_sim::Simulation, tau: &mut Vec<f64>, at_limit: &mut usize| {
        if k % 700 == 0 {
            sign = -sign;
        }
        k += 1;
        let (q, qd) = (sim.joint_positions(), sim.joint_velocities());
        for j in 0..nq {
            tau[j] = match j % 2 {
                0 => 30.0 * sign,
                _ => -50.0 * (q[j] - elbows[j]) - 5.0 * qd[j],
            };
        }
        sim.step_with_torques(tau).unwrap();
        if sim
            .joint_velocities()
            .iter()
            .any(|v| (v.abs() - 10.0).abs() < 1e-6)
        {
            *at_limit += 1;
        }
    };
    let mut at_limit = 0usize;
    for _ in 0..1400 {
        swing(&mut sim, &mut tau, &mut at_limit);
    }
    let events = sim.summary().events.len();
    at_limit = 0;
    let n = allocations(|| {
        for _ in 0..700 {
            swing(&mut sim, &mut tau, &mut at_limit);
        }
    });
    let c = sim.summary().contact.unwrap();
    eprintln!(
        "dropped: 300 held steps, {held} allocations; 700 swung steps, {n} allocations, {at_limit} steps with a joint at 10 rad/s"
    );
    assert!(c.contact_lost.is_some_and(|t| t < 0.3), "{c:?}");
    assert!(at_limit > 100, "the velocity limits acted: {at_limit}");
    let kinds: Vec<&str> = sim.summary().events.iter().map(|e| e.kind.name()).collect();
    assert!(kinds.contains(&"joint_limit"), "the stops acted: {kinds:?}");
    assert_eq!(
        sim.summary().events.len(),
        events,
        "no event in the counted steps"
    );
    assert_eq!(held, 0, "300 held steps of a dropped object");
    assert_eq!(n, 0, "700 swung steps of a dropped object");
}

/// The distribution's own disturbance observer and the robust contact cones
/// (`distribution.observer`, `distribution.disturbance_force_bound`; examples/friction_grasp,
/// CTC): a step allocates at most the conic program's solver blocks, as without them.
#[test]
fn robust_cones_and_the_distribution_observer_allocate_only_the_solvers_blocks() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let file = root.join("examples/friction_grasp/ctc.toml");
    let sets = [
        "distribution.kind=\"qp\"",
        "distribution.objective=\"least_squeeze\"",
        "distribution.disturbance_force_bound=0.4",
        "distribution.disturbance_torque_bound=0.01",
        "distribution.observer={ kind = \"linear\", phi = 50.0 }",
    ];
    let s = common::load_with_sets(&file, None, &sets).unwrap();
    let mut sim = coop_sim::Simulation::new(&s).unwrap();
    for _ in 0..100 {
        sim.step().unwrap();
    }
    let mut solves = 0;
    let n = allocations(|| {
        for _ in 0..200 {
            sim.step().unwrap();
            solves += sim.distribution_report().unwrap().solves;
        }
    });
    assert!(
        n <= solves as u64,
        "robust cones + observer: {n} allocations in 200 steps of {solves} clarabel solves"
    );
}

/// The three-arm handover (examples/three_arm_planar/handover.toml): steps while arm c is released
/// (its own tracking law, the holding set's distribution) and after it grasped again allocate
/// nothing; the two event steps allocate only the event (its message, the release's rank check of
/// the new holding set).
#[test]
fn steps_around_grasp_events_allocate_nothing() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let file = root.join("examples/three_arm_planar/handover.toml");
    let s = coop_scenario::Scenario::load(&file, None).unwrap();
    let mut sim = coop_sim::Simulation::new(&s).unwrap();
    let mut at_events = Vec::new();
    for (from, to) in [
        (0, 1000),
        (1000, 1001),
        (1001, 2500),
        (2500, 2501),
        (2501, 3000),
    ] {
        // The first step of a range warms nothing up: the ranges follow each other.
        let n = allocations(|| {
            for _ in from..to {
                sim.step().unwrap();
            }
        });
        if to - from == 1 {
            at_events.push(n);
        } else if from > 0 {
            assert_eq!(n, 0, "steps {from}..{to} made {n} allocations");
        }
    }
    eprintln!("allocations at the release step, the grasp step: {at_events:?}");
    assert!(at_events.iter().all(|&n| n > 0 && n < 100), "{at_events:?}");
    let kinds: Vec<_> = sim.summary().events.iter().map(|e| e.kind).collect();
    assert!(kinds.contains(&coop_sim::EventKind::Grasp), "{kinds:?}");
}

/// The constrained plant on soft fingers (two UR5 arms on the end faces of the 2 kg box, μ = 0.5,
/// μ_t = 0.01 m, no gravity), the box spinning at 3 rad/s about the fingers' axis between them
/// while the arms push with 20 N along the normals: RK4 steps with their contact steps (the
/// fingers stick, spin-slip and stick again) allocate nothing.
#[test]
fn plant_steps_with_soft_fingers_allocate_nothing() {
    use coop_system::{ContactGrasp, GraspSpec, ObjectPose, ObjectSpace};
    use nalgebra::{Isometry3, Vector3};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let urdf = root.join("robots/ur5.urdf");
    let mut chains = Vec::new();
    for (x, yaw) in [(-0.6, 0.0), (0.6, std::f64::consts::PI)] {
        let mut c = coop_dynamics::Chain::from_urdf_file(&urdf, "base_link", "tool0").unwrap();
        c.set_base_pose(Isometry3::new(
            Vector3::new(x, 0.0, 0.0),
            Vector3::z() * yaw,
        ));
        chains.push(c);
    }
    let object = coop_system::Object::from_toml_file(root.join("objects/box.toml")).unwrap();
    let soft = |g: &str| {
        let n = ContactGrasp::default_normal(ObjectSpace::Spatial, &object.grasp(g).unwrap().pose);
        Some(ContactGrasp::new(ObjectSpace::Spatial, 0.5, Some(0.01), n.unwrap()).unwrap())
    };
    let contacts = [soft("left"), soft("right")];
    let options = coop_system::PlantOptions {
        gravity: Vector3::zeros(),
        ..Default::default()
    };
    let grasps = vec![GraspSpec::point("left"), GraspSpec::point("right")];
    let mut plant =
        coop_system::ConstrainedPlant::with_contacts(chains, object, grasps, &contacts, options)
            .unwrap();
    let x0 = ObjectPose::Spatial(Isometry3::translation(0.0, 0.0, 0.3));
    let q1 = [0.0, -1.0, 1.6, -2.2, -1.57, 0.3];
    let q = plant.place_arms(&x0, &[q1, q1].concat()).unwrap();
    // τ = J_pᵀ f n at the start: a push of 20 N along each normal.
    let mut tau = vec![0.0; 12];
    for i in 0..2 {
        let n = plant.contact_status(i).unwrap().normal;
        let ws = plant.workspace(i);
        for j in 0..6 {
            tau[6 * i + j] = (0..3).map(|k| ws.jacobian[(k, j)] * 20.0 * n[k]).sum();
        }
    }
    let dist = coop_sim::disturbance::Disturbance::new(&Default::default(), 6).unwrap();
    let mut sim = coop_sim::plant::ConstrainedPlantOde::<Isometry3<f64>, 6>::new(plant, dist, true);
    sim.tau.copy_from_slice(&tau);
    let mut x = vec![0.0; sim.state_len()];
    let pose = <Isometry3<f64> as coop_sim::pose::SimPose<6>>::from_system(&x0).unwrap();
    sim.init_state(
        &q,
        &[0.0; 12],
        &pose,
        &[0.0, 0.0, 0.0, 3.0, 0.0, 0.0],
        &mut x,
    );
    let mut rk = coop_sim::integrator::Rk4::new(x.len());
    let h = 1e-4;
    rk.step(&mut sim, 0.0, h, &mut x).unwrap();
    let mut modes = std::collections::BTreeSet::new();
    let mut n = 0;
    for k in 1..2000 {
        n += allocations(|| rk.step(&mut sim, k as f64 * h, h, &mut x).unwrap());
        let m = sim.plant().contact_status(0).unwrap().torsion.unwrap().mode;
        modes.insert(format!("{m:?}"));
    }
    eprintln!("soft fingers: 1999 plant steps, {n} allocations, torsion modes {modes:?}");
    assert!(
        modes.contains("Slip") && modes.contains("Stick"),
        "{modes:?}"
    );
    assert_eq!(n, 0, "plant steps with soft fingers");
}
