//! Tests of the FMI 3.0 modelDescription generator on a small table (the shipped models'
//! golden files are checked by the packager's tests; their schema validation is in
//! tests/python/test_fmi3.py).

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use super::*;
use crate::{DefaultExperiment, StepLog, Values};

crate::variables! {
    enum V {
        R = real_parameter(2.5, "Ohm").min(0.0).describe("resistance"),
        u = real_input(0.0, "V"),
        mode = integer_parameter(1).min(0.0).max(2.0),
        run = boolean_input(true),
        i = real_output("A").initially_depends_on(&["R"]),
        flag = boolean_output(),
    }
}

#[derive(Clone, Serialize, Deserialize)]
struct M3;

const INFO: ModelInfo = ModelInfo {
    model_identifier: "Small",
    description: "a small model",
    version: "1",
    default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 2.0, step_size: 1e-4 },
    notes_html: String::new,
};

impl Model for M3 {
    fn info() -> &'static ModelInfo {
        &INFO
    }
    fn variables() -> &'static [VarDecl] {
        V::TABLE
    }
    fn guid() -> Cow<'static, str> {
        Cow::Borrowed("")
    }
    fn initialize(_: &Values, _: f64, _: &mut StepLog) -> Result<Self, String> {
        Ok(M3)
    }
    fn write_outputs(&self, _: &mut Values) {}
    fn do_step(&mut self, _: f64, _: f64, _: &Values, _: &mut StepLog) -> Result<(), String> {
        Ok(())
    }
}

#[test]
fn the_description_is_fmi3_with_typed_variables_and_value_reference_dependencies() {
    let xml = model_description::<M3>().unwrap();
    let token = instantiation_token::<M3>();
    assert!(xml.contains(&format!("fmiVersion=\"3.0\" modelName=\"Small\" instantiationToken=\"{token}\"")), "{xml}");
    assert!(xml.contains("<CoSimulation modelIdentifier=\"Small\""), "{xml}");
    assert!(xml.contains("canGetAndSetFMUState=\"true\" canSerializeFMUState=\"true\""), "{xml}");
    assert!(xml.contains("canHandleVariableCommunicationStepSize=\"true\""), "{xml}");
    assert!(xml.contains("hasEventMode=\"false\""), "{xml}");
    assert!(
        xml.contains(
            "<Float64 name=\"R\" valueReference=\"0\" description=\"resistance\" causality=\"parameter\" \
             variability=\"fixed\" initial=\"exact\" unit=\"Ohm\" min=\"0\" start=\"2.5\"/>"
        ),
        "{xml}"
    );
    assert!(xml.contains("<Int32 name=\"mode\" valueReference=\"2\""), "{xml}");
    assert!(xml.contains("min=\"0\" max=\"2\" start=\"1\"/>"), "{xml}");
    assert!(
        xml.contains(
            "<Boolean name=\"run\" valueReference=\"3\" causality=\"input\" variability=\"discrete\" start=\"true\"/>"
        ),
        "{xml}"
    );
    // outputs and initial unknowns by value reference (i = 4, flag = 5); i depends on R = 0
    assert!(xml.contains("<Output valueReference=\"4\" dependencies=\"\"/>"), "{xml}");
    assert!(xml.contains("<InitialUnknown valueReference=\"4\" dependencies=\"0\"/>"), "{xml}");
    assert!(xml.contains("<InitialUnknown valueReference=\"5\"/>"), "{xml}");
    assert!(xml.contains("<Unit name=\"Ohm\">"), "{xml}");
    assert!(xml.contains("<DefaultExperiment startTime=\"0\" stopTime=\"2\" stepSize=\"0.0001\"/>"), "{xml}");
    assert!(xml.contains("<Category name=\"logCalls\""), "{xml}");
    // the elements in the schema's order
    let at = |tag: &str| xml.find(tag).unwrap_or_else(|| panic!("{tag} missing"));
    assert!(at("<CoSimulation") < at("<UnitDefinitions") && at("<UnitDefinitions") < at("<LogCategories"));
    assert!(at("<LogCategories") < at("<DefaultExperiment") && at("<DefaultExperiment") < at("<ModelVariables"));
    assert!(at("<ModelVariables") < at("<ModelStructure") && at("<Output ") < at("<InitialUnknown "));
}

#[test]
fn the_token_is_a_hash_of_the_interface() {
    let t = instantiation_token::<M3>();
    assert_eq!(t.len(), 38);
    assert!(t.starts_with('{') && t.ends_with('}') && t.matches('-').count() == 4, "{t}");
    let mut other = INFO;
    other.version = "2";
    assert_ne!(token_of(&other, V::TABLE), t, "another version, another token");
    assert_eq!(token_of(&INFO, V::TABLE), t, "stable");
}
