//! The simulated human teacher: for a goal it produces a human-like, collision-free
//! demonstration of reaching it, as a person moving the arm kinesthetically would.
//!
//! - Shape: a shortest path from the hand to an approach point in front of the goal
//!   (along the goal orientation's tool axis) through a visibility graph over the corners of
//!   the scene's obstacles inflated by a clearance, so the path lifts over a toolbox rim or
//!   goes around a table when it has to; then straight in to the goal.
//! - Smoothness: the polyline, densely resampled, is the control polygon of a clamped cubic
//!   B-spline (C² and within a few mm of the polyline), timed by the minimum-jerk profile
//!   s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ over its arc length (Flash and Hogan 1985), the bell-shaped
//!   speed of human reaching.
//! - Orientation: slerp from the start to the goal orientation, finished at the approach
//!   point; when the arm cannot follow any variation of that, the teacher turns the hand
//!   late, from half way along the route to the goal itself ([`LATE_TURN_START`]).
//! - Variability: a seeded random sideways bow (zero at both ends) and duration.
//! - Style: [`TeacherSettings::second_style`] lifts the hand over the route and keeps
//!   more clearance, for evaluating on paths of another shape.
//!
//! The same construction without the random terms is the teacher's intended path, the
//! ground truth against which executed movements are measured.

use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, RngExt};
use thiserror::Error;

use crate::ik::HandKinematics;
use crate::path::HandPath;
use crate::pose::Pose;
use crate::scene::{Aabb, Goal};
use crate::sim::JointVector;

/// How often the teacher tries a demonstration the arm cannot follow before giving up
/// (per orientation schedule).
pub const DEMONSTRATION_ATTEMPTS: usize = 5;

/// Where along the route to the approach point (as a fraction of its arc length) a
/// teacher who could not demonstrate with the hand turning all the way begins to turn
/// it; the late turn then lasts until the goal, through the final approach. Near the
/// start of a task scaled down about the hand's start, the goal's orientation can need
/// the elbow beyond its limit while the hand is still close to the base (docs/design.md
/// §4): a person would turn the wrist once the arm is further out, and keep turning it
/// on the way in. A late turn that must be done by the approach point is too quick for
/// the servos (10 cm off the path at half the table scene's size) or still beyond the
/// elbow. The hand's positions are the same either way; the learner records only those.
pub const LATE_TURN_START: f64 = 0.5;

/// How far (m) the hand may be off the teacher's plan on the way: a centimetre is still a
/// fine demonstration (the FMU records what the arm measures, a person's hand wavers as
/// much); its end must be at the goal. 5 mm refused goals at the edge of reach that
/// rehearsals had just reached, from a slightly different seed posture.
const WAVER: f64 = 1e-2;

#[derive(Debug, Error)]
pub enum TeacherError {
    #[error("no collision-free path to goal `{goal}` around the scene's obstacles")]
    NoPath { goal: String },
    #[error(
        "the arm cannot follow the demonstration to `{goal}`: IK error {error_m:.4} m and {orientation_error_rad:.3} rad at t = {time:.2} s{}; {}",
        limits_text(joints_at_limit),
        goal_text(*goal_error_m)
    )]
    Unreachable {
        goal: String,
        time: f64,
        error_m: f64,
        orientation_error_rad: f64,
        /// Joints (1-based) at a limit in the IK's closest solution.
        joints_at_limit: Vec<usize>,
        /// The IK's position error (m) at the goal pose itself, from that solution.
        goal_error_m: f64,
    },
}

/// How the teacher moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeacherSettings {
    /// Distance (m) kept between the hand and obstacles' bounding boxes.
    pub clearance: f64,
    /// Length (m) of the straight final approach along the goal's tool axis.
    pub approach_distance: f64,
    /// Lowest hand height (m) above the floor.
    pub floor_clearance: f64,
    /// Duration (s) of a demonstration.
    pub duration: f64,
    /// Standard deviation (m) of the sideways bow of a demonstration.
    pub bow_std: f64,
    /// Relative standard deviation of a demonstration's duration.
    pub duration_jitter: f64,
    /// Height (m) of a vertical arc added to the route up to the approach point (zero
    /// at both of its ends): a teacher who lifts the hand higher than the obstacles
    /// require.
    pub lift: f64,
}

impl Default for TeacherSettings {
    fn default() -> Self {
        Self {
            clearance: 0.07,
            approach_distance: 0.10,
            floor_clearance: 0.06,
            duration: 4.0,
            bow_std: 0.015,
            duration_jitter: 0.05,
            lift: 0.0,
        }
    }
}

impl TeacherSettings {
    /// The second teacher style, used only to evaluate (docs/design.md §4): more
    /// clearance, a shorter final approach, a 4 cm lift over the route, a wider bow
    /// and more varied durations. No setting of the learner was chosen on it.
    pub fn second_style() -> Self {
        Self {
            clearance: 0.09,
            approach_distance: 0.07,
            lift: 0.04,
            bow_std: 0.025,
            duration_jitter: 0.08,
            ..Self::default()
        }
    }

    /// The same teacher for the task scaled by `s` about a start at height `home_z`:
    /// every length scales (the lowest hand height as a height about the start), the
    /// timing stays.
    pub fn scaled(self, s: f64, home_z: f64) -> Self {
        Self {
            clearance: self.clearance * s,
            approach_distance: self.approach_distance * s,
            floor_clearance: home_z + s * (self.floor_clearance - home_z),
            bow_std: self.bow_std * s,
            lift: self.lift * s,
            ..self
        }
    }
}

/// The IK's position tolerance (m) at a demonstration's end, the goal.
pub const GOAL_TOLERANCE: f64 = 1e-3;

fn goal_text(goal_error_m: f64) -> String {
    if goal_error_m > GOAL_TOLERANCE {
        format!("the goal pose itself is out of the arm's reach (IK error {goal_error_m:.4} m)")
    } else {
        "the goal pose itself is reachable".to_owned()
    }
}

fn limits_text(joints: &[usize]) -> String {
    match joints {
        [] => String::new(),
        [joint] => format!(", joint {joint} at its limit"),
        _ => format!(
            ", joints {} at their limits",
            joints
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A demonstration as joint motion for the servos, and the hand path it is meant to produce.
#[derive(Debug, Clone)]
pub struct JointDemonstration {
    pub goal: String,
    /// Joint references, one per control period.
    pub joints: Vec<JointVector>,
    /// The Cartesian path the joints were solved for, at the same instants.
    pub hand: HandPath,
}

/// The simulated human teacher of one scene.
pub struct Teacher {
    obstacles: Vec<Aabb>,
    settings: TeacherSettings,
}

/// Random variations of one demonstration, and when the hand turns.
#[derive(Debug, Clone, Copy, Default)]
struct Variation {
    bow: Vector3<f64>,
    duration_scale: f64,
    /// 0: the turn lasts from the start to the approach point; otherwise it begins at
    /// this fraction of the route to the approach point and lasts until the goal
    /// ([`LATE_TURN_START`]).
    turn_start: f64,
}

impl Variation {
    /// None: no bow, the nominal duration, the usual turn (the intended path).
    fn noise_free() -> Self {
        Self {
            duration_scale: 1.0,
            ..Self::default()
        }
    }
}

impl Teacher {
    pub fn new(obstacles: Vec<Aabb>, settings: TeacherSettings) -> Self {
        Self {
            obstacles: obstacles
                .iter()
                .map(|o| o.inflated(settings.clearance))
                .collect(),
            settings,
        }
    }

    pub fn settings(&self) -> &TeacherSettings {
        &self.settings
    }

    /// The noise-free hand path from `start` to `goal`, sampled every `period` s.
    pub fn intended_path(
        &self,
        start: &Pose,
        goal: &Goal,
        period: f64,
    ) -> Result<HandPath, TeacherError> {
        let variation = Variation::noise_free();
        self.path(start, goal, period, variation)
    }

    /// One human-like demonstration from `start` to `goal`, turned into joint references
    /// (seeded at `q_start`, the arm's current joints) every `period` s.
    ///
    /// Like a person guiding the arm, the teacher tries again with a fresh variation when
    /// the arm cannot follow an attempt (a random bow can push the hand against a joint
    /// limit near the workspace's edge), up to [`DEMONSTRATION_ATTEMPTS`] times; if none
    /// could be followed and the hand has to turn, as many times more turning it late
    /// ([`LATE_TURN_START`]). A goal the first schedule reaches is demonstrated exactly
    /// as without the second.
    pub fn demonstrate(
        &self,
        start: &Pose,
        q_start: &JointVector,
        goal: &Goal,
        period: f64,
        kinematics: &mut HandKinematics,
        rng: &mut impl Rng,
    ) -> Result<JointDemonstration, TeacherError> {
        let direction = (goal.pose.position - start.position).normalize();
        let mut last = None;
        for &turn_start in turn_schedules(start, goal, kinematics) {
            for _ in 0..DEMONSTRATION_ATTEMPTS {
                let random = Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng));
                // Sideways only: a bow along the direction of motion would just retime the path.
                let bow = (random - direction * random.dot(&direction)) * self.settings.bow_std;
                let duration_scale = (1.0 + self.settings.duration_jitter * gaussian(rng)).max(0.5);
                let variation = Variation {
                    bow,
                    duration_scale,
                    turn_start,
                };
                match self.joint_motion(start, q_start, goal, period, kinematics, variation, WAVER)
                {
                    Err(error @ TeacherError::Unreachable { .. }) => last = Some(error),
                    result => return result,
                }
            }
        }
        Err(last.expect("at least one attempt was made"))
    }

    /// The intended (noise-free) path as joint references, e.g. for the robot's return to
    /// its start posture along an obstacle-free route.
    pub fn intended_motion(
        &self,
        start: &Pose,
        q_start: &JointVector,
        goal: &Goal,
        period: f64,
        kinematics: &mut HandKinematics,
    ) -> Result<JointDemonstration, TeacherError> {
        let variation = Variation::noise_free();
        self.joint_motion(start, q_start, goal, period, kinematics, variation, WAVER)
    }

    /// [`Teacher::intended_motion`] as the arm can follow it: where the arm cannot reach
    /// the intended pose on the way within a demonstration's tolerance, the teacher
    /// turns the hand late as [`Teacher::demonstrate`] does, and if the arm cannot
    /// follow that either, the closest posture the IK finds on the usual path stands in
    /// (a person guiding the arm along the path gets it as close as it goes); the end
    /// must still be at the goal.
    pub fn intended_motion_as_followed(
        &self,
        start: &Pose,
        q_start: &JointVector,
        goal: &Goal,
        period: f64,
        kinematics: &mut HandKinematics,
    ) -> Result<JointDemonstration, TeacherError> {
        for &turn_start in turn_schedules(start, goal, kinematics) {
            let variation = Variation {
                turn_start,
                ..Variation::noise_free()
            };
            match self.joint_motion(start, q_start, goal, period, kinematics, variation, WAVER) {
                Err(TeacherError::Unreachable { .. }) => {}
                result => return result,
            }
        }
        let usual = Variation::noise_free();
        self.joint_motion(
            start,
            q_start,
            goal,
            period,
            kinematics,
            usual,
            f64::INFINITY,
        )
    }

    /// The path for `variation`, solved into joint references seeded at `q_start`; a pose
    /// on the way may be up to `on_the_way` (m) off, the last 1 mm.
    #[allow(clippy::too_many_arguments)]
    fn joint_motion(
        &self,
        start: &Pose,
        q_start: &JointVector,
        goal: &Goal,
        period: f64,
        kinematics: &mut HandKinematics,
        variation: Variation,
        on_the_way: f64,
    ) -> Result<JointDemonstration, TeacherError> {
        let hand = self.path(start, goal, period, variation)?;
        let mut joints = Vec::with_capacity(hand.len());
        let mut seed = *q_start;
        let last = hand.len() - 1;
        for (k, (time, pose)) in hand.times.iter().zip(&hand.poses).enumerate() {
            let solution = kinematics.solve(pose, &seed);
            let tolerance = if k == last {
                GOAL_TOLERANCE
            } else {
                on_the_way
            };
            if solution.position_error > tolerance {
                return Err(TeacherError::Unreachable {
                    goal: goal.name.clone(),
                    time: *time,
                    error_m: solution.position_error,
                    orientation_error_rad: solution.orientation_error,
                    joints_at_limit: kinematics.joints_at_limit(&solution.q),
                    goal_error_m: kinematics.solve(&goal.pose, &solution.q).position_error,
                });
            }
            seed = solution.q;
            joints.push(solution.q);
        }
        Ok(JointDemonstration {
            goal: goal.name.clone(),
            joints,
            hand,
        })
    }

    fn path(
        &self,
        start: &Pose,
        goal: &Goal,
        period: f64,
        variation: Variation,
    ) -> Result<HandPath, TeacherError> {
        let approach =
            goal.pose.position - goal.pose.approach_axis() * self.settings.approach_distance;
        let mut polyline = self
            .shortest_route(&start.position, &approach)
            .ok_or_else(|| TeacherError::NoPath {
                goal: goal.name.clone(),
            })?;
        polyline.push(goal.pose.position);
        let curve = SmoothCurve::through(&polyline);
        let approach_fraction = curve.fraction_at_vertex_near(&approach);
        let duration = self.settings.duration * variation.duration_scale;
        let steps = (duration / period).ceil().max(1.0) as usize;
        let mut path = HandPath::default();
        for k in 0..=steps {
            let tau = k as f64 / steps as f64;
            let s = minimum_jerk(tau);
            let bow = variation.bow * (std::f64::consts::PI * s).sin();
            let lift = self.settings.lift
                * (std::f64::consts::PI * (s / approach_fraction).min(1.0)).sin();
            let position = curve.at_fraction(s) + bow + Vector3::z() * lift;
            let turn = if variation.turn_start > 0.0 {
                let begin = variation.turn_start * approach_fraction;
                smootherstep(((s - begin) / (1.0 - begin)).clamp(0.0, 1.0))
            } else {
                smootherstep((s / approach_fraction).min(1.0))
            };
            let orientation = slerp(&start.orientation, &goal.pose.orientation, turn);
            path.push(tau * duration, Pose::new(position, orientation));
        }
        Ok(path)
    }

    /// Shortest polyline from `a` to `b` that keeps the clearance from every obstacle: Dijkstra
    /// on the visibility graph of the inflated boxes' corners. A box that already contains an
    /// end point (a goal next to its object, a start close to a table) is ignored for the
    /// edges leaving that point.
    fn shortest_route(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> Option<Vec<Vector3<f64>>> {
        let outside = 1e-3;
        let mut candidates: Vec<Vector3<f64>> = self
            .obstacles
            .iter()
            .flat_map(|o| o.inflated(outside).corners())
            .collect();
        // Corners alone cannot see a point in a pocket (a tool inside a toolbox): add points
        // straight above each end, just over every box top that is higher than the end.
        for end in [a, b] {
            for o in &self.obstacles {
                if o.max.z > end.z {
                    candidates.push(Vector3::new(end.x, end.y, o.max.z + outside));
                }
            }
        }
        let mut nodes = vec![*a, *b];
        nodes.extend(candidates.into_iter().filter(|c| {
            c.z >= self.settings.floor_clearance && !self.obstacles.iter().any(|o| o.contains(c))
        }));
        let n = nodes.len();
        let visible = |i: usize, j: usize| {
            self.obstacles.iter().all(|o| {
                o.contains(&nodes[i])
                    || o.contains(&nodes[j])
                    || !o.intersects_segment(&nodes[i], &nodes[j])
            })
        };
        let mut dist = vec![f64::INFINITY; n];
        let mut previous = vec![usize::MAX; n];
        let mut done = vec![false; n];
        dist[0] = 0.0;
        while let Some(u) = (0..n)
            .filter(|&i| !done[i] && dist[i].is_finite())
            .min_by(|&i, &j| dist[i].total_cmp(&dist[j]))
        {
            if u == 1 {
                break;
            }
            done[u] = true;
            for v in 0..n {
                if done[v] || !visible(u, v) {
                    continue;
                }
                let d = dist[u] + (nodes[u] - nodes[v]).norm();
                if d < dist[v] {
                    dist[v] = d;
                    previous[v] = u;
                }
            }
        }
        if !dist[1].is_finite() {
            return None;
        }
        let mut route = vec![nodes[1]];
        let mut k = 1;
        while k != 0 {
            k = previous[k];
            route.push(nodes[k]);
        }
        route.reverse();
        Some(route)
    }
}

/// A clamped uniform cubic B-spline whose control polygon is a polyline resampled every
/// few cm, with an arc-length table for evaluation by travelled fraction.
struct SmoothCurve {
    control: Vec<Vector3<f64>>,
    /// (spline parameter, cumulative arc length) samples.
    table: Vec<(f64, f64)>,
    /// Arc length fraction of each polyline vertex's nearest curve sample.
    vertices: Vec<(Vector3<f64>, f64)>,
}

/// Spacing (m) of the control points: small enough that the spline cuts corners by a few mm.
const CONTROL_SPACING: f64 = 0.02;
const TABLE_SAMPLES: usize = 2000;

impl SmoothCurve {
    fn through(polyline: &[Vector3<f64>]) -> Self {
        let mut control = vec![polyline[0]];
        for w in polyline.windows(2) {
            let pieces = ((w[1] - w[0]).norm() / CONTROL_SPACING).ceil().max(1.0) as usize;
            for k in 1..=pieces {
                control.push(w[0].lerp(&w[1], k as f64 / pieces as f64));
            }
        }
        let mut curve = Self {
            control,
            table: Vec::with_capacity(TABLE_SAMPLES + 1),
            vertices: Vec::new(),
        };
        // The samples once: the nearest-vertex search below compares them many times.
        let samples: Vec<Vector3<f64>> = (0..=TABLE_SAMPLES)
            .map(|k| curve.eval(k as f64 / TABLE_SAMPLES as f64))
            .collect();
        let mut length = 0.0;
        let mut last = samples[0];
        for (k, p) in samples.iter().enumerate() {
            length += (p - last).norm();
            last = *p;
            curve.table.push((k as f64 / TABLE_SAMPLES as f64, length));
        }
        let total = length.max(1e-12);
        curve.vertices = polyline
            .iter()
            .map(|v| {
                let (_, nearest) = samples
                    .iter()
                    .zip(&curve.table)
                    .min_by(|a, b| (a.0 - v).norm().total_cmp(&(b.0 - v).norm()))
                    .expect("the table has samples");
                (*v, nearest.1 / total)
            })
            .collect();
        curve
    }

    /// The clamped cubic B-spline at parameter u ∈ [0, 1] (de Boor).
    fn eval(&self, u: f64) -> Vector3<f64> {
        let n = self.control.len();
        if n < 4 {
            // Too short for a cubic: a straight line between the ends.
            return self.control[0].lerp(&self.control[n - 1], u);
        }
        let spans = n - 3;
        let x = u.clamp(0.0, 1.0) * spans as f64;
        let span = (x.floor() as usize).min(spans - 1);
        // Clamped uniform knots: 0,0,0,0,1,2,...,spans,spans,spans,spans.
        let knot = |i: isize| -> f64 { (i - 3).clamp(0, spans as isize) as f64 };
        let k = span as isize + 3;
        let mut d: [Vector3<f64>; 4] = std::array::from_fn(|j| self.control[span + j]);
        for r in 1..=3 {
            for j in (r..=3).rev() {
                let i = k - 3 + j as isize;
                let (left, right) = (knot(i), knot(i + 4 - r as isize));
                let alpha = if right > left {
                    (x - left) / (right - left)
                } else {
                    0.0
                };
                d[j] = d[j - 1] * (1.0 - alpha) + d[j] * alpha;
            }
        }
        d[3]
    }

    /// The point reached after `fraction` of the arc length.
    fn at_fraction(&self, fraction: f64) -> Vector3<f64> {
        let total = self.table.last().expect("the table has samples").1;
        let target = fraction.clamp(0.0, 1.0) * total;
        let k = self.table.partition_point(|&(_, l)| l < target);
        if k == 0 {
            return self.eval(0.0);
        }
        if k >= self.table.len() {
            return self.eval(1.0);
        }
        let (u0, l0) = self.table[k - 1];
        let (u1, l1) = self.table[k];
        let w = if l1 > l0 {
            (target - l0) / (l1 - l0)
        } else {
            0.0
        };
        self.eval(u0 + (u1 - u0) * w)
    }

    /// Arc-length fraction of the curve closest to polyline vertex `v`.
    fn fraction_at_vertex_near(&self, v: &Vector3<f64>) -> f64 {
        self.vertices
            .iter()
            .min_by(|a, b| (a.0 - v).norm().total_cmp(&(b.0 - v).norm()))
            .map_or(1.0, |&(_, f)| f.max(1e-3))
    }
}

/// When the hand begins to turn, in the order the teacher tries ([`Variation::turn_start`]):
/// the usual turn, then the late one ([`LATE_TURN_START`]), but only if the hand turns
/// from `start` to `goal` by more than the IK resolves; otherwise a late turn is the
/// same path.
fn turn_schedules(start: &Pose, goal: &Goal, kinematics: &HandKinematics) -> &'static [f64] {
    let turns = start.orientation.angle_to(&goal.pose.orientation)
        > kinematics.settings().orientation_tolerance;
    if turns {
        &[0.0, LATE_TURN_START]
    } else {
        &[0.0]
    }
}

/// Minimum-jerk position profile on [0, 1] (Flash and Hogan 1985).
pub fn minimum_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

/// C² blend on [0, 1] with zero slope at both ends.
fn smootherstep(x: f64) -> f64 {
    minimum_jerk(x)
}

/// Shortest-arc slerp: q and −q are the same rotation, so b is flipped into a's hemisphere.
fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, t: f64) -> UnitQuaternion<f64> {
    let b = if a.coords.dot(&b.coords) < 0.0 {
        UnitQuaternion::new_unchecked(-b.into_inner())
    } else {
        *b
    };
    // Fails only for (nearly) equal rotations, where a is the answer.
    a.try_slerp(&b, t, 1e-12).unwrap_or(*a)
}

/// A standard normal sample (Box-Muller), to stay within `rand`'s core API.
fn gaussian(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn goal_at(x: f64, y: f64, z: f64) -> Goal {
        // Tool axis pointing down.
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        Goal {
            name: "g".into(),
            pose: Pose::new(Vector3::new(x, y, z), down),
        }
    }

    fn start() -> Pose {
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        Pose::new(Vector3::new(0.4, 0.0, 0.3), down)
    }

    #[test]
    fn minimum_jerk_profile_is_monotone_with_zero_end_speeds() {
        assert_eq!(minimum_jerk(0.0), 0.0);
        assert_eq!(minimum_jerk(1.0), 1.0);
        assert!((minimum_jerk(0.5) - 0.5).abs() < 1e-12);
        let h = 1e-6;
        assert!(minimum_jerk(h) / h < 1e-6);
        let mut last = 0.0;
        for k in 1..=100 {
            let s = minimum_jerk(k as f64 / 100.0);
            assert!(s > last);
            last = s;
        }
    }

    #[test]
    fn free_space_path_is_straight_and_ends_exactly_at_the_goal() {
        let teacher = Teacher::new(Vec::new(), TeacherSettings::default());
        let goal = goal_at(0.5, 0.3, 0.2);
        let path = teacher.intended_path(&start(), &goal, 0.01).unwrap();
        let end = path.poses.last().unwrap();
        assert!((end.position - goal.pose.position).norm() < 1e-9);
        assert!(end.orientation.angle_to(&goal.pose.orientation) < 1e-9);
        assert!((path.poses[0].position - start().position).norm() < 1e-9);
        // Free space: straight to the approach point above the goal, then straight down,
        // with only the corner rounded off by the spline.
        let approach = goal.pose.position + Vector3::new(0.0, 0.0, 0.10);
        let corner = [start().position, approach, goal.pose.position];
        let mut largest = 0.0_f64;
        for p in path.positions() {
            largest = largest.max(distance_to_polyline(&p, &corner));
        }
        assert!(largest < 0.01, "{largest}");
        let last_cm = path
            .positions()
            .filter(|p| p.z < goal.pose.position.z + 0.05);
        for p in last_cm {
            assert!((p.xy() - goal.pose.position.xy()).norm() < 1e-6, "{p:?}");
        }
    }

    fn distance_to_polyline(p: &Vector3<f64>, line: &[Vector3<f64>]) -> f64 {
        line.windows(2)
            .map(|w| {
                let d = w[1] - w[0];
                let t = ((p - w[0]).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
                (p - (w[0] + d * t)).norm()
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn path_goes_around_an_obstacle_in_the_way() {
        let wall = Aabb {
            name: "wall".into(),
            min: Vector3::new(0.48, -0.5, 0.0),
            max: Vector3::new(0.52, 0.5, 0.5),
        };
        let settings = TeacherSettings::default();
        let teacher = Teacher::new(vec![wall.clone()], settings);
        let goal = goal_at(0.65, 0.0, 0.2);
        let path = teacher.intended_path(&start(), &goal, 0.01).unwrap();
        for p in path.positions() {
            assert!(!wall.contains(&p), "{p:?} inside the wall");
        }
        let highest = path.positions().map(|p| p.z).fold(f64::MIN, f64::max);
        assert!(
            highest > 0.5 + settings.clearance * 0.8,
            "went over at {highest}"
        );
    }

    #[test]
    fn the_task_scaled_about_the_start_gives_the_scaled_path() {
        // Obstacle, goal and the teacher's lengths scaled by s about the start: the
        // intended path is the unscaled one scaled (up to the metric spline spacing).
        let wall = Aabb {
            name: "wall".into(),
            min: Vector3::new(0.48, -0.5, 0.0),
            max: Vector3::new(0.52, 0.5, 0.5),
        };
        let home = start().position;
        let about = |p: Vector3<f64>, s: f64| home + (p - home) * s;
        for style in [TeacherSettings::default(), TeacherSettings::second_style()] {
            let reference = Teacher::new(vec![wall.clone()], style)
                .intended_path(&start(), &goal_at(0.65, 0.0, 0.2), 0.01)
                .unwrap();
            for s in [0.3, 0.5] {
                let scaled_wall = Aabb {
                    name: "wall".into(),
                    min: about(wall.min, s),
                    max: about(wall.max, s),
                };
                let teacher = Teacher::new(vec![scaled_wall], style.scaled(s, home.z));
                let mut goal = goal_at(0.65, 0.0, 0.2);
                goal.pose.position = about(goal.pose.position, s);
                let path = teacher.intended_path(&start(), &goal, 0.01).unwrap();
                assert_eq!(path.len(), reference.len());
                for (p, q) in path.positions().zip(reference.positions()) {
                    let off = (p - about(q, s)).norm();
                    assert!(off < 0.01 * s, "{off} m off the scaled path at s = {s}");
                }
            }
        }
    }

    #[test]
    fn a_late_turn_keeps_the_positions_and_turns_from_half_way_to_the_goal() {
        // A goal pointing sideways: the hand turns 90° on the way.
        let mut goal = goal_at(0.5, 0.3, 0.2);
        goal.pose.orientation =
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
        let teacher = Teacher::new(Vec::new(), TeacherSettings::default());
        let usual = Variation::noise_free();
        let late = Variation {
            turn_start: LATE_TURN_START,
            ..usual
        };
        let a = teacher.path(&start(), &goal, 0.01, usual).unwrap();
        let b = teacher.path(&start(), &goal, 0.01, late).unwrap();
        assert_eq!(a.len(), b.len());
        for (p, q) in a.positions().zip(b.positions()) {
            assert_eq!(p, q);
        }
        let turned = |pose: &Pose| pose.orientation.angle_to(&start().orientation);
        let full = goal.pose.orientation.angle_to(&start().orientation);
        // Never ahead of the usual turn; not begun a quarter of the way in; not done
        // where the usual one is (the approach point); both done at the goal.
        for (p, q) in a.poses.iter().zip(&b.poses) {
            assert!(turned(q) <= turned(p) + 1e-9);
        }
        let quarter = a.len() / 4;
        assert!(
            turned(&a.poses[quarter]) > 0.05,
            "{}",
            turned(&a.poses[quarter])
        );
        assert!(
            turned(&b.poses[quarter]) < 1e-9,
            "{}",
            turned(&b.poses[quarter])
        );
        let done = a
            .poses
            .iter()
            .position(|p| turned(p) > full - 1e-9)
            .expect("the usual turn finishes");
        assert!(done < a.len() - 1);
        assert!(
            turned(&b.poses[done]) < full - 0.1,
            "{}",
            turned(&b.poses[done])
        );
        for path in [&a, &b] {
            let end = path.poses.last().unwrap();
            assert!(end.orientation.angle_to(&goal.pose.orientation) < 1e-9);
        }
    }

    #[test]
    fn the_second_style_lifts_the_route_and_ends_on_the_goal() {
        let goal = goal_at(0.5, 0.3, 0.2);
        let first = Teacher::new(Vec::new(), TeacherSettings::default())
            .intended_path(&start(), &goal, 0.01)
            .unwrap();
        let second = Teacher::new(Vec::new(), TeacherSettings::second_style())
            .intended_path(&start(), &goal, 0.01)
            .unwrap();
        let lifted = second
            .positions()
            .zip(first.positions())
            .map(|(a, b)| a.z - b.z)
            .fold(f64::MIN, f64::max);
        assert!(lifted > 0.02, "lifted by {lifted} m at most");
        let end = second.positions().last().unwrap();
        assert!((end - goal.pose.position).norm() < 1e-9);
    }

    #[test]
    fn demonstrations_vary_but_the_intended_path_does_not() {
        use rand::SeedableRng;
        let teacher = Teacher::new(Vec::new(), TeacherSettings::default());
        let goal = goal_at(0.5, 0.3, 0.2);
        let a = teacher.intended_path(&start(), &goal, 0.01).unwrap();
        let b = teacher.intended_path(&start(), &goal, 0.01).unwrap();
        assert_eq!(a, b);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let variation = Variation {
            bow: Vector3::new(0.0, 0.0, gaussian(&mut rng) * 0.015),
            duration_scale: 1.0,
            turn_start: 0.0,
        };
        let c = teacher.path(&start(), &goal, 0.01, variation).unwrap();
        let gap = a
            .positions()
            .zip(c.positions())
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max);
        assert!(gap > 1e-4);
        assert!((c.poses.last().unwrap().position - goal.pose.position).norm() < 1e-9);
    }
}
