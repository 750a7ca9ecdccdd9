//! `csifoc bench`: the speed figures, measured in one run on this machine.
//!
//! 1. the closed loop of scenario "paper" through the Rust master (real-time factor), which
//!    also records the signals the next two rows replay;
//! 2. the controller FMU alone, `fmi2DoStep` with h = Ts, fed the recorded plant outputs
//!    (ns per control cycle: set + step, and the step alone = set + step − set);
//! 3. the plant FMU alone, fed the recorded modulation and duty (real-time factor);
//! 4. the same closed loop in fmpy, when the test venv `.venv` exists.
//!
//! Owns: the measurements and the table. Must not be used by tests for timing assertions.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use crate::master::Fmu;
use crate::master::cosim::Trace;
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

const CONTROLLER_INPUTS: [&str; 7] = ["i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc"];
const PLANT_INPUTS: [&str; 4] = ["m_a", "m_b", "m_c", "duty_dc"];

fn columns(trace: &Trace, prefix: &str, names: &[&str]) -> Result<Vec<Vec<f64>>, BenchError> {
    names
        .iter()
        .map(|n| trace.column(&format!("{prefix}.{n}")).ok_or_else(|| BenchError(format!("trace lacks {prefix}.{n}"))))
        .collect()
}

/// Feed `inputs` (one column per variable, one row per step) to a lone FMU. Returns
/// (seconds for fmi2SetReal + fmi2DoStep over all steps, seconds for the fmi2SetReal
/// calls alone on a second instance).
fn replay(fmu: &Fmu, names: &[&str], inputs: &[Vec<f64>], h: f64) -> Result<(f64, f64), BenchError> {
    let vrs: Vec<u32> = names.iter().map(|n| fmu.vr(n)).collect::<Result<_, _>>().map_err(err)?;
    let steps = inputs.first().map_or(0, Vec::len);
    let run = |with_steps: bool| -> Result<f64, BenchError> {
        let mut s = fmu.instantiate("bench", false, false).map_err(err)?;
        s.setup_experiment(None, 0.0, None);
        s.enter_initialization_mode();
        s.exit_initialization_mode();
        let mut row = vec![0.0; names.len()];
        let t0 = Instant::now();
        for k in 0..steps {
            for (j, c) in inputs.iter().enumerate() {
                row[j] = c[k];
            }
            s.set_real(&vrs, &row);
            if with_steps {
                let st = s.do_step(k as f64 * h, h);
                if st > crate::fmi2::Status::Warning {
                    return Err(BenchError(format!("fmi2DoStep failed at step {k}: {}", s.log().text())));
                }
            }
        }
        Ok(t0.elapsed().as_secs_f64())
    };
    Ok((best_of(REPEATS, || run(true))?, best_of(REPEATS, || run(false))?))
}

/// Each figure is the best of this many repetitions (the least disturbed by the machine).
const REPEATS: usize = 3;

fn best_of(n: usize, mut f: impl FnMut() -> Result<f64, BenchError>) -> Result<f64, BenchError> {
    let mut best = f64::INFINITY;
    for _ in 0..n {
        best = best.min(f()?);
    }
    Ok(best)
}

/// Run every benchmark; returns the table.
pub fn run() -> Result<String, BenchError> {
    study::ensure_fmus().map_err(err)?;
    let root = packager::repo_root();
    let sc = Scenario::load(&root.join("scenarios/paper.toml")).map_err(err)?;
    let span = sc.stop_time - sc.start_time;
    let fmu_dir = packager::fmu_dir();
    let mut only_method = sc.clone();
    only_method.variants.clear();
    let mut runs = Vec::new();
    for _ in 0..REPEATS {
        runs.push(study::run(&only_method, &fmu_dir, &mut |_, _| {}).map_err(err)?.remove(0));
    }
    let method = runs.iter().min_by(|a, b| a.wall.total_cmp(&b.wall)).expect("REPEATS > 0");
    let steps = method.trace.rows.len();
    let mut out = String::new();
    out.push_str(&format!("csifoc bench — scenario paper, {span} s at h = {} s ({steps} steps)\n\n", sc.step));
    out.push_str(&format!("{:<58} {:>14}   (best of {REPEATS})\n", "what", "figure"));
    out.push_str(&format!(
        "{:<58} {:>12.1} x  ({:.3} s wall)\n",
        "closed loop, Rust master (both FMUs, Gauss-Seidel)",
        span / method.wall,
        method.wall
    ));

    let ctrl = Fmu::open(&fmu_dir.join("CsiFocController.fmu")).map_err(err)?;
    let plant = Fmu::open(&fmu_dir.join("CsiPmsmPlant.fmu")).map_err(err)?;
    let c_in = columns(&method.trace, "plant", &CONTROLLER_INPUTS)?;
    let (with_sets, sets_only) = replay(&ctrl, &CONTROLLER_INPUTS, &c_in, sc.step)?;
    out.push_str(&format!(
        "{:<58} {:>11.0} ns\n",
        "controller FMU: fmi2SetReal(7 inputs) + fmi2DoStep(h = Ts)",
        with_sets / steps as f64 * 1e9
    ));
    out.push_str(&format!(
        "{:<58} {:>11.0} ns\n",
        "  of which fmi2DoStep, i.e. one control cycle",
        (with_sets - sets_only) / steps as f64 * 1e9
    ));
    let p_in = columns(&method.trace, "controller", &PLANT_INPUTS)?;
    let (p_with, _) = replay(&plant, &PLANT_INPUTS, &p_in, sc.step)?;
    out.push_str(&format!(
        "{:<58} {:>12.1} x  ({:.3} s wall; {:.0} ns per internal step)\n",
        "plant FMU alone (h_max = 5 us, recorded inputs)",
        span / p_with,
        p_with,
        p_with / (steps as f64 * (sc.step / 5e-6).round()) * 1e9
    ));

    let venv = root.join(".venv/bin/python");
    if venv.is_file() {
        let script = root.join("tools/bench_fmpy.py");
        let best = (0..REPEATS).map(|_| fmpy_closed_loop(&venv, &fmu_dir, &script)).min_by(|a, b| match (a, b) {
            (Ok(x), Ok(y)) => x.total_cmp(y),
            (Ok(_), Err(_)) => std::cmp::Ordering::Less,
            _ => std::cmp::Ordering::Greater,
        });
        match best.expect("REPEATS > 0") {
            Ok(wall) => out.push_str(&format!(
                "{:<58} {:>12.1} x  ({:.3} s wall)\n",
                "closed loop, fmpy (both FMUs, same order)",
                span / wall,
                wall
            )),
            Err(e) => out.push_str(&format!("{:<58} {:>14}\n  ({e})\n", "closed loop, fmpy", "failed")),
        }
    } else {
        out.push_str(&format!("{:<58} {:>14}\n", "closed loop, fmpy", "skipped (no .venv: run tools/test.sh once)"));
    }
    Ok(out)
}

fn fmpy_closed_loop(python: &Path, fmu_dir: &Path, script: &Path) -> Result<f64, String> {
    let o = Command::new(python).arg(script).arg(fmu_dir).output().map_err(|e| e.to_string())?;
    if !o.status.success() {
        return Err(String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or("fmpy run failed").to_string());
    }
    let text = String::from_utf8_lossy(&o.stdout);
    text.lines()
        .find_map(|l| l.strip_prefix("wall_s="))
        .and_then(|v| v.trim().parse().ok())
        .ok_or_else(|| format!("unexpected output from {}: {text}", script.display()))
}
