//! The cooperative system: m arms holding one object, its coupled object-space model (eqs. 16–17) and
//! the wrench distribution to joint torques.

use std::sync::Arc;

use coop_dynamics::{arm_terms, Chain, Workspace};
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, SMatrix, SVector, Vector3};

use crate::arm::ArmTaskModel;
use crate::assembly::{Assembly, IkOptions, IkReport};
use crate::error::{check_vector, SystemError};
use crate::grasp::{grasp_error, GraspSpec};
use crate::object::{Object, ObjectTerms};
use crate::pose::ObjectPose;
use coop_linalg::fixed;

mod qp_distribution;
pub use qp_distribution::{
    QpContact, QpDistributionOptions, QpDistributor, QpObjective, QpStepReport,
};

/// Null-space posture task of a redundant arm: `τ_posture = kp (q_posture − q) − kd q̇`, applied
/// through `(I − Jᵀ J̄ᵀ)` so that it does not disturb the grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct Posture {
    /// Preferred joint angles (n_i).
    pub q: Vec<f64>,
    /// Stiffness (N m / rad).
    pub kp: f64,
    /// Damping (N m s / rad).
    pub kd: f64,
}

/// Posture entries: none, or one per arm with q of the arm's length and finite gains.
fn check_postures(asm: &Assembly, posture: &[Option<Posture>]) -> Result<(), SystemError> {
    if posture.is_empty() {
        return Ok(());
    }
    if posture.len() != asm.arms.len() {
        return Err(SystemError::CountMismatch {
            what: "posture entries (one per arm)",
            got: posture.len(),
            expected: asm.arms.len(),
        });
    }
    for (i, p) in posture.iter().enumerate() {
        if let Some(p) = p {
            check_vector("posture.q", &p.q, asm.arms[i].dof)?;
            check_vector("posture gains", &[p.kp, p.kd], 2)?;
        }
    }
    Ok(())
}

/// Options of a [`CooperativeSystem`].
#[derive(Debug, Clone, PartialEq)]
pub struct SystemOptions {
    /// Gravity (world). Applied to the object and set on every arm's chain. Default `[0, 0, −9.81]`;
    /// the paper's planar case uses `[0, −9.8, 0]`.
    pub gravity: Vector3<f64>,
    /// An arm whose task Jacobian's smallest singular value is below this is reported as
    /// [`SystemError::SingularArm`]. Default 1e-3 (m/rad).
    pub singular_value_bound: f64,
    /// Internal-force set-point f_int (n̄ = Σ t_i, grasp-force coordinates); `None` = zero.
    pub internal_force: Option<Vec<f64>>,
    /// Load-sharing weight per arm (> 0; larger takes more load); `None` = equal.
    pub load_share: Option<Vec<f64>>,
    /// Posture task per arm (used for redundant arms only); empty = none.
    pub posture: Vec<Option<Posture>>,
    /// Add, in the null space of Gᵀ, the arms' own task-space dynamics predicted by the model, so that
    /// the internal force the plant sees equals f_int exactly (see [`CooperativeSystem::distribute`]).
    /// Default true.
    pub compensate_internal_force: bool,
    /// Form the matrices C_i and Ψ. Ψ v0, which is all the controllers use, is exact either way
    /// (from C_r q̇); without it the task-space C_i and Ψ are skipped and [`CoupledTerms::psi`] stays
    /// zero. Default true.
    pub psi_matrix: bool,
}

impl Default for SystemOptions {
    fn default() -> SystemOptions {
        SystemOptions {
            gravity: Vector3::new(0.0, 0.0, -9.81),
            singular_value_bound: 1e-3,
            internal_force: None,
            load_share: None,
            posture: Vec::new(),
            compensate_internal_force: true,
            psi_matrix: true,
        }
    }
}

/// The coupled object-space model at the last [`CooperativeSystem::update`] (eq. 16/17):
/// `Ω v̇0 + Ψ v0 + Γ = u − F_d`, `v̇0 = Ω⁻¹ u + Υ + Θ`.
#[derive(Debug, Clone)]
pub struct CoupledTerms {
    /// Object dimension d.
    pub dim: usize,
    /// G_grasp (n̄×d), ẋ = G_grasp v0 (the paper's J(x0)).
    pub grasp_jacobian: DMatrix<f64>,
    /// Ġ_grasp (n̄×d).
    pub grasp_jacobian_dot: DMatrix<f64>,
    /// Ġ_grasp v0 (n̄).
    pub gdot_v0: DVector<f64>,
    /// Ω = G_graspᵀ M G_grasp + M0 (d×d).
    pub omega: DMatrix<f64>,
    /// Ω⁻¹ (d×d).
    pub omega_inv: DMatrix<f64>,
    /// Ψ = G_graspᵀ (M Ġ_grasp + C G_grasp) + C0 (d×d) (redundant arms: see `ArmTaskModel::coriolis`);
    /// zero unless `SystemOptions::psi_matrix`.
    pub psi: DMatrix<f64>,
    /// Ψ v0 = G_graspᵀ (M Ġ_grasp v0 + C ẋ) + C0 v0 (d), exact from the actual joint velocities.
    pub psi_v0: DVector<f64>,
    /// Γ = G_graspᵀ g + g0 (d).
    pub gamma: DVector<f64>,
    /// Υ = −Ω⁻¹ (Ψ v0 + Γ) (d), eq. 17.
    pub upsilon: DVector<f64>,
    /// The object's own terms M0, C0, C0 v0, g0.
    pub object: ObjectTerms,
    /// Grasp position error `tip − grasp` per arm (n̄; 0 on a consistent state).
    pub grasp_position_error: DVector<f64>,
    /// Grasp velocity error `J q̇ − G_grasp v0` per arm (n̄; 0 on a consistent state).
    pub grasp_velocity_error: DVector<f64>,
}

/// Result of [`CooperativeSystem::distribute`].
#[derive(Debug, Clone)]
pub struct Distribution {
    /// (Gᵀ)⁺ (n̄×d), weighted by the load shares: `S G (Gᵀ S G)⁻¹`.
    pub pseudo_inverse: DMatrix<f64>,
    /// Stacked grasp forces f_ee (n̄): what each arm is to apply on the object at its grasp.
    pub grasp_forces: DVector<f64>,
    /// Their internal part `(I − (Gᵀ)⁺ Gᵀ) f_ee` (n̄).
    pub internal_force: DVector<f64>,
    /// Joint torques τ_i = J_iᵀ f_ee_i (+ null-space posture torque), flat (Σ n_i).
    pub joint_torques: DVector<f64>,
    /// The internal-force set-point f_int (n̄).
    pub internal_force_setpoint: DVector<f64>,
}

/// Accumulators of [`CooperativeSystem::coupled_fixed`].
struct Coupled<'a, const D: usize> {
    omega: &'a mut SMatrix<f64, D, D>,
    psi: &'a mut SMatrix<f64, D, D>,
    psi_v0: &'a mut SVector<f64, D>,
    gamma: &'a mut SVector<f64, D>,
    gsg: &'a mut SMatrix<f64, D, D>,
}

/// One arm's share of eq. 16 with its task size T and the object dimension D known at compile time:
/// Ω += Gᵢᵀ Mᵢ Gᵢ, Ψ += Gᵢᵀ (Mᵢ Ġᵢ + Cᵢ Gᵢ), Ψ v0 += Gᵢᵀ (Mᵢ Ġᵢ v0 + Cᵢ ẋᵢ), Γ += Gᵢᵀ gᵢ and
/// Gᵀ S G += wᵢ Gᵢᵀ Gᵢ, with Gᵢ the arm's rows (from `r`) of G_grasp.
#[inline(always)]
fn arm_block<const T: usize, const D: usize>(
    md: &CoupledTerms,
    am: &ArmTaskModel,
    r: usize,
    w: f64,
    psi_matrix: bool,
    acc: &mut Coupled<'_, D>,
) {
    let gi = fixed::load_rows::<T, D>(&md.grasp_jacobian, r);
    let mi = fixed::load::<T, T>(am.mass.as_slice());
    let mgi = mi * gi;
    *acc.omega += gi.tr_mul(&mgi);
    if psi_matrix {
        let gdi = fixed::load_rows::<T, D>(&md.grasp_jacobian_dot, r);
        let ci = fixed::load::<T, T>(am.coriolis.as_slice());
        *acc.psi += gi.tr_mul(&(mi * gdi + ci * gi));
    }
    let gdv = fixed::load::<T, 1>(&md.gdot_v0.as_slice()[r..r + T]);
    let bias = fixed::load::<T, 1>(am.bias.as_slice());
    let grav = fixed::load::<T, 1>(am.gravity.as_slice());
    *acc.psi_v0 += gi.tr_mul(&(mi * gdv + bias));
    *acc.gamma += gi.tr_mul(&grav);
    *acc.gsg += gi.tr_mul(&gi) * w;
}

/// Rows `r..r+T` of the weighted pseudo-inverse, `P_i = w G_i (Gᵀ S G)⁻¹`.
#[inline(always)]
fn pinv_block<const T: usize, const D: usize>(
    g: &DMatrix<f64>,
    p: &mut DMatrix<f64>,
    r: usize,
    w: f64,
    gsg_inv: &SMatrix<f64, D, D>,
) {
    let gi = fixed::load_rows::<T, D>(g, r);
    fixed::store_rows(p, r, &(gi * gsg_inv * w));
}

/// True for a rigid grasp of a spatial object, whose G_i is `[[1, A], [0, 1]]` and Ġ_i
/// `[[0, Ȧ], [0, 0]]` in 3×3 blocks (A = −[r×], see `grasp::attachment_jacobian`).
fn rigid_spatial(object: crate::ObjectSpace, grasp: crate::GraspKind) -> bool {
    object == crate::ObjectSpace::Spatial && grasp == crate::GraspKind::Rigid
}

/// [`arm_block`] for a rigid grasp of a spatial object (t = d = 6), using the block structure of
/// G_i and Ġ_i: with X G = [[X11, X11 A + X12], [X21, X21 A + X22]] and
/// Gᵀ Y = [[Y1], [Aᵀ Y1 + Y2]], about a quarter of the dense products' work.
#[inline(always)]
fn arm_block_rigid<const D: usize>(
    md: &CoupledTerms,
    am: &ArmTaskModel,
    r: usize,
    w: f64,
    psi_matrix: bool,
    acc: &mut Coupled<'_, D>,
) {
    let blk = |m: &DMatrix<f64>, i0: usize, j0: usize| Matrix3::from_fn(|i, j| m[(i0 + i, j0 + j)]);
    let add = |m: &mut SMatrix<f64, D, D>, i0: usize, j0: usize, b: &Matrix3<f64>| {
        for j in 0..3 {
            for i in 0..3 {
                m[(i0 + i, j0 + j)] += b[(i, j)];
            }
        }
    };
    let a = Matrix3::from_fn(|i, j| md.grasp_jacobian[(r + i, 3 + j)]);
    let at = a.transpose();
    let (m11, m12) = (blk(&am.mass, 0, 0), blk(&am.mass, 0, 3));
    let (m21, m22) = (blk(&am.mass, 3, 0), blk(&am.mass, 3, 3));
    // Ω += Gᵀ (M G)
    let y12 = m11 * a + m12;
    let y22 = m21 * a + m22;
    add(acc.omega, 0, 0, &m11);
    add(acc.omega, 0, 3, &y12);
    add(acc.omega, 3, 0, &(at * m11 + m21));
    add(acc.omega, 3, 3, &(at * y12 + y22));
    if psi_matrix {
        // Ψ += Gᵀ (M Ġ + C G)
        let ad = Matrix3::from_fn(|i, j| md.grasp_jacobian_dot[(r + i, 3 + j)]);
        let (c11, c12) = (blk(&am.coriolis, 0, 0), blk(&am.coriolis, 0, 3));
        let (c21, c22) = (blk(&am.coriolis, 3, 0), blk(&am.coriolis, 3, 3));
        let z12 = m11 * ad + c11 * a + c12;
        let z22 = m21 * ad + c21 * a + c22;
        add(acc.psi, 0, 0, &c11);
        add(acc.psi, 0, 3, &z12);
        add(acc.psi, 3, 0, &(at * c11 + c21));
        add(acc.psi, 3, 3, &(at * z12 + z22));
    }
    // Ψ v0 += Gᵀ (M Ġ v0 + C ẋ), Γ += Gᵀ g
    let mi = fixed::load::<6, 6>(am.mass.as_slice());
    let gdv = SVector::<f64, 6>::from_fn(|k, _| md.gdot_v0[r + k]);
    let vt = mi * gdv + fixed::load::<6, 1>(am.bias.as_slice());
    let top = |v: &SVector<f64, 6>| Vector3::new(v[0], v[1], v[2]);
    let bot = |v: &SVector<f64, 6>| Vector3::new(v[3], v[4], v[5]);
    let gv = fixed::load::<6, 1>(am.gravity.as_slice());
    let (pt, pb) = (top(&vt), at * top(&vt) + bot(&vt));
    let (gt, gb) = (top(&gv), at * top(&gv) + bot(&gv));
    for k in 0..3 {
        acc.psi_v0[k] += pt[k];
        acc.psi_v0[3 + k] += pb[k];
        acc.gamma[k] += gt[k];
        acc.gamma[3 + k] += gb[k];
    }
    // Gᵀ S G += w [[1, A], [Aᵀ, Aᵀ A + 1]]
    add(acc.gsg, 0, 0, &(Matrix3::identity() * w));
    add(acc.gsg, 0, 3, &(a * w));
    add(acc.gsg, 3, 0, &(at * w));
    add(acc.gsg, 3, 3, &((at * a + Matrix3::identity()) * w));
}

/// Arm i's scratch of an update and a distribution (sizes t = t_i task rows, n = n_i joints,
/// d object dimension), allocated by [`CooperativeSystem::new`].
#[derive(Debug, Clone)]
struct ArmData {
    /// A task-space vector (t): M_i ẍ_i (the compensated internal force), the null-space
    /// solve's scratch.
    vt: DVector<f64>,
    /// The posture torque `kp (q_posture − q) − kd q̇` (n), before its null-space projection.
    vn: DVector<f64>,
    /// Grasp position error `tip − grasp` (t).
    err: Vec<f64>,
    /// World pose of the arm's grasp frame at the last update.
    target: Isometry3<f64>,
}

/// What a [`CooperativeSystem`] computes (Pinocchio's `Data` beside its `Model`): every buffer an
/// update or a distribution writes, allocated once by [`CooperativeSystem::new`] (sizes: m arms,
/// Σ n_i joints, n̄ = Σ t_i grasp rows, d object dimension). The model part (assembly, options,
/// load shares) is not written by a step.
#[derive(Debug, Clone)]
struct SystemData {
    /// One coop-dynamics workspace per arm: J, J̇ q̇, M_r, C_r, g_r at the last update.
    ws: Vec<Workspace>,
    /// Task-space arm models at the last update (eqs. 9–10 as corrected in docs/paper.md).
    arm_models: Vec<ArmTaskModel>,
    /// The coupled model Ω, Ψ, Ψ v0, Γ, Ω⁻¹, Υ (eqs. 16–17) and G_grasp, Ġ_grasp v0.
    model: CoupledTerms,
    /// The last wrench distribution ((Gᵀ)⁺, grasp forces, joint torques, f_int).
    dist: Distribution,
    /// Per-arm scratch.
    arms: Vec<ArmData>,
    /// Joint angles of the last update (Σ n_i).
    q: DVector<f64>,
    /// Joint rates of the last update (Σ n_i).
    qd: DVector<f64>,
    /// Object velocity v0 of the last update (d).
    v0: DVector<f64>,
    /// Object pose x0 of the last update.
    x0: ObjectPose,
    /// A d-vector: Gᵀ w, Gᵀ f_ee, the predicted v̇0 = Ω⁻¹ u + Υ + Θ.
    work_d: DVector<f64>,
    /// The wrench being distributed (d): u, then u − Gᵀ w.
    wrench_d: DVector<f64>,
    /// An n̄-vector: G v0 (the velocity residual of an update), f_int + h (a distribution).
    work_nb: DVector<f64>,
    /// The grasp accelerations ẍ = G v̇0 + Ġ v0 the model predicts (n̄; the compensated
    /// internal force).
    accel_nb: DVector<f64>,
    /// Whether the last update succeeded (a distribution needs one).
    updated: bool,
    /// Per arm, whether it has let go of the object (a `release` grasp event): a released arm
    /// leaves eq. 16's sums, the pseudo-inverse and the distribution. All false (the
    /// start), [`Self::any_released`] false: the model of every arm, as without grasp events.
    released: Vec<bool>,
    /// Whether some arm is released.
    any_released: bool,
    /// Per arm, `object_T_grasp` of its grasp frame: the object's named frame at the start
    /// ([`crate::ArmSlot::named_frame`]); a re-grasp ([`CooperativeSystem::set_grasp_frame`])
    /// moves it. G_grasp, Ġ_grasp and the inverse kinematics use these.
    grasp_frames: Vec<Isometry3<f64>>,
}

/// m arms holding one object: updates the task-space arm models, G_grasp, Ġ_grasp v0, Ω, Ψ, Ψ v0, Γ,
/// Υ and distributes object wrenches to joint torques, all into storage allocated by [`Self::new`].
/// The model (assembly with its shared chains, options, load shares) and the data (what a step
/// writes: `SystemData`, documented field by field) are separate fields.
#[derive(Debug, Clone)]
pub struct CooperativeSystem {
    asm: Arc<Assembly>,
    options: SystemOptions,
    load_share: Vec<f64>,
    data: SystemData,
}

impl CooperativeSystem {
    /// Builds the system: `arms[i]` holds `grasps[i]` of `object`. Allocates all storage.
    ///
    /// Errors: unknown grasp name, a task space larger than the arm's joint count, grasps that do not
    /// determine the object's motion, option vectors of the wrong length or with impossible values.
    /// `arms` are owned chains or shared ones (`Arc<Chain>`, e.g. the same chains as a plant's).
    pub fn new<C: Into<Arc<Chain>>>(
        arms: Vec<C>,
        object: Object,
        grasps: Vec<GraspSpec>,
        options: SystemOptions,
    ) -> Result<CooperativeSystem, SystemError> {
        let asm = Assembly::new(arms, object, grasps, options.gravity)?;
        CooperativeSystem::from_assembly(Arc::new(asm), options)
    }

    /// Builds the system on an assembly that is shared (e.g. with a plant that has the same
    /// chains and object: [`crate::ConstrainedPlant::from_assembly`]); every chain's gravity must
    /// be `options.gravity` ([`Assembly::new`] sets it). Allocates the data; errors as
    /// [`Self::new`]'s option checks, and [`SystemError::InvalidOption`] for another gravity.
    pub fn from_assembly(
        asm: Arc<Assembly>,
        options: SystemOptions,
    ) -> Result<CooperativeSystem, SystemError> {
        if !asm.has_gravity(&options.gravity) {
            return Err(SystemError::InvalidOption {
                what: "gravity",
                message: "differs from the gravity the assembly's chains were built with".into(),
            });
        }
        let (m, nb, d, nq) = (asm.arms.len(), asm.total_task, asm.dim, asm.total_dof);
        if !(options.singular_value_bound >= 0.0 && options.singular_value_bound.is_finite()) {
            return Err(SystemError::InvalidOption {
                what: "singular_value_bound",
                message: format!(
                    "must be a finite number ≥ 0, got {}",
                    options.singular_value_bound
                ),
            });
        }
        let mut setpoint = DVector::zeros(nb);
        if let Some(f) = &options.internal_force {
            check_vector("internal_force", f, nb)?;
            setpoint.copy_from_slice(f);
        }
        let load_share = match &options.load_share {
            Some(w) => {
                check_vector("load_share", w, m)?;
                if let Some((index, &value)) = w.iter().enumerate().find(|(_, &v)| v <= 0.0) {
                    return Err(SystemError::InvalidOption {
                        what: "load_share",
                        message: format!("weight of arm {index} is {value}; weights must be > 0"),
                    });
                }
                w.clone()
            }
            None => vec![1.0; m],
        };
        check_postures(&asm, &options.posture)?;
        let ws: Vec<Workspace> = asm.arms.iter().map(|a| Workspace::new(&a.chain)).collect();
        let arm_models = asm
            .arms
            .iter()
            .map(|a| ArmTaskModel::new(a.dof, a.task_dim))
            .collect();
        let scratch = asm
            .arms
            .iter()
            .map(|a| ArmData {
                vt: DVector::zeros(a.task_dim),
                vn: DVector::zeros(a.dof),
                err: vec![0.0; a.task_dim],
                target: Isometry3::identity(),
            })
            .collect();
        let model = CoupledTerms {
            dim: d,
            grasp_jacobian: DMatrix::zeros(nb, d),
            grasp_jacobian_dot: DMatrix::zeros(nb, d),
            gdot_v0: DVector::zeros(nb),
            omega: DMatrix::zeros(d, d),
            omega_inv: DMatrix::zeros(d, d),
            psi: DMatrix::zeros(d, d),
            psi_v0: DVector::zeros(d),
            gamma: DVector::zeros(d),
            upsilon: DVector::zeros(d),
            object: ObjectTerms::new(d),
            grasp_position_error: DVector::zeros(nb),
            grasp_velocity_error: DVector::zeros(nb),
        };
        let dist = Distribution {
            pseudo_inverse: DMatrix::zeros(nb, d),
            grasp_forces: DVector::zeros(nb),
            internal_force: DVector::zeros(nb),
            joint_torques: DVector::zeros(nq),
            internal_force_setpoint: setpoint,
        };
        let x0 = match asm.object.kind {
            crate::ObjectSpace::Planar => ObjectPose::planar(0.0, 0.0, 0.0),
            crate::ObjectSpace::Spatial => ObjectPose::Spatial(nalgebra::Isometry3::identity()),
        };
        let grasp_frames = asm.named_frames();
        Ok(CooperativeSystem {
            asm,
            options,
            load_share,
            data: SystemData {
                ws,
                arm_models,
                model,
                dist,
                arms: scratch,
                q: DVector::zeros(nq),
                qd: DVector::zeros(nq),
                v0: DVector::zeros(d),
                x0,
                work_d: DVector::zeros(d),
                wrench_d: DVector::zeros(d),
                work_nb: DVector::zeros(nb),
                accel_nb: DVector::zeros(nb),
                updated: false,
                released: vec![false; m],
                any_released: false,
                grasp_frames,
            },
        })
    }

    /// Number of arms m.
    pub fn arm_count(&self) -> usize {
        self.asm.arms.len()
    }
    /// Object dimension d.
    pub fn object_dim(&self) -> usize {
        self.asm.dim
    }
    /// Σ n_i (length of the flat joint vectors).
    pub fn total_dof(&self) -> usize {
        self.asm.total_dof
    }
    /// n̄ = Σ t_i (rows of G_grasp).
    pub fn total_task_dim(&self) -> usize {
        self.asm.total_task
    }
    /// The validated arms, object and grasps (joint and row offsets per arm).
    pub fn assembly(&self) -> &Assembly {
        &self.asm
    }
    /// The assembly as it is shared ([`Self::from_assembly`], e.g. to build a plant on it).
    pub fn shared_assembly(&self) -> &Arc<Assembly> {
        &self.asm
    }
    /// Per arm, `object_T_grasp` of its grasp frame now (the object's named frame unless a
    /// re-grasp moved it: [`Self::set_grasp_frame`]).
    pub fn grasp_frames(&self) -> &[Isometry3<f64>] {
        &self.data.grasp_frames
    }
    /// The object.
    pub fn object(&self) -> &Object {
        &self.asm.object
    }
    /// The options.
    pub fn options(&self) -> &SystemOptions {
        &self.options
    }
    /// Task-space model of arm `i` at the last update.
    pub fn arm_model(&self, i: usize) -> &ArmTaskModel {
        &self.data.arm_models[i]
    }
    /// Dynamics workspace of arm `i` at the last update (tip pose, joint-space terms; the per-body
    /// poses only after [`Self::update_body_poses`]).
    pub fn workspace(&self, i: usize) -> &Workspace {
        &self.data.ws[i]
    }

    /// Forward kinematics of every arm at the last update's joint angles, so that
    /// `workspace(i).body_poses` is current (for logging and drawing; `update` skips the per-body
    /// poses, which its models do not need). Errors: [`SystemError::NotUpdated`] before a
    /// successful update.
    pub fn update_body_poses(&mut self) -> Result<(), SystemError> {
        if !self.data.updated {
            return Err(SystemError::NotUpdated);
        }
        for (i, a) in self.asm.arms.iter().enumerate() {
            let qi = &self.data.q.as_slice()[a.joint_offset..a.joint_offset + a.dof];
            coop_dynamics::forward_kinematics(&a.chain, &mut self.data.ws[i], qi)
                .map_err(|source| SystemError::Dynamics { arm: i, source })?;
        }
        Ok(())
    }
    /// The coupled object-space model at the last update.
    pub fn model(&self) -> &CoupledTerms {
        &self.data.model
    }
    /// The last wrench distribution.
    pub fn distribution(&self) -> &Distribution {
        &self.data.dist
    }

    /// Sets the posture tasks (`SystemOptions::posture`: empty, or one entry per arm), validated as
    /// in [`Self::new`]; e.g. once the start configuration that a posture defaults to is known.
    pub fn set_posture(&mut self, posture: Vec<Option<Posture>>) -> Result<(), SystemError> {
        check_postures(&self.asm, &posture)?;
        self.options.posture = posture;
        Ok(())
    }

    /// Sets the internal-force set-point f_int (n̄).
    pub fn set_internal_force(&mut self, f_int: &[f64]) -> Result<(), SystemError> {
        check_vector("internal_force", f_int, self.asm.total_task)?;
        self.data
            .dist
            .internal_force_setpoint
            .copy_from_slice(f_int);
        Ok(())
    }

    /// Whether arm `i` holds the object (not released by [`Self::set_holding`]); false for an
    /// index out of range.
    pub fn holds(&self, i: usize) -> bool {
        self.data.released.get(i).is_some_and(|r| !r)
    }

    /// Lets arm `i` go (`holding = false`) or makes it hold again: a grasp event at run time.
    /// A released arm leaves the coupled model (eq. 16's sums run over the holding arms), the
    /// weighted pseudo-inverse and the wrench distribution (its grasp forces, internal force and
    /// distributed torques are 0; [`Self::free_arm_torques`] drives it); its task-space model is
    /// still evaluated by [`Self::update`]. Errors: an index out of range; a holding set whose
    /// grasp map loses rank d (checked by the next update's Gᵀ S G factorisation, which then
    /// fails, and here up front: [`SystemError::GraspRankDeficient`]). Allocates only for the
    /// rank check (at the event, not per step).
    pub fn set_holding(&mut self, i: usize, holding: bool) -> Result<(), SystemError> {
        let m = self.asm.arms.len();
        if i >= m {
            return Err(SystemError::CountMismatch {
                what: "arm index (arms in the system)",
                got: i,
                expected: m,
            });
        }
        let mut mask: Vec<bool> = self.data.released.iter().map(|r| !r).collect();
        mask[i] = holding;
        if !self.asm.holding_rank_ok(&self.data.grasp_frames, &mask) {
            return Err(SystemError::GraspRankDeficient {
                rows: self.asm.total_task,
                cols: self.asm.dim,
                rank: 0,
            });
        }
        self.data.released[i] = !holding;
        self.data.any_released = self.data.released.iter().any(|&r| r);
        self.data.updated = false;
        Ok(())
    }

    /// Sets arm `arm`'s grasp frame on the object (`object_T_grasp`), e.g. where a grasp re-forms
    /// at run time ([`Assembly::tip_in_object`]). Errors: an index out of range, a non-finite
    /// frame.
    pub fn set_grasp_frame(
        &mut self,
        arm: usize,
        frame: &Isometry3<f64>,
    ) -> Result<(), SystemError> {
        let m = self.asm.arms.len();
        let Some(slot) = self.data.grasp_frames.get_mut(arm) else {
            return Err(SystemError::CountMismatch {
                what: "arm index (arms in the system)",
                got: arm,
                expected: m,
            });
        };
        crate::assembly::check_frame(frame)?;
        *slot = *frame;
        self.data.updated = false;
        Ok(())
    }

    /// The pose of arm `i`'s tip in the object frame at joints `q_arm` and object pose `x0`
    /// ([`Assembly::tip_in_object`], with this model's chain and workspace).
    pub fn tip_in_object(
        &mut self,
        i: usize,
        q_arm: &[f64],
        x0: &ObjectPose,
        keep_rotation: &nalgebra::UnitQuaternion<f64>,
    ) -> Result<Isometry3<f64>, SystemError> {
        let ws = arm_workspace(&mut self.data.ws, i)?;
        self.asm.tip_in_object(i, ws, q_arm, x0, keep_rotation)
    }

    /// Operational-space torques of a released arm `i` for the task acceleration `accel` (t_i,
    /// the arm's task coordinates, e.g. a tracking law's): `τ_i = J_iᵀ (M_i ẍ* + C_i ẋ_i + g_i)`
    /// (eqs. 9–10's task-space model at the last update), plus the null-space posture torque of a
    /// redundant arm as [`Self::distribute`] adds it, into `tau` (n_i). Allocation-free.
    /// Errors: [`SystemError::NotUpdated`], bad lengths or index.
    pub fn free_arm_torques(
        &mut self,
        i: usize,
        accel: &[f64],
        tau: &mut [f64],
    ) -> Result<(), SystemError> {
        if !self.data.updated {
            return Err(SystemError::NotUpdated);
        }
        let a = self.asm.arm(i)?;
        check_len("free-arm acceleration", accel.len(), a.task_dim)?;
        check_len("free-arm torques", tau.len(), a.dof)?;
        let (t, n, o) = (a.task_dim, a.dof, a.joint_offset);
        let am = &self.data.arm_models[i];
        let s = &mut self.data.arms[i];
        for k in 0..t {
            let mut f = am.bias[k] + am.gravity[k];
            for c in 0..t {
                f += am.mass[(k, c)] * accel[c];
            }
            s.vt[k] = f;
        }
        // τ = Jᵀ f into the arm's rows of the distribution's torques (0 for a released arm
        // otherwise), then out.
        let mut rows = self.data.dist.joint_torques.rows_mut(o, n);
        rows.gemv_tr(1.0, &am.jacobian, &s.vt, 0.0);
        if am.redundant {
            if let Some(Some(p)) = self.options.posture.get(i) {
                for k in 0..n {
                    s.vn[k] = p.kp * (p.q[k] - self.data.q[o + k]) - p.kd * self.data.qd[o + k];
                }
                am.add_null_space_torque(&s.vn, &mut s.vt, &mut rows);
            }
        }
        tau.copy_from_slice(rows.as_slice());
        Ok(())
    }

    /// Evaluates every model term at the state: flat joint angles `q` and rates `qd` (Σ n_i, arm by
    /// arm), object pose `x0` and velocity `v0` (d). Allocation-free.
    ///
    /// The coupled model assumes a consistent state (tips on the grasps, J q̇ = G v0); the residuals are
    /// reported in [`CoupledTerms::grasp_position_error`] and `grasp_velocity_error`.
    pub fn update(
        &mut self,
        q: &[f64],
        qd: &[f64],
        x0: &ObjectPose,
        v0: &[f64],
    ) -> Result<(), SystemError> {
        self.data.updated = false;
        self.asm.check_state(q, qd, x0, v0)?;
        self.data.q.copy_from_slice(q);
        self.data.qd.copy_from_slice(qd);
        self.data.v0.copy_from_slice(v0);
        self.data.x0 = *x0;
        let bound = self.options.singular_value_bound;
        let psi_matrix = self.options.psi_matrix;
        let kind = self.asm.object.kind;
        // Arms: joint-space terms, then task space.
        for (i, a) in self.asm.arms.iter().enumerate() {
            let qi = &q[a.joint_offset..a.joint_offset + a.dof];
            let qdi = &qd[a.joint_offset..a.joint_offset + a.dof];
            let ws = &mut self.data.ws[i];
            let e = |source| SystemError::Dynamics { arm: i, source };
            // One pass: J, J̇, J̇q̇, M_r, C_r, g_r (forward kinematics once).
            arm_terms(&a.chain, ws, qi, qdi).map_err(e)?;
            let am = &mut self.data.arm_models[i];
            am.load_jacobian(ws, a.rows, i, bound)?;
            am.compute(ws, qdi, psi_matrix, i, bound)?;
        }
        // Object and grasp kinematics.
        let md = &mut self.data.model;
        self.asm
            .object
            .dynamics(x0, &self.data.v0, &self.options.gravity, &mut md.object);
        let scratch = &mut self.data.arms;
        self.asm.grasp_kinematics(
            &self.data.grasp_frames,
            x0,
            &self.data.v0,
            &mut md.grasp_jacobian,
            &mut md.grasp_jacobian_dot,
            |i, pose| scratch[i].target = *pose,
        );
        md.grasp_jacobian_dot.mul_to(&self.data.v0, &mut md.gdot_v0);
        // Consistency residuals.
        md.grasp_jacobian
            .mul_to(&self.data.v0, &mut self.data.work_nb);
        for (i, a) in self.asm.arms.iter().enumerate() {
            let s = &mut self.data.arms[i];
            let target = s.target;
            grasp_error(
                kind,
                a.grasp.kind,
                &self.data.ws[i].tip_pose,
                &target,
                &mut s.err,
            );
            let xd = self.data.arm_models[i].velocity.as_slice();
            let o = a.task_offset;
            let t = a.task_dim;
            md.grasp_position_error.as_mut_slice()[o..o + t].copy_from_slice(&s.err[..t]);
            let ve = &mut md.grasp_velocity_error.as_mut_slice()[o..o + t];
            for ((e, x), g) in ve
                .iter_mut()
                .zip(xd)
                .zip(&self.data.work_nb.as_slice()[o..o + t])
            {
                *e = x - g;
            }
        }
        if self.data.any_released {
            // A released arm holds no grasp: no residuals.
            for (a, &r) in self.asm.arms.iter().zip(&self.data.released) {
                if r {
                    let (o, t) = (a.task_offset, a.task_dim);
                    md.grasp_position_error.rows_mut(o, t).fill(0.0);
                    md.grasp_velocity_error.rows_mut(o, t).fill(0.0);
                }
            }
        }
        // Ω, Ψ, Ψ v0, Γ (eq. 16), Ω⁻¹, Υ (eq. 17) and (Gᵀ)⁺, with the sizes known at compile
        // time: the object dimension is 3 or 6 and every task size 2, 3 or 6
        // (`grasp::task_dimension`), so no runtime-sized path is needed.
        match self.asm.dim {
            3 => self.coupled_fixed::<3>(psi_matrix)?,
            _ => self.coupled_fixed::<6>(psi_matrix)?,
        }
        self.data.updated = true;
        Ok(())
    }

    /// Why Gᵀ S G did not factor: an object position so large that the grasp offsets (computed
    /// from world positions) vanish in rounding — a diverged state — or a singular matrix.
    fn gsg_failure(&self) -> SystemError {
        let position = self.data.x0.to_isometry().translation.vector.norm();
        let offset = self
            .data
            .grasp_frames
            .iter()
            .map(|f| f.translation.vector.norm())
            .fold(0.0, f64::max);
        if position * 1e-8 > offset {
            SystemError::PositionOutOfRange { position, offset }
        } else {
            SystemError::SingularMatrix { what: "Gᵀ S G" }
        }
    }

    /// Ω, Ψ, Ψ v0, Γ, Ω⁻¹, Υ and (Gᵀ)⁺ from the arm models and G, Ġ v0, for an object of dimension
    /// D and arms with task sizes 2, 3 or 6 (all known at compile time): eq. 16's arm block is
    /// [`arm_block`], once for every (T, D), and [`arm_block_rigid`] for a rigid grasp of a
    /// spatial object, the same sums with G_i's block structure used.
    fn coupled_fixed<const D: usize>(&mut self, psi_matrix: bool) -> Result<(), SystemError> {
        let md = &mut self.data.model;
        let ob = &md.object;
        let mut omega = fixed::load::<D, D>(ob.m0.as_slice());
        let mut psi = if psi_matrix {
            fixed::load::<D, D>(ob.c0.as_slice())
        } else {
            SMatrix::<f64, D, D>::zeros()
        };
        let mut psi_v0 = fixed::load::<D, 1>(ob.c0_v0.as_slice());
        let mut gamma = fixed::load::<D, 1>(ob.g0.as_slice());
        let mut gsg = SMatrix::<f64, D, D>::zeros();
        let mut acc = Coupled {
            omega: &mut omega,
            psi: &mut psi,
            psi_v0: &mut psi_v0,
            gamma: &mut gamma,
            gsg: &mut gsg,
        };
        for (i, a) in self.asm.arms.iter().enumerate() {
            if self.data.released[i] {
                continue; // eq. 16's sums run over the holding arms
            }
            let am = &self.data.arm_models[i];
            let w = self.load_share[i];
            let r = a.task_offset;
            match a.task_dim {
                6 if D == 6 && rigid_spatial(self.asm.object.kind, a.grasp.kind) => {
                    arm_block_rigid(md, am, r, w, psi_matrix, &mut acc)
                }
                2 => arm_block::<2, D>(md, am, r, w, psi_matrix, &mut acc),
                3 => arm_block::<3, D>(md, am, r, w, psi_matrix, &mut acc),
                _ => arm_block::<6, D>(md, am, r, w, psi_matrix, &mut acc),
            }
        }
        fixed::store(md.omega.as_mut_slice(), &omega);
        fixed::store(md.psi.as_mut_slice(), &psi);
        fixed::store(md.psi_v0.as_mut_slice(), &psi_v0);
        fixed::store(md.gamma.as_mut_slice(), &gamma);
        // Ω⁻¹ and Υ = −Ω⁻¹ (Ψ v0 + Γ) (eq. 17). LU: the paper's object model makes Ω non-symmetric.
        let mut lu = omega;
        let mut piv = [0usize; D];
        if !fixed::lu(&mut lu, &mut piv) {
            return Err(SystemError::SingularMatrix { what: "Ω" });
        }
        let mut omega_inv = SMatrix::<f64, D, D>::identity();
        fixed::lu_solve(&lu, &piv, &mut omega_inv);
        let upsilon = -(omega_inv * (psi_v0 + gamma));
        fixed::store(md.omega_inv.as_mut_slice(), &omega_inv);
        fixed::store(md.upsilon.as_mut_slice(), &upsilon);
        // Weighted pseudo-inverse (Gᵀ)⁺ = S G (Gᵀ S G)⁻¹, block by block.
        if !fixed::cholesky(&mut gsg) {
            return Err(self.gsg_failure());
        }
        let gsg_inv = fixed::cholesky_inverse(&gsg);
        let p = &mut self.data.dist.pseudo_inverse;
        for (i, a) in self.asm.arms.iter().enumerate() {
            if self.data.released[i] {
                p.rows_mut(a.task_offset, a.task_dim).fill(0.0);
                continue;
            }
            let w = self.load_share[i];
            if D == 6 && rigid_spatial(self.asm.object.kind, a.grasp.kind) {
                // G_i = [[1, A], [0, 1]]: P_i = w [[X_top + A X_bot], [X_bot]], X = (Gᵀ S G)⁻¹.
                let r = a.task_offset;
                let am = Matrix3::from_fn(|k, c| md.grasp_jacobian[(r + k, 3 + c)]);
                for c in 0..D {
                    let bot = Vector3::new(gsg_inv[(3, c)], gsg_inv[(4, c)], gsg_inv[(5, c)]);
                    let top =
                        Vector3::new(gsg_inv[(0, c)], gsg_inv[(1, c)], gsg_inv[(2, c)]) + am * bot;
                    for k in 0..3 {
                        p[(r + k, c)] = w * top[k];
                        p[(r + 3 + k, c)] = w * bot[k];
                    }
                }
                continue;
            }
            // P_i = w G_i (Gᵀ S G)⁻¹
            let r = a.task_offset;
            match a.task_dim {
                2 => pinv_block::<2, D>(&md.grasp_jacobian, p, r, w, &gsg_inv),
                3 => pinv_block::<3, D>(&md.grasp_jacobian, p, r, w, &gsg_inv),
                _ => pinv_block::<6, D>(&md.grasp_jacobian, p, r, w, &gsg_inv),
            }
        }
        Ok(())
    }

    /// Wrench distribution: object wrench `u` (d) → grasp forces → joint torques, at the state of the
    /// last update. Allocation-free.
    ///
    /// `f_ee = (Gᵀ)⁺ u + (I − (Gᵀ)⁺ Gᵀ) (f_int + h)`, `τ_i = J_iᵀ f_ee,i + (I − J_iᵀ J̄_iᵀ) τ_posture,i`.
    /// Gᵀ f_ee = u whatever h, so the object sees `u` as in eq. 16. With
    /// `compensate_internal_force`, h = M (G v̇0 + Ġ v0) + C ẋ + g is the arms' own task-space dynamics
    /// at the object acceleration the model predicts, `v̇0 = Ω⁻¹ u + Υ + Θ`, with `theta` the caller's
    /// Θ (e.g. the observer's estimate; `None` = 0); then the internal part of the grasp forces the arms
    /// actually exert on the object equals `(I − (Gᵀ)⁺ Gᵀ) f_int` exactly (when Θ is right). Without
    /// it, h = 0 and the arms' own inertia, Coriolis and gravity forces add an internal force.
    pub fn distribute(
        &mut self,
        u: &[f64],
        theta: Option<&[f64]>,
    ) -> Result<&Distribution, SystemError> {
        self.check_distribution_inputs(u, theta)?;
        self.internal_target(u, theta);
        let md = &self.data.model;
        let dist = &mut self.data.dist;
        // f_ee = P u + N w with N w = w − P (Gᵀ w): no n̄×n̄ matrix is formed.
        self.data
            .work_d
            .gemv_tr(1.0, &md.grasp_jacobian, &self.data.work_nb, 0.0); // Gᵀ w
        self.data.wrench_d -= &self.data.work_d; // u − Gᵀ w
        dist.grasp_forces.copy_from(&self.data.work_nb);
        dist.grasp_forces
            .gemv(1.0, &dist.pseudo_inverse, &self.data.wrench_d, 1.0);
        internal_part(dist, &md.grasp_jacobian, &mut self.data.work_d);
        self.arm_torques(None);
        Ok(&self.data.dist)
    }

    /// The per-arm torque map of the distribution into `joint_torques`:
    /// `τ_i = J_iᵀ f_i + (I − J_iᵀ J̄_iᵀ) τ_posture,i`, `τ_posture,i = kp (q_posture − q) − kd q̇`
    /// (redundant arms with a posture task), with f the stacked task-space forces `force` (n̄), or
    /// the distribution's `grasp_forces` when None.
    pub(crate) fn arm_torques(&mut self, force: Option<&DVector<f64>>) {
        let Distribution {
            grasp_forces,
            joint_torques,
            ..
        } = &mut self.data.dist;
        let force = force.unwrap_or(grasp_forces);
        for (i, a) in self.asm.arms.iter().enumerate() {
            let (r, t, o, n) = (a.task_offset, a.task_dim, a.joint_offset, a.dof);
            if self.data.released[i] {
                joint_torques.rows_mut(o, n).fill(0.0);
                continue;
            }
            let am = &self.data.arm_models[i];
            let mut tau = joint_torques.rows_mut(o, n);
            tau.gemv_tr(1.0, &am.jacobian, &force.rows(r, t), 0.0);
            if am.redundant {
                if let Some(Some(p)) = self.options.posture.get(i) {
                    let s = &mut self.data.arms[i];
                    for k in 0..n {
                        s.vn[k] = p.kp * (p.q[k] - self.data.q[o + k]) - p.kd * self.data.qd[o + k];
                    }
                    am.add_null_space_torque(&s.vn, &mut s.vt, &mut tau);
                }
            }
        }
    }

    /// What [`Self::distribute`] and [`Self::distribute_qp`] check first: the model is updated, `u`
    /// and `theta` are finite d-vectors.
    pub(crate) fn check_distribution_inputs(
        &self,
        u: &[f64],
        theta: Option<&[f64]>,
    ) -> Result<(), SystemError> {
        if !self.data.updated {
            return Err(SystemError::NotUpdated);
        }
        let d = self.asm.dim;
        check_vector("u", u, d)?;
        if let Some(th) = theta {
            check_vector("theta", th, d)?;
        }
        Ok(())
    }

    /// `vd2 = u` and `vnb = f_int + h` for [`Self::distribute`] (h: the arms' own task-space
    /// dynamics at the predicted object acceleration, or 0 without `compensate_internal_force`).
    fn internal_target(&mut self, u: &[f64], theta: Option<&[f64]>) {
        let d = self.asm.dim;
        let md = &self.data.model;
        let dist = &self.data.dist;
        for k in 0..d {
            self.data.wrench_d[k] = u[k];
        }
        // h (or 0) + f_int into vnb.
        self.data.work_nb.copy_from(&dist.internal_force_setpoint);
        if self.options.compensate_internal_force {
            // v̇0 = Ω⁻¹ u + Υ + Θ
            self.data.work_d.copy_from(&md.upsilon);
            self.data
                .work_d
                .gemv(1.0, &md.omega_inv, &self.data.wrench_d, 1.0);
            if let Some(th) = theta {
                for k in 0..d {
                    self.data.work_d[k] += th[k];
                }
            }
            // ẍ = G v̇0 + Ġ v0
            self.data.accel_nb.copy_from(&md.gdot_v0);
            self.data
                .accel_nb
                .gemv(1.0, &md.grasp_jacobian, &self.data.work_d, 1.0);
            for (i, a) in self.asm.arms.iter().enumerate() {
                let (r, t) = (a.task_offset, a.task_dim);
                let am = &self.data.arm_models[i];
                let s = &mut self.data.arms[i];
                s.vt.gemv(1.0, &am.mass, &self.data.accel_nb.rows(r, t), 0.0);
                for k in 0..t {
                    self.data.work_nb[r + k] += s.vt[k] + am.bias[k] + am.gravity[k];
                }
            }
        }
        if self.data.any_released {
            // A released arm takes no share of the wrench and no internal force.
            for (a, &r) in self.asm.arms.iter().zip(&self.data.released) {
                if r {
                    self.data
                        .work_nb
                        .rows_mut(a.task_offset, a.task_dim)
                        .fill(0.0);
                }
            }
        }
    }

    /// The projector onto internal forces `I − (Gᵀ)⁺ Gᵀ` (n̄×n̄) at the last update. Allocates;
    /// `distribute` applies it without forming it.
    pub fn internal_projector(&self) -> DMatrix<f64> {
        let nb = self.asm.total_task;
        DMatrix::identity(nb, nb)
            - &self.data.dist.pseudo_inverse * self.data.model.grasp_jacobian.transpose()
    }

    /// Θ = −Ω⁻¹ F_d (eq. 17 as corrected) for an environment force `f_d` (d), into `out`.
    pub fn disturbance_term(&self, f_d: &[f64], out: &mut DVector<f64>) -> Result<(), SystemError> {
        check_vector("f_d", f_d, self.asm.dim)?;
        let f = nalgebra::DVectorView::from_slice(f_d, self.asm.dim);
        out.gemv(-1.0, &self.data.model.omega_inv, &f, 0.0);
        Ok(())
    }

    /// The lumped disturbance `Θ = v̇0 − (Ω⁻¹ u + Υ)` (eq. 17: what the observer estimates) that
    /// an object acceleration `vd0` under the wrench `u` reveals against this model at the last
    /// update, into `out` (all d).
    pub fn lumped_disturbance(
        &self,
        vd0: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        let d = self.asm.dim;
        check_len("vd0", vd0.len(), d)?;
        check_len("u", u.len(), d)?;
        check_len("lumped disturbance output", out.len(), d)?;
        let md = &self.data.model;
        for i in 0..d {
            let mut a = md.upsilon[i];
            for j in 0..d {
                a += md.omega_inv[(i, j)] * u[j];
            }
            out[i] = vd0[i] - a;
        }
        Ok(())
    }

    /// The internal part `λ − (Gᵀ)⁺ Gᵀ λ` of grasp forces `λ` (n̄) into `out` (n̄), with the
    /// load-share weighted pseudo-inverse of the last [`Self::distribute`] and G_grasp of the last
    /// update (the projector of [`Self::internal_projector`], applied without forming it); returns
    /// its Euclidean norm.
    pub fn internal_part(&self, grasp_forces: &[f64], out: &mut [f64]) -> Result<f64, SystemError> {
        let (nb, d) = (self.asm.total_task, self.asm.dim);
        check_len("grasp forces", grasp_forces.len(), nb)?;
        check_len("internal force output", out.len(), nb)?;
        let (pinv, gm) = (
            &self.data.dist.pseudo_inverse,
            &self.data.model.grasp_jacobian,
        );
        let mut gtl = [0.0; 6];
        for j in 0..d {
            let mut v = 0.0;
            for r in 0..nb {
                v += gm[(r, j)] * grasp_forces[r];
            }
            gtl[j] = v;
        }
        let mut norm2 = 0.0f64;
        for r in 0..nb {
            let mut v = grasp_forces[r];
            for j in 0..d {
                v -= pinv[(r, j)] * gtl[j];
            }
            out[r] = v;
            norm2 += v * v;
        }
        Ok(norm2.sqrt())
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

    /// [`Self::place_arms`] with explicit options.
    pub fn place_arms_with(
        &mut self,
        x0: &ObjectPose,
        q_guess: &[f64],
        opts: &IkOptions,
    ) -> Result<Vec<f64>, SystemError> {
        self.asm.inverse_kinematics(
            &self.data.grasp_frames,
            &mut self.data.ws,
            x0,
            q_guess,
            opts,
        )
    }

    /// Inverse kinematics of arm `i` alone onto its grasp for object pose `x0`
    /// ([`Assembly::arm_inverse_kinematics`]): `q_arm` is the start and holds the best joints found,
    /// also when the grasp is out of reach.
    pub fn place_arm(
        &mut self,
        i: usize,
        x0: &ObjectPose,
        q_arm: &mut [f64],
        opts: &IkOptions,
    ) -> Result<IkReport, SystemError> {
        let ws = arm_workspace(&mut self.data.ws, i)?;
        let frame = &self.data.grasp_frames[i];
        self.asm
            .arm_inverse_kinematics(i, frame, ws, x0, q_arm, opts)
    }

    /// [`Self::place_arm`] ending inside the arm's URDF position limits
    /// ([`Assembly::arm_inverse_kinematics_in_limits`]: whole-turn wrapping, then more start
    /// guesses).
    pub fn place_arm_in_limits(
        &mut self,
        i: usize,
        x0: &ObjectPose,
        q_arm: &mut [f64],
        opts: &IkOptions,
    ) -> Result<IkReport, SystemError> {
        let ws = arm_workspace(&mut self.data.ws, i)?;
        let frame = &self.data.grasp_frames[i];
        self.asm
            .arm_inverse_kinematics_in_limits(i, frame, ws, x0, q_arm, opts)
    }

    /// Exact smallest singular value of arm `i`'s task Jacobian at its joints `q_arm`
    /// ([`Assembly::task_sigma_min`]), the quantity the singularity bound is compared with.
    pub fn task_sigma_min(&mut self, i: usize, q_arm: &[f64]) -> Result<f64, SystemError> {
        let ws = arm_workspace(&mut self.data.ws, i)?;
        self.asm.task_sigma_min(i, ws, q_arm)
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

/// Arm `i`'s workspace, or [`SystemError::CountMismatch`] for an index out of range.
fn arm_workspace(ws: &mut [Workspace], i: usize) -> Result<&mut Workspace, SystemError> {
    let m = ws.len();
    ws.get_mut(i).ok_or(SystemError::CountMismatch {
        what: "arm index (arms in the system)",
        got: i,
        expected: m,
    })
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), SystemError> {
    Ok(coop_linalg::check_len(what, got, expected)?)
}

/// The internal part of the grasp forces, `N f_ee = f_ee − (Gᵀ)⁺ (Gᵀ f_ee)`, into
/// `dist.internal_force` (`work_d`, d: scratch for Gᵀ f_ee).
fn internal_part(
    dist: &mut Distribution,
    grasp_jacobian: &DMatrix<f64>,
    work_d: &mut DVector<f64>,
) {
    work_d.gemv_tr(1.0, grasp_jacobian, &dist.grasp_forces, 0.0);
    dist.internal_force.copy_from(&dist.grasp_forces);
    dist.internal_force
        .gemv(-1.0, &dist.pseudo_inverse, work_d, 1.0);
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    fn repo() -> std::path::PathBuf {
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
    }

    fn paper_pair() -> (CooperativeSystem, ObjectPose, Vec<f64>) {
        let urdf = repo().join("robots/two_link.urdf");
        let chain = |x: f64| {
            let mut c = Chain::from_urdf_file(&urdf, "base_link", "tool").unwrap();
            c.set_base_pose(Isometry3::translation(x, 0.0, 0.0));
            c
        };
        let object = Object::from_toml_file(repo().join("objects/paper_bar.toml")).unwrap();
        let sys = CooperativeSystem::new(
            vec![chain(-0.25), chain(0.25)],
            object,
            vec![GraspSpec::point("left"), GraspSpec::point("right")],
            SystemOptions {
                gravity: Vector3::new(0.0, -9.81, 0.0),
                load_share: Some(vec![1.0, 2.5]),
                ..SystemOptions::default()
            },
        )
        .unwrap();
        (
            sys,
            ObjectPose::planar(0.01, 0.36, 0.1),
            vec![0.6, 1.2, 2.5, -1.2],
        )
    }

    fn panda_pair() -> (CooperativeSystem, ObjectPose, Vec<f64>) {
        let urdf = repo().join("robots/panda.urdf");
        let chain = |x: f64, yaw: f64| {
            let mut c = Chain::from_urdf_file(&urdf, "panda_link0", "panda_hand").unwrap();
            c.set_base_pose(Isometry3::from_parts(
                Translation3::new(x, 0.0, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ));
            c
        };
        let object = Object::from_toml_file(repo().join("objects/box.toml")).unwrap();
        let sys = CooperativeSystem::new(
            vec![chain(-0.65, 0.0), chain(0.65, std::f64::consts::PI)],
            object,
            vec![GraspSpec::rigid("left"), GraspSpec::rigid("right")],
            SystemOptions {
                load_share: Some(vec![0.7, 1.3]),
                ..SystemOptions::default()
            },
        )
        .unwrap();
        let q1 = [0.0, 0.3, 0.0, -1.8, 0.0, 2.1, 0.8];
        let mut q = q1.to_vec();
        q.extend_from_slice(&q1);
        (
            sys,
            ObjectPose::Spatial(Isometry3::translation(0.0, 0.0, 0.45)),
            q,
        )
    }

    fn max_rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        (a - b).iter().fold(0.0f64, |m, x| m.max(x.abs())) / scale
    }

    fn as_matrix(v: &DVector<f64>) -> DMatrix<f64> {
        DMatrix::from_column_slice(v.len(), 1, v.as_slice())
    }

    /// Eq. 16–17 from the stacked matrices, the test's own dense formulas (allocating):
    /// (Ω, Ψ, Ψ v0, Γ, Ω⁻¹, Υ, (Gᵀ)⁺) from the last update's G_grasp, Ġ_grasp v0, arm models and
    /// object terms.
    #[allow(clippy::type_complexity)]
    fn dense_coupled(
        sys: &CooperativeSystem,
        w: &[f64],
    ) -> ([DMatrix<f64>; 3], [DVector<f64>; 3], DMatrix<f64>) {
        let md = sys.model();
        let nb = sys.total_task_dim();
        let (mut m, mut c) = (DMatrix::zeros(nb, nb), DMatrix::zeros(nb, nb));
        let (mut bias, mut grav, mut s) = (
            DVector::zeros(nb),
            DVector::zeros(nb),
            DMatrix::zeros(nb, nb),
        );
        for (i, a) in sys.assembly().arms.iter().enumerate() {
            let (r, t) = (a.task_offset, a.task_dim);
            let am = sys.arm_model(i);
            m.view_mut((r, r), (t, t)).copy_from(&am.mass);
            c.view_mut((r, r), (t, t)).copy_from(&am.coriolis);
            bias.rows_mut(r, t).copy_from(&am.bias);
            grav.rows_mut(r, t).copy_from(&am.gravity);
            for k in r..r + t {
                s[(k, k)] = w[i];
            }
        }
        let (g, gd, ob) = (&md.grasp_jacobian, &md.grasp_jacobian_dot, &md.object);
        let omega = &ob.m0 + g.transpose() * &m * g;
        let psi = &ob.c0 + g.transpose() * (&m * gd + &c * g);
        let psi_v0 = &ob.c0_v0 + g.transpose() * (&m * &md.gdot_v0 + &bias);
        let gamma = &ob.g0 + g.transpose() * &grav;
        let omega_inv = omega.clone().try_inverse().unwrap();
        let upsilon = -(&omega_inv * (&psi_v0 + &gamma));
        let pinv = &s * g * (g.transpose() * &s * g).try_inverse().unwrap();
        ([omega, psi, omega_inv], [psi_v0, gamma, upsilon], pinv)
    }

    /// The fixed-size coupled model (d = 3 with t = 2, d = 6 with rigid t = 6 grasps) equals the
    /// dense formulas of eqs. 16–17.
    #[test]
    fn coupled_model_matches_the_dense_formulas() {
        for ((mut sys, x0, guess), w) in [(paper_pair(), [1.0, 2.5]), (panda_pair(), [0.7, 1.3])] {
            let q = sys.place_arms(&x0, &guess).unwrap();
            let n = sys.total_dof();
            let qd: Vec<f64> = (0..n).map(|i| 0.3 - 0.11 * i as f64).collect();
            let d = sys.object_dim();
            let v0: Vec<f64> = (0..d).map(|i| 0.2 - 0.13 * i as f64).collect();
            for psi_matrix in [true, false] {
                sys.options.psi_matrix = psi_matrix;
                sys.update(&q, &qd, &x0, &v0).unwrap();
                let ([omega, psi, omega_inv], [psi_v0, gamma, upsilon], pinv) =
                    dense_coupled(&sys, &w);
                let md = sys.model();
                let mut pairs = vec![
                    ("omega", &md.omega, &omega),
                    ("omega_inv", &md.omega_inv, &omega_inv),
                    ("pseudo_inverse", &sys.distribution().pseudo_inverse, &pinv),
                ];
                if psi_matrix {
                    pairs.push(("psi", &md.psi, &psi));
                }
                for (what, a, b) in pairs {
                    let e = max_rel(a, b);
                    assert!(e < 1e-12, "d = {d}: {what} differs by {e:e}");
                }
                let vectors = [
                    ("psi_v0", &md.psi_v0, &psi_v0),
                    ("gamma", &md.gamma, &gamma),
                    ("upsilon", &md.upsilon, &upsilon),
                ];
                for (what, a, b) in vectors {
                    let e = max_rel(&as_matrix(a), &as_matrix(b));
                    assert!(e < 1e-12, "d = {d}: {what} differs by {e:e}");
                }
                assert_eq!(md.psi.amax() == 0.0, !psi_matrix);
                assert!(psi.amax() > 0.0);
            }
        }
    }
}
