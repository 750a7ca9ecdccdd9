//! csifoc-study — the main job: build the FMUs when stale, run a scenario's variants through the Rust FMI
//! master, compute the startup and step figures, write trace.csv, metrics.json, the
//! figures (SVG and PNG at one and two paper columns) and report.html, and print the table
//! (beside the paper's numbers for the paper scenario).
//!
//! Owns: what a study produces and where (`target/run/<scenario>/`). Must not hold model
//! equations nor FMI plumbing: it drives the FMUs only through `csifoc-master`, builds them
//! only through `csifoc-packager`, and knows nothing of the CLI. Also holds [`metrics`] (the
//! startup and step figures of docs/design.md §5, over any trace) and the Monte Carlo
//! studies ([`monte_carlo`]).

#![forbid(unsafe_code)]

pub mod figures;
pub mod font;
pub mod metrics;
pub mod monte_carlo;
pub mod plots;
pub mod report;

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::metrics::{StartupMetrics, Step, StepKind, StepMetrics, Timeline, startup_metrics, step_metrics};
pub use csifoc_master::cosim::connect_by_name;
use csifoc_master::cosim::{CoSim, Trace, VarRef};
use csifoc_master::scenario::Scenario;
use csifoc_master::{Fmu, FmuError};
use csifoc_packager as packager;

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

/// The paper's reported figures (docs/design.md §1), for the table.
pub const PAPER_DN_T23: f64 = 11.0;
/// The paper's current oscillation [A].
pub const PAPER_DI_OSC: f64 = 0.09;
/// The paper's convergence time [s].
pub const PAPER_T_CONV: f64 = 0.7;

/// Bring the FMUs for this machine in `target/fmu/` of the checkout the current directory
/// is in up to date ([`packager::update_host`]: cargo rebuilds what changed, an archive is
/// rewritten when its binary or content changed); returns whether one was rewritten. Fails
/// outside a checkout, saying how to give the FMUs instead.
pub fn ensure_fmus() -> Result<bool, StudyError> {
    let written = packager::update_host(&packager::fmu_dir()).map_err(|e| StudyError::Build(e.to_string()))?;
    for p in &written {
        eprintln!("packaged {}", p.display());
    }
    Ok(!written.is_empty())
}

/// The folder of the FMUs a run uses: `given` (`--fmu-dir`), else `$CSIFOC_FMU_DIR`, both
/// taken as they are; else, in a checkout, its `target/fmu/` brought up to date by
/// [`ensure_fmus`]; outside a checkout, an error saying how to give them.
pub fn fmus_for_run(given: Option<PathBuf>) -> Result<PathBuf, StudyError> {
    if let Some(d) = given.or_else(|| std::env::var_os("CSIFOC_FMU_DIR").map(PathBuf::from)) {
        return Ok(d);
    }
    packager::checkout("`csifoc run` without `--fmu-dir` (it builds the checkout's FMUs)")
        .map_err(|e| StudyError::Build(e.to_string()))?;
    ensure_fmus()?;
    Ok(packager::fmu_dir())
}

/// One run of a scenario.
pub struct RunResult {
    /// Variant name ("method", "baseline", ...).
    pub name: String,
    /// Every output of every instance at the scenario's output interval (`trace.csv`).
    pub trace: Trace,
    /// `time` and what needs the full rate (the metrics' signals, the mode for the figures'
    /// mode bands, the controller's `speed_ref` input for n_ref, and what [`run_with`] was
    /// asked for) at every communication point.
    pub every_step: Trace,
    /// Wall time of the co-simulation [s].
    pub wall: f64,
    /// The startup figures, when the scenario asks for them.
    pub metrics: Option<StartupMetrics>,
    /// The timeline the startup figures were taken on.
    pub timeline: Option<Timeline>,
    /// Whether the controller ever entered terminal 3 (mode 5); `t_conv` applies only then.
    pub entered_terminal3: bool,
    /// The figures of each speed-reference and load-torque step after the startup.
    pub steps: Vec<StepMetrics>,
    /// The start values this run set (scenario parameters and the variant's overrides).
    pub parameters: Vec<(String, f64)>,
    /// Every parameter of every instance as in effect in this run: the value the run set,
    /// else the modelDescription's start value.
    pub parameters_in_effect: Vec<(String, f64)>,
    /// The FMUs this run used, from the modelDescriptions the master loaded.
    pub fmus: Vec<FmuInfo>,
    /// Whether this is the paper's scenario (its reported figures apply).
    pub paper_reference: bool,
}

/// Where an FMU came from: what its modelDescription says.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FmuInfo {
    /// Instance name in the scenario.
    pub instance: String,
    /// The archive.
    pub file: String,
    /// modelName.
    pub model_name: String,
    /// guid.
    pub guid: String,
    /// version (the model's version attribute; "unknown" if absent).
    pub version: String,
    /// generationTool ("unknown" if absent).
    pub generation_tool: String,
    /// fmiVersion.
    pub fmi_version: String,
}

/// The `version` and `generationTool` attributes of the archive's modelDescription.xml.
fn md_attributes(path: &Path) -> (Option<String>, Option<String>) {
    use std::io::Read as _;
    let text = (|| {
        let mut zip = zip::ZipArchive::new(fs::File::open(path).ok()?).ok()?;
        let mut s = String::new();
        zip.by_name("modelDescription.xml").ok()?.take(16 << 20).read_to_string(&mut s).ok()?;
        Some(s)
    })();
    let Some(text) = text else { return (None, None) };
    let mut reader = quick_xml::Reader::from_str(&text);
    loop {
        match reader.read_event() {
            Ok(quick_xml::events::Event::Start(e)) | Ok(quick_xml::events::Event::Empty(e))
                if e.name().as_ref() == b"fmiModelDescription" =>
            {
                let get = |k: &[u8]| {
                    e.attributes()
                        .flatten()
                        .find(|a| a.key.as_ref() == k)
                        .and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
                };
                return (get(b"version"), get(b"generationTool"));
            }
            Ok(quick_xml::events::Event::Eof) | Err(_) => return (None, None),
            _ => {}
        }
    }
}

fn fmu_info(instance: &str, f: &Fmu) -> FmuInfo {
    let (version, tool) = md_attributes(&f.path);
    FmuInfo {
        instance: instance.into(),
        file: f.path.file_name().map_or_else(|| f.path.display().to_string(), |n| n.to_string_lossy().into_owned()),
        model_name: f.md.model_name.clone(),
        guid: f.md.guid.clone(),
        version: version.unwrap_or_else(|| "unknown".into()),
        generation_tool: tool.unwrap_or_else(|| "unknown".into()),
        fmi_version: f.md.fmi_version.clone(),
    }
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
    let mut out =
        vec![v(pi, "speed"), v(pi, "i_d"), v(pi, "i_q"), v(ci, "theta_ctrl"), v(pi, "theta_e"), v(ci, "mode")];
    // the speed reference the controller was given (an input, read back), for n_ref
    if fmus.iter().any(|(n, f)| n == ci && f.variable("speed_ref").is_ok()) {
        out.push(v(ci, "speed_ref"));
    }
    out
}

/// The speed-reference and load-torque steps after the startup: single sets (not ramps)
/// of `<controller>.speed_ref` or `<plant>.load_torque` at or after the end of the startup
/// window (`[metrics] until`, else t_terminal3).
fn steps_of(s: &Scenario, fmus: &[(String, &Fmu)], variant: Option<&str>, startup_end: f64) -> Vec<Step> {
    let Some((ci, cf, pi)) = controller_and_plant(fmus) else { return Vec::new() };
    let pf = fmus.iter().find(|(n, _)| n == pi).map(|(_, f)| *f);
    let (sr, lt) = (format!("{ci}.speed_ref"), format!("{pi}.load_torque"));
    let mut n_ref = start_value(s, ci, cf, "speed_ref", variant).unwrap_or(f64::NAN);
    let mut load = pf.and_then(|f| start_value(s, pi, f, "load_torque", variant)).unwrap_or(0.0);
    let mut events: Vec<&csifoc_master::scenario::Event> =
        s.events.iter().filter(|e| e.until.is_none() && (e.set == sr || e.set == lt)).collect();
    events.sort_by(|a, b| a.time.total_cmp(&b.time));
    let mut out: Vec<Step> = Vec::new();
    for e in &events {
        let v = e.value.as_f64();
        let (kind, from) = if e.set == sr {
            (StepKind::SpeedRef, std::mem::replace(&mut n_ref, v))
        } else {
            (StepKind::LoadTorque, std::mem::replace(&mut load, v))
        };
        if e.time + 1e-12 < startup_end {
            continue;
        }
        if let Some(last) = out.last_mut() {
            last.until = last.until.min(e.time);
        }
        out.push(Step { kind, time: e.time, from, to: v, n_ref, until: s.stop_time });
    }
    out
}

fn timeline_of(s: &Scenario, fmus: &[(String, &Fmu)], variant: Option<&str>) -> Option<Timeline> {
    let spec = s.metrics.as_ref()?;
    let (ci, cf, _) = controller_and_plant(fmus)?;
    Some(Timeline {
        t_terminal2: start_value(s, ci, cf, "t_terminal2", variant)?,
        t_terminal3: start_value(s, ci, cf, "t_terminal3", variant)?,
        stop: spec.until.unwrap_or(s.stop_time).min(s.stop_time),
        n_ref: spec.n_ref,
        window: 0.5,
    })
}

/// How far the run's timeline moved against the parameters' (s): the controller counts
/// its switch times from the end of align, which a park check's extension or an automatic
/// restart moves (docs/design.md §4.6, §4.7). From the trace's `mode`: the time of the
/// last entry into I-f (mode 2) less `t_align`; 0 when there is none or it is on time.
fn timeline_shift(time: &[f64], mode: &[f64], t_align: f64) -> f64 {
    let entered_if =
        (1..mode.len().min(time.len())).rev().find(|&k| mode[k] == 2.0 && mode[k - 1] == 1.0).map(|k| time[k]);
    match entered_if {
        // the trace's samples come every output interval: a switch on time shows within one
        Some(t) if t - t_align > time.get(1).map_or(0.0, |t1| t1 - time[0]) => t - t_align,
        _ => 0.0,
    }
}

fn metrics_of(s: &Scenario, fmus: &[(String, &Fmu)], variant: Option<&str>, trace: &Trace) -> Option<StartupMetrics> {
    let mut tl = timeline_of(s, fmus, variant)?;
    let (ci, cf, pi) = controller_and_plant(fmus)?;
    let col = |n: &str| trace.column(n);
    let time = col("time");
    if let (Some(time), Some(mode), Some(t_align)) =
        (&time, col(&format!("{ci}.mode")), start_value(s, ci, cf, "t_align", variant))
    {
        let shift = timeline_shift(time, &mode, t_align);
        tl.t_terminal2 += shift;
        tl.t_terminal3 += shift;
    }
    Some(startup_metrics(
        &time?,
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
    let opened = open_fmus(scenario, fmu_dir)?;
    let refs: Vec<(String, &Fmu)> = opened.iter().map(|(n, f)| (n.clone(), f)).collect();
    run_opened(scenario, &refs, every_step, progress)
}

/// Open the FMU of every instance of `[fmus]` (in `fmu_dir` when relative).
pub fn open_fmus(scenario: &Scenario, fmu_dir: &Path) -> Result<Vec<(String, Fmu)>, StudyError> {
    Ok(scenario
        .fmu_files(fmu_dir)
        .iter()
        .map(|(n, p)| Ok((n.clone(), Fmu::open(p)?)))
        .collect::<Result<_, FmuError>>()?)
}

/// [`run_with`] on FMUs already open: `refs` gives each instance of `[fmus]` its FMU.
pub fn run_opened(
    scenario: &Scenario,
    refs: &[(String, &Fmu)],
    every_step: &[VarRef],
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Vec<RunResult>, StudyError> {
    run_opened_recording(scenario, refs, every_step, true, progress)
}

/// [`run_opened`]; with `trace = false` the outputs are not recorded at the output interval
/// ([`RunResult::trace`] has only its `time` column): a study's run reads only what is
/// recorded at every step.
pub fn run_opened_recording(
    scenario: &Scenario,
    refs: &[(String, &Fmu)],
    every_step: &[VarRef],
    trace: bool,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Vec<RunResult>, StudyError> {
    // every name, where it is set and every value, before the first step (master::scenario)
    scenario.check(refs).map_err(|e| StudyError::Scenario(e.to_string()))?;
    let connections = scenario.connections(refs);
    let record: Vec<VarRef> = refs
        .iter()
        .filter(|_| trace)
        .flat_map(|(n, f)| {
            f.md.variables
                .iter()
                .filter(|v| v.causality == "output")
                .map(|v| VarRef { instance: n.clone(), variable: v.name.clone() })
        })
        .collect();
    let order: Vec<(&str, &Fmu)> = refs.iter().map(|(n, f)| (n.as_str(), *f)).collect();
    let mut dense = full_rate_vars(refs);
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
        let metrics = metrics_of(scenario, refs, variant, &rec.every_step);
        let timeline = timeline_of(scenario, refs, variant);
        let ci = controller_and_plant(refs).map(|(c, _, p)| (c.to_string(), p.to_string()));
        let entered_terminal3 = ci
            .as_ref()
            .and_then(|(c, _)| rec.every_step.column_index(&format!("{c}.mode")))
            .is_some_and(|m| rec.every_step.rows().any(|r| r[m] == 5.0));
        let startup_end = timeline
            .map_or(scenario.stop_time, |t| scenario.metrics.as_ref().and_then(|m| m.until).unwrap_or(t.t_terminal3));
        // (the columns are copied only for a scenario with such steps)
        let step_list = if ci.is_some() { steps_of(scenario, refs, variant, startup_end) } else { Vec::new() };
        let steps =
            match ci.as_ref().filter(|_| !step_list.is_empty()).and_then(|(_, p)| {
                Some((rec.every_step.column("time")?, rec.every_step.column(&format!("{p}.speed"))?))
            }) {
                Some((t, n)) => step_list.iter().map(|st| step_metrics(&t, &n, st)).collect(),
                None => Vec::new(),
            };
        let overrides: Vec<(String, f64)> = scenario
            .config(variant, Vec::new(), Vec::new())
            .start_values
            .iter()
            .map(|(r, v)| (r.to_string(), v.as_f64()))
            .collect();
        // every parameter in effect: the scenario's value, else the modelDescription's start
        let parameters_in_effect = refs
            .iter()
            .flat_map(|(inst, f)| {
                f.md.variables.iter().filter(|v| v.causality == "parameter").filter_map(move |v| {
                    Some((format!("{inst}.{}", v.name), start_value(scenario, inst, f, &v.name, variant)?))
                })
            })
            .collect();
        let parameters = overrides;
        results.push(RunResult {
            name,
            trace: rec.trace,
            every_step: rec.every_step,
            wall,
            metrics,
            timeline,
            entered_terminal3,
            steps,
            parameters,
            parameters_in_effect,
            fmus: refs.iter().map(|(n, f)| fmu_info(n, f)).collect(),
            paper_reference: scenario.name == "paper",
        });
    }
    Ok(results)
}

/// What does not depend on the run: the tool, the commit, the FMUs.
#[derive(Clone, Debug, Serialize)]
pub struct Provenance {
    /// `csifoc <version>`.
    pub tool: String,
    /// `git rev-parse HEAD` of the repository, "unknown" where there is none; with
    /// " (modified)" when the work tree has uncommitted changes.
    pub commit: String,
    /// The FMUs of the first run (every run uses the same archives).
    pub fmus: Vec<FmuInfo>,
}

/// The commit of the csifoc checkout the current directory is in (`git rev-parse HEAD`,
/// " (modified)" with uncommitted changes), best effort (never fails): "unknown" outside a
/// checkout or without git.
pub fn git_commit() -> String {
    let Some(root) = std::env::current_dir().ok().and_then(|d| packager::checkout_above(&d)) else {
        return "unknown".into();
    };
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(&root)
            .stderr(std::process::Stdio::null())
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match git(&["rev-parse", "HEAD"]) {
        Some(h) if !h.is_empty() => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
            if dirty { format!("{h} (modified)") } else { h }
        }
        _ => "unknown".into(),
    }
}

/// The provenance of a set of runs.
pub fn provenance(results: &[RunResult]) -> Provenance {
    Provenance {
        tool: format!("csifoc {}", env!("CARGO_PKG_VERSION")),
        commit: git_commit(),
        fmus: results.first().map(|r| r.fmus.clone()).unwrap_or_default(),
    }
}

/// One figure with its unit, or why there is none.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Figure {
    /// The value (null when not applicable or never reached).
    pub value: Option<f64>,
    /// Unit.
    pub unit: &'static str,
    /// `value`, `never` (a time that is not reached) or `n/a` (does not apply to this run).
    pub status: &'static str,
}

fn figure(key: &str, value: Option<f64>, applies: bool) -> Figure {
    let unit = crate::metrics::definition(key).map_or("", |d| d.unit);
    match (applies, value) {
        (false, _) => Figure { value: None, unit, status: "n/a" },
        (true, Some(v)) if v.is_finite() => Figure { value: Some(v), unit, status: "value" },
        (true, _) => Figure { value: None, unit, status: "never" },
    }
}

/// The startup figures of a run by key, with `n/a` where one does not apply.
pub fn startup_figures(r: &RunResult) -> Vec<(&'static str, Figure)> {
    let Some(m) = &r.metrics else { return Vec::new() };
    vec![
        ("dn_t12", figure("dn_t12", Some(m.dn_t12), true)),
        ("dn_t23", figure("dn_t23", Some(m.dn_t23), true)),
        ("dn_switch", figure("dn_switch", Some(m.dn_switch), true)),
        ("di_osc", figure("di_osc", Some(m.di_osc), true)),
        ("t_conv", figure("t_conv", m.t_conv, r.entered_terminal3)),
        ("angle_err_deg", figure("angle_err_deg", Some(m.angle_err_deg), true)),
    ]
}

/// The figures of one step by key, with `n/a` where one does not apply.
pub fn step_figures(m: &StepMetrics) -> Vec<(&'static str, Figure)> {
    let sp = m.step.kind == StepKind::SpeedRef;
    vec![
        ("rise_time", figure("rise_time", m.rise_time, sp)),
        ("overshoot_pct", figure("overshoot_pct", m.overshoot_pct, sp)),
        ("settling_time", figure("settling_time", m.settling_time, true)),
        ("dip_rpm", figure("dip_rpm", m.dip_rpm, !sp)),
        ("recovery_time", figure("recovery_time", m.recovery_time, !sp)),
    ]
}

#[derive(Serialize)]
struct MetricsFile<'a> {
    scenario: &'a str,
    description: &'a str,
    provenance: Provenance,
    definitions: &'static [crate::metrics::MetricDef],
    parameters: MetricParameters,
    runs: Vec<RunMetrics<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    paper: Option<PaperFigures>,
}

#[derive(Serialize)]
struct MetricParameters {
    /// Tolerance of t_conv [deg].
    t_conv_tol_deg: f64,
    /// Settling band after a speed-reference step [fraction of the step].
    settle_band_step: f64,
    /// Settling band after a load step [fraction of n_ref].
    settle_band_load: f64,
}

#[derive(Serialize)]
struct StepEntry {
    #[serde(flatten)]
    step: Step,
    figures: std::collections::BTreeMap<&'static str, Figure>,
}

#[derive(Serialize)]
struct RunMetrics<'a> {
    name: &'a str,
    wall_time_s: f64,
    real_time_factor: f64,
    /// The raw startup figures (null t_conv: never below the tolerance).
    metrics: Option<StartupMetrics>,
    /// The same with units, and `n/a` where a figure does not apply to the run.
    startup: std::collections::BTreeMap<&'static str, Figure>,
    timeline: Option<Timeline>,
    entered_terminal3: bool,
    steps: Vec<StepEntry>,
    /// The start values this run set.
    parameters: std::collections::BTreeMap<String, f64>,
    /// Every parameter as in effect (set by the run, else the modelDescription's start).
    parameters_in_effect: std::collections::BTreeMap<String, f64>,
}

#[derive(Serialize)]
struct PaperFigures {
    dn_t23: f64,
    di_osc: f64,
    t_conv: f64,
}

/// Write the trace CSVs (recorded at the output interval), metrics.json, the figures and
/// report.html. The report quotes the scenario file found in `scenarios/` whose content
/// equals `scenario` ([`write_outputs_with_source`] takes the text directly).
pub fn write_outputs(scenario: &Scenario, results: &[RunResult], out: &Path) -> Result<Vec<PathBuf>, StudyError> {
    let source = find_source(scenario);
    write_outputs_with_source(scenario, source.as_ref().map(|(p, t)| (p.as_str(), t.as_str())), results, out)
}

/// The shipped scenario (`scenarios/*.toml`, compiled in) that parses to `scenario`:
/// (name, text).
fn find_source(scenario: &Scenario) -> Option<(String, String)> {
    csifoc_master::shipped::all().find_map(|s| {
        let parsed = s.scenario().ok()?;
        same_content(&parsed, scenario).then(|| (s.origin(), s.text.to_string()))
    })
}

/// Whether two scenarios say the same (every key of the file; not where they were read).
fn same_content(a: &Scenario, b: &Scenario) -> bool {
    a.name == b.name
        && a.description == b.description
        && a.start_time == b.start_time
        && a.stop_time == b.stop_time
        && a.step == b.step
        && a.output_interval == b.output_interval
        && a.fmus == b.fmus
        && a.record_after == b.record_after
        && a.parameters == b.parameters
        && a.events == b.events
        && a.variants == b.variants
        && a.metrics == b.metrics
        && a.study == b.study
}

/// [`write_outputs`] with the scenario file's name and text for the report.
pub fn write_outputs_with_source(
    scenario: &Scenario,
    source: Option<(&str, &str)>,
    results: &[RunResult],
    out: &Path,
) -> Result<Vec<PathBuf>, StudyError> {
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
    let prov = provenance(results);
    let mf = MetricsFile {
        scenario: &scenario.name,
        description: &scenario.description,
        provenance: prov.clone(),
        definitions: &crate::metrics::DEFINITIONS,
        parameters: MetricParameters {
            t_conv_tol_deg: crate::metrics::T_CONV_TOL_DEG,
            settle_band_step: crate::metrics::SETTLE_BAND_STEP,
            settle_band_load: crate::metrics::SETTLE_BAND_LOAD,
        },
        runs: results
            .iter()
            .map(|r| RunMetrics {
                name: &r.name,
                wall_time_s: r.wall,
                real_time_factor: span / r.wall,
                metrics: r.metrics,
                startup: startup_figures(r).into_iter().collect(),
                timeline: r.timeline,
                entered_terminal3: r.entered_terminal3,
                steps: r
                    .steps
                    .iter()
                    .map(|m| StepEntry { step: m.step, figures: step_figures(m).into_iter().collect() })
                    .collect(),
                parameters: r.parameters.iter().cloned().collect(),
                parameters_in_effect: r.parameters_in_effect.iter().cloned().collect(),
            })
            .collect(),
        paper: results.iter().any(|r| r.paper_reference).then_some(PaperFigures {
            dn_t23: PAPER_DN_T23,
            di_osc: PAPER_DI_OSC,
            t_conv: PAPER_T_CONV,
        }),
    };
    let path = out.join("metrics.json");
    let json = serde_json::to_string_pretty(&mf).map_err(|e| StudyError::Io(path.clone(), e.to_string()))?;
    fs::write(&path, json + "\n").map_err(io_err(&path))?;
    written.push(path);
    let figs = figures_of(scenario, results, out)?;
    let report = out.join("report.html");
    let html = report::html(scenario, source, results, &prov, &figs, &table(results, span));
    fs::write(&report, html).map_err(io_err(&report))?;
    written.extend(figs);
    written.push(report);
    Ok(written)
}

fn figures_of(scenario: &Scenario, results: &[RunResult], out: &Path) -> Result<Vec<PathBuf>, StudyError> {
    let speed_ref = results
        .iter()
        .map(|r| {
            let name = r.every_step.names.iter().find(|n| n.ends_with(".speed_ref"))?.clone();
            Some((r.every_step.column("time")?, r.every_step.column(&name)?))
        })
        .collect();
    let ctx = figures::Context {
        span: (scenario.start_time, scenario.stop_time),
        t_terminal2: results.first().and_then(|r| r.timeline).map(|t| t.t_terminal2),
        speed_ref,
    };
    figures::write_all(results, &ctx, out).map_err(|e| StudyError::Io(out.to_path_buf(), e))
}

/// A value for the table: scientific notation below 0.01 (and above 1e5), else `digits`
/// decimals.
pub fn fmt_value(v: f64, digits: usize) -> String {
    if v == 0.0 {
        return format!("{:.digits$}", 0.0);
    }
    if v.abs() < 0.01 || v.abs() >= 1e5 { format!("{v:.2e}") } else { format!("{v:.digits$}") }
}

fn fmt_figure(f: &Figure, digits: usize) -> String {
    match f.status {
        "value" => fmt_value(f.value.unwrap_or(f64::NAN), digits),
        other => other.to_string(),
    }
}

/// The metrics table: one row per run (startup figures, `n/a` where one does not apply),
/// the paper's figures for the paper scenario only, then the step figures per run.
pub fn table(results: &[RunResult], span: f64) -> String {
    let any = results.iter().any(|r| r.metrics.is_some());
    let keys: &[&str] = if any { &["dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err_deg"] } else { &[] };
    let heads: &[&str] = if any { &["dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err"] } else { &[] };
    let unit = |k: &str| crate::metrics::definition(k).map_or("", |d| d.unit);
    let nw = results.iter().map(|r| r.name.len() + 1).max().unwrap_or(0).max(12);
    let mut s = format!("{:<nw$}", "run");
    for h in heads.iter() {
        s.push_str(&format!(" {h:>10}"));
    }
    s.push_str(&format!(" {:>8} {:>7}\n{:<nw$}", "wall", "RTF", ""));
    for k in keys.iter() {
        s.push_str(&format!(" {:>10}", format!("[{}]", unit(k))));
    }
    s.push_str(&format!(" {:>8} {:>7}\n", "[s]", "[x]"));
    for r in results {
        s.push_str(&format!("{:<nw$}", r.name));
        let figs = startup_figures(r);
        if figs.is_empty() {
            for _ in keys.iter() {
                s.push_str(&format!(" {:>10}", "-"));
            }
        }
        for (k, f) in &figs {
            let digits = if *k == "di_osc" {
                4
            } else if *k == "t_conv" {
                3
            } else {
                2
            };
            s.push_str(&format!(" {:>10}", fmt_figure(f, digits)));
        }
        s.push_str(&format!(" {:>8.2} {:>7.1}\n", r.wall, span / r.wall));
    }
    if results.iter().any(|r| r.paper_reference) {
        s.push_str(&format!(
            "{:<nw$} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>8} {:>7}\n",
            "paper",
            "~0",
            format!("{PAPER_DN_T23:.2}"),
            "-",
            format!("{PAPER_DI_OSC:.4}"),
            format!("{PAPER_T_CONV:.3}"),
            "-",
            "-",
            "-"
        ));
    }
    if results.iter().any(|r| !r.steps.is_empty()) {
        s.push_str(&format!(
            "\n{:<nw$} {:<11} {:>7} {:>16} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
            "run", "step", "t [s]", "from -> to", "rise [s]", "over [%]", "settle [s]", "dip [rpm]", "recov [s]"
        ));
        for r in results {
            for m in &r.steps {
                let (kind, u) = match m.step.kind {
                    StepKind::SpeedRef => ("speed_ref", "rpm"),
                    StepKind::LoadTorque => ("load_torque", "N.m"),
                };
                s.push_str(&format!(
                    "{:<nw$} {:<11} {:>7.2} {:>16}",
                    r.name,
                    kind,
                    m.step.time,
                    format!("{} -> {} {u}", m.step.from, m.step.to)
                ));
                for (k, f) in step_figures(m) {
                    s.push_str(&format!(" {:>10}", fmt_figure(&f, if k == "overshoot_pct" { 2 } else { 3 })));
                }
                s.push('\n');
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::timeline_shift;

    #[test]
    fn the_timeline_moves_with_an_extended_align_or_a_restart_and_not_otherwise() {
        let time: Vec<f64> = (0..6000).map(|k| k as f64 * 1e-3).collect();
        let modes = |switches: &[(f64, f64)]| -> Vec<f64> {
            time.iter().map(|&t| switches.iter().rev().find(|(at, _)| t >= *at).map_or(0.0, |(_, m)| *m)).collect()
        };
        // on time: align at 0, I-f at t_align = 0.5 s
        assert_eq!(timeline_shift(&time, &modes(&[(0.0, 1.0), (0.5, 2.0)]), 0.5), 0.0);
        // align held 0.12 s longer by the park check
        let s = timeline_shift(&time, &modes(&[(0.0, 1.0), (0.62, 2.0)]), 0.5);
        assert!((s - 0.12).abs() < 1e-9, "{s}");
        // a fault at 1.2 s, the restart at 2.2 s: the last start counts
        let s = timeline_shift(&time, &modes(&[(0.0, 1.0), (0.5, 2.0), (1.2, 7.0), (2.2, 1.0), (2.7, 2.0)]), 0.5);
        assert!((s - 2.2).abs() < 1e-9, "{s}");
        // never reached I-f
        assert_eq!(timeline_shift(&time, &modes(&[(0.0, 1.0), (0.3, 7.0)]), 0.5), 0.0);
    }
}
