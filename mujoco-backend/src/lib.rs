//! gpdmp-host: drives `GpDmp.fmu` (through FMI 2.0 Co-Simulation, never linking the
//! learner) in closed loop with a MuJoCo 7-DoF arm and a simulated human teacher, as in
//! Sec. 4 of Maeda et al., "Active Incremental Learning of Robot Movement Primitives"
//! (CoRL 2017).

pub mod experiments;
pub mod fmu;
pub mod ik;
pub mod learner;
pub mod metrics;
pub mod path;
pub mod pose;
pub mod rehearsal;
pub mod render;
pub mod report;
pub mod scene;
pub mod session;
pub mod sim;
pub mod teacher;
