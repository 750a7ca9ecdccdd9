//! Unit tests of the C entry points (through the generic functions, no cdylib).
//!
//! Each `unsafe` block below is a sequence of calls on the live component(s) its comment
//! names, so the blocks are not split per call.

#![allow(clippy::multiple_unsafe_ops_per_block)]

use std::ffi::CString;

use serde::{Deserialize, Serialize};

use std::ffi::{c_int, c_void};

use super::handles::{Kind, lookup, model_tag, register, unregister};
use super::ptr::text;
use super::*;
use crate::instance::Status;
use crate::model::Model;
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
    fn guid() -> std::borrow::Cow<'static, str> {
        std::borrow::Cow::Owned(crate::description::guid::<Self>())
    }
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
    let c =
        unsafe { instantiate::<PanicModel>(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0) };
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
    fn guid() -> std::borrow::Cow<'static, str> {
        std::borrow::Cow::Owned(crate::description::guid::<Self>())
    }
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
    // SAFETY: on the C calling conventions of the shipped platforms a callee with the fixed
    // arguments may be called through the variadic type (the platform assumption stated in
    // csifoc-fmi2-import's `ffi.rs`, checked on each platform by tests/platforms.rs).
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
        assert!(lookup::<PanicModel>(*t, Kind::Component).is_none() && lookup::<PanicModel>(*t, Kind::State).is_none());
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
