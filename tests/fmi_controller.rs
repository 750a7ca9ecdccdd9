//! The controller FMU through FMI, as an importer sees it: its state survives a
//! serialization round trip mid-startup, a plant's serialized state is refused as foreign,
//! a communication step of Ts/2 gives the same closed loop as Ts, outputs change only at
//! sample instants, and its parameters follow the generic rules. Needs the FMUs from
//! `cargo run --release -- build`.

mod common;

use common::*;
use csifoc::fmi2::Status;
use csifoc::fmi2_import::Fmu2Instance;
use csifoc::master::Fmu;

const TS: f64 = 1e-4;
const MEASURED: [&str; 7] = ["i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc"];
const MODULATION: [&str; 4] = ["m_a", "m_b", "m_c", "duty_dc"];
const WATCHED: [&str; 8] = ["m_a", "m_b", "duty_dc", "theta_ctrl", "theta_est", "speed_est", "iq_ref", "i_dc_ref"];

struct Loop {
    ctrl: Fmu2Instance,
    plant: Fmu2Instance,
    measured: (Vec<u32>, Vec<u32>),
    modulation: (Vec<u32>, Vec<u32>),
    t: f64,
}

fn vrs(fmu: &Fmu, names: &[&str]) -> Vec<u32> {
    names.iter().map(|n| vr(fmu, n)).collect()
}

impl Loop {
    fn new(cf: &Fmu, pf: &Fmu) -> Loop {
        Loop::with_plant(cf, pf, &[])
    }

    /// A loop whose plant has these real parameters set (besides h_max).
    fn with_plant(cf: &Fmu, pf: &Fmu, plant_params: &[(&str, f64)]) -> Loop {
        // h_max = Ts/2: the plant's internal steps do not depend on a communication step
        // of Ts or Ts/2 (the default h_max = Ts would take one step of Ts, or two of Ts/2)
        let params = [&[("h_max", TS / 2.0)], plant_params].concat();
        let (mut ctrl, plant) = (instantiate(cf, "controller"), ready_with(pf, "plant", &params));
        initialize(&mut ctrl);
        Loop {
            ctrl,
            plant,
            measured: (vrs(pf, &MEASURED), vrs(cf, &MEASURED)),
            modulation: (vrs(cf, &MODULATION), vrs(pf, &MODULATION)),
            t: 0.0,
        }
    }

    /// Gauss–Seidel, controller first, `n` communication steps of `h`.
    fn run(&mut self, h: f64, n: usize) {
        for _ in 0..n {
            let y = get_reals(&mut self.plant, &self.measured.0);
            set_reals(&mut self.ctrl, &self.measured.1, &y);
            let st = self.ctrl.do_step(self.t, h);
            assert_ok(&self.ctrl, st, "controller fmi2DoStep");
            let u = get_reals(&mut self.ctrl, &self.modulation.0);
            set_reals(&mut self.plant, &self.modulation.1, &u);
            let st = self.plant.do_step(self.t, h);
            assert_ok(&self.plant, st, "plant fmi2DoStep");
            self.t += h;
        }
    }
}

fn watched(s: &mut Fmu2Instance, fmu: &Fmu) -> Vec<u64> {
    bits(&get_reals(s, &vrs(fmu, &WATCHED)))
}

#[test]
fn a_serialized_controller_state_continues_bit_identically_in_a_fresh_instance() {
    let (cf, pf) = (open(CONTROLLER_FMU), open_plant());
    let mut a = Loop::new(&cf, &pf);
    a.run(TS, 6_000); // 0.6 s: in I-f, observer and PLL running
    let (cs, ps) = (a.ctrl.get_state().unwrap(), a.plant.get_state().unwrap());
    let (cb, pb) = (a.ctrl.serialize_state(&cs).unwrap(), a.plant.serialize_state(&ps).unwrap());
    let t_saved = a.t;
    a.run(TS, 2_000);
    let expect = watched(&mut a.ctrl, &cf);

    let mut b = Loop::new(&cf, &pf);
    let (cs2, ps2) = (b.ctrl.deserialize_state(&cb).unwrap(), b.plant.deserialize_state(&pb).unwrap());
    let st = b.ctrl.set_state(&cs2);
    assert_ok(&b.ctrl, st, "controller fmi2SetFMUstate");
    let st = b.plant.set_state(&ps2);
    assert_ok(&b.plant, st, "plant fmi2SetFMUstate");
    b.t = t_saved;
    b.run(TS, 2_000);
    assert_eq!(watched(&mut b.ctrl, &cf), expect);
    for (s, st) in [(&mut a.ctrl, cs), (&mut b.ctrl, cs2)] {
        let r = s.free_state(st);
        assert_ok(s, r, "fmi2FreeFMUstate");
    }
}

#[test]
fn r_identified_is_0_during_align_then_the_plants_lumped_resistance_and_logged() {
    let (cf, pf) = (open(CONTROLLER_FMU), open_plant());
    let r_identified = vr(&cf, "R_identified");
    let (r_s, r_c) = (2.16, 11.76 * 1.4); // the cable 40 % above nominal, R_est at nominal
    let mut l = Loop::with_plant(&cf, &pf, &[("R_c", r_c)]);
    let st = l.ctrl.set_debug_logging(true, &["logEvents"]);
    assert_ok(&l.ctrl, st, "fmi2SetDebugLogging(logEvents)");
    l.run(TS, 4_000); // 0.4 s: still in align
    assert_eq!(get_real(&mut l.ctrl, r_identified), 0.0);
    l.run(TS, 2_000); // 0.6 s: in I-f
    let r = get_real(&mut l.ctrl, r_identified);
    // the rotor still creeps onto the vector early in the window: achieved +2.1e-4
    assert!((r / (r_s + r_c) - 1.0).abs() < 5e-4, "R_identified = {r} Ohm, true {} Ohm", r_s + r_c);
    assert!(log_contains(&l.ctrl, "R identified at standstill"), "{}", l.ctrl.log().text());
}

#[test]
fn a_plant_state_is_refused_by_the_controller_as_belonging_to_another_fmu() {
    let (cf, pf) = (open(CONTROLLER_FMU), open_plant());
    let mut plant = ready(&pf);
    let st = plant.get_state().unwrap();
    let bytes = plant.serialize_state(&st).unwrap();
    let mut ctrl = instantiate(&cf, "controller");
    initialize(&mut ctrl);
    assert_eq!(ctrl.deserialize_state(&bytes).err(), Some(Status::Error));
    assert!(log_contains(&ctrl, "belongs to another FMU"), "{}", ctrl.log().text());
}

#[test]
fn a_communication_step_of_half_the_sample_period_gives_the_same_closed_loop() {
    let (cf, pf) = (open(CONTROLLER_FMU), open_plant());
    let (mut a, mut b) = (Loop::new(&cf, &pf), Loop::new(&cf, &pf));
    a.run(TS, 8_000);
    b.run(TS / 2.0, 16_000);
    assert_eq!(watched(&mut a.ctrl, &cf), watched(&mut b.ctrl, &cf));
    let speed = vr(&pf, "speed");
    assert_eq!(get_real(&mut a.plant, speed).to_bits(), get_real(&mut b.plant, speed).to_bits());
}

#[test]
fn outputs_change_only_at_sample_instants() {
    let (cf, pf) = (open(CONTROLLER_FMU), open_plant());
    let mut l = Loop::new(&cf, &pf);
    l.run(TS, 7_000); // in I-f at 0.7 s
    for _ in 0..20 {
        l.run(TS / 4.0, 1); // contains the sample instant
        let at_sample = watched(&mut l.ctrl, &cf);
        l.run(TS / 4.0, 3); // no sample instant in these
        assert_eq!(watched(&mut l.ctrl, &cf), at_sample);
    }
}

#[test]
fn controller_parameters_follow_the_generic_rules() {
    let cf = open(CONTROLLER_FMU);
    let mut s = instantiate(&cf, "controller");
    // out of its declared range: refused at the set, nothing changed
    let m_target = vr(&cf, "m_target");
    let st = s.set_real(&[m_target], &[1.5]);
    expect_error(&s, st, &["m_target", "above its maximum"], "m_target = 1.5");
    // inconsistent but individually valid: refused at initialization, naming the parameter
    set_reals(&mut s, &[vr(&cf, "t_terminal3")], &[2.0]);
    let st = s.setup_experiment(None, 0.0, None);
    assert_ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    assert_ok(&s, st, "fmi2EnterInitializationMode");
    let st = s.exit_initialization_mode();
    expect_error(&s, st, &["fmi2ExitInitializationMode", "t_terminal3"], "t_terminal3 before t_terminal2");
    // a fixed parameter after initialization
    let mut s = instantiate(&cf, "controller");
    initialize(&mut s);
    let st = s.set_real(&[vr(&cf, "R_est")], &[10.0]);
    expect_error(&s, st, &["R_est", "fixed parameter"], "R_est after initialization");
    // inputs may be set between steps: speed_ref and enable
    set_reals(&mut s, &[vr(&cf, "speed_ref")], &[450.0]);
    let st = s.set_boolean(&[vr(&cf, "enable")], &[false]);
    assert_ok(&s, st, "fmi2SetBoolean(enable)");
    let st = s.do_step(0.0, TS);
    assert_ok(&s, st, "fmi2DoStep");
    assert_eq!(get_integer(&mut s, vr(&cf, "mode")), 0, "enable = false keeps the drive stopped");
}

/// A loop gain retuned during the run takes effect at the next sample and the run goes on
/// from the same state: the speed PI's gain set at 4 s leaves the outputs of the last
/// sample as they are, changes the torque current at the next one, and the drive stays at
/// 300 rpm with the softer loop.
#[test]
fn a_speed_gain_retuned_mid_run_applies_from_the_next_sample() {
    let (cf, pf) = (open(CONTROLLER_FMU), open_plant());
    let (speed_kp, iq_ref) = (vr(&cf, "speed_kp"), vr(&cf, "iq_ref"));
    let (mut a, mut b) = (Loop::new(&cf, &pf), Loop::new(&cf, &pf));
    a.run(TS, 40_000); // 4 s: sensorless, the speed loop closed
    b.run(TS, 40_000);
    // the value in use again is accepted, then a softer one
    set_reals(&mut b.ctrl, &[speed_kp], &[0.08]);
    set_reals(&mut b.ctrl, &[speed_kp], &[0.02]);
    assert_eq!(get_real(&mut b.ctrl, speed_kp), 0.02);
    // not yet stepped: the outputs are those of the last sample
    assert_eq!(watched(&mut a.ctrl, &cf), watched(&mut b.ctrl, &cf));
    a.run(TS, 1);
    b.run(TS, 1);
    let (ia, ib) = (get_real(&mut a.ctrl, iq_ref), get_real(&mut b.ctrl, iq_ref));
    assert_ne!(ia.to_bits(), ib.to_bits(), "the new speed_kp must act at the next sample");
    // both stay sensorless at 300 rpm, the softer loop too
    a.run(TS, 5_000);
    b.run(TS, 5_000);
    let speed = vr(&pf, "speed");
    for l in [&mut a, &mut b] {
        let n = get_real(&mut l.plant, speed);
        assert!((n - 300.0).abs() < 5.0, "speed {n} rpm");
    }
}

/// Retuning follows the generic rules and the controller's cross-checks: a tunable value
/// that breaks one (i_max below i_start) is refused at the set with the reason and every
/// value kept; a fixed parameter is refused after initialization; a serialized state with
/// a retuned gain restores.
#[test]
fn a_retuning_that_breaks_a_cross_check_is_refused_and_changes_nothing() {
    let (cf, pf) = (open(CONTROLLER_FMU), open_plant());
    let mut l = Loop::new(&cf, &pf);
    l.run(TS, 100);
    let (i_max, dc_kp, ts) = (vr(&cf, "i_max"), vr(&cf, "dc_kp"), vr(&cf, "Ts"));
    let st = l.ctrl.set_real(&[dc_kp, i_max], &[10.0, 5.0]);
    expect_error(&l.ctrl, st, &["i_max", "i_start"], "fmi2SetReal(dc_kp = 10, i_max = 5)");
    assert_eq!(get_real(&mut l.ctrl, i_max), 15.0);
    assert_eq!(get_real(&mut l.ctrl, dc_kp), 20.0, "a refused set stores none of its values");
    // a value reference given twice in a refused set gets back what it had before the set
    let st = l.ctrl.set_real(&[i_max, dc_kp, i_max], &[12.0, 10.0, 5.0]);
    expect_error(&l.ctrl, st, &["i_max", "i_start"], "fmi2SetReal(i_max = 12, dc_kp = 10, i_max = 5)");
    assert_eq!(get_real(&mut l.ctrl, i_max), 15.0);
    // dc_kp·Ts/L_dc_est must stay below 1 (100 V/A·1e-4 s/10 mH = 1)
    let st = l.ctrl.set_real(&[dc_kp], &[100.0]);
    expect_error(&l.ctrl, st, &["dc_kp", "must be < 1"], "fmi2SetReal(dc_kp = 100)");
    // a fixed parameter
    let st = l.ctrl.set_real(&[ts], &[2e-4]);
    expect_error(&l.ctrl, st, &["Ts", "fixed parameter"], "fmi2SetReal(Ts) after initialization");
    // a valid retuning, then a state round trip
    set_reals(&mut l.ctrl, &[dc_kp, i_max], &[10.0, 12.0]);
    let st = l.ctrl.get_state().unwrap();
    let bytes = l.ctrl.serialize_state(&st).unwrap();
    let restored = l.ctrl.deserialize_state(&bytes);
    assert!(restored.is_ok(), "a state with retuned gains restores: {}", l.ctrl.log().text());
    l.run(TS, 100);
}
