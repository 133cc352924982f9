//! `fmi2DoStep` through the exported C API, idle and during a movement (target:
//! 99th percentile < 50 µs for an executing step). Criterion reports the typical
//! time; the per-step percentiles are printed from a separate timed run, because a
//! tail latency is what a real-time master cares about.

use std::ffi::CString;
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use fmi2_cs::ffi::{fmi2CallbackFunctions, fmi2CoSimulation, fmi2Component, fmi2OK, fmi2Status};
use gpdmp_core::kinematics::Arm;
use gpdmp_fmu::exports::*;
use gpdmp_fmu::variables::{Variable, guid, table};

const Q_HOME: [f64; 7] = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0];
const Q_REACH: [f64; 7] = [0.6, 0.9, 0.2, -0.8, 0.1, 0.7, 0.3];
/// 2 ms, the MuJoCo host's control step.
const H: f64 = 0.002;

/// One FMU instance driven through the C functions.
struct Fmu {
    c: fmi2Component,
    table: Vec<Variable>,
    time: f64,
}

fn ok(status: fmi2Status) {
    assert_eq!(status, fmi2OK);
}

impl Fmu {
    fn new() -> Self {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let resources = CString::new(format!(
            "file://{}",
            root.join("models/arm").canonicalize().unwrap().display()
        ))
        .unwrap();
        let table = table();
        let guid = CString::new(guid(&table)).unwrap();
        let callbacks = fmi2CallbackFunctions {
            logger: None,
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        };
        // SAFETY: valid strings and callbacks for the duration of the call.
        let c = unsafe {
            fmi2Instantiate(
                c"bench".as_ptr(),
                fmi2CoSimulation,
                guid.as_ptr(),
                resources.as_ptr(),
                &callbacks,
                0,
                0,
            )
        };
        assert!(!c.is_null());
        let mut fmu = Self {
            c,
            table,
            time: 0.0,
        };
        // SAFETY: `c` is a live instance.
        unsafe {
            ok(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0));
            ok(fmi2EnterInitializationMode(c));
        }
        fmu.set_real("duration", 3.0);
        fmu.set_q(&Q_HOME);
        unsafe { ok(fmi2ExitInitializationMode(c)) };
        fmu
    }

    fn vr(&self, name: &str) -> u32 {
        self.table
            .iter()
            .find(|v| v.name == name)
            .unwrap()
            .value_reference
    }

    fn set_real(&mut self, name: &str, value: f64) {
        let vr = self.vr(name);
        unsafe { ok(fmi2SetReal(self.c, &vr, 1, &value)) };
    }

    fn set_bool(&mut self, name: &str, value: bool) {
        let vr = self.vr(name);
        unsafe { ok(fmi2SetBoolean(self.c, &vr, 1, &(value as i32))) };
    }

    fn get_bool(&self, name: &str) -> bool {
        let (vr, mut value) = (self.vr(name), 0);
        unsafe { ok(fmi2GetBoolean(self.c, &vr, 1, &mut value)) };
        value != 0
    }

    fn set_q(&mut self, q: &[f64; 7]) {
        let vrs: Vec<u32> = (1..=7).map(|i| self.vr(&format!("q_meas[{i}]"))).collect();
        unsafe { ok(fmi2SetReal(self.c, vrs.as_ptr(), 7, q.as_ptr())) };
    }

    fn step(&mut self) {
        unsafe { ok(fmi2DoStep(self.c, self.time, H, 1)) };
        self.time += H;
    }

    /// Teaches one reach and sets a nearby goal, so that execute starts a movement.
    fn taught() -> Self {
        let mut fmu = Self::new();
        fmu.set_bool("teach", true);
        for k in 0..=500 {
            let s = k as f64 / 500.0;
            let q: [f64; 7] = std::array::from_fn(|i| Q_HOME[i] + (Q_REACH[i] - Q_HOME[i]) * s);
            fmu.set_q(&q);
            fmu.step();
        }
        fmu.set_bool("teach", false);
        fmu.set_q(&Q_HOME);
        let arm = Arm::from_urdf_file(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm/lwr.urdf"),
            "tool",
        )
        .unwrap();
        let pose = arm.forward(&Q_REACH);
        let goal = pose.translation.vector + nalgebra::Vector3::new(0.02, -0.01, 0.01);
        for (name, value) in ["goal.x", "goal.y", "goal.z"].into_iter().zip(goal.iter()) {
            fmu.set_real(name, *value);
        }
        let q = pose.rotation;
        for (name, value) in ["goal.qw", "goal.qx", "goal.qy", "goal.qz"]
            .into_iter()
            .zip([q.w, q.i, q.j, q.k])
        {
            fmu.set_real(name, value);
        }
        fmu.step();
        assert!(fmu.get_bool("confident"));
        fmu
    }

    /// Makes sure a movement is running; the restart steps are not part of any timing.
    fn ensure_executing(&mut self) {
        if !self.get_bool("executing") {
            self.set_bool("execute", false);
            self.step();
            self.set_bool("execute", true);
            self.step();
            assert!(self.get_bool("executing"));
        }
    }

    /// Wall time of one step.
    fn timed_step(&mut self) -> Duration {
        let start = Instant::now();
        unsafe { black_box(fmi2DoStep(self.c, self.time, H, 1)) };
        let elapsed = start.elapsed();
        self.time += H;
        elapsed
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

fn percentiles(name: &str, mut samples: Vec<Duration>) {
    samples.sort();
    let at = |p: f64| samples[((samples.len() - 1) as f64 * p) as usize];
    println!(
        "{name}: {} steps, median {:.2?}, p99 {:.2?}, max {:.2?}",
        samples.len(),
        at(0.5),
        at(0.99),
        samples[samples.len() - 1]
    );
}

fn bench_steps(c: &mut Criterion) {
    let mut idle = Fmu::taught();
    c.bench_function("fmi2DoStep idle", |b| b.iter(|| idle.step()));
    percentiles(
        "fmi2DoStep idle",
        (0..20_000).map(|_| idle.timed_step()).collect(),
    );

    let mut moving = Fmu::taught();
    c.bench_function("fmi2DoStep executing", |b| {
        b.iter_custom(|iterations| {
            (0..iterations)
                .map(|_| {
                    moving.ensure_executing();
                    moving.timed_step()
                })
                .sum()
        });
    });
    let samples = (0..20_000)
        .map(|_| {
            moving.ensure_executing();
            moving.timed_step()
        })
        .collect();
    percentiles("fmi2DoStep executing", samples);
}

criterion_group!(benches, bench_steps);
criterion_main!(benches);
