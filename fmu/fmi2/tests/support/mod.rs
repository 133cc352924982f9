//! A small model for the layer's own tests: `y` integrates `gain * u` over each step
//! while `enabled`; `steps` counts the steps. It exercises every value type and every
//! way a model call can fail.

use std::path::Path;

use fmi2_cs::model::{
    Causality, Failure, Initial, Model, Notes, ScalarVariable, Start, ValueType, Variability,
};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Var {
    Gain,
    U,
    Enabled,
    Label,
    Y,
    Steps,
}

pub const GUID: &str = "{5e1f3c4a-0000-4000-8000-layer-tests}";

#[derive(Clone, Debug)]
pub struct Integrator {
    table: Vec<ScalarVariable<Var>>,
    gain: f64,
    u: f64,
    enabled: bool,
    label: String,
    y: f64,
    steps: i32,
}

fn variable(
    id: Var,
    name: &str,
    causality: Causality,
    variability: Variability,
    start: Start,
) -> ScalarVariable<Var> {
    ScalarVariable {
        id,
        name: name.to_owned(),
        value_reference: id as u32,
        causality,
        variability,
        initial: if matches!(start, Start::None(_)) {
            Initial::Calculated
        } else {
            Initial::Exact
        },
        start,
        unit: None,
        description: String::new(),
    }
}

pub fn table() -> Vec<ScalarVariable<Var>> {
    use Causality::*;
    use Variability::*;
    vec![
        variable(Var::Gain, "gain", Parameter, Tunable, Start::Real(2.0)),
        variable(Var::U, "u", Input, Continuous, Start::Real(0.0)),
        variable(
            Var::Enabled,
            "enabled",
            Input,
            Discrete,
            Start::Boolean(true),
        ),
        variable(
            Var::Label,
            "label",
            Parameter,
            Fixed,
            Start::String("x".into()),
        ),
        variable(
            Var::Y,
            "y",
            Output,
            Continuous,
            Start::None(ValueType::Real),
        ),
        variable(
            Var::Steps,
            "steps",
            Output,
            Discrete,
            Start::None(ValueType::Integer),
        ),
    ]
}

impl Model for Integrator {
    type Id = Var;
    const STATE_MAGIC: [u8; 8] = *b"TESTST01";

    fn guid() -> String {
        GUID.to_owned()
    }

    fn variables(&self) -> &[ScalarVariable<Var>] {
        &self.table
    }

    fn instantiate(_resources: Option<&Path>) -> Result<Self, Failure> {
        Ok(Self {
            table: table(),
            gain: 2.0,
            u: 0.0,
            enabled: true,
            label: "x".into(),
            y: 0.0,
            steps: 0,
        })
    }

    fn reset(&mut self) -> Result<(), Failure> {
        *self = Self::instantiate(None)?;
        Ok(())
    }

    /// `y` and `steps` are state, current whatever was set.
    fn update_initial_outputs(&mut self, _notes: &mut Notes) -> Result<(), Failure> {
        Ok(())
    }

    fn exit_initialization(&mut self, _notes: &mut Notes) -> Result<(), Failure> {
        if self.label == "fail" {
            return Err(Failure::error("label `fail` fails initialisation"));
        }
        Ok(())
    }

    fn do_step(&mut self, _time: f64, step: f64, notes: &mut Notes) -> Result<(), Failure> {
        match self.label.as_str() {
            "panic" => panic!("the label asked for a panic"),
            "discard" => return Err(Failure::discard("the label asked for a discard")),
            _ => {}
        }
        if self.enabled {
            self.y += self.gain * self.u * step;
        }
        self.steps += 1;
        if self.y.abs() > 100.0 {
            notes.warn("y is above 100");
        }
        notes.event(format!("step {}", self.steps));
        Ok(())
    }

    fn get_real(&self, id: Var) -> f64 {
        match id {
            Var::Gain => self.gain,
            Var::U => self.u,
            _ => self.y,
        }
    }
    fn get_integer(&self, _id: Var) -> i32 {
        self.steps
    }
    fn get_boolean(&self, _id: Var) -> bool {
        self.enabled
    }
    fn get_string(&self, _id: Var) -> &str {
        &self.label
    }
    fn set_real(&mut self, id: Var, value: f64) -> Result<(), Failure> {
        if !value.is_finite() {
            return Err(Failure::error(format!("{value} is not finite")));
        }
        match id {
            Var::Gain => self.gain = value,
            _ => self.u = value,
        }
        Ok(())
    }
    fn set_integer(&mut self, _id: Var, _value: i32) -> Result<(), Failure> {
        Err(Failure::error("no integer may be set"))
    }
    fn set_boolean(&mut self, _id: Var, value: bool) -> Result<(), Failure> {
        self.enabled = value;
        Ok(())
    }
    fn set_string(&mut self, _id: Var, value: &str) -> Result<(), Failure> {
        self.label = value.to_owned();
        Ok(())
    }

    fn to_bytes(&self) -> Result<Vec<u8>, Failure> {
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&self.gain.to_le_bytes());
        bytes.extend_from_slice(&self.u.to_le_bytes());
        bytes.extend_from_slice(&self.y.to_le_bytes());
        bytes.extend_from_slice(&self.steps.to_le_bytes());
        bytes.push(self.enabled as u8);
        bytes.extend_from_slice(self.label.as_bytes());
        Ok(bytes)
    }

    fn restore(&self, bytes: &[u8]) -> Result<Self, Failure> {
        if bytes.len() < 29 {
            return Err(Failure::error("state too short"));
        }
        let f = |i: usize| f64::from_le_bytes(bytes[i..i + 8].try_into().unwrap());
        let label =
            std::str::from_utf8(&bytes[29..]).map_err(|_| Failure::error("label is not UTF-8"))?;
        Ok(Self {
            table: table(),
            gain: f(0),
            u: f(8),
            y: f(16),
            steps: i32::from_le_bytes(bytes[24..28].try_into().unwrap()),
            enabled: bytes[28] != 0,
            label: label.to_owned(),
        })
    }
}
