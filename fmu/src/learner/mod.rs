//! The learner behind the FMU: Algorithm 1 of the paper as a state machine driven by
//! co-simulation steps.
//!
//! Each `fmi2DoStep` reads the inputs of the step's start time and
//! - while `teach` is high records the hand pose, the forward kinematics of `q_meas`;
//!   the falling edge resamples the recording into a demonstration (Sec. 3.1), adds
//!   it to the GPs (incrementally, or re-optimising the hyperparameters when
//!   `gp.optimize`), hands it to the thread saving the library and clears
//!   `request_demo`; the save's outcome is taken at a later step;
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
//!
//! The pieces: [`crate::interface`] the variables, `algorithm` Algorithm 1 on the
//! settings and state, `state` what an FMU state holds and how it is serialised, and
//! this module the FMI glue — the [`Model`] the shared layer exports.

use std::borrow::Cow;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use fmi2_cs::model::{Failure, LogCategory, Model, Notes, ScalarVariable};
use gpdmp_core::demonstration::Demonstration;
use gpdmp_core::dmp::DmpRollout;
use gpdmp_core::gp::TrajectoryGp;
use gpdmp_core::kinematics::{Arm, IkSettings, IkSolver};
use gpdmp_core::library::Library;
use gpdmp_core::limits::{self, LimitError};
use gpdmp_core::refit::BackgroundRefit;
use gpdmp_core::saver::LibrarySaver;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::checks;
use crate::event::Event;
use crate::interface::{
    Parameters, Var, noise_sharing_code, noise_sharing_from_code, policy_code, policy_from_code,
    sharing_code, sharing_from_code, treatment_code, treatment_from_code,
};
use crate::variables::{self, Variable};
use algorithm::clamp_to;
use error::LearnerError;
use state::{MovementPlan, SessionSnapshot, Snapshot, State};

mod algorithm;
mod error;
mod state;
#[cfg(test)]
mod tests;

pub use algorithm::{ADOPTIONS_PER_STEP, END_TOLERANCE, MAX_JOINT_SPEED, SETTLE_TIME};

/// What an instance is given and the importer sets (as MuJoCo's `mjModel`): the
/// variable table, where the shipped resources are, and the parameters. A step only
/// reads it; the setters change the parameters between steps.
#[derive(Clone)]
struct Settings {
    table: Arc<Vec<Variable>>,
    resources: Option<PathBuf>,
    parameters: Parameters,
}

/// The learner: Algorithm 1 of the paper behind the FMU's variables.
#[derive(Clone)]
pub struct Learner {
    settings: Settings,
    state: State,
    /// Built from the settings at initialisation, again when they change.
    session: Option<Session>,
    movement: Option<Movement>,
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
    /// The thread saving `library_path` (none without a path), shared by clones.
    saver: Option<Arc<LibrarySaver>>,
    /// How many of the GPs' demonstrations the saver has been handed.
    handed: usize,
    /// Demonstrations other writers saved to the library, taken into the GPs
    /// [`ADOPTIONS_PER_STEP`] per step so that a step stays bounded however many arrive.
    adopting: VecDeque<Demonstration>,
}

/// The running movement: its plan and the DMP rollout built from it.
#[derive(Clone)]
struct Movement {
    plan: MovementPlan,
    rollout: DmpRollout,
    /// One IK warning per movement is enough to diagnose it.
    ik_warned: bool,
}

/// The failure of a setter whose value is out of bounds.
fn refused(error: LimitError) -> Failure {
    Failure::error(LearnerError::Refused(error))
}

/// A count as set through an Integer variable; a negative one is out of every range.
fn count(value: i32) -> usize {
    usize::try_from(value).unwrap_or(usize::MAX)
}

impl Learner {
    /// Whether a background re-fit or save is running or its result has not been taken
    /// by a step yet. For benchmarks and tests: the FMU's outputs say what was saved.
    pub fn background_work_pending(&self) -> bool {
        self.session.as_ref().is_some_and(|s| {
            s.refit.is_some()
                || s.saver
                    .as_ref()
                    .is_some_and(|saver| saver.pending() || saver.peek_saved().is_some())
        })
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
        &self.settings.table
    }

    fn instantiate(resources: Option<&Path>) -> Result<Self, Failure> {
        Ok(Self {
            settings: Settings {
                table: Arc::new(variables::table()),
                resources: resources.map(Path::to_path_buf),
                parameters: Parameters::default(),
            },
            state: State::instantiated(),
            session: None,
            movement: None,
        })
    }

    fn reset(&mut self) -> Result<(), Failure> {
        let table = Arc::clone(&self.settings.table);
        *self = Self::instantiate(self.settings.resources.as_deref())?;
        self.settings.table = table;
        Ok(())
    }

    /// Waits for the saver thread; a library that could not be saved is tried once
    /// more; if it still fails, the demonstrations only in memory are lost with the
    /// instance, and the master hears it as `fmi2Error` from `fmi2Terminate` (steps
    /// kept answering `fmi2OK`).
    fn terminate(&mut self, notes: &mut Notes) -> Result<(), Failure> {
        let Some(saver) = self.session.as_ref().and_then(|s| s.saver.clone()) else {
            return Ok(());
        };
        saver.wait_idle();
        self.finish_save(notes);
        if self.state.outputs.library_saved {
            return Ok(());
        }
        self.request_save();
        saver.wait_idle();
        self.finish_save(notes);
        if self.state.outputs.library_saved {
            return Ok(());
        }
        Err(Failure::error(LearnerError::Unsaved {
            path: PathBuf::from(&self.settings.parameters.library_path),
        }))
    }

    fn update_initial_outputs(&mut self, notes: &mut Notes) -> Result<(), Failure> {
        if self.state.initial_stale {
            self.compute_initial_outputs(notes)?;
        }
        Ok(())
    }

    fn exit_initialization(&mut self, notes: &mut Notes) -> Result<(), Failure> {
        self.compute_initial_outputs(notes)?;
        self.state.last_execute = self.state.inputs.execute;
        self.state.last_teach = self.state.inputs.teach;
        Ok(())
    }

    fn do_step(&mut self, time: f64, step: f64, notes: &mut Notes) -> Result<(), Failure> {
        let Some(session) = self.session.as_ref() else {
            return Err(Failure::error(LearnerError::NotInitialised));
        };
        let hand = session.arm.forward(&self.state.inputs.q_meas);
        let held = clamp_to(self.state.inputs.q_meas, session.arm.limits());
        self.finish_refit(notes);
        self.finish_save(notes);
        self.adopt_pending(notes);
        if self.state.stale {
            self.refresh();
        }
        let (teach, execute) = (self.state.inputs.teach, self.state.inputs.execute);
        if teach {
            if !self.state.last_teach && self.movement.take().is_some() {
                self.state.outputs.executing = false;
                notes.event("teaching started: the running movement is abandoned");
            }
            self.record(time, &hand, notes);
        } else if self.state.last_teach {
            self.finish_recording(notes);
            if self.state.stale {
                self.refresh();
            }
        }
        if execute && !self.state.last_execute {
            if teach {
                let message = "execute ignored while teach is high".to_owned();
                self.raise(Event::ExecuteWhileTeaching, message, notes);
            } else {
                self.start_movement(time, &hand, notes);
            }
        }
        self.state.last_teach = teach;
        self.state.last_execute = execute;
        if teach {
            self.set_reference(held, &hand);
        } else if self.movement.is_some() {
            self.advance_movement(time + step, step, notes);
        }
        Ok(())
    }

    fn get_real(&self, id: Var) -> f64 {
        let (p, i, o) = (
            &self.settings.parameters,
            &self.state.inputs,
            &self.state.outputs,
        );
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
            Var::GpLinearWeight => p.gp.linear_weight,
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
            Var::NSamples => self.settings.parameters.n_samples as i32,
            Var::DmpNBasis => self.settings.parameters.dmp.n_basis as i32,
            Var::GpTreatment => treatment_code(self.settings.parameters.gp.treatment),
            Var::GpAmplitudeSharing => sharing_code(self.settings.parameters.gp.sharing),
            Var::GpNoiseSharing => noise_sharing_code(self.settings.parameters.gp.noise),
            Var::Policy => policy_code(self.settings.parameters.policy),
            Var::Seed => self.settings.parameters.seed,
            Var::CandidatesN => self.settings.parameters.candidates_n as i32,
            Var::NDemos => self.state.outputs.n_demos,
            Var::NextRequest => self.state.outputs.next_request,
            Var::Event => self.state.outputs.event,
            Var::EventCount => self.state.outputs.event_count,
            _ => 0,
        }
    }

    fn get_boolean(&self, id: Var) -> bool {
        match id {
            Var::GpOptimize => self.settings.parameters.gp.optimize,
            Var::Execute => self.state.inputs.execute,
            Var::Teach => self.state.inputs.teach,
            Var::Confident => self.state.outputs.confident,
            Var::RequestDemo => self.state.outputs.request_demo,
            Var::Executing => self.state.outputs.executing,
            Var::AllConfident => self.state.outputs.all_confident,
            Var::LibrarySaved => self.state.outputs.library_saved,
            _ => false,
        }
    }

    fn get_string(&self, id: Var) -> &str {
        match id {
            Var::LibraryPath => &self.settings.parameters.library_path,
            Var::RobotDescription => &self.settings.parameters.robot_description,
            _ => "",
        }
    }

    /// Every value goes through [`checks::check_parameters`] / [`checks::check_inputs`]:
    /// the values a setter would leave are checked as a whole, and a refused value
    /// leaves the old one.
    fn set_real(&mut self, id: Var, value: f64) -> Result<(), Failure> {
        let (mut p, mut i) = (self.settings.parameters.clone(), self.state.inputs.clone());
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
            Var::GpLinearWeight => p.gp.linear_weight = value,
            Var::Candidate(k, a) => p.candidates[k][a] = value,
            Var::GoalPosition(a) => i.goal_position[a] = value,
            Var::GoalOrientation(c) => i.goal_orientation[c] = value,
            Var::QMeas(j) => i.q_meas[j] = value,
            _ => return Err(Failure::error(LearnerError::NotSettable("Real"))),
        }
        checks::check_parameters(&p)
            .and_then(|()| checks::check_inputs(&i))
            .map_err(refused)?;
        (self.settings.parameters, self.state.inputs) = (p, i);
        self.state.initial_stale = true;
        if matches!(id, Var::QMeas(_)) {
            return Ok(());
        }
        self.state.stale = true;
        self.state.request_stale |= matches!(id, Var::Candidate(..) | Var::UTrig);
        self.state.session_stale |= matches!(
            id,
            Var::GpLengthScale(_) | Var::GpSignalStd | Var::GpNoiseStd | Var::GpLinearWeight
        );
        Ok(())
    }

    fn set_integer(&mut self, id: Var, value: i32) -> Result<(), Failure> {
        let mut p = self.settings.parameters.clone();
        match id {
            Var::NSamples => p.n_samples = count(value),
            Var::DmpNBasis => p.dmp.n_basis = count(value),
            Var::GpTreatment => {
                p.gp.treatment = treatment_from_code(value)
                    .ok_or_else(|| Failure::error(LearnerError::UnknownTreatment(value)))?;
            }
            Var::GpAmplitudeSharing => {
                p.gp.sharing = sharing_from_code(value)
                    .ok_or_else(|| Failure::error(LearnerError::UnknownSharing(value)))?;
            }
            Var::GpNoiseSharing => {
                p.gp.noise = noise_sharing_from_code(value)
                    .ok_or_else(|| Failure::error(LearnerError::UnknownNoiseSharing(value)))?;
            }
            Var::Policy => {
                p.policy = policy_from_code(value).map_err(|e| {
                    refused(LimitError::Invalid {
                        what: "policy",
                        problem: e.to_string(),
                    })
                })?;
            }
            Var::Seed => p.seed = value,
            Var::CandidatesN => p.candidates_n = count(value),
            _ => return Err(Failure::error(LearnerError::NotSettable("Integer"))),
        }
        checks::check_parameters(&p).map_err(refused)?;
        self.settings.parameters = p;
        if id == Var::Seed
            && let Some(session) = self.session.as_mut()
        {
            session.rng = ChaCha8Rng::seed_from_u64(value as u64);
        }
        self.state.stale = true;
        self.state.request_stale = true;
        self.state.initial_stale = true;
        self.state.session_stale |= matches!(
            id,
            Var::NSamples | Var::GpTreatment | Var::GpAmplitudeSharing | Var::GpNoiseSharing
        );
        Ok(())
    }

    fn set_boolean(&mut self, id: Var, value: bool) -> Result<(), Failure> {
        match id {
            Var::GpOptimize => {
                self.settings.parameters.gp.optimize = value;
                self.state.session_stale = true;
                self.state.initial_stale = true;
            }
            Var::Execute => self.state.inputs.execute = value,
            Var::Teach => self.state.inputs.teach = value,
            _ => return Err(Failure::error(LearnerError::NotSettable("Boolean"))),
        }
        Ok(())
    }

    fn set_string(&mut self, id: Var, value: &str) -> Result<(), Failure> {
        match id {
            Var::LibraryPath => {
                limits::check_range("library_path", value.len(), 0, limits::MAX_PATH_BYTES)
                    .map_err(refused)?;
                self.settings.parameters.library_path = value.to_owned();
            }
            Var::RobotDescription => {
                limits::check_range("robot_description", value.len(), 0, limits::MAX_PATH_BYTES)
                    .map_err(refused)?;
                self.settings.parameters.robot_description = value.to_owned();
            }
            _ => return Err(Failure::error(LearnerError::NotSettable("String"))),
        }
        self.state.session_stale = true;
        self.state.initial_stale = true;
        Ok(())
    }

    /// A running background re-fit is waited for and its hyperparameters written, so
    /// the state does not depend on when the worker finishes (the instance swaps the
    /// same result in at its next step). Likewise a running save is waited for, and
    /// `library_saved` is what the instance reports at its next step.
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
        let mut state = Cow::Borrowed(&self.state);
        if refitted {
            let state = state.to_mut();
            state.stale = true;
            state.request_stale = true;
        }
        if let Some(saver) = self.session.as_ref().and_then(|s| s.saver.as_ref()) {
            saver.wait_idle();
            if let Some(saved) = saver.peek_saved() {
                state.to_mut().outputs.library_saved = saved;
            }
        }
        let snapshot = Snapshot {
            parameters: &self.settings.parameters,
            state: &*state,
            session,
            movement: self.movement.as_ref().map(|m| m.plan.clone()),
        };
        serde_json::to_vec(&snapshot).map_err(|e| Failure::error(LearnerError::StateUnwritable(e)))
    }

    /// The state is validated like a library file and the parameters (see
    /// `Snapshot::validate`) before anything is built from it.
    fn restore(&self, bytes: &[u8]) -> Result<Self, Failure> {
        let snapshot: Snapshot<Parameters, State> = serde_json::from_slice(bytes)
            .map_err(|e| Failure::error(LearnerError::NotAState(e)))?;
        let library = snapshot
            .session
            .as_ref()
            .map(|saved| Library::from_bytes(&saved.library))
            .transpose()
            .map_err(|e| Failure::error(LearnerError::StateLibrary(e)))?;
        snapshot
            .validate(library.as_ref())
            .map_err(|e| Failure::error(LearnerError::InvalidState(e)))?;
        let mut learner = Self {
            settings: Settings {
                table: Arc::clone(&self.settings.table),
                resources: self.settings.resources.clone(),
                parameters: snapshot.parameters,
            },
            state: snapshot.state,
            session: None,
            movement: None,
        };
        if let (Some(saved), Some(library)) = (snapshot.session, library) {
            let gp = library
                .to_gp()
                .map_err(|e| Failure::error(LearnerError::StateLibrary(e)))?;
            let arm = learner.load_arm()?;
            if let Some(plan) = snapshot.movement {
                let mut rollout = Self::rollout(&gp, &learner.settings.parameters.dmp, &plan)?;
                rollout.advance_to(plan.elapsed);
                learner.movement = Some(Movement {
                    plan,
                    rollout,
                    ik_warned: false,
                });
            }
            let mut rng = ChaCha8Rng::from_seed(saved.rng_seed);
            rng.set_word_pos(saved.rng_word_pos);
            let saver = learner.start_saver(&gp);
            learner.session = Some(Session {
                arm: Arc::new(arm),
                reach_ik: IkSolver::new(IkSettings::default()),
                handed: gp.n_demos(),
                adopting: VecDeque::new(),
                gp,
                rng,
                refit: None,
                saver,
            });
        }
        Ok(learner)
    }
}
