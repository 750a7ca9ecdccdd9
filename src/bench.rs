//! `csifoc bench`: the speed figures, measured in one run on this machine.
//!
//! 1. the closed loop of scenario "paper" through the Rust master (real-time factor),
//!    whose every-step recording of the signals between the FMUs the next rows replay;
//! 2. the plant FMU alone for each cable model (`cable_model` 0 and 1, set as a
//!    parameter), fed the recorded modulation and duty (real-time factor), averaged and
//!    switched (`inverter_model` = 1 with `rectifier_model` = 1);
//! 3. the controller FMU alone, `fmi2DoStep` with h = Ts, fed the recorded plant outputs
//!    (ns per control cycle: set + step, the sets alone, and the step = the difference);
//! 4. the same closed loop in fmpy (`tools/bench_fmpy.py`), when the test venv `.venv`
//!    exists, and the ratio of the two masters;
//! 5. the cost of `fmi2Instantiate` (with its `fmi2FreeInstance`) and of an
//!    initialization-mode `fmi2GetReal` of an output, for each FMU (µs per call);
//! 6. heap allocations per communication step on the master side, from the counting
//!    allocator ([`CountingAlloc`]) the `csifoc` binary installs (src/main.rs; a library
//!    never does: it would force it on every program linking it): the difference between a run of the
//!    whole scenario and one of half its length, over the difference in steps (the FMUs are
//!    separate libraries with their own allocator; `tests/no_alloc.rs` covers them).
//!
//! Every workload is sampled in [`ROUNDS`] interleaved rounds (one sample of each per round,
//! so a burst of load falls on all alike), timed as CPU time of the measuring thread
//! (`/proc/thread-self/schedstat`; the FMUs run on the calling thread, so it includes their
//! work; fmpy reports `time.thread_time()`) and as wall time. The figure is from the best
//! CPU time — on a shared machine other tenants only ever add time — with the median's
//! beside it; wall time is what a user waits.
//!
//! Owns: the measurements and the table. Must not be used by tests for timing assertions,
//! nor declare the global allocator (the program that runs the bench does).

use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use crate::fmi2::Status;
#[cfg(doc)]
use crate::fmi2::abi::CountingAlloc;
use crate::fmi2::abi::counted_allocations;
use crate::master::Fmu;
use crate::master::cosim::{CoSim, Trace, VarRef};
use crate::master::fmu::ScalarType;
use crate::master::scenario::Scenario;
use crate::packager;
use crate::study;

/// A benchmark that could not run, with the reason.
#[derive(Debug)]
pub struct BenchError(pub String);

impl std::fmt::Display for BenchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BenchError {}

fn err<E: std::fmt::Display>(e: E) -> BenchError {
    BenchError(e.to_string())
}

// ------------------------------------------------------------------ counting allocator

/// Heap allocations made by the calling thread so far, counted by [`CountingAlloc`] when the
/// program declares it as its `#[global_allocator]` (the `csifoc` binary and the tests that
/// count do; 0 forever in a program that does not: see [`counting`]). An FMU binary
/// allocates with its own allocator.
pub fn thread_allocations() -> u64 {
    counted_allocations()
}

/// Whether this program counts allocations (its global allocator is [`CountingAlloc`]).
pub fn counting() -> bool {
    let before = counted_allocations();
    drop(std::hint::black_box(Box::new(std::hint::black_box(1u64))));
    counted_allocations() > before
}

// ------------------------------------------------------------------ clocks

/// CPU time consumed by the calling thread [s], from `/proc/thread-self/schedstat` (ns),
/// or `None` where that file does not exist.
pub fn thread_cpu_time() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

/// Wall and thread CPU time of one repetition of a workload [s].
#[derive(Clone, Copy, Debug)]
struct Timing {
    wall: f64,
    cpu: Option<f64>,
}

/// Shortest wall time of one sample [s]: the kernel updates a running thread's CPU time
/// in `schedstat` at its scheduler tick (4 ms at HZ = 250), so a sample repeats the
/// workload until it lasted this long, which keeps that granularity near 1 %.
const MIN_SAMPLE: f64 = 0.3;

/// One sample: `once` repeated until [`MIN_SAMPLE`] has passed; the time per repetition.
fn sampled(mut once: impl FnMut() -> Result<(), BenchError>) -> Result<Timing, BenchError> {
    let c0 = thread_cpu_time();
    let t0 = Instant::now();
    let mut n = 0u32;
    while n == 0 || t0.elapsed().as_secs_f64() < MIN_SAMPLE {
        once()?;
        n += 1;
    }
    let wall = t0.elapsed().as_secs_f64() / f64::from(n);
    let cpu = c0.zip(thread_cpu_time()).map(|(a, b)| (b - a) / f64::from(n));
    Ok(Timing { wall, cpu })
}

/// The median (NaN for no values), by the one percentile of `metrics`.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    crate::metrics::percentile(&v, 50.0).unwrap_or(f64::NAN)
}

/// Medians of wall and CPU time over the repetitions.
fn medians(ts: &[Timing]) -> Timing {
    let cpu = ts.iter().map(|t| t.cpu).collect::<Option<Vec<f64>>>().map(median);
    Timing { wall: median(ts.iter().map(|t| t.wall).collect()), cpu }
}

/// Shortest wall and CPU time over the repetitions (each on its own).
fn bests(ts: &[Timing]) -> Timing {
    let min = |v: Vec<f64>| v.into_iter().fold(f64::INFINITY, f64::min);
    let cpu = ts.iter().map(|t| t.cpu).collect::<Option<Vec<f64>>>().map(min);
    Timing { wall: min(ts.iter().map(|t| t.wall).collect()), cpu }
}

/// Rounds of samples: each round takes one sample of every workload in turn, so a burst
/// of load from another tenant of the machine falls on all of them alike.
pub const ROUNDS: usize = 7;

/// Runs of the fmpy closed loop (a whole process each, slow: fewer).
pub const FMPY_RUNS: usize = 5;

/// Best and median of a workload's samples.
#[derive(Clone, Copy, Debug)]
struct Stats {
    best: Timing,
    median: Timing,
}

type Workload<'a> = Box<dyn FnMut() -> Result<(), BenchError> + 'a>;

/// [`ROUNDS`] rounds over `work`; the statistics of each workload, in order.
fn rounds(work: &mut [Workload<'_>]) -> Result<Vec<Stats>, BenchError> {
    let mut samples: Vec<Vec<Timing>> = vec![Vec::new(); work.len()];
    for _ in 0..ROUNDS {
        for (w, s) in work.iter_mut().zip(&mut samples) {
            s.push(sampled(w)?);
        }
    }
    Ok(samples.iter().map(|s| Stats { best: bests(s), median: medians(s) }).collect())
}

// ------------------------------------------------------------------ replays

const CONTROLLER_INPUTS: [&str; 7] = ["i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc"];
const PLANT_INPUTS: [&str; 4] = ["m_a", "m_b", "m_c", "duty_dc"];
/// The plant's demanding mode (switched CSI, 6-pulse rectifier ripple) per cable model.
const SWITCHED: [[(&str, i32); 3]; 2] = [
    [("cable_model", 0), ("inverter_model", 1), ("rectifier_model", 1)],
    [("cable_model", 1), ("inverter_model", 1), ("rectifier_model", 1)],
];

fn var(instance: &str, variable: &str) -> VarRef {
    VarRef { instance: instance.into(), variable: variable.into() }
}

/// The columns `prefix.name` of `trace` as one flat row-major array (one row per step).
fn replay_rows(trace: &Trace, prefix: &str, names: &[&str]) -> Result<Vec<f64>, BenchError> {
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            trace.column_index(&format!("{prefix}.{n}")).ok_or_else(|| BenchError(format!("trace lacks {prefix}.{n}")))
        })
        .collect::<Result<_, _>>()?;
    let mut out = Vec::with_capacity(trace.len() * names.len());
    for r in trace.rows() {
        out.extend(idx.iter().map(|&i| r[i]));
    }
    Ok(out)
}

/// Feed `rows` (`names.len()` values per step) to a new instance of a lone FMU with the
/// integer parameters `ints` set before initialization; `with_steps = false` makes only
/// the fmi2SetReal calls.
fn replay(
    fmu: &Fmu,
    names: &[&str],
    ints: &[(&str, i32)],
    rows: &[f64],
    h: f64,
    with_steps: bool,
) -> Result<(), BenchError> {
    let vrs: Vec<u32> = names.iter().map(|n| fmu.vr(n)).collect::<Result<_, _>>().map_err(err)?;
    let mut s = fmu.instantiate("bench", false, false).map_err(err)?;
    for (n, v) in ints {
        let vr = fmu.vr(n).map_err(err)?;
        if s.set_integer(&[vr], &[*v]) > Status::Warning {
            return Err(BenchError(format!("fmi2SetInteger({n} = {v}) failed: {}", s.log().text())));
        }
    }
    s.setup_experiment(None, 0.0, None);
    s.enter_initialization_mode();
    if s.exit_initialization_mode() > Status::Warning {
        return Err(BenchError(format!("fmi2ExitInitializationMode failed: {}", s.log().text())));
    }
    for (n, v) in ints {
        let mut x = [0];
        if s.get_integer(&[fmu.vr(n).map_err(err)?], &mut x) > Status::Warning || x[0] != *v {
            return Err(BenchError(format!("{n} = {v} did not take: the FMU has {}", x[0])));
        }
    }
    for (k, row) in rows.chunks_exact(names.len()).enumerate() {
        s.set_real(&vrs, row);
        if with_steps && s.do_step(k as f64 * h, h) > Status::Warning {
            return Err(BenchError(format!("fmi2DoStep failed at step {k}: {}", s.log().text())));
        }
    }
    Ok(())
}

/// Calls per sample of the per-call workloads (`fmi2Instantiate`, initialization-mode gets).
const CALLS: u32 = 20;

/// `fmi2Instantiate` and `fmi2FreeInstance` of one instance, [`CALLS`] times (through the
/// importer, as the master instantiates).
fn instantiate_free(fmu: &Fmu) -> Result<(), BenchError> {
    for _ in 0..CALLS {
        drop(fmu.instantiate("bench", false, false).map_err(err)?);
    }
    Ok(())
}

/// An instance in initialization mode and a workload of [`CALLS`] `fmi2GetReal` of its
/// first output.
fn init_mode_gets(fmu: &Fmu) -> Result<Workload<'static>, BenchError> {
    let out = fmu.md.variables.iter().find(|v| v.causality == "output" && v.ty == ScalarType::Real);
    let vr = [out.ok_or_else(|| BenchError(format!("{} has no Real output", fmu.md.model_name)))?.vr];
    let mut s = fmu.instantiate("bench-init", false, false).map_err(err)?;
    s.setup_experiment(None, 0.0, None);
    if s.enter_initialization_mode() > Status::Warning {
        return Err(BenchError(format!("fmi2EnterInitializationMode failed: {}", s.log().text())));
    }
    Ok(Box::new(move || {
        let mut y = [0.0];
        for _ in 0..CALLS {
            if s.get_real(&vr, &mut y) > Status::Warning {
                return Err(BenchError(format!("fmi2GetReal in initialization mode failed: {}", s.log().text())));
            }
        }
        Ok(())
    }))
}

// ------------------------------------------------------------------ the table

fn rtf(span: f64, t: f64) -> f64 {
    span / t
}

/// One table line: what, CPU best and median, wall median, the figure (from the best) and
/// the median's, target.
fn line(out: &mut String, what: &str, t: Stats, figure: (String, String), target: &str) {
    let cpu = |t: Timing| t.cpu.map_or("n/a".to_string(), |c| format!("{c:.4}"));
    let _ = writeln!(
        out,
        "{what:<58} {:>9} {:>9} {:>9.4} {:>14} {:>10}  {target}",
        cpu(t.best),
        cpu(t.median),
        t.median.wall,
        figure.0,
        figure.1
    );
}

fn verdict(ok: bool) -> &'static str {
    if ok { "met" } else { "NOT met" }
}

/// The closed loop through the Rust master, as `study` runs it (instantiation, then the
/// run); `stop` overrides the stop time. Returns the every-step recording and the
/// allocations this thread made.
fn closed_loop(
    sc: &Scenario,
    fmus: &[(String, &Fmu)],
    every_step: &[VarRef],
    stop: f64,
) -> Result<(Trace, u64), BenchError> {
    let connections = sc.connections(fmus);
    let record: Vec<VarRef> = fmus
        .iter()
        .flat_map(|(n, f)| f.md.variables.iter().filter(|v| v.causality == "output").map(|v| var(n, &v.name)))
        .collect();
    let order: Vec<(&str, &Fmu)> = fmus.iter().map(|(n, f)| (n.as_str(), *f)).collect();
    let mut cfg = sc.config(None, record, connections);
    cfg.output_interval = sc.output_interval;
    cfg.stop_time = stop;
    let a0 = thread_allocations();
    let rec = CoSim::new(&order, cfg)
        .and_then(|c| c.record_every_step(every_step.to_vec()).run_recording(&mut |_| {}))
        .map_err(err)?;
    let allocs = thread_allocations() - a0;
    Ok((rec.every_step, allocs))
}

/// Run every benchmark; returns the table.
pub fn run() -> Result<String, BenchError> {
    if !counting() {
        return Err(BenchError(
            "this program does not count allocations: the bench runs in the `csifoc` binary, whose global \
             allocator is the counting one (`cargo run --release -- bench`)"
                .into(),
        ));
    }
    let root = packager::checkout("`csifoc bench` (it builds the FMUs and runs tools/bench_fmpy.py)").map_err(err)?;
    study::ensure_fmus().map_err(err)?;
    let paper = crate::shipped::find("paper").ok_or_else(|| BenchError("scenario paper is not shipped".into()))?;
    let sc = paper.scenario().map_err(err)?;
    let span = sc.stop_time - sc.start_time;
    let steps = (span / sc.step).round() as usize;
    let fmu_dir = packager::fmu_dir();
    let ctrl = Fmu::open(&fmu_dir.join("CsiFocController.fmu")).map_err(err)?;
    let plant = Fmu::open(&fmu_dir.join("CsiPmsmPlant.fmu")).map_err(err)?;
    let fmus: Vec<(String, &Fmu)> = vec![("controller".into(), &ctrl), ("plant".into(), &plant)];
    let every_step: Vec<VarRef> = CONTROLLER_INPUTS
        .iter()
        .map(|n| var("plant", n))
        .chain(PLANT_INPUTS.iter().map(|n| var("controller", n)))
        .collect();

    // the first run's recording feeds the replays
    let (recording, _) = closed_loop(&sc, &fmus, &every_step, sc.stop_time)?;
    if recording.len() != steps {
        return Err(BenchError(format!("the recording has {} rows for {steps} steps", recording.len())));
    }

    // 5. allocations per step on the master side: full run against a half-length run
    let half = sc.start_time + 0.5 * span;
    let (_, a_full) = closed_loop(&sc, &fmus, &every_step, sc.stop_time)?;
    let (_, a_half) = closed_loop(&sc, &fmus, &every_step, half)?;
    let half_steps = ((half - sc.start_time) / sc.step).round() as usize;
    let per_step = a_full.saturating_sub(a_half) as f64 / (steps - half_steps) as f64;

    // 1. closed loop, 2. plant alone per cable model, 3. controller alone: interleaved
    let p_rows = replay_rows(&recording, "controller", &PLANT_INPUTS)?;
    let c_rows = replay_rows(&recording, "plant", &CONTROLLER_INPUTS)?;
    let mut work: Vec<Workload<'_>> = vec![
        Box::new(|| closed_loop(&sc, &fmus, &every_step, sc.stop_time).map(|_| ())),
        Box::new(|| replay(&plant, &PLANT_INPUTS, &[("cable_model", 0)], &p_rows, sc.step, true)),
        Box::new(|| replay(&plant, &PLANT_INPUTS, &[("cable_model", 1)], &p_rows, sc.step, true)),
        Box::new(|| replay(&plant, &PLANT_INPUTS, &SWITCHED[0], &p_rows, sc.step, true)),
        Box::new(|| replay(&plant, &PLANT_INPUTS, &SWITCHED[1], &p_rows, sc.step, true)),
        Box::new(|| replay(&ctrl, &CONTROLLER_INPUTS, &[], &c_rows, sc.step, true)),
        Box::new(|| replay(&ctrl, &CONTROLLER_INPUTS, &[], &c_rows, sc.step, false)),
        Box::new(|| instantiate_free(&plant)),
        Box::new(|| instantiate_free(&ctrl)),
        init_mode_gets(&plant)?,
        init_mode_gets(&ctrl)?,
    ];
    let stats = rounds(&mut work)?;
    drop(work);
    let [master, plant0, plant1, switched0, switched1, with_sets, sets_only, inst_p, inst_c, get_p, get_c] = stats[..]
    else {
        return Err(BenchError("the rounds lost a workload".into()));
    };
    let plants = [(0, plant0), (1, plant1)];

    // 4. fmpy
    let venv = root.join(".venv/bin/python");
    let fmpy = if venv.is_file() {
        let script = root.join("tools/bench_fmpy.py");
        Some(
            (0..FMPY_RUNS)
                .map(|_| fmpy_closed_loop(&venv, &fmu_dir, &script))
                .collect::<Result<Vec<_>, _>>()
                .map(|v| Stats { best: bests(&v), median: medians(&v) }),
        )
    } else {
        None
    };

    let mut out = String::new();
    let _ = writeln!(out, "csifoc bench — scenario paper, {span} s at h = {} s ({steps} steps)", sc.step);
    let _ = writeln!(
        out,
        "{ROUNDS} interleaved rounds, one sample of each workload per round (a sample repeats the run for >= \
         {MIN_SAMPLE} s; fmpy: {FMPY_RUNS} runs);\nCPU time of the measuring thread (/proc/thread-self/schedstat; \
         fmpy: time.thread_time()) and wall time.\nThe figure is from the best CPU time (a shared machine only ever \
         adds time), the median's in brackets;\nthe targets are judged on the figure.\n"
    );
    let _ = writeln!(
        out,
        "{:<58} {:>9} {:>9} {:>9} {:>14} {:>10}  target",
        "what", "CPU best", "CPU med.", "wall med", "figure", "(median)"
    );
    let cpu_or_wall = |t: Timing| t.cpu.unwrap_or(t.wall);
    let rt = |t: Timing| rtf(span, cpu_or_wall(t));
    let m = rt(master.best);
    line(
        &mut out,
        "closed loop, Rust master (both FMUs, Gauss-Seidel)",
        master,
        (format!("{m:.1} x RT"), format!("({:.1})", rt(master.median))),
        &format!(">= 200 x: {}", verdict(m >= 200.0)),
    );
    for (cable, t) in plants {
        let f = rt(t.best);
        let name = if cable == 0 { "series R-L" } else { "pi section" };
        line(
            &mut out,
            &format!("plant FMU alone, cable_model = {cable} ({name}), recorded"),
            t,
            (format!("{f:.1} x RT"), format!("({:.1})", rt(t.median))),
            &format!(">= 500 x: {}", verdict(f >= 500.0)),
        );
    }
    for (cable, t) in [(0, switched0), (1, switched1)] {
        let f = rt(t.best);
        line(
            &mut out,
            &format!("plant FMU alone, switched CSI + rectifier ripple, cable {cable}"),
            t,
            (format!("{f:.1} x RT"), format!("({:.1})", rt(t.median))),
            &format!(">= 100 x: {}", verdict(f >= 100.0)),
        );
    }
    let ns = |t: Timing| cpu_or_wall(t) / steps as f64 * 1e9;
    let diff = |a: Timing, b: Timing| Timing { wall: a.wall - b.wall, cpu: a.cpu.zip(b.cpu).map(|(a, b)| a - b) };
    let step_only =
        Stats { best: diff(with_sets.best, sets_only.best), median: diff(with_sets.median, sets_only.median) };
    let per_cycle = |t: Stats| (format!("{:.0} ns/cycle", ns(t.best)), format!("({:.0})", ns(t.median)));
    line(&mut out, "controller FMU: fmi2SetReal(7 inputs) + fmi2DoStep(Ts)", with_sets, per_cycle(with_sets), "");
    line(&mut out, "  fmi2SetReal(7 inputs) alone", sets_only, per_cycle(sets_only), "");
    let c = ns(step_only.best);
    line(
        &mut out,
        "  fmi2DoStep alone (the difference): one control cycle",
        step_only,
        per_cycle(step_only),
        &format!("<= 200 ns: {}", verdict(c <= 200.0)),
    );
    let us = |t: Timing| cpu_or_wall(t) / f64::from(CALLS) * 1e6;
    let per_call = |t: Stats| (format!("{:.3} us/call", us(t.best)), format!("({:.3})", us(t.median)));
    for (what, t) in [
        ("plant FMU: fmi2Instantiate + fmi2FreeInstance", inst_p),
        ("controller FMU: fmi2Instantiate + fmi2FreeInstance", inst_c),
        ("plant FMU: fmi2GetReal(output) in initialization mode", get_p),
        ("controller FMU: fmi2GetReal(output) in initialization mode", get_c),
    ] {
        line(&mut out, what, t, per_call(t), "");
    }
    match &fmpy {
        Some(Ok(t)) => {
            line(
                &mut out,
                "closed loop, fmpy (both FMUs, same order)",
                *t,
                (format!("{:.1} x RT", rt(t.best)), format!("({:.1})", rt(t.median))),
                "",
            );
            let ratio = |a: Timing, b: Timing| cpu_or_wall(a) / cpu_or_wall(b);
            let _ = writeln!(
                out,
                "{:<58} {:>9} {:>9} {:>9} {:>14} {:>10}",
                "ratio fmpy / Rust master CPU time (Rust faster by)",
                "",
                "",
                "",
                format!("{:.1} x", ratio(t.best, master.best)),
                format!("({:.1})", ratio(t.median, master.median))
            );
        }
        Some(Err(e)) => {
            let _ = writeln!(out, "{:<58} {:>9}\n  ({e})", "closed loop, fmpy", "failed");
        }
        None => {
            let _ = writeln!(out, "{:<58} {:>9}", "closed loop, fmpy", "skipped (no .venv: run tools/test.sh once)");
        }
    }
    let _ = writeln!(
        out,
        "{:<58} {:>9} {:>9} {:>9} {:>14} {:>10}  0: {}",
        "heap allocations per step, master side",
        "",
        "",
        "",
        format!("{per_step:.3}"),
        "",
        verdict(per_step == 0.0)
    );
    let _ = writeln!(out, "  (whole run {a_full}, half run {a_half}: setup and the trace's one reservation included)");
    Ok(out)
}

fn fmpy_closed_loop(python: &Path, fmu_dir: &Path, script: &Path) -> Result<Timing, String> {
    let o = Command::new(python).arg(script).arg(fmu_dir).output().map_err(|e| e.to_string())?;
    if !o.status.success() {
        return Err(String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or("fmpy run failed").to_string());
    }
    let text = String::from_utf8_lossy(&o.stdout);
    let field = |key: &str| text.lines().find_map(|l| l.strip_prefix(key)).and_then(|v| v.trim().parse::<f64>().ok());
    let wall = field("wall_s=").ok_or_else(|| format!("unexpected output from {}: {text}", script.display()))?;
    Ok(Timing { wall, cpu: field("cpu_s=") })
}
