//! The closed loop with the arm as an FMU too: GpDmp.fmu and MujocoArm.fmu, both
//! imported through FMI 2.0 and stepped at 100 Hz by this small fixed-step master —
//! the loop an SSP tool runs from `GpDmpArmLoop.ssp`, here without the host's own
//! MuJoCo. Each communication step passes the outputs of both at the current time to
//! the other's inputs (GpDmp.`q_ref` -> arm.`q_ref`, arm.`q_meas` -> GpDmp.`q_meas`),
//! then steps both; the arm's outputs do not feed through, so nothing is iterated.
//!
//! [`run_scenario`] is the scenario of the fmpy loop test (tests/loop/two_fmus.py):
//! a demonstration taught through the arm's physics (the teacher drives the arm's
//! references along a joint path while `teach` is high), back to the start, then a
//! goal 3 cm from the demonstration's end executed.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use fmi::CS;
use fmi::fmi2::Fmi2Error;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, Instance};
use fmi::traits::FmiImport;
use nalgebra::Vector3;
use thiserror::Error;

use crate::sim::{JointVector, N_JOINTS};

/// Communication step (s): 100 Hz, five 2 ms MuJoCo steps.
pub const H: f64 = 0.01;
/// The demonstration's end posture; it starts at the arm's start posture.
const Q_REACH: JointVector = [0.5, 0.85, 0.2, 1.0, 0.1, 1.1, 0.2];
const TEACH_SECONDS: f64 = 1.5;
/// The executed goal, from the demonstration's final hand position (m).
const GOAL_OFFSET: [f64; 3] = [0.0, 0.03, 0.0];

#[derive(Debug, Error)]
pub enum TwoFmuError {
    #[error("cannot import {}: {source}", path.display())]
    Import { path: PathBuf, source: fmi::Error },
    #[error("{fmu}: {call} failed: {source}")]
    Call {
        fmu: &'static str,
        call: &'static str,
        source: Fmi2Error,
    },
    #[error("{fmu} has no variable `{name}`")]
    Missing { fmu: &'static str, name: String },
}

/// One imported FMU instance with by-name access.
struct Slave {
    name: &'static str,
    instance: Instance<CS>,
    vr: HashMap<String, u32>,
    time: f64,
}

impl Slave {
    fn new(path: &Path, name: &'static str) -> Result<Self, TwoFmuError> {
        let import_error = |source: fmi::Error| TwoFmuError::Import {
            path: path.to_owned(),
            source,
        };
        let import = fmi::import::from_path::<Fmi2Import>(path).map_err(import_error)?;
        let vr = import
            .model_description()
            .get_model_variables()
            .map(|v| (v.name.clone(), v.value_reference))
            .collect();
        let instance = import
            .instantiate_cs(name, false, true)
            .map_err(import_error)?;
        let mut slave = Self {
            name,
            instance,
            vr,
            time: 0.0,
        };
        let r = slave.instance.setup_experiment(None, 0.0, None);
        slave.check("fmi2SetupExperiment", r)?;
        let r = slave.instance.enter_initialization_mode();
        slave.check("fmi2EnterInitializationMode", r)?;
        let r = slave.instance.exit_initialization_mode();
        slave.check("fmi2ExitInitializationMode", r)?;
        Ok(slave)
    }

    fn check<T>(&self, call: &'static str, result: Result<T, Fmi2Error>) -> Result<T, TwoFmuError> {
        result.map_err(|source| TwoFmuError::Call {
            fmu: self.name,
            call,
            source,
        })
    }

    fn refs(&self, names: &[String]) -> Result<Vec<u32>, TwoFmuError> {
        names
            .iter()
            .map(|n| {
                self.vr.get(n).copied().ok_or_else(|| TwoFmuError::Missing {
                    fmu: self.name,
                    name: n.clone(),
                })
            })
            .collect()
    }

    fn reals<const N: usize>(&mut self, names: &[String; N]) -> Result<[f64; N], TwoFmuError> {
        let vrs = self.refs(names)?;
        let mut values = [0.0; N];
        let r = self.instance.get_real(&vrs, &mut values);
        self.check("fmi2GetReal", r)?;
        Ok(values)
    }

    fn set_reals(&mut self, names: &[String], values: &[f64]) -> Result<(), TwoFmuError> {
        let vrs = self.refs(names)?;
        let r = self.instance.set_real(&vrs, values);
        self.check("fmi2SetReal", r).map(drop)
    }

    fn boolean(&mut self, name: &str) -> Result<bool, TwoFmuError> {
        let vrs = self.refs(&[name.to_owned()])?;
        let mut value = [0];
        let r = self.instance.get_boolean(&vrs, &mut value);
        self.check("fmi2GetBoolean", r)?;
        Ok(value[0] != 0)
    }

    fn set_boolean(&mut self, name: &str, value: bool) -> Result<(), TwoFmuError> {
        let vrs = self.refs(&[name.to_owned()])?;
        let r = self.instance.set_boolean(&vrs, &[value as i32]);
        self.check("fmi2SetBoolean", r).map(drop)
    }

    fn integer(&mut self, name: &str) -> Result<i32, TwoFmuError> {
        let vrs = self.refs(&[name.to_owned()])?;
        let mut value = [0];
        let r = self.instance.get_integer(&vrs, &mut value);
        self.check("fmi2GetInteger", r)?;
        Ok(value[0])
    }

    fn step(&mut self) -> Result<(), TwoFmuError> {
        let r = self.instance.do_step(self.time, H, true);
        self.check("fmi2DoStep", r)?;
        self.time += H;
        Ok(())
    }
}

fn names<const N: usize>(prefix: &str) -> [String; N] {
    std::array::from_fn(|i| format!("{prefix}[{}]", i + 1))
}

fn fields<const N: usize>(parts: [&str; N]) -> [String; N] {
    parts.map(|p| format!("hand.{p}"))
}

/// Minimum-jerk time scaling 0 -> 1.
fn smooth(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

fn blend(from: &JointVector, to: &JointVector, s: f64) -> JointVector {
    std::array::from_fn(|i| from[i] + (to[i] - from[i]) * smooth(s))
}

/// What the scenario ended with.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Outcome {
    pub goal: [f64; 3],
    pub hand: [f64; 3],
    /// Distance of the final hand position from the goal (m).
    pub error: f64,
    pub executed: bool,
    pub n_demos: i32,
    pub contact: bool,
    pub largest_contact_force: f64,
    /// Simulated time (s).
    pub simulated: f64,
}

/// GpDmp and the arm coupled at 100 Hz; the arm's references come from the teacher
/// or from GpDmp.
pub struct TwoFmuLoop {
    gpdmp: Slave,
    arm: Slave,
    q_ref: [String; N_JOINTS],
    q_meas: [String; N_JOINTS],
    contact: bool,
    largest_force: f64,
}

impl TwoFmuLoop {
    pub fn new(gpdmp_fmu: &Path, arm_fmu: &Path) -> Result<Self, TwoFmuError> {
        Ok(Self {
            gpdmp: Slave::new(gpdmp_fmu, "gpdmp")?,
            arm: Slave::new(arm_fmu, "arm")?,
            q_ref: names("q_ref"),
            q_meas: names("q_meas"),
            contact: false,
            largest_force: 0.0,
        })
    }

    /// One communication step: exchange the outputs at t, then step both to t + H.
    fn step(&mut self, teacher_q_ref: Option<&JointVector>) -> Result<(), TwoFmuError> {
        let q_meas = self.arm.reals(&self.q_meas)?;
        let q_ref = match teacher_q_ref {
            Some(q) => *q,
            None => self.gpdmp.reals(&self.q_ref)?,
        };
        self.gpdmp.set_reals(&self.q_meas, &q_meas)?;
        self.arm.set_reals(&self.q_ref, &q_ref)?;
        self.gpdmp.step()?;
        self.arm.step()?;
        self.contact |= self.arm.boolean("contact")?;
        let [force] = self.arm.reals(&["contact_force".to_owned()])?;
        self.largest_force = self.largest_force.max(force);
        Ok(())
    }

    fn move_teacher(
        &mut self,
        from: &JointVector,
        to: &JointVector,
        seconds: f64,
    ) -> Result<(), TwoFmuError> {
        let n = (seconds / H).round() as usize;
        for k in 0..=n {
            self.step(Some(&blend(from, to, k as f64 / n as f64)))?;
        }
        Ok(())
    }

    /// The teacher drives the arm's servos along a joint path while `teach` is high.
    fn teach(&mut self, from: &JointVector, to: &JointVector) -> Result<(), TwoFmuError> {
        self.gpdmp.set_boolean("teach", true)?;
        self.move_teacher(from, to, TEACH_SECONDS)?;
        self.gpdmp.set_boolean("teach", false)?;
        self.step(Some(to))
    }

    /// Raises `execute` for one step with the goal set, lets GpDmp drive the arm until the
    /// movement ends, then holds its last reference for 0.5 s. Whether it started.
    fn execute(&mut self, goal: &[f64; 3], orientation: &[f64; 4]) -> Result<bool, TwoFmuError> {
        self.gpdmp
            .set_reals(&["goal.x", "goal.y", "goal.z"].map(str::to_owned), goal)?;
        self.gpdmp.set_reals(
            &["goal.qw", "goal.qx", "goal.qy", "goal.qz"].map(str::to_owned),
            orientation,
        )?;
        self.gpdmp.set_boolean("execute", true)?;
        self.step(None)?;
        self.gpdmp.set_boolean("execute", false)?;
        let started = self.gpdmp.boolean("executing")?;
        let mut t = 0.0;
        while self.gpdmp.boolean("executing")? && t < 10.0 {
            self.step(None)?;
            t += H;
        }
        for _ in 0..50 {
            self.step(None)?;
        }
        Ok(started)
    }
}

/// Teaches one demonstration through the arm, returns to the start and executes a goal
/// 3 cm from the demonstration's end.
pub fn run_scenario(gpdmp_fmu: &Path, arm_fmu: &Path) -> Result<Outcome, TwoFmuError> {
    let mut cosim = TwoFmuLoop::new(gpdmp_fmu, arm_fmu)?;
    let start = cosim.arm.reals(&cosim.q_meas.clone())?;
    cosim.move_teacher(&start, &start, 0.2)?;
    cosim.teach(&start, &Q_REACH)?;
    let end = cosim.arm.reals(&fields(["x", "y", "z"]))?;
    let orientation = cosim.arm.reals(&fields(["qw", "qx", "qy", "qz"]))?;
    cosim.move_teacher(&Q_REACH, &start, 1.5)?;
    cosim.move_teacher(&start, &start, 0.3)?;
    let goal: [f64; 3] = std::array::from_fn(|k| end[k] + GOAL_OFFSET[k]);
    let executed = cosim.execute(&goal, &orientation)?;
    let hand = cosim.arm.reals(&fields(["x", "y", "z"]))?;
    Ok(Outcome {
        goal,
        hand,
        error: (Vector3::from(hand) - Vector3::from(goal)).norm(),
        executed,
        n_demos: cosim.gpdmp.integer("n_demos")?,
        contact: cosim.contact,
        largest_contact_force: cosim.largest_force,
        simulated: cosim.arm.time,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_blend_starts_and_ends_on_its_postures() {
        let a = [0.0; N_JOINTS];
        assert_eq!(blend(&a, &Q_REACH, 0.0), a);
        assert_eq!(blend(&a, &Q_REACH, 1.0), Q_REACH);
    }
}
