//! The input check shared by every crate: a vector of the wrong length or with a non-finite entry.
//!
//! Each crate's error enum wraps [`InputError`] (`#[from]`), so a caller of any layer sees the
//! same message for the same mistake: which input, where in it, what was expected and what was got.

use std::fmt;

/// A bad input vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InputError {
    /// The vector has the wrong length.
    WrongLength {
        /// Which input (`"q"`, `"tau"`, `"state.velocity"`, …).
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length expected.
        expected: usize,
    },
    /// An entry is NaN or infinite.
    NotFinite {
        /// Which input.
        what: &'static str,
        /// Index of the first bad entry (column-major for a matrix).
        index: usize,
        /// The value found.
        value: f64,
    },
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            InputError::WrongLength {
                what,
                got,
                expected,
            } => write!(f, "{what} has length {got}, expected {expected}"),
            InputError::NotFinite { what, index, value } => {
                write!(f, "{what}[{index}] is not finite ({value})")
            }
        }
    }
}

impl std::error::Error for InputError {}

/// `Ok` when `got == expected`, else [`InputError::WrongLength`].
#[inline]
pub fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), InputError> {
    if got == expected {
        Ok(())
    } else {
        Err(InputError::WrongLength {
            what,
            got,
            expected,
        })
    }
}

/// `Ok` when every entry of `x` is finite, else [`InputError::NotFinite`] naming the first bad one.
#[inline]
pub fn check_finite(what: &'static str, x: &[f64]) -> Result<(), InputError> {
    for (index, &value) in x.iter().enumerate() {
        if !value.is_finite() {
            return Err(InputError::NotFinite { what, index, value });
        }
    }
    Ok(())
}

/// [`check_len`] of `x` against `expected`, then [`check_finite`].
#[inline]
pub fn check_vector(what: &'static str, x: &[f64], expected: usize) -> Result<(), InputError> {
    check_len(what, x.len(), expected)?;
    check_finite(what, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_what_where_and_the_values() {
        assert_eq!(check_vector("q", &[0.0, 1.0], 2), Ok(()));
        let e = check_vector("q", &[0.0], 2).unwrap_err();
        assert_eq!(e.to_string(), "q has length 1, expected 2");
        let e = check_vector("tau", &[0.0, f64::NAN, f64::INFINITY], 3).unwrap_err();
        assert!(matches!(
            e,
            InputError::NotFinite {
                what: "tau",
                index: 1,
                ..
            }
        ));
        assert_eq!(e.to_string(), "tau[1] is not finite (NaN)");
        let e = check_finite("v", &[1.0, -f64::INFINITY]).unwrap_err();
        assert_eq!(e.to_string(), "v[1] is not finite (-inf)");
        assert_eq!(check_len("x", 3, 3), Ok(()));
    }
}
