//! modelDescription.xml (FMI 2.0 §2.2) written from a model's variable table, for a
//! Co-Simulation FMU of this layer: what it exports is what the file declares.

use std::io;

use quick_xml::Writer;
use quick_xml::events::{BytesDecl, Event};

use crate::model::{
    Causality, Initial, LogCategory, Model, ScalarVariable, Start, ValueType, Variability,
};

/// What modelDescription.xml says besides the variable table.
pub struct Description<'a> {
    pub model_name: &'a str,
    pub model_identifier: &'a str,
    pub description: &'a str,
    pub generation_tool: &'a str,
    /// `DefaultExperiment`: start time, stop time, step size (s).
    pub default_experiment: (f64, f64, f64),
}

/// The SI base units of each unit a table may use (FMI 2.0 §2.2.2).
fn base_units(unit: &str) -> &'static [(&'static str, &'static str)] {
    match unit {
        "m" => &[("m", "1")],
        "rad" => &[("rad", "1")],
        "s" => &[("s", "1")],
        "rad/s" => &[("rad", "1"), ("s", "-1")],
        "N" => &[("kg", "1"), ("m", "1"), ("s", "-2")],
        _ => &[],
    }
}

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

/// The XML text of modelDescription.xml for model `M` with `table` and `guid`.
pub fn model_description<M: Model>(
    info: &Description,
    table: &[ScalarVariable<M::Id>],
    guid: &str,
) -> io::Result<String> {
    let mut units: Vec<&str> = table.iter().filter_map(|v| v.unit).collect();
    units.sort_unstable();
    units.dedup();
    let (start, stop, step) = info.default_experiment;
    let (start, stop, step) = (start.to_string(), stop.to_string(), step.to_string());
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    w.create_element("fmiModelDescription")
        .with_attributes([
            ("fmiVersion", "2.0"),
            ("modelName", info.model_name),
            ("guid", guid),
            ("description", info.description),
            ("generationTool", info.generation_tool),
            ("variableNamingConvention", "structured"),
            ("numberOfEventIndicators", "0"),
        ])
        .write_inner_content(|w| {
            w.create_element("CoSimulation")
                .with_attributes([
                    ("modelIdentifier", info.model_identifier),
                    ("canHandleVariableCommunicationStepSize", "true"),
                    ("canGetAndSetFMUstate", "true"),
                    ("canSerializeFMUstate", "true"),
                    ("canNotUseMemoryManagementFunctions", "true"),
                ])
                .write_empty()?;
            w.create_element("UnitDefinitions")
                .write_inner_content(|w| {
                    for unit in &units {
                        w.create_element("Unit")
                            .with_attribute(("name", *unit))
                            .write_inner_content(|w| {
                                w.create_element("BaseUnit")
                                    .with_attributes(base_units(unit).iter().copied())
                                    .write_empty()?;
                                Ok(())
                            })?;
                    }
                    Ok(())
                })?;
            w.create_element("LogCategories").write_inner_content(|w| {
                for category in LogCategory::ALL {
                    w.create_element("Category")
                        .with_attributes([
                            ("name", category.name()),
                            ("description", M::log_category_description(category)),
                        ])
                        .write_empty()?;
                }
                Ok(())
            })?;
            w.create_element("DefaultExperiment")
                .with_attributes([
                    ("startTime", start.as_str()),
                    ("stopTime", stop.as_str()),
                    ("stepSize", step.as_str()),
                ])
                .write_empty()?;
            w.create_element("ModelVariables")
                .write_inner_content(|w| {
                    for v in table {
                        write_variable(w, v)?;
                    }
                    Ok(())
                })?;
            w.create_element("ModelStructure")
                .write_inner_content(|w| write_model_structure::<M>(w, table))?;
            Ok(())
        })?;
    let mut xml = String::from_utf8(w.into_inner()).map_err(io::Error::other)?;
    xml.push('\n');
    Ok(xml)
}

/// What a model declares an output depends on; see [`Model::output_dependencies`].
type Dependencies<Id> = fn(Id) -> Option<Vec<Id>>;

/// `ModelStructure` (FMI 2.0 §2.2.8): every output under `Outputs` and under
/// `InitialUnknowns`, with the dependencies the model declares as ascending 1-based
/// indices into the table.
fn write_model_structure<M: Model>(
    w: &mut Writer<Vec<u8>>,
    table: &[ScalarVariable<M::Id>],
) -> io::Result<()> {
    let index = |id: M::Id| {
        table
            .iter()
            .position(|v| v.id == id)
            .map(|i| i + 1)
            .ok_or_else(|| io::Error::other(format!("{id:?} is not in the table")))
    };
    let list = |ids: Option<Vec<M::Id>>| -> io::Result<Option<String>> {
        let Some(ids) = ids else { return Ok(None) };
        let mut indices = ids.into_iter().map(index).collect::<io::Result<Vec<_>>>()?;
        indices.sort_unstable();
        indices.dedup();
        let text: Vec<String> = indices.iter().map(usize::to_string).collect();
        Ok(Some(text.join(" ")))
    };
    let outputs: Vec<&ScalarVariable<M::Id>> = table
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .collect();
    let declared: [(&str, Dependencies<M::Id>); 2] = [
        ("Outputs", M::output_dependencies),
        ("InitialUnknowns", M::initial_dependencies),
    ];
    for (element, dependencies) in declared {
        w.create_element(element).write_inner_content(|w| {
            for v in &outputs {
                let position = index(v.id)?.to_string();
                let listed = list(dependencies(v.id))?;
                let mut attributes = vec![("index", position.as_str())];
                if let Some(listed) = &listed {
                    attributes.push(("dependencies", listed.as_str()));
                }
                w.create_element("Unknown")
                    .with_attributes(attributes)
                    .write_empty()?;
            }
            Ok(())
        })?;
    }
    Ok(())
}

fn write_variable<Id>(w: &mut Writer<Vec<u8>>, v: &ScalarVariable<Id>) -> io::Result<()> {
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
