//! The task at another size: a scene's objects, obstacles and goal sites scaled about
//! the hand's start position by a factor s, the arm itself unchanged (docs/design.md
//! §4, "task scale"). With the teacher's lengths scaled alike, every demonstration of
//! the scaled task is the original one scaled about the start, so the learner's
//! calibration can be compared across sizes with everything else equal.
//!
//! The compiled model is edited in place rather than regenerated: positions of the
//! scene's top-level bodies and world-body geoms and sites map as `home + s (p − home)`,
//! everything inside a scene body (positions in its frame, sizes, bounding boxes)
//! multiplies by s. Planes (the floor) stay. The scaled geoms do not collide with the
//! arm (see [`scale_scene`]); MuJoCo's per-body bounding-volume trees were compiled
//! for the unscaled geoms, so the mid-phase that reads them is switched off too.

use mujoco_rs::prelude::*;

use crate::sim::ArmLayout;

/// Scales every non-arm body, geom and site of `model` about `home` by `s` (see the
/// module doc). `s = 1` leaves the model as it is.
pub fn scale_scene(model: &mut MjModel, layout: &ArmLayout, home: [f64; 3], s: f64) {
    if s == 1.0 {
        return;
    }
    let about_home = |p: &mut [f64; 3]| {
        for a in 0..3 {
            p[a] = home[a] + s * (p[a] - home[a]);
        }
    };
    let scaled = |p: &mut [f64; 3]| {
        for v in p.iter_mut() {
            *v *= s;
        }
    };
    let nbody = model.ffi().nbody as usize;
    let scene_body: Vec<bool> = (0..nbody).map(|b| !layout.is_arm_body(model, b)).collect();
    let parents: Vec<usize> = model.body_parentid().iter().map(|&p| p as usize).collect();
    for (b, pos) in model.body_pos_mut().iter_mut().enumerate() {
        if b == 0 || !scene_body[b] {
            continue;
        }
        if parents[b] == 0 {
            about_home(pos);
        } else {
            scaled(pos);
        }
    }
    let geom_body: Vec<usize> = model.geom_bodyid().iter().map(|&b| b as usize).collect();
    let geom_kept: Vec<bool> = model
        .geom_type()
        .iter()
        .zip(&geom_body)
        .map(|(t, &b)| !scene_body[b] || *t == MjtGeomBase::mjGEOM_PLANE)
        .collect();
    for (g, pos) in model.geom_pos_mut().iter_mut().enumerate() {
        if geom_kept[g] {
            continue;
        }
        if geom_body[g] == 0 {
            about_home(pos);
        } else {
            scaled(pos);
        }
    }
    for (g, size) in model.geom_size_mut().iter_mut().enumerate() {
        if !geom_kept[g] {
            scaled(size);
        }
    }
    // (centre, half-sizes), both in the geom's own frame.
    for (g, aabb) in model.geom_aabb_mut().iter_mut().enumerate() {
        if !geom_kept[g] {
            aabb.iter_mut().for_each(|v| *v *= s);
        }
    }
    for (g, radius) in model.geom_rbound_mut().iter_mut().enumerate() {
        if !geom_kept[g] {
            *radius *= s;
        }
    }
    let site_body: Vec<usize> = model.site_bodyid().iter().map(|&b| b as usize).collect();
    for (i, pos) in model.site_pos_mut().iter_mut().enumerate() {
        match site_body[i] {
            0 => about_home(pos),
            b if scene_body[b] => scaled(pos),
            _ => {}
        }
    }
    for (i, size) in model.site_size_mut().iter_mut().enumerate() {
        if scene_body[site_body[i]] {
            scaled(size);
        }
    }
    // The arm keeps its size, so below s = 1 its links do not fit the shrunken scene
    // (a 10 cm forearm in a shelf 8 cm high): the scaled geoms stop colliding with it
    // (conaffinity 0 against the arm's contype 2; contype 1 still marks them as
    // obstacles for the teacher, who keeps routing around them at the scaled
    // clearance). These runs measure the learner at another size, not contacts.
    for (g, affinity) in model.geom_conaffinity_mut().iter_mut().enumerate() {
        if !geom_kept[g] {
            *affinity = 0;
        }
    }
    model.opt_mut().disableflags |= MjtDisableBit::mjDSBL_MIDPHASE as i32;
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use crate::sim::ArmSim;

    fn scene(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../models/scenes/{name}.xml"))
    }

    #[test]
    fn goals_and_obstacles_scale_about_the_start_and_the_arm_stays() {
        let s = 0.4;
        let plain = ArmSim::load(&scene("assembly")).unwrap();
        let scaled = ArmSim::load_scaled(&scene("assembly"), s).unwrap();
        let home = plain.hand_pose().position;
        assert!((scaled.hand_pose().position - home).norm() < 1e-12);
        let (a, b) = (plain.data().site_xpos(), scaled.data().site_xpos());
        let mut goals = 0;
        for site in 0..plain.model().ffi().nsite as usize {
            if site == plain.layout().hand_site {
                continue;
            }
            let expected: [f64; 3] = std::array::from_fn(|k| home[k] + s * (a[site][k] - home[k]));
            for k in 0..3 {
                assert!(
                    (b[site][k] - expected[k]).abs() < 1e-9,
                    "site {site} axis {k}"
                );
            }
            goals += 1;
        }
        assert!(goals >= 10);
        let (ga, gb) = (plain.model().geom_size(), scaled.model().geom_size());
        let types = plain.model().geom_type();
        let mut obstacles = 0;
        for g in 0..plain.model().ffi().ngeom as usize {
            let body = plain.model().geom_bodyid()[g] as usize;
            if plain.layout().is_arm_body(plain.model(), body) {
                assert_eq!(ga[g], gb[g]);
                continue;
            }
            if types[g] == mujoco_rs::prelude::MjtGeomBase::mjGEOM_PLANE {
                continue;
            }
            for k in 0..3 {
                assert!((gb[g][k] - s * ga[g][k]).abs() < 1e-12);
            }
            assert_eq!(scaled.model().geom_conaffinity()[g], 0);
            obstacles += 1;
        }
        assert!(obstacles > 10);
        assert!(ArmSim::load_scaled(&scene("assembly"), 0.0).is_err());
    }
}
