//! The startup that never fails (docs/design.md §4.5–§4.7): a rotor standing opposite the
//! align vector, heavy rotors on light pumps, the automatic restart, and the noise tuning,
//! on the averaged and on the demanding plant, with the controller's defaults. Closed
//! loop without FMI (`csifoc::sim`); the draws the 1000-pump study failed before run
//! through the FMUs as the study wrote them (`tests/data/monte-carlo-failed/`).
//!
//! Every case is simulated once (in parallel threads) and shared by the tests below.

use csifoc::controller::{ControllerEvent, FaultCode, Mode};
use csifoc::master::scenario::Scenario;
use csifoc::metrics::{StartupMetrics, Timeline};
use csifoc::plant::{CableModel, InverterModel, RectifierModel};
use csifoc::sim::{SimConfig, Trace, simulate};
use csifoc::{packager, study};
use std::f64::consts::PI;
use std::sync::OnceLock;

/// The demanding plant of the demanding study (scenarios/monte-carlo-demanding.toml):
/// switched CSI, 6-pulse rectifier, pi cable, 0.5 % noise of the 50 A / 1000 V full
/// scales, 12-bit ADCs. The controller keeps its defaults.
fn demanding(mut c: SimConfig) -> SimConfig {
    c.plant.inverter_model = InverterModel::Switched;
    c.plant.rectifier_model = RectifierModel::SixPulse;
    c.plant.cable_model = CableModel::Pi;
    c.plant.noise_i = 0.005 * c.plant.i_fs;
    c.plant.noise_v = 0.005 * c.plant.v_fs;
    c.plant.adc_bits = 12;
    c
}

/// Rotor angles within 1e-3 rad of ±π: opposite the align vector of the paper's one-step
/// alignment (`theta_align` = 0), where it gives no torque.
const OPPOSITE: [f64; 2] = [PI - 9e-4, -PI + 9e-4];

/// Every case: the opposite-angle starts on both plants with J ×2 and ×3, the held rotor
/// that is freed (restart), and its twin without restarts.
fn cases() -> Vec<(String, SimConfig)> {
    let mut v = Vec::new();
    for (plant, make) in [("averaged", (|c| c) as fn(SimConfig) -> SimConfig), ("demanding", demanding)] {
        for theta0 in OPPOSITE {
            for j in [2.0, 3.0] {
                let mut c = make(SimConfig::default());
                c.plant.theta0 = theta0;
                c.plant.j *= j;
                v.push((format!("{plant} theta0 {theta0:+.4} J x{j}"), c));
            }
        }
    }
    // A rotor held by a breakaway torque of 200 N·m (a blocked pump) loses synchronism in
    // I-f; lowered to the nominal 2.2 N·m at 2 s, during the first restart's wait, it
    // starts on that restart.
    let mut held = SimConfig::default();
    held.plant.t_break = 200.0;
    held.t_break = vec![(2.0, 2.2)];
    held.stop_time = 8.0;
    v.push(("held then freed".into(), held.clone()));
    let mut no_restart = held;
    no_restart.controller.restart_attempts = 0;
    v.push(("held then freed, no restarts".into(), no_restart));
    let quiet = SimConfig { stop_time: 0.6, ..SimConfig::default() };
    v.push(("exact sensors, align".into(), quiet.clone()));
    let mut noisy = demanding(quiet);
    noisy.plant.offset_i_a = 0.4;
    noisy.plant.offset_v_b = -8.0;
    v.push(("noisy sensors with offsets, align".into(), noisy));
    v
}

/// A simulated case with its figures.
struct Run {
    name: String,
    trace: Trace,
    m: StartupMetrics,
}

fn runs() -> &'static [Run] {
    static RUNS: OnceLock<Vec<Run>> = OnceLock::new();
    RUNS.get_or_init(|| {
        let cases = cases();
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
    runs().iter().find(|r| r.name == name).unwrap_or_else(|| panic!("no case {name}"))
}

fn last_mode(tr: &Trace) -> Mode {
    Mode::from_i32(*tr.mode.last().unwrap() as i32).unwrap()
}

fn restarts(tr: &Trace) -> Vec<&ControllerEvent> {
    tr.events.iter().filter(|e| matches!(e, ControllerEvent::Restart { .. })).collect()
}

fn faults(tr: &Trace) -> Vec<&ControllerEvent> {
    tr.events.iter().filter(|e| matches!(e, ControllerEvent::Fault { .. })).collect()
}

#[test]
fn a_rotor_standing_opposite_the_align_vector_starts_without_a_fault_or_a_retry_whatever_its_inertia() {
    let mut worst: f64 = 0.0;
    for r in runs().iter().filter(|r| r.name.contains("theta0")) {
        let tr = &r.trace;
        assert!(faults(tr).is_empty() && restarts(tr).is_empty(), "{}: {:#?}", r.name, tr.events);
        assert_eq!(last_mode(tr), Mode::Sensorless, "{}: {:?}", r.name, tr.mode_sequence());
        let n_end = *tr.speed.last().unwrap();
        assert!((n_end - 300.0).abs() < 1.0, "{}: {n_end} rpm at 5 s", r.name);
        assert!(r.m.dn_t23 <= 11.0, "{}: dn_t23 {} rpm (the paper's 11)", r.name, r.m.dn_t23);
        worst = worst.max(r.m.dn_t23);
    }
    // achieved: 0.18 rpm on the averaged plant, 2.3 rpm on the demanding one (22 Dec 2026)
    assert!(worst <= 3.5, "worst dn_t23 {worst} rpm of the opposite-angle starts (achieved 2.3)");
}

#[test]
fn the_rotor_parks_at_the_align_angle_before_i_f_starts() {
    for r in runs().iter().filter(|r| r.name.contains("theta0")) {
        let tr = &r.trace;
        // at the end of align (0.5 s) the rotor is at rest at theta_align = 0, within the
        // angle at which the align torque falls below T_break (2.9° at i_start)
        let k = tr.time.iter().position(|&t| t >= 0.499).unwrap();
        let (n, theta) = (tr.speed[k], tr.theta_e[k].to_degrees());
        assert!(n.abs() < 0.5, "{}: {n} rpm at the end of align", r.name);
        assert!(theta.abs() < 4.0, "{}: parked at {theta} deg, not at theta_align", r.name);
        let seq = tr.mode_sequence();
        assert_eq!((seq[1].1, (seq[1].0 - 0.5).abs() < 1e-3), (Mode::If, true), "{}: {seq:?}", r.name);
    }
}

#[test]
fn a_held_rotor_faults_restarts_after_the_delay_from_another_angle_and_starts_once_freed() {
    let tr = &run("held then freed").trace;
    let f = faults(tr);
    assert_eq!(f.len(), 1, "{:#?}", tr.events);
    assert!(matches!(f[0], ControllerEvent::Fault { code: FaultCode::LossOfSync, .. }), "{f:?}");
    let rs = restarts(tr);
    assert_eq!(rs.len(), 1, "{:#?}", tr.events);
    let (t_fault, t_restart) = match (f[0], rs[0]) {
        (ControllerEvent::Fault { time: tf, .. }, ControllerEvent::Restart { time: tr_, attempt, of, after }) => {
            assert_eq!((*attempt, *of, *after), (1, 3, FaultCode::LossOfSync));
            (*tf, *tr_)
        }
        _ => unreachable!(),
    };
    assert!((t_restart - t_fault - 1.0).abs() < 1e-3, "restart {t_restart} s after the fault at {t_fault} s");
    let text = rs[0].to_string();
    assert!(text.contains("automatic restart 1 of 3 after fault 1"), "{text}");
    // the restart aligned 120° further on: the virtual frame starts 90° behind that
    let k = tr.time.iter().position(|&t| t >= t_restart + 0.49).unwrap();
    let align = (tr.theta_e[k].to_degrees() - 120.0 + 180.0).rem_euclid(360.0) - 180.0;
    assert!(align.abs() < 4.0, "parked {align} deg from 120 deg after the restart");
    assert_eq!(last_mode(tr), Mode::Sensorless, "{:?}", tr.mode_sequence());
    assert!((tr.speed.last().unwrap() - 300.0).abs() < 1.0);
    // without restarts the same rotor stays in fault
    let tr = &run("held then freed, no restarts").trace;
    assert!(restarts(tr).is_empty());
    assert_eq!(last_mode(tr), Mode::Fault);
}

#[test]
fn the_calibration_finds_no_noise_on_exact_sensors_and_leaves_the_estimator_off() {
    let tr = &run("exact sensors, align").trace;
    let cal: Vec<String> =
        tr.events.iter().filter(|e| matches!(e, ControllerEvent::Calibration { .. })).map(|e| e.to_string()).collect();
    assert_eq!(cal.len(), 1, "{:#?}", tr.events);
    assert!(cal[0].contains("noise 0.0000 A, 0.000 V") && cal[0].contains("estimator off"), "{}", cal[0]);
}

#[test]
fn the_calibration_measures_the_offsets_and_the_noise_and_turns_the_estimator_on() {
    let tr = &run("noisy sensors with offsets, align").trace;
    let cal = tr
        .events
        .iter()
        .find_map(|e| match e {
            ControllerEvent::Calibration { detail, .. } => Some(detail.clone()),
            _ => None,
        })
        .unwrap();
    assert!(cal.contains("estimator on"), "{cal}");
    // 200 samples of σ = 0.25 A / 5 V: the offsets within 3σ/√200 of the truth
    let number_after = |key: &str| -> f64 {
        let at = cal.find(key).unwrap_or_else(|| panic!("{key} in {cal}")) + key.len();
        cal[at..].split([',', ' ', ';']).find(|s| !s.is_empty()).unwrap().parse().unwrap()
    };
    let (i_a, v_b) = (number_after("offsets i_a "), number_after("v_b "));
    assert!((i_a - 0.4).abs() < 3.0 * 0.25 / 200f64.sqrt(), "offset i_a {i_a} A, true 0.4");
    assert!((v_b + 8.0).abs() < 3.0 * 5.0 / 200f64.sqrt(), "offset v_b {v_b} V, true -8");
    let sigma_i = number_after("noise ");
    assert!((sigma_i - 0.25).abs() < 0.05, "current noise {sigma_i} A, true 0.25 A");
}

/// The draws of scenarios/monte-carlo.toml that failed before issue 19 (97.1 %), as the
/// study wrote them: the five worst (faults, the rotor within 0.05 rad of ±π) and the
/// four worst by dn_t23 that reached sensorless (heavy rotor, light pump; 26–55 rpm).
#[test]
fn the_draws_the_1000_pump_study_failed_before_now_pass_through_the_fmus() {
    let dir = packager::repo_root().join("tests/data/monte-carlo-failed");
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert_eq!(files.len(), 9, "{files:?}");
    for f in files {
        let sc = Scenario::load(&f).unwrap_or_else(|e| panic!("{e}"));
        let runs = study::run(&sc, &packager::fmu_dir(), &mut |_, _| {}).unwrap();
        let r = &runs[0];
        let m = r.metrics.unwrap();
        let mode = *r.trace.column("controller.mode").unwrap().last().unwrap();
        let restarts = *r.trace.column("controller.restarts").unwrap().last().unwrap();
        let name = f.file_name().unwrap().to_string_lossy();
        assert_eq!((mode, restarts), (6.0, 0.0), "{name}: mode and restarts at 5 s");
        // achieved: dn_t23 at most 0.48 rpm, angle at most 0.50° (22 Dec 2026)
        assert!(m.dn_t23 <= 1.0, "{name}: dn_t23 {} rpm (was 26–300; achieved <= 0.5)", m.dn_t23);
        assert!(m.angle_err_deg <= 0.75, "{name}: angle {} deg (achieved <= 0.50)", m.angle_err_deg);
    }
}
