//! The measurement-side faults and the grasp slip of `[faults]`: a delay makes the simulator's
//! controller command what a controller fed the samples of `delay` ago commands; encoder noise is
//! the seeded Gaussian of coop_sim::rng on q and q̇; a slip moves the plant's grasp and the arm
//! onto it. Each checked against an independent `CooperativeController` fed by hand, exactly.
use crate::common;

use coop_scenario::Scenario;
use coop_sim::{CooperativeController, EventKind, Simulation};

fn example(name: &str, body: &str) -> Scenario {
    let (s, _) = common::scenario(name, body, Some("ftismc_tuned"));
    s
}

/// One sample of what a controller measures: (t, q, q̇, object pose, object velocity).
type Sample = (f64, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

fn sample(sim: &Simulation) -> Sample {
    (
        sim.time(),
        sim.joint_positions().to_vec(),
        sim.joint_velocities().to_vec(),
        sim.object_pose().to_vec(),
        sim.object_velocity().to_vec(),
    )
}

/// Runs `s` step by hand; `feed(k, samples)` gives what the hand-fed controller sees at step k
/// (its torques must equal the simulator's commanded ones, bit for bit).
fn commands_match(s: &Scenario, feed: impl Fn(usize, &[Sample]) -> Sample) -> usize {
    let mut sim = Simulation::new(s).unwrap();
    let mut ctl = CooperativeController::new(s).unwrap();
    let mut seen: Vec<Sample> = Vec::new();
    let mut differ = 0;
    while !sim.finished() {
        seen.push(sample(&sim));
        let k = seen.len() - 1;
        let (_, q, qd, pose, v) = feed(k, &seen);
        let t = seen[k].0;
        let tau = ctl
            .step_with_object(t, &q, &qd, &pose, &v)
            .unwrap()
            .to_vec();
        sim.step().unwrap();
        assert_eq!(tau, sim.commanded_torques(), "step {k}");
        let undelayed = &seen[k];
        differ += usize::from(q != undelayed.1);
    }
    let summary = sim.finish().unwrap();
    assert!(summary.ok, "{:?}", summary.reason);
    differ
}

#[test]
fn a_delay_feeds_the_controller_the_sample_of_delay_ago() {
    let s = example(
        "delay",
        "[simulation]\nduration = 0.3\n[faults]\ndelay = 0.005\n",
    );
    let differ = commands_match(&s, |k, seen| seen[k.saturating_sub(5)].clone());
    assert_eq!(
        differ,
        300 - 1,
        "every step but the first sees an older sample"
    );
    // delay = 0 is the run without the key, bit for bit.
    let zero = example(
        "delay-zero",
        "[simulation]\nduration = 0.3\n[faults]\ndelay = 0.0\n",
    );
    let none = example("delay-none", "[simulation]\nduration = 0.3\n");
    let a = coop_runs::run_scenario(&zero, Default::default()).unwrap();
    let b = coop_runs::run_scenario(&none, Default::default()).unwrap();
    assert_eq!(
        a.summary.rms_error_norm_position,
        b.summary.rms_error_norm_position
    );
}

#[test]
fn encoder_noise_is_the_seeded_gaussian_on_q_and_qd() {
    let (sq, sv, seed) = (1e-4, 2e-2, 7u64);
    let s = example(
        "joint-noise",
        &format!(
            "[simulation]\nduration = 0.2\n[faults]\njoint_noise = {{ position_std = {sq:e}, velocity_std = {sv:e}, seed = {seed} }}\n"
        ),
    );
    let differ = commands_match(&s, |k, seen| {
        let (t, mut q, mut qd, pose, v) = seen[k].clone();
        let n = q.len() as u64;
        let base = 1u64 << 20;
        for (i, x) in q.iter_mut().enumerate() {
            *x += sq * coop_sim::rng::gaussian(seed, k as u64, base + i as u64);
        }
        for (i, x) in qd.iter_mut().enumerate() {
            *x += sv * coop_sim::rng::gaussian(seed, k as u64, base + n + i as u64);
        }
        (t, q, qd, pose, v)
    });
    assert_eq!(differ, 200);
}

#[test]
fn a_slipped_grasp_moves_the_arm_onto_the_new_grasp_point() {
    let offset = [0.0, 0.005, 0.0];
    let s = example(
        "slip",
        "[simulation]\nduration = 0.2\n[faults]\ngrasp_slip = [{ arm = \"right\", from = 0.1, offset = [0.0, 0.005, 0.0] }]\n",
    );
    let built = coop_sim::setup::build(&s).unwrap();
    let chain = &built.true_chains[1];
    let grasp = built.true_object.grasp("right").unwrap().pose;
    let mut sim = Simulation::new(&s).unwrap();
    let tip_error = |sim: &Simulation, slipped: bool| {
        let q = &sim.joint_positions()[2..4];
        let mut ws = coop_dynamics::Workspace::new(chain);
        coop_dynamics::forward_kinematics(chain, &mut ws, q).unwrap();
        let tip = ws.tip_pose.translation.vector;
        let p = sim.object_pose();
        let (c, sn) = (p[2].cos(), p[2].sin());
        let mut r = grasp.translation.vector;
        if slipped {
            r += nalgebra::Vector3::from(offset);
        }
        let world =
            nalgebra::Vector3::new(p[0] + c * r.x - sn * r.y, p[1] + sn * r.x + c * r.y, 0.0);
        (tip.xy() - world.xy()).norm()
    };
    while sim.time() < 0.1 - 1e-12 {
        sim.step().unwrap();
    }
    assert!(tip_error(&sim, false) < 1e-9);
    sim.step().unwrap(); // the slip happens at the start of this step
    assert!(tip_error(&sim, true) < 1e-6, "{:e}", tip_error(&sim, true));
    assert!(tip_error(&sim, false) > 4e-3);
    sim.run().unwrap();
    assert!(tip_error(&sim, true) < 1e-9, "{:e}", tip_error(&sim, true));
    let summary = sim.finish().unwrap();
    assert!(summary.ok, "{:?}", summary.reason);
    assert!(
        summary
            .events
            .iter()
            .any(|e| e.kind == EventKind::Fault
                && e.message.contains("grasp of arm `right` slipped")),
        "{:?}",
        summary.events
    );
}

#[test]
fn bad_sensor_faults_are_refused_with_their_key() {
    for (body, key, says) in [
        ("delay = 0.0025", "faults.delay", "whole number"),
        ("delay = -0.001", "faults.delay", ">= 0"),
        ("delay = 20.0", "faults.delay", "limit"),
        (
            "joint_noise = { position_std = -1.0, velocity_std = 0.0 }",
            "faults.joint_noise.position_std",
            "",
        ),
        (
            "grasp_slip = [{ arm = \"middle\", from = 1.0, offset = [0.0, 0.0, 0.0] }]",
            "faults.grasp_slip[0].arm",
            "names no arm",
        ),
        (
            "grasp_slip = [{ arm = \"left\", from = 1.0, offset = [0.0, 0.01] }]",
            "faults.grasp_slip[0].offset",
            "expected 3",
        ),
    ] {
        let path =
            common::tmp(&format!("bad-fault-{}", key.replace(['.', '[', ']'], "_"))).join("s.toml");
        let common_toml = common::example_dir().join("common.toml");
        std::fs::write(
            &path,
            format!(
                "include = {:?}\nname = \"bad\"\n[simulation]\nduration = 30.0\n[faults]\n{body}\n",
                common_toml.display().to_string()
            ),
        )
        .unwrap();
        let e = Scenario::load(&path, Some("ftismc_tuned"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains(says), "{body}: {e}");
    }
    let path = common::tmp("bad-fault-reduced").join("s.toml");
    std::fs::write(
        &path,
        format!(
            "include = {:?}\nname = \"bad\"\n[simulation]\nplant = \"reduced\"\n[faults]\ngrasp_slip = [{{ arm = \"left\", from = 1.0, offset = [0.0, 0.01, 0.0] }}]\n",
            common::example_dir().join("common.toml").display().to_string()
        ),
    )
    .unwrap();
    let e = Scenario::load(&path, None).unwrap_err().to_string();
    assert!(
        e.contains("faults.grasp_slip") && e.contains("constrained"),
        "{e}"
    );
}

#[test]
fn the_plant_shares_the_nominal_assembly_and_keeps_its_own_grasp_frames() {
    use std::sync::Arc;
    let s = example("shared", "[simulation]\nduration = 0.2\n");
    let built = coop_sim::setup::build(&s).unwrap();
    let nominal = coop_sim::setup::nominal_system(&s, &built).unwrap();
    let asm = coop_sim::setup::shared_assembly(&built, &nominal).expect("no mismatch: shared");
    assert!(Arc::ptr_eq(&asm, nominal.shared_assembly()));
    let options = coop_system::PlantOptions {
        gravity: built.gravity,
        ..coop_system::PlantOptions::default()
    };
    let mut plant = coop_system::ConstrainedPlant::from_assembly(asm, &[], options).unwrap();
    assert!(Arc::ptr_eq(
        plant.shared_assembly(),
        nominal.shared_assembly()
    ));
    assert_eq!(plant.grasp_frames(), nominal.grasp_frames());
    // A slip moves the plant's frame only: the nominal model's stays the object's named one.
    let named = nominal.assembly().named_frames();
    plant
        .shift_grasp(1, &nalgebra::Vector3::new(0.0, 0.005, 0.0))
        .unwrap();
    assert_eq!(nominal.grasp_frames(), &named[..]);
    let moved = plant.grasp_frames()[1].translation.vector - named[1].translation.vector;
    assert_eq!(moved, nalgebra::Vector3::new(0.0, 0.005, 0.0));
    assert_eq!(plant.grasp_frames()[0], named[0]);
    // Another gravity is refused, not silently used.
    let other = coop_system::PlantOptions {
        gravity: nalgebra::Vector3::new(0.0, 0.0, -1.0),
        ..coop_system::PlantOptions::default()
    };
    let e = coop_system::ConstrainedPlant::from_assembly(
        Arc::clone(nominal.shared_assembly()),
        &[],
        other,
    )
    .unwrap_err();
    assert!(e.to_string().contains("gravity"), "{e}");
    // Mismatch on the object or on an arm's links: the plant builds its own.
    for body in [
        "[mismatch]\nobject_mass_scale = 1.2\n",
        "[mismatch]\nlink_mass_scale = { right = 1.1 }\n",
    ] {
        let s = example("own", body);
        let built = coop_sim::setup::build(&s).unwrap();
        let nominal = coop_sim::setup::nominal_system(&s, &built).unwrap();
        assert!(
            coop_sim::setup::shared_assembly(&built, &nominal).is_none(),
            "{body}"
        );
    }
}
