//! The generic FMI 2.0 Co-Simulation layer, after the Reference FMUs
//! (modelica/Reference-FMUs): C types, the exported C API, the instance state
//! machine, value-reference dispatch and logging. The model behind it is any
//! [`model::Model`]; the cdylib exports [`crate::learner::Learner`].
//!
//! All unsafe code of the crate lives in this module (`exports`, `logger`).
//!
//! How calls are answered (every refusal also sends a log line, category
//! `logStatusError`, through the importer's logger):
//! - a call in a state the standard does not allow (FMI 2.0 §4.2.4), an unknown
//!   value reference, a wrong type, a variable that may not be set now: `fmi2Error`,
//!   nothing changes — the instance stays in its state and usable;
//! - a refused value (non-finite, absurd, out of range): `fmi2Error`, the old value
//!   is kept, the instance stays usable;
//! - a failure that leaves the model without what it needs (URDF, library at
//!   `fmi2ExitInitializationMode`): `fmi2Error` and the error state, from which
//!   `fmi2Reset` (or `fmi2SetFMUstate`) recovers;
//! - a step that completed returns `fmi2OK`, also when the model refused what its
//!   inputs asked (goal out of reach, a rejected demonstration): the model logs it
//!   as a warning (status `fmi2Warning`, category `logStatusWarning`) and reports it
//!   in its outputs. `fmi2Discard` from `fmi2DoStep` would mean that only part of
//!   the step was computed (FMI 2.0 §4.2.3); the time then stays at the step's start;
//! - in Initialization Mode every `fmi2Get*` first lets the model compute its
//!   outputs from what was set so far ([`model::Model::update_initial_outputs`]);
//! - a panic: caught, `fmi2Fatal`, the instance in the error state.

pub mod exports;
pub mod ffi;
pub mod instance;
pub mod logger;
pub mod model;
pub mod resource;
