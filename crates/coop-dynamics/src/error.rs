//! Typed errors.
use std::path::PathBuf;

use coop_linalg::InputError;
use thiserror::Error;

/// Errors raised while building a chain from a URDF.
///
/// Every variant names the link or joint it is about. Errors from
/// [`Chain::from_urdf_file`](crate::Chain::from_urdf_file) are wrapped in
/// [`UrdfError::InFile`], which adds the file; [`UrdfError::root_cause`] unwraps it.
#[derive(Debug, Error)]
pub enum UrdfError {
    /// The URDF file could not be read.
    #[error("cannot read URDF file {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Any error found in a URDF file, with the file's path.
    #[error("{}: {source}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// What is wrong in it.
        source: Box<UrdfError>,
    },
    /// The document is not well-formed XML or not a URDF that urdf-rs can read.
    #[error("URDF parse error: {message}")]
    Parse {
        /// The parser's message.
        message: String,
    },
    /// A URDF could not be written back as text.
    #[error("cannot write the URDF: {message}")]
    Write {
        /// The writer's message.
        message: String,
    },
    /// The root element is not `<robot>`.
    #[error("the root element is <{found}>, expected <robot>")]
    RootNotRobot {
        /// Name of the root element found (empty if none was found).
        found: String,
    },
    /// Two links have the same name.
    #[error("duplicate link name '{link}'")]
    DuplicateLink {
        /// The name.
        link: String,
    },
    /// Two joints have the same name.
    #[error("duplicate joint name '{joint}'")]
    DuplicateJoint {
        /// The name.
        joint: String,
    },
    /// A joint refers to a link that does not exist.
    #[error("joint '{joint}' names {role} link '{link}', which does not exist")]
    UnknownLink {
        /// The joint.
        joint: String,
        /// The missing link.
        link: String,
        /// "parent" or "child".
        role: &'static str,
    },
    /// The requested base or tip link does not exist.
    #[error("{role} link '{link}' does not exist in the URDF (its links: {})", available.join(", "))]
    NoSuchLink {
        /// The missing link.
        link: String,
        /// "base" or "tip".
        role: &'static str,
        /// The links the URDF has, in file order.
        available: Vec<String>,
    },
    /// The document has a document type declaration with an internal subset, where entities are
    /// declared (`<!DOCTYPE robot [ <!ENTITY ...> ]>`). URDFs need none, and expanding entities is
    /// how an "entity bomb" makes a small file take unbounded memory: refused before parsing.
    #[error("the document declares a DTD with an internal subset (`<!DOCTYPE {doctype} [ ... ]>`{}); URDF files need no DTD or entities and coop does not expand them", if *entity { ", with <!ENTITY> declarations" } else { "" })]
    DtdNotSupported {
        /// The name the DOCTYPE gives.
        doctype: String,
        /// True when the subset declares entities.
        entity: bool,
    },
    /// A link is the child of two joints.
    #[error("link '{link}' has two parent joints, '{first}' and '{second}'")]
    TwoParents {
        /// The link.
        link: String,
        /// The first joint naming it as child.
        first: String,
        /// The second joint naming it as child.
        second: String,
    },
    /// The joints form a cycle.
    #[error("the kinematic tree has a cycle through link '{link}' (joint '{joint}')")]
    Cycle {
        /// A link on the cycle.
        link: String,
        /// A joint on the cycle.
        joint: String,
    },
    /// The tip link does not descend from the base link.
    #[error("tip link '{tip}' is not below base link '{base}'")]
    TipNotBelowBase {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
    },
    /// A joint on the chain has a type the chain does not support (planar, floating, spherical).
    #[error("joint '{joint}' on the chain is {kind}; only revolute, continuous, prismatic and fixed joints are supported")]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its URDF type.
        kind: &'static str,
    },
    /// A joint on the chain mimics another joint.
    #[error("joint '{joint}' on the chain mimics joint '{mimicked}'; mimic joints are only supported off the chain")]
    MimicOnChain {
        /// The joint.
        joint: String,
        /// The joint it mimics.
        mimicked: String,
    },
    /// A moving joint has a zero (or nearly zero) axis.
    #[error("joint '{joint}' has a zero axis ({x} {y} {z})")]
    ZeroAxis {
        /// The joint.
        joint: String,
        /// Axis x.
        x: f64,
        /// Axis y.
        y: f64,
        /// Axis z.
        z: f64,
    },
    /// A number of a joint is NaN or infinite.
    #[error("joint '{joint}': {field} is not finite ({value})")]
    JointNotFinite {
        /// The joint.
        joint: String,
        /// Which number ("origin xyz", "origin rpy", "axis", "limit lower", …).
        field: &'static str,
        /// The bad value.
        value: f64,
    },
    /// A number of a link's inertial data is NaN or infinite.
    #[error("link '{link}': {field} is not finite ({value})")]
    LinkNotFinite {
        /// The link.
        link: String,
        /// Which number ("mass", "inertia", "inertial origin xyz", "inertial origin rpy").
        field: &'static str,
        /// The bad value.
        value: f64,
    },
    /// A link has a negative mass.
    #[error("link '{link}' has negative mass {mass}")]
    NegativeMass {
        /// The link.
        link: String,
        /// The mass.
        mass: f64,
    },
    /// A link's inertia tensor is not positive definite.
    #[error(
        "link '{link}': inertia tensor is not positive definite (principal moments {moments:?})"
    )]
    InertiaNotPositiveDefinite {
        /// The link.
        link: String,
        /// Its principal moments (eigenvalues), ascending.
        moments: [f64; 3],
    },
    /// A link's principal moments break the triangle inequality (I1 + I2 ≥ I3).
    #[error("link '{link}': principal moments {moments:?} break the triangle inequality")]
    InertiaTriangleInequality {
        /// The link.
        link: String,
        /// Its principal moments (eigenvalues), ascending.
        moments: [f64; 3],
    },
}

impl UrdfError {
    /// The error without the [`UrdfError::InFile`] wrapper (for matching on the cause).
    pub fn root_cause(&self) -> &UrdfError {
        match self {
            UrdfError::InFile { source, .. } => source.root_cause(),
            other => other,
        }
    }
}

/// Errors raised by the algorithms on bad inputs.
#[derive(Debug, Error)]
pub enum DynamicsError {
    /// An input vector (`q`, `qd`, `qdd`, `tau`, an output slice) has the wrong length or a
    /// non-finite entry.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The articulated inertia about a joint's axis is not positive (the joint moves no mass):
    /// M(q) is singular and forward dynamics is undefined.
    #[error("joint {index} moves no inertia (articulated inertia {value} about its axis): forward dynamics is undefined")]
    SingularInertia {
        /// Index of the joint (base → tip).
        index: usize,
        /// The articulated inertia found.
        value: f64,
    },
    /// The workspace was made for a chain with another number of joints.
    #[error("workspace is sized for {workspace} joints, the chain has {chain}")]
    WorkspaceMismatch {
        /// The workspace's dof.
        workspace: usize,
        /// The chain's dof.
        chain: usize,
    },
    /// An inertia scale factor is not a positive finite number.
    #[error("inertia scale factor {0} is not a positive finite number")]
    InvalidScale(f64),
}
