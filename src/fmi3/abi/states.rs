//! The FMU-state entry points (`fmi3GetFMUState` … `fmi3DeserializeFMUState`) and the
//! boxes behind `fmi3FMUState` handles.
//!
//! An FMU state belongs to the instance that made it (FMI 3.0: the state functions take
//! the instance and a state of it). The registry stores the maker's component token
//! with each state, and every function here looks a state up together with the calling
//! component: a live state of another instance is refused with `fmi3Error` and a log line
//! saying whose it is, before anything is read or written (states move between instances
//! as serialized bytes). The box is lent to a closure only — `&` for the functions that read
//! it (set, size, serialize), `&mut` only for those that overwrite it (get and deserialize
//! into an existing state) — so no reference outlives the call.
//!
//! Owns: [`StateBox`], the state functions, freeing an instance's states. Must not touch:
//! the calling sequence and the checks of a state's content (`instance/snapshot.rs`), the
//! token layout (`handles.rs`).

use super::component::with;
use super::handles::{self, StateLookup};
use super::ptr::{slice, slice_mut};
use super::{Fmi3FmuState, Fmi3Instance, Fmi3Status, token};
use crate::instance::{Instance, Snapshot, Status};
use csifoc_fmi_model::Model;

/// What an `fmi3FMUState` handle points to.
struct StateBox<M: Model> {
    snapshot: Snapshot<M>,
}

/// The refusal of a handle that is not a state of this instance, logged through it.
#[cold]
fn refused<M: Model>(i: &Instance<M>, function: &str, what: &str, why: StateLookup) -> Status {
    match why {
        StateLookup::Foreign => i.bad_argument(
            function,
            &format!(
                "{what} is a state of another instance of this FMU; an FMU state belongs to the instance that made it \
                 (move states between instances with fmi3SerializeFMUState and fmi3DeserializeFMUState); nothing was \
                 changed"
            ),
        ),
        StateLookup::NotLive => i.bad_argument(
            function,
            &format!("{what} is NULL, freed, or not a state of this FMU (of another FMU, a component, garbage)"),
        ),
    }
}

/// Run `f` on the state `s` if it is a live state of model `M` made by the component
/// `owner`; the reason otherwise (nothing is dereferenced for a handle the registry does
/// not hold for this owner). The borrow cannot leave `f`.
///
/// # Safety
/// The importer does not free `s` while the call runs (FMI 3.0: one call at a time per
/// instance, and a state is used only with its instance — which the owner check enforces,
/// so no other instance's call can reach this box meanwhile).
unsafe fn read_state<M: Model, R>(
    s: Fmi3FmuState,
    owner: u64,
    f: impl FnOnce(&StateBox<M>) -> R,
) -> Result<R, StateLookup> {
    let addr = handles::lookup_state::<M>(token(s), owner)?;
    // SAFETY: the registry holds only live boxes made by `new_state::<M>`, removed before
    // they are freed; per the contract nothing else uses this one during the call.
    let b = unsafe { &*(addr as *const StateBox<M>) };
    Ok(f(b))
}

/// [`read_state`] lending the box mutably, for the functions that overwrite a state.
///
/// # Safety
/// As [`read_state`].
unsafe fn write_state<M: Model, R>(
    s: Fmi3FmuState,
    owner: u64,
    f: impl FnOnce(&mut StateBox<M>) -> R,
) -> Result<R, StateLookup> {
    let addr = handles::lookup_state::<M>(token(s), owner)?;
    // SAFETY: as in `read_state`; the one borrow of the box lives only during `f`.
    let b = unsafe { &mut *(addr as *mut StateBox<M>) };
    Ok(f(b))
}

/// A new state box, registered for `owner`; its token, or `None` (nothing kept) when the
/// registry is full.
fn new_state<M: Model>(owner: u64, snapshot: Snapshot<M>) -> Option<Fmi3FmuState> {
    let boxed = Box::into_raw(Box::new(StateBox { snapshot }));
    match handles::register::<M>(handles::Kind::State, boxed as usize, owner) {
        Some(t) => Some(t as usize as Fmi3FmuState),
        None => {
            // SAFETY: made just above and never handed out: dropped once.
            drop(unsafe { Box::from_raw(boxed) });
            None
        }
    }
}

/// Drop the state boxes at `addrs` (removed from the registry by `fmi3FreeInstance`).
///
/// # Safety
/// Each address is a box made by `new_state::<M>` that was just removed from the registry
/// (so no later call reaches it), each given once.
pub(super) unsafe fn drop_states<M: Model>(addrs: Vec<usize>) {
    for addr in addrs {
        // SAFETY: per the contract, dropped exactly once.
        drop(unsafe { Box::from_raw(addr as *mut StateBox<M>) });
    }
}

/// The refusal when no new state can be registered.
#[cold]
fn too_many_states<M: Model>(i: &Instance<M>, function: &str) -> Status {
    i.bad_argument(
        function,
        &format!(
            "{} FMU instances and states are live in this process, the most this library holds; free \
             states with fmi3FreeFMUState first",
            handles::CAPACITY
        ),
    )
}

/// Store `snapshot` in the state `*slot` names, or in a new one when `*slot` is NULL.
/// A non-NULL `*slot` that is not a live state of this instance is refused.
///
/// # Safety
/// As [`read_state`].
unsafe fn store_state<M: Model>(
    owner: u64,
    i: &Instance<M>,
    function: &str,
    slot: &mut Fmi3FmuState,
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
    let stored = unsafe { write_state::<M, ()>(*slot, owner, |b| b.snapshot = snapshot) };
    match stored {
        Ok(()) => Status::Ok,
        Err(why) => refused(i, function, "*FMUstate (to overwrite; NULL for a new state)", why),
    }
}

/// `fmi3GetFMUState`: a new state, or the one `*state` names overwritten.
///
/// # Safety
/// `state` NULL or writable; `*state` NULL or a state of this instance.
pub unsafe fn get_fmu_state<M: Model>(c: Fmi3Instance, state: *mut Fmi3FmuState) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        // SAFETY: `state` is NULL or writable (contract).
        let Some(slot) = (unsafe { state.as_mut() }) else {
            return i.bad_argument("fmi3GetFMUState", "FMUstate is NULL");
        };
        match i.get_state() {
            // SAFETY: forwarded contract.
            Ok(snapshot) => unsafe { store_state(token(c), i, "fmi3GetFMUState", slot, snapshot) },
            Err(s) => s,
        }
    };
    // SAFETY: forwarded contract (a handle that is not a live component is refused).
    unsafe { with::<M>(c, "fmi3GetFMUState", body) }
}

/// `fmi3SetFMUState`.
///
/// # Safety
/// `state` a state of this instance (anything else is refused without being dereferenced).
pub unsafe fn set_fmu_state<M: Model>(c: Fmi3Instance, state: Fmi3FmuState) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        // SAFETY: forwarded contract.
        let done = unsafe { read_state::<M, Status>(state, token(c), |b| i.set_state(&b.snapshot)) };
        done.unwrap_or_else(|why| refused(i, "fmi3SetFMUState", "FMUstate", why))
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi3SetFMUState", body) }
}

/// `fmi3FreeFMUState`: frees `*state` and sets it to NULL.
///
/// # Safety
/// `state` NULL or writable; `*state` NULL or a state of this instance.
pub unsafe fn free_fmu_state<M: Model>(c: Fmi3Instance, state: *mut Fmi3FmuState) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        let s = i.state_call("fmi3FreeFMUState");
        if s != Status::Ok {
            return s;
        }
        // SAFETY: `state` is NULL or writable (contract).
        let Some(slot) = (unsafe { state.as_mut() }) else {
            return i.bad_argument("fmi3FreeFMUState", "FMUstate is NULL");
        };
        if slot.is_null() {
            return Status::Ok;
        }
        match handles::unregister_state::<M>(token(*slot), token(c)) {
            Ok(addr) => {
                // SAFETY: made by `new_state` and just removed from the registry: dropped once.
                unsafe { drop_states::<M>(vec![addr]) };
                *slot = std::ptr::null_mut();
                Status::Ok
            }
            Err(why) => refused(i, "fmi3FreeFMUState", "*FMUstate", why),
        }
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi3FreeFMUState", body) }
}

/// `fmi3SerializedFMUStateSize`.
///
/// # Safety
/// `state` a state of this instance; `size` NULL or writable.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: Fmi3Instance,
    state: Fmi3FmuState,
    size: *mut usize,
) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        let s = i.state_call("fmi3SerializedFMUStateSize");
        if s != Status::Ok {
            return s;
        }
        // SAFETY: `size` is NULL or writable (contract).
        let Some(size) = (unsafe { size.as_mut() }) else {
            return i.bad_argument("fmi3SerializedFMUStateSize", "size is NULL");
        };
        // SAFETY: forwarded contract.
        let bytes = unsafe { read_state::<M, _>(state, token(c), |b| i.serialize(&b.snapshot)) };
        match bytes {
            Ok(Ok(bytes)) => {
                *size = bytes.len();
                Status::Ok
            }
            Ok(Err(s)) => s,
            Err(why) => refused(i, "fmi3SerializedFMUStateSize", "FMUstate", why),
        }
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi3SerializedFMUStateSize", body) }
}

/// `fmi3SerializeFMUState`.
///
/// # Safety
/// `state` a state of this instance; `bytes` NULL or writable for `size` bytes.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: Fmi3Instance,
    state: Fmi3FmuState,
    bytes: *mut u8,
    size: usize,
) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        let s = i.state_call("fmi3SerializeFMUState");
        if s != Status::Ok {
            return s;
        }
        // SAFETY: forwarded contract.
        let data = match unsafe { read_state::<M, _>(state, token(c), |b| i.serialize(&b.snapshot)) } {
            Ok(Ok(d)) => d,
            Ok(Err(s)) => return s,
            Err(why) => return refused(i, "fmi3SerializeFMUState", "FMUstate", why),
        };
        if size < data.len() {
            return i.bad_argument(
                "fmi3SerializeFMUState",
                &format!(
                    "the buffer has {size} bytes but the state needs {} (ask fmi3SerializedFMUStateSize)",
                    data.len()
                ),
            );
        }
        // SAFETY: `bytes` is NULL or writable for `size` ≥ data.len() bytes (contract).
        let Some(out) = (unsafe { slice_mut(bytes, data.len()) }) else {
            return i.bad_argument("fmi3SerializeFMUState", "serializedState is NULL");
        };
        out.copy_from_slice(&data);
        Status::Ok
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi3SerializeFMUState", body) }
}

/// `fmi3DeserializeFMUState`.
///
/// # Safety
/// `bytes` NULL or readable for `size` bytes; `state` NULL or writable, `*state` NULL or a
/// state of this instance.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: Fmi3Instance,
    bytes: *const u8,
    size: usize,
    state: *mut Fmi3FmuState,
) -> Fmi3Status {
    let body = |i: &mut Instance<M>| {
        // SAFETY: `bytes` is NULL or readable for `size` bytes (contract).
        let data = unsafe { slice(bytes, size) };
        // SAFETY: `state` is NULL or writable (contract).
        let slot = unsafe { state.as_mut() };
        let (Some(data), Some(slot)) = (data, slot) else {
            return i.bad_argument("fmi3DeserializeFMUState", "serializedState or FMUstate is NULL");
        };
        match i.deserialize(data) {
            // SAFETY: forwarded contract.
            Ok(snapshot) => unsafe { store_state(token(c), i, "fmi3DeserializeFMUState", slot, snapshot) },
            Err(s) => s,
        }
    };
    // SAFETY: forwarded contract.
    unsafe { with::<M>(c, "fmi3DeserializeFMUState", body) }
}
