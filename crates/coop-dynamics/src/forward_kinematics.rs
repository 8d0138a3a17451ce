use crate::{Chain, DynamicsError, Workspace};

/// Forward kinematics: fills `ws.body_poses` and `ws.tip_pose`.
pub fn forward_kinematics(chain: &Chain, ws: &mut Workspace, q: &[f64]) -> Result<(), DynamicsError> {
    let _ = (chain, ws, q);
    todo!()
}
