//! [`ClosedLoop`] on the real thing: a MuJoCo [`Session`] driving `GpDmp.fmu` through
//! FMI, with the simulated teacher. Every movement starts from the arm's start
//! posture, as in the paper's experiments where the hand starts from its home.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

use nalgebra::Vector3;

use gpdmp_experiments::predictions::{PredictionError, SavedLibrary};
use gpdmp_experiments::protocol::{Attempt, ClosedLoop, LoopRequest, Ranking};
use gpdmp_experiments::report::calibration;
use gpdmp_experiments::report::data::{
    BoxObstacle, Contact, Execution, Point3, Prediction, Target,
};
use gpdmp_sim::learner::LearnerOutputs;
use gpdmp_sim::path::HandPath;
use gpdmp_sim::pose::Pose;
use gpdmp_sim::scene::{self, Goal};
use gpdmp_sim::session::{ExecutionRecord, Session, SessionConfig, SessionError};
use gpdmp_sim::teacher::TeacherSettings;

/// The learner parameters every run sets over its session's own: the run's threshold,
/// policy, seed and library file.
pub const LOOP_PARAMETERS: [&str; 4] = ["u_trig", "policy", "seed", "library_path"];

#[derive(Debug, thiserror::Error)]
pub enum MujocoLoopError {
    #[error(transparent)]
    Session(#[from] SessionError),
    #[error("predictions from the FMU's library: {0}")]
    Predictions(#[from] PredictionError),
    #[error("comparing an executed path with the intended one: {0}")]
    PathError(#[from] calibration::CalibrationError),
    #[error(
        "the FMU's candidate u ({fmu}) and the library's prediction ({library}) disagree for {target}"
    )]
    Disagreement {
        target: String,
        fmu: f64,
        library: f64,
    },
    #[error("{} still holds {saved} of the FMU's {expected} demonstrations after {LIBRARY_WAIT:?}", path.display())]
    LibraryNotSaved {
        path: PathBuf,
        saved: usize,
        expected: usize,
    },
}

/// How long the saver thread of the FMU may take to write a demonstration.
const LIBRARY_WAIT: Duration = Duration::from_secs(60);

/// How far the FMU's `candidate_u` and the u recomputed from its saved library may
/// differ before the predictions drawn in the report are not trusted (m).
const PREDICTION_TOLERANCE_M: f64 = 1e-6;

/// A fresh MuJoCo session with an empty library file of its own.
pub struct MujocoLoop {
    session: Session,
    library: PathBuf,
    candidates: Vec<Target>,
    start_orientation: nalgebra::UnitQuaternion<f64>,
    scene: PathBuf,
}

/// What a noise-free recording depends on: the scene, how the session teaches, the FMU's
/// trimming and the target, not the run (seed, policy, model).
#[derive(Debug, Clone, PartialEq)]
struct RecordingKey {
    scene: PathBuf,
    scene_scale: f64,
    teacher: TeacherSettings,
    teacher_avoids_obstacles: bool,
    control_period: f64,
    settle_time: f64,
    trim_speed: f64,
    target: Target,
}

/// The trimmed noise-free recordings simulated so far, shared by every loop of the
/// process: each costs a simulated demonstration, and the report's runs ask for the same
/// targets again and again.
static RECORDINGS: Mutex<Vec<(RecordingKey, Vec<Point3>)>> = Mutex::new(Vec::new());

fn cached_recording(key: &RecordingKey) -> Option<Vec<Point3>> {
    let recordings = RECORDINGS.lock().unwrap_or_else(PoisonError::into_inner);
    recordings
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, recording)| recording.clone())
}

impl MujocoLoop {
    /// The FMU saves its library on a thread of its own, so the file may lag behind the
    /// step that added a demonstration: wait for it in wall-clock time, outside the
    /// simulation, so that the run stays the same whatever the saver's timing. The file
    /// holding every demonstration is read once and returned.
    fn saved_library(&mut self) -> Result<SavedLibrary, MujocoLoopError> {
        let expected = usize::try_from(
            self.session
                .learner()
                .outputs()
                .map_err(SessionError::from)?
                .n_demos,
        )
        .unwrap_or(0);
        let deadline = Instant::now() + LIBRARY_WAIT;
        loop {
            // A file not written yet (or unreadable) counts as nothing saved.
            let read = SavedLibrary::read(&self.library).ok();
            let saved = read.as_ref().map_or(0, SavedLibrary::demonstrations);
            if let Some(library) = read.filter(|_| saved >= expected) {
                return Ok(library);
            }
            if Instant::now() > deadline {
                return Err(MujocoLoopError::LibraryNotSaved {
                    path: self.library.clone(),
                    saved,
                    expected,
                });
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Opens `scene` with the FMU at `fmu`; the FMU saves its library to
    /// `<work_dir>/library-<experiment>-<policy>-seed<seed>-run<run>.json` (removed
    /// first if present), so that every run's library is kept.
    pub fn new(
        scene: &Path,
        fmu: &Path,
        work_dir: &Path,
        request: &LoopRequest,
        base: &SessionConfig,
    ) -> Result<Self, MujocoLoopError> {
        let library = work_dir.join(format!(
            "library-{}-{}-seed{}-run{}.json",
            request.experiment,
            request.policy.slug(),
            request.seed,
            request.run
        ));
        let _ = std::fs::remove_file(&library);
        let mut parameters = base.parameters.clone();
        let values = [
            request.u_trig.to_string(),
            request.policy.fmu_code().to_string(),
            request.seed.to_string(),
            library.display().to_string(),
        ];
        parameters.extend(LOOP_PARAMETERS.map(str::to_owned).into_iter().zip(values));
        parameters.extend(request.model.parameters.iter().cloned());
        let config = SessionConfig {
            seed: request.seed,
            parameters,
            ..base.clone()
        };
        let session = Session::new(scene, fmu, config)?;
        let start_orientation = session.hand_pose().orientation;
        Ok(Self {
            session,
            library,
            candidates: Vec::new(),
            start_orientation,
            scene: scene.to_owned(),
        })
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    pub fn session_mut(&mut self) -> &mut Session {
        &mut self.session
    }

    /// The scene's goal of that name, or a goal at the target's position reached with
    /// the hand's start orientation (free-workspace goals).
    fn goal(&self, target: &Target) -> Goal {
        scene::goal(self.session.goals(), &target.name)
            .cloned()
            .unwrap_or_else(|| Goal {
                name: target.name.clone(),
                pose: Pose::new(Vector3::from(target.position), self.start_orientation),
            })
    }

    /// The FMU's `demo.trim_speed`: how it trims recordings, so the ground truth can be
    /// trimmed the same way.
    fn trim_speed(&mut self) -> Result<f64, MujocoLoopError> {
        Ok(self
            .session
            .learner()
            .fmu()
            .get_real("demo.trim_speed")
            .map_err(SessionError::from)?)
    }

    /// Holds the arm for one control step so that the FMU's outputs are current.
    fn refresh(&mut self) -> Result<LearnerOutputs, SessionError> {
        let hold = self.session.sim().joint_positions();
        self.session.control_step(Some(&hold))
    }
}

/// The scene's goals as report targets.
pub fn scene_targets(session: &Session) -> Vec<Target> {
    session
        .goals()
        .iter()
        .map(|goal| Target {
            name: goal.name.clone(),
            position: point(&goal.pose.position),
        })
        .collect()
}

/// The scene's obstacles as boxes for the figures.
pub fn scene_obstacles(session: &Session) -> Vec<BoxObstacle> {
    scene::obstacles(session.sim())
        .into_iter()
        .map(|aabb| BoxObstacle {
            name: aabb.name,
            center: point(&((aabb.min + aabb.max) / 2.0)),
            half_size: point(&((aabb.max - aabb.min) / 2.0)),
        })
        .collect()
}

fn point(v: &Vector3<f64>) -> Point3 {
    [v.x, v.y, v.z]
}

fn positions(path: &HandPath) -> Vec<Point3> {
    path.poses.iter().map(|p| point(&p.position)).collect()
}

fn execution(
    target: &Target,
    record: &ExecutionRecord,
    period: f64,
    trim_speed: f64,
) -> Result<Execution, MujocoLoopError> {
    let executed = positions(&record.executed);
    let intended = positions(&record.intended);
    let (time_error_m, aligned_error_m) =
        calibration::path_errors(&executed, &intended, period, trim_speed)?;
    Ok(Execution {
        target: target.name.clone(),
        goal: target.position,
        executed,
        intended,
        final_error_m: record.metrics.final_position_error,
        path_deviation_m: record.metrics.path_deviation.max,
        time_error_m,
        aligned_error_m,
        contacts: record
            .metrics
            .contacts
            .iter()
            .map(|c| Contact {
                arm_body: c.arm_body.clone(),
                obstacle: c.obstacle.clone(),
                time_s: c.first_time,
                normal_force_n: c.max_force,
            })
            .collect(),
    })
}

impl ClosedLoop for MujocoLoop {
    type Error = MujocoLoopError;

    fn set_candidates(&mut self, candidates: &[Target]) -> Result<(), MujocoLoopError> {
        let positions: Vec<Vector3<f64>> = candidates
            .iter()
            .map(|t| Vector3::from(t.position))
            .collect();
        self.session
            .learner()
            .set_candidates(&positions)
            .map_err(SessionError::from)?;
        self.candidates = candidates.to_vec();
        Ok(())
    }

    fn ranking(&mut self) -> Result<Ranking, MujocoLoopError> {
        let outputs = self.refresh()?;
        let uncertainty = self
            .session
            .learner()
            .candidate_uncertainties(self.candidates.len())
            .map_err(SessionError::from)?;
        Ok(Ranking {
            uncertainty,
            next_request: usize::try_from(outputs.next_request - 1).ok(),
            all_confident: outputs.all_confident,
        })
    }

    fn teach(&mut self, target: &Target) -> Result<Vec<Point3>, MujocoLoopError> {
        let goal = self.goal(target);
        let record = self.session.teach(&goal)?;
        self.session.return_to_start()?;
        Ok(positions(&record.measured))
    }

    fn attempt(&mut self, target: &Target) -> Result<Attempt, MujocoLoopError> {
        let goal = self.goal(target);
        let record = self.session.attempt(&goal)?;
        // A request leaves the arm where it was; only a movement needs undoing.
        if record.execution.is_some() {
            self.session.return_to_start()?;
        }
        let trim_speed = self.trim_speed()?;
        let period = self.session.config().control_period;
        Ok(Attempt {
            uncertainty: record.uncertainty,
            confident: record.confident,
            generalised: record.execution.as_ref().map(|e| positions(&e.reference)),
            execution: record
                .execution
                .as_ref()
                .map(|e| execution(target, e, period, trim_speed))
                .transpose()?,
        })
    }

    /// Recomputed from the library file the FMU saved, with the FMU's own model code
    /// (the FMI interface exposes u, not the per-step σ that Fig. 4 draws); checked
    /// against the FMU's `candidate_u` for the candidates.
    fn predict(&mut self, targets: &[Target]) -> Result<Vec<Prediction>, MujocoLoopError> {
        let predictions = self.saved_library()?.predictions(targets)?;
        if !self.candidates.is_empty() {
            let ranking = self.ranking()?;
            for (candidate, fmu_u) in self.candidates.iter().zip(&ranking.uncertainty) {
                if let Some((_, prediction)) = targets
                    .iter()
                    .zip(&predictions)
                    .find(|(t, _)| t.position == candidate.position)
                    && (prediction.uncertainty - fmu_u).abs() > PREDICTION_TOLERANCE_M
                {
                    return Err(MujocoLoopError::Disagreement {
                        target: candidate.name.clone(),
                        fmu: *fmu_u,
                        library: prediction.uncertainty,
                    });
                }
            }
        }
        Ok(predictions)
    }

    /// Trimmed with the FMU's own `demo.trim_speed`, so that the ground truth and the
    /// demonstrations share a time base.
    fn intended(&mut self, target: &Target) -> Result<Vec<Point3>, MujocoLoopError> {
        let goal = self.goal(target);
        let path = positions(&self.session.intended_path(&goal)?);
        let period = self.session.config().control_period;
        Ok(calibration::moving_part(&path, period, self.trim_speed()?))
    }

    /// [`Session::noise_free_recording`] trimmed with the FMU's own `demo.trim_speed`,
    /// simulated once per scene, session settings and target in the process.
    fn noise_free_recording(&mut self, target: &Target) -> Result<Vec<Point3>, MujocoLoopError> {
        let config = self.session.config();
        let key = RecordingKey {
            scene: self.scene.clone(),
            scene_scale: config.scene_scale,
            teacher: config.teacher,
            teacher_avoids_obstacles: config.teacher_avoids_obstacles,
            control_period: config.control_period,
            settle_time: config.settle_time,
            trim_speed: self.trim_speed()?,
            target: target.clone(),
        };
        if let Some(recording) = cached_recording(&key) {
            return Ok(recording);
        }
        // Simulated outside the lock: another thread may simulate the same target at the
        // same time and get the same recording; the first one kept serves later requests.
        let goal = self.goal(target);
        let path = positions(&self.session.noise_free_recording(&goal)?);
        let recording = calibration::moving_part(&path, key.control_period, key.trim_speed);
        let mut recordings = RECORDINGS.lock().unwrap_or_else(PoisonError::into_inner);
        if !recordings.iter().any(|(k, _)| *k == key) {
            recordings.push((key, recording.clone()));
        }
        Ok(recording)
    }
}
