//! Reduced runs of the three experiments in MuJoCo with `GpDmp.fmu` in the loop,
//! asserting on their outcomes. Needs `target/fmu/GpDmp.fmu` (the packaging step).

use std::path::{Path, PathBuf};

use gpdmp_cli::mujoco_loop::{MujocoLoop, scene_obstacles, scene_targets};
use gpdmp_experiments::protocol::{
    AssemblySettings, ExperimentError, LoopRequest, ModelVariant, PairSource, run_assembly,
    run_contextual, run_coverage,
};
use gpdmp_experiments::report::data::{ExperimentPolicy, Target};
use gpdmp_sim::artefacts;
use gpdmp_sim::scene::scene_path;
use gpdmp_sim::session::SessionConfig;

const U_TRIG: f64 = 0.09;

fn fmu() -> PathBuf {
    artefacts::packaged_fmu(artefacts::GPDMP_FMU).unwrap_or_else(|e| panic!("{e}"))
}

fn model() -> ModelVariant {
    ModelVariant {
        name: "FMU defaults".into(),
        parameters: Vec::new(),
    }
}

fn open(scene: &str, work: &Path, request: &LoopRequest) -> Result<MujocoLoop, ExperimentError> {
    MujocoLoop::new(
        &scene_path(scene),
        &fmu(),
        work,
        request,
        &SessionConfig::default(),
    )
    .map_err(|e| ExperimentError::Loop {
        during: format!("opening {scene}"),
        source: Box::new(e),
    })
}

fn request(model: &ModelVariant, seed: u64) -> LoopRequest<'_> {
    LoopRequest {
        experiment: "test",
        run: 0,
        policy: ExperimentPolicy::MostUncertain,
        seed,
        u_trig: U_TRIG,
        model,
    }
}

#[test]
fn most_uncertain_reaches_all_confident_within_ten_requests() {
    let work = tempfile::tempdir().unwrap();
    let model = model();
    let probe = open("assembly", work.path(), &request(&model, 1)).unwrap();
    let targets = scene_targets(probe.session());
    drop(probe);
    assert_eq!(targets.len(), 10, "the assembly scene has 10 objects");
    let settings = AssemblySettings {
        experiment: "E1".into(),
        u_trig: U_TRIG,
        policies: vec![ExperimentPolicy::MostUncertain],
        runs: 2,
        max_requests: 10,
        runs_with_predictions: 1,
        runs_executed: 1,
        repeat_first: false,
    };
    let new_loop = |r: LoopRequest| open("assembly", work.path(), &r);
    let (result, pairs) = run_assembly(&new_loop, &targets, &settings, &model, 1, &|_| {}).unwrap();
    for run in &result.runs {
        assert!(
            run.all_confident,
            "run {} not confident after {} requests",
            run.run,
            run.requests()
        );
        assert_eq!(run.requests_to_confident_targets(U_TRIG), 0);
        let last = run.steps.last().unwrap();
        assert!(last.uncertainty.iter().all(|&u| u < U_TRIG));
    }
    // The first run executed every object: the DMP reaches the goal (Sec. 3.2).
    let executions = &result.runs[0].executions;
    assert_eq!(executions.len(), targets.len());
    for e in executions {
        assert!(
            e.final_error_m < 0.02,
            "{}: final error {:.3} m",
            e.target,
            e.final_error_m
        );
    }
    assert!(!pairs.is_empty());
}

#[test]
fn the_far_table_block_is_flagged_and_confident_ones_are_executed() {
    let work = tempfile::tempdir().unwrap();
    let model = model();
    let mut closed_loop = open("table", work.path(), &request(&model, 1)).unwrap();
    let goals = scene_targets(closed_loop.session());
    let (training, tests): (Vec<Target>, Vec<Target>) = goals
        .into_iter()
        .partition(|t| t.name.starts_with("train_"));
    assert_eq!(training.len(), 5);
    let far = tests.iter().position(|t| t.name == "test_far");
    let obstacles = scene_obstacles(closed_loop.session());
    let (result, _) = run_contextual(
        &mut closed_loop,
        &training,
        &tests,
        far,
        obstacles,
        U_TRIG,
        PairSource {
            experiment: "E2",
            model: &model.name,
            seed: 0,
            run: 0,
        },
    )
    .unwrap();
    let far = far.expect("the table scene has test_far");
    assert!(
        result.predictions[far].uncertainty >= U_TRIG,
        "test_far u = {:.3}",
        result.predictions[far].uncertainty
    );
    let confident: Vec<&str> = result
        .tests
        .iter()
        .zip(&result.predictions)
        .filter(|(_, p)| p.uncertainty < U_TRIG)
        .map(|(t, _)| t.name.as_str())
        .collect();
    let executed: Vec<&str> = result
        .executions
        .iter()
        .map(|e| e.target.as_str())
        .collect();
    let u: Vec<f64> = result.predictions.iter().map(|p| p.uncertainty).collect();
    assert_eq!(executed, confident, "u of the tests: {u:?}");
}

#[test]
fn coverage_either_executes_or_requests_every_goal() {
    let work = tempfile::tempdir().unwrap();
    let model = model();
    let mut closed_loop = open("free", work.path(), &request(&model, 3)).unwrap();
    let target = |name: &str, position| Target {
        name: name.into(),
        position,
    };
    let initial = [
        target("i1", [0.45, -0.05, 0.35]),
        target("i2", [0.50, 0.05, 0.35]),
        target("i3", [0.48, 0.00, 0.40]),
    ];
    let goals = [
        target("near", [0.47, 0.0, 0.37]),
        target("far", [0.35, 0.40, 0.20]),
    ];
    let (result, pairs) = run_coverage(
        &mut closed_loop,
        &initial,
        &goals,
        U_TRIG,
        PairSource {
            experiment: "E3",
            model: &model.name,
            seed: 0,
            run: 0,
        },
    )
    .unwrap();
    assert!(
        !result.goals[0].requested,
        "a goal amid the demonstrations is confident"
    );
    assert!(
        result.goals[1].requested,
        "a goal far from them is requested"
    );
    assert_eq!(result.executions.len(), 1);
    assert!(result.executions[0].final_error_m < 0.02);
    assert_eq!(pairs.len(), 2);
}

/// A loop's noise-free recording is its session's, trimmed as the FMU trims, whichever
/// loop asks first (loops share one simulation per target and settings); a teacher of
/// another pace gets its own for the same target.
#[test]
fn noise_free_recordings_are_the_sessions_and_shared_only_between_equal_settings() {
    use gpdmp_experiments::protocol::ClosedLoop;
    use gpdmp_experiments::report::calibration::moving_part;
    use gpdmp_sim::teacher::TeacherSettings;

    let work = tempfile::tempdir().unwrap();
    let model = model();
    let faster = SessionConfig {
        teacher: TeacherSettings {
            duration: 3.0,
            ..TeacherSettings::default()
        },
        ..SessionConfig::default()
    };
    let mut fast = MujocoLoop::new(
        &scene_path("table"),
        &fmu(),
        work.path(),
        &request(&model, 3),
        &faster,
    )
    .unwrap();
    let mut first = open("table", work.path(), &request(&model, 1)).unwrap();
    let mut second = open("table", work.path(), &request(&model, 2)).unwrap();
    let target = scene_targets(first.session())
        .into_iter()
        .find(|t| t.name == "test_table_1")
        .unwrap();
    let direct = |closed_loop: &mut MujocoLoop, target: &Target| {
        let session = closed_loop.session_mut();
        let goal = gpdmp_sim::scene::goal(session.goals(), &target.name)
            .unwrap()
            .clone();
        let path: Vec<[f64; 3]> = session
            .noise_free_recording(&goal)
            .unwrap()
            .positions()
            .map(|p| [p.x, p.y, p.z])
            .collect();
        let trim_speed = session.learner().fmu().get_real("demo.trim_speed").unwrap();
        moving_part(&path, session.config().control_period, trim_speed)
    };
    let recording = first.noise_free_recording(&target).unwrap();
    assert_eq!(recording, direct(&mut first, &target));
    assert_eq!(second.noise_free_recording(&target).unwrap(), recording);
    let fast_recording = fast.noise_free_recording(&target).unwrap();
    assert_ne!(fast_recording.len(), recording.len());
    assert_eq!(fast_recording, direct(&mut fast, &target));
}
