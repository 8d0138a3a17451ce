//! [`ChainLinks`]: the URDF links that move with a chain, for drawing it (a robot description
//! whose every link has a pose).
//!
//! The links are the chain's base link and every link below the first joint of the path from the
//! base to the tip: the path itself (fixed links such as mounts included), and everything hanging
//! off it (flanges, sensors, fingers, whatever is below the tip). Links above the base, and the
//! base's other branches (another arm of the same robot, a head), are not part of it. Each link is
//! rigid with the base or with one moving body of the chain: joints off the path are at zero,
//! as the chain builder lumps them.

use coop_linalg::check_len;
use nalgebra::Isometry3;
use std::path::Path;

use crate::spatial::isometry;
use crate::urdf::{joint_origin, parse_document, Frame, Tree};
use crate::{Chain, DynamicsError, UrdfError, Workspace};

/// The links of a chain's URDF that move with it, each with its URDF parent, and the rigid offset
/// that places it on the base or on a moving body (see the module doc).
#[derive(Debug, Clone)]
pub struct ChainLinks {
    names: Vec<String>,
    parents: Vec<Option<usize>>,
    /// The moving body (index base → tip) each link is rigid with; `None`: the base link.
    anchors: Vec<Option<usize>>,
    /// Pose of each link in its anchor's URDF frame (the base link frame, or the child link frame
    /// of the anchor's joint).
    offsets: Vec<Isometry3<f64>>,
    /// Index of the child link of each moving joint on the path, base → tip.
    body_links: Vec<usize>,
    tip: usize,
    /// The URDF restricted to these links and the joints between them.
    robot: urdf_rs::Robot,
}

impl ChainLinks {
    /// The links of the chain `base` → `tip` of a URDF file (the same rules and errors as
    /// [`Chain::from_urdf_file`]).
    pub fn from_urdf_file(
        path: impl AsRef<Path>,
        base: &str,
        tip: &str,
    ) -> Result<ChainLinks, UrdfError> {
        crate::urdf::with_urdf_file(path.as_ref(), |xml| {
            ChainLinks::from_urdf_str(xml, base, tip)
        })
    }

    /// The links of the chain `base` → `tip` of a URDF document held in a string.
    pub fn from_urdf_str(xml: &str, base: &str, tip: &str) -> Result<ChainLinks, UrdfError> {
        let robot = parse_document(xml)?;
        let tree = Tree::new(&robot)?;
        let path = tree.path(&robot, base, tip)?;
        let base_i = tree.link_index[base];
        let tip_i = tree.link_index[tip];
        let moving = |j: usize| robot.joints[j].joint_type != urdf_rs::JointType::Fixed;
        // Body index of each moving path joint.
        let mut body_of = vec![None; robot.joints.len()];
        for (b, &j) in path.iter().filter(|&&j| moving(j)).enumerate() {
            body_of[j] = Some(b);
        }
        let mut out = Builder::default();
        out.push(&robot, base_i, None, None, Frame::identity());
        let mut stack: Vec<(usize, usize)> = Vec::new(); // (joint, index of its parent link in out)
        if let Some(&first) = path.first() {
            stack.push((first, 0));
        }
        while let Some((j, parent)) = stack.pop() {
            let child = tree.joint_child[j];
            let origin = joint_origin(&robot.joints[j])?;
            let (anchor, offset) = match body_of[j] {
                Some(b) => (Some(b), Frame::identity()),
                None => (out.anchors[parent], out.frames[parent].then(&origin)),
            };
            let k = out.push(&robot, child, Some(parent), anchor, offset);
            out.joints.push(j);
            // Reversed, so that the children come out in the URDF's order.
            stack.extend(tree.children[child].iter().rev().map(|&cj| (cj, k)));
        }
        let index = |link: usize| out.urdf_index.iter().position(|&l| l == link);
        let body_links = path
            .iter()
            .filter(|&&j| moving(j))
            .filter_map(|&j| index(tree.joint_child[j]))
            .collect();
        let tip = index(tip_i).unwrap_or(0);
        let sub = urdf_rs::Robot {
            name: robot.name.clone(),
            version: robot.version.clone(),
            links: out
                .urdf_index
                .iter()
                .map(|&l| robot.links[l].clone())
                .collect(),
            joints: out
                .joints
                .iter()
                .map(|&j| robot.joints[j].clone())
                .collect(),
            materials: robot.materials.clone(),
        };
        Ok(ChainLinks {
            names: out.names,
            parents: out.parents,
            anchors: out.anchors,
            offsets: out.frames.iter().map(|f| isometry(&f.r, &f.t)).collect(),
            body_links,
            tip,
            robot: sub,
        })
    }

    /// Link names, each after its parent; the base link first.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Number of links.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Never true: the base link is always there.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The URDF parent of each link (an index into [`ChainLinks::names`], before it); `None` for
    /// the base link.
    pub fn parents(&self) -> &[Option<usize>] {
        &self.parents
    }

    /// The links of the chain itself, in order: the base, the child link of each moving joint,
    /// and the tip (when it is not the last moving joint's child); indices into
    /// [`ChainLinks::names`].
    pub fn chain_indices(&self) -> Vec<usize> {
        let mut v = vec![0];
        v.extend(&self.body_links);
        if v.last() != Some(&self.tip) {
            v.push(self.tip);
        }
        v
    }

    /// World poses of every link (in [`ChainLinks::names`] order) into `out`, from the chain's
    /// base pose and the body poses of `ws` (current after
    /// [`forward_kinematics`](crate::forward_kinematics)). `chain` must be the chain of the same
    /// URDF, base and tip. Allocates nothing.
    pub fn world_poses(
        &self,
        chain: &Chain,
        ws: &Workspace,
        out: &mut [Isometry3<f64>],
    ) -> Result<(), DynamicsError> {
        crate::args::check_workspace(chain, ws)?;
        check_len(
            "chain joints (another URDF's chain)",
            chain.dof(),
            self.body_links.len(),
        )?;
        check_len("link poses", out.len(), self.names.len())?;
        for (i, o) in out.iter_mut().enumerate() {
            let anchor = match self.anchors[i] {
                Some(b) => &ws.body_poses[b],
                None => chain.base_pose(),
            };
            *o = anchor * self.offsets[i];
        }
        Ok(())
    }

    /// The URDF of these links and of the joints between them, as text, with every link name
    /// (and every joint's parent and child) written `prefix` + name, so that the links are the
    /// frames of a `/tf` tree that prefixes them (two arms from one URDF get two prefixes).
    /// Visuals, collisions, inertials, materials and joint names are kept; comments and elements
    /// urdf-rs does not read (transmissions, gazebo tags) are not.
    pub fn description(&self, prefix: &str) -> Result<String, UrdfError> {
        let mut robot = self.robot.clone();
        for l in &mut robot.links {
            l.name = format!("{prefix}{}", l.name);
        }
        for j in &mut robot.joints {
            j.parent.link = format!("{prefix}{}", j.parent.link);
            j.child.link = format!("{prefix}{}", j.child.link);
        }
        urdf_rs::write_to_string(&robot).map_err(|e| UrdfError::Write {
            message: e.to_string(),
        })
    }
}

/// The links collected so far (see [`ChainLinks::from_urdf_str`]).
#[derive(Default)]
struct Builder {
    names: Vec<String>,
    parents: Vec<Option<usize>>,
    anchors: Vec<Option<usize>>,
    frames: Vec<Frame>,
    /// Index of each link in the URDF's links.
    urdf_index: Vec<usize>,
    /// The URDF joints whose child is a collected link (all but the base's).
    joints: Vec<usize>,
}

impl Builder {
    fn push(
        &mut self,
        robot: &urdf_rs::Robot,
        link: usize,
        parent: Option<usize>,
        anchor: Option<usize>,
        frame: Frame,
    ) -> usize {
        self.names.push(robot.links[link].name.clone());
        self.parents.push(parent);
        self.anchors.push(anchor);
        self.frames.push(frame);
        self.urdf_index.push(link);
        self.names.len() - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `world` → `base` → `mount` (fixed) → `l1` (revolute) → `tool` (fixed) with `sensor` (fixed,
    /// with a box) and `finger` (prismatic) on `l1`; `head` (revolute) also on `base`.
    const URDF: &str = r#"<?xml version="1.0"?>
<robot name="r">
  <material name="red"><color rgba="1 0 0 1"/></material>
  <link name="world"/>
  <link name="base"/>
  <link name="mount"/>
  <link name="l1">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 0 0"/><geometry><box size="0.2 0.02 0.03"/></geometry><material name="red"/></visual>
  </link>
  <link name="tool"/>
  <link name="sensor"><visual><geometry><cylinder radius="0.01" length="0.02"/></geometry></visual></link>
  <link name="finger"/>
  <link name="head"/>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base"/></joint>
  <joint name="mount_joint" type="fixed"><parent link="base"/><child link="mount"/><origin xyz="0 0 0.5" rpy="0 0 0.3"/></joint>
  <joint name="j1" type="revolute"><parent link="mount"/><child link="l1"/><origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l1"/><child link="tool"/><origin xyz="0.2 0 0" rpy="0 0 0"/></joint>
  <joint name="sensor_joint" type="fixed"><parent link="l1"/><child link="sensor"/><origin xyz="0.05 0.01 0" rpy="0.2 0 0"/></joint>
  <joint name="finger_joint" type="prismatic"><parent link="tool"/><child link="finger"/><origin xyz="0.01 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
  <joint name="head_joint" type="revolute"><parent link="base"/><child link="head"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"#;

    #[test]
    fn links_are_the_base_and_the_subtree_below_the_first_joint() {
        let links = ChainLinks::from_urdf_str(URDF, "base", "tool").unwrap();
        assert_eq!(
            links.names(),
            ["base", "mount", "l1", "tool", "finger", "sensor"]
        );
        assert_eq!(
            links.parents(),
            [None, Some(0), Some(1), Some(2), Some(3), Some(2)]
        );
        assert_eq!(links.chain_indices(), [0, 2, 3]);
    }

    #[test]
    fn description_prefixes_every_link_and_keeps_the_rest() {
        let links = ChainLinks::from_urdf_str(URDF, "base", "tool").unwrap();
        let text = links.description("left/").unwrap();
        let robot = urdf_rs::read_from_string(&text).unwrap();
        let names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "left/base",
                "left/mount",
                "left/l1",
                "left/tool",
                "left/finger",
                "left/sensor"
            ]
        );
        let joints: Vec<(&str, &str, &str)> = robot
            .joints
            .iter()
            .map(|j| {
                (
                    j.name.as_str(),
                    j.parent.link.as_str(),
                    j.child.link.as_str(),
                )
            })
            .collect();
        assert_eq!(
            joints,
            [
                ("mount_joint", "left/base", "left/mount"),
                ("j1", "left/mount", "left/l1"),
                ("tool_joint", "left/l1", "left/tool"),
                ("finger_joint", "left/tool", "left/finger"),
                ("sensor_joint", "left/l1", "left/sensor"),
            ]
        );
        // Geometry, materials, origins and joint data survive the rewrite.
        let l1 = &robot.links[2];
        assert!(matches!(
            l1.visual[0].geometry,
            urdf_rs::Geometry::Box { size } if size.0 == [0.2, 0.02, 0.03]
        ));
        assert_eq!(l1.visual[0].material.as_ref().unwrap().name, "red");
        assert_eq!(
            robot.materials[0].color.as_ref().unwrap().rgba.0,
            [1.0, 0.0, 0.0, 1.0]
        );
        assert_eq!(l1.inertial.mass.value, 1.0);
        assert_eq!(robot.joints[0].origin.rpy.0, [0.0, 0.0, 0.3]);
        assert_eq!(robot.joints[1].joint_type, urdf_rs::JointType::Revolute);
        assert_eq!(robot.joints[1].limit.upper, 1.0);
        // The prefixed description is still a loadable chain, of the same shape.
        let again = ChainLinks::from_urdf_str(&text, "left/base", "left/tool").unwrap();
        assert_eq!(again.names().len(), links.names().len());
        assert!(again.names().iter().all(|n| n.starts_with("left/")));
        // No prefix: the links keep their names.
        let plain = urdf_rs::read_from_string(&links.description("").unwrap()).unwrap();
        assert_eq!(plain.links[0].name, "base");
    }

    #[test]
    fn a_chain_without_joints_is_its_base_link() {
        let links = ChainLinks::from_urdf_str(URDF, "l1", "l1").unwrap();
        assert_eq!(links.names(), ["l1"]);
        assert_eq!(links.chain_indices(), [0]);
        let robot = urdf_rs::read_from_string(&links.description("a/").unwrap()).unwrap();
        assert_eq!(robot.links.len(), 1);
        assert!(robot.joints.is_empty());
    }

    #[test]
    fn bad_documents_are_refused_as_the_chain_builder_refuses_them() {
        assert!(matches!(
            ChainLinks::from_urdf_str(URDF, "base", "nope"),
            Err(UrdfError::NoSuchLink { .. })
        ));
        assert!(matches!(
            ChainLinks::from_urdf_str(URDF, "tool", "base"),
            Err(UrdfError::TipNotBelowBase { .. })
        ));
        assert!(matches!(
            ChainLinks::from_urdf_str("<html/>", "a", "b"),
            Err(UrdfError::RootNotRobot { .. })
        ));
    }
}
