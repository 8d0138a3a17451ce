//! Run metrics and the `summary.json` they end up in (docs/simulation.md lists every field).

use serde::{Deserialize, Serialize};

/// What kind of event a run recorded. It serialises (summary.json) and prints (the MCAP `/events`
/// text, `coop run`) as its [`EventKind::name`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// An arm's Jacobian became singular (the run stops).
    Singularity,
    /// A limit clipped a joint torque (first occurrence only).
    Saturation,
    /// A scheduled fault took effect (actuator fault, grasp slip).
    Fault,
    /// The state became non-finite, left the divergence bound, or the model could not be evaluated
    /// (the run stops).
    Divergence,
    /// The controller failed (the run stops).
    Controller,
    /// A redundant arm without a posture task (at t = 0).
    Redundancy,
    /// A joint reached its URDF limit (a hard stop of the plant; first occurrence).
    JointLimit,
    /// The run was stopped by its caller (`Simulation::stop`).
    Stopped,
    /// A contact grasp started to slip (its force left the friction cone).
    SlipStart,
    /// A slipping contact grasp stuck again.
    SlipStop,
    /// A contact grasp opened (its normal force would pull).
    ContactOpen,
    /// An open contact grasp closed again.
    ContactClose,
    /// Every contact grasp is open: the object falls.
    Drop,
    /// The wrench-distribution program could not deliver the controller's wrench; the nearest
    /// split was used (first occurrence; `qp_infeasible_steps` counts them all).
    QpInfeasible,
    /// An arm let go of the object (a `release` grasp event).
    Release,
    /// A released arm took hold of the object again (a `grasp` grasp event).
    Grasp,
    /// A `grasp` event found the tip farther from the target frame than its tolerance: the arm
    /// stays free.
    GraspFailed,
}

impl EventKind {
    /// The name in summary.json and the `/events` text: `singularity`, `saturation`, `fault`,
    /// `divergence`, `controller`, `redundancy`, `joint_limit`, `stopped`, `slip_start`,
    /// `slip_stop`, `contact_open`, `contact_close`, `drop`, `qp_infeasible`, `release`, `grasp`,
    /// `grasp_failed`.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Singularity => "singularity",
            EventKind::Saturation => "saturation",
            EventKind::Fault => "fault",
            EventKind::Divergence => "divergence",
            EventKind::Controller => "controller",
            EventKind::Redundancy => "redundancy",
            EventKind::JointLimit => "joint_limit",
            EventKind::Stopped => "stopped",
            EventKind::SlipStart => "slip_start",
            EventKind::SlipStop => "slip_stop",
            EventKind::ContactOpen => "contact_open",
            EventKind::ContactClose => "contact_close",
            EventKind::Drop => "drop",
            EventKind::QpInfeasible => "qp_infeasible",
            EventKind::Release => "release",
            EventKind::Grasp => "grasp",
            EventKind::GraspFailed => "grasp_failed",
        }
    }

    /// True for the kinds that warn (the run goes on as configured), false for those that report
    /// an error or a stop.
    pub fn is_warning(self) -> bool {
        matches!(
            self,
            EventKind::Saturation
                | EventKind::Redundancy
                | EventKind::SlipStart
                | EventKind::SlipStop
                | EventKind::ContactOpen
                | EventKind::ContactClose
                | EventKind::QpInfeasible
                | EventKind::Release
                | EventKind::Grasp
        )
    }
}

impl std::fmt::Display for EventKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One notable event of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Simulation time, s.
    #[serde(deserialize_with = "null_as_nan")]
    pub t: f64,
    /// What kind of event.
    pub kind: EventKind,
    /// What happened.
    pub message: String,
}

/// The summary of a run (`summary.json`). It reads back from its JSON (a sweep's rows, a resumed
/// sweep): a number written as `null` (non-finite, see [`Summary::judge`]) reads as NaN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub scenario_file: String,
    /// Controller entry name.
    pub controller: String,
    /// Controller kind (`ftismc`, `ctc`, `pd_g`, `backstepping`).
    pub controller_kind: String,
    /// The resolved controller gains.
    pub gains: serde_json::Value,
    /// `constrained` or `reduced`.
    pub plant: String,
    /// `rk4` or `dopri5`.
    pub integrator: String,
    /// RK4 steps per control period.
    pub substeps: usize,
    /// Object dynamics: `physical` or `paper`.
    pub object_model: String,
    /// Names of the object axes (order of every per-axis array).
    pub axes: Vec<String>,
    /// Simulated time actually reached, s.
    #[serde(deserialize_with = "null_as_nan")]
    pub duration_s: f64,
    /// Duration asked for, s.
    #[serde(deserialize_with = "null_as_nan")]
    pub requested_duration_s: f64,
    /// Control period, s.
    #[serde(deserialize_with = "null_as_nan")]
    pub control_period_s: f64,
    /// Control steps taken.
    pub control_steps: u64,
    /// Wall time of the run loop (setup excluded), s.
    #[serde(deserialize_with = "null_as_nan")]
    pub wall_time_s: f64,
    /// Simulated seconds per wall second.
    #[serde(deserialize_with = "null_as_nan")]
    pub realtime_factor: f64,
    /// Right-hand-side evaluations of the plant.
    pub plant_evaluations: u64,
    /// RMS of each tracking-error axis e = x0 − x0d over the control samples.
    #[serde(deserialize_with = "nulls_as_nan")]
    pub rms_error: Vec<f64>,
    /// Largest |e| per axis.
    #[serde(deserialize_with = "nulls_as_nan")]
    pub max_error: Vec<f64>,
    /// RMS of the position-error norm ‖e_pos‖ (m).
    #[serde(deserialize_with = "null_as_nan")]
    pub rms_error_norm_position: f64,
    /// Largest position-error norm (m).
    #[serde(deserialize_with = "null_as_nan")]
    pub max_error_norm_position: f64,
    /// Settling time: the last sample time with ‖e_pos‖ ≥ `settling_tolerance_m`, after which the
    /// error stays below it to the end (null: it is still outside at the last sample).
    pub settling_time_s: Option<f64>,
    /// The tolerance of `settling_time_s`, m.
    #[serde(deserialize_with = "null_as_nan")]
    pub settling_tolerance_m: f64,
    /// Largest |e| per axis over the last 10 % of the requested duration (null if the run stopped
    /// before reaching it).
    #[serde(default, deserialize_with = "some_nulls_as_nan")]
    pub final_error: Option<Vec<f64>>,
    /// Largest ‖e_pos‖ over the last 10 % of the requested duration (m; null likewise).
    pub final_error_norm_position: Option<f64>,
    /// Which observer ran (`ftdo`, `linear`) or null.
    pub observer: Option<String>,
    /// RMS per axis of Θ̂ − Θ, Θ = −Ω⁻¹ F_d with the nominal Ω at each sample (null without observer).
    #[serde(default, deserialize_with = "some_nulls_as_nan")]
    pub observer_rms_error: Option<Vec<f64>>,
    /// RMS per axis of the true Θ.
    #[serde(deserialize_with = "nulls_as_nan")]
    pub theta_rms: Vec<f64>,
    /// RMS of ‖Θ̂ − Θ‖ divided by the RMS of ‖Θ‖ (null without observer or with Θ ≡ 0).
    pub observer_relative_rms_error: Option<f64>,
    /// RMS per axis of Θ̂ − Θ_lumped, where Θ_lumped = v̇0 − (Ω⁻¹u + Υ) is everything the nominal
    /// model misses at the sample (F_d, plant mismatch, faults): what the observer actually sees.
    #[serde(default, deserialize_with = "some_nulls_as_nan")]
    pub observer_rms_error_lumped: Option<Vec<f64>>,
    /// RMS per axis of Θ_lumped.
    #[serde(deserialize_with = "nulls_as_nan")]
    pub theta_lumped_rms: Vec<f64>,
    /// RMS of ‖Θ̂ − Θ_lumped‖ over the RMS of ‖Θ_lumped‖.
    pub observer_relative_rms_error_lumped: Option<f64>,
    /// Largest |σ| per axis (FTISMC; null otherwise).
    #[serde(default, deserialize_with = "some_nulls_as_nan")]
    pub max_abs_sigma: Option<Vec<f64>>,
    /// Largest |σ| per axis over the first second (FTISMC; null otherwise).
    #[serde(default, deserialize_with = "some_nulls_as_nan")]
    pub max_abs_sigma_first_second: Option<Vec<f64>>,
    /// Largest |u| per axis.
    #[serde(deserialize_with = "nulls_as_nan")]
    pub max_abs_u: Vec<f64>,
    /// RMS over control steps of ‖u_k − u_{k−1}‖ / Δt (N/s): how much u jumps between samples.
    #[serde(deserialize_with = "null_as_nan")]
    pub control_chatter: f64,
    /// Largest |joint torque| applied (after faults and limits), N m.
    #[serde(deserialize_with = "null_as_nan")]
    pub max_abs_joint_torque: f64,
    /// Largest norm of the internal part of the grasp forces the plant produced, N.
    #[serde(deserialize_with = "null_as_nan")]
    pub max_internal_force: f64,
    /// Largest grasp constraint violation (constrained plant; reduced: the IK residual), m.
    #[serde(deserialize_with = "null_as_nan")]
    pub max_constraint_violation: f64,
    /// Largest grasp velocity violation, m/s.
    #[serde(deserialize_with = "null_as_nan")]
    pub max_velocity_violation: f64,
    /// Control steps in which a torque limit clipped at least one joint.
    pub saturated_steps: u64,
    /// Events in time order (saturation: first occurrence only, see `saturated_steps`).
    pub events: Vec<Event>,
    /// True when the run reached its duration.
    pub ok: bool,
    /// Why it stopped early (null when ok).
    pub reason: Option<String>,
    /// The MCAP file (null without logging).
    pub mcap: Option<String>,
    /// Messages written to the MCAP file.
    pub mcap_messages: u64,
    /// What the contact grasps did (`grasp_kind = "contact"`; the fields are absent from the
    /// summaries of runs without contacts).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactSummary>,
    /// Largest wall-clock time of one step's wrench-distribution program, µs (only with
    /// `[distribution] kind = "qp"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_qp_solve_us: Option<f64>,
    /// Time during which at least one joint was at a position stop of the constrained plant
    /// (within 1e-6 of its URDF limit after a plant step), s; absent when no joint reached one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_limit_time: Option<f64>,
    /// Control steps whose distribution program could not deliver the controller's wrench (the
    /// nearest split was used; only with `kind = "qp"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub qp_infeasible_steps: Option<u64>,
}

/// The contact grasps' part of a [`Summary`] (flattened into it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactSummary {
    /// Distance each contact point moved on the object by slipping, m (the contact grasps in arm
    /// order).
    #[serde(deserialize_with = "nulls_as_nan")]
    pub max_slip_distance: Vec<f64>,
    /// Time during which at least one contact slipped (a soft finger: slid or spun), s (counted
    /// per plant step).
    #[serde(deserialize_with = "null_as_nan")]
    pub slip_time: f64,
    /// Smallest (μ f_n − ‖f_t‖) / (μ f_n) over time and the closed contacts (1: no tangential
    /// force, 0: at the cone's edge; a soft finger: the smaller of that and
    /// (μ_t f_n − |τ_n|) / (μ_t f_n)); null if no contact ever pressed.
    pub min_friction_margin: Option<f64>,
    /// First time a contact opened (s), or null.
    pub contact_lost: Option<f64>,
}

/// A JSON number, or `null` (how serde_json writes a non-finite `f64`) as NaN.
fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A JSON array of numbers, `null` entries as NaN.
fn nulls_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v = Vec::<Option<f64>>::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// [`nulls_as_nan`] of an optional array (`null`: absent).
fn some_nulls_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Vec<f64>>, D::Error> {
    let v = Option::<Vec<Option<f64>>>::deserialize(d)?;
    Ok(v.map(|v| v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect()))
}

impl Summary {
    /// The names of the number fields that are not finite (NaN or ±inf), scalars and vectors (with
    /// the index), optional ones when present, and event times.
    pub fn non_finite_fields(&self) -> Vec<String> {
        let mut bad = Vec::new();
        let scalars = [
            ("duration_s", self.duration_s),
            ("requested_duration_s", self.requested_duration_s),
            ("control_period_s", self.control_period_s),
            ("wall_time_s", self.wall_time_s),
            ("realtime_factor", self.realtime_factor),
            ("rms_error_norm_position", self.rms_error_norm_position),
            ("max_error_norm_position", self.max_error_norm_position),
            ("settling_tolerance_m", self.settling_tolerance_m),
            ("control_chatter", self.control_chatter),
            ("max_abs_joint_torque", self.max_abs_joint_torque),
            ("max_internal_force", self.max_internal_force),
            ("max_constraint_violation", self.max_constraint_violation),
            ("max_velocity_violation", self.max_velocity_violation),
        ];
        let optional = [
            ("settling_time_s", self.settling_time_s),
            ("final_error_norm_position", self.final_error_norm_position),
            (
                "observer_relative_rms_error",
                self.observer_relative_rms_error,
            ),
            (
                "observer_relative_rms_error_lumped",
                self.observer_relative_rms_error_lumped,
            ),
            ("max_qp_solve_us", self.max_qp_solve_us),
            ("joint_limit_time", self.joint_limit_time),
        ];
        for (k, v) in scalars
            .into_iter()
            .chain(optional.into_iter().filter_map(|(k, v)| v.map(|v| (k, v))))
        {
            if !v.is_finite() {
                bad.push(k.to_string());
            }
        }
        let vectors: [(&str, Option<&Vec<f64>>); 10] = [
            ("rms_error", Some(&self.rms_error)),
            ("max_error", Some(&self.max_error)),
            ("final_error", self.final_error.as_ref()),
            ("observer_rms_error", self.observer_rms_error.as_ref()),
            ("theta_rms", Some(&self.theta_rms)),
            (
                "observer_rms_error_lumped",
                self.observer_rms_error_lumped.as_ref(),
            ),
            ("theta_lumped_rms", Some(&self.theta_lumped_rms)),
            ("max_abs_sigma", self.max_abs_sigma.as_ref()),
            (
                "max_abs_sigma_first_second",
                self.max_abs_sigma_first_second.as_ref(),
            ),
            ("max_abs_u", Some(&self.max_abs_u)),
        ];
        for (k, v) in vectors {
            for (i, x) in v.into_iter().flatten().enumerate() {
                if !x.is_finite() {
                    bad.push(format!("{k}[{i}]"));
                }
            }
        }
        for (i, e) in self.events.iter().enumerate() {
            if !e.t.is_finite() {
                bad.push(format!("events[{i}].t"));
            }
        }
        bad
    }

    /// The verdict on numbers a run that ran to its end may still get wrong (docs/simulation.md,
    /// "ok"): samples that held non-finite numbers (`non_finite_samples`, left out of the metrics),
    /// a non-finite number in the summary itself, or a grasp constraint violation above
    /// `constraint_tolerance` (m) make the run ok = false with a reason. A run already stopped
    /// keeps its reason, extended only when a field is non-finite. A non-finite field is written
    /// as `null` (JSON has no NaN) and the reason names it.
    pub fn judge(&mut self, constraint_tolerance: f64, non_finite_samples: u64) {
        let bad = self.non_finite_fields();
        let mut reasons = Vec::new();
        if !bad.is_empty() {
            reasons.push(format!(
                "non-finite numbers in the summary ({}, written as null): the state or the forces blew up",
                bad.join(", ")
            ));
        }
        if non_finite_samples > 0 {
            reasons.push(format!(
                "{non_finite_samples} sample(s) held non-finite numbers (the state or the forces blew up) and are left out of the metrics"
            ));
        }
        if self.max_constraint_violation > constraint_tolerance {
            reasons.push(format!(
                "the grasp constraint violation reached {:.3e} m, above simulation.constraint_tolerance = {constraint_tolerance:e} m: the plant did not hold the grasps (control_period or substeps too coarse?)",
                self.max_constraint_violation
            ));
        }
        if reasons.is_empty() {
            return;
        }
        if self.ok {
            self.ok = false;
            self.reason = Some(reasons.join("; "));
        } else if !bad.is_empty() {
            let r = self.reason.take().unwrap_or_default();
            self.reason = Some(format!("{r}; {}", reasons[0]));
        }
    }

    /// A summary with every metric zero (what a run fills; its fields are a sweep's columns).
    pub fn blank() -> Summary {
        Summary {
            scenario: String::new(),
            scenario_file: String::new(),
            controller: String::new(),
            controller_kind: String::new(),
            gains: serde_json::Value::Null,
            plant: String::new(),
            integrator: String::new(),
            substeps: 1,
            object_model: String::new(),
            axes: vec![],
            duration_s: 0.0,
            requested_duration_s: 0.0,
            control_period_s: 0.0,
            control_steps: 0,
            wall_time_s: 0.0,
            realtime_factor: 0.0,
            plant_evaluations: 0,
            rms_error: vec![],
            max_error: vec![],
            rms_error_norm_position: 0.0,
            max_error_norm_position: 0.0,
            settling_time_s: None,
            settling_tolerance_m: 0.0,
            final_error: None,
            final_error_norm_position: None,
            observer: None,
            observer_rms_error: None,
            theta_rms: vec![],
            observer_relative_rms_error: None,
            observer_rms_error_lumped: None,
            theta_lumped_rms: vec![],
            observer_relative_rms_error_lumped: None,
            max_abs_sigma: None,
            max_abs_sigma_first_second: None,
            max_abs_u: vec![],
            control_chatter: 0.0,
            max_abs_joint_torque: 0.0,
            max_internal_force: 0.0,
            max_constraint_violation: 0.0,
            max_velocity_violation: 0.0,
            saturated_steps: 0,
            events: vec![],
            ok: true,
            reason: None,
            mcap: None,
            mcap_messages: 0,
            contact: None,
            max_qp_solve_us: None,
            qp_infeasible_steps: None,
            joint_limit_time: None,
        }
    }
}

/// Accumulates per-sample metrics without allocating. Serde: a part of a simulation's state
/// (`Simulation::state`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Accumulator {
    /// Samples left out because they held a non-finite number.
    pub non_finite_samples: u64,
    d: usize,
    pos_dim: usize,
    n: u64,
    sum_e2: Vec<f64>,
    max_e: Vec<f64>,
    sum_pos2: f64,
    max_pos: f64,
    /// Time of the last sample with ‖e_pos‖ ≥ tolerance.
    last_outside: Option<f64>,
    tol: f64,
    final_from: f64,
    final_e: Vec<f64>,
    final_pos: f64,
    sum_obs2: Vec<f64>,
    sum_theta2: Vec<f64>,
    sum_obs_norm2: f64,
    sum_theta_norm2: f64,
    sum_lobs2: Vec<f64>,
    sum_ltheta2: Vec<f64>,
    sum_lobs_norm2: f64,
    sum_ltheta_norm2: f64,
    n_final: u64,
    max_sigma: Vec<f64>,
    max_sigma_1s: Vec<f64>,
    max_u: Vec<f64>,
    prev_u: Vec<f64>,
    sum_du2: f64,
    n_du: u64,
    max_tau: f64,
    max_fint: f64,
    max_viol: f64,
    max_vviol: f64,
    saturated_steps: u64,
    first_time: Option<f64>,
    last_time: f64,
}

impl Accumulator {
    /// For d axes of which the first `pos_dim` are positions; `tol` is the settling tolerance and
    /// samples from `final_from` seconds on count towards the final error.
    pub fn new(d: usize, pos_dim: usize, tol: f64, final_from: f64) -> Accumulator {
        Accumulator {
            d,
            pos_dim,
            n: 0,
            sum_e2: vec![0.0; d],
            max_e: vec![0.0; d],
            sum_pos2: 0.0,
            max_pos: 0.0,
            last_outside: None,
            tol,
            final_from,
            final_e: vec![0.0; d],
            final_pos: 0.0,
            sum_obs2: vec![0.0; d],
            sum_theta2: vec![0.0; d],
            sum_obs_norm2: 0.0,
            sum_theta_norm2: 0.0,
            sum_lobs2: vec![0.0; d],
            sum_ltheta2: vec![0.0; d],
            sum_lobs_norm2: 0.0,
            sum_ltheta_norm2: 0.0,
            n_final: 0,
            max_sigma: vec![0.0; d],
            max_sigma_1s: vec![0.0; d],
            max_u: vec![0.0; d],
            prev_u: vec![0.0; d],
            sum_du2: 0.0,
            n_du: 0,
            max_tau: 0.0,
            max_fint: 0.0,
            max_viol: 0.0,
            max_vviol: 0.0,
            saturated_steps: 0,
            non_finite_samples: 0,
            first_time: None,
            last_time: 0.0,
        }
    }

    /// Whether the accumulator (of a restored state) is one of `d` axes with `pos_dim` position
    /// axes: every per-axis sum holds `d` numbers.
    pub fn fits(&self, d: usize, pos_dim: usize) -> bool {
        self.d == d
            && self.pos_dim == pos_dim
            && [
                &self.sum_e2,
                &self.max_e,
                &self.final_e,
                &self.sum_obs2,
                &self.sum_theta2,
                &self.sum_lobs2,
                &self.sum_ltheta2,
                &self.max_sigma,
                &self.max_sigma_1s,
                &self.max_u,
                &self.prev_u,
            ]
            .iter()
            .all(|v| v.len() == d)
    }

    /// Adds the tracking error `e` at time `t`.
    pub fn error(&mut self, t: f64, e: &[f64]) {
        self.n += 1;
        self.first_time.get_or_insert(t);
        self.last_time = t;
        let mut p2 = 0.0;
        for i in 0..self.d {
            self.sum_e2[i] += e[i] * e[i];
            self.max_e[i] = self.max_e[i].max(e[i].abs());
            if i < self.pos_dim {
                p2 += e[i] * e[i];
            }
            if t >= self.final_from {
                self.final_e[i] = self.final_e[i].max(e[i].abs());
            }
        }
        let p = p2.sqrt();
        self.sum_pos2 += p2;
        self.max_pos = self.max_pos.max(p);
        if t >= self.final_from {
            self.final_pos = self.final_pos.max(p);
            self.n_final += 1;
        }
        if p.is_nan() || p >= self.tol {
            self.last_outside = Some(t);
        }
    }

    /// Adds the observer estimate and the true Θ.
    pub fn observer(&mut self, theta_hat: Option<&[f64]>, theta: &[f64]) {
        let mut tn = 0.0;
        let mut en = 0.0;
        for i in 0..self.d {
            self.sum_theta2[i] += theta[i] * theta[i];
            tn += theta[i] * theta[i];
            if let Some(h) = theta_hat {
                let e = h[i] - theta[i];
                self.sum_obs2[i] += e * e;
                en += e * e;
            }
        }
        self.sum_theta_norm2 += tn;
        self.sum_obs_norm2 += en;
    }

    /// Adds the observer estimate and the lumped disturbance the plant produced.
    pub fn observer_lumped(&mut self, theta_hat: Option<&[f64]>, lumped: &[f64]) {
        for i in 0..self.d {
            self.sum_ltheta2[i] += lumped[i] * lumped[i];
            self.sum_ltheta_norm2 += lumped[i] * lumped[i];
            if let Some(h) = theta_hat {
                let e = h[i] - lumped[i];
                self.sum_lobs2[i] += e * e;
                self.sum_lobs_norm2 += e * e;
            }
        }
    }

    /// Adds σ at time `t`.
    pub fn sigma(&mut self, t: f64, sigma: &[f64]) {
        let early = t - self.first_time.unwrap_or(0.0) <= 1.0;
        for i in 0..self.d {
            self.max_sigma[i] = self.max_sigma[i].max(sigma[i].abs());
            if early {
                self.max_sigma_1s[i] = self.max_sigma_1s[i].max(sigma[i].abs());
            }
        }
    }

    /// Adds the control wrench of one step (period `dt`).
    pub fn control(&mut self, u: &[f64], dt: f64, first: bool) {
        let mut du2 = 0.0;
        for i in 0..self.d {
            self.max_u[i] = self.max_u[i].max(u[i].abs());
            du2 += (u[i] - self.prev_u[i]).powi(2);
            self.prev_u[i] = u[i];
        }
        if !first {
            self.sum_du2 += du2 / (dt * dt);
            self.n_du += 1;
        }
    }

    /// Adds plant-side quantities of one step.
    pub fn plant(
        &mut self,
        max_tau: f64,
        internal_force_norm: f64,
        violation: f64,
        velocity_violation: f64,
        saturated: bool,
    ) {
        self.max_tau = self.max_tau.max(max_tau);
        self.max_fint = self.max_fint.max(internal_force_norm);
        self.max_viol = self.max_viol.max(violation);
        self.max_vviol = self.max_vviol.max(velocity_violation);
        if saturated {
            self.saturated_steps += 1;
        }
    }

    /// Fills the metric fields of `s`; `with_observer`/`with_sigma` say which optional fields apply.
    pub fn finish(&self, s: &mut Summary, with_observer: bool, with_sigma: bool) {
        let n = self.n.max(1) as f64;
        s.rms_error = self.sum_e2.iter().map(|v| (v / n).sqrt()).collect();
        s.max_error = self.max_e.clone();
        s.rms_error_norm_position = (self.sum_pos2 / n).sqrt();
        s.max_error_norm_position = self.max_pos;
        s.settling_time_s = match self.last_outside {
            None => self.first_time,
            Some(t) if t < self.last_time => Some(t),
            Some(_) => None,
        };
        s.settling_tolerance_m = self.tol;
        if self.n_final > 0 {
            s.final_error = Some(self.final_e.clone());
            s.final_error_norm_position = Some(self.final_pos);
        }
        s.theta_lumped_rms = self.sum_ltheta2.iter().map(|v| (v / n).sqrt()).collect();
        s.theta_rms = self.sum_theta2.iter().map(|v| (v / n).sqrt()).collect();
        if with_observer {
            s.observer_rms_error = Some(self.sum_obs2.iter().map(|v| (v / n).sqrt()).collect());
            s.observer_relative_rms_error = (self.sum_theta_norm2 > 0.0)
                .then(|| (self.sum_obs_norm2 / self.sum_theta_norm2).sqrt());
            s.observer_rms_error_lumped =
                Some(self.sum_lobs2.iter().map(|v| (v / n).sqrt()).collect());
            s.observer_relative_rms_error_lumped = (self.sum_ltheta_norm2 > 0.0)
                .then(|| (self.sum_lobs_norm2 / self.sum_ltheta_norm2).sqrt());
        }
        if with_sigma {
            s.max_abs_sigma = Some(self.max_sigma.clone());
            s.max_abs_sigma_first_second = Some(self.max_sigma_1s.clone());
        }
        s.max_abs_u = self.max_u.clone();
        s.control_chatter = if self.n_du > 0 {
            (self.sum_du2 / self.n_du as f64).sqrt()
        } else {
            0.0
        };
        s.max_abs_joint_torque = self.max_tau;
        s.max_internal_force = self.max_fint;
        s.max_constraint_violation = self.max_viol;
        s.max_velocity_violation = self.max_vviol;
        s.saturated_steps = self.saturated_steps;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn event_kinds_serialise_as_their_names() {
        for kind in [
            EventKind::Singularity,
            EventKind::Saturation,
            EventKind::Fault,
            EventKind::Divergence,
            EventKind::Controller,
            EventKind::Redundancy,
            EventKind::JointLimit,
            EventKind::Stopped,
            EventKind::SlipStart,
            EventKind::SlipStop,
            EventKind::ContactOpen,
            EventKind::ContactClose,
            EventKind::Drop,
            EventKind::QpInfeasible,
        ] {
            let json = serde_json::to_string(&kind).unwrap();
            assert_eq!(json, format!("\"{}\"", kind.name()));
            assert_eq!(kind.to_string(), kind.name());
        }
    }

    fn blank() -> Summary {
        Summary::blank()
    }

    #[test]
    fn settling_and_final_error() {
        let mut a = Accumulator::new(3, 2, 0.01, 9.0);
        for k in 0..100 {
            let t = k as f64 * 0.1;
            let e = if t < 3.0 { 0.1 } else { 0.001 };
            a.error(t, &[e, 0.0, 0.5]);
        }
        let mut s = blank();
        a.finish(&mut s, false, false);
        assert!((s.settling_time_s.unwrap() - 2.9).abs() < 1e-9);
        assert_eq!(s.final_error.as_ref().unwrap()[0], 0.001);
        assert_eq!(s.max_error[2], 0.5);
        assert!((s.rms_error[2] - 0.5).abs() < 1e-12);
        let mut b = Accumulator::new(3, 2, 0.01, 9.0);
        b.error(0.0, &[0.1, 0.0, 0.0]);
        b.error(1.0, &[0.1, 0.0, 0.0]);
        b.finish(&mut s, false, false);
        assert_eq!(s.settling_time_s, None, "never settles");
    }

    #[test]
    fn chatter_is_rms_rate() {
        let mut a = Accumulator::new(1, 1, 1.0, 0.0);
        a.control(&[0.0], 0.001, true);
        a.control(&[0.001], 0.001, false);
        a.control(&[0.0], 0.001, false);
        let mut s = blank();
        a.finish(&mut s, false, false);
        assert!((s.control_chatter - 1.0).abs() < 1e-9);
    }
}
