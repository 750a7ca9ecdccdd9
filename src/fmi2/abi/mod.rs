//! The exporter's FMI 2.0 C ABI: one generic set of `fmi2*` entry points, instantiated for a
//! model by [`export_fmi2!`](crate::export_fmi2) in that model's cdylib crate. (The importer
//! side, used by the master and the tests, is the crate `csifoc-fmi2-import`.)
//!
//! Owns: every `unsafe` block of the FMU side — converting raw pointers and C strings to
//! Rust values, the component and FMU-state boxes and the registry of live handles, the C
//! types shared with the importer — and the `catch_unwind` (with its panic hook) that keeps
//! panics from crossing into the importer and their messages out of its stderr. Must not
//! hold any logic of its own: the calling sequence and all checks live in `instance.rs`.
//!
//! Handles. The `fmi2Component` and `fmi2FMUstate` values handed to the importer are not
//! addresses but tokens (`handles.rs`: model tag, kind, generation, slot). Every call
//! looks the token up, without a lock, before anything is dereferenced, so a freed handle
//! (even when the allocator hands the same address out again), a handle of another FMU
//! loaded in the same process, of another kind, or garbage is refused with `fmi2Error`.
//!
//! Panics. A panic inside an `fmi2*` call is caught before it reaches the importer and
//! becomes `fmi2Error` with the message logged through the importer's logger only. A
//! panic hook installed once per library prints nothing for panics raised inside an
//! `fmi2*` call of this library (a thread-local flag set by the wrapper) and hands every
//! other panic to the hook that was installed before it, so an importer written in Rust
//! keeps its own hook for its own panics.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, RefCell};
use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Once;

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

mod handles;

#[cfg(test)]
use handles::model_tag;
use handles::{Kind, lookup, register, unregister};

/// The token a handle carries (handles are tokens, not addresses: `handles.rs`).
fn token(handle: *mut c_void) -> u64 {
    handle as usize as u64
}

/// What a thread's `fmi2*` calls of this library keep, in one thread-local slot (one
/// lookup per call: in a shared library each costs a `__tls_get_addr`).
struct CallState {
    /// Set while this thread runs inside an `fmi2*` call of this library.
    inside: Cell<bool>,
    /// The message of the last panic raised inside an `fmi2*` call on this thread.
    panic_message: RefCell<Option<String>>,
}

thread_local! {
    static CALL: CallState = const { CallState { inside: Cell::new(false), panic_message: RefCell::new(None) } };
}

/// The panic hook's installation (once per library).
static HOOK: Once = Once::new();

/// Install, once per library, the panic hook described in the module documentation.
#[cold]
fn install_panic_hook() {
    if std::thread::panicking() {
        return; // set_hook may not be called while panicking; the next call installs it
    }
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if CALL.try_with(|c| c.inside.get()).unwrap_or(false) {
                let text = panic_text(info.payload());
                let message = match info.location() {
                    Some(at) => format!("{text} (at {at})"),
                    None => text,
                };
                let _ = CALL.try_with(|c| {
                    if let Ok(mut m) = c.panic_message.try_borrow_mut() {
                        *m = Some(message);
                    }
                });
            } else {
                previous(info);
            }
        }));
    });
}

/// Run `f` as the body of an `fmi2*` call: panics are caught, print nothing, and come
/// back as their message (which the hook left in [`CallState::panic_message`], taken
/// here, so the slot is empty again before the next call).
#[inline]
fn guarded<R>(f: impl FnOnce() -> R) -> Result<R, String> {
    if !HOOK.is_completed() {
        install_panic_hook();
    }
    CALL.with(|c| {
        let was_inside = c.inside.replace(true);
        let result = catch_unwind(AssertUnwindSafe(f));
        c.inside.set(was_inside);
        result.map_err(|payload| {
            c.panic_message.try_borrow_mut().ok().and_then(|mut m| m.take()).unwrap_or_else(|| panic_text(&*payload))
        })
    })
}

thread_local! {
    /// Heap allocations made by this thread through [`CountingAlloc`].
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// The system allocator, counting the allocations (alloc, alloc_zeroed, realloc) of each
/// thread: for tests and benchmarks that prove a hot path does not allocate. It is no
/// part of an FMU: a program (or a test binary) installs it with
/// `#[global_allocator] static A: CountingAlloc = CountingAlloc;` and reads
/// [`counted_allocations`].
pub struct CountingAlloc;

fn count_allocation() {
    // `try_with`: the slot may be gone while the thread exits
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

// SAFETY: every call is forwarded unchanged to `System`; the counter is a const-initialized
// thread-local `Cell<u64>` without destructor, whose access never allocates.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_allocation();
        // SAFETY: forwarded contract.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_allocation();
        // SAFETY: forwarded contract.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded contract.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_allocation();
        // SAFETY: forwarded contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations the calling thread made through [`CountingAlloc`] so far (0 when it is not
/// the global allocator).
pub fn counted_allocations() -> u64 {
    ALLOCATIONS.try_with(Cell::get).unwrap_or(0)
}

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
    CString::new(s.replace('\0', "\\0")).unwrap_or_default()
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

struct Component<M: Model> {
    inst: Instance<M>,
}

struct StateBox<M: Model> {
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

/// Run `f` on the instance behind `c`, catching panics. A handle that is not a live
/// component of this model (NULL, freed, another FMU's, a state, garbage) is refused with
/// `fmi2Error` without being dereferenced (there is no instance to log to).
///
/// # Safety
/// The importer does not free `c` while the call runs, and calls one instance from one
/// thread at a time (FMI 2.0).
unsafe fn with<M: Model>(c: Fmi2Component, function: &str, f: impl FnOnce(&mut Instance<M>) -> Status) -> Fmi2Status {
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
    let comp = addr as *mut Component<M>;
    // The instance's FMU states go with it ("frees all the allocated memory"): their
    // tokens are refused from now on, like any freed handle.
    let states = handles::unregister_states_of::<M>(token(c));
    let _ = guarded(|| {
        // SAFETY: the boxes were made by `instantiate` and `new_state::<M>` and were live in
        // the registry, from which they were just removed, so each is dropped exactly once
        // and no later call reaches it.
        unsafe {
            (*comp).inst.free();
            drop(Box::from_raw(comp));
            for addr in states {
                drop(Box::from_raw(addr as *mut StateBox<M>));
            }
        }
    });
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
            if i.check_array_len("fmi2SetDebugLogging", "nCategories", n) != Status::Ok {
                return Status::Error;
            }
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
    convert: impl Fn(f64) -> T,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, function, |i| {
            if i.check_array_len(function, "nvr", n) != Status::Ok {
                return Status::Error;
            }
            let (Some(vrs), Some(out)) = (slice(vr, n), slice_mut(out, n)) else {
                return i.bad_argument(function, "vr[] or value[] is NULL but nvr > 0");
            };
            i.get(ty, vrs, |k, v| out[k] = convert(v))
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
    convert: impl Fn(T) -> f64,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with::<M>(c, function, |i| {
            if i.check_array_len(function, "nvr", n) != Status::Ok {
                return Status::Error;
            }
            let (Some(vrs), Some(vals)) = (slice(vr, n), slice(values, n)) else {
                return i.bad_argument(function, "vr[] or value[] is NULL but nvr > 0");
            };
            i.set(ty, vrs, |k| convert(vals[k]))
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
    |i, vr: *const Fmi2ValueReference, n: usize, _v: *mut Fmi2String| {
        if i.check_array_len("fmi2GetString", "nvr", n) != Status::Ok {
            return Status::Error;
        }
        match slice(vr, n) {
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
        match slice(vr, n) {
            Some(vrs) => i.strings(true, vrs),
            None => i.bad_argument("fmi2SetString", "vr[] is NULL but nvr > 0"),
        }
    }
);

/// The state box behind a live state token of model `M`, or `None` (nothing is
/// dereferenced for a handle the registry does not hold).
///
/// # Safety
/// The importer does not free `s` while the call runs.
unsafe fn state_ref<'a, M: Model>(s: Fmi2FmuState) -> Option<&'a mut StateBox<M>> {
    let addr = lookup::<M>(token(s), Kind::State)?;
    // SAFETY: the registry holds only live boxes made by `new_state::<M>`, removed before
    // they are freed.
    Some(unsafe { &mut *(addr as *mut StateBox<M>) })
}

/// A new state box, registered; its token, or `None` (nothing kept) when the registry is
/// full.
fn new_state<M: Model>(owner: Fmi2Component, snapshot: Snapshot<M>) -> Option<Fmi2FmuState> {
    let boxed = Box::into_raw(Box::new(StateBox { snapshot }));
    match register::<M>(Kind::State, boxed as usize, token(owner)) {
        Some(t) => Some(t as usize as Fmi2FmuState),
        None => {
            // SAFETY: made just above and never handed out: dropped once.
            drop(unsafe { Box::from_raw(boxed) });
            None
        }
    }
}

/// The refusal when no new state can be registered.
#[cold]
fn too_many_states<M: Model>(i: &Instance<M>, function: &str) -> Status {
    i.bad_argument(
        function,
        &format!(
            "{} FMU instances and states are live in this process, the most this library holds; free \
             states with fmi2FreeFMUstate first",
            handles::CAPACITY
        ),
    )
}

/// Store `snapshot` in the state `*slot` names, or in a new one when `*slot` is NULL.
/// A non-NULL `*slot` that is not a live state of this FMU is refused.
///
/// # Safety
/// As [`state_ref`].
unsafe fn store_state<M: Model>(
    owner: Fmi2Component,
    i: &Instance<M>,
    function: &str,
    slot: &mut Fmi2FmuState,
    snapshot: Snapshot<M>,
) -> Status {
    if slot.is_null() {
        return match new_state::<M>(owner, snapshot) {
            Some(state) => {
                *slot = state;
                Status::Ok
            }
            None => too_many_states(i, function),
        };
    }
    // SAFETY: forwarded contract.
    match unsafe { state_ref::<M>(*slot) } {
        Some(existing) => {
            existing.snapshot = snapshot;
            Status::Ok
        }
        None => i.bad_argument(
            function,
            "*FMUstate is neither NULL (for a new state) nor a live state of this FMU (freed, or of another FMU)",
        ),
    }
}

/// `fmi2GetFMUstate`: a new state, or the one `*state` names overwritten.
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
            match i.get_state() {
                Ok(snapshot) => store_state(c, i, "fmi2GetFMUstate", slot, snapshot),
                Err(s) => s,
            }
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
            None => i.bad_argument("fmi2SetFMUstate", "FMUstate is NULL, freed, or not a state of this FMU"),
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
            match unregister::<M>(token(*slot), Kind::State) {
                Some(addr) => {
                    // SAFETY: made by `new_state` and just removed from the registry: dropped once.
                    drop(Box::from_raw(addr as *mut StateBox<M>));
                    *slot = std::ptr::null_mut();
                    Status::Ok
                }
                None => {
                    i.bad_argument("fmi2FreeFMUstate", "*FMUstate is not a live state of this FMU (freed already?)")
                }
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
                    "FMUstate is not a live state of this FMU, or size is NULL",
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
                return i.bad_argument("fmi2SerializeFMUstate", "FMUstate is not a live state of this FMU");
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
            match i.deserialize(data) {
                Ok(snapshot) => store_state(c, i, "fmi2DeSerializeFMUstate", slot, snapshot),
                Err(s) => s,
            }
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

    /// Same table, another model identifier: another FMU as far as handles go.
    #[derive(Clone, Serialize, Deserialize)]
    struct OtherModel;

    const OTHER_INFO: ModelInfo = ModelInfo { model_identifier: "OtherModel", ..INFO };

    impl Model for OtherModel {
        fn info() -> &'static ModelInfo {
            &OTHER_INFO
        }
        fn variables() -> &'static [VarDecl] {
            PanicVar::TABLE
        }
        fn initialize(_: &Values, _: f64, _: &mut StepLog) -> Result<Self, String> {
            Ok(OtherModel)
        }
        fn write_outputs(&self, v: &mut Values) {
            v.set_real(PanicVar::y, 2.0);
        }
        fn do_step(&mut self, _: f64, _: f64, _: &Values, _: &mut StepLog) -> Result<(), String> {
            Ok(())
        }
    }

    /// Messages the test logger received.
    static LOGGED: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

    /// A logger with the five fixed arguments of fmi2CallbackLogger (the FMU passes no
    /// variadic arguments: its messages carry no conversions).
    extern "C" fn test_logger(_env: *mut c_void, _name: Fmi2String, _status: c_int, _cat: Fmi2String, msg: Fmi2String) {
        // SAFETY: the FMU passes a NUL-terminated message valid for the call.
        let text = unsafe { text(msg) }.map(|m| m.into_owned()).unwrap_or_default();
        LOGGED.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(text);
    }

    fn callbacks() -> Fmi2CallbackFunctions {
        let fixed: extern "C" fn(*mut c_void, Fmi2String, c_int, Fmi2String, Fmi2String) = test_logger;
        // SAFETY: on the supported C calling conventions a callee with the fixed arguments
        // may be called through the variadic type when no variadic arguments are passed.
        let logger: Fmi2CallbackLogger = unsafe { std::mem::transmute(fixed) };
        Fmi2CallbackFunctions {
            logger: Some(logger),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        }
    }

    /// An initialized instance of `M` (logging through `functions` when given).
    fn ready<M: Model>(functions: Option<&Fmi2CallbackFunctions>) -> Fmi2Component {
        let name = CString::new("t").unwrap();
        let guid = CString::new(crate::description::guid::<M>()).unwrap();
        let f = functions.map_or(std::ptr::null(), |f| f as *const _);
        // SAFETY: valid C strings; `f` is NULL or outlives the instance (the tests keep it).
        let c = unsafe { instantiate::<M>(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), f, 0, 0) };
        assert!(!c.is_null());
        // SAFETY: `c` is the live component made above.
        unsafe {
            assert_eq!(setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), 0);
            assert_eq!(enter_initialization_mode::<M>(c), 0);
            assert_eq!(exit_initialization_mode::<M>(c), 0);
        }
        c
    }

    const CHILD: &str = "CSIFOC_PANIC_HOOK_CHILD";

    /// Run in a child process by the next test (does nothing otherwise): a model panics
    /// inside fmi2DoStep; the test harness runs with --nocapture, so anything the panic
    /// printed would reach the child's real stderr.
    #[test]
    fn child_process_panicking_fmi2_call() {
        if std::env::var_os(CHILD).is_none() {
            return;
        }
        let functions = callbacks();
        let c = ready::<PanicModel>(Some(&functions));
        let vr = [PanicVar::x as u32];
        // SAFETY: `c` is live; the arrays hold one element.
        unsafe {
            assert_eq!(set_real::<PanicModel>(c, vr.as_ptr(), 1, [1.0].as_ptr()), 0);
            assert_eq!(do_step::<PanicModel>(c, 0.0, 0.1, 1), Status::Error as c_int);
            free_instance::<PanicModel>(c);
        }
        for line in LOGGED.lock().unwrap().iter() {
            println!("LOGGED: {line}");
        }
        // A panic outside any fmi2 call still goes to the hook that was there before.
        let _ = std::panic::catch_unwind(|| panic!("control panic outside the FMU"));
    }

    #[test]
    fn a_panic_inside_an_fmi2_call_goes_to_the_logger_only_never_to_stderr() {
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "abi::tests::child_process_panicking_fmi2_call", "--nocapture", "--test-threads=1"])
            .env(CHILD, "1")
            .output()
            .unwrap();
        let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success(), "child failed:\nstdout:\n{stdout}\nstderr:\n{stderr}");
        assert!(stdout.contains("1 passed"), "the child did not run the test:\n{stdout}");
        let logged = stdout.lines().find(|l| l.contains("LOGGED:") && l.contains("boom: x > 0"));
        let logged = logged.unwrap_or_else(|| panic!("the panic message did not reach the logger:\n{stdout}"));
        assert!(logged.contains("fmi2DoStep") && logged.contains("internal error"), "{logged}");
        assert!(!stderr.contains("boom"), "the panic message reached stderr:\n{stderr}");
        assert!(stderr.contains("control panic outside the FMU"), "the previous hook was not kept:\n{stderr}");
    }

    #[test]
    fn freed_states_and_components_are_refused_even_when_their_memory_is_reused() {
        let c = ready::<PanicModel>(None);
        // SAFETY: `c` is live; the state slots are valid; stale handles are only compared
        // and passed back, which the registry refuses without dereferencing them.
        unsafe {
            let mut a: Fmi2FmuState = std::ptr::null_mut();
            assert_eq!(get_fmu_state::<PanicModel>(c, &mut a), 0);
            let stale = a;
            assert_eq!(free_fmu_state::<PanicModel>(c, &mut a), 0);
            assert!(a.is_null());
            let mut b: Fmi2FmuState = std::ptr::null_mut();
            assert_eq!(get_fmu_state::<PanicModel>(c, &mut b), 0);
            assert_ne!(b, stale, "a handle is never handed out twice");
            let error = Status::Error as c_int;
            assert_eq!(set_fmu_state::<PanicModel>(c, stale), error, "a freed state");
            let mut again = stale;
            assert_eq!(free_fmu_state::<PanicModel>(c, &mut again), error, "a second free");
            let mut size = 0usize;
            assert_eq!(serialized_fmu_state_size::<PanicModel>(c, stale, &mut size), error);
            assert_eq!(set_fmu_state::<PanicModel>(c, b), 0, "the live state still works");
            assert_eq!(free_fmu_state::<PanicModel>(c, &mut b), 0);

            free_instance::<PanicModel>(c);
            let d = ready::<PanicModel>(None);
            assert_ne!(d, c);
            assert_eq!(do_step::<PanicModel>(c, 0.0, 0.1, 1), error, "a freed component");
            assert_eq!(reset::<PanicModel>(c), error, "a freed component");
            free_instance::<PanicModel>(c); // ignored
            assert_eq!(do_step::<PanicModel>(d, 0.0, 0.1, 1), 0, "the live instance is unharmed");
            free_instance::<PanicModel>(d);
        }
    }

    #[test]
    fn null_is_never_a_live_handle_even_when_a_freed_slot_holds_0() {
        let t = register::<PanicModel>(Kind::Component, 0x1000, 0).unwrap();
        assert_eq!(lookup::<PanicModel>(t, Kind::Component), Some(0x1000));
        assert_eq!(unregister::<PanicModel>(t, Kind::Component), Some(0x1000));
        // a freed slot holds 0: NULL must never match one
        assert_eq!(lookup::<PanicModel>(0, Kind::Component), None);
        assert_eq!(unregister::<PanicModel>(0, Kind::Component), None);
        assert_eq!(lookup::<PanicModel>(t, Kind::Component), None);
        // SAFETY: NULL is refused before anything is dereferenced.
        assert_eq!(unsafe { do_step::<PanicModel>(std::ptr::null_mut(), 0.0, 0.1, 1) }, Status::Error as c_int);
    }

    #[test]
    fn registry_refuses_every_freed_token_while_slots_are_reused() {
        let mut live: Vec<u64> = Vec::new();
        let mut freed: Vec<u64> = Vec::new();
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for n in 0..20_000usize {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            if live.is_empty() || !x.is_multiple_of(3) {
                let kind = if x.is_multiple_of(5) { Kind::State } else { Kind::Component };
                live.push(register::<PanicModel>(kind, 0x1000 + n, 7).unwrap());
            } else {
                let t = live.swap_remove((x as usize / 3) % live.len());
                let kind = if (t >> 47) & 1 == 1 { Kind::State } else { Kind::Component };
                assert!(unregister::<PanicModel>(t, kind).is_some());
                freed.push(t);
            }
        }
        for t in &freed {
            assert!(
                lookup::<PanicModel>(*t, Kind::Component).is_none() && lookup::<PanicModel>(*t, Kind::State).is_none()
            );
        }
        for t in &live {
            let kind = if (t >> 47) & 1 == 1 { Kind::State } else { Kind::Component };
            assert!(lookup::<PanicModel>(*t, kind).is_some());
            unregister::<PanicModel>(*t, kind);
        }
    }

    #[test]
    fn components_and_states_of_another_model_are_refused() {
        assert_ne!(model_tag::<PanicModel>(), model_tag::<OtherModel>());
        let p = ready::<PanicModel>(None);
        let o = ready::<OtherModel>(None);
        let error = Status::Error as c_int;
        // SAFETY: both components are live; foreign handles are refused by the registry
        // before anything is dereferenced.
        unsafe {
            assert_eq!(reset::<OtherModel>(p), error, "fmi2Reset of the other FMU on this component");
            assert_eq!(do_step::<PanicModel>(p, 0.0, 0.1, 1), 0, "the component was not reset");
            let mut s: Fmi2FmuState = std::ptr::null_mut();
            assert_eq!(get_fmu_state::<PanicModel>(p, &mut s), 0);
            assert_eq!(set_fmu_state::<OtherModel>(o, s), error, "a state of the other FMU");
            assert_eq!(set_fmu_state::<PanicModel>(p, p), error, "a component is not a state");
            assert_eq!(do_step::<PanicModel>(s, 0.0, 0.1, 1), error, "a state is not a component");
            let garbage = 0x1234_5678usize as Fmi2Component;
            assert_eq!(do_step::<PanicModel>(garbage, 0.0, 0.1, 1), error, "garbage");
            assert_eq!(free_fmu_state::<PanicModel>(p, &mut s), 0);
            free_instance::<OtherModel>(p); // not one of its components: ignored
            assert_eq!(do_step::<PanicModel>(p, 0.1, 0.1, 1), 0, "still alive");
            free_instance::<PanicModel>(p);
            free_instance::<OtherModel>(o);
        }
    }
}

/// Zero heap allocations in `fmi2Get*`, `fmi2Set*` and `fmi2DoStep` after initialization,
/// through the C entry points (handle lookup, panic guard, checks), counted by
/// [`CountingAlloc`] as this test binary's global allocator.
#[cfg(test)]
mod no_alloc_tests {
    use std::ffi::CString;

    use serde::{Deserialize, Serialize};

    use super::*;
    use crate::{DefaultExperiment, ModelInfo, StepLog, Values, VarDecl};

    #[global_allocator]
    static COUNTING: CountingAlloc = CountingAlloc;

    crate::variables! {
        enum CountVar {
            gain = real_parameter(2.0, "").tunable().min(0.0).max(10.0),
            x = real_input(0.0, "").min(-100.0).max(100.0),
            on = boolean_input(true),
            y = real_output(""),
            n = integer_output(),
            big = boolean_output(),
        }
    }

    /// y = gain·x (when on), n counts the steps, big = |y| > 1; a line is logged (an
    /// event) only when `big` changes, as the real models do.
    #[derive(Clone, Serialize, Deserialize)]
    struct CountModel {
        y: f64,
        n: i32,
    }

    const INFO: ModelInfo = ModelInfo {
        model_identifier: "CountModel",
        description: "test",
        version: "0",
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 1e-3 },
        notes_html: String::new,
    };

    impl Model for CountModel {
        fn info() -> &'static ModelInfo {
            &INFO
        }
        fn variables() -> &'static [VarDecl] {
            CountVar::TABLE
        }
        fn initialize(_: &Values, _: f64, _: &mut StepLog) -> Result<Self, String> {
            Ok(CountModel { y: 0.0, n: 0 })
        }
        fn write_outputs(&self, v: &mut Values) {
            v.set_real(CountVar::y, self.y);
            v.set_integer(CountVar::n, self.n);
            v.set_boolean(CountVar::big, self.y.abs() > 1.0);
        }
        fn do_step(&mut self, t: f64, _: f64, v: &Values, log: &mut StepLog) -> Result<(), String> {
            let was_big = self.y.abs() > 1.0;
            self.y = if v.boolean(CountVar::on) { v.real(CountVar::gain) * v.real(CountVar::x) } else { 0.0 };
            self.n += 1;
            if (self.y.abs() > 1.0) != was_big {
                log.event(format!("t = {t}: |y| crossed 1"));
            }
            Ok(())
        }
    }

    /// Allocations of this thread while `f` runs.
    fn allocations(f: impl FnOnce()) -> u64 {
        let before = counted_allocations();
        f();
        counted_allocations() - before
    }

    #[test]
    fn the_counting_allocator_sees_this_threads_allocations() {
        assert_eq!(allocations(|| drop(std::hint::black_box(vec![1u8; 3]))), 1);
        assert_eq!(allocations(|| ()), 0);
    }

    #[test]
    fn get_set_and_do_step_allocate_nothing_after_initialization() {
        let name = CString::new("count").unwrap();
        let guid = CString::new(crate::description::guid::<CountModel>()).unwrap();
        // SAFETY: valid C strings, no callbacks: nothing is logged.
        let c = unsafe {
            instantiate::<CountModel>(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0)
        };
        assert!(!c.is_null());
        let (vr_x, vr_gain, vr_on) = ([CountVar::x as u32], [CountVar::gain as u32], [CountVar::on as u32]);
        let reals = [CountVar::x as u32, CountVar::gain as u32, CountVar::y as u32];
        let (vr_n, vr_big) = ([CountVar::n as u32], [CountVar::big as u32]);
        let (mut r, mut i, mut b) = ([0.0; 3], [0 as c_int; 1], [0 as c_int; 1]);
        // SAFETY: `c` is the live component made above; every array holds what nvr says.
        unsafe {
            assert_eq!(setup_experiment::<CountModel>(c, 0, 0.0, 0.0, 0, 0.0), 0);
            assert_eq!(enter_initialization_mode::<CountModel>(c), 0);
            assert_eq!(exit_initialization_mode::<CountModel>(c), 0);
            let h = 1e-3;
            let mut per_step = Vec::with_capacity(1000);
            for k in 0..1000 {
                let t = k as f64 * h;
                // |x| ≤ 0.4 keeps |y| = 2|x| below 1 but at k = 500..510: two events
                let x = if (500..510).contains(&k) { 0.9 } else { 0.4 * (k as f64 * 0.01).sin() };
                let n = allocations(|| {
                    assert_eq!(set_real::<CountModel>(c, vr_x.as_ptr(), 1, [x].as_ptr()), 0);
                    assert_eq!(set_real::<CountModel>(c, vr_gain.as_ptr(), 1, [2.0].as_ptr()), 0);
                    assert_eq!(set_boolean::<CountModel>(c, vr_on.as_ptr(), 1, [1].as_ptr()), 0);
                    assert_eq!(do_step::<CountModel>(c, t, h, 1), 0);
                    assert_eq!(get_real::<CountModel>(c, reals.as_ptr(), 3, r.as_mut_ptr()), 0);
                    assert_eq!(get_integer::<CountModel>(c, vr_n.as_ptr(), 1, i.as_mut_ptr()), 0);
                    assert_eq!(get_boolean::<CountModel>(c, vr_big.as_ptr(), 1, b.as_mut_ptr()), 0);
                });
                per_step.push((k, n));
            }
            assert_eq!(i[0], 1000);
            assert!((r[2] - 2.0 * r[0]).abs() < 1e-15);
            // only the two steps whose model logged an event may allocate (its message)
            let allocating: Vec<(usize, u64)> = per_step.into_iter().filter(|&(_, n)| n > 0).collect();
            assert!(
                allocating.iter().all(|&(k, _)| k == 500 || k == 510),
                "steps that allocated (step, allocations): {allocating:?}"
            );
            assert!(allocating.iter().any(|&(k, _)| k == 500), "the event's message was not counted: {allocating:?}");
            // refusals still work (and may allocate their messages)
            assert_eq!(set_real::<CountModel>(c, vr_x.as_ptr(), 1, [1e3].as_ptr()), Status::Error as c_int);
            free_instance::<CountModel>(c);
        }
    }
}
