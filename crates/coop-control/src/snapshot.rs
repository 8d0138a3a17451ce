//! A controller's internal state as flat numbers, for a snapshot of a run
//! ([`crate::Controller::save_state`] / [`crate::Controller::load_state`]): vectors are written
//! in order, flags as 0 / 1, and read back in the same order.

use nalgebra::SVector;

use crate::error::ControlError;

/// Appends the entries of `v` to `out`.
pub fn push<const D: usize>(out: &mut Vec<f64>, v: &SVector<f64, D>) {
    out.extend_from_slice(v.as_slice());
}

/// Appends a flag (1 for true, 0 for false).
pub fn push_flag(out: &mut Vec<f64>, b: bool) {
    out.push(if b { 1.0 } else { 0.0 });
}

/// Reads a state written with [`push`] and [`push_flag`], in the order it was written; every
/// read past the end, a flag that is neither 0 nor 1 and numbers left over are errors naming
/// the controller.
pub struct StateReader<'a> {
    rest: &'a [f64],
    who: &'static str,
}

impl<'a> StateReader<'a> {
    /// A reader of `state` for the controller named `who` (in its errors).
    pub fn new(state: &'a [f64], who: &'static str) -> StateReader<'a> {
        StateReader { rest: state, who }
    }

    fn err(&self, message: String) -> ControlError {
        ControlError::State {
            controller: self.who,
            message,
        }
    }

    /// The next `D` numbers as a vector.
    pub fn vector<const D: usize>(&mut self) -> Result<SVector<f64, D>, ControlError> {
        if self.rest.len() < D {
            return Err(self.err(format!(
                "the state ends early ({} numbers left, {D} needed)",
                self.rest.len()
            )));
        }
        let (head, tail) = self.rest.split_at(D);
        self.rest = tail;
        Ok(SVector::from_column_slice(head))
    }

    /// The next number as a flag.
    pub fn flag(&mut self) -> Result<bool, ControlError> {
        let v = self.vector::<1>()?[0];
        if v == 1.0 {
            Ok(true)
        } else if v == 0.0 {
            Ok(false)
        } else {
            Err(self.err(format!("a flag of the state is {v}, not 0 or 1")))
        }
    }

    /// Ok when everything was read.
    pub fn finish(self) -> Result<(), ControlError> {
        if self.rest.is_empty() {
            Ok(())
        } else {
            Err(self.err(format!(
                "the state has {} numbers more than the controller holds",
                self.rest.len()
            )))
        }
    }
}
