//! Reference trajectories with analytic derivatives, from serde config.
//!
//! Planar references give `[x, y, θ]` and its first two derivatives; spatial ones give an `Isometry3`
//! with `[ṗ; ω]` and `[p̈; ω̇]` in world axes. Waypoint segments are rest-to-rest quintics
//! `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` (the minimum-jerk profile): velocity and acceleration are zero at every
//! waypoint. Spatial orientation segments rotate about one fixed world axis, `R(t) = Exp(s φ_ab) R_a`
//! with `φ_ab = Log(R_b R_aᵀ)` (the short way, |φ_ab| ≤ π), so `ω = ṡ φ_ab`, `ω̇ = s̈ φ_ab` exactly.
//! Before t = 0 and after the last segment the reference holds still.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::TrajectoryError;
use crate::math::{exp_quat, log_quat};
use crate::pose::ReferenceSample;

/// A reference trajectory sampled at time t.
pub trait Trajectory<P, const D: usize> {
    /// `x0d(t)`, `ẋ0d(t)`, `ẍ0d(t)`.
    fn sample(&self, t: f64) -> Result<ReferenceSample<P, D>, TrajectoryError>;
}

fn fin(field: &'static str, xs: &[f64]) -> Result<(), TrajectoryError> {
    if xs.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(TrajectoryError::NonFinite { field })
    }
}

fn non_negative(field: &'static str, v: f64) -> Result<(), TrajectoryError> {
    fin(field, &[v])?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(TrajectoryError::OutOfRange {
            field,
            value: v,
            reason: "must be >= 0",
        })
    }
}

fn duration(field: &'static str, v: f64) -> Result<(), TrajectoryError> {
    fin(field, &[v])?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(TrajectoryError::OutOfRange {
            field,
            value: v,
            reason: "must be > 0",
        })
    }
}

/// Rest-to-rest quintic `s(τ)`, `ds/dt`, `d²s/dt²` for a segment of length `T` at local time `t`.
fn quintic(t: f64, big_t: f64) -> (f64, f64, f64) {
    let tau = (t / big_t).clamp(0.0, 1.0);
    let t2 = tau * tau;
    let t3 = t2 * tau;
    let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
    let ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / big_t;
    let dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (big_t * big_t);
    (s, ds, dds)
}

/// Finds the segment holding time `t` in cumulative end times `ends`: (index, local time).
/// `None` before the first or after the last segment.
fn locate(ends: &[f64], t: f64) -> Option<(usize, f64)> {
    if t < 0.0 || ends.is_empty() || t >= *ends.last()? {
        return None;
    }
    let i = ends.partition_point(|&e| e <= t);
    let start = if i == 0 { 0.0 } else { ends[i - 1] };
    Some((i, t - start))
}

/// One planar waypoint segment: move to `to` in `duration` seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanarSegment {
    /// Target `[x, y, θ]` (θ interpolated as a number, not wrapped).
    pub to: [f64; 3],
    /// Segment duration, s (> 0).
    pub duration: f64,
}

/// Planar reference configs (`kind` = `circle` | `sinusoid` | `waypoints`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlanarTrajectoryConfig {
    /// `[cx + r cos(ωt + φ), cy + r sin(ωt + φ), θ]`; the paper's (52) is centre 0, r = 0.2, ω = 0.1, θ = 0.
    Circle {
        /// Centre `[cx, cy]`, m.
        #[serde(default)]
        center: [f64; 2],
        /// Radius r ≥ 0, m.
        radius: f64,
        /// Angular rate ω, rad/s (sign sets the direction).
        rate: f64,
        /// Phase φ, rad.
        #[serde(default)]
        phase: f64,
        /// Constant orientation θ, rad.
        #[serde(default)]
        theta: f64,
    },
    /// Per axis `offset + amplitude sin(frequency t + phase)` for x, y, θ.
    Sinusoid {
        /// Offsets.
        #[serde(default)]
        offset: [f64; 3],
        /// Amplitudes.
        amplitude: [f64; 3],
        /// Angular frequencies, rad/s.
        frequency: [f64; 3],
        /// Phases, rad.
        #[serde(default)]
        phase: [f64; 3],
    },
    /// Rest-to-rest quintic segments from `start` through each segment's `to`.
    Waypoints {
        /// Start pose `[x, y, θ]`.
        start: [f64; 3],
        /// Segments in order.
        segments: Vec<PlanarSegment>,
    },
}

impl PlanarTrajectoryConfig {
    /// The paper's reference (52): `[0.2 cos 0.1t, 0.2 sin 0.1t, 0]`.
    pub fn paper() -> Self {
        Self::Circle {
            center: [0.0, 0.0],
            radius: 0.2,
            rate: 0.1,
            phase: 0.0,
            theta: 0.0,
        }
    }
}

/// A validated planar reference, built from [`PlanarTrajectoryConfig`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarTrajectory {
    config: PlanarTrajectoryConfig,
    /// Waypoints: cumulative segment end times.
    ends: Vec<f64>,
}

impl PlanarTrajectory {
    /// Validates the config.
    pub fn new(config: PlanarTrajectoryConfig) -> Result<Self, TrajectoryError> {
        let mut ends = Vec::new();
        match &config {
            PlanarTrajectoryConfig::Circle {
                center,
                radius,
                rate,
                phase,
                theta,
            } => {
                fin("circle.center", center)?;
                non_negative("circle.radius", *radius)?;
                fin("circle.rate", &[*rate])?;
                fin("circle.phase", &[*phase])?;
                fin("circle.theta", &[*theta])?;
            }
            PlanarTrajectoryConfig::Sinusoid {
                offset,
                amplitude,
                frequency,
                phase,
            } => {
                fin("sinusoid.offset", offset)?;
                fin("sinusoid.amplitude", amplitude)?;
                fin("sinusoid.frequency", frequency)?;
                fin("sinusoid.phase", phase)?;
            }
            PlanarTrajectoryConfig::Waypoints { start, segments } => {
                fin("waypoints.start", start)?;
                if segments.is_empty() {
                    return Err(TrajectoryError::NoSegments);
                }
                let mut t = 0.0;
                for s in segments {
                    fin("waypoints.segments.to", &s.to)?;
                    duration("waypoints.segments.duration", s.duration)?;
                    t += s.duration;
                    ends.push(t);
                }
            }
        }
        Ok(Self { config, ends })
    }

    /// The config it was built from.
    pub fn config(&self) -> &PlanarTrajectoryConfig {
        &self.config
    }
}

impl Trajectory<Vector3<f64>, 3> for PlanarTrajectory {
    fn sample(&self, t: f64) -> Result<ReferenceSample<Vector3<f64>, 3>, TrajectoryError> {
        if !t.is_finite() {
            return Err(TrajectoryError::NonFiniteTime { t });
        }
        Ok(match &self.config {
            PlanarTrajectoryConfig::Circle {
                center,
                radius,
                rate,
                phase,
                theta,
            } => {
                let a = rate * t + phase;
                let (s, c) = a.sin_cos();
                ReferenceSample {
                    pose: Vector3::new(center[0] + radius * c, center[1] + radius * s, *theta),
                    velocity: Vector3::new(-radius * rate * s, radius * rate * c, 0.0),
                    acceleration: Vector3::new(
                        -radius * rate * rate * c,
                        -radius * rate * rate * s,
                        0.0,
                    ),
                }
            }
            PlanarTrajectoryConfig::Sinusoid {
                offset,
                amplitude,
                frequency,
                phase,
            } => {
                let mut r = ReferenceSample {
                    pose: Vector3::zeros(),
                    velocity: Vector3::zeros(),
                    acceleration: Vector3::zeros(),
                };
                for i in 0..3 {
                    let (s, c) = (frequency[i] * t + phase[i]).sin_cos();
                    r.pose[i] = offset[i] + amplitude[i] * s;
                    r.velocity[i] = amplitude[i] * frequency[i] * c;
                    r.acceleration[i] = -amplitude[i] * frequency[i] * frequency[i] * s;
                }
                r
            }
            PlanarTrajectoryConfig::Waypoints { start, segments } => {
                let hold = |p: [f64; 3]| ReferenceSample {
                    pose: Vector3::from(p),
                    velocity: Vector3::zeros(),
                    acceleration: Vector3::zeros(),
                };
                match locate(&self.ends, t) {
                    None if t < 0.0 => hold(*start),
                    None => hold(segments[segments.len() - 1].to),
                    Some((i, tl)) => {
                        let a = Vector3::from(if i == 0 { *start } else { segments[i - 1].to });
                        let d = Vector3::from(segments[i].to) - a;
                        let (s, ds, dds) = quintic(tl, segments[i].duration);
                        ReferenceSample {
                            pose: a + s * d,
                            velocity: ds * d,
                            acceleration: dds * d,
                        }
                    }
                }
            }
        })
    }
}

/// A spatial waypoint: position and orientation as a rotation vector (axis × angle, world frame).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpatialWaypoint {
    /// Position, m.
    pub position: [f64; 3],
    /// Orientation `R = Exp(rotation)`, rad.
    #[serde(default)]
    pub rotation: [f64; 3],
}

/// One spatial segment: move to the waypoint in `duration` seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpatialSegment {
    /// Target position, m.
    pub position: [f64; 3],
    /// Target orientation (rotation vector), rad.
    #[serde(default)]
    pub rotation: [f64; 3],
    /// Duration, s (> 0).
    pub duration: f64,
}

/// Spatial reference configs (`kind` = `circle` | `sinusoid` | `waypoints`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SpatialTrajectoryConfig {
    /// `p = c + r (cos(ωt+φ) u + sin(ωt+φ) v)` in the plane spanned by `axis_u`, `axis_v`
    /// (orthonormalised, u first), fixed orientation `Exp(rotation)`.
    Circle {
        /// Centre, m.
        #[serde(default)]
        center: [f64; 3],
        /// Radius ≥ 0, m.
        radius: f64,
        /// Angular rate, rad/s.
        rate: f64,
        /// Phase, rad.
        #[serde(default)]
        phase: f64,
        /// First in-plane axis (default x).
        #[serde(default = "unit_x")]
        axis_u: [f64; 3],
        /// Second in-plane axis (default y).
        #[serde(default = "unit_y")]
        axis_v: [f64; 3],
        /// Constant orientation (rotation vector).
        #[serde(default)]
        rotation: [f64; 3],
    },
    /// Position per axis `offset + amplitude sin(frequency t + phase)`; orientation
    /// `Exp(n θ(t)) Exp(rotation)` with `θ = rotation_amplitude sin(rotation_frequency t + rotation_phase)`
    /// about the fixed unit axis n = `rotation_axis`.
    Sinusoid {
        /// Position offsets.
        #[serde(default)]
        offset: [f64; 3],
        /// Position amplitudes.
        amplitude: [f64; 3],
        /// Position angular frequencies, rad/s.
        frequency: [f64; 3],
        /// Position phases.
        #[serde(default)]
        phase: [f64; 3],
        /// Base orientation (rotation vector).
        #[serde(default)]
        rotation: [f64; 3],
        /// Axis of the oscillating rotation (normalised; may be zero if the amplitude is zero).
        #[serde(default = "unit_z")]
        rotation_axis: [f64; 3],
        /// Angle amplitude, rad.
        #[serde(default)]
        rotation_amplitude: f64,
        /// Angle frequency, rad/s.
        #[serde(default)]
        rotation_frequency: f64,
        /// Angle phase, rad.
        #[serde(default)]
        rotation_phase: f64,
    },
    /// Rest-to-rest quintic segments; orientation about a fixed axis per segment (module docs).
    Waypoints {
        /// Start pose.
        start: SpatialWaypoint,
        /// Segments in order.
        segments: Vec<SpatialSegment>,
    },
}

fn unit_x() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}
fn unit_y() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn unit_z() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

#[derive(Debug, Clone, PartialEq)]
enum SpatialKind {
    Circle {
        center: Vector3<f64>,
        radius: f64,
        rate: f64,
        phase: f64,
        u: Vector3<f64>,
        v: Vector3<f64>,
        rotation: UnitQuaternion<f64>,
    },
    Sinusoid {
        offset: [f64; 3],
        amplitude: [f64; 3],
        frequency: [f64; 3],
        phase: [f64; 3],
        base: UnitQuaternion<f64>,
        axis: Vector3<f64>,
        rot_amp: f64,
        rot_freq: f64,
        rot_phase: f64,
    },
    Waypoints {
        /// Per segment: start position, position delta, start rotation, rotation vector, duration.
        segments: Vec<SpatialSegmentData>,
        ends: Vec<f64>,
        start: (Vector3<f64>, UnitQuaternion<f64>),
        end: (Vector3<f64>, UnitQuaternion<f64>),
    },
}

#[derive(Debug, Clone, PartialEq)]
struct SpatialSegmentData {
    p_a: Vector3<f64>,
    dp: Vector3<f64>,
    r_a: UnitQuaternion<f64>,
    phi: Vector3<f64>,
    duration: f64,
}

/// A validated spatial reference, built from [`SpatialTrajectoryConfig`].
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialTrajectory {
    kind: SpatialKind,
}

impl SpatialTrajectory {
    /// Validates the config and precomputes rotations and plane axes.
    pub fn new(config: &SpatialTrajectoryConfig) -> Result<Self, TrajectoryError> {
        let kind = match config {
            SpatialTrajectoryConfig::Circle {
                center,
                radius,
                rate,
                phase,
                axis_u,
                axis_v,
                rotation,
            } => {
                fin("circle.center", center)?;
                non_negative("circle.radius", *radius)?;
                fin("circle.rate", &[*rate])?;
                fin("circle.phase", &[*phase])?;
                fin("circle.axis_u", axis_u)?;
                fin("circle.axis_v", axis_v)?;
                fin("circle.rotation", rotation)?;
                let u0 = Vector3::from(*axis_u);
                let v0 = Vector3::from(*axis_v);
                let un = u0.norm();
                if un < 1e-12 {
                    return Err(TrajectoryError::DegeneratePlane);
                }
                let u = u0 / un;
                let v1 = v0 - u * u.dot(&v0);
                let vn = v1.norm();
                if vn < 1e-9 * v0.norm().max(1.0) || vn < 1e-12 {
                    return Err(TrajectoryError::DegeneratePlane);
                }
                SpatialKind::Circle {
                    center: Vector3::from(*center),
                    radius: *radius,
                    rate: *rate,
                    phase: *phase,
                    u,
                    v: v1 / vn,
                    rotation: exp_quat(&Vector3::from(*rotation)),
                }
            }
            SpatialTrajectoryConfig::Sinusoid {
                offset,
                amplitude,
                frequency,
                phase,
                rotation,
                rotation_axis,
                rotation_amplitude,
                rotation_frequency,
                rotation_phase,
            } => {
                fin("sinusoid.offset", offset)?;
                fin("sinusoid.amplitude", amplitude)?;
                fin("sinusoid.frequency", frequency)?;
                fin("sinusoid.phase", phase)?;
                fin("sinusoid.rotation", rotation)?;
                fin("sinusoid.rotation_axis", rotation_axis)?;
                fin(
                    "sinusoid.rotation_amplitude/frequency/phase",
                    &[*rotation_amplitude, *rotation_frequency, *rotation_phase],
                )?;
                let n = Vector3::from(*rotation_axis);
                let nn = n.norm();
                let axis = if nn > 1e-12 {
                    n / nn
                } else if *rotation_amplitude == 0.0 {
                    Vector3::z()
                } else {
                    return Err(TrajectoryError::OutOfRange {
                        field: "sinusoid.rotation_axis",
                        value: nn,
                        reason: "must be non-zero when rotation_amplitude != 0",
                    });
                };
                SpatialKind::Sinusoid {
                    offset: *offset,
                    amplitude: *amplitude,
                    frequency: *frequency,
                    phase: *phase,
                    base: exp_quat(&Vector3::from(*rotation)),
                    axis,
                    rot_amp: *rotation_amplitude,
                    rot_freq: *rotation_frequency,
                    rot_phase: *rotation_phase,
                }
            }
            SpatialTrajectoryConfig::Waypoints { start, segments } => {
                fin("waypoints.start.position", &start.position)?;
                fin("waypoints.start.rotation", &start.rotation)?;
                if segments.is_empty() {
                    return Err(TrajectoryError::NoSegments);
                }
                let mut p = Vector3::from(start.position);
                let mut r = exp_quat(&Vector3::from(start.rotation));
                let first = (p, r);
                let mut data = Vec::with_capacity(segments.len());
                let mut ends = Vec::with_capacity(segments.len());
                let mut t = 0.0;
                for s in segments {
                    fin("waypoints.segments.position", &s.position)?;
                    fin("waypoints.segments.rotation", &s.rotation)?;
                    duration("waypoints.segments.duration", s.duration)?;
                    let pb = Vector3::from(s.position);
                    let rb = exp_quat(&Vector3::from(s.rotation));
                    data.push(SpatialSegmentData {
                        p_a: p,
                        dp: pb - p,
                        r_a: r,
                        phi: log_quat(&(rb * r.inverse())),
                        duration: s.duration,
                    });
                    t += s.duration;
                    ends.push(t);
                    p = pb;
                    r = rb;
                }
                SpatialKind::Waypoints {
                    segments: data,
                    ends,
                    start: first,
                    end: (p, r),
                }
            }
        };
        Ok(Self { kind })
    }
}

fn iso(p: Vector3<f64>, r: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p), r)
}

fn six(a: Vector3<f64>, b: Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

impl Trajectory<Isometry3<f64>, 6> for SpatialTrajectory {
    fn sample(&self, t: f64) -> Result<ReferenceSample<Isometry3<f64>, 6>, TrajectoryError> {
        if !t.is_finite() {
            return Err(TrajectoryError::NonFiniteTime { t });
        }
        let z = Vector3::zeros();
        Ok(match &self.kind {
            SpatialKind::Circle {
                center,
                radius,
                rate,
                phase,
                u,
                v,
                rotation,
            } => {
                let (s, c) = (rate * t + phase).sin_cos();
                let p = center + (u * c + v * s) * *radius;
                let vel = (v * c - u * s) * (radius * rate);
                let acc = (u * c + v * s) * (-radius * rate * rate);
                ReferenceSample {
                    pose: iso(p, *rotation),
                    velocity: six(vel, z),
                    acceleration: six(acc, z),
                }
            }
            SpatialKind::Sinusoid {
                offset,
                amplitude,
                frequency,
                phase,
                base,
                axis,
                rot_amp,
                rot_freq,
                rot_phase,
            } => {
                let mut p = Vector3::zeros();
                let mut vel = Vector3::zeros();
                let mut acc = Vector3::zeros();
                for i in 0..3 {
                    let (s, c) = (frequency[i] * t + phase[i]).sin_cos();
                    p[i] = offset[i] + amplitude[i] * s;
                    vel[i] = amplitude[i] * frequency[i] * c;
                    acc[i] = -amplitude[i] * frequency[i] * frequency[i] * s;
                }
                let (s, c) = (rot_freq * t + rot_phase).sin_cos();
                let th = rot_amp * s;
                let th_d = rot_amp * rot_freq * c;
                let th_dd = -rot_amp * rot_freq * rot_freq * s;
                ReferenceSample {
                    pose: iso(p, exp_quat(&(axis * th)) * base),
                    velocity: six(vel, axis * th_d),
                    acceleration: six(acc, axis * th_dd),
                }
            }
            SpatialKind::Waypoints {
                segments,
                ends,
                start,
                end,
            } => match locate(ends, t) {
                None => {
                    let (p, r) = if t < 0.0 { start } else { end };
                    ReferenceSample {
                        pose: iso(*p, *r),
                        velocity: Vector6::zeros(),
                        acceleration: Vector6::zeros(),
                    }
                }
                Some((i, tl)) => {
                    let sg = &segments[i];
                    let (s, ds, dds) = quintic(tl, sg.duration);
                    ReferenceSample {
                        pose: iso(sg.p_a + sg.dp * s, exp_quat(&(sg.phi * s)) * sg.r_a),
                        velocity: six(sg.dp * ds, sg.phi * ds),
                        acceleration: six(sg.dp * dds, sg.phi * dds),
                    }
                }
            },
        })
    }
}
