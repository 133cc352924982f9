//! The core modules together, as Algorithm 1 uses them: demonstrations → GP → Eq. 5 →
//! DMP on the GP mean → rollout to the context; and the active request loop on a
//! synthetic teacher.

use gpdmp_core::demonstration::Demonstration;
use gpdmp_core::dmp::{CartesianDmp, DmpSettings};
use gpdmp_core::gp::{GpSettings, TrajectoryGp};
use gpdmp_core::policy::{RequestPolicy, next_request};
use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const U_TRIG: f64 = 0.09;
const N: usize = 100;

fn home() -> Vector3<f64> {
    Vector3::new(0.35, 0.0, 0.45)
}

/// A synthetic teacher: a minimum-jerk reach from home to `goal`, lifted over an
/// obstacle by an amount that depends smoothly on where the goal is, recorded at an
/// irregular 100-150 Hz and resampled.
fn teach(goal: Vector3<f64>) -> Demonstration {
    let duration = 2.0;
    let mut times = Vec::new();
    let mut t = 0.0;
    let mut k = 0;
    while t < duration {
        times.push(t);
        t += 0.007 + 0.002 * ((k as f64) * 0.37).sin().abs();
        k += 1;
    }
    times.push(duration);
    let lift = 0.08 + 0.15 * (goal.y + 0.4).clamp(0.0, 0.8);
    let positions: Vec<_> = times
        .iter()
        .map(|t| {
            let s = t / duration;
            let progress = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            home()
                + (goal - home()) * progress
                + Vector3::new(0.0, 0.0, lift) * (std::f64::consts::PI * s).sin().powi(2)
        })
        .collect();
    Demonstration::resample(&times, &positions, UnitQuaternion::identity(), N).unwrap()
}

/// Ten objects on a shelf and in a toolbox (after the paper's Fig. 3).
fn objects() -> Vec<Vector3<f64>> {
    vec![
        Vector3::new(0.65, 0.35, 0.45),
        Vector3::new(0.65, 0.2, 0.45),
        Vector3::new(0.65, 0.35, 0.2),
        Vector3::new(0.65, 0.15, 0.2),
        Vector3::new(0.5, -0.3, 0.05),
        Vector3::new(0.55, -0.35, 0.05),
        Vector3::new(0.6, -0.3, 0.05),
        Vector3::new(0.45, -0.4, 0.1),
        Vector3::new(0.6, -0.45, 0.1),
        Vector3::new(0.7, 0.0, 0.3),
    ]
}

#[test]
fn dmp_on_the_gp_mean_reaches_the_context_and_follows_the_mean() {
    let demos: Vec<_> = objects()[..5].iter().map(|g| teach(*g)).collect();
    let gp = TrajectoryGp::fit(&demos, GpSettings::default()).unwrap();
    let context = Vector3::new(0.62, 0.1, 0.3);
    let prediction = &gp.predict(&[context])[0];
    let dmp = CartesianDmp::fit(&prediction.mean, DmpSettings::default()).unwrap();
    let duration = 2.0;
    let rollout = dmp.rollout(prediction.mean[0], context, duration).unwrap();
    let samples = rollout.sample(duration / (N - 1) as f64).unwrap();
    let end_error = (samples[N - 1] - context).norm();
    assert!(end_error < 1e-3, "end error {end_error} m");
    // Goal moved from the GP mean's end to the context: the rollout departs from the
    // mean by at most that shift.
    let shift = (prediction.mean[N - 1] - context).norm();
    let worst = samples
        .iter()
        .zip(&prediction.mean)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(
        worst <= shift + 2e-3,
        "deviation {worst} m for a goal shift of {shift} m"
    );
}

#[test]
fn shared_hyperparameters_keep_the_mean_as_smooth_as_the_demonstrations() {
    // docs/design.md §5: per-step hyperparameters gave means with second differences ~10x
    // those of the demonstrations. With shared ones the mean is a fixed linear
    // combination of the demonstrations (plus the constant prior), so it cannot be
    // rougher than its weights allow.
    let demos: Vec<_> = objects().iter().step_by(2).map(|g| teach(*g)).collect();
    let gp = TrajectoryGp::fit(&demos, GpSettings::default()).unwrap();
    let roughness = |p: &[Vector3<f64>]| {
        p.windows(3)
            .map(|w| (w[2] - 2.0 * w[1] + w[0]).norm())
            .fold(0.0, f64::max)
    };
    let demo_roughness = demos
        .iter()
        .map(|d| roughness(d.positions()))
        .fold(0.0, f64::max);
    for context in [
        Vector3::new(0.6, 0.0, 0.25),
        Vector3::new(0.55, -0.2, 0.15),
        Vector3::new(0.66, 0.28, 0.35),
    ] {
        let mean = &gp.predict(&[context])[0].mean;
        let r = roughness(mean);
        assert!(
            r < 2.0 * demo_roughness,
            "mean roughness {r} vs demonstrations {demo_roughness}"
        );
    }
}

#[test]
fn active_requests_make_every_object_confident_and_each_request_pays_off() {
    for policy in [
        RequestPolicy::MostUncertain,
        RequestPolicy::GreatestExpectedReduction,
    ] {
        let objects = objects();
        let mut gp = TrajectoryGp::new(N, GpSettings::default()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut requests = Vec::new();
        while let Some(c) = next_request(policy, &gp, &objects, U_TRIG, &mut rng) {
            assert!(
                !requests.contains(&c),
                "{policy:?} asked twice for object {c}"
            );
            requests.push(c);
            gp.add(&teach(objects[c])).unwrap();
            gp.refit().unwrap();
            assert!(gp.uncertainties(&objects[c..=c])[0] < U_TRIG);
            assert!(requests.len() <= objects.len());
        }
        assert!(gp.uncertainties(&objects).iter().all(|u| *u < U_TRIG));
        // Fewer demonstrations than objects: the GP generalises to the others.
        assert!(
            requests.len() < objects.len(),
            "{policy:?} requested all of {requests:?}"
        );
    }
}
