//! Opening an FMU archive as an importer: unzip into a private directory, read its
//! modelDescription.xml, check it is FMI 2.0 Co-Simulation for this platform, load the
//! binary, and look variables up by name.
//!
//! [`read_model_description`] reads only the modelDescription of an archive, without
//! unpacking or loading anything, for checks before a run (a scenario's names).
//!
//! Owns: [`Fmu`], [`ModelDescription`] (the part of it an importer needs) and
//! [`FmuError`]. Must not know our models: it opens any FMI 2.0 CS FMU.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;

use csifoc_fmi2_import::{Fmu2Instance, Library};

/// What went wrong opening or using an FMU, phrased for the person who has to fix it.
#[derive(Debug)]
pub enum FmuError {
    /// There is no file at this path.
    NotFound(PathBuf),
    /// The archive could not be read or unpacked.
    Archive(PathBuf, String),
    /// modelDescription.xml is missing or malformed.
    Description(PathBuf, String),
    /// The FMU is not usable here (not FMI 2.0 CS, no binary for this platform).
    Unsupported(PathBuf, String),
    /// The binary could not be loaded or lacks FMI functions.
    Binary(PathBuf, String),
    /// A variable name is not in the modelDescription.
    UnknownVariable(String, String),
    /// A variable that may not be set while stepping (not an input nor a tunable
    /// parameter) is the target of a timed set.
    NotSettable {
        /// `instance.variable`.
        variable: String,
        /// The model's name.
        model: String,
        /// Its causality.
        causality: String,
        /// Its variability.
        variability: String,
    },
    /// An FMI call returned an error; the FMU's log is attached.
    Call {
        /// Instance name.
        instance: String,
        /// What the master was doing.
        call: String,
        /// Status name.
        status: String,
        /// The FMU's log lines.
        log: String,
    },
}

impl std::fmt::Display for FmuError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FmuError::NotFound(p) => write!(
                f,
                "{}: no such FMU file; build the FMUs with `cargo run --release -- build` (they go to target/fmu/), \
                 or point --fmu-dir at a folder that holds it",
                p.display()
            ),
            FmuError::Archive(p, m) => write!(f, "{}: cannot read the FMU archive: {m}", p.display()),
            FmuError::Description(p, m) => write!(f, "{}: modelDescription.xml: {m}", p.display()),
            FmuError::Unsupported(p, m) => write!(f, "{}: {m}", p.display()),
            FmuError::Binary(p, m) => write!(f, "{}: {m}", p.display()),
            FmuError::UnknownVariable(model, v) => {
                write!(f, "{model} has no variable named `{v}` (check the name against its modelDescription.xml)")
            }
            FmuError::NotSettable { variable, model, causality, variability } => write!(
                f,
                "{variable} cannot be set during the run: in {model} it has causality \"{causality}\" and variability \
                 \"{variability}\"; after initialization only inputs and tunable parameters may be set"
            ),
            FmuError::Call { instance, call, status, log } => {
                write!(f, "{instance}: {call} returned {status}")?;
                if log.is_empty() {
                    write!(f, " (the FMU logged nothing)")
                } else {
                    write!(f, "; the FMU logged:\n{log}")
                }
            }
        }
    }
}

impl std::error::Error for FmuError {}

/// Base type of a scalar variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalarType {
    /// Real
    Real,
    /// Integer or Enumeration
    Integer,
    /// Boolean
    Boolean,
    /// String
    String,
}

/// One ScalarVariable of a modelDescription.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Name.
    pub name: String,
    /// Value reference.
    pub vr: u32,
    /// Base type.
    pub ty: ScalarType,
    /// causality attribute (default "local").
    pub causality: String,
    /// variability attribute (default "continuous").
    pub variability: String,
    /// initial attribute, when given ("exact", "approx", "calculated").
    pub initial: Option<String>,
    /// start value as written.
    pub start: Option<String>,
    /// unit attribute.
    pub unit: Option<String>,
    /// min attribute, when given and a number.
    pub min: Option<f64>,
    /// max attribute, when given and a number.
    pub max: Option<f64>,
}

impl Variable {
    /// Whether a master may set this variable before initialization (a start value):
    /// FMI 2.0 §2.2.7 allows it for non-constant variables that are inputs or have
    /// `initial` "exact" or "approx" (a parameter's default).
    pub fn settable_at_start(&self) -> bool {
        self.variability != "constant"
            && (self.causality == "input"
                || matches!(self.initial.as_deref(), Some("exact" | "approx"))
                || (self.initial.is_none() && self.causality == "parameter"))
    }

    /// Whether a master may set this variable while stepping (an event): only inputs and
    /// tunable parameters (FMI 2.0 §4.2.4).
    pub fn settable_while_stepping(&self) -> bool {
        self.causality == "input" || (self.causality == "parameter" && self.variability == "tunable")
    }
}

/// The part of a modelDescription.xml an importer needs.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelDescription {
    /// fmiVersion.
    pub fmi_version: String,
    /// modelName.
    pub model_name: String,
    /// guid.
    pub guid: String,
    /// CoSimulation/@modelIdentifier.
    pub model_identifier: String,
    /// CoSimulation/@canHandleVariableCommunicationStepSize.
    pub variable_step: bool,
    /// CoSimulation/@canGetAndSetFMUstate.
    pub can_get_set_state: bool,
    /// CoSimulation/@canSerializeFMUstate.
    pub can_serialize_state: bool,
    /// DefaultExperiment (start, stop, step), when given.
    pub default_experiment: (Option<f64>, Option<f64>, Option<f64>),
    /// Variables in document order.
    pub variables: Vec<Variable>,
}

#[derive(Deserialize)]
struct XFmd {
    #[serde(rename = "@fmiVersion")]
    fmi_version: String,
    #[serde(rename = "@modelName")]
    model_name: String,
    #[serde(rename = "@guid")]
    guid: String,
    #[serde(rename = "CoSimulation")]
    co_simulation: Option<XCoSim>,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: Option<XDefExp>,
    #[serde(rename = "ModelVariables")]
    variables: Option<XVars>,
}

#[derive(Deserialize)]
struct XCoSim {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: String,
    #[serde(rename = "@canHandleVariableCommunicationStepSize", default)]
    variable_step: Option<String>,
    #[serde(rename = "@canGetAndSetFMUstate", default)]
    get_set_state: Option<String>,
    #[serde(rename = "@canSerializeFMUstate", default)]
    serialize_state: Option<String>,
}

#[derive(Deserialize)]
struct XDefExp {
    #[serde(rename = "@startTime")]
    start: Option<f64>,
    #[serde(rename = "@stopTime")]
    stop: Option<f64>,
    #[serde(rename = "@stepSize")]
    step: Option<f64>,
}

#[derive(Deserialize)]
struct XVars {
    #[serde(rename = "ScalarVariable", default)]
    variables: Vec<XScalar>,
}

#[derive(Deserialize)]
struct XScalar {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@valueReference")]
    vr: u32,
    #[serde(rename = "@causality")]
    causality: Option<String>,
    #[serde(rename = "@variability")]
    variability: Option<String>,
    #[serde(rename = "@initial")]
    initial: Option<String>,
    #[serde(rename = "Real")]
    real: Option<XType>,
    #[serde(rename = "Integer")]
    integer: Option<XType>,
    #[serde(rename = "Enumeration")]
    enumeration: Option<XType>,
    #[serde(rename = "Boolean")]
    boolean: Option<XType>,
    #[serde(rename = "String")]
    string: Option<XType>,
}

#[derive(Deserialize)]
struct XType {
    #[serde(rename = "@start")]
    start: Option<String>,
    #[serde(rename = "@unit")]
    unit: Option<String>,
    #[serde(rename = "@min")]
    min: Option<String>,
    #[serde(rename = "@max")]
    max: Option<String>,
}

fn truthy(s: &Option<String>) -> bool {
    s.as_deref() == Some("true")
}

impl ModelDescription {
    /// Parse modelDescription.xml text.
    pub fn parse(text: &str) -> Result<ModelDescription, String> {
        let x: XFmd = quick_xml::de::from_str(text).map_err(|e| format!("malformed XML: {e}"))?;
        let cs = x.co_simulation.ok_or("there is no <CoSimulation> element: this is not a Co-Simulation FMU")?;
        let mut variables = Vec::new();
        for v in x.variables.map(|v| v.variables).unwrap_or_default() {
            let (ty, t) = if let Some(t) = v.real {
                (ScalarType::Real, t)
            } else if let Some(t) = v.integer.or(v.enumeration) {
                (ScalarType::Integer, t)
            } else if let Some(t) = v.boolean {
                (ScalarType::Boolean, t)
            } else if let Some(t) = v.string {
                (ScalarType::String, t)
            } else {
                return Err(format!("variable `{}` has no type element (Real, Integer, Boolean, ...)", v.name));
            };
            variables.push(Variable {
                name: v.name,
                vr: v.vr,
                ty,
                causality: v.causality.unwrap_or_else(|| "local".into()),
                variability: v.variability.unwrap_or_else(|| "continuous".into()),
                initial: v.initial,
                start: t.start,
                unit: t.unit,
                min: t.min.and_then(|m| m.trim().parse().ok()),
                max: t.max.and_then(|m| m.trim().parse().ok()),
            });
        }
        let de = x.default_experiment.map(|d| (d.start, d.stop, d.step)).unwrap_or((None, None, None));
        Ok(ModelDescription {
            fmi_version: x.fmi_version,
            model_name: x.model_name,
            guid: x.guid,
            model_identifier: cs.model_identifier,
            variable_step: truthy(&cs.variable_step),
            can_get_set_state: truthy(&cs.get_set_state),
            can_serialize_state: truthy(&cs.serialize_state),
            default_experiment: de,
            variables,
        })
    }
}

/// How deep a modelDescription may nest its elements (FMI 2.0 needs about six).
const MAX_XML_DEPTH: usize = 64;

/// An unpacked FMU with its binary loaded.
pub struct Fmu {
    /// Where the archive was.
    pub path: PathBuf,
    /// The parsed modelDescription.
    pub md: ModelDescription,
    lib: Arc<Library>,
    by_name: HashMap<String, usize>,
    dir: tempfile::TempDir,
}

impl Fmu {
    /// Unzip, parse and load an FMU archive.
    pub fn open(path: &Path) -> Result<Fmu, FmuError> {
        let arch = |m: String| FmuError::Archive(path.to_path_buf(), m);
        let file = open_file(path)?;
        let mut zip = zip::ZipArchive::new(file).map_err(|e| arch(format!("not a zip archive ({e})")))?;
        let dir = tempfile::Builder::new().prefix("csifoc-fmu-").tempdir().map_err(|e| arch(e.to_string()))?;
        super::unpack::unpack(&mut zip, dir.path(), super::unpack::Limits::DEFAULT).map_err(arch)?;
        let md_path = dir.path().join("modelDescription.xml");
        let text = fs::read_to_string(&md_path)
            .map_err(|_| FmuError::Description(path.to_path_buf(), "the archive has no modelDescription.xml".into()))?;
        let md = checked_description(path, &text)?;
        let rel = format!("binaries/{}/{}{}", platform_dir(), md.model_identifier, std::env::consts::DLL_SUFFIX);
        let bin = dir.path().join(&rel);
        if !bin.is_file() {
            return Err(FmuError::Unsupported(
                path.to_path_buf(),
                format!("no binary for this platform: expected {rel} in the archive"),
            ));
        }
        let lib = Library::load(&bin).map_err(|e| FmuError::Binary(path.to_path_buf(), e))?;
        let by_name = md.variables.iter().enumerate().map(|(i, v)| (v.name.clone(), i)).collect();
        Ok(Fmu { path: path.to_path_buf(), md, lib, by_name, dir })
    }

    /// The loaded library.
    pub fn library(&self) -> &Arc<Library> {
        &self.lib
    }

    /// A variable by name.
    pub fn variable(&self, name: &str) -> Result<&Variable, FmuError> {
        self.by_name
            .get(name)
            .map(|&i| &self.md.variables[i])
            .ok_or_else(|| FmuError::UnknownVariable(self.md.model_name.clone(), name.to_string()))
    }

    /// Value reference by name.
    pub fn vr(&self, name: &str) -> Result<u32, FmuError> {
        self.variable(name).map(|v| v.vr)
    }

    /// The `file:` URI of the unpacked resources directory.
    pub fn resource_uri(&self) -> String {
        file_uri(&self.dir.path().join("resources"))
    }

    /// Instantiate one Co-Simulation instance with the FMU's own GUID.
    pub fn instantiate(&self, name: &str, logging_on: bool, echo_log: bool) -> Result<Fmu2Instance, FmuError> {
        Fmu2Instance::instantiate(&self.lib, name, &self.md.guid, Some(&self.resource_uri()), logging_on, echo_log)
            .map_err(|log| FmuError::Call {
                instance: name.into(),
                call: "fmi2Instantiate".into(),
                status: "NULL".into(),
                log,
            })
    }
}

fn open_file(path: &Path) -> Result<fs::File, FmuError> {
    fs::File::open(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => FmuError::NotFound(path.to_path_buf()),
        _ => FmuError::Archive(path.to_path_buf(), e.to_string()),
    })
}

/// Parse modelDescription text of the archive at `path` and check it is FMI 2.0.
fn checked_description(path: &Path, text: &str) -> Result<ModelDescription, FmuError> {
    super::unpack::check_xml_shape(text, MAX_XML_DEPTH).map_err(|e| FmuError::Description(path.to_path_buf(), e))?;
    let md = ModelDescription::parse(text).map_err(|e| FmuError::Description(path.to_path_buf(), e))?;
    if md.fmi_version != "2.0" {
        return Err(FmuError::Unsupported(
            path.to_path_buf(),
            format!("fmiVersion is \"{}\"; this master runs FMI 2.0 FMUs", md.fmi_version),
        ));
    }
    Ok(md)
}

/// Read only the modelDescription.xml of an FMU archive (nothing is unpacked to disk nor
/// loaded), with the size bound of [`super::unpack::Limits::DEFAULT`]; for checking names
/// before a run.
pub fn read_model_description(path: &Path) -> Result<ModelDescription, FmuError> {
    use std::io::Read as _;
    let arch = |m: String| FmuError::Archive(path.to_path_buf(), m);
    let mut zip = zip::ZipArchive::new(open_file(path)?).map_err(|e| arch(format!("not a zip archive ({e})")))?;
    let entry = zip
        .by_name("modelDescription.xml")
        .map_err(|_| FmuError::Description(path.to_path_buf(), "the archive has no modelDescription.xml".into()))?;
    let limit = super::unpack::Limits::DEFAULT.description_bytes;
    let mut bytes = Vec::new();
    entry.take(limit + 1).read_to_end(&mut bytes).map_err(|e| arch(e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(FmuError::Description(path.to_path_buf(), format!("modelDescription.xml is over {limit} bytes")));
    }
    let text = String::from_utf8(bytes)
        .map_err(|_| FmuError::Description(path.to_path_buf(), "modelDescription.xml is not UTF-8".into()))?;
    checked_description(path, &text)
}

const PATH_SET: &percent_encoding::AsciiSet =
    &percent_encoding::CONTROLS.add(b' ').add(b'%').add(b'#').add(b'?').add(b'"').add(b'<').add(b'>');

/// The `file:` URI of an absolute path: `file:///abs/path` on Unix, `file:///C:/dir` on
/// Windows (RFC 8089), percent-encoded.
pub fn file_uri(path: &Path) -> String {
    let s = path.to_string_lossy().replace('\\', "/");
    let s = if s.starts_with('/') { s } else { format!("/{s}") };
    format!("file://{}", percent_encoding::utf8_percent_encode(&s, PATH_SET))
}

/// The FMI 2.0 platform directory of this build (aarch64 Linux too looks in `linux64`,
/// as fmpy and the Reference-FMUs' fmusim do).
pub fn platform_dir() -> &'static str {
    if cfg!(all(target_os = "linux", target_pointer_width = "64")) {
        // x86_64 and aarch64 alike
        "linux64"
    } else if cfg!(all(target_os = "windows", target_pointer_width = "64")) {
        "win64"
    } else if cfg!(target_os = "macos") {
        "darwin64"
    } else {
        "unsupported"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_model_descriptions_parse_back_with_every_variable() {
        for s in csifoc_packager::fmus() {
            let md = ModelDescription::parse(&(s.description)().unwrap()).unwrap();
            assert_eq!(md.model_identifier, s.info.model_identifier);
            assert_eq!(md.guid, (s.guid)());
            assert_eq!(md.variables.len(), s.table.len());
            for (i, (v, d)) in md.variables.iter().zip(s.table).enumerate() {
                assert_eq!((v.name.as_str(), v.vr as usize), (d.name, i));
            }
        }
    }

    #[test]
    fn malformed_descriptions_are_refused_with_a_reason() {
        assert!(ModelDescription::parse("<fmiModelDescription").unwrap_err().contains("malformed"));
        let me = r#"<fmiModelDescription fmiVersion="2.0" modelName="x" guid="g"><ModelExchange modelIdentifier="x"/></fmiModelDescription>"#;
        assert!(ModelDescription::parse(me).unwrap_err().contains("not a Co-Simulation FMU"));
    }
}
