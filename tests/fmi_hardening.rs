//! Hardening of the FMI layer and the controller FMU against importers that pass extreme,
//! forged, stale or foreign arguments: every such call returns at once with a status and a
//! log line, changes nothing it should not, never hangs, panics or aborts the process.
//! Loads the built FMUs (`cargo run --release -- build`) as an importer would.

// A test of the FMUs through their C ABI: it calls the raw `fmi2*` functions (with bad
// arguments on purpose), which is `unsafe` by nature; each block says what it passes.
#![allow(unsafe_code)]

mod common;

use std::ffi::{c_char, c_int, c_void};
use std::ptr;
use std::time::{Duration, Instant};

use common::*;
use csifoc::fmi2::Status;
use csifoc::fmi2_import::{Fmu2Instance, status};
use csifoc::master::Fmu;

const TS: f64 = 1e-4;
const CONTROLLER_INPUTS: [&str; 8] = ["i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc", "speed_ref"];
const CONTROLLER_REALS: [&str; 13] = [
    "m_a",
    "m_b",
    "m_c",
    "duty_dc",
    "theta_est",
    "speed_est",
    "theta_ctrl",
    "theta_virtual",
    "theta_comp",
    "id_ctrl",
    "iq_ctrl",
    "iq_ref",
    "i_dc_ref",
];

fn vrs(fmu: &Fmu, names: &[&str]) -> Vec<u32> {
    names.iter().map(|n| vr(fmu, n)).collect()
}

/// A controller instance in StepComplete at `t0` (no stop time).
fn controller_at(fmu: &Fmu, t0: f64) -> Fmu2Instance {
    let mut s = instantiate(fmu, "controller");
    let st = s.setup_experiment(None, t0, None);
    assert_ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    let st = s.exit_initialization_mode();
    assert_ok(&s, st, "fmi2ExitInitializationMode");
    s
}

/// The serialized bytes of the instance's present state.
fn state_bytes(s: &mut Fmu2Instance) -> Vec<u8> {
    let st = s.get_state().unwrap();
    let bytes = s.serialize_state(&st).unwrap();
    let r = s.free_state(st);
    assert_ok(s, r, "fmi2FreeFMUstate");
    bytes
}

/// Re-seal serialized state bytes after editing them (layout in src/fmi2/state.rs:
/// header, postcard payload, SHA-256 of everything before it).
fn reseal(bytes: &mut Vec<u8>) {
    use sha2::{Digest, Sha256};
    let body = bytes.len() - 32;
    let digest = Sha256::digest(&bytes[..body]);
    bytes.truncate(body);
    bytes.extend_from_slice(&digest);
}

/// Offsets of the little-endian bytes of `x` in the payload of serialized state bytes.
fn occurrences(bytes: &[u8], x: f64) -> Vec<usize> {
    let guid_len = u16::from_le_bytes([bytes[12], bytes[13]]) as usize;
    let payload = 8 + 4 + 2 + guid_len + 8;
    let needle = x.to_le_bytes();
    (payload..bytes.len() - 32 - 7).filter(|&i| bytes[i..i + 8] == needle).collect()
}

/// Stand-in measurements at step `k`: rotating currents and voltages at 5 Hz electrical.
fn stand_in(k: usize) -> [f64; 8] {
    use std::f64::consts::{PI, TAU};
    let a = TAU * 5.0 * k as f64 * TS;
    let (b, c) = (a - 2.0 * PI / 3.0, a + 2.0 * PI / 3.0);
    [3.0 * a.cos(), 3.0 * b.cos(), 3.0 * c.cos(), 150.0 * a.sin(), 150.0 * b.sin(), 150.0 * c.sin(), 4.0, 300.0]
}

// ------------------------------------------------------------------ 1. bounded fmi2DoStep

#[test]
fn a_do_step_beyond_the_work_bound_is_discarded_at_once_and_leaves_the_instance_ready() {
    let fmu = open(CONTROLLER_FMU);
    let mut s = controller_at(&fmu, 0.0);
    let outs = vrs(&fmu, &CONTROLLER_REALS);
    let before = (state_bytes(&mut s), bits(&get_reals(&mut s, &outs)));
    take_log(&s);
    for (h, shown) in [(1e9, "1000000000"), (1e300, "1e+300"), (200.0, "200")] {
        let started = Instant::now();
        let st = s.do_step(0.0, h);
        assert!(started.elapsed() < Duration::from_secs(1), "fmi2DoStep(h = {h}) took {:?}", started.elapsed());
        let lines = take_log(&s);
        assert_eq!(st, Status::Discard, "fmi2DoStep(h = {h}); log:\n{}", render(&lines));
        assert!(
            lines.iter().any(|l| l.status == Status::Discard as i32
                && l.message.contains(&format!("communicationStepSize = {shown} s"))
                && l.message.contains("bound of 1000000 per fmi2DoStep call")),
            "no log line with h = {shown} and the bound:\n{}",
            render(&lines)
        );
        assert_eq!((state_bytes(&mut s), bits(&get_reals(&mut s, &outs))), before, "h = {h} changed the instance");
    }
    // the instance goes on from the same point, without fmi2SetFMUstate
    let st = s.do_step(0.0, TS);
    assert_ok(&s, st, "fmi2DoStep(0, Ts) after the discarded steps");
    let st = s.do_step(TS, 99.9); // 9.99e5 cycles: under the bound, a fraction of a second
    assert!(st <= Status::Warning, "fmi2DoStep(h = 99.9 s) under the bound returned {st:?}");

    // the plant (bound: ceil(h/h_max) internal steps) does not hang on h = 1e300
    let pf = open_plant();
    let mut p = ready(&pf);
    let mut p2 = instantiate(&pf, "plant");
    let st = p2.setup_experiment(None, 0.0, None);
    assert_ok(&p2, st, "fmi2SetupExperiment");
    initialize_without_setup(&mut p2);
    let started = Instant::now();
    let st = p2.do_step(0.0, 1e300);
    assert_eq!(st, Status::Discard, "plant fmi2DoStep(h = 1e300)");
    assert!(started.elapsed() < Duration::from_secs(1));
    let st = p2.do_step(0.0, TS);
    assert_ok(&p2, st, "plant fmi2DoStep after a discarded step");
    let st = p.do_step(0.0, TS);
    assert_ok(&p, st, "plant fmi2DoStep");
}

fn initialize_without_setup(s: &mut Fmu2Instance) {
    let st = s.enter_initialization_mode();
    assert_ok(s, st, "fmi2EnterInitializationMode");
    let st = s.exit_initialization_mode();
    assert_ok(s, st, "fmi2ExitInitializationMode");
}

// ------------------------------------------------------------------ 2. parameter ranges

#[test]
fn controller_parameters_outside_their_declared_ranges_are_refused_naming_the_range() {
    let fmu = open(CONTROLLER_FMU);
    let mut s = instantiate(&fmu, "controller");
    let st = s.setup_experiment(None, 0.0, None);
    assert_ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode(); // values can be read back from here on
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    for (name, value, needles) in [
        ("Ts", 1e-7, ["`Ts` = 1e-07", "[1e-06, 0.01] s"]),
        ("Ts", 0.0, ["`Ts` = 0", "below its minimum 1e-06"]),
        ("m_target", 5e-324, ["`m_target` = 5e-324", "[0.01, 1]"]),
        ("pll_damping", 1.797e308, ["`pll_damping` = 1.797e+308", "above its maximum 100"]),
        ("dc_kp", 1e300, ["`dc_kp`", "allowed range [0, 10000]"]),
        ("L_est", 0.0, ["`L_est` = 0", "[1e-06, 10] H"]),
    ] {
        let before = get_reals(&mut s, &[vr(&fmu, name)]);
        let st = s.set_real(&[vr(&fmu, name)], &[value]);
        expect_error(&s, st, &needles, &format!("{name} = {value}"));
        assert_eq!(get_reals(&mut s, &[vr(&fmu, name)]), before, "{name} changed");
    }
    let st = s.set_integer(&[vr(&fmu, "pole_pairs")], &[1000]);
    expect_error(&s, st, &["`pole_pairs` = 1000", "[1, 100]"], "pole_pairs = 1000");
    // cross-checks at initialization, naming the parameter
    for (name, value, needles) in [
        ("t_align_ramp", 0.6, ["fmi2ExitInitializationMode", "t_align_ramp", "t_align"]),
        ("t_compensate", 1.0, ["fmi2ExitInitializationMode", "t_compensate", "I-f ramp"]),
        ("t_terminal2", 2.4, ["fmi2ExitInitializationMode", "t_terminal2", "t_compensate"]),
        ("i_start", 15.0, ["fmi2ExitInitializationMode", "i_start", "i_max"]),
    ] {
        let mut s = instantiate(&fmu, "controller");
        set_reals(&mut s, &[vr(&fmu, name)], &[value]);
        let st = s.setup_experiment(None, 0.0, None);
        assert_ok(&s, st, "fmi2SetupExperiment");
        let st = s.enter_initialization_mode();
        assert_ok(&s, st, "fmi2EnterInitializationMode");
        let st = s.exit_initialization_mode();
        expect_error(&s, st, &needles, &format!("{name} = {value}"));
    }
}

// ------------------------------------------------------------------ 3, 4. measurement ranges

#[test]
fn measurements_outside_their_physical_ranges_are_refused_and_change_nothing() {
    let fmu = open(CONTROLLER_FMU);
    let mut s = controller_at(&fmu, 0.0);
    let inputs = vrs(&fmu, &CONTROLLER_INPUTS);
    set_reals(&mut s, &inputs, &stand_in(0));
    let before = bits(&get_reals(&mut s, &inputs));
    for (name, value, needle) in [
        ("v_b", 1.797e308, "above its maximum 100000 V"),
        ("v_a", 1e308, "above its maximum 100000 V"),
        ("v_a", -1e308, "below its minimum -100000 V"),
        ("i_a", -2e4, "below its minimum -10000 A"),
        ("i_dc", 1e4 + 1.0, "above its maximum 10000 A"),
        ("speed_ref", 1e300, "above its maximum 100000 rpm"),
    ] {
        let st = s.set_real(&[vr(&fmu, name)], &[value]);
        expect_error(&s, st, &[name, needle], &format!("{name} = {value}"));
        assert_eq!(bits(&get_reals(&mut s, &inputs)), before, "{name} = {value} changed an input");
    }
    // the instance steps on with finite outputs (no panic, no NaN)
    let outs = vrs(&fmu, &CONTROLLER_REALS);
    let mut t = 0.0;
    for k in 0..3 {
        let st = s.do_step(t, TS);
        assert_ok(&s, st, &format!("fmi2DoStep {k}"));
        t += TS;
        assert!(get_reals(&mut s, &outs).iter().all(|x| x.is_finite()));
    }
}

#[test]
fn extreme_measurements_inside_their_ranges_give_finite_outputs_or_a_fault_never_nan() {
    let fmu = open(CONTROLLER_FMU);
    let inputs = vrs(&fmu, &CONTROLLER_INPUTS);
    let outs = vrs(&fmu, &CONTROLLER_REALS);
    for (i, v) in [(9_999.0, 99_999.0), (-9_999.0, -99_999.0), (0.0, 99_999.0), (1e-300, -99_999.0)] {
        let mut s = controller_at(&fmu, 0.0);
        let mut t = 0.0;
        for k in 0..2_000 {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let x = stand_in(k);
            let u = [sign * i, -sign * i, x[2] * i / 3.0, sign * v, x[4] * v / 150.0, -sign * v, i.abs(), 1e5];
            set_reals(&mut s, &inputs, &u);
            let st = s.do_step(t, TS);
            assert!(st <= Status::Warning, "step {k} with |i| = {i}, |v| = {v}: {st:?}\n{}", s.log().text());
            t += TS;
            let y = get_reals(&mut s, &outs);
            assert!(y.iter().all(|x| x.is_finite()), "step {k} with |i| = {i}, |v| = {v}: outputs {y:?}");
        }
    }
}

// ------------------------------------------------------------------ 7. start time

/// The controller over `steps` steps from `t0` with the stand-in measurements; the outputs,
/// mode and fault after every step.
fn run_from(fmu: &Fmu, t0: f64, steps: usize) -> Vec<(Vec<f64>, i32, i32)> {
    let mut s = controller_at(fmu, t0);
    let (inputs, outs) = (vrs(fmu, &CONTROLLER_INPUTS), vrs(fmu, &CONTROLLER_REALS));
    let (mode, fault) = (vr(fmu, "mode"), vr(fmu, "fault"));
    let mut t = t0;
    let mut trace = Vec::with_capacity(steps);
    for k in 0..steps {
        set_reals(&mut s, &inputs, &stand_in(k));
        let st = s.do_step(t, TS);
        assert!(st <= Status::Warning, "t0 = {t0}, step {k}: {st:?}\n{}", s.log().text());
        t += TS; // as a master accumulates it
        trace.push((get_reals(&mut s, &outs), get_integer(&mut s, mode), get_integer(&mut s, fault)));
    }
    trace
}

#[test]
fn controller_results_do_not_depend_on_the_start_time_up_to_1e12_s() {
    let fmu = open(CONTROLLER_FMU);
    let steps = 20_000; // 2 s: align, then the I-f ramp
    let reference = run_from(&fmu, 0.0, steps);
    assert!(reference.iter().any(|(_, m, _)| *m == 2), "the run should reach the I-f mode");
    for t0 in [1.7e9, 1e12] {
        let other = run_from(&fmu, t0, steps);
        for (k, (a, b)) in reference.iter().zip(&other).enumerate() {
            assert_eq!((a.1, a.2), (b.1, b.2), "t0 = {t0}: mode/fault differ at step {k}");
            for (i, (x, y)) in a.0.iter().zip(&b.0).enumerate() {
                assert!(
                    (x - y).abs() <= 1e-9 * (1.0 + x.abs()),
                    "t0 = {t0}: {} differs at step {k}: {x} vs {y}",
                    CONTROLLER_REALS[i]
                );
            }
        }
    }
}

// ------------------------------------------------------------------ 8. forged states

#[test]
fn a_resealed_controller_state_with_ts_zero_is_refused_before_it_replaces_anything() {
    let fmu = open(CONTROLLER_FMU);
    let mut s = controller_at(&fmu, 0.0);
    let inputs = vrs(&fmu, &CONTROLLER_INPUTS);
    let mut t = 0.0;
    for k in 0..10 {
        set_reals(&mut s, &inputs, &stand_in(k));
        let st = s.do_step(t, TS);
        assert_ok(&s, st, "fmi2DoStep");
        t += TS;
    }
    let bytes = state_bytes(&mut s);
    let at = occurrences(&bytes, TS);
    assert!(at.len() >= 3, "Ts should be stored as a value, a parameter and the clock's period: {at:?}");
    let mut forged: Vec<(String, Vec<u8>)> = Vec::new();
    for &i in &at {
        let mut b = bytes.clone();
        b[i..i + 8].copy_from_slice(&0f64.to_le_bytes());
        forged.push((format!("Ts = 0 at payload byte {i}"), b));
    }
    let mut all = bytes.clone();
    for &i in &at {
        all[i..i + 8].copy_from_slice(&0f64.to_le_bytes());
    }
    forged.push(("every Ts = 0".into(), all));
    let mut nan = bytes.clone();
    let i = *at.last().unwrap();
    nan[i..i + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    forged.push(("Ts = NaN".into(), nan));
    take_log(&s);
    for (what, mut b) in forged {
        reseal(&mut b);
        match s.deserialize_state(&b) {
            Ok(st) => {
                let _ = s.free_state(st);
                panic!("fmi2DeSerializeFMUstate accepted {what}");
            }
            Err(st) => expect_error(&s, st, &["fmi2DeSerializeFMUstate", "inconsistent", "Ts"], &what),
        }
    }
    // nothing was replaced: the instance goes on where it was
    set_reals(&mut s, &inputs, &stand_in(10));
    let st = s.do_step(t, TS);
    assert_ok(&s, st, "fmi2DoStep after the refused states");
    // and the genuine bytes are accepted
    genuine_state_bytes_still_work(&mut s, &bytes);
}

#[test]
fn a_resealed_plant_state_with_h_max_zero_is_refused() {
    // Only the copy in the variable values is caught generically (fmi2ExitInitializationMode's
    // checks run on them); the plant model's own copy needs its Model::validate.
    let fmu = open_plant();
    let mut s = ready(&fmu);
    run(&mut s, 0.0, TS, 10, |_, _| {}, |_, _| {});
    let bytes = state_bytes(&mut s);
    let h_max: f64 = fmu.variable("h_max").unwrap().start.as_deref().unwrap().parse().unwrap();
    // The payload (postcard) starts with the FSM state (1 byte) and the length of the
    // values (1 byte for fewer than 128 variables), then the values by value reference.
    let guid_len = u16::from_le_bytes([bytes[12], bytes[13]]) as usize;
    let at = 8 + 4 + 2 + guid_len + 8 + 2 + 8 * vr(&fmu, "h_max") as usize;
    assert_eq!(bytes[at..at + 8], h_max.to_le_bytes(), "h_max is not where the layout puts it");
    let mut b = bytes.clone();
    b[at..at + 8].copy_from_slice(&0f64.to_le_bytes());
    reseal(&mut b);
    take_log(&s);
    let st = s.deserialize_state(&b).map(|_| ()).unwrap_err();
    expect_error(&s, st, &["fmi2DeSerializeFMUstate", "inconsistent", "h_max"], "h_max = 0");
    run(&mut s, 10.0 * TS, TS, 2, |_, _| {}, |_, _| {});
}

// ------------------------------------------------------------------ 9. foreign handles

#[test]
fn each_fmu_refuses_the_other_fmus_components_and_states() {
    let (cf, pf) = (open(CONTROLLER_FMU), open_plant());
    let mut ctrl = controller_at(&cf, 0.0);
    let mut plant = ready(&pf);
    let (fc, fp) = (cf.library().functions(), pf.library().functions());
    set_reals(&mut ctrl, &vrs(&cf, &CONTROLLER_INPUTS), &stand_in(0));
    let st = ctrl.do_step(0.0, TS);
    assert_ok(&ctrl, st, "controller fmi2DoStep");
    // SAFETY: both components are live; each is handed to the other FMU's functions on
    // purpose, which must refuse them without touching them.
    let st = status(unsafe { fp.reset(ctrl.component()) });
    assert_eq!(st, Status::Error, "the plant's fmi2Reset on a controller component");
    // SAFETY: as above.
    let st = status(unsafe { fp.do_step(ctrl.component(), TS, TS, 1) });
    assert_eq!(st, Status::Error, "the plant's fmi2DoStep on a controller component");
    // SAFETY: as above; fmi2FreeInstance of a foreign component must be ignored.
    unsafe { fc.free_instance(plant.component()) };
    let st = ctrl.do_step(TS, TS);
    assert_ok(&ctrl, st, "the controller was neither reset nor stepped by the plant");
    run(&mut plant, 0.0, TS, 2, |_, _| {}, |_, _| {});

    let (mut cstate, mut pstate): (*mut c_void, *mut c_void) = (ptr::null_mut(), ptr::null_mut());
    // SAFETY: live instances; NULL slots for new states.
    assert_ok(&ctrl, status(unsafe { fc.get_fmu_state(ctrl.component(), &mut cstate) }), "fmi2GetFMUstate");
    // SAFETY: as above.
    assert_ok(&plant, status(unsafe { fp.get_fmu_state(plant.component(), &mut pstate) }), "fmi2GetFMUstate");
    take_log(&plant);
    // SAFETY: a controller state handed to the plant on purpose.
    let st = status(unsafe { fp.set_fmu_state(plant.component(), cstate) });
    expect_error(&plant, st, &["fmi2SetFMUstate", "not a state of this FMU"], "a controller state on the plant");
    take_log(&ctrl);
    // SAFETY: a plant state handed to the controller on purpose.
    let st = status(unsafe { fc.set_fmu_state(ctrl.component(), pstate) });
    expect_error(&ctrl, st, &["fmi2SetFMUstate", "not a state of this FMU"], "a plant state on the controller");
    let mut foreign = pstate;
    // SAFETY: as above, for fmi2FreeFMUstate.
    let st = status(unsafe { fc.free_fmu_state(ctrl.component(), &mut foreign) });
    expect_error(&ctrl, st, &["fmi2FreeFMUstate"], "freeing a plant state through the controller");
    // SAFETY: each FMU's own state.
    assert_ok(&ctrl, status(unsafe { fc.set_fmu_state(ctrl.component(), cstate) }), "own state");
    // SAFETY: freed once each, by their own FMU.
    assert_ok(&ctrl, status(unsafe { fc.free_fmu_state(ctrl.component(), &mut cstate) }), "fmi2FreeFMUstate");
    // SAFETY: as above.
    assert_ok(&plant, status(unsafe { fp.free_fmu_state(plant.component(), &mut pstate) }), "fmi2FreeFMUstate");
}

// ------------------------------------------------------------------ 10. huge array lengths

#[test]
fn a_huge_nvr_with_short_arrays_is_refused_before_anything_is_read_or_allocated() {
    let fmu = open(CONTROLLER_FMU);
    let s = controller_at(&fmu, 0.0);
    let f = fmu.library().functions();
    let c = s.component();
    let huge = 1usize << 40;
    let unknown = [9999u32];
    let known = [vr(&fmu, "m_a")];
    let mut real = [0.0f64];
    let mut int: [c_int; 1] = [0];
    for (what, vr) in [("unknown vr", &unknown), ("known vr", &known)] {
        // SAFETY: the arrays hold one element while nvr says 2^40, on purpose: the FMU must
        // refuse the length before it reads or writes beyond the first element.
        let st = status(unsafe { f.get_real(c, vr.as_ptr(), huge, real.as_mut_ptr()) });
        expect_error(&s, st, &["fmi2GetReal", "nvr = 1099511627776"], &format!("fmi2GetReal, {what}"));
        // SAFETY: as above.
        let st = status(unsafe { f.set_real(c, vr.as_ptr(), huge, real.as_ptr()) });
        expect_error(&s, st, &["fmi2SetReal", "nvr"], &format!("fmi2SetReal, {what}"));
        // SAFETY: as above.
        let st = status(unsafe { f.get_integer(c, vr.as_ptr(), huge, int.as_mut_ptr()) });
        expect_error(&s, st, &["fmi2GetInteger", "nvr"], &format!("fmi2GetInteger, {what}"));
        // SAFETY: as above.
        let st = status(unsafe { f.set_boolean(c, vr.as_ptr(), huge, int.as_ptr()) });
        expect_error(&s, st, &["fmi2SetBoolean", "nvr"], &format!("fmi2SetBoolean, {what}"));
        let mut strings: [*const c_char; 1] = [ptr::null()];
        // SAFETY: as above.
        let st = status(unsafe { f.get_string(c, vr.as_ptr(), huge, strings.as_mut_ptr()) });
        expect_error(&s, st, &["fmi2GetString", "nvr"], &format!("fmi2GetString, {what}"));
    }
    let cat = c"logCalls";
    let cats = [cat.as_ptr()];
    // SAFETY: one category name while nCategories says 2^40, on purpose.
    let st = status(unsafe { f.set_debug_logging(c, 1, huge, cats.as_ptr()) });
    expect_error(&s, st, &["fmi2SetDebugLogging", "nCategories"], "fmi2SetDebugLogging(n = 2^40)");
    assert!(real[0] == 0.0 && int[0] == 0, "nothing was written");
    // the instance is unharmed
    let mut s = s;
    let st = s.do_step(0.0, TS);
    assert_ok(&s, st, "fmi2DoStep");
}

// ------------------------------------------------------------------ 11. stale handles

#[test]
fn a_freed_fmu_state_handle_is_refused_even_when_a_new_state_is_made_after_it() {
    let fmu = open(CONTROLLER_FMU);
    let s = controller_at(&fmu, 0.0);
    let f = fmu.library().functions();
    let c = s.component();
    let mut a: *mut c_void = ptr::null_mut();
    // SAFETY: live instance; `a` is a writable NULL slot.
    assert_ok(&s, status(unsafe { f.get_fmu_state(c, &mut a) }), "fmi2GetFMUstate");
    let stale = a;
    // SAFETY: `a` was made by this instance and is freed once.
    assert_ok(&s, status(unsafe { f.free_fmu_state(c, &mut a) }), "fmi2FreeFMUstate");
    let mut b: *mut c_void = ptr::null_mut();
    // SAFETY: a new state in a NULL slot (the allocator may well reuse the freed memory).
    assert_ok(&s, status(unsafe { f.get_fmu_state(c, &mut b) }), "fmi2GetFMUstate");
    assert_ne!(b, stale, "a handle must not be handed out twice");
    take_log(&s);
    // SAFETY: the stale handle is passed on purpose; the FMU must not dereference it.
    let st = status(unsafe { f.set_fmu_state(c, stale) });
    expect_error(&s, st, &["fmi2SetFMUstate", "freed"], "fmi2SetFMUstate(freed state)");
    let mut again = stale;
    // SAFETY: as above.
    let st = status(unsafe { f.free_fmu_state(c, &mut again) });
    expect_error(&s, st, &["fmi2FreeFMUstate"], "a second fmi2FreeFMUstate");
    let mut buf = [0u8; 16];
    // SAFETY: as above.
    let st = status(unsafe { f.serialize_fmu_state(c, stale, buf.as_mut_ptr() as *mut c_char, buf.len()) });
    expect_error(&s, st, &["fmi2SerializeFMUstate"], "fmi2SerializeFMUstate(freed state)");
    // SAFETY: the live state made above.
    assert_ok(&s, status(unsafe { f.set_fmu_state(c, b) }), "fmi2SetFMUstate(live state)");
    // SAFETY: freed once.
    assert_ok(&s, status(unsafe { f.free_fmu_state(c, &mut b) }), "fmi2FreeFMUstate");
}

// ------------------------------------------------------------------ 12. log text

#[test]
fn log_lines_write_arguments_as_the_c_api_names_them() {
    let fmu = open(CONTROLLER_FMU);
    let mut s = Fmu2Instance::instantiate(fmu.library(), "traced", &fmu.md.guid, None, true, echo_log()).unwrap();
    let st = s.setup_experiment(None, 0.0, Some(5.0));
    assert_ok(&s, st, "fmi2SetupExperiment");
    initialize_without_setup(&mut s);
    set_reals(&mut s, &[vr(&fmu, "speed_ref")], &[300.0]);
    let st = s.set_boolean(&[vr(&fmu, "enable")], &[true]);
    assert_ok(&s, st, "fmi2SetBoolean");
    let st = s.do_step(0.0, TS);
    assert_ok(&s, st, "fmi2DoStep");
    let st = s.set_debug_logging(true, &["logCalls"]);
    assert_ok(&s, st, "fmi2SetDebugLogging");
    let st = s.do_step(TS, 1e300);
    assert_eq!(st, Status::Error, "beyond stopTime");
    let lines = take_log(&s);
    let find = |f: &str| {
        lines
            .iter()
            .find(|l| l.category == "logCalls" && l.message.starts_with(f))
            .unwrap_or_else(|| panic!("no trace of {f}:\n{}", render(&lines)))
            .message
            .clone()
    };
    let inst = find("fmi2Instantiate(");
    for part in ["fmuType=fmi2CoSimulation", "fmuResourceLocation=NULL", "loggingOn=fmi2True"] {
        assert!(inst.contains(part), "{part} missing in: {inst}");
    }
    let setup = find("fmi2SetupExperiment(");
    for part in ["toleranceDefined=fmi2False", "startTime=0", "stopTimeDefined=fmi2True, stopTime=5"] {
        assert!(setup.contains(part), "{part} missing in: {setup}");
    }
    let step = find("fmi2DoStep(currentCommunicationPoint=0,");
    assert!(step.contains("communicationStepSize=0.0001, noSetFMUStatePriorToCurrentPoint=fmi2True"), "{step}");
    assert!(find("fmi2SetBoolean(").contains("value={1}"), "{}", find("fmi2SetBoolean("));
    assert!(find("fmi2SetDebugLogging(").contains("loggingOn=fmi2True, nCategories=1, categories={\"logCalls\"}"));
    assert!(find("fmi2DoStep(currentCommunicationPoint=0.0001,").contains("communicationStepSize=1e+300"));
    let error = lines.iter().find(|l| l.category == "logStatusError").expect("the stopTime error");
    assert!(error.message.contains("the step to 1e+300"), "{}", error.message);
    for l in &lines {
        for rust in ["Some(", "None", "=true", "=false", "1000000000000000000000"] {
            assert!(!l.message.contains(rust), "Rust formatting `{rust}` in: {}", l.message);
        }
    }
}
