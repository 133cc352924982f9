//! gpdmp: active incremental learning of reaching movement primitives.
//!
//! Implements Maeda, Ewerton, Osa, Busch and Peters, "Active Incremental Learning of
//! Robot Movement Primitives" (CoRL 2017). Gaussian processes, one per time step and
//! axis, map a goal (the context) to a distribution over hand trajectories (Eq. 1-4);
//! the trajectory uncertainty (Eq. 5) against a threshold decides between generalising
//! with a DMP trained on the GP mean (Eq. 6) and requesting a demonstration
//! (Algorithm 1).
//!
//! The model modules are plain safe Rust; the shared FMI 2.0 Co-Simulation layer
//! (`fmi2-cs`) exports [`learner::Learner`] from the cdylib as [`exports`].

#![forbid(unsafe_code)]

pub mod demonstration;
pub mod dmp;
pub mod event;
pub mod gp;
pub mod kinematics;
pub mod learner;
pub mod library;
pub mod limits;
pub mod policy;
pub mod refit;
pub mod saver;
pub mod sparse;
pub mod uncertainty;
pub mod variables;

/// GpDmp.fmu's FMI 2.0 Co-Simulation C API: the shared layer's 34 functions for
/// [`learner::Learner`].
pub mod exports {
    fmi2_cs::export_fmu!(crate::learner::Learner);
}
