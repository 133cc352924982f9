//! The URDF the FMU ships (and computes its kinematics from) and the MJCF that MuJoCo
//! simulates describe the same arm: forward kinematics from the FMU's own code agrees with
//! MuJoCo's `hand` site on 1000 random joint vectors.

use std::path::Path;

use gpdmp_core::kinematics::Arm;
use gpdmp_sim::ik::HandKinematics;
use gpdmp_sim::scene;
use gpdmp_sim::sim::{ArmSim, JointVector, N_JOINTS};
use rand::{RngExt, SeedableRng};

#[test]
fn urdf_and_mjcf_forward_kinematics_agree_on_1000_random_postures() {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/arm/lwr.urdf");
    let arm = Arm::from_urdf_file(&urdf, "tool").expect("the shipped URDF parses");
    assert_eq!(arm.n_joints(), N_JOINTS);
    let sim = ArmSim::load(&scene::scene_path("free")).unwrap();
    let layout = sim.layout().clone();
    let mut mujoco = HandKinematics::new(sim.model_handle(), layout.clone(), [0.0; N_JOINTS]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2017);
    let (mut worst_position, mut worst_angle) = (0.0_f64, 0.0_f64);
    for _ in 0..1000 {
        let q: JointVector = std::array::from_fn(|i| {
            let [lo, hi] = layout.joint_range[i];
            lo + (hi - lo) * rng.random::<f64>()
        });
        let urdf_hand = arm.forward(&q);
        let mujoco_hand = mujoco.forward(&q);
        let position = (urdf_hand.translation.vector - mujoco_hand.position).norm();
        let angle = urdf_hand.rotation.angle_to(&mujoco_hand.orientation);
        worst_position = worst_position.max(position);
        worst_angle = worst_angle.max(angle);
    }
    eprintln!("worst disagreement: {worst_position:e} m, {worst_angle:e} rad");
    assert!(
        worst_position < 1e-9,
        "positions differ by up to {worst_position:e} m"
    );
    assert!(
        worst_angle < 1e-9,
        "orientations differ by up to {worst_angle:e} rad"
    );
}

#[test]
fn both_descriptions_have_the_same_joint_limits() {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/arm/lwr.urdf");
    let arm = Arm::from_urdf_file(&urdf, "tool").unwrap();
    let sim = ArmSim::load(&scene::scene_path("free")).unwrap();
    for (i, ((lo, hi), [mlo, mhi])) in arm
        .limits()
        .iter()
        .zip(sim.layout().joint_range)
        .enumerate()
    {
        assert!(
            (lo - mlo).abs() < 1e-12 && (hi - mhi).abs() < 1e-12,
            "joint {}",
            i + 1
        );
    }
}
