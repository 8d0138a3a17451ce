//! The paper's baselines in object space: PD plus gravity compensation (A1) and computed torque (B3).

use nalgebra::SVector;

use crate::controller::{Controller, Signals};
use crate::error::{ControlError, GainError};
use crate::ftismc::{check_output, checked_error_kinematics};
use crate::gains::PdGains;
use crate::model::CoupledModel;
use crate::pose::{ErrorSpaceModel, ObjectPose, ObjectState, ReferenceSample};

/// PD+G (A1): `u = Kp e_q + Kd ė_q + Γ`, `e_q = x0d − x0 = −e` (tangent-space error for spatial objects).
#[derive(Debug, Clone, PartialEq)]
pub struct PdGravity<const D: usize> {
    gains: PdGains,
    signals: Signals<D>,
}

impl<const D: usize> PdGravity<D> {
    /// A new controller; gains validated.
    pub fn new(gains: PdGains) -> Result<Self, GainError> {
        gains.validate()?;
        Ok(Self {
            gains,
            signals: Signals::default(),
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

impl<P: ObjectPose<D>, const D: usize> Controller<P, D> for PdGravity<D> {
    fn name(&self) -> &'static str {
        "pd_g"
    }

    fn reset(&mut self) {
        PdGravity::reset(self);
    }

    fn step(
        &mut self,
        _t: f64,
        dt: f64,
        state: &ObjectState<P, D>,
        reference: &ReferenceSample<P, D>,
        model: &CoupledModel<D>,
    ) -> Result<SVector<f64, D>, ControlError> {
        let ek = checked_error_kinematics(dt, state, reference, model)?;
        let u = -self.gains.kp * ek.e - self.gains.kd * ek.e_dot + model.gamma;
        check_output("pd_g", "u", &u)?;
        self.signals.e = ek.e;
        self.signals.e_dot = ek.e_dot;
        self.signals.u = u;
        Ok(u)
    }

    fn signals(&self) -> &Signals<D> {
        &self.signals
    }
}

/// CTC (B3): `u = Ω(ẍ0d + Kp e_q + Kd ė_q) + Ψ v0 + Γ`, written in error coordinates as
/// `u = Ω_e(−Kp e − Kd ė − Υ_e) = Ω_e(−Kp e − Kd ė − h) + Ψ v0 + Γ` (identical for planar objects; exact tangent-space linearisation for
/// spatial ones).
#[derive(Debug, Clone, PartialEq)]
pub struct ComputedTorque<const D: usize> {
    gains: PdGains,
    signals: Signals<D>,
}

impl<const D: usize> ComputedTorque<D> {
    /// A new controller; gains validated.
    pub fn new(gains: PdGains) -> Result<Self, GainError> {
        gains.validate()?;
        Ok(Self {
            gains,
            signals: Signals::default(),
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

impl<P: ObjectPose<D>, const D: usize> Controller<P, D> for ComputedTorque<D> {
    fn name(&self) -> &'static str {
        "ctc"
    }

    fn reset(&mut self) {
        ComputedTorque::reset(self);
    }

    fn step(
        &mut self,
        _t: f64,
        dt: f64,
        state: &ObjectState<P, D>,
        reference: &ReferenceSample<P, D>,
        model: &CoupledModel<D>,
    ) -> Result<SVector<f64, D>, ControlError> {
        let ek = checked_error_kinematics(dt, state, reference, model)?;
        let em = ErrorSpaceModel::new(model, &ek);
        let u = em.wrench_for(&(-self.gains.kp * ek.e - self.gains.kd * ek.e_dot));
        check_output("ctc", "u", &u)?;
        self.signals.e = ek.e;
        self.signals.e_dot = ek.e_dot;
        self.signals.u = u;
        Ok(u)
    }

    fn signals(&self) -> &Signals<D> {
        &self.signals
    }
}
