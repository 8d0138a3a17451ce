use crate::{Chain, DynamicsError, Workspace};

/// Articulated-body forward dynamics q̈ = M⁻¹(τ − C q̇ − G) into `ws.qdd`.
pub fn aba(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<(), DynamicsError> {
    let _ = (chain, ws, q, qd, tau);
    todo!()
}
