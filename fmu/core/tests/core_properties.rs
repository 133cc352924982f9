//! Property tests of the learner core over random demonstrations, contexts and step
//! sequences.

use gpdmp_core::demonstration::Demonstration;
use gpdmp_core::dmp::{CartesianDmp, DmpSettings};
use gpdmp_core::gp::{GpSettings, Hyperparameters, TrajectoryGp};
use gpdmp_core::library::Library;
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;

const N: usize = 20;

fn point() -> impl Strategy<Value = Vector3<f64>> {
    (0.2..0.9f64, -0.5..0.5f64, -0.1..0.6f64).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A reach from near home to a random goal with a random detour.
fn demo() -> impl Strategy<Value = Demonstration> {
    (
        point(),
        (-0.02..0.02f64, -0.02..0.02f64),
        (-0.2..0.2f64, -0.2..0.2f64, 0.0..0.3f64),
        -3.0..3.0f64,
    )
        .prop_map(|(goal, (sx, sy), (bx, by, bz), angle)| {
            let start = Vector3::new(0.3 + sx, sy, 0.4);
            let goal = if (goal - start).norm() < 0.05 {
                goal + Vector3::new(0.1, 0.0, 0.0)
            } else {
                goal
            };
            let bump = Vector3::new(bx, by, bz);
            let positions = (0..N)
                .map(|k| {
                    let s = k as f64 / (N - 1) as f64;
                    start
                        + (goal - start) * (3.0 * s * s - 2.0 * s * s * s)
                        + bump * (s * (1.0 - s) * 4.0)
                })
                .collect();
            let q = UnitQuaternion::from_euler_angles(angle, 0.3 * angle, -angle);
            Demonstration::from_resampled(positions, q).unwrap()
        })
}

fn fixed() -> impl Strategy<Value = GpSettings> {
    (0.1..0.6f64, 0.05..0.3f64, 0.05..0.3f64).prop_map(|(l, sf, ratio)| GpSettings {
        optimize: false,
        initial: Hyperparameters {
            length_scales: [l, 1.2 * l, 0.8 * l],
            signal_std: sf,
            noise_std: ratio * sf,
        },
        max_fit_steps: 100,
        ..GpSettings::default()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn adding_a_demonstration_never_increases_any_variance(
        demos in prop::collection::vec(demo(), 1..6),
        extra in demo(),
        queries in prop::collection::vec(point(), 1..8),
        settings in fixed(),
    ) {
        let gp = TrajectoryGp::fit(&demos, settings).unwrap();
        let mut more = gp.clone();
        more.add(&extra).unwrap();
        for (before, after) in gp.predict(&queries).iter().zip(more.predict(&queries)) {
            for (b, a) in before.std.iter().zip(&after.std) {
                prop_assert!((a - b).iter().all(|d| *d <= 1e-12), "{b} -> {a}");
            }
        }
    }

    #[test]
    fn incremental_adds_equal_a_fit_from_scratch(
        demos in prop::collection::vec(demo(), 2..7),
        queries in prop::collection::vec(point(), 1..5),
        optimize in any::<bool>(),
    ) {
        let settings = GpSettings { optimize, ..GpSettings::default() };
        let mut gp = TrajectoryGp::fit(&demos[..1], settings).unwrap();
        for d in &demos[1..] {
            gp.add(d).unwrap();
        }
        let scratch = TrajectoryGp::fit_with_kernel(&demos, settings, gp.kernel()).unwrap();
        for (a, b) in gp.predict(&queries).iter().zip(scratch.predict(&queries)) {
            for n in 0..N {
                prop_assert!((a.mean[n] - b.mean[n]).amax() < 1e-9);
                prop_assert!((a.std[n] - b.std[n]).amax() < 1e-9);
            }
        }
    }

    #[test]
    fn refit_equals_fit(demos in prop::collection::vec(demo(), 1..5), extra in demo()) {
        let mut gp = TrajectoryGp::fit(&demos, GpSettings::default()).unwrap();
        gp.add(&extra).unwrap();
        gp.refit().unwrap();
        let mut all = demos.clone();
        all.push(extra);
        let scratch = TrajectoryGp::fit(&all, GpSettings::default()).unwrap();
        prop_assert_eq!(gp.kernel(), scratch.kernel());
    }

    #[test]
    fn dmp_rollouts_do_not_depend_on_the_callers_steps(
        demo in demo(),
        goal in point(),
        steps in prop::collection::vec(0.0005..0.3f64, 1..40),
        duration in 0.5..4.0f64,
    ) {
        let dmp = CartesianDmp::fit(demo.positions(), DmpSettings::default()).unwrap();
        let mut reference = dmp.rollout(demo.start(), goal, duration).unwrap();
        let mut stepped = reference.clone();
        let mut t = 0.0;
        for dt in steps {
            t += dt;
            let p = stepped.advance_to(t);
            // A fresh rollout jumping straight to t lands on the same point.
            let mut direct = dmp.rollout(demo.start(), goal, duration).unwrap();
            prop_assert!((direct.advance_to(t) - p).norm() < 1e-9);
            prop_assert!((reference.advance_to(t) - p).norm() < 1e-9);
        }
        let end = dmp.rollout(demo.start(), goal, duration).unwrap().advance_to(duration);
        prop_assert!((end - goal).norm() < 5e-3, "end error {}", (end - goal).norm());
    }

    #[test]
    fn libraries_round_trip_exactly(demos in prop::collection::vec(demo(), 0..5), optimize in any::<bool>()) {
        let settings = GpSettings { optimize, ..GpSettings::default() };
        let gp = if demos.is_empty() {
            TrajectoryGp::new(N, settings).unwrap()
        } else {
            TrajectoryGp::fit(&demos, settings).unwrap()
        };
        let library = Library::from_gp(&gp);
        let loaded = Library::from_bytes(&library.to_bytes()).unwrap();
        prop_assert_eq!(loaded.n_samples(), library.n_samples());
        prop_assert_eq!(loaded.kernel(), library.kernel());
        for (a, b) in loaded.demonstrations().iter().zip(library.demonstrations()) {
            prop_assert_eq!(a.positions(), b.positions());
        }
        let q = [Vector3::new(0.5, 0.1, 0.2)];
        prop_assert_eq!(loaded.to_gp().unwrap().predict(&q), gp.predict(&q));
    }

    #[test]
    fn resampling_a_uniformly_moving_hand_is_exact(
        gaps in prop::collection::vec(0.001..0.05f64, 2..60),
        velocity in point(),
        n in 2..150usize,
    ) {
        let mut times = vec![0.0];
        for g in &gaps {
            times.push(times.last().unwrap() + g);
        }
        let start = Vector3::new(0.3, 0.0, 0.4);
        let positions: Vec<_> = times.iter().map(|t| start + velocity * *t).collect();
        prop_assume!(positions.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<f64>() >= 0.01);
        let demo = Demonstration::resample(&times, &positions, UnitQuaternion::identity(), n).unwrap();
        let span = times.last().unwrap();
        for (k, p) in demo.positions().iter().enumerate() {
            let t = span * k as f64 / (n - 1) as f64;
            prop_assert!((p - (start + velocity * t)).norm() < 1e-12);
        }
        prop_assert_eq!(demo.context(), *positions.last().unwrap());
    }
}
