//! Sliding-mode differentiators, elementwise over fixed-size vectors, advanced by explicit Euler at the
//! control period.

use nalgebra::SVector;

use crate::error::{ControlError, GainError};
use crate::math::{sign, Power};
use crate::snapshot::{push, push_flag, StateReader};

/// Second-order non-recursive sliding-mode differentiator (eq. 25, Perruquetti et al. 2008):
/// `ζ1̇ = ζ2 − k1 |ζ1 − f|^β1 sign(ζ1 − f)`, `ζ2̇ = −k2 |ζ1 − f|^β2 sign(ζ1 − f)`, β1 = β, β2 = 2β − 1.
/// After convergence ζ1 ≈ f and ζ2 ≈ ḟ (eq. 27).
#[derive(Debug, Clone, PartialEq)]
pub struct NonRecursiveDifferentiator<const D: usize> {
    k1: f64,
    k2: f64,
    beta1: Power,
    /// ζ1: estimate of f.
    pub zeta1: SVector<f64, D>,
    /// ζ2: estimate of ḟ.
    pub zeta2: SVector<f64, D>,
    initialized: bool,
}

impl<const D: usize> NonRecursiveDifferentiator<D> {
    /// A differentiator with gains k1, k2 (A of eq. 26 Hurwitz: k1, k2 > 0) and β ∈ (0.5, 1).
    pub fn new(k1: f64, k2: f64, beta: f64) -> Result<Self, GainError> {
        if !(k1.is_finite() && k2.is_finite() && k1 > 0.0 && k2 > 0.0) {
            return Err(GainError::NonHurwitz {
                gain: "differentiator.k1,k2",
                k1,
                k2,
            });
        }
        if !(beta > 0.5 && beta < 1.0) {
            return Err(GainError::BetaOutOfRange {
                gain: "differentiator.beta",
                value: beta,
            });
        }
        Ok(Self {
            k1,
            k2,
            beta1: Power::new(beta),
            zeta1: SVector::zeros(),
            zeta2: SVector::zeros(),
            initialized: false,
        })
    }

    /// Forgets the state; the next `update` starts from ζ1 = f, ζ2 = 0.
    pub fn reset(&mut self) {
        self.zeta1 = SVector::zeros();
        self.zeta2 = SVector::zeros();
        self.initialized = false;
    }

    /// Sets the state explicitly.
    pub fn set_state(&mut self, zeta1: SVector<f64, D>, zeta2: SVector<f64, D>) {
        self.zeta1 = zeta1;
        self.zeta2 = zeta2;
        self.initialized = true;
    }

    /// Whether the state has been set (by `set_state` or a first `update`).
    pub fn is_initialized(&self) -> bool {
        self.initialized
    }

    /// Appends ζ1, ζ2 and the initialised flag to a controller state.
    pub fn save(&self, out: &mut Vec<f64>) {
        push(out, &self.zeta1);
        push(out, &self.zeta2);
        push_flag(out, self.initialized);
    }

    /// Reads what [`Self::save`] wrote.
    pub fn load(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError> {
        self.zeta1 = r.vector()?;
        self.zeta2 = r.vector()?;
        self.initialized = r.flag()?;
        Ok(())
    }

    /// One Euler step of length `dt` driven by the sample `f` (taken at the start of the step).
    pub fn update(&mut self, dt: f64, f: &SVector<f64, D>) {
        if !self.initialized {
            self.set_state(*f, SVector::zeros());
        }
        for i in 0..D {
            let d = self.zeta1[i] - f[i];
            let a = d.abs();
            let p1 = self.beta1.abs_pow(a); // |d|^β
                                            // |d|^(2β−1) = (|d|^β)² / |d|: one power for both exponents.
            let p2 = if a > 0.0 { p1 * p1 / a } else { 0.0 };
            let s = sign(d);
            let dz1 = self.zeta2[i] - self.k1 * p1 * s;
            let dz2 = -self.k2 * p2 * s;
            self.zeta1[i] += dt * dz1;
            self.zeta2[i] += dt * dz2;
        }
    }
}

/// First-order robust exact differentiator (Levant 1998), Remark 3 / eq. (51) read properly:
/// `β̇ = μ − l1 |β − f|^½ sign(β − f)`, `μ̇ = −l2 sign(β − f)`; β ≈ f, μ ≈ ḟ.
/// For |f̈| ≤ L, Levant's gains are l1 = 1.5 √L, l2 = 1.1 L.
#[derive(Debug, Clone, PartialEq)]
pub struct LevantDifferentiator<const D: usize> {
    l1: f64,
    l2: f64,
    /// β: estimate of f.
    pub value: SVector<f64, D>,
    /// μ: estimate of ḟ.
    pub derivative: SVector<f64, D>,
    initialized: bool,
}

impl<const D: usize> LevantDifferentiator<D> {
    /// A differentiator with gains l1, l2 > 0.
    pub fn new(l1: f64, l2: f64) -> Result<Self, GainError> {
        for (gain, v) in [("levant.l1", l1), ("levant.l2", l2)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(GainError::NotPositive { gain, value: v });
            }
        }
        Ok(Self {
            l1,
            l2,
            value: SVector::zeros(),
            derivative: SVector::zeros(),
            initialized: false,
        })
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.value = SVector::zeros();
        self.derivative = SVector::zeros();
        self.initialized = false;
    }

    /// Whether the state has been set.
    pub fn is_initialized(&self) -> bool {
        self.initialized
    }

    /// Appends β, μ and the initialised flag to a controller state.
    pub fn save(&self, out: &mut Vec<f64>) {
        push(out, &self.value);
        push(out, &self.derivative);
        push_flag(out, self.initialized);
    }

    /// Reads what [`Self::save`] wrote.
    pub fn load(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError> {
        self.value = r.vector()?;
        self.derivative = r.vector()?;
        self.initialized = r.flag()?;
        Ok(())
    }

    /// Sets β = `value`, μ = `derivative` (e.g. from an analytic first guess).
    pub fn set_state(&mut self, value: SVector<f64, D>, derivative: SVector<f64, D>) {
        self.value = value;
        self.derivative = derivative;
        self.initialized = true;
    }

    /// One Euler step of length `dt` driven by the sample `f`; starts from β = f, μ = 0 if unset.
    pub fn update(&mut self, dt: f64, f: &SVector<f64, D>) {
        if !self.initialized {
            self.set_state(*f, SVector::zeros());
        }
        for i in 0..D {
            let d = self.value[i] - f[i];
            let s = sign(d);
            let db = self.derivative[i] - self.l1 * d.abs().sqrt() * s;
            let dm = -self.l2 * s;
            self.value[i] += dt * db;
            self.derivative[i] += dt * dm;
        }
    }
}
