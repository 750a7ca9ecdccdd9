//! The FFI of the importer: loading an FMU binary, its `fmi2*` functions, the callbacks
//! handed to it, and [`Fmu2Instance`], the one safe wrapper of an instance.
//!
//! Owns: every `unsafe` operation of the importer — the calls into the foreign binary, the
//! logger and memory callbacks it calls back, and the ownership of components and FMU
//! states — and the invariants that make the safe API sound:
//! - the function pointers never leave their [`Library`]: [`Functions`] keeps them private
//!   and offers one `unsafe fn` per `fmi2*` function on `&self`, so a call holds a borrow of
//!   the library (which the instance keeps alive through its `Arc`) and no pointer can be
//!   copied out to outlive it;
//! - a [`SavedState`] names the instance that made it (a process-unique id, never reused)
//!   and every state function of [`Fmu2Instance`] refuses another instance's state before
//!   anything reaches the FMU; [`Fmu2Instance::free_state`] takes the state by value, so
//!   safe code cannot hand a freed state back (the compiler refuses it).
//!
//! Must not touch: simulation decisions (call order, step sizes: the callers', including
//! illegal orders on purpose), nor the log's storage (`lib.rs`).
//!
//! Platform assumption (the logger): `fmi2CallbackLogger` is variadic (`..., ...)`), and
//! stable Rust cannot define a variadic function, so [`logger`] is defined with the five
//! fixed arguments and handed over as the variadic type. That is sound where a variadic
//! call passes the fixed arguments exactly as a non-variadic call does and the caller
//! removes what it pushed — the C calling conventions of every platform the FMUs and the
//! master ship for: x86-64 System V (linux64; `%al` carries the vector-register count,
//! which a non-variadic callee ignores), Microsoft x64 (win64; variadic arguments are
//! passed like the fixed ones) and AAPCS64 (linux-aarch64; variadic arguments follow in
//! the same registers or on the caller's stack). The FMUs' messages carry no conversions,
//! so they pass no variadic arguments at all; a foreign FMU's printf arguments are
//! ignored (the message is kept as its format string). `tests/platforms.rs` checks it on
//! each of the three: `csifoc check-logger`, natively, under Wine (win64) and under qemu
//! (linux-aarch64), instantiates both FMUs with logging on through this logger and
//! checks their lines arrive intact.

#![allow(unsafe_code)]

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use libloading::Library as DynLib;

use csifoc_fmi2::Status;
use csifoc_fmi2::abi::{Fmi2CallbackFunctions, Fmi2CallbackLogger};

use super::{LogBook, LogLine, status, status_name};

type Comp = *mut c_void;
type Vr = c_uint;

/// The logger handed to FMUs, with the five fixed arguments of `fmi2CallbackLogger` (see
/// the platform assumption in the module documentation).
extern "C" fn logger(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    msg: *const c_char,
) {
    let text = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: the FMU passes NUL-terminated strings valid for the call.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    if env.is_null() {
        return;
    }
    // SAFETY: `env` is the componentEnvironment we passed: a pointer to a LogBook kept
    // alive by the Fmu2Instance for as long as the FMU instance exists.
    let book = unsafe { &*(env as *const LogBook) };
    let line = LogLine { instance: text(instance), status, category: text(category), message: text(msg) };
    if book.echo {
        eprintln!("[{}] {} {}: {}", line.instance, status_name(status), line.category, line.message);
    }
    book.push(line);
}

/// [`logger`] as the variadic `fmi2CallbackLogger` (the platform assumption of the module
/// documentation).
fn variadic_logger() -> Fmi2CallbackLogger {
    let fixed: extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char) = logger;
    // SAFETY: on the calling conventions of the shipped platforms (module documentation) a
    // callee with the fixed arguments may be called through the variadic type.
    unsafe { std::mem::transmute(fixed) }
}

macro_rules! fmi_functions {
    ($( $field:ident : $sym:literal => fn($($arg:ident : $ty:ty),*) $(-> $ret:ty)? ;)*) => {
        /// The resolved `fmi2*` functions of a loaded binary. The pointers are private: each
        /// function is called through its method on `&self`, a borrow of the [`Library`]
        /// that keeps the binary loaded, so no pointer outlives the library.
        pub struct Functions {
            $( $field: unsafe extern "C" fn($($ty),*) $(-> $ret)?, )*
        }

        impl Functions {
            fn resolve(lib: &DynLib) -> Result<Self, String> {
                Ok(Functions {
                    $( $field: {
                        let s: libloading::Symbol<unsafe extern "C" fn($($ty),*) $(-> $ret)?> =
                            // SAFETY: the symbol is looked up by its FMI 2.0 name and typed with
                            // the standard's signature; the pointer stays inside this
                            // `Functions`, which lives in the `Library` next to `lib`.
                            unsafe { lib.get(concat!($sym, "\0").as_bytes()) }
                                .map_err(|e| format!("the binary does not export {}: {e}", $sym))?;
                        *s
                    }, )*
                })
            }

            $(
                #[doc = concat!("Call `", $sym, "` of the binary.")]
                ///
                /// # Safety
                /// The arguments as FMI 2.0 defines them for this function (a component made by
                /// this library and not freed, pointers valid for what the function reads and
                /// writes) — or, for tests of the FMU's checks, arguments the FMU under test
                /// promises to refuse without dereferencing them.
                #[allow(clippy::too_many_arguments)]
                pub unsafe fn $field(&self, $($arg: $ty),*) $(-> $ret)? {
                    // SAFETY: forwarded contract; the binary is loaded while `self` is borrowed.
                    unsafe { (self.$field)($($arg),*) }
                }
            )*
        }
    };
}

fmi_functions! {
    get_types_platform: "fmi2GetTypesPlatform" => fn() -> *const c_char;
    get_version: "fmi2GetVersion" => fn() -> *const c_char;
    set_debug_logging: "fmi2SetDebugLogging" => fn(c: Comp, on: c_int, n: usize, categories: *const *const c_char) -> c_int;
    instantiate: "fmi2Instantiate" => fn(name: *const c_char, fmu_type: c_int, guid: *const c_char, resources: *const c_char, functions: *const Fmi2CallbackFunctions, visible: c_int, logging_on: c_int) -> Comp;
    free_instance: "fmi2FreeInstance" => fn(c: Comp);
    setup_experiment: "fmi2SetupExperiment" => fn(c: Comp, tol_defined: c_int, tol: f64, start: f64, stop_defined: c_int, stop: f64) -> c_int;
    enter_initialization_mode: "fmi2EnterInitializationMode" => fn(c: Comp) -> c_int;
    exit_initialization_mode: "fmi2ExitInitializationMode" => fn(c: Comp) -> c_int;
    terminate: "fmi2Terminate" => fn(c: Comp) -> c_int;
    reset: "fmi2Reset" => fn(c: Comp) -> c_int;
    get_real: "fmi2GetReal" => fn(c: Comp, vr: *const Vr, n: usize, v: *mut f64) -> c_int;
    get_integer: "fmi2GetInteger" => fn(c: Comp, vr: *const Vr, n: usize, v: *mut c_int) -> c_int;
    get_boolean: "fmi2GetBoolean" => fn(c: Comp, vr: *const Vr, n: usize, v: *mut c_int) -> c_int;
    get_string: "fmi2GetString" => fn(c: Comp, vr: *const Vr, n: usize, v: *mut *const c_char) -> c_int;
    set_real: "fmi2SetReal" => fn(c: Comp, vr: *const Vr, n: usize, v: *const f64) -> c_int;
    set_integer: "fmi2SetInteger" => fn(c: Comp, vr: *const Vr, n: usize, v: *const c_int) -> c_int;
    set_boolean: "fmi2SetBoolean" => fn(c: Comp, vr: *const Vr, n: usize, v: *const c_int) -> c_int;
    set_string: "fmi2SetString" => fn(c: Comp, vr: *const Vr, n: usize, v: *const *const c_char) -> c_int;
    get_fmu_state: "fmi2GetFMUstate" => fn(c: Comp, s: *mut *mut c_void) -> c_int;
    set_fmu_state: "fmi2SetFMUstate" => fn(c: Comp, s: *mut c_void) -> c_int;
    free_fmu_state: "fmi2FreeFMUstate" => fn(c: Comp, s: *mut *mut c_void) -> c_int;
    serialized_fmu_state_size: "fmi2SerializedFMUstateSize" => fn(c: Comp, s: *mut c_void, size: *mut usize) -> c_int;
    serialize_fmu_state: "fmi2SerializeFMUstate" => fn(c: Comp, s: *mut c_void, bytes: *mut c_char, size: usize) -> c_int;
    deserialize_fmu_state: "fmi2DeSerializeFMUstate" => fn(c: Comp, bytes: *const c_char, size: usize, s: *mut *mut c_void) -> c_int;
    get_directional_derivative: "fmi2GetDirectionalDerivative" => fn(c: Comp, u: *const Vr, nu: usize, z: *const Vr, nz: usize, dv: *const f64, dz: *mut f64) -> c_int;
    set_real_input_derivatives: "fmi2SetRealInputDerivatives" => fn(c: Comp, vr: *const Vr, n: usize, order: *const c_int, v: *const f64) -> c_int;
    get_real_output_derivatives: "fmi2GetRealOutputDerivatives" => fn(c: Comp, vr: *const Vr, n: usize, order: *const c_int, v: *mut f64) -> c_int;
    do_step: "fmi2DoStep" => fn(c: Comp, t: f64, h: f64, no_set_prior: c_int) -> c_int;
    cancel_step: "fmi2CancelStep" => fn(c: Comp) -> c_int;
    get_status: "fmi2GetStatus" => fn(c: Comp, kind: c_int, v: *mut c_int) -> c_int;
    get_real_status: "fmi2GetRealStatus" => fn(c: Comp, kind: c_int, v: *mut f64) -> c_int;
    get_integer_status: "fmi2GetIntegerStatus" => fn(c: Comp, kind: c_int, v: *mut c_int) -> c_int;
    get_boolean_status: "fmi2GetBooleanStatus" => fn(c: Comp, kind: c_int, v: *mut c_int) -> c_int;
    get_string_status: "fmi2GetStringStatus" => fn(c: Comp, kind: c_int, v: *mut *const c_char) -> c_int;
}

/// A loaded FMI 2.0 binary.
pub struct Library {
    // declared before `_lib`: the functions are dropped before the library is unloaded
    fns: Functions,
    _lib: DynLib,
}

impl Library {
    /// Load a shared library and resolve every FMI 2.0 Co-Simulation function.
    pub fn load(path: &Path) -> Result<Arc<Library>, String> {
        // SAFETY: loading runs the library's initializers; an FMU binary is trusted code
        // by the nature of co-simulation (the importer runs it).
        let lib = unsafe { DynLib::new(path) }.map_err(|e| format!("cannot load {}: {e}", path.display()))?;
        let fns = Functions::resolve(&lib)?;
        Ok(Arc::new(Library { fns, _lib: lib }))
    }

    /// The raw functions, for tests that call them with bad arguments on purpose; valid as
    /// long as this borrow of the library.
    pub fn functions(&self) -> &Functions {
        &self.fns
    }

    /// `fmi2GetVersion`.
    pub fn version(&self) -> String {
        // SAFETY: returns a static NUL-terminated string per the standard.
        let p = unsafe { self.fns.get_version() };
        cstr(p)
    }

    /// `fmi2GetTypesPlatform`.
    pub fn types_platform(&self) -> String {
        // SAFETY: as above.
        let p = unsafe { self.fns.get_types_platform() };
        cstr(p)
    }
}

/// A string an FMU returned: NULL or NUL-terminated and valid until its next call.
fn cstr(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: the FMI 2.0 functions that return strings return NUL-terminated ones, valid
        // until the next call of the instance; the text is copied at once.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "")).expect("NULs removed")
}

/// Ids of [`Fmu2Instance`]s: process-unique, never reused (0 is never given out).
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// An FMU state (`fmi2FMUstate`) that one [`Fmu2Instance`] made, and only that instance
/// accepts (it refuses another's with `fmi2Error` before anything reaches the FMU). Freed
/// by [`Fmu2Instance::free_state`], which consumes it, or with its instance
/// (`fmi2FreeInstance` frees the instance's states).
///
/// A freed state cannot be handed back:
///
/// ```compile_fail,E0382
/// # use csifoc_fmi2_import::Fmu2Instance;
/// fn use_after_free(fmu: &mut Fmu2Instance) {
///     let state = fmu.get_state().unwrap();
///     let _ = fmu.free_state(state);
///     let _ = fmu.set_state(&state); // error[E0382]: borrow of moved value: `state`
/// }
/// ```
///
/// while the same code without the use after the free compiles:
///
/// ```no_run
/// # use csifoc_fmi2_import::Fmu2Instance;
/// fn set_then_free(fmu: &mut Fmu2Instance) {
///     let state = fmu.get_state().unwrap();
///     let _ = fmu.set_state(&state);
///     let _ = fmu.free_state(state);
/// }
/// ```
#[derive(Debug)]
pub struct SavedState {
    handle: *mut c_void,
    /// The id of the [`Fmu2Instance`] that made it.
    owner: u64,
}

// SAFETY: an FMU state is an opaque handle that only its own instance (checked by `owner`)
// passes back to the FMU, and that instance serializes access to the FMU (`&mut self`).
unsafe impl Send for SavedState {}

/// One instance of a loaded FMU. Every call returns the FMU's status; nothing is hidden.
pub struct Fmu2Instance {
    lib: Arc<Library>,
    comp: Comp,
    id: u64,
    name: String,
    log: Arc<LogBook>,
    callbacks: Box<Fmi2CallbackFunctions>,
    /// The fmi2Boolean (C int) values of the last Boolean get/set, kept so that a call
    /// allocates only when it passes more than 64 values, and more than any call before it.
    booleans: Vec<c_int>,
}

// SAFETY: an FMI 2.0 instance may be used from any thread as long as calls are not
// concurrent; &mut self on every call guarantees that.
unsafe impl Send for Fmu2Instance {}

impl Fmu2Instance {
    /// `fmi2Instantiate` as Co-Simulation. `Err` carries the FMU's log when it returns NULL.
    pub fn instantiate(
        lib: &Arc<Library>,
        name: &str,
        guid: &str,
        resource_uri: Option<&str>,
        logging_on: bool,
        echo_log: bool,
    ) -> Result<Fmu2Instance, String> {
        Self::instantiate_as(lib, name, 1, guid, resource_uri, logging_on, echo_log)
    }

    /// `fmi2Instantiate` with an explicit fmuType (tests pass the wrong one on purpose).
    pub fn instantiate_as(
        lib: &Arc<Library>,
        name: &str,
        fmu_type: i32,
        guid: &str,
        resource_uri: Option<&str>,
        logging_on: bool,
        echo_log: bool,
    ) -> Result<Fmu2Instance, String> {
        let log = Arc::new(LogBook { lines: Mutex::new(Vec::new()), echo: echo_log });
        let callbacks = Box::new(Fmi2CallbackFunctions {
            logger: Some(variadic_logger()),
            allocate_memory: Some(alloc_zeroed),
            free_memory: Some(free_mem),
            step_finished: None,
            component_environment: Arc::as_ptr(&log) as *mut c_void,
        });
        let n = cstring(name);
        let g = cstring(guid);
        let r = resource_uri.map(cstring);
        // SAFETY: all strings are valid for the call; `callbacks` and `log` live as long as
        // the returned instance (both are owned by it), which frees the FMU's instance first.
        let comp = unsafe {
            lib.fns.instantiate(
                n.as_ptr(),
                fmu_type,
                g.as_ptr(),
                r.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                &*callbacks,
                0,
                c_int::from(logging_on),
            )
        };
        if comp.is_null() {
            let text = log.text();
            return Err(if text.is_empty() {
                "fmi2Instantiate returned NULL (the FMU logged nothing)".into()
            } else {
                text
            });
        }
        let id = NEXT_ID.fetch_add(1, Ordering::Relaxed);
        Ok(Fmu2Instance {
            lib: lib.clone(),
            comp,
            id,
            name: name.to_string(),
            log,
            callbacks,
            booleans: Vec::with_capacity(64),
        })
    }

    /// The instance's log.
    pub fn log(&self) -> &LogBook {
        &self.log
    }

    /// The raw component pointer (for tests of the raw ABI, through [`Library::functions`]).
    pub fn component(&self) -> *mut c_void {
        self.comp
    }

    /// The library.
    pub fn library(&self) -> &Arc<Library> {
        &self.lib
    }

    fn f(&self) -> &Functions {
        &self.lib.fns
    }

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        let c: Vec<CString> = categories.iter().map(|s| cstring(s)).collect();
        let p: Vec<*const c_char> = c.iter().map(|s| s.as_ptr()).collect();
        // SAFETY: live component; `p` holds `p.len()` valid strings for the call.
        status(unsafe { self.f().set_debug_logging(self.comp, c_int::from(on), p.len(), p.as_ptr()) })
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        let (td, tol) = (c_int::from(tolerance.is_some()), tolerance.unwrap_or(0.0));
        let (sd, t1) = (c_int::from(stop.is_some()), stop.unwrap_or(0.0));
        // SAFETY: live component, plain values.
        status(unsafe { self.f().setup_experiment(self.comp, td, tol, start, sd, t1) })
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        // SAFETY: live component.
        status(unsafe { self.f().enter_initialization_mode(self.comp) })
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Status {
        // SAFETY: live component.
        status(unsafe { self.f().exit_initialization_mode(self.comp) })
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        // SAFETY: live component.
        status(unsafe { self.f().terminate(self.comp) })
    }

    /// `fmi2Reset`.
    pub fn reset(&mut self) -> Status {
        // SAFETY: live component.
        status(unsafe { self.f().reset(self.comp) })
    }

    /// `fmi2DoStep`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        // SAFETY: live component, plain values.
        status(unsafe { self.f().do_step(self.comp, t, h, 1) })
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Status {
        assert_eq!(vr.len(), out.len());
        // SAFETY: live component; both slices hold vr.len() elements.
        status(unsafe { self.f().get_real(self.comp, vr.as_ptr(), vr.len(), out.as_mut_ptr()) })
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vr: &[u32], out: &mut [i32]) -> Status {
        assert_eq!(vr.len(), out.len());
        // SAFETY: live component; both slices hold vr.len() elements.
        status(unsafe { self.f().get_integer(self.comp, vr.as_ptr(), vr.len(), out.as_mut_ptr()) })
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vr: &[u32], out: &mut [bool]) -> Status {
        assert_eq!(vr.len(), out.len());
        let mut raw = std::mem::take(&mut self.booleans);
        raw.clear();
        raw.resize(vr.len(), 0);
        // SAFETY: live component; both buffers hold vr.len() elements.
        let s = status(unsafe { self.f().get_boolean(self.comp, vr.as_ptr(), vr.len(), raw.as_mut_ptr()) });
        for (o, r) in out.iter_mut().zip(&raw) {
            *o = *r != 0;
        }
        self.booleans = raw;
        s
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Status {
        assert_eq!(vr.len(), v.len());
        // SAFETY: live component; both slices hold vr.len() elements.
        status(unsafe { self.f().set_real(self.comp, vr.as_ptr(), vr.len(), v.as_ptr()) })
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vr: &[u32], v: &[i32]) -> Status {
        assert_eq!(vr.len(), v.len());
        // SAFETY: live component; both slices hold vr.len() elements.
        status(unsafe { self.f().set_integer(self.comp, vr.as_ptr(), vr.len(), v.as_ptr()) })
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vr: &[u32], v: &[bool]) -> Status {
        assert_eq!(vr.len(), v.len());
        let mut raw = std::mem::take(&mut self.booleans);
        raw.clear();
        raw.extend(v.iter().map(|&b| c_int::from(b)));
        // SAFETY: live component; both buffers hold vr.len() elements.
        let s = status(unsafe { self.f().set_boolean(self.comp, vr.as_ptr(), vr.len(), raw.as_ptr()) });
        self.booleans = raw;
        s
    }

    /// Refuse a state another instance made (or one whose instance is gone): its handle
    /// never reaches this FMU. The refusal is logged like an FMU's error line.
    fn own(&self, s: &SavedState, function: &str) -> Result<*mut c_void, Status> {
        if s.owner == self.id {
            return Ok(s.handle);
        }
        self.log.push(LogLine {
            instance: self.name.clone(),
            status: Status::Error as i32,
            category: "importer".into(),
            message: format!(
                "{function}: the FMU state was made by another instance (or by an instance that was freed); an FMU \
                 state belongs to the instance that made it — move states between instances with \
                 serialize_state and deserialize_state. The call was not made."
            ),
        });
        Err(Status::Error)
    }

    /// `fmi2GetFMUstate` into a new state, owned by this instance.
    pub fn get_state(&mut self) -> Result<SavedState, Status> {
        let mut s: *mut c_void = std::ptr::null_mut();
        // SAFETY: live component; `s` is a writable NULL slot (a new state).
        let st = status(unsafe { self.f().get_fmu_state(self.comp, &mut s) });
        if st <= Status::Warning { Ok(SavedState { handle: s, owner: self.id }) } else { Err(st) }
    }

    /// `fmi2SetFMUstate`; another instance's state is refused with `fmi2Error` (logged).
    pub fn set_state(&mut self, s: &SavedState) -> Status {
        let handle = match self.own(s, "fmi2SetFMUstate") {
            Ok(h) => h,
            Err(st) => return st,
        };
        // SAFETY: live component; `handle` was made by this instance and is live: it is
        // freed only by `free_state` (which consumed its SavedState) or with the instance.
        status(unsafe { self.f().set_fmu_state(self.comp, handle) })
    }

    /// `fmi2FreeFMUstate`; another instance's state is refused with `fmi2Error` (logged;
    /// that instance frees it when it is freed).
    pub fn free_state(&mut self, s: SavedState) -> Status {
        let mut handle = match self.own(&s, "fmi2FreeFMUstate") {
            Ok(h) => h,
            Err(st) => return st,
        };
        // SAFETY: as in `set_state`; the FMU frees the state and sets `handle` to NULL, and
        // the SavedState is consumed, so nothing can name it again.
        status(unsafe { self.f().free_fmu_state(self.comp, &mut handle) })
    }

    /// `fmi2SerializedFMUstateSize` + `fmi2SerializeFMUstate`; another instance's state is
    /// refused with `fmi2Error` (logged).
    pub fn serialize_state(&mut self, s: &SavedState) -> Result<Vec<u8>, Status> {
        let handle = self.own(s, "fmi2SerializeFMUstate")?;
        let mut size = 0usize;
        // SAFETY: live component, a live state of it (as in `set_state`); `size` writable.
        let st = status(unsafe { self.f().serialized_fmu_state_size(self.comp, handle, &mut size) });
        if st > Status::Warning {
            return Err(st);
        }
        let mut buf = vec![0u8; size];
        let p = buf.as_mut_ptr() as *mut c_char;
        // SAFETY: as above; `buf` holds `size` bytes.
        let st = status(unsafe { self.f().serialize_fmu_state(self.comp, handle, p, size) });
        if st <= Status::Warning { Ok(buf) } else { Err(st) }
    }

    /// `fmi2DeSerializeFMUstate` into a new state, owned by this instance.
    pub fn deserialize_state(&mut self, bytes: &[u8]) -> Result<SavedState, Status> {
        let mut s: *mut c_void = std::ptr::null_mut();
        let p = bytes.as_ptr() as *const c_char;
        // SAFETY: live component; `bytes` readable for its length, `s` a writable NULL slot.
        let st = status(unsafe { self.f().deserialize_fmu_state(self.comp, p, bytes.len(), &mut s) });
        if st <= Status::Warning { Ok(SavedState { handle: s, owner: self.id }) } else { Err(st) }
    }
}

impl Drop for Fmu2Instance {
    fn drop(&mut self) {
        // SAFETY: the component is live and freed exactly once, here (with its FMU states,
        // whose SavedStates no other instance accepts); `callbacks` and the log are dropped
        // after this, when the FMU is done with them.
        unsafe { self.lib.fns.free_instance(self.comp) };
        let _ = &self.callbacks;
    }
}

unsafe extern "C" fn alloc_zeroed(n: usize, size: usize) -> *mut c_void {
    // SAFETY: calloc semantics as fmi2CallbackAllocateMemory requires.
    unsafe { libc_calloc(n, size) }
}

unsafe extern "C" fn free_mem(p: *mut c_void) {
    // SAFETY: `p` came from alloc_zeroed (or is NULL), as fmi2CallbackFreeMemory requires.
    unsafe { libc_free(p) }
}

unsafe extern "C" {
    #[link_name = "calloc"]
    fn libc_calloc(n: usize, size: usize) -> *mut c_void;
    #[link_name = "free"]
    fn libc_free(p: *mut c_void);
}
