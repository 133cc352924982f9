//! Offscreen pictures of a scene through MuJoCo's renderer (EGL; Mesa's llvmpipe on a
//! CPU-only machine), with hand paths drawn as chains of thin capsules and goals as spheres.

use std::path::Path;

use mujoco_rs::prelude::*;
use mujoco_rs::renderer::MjRenderer;
use nalgebra::Vector3;
use thiserror::Error;

use crate::scene::OVERVIEW_CAMERA;
use crate::sim::ArmSim;

#[derive(Debug, Error)]
pub enum RenderError {
    #[error("the scene has no camera named `{0}`")]
    NoCamera(String),
    #[error(
        "image {width}x{height} is larger than the model's offscreen buffer {max_width}x{max_height} (<visual><global offwidth offheight>)"
    )]
    TooLarge {
        width: u32,
        height: u32,
        max_width: u32,
        max_height: u32,
    },
    #[error("MuJoCo renderer: {0}")]
    Renderer(#[from] RendererError),
    #[error("MuJoCo scene: {0}")]
    Scene(#[from] MjSceneError),
}

/// A path to draw.
#[derive(Debug, Clone)]
pub struct Polyline {
    pub points: Vec<Vector3<f64>>,
    pub rgba: [f32; 4],
    /// Capsule radius (m).
    pub radius: f64,
}

/// A point to mark with a sphere.
#[derive(Debug, Clone, Copy)]
pub struct Marker {
    pub position: Vector3<f64>,
    pub rgba: [f32; 4],
    pub radius: f64,
}

/// Segments drawn per path at most; denser paths are subsampled.
const MAX_SEGMENTS_PER_PATH: usize = 120;

/// Renders the scene in the arm's current state from camera `camera` (the scene's
/// `overview` camera when `None`) to a PNG file.
pub fn render_png(
    sim: &mut ArmSim,
    camera: Option<&str>,
    paths: &[Polyline],
    markers: &[Marker],
    (width, height): (u32, u32),
    out: &Path,
) -> Result<(), RenderError> {
    let camera = camera.unwrap_or(OVERVIEW_CAMERA);
    let camera_id = sim
        .model()
        .name_to_id(MjtObjBase::mjOBJ_CAMERA, camera)
        .ok_or_else(|| RenderError::NoCamera(camera.to_owned()))?;
    let global = &sim.model().vis().global;
    let (max_width, max_height) = (global.offwidth as u32, global.offheight as u32);
    if width > max_width || height > max_height {
        return Err(RenderError::TooLarge {
            width,
            height,
            max_width,
            max_height,
        });
    }
    let geoms = paths
        .iter()
        .map(|p| p.points.len().min(MAX_SEGMENTS_PER_PATH + 1))
        .sum::<usize>()
        + markers.len();
    let mut renderer = MjRenderer::builder()
        .width(width)
        .height(height)
        .num_visual_user_geom(geoms as u32)
        .camera(MjvCamera::new_fixed(camera_id))
        // The builder's default stores the pixels uncompressed (2 MB a render).
        .png_compression(mujoco_rs::renderer::png::Compression::Fast)
        .build(sim.model())?;
    let scene = renderer.user_scene_mut();
    for path in paths {
        let stride = path.points.len().div_ceil(MAX_SEGMENTS_PER_PATH).max(1);
        let mut points: Vec<Vector3<f64>> = path.points.iter().step_by(stride).copied().collect();
        if let Some(last) = path.points.last()
            && points.last() != Some(last)
        {
            points.push(*last);
        }
        for w in points.windows(2) {
            if (w[1] - w[0]).norm() < 1e-6 {
                continue;
            }
            // SAFETY: decoration geoms keep matid = texid = -1 (no material or texture).
            let geom = unsafe {
                scene.try_create_geom(MjtGeom::mjGEOM_CAPSULE, None, None, None, Some(path.rgba))
            }?;
            geom.connect(path.radius, w[0].into(), w[1].into());
        }
    }
    for m in markers {
        // SAFETY: as above.
        unsafe {
            scene.try_create_geom(
                MjtGeom::mjGEOM_SPHERE,
                Some([m.radius; 3]),
                Some(m.position.into()),
                None,
                Some(m.rgba),
            )
        }?;
    }
    renderer.sync_data(sim.data_mut())?;
    renderer.render()?;
    renderer.save_rgb(out)?;
    Ok(())
}
