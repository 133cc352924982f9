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
//!     "max_fit_steps": 100,
//!     "treatment": "Marginalised",
//!     "noise": "PerStep",
//!     "linear_weight": 0.2
//!   },
//!   "kernel": {
//!     "length_scales": [0.34, 0.27, 0.52], "noise_ratio": 0.05,
//!     "linear": { "weight": 0.2, "origin": [0.3, 0.0, 0.4], "reach": 0.45 }
//!   },
//!   "demonstrations": [
//!     { "final_orientation": [1.0, 0.0, 0.0, 0.0], "positions": [[0.3, 0.0, 0.4], "…"] }
//!   ]
//! }
//! ```
//!
//! - `format`: always `"gpdmp-library"`; anything else is not a library.
//! - `version`: [`FORMAT_VERSION`]; other versions are refused, not guessed at.
//! - `n_samples`: N, the number of points every demonstration is resampled to
//!   ([`crate::limits::MIN_N_SAMPLES`] to [`crate::limits::MAX_N_SAMPLES`]).
//! - `gp`: the [`GpSettings`]: `optimize` (fit the shared hyperparameters or use
//!   `initial` as they are), `initial` (length scales ℓ in m, `signal_std` σ_f in m,
//!   `noise_std` σ_s in m — the fixed values, or the prior medians of the fit),
//!   `max_fit_steps` (time steps in the fit objective), `treatment`
//!   (`"MaximumLikelihood"` or `"Marginalised"`; without it, the first), `sharing`
//!   (`"PerAxis"`, left out, or `"PerStep"`: which fitted amplitudes are shared),
//!   `noise` (`"PerOutput"`, left out, or `"PerStep"`: which outputs share a noise) and
//!   `linear_weight` (w of the kernel's linear term; 0, left out, is none). A field
//!   left out at its old value keeps the file readable by earlier versions.
//! - `kernel`: the shared hyperparameters in use when the file was written (ARD
//!   length scales in m, the noise-to-signal ratio ρ and, with w > 0, the linear term:
//!   its weight, its origin s and its reach R in m), or `null`. When present,
//!   loading rebuilds the GP with exactly these (no re-fit), so a library written
//!   after incremental additions predicts exactly what it predicted before saving.
//! - `demonstrations`: in the order they were given; each has `positions`, exactly
//!   `n_samples` points `[x, y, z]` in metres in the robot base frame, uniform in
//!   normalised time (the last one is the context), and `final_orientation`, the
//!   hand's unit quaternion at the end as `[w, x, y, z]`.
//!
//! Every number must be finite, positions within ±10 m of the base and the kernel's
//! numbers within [1e-6, 1000]. Unknown fields are errors (a typo must not silently
//! fall back to a default). The sizes are bounded ([`crate::limits`]): at most
//! [`MAX_LIBRARY_BYTES`] are read, only from a regular file, and D · N is bounded
//! before anything is built from it.
//!
//! # Saving: atomic, shared, never weakening the file
//!
//! - **Atomic.** The bytes go to a temporary file `.NAME.tmp-PID-K` in the target's
//!   directory, which is fsynced, renamed over the target, and the directory is
//!   fsynced — a crash leaves either the old or the new library, never a mix.
//! - **Shared.** Several instances or processes may teach into one file. A writer
//!   holds an advisory lock (`flock`) on the target's directory while it reads what
//!   is on disk, merges it with its own demonstrations and renames the result into
//!   place, so no update is lost: the file ends up with every demonstration any writer
//!   saved, and [`Library::save`] returns those the caller did not have so it can adopt
//!   them. Demonstrations are the same when their numbers are bit-identical. A writer
//!   that cannot get the lock within [`LOCK_TIMEOUT`] fails with an error instead of
//!   waiting forever.
//! - **Stale temporaries.** Temporary files exist only while their writer holds the
//!   lock, so any `.NAME.tmp-*` found under the lock was left by a killed writer and
//!   is removed (at every save and at [`Library::load`]).
//! - **Redirection and permissions.** A symlinked library is followed and its target
//!   is replaced, so the link stays a link. A read-only target is an error, never
//!   replaced; otherwise the new file keeps the old one's mode and owner (or the save
//!   fails if the owner cannot be kept).

use std::collections::HashSet;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::demonstration::Demonstration;
use crate::gp::{GpError, GpSettings, TrajectoryGp, UnitKernel};
use crate::limits::{
    self, FileError, KERNEL_RANGE, LimitError, MAX_COORDINATE, MAX_LIBRARY_BYTES, MAX_LINEAR_WEIGHT,
};

/// The value of the `format` field.
pub const FORMAT_NAME: &str = "gpdmp-library";
/// The file format version this code reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// A quaternion whose norm is further than this from 1 is not an orientation.
const UNIT_NORM_TOLERANCE: f64 = 1e-6;
/// How long a save waits for another writer's lock before it fails.
pub const LOCK_TIMEOUT: Duration = Duration::from_secs(10);
/// How many symlinks a library path may pass through (Linux's own limit).
const MAX_SYMLINKS: usize = 40;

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
    #[error(transparent)]
    File(#[from] FileError),
    #[error("{0}")]
    Limit(#[from] LimitError),
    #[error("{path} is read-only; it was not replaced")]
    ReadOnly { path: PathBuf },
    #[error(
        "{path} belongs to user {uid} and group {gid}; replacing it would change its owner, so it was not replaced"
    )]
    Owner { path: PathBuf, uid: u32, gid: u32 },
    #[error(
        "another writer has held the lock on {dir} for {LOCK_TIMEOUT:?}; {path} was not written"
    )]
    Locked { dir: PathBuf, path: PathBuf },
    #[error("the library on disk cannot be merged with this one: {0}")]
    Merge(String),
}

/// What a save found on disk.
#[derive(Debug, Default)]
pub struct Saved {
    /// Demonstrations another writer had saved that the saved library lacked; they
    /// are in the file now, after those already on disk.
    pub from_disk: Vec<Demonstration>,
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
        limits::check_library_size(0, n_samples)?;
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

    /// The same library carrying other shared hyperparameters (a re-fit's).
    pub fn with_kernel(mut self, kernel: UnitKernel) -> Library {
        self.kernel = Some(kernel);
        self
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
        limits::check_library_size(record.demonstrations.len(), record.n_samples)?;
        record
            .gp
            .validate()
            .map_err(|e| invalid("gp", e.to_string()))?;
        record
            .gp
            .check_bounds()
            .map_err(|e| invalid("gp", e.to_string()))?;
        if let Some(kernel) = record.kernel {
            let (lo, hi) = KERNEL_RANGE;
            let in_range = |v: f64| (lo..=hi).contains(&v);
            let linear_in_range = kernel.linear.is_none_or(|term| {
                term.weight <= MAX_LINEAR_WEIGHT
                    && term.origin.iter().all(|v| v.abs() <= MAX_COORDINATE)
                    && in_range(term.reach)
            });
            if !(kernel.is_valid()
                && kernel.length_scales.iter().all(|l| in_range(*l))
                && in_range(kernel.noise_ratio)
                && linear_in_range)
            {
                return Err(invalid(
                    "kernel",
                    format!(
                        "{kernel:?} must be finite and within [{lo}, {hi}], a linear term's weight at most {MAX_LINEAR_WEIGHT} and its origin within ±{MAX_COORDINATE} m"
                    ),
                ));
            }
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
                .position(|p| !p.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE))
            {
                return Err(invalid(
                    format!("{here}.positions[{k}]"),
                    format!("not a finite position within ±{MAX_COORDINATE} m of the base"),
                ));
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

    /// Reads and validates a library file (at most [`MAX_LIBRARY_BYTES`], a regular
    /// file or a symlink to one). The file is only read; stale temporary files of
    /// killed writers next to it are removed (see the module doc).
    pub fn load(path: &Path) -> Result<Library, LibraryError> {
        let bytes = limits::read_regular_file(path, MAX_LIBRARY_BYTES)?;
        let library = Self::from_bytes(&bytes).map_err(|e| LibraryError::InFile {
            path: path.to_owned(),
            source: Box::new(e),
        })?;
        // Best effort, and only when no writer is busy: a later save cleans up too.
        if let Ok(target) = resolve_symlinks(path)
            && let Ok(Some(lock)) = DirectoryLock::acquire(&target, false)
        {
            lock.remove_stale_temporaries(&target);
        }
        Ok(library)
    }

    /// Saves the library into `path`, merged with what another writer saved there
    /// (see the module doc): atomic, under the directory lock, following symlinks,
    /// refusing a read-only target. Returns the demonstrations found on disk that this
    /// library lacked.
    pub fn save(&self, path: &Path) -> Result<Saved, LibraryError> {
        let target = resolve_symlinks(path)?;
        let lock = DirectoryLock::acquire(&target, true)?.ok_or_else(|| LibraryError::Locked {
            dir: parent_dir(&target),
            path: target.clone(),
        })?;
        lock.remove_stale_temporaries(&target);
        let existing = match fs::metadata(&target) {
            Ok(meta) => Some(meta),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(source) => {
                return Err(LibraryError::Io {
                    action: "inspect",
                    path: target,
                    source,
                });
            }
        };
        let mut merged = self.clone();
        let mut saved = Saved::default();
        if let Some(meta) = &existing {
            check_replaceable(&target, meta)?;
            let on_disk = Library::load_unlocked(&target)?;
            saved.from_disk = merged.merge_from(on_disk)?;
        }
        atomic_write(&target, &merged.to_bytes(), existing.as_ref())?;
        drop(lock);
        Ok(saved)
    }

    fn load_unlocked(path: &Path) -> Result<Library, LibraryError> {
        let bytes = limits::read_regular_file(path, MAX_LIBRARY_BYTES)?;
        Self::from_bytes(&bytes).map_err(|e| LibraryError::InFile {
            path: path.to_owned(),
            source: Box::new(e),
        })
    }

    /// The library on disk first, then this one's demonstrations that are not on
    /// disk; returns the disk's demonstrations this one lacked.
    fn merge_from(&mut self, on_disk: Library) -> Result<Vec<Demonstration>, LibraryError> {
        if on_disk.n_samples != self.n_samples {
            return Err(LibraryError::Merge(format!(
                "it holds demonstrations of {} samples, this library {}",
                on_disk.n_samples, self.n_samples
            )));
        }
        let ours: HashSet<Vec<u64>> = self.demonstrations.iter().map(fingerprint).collect();
        let theirs: HashSet<Vec<u64>> = on_disk.demonstrations.iter().map(fingerprint).collect();
        let from_disk: Vec<Demonstration> = on_disk
            .demonstrations
            .iter()
            .filter(|d| !ours.contains(&fingerprint(d)))
            .cloned()
            .collect();
        let mut demonstrations = on_disk.demonstrations;
        demonstrations.extend(
            self.demonstrations
                .drain(..)
                .filter(|d| !theirs.contains(&fingerprint(d))),
        );
        limits::check_library_size(demonstrations.len(), self.n_samples)?;
        self.demonstrations = demonstrations;
        Ok(from_disk)
    }
}

/// The bits of a demonstration's positions: equal exactly when it is the same one.
/// The orientation is left out: reading a file renormalises the quaternion, which
/// can change its last bits, and a demonstration read back must still match itself
/// (else every save would add the file's demonstrations a second time).
fn fingerprint(demo: &Demonstration) -> Vec<u64> {
    demo.positions()
        .iter()
        .flat_map(|p| [p.x, p.y, p.z])
        .map(f64::to_bits)
        .collect()
}

/// The path a symlinked library finally points to (relative links resolved against
/// the link's directory); a dangling link gives the path its target would have.
fn resolve_symlinks(path: &Path) -> Result<PathBuf, LibraryError> {
    let mut current = path.to_owned();
    for _ in 0..MAX_SYMLINKS {
        match fs::symlink_metadata(&current) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let link = fs::read_link(&current).map_err(|source| LibraryError::Io {
                    action: "read the symlink",
                    path: current.clone(),
                    source,
                })?;
                current = match current.parent() {
                    Some(dir) => dir.join(link),
                    None => link,
                };
            }
            _ => return Ok(current),
        }
    }
    Err(invalid(
        path.display().to_string(),
        format!("passes through more than {MAX_SYMLINKS} symlinks"),
    ))
}

/// A file may be replaced when it is a regular file and writable; replacing it keeps
/// its mode and owner.
fn check_replaceable(path: &Path, meta: &fs::Metadata) -> Result<(), LibraryError> {
    if !meta.file_type().is_file() {
        return Err(FileError::NotRegular {
            path: path.to_owned(),
            kind: "not a regular file",
        }
        .into());
    }
    if meta.permissions().readonly() {
        return Err(LibraryError::ReadOnly {
            path: path.to_owned(),
        });
    }
    // Write permission as the file system judges it for this process (owner, group,
    // ACLs), without modifying the file.
    match OpenOptions::new().write(true).open(path) {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => Err(LibraryError::ReadOnly {
            path: path.to_owned(),
        }),
        Err(source) => Err(LibraryError::Io {
            action: "open for writing",
            path: path.to_owned(),
            source,
        }),
    }
}

fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    }
}

/// The advisory lock on a library's directory, released on drop. The directory
/// rather than the file is locked: the file is replaced by every save, and a lock file
/// beside it would be litter.
struct DirectoryLock {
    dir: PathBuf,
    _handle: File,
}

impl DirectoryLock {
    /// The lock, waiting up to [`LOCK_TIMEOUT`] for it if `wait`; `None` if another
    /// writer holds it.
    fn acquire(target: &Path, wait: bool) -> Result<Option<DirectoryLock>, LibraryError> {
        let dir = parent_dir(target);
        let handle = File::open(&dir).map_err(|source| LibraryError::Io {
            action: "open the directory of",
            path: target.to_owned(),
            source,
        })?;
        let started = Instant::now();
        loop {
            match handle.try_lock() {
                Ok(()) => {
                    return Ok(Some(DirectoryLock {
                        dir,
                        _handle: handle,
                    }));
                }
                Err(fs::TryLockError::WouldBlock) if wait && started.elapsed() < LOCK_TIMEOUT => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err(fs::TryLockError::WouldBlock) => return Ok(None),
                Err(fs::TryLockError::Error(source)) => {
                    return Err(LibraryError::Io {
                        action: "lock the directory of",
                        path: target.to_owned(),
                        source,
                    });
                }
            }
        }
    }

    /// Removes `.NAME.tmp-*` beside `target`: under the lock, no writer is using one.
    fn remove_stale_temporaries(&self, target: &Path) {
        let Some(name) = target.file_name() else {
            return;
        };
        let prefix = temporary_prefix(name);
        let Ok(entries) = fs::read_dir(&self.dir) else {
            return;
        };
        for entry in entries.flatten() {
            let is_ours = entry
                .file_name()
                .to_str()
                .is_some_and(|n| n.starts_with(&prefix));
            if is_ours && entry.file_type().is_ok_and(|t| t.is_file()) {
                // Best effort: a leftover that cannot be removed harms nothing.
                let _ = fs::remove_file(entry.path());
            }
        }
    }
}

fn temporary_prefix(name: &std::ffi::OsStr) -> String {
    format!(".{}.tmp-", name.to_string_lossy())
}

/// Temporary file in the target's directory, fsync, rename over the target, fsync
/// the directory so the rename itself is durable. Hand-written (a dozen lines) rather
/// than pulling `tempfile` into the FMU's runtime dependencies. The new file gets the
/// mode and owner of the one it replaces.
fn atomic_write(
    path: &Path,
    bytes: &[u8],
    replaced: Option<&fs::Metadata>,
) -> Result<(), LibraryError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let io = |action: &'static str, path: &Path| {
        let path = path.to_owned();
        move |source| LibraryError::Io {
            action,
            path,
            source,
        }
    };
    let dir = parent_dir(path);
    let name = path
        .file_name()
        .ok_or_else(|| invalid(path.display().to_string(), "is not a file path"))?;
    let tmp = dir.join(format!(
        "{}{}-{}",
        temporary_prefix(name),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let write = || -> Result<(), LibraryError> {
        let mut file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(io("create temporary file", &tmp))?;
        if let Some(meta) = replaced {
            file.set_permissions(fs::Permissions::from_mode(meta.mode() & 0o7777))
                .map_err(io("set the mode of", &tmp))?;
            let created = file.metadata().map_err(io("inspect", &tmp))?;
            if (created.uid(), created.gid()) != (meta.uid(), meta.gid())
                && std::os::unix::fs::fchown(&file, Some(meta.uid()), Some(meta.gid())).is_err()
            {
                return Err(LibraryError::Owner {
                    path: path.to_owned(),
                    uid: meta.uid(),
                    gid: meta.gid(),
                });
            }
        }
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
mod tests;
