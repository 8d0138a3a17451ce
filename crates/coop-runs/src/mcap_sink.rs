//! [`McapSink`]: the run's MCAP log (coop-log's [`RunLog`]: Foxglove schemas, attachments, the
//! embedded summary) as a [`Sink`] of a [`Simulation`] (docs/mcap.md lists the channels).

use std::path::{Path, PathBuf};

use coop_dynamics::ChainLinks;
use coop_log::{
    ArmSpec as LogArm, LogLevel, ObjectSpace, RunLayout, RunLog, SceneContact, SceneContactMode,
    SignalChannel,
};
use coop_system::{CooperativeSystem, GraspKind};
use nalgebra::Isometry3;

use coop_sim::metrics::{Event, EventKind, Summary};
use coop_sim::simulation::{Simulation, Sink, StepView};
use coop_sim::SimError;

/// Topic of the observer's estimate beside the lumped disturbance (`coop.LumpedDisturbance`).
pub const LUMPED_TOPIC: &str = "/observer/theta_lumped";

fn to_ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

fn out_err(e: coop_log::LogError) -> SimError {
    SimError::Output(e.to_string())
}

/// The links of arm `a`'s URDF that move with its chain (coop-dynamics' [`ChainLinks`]).
fn chain_links(a: &coop_sim::scenario::ArmSpec) -> Result<ChainLinks, SimError> {
    let xml = coop_dynamics::read_text(&a.urdf).map_err(|source| SimError::UrdfFile {
        arm: a.name.clone(),
        path: a.urdf.clone(),
        source,
    })?;
    let urdf_err = |source| SimError::Urdf {
        arm: a.name.clone(),
        path: a.urdf.clone(),
        source,
    };
    ChainLinks::from_urdf_str(&xml, &a.base_link, &a.tip_link).map_err(urdf_err)
}

/// The log's layout: every arm's joints, links (the base link and every link below the chain's
/// first joint, under their URDF parents), robot description (the URDF of those links, named as
/// their frames) and grasp-force names; and each arm's [`ChainLinks`].
fn layout(sim: &Simulation, space: ObjectSpace) -> Result<(RunLayout, Vec<ChainLinks>), SimError> {
    let sys = sim.system();
    let mut arms = Vec::new();
    let mut links = Vec::new();
    for (a, slot) in sim.scenario().arms.iter().zip(&sys.assembly().arms) {
        let l = chain_links(a)?;
        let description = l
            .description(&coop_log::frame_prefix(&a.name))
            .map_err(|source| SimError::Urdf {
                arm: a.name.clone(),
                path: a.urdf.clone(),
                source,
            })?;
        arms.push(LogArm {
            name: a.name.clone(),
            joints: slot.chain.joint_names().to_vec(),
            links: l.names().to_vec(),
            parents: l.parents().to_vec(),
            chain: l.chain_indices(),
            description: Some(description),
            grasp_force: space
                .grasp_force_names(slot.grasp.kind == GraspKind::Rigid)
                .iter()
                .map(|n| n.to_string())
                .collect(),
        });
        links.push(l);
    }
    let size = sys.object().size;
    let contact_names = sim.contact_arm_names();
    let contacts = (sim.scenario().arms.iter().enumerate())
        .filter(|(_, a)| contact_names.contains(&a.name))
        .map(|(i, _)| i)
        .collect();
    let layout = RunLayout {
        space,
        arms,
        observer: sim.has_observer(),
        object_size: [size.x, size.y, size.z],
        contacts,
    };
    Ok((layout, links))
}

/// Writes `run.mcap`: every channel at each `every`-th control step (k = 0, every, 2·every, … <
/// N) and at the final state (t = T = N · dt) of a run that reached its duration, events as they
/// happen, the scenario files and URDFs as attachments, the summary at the end. A valid file also
/// when dropped early.
pub struct McapSink {
    log: RunLog,
    path: PathBuf,
    every: u64,
    final_k: u64,
    frames: bool,
    space: ObjectSpace,
    poses: Vec<Isometry3<f64>>,
    links: Vec<ChainLinks>,
    lumped: Option<SignalChannel>,
    /// `/controller/signals` and its field count, when the controller declares signals.
    signals: Option<(SignalChannel, usize)>,
    /// `/contacts`, with contact grasps.
    contacts: Option<SignalChannel>,
    /// `/contacts/torsion`, with soft fingers.
    torsion: Option<SignalChannel>,
    /// `/distribution/qp`, with `[distribution] kind = "qp"`.
    qp: Option<SignalChannel>,
    err: [f64; 6],
    /// Per contact grasp (in arm order): its grasp force's offset in the stacked grasp forces
    /// and its tip link's index in `poses` (where `/scene` draws its arrow).
    contact_at: Vec<(usize, usize)>,
    /// The contacts of the sample, for `/scene`.
    scene_contacts: Vec<SceneContact>,
}

impl McapSink {
    /// Creates `path` for `sim`, logging at `rate` Hz (rounded to a whole number of control
    /// periods) with frame transforms when the scenario's `logging.frame_transforms` says so.
    pub fn create(path: &Path, sim: &Simulation, rate: f64) -> Result<McapSink, SimError> {
        let s = sim.scenario();
        let space = if sim.system().object_dim() == 3 {
            ObjectSpace::Planar
        } else {
            ObjectSpace::Spatial
        };
        let (lay, links) = layout(sim, space)?;
        let mut log = RunLog::create(path, &lay).map_err(out_err)?;
        // Every input file, each once, and where it came from (crate::inputs).
        crate::inputs::attach(&mut log, s)?;
        let total = 1 + links.iter().map(ChainLinks::len).sum::<usize>();
        let every = coop_sim::log_interval(rate, sim.control_period());
        let lumped = match sim.has_observer() {
            true => Some(lumped_channel(&mut log, space)?),
            false => None,
        };
        let contact_arms = sim.contact_arm_names();
        let contacts = match contact_arms.is_empty() {
            true => None,
            false => Some(contacts_channel(&mut log, &contact_arms)?),
        };
        let soft_arms = sim.soft_finger_arm_names();
        let torsion = match soft_arms.is_empty() {
            true => None,
            false => Some(torsion_channel(&mut log, &soft_arms)?),
        };
        let names = sim.controller_signal_names();
        let signals = match names.is_empty() {
            true => None,
            false => Some((signals_channel(&mut log, &names)?, names.len())),
        };
        let qp = match s.distribution.kind {
            coop_sim::distribution::DistributionKind::Qp => Some(qp_channel(&mut log, sim)?),
            coop_sim::distribution::DistributionKind::PseudoInverse => None,
        };
        let contact_at = contact_offsets(log.layout(), &links);
        let scene_contacts = vec![
            SceneContact {
                point: [0.0; 3],
                force: [0.0; 3],
                mode: SceneContactMode::Open,
            };
            contact_at.len()
        ];
        Ok(McapSink {
            log,
            path: path.to_path_buf(),
            every,
            final_k: sim.steps().1,
            frames: s.logging.frame_transforms,
            space,
            poses: vec![Isometry3::identity(); total],
            links,
            lumped,
            contacts,
            torsion,
            signals,
            qp,
            err: [0.0; 6],
            contact_at,
            scene_contacts,
        })
    }

    /// `/tf` and `/scene`: the object's frame, the link frames of every arm (its [`ChainLinks`],
    /// in order) after it, and the contact grasps' arrows.
    fn write_frames(&mut self, tn: u64, s: &StepView<'_>) -> Result<(), SimError> {
        let sys: &CooperativeSystem = s.system;
        self.poses[0] = s.pose_isometry;
        let mut idx = 1;
        for (i, (slot, links)) in sys.assembly().arms.iter().zip(&self.links).enumerate() {
            let out = &mut self.poses[idx..idx + links.len()];
            links
                .world_poses(&slot.chain, sys.workspace(i), out)
                .map_err(|source| SimError::Dynamics {
                    arm: self.log.layout().arms[i].name.clone(),
                    source,
                })?;
            idx += links.len();
        }
        if self.contact_at.is_empty() {
            return self.log.frames(tn, &self.poses).map_err(out_err);
        }
        self.scene_contacts(s);
        self.log
            .frames_with_contacts(tn, &self.poses, &self.scene_contacts)
            .map_err(out_err)
    }

    /// The contact grasps of the sample for `/scene`: each one's force from the plant's grasp
    /// forces (on the object, world axes; planar: z = 0), at its arm's tip (the contact point
    /// while it touches), its mode from [`StepView::contacts`].
    fn scene_contacts(&mut self, s: &StepView<'_>) {
        let width = self.space.grasp_force_names(false).len();
        for (k, (c, &(offset, tip))) in self
            .scene_contacts
            .iter_mut()
            .zip(&self.contact_at)
            .enumerate()
        {
            let f = &s.grasp_forces[offset..offset + width];
            c.force = [f[0], f[1], if width == 3 { f[2] } else { 0.0 }];
            c.point = self.poses[tip].translation.vector.into();
            c.mode = match s.contacts[4 * k + 3] {
                0.0 => SceneContactMode::Stick,
                1.0 => SceneContactMode::Slip,
                _ => SceneContactMode::Open,
            };
        }
    }

    /// The events raised since the previous view, at its time; returns that time in ns.
    fn write_events(&mut self, s: &StepView<'_>) -> Result<u64, SimError> {
        let tn = to_ns(s.t);
        for ev in s.events {
            self.log
                .event(tn, level(ev.kind), &format!("{}: {}", ev.kind, ev.message))
                .map_err(out_err)?;
        }
        Ok(tn)
    }

    fn write_sample(&mut self, tn: u64, s: &StepView<'_>) -> Result<(), SimError> {
        let names = self.space.pose_names().len();
        let l = &mut self.log;
        l.object_pose(tn, &s.pose[..names]).map_err(out_err)?;
        l.object_velocity(tn, s.velocity).map_err(out_err)?;
        l.reference(
            tn,
            &s.reference_pose[..names],
            s.reference_velocity,
            s.reference_acceleration,
        )
        .map_err(out_err)?;
        l.tracking_error(tn, s.error, s.error_rate)
            .map_err(out_err)?;
        l.control(tn, s.u, s.u0, s.us, s.ud).map_err(out_err)?;
        l.sigma(tn, s.sigma).map_err(out_err)?;
        if let Some(th) = s.theta_hat {
            l.observer(tn, th, s.theta).map_err(out_err)?;
            if let Some(ch) = &self.lumped {
                let d = th.len();
                for i in 0..d {
                    self.err[i] = th[i] - s.theta_lumped[i];
                }
                l.logger()
                    .log_signal_parts(ch, tn, &[th, s.theta_lumped, &self.err[..d]])
                    .map_err(out_err)?;
            }
        }
        for (i, slot) in s.system.assembly().arms.iter().enumerate() {
            let o = slot.joint_offset;
            l.joint_state(
                tn,
                i,
                &s.q[o..o + slot.dof],
                &s.qd[o..o + slot.dof],
                &s.torques[o..o + slot.dof],
            )
            .map_err(out_err)?;
        }
        if let Some((ch, n)) = &self.signals {
            if s.controller_signals.len() != *n {
                return Err(SimError::Output(format!(
                    "the controller declared {n} signals and reported {} at t = {} s",
                    s.controller_signals.len(),
                    s.t
                )));
            }
            l.logger()
                .log_signal(ch, tn, s.controller_signals)
                .map_err(out_err)?;
        }
        if let (Some(ch), Some(v)) = (&self.qp, s.qp) {
            l.logger().log_signal(ch, tn, v).map_err(out_err)?;
        }
        l.grasp_forces(tn, s.grasp_forces).map_err(out_err)?;
        l.internal_forces(tn, s.internal_forces).map_err(out_err)?;
        if let Some(ch) = &self.contacts {
            l.logger().log_signal(ch, tn, s.contacts).map_err(out_err)?;
        }
        if let Some(ch) = &self.torsion {
            l.logger().log_signal(ch, tn, s.torsion).map_err(out_err)?;
        }
        if self.frames {
            self.write_frames(tn, s)?;
        }
        Ok(())
    }
}

/// Per contact arm of `layout` (its [`RunLayout::contacts`]): the offset of its grasp force in
/// the stacked grasp forces (each arm's width its grasp-force field count) and the index of its
/// tip link (its chain's last link) in the sink's poses (the object first, then every arm's links).
fn contact_offsets(layout: &RunLayout, links: &[ChainLinks]) -> Vec<(usize, usize)> {
    let mut force = Vec::with_capacity(layout.arms.len());
    let mut pose = Vec::with_capacity(layout.arms.len());
    let (mut f, mut p) = (0, 1);
    for (arm, l) in layout.arms.iter().zip(links) {
        force.push(f);
        pose.push(p + arm.chain.last().copied().unwrap_or(0));
        f += arm.grasp_force.len();
        p += l.len();
    }
    layout
        .contacts
        .iter()
        .map(|&i| (force[i], pose[i]))
        .collect()
}

fn lumped_channel(log: &mut RunLog, space: ObjectSpace) -> Result<SignalChannel, SimError> {
    let axes = space.axis_names();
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
        .map_err(out_err)
}

/// Topic of the contact grasps' forces and modes (`coop.ContactForces`), with contact grasps.
pub const CONTACTS_TOPIC: &str = "/contacts";

fn contacts_channel(log: &mut RunLog, arms: &[String]) -> Result<SignalChannel, SimError> {
    let mut layout = coop_log::SignalLayout::new();
    for a in arms {
        layout = layout.group(
            a,
            &["normal_force", "tangential_force", "slip_speed", "mode"],
        );
    }
    log.logger()
        .add_signal(
            CONTACTS_TOPIC,
            "coop.ContactForces",
            "Each contact grasp at the sample: normal force f_n (N), tangential force |f_t| (N), slip speed of the tip on the face (m/s), mode (0 stick, 1 slip, 2 open).",
            &layout,
        )
        .map_err(out_err)
}

/// Topic of the soft fingers' torsional friction (`coop.ContactTorsion`), with soft fingers
/// (`torsional_friction` > 0); `/contacts` stays as it is for every contact.
pub const TORSION_TOPIC: &str = "/contacts/torsion";

fn torsion_channel(log: &mut RunLog, arms: &[String]) -> Result<SignalChannel, SimError> {
    let mut layout = coop_log::SignalLayout::new();
    for a in arms {
        layout = layout.group(a, &["torsional_torque", "spin_rate", "torsion_mode"]);
    }
    log.logger()
        .add_signal(
            TORSION_TOPIC,
            "coop.ContactTorsion",
            "Each soft finger at the sample: torsional torque τ_n on the object about the contact normal (N m), spin rate of the tip on the object about the normal (rad/s), torsion mode (0 stick, 1 slip).",
            &layout,
        )
        .map_err(out_err)
}

/// Topic of the controller's own signals (`coop.ControllerSignals`), when it declares any.
pub const CONTROLLER_SIGNALS_TOPIC: &str = "/controller/signals";

fn signals_channel(log: &mut RunLog, names: &[String]) -> Result<SignalChannel, SimError> {
    log.logger()
        .add_signal(
            CONTROLLER_SIGNALS_TOPIC,
            "coop.ControllerSignals",
            "The selected controller's own signals, named by the controller (units as it documents them).",
            &coop_log::SignalLayout::flat(names),
        )
        .map_err(out_err)
}

fn qp_channel(log: &mut RunLog, sim: &Simulation) -> Result<SignalChannel, SimError> {
    let arms: Vec<String> = sim.scenario().arms.iter().map(|a| a.name.clone()).collect();
    let joints: Vec<Vec<String>> = sim
        .system()
        .assembly()
        .arms
        .iter()
        .map(|a| a.chain.joint_names().to_vec())
        .collect();
    log.logger()
        .add_signal(
            coop_sim::distribution::QP_TOPIC,
            "coop.DistributionQp",
            "The wrench-distribution program of the step ([distribution] kind = \"qp\"): solve_us (wall clock of the whole distribution, us), iterations (interior-point, of every program solved), programs (1: the program without torque-bound rows sufficed, 2: a torque bound binds, 3: the slacked one ran), infeasible (1: the cones and torque bounds did not admit the controller's wrench, the nearest split was used), fallback (1: the bounds alone admitted no split, the pseudo-inverse's was used), slack (|G f - u|_inf of the split, N or N m), active_cones / active_torques (how many bind), and per arm / per joint 1 where a friction cone or normal-force bound / a torque bound binds.",
            &qp_signal_layout(&arms, &joints),
        )
        .map_err(out_err)
}

fn level(kind: EventKind) -> LogLevel {
    if kind.is_warning() {
        LogLevel::Warning
    } else {
        LogLevel::Error
    }
}

impl Sink for McapSink {
    fn wants_link_poses(&self, k: u64) -> bool {
        self.frames && (k % self.every == 0 || k == self.final_k)
    }

    fn record(&mut self, s: &StepView<'_>) -> Result<(), SimError> {
        let tn = self.write_events(s)?;
        if s.k % self.every == 0 {
            self.write_sample(tn, s)?;
        }
        Ok(())
    }

    fn record_final(&mut self, s: &StepView<'_>) -> Result<(), SimError> {
        // The state at T, off the grid or on it: the grid's samples are those of the control
        // steps 0 … N − 1, so T = N · dt is never logged twice.
        let tn = self.write_events(s)?;
        self.write_sample(tn, s)
    }

    fn finish(
        &mut self,
        summary: &mut Summary,
        stop_event: Option<&Event>,
    ) -> Result<(), SimError> {
        // The event that stopped the run (raised after the last logged sample).
        if let Some(ev) = stop_event {
            let _ = self.log.event(
                to_ns(ev.t),
                LogLevel::Error,
                &format!("{}: {}", ev.kind, ev.message),
            );
        }
        summary.mcap = Some(self.path.display().to_string());
        // Every message is written by now: the embedded summary says what summary.json says.
        summary.mcap_messages = self.log.messages_logged();
        let json = serde_json::to_value(&*summary).map_err(|e| SimError::Output(e.to_string()))?;
        self.log.summary(&json).map_err(out_err)?;
        let layout = self.log.foxglove_layout();
        let stats = self.log.finish().map_err(out_err)?;
        if stats.messages != summary.mcap_messages {
            return Err(SimError::Output(format!(
                "{}: {} messages written, {} counted",
                self.path.display(),
                stats.messages,
                summary.mcap_messages
            )));
        }
        self.write_layout(&layout)
    }
}

impl McapSink {
    /// `layout.json` beside the log: `layout`, a Foxglove layout made from the log's own channels
    /// (coop-log's `foxglove_layout`), so its plots name this run's arms, joints and axes.
    fn write_layout(&self, layout: &serde_json::Value) -> Result<(), SimError> {
        // run.mcap → layout.json; another name.mcap → name.layout.json.
        let stem = self
            .path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned());
        let name = match stem.as_deref() {
            Some("run") | None => "layout.json".to_string(),
            Some(s) => format!("{s}.layout.json"),
        };
        let path = self.path.with_file_name(name);
        let text =
            serde_json::to_vec_pretty(layout).map_err(|e| SimError::Output(e.to_string()))?;
        std::fs::write(&path, text)
            .map_err(|e| SimError::Output(format!("cannot write `{}`: {e}", path.display())))
    }
}

/// The layout of [`coop_sim::distribution::QP_TOPIC`]: [`coop_sim::distribution::QP_FIELDS`], then `cone_active.<arm>` (1 when the arm's friction
/// cone or a normal-force bound binds) and `torque_active.<arm>_<joint>` (1 when the joint's torque
/// bound binds).
pub fn qp_signal_layout(arm_names: &[String], joints: &[Vec<String>]) -> coop_log::SignalLayout {
    let joint_fields: Vec<String> = arm_names
        .iter()
        .zip(joints)
        .flat_map(|(a, js)| js.iter().map(move |j| format!("{a}_{j}")))
        .collect();
    coop_log::SignalLayout::new()
        .fields(&coop_sim::distribution::QP_FIELDS)
        .group("cone_active", arm_names)
        .group("torque_active", &joint_fields)
}
