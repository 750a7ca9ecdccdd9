//! Conversions of what the importer passes: C strings and arrays to Rust borrows, and the
//! importer's `fmi3LogMessageCallback` as the instance's [`LogSink`].
//!
//! Owns: the pointer-to-reference conversions (each with its contract) and [`CLogger`].
//! Must not touch: instances, handles or the calling sequence.

use std::ffi::{CStr, CString, c_int};

use super::{Fmi3InstanceEnvironment, Fmi3LogMessageCallback, Fmi3String};
use crate::instance::{LogSink, Status};

pub(super) struct CLogger {
    pub(super) log_message: Option<Fmi3LogMessageCallback>,
    pub(super) env: Fmi3InstanceEnvironment,
}

// SAFETY: the instanceEnvironment pointer is opaque to the FMU and only handed back to the
// importer's logMessage, on whichever thread the importer calls the instance from; the
// standard makes the importer responsible for it.
unsafe impl Send for CLogger {}

fn c_text(s: &str) -> CString {
    CString::new(s.replace('\0', "\\0")).unwrap_or_default()
}

impl LogSink for CLogger {
    fn log(&self, status: Status, category: &str, message: &str) {
        let Some(log_message) = self.log_message else { return };
        let cat = c_text(category);
        let msg = c_text(message);
        // SAFETY: the callback was given by the importer at instantiation; both strings are
        // valid NUL-terminated for the duration of the call (FMI 3.0's logMessage takes the
        // message as text, not as a printf format).
        unsafe { log_message(self.env, status as c_int, cat.as_ptr(), msg.as_ptr()) };
    }
}

/// # Safety
/// `p` is NULL or a NUL-terminated C string valid for the call.
pub(super) unsafe fn text<'a>(p: Fmi3String) -> Option<std::borrow::Cow<'a, str>> {
    if p.is_null() {
        None
    } else {
        // SAFETY: per the contract, `p` is a valid NUL-terminated string.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy())
    }
}

/// # Safety
/// `p` points to `n` readable elements when `n > 0`.
pub(super) unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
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
pub(super) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: per the contract.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}
