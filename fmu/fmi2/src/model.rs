//! What the generic FMI 2.0 layer needs from a model: its variable table and the
//! safe [`Model`] trait that the C entry points dispatch to.
//!
//! Nothing here is unsafe or C-typed; a model implements [`Model`] in plain Rust.

use std::path::Path;

/// The `causality` attribute of a ScalarVariable (FMI 2.0 §2.2.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
}

/// The `variability` attribute of a ScalarVariable (FMI 2.0 §2.2.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// The `initial` attribute of a ScalarVariable (FMI 2.0 §2.2.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Calculated,
}

/// The four FMI 2.0 value types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValueType {
    Real,
    Integer,
    Boolean,
    String,
}

/// A start value; variables with `initial = calculated` have none.
#[derive(Clone, Debug, PartialEq)]
pub enum Start {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
    /// No start value, of the given type.
    None(ValueType),
}

impl Start {
    /// The value type this start value belongs to.
    pub fn value_type(&self) -> ValueType {
        match self {
            Start::Real(_) => ValueType::Real,
            Start::Integer(_) => ValueType::Integer,
            Start::Boolean(_) => ValueType::Boolean,
            Start::String(_) => ValueType::String,
            Start::None(value_type) => *value_type,
        }
    }
}

/// One ScalarVariable of modelDescription.xml; `id` is the model's own name for it.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarVariable<Id> {
    pub id: Id,
    pub name: String,
    pub value_reference: u32,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Initial,
    pub start: Start,
    pub unit: Option<&'static str>,
    pub description: String,
}

impl<Id> ScalarVariable<Id> {
    pub fn value_type(&self) -> ValueType {
        self.start.value_type()
    }
}

/// Builds a variable table in order, assigning value references 0, 1, 2, … (the
/// layer dispatches on `value_reference` as an index). `initial` follows from the
/// causality (outputs calculated, the rest exact) and the variability of inputs and
/// outputs from the type (FMI 2.0 §2.2.7: only Real variables may be continuous).
pub struct TableBuilder<Id>(Vec<ScalarVariable<Id>>);

impl<Id> Default for TableBuilder<Id> {
    fn default() -> Self {
        Self(Vec::new())
    }
}

impl<Id> TableBuilder<Id> {
    pub fn parameter(
        &mut self,
        id: Id,
        name: impl Into<String>,
        variability: Variability,
        start: Start,
        unit: Option<&'static str>,
        description: impl Into<String>,
    ) {
        self.push(
            id,
            name,
            Causality::Parameter,
            variability,
            start,
            unit,
            description,
        );
    }

    pub fn input(
        &mut self,
        id: Id,
        name: impl Into<String>,
        start: Start,
        unit: Option<&'static str>,
        description: impl Into<String>,
    ) {
        let variability = Self::by_type(start.value_type());
        self.push(
            id,
            name,
            Causality::Input,
            variability,
            start,
            unit,
            description,
        );
    }

    pub fn output(
        &mut self,
        id: Id,
        name: impl Into<String>,
        value_type: ValueType,
        unit: Option<&'static str>,
        description: impl Into<String>,
    ) {
        let variability = Self::by_type(value_type);
        let start = Start::None(value_type);
        self.push(
            id,
            name,
            Causality::Output,
            variability,
            start,
            unit,
            description,
        );
    }

    /// The table, value references equal to indices.
    pub fn finish(self) -> Vec<ScalarVariable<Id>> {
        self.0
    }

    fn by_type(value_type: ValueType) -> Variability {
        if value_type == ValueType::Real {
            Variability::Continuous
        } else {
            Variability::Discrete
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        id: Id,
        name: impl Into<String>,
        causality: Causality,
        variability: Variability,
        start: Start,
        unit: Option<&'static str>,
        description: impl Into<String>,
    ) {
        let initial = match causality {
            Causality::Output => Initial::Calculated,
            Causality::Parameter | Causality::Input => Initial::Exact,
        };
        let value_reference = self.0.len() as u32;
        self.0.push(ScalarVariable {
            id,
            name: name.into(),
            value_reference,
            causality,
            variability,
            initial,
            start,
            unit,
            description: description.into(),
        });
    }
}

/// Severity of a failed model call, mapped to `fmi2Discard`, `fmi2Error`, `fmi2Fatal`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// The call was refused but the instance is unchanged and usable (`fmi2Discard`).
    Discard,
    /// The call failed (`fmi2Error`).
    Error,
}

/// The error a model reports: its own typed error, boxed so that the layer can log it
/// without knowing the model's error type.
pub type ModelError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// A failed model call: its severity and the model's error, whose message the layer
/// logs (FMI 2.0 §2.1.5, `fmi2CallbackLogger`).
#[derive(Debug, thiserror::Error)]
#[error("{error}")]
pub struct Failure {
    pub severity: Severity,
    #[source]
    pub error: ModelError,
}

impl Failure {
    /// The call failed (`fmi2Error`) with this error.
    pub fn error(error: impl Into<ModelError>) -> Self {
        Self {
            severity: Severity::Error,
            error: error.into(),
        }
    }
    /// The call was refused with this error and the instance is unchanged (`fmi2Discard`).
    pub fn discard(error: impl Into<ModelError>) -> Self {
        Self {
            severity: Severity::Discard,
            error: error.into(),
        }
    }
}

/// Log categories declared in modelDescription.xml; `LogCategories` there lists
/// [`LogCategory::ALL`] in this order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogCategory {
    /// Calls answered with `fmi2Error` or `fmi2Discard`.
    StatusError,
    /// Problems reported without failing the call, logged with status `fmi2Warning`.
    StatusWarning,
    /// What the model did during a call (the model's own event messages).
    Events,
}

impl LogCategory {
    pub const ALL: [LogCategory; 3] = [
        LogCategory::StatusError,
        LogCategory::StatusWarning,
        LogCategory::Events,
    ];

    pub fn name(self) -> &'static str {
        match self {
            LogCategory::StatusError => "logStatusError",
            LogCategory::StatusWarning => "logStatusWarning",
            LogCategory::Events => "logEvents",
        }
    }

    /// A description that fits any model; [`Model::log_category_description`] may
    /// say more.
    pub fn description(self) -> &'static str {
        match self {
            LogCategory::StatusError => {
                "Calls that return fmi2Error, fmi2Discard or fmi2Fatal, with the reason"
            }
            LogCategory::StatusWarning => {
                "Problems that do not fail the call (it returns fmi2OK), logged with status fmi2Warning"
            }
            LogCategory::Events => "What the model did during a call",
        }
    }
}

/// Messages a model call emits besides its result: warnings and events. Warnings are
/// logged with status `fmi2Warning`, but a call that completed still returns `fmi2OK`:
/// engines treat `fmi2Warning` from `fmi2DoStep` as a failed step, and every message
/// carries its own status through the logger callback (FMI 2.0 §2.1.5).
///
/// A side effect of a completed call that failed (saving what was learned) is an
/// [`Notes::errors`] line: logged with status `fmi2Error`, category `logStatusError`,
/// while the call still returns `fmi2OK` — `fmi2Discard` would claim the step was not
/// computed (FMI 2.0 §4.2.3), and `fmi2Error` would end the instance that holds the
/// unsaved data. The model answers for it again at [`Model::terminate`].
#[derive(Debug, Default)]
pub struct Notes {
    pub warnings: Vec<String>,
    pub events: Vec<String>,
    pub errors: Vec<String>,
}

impl Notes {
    pub fn warn(&mut self, message: impl Into<String>) {
        self.warnings.push(message.into());
    }
    pub fn event(&mut self, message: impl Into<String>) {
        self.events.push(message.into());
    }
    pub fn error(&mut self, message: impl Into<String>) {
        self.errors.push(message.into());
    }
}

/// A model exported through the FMI 2.0 Co-Simulation layer.
///
/// Value references index [`Model::variables`]; the layer checks type, causality
/// and the instance state before calling a getter or setter, so the model only
/// validates values.
pub trait Model: Sized + Send + Clone {
    /// The model's own name for a variable.
    type Id: Copy + PartialEq + std::fmt::Debug;

    /// The GUID written into modelDescription.xml and checked by `fmi2Instantiate`.
    fn guid() -> String;

    /// The first 8 bytes of a serialised FMU state (`fmi2SerializeFMUstate`), so that
    /// bytes from another model are refused before the GUID is even compared.
    const STATE_MAGIC: [u8; 8];

    /// The description of a log category in modelDescription.xml.
    fn log_category_description(category: LogCategory) -> &'static str {
        category.description()
    }

    /// `ModelStructure/Outputs` (FMI 2.0 §2.2.8): the inputs an output depends on
    /// directly, at the same communication point; `None` leaves `dependencies` out
    /// (it may depend on every input).
    fn output_dependencies(_output: Self::Id) -> Option<Vec<Self::Id>> {
        None
    }

    /// `ModelStructure/InitialUnknowns` (FMI 2.0 §2.2.8): the inputs and exact
    /// parameters an output's value at the end of Initialization Mode is computed
    /// from; `None` leaves `dependencies` out (it may depend on every known).
    fn initial_dependencies(_output: Self::Id) -> Option<Vec<Self::Id>> {
        None
    }

    /// Every variable, with `value_reference` equal to its index.
    fn variables(&self) -> &[ScalarVariable<Self::Id>];

    /// A new instance with start values. `resources` is the unpacked `resources/`
    /// folder of the FMU, if the importer gave one.
    fn instantiate(resources: Option<&Path>) -> Result<Self, Failure>;

    /// Back to start values (`fmi2Reset`), keeping the resource folder.
    fn reset(&mut self) -> Result<(), Failure>;

    /// Called before every `fmi2Get*` in Initialization Mode, so the outputs read there
    /// are the values they will have at `fmi2ExitInitializationMode`, computed from the
    /// parameters and inputs set so far (FMI 2.0 §2.2.8, InitialUnknowns; §4.2.4).
    fn update_initial_outputs(&mut self, notes: &mut Notes) -> Result<(), Failure>;

    /// Called by `fmi2Terminate`: the last chance to finish what the model owes (a
    /// failure answers `fmi2Error`, so the master learns of it before freeing).
    fn terminate(&mut self, _notes: &mut Notes) -> Result<(), Failure> {
        Ok(())
    }

    /// Called by `fmi2ExitInitializationMode`: parameters are final.
    fn exit_initialization(&mut self, notes: &mut Notes) -> Result<(), Failure>;

    /// One communication step from `time` to `time + step` (`fmi2DoStep`).
    fn do_step(&mut self, time: f64, step: f64, notes: &mut Notes) -> Result<(), Failure>;

    fn get_real(&self, id: Self::Id) -> f64;
    fn get_integer(&self, id: Self::Id) -> i32;
    fn get_boolean(&self, id: Self::Id) -> bool;
    fn get_string(&self, id: Self::Id) -> &str;
    fn set_real(&mut self, id: Self::Id, value: f64) -> Result<(), Failure>;
    fn set_integer(&mut self, id: Self::Id, value: i32) -> Result<(), Failure>;
    fn set_boolean(&mut self, id: Self::Id, value: bool) -> Result<(), Failure>;
    fn set_string(&mut self, id: Self::Id, value: &str) -> Result<(), Failure>;

    /// The complete state as bytes (`fmi2SerializeFMUstate`); `fmi2GetFMUstate`
    /// keeps a clone instead.
    fn to_bytes(&self) -> Result<Vec<u8>, Failure>;
    /// The state [`Model::to_bytes`] wrote, rebuilt in this instance's environment
    /// (its resource folder).
    fn restore(&self, bytes: &[u8]) -> Result<Self, Failure>;
}

/// The GUID of an interface: a SHA-256 of the model's name and of every attribute of
/// its table (descriptions included), in the 8-4-4-4-12 form. Any change of the
/// interface changes it, and the modelDescription.xml written from the same table
/// carries the same value, so `fmi2Instantiate` refuses a binary that does not match.
pub fn table_guid<Id>(model_name: &str, table: &[ScalarVariable<Id>]) -> String {
    use sha2::{Digest, Sha256};
    let mut hash = Sha256::new();
    hash.update(format!("{model_name}/FMI2-CS\n").as_bytes());
    for v in table {
        let row = format!(
            "{}|{}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{}\n",
            v.value_reference,
            v.name,
            v.value_type(),
            v.causality,
            v.variability,
            v.initial,
            v.start,
            v.unit,
            v.description
        );
        hash.update(row.as_bytes());
    }
    let hex: String = hash
        .finalize()
        .iter()
        .take(16)
        .map(|b| format!("{b:02x}"))
        .collect();
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}
