//! What a scenario runs: its FMU files in stepping order, the names of its runs, and the
//! co-simulation configuration of each ([`Scenario::config`], a [`CoSimConfig`]).
//!
//! Owns: the translation of a checked scenario into runs (start values, variants, the
//! events' timed sets, the recording). Must not touch: any check (a scenario comes here
//! checked, by `parse` and `model_check`) nor the stepping itself (`crate::cosim`).

use std::path::{Path, PathBuf};

use super::format::Scenario;
use super::value::ScalarValue;
use crate::cosim::{Algorithm, CoSimConfig, Connection, TimedSet, Value, VarRef, connect_by_name};
use crate::fmu::Fmu;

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

    /// The connections of a run: `[[connections]]`, or without it every output to the
    /// input of the same name ([`connect_by_name`]) among `instances`.
    pub fn connections(&self, instances: &[(String, &Fmu)]) -> Vec<Connection> {
        let Some(given) = &self.connections else {
            return connect_by_name(instances);
        };
        given
            .iter()
            .map(|c| Connection {
                from: VarRef::parse(&c.from).expect("checked"),
                to: VarRef::parse(&c.to).expect("checked"),
                factor: c.factor.unwrap_or(1.0),
                offset: c.offset.unwrap_or(0.0),
            })
            .collect()
    }

    /// The names of the runs: "method" then every variant.
    pub fn run_names(&self) -> Vec<String> {
        std::iter::once("method".to_string()).chain(self.variants.keys().cloned()).collect()
    }

    /// The co-simulation configuration of one run (`variant` = None: the main run).
    pub fn config(&self, variant: Option<&str>, record: Vec<VarRef>, connections: Vec<Connection>) -> CoSimConfig {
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
            // Jacobi reads a row before the steps, where every instance is at the same time
            record_after: match self.algorithm {
                Algorithm::GaussSeidel => self.record_after.clone().or_else(|| self.fmus.keys().next().cloned()),
                Algorithm::Jacobi => None,
            },
            algorithm: self.algorithm,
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
