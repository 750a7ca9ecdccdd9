//! `csifoc._native`: the csifoc FMI master for Python. [`simulate`] runs a scenario — a file
//! or its TOML text — through the same code as `csifoc run` (scenario checks, the Rust
//! master, the startup figures) and hands the runs back as plain Python values; the
//! package's `csifoc/__init__.py` turns the columns into numpy arrays. [`study_plan`],
//! [`study_case`] and [`write_study`] are the three steps of a Monte Carlo study that
//! `python -m csifoc.study` spreads over Dask: check and draw, run one draw, write the
//! results.
//!
//! Owns: the conversion of runs to Python objects and of the master's errors to
//! `csifoc.SimulationError`. Must not hold scenario rules, FMI plumbing or study logic: it
//! calls `master::scenario`, `master::study_table` and `study`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use csifoc_master::cosim::Algorithm;
use csifoc_master::scenario::{ScalarValue, Scenario};
use csifoc_master::ssp::{SspOptions, SspSystem};
use csifoc_master::{Fmu, ModelDescription, fmu, shipped};
use csifoc_packager as packager;
use csifoc_study as study;
use csifoc_study::monte_carlo::{self, Execution, Record};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt, PyList};

create_exception!(
    _native,
    SimulationError,
    PyException,
    "The master refused or could not run the scenario; the message says why and where."
);

/// The text of a scenario and the name messages give it: the file `scenario` names, or
/// `scenario` itself as TOML text when it is not a file.
fn source(scenario: &str) -> Result<(String, String), String> {
    let p = Path::new(scenario);
    let is_text = scenario.contains('\n') || (scenario.contains('=') && !p.is_file());
    if is_text {
        return Ok((scenario.to_string(), "<scenario text>".to_string()));
    }
    // the name of a shipped scenario (compiled in), unless a file of that name is here
    if !p.exists()
        && let Some(s) = shipped::find(scenario)
    {
        return Ok((s.text.to_string(), s.origin()));
    }
    match std::fs::read_to_string(p) {
        Ok(t) => Ok((t, scenario.to_string())),
        // the master's own message for a file it cannot read
        Err(_) => Err(Scenario::load(p).err().map_or_else(|| format!("{scenario}: cannot read"), |e| e.to_string())),
    }
}

/// The shipped scenarios (compiled in): `(name, description)` in the order of their names.
#[pyfunction]
fn scenarios() -> PyResult<Vec<(String, String)>> {
    shipped::all()
        .map(|s| {
            let sc = s.scenario().map_err(|e| SimulationError::new_err(e.to_string()))?;
            Ok((s.name.to_string(), sc.description))
        })
        .collect()
}

/// Where the FMUs are taken from when no folder is given: `$CSIFOC_FMU_DIR`, else the
/// checkout's `target/fmu` (or `target/fmu` of the current directory outside one).
#[pyfunction]
fn default_fmu_dir() -> PathBuf {
    std::env::var_os("CSIFOC_FMU_DIR").map_or_else(packager::fmu_dir, PathBuf::from)
}

/// Scenario from a path, or from TOML text when `scenario` is not a file.
fn load(scenario: &str) -> Result<Scenario, String> {
    let (text, origin) = source(scenario)?;
    Scenario::parse(&text, &origin).map_err(|e| e.to_string())
}

/// Runs `scenario` (a path or TOML text) with the start-value overrides `set`
/// (`instance.variable=value`, as `csifoc run --set`), FMUs from `fmu_dir` (default: this
/// checkout's `target/fmu`). Returns one dict per run: `name`, `columns` (name → list of
/// floats at the output interval), `every_step` (the same at every communication step,
/// for what the figures and metrics need), `metrics` (dict, or None), `wall_s`.
/// An SSP package (`SYSTEM.ssp`, `SYSTEM.ssp#Variant.ssd`) is run as `csifoc run` runs it,
/// with its own FMUs; `step`, `stop_time` and `algorithm` ("gauss-seidel", "jacobi") apply
/// to a package only.
#[pyfunction]
#[pyo3(signature = (scenario, set = Vec::new(), fmu_dir = None, step = None, stop_time = None, algorithm = None))]
fn simulate(
    py: Python<'_>,
    scenario: &str,
    set: Vec<String>,
    fmu_dir: Option<PathBuf>,
    step: Option<f64>,
    stop_time: Option<f64>,
    algorithm: Option<String>,
) -> PyResult<Py<PyList>> {
    let fail = |e: String| SimulationError::new_err(e);
    let is_ssp = scenario.ends_with(".ssp") || scenario.split_once(".ssp#").is_some_and(|(_, v)| v.ends_with(".ssd"));
    // a package's FMUs stay unpacked while `package` lives
    let mut package = None;
    let mut sc = if is_ssp {
        let algorithm = match algorithm.as_deref() {
            None | Some("gauss-seidel") => Algorithm::GaussSeidel,
            Some("jacobi") => Algorithm::Jacobi,
            Some(other) => return Err(fail(format!("algorithm = {other:?}: write \"gauss-seidel\" or \"jacobi\""))),
        };
        let p =
            SspSystem::open(scenario, &SspOptions { algorithm, step, stop_time }).map_err(|e| fail(e.to_string()))?;
        let sc = p.scenario().clone();
        package = Some(p);
        sc
    } else {
        if step.is_some() || stop_time.is_some() || algorithm.is_some() {
            return Err(fail(
                "step, stop_time and algorithm are for an SSP package; a scenario sets them itself".into(),
            ));
        }
        load(scenario).map_err(fail)?
    };
    for s in &set {
        sc.set_override(s).map_err(|e| fail(e.to_string()))?;
    }
    let dir = if package.is_some() { std::env::temp_dir() } else { fmu_dir.unwrap_or_else(packager::fmu_dir) };
    sc.check_fmus(&dir).map_err(|e| fail(e.to_string()))?;
    let runs = py.detach(|| study::run(&sc, &dir, &mut |_, _| {})).map_err(|e| fail(e.to_string()))?;
    let out = PyList::empty(py);
    for r in &runs {
        let d = PyDict::new(py);
        d.set_item("name", &r.name)?;
        for (key, trace) in [("columns", &r.trace), ("every_step", &r.every_step)] {
            let cols = PyDict::new(py);
            for name in &trace.names {
                cols.set_item(name, trace.column(name).unwrap_or_default())?;
            }
            d.set_item(key, cols)?;
        }
        let metrics = match &r.metrics {
            Some(m) => {
                let md = PyDict::new(py);
                md.set_item("dn_t12", m.dn_t12)?;
                md.set_item("dn_t23", m.dn_t23)?;
                md.set_item("dn_switch", m.dn_switch)?;
                md.set_item("di_osc", m.di_osc)?;
                md.set_item("t_conv", m.t_conv)?;
                md.set_item("angle_err_deg", m.angle_err_deg)?;
                md.into_any()
            }
            None => py.None().into_bound(py),
        };
        d.set_item("metrics", metrics)?;
        d.set_item("wall_s", r.wall)?;
        out.append(d)?;
    }
    Ok(out.unbind())
}

fn refs(models: &[(String, ModelDescription)]) -> Vec<(&str, &ModelDescription)> {
    models.iter().map(|(n, m)| (n.as_str(), m)).collect()
}

fn to_py<'py>(py: Python<'py>, v: &ScalarValue) -> PyResult<Bound<'py, PyAny>> {
    Ok(match *v {
        ScalarValue::Bool(b) => PyBool::new(py, b).to_owned().into_any(),
        ScalarValue::Int(i) => i.into_pyobject(py)?.into_any(),
        ScalarValue::Float(x) => x.into_pyobject(py)?.into_any(),
    })
}

fn from_py(v: &Bound<'_, PyAny>) -> PyResult<ScalarValue> {
    if v.is_instance_of::<PyBool>() {
        Ok(ScalarValue::Bool(v.extract()?))
    } else if v.is_instance_of::<PyInt>() {
        Ok(ScalarValue::Int(v.extract()?))
    } else {
        Ok(ScalarValue::Float(v.extract()?))
    }
}

/// Step 1 of a study: check the scenario and its `[study]` table against the FMUs'
/// modelDescriptions in `fmu_dir` (default: this checkout's `target/fmu`) and draw every
/// run's values from the seed, before anything runs (`runs` overrides `[study] runs`).
/// Returns `name`, `origin`, `text`, `runs`, `seed`, `worst`, `keys` (the varied
/// variables), `draws` (per run, the values in `keys` order), `fmus` (instance → the
/// archive's absolute path), `criteria` (as text) and `out` (the default output folder).
#[pyfunction]
#[pyo3(signature = (scenario, fmu_dir = None, runs = None))]
fn study_plan(py: Python<'_>, scenario: &str, fmu_dir: Option<PathBuf>, runs: Option<usize>) -> PyResult<Py<PyDict>> {
    let fail = |e: String| SimulationError::new_err(e);
    let (text, origin) = source(scenario).map_err(fail)?;
    let sc = Scenario::parse(&text, &origin).map_err(|e| fail(e.to_string()))?;
    let dir = fmu_dir.unwrap_or_else(packager::fmu_dir);
    // read once; study_draws checks the scenario and its table against them
    let models = sc.read_models(&dir).map_err(|e| fail(e.to_string()))?;
    let (study, draws) = sc.study_draws(&refs(&models), runs).map_err(|e| fail(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("name", &sc.name)?;
    d.set_item("origin", &origin)?;
    d.set_item("text", &text)?;
    d.set_item("runs", study.runs)?;
    d.set_item("seed", study.seed)?;
    d.set_item("worst", study.worst)?;
    d.set_item("keys", study.vary.iter().map(|v| v.key.to_string()).collect::<Vec<_>>())?;
    let rows = PyList::empty(py);
    for row in &draws {
        let r = PyList::empty(py);
        for v in row {
            r.append(to_py(py, v)?)?;
        }
        rows.append(r)?;
    }
    d.set_item("draws", rows)?;
    let fmus = PyDict::new(py);
    for (inst, path) in sc.fmu_files(&dir) {
        let abs = std::path::absolute(&path).unwrap_or(path);
        fmus.set_item(inst, abs.display().to_string())?;
    }
    d.set_item("fmus", fmus)?;
    d.set_item("criteria", study.pass.iter().map(|c| c.text()).collect::<Vec<_>>())?;
    d.set_item("out", monte_carlo::default_out(&sc).display().to_string())?;
    Ok(d.unbind())
}

/// FMUs a worker process has opened, by archive path. Only [`study_case`] uses it, and the
/// runner hands it content-addressed paths (`<cache>/<sha256>/<file>`), so a path always
/// holds the same archive.
static OPENED: Mutex<BTreeMap<PathBuf, Arc<Fmu>>> = Mutex::new(BTreeMap::new());

fn opened(path: &Path) -> Result<Arc<Fmu>, String> {
    let mut cache = OPENED.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(f) = cache.get(path) {
        return Ok(f.clone());
    }
    let f = Arc::new(Fmu::open(path).map_err(|e| e.to_string())?);
    cache.insert(path.to_path_buf(), f.clone());
    Ok(f)
}

/// The scenario and study [`study_case`] parsed last in this process, with the text and
/// origin they were parsed from: a worker runs every draw of one study, and parsing it
/// again for each cost about as much as 1 % of a run.
type ParsedStudy = Arc<(Scenario, csifoc_master::study_table::Study)>;
static PARSED: Mutex<Option<(String, String, ParsedStudy)>> = Mutex::new(None);

fn parsed_study(text: &str, origin: &str) -> Result<ParsedStudy, String> {
    let mut last = PARSED.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((t, o, p)) = last.as_ref()
        && t == text
        && o == origin
    {
        return Ok(p.clone());
    }
    let sc = Scenario::parse(text, origin).map_err(|e| e.to_string())?;
    let study = sc.study().map_err(|e| e.to_string())?.ok_or_else(|| format!("{origin}: no [study] table"))?;
    let p = Arc::new((sc, study));
    *last = Some((text.to_string(), origin.to_string(), p.clone()));
    Ok(p)
}

/// Close every FMU [`study_case`] opened in this process (their unpacked folders are
/// removed). The runner calls it when a worker process exits; a later `study_case` opens
/// them again.
#[pyfunction]
fn release_fmus() -> usize {
    let mut cache = OPENED.lock().unwrap_or_else(|p| p.into_inner());
    let n = cache.len();
    cache.clear();
    n
}

/// Step 2 of a study: run draw `index` (`values` in the order of the plan's `keys`) of the
/// scenario `text` with the FMU archives at `fmus` (instance → path) and judge it; returns
/// the run's record as JSON text (`index`, `pass`, `why`, `values`, `wall_s`). Raises
/// `SimulationError` when the run cannot finish. The GIL is released while it simulates.
#[pyfunction]
fn study_case(
    py: Python<'_>,
    text: &str,
    origin: &str,
    index: usize,
    values: Vec<Bound<'_, PyAny>>,
    fmus: BTreeMap<String, PathBuf>,
) -> PyResult<String> {
    let fail = |e: String| SimulationError::new_err(e);
    let values: Vec<ScalarValue> = values.iter().map(from_py).collect::<PyResult<_>>()?;
    let parsed = parsed_study(text, origin).map_err(fail)?;
    let (sc, study) = &*parsed;
    let mut open = Vec::new();
    for inst in sc.fmus.keys() {
        let path = fmus.get(inst).ok_or_else(|| fail(format!("no FMU archive given for instance `{inst}`")))?;
        open.push((inst.clone(), opened(path).map_err(fail)?));
    }
    let record = py
        .detach(|| {
            let refs: Vec<(String, &Fmu)> = open.iter().map(|(n, f)| (n.clone(), &**f)).collect();
            monte_carlo::run_case(sc, study, index, &values, &refs)
        })
        .map_err(|e| fail(e.to_string()))?;
    serde_json::to_string(&record).map_err(|e| fail(e.to_string()))
}

/// Step 3 of a study: write its results (`runs.csv`, `summary.json`, `figures/`, `worst/`)
/// into `out_dir` (default `target/study/<name>/`). `text`, `origin`, `fmus` and `runs` are
/// the plan's ([`study_plan`]): the draws are made again from them, so the results describe
/// exactly what ran even if the file changed meanwhile. `records`: one JSON record per run,
/// as [`study_case`] returns them, or `{"index": i, "error": "..."}` for a run that raised;
/// any order. `info` (JSON): `scheduler`, `workers`, `wall_s`. Returns `table` (the summary
/// as text), `files`, `out`, `passed`, `failed` and `pass_rate`.
#[pyfunction]
#[pyo3(signature = (text, origin, fmus, runs, records, out_dir, info))]
#[allow(clippy::too_many_arguments)]
fn write_study(
    py: Python<'_>,
    text: &str,
    origin: &str,
    fmus: BTreeMap<String, PathBuf>,
    runs: usize,
    records: Vec<String>,
    out_dir: Option<PathBuf>,
    info: &str,
) -> PyResult<Py<PyDict>> {
    let fail = |e: String| SimulationError::new_err(e);
    let sc = Scenario::parse(text, origin).map_err(|e| fail(e.to_string()))?;
    let mut models = Vec::new();
    let mut archives = Vec::new();
    for inst in sc.fmus.keys() {
        let path = fmus.get(inst).ok_or_else(|| fail(format!("no FMU archive given for instance `{inst}`")))?;
        models.push((inst.clone(), fmu::read_model_description(path).map_err(|e| fail(e.to_string()))?));
        archives.push((inst.clone(), path.clone()));
    }
    let (study, draws) = sc.study_draws(&refs(&models), Some(runs)).map_err(|e| fail(e.to_string()))?;
    let records: Vec<Record> = records
        .iter()
        .map(|r| {
            let mut rec: Record =
                serde_json::from_str(r).map_err(|e| fail(format!("a run's record is not valid: {e}")))?;
            if let Some(e) = rec.error.clone() {
                rec = Record::failed(rec.index, &e);
            }
            Ok(rec)
        })
        .collect::<PyResult<_>>()?;
    let execution: Execution = serde_json::from_str(info).map_err(|e| fail(format!("info is not valid: {e}")))?;
    let out = out_dir.unwrap_or_else(|| monte_carlo::default_out(&sc));
    let written = py.detach(|| {
        let models = refs(&models);
        let plan = monte_carlo::Plan {
            scenario: &sc,
            text,
            study: &study,
            draws: &draws,
            models: &models,
            archives: &archives,
        };
        monte_carlo::write_results(&plan, &records, &execution, &out)
    });
    let written = written.map_err(|e| fail(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("table", &written.table)?;
    d.set_item("files", written.files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>())?;
    d.set_item("out", out.display().to_string())?;
    d.set_item("passed", written.summary.passed)?;
    d.set_item("failed", written.summary.failed)?;
    d.set_item("pass_rate", written.summary.pass_rate)?;
    Ok(d.unbind())
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(default_fmu_dir, m)?)?;
    m.add_function(wrap_pyfunction!(study_plan, m)?)?;
    m.add_function(wrap_pyfunction!(study_case, m)?)?;
    m.add_function(wrap_pyfunction!(write_study, m)?)?;
    m.add_function(wrap_pyfunction!(release_fmus, m)?)?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    Ok(())
}
