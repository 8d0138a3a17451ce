//! The argument checks every algorithm makes.

use crate::{Chain, DynamicsError, Workspace};

/// The checks every algorithm makes of its arguments: the workspace was made for this chain, and
/// each named input (`("q", q)`, …) has one finite entry per joint.
pub(crate) fn check_args(
    chain: &Chain,
    ws: &Workspace,
    inputs: &[(&'static str, &[f64])],
) -> Result<(), DynamicsError> {
    check_workspace(chain, ws)?;
    for &(what, x) in inputs {
        coop_linalg::check_vector(what, x, chain.dof())?;
    }
    Ok(())
}

/// Checks that the workspace was made for a chain of this size.
#[inline]
pub(crate) fn check_workspace(chain: &Chain, ws: &Workspace) -> Result<(), DynamicsError> {
    if ws.dof() != chain.dof() || ws.bodies.local_rot.len() != chain.dof() {
        return Err(DynamicsError::WorkspaceMismatch {
            workspace: ws.dof(),
            chain: chain.dof(),
        });
    }
    Ok(())
}
