//! Which demonstration to request next among candidate contexts (Algorithm 1, line 8).
//!
//! Every policy may only request a candidate the learner is not confident about
//! (`u ≥ u_trig`, Eq. 5) and returns `None` when all candidates are below the
//! threshold. With an empty library the first request is uniformly random for every
//! policy, as in the paper (Sec. 4.1: "the robot randomly selected one object for the
//! first demonstration").

use nalgebra::Vector3;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::gp::TrajectoryGp;

/// The request policies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RequestPolicy {
    /// The candidate with the largest uncertainty (paper, Sec. 4.1).
    MostUncertain,
    /// A candidate drawn uniformly (the paper's baseline, Fig. 6b).
    UniformRandom,
    /// The candidate whose demonstration is expected to lower the summed uncertainty
    /// of all candidates most (beyond the paper; see [`expected_totals`]).
    GreatestExpectedReduction,
}

/// For every candidate c, the summed uncertainty `Σ_j u_j` of all candidates after a
/// demonstration at c, computed exactly before the demonstration exists
/// ([`TrajectoryGp::uncertainties_after_demonstration`]).
pub fn expected_totals(gp: &TrajectoryGp, candidates: &[Vector3<f64>]) -> Vec<f64> {
    let after = gp.uncertainties_after_demonstration(candidates);
    (0..candidates.len())
        .map(|c| (0..candidates.len()).map(|j| after[(c, j)]).sum())
        .collect()
}

/// The index of the candidate to request a demonstration for, or `None` when every
/// candidate's uncertainty is below `u_trig`. Ties go to the lowest index.
pub fn next_request(
    policy: RequestPolicy,
    gp: &TrajectoryGp,
    candidates: &[Vector3<f64>],
    u_trig: f64,
    rng: &mut ChaCha8Rng,
) -> Option<usize> {
    let uncertainties = gp.uncertainties(candidates);
    let eligible: Vec<usize> = (0..candidates.len())
        .filter(|&c| uncertainties[c] >= u_trig)
        .collect();
    if eligible.is_empty() {
        return None;
    }
    let random = |rng: &mut ChaCha8Rng| eligible[rng.random_range(0..eligible.len())];
    if gp.n_demos() == 0 {
        return Some(random(rng));
    }
    match policy {
        RequestPolicy::UniformRandom => Some(random(rng)),
        RequestPolicy::MostUncertain => first_best(&eligible, |c| -uncertainties[c]),
        RequestPolicy::GreatestExpectedReduction => {
            let totals = expected_totals(gp, candidates);
            first_best(&eligible, |c| totals[c])
        }
    }
}

/// The first index of `among` with the smallest `cost`.
fn first_best(among: &[usize], cost: impl Fn(usize) -> f64) -> Option<usize> {
    among.iter().copied().fold(None, |best, c| match best {
        Some(b) if cost(b) <= cost(c) => Some(b),
        _ => Some(c),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demonstration::Demonstration;
    use crate::gp::{GpSettings, Hyperparameters};
    use nalgebra::UnitQuaternion;
    use rand::SeedableRng;

    fn demo_to(goal: Vector3<f64>, n: usize) -> Demonstration {
        let start = Vector3::new(0.3, 0.0, 0.4);
        let positions = (0..n)
            .map(|k| {
                let s = k as f64 / (n - 1) as f64;
                start + (goal - start) * (3.0 * s * s - 2.0 * s * s * s)
            })
            .collect();
        Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap()
    }

    fn fixed() -> GpSettings {
        GpSettings {
            optimize: false,
            initial: Hyperparameters {
                length_scales: [0.25, 0.3, 0.2],
                signal_std: 0.1,
                noise_std: 0.01,
            },
            max_fit_steps: 100,
            ..GpSettings::default()
        }
    }

    fn candidates() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(0.6, 0.2, 0.1),
            Vector3::new(0.55, 0.25, 0.12),
            Vector3::new(0.5, -0.3, 0.2),
            Vector3::new(0.7, 0.0, 0.3),
            Vector3::new(0.4, 0.35, 0.05),
            Vector3::new(0.2, -0.2, 0.0),
        ]
    }

    #[test]
    fn expected_totals_equal_brute_force_demonstrations() {
        let cands = candidates();
        let mut gp = TrajectoryGp::new(20, fixed()).unwrap();
        gp.add(&demo_to(cands[0], 20)).unwrap();
        let totals = expected_totals(&gp, &cands);
        for (c, total) in totals.iter().enumerate() {
            let mut after = gp.clone();
            after.add(&demo_to(cands[c], 20)).unwrap();
            let brute: f64 = after.uncertainties(&cands).iter().sum();
            assert!(
                (total - brute).abs() < 1e-12,
                "candidate {c}: {total} vs {brute}"
            );
        }
    }

    #[test]
    fn expected_totals_of_an_empty_library_are_finite_reductions() {
        let cands = candidates();
        let gp = TrajectoryGp::new(20, fixed()).unwrap();
        let now: f64 = gp.uncertainties(&cands).iter().sum();
        for (c, total) in expected_totals(&gp, &cands).iter().enumerate() {
            let mut after = gp.clone();
            after.add(&demo_to(cands[c], 20)).unwrap();
            let brute: f64 = after.uncertainties(&cands).iter().sum();
            assert!(total.is_finite() && *total < now);
            assert!((total - brute).abs() < 1e-12);
        }
    }

    #[test]
    fn greatest_expected_reduction_picks_the_brute_force_best() {
        let cands = candidates();
        let mut gp = TrajectoryGp::new(20, fixed()).unwrap();
        gp.add(&demo_to(cands[3], 20)).unwrap();
        let u = gp.uncertainties(&cands);
        let brute_best = (0..cands.len()).filter(|&c| u[c] >= 0.09).min_by(|&a, &b| {
            let total = |c: usize| {
                let mut after = gp.clone();
                after.add(&demo_to(cands[c], 20)).unwrap();
                after.uncertainties(&cands).iter().sum::<f64>()
            };
            total(a).total_cmp(&total(b))
        });
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(
            next_request(
                RequestPolicy::GreatestExpectedReduction,
                &gp,
                &cands,
                0.09,
                &mut rng
            ),
            brute_best
        );
        assert!(brute_best.is_some());
    }

    #[test]
    fn most_uncertain_picks_the_largest_u() {
        let cands = candidates();
        let mut gp = TrajectoryGp::new(20, fixed()).unwrap();
        gp.add(&demo_to(cands[0], 20)).unwrap();
        let u = gp.uncertainties(&cands);
        let largest = (0..cands.len())
            .max_by(|&a, &b| u[a].total_cmp(&u[b]))
            .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(
            next_request(RequestPolicy::MostUncertain, &gp, &cands, 0.09, &mut rng),
            Some(largest)
        );
    }

    #[test]
    fn only_uncertain_candidates_are_requested_and_none_when_all_are_confident() {
        let cands = candidates();
        let mut gp = TrajectoryGp::new(20, fixed()).unwrap();
        gp.add(&demo_to(cands[0], 20)).unwrap();
        let u = gp.uncertainties(&cands);
        let u_trig = (u[0] + u[1..].iter().copied().fold(f64::INFINITY, f64::min)) / 2.0;
        assert!(u[0] < u_trig);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for policy in [
            RequestPolicy::MostUncertain,
            RequestPolicy::UniformRandom,
            RequestPolicy::GreatestExpectedReduction,
        ] {
            for _ in 0..50 {
                let c = next_request(policy, &gp, &cands, u_trig, &mut rng).unwrap();
                assert!(u[c] >= u_trig);
            }
            assert_eq!(next_request(policy, &gp, &cands, 10.0, &mut rng), None);
        }
    }

    #[test]
    fn random_requests_are_uniform_and_reproducible_from_the_seed() {
        let cands = candidates();
        let gp = TrajectoryGp::new(20, fixed()).unwrap();
        let mut counts = [0usize; 6];
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let draws: Vec<_> = (0..6000)
            .map(|_| {
                next_request(RequestPolicy::MostUncertain, &gp, &cands, 0.09, &mut rng).unwrap()
            })
            .collect();
        for c in &draws {
            counts[*c] += 1;
        }
        // Empty library: every policy draws uniformly; 6000 draws, 1000 expected each.
        assert!(
            counts.iter().all(|&n| (850..1150).contains(&n)),
            "{counts:?}"
        );
        let mut again = ChaCha8Rng::seed_from_u64(42);
        let repeat: Vec<_> = (0..6000)
            .map(|_| {
                next_request(RequestPolicy::MostUncertain, &gp, &cands, 0.09, &mut again).unwrap()
            })
            .collect();
        assert_eq!(draws, repeat);
    }
}
