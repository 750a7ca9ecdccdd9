//! A generic FMI 2.0 Co-Simulation export layer that knows nothing of motors.
//!
//! A model implements [`Model`] and declares its variables once with
//! [`variables!`](crate::variables); from that one table this layer generates the
//! modelDescription.xml ([`description`]), dispatches value references, checks the calling
//! sequence and every argument ([`instance`]), saves and serializes FMU states ([`state`]),
//! and exports the C entry points ([`abi`], [`export_fmi2!`](crate::export_fmi2)).
//! Modelled on the Modelica Reference-FMUs: one set of `fmi2*` functions, the
//! calling-sequence checks in one place, each model only filling in its equations and
//! its variable table.
//!
//! The version-independent half — [`Model`], the variable tables, units, the FMU-state
//! format — lives in `csifoc-fmi-model` (shared with the FMI 3.0 layer `csifoc-fmi3`) and is
//! re-exported here under the same paths (`csifoc_fmi2::model`, `vars`, `state`, `units`,
//! `variables!`). Owns: what is FMI 2.0 only — the GUID and the 2.0 description, the
//! instance state machine, the C ABI.

pub mod abi;
pub mod description;
pub mod instance;
pub mod text;

pub use csifoc_fmi_model::{model, state, units, variables, vars};

pub use csifoc_fmi_model::{Causality, Initial, Values, VarDecl, VarType, Variability};
pub use csifoc_fmi_model::{DefaultExperiment, LogCategory, MAX_STEP_COST, Model, ModelInfo, StepLog};
pub use instance::{Instance, LogSink, Phase, Status};
