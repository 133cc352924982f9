//! modelDescription.xml (FMI 2.0 §2.2) written from the FMU's variable table.

use std::io;

use fmi2_cs::model::{Causality, Initial, LogCategory, Model, Start, Variability};
use gpdmp::learner::Learner;
use gpdmp::variables::{Variable, initial_dependencies};
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, Event};

pub const MODEL_NAME: &str = "GpDmpActiveLearner";
pub const MODEL_IDENTIFIER: &str = "GpDmp";

/// Units used by the table, with their SI base units (FMI 2.0 §2.2.2).
const UNITS: [&str; 3] = ["m", "rad", "s"];

fn causality(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

fn variability(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

/// `(element, start)` of a variable's type element; `{}` of an f64 is the shortest
/// string that reads back to the same value, a valid xs:double for finite values.
fn type_element(start: &Start) -> (&'static str, Option<String>) {
    use fmi2_cs::model::ValueType;
    match start {
        Start::Real(v) => ("Real", Some(v.to_string())),
        Start::Integer(v) => ("Integer", Some(v.to_string())),
        Start::Boolean(v) => ("Boolean", Some(v.to_string())),
        Start::String(v) => ("String", Some(v.clone())),
        Start::None(ValueType::Real) => ("Real", None),
        Start::None(ValueType::Integer) => ("Integer", None),
        Start::None(ValueType::Boolean) => ("Boolean", None),
        Start::None(ValueType::String) => ("String", None),
    }
}

/// The XML text of modelDescription.xml for `table` with `guid`.
pub fn model_description(
    table: &[Variable],
    guid: &str,
    generation_tool: &str,
) -> io::Result<String> {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    w.create_element("fmiModelDescription")
        .with_attributes([
            ("fmiVersion", "2.0"),
            ("modelName", MODEL_NAME),
            ("guid", guid),
            (
                "description",
                "Active incremental learning of reaching movement primitives (Maeda et al., CoRL 2017): \
                 GPs per time step, Eq. 5 uncertainty, DMP generalisation, IK to joint references",
            ),
            ("generationTool", generation_tool),
            ("variableNamingConvention", "structured"),
            ("numberOfEventIndicators", "0"),
        ])
        .write_inner_content(|w| {
            w.create_element("CoSimulation")
                .with_attributes([
                    ("modelIdentifier", MODEL_IDENTIFIER),
                    ("canHandleVariableCommunicationStepSize", "true"),
                    ("canGetAndSetFMUstate", "true"),
                    ("canSerializeFMUstate", "true"),
                    ("canNotUseMemoryManagementFunctions", "true"),
                ])
                .write_empty()?;
            w.create_element("UnitDefinitions").write_inner_content(|w| {
                for unit in UNITS {
                    w.create_element("Unit")
                        .with_attribute(("name", unit))
                        .write_inner_content(|w| {
                            w.create_element("BaseUnit").with_attribute((unit, "1")).write_empty()?;
                            Ok(())
                        })?;
                }
                Ok(())
            })?;
            w.create_element("LogCategories").write_inner_content(|w| {
                for category in LogCategory::ALL {
                    w.create_element("Category")
                        .with_attributes([("name", category.name()), ("description", Learner::log_category_description(category))])
                        .write_empty()?;
                }
                Ok(())
            })?;
            w.create_element("DefaultExperiment")
                .with_attributes([("startTime", "0"), ("stopTime", "10"), ("stepSize", "0.01")])
                .write_empty()?;
            w.create_element("ModelVariables").write_inner_content(|w| {
                for v in table {
                    write_variable(w, v)?;
                }
                Ok(())
            })?;
            w.create_element("ModelStructure").write_inner_content(|w| {
                write_model_structure(w, table)
            })?;
            Ok(())
        })?;
    let mut xml = String::from_utf8(w.into_inner()).map_err(io::Error::other)?;
    xml.push('\n');
    Ok(xml)
}

/// `ModelStructure` (FMI 2.0 §2.2.8). Outputs change only in `fmi2DoStep`, so none
/// depends directly on an input: `dependencies=""`. `InitialUnknowns` lists every
/// output with the knowns (inputs, `initial = exact` parameters) its value at the end
/// of Initialization Mode is computed from, as ascending 1-based indices.
fn write_model_structure(w: &mut Writer<Vec<u8>>, table: &[Variable]) -> io::Result<()> {
    let outputs: Vec<(usize, &Variable)> = table
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, v)| (i + 1, v))
        .collect();
    w.create_element("Outputs").write_inner_content(|w| {
        for (index, _) in &outputs {
            w.create_element("Unknown")
                .with_attributes([("index", index.to_string().as_str()), ("dependencies", "")])
                .write_empty()?;
        }
        Ok(())
    })?;
    w.create_element("InitialUnknowns")
        .write_inner_content(|w| {
            for (index, v) in &outputs {
                let mut knowns: Vec<usize> = initial_dependencies(v.id)
                    .into_iter()
                    .map(|known| {
                        table
                            .iter()
                            .position(|row| row.id == known)
                            .map(|i| i + 1)
                            .ok_or_else(|| {
                                io::Error::other(format!("{known:?} is not in the table"))
                            })
                    })
                    .collect::<io::Result<_>>()?;
                knowns.sort_unstable();
                knowns.dedup();
                let dependencies = knowns
                    .iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(" ");
                w.create_element("Unknown")
                    .with_attributes([
                        ("index", index.to_string().as_str()),
                        ("dependencies", dependencies.as_str()),
                    ])
                    .write_empty()?;
            }
            Ok(())
        })?;
    Ok(())
}

fn write_variable(w: &mut Writer<Vec<u8>>, v: &Variable) -> io::Result<()> {
    let value_reference = v.value_reference.to_string();
    let mut attributes = vec![
        ("name", v.name.as_str()),
        ("valueReference", value_reference.as_str()),
        ("description", v.description.as_str()),
        ("causality", causality(v.causality)),
        ("variability", variability(v.variability)),
    ];
    // Inputs take no `initial` attribute (FMI 2.0 §2.2.7, table of combinations).
    match (v.causality, v.initial) {
        (Causality::Input, _) => {}
        (_, Initial::Exact) => attributes.push(("initial", "exact")),
        (_, Initial::Calculated) => attributes.push(("initial", "calculated")),
    }
    let (element, start) = type_element(&v.start);
    w.create_element("ScalarVariable")
        .with_attributes(attributes)
        .write_inner_content(|w| {
            let mut type_attributes = Vec::new();
            if let Some(start) = &start {
                type_attributes.push(("start", start.as_str()));
            }
            if let Some(unit) = v.unit {
                type_attributes.push(("unit", unit));
            }
            w.create_element(element)
                .with_attributes(type_attributes)
                .write_empty()?;
            Ok(())
        })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpdmp::variables::{guid, table};

    fn xml() -> String {
        let table = table();
        model_description(&table, &guid(&table), "test").unwrap()
    }

    #[test]
    fn every_variable_appears_once_with_its_value_reference() {
        let xml = xml();
        for v in table() {
            let needle = format!(
                "name=\"{}\" valueReference=\"{}\"",
                v.name, v.value_reference
            );
            assert_eq!(xml.matches(&needle).count(), 1, "{needle}");
        }
    }

    #[test]
    fn outputs_are_listed_in_model_structure_and_have_no_start() {
        let xml = xml();
        let table = table();
        let n_outputs = table
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .count();
        assert_eq!(xml.matches("<Unknown index=").count(), 2 * n_outputs);
        let outputs = xml
            .split("<Outputs>")
            .nth(1)
            .unwrap()
            .split("</Outputs>")
            .next()
            .unwrap();
        assert_eq!(outputs.matches("dependencies=\"\"").count(), n_outputs);
        let index = |name: &str| table.iter().position(|v| v.name == name).unwrap() + 1;
        let initial = xml.split("<InitialUnknowns>").nth(1).unwrap();
        assert!(initial.contains(&format!(
            "<Unknown index=\"{}\" dependencies=\"{}\"/>",
            index("q_ref[3]"),
            index("q_meas[3]")
        )));
        assert!(initial.contains(&format!(
            "<Unknown index=\"{}\" dependencies=\"\"/>",
            index("executing")
        )));
        let q_ref = xml
            .split("name=\"q_ref[1]\"")
            .nth(1)
            .unwrap()
            .split("</ScalarVariable>")
            .next()
            .unwrap();
        assert!(q_ref.contains("<Real unit=\"rad\"/>"), "{q_ref}");
    }

    #[test]
    fn escapes_attribute_values() {
        let mut table = table();
        table[0].description = "a < b & \"c\"".into();
        let xml = model_description(&table, "{g}", "t").unwrap();
        assert!(
            xml.contains("description=\"a &lt; b &amp; &quot;c&quot;\""),
            "{}",
            &xml[..2000]
        );
    }

    #[test]
    fn declares_the_capabilities_and_not_the_rejected_attribute() {
        let xml = xml();
        assert!(xml.contains("modelIdentifier=\"GpDmp\""));
        assert!(xml.contains("canSerializeFMUstate=\"true\""));
        assert!(!xml.contains("canHandleMultipleSetPerTimeInstant"));
        assert!(!xml.contains("<Annotations"));
        assert!(xml.contains("<String start=\"\"/>"));
    }
}
