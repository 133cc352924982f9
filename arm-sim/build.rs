//! The crate's own tests link MuJoCo: embed the MuJoCo library directory as their
//! rpath (as the host does), so they run without `LD_LIBRARY_PATH`. Link arguments of
//! a library reach only its own targets, never the binaries that depend on it.

use std::path::PathBuf;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") else {
        return;
    };
    let dir = PathBuf::from(dir);
    let dir = std::path::absolute(&dir).unwrap_or(dir);
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", dir.display());
}
