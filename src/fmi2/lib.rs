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

pub mod abi;
pub mod description;
pub mod instance;
pub mod model;
pub mod state;
pub mod text;
pub mod units;
pub mod vars;

pub use instance::{Instance, LogSink, Phase, Status};
pub use model::{DefaultExperiment, LogCategory, MAX_STEP_COST, Model, ModelInfo, StepLog};
pub use vars::{Causality, Initial, Values, VarDecl, VarType, Variability};
