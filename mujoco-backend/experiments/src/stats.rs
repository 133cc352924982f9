//! The statistics of the report, one definition each: mean, population standard
//! deviation, type-7 quantiles and median, the Student-t interval of a mean, and the
//! cluster (percentile) bootstrap.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Bootstrap resamples per interval.
const BOOTSTRAP_SAMPLES: usize = 2000;
/// Seed of the bootstrap's generator: the report is reproducible.
const BOOTSTRAP_SEED: u64 = 0x5eed;

/// A statistic with its 95 % bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub estimate: f64,
    pub low: f64,
    pub high: f64,
}

/// Arithmetic mean (NaN for no values).
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// Population standard deviation (divides by n).
pub fn std_dev(values: &[f64]) -> f64 {
    let m = mean(values);
    (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
}

/// The q-quantile of sorted, non-empty `values`, interpolating linearly between order
/// statistics (the common "type 7" definition).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let position = q * (sorted.len() - 1) as f64;
    let (below, above) = (position.floor() as usize, position.ceil() as usize);
    let w = position - below as f64;
    sorted[below] * (1.0 - w) + sorted[above] * w
}

/// Median of non-empty `values` (in any order).
pub fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    }
}

/// The 95 % confidence interval of the mean of `values` (Student-t with n − 1 degrees
/// of freedom, sample standard deviation); `None` for fewer than two values.
pub fn mean_interval(values: &[f64]) -> Option<(f64, f64)> {
    let n = values.len();
    if n < 2 {
        return None;
    }
    let m = mean(values);
    let s = (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let half = gpdmp_core::gp::student_t_central_quantile(0.95, n - 1) * s / (n as f64).sqrt();
    Some((m - half, m + half))
}

/// `statistic` on all items of all clusters, and its 2.5 % and 97.5 % percentiles over
/// [`BOOTSTRAP_SAMPLES`] resamples of the clusters with replacement (a cluster
/// bootstrap: items of one cluster are not independent). With one cluster the interval
/// is the estimate itself: there is nothing to resample.
pub fn bootstrap<T: Copy>(clusters: &[Vec<T>], statistic: impl Fn(&[T]) -> f64) -> Interval {
    let all: Vec<T> = clusters.iter().flatten().copied().collect();
    let estimate = statistic(&all);
    if clusters.len() < 2 {
        return Interval {
            estimate,
            low: estimate,
            high: estimate,
        };
    }
    let mut rng = ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
    let mut values: Vec<f64> = (0..BOOTSTRAP_SAMPLES)
        .map(|_| {
            let sample: Vec<T> = (0..clusters.len())
                .flat_map(|_| {
                    clusters[rng.random_range(0..clusters.len())]
                        .iter()
                        .copied()
                })
                .collect();
            statistic(&sample)
        })
        .collect();
    values.sort_by(f64::total_cmp);
    Interval {
        estimate,
        low: quantile(&values, 0.025),
        high: quantile(&values, 0.975),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_and_quantiles_follow_their_definitions() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(mean(&v), 2.5);
        assert!((std_dev(&v) - 1.25f64.sqrt()).abs() < 1e-15);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert!((quantile(&v, 0.5) - 2.5).abs() < 1e-15);
        assert!((quantile(&v, 0.9) - 3.7).abs() < 1e-12);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(mean_interval(&[1.0]), None);
        // n = 2: s = √2, so the half width t·s/√n is t(0.975, 1 dof) = 12.706.
        let (low, high) = mean_interval(&[1.0, 3.0]).unwrap();
        assert!((low + high - 4.0).abs() < 1e-12);
        assert!((high - low - 2.0 * 12.706).abs() < 1e-2, "{low} {high}");
    }

    #[test]
    fn the_bootstrap_resamples_clusters_and_one_cluster_has_no_spread() {
        let one = bootstrap(&[vec![1.0, 2.0]], |s: &[f64]| mean(s));
        assert_eq!((one.estimate, one.low, one.high), (1.5, 1.5, 1.5));
        let clusters = vec![vec![0.0], vec![1.0], vec![2.0], vec![3.0]];
        let b = bootstrap(&clusters, |s: &[f64]| mean(s));
        assert_eq!(b.estimate, 1.5);
        assert!(b.low < b.estimate && b.estimate < b.high, "{b:?}");
        assert!(b.low >= 0.0 && b.high <= 3.0);
    }
}
