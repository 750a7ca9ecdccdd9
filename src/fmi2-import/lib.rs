//! The importer side of the FMI 2.0 C ABI: loads any FMI 2.0 Co-Simulation binary with
//! libloading, resolves its `fmi2*` symbols and wraps one instance ([`Slave`]) in a thin
//! safe API that returns every status and keeps the FMU's log.
//!
//! Owns: the `unsafe` calls into a foreign FMU and the logger callback it calls back.
//! Must not decide anything about simulation: callers (the master, the tests) choose the
//! call order — including illegal ones, which is how the tests check the FMUs refuse them.

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::path::Path;
use std::sync::{Arc, Mutex};

use libloading::Library as DynLib;

use csifoc_fmi2::Status;
use csifoc_fmi2::abi::Fmi2CallbackFunctions;

type Comp = *mut c_void;
type Vr = c_uint;

/// One line an FMU logged.
#[derive(Clone, Debug, PartialEq)]
pub struct LogLine {
    /// Instance name the FMU gave.
    pub instance: String,
    /// Status it logged with (as the raw integer if not a known status).
    pub status: i32,
    /// Category.
    pub category: String,
    /// Message (the format string as passed; this importer does not expand printf arguments).
    pub message: String,
}

/// The log of one instance, shared with the logger callback.
#[derive(Debug, Default)]
pub struct LogBook {
    lines: Mutex<Vec<LogLine>>,
    echo: bool,
}

impl LogBook {
    /// All lines so far.
    pub fn lines(&self) -> Vec<LogLine> {
        self.lines.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// Take the lines so far.
    pub fn take(&self) -> Vec<LogLine> {
        self.lines.lock().map(|mut l| std::mem::take(&mut *l)).unwrap_or_default()
    }

    /// The messages joined by newlines (for error reports).
    pub fn text(&self) -> String {
        self.lines().iter().map(|l| format!("[{}] {}", l.category, l.message)).collect::<Vec<_>>().join("\n")
    }
}

/// The logger handed to FMUs. Declared with the five fixed arguments of
/// `fmi2CallbackLogger`; on the C calling conventions of the supported platforms a callee
/// may ignore trailing variadic arguments, so this is sound to call as the variadic type.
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
    // alive by the Slave for as long as the instance exists.
    let book = unsafe { &*(env as *const LogBook) };
    let line = LogLine { instance: text(instance), status, category: text(category), message: text(msg) };
    if book.echo {
        eprintln!("[{}] {} {}: {}", line.instance, status_name(status), line.category, line.message);
    }
    if let Ok(mut l) = book.lines.lock() {
        l.push(line);
    }
}

/// The name of an `fmi2Status` value as the importer received it (`?` for a value the
/// standard does not define).
pub fn status_name(s: c_int) -> &'static str {
    match s {
        0 => "OK",
        1 => "Warning",
        2 => "Discard",
        3 => "Error",
        4 => "Fatal",
        5 => "Pending",
        _ => "?",
    }
}

/// Convert a raw status.
pub fn status(s: c_int) -> Status {
    match s {
        0 => Status::Ok,
        1 => Status::Warning,
        2 => Status::Discard,
        3 => Status::Error,
        5 => Status::Pending,
        _ => Status::Fatal,
    }
}

macro_rules! fmi_functions {
    ($( $field:ident : $sym:literal => fn($($arg:ty),*) $(-> $ret:ty)? ;)*) => {
        /// The resolved `fmi2*` functions of a loaded binary.
        #[allow(missing_docs)]
        pub struct Functions {
            $( pub $field: unsafe extern "C" fn($($arg),*) $(-> $ret)?, )*
        }

        impl Functions {
            fn resolve(lib: &DynLib) -> Result<Self, String> {
                Ok(Functions {
                    $( $field: {
                        // SAFETY: the symbol is looked up by its FMI 2.0 name and typed with the
                        // standard's signature; the pointer is only used while `lib` is loaded
                        // (Functions lives inside Library next to it).
                        let s: libloading::Symbol<unsafe extern "C" fn($($arg),*) $(-> $ret)?> =
                            unsafe { lib.get(concat!($sym, "\0").as_bytes()) }
                                .map_err(|e| format!("the binary does not export {}: {e}", $sym))?;
                        *s
                    }, )*
                })
            }
        }
    };
}

fmi_functions! {
    get_types_platform: "fmi2GetTypesPlatform" => fn() -> *const c_char;
    get_version: "fmi2GetVersion" => fn() -> *const c_char;
    set_debug_logging: "fmi2SetDebugLogging" => fn(Comp, c_int, usize, *const *const c_char) -> c_int;
    instantiate: "fmi2Instantiate" => fn(*const c_char, c_int, *const c_char, *const c_char, *const Fmi2CallbackFunctions, c_int, c_int) -> Comp;
    free_instance: "fmi2FreeInstance" => fn(Comp);
    setup_experiment: "fmi2SetupExperiment" => fn(Comp, c_int, f64, f64, c_int, f64) -> c_int;
    enter_initialization_mode: "fmi2EnterInitializationMode" => fn(Comp) -> c_int;
    exit_initialization_mode: "fmi2ExitInitializationMode" => fn(Comp) -> c_int;
    terminate: "fmi2Terminate" => fn(Comp) -> c_int;
    reset: "fmi2Reset" => fn(Comp) -> c_int;
    get_real: "fmi2GetReal" => fn(Comp, *const Vr, usize, *mut f64) -> c_int;
    get_integer: "fmi2GetInteger" => fn(Comp, *const Vr, usize, *mut c_int) -> c_int;
    get_boolean: "fmi2GetBoolean" => fn(Comp, *const Vr, usize, *mut c_int) -> c_int;
    get_string: "fmi2GetString" => fn(Comp, *const Vr, usize, *mut *const c_char) -> c_int;
    set_real: "fmi2SetReal" => fn(Comp, *const Vr, usize, *const f64) -> c_int;
    set_integer: "fmi2SetInteger" => fn(Comp, *const Vr, usize, *const c_int) -> c_int;
    set_boolean: "fmi2SetBoolean" => fn(Comp, *const Vr, usize, *const c_int) -> c_int;
    set_string: "fmi2SetString" => fn(Comp, *const Vr, usize, *const *const c_char) -> c_int;
    get_fmu_state: "fmi2GetFMUstate" => fn(Comp, *mut *mut c_void) -> c_int;
    set_fmu_state: "fmi2SetFMUstate" => fn(Comp, *mut c_void) -> c_int;
    free_fmu_state: "fmi2FreeFMUstate" => fn(Comp, *mut *mut c_void) -> c_int;
    serialized_fmu_state_size: "fmi2SerializedFMUstateSize" => fn(Comp, *mut c_void, *mut usize) -> c_int;
    serialize_fmu_state: "fmi2SerializeFMUstate" => fn(Comp, *mut c_void, *mut c_char, usize) -> c_int;
    deserialize_fmu_state: "fmi2DeSerializeFMUstate" => fn(Comp, *const c_char, usize, *mut *mut c_void) -> c_int;
    get_directional_derivative: "fmi2GetDirectionalDerivative" => fn(Comp, *const Vr, usize, *const Vr, usize, *const f64, *mut f64) -> c_int;
    set_real_input_derivatives: "fmi2SetRealInputDerivatives" => fn(Comp, *const Vr, usize, *const c_int, *const f64) -> c_int;
    get_real_output_derivatives: "fmi2GetRealOutputDerivatives" => fn(Comp, *const Vr, usize, *const c_int, *mut f64) -> c_int;
    do_step: "fmi2DoStep" => fn(Comp, f64, f64, c_int) -> c_int;
    cancel_step: "fmi2CancelStep" => fn(Comp) -> c_int;
    get_status: "fmi2GetStatus" => fn(Comp, c_int, *mut c_int) -> c_int;
    get_real_status: "fmi2GetRealStatus" => fn(Comp, c_int, *mut f64) -> c_int;
    get_integer_status: "fmi2GetIntegerStatus" => fn(Comp, c_int, *mut c_int) -> c_int;
    get_boolean_status: "fmi2GetBooleanStatus" => fn(Comp, c_int, *mut c_int) -> c_int;
    get_string_status: "fmi2GetStringStatus" => fn(Comp, c_int, *mut *const c_char) -> c_int;
}

/// A loaded FMI 2.0 binary.
pub struct Library {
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

    /// The raw functions (for tests that call them with bad arguments on purpose).
    pub fn functions(&self) -> &Functions {
        &self.fns
    }

    /// `fmi2GetVersion`.
    pub fn version(&self) -> String {
        // SAFETY: returns a static NUL-terminated string per the standard.
        unsafe { cstr((self.fns.get_version)()) }
    }

    /// `fmi2GetTypesPlatform`.
    pub fn types_platform(&self) -> String {
        // SAFETY: as above.
        unsafe { cstr((self.fns.get_types_platform)()) }
    }
}

/// # Safety
/// `p` NULL or NUL-terminated.
unsafe fn cstr(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: per the contract.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "")).expect("NULs removed")
}

/// An FMU state owned by a [`Slave`] (freed with [`Slave::free_state`]).
#[derive(Debug)]
pub struct FmuState(*mut c_void);

// SAFETY: an FMU state is an opaque handle; it is only passed back to the instance that
// made it, which the importer serializes access to.
unsafe impl Send for FmuState {}

/// One instance of a loaded FMU. Every call returns the FMU's status; nothing is hidden.
pub struct Slave {
    lib: Arc<Library>,
    comp: Comp,
    log: Arc<LogBook>,
    callbacks: Box<Fmi2CallbackFunctions>,
    /// The fmi2Boolean (C int) values of the last Boolean get/set, kept so that a call
    /// allocates only when it passes more than 64 values, and more than any call before it.
    booleans: Vec<c_int>,
}

// SAFETY: an FMI 2.0 instance may be used from any thread as long as calls are not
// concurrent; &mut self on every call guarantees that.
unsafe impl Send for Slave {}

impl Slave {
    /// `fmi2Instantiate` as Co-Simulation. `Err` carries the FMU's log when it returns NULL.
    pub fn instantiate(
        lib: &Arc<Library>,
        name: &str,
        guid: &str,
        resource_uri: Option<&str>,
        logging_on: bool,
        echo_log: bool,
    ) -> Result<Slave, String> {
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
    ) -> Result<Slave, String> {
        let log = Arc::new(LogBook { lines: Mutex::new(Vec::new()), echo: echo_log });
        let logger_fn: unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char) = logger;
        // SAFETY: see `logger`: the fixed-argument function is called as the variadic
        // fmi2CallbackLogger; extra variadic arguments are ignored by the callee.
        let logger_variadic: csifoc_fmi2::abi::Fmi2CallbackLogger = unsafe { std::mem::transmute(logger_fn) };
        let callbacks = Box::new(Fmi2CallbackFunctions {
            logger: Some(logger_variadic),
            allocate_memory: Some(alloc_zeroed),
            free_memory: Some(free_mem),
            step_finished: None,
            component_environment: Arc::as_ptr(&log) as *mut c_void,
        });
        let n = cstring(name);
        let g = cstring(guid);
        let r = resource_uri.map(cstring);
        // SAFETY: all strings are valid for the call; `callbacks` and `log` live as long as
        // the returned Slave (both are owned by it).
        let comp = unsafe {
            (lib.fns.instantiate)(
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
        Ok(Slave { lib: lib.clone(), comp, log, callbacks, booleans: Vec::with_capacity(64) })
    }

    /// The instance's log.
    pub fn log(&self) -> &LogBook {
        &self.log
    }

    /// The raw component pointer (for tests of the raw ABI).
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
        // SAFETY: `p` holds `p.len()` valid strings for the call.
        status(unsafe { (self.f().set_debug_logging)(self.comp, c_int::from(on), p.len(), p.as_ptr()) })
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        // SAFETY: plain values.
        status(unsafe {
            (self.f().setup_experiment)(
                self.comp,
                c_int::from(tolerance.is_some()),
                tolerance.unwrap_or(0.0),
                start,
                c_int::from(stop.is_some()),
                stop.unwrap_or(0.0),
            )
        })
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        // SAFETY: live component.
        status(unsafe { (self.f().enter_initialization_mode)(self.comp) })
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Status {
        // SAFETY: live component.
        status(unsafe { (self.f().exit_initialization_mode)(self.comp) })
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        // SAFETY: live component.
        status(unsafe { (self.f().terminate)(self.comp) })
    }

    /// `fmi2Reset`.
    pub fn reset(&mut self) -> Status {
        // SAFETY: live component.
        status(unsafe { (self.f().reset)(self.comp) })
    }

    /// `fmi2DoStep`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        // SAFETY: plain values.
        status(unsafe { (self.f().do_step)(self.comp, t, h, 1) })
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Status {
        assert_eq!(vr.len(), out.len());
        // SAFETY: both slices hold vr.len() elements.
        status(unsafe { (self.f().get_real)(self.comp, vr.as_ptr(), vr.len(), out.as_mut_ptr()) })
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vr: &[u32], out: &mut [i32]) -> Status {
        assert_eq!(vr.len(), out.len());
        // SAFETY: both slices hold vr.len() elements.
        status(unsafe { (self.f().get_integer)(self.comp, vr.as_ptr(), vr.len(), out.as_mut_ptr()) })
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vr: &[u32], out: &mut [bool]) -> Status {
        let mut raw = std::mem::take(&mut self.booleans);
        raw.clear();
        raw.resize(vr.len(), 0);
        // SAFETY: both buffers hold vr.len() elements.
        let s = status(unsafe { (self.f().get_boolean)(self.comp, vr.as_ptr(), vr.len(), raw.as_mut_ptr()) });
        for (o, r) in out.iter_mut().zip(&raw) {
            *o = *r != 0;
        }
        self.booleans = raw;
        s
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Status {
        assert_eq!(vr.len(), v.len());
        // SAFETY: both slices hold vr.len() elements.
        status(unsafe { (self.f().set_real)(self.comp, vr.as_ptr(), vr.len(), v.as_ptr()) })
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vr: &[u32], v: &[i32]) -> Status {
        assert_eq!(vr.len(), v.len());
        // SAFETY: both slices hold vr.len() elements.
        status(unsafe { (self.f().set_integer)(self.comp, vr.as_ptr(), vr.len(), v.as_ptr()) })
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vr: &[u32], v: &[bool]) -> Status {
        assert_eq!(vr.len(), v.len());
        let mut raw = std::mem::take(&mut self.booleans);
        raw.clear();
        raw.extend(v.iter().map(|&b| c_int::from(b)));
        // SAFETY: both buffers hold vr.len() elements.
        let s = status(unsafe { (self.f().set_boolean)(self.comp, vr.as_ptr(), vr.len(), raw.as_ptr()) });
        self.booleans = raw;
        s
    }

    /// `fmi2GetFMUstate` into a new state.
    pub fn get_state(&mut self) -> Result<FmuState, Status> {
        let mut s: *mut c_void = std::ptr::null_mut();
        // SAFETY: `s` is a writable NULL slot.
        let st = status(unsafe { (self.f().get_fmu_state)(self.comp, &mut s) });
        if st <= Status::Warning { Ok(FmuState(s)) } else { Err(st) }
    }

    /// `fmi2SetFMUstate`.
    pub fn set_state(&mut self, s: &FmuState) -> Status {
        // SAFETY: `s` was made by this instance.
        status(unsafe { (self.f().set_fmu_state)(self.comp, s.0) })
    }

    /// `fmi2FreeFMUstate`.
    pub fn free_state(&mut self, mut s: FmuState) -> Status {
        // SAFETY: `s` was made by this instance; the FMU sets it to NULL.
        status(unsafe { (self.f().free_fmu_state)(self.comp, &mut s.0) })
    }

    /// `fmi2SerializedFMUstateSize` + `fmi2SerializeFMUstate`.
    pub fn serialize_state(&mut self, s: &FmuState) -> Result<Vec<u8>, Status> {
        let mut size = 0usize;
        // SAFETY: `size` writable, `s` made by this instance.
        let st = status(unsafe { (self.f().serialized_fmu_state_size)(self.comp, s.0, &mut size) });
        if st > Status::Warning {
            return Err(st);
        }
        let mut buf = vec![0u8; size];
        // SAFETY: `buf` holds `size` bytes.
        let st =
            status(unsafe { (self.f().serialize_fmu_state)(self.comp, s.0, buf.as_mut_ptr() as *mut c_char, size) });
        if st <= Status::Warning { Ok(buf) } else { Err(st) }
    }

    /// `fmi2DeSerializeFMUstate` into a new state.
    pub fn deserialize_state(&mut self, bytes: &[u8]) -> Result<FmuState, Status> {
        let mut s: *mut c_void = std::ptr::null_mut();
        // SAFETY: `bytes` readable, `s` a writable NULL slot.
        let st = status(unsafe {
            (self.f().deserialize_fmu_state)(self.comp, bytes.as_ptr() as *const c_char, bytes.len(), &mut s)
        });
        if st <= Status::Warning { Ok(FmuState(s)) } else { Err(st) }
    }
}

impl Drop for Slave {
    fn drop(&mut self) {
        // SAFETY: the component is live and freed exactly once, here; `callbacks` and the log
        // are dropped after the FMU is done with them.
        unsafe { (self.lib.fns.free_instance)(self.comp) };
        let _ = &self.callbacks;
    }
}

unsafe extern "C" fn alloc_zeroed(n: usize, size: usize) -> *mut c_void {
    // SAFETY: calloc semantics as fmi2CallbackAllocateMemory requires.
    unsafe { libc_calloc(n, size) }
}

unsafe extern "C" fn free_mem(p: *mut c_void) {
    // SAFETY: `p` came from alloc_zeroed.
    unsafe { libc_free(p) }
}

unsafe extern "C" {
    #[link_name = "calloc"]
    fn libc_calloc(n: usize, size: usize) -> *mut c_void;
    #[link_name = "free"]
    fn libc_free(p: *mut c_void);
}
