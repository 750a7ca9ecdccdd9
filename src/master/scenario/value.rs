//! A scenario's scalar values ([`ScalarValue`]): a number or a boolean as the TOML file or
//! `--set` writes it.
//!
//! Owns: the value type, its reading from command-line text and its display. Must not touch:
//! any other module of the scenario (it is the first in their order, see [`super`]) nor the
//! FMI values of a run (`run_config` translates them into [`crate::cosim::Value`]).

use serde::{Deserialize, Serialize};

/// A TOML scalar.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum ScalarValue {
    /// true/false
    Bool(bool),
    /// an integer
    Int(i64),
    /// a float
    Float(f64),
}

impl ScalarValue {
    /// As f64.
    pub fn as_f64(&self) -> f64 {
        match *self {
            ScalarValue::Bool(b) => f64::from(u8::from(b)),
            ScalarValue::Int(i) => i as f64,
            ScalarValue::Float(x) => x,
        }
    }

    /// Parse a value as written on the command line: `true`, `false`, an integer or a
    /// finite number.
    pub fn parse(text: &str) -> Option<ScalarValue> {
        let t = text.trim();
        match t {
            "true" => Some(ScalarValue::Bool(true)),
            "false" => Some(ScalarValue::Bool(false)),
            _ => t
                .parse::<i64>()
                .map(ScalarValue::Int)
                .ok()
                .or_else(|| t.parse::<f64>().ok().filter(|x| x.is_finite()).map(ScalarValue::Float)),
        }
    }
}

impl std::fmt::Display for ScalarValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScalarValue::Bool(b) => write!(f, "{b}"),
            ScalarValue::Int(i) => write!(f, "{i}"),
            ScalarValue::Float(x) => write!(f, "{x}"),
        }
    }
}
