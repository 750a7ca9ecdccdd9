//! The scenario file as written: [`Scenario`], its [`Event`]s (a ramp expanded into its
//! sets) and [`MetricsSpec`], what the scenario keeps of its source, and the constructors of
//! the errors that name where a key was written ([`Scenario::invalid`],
//! [`Scenario::unknown_instance`]).
//!
//! Owns: the types serde reads a file into and writes back ([`Scenario::to_toml`]), the
//! scenario's origin and key locations. Must not touch: the rules (`parse`,
//! `variable_check`, `model_check`, `study_check`) nor the runs (`run_config`,
//! `study_draws`): it knows only `value`, `error`, `source` and the `[study]` table as
//! written ([`study_table::StudyTable`]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::error::{Location, ScenarioError, closest_name};
use super::source::Source;
use super::study_table;
use super::value::ScalarValue;
use crate::cosim::Algorithm;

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
    pub(super) fn sets(&self) -> Vec<(f64, ScalarValue)> {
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

    pub(super) fn is_ramp(&self) -> bool {
        self.until.is_some() || self.from.is_some() || self.every.is_some()
    }
}

/// One connection of `[[connections]]`: `to = factor · from + offset`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ConnectionSpec {
    /// The output, `instance.variable`.
    pub from: String,
    /// The input, `instance.variable`.
    pub to: String,
    /// Factor of a linear transformation (Real only; default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factor: Option<f64>,
    /// Offset of a linear transformation (Real only; default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
}

fn is_default<T: Default + PartialEq>(x: &T) -> bool {
    *x == T::default()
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
    /// Gauss–Seidel in the order of `[fmus]` (default) or Jacobi.
    #[serde(default, skip_serializing_if = "is_default")]
    pub algorithm: Algorithm,
    /// Instance name → parameter/start-value overrides.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub parameters: BTreeMap<String, BTreeMap<String, ScalarValue>>,
    /// Timed input changes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<Event>,
    /// Explicit connections (`connections = []`: none); without the key every output is
    /// connected to the input of the same name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub connections: Option<Vec<ConnectionSpec>>,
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
    pub(super) source: Source,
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

impl Scenario {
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
}
