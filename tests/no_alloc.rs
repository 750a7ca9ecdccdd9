//! No heap allocation per communication step after initialization, in `fmi2Get*`,
//! `fmi2Set*` and `fmi2DoStep`, for both models, over the closed loop of scenario "paper"
//! (Gauss–Seidel, controller first, h = Ts, 0 → 5 s, every mode of the startup).
//!
//! The counting allocator (`csifoc::fmi2::abi::CountingAlloc`) is this test program's global
//! allocator, declared below (no library declares one: tests/no_global_allocator.rs): it
//! counts the allocations of each thread, so tests running in parallel do not disturb each
//! other.
//!
//! - `models_in_process_...`: the two models behind the generic FMI layer
//!   (`Instance<PlantModel>`, `Instance<ControllerModel>`) in this process, so the counter
//!   sees everything the layer and the models allocate. A step may allocate only when a
//!   model logged an event line in it (its message: mode changes, limits reached).
//! - `fmu_binaries_...`: the built FMUs through the importer. An FMU binary is a separate
//!   library with its own allocator, so this counts the importer side only, which must not
//!   allocate at all (nothing is logged with the default categories), Boolean gets and sets
//!   included (the importer keeps their C-int buffer).
//!
//! Needs the FMUs from `cargo run --release -- build` (or `CSIFOC_FMU_DIR`).

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use csifoc::bench::thread_allocations;
use csifoc::fmi2::description::guid;
use csifoc::fmi2::{Instance, LogSink, Model, Status, VarType};
use csifoc::models::controller::ControllerModel;
use csifoc::models::plant::PlantModel;

#[global_allocator]
static COUNTING: csifoc::fmi2::abi::CountingAlloc = csifoc::fmi2::abi::CountingAlloc;

const H: f64 = 1e-4;
const STEPS: usize = 50_000;
const TO_CONTROLLER: [&str; 7] = ["i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc"];
const TO_PLANT: [&str; 4] = ["m_a", "m_b", "m_c", "duty_dc"];

/// Counts the lines delivered (allocates nothing itself).
struct CountingSink(Arc<AtomicUsize>);

impl LogSink for CountingSink {
    fn log(&self, _: &str, _: Status, _: &str, _: &str) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }
}

fn vr_of<M: Model>(name: &str) -> u32 {
    M::variables().iter().position(|d| d.name == name).unwrap_or_else(|| panic!("no variable {name}")) as u32
}

fn vrs_of<M: Model>(names: &[&str]) -> Vec<u32> {
    names.iter().map(|n| vr_of::<M>(n)).collect()
}

/// The Real, Integer and Boolean outputs of `M`, by value reference.
fn outputs<M: Model>(ty: VarType) -> Vec<u32> {
    M::variables()
        .iter()
        .enumerate()
        .filter(|(_, d)| d.causality == csifoc::fmi2::Causality::Output && d.ty == ty)
        .map(|(i, _)| i as u32)
        .collect()
}

/// An initialized instance whose `logEvents` lines reach `lines`.
fn ready<M: Model>(name: &str, lines: &Arc<AtomicUsize>) -> Instance<M> {
    let sink = Box::new(CountingSink(Arc::clone(lines)));
    let mut i = Instance::<M>::instantiate(name, 1, &guid::<M>(), None, false, sink).expect("instantiate");
    assert_eq!(i.set_debug_logging(true, &["logEvents"]), Status::Ok);
    assert_eq!(i.setup_experiment(None, 0.0, Some(STEPS as f64 * H)), Status::Ok);
    assert_eq!(i.enter_initialization_mode(), Status::Ok);
    assert!(i.exit_initialization_mode() <= Status::Warning);
    i
}

#[test]
fn models_in_process_allocate_only_in_steps_that_log_an_event() {
    let lines = Arc::new(AtomicUsize::new(0));
    let mut ctrl = ready::<ControllerModel>("controller", &lines);
    let mut plant = ready::<PlantModel>("plant", &lines);
    let (meas_out, meas_in) = (vrs_of::<PlantModel>(&TO_CONTROLLER), vrs_of::<ControllerModel>(&TO_CONTROLLER));
    let (cmd_out, cmd_in) = (vrs_of::<ControllerModel>(&TO_PLANT), vrs_of::<PlantModel>(&TO_PLANT));
    let c_out: Vec<(VarType, Vec<u32>)> =
        [VarType::Real, VarType::Integer].into_iter().map(|t| (t, outputs::<ControllerModel>(t))).collect();
    let p_out: Vec<(VarType, Vec<u32>)> =
        [VarType::Real, VarType::Boolean].into_iter().map(|t| (t, outputs::<PlantModel>(t))).collect();
    assert!(c_out.iter().chain(&p_out).all(|(_, v)| !v.is_empty() && v.len() <= 32));
    let mode = vr_of::<ControllerModel>("mode");
    let (mut meas, mut cmd, mut sink) = ([0.0; 7], [0.0; 4], [0.0; 32]);
    let mut modes = Vec::with_capacity(16);
    let mut bad = Vec::new();
    let mut allocating_steps = 0;
    for k in 0..STEPS {
        let t = k as f64 * H;
        let before = (thread_allocations(), lines.load(Ordering::Relaxed));
        assert_eq!(plant.get(VarType::Real, &meas_out, |j, v| meas[j] = v), Status::Ok);
        assert_eq!(ctrl.set(VarType::Real, &meas_in, |j| meas[j]), Status::Ok);
        assert!(ctrl.do_step(t, H, true) <= Status::Warning, "controller step {k}");
        assert_eq!(ctrl.get(VarType::Real, &cmd_out, |j, v| cmd[j] = v), Status::Ok);
        assert_eq!(plant.set(VarType::Real, &cmd_in, |j| cmd[j]), Status::Ok);
        assert!(plant.do_step(t, H, true) <= Status::Warning, "plant step {k}");
        // what a master records: every output of both
        for (ty, vrs) in &c_out {
            assert_eq!(ctrl.get(*ty, vrs, |j, v| sink[j] = v), Status::Ok);
        }
        for (ty, vrs) in &p_out {
            assert_eq!(plant.get(*ty, vrs, |j, v| sink[j] = v), Status::Ok);
        }
        let allocs = thread_allocations() - before.0;
        let logged = lines.load(Ordering::Relaxed) - before.1;
        if allocs > 0 {
            allocating_steps += 1;
            if logged == 0 && bad.len() < 20 {
                bad.push((k, allocs));
            }
        }
        let mut m = 0.0;
        assert_eq!(ctrl.get(VarType::Integer, &[mode], |_, v| m = v), Status::Ok);
        if modes.last() != Some(&m) && modes.len() < modes.capacity() {
            modes.push(m);
        }
    }
    assert!(bad.is_empty(), "steps that allocated without logging anything (step, allocations): {bad:?}");
    assert_eq!(modes.last(), Some(&6.0), "the run reaches sensorless mode (modes {modes:?})");
    // the mode changes' messages are allocations: seeing them proves the counter works
    assert!(allocating_steps > 0, "no step allocated, not even for a mode change: is the counting allocator on?");
    assert!(allocating_steps <= 20, "{allocating_steps} steps allocated (each logged an event)");
}

#[test]
fn fmu_binaries_through_the_importer_allocate_nothing_per_step() {
    let (cf, pf) = (common::open(common::CONTROLLER_FMU), common::open(common::PLANT_FMU));
    let (mut ctrl, mut plant) = (common::ready_named(&cf, "controller"), common::ready_named(&pf, "plant"));
    let vrs = |f: &csifoc::master::Fmu, names: &[&str]| names.iter().map(|n| f.vr(n).unwrap()).collect::<Vec<u32>>();
    let (meas_out, meas_in) = (vrs(&pf, &TO_CONTROLLER), vrs(&cf, &TO_CONTROLLER));
    let (cmd_out, cmd_in) = (vrs(&cf, &TO_PLANT), vrs(&pf, &TO_PLANT));
    let c_real = vrs(&cf, &["theta_est", "speed_est", "theta_ctrl", "id_ctrl", "iq_ctrl", "iq_ref", "i_dc_ref"]);
    let c_int = vrs(&cf, &["mode", "fault"]);
    let p_real = vrs(&pf, &["theta_e", "speed", "torque", "i_d", "i_q", "v_dc"]);
    let (p_bool, c_bool) = (vrs(&pf, &["m_limited"]), vrs(&cf, &["enable"]));
    let (mut meas, mut cmd, mut cr, mut ci, mut pr) = ([0.0; 7], [0.0; 4], [0.0; 7], [0; 2], [0.0; 6]);
    let mut pb = [false; 1];
    let mut bad = Vec::new();
    for k in 0..STEPS {
        let t = k as f64 * H;
        let before = thread_allocations();
        assert_eq!(plant.get_real(&meas_out, &mut meas), Status::Ok);
        assert_eq!(ctrl.set_real(&meas_in, &meas), Status::Ok);
        assert!(ctrl.do_step(t, H) <= Status::Warning, "controller step {k}: {}", ctrl.log().text());
        assert_eq!(ctrl.get_real(&cmd_out, &mut cmd), Status::Ok);
        assert_eq!(plant.set_real(&cmd_in, &cmd), Status::Ok);
        assert!(plant.do_step(t, H) <= Status::Warning, "plant step {k}: {}", plant.log().text());
        assert_eq!(ctrl.get_real(&c_real, &mut cr), Status::Ok);
        assert_eq!(ctrl.get_integer(&c_int, &mut ci), Status::Ok);
        assert_eq!(plant.get_real(&p_real, &mut pr), Status::Ok);
        assert_eq!(plant.get_boolean(&p_bool, &mut pb), Status::Ok);
        assert_eq!(ctrl.set_boolean(&c_bool, &[true]), Status::Ok);
        let n = thread_allocations() - before;
        if n > 0 && bad.len() < 20 {
            bad.push((k, n));
        }
    }
    assert!(bad.is_empty(), "importer-side allocations (step, allocations): {bad:?}");
    assert_eq!(ci[0], 6, "the run reaches sensorless mode");
}
