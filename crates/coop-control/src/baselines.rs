//! The paper's baselines in object space: PD plus gravity compensation (A1) and computed torque (B3).
//!
//! Both are a static PD law on the error kinematics with validated [`PdGains`]; they differ only in
//! the wrench the law produces ([`PdLaw::wrench`]), so one generic [`Pd`] carries the gains, the
//! logged signals and the [`Controller`](crate::Controller) implementation for both (through [`crate::ErrorLaw`]).

use nalgebra::SVector;

use crate::controller::Signals;
use crate::error::{ControlError, GainError};
use crate::gains::PdGains;
use crate::law::{check_output, ErrorLaw, LawInput};
use crate::model::CoupledModel;
use crate::pose::{ErrorKinematics, ErrorSpaceModel};
use crate::snapshot::StateReader;

/// The wrench of one PD baseline from the gains, the error kinematics and the model.
pub trait PdLaw: std::fmt::Debug + Clone + PartialEq {
    /// The controller's name (as in scenario files and logs).
    const NAME: &'static str;
    /// The object-space wrench u.
    fn wrench<const D: usize>(
        gains: &PdGains,
        ek: &ErrorKinematics<D>,
        model: &CoupledModel<D>,
    ) -> SVector<f64, D>;
}

/// PD+G (A1): `u = Kp e_q + Kd ė_q + Γ`, `e_q = x0d − x0 = −e` (tangent-space error for spatial objects).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GravityCompensation;

impl PdLaw for GravityCompensation {
    const NAME: &'static str = "pd_g";
    fn wrench<const D: usize>(
        gains: &PdGains,
        ek: &ErrorKinematics<D>,
        model: &CoupledModel<D>,
    ) -> SVector<f64, D> {
        -gains.kp * ek.e - gains.kd * ek.e_dot + model.gamma
    }
}

/// CTC (B3): `u = Ω(ẍ0d + Kp e_q + Kd ė_q) + Ψ v0 + Γ`, written in error coordinates as
/// `u = Ω_e(−Kp e − Kd ė − Υ_e) = Ω_e(−Kp e − Kd ė − h) + Ψ v0 + Γ` (identical for planar objects; exact tangent-space linearisation for
/// spatial ones).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ComputedTorqueLaw;

impl PdLaw for ComputedTorqueLaw {
    const NAME: &'static str = "ctc";
    fn wrench<const D: usize>(
        gains: &PdGains,
        ek: &ErrorKinematics<D>,
        model: &CoupledModel<D>,
    ) -> SVector<f64, D> {
        ErrorSpaceModel::new(model, ek).wrench_for(&(-gains.kp * ek.e - gains.kd * ek.e_dot))
    }
}

/// A static PD baseline: the law `L` with validated gains and the signals of its last step.
#[derive(Debug, Clone, PartialEq)]
pub struct Pd<const D: usize, L: PdLaw> {
    gains: PdGains,
    signals: Signals<D>,
    law: std::marker::PhantomData<L>,
}

/// PD plus gravity compensation (A1).
pub type PdGravity<const D: usize> = Pd<D, GravityCompensation>;
/// Computed torque (B3).
pub type ComputedTorque<const D: usize> = Pd<D, ComputedTorqueLaw>;

impl<const D: usize, L: PdLaw> Pd<D, L> {
    /// A new controller; gains validated.
    pub fn new(gains: PdGains) -> Result<Self, GainError> {
        gains.validate()?;
        Ok(Self {
            gains,
            signals: Signals::default(),
            law: std::marker::PhantomData,
        })
    }

    /// Signals of the last step (e, ė, u).
    pub fn signals(&self) -> &Signals<D> {
        &self.signals
    }

    /// Clears the logged signals (the law is static).
    pub fn reset(&mut self) {
        self.signals = Signals::default();
    }
}

/// The law is static: the saved state is the signals of the last step.
impl<const D: usize, L: PdLaw> ErrorLaw<D> for Pd<D, L> {
    const NAME: &'static str = L::NAME;

    fn last_signals(&self) -> &Signals<D> {
        &self.signals
    }

    fn law(&mut self, x: &LawInput<'_, D>) -> Result<SVector<f64, D>, ControlError> {
        let u = L::wrench(&self.gains, x.ek, x.model);
        check_output(L::NAME, "u", &u)?;
        self.signals.e = x.ek.e;
        self.signals.e_dot = x.ek.e_dot;
        self.signals.u = u;
        Ok(u)
    }

    fn forget(&mut self) {
        Pd::reset(self);
    }

    fn save_law(&self, out: &mut Vec<f64>) {
        self.signals.save(out);
    }

    fn load_law(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError> {
        self.signals.load(r)
    }
}
