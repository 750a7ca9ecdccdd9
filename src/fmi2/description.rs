//! modelDescription.xml generated from a model's variable table (serde + quick-xml), the
//! GUID (a stable hash of the whole interface), and the checks that keep a table legal.
//!
//! Owns: the XML schema subset FMI 2.0 Co-Simulation needs, `ModelStructure` derivation,
//! `UnitDefinitions` for the units used. The table checks ([`validate_table`]) and
//! [`real_text`] are the shared ones of `csifoc-fmi-model`. Must not know any model.

use std::collections::BTreeSet;

use serde::Serialize;
use sha2::{Digest, Sha256};

use super::model::{LogCategory, Model, ModelInfo};
use super::units;
use super::vars::{Causality, VarDecl, VarType};

/// Name and version written as `generationTool`.
pub const GENERATION_TOOL: &str = concat!("csifoc ", env!("CARGO_PKG_VERSION"));

#[derive(Serialize)]
#[serde(rename = "fmiModelDescription")]
struct Fmd {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: &'static str,
    #[serde(rename = "@guid")]
    guid: String,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@generationTool")]
    generation_tool: &'static str,
    #[serde(rename = "@variableNamingConvention")]
    naming: &'static str,
    #[serde(rename = "@numberOfEventIndicators")]
    event_indicators: u32,
    #[serde(rename = "CoSimulation")]
    co_simulation: CoSimulationElement,
    #[serde(rename = "UnitDefinitions")]
    units: UnitDefs,
    #[serde(rename = "LogCategories")]
    log_categories: LogCats,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: DefExp,
    #[serde(rename = "ModelVariables")]
    variables: ModelVars,
    #[serde(rename = "ModelStructure")]
    structure: Structure,
}

#[derive(Serialize)]
struct CoSimulationElement {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    variable_step: bool,
    #[serde(rename = "@canInterpolateInputs")]
    interpolate_inputs: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: u32,
    #[serde(rename = "@canRunAsynchronuously")]
    asynchronous: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    once_per_process: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    no_memory_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    get_set_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    serialize_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    directional_derivative: bool,
}

#[derive(Serialize)]
struct UnitDefs {
    #[serde(rename = "Unit")]
    units: Vec<UnitXml>,
}

#[derive(Serialize)]
struct UnitXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "BaseUnit")]
    base: BaseXml,
    #[serde(rename = "DisplayUnit", skip_serializing_if = "Vec::is_empty")]
    display: Vec<DisplayXml>,
}

#[derive(Serialize)]
struct BaseXml {
    #[serde(rename = "@kg", skip_serializing_if = "is_zero")]
    kg: i32,
    #[serde(rename = "@m", skip_serializing_if = "is_zero")]
    m: i32,
    #[serde(rename = "@s", skip_serializing_if = "is_zero")]
    s: i32,
    #[serde(rename = "@A", skip_serializing_if = "is_zero")]
    a: i32,
    #[serde(rename = "@rad", skip_serializing_if = "is_zero")]
    rad: i32,
    #[serde(rename = "@factor", skip_serializing_if = "Option::is_none")]
    factor: Option<String>,
}

#[derive(Serialize)]
struct DisplayXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@factor")]
    factor: String,
}

#[derive(Serialize)]
struct LogCats {
    #[serde(rename = "Category")]
    categories: Vec<CategoryXml>,
}

#[derive(Serialize)]
struct CategoryXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
}

#[derive(Serialize)]
struct DefExp {
    #[serde(rename = "@startTime")]
    start: String,
    #[serde(rename = "@stopTime")]
    stop: String,
    #[serde(rename = "@stepSize")]
    step: String,
}

#[derive(Serialize)]
struct ModelVars {
    #[serde(rename = "ScalarVariable")]
    variables: Vec<ScalarXml>,
}

#[derive(Serialize)]
struct ScalarXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@description", skip_serializing_if = "str::is_empty")]
    description: &'static str,
    #[serde(rename = "@causality")]
    causality: &'static str,
    #[serde(rename = "@variability")]
    variability: &'static str,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    initial: Option<&'static str>,
    #[serde(rename = "$value")]
    ty: TypeXml,
}

#[derive(Serialize)]
enum TypeXml {
    Real {
        #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
        unit: Option<&'static str>,
        #[serde(rename = "@displayUnit", skip_serializing_if = "Option::is_none")]
        display_unit: Option<&'static str>,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<String>,
        #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
        min: Option<String>,
        #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
        max: Option<String>,
    },
    Integer {
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<String>,
        #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
        min: Option<String>,
        #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
        max: Option<String>,
    },
    Boolean {
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<&'static str>,
    },
}

#[derive(Serialize)]
struct Structure {
    #[serde(rename = "Outputs")]
    outputs: Unknowns,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: Unknowns,
}

#[derive(Serialize)]
struct Unknowns {
    #[serde(rename = "Unknown")]
    unknowns: Vec<UnknownXml>,
}

#[derive(Serialize)]
struct UnknownXml {
    #[serde(rename = "@index")]
    index: usize,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
}

fn is_zero(x: &i32) -> bool {
    *x == 0
}

pub use csifoc_fmi_model::text::real_text;
pub use csifoc_fmi_model::vars::validate_table;

fn indices(table: &[VarDecl], names: &[&str]) -> String {
    let mut idx: Vec<usize> =
        names.iter().map(|n| table.iter().position(|d| d.name == *n).expect("validated") + 1).collect();
    idx.sort_unstable();
    idx.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" ")
}

fn build(info: &ModelInfo, table: &[VarDecl], guid: String) -> Result<Fmd, String> {
    validate_table(table).map_err(|e| format!("{}: {e}", info.model_identifier))?;

    let used: BTreeSet<&str> = table.iter().filter_map(|v| v.unit).collect();
    let units = units::UNITS
        .iter()
        .filter(|u| used.contains(u.name))
        .map(|u| UnitXml {
            name: u.name,
            base: BaseXml {
                kg: u.base.kg,
                m: u.base.m,
                s: u.base.s,
                a: u.base.a,
                rad: u.base.rad,
                factor: (u.base.factor != 1.0).then(|| real_text(u.base.factor)),
            },
            display: u.display.iter().map(|d| DisplayXml { name: d.name, factor: real_text(d.factor) }).collect(),
        })
        .collect();

    let variables = table
        .iter()
        .enumerate()
        .map(|(vr, v)| ScalarXml {
            name: v.name,
            value_reference: vr as u32,
            description: v.description,
            causality: v.causality.name(),
            variability: v.variability.name(),
            initial: v.initial().map(|i| i.name()),
            ty: match v.ty {
                VarType::Real => TypeXml::Real {
                    unit: v.unit,
                    display_unit: v.display_unit,
                    start: v.start.map(real_text),
                    min: v.min.map(real_text),
                    max: v.max.map(real_text),
                },
                VarType::Integer => TypeXml::Integer {
                    start: v.start.map(|s| (s as i32).to_string()),
                    min: v.min.map(|s| (s as i32).to_string()),
                    max: v.max.map(|s| (s as i32).to_string()),
                },
                VarType::Boolean => {
                    TypeXml::Boolean { start: v.start.map(|s| if s != 0.0 { "true" } else { "false" }) }
                }
            },
        })
        .collect();

    let outputs = table
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, v)| UnknownXml { index: i + 1, dependencies: Some(indices(table, v.output_dependencies)) })
        .collect();
    let initial_unknowns = table
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, v)| UnknownXml { index: i + 1, dependencies: v.initial_dependencies.map(|d| indices(table, d)) })
        .collect();

    let de = info.default_experiment;
    Ok(Fmd {
        fmi_version: "2.0",
        model_name: info.model_identifier,
        guid,
        description: info.description,
        version: info.version,
        generation_tool: GENERATION_TOOL,
        naming: "flat",
        event_indicators: 0,
        co_simulation: CoSimulationElement {
            model_identifier: info.model_identifier,
            needs_execution_tool: false,
            variable_step: true,
            interpolate_inputs: false,
            max_output_derivative_order: 0,
            asynchronous: false,
            once_per_process: false,
            no_memory_functions: true,
            get_set_state: true,
            serialize_state: true,
            directional_derivative: false,
        },
        units: UnitDefs { units },
        log_categories: LogCats {
            categories: LogCategory::ALL
                .iter()
                .map(|c| CategoryXml { name: c.name(), description: c.description() })
                .collect(),
        },
        default_experiment: DefExp {
            start: real_text(de.start_time),
            stop: real_text(de.stop_time),
            step: real_text(de.step_size),
        },
        variables: ModelVars { variables },
        structure: Structure {
            outputs: Unknowns { unknowns: outputs },
            initial_unknowns: Unknowns { unknowns: initial_unknowns },
        },
    })
}

fn render_with<M: Model>(guid: String) -> Result<String, String> {
    render_parts(M::info(), M::variables(), guid)
}

fn render_parts(info: &ModelInfo, table: &[VarDecl], guid: String) -> Result<String, String> {
    let fmd = build(info, table, guid)?;
    let mut body = String::new();
    let mut ser = quick_xml::se::Serializer::new(&mut body);
    ser.indent(' ', 2);
    fmd.serialize(ser).map_err(|e| format!("modelDescription.xml could not be written: {e}"))?;
    Ok(format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{body}\n"))
}

/// The GUID: SHA-256 of the modelDescription.xml rendered with an empty GUID, formatted
/// as `{8-4-4-4-12}` hex. Any change of the interface changes it. [`Model::guid`] is the
/// constant the FMUs' models compute from the same table at build time.
pub fn guid<M: Model>() -> String {
    guid_of(M::info(), M::variables())
}

/// [`guid`] of a model's info and table, without the model: what the model crates' build
/// scripts compute (they include the declarations, not the model).
pub fn guid_of(info: &ModelInfo, table: &[VarDecl]) -> String {
    let text = render_parts(info, table, String::new()).unwrap_or_else(|e| e);
    let d = Sha256::digest(text.as_bytes());
    let h: String = d.iter().take(16).map(|b| format!("{b:02x}")).collect();
    format!("{{{}-{}-{}-{}-{}}}", &h[0..8], &h[8..12], &h[12..16], &h[16..20], &h[20..32])
}

/// The complete modelDescription.xml of model `M`.
pub fn model_description<M: Model>() -> Result<String, String> {
    render_with::<M>(guid::<M>())
}
