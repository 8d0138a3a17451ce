//! The carried object: description (from TOML) and its own dynamics M0, C0 v0, g0 (eq. 12); its
//! pose types are in `pose`.
//!
//! Coordinates (see docs/system.md):
//! * planar object: x0 = [x, y, θ] in the world x–y plane (θ about world z), v0 = [ẋ, ẏ, θ̇], d = 3;
//! * spatial object: pose `world_T_object` as an [`Isometry3`], v0 = [ṗ; ω], the linear velocity of the
//!   object frame origin then the angular velocity, both in world axes, d = 6.
//!
//! Wrenches are [force; torque] in world axes, torque about the object frame origin.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::error::SystemError;
use crate::grasp::{attachment_jacobian, GraspKind};
use crate::pose::{ObjectPose, ObjectSpace};
use coop_linalg::dense as linalg;

/// Which object dynamics to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectModel {
    /// Rigid-body dynamics from mass, centre of mass and inertia (the default).
    Physical,
    /// The paper's printed Section 6 matrices, verbatim: `M0 = C0 = [[1,0,0],[0,1,1],[0,0,1]]`,
    /// g0 = [0, −9.8, 0], independent of mass, inertia and gravity (planar only; for reproducing Section 6).
    Paper,
}

/// A named grasp frame on the object.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspFrame {
    /// Name used to attach an arm.
    pub name: String,
    /// Pose of the grasp frame in the object frame (`object_T_grasp`). Planar objects: translation in
    /// x–y, rotation about z.
    pub pose: Isometry3<f64>,
    /// Contact normal (object frame, into the object) of a contact grasp on this frame, as the
    /// file's `normal` gives it; `None`: the default of [`crate::ContactGrasp::default_normal`].
    pub normal: Option<Vector3<f64>>,
}

/// A rigid object to be carried, with its grasp frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Name (from the file).
    pub name: String,
    /// Planar or spatial.
    pub kind: ObjectSpace,
    /// Physical or the paper's printed matrices.
    pub model: ObjectModel,
    /// Mass m0 (kg).
    pub mass: f64,
    /// Centre of mass in the object frame (planar: z = 0).
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, object-frame axes (planar: only `[(2, 2)]` = I_zz is used).
    pub inertia: Matrix3<f64>,
    /// Extent (box edge lengths, m), for drawing only.
    pub size: Vector3<f64>,
    /// Grasp frames, in file order by name.
    pub grasps: Vec<GraspFrame>,
}

/// The object's own dynamics terms at one state (eq. 12): `M0 v̇0 + C0 v0 + g0 = F0 − F_d`.
#[derive(Debug, Clone)]
pub struct ObjectTerms {
    /// M0 (d×d); symmetric positive definite for the physical model.
    pub m0: DMatrix<f64>,
    /// C0 (d×d), chosen so that Ṁ0 − 2C0 is skew-symmetric (physical model).
    pub c0: DMatrix<f64>,
    /// C0 v0 (d): the velocity-product wrench (ω × I ω and the COM-offset terms).
    pub c0_v0: DVector<f64>,
    /// g0 (d): gravity wrench moved to the left-hand side (−m g, and −c × m g about the origin).
    pub g0: DVector<f64>,
    // scratch: the COM attachment map X (COM twist = X v0), its derivative, and products
    x: DMatrix<f64>,
    xdot: DMatrix<f64>,
    mc: DMatrix<f64>,
    tmp: DMatrix<f64>,
    wg: DVector<f64>,
}

impl ObjectTerms {
    /// Allocates the terms for an object of dimension `d`.
    pub fn new(d: usize) -> ObjectTerms {
        ObjectTerms {
            m0: DMatrix::zeros(d, d),
            c0: DMatrix::zeros(d, d),
            c0_v0: DVector::zeros(d),
            g0: DVector::zeros(d),
            x: DMatrix::zeros(d, d),
            xdot: DMatrix::zeros(d, d),
            mc: DMatrix::zeros(d, d),
            tmp: DMatrix::zeros(d, d),
            wg: DVector::zeros(d),
        }
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

const PAPER_M0: [f64; 9] = [1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0];

impl Object {
    /// Object-space dimension d.
    pub fn dimension(&self) -> usize {
        self.kind.dim()
    }

    /// The grasp frame called `name`.
    pub fn grasp(&self, name: &str) -> Option<&GraspFrame> {
        self.grasps.iter().find(|g| g.name == name)
    }

    /// Comma-separated grasp names (for error messages).
    pub fn grasp_names(&self) -> String {
        self.grasps
            .iter()
            .map(|g| g.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Reads an object description from a TOML file (format: docs/system.md).
    #[cfg(feature = "toml")]
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<Object, SystemError> {
        let path = path.as_ref();
        let text = coop_dynamics::read_text(path).map_err(|source| SystemError::ObjectFileIo {
            path: path.to_path_buf(),
            source,
        })?;
        Object::from_toml_str_at(&text, path)
    }

    /// Reads an object description from TOML text.
    #[cfg(feature = "toml")]
    pub fn from_toml_str(text: &str) -> Result<Object, SystemError> {
        Object::from_toml_str_at(text, Path::new("<string>"))
    }

    /// Reads an object description from any serde data in the object file format (docs/system.md);
    /// `path` names the source in errors. [`Object::from_toml_file`] is this over TOML.
    pub fn from_deserializer<'de, D: serde::Deserializer<'de>>(
        data: D,
        path: &Path,
    ) -> Result<Object, SystemError> {
        let file = ObjectFile::deserialize(data).map_err(|e| SystemError::ObjectFileParse {
            path: PathBuf::from(path),
            message: e.to_string(),
        })?;
        file.into_object()
    }

    #[cfg(feature = "toml")]
    fn from_toml_str_at(text: &str, path: &Path) -> Result<Object, SystemError> {
        let file: ObjectFile = toml::from_str(text).map_err(|e| SystemError::ObjectFileParse {
            path: PathBuf::from(path),
            message: e.to_string(),
        })?;
        file.into_object()
    }

    /// Fills `out` with M0, C0, C0 v0 and g0 at pose `x0`, velocity `v0` (length d) and world gravity
    /// `gravity` (planar: only its x, y components act). Eq. 12; allocation-free.
    ///
    /// Physical model: with X the map from v0 to the twist of the centre of mass (a rigid attachment at
    /// the COM), M_c = diag(m I, I_c,world) and `C_c = diag(0, ½([ω]× I − I [ω]× − [I ω]×))` (spatial; 0
    /// planar): M0 = Xᵀ M_c X, C0 = Xᵀ (M_c Ẋ + C_c X), g0 = Xᵀ [−m g; 0].
    pub fn dynamics(
        &self,
        x0: &ObjectPose,
        v0: &DVector<f64>,
        gravity: &Vector3<f64>,
        out: &mut ObjectTerms,
    ) {
        let d = self.dimension();
        debug_assert_eq!(v0.len(), d);
        if self.model == ObjectModel::Paper {
            // Column-major stores and C0 v0 on plain slices (3×3, constant).
            let (m0, c0) = (out.m0.as_mut_slice(), out.c0.as_mut_slice());
            for r in 0..3 {
                let mut cv = 0.0;
                for c in 0..3 {
                    let x = PAPER_M0[3 * r + c];
                    m0[r + 3 * c] = x;
                    c0[r + 3 * c] = x;
                    cv += x * v0[c];
                }
                out.c0_v0[r] = cv;
            }
            out.g0[0] = 0.0;
            out.g0[1] = -9.8;
            out.g0[2] = 0.0;
            return;
        }
        // C_c: zero for planar objects, ½([ω]× I − I [ω]× − [I ω]×) in the angular block for spatial.
        let (iw, cc) = match self.kind {
            ObjectSpace::Planar => (Matrix3::zeros(), Matrix3::zeros()),
            ObjectSpace::Spatial => {
                let rot = x0.to_isometry().rotation.to_rotation_matrix();
                let iw = rot.matrix() * self.inertia * rot.matrix().transpose();
                let w = Vector3::new(v0[3], v0[4], v0[5]);
                (iw, 0.5 * (skew(&w) * iw - iw * skew(&w) - skew(&(iw * w))))
            }
        };
        let angular = match self.kind {
            ObjectSpace::Planar => 0,
            ObjectSpace::Spatial => 3,
        };
        if self.com == Vector3::zeros() {
            // X = I: M0 = M_c, C0 = C_c, g0 = [−m g; 0]; C0 v0 from C_c's angular block only.
            self.com_frame_terms(&iw, gravity, &mut out.m0, &mut out.g0);
            out.c0.as_mut_slice().fill(0.0);
            out.c0_v0.as_mut_slice().fill(0.0);
            for i in 0..angular {
                let mut cv = 0.0;
                for j in 0..angular {
                    out.c0[(3 + i, 3 + j)] = cc[(i, j)];
                    cv += cc[(i, j)] * v0[3 + j];
                }
                out.c0_v0[3 + i] = cv;
            }
            return;
        }
        self.com_frame_terms(&iw, gravity, &mut out.mc, &mut out.wg);
        let com_frame =
            Isometry3::from_parts(Translation3::from(self.com), UnitQuaternion::identity());
        attachment_jacobian(
            self.kind,
            GraspKind::Rigid,
            x0,
            &com_frame,
            v0,
            &mut out.x,
            &mut out.xdot,
            0,
        );
        // tmp = M_c Ẋ + C_c X; C_c only has its angular block, and X's angular rows are [0, I].
        linalg::mm(&mut out.tmp, 1.0, &out.mc, &out.xdot, 0.0);
        for i in 0..angular {
            for j in 0..angular {
                out.tmp[(3 + i, 3 + j)] += cc[(i, j)];
            }
        }
        linalg::mtm(&mut out.c0, 1.0, &out.x, &out.tmp, 0.0);
        linalg::mm(&mut out.tmp, 1.0, &out.mc, &out.x, 0.0);
        linalg::mtm(&mut out.m0, 1.0, &out.x, &out.tmp, 0.0);
        out.c0.mul_to(v0, &mut out.c0_v0);
        out.x.tr_mul_to(&out.wg, &mut out.g0);
    }

    /// M_c = diag(m 1, I_c,world) (planar: diag(m, m, I_zz)) into `mc` and the gravity wrench at the
    /// COM [−m g; 0] (planar: its x, y force) into `wg`, written on the column-major slices.
    fn com_frame_terms(
        &self,
        iw: &Matrix3<f64>,
        gravity: &Vector3<f64>,
        mc: &mut DMatrix<f64>,
        wg: &mut DVector<f64>,
    ) {
        let m = self.mass;
        let d = mc.nrows();
        let (mc, wg) = (mc.as_mut_slice(), wg.as_mut_slice());
        mc.fill(0.0);
        wg.fill(0.0);
        match self.kind {
            ObjectSpace::Planar => {
                mc[0] = m;
                mc[1 + d] = m;
                mc[2 + 2 * d] = self.inertia[(2, 2)];
                wg[0] = -m * gravity.x;
                wg[1] = -m * gravity.y;
            }
            ObjectSpace::Spatial => {
                for i in 0..3 {
                    mc[i + d * i] = m;
                    wg[i] = -m * gravity[i];
                    for j in 0..3 {
                        mc[3 + i + d * (3 + j)] = iw[(i, j)];
                    }
                }
            }
        }
    }

    /// Validates mass, inertia and grasps (used by the file loader and by hand-built objects).
    pub fn validate(&self) -> Result<(), SystemError> {
        let bad = |what: String| SystemError::InvalidObject {
            object: self.name.clone(),
            what,
        };
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(bad(format!(
                "mass must be a positive number, got {}",
                self.mass
            )));
        }
        if self.com.iter().any(|v| !v.is_finite()) {
            return Err(bad("com must be finite".into()));
        }
        match self.kind {
            ObjectSpace::Planar => {
                let izz = self.inertia[(2, 2)];
                if !(izz.is_finite() && izz > 0.0) {
                    return Err(bad(format!(
                        "inertia.izz must be a positive number, got {izz}"
                    )));
                }
                if self.com.z != 0.0 {
                    return Err(bad("a planar object's com has no z component".into()));
                }
            }
            ObjectSpace::Spatial => {
                let i = self.inertia;
                if i.iter().any(|v| !v.is_finite()) || (i - i.transpose()).norm() > 1e-12 * i.norm()
                {
                    return Err(bad("inertia must be a finite symmetric tensor".into()));
                }
                let mut a = DMatrix::from_fn(3, 3, |r, c| i[(r, c)]);
                if !linalg::cholesky_in_place(&mut a) {
                    return Err(bad("inertia tensor is not positive definite".into()));
                }
                let ev = i.symmetric_eigenvalues();
                let tol = 1e-9 * ev.max();
                for k in 0..3 {
                    if ev[k] > ev[(k + 1) % 3] + ev[(k + 2) % 3] + tol {
                        return Err(bad(format!(
                            "inertia violates the triangle inequality (principal moments {:?})",
                            ev.as_slice()
                        )));
                    }
                }
            }
        }
        if self.model == ObjectModel::Paper && self.kind != ObjectSpace::Planar {
            return Err(bad(
                "model = \"paper\" exists only for planar objects".into()
            ));
        }
        if self.grasps.is_empty() {
            return Err(bad("no grasp frames".into()));
        }
        for (k, g) in self.grasps.iter().enumerate() {
            if self.grasps[..k].iter().any(|h| h.name == g.name) {
                return Err(bad(format!("grasp `{}` defined twice", g.name)));
            }
            let t = g.pose.translation.vector;
            if t.iter().any(|v| !v.is_finite())
                || g.pose.rotation.coords.iter().any(|v| !v.is_finite())
            {
                return Err(bad(format!("grasp `{}` pose is not finite", g.name)));
            }
            if self.kind == ObjectSpace::Planar {
                let axis_ok = g
                    .pose
                    .rotation
                    .axis()
                    .map(|a| a.x.abs() < 1e-12 && a.y.abs() < 1e-12)
                    .unwrap_or(true);
                if t.z != 0.0 || !axis_ok {
                    return Err(bad(format!(
                        "grasp `{}` of a planar object must lie in the x–y plane",
                        g.name
                    )));
                }
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// File format

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectFile {
    name: String,
    kind: KindKey,
    #[serde(default)]
    model: ModelKey,
    mass: f64,
    inertia: InertiaKey,
    #[serde(default)]
    com: Option<Vec<f64>>,
    #[serde(default)]
    size: Option<Vec<f64>>,
    grasps: BTreeMap<String, GraspKey>,
}

#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum KindKey {
    Planar,
    Spatial,
}

#[derive(Debug, Deserialize, Clone, Copy, Default)]
#[serde(rename_all = "lowercase")]
enum ModelKey {
    #[default]
    Physical,
    Paper,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct InertiaKey {
    #[serde(default)]
    ixx: f64,
    #[serde(default)]
    iyy: f64,
    izz: f64,
    #[serde(default)]
    ixy: f64,
    #[serde(default)]
    ixz: f64,
    #[serde(default)]
    iyz: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GraspKey {
    position: Vec<f64>,
    #[serde(default)]
    angle: Option<f64>,
    #[serde(default)]
    rpy: Option<Vec<f64>>,
    #[serde(default)]
    normal: Option<Vec<f64>>,
}

impl ObjectFile {
    fn into_object(self) -> Result<Object, SystemError> {
        let name = self.name;
        let bad = |what: String| SystemError::InvalidObject {
            object: name.clone(),
            what,
        };
        let kind = match self.kind {
            KindKey::Planar => ObjectSpace::Planar,
            KindKey::Spatial => ObjectSpace::Spatial,
        };
        let model = match self.model {
            ModelKey::Physical => ObjectModel::Physical,
            ModelKey::Paper => ObjectModel::Paper,
        };
        let n = match kind {
            ObjectSpace::Planar => 2,
            ObjectSpace::Spatial => 3,
        };
        let vec3 = |key: &str, v: &[f64]| -> Result<Vector3<f64>, SystemError> {
            if v.len() != n {
                return Err(bad(format!(
                    "{key} needs {n} numbers for a {} object, got {}",
                    kind.name(),
                    v.len()
                )));
            }
            Ok(Vector3::new(v[0], v[1], if n == 3 { v[2] } else { 0.0 }))
        };
        let com = match &self.com {
            Some(c) => vec3("com", c)?,
            None => Vector3::zeros(),
        };
        let size = match &self.size {
            Some(s) if s.len() == 3 => Vector3::new(s[0], s[1], s[2]),
            Some(s) => return Err(bad(format!("size needs 3 numbers, got {}", s.len()))),
            None => Vector3::zeros(),
        };
        let i = &self.inertia;
        let inertia = match kind {
            ObjectSpace::Planar => {
                if i.ixx != 0.0 || i.iyy != 0.0 || i.ixy != 0.0 || i.ixz != 0.0 || i.iyz != 0.0 {
                    return Err(bad("a planar object takes only inertia.izz".into()));
                }
                Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, i.izz)
            }
            ObjectSpace::Spatial => Matrix3::new(
                i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
            ),
        };
        let mut grasps = Vec::with_capacity(self.grasps.len());
        for (gname, g) in &self.grasps {
            let t = vec3(&format!("grasps.{gname}.position"), &g.position)?;
            let rotation = match kind {
                ObjectSpace::Planar => {
                    if g.rpy.is_some() {
                        return Err(bad(format!(
                            "grasps.{gname}: a planar grasp takes `angle`, not `rpy`"
                        )));
                    }
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), g.angle.unwrap_or(0.0))
                }
                ObjectSpace::Spatial => {
                    if g.angle.is_some() {
                        return Err(bad(format!(
                            "grasps.{gname}: a spatial grasp takes `rpy`, not `angle`"
                        )));
                    }
                    match &g.rpy {
                        Some(r) if r.len() == 3 => {
                            UnitQuaternion::from_euler_angles(r[0], r[1], r[2])
                        }
                        Some(r) => {
                            return Err(bad(format!(
                                "grasps.{gname}.rpy needs 3 numbers, got {}",
                                r.len()
                            )))
                        }
                        None => UnitQuaternion::identity(),
                    }
                }
            };
            let normal = match &g.normal {
                Some(v) => {
                    let n = vec3(&format!("grasps.{gname}.normal"), v)?;
                    if !(n.iter().all(|c| c.is_finite()) && n.norm() > 1e-9) {
                        return Err(bad(format!(
                            "grasps.{gname}.normal must be finite and non-zero, got {v:?}"
                        )));
                    }
                    Some(n.normalize())
                }
                None => None,
            };
            grasps.push(GraspFrame {
                name: gname.clone(),
                pose: Isometry3::from_parts(Translation3::from(t), rotation),
                normal,
            });
        }
        let object = Object {
            name: name.clone(),
            kind,
            model,
            mass: self.mass,
            com,
            inertia,
            size,
            grasps,
        };
        object.validate()?;
        Ok(object)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn objects_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../objects")
    }

    #[test]
    fn shipped_objects_load() {
        let bar = Object::from_toml_file(objects_dir().join("paper_bar.toml")).unwrap();
        assert_eq!(bar.kind, ObjectSpace::Planar);
        assert_eq!(bar.model, ObjectModel::Physical);
        assert_eq!(bar.mass, 0.2);
        assert_eq!(bar.inertia[(2, 2)], 0.2);
        assert_eq!(
            bar.grasp("left").unwrap().pose.translation.vector,
            Vector3::new(-0.05, 0.0, 0.0)
        );
        assert_eq!(
            bar.grasp("right").unwrap().pose.translation.vector,
            Vector3::new(0.05, 0.0, 0.0)
        );
        let paper =
            Object::from_toml_file(objects_dir().join("paper_bar_paper_model.toml")).unwrap();
        assert_eq!(paper.model, ObjectModel::Paper);
        let bx = Object::from_toml_file(objects_dir().join("box.toml")).unwrap();
        assert_eq!(bx.kind, ObjectSpace::Spatial);
        // left grasp z axis points into the box (+x of the object)
        let z = bx.grasp("left").unwrap().pose.rotation * Vector3::z();
        assert!((z - Vector3::x()).norm() < 1e-12);
    }

    #[test]
    fn planar_physical_and_paper_dynamics() {
        let bar = Object::from_toml_file(objects_dir().join("paper_bar.toml")).unwrap();
        let mut t = ObjectTerms::new(3);
        let v0 = DVector::from_vec(vec![0.3, -0.2, 1.5]);
        let g = Vector3::new(0.0, -9.8, 0.0);
        bar.dynamics(&ObjectPose::planar(0.1, 0.2, 0.7), &v0, &g, &mut t);
        assert!(
            (t.m0.clone() - DMatrix::from_diagonal(&DVector::from_vec(vec![0.2, 0.2, 0.2]))).norm()
                < 1e-15
        );
        assert!(t.c0.norm() < 1e-15 && t.c0_v0.norm() < 1e-15);
        assert!((t.g0.clone() - DVector::from_vec(vec![0.0, 0.2 * 9.8, 0.0])).norm() < 1e-15);
        let paper =
            Object::from_toml_file(objects_dir().join("paper_bar_paper_model.toml")).unwrap();
        paper.dynamics(&ObjectPose::planar(0.1, 0.2, 0.7), &v0, &g, &mut t);
        let printed = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0]);
        assert_eq!(t.m0, printed);
        assert_eq!(t.c0, printed);
        assert_eq!(t.c0_v0, &printed * &v0);
        assert_eq!(t.g0, DVector::from_vec(vec![0.0, -9.8, 0.0]));
    }

    fn spatial_object(com: Vector3<f64>) -> Object {
        Object {
            name: "t".into(),
            kind: ObjectSpace::Spatial,
            model: ObjectModel::Physical,
            mass: 1.7,
            com,
            inertia: Matrix3::new(0.05, 0.004, -0.003, 0.004, 0.07, 0.002, -0.003, 0.002, 0.06),
            size: Vector3::zeros(),
            grasps: vec![GraspFrame {
                name: "a".into(),
                pose: Isometry3::identity(),
                normal: None,
            }],
        }
    }

    proptest! {
        /// M0 v̇0 + C0 v0 + g0 equals the Newton–Euler wrench about the object origin, written directly.
        #[test]
        fn spatial_dynamics_is_newton_euler(
            c in proptest::array::uniform3(-0.2f64..0.2), rv in proptest::array::uniform3(-2.0f64..2.0),
            v in proptest::array::uniform6(-2.0f64..2.0), a in proptest::array::uniform6(-3.0f64..3.0),
            zero_com in any::<bool>())
        {
            // Both paths: the COM at the origin (X = I) and offset (X from the rigid attachment).
            let com = if zero_com { Vector3::zeros() } else { Vector3::new(c[0], c[1], c[2]) };
            let obj = spatial_object(com);
            obj.validate().unwrap();
            let pose = Isometry3::new(Vector3::new(0.1, 0.2, 0.3), Vector3::new(rv[0], rv[1], rv[2]));
            let x0 = ObjectPose::Spatial(pose);
            let v0 = DVector::from_column_slice(&v);
            let vd0 = DVector::from_column_slice(&a);
            let grav = Vector3::new(0.1, -0.3, -9.81);
            let mut t = ObjectTerms::new(6);
            obj.dynamics(&x0, &v0, &grav, &mut t);
            let lhs = &t.m0 * &vd0 + &t.c0_v0 + &t.g0;
            let w = Vector3::new(v[3], v[4], v[5]);
            let wd = Vector3::new(a[3], a[4], a[5]);
            let vd = Vector3::new(a[0], a[1], a[2]);
            let cw = pose.rotation * com;
            let rot = pose.rotation.to_rotation_matrix();
            let iw = rot.matrix() * obj.inertia * rot.matrix().transpose();
            let acc_c = vd + wd.cross(&cw) + w.cross(&w.cross(&cw));
            let f = obj.mass * acc_c - obj.mass * grav;
            let tau = iw * wd + w.cross(&(iw * w)) + cw.cross(&f);
            for i in 0..3 {
                prop_assert!((lhs[i] - f[i]).abs() < 1e-12);
                prop_assert!((lhs[3 + i] - tau[i]).abs() < 1e-12);
            }
            // M0 symmetric positive definite, C0 v0 = (C0) v0.
            prop_assert!((&t.m0 - t.m0.transpose()).norm() < 1e-14);
            prop_assert!(t.m0.clone().symmetric_eigenvalues().min() > 0.0);
            prop_assert!((&t.c0 * &v0 - &t.c0_v0).norm() < 1e-14);
            // Ṁ0 − 2C0 skew-symmetric, Ṁ0 by central differences along the motion.
            let h = 1e-6;
            let mut tp = ObjectTerms::new(6);
            let mut tm = ObjectTerms::new(6);
            obj.dynamics(&x0.integrate(&v, h).unwrap(), &v0, &grav, &mut tp);
            obj.dynamics(&x0.integrate(&v, -h).unwrap(), &v0, &grav, &mut tm);
            let mdot = (&tp.m0 - &tm.m0) / (2.0 * h);
            let k = &mdot - &t.c0 * 2.0;
            prop_assert!((&k + k.transpose()).norm() < 1e-7, "Ṁ0 − 2C0 not skew: {}", (&k + k.transpose()).norm());
        }
    }

    #[test]
    fn file_errors_name_the_problem() {
        let base = "name = \"b\"\nkind = \"planar\"\nmass = 1.0\n[inertia]\nizz = 0.1\n[grasps.a]\nposition = [0.0, 0.0]\n";
        assert!(Object::from_toml_str(base).is_ok());
        let unknown = base.replace("mass = 1.0", "mass = 1.0\nmas = 2.0");
        let e = Object::from_toml_str(&unknown).unwrap_err().to_string();
        assert!(e.contains("mas") && e.contains("line 4"), "{e}");
        let neg = base.replace("mass = 1.0", "mass = -1.0");
        let e = Object::from_toml_str(&neg).unwrap_err().to_string();
        assert!(e.contains("mass"), "{e}");
        let wrong_len = base.replace("position = [0.0, 0.0]", "position = [0.0, 0.0, 0.0]");
        let e = Object::from_toml_str(&wrong_len).unwrap_err().to_string();
        assert!(e.contains("grasps.a.position"), "{e}");
        let paper_spatial = "name = \"b\"\nkind = \"spatial\"\nmodel = \"paper\"\nmass = 1.0\n[inertia]\nixx = 0.1\niyy = 0.1\nizz = 0.1\n[grasps.a]\nposition = [0.0, 0.0, 0.0]\n";
        let e = Object::from_toml_str(paper_spatial)
            .unwrap_err()
            .to_string();
        assert!(e.contains("paper"), "{e}");
        let bad_inertia = paper_spatial
            .replace("model = \"paper\"\n", "")
            .replace("izz = 0.1", "izz = 0.5");
        let e = Object::from_toml_str(&bad_inertia).unwrap_err().to_string();
        assert!(e.contains("triangle"), "{e}");
        let e = Object::from_toml_file("/nonexistent/x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/x.toml"), "{e}");
    }

    #[test]
    fn spatial_integrate_moves_with_world_angular_velocity() {
        let x0 = ObjectPose::Spatial(Isometry3::new(
            Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(0.0, 0.0, 0.5),
        ));
        let x1 = x0.integrate(&[1.0, 0.0, 0.0, 0.0, 0.0, 2.0], 0.25).unwrap();
        let iso = x1.to_isometry();
        assert!((iso.translation.vector - Vector3::new(1.25, 2.0, 3.0)).norm() < 1e-15);
        assert!((iso.rotation.angle() - 1.0).abs() < 1e-12);
        assert!(x0.integrate(&[1.0, 0.0, 0.0], 0.1).is_err());
        assert!(x0.integrate(&[0.0; 6], f64::NAN).is_err());
    }
}
