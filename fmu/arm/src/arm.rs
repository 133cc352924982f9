//! The arm model behind the FMI layer: parameters, servo references, the MuJoCo
//! simulation and the outputs of the last communication step.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use fmi2_cs::model::{Failure, LogCategory, Model, Notes, ScalarVariable};
use gpdmp_arm_sim::sim::{ArmContact, ArmSim, JointVector, Tuning};
use serde::{Deserialize, Serialize};

use crate::error::ArmError;
use crate::variables::{self, DEFAULT_SCENE, DEFAULT_TIMESTEP, N_JOINTS, SCENES, Var, Variable};

/// The parameters, as set through FMI.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Settings {
    scene: String,
    timestep: f64,
    kp_scale: f64,
    kv_scale: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            scene: DEFAULT_SCENE.into(),
            timestep: DEFAULT_TIMESTEP,
            kp_scale: 1.0,
            kv_scale: 1.0,
        }
    }
}

impl Settings {
    /// The MJCF's own settings stay untouched (and bit-identical to the host's) unless
    /// a parameter differs from its start value.
    fn tuning(&self) -> Tuning {
        Tuning {
            timestep: (self.timestep != DEFAULT_TIMESTEP).then_some(self.timestep),
            kp_scale: self.kp_scale,
            kv_scale: self.kv_scale,
        }
    }
}

/// What a saved FMU state holds besides MuJoCo's integration state.
#[derive(Serialize, Deserialize)]
struct Saved {
    settings: Settings,
    q_ref: JointVector,
    q_ref_set: [bool; N_JOINTS],
    contact: bool,
    contact_force: f64,
    physics: Vec<f64>,
}

/// One arm FMU instance.
#[derive(Clone)]
pub struct Arm {
    table: Arc<Vec<Variable>>,
    resources: Option<PathBuf>,
    settings: Settings,
    sim: ArmSim,
    q_ref: JointVector,
    /// Which references the importer set; the others follow the scene's start posture.
    q_ref_set: [bool; N_JOINTS],
    contact: bool,
    contact_force: f64,
    contacts: Vec<ArmContact>,
}

/// The MJCF file a `scene` value names: a shipped scene, or a path (relative paths
/// are inside `resources/`).
fn scene_path(resources: Option<&Path>, scene: &str) -> Result<PathBuf, Failure> {
    let path = if SCENES.contains(&scene) {
        let Some(resources) = resources else {
            return Err(Failure::error(ArmError::NoResources(scene.to_owned())));
        };
        resources.join("scenes").join(format!("{scene}.xml"))
    } else if scene.is_empty() {
        return Err(Failure::error(ArmError::NoScene));
    } else {
        let path = Path::new(scene);
        match resources {
            Some(resources) if path.is_relative() => resources.join(path),
            _ => path.to_path_buf(),
        }
    };
    if !path.is_file() {
        return Err(Failure::error(ArmError::MissingScene(path)));
    }
    Ok(path)
}

fn load(resources: Option<&Path>, settings: &Settings) -> Result<ArmSim, Failure> {
    let path = scene_path(resources, &settings.scene)?;
    ArmSim::load_tuned(&path, &settings.tuning()).map_err(|source| {
        Failure::error(ArmError::Scene {
            scene: settings.scene.clone(),
            source,
        })
    })
}

impl Arm {
    /// References not set by the importer follow the scene's start posture.
    fn adopt_start_posture(&mut self) {
        let start = self.sim.layout().start_posture(self.sim.model());
        for ((q, set), start) in self.q_ref.iter_mut().zip(self.q_ref_set).zip(start) {
            if !set {
                *q = start;
            }
        }
    }

    fn with_sim(&self, settings: Settings, sim: ArmSim) -> Self {
        let mut arm = Self {
            table: Arc::clone(&self.table),
            resources: self.resources.clone(),
            settings,
            sim,
            q_ref: self.q_ref,
            q_ref_set: self.q_ref_set,
            contact: false,
            contact_force: 0.0,
            contacts: Vec::new(),
        };
        arm.adopt_start_posture();
        arm
    }

    fn set_setting(&mut self, id: Var, value: f64) -> Result<(), Failure> {
        let mut settings = self.settings.clone();
        match id {
            Var::Timestep => settings.timestep = value,
            Var::KpScale => settings.kp_scale = value,
            _ => settings.kv_scale = value,
        }
        // Load now, so that a bad value is refused by the call that sets it.
        let sim = load(self.resources.as_deref(), &settings)?;
        *self = self.with_sim(settings, sim);
        Ok(())
    }
}

impl Model for Arm {
    type Id = Var;

    const STATE_MAGIC: [u8; 8] = *b"MJARMST1";

    fn guid() -> String {
        variables::guid(&variables::table())
    }

    fn log_category_description(category: LogCategory) -> &'static str {
        match category {
            LogCategory::Events => "Contacts of the arm beginning and ending",
            _ => category.description(),
        }
    }

    /// No output feeds through from an input: `q_ref` acts in the next step, so the
    /// loop with a controller has no algebraic loop.
    fn output_dependencies(_output: Var) -> Option<Vec<Var>> {
        Some(Vec::new())
    }

    /// At the end of Initialization Mode the arm rests in the scene's start posture and
    /// touches nothing.
    fn initial_dependencies(output: Var) -> Option<Vec<Var>> {
        Some(match output {
            Var::Contact | Var::ContactForce => Vec::new(),
            _ => vec![Var::Scene],
        })
    }

    fn variables(&self) -> &[ScalarVariable<Var>] {
        &self.table
    }

    /// Loads the default scene, so that an FMU with a missing or broken scene fails here.
    fn instantiate(resources: Option<&Path>) -> Result<Self, Failure> {
        let settings = Settings::default();
        let sim = load(resources, &settings)?;
        let mut arm = Self {
            table: Arc::new(variables::table()),
            resources: resources.map(Path::to_path_buf),
            settings,
            sim,
            q_ref: [0.0; N_JOINTS],
            q_ref_set: [false; N_JOINTS],
            contact: false,
            contact_force: 0.0,
            contacts: Vec::new(),
        };
        arm.adopt_start_posture();
        Ok(arm)
    }

    fn reset(&mut self) -> Result<(), Failure> {
        *self = Self::instantiate(self.resources.as_deref())?;
        Ok(())
    }

    /// The outputs in Initialization Mode are those of the loaded scene at rest in its
    /// start posture, which every setter keeps current: nothing to recompute.
    fn update_initial_outputs(&mut self, _notes: &mut Notes) -> Result<(), Failure> {
        Ok(())
    }

    /// The arm starts at rest in the scene's start posture, servos at `q_ref`.
    fn exit_initialization(&mut self, _notes: &mut Notes) -> Result<(), Failure> {
        self.sim.reset();
        self.sim.set_servo_targets(&self.q_ref);
        Ok(())
    }

    /// MuJoCo steps of the physics timestep that end exactly on `time + step`, the
    /// servos holding `q_ref` (as the host's control step does).
    fn do_step(&mut self, _time: f64, step: f64, notes: &mut Notes) -> Result<(), Failure> {
        let dt = self.sim.timestep();
        let substeps = (step / dt).round();
        if substeps < 1.0 || (substeps * dt - step).abs() > 1e-9 * step.max(dt) {
            return Err(Failure::error(ArmError::StepSize { step, dt }));
        }
        self.sim.set_servo_targets(&self.q_ref);
        self.contacts.clear();
        for _ in 0..substeps as usize {
            self.sim.step(&mut self.contacts);
        }
        let strongest = self
            .contacts
            .iter()
            .max_by(|a, b| a.normal_force.total_cmp(&b.normal_force));
        let touching = strongest.is_some();
        match (self.contact, strongest) {
            (false, Some(c)) => notes.event(format!(
                "contact began: {} touches {} ({:.3} N)",
                self.sim.body_name(c.arm_body),
                self.sim.geom_name(c.other_geom),
                c.normal_force
            )),
            (true, None) => notes.event("contact ended"),
            _ => {}
        }
        self.contact = touching;
        self.contact_force = strongest.map_or(0.0, |c| c.normal_force);
        Ok(())
    }

    fn get_real(&self, id: Var) -> f64 {
        match id {
            Var::Timestep => self.settings.timestep,
            Var::KpScale => self.settings.kp_scale,
            Var::KvScale => self.settings.kv_scale,
            Var::QRef(i) => self.q_ref[i],
            Var::QMeas(i) => self.sim.joint_positions()[i],
            Var::QdMeas(i) => self.sim.joint_velocities()[i],
            Var::HandPosition(k) => self.sim.hand_pose().position[k],
            Var::HandOrientation(k) => self.sim.hand_pose().quaternion_wxyz()[k],
            Var::ContactForce => self.contact_force,
            Var::Scene | Var::Contact => f64::NAN,
        }
    }

    fn get_integer(&self, _id: Var) -> i32 {
        0
    }

    fn get_boolean(&self, _id: Var) -> bool {
        self.contact
    }

    fn get_string(&self, _id: Var) -> &str {
        &self.settings.scene
    }

    fn set_real(&mut self, id: Var, value: f64) -> Result<(), Failure> {
        if !value.is_finite() {
            return Err(Failure::error(ArmError::NotFinite(value)));
        }
        match id {
            Var::QRef(i) => {
                self.q_ref[i] = value;
                self.q_ref_set[i] = true;
                Ok(())
            }
            _ => self.set_setting(id, value),
        }
    }

    fn set_integer(&mut self, _id: Var, _value: i32) -> Result<(), Failure> {
        Err(Failure::error(ArmError::NoIntegers))
    }

    fn set_boolean(&mut self, _id: Var, _value: bool) -> Result<(), Failure> {
        Err(Failure::error(ArmError::BooleanIsOutput))
    }

    /// Loads the scene at once, so that a missing or broken file is refused here with
    /// MuJoCo's message, and the old scene is kept.
    fn set_string(&mut self, _id: Var, value: &str) -> Result<(), Failure> {
        let settings = Settings {
            scene: value.to_owned(),
            ..self.settings.clone()
        };
        let sim = load(self.resources.as_deref(), &settings)?;
        *self = self.with_sim(settings, sim);
        Ok(())
    }

    fn to_bytes(&self) -> Result<Vec<u8>, Failure> {
        let saved = Saved {
            settings: self.settings.clone(),
            q_ref: self.q_ref,
            q_ref_set: self.q_ref_set,
            contact: self.contact,
            contact_force: self.contact_force,
            physics: self.sim.integration_state().into_vec(),
        };
        serde_json::to_vec(&saved).map_err(|e| Failure::error(ArmError::StateUnwritable(e)))
    }

    /// Reloads the saved scene from this instance's resources and restores MuJoCo's
    /// integration state into it.
    fn restore(&self, bytes: &[u8]) -> Result<Self, Failure> {
        let saved: Saved =
            serde_json::from_slice(bytes).map_err(|e| Failure::error(ArmError::NotAState(e)))?;
        let mut sim = load(self.resources.as_deref(), &saved.settings)?;
        sim.set_integration_state(&saved.physics)
            .map_err(|e| Failure::error(ArmError::Restore(e)))?;
        Ok(Self {
            table: Arc::clone(&self.table),
            resources: self.resources.clone(),
            settings: saved.settings,
            sim,
            q_ref: saved.q_ref,
            q_ref_set: saved.q_ref_set,
            contact: saved.contact,
            contact_force: saved.contact_force,
            contacts: Vec::new(),
        })
    }
}
