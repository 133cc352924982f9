//! Rigid poses of the hand and conversions between MuJoCo's and nalgebra's conventions.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// A position (m) and an orientation in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
}

impl Pose {
    pub fn new(position: Vector3<f64>, orientation: UnitQuaternion<f64>) -> Self {
        Self {
            position,
            orientation,
        }
    }

    /// From MuJoCo's row-major 3x3 rotation matrix (`site_xmat`).
    pub fn from_mujoco(position: &[f64; 3], xmat: &[f64; 9]) -> Self {
        let rotation = Matrix3::from_row_slice(xmat);
        Self {
            position: Vector3::from_column_slice(position),
            orientation: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                rotation,
            )),
        }
    }

    /// The orientation as MuJoCo's and FMI's (w, x, y, z) quaternion.
    pub fn quaternion_wxyz(&self) -> [f64; 4] {
        let q = self.orientation.quaternion();
        [q.w, q.i, q.j, q.k]
    }

    /// The hand's approach axis: the tool frame's z axis in the world frame.
    pub fn approach_axis(&self) -> Vector3<f64> {
        self.orientation * Vector3::z()
    }
}

/// A unit quaternion from (w, x, y, z), normalised; `None` for a zero quaternion.
pub fn quaternion_from_wxyz(wxyz: [f64; 4]) -> Option<UnitQuaternion<f64>> {
    let q = Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
    (q.norm() > 1e-12).then(|| UnitQuaternion::from_quaternion(q))
}

/// The rotation angle (rad) between two orientations.
pub fn orientation_error(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mujoco_matrix_round_trips_through_the_quaternion() {
        let q = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0);
        let m = q.to_rotation_matrix().into_inner();
        let row_major: Vec<f64> = (0..3)
            .flat_map(|r| (0..3).map(move |c| m[(r, c)]))
            .collect();
        let pose = Pose::from_mujoco(&[1.0, 2.0, 3.0], &row_major.try_into().unwrap());
        assert!(orientation_error(&pose.orientation, &q) < 1e-12);
        let wxyz = pose.quaternion_wxyz();
        assert!(orientation_error(&quaternion_from_wxyz(wxyz).unwrap(), &q) < 1e-12);
        assert_eq!(pose.position, Vector3::new(1.0, 2.0, 3.0));
    }

    #[test]
    fn zero_quaternion_is_rejected() {
        assert!(quaternion_from_wxyz([0.0; 4]).is_none());
    }
}
