use crate::{Chain, DynamicsError, Workspace};

///  &[f64]:Composite rigid-body algorithm: full symmetric M(q) into `ws.mass_matrix`.
pub fn crba(chain: &Chain, ws: &mut Workspace, q) -> Result<(), DynamicsError> {
    let _ = (chain, ws, q);
    todo!()
}
