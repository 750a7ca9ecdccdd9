//! Monte Carlo studies on the Rust side: the `[study]` table's mistakes fail with file:line
//! and the key before any run; the draws depend only on the seed and the run's index; a
//! run of a draw is judged against the criteria; the results (runs.csv, summary.json,
//! figures, worst/) do not depend on the order of the records; and a worst-case scenario
//! file reproduces its run's figures exactly through `csifoc run`.
//!
//! Owns: these tests only. Must not touch the FMUs in target/fmu/ (or `CSIFOC_FMU_DIR`)
//! nor anything outside its temporary folders. Needs the FMUs from `cargo run --release -- build`. The Dask runner over these
//! steps is tested in tests/python/test_study.py.

mod common;

use std::path::PathBuf;
use std::process::Command;

use csifoc::master::scenario::{ScalarValue, Scenario};
use csifoc::master::{Fmu, ModelDescription};
use csifoc::study::monte_carlo::{self, Execution, Record};

/// The folder of the built FMUs (`CSIFOC_FMU_DIR`, else target/fmu/).
fn fmu_dir() -> PathBuf {
    common::fmu_path(common::PLANT_FMU).parent().expect("a folder").to_path_buf()
}

fn golden(id: &str) -> ModelDescription {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("modelDescription/{id}.xml")),
    )
    .unwrap();
    ModelDescription::parse(&text).unwrap()
}

/// A study of a short startup; the `[study.vary]` entries begin on line 14.
fn study(runs: &str, vary: &str, pass: &str) -> String {
    format!(
        "name = \"t\"\nstop_time = 0.5\n\n[fmus]\ncontroller = \"CsiFocController.fmu\"\nplant = \
         \"CsiPmsmPlant.fmu\"\n\n[metrics]\nn_ref = 300\n\n[study]\n{runs}\n\n[study.vary]\n{vary}\n\n[study.pass]\n{pass}\n"
    )
}

const VARY: &str = "\"plant.R_c\" = { distribution = \"uniform\", low = 0.7, high = 1.3, relative = true }\n\
                    \"plant.theta0\" = { distribution = \"uniform\", low = -3.0, high = 3.0 }";
const PASS: &str = "\"final.controller.mode\" = { min = 1 }";

fn draws(text: &str, runs: Option<usize>) -> Result<Vec<Vec<ScalarValue>>, String> {
    let (c, p) = (golden("CsiFocController"), golden("CsiPmsmPlant"));
    let s = Scenario::parse(text, "t.toml").map_err(|e| e.to_string())?;
    s.study_draws(&[("controller", &c), ("plant", &p)], runs).map(|(_, d)| d).map_err(|e| e.to_string())
}

#[test]
fn a_valid_study_draws_its_runs_within_the_distributions() {
    let d = draws(&study("runs = 200\nseed = 7", VARY, PASS), None).unwrap();
    assert_eq!(d.len(), 200);
    for row in &d {
        let (r_c, th) = (row[0].as_f64(), row[1].as_f64());
        assert!((0.7 * 11.76..1.3 * 11.76).contains(&r_c), "R_c {r_c}: relative to the nominal 11.76");
        assert!((-3.0..3.0).contains(&th), "{th}");
    }
    let mean = d.iter().map(|r| r[1].as_f64()).sum::<f64>() / 200.0;
    assert!(mean.abs() < 0.5, "uniform on [-3, 3): mean {mean}");
}

#[test]
fn a_run_draws_the_same_values_whatever_the_number_of_runs() {
    let few = draws(&study("runs = 5\nseed = 11", VARY, PASS), None).unwrap();
    let many = draws(&study("runs = 50\nseed = 11", VARY, PASS), None).unwrap();
    assert_eq!(few[..], many[..5], "run k draws from its own stream");
    let other = draws(&study("runs = 5\nseed = 12", VARY, PASS), None).unwrap();
    assert_ne!(few, other, "another seed, other draws");
    let overridden = draws(&study("runs = 50\nseed = 11", VARY, PASS), Some(5)).unwrap();
    assert_eq!(overridden, few, "--runs 5 gives the first 5 runs");
}

#[test]
fn every_distribution_draws_what_it_says() {
    let vary = "\"plant.psi_f\" = { distribution = \"normal\", sd = 0.05, relative = true }\n\
                \"plant.J\" = { distribution = \"log_uniform\", low = 0.5, high = 2.0, relative = true }\n\
                \"plant.load_torque\" = { distribution = \"choice\", values = [0.0, 1.0], weights = [3, 1] }\n\
                \"plant.cable_model\" = { distribution = \"choice\", values = [0, 1] }\n\
                \"plant.B\" = { distribution = \"normal\", mean = 0.01, sd = 0.001 }";
    let d = draws(&study("runs = 4000", vary, PASS), None).unwrap();
    let col = |j: usize| d.iter().map(|r| r[j].as_f64()).collect::<Vec<_>>();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let sd = |v: &[f64]| (v.iter().map(|x| (x - mean(v)).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
    let psi = col(0);
    assert!((mean(&psi) - 0.7).abs() < 0.003 && (sd(&psi) - 0.035).abs() < 0.003, "psi_f ~ 0.7 (1 + 0.05 N)");
    let ln_j: Vec<f64> = col(1).iter().map(|j| (j / 0.08).ln()).collect();
    assert!(ln_j.iter().all(|x| (0.5f64.ln()..2f64.ln()).contains(x)), "J within ×0.5 … ×2 of its nominal 0.08");
    assert!(mean(&ln_j).abs() < 0.03, "log-uniform: symmetric in ln, mean {}", mean(&ln_j));
    let share = col(2).iter().filter(|x| **x == 1.0).count() as f64 / 4000.0;
    assert!((share - 0.25).abs() < 0.03, "weights 3:1, share {share}");
    assert!(d.iter().all(|r| matches!(r[3], ScalarValue::Int(0 | 1))), "an Integer draws its own values");
    let b = col(4);
    assert!((mean(&b) - 0.01).abs() < 1e-4 && (sd(&b) - 0.001).abs() < 1e-4, "absolute normal");
}

fn error_of(runs: &str, vary: &str, pass: &str) -> String {
    draws(&study(runs, vary, pass), None).unwrap_err()
}

#[test]
fn an_unknown_variable_fails_with_its_line_and_the_closest_name() {
    let e = error_of("runs = 10", "\"plant.R_cc\" = { distribution = \"uniform\", low = 1, high = 2 }", PASS);
    assert!(e.starts_with("t.toml:15: `plant.R_cc`:"), "{e}");
    assert!(e.contains("did you mean `R_c`?"), "{e}");
    let e = error_of("runs = 10", "\"plnt.R_c\" = { distribution = \"uniform\", low = 1, high = 2 }", PASS);
    assert!(e.starts_with("t.toml:15:") && e.contains("did you mean `plant`?"), "{e}");
}

#[test]
fn a_negative_spread_fails_with_its_line() {
    let e = error_of("runs = 10", "\"plant.psi_f\" = { distribution = \"normal\", sd = -0.1, relative = true }", PASS);
    assert!(e.starts_with("t.toml:15: `plant.psi_f`:") && e.contains("sd = -0.1") && e.contains(">= 0"), "{e}");
    let e = error_of("runs = 10", "\"plant.J\" = { distribution = \"uniform\", low = 2, high = 1 }", PASS);
    assert!(e.starts_with("t.toml:15:") && e.contains("below high"), "{e}");
}

#[test]
fn a_study_without_runs_fails_with_its_line() {
    let e = error_of("runs = 0", VARY, PASS);
    assert!(e.starts_with("t.toml:12: `runs`:") && e.contains("1 to"), "{e}");
    let e = error_of("seed = 1", VARY, PASS);
    assert!(e.starts_with("t.toml:") && e.contains("missing field `runs`"), "{e}");
}

#[test]
fn other_mistakes_of_the_table_name_their_line_and_key() {
    let cases = [
        (
            "runs = 10",
            "\"plant.R_c\" = { distribution = \"gaussian\", sd = 1 }",
            PASS,
            ":15:",
            "expected one of `uniform`",
        ),
        ("runs = 10", "\"plant.R_c\" = { distribution = \"normal\", sdd = 1 }", PASS, ":15:", "sdd"),
        ("runs = 10", "\"plant.speed\" = { distribution = \"uniform\", low = 1, high = 2 }", PASS, ":15:", "causality"),
        (
            "runs = 10",
            "\"plant.cable_model\" = { distribution = \"uniform\", low = 0, high = 1 }",
            PASS,
            ":15:",
            "choice",
        ),
        ("runs = 10", "\"plant.R_c\" = { distribution = \"normal\", sd = 30 }", PASS, ":15:", "draws"),
        ("runs = 10", VARY, "dn_t233 = { max = 11 }", ":19:", "did you mean `dn_t23`?"),
        ("runs = 10", VARY, "\"final.plant.R_c\" = { max = 11 }", ":19:", "outputs"),
        ("runs = 10", VARY, "dn_t23 = { below = 11 }", ":19:", "below"),
        ("runs = 10\nrank_by = \"speed\"", VARY, PASS, ":13:", "rank_by"),
    ];
    for (runs, vary, pass, line, needle) in cases {
        let e = error_of(runs, vary, pass);
        assert!(e.starts_with("t.toml") && e.contains(line) && e.contains(needle), "{runs} | {vary} | {pass}: {e}");
    }
    let with_variant = study("runs = 10", VARY, PASS) + "\n[variants.baseline]\n\"controller.transition\" = 1\n";
    let e = draws(&with_variant, None).unwrap_err();
    assert!(e.contains("variants") && e.contains("main run"), "{e}");
}

#[test]
fn a_scenario_file_written_by_to_toml_reads_back_the_same() {
    let text =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/monte-carlo.toml"))
            .unwrap();
    let s = Scenario::parse(&text, "monte-carlo.toml").unwrap();
    let (c, p) = (golden("CsiFocController"), golden("CsiPmsmPlant"));
    let (st, d) = s.study_draws(&[("controller", &c), ("plant", &p)], Some(3)).unwrap();
    let case = s.study_run(&st, &d[2]);
    let back = Scenario::parse(&case.to_toml(), "back.toml").unwrap();
    assert_eq!(back.parameters, case.parameters, "every drawn value exactly");
    assert_eq!(back.study, None);
    assert_eq!(
        (back.stop_time, back.step, &back.fmus, &back.metrics),
        (case.stop_time, case.step, &case.fmus, &case.metrics)
    );
}

/// Run `n` draws of the shipped study in this process, as the workers do.
fn run_shipped(n: usize) -> (Scenario, csifoc::master::study_table::Study, Vec<Vec<ScalarValue>>, Vec<Record>) {
    let dir = fmu_dir();
    let text =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/monte-carlo.toml"))
            .unwrap();
    let s = Scenario::parse(&text, "scenarios/monte-carlo.toml").unwrap();
    let opened: Vec<(String, Fmu)> = s.fmu_files(&dir).into_iter().map(|(i, p)| (i, Fmu::open(&p).unwrap())).collect();
    let refs: Vec<(String, &Fmu)> = opened.iter().map(|(n, f)| (n.clone(), f)).collect();
    let models: Vec<(&str, &ModelDescription)> = opened.iter().map(|(n, f)| (n.as_str(), &f.md)).collect();
    let (st, d) = s.study_draws(&models, Some(n)).unwrap();
    let records = d.iter().enumerate().map(|(k, v)| monte_carlo::run_case(&s, &st, k, v, &refs).unwrap()).collect();
    (s, st, d, records)
}

fn models(s: &Scenario) -> Vec<(String, ModelDescription)> {
    s.read_models(&fmu_dir()).unwrap()
}

#[test]
fn results_do_not_depend_on_the_order_of_the_records_and_the_worst_run_reproduces_through_the_cli() {
    let (s, st, d, records) = run_shipped(6);
    for r in &records {
        assert!(r.error.is_none(), "{r:?}");
        assert!(r.values.contains_key("dn_t23") && r.values.contains_key("final.controller.mode"), "{r:?}");
        assert_eq!(r.pass, r.why.is_empty(), "{r:?}");
    }
    let owned = models(&s);
    let md: Vec<(&str, &ModelDescription)> = owned.iter().map(|(n, m)| (n.as_str(), m)).collect();
    let archives = s.fmu_files(&fmu_dir());
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let text =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/monte-carlo.toml"))
            .unwrap();
    let plan = monte_carlo::Plan { scenario: &s, text: &text, study: &st, draws: &d, models: &md, archives: &archives };
    let exec = Execution { scheduler: "test".into(), workers: 1, wall_s: 1.0 };
    monte_carlo::write_results(&plan, &records, &exec, &a).unwrap();
    let mut shuffled = records.clone();
    shuffled.reverse();
    shuffled.swap(0, 3);
    let exec2 = Execution { scheduler: "other".into(), workers: 7, wall_s: 3.0 };
    let w = monte_carlo::write_results(&plan, &shuffled, &exec2, &b).unwrap();
    let read = |p: &PathBuf, f: &str| std::fs::read(p.join(f)).unwrap();
    assert_eq!(read(&a, "runs.csv"), read(&b, "runs.csv"));
    let json = |p: &PathBuf| {
        let mut v: serde_json::Value = serde_json::from_slice(&read(p, "summary.json")).unwrap();
        v.as_object_mut().unwrap().remove("execution");
        v
    };
    assert_eq!(json(&a), json(&b), "summary.json apart from `execution`");
    for f in ["worst/1-run-", "figures/hist-dn_t23.png", "figures/scatter-plant-R_c.svg"] {
        assert!(w.files.iter().any(|p| p.to_string_lossy().contains(f)), "{f} in {:?}", w.files);
    }
    let csv = String::from_utf8(read(&a, "runs.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7, "a header and one row per run");
    assert!(
        csv.starts_with("run,plant.R_c,plant.L_c,plant.psi_f,plant.J,plant.k_pump,plant.theta0,plant.load_torque,")
    );
    assert!(w.table.contains("passed") && w.table.contains("Wilson 95 %"), "{}", w.table);
    let fmus = &w.summary.provenance.fmus;
    assert_eq!(fmus.len(), 2);
    for f in fmus {
        use sha2::Digest as _;
        let bytes = std::fs::read(fmu_dir().join(&f.file)).unwrap();
        let sha: String = sha2::Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(f.sha256, sha, "summary.json names the archives that ran");
    }

    // the worst run, through the CLI, from its scenario file alone
    let worst = &w.summary.worst[0];
    let file = a.join(&worst.file);
    let out = tmp.path().join("cli");
    let cli = Command::new(env!("CARGO_BIN_EXE_csifoc"))
        .args(["run", &file.to_string_lossy(), "--out", &out.to_string_lossy(), "--quiet"])
        .args(["--fmu-dir", &fmu_dir().to_string_lossy()])
        .output()
        .unwrap();
    assert!(cli.status.success(), "{}", String::from_utf8_lossy(&cli.stderr));
    let name = format!("{}-run-{}", s.name, worst.run);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join(&name).join("metrics.json")).unwrap()).unwrap();
    let method = m["runs"].as_array().unwrap().iter().find(|r| r["name"] == "method").unwrap();
    let rec = &records[worst.run];
    for key in ["dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err_deg"] {
        let cli_value = method["startup"][key]["value"].as_f64();
        assert_eq!(cli_value, rec.value(key), "{key}: the CLI and the study, bit for bit ({method})");
    }
}

#[test]
fn the_study_report_is_one_self_contained_page_whose_figures_a_browser_shows() {
    let (s, st, d, records) = run_shipped(4);
    let owned = models(&s);
    let md: Vec<(&str, &ModelDescription)> = owned.iter().map(|(n, m)| (n.as_str(), m)).collect();
    let archives = s.fmu_files(&fmu_dir());
    let text =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/monte-carlo.toml"))
            .unwrap();
    let plan = monte_carlo::Plan { scenario: &s, text: &text, study: &st, draws: &d, models: &md, archives: &archives };
    let tmp = tempfile::tempdir().unwrap();
    let exec = Execution { scheduler: "local".into(), workers: 2, wall_s: 0.5 };
    let w = monte_carlo::write_results(&plan, &records, &exec, tmp.path()).unwrap();
    let html = std::fs::read_to_string(tmp.path().join("report.html")).unwrap();
    let pngs = w.files.iter().filter(|p| p.extension().is_some_and(|e| e == "png")).count();
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), pngs, "every figure embedded");
    assert_eq!(html.matches("src=\"").count(), pngs, "nothing else loaded");
    assert!(!html.contains("href=") && !html.contains("http"), "no link out of the page");
    for text in ["Wilson score 95 %", "dn_t23 &lt;= 11", "worst/1-run-", "plant.R_c", "SHA-256", "[study.vary]"] {
        assert!(html.contains(text), "the report shows {text}");
    }
    let browser = common::chromium();
    let probe = html.replace(
        "</body>",
        "<script>window.addEventListener('load',()=>{const i=[...document.images];\
         document.body.setAttribute('data-shown',i.filter(x=>x.complete&&x.naturalWidth>0).length+'/'+i.length);});\
         </script></body>",
    );
    let page = tmp.path().join("probe.html");
    std::fs::write(&page, probe).unwrap();
    let out = common::headless(&browser, &tmp.path().join("profile")).arg("--dump-dom").arg(&page).output().unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    assert!(dom.contains(&format!("data-shown=\"{pngs}/{pngs}\"")), "not every figure decoded in Chromium");
}
