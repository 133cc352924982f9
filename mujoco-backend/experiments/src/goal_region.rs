//! Where E3's goals are drawn (paper, Sec. 4.3): six initial goals in spread
//! directions about the hand's start, then queries anywhere in the reachable box. Pure
//! geometry; the `gpdmp` command keeps only the draws its teacher can demonstrate.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::report::data::{Point3, Target};

/// E3's 18 new goals are drawn in this box around the arm (m, world frame), which
/// holds its reachable workspace above the floor; draws the teacher cannot
/// demonstrate are discarded (the `gpdmp` command rehearses every draw).
pub const COVERAGE_BOX: [(f64, f64); 3] = [(0.25, 0.75), (-0.50, 0.50), (0.12, 0.70)];
/// E3's initial goals lie this far from the hand's start (m), in spread directions,
/// so that the six demonstrations' hull is of the paper's size (Fig. 8a: 0.036 m³).
pub const INITIAL_DISTANCE: (f64, f64) = (0.35, 0.45);
/// Smallest angle (degrees) between the directions of two initial goals.
pub const INITIAL_SPREAD_DEG: f64 = 30.0;

/// Where E3's goals are drawn.
#[derive(Debug, Clone, Copy)]
pub enum GoalRegion {
    /// Uniformly in a box (world frame).
    Box([(f64, f64); 3]),
    /// At a distance in `distance` from the hand's start, in uniformly random
    /// directions at least `spread_deg` apart.
    Shell {
        distance: (f64, f64),
        spread_deg: f64,
    },
}

impl GoalRegion {
    /// E3's six initial goals: spread directions at [`INITIAL_DISTANCE`] from the start.
    pub const E3_INITIAL: GoalRegion = GoalRegion::Shell {
        distance: INITIAL_DISTANCE,
        spread_deg: INITIAL_SPREAD_DEG,
    };
    /// E3's 18 queries: anywhere in [`COVERAGE_BOX`].
    pub const E3_QUERIES: GoalRegion = GoalRegion::Box(COVERAGE_BOX);

    /// One draw; `None` when no direction far enough from the goals already kept
    /// turned up in [`DIRECTION_DRAWS`] tries.
    pub fn draw(&self, rng: &mut ChaCha8Rng, home: &Point3, kept: &[Target]) -> Option<Point3> {
        match *self {
            GoalRegion::Box(region) => Some(box_point(rng, &region)),
            GoalRegion::Shell {
                distance,
                spread_deg,
            } => {
                let home = nalgebra::Vector3::from(*home);
                let spread = spread_deg.to_radians().cos();
                for _ in 0..DIRECTION_DRAWS {
                    let v = nalgebra::Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
                    if !(0.1..=1.0).contains(&v.norm()) {
                        continue;
                    }
                    let direction = v.normalize();
                    let apart = kept.iter().all(|t| {
                        (nalgebra::Vector3::from(t.position) - home)
                            .normalize()
                            .dot(&direction)
                            < spread
                    });
                    if apart {
                        let r = rng.random_range(distance.0..distance.1);
                        return Some((home + direction * r).into());
                    }
                }
                None
            }
        }
    }
}

/// Random directions tried per draw of a spread goal.
const DIRECTION_DRAWS: usize = 1000;

fn box_point(rng: &mut ChaCha8Rng, region: &[(f64, f64); 3]) -> Point3 {
    std::array::from_fn(|axis| rng.random_range(region[axis].0..region[axis].1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn box_draws_stay_in_the_box() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..200 {
            let p = GoalRegion::E3_QUERIES
                .draw(&mut rng, &[0.0; 3], &[])
                .unwrap();
            for (axis, (lo, hi)) in COVERAGE_BOX.iter().enumerate() {
                assert!((*lo..*hi).contains(&p[axis]), "{p:?}");
            }
        }
    }

    #[test]
    fn shell_draws_keep_their_distance_and_spread() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let home = [0.3, 0.0, 0.5];
        let mut kept: Vec<Target> = Vec::new();
        for k in 0..6 {
            let p = GoalRegion::E3_INITIAL.draw(&mut rng, &home, &kept).unwrap();
            let d = nalgebra::Vector3::from(p) - nalgebra::Vector3::from(home);
            assert!((INITIAL_DISTANCE.0..INITIAL_DISTANCE.1).contains(&d.norm()));
            for t in &kept {
                let e = (nalgebra::Vector3::from(t.position) - nalgebra::Vector3::from(home))
                    .normalize();
                assert!(e.dot(&d.normalize()) < INITIAL_SPREAD_DEG.to_radians().cos());
            }
            kept.push(Target {
                name: format!("initial {k}"),
                position: p,
            });
        }
    }
}
