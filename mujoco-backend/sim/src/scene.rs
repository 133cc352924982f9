//! What a scene offers the host besides physics: its named goals (sites `goal:<name>`,
//! position and orientation of the hand at the goal) and its obstacles (the geoms that the
//! arm collides with), read from the loaded MuJoCo model so that there is no second table.

use std::path::PathBuf;

use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Vector3};

use crate::pose::Pose;
use crate::sim::ArmSim;

/// Prefix of the goal sites' names.
pub const GOAL_PREFIX: &str = "goal:";
/// Name of the camera every scene has for pictures.
pub const OVERVIEW_CAMERA: &str = "overview";

/// Resolves a scene given by name (`assembly`, `table`, `free`: `models/scenes/`) or as a
/// path to an MJCF file.
pub fn scene_path(scene: &str) -> PathBuf {
    gpdmp_models::scenes::scene_file(scene).unwrap_or_else(|| PathBuf::from(scene))
}

/// A place the hand must reach, with the hand's orientation there.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    pub name: String,
    pub pose: Pose,
}

/// An axis-aligned box in the world frame (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Aabb {
    pub name: String,
    pub min: Vector3<f64>,
    pub max: Vector3<f64>,
}

impl Aabb {
    pub fn inflated(&self, margin: f64) -> Self {
        let m = Vector3::repeat(margin);
        Self {
            name: self.name.clone(),
            min: self.min - m,
            max: self.max + m,
        }
    }

    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// Whether the segment from `a` to `b` passes through the box (slab test).
    pub fn intersects_segment(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        let d = b - a;
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for i in 0..3 {
            if d[i].abs() < 1e-12 {
                if a[i] < self.min[i] || a[i] > self.max[i] {
                    return false;
                }
            } else {
                let (mut ta, mut tb) = ((self.min[i] - a[i]) / d[i], (self.max[i] - a[i]) / d[i]);
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                }
                t0 = t0.max(ta);
                t1 = t1.min(tb);
                if t0 > t1 {
                    return false;
                }
            }
        }
        true
    }

    /// The eight corners.
    pub fn corners(&self) -> [Vector3<f64>; 8] {
        std::array::from_fn(|k| {
            Vector3::new(
                if k & 1 == 0 { self.min.x } else { self.max.x },
                if k & 2 == 0 { self.min.y } else { self.max.y },
                if k & 4 == 0 { self.min.z } else { self.max.z },
            )
        })
    }
}

/// The scene's goals in the order of their sites in the model.
pub fn goals(sim: &ArmSim) -> Vec<Goal> {
    let model = sim.model();
    let data = sim.data();
    (0..model.ffi().nsite as usize)
        .filter_map(|site| {
            let name = model.id_to_name(MjtObjBase::mjOBJ_SITE, site)?;
            let name = name.strip_prefix(GOAL_PREFIX)?;
            Some(Goal {
                name: name.to_owned(),
                pose: Pose::from_mujoco(&data.site_xpos()[site], &data.site_xmat()[site]),
            })
        })
        .collect()
}

/// The goal called `name`.
pub fn goal<'a>(goals: &'a [Goal], name: &str) -> Option<&'a Goal> {
    goals.iter().find(|g| g.name == name)
}

/// World-frame bounding boxes of the geoms the arm can collide with (contype bit 1), except
/// planes (the floor), which the teacher handles as a height limit.
pub fn obstacles(sim: &ArmSim) -> Vec<Aabb> {
    let model = sim.model();
    let data = sim.data();
    (0..model.ffi().ngeom as usize)
        .filter(|&g| {
            let body = model.geom_bodyid()[g] as usize;
            model.geom_contype()[g] & 1 != 0
                && model.geom_type()[g] != MjtGeomBase::mjGEOM_PLANE
                && !sim.layout().is_arm_body(model, body)
        })
        .map(|g| {
            let [cx, cy, cz, hx, hy, hz] = model.geom_aabb()[g];
            let rotation = Matrix3::from_row_slice(&data.geom_xmat()[g]);
            let centre = Vector3::from_column_slice(&data.geom_xpos()[g])
                + rotation * Vector3::new(cx, cy, cz);
            let half = rotation.abs() * Vector3::new(hx, hy, hz);
            Aabb {
                name: sim.geom_name(g),
                min: centre - half,
                max: centre + half,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Aabb {
        Aabb {
            name: "b".into(),
            min: Vector3::zeros(),
            max: Vector3::repeat(1.0),
        }
    }

    #[test]
    fn segment_through_the_box_intersects_and_one_beside_it_does_not() {
        let b = unit_box();
        assert!(b.intersects_segment(&Vector3::new(-1.0, 0.5, 0.5), &Vector3::new(2.0, 0.5, 0.5)));
        assert!(!b.intersects_segment(&Vector3::new(-1.0, 1.5, 0.5), &Vector3::new(2.0, 1.5, 0.5)));
        // Ends before reaching the box.
        assert!(
            !b.intersects_segment(&Vector3::new(-1.0, 0.5, 0.5), &Vector3::new(-0.1, 0.5, 0.5))
        );
        // Diagonal that misses a corner.
        assert!(!b.intersects_segment(&Vector3::new(1.2, -0.5, 0.5), &Vector3::new(2.0, 0.5, 0.5)));
    }

    #[test]
    fn inflation_grows_every_side() {
        let b = unit_box().inflated(0.1);
        assert!(b.contains(&Vector3::new(-0.05, 1.05, 0.5)));
        assert_eq!(b.corners()[0], Vector3::repeat(-0.1));
    }
}
