//! The summary of a Monte Carlo study: the pass rate with its Wilson 95 % interval, how often
//! each criterion failed, the percentiles of each quantity, the worst runs, and how the study
//! was executed — as `summary.json` ([`Summary`]) and as the table the runner prints.
//!
//! Owns: statistics of the records. Must not run anything nor read files.

use serde::Serialize;

use crate::metrics;
use csifoc_master::scenario::Scenario;
use csifoc_master::study_table::{Bound, Quantity, Study};

use super::{Execution, Record};

/// The two-sided 95 % quantile of the standard normal distribution.
const Z95: f64 = 1.959_963_984_540_054;

/// The percentiles `summary.json` gives of each quantity.
pub const PERCENTILES: [f64; 6] = [5.0, 25.0, 50.0, 75.0, 95.0, 99.0];

/// Wilson score interval (95 %) of a proportion of `k` successes in `n` trials.
pub fn wilson95(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (n, p) = (n as f64, k as f64 / n as f64);
    let z2 = Z95 * Z95;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The statistics of one quantity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QuantityStats {
    /// Name (`dn_t23`, `final.controller.mode`).
    pub name: String,
    /// Unit ("" when none).
    pub unit: String,
    /// Runs with a value.
    pub n: usize,
    /// Runs without one (n/a, or the run raised).
    pub n_a: usize,
    /// Smallest value.
    pub min: Option<f64>,
    /// Mean.
    pub mean: Option<f64>,
    /// (percentile, value) for each of [`PERCENTILES`].
    pub percentiles: Vec<(f64, f64)>,
    /// Largest value.
    pub max: Option<f64>,
}

/// One criterion and how many runs failed it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CriterionStats {
    /// As written: `dn_t23 <= 11`.
    pub criterion: String,
    /// Runs that failed it (runs that raised count for every criterion).
    pub failed: usize,
}

/// One of the worst runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Worst {
    /// 1 = the worst.
    pub rank: usize,
    /// The run's index.
    pub run: usize,
    /// Its scenario file, relative to the study's folder.
    pub file: String,
    /// Whether it passed.
    pub pass: bool,
    /// Why it failed.
    pub why: String,
    /// Its value of the ranking quantity.
    pub rank_value: Option<f64>,
}

/// One varied variable as the summary shows it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Varied {
    /// `instance.variable`.
    pub key: String,
    /// The distribution as written (TOML inline table).
    pub distribution: String,
}

/// `summary.json`. Everything but `execution` depends only on the scenario, the FMUs and
/// the seed: the same study gives the same summary whatever the cluster.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// The scenario's name.
    pub scenario: String,
    /// Its file.
    pub file: String,
    /// Runs.
    pub runs: usize,
    /// Seed of the draws.
    pub seed: u64,
    /// The varied variables.
    pub varied: Vec<Varied>,
    /// Runs that passed every criterion.
    pub passed: usize,
    /// Runs that failed (including those that raised).
    pub failed: usize,
    /// Runs the master could not finish.
    pub raised: usize,
    /// Runs that ended in sensorless control (mode 6) only after one or more automatic
    /// restarts of the controller (its output `restarts`), whether or not they passed: a
    /// retry is a safety net, counted on its own.
    pub started_after_retry: usize,
    /// passed / runs.
    pub pass_rate: f64,
    /// Wilson score 95 % interval of the pass rate.
    pub pass_rate_wilson95: (f64, f64),
    /// Each criterion with its failures.
    pub criteria: Vec<CriterionStats>,
    /// Each quantity's statistics.
    pub quantities: Vec<QuantityStats>,
    /// What ranks the worst runs after the failures.
    pub rank_by: String,
    /// The worst runs.
    pub worst: Vec<Worst>,
    /// What ran: the tool, the commit and the FMU archives.
    pub provenance: StudyProvenance,
    /// How it was executed (the only part that depends on the cluster and the machine).
    pub execution: ExecutionSummary,
}

/// `summary.json`'s `provenance`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StudyProvenance {
    /// `csifoc <version>`.
    pub tool: String,
    /// The repository's commit (with " (modified)" for uncommitted changes), or "unknown".
    pub commit: String,
    /// Each instance's FMU archive.
    pub fmus: Vec<FmuArchive>,
}

/// One FMU archive of a study.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FmuArchive {
    /// The instance.
    pub instance: String,
    /// The archive's file name.
    pub file: String,
    /// The model's name.
    pub model_name: String,
    /// Its GUID.
    pub guid: String,
    /// SHA-256 of the archive (the name of the workers' cache folder).
    pub sha256: String,
}

/// `summary.json`'s `execution`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExecutionSummary {
    /// The scheduler ("local": a LocalCluster started by the runner).
    pub scheduler: String,
    /// Worker processes.
    pub workers: usize,
    /// Wall time of the study [s].
    pub wall_s: f64,
    /// Runs per second.
    pub runs_per_s: f64,
    /// Runs per second per worker.
    pub runs_per_s_per_worker: f64,
    /// Mean wall time of one co-simulation in its worker [s].
    pub run_wall_mean_s: f64,
}

/// The unit of a quantity ("" when it has none).
pub fn unit_of(q: &Quantity) -> String {
    match q {
        Quantity::Metric(m) => metrics::definition(m).map_or("", |d| d.unit).to_string(),
        Quantity::FinalSpeedError => super::FINAL_SPEED_ERROR_UNIT.into(),
        Quantity::Final(_) => String::new(),
    }
}

/// The number a bound compares with, and its operator.
pub fn bound_value(b: Bound) -> (f64, &'static str) {
    match b {
        Bound::Max(x) => (x, "<="),
        Bound::Min(x) => (x, ">="),
        Bound::Equals(x) => (x, "="),
    }
}

/// The `k` worst records (indices into `records`): the runs that raised, then those that
/// failed a criterion, then the rest; within each, by `rank_by` from the largest (a run
/// without a value first), ties by run index.
pub fn worst(records: &[Record], rank_by: &str, k: usize) -> Vec<usize> {
    let class = |r: &Record| match (r.error.is_some(), r.pass) {
        (true, _) => 0,
        (false, false) => 1,
        (false, true) => 2,
    };
    let mut idx: Vec<usize> = (0..records.len()).collect();
    idx.sort_by(|&a, &b| {
        let (ra, rb) = (&records[a], &records[b]);
        let key = |r: &Record| r.value(rank_by).unwrap_or(f64::INFINITY);
        class(ra).cmp(&class(rb)).then(key(rb).total_cmp(&key(ra))).then(ra.index.cmp(&rb.index))
    });
    idx.truncate(k);
    idx
}

fn stats(name: String, unit: String, values: &[Option<f64>]) -> QuantityStats {
    let mut v: Vec<f64> = values.iter().flatten().copied().collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    QuantityStats {
        name,
        unit,
        n,
        n_a: values.len() - n,
        min: v.first().copied(),
        mean: (n > 0).then(|| v.iter().sum::<f64>() / n as f64),
        percentiles: PERCENTILES.iter().filter_map(|&q| Some((q, metrics::percentile(&v, q)?))).collect(),
        max: v.last().copied(),
    }
}

/// The summary of `records` (sorted by run, one per run).
pub fn summarize(
    scenario: &Scenario,
    study: &Study,
    qs: &[Quantity],
    records: &[Record],
    worst: Vec<Worst>,
    provenance: StudyProvenance,
    execution: &Execution,
) -> Summary {
    let runs = records.len();
    let passed = records.iter().filter(|r| r.pass).count();
    let raised = records.iter().filter(|r| r.error.is_some()).count();
    let started_after_retry = match controller_quantities(qs) {
        Some((mode, restarts)) => records
            .iter()
            .filter(|r| r.value(&restarts).is_some_and(|k| k > 0.0) && r.value(&mode) == Some(6.0))
            .count(),
        None => 0,
    };
    let criteria = study
        .pass
        .iter()
        .map(|c| CriterionStats {
            criterion: c.text(),
            failed: records
                .iter()
                .filter(|r| r.error.is_some() || !c.bounds.iter().all(|b| b.holds(r.value(&c.quantity.name()))))
                .count(),
        })
        .collect();
    let quantities = qs
        .iter()
        .map(|q| {
            let name = q.name();
            let values: Vec<Option<f64>> = records.iter().map(|r| r.value(&name)).collect();
            stats(name, unit_of(q), &values)
        })
        .collect();
    let varied = study
        .vary
        .iter()
        .map(|v| Varied {
            key: v.key.to_string(),
            distribution: scenario
                .study
                .as_ref()
                .and_then(|t| t.vary.get(&v.key.to_string()))
                .map_or_else(String::new, |d| d.to_string()),
        })
        .collect();
    let wall_mean = if runs > 0 { records.iter().map(|r| r.wall_s).sum::<f64>() / runs as f64 } else { 0.0 };
    let per_s = if execution.wall_s > 0.0 { runs as f64 / execution.wall_s } else { 0.0 };
    Summary {
        scenario: scenario.name.clone(),
        file: scenario.origin(),
        runs,
        seed: study.seed,
        varied,
        passed,
        failed: runs - passed,
        raised,
        started_after_retry,
        pass_rate: if runs > 0 { passed as f64 / runs as f64 } else { 0.0 },
        pass_rate_wilson95: wilson95(passed, runs),
        criteria,
        quantities,
        rank_by: study.rank_by.name(),
        worst,
        provenance,
        execution: ExecutionSummary {
            scheduler: execution.scheduler.clone(),
            workers: execution.workers,
            wall_s: execution.wall_s,
            runs_per_s: per_s,
            runs_per_s_per_worker: if execution.workers > 0 { per_s / execution.workers as f64 } else { 0.0 },
            run_wall_mean_s: wall_mean,
        },
    }
}

/// The names of the controller's final `mode` and `restarts` quantities, when the study
/// records both.
fn controller_quantities(qs: &[Quantity]) -> Option<(String, String)> {
    let fin = |var: &str| {
        qs.iter().find_map(|q| match q {
            Quantity::Final(r) if r.variable == var => Some(q.name()),
            _ => None,
        })
    };
    Some((fin("mode")?, fin(super::RESTARTS)?))
}

fn num(v: Option<f64>) -> String {
    v.map_or_else(|| "n/a".into(), |x| super::super::fmt_value(x, 4))
}

/// The summary as the text table the runner prints.
pub fn table(s: &Summary) -> String {
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    let mut out = format!(
        "study {} ({}): {} runs, seed {}\npassed {} of {} = {} (Wilson 95 % interval {} to {}); failed {}{}\n",
        s.scenario,
        s.file,
        s.runs,
        s.seed,
        s.passed,
        s.runs,
        pct(s.pass_rate),
        pct(s.pass_rate_wilson95.0),
        pct(s.pass_rate_wilson95.1),
        s.failed,
        if s.raised > 0 { format!(" ({} could not finish)", s.raised) } else { String::new() }
    );
    out += &format!("started only after an automatic restart: {}\n", s.started_after_retry);
    if !s.criteria.is_empty() {
        let w = s.criteria.iter().map(|c| c.criterion.len()).max().unwrap_or(0).max(9);
        out += &format!("\n{:<w$}  failed\n", "criterion");
        for c in &s.criteria {
            out += &format!("{:<w$}  {:>6}\n", c.criterion, c.failed);
        }
    }
    let w = s.quantities.iter().map(|q| q.name.len()).max().unwrap_or(0).max(8);
    out += &format!(
        "\n{:<w$}  {:>5}  {:>9}  {:>9}  {:>9}  {:>9}  {:>9}  {:>9}  {:>5}\n",
        "quantity", "unit", "min", "p5", "median", "p95", "p99", "max", "n/a"
    );
    for q in &s.quantities {
        let p = |want: f64| q.percentiles.iter().find(|(k, _)| *k == want).map(|(_, v)| *v);
        out += &format!(
            "{:<w$}  {:>5}  {:>9}  {:>9}  {:>9}  {:>9}  {:>9}  {:>9}  {:>5}\n",
            q.name,
            q.unit,
            num(q.min),
            num(p(5.0)),
            num(p(50.0)),
            num(p(95.0)),
            num(p(99.0)),
            num(q.max),
            q.n_a
        );
    }
    if !s.worst.is_empty() {
        out += &format!("\nworst runs (failures first, then by {}):\n", s.rank_by);
        for wst in &s.worst {
            out += &format!(
                "{:>3}. run {:<6} {} = {:<10} {}  {}\n",
                wst.rank,
                wst.run,
                s.rank_by,
                num(wst.rank_value),
                if wst.pass { "passed".to_string() } else { format!("FAILED: {}", wst.why) },
                wst.file
            );
        }
    }
    let e = &s.execution;
    if e.wall_s > 0.0 {
        out += &format!(
            "\n{:.1} s on {} worker{} ({}): {:.2} runs/s, {:.2} runs/s per worker, {:.3} s per co-simulation\n",
            e.wall_s,
            e.workers,
            if e.workers == 1 { "" } else { "s" },
            e.scheduler,
            e.runs_per_s,
            e.runs_per_s_per_worker,
            e.run_wall_mean_s
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wilson_interval_matches_its_textbook_values() {
        // 8 of 10: (0.4902, 0.9433); 0 of 10: (0, 0.2775); 1000 of 1000: (0.99617, 1)
        let (lo, hi) = wilson95(8, 10);
        assert!((lo - 0.4902).abs() < 1e-4 && (hi - 0.9433).abs() < 1e-4, "{lo} {hi}");
        let (lo, hi) = wilson95(0, 10);
        assert!(lo == 0.0 && (hi - 0.2775).abs() < 1e-4, "{lo} {hi}");
        let (lo, hi) = wilson95(1000, 1000);
        assert!((lo - 0.99617).abs() < 1e-5 && (hi - 1.0).abs() < 1e-12, "{lo} {hi}");
    }

    fn rec(index: usize, pass: bool, error: bool, dn: Option<f64>) -> Record {
        let mut r = if error { Record::failed(index, "boom") } else { Record::failed(index, "") };
        if !error {
            r.error = None;
            r.pass = pass;
            r.values.insert("dn_t23".into(), dn);
        }
        r
    }

    #[test]
    fn the_worst_runs_are_the_raised_then_the_failed_then_the_largest() {
        let records = vec![
            rec(0, true, false, Some(5.0)),
            rec(1, false, false, Some(1.0)),
            rec(2, true, false, Some(9.0)),
            rec(3, false, true, None),
            rec(4, false, false, None),
            rec(5, true, false, Some(9.0)),
        ];
        assert_eq!(worst(&records, "dn_t23", 10), [3, 4, 1, 2, 5, 0]);
        assert_eq!(worst(&records, "dn_t23", 2), [3, 4]);
    }
}
