//! A generic FMI 3.0 Co-Simulation export layer that knows nothing of motors, beside the
//! FMI 2.0 one (`csifoc-fmi2`) and on the same model interface (`csifoc-fmi-model`).
//!
//! A model implements [`Model`] and declares its variables once with
//! [`variables!`](crate::variables); from that one table this layer generates the FMI 3.0
//! modelDescription.xml and its instantiation token ([`description`]), dispatches value
//! references, checks the FMI 3.0 calling sequence and every argument ([`instance`]), saves
//! and serializes FMU states (the format of [`state`], shared with 2.0), and exports the C
//! entry points ([`abi`], [`export_fmi3!`](crate::export_fmi3)).
//!
//! Owns: everything that is FMI 3.0 only. Must not know any model, and must not depend on
//! the FMI 2.0 layer (an FMI 3.0 FMU compiles none of it).

pub mod abi;
pub mod description;
pub mod instance;

pub use csifoc_fmi_model::{
    Causality, DefaultExperiment, Initial, LogCategory, MAX_STEP_COST, Model, ModelInfo, StepLog, Values, VarDecl,
    VarType, Variability,
};
pub use csifoc_fmi_model::{model, state, text, units, variables, vars};
pub use instance::{Instance, LogSink, Phase, Status};

/// The FMI 3.0 type name of a variable's base type (`Float64`, `Int32`, `Boolean`).
pub fn type_name(ty: VarType) -> &'static str {
    match ty {
        VarType::Real => "Float64",
        VarType::Integer => "Int32",
        VarType::Boolean => "Boolean",
    }
}

/// `fmi3True` / `fmi3False`, for log lines.
pub fn boolean_text(b: bool) -> &'static str {
    if b { "fmi3True" } else { "fmi3False" }
}
