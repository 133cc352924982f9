//! `target/fmu/GpDmpArmLoop.ssp` (System Structure and Parameterization 1.0): the
//! closed loop as a system any SSP tool can load. `SystemStructure.ssd` names both
//! FMUs (in `resources/`), connects GpDmp.`q_ref` -> arm.`q_ref` and arm.`q_meas` ->
//! GpDmp.`q_meas`, and binds every parameter to its start value; the default
//! experiment is 100 Hz fixed-step (also as libcosim's OSP annotation).

use std::io;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use fmi2_cs::model::{Causality, ScalarVariable, Start, ValueType};
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, Event};

use crate::archive::Archive;

pub const SSP_NAME: &str = "GpDmpArmLoop.ssp";
const SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
const OSP: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";
/// The communication step of the loop (s): 100 Hz, five 2 ms MuJoCo steps.
const STEP: &str = "0.01";

/// One FMU of the system: its element name, archive path and variable table.
struct Element<Id> {
    name: &'static str,
    source: String,
    table: Vec<ScalarVariable<Id>>,
}

fn type_name(value_type: ValueType) -> &'static str {
    match value_type {
        ValueType::Real => "Real",
        ValueType::Integer => "Integer",
        ValueType::Boolean => "Boolean",
        ValueType::String => "String",
    }
}

fn write_component<Id>(w: &mut Writer<Vec<u8>>, element: &Element<Id>) -> io::Result<()> {
    w.create_element("ssd:Component")
        .with_attributes([
            ("name", element.name),
            ("type", "application/x-fmu-sharedlibrary"),
            ("source", element.source.as_str()),
        ])
        .write_inner_content(|w| {
            w.create_element("ssd:Connectors")
                .write_inner_content(|w| {
                    for v in &element.table {
                        let kind = match v.causality {
                            Causality::Input => "input",
                            Causality::Output => "output",
                            Causality::Parameter => continue,
                        };
                        w.create_element("ssd:Connector")
                            .with_attributes([("name", v.name.as_str()), ("kind", kind)])
                            .write_inner_content(|w| {
                                let name = format!("ssc:{}", type_name(v.value_type()));
                                w.create_element(name.as_str()).write_empty()?;
                                Ok(())
                            })?;
                    }
                    Ok(())
                })?;
            w.create_element("ssd:ParameterBindings")
                .write_inner_content(|w| {
                    w.create_element("ssd:ParameterBinding")
                        .write_inner_content(|w| {
                            w.create_element("ssd:ParameterValues")
                                .write_inner_content(|w| {
                                    let set_name = format!("{} defaults", element.name);
                                    w.create_element("ssv:ParameterSet")
                                        .with_attributes([
                                            ("version", "1.0"),
                                            ("name", set_name.as_str()),
                                        ])
                                        .write_inner_content(|w| {
                                            w.create_element("ssv:Parameters")
                                                .write_inner_content(|w| {
                                                    for v in &element.table {
                                                        if v.causality == Causality::Parameter {
                                                            write_parameter(w, v)?;
                                                        }
                                                    }
                                                    Ok(())
                                                })?;
                                            Ok(())
                                        })?;
                                    Ok(())
                                })?;
                            Ok(())
                        })?;
                    Ok(())
                })?;
            Ok(())
        })?;
    Ok(())
}

fn write_parameter<Id>(w: &mut Writer<Vec<u8>>, v: &ScalarVariable<Id>) -> io::Result<()> {
    let (kind, value) = match &v.start {
        Start::Real(x) => ("ssv:Real", x.to_string()),
        Start::Integer(x) => ("ssv:Integer", x.to_string()),
        Start::Boolean(x) => ("ssv:Boolean", x.to_string()),
        Start::String(x) => ("ssv:String", x.clone()),
        Start::None(_) => return Ok(()),
    };
    w.create_element("ssv:Parameter")
        .with_attribute(("name", v.name.as_str()))
        .write_inner_content(|w| {
            w.create_element(kind)
                .with_attribute(("value", value.as_str()))
                .write_empty()?;
            Ok(())
        })?;
    Ok(())
}

/// The connections of the loop: each joint's reference and measurement.
fn connections() -> Vec<[String; 4]> {
    (1..=7)
        .flat_map(|i| {
            [
                ["gpdmp", "q_ref", "arm", "q_ref"],
                ["arm", "q_meas", "gpdmp", "q_meas"],
            ]
            .map(|[from, out, to, input]| {
                [
                    from.to_owned(),
                    format!("{out}[{i}]"),
                    to.to_owned(),
                    format!("{input}[{i}]"),
                ]
            })
        })
        .collect()
}

/// The XML text of SystemStructure.ssd for the two FMUs stored at `gpdmp` and `arm`
/// inside the archive.
pub fn system_structure(gpdmp_source: &str, arm_source: &str) -> io::Result<String> {
    let gpdmp = Element {
        name: "gpdmp",
        source: gpdmp_source.to_owned(),
        table: gpdmp_fmu::variables::table(),
    };
    let arm = Element {
        name: "arm",
        source: arm_source.to_owned(),
        table: mujoco_arm::variables::table(),
    };
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    w.create_element("ssd:SystemStructureDescription")
        .with_attributes([
            ("xmlns:ssd", SSD),
            ("xmlns:ssc", SSC),
            ("xmlns:ssv", SSV),
            ("xmlns:osp", OSP),
            ("version", "1.0"),
            ("name", "GpDmpArmLoop"),
            ("generationTool", concat!("gpdmp-packaging ", env!("CARGO_PKG_VERSION"))),
        ])
        .write_inner_content(|w| {
            w.create_element("ssd:System")
                .with_attributes([
                    ("name", "GpDmpArmLoop"),
                    (
                        "description",
                        "GpDmp (active incremental learning of movement primitives) driving the MuJoCo arm at 100 Hz",
                    ),
                ])
                .write_inner_content(|w| {
                    w.create_element("ssd:Elements").write_inner_content(|w| {
                        write_component(w, &gpdmp)?;
                        write_component(w, &arm)
                    })?;
                    w.create_element("ssd:Connections").write_inner_content(|w| {
                        for [from, output, to, input] in connections() {
                            w.create_element("ssd:Connection")
                                .with_attributes([
                                    ("startElement", from.as_str()),
                                    ("startConnector", output.as_str()),
                                    ("endElement", to.as_str()),
                                    ("endConnector", input.as_str()),
                                ])
                                .write_empty()?;
                        }
                        Ok(())
                    })?;
                    Ok(())
                })?;
            w.create_element("ssd:DefaultExperiment")
                .with_attributes([("startTime", "0"), ("stopTime", "10")])
                .write_inner_content(|w| {
                    w.create_element("ssd:Annotations").write_inner_content(|w| {
                        w.create_element("ssc:Annotation")
                            .with_attribute(("type", "com.opensimulationplatform"))
                            .write_inner_content(|w| {
                                w.create_element("osp:Algorithm").write_inner_content(|w| {
                                    w.create_element("osp:FixedStepAlgorithm")
                                        .with_attribute(("baseStepSize", STEP))
                                        .write_empty()?;
                                    Ok(())
                                })?;
                                Ok(())
                            })?;
                        Ok(())
                    })?;
                    Ok(())
                })?;
            Ok(())
        })?;
    let mut xml = String::from_utf8(w.into_inner()).map_err(io::Error::other)?;
    xml.push('\n');
    Ok(xml)
}

/// Writes `<out_dir>/GpDmpArmLoop.ssp` from the two packaged FMUs; returns its path.
pub fn package(out_dir: &Path, gpdmp_fmu: &Path, arm_fmu: &Path) -> Result<PathBuf> {
    let source = |fmu: &Path| {
        let name = fmu
            .file_name()
            .expect("an FMU path names a file")
            .to_string_lossy();
        format!("resources/{name}")
    };
    let (gpdmp_source, arm_source) = (source(gpdmp_fmu), source(arm_fmu));
    let ssd =
        system_structure(&gpdmp_source, &arm_source).context("cannot write SystemStructure.ssd")?;
    let mut ssp = Archive::create(out_dir, SSP_NAME)?;
    ssp.add("SystemStructure.ssd", ssd.as_bytes())?;
    for (path, source) in [(gpdmp_fmu, &gpdmp_source), (arm_fmu, &arm_source)] {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        ssp.add_stored(source, &bytes)?;
    }
    ssp.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connects_every_joint_both_ways_between_declared_connectors() {
        let xml = system_structure("resources/GpDmp.fmu", "resources/MujocoArm.fmu").unwrap();
        for i in 1..=7 {
            for connection in [
                format!(
                    "startElement=\"gpdmp\" startConnector=\"q_ref[{i}]\" endElement=\"arm\" endConnector=\"q_ref[{i}]\""
                ),
                format!(
                    "startElement=\"arm\" startConnector=\"q_meas[{i}]\" endElement=\"gpdmp\" endConnector=\"q_meas[{i}]\""
                ),
            ] {
                assert_eq!(xml.matches(&connection).count(), 1, "{connection}");
            }
            assert!(xml.contains(&format!(
                "<ssd:Connector name=\"q_meas[{i}]\" kind=\"input\">"
            )));
            assert!(xml.contains(&format!(
                "<ssd:Connector name=\"q_ref[{i}]\" kind=\"output\">"
            )));
        }
        assert!(xml.contains("<ssv:Parameter name=\"u_trig\">\n"));
        assert!(xml.contains("<ssv:String value=\"free\"/>"));
    }
}
