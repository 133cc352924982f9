//! Is the uncertainty honest? Compares the learner's u (Eq. 5) of each generalised
//! trajectory with its true error against a ground truth ([`Truth`]): the recording of
//! the teacher's noise-free demonstration (what the learner predicts) or the teacher's
//! noise-free intended path.
//!
//! The true error is measured the way Eq. 5 measures uncertainty: per time step the
//! sum of the absolute errors of the three axes, averaged over the N steps. For a
//! Gaussian prediction with the stated σ, E|e| = σ·√(2/π) per axis, so a calibrated
//! model has error / u ≈ 0.80 on average ([`CALIBRATED_RATIO`]).
//!
//! Two errors are kept per trajectory: the *raw* one at equal normalised time — what
//! the time-indexed GP (Sec. 3.1) claims to predict, on the time base the FMU uses
//! after trimming idle head and tail ([`moving_part`]) — and the *time-aligned* one at
//! equal fractions of arc length ([`resample_by_arc_length`]), which measures the
//! path's shape alone and tells how much of the raw error is timing.

use serde::{Deserialize, Serialize};

use super::data::{CalibrationPair, Point3, Truth};
use crate::stats::quantile;

/// E[error] / u for errors drawn from the predicted Gaussians: √(2/π).
pub const CALIBRATED_RATIO: f64 = 0.797_884_560_802_865_4;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CalibrationError {
    #[error("no calibration pairs")]
    Empty,
    #[error("pair {index} has a non-finite or negative value (u {uncertainty}, error {error})")]
    BadPair {
        index: usize,
        uncertainty: f64,
        error: f64,
    },
    #[error("u_trig must be positive and finite, got {0}")]
    BadThreshold(f64),
    #[error("at least one bin is needed")]
    NoBins,
    #[error("trajectories differ in length: predicted {predicted}, intended {intended}")]
    LengthMismatch { predicted: usize, intended: usize },
    #[error("a path needs at least two points to be resampled, got {0}")]
    PathTooShort(usize),
}

/// The true error of a predicted trajectory against the intended one, both sampled
/// at the same normalised times: (1/N) Σ_n (|Δx_n| + |Δy_n| + |Δz_n|), in metres.
pub fn trajectory_error(
    predicted: &[Point3],
    intended: &[Point3],
) -> Result<f64, CalibrationError> {
    if predicted.len() != intended.len() || predicted.is_empty() {
        return Err(CalibrationError::LengthMismatch {
            predicted: predicted.len(),
            intended: intended.len(),
        });
    }
    let total: f64 = predicted
        .iter()
        .zip(intended)
        .map(|(p, q)| (0..3).map(|axis| (p[axis] - q[axis]).abs()).sum::<f64>())
        .sum();
    Ok(total / predicted.len() as f64)
}

/// Two paths sampled at the same normalised times: the mean and the largest summed
/// axis distance |Δx| + |Δy| + |Δz| of a step (m), the mean being [`trajectory_error`].
pub fn step_distances(a: &[Point3], b: &[Point3]) -> Result<(f64, f64), CalibrationError> {
    let largest = a
        .iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|axis| (p[axis] - q[axis]).abs()).sum::<f64>())
        .fold(0.0, f64::max);
    Ok((trajectory_error(a, b)?, largest))
}

/// Resamples a path to `n` points uniformly in normalised time (linear
/// interpolation between samples), as the learner does with demonstrations.
pub fn resample(path: &[Point3], n: usize) -> Result<Vec<Point3>, CalibrationError> {
    if path.len() < 2 || n < 2 {
        return Err(CalibrationError::PathTooShort(path.len().min(n)));
    }
    let last = (path.len() - 1) as f64;
    Ok((0..n)
        .map(|i| {
            let s = i as f64 / (n - 1) as f64 * last;
            let k = (s.floor() as usize).min(path.len() - 2);
            let w = s - k as f64;
            std::array::from_fn(|axis| path[k][axis] * (1.0 - w) + path[k + 1][axis] * w)
        })
        .collect())
}

/// The moving part of a path sampled every `period` s, exactly as the FMU keeps it of
/// a recording before it resamples ([`gpdmp_core::demonstration::trim_idle`] with the
/// FMU parameter `demo.trim_speed`).
pub fn moving_part(path: &[Point3], period: f64, trim_speed: f64) -> Vec<Point3> {
    let times: Vec<f64> = (0..path.len()).map(|k| k as f64 * period).collect();
    let positions: Vec<nalgebra::Vector3<f64>> =
        path.iter().map(|p| nalgebra::Vector3::from(*p)).collect();
    let (_, kept) = gpdmp_core::demonstration::trim_idle(&times, &positions, trim_speed);
    kept.iter().map(|p| [p.x, p.y, p.z]).collect()
}

/// Resamples a path to `n` points at equal fractions of its arc length (linear
/// interpolation), so that two paths of the same shape but different timing agree. A
/// path that does not move is returned as `n` copies of its first point.
pub fn resample_by_arc_length(path: &[Point3], n: usize) -> Result<Vec<Point3>, CalibrationError> {
    if path.len() < 2 || n < 2 {
        return Err(CalibrationError::PathTooShort(path.len().min(n)));
    }
    let distance = |a: &Point3, b: &Point3| {
        (0..3)
            .map(|axis| (a[axis] - b[axis]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let mut cumulative = vec![0.0];
    for w in path.windows(2) {
        cumulative.push(cumulative[cumulative.len() - 1] + distance(&w[0], &w[1]));
    }
    let total = cumulative[cumulative.len() - 1];
    if total <= 0.0 {
        return Ok(vec![path[0]; n]);
    }
    let mut segment = 0;
    Ok((0..n)
        .map(|i| {
            let s = total * i as f64 / (n - 1) as f64;
            while segment + 2 < path.len() && cumulative[segment + 1] < s {
                segment += 1;
            }
            let length = cumulative[segment + 1] - cumulative[segment];
            let w = if length > 0.0 {
                ((s - cumulative[segment]) / length).clamp(0.0, 1.0)
            } else {
                0.0
            };
            std::array::from_fn(|axis| {
                path[segment][axis] * (1.0 - w) + path[segment + 1][axis] * w
            })
        })
        .collect())
}

/// The time-aligned error of two paths: both resampled to `n` points by arc length,
/// each point's smallest summed axis error to any point of the other path, averaged
/// over the points and over both directions. Any re-timing of either path leaves it
/// unchanged: it is the error of the path's shape alone. It is not a bound on the raw
/// error: a path that creeps or oscillates slightly keeps its time base but gains
/// arc length, which shifts the arc-length samples.
pub fn aligned_error(a: &[Point3], b: &[Point3], n: usize) -> Result<f64, CalibrationError> {
    let (a, b) = (resample_by_arc_length(a, n)?, resample_by_arc_length(b, n)?);
    let l1 = |p: &Point3, q: &Point3| (0..3).map(|axis| (p[axis] - q[axis]).abs()).sum::<f64>();
    let one_way = |from: &[Point3], to: &[Point3]| {
        from.iter()
            .map(|p| to.iter().map(|q| l1(p, q)).fold(f64::INFINITY, f64::min))
            .sum::<f64>()
            / from.len() as f64
    };
    Ok(0.5 * (one_way(&a, &b) + one_way(&b, &a)))
}

/// Points at which executed paths are compared with the intended ones.
pub const PATH_COMPARISON_POINTS: usize = 100;

/// An executed path against the intended one, both sampled every `period` s: (raw,
/// time-aligned) error, raw at equal normalised time after trimming both as the FMU
/// trims recordings, time-aligned at equal fractions of arc length.
pub fn path_errors(
    executed: &[Point3],
    intended: &[Point3],
    period: f64,
    trim_speed: f64,
) -> Result<(f64, f64), CalibrationError> {
    let n = PATH_COMPARISON_POINTS;
    let (executed, intended) = (
        moving_part(executed, period, trim_speed),
        moving_part(intended, period, trim_speed),
    );
    Ok((
        trajectory_error(&resample(&executed, n)?, &resample(&intended, n)?)?,
        aligned_error(&executed, &intended, n)?,
    ))
}

/// How many of a prediction's (step, axis) errors lie within the central intervals
/// that hold a Gaussian's 1σ and 2σ probability (68.3 % and 95.4 %) of the predictive
/// distribution actually used: `half_widths` are those intervals' half-widths in units
/// of the reported σ (`gpdmp_core::gp::PredictiveShape::interval_half_width`).
pub fn interval_hits(
    predicted: &[Point3],
    std: &[Point3],
    truth: &[Point3],
    half_widths: [f64; 2],
) -> Result<IntervalHits, CalibrationError> {
    if predicted.len() != truth.len() || std.len() != truth.len() {
        return Err(CalibrationError::LengthMismatch {
            predicted: predicted.len(),
            intended: truth.len(),
        });
    }
    let n = truth.len();
    let mut hits = IntervalHits::default();
    for (step, ((p, s), t)) in predicted.iter().zip(std).zip(truth).enumerate() {
        for axis in 0..3 {
            let error = (p[axis] - t[axis]).abs();
            for (k, width) in half_widths.into_iter().enumerate() {
                let hit = usize::from(error <= width * s[axis]);
                hits.total[k] += hit;
                hits.quarters[quarter_of(step, n)][k] += hit;
                hits.axes[axis][k] += hit;
            }
        }
    }
    Ok(hits)
}

/// The quarter of the path (0-3) that step `step` of `n` lies in: the first quarter
/// starts at the hand's start, the last ends on the goal.
pub fn quarter_of(step: usize, n: usize) -> usize {
    (4 * step / n.max(1)).min(3)
}

/// A prediction's (step, axis) errors within the 1σ- and 2σ-probability intervals
/// (index 0 and 1): in all, in each quarter of the path ([`quarter_of`]) and on each
/// axis, so that a calibrated total cannot hide a path that is overconfident in one
/// part and underconfident in another.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IntervalHits {
    pub total: [usize; 2],
    pub quarters: [[usize; 2]; 4],
    pub axes: [[usize; 2]; 3],
}

impl IntervalHits {
    /// The hits of every part: the four quarters, then the three axes.
    pub fn parts(&self) -> [[usize; 2]; 7] {
        let mut parts = [[0; 2]; 7];
        parts[..4].copy_from_slice(&self.quarters);
        parts[4..].copy_from_slice(&self.axes);
        parts
    }
}

/// One bin of u in the calibration table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationBin {
    pub u_low: f64,
    pub u_high: f64,
    pub count: usize,
    pub mean_uncertainty: f64,
    pub mean_error: f64,
    pub max_error: f64,
    /// Fraction of the bin's trajectories whose true error exceeds `u_trig`.
    pub fraction_beyond_threshold: f64,
}

/// The calibration of a set of (u, true error) pairs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSummary {
    pub count: usize,
    pub confident: usize,
    /// Confident trajectories whose true error exceeds `u_trig`.
    pub confident_beyond_threshold: usize,
    /// `confident_beyond_threshold / confident`; `None` without confident ones.
    pub confident_beyond_fraction: Option<f64>,
    pub ratio_median: f64,
    pub ratio_p90: f64,
    pub bins: Vec<CalibrationBin>,
}

/// Summarises `pairs`' raw errors against `truth` and `u_trig`, with `n_bins`
/// equal-width bins of u over [0, max u]; empty bins are left out of the table.
pub fn summarise(
    pairs: &[CalibrationPair],
    truth: Truth,
    u_trig: f64,
    n_bins: usize,
) -> Result<CalibrationSummary, CalibrationError> {
    let error = |p: &CalibrationPair| p.against(truth).error;
    if pairs.is_empty() {
        return Err(CalibrationError::Empty);
    }
    if !(u_trig.is_finite() && u_trig > 0.0) {
        return Err(CalibrationError::BadThreshold(u_trig));
    }
    if n_bins == 0 {
        return Err(CalibrationError::NoBins);
    }
    for (index, pair) in pairs.iter().enumerate() {
        let good = |v: f64| v.is_finite() && v >= 0.0;
        // u = 0 would make the ratio undefined; the GP's prior variance keeps u > 0.
        if !(good(pair.uncertainty) && pair.uncertainty > 0.0 && good(error(pair))) {
            return Err(CalibrationError::BadPair {
                index,
                uncertainty: pair.uncertainty,
                error: error(pair),
            });
        }
    }
    let confident: Vec<&CalibrationPair> = pairs.iter().filter(|p| p.confident).collect();
    let confident_beyond_threshold = confident.iter().filter(|p| error(p) > u_trig).count();
    let mut ratios: Vec<f64> = pairs.iter().map(|p| error(p) / p.uncertainty).collect();
    ratios.sort_by(f64::total_cmp);

    let u_max = pairs.iter().map(|p| p.uncertainty).fold(0.0, f64::max);
    let width = u_max / n_bins as f64;
    let bins = (0..n_bins)
        .filter_map(|bin| {
            let (low, high) = (bin as f64 * width, (bin + 1) as f64 * width);
            let members: Vec<&CalibrationPair> = pairs
                .iter()
                .filter(|p| {
                    let index = ((p.uncertainty / width) as usize).min(n_bins - 1);
                    index == bin
                })
                .collect();
            if members.is_empty() {
                return None;
            }
            let count = members.len();
            let mean = |f: &dyn Fn(&CalibrationPair) -> f64| {
                members.iter().map(|p| f(p)).sum::<f64>() / count as f64
            };
            Some(CalibrationBin {
                u_low: low,
                u_high: high,
                count,
                mean_uncertainty: mean(&|p| p.uncertainty),
                mean_error: mean(&error),
                max_error: members.iter().map(|p| error(p)).fold(0.0, f64::max),
                fraction_beyond_threshold: members.iter().filter(|p| error(p) > u_trig).count()
                    as f64
                    / count as f64,
            })
        })
        .collect();

    Ok(CalibrationSummary {
        count: pairs.len(),
        confident: confident.len(),
        confident_beyond_threshold,
        confident_beyond_fraction: (!confident.is_empty())
            .then(|| confident_beyond_threshold as f64 / confident.len() as f64),
        ratio_median: quantile(&ratios, 0.5),
        ratio_p90: quantile(&ratios, 0.9),
        bins,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(u: f64, error: f64, u_trig: f64) -> CalibrationPair {
        CalibrationPair {
            experiment: "test".into(),
            model: "paper".into(),
            uncertainty: u,
            recorded_error: error,
            intended_error: 2.0 * error,
            confident: u < u_trig,
            ..CalibrationPair::default()
        }
    }

    #[test]
    fn counts_confident_trajectories_beyond_the_threshold() {
        let u_trig = 0.09;
        let pairs = [
            pair(0.05, 0.02, u_trig),
            pair(0.06, 0.10, u_trig), // confident but off by more than u_trig
            pair(0.08, 0.12, u_trig), // confident but off by more than u_trig
            pair(0.07, 0.05, u_trig),
            pair(0.20, 0.30, u_trig), // not confident: does not count
        ];
        let summary = summarise(&pairs, Truth::Recorded, u_trig, 4).unwrap();
        assert_eq!(summary.count, 5);
        assert_eq!(summary.confident, 4);
        assert_eq!(summary.confident_beyond_threshold, 2);
        assert_eq!(summary.confident_beyond_fraction, Some(0.5));
    }

    #[test]
    fn ratio_quantiles_interpolate() {
        // Ratios 1, 2, 3, 4, 5: median 3, 90th percentile 4.6.
        let pairs: Vec<_> = (1..=5)
            .map(|k| pair(0.1, 0.1 * f64::from(k), 0.09))
            .collect();
        let summary = summarise(&pairs, Truth::Recorded, 0.09, 1).unwrap();
        assert!((summary.ratio_median - 3.0).abs() < 1e-12);
        assert!((summary.ratio_p90 - 4.6).abs() < 1e-12);
        assert_eq!(summary.confident_beyond_fraction, None);
    }

    #[test]
    fn bins_partition_the_pairs() {
        let u_trig = 0.09;
        let pairs = [
            pair(0.01, 0.01, u_trig),
            pair(0.02, 0.03, u_trig),
            pair(0.09, 0.05, u_trig),
            pair(0.10, 0.20, u_trig),
        ];
        let summary = summarise(&pairs, Truth::Recorded, u_trig, 2).unwrap();
        assert_eq!(summary.bins.len(), 2);
        let (low, high) = (&summary.bins[0], &summary.bins[1]);
        assert_eq!((low.count, high.count), (2, 2));
        assert!((low.u_high - 0.05).abs() < 1e-12);
        assert!((low.mean_error - 0.02).abs() < 1e-12);
        assert!((high.max_error - 0.20).abs() < 1e-12);
        assert_eq!(high.fraction_beyond_threshold, 0.5);
    }

    #[test]
    fn bad_input_is_rejected() {
        assert_eq!(
            summarise(&[], Truth::Recorded, 0.09, 3),
            Err(CalibrationError::Empty)
        );
        let pairs = [pair(0.05, f64::NAN, 0.09)];
        assert!(matches!(
            summarise(&pairs, Truth::Recorded, 0.09, 3),
            Err(CalibrationError::BadPair { index: 0, .. })
        ));
        let pairs = [pair(0.05, 0.01, 0.09)];
        assert_eq!(
            summarise(&pairs, Truth::Recorded, 0.0, 3),
            Err(CalibrationError::BadThreshold(0.0))
        );
        assert_eq!(
            summarise(&pairs, Truth::Recorded, 0.09, 0),
            Err(CalibrationError::NoBins)
        );
    }

    #[test]
    fn trajectory_error_sums_axes_and_averages_steps() {
        let predicted = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]];
        let intended = [[0.1, -0.2, 0.0], [1.0, 1.0, 1.3]];
        let error = trajectory_error(&predicted, &intended).unwrap();
        assert!((error - (0.3 + 0.3) / 2.0).abs() < 1e-12);
        assert!(trajectory_error(&predicted, &intended[..1]).is_err());
    }

    #[test]
    fn resampling_keeps_end_points_and_interpolates() {
        let path = [[0.0, 0.0, 0.0], [1.0, 2.0, 0.0], [2.0, 2.0, 4.0]];
        let resampled = resample(&path, 5).unwrap();
        assert_eq!(resampled.len(), 5);
        assert_eq!(resampled[0], path[0]);
        assert_eq!(resampled[2], path[1]);
        assert_eq!(resampled[4], path[2]);
        assert_eq!(resampled[1], [0.5, 1.0, 0.0]);
        assert!(resample(&path[..1], 5).is_err());
    }

    #[test]
    fn calibrated_ratio_matches_gaussian_mean_absolute_value() {
        assert!((CALIBRATED_RATIO - (2.0 / std::f64::consts::PI).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn arc_length_alignment_removes_timing_but_not_shape() {
        // The same straight line, one timed uniformly, one slow at first.
        let uniform: Vec<Point3> = (0..=10).map(|k| [0.1 * k as f64, 0.0, 0.0]).collect();
        let slow_start: Vec<Point3> = (0..=10)
            .map(|k| [(0.1 * k as f64).powi(2), 0.0, 0.0])
            .collect();
        assert!(trajectory_error(&uniform, &slow_start).unwrap() > 0.1);
        assert!(aligned_error(&uniform, &slow_start, 50).unwrap() < 1e-12);
        let shifted: Vec<Point3> = uniform.iter().map(|p| [p[0], 0.02, 0.0]).collect();
        assert!((aligned_error(&uniform, &shifted, 50).unwrap() - 0.02).abs() < 1e-12);
        // A path that lingers at its start is, re-timed, the same path.
        let mut lingering = vec![uniform[0]; 5];
        lingering.extend(&uniform);
        assert!(aligned_error(&uniform, &lingering, 50).unwrap() < 1e-12);
        let still = vec![[0.3, 0.0, 0.0]; 4];
        assert_eq!(
            resample_by_arc_length(&still, 3).unwrap(),
            vec![still[0]; 3]
        );
    }

    #[test]
    fn the_moving_part_drops_a_hold() {
        let mut path: Vec<Point3> = (0..=20).map(|k| [0.01 * k as f64, 0.0, 0.0]).collect();
        path.extend(std::iter::repeat_n([0.2, 0.0, 0.0], 10));
        // The ramp stops at once, so the speed over the 0.1 s around each of the
        // hold's first samples still reads the ramp: at most half of it is kept.
        let moving = moving_part(&path, 0.01, 0.02);
        assert!((21..=26).contains(&moving.len()), "{}", moving.len());
        assert_eq!(moving_part(&path, 0.01, 0.0).len(), 31);
        // The same path sampled ten times as often keeps the same time.
        let fine = resample(&path, 301).unwrap();
        let kept = (moving_part(&fine, 0.001, 0.02).len() - 1) as f64 * 0.001;
        let coarse = (moving.len() - 1) as f64 * 0.01;
        assert!((kept - coarse).abs() <= 0.01, "{kept} s against {coarse} s");
    }

    #[test]
    fn interval_hits_count_axes_within_each_half_width() {
        let predicted = [[0.0, 0.0, 0.0]];
        let std = [[0.1, 0.1, 0.1]];
        let truth = [[0.05, 0.15, 0.25]];
        let hits = interval_hits(&predicted, &std, &truth, [1.0, 2.0]).unwrap();
        assert_eq!(hits.total, [1, 2]);
        assert_eq!(hits.axes, [[1, 1], [0, 1], [0, 0]]);
        assert_eq!(hits.quarters, [[1, 2], [0, 0], [0, 0], [0, 0]]);
        assert_eq!(
            interval_hits(&predicted, &std, &truth, [0.4, 3.0])
                .unwrap()
                .total,
            [0, 3]
        );
    }

    #[test]
    fn interval_hits_are_split_by_quarter_of_the_path() {
        // 8 steps: two per quarter; only the last quarter's errors are inside.
        let predicted = [[0.0; 3]; 8];
        let std = [[0.1; 3]; 8];
        let truth: Vec<Point3> = (0..8)
            .map(|n| if n >= 6 { [0.05; 3] } else { [0.5; 3] })
            .collect();
        let hits = interval_hits(&predicted, &std, &truth, [1.0, 2.0]).unwrap();
        assert_eq!(hits.quarters, [[0, 0], [0, 0], [0, 0], [6, 6]]);
        assert_eq!(hits.axes, [[2, 2]; 3]);
        assert_eq!(
            (0..8).map(|n| quarter_of(n, 8)).collect::<Vec<_>>(),
            [0, 0, 1, 1, 2, 2, 3, 3]
        );
        assert_eq!(quarter_of(99, 100), 3);
    }
}
