//! The environment's disturbance wrench F_d(t) on the object (docs/paper.md eq. 12–17: `Ω v̇0 + Ψ v0 + Γ = u − F_d`).
//!
//! F_d(t) is a sum of constants, sinusoids `a sin(ω t + φ)`, steps `a·[t ≥ t_s]` and seeded
//! Gaussian noise held piecewise constant over intervals of `1 / sample_rate` seconds. Every term is
//! a pure function of `t`, so adaptive integrators that evaluate trial times see one consistent
//! F_d. Components are in object coordinates (planar `[f_x, f_y, τ_z]`, spatial `[f; τ]`, world
//! axes, torque about the object frame origin).

use serde::{Deserialize, Serialize};

use crate::check::{finite, finite_non_negative, Invalid, ObjectDim};
use crate::rng;
use crate::SimError;

/// One sinusoid `amplitude ⊙ sin(omega·t + phase)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sinusoid {
    /// Amplitude per component (length d).
    pub amplitude: Vec<f64>,
    /// Angular frequency ω in rad/s (shared by all components).
    pub omega: f64,
    /// Phase φ per component in rad (length d; default zeros). `cos` is `sin` with φ = π/2.
    #[serde(default)]
    pub phase: Option<Vec<f64>>,
}

/// A step `value` switched on at `time`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// Switch-on time in s.
    pub time: f64,
    /// Value per component (length d) from `time` on.
    pub value: Vec<f64>,
}

/// Seeded Gaussian noise, held constant over each interval of `1 / sample_rate` s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    /// Standard deviation per component (length d, each ≥ 0).
    pub std: Vec<f64>,
    /// Rate in Hz at which a new sample is drawn (> 0).
    pub sample_rate: f64,
    /// Seed of the counter-based generator.
    #[serde(default)]
    pub seed: u64,
}

/// Scenario section `[disturbance]`: F_d(t) as a sum of terms (all optional).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// Constant part (length d).
    #[serde(default)]
    pub constant: Option<Vec<f64>>,
    /// Sinusoids.
    #[serde(default)]
    pub sinusoids: Vec<Sinusoid>,
    /// Steps.
    #[serde(default)]
    pub steps: Vec<Step>,
    /// Noise.
    #[serde(default)]
    pub noise: Option<Noise>,
}

/// Evaluator of F_d(t), validated for one object dimension `d`. Holds no heap state that
/// evaluation touches besides its own term lists.
#[derive(Debug, Clone)]
pub struct Disturbance {
    d: usize,
    constant: Vec<f64>,
    sinusoids: Vec<(Vec<f64>, f64, Vec<f64>)>,
    steps: Vec<(f64, Vec<f64>)>,
    noise: Option<(Vec<f64>, f64, u64)>,
}

impl Disturbance {
    /// Builds the evaluator from its config for an object with `d` coordinates.
    pub fn new(spec: &DisturbanceSpec, d: usize) -> Result<Disturbance, SimError> {
        check_in(spec, &mut ObjectDim::new(Some(d)))
            .map_err(|e| SimError::Config(e.to_string()))?;
        let constant = spec.constant.clone().unwrap_or_else(|| vec![0.0; d]);
        let sinusoids = spec
            .sinusoids
            .iter()
            .map(|s| {
                let phase = s.phase.clone().unwrap_or_else(|| vec![0.0; d]);
                (s.amplitude.clone(), s.omega, phase)
            })
            .collect();
        let steps = spec
            .steps
            .iter()
            .map(|s| (s.time, s.value.clone()))
            .collect();
        let noise = spec
            .noise
            .as_ref()
            .map(|n| (n.std.clone(), n.sample_rate, n.seed));
        Ok(Disturbance {
            d,
            constant,
            sinusoids,
            steps,
            noise,
        })
    }

    /// Number of components d.
    pub fn dim(&self) -> usize {
        self.d
    }

    /// Writes F_d(t) into `out` (length d). Allocation-free.
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.d);
        out.copy_from_slice(&self.constant);
        for (a, w, p) in &self.sinusoids {
            for i in 0..self.d {
                out[i] += a[i] * (w * t + p[i]).sin();
            }
        }
        for (ts, v) in &self.steps {
            if t >= *ts {
                for i in 0..self.d {
                    out[i] += v[i];
                }
            }
        }
        if let Some((std, rate, seed)) = &self.noise {
            let k = (t * rate).floor().max(0.0) as u64;
            for i in 0..self.d {
                if std[i] != 0.0 {
                    out[i] += std[i] * rng::gaussian(*seed, k, i as u64);
                }
            }
        }
    }

    /// Writes dF_d/dt at `t` into `out` for the deterministic terms (sinusoids; constants, steps and
    /// held noise have zero derivative almost everywhere). Used to report max|Θ̇| bounds.
    pub fn eval_rate(&self, t: f64, out: &mut [f64]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        for (a, w, p) in &self.sinusoids {
            for i in 0..self.d {
                out[i] += a[i] * w * (w * t + p[i]).cos();
            }
        }
    }
}

/// The checks of [`crate::validate::disturbance`], with the object dimension shared with the
/// scenario's other object-coordinate vectors.
pub(crate) fn check_in(spec: &DisturbanceSpec, dim: &mut ObjectDim) -> Result<(), Invalid> {
    if let Some(c) = &spec.constant {
        dim.check("disturbance.constant", c)?;
    }
    for (k, s) in spec.sinusoids.iter().enumerate() {
        dim.check(
            &format!("disturbance.sinusoids[{k}].amplitude"),
            &s.amplitude,
        )?;
        finite(&format!("disturbance.sinusoids[{k}].omega"), &[s.omega])?;
        if let Some(p) = &s.phase {
            dim.check(&format!("disturbance.sinusoids[{k}].phase"), p)?;
        }
    }
    for (k, s) in spec.steps.iter().enumerate() {
        dim.check(&format!("disturbance.steps[{k}].value"), &s.value)?;
        finite(&format!("disturbance.steps[{k}].time"), &[s.time])?;
    }
    if let Some(n) = &spec.noise {
        dim.check("disturbance.noise.std", &n.std)?;
        finite_non_negative("disturbance.noise.std", &n.std)?;
        if !(n.sample_rate.is_finite() && n.sample_rate > 0.0) {
            return Err(Invalid::new(
                "disturbance.noise.sample_rate",
                format!("must be a finite number > 0 (Hz), got {}", n.sample_rate),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> DisturbanceSpec {
        DisturbanceSpec {
            sinusoids: vec![Sinusoid {
                amplitude: vec![0.2, 0.2, 0.0],
                omega: 1.0,
                phase: Some(vec![0.0, std::f64::consts::FRAC_PI_2, 0.0]),
            }],
            ..Default::default()
        }
    }

    #[test]
    fn paper_disturbance_matches_formula() {
        let d = Disturbance::new(&paper(), 3).unwrap();
        let mut f = [0.0; 3];
        for k in 0..100 {
            let t = 0.37 * k as f64;
            d.eval(t, &mut f);
            assert!((f[0] - 0.2 * t.sin()).abs() < 1e-15);
            assert!((f[1] - 0.2 * t.cos()).abs() < 1e-14);
            assert_eq!(f[2], 0.0);
        }
    }

    #[test]
    fn steps_constants_and_noise() {
        let spec = DisturbanceSpec {
            constant: Some(vec![1.0, 0.0, 0.0]),
            steps: vec![Step {
                time: 2.0,
                value: vec![0.0, 3.0, 0.0],
            }],
            noise: Some(Noise {
                std: vec![0.0, 0.0, 0.5],
                sample_rate: 10.0,
                seed: 9,
            }),
            ..Default::default()
        };
        let d = Disturbance::new(&spec, 3).unwrap();
        let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
        d.eval(1.99, &mut a);
        assert_eq!(a[0], 1.0);
        assert_eq!(a[1], 0.0);
        d.eval(2.0, &mut b);
        assert_eq!(b[1], 3.0);
        // Noise held over 0.1-s intervals, a pure function of t.
        d.eval(0.51, &mut a);
        d.eval(0.59, &mut b);
        assert_eq!(a[2], b[2]);
        assert_ne!(a[2], 0.0);
        d.eval(0.61, &mut b);
        assert_ne!(a[2], b[2]);
    }

    #[test]
    fn wrong_length_is_an_error() {
        let mut spec = paper();
        spec.sinusoids[0].amplitude.pop();
        let e = Disturbance::new(&spec, 3).unwrap_err().to_string();
        assert!(e.contains("sinusoids[0].amplitude"), "{e}");
    }
}
