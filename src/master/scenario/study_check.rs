//! The checks of a scenario's `[study]` table ([`super::study_table`]): the rules that need
//! no FMU ([`Scenario::study`], which `parse` calls) and those against the modelDescriptions
//! ([`Scenario::check_study`], which `model_check` calls), each message with file:line and
//! the key.
//!
//! Owns: the typed, checked [`Study`] of a scenario and the nominal value of a varied
//! variable. Must not touch: the draws (`study_draws`) nor the rules of the rest of the file
//! (`parse`, `model_check`).

use super::error::{ScenarioError, closest_name, with_suggestion};
use super::format::Scenario;
use super::study_table::{
    Bound, BoundTable, Criterion, Distribution, FINAL_SPEED_ERROR, MAX_RUNS, METRICS, Quantity, Study, Vary,
    controller_and_plant,
};
use super::value::ScalarValue;
use crate::cosim::VarRef;
use crate::fmu::{ModelDescription, ScalarType};

impl Scenario {
    /// The scenario's study, typed and checked as far as it can be without FMUs; `None`
    /// without a `[study]` table.
    pub fn study(&self) -> Result<Option<Study>, ScenarioError> {
        let Some(t) = &self.study else { return Ok(None) };
        let bad = |path: &str, key: &str, m: String| Err(self.invalid(&format!("study.{path}"), key, m));
        if !(1..=MAX_RUNS).contains(&t.runs) {
            return bad("runs", "runs", format!("{} runs: a study needs 1 to {MAX_RUNS} runs", t.runs));
        }
        if t.seed < 0 {
            return bad("seed", "seed", format!("{} must be a whole number >= 0", t.seed));
        }
        if t.worst < 0 {
            return bad("worst", "worst", format!("{} must be a whole number >= 0", t.worst));
        }
        if !self.variants.is_empty() {
            let first = self.variants.keys().next().cloned().unwrap_or_default();
            return Err(self.invalid(
                &format!("variants.{first}"),
                "variants",
                "a study varies the scenario's main run; a study scenario may not have [variants] (put the \
                 variant's values in [parameters] of a scenario of its own)"
                    .into(),
            ));
        }
        let Some(rank_by) = Quantity::parse(&t.rank_by) else {
            return bad("rank_by", "rank_by", self.unknown_quantity(&t.rank_by));
        };
        let mut vary = Vec::new();
        for (key, v) in &t.vary {
            let path = format!("vary.{key}");
            let Some(r) = VarRef::parse(key) else {
                return bad(&path, key, format!("`{key}` must be written \"instance.variable\", e.g. \"plant.R_c\""));
            };
            if !self.fmus.contains_key(&r.instance) {
                return Err(self.unknown_instance(&format!("study.{path}"), key, &r.instance));
            }
            let distribution: Distribution = v.clone().try_into().map_err(|e: toml::de::Error| {
                self.invalid(&format!("study.{path}"), key, with_suggestion(e.message()))
            })?;
            if let Some(m) = distribution.problem() {
                return bad(&path, key, m);
            }
            vary.push(Vary { key: r, distribution });
        }
        let mut pass = Vec::new();
        for (key, v) in &t.pass {
            let path = format!("pass.{key}");
            let Some(quantity) = Quantity::parse(key) else {
                return bad(&path, key, self.unknown_quantity(key));
            };
            if let Quantity::Final(r) = &quantity
                && !self.fmus.contains_key(&r.instance)
            {
                return Err(self.unknown_instance(&format!("study.{path}"), key, &r.instance));
            }
            let b: BoundTable = v.clone().try_into().map_err(|e: toml::de::Error| {
                self.invalid(
                    &format!("study.{path}"),
                    key,
                    format!("{}; write {key} = {{ max = x }}, {{ min = x }} or {{ equals = x }}", e.message()),
                )
            })?;
            let bounds: Vec<Bound> = [b.max.map(Bound::Max), b.min.map(Bound::Min), b.equals.map(Bound::Equals)]
                .into_iter()
                .flatten()
                .collect();
            if bounds.is_empty() {
                return bad(
                    &path,
                    key,
                    format!("give a bound: {key} = {{ max = x }}, {{ min = x }} or {{ equals = x }}"),
                );
            }
            if let Some(x) = bounds
                .iter()
                .map(|b| match *b {
                    Bound::Max(x) | Bound::Min(x) | Bound::Equals(x) => x,
                })
                .find(|x| !x.is_finite())
            {
                return bad(&path, key, format!("the bound {x} must be a finite number"));
            }
            pass.push(Criterion { quantity, bounds });
        }
        let uses_metrics =
            matches!(rank_by, Quantity::Metric(_)) || pass.iter().any(|c| matches!(c.quantity, Quantity::Metric(_)));
        if uses_metrics && self.metrics.is_none() {
            let path = pass
                .iter()
                .find(|c| matches!(c.quantity, Quantity::Metric(_)))
                .map_or("rank_by".to_string(), |c| format!("pass.{}", c.quantity.name()));
            return bad(
                &path,
                &path.replace("pass.", ""),
                "the startup figures need a [metrics] table (n_ref = the startup's speed in rpm)".into(),
            );
        }
        Ok(Some(Study { runs: t.runs as usize, seed: t.seed as u64, worst: t.worst as usize, rank_by, vary, pass }))
    }

    fn unknown_quantity(&self, name: &str) -> String {
        let mut known: Vec<&str> = METRICS.to_vec();
        known.push(FINAL_SPEED_ERROR);
        let hint =
            closest_name(name, known.iter().copied()).map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default();
        format!(
            "`{name}` is not a quantity a study can judge{hint}: use a startup figure ({}), {FINAL_SPEED_ERROR} or \
             \"final.instance.output\"",
            METRICS.join(", ")
        )
    }

    /// The study's checks against the modelDescriptions: every varied variable exists, may
    /// be given a start value and fits its distribution (a Real for the continuous ones;
    /// relative needs a nominal value); every `final.` criterion names an output; the
    /// startup figures and `final_speed_error` need a controller and a plant. Called by
    /// [`Scenario::check_models`].
    pub(super) fn check_study(&self, models: &[(&str, &ModelDescription)]) -> Result<(), ScenarioError> {
        let Some(study) = self.study()? else { return Ok(()) };
        let model_of = |inst: &str| models.iter().find(|(n, _)| *n == inst).map(|(_, m)| *m);
        for v in &study.vary {
            let key = v.key.to_string();
            let path = format!("study.vary.{key}");
            let (md, var) = self.lookup(&path, &v.key, model_of(&v.key.instance), false)?;
            if !var.settable_at_start() {
                return Err(self.not_settable(&path, &v.key, md, var, false));
            }
            if let Distribution::IntegerUniform { low, high } = v.distribution {
                if var.ty != ScalarType::Integer {
                    let ty = format!("{:?}", var.ty);
                    return Err(self.invalid(
                        &path,
                        &key,
                        format!("`{}` is {ty}: integer_uniform draws Integer variables only", v.key.variable),
                    ));
                }
                for x in [low, high] {
                    self.check_value(&path, &v.key, var, &ScalarValue::Int(x))?;
                }
                continue;
            }
            let continuous = !matches!(v.distribution, Distribution::Choice { .. });
            if var.ty != ScalarType::Real && (continuous || v.distribution.relative()) {
                let ty = format!("{:?}", var.ty);
                return Err(self.invalid(
                    &path,
                    &key,
                    format!(
                        "`{}` is {} {ty}: vary it with distribution = \"choice\" and values of its type (not \
                         relative)",
                        v.key.variable,
                        if ty.starts_with('I') { "an" } else { "a" }
                    ),
                ));
            }
            if let Distribution::Choice { values, relative: false, .. } = &v.distribution {
                for x in values {
                    self.check_value(&path, &v.key, var, x)?;
                }
            }
            if v.distribution.relative() {
                let nominal = self.nominal(&v.key, var);
                if !nominal.is_some_and(|n| n.is_finite() && n != 0.0) {
                    return Err(self.invalid(
                        &path,
                        &key,
                        format!(
                            "relative = true multiplies the nominal value, but `{}` has {}; give absolute numbers",
                            v.key.variable,
                            nominal.map_or("none".to_string(), |n| format!("the nominal value {n}"))
                        ),
                    ));
                }
            }
        }
        for c in &study.pass {
            let path = format!("study.pass.{}", c.quantity.name());
            if let Quantity::Final(r) = &c.quantity {
                let (md, var) = self.lookup(&path, r, model_of(&r.instance), false)?;
                if var.causality != "output" {
                    return Err(self.invalid(
                        &path,
                        &c.quantity.name(),
                        format!(
                            "`{}` has causality \"{}\" in {}: a run's final values are read of outputs only",
                            r.variable, var.causality, md.model_name
                        ),
                    ));
                }
            }
        }
        let needs_pair = std::iter::once(&study.rank_by)
            .chain(study.pass.iter().map(|c| &c.quantity))
            .find(|q| matches!(q, Quantity::Metric(_) | Quantity::FinalSpeedError));
        if let Some(q) = needs_pair
            && controller_and_plant(models).is_none()
        {
            let path =
                if *q == study.rank_by { "study.rank_by".to_string() } else { format!("study.pass.{}", q.name()) };
            return Err(self.invalid(
                &path,
                &q.name(),
                "the startup figures and final_speed_error need a controller (with theta_ctrl and speed_ref) and a \
                 plant (with theta_e and speed) among the FMUs; judge other FMUs by \"final.instance.output\""
                    .into(),
            ));
        }
        Ok(())
    }

    /// The value a run starts `r` with unless the study draws it: the scenario's start value,
    /// else the modelDescription's.
    pub(super) fn nominal(&self, r: &VarRef, var: &crate::fmu::Variable) -> Option<f64> {
        match self.parameters.get(&r.instance).and_then(|m| m.get(&r.variable)) {
            Some(v) => Some(v.as_f64()),
            None => var.start.as_deref()?.parse().ok(),
        }
    }
}
