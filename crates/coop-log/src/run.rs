//! The channels of a simulation run, typed: what `coop-sim` logs each step, under fixed topics
//! and schemas (documented in docs/mcap.md).

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Isometry3;

use crate::foxglove::{
    FrameTree, LogLevel, SceneArrow, SceneChannel, SceneLayout, TransformsChannel,
};
use crate::layout::ARM_COLORS;
use crate::signal::{SignalChannel, SignalLayout};
use crate::writer::{ChannelId, Logger, LoggerOptions, WriteStats};
use crate::LogError;

pub use crate::topics;

/// Name of the world frame in `/tf`.
pub const WORLD_FRAME: &str = "world";
/// Name of the object frame in `/tf`.
pub const OBJECT_FRAME: &str = "object";
/// Schema name of the robot-description channels: ROS's `std_msgs/msg/String`, one of the two
/// names Foxglove's URDF layer lists for a topic source.
pub const ROBOT_DESCRIPTION_SCHEMA: &str = "std_msgs/msg/String";

pub use coop_linalg::ObjectSpace;

/// One arm of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSpec {
    /// Arm name (unique; used in topics and frame names).
    pub name: String,
    /// Joint names, in the order of q.
    pub joints: Vec<String>,
    /// Link names, each after its parent: their frames are published in `/tf` as
    /// [`link_frame`]`(arm, link)`, `<arm>/<link>`.
    pub links: Vec<String>,
    /// The parent of each link: an index into `links` (of an earlier link), or `None` for a
    /// link whose parent frame is `world` (the arm's base link, placed by the base pose).
    pub parents: Vec<Option<usize>>,
    /// The links the arm's line strip in `/scene` goes through, in order (indices into `links`):
    /// the base link, each moving joint's child link, the tip.
    pub chain: Vec<usize>,
    /// The arm's robot description: URDF text whose link names are the frame names
    /// `<arm>/<link>` of `links`, published once at t = 0 on
    /// [`topics::robot_description`] (Foxglove's URDF layer draws it on `/tf`); `None`: none.
    pub description: Option<String>,
    /// Field names of this arm's grasp force (see [`ObjectSpace::grasp_force_names`]).
    pub grasp_force: Vec<String>,
}

impl ArmSpec {
    /// An arm whose links form a serial chain: each link's parent is the previous one (the
    /// first's is `world`), the line strip goes through all of them, no description.
    pub fn serial(name: &str, joints: &[&str], links: &[&str], grasp_force: &[&str]) -> ArmSpec {
        let own = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        ArmSpec {
            name: name.to_string(),
            joints: own(joints),
            links: own(links),
            parents: (0..links.len()).map(|i| i.checked_sub(1)).collect(),
            chain: (0..links.len()).collect(),
            description: None,
            grasp_force: own(grasp_force),
        }
    }
}

/// The `/tf` frame of link `link` of arm `arm`: `<arm>/<link>` ([`frame_prefix`] + link).
pub fn link_frame(arm: &str, link: &str) -> String {
    format!("{}{link}", frame_prefix(arm))
}

/// The prefix of arm `arm`'s link frames, `<arm>/`; a robot description published for the arm
/// names its links with it.
pub fn frame_prefix(arm: &str) -> String {
    format!("{arm}/")
}

/// What a run logs: the object space, the arms, and whether an observer runs.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLayout {
    /// Planar or spatial object.
    pub space: ObjectSpace,
    /// The arms, in the controller's order.
    pub arms: Vec<ArmSpec>,
    /// Log the observer channel (`/observer/theta`).
    pub observer: bool,
    /// Size of the box drawn for the object in the 3D panel (metres, object axes).
    pub object_size: [f64; 3],
    /// The arms (indices into `arms`, ascending) whose grasps are frictional contacts: `/scene`
    /// draws each one's contact force as an arrow, entity [`contact_entity`]`(arm)`
    /// ([`RunLog::frames_with_contacts`]). Empty: `/scene` has no arrow entities (and its
    /// schema does not spell out `foxglove.ArrowPrimitive`).
    pub contacts: Vec<usize>,
}

/// Length of a contact-force arrow in `/scene` per newton of contact force (m/N): 2 cm per N.
pub const CONTACT_ARROW_SCALE: f64 = 0.02;
/// Colour of the arrow of a sticking contact (green).
pub const STICK_COLOR: [f64; 4] = [0.10, 0.80, 0.20, 1.0];
/// Colour of the arrow of a slipping contact (red).
pub const SLIP_COLOR: [f64; 4] = [0.90, 0.10, 0.10, 1.0];

/// The `/scene` entity of arm `arm`'s contact-force arrow: `<arm>/contact`.
pub fn contact_entity(arm: &str) -> String {
    format!("{}contact", frame_prefix(arm))
}

/// What a contact does at a sample, for its `/scene` arrow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SceneContactMode {
    /// The contact point does not move on the object: a green arrow.
    Stick,
    /// The contact point slides on the object: a red arrow.
    Slip,
    /// No contact: no arrow.
    Open,
}

/// One contact at a sample, for [`RunLog::frames_with_contacts`]: where it touches the object
/// and the force the arm applies to the object there (world frame; m, N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneContact {
    /// The contact point.
    pub point: [f64; 3],
    /// The force on the object.
    pub force: [f64; 3],
    /// Stick, slip or open.
    pub mode: SceneContactMode,
}

impl SceneContact {
    /// Its arrow: `force` scaled by [`CONTACT_ARROW_SCALE`], the head's tip at the contact
    /// point (the arrow pushes on the object), coloured by the mode; `None` when open.
    pub fn arrow(&self) -> Option<SceneArrow> {
        let rgba = match self.mode {
            SceneContactMode::Stick => STICK_COLOR,
            SceneContactMode::Slip => SLIP_COLOR,
            SceneContactMode::Open => return None,
        };
        let vector = self.force.map(|f| CONTACT_ARROW_SCALE * f);
        let tail = [0, 1, 2].map(|k| self.point[k] - vector[k]);
        Some(SceneArrow { tail, vector, rgba })
    }
}

/// The log of one simulation run: a [`Logger`] with the run's channels registered.
/// Finishes on drop like the logger it owns.
#[derive(Debug)]
pub struct RunLog {
    logger: Logger,
    layout: RunLayout,
    pose: SignalChannel,
    velocity: SignalChannel,
    reference: SignalChannel,
    tracking_error: SignalChannel,
    control: SignalChannel,
    sigma: SignalChannel,
    observer: Option<SignalChannel>,
    joints: Vec<SignalChannel>,
    grasp_forces: SignalChannel,
    internal_forces: SignalChannel,
    events: ChannelId,
    tf: TransformsChannel,
    scene: SceneChannel,
    tree: FrameTree,
    /// The contact arrows of the sample being logged (one per [`RunLayout::contacts`]).
    arrows: Vec<Option<SceneArrow>>,
}

/// What [`RunLog::from_logger`] refuses: no arms, an arm name that is empty, holds '/' (it
/// prefixes frame names) or appears twice, links whose parents or chain indices do not fit, a
/// contact arm that is not one of the arms or appears twice.
fn check_layout(logger: &Logger, layout: &RunLayout) -> Result<(), LogError> {
    let invalid = |topic: &str, reason: String| LogError::InvalidChannel {
        path: logger.path().to_path_buf(),
        topic: topic.to_string(),
        reason,
    };
    if layout.arms.is_empty() {
        return Err(invalid(topics::TF, "the run has no arms".into()));
    }
    for (i, arm) in layout.arms.iter().enumerate() {
        if arm.name.is_empty() || arm.name.contains('/') {
            return Err(invalid(
                topics::TF,
                format!("arm #{i}: name {:?} is empty or contains '/'", arm.name),
            ));
        }
        if layout.arms[..i].iter().any(|a| a.name == arm.name) {
            return Err(invalid(
                topics::TF,
                format!("arm name {:?} appears twice", arm.name),
            ));
        }
        check_links(arm)
            .map_err(|reason| invalid(topics::TF, format!("arm {:?}: {reason}", arm.name)))?;
    }
    let n = layout.arms.len();
    for (k, &c) in layout.contacts.iter().enumerate() {
        if c >= n || layout.contacts[..k].contains(&c) {
            return Err(invalid(
                topics::SCENE,
                format!("contact arm #{c} is not one of the {n} arms or appears twice"),
            ));
        }
    }
    Ok(())
}

/// An arm's links: one parent entry per link, each parent an earlier link, chain indices in range.
fn check_links(arm: &ArmSpec) -> Result<(), String> {
    let n = arm.links.len();
    if arm.parents.len() != n {
        return Err(format!("{} links but {} parents", n, arm.parents.len()));
    }
    for (i, p) in arm.parents.iter().enumerate() {
        if p.is_some_and(|p| p >= i) {
            return Err(format!(
                "link {:?}: its parent must be an earlier link",
                arm.links[i]
            ));
        }
    }
    match arm.chain.iter().find(|&&c| c >= n) {
        Some(c) => Err(format!("chain index {c} is not one of the {n} links")),
        None => Ok(()),
    }
}

/// The /tf frame tree (world, object, each arm's links under their parents, the base links
/// under the world) and the scene that draws it (one coloured line strip per arm through its
/// chain links, the object as a box).
fn frames_and_scene(layout: &RunLayout) -> (FrameTree, SceneLayout) {
    let mut tree = FrameTree::new();
    let object = tree.add(OBJECT_FRAME, WORLD_FRAME);
    let mut scene = SceneLayout::new();
    for (k, arm) in layout.arms.iter().enumerate() {
        let names: Vec<String> = arm.links.iter().map(|l| link_frame(&arm.name, l)).collect();
        let frames: Vec<usize> = names
            .iter()
            .zip(&arm.parents)
            .map(|(name, p)| tree.add(name, p.map_or(WORLD_FRAME, |p| names[p].as_str())))
            .collect();
        let strip: Vec<usize> = arm.chain.iter().map(|&c| frames[c]).collect();
        if !strip.is_empty() {
            scene = scene.chain(&arm.name, strip, ARM_COLORS[k % ARM_COLORS.len()]);
        }
    }
    scene = scene.cube("object", object, layout.object_size, [0.6, 0.6, 0.6, 0.8]);
    for &c in &layout.contacts {
        scene = scene.arrow(&contact_entity(&layout.arms[c].name));
    }
    (tree, scene)
}

/// JSON Schema of a robot description message, `{data: <URDF text>}`: the shape of ROS's
/// `std_msgs/msg/String`, the schema Foxglove's URDF layer reads from a topic.
fn robot_description_schema() -> serde_json::Value {
    serde_json::json!({
        "title": ROBOT_DESCRIPTION_SCHEMA,
        "description": "Robot description: the URDF of one arm, its link names prefixed with the arm name as in /tf (<arm>/<link>)",
        "type": "object",
        "properties": {"data": {"type": "string", "description": "URDF XML text"}},
        "required": ["data"]
    })
}

/// Logs each arm's robot description once, at t = 0, on its own topic.
fn log_descriptions(logger: &mut Logger, layout: &RunLayout) -> Result<(), LogError> {
    let schema = robot_description_schema().to_string();
    for arm in &layout.arms {
        if let Some(text) = &arm.description {
            let id = logger.add_channel(
                &topics::robot_description(&arm.name),
                ROBOT_DESCRIPTION_SCHEMA,
                &schema,
            )?;
            logger.log(id, 0, &serde_json::json!({ "data": text }))?;
        }
    }
    Ok(())
}

impl RunLog {
    /// Creates `path` and registers the run's channels, with default logger options.
    pub fn create(path: impl AsRef<Path>, layout: &RunLayout) -> Result<RunLog, LogError> {
        Self::from_logger(Logger::create(path)?, layout)
    }

    /// Creates `path` with the given logger options and registers the run's channels.
    pub fn create_with(
        path: impl AsRef<Path>,
        layout: &RunLayout,
        options: &LoggerOptions,
    ) -> Result<RunLog, LogError> {
        Self::from_logger(Logger::create_with(path, options)?, layout)
    }

    /// Registers the run's channels on an existing logger.
    pub fn from_logger(mut logger: Logger, layout: &RunLayout) -> Result<RunLog, LogError> {
        let s = layout.space;
        check_layout(&logger, layout)?;
        let axes = s.axis_names();
        let wrench = s.wrench_names();
        let pose = logger.add_signal(
            topics::OBJECT_POSE,
            "coop.ObjectPose",
            "Object pose in the world frame. Planar: x, y (m), theta (rad, about world z). Spatial: x, y, z (m) and the unit quaternion qx, qy, qz, qw (world_T_object).",
            &SignalLayout::flat(s.pose_names()),
        )?;
        let velocity = logger.add_signal(
            topics::OBJECT_VELOCITY,
            "coop.ObjectVelocity",
            "Object velocity v0, world axes: linear (m/s) then angular (rad/s) components.",
            &SignalLayout::flat(axes),
        )?;
        let reference = logger.add_signal(
            topics::REFERENCE,
            "coop.Reference",
            "Reference trajectory: pose (as /object/pose), velocity and acceleration (as /object/velocity and its rate).",
            &SignalLayout::new()
                .group("pose", s.pose_names())
                .group("velocity", axes)
                .group("acceleration", axes),
        )?;
        let tracking_error = logger.add_signal(
            topics::TRACKING_ERROR,
            "coop.TrackingError",
            "Tracking error, object minus reference: pose error (m, rad; spatial: position error then rotation-vector error) and velocity error.",
            &SignalLayout::new().group("pose", axes).group("velocity", axes),
        )?;
        let control = logger.add_signal(
            topics::CONTROL_WRENCH,
            "coop.ControlWrench",
            "Object-space control wrench u = u0 + us + ud (N, N m; world axes, torque about the object origin) and its parts: nominal u0, switching us, disturbance compensation ud.",
            &SignalLayout::new()
                .group("u", wrench)
                .group("u0", wrench)
                .group("us", wrench)
                .group("ud", wrench),
        )?;
        let sigma = logger.add_signal(
            topics::SIGMA,
            "coop.SlidingSurface",
            "Integral sliding variable sigma, per object axis.",
            &SignalLayout::flat(axes),
        )?;
        let observer = if layout.observer {
            Some(logger.add_signal(
                topics::OBSERVER,
                "coop.DisturbanceEstimate",
                "Lumped disturbance Theta = -Omega^-1 F_d (object-space acceleration units): the observer's estimate, the true value from the plant, and estimate minus true.",
                &SignalLayout::new()
                    .group("estimate", axes)
                    .group("true", axes)
                    .group("error", axes),
            )?)
        } else {
            None
        };
        let mut joints = Vec::with_capacity(layout.arms.len());
        for arm in &layout.arms {
            let meta = BTreeMap::from([
                ("arm".to_string(), arm.name.clone()),
                ("joints".to_string(), arm.joints.join(",")),
            ]);
            // One schema name per arm: arms with different joints have different schemas, and
            // a schema name stands for one schema in the file.
            joints.push(logger.add_signal_with_metadata(
                &topics::joint_state(&arm.name),
                &format!("coop.JointState.{}", arm.name),
                "Joint states of one arm, one field per joint: position (rad or m), velocity, effort (applied joint torque, N m or N).",
                &SignalLayout::new()
                    .group("position", &arm.joints)
                    .group("velocity", &arm.joints)
                    .group("effort", &arm.joints),
                &meta,
            )?);
        }
        let mut grasp = SignalLayout::new();
        for arm in &layout.arms {
            grasp = grasp.group(&arm.name, &arm.grasp_force);
        }
        let grasp_forces = logger.add_signal(
            topics::GRASP_FORCES,
            "coop.GraspForces",
            "Force (and, for rigid grasps, torque) each arm applies to the object at its grasp, world axes (N, N m).",
            &grasp,
        )?;
        let internal_forces = logger.add_signal(
            topics::INTERNAL_FORCES,
            "coop.InternalForces",
            "Internal (squeeze) part of the grasp forces: the component in the null space of the grasp map, which moves nothing (N, N m).",
            &grasp,
        )?;
        let events = logger.add_log_channel(topics::EVENTS)?;

        let (tree, scene) = frames_and_scene(layout);
        let tf = logger.add_transforms(topics::TF, &tree)?;
        let scene = logger.add_scene(topics::SCENE, &tree, WORLD_FRAME, scene)?;
        log_descriptions(&mut logger, layout)?;
        Ok(RunLog {
            logger,
            layout: layout.clone(),
            pose,
            velocity,
            reference,
            tracking_error,
            control,
            sigma,
            observer,
            joints,
            grasp_forces,
            internal_forces,
            events,
            tf,
            scene,
            tree,
            arrows: vec![None; layout.contacts.len()],
        })
    }

    /// The underlying logger (to register and log further channels, attachments, metadata).
    pub fn logger(&mut self) -> &mut Logger {
        &mut self.logger
    }

    /// The layout the log was created with.
    pub fn layout(&self) -> &RunLayout {
        &self.layout
    }

    /// The frames of `/tf`, in the order [`RunLog::frames`] takes their poses: `object` first,
    /// then each arm's links (`<arm>/<link>`, in [`ArmSpec::links`] order) arm by arm.
    pub fn frame_names(&self) -> &[String] {
        self.tree.names()
    }

    /// Logs the object pose (planar [x, y, θ]; spatial [x, y, z, qx, qy, qz, qw]).
    pub fn object_pose(&mut self, t_ns: u64, pose: &[f64]) -> Result<(), LogError> {
        self.logger.log_signal(&self.pose, t_ns, pose)
    }

    /// Logs the object velocity v0 (d values).
    pub fn object_velocity(&mut self, t_ns: u64, v0: &[f64]) -> Result<(), LogError> {
        self.logger.log_signal(&self.velocity, t_ns, v0)
    }

    /// Logs the reference: pose (as [`RunLog::object_pose`]), velocity and acceleration (d each).
    pub fn reference(
        &mut self,
        t_ns: u64,
        pose: &[f64],
        velocity: &[f64],
        acceleration: &[f64],
    ) -> Result<(), LogError> {
        self.check_len(
            topics::REFERENCE,
            "reference pose",
            self.layout.space.pose_names().len(),
            pose.len(),
        )?;
        self.logger
            .log_signal_parts(&self.reference, t_ns, &[pose, velocity, acceleration])
    }

    /// Logs the tracking error: pose error and velocity error (d each).
    pub fn tracking_error(
        &mut self,
        t_ns: u64,
        pose_error: &[f64],
        velocity_error: &[f64],
    ) -> Result<(), LogError> {
        self.check_len(
            topics::TRACKING_ERROR,
            "pose error",
            self.layout.space.dim(),
            pose_error.len(),
        )?;
        self.logger
            .log_signal_parts(&self.tracking_error, t_ns, &[pose_error, velocity_error])
    }

    /// Logs the control wrench u and its parts u0, us, ud (d each).
    pub fn control(
        &mut self,
        t_ns: u64,
        u: &[f64],
        u0: &[f64],
        us: &[f64],
        ud: &[f64],
    ) -> Result<(), LogError> {
        let d = self.layout.space.dim();
        for (what, v) in [("u", u), ("u0", u0), ("us", us)] {
            self.check_len(topics::CONTROL_WRENCH, what, d, v.len())?;
        }
        self.logger
            .log_signal_parts(&self.control, t_ns, &[u, u0, us, ud])
    }

    /// Logs the sliding variable σ (d values).
    pub fn sigma(&mut self, t_ns: u64, sigma: &[f64]) -> Result<(), LogError> {
        self.logger.log_signal(&self.sigma, t_ns, sigma)
    }

    /// Logs the observer's Θ̂ beside the true Θ (d each; the error Θ̂ − Θ is computed here).
    /// Errors if the layout has no observer.
    pub fn observer(&mut self, t_ns: u64, estimate: &[f64], truth: &[f64]) -> Result<(), LogError> {
        let d = self.layout.space.dim();
        let Some(ch) = &self.observer else {
            return Err(LogError::InvalidChannel {
                path: self.logger.path().to_path_buf(),
                topic: topics::OBSERVER.into(),
                reason: "the run layout has no observer".into(),
            });
        };
        self.check_len(topics::OBSERVER, "observer estimate", d, estimate.len())?;
        self.check_len(topics::OBSERVER, "observer true value", d, truth.len())?;
        let mut err = [0.0; 6];
        for i in 0..d {
            err[i] = estimate[i] - truth[i];
        }
        self.logger
            .log_signal_parts(ch, t_ns, &[estimate, truth, &err[..d]])
    }

    /// Logs arm `arm`'s joint positions, velocities and efforts (n_arm each).
    pub fn joint_state(
        &mut self,
        t_ns: u64,
        arm: usize,
        position: &[f64],
        velocity: &[f64],
        effort: &[f64],
    ) -> Result<(), LogError> {
        let Some(ch) = self.joints.get(arm) else {
            return Err(LogError::InvalidChannel {
                path: self.logger.path().to_path_buf(),
                topic: format!("/arms/#{arm}/joint_state"),
                reason: format!("the run has {} arms", self.joints.len()),
            });
        };
        let n = self.layout.arms[arm].joints.len();
        for (what, v) in [
            ("joint positions", position),
            ("joint velocities", velocity),
        ] {
            coop_linalg::check_len(what, v.len(), n).map_err(|source| LogError::Input {
                path: self.logger.path().to_path_buf(),
                topic: topics::joint_state(&self.layout.arms[arm].name),
                source,
            })?;
        }
        self.logger
            .log_signal_parts(ch, t_ns, &[position, velocity, effort])
    }

    /// Logs the stacked grasp forces f_ee (all arms, in layout order).
    pub fn grasp_forces(&mut self, t_ns: u64, forces: &[f64]) -> Result<(), LogError> {
        self.logger.log_signal(&self.grasp_forces, t_ns, forces)
    }

    /// Logs the stacked internal forces (all arms, in layout order).
    pub fn internal_forces(&mut self, t_ns: u64, forces: &[f64]) -> Result<(), LogError> {
        self.logger.log_signal(&self.internal_forces, t_ns, forces)
    }

    /// Logs an event (singularity, saturation, fault, divergence, ...) as a `foxglove.Log` text.
    pub fn event(&mut self, t_ns: u64, level: LogLevel, text: &str) -> Result<(), LogError> {
        self.logger
            .log_text(self.events, t_ns, level, "coop-sim", text)
    }

    /// Logs `/tf` and `/scene` from the world poses of every frame, in [`RunLog::frame_names`]
    /// order: the object, then each arm's links. Contact arrows, if the layout has any, are
    /// drawn empty ([`RunLog::frames_with_contacts`] draws them).
    pub fn frames(&mut self, t_ns: u64, world_poses: &[Isometry3<f64>]) -> Result<(), LogError> {
        self.arrows.fill(None);
        self.log_frames(t_ns, world_poses)
    }

    /// [`RunLog::frames`] with each contact of [`RunLayout::contacts`] (in its order) drawn in
    /// `/scene` as the arrow of [`SceneContact::arrow`]. Errors when `contacts` does not have one
    /// entry per contact arm.
    pub fn frames_with_contacts(
        &mut self,
        t_ns: u64,
        world_poses: &[Isometry3<f64>],
        contacts: &[SceneContact],
    ) -> Result<(), LogError> {
        let n = self.layout.contacts.len();
        self.check_len(topics::SCENE, "contacts", n, contacts.len())?;
        for (a, c) in self.arrows.iter_mut().zip(contacts) {
            *a = c.arrow();
        }
        self.log_frames(t_ns, world_poses)
    }

    fn log_frames(&mut self, t_ns: u64, world_poses: &[Isometry3<f64>]) -> Result<(), LogError> {
        self.logger.log_transforms(&self.tf, t_ns, world_poses)?;
        self.logger
            .log_scene_with_arrows(&self.scene, t_ns, world_poses, &self.arrows)
    }

    /// Attaches a URDF file (media type `application/xml`) under `name`.
    pub fn attach_urdf(&mut self, name: &str, file: impl AsRef<Path>) -> Result<(), LogError> {
        self.logger.attach_file(name, "application/xml", file)
    }

    /// Attaches the scenario file (media type `application/toml`) under `name`.
    pub fn attach_scenario(&mut self, name: &str, file: impl AsRef<Path>) -> Result<(), LogError> {
        self.logger.attach_file(name, "application/toml", file)
    }

    /// Writes the run summary both as the metadata record `summary` (top-level keys as
    /// key/values) and as the attachment `summary.json`.
    pub fn summary(&mut self, summary: &serde_json::Value) -> Result<(), LogError> {
        self.logger.add_metadata_json("summary", summary)?;
        let text = serde_json::to_vec_pretty(summary).map_err(|source| LogError::Serialize {
            path: self.logger.path().to_path_buf(),
            topic: "summary.json".into(),
            source,
        })?;
        self.logger
            .attach("summary.json", "application/json", &text)
    }

    /// A Foxglove layout for this log, from its channels as registered
    /// ([`crate::foxglove_layout`]).
    pub fn foxglove_layout(&self) -> serde_json::Value {
        crate::foxglove_layout(self.logger.channels())
    }

    /// Messages logged so far (see [`Logger::messages_logged`]).
    pub fn messages_logged(&self) -> u64 {
        self.logger.messages_logged()
    }

    /// Finishes the file (see [`Logger::finish`]).
    pub fn finish(&mut self) -> Result<WriteStats, LogError> {
        self.logger.finish()
    }

    fn check_len(
        &self,
        topic: &str,
        what: &'static str,
        expected: usize,
        got: usize,
    ) -> Result<(), LogError> {
        coop_linalg::check_len(what, got, expected).map_err(|source| LogError::Input {
            path: self.logger.path().to_path_buf(),
            topic: topic.to_string(),
            source,
        })
    }
}

/// The isometry of a planar pose [x, y, θ] (θ about world z), for [`RunLog::frames`].
pub fn planar_isometry(x: f64, y: f64, theta: f64) -> Isometry3<f64> {
    Isometry3::new(
        nalgebra::Vector3::new(x, y, 0.0),
        nalgebra::Vector3::new(0.0, 0.0, theta),
    )
}

/// The spatial pose fields [x, y, z, qx, qy, qz, qw] of an isometry, for
/// [`RunLog::object_pose`] and [`RunLog::reference`].
pub fn spatial_pose_fields(pose: &Isometry3<f64>) -> [f64; 7] {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    [t.x, t.y, t.z, q.i, q.j, q.k, q.w]
}
