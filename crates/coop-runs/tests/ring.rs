//! Many arms: generated rings of m arms (coop_runs::ring). The structured O(m) plant solve against
//! the stacked dense oracle at random states, and the closed loop at scale: the ring is symmetric
//! in the object's coordinates, so the object's tracking error must not depend on m; the grasps
//! hold and the internal forces stay at their set-point up to 64 arms.
use crate::common;

use coop_runs::ring::{RingKind, RingSpec};
use coop_scenario::Scenario;
use coop_sim::scenario::GraspKindSpec;
use coop_sim::{Simulation, Sink, StepView};
use coop_system::{ConstrainedPlant, ObjectPose, PlantOptions, PlantSolver};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn robots() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots")
}

fn ring(kind: RingKind, m: usize, duration: f64) -> Scenario {
    ring_with(kind, m, duration, None)
}

fn ring_with(kind: RingKind, m: usize, duration: f64, controller: Option<&str>) -> Scenario {
    let spec = RingSpec {
        kind,
        arms: m,
        duration,
        robots_dir: robots(),
    };
    // One directory per call: tests run in parallel and may build the same ring.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = common::tmp(&format!("ring-{}-{m}-{duration}-{call}", kind.name()));
    let path = coop_runs::ring::write_ring(&spec, &dir).unwrap();
    Scenario::load(&path, controller).unwrap()
}

/// splitmix64 in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }
}

/// Largest componentwise relative difference.
fn rel_each(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs() / y.abs()))
}

/// The structured solve equals the stacked one at random (also inconsistent) states: planar and
/// spatial rings of 2–8 arms, rigid and point grasps.
#[test]
fn structured_plant_solve_matches_the_dense_oracle() {
    let mut rng = Rng(7);
    let mut cases = 0;
    for kind in [RingKind::Planar, RingKind::Spatial] {
        for grasp in [GraspKindSpec::Rigid, GraspKindSpec::Point] {
            // Point grasps of a spatial object need three arms (two leave the rotation about the
            // line through the grasps free).
            let from = if kind == RingKind::Spatial && grasp == GraspKindSpec::Point {
                3
            } else {
                2
            };
            for m in from..=8 {
                let mut s = ring(kind, m, 1.0);
                for a in &mut s.arms {
                    a.grasp_kind = grasp;
                }
                let built = coop_sim::setup::build(&s).unwrap();
                let options = PlantOptions {
                    gravity: built.gravity,
                    ..PlantOptions::default()
                };
                let mut plant = ConstrainedPlant::new(
                    built.true_chains,
                    built.true_object,
                    built.grasps,
                    options,
                )
                .unwrap();
                let x0 = match kind {
                    RingKind::Planar => ObjectPose::planar(0.01, -0.02, 0.05),
                    RingKind::Spatial => ObjectPose::Spatial(Isometry3::from_parts(
                        Translation3::new(0.01, 0.0, 0.3),
                        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.1),
                    )),
                };
                let guess = coop_sim::setup::joint_guess(
                    &s,
                    &plant
                        .assembly()
                        .arms
                        .iter()
                        .map(|a| a.dof)
                        .collect::<Vec<_>>(),
                );
                let q0 = plant.place_arms(&x0, &guess).unwrap();
                let (n, d) = (q0.len(), plant.assembly().dim);
                for _ in 0..3 {
                    let q: Vec<f64> = q0.iter().map(|v| v + 0.01 * rng.next()).collect();
                    let qd: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                    let v0: Vec<f64> = (0..d).map(|_| 0.3 * rng.next()).collect();
                    let tau: Vec<f64> = (0..n).map(|_| 5.0 * rng.next()).collect();
                    let fd: Vec<f64> = (0..d).map(|_| rng.next()).collect();
                    plant.set_solver(PlantSolver::Dense);
                    let dense = plant
                        .constrained_accelerations(&q, &qd, &x0, &v0, &tau, &fd)
                        .unwrap()
                        .clone();
                    plant.set_solver(PlantSolver::Structured);
                    let fast = plant
                        .constrained_accelerations(&q, &qd, &x0, &v0, &tau, &fd)
                        .unwrap();
                    let what = format!("{kind:?} {grasp:?} m = {m}");
                    for (name, a, b) in [
                        ("qdd", fast.qdd.as_slice(), dense.qdd.as_slice()),
                        ("vd0", fast.vd0.as_slice(), dense.vd0.as_slice()),
                        (
                            "grasp forces",
                            fast.grasp_forces.as_slice(),
                            dense.grasp_forces.as_slice(),
                        ),
                    ] {
                        let e = coop_testkit::compare::max_rel(a, b);
                        assert!(e < 1e-10, "{what}: {name} differs by {e:e}");
                    }
                    cases += 1;
                }
            }
        }
    }
    assert_eq!(cases, (4 * 7 - 1) * 3);
}

/// Largest deviation of the internal forces from the set-point, and the largest grasp violation.
#[derive(Default)]
struct AtSetpoint {
    setpoint: Vec<f64>,
    max_deviation: f64,
    max_violation: f64,
}

impl Sink for AtSetpoint {
    fn record(&mut self, s: &StepView<'_>) -> Result<(), coop_sim::SimError> {
        // The set-point is in world axes, so as the object turns it is internal only in part:
        // what the plant should produce is its internal part (I − (Gᵀ)⁺ Gᵀ) f_int.
        let mut target = vec![0.0; self.setpoint.len()];
        s.system.internal_part(&self.setpoint, &mut target).unwrap();
        for (f, f0) in s.internal_forces.iter().zip(&target) {
            self.max_deviation = self.max_deviation.max((f - f0).abs());
        }
        self.max_violation = self.max_violation.max(s.constraint_violation);
        Ok(())
    }
}

/// Runs a ring to its end; the summary and what the probe saw.
fn run_ring(s: &Scenario) -> (coop_sim::Summary, AtSetpoint) {
    let setpoint = s.simulation.internal_force.clone().unwrap();
    let mut sim = Simulation::new(s).unwrap();
    let id = sim.add_sink(Box::new(AtSetpoint {
        setpoint,
        ..AtSetpoint::default()
    }));
    let summary = finish_ok(&mut sim, &s.name);
    (summary, *sim.remove_sink::<AtSetpoint>(id).unwrap())
}

/// Runs `sim` to its end; its summary, which must be ok.
fn finish_ok(sim: &mut Simulation, name: &str) -> coop_sim::Summary {
    sim.run().unwrap();
    let summary = sim.finish().unwrap();
    assert!(summary.ok, "{name}: {:?}", summary.reason);
    summary
}

/// The planar ring of m arms tracks its reference with the same object error for every m up to
/// 64, and the grasps hold to 1e-8 (FTISMC + FTDO). The object-space closed loop does not depend
/// on m; what does, slightly, is the sampled-data part (torques held over the period while Ω(q)
/// changes), which moves the RMS and max errors by up to 4e-6 relative between m = 2 and m = 64
/// (measured), far below the 4 significant digits `coop run` prints: the bound is 1e-5 per
/// component. With CTC, which has no observer, the distribution's compensation is exact, so the
/// internal forces the plant produces equal the internal part of the squeeze set-point to
/// rounding for every m (≤ 1e-9 N of 5 N).
#[test]
fn the_ring_tracks_alike_for_every_number_of_arms() {
    let mut first: Option<(Vec<f64>, Vec<f64>)> = None;
    for m in [2usize, 3, 4, 8, 16, 32, 64] {
        let (summary, probe) = run_ring(&ring(RingKind::Planar, m, 0.3));
        eprintln!(
            "ftismc m = {m}: rms error {:?}, max violation {:e}, internal force off by {:e} N",
            summary.rms_error, probe.max_violation, probe.max_deviation
        );
        assert!(
            probe.max_violation <= 1e-8,
            "m = {m}: grasp violation {:e}",
            probe.max_violation
        );
        let now = (summary.rms_error.clone(), summary.max_error.clone());
        match &first {
            None => first = Some(now),
            Some((rms, max)) => {
                let (e1, e2) = (rel_each(&now.0, rms), rel_each(&now.1, max));
                assert!(
                    e1 < 1e-5 && e2 < 1e-5,
                    "m = {m}: tracking error differs from m = 2 by {e1:e} (rms), {e2:e} (max)"
                );
            }
        }
        let (cs, probe) = run_ring(&ring_with(RingKind::Planar, m, 0.1, Some("ctc")));
        eprintln!(
            "ctc m = {m}: rms error {:?}, max violation {:e}, internal force off by {:e} N",
            cs.rms_error, probe.max_violation, probe.max_deviation
        );
        assert!(
            probe.max_deviation <= 1e-9,
            "m = {m}: internal force {:e} N from its set-point",
            probe.max_deviation
        );
    }
}

/// The spatial ring (UR5 arms, rigid grasps) runs and holds its grasps at 16 arms.
#[test]
fn the_spatial_ring_holds_its_grasps() {
    let s = ring(RingKind::Spatial, 16, 0.1);
    let summary = finish_ok(&mut Simulation::new(&s).unwrap(), &s.name);
    assert!(
        summary.max_constraint_violation <= 1e-8,
        "violation {:e}",
        summary.max_constraint_violation
    );
}

/// An arm at a singularity (stretched out: its block J M⁻¹ Jᵀ is not positive definite) makes the
/// structured solve fall back to the stacked one, whose system the object still makes regular.
#[test]
fn a_singular_arm_falls_back_to_the_stacked_solve() {
    let s = ring(RingKind::Planar, 3, 1.0);
    let built = coop_sim::setup::build(&s).unwrap();
    let options = PlantOptions {
        gravity: built.gravity,
        ..PlantOptions::default()
    };
    let mut plant =
        ConstrainedPlant::new(built.true_chains, built.true_object, built.grasps, options).unwrap();
    let x0 = ObjectPose::planar(0.0, 0.0, 0.0);
    let guess = coop_sim::setup::joint_guess(&s, &[3, 3, 3]);
    let mut q = plant.place_arms(&x0, &guess).unwrap();
    q[0..3].copy_from_slice(&[0.3, 0.0, 0.0]); // arm 0 stretched: J has rank 2
    let (qd, v0, tau, fd) = (vec![0.1; 9], vec![0.0; 3], vec![1.0; 9], vec![0.0; 3]);
    plant.set_solver(PlantSolver::Dense);
    let dense = plant
        .constrained_accelerations(&q, &qd, &x0, &v0, &tau, &fd)
        .unwrap()
        .clone();
    plant.set_solver(PlantSolver::Structured);
    let fast = plant
        .constrained_accelerations(&q, &qd, &x0, &v0, &tau, &fd)
        .unwrap();
    assert_eq!(fast.qdd, dense.qdd);
    assert_eq!(fast.grasp_forces, dense.grasp_forces);
    assert!(fast.qdd.iter().all(|v| v.is_finite()));
}
