//! Behaviour tests of the plant: parameter table and validation, analytic steady states,
//! breakaway, diodes, modulation handling, sub-stepping, energy balance, angle wrapping,
//! determinism, serialization and an open-loop drag to synchronous speed.
//!
//! Owns: nothing public. Must not touch: anything outside `src/plant/`.

use super::model::{substeps, wrap_angle};
use super::*;
use std::f64::consts::{PI, TAU};

/// v_rect = 1.35 V_grid.
fn v_rect(p: &PlantParams) -> f64 {
    1.35 * p.v_grid
}

/// Phase modulation indices of a vector of magnitude `mag` at angle `phi` (balanced set).
fn m_abc(mag: f64, phi: f64) -> (f64, f64, f64) {
    (mag * phi.cos(), mag * (phi - TAU / 3.0).cos(), mag * (phi + TAU / 3.0).cos())
}

fn inputs_at(mag: f64, phi: f64, duty_dc: f64, load_torque: f64) -> PlantInputs {
    let (m_a, m_b, m_c) = m_abc(mag, phi);
    PlantInputs { m_a, m_b, m_c, duty_dc, load_torque }
}

fn params_with(cable_model: CableModel) -> PlantParams {
    PlantParams { cable_model, ..PlantParams::default() }
}

/// Run `duration` with fixed inputs in communication steps `h`.
fn run_fixed(plant: &mut Plant, inputs: &PlantInputs, h: f64, duration: f64) {
    let steps = (duration / h).round() as usize;
    for _ in 0..steps {
        plant.step(inputs, h);
    }
}

fn rel_close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

/// Bit patterns of every output, for exact comparisons.
fn bits(o: &PlantOutputs) -> [u64; 14] {
    [
        o.i_a.to_bits(),
        o.i_b.to_bits(),
        o.i_c.to_bits(),
        o.v_a.to_bits(),
        o.v_b.to_bits(),
        o.v_c.to_bits(),
        o.i_dc.to_bits(),
        o.theta_e.to_bits(),
        o.speed.to_bits(),
        o.torque.to_bits(),
        o.i_d.to_bits(),
        o.i_q.to_bits(),
        o.v_dc.to_bits(),
        u64::from(o.m_limited),
    ]
}

/// Open-loop drag scenario: |m| = 0.8, electrical frequency ramping 0 → 10 Hz over 1 s, then
/// held; duty 0.2. Calls `each` after every communication step with (t, plant, inputs).
fn drag_run(
    plant: &mut Plant,
    h: f64,
    duration: f64,
    load_torque: f64,
    mut each: impl FnMut(f64, &Plant, &PlantInputs),
) {
    const F_END: f64 = 10.0; // Hz electrical
    const T_RAMP: f64 = 1.0; // s
    let steps = (duration / h).round() as usize;
    let mut phi = 0.0;
    for k in 0..steps {
        let t = k as f64 * h;
        let t_mid = t + 0.5 * h;
        let f = F_END * (t_mid / T_RAMP).min(1.0);
        let inputs = inputs_at(0.8, phi, 0.2, load_torque);
        plant.step(&inputs, h);
        phi += TAU * f * h;
        each(t + h, plant, &inputs);
    }
}

#[test]
fn defaults_equal_design_table() {
    let p = PlantParams::default();
    assert_eq!(p.r_s, 2.16);
    assert_eq!(p.l_s, 4.56e-3);
    assert_eq!(p.r_c, 11.76);
    assert_eq!(p.l_c, 9.7e-3);
    assert_eq!(p.c_c, 111e-9);
    assert_eq!(p.pole_pairs, 6);
    assert_eq!(p.v_grid, 480.0);
    assert_eq!(p.f_grid, 60.0);
    assert_eq!(p.l_dc, 10e-3);
    assert_eq!(p.c_o, 50e-6);
    assert_eq!(p.psi_f, 0.7);
    assert_eq!(p.j, 0.08);
    assert_eq!(p.b, 0.005);
    assert_eq!(p.k_pump, 0.011);
    assert_eq!(p.t_break, 2.2);
    assert_eq!(p.r_dc, 0.1);
    assert_eq!(p.theta0, 0.3);
    assert_eq!(p.cable_model, CableModel::Series);
    // h_max is an upper bound on the internal step (docs/design.md §3 as redefined by the speed
    // issue): 1e-4 s gives one exponential-RK4 step per 100 µs communication step for the
    // series cable; the π cable's own bound, 1.07e-4 s, leaves it one step too.
    assert_eq!(p.h_max, 1e-4);
    assert_eq!(Plant::new(p.clone()).unwrap().internal_steps(1e-4), 1);
    let pi = params_with(CableModel::Pi);
    assert!((pi.internal_step_bound() - 1e-4).abs() < 1e-12, "{}", pi.internal_step_bound());
    let mut coarse_pi = params_with(CableModel::Pi);
    coarse_pi.h_max = 1e-3;
    assert!((coarse_pi.internal_step_bound() - 1.07e-4).abs() < 0.01e-4, "{}", coarse_pi.internal_step_bound());
    assert_eq!(Plant::new(pi).unwrap().internal_steps(1e-4), 1);
    assert_eq!(p.validate(), Ok(()));
    assert_eq!(params_with(CableModel::Pi).validate(), Ok(()));
}

#[test]
fn cable_model_codes_round_trip() {
    assert_eq!(CableModel::from_code(0), Some(CableModel::Series));
    assert_eq!(CableModel::from_code(1), Some(CableModel::Pi));
    assert_eq!(CableModel::from_code(2), None);
    assert_eq!(CableModel::from_code(-1), None);
    assert_eq!(CableModel::Series.code(), 0);
    assert_eq!(CableModel::Pi.code(), 1);
    let msg = PlantError::UnknownCableModel { code: 2 }.to_string();
    assert!(msg.starts_with("cable_model = 2"), "{msg}");
}

#[test]
fn validate_refuses_each_bad_parameter_with_a_message_naming_it() {
    type Edit = fn(&mut PlantParams);
    let cases: Vec<(&str, Edit)> = vec![
        // non-finite
        ("R_s", |p| p.r_s = f64::NAN),
        ("L_s", |p| p.l_s = f64::INFINITY),
        ("R_c", |p| p.r_c = f64::NAN),
        ("L_c", |p| p.l_c = f64::NAN),
        ("C_c", |p| p.c_c = f64::NAN),
        ("V_grid", |p| p.v_grid = f64::NAN),
        ("f_grid", |p| p.f_grid = f64::NEG_INFINITY),
        ("L_dc", |p| p.l_dc = f64::NAN),
        ("C_o", |p| p.c_o = f64::NAN),
        ("psi_f", |p| p.psi_f = f64::NAN),
        ("J", |p| p.j = f64::NAN),
        ("B", |p| p.b = f64::NAN),
        ("k_pump", |p| p.k_pump = f64::INFINITY),
        ("T_break", |p| p.t_break = f64::NAN),
        ("R_dc", |p| p.r_dc = f64::NAN),
        ("theta0", |p| p.theta0 = f64::NAN),
        ("h_max", |p| p.h_max = f64::NAN),
        // negative where >= 0 is required
        ("R_s", |p| p.r_s = -1.0),
        ("R_c", |p| p.r_c = -0.1),
        ("R_dc", |p| p.r_dc = -0.1),
        ("B", |p| p.b = -1e-3),
        ("k_pump", |p| p.k_pump = -1e-3),
        ("T_break", |p| p.t_break = -2.2),
        ("C_c", |p| p.c_c = -1e-9),
        // zero or negative where > 0 is required
        ("L_s", |p| p.l_s = 0.0),
        ("L_c", |p| p.l_c = 0.0),
        ("L_dc", |p| p.l_dc = -1e-3),
        ("C_o", |p| p.c_o = 0.0),
        ("psi_f", |p| p.psi_f = 0.0),
        ("J", |p| p.j = 0.0),
        ("V_grid", |p| p.v_grid = 0.0),
        ("f_grid", |p| p.f_grid = 0.0),
        ("h_max", |p| p.h_max = 0.0),
        // structural
        ("pole_pairs", |p| p.pole_pairs = 0),
        ("h_max", |p| p.h_max = 2e-3),
        ("C_c", |p| {
            p.cable_model = CableModel::Pi;
            p.c_c = 0.0;
        }),
        // below the smallest h_max (a step's work would be unbounded)
        ("h_max", |p| p.h_max = 5e-324),
        ("h_max", |p| p.h_max = 0.99e-7),
        // outside the declared ranges
        ("psi_f", |p| p.psi_f = 1e308),
        ("psi_f", |p| p.psi_f = 1e-5),
        ("R_s", |p| p.r_s = 1e4),
        ("L_s", |p| p.l_s = 1e-9),
        ("L_c", |p| p.l_c = 100.0),
        ("C_c", |p| p.c_c = 1.0),
        ("V_grid", |p| p.v_grid = 1e6),
        ("f_grid", |p| p.f_grid = 1e-3),
        ("L_dc", |p| p.l_dc = 1e-9),
        ("C_o", |p| p.c_o = 10.0),
        ("J", |p| p.j = 1e-9),
        ("B", |p| p.b = 1e6),
        ("k_pump", |p| p.k_pump = 1e4),
        ("T_break", |p| p.t_break = 1e6),
        ("R_dc", |p| p.r_dc = 1e4),
        ("theta0", |p| p.theta0 = 1e300),
        ("pole_pairs", |p| p.pole_pairs = 1000),
    ];
    for (name, edit) in cases {
        let mut p = PlantParams::default();
        edit(&mut p);
        let err = p.validate().expect_err(name);
        let msg = err.to_string();
        assert!(msg.starts_with(&format!("{name} = ")), "message for {name} does not name it: {msg}");
        assert!(msg.contains("; set "), "message gives no advice: {msg}");
        assert_eq!(Plant::new(p).expect_err(name).to_string(), msg);
    }
    // The example message of the brief.
    let p = PlantParams { j: 0.0, ..PlantParams::default() };
    assert_eq!(
        p.validate().unwrap_err().to_string(),
        "J = 0 kg·m²: the rotor inertia must be > 0; set J to the motor+pump inertia \
         (0.08 kg·m² by default)"
    );
    // Boundary values that are fine.
    let ok: Vec<Edit> = vec![
        |p| p.r_s = 0.0,
        |p| p.r_c = 0.0,
        |p| p.r_dc = 0.0,
        |p| p.b = 0.0,
        |p| p.k_pump = 0.0,
        |p| p.t_break = 0.0,
        |p| p.c_c = 0.0,
        |p| p.h_max = 1e-3,
        // longer than a period of the π cable's motor-end resonance: the plant goes below it
        |p| {
            p.cable_model = CableModel::Pi;
            p.h_max = 1e-3;
        },
        |p| p.theta0 = -10.0,
        |p| p.h_max = H_MAX_MIN,
        |p| p.pole_pairs = 100,
        |p| p.psi_f = 100.0,
    ];
    for edit in ok {
        let mut p = PlantParams::default();
        edit(&mut p);
        assert_eq!(p.validate(), Ok(()), "{p:?}");
    }
}

#[test]
fn new_plant_is_at_rest_at_theta0() {
    for model in [CableModel::Series, CableModel::Pi] {
        let plant = Plant::new(params_with(model)).unwrap();
        let o = plant.outputs();
        assert_eq!(o.theta_e, 0.3);
        for x in [o.i_a, o.i_b, o.i_c, o.v_a, o.v_b, o.v_c, o.i_dc, o.speed, o.torque, o.i_d, o.i_q, o.v_dc] {
            assert_eq!(x, 0.0);
        }
        assert!(!o.m_limited);
        assert_eq!(plant.limit_count(), 0);
        assert_eq!(plant.params(), &params_with(model));
    }
}

/// Locked-rotor DC steady state (ω_m = 0, so e = 0; all capacitor currents 0):
/// i_s = i_m = i_w = m i_dc; series: v = (R_c + R_s) i_s; π: v_m = R_s i_m, v = v_m + R_c i_s,
/// so both give v = (R_c + R_s) m i_dc and v_inv = 1.5 m·v = 1.5 |m|² (R_c + R_s) i_dc.
/// DC link at rest: duty v_rect = v_inv + R_dc i_dc, hence
/// i_dc = duty v_rect / (R_dc + 1.5 |m|² (R_c + R_s)) for either cable model.
fn check_locked_steady_state(model: CableModel, m_angle: f64, t_break: f64) {
    let params = PlantParams { cable_model: model, t_break, ..PlantParams::default() };
    let (mag, duty) = (0.8, 0.1);
    let r = params.r_c + params.r_s;
    let i_dc = duty * v_rect(&params) / (params.r_dc + 1.5 * mag * mag * r);
    let (i_alpha, i_beta) = (mag * m_angle.cos() * i_dc, mag * m_angle.sin() * i_dc);
    let i_q = -i_alpha * params.theta0.sin() + i_beta * params.theta0.cos();
    let i_d = i_alpha * params.theta0.cos() + i_beta * params.theta0.sin();
    let mut plant = Plant::new(params.clone()).unwrap();
    run_fixed(&mut plant, &inputs_at(mag, m_angle, duty, 0.0), 1e-4, 0.5);
    let o = plant.outputs();
    let tol = |a: f64, b: f64| assert!(rel_close(a, b, 1e-6, 1e-9), "{model:?}: {a} vs {b}");
    tol(o.i_dc, i_dc);
    tol(o.i_a, i_alpha);
    tol(o.i_b, -0.5 * i_alpha + 0.75f64.sqrt() * i_beta);
    tol(o.v_a, r * i_alpha);
    tol(o.v_dc, 1.5 * mag * mag * r * i_dc);
    tol(o.i_d, i_d);
    tol(o.i_q, i_q);
    tol(o.torque, 1.5 * 6.0 * 0.7 * i_q);
    assert_eq!(o.speed, 0.0);
    assert_eq!(o.theta_e, params.theta0);
}

#[test]
fn locked_rotor_reaches_analytic_dc_steady_state_series_cable() {
    // m along the d axis: T_e = 0, the rotor stays stuck by itself.
    check_locked_steady_state(CableModel::Series, 0.3, 2.2);
    // m anywhere, rotor held by a large breakaway torque.
    check_locked_steady_state(CableModel::Series, 1.9, 1e4);
}

#[test]
fn locked_rotor_reaches_analytic_dc_steady_state_pi_cable() {
    check_locked_steady_state(CableModel::Pi, 0.3, 2.2);
    check_locked_steady_state(CableModel::Pi, 1.9, 1e4);
}

#[test]
fn breakaway_rotor_stays_put_below_t_break_and_moves_above() {
    for model in [CableModel::Series, CableModel::Pi] {
        let params = params_with(model);
        let q_axis = params.theta0 + 0.5 * PI;
        let k_i = 0.8 * v_rect(&params) / (params.r_dc + 1.5 * 0.64 * (params.r_c + params.r_s));
        // i_q = 0.25 A → T_e = 1.575 N·m < T_break = 2.2 N·m: stuck, bit for bit.
        let mut plant = Plant::new(params.clone()).unwrap();
        let below = inputs_at(0.8, q_axis, 0.25 / k_i, 0.0);
        let mut max_torque: f64 = 0.0;
        for _ in 0..5000 {
            plant.step(&below, 1e-4);
            let o = plant.outputs();
            max_torque = max_torque.max(o.torque.abs());
            assert_eq!(o.speed, 0.0, "{model:?}");
            assert_eq!(o.theta_e, params.theta0, "{model:?}");
        }
        assert!(max_torque > 1.5 && max_torque < params.t_break, "{max_torque}");
        // i_q = 1 A → T_e = 6.3 N·m > T_break: it turns forward.
        let mut plant = Plant::new(params.clone()).unwrap();
        run_fixed(&mut plant, &inputs_at(0.8, q_axis, 1.0 / k_i, 0.0), 1e-4, 0.1);
        let o = plant.outputs();
        assert!(o.speed > 0.1, "{model:?}: {o:?}");
        assert!(o.theta_e > params.theta0, "{model:?}");
        // T_e = 0 (m on the d axis): load_torque 2 N·m ≤ T_break holds, 3 N·m turns it backward.
        let mut plant = Plant::new(params.clone()).unwrap();
        run_fixed(&mut plant, &inputs_at(0.8, 0.3, 0.1, 2.0), 1e-4, 0.2);
        assert_eq!(plant.outputs().speed, 0.0, "{model:?}");
        let mut plant = Plant::new(params.clone()).unwrap();
        run_fixed(&mut plant, &inputs_at(0.0, 0.0, 0.0, 3.0), 1e-4, 0.2);
        assert!(plant.outputs().speed < -0.1, "{model:?}");
    }
}

#[test]
fn spinning_rotor_coasts_down_and_sticks_at_zero_speed() {
    let mut plant = Plant::new(PlantParams::default()).unwrap();
    plant.state.omega_m = 5.0;
    let mut stuck_at = None;
    for k in 0..10_000 {
        plant.step(&PlantInputs::default(), 1e-4);
        let speed = plant.outputs().speed;
        assert!(speed >= 0.0, "speed reversed: {speed}");
        if speed == 0.0 && stuck_at.is_none() {
            stuck_at = Some(k);
        }
        if stuck_at.is_some() {
            assert_eq!(speed, 0.0, "rotor left standstill without torque");
        }
    }
    // J ω / (T_break + ...) ≈ 0.08·5/2.2 ≈ 0.18 s
    let k = stuck_at.expect("rotor never stopped");
    assert!((1000..2000).contains(&k), "stopped after {k} steps");
}

#[test]
fn i_dc_never_negative_under_negative_duty() {
    for model in [CableModel::Series, CableModel::Pi] {
        let mut plant = Plant::new(params_with(model)).unwrap();
        let h = plant.params().h_max;
        run_fixed(&mut plant, &inputs_at(0.8, 1.0, 0.5, 0.0), 1e-4, 0.05);
        assert!(plant.outputs().i_dc > 10.0);
        let reverse = inputs_at(0.8, 1.0, -1.0, 0.0);
        let mut reached_zero = false;
        for _ in 0..20_000 {
            plant.step(&reverse, h);
            let i_dc = plant.outputs().i_dc;
            assert!(i_dc >= 0.0, "{model:?}: i_dc = {i_dc}");
            reached_zero |= i_dc == 0.0;
            if reached_zero {
                assert_eq!(i_dc, 0.0, "{model:?}: diodes let current back in");
            }
        }
        assert!(reached_zero, "{model:?}");
        // duty below −1 is clamped: same as −1.
        let mut a = plant.clone();
        let mut b = plant.clone();
        a.step(&inputs_at(0.8, 1.0, -7.0, 0.0), 1e-3);
        b.step(&inputs_at(0.8, 1.0, -1.0, 0.0), 1e-3);
        assert_eq!(a, b);
    }
}

#[test]
fn common_mode_of_the_modulation_is_removed() {
    let mut base = Plant::new(PlantParams::default()).unwrap();
    run_fixed(&mut base, &inputs_at(0.8, 1.0, 0.3, 0.0), 1e-4, 0.01);
    let plain = inputs_at(0.6, 2.0, 0.3, 0.0);
    let shifted = PlantInputs { m_a: plain.m_a + 0.7, m_b: plain.m_b + 0.7, m_c: plain.m_c + 0.7, ..plain };
    let (mut a, mut b) = (base.clone(), base.clone());
    a.step(&plain, 1e-4);
    b.step(&shifted, 1e-4);
    let (oa, ob) = (a.outputs(), b.outputs());
    assert!(!ob.m_limited);
    for (x, y) in bits(&oa).iter().zip(bits(&ob).iter()) {
        assert!(rel_close(f64::from_bits(*x), f64::from_bits(*y), 1e-12, 1e-12));
    }
}

#[test]
fn modulation_above_one_is_limited_and_flagged() {
    let mut base = Plant::new(PlantParams::default()).unwrap();
    run_fixed(&mut base, &inputs_at(0.8, 0.0, 0.3, 0.0), 1e-4, 0.01);
    // (2, −1, −1) is m_α = 2 (plus a common mode to remove); limited to m_α = 1.
    let over = PlantInputs { m_a: 2.5, m_b: -0.5, m_c: -0.5, duty_dc: 0.3, load_torque: 0.0 };
    let unit = PlantInputs { m_a: 1.0, m_b: -0.5, m_c: -0.5, ..over };
    let (mut a, mut b) = (base.clone(), base.clone());
    a.step(&over, 1e-4);
    b.step(&unit, 1e-4);
    let (oa, ob) = (a.outputs(), b.outputs());
    assert!(oa.m_limited);
    assert!(!ob.m_limited, "|m| = 1 exactly is not limited");
    assert_eq!(a.limit_count(), 1);
    assert_eq!(b.limit_count(), 0);
    assert!(rel_close(oa.i_dc, ob.i_dc, 1e-12, 0.0));
    assert!(rel_close(oa.v_dc, ob.v_dc, 1e-12, 0.0));
    // v_dc = 1.5 (m_α v_α + m_β v_β) with the limited m = (1, 0).
    assert!(rel_close(oa.v_dc, 1.5 * oa.v_a, 1e-12, 0.0));
    // The flag is per step, the count accumulates.
    a.step(&unit, 1e-4);
    assert!(!a.outputs().m_limited);
    a.step(&over, 1e-4);
    a.step(&over, 1e-4);
    assert_eq!(a.limit_count(), 3);
}

#[test]
fn step_uses_ceil_h_over_h_max_equal_internal_steps() {
    let mut base = Plant::new(PlantParams::default()).unwrap();
    drag_run(&mut base, 1e-4, 0.3, 0.0, |_, _, _| {});
    let inputs = inputs_at(0.8, 1.0, 0.2, 0.5);
    let same = |a: &Plant, b: &Plant| {
        let (oa, ob) = (a.outputs(), b.outputs());
        bits(&oa)
            .iter()
            .zip(bits(&ob).iter())
            .all(|(x, y)| rel_close(f64::from_bits(*x), f64::from_bits(*y), 1e-12, 1e-12))
    };
    let base = Plant::new(PlantParams { h_max: 5e-5, ..base.params().clone() }).unwrap();
    // One step(1e-4) = 2 internal steps of h_max = 5e-5 = two step(5e-5).
    let (mut a, mut b) = (base.clone(), base.clone());
    a.step(&inputs, 1e-4);
    for _ in 0..2 {
        b.step(&inputs, 5e-5);
    }
    assert!(same(&a, &b), "{:?}\n{:?}", a.outputs(), b.outputs());
    // 1.2e-4 is not a multiple of 5e-5: ceil(2.4) = 3 steps of 4e-5, not 2 of 6e-5.
    assert_eq!(substeps(1.2e-4, 5e-5), 3);
    let (mut a, mut b) = (base.clone(), base.clone());
    a.step(&inputs, 1.2e-4);
    for _ in 0..3 {
        b.step(&inputs, 4e-5);
    }
    assert!(same(&a, &b));
    // Exact multiples that floating point rounds up (1e-4 / 1e-6 = 100.00000000000001) still
    // give 100 steps, not 101.
    let fine = PlantParams { h_max: 1e-6, ..PlantParams::default() };
    let mut base = Plant::new(fine).unwrap();
    run_fixed(&mut base, &inputs, 1e-4, 0.02);
    assert_eq!(substeps(1e-4, 1e-6), 100);
    let (mut a, mut b) = (base.clone(), base.clone());
    a.step(&inputs, 1e-4);
    for _ in 0..100 {
        b.step(&inputs, 1e-6);
    }
    assert!(same(&a, &b));
    // The count itself, across the range of step sizes.
    for (h, h_max, n) in [
        (5e-6, 5e-6, 1),
        (1e-7, 5e-6, 1),
        (5.000001e-6, 5e-6, 2),
        (1e-4, 5e-6, 20),
        (1e-4, 5e-5, 2),
        (1.0000001e-4, 5e-6, 21),
        (3e-4, 5e-6, 60),
        (0.01, 5e-6, 2000),
        (1.0, 5e-6, 200_000),
        (49.0 * 5e-6, 5e-6, 49),
        (31.0 * 1e-6, 1e-6, 31),
    ] {
        assert_eq!(substeps(h, h_max), n, "h = {h}, h_max = {h_max}");
        assert!(h / n as f64 <= h_max * (1.0 + 1e-9));
    }
    // Very short and very long steps work.
    let mut p = base.clone();
    p.step(&inputs, 1e-7);
    p.step(&inputs, 1.0);
    assert!(p.outputs().speed.is_finite());
}

/// An output by name, for trace comparisons.
type Signal = (&'static str, fn(&PlantOutputs) -> f64);

/// Max |a − b| over a trace pair, relative to the range of `b`, per output.
fn trace_error(a: &[PlantOutputs], b: &[PlantOutputs]) -> [(&'static str, f64); 12] {
    let pick: [Signal; 12] = [
        ("i_a", |o| o.i_a),
        ("i_b", |o| o.i_b),
        ("v_a", |o| o.v_a),
        ("v_b", |o| o.v_b),
        ("i_dc", |o| o.i_dc),
        ("theta_e", |o| o.theta_e),
        ("speed", |o| o.speed),
        ("torque", |o| o.torque),
        ("i_d", |o| o.i_d),
        ("i_q", |o| o.i_q),
        ("v_dc", |o| o.v_dc),
        ("v_c", |o| o.v_c),
    ];
    pick.map(|(name, f)| {
        let (lo, hi) = b.iter().map(f).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x), h.max(x)));
        let err = a
            .iter()
            .zip(b)
            .map(|(x, y)| {
                let d = f(x) - f(y);
                if name == "theta_e" { wrap_angle(d).abs() } else { d.abs() }
            })
            .fold(0.0, f64::max);
        (name, err / (hi - lo).max(1e-300))
    })
}

/// The exponential RK4 at the default h_max against the same plant at h_max = 1e-6 (100×
/// finer): the open-loop drag with a breakaway, a load step
/// and the diode clamp agrees to 1e-5 of each signal's range (the accuracy contract), for
/// both cables (measured: ≤ 5.1e-6, in i_dc, with one 100 µs step for either cable).
#[test]
fn default_internal_step_agrees_with_a_much_finer_one() {
    for model in [CableModel::Series, CableModel::Pi] {
        let trace = |h_max: f64| {
            let mut plant = Plant::new(PlantParams { h_max, ..params_with(model) }).unwrap();
            let mut out = Vec::new();
            let steps = 6000;
            let mut phi = 0.3 + 1.0;
            for k in 0..steps {
                let t = k as f64 * 1e-4;
                let duty = if (0.4..0.41).contains(&t) { -0.5 } else { 0.25 };
                let load = if t >= 0.3 { 3.0 } else { 0.0 };
                plant.step(&inputs_at(0.8, phi, duty, load), 1e-4);
                phi += TAU * 10.0 * t * 1e-4;
                out.push(plant.outputs());
            }
            out
        };
        let (coarse, fine) = (trace(PlantParams::default().h_max), trace(1e-6));
        assert!(fine.iter().any(|o| o.i_dc == 0.0), "{model:?}: the run must clamp i_dc");
        for (name, rel) in trace_error(&coarse, &fine) {
            println!("{model:?} {name}: {rel:.2e} of range");
            assert!(rel < 1e-5, "{model:?} {name}: {rel:.3e} of range");
        }
    }
}

/// J dω/dt = −(k ω² + B ω + T_break) for ω > 0 stops at
/// t = 2J/√D [atan((2kω₀ + B)/√D) − atan(B/√D)], D = 4 k T_break − B².
fn coast_down_time(p: &PlantParams, omega0: f64) -> f64 {
    let (k, b, t_b, j) = (p.k_pump, p.b, p.t_break, p.j);
    let d = (4.0 * k * t_b - b * b).sqrt();
    2.0 * j / d * (((2.0 * k * omega0 + b) / d).atan() - (b / d).atan())
}

#[test]
fn a_spinning_rotor_without_drive_stops_at_the_analytic_time_and_stays_exactly_at_rest() {
    for model in [CableModel::Series, CableModel::Pi] {
        // a negligible magnet flux: the back-EMF's currents would add a braking torque of ~1e-7
        let params = PlantParams { psi_f: 1e-4, ..params_with(model) };
        for omega0 in [5.0f64, -30.0] {
            let t_stop = coast_down_time(&params, omega0.abs());
            let mut plant = Plant::new(params.clone()).unwrap();
            plant.state.omega_m = omega0;
            let h = 1e-4;
            let mut stopped_at = None;
            let mut theta_at_stop = 0.0;
            for k in 1..=((t_stop + 0.5) / h) as usize {
                plant.step(&PlantInputs::default(), h);
                let o = plant.outputs();
                assert!(o.speed * omega0 >= 0.0, "{model:?}: speed reversed: {}", o.speed);
                match stopped_at {
                    None if o.speed == 0.0 => {
                        stopped_at = Some(k as f64 * h);
                        theta_at_stop = o.theta_e;
                    }
                    Some(_) => {
                        assert_eq!(o.speed, 0.0, "{model:?}: the rotor left standstill");
                        assert_eq!(o.theta_e, theta_at_stop, "{model:?}: the rotor crept");
                    }
                    None => {}
                }
            }
            let t = stopped_at.expect("the rotor never stopped");
            // it stops within the communication step that contains the analytic instant
            assert!(t >= t_stop && t - t_stop < h, "{model:?}: stopped at {t} s, analytic {t_stop} s");
        }
    }
}

/// Settle a locked rotor under a fixed q-axis current (T_e ≈ 3 N·m), held by a load torque
/// equal to it; returns the plant and the settled T_e.
fn settled_under_torque(model: CableModel) -> (Plant, PlantInputs, f64) {
    let params = params_with(model);
    let k_i = 0.8 * v_rect(&params) / (params.r_dc + 1.5 * 0.64 * (params.r_c + params.r_s));
    let i_q = 3.0 / (1.5 * 6.0 * 0.7);
    let mut inputs = inputs_at(0.8, params.theta0 + 0.5 * PI, i_q / k_i, 3.0);
    let mut plant = Plant::new(params).unwrap();
    run_fixed(&mut plant, &inputs, 1e-4, 0.3);
    let t_e = plant.outputs().torque;
    assert_eq!(plant.outputs().speed, 0.0);
    assert!((t_e - 3.0).abs() < 0.1, "{t_e}");
    inputs.load_torque = t_e;
    (plant, inputs, t_e)
}

#[test]
fn the_rotor_breaks_away_only_when_the_net_torque_exceeds_t_break_in_its_direction() {
    for model in [CableModel::Series, CableModel::Pi] {
        let t_b = params_with(model).t_break;
        let (base, inputs, t_e) = settled_under_torque(model);
        let theta = base.outputs().theta_e;
        // (load torque, expected direction): net = T_e − load just inside / outside ±T_break
        for (net, direction) in [
            (t_b * (1.0 - 1e-6), 0.0),
            (-t_b * (1.0 - 1e-6), 0.0),
            (t_b * (1.0 + 1e-6), 1.0),
            (-t_b * (1.0 + 1e-6), -1.0),
        ] {
            let mut plant = base.clone();
            let u = PlantInputs { load_torque: t_e - net, ..inputs };
            for _ in 0..1000 {
                plant.step(&u, 1e-4);
                let o = plant.outputs();
                if direction == 0.0 {
                    assert_eq!((o.speed, o.theta_e), (0.0, theta), "{model:?}: net {net} moved the rotor");
                }
            }
            let o = plant.outputs();
            if direction != 0.0 {
                assert!(o.speed * direction > 0.0, "{model:?}: net {net}: speed {}", o.speed);
                assert!(wrap_angle(o.theta_e - theta) * direction > 0.0, "{model:?}: net {net}");
            }
        }
    }
}

#[test]
fn a_rotor_held_by_a_large_t_break_breaks_away_at_the_next_step_once_it_is_lowered() {
    for model in [CableModel::Series, CableModel::Pi] {
        let params = PlantParams { t_break: 200.0, ..params_with(model) };
        let q_axis = params.theta0 + 0.5 * PI;
        let mut plant = Plant::new(params.clone()).unwrap();
        // m on the q axis: T_e builds up to tens of N·m, far below T_break = 200 N·m
        let drive = inputs_at(0.8, q_axis, 0.2, 0.0);
        for _ in 0..2000 {
            plant.step(&drive, 1e-4);
            assert_eq!((plant.outputs().speed, plant.outputs().theta_e), (0.0, params.theta0), "{model:?}");
        }
        let t_e = plant.outputs().torque;
        assert!(t_e > 20.0, "{model:?}: T_e {t_e}");
        // refused: the plant is unchanged
        let before = plant.clone();
        assert!(plant.set_breakaway_torque(-1.0).unwrap_err().to_string().starts_with("T_break"));
        assert_eq!(plant, before);
        // lowered below |T_e − load_torque|: the state is kept, and the next step breaks away
        plant.set_breakaway_torque(0.5 * t_e).unwrap();
        assert_eq!((plant.params().t_break, &plant.state), (0.5 * t_e, &before.state));
        plant.step(&drive, 1e-4);
        assert!(plant.outputs().speed > 0.0, "{model:?}: {:?}", plant.outputs());
        // the same as a plant built with that T_break from the same state
        let mut fresh = Plant::new(PlantParams { t_break: 0.5 * t_e, ..params.clone() }).unwrap();
        fresh.state = before.state;
        fresh.step(&drive, 1e-4);
        assert_eq!(bits(&fresh.outputs()), bits(&plant.outputs()), "{model:?}");
        assert_eq!(fresh.state, plant.state, "{model:?}");
    }
}

#[test]
fn a_huge_modulation_is_limited_to_the_unit_circle_without_overflow() {
    for model in [CableModel::Series, CableModel::Pi] {
        let mut base = Plant::new(params_with(model)).unwrap();
        run_fixed(&mut base, &inputs_at(0.8, 0.0, 0.3, 0.0), 1e-4, 0.01);
        // (2, −1, −1) k is m_α = 3k/… along the a axis: limited to m = (1, 0).
        let unit = PlantInputs { m_a: 1.0, m_b: -0.5, m_c: -0.5, duty_dc: 0.3, load_torque: 0.0 };
        let mut reference = base.clone();
        run_fixed(&mut reference, &unit, 1e-4, 0.05);
        for k in [2.0, 1.3e154, 1e200, 8e307] {
            let huge = PlantInputs { m_a: 2.0 * k, m_b: -k, m_c: -k, ..unit };
            let mut plant = base.clone();
            run_fixed(&mut plant, &huge, 1e-4, 0.05);
            let (o, r) = (plant.outputs(), reference.outputs());
            assert!(o.m_limited, "{model:?} k = {k}");
            for (x, y) in [(o.i_dc, r.i_dc), (o.v_dc, r.v_dc), (o.i_a, r.i_a), (o.v_a, r.v_a)] {
                assert!(rel_close(x, y, 1e-12, 1e-12), "{model:?} k = {k}: {x} vs {y}");
            }
        }
        // the largest finite magnitudes, any direction: unit magnitude
        for (a, b, c) in [(f64::MAX, -f64::MAX, 0.0), (f64::MAX, f64::MAX, -f64::MAX), (-f64::MAX, 1.0, 5.0)] {
            let (m_alpha, m_beta, limited) = super::model::modulation(a, b, c);
            assert!(limited);
            assert!((m_alpha.hypot(m_beta) - 1.0).abs() < 1e-15, "{m_alpha}, {m_beta}");
        }
        assert_eq!(super::model::modulation(0.0, 0.0, 0.0), (0.0, 0.0, false));
    }
}

#[test]
fn a_non_finite_input_is_refused_naming_it_and_leaves_the_plant_unchanged() {
    let mut plant = Plant::new(PlantParams::default()).unwrap();
    run_fixed(&mut plant, &inputs_at(0.8, 1.0, 0.3, 0.0), 1e-4, 0.01);
    let before = plant.clone();
    for (name, edit) in [
        ("m_a", (|u: &mut PlantInputs| u.m_a = f64::NAN) as fn(&mut PlantInputs)),
        ("m_b", |u| u.m_b = f64::INFINITY),
        ("m_c", |u| u.m_c = f64::NEG_INFINITY),
        ("duty_dc", |u| u.duty_dc = f64::NAN),
        ("load_torque", |u| u.load_torque = f64::INFINITY),
    ] {
        let mut u = inputs_at(0.8, 1.0, 0.3, 0.0);
        edit(&mut u);
        let err = plant.try_step(&u, 1e-4).expect_err(name);
        assert!(err.to_string().starts_with(&format!("{name} = ")), "{err}");
        plant.step(&u, 1e-4);
        assert_eq!(plant, before, "{name}");
    }
}

#[test]
fn initial_outputs_that_are_not_finite_are_refused_naming_their_parameters() {
    let o = PlantOutputs { torque: f64::NAN, theta_e: 0.3, ..PlantOutputs::default() };
    let err = super::model::check_initial_outputs(&o).unwrap_err().to_string();
    assert!(err.starts_with("pole_pairs, psi_f, theta0: the initial outputs torque are not finite"), "{err}");
    assert!(err.contains("; set "), "{err}");
    assert_eq!(super::model::check_initial_outputs(&PlantOutputs::default()), Ok(()));
    // psi_f = 1e308 would give torque = inf · 0 = NaN; it is refused as out of range.
    let msg = Plant::new(PlantParams { psi_f: 1e308, ..PlantParams::default() }).unwrap_err().to_string();
    assert!(msg.starts_with("psi_f = "), "{msg}");
    // every bound of the parameter table builds a plant with finite outputs
    for edit in [
        (|p: &mut PlantParams| p.psi_f = 100.0) as fn(&mut PlantParams),
        |p| p.pole_pairs = 100,
        |p| p.theta0 = 1e3,
        |p| p.theta0 = -1e3,
        |p| p.psi_f = 1e-4,
    ] {
        let mut p = PlantParams::default();
        edit(&mut p);
        let plant = Plant::new(p).unwrap();
        assert!(bits(&plant.outputs()).iter().all(|b| f64::from_bits(*b).is_finite()));
    }
}

/// The extreme accepted internal steps are workable: h_max = 1e-3 (series, and π, where the
/// plant goes below it to its own bound) stays stable and close to h_max = 5e-5 over a 1.5 s
/// drag; the smallest,
/// 1e-7, takes a bounded number of internal steps (1000 per 100 µs) and returns.
#[test]
fn the_extreme_accepted_internal_steps_are_workable() {
    for (model, h_max) in [(CableModel::Series, 1e-3), (CableModel::Pi, 1e-3)] {
        let speeds = |h_max: f64| {
            let mut plant = Plant::new(PlantParams { h_max, ..params_with(model) }).unwrap();
            let mut v = Vec::new();
            drag_run(&mut plant, 1e-3, 1.5, 0.0, |_, plant, _| v.push(plant.outputs().speed));
            v
        };
        let (coarse, default) = (speeds(h_max), speeds(5e-5));
        let dev = coarse.iter().zip(&default).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        println!("{model:?}: h_max = {h_max}: max speed deviation {dev:.3e} rpm");
        assert!(coarse.iter().all(|s| s.is_finite()) && dev < 0.5, "{model:?}: {dev} rpm");
    }
    let mut plant = Plant::new(PlantParams { h_max: H_MAX_MIN, ..PlantParams::default() }).unwrap();
    run_fixed(&mut plant, &inputs_at(0.8, 1.0, 0.2, 0.0), 1e-4, 0.01);
    assert!(plant.outputs().i_dc > 0.0);
}

/// Instantaneous (input DC power, losses, pump shaft power) and stored energy, from the state.
fn powers_and_energy(plant: &Plant, inputs: &PlantInputs) -> (f64, f64, f64, f64) {
    let p = plant.params();
    let s = &plant.state;
    let i_s2 = s.i_s_alpha.powi(2) + s.i_s_beta.powi(2);
    let v2 = s.v_alpha.powi(2) + s.v_beta.powi(2);
    let w = s.omega_m;
    let p_in = inputs.duty_dc.clamp(-1.0, 1.0) * v_rect(p) * s.i_dc;
    let (copper, field) = match p.cable_model {
        CableModel::Series => ((p.r_c + p.r_s) * i_s2, p.c_o * v2 + (p.l_c + p.l_s) * i_s2),
        CableModel::Pi => {
            let i_m2 = s.i_m_alpha.powi(2) + s.i_m_beta.powi(2);
            let v_m2 = s.v_m_alpha.powi(2) + s.v_m_beta.powi(2);
            (p.r_c * i_s2 + p.r_s * i_m2, (p.c_o + 0.5 * p.c_c) * v2 + p.l_c * i_s2 + 0.5 * p.c_c * v_m2 + p.l_s * i_m2)
        }
    };
    let p_loss = p.r_dc * s.i_dc.powi(2) + 1.5 * copper + p.b * w * w;
    let p_pump = (p.k_pump * w * w.abs() + p.t_break * w.signum() + inputs.load_torque) * w;
    let p_pump = if w == 0.0 { 0.0 } else { p_pump };
    let stored = 0.5 * p.l_dc * s.i_dc.powi(2) + 1.5 * 0.5 * field + 0.5 * p.j * w * w;
    (p_in, p_loss, p_pump, stored)
}

#[test]
fn energy_balance_over_a_run_within_one_percent() {
    for model in [CableModel::Series, CableModel::Pi] {
        let mut plant = Plant::new(params_with(model)).unwrap();
        let h = plant.params().h_max;
        let (mut e_in, mut e_loss, mut e_pump) = (0.0, 0.0, 0.0);
        let (_, _, _, w0) = powers_and_energy(&plant, &PlantInputs::default());
        let mut prev: Option<(f64, f64, f64)> = None;
        drag_run(&mut plant, h, 0.6, 0.5, |_, plant, inputs| {
            // Powers at the start of the step use the same held inputs (duty is constant).
            let (p_in, p_loss, p_pump, _) = powers_and_energy(plant, inputs);
            let (a_in, a_loss, a_pump) = prev.unwrap_or((0.0, 0.0, 0.0));
            e_in += 0.5 * h * (a_in + p_in);
            e_loss += 0.5 * h * (a_loss + p_loss);
            e_pump += 0.5 * h * (a_pump + p_pump);
            prev = Some((p_in, p_loss, p_pump));
        });
        let (_, _, _, w1) = powers_and_energy(&plant, &PlantInputs::default());
        let residual = e_in - (e_loss + e_pump + (w1 - w0));
        let rel = residual.abs() / e_in;
        println!(
            "{model:?}: E_in {e_in:.3} J, losses {e_loss:.3} J, pump {e_pump:.3} J, \
             stored {:.3} J, residual {rel:.2e}",
            w1 - w0
        );
        assert!(e_pump > 0.005 * e_in, "the run must do mechanical work");
        assert!(rel < 0.01, "{model:?}: energy residual {rel}");
        // Tight enough that the mechanical and stored terms matter, too.
        assert!(residual.abs() < 1e-3 * (e_pump + (w1 - w0).abs()));
    }
}

#[test]
fn theta_e_output_is_wrapped_to_minus_pi_pi() {
    assert_eq!(wrap_angle(PI), -PI);
    assert_eq!(wrap_angle(-PI), -PI);
    assert_eq!(wrap_angle(0.3), 0.3);
    assert!((wrap_angle(3.0 * PI + 0.5) - (-PI + 0.5)).abs() < 1e-12);
    assert!((wrap_angle(-7.0) - (-7.0 + TAU)).abs() < 1e-12);
    for k in -1000..1000 {
        let w = wrap_angle(k as f64 * 0.37 + 1e5 * (k % 3) as f64);
        assert!((-PI..PI).contains(&w), "{w}");
    }
    let mut plant = Plant::new(PlantParams::default()).unwrap();
    let mut crossings = 0;
    let mut last = plant.outputs().theta_e;
    drag_run(&mut plant, 1e-4, 1.5, 0.0, |_, plant, _| {
        let o = plant.outputs();
        assert!((-PI..PI).contains(&o.theta_e), "{}", o.theta_e);
        if (o.theta_e - last).abs() > PI {
            crossings += 1;
        }
        last = o.theta_e;
    });
    assert!(crossings >= 5, "the angle wrapped only {crossings} times");
}

#[test]
fn identical_runs_are_bit_identical() {
    for model in [CableModel::Series, CableModel::Pi] {
        let trace = || {
            let mut plant = Plant::new(params_with(model)).unwrap();
            let mut out = Vec::new();
            drag_run(&mut plant, 1e-4, 0.3, 0.5, |_, plant, _| {
                out.push(bits(&plant.outputs()));
            });
            (out, plant)
        };
        let (a, pa) = trace();
        let (b, pb) = trace();
        assert_eq!(a, b);
        assert_eq!(pa, pb);
    }
}

#[test]
fn state_survives_a_serialization_round_trip() {
    let mut plant = Plant::new(params_with(CableModel::Pi)).unwrap();
    drag_run(&mut plant, 1e-4, 0.2, 0.0, |_, _, _| {});
    let bytes = postcard::to_stdvec(&plant).unwrap();
    let mut back: Plant = postcard::from_bytes(&bytes).unwrap();
    assert_eq!(back, plant);
    let inputs = inputs_at(0.8, 1.0, 0.2, 0.0);
    plant.step(&inputs, 1e-3);
    back.step(&inputs, 1e-3);
    assert_eq!(bits(&back.outputs()), bits(&plant.outputs()));
}

fn check_drag_to_synchronous_speed(model: CableModel) {
    let mut plant = Plant::new(params_with(model)).unwrap();
    let (mut sum, mut count, mut max_dev) = (0.0, 0, 0.0f64);
    let mut at_1s = 0.0;
    drag_run(&mut plant, 1e-4, 2.0, 0.0, |t, plant, _| {
        let speed = plant.outputs().speed;
        assert!(speed.is_finite());
        if (t - 1.0).abs() < 0.5e-4 {
            at_1s = speed;
        }
        if t > 1.5 {
            sum += speed;
            count += 1;
            max_dev = max_dev.max((speed - 100.0).abs());
        }
    });
    let mean = sum / count as f64;
    println!("{model:?}: speed at 1 s {at_1s:.2} rpm, mean over [1.5, 2] s {mean:.3} rpm, max dev {max_dev:.2} rpm");
    // 10 Hz electrical / 6 pole pairs = 100 rpm.
    assert!((at_1s - 100.0).abs() < 15.0, "{model:?}: {at_1s} rpm at 1 s");
    assert!((mean - 100.0).abs() < 0.5, "{model:?}: mean {mean} rpm");
    assert!(max_dev < 10.0, "{model:?}: deviation {max_dev} rpm");
}

#[test]
fn open_loop_rotating_modulation_drags_rotor_to_synchronous_speed_series_cable() {
    check_drag_to_synchronous_speed(CableModel::Series);
}

#[test]
fn open_loop_rotating_modulation_drags_rotor_to_synchronous_speed_pi_cable() {
    check_drag_to_synchronous_speed(CableModel::Pi);
}

// ---- switched CSI, 6-pulse rectifier, sensors (issue 10) -----------------------------------

use super::sensors::{Calibration, Channel, gaussian, measure, quantize};
use super::switching::{ACTIVE, Dwell};

fn switched(cable_model: CableModel) -> PlantParams {
    PlantParams { inverter_model: InverterModel::Switched, ..params_with(cable_model) }
}

/// m_αβ of a vector of magnitude `mag` at angle `phi` (rad).
fn m_ab(mag: f64, phi: f64) -> (f64, f64) {
    (mag * phi.cos(), mag * phi.sin())
}

#[test]
fn switched_dwell_fractions_follow_the_sector_formulas_at_a_few_angles() {
    // (angle in degrees, expected sector)
    let cases = [
        (0.0, 0),
        (-29.0, 0),
        (29.9, 0),
        (30.01, 1),
        (45.0, 1),
        (100.0, 2),
        (151.0, 3),
        (200.0, 3),
        (230.0, 4),
        (271.0, 5),
        (329.0, 5),
    ];
    for (deg, sector) in cases {
        for mag in [0.2, 0.8, 1.0] {
            let phi = f64::to_radians(deg);
            let (ma, mb) = m_ab(mag, phi);
            let d = Dwell::of(ma, mb);
            assert_eq!(usize::from(d.sector), sector, "{deg}°");
            let theta_s = (phi - f64::to_radians(60.0 * sector as f64 - 30.0)).rem_euclid(TAU);
            let (d1, d2) = (mag * (PI / 3.0 - theta_s).sin(), mag * theta_s.sin());
            assert!((d.d1 - d1).abs() < 1e-12 && (d.d2 - d2).abs() < 1e-12, "{deg}°: {d:?}");
            assert!((d.d0 + d.d1 + d.d2 - 1.0).abs() < 1e-12 && d.d0 >= 0.0, "{deg}°: {d:?}");
            // d1 I_k + d2 I_{k+1} = m_αβ
            let (ik, ik1) = (ACTIVE[sector], ACTIVE[(sector + 1) % 6]);
            assert!((d.d1 * ik.0 + d.d2 * ik1.0 - ma).abs() < 1e-12, "{deg}°");
            assert!((d.d1 * ik.1 + d.d2 * ik1.1 - mb).abs() < 1e-12, "{deg}°");
        }
    }
    assert_eq!(Dwell::of(0.0, 0.0), Dwell::IDLE);
}

#[test]
fn active_vectors_are_two_over_root_three_at_k_times_60_minus_30_degrees() {
    for (k, (a, b)) in ACTIVE.iter().enumerate() {
        let angle = f64::to_radians(60.0 * k as f64 - 30.0);
        let mag = 2.0 / 3f64.sqrt();
        assert!((a - mag * angle.cos()).abs() < 1e-15 && (b - mag * angle.sin()).abs() < 1e-15, "I_{k}");
    }
    // I_0 = (a+, b−): i_a = i_dc, i_b = −i_dc, i_c = 0 through Clarke
    assert_eq!(ACTIVE[0].0, 1.0);
    assert!((ACTIVE[0].1 + 1.0 / 3f64.sqrt()).abs() < 1e-16);
}

#[test]
fn the_switching_sequence_is_symmetric_and_averages_to_the_reference_over_a_period() {
    for deg in [5.0, 77.0, 190.0, 333.0] {
        let (ma, mb) = m_ab(0.7, f64::to_radians(deg));
        let d = Dwell::of(ma, mb);
        let seg = d.segments();
        let k = usize::from(d.sector);
        let (z, ik, ik1) = ((0.0, 0.0), ACTIVE[k], ACTIVE[(k + 1) % 6]);
        let want = [
            (0.25 * d.d0, z),
            (0.5 * d.d1, ik),
            (0.5 * d.d2, ik1),
            (0.5 * d.d0, z),
            (0.5 * d.d2, ik1),
            (0.5 * d.d1, ik),
            (0.25 * d.d0, z),
        ];
        assert_eq!(seg, want, "{deg}°");
        let (avg_a, avg_b) = seg.iter().fold((0.0, 0.0), |(a, b), (f, s)| (a + f * s.0, b + f * s.1));
        assert!((avg_a - ma).abs() < 1e-12 && (avg_b - mb).abs() < 1e-12, "{deg}°");
        assert_eq!(d.boundaries()[6], 1.0);
    }
    // m = 0: the zero vector for the whole period
    assert!(Dwell::of(0.0, 0.0).segments().iter().all(|(f, s)| *f == 0.0 || *s == (0.0, 0.0)));
}

/// The switching segments of the period starting at `start` (s) with dwell `d`: (start, end, s).
fn segments_of(d: &Dwell, start: f64, t_sw: f64) -> Vec<(f64, f64, (f64, f64))> {
    let mut from = start;
    d.segments()
        .iter()
        .zip(d.boundaries())
        .map(|((_, s), end)| {
            let seg = (from, start + end * t_sw, *s);
            from = seg.1;
            seg
        })
        .collect()
}

#[test]
fn no_switched_piece_crosses_a_segment_boundary_and_each_uses_its_segments_vector() {
    for model in [CableModel::Series, CableModel::Pi] {
        let p = switched(model);
        let t_sw = p.t_sw;
        let mut plant = Plant::new(p).unwrap();
        // Steps of 37 µs (starting inside periods), constant reference: every period has
        // the same dwell times.
        let inputs = inputs_at(0.8, 0.4, 0.25, 0.0);
        let (ma, mb, _) = super::model::modulation(inputs.m_a, inputs.m_b, inputs.m_c);
        let d = Dwell::of(ma, mb);
        let mut pieces = Vec::new();
        for _ in 0..100 {
            pieces.extend(plant.step_switched_pieces(&inputs, 37e-6));
        }
        // Then aligned steps of T_sw with a rotating reference: period n latches step n's m.
        let mut latched = Vec::new();
        for n in 0..50 {
            let inputs = inputs_at(0.6, 0.1 * n as f64, 0.25, 0.0);
            let (ma, mb, _) = super::model::modulation(inputs.m_a, inputs.m_b, inputs.m_c);
            latched.push(Dwell::of(ma, mb));
            pieces.extend(plant.step_switched_pieces(&inputs, t_sw));
        }
        let end_first = 100.0 * 37e-6;
        assert!(pieces.len() > 7 * 80, "{model:?}: {} pieces", pieces.len());
        for &(tau, len, s) in &pieces {
            let mid = tau + 0.5 * len;
            let n = (mid / t_sw).floor();
            let dwell = if mid < end_first { d } else { latched[(n as usize).saturating_sub(37)] };
            let segs = segments_of(&dwell, n * t_sw, t_sw);
            let Some(seg) = segs.iter().find(|(a, b, _)| *a <= mid && mid < *b) else { panic!("{mid}") };
            let tol = 1e-9 * t_sw;
            assert!(tau >= seg.0 - tol && tau + len <= seg.1 + tol, "{model:?}: piece {tau}+{len} crosses {seg:?}");
            assert_eq!(s, seg.2, "{model:?}: piece at {tau}");
        }
    }
}

/// With the 6-pulse rectifier the pieces are cut at the kinks of its envelope too (at
/// ω_grid τ + π/6 = j π/3): no piece has a kink inside. And a step never takes more pieces
/// than [`Plant::internal_steps`] counts, for aligned and unaligned steps.
#[test]
fn switched_pieces_are_cut_at_the_rectifier_kinks_and_counted_by_internal_steps() {
    for model in [CableModel::Series, CableModel::Pi] {
        let p = PlantParams { rectifier_model: RectifierModel::SixPulse, ..switched(model) };
        let omega = TAU * p.f_grid;
        let mut plant = Plant::new(p).unwrap();
        // the window (between two kinks) of a time
        let window = |tau: f64| ((omega * tau + PI / 6.0) / (PI / 3.0)).floor();
        let (mut kinks, mut tau) = (0, 0.0);
        for (n, h) in [(3000, 1e-4), (4000, 37e-6), (300, 1e-3)] {
            for k in 0..n {
                let inputs = inputs_at(0.7, 0.05 * k as f64, 0.25, 0.0);
                let allowed = plant.internal_steps(h);
                let pieces = plant.step_switched_pieces(&inputs, h);
                assert!(pieces.len() as u64 <= allowed, "{model:?}: {} pieces, {allowed} counted", pieces.len());
                for &(at, len, _) in &pieces {
                    let tol = 1e-12; // above the boundary slack and the drift of τ here
                    assert_eq!(window(at + tol), window(at + len - tol), "{model:?}: piece {at}+{len} crosses a kink");
                    if window(at + tol) != window(at - tol) {
                        kinks += 1;
                    }
                }
                tau += h;
            }
        }
        // a kink every 1/(6 f_grid) = 2.8 ms
        assert!(kinks as f64 >= (tau * 6.0 * 60.0).floor() - 1.0, "{model:?}: {kinks} pieces start at a kink");
    }
}

/// The plant's elapsed time is a sum of its steps: after 2.1 s of 100 µs steps it is a
/// picosecond off the communication points n·T_sw. A step ending on a period boundary still
/// ends there (no sliver of the next period, latched with the inputs of the step before it):
/// each period latches the inputs of its own step, and each step is its period's 7 segments
/// (plus a piece at a kink of the rectifier).
#[test]
fn each_period_latches_its_own_steps_inputs_however_far_the_elapsed_time_drifts() {
    let p = PlantParams { rectifier_model: RectifierModel::SixPulse, ..switched(CableModel::Series) };
    let t_sw = p.t_sw;
    let mut plant = Plant::new(p).unwrap();
    let steps = 25_000;
    for k in 0..steps {
        // a reference that differs at every step
        let inputs = inputs_at(0.5 + 0.3 * (0.01 * k as f64).sin(), 0.013 * k as f64, 0.25, 0.0);
        let (ma, mb, _) = super::model::switched_modulation(inputs.m_a, inputs.m_b, inputs.m_c);
        let pieces = plant.step_switched_pieces(&inputs, t_sw);
        let sw = plant.state.switching;
        assert_eq!(sw.period, k as u64, "step {k}");
        assert_eq!(sw.dwell, Dwell::of(ma, mb), "step {k}: the period latched another step's inputs");
        assert!(pieces.len() <= 8, "step {k}: {} pieces", pieces.len());
    }
    let drift = plant.state.time - steps as f64 * t_sw;
    assert!(drift.abs() > 1e-13, "the elapsed time should have drifted: {drift:e}");
}

/// The open-loop drag of [`drag_run`] for `duration`, the outputs after every step.
fn drag_trace(p: PlantParams, h: f64, duration: f64) -> Vec<PlantOutputs> {
    let mut plant = Plant::new(p).unwrap();
    let mut out = Vec::new();
    drag_run(&mut plant, h, duration, 1.0, |_, plant, _| out.push(plant.outputs()));
    out
}

/// The switched plant at its default pieces against the same plant at h_max = 1e-6 (pieces of
/// at most 1 µs): the open-loop drag agrees to 1e-3 of each signal's range, for both cables.
#[test]
fn switched_plant_agrees_with_much_finer_pieces_within_1e_3_of_range() {
    for model in [CableModel::Series, CableModel::Pi] {
        let coarse = drag_trace(switched(model), 1e-4, 0.6);
        let fine = drag_trace(PlantParams { h_max: 1e-6, ..switched(model) }, 1e-4, 0.6);
        for (name, rel) in trace_error(&coarse, &fine) {
            println!("switched {model:?} {name}: {rel:.2e} of range");
            assert!(rel < 1e-3, "switched {model:?} {name}: {rel:.3e} of range");
        }
    }
}

/// Sampled at the period starts (communication step T_sw), the switched plant follows the
/// averaged plant: the symmetric sequence puts the samples at the middle of the zero
/// vector, where the ripple of the filter voltage crosses its average.
#[test]
fn switched_plant_sampled_at_period_starts_agrees_with_the_averaged_plant() {
    for model in [CableModel::Series, CableModel::Pi] {
        let sw = drag_trace(switched(model), 1e-4, 1.5);
        let avg = drag_trace(params_with(model), 1e-4, 1.5);
        for (name, rel) in trace_error(&sw, &avg) {
            println!("switched vs averaged {model:?} {name}: {rel:.2e} of range");
            let bound = match name {
                "v_dc" => continue, // the zero vector's 0 at the sampling instant
                _ => 5e-3,          // measured ≤ 1.5e-3 (torque, π cable)
            };
            assert!(rel < bound, "{model:?} {name}: {rel:.3e} of range");
        }
    }
}

#[test]
fn six_pulse_rectifier_voltage_equals_the_exact_envelope_to_the_rounding_of_its_phase() {
    // the fast evaluation (floor by arithmetic, Taylor cosine) against the exact remainder
    // and the library cosine: both start from the phase 2π f_grid τ, whose own rounding
    // (half an ulp: 3e-14 rad at 1 s, 4e-9 rad after a day) and the polynomial's own
    // 9e-13 part them
    let p = PlantParams { rectifier_model: RectifierModel::SixPulse, ..PlantParams::default() };
    let plant = Plant::new(p.clone()).unwrap();
    let (v_peak, w) = (2f64.sqrt() * p.v_grid, 2.0 * PI * p.f_grid);
    for (span, bound) in [(1.0, 1e-12), (100.0, 1e-11), (86_400.0, 1e-8)] {
        let mut worst = 0.0f64;
        for k in 0..100_000u32 {
            // irregular instants, denser near the start
            let tau = span * (f64::from(k) / 100_000.0).powi(3) + 1.3e-5 * f64::from(k % 97);
            let exact = v_peak * ((w * tau + PI / 6.0).rem_euclid(PI / 3.0) - PI / 6.0).cos();
            worst = worst.max((plant.rectifier_voltage(tau) - exact).abs() / v_peak);
        }
        assert!(worst < bound, "over {span} s: largest relative difference {worst:e}");
    }
}

#[test]
fn six_pulse_rectifier_has_mean_1_35_v_grid_peak_at_start_and_ripple_at_six_f_grid() {
    let p = PlantParams { rectifier_model: RectifierModel::SixPulse, ..PlantParams::default() };
    let plant = Plant::new(p.clone()).unwrap();
    let period = 1.0 / p.f_grid;
    let n = 60_000;
    let mean = (0..n).map(|k| plant.rectifier_voltage((k as f64 + 0.5) * period / n as f64)).sum::<f64>() / n as f64;
    let exact = 3.0 * 2f64.sqrt() / PI * p.v_grid; // 1.3505 V_grid
    assert!((mean - exact).abs() < 1e-6 * exact, "mean {mean}");
    assert!((mean / p.v_grid - 1.35).abs() < 1e-3, "mean {mean}");
    assert_eq!(plant.rectifier_voltage(0.0), 2f64.sqrt() * p.v_grid);
    // period 1/(6 f_grid), minimum √2 V cos 30° halfway
    let ripple = period / 6.0;
    for k in 0..50 {
        let tau = 0.37e-3 * k as f64;
        let (a, b) = (plant.rectifier_voltage(tau), plant.rectifier_voltage(tau + ripple));
        assert!((a - b).abs() < 1e-9 * a, "{tau}");
    }
    let low = plant.rectifier_voltage(0.5 * ripple);
    assert!((low - 2f64.sqrt() * p.v_grid * (PI / 6.0).cos()).abs() < 1e-9 * low);
    // through the plant: the DC-link current ripples at 6 f_grid around the constant
    // rectifier's current (a locked rotor, diodes conducting)
    for inverter_model in [InverterModel::Averaged, InverterModel::Switched] {
        let stiff = PlantParams { t_break: 1e5, inverter_model, ..p.clone() };
        let mut ripple_plant = Plant::new(stiff.clone()).unwrap();
        let mut flat = Plant::new(PlantParams { rectifier_model: RectifierModel::Constant, ..stiff }).unwrap();
        let inputs = inputs_at(0.8, 0.0, 0.2, 0.0);
        let steps_per_ripple = (ripple / 1e-4).round() as usize; // 28 (≈ 2.78 ms)
        let (mut sum_r, mut sum_f, mut lo, mut hi) = (0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY);
        let mut trace = Vec::new();
        for k in 0..8000 {
            ripple_plant.step(&inputs, 1e-4);
            flat.step(&inputs, 1e-4);
            if k >= 6000 {
                let i = ripple_plant.outputs().i_dc;
                trace.push(i);
                (sum_r, sum_f) = (sum_r + i, sum_f + flat.outputs().i_dc);
                (lo, hi) = (lo.min(i), hi.max(i));
            }
        }
        let (mean_r, mean_f) = (sum_r / 2000.0, sum_f / 2000.0);
        assert!((mean_r / mean_f - exact / (1.35 * p.v_grid)).abs() < 2e-3, "{mean_r} vs {mean_f}");
        assert!(hi - lo > 1e-3 * mean_r, "no ripple: {lo}..{hi}");
        // autocorrelation of the ripple peaks at one ripple period (1/360 s), not at half of it
        let centred: Vec<f64> = trace.iter().map(|i| i - mean_r).collect();
        let corr = |lag: usize| centred.iter().zip(&centred[lag..]).map(|(a, b)| a * b).sum::<f64>();
        let at_period = corr(steps_per_ripple);
        assert!(at_period > 0.0 && corr(steps_per_ripple / 2) < 0.0, "{inverter_model:?}: {at_period}");
    }
}

fn noisy(noise_i: f64, noise_v: f64, adc_bits: u32, noise_seed: u32) -> PlantParams {
    PlantParams { noise_i, noise_v, adc_bits, noise_seed, ..PlantParams::default() }
}

#[test]
fn measurement_noise_has_the_set_standard_deviation_and_zero_mean() {
    let mut plant = Plant::new(noisy(0.5, 2.0, 0, 7)).unwrap(); // at rest: the outputs are the noise
    let n = 40_000;
    let mut sums = [(0.0, 0.0); 7];
    for k in 0..n {
        plant.state.sample = k;
        let o = plant.outputs();
        for (s, x) in sums.iter_mut().zip([o.i_a, o.i_b, o.i_c, o.v_a, o.v_b, o.v_c, o.i_dc]) {
            *s = (s.0 + x, s.1 + x * x);
        }
    }
    for (ch, (sum, sq)) in sums.iter().enumerate() {
        let sigma = if (3..6).contains(&ch) { 2.0 } else { 0.5 };
        let mean = sum / n as f64;
        let std = (sq / n as f64 - mean * mean).sqrt();
        assert!((std / sigma - 1.0).abs() < 0.03, "channel {ch}: std {std}");
        assert!(mean.abs() < 4.0 * sigma / (n as f64).sqrt(), "channel {ch}: mean {mean}");
    }
}

#[test]
fn the_ziggurat_draws_the_standard_normal_distribution_tails_included() {
    // 4,000,000 draws (one channel, consecutive samples) binned at 0.01 over ±6: their
    // Kolmogorov–Smirnov distance from Φ at the bins' edges (4.2e-4 here), their χ² (741
    // over 732 bins), and the draws beyond the base
    // layer's edge R = 3.654 (the tail's own sampler): how many, and how far beyond R
    let n: u64 = 4_000_000;
    let (lo, width, bins) = (-6.0, 0.01, 1200);
    let mut counts = vec![0u64; bins];
    let r = 3.654_152_885_361_009;
    let (mut beyond, mut excess) = (0u64, 0.0);
    for k in 0..n {
        let x = gaussian(11, k, Channel::VB);
        counts[(((x - lo) / width).floor().max(0.0) as usize).min(bins - 1)] += 1;
        if x.abs() > r {
            beyond += 1;
            excess += x.abs() - r;
        }
    }
    let phi = |x: f64| 0.5 * libm::erfc(-x / std::f64::consts::SQRT_2);
    let mut below = 0u64;
    let mut d: f64 = 0.0;
    for (b, c) in counts.iter().enumerate() {
        below += c;
        d = d.max((below as f64 / n as f64 - phi(lo + (b + 1) as f64 * width)).abs());
    }
    let critical = 1.63 / (n as f64).sqrt(); // the 1 % critical value, 8.2e-4
    // χ² over the bins that expect at least 20 draws (their wedges carry the shape)
    let (mut chi2, mut df) = (0.0, 0);
    for (b, &c) in counts.iter().enumerate() {
        let e = n as f64 * (phi(lo + (b + 1) as f64 * width) - phi(lo + b as f64 * width));
        if e >= 20.0 {
            chi2 += (c as f64 - e).powi(2) / e;
            df += 1;
        }
    }
    let bound = df as f64 + 4.0 * (2.0 * df as f64).sqrt(); // 4 σ above the mean df (732 bins: 885)
    assert!(chi2 < bound, "χ² {chi2:.0} over {df} bins, bound {bound:.0}");
    assert!(d < critical, "KS distance {d:.2e} (critical {critical:.2e})");
    let expected = n as f64 * 2.0 * (1.0 - phi(r)); // 1033
    let beyond = beyond as f64;
    assert!((beyond - expected).abs() < 4.0 * expected.sqrt(), "{beyond} draws beyond R, expected {expected:.1}");
    // E[|x| − R given |x| > R] = φ(R)/(1 − Φ(R)) − R = 0.2456, standard deviation 0.23
    let mean_excess = excess / beyond;
    let tail_mean = libm::exp(-0.5 * r * r) / (2.0 * std::f64::consts::PI).sqrt() / (1.0 - phi(r)) - r;
    assert!(
        (mean_excess - tail_mean).abs() < 4.0 * 0.23 / beyond.sqrt(),
        "mean excess beyond R {mean_excess:.4}, expected {tail_mean:.4}"
    );
}

#[test]
fn noise_is_reproducible_from_the_seed_and_differs_between_seeds_samples_and_channels() {
    let run = |seed: u32| {
        let mut plant = Plant::new(noisy(0.5, 2.0, 0, seed)).unwrap();
        let mut out = Vec::new();
        drag_run(&mut plant, 1e-4, 0.05, 0.0, |_, plant, _| out.push(bits(&plant.outputs())));
        out
    };
    assert_eq!(run(3), run(3));
    assert_ne!(run(3), run(4));
    let plant = Plant::new(noisy(1.0, 1.0, 0, 0)).unwrap();
    let o = plant.outputs(); // sample 0 at rest
    assert_eq!(plant.sample(), 0);
    let channels = [o.i_a, o.i_b, o.i_c, o.v_a, o.v_b, o.v_c, o.i_dc];
    for (i, a) in channels.iter().enumerate() {
        assert!(*a != 0.0 && channels[i + 1..].iter().all(|b| b != a), "{channels:?}");
    }
}

#[test]
fn sensors_leave_the_truth_outputs_and_the_state_untouched() {
    for model in [CableModel::Series, CableModel::Pi] {
        let mut clean = Plant::new(params_with(model)).unwrap();
        let mut sensed = Plant::new(PlantParams { cable_model: model, ..noisy(0.3, 1.5, 10, 11) }).unwrap();
        let mut differs = 0;
        let mut k = 0;
        drag_run(&mut clean, 1e-4, 0.2, 0.5, |_, clean, inputs| {
            sensed.step(inputs, 1e-4);
            k += 1;
            assert_eq!(sensed.state, clean.state, "{model:?} step {k}");
            let (a, b) = (sensed.outputs(), clean.outputs());
            assert_eq!(bits(&sensed.ideal_outputs()), bits(&b));
            for (x, y) in [
                (a.theta_e, b.theta_e),
                (a.speed, b.speed),
                (a.torque, b.torque),
                (a.i_d, b.i_d),
                (a.i_q, b.i_q),
                (a.v_dc, b.v_dc),
            ] {
                assert_eq!(x.to_bits(), y.to_bits(), "{model:?} step {k}");
            }
            differs += usize::from(a.i_a != b.i_a && a.v_b != b.v_b && a.i_dc != b.i_dc);
        });
        assert_eq!(differs, k, "{model:?}: every measurement carries noise");
    }
}

/// `p` with a distinct gain error and offset on every measured channel.
fn calibrated(p: PlantParams) -> PlantParams {
    PlantParams {
        gain_error_i_a: 0.011,
        gain_error_i_b: -0.023,
        gain_error_i_c: 0.037,
        gain_error_v_a: -0.041,
        gain_error_v_b: 0.052,
        gain_error_v_c: -0.067,
        gain_error_i_dc: 0.073,
        offset_i_a: 0.13,
        offset_i_b: -0.27,
        offset_i_c: 0.31,
        offset_v_a: -1.9,
        offset_v_b: 2.3,
        offset_v_c: -3.7,
        offset_i_dc: 0.43,
        ..p
    }
}

/// Every measured channel as (channel, output, gain error, offset, σ, full scale).
fn channels(p: &PlantParams, o: &PlantOutputs) -> [(Channel, f64, f64, f64, f64, f64); 7] {
    [
        (Channel::IA, o.i_a, p.gain_error_i_a, p.offset_i_a, p.noise_i, p.i_fs),
        (Channel::IB, o.i_b, p.gain_error_i_b, p.offset_i_b, p.noise_i, p.i_fs),
        (Channel::IC, o.i_c, p.gain_error_i_c, p.offset_i_c, p.noise_i, p.i_fs),
        (Channel::VA, o.v_a, p.gain_error_v_a, p.offset_v_a, p.noise_v, p.v_fs),
        (Channel::VB, o.v_b, p.gain_error_v_b, p.offset_v_b, p.noise_v, p.v_fs),
        (Channel::VC, o.v_c, p.gain_error_v_c, p.offset_v_c, p.noise_v, p.v_fs),
        (Channel::IDc, o.i_dc, p.gain_error_i_dc, p.offset_i_dc, p.noise_i, p.i_fs),
    ]
}

#[test]
fn each_measurement_is_the_adc_of_gain_times_truth_plus_offset_plus_noise_bit_for_bit() {
    for model in [CableModel::Series, CableModel::Pi] {
        for (noise_i, noise_v, adc_bits) in [(0.0, 0.0, 0), (0.2, 1.5, 0), (0.2, 1.5, 12)] {
            let p = calibrated(PlantParams { cable_model: model, ..noisy(noise_i, noise_v, adc_bits, 5) });
            let mut clean = Plant::new(params_with(model)).unwrap();
            let mut sensed = Plant::new(p.clone()).unwrap();
            let check = |sensed: &Plant, clean: &Plant, k: usize| {
                let (x, y) = (clean.outputs(), sensed.outputs());
                for ((ch, x, g, o, sigma, fs), (_, y, ..)) in channels(&p, &x).into_iter().zip(channels(&p, &y)) {
                    let n = gaussian(p.noise_seed, sensed.sample(), ch);
                    // y = ADC((1 + g)·x + o + σ·n)
                    let want = quantize((1.0 + g) * x + o + sigma * n, fs, adc_bits);
                    assert_eq!(y.to_bits(), want.to_bits(), "{model:?} {ch:?} step {k}: {y} vs {want}");
                }
                assert_eq!(bits(&y)[7..], bits(&x)[7..], "{model:?} step {k}: the truth outputs moved");
            };
            check(&sensed, &clean, 0); // the initial outputs: x = 0, y = ADC(o + σ·n)
            let mut k = 0;
            drag_run(&mut clean, 1e-4, 0.1, 0.5, |_, clean, inputs| {
                sensed.step(inputs, 1e-4);
                k += 1;
                assert_eq!(sensed.state, clean.state, "{model:?} step {k}");
                check(&sensed, clean, k);
            });
        }
    }
}

#[test]
fn zero_gain_errors_and_offsets_leave_every_bit_of_the_measurements_alone() {
    // the calibration is skipped where it is 0: −0.0 + 0.0 would be +0.0
    let none = Calibration { gain_error: 0.0, offset: 0.0 };
    for x in [-0.0, 0.0, 1e-300, -3.7, f64::MAX] {
        assert_eq!(measure(x, none, 0.0, || unreachable!("σ = 0 draws no noise"), 50.0, 0).to_bits(), x.to_bits());
    }
    let negative_zero = Calibration { gain_error: -0.0, offset: -0.0 };
    assert_eq!(measure(-0.0, negative_zero, 0.0, || 0.0, 50.0, 0).to_bits(), (-0.0f64).to_bits());
    // one calibrated channel moves only its own output
    let mut plain = Plant::new(PlantParams::default()).unwrap();
    let mut one = Plant::new(PlantParams { offset_v_b: 2.0, ..PlantParams::default() }).unwrap();
    drag_run(&mut plain, 1e-4, 0.05, 0.0, |_, plain, inputs| {
        one.step(inputs, 1e-4);
        let (a, b) = (bits(&plain.outputs()), bits(&one.outputs()));
        assert_eq!((a[..4].to_vec(), a[5..].to_vec()), (b[..4].to_vec(), b[5..].to_vec()));
        assert_eq!(one.outputs().v_b, plain.outputs().v_b + 2.0);
    });
}

#[test]
fn the_adc_quantizes_to_full_scale_over_half_the_codes_and_clamps() {
    let q = 50.0 / 128.0; // 8 bits over ±50
    assert_eq!(quantize(0.0, 50.0, 8), 0.0);
    assert_eq!(quantize(0.2, 50.0, 8), q); // 0.512 q rounds up
    assert_eq!(quantize(0.19, 50.0, 8), 0.0);
    assert_eq!(quantize(-10.0 * q - 0.1 * q, 50.0, 8), -10.0 * q);
    assert_eq!(quantize(1e9, 50.0, 8), 127.0 * q); // clamped to the top code
    assert_eq!(quantize(-1e9, 50.0, 8), -50.0);
    assert_eq!(quantize(12.345, 50.0, 0), 12.345); // 0 bits: ideal
    // through the plant: every measurement is a whole number of steps
    let mut plant = Plant::new(noisy(0.0, 0.0, 12, 0)).unwrap();
    let (qi, qv) = (50.0 / 2048.0, 1000.0 / 2048.0);
    drag_run(&mut plant, 1e-4, 0.1, 0.0, |_, plant, _| {
        let o = plant.outputs();
        for (x, q) in [(o.i_a, qi), (o.i_b, qi), (o.i_c, qi), (o.i_dc, qi), (o.v_a, qv), (o.v_b, qv), (o.v_c, qv)] {
            assert_eq!((x / q).fract(), 0.0, "{x}");
        }
        let ideal = plant.ideal_outputs();
        assert!((o.i_a - ideal.i_a).abs() <= 0.5 * qi && (o.v_a - ideal.v_a).abs() <= 0.5 * qv);
    });
}

#[test]
fn noise_continues_identically_after_a_serialization_round_trip() {
    let mut plant = Plant::new(PlantParams { cable_model: CableModel::Pi, ..switched(CableModel::Pi) }).unwrap();
    plant = Plant::new(PlantParams { noise_i: 0.2, noise_v: 1.0, adc_bits: 12, ..plant.params().clone() }).unwrap();
    drag_run(&mut plant, 1e-4, 0.05, 0.0, |_, _, _| {});
    let bytes = postcard::to_stdvec(&plant).unwrap();
    let mut back: Plant = postcard::from_bytes(&bytes).unwrap();
    let inputs = inputs_at(0.8, 1.0, 0.2, 0.0);
    for _ in 0..20 {
        plant.step(&inputs, 37e-6);
        back.step(&inputs, 37e-6);
        assert_eq!(bits(&back.outputs()), bits(&plant.outputs()));
    }
}

#[test]
fn new_switches_and_sensor_parameters_are_validated_with_messages_naming_them() {
    type Edit = fn(&mut PlantParams);
    let cases: Vec<(&str, Edit)> = vec![
        ("T_sw", |p| p.t_sw = 1e-6),
        ("T_sw", |p| p.t_sw = f64::NAN),
        ("noise_i", |p| p.noise_i = -1.0),
        ("noise_v", |p| p.noise_v = f64::INFINITY),
        ("i_fs", |p| p.i_fs = 0.0),
        ("v_fs", |p| p.v_fs = 1e9),
        ("adc_bits", |p| p.adc_bits = 25),
        ("gain_error_i_a", |p| p.gain_error_i_a = 0.51),
        ("gain_error_v_c", |p| p.gain_error_v_c = -0.51),
        ("gain_error_i_dc", |p| p.gain_error_i_dc = f64::NAN),
        ("offset_i_b", |p| p.offset_i_b = -100.5),
        ("offset_i_dc", |p| p.offset_i_dc = 100.5),
        ("offset_v_a", |p| p.offset_v_a = 2000.5),
        ("offset_v_b", |p| p.offset_v_b = f64::INFINITY),
    ];
    for (name, edit) in cases {
        let mut p = PlantParams::default();
        edit(&mut p);
        let msg = p.validate().expect_err(name).to_string();
        assert!(msg.starts_with(name), "{name}: {msg}");
    }
    assert_eq!(InverterModel::from_code(1), Some(InverterModel::Switched));
    assert_eq!(RectifierModel::from_code(2), None);
    let msg = PlantError::UnknownInverterModel { code: 2 }.to_string();
    assert!(msg.starts_with("inverter_model = 2") && msg.contains("set inverter_model"), "{msg}");
}
