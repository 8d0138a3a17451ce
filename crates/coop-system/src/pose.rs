//! The object's pose types, below everything that uses them: [`ObjectSpace`] (planar or spatial,
//! the object-space dimension d; defined in coop-linalg) and [`ObjectPose`] (x0).
//!
//! Coordinates (see docs/system.md): planar x0 = [x, y, θ] in the world x–y plane (θ about world z),
//! v0 = [ẋ, ẏ, θ̇], d = 3; spatial `world_T_object` as an [`Isometry3`], v0 = [ṗ; ω] in world axes,
//! d = 6.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::error::SystemError;

pub use coop_linalg::ObjectSpace;

/// The former name of [`ObjectSpace`].
#[deprecated(note = "renamed `ObjectSpace` (one name across the crates)")]
pub type ObjectKind = ObjectSpace;

/// Pose of the object: x0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObjectPose {
    /// [x, y, θ] in the world x–y plane.
    Planar(Vector3<f64>),
    /// `world_T_object`.
    Spatial(Isometry3<f64>),
}

impl ObjectPose {
    /// Planar pose [x, y, θ].
    pub fn planar(x: f64, y: f64, theta: f64) -> ObjectPose {
        ObjectPose::Planar(Vector3::new(x, y, theta))
    }
    /// "planar" or "spatial".
    pub fn kind(&self) -> ObjectSpace {
        match self {
            ObjectPose::Planar(_) => ObjectSpace::Planar,
            ObjectPose::Spatial(_) => ObjectSpace::Spatial,
        }
    }
    /// The pose as `world_T_object` (planar: translation (x, y, 0), rotation θ about z).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        match self {
            ObjectPose::Planar(p) => Isometry3::from_parts(
                Translation3::new(p.x, p.y, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), p.z),
            ),
            ObjectPose::Spatial(iso) => *iso,
        }
    }
    /// The pose advanced by the constant velocity `v0` over `dt` (planar: x0 + v0 dt; spatial:
    /// p + ṗ dt, R ← exp([ω dt]×) R with ω in world axes). For integrators. Errors: `v0` not of
    /// length d, or a non-finite entry.
    pub fn integrate(&self, v0: &[f64], dt: f64) -> Result<ObjectPose, SystemError> {
        crate::error::check_vector("v0", v0, self.kind().dim())?;
        crate::error::check_vector("dt", &[dt], 1)?;
        Ok(match self {
            ObjectPose::Planar(p) => ObjectPose::Planar(p + Vector3::new(v0[0], v0[1], v0[2]) * dt),
            ObjectPose::Spatial(iso) => {
                let dp = Vector3::new(v0[0], v0[1], v0[2]) * dt;
                let dr = UnitQuaternion::from_scaled_axis(Vector3::new(v0[3], v0[4], v0[5]) * dt);
                let mut out = *iso;
                out.translation.vector += dp;
                out.rotation = dr * iso.rotation;
                out.rotation.renormalize();
                ObjectPose::Spatial(out)
            }
        })
    }
    /// Checks that every number is finite.
    pub(crate) fn check_finite(&self) -> Result<(), SystemError> {
        match self {
            ObjectPose::Planar(p) => coop_linalg::check_finite("x0", p.as_slice())?,
            ObjectPose::Spatial(iso) => {
                let (t, q) = (iso.translation.vector, iso.rotation.coords);
                coop_linalg::check_finite("x0", &[t[0], t[1], t[2], q[0], q[1], q[2], q[3]])?
            }
        }
        Ok(())
    }
}
