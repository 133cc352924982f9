//! Inverse kinematics on the shipped arm (`models/arm/lwr.urdf`): success rate on
//! random reachable targets, joint limits, continuity along a moving target, the
//! null-space pull towards the rest posture, and bad targets.

use gpdmp_core::kinematics::{Arm, IkSettings, IkSolution, IkSolver};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The arm's HOME posture (models/src/arm.rs).
const HOME: [f64; 7] = [0.0, 0.6, 0.0, 1.3, 0.0, std::f64::consts::PI - 1.9, 0.0];

fn arm() -> Arm {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/arm/lwr.urdf");
    Arm::from_urdf_file(path, "tool").expect("the shipped URDF loads")
}

fn random_posture(arm: &Arm, rng: &mut ChaCha8Rng) -> Vec<f64> {
    arm.limits()
        .iter()
        .map(|&(lo, hi)| rng.random_range(lo..hi))
        .collect()
}

fn within_limits(arm: &Arm, q: &[f64]) -> bool {
    q.iter()
        .zip(arm.limits())
        .all(|(&v, &(lo, hi))| (lo..=hi).contains(&v))
}

/// Position and orientation error of `q` against `target`, computed here.
fn errors(arm: &Arm, q: &[f64], target: &Isometry3<f64>) -> (f64, f64) {
    let reached = arm.forward(q);
    (
        (reached.translation.vector - target.translation.vector).norm(),
        reached.rotation.angle_to(&target.rotation),
    )
}

fn max_step(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn solves_99_percent_of_random_reachable_targets_from_home() {
    let arm = arm();
    let solver = IkSolver::default();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut successes, mut restarted, mut iterations) = (0, 0, Vec::new());
    let trials = 1000;
    for _ in 0..trials {
        // The seed is HOME, never the posture the target came from.
        let target = arm.forward(&random_posture(&arm, &mut rng));
        let solution = solver.solve(&arm, &target, &HOME, &HOME);
        assert!(within_limits(&arm, &solution.q));
        let (position_error, orientation_error) = errors(&arm, &solution.q, &target);
        assert!((position_error - solution.position_error).abs() < 1e-12);
        assert!((orientation_error - solution.orientation_error).abs() < 1e-9);
        if position_error < 1e-4 && orientation_error < 1e-3 {
            successes += 1;
            assert!(solution.converged);
        }
        if solution.restarts > 0 {
            restarted += 1;
        }
        iterations.push(solution.iterations);
    }
    iterations.sort_unstable();
    println!(
        "IK: {successes}/{trials} solved, {restarted} needed restarts, iterations median {} max {}",
        iterations[trials / 2],
        iterations[trials - 1]
    );
    assert!(successes >= 990, "only {successes}/{trials} targets solved");
}

#[test]
fn joint_limits_are_never_violated() {
    let arm = arm();
    let solver = IkSolver::default();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let outside = [3.5, -3.0, 3.5, -2.5, 3.5, 2.5, -3.5];
    for k in 0..200 {
        let mut target = arm.forward(&random_posture(&arm, &mut rng));
        if k % 2 == 0 {
            // Out of reach: the solver stretches towards it, against the limits.
            target.translation.vector *= 2.0;
        }
        // Seeds and rest postures outside the limits are clamped, not trusted.
        let seed = if k % 3 == 0 {
            outside.to_vec()
        } else {
            random_posture(&arm, &mut rng)
        };
        let solution = solver.solve(&arm, &target, &seed, &outside);
        assert!(within_limits(&arm, &solution.q), "q = {:?}", solution.q);
    }
}

#[test]
fn small_target_steps_give_small_joint_steps() {
    let arm = arm();
    let solver = IkSolver::default();
    let start = arm.forward(&HOME);
    let turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.4);
    let shift = Vector3::new(-0.15, 0.25, 0.1);
    let steps = 400;
    let mut previous = HOME.to_vec();
    let mut largest = 0.0_f64;
    for k in 1..=steps {
        // A straight 0.3 m line with a 0.4 rad turn, 0.75 mm and 1 mrad per step.
        let s = k as f64 / steps as f64;
        let target = Isometry3::from_parts(
            Translation3::from(start.translation.vector + shift * s),
            UnitQuaternion::identity().slerp(&turn, s) * start.rotation,
        );
        let solution = solver.solve(&arm, &target, &previous, &HOME);
        assert!(solution.converged, "step {k}: {solution:?}");
        assert_eq!(solution.restarts, 0, "step {k} needed a restart");
        largest = largest.max(max_step(&solution.q, &previous));
        previous = solution.q;
    }
    println!("largest joint step along the path: {largest:.5} rad");
    assert!(
        largest < 0.01,
        "a joint jumped by {largest} rad for a sub-mm target step"
    );
}

#[test]
fn tracking_past_the_workspace_boundary_stays_continuous() {
    let arm = arm();
    let change = 0.004;
    let solver = IkSolver::new(IkSettings::tracking(change));
    let start = arm.forward(&HOME);
    // A 4 s reach sampled every 2 ms whose second half lies beyond the reach of the
    // stretched arm: the exact solutions near the boundary are far apart.
    let shift = Vector3::new(0.05, 0.45, -0.2);
    let turn = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.2);
    let steps = 2000;
    let mut previous = HOME.to_vec();
    let mut unconverged = 0;
    for k in 1..=steps {
        let t = k as f64 / steps as f64;
        let s = t * t * t * (10.0 - 15.0 * t + 6.0 * t * t);
        let target = Isometry3::from_parts(
            Translation3::from(start.translation.vector + shift * s),
            UnitQuaternion::identity().slerp(&turn, s) * start.rotation,
        );
        let solution = solver.solve(&arm, &target, &previous, &HOME);
        assert!(
            max_step(&solution.q, &previous) <= change + 1e-12,
            "step {k}"
        );
        assert!(within_limits(&arm, &solution.q));
        assert_eq!(solution.restarts, 0);
        let (position_error, _) = errors(&arm, &solution.q, &target);
        assert!((position_error - solution.position_error).abs() < 1e-12);
        if !solution.converged {
            unconverged += 1;
        }
        previous = solution.q;
    }
    // The end of the path is out of reach, so the shortfall must show.
    assert!(unconverged > 100, "only {unconverged} steps unconverged");
    let end = arm.forward(&previous);
    let goal = start.translation.vector + shift;
    assert!((end.translation.vector - goal).norm() > 0.01);
}

#[test]
fn the_posture_drifts_to_rest_in_the_null_space() {
    let arm = arm();
    let target = arm.forward(&HOME);
    // The same hand pose with the elbow swung out: solve with a rest posture of the
    // displaced seed and no pull, so the arm stays there.
    let displaced: Vec<f64> = HOME
        .iter()
        .zip([0.4, 0.0, -0.6, 0.0, 0.5, 0.0, 0.3])
        .map(|(q, d)| q + d)
        .collect();
    let stay = IkSolver::new(IkSettings {
        rest_gain: 0.0,
        ..IkSettings::default()
    });
    let start = stay.solve(&arm, &target, &displaced, &displaced);
    assert!(start.converged);
    let distance = |q: &[f64]| {
        q.iter()
            .zip(&HOME)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let initial = distance(&start.q);
    assert!(
        initial > 0.3,
        "the seed posture must differ from HOME ({initial})"
    );

    let solver = IkSolver::new(IkSettings {
        rest_gain: 0.05,
        ..IkSettings::default()
    });
    let mut q = start.q;
    for _ in 0..300 {
        let solution: IkSolution = solver.solve(&arm, &target, &q, &HOME);
        assert!(solution.converged);
        assert!(max_step(&solution.q, &q) < 0.05);
        q = solution.q;
    }
    let (position_error, orientation_error) = errors(&arm, &q, &target);
    assert!(position_error < 1e-6 && orientation_error < 1e-5);
    let last = distance(&q);
    println!("distance to rest: {initial:.3} -> {last:.4} rad");
    assert!(
        last < 0.05 * initial,
        "the posture stayed {last} rad from rest"
    );
}

#[test]
fn unreachable_targets_report_the_closest_posture_honestly() {
    let arm = arm();
    // The shoulder is 0.3105 m up and the arm reaches 0.948 m beyond it; the target
    // orientation points the tool away from the shoulder, so the best the arm can do
    // is to stretch towards the target.
    let shoulder = Vector3::new(0.0, 0.0, 0.3105);
    let position = Vector3::new(2.0, 0.5, 0.3);
    let pointing = UnitQuaternion::rotation_between(&Vector3::z(), &(position - shoulder)).unwrap();
    let target = Isometry3::from_parts(Translation3::from(position), pointing);
    let solution = IkSolver::default().solve(&arm, &target, &HOME, &HOME);
    assert!(!solution.converged);
    assert!(within_limits(&arm, &solution.q));
    let (position_error, orientation_error) = errors(&arm, &solution.q, &target);
    assert!((position_error - solution.position_error).abs() < 1e-12);
    assert!((orientation_error - solution.orientation_error).abs() < 1e-9);
    let gap = (target.translation.vector - shoulder).norm() - 0.948;
    assert!(solution.position_error >= gap - 1e-9);
    assert!(
        solution.position_error < gap + 0.05,
        "{} vs gap {gap}",
        solution.position_error
    );
}

#[test]
fn non_finite_targets_return_the_seed_unconverged() {
    let arm = arm();
    let solver = IkSolver::default();
    let mut seed = HOME.to_vec();
    seed[0] = 4.0; // clamped to the limit
    for target in [
        Isometry3::translation(f64::NAN, 0.0, 0.5),
        Isometry3::translation(0.5, f64::INFINITY, 0.5),
    ] {
        let solution = solver.solve(&arm, &target, &seed, &HOME);
        assert!(!solution.converged);
        assert_eq!(solution.iterations, 0);
        assert!(solution.position_error.is_infinite());
        assert!((solution.q[0] - arm.limits()[0].1).abs() < 1e-15);
        assert_eq!(solution.q[1..], HOME[1..]);
    }
}

#[test]
fn non_finite_seed_values_start_from_rest() {
    let arm = arm();
    let target = arm.forward(&[0.3, 0.8, -0.2, 1.1, 0.4, 0.9, -0.5]);
    let mut seed = HOME.to_vec();
    seed[2] = f64::NAN;
    seed[5] = f64::NEG_INFINITY;
    let solution = IkSolver::default().solve(&arm, &target, &seed, &HOME);
    assert!(solution.converged, "{solution:?}");
    assert!(solution.q.iter().all(|v| v.is_finite()));
}

#[test]
fn a_seed_that_solves_the_target_stays_put() {
    let arm = arm();
    let q = [0.3, 0.8, -0.2, 1.1, 0.4, 0.9, -0.5];
    let solution = IkSolver::default().solve(&arm, &arm.forward(&q), &q, &q);
    assert!(solution.converged);
    // Only the secondary-motion iteration runs, and with rest = seed it moves nothing.
    assert_eq!(solution.iterations, 1);
    assert!(max_step(&solution.q, &q) < 1e-9);
}

#[test]
#[should_panic(expected = "IK seed has 3 values, the arm has 7 joints")]
fn a_seed_of_the_wrong_length_is_a_bug() {
    let arm = arm();
    IkSolver::default().solve(&arm, &arm.forward(&HOME), &[0.0; 3], &HOME);
}
