//! Building a [`Chain`] from a URDF document (with `links.rs`, the modules that use urdf-rs).
//!
//! Rules (see the crate docs): the chain is the path from `base` down to `tip`. Fixed joints on the
//! path are merged into the body above them. Every link that hangs off a chain link (fingers,
//! sensors, flanges, whatever is below the tip) is lumped rigidly into that chain link's body with
//! all its joints at zero, whatever their type (mimic and floating joints included). Links fixed to
//! the base (before the first moving joint) and branches that do not descend from the base play no
//! part and are not validated. Every number that enters the model is validated.

use std::collections::{HashMap, HashSet};

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, Vector3};

use crate::chain::{Body, Chain, InertiaFactors, JointKind, JointLimits};
use crate::spatial::SpatialInertia;
use crate::UrdfError;

/// A rigid transform as rotation + translation (exact 3×3 algebra, no quaternion round trip).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    pub(crate) r: Matrix3<f64>,
    pub(crate) t: Vector3<f64>,
}

impl Frame {
    pub(crate) fn identity() -> Self {
        Frame {
            r: Matrix3::identity(),
            t: Vector3::zeros(),
        }
    }
    fn rotation(r: Matrix3<f64>) -> Self {
        Frame {
            r,
            t: Vector3::zeros(),
        }
    }
    pub(crate) fn then(&self, other: &Frame) -> Frame {
        Frame {
            r: self.r * other.r,
            t: self.r * other.t + self.t,
        }
    }
}

/// Rotation matrix of URDF roll-pitch-yaw angles: `Rz(yaw) Ry(pitch) Rx(roll)`.
fn rpy_matrix(rpy: &[f64; 3]) -> Matrix3<f64> {
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner()
}

/// `s` after its leading white space, comments (`<!-- -->`) and processing instructions (`<? ?>`,
/// the XML declaration among them); `None` for one that is not closed.
fn skip_comments_and_pis(mut s: &str) -> Option<&str> {
    loop {
        s = s.trim_start();
        if let Some(rest) = s.strip_prefix("<!--") {
            s = &rest[rest.find("-->")? + 3..];
        } else if let Some(rest) = s.strip_prefix("<?") {
            s = &rest[rest.find("?>")? + 2..];
        } else {
            return Some(s);
        }
    }
}

/// Name of the document's root element, skipping the XML declaration, comments, processing
/// instructions and a DOCTYPE. `None` if the text has no element at all.
fn root_element_name(xml: &str) -> Option<&str> {
    let mut s = xml.trim_start_matches('\u{feff}');
    loop {
        s = skip_comments_and_pis(s)?;
        if let Some(rest) = s.strip_prefix("<!") {
            s = &rest[rest.find('>')? + 1..];
        } else if let Some(rest) = s.strip_prefix('<') {
            let end = rest
                .find(|c: char| c.is_whitespace() || c == '/' || c == '>')
                .unwrap_or(rest.len());
            return Some(&rest[..end]);
        } else {
            return None;
        }
    }
}

/// The URDF spelling of a joint type (`revolute`, `continuous`, `prismatic`, `fixed`, `floating`,
/// `planar`, `spherical`).
pub fn joint_type_name(t: &urdf_rs::JointType) -> &'static str {
    match t {
        urdf_rs::JointType::Revolute => "revolute",
        urdf_rs::JointType::Continuous => "continuous",
        urdf_rs::JointType::Prismatic => "prismatic",
        urdf_rs::JointType::Fixed => "fixed",
        urdf_rs::JointType::Floating => "floating",
        urdf_rs::JointType::Planar => "planar",
        urdf_rs::JointType::Spherical => "spherical",
    }
}

fn check_joint_numbers(joint: &str, field: &'static str, values: &[f64]) -> Result<(), UrdfError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(UrdfError::JointNotFinite {
            joint: joint.to_string(),
            field,
            value,
        }),
        None => Ok(()),
    }
}

fn check_link_numbers(link: &str, field: &'static str, values: &[f64]) -> Result<(), UrdfError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(UrdfError::LinkNotFinite {
            link: link.to_string(),
            field,
            value,
        }),
        None => Ok(()),
    }
}

/// The joint's `<origin>` as a frame (parent link frame → joint frame), validated.
pub(crate) fn joint_origin(j: &urdf_rs::Joint) -> Result<Frame, UrdfError> {
    check_joint_numbers(&j.name, "origin xyz", &j.origin.xyz.0)?;
    check_joint_numbers(&j.name, "origin rpy", &j.origin.rpy.0)?;
    Ok(Frame {
        r: rpy_matrix(&j.origin.rpy.0),
        t: Vector3::from(j.origin.xyz.0),
    })
}

/// The rotation `Q` with `Q e_z = a` for a unit axis `a` (`None` for `a = +z`). Axis-aligned
/// axes get exact signed permutation matrices.
fn axis_frame(a: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    let cols =
        |c0: Vector3<f64>, c1: Vector3<f64>, c2: Vector3<f64>| Matrix3::from_columns(&[c0, c1, c2]);
    if *a == z {
        None
    } else if *a == -z {
        Some(cols(x, -y, -z))
    } else if *a == x {
        Some(cols(y, z, x))
    } else if *a == -x {
        Some(cols(y, -z, -x))
    } else if *a == y {
        Some(cols(z, x, y))
    } else if *a == -y {
        Some(cols(z, -x, -y))
    } else {
        // Any right-handed orthonormal basis with a as its third vector.
        let helper = if a.x.abs() < 0.9 { x } else { y };
        let c0 = helper.cross(a).normalize();
        let c1 = a.cross(&c0);
        Some(cols(c0, c1, *a))
    }
}

/// Validates a link's `<inertial>` and returns it as a spatial inertia about the link frame's
/// origin, in link frame axes.
fn link_inertia(link: &urdf_rs::Link) -> Result<SpatialInertia, UrdfError> {
    let name = &link.name;
    let inl = &link.inertial;
    check_link_numbers(name, "inertial origin xyz", &inl.origin.xyz.0)?;
    check_link_numbers(name, "inertial origin rpy", &inl.origin.rpy.0)?;
    let m = inl.mass.value;
    check_link_numbers(name, "mass", &[m])?;
    if m < 0.0 {
        return Err(UrdfError::NegativeMass {
            link: name.clone(),
            mass: m,
        });
    }
    let i = &inl.inertia;
    check_link_numbers(name, "inertia", &[i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz])?;
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    if tensor != Matrix3::zeros() {
        let mut e: [f64; 3] = SymmetricEigen::new(tensor).eigenvalues.into();
        e.sort_by(f64::total_cmp);
        if e[0] <= 0.0 {
            return Err(UrdfError::InertiaNotPositiveDefinite {
                link: name.clone(),
                moments: e,
            });
        }
        // Slack for the eigenvalues' rounding (equality holds for a planar lamina).
        if e[0] + e[1] < e[2] - 1e-12 * (e[0] + e[1] + e[2]) {
            return Err(UrdfError::InertiaTriangleInequality {
                link: name.clone(),
                moments: e,
            });
        }
    }
    // COM frame in the link frame.
    let r = rpy_matrix(&inl.origin.rpy.0);
    let c = Vector3::from(inl.origin.xyz.0);
    let i_com = r * tensor * r.transpose();
    // Parallel axis: I_o = I_com + m (|c|² 1 − c cᵀ).
    let rotational = i_com + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
    Ok(SpatialInertia {
        mass: m,
        first_moment: c * m,
        rotational,
    })
}

/// Adds `inertia` (about the origin of frame F, F axes) to `acc` (about the origin of frame B),
/// where `f` is the pose of F in B.
fn add_inertia(acc: &mut SpatialInertia, f: &Frame, inertia: &SpatialInertia) {
    if inertia.mass == 0.0 && inertia.rotational == Matrix3::zeros() {
        return;
    }
    let m = inertia.mass;
    // Move to the COM, rotate, move to B's origin.
    let c_f = inertia.com();
    let i_com_f =
        inertia.rotational - (Matrix3::identity() * c_f.norm_squared() - c_f * c_f.transpose()) * m;
    let c_b = f.r * c_f + f.t;
    let i_com_b = f.r * i_com_f * f.r.transpose();
    let i_b = i_com_b + (Matrix3::identity() * c_b.norm_squared() - c_b * c_b.transpose()) * m;
    acc.mass += m;
    acc.first_moment += c_b * m;
    acc.rotational += i_b;
    // Keep the tensor exactly symmetric.
    acc.rotational = (acc.rotational + acc.rotational.transpose()) * 0.5;
}

fn joint_limits(j: &urdf_rs::Joint, kind_is_continuous: bool) -> Result<JointLimits, UrdfError> {
    let l = &j.limit;
    for (field, v) in [
        ("limit lower", l.lower),
        ("limit upper", l.upper),
        ("limit effort", l.effort),
        ("limit velocity", l.velocity),
    ] {
        if v.is_nan() {
            return Err(UrdfError::JointNotFinite {
                joint: j.name.clone(),
                field,
                value: v,
            });
        }
    }
    let finite = |v: f64| v.is_finite().then_some(v);
    let positive = |v: f64| (v.is_finite() && v > 0.0).then_some(v);
    let (lower, upper) = if kind_is_continuous || (l.lower == 0.0 && l.upper == 0.0) {
        (None, None)
    } else {
        (finite(l.lower), finite(l.upper))
    };
    Ok(JointLimits {
        lower,
        upper,
        effort: positive(l.effort),
        velocity: positive(l.velocity),
    })
}

/// A `<!DOCTYPE ...>` with an internal subset `[ ... ]` before the root element: its name and
/// whether the subset declares entities. Comments and processing instructions are skipped as in
/// [`root_element_name`].
fn internal_dtd(xml: &str) -> Option<(String, bool)> {
    let mut s = xml.trim_start_matches('\u{feff}');
    loop {
        s = skip_comments_and_pis(s)?;
        if let Some(rest) = s.strip_prefix("<!DOCTYPE") {
            let head_end = rest.find(['[', '>'])?;
            if !rest[head_end..].starts_with('[') {
                s = &rest[head_end + 1..];
                continue;
            }
            let name = rest[..head_end]
                .split_whitespace()
                .next()
                .unwrap_or("")
                .to_string();
            return Some((name, rest[head_end..].contains("<!ENTITY")));
        } else {
            return None;
        }
    }
}

/// Reads a URDF file (bounded, `crate::input::read_text`) and gives its text to `parse`; errors
/// of either name the file. The one file path of [`Chain::from_urdf_file`] and
/// `ChainLinks::from_urdf_file`.
pub(crate) fn with_urdf_file<T>(
    path: &std::path::Path,
    parse: impl FnOnce(&str) -> Result<T, UrdfError>,
) -> Result<T, UrdfError> {
    let xml = crate::input::read_text(path).map_err(|source| UrdfError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&xml).map_err(|e| UrdfError::InFile {
        path: path.to_path_buf(),
        source: Box::new(e),
    })
}

/// A URDF document checked (`check_document`) and parsed by urdf-rs.
pub(crate) fn parse_document(xml: &str) -> Result<urdf_rs::Robot, UrdfError> {
    check_document(xml)?;
    urdf_rs::read_from_string(xml).map_err(|e| UrdfError::Parse {
        message: e.to_string(),
    })
}

/// Builds the chain `base` → `tip` from a URDF document.
pub(crate) fn build_chain(xml: &str, base: &str, tip: &str) -> Result<Chain, UrdfError> {
    let robot = parse_document(xml)?;
    let tree = Tree::new(&robot)?;
    let path = tree.path(&robot, base, tip)?;
    let (links, joints) = (&robot.links, &robot.joints);

    let mut bodies: Vec<Body> = Vec::new();
    let (mut names, mut link_names, mut kinds, mut limits) = (vec![], vec![], vec![], vec![]);
    // Pose of the current link frame in the current body's internal frame (or the base frame).
    let mut acc = Frame::identity();
    let mut stack: Vec<(usize, Frame)> = Vec::new();
    for (k, &ji) in path.iter().enumerate() {
        let j = &joints[ji];
        let origin = joint_origin(j)?;
        if j.joint_type == urdf_rs::JointType::Fixed {
            acc = acc.then(&origin);
        } else {
            let (body, q) = moving_body(j, &acc, &origin)?;
            limits.push(joint_limits(
                j,
                j.joint_type == urdf_rs::JointType::Continuous,
            )?);
            names.push(j.name.clone());
            link_names.push(links[tree.joint_child[ji]].name.clone());
            kinds.push(body.kind);
            bodies.push(body);
            acc = match q {
                Some(q) => Frame::rotation(q.transpose()),
                None => Frame::identity(),
            };
        }
        // Lump the child link and everything hanging off it (except the rest of the path).
        let Some(body) = bodies.last_mut() else {
            continue;
        };
        let next = path.get(k + 1).copied();
        stack.clear();
        stack.push((tree.joint_child[ji], acc));
        while let Some((l, f)) = stack.pop() {
            let inertia = link_inertia(&links[l])?;
            add_inertia(&mut body.inertia, &f, &inertia);
            for &cj in &tree.children[l] {
                if Some(cj) == next {
                    continue;
                }
                let o = joint_origin(&joints[cj])?;
                stack.push((tree.joint_child[cj], f.then(&o)));
            }
        }
    }

    for b in &mut bodies {
        b.factors = InertiaFactors::new(&b.inertia);
    }
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    Ok(Chain {
        base: base.to_string(),
        tip: tip.to_string(),
        joint_names: names,
        link_names,
        kinds,
        limits,
        bodies,
        tip_rot: acc.r,
        tip_pos: acc.t,
        base_pose: nalgebra::Isometry3::identity(),
        base_rot: Matrix3::identity(),
        base_rot_is_identity: true,
        gravity,
        gravity_base: gravity,
    })
}

/// Refuses what urdf-rs would misread: a DTD internal subset (entity expansion) and a root element
/// other than `<robot>`. Every reader of a URDF calls it before urdf-rs (the chain builder here,
/// `coop inspect`).
pub fn check_document(xml: &str) -> Result<(), UrdfError> {
    if let Some((doctype, entity)) = internal_dtd(xml) {
        return Err(UrdfError::DtdNotSupported { doctype, entity });
    }
    match root_element_name(xml) {
        Some("robot") => Ok(()),
        other => Err(UrdfError::RootNotRobot {
            found: other.unwrap_or_default().to_string(),
        }),
    }
}

/// The kinematic tree of a URDF: unique names, one parent per link, no cycles.
pub(crate) struct Tree<'a> {
    pub(crate) link_index: HashMap<&'a str, usize>,
    /// The joint whose child each link is (None for a root).
    pub(crate) parent_joint: Vec<Option<usize>>,
    /// Parent and child link of each joint.
    pub(crate) joint_parent: Vec<usize>,
    pub(crate) joint_child: Vec<usize>,
    /// The joints below each link.
    pub(crate) children: Vec<Vec<usize>>,
}

impl<'a> Tree<'a> {
    pub(crate) fn new(robot: &'a urdf_rs::Robot) -> Result<Self, UrdfError> {
        let (links, joints) = (&robot.links, &robot.joints);
        let mut link_index: HashMap<&str, usize> = HashMap::with_capacity(links.len());
        for (i, l) in links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(UrdfError::DuplicateLink {
                    link: l.name.clone(),
                });
            }
        }
        let mut joint_names: HashSet<&str> = HashSet::with_capacity(joints.len());
        for j in joints {
            if !joint_names.insert(j.name.as_str()) {
                return Err(UrdfError::DuplicateJoint {
                    joint: j.name.clone(),
                });
            }
        }
        let mut tree = Tree {
            link_index,
            parent_joint: vec![None; links.len()],
            joint_parent: Vec::with_capacity(joints.len()),
            joint_child: Vec::with_capacity(joints.len()),
            children: vec![Vec::new(); links.len()],
        };
        for (ji, j) in joints.iter().enumerate() {
            tree.add_joint(robot, ji, j)?;
        }
        tree.check_acyclic(robot)?;
        Ok(tree)
    }

    fn add_joint(
        &mut self,
        robot: &urdf_rs::Robot,
        ji: usize,
        j: &urdf_rs::Joint,
    ) -> Result<(), UrdfError> {
        let find = |name: &str, role| {
            self.link_index
                .get(name)
                .copied()
                .ok_or_else(|| UrdfError::UnknownLink {
                    joint: j.name.clone(),
                    link: name.to_string(),
                    role,
                })
        };
        let p = find(&j.parent.link, "parent")?;
        let c = find(&j.child.link, "child")?;
        if p == c {
            return Err(UrdfError::Cycle {
                link: robot.links[c].name.clone(),
                joint: j.name.clone(),
            });
        }
        if let Some(first) = self.parent_joint[c] {
            return Err(UrdfError::TwoParents {
                link: robot.links[c].name.clone(),
                first: robot.joints[first].name.clone(),
                second: j.name.clone(),
            });
        }
        self.parent_joint[c] = Some(ji);
        self.joint_parent.push(p);
        self.joint_child.push(c);
        self.children[p].push(ji);
        Ok(())
    }

    /// With at most one parent per link, walking up from any link either reaches a root or comes
    /// back to a link of the same walk.
    fn check_acyclic(&self, robot: &urdf_rs::Robot) -> Result<(), UrdfError> {
        let n = self.parent_joint.len();
        let mut state = vec![0u8; n]; // 0 unseen, 1 on the current walk, 2 done
        let mut walk: Vec<usize> = Vec::new();
        for start in 0..n {
            walk.clear();
            let mut cur = start;
            loop {
                match state[cur] {
                    2 => break,
                    1 => {
                        let joint = self.parent_joint[cur]
                            .map(|j| robot.joints[j].name.clone())
                            .unwrap_or_default();
                        return Err(UrdfError::Cycle {
                            link: robot.links[cur].name.clone(),
                            joint,
                        });
                    }
                    _ => {}
                }
                state[cur] = 1;
                walk.push(cur);
                match self.parent_joint[cur] {
                    Some(j) => cur = self.joint_parent[j],
                    None => break,
                }
            }
            for &l in &walk {
                state[l] = 2;
            }
        }
        Ok(())
    }

    /// The joints from `base` down to `tip`, in that order.
    pub(crate) fn path(
        &self,
        robot: &urdf_rs::Robot,
        base: &str,
        tip: &str,
    ) -> Result<Vec<usize>, UrdfError> {
        let no_such = |link: &str, role| UrdfError::NoSuchLink {
            link: link.to_string(),
            role,
            available: robot.links.iter().map(|l| l.name.clone()).collect(),
        };
        let base_i = *self
            .link_index
            .get(base)
            .ok_or_else(|| no_such(base, "base"))?;
        let tip_i = *self
            .link_index
            .get(tip)
            .ok_or_else(|| no_such(tip, "tip"))?;
        let mut path = Vec::new();
        let mut cur = tip_i;
        while cur != base_i {
            let Some(j) = self.parent_joint[cur] else {
                return Err(UrdfError::TipNotBelowBase {
                    base: base.to_string(),
                    tip: tip.to_string(),
                });
            };
            path.push(j);
            cur = self.joint_parent[j];
        }
        path.reverse();
        Ok(path)
    }
}

/// The body of a moving joint `j` (revolute, continuous, prismatic) whose origin follows `acc`,
/// with no inertia yet, and the rotation taking its axis to the internal frame's z (None when the
/// axis already is z).
fn moving_body(
    j: &urdf_rs::Joint,
    acc: &Frame,
    origin: &Frame,
) -> Result<(Body, Option<Matrix3<f64>>), UrdfError> {
    let kind = match j.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        ref other => {
            return Err(UrdfError::UnsupportedJoint {
                joint: j.name.clone(),
                kind: joint_type_name(other),
            })
        }
    };
    if let Some(m) = &j.mimic {
        return Err(UrdfError::MimicOnChain {
            joint: j.name.clone(),
            mimicked: m.joint.clone(),
        });
    }
    let axis = Vector3::from(j.axis.xyz.0);
    check_joint_numbers(&j.name, "axis", &j.axis.xyz.0)?;
    let norm = axis.norm();
    if norm < 1e-9 {
        return Err(UrdfError::ZeroAxis {
            joint: j.name.clone(),
            x: axis.x,
            y: axis.y,
            z: axis.z,
        });
    }
    let q = axis_frame(&(axis / norm));
    let fixed = match &q {
        Some(q) => acc.then(origin).then(&Frame::rotation(*q)),
        None => acc.then(origin),
    };
    let body = Body {
        rot: fixed.r,
        pos: fixed.t,
        kind,
        inertia: SpatialInertia::zero(),
        factors: InertiaFactors::new(&SpatialInertia::zero()),
        to_urdf_frame: q.map(|q| q.transpose()),
    };
    Ok((body, q))
}

impl Chain {
    /// Loads the chain `base` → `tip` from a URDF file.
    pub fn from_urdf_file(
        path: impl AsRef<std::path::Path>,
        base: &str,
        tip: &str,
    ) -> Result<Chain, UrdfError> {
        with_urdf_file(path.as_ref(), |xml| Chain::from_urdf_str(xml, base, tip))
    }

    /// Loads the chain `base` → `tip` from a URDF document held in a string.
    pub fn from_urdf_str(xml: &str, base: &str, tip: &str) -> Result<Chain, UrdfError> {
        build_chain(xml, base, tip)
    }
}
