//! One FMI 3.0 Co-Simulation instance in safe Rust: the calling-sequence state machine
//! (checked in one place, [`Instance::enter`], with the table of `phase.rs`), the checks on
//! every argument, logging through the importer's `logMessage`, and the FMU states.
//!
//! Owns: [`Instance`] (its fields, instantiation, logging, the calling-sequence check),
//! [`Status`], [`LogSink`]. The calls are grouped in the child modules: `phase.rs` (phases
//! and the state table), `calls.rs` (life cycle, fmi3DoStep, the functions not offered),
//! `values.rs` (get/set and their checks), `snapshot.rs` (what an FMU state holds, and its
//! checks). Must not know any model, nor touch raw pointers: the C ABI (`abi/`) converts
//! the arguments and calls in here.

use std::borrow::Cow;
use std::path::PathBuf;

use csifoc_fmi_model::text;
use csifoc_fmi_model::{LogCategory, Model, StepLog, Values};

mod calls;
mod phase;
mod snapshot;
mod values;

pub use calls::{StepOutcome, communication_point_tolerance};
pub use phase::{Call, Phase};
pub use snapshot::Snapshot;
pub use values::MAX_ARRAY_PER_VARIABLE;

/// `fmi3Status`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    /// fmi3OK
    Ok = 0,
    /// fmi3Warning
    Warning = 1,
    /// fmi3Discard
    Discard = 2,
    /// fmi3Error
    Error = 3,
    /// fmi3Fatal
    Fatal = 4,
}

impl Status {
    /// Name as in the standard, for log lines.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "fmi3OK",
            Status::Warning => "fmi3Warning",
            Status::Discard => "fmi3Discard",
            Status::Error => "fmi3Error",
            Status::Fatal => "fmi3Fatal",
        }
    }
}

/// Where log lines go: the importer's `fmi3LogMessageCallback` with its instanceEnvironment
/// (implemented in the C ABI), or a Rust closure in tests.
pub trait LogSink: Send {
    /// Deliver one line.
    fn log(&self, status: Status, category: &str, message: &str);
}

/// What the importer asked for in fmi3InstantiateCoSimulation, beside the name and token.
#[derive(Clone, Debug, Default)]
pub struct CoSimulationRequest<'a> {
    /// `resourcePath` (an absolute path with a trailing separator, or NULL).
    pub resource_path: Option<&'a str>,
    /// `loggingOn`.
    pub logging_on: bool,
    /// `eventModeUsed` (must be false: `hasEventMode = false`).
    pub event_mode_used: bool,
    /// `earlyReturnAllowed` (allowed; these FMUs never return early).
    pub early_return_allowed: bool,
    /// `nRequiredIntermediateVariables` (must be 0: `providesIntermediateUpdate = false`).
    pub required_intermediate_variables: usize,
}

/// A running instance of model `M`.
pub struct Instance<M: Model> {
    name: String,
    /// The instantiation token of this FMU ([`Model::instantiation_token`]).
    token: Cow<'static, str>,
    sink: Box<dyn LogSink>,
    categories: [bool; LogCategory::ALL.len()],
    resource_dir: Option<PathBuf>,
    core: Snapshot<M>,
    /// In Initialization Mode: whether the computed values in `core.values` are the initial
    /// outputs of the current parameters (computed on the first get of a computed variable;
    /// every set, restored state, reset and phase change clears it).
    outputs_current: bool,
}

/// `Err(status)` short-circuits an instance function with that status.
type Res<T = ()> = Result<T, Status>;

impl<M: Model> Instance<M> {
    /// `fmi3InstantiateCoSimulation`: check the arguments against this FMU; `None` (after a
    /// logged reason) when they do not fit.
    pub fn instantiate(name: &str, token: &str, request: &CoSimulationRequest, sink: Box<dyn LogSink>) -> Option<Self> {
        let mut categories = [false; LogCategory::ALL.len()];
        for c in LogCategory::ALL {
            categories[c.index()] = c.on_by_default(request.logging_on);
        }
        let inst = Instance {
            name: name.to_string(),
            token: M::instantiation_token(),
            outputs_current: false,
            sink,
            categories,
            resource_dir: None,
            core: Snapshot::fresh(),
        };
        inst.trace(|| {
            format!(
                "fmi3InstantiateCoSimulation(instanceName=\"{name}\", instantiationToken=\"{token}\", \
                 resourcePath={}, loggingOn={}, eventModeUsed={}, earlyReturnAllowed={}, \
                 nRequiredIntermediateVariables={})",
                text::c_string(request.resource_path),
                crate::boolean_text(request.logging_on),
                crate::boolean_text(request.event_mode_used),
                crate::boolean_text(request.early_return_allowed),
                request.required_intermediate_variables
            )
        });
        let id = M::info().model_identifier;
        let refuse = |why: String| {
            inst.error(&format!("fmi3InstantiateCoSimulation: {why}"));
            None
        };
        if inst.token.is_empty() {
            return refuse(format!(
                "{id} declares no FMI 3.0 instantiation token (a bug of the FMU: its model must implement \
                 Model::instantiation_token), so it cannot be instantiated as FMI 3.0"
            ));
        }
        if name.is_empty() {
            return refuse("instanceName must not be empty".into());
        }
        if token != inst.token {
            return refuse(format!(
                "instantiationToken mismatch: the importer passed \"{token}\" but this binary of {id} has \"{}\"; the \
                 binary does not belong to the modelDescription.xml you read — re-extract the FMU",
                inst.token
            ));
        }
        if request.event_mode_used {
            return refuse(format!(
                "eventModeUsed = fmi3True, but {id} has no Event Mode (hasEventMode = false in its \
                 modelDescription.xml): instantiate it with eventModeUsed = fmi3False"
            ));
        }
        if request.required_intermediate_variables > 0 {
            return refuse(format!(
                "nRequiredIntermediateVariables = {}, but {id} provides no intermediate updates \
                 (providesIntermediateUpdate = false): pass 0 required intermediate variables",
                request.required_intermediate_variables
            ));
        }
        let mut inst = inst;
        if let Some(path) = request.resource_path {
            let dir = PathBuf::from(path);
            if !dir.is_dir() {
                inst.log(
                    LogCategory::Events,
                    Status::Ok,
                    &format!("resourcePath \"{path}\" is not an existing directory"),
                );
            }
            inst.resource_dir = Some(dir);
        }
        Some(inst)
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The resource directory, when the importer gave one.
    pub fn resource_dir(&self) -> Option<&std::path::Path> {
        self.resource_dir.as_deref()
    }

    /// The current phase of the calling sequence.
    pub fn phase(&self) -> Phase {
        self.core.phase
    }

    // ---------------------------------------------------------------- logging

    fn log(&self, category: LogCategory, status: Status, message: &str) {
        if self.categories[category.index()] {
            self.sink.log(status, category.name(), message);
        }
    }

    fn error(&self, message: &str) {
        self.log(LogCategory::Error, Status::Error, message);
    }

    /// Log an error and return `Err(Status::Error)`.
    fn fail<T>(&self, message: &str) -> Res<T> {
        self.error(message);
        Err(Status::Error)
    }

    fn trace(&self, line: impl FnOnce() -> String) {
        if self.categories[LogCategory::Calls.index()] {
            self.sink.log(Status::Ok, LogCategory::Calls.name(), &line());
        }
    }

    /// Log the model's lines; `Warning` if any was a warning.
    fn flush(&self, log: StepLog) -> Status {
        let mut status = Status::Ok;
        for (cat, line) in &log.lines {
            let s = if *cat == LogCategory::Warning { Status::Warning } else { Status::Ok };
            status = status.max(s);
            self.log(*cat, s, line);
        }
        status
    }

    /// Log a panic caught at the C boundary and put the instance in the Error state.
    pub fn panicked(&mut self, function: &str, message: &str) {
        self.core.phase = Phase::Error;
        self.error(&format!(
            "{function}: internal error (a bug in {}, please report it): {message}; the instance is now in the \
             Error state — call fmi3Reset or fmi3FreeInstance",
            M::info().model_identifier
        ));
    }

    /// The calling-sequence check, in one place for every function.
    #[inline]
    fn enter(&self, call: Call, function: &str) -> Res {
        if call.allowed() & self.core.phase.bit() == 0 {
            return self
                .fail(&format!("{function}: illegal call sequence: not allowed in state {}", self.core.phase.name()));
        }
        Ok(())
    }

    fn finish(r: Res<Status>) -> Status {
        r.unwrap_or_else(|s| s)
    }

    /// Log and refuse a NULL or foreign pointer argument.
    pub fn bad_argument(&self, function: &str, what: &str) -> Status {
        self.error(&format!("{function}: {what}"));
        Status::Error
    }

    /// Build the model from the current values (initial outputs).
    fn build_model(&self, function: &str) -> Res<(M, StepLog)> {
        let mut log = StepLog::default();
        match M::initialize(&self.core.values, self.core.start_time, &mut log) {
            Ok(model) => Ok((model, log)),
            Err(why) => self.fail(&format!("{function}: {why}")),
        }
    }
}

impl<M: Model> Snapshot<M> {
    /// The state right after instantiation or fmi3Reset: start values, no model.
    fn fresh() -> Self {
        Snapshot {
            phase: Phase::Instantiated,
            values: Values::from_table(M::variables()),
            model: None,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
        }
    }
}
