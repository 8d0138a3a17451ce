use crate::{Chain, DynamicsError, Workspace};

///  &[f64]:Generalised gravity G(q) into `ws.gravity_torque`.
pub fn gravity(chain: &Chain, ws: &mut Workspace, q) -> Result<(), DynamicsError> {
    let _ = (chain, ws, q);
    todo!()
}
