//! How the subcommands draw into MuJoCo renders: demonstrations red, executed movements
//! blue, goals as green spheres.

use gpdmp_sim::render::{Marker, Polyline};
use gpdmp_sim::scene::Goal;
use nalgebra::Vector3;

const RED: [f32; 4] = [0.85, 0.1, 0.1, 1.0];
const BLUE: [f32; 4] = [0.1, 0.3, 0.9, 1.0];
const GREEN: [f32; 4] = [0.1, 0.75, 0.2, 0.9];

fn path(points: impl IntoIterator<Item = Vector3<f64>>, rgba: [f32; 4]) -> Polyline {
    Polyline {
        points: points.into_iter().collect(),
        rgba,
        radius: 0.004,
    }
}

/// A demonstration's hand path.
pub fn demonstration(points: impl IntoIterator<Item = Vector3<f64>>) -> Polyline {
    path(points, RED)
}

/// An executed movement's hand path.
pub fn execution(points: impl IntoIterator<Item = Vector3<f64>>) -> Polyline {
    path(points, BLUE)
}

/// A goal.
pub fn goal(position: Vector3<f64>) -> Marker {
    Marker {
        position,
        rgba: GREEN,
        radius: 0.012,
    }
}

/// Every goal of a scene.
pub fn goal_markers(goals: &[Goal]) -> Vec<Marker> {
    goals.iter().map(|g| goal(g.pose.position)).collect()
}
