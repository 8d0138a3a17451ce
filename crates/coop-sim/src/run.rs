//! Building a simulation from a scenario and running it (docs/simulation.md).
//!
//! One control step (PAPER_NOTES "order of one control step"; ARCHITECTURE data flow): plant state →
//! (sensor noise) → arm terms and coupled model of the NOMINAL system at the sample → controller
//! (Θ̂, u, then its internal state advances) → wrench distribution to joint torques → faults and
//! torque limits → the plant integrates over the period with those torques held (zero-order hold)
//! and F_d(t) continuous. Metrics use the TRUE state at each sample.

use std::path::{Path, PathBuf};
use std::time::Instant;

use coop_control::{Controller, CoupledModel as ControlModel, ObjectState};
use coop_dynamics::Chain;
use coop_log::{ArmSpec as LogArm, LogLevel, ObjectSpace, RunLayout, RunLog};
use coop_system::{
    ConstrainedPlant, CooperativeSystem, GraspKind, GraspSpec, IkOptions, Object, ObjectKind,
    ObjectModel, PlantOptions, SystemError, SystemOptions,
};
use nalgebra::{DVector, Isometry3, SMatrix, Translation3, UnitQuaternion, Vector3};

use crate::controllers::{build_controller, ControllerInfo};
use crate::disturbance::Disturbance;
use crate::faults::Faults;
use crate::integrator::{DormandPrince, IntegratorKind, OdeSystem, Rk4};
use crate::metrics::{Accumulator, Event, Summary};
use crate::plant::{ConstrainedSim, PlantSample, ReducedSim};
use crate::pose::{svec, SimPose};
use crate::scenario::{GraspKindSpec, ObjectModelKind, PlantKind, Scenario};
use crate::{ScenarioError, SimError};

/// How to run.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Directory for `run.mcap` and `summary.json` (created). None: write nothing.
    pub out_dir: Option<PathBuf>,
    /// Override `logging.rate` (Hz; 0 disables the MCAP file).
    pub log_rate: Option<f64>,
    /// Called every control step with (steps done, steps total).
    pub progress: Option<&'a mut dyn FnMut(u64, u64)>,
    /// Keep per-sample traces in the outcome (for tests and plots).
    pub keep_trace: bool,
}

/// Per-sample traces (with [`RunOptions::keep_trace`]).
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Sample times.
    pub t: Vec<f64>,
    /// Flat object pose (3 planar, 7 spatial) per sample, true state.
    pub pose: Vec<Vec<f64>>,
    /// Tracking error per sample.
    pub error: Vec<Vec<f64>>,
    /// Control wrench per sample.
    pub u: Vec<Vec<f64>>,
    /// Internal-force norm per sample.
    pub internal_force: Vec<f64>,
    /// Joint positions per sample (true state; all arms, flat in arm order), rad.
    pub q: Vec<Vec<f64>>,
    /// Joint velocities per sample (true state, flat), rad/s.
    pub qd: Vec<Vec<f64>>,
}

/// The result of a run that got past setup (it may still have stopped early: `summary.ok`).
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The summary (also written to `summary.json`).
    pub summary: Summary,
    /// Traces when asked for.
    pub trace: Option<Trace>,
}

/// Everything built from a scenario that does not depend on the object's dimension.
pub struct Built {
    /// Arms' chains with the nominal parameters (base pose set).
    pub nominal_chains: Vec<Chain>,
    /// Arms' chains with the true parameters.
    pub true_chains: Vec<Chain>,
    /// Nominal object.
    pub nominal_object: Object,
    /// True object.
    pub true_object: Object,
    /// Grasps, one per arm.
    pub grasps: Vec<GraspSpec>,
    /// Gravity.
    pub gravity: Vector3<f64>,
}

fn invalid(s: &Scenario, key: &str, message: String) -> SimError {
    SimError::Scenario(ScenarioError::Invalid {
        file: s.path.clone(),
        key: key.into(),
        message,
    })
}

/// Loads URDFs and the object and applies the mismatch.
pub fn build(s: &Scenario) -> Result<Built, SimError> {
    let mut nominal_chains = Vec::new();
    let mut true_chains = Vec::new();
    let mut grasps = Vec::new();
    let gravity = Vector3::from(s.gravity);
    for a in &s.arms {
        if !a.urdf.exists() {
            return Err(SimError::Scenario(ScenarioError::Io {
                what: "URDF",
                path: a.urdf.clone(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!("named by arm `{}`", a.name),
                ),
            }));
        }
        let mut c =
            Chain::from_urdf_file(&a.urdf, &a.base_link, &a.tip_link).map_err(|source| {
                SimError::Urdf {
                    arm: a.name.clone(),
                    path: a.urdf.clone(),
                    source,
                }
            })?;
        let [r, p, y] = a.base_rpy;
        let [bx, by, bz] = a.base_position;
        if a.base_position
            .iter()
            .chain(&a.base_rpy)
            .any(|v| !v.is_finite())
        {
            return Err(invalid(
                s,
                &format!("arms.{}.base_position", a.name),
                "must be finite".into(),
            ));
        }
        c.set_base_pose(Isometry3::from_parts(
            Translation3::new(bx, by, bz),
            UnitQuaternion::from_euler_angles(r, p, y),
        ));
        c.set_gravity(gravity);
        if let Some(q) = a.posture.as_ref().and_then(|p| p.q.as_ref()) {
            if q.len() != c.dof() {
                return Err(invalid(
                    s,
                    &format!("arms.{}.posture.q", a.name),
                    format!(
                        "has {} values, the chain `{}` → `{}` has {} joints",
                        q.len(),
                        a.base_link,
                        a.tip_link,
                        c.dof()
                    ),
                ));
            }
        }
        let mut t = c.clone();
        if let Some(f) = s.mismatch.link_mass_scale.get(&a.name) {
            t.scale_body_inertias(*f)
                .map_err(|source| SimError::Dynamics {
                    arm: a.name.clone(),
                    source,
                })?;
        }
        nominal_chains.push(c);
        true_chains.push(t);
        grasps.push(GraspSpec {
            frame: a.grasp.clone(),
            kind: match a.grasp_kind {
                GraspKindSpec::Point => GraspKind::Point,
                GraspKindSpec::Rigid => GraspKind::Rigid,
            },
        });
    }
    let mut nominal_object =
        Object::from_toml_file(&s.object.file).map_err(|source| SimError::System {
            context: format!("object file `{}`", s.object.file.display()),
            source,
        })?;
    match s.object.model {
        Some(ObjectModelKind::Paper) => nominal_object.model = ObjectModel::Paper,
        Some(ObjectModelKind::Physical) => nominal_object.model = ObjectModel::Physical,
        None => {}
    }
    nominal_object
        .validate()
        .map_err(|source| SimError::System {
            context: format!("object file `{}`", s.object.file.display()),
            source,
        })?;
    let mut true_object = nominal_object.clone();
    true_object.mass *= s.mismatch.object_mass_scale;
    true_object.inertia *= s.mismatch.object_inertia_scale;
    Ok(Built {
        nominal_chains,
        true_chains,
        nominal_object,
        true_object,
        grasps,
        gravity,
    })
}

/// Loads, builds and runs a scenario; dispatches on the object's kind (planar d = 3, spatial d = 6).
pub fn run_scenario(s: &Scenario, opts: RunOptions) -> Result<RunOutcome, SimError> {
    let built = build(s)?;
    match built.nominal_object.kind {
        ObjectKind::Planar => run_typed::<Vector3<f64>, 3>(s, built, opts),
        ObjectKind::Spatial => run_typed::<Isometry3<f64>, 6>(s, built, opts),
    }
}

enum Integ {
    Rk4(Rk4, usize),
    Dp(DormandPrince),
}

impl Integ {
    fn advance<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), SimError> {
        match self {
            Integ::Rk4(r, n) => r.advance(sys, t0, t1, *n, x),
            Integ::Dp(d) => d.advance(sys, t0, t1, x),
        }
    }
    fn evaluations(&self) -> u64 {
        match self {
            Integ::Rk4(r, _) => r.stats.evaluations,
            Integ::Dp(d) => d.stats.evaluations,
        }
    }
}

#[allow(clippy::large_enum_variant)] // one per run, never moved in the loop
enum PlantSim<P, const D: usize> {
    Constrained(ConstrainedSim<P, D>),
    Reduced(ReducedSim<P, D>),
}

fn sys_err(context: &str) -> impl Fn(SystemError) -> SimError + '_ {
    move |source| SimError::System {
        context: context.to_string(),
        source,
    }
}

/// Topic of the observer's estimate beside the lumped disturbance (`coop.LumpedDisturbance`).
pub const LUMPED_TOPIC: &str = "/observer/theta_lumped";

fn to_ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

fn layout(s: &Scenario, built: &Built, space: ObjectSpace, observer: bool) -> RunLayout {
    let arms = s
        .arms
        .iter()
        .zip(&built.nominal_chains)
        .zip(&built.grasps)
        .map(|((a, c), g)| {
            let mut links = vec![c.base_link().to_string()];
            links.extend(c.body_link_names().iter().cloned());
            if links.last().map(String::as_str) != Some(c.tip_link()) {
                links.push(c.tip_link().to_string());
            }
            LogArm {
                name: a.name.clone(),
                joints: c.joint_names().to_vec(),
                links,
                grasp_force: space
                    .grasp_force_names(g.kind == GraspKind::Rigid)
                    .iter()
                    .map(|n| n.to_string())
                    .collect(),
            }
        })
        .collect();
    let size = built.nominal_object.size;
    RunLayout {
        space,
        arms,
        observer,
        object_size: [size.x, size.y, size.z],
    }
}

struct Logging {
    log: RunLog,
    every: u64,
    frames: bool,
    poses: Vec<Isometry3<f64>>,
    links_per_arm: Vec<usize>,
    pose_buf: Vec<f64>,
    lumped: Option<coop_log::SignalChannel>,
}

#[allow(clippy::too_many_lines)]
fn run_typed<P: SimPose<D>, const D: usize>(
    s: &Scenario,
    built: Built,
    mut opts: RunOptions,
) -> Result<RunOutcome, SimError> {
    let sim = &s.simulation;
    let dt = sim.control_period;
    let steps = (sim.duration / dt).round() as u64;
    let traj = P::trajectory(&s.reference)?;
    let (mut controller, info): (Box<dyn Controller<P, D>>, ControllerInfo) =
        build_controller::<P, D>(s.controller_entry())?;
    let disturbance = Disturbance::new(&s.disturbance, D)?;
    let arm_names: Vec<String> = s.arms.iter().map(|a| a.name.clone()).collect();
    let dofs: Vec<usize> = built.nominal_chains.iter().map(|c| c.dof()).collect();
    let efforts: Vec<Vec<Option<f64>>> = built
        .nominal_chains
        .iter()
        .map(|c| c.joint_limits().iter().map(|l| l.effort).collect())
        .collect();
    let mut faults = Faults::new(&s.faults, &arm_names, &dofs, &efforts, D)?;

    // Nominal system (what the controller and the distribution use).
    let mut nominal = CooperativeSystem::new(
        built.nominal_chains.clone(),
        built.nominal_object.clone(),
        built.grasps.clone(),
        SystemOptions {
            gravity: built.gravity,
            singular_value_bound: sim.singularity_threshold,
            internal_force: sim.internal_force.clone(),
            // The controllers use Ψ v0 only, which is exact without forming Ψ (cheaper).
            psi_matrix: false,
            ..SystemOptions::default()
        },
    )
    .map_err(sys_err("nominal model"))?;
    let nb = nominal.total_task_dim();
    let nq = nominal.total_dof();

    // Initial state: pose from config or the reference, IK for the arms.
    let r0 = traj
        .sample(0.0)
        .map_err(|e| invalid(s, "reference", e.to_string()))?;
    let mut pose0 = match &s.object.initial_pose {
        Some(v) => P::from_numbers(v).ok_or_else(|| {
            invalid(
                s,
                "object.initial_pose",
                format!("needs {} numbers", if D == 3 { 3 } else { 6 }),
            )
        })?,
        None => r0.pose,
    };
    if let Some(e) = &s.object.initial_pose_error {
        if e.len() != D {
            return Err(invalid(
                s,
                "object.initial_pose_error",
                format!("needs {D} numbers, got {}", e.len()),
            ));
        }
        pose0 = pose0.perturbed(e);
    }
    let v00: Vec<f64> = match &s.object.initial_velocity {
        Some(v) if v.len() == D => v.clone(),
        Some(v) => {
            return Err(invalid(
                s,
                "object.initial_velocity",
                format!("needs {D} numbers, got {}", v.len()),
            ))
        }
        None => r0.velocity.as_slice().to_vec(),
    };
    let mut q_guess = Vec::with_capacity(nq);
    for (a, n) in s.arms.iter().zip(&dofs) {
        match &a.initial_joints {
            Some(q) if q.len() == *n => q_guess.extend_from_slice(q),
            Some(q) => {
                return Err(invalid(
                    s,
                    &format!("arms.{}.initial_joints", a.name),
                    format!("has {} values, the chain has {n} joints", q.len()),
                ))
            }
            None => q_guess.extend(std::iter::repeat(0.1).take(*n)),
        }
    }
    let x0_sys = pose0.to_system();
    let q0 = nominal.place_arms_with(&x0_sys, &q_guess, &IkOptions::default()).map_err(|e| match e {
        SystemError::OutOfReach { arm, grasp, residual, iterations } => SimError::Unreachable {
            arm: s.arms[arm].name.clone(),
            grasp,
            detail: format!("inverse kinematics stopped at residual {residual:.3e} m after {iterations} iterations"),
        },
        other => SimError::System { context: "inverse kinematics at the start pose".into(), source: other },
    })?;
    let qd0 = nominal
        .consistent_joint_velocities(&q0, &x0_sys, &v00)
        .map_err(sys_err("initial joint velocities"))?;
    // Posture tasks (`arms.posture`): q defaults to the start configuration just found.
    nominal
        .set_posture(s.posture_tasks(&dofs, &q0))
        .map_err(sys_err("nominal model with posture tasks"))?;
    // A posture task needs a null space; a redundant arm without one has unactuated self-motion.
    let mut start_events = Vec::new();
    for (i, a) in s.arms.iter().enumerate() {
        let am = nominal.arm_model(i);
        match (&a.posture, am.redundant) {
            (Some(_), false) => {
                return Err(invalid(
                    s,
                    &format!("arms.{}.posture", a.name),
                    format!(
                        "the arm is not redundant ({} joints, task dimension {} of its {} grasp): a posture task has no null space to act in",
                        am.dof,
                        am.task_dim,
                        match a.grasp_kind {
                            GraspKindSpec::Point => "point",
                            GraspKindSpec::Rigid => "rigid",
                        }
                    ),
                ))
            }
            (None, true) => start_events.push(Event {
                t: 0.0,
                kind: "redundancy".into(),
                message: format!(
                    "arm `{}` is redundant ({} joints, task dimension {}) and has no posture task: its self-motion is not actuated (set arms.posture)",
                    a.name, am.dof, am.task_dim
                ),
            }),
            _ => {}
        }
    }
    // Reject a singular start with a clear message.
    nominal.update(&q0, &qd0, &x0_sys, &v00).map_err(|e| match e {
        SystemError::SingularArm { arm, sigma_min, bound } => SimError::Unreachable {
            arm: s.arms[arm].name.clone(),
            grasp: s.arms[arm].grasp.clone(),
            detail: format!("the start configuration is singular (smallest singular value {sigma_min:.2e} < {bound:.1e})"),
        },
        other => SimError::System { context: "model at the start pose".into(), source: other },
    })?;

    // Plant.
    let mut plant: PlantSim<P, D> = match sim.plant {
        PlantKind::Constrained => {
            let p = ConstrainedPlant::new(
                built.true_chains.clone(),
                built.true_object.clone(),
                built.grasps.clone(),
                PlantOptions {
                    gravity: built.gravity,
                    baumgarte_velocity_gain: sim.baumgarte[0],
                    baumgarte_position_gain: sim.baumgarte[1],
                },
            )
            .map_err(sys_err("constrained plant"))?;
            PlantSim::Constrained(ConstrainedSim::new(p, disturbance.clone(), sim.projection))
        }
        PlantKind::Reduced => {
            let sys = CooperativeSystem::new(
                built.true_chains.clone(),
                built.true_object.clone(),
                built.grasps.clone(),
                SystemOptions {
                    gravity: built.gravity,
                    singular_value_bound: 0.0,
                    psi_matrix: false,
                    ..SystemOptions::default()
                },
            )
            .map_err(sys_err("reduced plant"))?;
            PlantSim::Reduced(ReducedSim::new(sys, disturbance.clone(), &q0))
        }
    };
    let mut x = match &plant {
        PlantSim::Constrained(c) => {
            let mut x = vec![0.0; c.state_len()];
            c.init_state(&q0, &qd0, &pose0, &v00, &mut x);
            x
        }
        PlantSim::Reduced(r) => {
            let mut x = vec![0.0; r.state_len()];
            r.init_state(&pose0, &v00, &mut x);
            x
        }
    };
    let n_state = x.len();
    let mut integ = match sim.integrator {
        IntegratorKind::Rk4 => Integ::Rk4(Rk4::new(n_state), sim.substeps),
        IntegratorKind::Dopri5 => Integ::Dp(DormandPrince::new(n_state, sim.rtol, sim.atol, dt)),
    };

    // Logging.
    let space = if D == 3 {
        ObjectSpace::Planar
    } else {
        ObjectSpace::Spatial
    };
    let rate = opts.log_rate.unwrap_or(s.logging.rate);
    let mcap_path = opts.out_dir.as_ref().map(|d| d.join("run.mcap"));
    if let Some(d) = &opts.out_dir {
        std::fs::create_dir_all(d)
            .map_err(|e| SimError::Output(format!("cannot create `{}`: {e}", d.display())))?;
    }
    let out_err = |e: coop_log::LogError| SimError::Output(e.to_string());
    let mut logging = match (&mcap_path, rate > 0.0) {
        (Some(path), true) => {
            let lay = layout(s, &built, space, info.observer.is_some());
            let mut log = RunLog::create(path, &lay).map_err(out_err)?;
            for f in &s.files {
                let name = f
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                log.attach_scenario(&name, f).map_err(out_err)?;
            }
            let mut seen: Vec<&Path> = Vec::new();
            for a in &s.arms {
                if !seen.contains(&a.urdf.as_path()) {
                    seen.push(&a.urdf);
                    let name = a
                        .urdf
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    log.attach_urdf(&name, &a.urdf).map_err(out_err)?;
                }
            }
            let links_per_arm = lay.arms.iter().map(|a| a.links.len()).collect::<Vec<_>>();
            let total = 1 + links_per_arm.iter().sum::<usize>();
            let every = ((1.0 / (rate * dt)).round() as u64).max(1);
            let lumped = match info.observer {
                Some(_) => {
                    let axes = space.axis_names();
                    Some(
                        log.logger()
                            .add_signal(
                                LUMPED_TOPIC,
                                "coop.LumpedDisturbance",
                                "The observer's estimate beside the lumped disturbance the plant produced, Theta_lumped = v0_dot - (Omega^-1 u + Upsilon) with the nominal model at the sample (F_d plus model mismatch plus faults), and estimate minus lumped.",
                                &coop_log::SignalLayout::new()
                                    .group("estimate", axes)
                                    .group("lumped", axes)
                                    .group("error", axes),
                            )
                            .map_err(out_err)?,
                    )
                }
                None => None,
            };
            Some(Logging {
                log,
                every,
                frames: s.logging.frame_transforms,
                poses: vec![Isometry3::identity(); total],
                links_per_arm,
                pose_buf: vec![0.0; P::FLAT],
                lumped,
            })
        }
        _ => None,
    };

    // Buffers.
    let mut acc = Accumulator::new(
        D,
        P::POSITION_DIM,
        sim.settling_tolerance,
        0.9 * sim.duration,
    );
    let mut summary = Summary::blank();
    let mut events: Vec<Event> = start_events;
    let mut tau_arms: Vec<DVector<f64>> = dofs.iter().map(|&n| DVector::zeros(n)).collect();
    let mut tau_flat = vec![0.0; nq];
    let mut q = q0.clone();
    let mut qd = qd0.clone();
    let mut fd = vec![0.0; D];
    let mut theta = DVector::zeros(D);
    let mut fint = vec![0.0; nb];
    let mut meas_pose = vec![0.0; P::FLAT];
    let mut meas_v = [0.0; 6];
    let mut trace = opts.keep_trace.then(Trace::default);
    let mut stop_reason: Option<String> = None;
    let mut saturation_reported = false;
    let mut t_reached = 0.0;
    let mut k_done = 0u64;
    let wall = Instant::now();

    for k in 0..steps {
        let t = k as f64 * dt;
        // 1. Plant state at the sample.
        let v0s: [f64; 6];
        {
            let (pf, v) = match &mut plant {
                PlantSim::Constrained(c) => {
                    let (qq, qqd, pf, v) = c.split(&x);
                    q.copy_from_slice(qq);
                    qd.copy_from_slice(qqd);
                    (pf, v)
                }
                PlantSim::Reduced(r) => {
                    let (qq, qqd) = r.sync(t, &x)?;
                    q.copy_from_slice(qq);
                    qd.copy_from_slice(qqd);
                    (&x[..P::FLAT], &x[P::FLAT..])
                }
            };
            meas_pose.copy_from_slice(pf);
            let mut vv = [0.0; 6];
            vv[..D].copy_from_slice(v);
            v0s = vv;
        }
        let true_pose = P::read_flat(&meas_pose);
        let v0 = svec::<D>(&v0s);
        // Sensor noise on what the controller measures.
        meas_v[..D].copy_from_slice(&v0s[..D]);
        let mut noisy = [0.0; 6];
        faults.add_sensor_noise(k, &mut noisy[..D], &mut meas_v[..D]);
        let meas = if noisy[..D].iter().any(|v| *v != 0.0) {
            true_pose.perturbed(&noisy[..D])
        } else {
            true_pose
        };
        let meas_sys = meas.to_system();
        // 2. Nominal model at the sample.
        if let Err(e) = nominal.update(&q, &qd, &meas_sys, &meas_v[..D]) {
            let (kind, msg) = match &e {
                SystemError::SingularArm {
                    arm,
                    sigma_min,
                    bound,
                } => (
                    "singularity",
                    format!(
                        "arm `{}` singular: smallest singular value {sigma_min:.3e} < {bound:.1e}",
                        s.arms[*arm].name
                    ),
                ),
                other => ("divergence", format!("model evaluation failed: {other}")),
            };
            events.push(Event {
                t,
                kind: kind.into(),
                message: msg.clone(),
            });
            stop_reason = Some(msg);
            break;
        }
        let m = nominal.model();
        let cm = ControlModel::<D> {
            omega: SMatrix::<f64, D, D>::from_fn(|r, c| m.omega[(r, c)]),
            psi_v: svec::<D>(m.psi_v0.as_slice()),
            gamma: svec::<D>(m.gamma.as_slice()),
        };
        // 3. Reference and controller.
        let reference = match traj.sample(t) {
            Ok(r) => r,
            Err(e) => {
                stop_reason = Some(format!("reference: {e}"));
                break;
            }
        };
        let state = ObjectState {
            pose: meas,
            velocity: svec::<D>(&meas_v[..D]),
        };
        let u = match controller.step(t, dt, &state, &reference, &cm) {
            Ok(u) => u,
            Err(e) => {
                let msg = format!("controller `{}` failed: {e}", info.name);
                events.push(Event {
                    t,
                    kind: "controller".into(),
                    message: msg.clone(),
                });
                stop_reason = Some(msg);
                break;
            }
        };
        let sig = *controller.signals();
        // True Θ = −Ω⁻¹ F_d at the sample (nominal Ω, the one the observer works with).
        disturbance.eval(t, &mut fd);
        nominal
            .disturbance_term(&fd, &mut theta)
            .map_err(sys_err("disturbance term"))?;
        // 4. Distribution to joint torques.
        let theta_hat = info.observer.map(|_| sig.theta_hat);
        if let Err(e) = nominal.distribute(u.as_slice(), theta_hat.as_ref().map(|v| v.as_slice())) {
            stop_reason = Some(format!("wrench distribution failed: {e}"));
            break;
        }
        let dist = nominal.distribution();
        for (i, slot) in nominal.assembly().arms.iter().enumerate() {
            tau_arms[i].copy_from(&dist.joint_torques.rows(slot.joint_offset, slot.dof));
        }
        // 5. Faults and limits.
        let rep = faults.apply_torques(t, &mut tau_arms);
        if let Some((a, j)) = rep.activated {
            let msg = format!(
                "actuator fault on arm `{}` joint {j} active",
                s.arms[a].name
            );
            events.push(Event {
                t,
                kind: "fault".into(),
                message: msg,
            });
        }
        if rep.saturated > 0 && !saturation_reported {
            saturation_reported = true;
            events.push(Event {
                t,
                kind: "saturation".into(),
                message: format!(
                    "{} joint torque(s) clipped (first occurrence)",
                    rep.saturated
                ),
            });
        }
        let mut max_tau = 0.0f64;
        for (i, slot) in nominal.assembly().arms.iter().enumerate() {
            for j in 0..slot.dof {
                tau_flat[slot.joint_offset + j] = tau_arms[i][j];
                max_tau = max_tau.max(tau_arms[i][j].abs());
            }
        }
        // 6. Plant over the period.
        let res = match &mut plant {
            PlantSim::Constrained(c) => {
                c.tau.copy_from_slice(&tau_flat);
                c.record_next();
                integ.advance(c, t, t + dt, &mut x)
            }
            PlantSim::Reduced(r) => {
                r.tau.copy_from_slice(&tau_flat);
                r.record_next();
                integ.advance(r, t, t + dt, &mut x)
            }
        };
        let (sample, drift): (&PlantSample, f64) = match &mut plant {
            PlantSim::Constrained(c) => {
                let d = c.take_drift();
                (&c.sample, d)
            }
            PlantSim::Reduced(r) => (&r.sample, 0.0),
        };
        // 7. Metrics at the sample (true state).
        let ek = true_pose.error_kinematics(&v0, &reference);
        acc.error(t, ek.e.as_slice());
        acc.observer(theta_hat.as_ref().map(|v| v.as_slice()), theta.as_slice());
        // Θ_lumped = v̇0 (true) − (Ω⁻¹ u + Υ) (nominal model at the sample).
        let mn = nominal.model();
        let mut lumped = [0.0; 6];
        for i in 0..D {
            let mut a = mn.upsilon[i];
            for j in 0..D {
                a += mn.omega_inv[(i, j)] * u[j];
            }
            lumped[i] = sample.vd0[i] - a;
        }
        acc.observer_lumped(theta_hat.as_ref().map(|v| v.as_slice()), &lumped[..D]);
        if info.has_sigma {
            acc.sigma(t, sig.sigma.as_slice());
        }
        acc.control(u.as_slice(), dt, k == 0);
        // Internal part of the plant's grasp forces: λ − (Gᵀ)⁺ (Gᵀ λ), with the nominal model's
        // (load-share weighted) pseudo-inverse at the sample.
        let pinv = &nominal.distribution().pseudo_inverse;
        let gm = &nominal.model().grasp_jacobian;
        let mut gtl = [0.0; 6];
        for j in 0..D {
            let mut v = 0.0;
            for r in 0..nb {
                v += gm[(r, j)] * sample.grasp_forces[r];
            }
            gtl[j] = v;
        }
        let mut fnorm2 = 0.0f64;
        for r in 0..nb {
            let mut v = sample.grasp_forces[r];
            for j in 0..D {
                v -= pinv[(r, j)] * gtl[j];
            }
            fint[r] = v;
            fnorm2 += v * v;
        }
        acc.plant(
            max_tau,
            fnorm2.sqrt(),
            sample.constraint_violation.max(drift),
            sample.velocity_violation,
            rep.saturated > 0,
        );
        if let Some(tr) = &mut trace {
            tr.t.push(t);
            tr.pose.push(meas_pose.clone());
            tr.error.push(ek.e.as_slice().to_vec());
            tr.u.push(u.as_slice().to_vec());
            tr.internal_force.push(fnorm2.sqrt());
            tr.q.push(q.clone());
            tr.qd.push(qd.clone());
        }
        // 8. Logging.
        if let Some(lg) = &mut logging {
            let tn = to_ns(t);
            for ev in events.iter().filter(|e| e.t == t) {
                let level = if ev.kind == "saturation" || ev.kind == "redundancy" {
                    LogLevel::Warning
                } else {
                    LogLevel::Error
                };
                lg.log
                    .event(tn, level, &format!("{}: {}", ev.kind, ev.message))
                    .map_err(out_err)?;
            }
            if k % lg.every == 0 {
                let l = &mut lg.log;
                true_pose.write_flat(&mut lg.pose_buf);
                let pose_fields = pose_log_fields::<P, D>(&lg.pose_buf);
                l.object_pose(tn, &pose_fields[..space.pose_names().len()])
                    .map_err(out_err)?;
                l.object_velocity(tn, v0.as_slice()).map_err(out_err)?;
                let mut rp = [0.0; 7];
                reference.pose.write_flat(&mut rp);
                let rf = pose_log_fields::<P, D>(&rp);
                l.reference(
                    tn,
                    &rf[..space.pose_names().len()],
                    reference.velocity.as_slice(),
                    reference.acceleration.as_slice(),
                )
                .map_err(out_err)?;
                l.tracking_error(tn, ek.e.as_slice(), ek.e_dot.as_slice())
                    .map_err(out_err)?;
                l.control(
                    tn,
                    u.as_slice(),
                    sig.u0.as_slice(),
                    sig.us.as_slice(),
                    sig.ud.as_slice(),
                )
                .map_err(out_err)?;
                l.sigma(tn, sig.sigma.as_slice()).map_err(out_err)?;
                if let Some(th) = &theta_hat {
                    l.observer(tn, th.as_slice(), theta.as_slice())
                        .map_err(out_err)?;
                    if let Some(ch) = &lg.lumped {
                        let mut err = [0.0; 6];
                        for i in 0..D {
                            err[i] = th[i] - lumped[i];
                        }
                        l.logger()
                            .log_signal_parts(ch, tn, &[th.as_slice(), &lumped[..D], &err[..D]])
                            .map_err(out_err)?;
                    }
                }
                for (i, slot) in nominal.assembly().arms.iter().enumerate() {
                    let o = slot.joint_offset;
                    l.joint_state(
                        tn,
                        i,
                        &q[o..o + slot.dof],
                        &qd[o..o + slot.dof],
                        tau_arms[i].as_slice(),
                    )
                    .map_err(out_err)?;
                }
                l.grasp_forces(tn, &sample.grasp_forces).map_err(out_err)?;
                l.internal_forces(tn, &fint).map_err(out_err)?;
                if lg.frames {
                    nominal
                        .update_body_poses()
                        .map_err(|source| SimError::System {
                            context: "link poses for the frame log".into(),
                            source,
                        })?;
                    lg.poses[0] = true_pose.to_system().to_isometry();
                    let mut idx = 1;
                    for (i, slot) in nominal.assembly().arms.iter().enumerate() {
                        let ws = nominal.workspace(i);
                        let nl = lg.links_per_arm[i];
                        lg.poses[idx] = *slot.chain.base_pose();
                        for (b, p) in ws.body_poses.iter().enumerate().take(nl.saturating_sub(1)) {
                            lg.poses[idx + 1 + b] = *p;
                        }
                        if nl > ws.body_poses.len() + 1 {
                            lg.poses[idx + nl - 1] = ws.tip_pose;
                        }
                        idx += nl;
                    }
                    l.frames(tn, &lg.poses).map_err(out_err)?;
                }
            }
        }
        k_done = k + 1;
        t_reached = t;
        if let Some(p) = opts.progress.as_mut() {
            p(k + 1, steps);
        }
        // 9. Divergence checks.
        if let Err(e) = res {
            let msg = e.to_string();
            events.push(Event {
                t,
                kind: "divergence".into(),
                message: msg.clone(),
            });
            stop_reason = Some(msg);
            break;
        }
        t_reached = t + dt;
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            let msg = format!(
                "plant state entry {i} is not finite after t = {:.6} s",
                t + dt
            );
            events.push(Event {
                t: t + dt,
                kind: "divergence".into(),
                message: msg.clone(),
            });
            stop_reason = Some(msg);
            break;
        }
        let enorm = ek.e.norm();
        if enorm.is_nan() || enorm > sim.divergence_bound {
            let msg = format!(
                "tracking error norm {enorm:.3e} exceeds the divergence bound {}",
                sim.divergence_bound
            );
            events.push(Event {
                t,
                kind: "divergence".into(),
                message: msg.clone(),
            });
            stop_reason = Some(msg);
            break;
        }
    }
    let wall_s = wall.elapsed().as_secs_f64();
    // Log the closing events (those of the step that stopped the run).
    if let Some(lg) = &mut logging {
        if let Some(ev) = events.last() {
            if stop_reason.is_some() {
                let _ = lg.log.event(
                    to_ns(ev.t),
                    LogLevel::Error,
                    &format!("{}: {}", ev.kind, ev.message),
                );
            }
        }
    }

    // Summary.
    let ok = stop_reason.is_none();
    acc.finish(&mut summary, info.observer.is_some(), info.has_sigma);
    summary.scenario = s.name.clone();
    summary.scenario_file = s.path.display().to_string();
    summary.controller = info.name.clone();
    summary.controller_kind = info.kind.clone();
    summary.gains = info.gains.clone();
    summary.plant = match sim.plant {
        PlantKind::Constrained => "constrained".into(),
        PlantKind::Reduced => "reduced".into(),
    };
    summary.integrator = match sim.integrator {
        IntegratorKind::Rk4 => "rk4".into(),
        IntegratorKind::Dopri5 => "dopri5".into(),
    };
    summary.substeps = sim.substeps;
    summary.object_model = match built.nominal_object.model {
        ObjectModel::Physical => "physical".into(),
        ObjectModel::Paper => "paper".into(),
    };
    summary.axes = space.axis_names().iter().map(|a| a.to_string()).collect();
    summary.duration_s = t_reached;
    summary.requested_duration_s = sim.duration;
    summary.control_period_s = dt;
    summary.control_steps = k_done;
    summary.wall_time_s = wall_s;
    summary.realtime_factor = if wall_s > 0.0 {
        t_reached / wall_s
    } else {
        f64::INFINITY
    };
    summary.plant_evaluations = integ.evaluations();
    summary.observer = info.observer.map(str::to_string);
    summary.events = events;
    summary.ok = ok;
    summary.reason = stop_reason;
    summary.mcap = if logging.is_some() {
        mcap_path.as_ref().map(|p| p.display().to_string())
    } else {
        None
    };
    if let Some(mut lg) = logging {
        let json = serde_json::to_value(&summary).map_err(|e| SimError::Output(e.to_string()))?;
        lg.log.summary(&json).map_err(out_err)?;
        let stats = lg.log.finish().map_err(out_err)?;
        summary.mcap_messages = stats.messages;
    }
    if let Some(d) = &opts.out_dir {
        let text =
            serde_json::to_string_pretty(&summary).map_err(|e| SimError::Output(e.to_string()))?;
        let p = d.join("summary.json");
        std::fs::write(&p, text + "\n")
            .map_err(|e| SimError::Output(format!("cannot write `{}`: {e}", p.display())))?;
    }
    Ok(RunOutcome { summary, trace })
}

/// The flat pose in the log's field order (planar x, y, θ; spatial x, y, z, qx, qy, qz, qw — the
/// same as the flat layout).
fn pose_log_fields<P: SimPose<D>, const D: usize>(flat: &[f64]) -> [f64; 7] {
    let mut out = [0.0; 7];
    out[..P::FLAT].copy_from_slice(&flat[..P::FLAT]);
    out
}

/// The time Θ̇ bound of a disturbance, for documentation (max over a grid of |dF_d/dt|).
pub fn max_disturbance_rate(dist: &Disturbance, duration: f64) -> Vec<f64> {
    let d = dist.dim();
    let mut best = vec![0.0f64; d];
    let mut r = vec![0.0; d];
    let n = 10_000;
    for k in 0..=n {
        dist.eval_rate(duration * k as f64 / n as f64, &mut r);
        for i in 0..d {
            best[i] = best[i].max(r[i].abs());
        }
    }
    best
}
