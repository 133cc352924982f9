//! The archive the arm FMU and the SSP are written to: a zip file written beside its
//! final name and renamed into place when complete.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use zip::CompressionMethod;
use zip::write::{SimpleFileOptions, ZipWriter};

/// A zip archive being written to `<name>.partial`; [`Archive::finish`] renames it,
/// so a failed packaging never leaves a half-written archive under the final name.
pub struct Archive {
    zip: ZipWriter<fs::File>,
    partial: PathBuf,
    path: PathBuf,
}

impl Archive {
    pub fn create(out_dir: &Path, name: &str) -> Result<Self> {
        fs::create_dir_all(out_dir)
            .with_context(|| format!("cannot create {}", out_dir.display()))?;
        let path = out_dir.join(name);
        let partial = out_dir.join(format!("{name}.partial"));
        let file = fs::File::create(&partial)
            .with_context(|| format!("cannot create {}", partial.display()))?;
        Ok(Self {
            zip: ZipWriter::new(file),
            partial,
            path,
        })
    }

    fn add_with(&mut self, name: &str, bytes: &[u8], options: SimpleFileOptions) -> Result<()> {
        self.zip
            .start_file(name, options)
            .with_context(|| format!("cannot add {name} to {}", self.path.display()))?;
        self.zip
            .write_all(bytes)
            .with_context(|| format!("cannot write {name} into {}", self.path.display()))
    }

    fn deflated() -> SimpleFileOptions {
        SimpleFileOptions::default().compression_method(CompressionMethod::Deflated)
    }

    pub fn add(&mut self, name: &str, bytes: &[u8]) -> Result<()> {
        self.add_with(name, bytes, Self::deflated())
    }

    /// Stored uncompressed: for archives inside the archive (FMUs in an SSP), which
    /// are compressed already and which a tool may read in place.
    pub fn add_stored(&mut self, name: &str, bytes: &[u8]) -> Result<()> {
        self.add_with(
            name,
            bytes,
            SimpleFileOptions::default().compression_method(CompressionMethod::Stored),
        )
    }

    pub fn add_executable(&mut self, name: &str, bytes: &[u8]) -> Result<()> {
        self.add_with(name, bytes, Self::deflated().unix_permissions(0o755))
    }

    /// Completes the archive and moves it to its final name; returns that path.
    pub fn finish(self) -> Result<PathBuf> {
        self.zip
            .finish()
            .with_context(|| format!("cannot finish {}", self.partial.display()))?;
        fs::rename(&self.partial, &self.path)
            .with_context(|| format!("cannot move the archive to {}", self.path.display()))?;
        Ok(self.path)
    }
}
