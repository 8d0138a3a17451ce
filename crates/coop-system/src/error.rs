//! Typed errors of the cooperative system.
use coop_dynamics::DynamicsError;
use coop_linalg::InputError;
use std::path::PathBuf;
use thiserror::Error;

/// Everything that can go wrong while building or evaluating a cooperative system.
#[derive(Debug, Error)]
pub enum SystemError {
    /// The object file could not be read.
    #[error("cannot read object file {path}: {source}")]
    ObjectFileIo {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The object file is not valid TOML or has unknown / missing keys (the message names key and line).
    #[error("object file {path}: {message}")]
    ObjectFileParse {
        /// The file (or `<string>`).
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A value in an object description is impossible (non-positive mass, indefinite inertia, ...).
    #[error("object `{object}`: {what}")]
    InvalidObject {
        /// Object name.
        object: String,
        /// What is wrong, naming the key.
        what: String,
    },
    /// An arm is attached to a grasp frame the object does not have.
    #[error("arm {arm}: object `{object}` has no grasp frame `{grasp}` (it has: {available})")]
    UnknownGrasp {
        /// Index of the arm.
        arm: usize,
        /// The requested grasp name.
        grasp: String,
        /// Object name.
        object: String,
        /// Comma-separated names the object does have.
        available: String,
    },
    /// An arm has fewer joints than its grasp's task space needs.
    #[error("arm {arm} (`{tip}`): grasp `{grasp}` needs a {task_dim}-dimensional task space but the arm has only {dof} joints")]
    TaskSpaceTooLarge {
        /// Index of the arm.
        arm: usize,
        /// The arm's tip link.
        tip: String,
        /// The grasp name.
        grasp: String,
        /// Task-space dimension t_i.
        task_dim: usize,
        /// Joint count n_i.
        dof: usize,
    },
    /// The grasps together do not constrain every object degree of freedom (G_grasp lacks full column rank).
    #[error("the grasps do not determine the object's motion: G_grasp ({rows}×{cols}) has rank {rank} < {cols}")]
    GraspRankDeficient {
        /// Rows of G_grasp (Σ t_i).
        rows: usize,
        /// Columns (object dimension d).
        cols: usize,
        /// Numerical rank found.
        rank: usize,
    },
    /// Numbers of arms, grasps or per-arm options disagree.
    #[error("{what}: got {got}, expected {expected}")]
    CountMismatch {
        /// What was counted.
        what: &'static str,
        /// Given count.
        got: usize,
        /// Expected count.
        expected: usize,
    },
    /// An input vector has the wrong length or a non-finite entry.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The object pose is of the other kind (planar pose for a spatial object or vice versa).
    #[error("object `{object}` is {expected}, but a {got} pose was given")]
    WrongPoseKind {
        /// Object name.
        object: String,
        /// The object's kind.
        expected: &'static str,
        /// The pose's kind.
        got: &'static str,
    },
    /// An arm's task Jacobian is singular or nearly so (smallest singular value below the bound).
    #[error("arm {arm}: task Jacobian is near-singular (smallest singular value {sigma_min:.3e} < bound {bound:.3e})")]
    SingularArm {
        /// Index of the arm.
        arm: usize,
        /// Smallest singular value of the t_i × n_i task Jacobian.
        sigma_min: f64,
        /// The configured bound.
        bound: f64,
    },
    /// The object is so far from the origin that its grasp offsets are lost to rounding (a state
    /// that has blown up): G loses rank and Gᵀ S G would be reported as singular.
    #[error("the object position is out of range (|p| = {position:.3e} m; its grasp offsets, up to {offset:.3e} m, are lost to rounding): the state has diverged")]
    PositionOutOfRange {
        /// |p| of the object, m.
        position: f64,
        /// The largest grasp offset from the object origin, m.
        offset: f64,
    },
    /// A matrix that must be invertible is not (Ω, Gᵀ W G, the plant's constraint system, ...).
    #[error("{what} is singular or not positive definite")]
    SingularMatrix {
        /// Which matrix.
        what: &'static str,
    },
    /// Inverse kinematics found no joint configuration putting the arm's tip on its grasp.
    #[error("arm {arm}: grasp `{grasp}` is out of reach (inverse kinematics stopped {residual:.3e} from it after {iterations} iterations)")]
    OutOfReach {
        /// Index of the arm.
        arm: usize,
        /// The grasp name.
        grasp: String,
        /// Remaining task-space error norm (m, rad).
        residual: f64,
        /// Iterations spent.
        iterations: usize,
    },
    /// Inverse kinematics reaches the grasp only with a joint outside its URDF position limits.
    #[error("arm {arm}: joint `{joint}` would start at {value:.4}, outside its URDF limits [{}, {}] (inverse kinematics from {guesses} start guesses found no start inside them)", fmt_limit(*lower), fmt_limit(*upper))]
    OutsideJointLimits {
        /// Index of the arm.
        arm: usize,
        /// The joint's URDF name.
        joint: String,
        /// Its value in the solution found (rad or m).
        value: f64,
        /// URDF lower limit, if given.
        lower: Option<f64>,
        /// URDF upper limit, if given.
        upper: Option<f64>,
        /// Start guesses tried.
        guesses: usize,
    },
    /// An option has an impossible value.
    #[error("option {what}: {message}")]
    InvalidOption {
        /// Which option.
        what: &'static str,
        /// What is wrong.
        message: String,
    },
    /// `distribute` (or `update_body_poses`) was called before a successful `update`.
    #[error(
        "distribute and update_body_poses need a successful update() at the current state first"
    )]
    NotUpdated,
    /// The post-step projection onto the grasp constraints met a singular J Jᵀ.
    #[error("arm {arm}: J Jᵀ is singular in the projection onto the grasp constraints")]
    ProjectionSingular {
        /// Index of the arm.
        arm: usize,
    },
    /// A dynamics algorithm refused its input.
    #[error("arm {arm}: {source}")]
    Dynamics {
        /// Index of the arm.
        arm: usize,
        /// The dynamics crate's error.
        source: DynamicsError,
    },
}

/// A URDF limit for a message: 4 decimals, `-` where the URDF gives none.
pub fn fmt_limit(l: Option<f64>) -> String {
    l.map_or("-".into(), |x| format!("{x:.4}"))
}

/// Checks a slice's length and finiteness (the shared check; `?` turns it into a
/// [`SystemError::Input`]).
pub(crate) use coop_linalg::check_vector;
