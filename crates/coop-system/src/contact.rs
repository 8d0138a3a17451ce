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
//! meant to cancel it (checked against the cone with its own normal part, ≈ 0, it slips, so a
//! remainder is left to the rows' velocity stabilisation; docs/simulation.md); a contact point that slips off the face (farther from its start than half the
//! object's size) opens; an open contact whose tip reached the face moving into it closes, with an
//! inelastic frictionless normal impulse; a slipping contact's point moves to the tip's
//! projection on the face.

use nalgebra::{DMatrix, Isometry3, Matrix3, Matrix4, SMatrix, SVector, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::error::{check_vector, SystemError};
use crate::pose::ObjectSpace;
use crate::system::QpContact;
use crate::wrench_qp::ContactCone;

/// A slipping contact whose relative tangential speed falls below this (m/s) sticks.
pub const STICK_SPEED: f64 = 1e-7;

/// A soft finger spinning on the object slower than this (rad/s, relative to the object about the
/// normal) stops spinning: its torsional friction sticks.
pub const STICK_SPIN: f64 = 1e-6;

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
    /// A soft finger's torsional friction (none for a point contact).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torsion: Option<TorsionStatus>,
}

/// What a soft finger's torsional friction did at the last accepted step: the friction set is the
/// wrench program's, |τ_n| ≤ μ_t f_n beside ‖f_t‖ ≤ μ f_n (`wrench_qp.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TorsionStatus {
    /// Torsional friction coefficient μ_t (m).
    pub mu: f64,
    /// Stick (no spin about the normal) or slip (spinning; |τ_n| = μ_t f_n opposes it).
    pub mode: ContactMode,
    /// Torque τ_n (N m) the arm applies on the object about the normal (signed, along `normal`).
    pub torque: f64,
    /// Relative spin rate of the tip on the object about the normal (rad/s, signed).
    pub spin_rate: f64,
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
    /// A soft finger's torsion row (none for a point contact).
    pub(crate) spin: Option<SpinState>,
}

/// A soft finger's fourth constraint row: the tip's spin about the normal relative to the
/// object's, ψ̇ = nᵀ (ω_tip − ω0). Its friction |τ_n| ≤ μ_t f_n sticks or slips on its own (the
/// wrench program's cone is the product of the two), sharing the normal force with the
/// tangential friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SpinState {
    /// μ_t (m).
    pub(crate) mu: f64,
    /// Mode of the last accepted step (stick or slip).
    pub(crate) mode: ContactMode,
    /// Mode of the current evaluation.
    pub(crate) eval: ContactMode,
    /// Spin direction σ = ±1 of the current evaluation (the torque on the object is μ_t f_n σ).
    pub(crate) dir: f64,
    /// Spin direction of the last accepted step.
    pub(crate) step_dir: f64,
    /// The 4×4 P_i (three force rows, then the torque row).
    pub(crate) p: Matrix4<f64>,
    /// The torque row's right-hand side of the evaluation (as a_i's rows).
    pub(crate) rhs: f64,
    /// Torque τ_n of the evaluation (N m, on the object, along the normal).
    pub(crate) torque: f64,
    /// The spin row's velocity ψ̇ of the evaluation (rad/s).
    pub(crate) rate: f64,
}

impl SpinState {
    fn new(mu: f64) -> SpinState {
        SpinState {
            mu,
            mode: ContactMode::Stick,
            eval: ContactMode::Stick,
            dir: 0.0,
            step_dir: 0.0,
            p: Matrix4::zeros(),
            rhs: 0.0,
            torque: 0.0,
            rate: 0.0,
        }
    }

    /// Its [`TorsionStatus`] with the spin rate `rate`.
    fn status(&self, rate: f64) -> TorsionStatus {
        TorsionStatus {
            mu: self.mu,
            mode: self.mode,
            torque: self.torque,
            spin_rate: rate,
        }
    }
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
                torsion: spec.torsional_mu.map(|m| SpinState::new(m).status(0.0)),
            },
            p: Matrix3::zeros(),
            spin: spec.torsional_mu.map(SpinState::new),
        }
    }

    /// P_i = B (Cᵀ D B)⁻¹ Cᵀ of the current mode from the arm block D (`tt`, t×t; a soft
    /// finger's 4×4 with its torque row). `false` when Cᵀ D B is singular.
    pub(crate) fn projector(&mut self, tt: &DMatrix<f64>, t: usize) -> bool {
        if let Some(sp) = self.spin.as_ref() {
            let (mut b, mut c) = ([Vector4::zeros(); 4], [Vector4::zeros(); 4]);
            let k = self.soft_rows(sp, &mut b, &mut c);
            return match projector_of(tt, 4, &b, &c, k) {
                Some(p) => {
                    self.spin.as_mut().expect("soft finger").p = p;
                    true
                }
                None => false,
            };
        }
        let (mut b, mut c) = ([Vector3::zeros(); 3], [Vector3::zeros(); 3]);
        let k = self.rows(t, &mut b, &mut c);
        match projector_of(tt, t, &b, &c, k) {
            Some(p) => {
                self.p = p;
                true
            }
            None => false,
        }
    }

    /// A soft finger's columns of B and C (the three force rows in world axes, then the torque
    /// row) and their count for the current modes: tangential friction sticking (the three force
    /// rows) or slipping (the normal row, friction μ f_n along ŝ), torsional friction sticking
    /// (the torque row) or slipping (its torque μ_t f_n σ folded into the normal force's columns).
    fn soft_rows(
        &self,
        sp: &SpinState,
        b: &mut [Vector4<f64>; 4],
        c: &mut [Vector4<f64>; 4],
    ) -> usize {
        let n4 = Vector4::new(self.n_w.x, self.n_w.y, self.n_w.z, 0.0);
        let spin_slip = sp.eval == ContactMode::Slip;
        let tau = if spin_slip { sp.mu * sp.dir } else { 0.0 };
        let mut k = match self.eval {
            ContactMode::Open => return 0,
            ContactMode::Stick => {
                for r in 0..3 {
                    c[r] = Vector4::zeros();
                    c[r][r] = 1.0;
                    // f_n = nᵀ f: a slipping spin's torque μ_t σ f_n rides on every force row.
                    b[r] = c[r];
                    b[r][3] = tau * self.n_w[r];
                }
                3
            }
            ContactMode::Slip => {
                let s = self.spec.mu * self.slip_dir;
                c[0] = n4;
                b[0] = n4 + Vector4::new(s.x, s.y, s.z, tau);
                1
            }
        };
        if !spin_slip {
            c[k] = Vector4::new(0.0, 0.0, 0.0, 1.0);
            b[k] = c[k];
            k += 1;
        }
        k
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
    pub(crate) fn check(&mut self, lambda: &Vector3<f64>, impulse: bool) -> bool {
        // A soft finger's status keeps the forces of the last acceleration-level evaluation (an
        // impulse's would make its cone margin meaningless); a point contact's takes every one.
        let record = !(impulse && self.spin.is_some());
        let (force, fn_) = self.check_force(lambda, record);
        let Some(sp) = self.spin.as_mut() else {
            return force;
        };
        if let Some(ts) = self.status.torsion.as_mut().filter(|_| record) {
            ts.torque = sp.torque;
        }
        let limit = (1.0 + CONE_SLACK) * sp.mu * fn_.max(0.0);
        if self.eval != ContactMode::Open
            && sp.eval == ContactMode::Stick
            && sp.torque.abs() > limit
        {
            sp.eval = ContactMode::Slip;
            sp.dir = sp.torque.signum();
            return true;
        }
        force
    }

    /// [`Self::check`] of the force rows (the status' forces set where `record`); also returns
    /// the normal force.
    fn check_force(&mut self, lambda: &Vector3<f64>, record: bool) -> (bool, f64) {
        let fn_ = lambda.dot(&self.n_w);
        let ft = lambda - fn_ * self.n_w;
        if record {
            self.status.normal_force = fn_;
            self.status.tangential_force = ft.norm();
        }
        let changed = match self.eval {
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
        };
        (changed, fn_)
    }
}

impl ContactState {
    /// A soft finger's torsional transitions after an accepted step (nothing for a point
    /// contact), its force-level change of the last evaluation carried over where the contact
    /// was closed (`was_open` false), with the relative spin rate `rate` (rad/s): a contact that
    /// just closed spins (slips) or not by `rate`; a slipping spin whose rate reversed or fell
    /// below [`STICK_SPIN`] sticks. Sets the status' torsion, and its mode to slip while the
    /// torsion slips. `true` when the torsion sticks again (an impulse cancels the spin).
    pub(crate) fn spin_transition(&mut self, was_open: bool, rate: f64) -> bool {
        let open = self.mode == ContactMode::Open;
        let Some(sp) = self.spin.as_mut() else {
            return false;
        };
        let mut stuck = false;
        if was_open && !open {
            sp.mode = if rate.abs() < STICK_SPIN {
                ContactMode::Stick
            } else {
                ContactMode::Slip
            };
            sp.step_dir = rate.signum();
        } else if !was_open {
            if sp.eval != sp.mode {
                sp.mode = sp.eval;
                sp.step_dir = sp.dir;
            }
            if !open && sp.mode == ContactMode::Slip {
                if rate.abs() < STICK_SPIN || rate * sp.step_dir <= 0.0 {
                    sp.mode = ContactMode::Stick;
                    stuck = true;
                } else {
                    sp.step_dir = rate.signum();
                }
            }
        }
        self.status.torsion = Some(sp.status(rate));
        if self.mode == ContactMode::Stick && sp.mode == ContactMode::Slip {
            self.status.mode = ContactMode::Slip;
        }
        stuck
    }
}

/// uᵀ M v over the first `n` coordinates, summed p-major (the order the plant has always used).
#[inline(always)]
fn bilinear(
    n: usize,
    u: impl Fn(usize) -> f64,
    m: impl Fn(usize, usize) -> f64,
    v: impl Fn(usize) -> f64,
) -> f64 {
    let mut s = 0.0;
    for p in 0..n {
        for q in 0..n {
            s += u(p) * m(p, q) * v(q);
        }
    }
    s
}

/// P = B (Cᵀ D B)⁻¹ Cᵀ (T×T, the first t rows and columns used) from the arm block D (`tt`) and
/// the first k columns of B and C; `None` when Cᵀ D B is singular. P = 0 for k = 0.
fn projector_of<const T: usize>(
    tt: &DMatrix<f64>,
    t: usize,
    b: &[SVector<f64, T>; T],
    c: &[SVector<f64, T>; T],
    k: usize,
) -> Option<SMatrix<f64, T, T>> {
    let mut out = SMatrix::<f64, T, T>::zeros();
    if k == 0 {
        return Some(out);
    }
    let mut e = SMatrix::<f64, T, T>::identity();
    for a in 0..k {
        for bb in 0..k {
            e[(a, bb)] = bilinear(t, |p| c[a][p], |p, q| tt[(p, q)], |q| b[bb][q]);
        }
    }
    let ei = e.try_inverse()?;
    for p in 0..t {
        for q in 0..t {
            out[(p, q)] = bilinear(k, |a| b[a][p], |a, bb| ei[(a, bb)], |bb| c[bb][q]);
        }
    }
    Some(out)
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
    /// A soft finger's torsion row (none for a point contact).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torsion: Option<TorsionMemory>,
}

/// What a soft finger's torsion row keeps between steps ([`ContactMemory::torsion`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TorsionMemory {
    /// Mode of the last accepted step (stick or slip).
    pub mode: ContactMode,
    /// Spin direction σ (±1; 0 before a spin) of the last accepted step.
    pub step_dir: f64,
    /// Mode of the last evaluation.
    pub eval: ContactMode,
    /// Spin direction of the last evaluation.
    pub dir: f64,
    /// The 4×4 P_i of the last evaluation.
    pub projector: Matrix4<f64>,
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
            torsion: self.spin.map(|sp| TorsionMemory {
                mode: sp.mode,
                step_dir: sp.step_dir,
                eval: sp.eval,
                dir: sp.dir,
                projector: sp.p,
            }),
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
        if m.torsion.is_some() != self.spin.is_some() || st.torsion.is_some() != self.spin.is_some()
        {
            return Err(SystemError::InvalidOption {
                what: "contact memory",
                message: format!(
                    "a {} contact's memory needs {} torsion",
                    if self.spin.is_some() {
                        "soft-finger"
                    } else {
                        "point"
                    },
                    if self.spin.is_some() { "its" } else { "no" }
                ),
            });
        }
        if let (Some(tm), Some(ts)) = (&m.torsion, &st.torsion) {
            check_vector(
                "contact torsion",
                &[tm.step_dir, tm.dir, ts.torque, ts.spin_rate],
                4,
            )?;
            check_vector("contact torsion projector", tm.projector.as_slice(), 16)?;
        }
        if let (Some(sp), Some(tm)) = (self.spin.as_mut(), &m.torsion) {
            sp.mode = tm.mode;
            sp.step_dir = tm.step_dir;
            sp.eval = tm.eval;
            sp.dir = tm.dir;
            sp.p = tm.projector;
            sp.torque = st.torsion.map_or(0.0, |t| t.torque);
        }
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
