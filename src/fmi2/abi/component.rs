//! The instance entry points (`fmi2Instantiate`, `fmi2FreeInstance` and every function on
//! a component but the FMU-state ones): look the component up, convert the arguments, run
//! the call on its [`Instance`] inside the panic guard.
//!
//! Owns: [`Component`] boxes (made in `fmi2Instantiate`, dropped in `fmi2FreeInstance`
//! with their states) and [`with`], the one way to reach an instance from a handle. Must
//! not hold any logic of its own: the calling sequence and all checks live in `instance/`;
//! the FMU-state functions live in `states.rs`.

use std::ffi::{c_int, c_void};

use super::guard::guarded;
use super::handles::{self, Kind, lookup, register, unregister};
use super::ptr::{CLogger, slice, slice_mut, text};
use super::states::drop_states;
use super::{Fmi2CallbackFunctions, Fmi2Component, Fmi2Status, Fmi2String, Fmi2ValueReference, token};
use crate::instance::{Call, Instance, Status};
use crate::model::Model;
use crate::vars::VarType;

struct Component<M: Model> {
    inst: Instance<M>,
}

/// Run `f` on the instance behind `c`, catching panics. A handle that is not a live
/// component of this model (NULL, freed, another FMU's, a state, garbage) is refused with
/// `fmi2Error` without being dereferenced (there is no instance to log to).
///
/// # Safety
/// The importer does not free `c` while the call runs, and calls one instance from one
/// thread at a time (FMI 2.0).
pub(super) unsafe fn with<M: Model>(
    c: Fmi2Component,
    function: &str,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> Fmi2Status {
    let Some(addr) = lookup::<M>(token(c), Kind::Component) else {
        return Status::Error as c_int;
    };
    let comp = addr as *mut Component<M>;
    // SAFETY: the registry holds only live components made by `instantiate` for this `M`
    // (Box::into_raw), removed before they are freed; per the contract no other call uses
    // this instance meanwhile.
    let inst = unsafe { &mut (*comp).inst };
    match guarded(|| f(inst)) {
        Ok(s) => s as c_int,
        Err(text) => {
            // SAFETY: the component is still allocated; the panic only unwound `f`.
            let inst = unsafe { &mut (*comp).inst };
            let _ = guarded(|| inst.panicked(function, &text));
            Status::Error as c_int
        }
    }
}

/// `fmi2Instantiate`.
///
/// # Safety
/// Arguments as defined by FMI 2.0: C strings NUL-terminated or NULL, `functions` NULL or
/// a valid `fmi2CallbackFunctions` that outlives the instance.
pub unsafe fn instantiate<M: Model>(
    name: Fmi2String,
    fmu_type: c_int,
    guid: Fmi2String,
    resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> Fmi2Component {
    let run = || {
        // SAFETY: `functions` is NULL or valid per the contract.
        let (logger, env) = match unsafe { functions.as_ref() } {
            Some(f) => (f.logger, f.component_environment),
            None => (None, std::ptr::null_mut()),
        };
        let sink = Box::new(CLogger { logger, env });
        // SAFETY: strings are NULL or NUL-terminated per the contract.
        let name = unsafe { text(name) }.map(|s| s.into_owned()).unwrap_or_default();
        // SAFETY: as above.
        let guid = unsafe { text(guid) }.map(|s| s.into_owned()).unwrap_or_default();
        // SAFETY: as above.
        let resources = unsafe { text(resource_location) }.map(|s| s.into_owned());
        let inst = Instance::<M>::instantiate(&name, fmu_type, &guid, resources.as_deref(), logging_on != 0, sink)?;
        let boxed = Box::into_raw(Box::new(Component { inst }));
        match register::<M>(Kind::Component, boxed as usize, 0) {
            Some(t) => Some(t as usize as *mut c_void),
            None => {
                // SAFETY: made just above and never handed out: dropped once.
                let comp = unsafe { Box::from_raw(boxed) };
                let _ = comp.inst.bad_argument(
                    "fmi2Instantiate",
                    &format!(
                        "{} FMU instances and states are live in this process, the most this library holds; \
                         free some (fmi2FreeInstance, fmi2FreeFMUstate) first",
                        handles::CAPACITY
                    ),
                );
                None
            }
        }
    };
    guarded(run).ok().flatten().unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`: a handle that is not a live component of this model is ignored.
///
/// # Safety
/// The importer does not use `c` in another call meanwhile; it is invalid afterwards.
pub unsafe fn free_instance<M: Model>(c: Fmi2Component) {
    let Some(addr) = unregister::<M>(token(c), Kind::Component) else {
        return;
    };
    // The instance's FMU states go with it ("frees all the allocated memory"): their
    // tokens are refused from now on, like any freed handle.
    let states = handles::unregister_states_of::<M>(token(c));
    let _ = guarded(|| {
        // SAFETY: made by `instantiate` (Box::into_raw) and just removed from the registry,
        // so it is dropped exactly once and no later call reaches it.
        let comp = unsafe { Box::from_raw(addr as *mut Component<M>) };
        comp.inst.free();
        drop(comp);
        // SAFETY: the instance's states, made by `new_state::<M>` and just removed from the
        // registry.
        unsafe { drop_states::<M>(states) };
    });
}

macro_rules! forward {
    ($(#[$m:meta])* $fname:ident, $cname:literal, |$i:ident $(, $arg:ident : $ty:ty)*| $body:expr) => {
        $(#[$m])*
        ///
        /// # Safety
        /// `c` is a live component of this FMU; pointer arguments as FMI 2.0 defines them.
        pub unsafe fn $fname<M: Model>(c: Fmi2Component $(, $arg: $ty)*) -> Fmi2Status {
            let body = |$i: &mut Instance<M>| $body;
            // SAFETY: forwarded contract (a handle that is not a live component is refused).
            unsafe { with::<M>(c, $cname, body) }
        }
    };
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// `c` is a live component; `categories` points to `n` C strings when `n > 0`.
pub unsafe fn set_debug_logging<M: Model>(
    c: Fmi2Component,
    logging_on: c_int,
    n: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    let body = |i: &mut Instance<M>| {
        if i.check_array_len("fmi2SetDebugLogging", "nCategories", n) != Status::Ok {
            return Status::Error;
        }
        // SAFETY: `categories` points to `n` C strings when n > 0 (contract).
        let Some(ptrs) = (unsafe { slice(categories, n) }) else {
            return i.bad_argument("fmi2SetDebugLogging", "categories is NULL but nCategories > 0");
        };
        let mut names = Vec::with_capacity(n);
        for &p in ptrs {
            // SAFETY: each is NULL or a NUL-terminated string (contract).
            match unsafe { text(p) } {
                Some(s) => names.push(s.into_owned()),
                None => return i.bad_argument("fmi2SetDebugLogging", "a category name is NULL"),
            }
        }
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        i.set_debug_logging(logging_on != 0, &refs)
    };
    // SAFETY: forwarded contract (a handle that is not a live component is refused).
    unsafe { with::<M>(c, "fmi2SetDebugLogging", body) }
}

forward!(
    /// `fmi2SetupExperiment`.
    setup_experiment, "fmi2SetupExperiment",
    |i, tol_defined: c_int, tol: f64, start: f64, stop_defined: c_int, stop: f64|
    i.setup_experiment((tol_defined != 0).then_some(tol), start, (stop_defined != 0).then_some(stop))
);
forward!(
    /// `fmi2EnterInitializationMode`.
    enter_initialization_mode, "fmi2EnterInitializationMode", |i| i.enter_initialization_mode()
);
forward!(
    /// `fmi2ExitInitializationMode`.
    exit_initialization_mode, "fmi2ExitInitializationMode", |i| i.exit_initialization_mode()
);
forward!(
    /// `fmi2Terminate`.
    terminate, "fmi2Terminate", |i| i.terminate()
);
forward!(
    /// `fmi2Reset`.
    reset, "fmi2Reset", |i| i.reset()
);
forward!(
    /// `fmi2DoStep`.
    do_step, "fmi2DoStep", |i, t: f64, h: f64, no_prior: c_int| i.do_step(t, h, no_prior != 0)
);
forward!(
    /// `fmi2CancelStep`.
    cancel_step, "fmi2CancelStep",
    |i| i.unsupported(Call::CancelStep, "fmi2CancelStep", "this FMU has no asynchronous steps (canRunAsynchronuously = false)")
);
forward!(
    /// `fmi2SetRealInputDerivatives`.
    set_real_input_derivatives, "fmi2SetRealInputDerivatives",
    |i, _vr: *const Fmi2ValueReference, _n: usize, _order: *const c_int, _v: *const f64|
    i.unsupported(Call::SetInputDerivatives, "fmi2SetRealInputDerivatives", "canInterpolateInputs = false")
);
forward!(
    /// `fmi2GetRealOutputDerivatives`.
    get_real_output_derivatives, "fmi2GetRealOutputDerivatives",
    |i, _vr: *const Fmi2ValueReference, _n: usize, _order: *const c_int, _v: *mut f64|
    i.unsupported(Call::GetOutputDerivatives, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder = 0")
);
forward!(
    /// `fmi2GetDirectionalDerivative`.
    get_directional_derivative, "fmi2GetDirectionalDerivative",
    |i, _u: *const Fmi2ValueReference, _nu: usize, _z: *const Fmi2ValueReference, _nz: usize, _dv: *const f64, _dz: *mut f64|
    i.unsupported(Call::DirectionalDerivative, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative = false")
);

const DO_STEP_STATUS: c_int = 0;
const PENDING_STATUS: c_int = 1;
const LAST_SUCCESSFUL_TIME: c_int = 2;
const TERMINATED: c_int = 3;

forward!(
    /// `fmi2GetStatus`.
    get_status, "fmi2GetStatus",
    |i, kind: c_int, _value: *mut c_int| match kind {
        DO_STEP_STATUS => i.unsupported(Call::GetStatus, "fmi2GetStatus", "fmi2DoStep never returns fmi2Pending in this FMU"),
        _ => i.status_not_available("fmi2GetStatus", kind),
    }
);
forward!(
    /// `fmi2GetStringStatus`.
    get_string_status, "fmi2GetStringStatus",
    |i, kind: c_int, _value: *mut Fmi2String| match kind {
        PENDING_STATUS => i.unsupported(Call::GetStatus, "fmi2GetStringStatus", "fmi2DoStep never returns fmi2Pending in this FMU"),
        _ => i.status_not_available("fmi2GetStringStatus", kind),
    }
);
forward!(
    /// `fmi2GetIntegerStatus`.
    get_integer_status, "fmi2GetIntegerStatus",
    |i, kind: c_int, _value: *mut c_int| i.status_not_available("fmi2GetIntegerStatus", kind)
);

/// `fmi2GetRealStatus`.
///
/// # Safety
/// `c` is a live component; `value` writable.
pub unsafe fn get_real_status<M: Model>(c: Fmi2Component, kind: c_int, value: *mut f64) -> Fmi2Status {
    let body = |i: &mut Instance<M>| {
        if kind != LAST_SUCCESSFUL_TIME {
            return i.status_not_available("fmi2GetRealStatus", kind);
        }
        // SAFETY: `value` is NULL or writable (contract).
        let Some(value) = (unsafe { value.as_mut() }) else {
            return i.bad_argument("fmi2GetRealStatus", "value is NULL");
        };
        match i.last_successful_time() {
            Ok(t) => {
                *value = t;
                Status::Ok
            }
            Err(s) => s,
        }
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi2GetRealStatus", body) }
}

/// `fmi2GetBooleanStatus`.
///
/// # Safety
/// `c` is a live component; `value` writable.
pub unsafe fn get_boolean_status<M: Model>(c: Fmi2Component, kind: c_int, value: *mut c_int) -> Fmi2Status {
    let body = |i: &mut Instance<M>| {
        if kind != TERMINATED {
            return i.status_not_available("fmi2GetBooleanStatus", kind);
        }
        // SAFETY: `value` is NULL or writable (contract).
        let Some(value) = (unsafe { value.as_mut() }) else {
            return i.bad_argument("fmi2GetBooleanStatus", "value is NULL");
        };
        match i.terminated_status() {
            Ok(b) => {
                *value = c_int::from(b);
                Status::Ok
            }
            Err(s) => s,
        }
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi2GetBooleanStatus", body) }
}

/// Shared body of `fmi2Get{Real,Integer,Boolean}`.
///
/// # Safety
/// `vr` readable and `out` writable for `n` elements.
unsafe fn get_values<M: Model, T: Copy>(
    c: Fmi2Component,
    ty: VarType,
    function: &'static str,
    vr: *const Fmi2ValueReference,
    n: usize,
    out: *mut T,
    convert: impl Fn(f64) -> T,
) -> Fmi2Status {
    let body = |i: &mut Instance<M>| {
        if i.check_array_len(function, "nvr", n) != Status::Ok {
            return Status::Error;
        }
        // SAFETY: `vr` is readable for `n` elements when n > 0 (contract).
        let vrs = unsafe { slice(vr, n) };
        // SAFETY: `out` is writable for `n` elements when n > 0 (contract).
        let out = unsafe { slice_mut(out, n) };
        let (Some(vrs), Some(out)) = (vrs, out) else {
            return i.bad_argument(function, "vr[] or value[] is NULL but nvr > 0");
        };
        i.get(ty, vrs, |k, v| out[k] = convert(v))
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, function, body) }
}

/// Shared body of `fmi2Set{Real,Integer,Boolean}`.
///
/// # Safety
/// `vr` and `values` readable for `n` elements.
unsafe fn set_values<M: Model, T: Copy>(
    c: Fmi2Component,
    ty: VarType,
    function: &'static str,
    vr: *const Fmi2ValueReference,
    n: usize,
    values: *const T,
    convert: impl Fn(T) -> f64,
) -> Fmi2Status {
    let body = |i: &mut Instance<M>| {
        if i.check_array_len(function, "nvr", n) != Status::Ok {
            return Status::Error;
        }
        // SAFETY: `vr` is readable for `n` elements when n > 0 (contract).
        let vrs = unsafe { slice(vr, n) };
        // SAFETY: `values` is readable for `n` elements when n > 0 (contract).
        let vals = unsafe { slice(values, n) };
        let (Some(vrs), Some(vals)) = (vrs, vals) else {
            return i.bad_argument(function, "vr[] or value[] is NULL but nvr > 0");
        };
        i.set(ty, vrs, |k| convert(vals[k]))
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, function, body) }
}

/// `fmi2GetReal`.
///
/// # Safety
/// As FMI 2.0 defines.
pub unsafe fn get_real<M: Model>(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut f64) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { get_values::<M, f64>(c, VarType::Real, "fmi2GetReal", vr, n, v, |x| x) }
}

/// `fmi2GetInteger`.
///
/// # Safety
/// As FMI 2.0 defines.
pub unsafe fn get_integer<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    v: *mut c_int,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { get_values::<M, c_int>(c, VarType::Integer, "fmi2GetInteger", vr, n, v, |x| x as c_int) }
}

/// `fmi2GetBoolean`.
///
/// # Safety
/// As FMI 2.0 defines.
pub unsafe fn get_boolean<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    v: *mut c_int,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { get_values::<M, c_int>(c, VarType::Boolean, "fmi2GetBoolean", vr, n, v, |x| c_int::from(x != 0.0)) }
}

/// `fmi2SetReal`.
///
/// # Safety
/// As FMI 2.0 defines.
pub unsafe fn set_real<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    v: *const f64,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { set_values::<M, f64>(c, VarType::Real, "fmi2SetReal", vr, n, v, |x| x) }
}

/// `fmi2SetInteger`.
///
/// # Safety
/// As FMI 2.0 defines.
pub unsafe fn set_integer<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    v: *const c_int,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { set_values::<M, c_int>(c, VarType::Integer, "fmi2SetInteger", vr, n, v, f64::from) }
}

/// `fmi2SetBoolean`.
///
/// # Safety
/// As FMI 2.0 defines.
pub unsafe fn set_boolean<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    v: *const c_int,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        set_values::<M, c_int>(c, VarType::Boolean, "fmi2SetBoolean", vr, n, v, |x| if x != 0 { 1.0 } else { 0.0 })
    }
}

forward!(
    /// `fmi2GetString` (no String variables: only empty calls succeed).
    get_string, "fmi2GetString",
    |i, vr: *const Fmi2ValueReference, n: usize, _v: *mut Fmi2String| {
        if i.check_array_len("fmi2GetString", "nvr", n) != Status::Ok {
            return Status::Error;
        }
        // SAFETY: `vr` is readable for `n` elements when n > 0 (contract).
        match unsafe { slice(vr, n) } {
            Some(vrs) => i.strings(false, vrs),
            None => i.bad_argument("fmi2GetString", "vr[] is NULL but nvr > 0"),
        }
    }
);
forward!(
    /// `fmi2SetString` (no String variables: only empty calls succeed).
    set_string, "fmi2SetString",
    |i, vr: *const Fmi2ValueReference, n: usize, _v: *const Fmi2String| {
        if i.check_array_len("fmi2SetString", "nvr", n) != Status::Ok {
            return Status::Error;
        }
        // SAFETY: `vr` is readable for `n` elements when n > 0 (contract).
        match unsafe { slice(vr, n) } {
            Some(vrs) => i.strings(true, vrs),
            None => i.bad_argument("fmi2SetString", "vr[] is NULL but nvr > 0"),
        }
    }
);
