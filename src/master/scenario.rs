//! Scenario files (TOML): which FMUs, parameter overrides, time grid, timed input changes,
//! and the variants to run side by side.
//!
//! Owns: the file format ([`Scenario`]), its checks and their messages ([`ScenarioError`],
//! each with the file and line, or the command-line option, it comes from), command-line
//! overrides ([`Scenario::set_override`]) and the translation into a [`CoSimConfig`]. Must
//! not know model equations nor any particular FMU: every variable name is checked against
//! the modelDescriptions of the FMUs the scenario names ([`Scenario::check`]).
//!
//! A scenario is checked twice, both times before anything runs:
//!
//! 1. [`Scenario::parse`] / [`Scenario::load`]: the TOML itself: syntax, unknown keys,
//!    types, the time grid, ramps, that `name` and every variant name are plain folder
//!    names, and that every instance named exists in `[fmus]`.
//! 2. [`Scenario::check`] (or [`Scenario::check_fmus`], which reads the modelDescriptions
//!    from the archives): every variable exists in its instance's FMU (else the message
//!    suggests the closest name), may be set where it is set (start values: parameters and
//!    inputs; events: only inputs and tunable parameters, so an output or a fixed parameter
//!    in an event is refused before the run), and its value has the variable's type and is
//!    within its declared range.
//!
//! # Keys
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `name` | string, **required** | — | output folder `target/run/<name>/`: a plain folder name (letters, digits, `-`, `_`, `.`; not starting with `.`) |
//! | `description` | string | `""` | what the scenario shows (`csifoc scenarios` lists it) |
//! | `start_time` | float, s | `0.0` | time of the first communication point, passed to `fmi2SetupExperiment`; all other times are absolute, not relative to it |
//! | `stop_time` | float, s, **required** | — | end of the run, after `start_time` |
//! | `step` | float, s | `1e-4` | communication step (> 0) |
//! | `output_interval` | float, s | `1e-3` | interval of the `trace.csv` rows, a whole multiple (≥ 1) of `step` |
//! | `record_after` | string | the first instance of `[fmus]` | instance after whose step each trace row is read, so a sampled controller's outputs pair with the plant state of the same instant (no row at `stop_time` itself then) |
//! | `[fmus]` | table, **required** | — | `instance = "File.fmu"`, at least one, in stepping order (Gauss–Seidel); relative file names are in the FMU folder (`target/fmu/`, or `--fmu-dir`) |
//! | `[parameters.<instance>]` | table | none | `variable = value`: start values set before initialization, for parameters (fixed or tunable) and inputs |
//! | `[[events]]` | array of tables | none | timed sets of inputs and tunable parameters, see below |
//! | `[variants.<name>]` | table | none | an extra run beside the main one (`method`): `"instance.variable" = value` start values over `[parameters]`; `<name>` is a plain folder name (it names `trace-<name>.csv`), not `method` |
//! | `[metrics]` | table | none | the docs/design.md §5 startup figures: `n_ref` (float, rpm, **required**), `until` (float, s, default `stop_time`: the end of the startup window) |
//! | `[study]` | table | none | a Monte Carlo study of the main run: runs, seed, distributions, pass criteria ([`study_table`], docs/studies.md); `csifoc run` ignores it |
//!
//! An event is `time` (float, s, **required**, within the run), `set` (`"instance.variable"`,
//! **required**) and `value` (number or boolean, **required**), applied at the first
//! communication point at or after `time`; or a ramp, with all of `until` (float, s, after
//! `time`, within the run), `from` (float) and `every` (float, s, > 0): linear from `from`
//! at `time` to `value` at `until`, one set every `every` seconds (Real variables only).
//!
//! Values: a Real takes a number, an Integer a whole number, a Boolean `true` or `false`;
//! each must lie within the variable's `min`/`max`. `csifoc run --set instance.variable=value`
//! (repeatable) sets a start value in every run (the main one and every variant), checked
//! the same way.
//!
//! ```toml
//! name = "speed-steps"
//! description = "after the startup, 300 -> 600 -> 450 rpm with a load-torque step"
//! stop_time = 12.0          # s
//! step = 1e-4               # communication step, s
//! output_interval = 1e-3    # trace.csv row interval, s
//!
//! [fmus]                    # instance name = FMU file (relative: target/fmu/), in stepping order
//! controller = "CsiFocController.fmu"
//! plant = "CsiPmsmPlant.fmu"
//!
//! [parameters.plant]        # start values set before initialization
//! k_pump = 0.0165
//!
//! [[events]]                # timed input changes
//! time = 6.0
//! set = "controller.speed_ref"
//! value = 600
//!
//! [[events]]                # a ramp: from `from` at `time` to `value` at `until`,
//! time = 6.0                # one set every `every` seconds (a tunable parameter or
//! until = 12.0              # an input)
//! set = "plant.R_c"
//! from = 11.76
//! value = 15.288
//! every = 0.01
//!
//! [variants.baseline]       # extra runs beside the main one ("method"), with overrides
//! "controller.transition" = 1
//!
//! [metrics]                 # docs/design.md §5 startup figures over [0, until]
//! n_ref = 300
//! until = 5.0
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::cosim::{CoSimConfig, TimedSet, Value, VarRef};
use super::fmu::{self, Fmu, FmuError, ModelDescription, ScalarType, Variable};

pub mod study_table;

/// A TOML scalar.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum ScalarValue {
    /// true/false
    Bool(bool),
    /// an integer
    Int(i64),
    /// a float
    Float(f64),
}

impl ScalarValue {
    /// As f64.
    pub fn as_f64(&self) -> f64 {
        match *self {
            ScalarValue::Bool(b) => f64::from(u8::from(b)),
            ScalarValue::Int(i) => i as f64,
            ScalarValue::Float(x) => x,
        }
    }

    /// Parse a value as written on the command line: `true`, `false`, an integer or a
    /// finite number.
    pub fn parse(text: &str) -> Option<ScalarValue> {
        let t = text.trim();
        match t {
            "true" => Some(ScalarValue::Bool(true)),
            "false" => Some(ScalarValue::Bool(false)),
            _ => t
                .parse::<i64>()
                .map(ScalarValue::Int)
                .ok()
                .or_else(|| t.parse::<f64>().ok().filter(|x| x.is_finite()).map(ScalarValue::Float)),
        }
    }
}

impl std::fmt::Display for ScalarValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScalarValue::Bool(b) => write!(f, "{b}"),
            ScalarValue::Int(i) => write!(f, "{i}"),
            ScalarValue::Float(x) => write!(f, "{x}"),
        }
    }
}

/// One timed input change, or a ramp of them.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// When [s] (a ramp: when it starts).
    pub time: f64,
    /// `instance.variable`.
    pub set: String,
    /// New value (a ramp: the value at `until`).
    pub value: ScalarValue,
    /// A ramp: when it ends [s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until: Option<f64>,
    /// A ramp: the value at `time`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<f64>,
    /// A ramp: the interval between its sets [s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub every: Option<f64>,
}

impl Event {
    /// The sets this event stands for: itself, or the ramp's sets at `time + k·every`
    /// (k = 0 … n, the last at `until` with `value`), linear from `from` to `value`.
    fn sets(&self) -> Vec<(f64, ScalarValue)> {
        let (Some(until), Some(from), Some(every)) = (self.until, self.from, self.every) else {
            return vec![(self.time, self.value.clone())];
        };
        let n = ((until - self.time) / every).round().max(1.0) as u64;
        let to = self.value.as_f64();
        (0..=n)
            .map(|k| {
                let f = k as f64 / n as f64;
                (self.time + f * (until - self.time), ScalarValue::Float(from + f * (to - from)))
            })
            .collect()
    }

    fn is_ramp(&self) -> bool {
        self.until.is_some() || self.from.is_some() || self.every.is_some()
    }
}

fn default_step() -> f64 {
    1e-4
}
fn default_output() -> f64 {
    1e-3
}

/// A scenario file ([`Scenario::to_toml`] writes one).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (output folder name).
    pub name: String,
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Start time [s].
    #[serde(default)]
    pub start_time: f64,
    /// Stop time [s].
    pub stop_time: f64,
    /// Communication step [s].
    #[serde(default = "default_step")]
    pub step: f64,
    /// trace.csv row interval [s].
    #[serde(default = "default_output")]
    pub output_interval: f64,
    /// Instance name → FMU file, in stepping order (Gauss–Seidel).
    pub fmus: toml::Table,
    /// Read trace rows after this instance stepped (default: the first instance).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record_after: Option<String>,
    /// Instance name → parameter/start-value overrides.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub parameters: BTreeMap<String, BTreeMap<String, ScalarValue>>,
    /// Timed input changes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<Event>,
    /// Extra variants: name → `instance.variable` = value overrides.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub variants: BTreeMap<String, BTreeMap<String, ScalarValue>>,
    /// The startup figures (docs/design.md §5) to compute, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metrics: Option<MetricsSpec>,
    /// A Monte Carlo study of the main run ([`study_table`]), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study: Option<study_table::StudyTable>,
    /// Where each key was written, for messages.
    #[serde(skip)]
    source: Source,
}

/// Which startup figures a scenario reports.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    /// Speed reference of the startup [rpm].
    pub n_ref: f64,
    /// End of the startup window [s] (default: stop_time); later speed steps are outside it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until: Option<f64>,
}

/// Where a value of a scenario was written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// A scenario file, and the line when known.
    File {
        /// The file as the user named it.
        file: String,
        /// 1-based line.
        line: Option<usize>,
    },
    /// A command-line option, as written (e.g. `--set plant.R_c=15`).
    Option(String),
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::File { file, line: Some(l) } => write!(f, "{file}:{l}"),
            Location::File { file, line: None } => f.write_str(file),
            Location::Option(o) => write!(f, "option `{o}`"),
        }
    }
}

/// The origin of a scenario and where each key was written, by key path
/// (`parameters.plant.k_pump`, `events[1].set`, `variants.baseline.controller.transition`).
#[derive(Clone, Debug, Default, PartialEq)]
struct Source {
    origin: String,
    at: BTreeMap<String, Location>,
}

/// A scenario that cannot be used: where (file:line, or the option) and what to fix.
#[derive(Debug)]
pub enum ScenarioError {
    /// The file could not be read.
    Read {
        /// The file.
        file: String,
        /// Why.
        reason: String,
    },
    /// Not valid TOML, an unknown key, or a value of the wrong TOML type.
    Syntax {
        /// Where.
        at: Box<Location>,
        /// The parser's message.
        message: String,
    },
    /// A value breaks a rule of the format (time grid, ramps, names, `--set` syntax).
    Invalid {
        /// Where.
        at: Box<Location>,
        /// The key.
        key: String,
        /// What is wrong and what to write instead.
        message: String,
    },
    /// An instance name that is not in `[fmus]`.
    UnknownInstance {
        /// Where.
        at: Box<Location>,
        /// The key or reference that names it.
        key: String,
        /// The name.
        instance: String,
        /// The instances of `[fmus]`.
        known: Vec<String>,
        /// The closest instance name, if one is close.
        suggestion: Option<String>,
    },
    /// A variable that the instance's FMU does not have.
    UnknownVariable {
        /// Where.
        at: Box<Location>,
        /// `instance.variable`.
        key: String,
        /// The FMU's model name.
        model: String,
        /// The variable name.
        variable: String,
        /// The closest variable name, if one is close.
        suggestion: Option<String>,
    },
    /// A variable that may not be set where the scenario sets it: an output or local as a
    /// start value, or anything but an input or tunable parameter in an event.
    NotSettable {
        /// Where.
        at: Box<Location>,
        /// `instance.variable`.
        key: String,
        /// The FMU's model name.
        model: String,
        /// Its causality.
        causality: String,
        /// Its variability.
        variability: String,
        /// Set by an event (during the run), else a start value.
        in_event: bool,
    },
    /// A value of the wrong type for its variable, or outside its range.
    BadValue {
        /// Where.
        at: Box<Location>,
        /// `instance.variable`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// An FMU named in `[fmus]` cannot be read.
    Fmu {
        /// Where the instance is declared.
        at: Box<Location>,
        /// The instance.
        instance: String,
        /// Why.
        error: Box<FmuError>,
    },
}

fn did_you_mean(s: &Option<String>) -> String {
    s.as_ref().map(|s| format!("; did you mean `{s}`?")).unwrap_or_default()
}

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScenarioError::Read { file, reason } => write!(f, "{file}: cannot read the scenario: {reason}"),
            ScenarioError::Syntax { at, message } => write!(f, "{at}: {message}"),
            ScenarioError::Invalid { at, key, message } => write!(f, "{at}: `{key}`: {message}"),
            ScenarioError::UnknownInstance { at, key, instance, known, suggestion } => write!(
                f,
                "{at}: `{key}`: `{instance}` is not an instance in [fmus] (they are: {}){}",
                known.join(", "),
                did_you_mean(suggestion)
            ),
            ScenarioError::UnknownVariable { at, key, model, variable, suggestion } => write!(
                f,
                "{at}: `{key}`: {model} has no variable `{variable}`{} (its modelDescription.xml and \
                 documentation/index.html list every variable)",
                did_you_mean(suggestion)
            ),
            ScenarioError::NotSettable { at, key, model, causality, variability, in_event } => {
                let var = key.split_once('.').map_or(key.as_str(), |(_, v)| v);
                let inst = key.split_once('.').map_or("", |(i, _)| i);
                match (*in_event, causality.as_str()) {
                    (true, "parameter") => write!(
                        f,
                        "{at}: `{key}`: `{var}` is a {variability} parameter of {model}: it cannot change during \
                         the run; set it before the run in [parameters.{inst}] (or a variant), since events may set \
                         only inputs and tunable parameters"
                    ),
                    (true, _) => write!(
                        f,
                        "{at}: `{key}`: `{var}` has causality \"{causality}\" in {model}: events may set only \
                         inputs and tunable parameters"
                    ),
                    (false, _) => write!(
                        f,
                        "{at}: `{key}`: `{var}` has causality \"{causality}\" (variability \"{variability}\") in \
                         {model}: it cannot be given a start value; only parameters and inputs can"
                    ),
                }
            }
            ScenarioError::BadValue { at, key, message } => write!(f, "{at}: `{key}`: {message}"),
            ScenarioError::Fmu { at, instance, error } => write!(f, "{at}: instance `{instance}`: {error}"),
        }
    }
}

impl std::error::Error for ScenarioError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ScenarioError::Fmu { error, .. } => Some(&**error),
            _ => None,
        }
    }
}

/// The 1-based line of byte offset `at` of `text`.
fn line_at(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// Record the line of every key of `table` under `prefix` (recursively).
fn key_lines(text: &str, table: &toml::de::DeTable<'_>, prefix: &str, out: &mut BTreeMap<String, usize>) {
    for (k, v) in table {
        let path = if prefix.is_empty() { k.get_ref().to_string() } else { format!("{prefix}.{}", k.get_ref()) };
        out.entry(path.clone()).or_insert_with(|| line_at(text, k.span().start));
        value_lines(text, v, &path, out);
    }
}

fn value_lines(text: &str, v: &toml::Spanned<toml::de::DeValue<'_>>, path: &str, out: &mut BTreeMap<String, usize>) {
    match v.get_ref() {
        toml::de::DeValue::Table(t) => key_lines(text, t, path, out),
        toml::de::DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                let p = format!("{path}[{i}]");
                out.entry(p.clone()).or_insert_with(|| line_at(text, item.span().start));
                value_lines(text, item, &p, out);
            }
        }
        _ => {}
    }
}

/// The name closest to `name` among `candidates` by edit distance (case-insensitive),
/// when it is close enough to be a likely typo.
pub fn closest_name<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let lower = name.to_lowercase();
    let limit = lower.chars().count().div_ceil(3).max(1);
    candidates
        .into_iter()
        .map(|c| (strsim::levenshtein(&lower, &c.to_lowercase()), c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// The TOML parser's message, with the closest key for an unknown one
/// ("unknown field `stop_tme`, expected one of `name`, ...").
pub(super) fn with_suggestion(message: &str) -> String {
    let Some((field, rest)) = ["unknown field `", "unknown variant `"]
        .iter()
        .find_map(|p| message.strip_prefix(p))
        .and_then(|r| r.split_once('`'))
    else {
        return message.to_string();
    };
    let expected = rest.split('`').skip(1).step_by(2);
    match closest_name(field, expected) {
        Some(s) => format!("{message}; did you mean `{s}`?"),
        None => message.to_string(),
    }
}

/// Why `name` is not a plain folder name, if it is not.
fn folder_name_problem(name: &str) -> Option<String> {
    const RULE: &str = "it names an output folder or file, so it may hold only letters, digits, `-`, `_` and `.`";
    if name.is_empty() {
        return Some(format!("the name is empty; {RULE}"));
    }
    if let Some(c) = name.chars().find(|c| !(c.is_alphanumeric() || matches!(c, '-' | '_' | '.'))) {
        return Some(format!("`{name}` contains `{}`; {RULE}", c.escape_default()));
    }
    name.starts_with('.').then(|| format!("`{name}` starts with `.`; {RULE}, and must not start with `.`"))
}

impl Scenario {
    /// Parse a scenario; `origin` names the file in messages.
    pub fn parse(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let mut s: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Syntax {
            at: Box::new(Location::File { file: origin.into(), line: e.span().map(|sp| line_at(text, sp.start)) }),
            message: with_suggestion(e.message()),
        })?;
        let mut lines = BTreeMap::new();
        if let Ok(doc) = toml::de::DeTable::parse(text) {
            key_lines(text, doc.get_ref(), "", &mut lines);
        }
        s.source = Source {
            origin: origin.into(),
            at: lines.into_iter().map(|(k, l)| (k, Location::File { file: origin.into(), line: Some(l) })).collect(),
        };
        s.validate()?;
        Ok(s)
    }

    /// Read and parse a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Read {
            file: file.clone(),
            reason: match e.kind() {
                std::io::ErrorKind::NotFound => {
                    "no such file (`csifoc scenarios` lists the shipped scenarios)".to_string()
                }
                _ => e.to_string(),
            },
        })?;
        Self::parse(&text, &file)
    }

    /// Where the key at `path` was written (the file without a line when unknown, e.g.
    /// for a scenario changed in code).
    pub(super) fn at(&self, path: &str) -> Box<Location> {
        Box::new(
            self.source.at.get(path).cloned().unwrap_or_else(|| Location::File { file: self.origin(), line: None }),
        )
    }

    /// The scenario as a TOML file that [`Scenario::parse`] reads back to the same
    /// scenario (every value exactly: floats are written in their shortest form that
    /// reads back to the same number). Comments and key order within tables are not kept.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario is plain TOML data")
    }

    /// The file the scenario came from, as given to [`Scenario::parse`].
    pub fn origin(&self) -> String {
        self.source.origin.clone()
    }

    pub(super) fn invalid(&self, path: &str, key: &str, message: String) -> ScenarioError {
        ScenarioError::Invalid { at: self.at(path), key: key.into(), message }
    }

    pub(super) fn unknown_instance(&self, path: &str, key: &str, instance: &str) -> ScenarioError {
        ScenarioError::UnknownInstance {
            at: self.at(path),
            key: key.into(),
            instance: instance.into(),
            known: self.fmus.keys().cloned().collect(),
            suggestion: closest_name(instance, self.fmus.keys().map(String::as_str)).map(Into::into),
        }
    }

    /// The rules that need no FMU.
    fn validate(&self) -> Result<(), ScenarioError> {
        if let Some(m) = folder_name_problem(&self.name) {
            return Err(self.invalid("name", "name", m));
        }
        if !(self.step > 0.0 && self.step.is_finite()) {
            return Err(self.invalid("step", "step", format!("{} must be a positive number of seconds", self.step)));
        }
        if !self.start_time.is_finite() {
            return Err(self.invalid("start_time", "start_time", format!("{} must be a finite time", self.start_time)));
        }
        if !self.stop_time.is_finite() || self.stop_time <= self.start_time {
            return Err(self.invalid(
                "stop_time",
                "stop_time",
                format!("{} must be after start_time ({})", self.stop_time, self.start_time),
            ));
        }
        let ratio = self.output_interval / self.step;
        if ratio.is_nan() || ratio < 1.0 || (ratio - ratio.round()).abs() >= 1e-6 {
            return Err(self.invalid(
                "output_interval",
                "output_interval",
                format!("{} must be a whole multiple (>= 1) of step = {}", self.output_interval, self.step),
            ));
        }
        if self.fmus.is_empty() {
            return Err(self.invalid("fmus", "fmus", "name at least one FMU: instance = \"File.fmu\"".into()));
        }
        for (name, v) in &self.fmus {
            if !v.is_str() {
                return Err(self.invalid(
                    &format!("fmus.{name}"),
                    name,
                    "the FMU must be given as a file name string, e.g. \"CsiPmsmPlant.fmu\"".into(),
                ));
            }
        }
        let known = |inst: &str| self.fmus.contains_key(inst);
        for inst in self.parameters.keys() {
            if !known(inst) {
                let path = format!("parameters.{inst}");
                return Err(self.unknown_instance(&path, &path, inst));
            }
        }
        if let Some(r) = &self.record_after
            && !known(r)
        {
            return Err(self.unknown_instance("record_after", "record_after", r));
        }
        let check_ref = |path: &str, r: &str| -> Result<(), ScenarioError> {
            match VarRef::parse(r) {
                Some(v) if known(&v.instance) => Ok(()),
                Some(v) => Err(self.unknown_instance(path, r, &v.instance)),
                None => Err(self.invalid(path, r, format!("`{r}` must be written instance.variable"))),
            }
        };
        for (i, e) in self.events.iter().enumerate() {
            let path = format!("events[{i}].set");
            check_ref(&path, &e.set)?;
            if e.time.is_nan() || e.time < self.start_time || e.time > self.stop_time {
                return Err(self.invalid(
                    &format!("events[{i}].time"),
                    &e.set,
                    format!("event time {} is outside the run [{}, {}]", e.time, self.start_time, self.stop_time),
                ));
            }
            match (e.until, e.from, e.every) {
                (None, None, None) => {}
                (Some(until), Some(from), Some(every)) => {
                    if !(until > e.time && until <= self.stop_time) {
                        return Err(self.invalid(
                            &format!("events[{i}].until"),
                            &e.set,
                            format!("ramp: until = {until} must be after time = {} and within the run", e.time),
                        ));
                    }
                    if !(every > 0.0 && every <= until - e.time) {
                        return Err(self.invalid(
                            &format!("events[{i}].every"),
                            &e.set,
                            format!("ramp: every = {every} must be > 0 and at most until - time"),
                        ));
                    }
                    if !from.is_finite() || matches!(e.value, ScalarValue::Bool(_)) {
                        return Err(self.invalid(&path, &e.set, "ramp: from and value must be numbers".into()));
                    }
                }
                _ => {
                    return Err(self.invalid(
                        &path,
                        &e.set,
                        "a ramp needs all of until, from and every (or none for a single set)".into(),
                    ));
                }
            }
        }
        for (name, sets) in &self.variants {
            let path = format!("variants.{name}");
            if name == "method" {
                return Err(self.invalid(
                    &path,
                    &path,
                    "`method` is the main run; name the variant differently".into(),
                ));
            }
            if let Some(m) = folder_name_problem(name) {
                return Err(self.invalid(&path, &path, m));
            }
            for k in sets.keys() {
                check_ref(&format!("{path}.{k}"), k)?;
            }
        }
        self.study()?;
        Ok(())
    }

    /// Apply a command-line override `instance.variable=value`: the variable's start value
    /// in every run (it replaces the value of `[parameters.<instance>]` and of every variant
    /// that sets it). Messages about it name the option. [`Scenario::check`] checks the
    /// variable and the value against the FMU like any other.
    pub fn set_override(&mut self, spec: &str) -> Result<(), ScenarioError> {
        let option = format!("--set {spec}");
        let invalid = |message: String| ScenarioError::Invalid {
            at: Box::new(Location::Option(option.clone())),
            key: spec.into(),
            message,
        };
        let Some((key, text)) = spec.split_once('=') else {
            return Err(invalid("write --set instance.variable=value, e.g. --set plant.R_c=15.3".into()));
        };
        let key = key.trim();
        let Some(r) = VarRef::parse(key) else {
            return Err(invalid(format!("`{key}` must be written instance.variable, e.g. plant.R_c")));
        };
        if !self.fmus.contains_key(&r.instance) {
            let mut e = self.unknown_instance("", key, &r.instance);
            if let ScenarioError::UnknownInstance { at, .. } = &mut e {
                **at = Location::Option(option);
            }
            return Err(e);
        }
        let Some(value) = ScalarValue::parse(text) else {
            return Err(invalid(format!("`{}` is not a value: write a number, true or false", text.trim())));
        };
        let at = Location::Option(option);
        self.parameters.entry(r.instance.clone()).or_default().insert(r.variable.clone(), value.clone());
        self.source.at.insert(format!("parameters.{}.{}", r.instance, r.variable), at.clone());
        for (name, sets) in &mut self.variants {
            if let Some(v) = sets.get_mut(key) {
                *v = value.clone();
                self.source.at.insert(format!("variants.{name}.{key}"), at.clone());
            }
        }
        Ok(())
    }

    /// Check every name, where it is set and every value against the FMUs' modelDescriptions
    /// (see the module documentation); the FMUs as the study (`csifoc-study`) opens them.
    pub fn check(&self, instances: &[(String, &Fmu)]) -> Result<(), ScenarioError> {
        let models: Vec<(&str, &ModelDescription)> = instances.iter().map(|(n, f)| (n.as_str(), &f.md)).collect();
        self.check_models(&models)
    }

    /// Read the modelDescription of each FMU of `[fmus]` from its archive in `fmu_dir`
    /// (nothing is loaded) and [`Scenario::check`] against them; a missing or unreadable
    /// FMU fails naming the `[fmus]` line.
    pub fn check_fmus(&self, fmu_dir: &Path) -> Result<(), ScenarioError> {
        let models = self.read_models(fmu_dir)?;
        let refs: Vec<(&str, &ModelDescription)> = models.iter().map(|(n, m)| (n.as_str(), m)).collect();
        self.check_models(&refs)
    }

    /// The modelDescription of each instance of `[fmus]`, in stepping order, read from its
    /// archive in `fmu_dir` (nothing is loaded); a missing or unreadable FMU fails naming
    /// the `[fmus]` line. Not checked against the scenario: [`Scenario::check_models`] does that.
    pub fn read_models(&self, fmu_dir: &Path) -> Result<Vec<(String, ModelDescription)>, ScenarioError> {
        self.fmu_files(fmu_dir)
            .into_iter()
            .map(|(inst, path)| {
                let md = fmu::read_model_description(&path).map_err(|error| ScenarioError::Fmu {
                    at: self.at(&format!("fmus.{inst}")),
                    instance: inst.clone(),
                    error: Box::new(error),
                })?;
                Ok((inst, md))
            })
            .collect()
    }

    /// [`Scenario::check`] against modelDescriptions: `models` gives each instance's.
    pub fn check_models(&self, models: &[(&str, &ModelDescription)]) -> Result<(), ScenarioError> {
        let model_of = |inst: &str| models.iter().find(|(n, _)| *n == inst).map(|(_, m)| *m);
        for inst in self.fmus.keys() {
            if model_of(inst).is_none() {
                return Err(self.invalid(
                    &format!("fmus.{inst}"),
                    inst,
                    "no modelDescription was given for this instance".into(),
                ));
            }
        }
        let lookup = |path: &str, r: &VarRef, in_event: bool| self.lookup(path, r, model_of(&r.instance), in_event);
        let not_settable = |path: &str, r: &VarRef, md: &ModelDescription, v: &Variable, in_event: bool| {
            self.not_settable(path, r, md, v, in_event)
        };
        let start = |path: &str, r: &VarRef, value: &ScalarValue| -> Result<(), ScenarioError> {
            let (md, v) = lookup(path, r, false)?;
            if !v.settable_at_start() {
                return Err(not_settable(path, r, md, v, false));
            }
            self.check_value(path, r, v, value)
        };
        for (inst, sets) in &self.parameters {
            for (var, value) in sets {
                let r = VarRef { instance: inst.clone(), variable: var.clone() };
                start(&format!("parameters.{inst}.{var}"), &r, value)?;
            }
        }
        for (name, sets) in &self.variants {
            for (key, value) in sets {
                let path = format!("variants.{name}.{key}");
                let r = VarRef::parse(key).ok_or_else(|| self.invalid(&path, key, "write instance.variable".into()))?;
                start(&path, &r, value)?;
            }
        }
        for (i, e) in self.events.iter().enumerate() {
            let path = format!("events[{i}].set");
            let r =
                VarRef::parse(&e.set).ok_or_else(|| self.invalid(&path, &e.set, "write instance.variable".into()))?;
            let (md, v) = lookup(&path, &r, true)?;
            if !v.settable_while_stepping() {
                return Err(not_settable(&path, &r, md, v, true));
            }
            if e.is_ramp() {
                if v.ty != ScalarType::Real {
                    return Err(ScenarioError::BadValue {
                        at: self.at(&path),
                        key: r.to_string(),
                        message: format!(
                            "a ramp sets in-between values, so its variable must be a Real; `{}` is not",
                            r.variable
                        ),
                    });
                }
                if let Some(from) = e.from {
                    self.check_value(&format!("events[{i}].from"), &r, v, &ScalarValue::Float(from))?;
                }
            }
            self.check_value(&format!("events[{i}].value"), &r, v, &e.value)?;
        }
        self.check_study(models)
    }

    /// The variable `r` of the instance's modelDescription `md`, or the error naming the
    /// closest name (among those settable where it is set, `in_event` or at the start).
    pub(super) fn lookup<'m>(
        &self,
        path: &str,
        r: &VarRef,
        md: Option<&'m ModelDescription>,
        in_event: bool,
    ) -> Result<(&'m ModelDescription, &'m Variable), ScenarioError> {
        let md = md.ok_or_else(|| self.unknown_instance(path, &r.to_string(), &r.instance))?;
        match md.variables.iter().find(|v| v.name == r.variable) {
            Some(v) => Ok((md, v)),
            None => {
                let fits = |v: &&Variable| if in_event { v.settable_while_stepping() } else { v.settable_at_start() };
                let names = |pred: &dyn Fn(&&Variable) -> bool| {
                    closest_name(&r.variable, md.variables.iter().filter(pred).map(|v| v.name.as_str()))
                };
                let suggestion = names(&fits).or_else(|| names(&|_| true));
                Err(ScenarioError::UnknownVariable {
                    at: self.at(path),
                    key: r.to_string(),
                    model: md.model_name.clone(),
                    variable: r.variable.clone(),
                    suggestion: suggestion.map(Into::into),
                })
            }
        }
    }

    /// `r` may not be set where it is set.
    pub(super) fn not_settable(
        &self,
        path: &str,
        r: &VarRef,
        md: &ModelDescription,
        v: &Variable,
        in_event: bool,
    ) -> ScenarioError {
        ScenarioError::NotSettable {
            at: self.at(path),
            key: r.to_string(),
            model: md.model_name.clone(),
            causality: v.causality.clone(),
            variability: v.variability.clone(),
            in_event,
        }
    }

    /// The value has the variable's type and lies within its range.
    pub(super) fn check_value(
        &self,
        path: &str,
        r: &VarRef,
        v: &Variable,
        value: &ScalarValue,
    ) -> Result<(), ScenarioError> {
        let bad = |message: String| ScenarioError::BadValue { at: self.at(path), key: r.to_string(), message };
        let name = &r.variable;
        match (v.ty, value) {
            (ScalarType::String, _) => {
                return Err(bad(format!("`{name}` is a String variable; a scenario sets only numbers and booleans")));
            }
            (ScalarType::Boolean, ScalarValue::Bool(_)) => return Ok(()),
            (ScalarType::Boolean, other) => {
                return Err(bad(format!("`{name}` is a Boolean: write true or false, not {other}")));
            }
            (_, ScalarValue::Bool(b)) => {
                let kind =
                    if v.ty == ScalarType::Real { "Real: write a number" } else { "Integer: write a whole number" };
                return Err(bad(format!("`{name}` is a {kind}, not {b}")));
            }
            (ScalarType::Integer, ScalarValue::Float(x)) if x.fract() != 0.0 || !x.is_finite() => {
                return Err(bad(format!("`{name}` is an Integer: write a whole number, not {x}")));
            }
            (ScalarType::Integer, _) if i32::try_from(value.as_f64() as i64).is_err() => {
                return Err(bad(format!("{value} does not fit an FMI Integer (32 bits)")));
            }
            (_, ScalarValue::Float(x)) if !x.is_finite() => {
                return Err(bad(format!("{x} is not a finite number")));
            }
            _ => {}
        }
        let x = value.as_f64();
        let unit = v.unit.as_deref().map(|u| format!(" {u}")).unwrap_or_default();
        let range = |m: Option<f64>| m.map_or_else(String::new, |m| m.to_string());
        if v.min.is_some_and(|m| x < m) || v.max.is_some_and(|m| x > m) {
            return Err(bad(format!(
                "{value} is outside the range of `{name}`: [{}, {}]{unit}",
                range(v.min),
                range(v.max)
            )));
        }
        Ok(())
    }

    /// The FMU file of each instance, in stepping order, resolved against `fmu_dir`.
    pub fn fmu_files(&self, fmu_dir: &Path) -> Vec<(String, PathBuf)> {
        self.fmus
            .iter()
            .map(|(k, v)| {
                let p = PathBuf::from(v.as_str().unwrap_or_default());
                (k.clone(), if p.is_absolute() { p } else { fmu_dir.join(p) })
            })
            .collect()
    }

    /// The names of the runs: "method" then every variant.
    pub fn run_names(&self) -> Vec<String> {
        std::iter::once("method".to_string()).chain(self.variants.keys().cloned()).collect()
    }

    /// The co-simulation configuration of one run (`variant` = None: the main run).
    pub fn config(
        &self,
        variant: Option<&str>,
        record: Vec<VarRef>,
        connections: Vec<(VarRef, VarRef)>,
    ) -> CoSimConfig {
        let mut start_values = Vec::new();
        for (inst, sets) in &self.parameters {
            for (var, v) in sets {
                start_values.push((VarRef { instance: inst.clone(), variable: var.clone() }, to_value(v)));
            }
        }
        if let Some(sets) = variant.and_then(|v| self.variants.get(v)) {
            for (k, v) in sets {
                let r = VarRef::parse(k).expect("checked");
                start_values.retain(|(x, _)| *x != r);
                start_values.push((r, to_value(v)));
            }
        }
        CoSimConfig {
            start_time: self.start_time,
            stop_time: self.stop_time,
            step: self.step,
            output_interval: self.step,
            start_values,
            connections,
            events: self
                .events
                .iter()
                .flat_map(|e| {
                    let target = VarRef::parse(&e.set).expect("checked");
                    e.sets().into_iter().map(move |(time, v)| TimedSet {
                        time,
                        target: target.clone(),
                        value: to_value(&v),
                    })
                })
                .collect(),
            record,
            record_after: self.record_after.clone().or_else(|| self.fmus.keys().next().cloned()),
            debug_log: false,
        }
    }
}

fn to_value(v: &ScalarValue) -> Value {
    match *v {
        ScalarValue::Bool(b) => Value::Boolean(b),
        ScalarValue::Int(i) => Value::Integer(i as i32),
        ScalarValue::Float(x) => Value::Real(x),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"
name = "t"
stop_time = 1.0
[fmus]
controller = "CsiFocController.fmu"
plant = "CsiPmsmPlant.fmu"
[parameters.plant]
k_pump = 0.0165
[[events]]
time = 0.5
set = "controller.speed_ref"
value = 600
[variants.baseline]
"controller.transition" = 1
"#;

    #[test]
    fn a_valid_scenario_keeps_instance_order_and_variants() {
        let s = Scenario::parse(OK, "t.toml").unwrap();
        let names: Vec<_> = s.fmu_files(Path::new("/x")).into_iter().map(|(n, _)| n).collect();
        assert_eq!(names, ["controller", "plant"]);
        assert_eq!(s.run_names(), ["method", "baseline"]);
        let c = s.config(Some("baseline"), vec![], vec![]);
        assert_eq!(c.record_after.as_deref(), Some("controller"));
        assert!(c.start_values.iter().any(|(r, v)| r.variable == "transition" && *v == Value::Integer(1)));
    }

    #[test]
    fn an_unknown_key_fails_with_its_line_and_name() {
        let bad = OK.replace("stop_time = 1.0", "stop_time = 1.0\nstop_tme = 2.0");
        let e = Scenario::parse(&bad, "t.toml").unwrap_err().to_string();
        assert!(e.starts_with("t.toml:4:"), "{e}");
        assert!(e.contains("stop_tme") && e.contains("did you mean `stop_time`?"), "{e}");
        let bad = OK.replace("value = 600", "value = 600\nutil = 0.9");
        let e = Scenario::parse(&bad, "t.toml").unwrap_err().to_string();
        assert!(e.starts_with("t.toml:13:") && e.contains("did you mean `until`?"), "{e}");
    }

    #[test]
    fn a_wrong_type_fails_with_its_line() {
        let bad = OK.replace("stop_time = 1.0", "stop_time = \"long\"");
        let e = Scenario::parse(&bad, "t.toml").unwrap_err().to_string();
        assert!(e.starts_with("t.toml:3:"), "{e}");
    }

    #[test]
    fn an_event_on_an_unknown_instance_fails_naming_the_key() {
        let bad = OK.replace("set = \"controller.speed_ref\"", "set = \"ctrl.speed_ref\"");
        let e = Scenario::parse(&bad, "t.toml").unwrap_err().to_string();
        assert!(e.contains("t.toml:11:") && e.contains("ctrl"), "{e}");
    }

    #[test]
    fn a_ramp_event_expands_into_linear_sets_every_interval_and_ends_at_its_value() {
        let ramp = OK.replace(
            "time = 0.5\nset = \"controller.speed_ref\"\nvalue = 600",
            "time = 0.5\nuntil = 0.9\nset = \"plant.R_c\"\nfrom = 10.0\nvalue = 14.0\nevery = 0.1",
        );
        let s = Scenario::parse(&ramp, "t.toml").unwrap();
        let sets: Vec<(f64, Value)> =
            s.config(None, vec![], vec![]).events.into_iter().map(|e| (e.time, e.value)).collect();
        assert_eq!(sets.len(), 5, "{sets:?}");
        for (k, (t, v)) in sets.iter().enumerate() {
            assert!((t - (0.5 + 0.1 * k as f64)).abs() < 1e-12, "{sets:?}");
            assert_eq!(*v, Value::Real(10.0 + k as f64));
        }
    }

    #[test]
    fn a_ramp_without_all_of_until_from_and_every_is_refused_naming_the_key() {
        let half = OK.replace("value = 600", "value = 600\nuntil = 0.9");
        let e = Scenario::parse(&half, "t.toml").unwrap_err().to_string();
        assert!(e.contains("until, from and every") && e.contains("speed_ref"), "{e}");
    }

    #[test]
    fn an_output_interval_not_a_multiple_of_the_step_is_refused() {
        let bad = OK.replace("stop_time = 1.0", "stop_time = 1.0\noutput_interval = 1.5e-4");
        let e = Scenario::parse(&bad, "t.toml").unwrap_err().to_string();
        assert!(e.contains("output_interval") && e.contains(":4:"), "{e}");
    }

    fn golden(id: &str) -> ModelDescription {
        let text =
            std::fs::read_to_string(format!("{}/../../modelDescription/{id}.xml", env!("CARGO_MANIFEST_DIR"))).unwrap();
        ModelDescription::parse(&text).unwrap()
    }

    fn check(text: &str) -> Result<(), ScenarioError> {
        let (c, p) = (golden("CsiFocController"), golden("CsiPmsmPlant"));
        Scenario::parse(text, "t.toml")?.check_models(&[("controller", &c), ("plant", &p)])
    }

    #[test]
    fn the_shipped_test_scenario_passes_the_model_check() {
        check(OK).unwrap();
    }

    #[test]
    fn a_misspelt_parameter_fails_with_its_line_and_the_closest_name() {
        let e = check(&OK.replace("k_pump = 0.0165", "k_pum = 0.0165")).unwrap_err().to_string();
        assert!(e.starts_with("t.toml:8: `plant.k_pum`:"), "{e}");
        assert!(e.contains("did you mean `k_pump`?"), "{e}");
    }

    #[test]
    fn the_second_of_two_events_on_one_variable_is_reported_at_its_own_line() {
        let two = OK.replace(
            "value = 600\n",
            "value = 600\n[[events]]\ntime = 0.6\nset = \"controller.speed_ref\"\nvalue = 1e9\n",
        );
        let e = check(&two).unwrap_err().to_string();
        assert!(e.starts_with("t.toml:16:") && e.contains("outside the range"), "{e}");
    }

    #[test]
    fn values_of_the_wrong_type_are_refused_naming_the_type() {
        let e = check(&OK.replace("\"controller.transition\" = 1", "\"controller.transition\" = 0.5"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.toml:14:") && e.contains("Integer"), "{e}");
        let e = check(&OK.replace("k_pump = 0.0165", "k_pump = true")).unwrap_err().to_string();
        assert!(e.contains("Real"), "{e}");
    }

    #[test]
    fn closest_name_finds_typos_and_case_but_not_unrelated_names() {
        let names = ["speed_ref", "R_c", "k_pump", "transition"];
        assert_eq!(closest_name("speed_rf", names), Some("speed_ref"));
        assert_eq!(closest_name("r_c", names), Some("R_c"));
        assert_eq!(closest_name("Rc", names), Some("R_c"));
        assert_eq!(closest_name("frobnicate", names), None);
    }

    #[test]
    fn names_that_are_not_plain_folder_names_are_refused() {
        for bad in ["../x", "a/b", "..", ".hidden", "", "a\\b", "C:x"] {
            let e = Scenario::parse(&OK.replace("name = \"t\"", &format!("name = {bad:?}")), "t.toml").unwrap_err();
            assert!(e.to_string().starts_with("t.toml:2: `name`:"), "{bad}: {e}");
        }
        let e = Scenario::parse(&OK.replace("[variants.baseline]", "[variants.\"../b\"]"), "t.toml").unwrap_err();
        assert!(e.to_string().contains("t.toml:13:"), "{e}");
    }

    #[test]
    fn an_override_replaces_the_value_in_every_run_and_names_the_option_when_wrong() {
        let mut s = Scenario::parse(OK, "t.toml").unwrap();
        s.set_override("controller.transition=0").unwrap();
        s.set_override("plant.k_pump = 0.02").unwrap();
        for run in [None, Some("baseline")] {
            let c = s.config(run, vec![], vec![]);
            assert!(c.start_values.iter().any(|(r, v)| r.variable == "transition" && *v == Value::Integer(0)));
            assert!(c.start_values.iter().any(|(r, v)| r.variable == "k_pump" && *v == Value::Real(0.02)));
        }
        let e = s.set_override("plant.k_pump").unwrap_err().to_string();
        assert!(e.starts_with("option `--set plant.k_pump`:"), "{e}");
        let e = s.set_override("plnt.k_pump=1").unwrap_err().to_string();
        assert!(e.contains("did you mean `plant`?"), "{e}");
        let e = s.set_override("plant.k_pump=much").unwrap_err().to_string();
        assert!(e.contains("not a value"), "{e}");
    }
}
