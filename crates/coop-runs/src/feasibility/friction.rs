//! The friction margin the reference needs (`coop check` on scenarios with contact grasps).
//!
//! At every evaluated sample of the sweep, the nominal model's feed-forward wrench
//! `u = Ω ẍ0d + Ψ v0 + Γ + F_d` has been distributed as `coop run` distributes it (the weighted
//! pseudo-inverse plus the internal-force set-point, `f_ee = (Gᵀ)⁺ u + (I − (Gᵀ)⁺ Gᵀ)(f_int + h)`;
//! with `[distribution] kind = "qp"` the distribution program's split `f_ee = λ + h`, with its
//! robust cones when the scenario bounds the disturbance, and no squeeze line: the program
//! chooses its own internal force).
//! The force arm i's contact exerts on the object is then `f_c,i = f_ee,i − h_i`, with
//! `h_i = M_i (G_i ẍ0d + Ġ_i v0) + C_i ẋ_i + g_i` the arm's own task-space dynamics on the
//! reference (eq. 16's arm terms). Its normal part `f_n = n · f_c` (n the contact normal in world
//! axes at the reference pose, into the object) and tangential part `f_t = f_c − f_n n` give the
//! friction margin `(μ f_n − ‖f_t‖) / (μ f_n)`, the figure a run reports as `min_friction_margin`.
//!
//! The squeeze enters linearly: with `f₁` the set-point of `simulation.squeeze = 1 N` and `N` the
//! projector onto internal forces at the sample, `f_c(s) = f_c(0) + s N f₁`. Per sample and
//! contact, the least `s ≥ 0` with `μ f_n(s) ≥ ‖f_t(s)‖` is a root of a quadratic
//! ([`least_squeeze`]); the squeeze the reference needs is the largest of them over samples and
//! contacts.

use coop_system::{ContactGrasp, CooperativeSystem, ObjectPose};
use nalgebra::{DVector, Vector3};
use serde::Serialize;

use coop_sim::ScenarioSpec;

use super::{AtTime, Feasibility};

/// One contact grasp (`grasp_kind = "contact"`) along the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactFeasibility {
    /// Arm name.
    pub arm: String,
    /// Grasp it holds.
    pub grasp: String,
    /// Friction coefficient μ.
    pub friction: f64,
    /// Smallest friction margin `(μ f_n − ‖f_t‖) / (μ f_n)` along the path with the scenario's
    /// internal force, over the samples where the contact presses (`f_n > 0`), and when.
    pub min_friction_margin: Option<AtTime>,
    /// Smallest normal force f_n (N) along the path with the scenario's internal force, and when;
    /// negative: the contact would pull (open) there.
    pub min_normal_force: Option<AtTime>,
    /// The least squeeze (N) that keeps this contact in its cone at every sample, and the sample
    /// that needs it (none when no squeeze does, or the normals cannot squeeze).
    pub required_squeeze: Option<AtTime>,
    /// The first sample at which no squeeze ≥ 0 keeps this contact in its cone (time, s).
    pub no_squeeze_holds_at: Option<f64>,
}

/// The squeeze the reference needs against the scenario's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SqueezeFeasibility {
    /// `simulation.squeeze` (N), if set.
    pub squeeze: Option<f64>,
    /// The least squeeze (N) that keeps every contact in its cone along the path, and when it is
    /// needed (none when no squeeze does or the normals cannot squeeze).
    pub required: Option<AtTime>,
    /// The arm whose contact needs [`Self::required`].
    pub required_by: Option<String>,
    /// Whether the scenario's internal force keeps every contact pressing and in its cone at
    /// every evaluated sample.
    pub suffices: bool,
}

/// The least `s ≥ 0` with `μ (α + s β) ≥ ‖γ + s δ‖` (the contact force `c0 + s d` in its cone,
/// with α, β the normal parts of c0, d and γ, δ their tangential parts), or none when no such s
/// exists. `g(s) = ‖γ + s δ‖ − μ (α + s β)` is convex, so its sublevel set {g ≤ 0} is an interval:
/// 0 when `g(0) ≤ 0`, else the smallest positive root of `‖γ + s δ‖² = μ² (α + s β)²` on the
/// pressing side `α + s β ≥ 0`.
pub fn least_squeeze(
    mu: f64,
    alpha: f64,
    beta: f64,
    gamma: &Vector3<f64>,
    delta: &Vector3<f64>,
) -> Option<f64> {
    let g = |s: f64| (gamma + delta * s).norm() - mu * (alpha + s * beta);
    if g(0.0) <= 0.0 {
        return Some(0.0);
    }
    let a = delta.norm_squared() - mu * mu * beta * beta;
    let b = 2.0 * (gamma.dot(delta) - mu * mu * alpha * beta);
    let c = gamma.norm_squared() - mu * mu * alpha * alpha;
    let scale = gamma.norm() + mu * alpha.abs() + 1.0;
    let mut roots: Vec<f64> = Vec::with_capacity(2);
    if a.abs() <= 1e-12 * (delta.norm_squared() + mu * mu * beta * beta) {
        if b != 0.0 {
            roots.push(-c / b);
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            // The stable pair of roots (no cancellation in −b ± √disc).
            let qv = -0.5 * (b + b.signum() * disc.sqrt());
            roots.push(qv / a);
            if qv != 0.0 {
                roots.push(c / qv);
            }
        }
    }
    roots.sort_by(f64::total_cmp);
    roots
        .into_iter()
        .find(|&s| s > 0.0 && alpha + s * beta >= 0.0 && g(s) <= 1e-9 * scale)
}

/// One contact's accumulators.
struct Contact {
    arm: usize,
    grasp: ContactGrasp,
    offset: usize,
    dim: usize,
    entry: ContactFeasibility,
}

/// The friction part of the sweep: per contact grasp, the margins and the squeeze needed.
pub(super) struct FrictionSweep {
    contacts: Vec<Contact>,
    /// The set-point of a 1 N squeeze (n̄), none when the normals cannot squeeze.
    unit: Option<Vec<f64>>,
    /// Samples evaluated.
    samples: usize,
    /// The split is the distribution program's (`kind = "qp"`): no squeeze line.
    program: bool,
    // scratch (n̄)
    n_unit: Vec<f64>,
    n_set: Vec<f64>,
    xdd: DVector<f64>,
}

impl FrictionSweep {
    /// The contact grasps of the scenario (none: `None`), with `unit` the set-point of a 1 N
    /// squeeze at the start pose.
    pub(super) fn new(
        s: &ScenarioSpec,
        sys: &CooperativeSystem,
        unit: Option<Vec<f64>>,
    ) -> Option<FrictionSweep> {
        let asm = sys.assembly();
        let grasps = coop_sim::setup::contact_grasps(s, &asm.object).ok()?;
        let contacts: Vec<Contact> = grasps
            .into_iter()
            .enumerate()
            .filter_map(|(i, g)| {
                let g = g?;
                let slot = &asm.arms[i];
                Some(Contact {
                    arm: i,
                    offset: slot.task_offset,
                    dim: slot.task_dim,
                    entry: ContactFeasibility {
                        arm: s.arms[i].name.clone(),
                        grasp: s.arms[i].grasp.clone(),
                        friction: g.mu,
                        min_friction_margin: None,
                        min_normal_force: None,
                        required_squeeze: None,
                        no_squeeze_holds_at: None,
                    },
                    grasp: g,
                })
            })
            .collect();
        if contacts.is_empty() {
            return None;
        }
        let nb = asm.total_task;
        Some(FrictionSweep {
            contacts,
            unit,
            samples: 0,
            program: s.distribution.kind == coop_sim::distribution::DistributionKind::Qp,
            n_unit: vec![0.0; nb],
            n_set: vec![0.0; nb],
            xdd: DVector::zeros(nb),
        })
    }

    /// One sample, after `sys.distribute` of the feed-forward wrench at the reference pose `x0`
    /// with acceleration `a` (the model updated there).
    pub(super) fn sample(
        &mut self,
        sys: &CooperativeSystem,
        x0: &ObjectPose,
        a: &DVector<f64>,
        t: f64,
    ) {
        let md = sys.model();
        let dist = sys.distribution();
        // ẍ = G ẍ0d + Ġ v0: the grasp points' accelerations on the reference.
        self.xdd.copy_from(&md.gdot_v0);
        self.xdd.gemv(1.0, &md.grasp_jacobian, a, 1.0);
        if sys
            .internal_part(dist.internal_force_setpoint.as_slice(), &mut self.n_set)
            .is_err()
        {
            return;
        }
        // The squeeze line is the pseudo-inverse's; the program chooses its own internal force.
        let unit_ok = match &self.unit {
            Some(f1) if !self.program => sys.internal_part(f1, &mut self.n_unit).is_ok(),
            _ => false,
        };
        self.samples += 1;
        let rot = x0.to_isometry().rotation;
        for c in &mut self.contacts {
            let am = sys.arm_model(c.arm);
            let mut fc = Vector3::zeros();
            let mut d1 = Vector3::zeros();
            let mut fset = Vector3::zeros();
            for k in 0..c.dim {
                let r = c.offset + k;
                let mut h = am.bias[k] + am.gravity[k];
                for j in 0..c.dim {
                    h += am.mass[(k, j)] * self.xdd[c.offset + j];
                }
                fc[k] = dist.grasp_forces[r] - h;
                d1[k] = self.n_unit[r];
                fset[k] = self.n_set[r];
            }
            let n = rot * c.grasp.normal;
            let mu = c.grasp.mu;
            let e = &mut c.entry;
            // With the scenario's internal force.
            let f_n = fc.dot(&n);
            let f_t = (fc - f_n * n).norm();
            if e.min_normal_force.map_or(true, |m| f_n < m.value) {
                e.min_normal_force = Some(AtTime { value: f_n, t });
            }
            if f_n > 0.0 {
                let margin = (mu * f_n - f_t) / (mu * f_n);
                if e.min_friction_margin.map_or(true, |m| margin < m.value) {
                    e.min_friction_margin = Some(AtTime { value: margin, t });
                }
            }
            // The line f_c(s) = f_c(0) + s N f₁.
            if !unit_ok {
                continue;
            }
            let c0 = fc - fset;
            let (alpha, beta) = (c0.dot(&n), d1.dot(&n));
            let (gamma, delta) = (c0 - alpha * n, d1 - beta * n);
            match least_squeeze(mu, alpha, beta, &gamma, &delta) {
                Some(s) => {
                    if e.required_squeeze.map_or(true, |m| s > m.value) {
                        e.required_squeeze = Some(AtTime { value: s, t });
                    }
                }
                None => {
                    e.no_squeeze_holds_at.get_or_insert(t);
                }
            }
        }
    }

    /// The findings after the sweep, and the per-contact and squeeze entries of the report.
    pub(super) fn report(self, s: &ScenarioSpec, r: &mut Feasibility) {
        let squeeze = s.simulation.squeeze;
        if self.samples == 0 {
            r.info("contact grasps: no sample evaluated, so no friction margin");
            return;
        }
        if self.program {
            r.info(
                "contact grasps: the figures below are for the distribution program's split (distribution.kind = \"qp\"), against each contact's μ; it chooses its own internal force, so no squeeze is required of simulation.squeeze",
            );
        }
        let setting = match (squeeze, &s.simulation.internal_force) {
            _ if self.program => "the program's split".to_string(),
            (Some(f), _) => format!("squeeze {f} N"),
            (None, Some(_)) => "simulation.internal_force".to_string(),
            (None, None) => "no squeeze".to_string(),
        };
        let mut suffices = true;
        for c in &self.contacts {
            let e = &c.entry;
            let mut msg = format!(
                "contact `{}` (grasp `{}`, μ {})",
                e.arm, e.grasp, e.friction
            );
            let pulls = e.min_normal_force.is_some_and(|m| m.value < 0.0);
            let slips = e.min_friction_margin.is_some_and(|m| m.value < 0.0);
            if let Some(m) = e.min_friction_margin {
                msg += &format!(
                    ": smallest friction margin along the path {:.4} at t = {:.3} s",
                    m.value, m.t
                );
            }
            if let Some(m) = e.min_normal_force {
                msg += &format!(
                    ", smallest normal force {:.4} N at t = {:.3} s",
                    m.value, m.t
                );
            }
            msg += &format!(" ({setting})");
            if let Some(m) = e.required_squeeze {
                msg += &format!("; needs squeeze ≥ {:.4} N (at t = {:.3} s)", m.value, m.t);
            }
            if pulls {
                suffices = false;
                r.warn(format!("{msg}: the contact would pull, i.e. open"));
            } else if slips {
                suffices = false;
                r.warn(format!("{msg}: outside its friction cone, it would slip"));
            } else {
                r.ok_(msg);
            }
            if let Some(t) = e.no_squeeze_holds_at {
                r.warn(format!(
                    "contact `{}`: no squeeze keeps it in its friction cone at t = {t:.3} s (the first such sample)",
                    e.arm
                ));
            }
        }
        let worst = self
            .contacts
            .iter()
            .filter_map(|c| c.entry.required_squeeze.map(|m| (m, &c.entry.arm)))
            .max_by(|a, b| a.0.value.total_cmp(&b.0.value));
        let unattainable = self
            .contacts
            .iter()
            .any(|c| c.entry.no_squeeze_holds_at.is_some());
        let method = "per sample the least s ≥ 0 with μ f_n(s) ≥ ‖f_t(s)‖ for the contact force f(s) = f(0) + s N f₁ of the feed-forward wrench, the largest over samples and contacts";
        let required = match (&self.unit, worst, unattainable) {
            _ if self.program => None,
            (None, _, _) => {
                r.info("contact grasps: the normals cannot squeeze (pushing along them is not an internal force), so no squeeze is required or possible");
                None
            }
            (Some(_), _, true) | (Some(_), None, _) => None,
            (Some(_), Some((m, arm)), false) => {
                let msg = format!(
                    "squeeze the reference needs: {:.4} N (contact `{arm}` at t = {:.3} s; {method})",
                    m.value, m.t
                );
                match squeeze {
                    Some(f) if f >= m.value => {
                        r.ok_(format!("{msg}; simulation.squeeze = {f} N suffices"))
                    }
                    Some(f) => r.warn(format!(
                        "{msg}; simulation.squeeze = {f} N is less: a contact would slip or open"
                    )),
                    None => r.warn(format!("{msg}; simulation.squeeze is not set")),
                }
                Some((m, arm.clone()))
            }
        };
        r.squeeze = Some(SqueezeFeasibility {
            squeeze,
            required: required.as_ref().map(|x| x.0),
            required_by: required.map(|x| x.1),
            suffices,
        });
        r.contacts = self.contacts.into_iter().map(|c| c.entry).collect();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_squeeze_of_simple_lines() {
        let z = Vector3::zeros();
        let t = Vector3::new(0.0, 1.0, 0.0);
        // Tangential 1 N, pure normal squeeze: s = ‖f_t‖/μ − α.
        let s = least_squeeze(0.5, 0.2, 1.0, &t, &z).unwrap();
        assert!((s - 1.8).abs() < 1e-12, "{s}");
        // Already inside the cone.
        assert_eq!(least_squeeze(0.5, 3.0, 1.0, &t, &z), Some(0.0));
        // Squeezing pulls the contact away: no s helps.
        assert_eq!(least_squeeze(0.5, 0.2, -1.0, &t, &z), None);
        // The squeeze adds tangential force too: μ s ≥ |1 + 0.25 s| → s = 1 / 0.25 = 4.
        let s = least_squeeze(0.5, 0.0, 1.0, &t, &(t * 0.25)).unwrap();
        assert!((s - 4.0).abs() < 1e-12, "{s}");
        // μ β = ‖δ‖ (the linear case): 0.5 s ≥ |1 + 0.5 s| never holds for s ≥ 0.
        assert_eq!(least_squeeze(0.5, 0.0, 1.0, &t, &(t * 0.5)), None);
        // ... while 0.5 s ≥ |1 − 0.5 s| holds from s = 1.
        let s = least_squeeze(0.5, 0.0, 1.0, &t, &(t * -0.5)).unwrap();
        assert!((s - 1.0).abs() < 1e-12, "{s}");
    }
}
