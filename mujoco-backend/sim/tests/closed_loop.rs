//! Closed-loop runs of GpDmp.fmu with the MuJoCo arm, through FMI as any tool would use it.
//! Needs the packaged FMU at target/fmu/GpDmp.fmu (the test command builds it first).

use std::path::PathBuf;

use gpdmp_sim::artefacts;
use gpdmp_sim::fmu::FmuError;
use gpdmp_sim::pose::Pose;
use gpdmp_sim::scene::{self, Goal};
use gpdmp_sim::session::{Session, SessionConfig, SessionError};
use nalgebra::Vector3;

fn fmu_path() -> PathBuf {
    artefacts::packaged_fmu(artefacts::GPDMP_FMU).unwrap_or_else(|e| panic!("{e}"))
}

fn session(scene_name: &str, config: SessionConfig) -> Session {
    Session::new(&scene::scene_path(scene_name), &fmu_path(), config).expect("session starts")
}

fn goal_at(name: &str, start: &Pose, x: f64, y: f64, z: f64) -> Goal {
    Goal {
        name: name.into(),
        pose: Pose::new(Vector3::new(x, y, z), start.orientation),
    }
}

#[test]
fn one_demonstration_taught_through_mujoco_lets_the_fmu_reach_a_nearby_goal_within_5_mm() {
    let mut s = session("free", SessionConfig::default());
    let start = s.hand_pose();
    let taught = s
        .teach(&goal_at("taught", &start, 0.45, 0.25, 0.25))
        .unwrap();
    assert_eq!(taught.n_demos, 1);
    assert!(taught.metrics.contacts.is_empty());
    // The servos follow a smooth 4 s demonstration within a few millimetres.
    assert!(
        taught.tracking_error_max < 5e-3,
        "{}",
        taught.tracking_error_max
    );
    s.return_to_start().unwrap();

    let nearby = goal_at("nearby", &start, 0.47, 0.22, 0.27);
    let attempt = s.attempt(&nearby).unwrap();
    assert!(
        attempt.confident,
        "u = {} vs {}",
        attempt.uncertainty, attempt.u_trig
    );
    assert!(attempt.uncertainty < attempt.u_trig);
    assert!(!attempt.requested_demo);
    let execution = attempt.execution.expect("the FMU executed");
    assert!(
        execution.metrics.final_position_error < 5e-3,
        "ended {:.1} mm from the goal",
        execution.metrics.final_position_error * 1e3
    );
    assert!(execution.metrics.contacts.is_empty());
    // It moved: the executed path starts at the start pose and is several seconds long.
    let first = execution.executed.poses[0].position;
    assert!((first - start.position).norm() < 5e-3);
    assert!(execution.executed.duration() > 2.0);
    // The hand followed the FMU's Cartesian reference.
    let reference_end = execution.reference.poses.last().unwrap().position;
    assert!((reference_end - nearby.pose.position).norm() < 5e-3);
}

#[test]
fn a_far_goal_is_requested_and_executed_once_it_has_been_demonstrated() {
    let mut s = session("free", SessionConfig::default());
    let start = s.hand_pose();
    s.teach(&goal_at("taught", &start, 0.45, 0.25, 0.25))
        .unwrap();
    s.return_to_start().unwrap();
    let far = goal_at("far", &start, 0.30, -0.45, 0.45);
    let before = s.evaluate(&far).unwrap();
    assert!(!before.confident && !before.executing && before.n_demos == 1);
    let attempt = s.attempt(&far).unwrap();
    assert!((attempt.uncertainty - before.uncertainty).abs() < 1e-9);
    assert!(
        !attempt.confident && attempt.requested_demo,
        "u = {}",
        attempt.uncertainty
    );
    assert!(attempt.uncertainty >= attempt.u_trig);
    assert!(attempt.execution.is_none());
    // Nothing moved while the robot asked for help.
    assert!((s.hand_pose().position - start.position).norm() < 2e-3);

    let answer = s.teach(&far).unwrap();
    assert_eq!(answer.n_demos, 2);
    s.return_to_start().unwrap();
    let again = s.attempt(&far).unwrap();
    assert!(
        again.confident,
        "u = {} after its demonstration",
        again.uncertainty
    );
    let execution = again.execution.expect("executed");
    assert!(execution.metrics.final_position_error < 5e-3);
}

/// The learner knows nothing about obstacles: a primitive taught by a careless teacher that
/// reaches under the table through its back edge is reproduced by the FMU, and both the
/// demonstration's and the execution's contacts with the table are detected and reported.
#[test]
fn a_run_into_a_goal_behind_the_table_reports_its_contacts() {
    // The table stops the hand short of the goal, so the goal is a few cm from the
    // demonstration's context; for this short reach (priors scaled with the task,
    // docs/design.md §2) that reads u ≈ 0.092 m. The test is about contacts, so
    // u_trig is generous.
    let config = SessionConfig {
        teacher_avoids_obstacles: false,
        parameters: vec![("u_trig".into(), "0.15".into())],
        ..SessionConfig::default()
    };
    let mut s = session("table", config);
    let start = s.hand_pose();
    let under_table = goal_at("under_table", &start, 0.66, 0.0, 0.20);
    let taught = s.teach(&under_table).unwrap();
    assert!(
        taught
            .metrics
            .contacts
            .iter()
            .any(|c| c.obstacle.starts_with("table")),
        "{:?}",
        taught.metrics.contacts
    );
    s.return_to_start().unwrap();
    let attempt = s.attempt(&under_table).unwrap();
    let execution = attempt.execution.unwrap_or_else(|| {
        panic!(
            "confident at its own demonstration: u = {}",
            attempt.uncertainty
        )
    });
    let table = execution
        .metrics
        .contacts
        .iter()
        .find(|c| c.obstacle.starts_with("table"))
        .unwrap_or_else(|| panic!("no table contact: {:?}", execution.metrics.contacts));
    assert!(table.max_force > 1.0);
    assert!(table.steps > 0);
    let began = execution.executed.times[0];
    // The contact clock (MuJoCo's time) and the session's sum their steps differently:
    // a contact that lasts to the very end may be a rounding later than the last sample.
    let ended = *execution.executed.times.last().unwrap();
    assert!(
        table.first_time >= began && table.last_time <= ended + 1e-9,
        "{table:?} began {began} ended {ended}"
    );
}

#[test]
fn a_goal_out_of_reach_is_recorded_and_the_session_goes_on() {
    let config = SessionConfig {
        parameters: vec![("u_trig".into(), "10".into())],
        ..SessionConfig::default()
    };
    let mut s = session("free", config);
    let start = s.hand_pose();
    s.teach(&goal_at("taught", &start, 0.45, 0.25, 0.25))
        .unwrap();
    s.return_to_start().unwrap();
    let attempt = s
        .attempt(&goal_at("far away", &start, 2.0, 0.0, 0.3))
        .unwrap();
    assert!(attempt.out_of_reach && attempt.execution.is_none());
    assert!((s.hand_pose().position - start.position).norm() < 2e-3);
    let attempt = s
        .attempt(&goal_at("nearby", &start, 0.47, 0.22, 0.27))
        .unwrap();
    assert!(!attempt.out_of_reach);
    assert!(attempt.execution.unwrap().metrics.final_position_error < 5e-3);
}

/// What the experiments rank requests by: the FMU's `candidate_u[k]` and `next_request`.
#[test]
fn candidates_are_ranked_by_the_fmu_after_each_demonstration() {
    let mut s = session("assembly", SessionConfig::default());
    let goals = s.goals().to_vec();
    let contexts: Vec<Vector3<f64>> = goals.iter().map(|g| g.pose.position).collect();
    s.learner().set_candidates(&contexts).unwrap();
    let ratchet = goals.iter().position(|g| g.name == "ratchet").unwrap();
    s.teach(&goals[ratchet]).unwrap();
    s.return_to_start().unwrap();
    let outputs = s.evaluate(&goals[ratchet]).unwrap();
    let u = s.learner().candidate_uncertainties(goals.len()).unwrap();
    assert_eq!(u.len(), 10);
    // The demonstrated object is the least uncertain; the policy asks for the most uncertain.
    let least = (0..u.len()).min_by(|&a, &b| u[a].total_cmp(&u[b])).unwrap();
    let most = (0..u.len()).max_by(|&a, &b| u[a].total_cmp(&u[b])).unwrap();
    assert_eq!(least, ratchet, "{u:?}");
    assert_eq!(outputs.next_request as usize, most + 1, "{u:?}");
    assert!(!outputs.all_confident);
    assert!((outputs.uncertainty - u[ratchet]).abs() < 1e-9);
}

#[test]
fn a_missing_fmu_is_a_clear_error() {
    let err = Session::new(
        &scene::scene_path("free"),
        std::path::Path::new("/nonexistent/GpDmp.fmu"),
        SessionConfig::default(),
    )
    .err()
    .expect("must fail");
    assert!(
        matches!(err, SessionError::Fmu(FmuError::Missing(_))),
        "{err}"
    );
    assert!(err.to_string().contains("package-fmu"));
}

#[test]
fn unknown_or_mistyped_parameters_are_refused_by_name() {
    let bad_name = SessionConfig {
        parameters: vec![("no_such_parameter".into(), "1".into())],
        ..SessionConfig::default()
    };
    let err = Session::new(&scene::scene_path("free"), &fmu_path(), bad_name)
        .err()
        .expect("must fail");
    assert!(err.to_string().contains("no_such_parameter"), "{err}");
    let bad_value = SessionConfig {
        parameters: vec![("u_trig".into(), "lots".into())],
        ..SessionConfig::default()
    };
    let err = Session::new(&scene::scene_path("free"), &fmu_path(), bad_value)
        .err()
        .expect("must fail");
    assert!(err.to_string().contains("u_trig"), "{err}");
}

/// The report's ground truth: what the FMU would record of the teacher's noise-free
/// demonstration. It lags the intended path by the servos' tracking error, ends at the
/// goal, is the same every time and leaves the session as it was.
#[test]
fn the_noise_free_recording_lags_the_intended_path_and_leaves_the_session_alone() {
    let mut with = session("table", SessionConfig::default());
    let mut without = session("table", SessionConfig::default());
    let goal = scene::goal(with.goals(), "test_table_1").unwrap().clone();
    let taught = scene::goal(with.goals(), "train_table_1").unwrap().clone();

    let recording = with.noise_free_recording(&goal).unwrap();
    let again = with.noise_free_recording(&goal).unwrap();
    assert_eq!(
        recording.positions().collect::<Vec<_>>(),
        again.positions().collect::<Vec<_>>()
    );
    let intended = with.intended_path(&goal).unwrap();
    // Sampled at the same instants from the same start: the gap is the servos' lag.
    let gaps: Vec<f64> = recording
        .positions()
        .zip(intended.positions())
        .map(|(r, i)| (r - i).norm())
        .collect();
    let largest = gaps.iter().copied().fold(0.0, f64::max);
    assert!(largest > 1e-3 && largest < 0.05, "largest gap {largest} m");
    assert!(gaps[0] < 1e-9, "both start at the start pose");
    let end = recording.poses.last().unwrap().position;
    assert!((end - goal.pose.position).norm() < 1e-3, "ended at {end:?}");
    // Held for the settle time after the teacher's last sample, as teaching holds.
    let settle = (SessionConfig::default().settle_time / with.config().control_period).round();
    assert_eq!(recording.len(), intended.len() + settle as usize);

    // The same demonstration and learner afterwards, with or without the recording.
    let a = with.teach(&taught).unwrap();
    let b = without.teach(&taught).unwrap();
    assert_eq!(
        a.measured.positions().collect::<Vec<_>>(),
        b.measured.positions().collect::<Vec<_>>()
    );
    assert_eq!(with.time(), without.time());
    with.return_to_start().unwrap();
    without.return_to_start().unwrap();
    let (ua, ub) = (
        with.evaluate(&goal).unwrap(),
        without.evaluate(&goal).unwrap(),
    );
    assert_eq!((ua.uncertainty, ua.n_demos), (ub.uncertainty, ub.n_demos));
}
