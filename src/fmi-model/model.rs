//! The contract between the generic FMI layers (2.0: `csifoc-fmi2`, 3.0: `csifoc-fmi3`) and
//! one model: static facts ([`ModelInfo`]), the variable table, and the equations
//! ([`Model`]).
//!
//! Owns: the [`Model`] trait, [`ModelInfo`], log categories and [`StepLog`]. Must not know
//! any particular model, any FMI version's calling sequence or description, nor anything of
//! the C ABI.

use std::borrow::Cow;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::vars::{Values, VarDecl};

/// Default experiment written to modelDescription.xml (both FMI versions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefaultExperiment {
    /// Start time [s].
    pub start_time: f64,
    /// Stop time [s].
    pub stop_time: f64,
    /// Suggested communication step [s].
    pub step_size: f64,
}

/// Static facts about a model.
#[derive(Clone, Copy, Debug)]
pub struct ModelInfo {
    /// `modelName` and `modelIdentifier` (also the shared library's file name).
    pub model_identifier: &'static str,
    /// One-paragraph description of the model.
    pub description: &'static str,
    /// Model version (changes the GUID).
    pub version: &'static str,
    /// Default experiment.
    pub default_experiment: DefaultExperiment,
    /// Extra documentation (an HTML fragment) for documentation/index.html: what a user
    /// must know beyond the variable table (conventions, codes, how to connect it).
    pub notes_html: fn() -> String,
}

/// A log category an FMU declares in its modelDescription.xml.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogCategory {
    /// Model events: mode changes, guards, limits reached (debug; on with `loggingOn`).
    Events,
    /// Warnings (on by default).
    Warning,
    /// Errors, each with the reason (on by default).
    Error,
    /// Every FMI function call with its arguments (debug; on with `loggingOn`).
    Calls,
}

impl LogCategory {
    /// All categories, in declaration order.
    pub const ALL: [LogCategory; 4] =
        [LogCategory::Events, LogCategory::Warning, LogCategory::Error, LogCategory::Calls];

    /// Category name as declared in modelDescription.xml.
    pub fn name(self) -> &'static str {
        match self {
            LogCategory::Events => "logEvents",
            LogCategory::Warning => "logStatusWarning",
            LogCategory::Error => "logStatusError",
            LogCategory::Calls => "logCalls",
        }
    }

    /// Description written beside the category.
    pub fn description(self) -> &'static str {
        match self {
            LogCategory::Events => "Model events: mode changes, guards that hold a switch back, limits reached",
            LogCategory::Warning => "Warnings (on unless switched off)",
            LogCategory::Error => "Errors with their reason (on unless switched off)",
            LogCategory::Calls => "Every FMI function call with its arguments",
        }
    }

    /// Whether the category is on when the instance was created with `loggingOn`.
    pub fn on_by_default(self, logging_on: bool) -> bool {
        match self {
            LogCategory::Warning | LogCategory::Error => true,
            LogCategory::Events | LogCategory::Calls => logging_on,
        }
    }

    /// Index into per-instance arrays.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// What a model reports while stepping: event lines and warnings for the importer's log.
#[derive(Debug, Default)]
pub struct StepLog {
    /// (category, message) pairs, logged in order after the call.
    pub lines: Vec<(LogCategory, String)>,
}

impl StepLog {
    /// An event line (category `logEvents`).
    pub fn event(&mut self, message: impl Into<String>) {
        self.lines.push((LogCategory::Events, message.into()));
    }

    /// A warning line (category `logStatusWarning`); the call returns `fmi2Warning`.
    pub fn warning(&mut self, message: impl Into<String>) {
        self.lines.push((LogCategory::Warning, message.into()));
    }

    /// Whether a warning was logged.
    pub fn has_warning(&self) -> bool {
        self.lines.iter().any(|(c, _)| *c == LogCategory::Warning)
    }
}

/// Largest work one `fmi2DoStep` call may take, in the model's internal steps
/// ([`Model::step_cost`]): a step that would take more returns `fmi2Discard` at once,
/// without changing the instance (retry with a smaller communication step). At well
/// under a microsecond per internal step this bounds a call to about a second.
pub const MAX_STEP_COST: f64 = 1e6;

/// One model behind the generic FMI Co-Simulation layers (2.0 and 3.0).
///
/// The layer owns the [`Values`] of all variables (start values, what the importer set,
/// the outputs the model wrote) and the calling sequence; the model only reads its
/// parameters and inputs from them and writes its outputs into them.
pub trait Model: Sized + Clone + Send + Serialize + DeserializeOwned + 'static {
    /// Static facts.
    fn info() -> &'static ModelInfo;

    /// The variable table, in value-reference order (declared with `variables!`).
    fn variables() -> &'static [VarDecl];

    /// The GUID of the model's FMI 2.0 modelDescription.xml (`csifoc_fmi2::description::guid`).
    /// The FMUs' models return the constant their build script computed from the same table
    /// and info (`csifoc_fmi2::description::guid_of`), so `fmi2Instantiate` renders nothing;
    /// a model in a test returns `Cow::Owned(csifoc_fmi2::description::guid::<Self>())`.
    fn guid() -> Cow<'static, str>;

    /// The `instantiationToken` of the model's FMI 3.0 modelDescription.xml
    /// (`csifoc_fmi3::description::instantiation_token`), derived like the GUID: the FMUs'
    /// models return the constant their build script computed (`token_of`). The default, an
    /// empty token, is for models that are never exported as FMI 3.0:
    /// `fmi3InstantiateCoSimulation` refuses a model without a token, and says so.
    fn instantiation_token() -> Cow<'static, str> {
        Cow::Borrowed("")
    }

    /// Build the model from the parameter and input values at the end of
    /// initialization. An `Err` names what is wrong and what to do; it becomes
    /// `fmi2Error` with that message.
    fn initialize(values: &Values, start_time: f64, log: &mut StepLog) -> Result<Self, String>;

    /// Write every output into `values` from the model's state.
    fn write_outputs(&self, values: &mut Values);

    /// Advance over `[t, t + h)` with the inputs in `values` (as set before the step).
    /// An `Err` is a failure of the computation (`fmi2Error`).
    fn do_step(&mut self, t: f64, h: f64, values: &Values, log: &mut StepLog) -> Result<(), String>;

    /// The work a step of size `h` from the present state would take, in the model's
    /// internal steps (integration steps, control cycles). `fmi2DoStep` refuses a step
    /// whose cost exceeds [`MAX_STEP_COST`] (or is not a number) with `fmi2Discard`
    /// before calling [`Model::do_step`], so no call runs for ever. `values` are those the
    /// step would run with (a tunable parameter set since the last step included).
    ///
    /// The default counts default communication steps
    /// ([`DefaultExperiment::step_size`]) in `h`: right for a model whose work per step does
    /// not depend on `h`, a coarse bound otherwise — a model with an internal step should
    /// return `ceil(h / internal step)`.
    fn step_cost(&self, h: f64, _values: &Values) -> f64 {
        (h / Self::info().default_experiment.step_size).ceil()
    }

    /// The importer set tunable parameters during the run (in step mode): `values` hold
    /// the new values. The model takes them for its next step, or refuses them with an
    /// `Err` that says what is wrong and what to do — the layer then refuses the set with
    /// `fmi2Error` and restores the old values, and the model must be as before. The
    /// default accepts them (a model that reads its tunable parameters from `values` at
    /// every step needs nothing more).
    fn retune(&mut self, _values: &Values) -> Result<(), String> {
        Ok(())
    }

    /// Check a model restored by `fmi2DeSerializeFMUstate` as strictly as
    /// [`Model::initialize`] checks parameters (the bytes come from outside: a payload
    /// whose checksum was recomputed may hold anything that decodes). An `Err` names what
    /// is wrong; the state is refused with `fmi2Error` and nothing is replaced. `values`
    /// are the variable values restored with it: the generic layer has already checked
    /// them against the table and that [`Model::initialize`] accepts them. A model checks
    /// here its own state and that it agrees with the parameters in `values`; the default
    /// accepts the model.
    fn validate(&self, _values: &Values) -> Result<(), String> {
        Ok(())
    }

    /// Called when the importer tried to set a non-finite value on an input (the set
    /// itself is refused with `fmi2Error` and the value is not stored). A model that
    /// must react (a controller going to a safe state) does so here; the default does
    /// nothing. Returns a line for the log, if any.
    fn on_invalid_input(&mut self, _name: &str, _value: f64) -> Option<String> {
        None
    }
}
