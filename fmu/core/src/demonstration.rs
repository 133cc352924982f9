//! A demonstration: one Cartesian hand trajectory, resampled to a fixed number of
//! points uniformly in normalised time (paper, Sec. 3.1: `x_{1:N}`), with its context
//! (the final position, the GP input `x*`) and the final hand orientation (the
//! paper's footnote 1: orientations are interpolated, not learned).
//!
//! A recording made by a person (or a simulated one) has idle time at both ends: the
//! hand rests before it moves, and the teacher pauses before releasing `teach`. The
//! paper resamples "uniformly in time" (Sec. 3.1) and compares trajectories at equal
//! normalised time, so a pause of a few tenths of a second would shift every sample
//! of the time base. [`Demonstration::resample_moving`] therefore first trims the
//! stationary head and tail ([`moving_span`]), with the speed threshold given as a
//! fraction of the recording's own peak speed, so that it means the same for a
//! tabletop task and for a reach across a room.

use nalgebra::{UnitQuaternion, Vector3};
use thiserror::Error;

/// The shortest hand path (metres) accepted as a demonstration. A teach phase in
/// which the hand moved less than this is a mistake (the button was pressed twice),
/// not a reaching movement, and would teach the GP a trajectory that goes nowhere.
pub const MIN_PATH_LENGTH: f64 = 0.01;

/// Default of the trim threshold (FMU parameter `demo.trim_speed`): samples at the
/// head and tail slower than 2 % of the recording's peak speed are idle. A
/// minimum-jerk reach (speed `∝ 16τ²(1 − τ)²` of its peak) is below it only for the
/// first and last 3.6 % of its duration, where it has covered 0.05 % of its path, so
/// the movement itself is kept while a hold is removed.
pub const DEFAULT_TRIM_SPEED: f64 = 0.02;

/// Half the time window (s) over which [`moving_span`] measures the hand's speed. From
/// one sample to the next, a sensor's noise reads as speed in proportion to the
/// sampling rate: 10 µm of noise at 1 kHz reads as some 20 mm/s, five times the
/// threshold of a 0.45 m reach in 4 s, so a hold would count as movement and stay in
/// the time base. Over 0.1 s the same noise is about 0.2 mm/s, while the window is
/// short beside any phase of a reach (it moves the trimmed ends by a few
/// milliseconds).
pub const SPEED_WINDOW: f64 = 0.05;

/// Why a recorded trajectory cannot become a demonstration.
#[derive(Debug, Error, PartialEq)]
pub enum DemonstrationError {
    #[error("a demonstration needs at least 2 recorded samples, got {0}")]
    TooFewSamples(usize),
    #[error("a demonstration must be resampled to at least 2 points, got {0}")]
    TooFewResamplePoints(usize),
    #[error("{times} time stamps but {positions} positions")]
    LengthMismatch { times: usize, positions: usize },
    #[error("sample {index} is not finite (time or position is NaN or infinite)")]
    NonFinite { index: usize },
    #[error("the final orientation is not finite")]
    NonFiniteOrientation,
    #[error("time stamps must increase strictly: sample {index} at {time} s follows {previous} s")]
    NonIncreasingTime {
        index: usize,
        time: f64,
        previous: f64,
    },
    #[error(
        "the hand moved only {path_length:.4} m along the demonstration, less than the minimum {MIN_PATH_LENGTH} m"
    )]
    HandDidNotMove { path_length: f64 },
    #[error("the trim threshold must be a fraction of the peak speed in [0, 1), got {0}")]
    BadTrimSpeed(f64),
}

/// The recording's samples in [`moving_span`], with the first and last positions
/// replaced by the recording's own first and last ones: the time base is the
/// movement's, while the start (the prior mean's anchor) and the end (the context,
/// where the hand came to rest) stay exactly what was recorded. The replaced samples
/// differ from the kept ones by the little the hand crept while slower than the
/// threshold.
pub fn trim_idle(
    times: &[f64],
    positions: &[Vector3<f64>],
    trim_speed: f64,
) -> (Vec<f64>, Vec<Vector3<f64>>) {
    let span = moving_span(times, positions, trim_speed);
    let mut kept = positions[span.clone()].to_vec();
    if let (Some(first), Some(last), n @ 1..) = (positions.first(), positions.last(), kept.len()) {
        kept[0] = *first;
        kept[n - 1] = *last;
    }
    (times[span].to_vec(), kept)
}

/// The samples of a recording between the first and the last moment the hand moves:
/// the range `first..=last` of the samples at which the hand's speed is above
/// `trim_speed` times its peak, the speed at a sample being the mean speed over the
/// [`SPEED_WINDOW`] either side of it, so that neither the sampling rate nor a
/// sensor's noise decides it. Beyond its ends the recording is taken to rest where it
/// starts and ends, so more rest recorded around a movement trims to the same span.
/// `trim_speed = 0` keeps everything; a recording in which nothing moves is kept whole
/// (it is then rejected as [`DemonstrationError::HandDidNotMove`]). The inputs must
/// be valid (finite, strictly increasing times), as [`Demonstration::resample_moving`]
/// checks.
pub fn moving_span(
    times: &[f64],
    positions: &[Vector3<f64>],
    trim_speed: f64,
) -> std::ops::RangeInclusive<usize> {
    let whole = 0..=times.len().saturating_sub(1);
    if trim_speed <= 0.0 || times.len() < 2 {
        return whole;
    }
    let (mut before, mut after) = (
        Interpolation::new(times, positions),
        Interpolation::new(times, positions),
    );
    let speeds: Vec<f64> = times
        .iter()
        .map(|&t| {
            let moved = after.at(t + SPEED_WINDOW) - before.at(t - SPEED_WINDOW);
            moved.norm() / (2.0 * SPEED_WINDOW)
        })
        .collect();
    let threshold = trim_speed * speeds.iter().copied().fold(0.0, f64::max);
    let moving = |v: &f64| *v > threshold;
    match (
        speeds.iter().position(moving),
        speeds.iter().rposition(moving),
    ) {
        (Some(first), Some(last)) if threshold > 0.0 => first..=last,
        _ => whole,
    }
}

/// A recording (at least 2 samples) linearly interpolated at times that never
/// decrease from one call to the next, in O(1) amortised per call; outside the
/// recording its first or last position.
struct Interpolation<'a> {
    times: &'a [f64],
    positions: &'a [Vector3<f64>],
    segment: usize,
}

impl<'a> Interpolation<'a> {
    fn new(times: &'a [f64], positions: &'a [Vector3<f64>]) -> Self {
        Self {
            times,
            positions,
            segment: 0,
        }
    }

    fn at(&mut self, t: f64) -> Vector3<f64> {
        while self.segment + 2 < self.times.len() && self.times[self.segment + 1] < t {
            self.segment += 1;
        }
        let (ta, tb) = (self.times[self.segment], self.times[self.segment + 1]);
        let w = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
        self.positions[self.segment].lerp(&self.positions[self.segment + 1], w)
    }
}

/// A demonstrated reaching movement, `n_samples` positions uniform in normalised time.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    positions: Vec<Vector3<f64>>,
    final_orientation: UnitQuaternion<f64>,
}

impl Demonstration {
    /// Resamples a recorded trajectory (any length, any and even irregular rate) to
    /// `n_samples` points at normalised times `k / (n_samples - 1)`, by linear
    /// interpolation between the recorded samples. The first and last resampled
    /// points are exactly the first and last recorded positions.
    pub fn resample(
        times: &[f64],
        positions: &[Vector3<f64>],
        final_orientation: UnitQuaternion<f64>,
        n_samples: usize,
    ) -> Result<Demonstration, DemonstrationError> {
        check_recording(times, positions, n_samples)?;
        let t0 = times[0];
        let span = times[times.len() - 1] - t0;
        let mut recording = Interpolation::new(times, positions);
        let resampled = (0..n_samples)
            .map(|k| {
                recording.at(if k + 1 == n_samples {
                    times[times.len() - 1]
                } else {
                    t0 + span * k as f64 / (n_samples - 1) as f64
                })
            })
            .collect();
        Self::from_resampled(resampled, final_orientation)
    }

    /// The recording's moving part ([`trim_idle`] with `trim_speed`), resampled as
    /// [`Demonstration::resample`] does: the time base of the movement, not of the
    /// button presses. The whole recording is validated, not only the part kept.
    pub fn resample_moving(
        times: &[f64],
        positions: &[Vector3<f64>],
        final_orientation: UnitQuaternion<f64>,
        n_samples: usize,
        trim_speed: f64,
    ) -> Result<Demonstration, DemonstrationError> {
        if !(0.0..1.0).contains(&trim_speed) {
            return Err(DemonstrationError::BadTrimSpeed(trim_speed));
        }
        check_recording(times, positions, n_samples)?;
        let (times, positions) = trim_idle(times, positions, trim_speed);
        Self::resample(&times, &positions, final_orientation, n_samples)
    }

    /// Builds a demonstration from positions that are already uniform in normalised
    /// time (e.g. read back from a library file), with the same validation as
    /// [`Demonstration::resample`].
    pub fn from_resampled(
        positions: Vec<Vector3<f64>>,
        final_orientation: UnitQuaternion<f64>,
    ) -> Result<Demonstration, DemonstrationError> {
        if positions.len() < 2 {
            return Err(DemonstrationError::TooFewResamplePoints(positions.len()));
        }
        if let Some(index) = positions
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(DemonstrationError::NonFinite { index });
        }
        if !final_orientation.coords.iter().all(|v| v.is_finite()) {
            return Err(DemonstrationError::NonFiniteOrientation);
        }
        let path_length: f64 = positions.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        if path_length < MIN_PATH_LENGTH {
            return Err(DemonstrationError::HandDidNotMove { path_length });
        }
        Ok(Demonstration {
            positions,
            final_orientation,
        })
    }

    /// The resampled positions, `n_samples` of them.
    pub fn positions(&self) -> &[Vector3<f64>] {
        &self.positions
    }

    /// The context of the demonstration: its final position (paper, Sec. 3.1).
    pub fn context(&self) -> Vector3<f64> {
        self.positions[self.positions.len() - 1]
    }

    /// The start position (the hand's position when teaching began).
    pub fn start(&self) -> Vector3<f64> {
        self.positions[0]
    }

    /// The hand orientation at the end of the demonstration.
    pub fn final_orientation(&self) -> UnitQuaternion<f64> {
        self.final_orientation
    }

    /// The number of resampled points N.
    pub fn n_samples(&self) -> usize {
        self.positions.len()
    }

    /// The same demonstration moved by `offset` (used to check that nothing depends
    /// on where the robot frame's origin is).
    pub fn translated(&self, offset: Vector3<f64>) -> Demonstration {
        Demonstration {
            positions: self.positions.iter().map(|p| p + offset).collect(),
            final_orientation: self.final_orientation,
        }
    }
}

/// The checks every recording passes before it is resampled.
fn check_recording(
    times: &[f64],
    positions: &[Vector3<f64>],
    n_samples: usize,
) -> Result<(), DemonstrationError> {
    if times.len() != positions.len() {
        return Err(DemonstrationError::LengthMismatch {
            times: times.len(),
            positions: positions.len(),
        });
    }
    if times.len() < 2 {
        return Err(DemonstrationError::TooFewSamples(times.len()));
    }
    if n_samples < 2 {
        return Err(DemonstrationError::TooFewResamplePoints(n_samples));
    }
    for (index, (t, p)) in times.iter().zip(positions).enumerate() {
        if !t.is_finite() || !p.iter().all(|v| v.is_finite()) {
            return Err(DemonstrationError::NonFinite { index });
        }
    }
    for index in 1..times.len() {
        if times[index] <= times[index - 1] {
            return Err(DemonstrationError::NonIncreasingTime {
                index,
                time: times[index],
                previous: times[index - 1],
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn line(n: usize, length: f64) -> (Vec<f64>, Vec<Vector3<f64>>) {
        let times = (0..n).map(|k| k as f64 * 0.01).collect();
        let positions = (0..n)
            .map(|k| Vector3::new(length * k as f64 / (n - 1) as f64, 0.0, 0.0))
            .collect();
        (times, positions)
    }

    #[test]
    fn resampling_a_uniform_line_keeps_it_uniform_and_exact_at_the_ends() {
        let (times, positions) = line(7, 0.5);
        let demo =
            Demonstration::resample(&times, &positions, UnitQuaternion::identity(), 11).unwrap();
        assert_eq!(demo.n_samples(), 11);
        for (k, p) in demo.positions().iter().enumerate() {
            assert_relative_eq!(p.x, 0.05 * k as f64, epsilon = 1e-12);
        }
        assert_eq!(demo.context(), positions[6]);
        assert_eq!(demo.start(), positions[0]);
    }

    #[test]
    fn resampling_uses_time_not_sample_index() {
        // Two samples at t = 0 and t = 1 s, a third at t = 3 s: the midpoint in
        // normalised time (t = 1.5 s) lies a quarter of the way into the last segment.
        let times = [0.0, 1.0, 3.0];
        let positions = [
            Vector3::zeros(),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(1.0, 2.0, 0.0),
        ];
        let demo =
            Demonstration::resample(&times, &positions, UnitQuaternion::identity(), 3).unwrap();
        assert!((demo.positions()[1] - Vector3::new(1.0, 0.5, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn bad_recordings_are_rejected_with_the_reason() {
        let q = UnitQuaternion::identity();
        let (times, positions) = line(5, 0.3);
        assert_eq!(
            Demonstration::resample(&times[..1], &positions[..1], q, 10),
            Err(DemonstrationError::TooFewSamples(1))
        );
        assert_eq!(
            Demonstration::resample(&times, &positions[..4], q, 10),
            Err(DemonstrationError::LengthMismatch {
                times: 5,
                positions: 4
            })
        );
        assert_eq!(
            Demonstration::resample(&times, &positions, q, 1),
            Err(DemonstrationError::TooFewResamplePoints(1))
        );
        let mut nan = positions.clone();
        nan[2].y = f64::NAN;
        assert_eq!(
            Demonstration::resample(&times, &nan, q, 10),
            Err(DemonstrationError::NonFinite { index: 2 })
        );
        let mut back = times.clone();
        back[3] = back[2];
        assert!(matches!(
            Demonstration::resample(&back, &positions, q, 10),
            Err(DemonstrationError::NonIncreasingTime { index: 3, .. })
        ));
        let (times, still) = line(5, 0.005);
        assert!(matches!(
            Demonstration::resample(&times, &still, q, 10),
            Err(DemonstrationError::HandDidNotMove { .. })
        ));
    }

    /// A minimum-jerk reach of 0.4 m in 2 s, sampled at 100 Hz, with `head` s of rest
    /// before and `tail` s of hold after.
    fn reach_with_idle(head: f64, tail: f64) -> (Vec<f64>, Vec<Vector3<f64>>) {
        sampled_reach(head, tail, 0.01, 0.0)
    }

    /// [`reach_with_idle`] sampled every `period` s, each coordinate off by up to
    /// `noise` m (a fixed pseudo-random sequence), as a sensor reads it.
    fn sampled_reach(
        head: f64,
        tail: f64,
        period: f64,
        noise: f64,
    ) -> (Vec<f64>, Vec<Vector3<f64>>) {
        let total = ((head + 2.0 + tail) / period).round() as usize;
        let times: Vec<f64> = (0..=total).map(|k| k as f64 * period).collect();
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut jitter = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            noise * (2.0 * (state >> 11) as f64 / (1u64 << 53) as f64 - 1.0)
        };
        let positions = times
            .iter()
            .map(|t| {
                let tau = ((t - head) / 2.0).clamp(0.0, 1.0);
                let s = tau.powi(3) * (10.0 - 15.0 * tau + 6.0 * tau * tau);
                Vector3::new(0.4 * s + jitter(), jitter(), jitter())
            })
            .collect();
        (times, positions)
    }

    #[test]
    fn neither_the_sampling_rate_nor_a_sensors_noise_keeps_a_hold() {
        let trimmed_start = |period: f64, noise: f64| {
            let (times, positions) = sampled_reach(0.5, 0.3, period, noise);
            let span = moving_span(&times, &positions, DEFAULT_TRIM_SPEED);
            (
                times[*span.start()],
                times[times.len() - 1] - times[*span.end()],
            )
        };
        let (head, tail) = trimmed_start(0.01, 0.0);
        // 0.07 s of the movement's 2 s are slower than the threshold at either end.
        assert!((0.56..0.58).contains(&head) && (0.36..0.38).contains(&tail));
        // Up to 0.1 mm of noise at 100 Hz and 1 kHz: the same ends within 15 ms. Speeds
        // from one sample to the next kept the whole recording from 50 µm on at 100 Hz
        // and from 10 µm at 1 kHz.
        for (period, noise) in [(0.01, 1e-4), (0.001, 1e-5), (0.001, 1e-4)] {
            let (h, t) = trimmed_start(period, noise);
            assert!(
                (h - head).abs() < 0.015 && (t - tail).abs() < 0.015,
                "every {period} s, noise {noise} m: trimmed {h} s and {t} s"
            );
        }
    }

    #[test]
    fn a_hold_at_either_end_does_not_change_the_trimmed_time_base() {
        let q = UnitQuaternion::identity();
        let (times, positions) = reach_with_idle(0.0, 0.0);
        let reference =
            Demonstration::resample_moving(&times, &positions, q, 50, DEFAULT_TRIM_SPEED).unwrap();
        let (times, positions) = reach_with_idle(0.5, 0.3);
        let idle =
            Demonstration::resample_moving(&times, &positions, q, 50, DEFAULT_TRIM_SPEED).unwrap();
        let untrimmed = Demonstration::resample(&times, &positions, q, 50).unwrap();
        let largest = |a: &Demonstration, b: &Demonstration| {
            a.positions()
                .iter()
                .zip(b.positions())
                .map(|(p, r)| (p - r).norm())
                .fold(0.0, f64::max)
        };
        // Trimmed, the pauses change no sample by more than the threshold's share of
        // the reach; untrimmed they shift the time base by centimetres.
        assert!(largest(&idle, &reference) < 1e-3);
        assert!(largest(&untrimmed, &reference) > 0.05);
        assert_eq!(idle.context(), positions[positions.len() - 1]);
        assert_eq!(idle.start(), positions[0]);
    }

    #[test]
    fn the_span_keeps_the_movement_and_drops_the_rest() {
        let (times, positions) = reach_with_idle(0.5, 0.3);
        let span = moving_span(&times, &positions, DEFAULT_TRIM_SPEED);
        // The movement occupies samples 50..=250; 3.6 % of it (7 samples) at either
        // end is slower than the threshold.
        assert!((55..=60).contains(span.start()), "{span:?}");
        assert!((240..=245).contains(span.end()), "{span:?}");
        assert_eq!(moving_span(&times, &positions, 0.0), 0..=times.len() - 1);
        let still = vec![Vector3::zeros(); times.len()];
        assert_eq!(
            moving_span(&times, &still, DEFAULT_TRIM_SPEED),
            0..=times.len() - 1
        );
    }

    #[test]
    fn a_bad_threshold_or_a_bad_sample_in_the_trimmed_part_is_an_error() {
        let q = UnitQuaternion::identity();
        let (times, mut positions) = reach_with_idle(0.5, 0.3);
        for bad in [-0.1, 1.0, f64::NAN] {
            assert!(matches!(
                Demonstration::resample_moving(&times, &positions, q, 50, bad),
                Err(DemonstrationError::BadTrimSpeed(_))
            ));
        }
        positions[3].z = f64::NAN;
        assert_eq!(
            Demonstration::resample_moving(&times, &positions, q, 50, DEFAULT_TRIM_SPEED),
            Err(DemonstrationError::NonFinite { index: 3 })
        );
    }
}
