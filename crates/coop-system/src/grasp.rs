//! Grasps and grasp kinematics: the blocks of G_grasp (ẋ_i = G_i v0, the paper's J_i(x0) of Section 6)
//! and of Ġ_grasp, and the task-space coordinates of a grasp.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Vector3};

use crate::pose::{ObjectPose, ObjectSpace};

/// How an arm's tip holds its grasp frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraspKind {
    /// The tip origin coincides with the grasp point; the tip's orientation is free (the paper's
    /// two-link arms).
    Point,
    /// The tip frame coincides with the grasp frame (position and orientation).
    Rigid,
}

impl GraspKind {
    /// "point" or "rigid".
    pub fn name(self) -> &'static str {
        match self {
            GraspKind::Point => "point",
            GraspKind::Rigid => "rigid",
        }
    }
}

/// An arm's attachment: the grasp frame's name on the object and the kind of grasp.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GraspSpec {
    /// Name of a grasp frame of the object.
    pub frame: String,
    /// Point or rigid.
    pub kind: GraspKind,
}

impl GraspSpec {
    /// Point grasp on `frame`.
    pub fn point(frame: &str) -> GraspSpec {
        GraspSpec {
            frame: frame.to_string(),
            kind: GraspKind::Point,
        }
    }
    /// Rigid grasp on `frame`.
    pub fn rigid(frame: &str) -> GraspSpec {
        GraspSpec {
            frame: frame.to_string(),
            kind: GraspKind::Rigid,
        }
    }
}

/// Task-space dimension t_i of a grasp: planar point 2, planar rigid 3, spatial point 3, spatial rigid 6.
pub fn task_dimension(object: ObjectSpace, grasp: GraspKind) -> usize {
    match (object, grasp) {
        (ObjectSpace::Planar, GraspKind::Point) => 2,
        (ObjectSpace::Planar, GraspKind::Rigid) => 3,
        (ObjectSpace::Spatial, GraspKind::Point) => 3,
        (ObjectSpace::Spatial, GraspKind::Rigid) => 6,
    }
}

/// Rows of the 6×n world-aligned tip Jacobian (linear rows first) that form the task Jacobian.
pub fn task_rows(object: ObjectSpace, grasp: GraspKind) -> &'static [usize] {
    match (object, grasp) {
        (ObjectSpace::Planar, GraspKind::Point) => &[0, 1],
        (ObjectSpace::Planar, GraspKind::Rigid) => &[0, 1, 5],
        (ObjectSpace::Spatial, GraspKind::Point) => &[0, 1, 2],
        (ObjectSpace::Spatial, GraspKind::Rigid) => &[0, 1, 2, 3, 4, 5],
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// World-frame offset r from the object origin to the grasp origin (planar: z = 0).
pub fn grasp_offset(x0: &ObjectPose, object_t_grasp: &Isometry3<f64>) -> Vector3<f64> {
    grasp_pose_and_offset(x0.kind(), &x0.to_isometry(), object_t_grasp).1
}

/// The grasp frame's world pose and its offset r from the object origin (planar: z = 0), from the
/// object's world pose `world_t_object` (evaluated once for several grasps).
pub(crate) fn grasp_pose_and_offset(
    kind: ObjectSpace,
    world_t_object: &Isometry3<f64>,
    object_t_grasp: &Isometry3<f64>,
) -> (Isometry3<f64>, Vector3<f64>) {
    let pose = world_t_object * object_t_grasp;
    let mut r = pose.translation.vector - world_t_object.translation.vector;
    if kind == ObjectSpace::Planar {
        r.z = 0.0;
    }
    (pose, r)
}

/// Pose of a grasp frame in the world, `world_T_grasp = world_T_object · object_T_grasp`.
pub fn grasp_world_pose(x0: &ObjectPose, object_t_grasp: &Isometry3<f64>) -> Isometry3<f64> {
    x0.to_isometry() * object_t_grasp
}

/// Writes the block of G_grasp (t×d, ẋ_i = G_i v0) and of Ġ_grasp for one attachment into rows
/// `row..row+t` of `g` and `gdot` (the other rows are untouched). Section 3 eq. 6 in the direction
/// docs/paper.md §3 fixes (object velocity → grasp velocity).
///
/// With r the world offset of the grasp from the object origin:
/// planar point `[[1, 0, −r_y], [0, 1, r_x]]`, planar rigid adds `[0, 0, 1]`;
/// spatial point `[I, −[r]×]`, spatial rigid `[[I, −[r]×], [0, I]]`; Ġ replaces r by ṙ = ω × r.
///
/// # Panics
/// If `g`/`gdot` have fewer than `row + t` rows or `d` columns, or `v0` fewer than d entries (sizes
/// are the caller's, fixed at construction: [`crate::CooperativeSystem`] and
/// [`crate::ConstrainedPlant`] check user data before calling).
#[allow(clippy::too_many_arguments)]
pub fn attachment_jacobian(
    object: ObjectSpace,
    grasp: GraspKind,
    x0: &ObjectPose,
    object_t_grasp: &Isometry3<f64>,
    v0: &DVector<f64>,
    g: &mut DMatrix<f64>,
    gdot: &mut DMatrix<f64>,
    row: usize,
) {
    let r = grasp_offset(x0, object_t_grasp);
    attachment_jacobian_at(object, grasp, &r, v0, g, gdot, row);
}

/// [`attachment_jacobian`] from the grasp's world offset `r` (as [`grasp_offset`] gives it), for
/// callers that have it already.
pub(crate) fn attachment_jacobian_at(
    object: ObjectSpace,
    grasp: GraspKind,
    r: &Vector3<f64>,
    v0: &DVector<f64>,
    g: &mut DMatrix<f64>,
    gdot: &mut DMatrix<f64>,
    row: usize,
) {
    let r = *r;
    let t = task_dimension(object, grasp);
    let d = object.dim();
    for i in row..row + t {
        for j in 0..d {
            g[(i, j)] = 0.0;
            gdot[(i, j)] = 0.0;
        }
    }
    match object {
        ObjectSpace::Planar => {
            let w = v0[2];
            let rd = Vector3::new(-w * r.y, w * r.x, 0.0);
            g[(row, 0)] = 1.0;
            g[(row, 2)] = -r.y;
            g[(row + 1, 1)] = 1.0;
            g[(row + 1, 2)] = r.x;
            gdot[(row, 2)] = -rd.y;
            gdot[(row + 1, 2)] = rd.x;
            if grasp == GraspKind::Rigid {
                g[(row + 2, 2)] = 1.0;
            }
        }
        ObjectSpace::Spatial => {
            let w = Vector3::new(v0[3], v0[4], v0[5]);
            let rd = w.cross(&r);
            let sr = -skew(&r);
            let srd = -skew(&rd);
            for i in 0..3 {
                g[(row + i, i)] = 1.0;
                for j in 0..3 {
                    g[(row + i, 3 + j)] = sr[(i, j)];
                    gdot[(row + i, 3 + j)] = srd[(i, j)];
                }
            }
            if grasp == GraspKind::Rigid {
                for i in 0..3 {
                    g[(row + 3 + i, 3 + i)] = 1.0;
                }
            }
        }
    }
}

/// Grasp-frame coordinates in an arm's task space: the position rows and, for rigid grasps, the
/// orientation error. Writes `tip − grasp` into `out[..t]` (panics if `out` is shorter): position difference (world), then
/// (rigid) the rotation vector of `R_tip R_graspᵀ` (spatial, world axes) or the wrapped angle difference
/// about z (planar). This is the grasp constraint c_i(q, x0) of the plant and the residual of IK.
pub fn grasp_error(
    object: ObjectSpace,
    grasp: GraspKind,
    tip: &Isometry3<f64>,
    grasp_pose: &Isometry3<f64>,
    out: &mut [f64],
) {
    let dp = tip.translation.vector - grasp_pose.translation.vector;
    match (object, grasp) {
        (ObjectSpace::Planar, GraspKind::Point) => {
            out[0] = dp.x;
            out[1] = dp.y;
        }
        (ObjectSpace::Planar, GraspKind::Rigid) => {
            out[0] = dp.x;
            out[1] = dp.y;
            let rel = tip.rotation * grasp_pose.rotation.inverse();
            // Angle about world z of the relative rotation (the planar arms rotate about z only).
            let m = rel.to_rotation_matrix();
            out[2] = m[(1, 0)].atan2(m[(0, 0)]);
        }
        (ObjectSpace::Spatial, GraspKind::Point) => {
            out[0] = dp.x;
            out[1] = dp.y;
            out[2] = dp.z;
        }
        (ObjectSpace::Spatial, GraspKind::Rigid) => {
            let rel = tip.rotation * grasp_pose.rotation.inverse();
            let e = rel.scaled_axis();
            out[0] = dp.x;
            out[1] = dp.y;
            out[2] = dp.z;
            out[3] = e.x;
            out[4] = e.y;
            out[5] = e.z;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};
    use proptest::prelude::*;

    fn g_block(
        kind: ObjectSpace,
        gk: GraspKind,
        x0: &ObjectPose,
        l: &Isometry3<f64>,
        v0: &DVector<f64>,
    ) -> (DMatrix<f64>, DMatrix<f64>) {
        let t = task_dimension(kind, gk);
        let d = kind.dim();
        let mut g = DMatrix::zeros(t, d);
        let mut gd = DMatrix::zeros(t, d);
        attachment_jacobian(kind, gk, x0, l, v0, &mut g, &mut gd, 0);
        (g, gd)
    }

    /// Grasp task coordinates along a path: position, and for rigid grasps the orientation (planar: angle).
    fn grasp_position(x0: &ObjectPose, l: &Isometry3<f64>) -> Vector3<f64> {
        grasp_world_pose(x0, l).translation.vector
    }

    #[test]
    fn paper_j1_is_reproduced() {
        // Section 6: J_1(x0) = [[1,0, l0/2 sinθ],[0,1,−l0/2 cosθ],[1,0,−l0/2 sinθ],[0,1, l0/2 cosθ]].
        let l0 = 0.1;
        for &theta in &[0.0, 0.3, -1.2, 2.5] {
            let x0 = ObjectPose::planar(0.1, -0.2, theta);
            let v0 = DVector::from_vec(vec![0.0, 0.0, 0.7]);
            let left = Isometry3::translation(-l0 / 2.0, 0.0, 0.0);
            let right = Isometry3::translation(l0 / 2.0, 0.0, 0.0);
            let mut g = DMatrix::zeros(4, 3);
            let mut gd = DMatrix::zeros(4, 3);
            attachment_jacobian(
                ObjectSpace::Planar,
                GraspKind::Point,
                &x0,
                &left,
                &v0,
                &mut g,
                &mut gd,
                0,
            );
            attachment_jacobian(
                ObjectSpace::Planar,
                GraspKind::Point,
                &x0,
                &right,
                &v0,
                &mut g,
                &mut gd,
                2,
            );
            let (s, c) = theta.sin_cos();
            let printed = DMatrix::from_row_slice(
                4,
                3,
                &[
                    1.0,
                    0.0,
                    l0 / 2.0 * s,
                    0.0,
                    1.0,
                    -l0 / 2.0 * c,
                    1.0,
                    0.0,
                    -l0 / 2.0 * s,
                    0.0,
                    1.0,
                    l0 / 2.0 * c,
                ],
            );
            assert!((g - printed).norm() < 1e-15);
        }
    }

    proptest! {
        /// G v0 is the time derivative of the grasp coordinates and Ġ v0 their second derivative at
        /// v̇0 = 0, both checked by central differences along the motion with constant v0.
        #[test]
        fn planar_g_and_gdot_match_finite_differences(
            p in proptest::array::uniform3(-1.0f64..1.0), v in proptest::array::uniform3(-2.0f64..2.0),
            l in proptest::array::uniform3(-0.5f64..0.5), rigid in any::<bool>())
        {
            let gk = if rigid { GraspKind::Rigid } else { GraspKind::Point };
            let x0 = ObjectPose::planar(p[0], p[1], p[2]);
            let local = Isometry3::from_parts(Translation3::new(l[0], l[1], 0.0), UnitQuaternion::from_axis_angle(&Vector3::z_axis(), l[2]));
            let v0 = DVector::from_column_slice(&v);
            let (g, gd) = g_block(ObjectSpace::Planar, gk, &x0, &local, &v0);
            let coords = |h: f64| {
                let xp = x0.integrate(&v, h).unwrap();
                let pos = grasp_position(&xp, &local);
                let ang = match xp { ObjectPose::Planar(q) => q.z + l[2], _ => unreachable!() };
                if rigid { DVector::from_vec(vec![pos.x, pos.y, ang]) } else { DVector::from_vec(vec![pos.x, pos.y]) }
            };
            let h = 1e-5;
            let vel_fd = (coords(h) - coords(-h)) / (2.0 * h);
            let acc_fd = (coords(h) - coords(0.0) * 2.0 + coords(-h)) / (h * h);
            prop_assert!((&g * &v0 - vel_fd).norm() < 1e-8);
            prop_assert!((&gd * &v0 - acc_fd).norm() < 1e-4);
            // Ġ itself against the difference quotient of G along the motion.
            let (gp, _) = g_block(ObjectSpace::Planar, gk, &x0.integrate(&v, h).unwrap(), &local, &v0);
            let (gm, _) = g_block(ObjectSpace::Planar, gk, &x0.integrate(&v, -h).unwrap(), &local, &v0);
            prop_assert!(((gp - gm) / (2.0 * h) - gd).norm() < 1e-8);
        }

        #[test]
        fn spatial_g_and_gdot_match_finite_differences(
            p in proptest::array::uniform3(-1.0f64..1.0), rv in proptest::array::uniform3(-1.5f64..1.5),
            v in proptest::array::uniform6(-2.0f64..2.0), l in proptest::array::uniform6(-0.5f64..0.5), rigid in any::<bool>())
        {
            let gk = if rigid { GraspKind::Rigid } else { GraspKind::Point };
            let x0 = ObjectPose::Spatial(Isometry3::new(Vector3::new(p[0], p[1], p[2]), Vector3::new(rv[0], rv[1], rv[2])));
            let local = Isometry3::new(Vector3::new(l[0], l[1], l[2]), Vector3::new(l[3], l[4], l[5]));
            let v0 = DVector::from_column_slice(&v);
            let (g, gd) = g_block(ObjectSpace::Spatial, gk, &x0, &local, &v0);
            let h = 1e-5;
            // Linear: position differences. Angular: ω of the grasp from the rotation difference.
            let pose = |hh: f64| grasp_world_pose(&x0.integrate(&v, hh).unwrap(), &local);
            let lin = |hh: f64| pose(hh).translation.vector;
            let vel_lin = (lin(h) - lin(-h)) / (2.0 * h);
            let acc_lin = (lin(h) - lin(0.0) * 2.0 + lin(-h)) / (h * h);
            let gv = &g * &v0;
            let gdv = &gd * &v0;
            for i in 0..3 {
                prop_assert!((gv[i] - vel_lin[i]).abs() < 1e-8);
                prop_assert!((gdv[i] - acc_lin[i]).abs() < 1e-4);
            }
            if rigid {
                let w_fd = (pose(h).rotation * pose(-h).rotation.inverse()).scaled_axis() / (2.0 * h);
                for i in 0..3 {
                    prop_assert!((gv[3 + i] - w_fd[i]).abs() < 1e-8);
                    prop_assert!(gdv[3 + i].abs() < 1e-15);
                }
            }
            let (gp, _) = g_block(ObjectSpace::Spatial, gk, &x0.integrate(&v, h).unwrap(), &local, &v0);
            let (gm, _) = g_block(ObjectSpace::Spatial, gk, &x0.integrate(&v, -h).unwrap(), &local, &v0);
            prop_assert!(((gp - gm) / (2.0 * h) - gd).norm() < 1e-8);
        }
    }

    #[test]
    fn grasp_error_is_zero_on_the_grasp_and_measures_offsets() {
        let x0 = ObjectPose::Spatial(Isometry3::new(
            Vector3::new(0.1, 0.2, 0.3),
            Vector3::new(0.3, -0.2, 0.5),
        ));
        let local = Isometry3::new(Vector3::new(0.2, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0));
        let gp = grasp_world_pose(&x0, &local);
        let mut e = [0.0; 6];
        grasp_error(ObjectSpace::Spatial, GraspKind::Rigid, &gp, &gp, &mut e);
        assert!(e.iter().all(|v| v.abs() < 1e-15));
        let tip = Isometry3::from_parts(
            Translation3::from(gp.translation.vector + Vector3::new(0.0, 0.0, 0.01)),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.02) * gp.rotation,
        );
        grasp_error(ObjectSpace::Spatial, GraspKind::Rigid, &tip, &gp, &mut e);
        assert!((e[2] - 0.01).abs() < 1e-12 && (e[3] - 0.02).abs() < 1e-12);
    }
}
