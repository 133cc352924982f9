//! gpdmp-core: the learner of active incremental learning of reaching movement
//! primitives, as plain Rust with no FMI.
//!
//! Implements Maeda, Ewerton, Osa, Busch and Peters, "Active Incremental Learning of
//! Robot Movement Primitives" (CoRL 2017). Gaussian processes, one per time step and
//! axis, map a goal (the context) to a distribution over hand trajectories (Eq. 1-4);
//! the trajectory uncertainty (Eq. 5) against a threshold decides between generalising
//! with a DMP trained on the GP mean (Eq. 6) and requesting a demonstration
//! (Algorithm 1). The GpDmp FMU (crate `gpdmp-fmu`) drives these modules from
//! co-simulation steps; the host and the analysis tools link them directly.

#![forbid(unsafe_code)]

pub mod demonstration;
pub mod dmp;
pub mod gp;
pub mod kinematics;
pub mod library;
pub mod limits;
pub mod policy;
pub mod refit;
pub mod uncertainty;
