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
use std::sync::atomic::AtomicBool;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use gpdmp_core::demonstration::{DEFAULT_TRIM_SPEED, Demonstration, DemonstrationError};
use gpdmp_core::dmp::{CartesianDmp, DmpRollout, DmpSettings, smoothstep};
use gpdmp_core::gp::{AmplitudeTreatment, GpSettings, TrajectoryGp};
use gpdmp_core::kinematics::{Arm, IkSettings, IkSolver};
use gpdmp_core::library::Library;
use gpdmp_core::limits::{self, JOINT_LIMIT_TOLERANCE, LimitError, MAX_COORDINATE};
use gpdmp_core::policy::{RequestPolicy, next_request};
use gpdmp_core::refit::{self, BackgroundRefit, INLINE_REFIT_MAX_DEMOS};

use crate::checks;
use crate::event::Event;
use crate::variables::{self, MAX_CANDIDATES, N_JOINTS, Var, Variable};
use fmi2_cs::model::{Failure, LogCategory, Model, Notes, ScalarVariable};

/// File name of the arm's URDF inside the FMU's `resources/`.
pub const URDF_RESOURCE: &str = "lwr.urdf";
/// The link whose pose is the hand.
pub const TIP_LINK: &str = "tool";
/// Joint speed bound of the tracking IK (rad/s): the slowest joint velocity limit of
/// the shipped arm (`models/arm/lwr.urdf`), so `q_ref` never asks for more.
pub const MAX_JOINT_SPEED: f64 = 1.9;
/// After the DMP's duration, the IK gets this long (s) to settle on the goal pose
/// (when the joint speed bound made it lag) before the movement ends regardless.
pub const SETTLE_TIME: f64 = 1.0;
/// A movement has reached its end when its elapsed time is within this fraction of
/// `duration` of it: far below any step, far above the rounding of summed steps.
pub const END_TOLERANCE: f64 = 1e-9;

/// The parameters of docs/design.md §3, with the start values of modelDescription.xml.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parameters {
    pub u_trig: f64,
    pub n_samples: usize,
    /// `demo.trim_speed`: idle head and tail of a recording, as a fraction of its peak
    /// speed ([`gpdmp_core::demonstration::moving_span`]). A saved state without it predates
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
    /// Every demonstration in memory is in `library_path` (or there is none to save to).
    pub library_saved: bool,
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
    /// The re-fit running in the background, shared by clones of the learner.
    refit: Option<Arc<BackgroundRefit>>,
}

/// The hand recorded while `teach` is high.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct Recording {
    times: Vec<f64>,
    positions: Vec<[f64; 3]>,
    /// `w, x, y, z` of the last sample.
    final_orientation: [f64; 4],
    /// A `q_meas` beyond the joint limits (or too long a recording) was seen: the
    /// demonstration will be refused.
    out_of_limits: bool,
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

impl Snapshot {
    /// The bounds of [`gpdmp_core::limits`] on every part of a state, and the consistency
    /// between its parts: the library's N is the parameters', `n_demos` its size, the
    /// recording's arrays of one length, the movement's numbers finite.
    fn validate(&self, library: Option<&Library>) -> Result<(), LimitError> {
        let invalid = |what: &'static str, problem: String| LimitError::Invalid { what, problem };
        checks::check_parameters(&self.parameters)?;
        checks::check_inputs(&self.inputs)?;
        checks::check_outputs(&self.outputs)?;
        if let Some(library) = library {
            if library.n_samples() != self.parameters.n_samples {
                return Err(invalid(
                    "library",
                    format!(
                        "holds demonstrations of {} samples, n_samples is {}",
                        library.n_samples(),
                        self.parameters.n_samples
                    ),
                ));
            }
            if library.demonstrations().len() != count(self.outputs.n_demos) {
                return Err(invalid(
                    "n_demos",
                    format!(
                        "is {}, the library holds {}",
                        self.outputs.n_demos,
                        library.demonstrations().len()
                    ),
                ));
            }
        }
        if let Some(r) = &self.recording {
            limits::check_range("recording", r.times.len(), 0, limits::MAX_RECORDING_SAMPLES)?;
            if r.positions.len() != r.times.len() {
                return Err(invalid(
                    "recording",
                    format!(
                        "{} positions for {} times",
                        r.positions.len(),
                        r.times.len()
                    ),
                ));
            }
            let numbers = r
                .times
                .iter()
                .chain(r.positions.as_flattened())
                .chain(&r.final_orientation);
            for v in numbers {
                limits::check_real("recording", *v, -f64::MAX, f64::MAX)?;
            }
        }
        if let Some(m) = &self.movement {
            limits::check_real(
                "movement duration",
                m.duration,
                limits::MIN_DURATION,
                limits::MAX_DURATION,
            )?;
            limits::check_real(
                "movement elapsed",
                m.elapsed,
                0.0,
                limits::MAX_DURATION + SETTLE_TIME,
            )?;
            let positions = m.start.iter().chain(&m.goal);
            for v in positions {
                limits::check_real("movement position", *v, -MAX_COORDINATE, MAX_COORDINATE)?;
            }
            for v in m.rest {
                limits::check_real(
                    "movement rest posture",
                    v,
                    -limits::MAX_JOINT_ANGLE,
                    limits::MAX_JOINT_ANGLE,
                )?;
            }
            for q in [m.start_orientation, m.goal_orientation] {
                let norm = Quaternion::new(q[0], q[1], q[2], q[3]).norm();
                limits::check_real("movement orientation norm", norm, 1.0 - 1e-6, 1.0 + 1e-6)?;
            }
        }
        Ok(())
    }
}

#[derive(Serialize, Deserialize)]
struct SessionSnapshot {
    /// The library file format, which carries the kernel in use.
    library: Vec<u8>,
    /// The policy's random stream: seed and position.
    rng_seed: [u8; 32],
    rng_word_pos: u128,
}

fn refused(error: LimitError) -> Failure {
    Failure::error(format!("refused: {error}"))
}

/// A count as set through an Integer variable; a negative one is out of every range.
fn count(value: i32) -> usize {
    usize::try_from(value).unwrap_or(usize::MAX)
}

/// The joints of `q` beyond `limits` by more than [`JOINT_LIMIT_TOLERANCE`].
fn joints_beyond(q: &[f64; N_JOINTS], limits: &[(f64, f64)]) -> Vec<usize> {
    (0..N_JOINTS)
        .filter(|&j| {
            let (lo, hi) = limits[j];
            !(q[j] >= lo - JOINT_LIMIT_TOLERANCE && q[j] <= hi + JOINT_LIMIT_TOLERANCE)
        })
        .collect()
}

/// `q` inside `limits`.
fn clamp_to(q: [f64; N_JOINTS], limits: &[(f64, f64)]) -> [f64; N_JOINTS] {
    std::array::from_fn(|j| q[j].clamp(limits[j].0, limits[j].1))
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
            refit: None,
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

    /// Records one sample; a `q_meas` beyond the joint limits is an event and taints
    /// the recording (the demonstration will be rejected), as is too long a recording.
    fn record(&mut self, time: f64, hand: &Isometry3<f64>, notes: &mut Notes) {
        let beyond = self
            .session
            .as_ref()
            .map(|s| joints_beyond(&self.inputs.q_meas, s.arm.limits()))
            .unwrap_or_default();
        let recording = self.recording.get_or_insert_with(Recording::default);
        let tainted = recording.out_of_limits;
        if !beyond.is_empty() || recording.times.len() >= limits::MAX_RECORDING_SAMPLES {
            recording.out_of_limits = true;
            if !tainted && !beyond.is_empty() {
                let message = format!(
                    "q_meas is beyond the limits of joints {beyond:?} by more than {JOINT_LIMIT_TOLERANCE} rad while teaching: this demonstration will be rejected"
                );
                self.raise(Event::JointsOutOfLimits, message, notes);
            } else if !tainted {
                let message = format!(
                    "the recording is longer than {} samples: this demonstration will be rejected",
                    limits::MAX_RECORDING_SAMPLES
                );
                self.raise(Event::DemonstrationNotAdded, message, notes);
            }
            return;
        }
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
        if recording.out_of_limits {
            notes.warn(
                "demonstration rejected, nothing added (see the event raised while teaching)",
            );
            return;
        }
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
        // A library at its documented maximum takes no more: every state and file the
        // FMU writes must load again.
        if let Err(e) = limits::check_library_size(session.gp.n_demos() + 1, demo.n_samples()) {
            self.raise(
                Event::DemonstrationNotAdded,
                format!("demonstration rejected, nothing added: the library is full: {e}"),
                notes,
            );
            return;
        }
        // With the hyperparameters in use: O(D²), and the GP is unchanged on an error.
        if let Err(e) = session.gp.add(&demo) {
            self.raise(
                Event::DemonstrationNotAdded,
                format!("demonstration rejected, nothing added: {e}"),
                notes,
            );
            return;
        }
        if self.parameters.gp.optimize {
            Self::start_refit(session, notes);
        }
        let save_failure = self.save_library(notes);
        let Some(session) = self.session.as_mut() else {
            return;
        };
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
            let line = self.record_event(Event::LibrarySaveFailed, &message);
            notes.error(line);
        }
    }

    /// Re-fits the shared hyperparameters after a demonstration was added (see
    /// [`gpdmp_core::refit`]): at once for a small library, else on the worker, unless one
    /// is already running (its result is topped up and re-fitted again when it lands).
    fn start_refit(session: &mut Session, notes: &mut Notes) {
        let settings = *session.gp.settings();
        if session.gp.n_demos() <= INLINE_REFIT_MAX_DEMOS {
            match refit::refit(
                session.gp.demonstrations(),
                settings,
                &AtomicBool::new(false),
            ) {
                Ok(Some(gp)) => session.gp = gp,
                Ok(None) => {}
                Err(e) => notes.warn(format!(
                    "re-fitting the hyperparameters failed, the previous ones are kept: {e}"
                )),
            }
        } else if session.refit.is_none() {
            let demos = session.gp.demonstrations().to_vec();
            session.refit = Some(Arc::new(BackgroundRefit::start(demos, settings)));
        }
    }

    /// Swaps in a finished background re-fit, adding the demonstrations taught since
    /// it started with the O(D²) append, and re-fits again if there were any.
    fn finish_refit(&mut self, notes: &mut Notes) {
        let Some(session) = self.session.as_mut() else {
            return;
        };
        let Some(job) = &session.refit else {
            return;
        };
        let Some(outcome) = job.try_take() else {
            return;
        };
        let covers = job.covers();
        session.refit = None;
        match outcome {
            Ok(mut gp) => {
                let newer = session.gp.demonstrations()[covers..].to_vec();
                for demo in &newer {
                    if let Err(e) = gp.add(demo) {
                        notes.warn(format!(
                            "the re-fitted hyperparameters do not take every demonstration, the previous ones are kept: {e}"
                        ));
                        return;
                    }
                }
                session.gp = gp;
                if !newer.is_empty() {
                    Self::start_refit(session, notes);
                }
                self.stale = true;
                self.request_stale = true;
            }
            Err(e) => notes.warn(format!(
                "re-fitting the hyperparameters failed, the previous ones are kept: {e}"
            )),
        }
    }

    /// Saves the GPs' library to `library_path` (merged with what other writers saved
    /// there, whose demonstrations are adopted). A failure keeps every demonstration
    /// in memory, clears `library_saved` and is retried with the next demonstration;
    /// its message is returned.
    fn save_library(&mut self, notes: &mut Notes) -> Option<String> {
        let session = self.session.as_mut()?;
        if self.parameters.library_path.is_empty() {
            return None;
        }
        let path = Path::new(&self.parameters.library_path);
        match Library::from_gp(&session.gp).save(path) {
            Ok(saved) => {
                self.outputs.library_saved = true;
                let adopted = saved.from_disk.len();
                for demo in saved.from_disk {
                    if let Err(e) = session.gp.add(&demo) {
                        notes.warn(format!(
                            "a demonstration another writer saved to {} is not taken: {e}",
                            path.display()
                        ));
                    }
                }
                if adopted > 0 {
                    notes.event(format!(
                        "{adopted} demonstrations another writer saved to {} adopted",
                        path.display()
                    ));
                    self.outputs.n_demos = session.gp.n_demos() as i32;
                    self.stale = true;
                    self.request_stale = true;
                }
                None
            }
            Err(e) => {
                self.outputs.library_saved = false;
                Some(format!(
                    "demonstration kept in memory, but saving the library {} failed (retried with the next demonstration): {e}",
                    path.display()
                ))
            }
        }
    }

    /// Records an event in the `event`/`event_count` outputs; returns its log line.
    fn record_event(&mut self, event: Event, message: &str) -> String {
        self.outputs.event = event.code();
        self.outputs.event_count = self.outputs.event_count.wrapping_add(1);
        format!("event {} ({}): {message}", event.code(), event.name())
    }

    /// Records an event and logs it as a warning.
    fn raise(&mut self, event: Event, message: String, notes: &mut Notes) {
        let line = self.record_event(event, &message);
        notes.warn(line);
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
        // An overflowing norm (components near f64::MAX) is as unusable as a zero one.
        let norm = quaternion.norm();
        if !(norm.is_finite() && norm > 1e-6) {
            let message = format!(
                "goal orientation ({w}, {x}, {y}, {z}) is not a rotation quaternion (norm {norm}); movement not started"
            );
            self.raise(Event::InvalidGoalOrientation, message, notes);
            return;
        }
        let goal_orientation = UnitQuaternion::from_quaternion(quaternion);
        let Some(session) = self.session.as_ref() else {
            return;
        };
        let limits = session.arm.limits().to_vec();
        let beyond = joints_beyond(&self.inputs.q_meas, &limits);
        if !beyond.is_empty() {
            let message = format!(
                "q_meas is beyond the limits of joints {beyond:?} by more than {JOINT_LIMIT_TOLERANCE} rad; movement not started, arm held"
            );
            self.raise(Event::JointsOutOfLimits, message, notes);
            return;
        }
        let Some(session) = self.session.as_mut() else {
            return;
        };
        let rest = clamp_to(self.inputs.q_meas, &limits);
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
        // The movement starts from the measured posture, inside the joint limits (a
        // q_meas further out was refused above), so the IK never has to jump back in.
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
                "IK did not converge at phase {tau:.3}: position error {:.1e} m, orientation error {:.1e} rad",
                solution.position_error, solution.orientation_error
            )
        });
        let settled = solution.converged || elapsed >= plan.duration + SETTLE_TIME;
        let finished = tau >= 1.0 && movement.rollout.finished() && settled;
        // The speed bound holds whatever the IK or the inputs did.
        let cap = MAX_JOINT_SPEED * step;
        let previous = self.outputs.q_ref;
        let q: [f64; N_JOINTS] = std::array::from_fn(|j| {
            let wanted = solution.q.get(j).copied().unwrap_or(previous[j]);
            previous[j] + (wanted - previous[j]).clamp(-cap, cap)
        });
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

    /// Outputs change only in `fmi2DoStep`: none depends directly on an input.
    fn output_dependencies(_output: Var) -> Option<Vec<Var>> {
        Some(Vec::new())
    }

    fn initial_dependencies(output: Var) -> Option<Vec<Var>> {
        Some(variables::initial_dependencies(output))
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
                library_saved: true,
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

    /// A library that could not be saved is tried once more; if it still fails, the
    /// demonstrations only in memory are lost with the instance, and the master hears
    /// it as `fmi2Error` from `fmi2Terminate` (steps kept answering `fmi2OK`).
    fn terminate(&mut self, notes: &mut Notes) -> Result<(), Failure> {
        if self.outputs.library_saved {
            return Ok(());
        }
        match self.save_library(notes) {
            None => Ok(()),
            Some(message) => Err(Failure::error(format!(
                "{message}; the demonstrations not in the file are lost when the instance is freed"
            ))),
        }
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
        let held = clamp_to(self.inputs.q_meas, session.arm.limits());
        self.finish_refit(notes);
        if self.stale {
            self.refresh();
        }
        let (teach, execute) = (self.inputs.teach, self.inputs.execute);
        if teach {
            if !self.last_teach && self.movement.take().is_some() {
                self.outputs.executing = false;
                notes.event("teaching started: the running movement is abandoned");
            }
            self.record(time, &hand, notes);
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
            self.set_reference(held, &hand);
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
            Var::LibrarySaved => self.outputs.library_saved,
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

    /// Every value goes through [`checks::check_parameters`] / [`checks::check_inputs`]:
    /// the values a setter would leave are checked as a whole, and a refused value
    /// leaves the old one.
    fn set_real(&mut self, id: Var, value: f64) -> Result<(), Failure> {
        let (mut p, mut i) = (self.parameters.clone(), self.inputs.clone());
        match id {
            Var::UTrig => p.u_trig = value,
            Var::Duration => p.duration = value,
            Var::TrimSpeed => p.trim_speed = value,
            Var::DmpAlphaY => p.dmp.alpha_y = value,
            Var::DmpBetaY => p.dmp.beta_y = value,
            Var::DmpAlphaZ => p.dmp.alpha_z = value,
            Var::GpLengthScale(a) => p.gp.initial.length_scales[a] = value,
            Var::GpSignalStd => p.gp.initial.signal_std = value,
            Var::GpNoiseStd => p.gp.initial.noise_std = value,
            Var::Candidate(k, a) => p.candidates[k][a] = value,
            Var::GoalPosition(a) => i.goal_position[a] = value,
            Var::GoalOrientation(c) => i.goal_orientation[c] = value,
            Var::QMeas(j) => i.q_meas[j] = value,
            _ => return Err(Failure::error("not a settable Real")),
        }
        checks::check_parameters(&p)
            .and_then(|()| checks::check_inputs(&i))
            .map_err(refused)?;
        (self.parameters, self.inputs) = (p, i);
        self.initial_stale = true;
        if matches!(id, Var::QMeas(_)) {
            return Ok(());
        }
        self.stale = true;
        self.request_stale |= matches!(id, Var::Candidate(..) | Var::UTrig);
        self.session_stale |= matches!(
            id,
            Var::GpLengthScale(_) | Var::GpSignalStd | Var::GpNoiseStd
        );
        Ok(())
    }

    fn set_integer(&mut self, id: Var, value: i32) -> Result<(), Failure> {
        let mut p = self.parameters.clone();
        match id {
            Var::NSamples => p.n_samples = count(value),
            Var::DmpNBasis => p.dmp.n_basis = count(value),
            Var::GpTreatment => {
                p.gp.treatment = AmplitudeTreatment::from_code(value).ok_or_else(|| {
                    Failure::error(format!(
                        "gp.treatment {value} is unknown: 1 maximum likelihood, 2 marginalised"
                    ))
                })?
            }
            Var::Policy => p.policy = value,
            Var::Seed => p.seed = value,
            Var::CandidatesN => p.candidates_n = count(value),
            _ => return Err(Failure::error("not a settable Integer")),
        }
        checks::check_parameters(&p).map_err(refused)?;
        self.parameters = p;
        if id == Var::Seed
            && let Some(session) = self.session.as_mut()
        {
            session.rng = ChaCha8Rng::seed_from_u64(value as u64);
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
            Var::LibraryPath => {
                limits::check_range("library_path", value.len(), 0, limits::MAX_PATH_BYTES)
                    .map_err(refused)?;
                self.parameters.library_path = value.to_owned();
            }
            Var::RobotDescription => {
                limits::check_range("robot_description", value.len(), 0, limits::MAX_PATH_BYTES)
                    .map_err(refused)?;
                self.parameters.robot_description = value.to_owned();
            }
            _ => return Err(Failure::error("not a settable String")),
        }
        self.session_stale = true;
        self.initial_stale = true;
        Ok(())
    }

    /// A running background re-fit is waited for and its hyperparameters written, so
    /// the state does not depend on when the worker finishes (the instance swaps the
    /// same result in at its next step).
    fn to_bytes(&self) -> Result<Vec<u8>, Failure> {
        let mut refitted = false;
        let session = self.session.as_ref().map(|s| {
            let mut library = Library::from_gp(&s.gp);
            if let Some(kernel) = s.refit.as_ref().and_then(|job| job.wait_for_kernel()) {
                library = library.with_kernel(kernel);
                refitted = true;
            }
            SessionSnapshot {
                library: library.to_bytes(),
                rng_seed: s.rng.get_seed(),
                rng_word_pos: s.rng.get_word_pos(),
            }
        });
        let snapshot = Snapshot {
            parameters: self.parameters.clone(),
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
            last_execute: self.last_execute,
            last_teach: self.last_teach,
            stale: self.stale || refitted,
            request_stale: self.request_stale || refitted,
            session_stale: self.session_stale,
            initial_stale: self.initial_stale,
            recording: self.recording.clone(),
            session,
            movement: self.movement.as_ref().map(|m| m.plan.clone()),
        };
        serde_json::to_vec(&snapshot)
            .map_err(|e| Failure::error(format!("cannot serialize the state: {e}")))
    }

    /// The state is validated like a library file and the parameters (see
    /// [`Snapshot::validate`]) before anything is built from it.
    fn restore(&self, bytes: &[u8]) -> Result<Self, Failure> {
        let snapshot: Snapshot = serde_json::from_slice(bytes)
            .map_err(|e| Failure::error(format!("not a serialized state: {e}")))?;
        let library = snapshot
            .session
            .as_ref()
            .map(|saved| Library::from_bytes(&saved.library))
            .transpose()
            .map_err(|e| Failure::error(format!("the serialized library is unusable: {e}")))?;
        snapshot
            .validate(library.as_ref())
            .map_err(|e| Failure::error(format!("the serialized state is invalid: {e}")))?;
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
        if let (Some(saved), Some(library)) = (snapshot.session, library) {
            let gp = library
                .to_gp()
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
                refit: None,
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

    /// Teaches one reach with N samples and executes it at its own goal; returns the
    /// distance (m) between x_ref and the goal when the movement has ended.
    fn end_error(n_samples: usize) -> f64 {
        let resources = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm");
        let mut learner = Learner::instantiate(Some(&resources)).unwrap();
        learner
            .set_integer(Var::NSamples, n_samples as i32)
            .unwrap();
        learner.set_real(Var::UTrig, 10.0).unwrap();
        for (j, q) in Q_HOME.iter().enumerate() {
            learner.set_real(Var::QMeas(j), *q).unwrap();
        }
        learner.exit_initialization(&mut Notes::default()).unwrap();
        let mut time = 0.0;
        teach(&mut learner, &mut time, &Q_REACH);
        let goal = learner.session.as_ref().unwrap().arm.forward(&Q_REACH);
        for (a, x) in goal.translation.vector.iter().enumerate() {
            learner.set_real(Var::GoalPosition(a), *x).unwrap();
        }
        let q = goal.rotation;
        for (c, v) in [q.w, q.i, q.j, q.k].iter().enumerate() {
            learner.set_real(Var::GoalOrientation(c), *v).unwrap();
        }
        for (j, q) in Q_HOME.iter().enumerate() {
            learner.set_real(Var::QMeas(j), *q).unwrap();
        }
        learner.set_boolean(Var::Execute, true).unwrap();
        step(&mut learner, &mut time);
        assert!(
            learner.outputs.executing,
            "N = {n_samples}: the movement started"
        );
        for _ in 0..1000 {
            if !learner.outputs.executing {
                break;
            }
            step(&mut learner, &mut time);
        }
        assert!(
            !learner.outputs.executing,
            "N = {n_samples}: the movement ended"
        );
        (Vector3::from(learner.outputs.x_ref_position) - goal.translation.vector).norm()
    }

    #[test]
    fn from_the_minimum_n_samples_a_movement_ends_on_its_goal() {
        for n in [limits::MIN_N_SAMPLES, 10, 100] {
            let error = end_error(n);
            assert!(
                error < 0.05e-3,
                "N = {n}: {:.4} mm from the goal",
                error * 1e3
            );
        }
        let (mut learner, _) = initialised();
        learner.reset().unwrap();
        let below = limits::MIN_N_SAMPLES as i32 - 1;
        assert!(learner.set_integer(Var::NSamples, below).is_err());
        assert_eq!(
            learner.get_integer(Var::NSamples),
            Parameters::default().n_samples as i32
        );
    }

    #[test]
    fn q_meas_beyond_the_limits_is_refused_and_q_ref_keeps_its_speed_bound() {
        let (mut learner, mut time) = initialised();
        let limits = learner.session.as_ref().unwrap().arm.limits().to_vec();
        // A demonstration that passes 0.5 rad beyond joint 1's upper limit is rejected.
        let mut beyond = Q_REACH;
        beyond[1] = limits[1].1 + 0.5;
        teach(&mut learner, &mut time, &beyond);
        assert_eq!(learner.get_integer(Var::NDemos), 0);
        assert_eq!(learner.outputs.event, Event::JointsOutOfLimits.code());
        // Execute from beyond a limit is refused with the arm held.
        teach(&mut learner, &mut time, &Q_REACH);
        learner.set_real(Var::UTrig, 10.0).unwrap();
        learner.set_real(Var::QMeas(1), limits[1].1 + 0.5).unwrap();
        let count = learner.outputs.event_count;
        learner.set_boolean(Var::Execute, true).unwrap();
        step(&mut learner, &mut time);
        assert!(!learner.outputs.executing);
        assert_eq!(learner.outputs.event, Event::JointsOutOfLimits.code());
        assert_eq!(learner.outputs.event_count, count + 1);
        // Just inside the tolerance the movement starts, and q_ref never moves faster
        // than the bound, whatever q_meas does meanwhile.
        learner.set_boolean(Var::Execute, false).unwrap();
        step(&mut learner, &mut time);
        learner
            .set_real(
                Var::QMeas(1),
                limits[1].1 + 0.5 * limits::JOINT_LIMIT_TOLERANCE,
            )
            .unwrap();
        learner.set_boolean(Var::Execute, true).unwrap();
        step(&mut learner, &mut time);
        assert!(learner.outputs.executing);
        let mut previous = learner.outputs.q_ref;
        assert!(
            previous[1] <= limits[1].1,
            "the start is clamped into the limits"
        );
        for k in 0..100 {
            learner
                .set_real(Var::QMeas(k % 7), if k % 2 == 0 { 2.0 } else { -2.0 })
                .unwrap();
            step(&mut learner, &mut time);
            let q = learner.outputs.q_ref;
            for j in 0..N_JOINTS {
                assert!(
                    (q[j] - previous[j]).abs() <= MAX_JOINT_SPEED * H + 1e-12,
                    "joint {j} jumped {} rad",
                    q[j] - previous[j]
                );
            }
            previous = q;
        }
        assert!(learner.set_real(Var::QMeas(0), 1e300).is_err());
    }

    #[test]
    fn a_crafted_state_is_refused_before_anything_is_allocated() {
        let (mut learner, mut time) = initialised();
        teach(&mut learner, &mut time, &Q_REACH);
        let bytes = learner.to_bytes().unwrap();
        let mut state: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        let mut library: serde_json::Value = serde_json::from_slice(
            &serde_json::from_value::<Vec<u8>>(state["session"]["library"].clone()).unwrap(),
        )
        .unwrap();
        library["demonstrations"] = serde_json::json!([]);
        library["n_samples"] = serde_json::json!(2_000_000_000_000_000_000u64);
        state["session"]["library"] =
            serde_json::to_value(serde_json::to_vec(&library).unwrap()).unwrap();
        let Err(err) = learner.restore(&serde_json::to_vec(&state).unwrap()) else {
            panic!("the crafted state was accepted");
        };
        assert!(err.message.contains("n_samples"), "{err:?}");
        let crafted: [(&str, serde_json::Value); 4] = [
            (
                "/parameters/n_samples",
                serde_json::json!(1_000_000_000_000u64),
            ),
            ("/parameters/dmp/n_basis", serde_json::json!(1_000_000_000)),
            ("/outputs/candidate_u", serde_json::json!([])),
            ("/parameters/duration", serde_json::json!(1e-300)),
        ];
        for (pointer, value) in crafted {
            let mut state: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            *state.pointer_mut(pointer).unwrap() = value;
            let Err(err) = learner.restore(&serde_json::to_vec(&state).unwrap()) else {
                panic!("{pointer}: the crafted state was accepted");
            };
            assert!(err.message.contains("invalid"), "{pointer}: {err:?}");
        }
    }

    #[test]
    fn a_state_taken_during_a_background_refit_carries_its_result() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("library.json");
        let mut library = Library::new(100, GpSettings::default()).unwrap();
        let start = Vector3::new(0.3, 0.0, 0.4);
        for k in 0..INLINE_REFIT_MAX_DEMOS + 5 {
            let goal = Vector3::new(0.35 + 0.006 * k as f64, 0.2 - 0.008 * k as f64, 0.2);
            let positions = (0..100)
                .map(|i| start + (goal - start) * (i as f64 / 99.0))
                .collect();
            library
                .push(Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap())
                .unwrap();
        }
        library.save(&path).unwrap();
        let resources = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm");
        let mut learner = Learner::instantiate(Some(&resources)).unwrap();
        learner
            .set_string(Var::LibraryPath, path.to_str().unwrap())
            .unwrap();
        for (j, q) in Q_HOME.iter().enumerate() {
            learner.set_real(Var::QMeas(j), *q).unwrap();
        }
        learner.exit_initialization(&mut Notes::default()).unwrap();
        let mut time = 0.0;
        teach(&mut learner, &mut time, &Q_REACH);
        let session = learner.session.as_ref().unwrap();
        assert!(
            session.refit.is_some(),
            "above the inline bound the re-fit runs on the worker"
        );
        let before = session.gp.kernel();
        let restored = learner.restore(&learner.to_bytes().unwrap()).unwrap();
        let refitted = restored.session.as_ref().unwrap().gp.kernel();
        assert_ne!(
            refitted, before,
            "the state carries the re-fitted hyperparameters"
        );
        for _ in 0..10_000 {
            step(&mut learner, &mut time);
            if learner.session.as_ref().unwrap().refit.is_none() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let session = learner.session.as_ref().unwrap();
        assert_eq!(
            session.gp.kernel(),
            refitted,
            "the instance swapped the same result in"
        );
        let goal = [Vector3::new(0.5, 0.0, 0.3)];
        let (a, b) = (
            session.gp.uncertainties(&goal)[0],
            restored.session.as_ref().unwrap().gp.uncertainties(&goal)[0],
        );
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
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
