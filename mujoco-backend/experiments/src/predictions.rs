//! The learner's predicted trajectory distributions (Eq. 2-4) for the report's
//! figures and calibration, recomputed from the library file the FMU saves after every
//! demonstration.
//!
//! The FMU's interface exposes u (Eq. 5) per candidate but not the per-step mean and
//! σ that Fig. 4 draws and that the true error needs, so the report rebuilds the GP
//! with the FMU's own model code from the file the FMU wrote; control still goes
//! through FMI only. The MuJoCo loop of the `gpdmp` command (`gpdmp_cli::mujoco_loop`) checks the recomputed u against the FMU's
//! `candidate_u`.

use std::path::{Path, PathBuf};

use gpdmp_core::library::{Library, LibraryError};
use gpdmp_core::uncertainty::trajectory_uncertainty;
use nalgebra::Vector3;

use crate::report::data::{Prediction, Target};

#[derive(Debug, thiserror::Error)]
pub enum PredictionError {
    #[error("cannot read the library {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the library {path} is not valid: {source}")]
    Library { path: PathBuf, source: LibraryError },
}

/// A library file the FMU saved, read once.
pub struct SavedLibrary {
    path: PathBuf,
    library: Library,
}

impl SavedLibrary {
    pub fn read(path: &Path) -> Result<SavedLibrary, PredictionError> {
        let bytes = std::fs::read(path).map_err(|source| PredictionError::Read {
            path: path.to_owned(),
            source,
        })?;
        let library = Library::from_bytes(&bytes).map_err(|source| PredictionError::Library {
            path: path.to_owned(),
            source,
        })?;
        Ok(SavedLibrary {
            path: path.to_owned(),
            library,
        })
    }

    /// How many demonstrations the file held when it was read.
    pub fn demonstrations(&self) -> usize {
        self.library.demonstrations().len()
    }

    /// Predictions for `targets`.
    pub fn predictions(&self, targets: &[Target]) -> Result<Vec<Prediction>, PredictionError> {
        let gp = self
            .library
            .to_gp()
            .map_err(|source| PredictionError::Library {
                path: self.path.clone(),
                source,
            })?;
        let contexts: Vec<Vector3<f64>> =
            targets.iter().map(|t| Vector3::from(t.position)).collect();
        let shape = gp.predictive_shape();
        let interval_half_widths = [
            shape.interval_half_width(1.0),
            shape.interval_half_width(2.0),
        ];
        Ok(gp
            .predict(&contexts)
            .into_iter()
            .map(|p| Prediction {
                uncertainty: trajectory_uncertainty(&p.std),
                mean: p.mean.iter().map(|v| [v.x, v.y, v.z]).collect(),
                std: p.std.iter().map(|v| [v.x, v.y, v.z]).collect(),
                interval_half_widths,
            })
            .collect())
    }
}
