//! A saved library reads back bit for bit: saving merges the file on disk by exact
//! equality of the demonstrations' numbers, so a number that did not round-trip
//! would add every earlier demonstration a second time (seen in closed loop: the
//! file then predicted a smaller u than the FMU that wrote it).

use gpdmp_core::demonstration::Demonstration;
use gpdmp_core::gp::{GpSettings, TrajectoryGp};
use gpdmp_core::library::Library;
use nalgebra::{UnitQuaternion, Vector3};

#[test]
fn demonstrations_round_trip_exactly_and_a_second_save_adds_nothing() {
    // Numbers with full 17-digit mantissas, as measured hand positions have.
    let demos: Vec<Demonstration> = (0..4)
        .map(|d| {
            let positions = (0..50)
                .map(|k| {
                    let t = k as f64 / 49.0;
                    let wobble = ((d * 50 + k) as f64 * 0.618_033_988_749_894_9).sin() * 1e-3;
                    Vector3::new(
                        0.4 + 0.3 * t + wobble,
                        -0.2 * d as f64 * t + wobble / 3.0,
                        0.3 + 0.1 * t,
                    )
                })
                .collect();
            Demonstration::from_resampled(
                positions,
                UnitQuaternion::from_euler_angles(0.3 + 0.1 * d as f64, -0.2, 1.1),
            )
            .unwrap()
        })
        .collect();
    let gp = TrajectoryGp::fit(&demos, GpSettings::default()).unwrap();
    let library = Library::from_gp(&gp);
    let back = Library::from_bytes(&library.to_bytes()).unwrap();
    for (a, b) in library.demonstrations().iter().zip(back.demonstrations()) {
        for (p, q) in a.positions().iter().zip(b.positions()) {
            for axis in 0..3 {
                assert_eq!(p[axis].to_bits(), q[axis].to_bits());
            }
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("library.json");
    library.save(&path).unwrap();
    library.save(&path).unwrap();
    assert_eq!(Library::load(&path).unwrap().demonstrations().len(), 4);
}
