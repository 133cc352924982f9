//! `generate-models`: writes the arm's URDF and MJCF from the parameter table.

#![forbid(unsafe_code)]

use std::path::PathBuf;

use anyhow::{Context, Result};

fn main() -> Result<()> {
    // The committed files live next to this crate's sources; an argument overrides it.
    let models_dir = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")));
    for file in gpdmp_models::generated_files() {
        let path = models_dir.join(&file.path);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("creating directory {}", dir.display()))?;
        }
        std::fs::write(&path, &file.text).with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
