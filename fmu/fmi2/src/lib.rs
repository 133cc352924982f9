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
//! - a step that cannot do what its inputs ask (goal out of reach, no rotation
//!   quaternion): `fmi2Discard` — the step is completed with the arm held, and the
//!   master decides how to go on (FMI 2.0 §2.1.3);
//! - a panic: caught, `fmi2Fatal`, the instance in the error state;
//! - warnings (a demonstration rejected, IK not converged): `fmi2Warning`.

pub mod exports;
pub mod ffi;
pub mod instance;
pub mod logger;
pub mod model;
pub mod resource;
