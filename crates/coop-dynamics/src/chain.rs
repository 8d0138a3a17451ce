//! The kinematic chain (the immutable model).
//!
//! Internally every moving body carries its own frame whose z axis is the joint axis (the URDF
//! joint frame rotated by a constant rotation `Q` with `Q e_z = axis`), so that every joint is a
//! rotation about, or a translation along, the local z axis. Outputs that name the URDF joint
//! frames ([`Workspace::body_poses`](crate::Workspace::body_poses)) undo this rotation.

use nalgebra::{Isometry3, Matrix3, Vector3};

use crate::spatial::SpatialInertia;
use crate::DynamicsError;

/// Joint type of a moving joint on the chain (fixed joints are merged into their parent body).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// Rotation about a unit axis (URDF `revolute` or `continuous`).
    Revolute,
    /// Translation along a unit axis (URDF `prismatic`).
    Prismatic,
}

/// Limits from the URDF `<limit>` element (None where the URDF gives none or `continuous`).
///
/// A position range with `lower == upper == 0` (urdf-rs's value when `<limit>` is absent) and
/// infinite values (URDF 1.2 "no limit") are read as "none given"; so are a zero or infinite
/// effort or velocity.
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

/// A body's inertia factored for fast rotation: I_com = λ 1 + w₁w₁ᵀ + w₂w₂ᵀ (λ the smallest
/// principal moment, w_k = √(λ_k − λ) u_k), so that the inertia about another origin in other
/// axes, R I_com Rᵀ + m(|c|² 1 − c cᵀ), costs three rotations and three outer products.
#[derive(Debug, Clone, Copy)]
pub(crate) struct InertiaFactors {
    pub(crate) mass: f64,
    pub(crate) sqrt_mass: f64,
    /// Centre of mass in the body frame.
    pub(crate) com: Vector3<f64>,
    pub(crate) lambda: f64,
    pub(crate) w1: Vector3<f64>,
    pub(crate) w2: Vector3<f64>,
}

impl InertiaFactors {
    pub(crate) fn new(ine: &SpatialInertia) -> Self {
        let m = ine.mass;
        let c = ine.com();
        let i_com =
            ine.rotational - (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        let i_com = (i_com + i_com.transpose()) * 0.5;
        let eig = nalgebra::SymmetricEigen::new(i_com);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let lambda = eig.eigenvalues[order[0]];
        let w = |k: usize| {
            let u: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
            u * (eig.eigenvalues[k] - lambda).max(0.0).sqrt()
        };
        InertiaFactors {
            mass: m,
            sqrt_mass: m.sqrt(),
            com: c,
            lambda,
            w1: w(order[1]),
            w2: w(order[2]),
        }
    }
}

/// One moving body of the chain (internal data, see the module doc for its frame).
#[derive(Debug, Clone)]
pub(crate) struct Body {
    /// Fixed rotation from the parent body's internal frame to this body's internal frame at q = 0.
    pub(crate) rot: Matrix3<f64>,
    /// Position of this body's origin in the parent body's internal frame at q = 0.
    pub(crate) pos: Vector3<f64>,
    /// Revolute about local z, or prismatic along local z.
    pub(crate) kind: JointKind,
    /// Inertia about this body's origin in its internal frame (lumped links included).
    pub(crate) inertia: SpatialInertia,
    /// The same inertia, factored (kept in step with `inertia`).
    pub(crate) factors: InertiaFactors,
    /// `Qᵀ` = `B_R_J`: orientation of the URDF joint (child link) frame J in the internal frame B,
    /// so that `world_R_J = world_R_B Qᵀ`; `None` when the URDF axis is already +z.
    pub(crate) to_urdf_frame: Option<Matrix3<f64>>,
}

impl Body {
    /// Rotation and translation of this body's internal frame in its parent's internal frame.
    #[inline(always)]
    pub(crate) fn local_transform(&self, q: f64) -> (Matrix3<f64>, Vector3<f64>) {
        match self.kind {
            JointKind::Revolute => {
                let (s, c) = crate::spatial::sin_cos(q);
                let e = &self.rot;
                let c0 = e.column(0);
                let c1 = e.column(1);
                let r = Matrix3::new(
                    c * c0[0] + s * c1[0],
                    c * c1[0] - s * c0[0],
                    e[(0, 2)],
                    c * c0[1] + s * c1[1],
                    c * c1[1] - s * c0[1],
                    e[(1, 2)],
                    c * c0[2] + s * c1[2],
                    c * c1[2] - s * c0[2],
                    e[(2, 2)],
                );
                (r, self.pos)
            }
            JointKind::Prismatic => {
                let e = &self.rot;
                let p = self.pos + Vector3::new(e[(0, 2)], e[(1, 2)], e[(2, 2)]) * q;
                (*e, p)
            }
        }
    }
}

/// A serial kinematic chain from a base link to a tip link.
///
/// Built from a URDF by [`Chain::from_urdf_file`] or [`Chain::from_urdf_str`]. Fixed joints are
/// merged into their parent body; links that hang off the chain are lumped rigidly into the chain
/// body they hang from, with their joints at zero (what Pinocchio's `buildReducedModel` does with
/// every off-chain joint locked at neutral).
#[derive(Debug, Clone)]
pub struct Chain {
    pub(crate) base: String,
    pub(crate) tip: String,
    pub(crate) joint_names: Vec<String>,
    pub(crate) link_names: Vec<String>,
    pub(crate) kinds: Vec<JointKind>,
    pub(crate) limits: Vec<JointLimits>,
    pub(crate) bodies: Vec<Body>,
    /// Rotation of the tip link frame in the internal frame of the last moving body (or in the
    /// base frame, with no joints).
    pub(crate) tip_rot: Matrix3<f64>,
    /// Position of the tip link frame's origin in that same frame.
    pub(crate) tip_pos: Vector3<f64>,
    pub(crate) base_pose: Isometry3<f64>,
    /// `base_pose`'s rotation as a matrix.
    pub(crate) base_rot: Matrix3<f64>,
    /// `base_rot` is exactly the identity (world-aligned base): the algorithms skip the rotation.
    pub(crate) base_rot_is_identity: bool,
    pub(crate) gravity: Vector3<f64>,
    /// Gravity in the base frame (kept in step with `base_pose` and `gravity`).
    pub(crate) gravity_base: Vector3<f64>,
}

impl Chain {
    /// Number of moving joints (= degrees of freedom).
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }

    /// Names of the moving joints, base → tip.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Names of the child links of the moving joints, base → tip (the frames of
    /// [`Workspace::body_poses`](crate::Workspace::body_poses)).
    pub fn body_link_names(&self) -> &[String] {
        &self.link_names
    }

    /// Kinds of the moving joints, base → tip.
    pub fn joint_kinds(&self) -> &[JointKind] {
        &self.kinds
    }

    /// Limits of the moving joints, base → tip.
    pub fn joint_limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// Name of the base link.
    pub fn base_link(&self) -> &str {
        &self.base
    }

    /// Name of the tip link.
    pub fn tip_link(&self) -> &str {
        &self.tip
    }

    /// Pose of the base link in the world frame (`world_T_base`).
    pub fn base_pose(&self) -> &Isometry3<f64> {
        &self.base_pose
    }

    /// Places the chain's base link at `world_T_base`.
    pub fn set_base_pose(&mut self, world_t_base: Isometry3<f64>) {
        self.base_pose = world_t_base;
        self.base_rot = world_t_base.rotation.to_rotation_matrix().into_inner();
        self.base_rot_is_identity = self.base_rot == Matrix3::identity();
        self.update_gravity_base();
    }

    /// Gravity vector in the world frame (default `[0, 0, -9.81]`).
    pub fn gravity(&self) -> &Vector3<f64> {
        &self.gravity
    }

    /// Sets the gravity vector (world frame).
    pub fn set_gravity(&mut self, gravity_world: Vector3<f64>) {
        self.gravity = gravity_world;
        self.update_gravity_base();
    }

    fn update_gravity_base(&mut self) {
        self.gravity_base = self
            .base_pose
            .rotation
            .inverse_transform_vector(&self.gravity);
    }

    /// Total mass of all moving bodies (lumped links included).
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }

    /// Spatial inertia of moving body `index` (base → tip; lumped links included) about the origin
    /// of its URDF joint frame (the child link frame), in that frame's axes. `None` if out of range.
    pub fn body_inertia(&self, index: usize) -> Option<SpatialInertia> {
        let b = self.bodies.get(index)?;
        let mut out = b.inertia;
        if let Some(qt) = &b.to_urdf_frame {
            // `qt` = Qᵀ = B_R_J, so components map as v_J = Q v_B and I_J = Q I_B Qᵀ.
            out.first_moment = qt.tr_mul(&out.first_moment);
            out.rotational = qt.tr_mul(&out.rotational) * qt;
        }
        Some(out)
    }

    /// Unit axis of moving joint `index` (base → tip) in its URDF joint frame (the child link
    /// frame): the URDF `<axis>`, normalised. `None` if out of range.
    pub fn joint_axis(&self, index: usize) -> Option<Vector3<f64>> {
        let b = self.bodies.get(index)?;
        Some(match &b.to_urdf_frame {
            // `qt` = B_R_J and the axis is B's z: in J it is J_R_B e_z = qtᵀ e_z.
            Some(qt) => qt.tr_mul(&Vector3::z()),
            None => Vector3::z(),
        })
    }

    /// Pose of the tip link frame relative to the last moving joint's frame (the child link frame
    /// of the last moving joint), or relative to the base link when the chain has no joints.
    pub fn tip_offset(&self) -> Isometry3<f64> {
        // tip_rot/tip_pos are in the internal frame B; J_T_tip = (Q, 0) * B_T_tip with Q = qtᵀ.
        let (r, t) = match self.bodies.last().and_then(|b| b.to_urdf_frame) {
            Some(qt) => (qt.tr_mul(&self.tip_rot), qt.tr_mul(&self.tip_pos)),
            None => (self.tip_rot, self.tip_pos),
        };
        crate::spatial::isometry(&r, &t)
    }

    /// Scales the mass, first moment and rotational inertia of every moving body by `factor`, for
    /// plant/model mismatch studies. A factor that is not positive and finite is refused
    /// ([`DynamicsError::InvalidScale`]) and leaves the chain unchanged.
    pub fn scale_body_inertias(&mut self, factor: f64) -> Result<(), DynamicsError> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(DynamicsError::InvalidScale(factor));
        }
        for b in &mut self.bodies {
            b.inertia.mass *= factor;
            b.inertia.first_moment *= factor;
            b.inertia.rotational *= factor;
            b.factors = InertiaFactors::new(&b.inertia);
        }
        Ok(())
    }
}
