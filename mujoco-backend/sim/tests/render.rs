//! MuJoCo's offscreen renderer draws the scene and the paths drawn into it.

use std::collections::HashMap;
use std::fs::File;
use std::path::Path;

use gpdmp_sim::render::{Marker, Polyline, RenderError, render_png};
use gpdmp_sim::scene;
use gpdmp_sim::sim::ArmSim;
use gpdmp_sim::teacher::{Teacher, TeacherSettings};
use mujoco_rs::renderer::png;

fn read_rgb(path: &Path) -> (Vec<u8>, u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (buf, info.width, info.height)
}

#[test]
fn rendered_scene_is_not_blank_and_shows_the_drawn_paths() {
    let dir = tempfile::tempdir().unwrap();
    let mut sim = ArmSim::load(&scene::scene_path("table")).unwrap();
    let teacher = Teacher::new(scene::obstacles(&sim), TeacherSettings::default());
    let start = sim.hand_pose();
    let goals = scene::goals(&sim);
    let paths: Vec<Polyline> = goals
        .iter()
        .map(|g| Polyline {
            points: teacher
                .intended_path(&start, g, 0.01)
                .unwrap()
                .positions()
                .collect(),
            rgba: [1.0, 0.0, 1.0, 1.0],
            radius: 0.006,
        })
        .collect();
    let markers: Vec<Marker> = goals
        .iter()
        .map(|g| Marker {
            position: g.pose.position,
            rgba: [0.0, 1.0, 0.0, 1.0],
            radius: 0.015,
        })
        .collect();
    let size = (320, 240);
    let plain = dir.path().join("plain.png");
    let drawn = dir.path().join("drawn.png");
    render_png(&mut sim, None, &[], &[], size, &plain).unwrap();
    render_png(&mut sim, None, &paths, &markers, size, &drawn).unwrap();

    let (rgb, w, h) = read_rgb(&plain);
    assert_eq!((w, h), size);
    // Compressed: a render is not stored as its raw pixels.
    let bytes = std::fs::metadata(&drawn).unwrap().len() as usize;
    assert!(bytes < rgb.len() / 2, "{bytes} bytes for {} pixels", w * h);
    let mut colours: HashMap<[u8; 3], usize> = HashMap::new();
    for px in rgb.chunks(3) {
        *colours.entry([px[0], px[1], px[2]]).or_default() += 1;
    }
    let pixels = (w * h) as usize;
    let most_common = colours.values().max().copied().unwrap();
    assert!(colours.len() > 200, "only {} colours", colours.len());
    assert!(
        most_common < pixels / 2,
        "one colour covers {most_common} of {pixels} pixels"
    );

    // The magenta paths and green markers appear only in the second picture.
    let (with_paths, _, _) = read_rgb(&drawn);
    let magenta = |img: &[u8]| {
        img.chunks(3)
            .filter(|p| p[0] > 150 && p[1] < 90 && p[2] > 150)
            .count()
    };
    assert!(
        magenta(&with_paths) > 100,
        "{} magenta pixels",
        magenta(&with_paths)
    );
    assert!(magenta(&rgb) < 10);
}

#[test]
fn oversized_images_and_unknown_cameras_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut sim = ArmSim::load(&scene::scene_path("free")).unwrap();
    let out = dir.path().join("x.png");
    let err = render_png(&mut sim, None, &[], &[], (100_000, 10), &out).unwrap_err();
    assert!(matches!(err, RenderError::TooLarge { .. }), "{err}");
    let err = render_png(&mut sim, Some("nope"), &[], &[], (64, 48), &out).unwrap_err();
    assert!(matches!(err, RenderError::NoCamera(_)), "{err}");
}
