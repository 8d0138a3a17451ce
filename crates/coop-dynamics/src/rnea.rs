use crate::{Chain, DynamicsError, Workspace};

/// Recursive Newton–Euler inverse dynamics τ = M q̈ + C q̇ + G into `ws.tau`.
pub fn rnea(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<(), DynamicsError> {
    let _ = (chain, ws, q, qd, qdd);
    todo!()
}
