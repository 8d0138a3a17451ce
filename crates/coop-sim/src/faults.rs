//! Actuator faults, torque limits, sensor faults and grasp slips (scenario section `[faults]`).
//!
//! Applied in the run loop after wrench distribution, on the commanded joint torques, in this order:
//! actuator faults (loss of effectiveness `τ ← ρ τ`, or lock-in-place `τ ← τ(t_f)`, the torque the
//! joint had when the fault struck), then the torque limit `|τ| ≤ τ_max`. On the measurement side,
//! before the control step: the delay (the controller sees the sample of `delay` ago), then joint
//! (encoder) noise on q and q̇ and sensor noise on the object pose and velocity — on what the
//! controller measures, not on the plant state. A grasp slip moves the plant's grasp frame (the
//! controller's model keeps the grasp it was given).

use serde::{Deserialize, Serialize};

use crate::check::{finite, finite_non_negative, Invalid, ObjectDim};
use crate::rng;
use crate::SimError;

/// Kind of actuator fault.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorFaultKind {
    /// Loss of effectiveness: the joint delivers `effectiveness` × the commanded torque.
    Effectiveness,
    /// Lock-in-place: the joint's torque stays at the value it had at the fault time.
    Lock,
}

/// One actuator fault on one joint (`[[faults.actuator]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorFault {
    /// Arm name (as in `[[arms]]`).
    pub arm: String,
    /// Joint index on that arm, 0-based, base → tip.
    pub joint: usize,
    /// Fault kind.
    pub kind: ActuatorFaultKind,
    /// Time in s from which the fault acts.
    pub from: f64,
    /// For `effectiveness`: the remaining fraction ρ ∈ [0, 1].
    #[serde(default)]
    pub effectiveness: Option<f64>,
}

/// Seeded Gaussian noise on the measured object state (`[faults.sensor_noise]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorNoise {
    /// Standard deviation per object coordinate of the pose measurement (length d, each ≥ 0).
    pub position_std: Vec<f64>,
    /// Standard deviation per object coordinate of the velocity measurement (length d, each ≥ 0).
    pub velocity_std: Vec<f64>,
    /// Seed.
    #[serde(default)]
    pub seed: u64,
}

/// Seeded Gaussian noise on the measured joints (`[faults.joint_noise]`): encoder noise, the
/// same standard deviation on every joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointNoise {
    /// Standard deviation of each measured joint position (rad or m, ≥ 0).
    pub position_std: f64,
    /// Standard deviation of each measured joint velocity (rad/s or m/s, ≥ 0).
    pub velocity_std: f64,
    /// Seed.
    #[serde(default)]
    pub seed: u64,
}

/// A grasp slipping (`[[faults.grasp_slip]]`): at `from`, the arm's grasp point on the object
/// moves by `offset` (a step change of the grasp offset, in the object frame). Constrained plant
/// only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspSlip {
    /// Arm name (as in `[[arms]]`).
    pub arm: String,
    /// Time in s of the slip.
    pub from: f64,
    /// The grasp frame's displacement in the object frame, m (3 values).
    pub offset: Vec<f64>,
}

/// Torque limit: one value for every joint, or the URDF's `effort` limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TorqueLimit {
    /// The same bound |τ| ≤ value on every joint (N·m or N).
    Uniform(f64),
    /// `"urdf"`: each joint's `<limit effort>` (joints without one are unlimited).
    Named(String),
}

/// Scenario section `[faults]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// Torque limits (none by default).
    #[serde(default)]
    pub torque_limit: Option<TorqueLimit>,
    /// Actuator faults.
    #[serde(default)]
    pub actuator: Vec<ActuatorFault>,
    /// Sensor noise on the measured object state.
    #[serde(default)]
    pub sensor_noise: Option<SensorNoise>,
    /// Encoder noise on the measured joint positions and velocities.
    #[serde(default)]
    pub joint_noise: Option<JointNoise>,
    /// Measurement-to-actuation delay in s, a whole number of control periods: the command the
    /// plant receives at t is computed from the measurements of t − delay (of t = 0 before that).
    #[serde(default)]
    pub delay: Option<f64>,
    /// Grasp slips.
    #[serde(default)]
    pub grasp_slip: Vec<GraspSlip>,
}

#[derive(Debug, Clone)]
struct ResolvedFault {
    arm: usize,
    joint: usize,
    kind: ActuatorFaultKind,
    from: f64,
    rho: f64,
    active: bool,
    locked_value: f64,
}

/// What the fault stage did in one control step (for events).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FaultReport {
    /// Number of joints whose torque was clipped by the limit this step.
    pub saturated: usize,
    /// A fault became active this step: (arm index, joint index).
    pub activated: Option<(usize, usize)>,
}

/// A grasp slip resolved against the arms: (arm index, time, offset, done).
#[derive(Debug, Clone)]
struct ResolvedSlip {
    arm: usize,
    from: f64,
    offset: nalgebra::Vector3<f64>,
    done: bool,
}

/// What of the fault stage changes in a run (a part of a simulation's state): which actuator
/// faults are active with their locked torques, and which grasp slips happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultState {
    active: Vec<bool>,
    locked: Vec<f64>,
    slipped: Vec<bool>,
}

/// Fault stage, resolved against the arms of a scenario.
#[derive(Debug, Clone)]
pub struct Faults {
    faults: Vec<ResolvedFault>,
    limits: Vec<Vec<f64>>,
    noise: Option<(Vec<f64>, Vec<f64>, u64)>,
    joint_noise: Option<JointNoise>,
    slips: Vec<ResolvedSlip>,
}

impl Faults {
    /// Resolves the config: `arm_names[i]` and `dofs[i]` name and size each arm, `urdf_effort[i][j]`
    /// is joint j's URDF effort limit, `d` is the object dimension.
    pub fn new(
        spec: &FaultSpec,
        arm_names: &[String],
        dofs: &[usize],
        urdf_effort: &[Vec<Option<f64>>],
        d: usize,
    ) -> Result<Faults, SimError> {
        check_in(spec, arm_names, Some(dofs), &mut ObjectDim::new(Some(d)))
            .map_err(|e| SimError::Config(e.to_string()))?;
        let faults = spec
            .actuator
            .iter()
            .map(|f| ResolvedFault {
                arm: arm_names.iter().position(|n| *n == f.arm).unwrap_or(0),
                joint: f.joint,
                kind: f.kind,
                from: f.from,
                rho: match f.kind {
                    ActuatorFaultKind::Effectiveness => f.effectiveness.unwrap_or(1.0),
                    ActuatorFaultKind::Lock => 1.0,
                },
                active: false,
                locked_value: 0.0,
            })
            .collect();
        let limits = match &spec.torque_limit {
            Some(TorqueLimit::Uniform(v)) => dofs.iter().map(|&n| vec![*v; n]).collect(),
            Some(TorqueLimit::Named(_)) => urdf_effort
                .iter()
                .map(|arm| arm.iter().map(|e| e.unwrap_or(f64::INFINITY)).collect())
                .collect(),
            None => dofs.iter().map(|&n| vec![f64::INFINITY; n]).collect(),
        };
        let noise = spec
            .sensor_noise
            .as_ref()
            .map(|n| (n.position_std.clone(), n.velocity_std.clone(), n.seed));
        let slips = spec
            .grasp_slip
            .iter()
            .map(|g| ResolvedSlip {
                arm: arm_names.iter().position(|n| *n == g.arm).unwrap_or(0),
                from: g.from,
                offset: nalgebra::Vector3::from_column_slice(&g.offset),
                done: false,
            })
            .collect();
        Ok(Faults {
            faults,
            limits,
            noise,
            joint_noise: spec.joint_noise.clone(),
            slips,
        })
    }

    /// True when no fault, limit or noise is configured (the delay is not a fault of this stage).
    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
            && self.noise.is_none()
            && self.joint_noise.is_none()
            && self.slips.is_empty()
            && self.limits.iter().flatten().all(|l| l.is_infinite())
    }

    /// The grasp slips due at time `t` that have not happened yet, marked as done: (arm index,
    /// offset in the object frame).
    pub fn due_slips(
        &mut self,
        t: f64,
    ) -> impl Iterator<Item = (usize, nalgebra::Vector3<f64>)> + '_ {
        self.slips.iter_mut().filter_map(move |s| {
            (!s.done && t >= s.from).then(|| {
                s.done = true;
                (s.arm, s.offset)
            })
        })
    }

    /// The stage's state ([`FaultState`]). The noise streams have none: they are counter-based,
    /// keyed on the control step.
    pub fn save(&self) -> FaultState {
        FaultState {
            active: self.faults.iter().map(|f| f.active).collect(),
            locked: self.faults.iter().map(|f| f.locked_value).collect(),
            slipped: self.slips.iter().map(|s| s.done).collect(),
        }
    }

    /// Restores a [`FaultState`] of the same scenario (same faults and slips).
    pub fn load(&mut self, s: &FaultState) -> Result<(), SimError> {
        let n = self.faults.len();
        if s.active.len() != n || s.locked.len() != n || s.slipped.len() != self.slips.len() {
            return Err(SimError::Config(format!(
                "set_state: the state has {} actuator faults and {} grasp slips, the simulation {n} and {}",
                s.active.len(),
                s.slipped.len(),
                self.slips.len()
            )));
        }
        for (i, f) in self.faults.iter_mut().enumerate() {
            f.active = s.active[i];
            f.locked_value = s.locked[i];
        }
        for (sl, &done) in self.slips.iter_mut().zip(&s.slipped) {
            sl.done = done;
        }
        Ok(())
    }

    /// Adds the seeded encoder noise of control step `k` to the measured joints `q` and `qd`.
    pub fn add_joint_noise(&self, k: u64, q: &mut [f64], qd: &mut [f64]) {
        if let Some(n) = &self.joint_noise {
            // Channels above the object's (0..12) so that one seed gives independent streams.
            let base = 1 << 20;
            let len = q.len() as u64;
            for (i, v) in q.iter_mut().enumerate() {
                *v += n.position_std * rng::gaussian(n.seed, k, base + i as u64);
            }
            for (i, v) in qd.iter_mut().enumerate() {
                *v += n.velocity_std * rng::gaussian(n.seed, k, base + len + i as u64);
            }
        }
    }

    /// Applies faults and limits at time `t` to the commanded torques `tau[arm]` in place.
    pub fn apply_torques(&mut self, t: f64, tau: &mut [nalgebra::DVector<f64>]) -> FaultReport {
        let mut report = FaultReport::default();
        for f in &mut self.faults {
            if t < f.from {
                continue;
            }
            let v = &mut tau[f.arm][f.joint];
            if !f.active {
                f.active = true;
                f.locked_value = *v;
                report.activated = Some((f.arm, f.joint));
            }
            match f.kind {
                ActuatorFaultKind::Effectiveness => *v *= f.rho,
                ActuatorFaultKind::Lock => *v = f.locked_value,
            }
        }
        for (arm, lim) in tau.iter_mut().zip(&self.limits) {
            for (v, l) in arm.iter_mut().zip(lim) {
                if v.abs() > *l {
                    *v = v.signum() * l;
                    report.saturated += 1;
                }
            }
        }
        report
    }

    /// Adds the seeded sensor noise of control step `k` to the measured pose `x` and velocity `v`.
    pub fn add_sensor_noise(&self, k: u64, x: &mut [f64], v: &mut [f64]) {
        if let Some((ps, vs, seed)) = &self.noise {
            let d = x.len();
            for i in 0..d {
                x[i] += ps[i] * rng::gaussian(*seed, k, i as u64);
                v[i] += vs[i] * rng::gaussian(*seed, k, (d + i) as u64);
            }
        }
    }
}

/// The measurement delay of `faults.delay`: a ring of the last d + 1 samples of the measured
/// quantities (q, q̇, the object pose and velocity), preallocated; the controller at step k reads
/// the sample of step max(k − d, 0).
#[derive(Debug, Clone)]
pub struct MeasurementDelay {
    periods: u64,
    lens: [usize; 4],
    stride: usize,
    ring: Vec<f64>,
}

impl MeasurementDelay {
    /// A delay of `periods` control periods over samples made of four parts of lengths `lens`.
    pub fn new(periods: u64, lens: [usize; 4]) -> MeasurementDelay {
        let stride = lens.iter().sum();
        let slots = if periods == 0 {
            0
        } else {
            periods as usize + 1
        };
        MeasurementDelay {
            periods,
            lens,
            stride,
            ring: vec![0.0; slots * stride],
        }
    }

    /// The stored samples (a part of a simulation's state; empty without a delay).
    pub fn ring(&self) -> &[f64] {
        &self.ring
    }

    /// Restores the stored samples of a state of the same scenario.
    pub fn set_ring(&mut self, ring: &[f64]) -> Result<(), SimError> {
        if ring.len() != self.ring.len() {
            return Err(SimError::Config(format!(
                "set_state: the state's delay line holds {} numbers, the simulation's {}",
                ring.len(),
                self.ring.len()
            )));
        }
        self.ring.copy_from_slice(ring);
        Ok(())
    }

    /// Stores the sample `now` of step `k` and copies into `out` the one the controller sees at
    /// step k: the sample of step max(k − d, 0), whose index it returns.
    pub fn sample(&mut self, k: u64, now: [&[f64]; 4], out: [&mut [f64]; 4]) -> u64 {
        if self.periods == 0 {
            for (o, n) in out.into_iter().zip(now) {
                o.copy_from_slice(n);
            }
            return k;
        }
        let slots = self.periods + 1;
        let mut at = (k % slots) as usize * self.stride;
        for (n, len) in now.iter().zip(self.lens) {
            self.ring[at..at + len].copy_from_slice(n);
            at += len;
        }
        let seen = k.saturating_sub(self.periods);
        let mut at = (seen % slots) as usize * self.stride;
        for (o, len) in out.into_iter().zip(self.lens) {
            o.copy_from_slice(&self.ring[at..at + len]);
            at += len;
        }
        seen
    }
}

/// The checks of [`crate::validate::faults`], with the object dimension shared with the
/// scenario's other object-coordinate vectors.
pub(crate) fn check_in(
    spec: &FaultSpec,
    arm_names: &[String],
    dofs: Option<&[usize]>,
    dim: &mut ObjectDim,
) -> Result<(), Invalid> {
    for (k, f) in spec.actuator.iter().enumerate() {
        let key = |field: &str| format!("faults.actuator[{k}].{field}");
        let arm = arm_names.iter().position(|n| *n == f.arm).ok_or_else(|| {
            Invalid::new(
                key("arm"),
                format!(
                    "\"{}\" names no arm (arms: {})",
                    f.arm,
                    arm_names.join(", ")
                ),
            )
        })?;
        if let Some(n) = dofs.map(|d| d[arm]) {
            if f.joint >= n {
                return Err(Invalid::new(
                    key("joint"),
                    format!(
                        "is {} but arm \"{}\" has {n} joints (0-based index)",
                        f.joint, f.arm
                    ),
                ));
            }
        }
        finite(&key("from"), &[f.from])?;
        if f.kind == ActuatorFaultKind::Effectiveness {
            let r = f.effectiveness.ok_or_else(|| {
                Invalid::new(
                    key("effectiveness"),
                    "kind = \"effectiveness\" needs `effectiveness`",
                )
            })?;
            if !(0.0..=1.0).contains(&r) {
                return Err(Invalid::new(
                    key("effectiveness"),
                    format!("{r} is outside [0, 1]"),
                ));
            }
        }
    }
    match &spec.torque_limit {
        Some(TorqueLimit::Uniform(v)) if !(v.is_finite() && *v > 0.0) => {
            return Err(Invalid::new(
                "faults.torque_limit",
                format!("{v} must be a finite number > 0"),
            ))
        }
        Some(TorqueLimit::Named(s)) if s != "urdf" => {
            return Err(Invalid::new(
                "faults.torque_limit",
                format!("\"{s}\": expected a number or \"urdf\""),
            ))
        }
        _ => {}
    }
    if let Some(n) = &spec.joint_noise {
        for (key, v) in [
            ("faults.joint_noise.position_std", n.position_std),
            ("faults.joint_noise.velocity_std", n.velocity_std),
        ] {
            finite_non_negative(key, &[v])?;
        }
    }
    for (k, g) in spec.grasp_slip.iter().enumerate() {
        let key = |field: &str| format!("faults.grasp_slip[{k}].{field}");
        if !arm_names.contains(&g.arm) {
            return Err(Invalid::new(
                key("arm"),
                format!(
                    "\"{}\" names no arm (arms: {})",
                    g.arm,
                    arm_names.join(", ")
                ),
            ));
        }
        finite(&key("from"), &[g.from])?;
        if g.offset.len() != 3 {
            return Err(Invalid::new(
                key("offset"),
                format!(
                    "has {} values; expected 3 (x, y, z in the object frame, m)",
                    g.offset.len()
                ),
            ));
        }
        finite(&key("offset"), &g.offset)?;
    }
    if let Some(n) = &spec.sensor_noise {
        for (key, v) in [
            ("faults.sensor_noise.position_std", &n.position_std),
            ("faults.sensor_noise.velocity_std", &n.velocity_std),
        ] {
            dim.check(key, v)?;
            finite_non_negative(key, v)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    fn names() -> Vec<String> {
        vec!["left".into(), "right".into()]
    }

    #[test]
    fn effectiveness_lock_and_limits() {
        let spec = FaultSpec {
            torque_limit: Some(TorqueLimit::Uniform(5.0)),
            actuator: vec![
                ActuatorFault {
                    arm: "left".into(),
                    joint: 1,
                    kind: ActuatorFaultKind::Effectiveness,
                    from: 1.0,
                    effectiveness: Some(0.5),
                },
                ActuatorFault {
                    arm: "right".into(),
                    joint: 0,
                    kind: ActuatorFaultKind::Lock,
                    from: 2.0,
                    effectiveness: None,
                },
            ],
            ..Default::default()
        };
        let mut f =
            Faults::new(&spec, &names(), &[2, 2], &[vec![None; 2], vec![None; 2]], 3).unwrap();
        let mut tau = vec![
            DVector::from_vec(vec![1.0, 2.0]),
            DVector::from_vec(vec![3.0, 9.0]),
        ];
        let r = f.apply_torques(0.5, &mut tau);
        assert_eq!(tau[0].as_slice(), &[1.0, 2.0]);
        assert_eq!(tau[1].as_slice(), &[3.0, 5.0]);
        assert_eq!(r.saturated, 1);
        let mut tau = vec![
            DVector::from_vec(vec![1.0, 2.0]),
            DVector::from_vec(vec![3.0, 1.0]),
        ];
        let r = f.apply_torques(1.5, &mut tau);
        assert_eq!(tau[0].as_slice(), &[1.0, 1.0]);
        assert_eq!(r.activated, Some((0, 1)));
        let mut tau = vec![
            DVector::from_vec(vec![1.0, 2.0]),
            DVector::from_vec(vec![-4.0, 1.0]),
        ];
        f.apply_torques(2.0, &mut tau);
        let mut tau = vec![
            DVector::from_vec(vec![1.0, 2.0]),
            DVector::from_vec(vec![7.0, 1.0]),
        ];
        f.apply_torques(2.5, &mut tau);
        assert_eq!(tau[1][0], -4.0, "locked at the value it had at t = 2");
    }

    #[test]
    fn bad_fault_configs() {
        let mk = |arm: &str, joint, rho| FaultSpec {
            actuator: vec![ActuatorFault {
                arm: arm.into(),
                joint,
                kind: ActuatorFaultKind::Effectiveness,
                from: 0.0,
                effectiveness: rho,
            }],
            ..Default::default()
        };
        let e = |s: FaultSpec| {
            Faults::new(&s, &names(), &[2, 2], &[vec![None; 2], vec![None; 2]], 3)
                .unwrap_err()
                .to_string()
        };
        assert!(e(mk("middle", 0, Some(0.5))).contains("names no arm"));
        assert!(e(mk("left", 2, Some(0.5))).contains("has 2 joints"));
        assert!(e(mk("left", 0, Some(1.5))).contains("outside [0, 1]"));
        assert!(e(mk("left", 0, None)).contains("needs `effectiveness`"));
    }

    #[test]
    fn the_delay_line_returns_the_sample_of_d_steps_ago() {
        let mut d = MeasurementDelay::new(3, [1, 2, 0, 1]);
        let mut seen = Vec::new();
        for k in 0..8u64 {
            let v = k as f64;
            let (mut a, mut b, mut c, mut e) = ([0.0], [0.0; 2], [0.0; 0], [0.0]);
            let s = d.sample(
                k,
                [&[v], &[v, -v], &[], &[2.0 * v]],
                [&mut a, &mut b, &mut c, &mut e],
            );
            assert_eq!(
                (a[0], b, e[0]),
                (s as f64, [s as f64, -(s as f64)], 2.0 * s as f64)
            );
            seen.push(s);
        }
        assert_eq!(seen, [0, 0, 0, 0, 1, 2, 3, 4]);
        let mut none = MeasurementDelay::new(0, [1, 0, 0, 0]);
        let mut a = [0.0];
        assert_eq!(
            none.sample(
                7,
                [&[7.0], &[], &[], &[]],
                [&mut a, &mut [], &mut [], &mut []]
            ),
            7
        );
        assert_eq!(a, [7.0]);
    }

    #[test]
    fn joint_noise_and_slips() {
        let spec = FaultSpec {
            joint_noise: Some(JointNoise {
                position_std: 1e-4,
                velocity_std: 0.0,
                seed: 3,
            }),
            grasp_slip: vec![GraspSlip {
                arm: "right".into(),
                from: 1.0,
                offset: vec![0.0, 0.005, 0.0],
            }],
            ..Default::default()
        };
        let mut f =
            Faults::new(&spec, &names(), &[2, 2], &[vec![None; 2], vec![None; 2]], 3).unwrap();
        assert!(!f.is_empty());
        let (mut q, mut qd) = ([0.0; 4], [0.0; 4]);
        f.add_joint_noise(2, &mut q, &mut qd);
        assert!(q.iter().all(|v| *v != 0.0 && v.abs() < 1e-3), "{q:?}");
        assert_eq!(qd, [0.0; 4]);
        let (mut q2, mut qd2) = ([0.0; 4], [0.0; 4]);
        f.add_joint_noise(2, &mut q2, &mut qd2);
        assert_eq!(q, q2, "a pure function of the seed and the step");
        assert_eq!(f.due_slips(0.5).count(), 0);
        let due: Vec<_> = f.due_slips(1.0).collect();
        assert_eq!(due.len(), 1);
        assert_eq!(due[0].0, 1);
        assert_eq!(due[0].1.y, 0.005);
        assert_eq!(f.due_slips(2.0).count(), 0, "a slip happens once");
    }

    #[test]
    fn urdf_limits_and_noise() {
        let spec = FaultSpec {
            torque_limit: Some(TorqueLimit::Named("urdf".into())),
            sensor_noise: Some(SensorNoise {
                position_std: vec![1e-3; 3],
                velocity_std: vec![0.0; 3],
                seed: 1,
            }),
            ..Default::default()
        };
        let mut f = Faults::new(
            &spec,
            &names(),
            &[2, 2],
            &[vec![Some(1.0), None], vec![None, None]],
            3,
        )
        .unwrap();
        let mut tau = vec![
            DVector::from_vec(vec![3.0, 30.0]),
            DVector::from_vec(vec![3.0, 1.0]),
        ];
        f.apply_torques(0.0, &mut tau);
        assert_eq!(tau[0].as_slice(), &[1.0, 30.0]);
        let (mut x, mut v) = ([0.0; 3], [0.0; 3]);
        f.add_sensor_noise(5, &mut x, &mut v);
        assert!(x.iter().all(|a| *a != 0.0 && a.abs() < 1e-2));
        assert_eq!(v, [0.0; 3]);
    }
}
