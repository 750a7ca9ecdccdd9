//! The exporter's FMI 2.0 C ABI: one generic set of `fmi2*` entry points, instantiated for a
//! model by [`export_fmi2!`](crate::export_fmi2) in that model's cdylib crate. (The importer
//! side, used by the master and the tests, is the crate `csifoc-fmi2-import`.)
//!
//! Owns: every `unsafe` block of the FMU side — converting raw pointers and C strings to
//! Rust values, the component and FMU-state boxes, the C types shared with the importer — and
//! the `catch_unwind` that keeps panics from crossing into the importer. Must not hold
//! any logic of its own: the calling sequence and all checks live in `instance.rs`.

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use super::instance::{Call, Instance, LogSink, Snapshot, Status};
use super::model::Model;
use super::vars::VarType;

/// `fmi2Component`.
pub type Fmi2Component = *mut c_void;
/// `fmi2FMUstate`.
pub type Fmi2FmuState = *mut c_void;
/// `fmi2ValueReference`.
pub type Fmi2ValueReference = c_uint;
/// `fmi2Status` as returned over the ABI.
pub type Fmi2Status = c_int;
/// `fmi2String`.
pub type Fmi2String = *const c_char;
/// `fmi2CallbackLogger` (variadic: the message is a printf format).
pub type Fmi2CallbackLogger = unsafe extern "C" fn(*mut c_void, Fmi2String, c_int, Fmi2String, Fmi2String, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct Fmi2CallbackFunctions {
    /// Logger (may be NULL: then nothing is logged).
    pub logger: Option<Fmi2CallbackLogger>,
    /// Not used (`canNotUseMemoryManagementFunctions = true`).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// Not used.
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// Not used (no asynchronous steps).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    /// Passed back to the logger unchanged.
    pub component_environment: *mut c_void,
}

const COMPONENT_MAGIC: u64 = 0x4353_4946_4f43_4932; // "CSIFOCI2"
const STATE_MAGIC: u64 = 0x4353_4946_4f43_5332; // "CSIFOCS2"
const DEAD: u64 = 0xdead_dead_dead_dead;

/// `fmi2GetTypesPlatform`'s answer.
pub static TYPES_PLATFORM: &CStr = c"default";
/// `fmi2GetVersion`'s answer.
pub static VERSION: &CStr = c"2.0";

struct CLogger {
    logger: Option<Fmi2CallbackLogger>,
    env: *mut c_void,
}

// SAFETY: the componentEnvironment pointer is opaque to the FMU and only handed back to
// the importer's logger, on whichever thread the importer calls the instance from; the
// standard makes the importer responsible for it.
unsafe impl Send for CLogger {}

fn c_text(s: &str) -> CString {
    CString::new(s.replace('\0', "\\0")).expect("NULs replaced")
}

impl LogSink for CLogger {
    fn log(&self, instance_name: &str, status: Status, category: &str, message: &str) {
        let Some(logger) = self.logger else { return };
        let name = c_text(instance_name);
        let cat = c_text(category);
        // the importer treats the message as a printf format: escape '%'
        let msg = c_text(&message.replace('%', "%%"));
        // SAFETY: the logger was given by the importer in fmi2Instantiate; all strings are
        // valid NUL-terminated for the duration of the call; no variadic arguments follow
        // because the message contains no conversion.
        unsafe { logger(self.env, name.as_ptr(), status as c_int, cat.as_ptr(), msg.as_ptr()) };
    }
}

#[repr(C)]
struct Component<M: Model> {
    magic: u64,
    inst: Instance<M>,
}

#[repr(C)]
struct StateBox<M: Model> {
    magic: u64,
    snapshot: Snapshot<M>,
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// Run `f` on the instance behind `c`, catching panics.
///
/// # Safety
/// `c` must be NULL or a pointer returned by [`instantiate`] for the same `M` and not yet
/// freed.
unsafe fn with<M: Model>(c: Fmi2Component, function: &str, f: impl FnOnce(&mut Instance<M>) -> Status) -> Fmi2Status {
    if c.is_null() {
        return Status::Error as c_int;
    }
    let comp = c as *mut Component<M>;
    // SAFETY: per this function's contract `comp` points to a live Component<M>; the magic
    // check catches pointers of freed instances and of other FMUs' components.
    if unsafe { (*comp).magic } != COMPONENT_MAGIC {
        return Status::Error as c_int;
    }
    // SAFETY: as above; the importer calls one instance from one thread at a time.
    let inst = unsafe { &mut (*comp).inst };
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(s) => s as c_int,
        Err(p) => {
            // SAFETY: the component is still allocated; the panic only unwound `f`.
            let inst = unsafe { &mut (*comp).inst };
            let text = panic_text(&*p);
            let _ = catch_unwind(AssertUnwindSafe(|| inst.panicked(function, &text)));
            Status::Error as c_int
        }
    }
}

/// # Safety
/// `p` is NULL or a NUL-terminated C string valid for the call.
unsafe fn text<'a>(p: Fmi2String) -> Option<std::borrow::Cow<'a, str>> {
    if p.is_null() {
        None
    } else {
        // SAFETY: per the contract, `p` is a valid NUL-terminated string.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy())
    }
}

/// # Safety
/// `p` points to `n` readable elements when `n > 0`.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: per the contract.
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// # Safety
/// `p` points to `n` writable elements when `n > 0`.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: per the contract.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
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
        Some(Box::into_raw(Box::new(Component { magic: COMPONENT_MAGIC, inst })) as Fmi2Component)
    };
    catch_unwind(AssertUnwindSafe(run)).ok().flatten().unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` is NULL or a live component of this FMU; it is invalid afterwards.
pub unsafe fn free_instance<M: Model>(c: Fmi2Component) {
    if c.is_null() {
        return;
    }
    let comp = c as *mut Component<M>;
    // SAFETY: `comp` is a live component per the contract (checked by its magic).
    if unsafe { (*comp).magic } != COMPONENT_MAGIC {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: as above; the box was made by `instantiate` and is dropped once, the
        // magic is cleared first so a second free is ignored.
        unsafe {
            (*comp).inst.free();
            (*comp).magic = DEAD;
            drop(Box::from_raw(comp));
        }
    }));
}

macro_rules! forward {
    ($(#[$m:meta])* $fname:ident, $cname:literal, |$i:ident $(, $arg:ident : $ty:ty)*| $body:expr) => {
        $(#[$m])*
        ///
        /// # Safety
        /// `c` is a live component of this FMU; pointer arguments as FMI 2.0 defines them.
        pub unsafe fn $fname<M: Model>(c: Fmi2Component $(, $arg: $ty)*) -> Fmi2Status {
            // SAFETY: forwarded contract.
            unsafe { with::<M>(c, $cname, |$i: &mut Instance<M>| $body) }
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
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, "fmi2SetDebugLogging", |i| {
            let Some(ptrs) = slice(categories, n) else {
                return i.bad_argument("fmi2SetDebugLogging", "categories is NULL but nCategories > 0");
            };
            let mut names = Vec::with_capacity(n);
            for &p in ptrs {
                match text(p) {
                    Some(s) => names.push(s.into_owned()),
                    None => return i.bad_argument("fmi2SetDebugLogging", "a category name is NULL"),
                }
            }
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            i.set_debug_logging(logging_on != 0, &refs)
        })
    }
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
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, "fmi2GetRealStatus", |i| {
            if kind != LAST_SUCCESSFUL_TIME {
                return i.status_not_available("fmi2GetRealStatus", kind);
            }
            if value.is_null() {
                return i.bad_argument("fmi2GetRealStatus", "value is NULL");
            }
            match i.last_successful_time() {
                Ok(t) => {
                    *value = t;
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// `fmi2GetBooleanStatus`.
///
/// # Safety
/// `c` is a live component; `value` writable.
pub unsafe fn get_boolean_status<M: Model>(c: Fmi2Component, kind: c_int, value: *mut c_int) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, "fmi2GetBooleanStatus", |i| {
            if kind != TERMINATED {
                return i.status_not_available("fmi2GetBooleanStatus", kind);
            }
            if value.is_null() {
                return i.bad_argument("fmi2GetBooleanStatus", "value is NULL");
            }
            match i.terminated_status() {
                Ok(b) => {
                    *value = c_int::from(b);
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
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
    convert: fn(f64) -> T,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, function, |i| {
            let (Some(vrs), Some(out)) = (slice(vr, n), slice_mut(out, n)) else {
                return i.bad_argument(function, "vr[] or value[] is NULL but nvr > 0");
            };
            let mut buf = vec![0.0; n];
            let s = i.get(ty, vrs, &mut buf);
            if s <= Status::Warning {
                for (o, v) in out.iter_mut().zip(buf) {
                    *o = convert(v);
                }
            }
            s
        })
    }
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
    convert: fn(T) -> f64,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, function, |i| {
            let (Some(vrs), Some(vals)) = (slice(vr, n), slice(values, n)) else {
                return i.bad_argument(function, "vr[] or value[] is NULL but nvr > 0");
            };
            let buf: Vec<f64> = vals.iter().map(|&v| convert(v)).collect();
            i.set(ty, vrs, &buf)
        })
    }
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
    |i, vr: *const Fmi2ValueReference, n: usize, _v: *mut Fmi2String| match slice(vr, n) {
        Some(vrs) => i.strings(false, vrs),
        None => i.bad_argument("fmi2GetString", "vr[] is NULL but nvr > 0"),
    }
);
forward!(
    /// `fmi2SetString` (no String variables: only empty calls succeed).
    set_string, "fmi2SetString",
    |i, vr: *const Fmi2ValueReference, n: usize, _v: *const Fmi2String| match slice(vr, n) {
        Some(vrs) => i.strings(true, vrs),
        None => i.bad_argument("fmi2SetString", "vr[] is NULL but nvr > 0"),
    }
);

/// # Safety
/// `s` is NULL or any pointer; it is only dereferenced after the magic check, which the
/// importer's pointer must pass to be one of ours.
unsafe fn state_ref<'a, M: Model>(s: Fmi2FmuState) -> Option<&'a mut StateBox<M>> {
    let b = s as *mut StateBox<M>;
    // SAFETY: per the contract: NULL is refused, a live StateBox has the magic.
    unsafe { b.as_mut() }.filter(|b| b.magic == STATE_MAGIC)
}

/// `fmi2GetFMUstate`: a new state, or the one `*state` points to overwritten.
///
/// # Safety
/// `state` writable; `*state` NULL or a state of this FMU.
pub unsafe fn get_fmu_state<M: Model>(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, "fmi2GetFMUstate", |i| {
            let Some(slot) = state.as_mut() else {
                return i.bad_argument("fmi2GetFMUstate", "FMUstate is NULL");
            };
            let snapshot = match i.get_state() {
                Ok(s) => s,
                Err(s) => return s,
            };
            match state_ref::<M>(*slot) {
                Some(existing) => existing.snapshot = snapshot,
                None => *slot = Box::into_raw(Box::new(StateBox { magic: STATE_MAGIC, snapshot })) as Fmi2FmuState,
            }
            Status::Ok
        })
    }
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `state` a state of this FMU.
pub unsafe fn set_fmu_state<M: Model>(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, "fmi2SetFMUstate", |i| match state_ref::<M>(state) {
            Some(b) => i.set_state(&b.snapshot),
            None => i.bad_argument("fmi2SetFMUstate", "FMUstate is NULL or not a state of this FMU"),
        })
    }
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL.
///
/// # Safety
/// `state` writable; `*state` NULL or a state of this FMU.
pub unsafe fn free_fmu_state<M: Model>(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, "fmi2FreeFMUstate", |i| {
            let s = i.state_call("fmi2FreeFMUstate");
            if s != Status::Ok {
                return s;
            }
            let Some(slot) = state.as_mut() else {
                return i.bad_argument("fmi2FreeFMUstate", "FMUstate is NULL");
            };
            if slot.is_null() {
                return Status::Ok;
            }
            match state_ref::<M>(*slot) {
                Some(b) => {
                    b.magic = DEAD;
                    drop(Box::from_raw(b as *mut StateBox<M>));
                    *slot = std::ptr::null_mut();
                    Status::Ok
                }
                None => i.bad_argument("fmi2FreeFMUstate", "*FMUstate is not a state of this FMU"),
            }
        })
    }
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `state` a state of this FMU; `size` writable.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, "fmi2SerializedFMUstateSize", |i| {
            let s = i.state_call("fmi2SerializedFMUstateSize");
            if s != Status::Ok {
                return s;
            }
            let (Some(b), Some(size)) = (state_ref::<M>(state), size.as_mut()) else {
                return i.bad_argument(
                    "fmi2SerializedFMUstateSize",
                    "FMUstate is not a state of this FMU, or size is NULL",
                );
            };
            match i.serialize(&b.snapshot) {
                Ok(bytes) => {
                    *size = bytes.len();
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// `state` a state of this FMU; `bytes` writable for `size` bytes.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: Fmi2Component,
    state: Fmi2FmuState,
    bytes: *mut c_char,
    size: usize,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, "fmi2SerializeFMUstate", |i| {
            let s = i.state_call("fmi2SerializeFMUstate");
            if s != Status::Ok {
                return s;
            }
            let Some(b) = state_ref::<M>(state) else {
                return i.bad_argument("fmi2SerializeFMUstate", "FMUstate is not a state of this FMU");
            };
            let data = match i.serialize(&b.snapshot) {
                Ok(d) => d,
                Err(s) => return s,
            };
            if size < data.len() {
                return i.bad_argument(
                    "fmi2SerializeFMUstate",
                    &format!(
                        "the buffer has {size} bytes but the state needs {} (ask fmi2SerializedFMUstateSize)",
                        data.len()
                    ),
                );
            }
            let Some(out) = slice_mut(bytes as *mut u8, data.len()) else {
                return i.bad_argument("fmi2SerializeFMUstate", "serializedState is NULL");
            };
            out.copy_from_slice(&data);
            Status::Ok
        })
    }
}

/// `fmi2DeSerializeFMUstate`.
///
/// # Safety
/// `bytes` readable for `size` bytes; `state` writable, `*state` NULL or a state of this FMU.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: Fmi2Component,
    bytes: *const c_char,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, "fmi2DeSerializeFMUstate", |i| {
            let (Some(data), Some(slot)) = (slice(bytes as *const u8, size), state.as_mut()) else {
                return i.bad_argument("fmi2DeSerializeFMUstate", "serializedState or FMUstate is NULL");
            };
            let snapshot = match i.deserialize(data) {
                Ok(s) => s,
                Err(s) => return s,
            };
            match state_ref::<M>(*slot) {
                Some(existing) => existing.snapshot = snapshot,
                None => *slot = Box::into_raw(Box::new(StateBox { magic: STATE_MAGIC, snapshot })) as Fmi2FmuState,
            }
            Status::Ok
        })
    }
}

/// Export the FMI 2.0 Co-Simulation entry points of one model from a cdylib crate:
/// `csifoc_fmi2::export_fmi2!(csifoc_models::plant::PlantModel);`
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        mod fmi2_exports {
            #![allow(non_snake_case, unused_imports, clippy::missing_safety_doc)]
            use super::*;
            use std::ffi::{c_char, c_int};
            use $crate::abi::{
                self, Fmi2CallbackFunctions, Fmi2Component, Fmi2FmuState, Fmi2Status, Fmi2String, Fmi2ValueReference,
            };
            type M = $model;

            // SAFETY (all functions below): each forwards its arguments unchanged to the generic
            // implementation in csifoc_fmi2::abi, whose contract is the FMI 2.0 standard that
            // the importer follows; each catches panics before returning.

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                abi::TYPES_PLATFORM.as_ptr()
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                abi::VERSION.as_ptr()
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: Fmi2Component,
                on: c_int,
                n: usize,
                cats: *const Fmi2String,
            ) -> Fmi2Status {
                unsafe { abi::set_debug_logging::<M>(c, on, n, cats) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: Fmi2String,
                ty: c_int,
                guid: Fmi2String,
                res: Fmi2String,
                f: *const Fmi2CallbackFunctions,
                visible: c_int,
                logging: c_int,
            ) -> Fmi2Component {
                unsafe { abi::instantiate::<M>(name, ty, guid, res, f, visible, logging) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
                unsafe { abi::free_instance::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: Fmi2Component,
                td: c_int,
                tol: f64,
                t0: f64,
                sd: c_int,
                t1: f64,
            ) -> Fmi2Status {
                unsafe { abi::setup_experiment::<M>(c, td, tol, t0, sd, t1) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
                unsafe { abi::enter_initialization_mode::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
                unsafe { abi::exit_initialization_mode::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
                unsafe { abi::terminate::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
                unsafe { abi::reset::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut f64,
            ) -> Fmi2Status {
                unsafe { abi::get_real::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut c_int,
            ) -> Fmi2Status {
                unsafe { abi::get_integer::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut c_int,
            ) -> Fmi2Status {
                unsafe { abi::get_boolean::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut Fmi2String,
            ) -> Fmi2Status {
                unsafe { abi::get_string::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const f64,
            ) -> Fmi2Status {
                unsafe { abi::set_real::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const c_int,
            ) -> Fmi2Status {
                unsafe { abi::set_integer::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const c_int,
            ) -> Fmi2Status {
                unsafe { abi::set_boolean::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const Fmi2String,
            ) -> Fmi2Status {
                unsafe { abi::set_string::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, s: *mut Fmi2FmuState) -> Fmi2Status {
                unsafe { abi::get_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, s: Fmi2FmuState) -> Fmi2Status {
                unsafe { abi::set_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, s: *mut Fmi2FmuState) -> Fmi2Status {
                unsafe { abi::free_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: Fmi2Component,
                s: Fmi2FmuState,
                size: *mut usize,
            ) -> Fmi2Status {
                unsafe { abi::serialized_fmu_state_size::<M>(c, s, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: Fmi2Component,
                s: Fmi2FmuState,
                b: *mut c_char,
                size: usize,
            ) -> Fmi2Status {
                unsafe { abi::serialize_fmu_state::<M>(c, s, b, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: Fmi2Component,
                b: *const c_char,
                size: usize,
                s: *mut Fmi2FmuState,
            ) -> Fmi2Status {
                unsafe { abi::deserialize_fmu_state::<M>(c, b, size, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: Fmi2Component,
                u: *const Fmi2ValueReference,
                nu: usize,
                z: *const Fmi2ValueReference,
                nz: usize,
                dv: *const f64,
                dz: *mut f64,
            ) -> Fmi2Status {
                unsafe { abi::get_directional_derivative::<M>(c, u, nu, z, nz, dv, dz) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                order: *const c_int,
                v: *const f64,
            ) -> Fmi2Status {
                unsafe { abi::set_real_input_derivatives::<M>(c, vr, n, order, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                order: *const c_int,
                v: *mut f64,
            ) -> Fmi2Status {
                unsafe { abi::get_real_output_derivatives::<M>(c, vr, n, order, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DoStep(c: Fmi2Component, t: f64, h: f64, no_prior: c_int) -> Fmi2Status {
                unsafe { abi::do_step::<M>(c, t, h, no_prior) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
                unsafe { abi::cancel_step::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStatus(c: Fmi2Component, k: c_int, v: *mut c_int) -> Fmi2Status {
                unsafe { abi::get_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(c: Fmi2Component, k: c_int, v: *mut f64) -> Fmi2Status {
                unsafe { abi::get_real_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Fmi2Component, k: c_int, v: *mut c_int) -> Fmi2Status {
                unsafe { abi::get_integer_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Fmi2Component, k: c_int, v: *mut c_int) -> Fmi2Status {
                unsafe { abi::get_boolean_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStringStatus(c: Fmi2Component, k: c_int, v: *mut Fmi2String) -> Fmi2Status {
                unsafe { abi::get_string_status::<M>(c, k, v) }
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use std::ffi::CString;

    use serde::{Deserialize, Serialize};

    use super::*;
    use crate::{DefaultExperiment, ModelInfo, StepLog, Values, VarDecl};

    crate::variables! {
        enum PanicVar {
            x = real_input(0.0, ""),
            y = real_output(""),
        }
    }

    /// A model whose step panics when its input is positive.
    #[derive(Clone, Serialize, Deserialize)]
    struct PanicModel;

    const INFO: ModelInfo = ModelInfo {
        model_identifier: "PanicModel",
        description: "test",
        version: "0",
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 0.1 },
        notes_html: String::new,
    };

    impl Model for PanicModel {
        fn info() -> &'static ModelInfo {
            &INFO
        }
        fn variables() -> &'static [VarDecl] {
            PanicVar::TABLE
        }
        fn initialize(_: &Values, _: f64, _: &mut StepLog) -> Result<Self, String> {
            Ok(PanicModel)
        }
        fn write_outputs(&self, v: &mut Values) {
            v.set_real(PanicVar::y, 1.0);
        }
        fn do_step(&mut self, _: f64, _: f64, v: &Values, _: &mut StepLog) -> Result<(), String> {
            assert!(v.real(PanicVar::x) <= 0.0, "boom: x > 0");
            Ok(())
        }
    }

    #[test]
    fn a_panic_in_the_model_returns_error_and_leaves_a_resettable_instance() {
        let name = CString::new("p").unwrap();
        let guid = CString::new(crate::description::guid::<PanicModel>()).unwrap();
        // SAFETY: valid C strings; no callbacks (NULL) means nothing is logged.
        let c = unsafe {
            instantiate::<PanicModel>(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0)
        };
        assert!(!c.is_null());
        let vr = [PanicVar::x as u32];
        // SAFETY: `c` is the live component made above; arrays hold one element.
        unsafe {
            assert_eq!(setup_experiment::<PanicModel>(c, 0, 0.0, 0.0, 0, 0.0), 0);
            assert_eq!(enter_initialization_mode::<PanicModel>(c), 0);
            assert_eq!(exit_initialization_mode::<PanicModel>(c), 0);
            assert_eq!(do_step::<PanicModel>(c, 0.0, 0.1, 1), 0);
            assert_eq!(set_real::<PanicModel>(c, vr.as_ptr(), 1, [1.0].as_ptr()), 0);
            assert_eq!(do_step::<PanicModel>(c, 0.1, 0.1, 1), Status::Error as c_int, "the panic becomes fmi2Error");
            assert_eq!(do_step::<PanicModel>(c, 0.1, 0.1, 1), Status::Error as c_int, "the instance is in Error");
            assert_eq!(reset::<PanicModel>(c), 0);
            assert_eq!(enter_initialization_mode::<PanicModel>(c), 0);
            assert_eq!(exit_initialization_mode::<PanicModel>(c), 0);
            assert_eq!(do_step::<PanicModel>(c, 0.0, 0.1, 1), 0, "after fmi2Reset the instance runs again");
            free_instance::<PanicModel>(c);
        }
    }
}
