use nalgebra::Vector3;

use crate::spatial::{check_input, check_workspace, isometry};
use crate::workspace::Scratch;
use crate::{Chain, DynamicsError, Workspace};

/// Forward kinematics: fills `ws.body_poses` and `ws.tip_pose`.
///
/// Poses are in the world frame (the chain's base pose applied); `body_poses[i]` is the URDF frame
/// of moving joint i (its child link's frame).
pub fn forward_kinematics(
    chain: &Chain,
    ws: &mut Workspace,
    q: &[f64],
) -> Result<(), DynamicsError> {
    check_workspace(chain, ws)?;
    check_input("q", q, chain.dof())?;
    base_kinematics(chain, &mut ws.scratch, q);
    write_poses(chain, ws);
    Ok(())
}

/// Base-frame poses of every body's internal frame (`w_rot`, `w_pos`) and the tip's.
#[inline]
pub(crate) fn base_kinematics(chain: &Chain, s: &mut Scratch, q: &[f64]) {
    let mut r0 = nalgebra::Matrix3::identity();
    let mut p0 = Vector3::zeros();
    for (i, body) in chain.bodies.iter().enumerate() {
        let (r, p) = body.local_transform(q[i]);
        if i == 0 {
            p0 = p;
            r0 = r;
        } else {
            p0 += r0 * p;
            r0 *= r;
        }
        s.w_rot[i] = r0;
        s.w_pos[i] = p0;
    }
    s.tip_pos = p0 + r0 * chain.tip_pos;
    s.tip_rot = r0 * chain.tip_rot;
}

/// World poses of the URDF joint frames and of the tip, from the scratch's base-frame poses.
pub(crate) fn write_poses(chain: &Chain, ws: &mut Workspace) {
    let s = &ws.scratch;
    let rb = &chain.base_rot;
    let tb = &chain.base_pose.translation.vector;
    for (i, body) in chain.bodies.iter().enumerate() {
        let r = match &body.to_urdf_frame {
            Some(qt) => rb * s.w_rot[i] * qt,
            None => rb * s.w_rot[i],
        };
        ws.body_poses[i] = isometry(&r, &(tb + rb * s.w_pos[i]));
    }
    write_tip_pose(chain, ws);
}

/// World pose of the tip alone, from the scratch's base-frame poses.
pub(crate) fn write_tip_pose(chain: &Chain, ws: &mut Workspace) {
    let s = &ws.scratch;
    let tb = &chain.base_pose.translation.vector;
    ws.tip_pose = if chain.base_rot_is_identity {
        isometry(&s.tip_rot, &(tb + s.tip_pos))
    } else {
        let rb = &chain.base_rot;
        isometry(&(rb * s.tip_rot), &(tb + rb * s.tip_pos))
    };
}
