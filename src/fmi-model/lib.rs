//! The version-independent half of the FMI export layers: what a model is ([`Model`],
//! [`ModelInfo`]), its one variable table ([`variables!`](crate::variables), [`VarDecl`],
//! [`Values`]), the units it may use ([`units`]), the serialized FMU-state format ([`state`])
//! and the formatting of values in log lines ([`text`]).
//!
//! `csifoc-fmi2` (FMI 2.0) and `csifoc-fmi3` (FMI 3.0) both build on this crate and
//! `csifoc-fmi2` re-exports all of it, so the models and their users name it as before.
//! Owns: nothing of any FMI version — no GUID or instantiation token, no modelDescription, no
//! calling sequence, no C ABI; must not depend on either layer.

#![forbid(unsafe_code)]

pub mod model;
pub mod state;
pub mod text;
pub mod units;
pub mod vars;

pub use model::{DefaultExperiment, LogCategory, MAX_STEP_COST, Model, ModelInfo, StepLog};
pub use vars::{Causality, Initial, Values, VarDecl, VarType, Variability};
