//! The GP against closed forms, finite differences and its own invariants.

use super::amplitude::{GAUSSIAN_MEAN_ABS, gaussian_central_probability, student_t_mean_abs};
use super::fit::FitProblem;
use super::*;
use crate::demonstration::Demonstration;
use approx::assert_relative_eq;
use nalgebra::{UnitQuaternion, Vector3};

fn assert_vec_close(a: Vector3<f64>, b: Vector3<f64>, tol: f64) {
    assert!((a - b).amax() <= tol, "{a} != {b} (tolerance {tol})");
}

/// A minimum-jerk reach from `start` to `goal` with a sideways bump `bump`.
fn reach(start: Vector3<f64>, goal: Vector3<f64>, bump: Vector3<f64>, n: usize) -> Demonstration {
    let positions = (0..n)
        .map(|k| {
            let s = k as f64 / (n - 1) as f64;
            let progress = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            start + (goal - start) * progress + bump * (std::f64::consts::PI * s).sin()
        })
        .collect();
    Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap()
}

fn fixed(length: f64, signal: f64, noise: f64) -> GpSettings {
    GpSettings {
        optimize: false,
        initial: Hyperparameters {
            length_scales: [length; 3],
            signal_std: signal,
            noise_std: noise,
        },
        max_fit_steps: 100,
        // The closed forms below are of the squared exponential alone.
        linear_weight: 0.0,
        ..GpSettings::default()
    }
}

fn home() -> Vector3<f64> {
    Vector3::new(0.3, 0.0, 0.4)
}

/// Five goals spread about [`home`].
fn goals() -> [Vector3<f64>; 5] {
    [
        Vector3::new(0.6, 0.2, 0.1),
        Vector3::new(0.5, -0.3, 0.2),
        Vector3::new(0.7, 0.0, 0.3),
        Vector3::new(0.4, 0.35, 0.05),
        Vector3::new(0.65, -0.1, 0.0),
    ]
}

fn some_demos(n: usize) -> Vec<Demonstration> {
    goals()
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let start = home() + Vector3::new(0.01 * i as f64, -0.005 * i as f64, 0.0);
            reach(start, *g, Vector3::new(0.0, 0.0, 0.1 + 0.02 * i as f64), n)
        })
        .collect()
}

#[test]
fn one_point_matches_the_closed_form() {
    // One demonstration: K̃ = 1 + ρ², so μ = μ₀ + k̃/(1+ρ²)·(t − μ₀) and
    // σ² = σ_f² (1 − k̃²/(1+ρ²)) with k̃ = exp(−½ |Δ|²/ℓ²).
    let demo = reach(
        home(),
        Vector3::new(0.6, 0.2, 0.1),
        Vector3::new(0.0, 0.0, 0.1),
        20,
    );
    let settings = fixed(0.2, 0.15, 0.03);
    let gp = TrajectoryGp::fit(std::slice::from_ref(&demo), settings).unwrap();
    let query = demo.context() + Vector3::new(0.1, -0.05, 0.02);
    let pred = &gp.predict(&[query])[0];
    let r2: f64 = 0.1f64.powi(2) + 0.05f64.powi(2) + 0.02f64.powi(2);
    let k = (-0.5 * r2 / 0.04).exp();
    let denom = 1.0 + (0.03f64 / 0.15).powi(2);
    let var = 0.15f64.powi(2) * (1.0 - k * k / denom);
    for n in 0..20 {
        let expected = home() + (demo.positions()[n] - home()) * (k / denom);
        assert_vec_close(pred.mean[n], expected, 1e-12);
        assert_vec_close(pred.std[n], Vector3::repeat(var.sqrt()), 1e-12);
    }
}

#[test]
fn two_points_match_the_closed_form() {
    // Two demonstrations with the same start (prior mean = that start): solve the
    // 2×2 system by hand.
    let a = reach(home(), Vector3::new(0.6, 0.2, 0.1), Vector3::zeros(), 10);
    let b = reach(
        home(),
        Vector3::new(0.5, -0.2, 0.2),
        Vector3::new(0.05, 0.0, 0.0),
        10,
    );
    let (l, sf, sn) = (0.3, 0.2, 0.02);
    let gp = TrajectoryGp::fit(&[a.clone(), b.clone()], fixed(l, sf, sn)).unwrap();
    let q = Vector3::new(0.55, 0.05, 0.12);
    let corr = |x: Vector3<f64>, y: Vector3<f64>| (-0.5 * (x - y).norm_squared() / (l * l)).exp();
    let rho2 = (sn / sf) * (sn / sf);
    let (k11, k22, k12) = (1.0 + rho2, 1.0 + rho2, corr(a.context(), b.context()));
    let det = k11 * k22 - k12 * k12;
    let (ka, kb) = (corr(q, a.context()), corr(q, b.context()));
    // k*ᵀ K⁻¹ with K⁻¹ = [[k22, −k12], [−k12, k11]] / det
    let wa = (ka * k22 - kb * k12) / det;
    let wb = (kb * k11 - ka * k12) / det;
    let var = sf * sf * (1.0 - (wa * ka + wb * kb));
    let pred = &gp.predict(&[q])[0];
    for n in 0..10 {
        let expected = home() + (a.positions()[n] - home()) * wa + (b.positions()[n] - home()) * wb;
        assert_vec_close(pred.mean[n], expected, 1e-12);
        assert_vec_close(pred.std[n], Vector3::repeat(var.sqrt()), 1e-12);
    }
}

#[test]
fn empty_gp_predicts_the_documented_prior() {
    let gp = TrajectoryGp::new(50, fixed(0.3, 0.1, 0.01)).unwrap();
    let pred = &gp.predict(&[Vector3::new(1.0, 2.0, 3.0)])[0];
    assert!(pred.mean.iter().all(|m| *m == Vector3::zeros()));
    assert!(pred.std.iter().all(|s| *s == Vector3::repeat(0.1)));
    assert_relative_eq!(
        gp.uncertainties(&[Vector3::zeros()])[0],
        0.3,
        epsilon = 1e-15
    );
    let gp = TrajectoryGp::new(50, GpSettings::default()).unwrap();
    assert!(gp.uncertainties(&[Vector3::zeros()])[0].is_finite());
}

#[test]
fn uncertainties_equal_eq5_of_the_predicted_std() {
    let demos = some_demos(40);
    let gp = TrajectoryGp::fit(&demos[..3], GpSettings::default()).unwrap();
    let queries = [Vector3::new(0.5, 0.0, 0.1), Vector3::new(0.9, 0.5, -0.2)];
    let u = gp.uncertainties(&queries);
    for (pred, u) in gp.predict(&queries).iter().zip(u) {
        assert_relative_eq!(
            crate::uncertainty::trajectory_uncertainty(&pred.std),
            u,
            epsilon = 1e-14
        );
    }
}

#[test]
fn variance_never_grows_when_a_demonstration_is_added() {
    let demos = some_demos(30);
    let queries: Vec<_> = (0..20)
        .map(|i| {
            Vector3::new(
                0.3 + 0.03 * i as f64,
                -0.4 + 0.04 * i as f64,
                0.3 - 0.02 * i as f64,
            )
        })
        .collect();
    let mut gp = TrajectoryGp::new(30, fixed(0.25, 0.12, 0.01)).unwrap();
    let mut before = gp.predict(&queries);
    for demo in &demos {
        gp.add(demo).unwrap();
        let after = gp.predict(&queries);
        for (b, a) in before.iter().zip(&after) {
            for (sb, sa) in b.std.iter().zip(&a.std) {
                assert!((sa - sb).iter().all(|d| *d <= 1e-15), "{sb} -> {sa}");
            }
        }
        before = after;
    }
}

#[test]
fn incremental_add_equals_fit_from_scratch() {
    let demos = some_demos(25);
    for settings in [fixed(0.3, 0.1, 0.01), GpSettings::default()] {
        let mut gp = TrajectoryGp::fit(&demos[..2], settings).unwrap();
        for demo in &demos[2..] {
            gp.add(demo).unwrap();
        }
        let scratch = TrajectoryGp::fit_with_kernel(&demos, settings, gp.kernel()).unwrap();
        let queries = [Vector3::new(0.5, 0.1, 0.2), Vector3::new(0.2, -0.5, 0.6)];
        for (a, b) in gp.predict(&queries).iter().zip(scratch.predict(&queries)) {
            for n in 0..25 {
                assert_vec_close(a.mean[n], b.mean[n], 1e-12);
                assert_vec_close(a.std[n], b.std[n], 1e-12);
            }
        }
    }
}

#[test]
fn gradient_matches_finite_differences() {
    let demos = some_demos(30);
    for (d, (sharing, noise)) in [1, 2, 5]
        .into_iter()
        .flat_map(|d| MODELS.map(|model| (d, model)))
    {
        let settings = GpSettings {
            max_fit_steps: 30,
            sharing,
            noise,
            ..GpSettings::default()
        };
        let problem = FitProblem::new(&demos[..d], &settings);
        let theta = [-1.1, -1.5, -0.9, -2.5];
        let (_, grad) = problem.negative_log_posterior(&theta).unwrap();
        for j in 0..4 {
            let h = 1e-6;
            let mut up = theta;
            up[j] += h;
            let mut down = theta;
            down[j] -= h;
            let numeric = (problem.negative_log_posterior(&up).unwrap().0
                - problem.negative_log_posterior(&down).unwrap().0)
                / (2.0 * h);
            assert_relative_eq!(grad[j], numeric, epsilon = 1e-6, max_relative = 1e-6);
        }
    }
}

#[test]
fn fit_finds_a_stationary_point_of_the_posterior() {
    let demos = some_demos(40);
    for (sharing, noise) in MODELS {
        let settings = GpSettings {
            sharing,
            noise,
            ..GpSettings::default()
        };
        let gp = TrajectoryGp::fit(&demos, settings).unwrap();
        let problem = FitProblem::new(&demos, &settings);
        let (f, grad) = problem
            .negative_log_posterior(&gp.kernel().to_log())
            .unwrap();
        assert!(grad.iter().all(|g| g.abs() < 1e-3), "{grad:?}");
        let (f0, _) = problem
            .negative_log_posterior(&settings.initial_kernel().to_log())
            .unwrap();
        assert!(f < f0);
    }
}

#[test]
fn a_trend_stops_the_length_scales_at_twice_the_contexts_range() {
    // Straight reaches: every step is linear in the goal, which the linear term holds,
    // so the posterior wants a squared exponential longer than the data reach. Along
    // an axis the goals do not span, the bound is the prior median.
    let goals = [
        Vector3::new(0.55, -0.2, 0.1),
        Vector3::new(0.6, 0.0, 0.1),
        Vector3::new(0.65, 0.2, 0.1),
        Vector3::new(0.7, 0.1, 0.1),
    ];
    let demos: Vec<_> = goals
        .iter()
        .map(|g| reach(home(), *g, Vector3::zeros(), 30))
        .collect();
    let settings = GpSettings::default();
    let gp = TrajectoryGp::fit(&demos, settings).unwrap();
    let ranges = [0.15, 0.4, 0.0];
    let prior = settings.prior_kernel(gp.task_scale()).length_scales;
    let bound: Vec<f64> = (0..3)
        .map(|a| (MAX_LENGTH_PER_RANGE * ranges[a]).max(prior[a]))
        .collect();
    let fitted = gp.kernel().length_scales;
    for a in 0..3 {
        assert!(
            fitted[a] <= bound[a] * (1.0 + 1e-12),
            "{fitted:?} over {bound:?}"
        );
    }
    assert_relative_eq!(fitted[0], bound[0], max_relative = 1e-9);
    assert_relative_eq!(fitted[1], bound[1], max_relative = 1e-9);
}

/// Amplitudes and noises per axis, amplitudes per axis and a noise per step (tied to
/// the amplitudes, or a bridge: the default), both per step.
const MODELS: [(AmplitudeSharing, NoiseSharing); 4] = [
    (AmplitudeSharing::PerAxis, NoiseSharing::PerOutput),
    (AmplitudeSharing::PerAxis, NoiseSharing::PerStep),
    (AmplitudeSharing::PerAxis, NoiseSharing::Bridge),
    (AmplitudeSharing::PerStep, NoiseSharing::PerOutput),
];

#[test]
fn a_shared_amplitude_is_the_root_mean_square_of_the_axes_own() {
    // σ̂²_n = Σ_a s_a / (3D) + ε² = mean_a (s_a/D + ε²): the mean of the per-axis
    // estimates with the same kernel (and ratio, so a noise per output).
    let demos = some_demos(20);
    let kernel = GpSettings::default().initial_kernel();
    let settings = |sharing| GpSettings {
        sharing,
        noise: NoiseSharing::PerOutput,
        treatment: AmplitudeTreatment::MaximumLikelihood,
        ..GpSettings::default()
    };
    let per_axis =
        TrajectoryGp::fit_with_kernel(&demos[..4], settings(AmplitudeSharing::PerAxis), kernel)
            .unwrap();
    let per_step =
        TrajectoryGp::fit_with_kernel(&demos[..4], settings(AmplitudeSharing::PerStep), kernel)
            .unwrap();
    let mut spread = 0.0f64;
    for (own, shared) in per_axis.amplitudes().iter().zip(per_step.amplitudes()) {
        let rms = (own.norm_squared() / 3.0).sqrt();
        assert_vec_close(*shared, Vector3::repeat(rms), 1e-15);
        spread = spread.max(own.max() - own.min());
    }
    assert!(spread > 1e-3, "the axes' own amplitudes differ: {spread}");
    // The means do not depend on the amplitudes; the uncertainties do.
    let queries = [Vector3::new(0.5, 0.1, 0.2)];
    assert_eq!(
        per_axis.predict(&queries)[0].mean,
        per_step.predict(&queries)[0].mean
    );
    assert_eq!(
        per_step.predictive_shape(),
        PredictiveShape::Gaussian,
        "plug-in amplitudes"
    );
}

#[test]
fn a_shared_marginalised_amplitude_counts_every_axis_as_an_observation() {
    // D = 2 demonstrations, three axes: ν = ν₀ + 6 = 7 and
    // σ = √((ν₀σ₀² + Σ_a s_a)/ν) · E|T₇| / √(2/π).
    let demos = some_demos(20);
    let kernel = GpSettings::default().initial_kernel();
    let shared = |treatment| {
        let settings = GpSettings {
            sharing: AmplitudeSharing::PerStep,
            treatment,
            ..GpSettings::default()
        };
        TrajectoryGp::fit_with_kernel(&demos[..2], settings, kernel).unwrap()
    };
    let ml = shared(AmplitudeTreatment::MaximumLikelihood);
    let marginal = shared(AmplitudeTreatment::Marginalised);
    assert_eq!(
        marginal.predictive_shape(),
        PredictiveShape::StudentT { dof: 7 }
    );
    let floor_sq = (AMPLITUDE_FLOOR * ml.task_scale()).powi(2);
    for (m, a) in ml.amplitudes().iter().zip(marginal.amplitudes()) {
        // ML: σ̂² = S/6 + ε².
        let s = 6.0 * (m[0] * m[0] - floor_sq);
        let expected = ((floor_sq + s) / 7.0).sqrt() * student_t_mean_abs(7) / GAUSSIAN_MEAN_ABS;
        assert_vec_close(*a, Vector3::repeat(expected), 1e-12);
    }
}

#[test]
fn one_demonstration_is_uncertain_far_from_its_context() {
    // A 50 cm reach from the home position (Fig. 4a): every context 30 cm or
    // more away must come out above the paper's 9 cm threshold.
    let goal = home() + Vector3::new(0.35, 0.25, -0.25);
    let demo = reach(home(), goal, Vector3::new(0.0, 0.0, 0.08), 100);
    assert!((goal - home()).norm() > 0.4 && (goal - home()).norm() < 0.6);
    let gp = TrajectoryGp::fit(&[demo], GpSettings::default()).unwrap();
    let mut queries = Vec::new();
    for i in 0..12 {
        for j in 0..6 {
            let (az, el) = (i as f64 * 0.52, -1.3 + j as f64 * 0.52);
            let dir = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            for r in [0.3, 0.5, 1.0] {
                queries.push(goal + dir * r);
            }
        }
    }
    let u = gp.uncertainties(&queries);
    let lowest = u.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(lowest > 0.09, "lowest u at >= 30 cm: {lowest}");
    // ... while at its own context the GP is confident.
    assert!(gp.uncertainties(&[goal])[0] < 0.09);
}

#[test]
fn scaling_the_task_about_its_start_scales_means_and_uncertainties_alike() {
    // Decision 5: the same task at 0.3 and 2 times its size, scaled about the home
    // position, is the same model in other units, with either treatment.
    let demos = some_demos(30);
    let queries = [Vector3::new(0.5, 0.0, 0.2), Vector3::new(0.9, 0.4, -0.3)];
    let about = |p: Vector3<f64>, s: f64| home() + (p - home()) * s;
    for treatment in [
        AmplitudeTreatment::Marginalised,
        AmplitudeTreatment::MaximumLikelihood,
    ] {
        let settings = with_treatment(treatment);
        for s in [0.3, 2.0] {
            let scaled: Vec<_> = demos
                .iter()
                .map(|d| {
                    let positions = d.positions().iter().map(|p| about(*p, s)).collect();
                    Demonstration::from_resampled(positions, d.final_orientation()).unwrap()
                })
                .collect();
            let scaled_queries = queries.map(|q| about(q, s));
            for d in [1, 2, 5] {
                let a = TrajectoryGp::fit(&demos[..d], settings).unwrap();
                let b = TrajectoryGp::fit(&scaled[..d], settings).unwrap();
                assert_relative_eq!(b.task_scale(), s * a.task_scale(), max_relative = 1e-12);
                let (ua, ub) = (a.uncertainties(&queries), b.uncertainties(&scaled_queries));
                for (x, y) in ua.iter().zip(&ub) {
                    assert_relative_eq!(s * x, *y, max_relative = 1e-6);
                }
                for (pa, pb) in a.predict(&queries).iter().zip(b.predict(&scaled_queries)) {
                    for n in 0..30 {
                        assert_vec_close(about(pa.mean[n], s), pb.mean[n], 1e-6 * s);
                        assert_vec_close(pa.std[n] * s, pb.std[n], 1e-6 * s);
                    }
                }
            }
        }
    }
}

#[test]
fn translating_everything_translates_the_means_and_keeps_the_uncertainties() {
    let demos = some_demos(30);
    let offset = Vector3::new(1.7, -2.3, 0.9);
    let moved: Vec<_> = demos.iter().map(|d| d.translated(offset)).collect();
    let queries = [Vector3::new(0.5, 0.0, 0.2), Vector3::new(0.9, 0.4, -0.3)];
    let moved_queries = queries.map(|q| q + offset);
    for d in [1, 3] {
        let a = TrajectoryGp::fit(&demos[..d], GpSettings::default()).unwrap();
        let b = TrajectoryGp::fit(&moved[..d], GpSettings::default()).unwrap();
        let (ua, ub) = (a.uncertainties(&queries), b.uncertainties(&moved_queries));
        for (x, y) in ua.iter().zip(&ub) {
            assert_relative_eq!(x, y, max_relative = 1e-9);
        }
        for (pa, pb) in a.predict(&queries).iter().zip(b.predict(&moved_queries)) {
            for n in 0..30 {
                assert_vec_close(pa.mean[n] + offset, pb.mean[n], 1e-9);
            }
        }
    }
}

#[test]
fn fitted_mean_reproduces_a_demonstration_at_its_own_context() {
    let demos = some_demos(50);
    let gp = TrajectoryGp::fit(&demos, GpSettings::default()).unwrap();
    let pred = gp.predict(&[demos[2].context()]);
    let worst = pred[0]
        .mean
        .iter()
        .zip(demos[2].positions())
        .map(|(m, p)| (m - p).norm())
        .fold(0.0, f64::max);
    assert!(worst < 0.02, "worst deviation {worst} m");
}

#[test]
fn bad_input_is_rejected() {
    let demos = some_demos(20);
    let short = reach(home(), Vector3::new(0.6, 0.0, 0.0), Vector3::zeros(), 10);
    assert_eq!(
        TrajectoryGp::fit(&[demos[0].clone(), short.clone()], GpSettings::default()).unwrap_err(),
        GpError::SampleCountMismatch {
            index: 1,
            found: 10,
            expected: 20
        }
    );
    let mut gp = TrajectoryGp::fit(&demos[..1], GpSettings::default()).unwrap();
    assert!(matches!(
        gp.add(&short),
        Err(GpError::SampleCountMismatch { .. })
    ));
    assert_eq!(
        TrajectoryGp::fit(&[], GpSettings::default()).unwrap_err(),
        GpError::NoDemonstrations
    );
    let mut bad = GpSettings::default();
    bad.initial.noise_std = 0.0;
    assert!(matches!(
        TrajectoryGp::new(20, bad),
        Err(GpError::InvalidSettings(_))
    ));
    bad = GpSettings::default();
    bad.initial.length_scales[1] = f64::NAN;
    assert!(matches!(
        TrajectoryGp::fit(&demos, bad),
        Err(GpError::InvalidSettings(_))
    ));
}

#[test]
fn student_t_mean_absolute_values() {
    // E|T| = √2 for ν = 2 and 2√3/π for ν = 3; it falls towards the Gaussian's
    // √(2/π) as ν grows.
    assert_relative_eq!(student_t_mean_abs(2), 2f64.sqrt(), epsilon = 1e-15);
    assert_relative_eq!(
        student_t_mean_abs(3),
        2.0 * 3f64.sqrt() / std::f64::consts::PI,
        epsilon = 1e-15
    );
    let gaussian = (2.0 / std::f64::consts::PI).sqrt();
    assert_relative_eq!(student_t_mean_abs(2001), gaussian, max_relative = 1e-3);
    let values: Vec<f64> = (2..40).map(student_t_mean_abs).collect();
    assert!(values.windows(2).all(|w| w[1] < w[0]), "{values:?}");
}

#[test]
fn predictive_intervals_are_the_student_t_quantiles_in_units_of_the_reported_sigma() {
    // Gaussian: erf(1/√2) and erf(2/√2).
    assert_relative_eq!(
        gaussian_central_probability(1.0),
        0.682_689_492_137_086,
        epsilon = 1e-14
    );
    assert_relative_eq!(
        gaussian_central_probability(2.0),
        0.954_499_736_103_642,
        epsilon = 1e-14
    );
    // Student-t tables: t_{0.975} = 12.706 (ν = 1), 4.303 (ν = 2), 2.571 (ν = 5),
    // 2.228 (ν = 10).
    for (dof, t975) in [
        (1, 12.706_204_736),
        (2, 4.302_652_730),
        (5, 2.570_581_836),
        (10, 2.228_138_852),
    ] {
        assert_relative_eq!(student_t_central_quantile(0.95, dof), t975, epsilon = 1e-8);
    }
    // ν = 2 in closed form: P(|T| < t) = t / √(2 + t²).
    let p = gaussian_central_probability(1.0);
    let t = (2.0 * p * p / (1.0 - p * p)).sqrt();
    let half_width = PredictiveShape::StudentT { dof: 2 }.interval_half_width(1.0);
    assert_relative_eq!(
        half_width,
        t * GAUSSIAN_MEAN_ABS / std::f64::consts::SQRT_2,
        epsilon = 1e-10
    );
    assert!((half_width - 0.745).abs() < 1e-3);
    let wide = PredictiveShape::StudentT { dof: 2 }.interval_half_width(2.0);
    assert!((wide - 2.56).abs() < 0.01, "{wide}");
    // Many degrees of freedom: the Gaussian's 1 and 2.
    let many = PredictiveShape::StudentT { dof: 2001 };
    assert!((many.interval_half_width(1.0) - 1.0).abs() < 1e-3);
    assert!((many.interval_half_width(2.0) - 2.0).abs() < 2e-3);
    assert_eq!(PredictiveShape::Gaussian.interval_half_width(2.0), 2.0);
}

#[test]
fn the_predictive_shape_follows_the_treatment_and_the_demonstrations() {
    let demos = some_demos(20);
    let marginal = TrajectoryGp::fit(
        &demos[..3],
        with_treatment(AmplitudeTreatment::Marginalised),
    )
    .unwrap();
    assert_eq!(
        marginal.predictive_shape(),
        PredictiveShape::StudentT { dof: 4 }
    );
    let plug_in = TrajectoryGp::fit(
        &demos,
        with_treatment(AmplitudeTreatment::MaximumLikelihood),
    )
    .unwrap();
    assert_eq!(plug_in.predictive_shape(), PredictiveShape::Gaussian);
    let empty = TrajectoryGp::new(10, GpSettings::default()).unwrap();
    assert_eq!(empty.predictive_shape(), PredictiveShape::Gaussian);
}

/// The closed forms below are those of a noise per output, where the ratio is ρ².
fn with_treatment(treatment: AmplitudeTreatment) -> GpSettings {
    GpSettings {
        treatment,
        noise: NoiseSharing::PerOutput,
        ..GpSettings::default()
    }
}

#[test]
fn marginalised_amplitudes_with_one_demonstration_are_sqrt_pi_over_2_wider() {
    // D = 1, ν₀ = 1, σ₀ = ε: scale² = (ε² + s)/2 and E|T₂| = √2, so the reported σ
    // is √((ε² + s)/2)·√2/√(2/π) = √(π/2)·√(s + ε²), the ML value times √(π/2).
    let demos = some_demos(30);
    let kernel = GpSettings::default().initial_kernel();
    let queries = [Vector3::new(0.5, 0.1, 0.2), Vector3::new(0.9, -0.4, 0.0)];
    let ml = TrajectoryGp::fit_with_kernel(
        &demos[..1],
        with_treatment(AmplitudeTreatment::MaximumLikelihood),
        kernel,
    )
    .unwrap();
    let marginal = TrajectoryGp::fit_with_kernel(
        &demos[..1],
        with_treatment(AmplitudeTreatment::Marginalised),
        kernel,
    )
    .unwrap();
    let factor = (std::f64::consts::PI / 2.0).sqrt();
    for (a, b) in ml.amplitudes().iter().zip(marginal.amplitudes()) {
        assert_vec_close(a * factor, *b, 1e-15);
    }
    for (a, b) in ml
        .uncertainties(&queries)
        .iter()
        .zip(marginal.uncertainties(&queries))
    {
        assert_relative_eq!(a * factor, b, max_relative = 1e-12);
    }
}

#[test]
fn marginalised_amplitudes_match_the_student_t_closed_form() {
    // D = 3: ν = 4, E|T₄| = 1, σ = √((ε² + s)/4) / √(2/π), s = rᵀK̃⁻¹r.
    let demos = some_demos(20);
    let settings = with_treatment(AmplitudeTreatment::Marginalised);
    let gp = TrajectoryGp::fit(&demos[..3], settings).unwrap();
    let ml = TrajectoryGp::fit_with_kernel(
        &demos[..3],
        with_treatment(AmplitudeTreatment::MaximumLikelihood),
        gp.kernel(),
    )
    .unwrap();
    // ε = σ₀ at the task's scale (decision 5).
    let floor = AMPLITUDE_FLOOR * gp.task_scale();
    let floor_sq = floor * floor;
    for (m, a) in ml.amplitudes().iter().zip(gp.amplitudes()) {
        for axis in 0..3 {
            // ML: σ̂² = s/3 + ε², so s = 3(σ̂² − ε²).
            let s = 3.0 * (m[axis] * m[axis] - floor_sq);
            let expected = ((floor_sq + s) / 4.0).sqrt() / (2.0 / std::f64::consts::PI).sqrt();
            assert_relative_eq!(a[axis], expected, max_relative = 1e-9);
        }
    }
    // With few demonstrations marginalising widens the predictions.
    assert!(gp.uncertainty_scale() > ml.uncertainty_scale());
}

#[test]
fn settings_without_a_treatment_or_sharings_are_the_first_recipe() {
    let json = r#"{"optimize": true, "initial": {"length_scales": [0.3, 0.3, 0.3],
        "signal_std": 0.1, "noise_std": 0.005}, "max_fit_steps": 100}"#;
    let settings: GpSettings = serde_json::from_str(json).unwrap();
    assert_eq!(settings.treatment, AmplitudeTreatment::MaximumLikelihood);
    assert_eq!(settings.sharing, AmplitudeSharing::PerAxis);
    assert_eq!(settings.noise, NoiseSharing::PerOutput);
}

#[test]
fn the_default_sharing_is_left_out_of_a_file_and_any_other_round_trips() {
    let default = serde_json::to_value(GpSettings::default()).unwrap();
    assert!(default.get("sharing").is_none(), "{default}");
    let per_step = GpSettings {
        sharing: AmplitudeSharing::PerStep,
        ..GpSettings::default()
    };
    let json = serde_json::to_string(&per_step).unwrap();
    assert!(json.contains(r#""sharing":"PerStep""#), "{json}");
    assert_eq!(serde_json::from_str::<GpSettings>(&json).unwrap(), per_step);
}

#[test]
fn repeated_context_without_noise_is_reported() {
    let demos = some_demos(20);
    let settings = fixed(0.3, 1.0, 1e-9);
    let mut gp = TrajectoryGp::fit(&demos[..1], settings).unwrap();
    assert_eq!(
        gp.add(&demos[0]),
        Err(GpError::NotPositiveDefinite { index: 1 })
    );
    assert_eq!(gp.n_demos(), 1);
}

fn noise_sharing(noise: NoiseSharing, treatment: AmplitudeTreatment) -> GpSettings {
    GpSettings {
        noise,
        treatment,
        ..GpSettings::default()
    }
}

/// `(k̃ + r I)⁻¹` of the contexts as a dense nalgebra matrix, independent of the
/// eigendecomposition the GP uses.
fn dense_inverse(
    kernel: &UnitKernel,
    contexts: &[Vector3<f64>],
    ratio: f64,
) -> nalgebra::DMatrix<f64> {
    let d = contexts.len();
    let k = nalgebra::DMatrix::from_fn(d, d, |i, j| {
        kernel.covariance(&contexts[i], &contexts[j]) + if i == j { ratio } else { 0.0 }
    });
    k.cholesky().unwrap().inverse()
}

/// The bridge of [`NoiseSharing::Bridge`] written from its definition: a third of the
/// mean reach times 4ŝ(1 − ŝ) + 2 %, ŝ the mean share of the path covered.
fn bridge_by_hand(demos: &[Demonstration]) -> Vec<f64> {
    let n = demos[0].n_samples();
    let reach = demos
        .iter()
        .map(|d| (d.context() - d.start()).norm())
        .sum::<f64>()
        / demos.len() as f64;
    (0..n)
        .map(|k| {
            let s = demos
                .iter()
                .map(|d| {
                    let p = d.positions();
                    let length =
                        |to: usize| (1..=to).map(|i| (p[i] - p[i - 1]).norm()).sum::<f64>();
                    length(k) / length(n - 1)
                })
                .sum::<f64>()
                / demos.len() as f64;
            reach / 3.0 * (4.0 * s * (1.0 - s) + 0.02)
        })
        .collect()
}

#[test]
fn the_bridge_follows_the_path_not_the_clock() {
    let demos = some_demos(41);
    let by_hand = bridge_by_hand(&demos);
    for (a, b) in bridge_profile(&demos).iter().zip(&by_hand) {
        assert_relative_eq!(*a, *b, max_relative = 1e-12);
    }
    // A floor of 2 % at start and goal, and about a third of the reach where half the
    // path is covered.
    let third = task_scale(&demos) * REFERENCE_TASK_LENGTH / 3.0;
    assert_relative_eq!(by_hand[0], 0.02 * third, max_relative = 1e-9);
    assert_relative_eq!(by_hand[40], 0.02 * third, max_relative = 1e-9);
    let peak = by_hand.iter().copied().fold(0.0, f64::max);
    assert!((1.0..=1.02).contains(&(peak / third)), "{}", peak / third);
    assert!(bridge_profile(&[]).is_empty());
    // The paper's terms report that scale times ρ.
    let gp = TrajectoryGp::fit(&demos[..3], GpSettings::default()).unwrap();
    let third_of_three = task_scale(&demos[..3]) * REFERENCE_TASK_LENGTH / 3.0;
    assert_relative_eq!(
        gp.hyperparameters().noise_std,
        gp.kernel().noise_ratio * third_of_three,
        max_relative = 1e-12
    );
    let at_a_quarter_of_the_time = by_hand[10] / peak;
    assert!(
        at_a_quarter_of_the_time < 0.75,
        "{at_a_quarter_of_the_time}: a quarter of the time is less than a quarter of the path"
    );
}

#[test]
fn a_noise_per_step_matches_dense_gps_at_the_joint_maximum() {
    // Every output m = (n, a) is a plain GP with covariance v_m k̃ + τ²_n I, where
    // τ²_n = ρ² mean_a v_{n,a} (or ρ² b²_n, the bridge) and the three v of a step
    // maximise the step's log likelihood plus amplitude priors (ML plug-in: v = σ²):
    // checked with dense solves per output and finite differences of that likelihood.
    for noise in [NoiseSharing::PerStep, NoiseSharing::Bridge] {
        matches_dense_gps_at_the_joint_maximum(noise);
    }
}

fn matches_dense_gps_at_the_joint_maximum(noise: NoiseSharing) {
    let demos = some_demos(12);
    let used = &demos[..4];
    let d = used.len();
    let settings = noise_sharing(noise, AmplitudeTreatment::MaximumLikelihood);
    let gp = TrajectoryGp::fit(used, settings).unwrap();
    let bridge = bridge_by_hand(used);
    let step_noise = |n: usize, v: Vector3<f64>, rho2: f64| match noise {
        NoiseSharing::Bridge => rho2 * bridge[n] * bridge[n],
        _ => rho2 * v.sum() / 3.0,
    };
    let kernel = gp.kernel();
    let rho2 = kernel.noise_ratio.powi(2);
    let prior = d as f64 * (AMPLITUDE_FLOOR * gp.task_scale()).powi(2);
    let contexts: Vec<_> = used.iter().map(Demonstration::context).collect();
    let mu = gp.prior_mean();
    let unit = dense_inverse(&kernel, &contexts, 0.0)
        .try_inverse()
        .unwrap();
    let residual = |n: usize, a: usize| {
        nalgebra::DVector::from_fn(d, |i, _| used[i].positions()[n][a] - mu[a])
    };
    let step_likelihood = |n: usize, v: Vector3<f64>| -> f64 {
        let noise = step_noise(n, v, rho2);
        (0..3)
            .map(|a| {
                let c = &unit * v[a] + nalgebra::DMatrix::identity(d, d) * noise;
                let r = residual(n, a);
                let cholesky = c.cholesky().unwrap();
                let log_det = 2.0 * cholesky.l().diagonal().map(f64::ln).sum();
                -0.5 * (log_det + (r.transpose() * cholesky.solve(&r))[0]) - 0.5 * prior / v[a]
            })
            .sum()
    };
    let queries = [Vector3::new(0.55, 0.0, 0.15), Vector3::new(0.9, -0.4, 0.0)];
    let predictions = gp.predict(&queries);
    let mut largest_ratio_spread = 0.0f64;
    for (n, amplitude) in gp.amplitudes().iter().enumerate() {
        let v = amplitude.map(|s| s * s);
        for a in 0..3 {
            let h: f64 = 1e-5;
            let mut up = v;
            up[a] *= h.exp();
            let mut down = v;
            down[a] /= h.exp();
            let slope = (step_likelihood(n, up) - step_likelihood(n, down)) / (2.0 * h);
            assert!(
                slope.abs() < 1e-6,
                "{noise:?}, step {n}, axis {a}: ∂/∂ln v = {slope}"
            );
        }
        let noise = step_noise(n, v, rho2);
        largest_ratio_spread = largest_ratio_spread.max(v.max() / v.min());
        for a in 0..3 {
            let inverse = dense_inverse(&kernel, &contexts, noise / v[a]);
            let r = residual(n, a);
            for (q, prediction) in queries.iter().zip(&predictions) {
                let k = nalgebra::DVector::from_fn(d, |i, _| kernel.covariance(&contexts[i], q));
                let mean = mu[a] + (k.transpose() * &inverse * &r)[0];
                let variance = v[a] * (kernel.variance(q) - (k.transpose() * &inverse * &k)[0]);
                assert_relative_eq!(prediction.mean[n][a], mean, epsilon = 1e-10);
                assert_relative_eq!(prediction.std[n][a], variance.sqrt(), epsilon = 1e-10);
            }
        }
    }
    assert!(
        largest_ratio_spread > 2.0,
        "the axes' ratios differ: {largest_ratio_spread}"
    );
}

#[test]
fn with_a_noise_per_step_adding_equals_fitting_and_uncertainties_are_eq5() {
    let demos = some_demos(15);
    let settings = noise_sharing(NoiseSharing::PerStep, AmplitudeTreatment::Marginalised);
    let kernel = TrajectoryGp::fit(&demos[..3], settings).unwrap().kernel();
    let mut grown = TrajectoryGp::fit_with_kernel(&demos[..1], settings, kernel).unwrap();
    for demo in &demos[1..3] {
        grown.add(demo).unwrap();
    }
    let built = TrajectoryGp::fit_with_kernel(&demos[..3], settings, kernel).unwrap();
    let queries = [Vector3::new(0.55, 0.0, 0.15), Vector3::new(0.2, 0.4, 0.5)];
    let (a, b) = (grown.predict(&queries), built.predict(&queries));
    for (pa, pb) in a.iter().zip(&b) {
        for n in 0..15 {
            assert_vec_close(pa.mean[n], pb.mean[n], 1e-12);
            assert_vec_close(pa.std[n], pb.std[n], 1e-12);
        }
    }
    for (u, prediction) in built.uncertainties(&queries).iter().zip(&b) {
        let eq5: f64 = prediction.std.iter().map(|s| s.sum()).sum::<f64>() / 15.0;
        assert_relative_eq!(*u, eq5, max_relative = 1e-12);
    }
    assert_eq!(
        built.predictive_shape(),
        PredictiveShape::StudentT { dof: 4 }
    );
}

#[test]
fn the_noise_per_step_changes_the_model_only_where_it_applies() {
    let demos = some_demos(12);
    let queries = [Vector3::new(0.55, 0.0, 0.15)];
    let kernel = GpSettings::default().initial_kernel();
    let predict = |settings: GpSettings, d: usize| {
        TrajectoryGp::fit_with_kernel(&demos[..d], settings, kernel)
            .unwrap()
            .predict(&queries)
    };
    let per_output = noise_sharing(NoiseSharing::PerOutput, AmplitudeTreatment::Marginalised);
    let per_step = noise_sharing(NoiseSharing::PerStep, AmplitudeTreatment::Marginalised);
    let bridge = noise_sharing(NoiseSharing::Bridge, AmplitudeTreatment::Marginalised);
    assert_ne!(predict(per_output, 3), predict(per_step, 3));
    assert_ne!(predict(per_step, 3), predict(bridge, 3));
    // Amplitudes shared by a step's axes: its noise is ρ times the step's amplitude.
    let shared = |noise| GpSettings {
        sharing: AmplitudeSharing::PerStep,
        ..noise_sharing(noise, AmplitudeTreatment::Marginalised)
    };
    for noise in [NoiseSharing::PerStep, NoiseSharing::Bridge] {
        assert_eq!(
            predict(shared(NoiseSharing::PerOutput), 3),
            predict(shared(noise), 3)
        );
    }
    // Fixed hyperparameters: plain GPs.
    for noise in [NoiseSharing::PerStep, NoiseSharing::Bridge] {
        let fixed_step = GpSettings {
            noise,
            ..fixed(0.3, 0.1, 0.005)
        };
        assert_eq!(predict(fixed(0.3, 0.1, 0.005), 3), predict(fixed_step, 3));
    }
}

#[test]
fn above_its_bound_the_noise_is_per_output() {
    let n = 4;
    let demos: Vec<Demonstration> = (0..=STEP_NOISE_MAX_DEMOS)
        .map(|i| {
            let angle = i as f64 * 0.37;
            let goal =
                home() + Vector3::new(0.3 * angle.cos(), 0.3 * angle.sin(), 0.002 * i as f64);
            reach(home(), goal, Vector3::new(0.0, 0.0, 0.05), n)
        })
        .collect();
    let kernel = GpSettings::default().initial_kernel();
    let per_step = noise_sharing(NoiseSharing::PerStep, AmplitudeTreatment::Marginalised);
    let per_output = noise_sharing(NoiseSharing::PerOutput, AmplitudeTreatment::Marginalised);
    let queries = [Vector3::new(0.5, 0.1, 0.3)];
    let at_bound = &demos[..STEP_NOISE_MAX_DEMOS];
    let predict = |settings, demos: &[Demonstration]| {
        TrajectoryGp::fit_with_kernel(demos, settings, kernel)
            .unwrap()
            .predict(&queries)
    };
    assert_ne!(predict(per_step, at_bound), predict(per_output, at_bound));
    let mut grown = TrajectoryGp::fit_with_kernel(at_bound, per_step, kernel).unwrap();
    grown.add(&demos[STEP_NOISE_MAX_DEMOS]).unwrap();
    let above = predict(per_output, &demos);
    for (a, b) in grown.predict(&queries)[0].std.iter().zip(&above[0].std) {
        assert_vec_close(*a, *b, 1e-12);
    }
}

#[test]
fn a_noise_per_output_is_left_out_of_a_saved_file_and_the_default_kept() {
    let per_output = GpSettings {
        noise: NoiseSharing::PerOutput,
        ..GpSettings::default()
    };
    let value = serde_json::to_value(per_output).unwrap();
    assert!(value.get("noise").is_none(), "{value}");
    let json = serde_json::to_string(&GpSettings::default()).unwrap();
    assert!(json.contains(r#""noise":"Bridge""#), "{json}");
    assert_eq!(
        serde_json::from_str::<GpSettings>(&json).unwrap(),
        GpSettings::default()
    );
    // A file of the model before keeps it.
    let before = json.replace(r#""noise":"Bridge""#, r#""noise":"PerStep""#);
    assert_eq!(
        serde_json::from_str::<GpSettings>(&before).unwrap().noise,
        NoiseSharing::PerStep
    );
}

#[test]
fn the_linear_term_is_set_by_the_fit_and_kept_by_add() {
    let demos = some_demos(12);
    let settings = GpSettings::default();
    let mut gp = TrajectoryGp::fit(&demos[..3], settings).unwrap();
    let term = gp.kernel().linear.expect("the default has a linear term");
    assert_eq!(term.weight, LINEAR_WEIGHT);
    assert_vec_close(
        Vector3::from(term.origin),
        trajectory::mean_start(&demos[..3]),
        1e-15,
    );
    let reach: f64 = demos[..3]
        .iter()
        .map(|d| (d.context() - d.start()).norm())
        .sum::<f64>()
        / 3.0;
    assert_relative_eq!(term.reach, reach, epsilon = 1e-15);
    // A query's prior variance is 1 plus the term's: w at one reach from the origin.
    let at_one_reach = Vector3::from(term.origin) + Vector3::new(0.0, term.reach, 0.0);
    assert_relative_eq!(
        gp.kernel().variance(&at_one_reach),
        1.0 + LINEAR_WEIGHT,
        epsilon = 1e-12
    );
    gp.add(&demos[3]).unwrap();
    assert_eq!(gp.kernel().linear, Some(term), "adding keeps the kernel");
    gp.refit().unwrap();
    let refitted = gp.kernel().linear.unwrap();
    assert_vec_close(
        Vector3::from(refitted.origin),
        trajectory::mean_start(&demos[..4]),
        1e-15,
    );
    let without = GpSettings {
        linear_weight: 0.0,
        ..settings
    };
    assert_eq!(
        TrajectoryGp::fit(&demos[..3], without)
            .unwrap()
            .kernel()
            .linear,
        None
    );
}

#[test]
fn a_negative_or_non_finite_linear_weight_is_refused() {
    for w in [-0.1, f64::NAN, f64::INFINITY] {
        let settings = GpSettings {
            linear_weight: w,
            ..GpSettings::default()
        };
        assert!(
            matches!(settings.validate(), Err(GpError::InvalidSettings(_))),
            "{w}"
        );
    }
}

#[test]
fn movements_that_come_back_to_their_start_have_no_linear_term() {
    // Each goes out 10 cm and back: paths long enough to be demonstrations, but with
    // no reach there is no slope in the goal to learn.
    let demos: Vec<_> = [
        Vector3::new(0.0005, 0.0, 0.0),
        Vector3::new(0.0, 0.0005, 0.0),
    ]
    .iter()
    .map(|offset| reach(home(), home() + offset, Vector3::new(0.0, 0.0, 0.1), 20))
    .collect();
    let gp = TrajectoryGp::fit(&demos, GpSettings::default()).unwrap();
    assert_eq!(gp.kernel().linear, None);
    assert!(gp.uncertainties(&[home()])[0].is_finite());
}

#[test]
fn loops_back_to_the_start_keep_a_bridge_of_their_path_length() {
    // No reach at all: the bridge's scale is the shortest demonstrable path's, so the
    // two loops' difference is not fitted without noise (u would be ~1e14 m).
    let demos: Vec<_> = [Vector3::new(0.1, 0.0, 0.0), Vector3::new(0.0, 0.1, 0.0)]
        .iter()
        .map(|out| reach(home(), home(), *out, 20))
        .collect();
    assert!(task_scale(&demos) < 1e-12);
    let gp = TrajectoryGp::fit(&demos, GpSettings::default()).unwrap();
    for u in gp.uncertainties(&[home(), home() + Vector3::new(0.2, 0.1, -0.2)]) {
        assert!(u.is_finite() && u < 1.0, "{u}");
    }
}

/// Two demonstrations of one goal differ by the teacher's variability alone, so with
/// the bridge the fitted ρ follows a teacher's wider bow once the first goal is shown
/// twice; shown once each, the goals' bows are the function's values and ρ barely moves
/// (docs/design.md §5, "A repeated first demonstration").
#[test]
fn a_repeated_demonstration_measures_the_teachers_variability() {
    let goals = goals();
    // Each demonstration's own sideways bow, per metre of the teacher's bow.
    let bows = [
        Vector3::new(0.1, 0.9, 0.3),
        Vector3::new(0.2, -0.8, 0.1),
        Vector3::new(-0.5, 0.6, 0.4),
        Vector3::new(0.9, 0.1, -0.3),
        Vector3::new(-0.3, -0.9, 0.2),
        Vector3::new(0.6, -0.7, -0.5),
    ];
    let fitted_ratio = |bow: f64, repeat: bool| {
        let taught = goals.iter().take(usize::from(repeat)).chain(&goals);
        let demos: Vec<_> = taught
            .zip(&bows)
            .map(|(goal, b)| reach(home(), *goal, b * bow, 50))
            .collect();
        let gp = TrajectoryGp::fit(&demos, GpSettings::default()).unwrap();
        gp.kernel().noise_ratio
    };
    let with_repeat = fitted_ratio(0.025, true) / fitted_ratio(0.015, true);
    let without = fitted_ratio(0.025, false) / fitted_ratio(0.015, false);
    // 1.39× measured: the prior (median 0.05) holds some of it back.
    assert!(
        with_repeat > 1.3,
        "ρ grew {with_repeat}× for a 1.67× wider bow"
    );
    assert!(
        without < 1.2,
        "ρ grew {without}× without a repeat (1.11× measured)"
    );
}
