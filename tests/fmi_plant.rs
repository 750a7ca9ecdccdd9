//! The built CsiPmsmPlant FMU, loaded with libloading as an importer would, against the
//! FMI 2.0 Co-Simulation standard and docs/design.md §6: version and platform, instantiation
//! checks, the calling sequence, refused values, capabilities it does not offer, DoStep
//! rules, FMU state (get/set and serialized), logging, NULL arguments, many instances on
//! many threads, and a physics smoke run through FMI.
//!
//! Needs target/fmu/CsiPmsmPlant.fmu (`cargo run --release -- build`).

// A test of the FMUs through their C ABI: it calls the raw `fmi2*` functions (with bad
// arguments on purpose), which is `unsafe` by nature; each block says what it passes.
#![allow(unsafe_code)]

mod common;

use std::ffi::{c_char, c_int, c_void};
use std::ptr;

use common::*;
use csifoc::fmi2::Status;
use csifoc::fmi2_import::{Fmu2Instance, status};
use csifoc::master::Fmu;

const H: f64 = 1e-4;
const LAST_SUCCESSFUL_TIME: c_int = 2;
const DO_STEP_STATUS: c_int = 0;

/// Drive used where the inputs just have to move the plant: a rotating modulation vector
/// (|m| = 0.8 at 5 Hz electrical) and duty_dc = 0.2.
fn drive(inputs: Inputs) -> impl FnMut(&mut Fmu2Instance, f64) {
    move |s: &mut Fmu2Instance, t: f64| inputs.set(s, rotating_m(t, 0.8, 5.0), 0.2)
}

fn nothing(_: &mut Fmu2Instance, _: f64) {}

/// The real outputs after `n` steps of `H` with [`drive`], from a ready instance.
fn outputs_after(fmu: &Fmu, s: &mut Fmu2Instance, n: usize) -> Vec<f64> {
    let inputs = Inputs::of(fmu);
    run(s, 0.0, H, n, drive(inputs), nothing);
    get_reals(s, &output_vrs(fmu))
}

// ------------------------------------------------------------------ 1. version, platform

#[test]
fn get_version_is_2_0_and_types_platform_is_default() {
    let fmu = open_plant();
    assert_eq!(fmu.library().version(), "2.0");
    assert_eq!(fmu.library().types_platform(), "default");
    assert_eq!(fmu.md.fmi_version, "2.0");
}

// ------------------------------------------------------------------ 2. instantiate

#[test]
fn instantiate_refuses_wrong_guid_model_exchange_non_file_uri_and_empty_name_with_a_logged_reason() {
    let fmu = open_plant();
    let lib = fmu.library();
    let guid = fmu.md.guid.as_str();
    let res = fmu.resource_uri();
    let res = Some(res.as_str());
    let cases = [
        ("wrong GUID", "p", 1, "{00000000-0000-0000-0000-000000000000}", res, "GUID mismatch"),
        ("fmuType = fmi2ModelExchange", "p", 0, guid, res, "fmuType"),
        ("http resource URI", "p", 1, guid, Some("http://example.com/resources"), "not a file: URI"),
        ("empty instance name", "", 1, guid, res, "instanceName must not be empty"),
    ];
    for (what, name, ty, g, uri, reason) in cases {
        // loggingOn = false: the reason must be logged all the same
        match Fmu2Instance::instantiate_as(lib, name, ty, g, uri, false, echo_log()) {
            Ok(_) => panic!("{what}: fmi2Instantiate returned an instance"),
            Err(log) => assert!(log.contains(reason), "{what}: the log does not say \"{reason}\":\n{log}"),
        }
    }
}

#[test]
fn instantiate_accepts_a_null_resource_location_and_the_instance_runs() {
    let fmu = open_plant();
    let mut s = Fmu2Instance::instantiate_as(fmu.library(), "no-resources", 1, &fmu.md.guid, None, false, echo_log())
        .unwrap_or_else(|log| panic!("fmi2Instantiate with fmuResourceLocation = NULL returned NULL:\n{log}"));
    initialize(&mut s);
    let out = outputs_after(&fmu, &mut s, 10);
    assert!(out.iter().all(|x| x.is_finite()), "{out:?}");
}

// ------------------------------------------------------------------ 3. calling sequence

#[test]
fn calls_out_of_sequence_return_error_and_log_illegal_call_sequence() {
    let fmu = open_plant();
    let speed = vr(&fmu, "speed");
    let m_a = vr(&fmu, "m_a");
    let seq = "illegal call sequence";

    let mut s = instantiate(&fmu, "seq");
    let st = s.do_step(0.0, H);
    expect_error(&s, st, &[seq, "fmi2DoStep"], "fmi2DoStep in Instantiated");
    let mut v = [0.0];
    let st = s.get_real(&[speed], &mut v);
    expect_error(&s, st, &[seq, "fmi2GetReal"], "fmi2GetReal in Instantiated");
    let st = s.exit_initialization_mode();
    expect_error(&s, st, &[seq, "fmi2ExitInitializationMode"], "fmi2ExitInitializationMode without Enter");

    // the refused calls changed nothing: the normal sequence still works
    initialize(&mut s);
    let st = s.setup_experiment(None, 0.0, Some(5.0));
    expect_error(&s, st, &[seq, "fmi2SetupExperiment"], "fmi2SetupExperiment after initialization");
    let st = s.enter_initialization_mode();
    expect_error(&s, st, &[seq, "fmi2EnterInitializationMode"], "fmi2EnterInitializationMode in StepComplete");

    run(&mut s, 0.0, H, 5, nothing, nothing);
    let st = s.terminate();
    assert_ok(&s, st, "fmi2Terminate");
    let st = s.do_step(5.0 * H, H);
    expect_error(&s, st, &[seq, "fmi2DoStep"], "fmi2DoStep after fmi2Terminate");
    let st = s.set_real(&[m_a], &[0.5]);
    expect_error(&s, st, &[seq, "fmi2SetReal"], "fmi2SetReal of an input after fmi2Terminate");
    let st = s.terminate();
    expect_error(&s, st, &[seq, "fmi2Terminate"], "fmi2Terminate twice");
    // outputs may still be read after fmi2Terminate
    let _ = get_real(&mut s, speed);
}

#[test]
fn reset_after_terminate_restores_start_values_and_reruns_like_a_fresh_instance() {
    let fmu = open_plant();
    let r_s = vr(&fmu, "R_s");
    let load = vr(&fmu, "load_torque");

    let mut s = instantiate(&fmu, "reset");
    // non-default values before the first run: fmi2Reset must bring back the start values
    set_reals(&mut s, &[r_s], &[3.0]);
    set_reals(&mut s, &[load], &[1.5]);
    initialize(&mut s);
    let first = outputs_after(&fmu, &mut s, 50);
    let st = s.terminate();
    assert_ok(&s, st, "fmi2Terminate");
    let st = s.reset();
    assert_ok(&s, st, "fmi2Reset");

    initialize(&mut s);
    assert_eq!(get_real(&mut s, r_s), 2.16, "R_s after fmi2Reset");
    assert_eq!(get_real(&mut s, load), 0.0, "load_torque after fmi2Reset");
    let again = outputs_after(&fmu, &mut s, 50);

    let mut fresh = ready_named(&fmu, "fresh");
    let expected = outputs_after(&fmu, &mut fresh, 50);
    assert_eq!(bits(&again), bits(&expected), "after reset {again:?}\nfresh {expected:?}");
    assert_ne!(bits(&first), bits(&expected), "the first run (R_s = 3, load 1.5) should differ");
}

// ------------------------------------------------------------------ 4. bad values

#[test]
fn unknown_value_references_and_wrong_types_are_refused_and_outputs_untouched() {
    let fmu = open_plant();
    let r_s = vr(&fmu, "R_s");
    let m_a = vr(&fmu, "m_a");
    let mut s = ready(&fmu);

    let mut v = [-7.0, -7.0];
    let st = s.get_real(&[m_a, 9999], &mut v);
    expect_error(&s, st, &["9999"], "fmi2GetReal(vr = 9999)");
    assert_eq!(v, [-7.0, -7.0], "a refused fmi2GetReal wrote values");
    let st = s.set_real(&[9999], &[1.0]);
    expect_error(&s, st, &["9999"], "fmi2SetReal(vr = 9999)");

    let mut i = [-7];
    let st = s.get_integer(&[r_s], &mut i);
    expect_error(&s, st, &["R_s", "Real"], "fmi2GetInteger on R_s");
    assert_eq!(i, [-7]);
    let st = s.set_integer(&[m_a], &[1]);
    expect_error(&s, st, &["m_a"], "fmi2SetInteger on m_a");
    assert_eq!(get_real(&mut s, m_a), 0.0);
    let mut b = [true];
    let st = s.get_boolean(&[r_s], &mut b);
    expect_error(&s, st, &["R_s"], "fmi2GetBoolean on R_s");
}

#[test]
fn fixed_parameters_after_initialization_and_outputs_cannot_be_set() {
    let fmu = open_plant();
    let r_s = vr(&fmu, "R_s");
    let speed = vr(&fmu, "speed");
    let cable = vr(&fmu, "cable_model");
    let m_limited = vr(&fmu, "m_limited");
    let mut s = ready(&fmu);
    run(&mut s, 0.0, H, 20, drive(Inputs::of(&fmu)), nothing);
    let speed_before = get_real(&mut s, speed);

    let st = s.set_real(&[r_s], &[3.0]);
    expect_error(&s, st, &["R_s", "fixed parameter"], "fmi2SetReal(R_s) after initialization");
    assert_eq!(get_real(&mut s, r_s), 2.16);

    let st = s.set_integer(&[cable], &[1]);
    expect_error(&s, st, &["cable_model", "fixed parameter"], "fmi2SetInteger(cable_model) after initialization");
    assert_eq!(get_integer(&mut s, cable), 0);

    let st = s.set_real(&[speed], &[123.0]);
    expect_error(&s, st, &["speed", "output"], "fmi2SetReal(speed)");
    assert_eq!(get_real(&mut s, speed).to_bits(), speed_before.to_bits());
    let st = s.set_boolean(&[m_limited], &[true]);
    expect_error(&s, st, &["m_limited", "output"], "fmi2SetBoolean(m_limited)");
    let mut b = [true];
    let st = s.get_boolean(&[m_limited], &mut b);
    assert_ok(&s, st, "fmi2GetBoolean(m_limited)");
    assert_eq!(b, [false]);
}

/// R_c is tunable (a cable warming up): set after initialization it applies from the next
/// step, the state carries on, and a serialized state taken in between still restores.
#[test]
fn the_cable_resistance_is_tunable_after_initialization_and_applies_from_the_next_step() {
    let fmu = open_plant();
    let (r_c, i_dc) = (vr(&fmu, "R_c"), vr(&fmu, "i_dc"));
    let (mut a, mut b) = (ready_named(&fmu, "a"), ready_named(&fmu, "b"));
    for s in [&mut a, &mut b] {
        run(s, 0.0, H, 200, drive(Inputs::of(&fmu)), nothing);
    }
    set_reals(&mut b, &[r_c], &[11.76 * 1.3]);
    assert_eq!(get_real(&mut b, r_c), 11.76 * 1.3);
    // not yet stepped: the outputs are the same
    assert_eq!(get_real(&mut a, i_dc).to_bits(), get_real(&mut b, i_dc).to_bits());
    let st = b.get_state().unwrap();
    let bytes = b.serialize_state(&st).unwrap();
    assert!(b.deserialize_state(&bytes).is_ok(), "a state with R_c set but not yet applied restores");
    for s in [&mut a, &mut b] {
        run(s, 200.0 * H, H, 200, drive(Inputs::of(&fmu)), nothing);
    }
    let (ia, ib) = (get_real(&mut a, i_dc), get_real(&mut b, i_dc));
    assert!(ia.is_finite() && ib.is_finite() && ia != ib, "R_c x1.3 must change the drive: {ia} vs {ib}");
    // out of its range it is refused like any parameter
    let st = b.set_real(&[r_c], &[-1.0]);
    expect_error(&b, st, &["R_c", "minimum"], "fmi2SetReal(R_c = -1)");
}

/// T_break is tunable like R_c: a rotor held at standstill by a large T_break against the
/// motor's torque stays there; lowered below |T_e − load_torque| during the run, it breaks away
/// at the next step. Fixed parameters (the sensor calibration among them) still refuse a change.
#[test]
fn the_breakaway_torque_is_tunable_and_a_held_rotor_breaks_away_from_the_next_step() {
    use std::f64::consts::{FRAC_PI_2, TAU};
    let fmu = open_plant();
    let (t_break, speed, theta, torque) =
        (vr(&fmu, "T_break"), vr(&fmu, "speed"), vr(&fmu, "theta_e"), vr(&fmu, "torque"));
    let mut s = ready_with(&fmu, "held", &[("T_break", 200.0)]);
    // m on the rotor's q axis (theta0 = 0.3 rad + 90°): the torque builds up to tens of N·m
    let q = 0.3 + FRAC_PI_2;
    let m = [0.8 * q.cos(), 0.8 * (q - TAU / 3.0).cos(), 0.8 * (q + TAU / 3.0).cos()];
    let inputs = Inputs::of(&fmu);
    let hold = |s: &mut Fmu2Instance, _: f64| inputs.set(s, m, 0.2);
    let t = run(&mut s, 0.0, H, 2000, hold, |s, t| {
        assert_eq!((get_real(s, speed), get_real(s, theta)), (0.0, 0.3), "t = {t}: T_break = 200 N·m let go");
    });
    let t_e = get_real(&mut s, torque);
    assert!(t_e > 20.0 && t_e < 200.0, "T_e = {t_e} N·m");
    // lowered below T_e: stored at once, applied by the next step
    set_reals(&mut s, &[t_break], &[0.5 * t_e]);
    assert_eq!(get_real(&mut s, t_break), 0.5 * t_e);
    assert_eq!(get_real(&mut s, speed), 0.0, "not yet stepped");
    let t = run(&mut s, t, H, 1, hold, nothing);
    let n = get_real(&mut s, speed);
    assert!(n > 0.0, "the step after T_break was lowered: speed {n} rpm");
    run(&mut s, t, H, 500, hold, nothing);
    assert!(get_real(&mut s, speed) > n, "the rotor accelerates");
    // out of its range it is refused like any parameter
    let st = s.set_real(&[t_break], &[-1.0]);
    expect_error(&s, st, &["T_break", "minimum"], "fmi2SetReal(T_break = -1)");
    assert_eq!(get_real(&mut s, t_break), 0.5 * t_e);
    // fixed parameters still refuse a change during the run
    for (p, v) in [("k_pump", 0.02), ("J", 0.1), ("gain_error_i_a", 0.01), ("offset_v_b", 1.0)] {
        let st = s.set_real(&[vr(&fmu, p)], &[v]);
        expect_error(&s, st, &[p, "fixed parameter"], &format!("fmi2SetReal({p}) after initialization"));
    }
}

#[test]
fn nan_and_infinity_are_refused_on_inputs_and_parameters() {
    let fmu = open_plant();
    let load = vr(&fmu, "load_torque");
    let j = vr(&fmu, "J");

    let mut s = instantiate(&fmu, "nan");
    let st = s.setup_experiment(None, 0.0, Some(STOP_TIME));
    assert_ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let st = s.set_real(&[j], &[bad]);
        expect_error(&s, st, &["`J`", "finite"], &format!("fmi2SetReal(J = {bad}) in InitializationMode"));
        assert_eq!(get_real(&mut s, j), 0.08);
    }
    let st = s.exit_initialization_mode();
    assert_ok(&s, st, "fmi2ExitInitializationMode");

    set_reals(&mut s, &[load], &[0.5]);
    for bad in [f64::NAN, f64::INFINITY] {
        let st = s.set_real(&[load], &[bad]);
        expect_error(&s, st, &["`load_torque`", "finite"], &format!("fmi2SetReal(load_torque = {bad})"));
        assert_eq!(get_real(&mut s, load), 0.5);
    }
    // and the instance carries on
    run(&mut s, 0.0, H, 5, nothing, nothing);
}

#[test]
fn values_outside_min_max_are_refused_and_nothing_changes() {
    let fmu = open_plant();
    let duty = vr(&fmu, "duty_dc");
    let cable = vr(&fmu, "cable_model");
    let l_s = vr(&fmu, "L_s");
    let pole_pairs = vr(&fmu, "pole_pairs");

    let mut s = instantiate(&fmu, "range");
    let st = s.setup_experiment(None, 0.0, Some(STOP_TIME));
    assert_ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");

    let st = s.set_integer(&[cable], &[2]);
    expect_error(&s, st, &["`cable_model`", "maximum"], "fmi2SetInteger(cable_model = 2)");
    assert_eq!(get_integer(&mut s, cable), 0);
    let st = s.set_integer(&[pole_pairs], &[0]);
    expect_error(&s, st, &["`pole_pairs`", "minimum"], "fmi2SetInteger(pole_pairs = 0)");
    assert_eq!(get_integer(&mut s, pole_pairs), 6);
    let st = s.set_real(&[l_s], &[-1.0]);
    expect_error(&s, st, &["`L_s`", "minimum"], "fmi2SetReal(L_s = -1)");
    assert_eq!(get_real(&mut s, l_s), 4.56e-3);
    let st = s.exit_initialization_mode();
    assert_ok(&s, st, "fmi2ExitInitializationMode");

    set_reals(&mut s, &[duty], &[0.25]);
    for bad in [1.5, -1.5] {
        let st = s.set_real(&[duty], &[bad]);
        expect_error(&s, st, &["`duty_dc`"], &format!("fmi2SetReal(duty_dc = {bad})"));
        assert_eq!(get_real(&mut s, duty), 0.25);
    }
}

#[test]
fn a_refused_set_real_stores_none_of_its_values() {
    let fmu = open_plant();
    let m_a = vr(&fmu, "m_a");
    let duty = vr(&fmu, "duty_dc");
    let mut s = ready(&fmu);
    set_reals(&mut s, &[m_a, duty], &[0.3, 0.1]);
    let st = s.set_real(&[m_a, duty], &[0.5, 7.0]);
    expect_error(&s, st, &["`duty_dc`"], "fmi2SetReal([m_a, duty_dc], [0.5, 7.0])");
    assert_eq!(get_reals(&mut s, &[m_a, duty]), [0.3, 0.1], "m_a took its value from a refused call");
    // the same with the bad value first and an unknown reference last
    let st = s.set_real(&[m_a, 9999], &[0.5, 1.0]);
    expect_error(&s, st, &["9999"], "fmi2SetReal([m_a, 9999])");
    assert_eq!(get_real(&mut s, m_a), 0.3);
}

// ------------------------------------------------------------------ 5. initialization

#[test]
fn zero_inertia_is_refused_at_exit_initialization_mode_naming_j() {
    let fmu = open_plant();
    let j = vr(&fmu, "J");
    let mut s = instantiate(&fmu, "j0");
    let st = s.setup_experiment(None, 0.0, Some(STOP_TIME));
    assert_ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    // 0 is within min = 0, so fmi2SetReal accepts it; the model refuses it
    set_reals(&mut s, &[j], &[0.0]);
    let st = s.exit_initialization_mode();
    expect_error(&s, st, &["fmi2ExitInitializationMode", "J = 0"], "fmi2ExitInitializationMode with J = 0");
    let st = s.do_step(0.0, H);
    assert_eq!(st, Status::Error, "fmi2DoStep after a failed initialization");
    // fmi2Reset recovers an instance in the Error state
    let st = s.reset();
    assert_ok(&s, st, "fmi2Reset after a failed initialization");
    initialize(&mut s);
    run(&mut s, 0.0, H, 3, nothing, nothing);
}

/// h_max is an upper bound: with the π cable, whose motor-end resonance needs steps of at
/// most 1.07e-4 s, an h_max of 1e-4 or 1e-3 is accepted and the plant takes its own
/// internal steps — the same ones, so the same trajectory bit for bit. The communication
/// step is 1e-3 s, so that an h_max of 1e-3 taken as it is would make one internal step
/// where the π cable's bound makes ten of 1e-4 s.
#[test]
fn an_h_max_beyond_the_pi_cables_bound_is_accepted_and_the_plant_takes_its_own_steps() {
    let fmu = open_plant();
    let cable = vr(&fmu, "cable_model");
    let vrs = output_vrs(&fmu);
    let outputs = |h_max: f64| {
        let mut s = instantiate(&fmu, "hmax");
        let st = s.set_integer(&[cable], &[1]);
        assert_ok(&s, st, "fmi2SetInteger(cable_model = 1)");
        set_reals(&mut s, &[vr(&fmu, "h_max")], &[h_max]);
        initialize(&mut s);
        run(&mut s, 0.0, 10.0 * H, 30, drive(Inputs::of(&fmu)), nothing);
        get_reals(&mut s, &vrs).iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    };
    let (a, b) = (outputs(1e-4), outputs(1e-3));
    assert_eq!(a, b, "h_max = 1e-4 and 1e-3 must both use the π cable's own bound");
    assert_ne!(a, outputs(2.5e-5), "h_max = 2.5e-5 is below the bound and takes other (four) steps");
}

/// Reading a parameter back in Initialization Mode must not depend on whether the whole
/// parameter set builds a valid model: the value set is known, and the refusal belongs to
/// fmi2ExitInitializationMode.
#[test]
fn reading_a_parameter_back_in_initialization_mode_does_not_build_the_model() {
    let fmu = open_plant();
    let j = vr(&fmu, "J");
    let mut s = instantiate(&fmu, "readback");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    set_reals(&mut s, &[j], &[0.0]);
    let mut v = [f64::NAN];
    let st = s.get_real(&[j], &mut v);
    assert_ok(&s, st, "fmi2GetReal(J) in InitializationMode after J = 0");
    assert_eq!(v, [0.0]);
    // the refusal belongs to fmi2ExitInitializationMode
    let st = s.exit_initialization_mode();
    expect_error(&s, st, &["fmi2ExitInitializationMode", "J = 0"], "fmi2ExitInitializationMode with J = 0");
}

// ------------------------------------------------------------------ 6. capabilities

#[test]
fn unsupported_capabilities_return_error_with_a_log_line() {
    let fmu = open_plant();
    let mut s = ready(&fmu);
    run(&mut s, 0.0, H, 1, nothing, nothing);
    let f = fmu.library().functions();
    let c = s.component();
    let speed = vr(&fmu, "speed");
    let m_a = vr(&fmu, "m_a");
    let dv = [1.0];
    let mut dz = [0.0];
    let order = [1 as c_int];
    let mut value = 0 as c_int;

    // SAFETY: `c` is a live instance of this library; every pointer refers to a local
    // array of the length passed (1) or to a local scalar, valid for the call.
    let st = status(unsafe { f.get_directional_derivative(c, &speed, 1, &m_a, 1, dv.as_ptr(), dz.as_mut_ptr()) });
    expect_error(&s, st, &["fmi2GetDirectionalDerivative"], "fmi2GetDirectionalDerivative");
    // SAFETY: as above.
    let st = status(unsafe { f.set_real_input_derivatives(c, &m_a, 1, order.as_ptr(), dv.as_ptr()) });
    expect_error(&s, st, &["fmi2SetRealInputDerivatives"], "fmi2SetRealInputDerivatives");
    // SAFETY: as above.
    let st = status(unsafe { f.get_real_output_derivatives(c, &speed, 1, order.as_ptr(), dz.as_mut_ptr()) });
    expect_error(&s, st, &["fmi2GetRealOutputDerivatives"], "fmi2GetRealOutputDerivatives");
    // SAFETY: as above.
    let st = status(unsafe { f.cancel_step(c) });
    expect_error(&s, st, &["fmi2CancelStep"], "fmi2CancelStep");
    // SAFETY: as above.
    let st = status(unsafe { f.get_status(c, DO_STEP_STATUS, &mut value) });
    expect_error(&s, st, &["fmi2GetStatus"], "fmi2GetStatus(fmi2DoStepStatus)");
    assert_eq!(dz, [0.0], "an unsupported call wrote a result");
}

#[test]
fn get_real_status_last_successful_time_is_the_time_after_the_last_step() {
    let fmu = open_plant();
    let mut s = ready(&fmu);
    let f = fmu.library().functions();
    let mut t_fmu = f64::NAN;
    let t = run(&mut s, 0.0, H, 3, nothing, nothing);
    let t = run(&mut s, t, 2.5e-5, 1, nothing, nothing);
    // SAFETY: live instance; `t_fmu` is a writable f64.
    let st = status(unsafe { f.get_real_status(s.component(), LAST_SUCCESSFUL_TIME, &mut t_fmu) });
    assert_ok(&s, st, "fmi2GetRealStatus(fmi2LastSuccessfulTime)");
    assert_eq!(t_fmu, t);
    assert!((t_fmu - 3.25e-4).abs() < 1e-15, "{t_fmu}");
}

// ------------------------------------------------------------------ 7. DoStep

#[test]
fn do_step_refuses_non_contiguous_points_non_positive_sizes_and_steps_beyond_stop_time() {
    let fmu = open_plant();
    let speed = vr(&fmu, "speed");
    let mut s = ready(&fmu);
    let t = run(&mut s, 0.0, H, 2, drive(Inputs::of(&fmu)), nothing);
    let before = get_real(&mut s, speed);

    for (tc, h, needle, what) in [
        (t + 5.0 * H, H, "does not continue", "a point ahead of the last one"),
        (0.0, H, "does not continue", "a point before the last one"),
        (f64::NAN, H, "does not continue", "currentCommunicationPoint = NaN"),
        (t, 0.0, "communicationStepSize", "h = 0"),
        (t, -H, "communicationStepSize", "h < 0"),
        (t, f64::NAN, "communicationStepSize", "h = NaN"),
        (t, STOP_TIME, "stopTime", "a step beyond stopTime"),
    ] {
        let st = s.do_step(tc, h);
        expect_error(&s, st, &["fmi2DoStep", needle], &format!("fmi2DoStep({tc}, {h}): {what}"));
    }
    assert_eq!(get_real(&mut s, speed).to_bits(), before.to_bits(), "a refused step moved the plant");
    // the refused steps left the instance where it was
    run(&mut s, t, H, 2, nothing, nothing);
}

#[test]
fn do_step_may_end_exactly_at_stop_time_but_not_go_past_it() {
    let fmu = open_plant();
    let mut s = instantiate(&fmu, "stop");
    let stop = 10.0 * H;
    let st = s.setup_experiment(None, 0.0, Some(stop));
    assert_ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    let st = s.exit_initialization_mode();
    assert_ok(&s, st, "fmi2ExitInitializationMode");
    let t = run(&mut s, 0.0, H, 10, nothing, nothing);
    let st = s.do_step(t, H);
    expect_error(&s, st, &["stopTime"], "fmi2DoStep past stopTime");
}

#[test]
fn the_first_do_step_starts_at_the_start_time_of_setup_experiment() {
    let fmu = open_plant();
    let mut s = instantiate(&fmu, "t0");
    let st = s.setup_experiment(Some(1e-6), 1.0, Some(2.0));
    assert_ok(&s, st, "fmi2SetupExperiment(startTime = 1)");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    let st = s.exit_initialization_mode();
    assert_ok(&s, st, "fmi2ExitInitializationMode");
    let st = s.do_step(0.0, H);
    expect_error(&s, st, &["does not continue"], "fmi2DoStep(0) with startTime = 1");
    let t = run(&mut s, 1.0, H, 3, nothing, nothing);
    assert!((t - 1.0003).abs() < 1e-12);
}

#[test]
fn variable_communication_steps_with_equal_internal_steps_give_the_same_outputs() {
    let fmu = open_plant();
    let inputs = Inputs::of(&fmu);
    let vrs = output_vrs(&fmu);
    let m = [0.8, -0.1, -0.7];
    let hold = move |s: &mut Fmu2Instance, _t: f64| inputs.set(s, m, 0.3);

    // h_max = 5e-5: both take internal steps of 5e-5 (with the default 1e-4 the coarse run
    // would take steps of 1e-4)
    let mut a = ready_with(&fmu, "coarse", &[("h_max", 5e-5)]);
    let ta = run(&mut a, 0.0, 1e-4, 100, hold, nothing);
    let mut b = ready_with(&fmu, "fine", &[("h_max", 5e-5)]);
    let tb = run(&mut b, 0.0, 5e-5, 200, hold, nothing);
    assert!((ta - tb).abs() < 1e-15);
    let (ya, yb) = (get_reals(&mut a, &vrs), get_reals(&mut b, &vrs));
    for ((name, x), y) in REAL_OUTPUTS.iter().zip(&ya).zip(&yb) {
        let scale = x.abs().max(y.abs()).max(1e-6);
        assert!((x - y).abs() <= 1e-12 * scale, "{name}: 100 x 1e-4 gives {x}, 200 x 5e-5 gives {y}");
    }
    assert!(ya[6] > 0.0, "i_dc should flow with duty 0.3: {ya:?}");
}

#[test]
fn mixed_communication_step_sizes_work_and_stay_finite() {
    let fmu = open_plant();
    let inputs = Inputs::of(&fmu);
    let vrs = output_vrs(&fmu);
    let mut s = ready(&fmu);
    let mut t = 0.0;
    for k in 0..300 {
        let h = [1e-4, 3e-4, 2.5e-5][k % 3];
        inputs.set(&mut s, rotating_m(t, 0.8, 5.0), 0.2);
        let st = s.do_step(t, h);
        assert_ok(&s, st, &format!("fmi2DoStep({t}, {h})"));
        t += h;
        let y = get_reals(&mut s, &vrs);
        assert!(y.iter().all(|x| x.is_finite()), "t = {t}: {y:?}");
    }
    assert!((t - 100.0 * (1e-4 + 3e-4 + 2.5e-5)).abs() < 1e-12);
}

// ------------------------------------------------------------------ 8. FMU state

/// 200 steps of [`drive`] from `t`, recording every output after every step.
fn record(fmu: &Fmu, s: &mut Fmu2Instance, t: f64) -> (f64, Vec<u64>) {
    let vrs = output_vrs(fmu);
    let mut rec = Vec::new();
    let t_end = run(s, t, H, 200, drive(Inputs::of(fmu)), |s, _| rec.extend(bits(&get_reals(s, &vrs))));
    (t_end, rec)
}

#[test]
fn set_fmu_state_rewinds_to_a_bit_identical_continuation_and_restores_the_time() {
    let fmu = open_plant();
    let mut s = ready(&fmu);
    let t1 = run(&mut s, 0.0, H, 100, drive(Inputs::of(&fmu)), nothing);
    let state = s.get_state().unwrap_or_else(|st| panic!("fmi2GetFMUstate: {st:?}\n{}", s.log().text()));
    let (t2, first) = record(&fmu, &mut s, t1);

    let st = s.set_state(&state);
    assert_ok(&s, st, "fmi2SetFMUstate");
    // the FMU's time is back at t1: continuing from t2 is not contiguous any more
    let st = s.do_step(t2, H);
    expect_error(&s, st, &["does not continue"], "fmi2DoStep from t2 after restoring the state of t1");
    let mut t_fmu = f64::NAN;
    // SAFETY: live instance; `t_fmu` is a writable f64.
    let st =
        status(unsafe { fmu.library().functions().get_real_status(s.component(), LAST_SUCCESSFUL_TIME, &mut t_fmu) });
    assert_ok(&s, st, "fmi2GetRealStatus");
    assert_eq!(t_fmu, t1, "time after fmi2SetFMUstate");

    let (t2b, second) = record(&fmu, &mut s, t1);
    assert_eq!(t2b, t2);
    assert!(first == second, "the continuation after fmi2SetFMUstate differs");
    // the state can be used again, then freed
    let st = s.set_state(&state);
    assert_ok(&s, st, "fmi2SetFMUstate (second time)");
    let st = s.free_state(state);
    assert_ok(&s, st, "fmi2FreeFMUstate");
}

#[test]
fn a_serialized_state_continues_bit_identically_in_a_fresh_instance() {
    let fmu = open_plant();
    let mut a = ready_named(&fmu, "original");
    let t1 = run(&mut a, 0.0, H, 100, drive(Inputs::of(&fmu)), nothing);
    let state = a.get_state().unwrap_or_else(|st| panic!("fmi2GetFMUstate: {st:?}"));
    let bytes = a.serialize_state(&state).unwrap_or_else(|st| panic!("fmi2SerializeFMUstate: {st:?}"));
    let st = a.free_state(state);
    assert_ok(&a, st, "fmi2FreeFMUstate");
    assert!(!bytes.is_empty());
    let (_, original) = record(&fmu, &mut a, t1);

    let mut b = ready_named(&fmu, "copy");
    let state_b =
        b.deserialize_state(&bytes).unwrap_or_else(|st| panic!("fmi2DeSerializeFMUstate: {st:?}\n{}", b.log().text()));
    let st = b.set_state(&state_b);
    assert_ok(&b, st, "fmi2SetFMUstate of the deserialized state");
    let (_, copy) = record(&fmu, &mut b, t1);
    assert!(original == copy, "the fresh instance's continuation differs from the original's");
    let st = b.free_state(state_b);
    assert_ok(&b, st, "fmi2FreeFMUstate");

    // serializing is deterministic
    let st_b = b.get_state().unwrap();
    let again = b.serialize_state(&st_b).unwrap();
    let st_c = b.deserialize_state(&again).unwrap();
    assert_eq!(b.serialize_state(&st_c).unwrap(), again);
    for s in [st_b, st_c] {
        let st = b.free_state(s);
        assert_ok(&b, st, "fmi2FreeFMUstate");
    }
}

#[test]
fn corrupt_truncated_and_garbage_serialized_states_are_refused() {
    let fmu = open_plant();
    let mut s = ready(&fmu);
    run(&mut s, 0.0, H, 10, drive(Inputs::of(&fmu)), nothing);
    let state = s.get_state().unwrap();
    let bytes = s.serialize_state(&state).unwrap();
    let st = s.free_state(state);
    assert_ok(&s, st, "fmi2FreeFMUstate");
    take_log(&s);

    let n = bytes.len();
    let mut cases: Vec<(String, Vec<u8>)> = Vec::new();
    for at in [0, 9, 14, n / 2, n - 40, n - 1] {
        let mut b = bytes.clone();
        b[at] ^= 0x01;
        cases.push((format!("byte {at} of {n} flipped"), b));
    }
    for len in [0, 1, 8, n / 2, n - 1] {
        cases.push((format!("truncated to {len} of {n} bytes"), bytes[..len].to_vec()));
    }
    let mut longer = bytes.clone();
    longer.push(0);
    cases.push(("one byte appended".into(), longer));
    cases.push(("garbage".into(), (0..n).map(|i| (i * 37 % 251) as u8).collect()));
    cases.push(("zeros".into(), vec![0; n]));

    for (what, b) in cases {
        match s.deserialize_state(&b) {
            Ok(st) => {
                let _ = s.free_state(st);
                panic!("fmi2DeSerializeFMUstate accepted {what}");
            }
            Err(st) => expect_error(&s, st, &["fmi2DeSerializeFMUstate"], &what),
        }
    }
    // the genuine bytes still work
    genuine_state_bytes_still_work(&mut s, &bytes);
}

#[test]
fn free_fmu_state_sets_the_handle_to_null() {
    let fmu = open_plant();
    let s = ready(&fmu);
    let f = fmu.library().functions();
    let c = s.component();
    let mut state: *mut c_void = ptr::null_mut();
    // SAFETY: live instance; `state` is a writable NULL slot for the new state.
    let st = status(unsafe { f.get_fmu_state(c, &mut state) });
    assert_ok(&s, st, "fmi2GetFMUstate");
    assert!(!state.is_null());
    // SAFETY: `state` was made by this instance and is freed once.
    let st = status(unsafe { f.free_fmu_state(c, &mut state) });
    assert_ok(&s, st, "fmi2FreeFMUstate");
    assert!(state.is_null(), "fmi2FreeFMUstate left the handle at {state:?}");
    // freeing a NULL state is ignored
    // SAFETY: `state` is NULL now, which the standard allows.
    let st = status(unsafe { f.free_fmu_state(c, &mut state) });
    assert_ok(&s, st, "fmi2FreeFMUstate(NULL)");
}

/// Re-seal serialized state bytes after editing them (the layout is documented in
/// src/fmi2/state.rs: header, postcard payload, SHA-256 of everything before it).
fn reseal(bytes: &mut Vec<u8>) {
    use sha2::{Digest, Sha256};
    let body = bytes.len() - 32;
    let digest = Sha256::digest(&bytes[..body]);
    bytes.truncate(body);
    bytes.extend_from_slice(&digest);
}

/// Offset of the payload in serialized state bytes.
fn payload_offset(bytes: &[u8]) -> usize {
    let guid_len = u16::from_le_bytes([bytes[12], bytes[13]]) as usize;
    8 + 4 + 2 + guid_len + 8
}

#[test]
fn a_newer_format_version_and_a_foreign_guid_are_refused_even_when_the_checksum_fits() {
    let fmu = open_plant();
    let mut s = ready(&fmu);
    let state = s.get_state().unwrap();
    let bytes = s.serialize_state(&state).unwrap();
    let st = s.free_state(state);
    assert_ok(&s, st, "fmi2FreeFMUstate");
    assert_eq!(&bytes[..8], b"CSIFOCST");

    let mut newer = bytes.clone();
    let v = u32::from_le_bytes(newer[8..12].try_into().unwrap());
    newer[8..12].copy_from_slice(&(v + 1).to_le_bytes());
    reseal(&mut newer);
    let st = s.deserialize_state(&newer).map(|_| ()).unwrap_err();
    expect_error(&s, st, &["fmi2DeSerializeFMUstate", "format version"], "a state of a newer format version");

    let mut foreign = bytes.clone();
    foreign[15] ^= 0x01; // inside the GUID (after its opening brace)
    reseal(&mut foreign);
    let st = s.deserialize_state(&foreign).map(|_| ()).unwrap_err();
    expect_error(&s, st, &["fmi2DeSerializeFMUstate", "another FMU"], "a state of another GUID");
}

/// A state forged to say StepComplete without a model (the payload's first byte is the FSM
/// state, 0 = Instantiated, 2 = StepComplete), with a valid checksum, is refused by
/// fmi2DeSerializeFMUstate as inconsistent instead of being accepted and failing later.
/// (That a panic inside the FMU never crosses the C boundary is pinned down by the unit test
/// `fmi2::abi::tests::a_panic_in_the_model_returns_error_and_leaves_a_resettable_instance`.)
#[test]
fn a_forged_state_claiming_a_step_without_a_model_is_refused() {
    let fmu = open_plant();
    let mut s = instantiate(&fmu, "forged");
    let state = s.get_state().unwrap(); // in Instantiated: no model yet
    let mut bytes = s.serialize_state(&state).unwrap();
    let st = s.free_state(state);
    assert_ok(&s, st, "fmi2FreeFMUstate");
    let at = payload_offset(&bytes);
    assert_eq!(bytes[at], 0, "the payload should start with the state Instantiated");
    bytes[at] = 2;
    reseal(&mut bytes);
    let r = s.deserialize_state(&bytes);
    assert_eq!(r.as_ref().err(), Some(&Status::Error), "the forged state was accepted");
    assert!(log_contains(&s, "inconsistent"), "{}", s.log().text());
    // the instance is still usable
    initialize(&mut s);
    run(&mut s, 0.0, H, 3, nothing, nothing);
}

// ------------------------------------------------------------------ 9. logging

#[test]
fn errors_are_logged_with_logging_off_and_debug_categories_are_off_by_default() {
    let fmu = open_plant();
    let m_a = vr(&fmu, "m_a");
    let mut s = instantiate(&fmu, "quiet"); // loggingOn = false
    initialize(&mut s);
    set_reals(&mut s, &[m_a], &[0.25]);
    run(&mut s, 0.0, H, 3, nothing, nothing);
    let lines = take_log(&s);
    assert!(lines.is_empty(), "loggingOn = false but the FMU logged:\n{}", render(&lines));

    let st = s.do_step(1.0, H);
    let lines = s.log().lines();
    expect_error(&s, st, &["fmi2DoStep"], "a non-contiguous fmi2DoStep with loggingOn = false");
    let line = lines.iter().find(|l| l.message.contains("fmi2DoStep")).unwrap();
    assert_eq!(line.status, Status::Error as i32);
    assert_eq!(line.category, "logStatusError");
    // the logger got our componentEnvironment (else the LogBook saw nothing) and the name
    assert_eq!(line.instance, "quiet");
}

#[test]
fn set_debug_logging_log_calls_traces_every_call_with_its_arguments_until_switched_off() {
    let fmu = open_plant();
    let m_a = vr(&fmu, "m_a");
    let mut s = ready(&fmu);
    take_log(&s);

    let st = s.set_debug_logging(true, &["logCalls"]);
    assert_ok(&s, st, "fmi2SetDebugLogging(true, [logCalls])");
    set_reals(&mut s, &[m_a], &[0.625]);
    let st = s.do_step(0.0, H);
    assert_ok(&s, st, "fmi2DoStep");
    let _ = get_real(&mut s, m_a);
    let lines = take_log(&s);
    let calls: Vec<_> = lines.iter().filter(|l| l.category == "logCalls").collect();
    let has = |f: &str, arg: &str| calls.iter().any(|l| l.message.contains(f) && l.message.contains(arg));
    assert!(has("fmi2SetReal", "0.625"), "no fmi2SetReal trace with the value:\n{}", render(&lines));
    assert!(has("fmi2SetReal", &m_a.to_string()), "no fmi2SetReal trace with the vr:\n{}", render(&lines));
    assert!(has("fmi2DoStep", "0.0001"), "no fmi2DoStep trace with h:\n{}", render(&lines));
    assert!(has("fmi2GetReal", ""), "no fmi2GetReal trace:\n{}", render(&lines));

    let st = s.set_debug_logging(false, &["logCalls"]);
    assert_ok(&s, st, "fmi2SetDebugLogging(false, [logCalls])");
    take_log(&s);
    set_reals(&mut s, &[m_a], &[0.5]);
    run(&mut s, H, H, 2, nothing, nothing);
    let lines = take_log(&s);
    assert!(lines.is_empty(), "logCalls switched off but the FMU logged:\n{}", render(&lines));
    // errors are still logged
    let st = s.set_real(&[9999], &[0.0]);
    expect_error(&s, st, &["9999"], "fmi2SetReal(9999) after switching logCalls off");
}

#[test]
fn set_debug_logging_refuses_an_unknown_category() {
    let fmu = open_plant();
    let mut s = ready(&fmu);
    let st = s.set_debug_logging(true, &["logEverything"]);
    expect_error(&s, st, &["logEverything"], "fmi2SetDebugLogging(true, [logEverything])");
}

/// Expand a printf format that must have no arguments, as a C importer's logger would.
fn printf_without_arguments(format: &str) -> Result<String, String> {
    let mut out = String::new();
    let mut chars = format.chars();
    while let Some(c) = chars.next() {
        if c != '%' {
            out.push(c);
            continue;
        }
        match chars.next() {
            Some('%') => out.push('%'),
            other => return Err(format!("conversion %{} but no arguments were passed", other.unwrap_or(' '))),
        }
    }
    Ok(out)
}

#[test]
fn log_messages_containing_percent_reach_a_printf_logger_intact() {
    let fmu = open_plant();
    let wrong = "{100%-wrong %s %d}";
    let log = match Fmu2Instance::instantiate_as(fmu.library(), "pct", 1, wrong, None, false, echo_log()) {
        Ok(_) => panic!("fmi2Instantiate accepted GUID {wrong}"),
        Err(log) => log,
    };
    // Fmu2Instance::instantiate_as gives the messages as "[category] message" lines
    let line = log.lines().find(|l| l.contains("GUID mismatch")).unwrap_or_else(|| panic!("{log}"));
    let message = line.split_once("] ").map_or(line, |(_, m)| m);
    let printed = printf_without_arguments(message).unwrap_or_else(|e| panic!("{e} in the message: {message}"));
    assert!(printed.contains(wrong), "printf of the message lost the GUID {wrong}: {printed}");
}

// ------------------------------------------------------------------ 10. NULL arguments

#[test]
fn null_arguments_through_the_raw_functions_return_error_without_crashing() {
    let fmu = open_plant();
    let s = ready(&fmu);
    let f = fmu.library().functions();
    let c = s.component();
    let speed = vr(&fmu, "speed");
    let mut out = [0.0; 2];
    let vrs = [speed, speed];
    let one = [1.0; 2];

    // SAFETY: live instance; vr is NULL on purpose with nvr = 2, `out` holds 2 values.
    let st = status(unsafe { f.get_real(c, ptr::null(), 2, out.as_mut_ptr()) });
    expect_error(&s, st, &["fmi2GetReal", "NULL"], "fmi2GetReal(vr = NULL, nvr = 2)");
    // SAFETY: live instance; value[] is NULL on purpose, `vrs` holds 2 references.
    let st = status(unsafe { f.get_real(c, vrs.as_ptr(), 2, ptr::null_mut()) });
    expect_error(&s, st, &["fmi2GetReal", "NULL"], "fmi2GetReal(value = NULL, nvr = 2)");
    // SAFETY: as above, for fmi2SetReal.
    let st = status(unsafe { f.set_real(c, ptr::null(), 2, one.as_ptr()) });
    expect_error(&s, st, &["fmi2SetReal", "NULL"], "fmi2SetReal(vr = NULL, nvr = 2)");
    // SAFETY: as above; nvr = 0 with NULL arrays is a valid empty call.
    let st = status(unsafe { f.get_real(c, ptr::null(), 0, ptr::null_mut()) });
    assert_ok(&s, st, "fmi2GetReal(NULL, 0, NULL)");
    // SAFETY: live instance; categories is NULL on purpose with nCategories = 1.
    let st = status(unsafe { f.set_debug_logging(c, 1, 1, ptr::null()) });
    expect_error(&s, st, &["fmi2SetDebugLogging"], "fmi2SetDebugLogging(categories = NULL, n = 1)");
    // SAFETY: live instance; the FMUstate slot is NULL on purpose.
    let st = status(unsafe { f.get_fmu_state(c, ptr::null_mut()) });
    expect_error(&s, st, &["fmi2GetFMUstate"], "fmi2GetFMUstate(NULL)");
    // SAFETY: live instance; a NULL FMUstate on purpose.
    let st = status(unsafe { f.set_fmu_state(c, ptr::null_mut()) });
    expect_error(&s, st, &["fmi2SetFMUstate"], "fmi2SetFMUstate(NULL)");
    let mut t = 0.0;
    let mut slot: *mut c_void = ptr::null_mut();
    // SAFETY: live instance; NULL serialized bytes on purpose with size 10, valid slot.
    let st = status(unsafe { f.deserialize_fmu_state(c, ptr::null::<c_char>(), 10, &mut slot) });
    expect_error(&s, st, &["fmi2DeSerializeFMUstate"], "fmi2DeSerializeFMUstate(NULL, 10)");
    assert!(slot.is_null());

    // a NULL component: nothing to log to, but fmi2Error and no crash
    // SAFETY: NULL component on purpose; the other arguments are valid.
    let st = status(unsafe { f.do_step(ptr::null_mut(), 0.0, H, 1) });
    assert_eq!(st, Status::Error, "fmi2DoStep(NULL component)");
    // SAFETY: as above.
    let st = status(unsafe { f.get_real(ptr::null_mut(), vrs.as_ptr(), 1, out.as_mut_ptr()) });
    assert_eq!(st, Status::Error, "fmi2GetReal(NULL component)");
    // SAFETY: as above.
    let st = status(unsafe { f.get_real_status(ptr::null_mut(), LAST_SUCCESSFUL_TIME, &mut t) });
    assert_eq!(st, Status::Error, "fmi2GetRealStatus(NULL component)");
    // SAFETY: fmi2FreeInstance(NULL) must be ignored.
    unsafe { f.free_instance(ptr::null_mut()) };
    // the instance is unharmed
    let mut s = s;
    run(&mut s, 0.0, H, 2, nothing, nothing);
}

// ------------------------------------------------------------------ 11. many instances

/// Inputs of instance `i` of the many-instances test: each its own amplitude, frequency
/// and duty.
fn instance_drive(i: usize, t: f64) -> ([f64; 3], f64) {
    (rotating_m(t, 0.5 + 0.008 * i as f64, 2.0 + 0.2 * i as f64), 0.1 + 0.003 * i as f64)
}

const MANY: usize = 50;
const MANY_STEPS: usize = 500; // 0.05 s at 1e-4

#[test]
fn fifty_instances_on_eight_threads_match_a_single_threaded_run_bit_for_bit() {
    let fmu = open_plant();
    let inputs = Inputs::of(&fmu);
    let vrs = output_vrs(&fmu);

    // reference: one instance at a time, on this thread
    let reference: Vec<Vec<u64>> = (0..MANY)
        .map(|i| {
            let mut s = ready_named(&fmu, &format!("ref{i}"));
            run(
                &mut s,
                0.0,
                H,
                MANY_STEPS,
                |s, t| {
                    let (m, d) = instance_drive(i, t);
                    inputs.set(s, m, d)
                },
                nothing,
            );
            bits(&get_reals(&mut s, &vrs))
        })
        .collect();

    // 50 live instances, instantiated and stepped from 8 threads, interleaved per step
    let ids: Vec<usize> = (0..MANY).collect();
    let mut results: Vec<(usize, Vec<u64>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = ids
            .chunks(MANY.div_ceil(8))
            .map(|chunk| {
                let (fmu, vrs) = (&fmu, &vrs);
                scope.spawn(move || {
                    let mut instances: Vec<(usize, Fmu2Instance)> =
                        chunk.iter().map(|&i| (i, ready_named(fmu, &format!("mt{i}")))).collect();
                    let mut t = 0.0;
                    for _ in 0..MANY_STEPS {
                        for (i, s) in &mut instances {
                            let (m, d) = instance_drive(*i, t);
                            inputs.set(s, m, d);
                            let st = s.do_step(t, H);
                            assert_ok(s, st, &format!("instance {i}: fmi2DoStep({t})"));
                        }
                        t += H;
                    }
                    instances.into_iter().map(|(i, mut s)| (i, bits(&get_reals(&mut s, vrs)))).collect::<Vec<_>>()
                })
            })
            .collect();
        assert_eq!(handles.len(), 8);
        handles.into_iter().flat_map(|h| h.join().expect("a stepping thread panicked")).collect()
    });
    results.sort_by_key(|(i, _)| *i);
    assert_eq!(results.len(), MANY);
    for (i, out) in results {
        assert!(out == reference[i], "instance {i}: threaded outputs differ from the single-threaded run");
    }
    // the instances really had different inputs
    assert_ne!(reference[0], reference[MANY - 1]);
}

// ------------------------------------------------------------------ 12. physics smoke

#[test]
fn a_rotating_modulation_vector_turns_the_rotor_through_fmi() {
    let fmu = open_plant();
    let inputs = Inputs::of(&fmu);
    let (speed, i_dc, theta) = (vr(&fmu, "speed"), vr(&fmu, "i_dc"), vr(&fmu, "theta_e"));
    let vrs = output_vrs(&fmu);
    let mut s = ready(&fmu);
    assert_eq!(get_real(&mut s, theta), 0.3, "theta_e at t = 0 is theta0");
    let mut worst_theta = 0.0f64;
    run(&mut s, 0.0, H, 10_000, drive(inputs), |s, t| {
        let y = get_reals(s, &vrs);
        assert!(y.iter().all(|x| x.is_finite()), "t = {t}: {y:?}");
        let th = y[7];
        assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&th), "t = {t}: theta_e = {th}");
        worst_theta = worst_theta.max(th.abs());
    });
    let n = get_real(&mut s, speed);
    let idc = get_real(&mut s, i_dc);
    assert!(n > 20.0, "speed after 1 s = {n} rpm (synchronous speed is 50 rpm)");
    assert!(idc > 0.0, "i_dc after 1 s = {idc} A");
    assert!(worst_theta > 3.0, "theta_e never came near ±π ({worst_theta}): did it wrap at all?");
}
