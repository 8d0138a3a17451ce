use crate::{Chain, DynamicsError, Workspace};

/// Coriolis matrix C(q, q̇) into `ws.coriolis`, Christoffel-consistent: Ṁ − 2C is skew-symmetric.
pub fn coriolis_matrix(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<(), DynamicsError> {
    let _ = (chain, ws, q, qd);
    todo!()
}
