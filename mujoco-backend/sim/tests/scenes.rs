//! The shipped scenes: every goal is reachable by the arm with its orientation, and the
//! teacher's demonstration of it, played through MuJoCo's servos, ends at the goal without
//! touching anything; a careless straight reach under the table is caught as contacts.

use gpdmp_sim::ik::HandKinematics;
use gpdmp_sim::pose::Pose;
use gpdmp_sim::rehearsal::{Rehearsal, rehearse, rehearse_intended};
use gpdmp_sim::scene::{self, Goal};
use gpdmp_sim::sim::ArmSim;
use gpdmp_sim::teacher::{GOAL_TOLERANCE, Teacher, TeacherError, TeacherSettings};
use nalgebra::Vector3;
use rand::SeedableRng;

fn setup(name: &str) -> (ArmSim, HandKinematics) {
    let sim = ArmSim::load(&scene::scene_path(name)).expect("scene loads");
    let start = sim.layout().start_posture(sim.model());
    let kinematics = HandKinematics::new(sim.model_handle(), sim.layout().clone(), start);
    (sim, kinematics)
}

/// The teacher's demonstration of `goal` from the scene's start, at the session's 100 Hz
/// control rate, held 0.3 s at the end.
fn rehearse_at_100_hz(
    sim: &mut ArmSim,
    teacher: &Teacher,
    kinematics: &mut HandKinematics,
    goal: &Goal,
    rng: &mut impl rand::Rng,
) -> Result<Rehearsal, TeacherError> {
    rehearse(sim, teacher, kinematics, goal, 0.01, 0.3, rng)
}

#[test]
fn scenes_have_their_goals_and_a_camera() {
    let expected = [("assembly", 10), ("table", 9), ("free", 0)];
    for (name, n) in expected {
        let (sim, _) = setup(name);
        assert_eq!(scene::goals(&sim).len(), n, "{name}");
        assert!(
            sim.model()
                .name_to_id(
                    mujoco_rs::prelude::MjtObjBase::mjOBJ_CAMERA,
                    scene::OVERVIEW_CAMERA
                )
                .is_some(),
            "{name} has no overview camera"
        );
    }
    let (sim, _) = setup("table");
    let names: Vec<String> = scene::goals(&sim).into_iter().map(|g| g.name).collect();
    assert_eq!(names.iter().filter(|n| n.starts_with("train_")).count(), 5);
    assert!(names.iter().any(|n| n == "test_far"));
}

#[test]
fn every_goal_is_demonstrated_to_within_a_millimetre_without_contact() {
    for name in ["assembly", "table"] {
        let (mut sim, mut kinematics) = setup(name);
        let teacher = Teacher::new(scene::obstacles(&sim), TeacherSettings::default());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for goal in scene::goals(&sim) {
            let r = rehearse_at_100_hz(&mut sim, &teacher, &mut kinematics, &goal, &mut rng)
                .unwrap_or_else(|e| panic!("{name}/{}: {e}", goal.name));
            assert!(
                r.metrics.final_position_error < 1e-3,
                "{name}/{}: {} m",
                goal.name,
                r.metrics.final_position_error
            );
            assert!(
                r.metrics.final_orientation_error < 0.01,
                "{name}/{}",
                goal.name
            );
            assert!(
                r.metrics.contacts.is_empty(),
                "{name}/{}: {:?}",
                goal.name,
                r.metrics.contacts
            );
        }
    }
}

/// The teacher's variability must not make a goal near the workspace's edge undemonstrable:
/// whatever the seed, the low pole block is demonstrated to the goal.
#[test]
fn the_low_pole_block_is_demonstrated_whatever_the_teachers_variability() {
    let (mut sim, mut kinematics) = setup("table");
    let teacher = Teacher::new(scene::obstacles(&sim), TeacherSettings::default());
    let goal = scene::goal(&scene::goals(&sim), "train_pole_1")
        .expect("the table scene has train_pole_1")
        .clone();
    for seed in 0..16 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let r = rehearse_at_100_hz(&mut sim, &teacher, &mut kinematics, &goal, &mut rng)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert!(
            r.metrics.final_position_error < 1e-3,
            "seed {seed}: {} m",
            r.metrics.final_position_error
        );
    }
}

/// A goal under the table top, reached pointing down: the straight way in from behind the
/// table goes through the table's back edge.
fn goal_under_the_table(start: &Pose) -> Goal {
    Goal {
        name: "under_table".into(),
        pose: Pose::new(Vector3::new(0.66, 0.0, 0.20), start.orientation),
    }
}

#[test]
fn a_straight_reach_under_the_table_is_reported_as_contacts_with_the_table() {
    let (mut sim, mut kinematics) = setup("table");
    let careless = Teacher::new(Vec::new(), TeacherSettings::default());
    let goal = goal_under_the_table(&sim.hand_pose());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let r = rehearse_at_100_hz(&mut sim, &careless, &mut kinematics, &goal, &mut rng).unwrap();
    assert!(!r.metrics.contacts.is_empty(), "no contact reported");
    let table = r
        .metrics
        .contacts
        .iter()
        .find(|c| c.obstacle.starts_with("table"))
        .unwrap_or_else(|| panic!("no contact with the table: {:?}", r.metrics.contacts));
    assert!(table.max_force > 1.0, "{table:?}");
    assert!(table.arm_body.starts_with("link_") || table.arm_body == "tool");
    assert!(table.first_time > 0.0 && table.last_time >= table.first_time);
    assert!(table.steps >= 1);
}

/// The table scene scaled about the hand's start by `s`, with the teacher scaled alike
/// (as the report's other task sizes are).
fn scaled_table(s: f64) -> (ArmSim, HandKinematics, Teacher) {
    let sim = ArmSim::load_scaled(&scene::scene_path("table"), s).expect("scene loads");
    let start = sim.layout().start_posture(sim.model());
    let kinematics = HandKinematics::new(sim.model_handle(), sim.layout().clone(), start);
    let home_z = sim.hand_pose().position.z;
    let teacher = Teacher::new(
        scene::obstacles(&sim),
        TeacherSettings::default().scaled(s, home_z),
    );
    (sim, kinematics, teacher)
}

/// At half the size the pole blocks sit close to the start, where the goal's
/// orientation turned early on the way needs the elbow beyond its limit: the teacher
/// turns the hand late instead, and every goal is demonstrated to the goal, the servos
/// following the turn (a turn crammed before the approach point left them 10 cm off
/// the path; at full size the largest deviation is under 5 cm).
#[test]
fn the_table_at_half_size_is_demonstrated_through_the_servos() {
    let (mut sim, mut kinematics, teacher) = scaled_table(0.5);
    for seed in [1, 2, 3] {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for goal in scene::goals(&sim) {
            let r = rehearse_at_100_hz(&mut sim, &teacher, &mut kinematics, &goal, &mut rng)
                .unwrap_or_else(|e| panic!("seed {seed}, {}: {e}", goal.name));
            assert!(
                r.metrics.final_position_error < 1e-3,
                "seed {seed}, {}: {} m",
                goal.name,
                r.metrics.final_position_error
            );
            assert!(
                r.metrics.path_deviation.max < 0.04,
                "seed {seed}, {}: {} m off the intended path",
                goal.name,
                r.metrics.path_deviation.max
            );
        }
    }
}

/// The ground truth at half size is the noise-free demonstration as the teacher makes it:
/// with the late turn where the usual one cannot be followed, so the servos keep the
/// hand on the intended path (the usual turn, followed as far as the arm goes, left
/// train_pole_1's recording 7.6 cm off it).
#[test]
fn the_noise_free_recordings_at_half_size_follow_the_intended_path() {
    let (mut sim, mut kinematics, teacher) = scaled_table(0.5);
    for goal in scene::goals(&sim) {
        let r = rehearse_intended(&mut sim, &teacher, &mut kinematics, &goal, 0.01, 0.3)
            .unwrap_or_else(|e| panic!("{}: {e}", goal.name));
        assert!(
            r.metrics.final_position_error < 1e-3 && r.metrics.path_deviation.max < 0.04,
            "{}: {} m at the end, {} m off the intended path",
            goal.name,
            r.metrics.final_position_error,
            r.metrics.path_deviation.max
        );
    }
}

/// At a third of the size the upper pole blocks' goal poses themselves are out of the
/// arm's reach (the elbow at its limit), whatever the teacher does: the error says so.
#[test]
fn at_a_third_of_the_size_the_upper_pole_blocks_are_beyond_the_elbow() {
    let (mut sim, mut kinematics, teacher) = scaled_table(0.3);
    let goals = scene::goals(&sim);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    for name in ["test_pole", "train_pole_2"] {
        let goal = scene::goal(&goals, name).expect("a pole goal").clone();
        let error = rehearse_at_100_hz(&mut sim, &teacher, &mut kinematics, &goal, &mut rng)
            .map(|r| r.metrics.final_position_error)
            .expect_err(name);
        let text = error.to_string();
        let TeacherError::Unreachable {
            joints_at_limit,
            goal_error_m,
            ..
        } = error
        else {
            panic!("{name}: {text}");
        };
        assert!(joints_at_limit.contains(&4), "{text}");
        assert!(goal_error_m > GOAL_TOLERANCE, "{text}");
        assert!(
            text.contains("the goal pose itself is out of the arm's reach"),
            "{text}"
        );
    }
}
