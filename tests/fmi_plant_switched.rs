//! The built CsiPmsmPlant FMU with the issue-10 capabilities: the switched CSI
//! (`inverter_model = 1`), the 6-pulse rectifier (`rectifier_model = 1`) and the sensor model
//! (`gain_error_*`, `offset_*`, `noise_i`, `noise_v`, `adc_bits`), loaded with libloading as an
//! importer would.
//!
//! Needs target/fmu/CsiPmsmPlant.fmu (`cargo run --release -- build`; `CSIFOC_FMU_DIR`
//! points elsewhere). The switched plant's speed is measured by `csifoc bench`, not here.

mod common;

use common::*;
use csifoc::fmi2_import::Fmu2Instance;
use csifoc::master::Fmu;

const H: f64 = 1e-4;

/// Instantiate, fmi2SetupExperiment(start `t0`), set real and integer parameters (asserting
/// fmi2OK) and initialize.
fn ready_at(fmu: &Fmu, name: &str, t0: f64, reals: &[(&str, f64)], integers: &[(&str, i32)]) -> Fmu2Instance {
    let mut s = instantiate(fmu, name);
    let st = s.setup_experiment(None, t0, Some(t0 + STOP_TIME));
    assert_ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    for (p, v) in reals {
        set_reals(&mut s, &[vr(fmu, p)], &[*v]);
    }
    for (p, v) in integers {
        let st = s.set_integer(&[vr(fmu, p)], &[*v]);
        assert_ok(&s, st, &format!("fmi2SetInteger({p} = {v})"));
    }
    let st = s.exit_initialization_mode();
    assert_ok(&s, st, "fmi2ExitInitializationMode");
    s
}

/// Rotating modulation (|m| = 0.8, 10 Hz electrical after a 0.5 s ramp), duty 0.2, from the
/// time since the start `t - t0`.
fn drive(inputs: Inputs, t0: f64) -> impl FnMut(&mut Fmu2Instance, f64) {
    move |s, t| {
        let tau = t - t0;
        let f_e = 10.0 * (tau / 0.5).min(1.0);
        inputs.set(s, rotating_m(tau, 0.8, f_e), 0.2)
    }
}

/// `n` steps of [`drive`] from `t`, every output after every step.
fn record(fmu: &Fmu, s: &mut Fmu2Instance, t: f64, t0: f64, n: usize) -> (f64, Vec<f64>) {
    let vrs = output_vrs(fmu);
    let mut rec = Vec::new();
    let t_end = run(s, t, H, n, drive(Inputs::of(fmu), t0), |s, _| rec.extend(get_reals(s, &vrs)));
    (t_end, rec)
}

const SWITCHED_NOISY: [(&str, i32); 3] = [("inverter_model", 1), ("rectifier_model", 1), ("adc_bits", 12)];
const NOISE: [(&str, f64); 2] = [("noise_i", 0.2), ("noise_v", 1.5)];

#[test]
fn a_serialized_state_continues_with_bit_identical_noise_in_a_fresh_instance() {
    let fmu = open_plant();
    for cable in [0, 1] {
        let integers = [SWITCHED_NOISY[0], SWITCHED_NOISY[1], SWITCHED_NOISY[2], ("cable_model", cable)];
        let mut a = ready_at(&fmu, "original", 0.0, &NOISE, &integers);
        // 37 µs steps: the state is saved inside a switching period
        let vrs = output_vrs(&fmu);
        let t1 = run(&mut a, 0.0, 37e-6, 301, drive(Inputs::of(&fmu), 0.0), |_, _| {});
        let state = a.get_state().unwrap_or_else(|st| panic!("fmi2GetFMUstate: {st:?}"));
        let bytes = a.serialize_state(&state).unwrap_or_else(|st| panic!("fmi2SerializeFMUstate: {st:?}"));
        let st = a.free_state(state);
        assert_ok(&a, st, "fmi2FreeFMUstate");
        let (_, original) = record(&fmu, &mut a, t1, 0.0, 200);

        let mut b = ready_at(&fmu, "copy", 0.0, &NOISE, &integers);
        let state_b = b
            .deserialize_state(&bytes)
            .unwrap_or_else(|st| panic!("fmi2DeSerializeFMUstate: {st:?}\n{}", b.log().text()));
        let st = b.set_state(&state_b);
        assert_ok(&b, st, "fmi2SetFMUstate of the deserialized state");
        let (_, copy) = record(&fmu, &mut b, t1, 0.0, 200);
        assert!(bits(&original) == bits(&copy), "cable_model {cable}: the continuation differs");
        let st = b.free_state(state_b);
        assert_ok(&b, st, "fmi2FreeFMUstate");
        // the measurements are noisy, and the outputs of consecutive points differ in noise
        let i_a = vrs.iter().position(|&v| v == vr(&fmu, "i_a")).unwrap();
        let q = 50.0 / 2048.0;
        assert!(copy.chunks(vrs.len()).all(|o| (o[i_a] / q).fract() == 0.0), "i_a is not quantized");
    }
}

#[test]
fn switching_periods_and_rectifier_ripple_are_timed_from_the_experiment_start_time() {
    let fmu = open_plant();
    let integers = [("inverter_model", 1), ("rectifier_model", 1), ("cable_model", 1)];
    let mut a = ready_at(&fmu, "from0", 0.0, &[], &integers);
    let t0 = 0.25;
    let mut b = ready_at(&fmu, "from0.25", t0, &[], &integers);
    let (_, at_zero) = record(&fmu, &mut a, 0.0, 0.0, 500);
    let (_, later) = record(&fmu, &mut b, t0, t0, 500);
    // the same trajectory relative to the start (the inputs differ in the last bits only)
    let vrs = output_vrs(&fmu);
    let n = vrs.len();
    for (k, (x, y)) in at_zero.iter().zip(&later).enumerate() {
        let range = at_zero.iter().skip(k % n).step_by(n).fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((x - y).abs() <= 1e-6 * range.max(1e-9), "output {} at step {}: {x} vs {y}", k % n, k / n);
    }
}

#[test]
fn switched_fmu_follows_the_averaged_fmu_for_both_cables() {
    let fmu = open_plant();
    for cable in [0, 1] {
        let mut avg = ready_at(&fmu, "averaged", 0.0, &[], &[("cable_model", cable)]);
        let mut sw = ready_at(&fmu, "switched", 0.0, &[], &[("cable_model", cable), ("inverter_model", 1)]);
        let (_, a) = record(&fmu, &mut avg, 0.0, 0.0, 8000);
        let (_, b) = record(&fmu, &mut sw, 0.0, 0.0, 8000);
        let vrs = output_vrs(&fmu);
        let n = vrs.len();
        for name in ["i_a", "v_a", "i_dc", "speed", "torque", "i_q"] {
            let j = vrs.iter().position(|&v| v == vr(&fmu, name)).unwrap();
            let col = |t: &[f64]| t.iter().skip(j).step_by(n).copied().collect::<Vec<_>>();
            let (ca, cb) = (col(&a), col(&b));
            let (lo, hi) = ca.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(*x), h.max(*x)));
            let err = ca.iter().zip(&cb).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / (hi - lo);
            println!("cable_model {cable} {name}: switched vs averaged {err:.2e} of range");
            assert!(err < 5e-3, "cable_model {cable} {name}: {err:.3e} of range");
        }
    }
}

/// A distinct gain error and offset on every measured channel, in [`REAL_OUTPUTS`] order
/// (i_a, i_b, i_c, v_a, v_b, v_c, i_dc): (gain error name, g, offset name, o).
const CALIBRATION: [(&str, f64, &str, f64); 7] = [
    ("gain_error_i_a", 0.011, "offset_i_a", 0.13),
    ("gain_error_i_b", -0.023, "offset_i_b", -0.27),
    ("gain_error_i_c", 0.037, "offset_i_c", 0.31),
    ("gain_error_v_a", -0.041, "offset_v_a", -1.9),
    ("gain_error_v_b", 0.052, "offset_v_b", 2.3),
    ("gain_error_v_c", -0.067, "offset_v_c", -3.7),
    ("gain_error_i_dc", 0.073, "offset_i_dc", 0.43),
];

/// The 14 parameters of [`CALIBRATION`], by name.
fn calibration() -> Vec<(&'static str, f64)> {
    CALIBRATION.iter().flat_map(|&(g_name, g, o_name, o)| [(g_name, g), (o_name, o)]).collect()
}

/// The documented ADC: q = fs/2^(bits−1), x ↦ q·clamp(round(x/q), −2^(bits−1), 2^(bits−1) − 1).
fn adc(x: f64, fs: f64, bits: u32) -> f64 {
    let half = f64::from(2u32.pow(bits - 1));
    let q = fs / half;
    (x / q).round().clamp(-half, half - 1.0) * q
}

/// Full scale of the ADC of measured output `j` ([`REAL_OUTPUTS`] order): v_a..v_c are
/// voltages (the default v_fs), the others currents (the default i_fs).
fn full_scale(j: usize) -> f64 {
    if (3..6).contains(&j) { 1000.0 } else { 50.0 }
}

#[test]
fn sensor_gain_errors_and_offsets_give_gain_times_truth_plus_offset_bit_for_bit_and_leave_the_truth_alone() {
    let fmu = open_plant();
    let vrs = output_vrs(&fmu);
    let m_limited = vr(&fmu, "m_limited");
    for cable in [0, 1] {
        // In initialization mode the plant is at rest (x = 0): the measurements are the offsets.
        let mut init = instantiate(&fmu, "init");
        let st = init.enter_initialization_mode();
        assert_ok(&init, st, "fmi2EnterInitializationMode");
        for (p, v) in calibration() {
            set_reals(&mut init, &[vr(&fmu, p)], &[v]);
        }
        let initial = get_reals(&mut init, &vrs);
        for (j, &(_, _, _, o)) in CALIBRATION.iter().enumerate() {
            assert_eq!(initial[j].to_bits(), o.to_bits(), "initialization mode: {}", REAL_OUTPUTS[j]);
        }
        let mut clean = ready_at(&fmu, "clean", 0.0, &[], &[("cable_model", cable)]);
        let mut sensed = ready_at(&fmu, "calibrated", 0.0, &calibration(), &[("cable_model", cable)]);
        let inputs = Inputs::of(&fmu);
        let mut t = 0.0;
        for k in 0..=3000 {
            let (x, y) = (get_reals(&mut clean, &vrs), get_reals(&mut sensed, &vrs));
            for (j, &(_, g, _, o)) in CALIBRATION.iter().enumerate() {
                // y = (1 + g)·x + o
                let want = (1.0 + g) * x[j] + o;
                assert_eq!(y[j].to_bits(), want.to_bits(), "cable {cable} step {k}: {}", REAL_OUTPUTS[j]);
            }
            assert_eq!(bits(&y[7..]), bits(&x[7..]), "cable {cable} step {k}: the truth outputs moved");
            let limited = |s: &mut Fmu2Instance| {
                let mut b = [false];
                let st = s.get_boolean(&[m_limited], &mut b);
                assert_ok(s, st, "fmi2GetBoolean(m_limited)");
                b[0]
            };
            assert_eq!(limited(&mut clean), limited(&mut sensed), "cable {cable} step {k}: m_limited");
            for s in [&mut clean, &mut sensed] {
                drive(inputs, 0.0)(s, t);
                let st = s.do_step(t, H);
                assert_ok(s, st, "fmi2DoStep");
            }
            t += H;
        }
        let speed = vrs[8];
        assert!(get_real(&mut clean, speed) > 10.0, "cable {cable}: the drive never turned the rotor");
    }
}

#[test]
fn with_noise_and_an_adc_each_measurement_is_the_adc_of_gain_times_truth_plus_offset_plus_the_same_noise() {
    let fmu = open_plant();
    let vrs = output_vrs(&fmu);
    const BITS: i32 = 16; // codes of 1.5 mA and 31 mV: a gain or offset in the wrong place moves them
    for cable in [0, 1] {
        let seed = [("noise_seed", 9), ("cable_model", cable)];
        let mut clean = ready_at(&fmu, "clean", 0.0, &[], &seed[1..]);
        let mut noisy = ready_at(&fmu, "noisy", 0.0, &NOISE, &seed);
        let mut sensed = ready_at(
            &fmu,
            "calibrated noisy ADC",
            0.0,
            &[&NOISE[..], &calibration()].concat(),
            &[seed[0], seed[1], ("adc_bits", BITS)],
        );
        let inputs = Inputs::of(&fmu);
        let mut t = 0.0;
        for k in 0..=2000 {
            let (x, xn, y) = (get_reals(&mut clean, &vrs), get_reals(&mut noisy, &vrs), get_reals(&mut sensed, &vrs));
            for (j, &(_, g, _, o)) in CALIBRATION.iter().enumerate() {
                // σ·n from the error-free noisy instance (the same stream), exact to an ulp of x:
                // far below a code, so the ADC's code is exact
                let sigma_n = xn[j] - x[j];
                // y = ADC((1 + g)·x + o + σ·n)
                let want = adc((1.0 + g) * x[j] + o + sigma_n, full_scale(j), BITS as u32);
                assert_eq!(y[j].to_bits(), want.to_bits(), "cable {cable} step {k}: {}", REAL_OUTPUTS[j]);
                assert!(sigma_n != 0.0, "cable {cable} step {k}: {} carries no noise", REAL_OUTPUTS[j]);
            }
            assert_eq!(bits(&y[7..]), bits(&x[7..]), "cable {cable} step {k}: the truth outputs moved");
            for s in [&mut clean, &mut noisy, &mut sensed] {
                drive(inputs, 0.0)(s, t);
                let st = s.do_step(t, H);
                assert_ok(s, st, "fmi2DoStep");
            }
            t += H;
        }
    }
}
