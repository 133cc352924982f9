//! Step time and load cost against the library size: for D demonstrations (default
//! 100, 1 000, 3 000, 10 000) of N = 100 samples, the time and peak memory of
//! initialising an instance on a library file of D demonstrations (reading it and
//! rebuilding the GPs with the stored kernel: exact up to 1 000, the sparse posterior
//! above), then every `fmi2DoStep` of one cycle at 100 Hz: teaching a demonstration
//! (its falling edge adds it and hands the save to the saver thread; with
//! `gp.optimize` the re-fit runs on a worker above 30 demonstrations), stepping on
//! until the save and the re-fit have finished and the re-fit is swapped in, and
//! executing a movement to a goal, with the most candidates set (32). It reports the falling-edge step and the slowest
//! step of each phase, and how long the save and the re-fit took in the background.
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
use gpdmp_core::limits::MAX_DEMONSTRATIONS;
use gpdmp_fmu::interface::{MAX_CANDIDATES, Var};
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

/// An initialised instance on the library at `path`, and how long initialising took.
fn initialised(path: &Path) -> (Learner, std::time::Duration) {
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
    // The most candidates, on a grid in the workspace: every library change
    // recomputes their uncertainties and the policy's next request.
    learner
        .set_integer(Var::CandidatesN, MAX_CANDIDATES as i32)
        .unwrap();
    for k in 0..MAX_CANDIDATES {
        let grid = [
            0.3 + 0.1 * (k % 4) as f64,
            -0.3 + 0.2 * ((k / 4) % 4) as f64,
            0.2 + 0.2 * (k / 16) as f64,
        ];
        for (a, x) in grid.iter().enumerate() {
            learner.set_real(Var::Candidate(k, a), *x).unwrap();
        }
    }
    let started = Instant::now();
    learner.exit_initialization(&mut Notes::default()).unwrap();
    (learner, started.elapsed())
}

fn measure(size: usize) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("library.json");
    write_library(&path, size);
    let file_mib = std::fs::metadata(&path).unwrap().len() as f64 / (1 << 20) as f64;
    let (mut learner, load) = initialised(&path);
    let load_peak = peak_resident_mib();
    // A full library takes no more: the cycle runs on one demonstration fewer.
    let cycle = size.min(MAX_DEMONSTRATIONS - 1);
    if cycle < size {
        drop(learner);
        write_library(&path, cycle);
        learner = initialised(&path).0;
    }

    let mut time = 0.0;
    let mut slowest = Slowest::default();
    let mut step = |learner: &mut Learner, phase: Phase| {
        let (started, cpu) = (Instant::now(), thread_cpu_seconds());
        let mut notes = Notes::default();
        learner.do_step(time, H, &mut notes).unwrap();
        for line in notes.errors.iter().chain(&notes.warnings) {
            eprintln!("D = {size}: {line}");
        }
        slowest.record(
            phase,
            started.elapsed().as_secs_f64(),
            thread_cpu_seconds() - cpu,
        );
        time += H;
    };
    learner.set_boolean(Var::Teach, true).unwrap();
    for k in 0..=100 {
        let s = k as f64 / 100.0;
        for j in 0..7 {
            let q = Q_HOME[j] + (Q_REACH[j] - Q_HOME[j]) * s;
            learner.set_real(Var::QMeas(j), q).unwrap();
        }
        step(&mut learner, Phase::Recording);
    }
    learner.set_boolean(Var::Teach, false).unwrap();
    step(&mut learner, Phase::FallingEdge);
    let background = Instant::now();
    let mut steps = 0usize;
    while learner.background_work_pending() {
        step(&mut learner, Phase::Background);
        // Paced (as a master waiting for another FMU would), so the loop does not
        // take the core the workers need.
        std::thread::sleep(std::time::Duration::from_millis(1));
        steps += 1;
        assert!(
            background.elapsed().as_secs() < 900,
            "the background work does not end"
        );
    }
    let background = background.elapsed().as_secs_f64();
    assert_eq!(learner.get_integer(Var::NDemos) as usize, cycle + 1);
    assert!(learner.get_boolean(Var::LibrarySaved));
    // Execute to a goal near the demonstrated ones, whatever the uncertainty.
    learner.set_real(Var::UTrig, 10.0).unwrap();
    for (a, x) in [0.45, 0.1, 0.3].iter().enumerate() {
        learner.set_real(Var::GoalPosition(a), *x).unwrap();
    }
    learner.set_boolean(Var::Execute, true).unwrap();
    step(&mut learner, Phase::Execute);
    assert!(learner.get_boolean(Var::Executing));
    while learner.get_boolean(Var::Executing) {
        step(&mut learner, Phase::Execute);
    }
    let ms = |(wall, cpu): (f64, f64)| format!("{:6.2}/{:6.2}", wall * 1e3, cpu * 1e3);
    println!(
        "D = {size:>6} ({cycle} in the cycle): file {file_mib:6.1} MiB, init {:7.3} s, peak {load_peak:6.0} MiB | \
         slowest step in ms (wall/thread CPU): recording {}, falling edge {}, background {} \
         ({steps} steps, {background:5.1} s until saved and re-fitted), execute {}; \
         {} steps over 20 ms wall | peak {:6.0} MiB",
        load.as_secs_f64(),
        ms(slowest.recording),
        ms(slowest.falling_edge),
        ms(slowest.background),
        ms(slowest.execute),
        slowest.over_budget,
        peak_resident_mib()
    );
}

#[derive(Clone, Copy)]
enum Phase {
    Recording,
    FallingEdge,
    Background,
    Execute,
}

/// The longest step of each phase: wall-clock and the step thread's CPU time (s).
/// On a loaded machine the wall clock includes time the thread waited for a core.
#[derive(Default)]
struct Slowest {
    recording: (f64, f64),
    falling_edge: (f64, f64),
    background: (f64, f64),
    execute: (f64, f64),
    over_budget: usize,
}

impl Slowest {
    fn record(&mut self, phase: Phase, wall: f64, cpu: f64) {
        let slot = match phase {
            Phase::Recording => &mut self.recording,
            Phase::FallingEdge => &mut self.falling_edge,
            Phase::Background => &mut self.background,
            Phase::Execute => &mut self.execute,
        };
        *slot = (slot.0.max(wall), slot.1.max(cpu));
        self.over_budget += usize::from(wall > 0.020);
    }
}

/// CPU time of the calling thread (s).
fn thread_cpu_seconds() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime only writes the timespec it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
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
