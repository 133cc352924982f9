//! The packaged `target/fmu/GpDmp.fmu` driven through the `fmi` 0.8 importer, as any
//! Rust FMI tool would (build it first with `package-fmu`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use fmi::fmi2::binding::{self, Fmi2Binding};
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, Instance};
use fmi::traits::{FmiImport, FmiStatus};
use fmi::{CS, fmi2::Fmi2Error};
use gpdmp_core::kinematics::Arm;
use gpdmp_fmu::event::Event;
use nalgebra::Vector3;

const Q_HOME: [f64; 7] = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0];
const Q_REACH: [f64; 7] = [0.6, 0.9, 0.2, -0.8, 0.1, 0.7, 0.3];
const H: f64 = 0.01;

fn fmu_path() -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu/GpDmp.fmu");
    assert!(
        path.exists(),
        "{} is missing: run `cargo run --release -p gpdmp-packaging --bin package-fmu` first",
        path.display()
    );
    path
}

fn import() -> Fmi2Import {
    fmi::import::from_path::<Fmi2Import>(fmu_path()).expect("the FMU imports")
}

/// Variable name -> value reference, from the FMU's modelDescription.xml.
fn value_references(import: &Fmi2Import) -> HashMap<String, u32> {
    import
        .model_description()
        .get_model_variables()
        .map(|v| (v.name.clone(), v.value_reference))
        .collect()
}

fn smooth(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

fn blend(from: &[f64; 7], to: &[f64; 7], s: f64) -> [f64; 7] {
    std::array::from_fn(|i| from[i] + (to[i] - from[i]) * smooth(s))
}

/// An fmi-crate instance with by-name access and its own clock.
struct Driver {
    instance: Instance<CS>,
    vr: HashMap<String, u32>,
    time: f64,
}

impl Driver {
    fn new(import: &Fmi2Import, name: &str) -> Self {
        let instance = import
            .instantiate_cs(name, false, true)
            .expect("instantiates");
        Self {
            instance,
            vr: value_references(import),
            time: 0.0,
        }
    }

    fn initialize(&mut self, duration: f64) {
        self.instance
            .setup_experiment(None, 0.0, None)
            .ok()
            .unwrap();
        self.instance.enter_initialization_mode().unwrap();
        self.set_real("duration", duration).unwrap();
        self.instance.exit_initialization_mode().unwrap();
    }

    fn vr(&self, name: &str) -> u32 {
        self.vr[name]
    }

    fn set_real(&mut self, name: &str, value: f64) -> Result<(), Fmi2Error> {
        let vr = self.vr(name);
        self.instance.set_real(&[vr], &[value]).map(|_| ())
    }

    fn set_bool(&mut self, name: &str, value: bool) {
        let vr = self.vr(name);
        self.instance.set_boolean(&[vr], &[value as i32]).unwrap();
    }

    fn set_q(&mut self, q: &[f64; 7]) {
        let vrs: Vec<u32> = (1..=7).map(|i| self.vr(&format!("q_meas[{i}]"))).collect();
        self.instance.set_real(&vrs, q).unwrap();
    }

    fn real(&mut self, name: &str) -> f64 {
        let mut v = [0.0];
        let vr = self.vr(name);
        self.instance.get_real(&[vr], &mut v).unwrap();
        v[0]
    }

    fn boolean(&mut self, name: &str) -> bool {
        let mut v = [0];
        let vr = self.vr(name);
        self.instance.get_boolean(&[vr], &mut v).unwrap();
        v[0] != 0
    }

    fn integer(&mut self, name: &str) -> i32 {
        let mut v = [0];
        let vr = self.vr(name);
        self.instance.get_integer(&[vr], &mut v).unwrap();
        v[0]
    }

    fn q_ref(&mut self) -> [f64; 7] {
        let vrs: Vec<u32> = (1..=7).map(|i| self.vr(&format!("q_ref[{i}]"))).collect();
        let mut q = [0.0; 7];
        self.instance.get_real(&vrs, &mut q).unwrap();
        q
    }

    fn step(&mut self) {
        self.instance.do_step(self.time, H, true).unwrap();
        self.time += H;
    }

    fn teach(&mut self, from: &[f64; 7], to: &[f64; 7]) {
        self.set_bool("teach", true);
        for k in 0..=150 {
            self.set_q(&blend(from, to, k as f64 / 150.0));
            self.step();
        }
        self.set_bool("teach", false);
        self.step();
    }

    fn set_goal(&mut self, arm: &Arm, offset: Vector3<f64>) -> Vector3<f64> {
        let pose = arm.forward(&Q_REACH);
        let goal = pose.translation.vector + offset;
        for (axis, value) in ["goal.x", "goal.y", "goal.z"].into_iter().zip(goal.iter()) {
            self.set_real(axis, *value).unwrap();
        }
        let q = pose.rotation;
        for (name, value) in ["goal.qw", "goal.qx", "goal.qy", "goal.qz"]
            .into_iter()
            .zip([q.w, q.i, q.j, q.k])
        {
            self.set_real(name, value).unwrap();
        }
        goal
    }

    /// Raises execute and steps until the movement ends; the trace of q_ref.
    fn execute(&mut self) -> Vec<[f64; 7]> {
        self.set_bool("execute", true);
        let mut trace = Vec::new();
        for _ in 0..400 {
            self.step();
            trace.push(self.q_ref());
            if !self.boolean("executing") {
                break;
            }
        }
        self.set_bool("execute", false);
        trace
    }
}

fn shipped_arm(import: &Fmi2Import) -> Arm {
    Arm::from_urdf_file(import.archive_path().join("resources/lwr.urdf"), "tool")
        .expect("the shipped URDF loads")
}

#[test]
fn request_teach_and_generalise_through_the_fmi_crate() {
    let import = import();
    let arm = shipped_arm(&import);
    let mut fmu = Driver::new(&import, "learner");
    fmu.initialize(1.0);
    fmu.set_q(&Q_HOME);
    let goal = fmu.set_goal(&arm, Vector3::new(0.02, -0.01, 0.01));
    fmu.step();
    assert!(!fmu.boolean("confident"));
    fmu.execute();
    assert!(
        fmu.boolean("request_demo"),
        "no demonstration yet: a request"
    );
    assert_eq!(fmu.integer("n_demos"), 0);

    fmu.teach(&Q_HOME, &Q_REACH);
    fmu.set_q(&Q_HOME);
    fmu.step();
    assert_eq!(fmu.integer("n_demos"), 1);
    assert!(!fmu.boolean("request_demo"));
    assert!(fmu.boolean("confident"), "u = {}", fmu.real("uncertainty"));

    let state = fmu.instance.get_fmu_state().unwrap();
    let t0 = fmu.time;
    let first = fmu.execute();
    assert!(first.len() > 50, "the movement runs over several steps");
    let reached = arm.forward(first.last().unwrap()).translation.vector;
    assert!(
        (reached - goal).norm() < 1e-3,
        "FK of the final q_ref is {:.2e} m from the goal",
        (reached - goal).norm()
    );
    assert!(fmu.real("ik_residual") < 1e-3);

    fmu.instance.set_fmu_state(&state).ok().unwrap();
    fmu.time = t0;
    assert_eq!(
        fmu.execute(),
        first,
        "the saved state replays the same movement"
    );
}

/// An engine propagating connections in Initialization Mode: `leader.q_ref` read there
/// goes into `follower.q_meas`, and neither is ever the zero pose.
#[test]
fn an_instance_wired_to_another_gets_the_posture_from_initialization() {
    let import = import();
    let mut leader = Driver::new(&import, "leader");
    let mut follower = Driver::new(&import, "follower");
    for fmu in [&mut leader, &mut follower] {
        fmu.instance.setup_experiment(None, 0.0, None).ok().unwrap();
        fmu.instance.enter_initialization_mode().unwrap();
    }
    leader.set_q(&Q_HOME);
    let q = leader.q_ref();
    assert_eq!(q, Q_HOME, "q_ref = q_meas in Initialization Mode");
    follower.set_q(&q);
    assert_eq!(follower.q_ref(), Q_HOME);
    for fmu in [&mut leader, &mut follower] {
        fmu.instance.exit_initialization_mode().unwrap();
    }
    for _ in 0..10 {
        leader.step();
        let q = leader.q_ref();
        follower.set_q(&q);
        follower.step();
        assert_eq!(follower.q_ref(), Q_HOME);
    }
}

/// A refused goal and a rejected demonstration complete their steps, show in `event`
/// and `event_count`, and a valid command afterwards is carried out.
#[test]
fn refusals_complete_the_step_and_show_in_the_event_outputs() {
    let import = import();
    let arm = shipped_arm(&import);
    let mut fmu = Driver::new(&import, "refusals");
    fmu.initialize(1.0);
    fmu.set_q(&Q_HOME);
    fmu.step();
    fmu.teach(&Q_HOME, &Q_REACH);
    fmu.set_q(&Q_HOME);
    fmu.set_real("u_trig", 10.0).unwrap();
    fmu.set_goal(&arm, Vector3::new(2.5, 0.0, 0.0));
    fmu.step();
    fmu.set_bool("execute", true);
    fmu.step();
    fmu.set_bool("execute", false);
    assert_eq!(fmu.integer("event"), Event::GoalOutOfReach.code());
    assert_eq!(fmu.integer("event_count"), 1);
    assert!(!fmu.boolean("executing"));

    fmu.set_bool("teach", true);
    for _ in 0..10 {
        fmu.step();
    }
    fmu.set_bool("teach", false);
    fmu.step();
    assert_eq!(fmu.integer("event"), Event::DemonstrationNotMoving.code());
    assert_eq!(fmu.integer("event_count"), 2);
    assert_eq!(fmu.integer("n_demos"), 1);

    fmu.set_real("u_trig", 0.09).unwrap();
    let goal = fmu.set_goal(&arm, Vector3::zeros());
    fmu.step();
    let trace = fmu.execute();
    let reached = arm.forward(trace.last().unwrap()).translation.vector;
    assert!((reached - goal).norm() < 1e-3);
    assert_eq!(fmu.integer("event_count"), 2);
}

#[test]
fn wrong_call_order_and_nan_input_are_errors() {
    let import = import();
    let mut fmu = Driver::new(&import, "bad");
    assert!(
        fmu.instance.do_step(0.0, H, true).is_err(),
        "no step before initialisation"
    );
    fmu.initialize(1.0);
    assert!(fmu.set_real("goal.x", f64::NAN).is_err());
    let n_samples = fmu.vr("n_samples");
    assert!(
        fmu.instance.set_integer(&[n_samples], &[50]).is_err(),
        "a fixed parameter after initialisation"
    );
    fmu.step();
    assert!(
        fmu.real("goal.x").is_finite(),
        "the refused value was not taken"
    );
}

#[test]
fn two_instances_in_one_process_stay_independent() {
    let import = import();
    let arm = shipped_arm(&import);
    let mut taught = Driver::new(&import, "taught");
    let mut fresh = Driver::new(&import, "fresh");
    taught.initialize(1.0);
    fresh.initialize(2.0);
    for fmu in [&mut taught, &mut fresh] {
        fmu.set_q(&Q_HOME);
        fmu.set_goal(&arm, Vector3::new(0.01, 0.0, 0.0));
        fmu.step();
    }
    let u_before = fresh.real("uncertainty");
    taught.teach(&Q_HOME, &Q_REACH);
    fresh.step();
    assert_eq!(taught.integer("n_demos"), 1);
    assert_eq!(fresh.integer("n_demos"), 0);
    assert_eq!(
        fresh.real("uncertainty"),
        u_before,
        "the other instance's demonstration does not leak"
    );
    assert_eq!(fresh.real("duration"), 2.0);
    assert_eq!(taught.real("duration"), 1.0);
    assert!(taught.real("uncertainty") < u_before);
}

/// The raw C API of one loaded library, shared by threads: each thread makes and
/// drives its own instance.
fn run_raw(
    binding: &Fmi2Binding,
    resources: &str,
    guid: &str,
    name: &str,
    reach: [f64; 7],
) -> (i32, f64, [f64; 7]) {
    use std::ffi::CString;
    let vr = |n: &str| {
        gpdmp_fmu::variables::table()
            .iter()
            .find(|v| v.name == n)
            .unwrap()
            .value_reference
    };
    let callbacks = binding::fmi2CallbackFunctions {
        logger: Some(binding::logger::callback_logger_handler),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let (name, guid, resources) = (
        CString::new(name).unwrap(),
        CString::new(guid).unwrap(),
        CString::new(resources).unwrap(),
    );
    let q_meas: Vec<u32> = (1..=7).map(|i| vr(&format!("q_meas[{i}]"))).collect();
    let q_ref: Vec<u32> = (1..=7).map(|i| vr(&format!("q_ref[{i}]"))).collect();
    let ok = |status: binding::fmi2Status| assert_eq!(status, binding::fmi2Status_fmi2OK);
    // SAFETY: the standard calling sequence on an instance only this thread uses.
    unsafe {
        let c = binding.fmi2Instantiate(
            name.as_ptr(),
            binding::fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            resources.as_ptr(),
            &callbacks,
            0,
            0,
        );
        assert!(!c.is_null());
        ok(binding.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0));
        ok(binding.fmi2EnterInitializationMode(c));
        ok(binding.fmi2ExitInitializationMode(c));
        let mut time = 0.0;
        ok(binding.fmi2SetBoolean(c, &vr("teach"), 1, &1));
        for k in 0..=150 {
            let q = blend(&Q_HOME, &reach, k as f64 / 150.0);
            ok(binding.fmi2SetReal(c, q_meas.as_ptr(), 7, q.as_ptr()));
            ok(binding.fmi2DoStep(c, time, H, 1));
            time += H;
        }
        ok(binding.fmi2SetBoolean(c, &vr("teach"), 1, &0));
        ok(binding.fmi2DoStep(c, time, H, 1));
        let (mut n_demos, mut u, mut q) = (0, 0.0, [0.0; 7]);
        ok(binding.fmi2GetInteger(c, &vr("n_demos"), 1, &mut n_demos));
        ok(binding.fmi2GetReal(c, &vr("uncertainty"), 1, &mut u));
        ok(binding.fmi2GetReal(c, q_ref.as_ptr(), 7, q.as_mut_ptr()));
        binding.fmi2FreeInstance(c);
        (n_demos, u, q)
    }
}

#[test]
fn instances_on_two_threads_share_the_library_but_not_state() {
    let import = import();
    let resources = import.canonical_resource_path_string();
    let guid = import.model_description().guid.clone();
    let library = import.archive_path().join("binaries/linux64/GpDmp.so");
    // SAFETY: loading the FMU's shared library; it has no initialisers with side effects.
    let binding = Arc::new(unsafe { Fmi2Binding::new(&library) }.expect("the library loads"));
    let other_reach = [0.2, 0.7, -0.1, -1.0, 0.0, 0.8, 0.0];
    let expected = [
        run_raw(&binding, &resources, &guid, "seq-a", Q_REACH),
        run_raw(&binding, &resources, &guid, "seq-b", other_reach),
    ];
    assert_ne!(expected[0].2, expected[1].2);
    let threads: Vec<_> = [("a", Q_REACH), ("b", other_reach)]
        .into_iter()
        .map(|(name, reach)| {
            let (binding, resources, guid) =
                (Arc::clone(&binding), resources.clone(), guid.clone());
            std::thread::spawn(move || run_raw(&binding, &resources, &guid, name, reach))
        })
        .collect();
    let results: Vec<_> = threads
        .into_iter()
        .map(|t| t.join().expect("no panic"))
        .collect();
    assert_eq!(
        results, expected,
        "concurrent instances compute exactly what sequential ones do"
    );
}
