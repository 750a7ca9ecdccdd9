//! The exporter's FMI 3.0 C ABI: one generic set of `fmi3*` entry points, instantiated for a
//! model by [`export_fmi3!`](crate::export_fmi3) in that model's cdylib crate.
//!
//! This module and its children are the only code of the 3.0 layer allowed `unsafe`; each
//! child owns one responsibility, as in the 2.0 layer:
//! - `component.rs`: the three fmi3Instantiate* functions, `fmi3FreeInstance` and the
//!   instance functions, including those of capabilities not offered;
//! - `states.rs`: the FMU-state functions, with the owner check of every state handle;
//! - `handles.rs`: the registry of live handles (no `unsafe`);
//! - `ptr.rs`: C strings and arrays to Rust borrows, the importer's `logMessage`;
//! - `guard.rs`: `catch_unwind` and the panic hook (no `unsafe`);
//! - `export.rs`: the `export_fmi3!` macro with the `extern "C"` symbols of fmi3Functions.h.
//!
//! Owns: the C types of fmi3PlatformTypes.h and fmi3FunctionTypes.h. Must not hold any
//! logic of its own: the calling sequence and all checks live in `instance/`.
//!
//! Handles are tokens, not addresses (`handles.rs`), looked up before anything is
//! dereferenced, so a freed, foreign (another FMU's, an FMI 2.0 one's), wrong-kind or garbage
//! handle is refused with `fmi3Error`. A panic inside an `fmi3*` call is caught before it
//! reaches the importer and becomes `fmi3Error` with its message sent to `logMessage` only;
//! nothing is ever printed to stderr.
//!
//! `fmi3Boolean` and `fmi3Clock` are C `bool`s; they are read as bytes ([`Fmi3Boolean`]) so
//! that an importer passing a byte other than 0 or 1 cannot cause undefined behaviour (any
//! non-zero byte is true), and written as 0 or 1.

#![allow(unsafe_code)]

use std::ffi::{CStr, c_char, c_int, c_void};

mod component;
mod export;
mod guard;
mod handles;
mod ptr;
mod states;

pub use component::*;
pub use export::FMI3_EXPORTS;
pub use states::*;

/// `fmi3Instance`.
pub type Fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`.
pub type Fmi3InstanceEnvironment = *mut c_void;
/// `fmi3FMUState`.
pub type Fmi3FmuState = *mut c_void;
/// `fmi3ValueReference`.
pub type Fmi3ValueReference = u32;
/// `fmi3Status` as returned over the ABI.
pub type Fmi3Status = c_int;
/// `fmi3String`.
pub type Fmi3String = *const c_char;
/// `fmi3Boolean` (C `bool`, one byte), read as a byte.
pub type Fmi3Boolean = u8;
/// `fmi3Clock` (C `bool`), read as a byte.
pub type Fmi3Clock = u8;
/// `fmi3Byte`.
pub type Fmi3Byte = u8;
/// `fmi3Binary`.
pub type Fmi3Binary = *const Fmi3Byte;
/// `fmi3IntervalQualifier` and `fmi3DependencyKind` (C enums).
pub type Fmi3Enum = c_int;
/// `fmi3LogMessageCallback`.
pub type Fmi3LogMessageCallback = unsafe extern "C" fn(Fmi3InstanceEnvironment, Fmi3Status, Fmi3String, Fmi3String);
/// A callback these FMUs never call (`intermediateUpdate`, `clockUpdate`,
/// `lockPreemption`, `unlockPreemption`): taken as an opaque pointer.
pub type Fmi3UnusedCallback = *const c_void;

/// The token a handle carries (handles are tokens, not addresses: `handles.rs`).
fn token(handle: *mut c_void) -> u64 {
    handle as usize as u64
}

/// `fmi3GetVersion`'s answer.
pub static VERSION: &CStr = c"3.0";

#[cfg(test)]
mod tests;
