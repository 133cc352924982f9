//! `package-fmu`: builds `target/fmu/GpDmp.fmu` (FMI 2.0 §2.4): the cdylib as
//! `binaries/linux64/GpDmp.so`, modelDescription.xml from the variable table, and
//! the arm's URDF in `resources/`.

#![forbid(unsafe_code)]

mod model_description;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use zip::CompressionMethod;
use zip::write::{SimpleFileOptions, ZipWriter};

use model_description::{MODEL_IDENTIFIER, model_description};

/// The workspace root: this crate lives in `<root>/packaging`.
fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("packaging/ has a parent")
        .to_path_buf()
}

fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from)
}

/// `cargo build --release -p gpdmp --lib` with the cargo that runs us (`CARGO`).
fn build_library(root: &Path) -> Result<()> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(&cargo)
        .current_dir(root)
        .args(["build", "--release", "-p", "gpdmp", "--lib"])
        .status()
        .with_context(|| format!("cannot run {}", cargo.to_string_lossy()))?;
    if !status.success() {
        bail!("cargo build --release -p gpdmp --lib failed ({status})");
    }
    Ok(())
}

fn add_file(
    zip: &mut ZipWriter<fs::File>,
    name: &str,
    bytes: &[u8],
    options: SimpleFileOptions,
) -> Result<()> {
    zip.start_file(name, options)
        .with_context(|| format!("cannot add {name} to the FMU"))?;
    zip.write_all(bytes)
        .with_context(|| format!("cannot write {name} into the FMU"))?;
    Ok(())
}

fn main() -> Result<()> {
    let root = workspace_root();
    build_library(&root)?;
    let target = target_dir(&root);
    let library_path = target.join("release").join("libgpdmp.so");
    let library = fs::read(&library_path)
        .with_context(|| format!("cannot read {}", library_path.display()))?;
    let urdf_path = root.join("models/arm/lwr.urdf");
    let urdf = fs::read(&urdf_path)
        .with_context(|| format!("cannot read the arm's URDF {}", urdf_path.display()))?;

    let table = gpdmp::variables::table();
    let guid = gpdmp::variables::guid(&table);
    let tool = concat!("gpdmp-packaging ", env!("CARGO_PKG_VERSION"));
    let xml =
        model_description(&table, &guid, tool).context("cannot write modelDescription.xml")?;

    let out_dir = target.join("fmu");
    fs::create_dir_all(&out_dir).with_context(|| format!("cannot create {}", out_dir.display()))?;
    let fmu_path = out_dir.join(format!("{MODEL_IDENTIFIER}.fmu"));
    let partial = out_dir.join(format!("{MODEL_IDENTIFIER}.fmu.partial"));
    let file = fs::File::create(&partial)
        .with_context(|| format!("cannot create {}", partial.display()))?;
    let mut zip = ZipWriter::new(file);
    let deflate = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated);
    add_file(&mut zip, "modelDescription.xml", xml.as_bytes(), deflate)?;
    add_file(
        &mut zip,
        &format!("binaries/linux64/{MODEL_IDENTIFIER}.so"),
        &library,
        deflate.unix_permissions(0o755),
    )?;
    add_file(
        &mut zip,
        &format!("resources/{}", gpdmp::learner::URDF_RESOURCE),
        &urdf,
        deflate,
    )?;
    zip.finish().context("cannot finish the FMU archive")?;
    fs::rename(&partial, &fmu_path)
        .with_context(|| format!("cannot move the FMU to {}", fmu_path.display()))?;
    println!("{}", fmu_path.display());
    Ok(())
}
