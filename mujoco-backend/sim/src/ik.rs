//! Inverse kinematics of the hand site on MuJoCo's own model: damped least squares on the
//! site Jacobian (`mj_jacSite`) with a null-space pull towards a rest posture.
//!
//! Used by the simulated teacher to turn its Cartesian demonstration into joint motion.
//! It is independent of the FMU's own kinematics, so the two check each other.

use std::sync::Arc;

use mujoco_rs::prelude::*;
use nalgebra::{Matrix6, SMatrix, SVector, Vector6};

use crate::pose::Pose;
use crate::sim::{ArmLayout, JointVector, N_JOINTS};

type Jacobian = SMatrix<f64, 6, N_JOINTS>;

/// A joint this close (rad) to a limit counts as at it: the solver clamps to the limit.
pub const AT_LIMIT: f64 = 1e-3;

/// Settings of the damped-least-squares solver.
#[derive(Debug, Clone, Copy)]
pub struct HandIkSettings {
    pub max_iterations: usize,
    /// Converged when the position error (m) is below this ...
    pub position_tolerance: f64,
    /// ... and the orientation error (rad) below this.
    pub orientation_tolerance: f64,
    /// Damping λ of (J Jᵀ + λ² I)⁻¹.
    pub damping: f64,
    /// Gain of the null-space pull towards the rest posture.
    pub null_space_gain: f64,
    /// Weight of the orientation rows against the position rows (m/rad).
    pub orientation_weight: f64,
    /// Largest joint change per iteration (rad), for robustness far from the solution.
    pub max_step: f64,
}

impl Default for HandIkSettings {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            position_tolerance: 1e-5,
            orientation_tolerance: 1e-4,
            damping: 0.02,
            null_space_gain: 0.05,
            orientation_weight: 0.3,
            max_step: 0.2,
        }
    }
}

/// The outcome of one IK solve.
#[derive(Debug, Clone, Copy)]
pub struct IkSolution {
    pub q: JointVector,
    pub position_error: f64,
    pub orientation_error: f64,
    pub converged: bool,
}

/// Forward and inverse kinematics of the hand on a private `MjData` (the simulation's
/// state is never touched).
pub struct HandKinematics {
    data: MjData<Arc<MjModel>>,
    layout: ArmLayout,
    rest: JointVector,
    settings: HandIkSettings,
}

impl HandKinematics {
    /// `rest` is the posture the redundant degree of freedom is pulled towards.
    pub fn new(model: Arc<MjModel>, layout: ArmLayout, rest: JointVector) -> Self {
        Self {
            data: MjData::new(model),
            layout,
            rest,
            settings: HandIkSettings::default(),
        }
    }

    pub fn with_settings(mut self, settings: HandIkSettings) -> Self {
        self.settings = settings;
        self
    }

    pub fn settings(&self) -> &HandIkSettings {
        &self.settings
    }

    /// Hand pose for joint positions `q` (MuJoCo's forward kinematics).
    pub fn forward(&mut self, q: &JointVector) -> Pose {
        self.set_joints(q);
        self.data.kinematics();
        self.hand()
    }

    fn set_joints(&mut self, q: &JointVector) {
        let qpos = self.data.qpos_mut();
        for (i, &qi) in q.iter().enumerate() {
            qpos[self.layout.qpos_adr[i]] = qi;
        }
    }

    fn hand(&self) -> Pose {
        let site = self.layout.hand_site;
        Pose::from_mujoco(&self.data.site_xpos()[site], &self.data.site_xmat()[site])
    }

    /// The 6x7 site Jacobian (linear rows, then angular) at the current kinematics.
    fn jacobian(&mut self) -> Jacobian {
        // mj_jacSite needs the com-based quantities of mj_comPos on top of mj_kinematics.
        self.data.com_pos();
        let (jacp, jacr) = self.data.jac_site(true, true, self.layout.hand_site);
        let nv = self.data.model().ffi().nv as usize;
        Jacobian::from_fn(|r, c| {
            let dof = self.layout.dof_adr[c];
            if r < 3 {
                jacp[r * nv + dof]
            } else {
                jacr[(r - 3) * nv + dof]
            }
        })
    }

    /// The joints (1-based) of `q` within [`AT_LIMIT`] of a limit.
    pub fn joints_at_limit(&self, q: &JointVector) -> Vec<usize> {
        (0..N_JOINTS)
            .filter(|&i| {
                let [lo, hi] = self.layout.joint_range[i];
                q[i] - lo < AT_LIMIT || hi - q[i] < AT_LIMIT
            })
            .map(|i| i + 1)
            .collect()
    }

    /// Joint positions that put the hand at `target`, starting from `seed`
    /// (so consecutive solutions along a path are continuous). Joint limits are respected.
    pub fn solve(&mut self, target: &Pose, seed: &JointVector) -> IkSolution {
        let s = self.settings;
        let mut q = SVector::<f64, N_JOINTS>::from_column_slice(seed);
        let rest = SVector::<f64, N_JOINTS>::from_column_slice(&self.rest);
        let mut result = None;
        for _ in 0..s.max_iterations {
            let q_arr: JointVector = q.into();
            let hand = self.forward(&q_arr);
            let dp = target.position - hand.position;
            let dr = (target.orientation * hand.orientation.inverse()).scaled_axis();
            let converged = dp.norm() < s.position_tolerance && dr.norm() < s.orientation_tolerance;
            result = Some((q_arr, dp.norm(), dr.norm(), converged));
            if converged {
                break;
            }
            let mut j = self.jacobian();
            let mut err = Vector6::zeros();
            err.fixed_rows_mut::<3>(0).copy_from(&dp);
            err.fixed_rows_mut::<3>(3)
                .copy_from(&(dr * s.orientation_weight));
            for c in 0..N_JOINTS {
                for r in 3..6 {
                    j[(r, c)] *= s.orientation_weight;
                }
            }
            let jjt = j * j.transpose();
            let Some(damped_inv) = (jjt + Matrix6::identity() * s.damping.powi(2)).try_inverse()
            else {
                break;
            };
            let j_pinv = j.transpose() * damped_inv;
            // The null-space projector from a (nearly) undamped pseudo-inverse: with the
            // damped one, the posture pull leaks into the task and the error stalls.
            let exact_inv = (jjt + Matrix6::identity() * 1e-10)
                .try_inverse()
                .unwrap_or(damped_inv);
            let null =
                SMatrix::<f64, N_JOINTS, N_JOINTS>::identity() - j.transpose() * exact_inv * j;
            let mut dq = j_pinv * err + null * ((rest - q) * s.null_space_gain);
            let largest = dq.amax();
            if largest > s.max_step {
                dq *= s.max_step / largest;
            }
            q += dq;
            for i in 0..N_JOINTS {
                let [lo, hi] = self.layout.joint_range[i];
                q[i] = q[i].clamp(lo, hi);
            }
        }
        let (q, position_error, orientation_error, converged) =
            result.expect("max_iterations is at least one");
        IkSolution {
            q,
            position_error,
            orientation_error,
            converged,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene;
    use crate::sim::ArmSim;

    #[test]
    fn solves_a_reachable_pose_from_a_nearby_seed_in_few_iterations() {
        let sim = ArmSim::load(&scene::scene_path("free")).unwrap();
        let start = sim.layout().start_posture(sim.model());
        let mut kin = HandKinematics::new(sim.model_handle(), sim.layout().clone(), start);
        let mut q = start;
        q[0] += 0.3;
        q[1] -= 0.2;
        q[3] += 0.25;
        let target = kin.forward(&q);
        let limited = HandIkSettings {
            max_iterations: 30,
            ..HandIkSettings::default()
        };
        let mut kin = kin.with_settings(limited);
        let solution = kin.solve(&target, &start);
        assert!(solution.converged, "{solution:?}");
        assert!(solution.position_error < 1e-5);
        let reached = kin.forward(&solution.q);
        assert!((reached.position - target.position).norm() < 1e-5);
    }
}
