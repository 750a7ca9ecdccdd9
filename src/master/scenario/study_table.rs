//! The `[study]` table of a scenario: a Monte Carlo study of its main run — how many runs,
//! the seed, the parameters to vary with their distributions, the pass criteria and how
//! many of the worst runs to keep — its checks, and the draws.
//!
//! Owns: the table's format ([`StudyTable`], [`Distribution`], [`Criterion`]), its checks
//! and their messages (file:line and the key, as every scenario message: the rules that
//! need no FMU in [`Scenario::parse`], the rest in [`Scenario::check_models`]), and the
//! draws ([`Scenario::study_draws`]): every run's values, drawn up front from the seed, the
//! same on every platform and whatever runs them. Must not run anything: `study::monte_carlo`
//! runs the draws and judges them.
//!
//! # Keys
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `runs` | integer, **required** | — | number of runs, 1 … 1 000 000 |
//! | `seed` | integer | `0` | seed of the draws (≥ 0); run `k` draws from its own stream `k` of ChaCha8 seeded with it |
//! | `worst` | integer | `5` | the k worst runs written as ordinary scenario files to `worst/` |
//! | `rank_by` | string | `"dn_t23"` | what orders the worst runs after the failures: a quantity (below) |
//! | `[study.vary]` | table | none | `"instance.variable" = { distribution = ..., ... }`: the parameters (or input start values) to vary, in this order |
//! | `[study.pass]` | table | none | `quantity = { max = x }`, `{ min = x }` or `{ equals = x }` (one or more): a run passes when every criterion holds |
//!
//! Distributions (`relative = true`: every number is a factor of the nominal value — the
//! scenario's start value, else the modelDescription's — and the drawn factor multiplies it):
//!
//! | `distribution` | keys | draws |
//! |---|---|---|
//! | `"uniform"` | `low`, `high` (low < high) | uniformly in [low, high) |
//! | `"normal"` | `sd` (≥ 0), `mean` (default: the nominal value; 1 when relative) | mean + sd · N(0, 1) |
//! | `"log_uniform"` | `low`, `high` (0 < low < high) | exp of uniform in [ln low, ln high) |
//! | `"choice"` | `values` (non-empty), `weights` (optional, ≥ 0, one per value) | one of the values |
//! | `"integer_uniform"` | `low`, `high` (integers, low ≤ high; Integer variables only, never relative) | uniformly one of low … high, both included (e.g. a noise seed per run) |
//!
//! Quantities of the pass criteria: the startup figures of `[metrics]` (`dn_t12`, `dn_t23`,
//! `dn_switch`, `di_osc`, `t_conv`, `angle_err_deg`), `final_speed_error` (|n − n_ref| at the
//! end of the run, rpm) and `"final.instance.output"` (an output's value at the end). A
//! quantity a run has no value for (t_conv when the angle never converges) fails it.
//!
//! ```toml
//! [study]
//! runs = 1000
//! seed = 2026
//! [study.vary]
//! "plant.R_c" = { distribution = "uniform", low = 0.7, high = 1.3, relative = true }
//! "plant.theta0" = { distribution = "uniform", low = -3.141592653589793, high = 3.141592653589793 }
//! [study.pass]
//! "final.controller.mode" = { equals = 6 }
//! dn_t23 = { max = 11.0 }
//! ```

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, Normal, weighted::WeightedIndex};
use serde::Deserialize;

use super::{ScalarValue, Scenario, ScenarioError, closest_name};
use crate::cosim::VarRef;
use crate::fmu::{ModelDescription, ScalarType};

/// Most runs a study may ask for.
pub const MAX_RUNS: i64 = 1_000_000;

/// The startup figures a criterion or `rank_by` may name (`[metrics]`, docs/metrics.md).
pub const METRICS: [&str; 6] = ["dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err_deg"];

/// |n − n_ref| at the end of the run [rpm].
pub const FINAL_SPEED_ERROR: &str = "final_speed_error";

fn default_worst() -> i64 {
    5
}
fn default_rank_by() -> String {
    "dn_t23".into()
}

/// The `[study]` table as written.
#[derive(Clone, Debug, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct StudyTable {
    /// Number of runs.
    pub runs: i64,
    /// Seed of the draws.
    #[serde(default)]
    pub seed: i64,
    /// How many of the worst runs to write to `worst/`.
    #[serde(default = "default_worst")]
    pub worst: i64,
    /// What ranks the worst runs after the failures.
    #[serde(default = "default_rank_by")]
    pub rank_by: String,
    /// `instance.variable` → distribution, in table order (checked and typed by
    /// [`Scenario::study`]).
    #[serde(default)]
    pub vary: toml::Table,
    /// quantity → bound (checked and typed by [`Scenario::study`]).
    #[serde(default)]
    pub pass: toml::Table,
}

/// A distribution of one varied variable.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "distribution", rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    /// Uniform in [low, high).
    Uniform {
        /// Lower end.
        low: f64,
        /// Upper end (excluded).
        high: f64,
        /// The numbers are factors of the nominal value.
        #[serde(default)]
        relative: bool,
    },
    /// mean + sd · N(0, 1).
    Normal {
        /// Mean (default: the nominal value, or 1 when relative).
        #[serde(default)]
        mean: Option<f64>,
        /// Standard deviation (≥ 0).
        sd: f64,
        /// The numbers are factors of the nominal value.
        #[serde(default)]
        relative: bool,
    },
    /// exp(uniform in [ln low, ln high)).
    LogUniform {
        /// Lower end (> 0).
        low: f64,
        /// Upper end (excluded).
        high: f64,
        /// The numbers are factors of the nominal value.
        #[serde(default)]
        relative: bool,
    },
    /// One of `values`, with `weights` (default: equal).
    Choice {
        /// The values.
        values: Vec<ScalarValue>,
        /// Their weights.
        #[serde(default)]
        weights: Option<Vec<f64>>,
        /// The values are factors of the nominal value.
        #[serde(default)]
        relative: bool,
    },
    /// An integer uniformly in low ..= high.
    IntegerUniform {
        /// Smallest value.
        low: i64,
        /// Largest value (included).
        high: i64,
    },
}

impl Distribution {
    /// The numbers are factors of the nominal value.
    pub fn relative(&self) -> bool {
        match *self {
            Distribution::Uniform { relative, .. }
            | Distribution::Normal { relative, .. }
            | Distribution::LogUniform { relative, .. }
            | Distribution::Choice { relative, .. } => relative,
            Distribution::IntegerUniform { .. } => false,
        }
    }

    /// Log-uniform (a figure plots it on a logarithmic axis).
    pub fn is_log(&self) -> bool {
        matches!(self, Distribution::LogUniform { .. })
    }

    /// What is wrong with its numbers, if anything (needs no FMU).
    fn problem(&self) -> Option<String> {
        let finite = |xs: &[f64]| xs.iter().all(|x| x.is_finite());
        match self {
            Distribution::Uniform { low, high, .. } => {
                if !finite(&[*low, *high]) || low >= high {
                    return Some(format!("uniform: low = {low} must be below high = {high} (both finite)"));
                }
            }
            Distribution::Normal { mean, sd, .. } => {
                if !sd.is_finite() || *sd < 0.0 {
                    return Some(format!("normal: the spread sd = {sd} must be a finite number >= 0"));
                }
                if mean.is_some_and(|m| !m.is_finite()) {
                    return Some("normal: mean must be a finite number".into());
                }
            }
            Distribution::LogUniform { low, high, .. } => {
                if !finite(&[*low, *high]) || *low <= 0.0 || low >= high {
                    return Some(format!("log_uniform: needs 0 < low < high, not low = {low}, high = {high}"));
                }
            }
            Distribution::Choice { values, weights, .. } => {
                if values.is_empty() {
                    return Some("choice: give at least one value in `values`".into());
                }
                if let Some(w) = weights {
                    if w.len() != values.len() {
                        return Some(format!(
                            "choice: {} weights for {} values; give one weight per value",
                            w.len(),
                            values.len()
                        ));
                    }
                    if !finite(w) || w.iter().any(|x| *x < 0.0) || w.iter().sum::<f64>() <= 0.0 {
                        return Some("choice: weights must be finite, >= 0 and not all 0".into());
                    }
                }
            }
            Distribution::IntegerUniform { low, high } => {
                if low > high {
                    return Some(format!("integer_uniform: low = {low} must not be above high = {high}"));
                }
            }
        }
        None
    }

    /// Draw one value (the factor, when relative) from `rng`.
    fn draw(&self, rng: &mut ChaCha8Rng, nominal: f64) -> ScalarValue {
        let scale = |x: f64| if self.relative() { nominal * x } else { x };
        match self {
            Distribution::Uniform { low, high, .. } => ScalarValue::Float(scale(rng.random_range(*low..*high))),
            Distribution::Normal { mean, sd, relative } => {
                let m = mean.unwrap_or(if *relative { 1.0 } else { nominal });
                let z: f64 = Normal::new(0.0, 1.0).expect("unit normal").sample(rng);
                ScalarValue::Float(scale(m + sd * z))
            }
            Distribution::LogUniform { low, high, .. } => {
                ScalarValue::Float(scale(rng.random_range(low.ln()..high.ln()).exp()))
            }
            Distribution::Choice { values, weights, .. } => {
                let k = match weights {
                    Some(w) => WeightedIndex::new(w).expect("checked weights").sample(rng),
                    None => rng.random_range(0..values.len()),
                };
                match &values[k] {
                    v @ (ScalarValue::Bool(_) | ScalarValue::Int(_)) if !self.relative() => v.clone(),
                    v => ScalarValue::Float(scale(v.as_f64())),
                }
            }
            Distribution::IntegerUniform { low, high } => ScalarValue::Int(rng.random_range(*low..=*high)),
        }
    }
}

/// One varied variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    /// `instance.variable`.
    pub key: VarRef,
    /// Its distribution.
    pub distribution: Distribution,
}

/// What a criterion bounds.
#[derive(Clone, Debug, PartialEq)]
pub enum Quantity {
    /// A startup figure of `[metrics]` (one of [`METRICS`]).
    Metric(String),
    /// |n − n_ref| at the end [rpm].
    FinalSpeedError,
    /// An output's value at the end.
    Final(VarRef),
}

impl Quantity {
    fn parse(name: &str) -> Option<Quantity> {
        if METRICS.contains(&name) {
            return Some(Quantity::Metric(name.into()));
        }
        if name == FINAL_SPEED_ERROR {
            return Some(Quantity::FinalSpeedError);
        }
        VarRef::parse(name.strip_prefix("final.")?).map(Quantity::Final)
    }

    /// The name as written (`dn_t23`, `final_speed_error`, `final.controller.mode`).
    pub fn name(&self) -> String {
        match self {
            Quantity::Metric(m) => m.clone(),
            Quantity::FinalSpeedError => FINAL_SPEED_ERROR.into(),
            Quantity::Final(r) => format!("final.{r}"),
        }
    }
}

/// The bound of a criterion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// value ≤ x.
    Max(f64),
    /// value ≥ x.
    Min(f64),
    /// value = x.
    Equals(f64),
}

impl Bound {
    /// Whether `v` meets the bound (a value that is not there never does).
    pub fn holds(self, v: Option<f64>) -> bool {
        match (self, v) {
            (_, None) => false,
            (Bound::Max(x), Some(v)) => v <= x,
            (Bound::Min(x), Some(v)) => v >= x,
            (Bound::Equals(x), Some(v)) => v == x,
        }
    }

    /// `<= x`, `>= x`, `= x`.
    pub fn text(self) -> String {
        match self {
            Bound::Max(x) => format!("<= {x}"),
            Bound::Min(x) => format!(">= {x}"),
            Bound::Equals(x) => format!("= {x}"),
        }
    }
}

/// One pass criterion.
#[derive(Clone, Debug, PartialEq)]
pub struct Criterion {
    /// What it bounds.
    pub quantity: Quantity,
    /// The bounds (all must hold).
    pub bounds: Vec<Bound>,
}

impl Criterion {
    /// `dn_t23 <= 11`, `final.controller.mode = 6`.
    pub fn text(&self) -> String {
        let name = self.quantity.name();
        self.bounds.iter().map(|b| format!("{name} {}", b.text())).collect::<Vec<_>>().join(", ")
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoundTable {
    max: Option<f64>,
    min: Option<f64>,
    equals: Option<f64>,
}

/// A checked study.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// Number of runs.
    pub runs: usize,
    /// Seed of the draws.
    pub seed: u64,
    /// How many of the worst runs to keep.
    pub worst: usize,
    /// What ranks the worst runs after the failures.
    pub rank_by: Quantity,
    /// The varied variables, in table order.
    pub vary: Vec<Vary>,
    /// The pass criteria, in table order.
    pub pass: Vec<Criterion>,
}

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
                self.invalid(&format!("study.{path}"), key, super::with_suggestion(e.message()))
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
    fn nominal(&self, r: &VarRef, var: &crate::fmu::Variable) -> Option<f64> {
        match self.parameters.get(&r.instance).and_then(|m| m.get(&r.variable)) {
            Some(v) => Some(v.as_f64()),
            None => var.start.as_deref()?.parse().ok(),
        }
    }

    /// Every run's drawn values, in the order of [`Study::vary`]: run `k` draws from
    /// stream `k` of ChaCha8 seeded with the study's seed, so a run's values depend only on
    /// the seed, its index and the table. Each value is checked against its variable's
    /// range before anything runs (a run that draws out of range fails the study, naming
    /// the run, the value and the line). `runs` overrides `[study] runs`.
    pub fn study_draws(
        &self,
        models: &[(&str, &ModelDescription)],
        runs: Option<usize>,
    ) -> Result<(Study, Vec<Vec<ScalarValue>>), ScenarioError> {
        let Some(mut study) = self.study()? else {
            return Err(self.invalid(
                "",
                "study",
                "the scenario has no [study] table (runs, seed, [study.vary], [study.pass]): see docs/studies.md"
                    .into(),
            ));
        };
        self.check_models(models)?;
        if let Some(n) = runs {
            if n == 0 || n as i64 > MAX_RUNS {
                return Err(self.invalid(
                    "study.runs",
                    "runs",
                    format!("{n} runs: a study needs 1 to {MAX_RUNS} runs"),
                ));
            }
            study.runs = n;
        }
        let model_of = |inst: &str| models.iter().find(|(n, _)| *n == inst).map(|(_, m)| *m);
        let vars: Vec<_> = study
            .vary
            .iter()
            .map(|v| {
                let md = model_of(&v.key.instance).expect("checked");
                let var = md.variables.iter().find(|x| x.name == v.key.variable).expect("checked");
                (var, self.nominal(&v.key, var).unwrap_or(f64::NAN))
            })
            .collect();
        let mut draws = Vec::with_capacity(study.runs);
        for k in 0..study.runs {
            let mut rng = ChaCha8Rng::seed_from_u64(study.seed);
            rng.set_stream(k as u64);
            let mut values = Vec::with_capacity(vars.len());
            for (v, (var, nominal)) in study.vary.iter().zip(&vars) {
                let x = v.distribution.draw(&mut rng, *nominal);
                let path = format!("study.vary.{}", v.key);
                self.check_value(&path, &v.key, var, &x).map_err(|e| match e {
                    ScenarioError::BadValue { at, key, message } => ScenarioError::BadValue {
                        at,
                        key,
                        message: format!(
                            "run {k} of the study draws {x}: {message}; narrow the distribution so that every draw \
                             is within the range"
                        ),
                    },
                    e => e,
                })?;
                values.push(x);
            }
            draws.push(values);
        }
        Ok((study, draws))
    }

    /// The scenario of one run of the study: this one with the drawn `values` (in the
    /// order of `study.vary`) as start values, and without its `[study]` table.
    pub fn study_run(&self, study: &Study, values: &[ScalarValue]) -> Scenario {
        let mut s = self.clone();
        s.study = None;
        for (v, x) in study.vary.iter().zip(values) {
            s.parameters.entry(v.key.instance.clone()).or_default().insert(v.key.variable.clone(), x.clone());
        }
        s
    }
}

/// The instances of the controller (with `theta_ctrl` and `speed_ref`) and of the plant
/// (with `theta_e` and `speed`), when both are there.
pub fn controller_and_plant<'a>(models: &[(&'a str, &ModelDescription)]) -> Option<(&'a str, &'a str)> {
    let has = |md: &ModelDescription, names: [&str; 2]| names.iter().all(|n| md.variables.iter().any(|v| v.name == *n));
    let c = models.iter().find(|(_, m)| has(m, ["theta_ctrl", "speed_ref"]))?.0;
    let p = models.iter().find(|(_, m)| has(m, ["theta_e", "speed"]))?.0;
    Some((c, p))
}
