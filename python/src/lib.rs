//! `csifoc._native`: the csifoc FMI master for Python. One function, [`simulate`], runs a
//! scenario — a file or its TOML text — through the same code as `csifoc run` (scenario
//! checks, the Rust master, the startup figures) and hands the runs back as plain Python
//! values; the package's `csifoc/__init__.py` turns the columns into numpy arrays.
//!
//! Owns: the conversion of runs to Python objects and of the master's errors to
//! `csifoc.SimulationError`. Must not hold scenario rules, FMI plumbing or study logic: it
//! calls `master::scenario` and `study`.

use std::path::{Path, PathBuf};

use csifoc::master::scenario::Scenario;
use csifoc::packager;
use csifoc::study;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

create_exception!(
    _native,
    SimulationError,
    PyException,
    "The master refused or could not run the scenario; the message says why and where."
);

/// Scenario from a path, or from TOML text when `scenario` is not a file.
fn load(scenario: &str) -> Result<Scenario, String> {
    let p = Path::new(scenario);
    if !scenario.contains('\n') && p.is_file() {
        Scenario::load(p).map_err(|e| e.to_string())
    } else if scenario.contains('\n') || scenario.contains('=') {
        Scenario::parse(scenario, "<scenario text>").map_err(|e| e.to_string())
    } else {
        Scenario::load(p).map_err(|e| e.to_string())
    }
}

/// Runs `scenario` (a path or TOML text) with the start-value overrides `set`
/// (`instance.variable=value`, as `csifoc run --set`), FMUs from `fmu_dir` (default: this
/// checkout's `target/fmu`). Returns one dict per run: `name`, `columns` (name → list of
/// floats at the output interval), `every_step` (the same at every communication step,
/// for what the figures and metrics need), `metrics` (dict, or None), `wall_s`.
#[pyfunction]
#[pyo3(signature = (scenario, set = Vec::new(), fmu_dir = None))]
fn simulate(py: Python<'_>, scenario: &str, set: Vec<String>, fmu_dir: Option<PathBuf>) -> PyResult<Py<PyList>> {
    let fail = |e: String| SimulationError::new_err(e);
    let mut sc = load(scenario).map_err(fail)?;
    for s in &set {
        sc.set_override(s).map_err(|e| fail(e.to_string()))?;
    }
    let dir = fmu_dir.unwrap_or_else(packager::fmu_dir);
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

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    Ok(())
}
