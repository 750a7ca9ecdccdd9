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
use csifoc::sim::{LoopTrace, SimConfig, simulate};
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

/// Run 6154 of the demanding study (tests/data/monte-carlo-demanding-failed/) with the
/// sensor noise of `noise_seed`.
fn heavy_rotor_far_from_the_first_vector(noise_seed: u32) -> SimConfig {
    let mut c = demanding(SimConfig::default());
    let p = &mut c.plant;
    (p.r_c, p.l_c, p.c_c, p.psi_f) =
        (17.486344293260284, 0.010632444335097805, 1.1643619141475142e-7, 0.7158722150015845);
    (p.j, p.k_pump, p.t_break) = (0.19662676383241615, 0.016199455823686194, 4.129491998724275);
    (p.theta0, p.v_grid, p.noise_seed) = (-2.0720531523577734, 499.504991273547, noise_seed);
    (p.gain_error_i_a, p.gain_error_i_b, p.gain_error_i_c) =
        (0.007401421125226345, -0.01704399375264841, -0.011447859985395619);
    (p.gain_error_v_a, p.gain_error_v_b, p.gain_error_v_c) =
        (0.010506823644970895, 0.01639310757441471, 0.006658650534376056);
    (p.offset_i_a, p.offset_i_b, p.offset_i_c) = (-0.09066445481499064, -0.40478211086064286, 0.2527433850567151);
    (p.offset_v_a, p.offset_v_b, p.offset_v_c) = (-0.5195911933105446, -4.6220685708191445, -3.883781120672447);
    (p.gain_error_i_dc, p.offset_i_dc) = (-0.005940562306749744, -0.4252365614060927);
    c.load_torque = vec![(0.0, 0.25184533992939384)];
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
    // Run 6154 of the demanding study (tests/data/monte-carlo-demanding-failed/): a heavy
    // rotor (J ×2.6) with twice the breakaway torque, 151° from the first align vector,
    // that has not reached it when the vector would turn; without the first step's park
    // check it may stop opposite theta_align and fault in I-f. Whether it does depends on
    // the sensor noise: with the ziggurat noise (25 Dec 2026) it faults for 5 of the noise
    // seeds 1–39 (2, 10, 17, 23, 26) and starts with the study's own seed, so these cases
    // use noise seed 2; with the park checks it starts for all of them.
    for (extend, name) in [
        (None, "heavy rotor far from the first vector"),
        (Some(0.0), "heavy rotor far from the first vector, no park checks"),
    ] {
        let mut c = heavy_rotor_far_from_the_first_vector(2);
        if let Some(t) = extend {
            c.controller.t_align_extend = t;
        }
        v.push((name.into(), c));
    }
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
    trace: LoopTrace,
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

fn last_mode(tr: &LoopTrace) -> Mode {
    Mode::from_i32(*tr.mode.last().unwrap() as i32).unwrap()
}

fn restarts(tr: &LoopTrace) -> Vec<&ControllerEvent> {
    tr.events.iter().filter(|e| matches!(e, ControllerEvent::Restart { .. })).collect()
}

fn faults(tr: &LoopTrace) -> Vec<&ControllerEvent> {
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
        // (t_align = 0.5 s, later by the time the park checks held align; achieved: at
        // most 0.051 s, the first step's wait for a J ×3 rotor that was still swinging)
        let seq = tr.mode_sequence();
        assert_eq!(seq[1].1, Mode::If, "{}: {seq:?}", r.name);
        assert!((0.5 - 1e-3..0.575).contains(&seq[1].0), "{}: I-f started at {} s: {seq:?}", r.name, seq[1].0);
        let k = tr.time.iter().position(|&t| t >= seq[1].0 - 1e-3).unwrap();
        let (n, theta) = (tr.speed[k], tr.theta_e[k].to_degrees());
        assert!(n.abs() < 0.5, "{}: {n} rpm at the end of align", r.name);
        assert!(theta.abs() < 4.0, "{}: parked at {theta} deg, not at theta_align", r.name);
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
    let t_if =
        tr.mode_sequence().iter().find(|&&(t, m)| t > t_restart && m == Mode::If).expect("I-f after the restart").0;
    let k = tr.time.iter().position(|&t| t >= t_if - 1e-3).unwrap();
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

/// Runs every scenario file of `tests/data/<folder>` through the FMUs (as the study wrote
/// them) and checks each ends sensorless without a restart, within the given bounds;
/// `achieved` (the figures of 25 Dec 2026, with the ziggurat noise) goes into the messages.
fn run_failed_draws(folder: &str, count: usize, dn_t23_max: f64, angle_max: f64, achieved: &str) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(folder);
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert_eq!(files.len(), count, "{files:?}");
    for f in files {
        let sc = Scenario::load(&f).unwrap_or_else(|e| panic!("{e}"));
        let runs = study::run(&sc, &packager::fmu_dir(), &mut |_, _| {}).unwrap();
        let r = &runs[0];
        let m = r.metrics.unwrap();
        let mode = *r.trace.column("controller.mode").unwrap().last().unwrap();
        let restarts = *r.trace.column("controller.restarts").unwrap().last().unwrap();
        let name = f.file_name().unwrap().to_string_lossy();
        assert_eq!((mode, restarts), (6.0, 0.0), "{name}: mode and restarts at 5 s");
        assert!(m.dn_t23 <= dn_t23_max, "{name}: dn_t23 {} rpm (achieved: {achieved})", m.dn_t23);
        assert!(m.angle_err_deg <= angle_max, "{name}: angle {} deg (achieved: {achieved})", m.angle_err_deg);
    }
}

/// The draws of scenarios/monte-carlo.toml that failed before issue 19 (97.1 %), as the
/// study wrote them: the five worst (faults, the rotor within 0.05 rad of ±π) and the
/// four worst by dn_t23 that reached sensorless (heavy rotor, light pump; 26–55 rpm).
#[test]
fn the_draws_the_1000_pump_study_failed_before_now_pass_through_the_fmus() {
    run_failed_draws("monte-carlo-failed", 9, 0.8, 0.75, "dn_t23 <= 0.38 rpm, angle <= 0.51 deg");
}

/// The draws of scenarios/monte-carlo-demanding.toml that failed on the way (the study's
/// `worst/` files): light rotors on light pumps that drifted 17–21 rpm in terminal 2 with
/// its fixed current (`drift-*`), terminal-3 searches that ended 4.5–8° off after the
/// plain climb from a light pump's 80° (`angle-*`), and heavy rotors with a large
/// breakaway torque that stopped on their way to the first align vector, ended opposite
/// the second and faulted (`fault-*`).
#[test]
fn the_draws_the_demanding_study_failed_now_pass_through_the_fmus() {
    run_failed_draws("monte-carlo-demanding-failed", 8, 5.0, 0.65, "dn_t23 <= 4.71 rpm, angle <= 0.32 deg");
}

#[test]
fn the_second_align_step_waits_until_the_rotor_has_parked_at_the_first() {
    let held = run("heavy rotor far from the first vector");
    let tr = &held.trace;
    let waited = tr.events.iter().any(|e| {
        matches!(e, ControllerEvent::GuardWaiting { what, .. } if what.contains("rotor not parked at the first align vector"))
    });
    assert!(waited, "no wait at the first vector: {:#?}", tr.events);
    assert!(faults(tr).is_empty() && restarts(tr).is_empty(), "{:#?}", tr.events);
    assert_eq!(last_mode(tr), Mode::Sensorless, "{:?}", tr.mode_sequence());
    // and without the park checks the same rotor faults (the check is what starts it)
    let unchecked = &run("heavy rotor far from the first vector, no park checks").trace;
    assert!(!faults(unchecked).is_empty(), "{:?}", unchecked.mode_sequence());
    // with the checks it starts whatever the noise: the seeds 1–12 (without them, 2 and 10
    // fault)
    for seed in 1..=12 {
        let tr = simulate(&heavy_rotor_far_from_the_first_vector(seed)).unwrap();
        assert!(faults(&tr).is_empty() && restarts(&tr).is_empty(), "noise seed {seed}: {:#?}", tr.events);
        assert_eq!(last_mode(&tr), Mode::Sensorless, "noise seed {seed}: {:?}", tr.mode_sequence());
    }
}
