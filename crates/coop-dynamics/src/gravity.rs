use crate::{Chain, DynamicsError, Workspace};

/// Generalised gravity G(q) into `ws.gravity_torque`.
pub fn gravity(chain: &Chain, ws: &mut Workspace, q: &[f64]) -> Result<(), DynamicsError> {
    let _ = (chain, ws, q);
    todo!()
}
