//! The report pipeline on realistic synthetic data: the experiment protocols driven by
//! a small GP-per-time-step learner and a synthetic teacher (tests/report_support)
//! produce data of the same shape as the closed-loop runs, and the report is written
//! from it.
//!
//! Set `GPDMP_REPORT_TEST_OUT=<dir>` to keep the report folder for inspection.

use std::path::Path;

mod report_support;

use gpdmp_experiments::protocol::{
    AssemblySettings, ExperimentError, LoopRequest, ModelVariant, PairSource, run_assembly,
    run_contextual, run_coverage, run_held_out, run_sensitivity,
};
use gpdmp_experiments::report::data::{
    AssemblyRun, BoxObstacle, ExperimentPolicy, Point3, ReportData, Setting, Target,
};
use gpdmp_experiments::report::{ReportOptions, write_report};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use report_support::{SyntheticLoop, U_TRIG, assembly_targets};

fn new_loop(request: LoopRequest) -> Result<SyntheticLoop, ExperimentError> {
    let mut closed_loop = SyntheticLoop::new(request.policy, request.u_trig, request.seed);
    for (name, value) in &request.model.parameters {
        if name == "gp.signal_std" {
            closed_loop.gp.signal = value.parse().unwrap();
        }
    }
    Ok(closed_loop)
}

fn variant(name: &str, signal: f64) -> ModelVariant {
    ModelVariant {
        name: name.into(),
        parameters: vec![("gp.signal_std".into(), signal.to_string())],
    }
}

fn target(name: &str, position: Point3) -> Target {
    Target {
        name: name.into(),
        position,
    }
}

/// All three experiments, the calibration and the sensitivity, on the synthetic loop.
fn synthetic_report() -> ReportData {
    let targets = assembly_targets();
    let improved = variant("improved", 0.25);
    let settings = AssemblySettings {
        experiment: "E1".into(),
        u_trig: U_TRIG,
        policies: ExperimentPolicy::ALL.to_vec(),
        runs: 10,
        max_requests: 15,
        runs_with_predictions: 2,
        runs_executed: 1,
        repeat_first: false,
    };
    let (mut assembly, mut calibration) =
        run_assembly(&new_loop, &targets, &settings, &improved, 11, &|_| {}).unwrap();
    assembly.held_out =
        Some(run_held_out(&new_loop, &targets, &SCREWS, &settings, &improved, 11, 0).unwrap());
    let paper_only = AssemblySettings {
        policies: vec![ExperimentPolicy::MostUncertain],
        runs_with_predictions: 0,
        runs_executed: 0,
        repeat_first: false,
        ..settings.clone()
    };
    let (_, paper_pairs) = run_assembly(
        &new_loop,
        &targets,
        &paper_only,
        &variant("paper recipe", 0.12),
        11,
        &|_| {},
    )
    .unwrap();
    calibration.extend(paper_pairs);
    let (sensitivity, _) = run_sensitivity(
        &new_loop,
        &targets,
        &settings,
        std::slice::from_ref(&improved),
        &[0.06, 0.09, 0.12],
        11,
        U_TRIG,
        &|_| {},
    )
    .unwrap();

    let training = [
        target("table block 1", [0.55, -0.20, 0.12]),
        target("table block 2", [0.70, 0.00, 0.12]),
        target("table block 3", [0.55, 0.20, 0.12]),
        target("pole block 1", [0.95, -0.10, 0.45]),
        target("pole block 2", [0.95, 0.10, 0.45]),
    ];
    let tests = [
        target("test table block", [0.62, 0.10, 0.12]),
        target("test pole block", [0.95, 0.00, 0.55]),
        target("far block", [0.35, -0.55, 0.40]),
    ];
    let obstacles = vec![
        BoxObstacle {
            name: "table".into(),
            center: [0.62, 0.0, 0.05],
            half_size: [0.2, 0.4, 0.05],
        },
        BoxObstacle {
            name: "pole".into(),
            center: [0.95, 0.0, 0.25],
            half_size: [0.03, 0.03, 0.25],
        },
    ];
    let mut closed_loop = SyntheticLoop::new(ExperimentPolicy::MostUncertain, U_TRIG, 12);
    let (contextual, pairs) = run_contextual(
        &mut closed_loop,
        &training,
        &tests,
        Some(2),
        obstacles,
        U_TRIG,
        PairSource {
            experiment: "E2",
            model: "improved",
            seed: 0,
            run: 0,
        },
    )
    .unwrap();
    calibration.extend(pairs);

    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let initial: Vec<Target> = (0..6)
        .map(|k| {
            let goal = [
                0.45 + 0.05 * f64::from(k % 3),
                -0.1 + 0.1 * f64::from(k / 3),
                0.35,
            ];
            target(&format!("initial {k}"), goal)
        })
        .collect();
    let goals: Vec<Target> = (0..18)
        .map(|k| {
            let goal = [
                rng.random_range(0.3..0.8),
                rng.random_range(-0.5..0.5),
                rng.random_range(0.1..0.6),
            ];
            target(&format!("goal {k}"), goal)
        })
        .collect();
    let mut closed_loop = SyntheticLoop::new(ExperimentPolicy::MostUncertain, U_TRIG, 14);
    let (coverage, pairs) = run_coverage(
        &mut closed_loop,
        &initial,
        &goals,
        U_TRIG,
        PairSource {
            experiment: "E3",
            model: "improved",
            seed: 0,
            run: 0,
        },
    )
    .unwrap();
    calibration.extend(pairs);

    ReportData {
        command: "gpdmp report --seed 11".into(),
        seed: 11,
        u_trig: U_TRIG,
        settings: vec![Setting {
            name: "hyperparameters".into(),
            value: "shared SE, fixed".into(),
        }],
        elapsed_s: 1.5,
        assembly: Some(assembly),
        contextual: Some(contextual),
        coverage: Some(coverage),
        calibration,
        seed_outcomes: Vec::new(),
        sensitivity,
        renders: Vec::new(),
        conditions: Vec::new(),
    }
}

/// The three screws of [`assembly_targets`].
const SCREWS: [usize; 3] = [7, 8, 9];

fn options() -> ReportOptions {
    ReportOptions {
        fig4_run: Some((ExperimentPolicy::MostUncertain, 1)),
        fig5_targets: SCREWS.to_vec(),
        calibration_bins: 6,
    }
}

/// A PNG is not blank when many pixels differ from the white background.
fn assert_png_has_content(path: &Path) {
    let image = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let rgb = image.to_rgb8();
    let inked = rgb.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    let share = inked as f64 / (rgb.width() * rgb.height()) as f64;
    assert!(
        share > 0.02,
        "{} is nearly blank ({share:.4} inked)",
        path.display()
    );
}

#[test]
fn writes_every_figure_data_file_and_the_markdown() {
    let data = synthetic_report();
    let kept = std::env::var_os("GPDMP_REPORT_TEST_OUT");
    let temp = tempfile::tempdir().unwrap();
    let dir = kept.as_deref().map(Path::new).unwrap_or(temp.path());
    std::fs::create_dir_all(dir).unwrap();
    let files = write_report(dir, &data, &options()).unwrap();

    let stems = [
        "fig4_predictions",
        "fig5_screws_uncertainty",
        "fig6a_most_uncertain",
        "fig6b_uniform_random",
        "fig6c_uniform_random_uncertain",
        "fig6d_expected_reduction",
        "fig7_contextual",
        "fig8_coverage",
        "calibration",
    ];
    for stem in stems {
        for extension in ["svg", "png"] {
            let name = format!("{stem}.{extension}");
            assert!(
                files.figures.iter().any(|f| f.as_os_str() == name.as_str()),
                "{name} missing from {:?}",
                files.figures
            );
        }
        assert_png_has_content(&dir.join(format!("{stem}.png")));
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<text"), "{stem}.svg has no text");
    }

    // serde_json may round the last bit of an f64, so compare shapes and values.
    let back: ReportData =
        serde_json::from_str(&std::fs::read_to_string(dir.join("data.json")).unwrap()).unwrap();
    let (ours, theirs) = (
        data.assembly.as_ref().unwrap(),
        back.assembly.as_ref().unwrap(),
    );
    assert_eq!(ours.runs.len(), theirs.runs.len());
    for (a, b) in ours.runs.iter().zip(&theirs.runs) {
        assert_eq!(a.steps.len(), b.steps.len());
        let last = |r: &AssemblyRun| r.steps.last().unwrap().uncertainty.clone();
        for (u, v) in last(a).iter().zip(last(b)) {
            assert!((u - v).abs() <= 1e-12 * u.abs().max(1.0));
        }
    }
    assert_eq!(back.calibration.len(), data.calibration.len());
    assert_eq!(back.coverage.unwrap().goals.len(), 18);

    let runs = csv::Reader::from_path(dir.join("e1_runs.csv"))
        .unwrap()
        .records()
        .count();
    assert_eq!(runs, 40);
    let uncertainty_rows = csv::Reader::from_path(dir.join("e1_uncertainty.csv"))
        .unwrap()
        .records()
        .count();
    let expected: usize = data
        .assembly
        .as_ref()
        .unwrap()
        .runs
        .iter()
        .map(|r| r.steps.len() * 10)
        .sum();
    assert_eq!(uncertainty_rows, expected);
    let goals = csv::Reader::from_path(dir.join("e3_goals.csv"))
        .unwrap()
        .records()
        .count();
    assert_eq!(goals, 18);

    let md = std::fs::read_to_string(dir.join(&files.markdown)).unwrap();
    for needle in [
        "## E1",
        "## E2",
        "## E3",
        "| demonstrations requested | 7 |",
        "| hull volume, generalised (m³) | 0.303 |",
        "seed: 11",
        "![Fig. 4",
        "(fig8_coverage.png)",
        "[calibration.csv](calibration.csv)",
        "Is the uncertainty honest? The headline",
        "| coverage 1σ | coverage 2σ |",
        "sensitivity of the request counts",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle:?}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert!(
        summary["coverage_volumes"]["generalised_m3"]
            .as_f64()
            .unwrap()
            > 0.0
    );
}

#[test]
fn fig5_is_drawn_from_the_held_out_run_when_every_run_demonstrated_a_screw() {
    let mut data = synthetic_report();
    let assembly = data.assembly.as_mut().unwrap();
    let touches_a_screw =
        |run: &AssemblyRun| run.steps.iter().any(|s| SCREWS.contains(&s.requested));
    assembly
        .runs
        .retain(|r| r.policy != ExperimentPolicy::MostUncertain || touches_a_screw(r));
    assert!(assembly.runs_of(ExperimentPolicy::MostUncertain).count() > 0);
    let held = assembly.held_out.clone().unwrap();
    assert!(!touches_a_screw(&held.run));
    let temp = tempfile::tempdir().unwrap();
    let files = write_report(temp.path(), &data, &options()).unwrap();
    assert!(
        files
            .figures
            .iter()
            .any(|f| f.as_os_str() == "fig5_screws_uncertainty.png")
    );
    assert_png_has_content(&temp.path().join("fig5_screws_uncertainty.png"));
    let svg = std::fs::read_to_string(temp.path().join("fig5_screws_uncertainty.svg")).unwrap();
    assert!(svg.contains("held out of the candidates"), "{svg}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(temp.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["fig5_run"]["source"], "HeldOut");
    let back: ReportData =
        serde_json::from_str(&std::fs::read_to_string(temp.path().join("data.json")).unwrap())
            .unwrap();
    let back = back.assembly.unwrap().held_out.unwrap();
    assert_eq!(back.held_out, SCREWS);
    assert_eq!(back.run.steps.len(), held.run.steps.len());
    let md = std::fs::read_to_string(temp.path().join(&files.markdown)).unwrap();
    assert!(
        md.contains("so Fig. 5 is drawn from a dedicated run"),
        "{md}"
    );
    // Every screw's crossing is stated, from the run's own u.
    for &screw in &SCREWS {
        let name = &data.assembly.as_ref().unwrap().targets[screw].name;
        let below = held.run.below_threshold(screw, U_TRIG);
        let stated = match below.first_below {
            Some(k) => format!("{name} fell below u_trig after request {k}"),
            None => format!("{name} never fell below u_trig"),
        };
        assert!(md.contains(&stated), "{stated:?} not in the report");
    }
}

#[test]
fn the_synthetic_learner_behaves_like_the_paper() {
    // Guards the realism of the data the figures are checked on.
    let data = synthetic_report();
    let assembly = data.assembly.unwrap();
    for run in assembly.runs_of(ExperimentPolicy::MostUncertain) {
        assert!(run.all_confident, "run {} did not finish", run.run);
        assert_eq!(run.requests_to_confident_targets(U_TRIG), 0);
        assert!(run.steps[0].uncertainty.iter().any(|&u| u >= U_TRIG));
    }
    let contextual = data.contextual.unwrap();
    assert!(contextual.predictions[2].uncertainty >= U_TRIG);
}
