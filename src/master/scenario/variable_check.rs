//! One variable of a scenario against its FMU's modelDescription: that it exists (else the
//! closest name), that it may be set where the scenario sets it, and that a value has its
//! type and lies within its range.
//!
//! Owns: [`Scenario::lookup`], [`Scenario::not_settable`], [`Scenario::check_value`] and the
//! messages they build. Must not touch: which keys of the file are checked (`model_check`,
//! `study_check`) nor the rules that need no FMU (`parse`).

use super::error::{ScenarioError, closest_name};
use super::format::Scenario;
use super::value::ScalarValue;
use crate::cosim::VarRef;
use crate::fmu::{ModelDescription, ScalarType, Variable};

impl Scenario {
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
}
