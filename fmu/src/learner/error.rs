//! What the learner's FMI calls fail with: one typed error, whose message the shared
//! layer logs (`fmi2_cs::model::Failure` carries it).

use std::path::PathBuf;

use gpdmp_core::dmp::DmpError;
use gpdmp_core::gp::GpError;
use gpdmp_core::kinematics::KinematicsError;
use gpdmp_core::library::LibraryError;
use gpdmp_core::limits::LimitError;
use thiserror::Error;

use crate::interface::{N_JOINTS, TIP_LINK};

#[derive(Debug, Error)]
pub enum LearnerError {
    /// A setter's value is out of the documented bounds.
    #[error("refused: {0}")]
    Refused(#[source] LimitError),
    #[error("gp.treatment {0} is unknown: 1 maximum likelihood, 2 marginalised")]
    UnknownTreatment(i32),
    #[error("gp.amplitude_sharing {0} is unknown: 1 per step and axis, 2 per step")]
    UnknownSharing(i32),
    #[error(
        "gp.noise_sharing {0} is unknown: 1 per step and axis, 2 per step tied to the amplitudes, 3 per step shaped as a bridge along the path"
    )]
    UnknownNoiseSharing(i32),
    #[error("not a settable {0}")]
    NotSettable(&'static str),
    #[error("the learner is not initialised")]
    NotInitialised,
    #[error("the learner has no session")]
    NoSession,
    #[error(
        "robot_description is empty and the importer gave no resource location to find the shipped URDF in"
    )]
    NoRobotDescription,
    #[error("cannot load the arm from {}: {source}", path.display())]
    ArmUnreadable {
        path: PathBuf,
        #[source]
        source: KinematicsError,
    },
    #[error("the arm in {} has {found} joints up to link `{TIP_LINK}`, the FMU needs {N_JOINTS}", path.display())]
    ArmJoints { path: PathBuf, found: usize },
    #[error("cannot load the library {}: {source}", path.display())]
    LibraryUnreadable {
        path: PathBuf,
        #[source]
        source: LibraryError,
    },
    #[error("the library {} holds demonstrations of {found} samples but n_samples is {expected}", path.display())]
    LibrarySamples {
        path: PathBuf,
        found: usize,
        expected: usize,
    },
    #[error(
        "saving the library {} failed; the demonstrations not in the file are lost when the instance is freed",
        path.display()
    )]
    Unsaved { path: PathBuf },
    #[error("cannot rebuild the GPs: {0}")]
    GpRebuild(#[source] LibraryError),
    #[error("cannot build the GPs: {0}")]
    GpBuild(#[source] GpError),
    #[error("cannot generate the movement from the GP mean: {0}")]
    Movement(#[source] DmpError),
    #[error("cannot serialize the state: {0}")]
    StateUnwritable(#[source] serde_json::Error),
    #[error("not a serialized state: {0}")]
    NotAState(#[source] serde_json::Error),
    #[error("the serialized library is unusable: {0}")]
    StateLibrary(#[source] LibraryError),
    #[error("the serialized state is invalid: {0}")]
    InvalidState(#[source] LimitError),
}
