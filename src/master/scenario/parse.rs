//! Reading a scenario file: [`Scenario::parse`] and [`Scenario::load`] with the rules that
//! need no FMU (syntax, unknown keys, types, the time grid, ramps, plain folder names, that
//! every instance named is in `[fmus]`, and the `[study]` table's own rules), and the
//! command-line overrides ([`Scenario::set_override`]).
//!
//! Owns: step 1 of the module documentation of [`super`] and the `--set` syntax. Must not
//! touch: the modelDescriptions (`model_check`) nor the runs (`run_config`).

use std::collections::BTreeMap;
use std::path::Path;

use super::error::{Location, ScenarioError, with_suggestion};
use super::format::Scenario;
use super::source::{Source, key_lines, line_at};
use super::value::ScalarValue;
use crate::cosim::{Algorithm, VarRef};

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

    /// A scenario made in code (from an SSP package, [`crate::ssp::read`]): the keys of a
    /// file in `table`, under the same rules; messages name `origin` without a line.
    pub fn from_table(table: toml::Table, origin: &str) -> Result<Scenario, ScenarioError> {
        let mut s: Scenario =
            toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| ScenarioError::Syntax {
                at: Box::new(Location::File { file: origin.into(), line: None }),
                message: with_suggestion(e.message()),
            })?;
        s.source = Source { origin: origin.into(), at: BTreeMap::new() };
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
        if self.algorithm == Algorithm::Jacobi && self.record_after.is_some() {
            return Err(self.invalid(
                "record_after",
                "record_after",
                "with algorithm = \"jacobi\" every trace row is read before the steps, where every instance is at \
                 the same time: remove record_after"
                    .into(),
            ));
        }
        let mut inputs = std::collections::BTreeSet::new();
        for (i, c) in self.connections.iter().flatten().enumerate() {
            check_ref(&format!("connections[{i}].from"), &c.from)?;
            check_ref(&format!("connections[{i}].to"), &c.to)?;
            if !inputs.insert(c.to.as_str()) {
                return Err(self.invalid(
                    &format!("connections[{i}].to"),
                    &c.to,
                    format!("`{}` is connected twice: an input takes one output", c.to),
                ));
            }
            for (key, x) in [("factor", c.factor), ("offset", c.offset)] {
                if let Some(x) = x
                    && !x.is_finite()
                {
                    return Err(self.invalid(
                        &format!("connections[{i}].{key}"),
                        &c.to,
                        format!("{key} = {x} must be a finite number"),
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
}
