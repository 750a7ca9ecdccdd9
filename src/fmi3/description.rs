//! The FMI 3.0 modelDescription.xml generated from a model's variable table (serde +
//! quick-xml), and its `instantiationToken`: derived like the 2.0 GUID, as a stable hash of
//! the whole 3.0 interface.
//!
//! Owns: the subset of the FMI 3.0 schema a Co-Simulation FMU of this project needs
//! (`CoSimulation`, `UnitDefinitions`, `LogCategories`, `DefaultExperiment`, `Float64`,
//! `Int32` and `Boolean` variables, `ModelStructure` with `Output` and `InitialUnknown`).
//! Must not know any model; the table checks are the shared ones
//! ([`validate_table`](csifoc_fmi_model::vars::validate_table)).

use std::collections::BTreeSet;

use serde::Serialize;
use sha2::{Digest, Sha256};

use csifoc_fmi_model::text::real_text;
use csifoc_fmi_model::units;
use csifoc_fmi_model::vars::validate_table;
use csifoc_fmi_model::{Causality, LogCategory, Model, ModelInfo, VarDecl, VarType};

/// Name and version written as `generationTool`.
pub const GENERATION_TOOL: &str = concat!("csifoc ", env!("CARGO_PKG_VERSION"));

#[derive(Serialize)]
#[serde(rename = "fmiModelDescription")]
struct Fmd {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: &'static str,
    #[serde(rename = "@instantiationToken")]
    token: String,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@generationTool")]
    generation_tool: &'static str,
    #[serde(rename = "@variableNamingConvention")]
    naming: &'static str,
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
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    once_per_process: bool,
    #[serde(rename = "@canGetAndSetFMUState")]
    get_set_state: bool,
    #[serde(rename = "@canSerializeFMUState")]
    serialize_state: bool,
    #[serde(rename = "@providesDirectionalDerivatives")]
    directional_derivatives: bool,
    #[serde(rename = "@providesAdjointDerivatives")]
    adjoint_derivatives: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    variable_step: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: u32,
    #[serde(rename = "@providesIntermediateUpdate")]
    intermediate_update: bool,
    #[serde(rename = "@mightReturnEarlyFromDoStep")]
    early_return: bool,
    #[serde(rename = "@hasEventMode")]
    event_mode: bool,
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
    #[serde(rename = "$value")]
    variables: Vec<VarXml>,
}

/// The attributes of one variable element (`Float64`, `Int32` or `Boolean`).
#[derive(Serialize)]
struct VarAttrs {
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
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    unit: Option<&'static str>,
    #[serde(rename = "@displayUnit", skip_serializing_if = "Option::is_none")]
    display_unit: Option<&'static str>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<String>,
}

#[derive(Serialize)]
enum VarXml {
    Float64(VarAttrs),
    Int32(VarAttrs),
    Boolean(VarAttrs),
}

#[derive(Serialize)]
struct Structure {
    #[serde(rename = "Output")]
    outputs: Vec<UnknownXml>,
    #[serde(rename = "InitialUnknown")]
    initial_unknowns: Vec<UnknownXml>,
}

#[derive(Serialize)]
struct UnknownXml {
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
}

fn is_zero(x: &i32) -> bool {
    *x == 0
}

/// The value references of the named variables, sorted (FMI 3.0 dependencies name value
/// references, not indices).
fn value_references(table: &[VarDecl], names: &[&str]) -> String {
    let mut vrs: Vec<usize> =
        names.iter().map(|n| table.iter().position(|d| d.name == *n).expect("validated")).collect();
    vrs.sort_unstable();
    vrs.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" ")
}

fn variable(vr: usize, v: &VarDecl) -> VarXml {
    let text = |x: f64| match v.ty {
        VarType::Real => real_text(x),
        VarType::Integer => (x as i32).to_string(),
        VarType::Boolean => (x != 0.0).to_string(),
    };
    let attrs = VarAttrs {
        name: v.name,
        value_reference: vr as u32,
        description: v.description,
        causality: v.causality.name(),
        variability: v.variability.name(),
        initial: v.initial().map(|i| i.name()),
        unit: v.unit,
        display_unit: v.display_unit,
        min: v.min.map(text),
        max: v.max.map(text),
        start: v.start.map(text),
    };
    match v.ty {
        VarType::Real => VarXml::Float64(attrs),
        VarType::Integer => VarXml::Int32(attrs),
        VarType::Boolean => VarXml::Boolean(attrs),
    }
}

/// The value reference of the independent variable `time`: the one after the table's (so
/// every variable keeps its 2.0 value reference); `fmi3GetFloat64` of it reads the time.
pub fn time_value_reference(table: &[VarDecl]) -> u32 {
    table.len() as u32
}

fn build(info: &ModelInfo, table: &[VarDecl], token: String) -> Result<Fmd, String> {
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

    let outputs = || table.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output);
    let de = info.default_experiment;
    Ok(Fmd {
        fmi_version: "3.0",
        model_name: info.model_identifier,
        token,
        description: info.description,
        version: info.version,
        generation_tool: GENERATION_TOOL,
        naming: "flat",
        co_simulation: CoSimulationElement {
            model_identifier: info.model_identifier,
            needs_execution_tool: false,
            once_per_process: false,
            get_set_state: true,
            serialize_state: true,
            directional_derivatives: false,
            adjoint_derivatives: false,
            variable_step: true,
            max_output_derivative_order: 0,
            intermediate_update: false,
            early_return: false,
            event_mode: false,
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
        variables: ModelVars {
            variables: table
                .iter()
                .enumerate()
                .map(|(vr, v)| variable(vr, v))
                .chain(std::iter::once(VarXml::Float64(VarAttrs {
                    name: "time",
                    value_reference: time_value_reference(table),
                    description: "Simulation time (the independent variable FMI 3.0 requires)",
                    causality: "independent",
                    variability: "continuous",
                    initial: None,
                    unit: None,
                    display_unit: None,
                    min: None,
                    max: None,
                    start: None,
                })))
                .collect(),
        },
        structure: Structure {
            outputs: outputs()
                .map(|(vr, v)| UnknownXml {
                    value_reference: vr as u32,
                    dependencies: Some(value_references(table, v.output_dependencies)),
                })
                .collect(),
            initial_unknowns: outputs()
                .map(|(vr, v)| UnknownXml {
                    value_reference: vr as u32,
                    dependencies: v.initial_dependencies.map(|d| value_references(table, d)),
                })
                .collect(),
        },
    })
}

fn render_parts(info: &ModelInfo, table: &[VarDecl], token: String) -> Result<String, String> {
    let fmd = build(info, table, token)?;
    let mut body = String::new();
    let mut ser = quick_xml::se::Serializer::new(&mut body);
    ser.indent(' ', 2);
    fmd.serialize(ser).map_err(|e| format!("modelDescription.xml (FMI 3.0) could not be written: {e}"))?;
    Ok(format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{body}\n"))
}

/// The instantiation token: SHA-256 of the FMI 3.0 modelDescription.xml rendered with an
/// empty token, formatted as `{8-4-4-4-12}` hex, as the 2.0 GUID is of the 2.0 text. Any
/// change of the interface changes it; it differs from the 2.0 GUID (another text), so a
/// state serialized by one version's FMU is refused by the other's.
pub fn instantiation_token<M: Model>() -> String {
    token_of(M::info(), M::variables())
}

/// [`instantiation_token`] of a model's info and table, without the model: what the model
/// crates' build scripts compute.
pub fn token_of(info: &ModelInfo, table: &[VarDecl]) -> String {
    let text = render_parts(info, table, String::new()).unwrap_or_else(|e| e);
    let d = Sha256::digest(text.as_bytes());
    let h: String = d.iter().take(16).map(|b| format!("{b:02x}")).collect();
    format!("{{{}-{}-{}-{}-{}}}", &h[0..8], &h[8..12], &h[12..16], &h[16..20], &h[20..32])
}

/// The complete FMI 3.0 modelDescription.xml of model `M`.
pub fn model_description<M: Model>() -> Result<String, String> {
    render_parts(M::info(), M::variables(), instantiation_token::<M>())
}

#[cfg(test)]
mod tests;
