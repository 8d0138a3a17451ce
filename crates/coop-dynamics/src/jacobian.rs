use crate::{Chain, DynamicsError, Workspace};

/// Tip Jacobian (LOCAL_WORLD_ALIGNED, linear rows first); also runs forward kinematics.
pub fn jacobian(chain: &Chain, ws: &mut Workspace, q: &[f64]) -> Result<(), DynamicsError> {
    let _ = (chain, ws, q);
    todo!()
}

/// J̇ (into `ws.jacobian_dot`) and J̇q̇ (into `ws.jdot_qdot`); also fills `ws.jacobian` and the poses.
pub fn jacobian_dot(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<(), DynamicsError> {
    let _ = (chain, ws, q, qd);
    todo!()
}
