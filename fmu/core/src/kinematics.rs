//! Kinematics of the arm: the serial chain read from a URDF, forward kinematics and
//! the geometric Jacobian ([`Arm`]), and inverse kinematics ([`IkSolver`]) by damped
//! least squares with a null-space pull towards a rest posture (docs/design.md §2).
//!
//! The FMU uses forward kinematics to record the hand while it is taught (the paper
//! models Cartesian hand trajectories, Sec. 3.1) and inverse kinematics to turn the
//! generated Cartesian movement into joint references ("Inverse kinematics was used to
//! execute the joint-space tracking controllers", Sec. 4).

mod chain;
mod ik;
mod urdf_chain;

pub use chain::{Arm, MAX_JOINTS};
pub use ik::{IkSettings, IkSolution, IkSolver};

use std::path::PathBuf;

use crate::limits::{FileError, LimitError};

/// Why a URDF could not be turned into a kinematic chain.
#[derive(Debug, thiserror::Error)]
pub enum KinematicsError {
    /// The URDF file could not be read, is not a regular file or is too large.
    #[error("URDF file: {0}")]
    File(#[from] FileError),
    /// The URDF file is not UTF-8 text.
    #[error("the URDF file {0} is not UTF-8 text")]
    NotUtf8(PathBuf),
    /// The text nests too deeply to be parsed safely.
    #[error("invalid URDF: {0}")]
    Limit(#[from] LimitError),
    /// The text is not a valid URDF.
    #[error("invalid URDF: {0}")]
    Parse(#[source] urdf_rs::UrdfError),
    /// The requested tip link, or a link a joint refers to, is not in the URDF.
    #[error("the URDF has no link named `{0}`")]
    MissingLink(String),
    /// A link on the path to the tip is the child of several joints, so the links do
    /// not form a tree.
    #[error("link `{link}` is the child of {count} joints; a kinematic tree allows one")]
    SeveralParents {
        /// The link.
        link: String,
        /// How many joints name it as their child.
        count: usize,
    },
    /// Walking from the tip towards the root came back to a link already visited.
    #[error("the joints form a cycle through link `{0}`")]
    Cycle(String),
    /// A joint on the path is of a type the chain does not model.
    #[error("joint `{joint}` is {kind}; only revolute and fixed joints are supported")]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A revolute joint on the path has no finite, non-empty position limit.
    #[error(
        "revolute joint `{joint}` has no usable position limit (lower {lower}, upper {upper}); \
         give it <limit lower=\"..\" upper=\"..\"/> with lower < upper"
    )]
    MissingLimit {
        /// The joint.
        joint: String,
        /// The lower limit read (0 when the element is absent).
        lower: f64,
        /// The upper limit read (0 when the element is absent).
        upper: f64,
    },
    /// A joint's axis, origin or limit is not a finite number, or the axis is zero.
    #[error("joint `{joint}` has an invalid {what}")]
    InvalidJoint {
        /// The joint.
        joint: String,
        /// What is wrong ("axis", "origin").
        what: &'static str,
    },
    /// The chain from the root to the tip has no revolute joint, or more than
    /// [`MAX_JOINTS`].
    #[error("the chain to `{tip}` has {count} revolute joints; 1 to {max} are supported", max = MAX_JOINTS)]
    JointCount {
        /// The tip link.
        tip: String,
        /// The number of revolute joints found.
        count: usize,
    },
}
