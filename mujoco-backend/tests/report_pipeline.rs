//! The report pipeline on realistic synthetic data: a small GP-per-time-step learner
//! (Eq. 1-5, shared hyperparameters) taught by a synthetic teacher produces data of
//! the same shape as the experiments, and the report is written from it.
//!
//! Set `GPDMP_REPORT_TEST_OUT=<dir>` to keep the report folder for inspection.

use std::path::Path;

use gpdmp_host::report::calibration::{resample, trajectory_error};
use gpdmp_host::report::data::{
    AssemblyResult, AssemblyRun, BoxObstacle, CalibrationPair, Contact, ContextualResult,
    CoverageGoal, CoverageResult, Execution, Point3, Policy, Prediction, ReportData, RequestStep,
    SensitivityRow, Setting, Target,
};
use gpdmp_host::report::{ReportOptions, write_report};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 100;
const U_TRIG: f64 = 0.09;
const HOME: Point3 = [0.35, 0.0, 0.75];

/// The teacher's noise-free path: minimum-jerk timing from home to the goal, with an
/// arc whose height depends on where the goal is.
fn intended(goal: Point3) -> Vec<Point3> {
    let lift = 0.08 + 0.25 * (goal[0] - 0.4).abs() + 0.15 * goal[1].abs();
    (0..N)
        .map(|n| {
            let s = n as f64 / (N - 1) as f64;
            let mj = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            let bump = (std::f64::consts::PI * s).sin();
            [
                HOME[0] + (goal[0] - HOME[0]) * mj,
                HOME[1] + (goal[1] - HOME[1]) * mj - 0.05 * bump * goal[1].signum(),
                HOME[2] + (goal[2] - HOME[2]) * mj + lift * bump,
            ]
        })
        .collect()
}

/// A demonstration: the intended path with a smooth human deviation.
fn demonstrate(goal: Point3, rng: &mut ChaCha8Rng) -> Vec<Point3> {
    let wobble: [f64; 3] = std::array::from_fn(|_| rng.random_range(-0.015..0.015));
    intended(goal)
        .into_iter()
        .enumerate()
        .map(|(n, p)| {
            let bump = (std::f64::consts::PI * n as f64 / (N - 1) as f64).sin();
            std::array::from_fn(|a| p[a] + wobble[a] * bump)
        })
        .collect()
}

/// A GP per time step and axis with shared SE hyperparameters (Eq. 1) and a prior
/// mean at the home position; the per-step amplitude grows along the movement.
struct Gp {
    contexts: Vec<Point3>,
    demos: Vec<Vec<Point3>>,
    length: f64,
    signal: f64,
}

impl Gp {
    fn kernel(&self, a: &Point3, b: &Point3) -> f64 {
        let d2: f64 = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum();
        (-0.5 * d2 / self.length.powi(2)).exp()
    }

    fn amplitude(&self, n: usize) -> f64 {
        self.signal * (0.15 + 0.85 * n as f64 / (N - 1) as f64)
    }

    fn predict(&self, x: &Point3) -> Prediction {
        let d = self.contexts.len();
        let (weights, var) = if d == 0 {
            (DVector::zeros(0), 1.0)
        } else {
            let k = DMatrix::from_fn(d, d, |i, j| {
                self.kernel(&self.contexts[i], &self.contexts[j]) + if i == j { 1e-4 } else { 0.0 }
            });
            let ks = DVector::from_fn(d, |i, _| self.kernel(&self.contexts[i], x));
            let chol = k.cholesky().expect("kernel is positive definite");
            let weights = chol.solve(&ks);
            let var = (1.0 - ks.dot(&weights)).max(0.0);
            (weights, var)
        };
        let mut mean = Vec::with_capacity(N);
        let mut std = Vec::with_capacity(N);
        for n in 0..N {
            mean.push(std::array::from_fn(|a| {
                HOME[a]
                    + (0..d)
                        .map(|i| weights[i] * (self.demos[i][n][a] - HOME[a]))
                        .sum::<f64>()
            }));
            let s = self.amplitude(n) * var.sqrt();
            std.push([s; 3]);
        }
        let uncertainty = std.iter().map(|s| s.iter().sum::<f64>()).sum::<f64>() / N as f64;
        Prediction {
            mean,
            std,
            uncertainty,
        }
    }

    fn add(&mut self, demo: Vec<Point3>) {
        self.contexts.push(*demo.last().unwrap());
        self.demos.push(demo);
    }
}

fn assembly_targets() -> Vec<Target> {
    let names = [
        ("upper plate", [0.55, -0.35, 0.55]),
        ("lower plate", [0.55, -0.35, 0.25]),
        ("ratchet", [0.45, 0.40, 0.15]),
        ("screwdriver", [0.60, 0.45, 0.15]),
        ("hex keys", [0.30, 0.45, 0.15]),
        ("pliers", [0.70, 0.25, 0.20]),
        ("wrench", [0.75, -0.05, 0.20]),
        ("left screw", [0.45, 0.15, 0.10]),
        ("middle screw", [0.55, 0.15, 0.10]),
        ("right screw", [0.65, 0.15, 0.10]),
    ];
    names
        .into_iter()
        .map(|(name, position)| Target {
            name: name.into(),
            position,
        })
        .collect()
}

fn execute(target: &Target, rng: &mut ChaCha8Rng, touch: Option<&str>) -> Execution {
    let intended_path = intended(target.position);
    let executed: Vec<Point3> = intended_path
        .iter()
        .map(|p| std::array::from_fn(|a| p[a] + rng.random_range(-0.004..0.004)))
        .collect();
    Execution {
        target: target.name.clone(),
        goal: target.position,
        final_error_m: rng.random_range(0.001..0.004),
        path_deviation_m: rng.random_range(0.005..0.03),
        executed,
        intended: intended_path,
        contacts: touch
            .map(|obstacle| Contact {
                arm_body: "link6".into(),
                obstacle: obstacle.into(),
                time_s: 2.1,
                normal_force_n: 14.5,
            })
            .into_iter()
            .collect(),
    }
}

fn assembly_run(
    targets: &[Target],
    policy: Policy,
    first: usize,
    u_trig: f64,
    signal: f64,
    rng: &mut ChaCha8Rng,
) -> AssemblyRun {
    let mut gp = Gp {
        contexts: Vec::new(),
        demos: Vec::new(),
        length: 0.3,
        signal,
    };
    let mut steps: Vec<RequestStep> = Vec::new();
    let mut request = first;
    loop {
        gp.add(demonstrate(targets[request].position, rng));
        let predictions: Vec<Prediction> =
            targets.iter().map(|t| gp.predict(&t.position)).collect();
        let uncertainty: Vec<f64> = predictions.iter().map(|p| p.uncertainty).collect();
        let all_confident = uncertainty.iter().all(|&u| u < u_trig);
        steps.push(RequestStep {
            requested: request,
            uncertainty: uncertainty.clone(),
            predictions: if steps.len() < 2 || all_confident {
                predictions
            } else {
                Vec::new()
            },
        });
        if all_confident || steps.len() == 15 {
            let executions = targets.iter().map(|t| execute(t, rng, None)).collect();
            return AssemblyRun {
                policy,
                run: first,
                first,
                all_confident,
                demonstrations: gp.demos.clone(),
                steps,
                executions,
            };
        }
        let uncertain: Vec<usize> = (0..targets.len())
            .filter(|&i| uncertainty[i] >= u_trig)
            .collect();
        request = match policy {
            Policy::MostUncertain => uncertain
                .iter()
                .copied()
                .max_by(|&a, &b| uncertainty[a].total_cmp(&uncertainty[b]))
                .unwrap(),
            Policy::UniformRandom => rng.random_range(0..targets.len()),
            Policy::ExpectedReduction => *uncertain
                .iter()
                .min_by(|&&a, &&b| {
                    let total = |c: usize| {
                        let mut trial = Gp {
                            contexts: gp.contexts.clone(),
                            demos: gp.demos.clone(),
                            length: gp.length,
                            signal: gp.signal,
                        };
                        trial.add(intended(targets[c].position));
                        targets
                            .iter()
                            .map(|t| trial.predict(&t.position).uncertainty)
                            .sum::<f64>()
                    };
                    total(a).total_cmp(&total(b))
                })
                .unwrap(),
        };
    }
}

fn synthetic_report() -> ReportData {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let targets = assembly_targets();
    let mut runs = Vec::new();
    for policy in Policy::ALL {
        for first in 0..targets.len() {
            runs.push(assembly_run(
                &targets, policy, first, U_TRIG, 0.25, &mut rng,
            ));
        }
    }
    let mut calibration = Vec::new();
    for (model, signal) in [("paper recipe", 0.12), ("improved", 0.25)] {
        for first in 0..targets.len() {
            let run = assembly_run(
                &targets,
                Policy::MostUncertain,
                first,
                U_TRIG,
                signal,
                &mut rng,
            );
            for (step, gp_demos) in run.steps.iter().zip(1..) {
                let gp = Gp {
                    contexts: run.demonstrations[..gp_demos]
                        .iter()
                        .map(|d| *d.last().unwrap())
                        .collect(),
                    demos: run.demonstrations[..gp_demos].to_vec(),
                    length: 0.3,
                    signal,
                };
                for (index, target) in targets.iter().enumerate() {
                    if index == step.requested {
                        continue;
                    }
                    let prediction = gp.predict(&target.position);
                    let truth = resample(&intended(target.position), N).unwrap();
                    calibration.push(CalibrationPair {
                        experiment: "E1".into(),
                        model: model.into(),
                        uncertainty: prediction.uncertainty,
                        true_error: trajectory_error(&prediction.mean, &truth).unwrap(),
                        confident: prediction.uncertainty < U_TRIG,
                    });
                }
            }
        }
    }
    let sensitivity = [0.06, 0.09, 0.12]
        .into_iter()
        .map(|u_trig| {
            let runs: Vec<AssemblyRun> = (0..targets.len())
                .map(|first| {
                    assembly_run(
                        &targets,
                        Policy::MostUncertain,
                        first,
                        u_trig,
                        0.25,
                        &mut rng,
                    )
                })
                .collect();
            SensitivityRow {
                model: "improved".into(),
                u_trig,
                policy: Policy::MostUncertain,
                requests: runs.iter().map(AssemblyRun::requests).collect(),
                runs_all_confident: runs.iter().filter(|r| r.all_confident).count(),
            }
        })
        .collect();

    let training: Vec<Target> = [
        ("table block 1", [0.55, -0.20, 0.12]),
        ("table block 2", [0.70, 0.00, 0.12]),
        ("table block 3", [0.55, 0.20, 0.12]),
        ("pole block 1", [0.95, -0.10, 0.45]),
        ("pole block 2", [0.95, 0.10, 0.45]),
    ]
    .into_iter()
    .map(|(name, position)| Target {
        name: name.into(),
        position,
    })
    .collect();
    let tests: Vec<Target> = [
        ("test table block", [0.62, 0.10, 0.12]),
        ("test pole block", [0.95, 0.00, 0.55]),
        ("far block", [0.35, -0.55, 0.40]),
    ]
    .into_iter()
    .map(|(name, position)| Target {
        name: name.into(),
        position,
    })
    .collect();
    let mut gp = Gp {
        contexts: Vec::new(),
        demos: Vec::new(),
        length: 0.3,
        signal: 0.25,
    };
    let demonstrations: Vec<Vec<Point3>> = training
        .iter()
        .map(|t| demonstrate(t.position, &mut rng))
        .collect();
    for demo in &demonstrations {
        gp.add(demo.clone());
    }
    let predictions: Vec<Prediction> = tests.iter().map(|t| gp.predict(&t.position)).collect();
    let contextual = ContextualResult {
        u_trig: U_TRIG,
        obstacles: vec![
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
        ],
        executions: tests
            .iter()
            .zip(&predictions)
            .filter(|(_, p)| p.uncertainty < U_TRIG)
            .enumerate()
            .map(|(i, (t, _))| execute(t, &mut rng, (i == 1).then_some("table")))
            .collect(),
        training,
        demonstrations,
        tests,
        predictions,
        far_test: Some(2),
    };

    let mut gp = Gp {
        contexts: Vec::new(),
        demos: Vec::new(),
        length: 0.3,
        signal: 0.25,
    };
    let initial: Vec<Vec<Point3>> = (0..6)
        .map(|k| {
            let goal = [
                0.45 + 0.05 * f64::from(k % 3),
                -0.1 + 0.1 * f64::from(k / 3),
                0.35,
            ];
            demonstrate(goal, &mut rng)
        })
        .collect();
    for demo in &initial {
        gp.add(demo.clone());
    }
    let mut goals = Vec::new();
    for _ in 0..18 {
        let goal: Point3 = [
            rng.random_range(0.3..0.8),
            rng.random_range(-0.5..0.5),
            rng.random_range(0.1..0.6),
        ];
        let prediction = gp.predict(&goal);
        let requested = prediction.uncertainty >= U_TRIG;
        let path = if requested {
            let demo = demonstrate(goal, &mut rng);
            gp.add(demo.clone());
            demo
        } else {
            prediction.mean
        };
        goals.push(CoverageGoal {
            goal,
            uncertainty: prediction.uncertainty,
            requested,
            path,
        });
    }
    let coverage = CoverageResult {
        u_trig: U_TRIG,
        initial,
        executions: goals
            .iter()
            .filter(|g| !g.requested)
            .map(|g| {
                let target = Target {
                    name: "goal".into(),
                    position: g.goal,
                };
                execute(&target, &mut rng, None)
            })
            .collect(),
        goals,
    };

    ReportData {
        command: "gpdmp report --seed 11".into(),
        seed: 11,
        u_trig: U_TRIG,
        settings: vec![Setting {
            name: "hyperparameters".into(),
            value: "shared SE, fixed".into(),
        }],
        elapsed_s: 1.5,
        assembly: Some(AssemblyResult {
            targets,
            u_trig: U_TRIG,
            max_requests: 15,
            runs,
        }),
        contextual: Some(contextual),
        coverage: Some(coverage),
        calibration,
        sensitivity,
        renders: Vec::new(),
    }
}

fn options() -> ReportOptions {
    ReportOptions {
        fig4_run: Some((Policy::MostUncertain, 1)),
        fig5_targets: vec![7, 8, 9],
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
        "fig6c_expected_reduction",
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
    assert_eq!(runs, 30);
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
        "is the uncertainty honest?",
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
fn the_synthetic_learner_behaves_like_the_paper() {
    // Guards the realism of the data the figures are checked on.
    let data = synthetic_report();
    let assembly = data.assembly.unwrap();
    for run in assembly.runs_of(Policy::MostUncertain) {
        assert!(run.all_confident, "run {} did not finish", run.run);
        assert_eq!(run.requests_to_confident_targets(U_TRIG), 0);
        assert!(run.steps[0].uncertainty.iter().any(|&u| u >= U_TRIG));
    }
    let contextual = data.contextual.unwrap();
    assert!(contextual.predictions[2].uncertainty >= U_TRIG);
}
