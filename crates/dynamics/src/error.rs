//! Error types of the dynamics crate.

use thiserror::Error;

/// Why a [`Model`](crate::Model) could not be built from a URDF or a robot description.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelBuildError {
    /// The URDF text could not be parsed.
    #[error("URDF parse error: {0}")]
    Parse(String),
    /// A robot-description (TOML) file could not be parsed.
    #[error("robot description parse error: {0}")]
    Description(String),
    /// A file could not be read.
    #[error("cannot read {path}: {reason}")]
    Io {
        /// The file's path.
        path: String,
        /// The operating system's message.
        reason: String,
    },
    /// A joint names a parent or child link that the URDF does not define.
    #[error("joint `{joint}` names {role} link `{link}`, which is not defined")]
    MissingLink {
        /// The joint's name.
        joint: String,
        /// "parent" or "child".
        role: &'static str,
        /// The missing link's name.
        link: String,
    },
    /// Two links share one name, or two joints share one name.
    #[error("duplicate {kind} name `{name}`")]
    DuplicateName {
        /// "link" or "joint".
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A link is the child of more than one joint.
    #[error("link `{link}` is the child of more than one joint (`{first}` and `{second}`)")]
    MultipleParents {
        /// The link's name.
        link: String,
        /// The first joint naming it as child.
        first: String,
        /// The second joint naming it as child.
        second: String,
    },
    /// The kinematic graph is not a tree: it contains a cycle through these links.
    #[error("the kinematic graph has a cycle through link `{link}`")]
    Cycle {
        /// A link on the cycle.
        link: String,
    },
    /// No link (or more than one) is without a parent joint.
    #[error("expected exactly one root link, found {count}: {names}")]
    Root {
        /// How many links have no parent joint.
        count: usize,
        /// Their names, comma separated.
        names: String,
    },
    /// A joint type the library does not model (floating, planar, spherical inside the tree).
    #[error("joint `{joint}` has unsupported type `{kind}`")]
    UnsupportedJoint {
        /// The joint's name.
        joint: String,
        /// The URDF type.
        kind: String,
    },
    /// A revolute or prismatic joint whose axis has zero (or non-finite) length.
    #[error("joint `{joint}` has a zero or non-finite axis {axis:?}")]
    ZeroAxis {
        /// The joint's name.
        joint: String,
        /// The axis as written.
        axis: [f64; 3],
    },
    /// A link's mass is negative or not finite.
    #[error("link `{link}` has invalid mass {mass}")]
    InvalidMass {
        /// The link's name.
        link: String,
        /// The mass as written (kg).
        mass: f64,
    },
    /// A numeric field is NaN or infinite.
    #[error("{owner} `{name}` has a non-finite {field}")]
    NonFinite {
        /// "link" or "joint".
        owner: &'static str,
        /// Its name.
        name: String,
        /// Which field.
        field: &'static str,
    },
    /// A link's rotational inertia is not a physical one (not symmetric positive semi-definite, or
    /// violating the triangle inequality of principal moments).
    #[error("link `{link}` has a non-physical inertia tensor")]
    InvalidInertia {
        /// The link's name.
        link: String,
    },
    /// A name used by the robot description does not exist in the model.
    #[error("unknown {kind} `{name}`")]
    UnknownName {
        /// "joint", "link", "frame", ….
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A robot-description value is out of its valid range.
    #[error("invalid value for {what}: {reason}")]
    InvalidValue {
        /// Which value.
        what: String,
        /// Why.
        reason: String,
    },
}

/// Why an algorithm rejected its input state. Algorithms never panic on bad data.
#[derive(Debug, Error, Clone, Copy, PartialEq)]
pub enum StateError {
    /// A state vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    Length {
        /// "q", "v" or "a".
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A state vector holds NaN or infinity.
    #[error("{what}[{index}] is not finite")]
    NonFinite {
        /// "q", "v" or "a".
        what: &'static str,
        /// First offending index.
        index: usize,
    },
    /// The base quaternion has (near) zero norm and cannot be normalised.
    #[error("the base quaternion has norm {norm}, cannot normalise")]
    Quaternion {
        /// Its norm.
        norm: f64,
    },
    /// A body or frame index is out of range.
    #[error("{what} index {index} out of range (have {len})")]
    Index {
        /// "body", "frame" or "constraint".
        what: &'static str,
        /// The index.
        index: usize,
        /// How many there are.
        len: usize,
    },
    /// The mass matrix has a non-positive (or NaN) pivot in its factorisation.
    #[error("the mass matrix is not positive definite (pivot of dof {dof})")]
    NotPositiveDefinite {
        /// The velocity coordinate whose pivot failed.
        dof: usize,
    },
    /// A distance constraint's two points coincide, so its direction is undefined.
    #[error("distance constraint {index} has coincident points")]
    DegenerateConstraint {
        /// The constraint's index.
        index: usize,
    },
}
