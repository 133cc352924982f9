//! Loading `GpDmp.fmu` through the `fmi` crate (FMI 2.0 Co-Simulation) and typed access to
//! its variables, looked up by name in its modelDescription.xml (docs/design.md §3).

use std::collections::HashMap;
use std::ffi::CString;
use std::path::Path;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::schema::ScalarVariableElement;
use fmi::traits::{FmiImport, FmiInstance};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum FmuError {
    #[error(
        "FMU not found at {0}: build it with `cargo run --release -p gpdmp-packaging --bin package-fmu`"
    )]
    Missing(String),
    #[error("cannot import FMU {path}: {source}")]
    Import {
        path: String,
        #[source]
        source: fmi::Error,
    },
    #[error("the FMU has no variable `{0}` (see docs/design.md §3 for the contract)")]
    UnknownVariable(String),
    #[error("variable `{name}` is {actual}, not {expected}")]
    WrongType {
        name: String,
        expected: VariableType,
        actual: VariableType,
    },
    #[error("`{value}` is not a valid {kind} value for `{name}`")]
    BadValue {
        name: String,
        kind: VariableType,
        value: String,
    },
    #[error("{call} failed: {source} (the FMU's log above says why)")]
    Call {
        call: &'static str,
        #[source]
        source: fmi::fmi2::Fmi2Error,
    },
}

/// The FMI 2.0 scalar types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VariableType {
    Real,
    Integer,
    Boolean,
    String,
}

impl std::fmt::Display for VariableType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Real => "Real",
            Self::Integer => "Integer",
            Self::Boolean => "Boolean",
            Self::String => "String",
        })
    }
}

/// A variable's value reference and type, from the model description.
#[derive(Debug, Clone, Copy)]
pub struct Variable {
    pub value_reference: u32,
    pub kind: VariableType,
}

/// A parameter value given by name on the command line or in an experiment, typed when it
/// is applied from the variable's declared type.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// One Co-Simulation instance of an imported FMU.
///
/// Field order matters: the instance is dropped (fmi2FreeInstance) before the import,
/// whose drop deletes the unpacked binaries and resources.
pub struct Fmu {
    instance: InstanceCS,
    variables: HashMap<String, Variable>,
    /// Never read: owning it keeps the unpacked binary and resources on disk.
    _import: Fmi2Import,
}

fn call<T>(name: &'static str, r: Result<T, fmi::fmi2::Fmi2Error>) -> Result<T, FmuError> {
    r.map_err(|source| FmuError::Call { call: name, source })
}

impl Fmu {
    /// Unpacks the FMU and instantiates it for Co-Simulation.
    pub fn load(path: &Path, instance_name: &str) -> Result<Self, FmuError> {
        if !path.is_file() {
            return Err(FmuError::Missing(path.display().to_string()));
        }
        install_log_printer();
        let import: Fmi2Import =
            fmi::import::from_path(path).map_err(|source| FmuError::Import {
                path: path.display().to_string(),
                source,
            })?;
        let variables = import
            .model_description()
            .get_model_variables()
            .map(|v| {
                let kind = match v.elem {
                    ScalarVariableElement::Real(_) => VariableType::Real,
                    ScalarVariableElement::Integer(_) | ScalarVariableElement::Enumeration => {
                        VariableType::Integer
                    }
                    ScalarVariableElement::Boolean(_) => VariableType::Boolean,
                    ScalarVariableElement::String => VariableType::String,
                };
                let variable = Variable {
                    value_reference: v.value_reference,
                    kind,
                };
                (v.name.clone(), variable)
            })
            .collect();
        let instance = import
            .instantiate_cs(instance_name, false, true)
            .map_err(|source| FmuError::Import {
                path: path.display().to_string(),
                source,
            })?;
        Ok(Self {
            instance,
            variables,
            _import: import,
        })
    }

    /// The variable `name` with the expected type.
    pub fn variable(&self, name: &str, expected: VariableType) -> Result<Variable, FmuError> {
        let v = *self
            .variables
            .get(name)
            .ok_or_else(|| FmuError::UnknownVariable(name.to_owned()))?;
        if v.kind != expected {
            return Err(FmuError::WrongType {
                name: name.to_owned(),
                expected,
                actual: v.kind,
            });
        }
        Ok(v)
    }

    /// The variable's declared type.
    pub fn variable_type(&self, name: &str) -> Result<VariableType, FmuError> {
        self.variables
            .get(name)
            .map(|v| v.kind)
            .ok_or_else(|| FmuError::UnknownVariable(name.to_owned()))
    }

    /// Value references of several variables of one type, in order.
    pub fn value_references(
        &self,
        names: &[String],
        kind: VariableType,
    ) -> Result<Vec<u32>, FmuError> {
        names
            .iter()
            .map(|n| self.variable(n, kind).map(|v| v.value_reference))
            .collect()
    }

    /// setupExperiment + enterInitializationMode: parameters may be set after this too.
    pub fn enter_initialization(&mut self, start_time: f64) -> Result<(), FmuError> {
        call(
            "fmi2SetupExperiment/fmi2EnterInitializationMode",
            FmiInstance::enter_initialization_mode(&mut self.instance, None, start_time, None),
        )?;
        Ok(())
    }

    pub fn exit_initialization(&mut self) -> Result<(), FmuError> {
        call(
            "fmi2ExitInitializationMode",
            FmiInstance::exit_initialization_mode(&mut self.instance),
        )?;
        Ok(())
    }

    /// fmi2DoStep from `time` over `step`.
    pub fn do_step(&mut self, time: f64, step: f64) -> Result<(), FmuError> {
        call("fmi2DoStep", self.instance.do_step(time, step, true))?;
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<(), FmuError> {
        call("fmi2Terminate", FmiInstance::terminate(&mut self.instance))?;
        Ok(())
    }

    pub fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmuError> {
        call("fmi2SetReal", self.instance.set_real(vrs, values))?;
        Ok(())
    }

    pub fn get_reals(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), FmuError> {
        call("fmi2GetReal", self.instance.get_real(vrs, values))?;
        Ok(())
    }

    pub fn set_booleans(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), FmuError> {
        let raw: Vec<i32> = values.iter().map(|&b| i32::from(b)).collect();
        call("fmi2SetBoolean", self.instance.set_boolean(vrs, &raw))?;
        Ok(())
    }

    pub fn get_booleans(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<(), FmuError> {
        let mut raw = vec![0; vrs.len()];
        call("fmi2GetBoolean", self.instance.get_boolean(vrs, &mut raw))?;
        for (v, r) in values.iter_mut().zip(raw) {
            *v = r != 0;
        }
        Ok(())
    }

    pub fn get_integers(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<(), FmuError> {
        call("fmi2GetInteger", self.instance.get_integer(vrs, values))?;
        Ok(())
    }

    pub fn get_real(&mut self, name: &str) -> Result<f64, FmuError> {
        let vr = self.variable(name, VariableType::Real)?.value_reference;
        let mut v = [0.0];
        self.get_reals(&[vr], &mut v)?;
        Ok(v[0])
    }

    pub fn get_integer(&mut self, name: &str) -> Result<i32, FmuError> {
        let vr = self.variable(name, VariableType::Integer)?.value_reference;
        let mut v = [0];
        self.get_integers(&[vr], &mut v)?;
        Ok(v[0])
    }

    pub fn get_boolean(&mut self, name: &str) -> Result<bool, FmuError> {
        let vr = self.variable(name, VariableType::Boolean)?.value_reference;
        let mut v = [false];
        self.get_booleans(&[vr], &mut v)?;
        Ok(v[0])
    }

    /// Sets any variable by name; the value's type must match the declared one.
    pub fn set(&mut self, name: &str, value: &Value) -> Result<(), FmuError> {
        let kind = match value {
            Value::Real(_) => VariableType::Real,
            Value::Integer(_) => VariableType::Integer,
            Value::Boolean(_) => VariableType::Boolean,
            Value::String(_) => VariableType::String,
        };
        let vr = self.variable(name, kind)?.value_reference;
        match value {
            Value::Real(v) => self.set_reals(&[vr], &[*v]),
            Value::Integer(v) => {
                call("fmi2SetInteger", self.instance.set_integer(&[vr], &[*v]))?;
                Ok(())
            }
            Value::Boolean(v) => self.set_booleans(&[vr], &[*v]),
            Value::String(v) => {
                let c = CString::new(v.as_str()).map_err(|_| FmuError::BadValue {
                    name: name.to_owned(),
                    kind,
                    value: v.clone(),
                })?;
                call("fmi2SetString", self.instance.set_string(&[vr], &[c]))
            }
        }
    }

    /// Parses `text` as a value of the variable's declared type.
    pub fn parse_value(&self, name: &str, text: &str) -> Result<Value, FmuError> {
        let kind = self.variable_type(name)?;
        let bad = || FmuError::BadValue {
            name: name.to_owned(),
            kind,
            value: text.to_owned(),
        };
        Ok(match kind {
            VariableType::Real => Value::Real(text.parse().map_err(|_| bad())?),
            VariableType::Integer => Value::Integer(text.parse().map_err(|_| bad())?),
            VariableType::Boolean => Value::Boolean(match text {
                "true" | "1" => true,
                "false" | "0" => false,
                _ => return Err(bad()),
            }),
            VariableType::String => Value::String(text.to_owned()),
        })
    }
}

/// Prints the FMU's log messages (delivered by `fmi` through the `log` crate) to stderr:
/// errors, warnings and discards always, plain information when `GPDMP_FMU_LOG=info`.
struct FmuLogPrinter {
    show_info: bool,
}

impl log::Log for FmuLogPrinter {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        // fmi-sys logs fmi2Discard at Trace level and fmi2OK at Info level.
        match metadata.level() {
            log::Level::Error | log::Level::Warn | log::Level::Trace => true,
            log::Level::Info => self.show_info,
            log::Level::Debug => false,
        }
    }

    fn log(&self, record: &log::Record) {
        // Only the FMU's own messages (fmi-sys's logger callback); not the fmi crate's
        // tracing of its internals.
        if record.module_path() == Some("logger") && self.enabled(record.metadata()) {
            let status = match record.level() {
                log::Level::Trace => "discard".to_owned(),
                level => level.to_string().to_lowercase(),
            };
            eprintln!("[{} {status}] {}", record.target(), record.args());
        }
    }

    fn flush(&self) {}
}

fn install_log_printer() {
    let show_info = std::env::var("GPDMP_FMU_LOG").as_deref() == Ok("info");
    // A second call (another FMU instance, or a logger installed by the caller) keeps the
    // existing logger.
    if log::set_boxed_logger(Box::new(FmuLogPrinter { show_info })).is_ok() {
        log::set_max_level(log::LevelFilter::Trace);
    }
}
