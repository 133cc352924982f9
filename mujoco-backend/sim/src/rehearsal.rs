//! The teacher's demonstrations played through MuJoCo's servos without the learner: checks
//! that every goal of a scene is reachable, tracked and collision-free before the scene is
//! used in an experiment (`gpdmp goals`), and the noise-free demonstration's recording that
//! the report compares the learner's predictions with.

use rand::Rng;
use serde::Serialize;

use crate::ik::HandKinematics;
use crate::metrics::MovementMetrics;
use crate::path::HandPath;
use crate::scene::Goal;
use crate::sim::ArmSim;
use crate::teacher::{JointDemonstration, Teacher, TeacherError};

/// One demonstration played from the scene's start posture.
#[derive(Debug, Clone, Serialize)]
pub struct Rehearsal {
    pub goal: String,
    /// The hand after reset, then after every control period.
    #[serde(skip)]
    pub measured: HandPath,
    pub metrics: MovementMetrics,
}

/// Resets the arm to its start posture, demonstrates `goal` and holds it for `settle` s.
pub fn rehearse(
    sim: &mut ArmSim,
    teacher: &Teacher,
    kinematics: &mut HandKinematics,
    goal: &Goal,
    period: f64,
    settle: f64,
    rng: &mut impl Rng,
) -> Result<Rehearsal, TeacherError> {
    sim.reset();
    let demonstration = teacher.demonstrate(
        &sim.hand_pose(),
        &sim.joint_positions(),
        goal,
        period,
        kinematics,
        rng,
    )?;
    play(sim, teacher, goal, &demonstration, period, settle)
}

/// As [`rehearse`], with the teacher's noise-free motion (no bow, nominal duration: the
/// joints of its intended path, [`Teacher::intended_motion_as_followed`]) instead of a
/// varied demonstration.
pub fn rehearse_intended(
    sim: &mut ArmSim,
    teacher: &Teacher,
    kinematics: &mut HandKinematics,
    goal: &Goal,
    period: f64,
    settle: f64,
) -> Result<Rehearsal, TeacherError> {
    sim.reset();
    let motion = teacher.intended_motion_as_followed(
        &sim.hand_pose(),
        &sim.joint_positions(),
        goal,
        period,
        kinematics,
    )?;
    play(sim, teacher, goal, &motion, period, settle)
}

/// Sends `demonstration`'s joints to the servos of the arm at its start posture, one per
/// `period`, then holds the last for `settle` s, measuring the hand after every period.
fn play(
    sim: &mut ArmSim,
    teacher: &Teacher,
    goal: &Goal,
    demonstration: &JointDemonstration,
    period: f64,
    settle: f64,
) -> Result<Rehearsal, TeacherError> {
    let start = sim.hand_pose();
    let intended = teacher.intended_path(&start, goal, period)?;
    let substeps = (period / sim.timestep()).round().max(1.0) as usize;
    let mut contacts = Vec::new();
    let mut measured = HandPath::default();
    measured.push(sim.time(), start);
    let last = *demonstration
        .joints
        .last()
        .expect("a demonstration has samples");
    let settle_steps = (settle / period).round() as usize;
    let commands = demonstration
        .joints
        .iter()
        .chain(std::iter::repeat_n(&last, settle_steps));
    for q in commands {
        sim.set_servo_targets(q);
        for _ in 0..substeps {
            sim.step(&mut contacts);
        }
        measured.push(sim.time(), sim.hand_pose());
    }
    let metrics = MovementMetrics::measure(sim, &goal.pose, &measured, &intended, &contacts);
    Ok(Rehearsal {
        goal: goal.name.clone(),
        measured,
        metrics,
    })
}
