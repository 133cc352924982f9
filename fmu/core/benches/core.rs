//! Benchmarks of the learner core (issue 2): GP fit (+ predict) for D demonstrations of
//! N samples, predicting 10 contexts, Eq. 5 for 10 contexts, the incremental add, and
//! DMP fit + rollout.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use gpdmp_core::demonstration::Demonstration;
use gpdmp_core::dmp::{CartesianDmp, DmpSettings};
use gpdmp_core::gp::{GpSettings, TrajectoryGp};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const HOME: Vector3<f64> = Vector3::new(0.3, 0.0, 0.4);

/// A minimum-jerk reach from near the home position to `goal` whose detour height
/// depends on the goal, as a human teacher's would.
fn reach(goal: Vector3<f64>, start_jitter: Vector3<f64>, n: usize) -> Demonstration {
    let start = HOME + start_jitter;
    let lift = 0.05 + 0.2 * (goal.y + 0.5).clamp(0.0, 1.0);
    let positions = (0..n)
        .map(|k| {
            let s = k as f64 / (n - 1) as f64;
            let progress = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            start
                + (goal - start) * progress
                + Vector3::new(0.0, 0.0, lift * (std::f64::consts::PI * s).sin())
        })
        .collect();
    Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap()
}

fn random_context(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(
        rng.random_range(0.3..0.9),
        rng.random_range(-0.5..0.5),
        rng.random_range(-0.1..0.5),
    )
}

fn demos(d: usize, n: usize) -> Vec<Demonstration> {
    let mut rng = ChaCha8Rng::seed_from_u64(2017);
    (0..d)
        .map(|_| {
            let goal = random_context(&mut rng);
            let jitter = Vector3::new(
                rng.random_range(-0.01..0.01),
                rng.random_range(-0.01..0.01),
                rng.random_range(-0.01..0.01),
            );
            reach(goal, jitter, n)
        })
        .collect()
}

fn queries() -> Vec<Vector3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    (0..10).map(|_| random_context(&mut rng)).collect()
}

fn gp_benches(c: &mut Criterion) {
    let queries = queries();
    let mut fit = c.benchmark_group("gp_fit_predict");
    fit.sample_size(10);
    for n in [100, 1000] {
        for d in [5, 10, 50, 200] {
            let data = demos(d, n);
            fit.bench_with_input(BenchmarkId::new(format!("N{n}"), d), &data, |b, data| {
                b.iter(|| {
                    let gp = TrajectoryGp::fit(black_box(data), GpSettings::default()).unwrap();
                    gp.predict(&queries)
                });
            });
        }
    }
    fit.finish();

    let mut fit_only = c.benchmark_group("gp_fit");
    fit_only.sample_size(10);
    for (d, n) in [(10, 100), (50, 100), (200, 1000)] {
        let data = demos(d, n);
        fit_only.bench_with_input(BenchmarkId::new(format!("N{n}"), d), &data, |b, data| {
            b.iter(|| TrajectoryGp::fit(black_box(data), GpSettings::default()).unwrap());
        });
    }
    fit_only.finish();

    let mut predict = c.benchmark_group("gp_predict_10_contexts");
    for (d, n) in [(10, 100), (50, 100), (10, 1000)] {
        let gp = TrajectoryGp::fit(&demos(d, n), GpSettings::default()).unwrap();
        predict.bench_function(BenchmarkId::new(format!("N{n}"), d), |b| {
            b.iter(|| gp.predict(black_box(&queries)));
        });
    }
    predict.finish();

    let mut uncertainty = c.benchmark_group("gp_uncertainties_10_contexts");
    let gp = TrajectoryGp::fit(&demos(10, 100), GpSettings::default()).unwrap();
    uncertainty.bench_function("N100/10", |b| {
        b.iter(|| gp.uncertainties(black_box(&queries)));
    });
    uncertainty.finish();

    let mut add = c.benchmark_group("gp_add");
    // 99: the last add with a noise per step (STEP_NOISE_MAX_DEMOS).
    for d in [10, 50, 99, 200] {
        let data = demos(d + 1, 100);
        let gp = TrajectoryGp::fit(&data[..d], GpSettings::default()).unwrap();
        add.bench_function(BenchmarkId::new("N100", d), |b| {
            b.iter(|| {
                let mut gp = gp.clone();
                gp.add(black_box(&data[d])).unwrap();
                gp
            });
        });
    }
    add.finish();
}

fn dmp_benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("dmp_fit_rollout");
    for n in [100, 1000] {
        let demo = reach(Vector3::new(0.6, 0.2, 0.1), Vector3::zeros(), n);
        let trajectory = demo.positions().to_vec();
        let duration = 2.0;
        let dt = duration / (n - 1) as f64;
        group.bench_function(BenchmarkId::from_parameter(n), |b| {
            b.iter(|| {
                let dmp =
                    CartesianDmp::fit(black_box(&trajectory), DmpSettings::default()).unwrap();
                let rollout = dmp
                    .rollout(
                        HOME + Vector3::new(0.01, 0.0, 0.0),
                        Vector3::new(0.62, 0.18, 0.1),
                        duration,
                    )
                    .unwrap();
                rollout.sample(dt).unwrap()
            });
        });
    }
    group.finish();
}

criterion_group!(benches, gp_benches, dmp_benches);
criterion_main!(benches);
