//! The tests link MuJoCo through the shared simulation: embed the MuJoCo library
//! directory as their rpath (as the host does), so they run without `LD_LIBRARY_PATH`.

use std::path::PathBuf;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") else {
        return;
    };
    let dir = PathBuf::from(dir);
    let dir = std::path::absolute(&dir).unwrap_or(dir);
    println!("cargo::rustc-link-arg-tests=-Wl,-rpath,{}", dir.display());
}
