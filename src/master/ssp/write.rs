//! SSP 1.0 system packages (System Structure and Parameterization, Modelica Association)
//! of a scenario: one `.ssp` archive that a partner's tool loads instead of wiring the
//! FMUs by hand (docs/exchange.md).
//!
//! The archive holds:
//! - `SystemStructure.ssd`: one component per instance of `[fmus]` (its FMU under
//!   `resources/`), a connector for every connected input, every output and every bound
//!   parameter (an unconnected input keeps its start value or its bound one), the
//!   connections of the run (every output to the input of the same name, as `csifoc run`
//!   wires them), the default experiment (start, stop) with the communication step as an
//!   `osp:FixedStepAlgorithm` annotation (OSP libcosim), per component one parameter
//!   binding, of the scenario's own values (the set `method`), and csifoc's own annotation
//!   (the output interval, `record_after`, `[metrics]`, the events) for `csifoc run X.ssp`;
//! - `<variant>.ssd`: per variant of the scenario a variant SSD (SSP 1.0 §3), the same
//!   system binding the variant's set (the scenario's values with the variant's on top)
//!   alone — an importer applies every binding of a component, the later over the earlier,
//!   so one SSD may not bind alternatives;
//! - `resources/<set>/<instance>.ssv`: those sets, one file per set and component, with
//!   the variables' own names;
//! - `resources/<set>.ssv`: each set once more for the whole system, with the names
//!   qualified by the instance (`controller.transition`), for importers that take one
//!   parameter set for the system (fmpy's `simulate_ssp(parameter_set=...)`);
//! - `documentation/index.html`: what the package is and what it leaves out.
//!
//! Written for what the importers read (tested in tests/python/test_ssp.py): `version="1.0"`,
//! the namespace prefixes exactly `ssd:`, `ssc:`, `ssv:` and `osp:`, connector types
//! `ssc:Real`, `ssc:Integer`, `ssc:Boolean`. The bytes depend only on the scenario and
//! the FMU archives (fixed entry times and order).
//!
//! Not representable in SSP 1.0 and therefore left to csifoc's annotation, which other
//! importers skip (the documentation lists them): the scenario's timed events and ramps,
//! `record_after` and `[metrics]`; and left out: a `[study]` table's draws (the package is
//! the nominal installation).
//!
//! Owns: the package's layout and XML. Must not touch: running FMUs, the scenario format
//! (it reads [`Scenario`] as parsed and checked).

use std::fmt::Write as _;
use std::io::Write as _;

use quick_xml::escape::escape;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use crate::cosim::{Connection, connect_by_name};
use crate::fmu::{Fmu, ScalarType};
use crate::scenario::Scenario;

/// The name of the parameter set of the scenario's own values (the main run's name).
pub const DEFAULT_SET: &str = "method";

/// A package that cannot be written.
#[derive(Debug)]
pub enum SspError {
    /// An instance of `[fmus]` has no opened FMU.
    MissingFmu(String),
    /// A value names a variable its FMU does not have, or of a type SSP 1.0 cannot carry.
    Variable(String),
    /// An FMU archive could not be read.
    Io(String),
    /// The archive could not be written.
    Zip(String),
}

impl std::fmt::Display for SspError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SspError::MissingFmu(i) => write!(f, "no FMU is open for the instance `{i}` of [fmus]"),
            SspError::Variable(m) => write!(f, "{m}"),
            SspError::Io(m) => write!(f, "{m}"),
            SspError::Zip(m) => write!(f, "writing the SSP archive: {m}"),
        }
    }
}

impl std::error::Error for SspError {}

/// (variable, type, value) of one component, in the order the scenario sets them.
type Values = Vec<(String, ScalarType, f64)>;

/// One parameter set: its name and the values of each instance.
struct ParameterSet {
    name: String,
    values: Vec<(String, Values)>,
}

/// The SSP archive of `scenario` with the FMUs `fmus` (every instance of `[fmus]`, in its
/// order), as bytes.
pub fn ssp_package(scenario: &Scenario, fmus: &[(String, &Fmu)]) -> Result<Vec<u8>, SspError> {
    let instances: Vec<(&str, &Fmu)> = scenario
        .fmus
        .keys()
        .map(|inst| {
            fmus.iter()
                .find(|(n, _)| n == inst)
                .map(|(n, f)| (n.as_str(), *f))
                .ok_or_else(|| SspError::MissingFmu(inst.clone()))
        })
        .collect::<Result<_, _>>()?;
    let sets = parameter_sets(scenario, &instances)?;
    let connections = connect_by_name(&fmus.iter().map(|(n, f)| (n.clone(), *f)).collect::<Vec<_>>());
    let resources: Vec<(String, Vec<u8>)> = instances
        .iter()
        .map(|(_, f)| {
            let name = resource_name(f);
            std::fs::read(&f.path).map(|b| (name, b)).map_err(|e| SspError::Io(format!("{}: {e}", f.path.display())))
        })
        .collect::<Result<_, _>>()?;
    // the default variant binds the scenario's own values; each variant of the scenario is
    // a variant SSD of its own (SSP 1.0 §3: more .ssd files at the root), binding its set
    // alone: an importer applies every binding of a component, the later ones over the
    // earlier ones, so one SSD may not bind two alternatives
    let mut entries: Vec<(String, Vec<u8>)> = Vec::new();
    for (k, set) in sets.iter().enumerate() {
        let file = if k == 0 { "SystemStructure".to_string() } else { set.name.clone() };
        if k > 0 && file == "SystemStructure" {
            return Err(SspError::Variable(format!(
                "the variant `{file}` would overwrite the default SystemStructure.ssd: rename it"
            )));
        }
        let ssd = system_structure(scenario, &instances, set, k > 0, &connections);
        entries.push((format!("{file}.ssd"), ssd.into_bytes()));
    }
    for (name, bytes) in resources {
        entries.push((format!("resources/{name}"), bytes));
    }
    for set in &sets {
        for (inst, values) in &set.values {
            entries.push((format!("resources/{}/{inst}.ssv", set.name), parameter_set_xml(&set.name, values, None)));
        }
        let all: Vec<(String, ScalarType, f64)> = set
            .values
            .iter()
            .flat_map(|(inst, vs)| vs.iter().map(move |(v, t, x)| (format!("{inst}.{v}"), *t, *x)))
            .collect();
        entries.push((format!("resources/{}.ssv", set.name), parameter_set_xml(&set.name, &all, Some(scenario))));
    }
    entries.push(("documentation/index.html".into(), documentation(scenario, &instances, &sets).into_bytes()));

    let mut zip = ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let zerr = |e: zip::result::ZipError| SspError::Zip(e.to_string());
    let opts = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644);
    for (name, data) in &entries {
        zip.start_file(name.as_str(), opts).map_err(zerr)?;
        zip.write_all(data).map_err(|e| SspError::Zip(e.to_string()))?;
    }
    Ok(zip.finish().map_err(zerr)?.into_inner())
}

/// `<modelIdentifier>.fmu`, the FMU's file name in `resources/`.
fn resource_name(f: &Fmu) -> String {
    format!("{}.fmu", f.md.model_identifier)
}

/// The sets: the scenario's own values, then each variant's.
fn parameter_sets(scenario: &Scenario, instances: &[(&str, &Fmu)]) -> Result<Vec<ParameterSet>, SspError> {
    let mut out = Vec::new();
    for run in scenario.run_names() {
        let variant = (run != DEFAULT_SET).then_some(run.as_str());
        let cfg = scenario.config(variant, Vec::new(), Vec::new());
        let mut values: Vec<(String, Values)> = instances.iter().map(|(n, _)| (n.to_string(), Vec::new())).collect();
        for (r, v) in &cfg.start_values {
            let (inst, f) = instances
                .iter()
                .find(|(n, _)| *n == r.instance)
                .ok_or_else(|| SspError::MissingFmu(r.instance.clone()))?;
            let var = f.md.variables.iter().find(|x| x.name == r.variable).ok_or_else(|| {
                SspError::Variable(format!("{r}: the FMU of `{inst}` has no variable `{}`", r.variable))
            })?;
            if var.ty == ScalarType::String {
                return Err(SspError::Variable(format!("{r}: a String value is not written to an SSP parameter set")));
            }
            let slot = values.iter_mut().find(|(n, _)| n == inst).expect("every instance has a slot");
            slot.1.push((r.variable.clone(), var.ty, v.as_f64()));
        }
        out.push(ParameterSet { name: run, values });
    }
    Ok(out)
}

/// A value as SSP writes it: the shortest decimal that reads back to the same f64.
fn number(x: f64) -> String {
    format!("{x:?}")
}

/// A value as the documentation shows it: integers without a fraction, booleans by name.
fn shown(ty: ScalarType, x: f64) -> String {
    match ty {
        ScalarType::Integer => format!("{}", x as i64),
        ScalarType::Boolean => format!("{}", x != 0.0),
        _ => number(x),
    }
}

/// The value element of an `.ssv` parameter: its type's element with [`shown`]'s text.
fn typed_value(ty: ScalarType, x: f64) -> String {
    let element = match ty {
        ScalarType::Integer => "Integer",
        ScalarType::Boolean => "Boolean",
        _ => "Real",
    };
    format!("<ssv:{element} value=\"{}\"/>", shown(ty, x))
}

fn connector_type(ty: ScalarType) -> &'static str {
    match ty {
        ScalarType::Integer => "<ssc:Integer/>",
        ScalarType::Boolean => "<ssc:Boolean/>",
        ScalarType::String => "<ssc:String/>",
        ScalarType::Real => "<ssc:Real/>",
    }
}

/// An `.ssv` file: one `ssv:ParameterSet` named `set`.
fn parameter_set_xml(set: &str, values: &[(String, ScalarType, f64)], system: Option<&Scenario>) -> Vec<u8> {
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        x,
        "<ssv:ParameterSet version=\"1.0\" name=\"{}\" xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\">",
        escape(set)
    );
    if let Some(s) = system {
        let _ = writeln!(
            x,
            "  <!-- scenario {}: the parameter set `{}` for the whole system, names qualified by the instance -->",
            escape(&s.name),
            escape(set)
        );
    }
    x.push_str("  <ssv:Parameters>\n");
    for (name, ty, v) in values {
        let _ = writeln!(x, "    <ssv:Parameter name=\"{}\">{}</ssv:Parameter>", escape(name), typed_value(*ty, *v));
    }
    x.push_str("  </ssv:Parameters>\n</ssv:ParameterSet>\n");
    x.into_bytes()
}

/// `SystemStructure.ssd` (the scenario's own set) or a variant's `<set>.ssd`.
fn system_structure(
    scenario: &Scenario,
    instances: &[(&str, &Fmu)],
    set: &ParameterSet,
    variant: bool,
    connections: &[Connection],
) -> String {
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        x,
        "<ssd:SystemStructureDescription version=\"1.0\" name=\"{}\" generationTool=\"csifoc {}\"\n    \
         xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\"\n    \
         xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\"\n    \
         xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\"\n    \
         xmlns:osp=\"http://opensimulationplatform.com/SSP/OSPAnnotations\">",
        escape(&if variant { format!("{} (variant {})", scenario.name, set.name) } else { scenario.name.clone() }),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        x,
        "  <ssd:System name=\"{}\" description=\"{}\">",
        escape(&scenario.name),
        escape(&scenario.description)
    );
    x.push_str("    <ssd:Elements>\n");
    for (inst, f) in instances {
        let bound: Vec<&str> =
            set.values.iter().filter(|(n, _)| n == inst).flat_map(|(_, vs)| vs.iter().map(|v| v.0.as_str())).collect();
        let _ = writeln!(
            x,
            "      <ssd:Component name=\"{}\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/{}\">",
            escape(*inst),
            escape(resource_name(f))
        );
        x.push_str("        <ssd:Connectors>\n");
        let connected = |name: &str| connections.iter().any(|c| c.to.instance == *inst && c.to.variable == name);
        for v in &f.md.variables {
            // inputs only where connected: an importer may drive every input connector from
            // its connection and hold an unconnected one at 0 (fmpy does), where the FMU's
            // own start value (or the bound one) is meant
            let kind = match v.causality.as_str() {
                "input" if connected(&v.name) => "input",
                "output" => "output",
                "parameter" if bound.contains(&v.name.as_str()) => "parameter",
                _ => continue,
            };
            let _ = writeln!(
                x,
                "          <ssd:Connector name=\"{}\" kind=\"{kind}\">{}</ssd:Connector>",
                escape(&v.name),
                connector_type(v.ty)
            );
        }
        x.push_str("        </ssd:Connectors>\n        <ssd:ParameterBindings>\n");
        let _ = writeln!(
            x,
            "          <ssd:ParameterBinding type=\"application/x-ssp-parameter-set\" source=\"resources/{}/{}.ssv\"/>",
            escape(&set.name),
            escape(*inst)
        );
        x.push_str("        </ssd:ParameterBindings>\n      </ssd:Component>\n");
    }
    x.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    for Connection { from, to, .. } in connections {
        let _ = writeln!(
            x,
            "      <ssd:Connection startElement=\"{}\" startConnector=\"{}\" endElement=\"{}\" endConnector=\"{}\"/>",
            escape(&from.instance),
            escape(&from.variable),
            escape(&to.instance),
            escape(&to.variable)
        );
    }
    x.push_str("    </ssd:Connections>\n  </ssd:System>\n");
    let _ = writeln!(
        x,
        "  <ssd:DefaultExperiment startTime=\"{}\" stopTime=\"{}\">\n    <ssd:Annotations>\n      \
         <ssc:Annotation type=\"com.opensimulationplatform\">\n        <osp:Algorithm>\n          \
         <osp:FixedStepAlgorithm baseStepSize=\"{}\"/>\n        </osp:Algorithm>\n      </ssc:Annotation>\n    \
         </ssd:Annotations>\n  </ssd:DefaultExperiment>",
        number(scenario.start_time),
        number(scenario.stop_time),
        number(scenario.step)
    );
    x.push_str(&run_annotation(scenario));
    x.push_str("</ssd:SystemStructureDescription>\n");
    x
}

/// The namespace of csifoc's own annotation.
pub const CSIFOC_NAMESPACE: &str = "https://csifoc.invalid/SSP/ScenarioAnnotations";
/// The `type` of csifoc's own annotation.
pub const CSIFOC_ANNOTATION: &str = "com.csifoc.scenario";

/// csifoc's annotation of the root: what SSP 1.0 cannot say of the scenario and `csifoc run
/// X.ssp` reads back (the trace's output interval, `record_after`, `[metrics]` and the
/// timed events), so that the package runs there as the scenario file does. Other
/// importers skip an annotation of a type they do not know (SSP 1.0.1 §2.1.1: its content
/// is the annotation type's own).
fn run_annotation(scenario: &Scenario) -> String {
    let mut x = String::new();
    let _ = write!(
        x,
        "  <ssd:Annotations>\n    <ssc:Annotation type=\"{CSIFOC_ANNOTATION}\">\n      \
         <csifoc:Run xmlns:csifoc=\"{CSIFOC_NAMESPACE}\" outputInterval=\"{}\"",
        number(scenario.output_interval)
    );
    if let Some(r) = &scenario.record_after {
        let _ = write!(x, " recordAfter=\"{}\"", escape(r.as_str()));
    }
    x.push_str(">\n");
    if let Some(m) = &scenario.metrics {
        let _ = write!(x, "        <csifoc:Metrics nRef=\"{}\"", number(m.n_ref));
        if let Some(u) = m.until {
            let _ = write!(x, " until=\"{}\"", number(u));
        }
        x.push_str("/>\n");
    }
    for e in &scenario.events {
        let _ = write!(
            x,
            "        <csifoc:Event time=\"{}\" set=\"{}\" value=\"{}\"",
            number(e.time),
            escape(e.set.as_str()),
            e.value
        );
        for (key, v) in [("until", e.until), ("from", e.from), ("every", e.every)] {
            if let Some(v) = v {
                let _ = write!(x, " {key}=\"{}\"", number(v));
            }
        }
        x.push_str("/>\n");
    }
    x.push_str("      </csifoc:Run>\n    </ssc:Annotation>\n  </ssd:Annotations>\n");
    x
}

/// `documentation/index.html`: the system, its parameter sets, how to run it, and what
/// the package leaves out.
fn documentation(scenario: &Scenario, instances: &[(&str, &Fmu)], sets: &[ParameterSet]) -> String {
    let e = |s: &str| escape(s).into_owned();
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{0} (SSP)</title></head><body>\n\
         <h1>Scenario {0}: SSP 1.0 system package</h1>\n<p>{1}</p>\n\
         <p>Written by csifoc {2} from the scenario file. Stepping order (Gauss–Seidel in <code>csifoc run</code>): {3}. \
         Start {4} s, stop {5} s, communication step {6} s (<code>osp:FixedStepAlgorithm</code>).</p>\n<h2>Components</h2>\n<ul>\n",
        e(&scenario.name),
        e(&scenario.description),
        env!("CARGO_PKG_VERSION"),
        instances.iter().map(|(n, _)| e(n)).collect::<Vec<_>>().join(", "),
        number(scenario.start_time),
        number(scenario.stop_time),
        number(scenario.step)
    );
    for (inst, f) in instances {
        let _ = writeln!(
            h,
            "<li><code>{}</code>: <code>resources/{}</code> ({}, guid {})</li>",
            e(inst),
            e(&resource_name(f)),
            e(&f.md.model_name),
            e(&f.md.guid)
        );
    }
    h.push_str(
        "</ul>\n<h2>Parameter sets</h2>\n<p><code>SystemStructure.ssd</code> (the default variant) binds the \
        scenario's own values (<code>method</code>); each other set is a variant SSD of its own, \
        <code>&lt;set&gt;.ssd</code> beside it, that binds that set alone (the scenario's values with the \
        variant's on top). <code>resources/&lt;set&gt;.ssv</code> holds each set for the whole system, with \
        qualified names (fmpy: <code>simulate_ssp(..., parameter_set=read_ssv(...))</code>).</p>\n<table>\n\
        <tr><th>set</th><th>values</th></tr>\n",
    );
    for s in sets {
        let vals: Vec<String> = s
            .values
            .iter()
            .flat_map(|(inst, vs)| vs.iter().map(move |(v, ty, x)| format!("{inst}.{v} = {}", shown(*ty, *x))))
            .collect();
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td></tr>",
            e(&s.name),
            if vals.is_empty() { "the FMUs' start values".to_string() } else { e(&vals.join(", ")) }
        );
    }
    h.push_str("</table>\n<h2>Not in this package</h2>\n<ul>\n");
    if scenario.events.is_empty() {
        h.push_str("<li>The scenario has no timed events.</li>\n");
    } else {
        for ev in &scenario.events {
            let what = match (ev.until, ev.from) {
                (Some(until), Some(from)) => format!(
                    "ramps from {} at {} s to {} at {} s",
                    number(from),
                    number(ev.time),
                    number(ev.value.as_f64()),
                    number(until)
                ),
                _ => format!("= {} at {} s", number(ev.value.as_f64()), number(ev.time)),
            };
            let _ = writeln!(
                h,
                "<li>The event: <code>{}</code> {}. SSP 1.0 has no element for timed input changes; \
                 set it in your tool (or run the scenario file with <code>csifoc run</code>).</li>",
                e(&ev.set),
                e(&what)
            );
        }
    }
    if scenario.study.is_some() {
        h.push_str("<li>The scenario's <code>[study]</code> draws: this package is its nominal installation.</li>\n");
    }
    h.push_str("</ul>\n</body></html>\n");
    h
}
