//! The experiment protocols driven by the synthetic learner: the bookkeeping of E1-E3
//! and of the calibration, independent of MuJoCo.

mod report_support;

use gpdmp_experiments::protocol::{
    AssemblySettings, ExperimentError, LoopRequest, ModelVariant, PairSource, run_assembly,
    run_contextual, run_coverage, run_held_out, run_sensitivity, with_first_repeated,
};
use gpdmp_experiments::report::calibration;
use gpdmp_experiments::report::data::{ExperimentPolicy, Target, Truth};
use report_support::{SyntheticLoop, U_TRIG, assembly_targets, intended, recorded};

fn settings(runs: usize) -> AssemblySettings {
    AssemblySettings {
        experiment: "E1".into(),
        u_trig: U_TRIG,
        policies: ExperimentPolicy::ALL.to_vec(),
        runs,
        max_requests: 10,
        runs_with_predictions: 1,
        runs_executed: 1,
        repeat_first: false,
    }
}

fn model() -> ModelVariant {
    ModelVariant {
        name: "synthetic".into(),
        parameters: Vec::new(),
    }
}

fn new_loop(request: LoopRequest) -> Result<SyntheticLoop, ExperimentError> {
    Ok(SyntheticLoop::new(
        request.policy,
        request.u_trig,
        request.seed,
    ))
}

#[test]
fn assembly_runs_follow_the_learners_requests_until_all_confident() {
    let targets = assembly_targets();
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let (result, pairs) = run_assembly(&new_loop, &targets, &settings(4), &model(), 5, &|_| {
        finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(finished.into_inner(), 16);
    assert_eq!(result.runs.len(), 16);
    for run in result.runs_of(ExperimentPolicy::MostUncertain) {
        assert!(run.all_confident, "run {} did not finish", run.run);
        assert!(run.requests() <= 10);
        assert_eq!(run.first, run.run % targets.len());
        assert_eq!(run.steps[0].requested, run.first);
        assert_eq!(run.requests_to_confident_targets(U_TRIG), 0);
        assert_eq!(run.demonstrations.len(), run.requests());
        let last = run.steps.last().unwrap();
        assert!(last.uncertainty.iter().all(|&u| u < U_TRIG));
    }
    // Predictions are kept for the first run only: after 1, 2 and the final request.
    for run in &result.runs {
        let kept: Vec<usize> = run
            .steps
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.predictions.is_empty())
            .map(|(k, _)| k)
            .collect();
        if run.run == 0 {
            assert_eq!(kept, vec![0, 1, run.requests() - 1]);
            assert_eq!(run.executions.len(), targets.len());
        } else {
            assert!(kept.is_empty());
            assert!(run.executions.is_empty());
        }
    }
    // Calibration pairs come from the most-uncertain runs, never from taught targets.
    let expected: usize = result
        .runs_of(ExperimentPolicy::MostUncertain)
        .map(|run| {
            (1..=run.requests())
                .map(|k| {
                    let mut taught: Vec<usize> =
                        run.steps[..k].iter().map(|s| s.requested).collect();
                    taught.sort_unstable();
                    taught.dedup();
                    targets.len() - taught.len()
                })
                .sum::<usize>()
        })
        .sum();
    assert_eq!(pairs.len(), expected);
    assert!(pairs.iter().all(|p| p.recorded_error.is_finite()
        && p.intended_error.is_finite()
        && p.uncertainty > 0.0));
}

#[test]
fn a_budget_stops_a_run_that_is_not_confident() {
    let targets = assembly_targets();
    let mut tight = settings(1);
    tight.max_requests = 2;
    tight.policies = vec![ExperimentPolicy::UniformRandom];
    let (result, _) = run_assembly(&new_loop, &targets, &tight, &model(), 1, &|_| {}).unwrap();
    let run = &result.runs[0];
    assert_eq!(run.requests(), 2);
    assert!(!run.all_confident);
}

#[test]
fn a_repeated_first_request_is_demonstrated_twice_and_counted() {
    let targets = assembly_targets();
    // The synthetic learner has no noise, so a repeated goal's u is not meaningful:
    // three requests test the bookkeeping.
    let once = AssemblySettings {
        max_requests: 3,
        ..settings(3)
    };
    let twice = AssemblySettings {
        repeat_first: true,
        ..once.clone()
    };
    let (plain, _) = run_assembly(&new_loop, &targets, &once, &model(), 5, &|_| {}).unwrap();
    let (repeated, _) = run_assembly(&new_loop, &targets, &twice, &model(), 5, &|_| {}).unwrap();
    for (plain, run) in plain.runs.iter().zip(&repeated.runs) {
        assert_eq!(run.steps[0].requested, run.first);
        assert_eq!(run.steps[1].requested, run.first, "run {}", run.run);
        assert_eq!(run.requests(), 3);
        assert_eq!(run.demonstrations.len(), 3);
        assert_ne!(plain.steps[1].requested, plain.first);
    }
    let names = |targets: &[Target]| targets.iter().map(|t| t.name.clone()).collect::<Vec<_>>();
    let e3 = vec![target("a", [0.5, 0.0, 0.3]), target("b", [0.4, 0.2, 0.3])];
    assert_eq!(
        names(&with_first_repeated(e3.clone(), true)),
        ["a", "a", "b"]
    );
    assert_eq!(names(&with_first_repeated(e3.clone(), false)), ["a", "b"]);
    assert!(with_first_repeated(Vec::new(), true).is_empty());
}

/// The synthetic scene's three screws (indices 7-9 of [`assembly_targets`]).
const SCREWS: [usize; 3] = [7, 8, 9];

#[test]
fn a_held_out_run_never_requests_the_held_out_targets_and_tracks_their_u() {
    let targets = assembly_targets();
    let opened = std::sync::Mutex::new(Vec::new());
    let recording_loop = |request: LoopRequest| {
        opened
            .lock()
            .unwrap()
            .push((request.experiment.to_owned(), request.policy, request.seed));
        new_loop(request)
    };
    let settings = settings(1);
    for run in [0, 3] {
        let held = run_held_out(
            &recording_loop,
            &targets,
            &SCREWS,
            &settings,
            &model(),
            4,
            run,
        )
        .unwrap();
        assert_eq!(held.held_out, SCREWS);
        assert_eq!(held.seed, 4);
        let steps = &held.run.steps;
        assert!(held.run.all_confident);
        // Candidate `run` of the seven non-screws starts the run.
        assert_eq!(held.run.first, run);
        assert_eq!(steps[0].requested, run);
        assert_eq!(held.run.demonstrations.len(), steps.len());
        for step in steps {
            assert!(!SCREWS.contains(&step.requested), "a screw was requested");
            assert_eq!(step.uncertainty.len(), targets.len());
        }
        // Without a demonstration of their own the screws start uncertain, and the
        // run stops once the seven candidates are confident, whatever the screws' u.
        for &screw in &SCREWS {
            assert!(steps[0].uncertainty[screw] >= U_TRIG);
        }
        let last = &steps.last().unwrap().uncertainty;
        assert!((0..7).all(|i| last[i] < U_TRIG), "{last:?}");
        // The u tracked is the learner's prediction for every target.
        let mut replay = SyntheticLoop::new(ExperimentPolicy::MostUncertain, U_TRIG, 4);
        for (demo, step) in held.run.demonstrations.iter().zip(steps) {
            replay.gp.add(demo.clone());
            for (target, &u) in targets.iter().zip(&step.uncertainty) {
                assert!((replay.gp.predict(&target.position).uncertainty - u).abs() < 1e-12);
            }
        }
    }
    let opened = opened.into_inner().unwrap();
    assert!(
        opened
            .iter()
            .all(|(experiment, policy, seed)| experiment == "E1-fig5"
                && *policy == ExperimentPolicy::MostUncertain
                && *seed == 4),
        "{opened:?}"
    );
}

#[test]
fn a_held_out_run_rejects_unknown_or_all_targets() {
    let targets = assembly_targets();
    let settings = settings(1);
    let unknown = run_held_out(&new_loop, &targets, &[10], &settings, &model(), 1, 0);
    assert!(matches!(
        unknown,
        Err(ExperimentError::HeldOutTarget {
            index: 10,
            count: 10
        })
    ));
    let all: Vec<usize> = (0..targets.len()).collect();
    let none_left = run_held_out(&new_loop, &targets, &all, &settings, &model(), 1, 0);
    assert!(matches!(none_left, Err(ExperimentError::NoTargets(_))));
}

#[test]
fn sensitivity_counts_requests_per_threshold() {
    let targets = assembly_targets();
    let (rows, pairs) = run_sensitivity(
        &new_loop,
        &targets,
        &settings(3),
        &[model()],
        &[0.06, 0.15],
        2,
        0.15,
        &|_| {},
    )
    .unwrap();
    assert_eq!(rows.len(), 2);
    assert!(!pairs.is_empty());
    assert!(pairs.iter().all(|p| p.confident == (p.uncertainty < 0.15)));
    let mean = |i: usize| rows[i].requests.iter().sum::<usize>() as f64 / 3.0;
    assert!(mean(0) > mean(1), "a lower threshold needs more requests");
}

fn target(name: &str, position: [f64; 3]) -> Target {
    Target {
        name: name.into(),
        position,
    }
}

#[test]
fn contextual_flags_the_far_block_and_executes_the_confident_ones() {
    let mut closed_loop = SyntheticLoop::new(ExperimentPolicy::MostUncertain, U_TRIG, 3);
    let training = [
        target("t1", [0.55, -0.2, 0.12]),
        target("t2", [0.7, 0.0, 0.12]),
        target("t3", [0.55, 0.2, 0.12]),
    ];
    let tests = [
        target("near", [0.6, 0.0, 0.12]),
        target("far", [0.3, -0.6, 0.5]),
    ];
    let (result, pairs) = run_contextual(
        &mut closed_loop,
        &training,
        &tests,
        Some(1),
        Vec::new(),
        U_TRIG,
        PairSource {
            experiment: "E2",
            model: "m",
            seed: 0,
            run: 0,
        },
    )
    .unwrap();
    assert_eq!(result.demonstrations.len(), 3);
    assert!(result.predictions[0].uncertainty < U_TRIG);
    assert!(result.predictions[1].uncertainty >= U_TRIG);
    assert_eq!(result.executions.len(), 1);
    assert_eq!(result.executions[0].target, "near");
    assert_eq!(pairs.len(), 2);
}

#[test]
fn calibration_pairs_compare_each_prediction_with_both_truths() {
    let mut closed_loop = SyntheticLoop::new(ExperimentPolicy::MostUncertain, U_TRIG, 3);
    let training = [
        target("t1", [0.55, -0.2, 0.12]),
        target("t2", [0.7, 0.0, 0.12]),
        target("t3", [0.55, 0.2, 0.12]),
    ];
    let tests = [
        target("near", [0.6, 0.0, 0.12]),
        target("between", [0.6, 0.1, 0.15]),
    ];
    let source = PairSource {
        experiment: "E2",
        model: "m",
        seed: 0,
        run: 0,
    };
    let (result, pairs) = run_contextual(
        &mut closed_loop,
        &training,
        &tests,
        None,
        Vec::new(),
        U_TRIG,
        source,
    )
    .unwrap();
    assert_eq!(pairs.len(), tests.len());
    for ((pair, test), prediction) in pairs.iter().zip(&tests).zip(&result.predictions) {
        assert_eq!(pair.target, test.name);
        let expected = |truth: &[[f64; 3]]| {
            let hits = calibration::interval_hits(
                &prediction.mean,
                &prediction.std,
                truth,
                prediction.interval_half_widths,
            )
            .unwrap();
            (
                calibration::trajectory_error(&prediction.mean, truth).unwrap(),
                hits,
            )
        };
        for (truth, path) in [
            (Truth::Recorded, recorded(test.position)),
            (Truth::Intended, intended(test.position)),
        ] {
            let errors = pair.against(truth);
            let (error, hits) = expected(&path);
            assert!((errors.error - error).abs() < 1e-12, "{truth:?}");
            assert_eq!(
                [errors.within_1sigma, errors.within_2sigma],
                hits.total,
                "{truth:?}"
            );
            if truth == Truth::Recorded {
                assert_eq!(pair.recorded_hits(), hits);
            }
        }
        // The synthetic robot's lag separates the truths, so each field above is told
        // apart from the other truth's.
        let (gap_mean, gap_max) =
            calibration::step_distances(&recorded(test.position), &intended(test.position))
                .unwrap();
        assert!(gap_mean > 1e-3, "{gap_mean}");
        assert!((pair.recording_gap_mean - gap_mean).abs() < 1e-12);
        assert!((pair.recording_gap_max - gap_max).abs() < 1e-12);
        assert_ne!(
            pair.against(Truth::Recorded),
            pair.against(Truth::Intended),
            "{pair:?}"
        );
    }
}

#[test]
fn coverage_executes_confident_goals_and_teaches_the_others() {
    let mut closed_loop = SyntheticLoop::new(ExperimentPolicy::MostUncertain, U_TRIG, 4);
    let initial: Vec<Target> = (0..3)
        .map(|k| target(&format!("i{k}"), [0.5 + 0.05 * k as f64, 0.0, 0.3]))
        .collect();
    let goals = [
        target("close", [0.55, 0.0, 0.3]),
        target("far", [0.4, 0.5, 0.1]),
        target("far again", [0.41, 0.5, 0.1]),
    ];
    let (result, pairs) = run_coverage(
        &mut closed_loop,
        &initial,
        &goals,
        U_TRIG,
        PairSource {
            experiment: "E3",
            model: "m",
            seed: 0,
            run: 0,
        },
    )
    .unwrap();
    let decisions: Vec<bool> = result.goals.iter().map(|g| g.requested).collect();
    // The second far goal is confident thanks to the demonstration of the first.
    assert_eq!(decisions, vec![false, true, false]);
    assert_eq!(result.executions.len(), 2);
    assert_eq!(closed_loop.gp.demos.len(), 4);
    assert_eq!(pairs.len(), 3);
    assert!(
        result
            .goals
            .iter()
            .all(|g| g.path.len() == report_support::N)
    );
}

#[test]
fn assembly_results_do_not_depend_on_the_thread_count() {
    let targets = assembly_targets();
    let with_threads = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run_assembly(&new_loop, &targets, &settings(6), &model(), 3, &|_| {}))
            .unwrap()
    };
    let (one, one_pairs) = with_threads(1);
    let (many, many_pairs) = with_threads(4);
    assert_eq!(one, many);
    assert_eq!(one_pairs, many_pairs);
    assert_eq!(one.runs.len(), 6 * ExperimentPolicy::ALL.len());
}
