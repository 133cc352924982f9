//! Cross-check of the GP against the independent numpy implementation in
//! `tests/reference/gp_reference.py` (run with the project venv's Python): same
//! demonstrations and hyperparameters must give the same means, standard deviations,
//! Eq. 5 uncertainties and expected totals to 1e-9, and the fitted hyperparameters
//! must be the maximum of the reference's own MAP objective within the fit's bounds.

use std::path::PathBuf;
use std::process::Command;

use gpdmp_core::demonstration::{Demonstration, MIN_PATH_LENGTH};
use gpdmp_core::gp::{
    AMPLITUDE_FLOOR, AmplitudeTreatment, BRIDGE_END_SHARE, BRIDGE_PEAK_PER_REACH, GpSettings,
    Hyperparameters, MARGINAL_PRIOR_DOF, MARGINAL_PRIOR_STD, MAX_LENGTH_PER_RANGE, NoiseSharing,
    PRIOR_LOG_STD, TrajectoryGp,
};
use gpdmp_core::policy::expected_totals;
use nalgebra::{UnitQuaternion, Vector3};
use serde_json::{Value, json};

const TOLERANCE: f64 = 1e-9;

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Reaches from around a home position with goal-dependent detours and a little
/// teacher variability.
fn demonstrations(d: usize, n: usize) -> Vec<Demonstration> {
    (0..d)
        .map(|i| {
            let f = i as f64;
            let start = Vector3::new(0.3 + 0.004 * (f * 1.7).sin(), 0.003 * (f * 2.3).cos(), 0.4);
            let goal = Vector3::new(
                0.45 + 0.25 * (f * 0.9).cos(),
                0.4 * (f * 1.3).sin(),
                0.1 + 0.15 * (f * 0.5).cos(),
            );
            let positions = (0..n)
                .map(|k| {
                    let s = k as f64 / (n - 1) as f64;
                    let progress = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
                    let lift = 0.1 + 0.1 * goal.y + 0.005 * (f * 3.1).sin();
                    start
                        + (goal - start) * progress
                        + Vector3::new(0.0, 0.02 * (f * 0.7).sin(), lift)
                            * (std::f64::consts::PI * s).sin()
                })
                .collect();
            Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap()
        })
        .collect()
}

fn queries() -> Vec<Vector3<f64>> {
    vec![
        Vector3::new(0.55, 0.1, 0.15),
        Vector3::new(0.7, -0.3, 0.25),
        Vector3::new(0.3, 0.4, 0.0),
        Vector3::new(1.2, 0.9, -0.4),
        Vector3::new(0.45, 0.0, 0.2),
    ]
}

fn as_json(v: &[Vector3<f64>]) -> Value {
    Value::Array(v.iter().map(|p| json!([p.x, p.y, p.z])).collect())
}

fn run_reference(case: &Value) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("case.json");
    std::fs::write(&path, serde_json::to_vec(case).unwrap()).unwrap();
    let root = repo_root();
    let python = root.join(".venv/bin/python");
    let output = Command::new(&python)
        .arg(root.join("tests/reference/gp_reference.py"))
        .arg(&path)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "cannot run {} (set up the project venv): {e}",
                python.display()
            )
        });
    assert!(
        output.status.success(),
        "reference failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

fn compare_predictions(gp: &TrajectoryGp, reference: &Value) -> f64 {
    let queries = queries();
    let mut worst: f64 = 0.0;
    for (c, pred) in gp.predict(&queries).iter().enumerate() {
        for n in 0..gp.n_samples() {
            for a in 0..3 {
                let mean = reference["mean"][c][n][a].as_f64().unwrap();
                let std = reference["std"][c][n][a].as_f64().unwrap();
                worst = worst
                    .max((pred.mean[n][a] - mean).abs())
                    .max((pred.std[n][a] - std).abs());
            }
        }
    }
    for (c, u) in gp.uncertainties(&queries).iter().enumerate() {
        worst = worst.max((u - reference["u"][c].as_f64().unwrap()).abs());
    }
    worst
}

/// The reference's case for a GP fitted with `settings` on `demos`: its kernel, the
/// floors and prior at its task scale, the treatment and the noise sharing.
fn fitted_case(gp: &TrajectoryGp, demos: &[Demonstration], settings: &GpSettings) -> Value {
    let kernel = gp.kernel();
    let scale = gp.task_scale();
    let centre = settings.prior_kernel(scale);
    let mut case = json!({
        "mode": "fitted",
        "demos": demos.iter().map(|d| as_json(d.positions())).collect::<Vec<_>>(),
        "queries": as_json(&queries()),
        "length_scales": kernel.length_scales,
        "noise_ratio": kernel.noise_ratio,
        "linear": kernel.linear,
        "amplitude_floor": AMPLITUDE_FLOOR * scale,
        "prior_log_std": PRIOR_LOG_STD,
        "prior_centre": centre.length_scales.iter().map(|l| l.ln())
            .chain([centre.noise_ratio.ln()]).collect::<Vec<_>>(),
    });
    if settings.treatment == AmplitudeTreatment::Marginalised {
        case["treatment"] = json!("marginalised");
        case["marginal_prior_dof"] = json!(MARGINAL_PRIOR_DOF);
        case["marginal_prior_std"] = json!(MARGINAL_PRIOR_STD * scale);
    }
    match settings.noise {
        NoiseSharing::PerOutput => {}
        NoiseSharing::PerStep => case["noise"] = json!("per_step"),
        NoiseSharing::Bridge => {
            case["noise"] = json!("bridge");
            case["bridge_peak_share"] = json!(BRIDGE_PEAK_PER_REACH);
            case["bridge_end_share"] = json!(BRIDGE_END_SHARE);
            case["bridge_min_reach"] = json!(MIN_PATH_LENGTH);
        }
    }
    case
}

#[test]
fn fixed_hyperparameters_match_numpy() {
    let demos = demonstrations(6, 25);
    let settings = GpSettings {
        optimize: false,
        initial: Hyperparameters {
            length_scales: [0.25, 0.35, 0.2],
            signal_std: 0.12,
            noise_std: 0.01,
        },
        max_fit_steps: 100,
        ..GpSettings::default()
    };
    let gp = TrajectoryGp::fit(&demos, settings).unwrap();
    let reference = run_reference(&json!({
        "mode": "fixed",
        "demos": demos.iter().map(|d| as_json(d.positions())).collect::<Vec<_>>(),
        "queries": as_json(&queries()),
        "length_scales": settings.initial.length_scales,
        "linear": gp.kernel().linear,
        "signal_std": settings.initial.signal_std,
        "noise_std": settings.initial.noise_std,
    }));
    let worst = compare_predictions(&gp, &reference);
    assert!(worst < TOLERANCE, "largest difference {worst}");
    for (c, total) in expected_totals(&gp, &queries()).iter().enumerate() {
        let expected = reference["expected_totals"][c].as_f64().unwrap();
        assert!(
            (total - expected).abs() < TOLERANCE,
            "candidate {c}: {total} vs {expected}"
        );
    }
}

#[test]
fn fitted_hyperparameters_match_numpy_and_are_its_optimum() {
    let demos = demonstrations(7, 30);
    // The reference implements the plug-in amplitudes; the marginalised ones are
    // checked against a closed form in gp/tests.rs.
    let settings = GpSettings {
        treatment: AmplitudeTreatment::MaximumLikelihood,
        noise: NoiseSharing::PerOutput,
        ..GpSettings::default()
    };
    let gp = TrajectoryGp::fit(&demos, settings).unwrap();
    let kernel = gp.kernel();
    let centre = settings.prior_kernel(gp.task_scale());
    let reference = run_reference(&fitted_case(&gp, &demos, &settings));
    let worst = compare_predictions(&gp, &reference);
    assert!(worst < TOLERANCE, "largest difference {worst}");
    let gradient: Vec<f64> = reference["objective_gradient"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g.as_f64().unwrap())
        .collect();
    // Karush-Kuhn-Tucker: each log-hyperparameter is stationary or held at its upper
    // bound (MAX_LENGTH_PER_RANGE times the contexts' range) by an ascent pushing out.
    let held: Vec<bool> = (0..3)
        .map(|axis| {
            let along = demos.iter().map(|d| d.context()[axis]);
            let range = along.clone().fold(f64::NEG_INFINITY, f64::max)
                - along.fold(f64::INFINITY, f64::min);
            (kernel.length_scales[axis] / (MAX_LENGTH_PER_RANGE * range) - 1.0).abs() < 1e-9
        })
        .chain([false])
        .collect();
    assert!(
        (0..4).all(|j| gradient[j].abs() < 1e-5 || (held[j] && gradient[j] > 0.0)),
        "the fitted hyperparameters {kernel:?} are not the reference objective's maximum within the bounds: gradient {gradient:?}, held {held:?}"
    );
    // Here the bound holds two length scales, and the other two parameters are free.
    assert_eq!(held, [true, true, false, false]);
    // ... and the fit moved away from the prior median, so the check has teeth.
    assert!(
        (kernel.length_scales[0] / centre.length_scales[0])
            .ln()
            .abs()
            > 0.05
    );
}

#[test]
fn marginalised_amplitudes_match_numpy() {
    // Three demonstrations, where the Student-t prediction (ν = 4) differs most from
    // the plug-in one; numpy computes E|T| from lgamma, the Rust side by recursion.
    let demos = demonstrations(3, 30);
    let settings = GpSettings {
        treatment: AmplitudeTreatment::Marginalised,
        noise: NoiseSharing::PerOutput,
        ..GpSettings::default()
    };
    let gp = TrajectoryGp::fit(&demos, settings).unwrap();
    let reference = run_reference(&fitted_case(&gp, &demos, &settings));
    let worst = compare_predictions(&gp, &reference);
    assert!(worst < TOLERANCE, "largest difference {worst}");
}

#[test]
fn a_noise_per_step_matches_numpy_with_both_treatments() {
    // The reference solves each output's GP densely and finds each step's joint
    // maximum itself (Newton on the dense gradient), computes the bridge from the
    // positions itself; the expected totals re-condition by brute force.
    let demos = demonstrations(5, 20);
    for (noise, treatment) in [NoiseSharing::PerStep, NoiseSharing::Bridge]
        .into_iter()
        .flat_map(|noise| {
            [
                AmplitudeTreatment::MaximumLikelihood,
                AmplitudeTreatment::Marginalised,
            ]
            .map(|treatment| (noise, treatment))
        })
    {
        let settings = GpSettings {
            treatment,
            noise,
            ..GpSettings::default()
        };
        let gp = TrajectoryGp::fit(&demos, settings).unwrap();
        let reference = run_reference(&fitted_case(&gp, &demos, &settings));
        let worst = compare_predictions(&gp, &reference);
        assert!(
            worst < TOLERANCE,
            "{noise:?}, {treatment:?}: largest difference {worst}"
        );
        for (c, total) in expected_totals(&gp, &queries()).iter().enumerate() {
            let expected = reference["expected_totals"][c].as_f64().unwrap();
            assert!(
                (total - expected).abs() < TOLERANCE,
                "{noise:?}, {treatment:?}, candidate {c}: {total} vs {expected}"
            );
        }
    }
}
