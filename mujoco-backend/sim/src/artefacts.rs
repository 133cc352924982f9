//! Where the packaged FMUs are by default: `target/fmu/` of the cargo build tree that
//! the running executable belongs to (the `gpdmp` binary in `target/release/`, a test in
//! `target/debug/deps/`), found at run time, so that a moved or copied workspace still
//! finds its own FMUs and a missing one is named with its full path.

use std::path::{Path, PathBuf};

use thiserror::Error;

/// The learner's FMU, as `package-fmu` names it.
pub const GPDMP_FMU: &str = "GpDmp.fmu";
/// The arm's FMU, as `package-fmu` names it.
pub const ARM_FMU: &str = "MujocoArm.fmu";

#[derive(Debug, Error)]
pub enum ArtefactError {
    #[error("cannot locate the running executable")]
    Executable(#[source] std::io::Error),
    #[error(
        "{} is not inside a cargo `target` folder, so there is no default FMU path: give the FMU's path",
        .0.display()
    )]
    NoTargetDir(PathBuf),
    #[error(
        "{} does not exist: build it with `cargo run --release -p gpdmp-packaging --bin package-fmu`, or give another path",
        .0.display()
    )]
    Missing(PathBuf),
}

/// The cargo target folder of the running executable: its nearest ancestor named
/// `target`.
pub fn target_dir() -> Result<PathBuf, ArtefactError> {
    let exe = std::env::current_exe().map_err(ArtefactError::Executable)?;
    target_dir_of(&exe).ok_or(ArtefactError::NoTargetDir(exe))
}

fn target_dir_of(exe: &Path) -> Option<PathBuf> {
    exe.ancestors()
        .skip(1)
        .find(|dir| dir.file_name().is_some_and(|name| name == "target"))
        .map(Path::to_path_buf)
}

/// The workspace the running executable was built in: the parent of [`target_dir`].
pub fn workspace_dir() -> Result<PathBuf, ArtefactError> {
    let target = target_dir()?;
    Ok(target
        .parent()
        .map_or_else(|| target.clone(), Path::to_path_buf))
}

/// `target/fmu/<file>` of the running executable's build tree, which must exist.
pub fn packaged_fmu(file: &str) -> Result<PathBuf, ArtefactError> {
    existing(target_dir()?.join("fmu").join(file))
}

/// The FMU to run: `given` if the user gave one, else `target/fmu/<file>`; either way
/// it must exist.
pub fn fmu_path(given: Option<PathBuf>, file: &str) -> Result<PathBuf, ArtefactError> {
    match given {
        Some(path) => existing(path),
        None => packaged_fmu(file),
    }
}

/// `path` if it exists, else the error naming it.
pub fn existing(path: PathBuf) -> Result<PathBuf, ArtefactError> {
    if path.exists() {
        Ok(path)
    } else {
        Err(ArtefactError::Missing(path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_folder_is_the_nearest_ancestor_named_target() {
        assert_eq!(
            target_dir_of(Path::new("/w/target/release/gpdmp")),
            Some(PathBuf::from("/w/target"))
        );
        assert_eq!(
            target_dir_of(Path::new("/w/target/debug/deps/closed_loop-1f2e")),
            Some(PathBuf::from("/w/target"))
        );
        assert_eq!(target_dir_of(Path::new("/usr/local/bin/gpdmp")), None);
        // This test runs from the workspace's own build tree.
        let target = target_dir().unwrap();
        assert!(target.join("..").join("Cargo.toml").is_file());
        assert_eq!(workspace_dir().unwrap(), target.parent().unwrap());
    }

    #[test]
    fn a_missing_fmu_is_named_with_its_path() {
        let path = PathBuf::from("/nowhere/target/fmu/GpDmp.fmu");
        let err = existing(path).unwrap_err().to_string();
        assert!(
            err.starts_with("/nowhere/target/fmu/GpDmp.fmu does not exist"),
            "{err}"
        );
    }
}
