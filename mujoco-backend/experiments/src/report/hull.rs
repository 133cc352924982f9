//! Convex-hull volume of a 3-D point set: the paper's coverage measure (Sec. 4.3,
//! Fig. 8: "the volume of the convex hull defined by the trajectories").
//!
//! Built on Qhull (the `qhull` crate), which handles floating-point round-off; the
//! pure-Rust `chull` 0.2.4 was tried first and failed on real trajectory sets (a few
//! smooth, nearly coplanar paths: "roundoff error: concave", or a false "degenerate").

use super::data::Point3;

/// Qhull's exit code for singular input: all points on a plane or a line.
const QHULL_SINGULAR: i32 = 2;

#[derive(Debug, thiserror::Error)]
pub enum HullError {
    #[error("point {index} is not finite: {point:?}")]
    NotFinite { index: usize, point: Point3 },
    #[error("convex hull failed: {0}")]
    Hull(String),
}

/// The volume (m³) of the convex hull of `points`. A set that spans no volume
/// (fewer than four points, or all on one plane) has volume zero.
pub fn hull_volume(points: &[Point3]) -> Result<f64, HullError> {
    if let Some((index, point)) = points
        .iter()
        .enumerate()
        .find(|(_, p)| p.iter().any(|c| !c.is_finite()))
    {
        return Err(HullError::NotFinite {
            index,
            point: *point,
        });
    }
    if points.len() < 4 {
        return Ok(0.0);
    }
    // Repeated points (a hand held still) add nothing but degenerate facets.
    let mut unique = points.to_vec();
    unique.sort_by(|a, b| {
        a.iter()
            .zip(b)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    unique.dedup();
    if unique.len() < 4 {
        return Ok(0.0);
    }
    let hull = qhull::Qh::builder()
        .compute(true)
        .triangulate(true)
        .build_from_iter(unique.iter().copied());
    let hull = match hull {
        Ok(hull) => hull,
        Err(e) if e.kind.error_code() == QHULL_SINGULAR => return Ok(0.0),
        Err(e) => {
            return Err(HullError::Hull(
                e.error_message
                    .unwrap_or_else(|| format!("qhull error {}", e.kind.error_code())),
            ));
        }
    };
    // The centroid of the input lies inside the hull: the hull is the union of the
    // tetrahedra from it to every (triangulated) facet.
    let mut centre = [0.0; 3];
    for p in &unique {
        for axis in 0..3 {
            centre[axis] += p[axis] / unique.len() as f64;
        }
    }
    let mut volume = 0.0;
    for facet in hull.facets() {
        let corners: Vec<&[f64]> = facet
            .vertices()
            .map(|set| set.iter().filter_map(|v| v.point()).collect())
            .unwrap_or_default();
        let [a, b, c] = corners[..] else {
            return Err(HullError::Hull(format!(
                "a triangulated facet has {} vertices",
                corners.len()
            )));
        };
        let edge = |p: &[f64]| [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
        let (u, v, w) = (edge(a), edge(b), edge(c));
        let det = u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
            + u[2] * (v[0] * w[1] - v[1] * w[0]);
        volume += det.abs() / 6.0;
    }
    Ok(volume)
}

/// The volume (m³) of the convex hull of all points of all `paths`.
pub fn paths_hull_volume<'a>(
    paths: impl IntoIterator<Item = &'a Vec<Point3>>,
) -> Result<f64, HullError> {
    let points: Vec<Point3> = paths.into_iter().flatten().copied().collect();
    hull_volume(&points)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cube(side: f64) -> Vec<Point3> {
        let mut corners = Vec::new();
        for x in [0.0, side] {
            for y in [0.0, side] {
                for z in [0.0, side] {
                    corners.push([x + 0.3, y - 0.2, z + 0.5]);
                }
            }
        }
        corners
    }

    #[test]
    fn cube_volume_is_side_cubed_with_interior_and_duplicate_points() {
        let mut points = cube(0.4);
        points.extend(cube(0.4)); // every corner twice
        points.push([0.5, 0.0, 0.7]); // inside
        points.push([0.3, 0.0, 0.7]); // on a face
        let volume = hull_volume(&points).unwrap();
        assert!((volume - 0.064).abs() < 1e-12, "volume {volume}");
    }

    #[test]
    fn tetrahedron_volume_is_a_sixth_of_the_box() {
        let points = [
            [0.0, 0.0, 0.0],
            [0.3, 0.0, 0.0],
            [0.0, 0.5, 0.0],
            [0.0, 0.0, 0.7],
        ];
        let volume = hull_volume(&points).unwrap();
        assert!(
            (volume - 0.3 * 0.5 * 0.7 / 6.0).abs() < 1e-12,
            "volume {volume}"
        );
    }

    fn points_in_sphere(radius: f64, count: usize, on_surface: bool) -> Vec<Point3> {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut points = Vec::new();
        while points.len() < count {
            let p: Point3 = std::array::from_fn(|_| rng.random_range(-radius..radius));
            let r = p.iter().map(|c| c * c).sum::<f64>().sqrt();
            if r <= radius && r > 1e-3 {
                let scale = if on_surface { radius / r } else { 1.0 };
                points.push(p.map(|c| c * scale + 0.4));
            }
        }
        points
    }

    #[test]
    fn random_points_inside_a_sphere_approach_its_volume_from_below() {
        let radius: f64 = 0.5;
        let sphere = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        // The hull of n uniform points misses a share of order n^(-1/2) in 3-D:
        // a few percent for 4000 points.
        let volume = hull_volume(&points_in_sphere(radius, 4000, false)).unwrap();
        assert!(volume < sphere, "hull {volume} exceeds sphere {sphere}");
        assert!(
            volume > 0.9 * sphere,
            "hull {volume} far below sphere {sphere}"
        );
        // Points on the surface are all hull vertices: the inscribed polyhedron is close.
        let volume = hull_volume(&points_in_sphere(radius, 3000, true)).unwrap();
        assert!(volume < sphere, "hull {volume} exceeds sphere {sphere}");
        assert!(
            volume > 0.99 * sphere,
            "hull {volume} far below sphere {sphere}"
        );
    }

    #[test]
    fn interior_points_do_not_change_a_cube() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut points = cube(0.5);
        points.extend((0..2000).map(|_| -> Point3 {
            [
                rng.random_range(0.3..0.8),
                rng.random_range(-0.2..0.3),
                rng.random_range(0.5..1.0),
            ]
        }));
        let volume = hull_volume(&points).unwrap();
        assert!((volume - 0.125).abs() < 1e-12, "volume {volume}");
    }

    #[test]
    fn flat_and_tiny_sets_have_zero_volume() {
        let plane: Vec<Point3> = (0..20)
            .map(|i| [f64::from(i % 5) * 0.1, f64::from(i / 5) * 0.1, 0.2])
            .collect();
        assert_eq!(hull_volume(&plane).unwrap(), 0.0);
        assert_eq!(hull_volume(&plane[..3]).unwrap(), 0.0);
        assert_eq!(hull_volume(&[]).unwrap(), 0.0);
    }

    #[test]
    fn a_thin_slab_keeps_its_volume() {
        // Nearly coplanar sets made chull fail; the hull of a 1 mm slab is exact here.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut points: Vec<Point3> = Vec::new();
        for x in [0.0, 0.6] {
            for y in [0.0, 0.4] {
                for z in [0.0, 0.001] {
                    points.push([x, y, z]);
                }
            }
        }
        points.extend((0..3000).map(|_| -> Point3 {
            [
                rng.random_range(0.0..0.6),
                rng.random_range(0.0..0.4),
                rng.random_range(0.0..0.001),
            ]
        }));
        let volume = hull_volume(&points).unwrap();
        assert!(
            (volume - 0.6 * 0.4 * 0.001).abs() < 1e-12,
            "volume {volume}"
        );
    }

    #[test]
    fn non_finite_points_are_rejected() {
        let mut points = cube(1.0);
        points[3][1] = f64::NAN;
        assert!(matches!(
            hull_volume(&points),
            Err(HullError::NotFinite { index: 3, .. })
        ));
    }

    #[test]
    fn paths_are_pooled() {
        let corners = cube(0.2);
        let paths = vec![corners[..4].to_vec(), corners[4..].to_vec()];
        let volume = paths_hull_volume(&paths).unwrap();
        assert!((volume - 0.008).abs() < 1e-12, "volume {volume}");
    }
}
