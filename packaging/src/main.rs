//! `package-fmu`: builds `target/fmu/GpDmp.fmu` (FMI 2.0 §2.4): the cdylib as
//! `binaries/linux64/GpDmp.so` (linked for glibc 2.17, without debug info),
//! modelDescription.xml and `documentation/index.html` from the variable table, and
//! the arm's URDF in `resources/`; then the arm FMU `MujocoArm.fmu` ([`arm_fmu`]) and
//! the SSP of the loop of both, `GpDmpArmLoop.ssp` ([`ssp`]).

#![forbid(unsafe_code)]

mod archive;
mod arm_fmu;
mod documentation;
mod model_description;
mod ssp;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use zip::CompressionMethod;
use zip::write::{SimpleFileOptions, ZipWriter};

use documentation::documentation;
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

/// The target of the shipped library: x86-64 Linux linked against the glibc 2.17
/// baseline (manylinux2014), so the FMU loads on any distribution from RHEL 7 and
/// Ubuntu 14.04 on, whatever glibc the build machine has. cargo-zigbuild takes the
/// glibc version as a suffix of the triple.
const TRIPLE: &str = "x86_64-unknown-linux-gnu";
const GLIBC: &str = "2.17";
/// The cargo profile of the shipped library, `dist`: release without debug info (see the
/// workspace Cargo.toml).
const PROFILE: &str = "dist";

/// `cargo zigbuild --profile dist -p <package> --lib --target x86_64-unknown-linux-gnu.2.17`:
/// cargo-zigbuild and zig (the `ziglang` wheel, run as `python -m ziglang`) come from
/// the project venv that packaging/setup.sh installs. Returns the path of the library
/// `library` (the file name cargo gives the package's cdylib).
fn build_library(root: &Path, target_dir: &Path, package: &str, library: &str) -> Result<PathBuf> {
    let venv = root.join(".venv/bin");
    let zigbuild = venv.join("cargo-zigbuild");
    let status = Command::new(&zigbuild)
        .current_dir(root)
        .env("CARGO_ZIGBUILD_PYTHON_PATH", venv.join("python"))
        .args([
            "zigbuild",
            "--locked",
            "--profile",
            PROFILE,
            "-p",
            package,
            "--lib",
        ])
        .args(["--target", &format!("{TRIPLE}.{GLIBC}")])
        .status()
        .with_context(|| {
            format!(
                "cannot run {} (run `bash packaging/setup.sh` first)",
                zigbuild.display()
            )
        })?;
    if !status.success() {
        bail!(
            "cargo zigbuild of the {package} library for {TRIPLE} (glibc {GLIBC}) failed ({status})"
        );
    }
    Ok(target_dir.join(TRIPLE).join(PROFILE).join(library))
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
    let target = target_dir(&root);
    let library_path = build_library(&root, &target, "gpdmp-fmu", "libgpdmp_fmu.so")?;
    let library = fs::read(&library_path)
        .with_context(|| format!("cannot read {}", library_path.display()))?;
    let urdf_path = root.join("models/arm/lwr.urdf");
    let urdf = fs::read(&urdf_path)
        .with_context(|| format!("cannot read the arm's URDF {}", urdf_path.display()))?;

    let table = gpdmp_fmu::variables::table();
    let guid = gpdmp_fmu::variables::guid(&table);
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
    let html = documentation(&table, &guid);
    add_file(
        &mut zip,
        "documentation/index.html",
        html.as_bytes(),
        deflate,
    )?;
    add_file(
        &mut zip,
        &format!("binaries/linux64/{MODEL_IDENTIFIER}.so"),
        &library,
        deflate.unix_permissions(0o755),
    )?;
    add_file(
        &mut zip,
        &format!("resources/{}", gpdmp_fmu::interface::URDF_RESOURCE),
        &urdf,
        deflate,
    )?;
    zip.finish().context("cannot finish the FMU archive")?;
    fs::rename(&partial, &fmu_path)
        .with_context(|| format!("cannot move the FMU to {}", fmu_path.display()))?;
    println!("{}", fmu_path.display());
    let arm_path = arm_fmu::package(&root, &target, &out_dir)?;
    println!("{}", arm_path.display());
    println!(
        "{}",
        ssp::package(&out_dir, &fmu_path, &arm_path)?.display()
    );
    Ok(())
}
