//! Unit tests of the FMI 3.0 C entry points (through the generic functions, no cdylib): the
//! calling sequence, the argument checks and their log lines, the step outputs, FMU states,
//! panics, and handles of other kinds and FMUs.
//!
//! Each `unsafe` block below is a sequence of calls on the live instance(s) its comment
//! names, so the blocks are not split per call.

#![allow(clippy::multiple_unsafe_ops_per_block)]

use std::borrow::Cow;
use std::ffi::{CStr, CString, c_char, c_void};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use super::*;
use crate::instance::Status;
use crate::{DefaultExperiment, Model, ModelInfo, StepLog, Values, VarDecl};

crate::variables! {
    enum TestVar {
        x = real_input(0.0, "").min(-10.0).max(10.0),
        gain = real_parameter(2.0, "").min(0.0),
        k = real_parameter(1.0, "").tunable(),
        n = integer_parameter(3),
        on = boolean_input(false),
        y = real_output(""),
        count = integer_output(),
        big = boolean_output(),
    }
}

/// y = gain·k·x after each step; count = steps taken; big = y > 5; panics when x = 9.
#[derive(Clone, Serialize, Deserialize)]
struct TestModel {
    steps: i32,
    y: f64,
}

const INFO: ModelInfo = ModelInfo {
    model_identifier: "Fmi3TestModel",
    description: "test",
    version: "0",
    default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 0.1 },
    notes_html: String::new,
};

impl Model for TestModel {
    fn info() -> &'static ModelInfo {
        &INFO
    }
    fn variables() -> &'static [VarDecl] {
        TestVar::TABLE
    }
    fn guid() -> Cow<'static, str> {
        Cow::Borrowed("{not-used-by-fmi3}")
    }
    fn instantiation_token() -> Cow<'static, str> {
        Cow::Owned(crate::description::instantiation_token::<Self>())
    }
    fn initialize(v: &Values, _: f64, _: &mut StepLog) -> Result<Self, String> {
        if v.integer(TestVar::n) < 0 {
            return Err("n must be >= 0".into());
        }
        Ok(TestModel { steps: 0, y: 0.0 })
    }
    fn write_outputs(&self, v: &mut Values) {
        v.set_real(TestVar::y, self.y);
        v.set_integer(TestVar::count, self.steps);
        v.set_boolean(TestVar::big, self.y > 5.0);
    }
    fn do_step(&mut self, _: f64, _: f64, v: &Values, _: &mut StepLog) -> Result<(), String> {
        assert!(v.real(TestVar::x) != 9.0, "boom: x = 9");
        self.steps += 1;
        self.y = v.real(TestVar::gain) * v.real(TestVar::k) * v.real(TestVar::x);
        Ok(())
    }
    fn retune(&mut self, v: &Values) -> Result<(), String> {
        if v.real(TestVar::k) > 100.0 { Err("k above 100 is refused by the model".into()) } else { Ok(()) }
    }
}

/// The lines logged through `logMessage`, per instance environment (a leaked Mutex).
type Log = Mutex<Vec<(i32, String, String)>>;

unsafe extern "C" fn log_message(env: *mut c_void, status: Fmi3Status, category: Fmi3String, message: Fmi3String) {
    // SAFETY: `env` is the `Log` the test passed; the strings are valid for the call.
    let (log, cat, msg) = unsafe { (&*(env as *const Log), CStr::from_ptr(category), CStr::from_ptr(message)) };
    log.lock().unwrap().push((status, cat.to_string_lossy().into_owned(), msg.to_string_lossy().into_owned()));
}

struct Fixture {
    c: Fmi3Instance,
    log: &'static Log,
}

impl Fixture {
    fn last(&self) -> String {
        self.log.lock().unwrap().last().map(|l| l.2.clone()).unwrap_or_default()
    }
    fn lines(&self) -> usize {
        self.log.lock().unwrap().len()
    }
}

fn token() -> CString {
    CString::new(crate::description::instantiation_token::<TestModel>()).unwrap()
}

fn instantiate_with(token: &CStr, event_mode: u8, n_required: usize) -> Fixture {
    let log: &'static Log = Box::leak(Box::new(Mutex::new(Vec::new())));
    let name = CString::new("t").unwrap();
    // SAFETY: valid C strings, no required variables array (n_required only counts), a
    // logger valid for the whole test (leaked).
    let c = unsafe {
        instantiate_co_simulation::<TestModel>(
            name.as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            0,
            0,
            event_mode,
            0,
            [0u32; 4].as_ptr(),
            n_required,
            log as *const Log as *mut c_void,
            Some(log_message),
            std::ptr::null(),
        )
    };
    Fixture { c, log }
}

fn instance() -> Fixture {
    let f = instantiate_with(&token(), 0, 0);
    assert!(!f.c.is_null(), "instantiation failed: {}", f.last());
    f
}

const OK: Fmi3Status = Status::Ok as Fmi3Status;
const ERROR: Fmi3Status = Status::Error as Fmi3Status;
const DISCARD: Fmi3Status = Status::Discard as Fmi3Status;

/// (status, eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)
fn step(c: Fmi3Instance, t: f64, h: f64) -> (Fmi3Status, u8, u8, u8, f64) {
    let (mut e, mut term, mut early, mut last) = (7u8, 7u8, 7u8, f64::NAN);
    // SAFETY: `c` is a live instance of the caller; the outputs are locals.
    let s = unsafe { do_step::<TestModel>(c, t, h, 0, &mut e, &mut term, &mut early, &mut last) };
    (s, e, term, early, last)
}

fn get_real(c: Fmi3Instance, vr: u32) -> f64 {
    let mut v = [f64::NAN];
    // SAFETY: `c` is live; one value reference, one value.
    assert_eq!(unsafe { get_float64::<TestModel>(c, [vr].as_ptr(), 1, v.as_mut_ptr(), 1) }, OK);
    v[0]
}

fn set_real(c: Fmi3Instance, vr: u32, x: f64) -> Fmi3Status {
    // SAFETY: `c` is live; one value reference, one value.
    unsafe { set_float64::<TestModel>(c, [vr].as_ptr(), 1, [x].as_ptr(), 1) }
}

fn initialized() -> Fixture {
    let f = instance();
    // SAFETY: `f.c` is the live instance just made.
    unsafe {
        assert_eq!(enter_initialization_mode::<TestModel>(f.c, 0, 0.0, 0.0, 1, 1.0), OK);
        assert_eq!(exit_initialization_mode::<TestModel>(f.c), OK);
    }
    f
}

#[test]
fn a_run_steps_reports_its_outputs_and_follows_the_state_machine() {
    let f = instance();
    let (x, y, gain) = (TestVar::x as u32, TestVar::y as u32, TestVar::gain as u32);
    assert_eq!(step(f.c, 0.0, 0.1).0, ERROR, "no step before initialization");
    assert!(f.last().contains("illegal call sequence") && f.last().contains("Instantiated"), "{}", f.last());
    let mut v = [0.0];
    // SAFETY: `f.c` is live; arrays of one element.
    unsafe {
        assert_eq!(get_float64::<TestModel>(f.c, [y].as_ptr(), 1, v.as_mut_ptr(), 1), ERROR, "no get in Instantiated");
        assert_eq!(set_real(f.c, gain, 3.0), OK, "a fixed parameter before initialization");
        assert_eq!(enter_initialization_mode::<TestModel>(f.c, 0, 0.0, 0.0, 1, 1.0), OK);
        assert_eq!(get_real(f.c, y), 0.0, "initial output");
        assert_eq!(exit_initialization_mode::<TestModel>(f.c), OK);
        assert_eq!(exit_initialization_mode::<TestModel>(f.c), ERROR, "exit twice");
    }
    assert_eq!(set_real(f.c, x, 1.5), OK);
    assert_eq!(step(f.c, 0.0, 0.1), (OK, 0, 0, 0, 0.1));
    assert_eq!(get_real(f.c, y), 4.5, "gain 3 * k 1 * x 1.5");
    let mut count = [0i32];
    let mut big = [7u8];
    // SAFETY: `f.c` is live; arrays of one element.
    unsafe {
        assert_eq!(get_int32::<TestModel>(f.c, [TestVar::count as u32].as_ptr(), 1, count.as_mut_ptr(), 1), OK);
        assert_eq!(get_boolean::<TestModel>(f.c, [TestVar::big as u32].as_ptr(), 1, big.as_mut_ptr(), 1), OK);
    }
    assert_eq!((count[0], big[0]), (1, 0));
    assert_eq!(set_real(f.c, gain, 4.0), ERROR, "a fixed parameter in Step Mode");
    assert!(f.last().contains("fixed parameter"), "{}", f.last());
    assert_eq!(step(f.c, 0.2, 0.1).0, ERROR, "a gap between steps");
    assert!(f.last().contains("does not continue"), "{}", f.last());
    let (s, .., last) = step(f.c, 0.1, 0.95);
    assert_eq!((s, last), (ERROR, 0.1), "beyond stopTime; lastSuccessfulTime is where the instance is");
    // SAFETY: `f.c` is live.
    unsafe {
        assert_eq!(terminate::<TestModel>(f.c), OK);
        assert_eq!(set_real(f.c, x, 1.0), ERROR, "no set after fmi3Terminate");
        assert_eq!(get_real(f.c, y), 4.5, "outputs readable after fmi3Terminate");
        assert_eq!(reset::<TestModel>(f.c), OK);
        assert_eq!(enter_initialization_mode::<TestModel>(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(exit_initialization_mode::<TestModel>(f.c), OK);
        assert_eq!(get_real(f.c, gain), 2.0, "fmi3Reset restores the start values");
        free_instance::<TestModel>(f.c);
        assert_eq!(terminate::<TestModel>(f.c), ERROR, "a freed handle is refused");
    }
}

#[test]
fn instantiation_refuses_a_wrong_token_event_mode_and_intermediate_variables() {
    let wrong = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    let f = instantiate_with(&wrong, 0, 0);
    assert!(f.c.is_null());
    assert!(f.last().contains("instantiationToken mismatch") && f.last().contains("re-extract"), "{}", f.last());
    let f = instantiate_with(&token(), 1, 0);
    assert!(f.c.is_null() && f.last().contains("hasEventMode = false"), "{}", f.last());
    let f = instantiate_with(&token(), 0, 2);
    assert!(f.c.is_null() && f.last().contains("providesIntermediateUpdate = false"), "{}", f.last());
    let log: &'static Log = Box::leak(Box::new(Mutex::new(Vec::new())));
    // SAFETY: a logger valid for the whole test.
    let me = unsafe { instantiate_model_exchange::<TestModel>(log as *const Log as *mut c_void, Some(log_message)) };
    assert!(me.is_null());
    assert!(log.lock().unwrap()[0].2.contains("Co-Simulation FMU only"), "{:?}", log.lock().unwrap());
}

#[test]
fn bad_arguments_are_refused_with_a_log_line_and_change_nothing() {
    let f = initialized();
    let (x, y) = (TestVar::x as u32, TestVar::y as u32);
    assert_eq!(set_real(f.c, 99, 1.0), ERROR);
    assert!(f.last().contains("unknown value reference 99") && f.last().contains("0..=7"), "{}", f.last());
    assert_eq!(set_real(f.c, TestVar::n as u32, 1.0), ERROR, "an Int32 through fmi3SetFloat64");
    assert!(f.last().contains("of type Int32, not Float64"), "{}", f.last());
    assert_eq!(set_real(f.c, y, 1.0), ERROR, "an output");
    assert!(f.last().contains("an output"), "{}", f.last());
    assert_eq!(set_real(f.c, x, 11.0), ERROR, "above max");
    assert!(f.last().contains("above its maximum 10"), "{}", f.last());
    assert_eq!(set_real(f.c, x, f64::NAN), ERROR, "not a number");
    assert_eq!(get_real(f.c, x), 0.0, "nothing was stored");
    // SAFETY: `f.c` is live; the arrays hold the lengths given, or are NULL where tested.
    unsafe {
        assert_eq!(set_float64::<TestModel>(f.c, [x, x].as_ptr(), 2, [1.0].as_ptr(), 1), ERROR, "nValues != nvr");
        assert!(f.last().contains("nValues = 1"), "{}", f.last());
        assert_eq!(set_float64::<TestModel>(f.c, std::ptr::null(), 1, [1.0].as_ptr(), 1), ERROR, "NULL vr");
        assert!(f.last().contains("NULL"), "{}", f.last());
        assert_eq!(get_float64::<TestModel>(f.c, [x].as_ptr(), 1 << 40, std::ptr::null_mut(), 1 << 40), ERROR);
        assert!(f.last().contains("more than this FMU accepts"), "{}", f.last());
        assert_eq!(set_float64::<TestModel>(f.c, std::ptr::null(), 0, std::ptr::null(), 0), OK, "an empty set");
        // a type these FMUs have no variables of
        assert_eq!(other_type::<TestModel>(f.c, false, "Float32", [y].as_ptr(), 1), ERROR);
        assert!(f.last().contains("not Float32") && f.last().contains("fmi3GetFloat64"), "{}", f.last());
        assert_eq!(other_type::<TestModel>(f.c, true, "String", std::ptr::null(), 0), OK, "an empty call");
        // functions of capabilities not offered
        assert_eq!(unsupported::<TestModel>(f.c, "fmi3EnterEventMode", why::EVENT_MODE), ERROR);
        assert!(f.last().contains("not supported") && f.last().contains("hasEventMode = false"), "{}", f.last());
        let (mut e, mut t, mut r, mut l) = (0u8, 0u8, 0u8, 0.0);
        assert_eq!(do_step::<TestModel>(f.c, 0.0, 0.1, 0, &mut e, &mut t, std::ptr::null_mut(), &mut l), ERROR);
        assert!(f.last().contains("must not be NULL"), "{}", f.last());
        assert_eq!(do_step::<TestModel>(f.c, 0.0, 0.1, 0, &mut e, &mut t, &mut r, &mut l), OK, "nothing changed");
        // a garbage handle logs nothing (there is no instance to log to)
        let lines = f.lines();
        assert_eq!(terminate::<TestModel>(0xdead_beef as Fmi3Instance), ERROR);
        assert_eq!(terminate::<TestModel>(std::ptr::null_mut()), ERROR);
        assert_eq!(f.lines(), lines);
    }
}

#[test]
fn a_tunable_parameter_retunes_the_model_or_is_refused_whole() {
    let f = initialized();
    let (x, k, y) = (TestVar::x as u32, TestVar::k as u32, TestVar::y as u32);
    assert_eq!(set_real(f.c, x, 1.0), OK);
    assert_eq!(set_real(f.c, k, 5.0), OK);
    assert_eq!(step(f.c, 0.0, 0.1).0, OK);
    assert_eq!(get_real(f.c, y), 10.0, "gain 2 * k 5 * x 1");
    assert_eq!(set_real(f.c, k, 200.0), ERROR);
    assert!(f.last().contains("k above 100") && f.last().contains("keep theirs"), "{}", f.last());
    assert_eq!(get_real(f.c, k), 5.0);
}

#[test]
fn states_round_trip_serialize_and_refuse_corrupt_bytes() {
    let f = initialized();
    let g = initialized();
    let (x, y) = (TestVar::x as u32, TestVar::y as u32);
    assert_eq!(set_real(f.c, x, 1.0), OK);
    assert_eq!(step(f.c, 0.0, 0.1).0, OK);
    let mut s: Fmi3FmuState = std::ptr::null_mut();
    let mut size = 0usize;
    // SAFETY: `f.c` and `g.c` are live instances; the buffers hold the sizes given.
    unsafe {
        assert_eq!(get_fmu_state::<TestModel>(f.c, &mut s), OK);
        assert_eq!(set_fmu_state::<TestModel>(g.c, s), ERROR, "a state of another instance");
        assert!(g.last().contains("another instance"), "{}", g.last());
        assert_eq!(serialized_fmu_state_size::<TestModel>(f.c, s, &mut size), OK);
        let mut bytes = vec![0u8; size];
        assert_eq!(serialize_fmu_state::<TestModel>(f.c, s, bytes.as_mut_ptr(), size - 1), ERROR, "short buffer");
        assert_eq!(serialize_fmu_state::<TestModel>(f.c, s, bytes.as_mut_ptr(), size), OK);
        assert_eq!(&bytes[..8], b"CSIFOCST", "the shared format");
        assert_eq!(set_real(f.c, x, 2.0), OK);
        assert_eq!(step(f.c, 0.1, 0.1).0, OK);
        assert_eq!(get_real(f.c, y), 4.0);
        assert_eq!(set_fmu_state::<TestModel>(f.c, s), OK);
        assert_eq!(get_real(f.c, y), 2.0, "the saved output is back");
        let mut moved: Fmi3FmuState = std::ptr::null_mut();
        assert_eq!(deserialize_fmu_state::<TestModel>(g.c, bytes.as_ptr(), size, &mut moved), OK);
        assert_eq!(set_fmu_state::<TestModel>(g.c, moved), OK);
        assert_eq!(step(g.c, 0.1, 0.1), (OK, 0, 0, 0, 0.2), "g continues from f's state");
        let mut corrupt = bytes.clone();
        corrupt[size / 2] ^= 1;
        let mut none: Fmi3FmuState = std::ptr::null_mut();
        assert_eq!(deserialize_fmu_state::<TestModel>(g.c, corrupt.as_ptr(), size, &mut none), ERROR);
        assert!(g.last().contains("corrupt"), "{}", g.last());
        let fmi2_like = csifoc_fmi_model::state::encode("{another-guid}", &0u8).unwrap();
        assert_eq!(deserialize_fmu_state::<TestModel>(g.c, fmi2_like.as_ptr(), fmi2_like.len(), &mut none), ERROR);
        assert!(g.last().contains("another FMU"), "{}", g.last());
        assert!(none.is_null());
        assert_eq!(free_fmu_state::<TestModel>(f.c, &mut s), OK);
        assert!(s.is_null());
        assert_eq!(set_fmu_state::<TestModel>(f.c, s), ERROR, "a freed state");
        free_instance::<TestModel>(g.c);
        assert_eq!(set_fmu_state::<TestModel>(f.c, moved), ERROR, "states go with their instance");
    }
}

#[test]
fn a_panic_returns_error_without_printing_and_leaves_a_resettable_instance() {
    let f = initialized();
    assert_eq!(set_real(f.c, TestVar::x as u32, 9.0), OK);
    assert_eq!(step(f.c, 0.0, 0.1).0, ERROR, "the panic becomes fmi3Error");
    assert!(f.last().contains("internal error") && f.last().contains("boom: x = 9"), "{}", f.last());
    assert_eq!(step(f.c, 0.0, 0.1).0, ERROR, "the instance is in Error");
    // SAFETY: `f.c` is live.
    unsafe {
        assert_eq!(reset::<TestModel>(f.c), OK);
        assert_eq!(enter_initialization_mode::<TestModel>(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(exit_initialization_mode::<TestModel>(f.c), OK);
    }
    assert_eq!(step(f.c, 0.0, 0.1).0, OK, "after fmi3Reset the instance runs again");
}

#[test]
fn a_step_beyond_the_work_bound_is_discarded_and_changes_nothing() {
    let f = initialized();
    // SAFETY: `f.c` is live.
    unsafe { assert_eq!(enter_initialization_mode::<TestModel>(f.c, 0, 0.0, 0.0, 0, 0.0), ERROR) };
    let f = instance();
    // SAFETY: `f.c` is live; no stop time, so only the work bound limits the step.
    unsafe {
        assert_eq!(enter_initialization_mode::<TestModel>(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(exit_initialization_mode::<TestModel>(f.c), OK);
    }
    // default step cost: h / 0.1 default steps; 1e6 of them is the bound
    let (s, .., last) = step(f.c, 0.0, 0.1 * 2e6);
    assert_eq!((s, last), (DISCARD, 0.0));
    assert!(f.last().contains("retry with a smaller communicationStepSize"), "{}", f.last());
    assert_eq!(step(f.c, 0.0, 0.1).0, OK, "still in Step Mode at t = 0");
}

#[test]
fn the_export_list_is_sorted_and_matches_the_windows_def_file() {
    let list = super::export::FMI3_EXPORTS;
    assert!(list.windows(2).all(|w| w[0] < w[1]), "sorted, no duplicates");
    let def = include_str!("../../../fmus/fmi3-cs.def");
    let names: Vec<&str> = def.lines().map(str::trim).filter(|l| l.starts_with("fmi3")).collect();
    assert_eq!(names, list.to_vec());
    let _: *const c_char = VERSION.as_ptr();
}
