//! Forward kinematics and the Jacobian of the shipped arm (`models/arm/lwr.urdf`),
//! checked against computations written independently of the crate.

use std::f64::consts::{FRAC_PI_2, PI};

use gpdmp_core::kinematics::Arm;
use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn arm() -> Arm {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/arm/lwr.urdf");
    Arm::from_urdf_file(path, "tool").expect("the shipped URDF loads")
}

/// Joint origin heights along the straight chain (base to joint 1, then joint to
/// joint, joint 7 at the flange) and the tool offset, from the LWR 4+ data: the sums
/// are 0.3105 to joint 2, 0.40 to joint 4, 0.39 to joint 6, 0.078 to the flange.
const OFFSETS: [f64; 7] = [0.11, 0.2005, 0.20, 0.20, 0.20, 0.19, 0.078];
const TOOL: f64 = 0.08;

/// Homogeneous-matrix forward kinematics, written from the LWR layout without the
/// crate: translate along z, then rotate about z, y, z, y, z, y, z.
fn reference_fk(q: &[f64]) -> Matrix4<f64> {
    let mut t = Matrix4::<f64>::identity();
    for (i, (&offset, &angle)) in OFFSETS.iter().zip(q).enumerate() {
        let axis = if i % 2 == 0 {
            Vector3::z_axis()
        } else {
            Vector3::y_axis()
        };
        t *= Matrix4::new_translation(&Vector3::new(0.0, 0.0, offset));
        t *= Rotation3::from_axis_angle(&axis, angle).to_homogeneous();
    }
    t * Matrix4::new_translation(&Vector3::new(0.0, 0.0, TOOL))
}

fn random_posture(arm: &Arm, rng: &mut ChaCha8Rng) -> Vec<f64> {
    arm.limits()
        .iter()
        .map(|&(lo, hi)| rng.random_range(lo..hi))
        .collect()
}

#[test]
fn the_chain_is_the_lwr_one() {
    let arm = arm();
    assert_eq!(arm.n_joints(), 7);
    let names: Vec<String> = (1..=7).map(|i| format!("joint_{i}")).collect();
    assert_eq!(arm.joint_names(), names.as_slice());
    assert_eq!(arm.root_link(), "base");
    assert_eq!(arm.tip_link(), "tool");
    for (i, &(lo, hi)) in arm.limits().iter().enumerate() {
        let limit = if i % 2 == 0 { 170f64 } else { 120f64 }.to_radians();
        assert!(
            (lo + limit).abs() < 1e-12 && (hi - limit).abs() < 1e-12,
            "joint {i}"
        );
    }
}

#[test]
fn zero_posture_points_the_tool_straight_up_at_the_summed_heights() {
    let pose = arm().forward(&[0.0; 7]);
    let height = 0.3105 + 0.40 + 0.39 + 0.078 + TOOL;
    assert!((pose.translation.vector - Vector3::new(0.0, 0.0, height)).norm() < 1e-12);
    assert!(pose.rotation.angle() < 1e-12);
}

#[test]
fn shoulder_at_90_degrees_lays_the_arm_along_x() {
    // Rotating joint 2 by +90° about y turns everything above the shoulder onto +x.
    let pose = arm().forward(&[0.0, FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let reach = 0.40 + 0.39 + 0.078 + TOOL;
    assert!((pose.translation.vector - Vector3::new(reach, 0.0, 0.3105)).norm() < 1e-12);
    let tool_z = pose.rotation * Vector3::z();
    assert!((tool_z - Vector3::x()).norm() < 1e-12);
}

#[test]
fn home_posture_matches_the_planar_computation() {
    // Joints 1, 3, 5, 7 at zero keep the arm in the x-z plane; each y joint tilts the
    // rest of the chain by its angle from vertical.
    let (q2, q4) = (0.6, 1.3);
    let q6 = PI - q2 - q4;
    let pose = arm().forward(&[0.0, q2, 0.0, q4, 0.0, q6, 0.0]);
    let (a, b) = (q2, q2 + q4);
    let x = 0.40 * a.sin() + 0.39 * b.sin();
    let z = 0.3105 + 0.40 * a.cos() + 0.39 * b.cos() - (0.078 + TOOL);
    assert!((pose.translation.vector - Vector3::new(x, 0.0, z)).norm() < 1e-12);
    // Pointing straight down.
    assert!((pose.rotation * Vector3::z() + Vector3::z()).norm() < 1e-12);
    // Turning joint 1 turns the whole arm about the base's z axis.
    let turned = arm().forward(&[0.7, q2, 0.0, q4, 0.0, q6, 0.0]);
    let expected = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.7) * Vector3::new(x, 0.0, z);
    assert!((turned.translation.vector - expected).norm() < 1e-12);
}

#[test]
fn random_postures_match_the_homogeneous_matrix_reference() {
    let arm = arm();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..1000 {
        let q = random_posture(&arm, &mut rng);
        let reference = reference_fk(&q);
        let pose = arm.forward(&q).to_homogeneous();
        assert!((pose - reference).amax() < 1e-12, "q = {q:?}");
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let arm = arm();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let h = 1e-6;
    for _ in 0..100 {
        let q = random_posture(&arm, &mut rng);
        let jacobian = arm.jacobian(&q);
        assert_eq!(jacobian.shape(), (6, 7));
        for i in 0..7 {
            let (mut plus, mut minus) = (q.clone(), q.clone());
            plus[i] += h;
            minus[i] -= h;
            let (p, m) = (arm.forward(&plus), arm.forward(&minus));
            let linear = (p.translation.vector - m.translation.vector) / (2.0 * h);
            // The angular velocity is the rotation vector of R(q + h) R(q − h)ᵀ per 2h.
            let angular = (p.rotation * m.rotation.inverse()).scaled_axis() / (2.0 * h);
            let column = jacobian.column(i);
            assert!(
                (column.fixed_rows::<3>(0) - linear).norm() < 1e-7,
                "linear {i}"
            );
            assert!(
                (column.fixed_rows::<3>(3) - angular).norm() < 1e-7,
                "angular {i}"
            );
        }
        // The angular rows are the joint axes in the root frame: unit vectors.
        for i in 0..7 {
            assert!((jacobian.fixed_view::<3, 1>(3, i).norm() - 1.0).abs() < 1e-12);
        }
    }
}

/// A two-joint URDF with a tilted origin (rpy), a fixed joint in the middle of the
/// chain and a non-unit axis: the loader must fold the fixed joint and normalise.
const BENT_ARM: &str = r#"<?xml version="1.0"?>
<robot name="bent">
  <link name="root"/> <link name="a"/> <link name="b"/> <link name="c"/>
  <link name="side_branch"/>
  <joint name="j1" type="revolute">
    <parent link="root"/> <child link="a"/>
    <origin xyz="0.1 0 0.2" rpy="0.3 -0.2 0.5"/>
    <axis xyz="0 0 2"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="bracket" type="fixed">
    <parent link="a"/> <child link="b"/>
    <origin xyz="0 0.3 0" rpy="0 0.4 0"/>
  </joint>
  <joint name="branch" type="fixed">
    <parent link="a"/> <child link="side_branch"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="b"/> <child link="c"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
    <axis xyz="1 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
</robot>"#;

#[test]
fn rpy_origins_fixed_joints_and_axes_follow_the_urdf_conventions() {
    let arm = Arm::from_urdf_str(BENT_ARM, "c").unwrap();
    assert_eq!(arm.joint_names(), ["j1", "j2"]);
    assert_eq!(arm.limits(), [(-1.0, 1.0), (-2.0, 2.0)]);
    assert_eq!(arm.root_link(), "root");
    // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), fixed axes.
    let rpy = |r: f64, p: f64, y: f64| -> Matrix3<f64> {
        let (rx, ry, rz) = (
            Rotation3::from_axis_angle(&Vector3::x_axis(), r),
            Rotation3::from_axis_angle(&Vector3::y_axis(), p),
            Rotation3::from_axis_angle(&Vector3::z_axis(), y),
        );
        (rz * ry * rx).into_inner()
    };
    let frame = |xyz: Vector3<f64>, rotation: Matrix3<f64>| -> Matrix4<f64> {
        let mut t = rotation.to_homogeneous();
        t.fixed_view_mut::<3, 1>(0, 3).copy_from(&xyz);
        t
    };
    let q = [0.4, -0.9];
    let axis2 = Vector3::new(1.0, 1.0, 0.0).normalize();
    let expected = frame(Vector3::new(0.1, 0.0, 0.2), rpy(0.3, -0.2, 0.5))
        * Rotation3::from_axis_angle(&Vector3::z_axis(), q[0]).to_homogeneous()
        * frame(Vector3::new(0.0, 0.3, 0.0), rpy(0.0, 0.4, 0.0))
        * frame(Vector3::new(0.0, 0.0, 0.25), Matrix3::identity())
        * Rotation3::new(axis2 * q[1]).to_homogeneous();
    assert!((arm.forward(&q).to_homogeneous() - expected).amax() < 1e-12);
    // A tip that is a fixed link beyond the last joint.
    let to_b = Arm::from_urdf_str(BENT_ARM, "b").unwrap();
    assert_eq!(to_b.n_joints(), 1);
}

#[test]
#[should_panic(expected = "joint vector has 6 values, the arm has 7 joints")]
fn forward_rejects_a_joint_vector_of_the_wrong_length() {
    arm().forward(&[0.0; 6]);
}
