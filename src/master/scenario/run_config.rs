//! What a scenario runs: its FMU files in stepping order, the names of its runs, and the
//! co-simulation configuration of each ([`Scenario::config`], a [`CoSimConfig`]).
//!
//! Owns: the translation of a checked scenario into runs (start values, variants, the
//! events' timed sets, the recording). Must not touch: any check (a scenario comes here
//! checked, by `parse` and `model_check`) nor the stepping itself (`crate::cosim`).

use std::path::{Path, PathBuf};

use super::format::Scenario;
use super::value::ScalarValue;
use crate::cosim::{CoSimConfig, TimedSet, Value, VarRef};

impl Scenario {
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
