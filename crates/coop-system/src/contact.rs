//! Frictional contact grasps of the constrained plant: a point contact whose normal force is
//! unilateral (the arm pushes, never pulls: the contact can open), whose tangential force stays in
//! the elliptic Coulomb cone ‖f_t‖ ≤ μ f_n, and which sticks or slips (the contact point then
//! moves on the object's face, in its tangent plane).
//!
//! The solver is an acceleration-level active set in the style of the joint stops
//! ([`crate::stops`]), inside the plant's KKT solve. Each contact is in one of three modes, and the
//! force λ_i it applies on the object is λ_i = B_i μ_i, with the constraint rows C_iᵀ on the
//! point-constraint acceleration (`C_iᵀ (J q̈ + J̇ q̇ − G v̇0 − Ġ v0) = −C_iᵀ (α ċ + β c)`):
//!
//! ```text
//! stick: B = C = I        (a bilateral point constraint; checked against the cone)
//! slip:  C = n, B = n + μ ŝ   (the normal row; friction μ f_n along the slip direction ŝ)
//! open:  no rows           (λ_i = 0)
//! ```
//!
//! With D_i = J M⁻¹ Jᵀ the arm's block, λ_i = P_i (a_i − G_i v̇0) where
//! P_i = B (Cᵀ D_i B)⁻¹ Cᵀ (P_i = D_i⁻¹ when sticking), so the object-level solve keeps its form
//! (M0 + Σ G_iᵀ P_i G_i) v̇0 = f0 + Σ G_iᵀ P_i a_i (not symmetric when slipping: LU). Every
//! evaluation starts from the modes of the last accepted step and changes them until they are
//! consistent: a sticking contact whose force leaves the cone slips (ŝ along its tangential
//! force), a contact whose normal force pulls opens. After an accepted step
//! ([`crate::ConstrainedPlant::contact_step`]) the velocity-level transitions follow: a slip whose
//! relative tangential velocity reversed (or fell below [`STICK_SPEED`]) sticks, with an impulse
//! that cancels it; a contact point that slips off the face (farther from its start than half the
//! object's size) opens; an open contact whose tip reached the face moving into it closes, with an
//! inelastic frictionless normal impulse; a slipping contact's point moves to the tip's
//! projection on the face.

use nalgebra::{DMatrix, Isometry3, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{check_vector, SystemError};
use crate::pose::ObjectSpace;
use crate::system::QpContact;
use crate::wrench_qp::ContactCone;

/// A slipping contact whose relative tangential speed falls below this (m/s) sticks.
pub const STICK_SPEED: f64 = 1e-7;

/// A normal force pulling by more than this (N) opens the contact.
const PULL_TOLERANCE: f64 = 1e-9;

/// Relative slack of the cone test: a sticking force leaves the cone when
/// ‖f_t‖ > (1 + CONE_SLACK) μ f_n (round-off at the cone's boundary does not start a slip).
const CONE_SLACK: f64 = 1e-9;

/// A frictional point contact: what a `grasp_kind = "contact"` grasp is in the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactGrasp {
    /// Coulomb friction coefficient μ (> 0).
    pub mu: f64,
    /// Torsional friction coefficient μ_t (m) of a soft finger, or none (a point contact).
    pub torsional_mu: Option<f64>,
    /// Unit contact normal in the object frame, pointing into the object (planar: z = 0).
    pub normal: Vector3<f64>,
}

impl ContactGrasp {
    /// A contact with friction `mu`, optional torsional friction and the normal `normal` (object
    /// frame, normalised here). Errors: μ not finite and > 0, μ_t not finite and ≥ 0, a normal
    /// that is not finite or (nearly) zero, or (planar) has a z component.
    pub fn new(
        kind: ObjectSpace,
        mu: f64,
        torsional_mu: Option<f64>,
        normal: Vector3<f64>,
    ) -> Result<ContactGrasp, SystemError> {
        let bad = |message: String| SystemError::InvalidOption {
            what: "contact grasp",
            message,
        };
        if !(mu.is_finite() && mu > 0.0) {
            return Err(bad(format!("friction = {mu} must be finite and > 0")));
        }
        if let Some(mt) = torsional_mu {
            if !(mt.is_finite() && mt >= 0.0) {
                return Err(bad(format!(
                    "torsional_friction = {mt} must be finite and ≥ 0"
                )));
            }
            if kind == ObjectSpace::Planar && mt > 0.0 {
                return Err(bad(
                    "torsional_friction needs a spatial object (a planar contact has no torsion)"
                        .into(),
                ));
            }
        }
        let norm = normal.norm();
        if !(norm.is_finite() && norm > 1e-9) {
            return Err(bad(format!(
                "normal [{}, {}, {}] must be finite and non-zero",
                normal.x, normal.y, normal.z
            )));
        }
        if kind == ObjectSpace::Planar && normal.z != 0.0 {
            return Err(bad("a planar normal has no z component".into()));
        }
        Ok(ContactGrasp {
            mu,
            torsional_mu: torsional_mu.filter(|&m| m > 0.0),
            normal: normal / norm,
        })
    }

    /// The default normal of a contact at the grasp frame `object_t_grasp` (object frame):
    /// spatial, the grasp frame's z axis; planar, the direction from the grasp point to the
    /// object's origin. Errors for a planar grasp at the origin (no direction).
    pub fn default_normal(
        kind: ObjectSpace,
        object_t_grasp: &Isometry3<f64>,
    ) -> Result<Vector3<f64>, SystemError> {
        match kind {
            ObjectSpace::Spatial => Ok(object_t_grasp.rotation * Vector3::z()),
            ObjectSpace::Planar => {
                let mut p = -object_t_grasp.translation.vector;
                p.z = 0.0;
                if p.norm() < 1e-9 {
                    return Err(SystemError::InvalidOption {
                        what: "contact grasp",
                        message: "a planar contact at the object's origin needs an explicit normal"
                            .into(),
                    });
                }
                Ok(p.normalize())
            }
        }
    }

    /// The contact as the wrench QP takes it ([`QpContact`]): the normal in the grasp frame's
    /// axes, the friction cone with f_min = 0 and no f_max.
    pub fn qp_contact(&self, object_t_grasp: &Isometry3<f64>) -> QpContact {
        QpContact {
            normal: object_t_grasp.rotation.inverse() * self.normal,
            cone: ContactCone {
                mu: self.mu,
                torsional_mu: self.torsional_mu,
                f_min: 0.0,
                f_max: f64::INFINITY,
            },
        }
    }
}

/// The mode of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ContactMode {
    /// The contact point does not move on the object (a bilateral point constraint).
    Stick,
    /// The contact point moves on the object's face; friction μ f_n opposes the motion.
    Slip,
    /// No contact: no force.
    Open,
}

impl ContactMode {
    /// "stick", "slip" or "open".
    pub fn name(self) -> &'static str {
        match self {
            ContactMode::Stick => "stick",
            ContactMode::Slip => "slip",
            ContactMode::Open => "open",
        }
    }
}

/// What a contact did at the last accepted step ([`crate::ConstrainedPlant::contact_status`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactStatus {
    /// Its mode.
    pub mode: ContactMode,
    /// Normal force f_n (N, ≥ 0 when closed) of the last evaluation.
    pub normal_force: f64,
    /// ‖f_t‖ (N) of the last evaluation.
    pub tangential_force: f64,
    /// Relative tangential speed of the tip on the face (m/s).
    pub slip_speed: f64,
    /// Distance the contact point has moved on the object since the start (m).
    pub slip_distance: f64,
    /// Normal (world axes, into the object).
    pub normal: Vector3<f64>,
}

/// One contact's state in the plant.
#[derive(Debug, Clone)]
pub(crate) struct ContactState {
    pub(crate) spec: ContactGrasp,
    /// Mode of the last accepted step (every evaluation starts from it).
    pub(crate) mode: ContactMode,
    /// Mode of the current evaluation.
    pub(crate) eval: ContactMode,
    /// Slip direction ŝ (world, unit, tangent) of the current evaluation.
    pub(crate) slip_dir: Vector3<f64>,
    /// Slip direction of the last accepted step.
    pub(crate) step_dir: Vector3<f64>,
    /// World normal of the current evaluation.
    pub(crate) n_w: Vector3<f64>,
    /// n · s of the face plane (object frame) the contact point moves in.
    pub(crate) face: f64,
    /// The contact point at the start (object frame).
    pub(crate) start: Vector3<f64>,
    /// How far from `start` the face reaches (m): half the object's size (its bounding box
    /// diagonal), or unbounded for an object without a size. A contact point that slips beyond it
    /// leaves the face (the contact opens), and an open contact closes only within it.
    pub(crate) reach: f64,
    pub(crate) status: ContactStatus,
    /// P_i = B (Cᵀ D_i B)⁻¹ Cᵀ of the current mode (t×t used).
    pub(crate) p: Matrix3<f64>,
}

impl ContactState {
    pub(crate) fn new(spec: ContactGrasp, point: Vector3<f64>, reach: f64) -> ContactState {
        ContactState {
            spec,
            mode: ContactMode::Stick,
            eval: ContactMode::Stick,
            slip_dir: Vector3::zeros(),
            step_dir: Vector3::zeros(),
            n_w: spec.normal,
            face: spec.normal.dot(&point),
            start: point,
            reach,
            status: ContactStatus {
                mode: ContactMode::Stick,
                normal_force: 0.0,
                tangential_force: 0.0,
                slip_speed: 0.0,
                slip_distance: 0.0,
                normal: spec.normal,
            },
            p: Matrix3::zeros(),
        }
    }

    /// P_i = B (Cᵀ D B)⁻¹ Cᵀ of the current mode from the arm block D (`tt`, t×t). `false` when
    /// Cᵀ D B is singular.
    pub(crate) fn projector(&mut self, tt: &DMatrix<f64>, t: usize) -> bool {
        let (mut b, mut c) = ([Vector3::zeros(); 3], [Vector3::zeros(); 3]);
        let k = self.rows(t, &mut b, &mut c);
        self.p = Matrix3::zeros();
        if k == 0 {
            return true;
        }
        let mut e = Matrix3::identity();
        for a in 0..k {
            for bb in 0..k {
                let mut v = 0.0;
                for p in 0..t {
                    for q in 0..t {
                        v += c[a][p] * tt[(p, q)] * b[bb][q];
                    }
                }
                e[(a, bb)] = v;
            }
        }
        let Some(ei) = e.try_inverse() else {
            return false;
        };
        for p in 0..t {
            for q in 0..t {
                let mut v = 0.0;
                for a in 0..k {
                    for bb in 0..k {
                        v += b[a][p] * ei[(a, bb)] * c[bb][q];
                    }
                }
                self.p[(p, q)] = v;
            }
        }
        true
    }

    /// The columns of B and C (world axes, t rows used) and their count k for the current mode.
    pub(crate) fn rows(
        &self,
        t: usize,
        b: &mut [Vector3<f64>; 3],
        c: &mut [Vector3<f64>; 3],
    ) -> usize {
        match self.eval {
            ContactMode::Stick => {
                for k in 0..t {
                    b[k] = Vector3::zeros();
                    b[k][k] = 1.0;
                    c[k] = b[k];
                }
                t
            }
            ContactMode::Slip => {
                c[0] = self.n_w;
                b[0] = self.n_w + self.spec.mu * self.slip_dir;
                1
            }
            ContactMode::Open => 0,
        }
    }

    /// Checks the force `lambda` (world, on the object) of the current mode: a pulling normal
    /// force opens the contact, a sticking force outside the cone slips along its tangential
    /// part. `true` when the mode changed (the caller solves again).
    pub(crate) fn check(&mut self, lambda: &Vector3<f64>) -> bool {
        let fn_ = lambda.dot(&self.n_w);
        let ft = lambda - fn_ * self.n_w;
        self.status.normal_force = fn_;
        self.status.tangential_force = ft.norm();
        match self.eval {
            ContactMode::Open => false,
            _ if fn_ < -PULL_TOLERANCE => {
                self.eval = ContactMode::Open;
                true
            }
            ContactMode::Stick if ft.norm() > (1.0 + CONE_SLACK) * self.spec.mu * fn_.max(0.0) => {
                self.eval = ContactMode::Slip;
                self.slip_dir = ft / ft.norm();
                true
            }
            _ => false,
        }
    }
}

/// What a contact keeps from one step to the next beyond the grasp frame its point moved to
/// ([`crate::ConstrainedPlant::contact_memory`]): its mode and slip direction (every evaluation
/// starts from them), those of its last evaluation, its world normal and P_i of that
/// evaluation, and its status (the slip distance accumulated since the start among it). The
/// contact's specification, face plane, start point and reach are the model's, not in it. A
/// snapshot of a running plant saves it; [`crate::ConstrainedPlant::set_contact_memory`]
/// restores it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactMemory {
    /// Mode of the last accepted step.
    pub mode: ContactMode,
    /// Slip direction ŝ of the last accepted step (world, unit, tangent; zero before a slip).
    pub step_dir: Vector3<f64>,
    /// Mode of the last evaluation.
    pub eval: ContactMode,
    /// Slip direction of the last evaluation.
    pub slip_dir: Vector3<f64>,
    /// World normal of the last evaluation.
    pub normal_world: Vector3<f64>,
    /// P_i of the last evaluation.
    pub projector: Matrix3<f64>,
    /// The status after the last accepted step.
    pub status: ContactStatus,
}

impl ContactState {
    /// Its [`ContactMemory`].
    pub(crate) fn memory(&self) -> ContactMemory {
        ContactMemory {
            mode: self.mode,
            step_dir: self.step_dir,
            eval: self.eval,
            slip_dir: self.slip_dir,
            normal_world: self.n_w,
            projector: self.p,
            status: self.status,
        }
    }

    /// Restores a [`ContactMemory`]. Errors for a number that is not finite (nothing changed).
    pub(crate) fn set_memory(&mut self, m: &ContactMemory) -> Result<(), SystemError> {
        check_vector("contact slip direction", m.step_dir.as_slice(), 3)?;
        check_vector("contact slip direction", m.slip_dir.as_slice(), 3)?;
        check_vector("contact normal", m.normal_world.as_slice(), 3)?;
        check_vector("contact projector", m.projector.as_slice(), 9)?;
        let st = &m.status;
        check_vector(
            "contact status",
            &[
                st.normal_force,
                st.tangential_force,
                st.slip_speed,
                st.slip_distance,
            ],
            4,
        )?;
        check_vector("contact status normal", st.normal.as_slice(), 3)?;
        self.mode = m.mode;
        self.step_dir = m.step_dir;
        self.eval = m.eval;
        self.slip_dir = m.slip_dir;
        self.n_w = m.normal_world;
        self.p = m.projector;
        self.status = m.status;
        Ok(())
    }
}
