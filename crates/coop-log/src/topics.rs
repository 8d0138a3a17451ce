//! Topic names of a run log (docs/mcap.md).

/// Object pose (`coop.ObjectPose`).
pub const OBJECT_POSE: &str = "/object/pose";
/// Object velocity v0 (`coop.ObjectVelocity`).
pub const OBJECT_VELOCITY: &str = "/object/velocity";
/// Reference pose, velocity and acceleration (`coop.Reference`).
pub const REFERENCE: &str = "/reference";
/// Tracking error (`coop.TrackingError`).
pub const TRACKING_ERROR: &str = "/tracking_error";
/// Control wrench u and its parts u0, us, ud (`coop.ControlWrench`).
pub const CONTROL_WRENCH: &str = "/control/wrench";
/// Sliding variable σ (`coop.SlidingSurface`).
pub const SIGMA: &str = "/control/sigma";
/// Observer estimate Θ̂ beside the true Θ (`coop.DisturbanceEstimate`).
pub const OBSERVER: &str = "/observer/theta";
/// Stacked grasp forces f_ee (`coop.GraspForces`).
pub const GRASP_FORCES: &str = "/grasp/forces";
/// Internal (squeeze) part of the grasp forces (`coop.InternalForces`).
pub const INTERNAL_FORCES: &str = "/grasp/internal_forces";
/// Events: singularities, saturation, faults, divergence (`foxglove.Log`).
pub const EVENTS: &str = "/events";
/// Transforms of the object and every link (`foxglove.FrameTransforms`).
pub const TF: &str = "/tf";
/// Arms as line strips and the object as a box (`foxglove.SceneUpdate`).
pub const SCENE: &str = "/scene";

/// Joint-state topic of arm `arm` (schema `coop.JointState.<arm>`).
pub fn joint_state(arm: &str) -> String {
    format!("/arms/{arm}/joint_state")
}

/// Robot-description topic of arm `arm` (schema `std_msgs/msg/String`, `{data: <URDF>}`).
pub fn robot_description(arm: &str) -> String {
    format!("/arms/{arm}/robot_description")
}
