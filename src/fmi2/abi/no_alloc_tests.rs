//! Zero heap allocations in `fmi2Get*`, `fmi2Set*` and `fmi2DoStep` after initialization,
//! through the C entry points (handle lookup, panic guard, checks), counted by
//! [`CountingAlloc`] as this test binary's global allocator.
//!
//! Each `unsafe` block below is a sequence of calls on the live component(s) its comment
//! names, so the blocks are not split per call.

#![allow(clippy::multiple_unsafe_ops_per_block)]

use std::ffi::CString;

use serde::{Deserialize, Serialize};

use std::ffi::c_int;

use super::*;
use crate::instance::Status;
use crate::model::Model;
use crate::{DefaultExperiment, ModelInfo, StepLog, Values, VarDecl};

#[global_allocator]
static COUNTING: CountingAlloc = CountingAlloc;

crate::variables! {
    enum CountVar {
        gain = real_parameter(2.0, "").tunable().min(0.0).max(10.0),
        x = real_input(0.0, "").min(-100.0).max(100.0),
        on = boolean_input(true),
        y = real_output(""),
        n = integer_output(),
        big = boolean_output(),
    }
}

/// y = gain·x (when on), n counts the steps, big = |y| > 1; a line is logged (an
/// event) only when `big` changes, as the real models do.
#[derive(Clone, Serialize, Deserialize)]
struct CountModel {
    y: f64,
    n: i32,
}

const INFO: ModelInfo = ModelInfo {
    model_identifier: "CountModel",
    description: "test",
    version: "0",
    default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 1e-3 },
    notes_html: String::new,
};

impl Model for CountModel {
    fn guid() -> std::borrow::Cow<'static, str> {
        std::borrow::Cow::Owned(crate::description::guid::<Self>())
    }
    fn info() -> &'static ModelInfo {
        &INFO
    }
    fn variables() -> &'static [VarDecl] {
        CountVar::TABLE
    }
    fn initialize(_: &Values, _: f64, _: &mut StepLog) -> Result<Self, String> {
        Ok(CountModel { y: 0.0, n: 0 })
    }
    fn write_outputs(&self, v: &mut Values) {
        v.set_real(CountVar::y, self.y);
        v.set_integer(CountVar::n, self.n);
        v.set_boolean(CountVar::big, self.y.abs() > 1.0);
    }
    fn do_step(&mut self, t: f64, _: f64, v: &Values, log: &mut StepLog) -> Result<(), String> {
        let was_big = self.y.abs() > 1.0;
        self.y = if v.boolean(CountVar::on) { v.real(CountVar::gain) * v.real(CountVar::x) } else { 0.0 };
        self.n += 1;
        if (self.y.abs() > 1.0) != was_big {
            log.event(format!("t = {t}: |y| crossed 1"));
        }
        Ok(())
    }
}

/// Allocations of this thread while `f` runs.
fn allocations(f: impl FnOnce()) -> u64 {
    let before = counted_allocations();
    f();
    counted_allocations() - before
}

#[test]
fn the_counting_allocator_sees_this_threads_allocations() {
    assert_eq!(allocations(|| drop(std::hint::black_box(vec![1u8; 3]))), 1);
    assert_eq!(allocations(|| ()), 0);
}

#[test]
fn get_set_and_do_step_allocate_nothing_after_initialization() {
    let name = CString::new("count").unwrap();
    let guid = CString::new(crate::description::guid::<CountModel>()).unwrap();
    // SAFETY: valid C strings, no callbacks: nothing is logged.
    let c =
        unsafe { instantiate::<CountModel>(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0) };
    assert!(!c.is_null());
    let (vr_x, vr_gain, vr_on) = ([CountVar::x as u32], [CountVar::gain as u32], [CountVar::on as u32]);
    let reals = [CountVar::x as u32, CountVar::gain as u32, CountVar::y as u32];
    let (vr_n, vr_big) = ([CountVar::n as u32], [CountVar::big as u32]);
    let (mut r, mut i, mut b) = ([0.0; 3], [0 as c_int; 1], [0 as c_int; 1]);
    // SAFETY: `c` is the live component made above; every array holds what nvr says.
    unsafe {
        assert_eq!(setup_experiment::<CountModel>(c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(enter_initialization_mode::<CountModel>(c), 0);
        assert_eq!(exit_initialization_mode::<CountModel>(c), 0);
        let h = 1e-3;
        let mut per_step = Vec::with_capacity(1000);
        for k in 0..1000 {
            let t = k as f64 * h;
            // |x| ≤ 0.4 keeps |y| = 2|x| below 1 but at k = 500..510: two events
            let x = if (500..510).contains(&k) { 0.9 } else { 0.4 * (k as f64 * 0.01).sin() };
            let n = allocations(|| {
                assert_eq!(set_real::<CountModel>(c, vr_x.as_ptr(), 1, [x].as_ptr()), 0);
                assert_eq!(set_real::<CountModel>(c, vr_gain.as_ptr(), 1, [2.0].as_ptr()), 0);
                assert_eq!(set_boolean::<CountModel>(c, vr_on.as_ptr(), 1, [1].as_ptr()), 0);
                assert_eq!(do_step::<CountModel>(c, t, h, 1), 0);
                assert_eq!(get_real::<CountModel>(c, reals.as_ptr(), 3, r.as_mut_ptr()), 0);
                assert_eq!(get_integer::<CountModel>(c, vr_n.as_ptr(), 1, i.as_mut_ptr()), 0);
                assert_eq!(get_boolean::<CountModel>(c, vr_big.as_ptr(), 1, b.as_mut_ptr()), 0);
            });
            per_step.push((k, n));
        }
        assert_eq!(i[0], 1000);
        assert!((r[2] - 2.0 * r[0]).abs() < 1e-15);
        // only the two steps whose model logged an event may allocate (its message)
        let allocating: Vec<(usize, u64)> = per_step.into_iter().filter(|&(_, n)| n > 0).collect();
        assert!(
            allocating.iter().all(|&(k, _)| k == 500 || k == 510),
            "steps that allocated (step, allocations): {allocating:?}"
        );
        assert!(allocating.iter().any(|&(k, _)| k == 500), "the event's message was not counted: {allocating:?}");
        // refusals still work (and may allocate their messages)
        assert_eq!(set_real::<CountModel>(c, vr_x.as_ptr(), 1, [1e3].as_ptr()), Status::Error as c_int);
        free_instance::<CountModel>(c);
    }
}
