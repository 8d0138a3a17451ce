//! The wrench distribution as a conic program ([`crate::WrenchQp`]) on a [`CooperativeSystem`]:
//! the same split as [`CooperativeSystem::distribute`] where nothing binds (objective
//! `track_internal`), but with friction cones, normal-force bounds and joint-torque bounds
//! respected by construction (docs/system.md, "Wrench distribution as a conic program").
//!
//! The program's variables are the grasp forces on the object λ (n̄): the arms' task-space force
//! is `f_ee = λ + h`, with h the arms' own task-space dynamics at the predicted object
//! acceleration (the compensation of [`CooperativeSystem::distribute`]; 0 without it), so the
//! object wrench is `G_graspᵀ λ = u − G_graspᵀ h`, the cones bound λ (what the contact carries)
//! and the joint torques are `τ_i = J_iᵀ λ_i + (J_iᵀ h_i + τ_posture,i)`, affine in λ.

use std::time::Instant;

use nalgebra::{DMatrix, DVector, Vector3};

use super::CooperativeSystem;
use crate::error::SystemError;
use crate::wrench_qp::{ContactCone, GraspCone, QpGrasp, WrenchQp, WrenchQpSettings, WrenchQpSpec};
use crate::{Distribution, GraspKind, ObjectSpace};

/// The objective of the distribution program.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpObjective {
    /// Least squeeze in Erhart and Hirche's non-squeezing sense: minimise `½ λᵀ M*⁻¹ λ`, with M*
    /// the grasps' virtual inertias (mass share m_i* = m0 s_i / Σ s for force coordinates,
    /// m_i* ℓ² for torque coordinates, ℓ the object's radius of gyration). Its unconstrained
    /// minimiser `M* G (Gᵀ M* G)⁻¹ w` carries no internal force in that sense; any squeeze it adds
    /// is what the cones and bounds require.
    LeastSqueeze,
    /// The split nearest the pseudo-inverse's with the internal-force set-point: minimise
    /// `½ (λ − λ_ref)ᵀ S⁻¹ (λ − λ_ref)`, `λ_ref = (Gᵀ)⁺ w + (I − (Gᵀ)⁺ Gᵀ) f_int` (S: load
    /// shares). Where nothing binds, exactly [`CooperativeSystem::distribute`]'s split.
    TrackInternal,
}

impl QpObjective {
    /// "least_squeeze" or "track_internal".
    pub fn name(self) -> &'static str {
        match self {
            QpObjective::LeastSqueeze => "least_squeeze",
            QpObjective::TrackInternal => "track_internal",
        }
    }
}

/// A contact grasp for the program: its normal and cone.
#[derive(Debug, Clone, PartialEq)]
pub struct QpContact {
    /// Unit contact normal in the grasp frame's axes, pointing into the object (the direction of
    /// a pushing force); planar objects: z = 0.
    pub normal: Vector3<f64>,
    /// Friction cone and normal-force bounds.
    pub cone: ContactCone,
}

/// Options of a [`QpDistributor`].
#[derive(Debug, Clone, PartialEq)]
pub struct QpDistributionOptions {
    /// The objective.
    pub objective: QpObjective,
    /// Per arm, a contact given in the program's own terms, or None: the arm's grasp as the system
    /// holds it ([`CooperativeSystem::qp_contacts`]); empty = None for every arm.
    pub contacts: Vec<Option<QpContact>>,
    /// Normal-force bounds `[f_min, f_max]` (N; `f_max` may be `+∞`), checked when the program is
    /// built; every contact in `contacts` carries its own (the system's own grasps, point and
    /// rigid, have no normal force to bound).
    pub normal_force: [f64; 2],
    /// Joint-torque bounds, flat (Σ n_i, arm by arm), N m; empty = none. `±∞` = that side none.
    pub tau_min: Vec<f64>,
    /// Upper joint-torque bounds, flat; empty = none.
    pub tau_max: Vec<f64>,
    /// Solver settings.
    pub settings: WrenchQpSettings,
}

/// What the last [`CooperativeSystem::distribute_qp`] did.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct QpStepReport {
    /// Wall-clock time of the whole [`CooperativeSystem::distribute_qp`], µs.
    pub solve_us: f64,
    /// Interior-point iterations (of every program the step solved).
    pub iterations: u32,
    /// Programs solved (the one without torque-bound rows, then the exact one when a bound binds,
    /// then the slacked one when infeasible; see [`crate::WrenchQp::solve`]).
    pub programs: u32,
    /// clarabel solves (`programs` plus the reduced solves that fell through to the full
    /// program; see [`crate::WrenchQpSolution::solves`]): clarabel allocates once per solve.
    /// Not serialised (the report's dict in Python and its keys stay as they were).
    #[serde(skip)]
    pub solves: u32,
    /// The constraints did not admit the object wrench: the split is the nearest feasible one.
    pub infeasible: bool,
    /// The solver returned no split at all (the bounds alone are empty): the pseudo-inverse's
    /// split was used.
    pub fallback_pseudo_inverse: bool,
    /// Grasps whose friction cone or normal-force bound binds.
    pub active_cones: usize,
    /// Joints whose torque bound binds.
    pub active_torques: usize,
    /// ‖G_graspᵀ λ − (u − G_graspᵀ h)‖∞: the object-wrench error of the split.
    pub slack: f64,
}

/// The conic program of a [`CooperativeSystem`]'s wrench distribution, set up once (its
/// structure fixed by the assembly, the contacts and which torque bounds are finite).
#[derive(Debug)]
pub struct QpDistributor {
    qp: WrenchQp,
    options: QpDistributionOptions,
    /// Per arm, the contact the program has for it (None: bilateral).
    contacts: Vec<Option<QpContact>>,
    h: DVector<f64>,
    lambda: DVector<f64>,
    /// Per arm, the weight of force and of torque coordinates (least squeeze).
    weights: Vec<(f64, f64, usize)>,
    report: QpStepReport,
    /// Bounds on the object disturbance the distribution does not know, [force (N), torque
    /// (N m)] ([`QpDistributor::set_disturbance_bound`]); [0, 0]: none.
    disturbance_bound: [f64; 2],
    /// G Ω⁻¹ (n̄×d) and, per arm, K_i = M_i G_i Ω⁻¹ (t_i×d): scratch of the robust cones.
    g_omega_inv: DMatrix<f64>,
    sensitivity: Vec<DMatrix<f64>>,
    /// Per arm, the normal-force margin c_i of the last step (0 without a contact or a bound).
    margins: Vec<f64>,
}

impl QpDistributor {
    /// The options it was built with.
    pub fn options(&self) -> &QpDistributionOptions {
        &self.options
    }
    /// The last step's report.
    pub fn report(&self) -> &QpStepReport {
        &self.report
    }
    /// The underlying program (its last solution, KKT residual).
    pub fn program(&self) -> &WrenchQp {
        &self.qp
    }
    /// Per arm, the contact the program has for its grasp (None: bilateral).
    pub fn contacts(&self) -> &[Option<QpContact>] {
        &self.contacts
    }

    /// Makes the contact cones robust to an object disturbance the distribution does not know
    /// (beyond the Θ it is given): any disturbance wrench whose force part has norm ≤ `force` (N)
    /// and whose torque part has norm ≤ `torque` (N m) keeps every contact's force in its cone.
    ///
    /// An unknown object force ΔF changes the object's acceleration by −Ω⁻¹ ΔF (eq. 17) and so
    /// the arms' own task-space dynamics h by M G (−Ω⁻¹ ΔF): the grasp forces the plant produces
    /// are the commanded λ plus `Δλ_i = K_i ΔF`, `K_i = M_i G_i Ω⁻¹` (M_i the arm's task-space
    /// inertia, G_i its rows of the grasp Jacobian). With the contact's normal n and tangential
    /// projector T = I − n nᵀ, ‖T(λ + Δλ)‖ ≤ μ nᵀ(λ + Δλ) holds for every such ΔF when
    /// `‖T λ‖ ≤ μ (nᵀλ − c_i)`, `c_i = Σ_(force, torque) D (‖T K‖_F / μ + ‖nᵀ K‖)` (the Frobenius
    /// norm bounds the induced one; equal in the plane). The program imposes it by shifting the
    /// contact's cone apex by c_i along n (its variable λ − c_i n keeps the exact cone), so
    /// `f_min` bounds nᵀλ − c_i. Soft fingers' torsional friction is not made robust.
    /// Errors: a bound that is negative or not finite.
    pub fn set_disturbance_bound(&mut self, force: f64, torque: f64) -> Result<(), SystemError> {
        for (what, v) in [("force", force), ("torque", torque)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SystemError::InvalidOption {
                    what: "disturbance bound",
                    message: format!("the {what} bound {v} must be a finite number ≥ 0"),
                });
            }
        }
        self.disturbance_bound = [force, torque];
        Ok(())
    }

    /// The bounds [`Self::set_disturbance_bound`] set ([0, 0] by default).
    pub fn disturbance_bound(&self) -> [f64; 2] {
        self.disturbance_bound
    }

    /// Per arm, the normal-force margin c_i (N) of the last step's robust cone (0 for an arm
    /// without a contact, or without a disturbance bound).
    pub fn cone_margins(&self) -> &[f64] {
        &self.margins
    }
}

/// Force and torque coordinates of a grasp.
fn layout(object: ObjectSpace, grasp: GraspKind) -> (usize, usize) {
    match (object, grasp) {
        (ObjectSpace::Planar, GraspKind::Point) => (2, 0),
        (ObjectSpace::Planar, GraspKind::Rigid) => (2, 1),
        (ObjectSpace::Spatial, GraspKind::Point) => (3, 0),
        (ObjectSpace::Spatial, GraspKind::Rigid) => (3, 3),
    }
}

impl CooperativeSystem {
    /// Per arm, the grasp as the distribution program sees it: a contact (normal, friction cone,
    /// normal-force bounds) or None for a bilateral grasp, which carries any wrench. `given` (one
    /// per arm, or empty) overrides an arm's grasp with a contact in the program's own terms
    /// (with its own normal-force bounds); the system's own grasps (point, rigid) are bilateral.
    pub fn qp_contacts(&self, given: &[Option<QpContact>]) -> Vec<Option<QpContact>> {
        self.asm
            .arms
            .iter()
            .enumerate()
            .map(|(i, a)| match given.get(i) {
                Some(Some(c)) => Some(c.clone()),
                _ => match a.grasp.kind {
                    GraspKind::Point | GraspKind::Rigid => None,
                },
            })
            .collect()
    }

    /// Builds the distribution program for this system. Errors: option vectors of the wrong
    /// length, a contact normal that is not a unit vector (or not in the plane of a planar
    /// object), impossible cone or bound values.
    pub fn qp_distributor(
        &self,
        options: QpDistributionOptions,
    ) -> Result<QpDistributor, SystemError> {
        let asm = &self.asm;
        let m = asm.arms.len();
        let bad =
            |what: &'static str, message: String| SystemError::InvalidOption { what, message };
        if !options.contacts.is_empty() && options.contacts.len() != m {
            return Err(SystemError::CountMismatch {
                what: "distribution contacts (one per arm)",
                got: options.contacts.len(),
                expected: m,
            });
        }
        for (what, v) in [("tau_min", &options.tau_min), ("tau_max", &options.tau_max)] {
            if !v.is_empty() && v.len() != asm.total_dof {
                return Err(SystemError::CountMismatch {
                    what: if what == "tau_min" {
                        "distribution tau_min (one per joint)"
                    } else {
                        "distribution tau_max (one per joint)"
                    },
                    got: v.len(),
                    expected: asm.total_dof,
                });
            }
        }
        let [f_min, f_max] = options.normal_force;
        if !(f_min.is_finite() && f_min >= 0.0 && f_max > f_min) {
            return Err(bad(
                "normal-force bounds",
                format!("need 0 ≤ f_min < f_max, got {f_min} and {f_max}"),
            ));
        }
        let kind = asm.object.kind;
        let ob = &asm.object;
        let gyration2 = match kind {
            ObjectSpace::Planar => ob.inertia[(2, 2)] / ob.mass,
            ObjectSpace::Spatial => ob.inertia.trace() / (3.0 * ob.mass),
        };
        if !(gyration2.is_finite() && gyration2 > 0.0) {
            return Err(bad(
                "least-squeeze weights",
                format!("the object's radius of gyration² is {gyration2}"),
            ));
        }
        let share_sum: f64 = self.load_share.iter().sum();
        let contacts = self.qp_contacts(&options.contacts);
        let mut grasps = Vec::with_capacity(m);
        let mut weights = Vec::with_capacity(m);
        for (i, a) in asm.arms.iter().enumerate() {
            let (force_dim, torque_dim) = layout(kind, a.grasp.kind);
            let contact = contacts[i].as_ref();
            let cone = match contact {
                None => GraspCone::Bilateral,
                Some(c) => {
                    let n = c.normal;
                    let planar_ok = kind == ObjectSpace::Spatial || n.z == 0.0;
                    if !((n.norm() - 1.0).abs() <= 1e-9 && planar_ok) {
                        return Err(bad(
                            "contact normal",
                            format!(
                                "arm {i}: [{}, {}, {}] is not a unit vector{}",
                                n.x,
                                n.y,
                                n.z,
                                if planar_ok {
                                    ""
                                } else {
                                    " in the plane (z = 0)"
                                }
                            ),
                        ));
                    }
                    GraspCone::Contact(c.cone.clone())
                }
            };
            let pick = |v: &Vec<f64>, inf: f64| -> Vec<f64> {
                if v.is_empty() {
                    vec![inf; a.dof]
                } else {
                    v[a.joint_offset..a.joint_offset + a.dof].to_vec()
                }
            };
            grasps.push(QpGrasp {
                force_dim,
                torque_dim,
                cone,
                tau_min: pick(&options.tau_min, f64::NEG_INFINITY),
                tau_max: pick(&options.tau_max, f64::INFINITY),
            });
            let mass_share = ob.mass * self.load_share[i] / share_sum;
            weights.push((1.0 / mass_share, 1.0 / (mass_share * gyration2), force_dim));
        }
        let spec = WrenchQpSpec {
            dim: asm.dim,
            grasps,
            settings: options.settings.clone(),
        };
        let qp = WrenchQp::new(spec)?;
        let nb = asm.total_task;
        Ok(QpDistributor {
            qp,
            options,
            contacts,
            h: DVector::zeros(nb),
            lambda: DVector::zeros(nb),
            weights,
            disturbance_bound: [0.0, 0.0],
            g_omega_inv: DMatrix::zeros(nb, asm.dim),
            sensitivity: asm
                .arms
                .iter()
                .map(|a| DMatrix::zeros(a.task_dim, asm.dim))
                .collect(),
            margins: vec![0.0; m],
            report: QpStepReport {
                solve_us: 0.0,
                iterations: 0,
                programs: 0,
                solves: 0,
                infeasible: false,
                fallback_pseudo_inverse: false,
                active_cones: 0,
                active_torques: 0,
                slack: 0.0,
            },
        })
    }

    /// [`Self::distribute`] through the conic program of `qp` (built by
    /// [`Self::qp_distributor`] for this system): object wrench `u` (d) → grasp forces → joint
    /// torques at the state of the last update, with the cones and torque bounds respected.
    /// The report of the step is in [`QpDistributor::report`]. Allocation-free except one small
    /// block inside clarabel's solve (see [`crate::WrenchQp`]).
    pub fn distribute_qp(
        &mut self,
        u: &[f64],
        theta: Option<&[f64]>,
        qp: &mut QpDistributor,
    ) -> Result<&Distribution, SystemError> {
        self.check_distribution_inputs(u, theta)?;
        let d = self.asm.dim;
        let start = Instant::now();
        self.internal_target(u, theta); // vnb = f_int + h
        qp.h.copy_from(&self.data.work_nb);
        qp.h -= &self.data.dist.internal_force_setpoint;
        self.robust_cone_offsets(qp); // h += c_i n_i at the contacts (robust cones)
        let md = &self.data.model;
        let dist = &mut self.data.dist;
        let data = &mut qp.qp.data;
        data.grasp_map.tr_copy_from(&md.grasp_jacobian);
        // w = u − G_graspᵀ h
        self.data
            .work_d
            .gemv_tr(1.0, &md.grasp_jacobian, &qp.h, 0.0);
        for k in 0..d {
            data.wrench[k] = u[k] - self.data.work_d[k];
        }
        match qp.options.objective {
            QpObjective::TrackInternal => {
                // λ_ref = P (w − Gᵀ f_int) + f_int, W_i = I / s_i
                self.data.work_d.gemv_tr(
                    1.0,
                    &md.grasp_jacobian,
                    &dist.internal_force_setpoint,
                    0.0,
                );
                for k in 0..d {
                    self.data.wrench_d[k] = data.wrench[k] - self.data.work_d[k];
                }
                data.reference.copy_from(&dist.internal_force_setpoint);
                data.reference
                    .gemv(1.0, &dist.pseudo_inverse, &self.data.wrench_d, 1.0);
                for (i, w) in data.weights.iter_mut().enumerate() {
                    w.fill_with_identity();
                    *w /= self.load_share[i];
                }
            }
            QpObjective::LeastSqueeze => {
                data.reference.fill(0.0);
                for (i, w) in data.weights.iter_mut().enumerate() {
                    let (wf, wt, fd) = qp.weights[i];
                    w.fill(0.0);
                    for k in 0..w.nrows() {
                        w[(k, k)] = if k < fd { wf } else { wt };
                    }
                }
            }
        }
        // Torque maps: τ_i = J_iᵀ λ_i + b_i, b_i = J_iᵀ h_i + τ_posture,i (into joint_torques).
        self.arm_torques(Some(&qp.h));
        let dist = &mut self.data.dist;
        let data = &mut qp.qp.data;
        for (i, a) in self.asm.arms.iter().enumerate() {
            let (o, n) = (a.joint_offset, a.dof);
            let am = &self.data.arm_models[i];
            data.torque_jacobians[i].copy_from(&am.jacobian);
            data.torque_offsets[i].copy_from(&dist.joint_torques.rows(o, n));
            if let Some(c) = &qp.contacts[i] {
                data.normals[i] = self.data.arms[i].target.rotation * c.normal;
            }
        }
        let md = &self.data.model;
        let sol = qp.qp.solve()?;
        let solved = matches!(
            sol.status,
            clarabel::solver::SolverStatus::Solved | clarabel::solver::SolverStatus::AlmostSolved
        );
        qp.report = QpStepReport {
            solve_us: 0.0,
            iterations: sol.iterations,
            programs: sol.programs,
            solves: sol.solves,
            infeasible: sol.infeasible,
            fallback_pseudo_inverse: !solved,
            active_cones: sol.cone_active.iter().filter(|a| **a).count(),
            active_torques: sol.torque_active.iter().filter(|a| **a).count(),
            slack: sol.wrench_error.amax(),
        };
        if solved {
            qp.lambda.copy_from(&sol.forces);
        } else {
            // No split at all: the pseudo-inverse's, λ = P w + N f_int.
            let data = &qp.qp.data;
            self.data
                .work_d
                .gemv_tr(1.0, &md.grasp_jacobian, &dist.internal_force_setpoint, 0.0);
            for k in 0..d {
                self.data.wrench_d[k] = data.wrench[k] - self.data.work_d[k];
            }
            qp.lambda.copy_from(&dist.internal_force_setpoint);
            qp.lambda
                .gemv(1.0, &dist.pseudo_inverse, &self.data.wrench_d, 1.0);
        }
        // f_ee = λ + h; internal force N f_ee; τ_i = J_iᵀ λ_i + b_i.
        dist.grasp_forces.copy_from(&qp.lambda);
        dist.grasp_forces += &qp.h;
        super::internal_part(dist, &md.grasp_jacobian, &mut self.data.work_d);
        for (i, a) in self.asm.arms.iter().enumerate() {
            let (r, t, o, n) = (a.task_offset, a.task_dim, a.joint_offset, a.dof);
            let am = &self.data.arm_models[i];
            let mut tau = dist.joint_torques.rows_mut(o, n);
            tau.gemv_tr(1.0, &am.jacobian, &qp.lambda.rows(r, t), 1.0);
        }
        qp.report.solve_us = start.elapsed().as_secs_f64() * 1e6;
        Ok(&self.data.dist)
    }

    /// The robust cones of [`QpDistributor::set_disturbance_bound`]: per contact, the margin
    /// c_i into `qp.margins` and `c_i n_i` added to the contact's rows of `qp.h` (the program's
    /// variable becomes λ − c_i n_i, its exact cone the shifted one). Allocation-free.
    fn robust_cone_offsets(&self, qp: &mut QpDistributor) {
        qp.margins.fill(0.0);
        let [bound_f, bound_t] = qp.disturbance_bound;
        if bound_f == 0.0 && bound_t == 0.0 {
            return;
        }
        let md = &self.data.model;
        let d = self.asm.dim;
        let fc = if d == 3 { 2 } else { 3 }; // force columns of a wrench
        qp.g_omega_inv
            .gemm(1.0, &md.grasp_jacobian, &md.omega_inv, 0.0);
        for (i, a) in self.asm.arms.iter().enumerate() {
            let Some(c) = &qp.contacts[i] else {
                continue;
            };
            let (r, t) = (a.task_offset, a.task_dim);
            let k = &mut qp.sensitivity[i];
            k.gemm(
                1.0,
                &self.data.arm_models[i].mass,
                &qp.g_omega_inv.rows(r, t),
                0.0,
            );
            let n = self.data.arms[i].target.rotation * c.normal;
            let nf = fc.min(t); // force rows of the grasp
            let mu = c.cone.mu;
            let mut margin = 0.0;
            for (cols, bound) in [(0..fc, bound_f), (fc..d, bound_t)] {
                if bound == 0.0 {
                    continue;
                }
                let (mut normal2, mut tangential2) = (0.0, 0.0);
                for col in cols {
                    let nk: f64 = (0..nf).map(|row| n[row] * k[(row, col)]).sum();
                    normal2 += nk * nk;
                    for row in 0..nf {
                        let tk = k[(row, col)] - n[row] * nk;
                        tangential2 += tk * tk;
                    }
                }
                margin += bound * (tangential2.sqrt() / mu + normal2.sqrt());
            }
            qp.margins[i] = margin;
            for row in 0..nf {
                qp.h[r + row] += margin * n[row];
            }
        }
    }
}
