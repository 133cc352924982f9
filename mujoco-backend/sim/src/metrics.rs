//! What each executed (or demonstrated) movement is measured by: final hand error against
//! the goal, contacts between arm and obstacles, and the distance of the executed hand path
//! from the teacher's intended one.

use serde::Serialize;

use crate::path::HandPath;
use crate::pose::Pose;
use crate::sim::{ArmContact, ArmSim};

/// Samples compared between an executed and an intended path (the learner's N).
pub const COMPARISON_SAMPLES: usize = 100;

/// All contacts between one arm body and one obstacle geom during a movement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactSummary {
    pub arm_body: String,
    pub obstacle: String,
    /// Simulated time (s) of the first and last contact.
    pub first_time: f64,
    pub last_time: f64,
    /// Physics steps with this contact.
    pub steps: usize,
    /// Largest normal force (N) and penetration (m).
    pub max_force: f64,
    pub max_penetration: f64,
}

/// Groups per-step contacts by (arm body, obstacle geom), in order of first contact.
pub fn summarize_contacts(sim: &ArmSim, contacts: &[ArmContact]) -> Vec<ContactSummary> {
    let mut groups: Vec<((usize, usize), ContactSummary)> = Vec::new();
    for c in contacts {
        let key = (c.arm_body, c.other_geom);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, s)) => {
                // Contacts arrive in time order; several points of a pair in one step are one.
                if c.time != s.last_time {
                    s.steps += 1;
                }
                s.last_time = c.time;
                s.max_force = s.max_force.max(c.normal_force);
                s.max_penetration = s.max_penetration.max(c.penetration);
            }
            None => groups.push((
                key,
                ContactSummary {
                    arm_body: sim.body_name(c.arm_body),
                    obstacle: sim.geom_name(c.other_geom),
                    first_time: c.time,
                    last_time: c.time,
                    steps: 1,
                    max_force: c.normal_force,
                    max_penetration: c.penetration,
                },
            )),
        }
    }
    groups.into_iter().map(|(_, s)| s).collect()
}

/// Distance of an executed path from an intended one, both resampled uniformly in
/// normalised time (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PathDeviation {
    pub mean: f64,
    pub max: f64,
}

pub fn path_deviation(executed: &HandPath, intended: &HandPath) -> PathDeviation {
    let a = executed.resample_positions(COMPARISON_SAMPLES);
    let b = intended.resample_positions(COMPARISON_SAMPLES);
    let distances: Vec<f64> = a.iter().zip(&b).map(|(p, q)| (p - q).norm()).collect();
    let n = distances.len().max(1) as f64;
    PathDeviation {
        mean: distances.iter().sum::<f64>() / n,
        max: distances.iter().copied().fold(0.0, f64::max),
    }
}

/// The measurements of one movement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MovementMetrics {
    /// Hand position error (m) and orientation error (rad) against the goal, after settling.
    pub final_position_error: f64,
    pub final_orientation_error: f64,
    pub path_deviation: PathDeviation,
    pub contacts: Vec<ContactSummary>,
}

impl MovementMetrics {
    pub fn measure(
        sim: &ArmSim,
        goal: &Pose,
        executed: &HandPath,
        intended: &HandPath,
        contacts: &[ArmContact],
    ) -> Self {
        let end = executed
            .poses
            .last()
            .copied()
            .unwrap_or_else(|| sim.hand_pose());
        Self {
            final_position_error: (end.position - goal.position).norm(),
            final_orientation_error: end.orientation.angle_to(&goal.orientation),
            path_deviation: path_deviation(executed, intended),
            contacts: summarize_contacts(sim, contacts),
        }
    }

    pub fn in_contact(&self) -> bool {
        !self.contacts.is_empty()
    }
}
