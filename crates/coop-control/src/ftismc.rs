//! FTISMC (eq. 30–40) with the finite-time backstepping nominal control (eq. 42–49, corrected as
//! docs/paper.md says) and the disturbance observer of eq. 19–28.
//!
//! Everything is written in error coordinates (see [`crate::pose`]): `ë = Ω_e⁻¹u + Υ_e + HΘ`.
//! For the planar object `Ω_e = Ω`, `Υ_e = Υ − ẍ0d`, and every formula below is the paper's.

use nalgebra::SVector;

use crate::controller::Signals;
use crate::differentiator::LevantDifferentiator;
use crate::error::{ControlError, GainError};
use crate::gains::{Alpha1Derivative, BacksteppingGains, FtismcGains};
use crate::law::{check_dt, check_output, ErrorLaw, LawInput};
use crate::math::Power;
use crate::model::CoupledModel;
use crate::observer::{DisturbanceObserver, ObserverState};
use crate::pose::{ErrorKinematics, ErrorSpaceModel};
use crate::snapshot::{push, push_flag, StateReader};

/// Result of the nominal law at one sample (nothing stored yet).
#[derive(Debug, Clone, Copy)]
struct NominalOutput<const D: usize> {
    alpha1: SVector<f64, D>,
    alpha1_dot: SVector<f64, D>,
    alpha1_dot_analytic: SVector<f64, D>,
    z2: SVector<f64, D>,
    /// Desired ë of the nominal closed loop, `α̇1 − z1 − κ2 z2 − l2 z2^[γ2]` (= Ω_e⁻¹u0 + Υ_e).
    nominal_e_ddot: SVector<f64, D>,
    u0: SVector<f64, D>,
}

/// Finite-time backstepping nominal control (eq. 42–49):
/// `z1 = e`, `α1 = −κ1 z1 − l1 z1^[γ2]` (error coordinates; the paper's α1 is this plus ẋ0d),
/// `z2 = ė − α1`, `u0 = Ω_e (α̇1 − z1 − κ2 z2 − l2 z2^[γ2] − Υ_e)`,
/// which gives `ż2 = −z1 − κ2 z2 − l2 z2^[γ2]` on the nominal plant (41).
/// Usable on its own as a controller (it is the FTISMC with no switching term and no observer).
#[derive(Debug, Clone, PartialEq)]
pub struct FiniteTimeBackstepping<const D: usize> {
    gains: BacksteppingGains,
    alpha1_derivative: Alpha1Derivative,
    gamma2: Power,
    levant: Option<LevantDifferentiator<D>>,
    signals: Signals<D>,
}

impl<const D: usize> FiniteTimeBackstepping<D> {
    /// A new controller; gains validated.
    pub fn new(
        gains: BacksteppingGains,
        alpha1_derivative: Alpha1Derivative,
    ) -> Result<Self, GainError> {
        gains.validate()?;
        alpha1_derivative.validate()?;
        let levant = match alpha1_derivative {
            Alpha1Derivative::Levant { l1, l2 } => Some(LevantDifferentiator::new(l1, l2)?),
            Alpha1Derivative::Analytic { .. } => None,
        };
        Ok(Self {
            gains,
            alpha1_derivative,
            gamma2: Power::new(gains.gamma2),
            levant,
            signals: Signals::default(),
        })
    }

    /// The gains.
    pub fn gains(&self) -> &BacksteppingGains {
        &self.gains
    }

    /// Forgets the differentiator state.
    pub fn reset(&mut self) {
        if let Some(l) = self.levant.as_mut() {
            l.reset();
        }
        self.signals = Signals::default();
    }

    /// Signals of the last step.
    pub fn signals(&self) -> &Signals<D> {
        &self.signals
    }

    /// The nominal law at one sample, without changing any state.
    fn nominal(&self, ek: &ErrorKinematics<D>, em: &ErrorSpaceModel<D>) -> NominalOutput<D> {
        let g = &self.gains;
        let eps = match self.alpha1_derivative {
            Alpha1Derivative::Analytic { epsilon } => epsilon,
            // The analytic value is still logged; use the docs/paper.md regularisation for it.
            Alpha1Derivative::Levant { .. } => 1e-4,
        };
        let z1 = ek.e;
        let mut alpha1 = SVector::<f64, D>::zeros();
        let mut alpha1_dot_analytic = SVector::<f64, D>::zeros();
        for i in 0..D {
            let a = z1[i].abs();
            alpha1[i] = -g.kappa1 * z1[i] - g.l1 * self.gamma2.sig(z1[i]);
            // d/dt |z|^γ sign z = γ |z|^(γ−1) ż, regularised |z| → |z| + ε (Remark 3).
            let ar = a + eps;
            let pow_m1 = self.gamma2.abs_pow(ar) / ar;
            alpha1_dot_analytic[i] = -(g.kappa1 + g.l1 * g.gamma2 * pow_m1) * ek.e_dot[i];
        }
        let alpha1_dot = match &self.levant {
            Some(l) if l.is_initialized() => l.derivative,
            _ => alpha1_dot_analytic,
        };
        let z2 = ek.e_dot - alpha1;
        let mut nominal_e_ddot = SVector::<f64, D>::zeros();
        for i in 0..D {
            nominal_e_ddot[i] =
                alpha1_dot[i] - z1[i] - g.kappa2 * z2[i] - g.l2 * self.gamma2.sig(z2[i]);
        }
        let u0 = em.wrench_for(&nominal_e_ddot);
        NominalOutput {
            alpha1,
            alpha1_dot,
            alpha1_dot_analytic,
            z2,
            nominal_e_ddot,
            u0,
        }
    }

    /// Advances the Levant differentiator (if any) with the sample α1; initialises it with the
    /// analytic α̇1 at the first sample.
    fn advance(&mut self, dt: f64, out: &NominalOutput<D>) {
        if let Some(l) = self.levant.as_mut() {
            if !l.is_initialized() {
                l.set_state(out.alpha1, out.alpha1_dot_analytic);
            }
            l.update(dt, &out.alpha1);
        }
    }

    fn record(&mut self, ek: &ErrorKinematics<D>, out: &NominalOutput<D>) {
        self.signals = Signals {
            e: ek.e,
            e_dot: ek.e_dot,
            z1: ek.e,
            z2: out.z2,
            alpha1: out.alpha1,
            alpha1_dot: out.alpha1_dot,
            alpha1_dot_analytic: out.alpha1_dot_analytic,
            u0: out.u0,
            u: out.u0,
            ..self.signals
        };
    }
}

impl<const D: usize> ErrorLaw<D> for FiniteTimeBackstepping<D> {
    const NAME: &'static str = "ft_backstepping";

    fn last_signals(&self) -> &Signals<D> {
        &self.signals
    }

    fn law(&mut self, x: &LawInput<'_, D>) -> Result<SVector<f64, D>, ControlError> {
        let em = ErrorSpaceModel::new(x.model, x.ek);
        let out = self.nominal(x.ek, &em);
        check_output(Self::NAME, "u0", &out.u0)?;
        self.advance(x.dt, &out);
        self.record(x.ek, &out);
        Ok(out.u0)
    }

    fn forget(&mut self) {
        FiniteTimeBackstepping::reset(self);
    }

    fn save_law(&self, out: &mut Vec<f64>) {
        self.save(out);
    }

    fn load_law(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError> {
        self.load(r)
    }
}

impl<const D: usize> FiniteTimeBackstepping<D> {
    /// Appends the Levant differentiator's state (if any) and the signals.
    fn save(&self, out: &mut Vec<f64>) {
        if let Some(l) = &self.levant {
            l.save(out);
        }
        self.signals.save(out);
    }

    /// Reads what [`Self::save`] wrote.
    fn load(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError> {
        if let Some(l) = &mut self.levant {
            l.load(r)?;
        }
        self.signals.load(r)
    }
}

/// Finite-time integral sliding mode control (eq. 30–40) with disturbance compensation:
/// `u = u0 + us + ud` (34), with
/// * `σ = s − s(0) − ∫₀ᵗ (Ω_e⁻¹u0 + Υ_e + λė) dτ`, `s = ė + λe` (30, 32): σ(0) = 0, no reaching phase;
/// * `us = −Ω_e [ (ς+ε) σ/(|σ|+c) + kσ + l σ^[γ1] ]` (40, Ω on all three terms as (38) needs);
/// * `ud = −Ω Θ̂` (36) from the configured observer (FTDO, linear, or off);
/// * `u0` from [`FiniteTimeBackstepping`].
///
/// Step order (docs/paper.md §7): model at the sample → Θ̂ → u (s(0) taken at the first sample) → advance
/// the σ integral, the α1 differentiator and the observer (explicit Euler over dt).
#[derive(Debug, Clone, PartialEq)]
pub struct Ftismc<const D: usize> {
    gains: FtismcGains,
    gamma1: Power,
    nominal: FiniteTimeBackstepping<D>,
    observer: ObserverState<D>,
    s0: SVector<f64, D>,
    sigma_integral: SVector<f64, D>,
    started: bool,
    signals: Signals<D>,
}

impl<const D: usize> Ftismc<D> {
    /// A new controller; all gains validated.
    pub fn new(gains: FtismcGains) -> Result<Self, GainError> {
        gains.validate()?;
        Ok(Self {
            gains,
            gamma1: Power::new(gains.switching.gamma1),
            nominal: FiniteTimeBackstepping::new(gains.backstepping, gains.alpha1_derivative)?,
            observer: ObserverState::from_config(&gains.observer)?,
            s0: SVector::zeros(),
            sigma_integral: SVector::zeros(),
            started: false,
            signals: Signals::default(),
        })
    }

    /// The gains.
    pub fn gains(&self) -> &FtismcGains {
        &self.gains
    }

    /// The observer (for its internal state).
    pub fn observer(&self) -> &ObserverState<D> {
        &self.observer
    }

    /// Forgets all state.
    pub fn reset(&mut self) {
        self.nominal.reset();
        self.observer.reset();
        self.s0 = SVector::zeros();
        self.sigma_integral = SVector::zeros();
        self.started = false;
        self.signals = Signals::default();
    }

    /// Signals of the last step.
    pub fn signals(&self) -> &Signals<D> {
        &self.signals
    }

    /// One step from precomputed error kinematics (what `step` does after computing them); `ek`,
    /// `v0` and the model are checked here too.
    pub fn step_kinematics(
        &mut self,
        dt: f64,
        v0: &SVector<f64, D>,
        ek: &ErrorKinematics<D>,
        model: &CoupledModel<D>,
    ) -> Result<SVector<f64, D>, ControlError> {
        check_dt(dt)?;
        ek.check()?;
        crate::model::check_finite("state.velocity", v0.as_slice())?;
        model.check()?;
        self.step_checked(&LawInput { dt, v0, ek, model })
    }

    /// The step proper; the inputs have been checked.
    fn step_checked(&mut self, x: &LawInput<'_, D>) -> Result<SVector<f64, D>, ControlError> {
        let LawInput { dt, v0, ek, model } = *x;
        let em = ErrorSpaceModel::new(model, ek);
        let theta_hat = self.observer.estimate(v0);
        let nom = self.nominal.nominal(ek, &em);

        let s = ek.e_dot + self.gains.lambda * ek.e;
        let s0 = if self.started { self.s0 } else { s };
        let sigma = s - s0 - self.sigma_integral;

        let sw = &self.gains.switching;
        let mut w = SVector::<f64, D>::zeros();
        for i in 0..D {
            let x = sigma[i];
            w[i] = sw.rho * x / (x.abs() + sw.c) + sw.k * x + sw.l * self.gamma1.sig(x);
        }
        let us = -(em.omega_e * w);
        let ud = -(model.omega * theta_hat);
        let u = nom.u0 + us + ud;
        check_output("ftismc", "u", &u)?;
        check_output("ftismc", "sigma", &sigma)?;

        // Commit: advance the integral, the differentiator and the observer.
        self.s0 = s0;
        self.started = true;
        self.sigma_integral += dt * (nom.nominal_e_ddot + self.gains.lambda * ek.e_dot);
        self.nominal.advance(dt, &nom);
        // Ω⁻¹u + Υ without inverting Ω: Ω⁻¹u0 = H⁻¹(ë_nom − h) − Υ, Ω⁻¹us = −H⁻¹w, Ω⁻¹ud = −Θ̂.
        let a = ek.apply_h_inv(&(nom.nominal_e_ddot - em.h - w)) - theta_hat;
        self.observer.advance(dt, v0, &a);

        self.nominal.record(ek, &nom);
        self.signals = Signals {
            s,
            sigma,
            theta_hat,
            us,
            ud,
            u,
            ..self.nominal.signals
        };
        Ok(u)
    }
}

/// The nominal law's state, the observer's, s(0), the σ integral, the started flag and the
/// signals make the saved state.
impl<const D: usize> ErrorLaw<D> for Ftismc<D> {
    const NAME: &'static str = "ftismc";

    fn last_signals(&self) -> &Signals<D> {
        &self.signals
    }

    fn law(&mut self, x: &LawInput<'_, D>) -> Result<SVector<f64, D>, ControlError> {
        self.step_checked(x)
    }

    fn forget(&mut self) {
        Ftismc::reset(self);
    }

    fn save_law(&self, out: &mut Vec<f64>) {
        self.nominal.save(out);
        self.observer.save(out);
        push(out, &self.s0);
        push(out, &self.sigma_integral);
        push_flag(out, self.started);
        self.signals.save(out);
    }

    fn load_law(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError> {
        self.nominal.load(r)?;
        self.observer.load(r)?;
        self.s0 = r.vector()?;
        self.sigma_integral = r.vector()?;
        self.started = r.flag()?;
        self.signals.load(r)
    }
}
