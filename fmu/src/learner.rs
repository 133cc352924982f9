//! The learner behind the FMU: Algorithm 1 of the paper as a state machine driven by
//! co-simulation steps.
//!
//! Each `fmi2DoStep` reads the inputs of the step's start time and
//! - while `teach` is high records the hand pose, the forward kinematics of `q_meas`;
//!   the falling edge resamples the recording into a demonstration (Sec. 3.1), adds
//!   it to the GPs (incrementally, or re-optimising the hyperparameters when
//!   `gp.optimize`), saves the library and clears `request_demo`;
//! - on the rising edge of `execute` compares the uncertainty of the goal (Eq. 5)
//!   with `u_trig` (Algorithm 1, line 4): below it, a DMP (Eq. 6) is fitted on the GP
//!   mean for the goal and rolled out from the current hand position over `duration`,
//!   the orientation is slerped from the current hand orientation to the goal's
//!   (Sec. 4), and every step's Cartesian reference becomes `q_ref` by inverse
//!   kinematics; otherwise `request_demo` is raised and the arm held (line 8);
//! - keeps `uncertainty`, `confident`, `candidate_u[k]`, `next_request` and
//!   `all_confident` current whenever the goal, the candidates or the library change.
//!
//! Outputs change only inside `fmi2DoStep` (no output depends directly on an input),
//! except in Initialization Mode, where every read computes them from the parameters
//! and inputs set so far: `q_ref = q_meas`, `x_ref` its forward kinematics, the
//! uncertainty outputs of the loaded library — the values they will have at
//! `fmi2ExitInitializationMode` (FMI 2.0 §2.2.8, InitialUnknowns).
//!
//! A refused command or a rejected demonstration does not fail the step: it is an
//! [`Event`] (the `event` and `event_count` outputs) and a logged warning.
//!
//! A movement ends when the communication point reaches the rising edge's plus
//! `duration`, within [`END_TOLERANCE`] of `duration`, so neither summed step sizes
//! nor the step size decide how many steps it takes.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::demonstration::{DEFAULT_TRIM_SPEED, Demonstration, DemonstrationError};
use crate::dmp::{CartesianDmp, DmpRollout, DmpSettings, smoothstep};
use crate::event::Event;
use crate::gp::{AmplitudeTreatment, GpSettings, TrajectoryGp};
use crate::kinematics::{Arm, IkSettings, IkSolver};
use crate::library::Library;
use crate::policy::{RequestPolicy, next_request};
use crate::variables::{self, MAX_CANDIDATES, N_JOINTS, Var, Variable};
use fmi2_cs::model::{Failure, LogCategory, Model, Notes, ScalarVariable};

/// File name of the arm's URDF inside the FMU's `resources/`.
pub const URDF_RESOURCE: &str = "lwr.urdf";
/// The link whose pose is the hand.
pub const TIP_LINK: &str = "tool";
/// Goals and candidates farther than this from the arm's base (metres, per
/// coordinate) are input errors, not reaching targets.
pub const MAX_COORDINATE: f64 = 10.0;
/// Joint speed bound of the tracking IK (rad/s): the slowest joint velocity limit of
/// the shipped arm (`models/arm/lwr.urdf`), so `q_ref` never asks for more.
pub const MAX_JOINT_SPEED: f64 = 1.9;
/// After the DMP's duration, the IK gets this long (s) to settle on the goal pose
/// (when the joint speed bound made it lag) before the movement ends regardless.
pub const SETTLE_TIME: f64 = 1.0;
/// A movement has reached its end when its elapsed time is within this fraction of
/// `duration` of it: far below any step, far above the rounding of summed steps.
pub const END_TOLERANCE: f64 = 1e-9;

/// The parameters of DESIGN.md §3, with the start values of modelDescription.xml.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parameters {
    pub u_trig: f64,
    pub n_samples: usize,
    /// `demo.trim_speed`: idle head and tail of a recording, as a fraction of its peak
    /// speed ([`crate::demonstration::moving_span`]). A saved state without it predates
    /// trimming.
    #[serde(default)]
    pub trim_speed: f64,
    pub duration: f64,
    pub dmp: DmpSettings,
    pub gp: GpSettings,
    pub library_path: String,
    pub robot_description: String,
    pub policy: i32,
    pub seed: i32,
    pub candidates_n: usize,
    pub candidates: [[f64; 3]; MAX_CANDIDATES],
}

impl Default for Parameters {
    /// `u_trig` = 0.09 m and N = 100 as in the paper (Sec. 4); the DMP and GP
    /// settings are the core's defaults.
    fn default() -> Self {
        Self {
            u_trig: 0.09,
            n_samples: 100,
            trim_speed: DEFAULT_TRIM_SPEED,
            duration: 3.0,
            dmp: DmpSettings::default(),
            gp: GpSettings::default(),
            library_path: String::new(),
            robot_description: String::new(),
            policy: 1,
            seed: 0,
            candidates_n: 0,
            candidates: [[0.0; 3]; MAX_CANDIDATES],
        }
    }
}

/// The inputs, with their start values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    pub goal_position: [f64; 3],
    /// `w, x, y, z`
    pub goal_orientation: [f64; 4],
    pub q_meas: [f64; N_JOINTS],
    pub execute: bool,
    pub teach: bool,
}

impl Default for Inputs {
    fn default() -> Self {
        Self {
            goal_position: [0.5, 0.0, 0.5],
            goal_orientation: [1.0, 0.0, 0.0, 0.0],
            q_meas: [0.0; N_JOINTS],
            execute: false,
            teach: false,
        }
    }
}

/// The outputs; before initialisation all zero.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Outputs {
    /// Code of the latest [`Event`], [`crate::event::NO_EVENT`] before the first.
    pub event: i32,
    /// Events so far.
    pub event_count: i32,
    pub q_ref: [f64; N_JOINTS],
    pub x_ref_position: [f64; 3],
    pub x_ref_orientation: [f64; 4],
    pub uncertainty: f64,
    pub confident: bool,
    pub request_demo: bool,
    pub executing: bool,
    pub phase: f64,
    pub n_demos: i32,
    pub candidate_u: Vec<f64>,
    pub next_request: i32,
    pub all_confident: bool,
    pub ik_residual: f64,
}

/// What the learner has after initialisation: the arm, the GPs and the policy's
/// random stream.
#[derive(Clone)]
struct Session {
    arm: Arc<Arm>,
    /// Decides whether a goal pose is reachable at all: with restarts from fixed seeds.
    reach_ik: IkSolver,
    gp: TrajectoryGp,
    rng: ChaCha8Rng,
}

/// The hand recorded while `teach` is high.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct Recording {
    times: Vec<f64>,
    positions: Vec<[f64; 3]>,
    /// `w, x, y, z` of the last sample.
    final_orientation: [f64; 4],
}

/// What determines a movement; the rollout is rebuilt from it when a serialized
/// state is restored. Orientations are `w, x, y, z`.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct MovementPlan {
    start: [f64; 3],
    goal: [f64; 3],
    duration: f64,
    start_orientation: [f64; 4],
    goal_orientation: [f64; 4],
    /// The null-space target of the IK: `q_meas` at the rising edge of `execute`.
    rest: [f64; N_JOINTS],
    /// The communication point of the step that saw the rising edge.
    start_time: f64,
    /// Time since the rising edge at the end of the last step.
    elapsed: f64,
}

#[derive(Clone)]
struct Movement {
    plan: MovementPlan,
    rollout: DmpRollout,
    /// One IK warning per movement is enough to diagnose it.
    ik_warned: bool,
}

/// The learner: Algorithm 1 of the paper behind the FMU's variables.
#[derive(Clone)]
pub struct Learner {
    table: Arc<Vec<Variable>>,
    resources: Option<PathBuf>,
    parameters: Parameters,
    inputs: Inputs,
    outputs: Outputs,
    session: Option<Session>,
    recording: Option<Recording>,
    movement: Option<Movement>,
    last_execute: bool,
    last_teach: bool,
    /// The goal, candidates or library changed since the outputs were computed.
    stale: bool,
    /// The candidates, library or policy changed since `next_request` was chosen.
    request_stale: bool,
    /// A parameter the session is built from (URDF, library, GP settings) changed
    /// since it was built.
    session_stale: bool,
    /// Something was set in Initialization Mode since the outputs were computed.
    initial_stale: bool,
}

/// Everything [`Model::to_bytes`] writes. The GPs are rebuilt from the library with
/// the saved kernel, the rollout from its plan, the arm from the URDF.
#[derive(Serialize, Deserialize)]
struct Snapshot {
    parameters: Parameters,
    inputs: Inputs,
    outputs: Outputs,
    last_execute: bool,
    last_teach: bool,
    stale: bool,
    request_stale: bool,
    session_stale: bool,
    initial_stale: bool,
    recording: Option<Recording>,
    /// `None` before initialisation.
    session: Option<SessionSnapshot>,
    movement: Option<MovementPlan>,
}

#[derive(Serialize, Deserialize)]
struct SessionSnapshot {
    /// The library file format, which carries the kernel in use.
    library: Vec<u8>,
    /// The policy's random stream: seed and position.
    rng_seed: [u8; 32],
    rng_word_pos: u128,
}

fn check_coordinate(value: f64) -> Result<(), Failure> {
    if value.is_finite() && value.abs() <= MAX_COORDINATE {
        Ok(())
    } else {
        Err(Failure::error(format!(
            "{value} m is not a finite coordinate within ±{MAX_COORDINATE} m of the base"
        )))
    }
}

fn check_positive(value: f64) -> Result<(), Failure> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Failure::error(format!(
            "{value} must be finite and positive"
        )))
    }
}

fn check_count(value: i32, min: i32, max: i32) -> Result<usize, Failure> {
    if (min..=max).contains(&value) {
        Ok(value as usize)
    } else {
        Err(Failure::error(format!("{value} is outside [{min}, {max}]")))
    }
}

fn quaternion_components(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

fn unit_quaternion([w, x, y, z]: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

impl Learner {
    fn urdf_path(&self) -> Result<PathBuf, Failure> {
        if !self.parameters.robot_description.is_empty() {
            return Ok(PathBuf::from(&self.parameters.robot_description));
        }
        match &self.resources {
            Some(resources) => Ok(resources.join(URDF_RESOURCE)),
            None => Err(Failure::error(
                "robot_description is empty and the importer gave no resource location to find the shipped URDF in",
            )),
        }
    }

    fn load_arm(&self) -> Result<Arm, Failure> {
        let path = self.urdf_path()?;
        let arm = Arm::from_urdf_file(&path, TIP_LINK).map_err(|e| {
            Failure::error(format!("cannot load the arm from {}: {e}", path.display()))
        })?;
        if arm.n_joints() != N_JOINTS {
            return Err(Failure::error(format!(
                "the arm in {} has {} joints up to link `{TIP_LINK}`, the FMU needs {N_JOINTS}",
                path.display(),
                arm.n_joints()
            )));
        }
        Ok(arm)
    }

    /// Loads `library_path`: a missing file (or no path) is an empty library; a file
    /// that cannot be read or parsed is an error and is left as it is (it is only
    /// ever written after a demonstration was added to everything it held).
    fn load_library(&self) -> Result<Option<Library>, Failure> {
        let path = Path::new(&self.parameters.library_path);
        if self.parameters.library_path.is_empty() || !path.exists() {
            return Ok(None);
        }
        let library = Library::load(path).map_err(|e| {
            Failure::error(format!("cannot load the library {}: {e}", path.display()))
        })?;
        if library.n_samples() != self.parameters.n_samples {
            return Err(Failure::error(format!(
                "the library {} holds demonstrations of {} samples but n_samples is {}",
                path.display(),
                library.n_samples(),
                self.parameters.n_samples
            )));
        }
        Ok(Some(library))
    }

    /// The GPs of a library: with its stored kernel when it was built with the FMU's
    /// GP settings, re-fitted under the FMU's settings otherwise.
    fn gp_of(&self, library: Option<&Library>, notes: &mut Notes) -> Result<TrajectoryGp, Failure> {
        let settings = self.parameters.gp;
        let gp = match library {
            None => TrajectoryGp::new(self.parameters.n_samples, settings),
            Some(library) if *library.gp_settings() == settings => {
                return library
                    .to_gp()
                    .map_err(|e| Failure::error(format!("cannot rebuild the GPs: {e}")));
            }
            Some(library) => {
                notes.event(
                    "the library was built with other GP settings: re-fitting under the FMU's",
                );
                if library.demonstrations().is_empty() {
                    TrajectoryGp::new(self.parameters.n_samples, settings)
                } else {
                    TrajectoryGp::fit(library.demonstrations(), settings)
                }
            }
        };
        gp.map_err(|e| Failure::error(format!("cannot build the GPs: {e}")))
    }

    /// `q_ref` and the Cartesian reference `x_ref` it was solved for.
    fn set_reference(&mut self, q: [f64; N_JOINTS], pose: &Isometry3<f64>) {
        self.outputs.q_ref = q;
        self.outputs.x_ref_position = pose.translation.vector.into();
        self.outputs.x_ref_orientation = quaternion_components(&pose.rotation);
    }

    fn goal(&self) -> Vector3<f64> {
        Vector3::from(self.inputs.goal_position)
    }

    /// Builds the arm, the library's GPs and the policy's random stream from the
    /// parameters, unless they are unchanged since the last build.
    fn build_session(&mut self, notes: &mut Notes) -> Result<(), Failure> {
        if !self.session_stale && self.session.is_some() {
            return Ok(());
        }
        let arm = self.load_arm()?;
        let library = self.load_library()?;
        let gp = self.gp_of(library.as_ref(), notes)?;
        if let Some(library) = &library {
            notes.event(format!(
                "library {} loaded: {} demonstrations",
                self.parameters.library_path,
                library.demonstrations().len()
            ));
        }
        self.outputs.n_demos = gp.n_demos() as i32;
        self.session = Some(Session {
            arm: Arc::new(arm),
            reach_ik: IkSolver::new(IkSettings::default()),
            gp,
            rng: ChaCha8Rng::seed_from_u64(self.parameters.seed as u64),
        });
        self.session_stale = false;
        Ok(())
    }

    /// The outputs at the end of initialisation, from the parameters and inputs set so
    /// far: the arm held at `q_meas`, the uncertainty outputs of the library, the
    /// policy's first request from a freshly seeded stream (so every read in
    /// Initialization Mode and the exit agree).
    fn compute_initial_outputs(&mut self, notes: &mut Notes) -> Result<(), Failure> {
        self.build_session(notes)?;
        let Some(session) = self.session.as_mut() else {
            return Err(Failure::error("the learner has no session"));
        };
        session.rng = ChaCha8Rng::seed_from_u64(self.parameters.seed as u64);
        let hand = session.arm.forward(&self.inputs.q_meas);
        self.set_reference(self.inputs.q_meas, &hand);
        self.stale = true;
        self.request_stale = true;
        self.refresh();
        self.initial_stale = false;
        Ok(())
    }

    /// Recomputes the uncertainty outputs (Eq. 5) and the policy's next request.
    fn refresh(&mut self) {
        let Some(session) = self.session.as_mut() else {
            return;
        };
        let n = self.parameters.candidates_n;
        let mut contexts = vec![Vector3::from(self.inputs.goal_position)];
        contexts.extend(
            self.parameters.candidates[..n]
                .iter()
                .map(|c| Vector3::from(*c)),
        );
        let u = session.gp.uncertainties(&contexts);
        let u_trig = self.parameters.u_trig;
        self.outputs.uncertainty = u[0];
        self.outputs.confident = u[0] < u_trig;
        self.outputs.candidate_u = u[1..].to_vec();
        self.outputs.candidate_u.resize(MAX_CANDIDATES, 0.0);
        // With no candidates nothing is known to be learned: false, not vacuously true.
        self.outputs.all_confident = n > 0 && u[1..].iter().all(|u| *u < u_trig);
        // The goal does not enter the policy's choice: a random policy draws again only
        // when what it chooses from changed.
        if self.request_stale {
            let policy = RequestPolicy::try_from(self.parameters.policy)
                .unwrap_or(RequestPolicy::MostUncertain);
            let request = next_request(
                policy,
                &session.gp,
                &contexts[1..],
                u_trig,
                &mut session.rng,
            );
            self.outputs.next_request = request.map_or(0, |k| k as i32 + 1);
            self.request_stale = false;
        }
        self.stale = false;
    }

    fn record(&mut self, time: f64, hand: &Isometry3<f64>) {
        let recording = self.recording.get_or_insert_with(Recording::default);
        recording.times.push(time);
        recording.positions.push(hand.translation.vector.into());
        recording.final_orientation = quaternion_components(&hand.rotation);
    }

    /// The falling edge of `teach`: the recording becomes a demonstration, or is
    /// rejected with a warning.
    fn finish_recording(&mut self, notes: &mut Notes) {
        let Some(recording) = self.recording.take() else {
            return;
        };
        let positions: Vec<Vector3<f64>> = recording
            .positions
            .iter()
            .map(|p| Vector3::from(*p))
            .collect();
        let demo = match Demonstration::resample_moving(
            &recording.times,
            &positions,
            unit_quaternion(recording.final_orientation),
            self.parameters.n_samples,
            self.parameters.trim_speed,
        ) {
            Ok(demo) => demo,
            Err(e) => {
                let event = match e {
                    DemonstrationError::TooFewSamples(_) => Event::DemonstrationTooShort,
                    DemonstrationError::HandDidNotMove { .. } => Event::DemonstrationNotMoving,
                    DemonstrationError::NonFinite { .. }
                    | DemonstrationError::NonFiniteOrientation => Event::DemonstrationNonFinite,
                    _ => Event::DemonstrationNotAdded,
                };
                self.raise(
                    event,
                    format!("demonstration rejected, nothing added: {e}"),
                    notes,
                );
                return;
            }
        };
        let Some(session) = self.session.as_mut() else {
            return;
        };
        let mut gp = session.gp.clone();
        let added = if self.parameters.gp.optimize {
            gp.add(&demo).and_then(|()| gp.refit())
        } else {
            gp.add(&demo)
        };
        if let Err(e) = added {
            self.raise(
                Event::DemonstrationNotAdded,
                format!("demonstration rejected, nothing added: {e}"),
                notes,
            );
            return;
        }
        let path = Path::new(&self.parameters.library_path);
        let save_failure = if self.parameters.library_path.is_empty() {
            None
        } else {
            Library::from_gp(&gp).save(path).err().map(|e| {
                format!(
                    "demonstration added in memory, but saving the library {} failed: {e}",
                    path.display()
                )
            })
        };
        session.gp = gp;
        let context = demo.context();
        self.outputs.n_demos = session.gp.n_demos() as i32;
        self.outputs.request_demo = false;
        self.stale = true;
        self.request_stale = true;
        notes.event(format!(
            "demonstration {} added: {} samples recorded, context ({:.3}, {:.3}, {:.3}) m",
            self.outputs.n_demos,
            recording.times.len(),
            context.x,
            context.y,
            context.z
        ));
        if let Some(message) = save_failure {
            self.raise(Event::LibrarySaveFailed, message, notes);
        }
    }

    /// Records an event in the `event`/`event_count` outputs and logs it as a warning.
    fn raise(&mut self, event: Event, message: String, notes: &mut Notes) {
        self.outputs.event = event.code();
        self.outputs.event_count = self.outputs.event_count.wrapping_add(1);
        notes.warn(format!(
            "event {} ({}): {message}",
            event.code(),
            event.name()
        ));
    }

    /// The rising edge of `execute` at communication point `time` (Algorithm 1,
    /// lines 4-8). A command that cannot be carried out is an [`Event`]; the arm is held.
    fn start_movement(&mut self, time: f64, hand: &Isometry3<f64>, notes: &mut Notes) {
        let goal = self.goal();
        if !self.outputs.confident {
            self.outputs.request_demo = true;
            self.movement = None;
            self.outputs.executing = false;
            notes.event(format!(
                "uncertainty {:.4} m of goal ({:.3}, {:.3}, {:.3}) is not below u_trig {} m: demonstration requested",
                self.outputs.uncertainty, goal.x, goal.y, goal.z, self.parameters.u_trig
            ));
            return;
        }
        let [w, x, y, z] = self.inputs.goal_orientation;
        let quaternion = Quaternion::new(w, x, y, z);
        if quaternion.norm().is_nan() || quaternion.norm() <= 1e-6 {
            let message = format!(
                "goal orientation ({w}, {x}, {y}, {z}) is not a rotation quaternion; movement not started"
            );
            self.raise(Event::InvalidGoalOrientation, message, notes);
            return;
        }
        let goal_orientation = UnitQuaternion::from_quaternion(quaternion);
        let Some(session) = self.session.as_mut() else {
            return;
        };
        let rest = self.inputs.q_meas;
        let target = Isometry3::from_parts(Translation3::from(goal), goal_orientation);
        let reach = session.reach_ik.solve(&session.arm, &target, &rest, &rest);
        if !reach.converged {
            let message = format!(
                "goal ({:.3}, {:.3}, {:.3}) m with the given orientation is out of reach \
                 (IK error {:.4} m, {:.4} rad); arm held",
                goal.x, goal.y, goal.z, reach.position_error, reach.orientation_error
            );
            self.raise(Event::GoalOutOfReach, message, notes);
            return;
        }
        let plan = MovementPlan {
            start: hand.translation.vector.into(),
            goal: goal.into(),
            duration: self.parameters.duration,
            start_orientation: quaternion_components(&hand.rotation),
            goal_orientation: quaternion_components(&goal_orientation),
            rest,
            start_time: time,
            elapsed: 0.0,
        };
        let rollout = match Self::rollout(&session.gp, &self.parameters.dmp, &plan) {
            Ok(rollout) => rollout,
            Err(failure) => {
                self.raise(Event::MovementNotGenerated, failure.message, notes);
                return;
            }
        };
        notes.event(format!(
            "uncertainty {:.4} m below u_trig: moving to ({:.3}, {:.3}, {:.3}) m in {} s",
            self.outputs.uncertainty, goal.x, goal.y, goal.z, plan.duration
        ));
        self.outputs.request_demo = false;
        self.outputs.executing = true;
        self.outputs.phase = 0.0;
        self.outputs.q_ref = rest;
        self.movement = Some(Movement {
            plan,
            rollout,
            ik_warned: false,
        });
    }

    /// The DMP on the GP mean for the goal (Eq. 3), started at the plan's start.
    fn rollout(
        gp: &TrajectoryGp,
        settings: &DmpSettings,
        plan: &MovementPlan,
    ) -> Result<DmpRollout, Failure> {
        let goal = Vector3::from(plan.goal);
        let prediction = gp.predict(&[goal]).remove(0);
        CartesianDmp::fit(&prediction.mean, *settings)
            .and_then(|dmp| dmp.rollout(Vector3::from(plan.start), goal, plan.duration))
            .map_err(|e| {
                Failure::error(format!(
                    "cannot generate the movement from the GP mean: {e}"
                ))
            })
    }

    /// Advances the running movement to the communication point `end` (the end of the
    /// step) and solves its IK, seeded with the previous `q_ref` and no joint faster
    /// than [`MAX_JOINT_SPEED`] over the step, so `q_ref` is continuous. The elapsed
    /// time is measured from the rising edge's communication point, and within
    /// [`END_TOLERANCE`] of `duration` it is `duration`.
    fn advance_movement(&mut self, end: f64, step: f64, notes: &mut Notes) {
        let (Some(movement), Some(session)) = (self.movement.as_mut(), self.session.as_mut())
        else {
            return;
        };
        let plan = &mut movement.plan;
        let mut elapsed = end - plan.start_time;
        if (elapsed - plan.duration).abs() <= END_TOLERANCE * plan.duration {
            elapsed = plan.duration;
        }
        plan.elapsed = elapsed;
        let position = movement.rollout.advance_to(elapsed);
        let tau = (elapsed / plan.duration).clamp(0.0, 1.0);
        // Smoothstep time scaling: the slerp starts and ends at rest (zero angular velocity).
        let s = smoothstep(tau);
        let orientation = unit_quaternion(plan.start_orientation)
            .slerp(&unit_quaternion(plan.goal_orientation), s);
        let target = Isometry3::from_parts(Translation3::from(position), orientation);
        let tracking = IkSolver::new(IkSettings::tracking(MAX_JOINT_SPEED * step));
        let solution = tracking.solve(&session.arm, &target, &self.outputs.q_ref, &plan.rest);
        let ik_missed = (!solution.converged && !movement.ik_warned).then(|| {
            movement.ik_warned = true;
            format!(
                "IK did not converge at phase {tau:.3}: position error {:.4} m, orientation error {:.4} rad",
                solution.position_error, solution.orientation_error
            )
        });
        let settled = solution.converged || elapsed >= plan.duration + SETTLE_TIME;
        let finished = tau >= 1.0 && movement.rollout.finished() && settled;
        let q: [f64; N_JOINTS] = solution
            .q
            .as_slice()
            .try_into()
            .unwrap_or(self.outputs.q_ref);
        self.outputs.ik_residual = solution.position_error;
        self.outputs.phase = tau;
        self.set_reference(q, &target);
        if let Some(message) = ik_missed {
            self.raise(Event::IkNotConverged, message, notes);
        }
        if finished {
            self.movement = None;
            self.outputs.executing = false;
            notes.event(format!(
                "movement finished, IK residual {:.2e} m",
                self.outputs.ik_residual
            ));
        }
    }
}

impl Model for Learner {
    type Id = Var;

    const STATE_MAGIC: [u8; 8] = *b"GPDMPST1";

    fn guid() -> String {
        variables::guid(&variables::table())
    }

    fn log_category_description(category: LogCategory) -> &'static str {
        match category {
            LogCategory::StatusWarning => {
                "Refused commands and rejected demonstrations (the step still returns fmi2OK; see the event output)"
            }
            LogCategory::Events => {
                "Demonstrations added, requests raised, movements started and finished"
            }
            LogCategory::StatusError => category.description(),
        }
    }

    fn variables(&self) -> &[ScalarVariable<Var>] {
        &self.table
    }

    fn instantiate(resources: Option<&Path>) -> Result<Self, Failure> {
        Ok(Self {
            table: Arc::new(variables::table()),
            resources: resources.map(Path::to_path_buf),
            parameters: Parameters::default(),
            inputs: Inputs::default(),
            outputs: Outputs {
                candidate_u: vec![0.0; MAX_CANDIDATES],
                ..Outputs::default()
            },
            session: None,
            recording: None,
            movement: None,
            last_execute: false,
            last_teach: false,
            stale: true,
            request_stale: true,
            session_stale: true,
            initial_stale: true,
        })
    }

    fn reset(&mut self) -> Result<(), Failure> {
        let table = Arc::clone(&self.table);
        *self = Self::instantiate(self.resources.as_deref())?;
        self.table = table;
        Ok(())
    }

    fn update_initial_outputs(&mut self, notes: &mut Notes) -> Result<(), Failure> {
        if self.initial_stale {
            self.compute_initial_outputs(notes)?;
        }
        Ok(())
    }

    fn exit_initialization(&mut self, notes: &mut Notes) -> Result<(), Failure> {
        self.compute_initial_outputs(notes)?;
        self.last_execute = self.inputs.execute;
        self.last_teach = self.inputs.teach;
        Ok(())
    }

    fn do_step(&mut self, time: f64, step: f64, notes: &mut Notes) -> Result<(), Failure> {
        let Some(session) = self.session.as_ref() else {
            return Err(Failure::error("the learner is not initialised"));
        };
        let hand = session.arm.forward(&self.inputs.q_meas);
        if self.stale {
            self.refresh();
        }
        let (teach, execute) = (self.inputs.teach, self.inputs.execute);
        if teach {
            if !self.last_teach && self.movement.take().is_some() {
                self.outputs.executing = false;
                notes.event("teaching started: the running movement is abandoned");
            }
            self.record(time, &hand);
        } else if self.last_teach {
            self.finish_recording(notes);
            if self.stale {
                self.refresh();
            }
        }
        if execute && !self.last_execute {
            if teach {
                let message = "execute ignored while teach is high".to_owned();
                self.raise(Event::ExecuteWhileTeaching, message, notes);
            } else {
                self.start_movement(time, &hand, notes);
            }
        }
        self.last_teach = teach;
        self.last_execute = execute;
        if teach {
            self.set_reference(self.inputs.q_meas, &hand);
        } else if self.movement.is_some() {
            self.advance_movement(time + step, step, notes);
        }
        Ok(())
    }

    fn get_real(&self, id: Var) -> f64 {
        let (p, i, o) = (&self.parameters, &self.inputs, &self.outputs);
        match id {
            Var::UTrig => p.u_trig,
            Var::TrimSpeed => p.trim_speed,
            Var::Duration => p.duration,
            Var::DmpAlphaY => p.dmp.alpha_y,
            Var::DmpBetaY => p.dmp.beta_y,
            Var::DmpAlphaZ => p.dmp.alpha_z,
            Var::GpLengthScale(a) => p.gp.initial.length_scales[a],
            Var::GpSignalStd => p.gp.initial.signal_std,
            Var::GpNoiseStd => p.gp.initial.noise_std,
            Var::Candidate(k, a) => p.candidates[k][a],
            Var::GoalPosition(a) => i.goal_position[a],
            Var::GoalOrientation(c) => i.goal_orientation[c],
            Var::QMeas(j) => i.q_meas[j],
            Var::QRef(j) => o.q_ref[j],
            Var::XRefPosition(a) => o.x_ref_position[a],
            Var::XRefOrientation(c) => o.x_ref_orientation[c],
            Var::Uncertainty => o.uncertainty,
            Var::Phase => o.phase,
            Var::CandidateU(k) => o.candidate_u[k],
            Var::IkResidual => o.ik_residual,
            _ => f64::NAN,
        }
    }

    fn get_integer(&self, id: Var) -> i32 {
        match id {
            Var::NSamples => self.parameters.n_samples as i32,
            Var::DmpNBasis => self.parameters.dmp.n_basis as i32,
            Var::GpTreatment => self.parameters.gp.treatment.code(),
            Var::Policy => self.parameters.policy,
            Var::Seed => self.parameters.seed,
            Var::CandidatesN => self.parameters.candidates_n as i32,
            Var::NDemos => self.outputs.n_demos,
            Var::NextRequest => self.outputs.next_request,
            Var::Event => self.outputs.event,
            Var::EventCount => self.outputs.event_count,
            _ => 0,
        }
    }

    fn get_boolean(&self, id: Var) -> bool {
        match id {
            Var::GpOptimize => self.parameters.gp.optimize,
            Var::Execute => self.inputs.execute,
            Var::Teach => self.inputs.teach,
            Var::Confident => self.outputs.confident,
            Var::RequestDemo => self.outputs.request_demo,
            Var::Executing => self.outputs.executing,
            Var::AllConfident => self.outputs.all_confident,
            _ => false,
        }
    }

    fn get_string(&self, id: Var) -> &str {
        match id {
            Var::LibraryPath => &self.parameters.library_path,
            Var::RobotDescription => &self.parameters.robot_description,
            _ => "",
        }
    }

    fn set_real(&mut self, id: Var, value: f64) -> Result<(), Failure> {
        let p = &mut self.parameters;
        match id {
            Var::UTrig => check_positive(value).map(|()| p.u_trig = value)?,
            Var::Duration => check_positive(value).map(|()| p.duration = value)?,
            Var::TrimSpeed => {
                if !(0.0..1.0).contains(&value) {
                    return Err(Failure::error(format!(
                        "demo.trim_speed {value} must be a fraction of the peak speed in [0, 1)"
                    )));
                }
                p.trim_speed = value;
            }
            Var::DmpAlphaY => check_positive(value).map(|()| p.dmp.alpha_y = value)?,
            Var::DmpBetaY => check_positive(value).map(|()| p.dmp.beta_y = value)?,
            Var::DmpAlphaZ => check_positive(value).map(|()| p.dmp.alpha_z = value)?,
            Var::GpLengthScale(a) => {
                check_positive(value).map(|()| p.gp.initial.length_scales[a] = value)?
            }
            Var::GpSignalStd => check_positive(value).map(|()| p.gp.initial.signal_std = value)?,
            Var::GpNoiseStd => check_positive(value).map(|()| p.gp.initial.noise_std = value)?,
            Var::Candidate(k, a) => check_coordinate(value).map(|()| p.candidates[k][a] = value)?,
            Var::GoalPosition(a) => {
                check_coordinate(value).map(|()| self.inputs.goal_position[a] = value)?
            }
            Var::GoalOrientation(c) => {
                if !value.is_finite() {
                    return Err(Failure::error(format!(
                        "{value} is not a finite quaternion component"
                    )));
                }
                self.inputs.goal_orientation[c] = value;
            }
            Var::QMeas(j) => {
                if !value.is_finite() {
                    return Err(Failure::error(format!(
                        "{value} rad is not a finite joint position"
                    )));
                }
                self.inputs.q_meas[j] = value;
                self.initial_stale = true;
                return Ok(());
            }
            _ => return Err(Failure::error("not a settable Real")),
        }
        self.stale = true;
        self.initial_stale = true;
        self.request_stale |= matches!(id, Var::Candidate(..) | Var::UTrig);
        self.session_stale |= matches!(
            id,
            Var::GpLengthScale(_) | Var::GpSignalStd | Var::GpNoiseStd
        );
        Ok(())
    }

    fn set_integer(&mut self, id: Var, value: i32) -> Result<(), Failure> {
        let p = &mut self.parameters;
        match id {
            Var::NSamples => p.n_samples = check_count(value, 2, 10_000)?,
            Var::DmpNBasis => p.dmp.n_basis = check_count(value, 1, 1_000)?,
            Var::GpTreatment => {
                p.gp.treatment = AmplitudeTreatment::from_code(value).ok_or_else(|| {
                    Failure::error(format!(
                        "gp.treatment {value} is unknown: 1 maximum likelihood, 2 marginalised"
                    ))
                })?
            }
            Var::Policy => {
                RequestPolicy::try_from(value).map_err(|e| Failure::error(e.to_string()))?;
                p.policy = value;
            }
            Var::Seed => {
                p.seed = value;
                if let Some(session) = self.session.as_mut() {
                    session.rng = ChaCha8Rng::seed_from_u64(value as u64);
                }
            }
            Var::CandidatesN => p.candidates_n = check_count(value, 0, MAX_CANDIDATES as i32)?,
            _ => return Err(Failure::error("not a settable Integer")),
        }
        self.stale = true;
        self.request_stale = true;
        self.initial_stale = true;
        self.session_stale |= matches!(id, Var::NSamples | Var::GpTreatment);
        Ok(())
    }

    fn set_boolean(&mut self, id: Var, value: bool) -> Result<(), Failure> {
        match id {
            Var::GpOptimize => {
                self.parameters.gp.optimize = value;
                self.session_stale = true;
                self.initial_stale = true;
            }
            Var::Execute => self.inputs.execute = value,
            Var::Teach => self.inputs.teach = value,
            _ => return Err(Failure::error("not a settable Boolean")),
        }
        Ok(())
    }

    fn set_string(&mut self, id: Var, value: &str) -> Result<(), Failure> {
        match id {
            Var::LibraryPath => self.parameters.library_path = value.to_owned(),
            Var::RobotDescription => self.parameters.robot_description = value.to_owned(),
            _ => return Err(Failure::error("not a settable String")),
        }
        self.session_stale = true;
        self.initial_stale = true;
        Ok(())
    }

    fn to_bytes(&self) -> Result<Vec<u8>, Failure> {
        let session = self.session.as_ref().map(|s| SessionSnapshot {
            library: Library::from_gp(&s.gp).to_bytes(),
            rng_seed: s.rng.get_seed(),
            rng_word_pos: s.rng.get_word_pos(),
        });
        let snapshot = Snapshot {
            parameters: self.parameters.clone(),
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
            last_execute: self.last_execute,
            last_teach: self.last_teach,
            stale: self.stale,
            request_stale: self.request_stale,
            session_stale: self.session_stale,
            initial_stale: self.initial_stale,
            recording: self.recording.clone(),
            session,
            movement: self.movement.as_ref().map(|m| m.plan.clone()),
        };
        serde_json::to_vec(&snapshot)
            .map_err(|e| Failure::error(format!("cannot serialize the state: {e}")))
    }

    fn restore(&self, bytes: &[u8]) -> Result<Self, Failure> {
        let snapshot: Snapshot = serde_json::from_slice(bytes)
            .map_err(|e| Failure::error(format!("not a serialized state: {e}")))?;
        let mut learner = Self {
            table: Arc::clone(&self.table),
            resources: self.resources.clone(),
            parameters: snapshot.parameters,
            inputs: snapshot.inputs,
            outputs: snapshot.outputs,
            session: None,
            recording: snapshot.recording,
            movement: None,
            last_execute: snapshot.last_execute,
            last_teach: snapshot.last_teach,
            stale: snapshot.stale,
            request_stale: snapshot.request_stale,
            session_stale: snapshot.session_stale,
            initial_stale: snapshot.initial_stale,
        };
        if let Some(saved) = snapshot.session {
            let gp = Library::from_bytes(&saved.library)
                .and_then(|library| library.to_gp())
                .map_err(|e| Failure::error(format!("the serialized library is unusable: {e}")))?;
            let arm = learner.load_arm()?;
            if let Some(plan) = snapshot.movement {
                let mut rollout = Self::rollout(&gp, &learner.parameters.dmp, &plan)?;
                rollout.advance_to(plan.elapsed);
                learner.movement = Some(Movement {
                    plan,
                    rollout,
                    ik_warned: false,
                });
            }
            let mut rng = ChaCha8Rng::from_seed(saved.rng_seed);
            rng.set_word_pos(saved.rng_word_pos);
            learner.session = Some(Session {
                arm: Arc::new(arm),
                reach_ik: IkSolver::new(IkSettings::default()),
                gp,
                rng,
            });
        }
        Ok(learner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const Q_HOME: [f64; N_JOINTS] = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0];
    const Q_REACH: [f64; N_JOINTS] = [0.6, 0.9, 0.2, -0.8, 0.1, 0.7, 0.3];
    const H: f64 = 0.01;

    fn initialised() -> (Learner, f64) {
        let resources = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm");
        let mut learner = Learner::instantiate(Some(&resources)).unwrap();
        for (j, q) in Q_HOME.iter().enumerate() {
            learner.set_real(Var::QMeas(j), *q).unwrap();
        }
        learner.exit_initialization(&mut Notes::default()).unwrap();
        (learner, 0.0)
    }

    fn step(learner: &mut Learner, time: &mut f64) -> Notes {
        let mut notes = Notes::default();
        learner.do_step(*time, H, &mut notes).unwrap();
        *time += H;
        notes
    }

    fn teach(learner: &mut Learner, time: &mut f64, to: &[f64; N_JOINTS]) -> Notes {
        learner.set_boolean(Var::Teach, true).unwrap();
        for k in 0..=100 {
            let s = k as f64 / 100.0;
            for j in 0..N_JOINTS {
                learner
                    .set_real(Var::QMeas(j), Q_HOME[j] + (to[j] - Q_HOME[j]) * s)
                    .unwrap();
            }
            step(learner, time);
        }
        learner.set_boolean(Var::Teach, false).unwrap();
        step(learner, time)
    }

    #[test]
    fn falling_teach_edge_adds_the_recorded_hand_trajectory() {
        let (mut learner, mut time) = initialised();
        let notes = teach(&mut learner, &mut time, &Q_REACH);
        assert_eq!(learner.get_integer(Var::NDemos), 1);
        assert!(
            notes
                .events
                .iter()
                .any(|e| e.contains("demonstration 1 added")),
            "{notes:?}"
        );
        let session = learner.session.as_ref().unwrap();
        let context = session.gp.demonstrations()[0].context();
        let reached = session.arm.forward(&Q_REACH).translation.vector;
        assert!(
            (context - reached).norm() < 1e-12,
            "the context is the FK of the last q_meas"
        );
    }

    #[test]
    fn a_recording_that_does_not_move_is_rejected_with_a_warning() {
        let (mut learner, mut time) = initialised();
        let notes = teach(&mut learner, &mut time, &Q_HOME);
        assert_eq!(learner.get_integer(Var::NDemos), 0);
        assert_eq!(
            learner.get_integer(Var::Event),
            Event::DemonstrationNotMoving.code()
        );
        assert_eq!(learner.get_integer(Var::EventCount), 1);
        assert!(
            notes.warnings.iter().any(|w| w.contains("rejected")),
            "{notes:?}"
        );
    }

    #[test]
    fn execute_without_confidence_requests_and_holds_the_arm() {
        let (mut learner, mut time) = initialised();
        let held = learner.outputs.q_ref;
        learner.set_boolean(Var::Execute, true).unwrap();
        step(&mut learner, &mut time);
        assert!(learner.get_boolean(Var::RequestDemo));
        assert!(!learner.get_boolean(Var::Executing));
        assert_eq!(learner.outputs.q_ref, held);
        teach(&mut learner, &mut time, &Q_REACH);
        assert!(
            !learner.get_boolean(Var::RequestDemo),
            "a new demonstration answers the request"
        );
    }

    #[test]
    fn execute_while_teaching_is_ignored_with_a_warning() {
        let (mut learner, mut time) = initialised();
        learner.set_boolean(Var::Teach, true).unwrap();
        step(&mut learner, &mut time);
        learner.set_boolean(Var::Execute, true).unwrap();
        let notes = step(&mut learner, &mut time);
        assert!(
            notes
                .warnings
                .iter()
                .any(|w| w.contains("ignored while teach")),
            "{notes:?}"
        );
        assert!(!learner.get_boolean(Var::RequestDemo) && !learner.get_boolean(Var::Executing));
    }

    #[test]
    fn invalid_values_are_refused_and_not_stored() {
        let (mut learner, _) = initialised();
        assert!(learner.set_real(Var::GoalPosition(0), f64::NAN).is_err());
        assert!(learner.set_real(Var::GoalPosition(1), 11.0).is_err());
        assert!(learner.set_real(Var::QMeas(2), f64::INFINITY).is_err());
        assert!(learner.set_real(Var::Duration, 0.0).is_err());
        assert!(learner.set_integer(Var::Policy, 0).is_err());
        assert!(learner.set_integer(Var::GpTreatment, 3).is_err());
        assert_eq!(
            learner.get_integer(Var::GpTreatment),
            Parameters::default().gp.treatment.code()
        );
        assert!(learner.set_integer(Var::CandidatesN, -1).is_err());
        assert_eq!(
            learner.get_real(Var::GoalPosition(0)),
            Inputs::default().goal_position[0]
        );
        assert_eq!(
            learner.get_real(Var::Duration),
            Parameters::default().duration
        );
    }

    #[test]
    fn outputs_in_initialization_mode_are_those_of_the_exit() {
        let resources = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm");
        let mut learner = Learner::instantiate(Some(&resources)).unwrap();
        learner.set_integer(Var::CandidatesN, 2).unwrap();
        learner.set_real(Var::Candidate(1, 0), 0.4).unwrap();
        for (j, q) in Q_HOME.iter().enumerate() {
            learner.set_real(Var::QMeas(j), *q).unwrap();
        }
        let mut notes = Notes::default();
        learner.update_initial_outputs(&mut notes).unwrap();
        let during = learner.outputs.clone();
        assert_eq!(during.q_ref, Q_HOME);
        let q = during.x_ref_orientation;
        let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-12, "unit quaternion, got {q:?}");
        assert!(during.uncertainty > 0.09 && !during.confident);
        assert!(during.candidate_u[..2].iter().all(|u| *u > 0.09));
        assert!(during.next_request == 1 || during.next_request == 2);
        learner.exit_initialization(&mut notes).unwrap();
        assert_eq!(learner.outputs, during);
    }

    #[test]
    fn all_confident_is_false_without_candidates() {
        let (mut learner, mut time) = initialised();
        learner.set_real(Var::UTrig, 100.0).unwrap();
        step(&mut learner, &mut time);
        assert!(learner.get_boolean(Var::Confident));
        assert!(!learner.get_boolean(Var::AllConfident));
        learner.set_integer(Var::CandidatesN, 1).unwrap();
        step(&mut learner, &mut time);
        assert!(learner.get_boolean(Var::AllConfident));
    }

    /// Teaches the linear joint move of [`teach`] (it ends while the hand still moves),
    /// sets the goal to the demonstration's end and the arm back to `Q_HOME`.
    fn taught_and_aimed() -> (Learner, Isometry3<f64>) {
        let (mut learner, mut time) = initialised();
        teach(&mut learner, &mut time, &Q_REACH);
        learner.set_real(Var::UTrig, 10.0).unwrap();
        let arm = Arc::clone(&learner.session.as_ref().unwrap().arm);
        let goal = arm.forward(&Q_REACH);
        let position: [f64; 3] = goal.translation.vector.into();
        let orientation = quaternion_components(&goal.rotation);
        for (a, x) in position.iter().enumerate() {
            learner.set_real(Var::GoalPosition(a), *x).unwrap();
        }
        for (c, q) in orientation.iter().enumerate() {
            learner.set_real(Var::GoalOrientation(c), *q).unwrap();
        }
        for (j, q) in Q_HOME.iter().enumerate() {
            learner.set_real(Var::QMeas(j), *q).unwrap();
        }
        (learner, goal)
    }

    #[test]
    fn a_movement_ends_at_duration_on_the_goal_whatever_the_step_and_clock() {
        let (taught, goal) = taught_and_aimed();
        let duration = taught.parameters.duration;
        for h in [0.001, 0.002, 0.005, 0.01, 0.02, 0.05] {
            for accumulated in [false, true] {
                let mut learner = taught.clone();
                let t0 = 7.3;
                let mut t = t0;
                let mut k = 0;
                let mut notes = Notes::default();
                learner.set_boolean(Var::Execute, true).unwrap();
                loop {
                    let time = if accumulated { t } else { t0 + k as f64 * h };
                    learner.do_step(time, h, &mut notes).unwrap();
                    (t, k) = (t + h, k + 1);
                    if !learner.get_boolean(Var::Executing) {
                        break;
                    }
                    let q = learner.outputs.q_ref;
                    for (j, q) in q.iter().enumerate() {
                        learner.set_real(Var::QMeas(j), *q).unwrap();
                    }
                    assert!(k < 10_000, "the movement never ends");
                }
                assert_eq!(
                    k,
                    (duration / h).round() as usize,
                    "h = {h}, accumulated = {accumulated}: steps of the movement"
                );
                let x_ref = Vector3::from(learner.outputs.x_ref_position);
                let error = (x_ref - goal.translation.vector).norm();
                assert!(
                    error < 5e-5,
                    "h = {h}, accumulated = {accumulated}: final x_ref {error} m from the goal"
                );
            }
        }
    }

    #[test]
    fn a_refused_command_completes_the_step_and_raises_an_event() {
        let (mut learner, _) = taught_and_aimed();
        learner.set_real(Var::GoalPosition(0), 3.0).unwrap();
        let mut notes = Notes::default();
        learner.set_boolean(Var::Execute, true).unwrap();
        learner.do_step(5.0, H, &mut notes).unwrap();
        assert_eq!(
            learner.get_integer(Var::Event),
            Event::GoalOutOfReach.code()
        );
        assert_eq!(learner.get_integer(Var::EventCount), 1);
        assert!(!learner.get_boolean(Var::Executing));
        assert!(
            notes.warnings.iter().any(|w| w.contains("out of reach")),
            "{notes:?}"
        );
        learner.set_boolean(Var::Execute, false).unwrap();
        for c in 0..4 {
            learner.set_real(Var::GoalOrientation(c), 0.0).unwrap();
        }
        learner.do_step(5.0 + H, H, &mut notes).unwrap();
        learner.set_boolean(Var::Execute, true).unwrap();
        learner.do_step(5.0 + 2.0 * H, H, &mut notes).unwrap();
        assert_eq!(
            learner.get_integer(Var::Event),
            Event::InvalidGoalOrientation.code()
        );
        assert_eq!(learner.get_integer(Var::EventCount), 2);
    }

    #[test]
    fn serialized_state_restores_the_library_and_the_outputs() {
        let (mut learner, mut time) = initialised();
        teach(&mut learner, &mut time, &Q_REACH);
        let bytes = learner.to_bytes().unwrap();
        let restored = learner.restore(&bytes).unwrap();
        assert_eq!(restored.outputs, learner.outputs);
        assert_eq!(restored.session.as_ref().unwrap().gp.n_demos(), 1);
        assert!(learner.restore(b"{\"not\": \"a state\"}").is_err());
    }
}
