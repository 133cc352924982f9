//! gpdmp-fmu: the GpDmp FMU, the learner of [`gpdmp_core`] (Maeda et al., CoRL 2017)
//! as an FMI 2.0 Co-Simulation model.
//!
//! [`interface`] is the model's interface (its `config.h`: variables, parameters,
//! inputs, outputs, start values, codes), [`variables`] the variable table built from
//! it, [`event`] the table of its events, [`checks`] the core's bounds applied to its
//! values, and [`learner::Learner`] runs Algorithm 1 of the paper from co-simulation
//! steps. The shared FMI 2.0 Co-Simulation layer (`fmi2-cs`) exports
//! [`learner::Learner`] from the cdylib as [`exports`].

#![forbid(unsafe_code)]

pub mod checks;
pub mod event;
pub mod interface;
pub mod learner;
pub mod variables;

/// GpDmp.fmu's FMI 2.0 Co-Simulation C API: the shared layer's 34 functions for
/// [`learner::Learner`].
pub mod exports {
    fmi2_cs::export_fmu!(crate::learner::Learner);
}
