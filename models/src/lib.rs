//! The 7-DoF arm of gpdmp: one parameter table ([`arm`]) and the two descriptions
//! generated from it, the URDF ([`urdf`], used by the FMU's kinematics) and the MJCF
//! ([`mjcf`], simulated by MuJoCo), so that both describe the same robot; and the
//! experiments' scenes ([`scenes`]).

#![forbid(unsafe_code)]

pub mod arm;
pub mod mjcf;
mod numbers;
pub mod scenes;
pub mod urdf;

use std::path::{Path, PathBuf};

/// The first comment of every generated file (XML comments may not contain "--").
pub const GENERATED_NOTICE: &str =
    "Generated from models/src/arm.rs by the generate-models binary of gpdmp-models; do not edit.";

/// A generated file: where it lives under `models/` and its text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GeneratedFile {
    /// Path relative to the `models/` directory.
    pub path: PathBuf,
    /// File contents.
    pub text: String,
}

/// Every file generated from [`arm::ARM`]: `arm/lwr.urdf` and `arm/lwr.xml`.
pub fn generated_files() -> Vec<GeneratedFile> {
    vec![
        GeneratedFile {
            path: Path::new("arm").join("lwr.urdf"),
            text: urdf::Urdf(&arm::ARM).to_string(),
        },
        GeneratedFile {
            path: Path::new("arm").join("lwr.xml"),
            text: mjcf::Mjcf(&arm::ARM).to_string(),
        },
    ]
}
