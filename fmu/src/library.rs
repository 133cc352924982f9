//! The skill library: the demonstrations and the settings that reproduce the GP's
//! predictions from them, and its file format.
//!
//! # File format (JSON, UTF-8), version 1
//!
//! ```json
//! {
//!   "format": "gpdmp-library",
//!   "version": 1,
//!   "n_samples": 100,
//!   "gp": {
//!     "optimize": true,
//!     "initial": { "length_scales": [0.3, 0.3, 0.3], "signal_std": 0.1, "noise_std": 0.005 },
//!     "max_fit_steps": 100
//!   },
//!   "kernel": { "length_scales": [0.34, 0.27, 0.52], "noise_ratio": 0.05 },
//!   "demonstrations": [
//!     { "final_orientation": [1.0, 0.0, 0.0, 0.0], "positions": [[0.3, 0.0, 0.4], "…"] }
//!   ]
//! }
//! ```
//!
//! - `format`: always `"gpdmp-library"`; anything else is not a library.
//! - `version`: [`FORMAT_VERSION`]; other versions are refused, not guessed at.
//! - `n_samples`: N, the number of points every demonstration is resampled to (≥ 2).
//! - `gp`: the [`GpSettings`]: `optimize` (fit the shared hyperparameters or use
//!   `initial` as they are), `initial` (length scales ℓ in m, `signal_std` σ_f in m,
//!   `noise_std` σ_s in m — the fixed values, or the prior medians of the fit) and
//!   `max_fit_steps` (time steps in the fit objective).
//! - `kernel`: the shared hyperparameters in use when the file was written (ARD
//!   length scales in m and the noise-to-signal ratio ρ), or `null`. When present,
//!   loading rebuilds the GP with exactly these (no re-fit), so a library written
//!   after incremental additions predicts exactly what it predicted before saving.
//! - `demonstrations`: in the order they were given; each has `positions`, exactly
//!   `n_samples` points `[x, y, z]` in metres in the robot base frame, uniform in
//!   normalised time (the last one is the context), and `final_orientation`, the
//!   hand's unit quaternion at the end as `[w, x, y, z]`.
//!
//! Every number must be finite. Unknown fields are errors (a typo must not silently
//! fall back to a default). Saving is atomic: the bytes go to a temporary file in the
//! same directory, which is fsynced, renamed over the target, and the directory is
//! fsynced — a crash leaves either the old or the new library, never a mix.

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::demonstration::Demonstration;
use crate::gp::{GpError, GpSettings, TrajectoryGp, UnitKernel};

/// The value of the `format` field.
pub const FORMAT_NAME: &str = "gpdmp-library";
/// The file format version this code reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// A quaternion whose norm is further than this from 1 is not an orientation.
const UNIT_NORM_TOLERANCE: f64 = 1e-6;

/// What is wrong with a library or its file.
#[derive(Debug, Error)]
pub enum LibraryError {
    #[error("cannot {action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("library file {path}: {source}")]
    InFile {
        path: PathBuf,
        #[source]
        source: Box<LibraryError>,
    },
    #[error("not valid library JSON: {0}")]
    Syntax(#[source] serde_json::Error),
    #[error("not a gpdmp library: format is {found:?}, expected {FORMAT_NAME:?}")]
    WrongFormat { found: String },
    #[error("unsupported library version {found}; this build reads version {FORMAT_VERSION}")]
    UnsupportedVersion { found: u64 },
    #[error("{location}: {problem}")]
    Invalid { location: String, problem: String },
    #[error("demonstration {index} has {found} samples, the library holds {expected}")]
    SampleCountMismatch {
        index: usize,
        found: usize,
        expected: usize,
    },
    #[error("cannot build the GP from the library: {0}")]
    Gp(#[from] GpError),
}

/// The demonstrations and the settings that reproduce the GP's predictions.
#[derive(Debug, Clone, PartialEq)]
pub struct Library {
    n_samples: usize,
    gp: GpSettings,
    kernel: Option<UnitKernel>,
    demonstrations: Vec<Demonstration>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DemonstrationRecord {
    final_orientation: [f64; 4],
    positions: Vec<[f64; 3]>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LibraryRecord {
    format: String,
    version: u64,
    n_samples: usize,
    gp: GpSettings,
    kernel: Option<UnitKernel>,
    demonstrations: Vec<DemonstrationRecord>,
}

/// Only the header, read first so that a wrong format or version is reported as
/// such rather than as whatever field the other version lacks.
#[derive(Deserialize)]
struct Header {
    format: String,
    version: u64,
}

fn invalid(location: impl Into<String>, problem: impl Into<String>) -> LibraryError {
    LibraryError::Invalid {
        location: location.into(),
        problem: problem.into(),
    }
}

impl Library {
    /// An empty library.
    pub fn new(n_samples: usize, gp: GpSettings) -> Result<Library, LibraryError> {
        if n_samples < 2 {
            return Err(invalid(
                "n_samples",
                format!("must be at least 2, got {n_samples}"),
            ));
        }
        gp.validate()?;
        Ok(Library {
            n_samples,
            gp,
            kernel: None,
            demonstrations: Vec::new(),
        })
    }

    /// The library of a GP, with its current shared hyperparameters.
    pub fn from_gp(gp: &TrajectoryGp) -> Library {
        Library {
            n_samples: gp.n_samples(),
            gp: *gp.settings(),
            kernel: Some(gp.kernel()),
            demonstrations: gp.demonstrations().to_vec(),
        }
    }

    /// Rebuilds the GP: with the stored kernel if there is one, else by fitting.
    pub fn to_gp(&self) -> Result<TrajectoryGp, LibraryError> {
        let gp = match (&self.kernel, self.demonstrations.is_empty()) {
            (_, true) => TrajectoryGp::new(self.n_samples, self.gp)?,
            (Some(kernel), false) => {
                TrajectoryGp::fit_with_kernel(&self.demonstrations, self.gp, *kernel)?
            }
            (None, false) => TrajectoryGp::fit(&self.demonstrations, self.gp)?,
        };
        Ok(gp)
    }

    /// Appends a demonstration; it must have `n_samples` points.
    pub fn push(&mut self, demo: Demonstration) -> Result<(), LibraryError> {
        if demo.n_samples() != self.n_samples {
            return Err(LibraryError::SampleCountMismatch {
                index: self.demonstrations.len(),
                found: demo.n_samples(),
                expected: self.n_samples,
            });
        }
        self.demonstrations.push(demo);
        Ok(())
    }

    /// Samples per demonstration N.
    pub fn n_samples(&self) -> usize {
        self.n_samples
    }

    /// The GP settings.
    pub fn gp_settings(&self) -> &GpSettings {
        &self.gp
    }

    /// The stored shared hyperparameters, if any.
    pub fn kernel(&self) -> Option<UnitKernel> {
        self.kernel
    }

    /// The demonstrations, in the order they were added.
    pub fn demonstrations(&self) -> &[Demonstration] {
        &self.demonstrations
    }

    /// The library in the file format (also the FMU state serialisation).
    pub fn to_bytes(&self) -> Vec<u8> {
        let record = LibraryRecord {
            format: FORMAT_NAME.to_owned(),
            version: FORMAT_VERSION.into(),
            n_samples: self.n_samples,
            gp: self.gp,
            kernel: self.kernel,
            demonstrations: self
                .demonstrations
                .iter()
                .map(|d| {
                    let q = d.final_orientation();
                    DemonstrationRecord {
                        final_orientation: [q.w, q.i, q.j, q.k],
                        positions: d.positions().iter().map(|p| [p.x, p.y, p.z]).collect(),
                    }
                })
                .collect(),
        };
        let mut bytes =
            serde_json::to_vec_pretty(&record).expect("a library always serialises to JSON");
        bytes.push(b'\n');
        bytes
    }

    /// Parses and validates a library; the error names the field and, for syntax
    /// errors, the line and column.
    pub fn from_bytes(bytes: &[u8]) -> Result<Library, LibraryError> {
        let header: Header = serde_json::from_slice(bytes).map_err(LibraryError::Syntax)?;
        if header.format != FORMAT_NAME {
            return Err(LibraryError::WrongFormat {
                found: header.format,
            });
        }
        if header.version != u64::from(FORMAT_VERSION) {
            return Err(LibraryError::UnsupportedVersion {
                found: header.version,
            });
        }
        let record: LibraryRecord = serde_json::from_slice(bytes).map_err(LibraryError::Syntax)?;
        if record.n_samples < 2 {
            return Err(invalid(
                "n_samples",
                format!("must be at least 2, got {}", record.n_samples),
            ));
        }
        record
            .gp
            .validate()
            .map_err(|e| invalid("gp", e.to_string()))?;
        if let Some(kernel) = record.kernel
            && !kernel.is_valid()
        {
            return Err(invalid(
                "kernel",
                format!("{kernel:?} must be finite and positive"),
            ));
        }
        let mut demonstrations = Vec::with_capacity(record.demonstrations.len());
        for (index, demo) in record.demonstrations.into_iter().enumerate() {
            let here = format!("demonstrations[{index}]");
            if demo.positions.len() != record.n_samples {
                return Err(invalid(
                    format!("{here}.positions"),
                    format!(
                        "{} points, but n_samples is {}",
                        demo.positions.len(),
                        record.n_samples
                    ),
                ));
            }
            if let Some(k) = demo
                .positions
                .iter()
                .position(|p| !p.iter().all(|v| v.is_finite()))
            {
                return Err(invalid(format!("{here}.positions[{k}]"), "not finite"));
            }
            let [w, x, y, z] = demo.final_orientation;
            let q = Quaternion::new(w, x, y, z);
            if !(q.coords.iter().all(|v| v.is_finite())
                && (q.norm() - 1.0).abs() <= UNIT_NORM_TOLERANCE)
            {
                return Err(invalid(
                    format!("{here}.final_orientation"),
                    format!(
                        "{:?} is not a unit quaternion [w, x, y, z]",
                        demo.final_orientation
                    ),
                ));
            }
            let positions = demo.positions.iter().map(|p| Vector3::from(*p)).collect();
            let demo = Demonstration::from_resampled(positions, UnitQuaternion::new_normalize(q))
                .map_err(|e| invalid(here, e.to_string()))?;
            demonstrations.push(demo);
        }
        Ok(Library {
            n_samples: record.n_samples,
            gp: record.gp,
            kernel: record.kernel,
            demonstrations,
        })
    }

    /// Reads and validates a library file; the file is only read.
    pub fn load(path: &Path) -> Result<Library, LibraryError> {
        let bytes = fs::read(path).map_err(|source| LibraryError::Io {
            action: "read library",
            path: path.to_owned(),
            source,
        })?;
        Self::from_bytes(&bytes).map_err(|e| LibraryError::InFile {
            path: path.to_owned(),
            source: Box::new(e),
        })
    }

    /// Writes the library atomically (see the module doc).
    pub fn save(&self, path: &Path) -> Result<(), LibraryError> {
        atomic_write(path, &self.to_bytes())
    }
}

/// Temporary file in the target's directory, fsync, rename over the target, fsync
/// the directory so the rename itself is durable. Hand-written (a dozen lines) rather
/// than pulling `tempfile` into the FMU's runtime dependencies.
fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), LibraryError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let io = |action: &'static str, path: &Path| {
        let path = path.to_owned();
        move |source| LibraryError::Io {
            action,
            path,
            source,
        }
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| invalid(path.display().to_string(), "is not a file path"))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let write = || -> Result<(), LibraryError> {
        let mut file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(io("create temporary file", &tmp))?;
        file.write_all(bytes).map_err(io("write", &tmp))?;
        file.sync_all().map_err(io("fsync", &tmp))?;
        fs::rename(&tmp, path).map_err(io("rename temporary file onto", path))?;
        File::open(&dir)
            .and_then(|d| d.sync_all())
            .map_err(io("fsync directory", &dir))
    };
    let result = write();
    if result.is_err() {
        // Best effort: the temporary file is garbage now; the target is untouched.
        let _ = fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gp::Hyperparameters;

    fn demo(goal: Vector3<f64>, n: usize) -> Demonstration {
        let start = Vector3::new(0.3, 0.0, 0.4);
        let positions = (0..n)
            .map(|k| {
                let s = k as f64 / (n - 1) as f64;
                start
                    + (goal - start) * s
                    + Vector3::new(0.0, 0.0, 0.1 * (std::f64::consts::PI * s).sin())
            })
            .collect();
        let q = UnitQuaternion::from_euler_angles(0.1, -0.4, 1.2);
        Demonstration::from_resampled(positions, q).unwrap()
    }

    fn library() -> Library {
        let settings = GpSettings::default();
        let mut gp = TrajectoryGp::fit(
            &[
                demo(Vector3::new(0.6, 0.2, 0.1), 12),
                demo(Vector3::new(0.5, -0.3, 0.2), 12),
            ],
            settings,
        )
        .unwrap();
        gp.add(&demo(Vector3::new(0.7, 0.1, 0.3), 12)).unwrap();
        Library::from_gp(&gp)
    }

    #[test]
    fn round_trip_through_a_file_reproduces_the_predictions() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("skills.json");
        let lib = library();
        lib.save(&path).unwrap();
        let loaded = Library::load(&path).unwrap();
        assert_eq!(loaded.n_samples(), lib.n_samples());
        assert_eq!(loaded.gp_settings(), lib.gp_settings());
        assert_eq!(loaded.kernel(), lib.kernel());
        for (a, b) in loaded.demonstrations().iter().zip(lib.demonstrations()) {
            assert_eq!(a.positions(), b.positions());
            assert!(a.final_orientation().angle_to(&b.final_orientation()) < 1e-12);
        }
        let q = [Vector3::new(0.55, 0.0, 0.15)];
        let (pa, pb) = (
            lib.to_gp().unwrap().predict(&q),
            loaded.to_gp().unwrap().predict(&q),
        );
        assert_eq!(pa, pb);
        assert_eq!(Library::from_bytes(&lib.to_bytes()).unwrap(), loaded);
        // Only the library is left in the directory: no temporary files.
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn saving_replaces_an_existing_library() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("skills.json");
        Library::new(12, GpSettings::default())
            .unwrap()
            .save(&path)
            .unwrap();
        let lib = library();
        lib.save(&path).unwrap();
        assert_eq!(Library::load(&path).unwrap().demonstrations().len(), 3);
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn an_empty_library_builds_the_prior() {
        let settings = GpSettings {
            optimize: false,
            initial: Hyperparameters::default(),
            max_fit_steps: 100,
            ..GpSettings::default()
        };
        let lib = Library::from_bytes(&Library::new(20, settings).unwrap().to_bytes()).unwrap();
        let gp = lib.to_gp().unwrap();
        assert_eq!(gp.n_demos(), 0);
        assert_eq!(gp.n_samples(), 20);
    }

    #[test]
    fn a_library_without_kernel_is_fitted() {
        let lib = library();
        let text = String::from_utf8(lib.to_bytes()).unwrap();
        let start = text.find("\"kernel\"").unwrap();
        let end = start + text[start..].find('}').unwrap() + 1;
        let without = format!("{}\"kernel\": null{}", &text[..start], &text[end..]);
        let loaded = Library::from_bytes(without.as_bytes()).unwrap();
        assert_eq!(loaded.kernel(), None);
        let refit = TrajectoryGp::fit(lib.demonstrations(), *lib.gp_settings()).unwrap();
        assert_eq!(loaded.to_gp().unwrap().kernel(), refit.kernel());
    }

    #[test]
    fn push_checks_the_sample_count() {
        let mut lib = Library::new(12, GpSettings::default()).unwrap();
        lib.push(demo(Vector3::new(0.6, 0.2, 0.1), 12)).unwrap();
        assert!(matches!(
            lib.push(demo(Vector3::new(0.6, 0.2, 0.1), 13)),
            Err(LibraryError::SampleCountMismatch {
                index: 1,
                found: 13,
                expected: 12
            })
        ));
    }

    /// Writes `bytes` as a library file, loads it, and checks that loading fails with
    /// a message containing `expected`, leaving the file byte-identical.
    fn assert_rejected(bytes: &[u8], expected: &str) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("broken.json");
        fs::write(&path, bytes).unwrap();
        let err = Library::load(&path).expect_err("a corrupt library must not load");
        let message = err.to_string();
        assert!(message.contains(expected), "{message:?} lacks {expected:?}");
        assert!(
            message.contains("broken.json"),
            "{message:?} lacks the path"
        );
        assert_eq!(fs::read(&path).unwrap(), bytes);
    }

    fn edited(from: &str, to: &str) -> Vec<u8> {
        let text = String::from_utf8(library().to_bytes()).unwrap();
        assert!(text.contains(from), "test setup: {from:?} not in the file");
        text.replacen(from, to, 1).into_bytes()
    }

    #[test]
    fn truncated_file_is_rejected_with_line_and_column() {
        let bytes = library().to_bytes();
        assert_rejected(&bytes[..bytes.len() / 2], "EOF while parsing");
        assert_rejected(&bytes[..bytes.len() / 2], "line");
        assert_rejected(b"", "EOF while parsing");
    }

    #[test]
    fn garbled_file_is_rejected() {
        let mut bytes = library().to_bytes();
        let middle = bytes.len() / 2;
        bytes[middle..middle + 8].copy_from_slice(b"#%&*!@~^");
        assert_rejected(&bytes, "not valid library JSON");
        assert_rejected(b"\x00\xff\xfe binary", "not valid library JSON");
    }

    #[test]
    fn wrong_format_or_version_is_rejected() {
        assert_rejected(
            &edited("\"version\": 1", "\"version\": 2"),
            "unsupported library version 2",
        );
        assert_rejected(
            &edited("\"gpdmp-library\"", "\"something-else\""),
            "not a gpdmp library",
        );
        assert_rejected(br#"{"version": 1}"#, "missing field `format`");
    }

    #[test]
    fn inconsistent_lengths_are_rejected_with_the_location() {
        assert_rejected(
            &edited("\"n_samples\": 12", "\"n_samples\": 13"),
            "demonstrations[0].positions: 12 points",
        );
        assert_rejected(
            &edited("\"n_samples\": 12", "\"n_samples\": 1"),
            "n_samples: must be at least 2",
        );
        // A position with two coordinates.
        let text = String::from_utf8(library().to_bytes()).unwrap();
        let re = text.replacen("0.4\n", "0.4, 7.0\n", 1);
        assert_ne!(re, text);
        assert_rejected(re.as_bytes(), "line");
    }

    #[test]
    fn non_finite_and_invalid_values_are_rejected() {
        assert_rejected(
            &edited("\"signal_std\": 0.1", "\"signal_std\": NaN"),
            "not valid library JSON",
        );
        assert_rejected(
            &edited("\"signal_std\": 0.1", "\"signal_std\": 1e999"),
            "not valid library JSON",
        );
        assert_rejected(
            &edited("\"signal_std\": 0.1", "\"signal_std\": null"),
            "not valid library JSON",
        );
        assert_rejected(
            &edited("\"signal_std\": 0.1", "\"signal_std\": -0.1"),
            "gp: invalid GP settings",
        );
        assert_rejected(
            &edited("\"noise_ratio\": ", "\"noise_ratio\": -"),
            "kernel:",
        );
        assert_rejected(
            &edited("\"optimize\": true", "\"optimise\": true"),
            "unknown field `optimise`",
        );
        let text = String::from_utf8(library().to_bytes()).unwrap();
        let start =
            text.find("\"final_orientation\": [").unwrap() + "\"final_orientation\": [".len();
        let end = start + text[start..].find(']').unwrap();
        let not_unit = format!("{}1.0, 1.0, 0.0, 0.0{}", &text[..start], &text[end..]);
        assert_rejected(not_unit.as_bytes(), "demonstrations[0].final_orientation");
    }

    #[test]
    fn a_demonstration_that_goes_nowhere_is_rejected() {
        let lib = Library {
            n_samples: 3,
            gp: GpSettings::default(),
            kernel: None,
            demonstrations: Vec::new(),
        };
        let mut text = String::from_utf8(lib.to_bytes()).unwrap();
        text = text.replace(
            "\"demonstrations\": []",
            "\"demonstrations\": [{\"final_orientation\": [1, 0, 0, 0], \"positions\": [[0, 0, 0], [0, 0, 0], [0.001, 0, 0]]}]",
        );
        assert_rejected(text.as_bytes(), "demonstrations[0]: the hand moved only");
    }

    #[test]
    fn missing_file_names_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let err = Library::load(&dir.path().join("absent.json")).unwrap_err();
        assert!(err.to_string().contains("absent.json"));
    }

    #[test]
    fn saving_into_a_missing_directory_fails_and_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/dir/skills.json");
        assert!(matches!(
            library().save(&path),
            Err(LibraryError::Io { .. })
        ));
        assert!(!path.exists());
    }
}
