//! E3's goals as a person would give them: drawn in a [`GoalRegion`] and kept only
//! when the simulated teacher can demonstrate them in MuJoCo.

use anyhow::{Context, Result, bail};
use gpdmp_experiments::goal_region::GoalRegion;
use gpdmp_experiments::report::data::{Point3, Target};
use gpdmp_sim::ik::HandKinematics;
use gpdmp_sim::pose::Pose;
use gpdmp_sim::rehearsal::rehearse;
use gpdmp_sim::scene::{self, Goal};
use gpdmp_sim::session::SessionConfig;
use gpdmp_sim::sim::ArmSim;
use gpdmp_sim::teacher::Teacher;
use rand_chacha::ChaCha8Rng;

/// Final hand error (m) under which a rehearsed demonstration counts as reaching.
const REHEARSAL_TOLERANCE_M: f64 = 0.005;
/// Goals drawn per goal kept, at most, before the box is called unreachable.
const DRAWS_PER_GOAL: usize = 60;
/// Rehearsals a goal must pass before it is used.
const REHEARSALS: usize = 5;

/// `count` goals drawn in `region` of the free scene that the teacher can
/// demonstrate: each is rehearsed through MuJoCo first (as a person would only point
/// at places they can guide the arm to); unreachable draws are discarded. With a
/// task scale s ≠ 1 (`session.scene_scale`) each draw is scaled about the hand's start
/// before it is rehearsed, so the goals are the unscaled task's, scaled.
pub fn demonstrable_goals(
    prefix: &str,
    count: usize,
    region: GoalRegion,
    rng: &mut ChaCha8Rng,
    session: &SessionConfig,
) -> Result<Vec<Target>> {
    let scale = session.scene_scale;
    let period = session.control_period;
    let mut sim =
        ArmSim::load_scaled(&scene::scene_path("free"), scale).context("loading the free scene")?;
    let start = sim.layout().start_posture(sim.model());
    let mut kinematics = HandKinematics::new(sim.model_handle(), sim.layout().clone(), start);
    sim.reset();
    let hand = sim.hand_pose();
    let teacher = Teacher::new(
        scene::obstacles(&sim),
        session.teacher.scaled(scale, hand.position.z),
    );
    let (orientation, home): (_, Point3) = (hand.orientation, hand.position.into());
    let mut goals = Vec::new();
    for _ in 0..count * DRAWS_PER_GOAL {
        if goals.len() == count {
            return Ok(goals);
        }
        let Some(drawn) = region.draw(rng, &home, &goals) else {
            break;
        };
        // Scaling about the start keeps a draw's direction, so the spread test holds.
        let position: Point3 = std::array::from_fn(|a| home[a] + scale * (drawn[a] - home[a]));
        let goal = Goal {
            name: format!("{prefix} {}", goals.len() + 1),
            pose: Pose::new(nalgebra::Vector3::from(position), orientation),
        };
        // Several rehearsals, each with its own random variation: a goal at the edge of
        // reach that only some variations get to would fail the real demonstration.
        let reached = (0..REHEARSALS).all(|_| {
            rehearse(&mut sim, &teacher, &mut kinematics, &goal, period, 0.3, rng)
                .is_ok_and(|r| r.metrics.final_position_error < REHEARSAL_TOLERANCE_M)
        });
        if reached {
            goals.push(Target {
                name: goal.name,
                position,
            });
        }
    }
    if goals.len() == count {
        return Ok(goals);
    }
    bail!(
        "only {} of {count} {prefix} goals in {region:?} could be demonstrated",
        goals.len()
    )
}
