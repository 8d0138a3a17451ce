//! The object space: planar or spatial, the one type every crate names it by (coop-system's object
//! and grasps, coop-log's field names, coop-plot, coop-ros); here because this is the lowest crate
//! they all depend on.

/// Whether the object moves in the plane (SE(2) in the world x–y plane, d = 3) or in space (SE(3),
/// d = 6): the one name of the object space across the crates; it fixes the field names of logs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectSpace {
    /// x0 = [x, y, θ], v0 = [ẋ, ẏ, θ̇], wrenches [fx, fy, τz].
    Planar,
    /// Pose (p, R), v0 = [ṗ; ω] in world axes, wrenches [f; τ].
    Spatial,
}

impl ObjectSpace {
    /// The object-space dimension d.
    pub fn dim(self) -> usize {
        match self {
            ObjectSpace::Planar => 3,
            ObjectSpace::Spatial => 6,
        }
    }

    /// Field names of object-space vectors (velocities, errors, σ, Θ): planar `x, y, theta`;
    /// spatial `x, y, z` (linear) then `rx, ry, rz` (angular), world axes.
    pub fn axis_names(self) -> &'static [&'static str] {
        match self {
            ObjectSpace::Planar => &["x", "y", "theta"],
            ObjectSpace::Spatial => &["x", "y", "z", "rx", "ry", "rz"],
        }
    }

    /// Field names of a pose: planar `x, y, theta`; spatial position `x, y, z` and unit quaternion
    /// `qx, qy, qz, qw`.
    pub fn pose_names(self) -> &'static [&'static str] {
        match self {
            ObjectSpace::Planar => &["x", "y", "theta"],
            ObjectSpace::Spatial => &["x", "y", "z", "qx", "qy", "qz", "qw"],
        }
    }

    /// Field names of an object wrench: planar `fx, fy, tz`; spatial `fx, fy, fz, tx, ty, tz`.
    pub fn wrench_names(self) -> &'static [&'static str] {
        match self {
            ObjectSpace::Planar => &["fx", "fy", "tz"],
            ObjectSpace::Spatial => &["fx", "fy", "fz", "tx", "ty", "tz"],
        }
    }

    /// Field names of one arm's grasp force: point grasps carry a force only (planar `fx, fy`;
    /// spatial `fx, fy, fz`), rigid grasps a full wrench (as [`ObjectSpace::wrench_names`]).
    pub fn grasp_force_names(self, rigid: bool) -> &'static [&'static str] {
        match (self, rigid) {
            (ObjectSpace::Planar, false) => &["fx", "fy"],
            (ObjectSpace::Spatial, false) => &["fx", "fy", "fz"],
            (s, true) => s.wrench_names(),
        }
    }

    /// "planar" or "spatial".
    pub fn name(self) -> &'static str {
        match self {
            ObjectSpace::Planar => "planar",
            ObjectSpace::Spatial => "spatial",
        }
    }
}
