//! The value checks every section shares, below the sections themselves: a rejected value
//! ([`Invalid`]: the dotted key and why), finite entries, and the object dimension that vectors in
//! object coordinates must agree on. The sections check their own values with them
//! ([`crate::disturbance`], [`crate::faults`], [`crate::distribution`]); [`crate::validate`] checks
//! a whole scenario.

use std::fmt;

/// A rejected value: the dotted scenario key and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Invalid {
    /// Dotted key, e.g. `disturbance.noise.std` or `arms.left.initial_joints`.
    pub key: String,
    /// What is wrong with its value.
    pub message: String,
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}`: {}", self.key, self.message)
    }
}

impl Invalid {
    pub(crate) fn new(key: impl Into<String>, message: impl Into<String>) -> Invalid {
        Invalid {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// Every entry finite.
pub(crate) fn finite(key: &str, v: &[f64]) -> Result<(), Invalid> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(Invalid::new(
            key,
            format!("entry {i} is not finite ({})", v[i]),
        )),
        None => Ok(()),
    }
}

/// Every entry finite and ≥ 0 (standard deviations).
pub(crate) fn finite_non_negative(key: &str, v: &[f64]) -> Result<(), Invalid> {
    finite(key, v)?;
    match v.iter().position(|x| *x < 0.0) {
        Some(i) => Err(Invalid::new(
            key,
            format!(
                "entry {i} is negative ({}); a standard deviation is >= 0",
                v[i]
            ),
        )),
        None => Ok(()),
    }
}

/// The object dimension the vectors in object coordinates must have: known (the object is
/// loaded), or not yet (at load: each vector is then 3 (planar) or 6 (spatial) long, and vectors
/// that disagree are left to the check with the object loaded, which blames the one that does
/// not fit the object instead of whichever came second).
pub(crate) struct ObjectDim {
    known: Option<usize>,
}

impl ObjectDim {
    pub(crate) fn new(known: Option<usize>) -> ObjectDim {
        ObjectDim { known }
    }

    pub(crate) fn check(&mut self, key: &str, v: &[f64]) -> Result<(), Invalid> {
        let n = v.len();
        if let Some(d) = self.known {
            if n != d {
                return Err(Invalid::new(
                    key,
                    format!("has {n} components, the object has d = {d}"),
                ));
            }
        } else if n != 3 && n != 6 {
            return Err(Invalid::new(
                key,
                format!("has {n} components; object coordinates have 3 (planar) or 6 (spatial)"),
            ));
        }
        finite(key, v)
    }
}
