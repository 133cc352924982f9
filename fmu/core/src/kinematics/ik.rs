//! Inverse kinematics by damped least squares on the 6-D pose error, with a null-space
//! pull towards a rest posture and joint limits respected (docs/design.md §2).
//!
//! Each iteration takes the Levenberg-Marquardt step of Sugihara (2011, "Solvability-
//! unconcerned inverse kinematics by the Levenberg-Marquardt method"): with pose error
//! e and E = ½|e|², the step is Δq = Jᵀ(JJᵀ + λI)⁻¹e with damping λ = E + λ₀, large far
//! from the target (short, safe steps) and vanishing near it (fast convergence). A
//! secondary motion z (towards the rest posture, away from the limits) is projected
//! into the task's null space, (I − J⁺J)z, with J⁺ damped by λ₀ only; it acts on the
//! first iteration(s) of a solve, so a solver called once per control step with the
//! previous solution as seed pulls the posture towards rest a little at every step. A
//! joint whose step would cross a limit is moved onto the limit and locked for the rest
//! of the step (the other joints take over its share of the error), so iterates never
//! leave the limits; the same mechanism keeps every joint within `max_joint_change` of
//! the seed, which bounds the joint speed when tracking near singularities and the
//! workspace boundary (see [`IkSettings::tracking`]). An attempt that stalls (typically
//! against a limit) gives way to restarts from fixed seeds. Everything lives in
//! fixed-size stack matrices: no allocation per iteration.

use nalgebra::{Isometry3, Matrix6, SVector, Vector6};

use super::chain::{Arm, FixedJacobian, MAX_JOINTS};

type JointVector = SVector<f64, MAX_JOINTS>;

/// Settings of the [`IkSolver`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkSettings {
    /// Iterations per attempt (per seed).
    pub max_iterations: usize,
    /// Converged when the tip position is this close to the target, m.
    pub position_tolerance: f64,
    /// Converged when the tip orientation is this close to the target, rad.
    pub orientation_tolerance: f64,
    /// λ₀, the damping left when the error vanishes (keeps singular steps bounded).
    pub damping_bias: f64,
    /// Gain of the null-space pull towards the rest posture (0..1): the fraction of
    /// the way to `rest` one secondary-motion iteration moves. Seeded with the previous
    /// solution once per control step, this sets how fast the posture drifts back to
    /// rest (about `rest_gain` / step of the remaining distance).
    pub rest_gain: f64,
    /// Width of the band inside each limit where the null space pushes the joint back,
    /// as a fraction of the joint's range.
    pub limit_margin: f64,
    /// Gain of that push (0..1).
    pub limit_gain: f64,
    /// The secondary motion acts on this many first iterations of each attempt only
    /// (and they run even when the seed already solves the task): applied at every
    /// iteration, its second-order leak into the task would stall convergence until the
    /// posture had settled in the null space.
    pub secondary_iterations: usize,
    /// An attempt stops as stuck when its pose error has not halved over this many
    /// iterations (0: never).
    pub stall_window: usize,
    /// Largest joint step of one iteration, rad.
    pub max_step: f64,
    /// Largest change of any joint from the seed over a whole solve, rad (the iterates
    /// stay in that box, like in the limits). Near singularities and the workspace
    /// boundary an exact solution may lie far from the seed; when tracking, set this to
    /// the joint speed allowed times the control step, so the output stays continuous
    /// and the shortfall shows in the errors instead.
    pub max_joint_change: f64,
    /// Further attempts, from fixed seeds, when the given seed does not converge: the
    /// rest posture first, then points of a Halton sequence over the joint ranges (each
    /// moved into the `max_joint_change` box). A restart's result is used only if it
    /// converges; without a finite `max_joint_change` it may lie in another branch of
    /// the redundancy, a jump from the seed.
    pub restarts: usize,
}

impl Default for IkSettings {
    fn default() -> Self {
        IkSettings {
            max_iterations: 100,
            position_tolerance: 1e-6,
            orientation_tolerance: 1e-5,
            damping_bias: 1e-6,
            rest_gain: 0.01,
            limit_margin: 0.05,
            limit_gain: 0.5,
            secondary_iterations: 1,
            stall_window: 20,
            max_step: 0.5,
            max_joint_change: f64::INFINITY,
            restarts: 8,
        }
    }
}

impl IkSettings {
    /// Settings for following a moving target, one solve per control step seeded with
    /// the previous solution: no joint moves more than `max_joint_change` (rad) per
    /// solve, no restarts (they could only land inside that box anyway), and a short
    /// iteration budget (a seeded solve converges in a few iterations; one that does
    /// not is at the workspace boundary and is better left to the next step).
    pub fn tracking(max_joint_change: f64) -> IkSettings {
        IkSettings {
            max_iterations: 20,
            stall_window: 10,
            max_joint_change,
            restarts: 0,
            ..IkSettings::default()
        }
    }
}

/// The result of [`IkSolver::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint positions, rad, always within the limits (and within `max_joint_change`
    /// of the seed): the converged solution, or where the attempt from the given seed
    /// ended.
    pub q: Vec<f64>,
    /// Distance of the tip from the target position at `q`, m.
    pub position_error: f64,
    /// Angle between the tip orientation and the target orientation at `q`, rad.
    pub orientation_error: f64,
    /// Iterations taken, over all attempts.
    pub iterations: usize,
    /// Both errors are within the tolerances.
    pub converged: bool,
    /// Attempts beyond the first (0: the given seed converged, or restarts are off).
    pub restarts: usize,
}

/// Damped-least-squares inverse kinematics with a rest posture (see the module docs).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IkSolver {
    settings: IkSettings,
}

/// Joint vectors and limits of one solve, in fixed size (entries past n are zero).
struct Problem<'a> {
    arm: &'a Arm,
    target: &'a Isometry3<f64>,
    n: usize,
    /// The joint limits.
    lower: JointVector,
    upper: JointVector,
    /// The box every iterate stays in: the limits, narrowed to `max_joint_change`
    /// around the seed.
    box_lower: JointVector,
    box_upper: JointVector,
    rest: JointVector,
}

/// The state at the end of one attempt.
struct Attempt {
    q: JointVector,
    position_error: f64,
    orientation_error: f64,
    iterations: usize,
}

impl IkSolver {
    /// A solver with the given settings.
    pub fn new(settings: IkSettings) -> IkSolver {
        IkSolver { settings }
    }

    /// The solver's settings.
    pub fn settings(&self) -> &IkSettings {
        &self.settings
    }

    /// Joint positions that put `arm`'s tip at `target` (in the root frame), starting
    /// from `seed` (typically the previous solution, so consecutive solutions stay
    /// close) and drifting, within the task's null space, towards `rest`. Seed and rest
    /// values outside the limits are clamped, non-finite ones replaced (the seed's by
    /// the rest posture, the rest's by the middle of the range). A target with a
    /// non-finite component gives the seed, infinite errors and `converged == false`;
    /// an unreachable one the posture where the seeded attempt ended, unconverged.
    ///
    /// # Panics
    /// If `seed` or `rest` does not have [`Arm::n_joints`] values.
    pub fn solve(
        &self,
        arm: &Arm,
        target: &Isometry3<f64>,
        seed: &[f64],
        rest: &[f64],
    ) -> IkSolution {
        let n = arm.n_joints();
        assert_eq!(
            seed.len(),
            n,
            "IK seed has {} values, the arm has {n} joints",
            seed.len()
        );
        assert_eq!(
            rest.len(),
            n,
            "IK rest posture has {} values, the arm has {n} joints",
            rest.len()
        );
        let mut problem = Problem {
            arm,
            target,
            n,
            lower: JointVector::zeros(),
            upper: JointVector::zeros(),
            box_lower: JointVector::zeros(),
            box_upper: JointVector::zeros(),
            rest: JointVector::zeros(),
        };
        let mut start = JointVector::zeros();
        for (i, &(lo, hi)) in arm.limits().iter().enumerate() {
            problem.lower[i] = lo;
            problem.upper[i] = hi;
            // Out-of-range values are clamped; non-finite ones fall back to the middle.
            problem.rest[i] = if rest[i].is_finite() {
                rest[i].clamp(lo, hi)
            } else {
                0.5 * (lo + hi)
            };
            start[i] = if seed[i].is_finite() {
                seed[i].clamp(lo, hi)
            } else {
                problem.rest[i]
            };
            let change = self.settings.max_joint_change;
            problem.box_lower[i] = (start[i] - change).max(lo);
            problem.box_upper[i] = (start[i] + change).min(hi);
        }

        let finite = target.translation.vector.iter().all(|v| v.is_finite())
            && target.rotation.coords.iter().all(|v| v.is_finite());
        if !finite {
            return IkSolution {
                q: start.as_slice()[..n].to_vec(),
                position_error: f64::INFINITY,
                orientation_error: f64::INFINITY,
                iterations: 0,
                converged: false,
                restarts: 0,
            };
        }

        // The seeded attempt's result stands unless a restart converges: an unconverged
        // restart may be slightly closer but in another branch, a jump in the output.
        let mut result = self.descend(&problem, start);
        let mut iterations = result.iterations;
        let mut restarts = 0;
        while !self.converged(result.position_error, result.orientation_error)
            && restarts < self.settings.restarts
        {
            restarts += 1;
            let start = match restarts {
                1 => problem.rest,
                k => problem.halton_posture(k - 1),
            };
            let restarted = self.descend(&problem, problem.clamp(start));
            iterations += restarted.iterations;
            if self.converged(restarted.position_error, restarted.orientation_error) {
                result = restarted;
            }
        }
        IkSolution {
            q: result.q.as_slice()[..n].to_vec(),
            position_error: result.position_error,
            orientation_error: result.orientation_error,
            iterations,
            converged: self.converged(result.position_error, result.orientation_error),
            restarts,
        }
    }

    fn converged(&self, position_error: f64, orientation_error: f64) -> bool {
        position_error < self.settings.position_tolerance
            && orientation_error < self.settings.orientation_tolerance
    }

    /// One attempt: damped least-squares iterations from `start`.
    fn descend(&self, problem: &Problem<'_>, start: JointVector) -> Attempt {
        let s = &self.settings;
        let mut q = start;
        let mut iterations = 0;
        let (mut window_start, mut stalled) = (f64::INFINITY, false);
        loop {
            let (pose, jacobian) = problem
                .arm
                .forward_with_jacobian(&q.as_slice()[..problem.n]);
            let error = pose_error(problem.target, &pose);
            let position_error = error.fixed_rows::<3>(0).norm();
            let orientation_error = error.fixed_rows::<3>(3).norm();
            // The secondary iterations always run, so that the posture also drifts
            // towards rest while the target holds still.
            let done = iterations >= s.secondary_iterations.min(s.max_iterations)
                && self.converged(position_error, orientation_error);
            // Near a solution the error falls quadratically; an attempt that has not
            // halved it over a window is stuck (typically on a limit) and gives way to
            // the next seed.
            let error_norm = error.norm();
            if s.stall_window > 0 && iterations % s.stall_window == 0 {
                stalled = iterations > 0 && error_norm > 0.5 * window_start;
                window_start = error_norm;
            }
            if done || stalled || iterations == s.max_iterations {
                return Attempt {
                    q,
                    position_error,
                    orientation_error,
                    iterations,
                };
            }
            iterations += 1;
            let damping = 0.5 * error.norm_squared() + s.damping_bias;
            let secondary = if iterations <= s.secondary_iterations {
                self.secondary_motion(problem, &q)
            } else {
                JointVector::zeros()
            };
            q = problem.clamp(q + self.step(problem, &q, jacobian, error, damping, secondary));
        }
    }

    /// The joint step of one iteration: the damped task step plus the projected
    /// secondary motion, with joints that would cross a limit stopped on it.
    fn step(
        &self,
        problem: &Problem<'_>,
        q: &JointVector,
        mut jacobian: FixedJacobian,
        mut error: Vector6<f64>,
        damping: f64,
        mut secondary: JointVector,
    ) -> JointVector {
        let s = &self.settings;
        let mut locked = JointVector::zeros();
        // Each pass locks at least one more joint, so n + 1 passes always suffice.
        for _ in 0..=problem.n {
            let gram = jacobian * jacobian.transpose();
            // JJᵀ + λI with λ > 0 is symmetric positive definite.
            let (Some(task_inverse), Some(null_inverse)) = (
                (gram + Matrix6::identity() * damping).cholesky(),
                (gram + Matrix6::identity() * s.damping_bias).cholesky(),
            ) else {
                return locked;
            };
            let task = jacobian.transpose() * task_inverse.solve(&error);
            // The projector uses only λ₀: with the task's larger λ far from the target,
            // I − J⁺J would let the secondary motion leak into the task.
            let null =
                secondary - jacobian.transpose() * null_inverse.solve(&(jacobian * secondary));
            let mut free = task + null;
            let largest = free.amax();
            if largest > s.max_step {
                free *= s.max_step / largest;
            }
            let mut crossing = false;
            for i in 0..problem.n {
                let next = q[i] + free[i];
                let bound = if next > problem.box_upper[i] {
                    problem.box_upper[i]
                } else if next < problem.box_lower[i] {
                    problem.box_lower[i]
                } else {
                    continue;
                };
                // Stop joint i on its limit and leave the rest of the error to the others.
                locked[i] = bound - q[i];
                error -= jacobian.column(i) * locked[i];
                jacobian.column_mut(i).fill(0.0);
                secondary[i] = 0.0;
                crossing = true;
            }
            if !crossing {
                return free + locked;
            }
        }
        locked
    }

    /// The secondary motion z, rad: a pull towards the rest posture, plus a push out of
    /// the band near each limit.
    fn secondary_motion(&self, problem: &Problem<'_>, q: &JointVector) -> JointVector {
        let s = &self.settings;
        let mut z = JointVector::zeros();
        for i in 0..problem.n {
            let (lo, hi) = (problem.lower[i], problem.upper[i]);
            let band = s.limit_margin * (hi - lo);
            let push = if q[i] < lo + band {
                lo + band - q[i]
            } else if q[i] > hi - band {
                hi - band - q[i]
            } else {
                0.0
            };
            z[i] = s.rest_gain * (problem.rest[i] - q[i]) + s.limit_gain * push;
        }
        z
    }
}

impl Problem<'_> {
    fn clamp(&self, q: JointVector) -> JointVector {
        JointVector::from_fn(|i, _| q[i].clamp(self.box_lower[i], self.box_upper[i]))
    }

    /// The k-th point (k ≥ 1) of a Halton sequence mapped onto the joint ranges: fixed
    /// restart seeds spread evenly over the joint space.
    fn halton_posture(&self, k: usize) -> JointVector {
        const BASES: [usize; MAX_JOINTS] = [2, 3, 5, 7, 11, 13, 17];
        JointVector::from_fn(|i, _| {
            let unit = radical_inverse(k, BASES[i]);
            self.lower[i] + unit * (self.upper[i] - self.lower[i])
        })
    }
}

/// Van der Corput radical inverse of `k` in `base`, in [0, 1).
fn radical_inverse(mut k: usize, base: usize) -> f64 {
    let mut inverse = 0.0;
    let mut scale = 1.0 / base as f64;
    while k > 0 {
        inverse += (k % base) as f64 * scale;
        k /= base;
        scale /= base as f64;
    }
    inverse
}

/// The 6-D pose error of `pose` against `target`, both in the root frame: the position
/// difference, then the rotation vector (axis × angle, angle ≤ π) that turns `pose`'s
/// orientation into `target`'s.
fn pose_error(target: &Isometry3<f64>, pose: &Isometry3<f64>) -> Vector6<f64> {
    let position = target.translation.vector - pose.translation.vector;
    let rotation = (target.rotation * pose.rotation.inverse()).scaled_axis();
    Vector6::new(
        position.x, position.y, position.z, rotation.x, rotation.y, rotation.z,
    )
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn radical_inverse_is_the_van_der_corput_sequence() {
        let base2: Vec<f64> = (1..=4).map(|k| radical_inverse(k, 2)).collect();
        assert_eq!(base2, [0.5, 0.25, 0.75, 0.125]);
        assert!((radical_inverse(5, 3) - (2.0 / 3.0 + 1.0 / 9.0)).abs() < 1e-15);
    }

    #[test]
    fn pose_error_points_from_the_pose_to_the_target() {
        let pose = Isometry3::from_parts(
            Translation3::new(0.1, 0.2, 0.3),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.2),
        );
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3);
        let target = Isometry3::from_parts(Translation3::new(0.1, 0.25, 0.3), turn * pose.rotation);
        let error = pose_error(&target, &pose);
        assert!((error - Vector6::new(0.0, 0.05, 0.0, 0.0, 0.0, 0.3)).norm() < 1e-12);
        // Beyond π the shorter way round is taken.
        let far = Isometry3::from_parts(
            pose.translation,
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 3.5) * pose.rotation,
        );
        let error = pose_error(&far, &pose);
        assert!((error.fixed_rows::<3>(3) - Vector3::new(0.0, 0.0, 3.5 - 2.0 * PI)).norm() < 1e-12);
    }
}
