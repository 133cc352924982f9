//! The serial chain of an arm: forward kinematics and the geometric Jacobian.

use std::path::Path;

use nalgebra::{Isometry3, Matrix6xX, SMatrix, Unit, UnitQuaternion, Vector3};

use super::KinematicsError;
use super::urdf_chain::{chain_to, parse_urdf, read_urdf_file};

/// The most revolute joints a chain may have: the inverse kinematics works on
/// fixed-size (stack) matrices of this many columns.
pub const MAX_JOINTS: usize = 7;

/// The Jacobian in fixed size: columns past [`Arm::n_joints`] are zero.
pub(super) type FixedJacobian = SMatrix<f64, 6, MAX_JOINTS>;

/// A serial chain of revolute joints (fixed joints folded into the origins) from a
/// URDF's root link to a tip link.
#[derive(Debug, Clone)]
pub struct Arm {
    root_link: String,
    tip_link: String,
    names: Vec<String>,
    limits: Vec<(f64, f64)>,
    velocity_limits: Vec<f64>,
    /// Joint i's frame in joint i-1's rotated frame (joint 0: in the root frame).
    origins: Vec<Isometry3<f64>>,
    /// Joint i's axis in its own frame.
    axes: Vec<Unit<Vector3<f64>>>,
    /// The tip frame in the last joint's rotated frame.
    tip: Isometry3<f64>,
}

impl Arm {
    /// Reads the chain from the URDF's root link to `tip_link`.
    pub fn from_urdf_str(urdf: &str, tip_link: &str) -> Result<Arm, KinematicsError> {
        let chain = chain_to(&parse_urdf(urdf)?, tip_link)?;

        let mut arm = Arm {
            root_link: chain.root,
            tip_link: tip_link.to_owned(),
            names: Vec::new(),
            limits: Vec::new(),
            velocity_limits: Vec::new(),
            origins: Vec::new(),
            axes: Vec::new(),
            tip: Isometry3::identity(),
        };
        // `pending` accumulates the fixed transform since the last revolute joint.
        let mut pending = Isometry3::identity();
        for joint in chain.joints {
            pending *= joint.origin;
            if let Some(revolute) = joint.revolute {
                arm.names.push(joint.name);
                arm.limits.push(revolute.range);
                arm.velocity_limits.push(revolute.velocity);
                arm.origins.push(pending);
                arm.axes.push(revolute.axis);
                pending = Isometry3::identity();
            }
        }
        arm.tip = pending;
        if arm.names.is_empty() || arm.names.len() > MAX_JOINTS {
            return Err(KinematicsError::JointCount {
                tip: tip_link.to_owned(),
                count: arm.names.len(),
            });
        }
        Ok(arm)
    }

    /// Reads the URDF file at `path` (a regular file of at most
    /// [`crate::limits::MAX_URDF_BYTES`]) and the chain from its root link to `tip_link`.
    pub fn from_urdf_file(path: impl AsRef<Path>, tip_link: &str) -> Result<Arm, KinematicsError> {
        Arm::from_urdf_str(&read_urdf_file(path.as_ref())?, tip_link)
    }

    /// Number of revolute joints.
    pub fn n_joints(&self) -> usize {
        self.names.len()
    }

    /// The revolute joints' URDF names, root first.
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// The joints' position limits (lower, upper), rad.
    pub fn limits(&self) -> &[(f64, f64)] {
        &self.limits
    }

    /// The joints' speed limits from the URDF, rad/s (for
    /// [`IkSettings::tracking`](super::IkSettings::tracking)'s joint change per step).
    pub fn velocity_limits(&self) -> &[f64] {
        &self.velocity_limits
    }

    /// The link the chain starts from (its frame is the root frame).
    pub fn root_link(&self) -> &str {
        &self.root_link
    }

    /// The link whose pose [`Arm::forward`] computes.
    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }

    /// Pose of the tip link in the root frame at joint positions `q` (rad).
    ///
    /// # Panics
    /// If `q.len()` differs from [`Arm::n_joints`].
    pub fn forward(&self, q: &[f64]) -> Isometry3<f64> {
        self.check_len(q);
        let mut frame = Isometry3::identity();
        for ((origin, axis), &angle) in self.origins.iter().zip(&self.axes).zip(q) {
            frame *= origin;
            frame.rotation *= UnitQuaternion::from_axis_angle(axis, angle);
        }
        frame * self.tip
    }

    /// Geometric Jacobian of the tip at `q`: 6 × n, rows linear velocity (m/s) then
    /// angular velocity (rad/s) of the tip, in the root frame, per joint rate (rad/s).
    ///
    /// # Panics
    /// If `q.len()` differs from [`Arm::n_joints`].
    pub fn jacobian(&self, q: &[f64]) -> Matrix6xX<f64> {
        let (_, jacobian) = self.forward_with_jacobian(q);
        jacobian.columns(0, self.n_joints()).into_owned()
    }

    /// Tip pose and fixed-size Jacobian together, without allocating: for revolute
    /// joint i with world axis zᵢ through pᵢ, column i is (zᵢ × (p_tip − pᵢ), zᵢ).
    pub(super) fn forward_with_jacobian(&self, q: &[f64]) -> (Isometry3<f64>, FixedJacobian) {
        self.check_len(q);
        let mut axes = [Vector3::zeros(); MAX_JOINTS];
        let mut points = [Vector3::zeros(); MAX_JOINTS];
        let mut frame = Isometry3::identity();
        for (i, ((origin, axis), &angle)) in self.origins.iter().zip(&self.axes).zip(q).enumerate()
        {
            frame *= origin;
            points[i] = frame.translation.vector;
            axes[i] = frame.rotation * axis.into_inner();
            frame.rotation *= UnitQuaternion::from_axis_angle(axis, angle);
        }
        let tip = frame * self.tip;
        let mut jacobian = FixedJacobian::zeros();
        for i in 0..self.n_joints() {
            let linear = axes[i].cross(&(tip.translation.vector - points[i]));
            jacobian.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
            jacobian.fixed_view_mut::<3, 1>(3, i).copy_from(&axes[i]);
        }
        (tip, jacobian)
    }

    fn check_len(&self, q: &[f64]) {
        assert_eq!(
            q.len(),
            self.n_joints(),
            "joint vector has {} values, the arm has {} joints",
            q.len(),
            self.n_joints()
        );
    }
}
