//! One FMU instance in safe Rust: the FMI 2.0 Co-Simulation calling-sequence state
//! machine (checked in one place, [`Instance::enter`], with the rule of `phase.rs`), the
//! checks on every argument, logging through the importer's logger, and the FMU state
//! snapshots.
//!
//! Owns: [`Instance`] (its fields, instantiation, logging, the calling-sequence check),
//! [`Status`], [`LogSink`]. The calls are grouped by responsibility in the child modules:
//! `phase.rs` (the phases and the state table), `lifecycle.rs` (setup, initialization,
//! terminate, reset), `values.rs` (get/set and their checks), `step.rs` (`fmi2DoStep`, the
//! status functions), `snapshot.rs` (what an FMU state holds, and its checks), `uri.rs`
//! (`fmuResourceLocation`). Must not know any model, nor touch raw pointers: the C ABI
//! (`abi/`) converts arguments and calls in here.

use std::borrow::Cow;
use std::path::PathBuf;

use super::model::{LogCategory, Model, StepLog};
use super::text;
use super::vars::Values;

mod lifecycle;
mod phase;
mod snapshot;
mod step;
mod uri;
mod values;

pub use phase::{Call, Phase};
pub use snapshot::Snapshot;
pub use step::communication_point_tolerance;
pub use uri::decode_file_uri;
pub use values::MAX_ARRAY_PER_VARIABLE;

use values::SetRule;

/// `fmi2Status`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    /// fmi2OK
    Ok = 0,
    /// fmi2Warning
    Warning = 1,
    /// fmi2Discard
    Discard = 2,
    /// fmi2Error
    Error = 3,
    /// fmi2Fatal
    Fatal = 4,
    /// fmi2Pending
    Pending = 5,
}

impl Status {
    /// Name as in the standard, for log lines.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "fmi2OK",
            Status::Warning => "fmi2Warning",
            Status::Discard => "fmi2Discard",
            Status::Error => "fmi2Error",
            Status::Fatal => "fmi2Fatal",
            Status::Pending => "fmi2Pending",
        }
    }
}

/// `fmi2Type::fmi2CoSimulation`.
pub const FMI2_COSIMULATION: i32 = 1;

/// Where log lines go: the importer's `fmi2CallbackLogger` with its componentEnvironment
/// (implemented in the C ABI), or a Rust closure in tests.
pub trait LogSink: Send {
    /// Deliver one line.
    fn log(&self, instance_name: &str, status: Status, category: &str, message: &str);
}

/// A running instance of model `M`.
pub struct Instance<M: Model> {
    name: String,
    /// The GUID of this FMU ([`Model::guid`]: a constant for the FMUs' models).
    guid: Cow<'static, str>,
    sink: Box<dyn LogSink>,
    categories: [bool; LogCategory::ALL.len()],
    resource_dir: Option<PathBuf>,
    core: Snapshot<M>,
    /// The checks of `fmi2Set*` per value reference, compact (from the variable table).
    rules: Box<[SetRule]>,
    /// In initialization mode: whether the computed values in `core.values` are the initial
    /// outputs of the current parameters (`values.rs` computes them on the first get of a
    /// computed variable; every set, restored state, reset and phase change clears it).
    outputs_current: bool,
}

/// `Err(status)` short-circuits an instance function with that status.
type Res<T = ()> = Result<T, Status>;

fn fmu_type_name(fmu_type: i32) -> String {
    match fmu_type {
        0 => "fmi2ModelExchange".into(),
        FMI2_COSIMULATION => "fmi2CoSimulation".into(),
        other => other.to_string(),
    }
}

impl<M: Model> Instance<M> {
    /// `fmi2Instantiate`: check the arguments against this FMU; `None` (after a logged
    /// reason) when they do not fit.
    pub fn instantiate(
        name: &str,
        fmu_type: i32,
        fmu_guid: &str,
        resource_location: Option<&str>,
        logging_on: bool,
        sink: Box<dyn LogSink>,
    ) -> Option<Self> {
        let mut categories = [false; LogCategory::ALL.len()];
        for c in LogCategory::ALL {
            categories[c.index()] = c.on_by_default(logging_on);
        }
        let table = M::variables();
        let mut inst = Instance {
            name: name.to_string(),
            guid: M::guid(),
            outputs_current: false,
            sink,
            categories,
            resource_dir: None,
            rules: table.iter().map(SetRule::of).collect(),
            core: Snapshot {
                phase: Phase::Instantiated,
                values: Values::from_table(table),
                model: None,
                time: 0.0,
                start_time: 0.0,
                stop_time: None,
            },
        };
        inst.trace(|| {
            format!(
                "fmi2Instantiate(instanceName=\"{name}\", fmuType={}, fmuGUID=\"{fmu_guid}\", \
                 fmuResourceLocation={}, loggingOn={})",
                fmu_type_name(fmu_type),
                text::c_string(resource_location),
                text::boolean(logging_on)
            )
        });
        if name.is_empty() {
            inst.error("fmi2Instantiate: instanceName must not be empty");
            return None;
        }
        if fmu_type != FMI2_COSIMULATION {
            inst.error(&format!(
                "fmi2Instantiate: fmuType = {fmu_type} is not supported: {} is a Co-Simulation FMU only \
                 (fmuType must be fmi2CoSimulation = 1)",
                M::info().model_identifier
            ));
            return None;
        }
        if fmu_guid != inst.guid {
            inst.error(&format!(
                "fmi2Instantiate: GUID mismatch: the importer passed \"{fmu_guid}\" but this binary of {} has \
                 \"{}\"; the binary does not belong to the modelDescription.xml you read — re-extract the FMU",
                M::info().model_identifier,
                inst.guid
            ));
            return None;
        }
        if let Some(uri) = resource_location {
            match decode_file_uri(uri) {
                Ok(path) => {
                    if !path.is_dir() {
                        inst.log(
                            LogCategory::Events,
                            Status::Ok,
                            &format!("fmuResourceLocation \"{uri}\" is not an existing directory ({})", path.display()),
                        );
                    }
                    inst.resource_dir = Some(path);
                }
                Err(why) => {
                    inst.error(&format!("fmi2Instantiate: fmuResourceLocation \"{uri}\" {why}"));
                    return None;
                }
            }
        }
        Some(inst)
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The decoded resource directory, when the importer gave one.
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
            self.sink.log(&self.name, status, category.name(), message);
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
            self.sink.log(&self.name, Status::Ok, LogCategory::Calls.name(), &line());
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
             Error state — call fmi2Reset or fmi2FreeInstance",
            M::info().model_identifier
        ));
    }

    /// The calling-sequence check, in one place for every function.
    #[inline]
    fn enter(&self, call: Call, function: &str) -> Res {
        if call.allowed() & self.core.phase.bit() == 0 {
            return self.illegal_call(function);
        }
        Ok(())
    }

    #[cold]
    #[inline(never)]
    fn illegal_call(&self, function: &str) -> Res {
        self.fail(&format!("{function}: illegal call sequence: not allowed in state {}", self.core.phase.name()))
    }

    fn finish(r: Res<Status>) -> Status {
        r.unwrap_or_else(|s| s)
    }

    /// Log and refuse a NULL or foreign pointer argument.
    pub fn bad_argument(&self, function: &str, what: &str) -> Status {
        self.error(&format!("{function}: {what}"));
        Status::Error
    }
}
