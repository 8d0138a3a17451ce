//! Small 3-D helpers shared by the algorithms.
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::DynamicsError;

/// The rigid transform with rotation `r` (assumed orthonormal) and translation `t`.
pub(crate) fn isometry(r: &Matrix3<f64>, t: &Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(*t),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r)),
    )
}

/// `[a×]`: the cross-product matrix of `a`.
#[inline(always)]
pub(crate) fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// `a × e_z` = (a_y, −a_x, 0).
#[inline(always)]
pub(crate) fn cross_ez(a: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a.y, -a.x, 0.0)
}

/// Checks that the workspace was made for a chain of this size.
#[inline]
pub(crate) fn check_workspace(
    chain: &crate::Chain,
    ws: &crate::Workspace,
) -> Result<(), DynamicsError> {
    if ws.dof() != chain.dof() || ws.scratch.rot.len() != chain.dof() {
        return Err(DynamicsError::WorkspaceMismatch {
            workspace: ws.dof(),
            chain: chain.dof(),
        });
    }
    Ok(())
}

/// Checks an input vector's length and that every entry is finite.
#[inline]
pub(crate) fn check_input(
    what: &'static str,
    x: &[f64],
    expected: usize,
) -> Result<(), DynamicsError> {
    if x.len() != expected {
        return Err(DynamicsError::WrongLength {
            what,
            got: x.len(),
            expected,
        });
    }
    for (index, &value) in x.iter().enumerate() {
        if !value.is_finite() {
            return Err(DynamicsError::NotFinite { what, index, value });
        }
    }
    Ok(())
}
