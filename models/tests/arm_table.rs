//! The parameter table matches the LWR 4+ kinematics it is written from.

use gpdmp_models::arm::{ARM, Axis, HOME, N_JOINTS};

/// Height of joint `k`'s origin (1-based) at the zero posture, where the chain is straight.
fn joint_height(k: usize) -> f64 {
    ARM.links[..k].iter().map(|link| link.origin[2]).sum()
}

#[test]
fn distances_along_the_chain_are_the_lwr_ones() {
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(close(joint_height(2), 0.3105));
    assert!(close(joint_height(4) - joint_height(2), 0.40));
    assert!(close(joint_height(6) - joint_height(4), 0.39));
    // The flange is link_7's frame.
    assert!(close(joint_height(7) - joint_height(6), 0.078));
    for link in &ARM.links {
        assert_eq!(
            link.origin[..2],
            [0.0, 0.0],
            "{} is off the axis",
            link.body.name
        );
    }
}

#[test]
fn axes_alternate_and_limits_are_170_and_120_degrees() {
    for (i, link) in ARM.links.iter().enumerate() {
        let (axis, limit_deg) = if i % 2 == 0 {
            (Axis::Z, 170.0)
        } else {
            (Axis::Y, 120.0)
        };
        assert_eq!(link.joint.axis, axis, "{}", link.joint.name);
        assert!((link.joint.limit.to_degrees() - limit_deg).abs() < 1e-9);
        assert_eq!(link.joint.name, format!("joint_{}", i + 1));
        assert_eq!(link.body.name, format!("link_{}", i + 1));
    }
}

#[test]
fn masses_and_inertias_are_physical() {
    let moving: f64 = ARM.links.iter().map(|l| l.body.mass).sum::<f64>() + ARM.tool.body.mass;
    assert!((10.0..25.0).contains(&moving), "moving mass {moving} kg");
    for body in ARM
        .links
        .iter()
        .map(|l| &l.body)
        .chain([&ARM.base, &ARM.tool.body])
    {
        let [a, b, c] = body.principal_inertia();
        assert!(a > 0.0 && b > 0.0 && c > 0.0, "{}", body.name);
        // MuJoCo rejects principal moments that violate the triangle inequality.
        assert!(a + b >= c && b + c >= a && a + c >= b, "{}", body.name);
    }
}

#[test]
fn home_is_well_inside_the_limits_and_points_down() {
    assert_eq!(HOME.len(), N_JOINTS);
    for (q, link) in HOME.iter().zip(&ARM.links) {
        assert!(
            q.abs() < 0.75 * link.joint.limit,
            "{} = {q}",
            link.joint.name
        );
    }
    // With joints 1, 3, 5, 7 at zero the arm lies in the x-z plane and the tool's tilt
    // from vertical is the sum of the y-joint angles: pi means pointing straight down.
    let tilt = HOME[1] + HOME[3] + HOME[5];
    assert!((tilt - std::f64::consts::PI).abs() < 1e-12);
}

#[test]
fn servos_are_critically_damped_position_servos() {
    for link in &ARM.links {
        let j = &link.joint;
        let zeta = j.kv() / (2.0 * (j.kp() * j.servo_inertia).sqrt());
        assert!((zeta - 1.0).abs() < 1e-12, "{}", j.name);
        assert!(j.kp() > 0.0);
    }
}
