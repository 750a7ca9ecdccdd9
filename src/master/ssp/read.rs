//! Reading an SSP 1.0 package of FMI 2.0 Co-Simulation FMUs into a [`Scenario`] that the
//! master runs (`csifoc run SYSTEM.ssp`, `csifoc.simulate("SYSTEM.ssp")`).
//!
//! What is read, as SSP 1.0.1 specifies it:
//! - the SSD: `SystemStructure.ssd` (the default variant), or the variant named after `#`
//!   (`paper.ssp#baseline.ssd`, the SSP notation); every other root `.ssd` that differs
//!   from the default only in its parameter values becomes a variant run beside it;
//! - components (`ssd:Component` of type `application/x-fmu-sharedlibrary`, the FMU taken
//!   from the archive relative to the SSD), in their order (the Gauss–Seidel stepping
//!   order);
//! - connections between components, with `ssc:LinearTransformation` (factor, offset);
//! - parameter bindings of components and of the system, inline (`ssd:ParameterValues`)
//!   or from `.ssv` files, with `prefix`; every binding applies, a later one over an
//!   earlier one and the system's over the components' (§5.2.3); Real, Integer and Boolean
//!   values;
//! - the default experiment's start and stop, and the communication step from the
//!   `osp:FixedStepAlgorithm` annotation (SSP 1.0 has no step of its own);
//! - csifoc's own annotation (written by [`super::write`]): the trace's output interval,
//!   `record_after`, `[metrics]` and the timed events.
//!
//! Refused, each with the file, line, element and reason: nested systems, connections to
//! the system's own connectors, other transformations (boolean, integer, enumeration
//! mappings), parameter mappings, bindings with `sourceBase="component"`, String and
//! Enumeration parameters, components that are not FMUs, a different SSP version, an
//! archive or XML that is malformed, too large or too deep.
//!
//! Owns: [`SspSystem`] and [`SspImportError`]. Must not touch: the stepping
//! (`crate::cosim`) nor the scenario's checks, which run on the scenario made here as on a
//! file (every variable and value against the FMUs).

use std::io::Read;
use std::path::{Path, PathBuf};

use quick_xml::NsReader;
use quick_xml::events::{BytesStart, Event as XmlEvent};
use quick_xml::name::ResolveResult;

use super::write::{CSIFOC_ANNOTATION, CSIFOC_NAMESPACE};
use crate::cosim::Algorithm;
use crate::fmu::{self, ScalarType};
use crate::scenario::{Scenario, ScenarioError};
use crate::unpack::Limits;

const SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
const OSP: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";
/// The default variant's SSD (SSP 1.0 §3).
const DEFAULT_SSD: &str = "SystemStructure.ssd";
/// Deepest element nesting accepted in an SSD or SSV.
const MAX_XML_DEPTH: usize = 64;
/// Largest SSD or SSV accepted.
const MAX_XML_BYTES: u64 = 64 << 20;

/// A package that cannot be run, and where.
#[derive(Debug)]
pub enum SspImportError {
    /// The archive cannot be read (not a ZIP file, a missing entry, too large).
    Archive {
        /// The `.ssp` file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// An element of an SSD or SSV that cannot be read or is not supported.
    At {
        /// `archive.ssp!SystemStructure.ssd`.
        file: String,
        /// 1-based line.
        line: usize,
        /// The element, e.g. `ssd:Connection`.
        element: String,
        /// Why, and what to do.
        reason: String,
    },
    /// The scenario made from the package breaks a rule (a variable the FMU does not
    /// have, a value out of range, no stop time).
    Scenario(ScenarioError),
}

impl std::fmt::Display for SspImportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SspImportError::Archive { file, reason } => write!(f, "{file}: {reason}"),
            SspImportError::At { file, line, element, reason } => write!(f, "{file}:{line}: <{element}>: {reason}"),
            SspImportError::Scenario(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SspImportError {}

/// An XML element with its namespace resolved, its attributes and children, and its line.
struct Node {
    ns: String,
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<Node>,
    line: usize,
}

impl Node {
    fn attr(&self, key: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    fn is(&self, ns: &str, name: &str) -> bool {
        self.ns == ns && self.name == name
    }

    fn all<'a>(&'a self, ns: &'a str, name: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.children.iter().filter(move |c| c.is(ns, name))
    }

    fn first(&self, ns: &str, name: &str) -> Option<&Node> {
        self.children.iter().find(|c| c.is(ns, name))
    }

    /// `ssd:Connection`: the element with the prefix SSP conventionally gives its namespace.
    fn shown(&self) -> String {
        let prefix = match self.ns.as_str() {
            SSD => "ssd:",
            SSC => "ssc:",
            SSV => "ssv:",
            OSP => "osp:",
            _ => "",
        };
        format!("{prefix}{}", self.name)
    }
}

/// One XML file of the package, for messages.
struct Doc {
    file: String,
    root: Node,
}

impl Doc {
    fn err(&self, n: &Node, reason: impl Into<String>) -> SspImportError {
        SspImportError::At { file: self.file.clone(), line: n.line, element: n.shown(), reason: reason.into() }
    }

    /// A required attribute.
    fn need<'a>(&self, n: &'a Node, key: &str) -> Result<&'a str, SspImportError> {
        n.attr(key).ok_or_else(|| self.err(n, format!("the attribute `{key}` is required")))
    }

    /// An optional number attribute.
    fn number(&self, n: &Node, key: &str) -> Result<Option<f64>, SspImportError> {
        n.attr(key)
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| self.err(n, format!("{key}=\"{v}\" is not a finite number")))
            })
            .transpose()
    }
}

fn parse_xml(text: &str, file: &str) -> Result<Doc, SspImportError> {
    let at =
        |line: usize, reason: String| SspImportError::At { file: file.into(), line, element: "?xml".into(), reason };
    let line_starts: Vec<usize> = std::iter::once(0).chain(text.match_indices('\n').map(|(i, _)| i + 1)).collect();
    let line_of = |pos: usize| {
        // the element starts at the first '<' at or after the end of the event before it
        let pos = text[pos.min(text.len())..].find('<').map_or(pos, |i| pos + i);
        line_starts.partition_point(|&s| s <= pos)
    };
    let mut reader = NsReader::from_str(text);
    let mut stack: Vec<Node> = Vec::new();
    let mut root = None;
    loop {
        let pos = usize::try_from(reader.buffer_position()).unwrap_or(usize::MAX);
        let (ns, ev) = reader
            .read_resolved_event()
            .map(|(ns, ev)| (resolved(&ns), ev))
            .map_err(|e| at(line_of(pos), format!("not well-formed XML: {e}")))?;
        let open = |e: &BytesStart<'_>, ns: Result<String, String>| -> Result<Node, SspImportError> {
            let ns = ns.map_err(|p| at(line_of(pos), format!("the namespace prefix `{p}` is not declared")))?;
            let mut attrs = Vec::new();
            for a in e.attributes() {
                let a = a.map_err(|e| at(line_of(pos), format!("a malformed attribute: {e}")))?;
                let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
                if key == "xmlns" || key.starts_with("xmlns:") {
                    continue;
                }
                let value = a
                    .decode_and_unescape_value(reader.decoder())
                    .map_err(|e| at(line_of(pos), format!("the attribute `{key}`: {e}")))?;
                attrs.push((key, value.into_owned()));
            }
            Ok(Node {
                ns,
                name: String::from_utf8_lossy(e.local_name().as_ref()).into_owned(),
                attrs,
                children: Vec::new(),
                line: line_of(pos),
            })
        };
        match ev {
            XmlEvent::Start(e) => {
                let n = open(&e, ns)?;
                if stack.len() >= MAX_XML_DEPTH {
                    return Err(at(n.line, format!("elements nested deeper than {MAX_XML_DEPTH}")));
                }
                stack.push(n);
            }
            XmlEvent::DocType(_) => {
                return Err(at(line_of(pos), "a DOCTYPE (entity declarations) is not accepted".into()));
            }
            XmlEvent::Empty(e) => {
                let n = open(&e, ns)?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(n),
                    None => root = Some(n),
                }
            }
            XmlEvent::End(_) => {
                let n = stack.pop().ok_or_else(|| at(line_of(pos), "an end tag without a start".into()))?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(n),
                    None => root = Some(n),
                }
            }
            XmlEvent::Eof => break,
            _ => {}
        }
    }
    let root = root.ok_or_else(|| at(1, "the file holds no element".into()))?;
    Ok(Doc { file: file.into(), root })
}

fn resolved(ns: &ResolveResult<'_>) -> Result<String, String> {
    match ns {
        ResolveResult::Bound(n) => Ok(String::from_utf8_lossy(n.as_ref()).into_owned()),
        ResolveResult::Unbound => Ok(String::new()),
        ResolveResult::Unknown(p) => Err(String::from_utf8_lossy(p).into_owned()),
    }
}

/// A parameter value: the component, the variable, the value as its SSV type holds it.
#[derive(Clone, Debug, PartialEq)]
enum Value {
    Real(f64),
    Integer(i64),
    Boolean(bool),
}

/// One component: its name and its FMU's entry in the archive.
#[derive(Clone, Debug, PartialEq)]
struct Component {
    name: String,
    entry: String,
}

/// A connection between two components.
#[derive(Clone, Debug, PartialEq)]
struct Link {
    from: (String, String),
    to: (String, String),
    factor: Option<f64>,
    offset: Option<f64>,
    /// `suppressUnitConversion="true"`: the value passes in its own unit.
    raw_units: bool,
}

/// csifoc's own annotation.
#[derive(Clone, Debug, Default, PartialEq)]
struct RunAnnotation {
    output_interval: Option<f64>,
    record_after: Option<String>,
    metrics: Option<(f64, Option<f64>)>,
    events: Vec<AnnotatedEvent>,
}

/// An event of csifoc's annotation, as a scenario's `[[events]]` entry writes it.
#[derive(Clone, Debug, PartialEq)]
struct AnnotatedEvent {
    time: f64,
    set: String,
    /// The value as written (typed by the variable when the scenario is made).
    value: String,
    until: Option<f64>,
    from: Option<f64>,
    every: Option<f64>,
}

/// The unit an `ssv:Real` gives its value in, and where.
#[derive(Clone, Debug, PartialEq)]
struct GivenUnit {
    unit: String,
    file: String,
    line: usize,
}

/// One SSD as read: everything a run of it needs.
#[derive(Clone, Debug, PartialEq)]
struct System {
    name: String,
    description: String,
    components: Vec<Component>,
    links: Vec<Link>,
    /// (component, variable, value, its unit if given) in the order they apply.
    values: Vec<(String, String, Value, Option<GivenUnit>)>,
    start: Option<f64>,
    stop: Option<f64>,
    step: Option<f64>,
    run: RunAnnotation,
}

/// An SSP package opened for a run: its FMUs unpacked into a temporary folder (removed when
/// this is dropped) and the scenario made from its SSD ([`SspSystem::scenario`]).
pub struct SspSystem {
    scenario: Scenario,
    /// Variant SSDs of the archive that are not run beside the default, with why.
    pub not_run: Vec<(String, String)>,
    _dir: tempfile::TempDir,
}

/// How to run a package, beyond what it says itself.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SspOptions {
    /// Gauss–Seidel in the components' order (default) or Jacobi.
    pub algorithm: Algorithm,
    /// The communication step, where the package gives none (or to override it) [s].
    pub step: Option<f64>,
    /// The stop time, where the package gives none (or to override it) [s].
    pub stop_time: Option<f64>,
}

impl SspSystem {
    /// Open `spec`: `path.ssp` (its `SystemStructure.ssd` and every parameter variant of
    /// it) or `path.ssp#Variant.ssd` (that SSD alone).
    pub fn open(spec: &str, options: &SspOptions) -> Result<SspSystem, SspImportError> {
        let (path, chosen) = match spec.rsplit_once('#') {
            Some((p, v)) if v.ends_with(".ssd") => (p, Some(v)),
            _ => (spec, None),
        };
        let file = path.to_string();
        let archive_err = |reason: String| SspImportError::Archive { file: file.clone(), reason };
        let bytes = std::fs::read(path).map_err(|e| archive_err(e.to_string()))?;
        let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
            .map_err(|e| archive_err(format!("not an SSP archive (ZIP): {e}")))?;
        let names: Vec<String> = zip
            .file_names()
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| archive_err(format!("an entry name cannot be read: {e}")))?
            .into_iter()
            .map(|n| n.into_owned())
            .collect();
        let main_name = chosen.unwrap_or(DEFAULT_SSD);
        let mut read_text = |name: &str| -> Result<String, SspImportError> {
            let mut f = zip.by_name(name).map_err(|_| archive_err(format!("the archive has no entry `{name}`")))?;
            if f.size() > MAX_XML_BYTES {
                return Err(archive_err(format!("`{name}` is larger than {MAX_XML_BYTES} bytes")));
            }
            let mut s = String::new();
            f.by_ref()
                .take(MAX_XML_BYTES + 1)
                .read_to_string(&mut s)
                .map_err(|e| archive_err(format!("`{name}` is not UTF-8 text: {e}")))?;
            Ok(s)
        };
        let mut read_system = |ssd: &str| -> Result<System, SspImportError> {
            let doc = parse_xml(&read_text(ssd)?, &format!("{file}!{ssd}"))?;
            system(&doc, &mut |source, n, d| {
                let name = entry_of(d, n, source)?;
                parse_xml(&read_text(&name)?, &format!("{file}!{name}"))
            })
        };
        let main = read_system(main_name)?;
        let mut variants = Vec::new();
        let mut not_run = Vec::new();
        if chosen.is_none() {
            for other in names.iter().filter(|n| n.ends_with(".ssd") && !n.contains('/') && *n != DEFAULT_SSD) {
                let stem = other.trim_end_matches(".ssd").to_string();
                match read_system(other) {
                    Ok(v) => match variant_problem(&main, &v) {
                        None => variants.push((stem, v)),
                        Some(why) => not_run.push((other.clone(), why)),
                    },
                    Err(e) => not_run.push((other.clone(), e.to_string())),
                }
            }
        }
        // the FMUs, unpacked into a folder of their own
        let dir = tempfile::Builder::new()
            .prefix("csifoc-ssp-")
            .tempdir()
            .map_err(|e| archive_err(format!("a temporary folder: {e}")))?;
        let mut fmus = Vec::new();
        for c in &main.components {
            // each in a folder of its own, under its own file name (two components may share one)
            let folder = dir.path().join(fmus.len().to_string());
            std::fs::create_dir(&folder).map_err(|e| archive_err(format!("{}: {e}", folder.display())))?;
            let base = c.entry.rsplit('/').next().unwrap_or("component.fmu");
            let target = folder.join(base);
            let mut f =
                zip.by_name(&c.entry).map_err(|_| archive_err(format!("the archive has no entry `{}`", c.entry)))?;
            if f.size() > Limits::DEFAULT.entry_bytes {
                return Err(archive_err(format!("`{}` is larger than {} bytes", c.entry, Limits::DEFAULT.entry_bytes)));
            }
            let mut out =
                std::fs::File::create(&target).map_err(|e| archive_err(format!("{}: {e}", target.display())))?;
            std::io::copy(&mut f.by_ref().take(Limits::DEFAULT.entry_bytes), &mut out)
                .map_err(|e| archive_err(format!("unpacking `{}`: {e}", c.entry)))?;
            fmus.push((c.name.clone(), target));
        }
        let stem = Path::new(path).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let name = match chosen {
            Some(v) => format!("{stem}-{}", v.trim_end_matches(".ssd")),
            None => stem,
        };
        let origin = match chosen {
            Some(v) => format!("{file}#{v}"),
            None => file.clone(),
        };
        let scenario = to_scenario(&main, &variants, &fmus, &folder_name(&name), &origin, options)?;
        Ok(SspSystem { scenario, not_run, _dir: dir })
    }

    /// The scenario of the package (its FMUs in the temporary folder of `self`: keep
    /// `self` until the run is over).
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
}

/// `name` with every character that a folder name may not hold replaced by `_`.
fn folder_name(name: &str) -> String {
    let s: String =
        name.chars().map(|c| if c.is_alphanumeric() || matches!(c, '-' | '_' | '.') { c } else { '_' }).collect();
    let s = s.trim_start_matches('.').to_string();
    if s.is_empty() { "ssp".into() } else { s }
}

/// Why a variant SSD is not a parameter variant of the default one, if it is not.
fn variant_problem(main: &System, v: &System) -> Option<String> {
    let same = main.components == v.components
        && main.links == v.links
        && main.start == v.start
        && main.stop == v.stop
        && main.step == v.step
        && main.run == v.run;
    (!same).then(|| {
        "its components, connections or experiment differ from SystemStructure.ssd's: run it alone with \
         `ARCHIVE.ssp#NAME.ssd`"
            .to_string()
    })
}

/// The archive entry a `source` URI names, relative to the SSD at the archive's root.
fn entry_of(d: &Doc, n: &Node, source: &str) -> Result<String, SspImportError> {
    if source.contains("://") || source.starts_with('/') || source.starts_with("file:") {
        return Err(d.err(n, format!("source=\"{source}\": only a file inside the archive (a relative URI) is read")));
    }
    let decoded = percent_decode(source);
    let mut parts: Vec<&str> = Vec::new();
    for p in decoded.split('/') {
        match p {
            "" | "." => {}
            ".." => {
                if parts.pop().is_none() {
                    return Err(d.err(n, format!("source=\"{source}\" leaves the archive")));
                }
            }
            p => parts.push(p),
        }
    }
    Ok(parts.join("/"))
}

/// `%20` and friends of a URI (RFC 3986), byte by byte.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let Some(v) = std::str::from_utf8(&b[i + 1..i + 3]).ok().and_then(|h| u8::from_str_radix(h, 16).ok())
        {
            out.push(v);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Read one SSD; `load(source, node, doc)` reads a referenced `.ssv`.
fn system(
    d: &Doc,
    load: &mut dyn FnMut(&str, &Node, &Doc) -> Result<Doc, SspImportError>,
) -> Result<System, SspImportError> {
    let root = &d.root;
    if !root.is(SSD, "SystemStructureDescription") {
        return Err(d.err(root, "the root must be ssd:SystemStructureDescription (SSP 1.0)"));
    }
    let version = d.need(root, "version")?;
    if !version.starts_with("1.") {
        return Err(d.err(root, format!("version=\"{version}\": only SSP 1.0 packages are read")));
    }
    let sys = root.first(SSD, "System").ok_or_else(|| d.err(root, "no ssd:System"))?;
    let mut out = System {
        name: d.need(root, "name")?.to_string(),
        description: sys.attr("description").unwrap_or_default().to_string(),
        components: Vec::new(),
        links: Vec::new(),
        values: Vec::new(),
        start: None,
        stop: None,
        step: None,
        run: RunAnnotation::default(),
    };
    if let Some(e) = sys.first(SSD, "SignalDictionaries") {
        return Err(d.err(e, "signal dictionaries are not supported"));
    }
    let mut system_values = Vec::new();
    if let Some(elements) = sys.first(SSD, "Elements") {
        for e in &elements.children {
            if e.is(SSD, "System") {
                return Err(d.err(e, "a nested system is not supported: flatten it into one system of components"));
            }
            if e.is(SSD, "SignalDictionaryReference") {
                return Err(d.err(e, "signal dictionaries are not supported"));
            }
            if !e.is(SSD, "Component") {
                continue;
            }
            let name = d.need(e, "name")?.to_string();
            if name.contains('.') {
                return Err(d.err(
                    e,
                    format!("name=\"{name}\": a component name with `.` cannot be told from its variables' names here"),
                ));
            }
            if out.components.iter().any(|c| c.name == name) {
                return Err(d.err(e, format!("name=\"{name}\": two components of that name")));
            }
            let ty = e.attr("type").unwrap_or("application/x-fmu-sharedlibrary");
            if ty != "application/x-fmu-sharedlibrary" {
                return Err(d.err(e, format!("type=\"{ty}\": only FMU components are run")));
            }
            if let Some(i) = e.attr("implementation")
                && !matches!(i, "any" | "CoSimulation")
            {
                return Err(d.err(e, format!("implementation=\"{i}\": only Co-Simulation FMUs are run")));
            }
            let entry = entry_of(d, e, d.need(e, "source")?)?;
            if let Some(b) = e.first(SSD, "ParameterBindings") {
                for (var, v, unit) in bindings(d, b, load)? {
                    out.values.push((name.clone(), var, v, unit));
                }
            }
            out.components.push(Component { name, entry });
        }
    }
    if out.components.is_empty() {
        return Err(d.err(sys, "the system has no component"));
    }
    if let Some(b) = sys.first(SSD, "ParameterBindings") {
        system_values = bindings(d, b, load)?;
    }
    // the system's bindings, hierarchical names `component.variable`, over the components'
    for (name, v, unit) in system_values {
        let Some(c) = out.components.iter().find(|c| name.starts_with(&format!("{}.", c.name))) else {
            // SSP 1.0.1 §5.2.3: a value that names nothing in the system is ignored
            continue;
        };
        let var = name[c.name.len() + 1..].to_string();
        out.values.push((c.name.clone(), var, v, unit));
    }
    if let Some(conns) = sys.first(SSD, "Connections") {
        for c in conns.all(SSD, "Connection") {
            let (Some(se), Some(ee)) = (c.attr("startElement"), c.attr("endElement")) else {
                return Err(d.err(
                    c,
                    "a connection to the system's own connectors is not supported: connect components directly",
                ));
            };
            for el in [se, ee] {
                if !out.components.iter().any(|x| x.name == el) {
                    return Err(d.err(c, format!("`{el}` is not a component of the system")));
                }
            }
            let mut link = Link {
                from: (se.to_string(), d.need(c, "startConnector")?.to_string()),
                to: (ee.to_string(), d.need(c, "endConnector")?.to_string()),
                factor: None,
                offset: None,
                raw_units: c.attr("suppressUnitConversion") == Some("true"),
            };
            for t in &c.children {
                if t.is(SSC, "LinearTransformation") {
                    link.factor = d.number(t, "factor")?;
                    link.offset = d.number(t, "offset")?;
                } else if t.ns == SSC && t.name.ends_with("MappingTransformation") {
                    return Err(d.err(t, "only linear transformations are supported on a connection"));
                }
            }
            out.links.push(link);
        }
    }
    if let Some(ex) = root.first(SSD, "DefaultExperiment") {
        out.start = d.number(ex, "startTime")?;
        out.stop = d.number(ex, "stopTime")?;
        for a in ex.all(SSD, "Annotations").flat_map(|a| a.all(SSC, "Annotation")) {
            if let Some(f) = a.first(OSP, "Algorithm").and_then(|al| al.first(OSP, "FixedStepAlgorithm")) {
                out.step = d.number(f, "baseStepSize")?;
            }
        }
    }
    for a in root.all(SSD, "Annotations").flat_map(|a| a.all(SSC, "Annotation")) {
        if a.attr("type") == Some(CSIFOC_ANNOTATION)
            && let Some(r) = a.first(CSIFOC_NAMESPACE, "Run")
        {
            out.run.output_interval = d.number(r, "outputInterval")?;
            out.run.record_after = r.attr("recordAfter").map(str::to_string);
            if let Some(m) = r.first(CSIFOC_NAMESPACE, "Metrics") {
                let n_ref = d.number(m, "nRef")?.ok_or_else(|| d.err(m, "the attribute `nRef` is required"))?;
                out.run.metrics = Some((n_ref, d.number(m, "until")?));
            }
            for e in r.all(CSIFOC_NAMESPACE, "Event") {
                let time = d.number(e, "time")?.ok_or_else(|| d.err(e, "the attribute `time` is required"))?;
                out.run.events.push(AnnotatedEvent {
                    time,
                    set: d.need(e, "set")?.to_string(),
                    value: d.need(e, "value")?.to_string(),
                    until: d.number(e, "until")?,
                    from: d.number(e, "from")?,
                    every: d.number(e, "every")?,
                });
            }
        }
    }
    Ok(out)
}

/// The values of an `ssd:ParameterBindings`, in the order they apply.
fn bindings(
    d: &Doc,
    b: &Node,
    load: &mut dyn FnMut(&str, &Node, &Doc) -> Result<Doc, SspImportError>,
) -> Result<Vec<(String, Value, Option<GivenUnit>)>, SspImportError> {
    let mut out = Vec::new();
    for pb in b.all(SSD, "ParameterBinding") {
        let ty = pb.attr("type").unwrap_or("application/x-ssp-parameter-set");
        if ty != "application/x-ssp-parameter-set" {
            return Err(d.err(pb, format!("type=\"{ty}\": only SSP parameter sets are read")));
        }
        if let Some(m) = pb.first(SSD, "ParameterMapping") {
            return Err(d.err(m, "parameter mappings are not supported: bind a parameter set with the FMU's names"));
        }
        if pb.attr("sourceBase") == Some("component") {
            return Err(d.err(pb, "sourceBase=\"component\" (a parameter set inside the FMU) is not supported"));
        }
        let prefix = pb.attr("prefix").unwrap_or_default();
        let inline = pb.first(SSD, "ParameterValues");
        let loaded;
        let (doc, set) = match (pb.attr("source"), inline) {
            (Some(src), None) => {
                loaded = load(src, pb, d)?;
                (&loaded, &loaded.root)
            }
            (None, Some(pv)) => {
                let set = pv
                    .first(SSV, "ParameterSet")
                    .ok_or_else(|| d.err(pv, "ssd:ParameterValues must hold an ssv:ParameterSet"))?;
                (d, set)
            }
            (Some(_), Some(_)) => return Err(d.err(pb, "both source and inline ssd:ParameterValues: give one")),
            (None, None) => return Err(d.err(pb, "neither source nor inline ssd:ParameterValues")),
        };
        if !set.is(SSV, "ParameterSet") {
            return Err(doc.err(set, "the root must be ssv:ParameterSet (SSP 1.0)"));
        }
        for p in set.all(SSV, "Parameters").flat_map(|ps| ps.all(SSV, "Parameter")) {
            let name = format!("{prefix}{}", doc.need(p, "name")?);
            let Some(v) = p.children.iter().find(|c| c.ns == SSV) else {
                return Err(doc.err(p, "no value element (ssv:Real, ssv:Integer or ssv:Boolean)"));
            };
            let text = doc.need(v, "value")?;
            let value = match v.name.as_str() {
                "Real" => Value::Real(doc.number(v, "value")?.expect("required above")),
                "Integer" => Value::Integer(
                    text.trim().parse().map_err(|_| doc.err(v, format!("value=\"{text}\" is not an integer")))?,
                ),
                "Boolean" => Value::Boolean(match text.trim() {
                    "true" | "1" => true,
                    "false" | "0" => false,
                    _ => return Err(doc.err(v, format!("value=\"{text}\" is not a boolean"))),
                }),
                other => {
                    return Err(doc.err(v, format!("a {other} parameter is not supported (Real, Integer, Boolean)")));
                }
            };
            let unit = v.attr("unit").filter(|_| v.name == "Real").map(|u| GivenUnit {
                unit: u.to_string(),
                file: doc.file.clone(),
                line: v.line,
            });
            out.push((name, value, unit));
        }
    }
    Ok(out)
}

/// A value as the variable's type takes it in a scenario.
fn typed(ty: ScalarType, v: &Value) -> toml::Value {
    match (ty, v) {
        (ScalarType::Boolean, Value::Boolean(b)) => toml::Value::Boolean(*b),
        (ScalarType::Integer, Value::Integer(i)) => toml::Value::Integer(*i),
        (ScalarType::Real, Value::Integer(i)) => toml::Value::Float(*i as f64),
        (_, Value::Real(x)) if ty != ScalarType::Real && x.fract() == 0.0 => toml::Value::Integer(*x as i64),
        (_, Value::Real(x)) => toml::Value::Float(*x),
        (_, Value::Integer(i)) => toml::Value::Integer(*i),
        (_, Value::Boolean(b)) => toml::Value::Boolean(*b),
    }
}

/// The scenario of a system and its parameter variants.
fn to_scenario(
    main: &System,
    variants: &[(String, System)],
    fmus: &[(String, PathBuf)],
    name: &str,
    origin: &str,
    options: &SspOptions,
) -> Result<Scenario, SspImportError> {
    let models: Vec<(String, crate::fmu::ModelDescription)> = fmus
        .iter()
        .map(|(n, p)| {
            fmu::read_model_description(p)
                .map(|m| (n.clone(), m))
                .map_err(|e| SspImportError::Archive { file: origin.into(), reason: format!("component `{n}`: {e}") })
        })
        .collect::<Result<_, _>>()?;
    let type_of = |inst: &str, var: &str| {
        models.iter().find(|(n, _)| n == inst).and_then(|(_, m)| m.variables.iter().find(|v| v.name == var))
    };
    // csifoc converts no units: a value or a connection across two units is refused
    for (inst, var, _, given) in main.values.iter().chain(variants.iter().flat_map(|(_, v)| v.values.iter())) {
        if let (Some(g), Some(v)) = (given, type_of(inst, var))
            && v.unit.as_deref() != Some(g.unit.as_str())
        {
            return Err(SspImportError::At {
                file: g.file.clone(),
                line: g.line,
                element: "ssv:Real".into(),
                reason: format!(
                    "unit=\"{}\": the FMU of `{inst}` declares `{var}` in {}; no unit is converted: give the value \
                     in the FMU's unit",
                    g.unit,
                    v.unit.as_deref().map_or("no unit".to_string(), |u| format!("`{u}`"))
                ),
            });
        }
    }
    for l in &main.links {
        let (Some(a), Some(b)) = (type_of(&l.from.0, &l.from.1), type_of(&l.to.0, &l.to.1)) else { continue };
        if let (Some(ua), Some(ub)) = (&a.unit, &b.unit)
            && ua != ub
            && !l.raw_units
        {
            return Err(SspImportError::Archive {
                file: origin.into(),
                reason: format!(
                    "the connection {}.{} -> {}.{} joins `{ua}` to `{ub}`, and no unit is converted here: set \
                     suppressUnitConversion=\"true\" on it (with an ssc:LinearTransformation that converts, if one \
                     is needed)",
                    l.from.0, l.from.1, l.to.0, l.to.1
                ),
            });
        }
    }
    let mut t = toml::Table::new();
    t.insert("name".into(), name.into());
    let description = if main.description.is_empty() { main.name.clone() } else { main.description.clone() };
    t.insert("description".into(), description.into());
    let start = main.start.unwrap_or(0.0);
    t.insert("start_time".into(), start.into());
    let stop = options.stop_time.or(main.stop).ok_or_else(|| SspImportError::Archive {
        file: origin.into(),
        reason: "its ssd:DefaultExperiment gives no stopTime: give one (`--stop-time SECONDS`)".into(),
    })?;
    t.insert("stop_time".into(), stop.into());
    let step = options.step.or(main.step).ok_or_else(|| SspImportError::Archive {
        file: origin.into(),
        reason: "it gives no communication step (SSP 1.0 has none; OSP's osp:FixedStepAlgorithm annotation is \
                 missing): give one (`--step SECONDS`)"
            .into(),
    })?;
    t.insert("step".into(), step.into());
    // the annotation's interval, else the multiple of the step nearest 1 ms
    let interval = main.run.output_interval.unwrap_or_else(|| step * (1e-3 / step).round().max(1.0));
    t.insert("output_interval".into(), interval.into());
    if options.algorithm == Algorithm::Jacobi {
        t.insert("algorithm".into(), "jacobi".into());
    } else if let Some(r) = &main.run.record_after {
        t.insert("record_after".into(), r.clone().into());
    }
    let mut f = toml::Table::new();
    for (n, p) in fmus {
        f.insert(n.clone(), p.display().to_string().into());
    }
    t.insert("fmus".into(), f.into());
    let mut params = toml::Table::new();
    for (inst, var, v, _) in &main.values {
        let ty = type_of(inst, var).map_or(ScalarType::Real, |x| x.ty);
        let table = params.entry(inst.clone()).or_insert_with(|| toml::Table::new().into());
        if let Some(tb) = table.as_table_mut() {
            tb.insert(var.clone(), typed(ty, v));
        }
    }
    if !params.is_empty() {
        t.insert("parameters".into(), params.into());
    }
    let conns: Vec<toml::Value> = main
        .links
        .iter()
        .map(|l| {
            let mut c = toml::Table::new();
            c.insert("from".into(), format!("{}.{}", l.from.0, l.from.1).into());
            c.insert("to".into(), format!("{}.{}", l.to.0, l.to.1).into());
            if let Some(x) = l.factor {
                c.insert("factor".into(), x.into());
            }
            if let Some(x) = l.offset {
                c.insert("offset".into(), x.into());
            }
            c.into()
        })
        .collect();
    t.insert("connections".into(), conns.into());
    let mut vt = toml::Table::new();
    for (vname, v) in variants {
        // the variant's values over the default's; a value the default binds and the
        // variant does not is the FMU's start value in the variant
        let mut sets = toml::Table::new();
        for (inst, var, _, _) in &main.values {
            if !v.values.iter().any(|(i, x, _, _)| i == inst && x == var)
                && let Some(var_md) = type_of(inst, var)
                && let Some(start) = &var_md.start
            {
                let value = match var_md.ty {
                    ScalarType::Boolean => Value::Boolean(start == "true" || start == "1"),
                    ScalarType::Integer => Value::Integer(start.parse().unwrap_or_default()),
                    _ => Value::Real(start.parse().unwrap_or_default()),
                };
                sets.insert(format!("{inst}.{var}"), typed(var_md.ty, &value));
            }
        }
        for (inst, var, val, _) in &v.values {
            let ty = type_of(inst, var).map_or(ScalarType::Real, |x| x.ty);
            sets.insert(format!("{inst}.{var}"), typed(ty, val));
        }
        vt.insert(folder_name(vname), sets.into());
    }
    if !vt.is_empty() {
        t.insert("variants".into(), vt.into());
    }
    if let Some((n_ref, until)) = main.run.metrics {
        let mut m = toml::Table::new();
        m.insert("n_ref".into(), n_ref.into());
        if let Some(u) = until {
            m.insert("until".into(), u.into());
        }
        t.insert("metrics".into(), m.into());
    }
    let events: Vec<toml::Value> = main
        .run
        .events
        .iter()
        .map(|AnnotatedEvent { time, set, value, until, from, every }| {
            let ty = set.split_once('.').and_then(|(i, v)| type_of(i, v)).map_or(ScalarType::Real, |x| x.ty);
            let v = match ty {
                ScalarType::Boolean => Value::Boolean(value == "true"),
                _ => Value::Real(value.parse().unwrap_or(f64::NAN)),
            };
            let mut e = toml::Table::new();
            e.insert("time".into(), (*time).into());
            e.insert("set".into(), set.clone().into());
            e.insert("value".into(), typed(ty, &v));
            for (k, x) in [("until", until), ("from", from), ("every", every)] {
                if let Some(x) = x {
                    e.insert(k.into(), (*x).into());
                }
            }
            e.into()
        })
        .collect();
    if !events.is_empty() {
        t.insert("events".into(), events.into());
    }
    let sc = Scenario::from_table(t, origin).map_err(SspImportError::Scenario)?;
    let refs: Vec<(&str, &crate::fmu::ModelDescription)> = models.iter().map(|(n, m)| (n.as_str(), m)).collect();
    sc.check_models(&refs).map_err(SspImportError::Scenario)?;
    Ok(sc)
}
