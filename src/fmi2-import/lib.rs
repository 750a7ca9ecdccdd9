//! The importer side of the FMI 2.0 C ABI: loads any FMI 2.0 Co-Simulation binary with
//! libloading, resolves its `fmi2*` symbols and wraps one instance ([`Fmu2Instance`]) in a
//! thin safe API that returns every status and keeps the FMU's log. FMU states
//! ([`SavedState`]) belong to the instance that made it; the binary's raw functions
//! ([`Functions`]) are reachable only through a borrow of their [`Library`].
//!
//! Owns: the log kept for each instance ([`LogBook`], [`LogLine`]) and the status
//! conversions; the `unsafe` calls into a foreign FMU live in one module, `ffi.rs`. Must not
//! decide anything about simulation: callers (the master, the tests) choose the call
//! order — including illegal ones, which is how the tests check the FMUs refuse them.

use std::ffi::c_int;
use std::sync::Mutex;

use csifoc_fmi2::Status;

mod ffi;

pub use ffi::{Fmu2Instance, Functions, Library, SavedState};

/// One line an FMU logged (or the importer, category `importer`, for a call it refused).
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

    fn push(&self, line: LogLine) {
        if let Ok(mut l) = self.lines.lock() {
            l.push(line);
        }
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
