//! Embeds the MuJoCo library directory as an rpath so that the `gpdmp` binary, the tests
//! and the benchmarks find `libmujoco.so` without `LD_LIBRARY_PATH`.
//!
//! mujoco-rs only emits a link-search path (its build script cannot add link arguments to
//! our binaries), so the rpath has to come from this crate.

use std::path::PathBuf;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    // Set by the workspace's .cargo/config.toml (absolute, `relative = true`) or by the user.
    let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") else {
        // Static or pkg-config linking: nothing to add.
        return;
    };
    let dir = PathBuf::from(dir);
    // Keep the path as given (not canonicalised): `.venv/mujoco` is a link that
    // packaging/setup.sh refreshes, so the rpath survives a rebuilt venv.
    let dir = std::path::absolute(&dir).unwrap_or(dir);
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", dir.display());
}
