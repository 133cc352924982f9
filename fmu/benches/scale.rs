//! Step time and load cost against the library size: for D demonstrations (default
//! 100, 1 000, 3 000, 10 000) of N = 100 samples, the time and peak memory of
//! initialising an instance on a library file of D demonstrations (reading it and
//! rebuilding the GPs with the stored kernel), and the longest `fmi2DoStep` of one
//! demonstration taught on top of it at 100 Hz — the falling edge of `teach` adds it,
//! fits the hyperparameters (`gp.optimize`: on a worker thread above 50
//! demonstrations) and saves the library; the save alone is timed again afterwards.
//!
//! `cargo bench -p gpdmp-fmu --bench scale [-- SIZES...]`. Each size runs in a fresh
//! process, so the peak resident memory (VmHWM) is that size's alone.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use fmi2_cs::model::{Model, Notes};
use gpdmp_core::demonstration::Demonstration;
use gpdmp_core::gp::GpSettings;
use gpdmp_core::library::Library;
use gpdmp_fmu::interface::Var;
use gpdmp_fmu::learner::Learner;
use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SIZE_VARIABLE: &str = "GPDMP_SCALE_SIZE";
const N_SAMPLES: usize = 100;
const H: f64 = 0.01;
const Q_HOME: [f64; 7] = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0];
const Q_REACH: [f64; 7] = [0.6, 0.9, 0.2, -0.8, 0.1, 0.7, 0.3];

/// A reach from near home to a random goal in the workspace, with a lift.
fn demonstration(rng: &mut ChaCha8Rng) -> Demonstration {
    let start =
        Vector3::new(0.3, 0.0, 0.4) + Vector3::from_fn(|_, _| rng.random_range(-0.01..0.01));
    let goal = Vector3::new(
        rng.random_range(0.3..0.7),
        rng.random_range(-0.4..0.4),
        rng.random_range(0.1..0.5),
    );
    let positions = (0..N_SAMPLES)
        .map(|k| {
            let s = k as f64 / (N_SAMPLES - 1) as f64;
            let blend = s * s * (3.0 - 2.0 * s);
            start + (goal - start) * blend + Vector3::z() * 0.1 * (std::f64::consts::PI * s).sin()
        })
        .collect();
    Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap()
}

/// A library file of `size` demonstrations that carries the initial kernel, so
/// loading it rebuilds the GPs without fitting.
fn write_library(path: &Path, size: usize) {
    let settings = GpSettings::default();
    let mut library = Library::new(N_SAMPLES, settings).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..size {
        library.push(demonstration(&mut rng)).unwrap();
    }
    let kernel = serde_json::to_string(&settings.initial_kernel()).unwrap();
    let text = String::from_utf8(library.to_bytes()).unwrap().replacen(
        "\"kernel\": null",
        &format!("\"kernel\": {kernel}"),
        1,
    );
    std::fs::write(path, text).unwrap();
}

fn peak_resident_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).unwrap();
    let kib: f64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    kib / 1024.0
}

fn measure(size: usize) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("library.json");
    write_library(&path, size);
    let file_mib = std::fs::metadata(&path).unwrap().len() as f64 / (1 << 20) as f64;

    let resources = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm");
    let mut learner = Learner::instantiate(Some(&resources)).unwrap();
    learner
        .set_string(Var::LibraryPath, path.to_str().unwrap())
        .unwrap();
    learner
        .set_integer(Var::NSamples, N_SAMPLES as i32)
        .unwrap();
    for (j, q) in Q_HOME.iter().enumerate() {
        learner.set_real(Var::QMeas(j), *q).unwrap();
    }
    let started = Instant::now();
    learner.exit_initialization(&mut Notes::default()).unwrap();
    let load = started.elapsed();
    let load_peak = peak_resident_mib();

    let mut time = 0.0;
    let mut longest = (0.0f64, "");
    let mut step = |learner: &mut Learner, label: &'static str| {
        let started = Instant::now();
        learner.do_step(time, H, &mut Notes::default()).unwrap();
        let took = started.elapsed().as_secs_f64();
        if took > longest.0 {
            longest = (took, label);
        }
        time += H;
    };
    learner.set_boolean(Var::Teach, true).unwrap();
    for k in 0..=100 {
        let s = k as f64 / 100.0;
        for j in 0..7 {
            let q = Q_HOME[j] + (Q_REACH[j] - Q_HOME[j]) * s;
            learner.set_real(Var::QMeas(j), q).unwrap();
        }
        step(&mut learner, "recording");
    }
    learner.set_boolean(Var::Teach, false).unwrap();
    let started = Instant::now();
    step(&mut learner, "falling edge");
    let falling = started.elapsed();
    for _ in 0..100 {
        step(&mut learner, "after the falling edge");
    }
    assert_eq!(learner.get_integer(Var::NDemos) as usize, size + 1);
    // The save alone, as the falling edge does it (merge with the file, write, fsync).
    let library = Library::load(&path).unwrap();
    let started = Instant::now();
    library.save(&path).unwrap();
    let save = started.elapsed();
    println!(
        "D = {size:>6}: file {file_mib:7.1} MiB, initialisation {:8.3} s, peak {load_peak:7.0} MiB; \
         falling-edge step {:8.4} s (of which saving {:6.4} s), longest step {:8.4} s ({}), peak {:7.0} MiB",
        load.as_secs_f64(),
        falling.as_secs_f64(),
        save.as_secs_f64(),
        longest.0,
        longest.1,
        peak_resident_mib()
    );
}

fn main() {
    if let Ok(size) = std::env::var(SIZE_VARIABLE) {
        measure(size.parse().unwrap());
        return;
    }
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![100, 1_000, 3_000, 10_000]
    } else {
        sizes
    };
    let exe = std::env::current_exe().unwrap();
    for size in sizes {
        let status = Command::new(&exe)
            .env(SIZE_VARIABLE, size.to_string())
            .status()
            .unwrap();
        assert!(status.success(), "size {size} failed");
    }
}
