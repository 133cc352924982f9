//! Embeds the MuJoCo library directory as an rpath, from a build script, so that the
//! binaries, tests and benchmarks of a crate that links MuJoCo find `libmujoco.so`
//! without `LD_LIBRARY_PATH`.
//!
//! mujoco-rs only emits a link-search path (its build script cannot add link arguments
//! to other crates' binaries), and link arguments of a library reach only its own
//! targets, so every crate with MuJoCo-linking targets calls [`embed`] from its
//! `build.rs`.

#![forbid(unsafe_code)]

use std::path::PathBuf;

/// Which of the crate's targets get the rpath.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Targets {
    /// Binaries, tests, benchmarks and examples (`cargo::rustc-link-arg`).
    All,
    /// The integration and unit tests only (`cargo::rustc-link-arg-tests`).
    Tests,
}

/// Prints the build-script instructions for `targets`; nothing when
/// `MUJOCO_DYNAMIC_LINK_DIR` is unset (static or pkg-config linking).
pub fn embed(targets: Targets) {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    // Set by the workspace's .cargo/config.toml (absolute, `relative = true`) or by the user.
    let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") else {
        return;
    };
    println!("{}", instruction(targets, &PathBuf::from(dir)));
}

/// The `cargo::rustc-link-arg*` line for `dir`. The path is kept as given, made
/// absolute but not canonicalised: `.venv/mujoco` is a link that packaging/setup.sh
/// refreshes, so the rpath survives a rebuilt venv.
fn instruction(targets: Targets, dir: &std::path::Path) -> String {
    let dir = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    let key = match targets {
        Targets::All => "rustc-link-arg",
        Targets::Tests => "rustc-link-arg-tests",
    };
    format!("cargo::{key}=-Wl,-rpath,{}", dir.display())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_instruction_names_the_targets_and_keeps_the_link_unresolved() {
        let dir = std::path::Path::new("/opt/venv/mujoco");
        assert_eq!(
            instruction(Targets::All, dir),
            "cargo::rustc-link-arg=-Wl,-rpath,/opt/venv/mujoco"
        );
        assert_eq!(
            instruction(Targets::Tests, dir),
            "cargo::rustc-link-arg-tests=-Wl,-rpath,/opt/venv/mujoco"
        );
        let relative = instruction(Targets::All, std::path::Path::new(".venv/mujoco"));
        let cwd = std::env::current_dir().unwrap();
        assert_eq!(
            relative,
            format!(
                "cargo::rustc-link-arg=-Wl,-rpath,{}",
                cwd.join(".venv/mujoco").display()
            )
        );
    }
}
