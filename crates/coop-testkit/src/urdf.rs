//! An independent reading of URDF joints, for tests that check coop's kinematics and its logged
//! transforms against the file itself (urdf-rs's parse, nalgebra's rotations; nothing of
//! coop-dynamics).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The URDF joint `j` at position `q`: its origin, then the rotation about (revolute, continuous)
/// or the translation along (prismatic) its axis; other joint types do not move.
pub fn joint_transform(j: &urdf_rs::Joint, q: f64) -> Isometry3<f64> {
    let [x, y, z] = j.origin.xyz.0;
    let [r, p, yaw] = j.origin.rpy.0;
    let origin = Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    );
    let axis = Vector3::from(j.axis.xyz.0).normalize();
    let motion = match j.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
            Isometry3::rotation(axis * q)
        }
        urdf_rs::JointType::Prismatic => Isometry3::translation(axis.x * q, axis.y * q, axis.z * q),
        _ => Isometry3::identity(),
    };
    origin * motion
}
