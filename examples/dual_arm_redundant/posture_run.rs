//! A run loop for redundant arms WITH a null-space posture task, shared by `main.rs` of this example
//! and `tests/beyond_redundant.rs`.
//!
//! Why it exists: coop-sim's scenario format has no posture key yet (`coop_sim::run` builds its
//! nominal `CooperativeSystem` with `SystemOptions::posture` empty), so `coop run` on these scenario
//! files applies no null-space torque at all. This loop does what `coop_sim::run_scenario` does for
//! the constrained plant with RK4 (same scenario loading, same controller factory, same plant,
//! same step order: sample → nominal model → controller → distribution → plant over Δt with the
//! torques held), without faults, sensor noise or logging, plus `coop_system::Posture` per arm:
//! `τ_i = J_iᵀ f_i + (I − J_iᵀ J̄_iᵀ) (kp (q_posture − q) − kd q̇)` (dynamically consistent
//! operational-space model; the posture torque does not reach the object).

use std::path::Path;
use std::time::Instant;

use coop::control::{CoupledModel as ControlModel, ObjectPose as _, ObjectState};
use coop::sim::controllers::build_controller;
use coop::sim::disturbance::Disturbance;
use coop::sim::integrator::Rk4;
use coop::sim::plant::ConstrainedSim;
use coop::sim::pose::SimPose;
use coop::sim::Scenario;
use coop::system::{
    ConstrainedPlant, CooperativeSystem, IkOptions, PlantOptions, Posture, SystemOptions,
};
use nalgebra::{Isometry3, SMatrix, SVector};

/// Posture gains (the preferred joint angles are the start configuration from inverse kinematics).
#[derive(Debug, Clone, Copy)]
pub struct PostureGains {
    /// Stiffness, N m / rad.
    pub kp: f64,
    /// Damping, N m s / rad.
    pub kd: f64,
}

/// What a run measured.
#[derive(Debug, Clone)]
pub struct PostureOutcome {
    /// Simulated time reached, s.
    pub duration_s: f64,
    /// True when the whole requested duration ran.
    pub ok: bool,
    /// Why the run stopped early.
    pub reason: Option<String>,
    /// RMS of each tracking-error component (x, y, z m; rotation vector rad).
    pub rms_error: [f64; 6],
    /// RMS of ‖e_p‖, m.
    pub rms_position: f64,
    /// RMS of ‖e_R‖, rad.
    pub rms_orientation: f64,
    /// Max over the last 10 % of ‖e_p‖, m.
    pub final_position: f64,
    /// Max over the last 10 % of ‖e_R‖, rad.
    pub final_orientation: f64,
    /// Per arm: max over the run of ‖q − q_posture‖ (rad), q_posture = the start joints.
    pub max_drift: Vec<f64>,
    /// Per arm: ‖q − q_posture‖ at the end, rad.
    pub final_drift: Vec<f64>,
    /// Per arm: max over the run of max_j |q_j − q_posture,j|, rad.
    pub max_joint_drift: Vec<f64>,
    /// Per arm: max over the run of ‖(I − J⁺J)(q − q_posture)‖, the part of the drift that is
    /// self-motion (joint motion in the null space of the task Jacobian J, which does not move the grasp), rad.
    pub max_self_motion: Vec<f64>,
    /// Per arm: max over the run of ‖(I − J⁺J) q̇‖, the self-motion velocity, rad/s.
    pub max_self_motion_rate: Vec<f64>,
    /// Max |constraint violation| seen by the plant, m or rad.
    pub max_constraint_violation: f64,
    /// Control steps run.
    pub steps: u64,
    /// Wall time of the loop, s.
    pub wall_time_s: f64,
}

impl PostureOutcome {
    /// Simulated seconds per wall second.
    pub fn realtime_factor(&self) -> f64 {
        self.duration_s / self.wall_time_s
    }
}

type P = Isometry3<f64>;
const D: usize = 6;

/// Runs the spatial scenario `file` with controller `controller` (None: the file's) for `duration`
/// (None: the file's), with the posture task on every arm when `posture` is Some.
pub fn run_with_posture(
    file: &Path,
    controller: Option<&str>,
    duration: Option<f64>,
    posture: Option<PostureGains>,
) -> Result<PostureOutcome, Box<dyn std::error::Error>> {
    let s = Scenario::load(file, controller)?;
    let built = coop::sim::run::build(&s)?;
    let sim = &s.simulation;
    let dt = sim.control_period;
    let duration = duration.unwrap_or(sim.duration);
    let steps = (duration / dt).round() as u64;
    let traj = <P as SimPose<D>>::trajectory(&s.reference)?;
    let (mut ctrl, info) = build_controller::<P, D>(s.controller_entry())?;
    let disturbance = Disturbance::new(&s.disturbance, D)?;
    let options = SystemOptions {
        gravity: built.gravity,
        singular_value_bound: sim.singularity_threshold,
        internal_force: sim.internal_force.clone(),
        ..SystemOptions::default()
    };
    // Start: IK from the arms' initial_joints at the (perturbed) reference start pose.
    let mut placer = CooperativeSystem::new(
        built.nominal_chains.clone(),
        built.nominal_object.clone(),
        built.grasps.clone(),
        options.clone(),
    )?;
    let r0 = traj.sample(0.0)?;
    let mut pose0 = r0.pose;
    if let Some(e) = &s.object.initial_pose_error {
        pose0 = pose0.perturbed(e);
    }
    let v00: Vec<f64> = r0.velocity.as_slice().to_vec();
    let mut q_guess = Vec::new();
    for (a, c) in s.arms.iter().zip(&built.nominal_chains) {
        match &a.initial_joints {
            Some(q) => q_guess.extend_from_slice(q),
            None => q_guess.extend(std::iter::repeat(0.1).take(c.dof())),
        }
    }
    let x0 = pose0.to_system();
    let q0 = placer.place_arms_with(&x0, &q_guess, &IkOptions::default())?;
    let qd0 = placer.consistent_joint_velocities(&q0, &x0, &v00)?;
    let dofs: Vec<usize> = built.nominal_chains.iter().map(|c| c.dof()).collect();
    if let Some(n) = dofs.iter().find(|n| **n > 16) {
        return Err(format!("posture_run handles arms of up to 16 joints, got {n}").into());
    }
    let offsets: Vec<usize> = dofs
        .iter()
        .scan(0, |o, n| {
            let r = *o;
            *o += n;
            Some(r)
        })
        .collect();
    let postures = match posture {
        Some(g) => dofs
            .iter()
            .zip(&offsets)
            .map(|(&n, &o)| {
                Some(Posture {
                    q: q0[o..o + n].to_vec(),
                    kp: g.kp,
                    kd: g.kd,
                })
            })
            .collect(),
        None => Vec::new(),
    };
    let mut nominal = CooperativeSystem::new(
        built.nominal_chains.clone(),
        built.nominal_object.clone(),
        built.grasps.clone(),
        SystemOptions {
            posture: postures,
            ..options
        },
    )?;
    let plant = ConstrainedPlant::new(
        built.true_chains.clone(),
        built.true_object.clone(),
        built.grasps.clone(),
        PlantOptions {
            gravity: built.gravity,
            baumgarte_velocity_gain: sim.baumgarte[0],
            baumgarte_position_gain: sim.baumgarte[1],
        },
    )?;
    let mut cs = ConstrainedSim::<P, D>::new(plant, disturbance, sim.projection);
    let mut x = vec![0.0; cs.state_len()];
    cs.init_state(&q0, &qd0, &pose0, &v00, &mut x);
    let mut rk4 = Rk4::new(x.len());
    let nq = q0.len();

    let mut sum2 = [0.0; 6];
    let mut sum_p = 0.0;
    let mut sum_r = 0.0;
    let mut fin_p = 0.0f64;
    let mut fin_r = 0.0f64;
    let mut max_drift = vec![0.0f64; dofs.len()];
    let mut final_drift = vec![0.0f64; dofs.len()];
    let mut max_joint = vec![0.0f64; dofs.len()];
    let mut max_cv = 0.0f64;
    let mut max_sm = vec![0.0f64; dofs.len()];
    let mut max_smr = vec![0.0f64; dofs.len()];
    let mut dq = [0.0; 16];
    let mut q = vec![0.0; nq];
    let mut qd = vec![0.0; nq];
    let mut n_samples = 0u64;
    let mut reason = None;
    let mut t_reached = 0.0;
    let t_final = 0.9 * duration;
    let wall = Instant::now();
    for k in 0..steps {
        let t = k as f64 * dt;
        let (pose, v0) = {
            let (qq, qqd, pf, v) = cs.split(&x);
            q.copy_from_slice(qq);
            qd.copy_from_slice(qqd);
            (
                <P as SimPose<D>>::read_flat(pf),
                SVector::<f64, D>::from_column_slice(v),
            )
        };
        // Joint drift from the posture.
        for (i, (&n, &o)) in dofs.iter().zip(&offsets).enumerate() {
            let mut d2 = 0.0;
            for j in 0..n {
                let dj = q[o + j] - q0[o + j];
                d2 += dj * dj;
                max_joint[i] = max_joint[i].max(dj.abs());
            }
            max_drift[i] = max_drift[i].max(d2.sqrt());
            final_drift[i] = d2.sqrt();
        }
        if let Err(e) = nominal.update(&q, &qd, &pose.to_system(), v0.as_slice()) {
            reason = Some(format!("model at t = {t:.3} s: {e}"));
            break;
        }
        // Self-motion: the orthogonal projection (I − J⁺J) of q − q_posture and of q̇ onto the null
        // space of the task Jacobian J (J⁺ = Jᵀ(JJᵀ)⁻¹), on the stack.
        for (i, (&n, &o)) in dofs.iter().zip(&offsets).enumerate() {
            let am = nominal.arm_model(i);
            let t = am.task_dim;
            let mut a = SMatrix::<f64, 6, 6>::identity();
            for r in 0..t {
                for c in 0..t {
                    a[(r, c)] = (0..n)
                        .map(|k| am.jacobian[(r, k)] * am.jacobian[(c, k)])
                        .sum();
                }
            }
            let Some(chol) = a.cholesky() else {
                continue;
            };
            for which in 0..2 {
                for j in 0..n {
                    dq[j] = if which == 0 {
                        q[o + j] - q0[o + j]
                    } else {
                        qd[o + j]
                    };
                }
                let mut jdq = SVector::<f64, 6>::zeros();
                for r in 0..t {
                    jdq[r] = (0..n).map(|c| am.jacobian[(r, c)] * dq[c]).sum();
                }
                let y = chol.solve(&jdq);
                let mut nn = 0.0;
                for (j, dqj) in dq.iter().enumerate().take(n) {
                    let v = dqj - (0..t).map(|r| am.jacobian[(r, j)] * y[r]).sum::<f64>();
                    nn += v * v;
                }
                if which == 0 {
                    max_sm[i] = max_sm[i].max(nn.sqrt());
                } else {
                    max_smr[i] = max_smr[i].max(nn.sqrt());
                }
            }
        }
        if let Some(i) = max_drift.iter().position(|d| *d > std::f64::consts::TAU) {
            reason = Some(format!(
                "self-motion unbounded: arm {i} drifted more than 2π rad from its posture by t = {t:.3} s"
            ));
            break;
        }
        let m = nominal.model();
        let cm = ControlModel::<D> {
            omega: SMatrix::<f64, D, D>::from_fn(|r, c| m.omega[(r, c)]),
            psi_v: SVector::<f64, D>::from_column_slice(m.psi_v0.as_slice()),
            gamma: SVector::<f64, D>::from_column_slice(m.gamma.as_slice()),
        };
        let reference = traj.sample(t)?;
        let state = ObjectState { pose, velocity: v0 };
        let u = match ctrl.step(t, dt, &state, &reference, &cm) {
            Ok(u) => u,
            Err(e) => {
                reason = Some(format!("controller at t = {t:.3} s: {e}"));
                break;
            }
        };
        let theta_hat = info.observer.map(|_| ctrl.signals().theta_hat);
        nominal.distribute(u.as_slice(), theta_hat.as_ref().map(|v| v.as_slice()))?;
        cs.tau
            .copy_from_slice(nominal.distribution().joint_torques.as_slice());
        cs.record_next();
        let res = rk4.advance(&mut cs, t, t + dt, sim.substeps, &mut x);
        max_cv = max_cv.max(cs.sample.constraint_violation);
        // Metrics at the sample.
        let e = pose.error_kinematics(&v0, &reference).e;
        let (mut p2, mut r2) = (0.0, 0.0);
        for i in 0..D {
            sum2[i] += e[i] * e[i];
            if i < 3 {
                p2 += e[i] * e[i];
            } else {
                r2 += e[i] * e[i];
            }
        }
        sum_p += p2;
        sum_r += r2;
        if t >= t_final {
            fin_p = fin_p.max(p2.sqrt());
            fin_r = fin_r.max(r2.sqrt());
        }
        n_samples += 1;
        t_reached = t;
        if let Err(e) = res {
            reason = Some(format!("plant at t = {t:.3} s: {e}"));
            break;
        }
        t_reached = t + dt;
        if x.iter().any(|v| !v.is_finite()) || e.norm() > sim.divergence_bound {
            reason = Some(format!("diverged at t = {:.3} s", t + dt));
            break;
        }
    }
    let wall_time_s = wall.elapsed().as_secs_f64();
    let n = n_samples.max(1) as f64;
    let mut rms_error = [0.0; 6];
    for i in 0..D {
        rms_error[i] = (sum2[i] / n).sqrt();
    }
    Ok(PostureOutcome {
        duration_s: t_reached,
        ok: reason.is_none(),
        reason,
        rms_error,
        rms_position: (sum_p / n).sqrt(),
        rms_orientation: (sum_r / n).sqrt(),
        final_position: fin_p,
        final_orientation: fin_r,
        max_drift,
        final_drift,
        max_joint_drift: max_joint,
        max_self_motion: max_sm,
        max_self_motion_rate: max_smr,
        max_constraint_violation: max_cv,
        steps: n_samples,
        wall_time_s,
    })
}
