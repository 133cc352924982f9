//! A demonstration: one Cartesian hand trajectory, resampled to a fixed number of
//! points uniformly in normalised time (paper, Sec. 3.1: `x_{1:N}`), with its context
//! (the final position, the GP input `x*`) and the final hand orientation (the
//! paper's footnote 1: orientations are interpolated, not learned).

use nalgebra::{UnitQuaternion, Vector3};
use thiserror::Error;

/// The shortest hand path (metres) accepted as a demonstration. A teach phase in
/// which the hand moved less than this is a mistake (the button was pressed twice),
/// not a reaching movement, and would teach the GP a trajectory that goes nowhere.
pub const MIN_PATH_LENGTH: f64 = 0.01;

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
        let t0 = times[0];
        let span = times[times.len() - 1] - t0;
        let mut resampled = Vec::with_capacity(n_samples);
        let mut segment = 0;
        for k in 0..n_samples {
            let t = if k + 1 == n_samples {
                times[times.len() - 1]
            } else {
                t0 + span * k as f64 / (n_samples - 1) as f64
            };
            while segment + 2 < times.len() && times[segment + 1] < t {
                segment += 1;
            }
            let (ta, tb) = (times[segment], times[segment + 1]);
            let w = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
            resampled.push(positions[segment].lerp(&positions[segment + 1], w));
        }
        Self::from_resampled(resampled, final_orientation)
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
}
