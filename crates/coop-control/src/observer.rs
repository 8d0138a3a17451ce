//! Disturbance observers for `Θ = −Ω⁻¹ F_d` in `v̇0 = Ω⁻¹u + Υ + Θ` (eq. 17).
//!
//! Both observers are used in two halves per control sample, so that u can depend on Θ̂:
//! `estimate(v0)` gives Θ̂ at the sample, then `advance(dt, v0, Ω⁻¹u + Υ)` integrates the internal
//! state over the control period (explicit Euler) once u is known.

use nalgebra::SVector;

use crate::differentiator::NonRecursiveDifferentiator;
use crate::error::{ControlError, GainError};
use crate::gains::{FtdoGains, LinearDobGains, ObserverConfig};
use crate::math::{sign, Power};
use crate::model::{check_finite, PreparedModel};
use crate::snapshot::{push, push_flag, StateReader};

/// The common interface of the disturbance observers.
pub trait DisturbanceObserver<const D: usize> {
    /// Forgets all state; the next `estimate` re-initialises from the measured v0 with Θ̂ = 0.
    fn reset(&mut self);
    /// Θ̂ at the current sample (0 before the first `advance`: the state starts at Θ̂ = 0).
    fn estimate(&self, v0: &SVector<f64, D>) -> SVector<f64, D>;
    /// Advances the observer over `dt` with the known acceleration `Ω⁻¹u + Υ` held over the period.
    fn advance(&mut self, dt: f64, v0: &SVector<f64, D>, nominal_acceleration: &SVector<f64, D>);

    /// Both halves in one call: returns Θ̂ at the sample for the wrench `u` applied over `dt`.
    fn observe(
        &mut self,
        dt: f64,
        v0: &SVector<f64, D>,
        model: &PreparedModel<D>,
        u: &SVector<f64, D>,
    ) -> Result<SVector<f64, D>, ControlError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ControlError::BadTimeStep { dt });
        }
        check_finite("state.velocity", v0.as_slice())?;
        check_finite("u", u.as_slice())?;
        let theta = self.estimate(v0);
        let a = model.nominal_acceleration(u);
        self.advance(dt, v0, &a);
        Ok(theta)
    }
}

/// Finite-time disturbance observer (eq. 19–28):
/// `v̂0̇ = Ω⁻¹u + Υ + Θ̂` (19); the differentiator (25) on `ṽ0 = v0 − v̂0` gives ζ2 ≈ `ṽ0̇ = Θ̃`;
/// `Θ̂ = ê + φ v0 + (δ+ν) ∫ sign(ζ2) + l ∫ ζ2^[γ1]`, `ê̇ = −φ (Ω⁻¹u + Υ + Θ̂)` (28).
#[derive(Debug, Clone, PartialEq)]
pub struct Ftdo<const D: usize> {
    gains: FtdoGains,
    gamma1: Power,
    differentiator: NonRecursiveDifferentiator<D>,
    v_hat: SVector<f64, D>,
    e_hat: SVector<f64, D>,
    int_sign: SVector<f64, D>,
    int_pow: SVector<f64, D>,
    theta_hat: SVector<f64, D>,
    initialized: bool,
}

impl<const D: usize> Ftdo<D> {
    /// A new observer; the gains are validated.
    pub fn new(gains: FtdoGains) -> Result<Self, GainError> {
        gains.validate()?;
        Ok(Self {
            gains,
            gamma1: Power::new(gains.gamma1),
            differentiator: NonRecursiveDifferentiator::new(gains.k1, gains.k2, gains.beta)?,
            v_hat: SVector::zeros(),
            e_hat: SVector::zeros(),
            int_sign: SVector::zeros(),
            int_pow: SVector::zeros(),
            theta_hat: SVector::zeros(),
            initialized: false,
        })
    }

    /// The gains.
    pub fn gains(&self) -> &FtdoGains {
        &self.gains
    }

    /// The estimate Θ̂ used in the last `advance`.
    pub fn theta_hat(&self) -> &SVector<f64, D> {
        &self.theta_hat
    }

    /// Observer velocity v̂0.
    pub fn velocity_estimate(&self) -> &SVector<f64, D> {
        &self.v_hat
    }

    /// Differentiator state (ζ1 ≈ ṽ0, ζ2 ≈ ṽ0̇).
    pub fn differentiator(&self) -> &NonRecursiveDifferentiator<D> {
        &self.differentiator
    }

    /// Appends the observer's state (differentiator, v̂0, ê, the two integrals, Θ̂, the
    /// initialised flag) to a controller state.
    pub fn save(&self, out: &mut Vec<f64>) {
        self.differentiator.save(out);
        for v in [
            &self.v_hat,
            &self.e_hat,
            &self.int_sign,
            &self.int_pow,
            &self.theta_hat,
        ] {
            push(out, v);
        }
        push_flag(out, self.initialized);
    }

    /// Reads what [`Self::save`] wrote.
    pub fn load(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError> {
        self.differentiator.load(r)?;
        self.v_hat = r.vector()?;
        self.e_hat = r.vector()?;
        self.int_sign = r.vector()?;
        self.int_pow = r.vector()?;
        self.theta_hat = r.vector()?;
        self.initialized = r.flag()?;
        Ok(())
    }
}

impl<const D: usize> DisturbanceObserver<D> for Ftdo<D> {
    fn reset(&mut self) {
        self.differentiator.reset();
        self.v_hat = SVector::zeros();
        self.e_hat = SVector::zeros();
        self.int_sign = SVector::zeros();
        self.int_pow = SVector::zeros();
        self.theta_hat = SVector::zeros();
        self.initialized = false;
    }

    fn estimate(&self, v0: &SVector<f64, D>) -> SVector<f64, D> {
        if !self.initialized {
            return SVector::zeros();
        }
        self.e_hat
            + self.gains.phi * v0
            + self.gains.delta_nu * self.int_sign
            + self.gains.l * self.int_pow
    }

    fn advance(&mut self, dt: f64, v0: &SVector<f64, D>, nominal_acceleration: &SVector<f64, D>) {
        if !self.initialized {
            // Start at v̂0 = v0, Θ̂ = 0: ê = −φ v0, integrals 0, ζ = 0.
            self.v_hat = *v0;
            self.e_hat = -self.gains.phi * v0;
            self.int_sign = SVector::zeros();
            self.int_pow = SVector::zeros();
            self.differentiator
                .set_state(SVector::zeros(), SVector::zeros());
            self.initialized = true;
        }
        self.theta_hat = self.estimate(v0);
        let zeta2 = self.differentiator.zeta2;
        for i in 0..D {
            self.int_sign[i] += dt * sign(zeta2[i]);
            self.int_pow[i] += dt * self.gamma1.sig(zeta2[i]);
        }
        let v_tilde = v0 - self.v_hat;
        self.differentiator.update(dt, &v_tilde);
        let a_hat = nominal_acceleration + self.theta_hat;
        self.e_hat -= (dt * self.gains.phi) * a_hat;
        self.v_hat += dt * a_hat;
    }
}

/// Linear disturbance observer of Chen (2004), the baseline the FTDO is compared with:
/// `Θ̂ = ê + φ v0`, `ê̇ = −φ (Ω⁻¹u + Υ + Θ̂)`, i.e. `Θ̂̇ = φ Θ̃` (first-order lag of bandwidth φ).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearDob<const D: usize> {
    gains: LinearDobGains,
    e_hat: SVector<f64, D>,
    theta_hat: SVector<f64, D>,
    initialized: bool,
}

impl<const D: usize> LinearDob<D> {
    /// A new observer; the gains are validated.
    pub fn new(gains: LinearDobGains) -> Result<Self, GainError> {
        gains.validate()?;
        Ok(Self {
            gains,
            e_hat: SVector::zeros(),
            theta_hat: SVector::zeros(),
            initialized: false,
        })
    }

    /// The estimate Θ̂ used in the last `advance`.
    pub fn theta_hat(&self) -> &SVector<f64, D> {
        &self.theta_hat
    }

    /// Appends ê, Θ̂ and the initialised flag to a controller state.
    pub fn save(&self, out: &mut Vec<f64>) {
        push(out, &self.e_hat);
        push(out, &self.theta_hat);
        push_flag(out, self.initialized);
    }

    /// Reads what [`Self::save`] wrote.
    pub fn load(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError> {
        self.e_hat = r.vector()?;
        self.theta_hat = r.vector()?;
        self.initialized = r.flag()?;
        Ok(())
    }
}

impl<const D: usize> DisturbanceObserver<D> for LinearDob<D> {
    fn reset(&mut self) {
        self.e_hat = SVector::zeros();
        self.theta_hat = SVector::zeros();
        self.initialized = false;
    }

    fn estimate(&self, v0: &SVector<f64, D>) -> SVector<f64, D> {
        if !self.initialized {
            return SVector::zeros();
        }
        self.e_hat + self.gains.phi * v0
    }

    fn advance(&mut self, dt: f64, v0: &SVector<f64, D>, nominal_acceleration: &SVector<f64, D>) {
        if !self.initialized {
            self.e_hat = -self.gains.phi * v0;
            self.initialized = true;
        }
        self.theta_hat = self.estimate(v0);
        self.e_hat -= (dt * self.gains.phi) * (nominal_acceleration + self.theta_hat);
    }
}

/// The observer FTISMC holds, chosen by [`ObserverConfig`].
#[derive(Debug, Clone, PartialEq)]
pub enum ObserverState<const D: usize> {
    /// FTDO (eq. 19–28).
    Ftdo(Ftdo<D>),
    /// Linear observer (Chen 2004).
    Linear(LinearDob<D>),
    /// No observer (Θ̂ = 0).
    Off,
}

impl<const D: usize> ObserverState<D> {
    /// Builds the observer a config names.
    pub fn from_config(config: &ObserverConfig) -> Result<Self, GainError> {
        Ok(match config {
            ObserverConfig::Ftdo(g) => Self::Ftdo(Ftdo::new(*g)?),
            ObserverConfig::Linear(g) => Self::Linear(LinearDob::new(*g)?),
            ObserverConfig::Off {} => Self::Off,
        })
    }

    /// Appends the selected observer's state (nothing when off).
    pub fn save(&self, out: &mut Vec<f64>) {
        match self {
            Self::Ftdo(o) => o.save(out),
            Self::Linear(o) => o.save(out),
            Self::Off => {}
        }
    }

    /// Reads what [`Self::save`] wrote.
    pub fn load(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError> {
        match self {
            Self::Ftdo(o) => o.load(r),
            Self::Linear(o) => o.load(r),
            Self::Off => Ok(()),
        }
    }
}

impl<const D: usize> DisturbanceObserver<D> for ObserverState<D> {
    fn reset(&mut self) {
        match self {
            Self::Ftdo(o) => o.reset(),
            Self::Linear(o) => o.reset(),
            Self::Off => {}
        }
    }

    fn estimate(&self, v0: &SVector<f64, D>) -> SVector<f64, D> {
        match self {
            Self::Ftdo(o) => o.estimate(v0),
            Self::Linear(o) => o.estimate(v0),
            Self::Off => SVector::zeros(),
        }
    }

    fn advance(&mut self, dt: f64, v0: &SVector<f64, D>, a: &SVector<f64, D>) {
        match self {
            Self::Ftdo(o) => o.advance(dt, v0, a),
            Self::Linear(o) => o.advance(dt, v0, a),
            Self::Off => {}
        }
    }
}
