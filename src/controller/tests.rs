//! Controller-level unit tests on synthetic measurements (no plant).

use super::*;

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
