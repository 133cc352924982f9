//! What the arm's FMI calls fail with: one typed error, whose message the shared layer
//! logs (`fmi2_cs::model::Failure` carries it).

use std::path::PathBuf;

use gpdmp_arm_sim::sim::SimError;
use thiserror::Error;

use crate::variables::SCENES;

#[derive(Debug, Error)]
pub enum ArmError {
    #[error(
        "scene `{0}` is shipped in the FMU's resources/, but the importer gave no resource location"
    )]
    NoResources(String),
    #[error("scene is empty: name one of {SCENES:?} or an MJCF file")]
    NoScene,
    #[error("scene file {} does not exist", .0.display())]
    MissingScene(PathBuf),
    #[error("scene `{scene}`: {source}")]
    Scene {
        scene: String,
        #[source]
        source: SimError,
    },
    #[error("communicationStepSize {step} s is not a whole number of physics steps of {dt} s")]
    StepSize { step: f64, dt: f64 },
    #[error("{0} refused (not finite); the old value is kept, so the arm holds its last reference")]
    NotFinite(f64),
    #[error("the arm has no Integer variables")]
    NoIntegers,
    #[error("the arm's only Boolean is an output")]
    BooleanIsOutput,
    #[error("cannot save the state: {0}")]
    StateUnwritable(#[source] serde_json::Error),
    #[error("not a saved arm state: {0}")]
    NotAState(#[source] serde_json::Error),
    #[error(transparent)]
    Restore(SimError),
}
