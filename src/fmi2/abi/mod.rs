//! The exporter's FMI 2.0 C ABI: one generic set of `fmi2*` entry points, instantiated for a
//! model by [`export_fmi2!`](crate::export_fmi2) in that model's cdylib crate. (The importer
//! side, used by the master and the tests, is the crate `csifoc-fmi2-import`.)
//!
//! This module and its children are the only code of the FMU side allowed `unsafe`; each
//! child owns one responsibility:
//! - `component.rs`: `fmi2Instantiate`, `fmi2FreeInstance` and the instance functions;
//! - `states.rs`: the FMU-state functions, with the owner check of every state handle;
//! - `handles.rs`: the registry of live handles (no `unsafe`);
//! - `ptr.rs`: C strings and arrays to Rust borrows, the importer's logger;
//! - `guard.rs`: `catch_unwind` and the panic hook (no `unsafe`);
//! - `alloc.rs`: the counting allocator of tests and benchmarks;
//! - `export.rs`: the `export_fmi2!` macro with the `extern "C"` symbols.
//!
//! Owns: the C types shared with the importer. Must not hold any logic of its own: the
//! calling sequence and all checks live in `instance/`.
//!
//! Handles. The `fmi2Component` and `fmi2FMUstate` values handed to the importer are not
//! addresses but tokens (`handles.rs`: model tag, kind, generation, slot). Every call
//! looks the token up, without a lock, before anything is dereferenced, so a freed handle
//! (even when the allocator hands the same address out again), a handle of another FMU
//! loaded in the same process, of another kind, or garbage is refused with `fmi2Error`; a
//! state is found only together with the instance that made it.
//!
//! Panics. A panic inside an `fmi2*` call is caught before it reaches the importer and
//! becomes `fmi2Error` with the message logged through the importer's logger only. A
//! panic hook installed once per library prints nothing for panics raised inside an
//! `fmi2*` call of this library (a thread-local flag set by the wrapper) and hands every
//! other panic to the hook that was installed before it, so an importer written in Rust
//! keeps its own hook for its own panics.

#![allow(unsafe_code)]

use std::ffi::{CStr, c_char, c_int, c_uint, c_void};

mod alloc;
mod component;
mod export;
mod guard;
mod handles;
mod ptr;
mod states;

pub use alloc::{CountingAlloc, counted_allocations};
pub use component::*;
pub use states::*;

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

/// The token a handle carries (handles are tokens, not addresses: `handles.rs`).
fn token(handle: *mut c_void) -> u64 {
    handle as usize as u64
}

/// `fmi2GetTypesPlatform`'s answer.
pub static TYPES_PLATFORM: &CStr = c"default";
/// `fmi2GetVersion`'s answer.
pub static VERSION: &CStr = c"2.0";

#[cfg(test)]
mod no_alloc_tests;
#[cfg(test)]
mod tests;
