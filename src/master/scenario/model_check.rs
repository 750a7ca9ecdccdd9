//! A scenario against the FMUs' modelDescriptions ([`Scenario::check`],
//! [`Scenario::check_fmus`], [`Scenario::check_models`]: every name, where it is set and
//! every value), and reading those modelDescriptions from the archives
//! ([`Scenario::read_models`]).
//!
//! Owns: step 2 of the module documentation of [`super`]: which keys are checked how.
//! Must not touch: the rules that need no FMU (`parse`) nor load an FMU's binary (nothing
//! is instantiated: the modelDescription is read from the archive).

use std::path::Path;

use super::error::ScenarioError;
use super::format::Scenario;
use super::value::ScalarValue;
use crate::cosim::VarRef;
use crate::fmu::{self, Fmu, ModelDescription, ScalarType, Variable};

impl Scenario {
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
        for (i, c) in self.connections.iter().flatten().enumerate() {
            let mut ends = Vec::new();
            for (key, name, causality) in [("from", &c.from, "output"), ("to", &c.to, "input")] {
                let path = format!("connections[{i}].{key}");
                let r =
                    VarRef::parse(name).ok_or_else(|| self.invalid(&path, name, "write instance.variable".into()))?;
                let (md, v) = lookup(&path, &r, key == "to")?;
                if v.causality != causality {
                    return Err(self.invalid(
                        &path,
                        name,
                        format!(
                            "`{}` of {} is a {} (causality), not an {causality}: a connection runs from an output to \
                             an input",
                            r.variable, md.model_name, v.causality
                        ),
                    ));
                }
                ends.push(v.ty);
            }
            if ends[0] != ends[1] {
                return Err(self.invalid(
                    &format!("connections[{i}].to"),
                    &c.to,
                    format!(
                        "`{}` is {:?} and `{}` is {:?}: connect variables of the same type",
                        c.from, ends[0], c.to, ends[1]
                    ),
                ));
            }
            if ends[0] != ScalarType::Real && (c.factor.is_some() || c.offset.is_some()) {
                return Err(self.invalid(
                    &format!("connections[{i}].factor"),
                    &c.to,
                    "factor and offset transform Real values only".into(),
                ));
            }
        }
        self.check_study(models)
    }
}
