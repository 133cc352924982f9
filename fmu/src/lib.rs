//! gpdmp: active incremental learning of reaching movement primitives.
//!
//! Implements Maeda, Ewerton, Osa, Busch and Peters, "Active Incremental Learning of
//! Robot Movement Primitives" (CoRL 2017). Gaussian processes, one per time step and
//! axis, map a goal (the context) to a distribution over hand trajectories (Eq. 1-4);
//! the trajectory uncertainty (Eq. 5) against a threshold decides between generalising
//! with a DMP trained on the GP mean (Eq. 6) and requesting a demonstration
//! (Algorithm 1).
//!
//! The model modules are plain safe Rust; [`fmi2`] is the generic FMI 2.0
//! Co-Simulation layer that exports them from the cdylib.

pub mod demonstration;
pub mod dmp;
pub mod fmi2;
pub mod gp;
pub mod kinematics;
pub mod learner;
pub mod library;
pub mod limits;
pub mod policy;
pub mod refit;
pub mod uncertainty;
pub mod variables;
