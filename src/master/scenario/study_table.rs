//! The `[study]` table of a scenario: a Monte Carlo study of its main run — how many runs,
//! the seed, the parameters to vary with their distributions, the pass criteria and how
//! many of the worst runs to keep — as written and as checked, and one draw of each
//! distribution.
//!
//! Owns: the table's format ([`StudyTable`], [`Distribution`], [`Criterion`]; the checked
//! [`Study`]), what each distribution's numbers must be and how it draws one value, and which
//! quantities a criterion may name. Must not touch: the scenario that holds the table (it
//! knows only `value`, see [`super`]) nor run anything: its checks and their messages
//! (file:line and the key, as every scenario message) are in `study_check` — the rules that
//! need no FMU in [`Scenario::parse`](super::Scenario::parse), the rest in
//! [`Scenario::check_models`](super::Scenario::check_models) — and the draws in
//! `study_draws` ([`Scenario::study_draws`](super::Scenario::study_draws)): every run's
//! values, drawn up front from the seed, the same on every platform and whatever runs them;
//! `study::monte_carlo` runs the draws and judges them.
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

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, Normal, weighted::WeightedIndex};
use serde::Deserialize;

use super::value::ScalarValue;
use crate::cosim::VarRef;
use crate::fmu::ModelDescription;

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
    /// [`Scenario::study`](super::Scenario::study)).
    #[serde(default)]
    pub vary: toml::Table,
    /// quantity → bound (checked and typed by [`Scenario::study`](super::Scenario::study)).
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
    pub(super) fn problem(&self) -> Option<String> {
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
    pub(super) fn draw(&self, rng: &mut ChaCha8Rng, nominal: f64) -> ScalarValue {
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
    pub(super) fn parse(name: &str) -> Option<Quantity> {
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
pub(super) struct BoundTable {
    pub(super) max: Option<f64>,
    pub(super) min: Option<f64>,
    pub(super) equals: Option<f64>,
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

/// The instances of the controller (with `theta_ctrl` and `speed_ref`) and of the plant
/// (with `theta_e` and `speed`), when both are there.
pub fn controller_and_plant<'a>(models: &[(&'a str, &ModelDescription)]) -> Option<(&'a str, &'a str)> {
    let has = |md: &ModelDescription, names: [&str; 2]| names.iter().all(|n| md.variables.iter().any(|v| v.name == *n));
    let c = models.iter().find(|(_, m)| has(m, ["theta_ctrl", "speed_ref"]))?.0;
    let p = models.iter().find(|(_, m)| has(m, ["theta_e", "speed"]))?.0;
    Some((c, p))
}
