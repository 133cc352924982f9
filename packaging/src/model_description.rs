//! GpDmp.fmu's modelDescription.xml (FMI 2.0 §2.2): the shared layer's writer with
//! GpDmp's names and description, from the variable table.

use std::io;

use fmi2_cs::model_description::{Description, model_description as write};
use gpdmp_fmu::learner::Learner;
use gpdmp_fmu::variables::Variable;

pub const MODEL_NAME: &str = "GpDmpActiveLearner";
pub const MODEL_IDENTIFIER: &str = "GpDmp";

/// The XML text of modelDescription.xml for `table` with `guid`.
pub fn model_description(
    table: &[Variable],
    guid: &str,
    generation_tool: &str,
) -> io::Result<String> {
    let info = Description {
        model_name: MODEL_NAME,
        model_identifier: MODEL_IDENTIFIER,
        description: "Active incremental learning of reaching movement primitives (Maeda et al., CoRL 2017): \
                      GPs per time step, Eq. 5 uncertainty, DMP generalisation, IK to joint references",
        generation_tool,
        default_experiment: (0.0, 10.0, 0.01),
    };
    write::<Learner>(&info, table, guid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2_cs::model::Causality;
    use gpdmp_fmu::variables::{guid, table};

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
