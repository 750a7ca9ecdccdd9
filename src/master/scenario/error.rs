//! The messages of a scenario: where a value was written ([`Location`]), what is wrong with
//! it ([`ScenarioError`]), and the closest-name suggestions they carry ([`closest_name`],
//! [`with_suggestion`]).
//!
//! Owns: the error type and the wording of every message. Must not touch: the scenario or
//! any other module of it (the constructors that need the scenario's key lines, such as
//! `Scenario::invalid`, are in `format`); it knows only `crate::fmu` (an unreadable FMU's
//! error).

use crate::fmu::FmuError;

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
