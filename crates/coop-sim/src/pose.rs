//! Bridges the object's configuration space between coop-system ([`ObjectPose`]), coop-control
//! (`Vector3` planar / `Isometry3` spatial) and the integrators' flat state vectors.
//!
//! Flat pose layout: planar `[x, y, θ]` (3 numbers, ẋ0 = v0); spatial `[x, y, z, qx, qy, qz, qw]`
//! (7 numbers, ṗ = v0[0..3], q̇ = ½ (ω, 0) ⊗ q with ω in world axes; the quaternion is renormalised
//! after every accepted step).

use coop_control::{
    PlanarTrajectory, PlanarTrajectoryConfig, SpatialTrajectory, SpatialTrajectoryConfig,
    Trajectory,
};
use coop_system::{ObjectPose, ObjectSpace};
use nalgebra::{Isometry3, Quaternion, SVector, Translation3, UnitQuaternion, Vector3};

use crate::scenario::RawSection;
use crate::{ScenarioError, SimError};

/// A configuration space the simulator can run: planar (`Vector3<f64>`, D = 3) or spatial
/// (`Isometry3<f64>`, D = 6).
pub trait SimPose<const D: usize>:
    coop_control::PoseSpace<D> + crate::controllers::Construct<D> + Copy + 'static
{
    /// Length of the flat pose.
    const FLAT: usize;
    /// Number of position coordinates (2 planar, 3 spatial), the first entries of an error vector.
    const POSITION_DIM: usize;
    /// The coop-system object kind.
    const KIND: ObjectSpace;
    /// Converts from coop-system's pose (None for the other kind).
    fn from_system(p: &ObjectPose) -> Option<Self>;
    /// Converts to coop-system's pose.
    fn to_system(&self) -> ObjectPose;
    /// Writes the flat pose.
    fn write_flat(&self, out: &mut [f64]);
    /// Reads a flat pose (spatial: normalising the quaternion).
    fn read_flat(x: &[f64]) -> Self;
    /// Time derivative of the flat pose under velocity `v0`.
    fn flat_rate(x: &[f64], v0: &[f64], out: &mut [f64]);
    /// Renormalises a flat pose in place (spatial quaternion).
    fn normalize_flat(x: &mut [f64]);
    /// Builds the reference trajectory from the scenario's `[reference]` section.
    fn trajectory(raw: &RawSection) -> Result<Box<dyn Trajectory<Self, D> + Send>, SimError>;
    /// Pose from scenario numbers (planar `[x, y, θ]`; spatial `[x, y, z, roll, pitch, yaw]`).
    fn from_numbers(v: &[f64]) -> Option<Self>;
    /// The pose moved by a small error `e` (planar: added; spatial: translation added, rotation
    /// `exp(e_rot) R`).
    fn perturbed(&self, e: &[f64]) -> Self;
}

fn decode<T: serde::de::DeserializeOwned>(raw: &RawSection, what: &str) -> Result<T, SimError> {
    serde_json::from_value::<T>(serde_json::Value::Object(raw.table.clone())).map_err(|e| {
        let message = e.to_string().trim().replace('\n', "; ");
        // A key an override set (`--set reference.foo=1`) is blamed on the override.
        let named = message
            .split("unknown field `")
            .nth(1)
            .and_then(|r| r.split('`').next());
        if let Some((key, origin)) =
            named.and_then(|k| raw.overridden.iter().rev().find(|(o, _)| o == k))
        {
            return SimError::Scenario(ScenarioError::Override {
                origin: origin.clone(),
                key: format!("{what}.{key}"),
                message,
            });
        }
        let (line, column) = crate::scenario::locate_key(&raw.file, raw.line, &message, "");
        SimError::Scenario(ScenarioError::Toml {
            file: raw.file.clone(),
            line,
            column,
            key: what.to_string(),
            message,
        })
    })
}

fn bad_reference(raw: &RawSection, e: impl std::fmt::Display) -> SimError {
    SimError::Scenario(ScenarioError::Invalid {
        file: raw.file.clone(),
        key: "reference".into(),
        message: e.to_string(),
    })
}

impl SimPose<3> for Vector3<f64> {
    const FLAT: usize = 3;
    const POSITION_DIM: usize = 2;
    const KIND: ObjectSpace = ObjectSpace::Planar;
    fn from_system(p: &ObjectPose) -> Option<Self> {
        match p {
            ObjectPose::Planar(v) => Some(*v),
            ObjectPose::Spatial(_) => None,
        }
    }
    fn to_system(&self) -> ObjectPose {
        ObjectPose::Planar(*self)
    }
    fn write_flat(&self, out: &mut [f64]) {
        out[..3].copy_from_slice(self.as_slice());
    }
    fn read_flat(x: &[f64]) -> Self {
        Vector3::new(x[0], x[1], x[2])
    }
    fn flat_rate(_x: &[f64], v0: &[f64], out: &mut [f64]) {
        out[..3].copy_from_slice(&v0[..3]);
    }
    fn normalize_flat(_x: &mut [f64]) {}
    fn trajectory(raw: &RawSection) -> Result<Box<dyn Trajectory<Self, 3> + Send>, SimError> {
        let cfg: PlanarTrajectoryConfig = decode(raw, "reference")?;
        Ok(Box::new(
            PlanarTrajectory::new(cfg).map_err(|e| bad_reference(raw, e))?,
        ))
    }
    fn from_numbers(v: &[f64]) -> Option<Self> {
        (v.len() == 3).then(|| Vector3::new(v[0], v[1], v[2]))
    }
    fn perturbed(&self, e: &[f64]) -> Self {
        self + Vector3::new(e[0], e[1], e[2])
    }
}

impl SimPose<6> for Isometry3<f64> {
    const FLAT: usize = 7;
    const POSITION_DIM: usize = 3;
    const KIND: ObjectSpace = ObjectSpace::Spatial;
    fn from_system(p: &ObjectPose) -> Option<Self> {
        match p {
            ObjectPose::Spatial(i) => Some(*i),
            ObjectPose::Planar(_) => None,
        }
    }
    fn to_system(&self) -> ObjectPose {
        ObjectPose::Spatial(*self)
    }
    fn write_flat(&self, out: &mut [f64]) {
        let t = self.translation.vector;
        let q = self.rotation.coords; // [x, y, z, w]
        out[..7].copy_from_slice(&[t.x, t.y, t.z, q.x, q.y, q.z, q.w]);
    }
    fn read_flat(x: &[f64]) -> Self {
        let q = UnitQuaternion::from_quaternion(Quaternion::new(x[6], x[3], x[4], x[5]));
        Isometry3::from_parts(Translation3::new(x[0], x[1], x[2]), q)
    }
    fn flat_rate(x: &[f64], v0: &[f64], out: &mut [f64]) {
        out[..3].copy_from_slice(&v0[..3]);
        // q̇ = ½ (ω, 0) ⊗ q, ω in world axes (left multiplication).
        let q = Quaternion::new(x[6], x[3], x[4], x[5]);
        let w = Quaternion::new(0.0, v0[3], v0[4], v0[5]);
        let qd = (w * q) * 0.5;
        out[3] = qd.i;
        out[4] = qd.j;
        out[5] = qd.k;
        out[6] = qd.w;
    }
    fn normalize_flat(x: &mut [f64]) {
        let n = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]).sqrt();
        if n > 0.0 && n.is_finite() {
            for v in &mut x[3..7] {
                *v /= n;
            }
        }
    }
    fn trajectory(raw: &RawSection) -> Result<Box<dyn Trajectory<Self, 6> + Send>, SimError> {
        let cfg: SpatialTrajectoryConfig = decode(raw, "reference")?;
        Ok(Box::new(
            SpatialTrajectory::new(&cfg).map_err(|e| bad_reference(raw, e))?,
        ))
    }
    fn from_numbers(v: &[f64]) -> Option<Self> {
        (v.len() == 6).then(|| {
            Isometry3::from_parts(
                Translation3::new(v[0], v[1], v[2]),
                UnitQuaternion::from_euler_angles(v[3], v[4], v[5]),
            )
        })
    }
    fn perturbed(&self, e: &[f64]) -> Self {
        let mut out = *self;
        out.translation.vector += Vector3::new(e[0], e[1], e[2]);
        out.rotation =
            UnitQuaternion::from_scaled_axis(Vector3::new(e[3], e[4], e[5])) * self.rotation;
        out
    }
}

/// Copies a slice into a fixed-size vector.
pub(crate) fn svec<const D: usize>(x: &[f64]) -> SVector<f64, D> {
    SVector::<f64, D>::from_column_slice(&x[..D])
}
