//! The trajectory uncertainty of the paper's Eq. 5.

use nalgebra::Vector3;

/// `u = (1/N) Σ_n sqrt((σx,n + σy,n + σz,n)²)` (Eq. 5): the mean over the N time
/// steps of the summed per-axis standard deviations, in metres. The square root of a
/// square is the absolute value; standard deviations are non-negative, so this is the
/// plain mean of `σx + σy + σz`. An empty trajectory has no uncertainty to report and
/// gives `NaN` rather than a misleading 0.
pub fn trajectory_uncertainty(std: &[Vector3<f64>]) -> f64 {
    let total: f64 = std.iter().map(|s| (s.x + s.y + s.z).abs()).sum();
    total / std.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averages_the_summed_axis_deviations_over_time() {
        let std = [Vector3::new(0.01, 0.02, 0.03), Vector3::new(0.1, 0.2, 0.3)];
        assert!((trajectory_uncertainty(&std) - 0.33).abs() < 1e-15);
    }

    #[test]
    fn constant_deviation_gives_three_times_it() {
        let std = vec![Vector3::repeat(0.04); 100];
        assert!((trajectory_uncertainty(&std) - 0.12).abs() < 1e-15);
    }

    #[test]
    fn empty_trajectory_is_not_a_number() {
        assert!(trajectory_uncertainty(&[]).is_nan());
    }
}
