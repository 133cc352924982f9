//! The bounds on everything that enters the learner, and the checks that enforce them.
//!
//! Every way data reaches an instance — the library file, a deserialised FMU state
//! (FMI 2.0 §2.1.8, `fmi2DeSerializeFMUstate`), the parameters set by the importer and
//! the URDF — goes through the checks here, so a crafted input is refused with a
//! clear error before anything is allocated from it or computed with it:
//!
//! | what                              | bound                          |
//! |-----------------------------------|--------------------------------|
//! | library file size                 | [`MAX_LIBRARY_BYTES`]          |
//! | URDF file size                    | [`MAX_URDF_BYTES`]             |
//! | URDF element nesting depth        | [`MAX_XML_DEPTH`]              |
//! | samples per demonstration N       | [`MIN_N_SAMPLES`] ..= [`MAX_N_SAMPLES`] |
//! | demonstrations D                  | ≤ [`MAX_DEMONSTRATIONS`]       |
//! | D · N (stored points)             | ≤ [`MAX_LIBRARY_POINTS`]       |
//! | DMP basis functions               | 1 ..= [`MAX_N_BASIS`]          |
//! | movement duration                 | [`MIN_DURATION`] ..= [`MAX_DURATION`] s |
//! | measured joints beyond the limits | ≤ [`JOINT_LIMIT_TOLERANCE`] rad |
//! | samples of one recording          | ≤ [`MAX_RECORDING_SAMPLES`]    |
//! | DMP gains α_y, β_y; α_z           | (0, [`MAX_DMP_GAIN`]]; (0, [`MAX_PHASE_DECAY`]] |
//! | GP length scales, σ_f, σ_s        | [[`MIN_GP_SCALE`], [`MAX_GP_SCALE`]] m |
//! | GP noise-to-signal ratio σ_s / σ_f | [`KERNEL_RANGE`]              |
//! | kernel's linear weight            | [0, [`MAX_LINEAR_WEIGHT`]]     |
//! | stored kernel ℓ and ρ             | [`KERNEL_RANGE`]               |
//! | goals and candidates              | within ±[`MAX_COORDINATE`] m per axis |
//! | joint positions                   | finite, \|q\| ≤ [`MAX_JOINT_ANGLE`] rad |
//! | file paths                        | ≤ [`MAX_PATH_BYTES`] bytes     |
//!
//! The FMU binding applies these bounds to its parameters, inputs and outputs as a
//! whole: a setter checks the values it would leave, and a restored state is checked
//! before it is used.
//!
//! Files are only read when they are regular files: a FIFO, a device (`/dev/zero`), a
//! socket or a directory is refused without blocking on it, and no more than the
//! bound is ever read.

use std::fs::{File, OpenOptions};
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Largest library file read (bytes): 10 000 demonstrations of 100 samples written
/// by [`crate::library::Library::to_bytes`] take about 90 MB.
pub const MAX_LIBRARY_BYTES: u64 = 256 << 20;
/// Largest URDF file read (bytes); the shipped arm's is 8 kB.
pub const MAX_URDF_BYTES: u64 = 16 << 20;
/// Deepest element nesting accepted in a URDF. A URDF nests about 4 deep; the XML
/// parser behind `urdf-rs` recurses per level and overflows the stack at about 15 000.
pub const MAX_XML_DEPTH: usize = 64;
/// Fewest samples per demonstration: the DMP's fit needs four (second differences
/// at both ends), and from four on its terminal correction ends every movement on the
/// goal (measured: below 0.0001 mm for N = 4 to 100, against 32 mm at N = 4 without
/// it), so the accuracy no longer depends on N; the learner test
/// `from_the_minimum_n_samples_a_movement_ends_on_its_goal` holds it to 0.05 mm. With
/// N = 2 or 3 every execute failed.
pub const MIN_N_SAMPLES: usize = 4;
/// Most samples per demonstration.
pub const MAX_N_SAMPLES: usize = 10_000;
/// Most demonstrations a library holds.
pub const MAX_DEMONSTRATIONS: usize = 10_000;
/// Most stored points D · N: 10 000 demonstrations of 100 samples. It bounds the
/// memory of the GP's D × 3N whitened targets (24 MB at the bound).
pub const MAX_LIBRARY_POINTS: usize = 1_000_000;
/// Most DMP basis functions.
pub const MAX_N_BASIS: usize = 1_000;
/// Shortest movement duration (s). Far below what the joint-speed bound lets the arm
/// do anyway; at 1e-300 s the DMP's time constant underflows and the reference
/// becomes NaN.
pub const MIN_DURATION: f64 = 0.1;
/// Longest movement duration (s).
pub const MAX_DURATION: f64 = 3600.0;
/// How far (rad) a measured joint may be beyond its URDF limit: a servo that holds a
/// posture at the limit overshoots it by a little, a posture further out is not one
/// the arm can have.
pub const JOINT_LIMIT_TOLERANCE: f64 = 0.05;
/// Most samples one recording (`teach` high) may hold: 100 minutes at 100 Hz.
pub const MAX_RECORDING_SAMPLES: usize = 600_000;
/// Largest DMP damping α_y and stiffness ratio β_y (Eq. 6); the defaults are 25 and 6.25.
pub const MAX_DMP_GAIN: f64 = 1_000.0;
/// Largest decay α_z of the canonical system: the phase ends at exp(−α_z), which
/// stays a normal number.
pub const MAX_PHASE_DECAY: f64 = 100.0;
/// Smallest GP length scale, signal and noise standard deviation (m).
pub const MIN_GP_SCALE: f64 = 1e-6;
/// Largest GP length scale, signal and noise standard deviation (m).
pub const MAX_GP_SCALE: f64 = 100.0;
/// Largest weight of the kernel's linear term (decision 6 of [`crate::gp`]): beyond it
/// the squared exponential hardly shapes the kernel any more.
pub const MAX_LINEAR_WEIGHT: f64 = 100.0;
/// Bounds on a stored kernel's length scales (m), noise ratio and linear term's reach (m): wider than the
/// fit's own bounds (1 mm to 100 m, ratio 1e-3 to 10) and the parameters'.
pub const KERNEL_RANGE: (f64, f64) = (1e-6, 1e3);
/// Goals and candidates farther than this from the arm's base (m, per coordinate) are
/// input errors, not reaching targets.
pub const MAX_COORDINATE: f64 = 10.0;
/// Largest joint position magnitude (rad) before the URDF limits are known.
pub const MAX_JOINT_ANGLE: f64 = 4.0 * std::f64::consts::PI;
/// Longest `library_path` or `robot_description` (Linux's PATH_MAX).
pub const MAX_PATH_BYTES: usize = 4096;

/// Why a file was not read.
#[derive(Debug, Error)]
pub enum FileError {
    #[error("cannot {action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path} is {kind}, not a regular file")]
    NotRegular { path: PathBuf, kind: &'static str },
    #[error("{path} is larger than the {limit} bytes this FMU reads")]
    TooLarge { path: PathBuf, limit: u64 },
}

/// What is out of bounds.
#[derive(Debug, Error, PartialEq)]
pub enum LimitError {
    #[error("{what} is {value}, outside [{min}, {max}]")]
    OutOfRange {
        what: &'static str,
        value: String,
        min: String,
        max: String,
    },
    #[error(
        "{demonstrations} demonstrations of {n_samples} samples exceed the {MAX_LIBRARY_POINTS} stored points a library may hold"
    )]
    TooManyPoints {
        demonstrations: usize,
        n_samples: usize,
    },
    #[error("{what}: {problem}")]
    Invalid { what: &'static str, problem: String },
    #[error("the XML nests elements deeper than {MAX_XML_DEPTH} levels (at byte {position})")]
    TooDeep { position: u64 },
}

/// The kind of a non-regular file, for the error message.
fn kind_of(file_type: std::fs::FileType) -> &'static str {
    if file_type.is_dir() {
        "a directory"
    } else if file_type.is_fifo() {
        "a FIFO"
    } else if file_type.is_char_device() {
        "a character device"
    } else if file_type.is_block_device() {
        "a block device"
    } else if file_type.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Reads a regular file of at most `max_bytes`. The file is opened non-blocking, so a
/// FIFO without a writer is refused instead of blocking, and its type is checked on
/// the open descriptor (no window between the check and the read).
pub fn read_regular_file(path: &Path, max_bytes: u64) -> Result<Vec<u8>, FileError> {
    let io = |action| {
        move |source| FileError::Io {
            action,
            path: path.to_owned(),
            source,
        }
    };
    let file: File = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(io("open"))?;
    let meta = file.metadata().map_err(io("inspect"))?;
    if !meta.file_type().is_file() {
        return Err(FileError::NotRegular {
            path: path.to_owned(),
            kind: kind_of(meta.file_type()),
        });
    }
    let too_large = || FileError::TooLarge {
        path: path.to_owned(),
        limit: max_bytes,
    };
    if meta.len() > max_bytes {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // The file may grow between the stat and the read: never read past the bound.
    file.take(max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(io("read"))?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_large());
    }
    Ok(bytes)
}

/// Checks that no element of `xml` nests deeper than [`MAX_XML_DEPTH`], with a
/// streaming (non-recursive) reader, before a recursive parser sees the text. Text
/// that is not well-formed passes up to its first error: the parser reports it.
pub fn check_xml_depth(xml: &str) -> Result<(), LimitError> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut depth = 0usize;
    loop {
        match reader.read_event() {
            Ok(Event::Start(_)) => {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    return Err(LimitError::TooDeep {
                        position: reader.buffer_position(),
                    });
                }
            }
            Ok(Event::End(_)) => depth = depth.saturating_sub(1),
            Ok(Event::Eof) | Err(_) => return Ok(()),
            Ok(_) => {}
        }
    }
}

/// `value` within `min..=max`.
pub fn check_range(
    what: &'static str,
    value: usize,
    min: usize,
    max: usize,
) -> Result<(), LimitError> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(LimitError::OutOfRange {
            what,
            value: value.to_string(),
            min: min.to_string(),
            max: max.to_string(),
        })
    }
}

/// `value` finite and within `min..=max`.
pub fn check_real(what: &'static str, value: f64, min: f64, max: f64) -> Result<(), LimitError> {
    if value.is_finite() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(LimitError::OutOfRange {
            what,
            value: value.to_string(),
            min: min.to_string(),
            max: max.to_string(),
        })
    }
}

/// `value` finite, positive and at most `max`.
pub fn check_positive(what: &'static str, value: f64, max: f64) -> Result<(), LimitError> {
    check_real(what, value, f64::MIN_POSITIVE, max)
}

/// Every coordinate finite and within ±[`MAX_COORDINATE`] m.
pub fn check_coordinates(what: &'static str, values: &[f64]) -> Result<(), LimitError> {
    values
        .iter()
        .try_for_each(|v| check_real(what, *v, -MAX_COORDINATE, MAX_COORDINATE))
}

/// A file path of at most [`MAX_PATH_BYTES`] bytes.
pub fn check_path(what: &'static str, path: &str) -> Result<(), LimitError> {
    check_range(what, path.len(), 0, MAX_PATH_BYTES)
}

/// The size of a library: N within its bounds, D ≤ [`MAX_DEMONSTRATIONS`] and
/// D · N ≤ [`MAX_LIBRARY_POINTS`].
pub fn check_library_size(demonstrations: usize, n_samples: usize) -> Result<(), LimitError> {
    check_range("n_samples", n_samples, MIN_N_SAMPLES, MAX_N_SAMPLES)?;
    check_range(
        "the number of demonstrations",
        demonstrations,
        0,
        MAX_DEMONSTRATIONS,
    )?;
    if demonstrations.saturating_mul(n_samples) > MAX_LIBRARY_POINTS {
        return Err(LimitError::TooManyPoints {
            demonstrations,
            n_samples,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.unwrap().success());
        let err = read_regular_file(&fifo, 1000).unwrap_err();
        assert!(err.to_string().contains("is a FIFO"), "{err}");
    }

    #[test]
    fn devices_and_directories_are_refused() {
        let err = read_regular_file(Path::new("/dev/zero"), 1000).unwrap_err();
        assert!(err.to_string().contains("a character device"), "{err}");
        let dir = tempfile::tempdir().unwrap();
        let err = read_regular_file(dir.path(), 1000).unwrap_err();
        assert!(err.to_string().contains("a directory"), "{err}");
    }

    #[test]
    fn a_file_over_the_bound_is_refused_and_one_at_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f");
        std::fs::write(&path, [7u8; 100]).unwrap();
        assert_eq!(read_regular_file(&path, 100).unwrap().len(), 100);
        let err = read_regular_file(&path, 99).unwrap_err();
        assert!(
            matches!(err, FileError::TooLarge { limit: 99, .. }),
            "{err}"
        );
    }

    #[test]
    fn nesting_is_bounded_before_parsing() {
        let nested = |depth: usize| format!("{}{}", "<a>".repeat(depth), "</a>".repeat(depth));
        assert_eq!(check_xml_depth(&nested(MAX_XML_DEPTH)), Ok(()));
        assert!(matches!(
            check_xml_depth(&nested(MAX_XML_DEPTH + 1)),
            Err(LimitError::TooDeep { .. })
        ));
        // Self-closing elements do not nest.
        assert_eq!(check_xml_depth(&"<a/>".repeat(100_000)), Ok(()));
        assert!(matches!(
            check_xml_depth(&nested(15_000)),
            Err(LimitError::TooDeep { .. })
        ));
    }

    #[test]
    fn library_sizes_are_bounded() {
        assert_eq!(check_library_size(MAX_DEMONSTRATIONS, 100), Ok(()));
        assert!(check_library_size(MAX_DEMONSTRATIONS + 1, 100).is_err());
        assert!(check_library_size(0, MAX_N_SAMPLES + 1).is_err());
        assert!(check_library_size(0, MIN_N_SAMPLES - 1).is_err());
        assert!(matches!(
            check_library_size(1_000, 1_001),
            Err(LimitError::TooManyPoints { .. })
        ));
    }
}
