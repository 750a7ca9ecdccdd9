//! Monte Carlo studies of a scenario's main run (its `[study]` table,
//! [`csifoc_master::study_table`]): one run per draw ([`run_case`]), judged against the pass
//! criteria into a [`Record`], and the results of all the records ([`write_results`]):
//! `runs.csv`, `summary.json`, the figures and `worst/` — the worst runs as ordinary
//! scenario files that `csifoc run` reproduces exactly.
//!
//! Owns: what a run of a study yields, how it is judged, and what a study writes. Must not
//! decide where or in which order runs execute: the Python runner (`python -m csifoc.study`)
//! spreads them over Dask and hands back one record per run in any order; everything here
//! depends only on the records, sorted by run.

pub mod figures;
pub mod report;
pub mod summary;

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use csifoc_master::cosim::VarRef;
use csifoc_master::scenario::{ScalarValue, Scenario};
use csifoc_master::study_table::{METRICS, Quantity, Study, controller_and_plant};
use csifoc_master::{Fmu, ModelDescription};

use super::StudyError;

/// What one run of a study yields: its judgement and every quantity of [`quantities`]
/// (`None`: the run has no value, e.g. t_conv when the angle never converges). A run the
/// master could not finish has only `error`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The run's index in the study (0-based).
    pub index: usize,
    /// Why the run could not finish (an FMU refused a call, ...), if it could not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Every criterion holds (false when `error`).
    #[serde(default)]
    pub pass: bool,
    /// Why it failed: each failed criterion with the value, or the error.
    #[serde(default)]
    pub why: String,
    /// Quantity name → value.
    #[serde(default)]
    pub values: BTreeMap<String, Option<f64>>,
    /// Wall time of the co-simulation [s] (not part of the results: it depends on the machine).
    #[serde(default)]
    pub wall_s: f64,
}

impl Record {
    /// The record of a run that raised `message`.
    pub fn failed(index: usize, message: &str) -> Record {
        Record {
            index,
            error: Some(message.to_string()),
            pass: false,
            why: format!("error: {message}"),
            values: BTreeMap::new(),
            wall_s: 0.0,
        }
    }

    /// The value of quantity `name`.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.values.get(name).copied().flatten()
    }
}

/// The controller output that counts its automatic restarts.
pub const RESTARTS: &str = "restarts";

/// The controller and plant instances (the pair whose startup the figures describe).
fn pair(models: &[(&str, &ModelDescription)]) -> Option<(String, String)> {
    controller_and_plant(models).map(|(c, p)| (c.to_string(), p.to_string()))
}

/// The quantities every run of the study records, in the column order of `runs.csv`: the
/// startup figures (with `[metrics]`), `final_speed_error` and the controller's final mode
/// (with a controller and a plant), then each other `final.` quantity the criteria name.
pub fn quantities(scenario: &Scenario, study: &Study, models: &[(&str, &ModelDescription)]) -> Vec<Quantity> {
    let mut out = Vec::new();
    let pair = pair(models);
    if scenario.metrics.is_some() && pair.is_some() {
        out.extend(METRICS.iter().map(|m| Quantity::Metric(m.to_string())));
    }
    if let Some((c, _)) = &pair {
        out.push(Quantity::FinalSpeedError);
        out.push(Quantity::Final(VarRef { instance: c.clone(), variable: "mode".into() }));
        // the automatic restarts, when the controller counts them ("started after a retry")
        let counts_restarts = models
            .iter()
            .find(|(n, _)| n == c)
            .is_some_and(|(_, md)| md.variables.iter().any(|v| v.name == RESTARTS && v.causality == "output"));
        if counts_restarts {
            out.push(Quantity::Final(VarRef { instance: c.clone(), variable: RESTARTS.into() }));
        }
    }
    for q in std::iter::once(&study.rank_by).chain(study.pass.iter().map(|c| &c.quantity)) {
        if !out.contains(q) {
            out.push(q.clone());
        }
    }
    out
}

/// Run draw `index` (`values` in the order of `study.vary`) of `scenario` on the open FMUs
/// `fmus` (each instance of `[fmus]`) and judge it.
pub fn run_case(
    scenario: &Scenario,
    study: &Study,
    index: usize,
    values: &[ScalarValue],
    fmus: &[(String, &Fmu)],
) -> Result<Record, StudyError> {
    if values.len() != study.vary.len() {
        return Err(StudyError::Scenario(format!(
            "run {index}: {} drawn values for the {} varied variables of the study",
            values.len(),
            study.vary.len()
        )));
    }
    let case = scenario.study_run(study, values);
    let models: Vec<(&str, &ModelDescription)> = fmus.iter().map(|(n, f)| (n.as_str(), &f.md)).collect();
    let qs = quantities(scenario, study, &models);
    let finals: Vec<VarRef> = qs
        .iter()
        .filter_map(|q| match q {
            Quantity::Final(r) => Some(r.clone()),
            _ => None,
        })
        .collect();
    // nothing here reads the trace at the output interval: only what is recorded every step
    let mut runs = super::run_opened_recording(&case, fmus, &finals, false, &mut |_, _| {})?;
    let run = runs.remove(0);
    let rows = &run.every_step;
    let last = |name: &str| Some(rows.row(rows.len().checked_sub(1)?)[rows.column_index(name)?]);
    let pair = pair(&models);
    let mut values = BTreeMap::new();
    for q in &qs {
        let v = match q {
            Quantity::Metric(m) => run.metrics.as_ref().and_then(|x| match m.as_str() {
                "dn_t12" => Some(x.dn_t12),
                "dn_t23" => Some(x.dn_t23),
                "dn_switch" => Some(x.dn_switch),
                "di_osc" => Some(x.di_osc),
                "t_conv" => x.t_conv,
                "angle_err_deg" => Some(x.angle_err_deg),
                _ => None,
            }),
            Quantity::FinalSpeedError => pair
                .as_ref()
                .and_then(|(c, p)| Some((last(&format!("{p}.speed"))? - last(&format!("{c}.speed_ref"))?).abs())),
            Quantity::Final(r) => last(&r.to_string()),
        };
        values.insert(q.name(), v.filter(|x| x.is_finite()));
    }
    let mut why = Vec::new();
    for c in &study.pass {
        let name = c.quantity.name();
        let v = values.get(&name).copied().flatten();
        for b in &c.bounds {
            if !b.holds(v) {
                let shown = v.map_or("n/a".to_string(), |x| super::fmt_value(x, 3));
                why.push(format!("{name} = {shown} (needs {})", b.text()));
            }
        }
    }
    Ok(Record { index, error: None, pass: why.is_empty(), why: why.join("; "), values, wall_s: run.wall })
}

/// Where a study writes by default: `target/study/<name>/`.
pub fn default_out(scenario: &Scenario) -> PathBuf {
    csifoc_packager::target_dir().join("study").join(&scenario.name)
}

/// How the study was executed (for `summary.json`'s `execution`, which alone depends on it).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Execution {
    /// The Dask scheduler's address ("local" for a LocalCluster started by the runner).
    #[serde(default)]
    pub scheduler: String,
    /// Worker processes.
    #[serde(default)]
    pub workers: usize,
    /// Wall time of the whole study [s].
    #[serde(default)]
    pub wall_s: f64,
}

/// What [`write_results`] wrote and found.
#[derive(Clone, Debug)]
pub struct Written {
    /// The files.
    pub files: Vec<PathBuf>,
    /// The summary.
    pub summary: summary::Summary,
    /// The summary as a text table.
    pub table: String,
}

/// What ran: the tool, the commit, and each instance's archive (`archives`: instance →
/// path) with its model, GUID and SHA-256.
pub fn provenance(
    models: &[(&str, &ModelDescription)],
    archives: &[(String, PathBuf)],
) -> Result<summary::StudyProvenance, StudyError> {
    use sha2::Digest as _;
    let mut fmus = Vec::new();
    for (inst, path) in archives {
        let bytes = fs::read(path).map_err(|e| StudyError::Io(path.clone(), e.to_string()))?;
        let md = models.iter().find(|(n, _)| n == inst).map(|(_, m)| *m);
        fmus.push(summary::FmuArchive {
            instance: inst.clone(),
            file: path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            model_name: md.map_or_else(String::new, |m| m.model_name.clone()),
            guid: md.map_or_else(String::new, |m| m.guid.clone()),
            sha256: sha2::Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect(),
        });
    }
    Ok(summary::StudyProvenance {
        tool: format!("csifoc {}", env!("CARGO_PKG_VERSION")),
        commit: super::git_commit(),
        fmus,
    })
}

/// What a study's results are written from: the checked scenario and its file's text, the
/// study, every run's draw, the FMUs' modelDescriptions and archives (instance → path).
pub struct Plan<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// Its file's text (quoted in the report).
    pub text: &'a str,
    /// Its study.
    pub study: &'a Study,
    /// Every run's drawn values.
    pub draws: &'a [Vec<ScalarValue>],
    /// Each instance's modelDescription.
    pub models: &'a [(&'a str, &'a ModelDescription)],
    /// Each instance's archive (for the provenance).
    pub archives: &'a [(String, PathBuf)],
}

/// Write the study's results into `out`: `runs.csv`, `summary.json`, `report.html`,
/// `figures/` and `worst/`. `records` holds exactly one record per run, in any order.
pub fn write_results(
    plan: &Plan,
    records: &[Record],
    execution: &Execution,
    out: &Path,
) -> Result<Written, StudyError> {
    let Plan { scenario, study, draws, models, archives, .. } = *plan;
    let mut records = records.to_vec();
    records.sort_by_key(|r| r.index);
    for (k, r) in records.iter().enumerate() {
        if r.index != k {
            let why = if r.index < k { "twice" } else { "missing" };
            let which = if r.index < k { r.index } else { k };
            return Err(StudyError::Scenario(format!(
                "the study has {} runs but the record of run {which} is {why}: every run needs exactly one record",
                draws.len()
            )));
        }
    }
    if records.len() != draws.len() {
        return Err(StudyError::Scenario(format!(
            "{} records for a study of {} runs: every run needs exactly one record",
            records.len(),
            draws.len()
        )));
    }
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |e: std::io::Error| StudyError::Io(p.clone(), e.to_string())
    };
    fs::create_dir_all(out).map_err(io(out))?;
    let qs = quantities(scenario, study, models);
    let mut files = Vec::new();

    // runs.csv: the drawn values, every quantity, pass and why
    let csv_path = out.join("runs.csv");
    let mut w = csv::Writer::from_path(&csv_path).map_err(|e| StudyError::Io(csv_path.clone(), e.to_string()))?;
    let mut head = vec!["run".to_string()];
    head.extend(study.vary.iter().map(|v| v.key.to_string()));
    head.extend(qs.iter().map(Quantity::name));
    head.extend(["pass".to_string(), "why".to_string()]);
    let csv_err = |e: csv::Error| StudyError::Io(csv_path.clone(), e.to_string());
    w.write_record(&head).map_err(csv_err)?;
    for (r, d) in records.iter().zip(draws) {
        let mut row = vec![r.index.to_string()];
        row.extend(d.iter().map(exact));
        row.extend(qs.iter().map(|q| r.value(&q.name()).map_or_else(String::new, |x| format!("{x:?}"))));
        row.extend([r.pass.to_string(), r.why.clone()]);
        w.write_record(&row).map_err(csv_err)?;
    }
    w.flush().map_err(io(&csv_path))?;
    files.push(csv_path.clone());

    // worst/: the k worst as ordinary scenario files
    let worst_dir = out.join("worst");
    if worst_dir.exists() {
        fs::remove_dir_all(&worst_dir).map_err(io(&worst_dir))?;
    }
    let ranked = summary::worst(&records, &study.rank_by.name(), study.worst);
    let mut worst = Vec::new();
    let mut worst_runs = Vec::new();
    if !ranked.is_empty() {
        fs::create_dir_all(&worst_dir).map_err(io(&worst_dir))?;
    }
    for (rank, &k) in ranked.iter().enumerate() {
        let r = &records[k];
        let mut case = scenario.study_run(study, &draws[k]);
        case.name = format!("{}-run-{}", scenario.name, r.index);
        case.description = format!(
            "Run {} of the Monte Carlo study `{}` ({}), its worst run no. {} by {}: {}",
            r.index,
            scenario.name,
            scenario.origin(),
            rank + 1,
            study.rank_by.name(),
            if r.pass { "passed".to_string() } else { format!("failed: {}", r.why) }
        );
        let file = worst_dir.join(format!("{}-run-{}.toml", rank + 1, r.index));
        let drawn: Vec<String> =
            study.vary.iter().zip(&draws[k]).map(|(v, x)| format!("#   {} = {}", v.key, exact(x))).collect();
        let text = format!(
            "# Run {} of the Monte Carlo study `{}` ({}), seed {}: worst no. {} by {}.\n# Drawn:\n{}\n# Reproduce it \
             with: cargo run --release -- run <this file>\n\n{}",
            r.index,
            scenario.name,
            scenario.origin(),
            study.seed,
            rank + 1,
            study.rank_by.name(),
            drawn.join("\n"),
            case.to_toml()
        );
        fs::write(&file, &text).map_err(io(&file))?;
        worst_runs.push(report::WorstRun {
            drawn: study.vary.iter().zip(&draws[k]).map(|(v, x)| (v.key.to_string(), exact(x))).collect(),
            scenario: text,
        });
        worst.push(summary::Worst {
            rank: rank + 1,
            run: r.index,
            file: format!("worst/{}", file.file_name().unwrap_or_default().to_string_lossy()),
            pass: r.pass,
            why: r.why.clone(),
            rank_value: r.value(&study.rank_by.name()),
        });
        files.push(file);
    }

    let summary = summary::summarize(scenario, study, &qs, &records, worst, provenance(models, archives)?, execution);
    let json_path = out.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).map_err(|e| StudyError::Io(json_path.clone(), e.to_string()))?;
    fs::write(&json_path, json + "\n").map_err(io(&json_path))?;
    files.push(json_path);

    let figures = write_figures(study, &qs, draws, models, &records, &out.join("figures"))?;
    let mut embedded = Vec::new();
    for (caption, paths) in &figures {
        if let Some(png) = paths.iter().find(|p| p.extension().is_some_and(|e| e == "png")) {
            embedded.push(report::Embedded { caption: caption.clone(), png: fs::read(png).map_err(io(png))? });
        }
        files.extend(paths.iter().cloned());
    }
    let html_path = out.join("report.html");
    let html = report::html(&summary, (&scenario.origin(), plan.text), &worst_runs, &embedded);
    fs::write(&html_path, html).map_err(io(&html_path))?;
    files.push(html_path);
    let table = summary::table(&summary);
    Ok(Written { files, summary, table })
}

/// A histogram of each quantity with its pass limits, and a scatter of the ranking
/// quantity against each varied variable with the failures marked.
fn write_figures(
    study: &Study,
    qs: &[Quantity],
    draws: &[Vec<ScalarValue>],
    models: &[(&str, &ModelDescription)],
    records: &[Record],
    dir: &Path,
) -> Result<Vec<(String, Vec<PathBuf>)>, StudyError> {
    if dir.exists() {
        fs::remove_dir_all(dir).map_err(|e| StudyError::Io(dir.to_path_buf(), e.to_string()))?;
    }
    fs::create_dir_all(dir).map_err(|e| StudyError::Io(dir.to_path_buf(), e.to_string()))?;
    let fig_err = |e: String| StudyError::Io(dir.to_path_buf(), e);
    let failed: Vec<bool> = records.iter().map(|r| !r.pass).collect();
    let n = records.len();
    let limits_of = |name: &str| -> Vec<figures::Limit> {
        study
            .pass
            .iter()
            .filter(|c| c.quantity.name() == name)
            .flat_map(|c| c.bounds.iter())
            .map(|b| {
                let (x, _) = summary::bound_value(*b);
                figures::Limit { value: x, label: format!("pass: {}", b.text()) }
            })
            .collect()
    };
    let mut files = Vec::new();
    for q in qs {
        let name = q.name();
        let values: Vec<f64> = records.iter().map(|r| r.value(&name).unwrap_or(f64::NAN)).collect();
        let unit = summary::unit_of(q);
        let h = figures::Histogram {
            title: format!("{name} over {n} runs"),
            x_label: if unit.is_empty() { name.clone() } else { format!("{name} [{unit}]") },
            values: &values,
            failed: &failed,
            limits: limits_of(&name),
        };
        let caption = format!(
            "{name} over the {n} runs: failed runs stacked in red{}",
            if h.limits.is_empty() { String::new() } else { "; dashed: the pass limit".into() }
        );
        files.push((
            caption,
            figures::write_histogram(dir, &format!("hist-{}", file_stem(&name)), &h).map_err(fig_err)?,
        ));
    }
    let y_name = study.rank_by.name();
    let y: Vec<f64> = records.iter().map(|r| r.value(&y_name).unwrap_or(f64::NAN)).collect();
    let y_unit = summary::unit_of(&study.rank_by);
    for (j, v) in study.vary.iter().enumerate() {
        let x: Vec<f64> = draws.iter().map(|d| d[j].as_f64()).collect();
        let key = v.key.to_string();
        let unit = models
            .iter()
            .find(|(n, _)| *n == v.key.instance)
            .and_then(|(_, md)| md.variables.iter().find(|x| x.name == v.key.variable))
            .and_then(|x| x.unit.clone());
        let s = figures::Scatter {
            title: format!("{y_name} against {key}"),
            x_label: unit.map_or_else(|| key.clone(), |u| format!("{key} [{u}]")),
            y_label: if y_unit.is_empty() { y_name.clone() } else { format!("{y_name} [{y_unit}]") },
            x: &x,
            y: &y,
            failed: &failed,
            log_x: v.distribution.is_log(),
            y_limits: limits_of(&y_name),
        };
        let caption = format!("{y_name} against the drawn {key}: red crosses are failed runs");
        files.push((
            caption,
            figures::write_scatter(dir, &format!("scatter-{}", file_stem(&key)), &s).map_err(fig_err)?,
        ));
    }
    Ok(files)
}

/// A drawn value as `runs.csv` writes it: the shortest text that reads back to the same
/// number (`1.5`, `5.699397709335585e-8`), integers and booleans as they are.
fn exact(v: &ScalarValue) -> String {
    match v {
        ScalarValue::Float(x) => format!("{x:?}"),
        other => other.to_string(),
    }
}

/// A quantity or variable name as a file name (`final.controller.mode` → `final-controller-mode`).
fn file_stem(name: &str) -> String {
    name.chars().map(|c| if c.is_alphanumeric() || c == '_' || c == '-' { c } else { '-' }).collect()
}

/// `final_speed_error`'s unit.
pub const FINAL_SPEED_ERROR_UNIT: &str = "rpm";
