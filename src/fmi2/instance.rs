//! One FMU instance in safe Rust: the FMI 2.0 Co-Simulation calling-sequence state
//! machine (checked in one place, [`Instance::enter`]), the checks on every argument,
//! logging through the importer's logger, and the FMU state snapshots.
//!
//! Owns: [`Instance`], [`Status`], [`FmuState`], [`LogSink`]. Must not know any model, nor
//! touch raw pointers: the C ABI (`abi.rs`) converts arguments and calls in here.

use std::path::PathBuf;

use percent_encoding::percent_decode_str;
use serde::{Deserialize, Serialize};

use super::description::guid;
use super::model::{LogCategory, MAX_STEP_COST, Model, StepLog};
use super::state;
use super::text::{self, num};
use super::vars::{Causality, Values, VarDecl, VarType, Variability};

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

/// States of the FMI 2.0 Co-Simulation state machine (no asynchronous steps, so
/// stepInProgress and stepCanceled never occur).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FmuState {
    /// After fmi2Instantiate / fmi2Reset.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode,
    /// Ready for fmi2DoStep.
    StepComplete,
    /// A step failed; outputs may be read, then terminate, reset or restore a state.
    StepFailed,
    /// After fmi2Terminate.
    Terminated,
    /// After an fmi2Error of the computation.
    Error,
}

impl FmuState {
    fn bit(self) -> u8 {
        1 << (self as u8)
    }

    fn name(self) -> &'static str {
        match self {
            FmuState::Instantiated => "Instantiated",
            FmuState::InitializationMode => "InitializationMode",
            FmuState::StepComplete => "StepComplete",
            FmuState::StepFailed => "StepFailed",
            FmuState::Terminated => "Terminated",
            FmuState::Error => "Error",
        }
    }
}

const INSTANTIATED: u8 = 1 << 0;
const INIT: u8 = 1 << 1;
const STEP_COMPLETE: u8 = 1 << 2;
const STEP_FAILED: u8 = 1 << 3;
const TERMINATED: u8 = 1 << 4;
const ERROR: u8 = 1 << 5;
const ANY: u8 = INSTANTIATED | INIT | STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR;

/// Every instance function, with the states it may be called in (FMI 2.0 §4.2.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Call {
    /// fmi2SetDebugLogging
    SetDebugLogging,
    /// fmi2SetupExperiment
    SetupExperiment,
    /// fmi2EnterInitializationMode
    EnterInitializationMode,
    /// fmi2ExitInitializationMode
    ExitInitializationMode,
    /// fmi2Terminate
    Terminate,
    /// fmi2Reset
    Reset,
    /// fmi2Get{Real,Integer,Boolean,String}
    Get,
    /// fmi2SetReal
    SetReal,
    /// fmi2Set{Integer,Boolean,String}
    SetOther,
    /// fmi2{Get,Set,Free}FMUstate, fmi2Serialize..., fmi2DeSerializeFMUstate
    State,
    /// fmi2GetDirectionalDerivative
    DirectionalDerivative,
    /// fmi2SetRealInputDerivatives
    SetInputDerivatives,
    /// fmi2GetRealOutputDerivatives
    GetOutputDerivatives,
    /// fmi2DoStep
    DoStep,
    /// fmi2CancelStep
    CancelStep,
    /// fmi2Get*Status
    GetStatus,
}

impl Call {
    fn allowed(self) -> u8 {
        match self {
            Call::SetDebugLogging | Call::Reset | Call::State => ANY,
            Call::SetupExperiment | Call::EnterInitializationMode => INSTANTIATED,
            Call::ExitInitializationMode => INIT,
            Call::Terminate => STEP_COMPLETE | STEP_FAILED,
            Call::Get | Call::DirectionalDerivative => INIT | STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR,
            Call::SetReal | Call::SetOther | Call::SetInputDerivatives => INSTANTIATED | INIT | STEP_COMPLETE,
            Call::GetOutputDerivatives => STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR,
            Call::DoStep => STEP_COMPLETE,
            Call::CancelStep => 0,
            Call::GetStatus => STEP_COMPLETE | STEP_FAILED | TERMINATED,
        }
    }
}

/// Where log lines go: the importer's `fmi2CallbackLogger` with its componentEnvironment
/// (implemented in the C ABI), or a Rust closure in tests.
pub trait LogSink: Send {
    /// Deliver one line.
    fn log(&self, instance_name: &str, status: Status, category: &str, message: &str);
}

/// The part of an instance that `fmi2GetFMUstate` saves and `fmi2SetFMUstate` restores.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Snapshot<M: Model> {
    state: FmuState,
    values: Values,
    model: Option<M>,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
}

/// A running instance of model `M`.
pub struct Instance<M: Model> {
    name: String,
    guid: String,
    sink: Box<dyn LogSink>,
    categories: [bool; LogCategory::ALL.len()],
    resource_dir: Option<PathBuf>,
    core: Snapshot<M>,
    /// The checks of `fmi2Set*` per value reference, compact (from the variable table).
    rules: Box<[SetRule]>,
}

/// What `fmi2Set*` checks of one variable, in a few words: the hot path reads only this
/// and falls back to the declaration (and its messages) when a check fails.
#[derive(Clone, Copy, Debug)]
struct SetRule {
    ty: VarType,
    /// A parameter or an input.
    settable: bool,
    /// A parameter that is not tunable: refused after initialization.
    fixed: bool,
    /// A tunable parameter: a value set after initialization goes to the model with the
    /// others ([`Model::retune`]).
    tunable: bool,
    /// `min`, or −∞.
    lo: f64,
    /// `max`, or +∞.
    hi: f64,
}

impl SetRule {
    fn of(d: &VarDecl) -> SetRule {
        SetRule {
            ty: d.ty,
            settable: d.is_settable(),
            fixed: d.causality == Causality::Parameter && d.variability != Variability::Tunable,
            tunable: d.causality == Causality::Parameter && d.variability == Variability::Tunable,
            lo: d.min.unwrap_or(f64::NEG_INFINITY),
            hi: d.max.unwrap_or(f64::INFINITY),
        }
    }

    /// Whether `value` of type `ty` may be stored now (`after_init`: in StepComplete);
    /// the same verdict as [`Instance::check_settable`] with the type check of `lookup`.
    #[inline]
    fn admits(&self, ty: VarType, value: f64, after_init: bool) -> bool {
        self.ty == ty
            && self.settable
            && !(self.fixed && after_init)
            && value.is_finite()
            && value >= self.lo
            && value <= self.hi
    }
}

/// `Err(status)` short-circuits an instance function with that status.
type Res<T = ()> = Result<T, Status>;

/// The value stored for `value` set as type `ty` (a Boolean is 0 or 1).
#[inline]
fn stored(ty: VarType, value: f64) -> f64 {
    if ty == VarType::Boolean && value != 0.0 { 1.0 } else { value }
}

/// Arrays the importer passes (value references, values, category names) may hold at
/// most this many elements per variable of the model (at least per log category): a
/// longer array is refused before it is read, so a wrong length neither makes the FMU
/// read far beyond the importer's array nor allocate in proportion to it.
pub const MAX_ARRAY_PER_VARIABLE: usize = 16;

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
            guid: guid::<M>(),
            sink,
            categories,
            resource_dir: None,
            rules: table.iter().map(SetRule::of).collect(),
            core: Snapshot {
                state: FmuState::Instantiated,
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

    /// The current FSM state.
    pub fn state(&self) -> FmuState {
        self.core.state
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
        self.core.state = FmuState::Error;
        self.error(&format!(
            "{function}: internal error (a bug in {}, please report it): {message}; the instance is now in the \
             Error state — call fmi2Reset or fmi2FreeInstance",
            M::info().model_identifier
        ));
    }

    /// The calling-sequence check, in one place for every function.
    #[inline]
    fn enter(&self, call: Call, function: &str) -> Res {
        if call.allowed() & self.core.state.bit() == 0 {
            return self.illegal_call(function);
        }
        Ok(())
    }

    #[cold]
    #[inline(never)]
    fn illegal_call(&self, function: &str) -> Res {
        self.fail(&format!("{function}: illegal call sequence: not allowed in state {}", self.core.state.name()))
    }

    fn finish(r: Res<Status>) -> Status {
        r.unwrap_or_else(|s| s)
    }

    // ---------------------------------------------------------------- life cycle

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> Status {
        self.trace(|| {
            format!(
                "fmi2SetDebugLogging(loggingOn={}, nCategories={}, categories={})",
                text::boolean(logging_on),
                categories.len(),
                text::strings(categories)
            )
        });
        Self::finish((|| {
            self.enter(Call::SetDebugLogging, "fmi2SetDebugLogging")?;
            let mut selected = Vec::with_capacity(categories.len());
            for name in categories {
                match LogCategory::ALL.iter().find(|c| c.name() == *name) {
                    Some(c) => selected.push(*c),
                    None => {
                        let known: Vec<&str> = LogCategory::ALL.iter().map(|c| c.name()).collect();
                        return self.fail(&format!(
                            "fmi2SetDebugLogging: unknown log category \"{name}\"; this FMU declares {}",
                            text::strings(&known)
                        ));
                    }
                }
            }
            if selected.is_empty() {
                selected.extend(LogCategory::ALL);
            }
            for c in selected {
                self.categories[c.index()] = logging_on;
            }
            Ok(Status::Ok)
        })())
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start_time: f64, stop_time: Option<f64>) -> Status {
        self.trace(|| {
            let tol = match tolerance {
                Some(t) => format!("toleranceDefined=fmi2True, tolerance={}", num(t)),
                None => "toleranceDefined=fmi2False".into(),
            };
            let stop = match stop_time {
                Some(t) => format!("stopTimeDefined=fmi2True, stopTime={}", num(t)),
                None => "stopTimeDefined=fmi2False".into(),
            };
            format!("fmi2SetupExperiment({tol}, startTime={}, {stop})", num(start_time))
        });
        Self::finish((|| {
            self.enter(Call::SetupExperiment, "fmi2SetupExperiment")?;
            if !start_time.is_finite() {
                return self
                    .fail(&format!("fmi2SetupExperiment: startTime = {} is not a finite number", num(start_time)));
            }
            if let Some(stop) = stop_time
                && !(stop.is_finite() && stop >= start_time)
            {
                return self.fail(&format!(
                    "fmi2SetupExperiment: stopTime = {} must be finite and not before startTime = {}",
                    num(stop),
                    num(start_time)
                ));
            }
            self.core.start_time = start_time;
            self.core.time = start_time;
            self.core.stop_time = stop_time;
            Ok(Status::Ok)
        })())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        self.trace(|| "fmi2EnterInitializationMode()".into());
        Self::finish((|| {
            self.enter(Call::EnterInitializationMode, "fmi2EnterInitializationMode")?;
            self.core.state = FmuState::InitializationMode;
            Ok(Status::Ok)
        })())
    }

    /// Build the model from the current values (initial outputs).
    fn build_model(&self, function: &str) -> Res<(M, StepLog)> {
        let mut log = StepLog::default();
        match M::initialize(&self.core.values, self.core.start_time, &mut log) {
            Ok(model) => Ok((model, log)),
            Err(why) => self.fail(&format!("{function}: {why}")),
        }
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Status {
        self.trace(|| "fmi2ExitInitializationMode()".into());
        Self::finish((|| {
            self.enter(Call::ExitInitializationMode, "fmi2ExitInitializationMode")?;
            match self.build_model("fmi2ExitInitializationMode") {
                Ok((model, log)) => {
                    model.write_outputs(&mut self.core.values);
                    self.core.model = Some(model);
                    self.core.time = self.core.start_time;
                    self.core.state = FmuState::StepComplete;
                    Ok(self.flush(log))
                }
                Err(s) => {
                    self.core.state = FmuState::Error;
                    Err(s)
                }
            }
        })())
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        self.trace(|| "fmi2Terminate()".into());
        Self::finish((|| {
            self.enter(Call::Terminate, "fmi2Terminate")?;
            self.core.state = FmuState::Terminated;
            Ok(Status::Ok)
        })())
    }

    /// `fmi2Reset`: back to the state right after fmi2Instantiate, start values restored.
    pub fn reset(&mut self) -> Status {
        self.trace(|| "fmi2Reset()".into());
        Self::finish((|| {
            self.enter(Call::Reset, "fmi2Reset")?;
            self.core = Snapshot {
                state: FmuState::Instantiated,
                values: Values::from_table(M::variables()),
                model: None,
                time: 0.0,
                start_time: 0.0,
                stop_time: None,
            };
            Ok(Status::Ok)
        })())
    }

    /// Log the `fmi2FreeInstance` call (the C ABI frees the memory).
    pub fn free(&self) {
        self.trace(|| "fmi2FreeInstance()".into());
    }

    // ---------------------------------------------------------------- values

    /// The declaration behind `vr`, which must be of type `ty`. The check is inline; the
    /// message is made only on the error path ([`Instance::bad_reference`]).
    #[inline]
    fn lookup(&self, function: &str, vr: u32, ty: VarType) -> Res<&'static VarDecl> {
        match M::variables().get(vr as usize) {
            Some(decl) if decl.ty == ty => Ok(decl),
            found => Err(self.bad_reference(function, vr, ty, found)),
        }
    }

    #[cold]
    #[inline(never)]
    fn bad_reference(&self, function: &str, vr: u32, ty: VarType, found: Option<&VarDecl>) -> Status {
        let Some(decl) = found else {
            let table = M::variables();
            self.error(&format!(
                "{function}: unknown value reference {vr}; {} has value references 0..={}",
                M::info().model_identifier,
                table.len().saturating_sub(1)
            ));
            return Status::Error;
        };
        self.error(&format!(
            "{function}: value reference {vr} is `{}`, a {} variable, not {}",
            decl.name,
            decl.ty.name(),
            ty.name()
        ));
        Status::Error
    }

    /// In initialization mode, outputs are computed from the current parameters.
    #[cold]
    #[inline(never)]
    fn initial_outputs(&mut self, function: &str) -> Res {
        let (model, _log) = self.build_model(function)?;
        model.write_outputs(&mut self.core.values);
        Ok(())
    }

    /// Refuse an array argument longer than [`MAX_ARRAY_PER_VARIABLE`] elements per
    /// variable before it is read (the ABI calls this before it looks at the array).
    #[inline]
    pub fn check_array_len(&self, function: &str, what: &str, n: usize) -> Status {
        let limit = MAX_ARRAY_PER_VARIABLE * M::variables().len().max(LogCategory::ALL.len());
        if n > limit { self.array_too_long(function, what, n, limit) } else { Status::Ok }
    }

    #[cold]
    #[inline(never)]
    fn array_too_long(&self, function: &str, what: &str, n: usize, limit: usize) -> Status {
        self.bad_argument(
            function,
            &format!(
                "{what} = {n} is more than this FMU accepts in one call ({limit}: {MAX_ARRAY_PER_VARIABLE} per \
                 variable); the arrays were not read"
            ),
        )
    }

    /// `fmi2Get{Real,Integer,Boolean}`: every value reference is checked before any value
    /// is handed to `write(index, value)` (the ABI converts and stores it), so a refused
    /// call writes nothing; nothing is allocated in proportion to `vrs.len()`.
    pub fn get(&mut self, ty: VarType, vrs: &[u32], mut write: impl FnMut(usize, f64)) -> Status {
        let function = get_name(ty);
        self.trace(|| format!("{function}(vr={}, nvr={})", text::ints(vrs), vrs.len()));
        Self::finish((|| {
            self.enter(Call::Get, function)?;
            if self.core.state == FmuState::InitializationMode {
                // outputs are computed from the parameters only when one is asked for
                let mut any_computed = false;
                for &vr in vrs {
                    any_computed |= !self.lookup(function, vr, ty)?.is_settable();
                }
                if any_computed {
                    self.initial_outputs(function)?;
                }
            } else {
                for &vr in vrs {
                    self.lookup(function, vr, ty)?;
                }
            }
            for (i, &vr) in vrs.iter().enumerate() {
                write(i, self.core.values.get(vr as usize));
            }
            Ok(Status::Ok)
        })())
    }

    /// Whether `value` may be stored in `decl` now; inline, the messages are made only
    /// on the error path ([`Instance::refuse_set`]).
    #[inline]
    fn check_settable(&self, function: &str, vr: u32, decl: &VarDecl, value: f64) -> Res {
        let fixed_after_init = self.core.state == FmuState::StepComplete
            && decl.causality == Causality::Parameter
            && decl.variability != Variability::Tunable;
        let ok = decl.is_settable()
            && !fixed_after_init
            && value.is_finite()
            && decl.min.is_none_or(|min| value >= min)
            && decl.max.is_none_or(|max| value <= max);
        if ok { Ok(()) } else { self.refuse_set(function, vr, decl, value) }
    }

    #[cold]
    #[inline(never)]
    fn refuse_set(&self, function: &str, vr: u32, decl: &VarDecl, value: f64) -> Res {
        let state = self.core.state;
        if !decl.is_settable() {
            let what = if decl.causality == Causality::Output { "an output" } else { "a local variable" };
            return self.fail(&format!("{function}: `{}` is {what}, computed by the FMU; it cannot be set", decl.name));
        }
        if state == FmuState::StepComplete
            && decl.causality == Causality::Parameter
            && decl.variability != Variability::Tunable
        {
            return self.fail(&format!(
                "{function}: `{}` is a fixed parameter; set it before fmi2ExitInitializationMode (after \
                 fmi2Instantiate or fmi2Reset)",
                decl.name
            ));
        }
        if !value.is_finite() {
            return self.fail(&format!(
                "{function}: `{}` = {} is not a finite number; the value was refused and `{}` keeps {}",
                decl.name,
                num(value),
                decl.name,
                num(self.core.values.get(vr as usize))
            ));
        }
        if let Err(why) = check_range(decl, value) {
            return self.fail(&format!(
                "{function}: {why}; the value was refused and `{}` keeps {}",
                decl.name,
                num(self.core.values.get(vr as usize))
            ));
        }
        Ok(())
    }

    /// `fmi2Set{Real,Integer,Boolean}` with `value(i)` the i-th value as f64 (the ABI
    /// converts): all values are checked before any is stored, so a refused call changes
    /// nothing; nothing is allocated in proportion to `vrs.len()`.
    pub fn set(&mut self, ty: VarType, vrs: &[u32], value: impl Fn(usize) -> f64) -> Status {
        let function = set_name(ty);
        self.trace(|| {
            let values: Vec<f64> = (0..vrs.len()).map(&value).collect();
            let shown = if ty == VarType::Real { text::nums(&values) } else { text::ints(&values) };
            format!("{function}(vr={}, nvr={}, value={shown})", text::ints(vrs), vrs.len())
        });
        Self::finish((|| {
            let call = if ty == VarType::Real { Call::SetReal } else { Call::SetOther };
            self.enter(call, function)?;
            let after_init = self.core.state == FmuState::StepComplete;
            let rules = &self.rules;
            let admitted = vrs
                .iter()
                .enumerate()
                .all(|(i, &vr)| rules.get(vr as usize).is_some_and(|r| r.admits(ty, value(i), after_init)));
            if !admitted {
                // the declarations say which value was refused and why
                for (i, &vr) in vrs.iter().enumerate() {
                    let value = value(i);
                    let decl = self.lookup(function, vr, ty)?;
                    if let Err(s) = self.check_settable(function, vr, decl, value) {
                        if !value.is_finite() && decl.causality == Causality::Input {
                            self.invalid_input(decl.name, value);
                        }
                        return Err(s);
                    }
                }
            }
            // a tunable parameter that changes during the run goes to the model (one that is
            // set to the value it has, as importers do at every step, needs nothing)
            let retune = after_init
                && vrs.iter().enumerate().any(|(i, &vr)| {
                    rules.get(vr as usize).is_some_and(|r| r.tunable)
                        && self.core.values.get(vr as usize).to_bits() != stored(ty, value(i)).to_bits()
                });
            if retune {
                return self.set_tunable(function, ty, vrs, &value);
            }
            for (i, &vr) in vrs.iter().enumerate() {
                self.core.values.set(vr as usize, stored(ty, value(i)));
            }
            Ok(Status::Ok)
        })())
    }

    /// The store of a set that retunes a parameter during the run: the model takes the new
    /// values with all the others ([`Model::retune`]), or refuses them, and a refused set
    /// restores every value it touched (nothing changes).
    #[cold]
    fn set_tunable(&mut self, function: &str, ty: VarType, vrs: &[u32], value: &impl Fn(usize) -> f64) -> Res<Status> {
        // the old values, to restore on a refusal: on the stack for any usual set
        let mut stack = [0.0f64; 32];
        let mut heap = Vec::new();
        let before: &mut [f64] = if vrs.len() <= stack.len() {
            &mut stack[..vrs.len()]
        } else {
            heap.resize(vrs.len(), 0.0);
            &mut heap
        };
        for (i, &vr) in vrs.iter().enumerate() {
            before[i] = self.core.values.get(vr as usize);
            self.core.values.set(vr as usize, stored(ty, value(i)));
        }
        let verdict = match self.core.model.as_mut() {
            Some(model) => model.retune(&self.core.values),
            None => Ok(()),
        };
        match verdict {
            Ok(()) => Ok(Status::Ok),
            Err(why) => {
                // in reverse: a value reference given twice gets back what it had first
                for (&vr, &old) in vrs.iter().zip(before.iter()).rev() {
                    self.core.values.set(vr as usize, old);
                }
                self.fail(&format!("{function}: {why}; the values were refused and the parameters keep theirs"))
            }
        }
    }

    fn invalid_input(&mut self, name: &str, value: f64) {
        if let Some(model) = self.core.model.as_mut()
            && let Some(line) = model.on_invalid_input(name, value)
        {
            model.write_outputs(&mut self.core.values);
            self.log(LogCategory::Events, Status::Ok, &line);
        }
    }

    /// `fmi2GetString`/`fmi2SetString`: these FMUs have no String variables, so any value
    /// reference is refused (an empty call succeeds).
    pub fn strings(&mut self, set: bool, vrs: &[u32]) -> Status {
        let function = if set { "fmi2SetString" } else { "fmi2GetString" };
        self.trace(|| format!("{function}(vr={}, nvr={})", text::ints(vrs), vrs.len()));
        Self::finish((|| {
            self.enter(if set { Call::SetOther } else { Call::Get }, function)?;
            if let Some(&vr) = vrs.first() {
                let table = M::variables();
                return match table.get(vr as usize) {
                    Some(d) => self.fail(&format!(
                        "{function}: value reference {vr} is `{}`, a {} variable, not String",
                        d.name,
                        d.ty.name()
                    )),
                    None => self.fail(&format!("{function}: unknown value reference {vr}")),
                };
            }
            Ok(Status::Ok)
        })())
    }

    // ---------------------------------------------------------------- stepping

    /// `fmi2DoStep`.
    pub fn do_step(&mut self, t: f64, h: f64, no_set_prior: bool) -> Status {
        self.trace(|| {
            format!(
                "fmi2DoStep(currentCommunicationPoint={}, communicationStepSize={}, \
                 noSetFMUStatePriorToCurrentPoint={})",
                num(t),
                num(h),
                text::boolean(no_set_prior)
            )
        });
        Self::finish((|| {
            self.enter(Call::DoStep, "fmi2DoStep")?;
            if !(h.is_finite() && h > 0.0) {
                return self.fail(&format!("fmi2DoStep: communicationStepSize = {} must be a positive number", num(h)));
            }
            let now = self.core.time;
            if !t.is_finite() || (t - now).abs() > communication_point_tolerance(now, h) {
                return self.fail(&format!(
                    "fmi2DoStep: currentCommunicationPoint = {} does not continue from the last communication \
                     point {} (steps must be contiguous; use fmi2SetFMUstate to go back)",
                    num(t),
                    num(now)
                ));
            }
            if let Some(stop) = self.core.stop_time
                && t + h > stop + 1e-9 * stop.abs().max(1.0)
            {
                return self.fail(&format!(
                    "fmi2DoStep: the step to {} goes beyond stopTime = {} given in fmi2SetupExperiment",
                    num(t + h),
                    num(stop)
                ));
            }
            let Some(model) = self.core.model.as_ref() else {
                return self.fail("fmi2DoStep: internal error: no model in state StepComplete");
            };
            // The work bound (DoStep may not run for ever): refused before anything changes.
            let cost = model.step_cost(h, &self.core.values);
            if cost.is_nan() || cost > MAX_STEP_COST {
                let retry = if cost.is_finite() && cost > 0.0 {
                    // three significant digits, rounded down
                    let most = h * MAX_STEP_COST / cost;
                    let unit = 10f64.powi(most.log10().floor() as i32 - 2);
                    format!(" (at most about {} s here)", num((most / unit).floor() * unit))
                } else {
                    String::new()
                };
                self.log(
                    LogCategory::Warning,
                    Status::Discard,
                    &format!(
                        "fmi2DoStep: communicationStepSize = {} s would take {} internal steps of {}, more than the \
                         bound of {} per fmi2DoStep call; nothing was computed and the instance is unchanged at t = {}: \
                         retry with a smaller communicationStepSize{retry}",
                        num(h),
                        num(cost),
                        M::info().model_identifier,
                        num(MAX_STEP_COST),
                        num(now)
                    ),
                );
                return Ok(Status::Discard);
            }
            let mut log = StepLog::default();
            let Some(model) = self.core.model.as_mut() else {
                return self.fail("fmi2DoStep: internal error: no model in state StepComplete");
            };
            match model.do_step(t, h, &self.core.values, &mut log) {
                Ok(()) => {
                    model.write_outputs(&mut self.core.values);
                    self.core.time = t + h;
                    Ok(self.flush(log))
                }
                Err(why) => {
                    self.flush(log);
                    self.core.state = FmuState::Error;
                    self.fail(&format!("fmi2DoStep at t = {}: {why}", num(t)))
                }
            }
        })())
    }

    /// Functions of capabilities this FMU declares as not offered.
    pub fn unsupported(&mut self, call: Call, function: &str, why: &str) -> Status {
        self.trace(|| format!("{function}(...)"));
        Self::finish((|| {
            self.enter(call, function)?;
            self.fail(&format!("{function}: not supported: {why}"))
        })())
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&mut self) -> Result<f64, Status> {
        self.trace(|| "fmi2GetRealStatus(fmi2LastSuccessfulTime)".into());
        self.enter(Call::GetStatus, "fmi2GetRealStatus")?;
        Ok(self.core.time)
    }

    /// `fmi2GetBooleanStatus(fmi2Terminated)`: these models never ask to terminate.
    pub fn terminated_status(&mut self) -> Result<bool, Status> {
        self.trace(|| "fmi2GetBooleanStatus(fmi2Terminated)".into());
        self.enter(Call::GetStatus, "fmi2GetBooleanStatus")?;
        Ok(false)
    }

    /// Status kinds that are not defined for a function (fmi2Discard, per the standard).
    pub fn status_not_available(&mut self, function: &str, kind: i32) -> Status {
        self.trace(|| format!("{function}(kind={kind})"));
        Self::finish((|| {
            self.enter(Call::GetStatus, function)?;
            self.log(
                LogCategory::Warning,
                Status::Discard,
                &format!("{function}: status kind {kind} is not available (no asynchronous steps in this FMU)"),
            );
            Ok(Status::Discard)
        })())
    }

    // ---------------------------------------------------------------- FMU state

    /// `fmi2GetFMUstate`: a copy of everything that determines the continuation.
    pub fn get_state(&mut self) -> Result<Snapshot<M>, Status> {
        self.trace(|| "fmi2GetFMUstate()".into());
        self.enter(Call::State, "fmi2GetFMUstate")?;
        Ok(self.core.clone())
    }

    /// `fmi2SetFMUstate`.
    pub fn set_state(&mut self, snapshot: &Snapshot<M>) -> Status {
        self.trace(|| "fmi2SetFMUstate()".into());
        Self::finish((|| {
            self.enter(Call::State, "fmi2SetFMUstate")?;
            self.core = snapshot.clone();
            Ok(Status::Ok)
        })())
    }

    /// Log the start of a state call that needs no further checks (free, size).
    pub fn state_call(&mut self, function: &str) -> Status {
        self.trace(|| format!("{function}()"));
        Self::finish(self.enter(Call::State, function).map(|_| Status::Ok))
    }

    /// `fmi2SerializeFMUstate` (the bytes; the ABI copies them out).
    pub fn serialize(&self, snapshot: &Snapshot<M>) -> Result<Vec<u8>, Status> {
        state::encode(&self.guid, snapshot).or_else(|why| self.fail(&format!("fmi2SerializeFMUstate: {why}")))
    }

    /// `fmi2DeSerializeFMUstate`: refuses bytes that are corrupt, truncated, of another
    /// format version or of another FMU.
    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<Snapshot<M>, Status> {
        self.trace(|| format!("fmi2DeSerializeFMUstate(size={})", bytes.len()));
        self.enter(Call::State, "fmi2DeSerializeFMUstate")?;
        let snapshot: Snapshot<M> =
            state::decode(&self.guid, bytes).or_else(|why| self.fail(&format!("fmi2DeSerializeFMUstate: {why}")))?;
        if let Err(why) = check_snapshot(&snapshot) {
            return self.fail(&format!(
                "fmi2DeSerializeFMUstate: the serialized state is inconsistent ({why}); it is corrupt or was \
                 edited, and was refused (nothing was replaced)"
            ));
        }
        Ok(snapshot)
    }

    /// Log and refuse a NULL or foreign pointer argument.
    pub fn bad_argument(&self, function: &str, what: &str) -> Status {
        self.error(&format!("{function}: {what}"));
        Status::Error
    }
}

fn get_name(ty: VarType) -> &'static str {
    match ty {
        VarType::Real => "fmi2GetReal",
        VarType::Integer => "fmi2GetInteger",
        VarType::Boolean => "fmi2GetBoolean",
    }
}

fn set_name(ty: VarType) -> &'static str {
    match ty {
        VarType::Real => "fmi2SetReal",
        VarType::Integer => "fmi2SetInteger",
        VarType::Boolean => "fmi2SetBoolean",
    }
}

fn unit_suffix(decl: &VarDecl) -> String {
    decl.unit.map(|u| format!(" {u}")).unwrap_or_default()
}

/// The declared range of a variable as text, e.g. `[1e-06, 0.01] s`.
fn range_text(decl: &VarDecl) -> String {
    let lo = decl.min.map_or("-inf".to_string(), num);
    let hi = decl.max.map_or("inf".to_string(), num);
    format!("[{lo}, {hi}]{}", unit_suffix(decl))
}

/// A finite value against the declared `min`/`max` of its variable.
fn check_range(decl: &VarDecl, value: f64) -> Result<(), String> {
    if let Some(min) = decl.min
        && value < min
    {
        return Err(format!(
            "`{}` = {} is below its minimum {}{} (allowed range {})",
            decl.name,
            num(value),
            num(min),
            unit_suffix(decl),
            range_text(decl)
        ));
    }
    if let Some(max) = decl.max
        && value > max
    {
        return Err(format!(
            "`{}` = {} is above its maximum {}{} (allowed range {})",
            decl.name,
            num(value),
            num(max),
            unit_suffix(decl),
            range_text(decl)
        ));
    }
    Ok(())
}

/// Whether a value is one the variable's type can hold (Integer: an `i32`; Boolean: 0 or 1).
fn fits_type(decl: &VarDecl, value: f64) -> bool {
    match decl.ty {
        VarType::Real => true,
        VarType::Integer => value.fract() == 0.0 && value >= f64::from(i32::MIN) && value <= f64::from(i32::MAX),
        VarType::Boolean => value == 0.0 || value == 1.0,
    }
}

/// Check a decoded snapshot as strictly as the calls that make one: the FSM state with or
/// without a model, the times, every value against its table entry (parameters and
/// inputs finite and in range, as `fmi2Set*` enforces; computed values finite except after
/// a failed computation), the parameters through [`Model::initialize`] and the model
/// through [`Model::validate`].
fn check_snapshot<M: Model>(s: &Snapshot<M>) -> Result<(), String> {
    let table = M::variables();
    if s.values.len() != table.len() {
        return Err(format!("it holds {} values but this FMU has {} variables", s.values.len(), table.len()));
    }
    let has_model = matches!(s.state, FmuState::StepComplete | FmuState::StepFailed | FmuState::Terminated);
    let no_model = matches!(s.state, FmuState::Instantiated | FmuState::InitializationMode);
    if (has_model && s.model.is_none()) || (no_model && s.model.is_some()) {
        return Err(format!("state {} {} a model", s.state.name(), if s.model.is_some() { "with" } else { "without" }));
    }
    if !(s.start_time.is_finite() && s.time.is_finite() && s.time >= s.start_time) {
        return Err(format!("time {} before the start time {} or not finite", num(s.time), num(s.start_time)));
    }
    if let Some(stop) = s.stop_time
        && !(stop.is_finite() && stop >= s.start_time)
    {
        return Err(format!("stop time {} before the start time {}", num(stop), num(s.start_time)));
    }
    for (i, decl) in table.iter().enumerate() {
        let v = s.values.get(i);
        if decl.is_settable() {
            if !v.is_finite() {
                return Err(format!("`{}` = {} is not a finite number", decl.name, num(v)));
            }
            check_range(decl, v)?;
        } else if s.state != FmuState::Error && !v.is_finite() {
            return Err(format!("`{}` = {} is not a finite number", decl.name, num(v)));
        }
        if v.is_finite() && !fits_type(decl, v) {
            return Err(format!("`{}` = {} is not a {} value", decl.name, num(v), decl.ty.name()));
        }
    }
    if let Some(model) = &s.model
        && s.state != FmuState::Error
    {
        M::initialize(&s.values, s.start_time, &mut StepLog::default())?;
        model.validate(&s.values)?;
    }
    Ok(())
}

/// How far `currentCommunicationPoint` may be from the end of the last step (`now`): the
/// rounding of a master's clock (1e-9 relative, at least 1e-9 s), but never half a step or
/// more, so a step can neither skip time nor start before the last one ended.
pub fn communication_point_tolerance(now: f64, h: f64) -> f64 {
    (1e-9 * now.abs().max(1.0)).min(0.5 * h)
}

/// Decode a `file:` URI (`file:///abs/path`, `file://localhost/abs/path`, `file:/abs/path`)
/// with percent-encoding into a path.
pub fn decode_file_uri(uri: &str) -> Result<PathBuf, String> {
    let Some(rest) = uri.strip_prefix("file:") else {
        return Err("is not a file: URI (expected file:///absolute/path)".into());
    };
    let path = if let Some(after) = rest.strip_prefix("//") {
        // authority: empty or localhost
        let (host, path) = after.split_at(after.find('/').unwrap_or(after.len()));
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return Err(format!("names host \"{host}\"; only local file: URIs are supported"));
        }
        path
    } else {
        rest
    };
    if !path.starts_with('/') {
        return Err("is not an absolute file: URI (expected file:///absolute/path)".into());
    }
    let decoded =
        percent_decode_str(path).decode_utf8().map_err(|_| "is not valid UTF-8 after percent-decoding".to_string())?;
    Ok(PathBuf::from(local_path(&decoded, cfg!(windows))))
}

/// The URI path as a local path: on Windows `/C:/dir` (RFC 8089, as Dymola, Simulink and
/// fmpy write it) is the drive path `C:/dir`.
fn local_path(path: &str, windows: bool) -> &str {
    let b = path.as_bytes();
    if windows && b.len() >= 3 && b[0] == b'/' && b[1].is_ascii_alphabetic() && b[2] == b':' {
        &path[1..]
    } else {
        path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_decode_with_percent_escapes_and_localhost() {
        assert_eq!(decode_file_uri("file:///tmp/a%20b/res").unwrap(), PathBuf::from("/tmp/a b/res"));
        assert_eq!(decode_file_uri("file://localhost/tmp/x").unwrap(), PathBuf::from("/tmp/x"));
        assert_eq!(decode_file_uri("file:/tmp/x").unwrap(), PathBuf::from("/tmp/x"));
        assert!(decode_file_uri("http://host/x").is_err());
        assert!(decode_file_uri("file://server/share").is_err());
        assert!(decode_file_uri("file:relative").is_err());
        assert_eq!(local_path("/C:/Users/a b/res", true), "C:/Users/a b/res");
        assert_eq!(local_path("/C:/Users/x", false), "/C:/Users/x");
        assert_eq!(local_path("/tmp/x", true), "/tmp/x");
    }

    #[test]
    fn masks_follow_the_fmi2_cosimulation_state_machine() {
        assert_eq!(Call::DoStep.allowed(), STEP_COMPLETE);
        assert_eq!(Call::ExitInitializationMode.allowed(), INIT);
        assert_eq!(Call::Get.allowed() & INSTANTIATED, 0);
        assert_ne!(Call::SetReal.allowed() & INSTANTIATED, 0);
        assert_eq!(Call::SetReal.allowed() & TERMINATED, 0);
        assert_eq!(Call::Terminate.allowed() & INIT, 0);
    }
}
