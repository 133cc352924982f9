//! The generic FMI 2.0 Co-Simulation layer, after the Reference FMUs
//! (modelica/Reference-FMUs): C types, the exported C API, the instance state
//! machine, value-reference dispatch and logging. The model behind it is any
//! [`model::Model`]; the cdylib exports [`crate::learner::Learner`].
//!
//! All unsafe code of the crate lives in this module (`exports`, `logger`).

pub mod exports;
pub mod ffi;
pub mod instance;
pub mod logger;
pub mod model;
pub mod resource;
