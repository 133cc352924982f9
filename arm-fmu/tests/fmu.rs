//! The packaged `target/fmu/MujocoArm.fmu` driven through the `fmi` 0.8 importer, as
//! any Rust FMI tool would (build it first with `package-fmu`): the same `q_ref`
//! sequence gives the host's own MuJoCo loop's `q_meas`, instances on two threads are
//! independent, and bad scenes, NaN references and calls in the wrong order are refused.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, Instance};
use fmi::traits::FmiImport;
use fmi::{CS, fmi2::Fmi2Error};
use gpdmp_arm_sim::sim::{ArmSim, JointVector};

const H: f64 = 0.01;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn import() -> Fmi2Import {
    let path = root().join("target/fmu/MujocoArm.fmu");
    assert!(
        path.exists(),
        "{} is missing: run `cargo run --release -p gpdmp-packaging --bin package-fmu` first",
        path.display()
    );
    fmi::import::from_path::<Fmi2Import>(path).expect("the FMU imports")
}

struct Driver {
    instance: Instance<CS>,
    vr: HashMap<String, u32>,
    time: f64,
}

impl Driver {
    fn new(import: &Fmi2Import, name: &str) -> Self {
        let vr = import
            .model_description()
            .get_model_variables()
            .map(|v| (v.name.clone(), v.value_reference))
            .collect();
        let instance = import
            .instantiate_cs(name, false, true)
            .expect("instantiates");
        Self {
            instance,
            vr,
            time: 0.0,
        }
    }

    fn initialize(&mut self, scene: Option<&str>) -> Result<(), Fmi2Error> {
        self.instance.setup_experiment(None, 0.0, None)?;
        self.instance.enter_initialization_mode()?;
        if let Some(scene) = scene {
            self.set_string("scene", scene)?;
        }
        self.instance.exit_initialization_mode()?;
        Ok(())
    }

    fn vrs(&self, prefix: &str) -> Vec<u32> {
        (1..=7)
            .map(|i| self.vr[&format!("{prefix}[{i}]")])
            .collect()
    }

    fn set_string(&mut self, name: &str, value: &str) -> Result<(), Fmi2Error> {
        let value = std::ffi::CString::new(value).unwrap();
        self.instance
            .set_string(&[self.vr[name]], &[value])
            .map(|_| ())
    }

    fn set_q_ref(&mut self, q: &JointVector) -> Result<(), Fmi2Error> {
        let vrs = self.vrs("q_ref");
        self.instance.set_real(&vrs, q).map(|_| ())
    }

    fn q_meas(&mut self) -> JointVector {
        let vrs = self.vrs("q_meas");
        let mut q = [0.0; 7];
        self.instance.get_real(&vrs, &mut q).unwrap();
        q
    }

    fn real(&mut self, name: &str) -> f64 {
        let mut v = [0.0];
        self.instance.get_real(&[self.vr[name]], &mut v).unwrap();
        v[0]
    }

    fn step(&mut self) -> Result<(), Fmi2Error> {
        self.instance.do_step(self.time, H, true)?;
        self.time += H;
        Ok(())
    }
}

/// A joint path away from the start posture and back, 3 s at 100 Hz.
fn reference(start: &JointVector, k: usize) -> JointVector {
    let t = k as f64 * H;
    std::array::from_fn(|i| {
        start[i] + 0.4 * (1.0 + i as f64 * 0.1) * (0.9 * t).sin() * (t / 3.0).min(1.0)
    })
}

/// The host's own loop (the session's control step): servo targets once per control
/// step, then the physics steps of the step.
fn host_loop(scene: &str, steps: usize) -> Vec<JointVector> {
    let mut sim = ArmSim::load(&root().join(format!("models/scenes/{scene}.xml"))).unwrap();
    let start = sim.layout().start_posture(sim.model());
    let substeps = (H / sim.timestep()).round() as usize;
    let mut contacts = Vec::new();
    (0..steps)
        .map(|k| {
            sim.set_servo_targets(&reference(&start, k));
            for _ in 0..substeps {
                sim.step(&mut contacts);
            }
            sim.joint_positions()
        })
        .collect()
}

fn fmu_loop(import: &Fmi2Import, name: &str, scene: &str, steps: usize) -> Vec<JointVector> {
    let mut fmu = Driver::new(import, name);
    fmu.initialize(Some(scene)).unwrap();
    let start = fmu.q_meas();
    (0..steps)
        .map(|k| {
            fmu.set_q_ref(&reference(&start, k)).unwrap();
            fmu.step().unwrap();
            fmu.q_meas()
        })
        .collect()
}

fn largest_difference(a: &[JointVector], b: &[JointVector]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn the_same_references_give_the_host_loops_joint_positions() {
    let import = import();
    for scene in ["free", "table"] {
        let host = host_loop(scene, 300);
        let fmu = fmu_loop(&import, scene, scene, 300);
        let moved = largest_difference(&host[..1], &host[299..]);
        assert!(moved > 0.1, "{scene}: the path moves the arm ({moved} rad)");
        let difference = largest_difference(&host, &fmu);
        eprintln!(
            "{scene}: largest |q_meas(FMU) - q_meas(host loop)| over 300 steps: {difference:e} rad"
        );
        assert!(difference <= 1e-9, "{scene}: {difference} rad");
    }
}

#[test]
fn instances_on_two_threads_are_independent() {
    let import = import();
    let alone = fmu_loop(&import, "alone", "free", 150);
    std::thread::scope(|s| {
        let a = s.spawn(|| fmu_loop(&import, "a", "free", 150));
        let b = s.spawn(|| fmu_loop(&import, "b", "assembly", 150));
        let a = a.join().unwrap();
        b.join().unwrap();
        assert_eq!(largest_difference(&alone, &a), 0.0);
    });
}

#[test]
fn a_missing_or_broken_scene_is_refused_and_the_old_one_kept() {
    let import = import();
    let broken = tempfile_with("<mujoco><worldbody><body></mujoco>");
    for scene in ["/no/such/scene.xml", broken.to_str().unwrap(), ""] {
        let mut fmu = Driver::new(&import, "bad");
        fmu.instance.enter_initialization_mode().unwrap();
        assert!(fmu.set_string("scene", scene).is_err(), "{scene}");
        fmu.instance.exit_initialization_mode().unwrap();
        fmu.step().unwrap();
    }
    std::fs::remove_file(broken).unwrap();
}

fn tempfile_with(text: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("mujoco-arm-broken-{}.xml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn nan_references_are_refused_and_the_arm_holds() {
    let import = import();
    let mut fmu = Driver::new(&import, "nan");
    fmu.initialize(None).unwrap();
    let start = fmu.q_meas();
    for _ in 0..50 {
        fmu.step().unwrap();
    }
    let mut q = start;
    q[1] = f64::NAN;
    assert!(fmu.set_q_ref(&q).is_err());
    assert_eq!(fmu.real("q_ref[2]"), start[1]);
    for _ in 0..50 {
        fmu.step().unwrap();
    }
    let held = fmu.q_meas();
    assert!(largest_difference(&[start], &[held]) < 1e-3, "{held:?}");
}

#[test]
fn calls_in_the_wrong_order_and_bad_step_sizes_are_refused() {
    let import = import();
    let mut fmu = Driver::new(&import, "order");
    assert!(fmu.step().is_err(), "no step before initialisation");
    fmu.initialize(None).unwrap();
    assert!(fmu.instance.enter_initialization_mode().is_err());
    assert!(
        fmu.set_string("scene", "table").is_err(),
        "scene is fixed after initialisation"
    );
    assert!(
        fmu.instance.do_step(0.0, 0.003, true).is_err(),
        "not a multiple of 2 ms"
    );
}
