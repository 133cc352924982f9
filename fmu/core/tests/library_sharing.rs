//! Two processes teaching into one library file lose no demonstration.
//!
//! The test runs this test binary twice more as writers (selected by an environment
//! variable): each loads the shared file once, as an FMU instance does at
//! initialisation, then adds and saves its own demonstrations one at a time, adopting
//! what the other saved, as the learner does.

use std::path::Path;
use std::process::Command;

use gpdmp_core::demonstration::Demonstration;
use gpdmp_core::gp::GpSettings;
use gpdmp_core::library::Library;
use nalgebra::{UnitQuaternion, Vector3};

const WRITER: &str = "GPDMP_LIBRARY_WRITER";
const SAMPLES: usize = 12;
const PER_WRITER: usize = 15;

/// A distinct demonstration per writer and index.
fn demo(writer: usize, k: usize) -> Demonstration {
    let start = Vector3::new(0.3, 0.0, 0.4);
    let goal = Vector3::new(0.4 + 0.01 * k as f64, 0.2 * writer as f64 - 0.1, 0.2);
    let positions = (0..SAMPLES)
        .map(|i| start + (goal - start) * (i as f64 / (SAMPLES - 1) as f64))
        .collect();
    Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap()
}

fn write_as(writer: usize, path: &Path) {
    let mut library = Library::load(path).unwrap();
    // Both writers have loaded before either saves: without the merge, each would
    // overwrite the other's demonstrations.
    let ready = |w: usize| path.with_extension(format!("ready-{w}"));
    std::fs::write(ready(writer), b"").unwrap();
    let started = std::time::Instant::now();
    while !ready(1 - writer).exists() {
        assert!(
            started.elapsed().as_secs() < 30,
            "the other writer never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    for k in 0..PER_WRITER {
        library.push(demo(writer, k)).unwrap();
        let saved = library.save(path).unwrap();
        for other in saved.from_disk {
            library.push(other).unwrap();
        }
    }
}

/// The writers' role; a no-op when the test harness runs it on its own.
#[test]
fn writer_process() {
    if let Ok(spec) = std::env::var(WRITER) {
        let (writer, path) = spec.split_once(':').unwrap();
        write_as(writer.parse().unwrap(), Path::new(path));
    }
}

#[test]
fn two_processes_on_one_library_lose_no_update() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shared.json");
    Library::new(SAMPLES, GpSettings::default())
        .unwrap()
        .save(&path)
        .unwrap();
    let exe = std::env::current_exe().unwrap();
    let writers: Vec<_> = (0..2)
        .map(|w| {
            Command::new(&exe)
                .args(["--exact", "writer_process", "--test-threads", "1"])
                .env(WRITER, format!("{w}:{}", path.display()))
                .spawn()
                .unwrap()
        })
        .collect();
    for mut writer in writers {
        assert!(writer.wait().unwrap().success());
    }
    let on_disk = Library::load(&path).unwrap();
    assert_eq!(on_disk.demonstrations().len(), 2 * PER_WRITER);
    for w in 0..2 {
        for k in 0..PER_WRITER {
            assert!(
                on_disk.demonstrations().contains(&demo(w, k)),
                "writer {w}'s demonstration {k} was lost"
            );
        }
    }
    // Nothing but the library and the writers' start marks is left beside it.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
}
