//! The built-in controllers' shared step: a law on the error kinematics of the pose error
//! ([`ErrorLaw`]) is a [`Controller`] in every pose space. The step checks dt, the object state,
//! the reference and the model, forms the error kinematics (e, ė, the ë_d terms) and hands them
//! to the law; the state a law saves is framed and checked here too.

use nalgebra::SVector;

use crate::controller::{Controller, Signals};
use crate::error::ControlError;
use crate::model::CoupledModel;
use crate::pose::{check_inputs, ErrorKinematics, ObjectState, PoseSpace, ReferenceSample};
use crate::snapshot::StateReader;

/// What a law gets at one control step, checked: the control period, the measured object
/// velocity v0, the error kinematics of the pose error and the coupled model.
#[derive(Debug, Clone, Copy)]
pub struct LawInput<'a, const D: usize> {
    /// The control period, s (finite, > 0).
    pub dt: f64,
    /// The measured object velocity v0.
    pub v0: &'a SVector<f64, D>,
    /// The error kinematics at the sample.
    pub ek: &'a ErrorKinematics<D>,
    /// The coupled model at the sample.
    pub model: &'a CoupledModel<D>,
}

/// A control law on the error kinematics (PD+G, CTC, the finite-time backstepping, FTISMC): every
/// such law is a [`Controller`] for every pose space `P` with `D` coordinates.
pub trait ErrorLaw<const D: usize> {
    /// Short name for logs ([`Controller::name`]).
    const NAME: &'static str;

    /// The internal signals of the last step ([`Controller::signals`]).
    fn last_signals(&self) -> &Signals<D>;

    /// One step on checked inputs: the object wrench u.
    fn law(&mut self, x: &LawInput<'_, D>) -> Result<SVector<f64, D>, ControlError>;

    /// Forgets all state ([`Controller::reset`]).
    fn forget(&mut self);

    /// Appends the law's state, the signals of the last step included ([`Controller::save_state`]).
    fn save_law(&self, out: &mut Vec<f64>);

    /// Reads back what [`ErrorLaw::save_law`] wrote ([`Controller::load_state`]; the reader
    /// checks that nothing is left over).
    fn load_law(&mut self, r: &mut StateReader<'_>) -> Result<(), ControlError>;
}

impl<P: PoseSpace<D>, const D: usize, L: ErrorLaw<D>> Controller<P, D> for L {
    fn name(&self) -> &'static str {
        L::NAME
    }

    fn reset(&mut self) {
        self.forget();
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
        self.law(&LawInput {
            dt,
            v0: &state.velocity,
            ek: &ek,
            model,
        })
    }

    fn signals(&self) -> &Signals<D> {
        self.last_signals()
    }

    fn save_state(&self, out: &mut Vec<f64>) -> bool {
        self.save_law(out);
        true
    }

    fn load_state(&mut self, state: &[f64]) -> Result<(), ControlError> {
        let mut r = StateReader::new(state, L::NAME);
        self.load_law(&mut r)?;
        r.finish()
    }
}

/// The prelude of every controller step: checks dt, the state, the reference and the model, then
/// forms the error kinematics (e, ė, ë_d terms) of the pose error.
pub(crate) fn checked_error_kinematics<P: PoseSpace<D>, const D: usize>(
    dt: f64,
    state: &ObjectState<P, D>,
    reference: &ReferenceSample<P, D>,
    model: &CoupledModel<D>,
) -> Result<ErrorKinematics<D>, ControlError> {
    check_dt(dt)?;
    check_inputs(state, reference)?;
    model.check()?;
    Ok(state.pose.error_kinematics(&state.velocity, reference))
}

/// A control period that is finite and positive.
pub(crate) fn check_dt(dt: f64) -> Result<(), ControlError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(ControlError::BadTimeStep { dt })
    }
}

/// A controller output (`signal` of `controller`) with every component finite.
pub(crate) fn check_output<const D: usize>(
    controller: &'static str,
    signal: &'static str,
    v: &SVector<f64, D>,
) -> Result<(), ControlError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFiniteOutput { controller, signal })
    }
}
