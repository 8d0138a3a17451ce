use crate::{Chain, DynamicsError, Workspace};

/// Composite rigid-body algorithm: full symmetric M(q) into `ws.mass_matrix`.
pub fn crba(chain: &Chain, ws: &mut Workspace, q: &[f64]) -> Result<(), DynamicsError> {
    let _ = (chain, ws, q);
    todo!()
}
