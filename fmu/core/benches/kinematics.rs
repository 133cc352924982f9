//! Forward kinematics, Jacobian and inverse kinematics of the shipped arm.
//!
//! `ik/random_from_home` cycles through 1000 random reachable targets (FK of random
//! joint vectors within the limits) seeded from HOME, so its time per iteration is the
//! mean solve time over that set (restarts included), an upper bound on the median for
//! this right-skewed distribution. `ik/tracking` is how the FMU uses IK: a 4 s
//! minimum-jerk hand movement sampled every 2 ms, each target seeded with the solution
//! of the previous one, with `IkSettings::tracking`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use gpdmp_core::kinematics::{Arm, IkSettings, IkSolver};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const HOME: [f64; 7] = [0.0, 0.6, 0.0, 1.3, 0.0, std::f64::consts::PI - 1.9, 0.0];

fn arm() -> Arm {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/arm/lwr.urdf");
    Arm::from_urdf_file(path, "tool").expect("the shipped URDF loads")
}

fn random_postures(arm: &Arm, n: usize) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    (0..n)
        .map(|_| {
            arm.limits()
                .iter()
                .map(|&(lo, hi)| rng.random_range(lo..hi))
                .collect()
        })
        .collect()
}

/// Targets of a 4 s minimum-jerk reach from HOME, one per 2 ms, and the solution
/// seeding each of them (the previous target's).
fn tracking_problems(arm: &Arm, solver: &IkSolver) -> Vec<(Isometry3<f64>, Vec<f64>)> {
    let start = arm.forward(&HOME);
    let shift = Vector3::new(-0.2, 0.3, 0.15);
    let turn = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.5);
    let steps = 2000;
    let mut seed = HOME.to_vec();
    (1..=steps)
        .map(|k| {
            let t = k as f64 / steps as f64;
            let s = t * t * t * (10.0 - 15.0 * t + 6.0 * t * t);
            let target = Isometry3::from_parts(
                Translation3::from(start.translation.vector + shift * s),
                UnitQuaternion::identity().slerp(&turn, s) * start.rotation,
            );
            let problem = (target, seed.clone());
            seed = solver.solve(arm, &target, &seed, &HOME).q;
            problem
        })
        .collect()
}

fn kinematics(c: &mut Criterion) {
    let arm = arm();
    let solver = IkSolver::default();
    let postures = random_postures(&arm, 1000);
    let targets: Vec<Isometry3<f64>> = postures.iter().map(|q| arm.forward(q)).collect();
    // 2 rad/s over a 2 ms step, as the FMU would set it.
    let tracker = IkSolver::new(IkSettings::tracking(0.004));
    let tracking = tracking_problems(&arm, &tracker);

    let mut k = 0;
    c.bench_function("fk/forward", |b| {
        b.iter(|| {
            k = (k + 1) % postures.len();
            arm.forward(black_box(&postures[k]))
        });
    });
    c.bench_function("fk/jacobian", |b| {
        b.iter(|| {
            k = (k + 1) % postures.len();
            arm.jacobian(black_box(&postures[k]))
        });
    });
    c.bench_function("ik/random_from_home", |b| {
        b.iter(|| {
            k = (k + 1) % targets.len();
            solver.solve(&arm, black_box(&targets[k]), &HOME, &HOME)
        });
    });
    c.bench_function("ik/tracking", |b| {
        b.iter(|| {
            k = (k + 1) % tracking.len();
            let (target, seed) = &tracking[k];
            tracker.solve(&arm, black_box(target), seed, &HOME)
        });
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
