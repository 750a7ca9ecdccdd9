//! The panic guard of every `fmi3*` entry point: `catch_unwind` around the call and a
//! panic hook that keeps the message of a panic inside an `fmi3*` call of this library out
//! of the importer's stderr (it goes to the importer's logger instead, through the
//! instance), while every other panic reaches the hook installed before.
//!
//! Owns: the hook, the thread-local flag "inside an fmi3* call" and the last panic's
//! message. Must not touch: instances, handles or pointers (no `unsafe` here).

use std::cell::{Cell, RefCell};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Once;

/// What a thread's `fmi3*` calls of this library keep, in one thread-local slot (one
/// lookup per call: in a shared library each costs a `__tls_get_addr`).
struct CallState {
    /// Set while this thread runs inside an `fmi3*` call of this library.
    inside: Cell<bool>,
    /// The message of the last panic raised inside an `fmi3*` call on this thread.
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

/// Run `f` as the body of an `fmi3*` call: panics are caught, print nothing, and come
/// back as their message (which the hook left in [`CallState::panic_message`], taken
/// here, so the slot is empty again before the next call).
#[inline]
pub(super) fn guarded<R>(f: impl FnOnce() -> R) -> Result<R, String> {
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

pub(super) fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}
