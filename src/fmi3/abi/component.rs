//! The instance entry points: the three `fmi3Instantiate*` functions, `fmi3FreeInstance`
//! and every function on an instance but the FMU-state ones — look the instance up, convert
//! the arguments, run the call on its [`Instance`] inside the panic guard.
//!
//! Owns: [`Component`] boxes (made by fmi3InstantiateCoSimulation, dropped by
//! fmi3FreeInstance with their states) and [`with`], the one way to reach an instance from a
//! handle; the reasons the functions of capabilities not offered give. Must not hold any
//! logic of its own: the calling sequence and all checks live in `instance/`; the FMU-state
//! functions live in `states.rs`.

use std::ffi::c_void;

use super::guard::guarded;
use super::handles::{self, Kind, lookup, register, unregister};
use super::ptr::{CLogger, slice, slice_mut, text};
use super::states::drop_states;
use super::{
    Fmi3Boolean, Fmi3Instance, Fmi3InstanceEnvironment, Fmi3LogMessageCallback, Fmi3Status, Fmi3String,
    Fmi3ValueReference, token,
};
use crate::instance::{CoSimulationRequest, Instance, LogSink, Status};
use csifoc_fmi_model::{Model, VarType};

struct Component<M: Model> {
    inst: Instance<M>,
}

/// Run `f` on the instance behind `c`, catching panics. A handle that is not a live
/// instance of this model (NULL, freed, another FMU's, a state, garbage) is refused with
/// `fmi3Error` without being dereferenced (there is no instance to log to).
///
/// # Safety
/// The importer does not free `c` while the call runs, and calls one instance from one
/// thread at a time (FMI 3.0).
pub(super) unsafe fn with<M: Model>(
    c: Fmi3Instance,
    function: &str,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> Fmi3Status {
    let Some(addr) = lookup::<M>(token(c), Kind::Component) else {
        return Status::Error as Fmi3Status;
    };
    let comp = addr as *mut Component<M>;
    // SAFETY: the registry holds only live components made by `instantiate_co_simulation`
    // for this `M` (Box::into_raw), removed before they are freed; per the contract no other
    // call uses this instance meanwhile.
    let inst = unsafe { &mut (*comp).inst };
    match guarded(|| f(inst)) {
        Ok(s) => s as Fmi3Status,
        Err(text) => {
            // SAFETY: the component is still allocated; the panic only unwound `f`.
            let inst = unsafe { &mut (*comp).inst };
            let _ = guarded(|| inst.panicked(function, &text));
            Status::Error as Fmi3Status
        }
    }
}

/// `fmi3InstantiateCoSimulation`.
///
/// # Safety
/// Arguments as FMI 3.0 defines them: C strings NUL-terminated or NULL, `required` readable
/// for `n_required` elements, `log_message` NULL or a function valid while the instance lives.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<M: Model>(
    name: Fmi3String,
    instantiation_token: Fmi3String,
    resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    event_mode_used: Fmi3Boolean,
    early_return_allowed: Fmi3Boolean,
    _required: *const Fmi3ValueReference,
    n_required: usize,
    env: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
    _intermediate_update: super::Fmi3UnusedCallback,
) -> Fmi3Instance {
    let run = || {
        let sink = Box::new(CLogger { log_message, env });
        // SAFETY: strings are NULL or NUL-terminated per the contract.
        let name = unsafe { text(name) }.map(|s| s.into_owned()).unwrap_or_default();
        // SAFETY: as above.
        let token = unsafe { text(instantiation_token) }.map(|s| s.into_owned()).unwrap_or_default();
        // SAFETY: as above.
        let resources = unsafe { text(resource_path) }.map(|s| s.into_owned());
        let request = CoSimulationRequest {
            resource_path: resources.as_deref(),
            logging_on: logging_on != 0,
            event_mode_used: event_mode_used != 0,
            early_return_allowed: early_return_allowed != 0,
            required_intermediate_variables: n_required,
        };
        let inst = Instance::<M>::instantiate(&name, &token, &request, sink)?;
        let boxed = Box::into_raw(Box::new(Component { inst }));
        match register::<M>(Kind::Component, boxed as usize, 0) {
            Some(t) => Some(t as usize as *mut c_void),
            None => {
                // SAFETY: made just above and never handed out: dropped once.
                let comp = unsafe { Box::from_raw(boxed) };
                let _ = comp.inst.bad_argument(
                    "fmi3InstantiateCoSimulation",
                    &format!(
                        "{} FMU instances and states are live in this process, the most this library holds; \
                         free some (fmi3FreeInstance, fmi3FreeFMUState) first",
                        handles::CAPACITY
                    ),
                );
                None
            }
        }
    };
    guarded(run).ok().flatten().unwrap_or(std::ptr::null_mut())
}

/// The refusal of the interface types these FMUs do not implement (Model Exchange,
/// Scheduled Execution): NULL, with the reason sent to `log_message`.
fn refuse_interface(function: &str, what: &str, log_message: Option<Fmi3LogMessageCallback>, env: *mut c_void) {
    let _ = guarded(|| {
        CLogger { log_message, env }.log(
            Status::Error,
            "logStatusError",
            &format!(
                "{function}: this FMU is a Co-Simulation FMU only (its modelDescription.xml has no {what} element); \
                 use fmi3InstantiateCoSimulation"
            ),
        )
    });
}

/// `fmi3InstantiateModelExchange`: refused (NULL, with a log line).
///
/// # Safety
/// `log_message` NULL or a valid function.
pub unsafe fn instantiate_model_exchange<M: Model>(
    env: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
) -> Fmi3Instance {
    refuse_interface("fmi3InstantiateModelExchange", "ModelExchange", log_message, env);
    std::ptr::null_mut()
}

/// `fmi3InstantiateScheduledExecution`: refused (NULL, with a log line).
///
/// # Safety
/// `log_message` NULL or a valid function.
pub unsafe fn instantiate_scheduled_execution<M: Model>(
    env: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
) -> Fmi3Instance {
    refuse_interface("fmi3InstantiateScheduledExecution", "ScheduledExecution", log_message, env);
    std::ptr::null_mut()
}

/// `fmi3FreeInstance`: a handle that is not a live instance of this model is ignored.
///
/// # Safety
/// The importer does not use `c` in another call meanwhile; it is invalid afterwards.
pub unsafe fn free_instance<M: Model>(c: Fmi3Instance) {
    let Some(addr) = unregister::<M>(token(c), Kind::Component) else {
        return;
    };
    // the instance's FMU states go with it: their tokens are refused from now on
    let states = handles::unregister_states_of::<M>(token(c));
    let _ = guarded(|| {
        // SAFETY: made by `instantiate_co_simulation` (Box::into_raw) and just removed from
        // the registry, so it is dropped exactly once and no later call reaches it.
        let comp = unsafe { Box::from_raw(addr as *mut Component<M>) };
        comp.inst.free();
        drop(comp);
        // SAFETY: the instance's states, made by `new_state::<M>` and just removed from the
        // registry.
        unsafe { drop_states::<M>(states) };
    });
}

/// The reasons the functions of capabilities not offered give in their log line.
pub mod why {
    /// Model Exchange functions.
    pub const MODEL_EXCHANGE: &str =
        "it is a Co-Simulation FMU only (no ModelExchange element in its modelDescription.xml)";
    /// Scheduled Execution functions.
    pub const SCHEDULED_EXECUTION: &str =
        "it is a Co-Simulation FMU only (no ScheduledExecution element in its modelDescription.xml)";
    /// Event Mode functions.
    pub const EVENT_MODE: &str =
        "it has no Event Mode (hasEventMode = false; fmi3ExitInitializationMode enters Step Mode itself)";
    /// Clock functions.
    pub const CLOCKS: &str = "it has no Clock variables";
    /// Configuration Mode.
    pub const CONFIGURATION: &str = "it has no structural parameters (no Configuration Mode)";
    /// Directional and adjoint derivatives.
    pub const DERIVATIVES: &str = "providesDirectionalDerivatives = providesAdjointDerivatives = false";
    /// Output derivatives.
    pub const OUTPUT_DERIVATIVES: &str = "maxOutputDerivativeOrder = 0";
    /// Per-element dependencies.
    pub const DEPENDENCIES: &str = "providesPerElementDependencies = false (the dependencies are in the ModelStructure of its modelDescription.xml)";
    /// fmi3EvaluateDiscreteStates.
    pub const EVALUATE: &str = "providesEvaluateDiscreteStates = false";
}

/// A function of a capability not offered: fmi3Error, with a log line naming the reason.
///
/// # Safety
/// `c` is a live instance of this FMU (anything else is refused without being dereferenced).
pub unsafe fn unsupported<M: Model>(c: Fmi3Instance, function: &'static str, why: &'static str) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, function, |i| i.unsupported(function, why)) }
}

/// `fmi3SetDebugLogging`.
///
/// # Safety
/// `c` is a live instance; `categories` points to `n` C strings when `n > 0`.
pub unsafe fn set_debug_logging<M: Model>(
    c: Fmi3Instance,
    logging_on: Fmi3Boolean,
    n: usize,
    categories: *const Fmi3String,
) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        if i.check_array_len("fmi3SetDebugLogging", "nCategories", n) != Status::Ok {
            return Status::Error;
        }
        // SAFETY: `categories` points to `n` C strings when n > 0 (contract).
        let Some(ptrs) = (unsafe { slice(categories, n) }) else {
            return i.bad_argument("fmi3SetDebugLogging", "categories is NULL but nCategories > 0");
        };
        let mut names = Vec::with_capacity(n);
        for &p in ptrs {
            // SAFETY: each is NULL or a NUL-terminated string (contract).
            match unsafe { text(p) } {
                Some(s) => names.push(s.into_owned()),
                None => return i.bad_argument("fmi3SetDebugLogging", "a category name is NULL"),
            }
        }
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        i.set_debug_logging(logging_on != 0, &refs)
    };
    // SAFETY: forwarded contract (a handle that is not a live instance is refused).
    unsafe { with::<M>(c, "fmi3SetDebugLogging", body) }
}

/// `fmi3EnterInitializationMode`.
///
/// # Safety
/// `c` is a live instance.
pub unsafe fn enter_initialization_mode<M: Model>(
    c: Fmi3Instance,
    tolerance_defined: Fmi3Boolean,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi3Boolean,
    stop_time: f64,
) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        i.enter_initialization_mode(
            (tolerance_defined != 0).then_some(tolerance),
            start_time,
            (stop_time_defined != 0).then_some(stop_time),
        )
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi3EnterInitializationMode", body) }
}

/// `fmi3ExitInitializationMode`.
///
/// # Safety
/// `c` is a live instance.
pub unsafe fn exit_initialization_mode<M: Model>(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi3ExitInitializationMode", |i| i.exit_initialization_mode()) }
}

/// `fmi3Terminate`.
///
/// # Safety
/// `c` is a live instance.
pub unsafe fn terminate<M: Model>(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi3Terminate", |i| i.terminate()) }
}

/// `fmi3Reset`.
///
/// # Safety
/// `c` is a live instance.
pub unsafe fn reset<M: Model>(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi3Reset", |i| i.reset()) }
}

/// `fmi3DoStep`: the outputs are written whenever the call got as far as the instance.
///
/// # Safety
/// `c` is a live instance; the four output pointers NULL (refused) or writable.
#[allow(clippy::too_many_arguments)]
pub unsafe fn do_step<M: Model>(
    c: Fmi3Instance,
    t: f64,
    h: f64,
    no_set_prior: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut f64,
) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        // SAFETY: NULL or writable (contract).
        let ehn = unsafe { event_handling_needed.as_mut() };
        // SAFETY: NULL or writable (contract).
        let term = unsafe { terminate_simulation.as_mut() };
        // SAFETY: NULL or writable (contract).
        let early = unsafe { early_return.as_mut() };
        // SAFETY: NULL or writable (contract).
        let last = unsafe { last_successful_time.as_mut() };
        let (Some(ehn), Some(term), Some(early), Some(last)) = (ehn, term, early, last) else {
            return i.bad_argument(
                "fmi3DoStep",
                "eventHandlingNeeded, terminateSimulation, earlyReturn and lastSuccessfulTime must not be NULL",
            );
        };
        let (status, outcome) = i.do_step(t, h, no_set_prior != 0);
        *ehn = Fmi3Boolean::from(outcome.event_handling_needed);
        *term = Fmi3Boolean::from(outcome.terminate_simulation);
        *early = Fmi3Boolean::from(outcome.early_return);
        *last = outcome.last_successful_time;
        status
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi3DoStep", body) }
}

/// Shared body of `fmi3Get{Float64,Int32,Boolean}`.
///
/// # Safety
/// `vr` readable for `n` and `out` writable for `n_values` elements.
#[allow(clippy::too_many_arguments)]
unsafe fn get_values<M: Model, T: Copy>(
    c: Fmi3Instance,
    ty: VarType,
    function: &'static str,
    vr: *const Fmi3ValueReference,
    n: usize,
    out: *mut T,
    n_values: usize,
    convert: impl Fn(f64) -> T,
) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        for s in [i.check_array_len(function, "nValueReferences", n), i.check_n_values(function, n, n_values)] {
            if s != Status::Ok {
                return s;
            }
        }
        // SAFETY: `vr` is readable for `n` elements when n > 0 (contract).
        let vrs = unsafe { slice(vr, n) };
        // SAFETY: `out` is writable for `n_values` (= n) elements when n > 0 (contract).
        let out = unsafe { slice_mut(out, n) };
        let (Some(vrs), Some(out)) = (vrs, out) else {
            return i.bad_argument(function, "valueReferences or values is NULL but nValueReferences > 0");
        };
        i.get(ty, vrs, |k, v| out[k] = convert(v))
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, function, body) }
}

/// Shared body of `fmi3Set{Float64,Int32,Boolean}`.
///
/// # Safety
/// `vr` readable for `n` and `values` readable for `n_values` elements.
#[allow(clippy::too_many_arguments)]
unsafe fn set_values<M: Model, T: Copy>(
    c: Fmi3Instance,
    ty: VarType,
    function: &'static str,
    vr: *const Fmi3ValueReference,
    n: usize,
    values: *const T,
    n_values: usize,
    convert: impl Fn(T) -> f64,
) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        for s in [i.check_array_len(function, "nValueReferences", n), i.check_n_values(function, n, n_values)] {
            if s != Status::Ok {
                return s;
            }
        }
        // SAFETY: `vr` is readable for `n` elements when n > 0 (contract).
        let vrs = unsafe { slice(vr, n) };
        // SAFETY: `values` is readable for `n_values` (= n) elements when n > 0 (contract).
        let vals = unsafe { slice(values, n) };
        let (Some(vrs), Some(vals)) = (vrs, vals) else {
            return i.bad_argument(function, "valueReferences or values is NULL but nValueReferences > 0");
        };
        i.set(ty, vrs, |k| convert(vals[k]))
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, function, body) }
}

/// `fmi3GetFloat64`.
///
/// # Safety
/// As FMI 3.0 defines.
pub unsafe fn get_float64<M: Model>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    n: usize,
    v: *mut f64,
    nv: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { get_values::<M, f64>(c, VarType::Real, "fmi3GetFloat64", vr, n, v, nv, |x| x) }
}

/// `fmi3GetInt32`.
///
/// # Safety
/// As FMI 3.0 defines.
pub unsafe fn get_int32<M: Model>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    n: usize,
    v: *mut i32,
    nv: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { get_values::<M, i32>(c, VarType::Integer, "fmi3GetInt32", vr, n, v, nv, |x| x as i32) }
}

/// `fmi3GetBoolean`.
///
/// # Safety
/// As FMI 3.0 defines.
pub unsafe fn get_boolean<M: Model>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    n: usize,
    v: *mut Fmi3Boolean,
    nv: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { get_values::<M, Fmi3Boolean>(c, VarType::Boolean, "fmi3GetBoolean", vr, n, v, nv, |x| u8::from(x != 0.0)) }
}

/// `fmi3SetFloat64`.
///
/// # Safety
/// As FMI 3.0 defines.
pub unsafe fn set_float64<M: Model>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    n: usize,
    v: *const f64,
    nv: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { set_values::<M, f64>(c, VarType::Real, "fmi3SetFloat64", vr, n, v, nv, |x| x) }
}

/// `fmi3SetInt32`.
///
/// # Safety
/// As FMI 3.0 defines.
pub unsafe fn set_int32<M: Model>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    n: usize,
    v: *const i32,
    nv: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { set_values::<M, i32>(c, VarType::Integer, "fmi3SetInt32", vr, n, v, nv, f64::from) }
}

/// `fmi3SetBoolean`.
///
/// # Safety
/// As FMI 3.0 defines.
pub unsafe fn set_boolean<M: Model>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    n: usize,
    v: *const Fmi3Boolean,
    nv: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        set_values::<M, Fmi3Boolean>(c, VarType::Boolean, "fmi3SetBoolean", vr, n, v, nv, |x| {
            if x != 0 { 1.0 } else { 0.0 }
        })
    }
}

/// The getters and setters of a type these FMUs have no variables of (`type_name` as in
/// the function's name: `Float32`, `Int8`, …, `String`, `Binary`, `Clock`): an empty call
/// succeeds, a value reference is refused with its variable's type; the values are never
/// touched.
///
/// # Safety
/// `c` is a live instance; `vr` readable for `n` elements.
pub unsafe fn other_type<M: Model>(
    c: Fmi3Instance,
    set: bool,
    type_name: &'static str,
    vr: *const Fmi3ValueReference,
    n: usize,
) -> Fmi3Status {
    let function = if set { "fmi3Set" } else { "fmi3Get" };
    let body = |i: &mut Instance<M>| {
        if i.check_array_len(function, "nValueReferences", n) != Status::Ok {
            return Status::Error;
        }
        // SAFETY: `vr` is readable for `n` elements when n > 0 (contract).
        match unsafe { slice(vr, n) } {
            Some(vrs) => i.other_type(set, type_name, vrs),
            None => {
                i.bad_argument(&format!("{function}{type_name}"), "valueReferences is NULL but nValueReferences > 0")
            }
        }
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, function, body) }
}
