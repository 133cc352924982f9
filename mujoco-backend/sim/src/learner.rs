//! The learner FMU as the host drives it: typed inputs and outputs of `GpDmp.fmu`
//! (docs/design.md §3), with every value reference resolved by name when the FMU is loaded, so a
//! contract mismatch is reported at once and by name.

use std::path::Path;

use nalgebra::Vector3;

use crate::fmu::{Fmu, FmuError, Value, VariableType};
use crate::pose::{Pose, quaternion_from_wxyz};
use crate::sim::{JointVector, N_JOINTS};

/// Most candidate contexts the FMU ranks (`candidate[1..32]`).
pub const MAX_CANDIDATES: usize = 32;

/// What the learner reports after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnerOutputs {
    pub q_ref: JointVector,
    /// The hand's Cartesian reference; `None` before the FMU has produced one.
    pub x_ref: Option<Pose>,
    pub uncertainty: f64,
    pub confident: bool,
    pub request_demo: bool,
    pub executing: bool,
    pub phase: f64,
    pub n_demos: i32,
    /// 1-based candidate the policy asks for next, 0 for none.
    pub next_request: i32,
    pub all_confident: bool,
    pub ik_residual: f64,
    /// Code of the FMU's latest event (a refused command or a rejected demonstration;
    /// `gpdmp_fmu::event::Event`), 0 before the first.
    pub event: i32,
    /// Events so far: a rise since the last step means the step refused something.
    pub event_count: i32,
}

struct Ports {
    goal: Vec<u32>,
    q_meas: Vec<u32>,
    execute: u32,
    teach: u32,
    q_ref: Vec<u32>,
    /// uncertainty, phase, ik_residual, x_ref.{x,y,z,qw,qx,qy,qz}
    real_outputs: Vec<u32>,
    /// confident, request_demo, executing, all_confident
    boolean_outputs: Vec<u32>,
    /// n_demos, next_request, event, event_count
    integer_outputs: Vec<u32>,
    candidate_u: Vec<u32>,
}

fn names(prefix: &str, suffixes: &[&str]) -> Vec<String> {
    suffixes.iter().map(|s| format!("{prefix}{s}")).collect()
}

fn indexed(prefix: &str, n: usize, suffix: &str) -> Vec<String> {
    (1..=n).map(|i| format!("{prefix}[{i}]{suffix}")).collect()
}

/// A loaded, initialised `GpDmp.fmu` instance.
pub struct GpDmpInstance {
    fmu: Fmu,
    ports: Ports,
}

impl GpDmpInstance {
    /// Loads the FMU, sets `parameters` (name, text parsed by the variable's declared type)
    /// during initialisation, and leaves it ready for its first step at `start_time`.
    pub fn load(
        path: &Path,
        instance_name: &str,
        parameters: &[(String, String)],
        start_time: f64,
    ) -> Result<Self, FmuError> {
        let mut fmu = Fmu::load(path, instance_name)?;
        use VariableType::{Boolean, Integer, Real};
        let single =
            |fmu: &Fmu, name: &str, kind| fmu.variable(name, kind).map(|v| v.value_reference);
        let ports = Ports {
            goal: fmu.value_references(
                &names("goal.", &["x", "y", "z", "qw", "qx", "qy", "qz"]),
                Real,
            )?,
            q_meas: fmu.value_references(&indexed("q_meas", N_JOINTS, ""), Real)?,
            execute: single(&fmu, "execute", Boolean)?,
            teach: single(&fmu, "teach", Boolean)?,
            q_ref: fmu.value_references(&indexed("q_ref", N_JOINTS, ""), Real)?,
            real_outputs: fmu.value_references(
                &[
                    "uncertainty".to_owned(),
                    "phase".to_owned(),
                    "ik_residual".to_owned(),
                ]
                .into_iter()
                .chain(names("x_ref.", &["x", "y", "z", "qw", "qx", "qy", "qz"]))
                .collect::<Vec<_>>(),
                Real,
            )?,
            boolean_outputs: fmu.value_references(
                &names(
                    "",
                    &["confident", "request_demo", "executing", "all_confident"],
                ),
                Boolean,
            )?,
            integer_outputs: fmu.value_references(
                &names("", &["n_demos", "next_request", "event", "event_count"]),
                Integer,
            )?,
            candidate_u: fmu.value_references(&indexed("candidate_u", MAX_CANDIDATES, ""), Real)?,
        };
        fmu.enter_initialization(start_time)?;
        for (name, text) in parameters {
            let value = fmu.parse_value(name, text)?;
            fmu.set(name, &value)?;
        }
        fmu.exit_initialization()?;
        Ok(Self { fmu, ports })
    }

    pub fn fmu(&mut self) -> &mut Fmu {
        &mut self.fmu
    }

    /// Sets a tunable parameter (e.g. `u_trig`, `policy`) between steps.
    pub fn set_parameter(&mut self, name: &str, value: &Value) -> Result<(), FmuError> {
        self.fmu.set(name, value)
    }

    pub fn set_goal(&mut self, goal: &Pose) -> Result<(), FmuError> {
        let p = goal.position;
        let [qw, qx, qy, qz] = goal.quaternion_wxyz();
        self.fmu
            .set_reals(&self.ports.goal, &[p.x, p.y, p.z, qw, qx, qy, qz])
    }

    pub fn set_measured_joints(&mut self, q: &JointVector) -> Result<(), FmuError> {
        self.fmu.set_reals(&self.ports.q_meas, q)
    }

    pub fn set_execute(&mut self, on: bool) -> Result<(), FmuError> {
        self.fmu.set_booleans(&[self.ports.execute], &[on])
    }

    pub fn set_teach(&mut self, on: bool) -> Result<(), FmuError> {
        self.fmu.set_booleans(&[self.ports.teach], &[on])
    }

    /// The candidate contexts the policy ranks (`candidates.n`, `candidate[k].x/.y/.z`).
    pub fn set_candidates(&mut self, candidates: &[Vector3<f64>]) -> Result<(), FmuError> {
        if candidates.len() > MAX_CANDIDATES {
            return Err(FmuError::BadValue {
                name: "candidates.n".into(),
                kind: VariableType::Integer,
                value: candidates.len().to_string(),
            });
        }
        self.fmu
            .set("candidates.n", &Value::Integer(candidates.len() as i32))?;
        for (k, c) in candidates.iter().enumerate() {
            for (axis, v) in ["x", "y", "z"].iter().zip(c.iter()) {
                self.fmu
                    .set(&format!("candidate[{}].{axis}", k + 1), &Value::Real(*v))?;
            }
        }
        Ok(())
    }

    /// u of the first `n` candidates.
    pub fn candidate_uncertainties(&mut self, n: usize) -> Result<Vec<f64>, FmuError> {
        let n = n.min(MAX_CANDIDATES);
        let mut u = vec![0.0; n];
        self.fmu.get_reals(&self.ports.candidate_u[..n], &mut u)?;
        Ok(u)
    }

    pub fn do_step(&mut self, time: f64, step: f64) -> Result<(), FmuError> {
        self.fmu.do_step(time, step)
    }

    pub fn outputs(&mut self) -> Result<LearnerOutputs, FmuError> {
        let mut q_ref = [0.0; N_JOINTS];
        self.fmu.get_reals(&self.ports.q_ref, &mut q_ref)?;
        let mut reals = [0.0; 10];
        self.fmu.get_reals(&self.ports.real_outputs, &mut reals)?;
        let mut booleans = [false; 4];
        self.fmu
            .get_booleans(&self.ports.boolean_outputs, &mut booleans)?;
        let mut integers = [0; 4];
        self.fmu
            .get_integers(&self.ports.integer_outputs, &mut integers)?;
        let x_ref = quaternion_from_wxyz([reals[6], reals[7], reals[8], reals[9]])
            .map(|q| Pose::new(Vector3::new(reals[3], reals[4], reals[5]), q));
        Ok(LearnerOutputs {
            q_ref,
            x_ref,
            uncertainty: reals[0],
            phase: reals[1],
            ik_residual: reals[2],
            confident: booleans[0],
            request_demo: booleans[1],
            executing: booleans[2],
            all_confident: booleans[3],
            n_demos: integers[0],
            next_request: integers[1],
            event: integers[2],
            event_count: integers[3],
        })
    }

    pub fn terminate(&mut self) -> Result<(), FmuError> {
        self.fmu.terminate()
    }
}
