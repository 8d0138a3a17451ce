//! The constrained multibody model of arms + object: the simulation plant.
//!
//! Generalised coordinates: every arm's joints and the object's pose; grasps are holonomic
//! constraints c_i(q_i, x0) = tip − grasp = 0 (point: position; rigid: full pose). Each evaluation
//! solves
//!
//! ```text
//! M_r,i q̈_i + h_i(q_i, q̇_i)        = τ_i − J_iᵀ λ_i          (each arm; h = C q̇ + g)
//! M0 v̇0 + C0 v0 + g0               = Σ G_iᵀ λ_i − F_d         (object, eq. 12)
//! J_i q̈_i + J̇_i q̇_i − G_i v̇0 − Ġ_i v0 = −α ċ_i − β c_i       (grasp constraints, Baumgarte)
//! ```
//!
//! for (q̈, v̇0, λ), λ_i being the force (rigid: wrench) arm i applies on the object at its grasp, in
//! world axes. The arms couple only through the object, so the KKT system is eliminated onto the
//! object in O(m) work ([`PlantSolver::Structured`], the default): each arm's t_i×t_i block
//! D_i = J_i M_i⁻¹ J_iᵀ, one d×d system for v̇0, then λ_i and q̈_i arm by arm. The stacked n̄×n̄ Schur
//! complement `(A M_big⁻¹ Aᵀ) λ = …` ([`PlantSolver::Dense`], O(m³)) is the test oracle and the
//! fallback for a singular arm block. The plant owns its chains and object, so it can carry
//! parameters that differ from the controller's model.

use std::sync::Arc;

use coop_dynamics::{jacobian, plant_terms, Chain, Workspace};
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, SMatrix, Vector3};

use crate::assembly::{Assembly, IkOptions};
use crate::contact::{
    ContactGrasp, ContactMemory, ContactMode, ContactState, ContactStatus, STICK_SPEED,
};
use crate::error::{check_vector, SystemError};
use crate::grasp::{grasp_error, GraspSpec};
use crate::object::{Object, ObjectTerms};
use crate::pose::ObjectPose;
use crate::projection::DriftProjection;
use crate::stops::{ArmStops, StopMode};
use coop_linalg::dense as linalg;
use coop_linalg::fixed;

/// Options of the constrained plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOptions {
    /// Gravity (world), applied to the object and set on every chain. Default `[0, 0, −9.81]`.
    pub gravity: Vector3<f64>,
    /// Baumgarte velocity gain α (1/s) on ċ. Default 20.
    pub baumgarte_velocity_gain: f64,
    /// Baumgarte position gain β (1/s²) on c. Default 100 (critically damped with α = 20).
    pub baumgarte_position_gain: f64,
}

impl Default for PlantOptions {
    fn default() -> PlantOptions {
        PlantOptions {
            gravity: Vector3::new(0.0, 0.0, -9.81),
            baumgarte_velocity_gain: 20.0,
            baumgarte_position_gain: 100.0,
        }
    }
}

/// Output of [`ConstrainedPlant::constrained_accelerations`].
#[derive(Debug, Clone)]
pub struct ConstrainedSolution {
    /// Joint accelerations q̈, flat (Σ n_i, arm by arm).
    pub qdd: DVector<f64>,
    /// Object acceleration v̇0 (d).
    pub vd0: DVector<f64>,
    /// Grasp forces λ (n̄): what each arm applies on the object at its grasp, world axes.
    pub grasp_forces: DVector<f64>,
    /// Constraint violation c = tip − grasp (n̄; position, and rotation for rigid grasps). A
    /// frictional contact's rows: 0 while it is open, the normal part while it slips.
    pub position_violation: DVector<f64>,
    /// Constraint velocity violation ċ = J q̇ − G v0 (n̄; a contact's rows as in
    /// `position_violation`).
    pub velocity_violation: DVector<f64>,
}

/// One evaluation's inputs: the state (flat `q`, `qd`; the object's pose `x0` and velocity `v0`),
/// the joint torques `tau` (flat) and the environment force `f_d` on the object.
#[derive(Clone, Copy)]
struct Inputs<'a> {
    q: &'a [f64],
    qd: &'a [f64],
    x0: &'a ObjectPose,
    v0: &'a [f64],
    tau: &'a [f64],
    f_d: &'a [f64],
}

/// A state whose velocities an impact changes in place: flat `q` and `qd`, the object's pose `x0`
/// and velocity `v0`.
struct Jumping<'a> {
    q: &'a [f64],
    qd: &'a mut [f64],
    x0: &'a ObjectPose,
    v0: &'a mut [f64],
}

/// Arm i's blocks of a plant evaluation (sizes: n = n_i joints, t = t_i constraint rows, d object
/// dimension), allocated by the constructor.
#[derive(Debug, Clone)]
struct PlantArm {
    /// J_i, the arm's task rows of the tip Jacobian (t×n).
    j: DMatrix<f64>,
    /// Cholesky factor of M_i (n×n; runtime-sized path), or the stopped joints' elimination
    /// scratch ([`ArmStops::eliminate`]).
    l: DMatrix<f64>,
    /// Y_i = M_i⁻¹ J_iᵀ (n×t).
    y: DMatrix<f64>,
    /// D_i = J_i M_i⁻¹ J_iᵀ (t×t), the arm's block of the Schur complement (its inverse is the
    /// arm's task-space inertia).
    tt: DMatrix<f64>,
    /// q̈_free = M_i⁻¹ (τ_i − h_i) (n), the arm's acceleration without grasp forces.
    qdd_free: DVector<f64>,
    /// J̇_i q̇_i, the arm's task rows (t).
    jdq: DVector<f64>,
    /// D_i⁻¹ G_i (t×d) of the structured solve (a contact: P_i G_i).
    w: DMatrix<f64>,
    /// D_i⁻¹ a_i (t) of the structured solve (a contact: P_i a_i).
    wv: DVector<f64>,
    /// Cholesky factor of D_i (t×t; runtime-sized path, so that `tt` stays for the stacked
    /// fallback).
    ld: DMatrix<f64>,
    /// Grasp constraint violation c_i = tip − grasp (t).
    err: Vec<f64>,
    /// World pose of the arm's grasp frame at the current evaluation.
    target: Isometry3<f64>,
    /// Joint stops of this evaluation (see [`crate::stops`]).
    stops: ArmStops,
}

/// What a [`ConstrainedPlant`] evaluation writes (Pinocchio's `Data` beside its `Model`), allocated
/// once by the constructor (sizes: Σ n_i joints, n̄ = Σ t_i constraint rows, d object dimension).
/// The equations are the module documentation's (the KKT system of arms + object, eq. 12 for the
/// object); docs/system.md, "Constrained multibody plant", has the elimination.
#[derive(Debug, Clone)]
struct PlantData {
    /// One coop-dynamics workspace per arm: J, J̇ q̇, M, h = C q̇ + g of the evaluation.
    ws: Vec<Workspace>,
    /// Per-arm blocks (J_i, M_i⁻¹ Jᵢᵀ, D_i, …), see [`PlantArm`].
    arms: Vec<PlantArm>,
    /// The object's M0, C0 v0, g0 at the evaluation (eq. 12).
    object: ObjectTerms,
    /// The solution: q̈, v̇0, λ and the constraint violations.
    sol: ConstrainedSolution,
    /// G_grasp (n̄×d): ẋ = G v0 at the grasps.
    grasp_jacobian: DMatrix<f64>,
    /// Ġ_grasp (n̄×d).
    grasp_jacobian_dot: DMatrix<f64>,
    /// LU factors of M0 (d×d; the stacked solve).
    m0_lu: DMatrix<f64>,
    /// Row pivots of `m0_lu` (d).
    m0_piv: Vec<usize>,
    /// M0⁻¹ Gᵀ (d×n̄; the stacked solve).
    m0inv_gt: DMatrix<f64>,
    /// M0⁻¹ f0 (d), the object's acceleration without grasp forces (the stacked solve).
    vd0_free: DVector<f64>,
    /// f0 = −C0 v0 − g0 − F_d (d), the object's right-hand side of eq. 12.
    object_force: DVector<f64>,
    /// The structured solve's d×d matrix M0 + Σ G_iᵀ D_i⁻¹ G_i (the plant's Ω; runtime-sized
    /// path), then its LU factors.
    schur: DMatrix<f64>,
    /// Row pivots of `schur` (d).
    schur_piv: Vec<usize>,
    /// The structured solve's right-hand side f0 + Σ G_iᵀ D_i⁻¹ a_i (d; runtime-sized path).
    schur_rhs: DVector<f64>,
    /// The stacked Schur complement S = blkdiag(D_i) + G M0⁻¹ Gᵀ (n̄×n̄), then its LU factors.
    stacked: DMatrix<f64>,
    /// Row pivots of `stacked` (n̄).
    stacked_piv: Vec<usize>,
    /// The constraints' right-hand side a (n̄): a_i = J q̈_free + J̇ q̇ − Ġ_i v0 + α ċ + β c (an
    /// impact: J Δq̇_free + ċ).
    constraint_rhs: DVector<f64>,
    /// Object velocity v0 of the evaluation (d).
    v0: DVector<f64>,
    /// G v0 (n̄), the grasps' velocities the object imposes.
    g_v0: DVector<f64>,
    /// Ġ v0 (n̄).
    gdot_v0: DVector<f64>,
    /// Zero joint torques (Σ n_i; the impact solve's input).
    zero_tau: Vec<f64>,
    /// Per arm, `object_T_grasp` of its grasp frame: the object's named frame at the start
    /// ([`crate::ArmSlot::named_frame`]); a contact's slip or re-forming, the grasp-slip fault
    /// ([`ConstrainedPlant::shift_grasp`]) and a re-grasp ([`ConstrainedPlant::set_grasp_frame`])
    /// move it. G_grasp, Ġ_grasp, the constraints, the projection and the inverse kinematics use
    /// these.
    grasp_frames: Vec<Isometry3<f64>>,
}

/// Arms + object as one constrained multibody system (see the module documentation). The model
/// (assembly with its shared chains, options, solver and stop settings) and the data (what an
/// evaluation writes: `PlantData`) are separate fields; the contacts and the drift projection
/// keep their own state.
#[derive(Debug, Clone)]
pub struct ConstrainedPlant {
    asm: Arc<Assembly>,
    options: PlantOptions,
    data: PlantData,
    solver: PlantSolver,
    projection: DriftProjection,
    /// The URDF position limits act as hard stops ([`ConstrainedPlant::set_joint_stops`]).
    joint_stops: bool,
    /// The URDF velocity limits act as speed governors ([`ConstrainedPlant::set_velocity_limits`]).
    velocity_limits: bool,
    /// Per arm, its frictional contact (see [`crate::contact`]), or none (bilateral); empty when
    /// no grasp is a contact (the bilateral plant as it was).
    contacts: Vec<Option<ContactState>>,
    /// Per arm, whether [`Self::project`] moves it onto its grasp (a contact only while it sticks,
    /// a bilateral grasp while it holds).
    project_mask: Vec<bool>,
    /// Per arm, whether it has let go of the object ([`Self::set_holding`]): its constraint rows
    /// are out of the solve (λ_i = 0). Empty until an arm is released (the plant as it was).
    released: Vec<bool>,
}

/// How [`ConstrainedPlant::constrained_accelerations`] solves for the grasp forces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlantSolver {
    /// Block elimination onto the object, O(m): per-arm t×t blocks and one d×d system. An arm
    /// whose block J M⁻¹ Jᵀ is not positive definite (a singular arm) falls back to `Dense` for
    /// that evaluation.
    #[default]
    Structured,
    /// The stacked n̄×n̄ Schur complement, O(m³): the test oracle.
    Dense,
}

impl ConstrainedPlant {
    /// Builds the plant from its own ("true") chains and object; `arms[i]` holds `grasps[i]`.
    /// `arms` are owned chains or shared ones (`Arc<Chain>`: the nominal model's, where the plant
    /// has no mismatch on that arm).
    pub fn new<C: Into<Arc<Chain>>>(
        arms: Vec<C>,
        object: Object,
        grasps: Vec<GraspSpec>,
        options: PlantOptions,
    ) -> Result<ConstrainedPlant, SystemError> {
        check_gains(&options)?;
        let asm = Assembly::new(arms, object, grasps, options.gravity)?;
        Ok(ConstrainedPlant::build(Arc::new(asm), options))
    }

    /// Builds the plant on an assembly that is shared (the nominal model's,
    /// [`crate::CooperativeSystem::shared_assembly`], when the plant has the same chains and
    /// object: one copy of the model, each with its own data), with the frictional contacts
    /// `contacts` as [`Self::with_contacts`] (an empty list or all `None`: bilateral grasps). Every
    /// chain's gravity must be `options.gravity` ([`Assembly::new`] sets it). Errors as
    /// [`Self::with_contacts`], and [`SystemError::InvalidOption`] for another gravity.
    pub fn from_assembly(
        asm: Arc<Assembly>,
        contacts: &[Option<ContactGrasp>],
        options: PlantOptions,
    ) -> Result<ConstrainedPlant, SystemError> {
        check_gains(&options)?;
        if !asm.has_gravity(&options.gravity) {
            return Err(SystemError::InvalidOption {
                what: "gravity",
                message: "differs from the gravity the assembly's chains were built with".into(),
            });
        }
        let mut plant = ConstrainedPlant::build(asm, options);
        if contacts.iter().all(Option::is_none) {
            plant.asm.check_grasp_rank(&plant.data.grasp_frames)?;
        } else {
            plant.set_contacts(contacts)?;
        }
        Ok(plant)
    }

    /// [`Self::new`] with frictional contacts ([`Self::set_contacts`]): `contacts[i]` for arm i.
    /// With at least one contact the grasps need not determine the object's motion (two point
    /// contacts on a spatial object leave it free about the line through them; its inertia keeps
    /// the solve well posed).
    pub fn with_contacts<C: Into<Arc<Chain>>>(
        arms: Vec<C>,
        object: Object,
        grasps: Vec<GraspSpec>,
        contacts: &[Option<ContactGrasp>],
        options: PlantOptions,
    ) -> Result<ConstrainedPlant, SystemError> {
        if contacts.iter().all(Option::is_none) {
            return ConstrainedPlant::new(arms, object, grasps, options);
        }
        check_gains(&options)?;
        let asm = Assembly::assemble(arms, object, grasps, options.gravity)?;
        let mut plant = ConstrainedPlant::build(Arc::new(asm), options);
        plant.set_contacts(contacts)?;
        Ok(plant)
    }

    fn build(asm: Arc<Assembly>, options: PlantOptions) -> ConstrainedPlant {
        let (nb, d, nq) = (asm.total_task, asm.dim, asm.total_dof);
        let ws = asm.arms.iter().map(|a| Workspace::new(&a.chain)).collect();
        let arms = asm
            .arms
            .iter()
            .map(|a| PlantArm {
                j: DMatrix::zeros(a.task_dim, a.dof),
                l: DMatrix::zeros(a.dof, a.dof),
                y: DMatrix::zeros(a.dof, a.task_dim),
                tt: DMatrix::zeros(a.task_dim, a.task_dim),
                qdd_free: DVector::zeros(a.dof),
                jdq: DVector::zeros(a.task_dim),
                w: DMatrix::zeros(a.task_dim, d),
                wv: DVector::zeros(a.task_dim),
                ld: DMatrix::zeros(a.task_dim, a.task_dim),
                err: vec![0.0; a.task_dim],
                target: Isometry3::identity(),
                stops: ArmStops::new(&a.chain),
            })
            .collect();
        ConstrainedPlant {
            options,
            data: PlantData {
                ws,
                arms,
                object: ObjectTerms::new(d),
                sol: ConstrainedSolution {
                    qdd: DVector::zeros(nq),
                    vd0: DVector::zeros(d),
                    grasp_forces: DVector::zeros(nb),
                    position_violation: DVector::zeros(nb),
                    velocity_violation: DVector::zeros(nb),
                },
                grasp_jacobian: DMatrix::zeros(nb, d),
                grasp_jacobian_dot: DMatrix::zeros(nb, d),
                m0_lu: DMatrix::zeros(d, d),
                m0_piv: vec![0; d],
                m0inv_gt: DMatrix::zeros(d, nb),
                vd0_free: DVector::zeros(d),
                object_force: DVector::zeros(d),
                schur: DMatrix::zeros(d, d),
                schur_piv: vec![0; d],
                schur_rhs: DVector::zeros(d),
                stacked: DMatrix::zeros(nb, nb),
                stacked_piv: vec![0; nb],
                constraint_rhs: DVector::zeros(nb),
                v0: DVector::zeros(d),
                g_v0: DVector::zeros(nb),
                gdot_v0: DVector::zeros(nb),
                zero_tau: vec![0.0; nq],
                grasp_frames: asm.named_frames(),
            },
            solver: PlantSolver::Structured,
            projection: DriftProjection::new(&asm),
            joint_stops: false,
            velocity_limits: false,
            contacts: Vec::new(),
            project_mask: Vec::new(),
            released: Vec::new(),
            asm,
        }
    }

    /// The validated arms, object and grasps.
    pub fn assembly(&self) -> &Assembly {
        &self.asm
    }
    /// The assembly as it is shared ([`Self::from_assembly`]).
    pub fn shared_assembly(&self) -> &Arc<Assembly> {
        &self.asm
    }
    /// Per arm, `object_T_grasp` of its grasp frame now (the object's named frame unless a slip,
    /// the grasp-slip fault or a re-grasp moved it).
    pub fn grasp_frames(&self) -> &[Isometry3<f64>] {
        &self.data.grasp_frames
    }
    /// The plant's options.
    pub fn options(&self) -> &PlantOptions {
        &self.options
    }
    /// Dynamics workspace of arm `i` after the last evaluation (tip kinematics, M, h; not the
    /// per-body poses, which `forward_kinematics` gives).
    pub fn workspace(&self, i: usize) -> &Workspace {
        &self.data.ws[i]
    }
    /// The last solution.
    pub fn solution(&self) -> &ConstrainedSolution {
        &self.data.sol
    }

    /// Projects a state (flat `q`, `qd`; object `x0`, `v0`) onto the grasp constraints, in place:
    /// what an integrator runs after each accepted step, on top of the Baumgarte stabilisation, to
    /// keep the drift of a long run bounded. The object state stays as it is; each arm's joints take
    /// Gauss–Newton least-norm corrections toward its grasp pose (up to three, stopping below
    /// 1e-15), then q̇_i ← q̇_i − J_i⁺ (J_i q̇_i − G_i v0) so that J q̇ = G v0. Returns the largest
    /// |grasp constraint violation| before the projection (m, or rad for rigid grasps).
    /// Allocation-free. Errors: a bad state as in [`Self::constrained_accelerations`],
    /// [`SystemError::ProjectionSingular`] where an arm's J Jᵀ is singular.
    pub fn project(
        &mut self,
        q: &mut [f64],
        qd: &mut [f64],
        x0: &ObjectPose,
        v0: &[f64],
    ) -> Result<f64, SystemError> {
        self.asm.check_state(q, qd, x0, v0)?;
        if !self.contacts.is_empty() {
            for (m, c) in self.project_mask.iter_mut().zip(&self.contacts) {
                *m = c.as_ref().map_or(true, |c| c.mode == ContactMode::Stick);
            }
        } else if !self.released.is_empty() {
            for (m, &r) in self.project_mask.iter_mut().zip(&self.released) {
                *m = !r;
            }
        }
        self.projection.project(
            (&self.asm, &self.data.grasp_frames),
            q,
            qd,
            x0,
            v0,
            &self.project_mask,
        )
    }

    /// Solves the constrained dynamics at the state (flat `q`, `qd`; object `x0`, `v0`) under joint
    /// torques `tau` (flat) and the environment force `f_d` on the object (d, enters as −F_d as in eq.
    /// 12). With joint stops on ([`Self::set_joint_stops`]), a joint at or beyond a URDF position
    /// limit is locked (q̈_j = −α q̇_j − β (q_j − limit), the grasps' Baumgarte gains) as long as
    /// the stop pushes (a unilateral constraint: the lock is released when its torque would pull,
    /// and the evaluation repeated). Allocation-free.
    #[allow(clippy::too_many_arguments)]
    pub fn constrained_accelerations(
        &mut self,
        q: &[f64],
        qd: &[f64],
        x0: &ObjectPose,
        v0: &[f64],
        tau: &[f64],
        f_d: &[f64],
    ) -> Result<&ConstrainedSolution, SystemError> {
        self.asm.check_state(q, qd, x0, v0)?;
        check_vector("tau", tau, self.asm.total_dof)?;
        check_vector("f_d", f_d, self.asm.dim)?;
        let inputs = Inputs {
            q,
            qd,
            x0,
            v0,
            tau,
            f_d,
        };
        self.solve_with_stops(inputs, StopMode::Acceleration)?;
        Ok(&self.data.sol)
    }

    /// Selects the stops (an evaluation; an impact's were selected by [`Self::stop_impact`]),
    /// evaluates, and releases stops whose torque (or impulse) pulls until every remaining one
    /// pushes (at most one evaluation per joint more).
    fn solve_with_stops(&mut self, inputs: Inputs<'_>, mode: StopMode) -> Result<(), SystemError> {
        let (q, qd, tau) = (inputs.q, inputs.qd, inputs.tau);
        let mut any = mode == StopMode::Impact;
        if mode == StopMode::Acceleration {
            any |= self.select_stops(q, qd);
        }
        self.evaluate(inputs, mode)?;
        if !any {
            return Ok(());
        }
        for _ in 0..self.asm.total_dof {
            let mut released = false;
            for (i, a) in self.asm.arms.iter().enumerate() {
                let (o, r) = (a.joint_offset, a.task_offset);
                let pa = &mut self.data.arms[i];
                let tau_i = match mode {
                    StopMode::Acceleration => Some(&tau[o..o + a.dof]),
                    StopMode::Impact => None,
                };
                // A soft finger's torque row acts on the joints too.
                let mut lam = [0.0; 7];
                let t = a.task_dim;
                lam[..t].copy_from_slice(self.data.sol.grasp_forces.rows(r, t).as_slice());
                let spin = self.contacts.get(i).and_then(|c| c.as_ref()?.spin.as_ref());
                let rows = match spin {
                    Some(sp) => {
                        lam[t] = sp.torque;
                        t + 1
                    }
                    None => t,
                };
                released |= pa.stops.release_pulling(
                    &self.data.ws[i],
                    &pa.j,
                    self.data.sol.qdd.rows(o, a.dof).as_slice(),
                    &lam[..rows],
                    tau_i,
                );
            }
            if !released {
                return Ok(());
            }
            self.evaluate(inputs, mode)?;
        }
        Ok(())
    }

    /// Selects every arm's stops at the state (flat `q`, `qd`; [`ArmStops::select`]); `true` when
    /// some stop or velocity lock is selected.
    fn select_stops(&mut self, q: &[f64], qd: &[f64]) -> bool {
        let (on, velocity) = (self.joint_stops, self.velocity_limits);
        any_arm_stops(&self.asm, &mut self.data.arms, |stops, r| {
            stops.select(on, velocity, &q[r.clone()], &qd[r])
        })
    }

    /// One evaluation with the current stops: the accelerations (`StopMode::Acceleration`) or the
    /// velocity jumps of an inelastic impact (`StopMode::Impact`: no forces, the grasp constraints'
    /// velocity error and the stopped joints' velocities cancelled) into `sol`.
    fn evaluate(&mut self, inputs: Inputs<'_>, mode: StopMode) -> Result<(), SystemError> {
        let Inputs {
            q,
            qd,
            x0,
            v0,
            tau,
            f_d,
        } = inputs;
        self.data.v0.copy_from_slice(v0);
        // Object: M0, C0 v0 + g0 + F_d, M0⁻¹; grasp matrix G and Ġ.
        self.asm.object.dynamics(
            x0,
            &self.data.v0,
            &self.options.gravity,
            &mut self.data.object,
        );
        let arms = &mut self.data.arms;
        self.asm.grasp_kinematics(
            &self.data.grasp_frames,
            x0,
            &self.data.v0,
            &mut self.data.grasp_jacobian,
            &mut self.data.grasp_jacobian_dot,
            |i, pose| arms[i].target = *pose,
        );
        self.object_terms(f_d);
        if mode == StopMode::Impact {
            self.data.object_force.fill(0.0);
            self.data.gdot_v0.fill(0.0);
        }
        if self.contacts.iter().flatten().any(|c| c.spin.is_some()) {
            // A soft finger's torque row needs its world normal (the contacts' solve sets the
            // point contacts' normals, with the same value).
            let rot = x0.to_isometry().rotation;
            for c in self.contacts.iter_mut().flatten() {
                if c.spin.is_some() {
                    c.n_w = rot * c.spec.normal;
                }
            }
        }
        for i in 0..self.asm.arms.len() {
            self.arm_rows(i, q, qd, tau, mode)?;
        }
        if !self.contacts.is_empty() {
            self.solve_contacts(x0, mode == StopMode::Impact)?;
        } else {
            let structured = self.solver == PlantSolver::Structured && self.solve_structured();
            if !structured && !self.solve_dense() {
                return Err(SystemError::SingularMatrix {
                    what: "constraint system A M⁻¹ Aᵀ (singular arm or redundant grasps)",
                });
            }
        }
        // Accelerations q̈_i = q̈_free,i − M_i⁻¹ J_iᵀ λ_i.
        for (i, a) in self.asm.arms.iter().enumerate() {
            let (o, n, r, t) = (a.joint_offset, a.dof, a.task_offset, a.task_dim);
            let pa = &self.data.arms[i];
            let mut qdd = self.data.sol.qdd.rows_mut(o, n);
            qdd.copy_from(&pa.qdd_free);
            let spin = self.contacts.get(i).and_then(|c| c.as_ref()?.spin.as_ref());
            match spin {
                None => qdd.gemv(-1.0, &pa.y, &self.data.sol.grasp_forces.rows(r, t), 1.0),
                Some(sp) => {
                    // A soft finger: its torque τ_n through the Y column of its torque row too.
                    let y = pa.y.columns(0, t);
                    qdd.gemv(-1.0, &y, &self.data.sol.grasp_forces.rows(r, t), 1.0);
                    qdd.axpy(-sp.torque, &pa.y.column(t), 1.0);
                }
            }
        }
        Ok(())
    }

    /// Arm `i`'s terms of an evaluation: J, J̇ q̇, M, h; q̈_free = M⁻¹ (τ − h), Y = M⁻¹ Jᵀ and
    /// D_i = J Y (with the arm's stopped joints eliminated, [`ArmStops::eliminate`]); the
    /// constraint residuals and the right-hand side a_i.
    fn arm_rows(
        &mut self,
        i: usize,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        mode: StopMode,
    ) -> Result<(), SystemError> {
        let kind = self.asm.object.kind;
        let (alpha, beta) = (
            self.options.baumgarte_velocity_gain,
            self.options.baumgarte_position_gain,
        );
        let a = &self.asm.arms[i];
        let (o, n, r, t) = (a.joint_offset, a.dof, a.task_offset, a.task_dim);
        let (qi, qdi) = (&q[o..o + n], &qd[o..o + n]);
        let ws = &mut self.data.ws[i];
        let pa = &mut self.data.arms[i];
        let e = |source| SystemError::Dynamics { arm: i, source };
        // One kinematics pass: J, J̇ q̇, M and h = C q̇ + G.
        plant_terms(&a.chain, ws, qi, qdi).map_err(e)?;
        for (k, &src) in a.rows.iter().enumerate() {
            for c in 0..n {
                pa.j[(k, c)] = ws.jacobian[(src, c)];
            }
            pa.jdq[k] = ws.jdot_qdot[src];
        }
        // q̈_free = M⁻¹ (τ − C q̇ − G)
        for k in 0..n {
            pa.qdd_free[k] = match mode {
                StopMode::Acceleration => tau[o + k] - ws.nonlinear[k],
                StopMode::Impact => 0.0,
            };
        }
        // A soft finger's torque row: nᵀ J_ω, its J̇ q̇ term with ṅ = ω0 × n.
        let soft = self
            .contacts
            .get(i)
            .and_then(|c| c.as_ref())
            .filter(|c| c.spin.is_some());
        let omega0 = match kind {
            crate::ObjectSpace::Spatial => {
                Vector3::new(self.data.v0[3], self.data.v0[4], self.data.v0[5])
            }
            crate::ObjectSpace::Planar => Vector3::zeros(),
        };
        if let Some(c) = soft {
            spin_row(pa, ws, &c.n_w, &omega0, qdi);
        }
        // Y = M⁻¹ Jᵀ, q̈_free, and the arm's block D_i = J M⁻¹ Jᵀ; fixed-size for the common sizes
        // (a soft finger's t + 1 rows: runtime-sized).
        let ok = match (n, pa.j.nrows()) {
            (2, 2) => arm_block_fixed::<2, 2>(&ws.mass_matrix, pa),
            (3, 2) => arm_block_fixed::<3, 2>(&ws.mass_matrix, pa),
            (3, 3) => arm_block_fixed::<3, 3>(&ws.mass_matrix, pa),
            (6, 3) => arm_block_fixed::<6, 3>(&ws.mass_matrix, pa),
            (6, 6) => arm_block_fixed::<6, 6>(&ws.mass_matrix, pa),
            (7, 3) => arm_block_fixed::<7, 3>(&ws.mass_matrix, pa),
            (7, 6) => arm_block_fixed::<7, 6>(&ws.mass_matrix, pa),
            _ => arm_block_dynamic(&ws.mass_matrix, pa),
        };
        if !ok {
            return Err(SystemError::SingularMatrix {
                what: "arm mass matrix",
            });
        }
        if pa.stops.any_active()
            && !pa.stops.eliminate(
                &ws.mass_matrix,
                qi,
                qdi,
                (alpha, beta),
                mode,
                &mut pa.l,
                &pa.j,
                &mut pa.qdd_free,
                &mut pa.y,
                &mut pa.tt,
            )
        {
            return Err(SystemError::SingularMatrix {
                what: "arm mass matrix restricted to the stopped joints",
            });
        }
        // Constraint residuals and the arm's right-hand side
        // a_i = J q̈_free + J̇ q̇ − Ġ_i v0 + α ċ + β c (an impact: a_i = J Δq̇_free + ċ).
        grasp_error(kind, a.grasp.kind, &ws.tip_pose, &pa.target, &mut pa.err);
        for k in 0..t {
            let mut jq = 0.0;
            let mut jqdd = 0.0;
            for c in 0..n {
                jq += pa.j[(k, c)] * qdi[c];
                jqdd += pa.j[(k, c)] * pa.qdd_free[c];
            }
            let cdot = jq - self.data.g_v0[r + k];
            let (c, cdot) = match self.released.get(i) {
                Some(true) => (0.0, 0.0), // a released arm holds no grasp
                _ => (pa.err[k], cdot),
            };
            self.data.sol.position_violation[r + k] = c;
            self.data.sol.velocity_violation[r + k] = cdot;
            self.data.constraint_rhs[r + k] = match mode {
                StopMode::Acceleration => {
                    jqdd + pa.jdq[k] - self.data.gdot_v0[r + k] + alpha * cdot + beta * pa.err[k]
                }
                StopMode::Impact => jqdd + cdot,
            };
        }
        // The torque row's residual ψ̇ = nᵀ (ω_tip − ω0) and right-hand side (velocity
        // stabilisation only: the spin angle has no reference).
        let contact = self.contacts.get_mut(i).and_then(Option::as_mut);
        if let Some((n_w, sp)) = contact.and_then(|c| Some((c.n_w, c.spin.as_mut()?))) {
            let (mut jq, mut jqdd) = (0.0, 0.0);
            for c in 0..n {
                jq += pa.j[(t, c)] * qdi[c];
                jqdd += pa.j[(t, c)] * pa.qdd_free[c];
            }
            sp.rate = jq - n_w.dot(&omega0);
            sp.rhs = match mode {
                StopMode::Acceleration => jqdd + pa.jdq[t] + alpha * sp.rate,
                StopMode::Impact => jqdd + sp.rate,
            };
        }
        Ok(())
    }

    /// Turns the URDF position limits into hard stops (unilateral joint constraints, no
    /// restitution) or back off (the default: the bilateral plant as it was, to every digit).
    /// Joints without a limit side are never stopped on it.
    pub fn set_joint_stops(&mut self, on: bool) {
        self.joint_stops = on;
    }

    /// Whether the URDF position limits act as hard stops.
    pub fn joint_stops(&self) -> bool {
        self.joint_stops
    }

    /// Turns the URDF velocity limits (`<limit velocity>`, > 0) into speed governors of the
    /// joints, or back off (the default: the plant as it was, to every digit). On, a joint moving
    /// at its limit |q̇_j| = v_max outwards is locked at it (q̈_j = −α (q̇_j ∓ v_max), a
    /// unilateral constraint released when its torque would accelerate the joint), and after an
    /// accepted step [`Self::stop_impact`] takes a joint that ended it faster than its limit back
    /// to it (an impulse, the grasps kept velocity-consistent). A position stop
    /// ([`Self::set_joint_stops`]) takes precedence. See the `stops` module (crates/coop-system/src/stops.rs).
    pub fn set_velocity_limits(&mut self, on: bool) {
        self.velocity_limits = on;
    }

    /// Whether the URDF velocity limits act as speed governors.
    pub fn velocity_limits(&self) -> bool {
        self.velocity_limits
    }

    /// The stops locked in the last evaluation, flat per joint: +1 at the upper limit, −1 at the
    /// lower, 0 free.
    pub fn stopped_joints(&self) -> impl Iterator<Item = i8> + '_ {
        self.data
            .arms
            .iter()
            .flat_map(|pa| pa.stops.position_stops().iter().copied())
    }

    /// An inelastic impact at the stops (no restitution), in place, before a step of length `h`:
    /// where a joint moving into a URDF limit is at it or would pass it within the step (at its
    /// velocity and the last evaluation's acceleration), the velocities (`qd` and the object's
    /// `v0`) jump by the impulses that leave that joint only the velocity that takes it onto the
    /// stop (zero at the stop), while the grasps stay velocity-consistent (J q̇ = G v0); the
    /// impulses are unilateral too (a stop only pushes). With velocity limits on
    /// ([`Self::set_velocity_limits`]), a joint faster than its limit is taken back to it in the
    /// same impact. `true` when an impact happened. What an integrator runs after each accepted
    /// step with stops or velocity limits on. Allocation-free.
    pub fn stop_impact(
        &mut self,
        q: &[f64],
        qd: &mut [f64],
        x0: &ObjectPose,
        v0: &mut [f64],
        h: f64,
    ) -> Result<bool, SystemError> {
        if !self.joint_stops && !self.velocity_limits {
            return Ok(false);
        }
        self.asm.check_state(q, qd, x0, v0)?;
        let (on, velocity, qdd) = (
            self.joint_stops,
            self.velocity_limits,
            self.data.sol.qdd.as_slice(),
        );
        let any = any_arm_stops(&self.asm, &mut self.data.arms, |stops, r| {
            stops.impacting(on, velocity, &q[r.clone()], &qd[r.clone()], &qdd[r], h)
        });
        if !any {
            return Ok(false);
        }
        let mut state = Jumping { q, qd, x0, v0 };
        self.apply_impact(&mut state)?;
        self.hold_velocity_limits(&mut state)?;
        Ok(true)
    }

    /// After an impact: while some joint the impulses left faster than its velocity limit (the
    /// arm's inertia couples its joints) exists, a further impact takes it back to the limit and
    /// holds the joints the last one locked (at most one per joint). Nothing without velocity
    /// limits.
    fn hold_velocity_limits(&mut self, state: &mut Jumping<'_>) -> Result<(), SystemError> {
        if !self.velocity_limits {
            return Ok(());
        }
        for _ in 0..self.asm.total_dof {
            let qd = &*state.qd;
            let more = any_arm_stops(&self.asm, &mut self.data.arms, |stops, r| {
                stops.exceeding(&qd[r])
            });
            if !more {
                break;
            }
            self.apply_impact(state)?;
        }
        Ok(())
    }

    /// The velocity jumps of an inelastic impact with the stops and contacts as selected (no
    /// torques, no disturbance: [`StopMode::Impact`]), added to `qd` and `v0`.
    fn apply_impact(&mut self, state: &mut Jumping<'_>) -> Result<(), SystemError> {
        let tau = std::mem::take(&mut self.data.zero_tau);
        let fd = [0.0; 6];
        let d = self.asm.dim;
        let inputs = Inputs {
            q: state.q,
            qd: state.qd,
            x0: state.x0,
            v0: state.v0,
            tau: &tau,
            f_d: &fd[..d],
        };
        let r = self.solve_with_stops(inputs, StopMode::Impact);
        self.data.zero_tau = tau;
        r?;
        for (v, dv) in state.qd.iter_mut().zip(self.data.sol.qdd.iter()) {
            *v += dv;
        }
        for (v, dv) in state.v0.iter_mut().zip(self.data.sol.vd0.iter()) {
            *v += dv;
        }
        Ok(())
    }

    /// The object's side: `f0` = −C0 v0 − g0 − F_d, `nb` = G v0 and `gdv` = Ġ v0 (row by row, O(m)).
    fn object_terms(&mut self, f_d: &[f64]) {
        for k in 0..self.asm.dim {
            self.data.object_force[k] =
                -self.data.object.c0_v0[k] - self.data.object.g0[k] - f_d[k];
        }
        self.data
            .grasp_jacobian
            .mul_to(&self.data.v0, &mut self.data.g_v0);
        self.data
            .grasp_jacobian_dot
            .mul_to(&self.data.v0, &mut self.data.gdot_v0);
    }

    /// The O(m) solve (docs/system.md, "Constrained multibody plant"): with the arm blocks
    /// D_i = J_i M_i⁻¹ J_iᵀ (t_i×t_i) the constraints give λ_i = D_i⁻¹ (a_i − G_i v̇0), and the
    /// object's equation becomes the d×d system
    /// `(M0 + Σ G_iᵀ D_i⁻¹ G_i) v̇0 = f0 + Σ G_iᵀ D_i⁻¹ a_i`
    /// (block elimination of the KKT system onto the object: D_i⁻¹ is arm i's task-space inertia,
    /// so the matrix is the plant's Ω). `false` when some D_i is not positive definite (an arm at a
    /// singularity: the caller then solves the stacked system) or the d×d matrix is singular.
    fn solve_structured(&mut self) -> bool {
        let fixed_tasks = self
            .asm
            .arms
            .iter()
            .all(|a| matches!(a.task_dim, 2 | 3 | 6))
            && self.contacts.is_empty();
        let ok = match self.asm.dim {
            3 if fixed_tasks => self.structured_fixed::<3>(),
            6 if fixed_tasks => self.structured_fixed::<6>(),
            _ => self.structured_dynamic(),
        };
        if !ok {
            return false;
        }
        // λ_i = D_i⁻¹ a_i − (D_i⁻¹ G_i) v̇0
        let d = self.asm.dim;
        for (i, a) in self.asm.arms.iter().enumerate() {
            let (r, t) = (a.task_offset, a.task_dim);
            if self.released.get(i) == Some(&true) {
                self.data.sol.grasp_forces.rows_mut(r, t).fill(0.0);
                continue;
            }
            let pa = &self.data.arms[i];
            for k in 0..t {
                let mut v = pa.wv[k];
                for c in 0..d {
                    v -= pa.w[(k, c)] * self.data.sol.vd0[c];
                }
                self.data.sol.grasp_forces[r + k] = v;
            }
        }
        true
    }

    /// The d×d system of [`Self::solve_structured`] with D and every task size (2, 3 or 6) known
    /// at compile time; v̇0 into `sol.vd0`.
    fn structured_fixed<const D: usize>(&mut self) -> bool {
        let mut kk = fixed::load::<D, D>(self.data.object.m0.as_slice());
        let mut kv = fixed::load::<D, 1>(self.data.object_force.as_slice());
        for (i, a) in self.asm.arms.iter().enumerate() {
            if self.released.get(i) == Some(&true) {
                continue; // λ_i = 0: no block
            }
            let (r, pa) = (a.task_offset, &mut self.data.arms[i]);
            let (g, rhs) = (&self.data.grasp_jacobian, &self.data.constraint_rhs);
            let ok = match a.task_dim {
                2 => arm_schur_fixed::<2, D>(pa, g, r, rhs, &mut kk, &mut kv),
                3 => arm_schur_fixed::<3, D>(pa, g, r, rhs, &mut kk, &mut kv),
                _ => arm_schur_fixed::<6, D>(pa, g, r, rhs, &mut kk, &mut kv),
            };
            if !ok {
                return false;
            }
        }
        let mut piv = [0usize; D];
        if !fixed::lu(&mut kk, &mut piv) {
            return false;
        }
        fixed::lu_solve(&kk, &piv, &mut kv);
        self.data.sol.vd0.copy_from(&kv);
        true
    }

    /// [`Self::structured_fixed`] for any sizes (runtime-sized loops).
    fn structured_dynamic(&mut self) -> bool {
        self.data.schur.copy_from(&self.data.object.m0);
        self.data.schur_rhs.copy_from(&self.data.object_force);
        for (i, a) in self.asm.arms.iter().enumerate() {
            if self.released.get(i) == Some(&true) {
                continue; // λ_i = 0: no block
            }
            let (r, pa) = (a.task_offset, &mut self.data.arms[i]);
            let ok = match self.contacts.get(i).and_then(Option::as_ref) {
                Some(c) if c.spin.is_some() => {
                    let sp = c.spin.as_ref().expect("soft finger");
                    soft_contact_schur(
                        pa,
                        &sp.p,
                        &c.n_w,
                        sp.rhs,
                        &self.data.grasp_jacobian,
                        r,
                        &self.data.constraint_rhs,
                        &mut self.data.schur,
                        &mut self.data.schur_rhs,
                    );
                    true
                }
                Some(c) => contact_schur(
                    pa,
                    &c.p,
                    &self.data.grasp_jacobian,
                    r,
                    &self.data.constraint_rhs,
                    &mut self.data.schur,
                    &mut self.data.schur_rhs,
                ),
                None => arm_schur_dynamic(
                    pa,
                    &self.data.grasp_jacobian,
                    r,
                    &self.data.constraint_rhs,
                    &mut self.data.schur,
                    &mut self.data.schur_rhs,
                ),
            };
            if !ok {
                return false;
            }
        }
        if !linalg::lu_in_place(&mut self.data.schur, &mut self.data.schur_piv) {
            return false;
        }
        self.data.sol.vd0.copy_from(&self.data.schur_rhs);
        linalg::lu_solve_vector(
            &self.data.schur,
            &self.data.schur_piv,
            &mut self.data.sol.vd0,
        );
        true
    }

    /// The stacked solve, O(m³): the Schur complement `S = blkdiag(D_i) + G M0⁻¹ Gᵀ` (n̄×n̄) of the
    /// KKT system, `S λ = a − G M0⁻¹ f0`, `v̇0 = M0⁻¹ (f0 + Gᵀ λ)`. The test oracle of
    /// [`Self::solve_structured`] ([`PlantSolver::Dense`]) and its fallback. `false` when M0 or S is
    /// singular.
    fn solve_dense(&mut self) -> bool {
        self.data.m0_lu.copy_from(&self.data.object.m0);
        if !linalg::lu_in_place(&mut self.data.m0_lu, &mut self.data.m0_piv) {
            return false;
        }
        self.data.vd0_free.copy_from(&self.data.object_force);
        linalg::lu_solve_vector(&self.data.m0_lu, &self.data.m0_piv, &mut self.data.vd0_free);
        self.data.m0inv_gt.tr_copy_from(&self.data.grasp_jacobian);
        linalg::lu_solve_columns(&self.data.m0_lu, &self.data.m0_piv, &mut self.data.m0inv_gt);
        linalg::mm(
            &mut self.data.stacked,
            1.0,
            &self.data.grasp_jacobian,
            &self.data.m0inv_gt,
            0.0,
        );
        for (i, a) in self.asm.arms.iter().enumerate() {
            let (r, t) = (a.task_offset, a.task_dim);
            let tt = &self.data.arms[i].tt;
            for c in 0..t {
                for k in 0..t {
                    self.data.stacked[(r + k, r + c)] += tt[(k, c)];
                }
            }
        }
        let lambda = &mut self.data.sol.grasp_forces;
        lambda.copy_from(&self.data.constraint_rhs);
        lambda.gemv(-1.0, &self.data.grasp_jacobian, &self.data.vd0_free, 1.0);
        // A contact arm's rows: λ_i + P_i G_i M0⁻¹ Gᵀ λ = P_i (a_i − G_i M0⁻¹ f0).
        for (i, a) in self.asm.arms.iter().enumerate() {
            let Some(c) = self.contacts.get(i).and_then(Option::as_ref) else {
                continue;
            };
            let (r, t) = (a.task_offset, a.task_dim);
            let tt = &self.data.arms[i].tt;
            let mut tmp = [0.0f64; 3];
            for col in 0..self.data.stacked.ncols() {
                for l in 0..t {
                    let own = if (r..r + t).contains(&col) {
                        tt[(l, col - r)]
                    } else {
                        0.0
                    };
                    tmp[l] = self.data.stacked[(r + l, col)] - own;
                }
                for k in 0..t {
                    let mut v = if col == r + k { 1.0 } else { 0.0 };
                    for l in 0..t {
                        v += c.p[(k, l)] * tmp[l];
                    }
                    self.data.stacked[(r + k, col)] = v;
                }
            }
            for l in 0..t {
                tmp[l] = lambda[r + l];
            }
            for k in 0..t {
                lambda[r + k] = (0..t).map(|l| c.p[(k, l)] * tmp[l]).sum();
            }
        }
        // A released arm's rows: λ_i = 0.
        for (a, _) in self.asm.arms.iter().zip(&self.released).filter(|(_, &r)| r) {
            for k in a.task_offset..a.task_offset + a.task_dim {
                self.data.stacked.row_mut(k).fill(0.0);
                self.data.stacked[(k, k)] = 1.0;
                lambda[k] = 0.0;
            }
        }
        if !linalg::lu_in_place(&mut self.data.stacked, &mut self.data.stacked_piv) {
            return false;
        }
        linalg::lu_solve_vector(&self.data.stacked, &self.data.stacked_piv, lambda);
        self.data.sol.vd0.copy_from(&self.data.vd0_free);
        self.data
            .sol
            .vd0
            .gemv(1.0, &self.data.m0inv_gt, &self.data.sol.grasp_forces, 1.0);
        true
    }

    /// Makes arm grasps frictional contacts ([`ContactGrasp`], solved as docs/simulation.md, "Contact
    /// grasps", describes): `contacts[i]` for arm i, `None`
    /// bilateral. Every contact starts sticking at its grasp point. An empty list (or all `None`)
    /// is the bilateral plant as it was. A contact with torsional friction is a soft finger (a
    /// fourth row: the tip's spin about the normal). Errors: a list whose length is not the arm
    /// count, a contact on a rigid grasp, torsional friction on a planar object.
    pub fn set_contacts(&mut self, contacts: &[Option<ContactGrasp>]) -> Result<(), SystemError> {
        if contacts.iter().all(Option::is_none) {
            self.asm.check_grasp_rank(&self.data.grasp_frames)?;
            let d = self.asm.dim;
            for (a, pa) in self.asm.arms.iter().zip(&mut self.data.arms) {
                size_arm_rows(pa, a.dof, a.task_dim, d);
            }
            self.contacts.clear();
            self.project_mask.clear();
            return Ok(());
        }
        let m = self.asm.arms.len();
        if contacts.len() != m {
            return Err(SystemError::CountMismatch {
                what: "contact grasps (the number of arms)",
                got: contacts.len(),
                expected: m,
            });
        }
        let mut states = Vec::with_capacity(m);
        for (i, (c, a)) in contacts.iter().zip(&self.asm.arms).enumerate() {
            let Some(c) = c else {
                states.push(None);
                continue;
            };
            if a.grasp.kind != crate::GraspKind::Point {
                return Err(SystemError::InvalidOption {
                    what: "contact grasp",
                    message: format!(
                        "arm {i}: a contact is a point grasp, not a {} one",
                        a.grasp.kind.name()
                    ),
                });
            }
            if c.torsional_mu.is_some() && self.asm.object.kind != crate::ObjectSpace::Spatial {
                return Err(SystemError::InvalidOption {
                    what: "contact grasp",
                    message: format!(
                        "arm {i}: torsional friction (a soft finger) needs a spatial object"
                    ),
                });
            }
            let size = self.asm.object.size.norm();
            let reach = if size > 0.0 {
                0.5 * size
            } else {
                f64::INFINITY
            };
            states.push(Some(ContactState::new(
                *c,
                self.data.grasp_frames[i].translation.vector,
                reach,
            )));
        }
        // A soft finger's arm blocks carry its torque row (t + 1 rows).
        let d = self.asm.dim;
        for ((a, pa), c) in self.asm.arms.iter().zip(&mut self.data.arms).zip(&states) {
            let soft = c.as_ref().is_some_and(|c: &ContactState| c.spin.is_some());
            size_arm_rows(pa, a.dof, a.task_dim + usize::from(soft), d);
        }
        self.contacts = states;
        self.project_mask = vec![true; m];
        Ok(())
    }

    /// Whether some grasp is a frictional contact.
    pub fn has_contacts(&self) -> bool {
        !self.contacts.is_empty()
    }

    /// Arm `i`'s contact after the last accepted step, or `None` (a bilateral grasp).
    pub fn contact_status(&self, i: usize) -> Option<&ContactStatus> {
        self.contacts.get(i)?.as_ref().map(|c| &c.status)
    }

    /// Arm `i`'s contact friction coefficient μ, or `None` (a bilateral grasp).
    pub fn contact_friction(&self, i: usize) -> Option<f64> {
        self.contacts.get(i)?.as_ref().map(|c| c.spec.mu)
    }

    /// Arm `i`'s contact point on the object (object frame), where it has moved by slipping.
    pub fn contact_point(&self, i: usize) -> Option<Vector3<f64>> {
        self.contacts.get(i)?.as_ref()?;
        Some(self.data.grasp_frames[i].translation.vector)
    }

    /// Arm `i`'s contact's [`ContactMemory`] (what it keeps between steps), or `None` (a
    /// bilateral grasp, or no such arm).
    pub fn contact_memory(&self, i: usize) -> Option<ContactMemory> {
        self.contacts.get(i)?.as_ref().map(ContactState::memory)
    }

    /// Restores arm `i`'s contact's [`ContactMemory`] (a snapshot of a running plant; its moved
    /// point is [`Self::set_grasp_frame`]'s). Errors: an arm out of range or whose grasp is not a
    /// contact, a number that is not finite.
    pub fn set_contact_memory(&mut self, i: usize, m: &ContactMemory) -> Result<(), SystemError> {
        let arms = self.asm.arms.len();
        match self.contacts.get_mut(i) {
            Some(Some(c)) => c.set_memory(m),
            Some(None) => Err(SystemError::InvalidOption {
                what: "contact memory",
                message: format!("arm {i}'s grasp is not a contact"),
            }),
            None if i < arms => Err(SystemError::InvalidOption {
                what: "contact memory",
                message: "the plant has no contact grasps".into(),
            }),
            None => Err(SystemError::CountMismatch {
                what: "arm index (the number of arms)",
                got: i,
                expected: arms,
            }),
        }
    }

    /// The contacts' solve of an evaluation (module documentation of [`crate::contact`]): starting
    /// from the last accepted modes, solves and changes the modes that the forces contradict until
    /// none does (each contact changes at most twice: stick → slip → open).
    fn solve_contacts(&mut self, x0: &ObjectPose, impulse: bool) -> Result<(), SystemError> {
        let rot = x0.to_isometry().rotation;
        for c in self.contacts.iter_mut().flatten() {
            c.eval = c.mode;
            c.slip_dir = c.step_dir;
            c.n_w = rot * c.spec.normal;
            if let Some(sp) = c.spin.as_mut() {
                sp.eval = sp.mode;
                sp.dir = sp.step_dir;
            }
        }
        let soft = self.contacts.iter().flatten().any(|c| c.spin.is_some());
        let m = self.asm.arms.len();
        for _ in 0..=2 * m {
            for (i, a) in self.asm.arms.iter().enumerate() {
                if let Some(c) = self.contacts[i].as_mut() {
                    if !c.projector(&self.data.arms[i].tt, a.task_dim) {
                        return Err(SystemError::SingularMatrix {
                            what: "contact rows C D B of a slipping or sticking contact",
                        });
                    }
                }
            }
            let structured = self.solver == PlantSolver::Structured && self.solve_structured();
            if !structured && (soft || !self.solve_dense()) {
                return Err(SystemError::SingularMatrix {
                    what: if soft {
                        "constraint system with soft fingers (singular arm or redundant grasps; the stacked solve does not take soft fingers)"
                    } else {
                        "constraint system with contacts (singular arm or redundant grasps)"
                    },
                });
            }
            if soft {
                self.soft_torques();
            }
            let mut changed = false;
            for (i, a) in self.asm.arms.iter().enumerate() {
                if let Some(c) = self.contacts[i].as_mut() {
                    let (r, t) = (a.task_offset, a.task_dim);
                    let mut lam = Vector3::zeros();
                    for k in 0..t {
                        lam[k] = self.data.sol.grasp_forces[r + k];
                    }
                    changed |= c.check(&lam, impulse);
                }
            }
            if !changed {
                break;
            }
        }
        self.contact_violations();
        Ok(())
    }

    /// The soft fingers' torques τ_n = (P_i a_i)_t − (P_i G_i)_t v̇0 of the structured solve.
    fn soft_torques(&mut self) {
        for (i, a) in self.asm.arms.iter().enumerate() {
            let Some(sp) = self.contacts[i].as_mut().and_then(|c| c.spin.as_mut()) else {
                continue;
            };
            let (t, pa) = (a.task_dim, &self.data.arms[i]);
            let mut v = pa.wv[t];
            for c in 0..self.asm.dim {
                v -= pa.w[(t, c)] * self.data.sol.vd0[c];
            }
            sp.torque = v;
        }
    }

    /// The constraint violations of the contacts as their final modes of the evaluation have
    /// them: an open contact is no constraint (its rows 0), a slipping one only along its normal
    /// (the tangential motion is its slip); a sticking contact keeps the point constraint's.
    fn contact_violations(&mut self) {
        for (i, a) in self.asm.arms.iter().enumerate() {
            let Some(c) = self.contacts[i].as_ref() else {
                continue;
            };
            let (r, t) = (a.task_offset, a.task_dim);
            for v in [
                &mut self.data.sol.position_violation,
                &mut self.data.sol.velocity_violation,
            ] {
                let mut rows = v.rows_mut(r, t);
                match c.eval {
                    ContactMode::Stick => {}
                    ContactMode::Open => rows.fill(0.0),
                    ContactMode::Slip => {
                        let along: f64 = (0..t).map(|k| c.n_w[k] * rows[k]).sum();
                        for k in 0..t {
                            rows[k] = along * c.n_w[k];
                        }
                    }
                }
            }
        }
    }

    /// The velocity-level transitions of the contacts after an accepted step (module documentation
    /// of the `contact` module, docs/simulation.md "Contact grasps"), in place: a slipping contact's point moves to the tip's projection
    /// on the face and it sticks once its tangential velocity reversed or fell below
    /// [`STICK_SPEED`], and opens when its point leaves the face (farther from its start than half
    /// the object's size); an open contact whose tip reached the face moving into it closes. A contact
    /// that sticks or closes takes an inelastic impulse (through the plant's impact solve, joint
    /// stops included) that cancels its relative velocity (closing: the normal one). `true` when an
    /// impulse was applied. Allocation-free.
    pub fn contact_step(
        &mut self,
        q: &[f64],
        qd: &mut [f64],
        x0: &ObjectPose,
        v0: &mut [f64],
    ) -> Result<bool, SystemError> {
        if self.contacts.is_empty() {
            return Ok(false);
        }
        self.asm.check_state(q, qd, x0, v0)?;
        let wto = x0.to_isometry();
        let (vl, w) = match self.asm.object.kind {
            crate::ObjectSpace::Planar => (
                Vector3::new(v0[0], v0[1], 0.0),
                Vector3::new(0.0, 0.0, v0[2]),
            ),
            crate::ObjectSpace::Spatial => (
                Vector3::new(v0[0], v0[1], v0[2]),
                Vector3::new(v0[3], v0[4], v0[5]),
            ),
        };
        let planar = self.asm.object.kind == crate::ObjectSpace::Planar;
        let mut impulse = false;
        for (i, a) in self.asm.arms.iter().enumerate() {
            let Some(c) = self.contacts[i].as_mut() else {
                continue;
            };
            let (o, n) = (a.joint_offset, a.dof);
            let ws = &mut self.data.ws[i];
            jacobian(&a.chain, ws, &q[o..o + n])
                .map_err(|source| SystemError::Dynamics { arm: i, source })?;
            let tip = ws.tip_pose.translation.vector;
            let mut v_tip = Vector3::zeros();
            for k in 0..3 {
                for j in 0..n {
                    v_tip[k] += ws.jacobian[(k, j)] * qd[o + j];
                }
            }
            let s = self.data.grasp_frames[i].translation.vector;
            let p_c = wto * nalgebra::Point3::from(s);
            let n_w = wto.rotation * c.spec.normal;
            let v_c = vl + w.cross(&(p_c.coords - wto.translation.vector));
            let v_rel = v_tip - v_c;
            let v_n = n_w.dot(&v_rel);
            let v_t = v_rel - v_n * n_w;
            let gap = n_w.dot(&(p_c.coords - tip));
            // The tip's projection on the face (object frame).
            let mut tip_o = wto
                .inverse_transform_point(&nalgebra::Point3::from(tip))
                .coords;
            tip_o += (c.face - c.spec.normal.dot(&tip_o)) * c.spec.normal;
            if planar {
                tip_o.z = s.z;
            }
            let was_open = c.mode == ContactMode::Open;
            // Force-level changes of the last evaluation (stick → slip, → open) carry over.
            if c.mode != ContactMode::Open && c.eval != c.mode {
                c.mode = c.eval;
                c.step_dir = c.slip_dir;
            }
            let on_face = (tip_o - c.start).norm() <= c.reach;
            match c.mode {
                ContactMode::Slip if !on_face => c.mode = ContactMode::Open,
                ContactMode::Slip => {
                    c.status.slip_distance += (tip_o - s).norm();
                    self.data.grasp_frames[i].translation.vector = tip_o;
                    let speed = v_t.norm();
                    if speed < STICK_SPEED || v_t.dot(&c.step_dir) <= 0.0 {
                        c.mode = ContactMode::Stick;
                        impulse = true;
                    } else {
                        c.step_dir = v_t / speed;
                    }
                }
                ContactMode::Open if on_face && gap <= 0.0 && v_n >= 0.0 => {
                    // The contact re-forms where the tip touches the face (not a slip).
                    self.data.grasp_frames[i].translation.vector = tip_o;
                    impulse = true;
                    let speed = v_t.norm();
                    if speed < STICK_SPEED {
                        c.mode = ContactMode::Stick;
                    } else {
                        c.mode = ContactMode::Slip;
                        c.step_dir = v_t / speed;
                    }
                }
                _ => {}
            }
            c.status.mode = c.mode;
            c.status.slip_speed = v_t.norm();
            c.status.normal = n_w;
            if c.spin.is_some() {
                impulse |= c.spin_transition(was_open, spin_rate(ws, &qd[o..o + n], &n_w, &w));
            }
        }
        if !impulse {
            return Ok(false);
        }
        self.select_stops(q, qd);
        let mut state = Jumping { q, qd, x0, v0 };
        self.apply_impact(&mut state)?;
        self.hold_velocity_limits(&mut state)?;
        Ok(true)
    }

    /// Which solve of the grasp forces [`Self::constrained_accelerations`] uses (default
    /// [`PlantSolver::Structured`]).
    pub fn solver(&self) -> PlantSolver {
        self.solver
    }

    /// Selects the solve of the grasp forces (the dense one is the test oracle).
    pub fn set_solver(&mut self, solver: PlantSolver) {
        self.solver = solver;
    }

    /// Lets arm `arm` go (`holding = false`) or makes it hold its grasp again (a grasp event at
    /// run time): a released arm's constraint rows leave the solve (it applies no force on the
    /// object, λ_i = 0, and moves under its own torques), its violations read 0 and
    /// [`Self::project`] leaves it alone. Before it holds again, put its grasp frame where its tip
    /// is ([`Self::set_grasp_frame`], [`Assembly::tip_in_object`]) so that the constraint starts
    /// without drift. Errors: an index out of range; a plant with contact grasps
    /// ([`SystemError::InvalidOption`]: a released contact is an open one, which the contact
    /// solve models itself).
    pub fn set_holding(&mut self, arm: usize, holding: bool) -> Result<(), SystemError> {
        let m = self.asm.arms.len();
        if arm >= m {
            return Err(SystemError::CountMismatch {
                what: "arm index (the number of arms)",
                got: arm,
                expected: m,
            });
        }
        if !self.contacts.is_empty() {
            return Err(SystemError::InvalidOption {
                what: "grasp events",
                message: "releasing or re-grasping is for bilateral (point, rigid) grasps; \
                          this plant has contact grasps"
                    .into(),
            });
        }
        if self.released.is_empty() {
            self.released = vec![false; m];
            self.project_mask = vec![true; m];
        }
        self.released[arm] = !holding;
        Ok(())
    }

    /// Whether arm `arm` holds its grasp (not released by [`Self::set_holding`]).
    pub fn holds(&self, arm: usize) -> bool {
        arm < self.asm.arms.len() && self.released.get(arm) != Some(&true)
    }

    /// The pose of arm `arm`'s tip in the object frame at its joints `q_arm` and the object pose
    /// `x0` ([`Assembly::tip_in_object`], with this plant's chain and workspace).
    pub fn tip_in_object(
        &mut self,
        arm: usize,
        q_arm: &[f64],
        x0: &ObjectPose,
        keep_rotation: &nalgebra::UnitQuaternion<f64>,
    ) -> Result<Isometry3<f64>, SystemError> {
        let m = self.data.ws.len();
        let ws = self
            .data
            .ws
            .get_mut(arm)
            .ok_or(SystemError::CountMismatch {
                what: "arm index (the number of arms)",
                got: arm,
                expected: m,
            })?;
        self.asm.tip_in_object(arm, ws, q_arm, x0, keep_rotation)
    }

    /// Moves arm `arm`'s grasp frame on the object by `offset` (object frame, m): a grasp that
    /// slips. The state is not touched; [`Self::project`] then puts the arm on the moved grasp.
    /// Errors: [`SystemError::CountMismatch`] for an arm index out of range,
    /// [`SystemError::Input`] for a non-finite offset.
    pub fn shift_grasp(&mut self, arm: usize, offset: &Vector3<f64>) -> Result<(), SystemError> {
        let slot = grasp_slot(&mut self.data.grasp_frames, arm)?;
        check_vector("grasp offset", offset.as_slice(), 3)?;
        slot.translation.vector += offset;
        Ok(())
    }

    /// Sets arm `arm`'s grasp frame on the object (object frame), as [`Self::shift_grasp`] moves
    /// it: a restored snapshot of a run whose grasps slipped. Errors as `shift_grasp`.
    pub fn set_grasp_frame(
        &mut self,
        arm: usize,
        frame: &Isometry3<f64>,
    ) -> Result<(), SystemError> {
        let slot = grasp_slot(&mut self.data.grasp_frames, arm)?;
        crate::assembly::check_frame(frame)?;
        *slot = *frame;
        Ok(())
    }

    /// Inverse kinematics placing every arm on its grasp for object pose `x0`, from `q_guess` (flat).
    pub fn place_arms(
        &mut self,
        x0: &ObjectPose,
        q_guess: &[f64],
    ) -> Result<Vec<f64>, SystemError> {
        let frames = &self.data.grasp_frames;
        self.asm.inverse_kinematics(
            frames,
            &mut self.data.ws,
            x0,
            q_guess,
            &IkOptions::default(),
        )
    }

    /// Least-norm joint velocities with J_i q̇_i = G_i v0 at joint angles `q`.
    pub fn consistent_joint_velocities(
        &mut self,
        q: &[f64],
        x0: &ObjectPose,
        v0: &[f64],
    ) -> Result<Vec<f64>, SystemError> {
        let frames = &self.data.grasp_frames;
        self.asm
            .consistent_velocities(frames, &mut self.data.ws, q, x0, v0)
    }
}

/// `f(stops, joints)` for every arm's stops and its joints' range in the flat joint vectors, in
/// arm order (every arm's, whatever the others return); `true` when some call returned `true`.
fn any_arm_stops(
    asm: &Assembly,
    arms: &mut [PlantArm],
    mut f: impl FnMut(&mut ArmStops, std::ops::Range<usize>) -> bool,
) -> bool {
    let mut any = false;
    for (a, pa) in asm.arms.iter().zip(arms) {
        let o = a.joint_offset;
        any |= f(&mut pa.stops, o..o + a.dof);
    }
    any
}

/// Arm `arm`'s grasp frame (it moves), or [`SystemError::CountMismatch`] for an index out of
/// range.
fn grasp_slot(
    frames: &mut [Isometry3<f64>],
    arm: usize,
) -> Result<&mut Isometry3<f64>, SystemError> {
    let arms = frames.len();
    frames.get_mut(arm).ok_or(SystemError::CountMismatch {
        what: "arm index (the number of arms)",
        got: arm,
        expected: arms,
    })
}

/// The Baumgarte gains must be finite and ≥ 0.
fn check_gains(options: &PlantOptions) -> Result<(), SystemError> {
    let (alpha, beta) = (
        options.baumgarte_velocity_gain,
        options.baumgarte_position_gain,
    );
    if !(alpha.is_finite() && beta.is_finite() && alpha >= 0.0 && beta >= 0.0) {
        return Err(SystemError::InvalidOption {
            what: "Baumgarte gains",
            message: format!(
                "velocity gain {alpha} and position gain {beta} must be finite and ≥ 0"
            ),
        });
    }
    Ok(())
}

/// The tip's spin about the world normal `n_w` relative to the object's (angular velocity `w0`):
/// nᵀ (J_ω q̇ − ω0), from the workspace's Jacobian.
fn spin_rate(ws: &Workspace, qd: &[f64], n_w: &Vector3<f64>, w0: &Vector3<f64>) -> f64 {
    let mut w_tip = Vector3::zeros();
    for (c, &v) in qd.iter().enumerate() {
        for k in 0..3 {
            w_tip[k] += ws.jacobian[(3 + k, c)] * v;
        }
    }
    n_w.dot(&(w_tip - w0))
}

/// Sizes arm `pa`'s row blocks for `t` constraint rows (n joints, object dimension d), where they
/// have another size (a soft finger's arm has its point rows and a torque row).
fn size_arm_rows(pa: &mut PlantArm, n: usize, t: usize, d: usize) {
    if pa.j.nrows() == t {
        return;
    }
    pa.j = DMatrix::zeros(t, n);
    pa.y = DMatrix::zeros(n, t);
    pa.tt = DMatrix::zeros(t, t);
    pa.jdq = DVector::zeros(t);
    pa.w = DMatrix::zeros(t, d);
    pa.wv = DVector::zeros(t);
    pa.ld = DMatrix::zeros(t, t);
}

/// Runtime-sized arm block: from M (Cholesky) and `pa.j`, sets `pa.qdd_free` ← M⁻¹ `pa.qdd_free`,
/// `pa.y` = M⁻¹ Jᵀ and `pa.tt` = J M⁻¹ Jᵀ. `false` when M is not positive definite.
fn arm_block_dynamic(m: &DMatrix<f64>, pa: &mut PlantArm) -> bool {
    pa.l.copy_from(m);
    if !linalg::cholesky_in_place(&mut pa.l) {
        return false;
    }
    linalg::cholesky_solve_vector(&pa.l, &mut pa.qdd_free);
    pa.y.tr_copy_from(&pa.j);
    linalg::cholesky_solve_columns(&pa.l, &mut pa.y);
    linalg::mm(&mut pa.tt, 1.0, &pa.j, &pa.y, 0.0);
    true
}

/// [`arm_block_dynamic`] with the sizes known at compile time (N joints, T task rows): same
/// algorithm, on the stack.
fn arm_block_fixed<const N: usize, const T: usize>(m: &DMatrix<f64>, pa: &mut PlantArm) -> bool {
    let mut l = SMatrix::<f64, N, N>::from_fn(|i, j| m[(i, j)]);
    if !fixed::cholesky(&mut l) {
        return false;
    }
    let mut x = SMatrix::<f64, N, 1>::from_fn(|i, _| pa.qdd_free[i]);
    fixed::cholesky_solve(&l, &mut x);
    let j = SMatrix::<f64, T, N>::from_fn(|i, c| pa.j[(i, c)]);
    let mut y = j.transpose();
    fixed::cholesky_solve(&l, &mut y);
    let tt = j * y;
    pa.qdd_free.copy_from(&x);
    pa.y.copy_from(&y);
    pa.tt.copy_from(&tt);
    true
}

/// Arm i's share of the structured solve with its task size T and the object dimension D known at
/// compile time: Cholesky of D_i = J M⁻¹ Jᵀ (`pa.tt`), `pa.w` = D_i⁻¹ G_i, `pa.wv` = D_i⁻¹ a_i
/// (a_i = rows r.. of `rhs`), `kk` += G_iᵀ D_i⁻¹ G_i, `kv` += G_iᵀ D_i⁻¹ a_i. `false` when D_i is
/// not positive definite.
fn arm_schur_fixed<const T: usize, const D: usize>(
    pa: &mut PlantArm,
    g: &DMatrix<f64>,
    r: usize,
    rhs: &DVector<f64>,
    kk: &mut SMatrix<f64, D, D>,
    kv: &mut SMatrix<f64, D, 1>,
) -> bool {
    let mut l = fixed::load::<T, T>(pa.tt.as_slice());
    if !fixed::cholesky(&mut l) {
        return false;
    }
    let gi = fixed::load_rows::<T, D>(g, r);
    let mut w = gi;
    fixed::cholesky_solve(&l, &mut w);
    let mut wv = fixed::load::<T, 1>(&rhs.as_slice()[r..r + T]);
    fixed::cholesky_solve(&l, &mut wv);
    *kk += gi.tr_mul(&w);
    *kv += gi.tr_mul(&wv);
    fixed::store(pa.w.as_mut_slice(), &w);
    fixed::store(pa.wv.as_mut_slice(), &wv);
    true
}

/// A contact arm's share of the structured solve: with P_i (t×t, [`crate::contact`]) in
/// place of D_i⁻¹, `pa.w` = P_i G_i, `pa.wv` = P_i a_i, `kk` += G_iᵀ P_i G_i, `kv` += G_iᵀ P_i a_i.
fn contact_schur(
    pa: &mut PlantArm,
    p: &Matrix3<f64>,
    g: &DMatrix<f64>,
    r: usize,
    rhs: &DVector<f64>,
    kk: &mut DMatrix<f64>,
    kv: &mut DVector<f64>,
) -> bool {
    let (t, d) = pa.w.shape();
    for k in 0..t {
        let mut v = 0.0;
        for l in 0..t {
            v += p[(k, l)] * rhs[r + l];
        }
        pa.wv[k] = v;
        for c in 0..d {
            let mut v = 0.0;
            for l in 0..t {
                v += p[(k, l)] * g[(r + l, c)];
            }
            pa.w[(k, c)] = v;
        }
    }
    add_schur_block(pa, g, r, kk, kv);
    true
}

/// A soft finger's torque row of arm `pa` (row t of `pa.j`, `pa.jdq`; t = the point rows): the
/// tip's spin about the world normal `n_w` relative to the object's, nᵀ (ω_tip − ω0), whose time
/// derivative is nᵀ (J_ω q̈ + J̇_ω q̇ − ω̇0) + (ω0 × n)ᵀ (ω_tip − ω0).
fn spin_row(
    pa: &mut PlantArm,
    ws: &Workspace,
    n_w: &Vector3<f64>,
    omega0: &Vector3<f64>,
    qd: &[f64],
) {
    let t = pa.j.nrows() - 1;
    let mut w_tip = Vector3::zeros();
    for c in 0..qd.len() {
        let mut v = 0.0;
        for k in 0..3 {
            v += n_w[k] * ws.jacobian[(3 + k, c)];
            w_tip[k] += ws.jacobian[(3 + k, c)] * qd[c];
        }
        pa.j[(t, c)] = v;
    }
    let jdq = Vector3::new(ws.jdot_qdot[3], ws.jdot_qdot[4], ws.jdot_qdot[5]);
    pa.jdq[t] = n_w.dot(&jdq) + omega0.cross(n_w).dot(&(w_tip - omega0));
}

/// A soft finger's share of the structured solve ([`contact_schur`] with its torque row): G_i
/// gains the row (0, nᵀ) (the object's spin about n), a_i the row's right-hand side `spin_rhs`,
/// and P_i is 4×4.
#[allow(clippy::too_many_arguments)]
fn soft_contact_schur(
    pa: &mut PlantArm,
    p: &nalgebra::Matrix4<f64>,
    n_w: &Vector3<f64>,
    spin_rhs: f64,
    g: &DMatrix<f64>,
    r: usize,
    rhs: &DVector<f64>,
    kk: &mut DMatrix<f64>,
    kv: &mut DVector<f64>,
) {
    let d = pa.w.ncols();
    let g4 = |l: usize, c: usize| {
        if l < 3 {
            g[(r + l, c)]
        } else if c >= 3 {
            n_w[c - 3]
        } else {
            0.0
        }
    };
    let rhs4 = |l: usize| if l < 3 { rhs[r + l] } else { spin_rhs };
    for k in 0..4 {
        pa.wv[k] = (0..4).map(|l| p[(k, l)] * rhs4(l)).sum();
        for c in 0..d {
            pa.w[(k, c)] = (0..4).map(|l| p[(k, l)] * g4(l, c)).sum();
        }
    }
    for c in 0..d {
        for k in 0..4 {
            let gkc = g4(k, c);
            for j in 0..d {
                kk[(c, j)] += gkc * pa.w[(k, j)];
            }
            kv[c] += gkc * pa.wv[k];
        }
    }
}

/// Adds arm i's block of the Schur complement, G_iᵀ W G_i to `kk` and G_iᵀ W rhs_i to `kv`, from
/// `pa.w` = W G_i and `pa.wv` = W rhs_i, with W = D_i⁻¹ (runtime-sized arms) or a contact's P_i
/// (`inline(always)`, so that each caller's loop compiles as it did when written out there).
#[inline(always)]
fn add_schur_block(
    pa: &PlantArm,
    g: &DMatrix<f64>,
    r: usize,
    kk: &mut DMatrix<f64>,
    kv: &mut DVector<f64>,
) {
    let (t, d) = pa.w.shape();
    for c in 0..d {
        for k in 0..t {
            let gkc = g[(r + k, c)];
            for j in 0..d {
                kk[(c, j)] += gkc * pa.w[(k, j)];
            }
            kv[c] += gkc * pa.wv[k];
        }
    }
}

/// [`arm_schur_fixed`] for any sizes (runtime-sized loops; the factor of D_i goes to `pa.ld`, so
/// that `pa.tt` stays for the stacked fallback).
fn arm_schur_dynamic(
    pa: &mut PlantArm,
    g: &DMatrix<f64>,
    r: usize,
    rhs: &DVector<f64>,
    kk: &mut DMatrix<f64>,
    kv: &mut DVector<f64>,
) -> bool {
    let t = pa.w.nrows();
    pa.ld.copy_from(&pa.tt);
    if !linalg::cholesky_in_place(&mut pa.ld) {
        return false;
    }
    pa.w.copy_from(&g.rows(r, t));
    linalg::cholesky_solve_columns(&pa.ld, &mut pa.w);
    pa.wv.copy_from(&rhs.rows(r, t));
    linalg::cholesky_solve_vector(&pa.ld, &mut pa.wv);
    add_schur_block(pa, g, r, kk, kv);
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm(t: usize, n: usize, d: usize, seed: f64) -> PlantArm {
        let mut pa = PlantArm {
            j: DMatrix::zeros(t, n),
            l: DMatrix::zeros(n, n),
            y: DMatrix::zeros(n, t),
            tt: DMatrix::zeros(t, t),
            qdd_free: DVector::zeros(n),
            jdq: DVector::zeros(t),
            w: DMatrix::zeros(t, d),
            wv: DVector::zeros(t),
            ld: DMatrix::zeros(t, t),
            err: vec![0.0; t],
            target: Isometry3::identity(),
            stops: ArmStops::empty(n),
        };
        // A symmetric positive definite D_i.
        let a = DMatrix::from_fn(t, t, |i, j| ((i * 7 + j * 3) as f64 * seed).sin());
        pa.tt = &a * a.transpose() + DMatrix::identity(t, t) * 0.5;
        pa
    }

    /// The runtime-sized share of the structured solve equals the fixed-size one.
    #[test]
    fn dynamic_arm_schur_matches_the_fixed_size_one() {
        fn check<const T: usize, const D: usize>() {
            let nb = 2 * T + 1;
            let g = DMatrix::from_fn(nb, D, |i, j| ((i * 5 + j) as f64 * 0.37).cos());
            let rhs = DVector::from_fn(nb, |i, _| (i as f64 * 0.9).sin());
            let (mut a, mut b) = (arm(T, T + 1, D, 0.3), arm(T, T + 1, D, 0.3));
            let (mut k1, mut k2) = (SMatrix::<f64, D, D>::zeros(), DMatrix::zeros(D, D));
            let (mut v1, mut v2) = (SMatrix::<f64, D, 1>::zeros(), DVector::zeros(D));
            assert!(arm_schur_fixed::<T, D>(
                &mut a, &g, T, &rhs, &mut k1, &mut v1
            ));
            assert!(arm_schur_dynamic(&mut b, &g, T, &rhs, &mut k2, &mut v2));
            let k2 = fixed::load::<D, D>(k2.as_slice());
            let v2 = fixed::load::<D, 1>(v2.as_slice());
            assert!((k1 - k2).amax() < 1e-12 * k1.amax().max(1.0));
            assert!((v1 - v2).amax() < 1e-12 * v1.amax().max(1.0));
            assert!((&a.w - &b.w).amax() < 1e-12 * a.w.amax().max(1.0));
            assert!((&a.wv - &b.wv).amax() < 1e-12 * a.wv.amax().max(1.0));
            // The stacked fallback still finds D_i.
            assert_eq!(a.tt, b.tt);
        }
        check::<2, 3>();
        check::<3, 3>();
        check::<3, 6>();
        check::<6, 6>();
    }

    /// A D_i that is not positive definite is refused (the caller falls back to the stacked solve).
    #[test]
    fn a_singular_arm_block_is_refused() {
        let g = DMatrix::from_element(6, 3, 1.0);
        let rhs = DVector::zeros(6);
        let mut a = arm(3, 3, 3, 0.3);
        a.tt.fill(0.0);
        let (mut k, mut v) = (SMatrix::<f64, 3, 3>::zeros(), SMatrix::<f64, 3, 1>::zeros());
        assert!(!arm_schur_fixed::<3, 3>(
            &mut a, &g, 0, &rhs, &mut k, &mut v
        ));
        let (mut k, mut v) = (DMatrix::zeros(3, 3), DVector::zeros(3));
        assert!(!arm_schur_dynamic(&mut a, &g, 0, &rhs, &mut k, &mut v));
    }
}
