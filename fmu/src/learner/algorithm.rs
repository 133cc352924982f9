//! Algorithm 1 of the paper on the learner's settings and state: building the session
//! (arm, GPs, the policy's random stream), the uncertainty outputs (Eq. 5) and the
//! next request, recording and adding demonstrations (Sec. 3.1), the hyperparameter
//! re-fit, handing the library to its saving thread and taking the outcome, and the
//! movements (Eq. 6, Sec. 4) with their tracking
//! IK. The FMI glue in [`super`] calls these from the setters and `fmi2DoStep`.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use fmi2_cs::model::{Failure, Notes};
use gpdmp_core::demonstration::{Demonstration, DemonstrationError};
use gpdmp_core::dmp::{CartesianDmp, DmpRollout, DmpSettings, smoothstep};
use gpdmp_core::gp::TrajectoryGp;
use gpdmp_core::kinematics::{Arm, IkSettings, IkSolver};
use gpdmp_core::library::Library;
use gpdmp_core::limits::{self, JOINT_LIMIT_TOLERANCE};
use gpdmp_core::policy::next_request;
use gpdmp_core::refit::{self, BackgroundRefit, INLINE_REFIT_MAX_DEMOS};
use gpdmp_core::saver::LibrarySaver;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::error::LearnerError;
use super::state::{MovementPlan, Recording};
use super::{Learner, Movement, Session};
use crate::event::Event;
use crate::interface::{MAX_CANDIDATES, N_JOINTS, TIP_LINK, URDF_RESOURCE};

/// Joint speed bound of the tracking IK (rad/s): the slowest joint velocity limit of
/// the shipped arm (`models/arm/lwr.urdf`), so `q_ref` never asks for more.
pub const MAX_JOINT_SPEED: f64 = 1.9;
/// Demonstrations of other writers taken into the GPs per step: one O(D²) append, a
/// few milliseconds at the exact posterior's largest size.
pub const ADOPTIONS_PER_STEP: usize = 1;
/// After the DMP's duration, the IK gets this long (s) to settle on the goal pose
/// (when the joint speed bound made it lag) before the movement ends regardless.
pub const SETTLE_TIME: f64 = 1.0;
/// A movement has reached its end when its elapsed time is within this fraction of
/// `duration` of it: far below any step, far above the rounding of summed steps.
pub const END_TOLERANCE: f64 = 1e-9;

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
pub(super) fn clamp_to(q: [f64; N_JOINTS], limits: &[(f64, f64)]) -> [f64; N_JOINTS] {
    std::array::from_fn(|j| q[j].clamp(limits[j].0, limits[j].1))
}

pub(super) fn quaternion_components(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

fn unit_quaternion([w, x, y, z]: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

impl Learner {
    pub(super) fn urdf_path(&self) -> Result<PathBuf, Failure> {
        if !self.settings.parameters.robot_description.is_empty() {
            return Ok(PathBuf::from(&self.settings.parameters.robot_description));
        }
        match &self.settings.resources {
            Some(resources) => Ok(resources.join(URDF_RESOURCE)),
            None => Err(Failure::error(LearnerError::NoRobotDescription)),
        }
    }

    pub(super) fn load_arm(&self) -> Result<Arm, Failure> {
        let path = self.urdf_path()?;
        let arm = match Arm::from_urdf_file(&path, TIP_LINK) {
            Ok(arm) => arm,
            Err(source) => {
                return Err(Failure::error(LearnerError::ArmUnreadable { path, source }));
            }
        };
        if arm.n_joints() != N_JOINTS {
            let found = arm.n_joints();
            return Err(Failure::error(LearnerError::ArmJoints { path, found }));
        }
        Ok(arm)
    }

    /// Loads `library_path`: a missing file (or no path) is an empty library; a file
    /// that cannot be read or parsed is an error and is left as it is (it is only
    /// ever written after a demonstration was added to everything it held).
    pub(super) fn load_library(&self) -> Result<Option<Library>, Failure> {
        let path = Path::new(&self.settings.parameters.library_path);
        if self.settings.parameters.library_path.is_empty() || !path.exists() {
            return Ok(None);
        }
        let library = Library::load(path).map_err(|source| {
            Failure::error(LearnerError::LibraryUnreadable {
                path: path.to_owned(),
                source,
            })
        })?;
        if library.n_samples() != self.settings.parameters.n_samples {
            return Err(Failure::error(LearnerError::LibrarySamples {
                path: path.to_owned(),
                found: library.n_samples(),
                expected: self.settings.parameters.n_samples,
            }));
        }
        Ok(Some(library))
    }

    /// The GPs of a library: with its stored kernel when it was built with the FMU's
    /// GP settings, re-fitted under the FMU's settings otherwise.
    pub(super) fn gp_of(
        &self,
        library: Option<&Library>,
        notes: &mut Notes,
    ) -> Result<TrajectoryGp, Failure> {
        let settings = self.settings.parameters.gp;
        let gp = match library {
            None => TrajectoryGp::new(self.settings.parameters.n_samples, settings),
            Some(library) if *library.gp_settings() == settings => {
                return library
                    .to_gp()
                    .map_err(|e| Failure::error(LearnerError::GpRebuild(e)));
            }
            Some(library) => {
                notes.event(
                    "the library was built with other GP settings: re-fitting under the FMU's",
                );
                if library.demonstrations().is_empty() {
                    TrajectoryGp::new(self.settings.parameters.n_samples, settings)
                } else {
                    TrajectoryGp::fit(library.demonstrations(), settings)
                }
            }
        };
        gp.map_err(|e| Failure::error(LearnerError::GpBuild(e)))
    }

    /// `q_ref` and the Cartesian reference `x_ref` it was solved for.
    pub(super) fn set_reference(&mut self, q: [f64; N_JOINTS], pose: &Isometry3<f64>) {
        self.state.outputs.q_ref = q;
        self.state.outputs.x_ref_position = pose.translation.vector.into();
        self.state.outputs.x_ref_orientation = quaternion_components(&pose.rotation);
    }

    pub(super) fn goal(&self) -> Vector3<f64> {
        Vector3::from(self.state.inputs.goal_position)
    }

    /// Builds the arm, the library's GPs and the policy's random stream from the
    /// parameters, unless they are unchanged since the last build.
    pub(super) fn build_session(&mut self, notes: &mut Notes) -> Result<(), Failure> {
        if !self.state.session_stale && self.session.is_some() {
            return Ok(());
        }
        let arm = self.load_arm()?;
        let library = self.load_library()?;
        let gp = self.gp_of(library.as_ref(), notes)?;
        if let Some(library) = &library {
            notes.event(format!(
                "library {} loaded: {} demonstrations",
                self.settings.parameters.library_path,
                library.demonstrations().len()
            ));
        }
        self.state.outputs.n_demos = gp.n_demos() as i32;
        let saver = self.start_saver(&gp);
        self.session = Some(Session {
            arm: Arc::new(arm),
            reach_ik: IkSolver::new(IkSettings::default()),
            handed: gp.n_demos(),
            gp,
            rng: ChaCha8Rng::seed_from_u64(self.settings.parameters.seed as u64),
            refit: None,
            saver,
            adopting: VecDeque::new(),
        });
        self.state.session_stale = false;
        Ok(())
    }

    /// The saving thread for `library_path`, holding what `gp` holds.
    pub(super) fn start_saver(&self, gp: &TrajectoryGp) -> Option<Arc<LibrarySaver>> {
        let path = &self.settings.parameters.library_path;
        (!path.is_empty()).then(|| {
            Arc::new(LibrarySaver::start(
                PathBuf::from(path),
                Library::from_gp(gp),
            ))
        })
    }

    /// The outputs at the end of initialisation, from the parameters and inputs set so
    /// far: the arm held at `q_meas`, the uncertainty outputs of the library, the
    /// policy's first request from a freshly seeded stream (so every read in
    /// Initialization Mode and the exit agree).
    pub(super) fn compute_initial_outputs(&mut self, notes: &mut Notes) -> Result<(), Failure> {
        self.build_session(notes)?;
        let Some(session) = self.session.as_mut() else {
            return Err(Failure::error(LearnerError::NoSession));
        };
        session.rng = ChaCha8Rng::seed_from_u64(self.settings.parameters.seed as u64);
        let hand = session.arm.forward(&self.state.inputs.q_meas);
        self.set_reference(self.state.inputs.q_meas, &hand);
        self.state.stale = true;
        self.state.request_stale = true;
        self.refresh();
        self.state.initial_stale = false;
        Ok(())
    }

    /// Recomputes the uncertainty outputs (Eq. 5) and the policy's next request.
    pub(super) fn refresh(&mut self) {
        let Some(session) = self.session.as_mut() else {
            return;
        };
        let n = self.settings.parameters.candidates_n;
        let mut contexts = vec![Vector3::from(self.state.inputs.goal_position)];
        contexts.extend(
            self.settings.parameters.candidates[..n]
                .iter()
                .map(|c| Vector3::from(*c)),
        );
        let u = session.gp.uncertainties(&contexts);
        let u_trig = self.settings.parameters.u_trig;
        self.state.outputs.uncertainty = u[0];
        self.state.outputs.confident = u[0] < u_trig;
        self.state.outputs.candidate_u = u[1..].to_vec();
        self.state.outputs.candidate_u.resize(MAX_CANDIDATES, 0.0);
        // With no candidates nothing is known to be learned: false, not vacuously true.
        self.state.outputs.all_confident = n > 0 && u[1..].iter().all(|u| *u < u_trig);
        // The goal does not enter the policy's choice: a random policy draws again only
        // when what it chooses from changed.
        if self.state.request_stale {
            let request = next_request(
                self.settings.parameters.policy,
                &session.gp,
                &contexts[1..],
                u_trig,
                &mut session.rng,
            );
            self.state.outputs.next_request = request.map_or(0, |k| k as i32 + 1);
            self.state.request_stale = false;
        }
        self.state.stale = false;
    }

    /// Records one sample; a `q_meas` beyond the joint limits is an event and taints
    /// the recording (the demonstration will be rejected), as is too long a recording.
    pub(super) fn record(&mut self, time: f64, hand: &Isometry3<f64>, notes: &mut Notes) {
        let beyond = self
            .session
            .as_ref()
            .map(|s| joints_beyond(&self.state.inputs.q_meas, s.arm.limits()))
            .unwrap_or_default();
        let recording = self.state.recording.get_or_insert_with(Recording::default);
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
    pub(super) fn finish_recording(&mut self, notes: &mut Notes) {
        let Some(recording) = self.state.recording.take() else {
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
            self.settings.parameters.n_samples,
            self.settings.parameters.trim_speed,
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
        if self.settings.parameters.gp.optimize || session.gp.needs_rebuild() {
            Self::start_refit(session, notes);
        }
        self.request_save();
        let Some(session) = self.session.as_mut() else {
            return;
        };
        let context = demo.context();
        self.state.outputs.n_demos = session.gp.n_demos() as i32;
        self.state.outputs.request_demo = false;
        self.state.stale = true;
        self.state.request_stale = true;
        notes.event(format!(
            "demonstration {} added: {} samples recorded, context ({:.3}, {:.3}, {:.3}) m",
            self.state.outputs.n_demos,
            recording.times.len(),
            context.x,
            context.y,
            context.z
        ));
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
            let demos = session.gp.shared_demonstrations();
            session.refit = Some(Arc::new(BackgroundRefit::start(demos, settings)));
        }
    }

    /// Swaps in a finished background re-fit, adding the demonstrations taught since
    /// it started with the O(D²) append, and re-fits again if there were any.
    pub(super) fn finish_refit(&mut self, notes: &mut Notes) {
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
                self.state.stale = true;
                self.state.request_stale = true;
            }
            Err(e) => notes.warn(format!(
                "re-fitting the hyperparameters failed, the previous ones are kept: {e}"
            )),
        }
    }

    /// Hands the demonstrations added since the last request to the saver
    /// ([`gpdmp_core::saver`]); `library_saved` is false until a save covering them
    /// succeeds.
    pub(super) fn request_save(&mut self) {
        let Some(session) = self.session.as_mut() else {
            return;
        };
        let Some(saver) = &session.saver else {
            return;
        };
        let added = session.gp.demonstrations()[session.handed..].to_vec();
        session.handed = session.gp.n_demos();
        saver.request(added, session.gp.kernel());
        self.state.outputs.library_saved = false;
    }

    /// Takes the outcome of the saves finished since the last step: adopts what other
    /// writers saved to the library, and reports a failure as event 9 with an
    /// error-status log line; the demonstrations stay in memory and are saved again
    /// with the next one (or at `fmi2Terminate`).
    pub(super) fn finish_save(&mut self, notes: &mut Notes) {
        let Some(session) = self.session.as_mut() else {
            return;
        };
        let Some(saver) = session.saver.clone() else {
            return;
        };
        let Some(outcome) = saver.take() else {
            return;
        };
        let path = &self.settings.parameters.library_path;
        let adopted = outcome.adopted.len();
        if adopted > 0 {
            notes.event(format!(
                "{adopted} demonstrations another writer saved to {path} adopted"
            ));
            session.adopting.extend(outcome.adopted);
        }
        match outcome.error {
            None => self.state.outputs.library_saved = outcome.current && !saver.pending(),
            Some(e) => {
                self.state.outputs.library_saved = false;
                let message = format!(
                    "demonstrations kept in memory, but saving the library {path} failed (retried with the next demonstration): {e}"
                );
                let line = self.record_event(Event::LibrarySaveFailed, &message);
                notes.error(line);
            }
        }
    }

    /// Takes up to [`ADOPTIONS_PER_STEP`] of the demonstrations other writers saved into
    /// the GPs (an O(D²) append each).
    pub(super) fn adopt_pending(&mut self, notes: &mut Notes) {
        let Some(session) = self.session.as_mut() else {
            return;
        };
        if session.adopting.is_empty() {
            return;
        }
        let path = &self.settings.parameters.library_path;
        for _ in 0..ADOPTIONS_PER_STEP {
            let Some(demo) = session.adopting.pop_front() else {
                break;
            };
            match session.gp.add(&demo) {
                // The saver's library already holds it.
                Ok(()) => session.handed += 1,
                Err(e) => notes.warn(format!(
                    "a demonstration another writer saved to {path} is not taken: {e}"
                )),
            }
        }
        self.state.outputs.n_demos = session.gp.n_demos() as i32;
        self.state.stale = true;
        self.state.request_stale = true;
    }

    /// Records an event in the `event`/`event_count` outputs; returns its log line.
    pub(super) fn record_event(&mut self, event: Event, message: &str) -> String {
        self.state.outputs.event = event.code();
        self.state.outputs.event_count = self.state.outputs.event_count.wrapping_add(1);
        format!("event {} ({}): {message}", event.code(), event.name())
    }

    /// Records an event and logs it as a warning.
    pub(super) fn raise(&mut self, event: Event, message: String, notes: &mut Notes) {
        let line = self.record_event(event, &message);
        notes.warn(line);
    }

    /// The rising edge of `execute` at communication point `time` (Algorithm 1,
    /// lines 4-8). A command that cannot be carried out is an [`Event`]; the arm is held.
    pub(super) fn start_movement(&mut self, time: f64, hand: &Isometry3<f64>, notes: &mut Notes) {
        let goal = self.goal();
        if !self.state.outputs.confident {
            self.state.outputs.request_demo = true;
            self.movement = None;
            self.state.outputs.executing = false;
            notes.event(format!(
                "uncertainty {:.4} m of goal ({:.3}, {:.3}, {:.3}) is not below u_trig {} m: demonstration requested",
                self.state.outputs.uncertainty, goal.x, goal.y, goal.z, self.settings.parameters.u_trig
            ));
            return;
        }
        let [w, x, y, z] = self.state.inputs.goal_orientation;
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
        let beyond = joints_beyond(&self.state.inputs.q_meas, &limits);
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
        let rest = clamp_to(self.state.inputs.q_meas, &limits);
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
            duration: self.settings.parameters.duration,
            start_orientation: quaternion_components(&hand.rotation),
            goal_orientation: quaternion_components(&goal_orientation),
            rest,
            start_time: time,
            elapsed: 0.0,
        };
        let rollout = match Self::rollout(&session.gp, &self.settings.parameters.dmp, &plan) {
            Ok(rollout) => rollout,
            Err(failure) => {
                self.raise(Event::MovementNotGenerated, failure.to_string(), notes);
                return;
            }
        };
        notes.event(format!(
            "uncertainty {:.4} m below u_trig: moving to ({:.3}, {:.3}, {:.3}) m in {} s",
            self.state.outputs.uncertainty, goal.x, goal.y, goal.z, plan.duration
        ));
        self.state.outputs.request_demo = false;
        self.state.outputs.executing = true;
        self.state.outputs.phase = 0.0;
        // The movement starts from the arm's measured posture (at most the tolerance
        // beyond a limit: further out was refused above), not from a reference held
        // from earlier, which is stale when someone else moved the arm: starting from
        // it would command the arm back first. From here on every step is capped, also
        // the way back inside the limits.
        self.state.outputs.q_ref = self.state.inputs.q_meas;
        self.movement = Some(Movement {
            plan,
            rollout,
            ik_warned: false,
        });
    }

    /// The DMP on the GP mean for the goal (Eq. 3), started at the plan's start.
    pub(super) fn rollout(
        gp: &TrajectoryGp,
        settings: &DmpSettings,
        plan: &MovementPlan,
    ) -> Result<DmpRollout, Failure> {
        let goal = Vector3::from(plan.goal);
        let prediction = gp.predict(&[goal]).remove(0);
        CartesianDmp::fit(&prediction.mean, *settings)
            .and_then(|dmp| dmp.rollout(Vector3::from(plan.start), goal, plan.duration))
            .map_err(|e| Failure::error(LearnerError::Movement(e)))
    }

    /// Advances the running movement to the communication point `end` (the end of the
    /// step) and solves its IK, seeded with the previous `q_ref` and no joint faster
    /// than [`MAX_JOINT_SPEED`] over the step, so `q_ref` is continuous. The elapsed
    /// time is measured from the rising edge's communication point, and within
    /// [`END_TOLERANCE`] of `duration` it is `duration`.
    pub(super) fn advance_movement(&mut self, end: f64, step: f64, notes: &mut Notes) {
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
        let solution = tracking.solve(&session.arm, &target, &self.state.outputs.q_ref, &plan.rest);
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
        let previous = self.state.outputs.q_ref;
        let q: [f64; N_JOINTS] = std::array::from_fn(|j| {
            let wanted = solution.q.get(j).copied().unwrap_or(previous[j]);
            previous[j] + (wanted - previous[j]).clamp(-cap, cap)
        });
        self.state.outputs.ik_residual = solution.position_error;
        self.state.outputs.phase = tau;
        self.set_reference(q, &target);
        if let Some(message) = ik_missed {
            self.raise(Event::IkNotConverged, message, notes);
        }
        if finished {
            self.movement = None;
            self.state.outputs.executing = false;
            notes.event(format!(
                "movement finished, IK residual {:.2e} m",
                self.state.outputs.ik_residual
            ));
        }
    }
}
