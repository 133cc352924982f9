//! A generic FMI 2.0 Co-Simulation layer, after the Reference FMUs
//! (modelica/Reference-FMUs): C types, the exported C API, the instance state
//! machine, value-reference dispatch, logging and FMU state. It names no model: a
//! model implements [`model::Model`] (its variable table, GUID, start values, step
//! and state, as a Reference FMU's `config.h` and `model.c` do) and its cdylib calls
//! [`export_fmu!`] once to export the 34 functions for that type.
//!
//! All unsafe code of an FMU lives in this crate (`exports`, `logger`); the model
//! crates say `#![forbid(unsafe_code)]`.
//!
//! How calls are answered (every refusal also sends a log line, category
//! `logStatusError`, through the importer's logger):
//! - a call in a state the standard does not allow (FMI 2.0 §4.2.4), an unknown
//!   value reference, a wrong type, a variable that may not be set now: `fmi2Error`,
//!   nothing changes — the instance stays in its state and usable;
//! - a value the model refuses: `fmi2Error` (or the model's `fmi2Discard`), the old
//!   value is kept, the instance stays usable;
//! - a model failure at `fmi2ExitInitializationMode` or in a step: `fmi2Error` and
//!   the error state, from which `fmi2Reset` (or `fmi2SetFMUstate`) recovers;
//! - a step that completed returns `fmi2OK`, also when the model refused what its
//!   inputs asked: the model logs that as a warning (status `fmi2Warning`, category
//!   `logStatusWarning`) and reports it in its outputs. `fmi2Discard` from
//!   `fmi2DoStep` means that only part of the step was computed (FMI 2.0 §4.2.3): the
//!   time then stays at the step's start, as `fmi2LastSuccessfulTime` says;
//! - in Initialization Mode every `fmi2Get*` first lets the model compute its
//!   outputs from what was set so far ([`model::Model::update_initial_outputs`]);
//! - a panic: caught, `fmi2Fatal`, the instance in the error state.

pub mod exports;
pub mod ffi;
pub mod instance;
pub mod logger;
pub mod model;
pub mod model_description;
pub mod resource;
