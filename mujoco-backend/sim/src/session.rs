//! The co-simulation loop: MuJoCo and `GpDmp.fmu` coupled as an FMI master would couple them.
//!
//! Every control step (default 100 Hz, i.e. 5 physics steps of the arm's 2 ms timestep):
//! the arm's measured joint positions go to `q_meas`, the FMU makes one `fmi2DoStep` of the
//! control period, and, while the FMU reports `executing`, its `q_ref` becomes the position
//! servos' reference for the next period. While the teacher demonstrates (`teach` high) the
//! servos follow the teacher's joint motion instead, so the FMU records only what it
//! measures; between movements the robot controller brings the arm back to its start
//! posture. 100 Hz keeps the zero-order hold of `q_ref` well below the servos' bandwidth
//! and is the rate of a typical robot's Cartesian interface.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use thiserror::Error;

use gpdmp_fmu::event::Event;

use crate::fmu::{FmuError, Value};
use crate::ik::HandKinematics;
use crate::learner::{GpDmpInstance, LearnerOutputs};
use crate::metrics::MovementMetrics;
use crate::path::HandPath;
use crate::pose::Pose;
use crate::rehearsal::rehearse_intended;
use crate::scene::{self, Goal};
use crate::sim::{ArmContact, ArmSim, JointVector, SimError};
use crate::teacher::{JointDemonstration, Teacher, TeacherError, TeacherSettings, minimum_jerk};

#[derive(Debug, Error)]
pub enum SessionError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Fmu(#[from] FmuError),
    #[error(transparent)]
    Teacher(#[from] TeacherError),
    #[error("the FMU kept `executing` for {0:.1} s, longer than any movement it was given")]
    ExecutionTimeout(f64),
}

/// How a session is run.
#[derive(Debug, Clone)]
pub struct SessionConfig {
    /// Control (communication) period (s): a multiple of the physics timestep.
    pub control_period: f64,
    /// Time (s) the arm is held still after a movement before it is measured, and while
    /// still teaching after a demonstration.
    pub settle_time: f64,
    /// Duration (s) of the final joint blend onto the start posture after the return route.
    pub return_duration: f64,
    /// Seed of the teacher's variability.
    pub seed: u64,
    pub teacher: TeacherSettings,
    /// Whether the teacher steers around the scene's obstacles. A careless teacher (false)
    /// moves straight in, which shows what contacts look like in the records.
    pub teacher_avoids_obstacles: bool,
    /// FMU parameters set at initialisation, as (name, value text).
    pub parameters: Vec<(String, String)>,
    /// The task's size: the scene's objects and goals and the teacher's lengths scaled
    /// about the hand's start by this factor, the arm unchanged (1: the scene as built).
    pub scene_scale: f64,
}

impl Default for SessionConfig {
    fn default() -> Self {
        Self {
            control_period: 0.01,
            settle_time: 0.3,
            return_duration: 0.5,
            seed: 1,
            teacher: TeacherSettings::default(),
            teacher_avoids_obstacles: true,
            parameters: Vec::new(),
            scene_scale: 1.0,
        }
    }
}

/// One demonstration given through MuJoCo.
#[derive(Debug, Clone, Serialize)]
pub struct TeachRecord {
    pub goal: String,
    /// The hand as MuJoCo measured it while `teach` was high.
    #[serde(skip)]
    pub measured: HandPath,
    /// The teacher's demonstration (with its variability) and its noise-free intention.
    #[serde(skip)]
    pub demonstration: JointDemonstration,
    pub metrics: MovementMetrics,
    /// Largest distance (m) between the hand and the teacher's hand path while the servos
    /// followed it (each sample against the pose commanded one control period earlier).
    pub tracking_error_max: f64,
    /// Demonstrations in the FMU's library afterwards.
    pub n_demos: i32,
}

/// What the learner decided for a goal and, if it moved, how the movement went.
#[derive(Debug, Clone, Serialize)]
pub struct AttemptRecord {
    pub goal: String,
    /// The goal position (m).
    pub goal_position: [f64; 3],
    pub uncertainty: f64,
    pub u_trig: f64,
    pub confident: bool,
    pub requested_demo: bool,
    /// The FMU found no joint posture for the goal pose (its `goal_out_of_reach` event)
    /// and held the arm.
    pub out_of_reach: bool,
    pub execution: Option<ExecutionRecord>,
}

/// An executed movement.
#[derive(Debug, Clone, Serialize)]
pub struct ExecutionRecord {
    #[serde(skip)]
    pub executed: HandPath,
    /// The FMU's Cartesian reference during the movement.
    #[serde(skip)]
    pub reference: HandPath,
    #[serde(skip)]
    pub intended: HandPath,
    pub metrics: MovementMetrics,
    pub max_ik_residual: f64,
}

/// A scene, its teacher and the learner FMU, coupled.
pub struct Session {
    sim: ArmSim,
    learner: GpDmpInstance,
    teacher: Teacher,
    kinematics: HandKinematics,
    rng: ChaCha8Rng,
    goals: Vec<Goal>,
    config: SessionConfig,
    time: f64,
    /// Contacts since the current movement began.
    contacts: Vec<ArmContact>,
}

impl Session {
    pub fn new(scene: &Path, fmu: &Path, config: SessionConfig) -> Result<Self, SessionError> {
        let sim = ArmSim::load_scaled(scene, config.scene_scale)?;
        let obstacles = if config.teacher_avoids_obstacles {
            scene::obstacles(&sim)
        } else {
            Vec::new()
        };
        let home_z = sim.hand_pose().position.z;
        let teacher = Teacher::new(obstacles, config.teacher.scaled(config.scene_scale, home_z));
        let start = sim.layout().start_posture(sim.model());
        let kinematics = HandKinematics::new(sim.model_handle(), sim.layout().clone(), start);
        let goals = scene::goals(&sim);
        let substeps = (config.control_period / sim.timestep()).round().max(1.0) as usize;
        let mut config = config;
        config.control_period = substeps as f64 * sim.timestep();
        let learner = GpDmpInstance::load(fmu, "gpdmp-host", &config.parameters, 0.0)?;
        Ok(Self {
            sim,
            learner,
            teacher,
            kinematics,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            goals,
            config,
            time: 0.0,
            contacts: Vec::new(),
        })
    }

    pub fn goals(&self) -> &[Goal] {
        &self.goals
    }

    pub fn sim(&self) -> &ArmSim {
        &self.sim
    }

    pub fn sim_mut(&mut self) -> &mut ArmSim {
        &mut self.sim
    }

    pub fn learner(&mut self) -> &mut GpDmpInstance {
        &mut self.learner
    }

    pub fn teacher(&self) -> &Teacher {
        &self.teacher
    }

    pub fn config(&self) -> &SessionConfig {
        &self.config
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The teacher's noise-free path from the start posture to `goal`: the ground truth.
    pub fn intended_path(&mut self, goal: &Goal) -> Result<HandPath, SessionError> {
        let start = self.kinematics.forward(&self.start_posture());
        Ok(self
            .teacher
            .intended_path(&start, goal, self.config.control_period)?)
    }

    /// What the learner records of the teacher's noise-free demonstration of `goal`: its
    /// intended motion played through the servos from the start posture and held for the
    /// settle time, as [`Session::teach`] plays a demonstration. Recordings, not the
    /// intended path, are what the learner is trained on and predicts: how the arm follows
    /// the teacher is in every one of them. Played on a copy of the arm with kinematics of
    /// its own, so the session (arm, learner, the teacher's random stream) is untouched.
    pub fn noise_free_recording(&self, goal: &Goal) -> Result<HandPath, SessionError> {
        let mut sim = self.sim.clone();
        let mut kinematics = HandKinematics::new(
            sim.model_handle(),
            sim.layout().clone(),
            self.start_posture(),
        );
        let mut recording = rehearse_intended(
            &mut sim,
            &self.teacher,
            &mut kinematics,
            goal,
            self.config.control_period,
            self.config.settle_time,
        )?
        .measured;
        // The learner records the hand at each step while `teach` is high, before that
        // step's period is simulated: the pose after the last period is not recorded.
        recording.times.pop();
        recording.poses.pop();
        Ok(recording)
    }

    fn start_posture(&self) -> JointVector {
        self.sim.layout().start_posture(self.sim.model())
    }

    /// One control step. `command` overrides the servo reference (teacher, return motion);
    /// otherwise the FMU's `q_ref` drives the servos while it is executing.
    pub fn control_step(
        &mut self,
        command: Option<&JointVector>,
    ) -> Result<LearnerOutputs, SessionError> {
        self.learner
            .set_measured_joints(&self.sim.joint_positions())?;
        let h = self.config.control_period;
        self.learner.do_step(self.time, h)?;
        let outputs = self.learner.outputs()?;
        match command {
            Some(q) => self.sim.set_servo_targets(q),
            None if outputs.executing => self.sim.set_servo_targets(&outputs.q_ref),
            None => {}
        }
        let substeps = (h / self.sim.timestep()).round() as usize;
        for _ in 0..substeps {
            self.sim.step(&mut self.contacts);
        }
        self.time += substeps as f64 * self.sim.timestep();
        Ok(outputs)
    }

    fn hold(&mut self, seconds: f64, command: Option<&JointVector>) -> Result<(), SessionError> {
        let steps = (seconds / self.config.control_period).round() as usize;
        for _ in 0..steps {
            self.control_step(command)?;
        }
        Ok(())
    }

    /// Brings the arm back to its start posture the way it came: along the teacher's
    /// obstacle-aware route to the start pose (a joint-space move could sweep the hand
    /// through the table), then a short minimum-jerk joint blend onto the exact posture.
    pub fn return_to_start(&mut self) -> Result<(), SessionError> {
        let to = self.start_posture();
        let home = Goal {
            name: "start".into(),
            pose: self.kinematics.forward(&to),
        };
        let route = self.teacher.intended_motion(
            &self.sim.hand_pose(),
            &self.sim.joint_positions(),
            &home,
            self.config.control_period,
            &mut self.kinematics,
        );
        // Already at the start, or no route: the blend alone moves the arm.
        if let Ok(route) = route {
            for q in &route.joints {
                self.control_step(Some(q))?;
            }
        }
        let from = self.sim.joint_positions();
        let steps = (self.config.return_duration / self.config.control_period).ceil() as usize;
        for k in 1..=steps {
            let s = minimum_jerk(k as f64 / steps as f64);
            let q: JointVector = std::array::from_fn(|i| from[i] + (to[i] - from[i]) * s);
            self.control_step(Some(&q))?;
        }
        self.hold(self.config.settle_time, Some(&to))
    }

    /// The teacher demonstrates `goal` from the arm's current posture while `teach` is high;
    /// the falling edge adds the demonstration to the FMU's library.
    pub fn teach(&mut self, goal: &Goal) -> Result<TeachRecord, SessionError> {
        let start = self.sim.hand_pose();
        let demonstration = self.teacher.demonstrate(
            &start,
            &self.sim.joint_positions(),
            goal,
            self.config.control_period,
            &mut self.kinematics,
            &mut self.rng,
        )?;
        let intended = self
            .teacher
            .intended_path(&start, goal, self.config.control_period)?;
        self.learner.set_goal(&goal.pose)?;
        self.learner.set_teach(true)?;
        self.contacts.clear();
        let mut measured = HandPath::default();
        measured.push(self.time, start);
        for q in &demonstration.joints {
            self.control_step(Some(q))?;
            measured.push(self.time, self.sim.hand_pose());
        }
        let last = *demonstration
            .joints
            .last()
            .expect("a demonstration has samples");
        let settle_steps = (self.config.settle_time / self.config.control_period).round() as usize;
        for _ in 0..settle_steps {
            self.control_step(Some(&last))?;
            measured.push(self.time, self.sim.hand_pose());
        }
        self.learner.set_teach(false)?;
        let outputs = self.control_step(Some(&last))?;
        let metrics =
            MovementMetrics::measure(&self.sim, &goal.pose, &measured, &intended, &self.contacts);
        // measured[k + 1] is the hand after the step that commanded demonstration sample k.
        let tracking_error_max = demonstration
            .hand
            .positions()
            .zip(measured.positions().skip(1))
            .map(|(commanded, reached)| (commanded - reached).norm())
            .fold(0.0, f64::max);
        Ok(TeachRecord {
            goal: goal.name.clone(),
            measured,
            demonstration,
            metrics,
            tracking_error_max,
            n_demos: outputs.n_demos,
        })
    }

    /// Raises `execute` for `goal` (Algorithm 1): the FMU either reaches it, which is run to
    /// the end and measured, or raises `request_demo`.
    pub fn attempt(&mut self, goal: &Goal) -> Result<AttemptRecord, SessionError> {
        let start = self.sim.hand_pose();
        let intended = self
            .teacher
            .intended_path(&start, goal, self.config.control_period)?;
        let hold = self.sim.joint_positions();
        self.learner.set_goal(&goal.pose)?;
        self.learner.set_execute(true)?;
        self.contacts.clear();
        let events_before = self.learner.outputs()?.event_count;
        let first = self.control_step(Some(&hold))?;
        self.learner.set_execute(false)?;
        let u_trig = self.learner.fmu().get_real("u_trig")?;
        // A goal its IK cannot reach is an event of the step, and the FMU holds the arm:
        // an outcome to record, not a failure of the session.
        let out_of_reach =
            first.event_count != events_before && first.event == Event::GoalOutOfReach.code();
        let mut record = AttemptRecord {
            goal: goal.name.clone(),
            goal_position: goal.pose.position.into(),
            uncertainty: first.uncertainty,
            u_trig,
            confident: first.confident,
            requested_demo: first.request_demo,
            out_of_reach,
            execution: None,
        };
        if !first.executing {
            // One step with `execute` low, so the next attempt is a rising edge again.
            self.control_step(Some(&hold))?;
            return Ok(record);
        }
        let mut executed = HandPath::default();
        let mut reference = HandPath::default();
        executed.push(self.time, self.sim.hand_pose());
        let mut max_ik_residual = first.ik_residual;
        let limit = self.limit_of_execution();
        let began = self.time;
        let mut outputs = first;
        while outputs.executing {
            if self.time - began > limit {
                return Err(SessionError::ExecutionTimeout(self.time - began));
            }
            if let Some(x) = outputs.x_ref {
                reference.push(self.time, x);
            }
            outputs = self.control_step(None)?;
            executed.push(self.time, self.sim.hand_pose());
            max_ik_residual = max_ik_residual.max(outputs.ik_residual);
        }
        // Hold the final reference while the servos settle.
        let last = outputs.q_ref;
        let settle_steps = (self.config.settle_time / self.config.control_period).round() as usize;
        for _ in 0..settle_steps {
            self.control_step(Some(&last))?;
            executed.push(self.time, self.sim.hand_pose());
        }
        let metrics =
            MovementMetrics::measure(&self.sim, &goal.pose, &executed, &intended, &self.contacts);
        record.execution = Some(ExecutionRecord {
            executed,
            reference,
            intended,
            metrics,
            max_ik_residual,
        });
        Ok(record)
    }

    /// Longest an execution may take: a generous multiple of the movement duration.
    fn limit_of_execution(&mut self) -> f64 {
        let duration = self
            .learner
            .fmu()
            .get_real("duration")
            .unwrap_or(self.teacher.settings().duration);
        3.0 * duration + 5.0
    }

    /// The learner's view of `goal` without moving: the goal is set and one step is made
    /// with the arm held (`execute` low), so `uncertainty`, `confident`, `candidate_u` and
    /// `next_request` are those of the current library.
    pub fn evaluate(&mut self, goal: &Goal) -> Result<LearnerOutputs, SessionError> {
        let hold = self.sim.joint_positions();
        self.learner.set_goal(&goal.pose)?;
        self.control_step(Some(&hold))
    }

    /// Sets a tunable FMU parameter between movements.
    pub fn set_parameter(&mut self, name: &str, value: &Value) -> Result<(), SessionError> {
        Ok(self.learner.set_parameter(name, value)?)
    }

    /// The hand's current pose.
    pub fn hand_pose(&self) -> Pose {
        self.sim.hand_pose()
    }

    pub fn finish(mut self) -> Result<(), SessionError> {
        Ok(self.learner.terminate()?)
    }
}
