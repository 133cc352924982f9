//! `target/fmu/MujocoArm.fmu` (FMI 2.0 §2.4): the arm model's cdylib, built like
//! GpDmp's for the glibc 2.17 baseline without debug info, as
//! `binaries/linux64/MujocoArm.so` with the MuJoCo wheel's `libmujoco.so.3.17.0`
//! beside it (found through the `$ORIGIN` rpath), modelDescription.xml from the arm's
//! variable table, the generated MJCF scenes in `resources/`, and the documentation
//! with MuJoCo's Apache-2.0 licence.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use fmi2_cs::model_description::{Description, model_description};
use mujoco_arm::variables::{SCENES, guid, table};

use crate::archive::Archive;
use crate::build_library;

pub const MODEL_IDENTIFIER: &str = "MujocoArm";
/// The MuJoCo library the arm links, as the pinned wheel ships it.
const MUJOCO_LIBRARY: &str = "libmujoco.so.3.17.0";

/// The folder of the wheel's MuJoCo package (`MUJOCO_DYNAMIC_LINK_DIR`, set by the
/// workspace's .cargo/config.toml to `.venv/mujoco`).
fn mujoco_dir(root: &Path) -> PathBuf {
    std::env::var_os("MUJOCO_DYNAMIC_LINK_DIR")
        .map_or_else(|| root.join(".venv/mujoco"), PathBuf::from)
}

fn read(path: &Path, what: &str) -> Result<Vec<u8>> {
    fs::read(path).with_context(|| format!("cannot read {what} {}", path.display()))
}

/// The documentation page: what the FMU is, its ports and the platform it needs.
fn documentation() -> String {
    let rows: String = table()
        .iter()
        .map(|v| {
            format!(
                "<tr><td><code>{}</code></td><td>{:?}</td><td>{}</td><td>{}</td></tr>\n",
                v.name,
                v.causality,
                v.unit.unwrap_or(""),
                v.description.replace('&', "&amp;").replace('<', "&lt;")
            )
        })
        .collect();
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>MujocoArm</title></head><body>\n\
         <h1>MujocoArm: a 7-DoF arm simulated by MuJoCo 3.17.0</h1>\n\
         <p>An FMI 2.0 Co-Simulation FMU. Set the position-servo references <code>q_ref[1..7]</code>; \
         each <code>fmi2DoStep</code> runs MuJoCo steps of <code>physics.timestep</code> (2 ms) that end \
         exactly on the next communication point, so a step size must be a whole number of them \
         (10 ms at 100 Hz). Outputs do not feed through from the inputs (a reference acts in the next \
         step), so a controller fed by <code>q_meas</code> forms no algebraic loop.</p>\n\
         <p>Scenes (<code>resources/scenes/</code>): {scenes}; or the path of an MJCF file that \
         includes the arm (<code>arm/lwr.xml</code>). A missing or broken scene is refused at \
         <code>fmi2Instantiate</code> (the shipped default) or by the <code>fmi2SetString</code> that \
         names it; a non-finite reference is refused with a log line and the arm holds its last one.</p>\n\
         <h2>Platform</h2>\n<p>linux64 only. <code>binaries/linux64/MujocoArm.so</code> loads the \
         bundled <code>libmujoco.so.3.17.0</code> (from the <code>mujoco</code> 3.17.0 wheel, \
         manylinux_2_27) through an <code>$ORIGIN</code> rpath. That library needs <b>glibc 2.27 or \
         newer</b>: this is the FMU's floor.</p>\n\
         <h2>Licences</h2>\n<p>MuJoCo is Copyright DeepMind Technologies Limited, under the Apache \
         License 2.0: <a href=\"licenses/MuJoCo-LICENSE.txt\">licenses/MuJoCo-LICENSE.txt</a>, \
         third-party notices in <a href=\"licenses/MuJoCo-LICENSES_THIRD_PARTY.md\">\
         licenses/MuJoCo-LICENSES_THIRD_PARTY.md</a>.</p>\n\
         <h2>Variables</h2>\n<table border=\"1\"><tr><th>name</th><th>causality</th><th>unit</th>\
         <th>description</th></tr>\n{rows}</table>\n</body></html>\n",
        scenes = SCENES.join(", "),
    )
}

/// Builds the arm's cdylib and writes `<out_dir>/MujocoArm.fmu`; returns its path.
pub fn package(root: &Path, target: &Path, out_dir: &Path) -> Result<PathBuf> {
    let library_path = build_library(root, target, "mujoco-arm-fmu", "libmujoco_arm_fmu.so")?;
    let library = read(&library_path, "the arm's library")?;
    let mujoco = mujoco_dir(root);
    let mujoco_library = read(&mujoco.join(MUJOCO_LIBRARY), "the MuJoCo library")?;
    let licenses = mujoco
        .canonicalize()
        .with_context(|| format!("cannot resolve {}", mujoco.display()))?
        .with_file_name("mujoco-3.17.0.dist-info")
        .join("licenses");
    let license = read(&licenses.join("LICENSE"), "MuJoCo's licence")?;
    let third_party = read(
        &licenses.join("LICENSES_THIRD_PARTY.md"),
        "MuJoCo's third-party notices",
    )?;

    let table = table();
    let info = Description {
        model_name: "MujocoArm",
        model_identifier: MODEL_IDENTIFIER,
        description: "A 7-DoF arm with position servos simulated by MuJoCo 3.17.0: joint references in; \
                      joint positions and velocities, hand pose and contacts out",
        generation_tool: concat!("gpdmp-packaging ", env!("CARGO_PKG_VERSION")),
        default_experiment: (0.0, 10.0, 0.01),
    };
    let xml = model_description::<mujoco_arm::Arm>(&info, &table, &guid(&table))
        .context("cannot write the arm's modelDescription.xml")?;

    let mut fmu = Archive::create(out_dir, &format!("{MODEL_IDENTIFIER}.fmu"))?;
    fmu.add("modelDescription.xml", xml.as_bytes())?;
    fmu.add_executable(&format!("binaries/linux64/{MODEL_IDENTIFIER}.so"), &library)?;
    fmu.add_executable(
        &format!("binaries/linux64/{MUJOCO_LIBRARY}"),
        &mujoco_library,
    )?;
    fmu.add(
        "resources/arm/lwr.xml",
        &read(&root.join("models/arm/lwr.xml"), "the arm's MJCF")?,
    )?;
    for scene in SCENES {
        let path = root.join(format!("models/scenes/{scene}.xml"));
        fmu.add(
            &format!("resources/scenes/{scene}.xml"),
            &read(&path, "a scene")?,
        )?;
    }
    fmu.add("documentation/index.html", documentation().as_bytes())?;
    fmu.add("documentation/licenses/MuJoCo-LICENSE.txt", &license)?;
    fmu.add(
        "documentation/licenses/MuJoCo-LICENSES_THIRD_PARTY.md",
        &third_party,
    )?;
    fmu.finish()
}
