//! Controller-level unit tests on synthetic measurements (no plant).

use super::*;
use std::f64::consts::PI;

fn idle_inputs(enable: bool) -> ControllerInputs {
    ControllerInputs { speed_ref: 300.0, enable, ..ControllerInputs::default() }
}

fn step(c: &mut Controller, t: &mut f64, inp: &ControllerInputs, ev: &mut Vec<ControllerEvent>) {
    let h = c.params().ts;
    c.do_step(*t, h, inp, ev);
    *t += h;
}

#[test]
fn first_enabled_sample_starts_align() {
    let mut c = Controller::new(ControllerParams::default(), 0.0).unwrap();
    let mut ev = Vec::new();
    assert_eq!(c.outputs().mode, Mode::Stopped);
    c.do_step(0.0, 1e-4, &idle_inputs(true), &mut ev);
    assert_eq!(c.outputs().mode, Mode::Align);
    assert!(matches!(ev[0], ControllerEvent::ModeChange { to: Mode::Align, .. }));
}

#[test]
fn non_finite_input_latches_invalid_input_with_zero_modulation() {
    let mut c = Controller::new(ControllerParams::default(), 0.0).unwrap();
    let (mut t, mut ev) = (0.0, Vec::new());
    let mut inp = idle_inputs(true);
    inp.i_dc = 5.0;
    for _ in 0..3000 {
        step(&mut c, &mut t, &inp, &mut ev);
    }
    assert_eq!(c.outputs().mode, Mode::Align);
    inp.v_b = f64::NAN;
    step(&mut c, &mut t, &inp, &mut ev);
    let o = c.outputs();
    assert_eq!((o.mode, o.fault), (Mode::Fault, FaultCode::InvalidInput));
    assert_eq!((o.m_a, o.m_b, o.m_c), (0.0, 0.0, 0.0));
    // With m = 0 the DC link sees duty·v_rect − R_dc·i_dc: it must be negative.
    let p = ControllerParams::default();
    assert!(o.duty_dc * p.v_rect_est < p.r_dc_est * inp.i_dc, "duty {} does not drive i_dc down", o.duty_dc);
    assert!(ev.iter().any(
        |e| matches!(e, ControllerEvent::Fault { code: FaultCode::InvalidInput, detail, .. } if detail.contains("v_b"))
    ));
    // Infinite speed reference is invalid too, and the fault stays latched with valid inputs.
    inp.v_b = 0.0;
    for _ in 0..100 {
        step(&mut c, &mut t, &inp, &mut ev);
        assert_eq!(c.outputs().mode, Mode::Fault);
    }
}

#[test]
fn fault_clears_only_after_enable_false_then_true() {
    let mut c = Controller::new(ControllerParams::default(), 0.0).unwrap();
    let (mut t, mut ev) = (0.0, Vec::new());
    let mut inp = idle_inputs(true);
    step(&mut c, &mut t, &inp, &mut ev);
    inp.i_a = 20.0; // above i_max
    step(&mut c, &mut t, &inp, &mut ev);
    assert_eq!((c.outputs().mode, c.outputs().fault), (Mode::Fault, FaultCode::OverCurrent));
    inp.i_a = 0.0;
    for _ in 0..10 {
        step(&mut c, &mut t, &inp, &mut ev);
    }
    assert_eq!(c.outputs().mode, Mode::Fault);
    inp.enable = false;
    step(&mut c, &mut t, &inp, &mut ev);
    assert_eq!((c.outputs().mode, c.outputs().fault), (Mode::Fault, FaultCode::OverCurrent));
    inp.enable = true;
    step(&mut c, &mut t, &inp, &mut ev);
    assert_eq!((c.outputs().mode, c.outputs().fault), (Mode::Align, FaultCode::None));
}

#[test]
fn enable_false_stops_and_true_restarts_with_fresh_timeline() {
    let mut c = Controller::new(ControllerParams::default(), 0.0).unwrap();
    let (mut t, mut ev) = (0.0, Vec::new());
    let mut inp = idle_inputs(true);
    inp.i_dc = 3.0;
    // Run into I-f (t_align = 0.5 s).
    while t < 0.7 {
        step(&mut c, &mut t, &inp, &mut ev);
    }
    assert_eq!(c.outputs().mode, Mode::If);
    inp.enable = false;
    step(&mut c, &mut t, &inp, &mut ev);
    let o = c.outputs();
    assert_eq!(o.mode, Mode::Stopped);
    assert_eq!((o.m_a, o.m_b, o.m_c), (0.0, 0.0, 0.0));
    // The DC-link reference ramps down, it does not jump.
    let r0 = o.i_dc_ref;
    step(&mut c, &mut t, &inp, &mut ev);
    assert!(c.outputs().i_dc_ref < r0 && c.outputs().i_dc_ref > 0.0);
    for _ in 0..2000 {
        step(&mut c, &mut t, &inp, &mut ev);
    }
    assert_eq!(c.outputs().i_dc_ref, 0.0);
    // Restart: align again, and the timeline counts from the new edge.
    inp.enable = true;
    let t_edge = t;
    step(&mut c, &mut t, &inp, &mut ev);
    assert_eq!(c.outputs().mode, Mode::Align);
    while t < t_edge + 0.45 {
        step(&mut c, &mut t, &inp, &mut ev);
    }
    assert_eq!(c.outputs().mode, Mode::Align, "align must last t_align from the new edge");
    while t < t_edge + 0.55 {
        step(&mut c, &mut t, &inp, &mut ev);
    }
    assert_eq!(c.outputs().mode, Mode::If);
}

#[test]
fn outputs_change_only_at_sample_instants() {
    let mut c = Controller::new(ControllerParams::default(), 0.0).unwrap();
    let mut ev = Vec::new();
    let mut inp = idle_inputs(true);
    inp.i_dc = 2.0;
    let h = 0.3e-4;
    let mut t = 0.0;
    let mut last = c.outputs();
    let mut changes = 0;
    for _ in 0..1000 {
        c.do_step(t, h, &inp, &mut ev);
        let o = c.outputs();
        // A sample instant k·Ts lies in [t, t+h) (clock tolerance 1e-6·Ts)?
        let k = (t / 1e-4 - 1e-6).ceil();
        let has_sample = k * 1e-4 < t + h - 1e-10;
        if o != last {
            assert!(has_sample, "outputs changed at t = {t} without a sample instant");
            changes += 1;
        }
        last = o;
        t += h;
    }
    assert!(changes > 100);
}

#[test]
fn state_round_trips_through_serialization() {
    let mut c = Controller::new(ControllerParams::default(), 0.0).unwrap();
    let (mut t, mut ev) = (0.0, Vec::new());
    let mut inp = idle_inputs(true);
    inp.i_dc = 4.0;
    inp.v_a = 10.0;
    for _ in 0..500 {
        step(&mut c, &mut t, &inp, &mut ev);
    }
    let bytes = postcard::to_stdvec(&c).unwrap();
    let mut d: Controller = postcard::from_bytes(&bytes).unwrap();
    assert_eq!(c, d);
    let mut t2 = t;
    for _ in 0..100 {
        step(&mut c, &mut t, &inp, &mut ev);
        step(&mut d, &mut t2, &inp, &mut ev);
    }
    assert_eq!(c.outputs(), d.outputs());
}

#[test]
fn fault_codes_round_trip_and_are_described() {
    for code in FaultCode::ALL {
        assert_eq!(FaultCode::from_i32(code as i32), Some(code));
        assert!(!code.describe().is_empty());
    }
    for v in 0..8 {
        assert_eq!(Mode::from_i32(v).map(|m| m as i32), Some(v));
    }
    assert_eq!(Transition::from_i32(1), Some(Transition::Direct));
}

#[test]
fn events_print_one_line_each() {
    let e =
        ControllerEvent::GuardWaiting { time: 3.0, mode: Mode::Compensate, what: "compensator not converged".into() };
    let s = e.to_string();
    assert!(s.contains("compensate") && !s.contains('\n'));
}

/// Synthetic measurements: a rotating current and voltage of the given amplitudes.
fn rotating_inputs(k: usize, i_amp: f64, v_amp: f64) -> ControllerInputs {
    let a = 0.02 * k as f64;
    let (b, c) = (a - 2.0 * PI / 3.0, a + 2.0 * PI / 3.0);
    ControllerInputs {
        i_a: i_amp * a.cos(),
        i_b: i_amp * b.cos(),
        i_c: i_amp * c.cos(),
        v_a: v_amp * a.sin(),
        v_b: v_amp * b.sin(),
        v_c: v_amp * c.sin(),
        i_dc: i_amp.abs(),
        speed_ref: 300.0,
        enable: true,
    }
}

#[test]
fn a_non_finite_computed_output_latches_fault_4_with_finite_safe_outputs() {
    let mut c = Controller::new(ControllerParams::default(), 0.0).unwrap();
    let (mut t, mut ev) = (0.0, Vec::new());
    // past the zero-current calibration (t_calibrate), into the align proper
    let k0 = (c.params.t_calibrate / c.params.ts) as usize + 100;
    for k in 0..k0 {
        step(&mut c, &mut t, &rotating_inputs(k, 3.0, 200.0), &mut ev);
    }
    assert_eq!(c.outputs().mode, Mode::Align);
    // A PLL gain that overflows (what pll_damping = 1.797e308 did before it had a range).
    c.params.pll_damping = f64::MAX;
    c.derived = Derived::new(&c.params).unwrap();
    ev.clear();
    for k in k0..k0 + 10 {
        step(&mut c, &mut t, &rotating_inputs(k, 3.0, 200.0), &mut ev);
        let o = c.outputs();
        assert_eq!(o.first_non_finite(), None, "sample {k}: {o:?}");
    }
    let o = c.outputs();
    assert_eq!((o.mode, o.fault), (Mode::Fault, FaultCode::NonFinite));
    assert_eq!((o.m_a, o.m_b, o.m_c, o.iq_ref), (0.0, 0.0, 0.0, 0.0));
    let faults: Vec<_> = ev.iter().filter(|e| matches!(e, ControllerEvent::Fault { .. })).collect();
    assert_eq!(faults.len(), 1, "{ev:?}");
    assert!(
        matches!(faults[0], ControllerEvent::Fault { code: FaultCode::NonFinite, detail, .. } if detail.contains("not finite")),
        "{faults:?}"
    );
}

#[test]
fn out_of_range_measurements_are_invalid_inputs_not_a_panic() {
    for (name, value) in [("v_a", 1e308), ("v_a", -1e308), ("v_b", 1.797e308), ("i_dc", 2e4), ("speed_ref", -1e300)] {
        let mut c = Controller::new(ControllerParams::default(), 0.0).unwrap();
        let (mut t, mut ev) = (0.0, Vec::new());
        for k in 0..50 {
            step(&mut c, &mut t, &rotating_inputs(k, 3.0, 200.0), &mut ev);
        }
        let mut inp = rotating_inputs(50, 3.0, 200.0);
        match name {
            "v_a" => inp.v_a = value,
            "v_b" => inp.v_b = value,
            "i_dc" => inp.i_dc = value,
            _ => inp.speed_ref = value,
        }
        for _ in 0..3 {
            step(&mut c, &mut t, &inp, &mut ev);
        }
        let o = c.outputs();
        assert_eq!((o.mode, o.fault), (Mode::Fault, FaultCode::InvalidInput), "{name} = {value}");
        assert_eq!(o.first_non_finite(), None, "{name} = {value}: {o:?}");
    }
}

#[test]
fn crossed_or_nan_limits_give_nan_instead_of_a_clamp_panic() {
    let mut pi = Pi::default();
    assert!(pi.update(1.0, 1.0, 1.0, 1e-4, 1.0, -1.0).is_nan());
    assert!(pi.update(1.0, 1.0, 1.0, 1e-4, f64::NAN, 1.0).is_nan());
    assert_eq!(pi.integ, 0.0, "the integrator is left alone");
    pi.preset(1.0, 0.0, 1.0, f64::NAN, f64::NAN);
    assert!(pi.integ.is_nan());
}

#[test]
fn inputs_and_parameters_at_the_edges_of_their_ranges_never_give_non_finite_outputs() {
    let edge = |f: fn(&mut ControllerParams)| {
        let mut p = ControllerParams::default();
        f(&mut p);
        p.validate().unwrap();
        p
    };
    let sets = [
        ControllerParams::default(),
        edge(|p| p.m_target = 0.01),
        edge(|p| p.pll_damping = 100.0),
        edge(|p| p.pll_damping = 0.01),
        edge(|p| {
            p.i_max = 1e5;
            p.i_start = 1e4;
            p.iq_max = 1e4;
            p.i_dc_min = 1e4;
        }),
        edge(|p| {
            p.v_rect_est = 1.0;
            p.l_dc_est = 1e-2;
            p.dc_kp = 99.0;
            p.dc_ki = 1e8;
        }),
        edge(|p| {
            p.psi_f_est = 1e-3;
            p.pll_e_floor = 1e-6;
            p.l_est = 10.0;
            p.r_est = 1e4;
        }),
    ];
    for (n, p) in sets.into_iter().enumerate() {
        for (i_amp, v_amp) in [(9_999.0, 99_999.0), (-9_999.0, -99_999.0), (1e-3, 99_999.0), (9_999.0, 0.0)] {
            let mut c = Controller::new(p.clone(), 0.0).unwrap();
            let (mut t, mut ev) = (0.0, Vec::new());
            for k in 0..2_000 {
                step(&mut c, &mut t, &rotating_inputs(k, i_amp, v_amp), &mut ev);
                let o = c.outputs();
                assert_eq!(o.first_non_finite(), None, "set {n}, amplitudes {i_amp}/{v_amp}, sample {k}: {o:?}");
            }
        }
    }
}

#[test]
fn a_restored_controller_is_validated_like_its_parameters() {
    let mut c = Controller::new(ControllerParams::default(), 0.0).unwrap();
    let (mut t, mut ev) = (0.0, Vec::new());
    for k in 0..100 {
        step(&mut c, &mut t, &rotating_inputs(k, 3.0, 200.0), &mut ev);
    }
    c.validate().unwrap();
    let mut bad = c.clone();
    bad.params.ts = 0.0;
    assert_eq!(bad.validate().unwrap_err().parameter, "Ts");
    let mut bad = c.clone();
    bad.clock = clock::SampleClock::new(0.0, 0.0);
    assert_eq!(bad.validate().unwrap_err().parameter, "state");
    let mut bad = c.clone();
    bad.params.pll_damping = 2.0; // in range, but the derived gains no longer match
    assert!(bad.validate().unwrap_err().message.contains("derived"));
    let mut bad = c.clone();
    bad.omega_f = f64::NAN;
    assert!(bad.validate().unwrap_err().message.contains("omega_f"));
}

#[test]
fn retuning_takes_only_the_tunable_parameters_and_keeps_the_state() {
    let mut a = Controller::new(ControllerParams::default(), 0.0).unwrap();
    let (mut t, mut ev) = (0.0, Vec::new());
    for k in 0..500 {
        step(&mut a, &mut t, &rotating_inputs(k, 3.0, 200.0), &mut ev);
    }
    // the same parameters: nothing changes, bit for bit
    let mut b = a.clone();
    b.retune(ControllerParams::default()).unwrap();
    assert_eq!(a, b);
    // every tunable one may change (each alone, to a valid value), a fixed one may not
    for name in params::TUNABLE {
        let mut p = ControllerParams::default();
        let field = p.numeric().iter().position(|(n, _)| *n == name).unwrap();
        let r = params::RANGES[field];
        let v = p.numeric()[field].1;
        let new = if v == 0.0 {
            (0.01 * r.max).min(1.0)
        } else if v * 1.1 <= r.max {
            v * 1.1
        } else {
            v * 0.9
        };
        assert_ne!(new, v, "{name}");
        set_numeric(&mut p, name, new);
        let mut c = a.clone();
        c.retune(p.clone()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(c.params(), &p, "{name}");
        c.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    let p = ControllerParams { t_align: 0.6, ..ControllerParams::default() };
    let mut c = a.clone();
    let e = c.retune(p).unwrap_err();
    assert_eq!(e.parameter, "t_align");
    assert!(e.message.contains("fixed during a run"), "{e}");
    assert_eq!(c, a, "a refused retuning changes nothing");
    let p = ControllerParams { estimator: true, ..ControllerParams::default() };
    assert_eq!(a.clone().retune(p).unwrap_err().parameter, "estimator");
    // a cross-check still holds: i_max above i_start
    let p = ControllerParams { i_max: 5.0, ..ControllerParams::default() };
    assert_eq!(a.clone().retune(p).unwrap_err().parameter, "i_start");
}

/// Sets the numeric parameter `name` (a test helper over the tunable fields).
fn set_numeric(p: &mut ControllerParams, name: &str, v: f64) {
    let field = match name {
        "observer_bandwidth" => &mut p.observer_bandwidth,
        "pll_bandwidth" => &mut p.pll_bandwidth,
        "pll_damping" => &mut p.pll_damping,
        "pll_bandwidth_sensorless" => &mut p.pll_bandwidth_sensorless,
        "speed_filter_bandwidth" => &mut p.speed_filter_bandwidth,
        "speed_filter_bandwidth_sensorless" => &mut p.speed_filter_bandwidth_sensorless,
        "pll_bandwidth_noisy" => &mut p.pll_bandwidth_noisy,
        "speed_filter_bandwidth_noisy" => &mut p.speed_filter_bandwidth_noisy,
        "current_kp" => &mut p.current_kp,
        "current_ki" => &mut p.current_ki,
        "dc_kp" => &mut p.dc_kp,
        "dc_ki" => &mut p.dc_ki,
        "speed_kp" => &mut p.speed_kp,
        "speed_ki" => &mut p.speed_ki,
        "iq_max" => &mut p.iq_max,
        "i_max" => &mut p.i_max,
        "speed_ref_min" => &mut p.speed_ref_min,
        "speed_ref_max" => &mut p.speed_ref_max,
        "speed_ref_rate" => &mut p.speed_ref_rate,
        "po_step" => &mut p.po_step,
        "po_step_min" => &mut p.po_step_min,
        "po_step_max" => &mut p.po_step_max,
        other => panic!("not a tunable parameter: {other}"),
    };
    *field = v;
}
