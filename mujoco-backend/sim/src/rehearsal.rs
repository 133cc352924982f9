//! The teacher's demonstrations played through MuJoCo's servos without the learner: checks
//! that every goal of a scene is reachable, tracked and collision-free before the scene is
//! used in an experiment (`gpdmp goals`).

use rand::Rng;
use serde::Serialize;

use crate::ik::HandKinematics;
use crate::metrics::MovementMetrics;
use crate::path::HandPath;
use crate::scene::Goal;
use crate::sim::ArmSim;
use crate::teacher::{Teacher, TeacherError};

/// One demonstration played from the scene's start posture.
#[derive(Debug, Clone, Serialize)]
pub struct Rehearsal {
    pub goal: String,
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
    let start = sim.hand_pose();
    let demonstration = teacher.demonstrate(
        &start,
        &sim.joint_positions(),
        goal,
        period,
        kinematics,
        rng,
    )?;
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
