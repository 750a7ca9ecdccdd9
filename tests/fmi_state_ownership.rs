//! An FMU state belongs to the instance that made it, on both sides of the C ABI:
//! the importer (`csifoc_fmi2_import::Fmu2Instance`) refuses another instance's state, and a
//! state whose instance was freed, before anything reaches the FMU (a freed state cannot be
//! named at all: `free_state` consumes it, the `compile_fail` doctest of `SavedState`); the
//! exporter (`csifoc_fmi2::abi`) refuses a live state of another instance with fmi2Error and
//! a log line saying why, and changes nothing.

// A test of the FMUs through their C ABI: it calls the raw `fmi2*` functions (with another
// instance's state on purpose), which is `unsafe` by nature; each block says what it passes.
#![allow(unsafe_code)]

mod common;

use std::ffi::c_void;

use common::*;
use csifoc::fmi2::Status;

#[test]
fn the_importer_refuses_another_instances_state() {
    let fmu = open_plant();
    let mut a = ready_named(&fmu, "a");
    let mut b = ready_named(&fmu, "b");
    let state = a.get_state().expect("fmi2GetFMUstate");
    assert_eq!(b.set_state(&state), Status::Error, "b accepted a's state");
    assert!(log_contains(&b, "made by another instance"), "no reason logged:\n{}", b.log().text());
    assert_eq!(b.serialize_state(&state).err(), Some(Status::Error));
    // a's own state still works for a, and moves to b as bytes
    assert_eq!(a.set_state(&state), Status::Ok);
    let bytes = a.serialize_state(&state).expect("fmi2SerializeFMUstate");
    let copy = b.deserialize_state(&bytes).expect("fmi2DeSerializeFMUstate");
    assert_eq!(b.set_state(&copy), Status::Ok);
    assert_eq!(b.free_state(copy), Status::Ok);
    // freeing through the wrong instance is refused too (a frees it with itself)
    assert_eq!(b.free_state(state), Status::Error);
}

#[test]
fn the_importer_refuses_a_state_whose_instance_was_freed() {
    let fmu = open_plant();
    let mut a = ready_named(&fmu, "a");
    let state = a.get_state().expect("fmi2GetFMUstate");
    drop(a); // fmi2FreeInstance frees the instance's states: the handle is stale now
    let mut b = ready_named(&fmu, "b");
    assert_eq!(b.set_state(&state), Status::Error, "a state of a freed instance was accepted");
    assert_eq!(b.serialize_state(&state).err(), Some(Status::Error));
    assert_eq!(b.free_state(state), Status::Error);
    assert!(log_contains(&b, "made by another instance (or by an instance that was freed)"));
    // b is unharmed
    assert_eq!(b.do_step(0.0, 1e-4), Status::Ok);
}

#[test]
fn the_exporter_refuses_a_state_of_another_instance_and_logs_why() {
    for file in [PLANT_FMU, CONTROLLER_FMU] {
        let fmu = open(file);
        let mut a = ready_named(&fmu, "a");
        let b = ready_named(&fmu, "b");
        let f = fmu.library().functions();
        let (ca, cb) = (a.component(), b.component());
        let mut s: *mut c_void = std::ptr::null_mut();
        // SAFETY: a live component of this library and a writable NULL slot.
        assert_eq!(unsafe { f.get_fmu_state(ca, &mut s) }, 0);
        assert!(!s.is_null());
        let before = b.log().take().len();
        // SAFETY: a live component; `s` is a live state of another instance, which the FMU
        // must refuse before it dereferences anything.
        assert_eq!(unsafe { f.set_fmu_state(cb, s) }, Status::Error as i32, "{file}: fmi2SetFMUstate");
        let lines = b.log().take();
        assert!(
            lines.iter().any(|l| l.status == 3 && l.message.contains("a state of another instance of this FMU")),
            "{file}: no reason logged ({before} lines before):\n{lines:?}"
        );
        let mut size = 0usize;
        // SAFETY: as above; `size` is writable.
        assert_eq!(unsafe { f.serialized_fmu_state_size(cb, s, &mut size) }, 3, "{file}: size");
        let mut buf = [0u8; 8];
        // SAFETY: as above; the buffer holds 8 bytes.
        assert_eq!(unsafe { f.serialize_fmu_state(cb, s, buf.as_mut_ptr().cast(), 8) }, 3, "{file}: serialize");
        let mut overwrite = s;
        // SAFETY: as above, as the state to overwrite.
        assert_eq!(unsafe { f.get_fmu_state(cb, &mut overwrite) }, 3, "{file}: get into it");
        let mut to_free = s;
        // SAFETY: as above, as the state to free.
        assert_eq!(unsafe { f.free_fmu_state(cb, &mut to_free) }, 3, "{file}: free");
        assert_eq!(to_free, s, "{file}: a refused free set the handle to NULL");
        // the state is still a's, and works for a
        // SAFETY: a live component and its own live state.
        assert_eq!(unsafe { f.set_fmu_state(ca, s) }, 0, "{file}: a's own state");
        // SAFETY: as above; freed once, and set to NULL.
        assert_eq!(unsafe { f.free_fmu_state(ca, &mut s) }, 0);
        assert!(s.is_null());
        assert_eq!(a.do_step(0.0, 1e-4), Status::Ok);
    }
}
