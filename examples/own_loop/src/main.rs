//! coop's `CooperativeController` in a control loop this program owns, against a plant this
//! program integrates itself — the shape of a real robot's 1 kHz loop or of another simulator.
//!
//! The plant is coop-system's constrained multibody model of the arms and the object with the
//! scenario's true parameters (no disturbance), integrated here by classic RK4 at the control
//! rate, each step followed by `ConstrainedPlant::project` (the joints back onto the grasps, as
//! coop's own loop does); the controller sees only the joint states (it estimates the object from the arms'
//! forward kinematics) and returns joint torques. Prints the controller's step time (p50, p99,
//! max) and the tracking error beside coop's own `Simulation` of the same scenario.
//!
//! Usage: `own-loop [SCENARIO.toml] [SECONDS]` (default: examples/dual_two_link/ctc.toml, its
//! duration). Planar objects only (the plant state integrates the pose as [x, y, θ]).

use std::error::Error;
use std::time::{Duration, Instant};

use coop::sim::{CooperativeController, Scenario, Simulation};
use coop::system::{ConstrainedPlant, ObjectPose, PlantOptions};
use nalgebra::Vector3;

/// The plant as an ODE over x = [q, q̇, x0 (3), v0 (3)] under held torques.
struct Plant {
    model: ConstrainedPlant,
    n: usize,
    tau: Vec<f64>,
    zero_fd: [f64; 3],
}

impl Plant {
    fn derivative(&mut self, x: &[f64], dx: &mut [f64]) -> Result<(), Box<dyn Error>> {
        let n = self.n;
        let (q, rest) = x.split_at(n);
        let (qd, rest) = rest.split_at(n);
        let (pose, v0) = rest.split_at(3);
        let x0 = ObjectPose::Planar(Vector3::new(pose[0], pose[1], pose[2]));
        let sol = self
            .model
            .constrained_accelerations(q, qd, &x0, v0, &self.tau, &self.zero_fd)?;
        dx[..n].copy_from_slice(qd);
        dx[n..2 * n].copy_from_slice(sol.qdd.as_slice());
        dx[2 * n..2 * n + 3].copy_from_slice(v0);
        dx[2 * n + 3..].copy_from_slice(sol.vd0.as_slice());
        Ok(())
    }

    /// One classic RK4 step of length h (buffers `k` preallocated).
    fn rk4(&mut self, x: &mut [f64], h: f64, k: &mut [Vec<f64>; 5]) -> Result<(), Box<dyn Error>> {
        let [k1, k2, k3, k4, tmp] = k;
        self.derivative(x, k1)?;
        for i in 0..x.len() {
            tmp[i] = x[i] + 0.5 * h * k1[i];
        }
        self.derivative(tmp, k2)?;
        for i in 0..x.len() {
            tmp[i] = x[i] + 0.5 * h * k2[i];
        }
        self.derivative(tmp, k3)?;
        for i in 0..x.len() {
            tmp[i] = x[i] + h * k3[i];
        }
        self.derivative(tmp, k4)?;
        for i in 0..x.len() {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
    }
}

fn percentile(sorted: &[Duration], p: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i].as_secs_f64() * 1e6
}

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../dual_two_link/ctc.toml").to_string()
    });
    let mut scenario = Scenario::load(&path, None)?;
    if let Some(secs) = args.next() {
        scenario.simulation.duration = secs.parse()?;
    }
    let dt = scenario.simulation.control_period;
    let steps = (scenario.simulation.duration / dt).round() as usize;

    let mut ctl = CooperativeController::new(&scenario)?;
    if ctl.object_dim() != 3 {
        return Err("this example integrates planar objects only".into());
    }
    // coop's own simulation of the same scenario, for its start state and for comparison.
    let mut reference = Simulation::new(&scenario)?;
    let n = ctl.dof();
    let mut x = [
        reference.joint_positions(),
        reference.joint_velocities(),
        reference.object_pose(),
        reference.object_velocity(),
    ]
    .concat();
    let built = coop::sim::setup::build(&scenario)?;
    let sim = &scenario.simulation;
    let mut plant = Plant {
        model: ConstrainedPlant::new(
            built.true_chains,
            built.true_object,
            built.grasps,
            PlantOptions {
                gravity: built.gravity,
                baumgarte_velocity_gain: sim.baumgarte[0],
                baumgarte_position_gain: sim.baumgarte[1],
            },
        )?,
        n,
        tau: vec![0.0; n],
        zero_fd: [0.0; 3],
    };
    let mut k: [Vec<f64>; 5] = std::array::from_fn(|_| vec![0.0; x.len()]);
    let mut times = Vec::with_capacity(steps);
    let mut sum_e2 = 0.0;
    for step in 0..steps {
        let t = step as f64 * dt;
        let (q, qd) = (&x[..n], &x[n..2 * n]);
        let started = Instant::now();
        let tau = ctl.step(t, q, qd)?;
        times.push(started.elapsed());
        plant.tau.copy_from_slice(tau);
        let e = ctl.tracking_error();
        sum_e2 += e[0] * e[0] + e[1] * e[1];
        plant.rk4(&mut x, dt, &mut k)?;
        // What coop's own loop does after each step: the joints back onto the grasps.
        let (q, rest) = x.split_at_mut(n);
        let (qd, object) = rest.split_at_mut(n);
        let pose = ObjectPose::planar(object[0], object[1], object[2]);
        plant.model.project(q, qd, &pose, &object[3..])?;
    }
    reference.run()?;
    times.sort();
    println!(
        "{}: {} steps of {} ms, controller `{}`",
        scenario.name,
        steps,
        dt * 1e3,
        scenario.controller
    );
    println!(
        "CooperativeController::step  p50 {:.2} µs  p99 {:.2} µs  max {:.2} µs",
        percentile(&times, 0.5),
        percentile(&times, 0.99),
        percentile(&times, 1.0)
    );
    println!(
        "RMS position error: own loop (RK4, no disturbance) {:.3e} m; coop Simulation (with the scenario's disturbance) {:.3e} m",
        (sum_e2 / steps.max(1) as f64).sqrt(),
        reference.summary().rms_error_norm_position
    );
    Ok(())
}
