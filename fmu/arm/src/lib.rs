//! MujocoArm: the project's MuJoCo 7-DoF arm as an FMI 2.0 Co-Simulation model.
//!
//! The importer sets the servo references `q_ref[1..7]`; each `fmi2DoStep` runs
//! MuJoCo steps of `physics.timestep` (2 ms) that land exactly on the next
//! communication point, and the outputs are the joint positions and velocities, the
//! hand pose and the contacts of the arm with anything else during the step. The
//! simulation is [`gpdmp_arm_sim::sim::ArmSim`], the same code and MJCF the host steps.
//!
//! [`variables`] is the interface table (value references, start values, units);
//! [`arm`] implements the shared layer's [`fmi2_cs::model::Model`] for it.

#![forbid(unsafe_code)]

pub mod arm;
pub mod error;
pub mod variables;

pub use arm::Arm;
