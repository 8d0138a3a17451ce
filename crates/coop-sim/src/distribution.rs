//! The `[distribution]` scenario section: how the controller's object wrench u is split over the
//! arms (docs/scenario.md, docs/system.md "Wrench distribution as a conic program").
//!
//! `kind = "pseudo_inverse"` (the default) is coop-system's `distribute`: the load-weighted
//! pseudo-inverse of the grasp map plus the internal-force set-point. `kind = "qp"` is
//! `distribute_qp`: a conic program per control step with the friction cones of contact grasps,
//! their normal-force bounds and the joint-torque bounds, G f = u held exactly where the bounds
//! allow it and otherwise the nearest split (a slack, reported as an infeasible step).

use coop_control::ObserverConfig;
use coop_system::{
    CooperativeSystem, QpContact, QpDistributionOptions, QpObjective, WrenchQpSettings,
};
use serde::{Deserialize, Serialize};

use crate::check::Invalid;
use crate::faults::TorqueLimit;

/// `kind` of `[distribution]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DistributionKind {
    /// The weighted pseudo-inverse plus the internal-force set-point (coop-system `distribute`).
    #[default]
    PseudoInverse,
    /// The conic program per control step (coop-system `distribute_qp`).
    Qp,
}

impl DistributionKind {
    /// "pseudo_inverse" or "qp".
    pub fn name(self) -> &'static str {
        match self {
            DistributionKind::PseudoInverse => "pseudo_inverse",
            DistributionKind::Qp => "qp",
        }
    }
}

/// `objective` of `[distribution]` (kind = "qp").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObjectiveSpec {
    /// Nearest the pseudo-inverse's split with `simulation.internal_force` (the same split
    /// where no bound binds).
    #[default]
    TrackInternal,
    /// Least squeeze in Erhart and Hirche's non-squeezing sense (virtual-inertia metric).
    LeastSqueeze,
}

impl From<ObjectiveSpec> for QpObjective {
    fn from(o: ObjectiveSpec) -> QpObjective {
        match o {
            ObjectiveSpec::TrackInternal => QpObjective::TrackInternal,
            ObjectiveSpec::LeastSqueeze => QpObjective::LeastSqueeze,
        }
    }
}

/// `[distribution]` as written (replaced as a whole by an including file's section; each key
/// overridable, `--set distribution.kind=qp`). The keys other than `kind` are read only with
/// `kind = "qp"` (checked whatever the kind, so that a sweep over `kind` refuses nothing).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DistributionSpec {
    /// `"pseudo_inverse"` (default) or `"qp"`.
    #[serde(default)]
    pub kind: DistributionKind,
    /// `"track_internal"` (default) or `"least_squeeze"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<ObjectiveSpec>,
    /// Least normal force of a contact grasp, N (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_min: Option<f64>,
    /// Largest normal force of a contact grasp, N (default none; `inf` = none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_max: Option<f64>,
    /// Friction safety factor of the program's cones, in (0, 1] (default 1): a contact grasp's
    /// cone in the program is ‖f_t‖ ≤ `friction_scale` · μ f_n, the plant's stays ‖f_t‖ ≤ μ f_n.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_scale: Option<f64>,
    /// Joint-torque bounds ±τ of the program: a number (every joint, N m or N), `"urdf"` (each
    /// joint's `<limit effort>`; joints without one unbounded) or `"none"`. Default:
    /// `faults.torque_limit` when given, else `"urdf"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_limit: Option<TorqueLimit>,
    /// Weight of the wrench slack of an infeasible step, relative to the objective's largest
    /// weight (default 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slack_weight: Option<f64>,
    /// The solver's gap and feasibility tolerance (default 1e-11).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// The solver's iteration limit (default 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_iter: Option<u32>,
    /// Bound on the norm of the object disturbance force the distribution does not know (N,
    /// default 0): the program's contact cones are made robust to any unknown object force up
    /// to it (coop-system `QpDistributor::set_disturbance_bound`; docs/system.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance_force_bound: Option<f64>,
    /// The same for the disturbance torque (N m, planar: about z; default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance_torque_bound: Option<f64>,
    /// The distribution's own disturbance observer (read whatever the kind): its estimate Θ̂ of
    /// `Θ = −Ω⁻¹ F_d` enters the predicted object acceleration `v̇0 = Ω⁻¹ u + Υ + Θ̂` from which
    /// the arms' own dynamics h, and so the wrench the grasps must carry, are computed (coop-system
    /// `distribute` / `distribute_qp`). None (default): the controller's observer estimate when it
    /// runs one (FTISMC), else Θ̂ = 0; `{ kind = "off" }`: Θ̂ = 0 whatever the controller.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observer: Option<ObserverConfig>,
}

/// The most interior-point iterations `max_iter` may ask for.
pub const MAX_QP_ITERATIONS: u32 = 10_000;

impl DistributionSpec {
    /// `[f_min, f_max]` with the defaults.
    pub fn normal_force(&self) -> [f64; 2] {
        [
            self.f_min.unwrap_or(0.0),
            self.f_max.unwrap_or(f64::INFINITY),
        ]
    }

    /// The solver settings with the defaults.
    pub fn settings(&self) -> WrenchQpSettings {
        let mut s = WrenchQpSettings::default();
        if let Some(w) = self.slack_weight {
            s.slack_weight = w;
        }
        if let Some(t) = self.tolerance {
            s.tolerance = t;
        }
        if let Some(n) = self.max_iter {
            s.max_iter = n;
        }
        s
    }

    /// Checks the values (the loader calls it, so `coop check`, `coop run`, the bindings and
    /// sweeps refuse the same): keys named `distribution.KEY`.
    pub fn check(&self) -> Result<(), Invalid> {
        let bad = |key: &str, message: String| Invalid {
            key: format!("distribution.{key}"),
            message,
        };
        if let Some(f) = self.f_min {
            if !(f.is_finite() && f >= 0.0) {
                return Err(bad("f_min", format!("{f} must be a finite number ≥ 0")));
            }
        }
        if let Some(k) = self.friction_scale {
            if !(k > 0.0 && k <= 1.0) {
                return Err(bad(
                    "friction_scale",
                    format!("{k} must be a number in (0, 1]"),
                ));
            }
        }
        let [lo, hi] = self.normal_force();
        if hi.is_nan() || hi <= lo {
            return Err(bad(
                "f_max",
                format!("{hi} must be greater than f_min ({lo}); `inf` for none"),
            ));
        }
        match &self.torque_limit {
            Some(TorqueLimit::Uniform(v)) if !(v.is_finite() && *v > 0.0) => {
                return Err(bad(
                    "torque_limit",
                    format!("{v} must be a finite number > 0"),
                ));
            }
            Some(TorqueLimit::Named(s)) if s != "urdf" && s != "none" => {
                return Err(bad(
                    "torque_limit",
                    format!("\"{s}\": expected a number, \"urdf\" or \"none\""),
                ));
            }
            _ => {}
        }
        if let Some(w) = self.slack_weight {
            if !(w.is_finite() && w > 0.0) {
                return Err(bad(
                    "slack_weight",
                    format!("{w} must be a finite number > 0"),
                ));
            }
        }
        if let Some(t) = self.tolerance {
            if !(t.is_finite() && t > 0.0 && t <= 1e-3) {
                return Err(bad(
                    "tolerance",
                    format!("{t} must be a number in (0, 1e-3]"),
                ));
            }
        }
        if let Some(n) = self.max_iter {
            if !(1..=MAX_QP_ITERATIONS).contains(&n) {
                return Err(bad(
                    "max_iter",
                    format!("{n} must be in 1..={MAX_QP_ITERATIONS}"),
                ));
            }
        }
        for (key, v) in [
            ("disturbance_force_bound", self.disturbance_force_bound),
            ("disturbance_torque_bound", self.disturbance_torque_bound),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(bad(key, format!("{v} must be a finite number ≥ 0")));
                }
            }
        }
        if let Some(o) = &self.observer {
            o.validate().map_err(|e| bad("observer", e.to_string()))?;
        }
        Ok(())
    }

    /// The program's options for `sys` (None with `kind = "pseudo_inverse"`): torque bounds ±
    /// [`Self::torque_limit`] (or `faults` — the scenario's `faults.torque_limit` — or the URDF
    /// efforts of the nominal chains), the grasps as the system holds them
    /// ([`CooperativeSystem::qp_contacts`]), the frictional contacts `contacts` (per arm, the
    /// nominal model's `grasp_kind = "contact"` grasps; empty: none) with the normal-force bounds
    /// [`Self::normal_force`] in their cones and their μ scaled by `friction_scale`.
    pub fn qp_options(
        &self,
        sys: &CooperativeSystem,
        faults: Option<&TorqueLimit>,
        contacts: &[Option<QpContact>],
    ) -> Option<QpDistributionOptions> {
        if self.kind != DistributionKind::Qp {
            return None;
        }
        let limit = self
            .torque_limit
            .as_ref()
            .or(faults)
            .cloned()
            .unwrap_or(TorqueLimit::Named("urdf".into()));
        let mut tau_max = Vec::with_capacity(sys.total_dof());
        for a in &sys.assembly().arms {
            for l in a.chain.joint_limits() {
                tau_max.push(match &limit {
                    TorqueLimit::Uniform(v) => *v,
                    TorqueLimit::Named(n) if n == "urdf" => l.effort.unwrap_or(f64::INFINITY),
                    TorqueLimit::Named(_) => f64::INFINITY,
                });
            }
        }
        Some(QpDistributionOptions {
            objective: self.objective.unwrap_or_default().into(),
            contacts: if contacts.iter().any(Option::is_some) {
                let [f_min, f_max] = self.normal_force();
                let scale = self.friction_scale.unwrap_or(1.0);
                contacts
                    .iter()
                    .map(|c| {
                        c.clone().map(|mut c| {
                            c.cone.f_min = f_min;
                            c.cone.f_max = f_max;
                            c.cone.mu *= scale;
                            c
                        })
                    })
                    .collect()
            } else {
                Vec::new()
            },
            normal_force: self.normal_force(),
            tau_min: tau_max.iter().map(|t| -t).collect(),
            tau_max,
            settings: self.settings(),
        })
    }
}

impl DistributionSpec {
    /// `[disturbance_force_bound, disturbance_torque_bound]` with the defaults (0).
    pub fn disturbance_bound(&self) -> [f64; 2] {
        [
            self.disturbance_force_bound.unwrap_or(0.0),
            self.disturbance_torque_bound.unwrap_or(0.0),
        ]
    }
}

/// Topic of the distribution program's per-step report (`coop.DistributionQp`), logged only
/// with `kind = "qp"`.
pub const QP_TOPIC: &str = "/distribution/qp";

/// The scalar fields of [`QP_TOPIC`], in order, before the per-arm `cone_active` and the
/// per-joint `torque_active` groups.
pub const QP_FIELDS: [&str; 8] = [
    "solve_us",
    "iterations",
    "programs",
    "infeasible",
    "fallback",
    "slack",
    "active_cones",
    "active_torques",
];

/// The step's values of the QP channel's layout (coop-runs `mcap_sink::qp_signal_layout`) into `out` (8 + arms + joints).
pub fn write_qp_signals(qp: &coop_system::QpDistributor, out: &mut [f64]) {
    let r = qp.report();
    let sol = qp.program().solution();
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    let head = [
        r.solve_us,
        r.iterations as f64,
        r.programs as f64,
        flag(r.infeasible),
        flag(r.fallback_pseudo_inverse),
        r.slack,
        r.active_cones as f64,
        r.active_torques as f64,
    ];
    let h = head.len();
    out[..h].copy_from_slice(&head);
    let m = sol.cone_active.len();
    for (o, a) in out[h..h + m].iter_mut().zip(&sol.cone_active) {
        *o = flag(*a);
    }
    for (o, a) in out[h + m..].iter_mut().zip(&sol.torque_active) {
        *o = flag(*a);
    }
}
