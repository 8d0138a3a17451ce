use crate::args::check_args;
use crate::passes::base_poses;
use crate::spatial::isometry;
use crate::{Chain, Result, Workspace};

/// Forward kinematics: fills `ws.body_poses` and `ws.tip_pose`.
///
/// Poses are in the world frame (the chain's base pose applied); `body_poses[i]` is the URDF frame
/// of moving joint i (its child link's frame).
pub fn forward_kinematics(chain: &Chain, ws: &mut Workspace, q: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q)])?;
    base_poses(chain, &mut ws.bodies, q);
    write_poses(chain, ws);
    Ok(())
}

/// World poses of the URDF joint frames and of the tip, from the base-kinematics pass's body
/// poses (`rot`, `pos`, `tip_rot`, `tip_pos`).
pub(crate) fn write_poses(chain: &Chain, ws: &mut Workspace) {
    let b = &ws.bodies;
    let rb = &chain.base_rot;
    let tb = &chain.base_pose.translation.vector;
    for (i, body) in chain.bodies.iter().enumerate() {
        let r = match &body.to_urdf_frame {
            Some(qt) => rb * b.rot[i] * qt,
            None => rb * b.rot[i],
        };
        ws.body_poses[i] = isometry(&r, &(tb + rb * b.pos[i]));
    }
    write_tip_pose(chain, ws);
}

/// World pose of the tip alone, from its base-frame pose (`tip_rot`, `tip_pos`).
pub(crate) fn write_tip_pose(chain: &Chain, ws: &mut Workspace) {
    let b = &ws.bodies;
    let tb = &chain.base_pose.translation.vector;
    ws.tip_pose = if chain.base_rot_is_identity {
        isometry(&b.tip_rot, &(tb + b.tip_pos))
    } else {
        let rb = &chain.base_rot;
        isometry(&(rb * b.tip_rot), &(tb + rb * b.tip_pos))
    };
}
