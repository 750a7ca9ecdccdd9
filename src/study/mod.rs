//! The main job: build the FMUs when stale, run a scenario's variants through the Rust FMI
//! master, compute the DESIGN.md §5 figures, write trace.csv, metrics.json and the figures,
//! and print the table beside the paper's numbers.
//!
//! Owns: what a study produces and where (`target/run/<scenario>/`). Must not hold model
//! equations nor FMI plumbing: it drives the FMUs only through `master`.

pub mod plots;

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::master::cosim::{CoSim, Trace, VarRef};
use crate::master::scenario::Scenario;
use crate::master::{Fmu, FmuError};
use crate::metrics::{StartupMetrics, Timeline, startup_metrics, wrap};
use crate::packager;

/// Errors of a study, each saying what to fix.
#[derive(Debug)]
pub enum StudyError {
    /// The scenario file is unusable.
    Scenario(String),
    /// Building the FMUs failed.
    Build(String),
    /// An FMU could not be opened or an FMI call failed.
    Fmu(FmuError),
    /// Output could not be written.
    Io(PathBuf, String),
}

impl std::fmt::Display for StudyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StudyError::Scenario(m) | StudyError::Build(m) => f.write_str(m),
            StudyError::Fmu(e) => write!(f, "{e}"),
            StudyError::Io(p, m) => write!(f, "{}: {m}", p.display()),
        }
    }
}

impl std::error::Error for StudyError {}

impl From<FmuError> for StudyError {
    fn from(e: FmuError) -> Self {
        StudyError::Fmu(e)
    }
}

fn io_err(p: &Path) -> impl Fn(std::io::Error) -> StudyError + '_ {
    move |e| StudyError::Io(p.to_path_buf(), e.to_string())
}

/// The paper's reported figures (DESIGN.md §1), for the table.
pub const PAPER_DN_T23: f64 = 11.0;
/// The paper's current oscillation [A].
pub const PAPER_DI_OSC: f64 = 0.09;
/// The paper's convergence time [s].
pub const PAPER_T_CONV: f64 = 0.7;

/// Newest modification time of the files the FMUs are built from.
fn newest_source() -> Option<std::time::SystemTime> {
    let root = packager::repo_root();
    let mut newest = None;
    let mut stack: Vec<PathBuf> =
        ["src", "fmus", "fmu-template", "Cargo.toml", "Cargo.lock"].iter().map(|p| root.join(p)).collect();
    while let Some(p) = stack.pop() {
        let Ok(meta) = fs::metadata(&p) else { continue };
        if meta.is_dir() {
            if let Ok(rd) = fs::read_dir(&p) {
                stack.extend(rd.flatten().map(|e| e.path()));
            }
        } else if let Ok(m) = meta.modified() {
            newest = newest.max(Some(m));
        }
    }
    newest
}

/// Build the FMUs into `target/fmu/` unless every archive is newer than every source.
pub fn ensure_fmus() -> Result<bool, StudyError> {
    let dir = packager::fmu_dir();
    let oldest_fmu = packager::fmus()
        .iter()
        .map(|s| fs::metadata(dir.join(format!("{}.fmu", s.info.model_identifier))).and_then(|m| m.modified()).ok())
        .collect::<Option<Vec<_>>>()
        .and_then(|v| v.into_iter().min());
    let stale = match (oldest_fmu, newest_source()) {
        (Some(f), Some(s)) => f < s,
        _ => true,
    };
    if stale {
        eprintln!("building the FMUs into {} ...", dir.display());
        packager::build_host(&dir).map_err(|e| StudyError::Build(e.to_string()))?;
    }
    Ok(stale)
}

/// One run of a scenario.
pub struct RunResult {
    /// Variant name ("method", "baseline", ...).
    pub name: String,
    /// Every output of every instance at the scenario's output interval (`trace.csv`).
    pub trace: Trace,
    /// `time` and what needs the full rate (the metrics' signals, the mode for the figures'
    /// mode-change marks, and what [`run_with`] was asked for) at every communication point.
    pub every_step: Trace,
    /// Wall time of the co-simulation [s].
    pub wall: f64,
    /// The startup figures, when the scenario asks for them.
    pub metrics: Option<StartupMetrics>,
}

/// Connect every output of one instance to the identically named input of another.
pub fn connect_by_name(instances: &[(String, &Fmu)]) -> Vec<(VarRef, VarRef)> {
    let mut out = Vec::new();
    for (src, sf) in instances {
        for v in sf.md.variables.iter().filter(|v| v.causality == "output") {
            for (dst, df) in instances.iter().filter(|(d, _)| d != src) {
                if df.md.variables.iter().any(|w| w.causality == "input" && w.name == v.name) {
                    out.push((
                        VarRef { instance: src.clone(), variable: v.name.clone() },
                        VarRef { instance: dst.clone(), variable: v.name.clone() },
                    ));
                }
            }
        }
    }
    out
}

fn start_value(s: &Scenario, inst: &str, fmu: &Fmu, var: &str, variant: Option<&str>) -> Option<f64> {
    let key = format!("{inst}.{var}");
    if let Some(v) = variant.and_then(|v| s.variants.get(v)).and_then(|m| m.get(&key)) {
        return Some(v.as_f64());
    }
    if let Some(v) = s.parameters.get(inst).and_then(|m| m.get(var)) {
        return Some(v.as_f64());
    }
    fmu.variable(var).ok()?.start.as_deref()?.parse().ok()
}

/// The instances of the controller (the one with `theta_ctrl`) and of the plant (with
/// `theta_e`), when both are there.
fn controller_and_plant<'a>(fmus: &'a [(String, &Fmu)]) -> Option<(&'a str, &'a Fmu, &'a str)> {
    let (ci, cf) = fmus.iter().find(|(_, f)| f.variable("theta_ctrl").is_ok())?;
    let (pi, _) = fmus.iter().find(|(_, f)| f.variable("theta_e").is_ok())?;
    Some((ci.as_str(), *cf, pi.as_str()))
}

/// What the metrics and the figures' marks need at every communication point.
fn full_rate_vars(fmus: &[(String, &Fmu)]) -> Vec<VarRef> {
    let Some((ci, _, pi)) = controller_and_plant(fmus) else { return Vec::new() };
    let v = |i: &str, n: &str| VarRef { instance: i.into(), variable: n.into() };
    vec![v(pi, "speed"), v(pi, "i_d"), v(pi, "i_q"), v(ci, "theta_ctrl"), v(pi, "theta_e"), v(ci, "mode")]
}

fn metrics_of(s: &Scenario, fmus: &[(String, &Fmu)], variant: Option<&str>, trace: &Trace) -> Option<StartupMetrics> {
    let spec = s.metrics.as_ref()?;
    let (ci, cf, pi) = controller_and_plant(fmus)?;
    let tl = Timeline {
        t_terminal2: start_value(s, ci, cf, "t_terminal2", variant)?,
        t_terminal3: start_value(s, ci, cf, "t_terminal3", variant)?,
        stop: spec.until.unwrap_or(s.stop_time).min(s.stop_time),
        n_ref: spec.n_ref,
        window: 0.5,
    };
    let col = |n: &str| trace.column(n);
    Some(startup_metrics(
        &col("time")?,
        &col(&format!("{pi}.speed"))?,
        &col(&format!("{pi}.i_d"))?,
        &col(&format!("{pi}.i_q"))?,
        &col(&format!("{ci}.theta_ctrl"))?,
        &col(&format!("{pi}.theta_e"))?,
        &tl,
    ))
}

/// Run every variant of a scenario. `progress(run, t)` reports the simulated time.
pub fn run(
    scenario: &Scenario,
    fmu_dir: &Path,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Vec<RunResult>, StudyError> {
    run_with(scenario, fmu_dir, &[], progress)
}

/// [`run`], recording also `every_step` (beside what the metrics need) at every
/// communication point into [`RunResult::every_step`].
pub fn run_with(
    scenario: &Scenario,
    fmu_dir: &Path,
    every_step: &[VarRef],
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Vec<RunResult>, StudyError> {
    let files = scenario.fmu_files(fmu_dir);
    let opened: Vec<(String, Fmu)> =
        files.iter().map(|(n, p)| Ok((n.clone(), Fmu::open(p)?))).collect::<Result<_, FmuError>>()?;
    let refs: Vec<(String, &Fmu)> = opened.iter().map(|(n, f)| (n.clone(), f)).collect();
    let connections = connect_by_name(&refs);
    let record: Vec<VarRef> = refs
        .iter()
        .flat_map(|(n, f)| {
            f.md.variables
                .iter()
                .filter(|v| v.causality == "output")
                .map(|v| VarRef { instance: n.clone(), variable: v.name.clone() })
        })
        .collect();
    let order: Vec<(&str, &Fmu)> = refs.iter().map(|(n, f)| (n.as_str(), *f)).collect();
    let mut dense = full_rate_vars(&refs);
    for v in every_step {
        if !dense.contains(v) {
            dense.push(v.clone());
        }
    }
    let mut results = Vec::new();
    for name in scenario.run_names() {
        let variant = (name != "method").then_some(name.as_str());
        let mut cfg = scenario.config(variant, record.clone(), connections.clone());
        // the master records at the output interval (what trace.csv holds)
        cfg.output_interval = scenario.output_interval;
        let t0 = Instant::now();
        let rec =
            CoSim::new(&order, cfg)?.record_every_step(dense.clone()).run_recording(&mut |t| progress(&name, t))?;
        let wall = t0.elapsed().as_secs_f64();
        let metrics = metrics_of(scenario, &refs, variant, &rec.every_step);
        results.push(RunResult { name, trace: rec.trace, every_step: rec.every_step, wall, metrics });
    }
    Ok(results)
}

#[derive(Serialize)]
struct MetricsFile<'a> {
    scenario: &'a str,
    description: &'a str,
    runs: Vec<RunMetrics<'a>>,
    paper: PaperFigures,
}

#[derive(Serialize)]
struct RunMetrics<'a> {
    name: &'a str,
    wall_time_s: f64,
    real_time_factor: f64,
    metrics: Option<StartupMetrics>,
}

#[derive(Serialize)]
struct PaperFigures {
    dn_t23: f64,
    di_osc: f64,
    t_conv: f64,
}

/// Write the trace CSVs (recorded at the output interval), metrics.json and the figures.
pub fn write_outputs(scenario: &Scenario, results: &[RunResult], out: &Path) -> Result<Vec<PathBuf>, StudyError> {
    fs::create_dir_all(out).map_err(io_err(out))?;
    let mut written = Vec::new();
    for r in results {
        let file = if r.name == "method" { "trace.csv".to_string() } else { format!("trace-{}.csv", r.name) };
        let path = out.join(file);
        let f = fs::File::create(&path).map_err(io_err(&path))?;
        r.trace.write_csv(std::io::BufWriter::new(f)).map_err(|e| StudyError::Io(path.clone(), e.to_string()))?;
        written.push(path);
    }
    let span = scenario.stop_time - scenario.start_time;
    let mf = MetricsFile {
        scenario: &scenario.name,
        description: &scenario.description,
        runs: results
            .iter()
            .map(|r| RunMetrics {
                name: &r.name,
                wall_time_s: r.wall,
                real_time_factor: span / r.wall,
                metrics: r.metrics,
            })
            .collect(),
        paper: PaperFigures { dn_t23: PAPER_DN_T23, di_osc: PAPER_DI_OSC, t_conv: PAPER_T_CONV },
    };
    let path = out.join("metrics.json");
    let json = serde_json::to_string_pretty(&mf).map_err(|e| StudyError::Io(path.clone(), e.to_string()))?;
    fs::write(&path, json + "\n").map_err(io_err(&path))?;
    written.push(path);
    written.extend(figures(results, out)?);
    Ok(written)
}

fn col(t: &Trace, name: &str) -> Vec<f64> {
    t.column(name).unwrap_or_else(|| vec![f64::NAN; t.len()])
}

/// The figures like the paper's Figs. 6–10, runs side by side.
fn figures(results: &[RunResult], out: &Path) -> Result<Vec<PathBuf>, StudyError> {
    struct Cols {
        t: Vec<f64>,
        c: std::collections::HashMap<&'static str, Vec<f64>>,
        marks: Vec<f64>,
    }
    const NAMES: [(&str, &str); 19] = [
        ("n", "plant.speed"),
        ("n_est", "controller.speed_est"),
        ("iq_ref", "controller.iq_ref"),
        ("th_e", "plant.theta_e"),
        ("th_est", "controller.theta_est"),
        ("th_v", "controller.theta_virtual"),
        ("th_c", "controller.theta_ctrl"),
        ("th_comp", "controller.theta_comp"),
        ("i_a", "plant.i_a"),
        ("i_b", "plant.i_b"),
        ("i_c", "plant.i_c"),
        ("i_d", "plant.i_d"),
        ("i_q", "plant.i_q"),
        ("id_c", "controller.id_ctrl"),
        ("iq_c", "controller.iq_ctrl"),
        ("i_dc", "plant.i_dc"),
        ("i_dc_ref", "controller.i_dc_ref"),
        ("mode", "controller.mode"),
        ("torque", "plant.torque"),
    ];
    let data: Vec<Cols> = results
        .iter()
        .map(|r| {
            let c: std::collections::HashMap<_, _> = NAMES.iter().map(|(k, n)| (*k, col(&r.trace, n))).collect();
            let t = col(&r.trace, "time");
            // mode changes at the communication point where they happened (full rate)
            let (mode_t, mode) = match r.every_step.column("controller.mode") {
                Some(m) => (col(&r.every_step, "time"), m),
                None => (t.clone(), c["mode"].clone()),
            };
            let marks = mode.windows(2).zip(&mode_t[1..]).filter(|(w, _)| w[0] != w[1]).map(|(_, &t)| t).collect();
            Cols { t, c, marks }
        })
        .collect();
    let deg = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| wrap(x - y).to_degrees()).collect::<Vec<f64>>();
    let errs: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = data
        .iter()
        .map(|d| (deg(&d.c["th_c"], &d.c["th_e"]), deg(&d.c["th_est"], &d.c["th_e"]), deg(&d.c["th_v"], &d.c["th_e"])))
        .collect();
    let comp_deg: Vec<Vec<f64>> =
        data.iter().map(|d| d.c["th_comp"].iter().map(|x| x.to_degrees()).collect()).collect();
    let cols = results.len();
    let mut written = Vec::new();
    // one figure: `rows(i)` gives run i's panels; the grid puts runs side by side
    let mut fig = |file: &str, title: &str, per_run: Vec<Vec<plots::Panel<'_>>>| -> Result<(), StudyError> {
        let n_rows = per_run.iter().map(Vec::len).max().unwrap_or(0);
        let mut per_run: Vec<std::collections::VecDeque<plots::Panel<'_>>> =
            per_run.into_iter().map(Into::into).collect();
        let mut panels = Vec::new();
        for _ in 0..n_rows {
            for run in per_run.iter_mut() {
                panels.extend(run.pop_front());
            }
        }
        let path = out.join(file);
        plots::draw(&path, title, &panels, cols).map_err(|e| StudyError::Io(path.clone(), e))?;
        written.push(path);
        Ok(())
    };
    let series = |d: &'_ Cols, list: &[(&'static str, &'static str)]| -> Vec<(&'static str, Vec<f64>)> {
        list.iter().map(|(label, key)| (*label, d.c[key].clone())).collect()
    };
    let panel = |i: usize, what: &str, y_label: &'static str, lines: Vec<(&'static str, Vec<f64>)>| {
        (format!("{}: {what}", results[i].name), y_label, lines)
    };
    // (title, y label, lines) of one panel; the outer Vec is indexed by run
    type Spec = (String, &'static str, Vec<(&'static str, Vec<f64>)>);
    let specs_speed: Vec<Vec<Spec>> = (0..cols)
        .map(|i| vec![panel(i, "speed", "rpm", series(&data[i], &[("n (true)", "n"), ("n_est", "n_est")]))])
        .collect();
    let specs_pos: Vec<Vec<Spec>> = (0..cols)
        .map(|i| {
            vec![
                panel(
                    i,
                    "electrical angles",
                    "rad",
                    series(&data[i], &[("theta_e (true)", "th_e"), ("theta_est", "th_est"), ("theta_virtual", "th_v")]),
                ),
                panel(
                    i,
                    "angle errors against theta_e, and theta_comp",
                    "deg",
                    vec![
                        ("theta_ctrl - theta_e", errs[i].0.clone()),
                        ("theta_est - theta_e", errs[i].1.clone()),
                        ("theta_virtual - theta_e", errs[i].2.clone()),
                        ("theta_comp", comp_deg[i].clone()),
                    ],
                ),
            ]
        })
        .collect();
    let specs_cur: Vec<Vec<Spec>> = (0..cols)
        .map(|i| {
            vec![panel(i, "i_a, i_b, i_c", "A", series(&data[i], &[("i_a", "i_a"), ("i_b", "i_b"), ("i_c", "i_c")]))]
        })
        .collect();
    let specs_dq: Vec<Vec<Spec>> = (0..cols)
        .map(|i| {
            vec![
                panel(i, "true motor i_d, i_q", "A", series(&data[i], &[("i_d", "i_d"), ("i_q", "i_q")])),
                panel(
                    i,
                    "control frame id_ctrl, iq_ctrl, iq_ref",
                    "A",
                    series(&data[i], &[("id_ctrl", "id_c"), ("iq_ctrl", "iq_c"), ("iq_ref", "iq_ref")]),
                ),
                panel(i, "DC link", "A", series(&data[i], &[("i_dc", "i_dc"), ("i_dc_ref", "i_dc_ref")])),
            ]
        })
        .collect();
    fn to_panels<'a>(specs: &'a [Vec<Spec>], data: &'a [Cols]) -> Vec<Vec<plots::Panel<'a>>> {
        specs
            .iter()
            .zip(data)
            .map(|(run, d)| {
                run.iter()
                    .map(|(title, y_label, lines)| plots::Panel {
                        title: title.clone(),
                        y_label,
                        t: &d.t,
                        series: lines.iter().map(|(label, y)| plots::Series { label, y }).collect(),
                        marks: d.marks.clone(),
                    })
                    .collect()
            })
            .collect()
    }
    fig("speed.svg", "Speed (cf. the paper's Fig. 6)", to_panels(&specs_speed, &data))?;
    fig("positions.svg", "Positions and angle errors (cf. Figs. 7-8)", to_panels(&specs_pos, &data))?;
    fig("currents.svg", "Three-phase currents into the cable (cf. Fig. 9)", to_panels(&specs_cur, &data))?;
    fig("dq.svg", "True dq and control-frame currents, DC link (cf. Fig. 10)", to_panels(&specs_dq, &data))?;
    Ok(written)
}

fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("never".into(), |v| format!("{v:.digits$}"))
}

/// The metrics table: one row per run, then the paper.
pub fn table(results: &[RunResult], span: f64) -> String {
    let mut s = format!(
        "{:<12} {:>9} {:>9} {:>11} {:>9} {:>8} {:>11} {:>8} {:>7}\n",
        "run", "dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err", "wall", "RTF"
    );
    s.push_str(&format!(
        "{:<12} {:>9} {:>9} {:>11} {:>9} {:>8} {:>11} {:>8} {:>7}\n",
        "", "[rpm]", "[rpm]", "[rpm]", "[A]", "[s]", "[deg]", "[s]", "[x]"
    ));
    for r in results {
        match &r.metrics {
            Some(m) => s.push_str(&format!(
                "{:<12} {:>9.2} {:>9.2} {:>11.2} {:>9.4} {:>8} {:>11.2} {:>8.2} {:>7.1}\n",
                r.name,
                m.dn_t12,
                m.dn_t23,
                m.dn_switch,
                m.di_osc,
                fmt_opt(m.t_conv, 3),
                m.angle_err_deg,
                r.wall,
                span / r.wall
            )),
            None => s.push_str(&format!(
                "{:<12} {:>9} {:>9} {:>11} {:>9} {:>8} {:>11} {:>8.2} {:>7.1}\n",
                r.name,
                "-",
                "-",
                "-",
                "-",
                "-",
                "-",
                r.wall,
                span / r.wall
            )),
        }
    }
    s.push_str(&format!(
        "{:<12} {:>9} {:>9.2} {:>11} {:>9.4} {:>8.3} {:>11} {:>8} {:>7}\n",
        "paper", "~0", PAPER_DN_T23, "-", PAPER_DI_OSC, PAPER_T_CONV, "-", "-", "-"
    ));
    s
}
