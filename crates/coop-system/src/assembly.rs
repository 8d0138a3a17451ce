//! Arms + object + grasps, validated; shared by the coupled model and the constrained plant.
//! Also inverse kinematics and velocity projection onto the grasps.

use std::sync::Arc;

use coop_dynamics::{jacobian, Chain, Workspace};
use nalgebra::{DMatrix, DVector, Isometry3, Vector3};

use crate::error::{check_vector, SystemError};
use crate::grasp::{
    attachment_jacobian_at, grasp_error, grasp_pose_and_offset, grasp_world_pose, task_dimension,
    task_rows, GraspSpec,
};
use crate::object::Object;
use crate::pose::ObjectPose;
use coop_linalg::dense as linalg;

/// One arm of an assembly: its chain and where it holds the object.
#[derive(Debug, Clone)]
pub struct ArmSlot {
    /// The arm's kinematic chain (base pose and gravity set): immutable and shared, so that a
    /// nominal model and a plant built from the same chain (`Arc::clone`, no model mismatch on
    /// this arm) hold one copy of it.
    pub chain: Arc<Chain>,
    /// Grasp frame name and kind.
    pub grasp: GraspSpec,
    /// `object_T_grasp` of the grasp frame as the object names it: where the grasp is at the
    /// start of a run. The frame a run moves (a contact's slip, the grasp-slip fault, a re-grasp)
    /// is per instance, in the nominal model's and the plant's data (their `grasp_frames`).
    pub named_frame: Isometry3<f64>,
    /// Joint count n_i.
    pub dof: usize,
    /// Task dimension t_i.
    pub task_dim: usize,
    /// Offset of this arm's joints in the flat joint vector.
    pub joint_offset: usize,
    /// Offset of this arm's rows in G_grasp and in the stacked grasp forces.
    pub task_offset: usize,
    /// Rows of the 6×n tip Jacobian forming the task Jacobian.
    pub rows: &'static [usize],
}

/// Options of [`Assembly::inverse_kinematics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Stop when the task-space error norm (m, rad) falls below this.
    pub tolerance: f64,
    /// Give up (OutOfReach) after this many iterations.
    pub max_iterations: usize,
    /// Initial damping of the damped least-squares step (adapted Levenberg–Marquardt style).
    pub initial_damping: f64,
}

/// What [`Assembly::arm_inverse_kinematics`] reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkReport {
    /// Final task-space error norm (m, rad), at most the tolerance (or 1e-9).
    pub residual: f64,
    /// Iterations spent.
    pub iterations: usize,
}

impl Default for IkOptions {
    fn default() -> IkOptions {
        IkOptions {
            tolerance: 1e-12,
            max_iterations: 300,
            initial_damping: 1e-2,
        }
    }
}

/// Validated arms + object + grasps: the model, what never changes in a run. A nominal model and a
/// plant with the same chains and object hold one (`Arc<Assembly>`); the grasp frames a run moves
/// are each instance's own (passed to the methods that read them as `frames`, one
/// `object_T_grasp` per arm; [`Self::named_frames`] at the start).
#[derive(Debug, Clone)]
pub struct Assembly {
    /// The arms, in order.
    pub arms: Vec<ArmSlot>,
    /// The object.
    pub object: Object,
    /// Σ n_i.
    pub total_dof: usize,
    /// n̄ = Σ t_i.
    pub total_task: usize,
    /// Object dimension d.
    pub dim: usize,
}

impl Assembly {
    /// Checks and assembles; sets every chain's gravity to `gravity` (world). The chains are
    /// owned (`Chain`) or shared (`Arc<Chain>`); a shared chain is copied only when its gravity
    /// differs from `gravity`.
    pub fn new<C: Into<Arc<Chain>>>(
        chains: Vec<C>,
        object: Object,
        grasps: Vec<GraspSpec>,
        gravity: Vector3<f64>,
    ) -> Result<Assembly, SystemError> {
        let asm = Assembly::assemble(chains, object, grasps, gravity)?;
        asm.check_grasp_rank(&asm.named_frames())?;
        Ok(asm)
    }

    /// [`Self::new`] without the grasp-rank check (a plant whose grasps are contacts: the object's
    /// own inertia keeps its solve well posed, and contacts open anyway).
    pub(crate) fn assemble<C: Into<Arc<Chain>>>(
        chains: Vec<C>,
        object: Object,
        grasps: Vec<GraspSpec>,
        gravity: Vector3<f64>,
    ) -> Result<Assembly, SystemError> {
        object.validate()?;
        if chains.is_empty() {
            return Err(SystemError::CountMismatch {
                what: "number of arms",
                got: 0,
                expected: 1,
            });
        }
        if grasps.len() != chains.len() {
            return Err(SystemError::CountMismatch {
                what: "number of grasps (one per arm)",
                got: grasps.len(),
                expected: chains.len(),
            });
        }
        coop_linalg::check_finite("gravity", gravity.as_slice())?;
        let mut arms = Vec::with_capacity(chains.len());
        let (mut joff, mut toff) = (0, 0);
        for (i, (chain, grasp)) in chains.into_iter().zip(grasps).enumerate() {
            let mut chain: Arc<Chain> = chain.into();
            let frame = object
                .grasp(&grasp.frame)
                .ok_or_else(|| SystemError::UnknownGrasp {
                    arm: i,
                    grasp: grasp.frame.clone(),
                    object: object.name.clone(),
                    available: object.grasp_names(),
                })?;
            let t = task_dimension(object.kind, grasp.kind);
            let n = chain.dof();
            if t > n {
                return Err(SystemError::TaskSpaceTooLarge {
                    arm: i,
                    tip: chain.tip_link().to_string(),
                    grasp: grasp.frame.clone(),
                    task_dim: t,
                    dof: n,
                });
            }
            if *chain.gravity() != gravity {
                Arc::make_mut(&mut chain).set_gravity(gravity);
            }
            arms.push(ArmSlot {
                chain,
                named_frame: frame.pose,
                rows: task_rows(object.kind, grasp.kind),
                grasp,
                dof: n,
                task_dim: t,
                joint_offset: joff,
                task_offset: toff,
            });
            joff += n;
            toff += t;
        }
        let dim = object.dimension();
        let asm = Assembly {
            arms,
            object,
            total_dof: joff,
            total_task: toff,
            dim,
        };
        Ok(asm)
    }

    /// Every arm's grasp frame as the object names it ([`ArmSlot::named_frame`]), in arm order:
    /// the grasp frames at the start of a run (allocates).
    pub fn named_frames(&self) -> Vec<Isometry3<f64>> {
        self.arms.iter().map(|a| a.named_frame).collect()
    }

    /// Whether every chain's gravity is `gravity` (a model built for other options is not shared).
    pub(crate) fn has_gravity(&self, gravity: &Vector3<f64>) -> bool {
        self.arms.iter().all(|a| a.chain.gravity() == gravity)
    }

    /// G_grasp at the grasp frames `frames` must have full column rank d (checked at the identity
    /// pose; the rank does not depend on the pose).
    pub(crate) fn check_grasp_rank(&self, frames: &[Isometry3<f64>]) -> Result<(), SystemError> {
        let (nb, d) = (self.total_task, self.dim);
        let mut g = DMatrix::zeros(nb, d);
        let mut gd = DMatrix::zeros(nb, d);
        let x0 = match self.object.kind {
            crate::ObjectSpace::Planar => ObjectPose::planar(0.0, 0.0, 0.0),
            crate::ObjectSpace::Spatial => ObjectPose::Spatial(Isometry3::identity()),
        };
        let v0 = DVector::zeros(d);
        self.grasp_jacobian(frames, &x0, &v0, &mut g, &mut gd);
        let sv = g.singular_values();
        let smax = sv.max().max(1.0);
        let rank = sv.iter().filter(|&&s| s > 1e-9 * smax).count();
        if rank < d {
            return Err(SystemError::GraspRankDeficient {
                rows: nb,
                cols: d,
                rank,
            });
        }
        Ok(())
    }

    /// Fills the stacked G_grasp and Ġ_grasp (n̄×d) at the grasp frames `frames` (one
    /// `object_T_grasp` per arm; panics on fewer).
    pub fn grasp_jacobian(
        &self,
        frames: &[Isometry3<f64>],
        x0: &ObjectPose,
        v0: &DVector<f64>,
        g: &mut DMatrix<f64>,
        gdot: &mut DMatrix<f64>,
    ) {
        self.grasp_kinematics(frames, x0, v0, g, gdot, |_, _| {});
    }

    /// [`Self::grasp_jacobian`], also handing each arm's grasp-frame world pose to
    /// `target(arm, world_T_grasp)`. The object pose is evaluated once for all grasps; each grasp's
    /// offset r from the object origin (planar: z = 0) gives its block of G and Ġ.
    pub fn grasp_kinematics(
        &self,
        frames: &[Isometry3<f64>],
        x0: &ObjectPose,
        v0: &DVector<f64>,
        g: &mut DMatrix<f64>,
        gdot: &mut DMatrix<f64>,
        mut target: impl FnMut(usize, &Isometry3<f64>),
    ) {
        let kind = self.object.kind;
        let world_t_object = x0.to_isometry();
        for (i, a) in self.arms.iter().enumerate() {
            let (pose, r) = grasp_pose_and_offset(kind, &world_t_object, &frames[i]);
            attachment_jacobian_at(kind, a.grasp.kind, &r, v0, g, gdot, a.task_offset);
            target(i, &pose);
        }
    }

    /// The pose of arm `i`'s tip in the object frame, `object_T_tip = world_T_object⁻¹ ·
    /// world_T_tip`, at its joints `q_arm` and the object pose `x0` (forward kinematics into `ws`,
    /// that arm's workspace): where a grasp re-forms at run time (`[[grasp_events]]`). For a
    /// point grasp only the translation is the tip's; the rotation is `keep_rotation`'s.
    /// Allocation-free. Errors: an arm index out of range, bad lengths, the chain's errors.
    pub fn tip_in_object(
        &self,
        i: usize,
        ws: &mut Workspace,
        q_arm: &[f64],
        x0: &ObjectPose,
        keep_rotation: &nalgebra::UnitQuaternion<f64>,
    ) -> Result<Isometry3<f64>, SystemError> {
        let a = self.arm(i)?;
        check_vector("q_arm", q_arm, a.dof)?;
        self.check_pose(x0)?;
        coop_dynamics::forward_kinematics(&a.chain, ws, q_arm)
            .map_err(|source| SystemError::Dynamics { arm: i, source })?;
        let mut pose = x0.to_isometry().inv_mul(&ws.tip_pose);
        if a.grasp.kind == crate::GraspKind::Point {
            pose.rotation = *keep_rotation;
        }
        Ok(pose)
    }

    /// Whether the grasp map of the arms with `holding[i]` true (the others released) has full
    /// column rank d at the grasp frames `frames`, as `check_grasp_rank` checks it for all
    /// arms (allocates).
    pub fn holding_rank_ok(&self, frames: &[Isometry3<f64>], holding: &[bool]) -> bool {
        let (nb, d) = (self.total_task, self.dim);
        let mut g = DMatrix::zeros(nb, d);
        let mut gd = DMatrix::zeros(nb, d);
        let x0 = match self.object.kind {
            crate::ObjectSpace::Planar => ObjectPose::planar(0.0, 0.0, 0.0),
            crate::ObjectSpace::Spatial => ObjectPose::Spatial(Isometry3::identity()),
        };
        self.grasp_jacobian(frames, &x0, &DVector::zeros(d), &mut g, &mut gd);
        for (a, &h) in self.arms.iter().zip(holding) {
            if !h {
                g.rows_mut(a.task_offset, a.task_dim).fill(0.0);
            }
        }
        let sv = g.singular_values();
        let smax = sv.max().max(1.0);
        sv.iter().filter(|&&s| s > 1e-9 * smax).count() >= d
    }

    /// Checks lengths, finiteness and pose kind of a state.
    pub fn check_state(
        &self,
        q: &[f64],
        qd: &[f64],
        x0: &ObjectPose,
        v0: &[f64],
    ) -> Result<(), SystemError> {
        check_vector("q", q, self.total_dof)?;
        check_vector("qd", qd, self.total_dof)?;
        check_vector("v0", v0, self.dim)?;
        self.check_pose(x0)
    }

    /// Inverse kinematics: joint angles (flat, Σ n_i) that put every arm's tip on its grasp frame
    /// (`frames`, one per arm) for the object pose `x0` (point grasps: position; rigid: full pose), by damped least squares
    /// (Levenberg–Marquardt damping) from `q_guess`, arm by arm ([`Self::arm_inverse_kinematics`]).
    /// Joint limits are not enforced (see [`Self::arm_inverse_kinematics_in_limits`]).
    /// Errors: [`SystemError::OutOfReach`] naming the first arm that cannot get there.
    pub fn inverse_kinematics(
        &self,
        frames: &[Isometry3<f64>],
        ws: &mut [Workspace],
        x0: &ObjectPose,
        q_guess: &[f64],
        opts: &IkOptions,
    ) -> Result<Vec<f64>, SystemError> {
        check_vector("q_guess", q_guess, self.total_dof)?;
        self.check_frames(frames)?;
        self.check_pose(x0)?;
        let mut q = q_guess.to_vec();
        for (i, a) in self.arms.iter().enumerate() {
            let qi = &mut q[a.joint_offset..a.joint_offset + a.dof];
            self.arm_ik(i, &frames[i], &mut ws[i], x0, qi, opts)?;
        }
        Ok(q)
    }

    /// Inverse kinematics of arm `i` alone onto its grasp frame `frame` (`object_T_grasp`) for the
    /// object pose `x0`: `q_arm` (its
    /// n_i joints) is the start and holds the best joints found on return, also when the grasp is
    /// out of reach (so that a sweep can warm-start from it or restore it). `ws` is that arm's
    /// workspace. The algorithm of [`Self::inverse_kinematics`], which calls this for each arm.
    /// Errors: [`SystemError::OutOfReach`] with the residual when the grasp is not reached;
    /// [`SystemError::Dynamics`] when the chain rejects a configuration.
    pub fn arm_inverse_kinematics(
        &self,
        i: usize,
        frame: &Isometry3<f64>,
        ws: &mut Workspace,
        x0: &ObjectPose,
        q_arm: &mut [f64],
        opts: &IkOptions,
    ) -> Result<IkReport, SystemError> {
        let a = self.arm(i)?;
        check_vector("q_arm", q_arm, a.dof)?;
        check_frame(frame)?;
        self.check_pose(x0)?;
        self.arm_ik(i, frame, ws, x0, q_arm, opts)
    }

    /// [`Self::arm_inverse_kinematics`] that ends inside the arm's URDF position limits: the
    /// solution from `q_arm` first, its revolute angles wrapped by whole turns into range
    /// ([`crate::limits::wrap_into_limits`]); if a joint is still outside, the same iteration from
    /// [`crate::limits::EXTRA_GUESSES`] more start guesses spread inside the limits
    /// ([`crate::limits::start_guess`]), the first solution inside them winning. A first solution
    /// inside the limits is returned bit for bit as [`Self::arm_inverse_kinematics`] finds it.
    /// Errors: [`SystemError::OutsideJointLimits`] naming the first joint outside its range in the
    /// solution from `q_arm` (or from the first guess that reached the grasp) when no guess gives a
    /// solution inside; [`SystemError::OutOfReach`] (from `q_arm`) when no guess reaches the grasp.
    /// On an error `q_arm` holds the best joints found from `q_arm`, as in
    /// [`Self::arm_inverse_kinematics`].
    pub fn arm_inverse_kinematics_in_limits(
        &self,
        i: usize,
        frame: &Isometry3<f64>,
        ws: &mut Workspace,
        x0: &ObjectPose,
        q_arm: &mut [f64],
        opts: &IkOptions,
    ) -> Result<IkReport, SystemError> {
        use crate::limits::{first_violation, start_guess, wrap_into_limits, EXTRA_GUESSES};
        let a = self.arm(i)?;
        check_vector("q_arm", q_arm, a.dof)?;
        check_frame(frame)?;
        self.check_pose(x0)?;
        let mut violation = None;
        let mut unreachable = None;
        let mut trial = q_arm.to_vec();
        match self.arm_ik(i, frame, ws, x0, &mut trial, opts) {
            Ok(report) => {
                wrap_into_limits(&a.chain, &mut trial);
                q_arm.copy_from_slice(&trial);
                match first_violation(&a.chain, &trial) {
                    None => return Ok(report),
                    Some(v) => violation = Some(v),
                }
            }
            Err(e @ SystemError::OutOfReach { .. }) => {
                q_arm.copy_from_slice(&trial);
                unreachable = Some(e);
            }
            Err(e) => return Err(e),
        }
        for k in 0..EXTRA_GUESSES {
            start_guess(&a.chain, k, &mut trial);
            match self.arm_ik(i, frame, ws, x0, &mut trial, opts) {
                Ok(report) => {
                    wrap_into_limits(&a.chain, &mut trial);
                    match first_violation(&a.chain, &trial) {
                        None => {
                            q_arm.copy_from_slice(&trial);
                            return Ok(report);
                        }
                        Some(v) => {
                            violation.get_or_insert(v);
                        }
                    }
                }
                Err(SystemError::OutOfReach { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        match (violation, unreachable) {
            (Some((j, value)), _) => {
                let l = a.chain.joint_limits()[j];
                Err(SystemError::OutsideJointLimits {
                    arm: i,
                    joint: a.chain.joint_names()[j].clone(),
                    value,
                    lower: l.lower,
                    upper: l.upper,
                    guesses: EXTRA_GUESSES + 1,
                })
            }
            (None, Some(e)) => Err(e),
            (None, None) => unreachable!("the first attempt either succeeded or failed"),
        }
    }

    pub(crate) fn arm(&self, i: usize) -> Result<&ArmSlot, SystemError> {
        self.arms.get(i).ok_or(SystemError::CountMismatch {
            what: "arm index (arms in the assembly)",
            got: i,
            expected: self.arms.len(),
        })
    }

    /// One grasp frame per arm, finite.
    pub(crate) fn check_frames(&self, frames: &[Isometry3<f64>]) -> Result<(), SystemError> {
        if frames.len() != self.arms.len() {
            return Err(SystemError::CountMismatch {
                what: "number of grasp frames (one per arm)",
                got: frames.len(),
                expected: self.arms.len(),
            });
        }
        frames.iter().try_for_each(check_frame)
    }

    fn check_pose(&self, x0: &ObjectPose) -> Result<(), SystemError> {
        if x0.kind() != self.object.kind {
            return Err(SystemError::WrongPoseKind {
                object: self.object.name.clone(),
                expected: self.object.kind.name(),
                got: x0.kind().name(),
            });
        }
        x0.check_finite()
    }

    /// The damped least-squares iteration of one arm (inputs checked by the callers).
    fn arm_ik(
        &self,
        i: usize,
        frame: &Isometry3<f64>,
        ws: &mut Workspace,
        x0: &ObjectPose,
        qi: &mut [f64],
        opts: &IkOptions,
    ) -> Result<IkReport, SystemError> {
        let a = &self.arms[i];
        let target = grasp_world_pose(x0, frame);
        let (n, t) = (a.dof, a.task_dim);
        let mut e = vec![0.0; t];
        let mut e_new = vec![0.0; t];
        let mut trial = vec![0.0; n];
        let err = |ws: &mut Workspace, qv: &[f64], out: &mut [f64]| -> Result<f64, SystemError> {
            jacobian(&a.chain, ws, qv)
                .map_err(|source| SystemError::Dynamics { arm: i, source })?;
            grasp_error(self.object.kind, a.grasp.kind, &ws.tip_pose, &target, out);
            Ok(out.iter().map(|v| v * v).sum::<f64>().sqrt())
        };
        let mut norm = err(ws, qi, &mut e)?;
        let mut lambda = opts.initial_damping;
        let mut iterations = 0;
        let mut jt = DMatrix::zeros(t, n);
        while norm > opts.tolerance && iterations < opts.max_iterations {
            iterations += 1;
            // ws holds the Jacobian at qi (err evaluated it last at qi or at an accepted trial).
            for (r, &src) in a.rows.iter().enumerate() {
                for c in 0..n {
                    jt[(r, c)] = ws.jacobian[(src, c)];
                }
            }
            let mut improved = false;
            for _ in 0..30 {
                let mut a_mat = &jt * jt.transpose();
                for k in 0..t {
                    a_mat[(k, k)] += lambda * lambda;
                }
                let mut y = DVector::from_column_slice(&e);
                if !linalg::cholesky_in_place(&mut a_mat) {
                    lambda = (lambda * 10.0).max(1e-6);
                    continue;
                }
                linalg::cholesky_solve_vector(&a_mat, &mut y);
                let dq = jt.transpose() * y;
                for k in 0..n {
                    trial[k] = qi[k] - dq[k];
                }
                let nn = err(ws, &trial, &mut e_new)?;
                if nn < norm {
                    qi.copy_from_slice(&trial);
                    e.copy_from_slice(&e_new);
                    norm = nn;
                    lambda = (lambda * 0.3).max(1e-12);
                    improved = true;
                    break;
                }
                lambda = (lambda * 10.0).max(1e-6);
            }
            if !improved {
                break;
            }
        }
        if norm > opts.tolerance.max(1e-9) || !norm.is_finite() {
            return Err(SystemError::OutOfReach {
                arm: i,
                grasp: a.grasp.frame.clone(),
                residual: norm,
                iterations,
            });
        }
        Ok(IkReport {
            residual: norm,
            iterations,
        })
    }

    /// Smallest singular value of arm `i`'s task Jacobian (the rows of its tip Jacobian its grasp
    /// uses) at the joints `q_arm`, computed exactly (SVD); `ws` is that arm's workspace. The
    /// quantity `SystemOptions::singular_value_bound` is compared with.
    pub fn task_sigma_min(
        &self,
        i: usize,
        ws: &mut Workspace,
        q_arm: &[f64],
    ) -> Result<f64, SystemError> {
        let a = self.arm(i)?;
        check_vector("q_arm", q_arm, a.dof)?;
        jacobian(&a.chain, ws, q_arm).map_err(|source| SystemError::Dynamics { arm: i, source })?;
        let j = DMatrix::from_fn(a.task_dim, a.dof, |r, c| ws.jacobian[(a.rows[r], c)]);
        Ok(j.singular_values().min())
    }

    /// Joint velocities consistent with the object velocity: for each arm the least-norm solution of
    /// `J_i q̇_i = G_i v0` (`q̇_i = J_iᵀ (J_i J_iᵀ)⁻¹ G_i v0`), G at the grasp frames `frames`.
    pub fn consistent_velocities(
        &self,
        frames: &[Isometry3<f64>],
        ws: &mut [Workspace],
        q: &[f64],
        x0: &ObjectPose,
        v0: &[f64],
    ) -> Result<Vec<f64>, SystemError> {
        self.check_state(q, q, x0, v0)?;
        self.check_frames(frames)?;
        let v0 = DVector::from_column_slice(v0);
        let mut g = DMatrix::zeros(self.total_task, self.dim);
        let mut gd = g.clone();
        self.grasp_jacobian(frames, x0, &v0, &mut g, &mut gd);
        let xd = &g * &v0;
        let mut qd = vec![0.0; self.total_dof];
        for (i, a) in self.arms.iter().enumerate() {
            let (n, t) = (a.dof, a.task_dim);
            jacobian(&a.chain, &mut ws[i], &q[a.joint_offset..a.joint_offset + n])
                .map_err(|source| SystemError::Dynamics { arm: i, source })?;
            let jt = DMatrix::from_fn(t, n, |r, c| ws[i].jacobian[(a.rows[r], c)]);
            let mut a_mat = &jt * jt.transpose();
            if !linalg::cholesky_in_place(&mut a_mat) {
                return Err(SystemError::SingularArm {
                    arm: i,
                    sigma_min: 0.0,
                    bound: 0.0,
                });
            }
            let mut y = DVector::from_fn(t, |r, _| xd[a.task_offset + r]);
            linalg::cholesky_solve_vector(&a_mat, &mut y);
            let qdi = jt.transpose() * y;
            qd[a.joint_offset..a.joint_offset + n].copy_from_slice(qdi.as_slice());
        }
        Ok(qd)
    }
}

/// A grasp frame (`object_T_grasp`) with finite numbers.
pub(crate) fn check_frame(frame: &Isometry3<f64>) -> Result<(), SystemError> {
    check_vector(
        "grasp frame translation",
        frame.translation.vector.as_slice(),
        3,
    )?;
    check_vector("grasp frame rotation", frame.rotation.coords.as_slice(), 4)?;
    Ok(())
}
