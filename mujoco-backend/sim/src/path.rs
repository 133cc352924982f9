//! Timed hand paths: what the teacher intends or demonstrates, and what the robot executed.

use nalgebra::Vector3;

use crate::pose::Pose;

/// Hand poses at increasing times (s).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HandPath {
    pub times: Vec<f64>,
    pub poses: Vec<Pose>,
}

impl HandPath {
    pub fn push(&mut self, time: f64, pose: Pose) {
        self.times.push(time);
        self.poses.push(pose);
    }

    pub fn len(&self) -> usize {
        self.poses.len()
    }

    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    pub fn positions(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        self.poses.iter().map(|p| p.position)
    }

    pub fn duration(&self) -> f64 {
        match (self.times.first(), self.times.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Positions at `n` instants uniformly spaced in normalised time (first to last sample),
    /// linearly interpolated: how the learner sees a trajectory (Sec. 3 of the paper).
    pub fn resample_positions(&self, n: usize) -> Vec<Vector3<f64>> {
        let (Some(&t0), Some(&t1)) = (self.times.first(), self.times.last()) else {
            return Vec::new();
        };
        let mut k = 0;
        (0..n)
            .map(|i| {
                let t = if n > 1 {
                    t0 + (t1 - t0) * i as f64 / (n - 1) as f64
                } else {
                    t1
                };
                while k + 1 < self.times.len() - 1 && self.times[k + 1] < t {
                    k += 1;
                }
                if self.len() == 1 {
                    return self.poses[0].position;
                }
                let (ta, tb) = (self.times[k], self.times[k + 1]);
                let w = if tb > ta {
                    ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                self.poses[k].position.lerp(&self.poses[k + 1].position, w)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn resampling_interpolates_in_normalised_time() {
        let mut path = HandPath::default();
        for (t, x) in [(1.0, 0.0), (2.0, 1.0), (5.0, 4.0)] {
            path.push(
                t,
                Pose::new(Vector3::new(x, 0.0, 0.0), UnitQuaternion::identity()),
            );
        }
        let xs: Vec<f64> = path.resample_positions(5).iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(path.duration(), 4.0);
    }
}
