//! The arm FMU's variable table: the single source of value references, types,
//! causality, start values and units; modelDescription.xml is written from it and the
//! GUID is a hash of it.

use fmi2_cs::model::{ScalarVariable, Start, TableBuilder, ValueType, Variability, table_guid};
use gpdmp_models::arm::HOME;
/// Joints of the arm.
pub const N_JOINTS: usize = 7;
/// The scene the FMU loads unless `scene` says otherwise.
pub const DEFAULT_SCENE: &str = "free";
/// The scenes shipped in `resources/scenes/`, selectable by name.
pub const SCENES: [&str; 3] = ["free", "assembly", "table"];
/// MuJoCo's physics timestep (s), the MJCF's.
pub const DEFAULT_TIMESTEP: f64 = 0.002;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Var {
    Scene,
    Timestep,
    KpScale,
    KvScale,
    /// `q_ref[i + 1]`
    QRef(usize),
    /// `q_meas[i + 1]`
    QMeas(usize),
    /// `qd_meas[i + 1]`
    QdMeas(usize),
    /// `hand.x/.y/.z` for axis 0, 1, 2.
    HandPosition(usize),
    /// `hand.qw/.qx/.qy/.qz` for 0..4.
    HandOrientation(usize),
    Contact,
    ContactForce,
}

pub type Variable = ScalarVariable<Var>;

const AXES: [&str; 3] = ["x", "y", "z"];
const QUATERNION: [&str; 4] = ["qw", "qx", "qy", "qz"];

/// Every variable of the interface; indices are 0-based, names 1-based.
pub fn table() -> Vec<Variable> {
    let mut t = TableBuilder::default();
    t.parameter(
        Var::Scene,
        "scene",
        Variability::Fixed,
        Start::String(DEFAULT_SCENE.into()),
        None,
        "MJCF scene: free, assembly or table (shipped in resources/scenes/), or the path of an MJCF file (absolute, or relative to resources/) that includes the arm",
    );
    t.parameter(
        Var::Timestep,
        "physics.timestep",
        Variability::Fixed,
        Start::Real(DEFAULT_TIMESTEP),
        Some("s"),
        "MuJoCo timestep; every communication step must be a whole number of them",
    );
    t.parameter(
        Var::KpScale,
        "servo.kp_scale",
        Variability::Fixed,
        Start::Real(1.0),
        None,
        "Factor on every position servo's stiffness kp",
    );
    t.parameter(
        Var::KvScale,
        "servo.kv_scale",
        Variability::Fixed,
        Start::Real(1.0),
        None,
        "Factor on every position servo's damping kv",
    );
    for (i, home) in HOME.iter().enumerate() {
        t.input(
            Var::QRef(i),
            format!("q_ref[{}]", i + 1),
            Start::Real(*home),
            Some("rad"),
            "Position servo reference of the joint, clamped to its range; a reference not set during initialisation is the scene's start posture",
        );
    }
    for i in 0..N_JOINTS {
        t.output(
            Var::QMeas(i),
            format!("q_meas[{}]", i + 1),
            ValueType::Real,
            Some("rad"),
            format!("Measured position of joint {}", i + 1),
        );
    }
    for i in 0..N_JOINTS {
        t.output(
            Var::QdMeas(i),
            format!("qd_meas[{}]", i + 1),
            ValueType::Real,
            Some("rad/s"),
            format!("Measured velocity of joint {}", i + 1),
        );
    }
    for (k, axis) in AXES.iter().enumerate() {
        t.output(
            Var::HandPosition(k),
            format!("hand.{axis}"),
            ValueType::Real,
            Some("m"),
            format!("Hand (tool frame) position, {axis}, world frame"),
        );
    }
    for (k, part) in QUATERNION.iter().enumerate() {
        t.output(
            Var::HandOrientation(k),
            format!("hand.{part}"),
            ValueType::Real,
            None,
            format!("Hand orientation quaternion, {part}, world frame"),
        );
    }
    t.output(
        Var::Contact,
        "contact",
        ValueType::Boolean,
        None,
        "The arm touched something other than itself during the last communication step",
    );
    t.output(
        Var::ContactForce,
        "contact_force",
        ValueType::Real,
        Some("N"),
        "Largest normal force of an arm contact during the last communication step",
    );
    t.finish()
}

/// The GUID of the table (see [`table_guid`]).
pub fn guid(table: &[Variable]) -> String {
    table_guid("MujocoArm", table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_are_indices_and_names_unique() {
        let table = table();
        let mut names = std::collections::HashSet::new();
        for (i, v) in table.iter().enumerate() {
            assert_eq!(v.value_reference as usize, i);
            assert!(names.insert(v.name.clone()), "{}", v.name);
        }
        assert_eq!(table.len(), 4 + 3 * N_JOINTS + 3 + 4 + 2);
    }

    #[test]
    fn guid_follows_the_interface() {
        let mut table = table();
        let before = guid(&table);
        assert_eq!(before, guid(&super::table()));
        table[5].name = "q_ref[x]".into();
        assert_ne!(before, guid(&table));
    }
}
