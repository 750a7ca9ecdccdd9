//! The built CsiPmsmPlant FMU, loaded with libloading as an importer would, for the plant's
//! physics and hardening contract: stick/slip (a rotor that stops stays exactly at rest; it
//! breaks away only beyond T_break, in the direction of the net torque), the declared
//! parameter ranges (h_max bounded below so a step's work is bounded, psi_f bounded so the
//! outputs are finite), and the overflow-free modulation limiter.
//!
//! Needs target/fmu/CsiPmsmPlant.fmu (`cargo run --release -- build`). The ignored test
//! `plant_real_time_factor_replaying_the_paper_inputs` measures the plant's speed for both
//! cable models (`--ignored --nocapture`).

mod common;

use common::*;
use csifoc::fmi2::Status;
use csifoc::fmi2_import::Fmu2Instance;
use csifoc::master::Fmu;

const H: f64 = 1e-4;
const T_BREAK: f64 = 2.2;

/// Instantiate, set real parameters (asserting fmi2OK) and initialize.
fn ready_with(fmu: &Fmu, name: &str, params: &[(&str, f64)], cable_model: i32) -> Fmu2Instance {
    let mut s = instantiate(fmu, name);
    let st = s.setup_experiment(None, 0.0, Some(STOP_TIME));
    assert_ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    for (p, v) in params {
        set_reals(&mut s, &[vr(fmu, p)], &[*v]);
    }
    let st = s.set_integer(&[vr(fmu, "cable_model")], &[cable_model]);
    assert_ok(&s, st, "fmi2SetInteger(cable_model)");
    let st = s.exit_initialization_mode();
    assert_ok(&s, st, "fmi2ExitInitializationMode");
    s
}

#[test]
fn a_rotor_driven_backward_then_released_stops_and_stays_exactly_at_rest() {
    let fmu = open_plant();
    let (speed, theta, load) = (vr(&fmu, "speed"), vr(&fmu, "theta_e"), vr(&fmu, "load_torque"));
    for cable in [0, 1] {
        let mut s = ready_with(&fmu, "coast", &[], cable);
        // 0.3 s of a 3 N·m load (> T_break) turns the rotor backward
        set_reals(&mut s, &[load], &[3.0]);
        let t = run(&mut s, 0.0, H, 3000, |_, _| {}, |_, _| {});
        assert!(get_real(&mut s, speed) < -1.0, "cable {cable}: the load did not turn the rotor");
        // released: it coasts down against T_break and the pump, stops, and stays at rest
        set_reals(&mut s, &[load], &[0.0]);
        let mut stopped: Option<(f64, f64)> = None;
        run(
            &mut s,
            t,
            H,
            5000,
            |_, _| {},
            |s, t| {
                let (n, th) = (get_real(s, speed), get_real(s, theta));
                assert!(n <= 0.0, "cable {cable}: t = {t}: the rotor reversed ({n} rpm)");
                match stopped {
                    None if n == 0.0 => stopped = Some((t, th)),
                    Some((_, th0)) => {
                        assert_eq!(n, 0.0, "cable {cable}: t = {t}: the rotor left standstill");
                        assert_eq!(th, th0, "cable {cable}: t = {t}: the rotor crept");
                    }
                    None => {}
                }
            },
        );
        let (t_stop, _) = stopped.unwrap_or_else(|| panic!("cable {cable}: the rotor never stopped"));
        assert!(t_stop < 0.6, "cable {cable}: stopped only at {t_stop} s");
    }
}

#[test]
fn a_load_torque_breaks_the_rotor_away_only_beyond_t_break_and_backward() {
    let fmu = open_plant();
    let (speed, theta, load) = (vr(&fmu, "speed"), vr(&fmu, "theta_e"), vr(&fmu, "load_torque"));
    for cable in [0, 1] {
        for (torque, moves) in [(T_BREAK * (1.0 - 1e-6), false), (T_BREAK * (1.0 + 1e-6), true)] {
            let mut s = ready_with(&fmu, "breakaway", &[], cable);
            set_reals(&mut s, &[load], &[torque]);
            run(
                &mut s,
                0.0,
                H,
                2000,
                |_, _| {},
                |s, t| {
                    if !moves {
                        let (n, th) = (get_real(s, speed), get_real(s, theta));
                        assert_eq!((n, th), (0.0, 0.3), "cable {cable}: t = {t}: load {torque} N·m moved the rotor");
                    }
                },
            );
            if moves {
                let n = get_real(&mut s, speed);
                assert!(n < 0.0, "cable {cable}: load {torque} N·m: speed {n} rpm, expected backward");
                assert!(get_real(&mut s, theta) < 0.3);
            }
        }
    }
}

#[test]
fn h_max_below_its_minimum_is_refused_and_the_smallest_accepted_value_steps_in_bounded_time() {
    let fmu = open_plant();
    let h_max = vr(&fmu, "h_max");
    let mut s = instantiate(&fmu, "hmin");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    for bad in [5e-324, 0.0, 9e-8] {
        let st = s.set_real(&[h_max], &[bad]);
        expect_error(&s, st, &["`h_max`", "minimum"], &format!("fmi2SetReal(h_max = {bad})"));
    }
    set_reals(&mut s, &[h_max], &[1e-7]);
    let st = s.exit_initialization_mode();
    assert_ok(&s, st, "fmi2ExitInitializationMode(h_max = 1e-7)");
    let inputs = Inputs::of(&fmu);
    let start = std::time::Instant::now();
    run(&mut s, 0.0, 1e-3, 3, |s, t| inputs.set(s, rotating_m(t, 0.8, 5.0), 0.2), |_, _| {});
    assert!(start.elapsed().as_secs_f64() < 10.0, "three 1 ms steps at h_max = 1e-7 took {:?}", start.elapsed());
    let i_dc = get_real(&mut s, vr(&fmu, "i_dc"));
    assert!(i_dc.is_finite() && i_dc > 0.0, "{i_dc}");
}

#[test]
fn a_huge_psi_f_is_refused_and_the_range_bounds_initialize_with_finite_outputs() {
    let fmu = open_plant();
    let psi_f = vr(&fmu, "psi_f");
    let mut s = instantiate(&fmu, "psi");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    let st = s.set_real(&[psi_f], &[1e308]);
    expect_error(&s, st, &["`psi_f`", "maximum"], "fmi2SetReal(psi_f = 1e308)");
    // the extremes of the declared ranges that enter the initial outputs
    for params in [
        vec![("psi_f", 100.0), ("theta0", 1e3)],
        vec![("psi_f", 1e-4), ("theta0", -1e3)],
        vec![("psi_f", 100.0), ("J", 1e4), ("V_grid", 1e5)],
    ] {
        let mut s = ready_with(&fmu, "bounds", &params, 0);
        let st = s.set_integer(&[vr(&fmu, "pole_pairs")], &[100]);
        assert_eq!(st, Status::Error, "pole_pairs is fixed after initialization");
        take_log(&s);
        let y = get_reals(&mut s, &output_vrs(&fmu));
        assert!(y.iter().all(|x| x.is_finite()), "{params:?}: {y:?}");
    }
}

#[test]
fn a_huge_modulation_is_scaled_to_the_unit_circle_not_to_zero() {
    let fmu = open_plant();
    let inputs = Inputs::of(&fmu);
    let (i_dc, m_limited) = (vr(&fmu, "i_dc"), vr(&fmu, "m_limited"));
    let i_dc_after = |m: [f64; 3]| {
        let mut s = ready_named(&fmu, "huge-m");
        run(&mut s, 0.0, H, 2000, |s, _| inputs.set(s, m, 0.3), |_, _| {});
        let mut limited = [false];
        let st = s.get_boolean(&[m_limited], &mut limited);
        assert_ok(&s, st, "fmi2GetBoolean(m_limited)");
        (get_real(&mut s, i_dc), limited[0])
    };
    let (unit, _) = i_dc_after([1.0, -0.5, -0.5]);
    for k in [1.3e154, 1e200, 5e307] {
        let (huge, limited) = i_dc_after([2.0 * k, -k, -k]);
        assert!(limited, "k = {k}: m_limited not set");
        assert!((huge - unit).abs() <= 1e-9 * unit, "k = {k}: i_dc {huge} A, with a unit vector {unit} A");
    }
    assert!(unit > 1.0 && unit < 100.0, "{unit}");
}
