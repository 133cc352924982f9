//! Reads a URDF within bounds and extracts the serial chain of joints from its root
//! link to a tip link.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use urdf_rs::{JointType, Robot};

use super::KinematicsError;
use crate::limits::{self, MAX_URDF_BYTES};

/// The text of a URDF file: a regular file (not a FIFO or device) of at most
/// [`MAX_URDF_BYTES`], in UTF-8.
pub(super) fn read_urdf_file(path: &Path) -> Result<String, KinematicsError> {
    let bytes = limits::read_regular_file(path, MAX_URDF_BYTES)?;
    String::from_utf8(bytes).map_err(|_| KinematicsError::NotUtf8(path.to_owned()))
}

/// Parses a URDF. `urdf-rs`'s XML parser recurses once per nesting level, so the
/// nesting depth is bounded ([`limits::MAX_XML_DEPTH`]) by a streaming pass first: a
/// deeply nested file is an error, not a stack overflow.
pub(super) fn parse_urdf(urdf: &str) -> Result<Robot, KinematicsError> {
    limits::check_xml_depth(urdf)?;
    urdf_rs::read_from_string(urdf).map_err(KinematicsError::Parse)
}

/// One joint of the chain, from the root towards the tip.
#[derive(Debug, Clone)]
pub(super) struct ChainJoint {
    /// URDF joint name.
    pub name: String,
    /// The joint's origin: the child link frame in the parent link frame at q = 0.
    pub origin: Isometry3<f64>,
    /// The axis and limits of a revolute joint, `None` for a fixed one.
    pub revolute: Option<Revolute>,
}

/// What a revolute joint adds to the chain.
#[derive(Debug, Clone)]
pub(super) struct Revolute {
    /// Rotation axis in the child link frame.
    pub axis: Unit<Vector3<f64>>,
    /// Position limits (lower, upper), rad.
    pub range: (f64, f64),
    /// Speed limit, rad/s (infinite when a URDF 1.2 file leaves it out).
    pub velocity: f64,
}

/// The path from a URDF's root link to a tip link.
#[derive(Debug, Clone)]
pub(super) struct Chain {
    /// The root link's name.
    pub root: String,
    /// The joints, root first.
    pub joints: Vec<ChainJoint>,
}

/// The chain from the root link of `robot` to `tip_link`.
pub(super) fn chain_to(robot: &Robot, tip_link: &str) -> Result<Chain, KinematicsError> {
    if !robot.links.iter().any(|link| link.name == tip_link) {
        return Err(KinematicsError::MissingLink(tip_link.to_owned()));
    }
    // Parent joint of every link; more than one means the links are not a tree.
    let mut parent_joints: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for joint in &robot.joints {
        parent_joints
            .entry(joint.child.link.as_str())
            .or_default()
            .push(joint);
    }

    let mut path = Vec::new();
    let mut visited = vec![tip_link];
    let mut link = tip_link;
    while let Some(joints) = parent_joints.get(link) {
        let [joint] = joints.as_slice() else {
            return Err(KinematicsError::SeveralParents {
                link: link.to_owned(),
                count: joints.len(),
            });
        };
        let parent = joint.parent.link.as_str();
        if !robot.links.iter().any(|l| l.name == parent) {
            return Err(KinematicsError::MissingLink(parent.to_owned()));
        }
        if visited.contains(&parent) {
            return Err(KinematicsError::Cycle(parent.to_owned()));
        }
        visited.push(parent);
        path.push(chain_joint(joint)?);
        link = parent;
    }
    path.reverse();
    Ok(Chain {
        root: link.to_owned(),
        joints: path,
    })
}

fn chain_joint(joint: &urdf_rs::Joint) -> Result<ChainJoint, KinematicsError> {
    let invalid = |what| KinematicsError::InvalidJoint {
        joint: joint.name.clone(),
        what,
    };
    if joint.mimic.is_some() {
        return Err(KinematicsError::UnsupportedJoint {
            joint: joint.name.clone(),
            kind: "a mimic joint".to_owned(),
        });
    }
    let [x, y, z] = joint.origin.xyz.0;
    let [roll, pitch, yaw] = joint.origin.rpy.0;
    if ![x, y, z, roll, pitch, yaw].iter().all(|v| v.is_finite()) {
        return Err(invalid("origin"));
    }
    // URDF rpy is fixed-axis roll about x, then pitch about y, then yaw about z.
    let origin = Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    );
    let revolute = match joint.joint_type {
        JointType::Fixed => None,
        JointType::Revolute => {
            let axis = Vector3::from(joint.axis.xyz.0);
            if !axis.iter().all(|v| v.is_finite()) {
                return Err(invalid("axis"));
            }
            let axis = Unit::try_new(axis, 1e-12).ok_or_else(|| invalid("axis"))?;
            // A missing <limit> reads as lower = upper = 0 (URDF 1.0) or as infinite
            // bounds (URDF 1.2): both leave no usable range.
            let (lower, upper) = (joint.limit.lower, joint.limit.upper);
            if !(lower.is_finite() && upper.is_finite() && lower < upper) {
                return Err(KinematicsError::MissingLimit {
                    joint: joint.name.clone(),
                    lower,
                    upper,
                });
            }
            Some(Revolute {
                axis,
                range: (lower, upper),
                velocity: joint.limit.velocity,
            })
        }
        ref other => {
            return Err(KinematicsError::UnsupportedJoint {
                joint: joint.name.clone(),
                kind: format!("{other:?}").to_lowercase(),
            });
        }
    };
    Ok(ChainJoint {
        name: joint.name.clone(),
        origin,
        revolute,
    })
}
