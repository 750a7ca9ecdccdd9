//! Closed-loop tests of the controller on the plant, without FMI (docs/design.md §5).
//!
//! Every case is simulated once (in parallel threads) and shared by the tests below.
//! `cargo test --release --test closed_loop -- --nocapture` prints the figures table.

use csifoc::controller::{
    Controller, ControllerEvent, ControllerInputs, ControllerParams, FaultCode, Mode, Transition,
};
use csifoc::metrics::{StartupMetrics, Timeline};
use csifoc::plant::{InverterModel, Plant, PlantInputs, PlantParams, RectifierModel};
use csifoc::sim::{LoopTrace, NoiseConfig, SimConfig, simulate};
use std::sync::OnceLock;

/// A simulated case with its figures.
struct Run {
    name: String,
    trace: LoopTrace,
    m: StartupMetrics,
}

/// Robustness variations of DESIGN/brief: plant parameters differ, the controller keeps
/// its nominal estimates.
fn robustness_cases() -> Vec<(String, SimConfig)> {
    let base = SimConfig::default();
    let mut v = Vec::new();
    for th in [0.0, 1.0, 2.0, 3.0, -2.0] {
        let mut c = base.clone();
        c.plant.theta0 = th;
        v.push((format!("theta0 = {th}"), c));
    }
    let scaled = |f: fn(&mut PlantParams, f64), k: f64| {
        let mut c = base.clone();
        f(&mut c.plant, k);
        c
    };
    for k in [0.7, 1.3] {
        v.push((format!("R_c x{k}"), scaled(|p, k| p.r_c *= k, k)));
    }
    for k in [0.9, 1.1] {
        v.push((format!("psi_f x{k}"), scaled(|p, k| p.psi_f *= k, k)));
    }
    for k in [0.5, 2.0] {
        v.push((format!("J x{k}"), scaled(|p, k| p.j *= k, k)));
    }
    for k in [0.5, 1.5] {
        v.push((format!("k_pump x{k}"), scaled(|p, k| p.k_pump *= k, k)));
    }
    let mut c = base.clone();
    c.noise = Some(NoiseConfig::default());
    v.push(("noise 0.5 %".into(), c));
    v
}

/// Cable resistance factors of the R_c sweep (issue 10: a cable between a cold and a hot
/// well, or longer or shorter than its datasheet).
const R_C_SWEEP: [f64; 4] = [0.5, 0.7, 1.3, 1.5];

/// The R_c sweep with the controller's `R_est` at nominal, identification on ("R_c xk")
/// and off ("R_c xk, R_est only").
fn r_c_sweep_cases() -> Vec<(String, SimConfig)> {
    let mut v = Vec::new();
    for identify in [true, false] {
        for k in if identify { R_C_SWEEP.to_vec() } else { [R_C_SWEEP.to_vec(), vec![1.0]].concat() } {
            let mut c = SimConfig::default();
            c.plant.r_c *= k;
            c.controller.identify_r = identify;
            let name = if identify { format!("R_c x{k} id") } else { format!("R_c x{k} R_est") };
            v.push((name, c));
        }
    }
    // the known limit of the I-f stabilizer without identification (below): half its gain
    let mut c = SimConfig::default();
    c.plant.r_c *= 0.5;
    c.controller.identify_r = false;
    c.controller.if_damping *= 0.5;
    v.push(("R_c x0.5 R_est, half if_damping".into(), c));
    v
}

/// The one case of this file that does not start, on purpose: docs/design.md §4.5, "the
/// I-f stabilizer's limit".
const KNOWN_NOT_STARTING: &str = "R_c x0.5 R_est";

/// The demanding plant of issue 10: switched CSI, 6-pulse rectifier ripple, 0.5 % noise
/// of the ADC full scales (50 A, 1000 V) and 12-bit ADCs; the controller with its
/// defaults, as in `scenarios/switched.toml`: its calibration finds the noise and turns
/// the measurement estimator on, and the PLL and speed filter narrow once sensorless.
fn demanding(mut c: SimConfig) -> SimConfig {
    c.plant.inverter_model = InverterModel::Switched;
    c.plant.rectifier_model = RectifierModel::SixPulse;
    c.plant.noise_i = 0.005 * c.plant.i_fs;
    c.plant.noise_v = 0.005 * c.plant.v_fs;
    c.plant.adc_bits = 12;
    c
}

/// [`demanding`] with the noise tuning off and the estimator off: what the controller did
/// on noisy sensors before it measured their noise.
fn demanding_plant_only(c: SimConfig) -> SimConfig {
    let mut c = demanding(c);
    c.controller.noise_tuning = false;
    c.controller.estimator = false;
    c
}

/// The R_c drift after sensorless is reached: +30 % from 6 s to 36 s, run to 36 s.
fn drifting(mut c: SimConfig) -> SimConfig {
    c.stop_time = 36.0;
    c.output_interval = 1e-3;
    c.r_c_ramp = Some((6.0, 36.0, 1.3 * c.plant.r_c));
    c
}

/// Cases on the demanding plant: the method, the baseline, identification off, the R_c
/// sweep, and the drift on the averaged and the demanding plant.
fn demanding_cases() -> Vec<(String, SimConfig)> {
    let mut v = vec![("demanding".to_string(), demanding(SimConfig::default()))];
    let mut c = demanding(SimConfig::default());
    c.controller.transition = Transition::Direct;
    v.push(("demanding baseline".into(), c));
    let mut c = demanding(SimConfig::default());
    c.controller.identify_r = false;
    v.push(("demanding R_est".into(), c));
    v.push(("demanding estimator off".into(), demanding_plant_only(SimConfig::default())));
    for k in R_C_SWEEP {
        let mut c = demanding(SimConfig::default());
        c.plant.r_c *= k;
        v.push((format!("demanding R_c x{k}"), c));
    }
    v.push(("drift".into(), drifting(SimConfig::default())));
    v.push(("demanding drift".into(), drifting(demanding(SimConfig::default()))));
    v
}

/// All cases: "paper" (the method), "baseline" (direct switch), then robustness, then
/// the R_c sweep, then the demanding plant.
fn all_cases() -> Vec<(String, SimConfig)> {
    let paper = SimConfig::default();
    let mut baseline = paper.clone();
    baseline.controller.transition = Transition::Direct;
    let mut v = vec![("paper".to_string(), paper), ("baseline".to_string(), baseline)];
    v.extend(robustness_cases());
    v.extend(r_c_sweep_cases());
    v.extend(demanding_cases());
    v
}

/// The R the controller identified at the end of align, from its event.
fn identified(tr: &LoopTrace) -> Option<f64> {
    tr.events.iter().find_map(|e| match e {
        ControllerEvent::Identification { r, .. } => *r,
        _ => None,
    })
}

/// Runs every case once.
fn runs() -> &'static [Run] {
    static RUNS: OnceLock<Vec<Run>> = OnceLock::new();
    RUNS.get_or_init(|| {
        let cases = all_cases();
        std::thread::scope(|s| {
            let handles: Vec<_> = cases
                .iter()
                .map(|(name, cfg)| {
                    s.spawn(move || {
                        let trace = simulate(cfg).unwrap_or_else(|e| panic!("{name}: {e}"));
                        let m = trace.metrics(&Timeline::paper());
                        Run { name: name.clone(), trace, m }
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().expect("simulation thread")).collect()
        })
    })
}

fn run(name: &str) -> &'static Run {
    runs().iter().find(|r| r.name == name).unwrap()
}

fn last_speed(tr: &LoopTrace) -> f64 {
    *tr.speed.last().unwrap()
}

fn last_mode(tr: &LoopTrace) -> Mode {
    Mode::from_i32(*tr.mode.last().unwrap() as i32).unwrap()
}

fn faults(tr: &LoopTrace) -> Vec<&ControllerEvent> {
    tr.events.iter().filter(|e| matches!(e, ControllerEvent::Fault { .. })).collect()
}

#[test]
fn paper_scenario_follows_the_mode_sequence_at_the_design_times() {
    let r = run("paper");
    let seq = r.trace.mode_sequence();
    let modes: Vec<Mode> = seq.iter().map(|(_, m)| *m).collect();
    assert_eq!(
        modes,
        [Mode::Align, Mode::If, Mode::Compensate, Mode::Terminal2, Mode::Terminal3, Mode::Sensorless],
        "events: {:#?}",
        r.trace.events
    );
    let ts = ControllerParams::default().ts;
    for ((t, m), t_expected) in seq.iter().zip([0.0, 0.5, 2.5, 3.0, 3.5]) {
        assert!((t - t_expected).abs() < 0.5 * ts, "{m} entered at {t} s, expected {t_expected} s");
    }
    let t_sensorless = seq[5].0;
    assert!(t_sensorless > 3.5 && t_sensorless < 4.5, "sensorless entered at {t_sensorless} s");
    // No guard had to wait and nothing faulted (the one other event: R identified).
    assert!(
        r.trace.events.iter().all(|e| matches!(
            e,
            ControllerEvent::ModeChange { .. }
                | ControllerEvent::Identification { r: Some(_), .. }
                | ControllerEvent::Calibration { .. }
        )),
        "{:#?}",
        r.trace.events
    );
}

#[test]
fn paper_scenario_beats_the_paper_figures() {
    let m = &run("paper").m;
    assert!(m.dn_t23 <= 11.0, "dn_t23 = {} rpm (paper 11)", m.dn_t23);
    assert!(m.di_osc <= 0.09, "di_osc = {} A (paper 0.09)", m.di_osc);
    let t_conv = m.t_conv.expect("frames never converged");
    assert!(t_conv <= 0.7, "t_conv = {t_conv} s (paper 0.7)");
}

/// The aimed figures (dn_t23 <= 5 rpm, di_osc <= 0.05 A, t_conv <= 0.5 s, angle_err <= 1°)
/// and issue 19's no-regression ones (dn_t23 <= 0.35 rpm, t_conv <= 0.30 s, angle <=
/// 0.01°) are reached with room; the bounds sit near what the run achieves (22 Dec 2026,
/// in the messages), so a regression shows long before an aim is missed.
#[test]
fn paper_scenario_reaches_the_aimed_figures() {
    let m = &run("paper").m;
    assert!(m.dn_t23 <= 0.35, "dn_t23 = {} rpm (achieved 0.33; aim 5)", m.dn_t23);
    assert!(m.di_osc <= 1e-8, "di_osc = {} A (achieved 3.2e-9, the numerical floor; aim 0.05)", m.di_osc);
    assert!(m.t_conv.unwrap() <= 0.15, "t_conv = {:?} s (achieved 0.111; aim 0.5)", m.t_conv);
    assert!(m.angle_err_deg <= 0.01, "angle_err = {} deg (achieved 0.0064; aim 1)", m.angle_err_deg);
    // T1 → T2 with no tangible disturbance.
    assert!(m.dn_t12 <= 0.02, "dn_t12 = {} rpm (achieved 0.0091)", m.dn_t12);
}

/// The plant's stick/slip regime in the closed loop: during align the rotor breaks away,
/// swings onto the current vector (two steps, damped), stops and then stays exactly at
/// rest (speed 0.0, angle constant) until I-f starts at 0.5 s — no creep at ω ≈ 0⁺ (before
/// the regime fix it crept at about 0.001 rpm to 0.5 s). It stops at 0.445 s (the
/// damping ends at the resistance fit's window, 0.4 s).
#[test]
fn paper_scenario_rotor_parks_in_align_and_stays_exactly_at_rest_until_if() {
    let tr = &run("paper").trace;
    let in_window = |t: f64| (0.45..0.5).contains(&t);
    let moved = tr.time.iter().zip(&tr.speed).any(|(t, n)| *t < 0.45 && *n != 0.0);
    assert!(moved, "the rotor should break away and swing onto the vector during align");
    let parked: Vec<(f64, f64, f64)> =
        (0..tr.len()).filter(|&k| in_window(tr.time[k])).map(|k| (tr.time[k], tr.speed[k], tr.theta_e[k])).collect();
    assert!(parked.len() > 10, "no samples in [0.45, 0.5) s");
    let theta = parked[0].2;
    for (t, n, th) in parked {
        assert_eq!(n, 0.0, "t = {t}: the parked rotor turns at {n} rpm");
        assert_eq!(th, theta, "t = {t}: the parked rotor crept");
    }
}

#[test]
fn baseline_direct_switch_disturbs_speed_more_than_the_method() {
    let b = run("baseline");
    let modes: Vec<Mode> = b.trace.mode_sequence().iter().map(|(_, m)| *m).collect();
    assert_eq!(modes, [Mode::Align, Mode::If, Mode::Sensorless]);
    let t_switch = b.trace.mode_sequence()[2].0;
    assert!((t_switch - 3.0).abs() < 1e-6, "baseline switched at {t_switch} s");
    let method = run("paper").m.dn_switch;
    assert!(
        b.m.dn_switch > 5.0 * method,
        "baseline dn_switch {} rpm is not clearly larger than the method's {method} rpm",
        b.m.dn_switch
    );
    assert!(faults(&b.trace).is_empty(), "baseline must not trip: {:?}", faults(&b.trace));
    assert_eq!(last_mode(&b.trace), Mode::Sensorless);
}

#[test]
fn robustness_cases_reach_sensorless_at_300_rpm_with_small_angle_error() {
    let mut failures = Vec::new();
    for (name, _) in robustness_cases() {
        let r = run(&name);
        let n_end = last_speed(&r.trace);
        let mode = last_mode(&r.trace);
        if mode != Mode::Sensorless
            || (n_end - 300.0).abs() >= 5.0
            || r.m.angle_err_deg > 3.0
            || !faults(&r.trace).is_empty()
        {
            failures.push(format!(
                "{name}: mode {mode}, n(5 s) = {n_end:.2} rpm, angle_err = {:.3} deg, faults {:?}",
                r.m.angle_err_deg,
                faults(&r.trace)
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Every closed-loop case of this file but [`KNOWN_NOT_STARTING`] reaches sensorless
/// control without a fault, with finite figures; the table of all of them goes to stdout
/// (`--nocapture`) for notes.
#[test]
fn every_closed_loop_case_reaches_sensorless_with_finite_figures() {
    let bad: Vec<String> = runs()
        .iter()
        .filter(|r| r.name != KNOWN_NOT_STARTING)
        .filter(|r| {
            let m = &r.m;
            let finite = [m.dn_t12, m.dn_t23, m.dn_switch, m.di_osc, m.angle_err_deg].iter().all(|x| x.is_finite());
            !finite || last_mode(&r.trace) != Mode::Sensorless || !faults(&r.trace).is_empty()
        })
        .map(|r| format!("{}: mode {}, faults {:?}, {:?}", r.name, last_mode(&r.trace), faults(&r.trace), r.m))
        .collect();
    assert!(bad.is_empty(), "{bad:#?}");
    println!();
    println!(
        "{:<13} {:>8} {:>8} {:>9} {:>8} {:>7} {:>9} {:>9} {:>11}",
        "case", "dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err", "n(5 s)", "sensorless"
    );
    println!(
        "{:<13} {:>8} {:>8} {:>9} {:>8} {:>7} {:>9} {:>9} {:>11}",
        "", "rpm", "rpm", "rpm", "A", "s", "deg", "rpm", "at s"
    );
    for r in runs() {
        let t_s = r
            .trace
            .mode_sequence()
            .iter()
            .find(|(_, m)| *m == Mode::Sensorless)
            .map_or("-".to_string(), |(t, _)| format!("{t:.3}"));
        let m = &r.m;
        println!(
            "{:<13} {:>8.3} {:>8.3} {:>9.3} {:>8.4} {:>7} {:>9.3} {:>9.3} {:>11}",
            r.name,
            m.dn_t12,
            m.dn_t23,
            m.dn_switch,
            m.di_osc,
            m.t_conv.map_or("never".into(), |t| format!("{t:.3}")),
            m.angle_err_deg,
            last_speed(&r.trace),
            t_s
        );
    }
    assert_eq!(runs().len(), 2 + robustness_cases().len() + r_c_sweep_cases().len() + demanding_cases().len());
}

#[test]
fn on_the_switched_noisy_plant_the_method_reaches_the_paper() {
    let m = &run("demanding").m;
    println!("demanding plant: {m:?}");
    for name in ["demanding", "demanding baseline", "demanding R_est", "demanding estimator off"] {
        let r = run(name);
        assert_eq!(last_mode(&r.trace), Mode::Sensorless, "{name}");
        assert!(faults(&r.trace).is_empty(), "{name}: {:?}", faults(&r.trace));
    }
    // the paper: dn_t23 <= 11 rpm, di_osc <= 0.09 A, t_conv <= 0.7 s; issue 19's targets
    // for noise seed 0: dn_t23 <= 1.3 rpm, di_osc <= 0.06 A, t_conv <= 0.36 s. The bounds
    // sit near what the run achieves (25 Dec 2026, in the messages; docs/demanding-plant.md)
    assert!(m.dn_t23 <= 1.0, "dn_t23 = {} rpm (achieved 0.75; target 1.3)", m.dn_t23);
    assert!(m.di_osc <= 0.06, "di_osc = {} A (achieved 0.054; target 0.06)", m.di_osc);
    let t_conv = m.t_conv.expect("frames never converged");
    assert!(t_conv <= 0.2, "t_conv = {t_conv} s (achieved 0.174; target 0.36)");
    assert!(m.angle_err_deg <= 0.1, "angle_err = {} deg (achieved 0.083)", m.angle_err_deg);
    // the method's speed dip at the switch stays far below the baseline's
    assert!(run("demanding baseline").m.dn_switch > 10.0 * m.dn_switch);
}

#[test]
fn without_the_estimator_the_sensor_noise_ripples_the_motor_current_far_beyond_the_paper() {
    let on = run("demanding").m.di_osc;
    let off = run("demanding estimator off").m.di_osc;
    println!("di_osc on the demanding plant: estimator on {on:.4} A, off {off:.4} A");
    assert!(off > 0.3 && off > 5.0 * on, "estimator off {off} A, on {on} A");
}

#[test]
fn on_the_switched_noisy_plant_every_noise_realization_reaches_the_paper() {
    // other seeds of the plant's sensor noise: the paper's floor and the aimed angle hold
    // for each
    let results: Vec<(u32, StartupMetrics, bool)> = std::thread::scope(|s| {
        let handles: Vec<_> = (2..=5u32)
            .map(|seed| {
                s.spawn(move || {
                    let mut c = demanding(SimConfig::default());
                    c.plant.noise_seed = seed;
                    let tr = simulate(&c).unwrap();
                    let ok = last_mode(&tr) == Mode::Sensorless && faults(&tr).is_empty();
                    (seed, tr.metrics(&Timeline::paper()), ok)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut failures = Vec::new();
    for (seed, m, ok) in &results {
        println!(
            "noise_seed {seed}: dn_t23 {:.3} rpm, di_osc {:.4} A, t_conv {:?} s, angle_err {:.3} deg",
            m.dn_t23, m.di_osc, m.t_conv, m.angle_err_deg
        );
        if !ok || m.dn_t23 > 11.0 || m.di_osc > 0.09 || m.t_conv.is_none_or(|t| t > 0.7) || m.angle_err_deg > 0.5 {
            failures.push(format!("noise_seed {seed}: {m:?} (sensorless without fault: {ok})"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn on_the_switched_noisy_plant_r_c_from_half_to_one_and_a_half_keeps_dn_t23_within_1_rpm() {
    let nominal = run("demanding").m.dn_t23;
    let mut failures = Vec::new();
    for k in R_C_SWEEP {
        let r = run(&format!("demanding R_c x{k}"));
        println!(
            "demanding R_c x{k}: dn_t23 {:.3} rpm (nominal {nominal:.3}), R identified {:?}",
            r.m.dn_t23,
            identified(&r.trace)
        );
        if last_mode(&r.trace) != Mode::Sensorless || !faults(&r.trace).is_empty() || (r.m.dn_t23 - nominal).abs() > 1.0
        {
            failures.push(format!(
                "R_c x{k}: mode {}, dn_t23 {:.3} rpm, faults {:?}",
                last_mode(&r.trace),
                r.m.dn_t23,
                faults(&r.trace)
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn a_30_percent_cable_resistance_drift_after_sensorless_keeps_the_drive_sensorless_within_5_rpm() {
    for name in ["drift", "demanding drift"] {
        let tr = &run(name).trace;
        assert!(faults(tr).is_empty(), "{name}: {:?}", faults(tr));
        let mut worst: f64 = 0.0;
        for (k, &t) in tr.time.iter().enumerate() {
            if t >= 6.0 {
                assert_eq!(Mode::from_i32(tr.mode[k] as i32), Some(Mode::Sensorless), "{name}: mode at {t} s");
                worst = worst.max((tr.speed[k] - 300.0).abs());
            }
        }
        println!("{name}: max |n - 300| over the R_c ramp (6..36 s): {worst:.3} rpm");
        assert!(worst < 5.0, "{name}: |n - n_ref| reached {worst} rpm");
        assert!((tr.time.last().unwrap() - 36.0).abs() < 2e-3);
    }
}

#[test]
fn the_resistance_identified_at_standstill_is_the_plants_lumped_resistance() {
    let p = PlantParams::default();
    // exact sensors: the rotor still creeps onto the vector over the first 45 ms of the
    // window (its EMF is in the fit): achieved +2.7e-4 (paper), within 5e-4 over the sweep
    let mut cases: Vec<(&str, f64, f64)> = vec![("paper", p.r_s + p.r_c, 5e-4)];
    let names: Vec<String> = R_C_SWEEP.iter().map(|k| format!("R_c x{k} id")).collect();
    for (name, k) in names.iter().zip(R_C_SWEEP) {
        cases.push((name, p.r_s + k * p.r_c, 5e-4));
    }
    // 0.5 % noise on the measurements (sim's NoiseConfig): the fit averages it out; and
    // the switched plant with 0.5 % of full scale noise and 12-bit ADCs
    cases.push(("noise 0.5 %", p.r_s + p.r_c, 5e-3));
    cases.push(("demanding", p.r_s + p.r_c, 1e-2));
    for (name, r_true, tol) in cases {
        let r = identified(&run(name).trace).unwrap_or_else(|| panic!("{name}: no R identified"));
        println!("{name}: R identified {r:.5} Ohm, true {r_true:.5} Ohm ({:+.2e})", r / r_true - 1.0);
        assert!((r / r_true - 1.0).abs() < tol, "{name}: R identified {r} Ohm, true {r_true} Ohm");
    }
    // off: nothing identified, R_est used
    assert_eq!(identified(&run("R_c x1 R_est").trace), None);
}

#[test]
fn cable_resistance_from_half_to_one_and_a_half_times_nominal_keeps_dn_t23_within_1_rpm() {
    let nominal = run("paper").m.dn_t23;
    let mut failures = Vec::new();
    println!("\n{:<16} {:>10} {:>10}   (nominal dn_t23 {nominal:.3} rpm)", "case", "dn_t23", "off: R_est");
    for k in R_C_SWEEP {
        let (on, off) = (run(&format!("R_c x{k} id")), run(&format!("R_c x{k} R_est")));
        println!("{:<16} {:>10.3} {:>10.3}", format!("R_c x{k}"), on.m.dn_t23, off.m.dn_t23);
        if last_mode(&on.trace) != Mode::Sensorless || !faults(&on.trace).is_empty() {
            failures.push(format!("R_c x{k}: mode {} at 5 s, faults {:?}", last_mode(&on.trace), faults(&on.trace)));
        }
        if (on.m.dn_t23 - nominal).abs() > 1.0 {
            failures.push(format!("R_c x{k}: dn_t23 {:.3} rpm, nominal {nominal:.3} rpm", on.m.dn_t23));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Plant and controller coupled by hand, for fault injection and other master orders:
/// Gauss–Seidel (controller first, as in `sim`) or Jacobi (each FMU gets the other's
/// outputs from the previous communication point, as libcosim's fixed-step algorithm).
struct Loop {
    plant: Plant,
    ctrl: Controller,
    t: f64,
    events: Vec<ControllerEvent>,
    jacobi: bool,
    held: csifoc::controller::ControllerOutputs,
    trace: Vec<[f64; 6]>,
}

impl Loop {
    fn new() -> Loop {
        Loop::with(ControllerParams::default(), false)
    }

    fn with(params: ControllerParams, jacobi: bool) -> Loop {
        let ctrl = Controller::new(params, 0.0).unwrap();
        Loop {
            plant: Plant::new(PlantParams::default()).unwrap(),
            held: ctrl.outputs(),
            ctrl,
            t: 0.0,
            events: Vec::new(),
            jacobi,
            trace: Vec::new(),
        }
    }

    /// One communication step of 1e-4 s; `tamper` may alter the measurements.
    fn step(&mut self, enable: bool, tamper: impl Fn(&mut ControllerInputs)) {
        let h = 1e-4;
        let o = self.plant.outputs();
        let mut inp = ControllerInputs {
            i_a: o.i_a,
            i_b: o.i_b,
            i_c: o.i_c,
            v_a: o.v_a,
            v_b: o.v_b,
            v_c: o.v_c,
            i_dc: o.i_dc,
            speed_ref: 300.0,
            enable,
        };
        tamper(&mut inp);
        self.ctrl.do_step(self.t, h, &inp, &mut self.events);
        let fresh = self.ctrl.outputs();
        let c = if self.jacobi { std::mem::replace(&mut self.held, fresh) } else { fresh };
        self.trace.push([self.t, o.speed, o.i_d, o.i_q, fresh.theta_ctrl, o.theta_e]);
        let pi = PlantInputs { m_a: c.m_a, m_b: c.m_b, m_c: c.m_c, duty_dc: c.duty_dc, load_torque: 0.0 };
        self.plant.step(&pi, h);
        self.t += h;
    }
}

#[test]
fn nan_measurement_in_sensorless_latches_fault_with_zero_modulation_until_reenabled() {
    let mut lp = Loop::new();
    while lp.t < 4.2 {
        lp.step(true, |_| {});
    }
    assert_eq!(lp.ctrl.outputs().mode, Mode::Sensorless);
    lp.step(true, |inp| inp.v_b = f64::NAN);
    let o = lp.ctrl.outputs();
    assert_eq!((o.mode, o.fault), (Mode::Fault, FaultCode::InvalidInput));
    assert_eq!((o.m_a, o.m_b, o.m_c), (0.0, 0.0, 0.0));
    // Valid measurements again: the fault stays latched, the DC link is driven down.
    for _ in 0..3000 {
        lp.step(true, |_| {});
        let o = lp.ctrl.outputs();
        assert_eq!(o.mode, Mode::Fault);
        assert_eq!((o.m_a, o.m_b, o.m_c), (0.0, 0.0, 0.0));
    }
    assert!(lp.plant.outputs().i_dc < 0.01, "i_dc = {}", lp.plant.outputs().i_dc);
    // Enable false then true: a fresh start.
    lp.step(false, |_| {});
    lp.step(true, |_| {});
    assert_eq!((lp.ctrl.outputs().mode, lp.ctrl.outputs().fault), (Mode::Align, FaultCode::None));
}

#[test]
fn over_current_trips_fault_with_zero_modulation() {
    // A 40 N·m load step in sensorless drives the speed PI to its 12 A limit; the DC-link
    // current needed for it exceeds i_max = 9 A.
    let cfg = SimConfig {
        controller: ControllerParams { i_max: 9.0, iq_max: 12.0, ..ControllerParams::default() },
        stop_time: 4.6,
        load_torque: vec![(4.2, 40.0)],
        ..SimConfig::default()
    };
    let tr = simulate(&cfg).unwrap();
    let f = faults(&tr);
    assert!(
        matches!(f.first(), Some(ControllerEvent::Fault { code: FaultCode::OverCurrent, time, .. }) if *time > 4.2),
        "{f:?}"
    );
    assert_eq!(last_mode(&tr), Mode::Fault);
    assert_eq!(*tr.fault.last().unwrap(), FaultCode::OverCurrent as i32 as f64);
    assert!(tr.i_dc.last().unwrap().abs() < 0.01, "i_dc not driven down");
}

#[test]
fn controlled_stop_and_restart_reach_sensorless_again() {
    let cfg = SimConfig { stop_time: 10.5, enable: vec![(4.0, false), (6.0, true)], ..SimConfig::default() };
    let tr = simulate(&cfg).unwrap();
    let modes: Vec<(f64, Mode)> = tr.mode_sequence();
    let stop = modes.iter().find(|(_, m)| *m == Mode::Stopped).expect("no stop");
    assert!((stop.0 - 4.0).abs() < 1e-6);
    let i = tr.time.iter().position(|t| *t >= 5.9).unwrap();
    assert!(tr.speed[i].abs() < 1e-6 && tr.i_dc[i] < 1e-3, "drive not at rest before restart");
    let restart: Vec<Mode> = modes.iter().filter(|(t, _)| *t >= 6.0).map(|(_, m)| *m).collect();
    assert_eq!(restart, [Mode::Align, Mode::If, Mode::Compensate, Mode::Terminal2, Mode::Terminal3, Mode::Sensorless]);
    assert!((last_speed(&tr) - 300.0).abs() < 1.0);
}

#[test]
fn jacobi_with_delay_off_gives_the_gauss_seidel_trajectory_with_delay_on_bit_for_bit() {
    // Both apply over [t_{k+1}, t_{k+2}) the command computed from the measurements at t_k;
    // the controller computes the same command and only emits it one step earlier.
    let jacobi = ControllerParams { computation_delay: false, ..ControllerParams::default() };
    let (mut gs, mut jc) = (Loop::new(), Loop::with(jacobi, true));
    while gs.t < 5.0 - 0.5e-4 {
        gs.step(true, |_| {});
        jc.step(true, |_| {});
    }
    let bits = |lp: &Loop| lp.trace.iter().flat_map(|r| r.map(f64::to_bits)).collect::<Vec<u64>>();
    assert!(bits(&gs) == bits(&jc), "the Jacobi trajectory differs from the Gauss–Seidel one");
    assert_eq!(gs.plant.outputs().speed.to_bits(), jc.plant.outputs().speed.to_bits());
}

#[test]
fn jacobi_master_with_delay_off_reaches_the_paper_figures() {
    // A Jacobi master adds one step of delay: with computation_delay = false the loop
    // keeps one control cycle in total, as on the DSP (FMU documentation).
    let params = ControllerParams { computation_delay: false, ..ControllerParams::default() };
    let mut lp = Loop::with(params, true);
    while lp.t < 5.0 - 0.5e-4 {
        lp.step(true, |_| {});
    }
    assert_eq!(lp.ctrl.mode(), Mode::Sensorless);
    let col = |k: usize| lp.trace.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let m = csifoc::metrics::startup_metrics(&col(0), &col(1), &col(2), &col(3), &col(4), &col(5), &Timeline::paper());
    println!("Jacobi, computation_delay = false: {m:?}");
    assert!(m.dn_t23 <= 5.0 && m.di_osc <= 0.05 && m.t_conv.unwrap() <= 0.5 && m.angle_err_deg <= 1.0, "{m:?}");
}

#[test]
fn loss_of_sync_under_overload_in_if_trips_fault() {
    // 45 N·m during the I-f plateau exceeds what 7 A can hold: the rotor pulls out.
    let cfg = SimConfig { stop_time: 3.0, load_torque: vec![(2.2, 45.0)], ..SimConfig::default() };
    let tr = simulate(&cfg).unwrap();
    let f = faults(&tr);
    assert!(
        matches!(f.first(), Some(ControllerEvent::Fault { code: FaultCode::LossOfSync, time, .. }) if *time > 2.2 && *time < 2.7),
        "{f:?}"
    );
    assert_eq!(last_mode(&tr), Mode::Fault);
}

#[test]
fn terminal_switch_waits_and_says_why_when_emf_is_too_small() {
    let cfg = SimConfig {
        stop_time: 3.3,
        controller: ControllerParams { e_min_switch: 500.0, ..ControllerParams::default() },
        ..SimConfig::default()
    };
    let tr = simulate(&cfg).unwrap();
    let waits: Vec<&ControllerEvent> =
        tr.events.iter().filter(|e| matches!(e, ControllerEvent::GuardWaiting { .. })).collect();
    assert_eq!(waits.len(), 1, "{waits:?}");
    assert!(
        matches!(waits[0], ControllerEvent::GuardWaiting { time, mode: Mode::Compensate, what } if (*time - 3.0).abs() < 1e-6 && what.contains("EMF")),
        "{waits:?}"
    );
    assert_eq!(last_mode(&tr), Mode::Compensate);
}

#[test]
fn terminal_switch_waits_while_compensator_not_converged() {
    let cfg = SimConfig {
        stop_time: 3.2,
        controller: ControllerParams { comp_tol: 1e-9, ..ControllerParams::default() },
        ..SimConfig::default()
    };
    let tr = simulate(&cfg).unwrap();
    assert!(
        tr.events.iter().any(
            |e| matches!(e, ControllerEvent::GuardWaiting { mode: Mode::Compensate, what, .. } if what.contains("compensator not converged"))
        ),
        "{:?}",
        tr.events
    );
    assert_eq!(last_mode(&tr), Mode::Compensate);
}

/// Without resistance identification and with R_est twice the true resistance (R_c ×0.5),
/// the EMF the observer computes below about 100 rpm is dominated by the resistance error,
/// whose vector turns with the current: the PLL speed the I-f stabilizer feeds back then
/// leads the wrong way, the rotor's hunting grows, and I-f trips over-current (and so does
/// every restart). Half the stabilizer's gain starts it (dn_t23 17.2 rpm, 22 Dec 2026); the
/// default, with identification on, is not affected. This test pins the limit so that a
/// fix shows.
#[test]
fn without_identification_a_large_resistance_error_destabilizes_the_i_f_stabilizer_at_full_gain() {
    let full = &run(KNOWN_NOT_STARTING).trace;
    let f = faults(full);
    assert!(
        matches!(f.first(), Some(ControllerEvent::Fault { code: FaultCode::OverCurrent, .. })),
        "{KNOWN_NOT_STARTING}: expected the known over-current in I-f, got {f:?} and {:?}",
        full.mode_sequence()
    );
    let half = run("R_c x0.5 R_est, half if_damping");
    assert_eq!(last_mode(&half.trace), Mode::Sensorless, "{:?}", half.trace.mode_sequence());
    assert!(faults(&half.trace).is_empty(), "{:?}", faults(&half.trace));
    assert!(half.m.dn_t23 <= 20.0, "half if_damping: dn_t23 {} rpm (achieved 17.2)", half.m.dn_t23);
}
