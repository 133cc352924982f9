//! The simulated arm: a MuJoCo model and its state, stepped with the arm's position servos.
//!
//! The scene contract (models/arm/lwr.xml, included by every scene): joints `joint_1..7`,
//! position actuators `servo_1..7`, the tool-frame site `hand` and the keyframe `home`.
//! A scene may add a keyframe `start` for where its demonstrations begin (the table scene
//! starts with the hand behind the table); otherwise they begin at `home`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use mujoco_rs::prelude::*;
use thiserror::Error;

use crate::pose::Pose;
use crate::scene_scale::scale_scene;

/// Joints of the arm.
pub const N_JOINTS: usize = 7;
/// One value per arm joint (rad).
pub type JointVector = [f64; N_JOINTS];

#[derive(Debug, Error)]
pub enum SimError {
    #[error("cannot load MuJoCo model {}: {source}", path.display())]
    Load { path: PathBuf, source: MjModelError },
    #[error("cannot restore a saved MuJoCo state: {0}")]
    Restore(#[source] MjDataError),
    #[error("a saved MuJoCo state of {got} numbers does not fit this scene ({needed})")]
    State { got: usize, needed: usize },
    #[error("{what} {value} is not usable: {why}")]
    Setting {
        what: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("the model has no {kind} named `{name}` (the arm contract of models/arm/lwr.xml)")]
    Missing { kind: &'static str, name: String },
}

/// Where the arm's variables live inside MuJoCo's arrays, resolved by name once.
#[derive(Debug, Clone)]
pub struct ArmLayout {
    pub qpos_adr: [usize; N_JOINTS],
    pub dof_adr: [usize; N_JOINTS],
    pub actuator: [usize; N_JOINTS],
    pub joint_range: [[f64; 2]; N_JOINTS],
    pub hand_site: usize,
    /// The scene's `start` keyframe, or the arm's `home`.
    pub start_key: usize,
    /// The root body of the arm's kinematic tree: every body with this root is part of the arm.
    pub arm_root: usize,
}

impl ArmLayout {
    pub fn resolve(model: &MjModel) -> Result<Self, SimError> {
        let find = |kind: &'static str, obj: MjtObjBase, name: String| {
            model
                .name_to_id(obj, &name)
                .ok_or(SimError::Missing { kind, name })
        };
        let mut qpos_adr = [0; N_JOINTS];
        let mut dof_adr = [0; N_JOINTS];
        let mut actuator = [0; N_JOINTS];
        let mut joint_range = [[0.0; 2]; N_JOINTS];
        for i in 0..N_JOINTS {
            let joint = find("joint", MjtObjBase::mjOBJ_JOINT, format!("joint_{}", i + 1))?;
            qpos_adr[i] = model.jnt_qposadr()[joint] as usize;
            dof_adr[i] = model.jnt_dofadr()[joint] as usize;
            joint_range[i] = model.jnt_range()[joint];
            actuator[i] = find(
                "actuator",
                MjtObjBase::mjOBJ_ACTUATOR,
                format!("servo_{}", i + 1),
            )?;
        }
        let hand_site = find("site", MjtObjBase::mjOBJ_SITE, "hand".into())?;
        let start_key = match model.name_to_id(MjtObjBase::mjOBJ_KEY, "start") {
            Some(key) => key,
            None => find("keyframe", MjtObjBase::mjOBJ_KEY, "home".into())?,
        };
        let hand_body = model.site_bodyid()[hand_site] as usize;
        let arm_root = model.body_rootid()[hand_body] as usize;
        Ok(Self {
            qpos_adr,
            dof_adr,
            actuator,
            joint_range,
            hand_site,
            start_key,
            arm_root,
        })
    }

    /// Whether a body belongs to the arm.
    pub fn is_arm_body(&self, model: &MjModel, body: usize) -> bool {
        model.body_rootid()[body] as usize == self.arm_root && body != 0
    }

    /// The arm's joint positions of the start keyframe.
    pub fn start_posture(&self, model: &MjModel) -> JointVector {
        // key_qpos is flat: one row of nq values per keyframe.
        let nq = model.ffi().nq as usize;
        let key = &model.key_qpos()[self.start_key * nq..(self.start_key + 1) * nq];
        std::array::from_fn(|i| key[self.qpos_adr[i]])
    }
}

/// One contact between an arm body and a geom outside the arm, at one physics step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmContact {
    pub time: f64,
    pub arm_body: usize,
    pub other_geom: usize,
    /// Normal contact force (N).
    pub normal_force: f64,
    /// Penetration depth (m, positive when the geoms overlap).
    pub penetration: f64,
}

/// Changes to the scene's physics settings, applied when a scene is loaded. The
/// default changes nothing: the MJCF's 2 ms timestep and servo gains, as the host runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuning {
    /// Physics timestep (s); `None` keeps the MJCF's.
    pub timestep: Option<f64>,
    /// Factor on every servo's stiffness `kp`.
    pub kp_scale: f64,
    /// Factor on every servo's damping `kv`.
    pub kv_scale: f64,
}

impl Default for Tuning {
    fn default() -> Self {
        Self {
            timestep: None,
            kp_scale: 1.0,
            kv_scale: 1.0,
        }
    }
}

impl Tuning {
    /// Writes the settings into a freshly loaded model.
    fn apply(&self, model: &mut MjModel, layout: &ArmLayout) -> Result<(), SimError> {
        if let Some(timestep) = self.timestep {
            if !(timestep.is_finite() && timestep > 0.0 && timestep <= 0.1) {
                return Err(SimError::Setting {
                    what: "physics timestep",
                    value: timestep,
                    why: "it must be in (0, 0.1] s",
                });
            }
            model.opt_mut().timestep = timestep;
        }
        for (what, value) in [("kp scale", self.kp_scale), ("kv scale", self.kv_scale)] {
            if !(value.is_finite() && value > 0.0 && value <= 100.0) {
                return Err(SimError::Setting {
                    what,
                    value,
                    why: "it must be in (0, 100]",
                });
            }
        }
        // A MuJoCo position servo: force = kp * ctrl - kp * q - kv * qdot, with kp in
        // gainprm[0] and -kp, -kv in biasprm[1..3].
        if self.kp_scale != 1.0 {
            #[allow(unsafe_code)]
            // SAFETY: gainprm is marked unsafe to write because some actuator types read
            // entries as indices; a position servo reads gainprm[0] only as its gain.
            let gains = unsafe { model.actuator_gainprm_mut() };
            for &actuator in &layout.actuator {
                gains[actuator][0] *= self.kp_scale;
            }
        }
        let bias = model.actuator_biasprm_mut();
        for &actuator in &layout.actuator {
            bias[actuator][1] *= self.kp_scale;
            bias[actuator][2] *= self.kv_scale;
        }
        Ok(())
    }
}

/// A loaded scene with the arm, stepped by MuJoCo. Cloning copies the MuJoCo state
/// (`mj_copyData`) and shares the model.
#[derive(Clone)]
pub struct ArmSim {
    model: Arc<MjModel>,
    data: MjData<Arc<MjModel>>,
    layout: ArmLayout,
}

impl ArmSim {
    /// Loads an MJCF scene and puts the arm at its start keyframe.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        Self::load_tuned(path, &Tuning::default())
    }

    /// Loads an MJCF scene with changed physics settings and puts the arm at its start
    /// keyframe.
    pub fn load_tuned(path: &Path, tuning: &Tuning) -> Result<Self, SimError> {
        Self::load_with(path, tuning, 1.0)
    }

    /// Loads an MJCF scene with its objects, obstacles and goals scaled about the hand's
    /// start position by `scene_scale` ([`crate::scene_scale`]; the arm unchanged) and
    /// puts the arm at its start keyframe.
    pub fn load_scaled(path: &Path, scene_scale: f64) -> Result<Self, SimError> {
        if !(scene_scale.is_finite() && scene_scale > 0.0 && scene_scale <= 10.0) {
            return Err(SimError::Setting {
                what: "scene scale",
                value: scene_scale,
                why: "it must be in (0, 10]",
            });
        }
        Self::load_with(path, &Tuning::default(), scene_scale)
    }

    fn load_with(path: &Path, tuning: &Tuning, scene_scale: f64) -> Result<Self, SimError> {
        let mut model = MjModel::from_xml(path).map_err(|source| SimError::Load {
            path: path.to_owned(),
            source,
        })?;
        let layout = ArmLayout::resolve(&model)?;
        if *tuning != Tuning::default() {
            tuning.apply(&mut model, &layout)?;
        }
        if scene_scale != 1.0 {
            let home = {
                let mut data = MjData::new(&model);
                data.reset_keyframe(layout.start_key)
                    .expect("the start keyframe id was resolved from this model");
                data.forward();
                data.site_xpos()[layout.hand_site]
            };
            scale_scene(&mut model, &layout, home, scene_scale);
        }
        let model = Arc::new(model);
        let data = MjData::new(model.clone());
        let mut sim = Self {
            model,
            data,
            layout,
        };
        sim.reset();
        Ok(sim)
    }

    pub fn model(&self) -> &MjModel {
        &self.model
    }

    /// A shared handle to the model, e.g. for a second `MjData` used for kinematics only.
    pub fn model_handle(&self) -> Arc<MjModel> {
        self.model.clone()
    }

    pub fn data(&self) -> &MjData<Arc<MjModel>> {
        &self.data
    }

    pub fn data_mut(&mut self) -> &mut MjData<Arc<MjModel>> {
        &mut self.data
    }

    pub fn layout(&self) -> &ArmLayout {
        &self.layout
    }

    /// Physics timestep (s).
    pub fn timestep(&self) -> f64 {
        self.model.opt().timestep
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.data.ffi().time
    }

    /// Back to the start keyframe at rest, servos holding it, time zero.
    pub fn reset(&mut self) {
        self.data
            .reset_keyframe(self.layout.start_key)
            .expect("the start keyframe id was resolved from this model");
        let start = self.layout.start_posture(&self.model);
        self.set_servo_targets(&start);
        self.data.forward();
    }

    pub fn joint_positions(&self) -> JointVector {
        let qpos = self.data.qpos();
        std::array::from_fn(|i| qpos[self.layout.qpos_adr[i]])
    }

    pub fn joint_velocities(&self) -> JointVector {
        let qvel = self.data.qvel();
        std::array::from_fn(|i| qvel[self.layout.dof_adr[i]])
    }

    /// MuJoCo's complete integration state (`mj_getState`, `mjSTATE_INTEGRATION`):
    /// everything stepping on from here depends on, incl. time, controls and warm start.
    pub fn integration_state(&self) -> Box<[f64]> {
        self.data.state(MjtState::mjSTATE_INTEGRATION as u32)
    }

    /// Restores a state from [`ArmSim::integration_state`] of the same scene and
    /// recomputes the derived quantities (poses, contacts).
    pub fn set_integration_state(&mut self, state: &[f64]) -> Result<(), SimError> {
        let spec = MjtState::mjSTATE_INTEGRATION as u32;
        let needed = self.model.state_size(spec);
        if state.len() != needed {
            return Err(SimError::State {
                got: state.len(),
                needed,
            });
        }
        self.data
            .set_state(state, spec)
            .map_err(SimError::Restore)?;
        self.data.forward();
        Ok(())
    }

    /// Sets the position servos' references, clamped to the joint ranges.
    pub fn set_servo_targets(&mut self, q: &JointVector) {
        let ctrl = self.data.ctrl_mut();
        for (i, &qi) in q.iter().enumerate() {
            let [lo, hi] = self.layout.joint_range[i];
            ctrl[self.layout.actuator[i]] = qi.clamp(lo, hi);
        }
    }

    /// The hand site's pose after the last step.
    pub fn hand_pose(&self) -> Pose {
        let site = self.layout.hand_site;
        Pose::from_mujoco(&self.data.site_xpos()[site], &self.data.site_xmat()[site])
    }

    /// Advances the physics by one timestep and appends the contacts between the arm and
    /// anything else (obstacles, floor) that this step found.
    pub fn step(&mut self, contacts: &mut Vec<ArmContact>) {
        self.data.step();
        let time = self.time();
        let model = &*self.model;
        for (i, contact) in self.data.contact().iter().enumerate() {
            let geoms = [contact.geom1 as usize, contact.geom2 as usize];
            let bodies = geoms.map(|g| model.geom_bodyid()[g] as usize);
            let on_arm = bodies.map(|b| self.layout.is_arm_body(model, b));
            let (arm_body, other_geom) = match on_arm {
                [true, false] => (bodies[0], geoms[1]),
                [false, true] => (bodies[1], geoms[0]),
                _ => continue,
            };
            contacts.push(ArmContact {
                time,
                arm_body,
                other_geom,
                normal_force: self.data.contact_force(i)[0].abs(),
                penetration: -contact.dist,
            });
        }
    }

    pub fn body_name(&self, body: usize) -> String {
        self.model
            .id_to_name(MjtObjBase::mjOBJ_BODY, body)
            .map_or_else(|| format!("body#{body}"), str::to_owned)
    }

    /// The geom's name, or its body's name for an unnamed geom.
    pub fn geom_name(&self, geom: usize) -> String {
        match self.model.id_to_name(MjtObjBase::mjOBJ_GEOM, geom) {
            Some(name) => name.to_owned(),
            None => self.body_name(self.model.geom_bodyid()[geom] as usize),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free_scene() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/scenes/free.xml")
    }

    fn run(sim: &mut ArmSim, steps: usize) -> JointVector {
        let mut target = sim.layout().start_posture(sim.model());
        target[1] += 0.3;
        sim.set_servo_targets(&target);
        let mut contacts = Vec::new();
        for _ in 0..steps {
            sim.step(&mut contacts);
        }
        sim.joint_positions()
    }

    #[test]
    fn a_restored_integration_state_steps_on_identically() {
        let mut sim = ArmSim::load(&free_scene()).unwrap();
        run(&mut sim, 40);
        let saved = sim.integration_state();
        let first = run(&mut sim, 60);
        let mut other = ArmSim::load(&free_scene()).unwrap();
        other.set_integration_state(&saved).unwrap();
        assert_eq!(run(&mut other, 60), first);
        assert!(other.set_integration_state(&saved[1..]).is_err());
    }

    #[test]
    fn tuning_changes_the_servos_and_the_default_changes_nothing() {
        let plain = run(&mut ArmSim::load(&free_scene()).unwrap(), 50);
        let default = ArmSim::load_tuned(&free_scene(), &Tuning::default()).unwrap();
        assert_eq!(run(&mut default.clone(), 50), plain);
        let soft = Tuning {
            kp_scale: 0.25,
            ..Tuning::default()
        };
        let soft = run(&mut ArmSim::load_tuned(&free_scene(), &soft).unwrap(), 50);
        assert!((soft[1] - plain[1]).abs() > 1e-3, "{soft:?} vs {plain:?}");
        let bad = Tuning {
            timestep: Some(-1.0),
            ..Tuning::default()
        };
        assert!(ArmSim::load_tuned(&free_scene(), &bad).is_err());
    }
}
