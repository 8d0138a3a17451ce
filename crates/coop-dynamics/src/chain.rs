//! The kinematic chain (the immutable model).
//!
//! CONTRACT (public API used by coop-system, coop-sim and coop-cli; keep these signatures):

use nalgebra::{Isometry3, Vector3};
use std::path::Path;

use crate::UrdfError;

/// Joint type of a moving joint on the chain (fixed joints are merged into their parent body).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// Rotation about a unit axis (URDF `revolute` or `continuous`).
    Revolute,
    /// Translation along a unit axis (URDF `prismatic`).
    Prismatic,
}

/// Limits from the URDF `<limit>` element (None where the URDF gives none or `continuous`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointLimits {
    /// Lower position limit.
    pub lower: Option<f64>,
    /// Upper position limit.
    pub upper: Option<f64>,
    /// Effort (torque/force) limit.
    pub effort: Option<f64>,
    /// Velocity limit.
    pub velocity: Option<f64>,
}

/// A serial kinematic chain from a base link to a tip link.
#[derive(Debug, Clone)]
pub struct Chain {
    // private fields: filled in by the dynamics implementation
}

impl Chain {
    /// Loads the chain `base` → `tip` from a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>, base: &str, tip: &str) -> Result<Chain, UrdfError> {
        let _ = (path.as_ref(), base, tip);
        todo!()
    }
    /// Loads the chain `base` → `tip` from a URDF document held in a string.
    pub fn from_urdf_str(xml: &str, base: &str, tip: &str) -> Result<Chain, UrdfError> {
        let _ = (xml, base, tip);
        todo!()
    }
    /// Number of moving joints (= degrees of freedom).
    pub fn dof(&self) -> usize {
        todo!()
    }
    /// Names of the moving joints, base → tip.
    pub fn joint_names(&self) -> &[String] {
        todo!()
    }
    /// Kinds of the moving joints, base → tip.
    pub fn joint_kinds(&self) -> &[JointKind] {
        todo!()
    }
    /// Limits of the moving joints, base → tip.
    pub fn joint_limits(&self) -> &[JointLimits] {
        todo!()
    }
    /// Name of the base link.
    pub fn base_link(&self) -> &str {
        todo!()
    }
    /// Name of the tip link.
    pub fn tip_link(&self) -> &str {
        todo!()
    }
    /// Pose of the base link in the world frame (`world_T_base`).
    pub fn base_pose(&self) -> &Isometry3<f64> {
        todo!()
    }
    /// Places the chain's base link at `world_T_base`.
    pub fn set_base_pose(&mut self, world_t_base: Isometry3<f64>) {
        let _ = world_t_base;
        todo!()
    }
    /// Gravity vector in the world frame (default `[0, 0, -9.81]`).
    pub fn gravity(&self) -> &Vector3<f64> {
        todo!()
    }
    /// Sets the gravity vector (world frame).
    pub fn set_gravity(&mut self, gravity_world: Vector3<f64>) {
        let _ = gravity_world;
        todo!()
    }
    /// Total mass of all moving bodies (lumped links included).
    pub fn total_mass(&self) -> f64 {
        todo!()
    }
    /// Scales the mass and rotational inertia of every moving body by `factor` (> 0), for
    /// plant/model mismatch studies.
    pub fn scale_body_inertias(&mut self, factor: f64) {
        let _ = factor;
        todo!()
    }
}
