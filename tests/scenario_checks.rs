//! What a user sees when running a scenario: every name, where it is set and every value
//! are checked against the FMUs' modelDescriptions before the first step, with the file
//! and line (or the option) and the closest name; `name` cannot leave the output folder;
//! `--set` overrides a value in every run; `csifoc scenarios` lists the shipped ones; the
//! progress on stderr has no `\r` in a pipe and none at all with `--quiet`; a missing FMU
//! says how to build it.
//!
//! Owns: these tests only. Must not touch the FMUs in target/fmu/ (found with
//! `csifoc::packager::fmu_dir()`, or `CSIFOC_FMU_DIR`) nor anything outside its temporary
//! folders. Needs the FMUs from `cargo run --release -- build`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use csifoc::master::cosim::{CoSim, CoSimConfig, TimedSet, Value, VarRef};
use csifoc::master::scenario::{Scenario, ScenarioError};
use csifoc::master::{Fmu, FmuError};
use csifoc::packager;

fn fmu_dir() -> PathBuf {
    let dir = std::env::var_os("CSIFOC_FMU_DIR").map(PathBuf::from).unwrap_or_else(packager::fmu_dir);
    assert!(
        dir.join("CsiPmsmPlant.fmu").is_file(),
        "no FMUs in {}: run `cargo run --release -- build` first",
        dir.display()
    );
    dir
}

/// A short scenario; `extra` is appended (events, variants, ...).
fn scenario(name: &str, extra: &str) -> String {
    format!(
        "name = \"{name}\"\nstop_time = 0.02\n\n[fmus]\ncontroller = \"CsiFocController.fmu\"\nplant = \
         \"CsiPmsmPlant.fmu\"\n{extra}"
    )
}

/// Line 8 onwards of [`scenario`] is `extra`: an event whose `set` is on line 10.
fn event(set: &str, value: &str) -> String {
    format!("\n[[events]]\ntime = 0.01\nset = \"{set}\"\nvalue = {value}\n")
}

/// Run `csifoc` with `args` (stderr piped, as in CI).
fn csifoc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_csifoc")).args(args).output().expect("the csifoc binary runs")
}

/// `csifoc run` of `text` written to `dir/file`, into `dir/out`, on the shipped FMUs.
fn run(dir: &Path, file: &str, text: &str, more: &[&str]) -> Output {
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    let (p, out, fmus) = (path.display().to_string(), dir.join("out").display().to_string(), fmu_dir());
    let mut args = vec!["run", p.as_str(), "--out", out.as_str(), "--fmu-dir", fmus.to_str().unwrap()];
    args.extend_from_slice(more);
    csifoc(&args)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The check against the shipped FMUs' modelDescriptions, as `run` does it.
fn check(text: &str) -> Result<(), ScenarioError> {
    Scenario::parse(text, "s.toml")?.check_fmus(&fmu_dir())
}

#[test]
fn an_unknown_name_in_an_event_fails_before_any_step_with_file_line_and_the_closest_name() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(dir.path(), "typo.toml", &scenario("typo", &event("controller.speed_rf", "600")), &[]);
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    let at = format!("{}:10:", dir.path().join("typo.toml").display());
    assert!(e.contains(&format!("error: {at} `controller.speed_rf`")), "{e}");
    assert!(e.contains("did you mean `speed_ref`?"), "{e}");
    // before any step: no progress, nothing written
    assert!(!e.contains(" %"), "{e}");
    assert!(!dir.path().join("out").exists());
}

#[test]
fn an_unknown_parameter_and_an_unknown_instance_name_the_line_and_the_closest_name() {
    let e = check(&scenario("p", "\n[parameters.plant]\nk_pum = 0.02\n")).unwrap_err().to_string();
    assert!(e.starts_with("s.toml:9: `plant.k_pum`:") && e.contains("did you mean `k_pump`?"), "{e}");
    let e = Scenario::parse(&scenario("p", &event("plnt.load_torque", "1")), "s.toml").unwrap_err().to_string();
    assert!(e.starts_with("s.toml:10:") && e.contains("did you mean `plant`?"), "{e}");
    let e = check(&scenario("p", "\n[variants.v]\n\"controller.transtion\" = 1\n")).unwrap_err().to_string();
    assert!(e.starts_with("s.toml:9:") && e.contains("did you mean `transition`?"), "{e}");
}

#[test]
fn an_output_set_by_an_event_is_refused_before_the_run() {
    let e = check(&scenario("o", &event("plant.speed", "100"))).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, ScenarioError::NotSettable { in_event: true, .. }), "{text}");
    assert!(text.starts_with("s.toml:10: `plant.speed`:") && text.contains("causality \"output\""), "{text}");
    assert!(text.contains("only inputs and tunable parameters"), "{text}");
}

#[test]
fn a_fixed_parameter_set_by_an_event_is_refused_saying_it_is_fixed() {
    let e = check(&scenario("f", &event("plant.k_pump", "0.02"))).unwrap_err().to_string();
    assert!(e.starts_with("s.toml:10: `plant.k_pump`:"), "{e}");
    assert!(e.contains("is a fixed parameter") && e.contains("[parameters.plant]"), "{e}");
    // a tunable parameter and an input may be set by events
    check(&scenario("t", &(event("plant.R_c", "12.0") + &event("plant.load_torque", "1.0")))).unwrap();
}

#[test]
fn an_event_value_outside_the_range_or_of_the_wrong_type_is_refused_before_the_run() {
    let e = check(&scenario("r", &event("plant.duty_dc", "3.0"))).unwrap_err().to_string();
    assert!(e.starts_with("s.toml:11: `plant.duty_dc`:") && e.contains("outside the range"), "{e}");
    let e = check(&scenario("b", &event("controller.enable", "1"))).unwrap_err().to_string();
    assert!(e.contains("Boolean: write true or false"), "{e}");
}

#[test]
fn the_master_refuses_an_event_on_an_output_before_the_first_step() {
    let fmu = Fmu::open(&fmu_dir().join("CsiPmsmPlant.fmu")).unwrap();
    let ev = TimedSet { time: 0.005, target: VarRef::parse("plant.speed").unwrap(), value: Value::Real(1.0) };
    let cfg = CoSimConfig {
        start_time: 0.0,
        stop_time: 0.01,
        step: 1e-4,
        output_interval: 1e-3,
        start_values: vec![],
        connections: vec![],
        algorithm: Default::default(),
        events: vec![ev],
        record: vec![VarRef::parse("plant.speed").unwrap()],
        record_after: None,
        debug_log: false,
    };
    let mut steps = 0;
    let e = CoSim::new(&[("plant", &fmu)], cfg).unwrap().run(&mut |_| steps += 1).unwrap_err();
    assert!(matches!(e, FmuError::NotSettable { .. }), "{e}");
    assert_eq!(steps, 0, "refused before any step");
}

#[test]
fn a_name_that_climbs_out_of_the_output_folder_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(dir.path(), "up.toml", &scenario("../escaped", ""), &[]);
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(e.contains("up.toml:1: `name`:") && e.contains("contains `/`"), "{e}");
    assert!(!dir.path().join("escaped").exists() && !dir.path().join("out").exists());
    let e = Scenario::parse(&scenario("v", "\n[variants.\"../x\"]\n\"controller.transition\" = 1\n"), "s.toml")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("s.toml:8:"), "{e}");
}

fn mode_column(trace: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(trace).unwrap();
    let mut lines = text.lines();
    let col = lines.next().unwrap().split(',').position(|h| h == "controller.mode").expect("mode column");
    lines.map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect()
}

#[test]
fn set_overrides_a_start_value_in_every_run() {
    let dir = tempfile::tempdir().unwrap();
    let text = scenario("ovr", "\n[variants.other]\n\"controller.enable\" = true\n");
    let o = run(dir.path(), "ovr.toml", &text, &["--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("out/ovr");
    assert!(mode_column(&out.join("trace.csv")).iter().any(|&m| m != 0.0), "enabled by default, it starts");
    let o = run(dir.path(), "ovr.toml", &text, &["--quiet", "--set", "controller.enable=false"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for trace in ["trace.csv", "trace-other.csv"] {
        assert!(mode_column(&out.join(trace)).iter().all(|&m| m == 0.0), "{trace}: disabled, it stays stopped");
    }
}

#[test]
fn a_bad_set_option_is_named_in_the_error() {
    let dir = tempfile::tempdir().unwrap();
    let text = scenario("bad-set", "");
    let o = run(dir.path(), "s.toml", &text, &["--set", "plant.k_pum=0.02"]);
    let e = stderr(&o);
    assert!(!o.status.success());
    assert!(e.contains("error: option `--set plant.k_pum=0.02`:") && e.contains("did you mean `k_pump`?"), "{e}");
    let o = run(dir.path(), "s.toml", &text, &["--set", "plant.k_pump"]);
    assert!(stderr(&o).contains("write --set instance.variable=value"), "{}", stderr(&o));
    let o = run(dir.path(), "s.toml", &text, &["--set", "plant.k_pump=-1"]);
    assert!(stderr(&o).contains("`--set plant.k_pump=-1`") && stderr(&o).contains("outside the range"));
    assert!(!dir.path().join("out").exists());
}

#[test]
fn progress_in_a_pipe_is_plain_lines_from_0_percent_and_quiet_prints_none() {
    let dir = tempfile::tempdir().unwrap();
    let text = scenario("pipe", "\n[variants.other]\n\"controller.transition\" = 1\n");
    let o = run(dir.path(), "pipe.toml", &text, &[]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(!e.contains('\r'), "{e:?}");
    for run in ["method", "other"] {
        assert!(e.contains(&format!("\n  {run}:   0 % (t = 0.00 s)\n  {run}: done\n")), "{e:?}");
    }
    let o = run(dir.path(), "pipe.toml", &text, &["--quiet"]);
    assert!(o.status.success());
    assert_eq!(stderr(&o), "", "--quiet prints nothing on stderr");
    assert!(String::from_utf8_lossy(&o.stdout).contains("wrote "));
}

#[test]
fn an_error_of_the_fmu_after_the_run_started_begins_a_line_of_its_own() {
    let dir = tempfile::tempdir().unwrap();
    // J = 0 is within the declared range but the plant refuses it at initialization
    let o = run(dir.path(), "j.toml", &scenario("j", ""), &["--set", "plant.J=0"]);
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(e.lines().any(|l| l.starts_with("error: plant: fmi2ExitInitializationMode")), "{e}");
    assert!(!e.contains('\r'), "{e:?}");
}

#[test]
fn a_missing_fmu_names_the_fmus_line_and_how_to_build_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.toml");
    std::fs::write(&path, scenario("m", "")).unwrap();
    let (p, fmus) = (path.display().to_string(), dir.path().display().to_string());
    let o = csifoc(&["run", &p, "--fmu-dir", &fmus, "--quiet"]);
    let e = stderr(&o);
    assert!(!o.status.success());
    assert!(e.contains(&format!("{p}:5: instance `controller`:")), "{e}");
    assert!(e.contains("no such FMU file") && e.contains("cargo run --release -- build"), "{e}");
}

#[test]
fn every_shipped_scenario_passes_the_check_against_the_fmus() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let s = Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"));
            s.check_fmus(&fmu_dir()).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}

#[test]
fn scenarios_lists_every_shipped_scenario_with_its_description() {
    let o = csifoc(&["scenarios"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let s = Scenario::load(&p).unwrap();
            // listed by the name `run` takes (scenarios/<name>.toml is compiled in)
            let name = format!("{} ", p.file_stem().unwrap().to_string_lossy());
            assert!(out.lines().any(|l| l.starts_with(&name) && l.contains(&s.description)), "{name}:\n{out}");
        }
    }
}

#[test]
fn run_takes_a_shipped_scenario_by_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let (out, fmus) = (dir.path().display().to_string(), fmu_dir().display().to_string());
    let o = csifoc(&["run", "paper", "--out", &out, "--fmu-dir", &fmus, "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.path().join("paper/trace-baseline.csv").is_file());
}

#[test]
fn every_scenario_key_is_documented_with_its_default() {
    let doc =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scenarios.md")).unwrap();
    let module =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/master/scenario.rs"))
            .unwrap();
    let keys = [
        "name",
        "description",
        "start_time",
        "stop_time",
        "step",
        "output_interval",
        "record_after",
        "[fmus]",
        "[parameters.<instance>]",
        "[[events]]",
        "time",
        "set",
        "value",
        "until",
        "from",
        "every",
        "[variants.<name>]",
        "[metrics]",
        "n_ref",
        "[study]",
    ];
    for key in keys {
        let cell = format!("| `{key}` |");
        assert!(doc.contains(&cell), "docs/scenarios.md lacks a row {cell}");
    }
    for key in ["start_time", "record_after", "output_interval", "[metrics]"] {
        assert!(module.contains(&format!("| `{key}` |")), "the module doc of scenario.rs lacks {key}");
    }
}

/// A `[[connections]]` entry.
fn connection(from: &str, to: &str, extra: &str) -> String {
    format!("\n[[connections]]\nfrom = \"{from}\"\nto = \"{to}\"\n{extra}")
}

#[test]
fn explicit_connections_are_checked_against_the_fmus_before_the_run() {
    let e = check(&scenario("c", &connection("plant.i_a", "plant.speed", ""))).unwrap_err().to_string();
    assert!(e.contains("`speed` of CsiPmsmPlant is a output (causality), not an input"), "{e}");
    let e = check(&scenario("c", &connection("controller.i_a", "plant.m_a", ""))).unwrap_err().to_string();
    assert!(e.contains("not an output: a connection runs from an output to an input"), "{e}");
    let twice = connection("plant.i_a", "controller.i_a", "") + &connection("plant.i_b", "controller.i_a", "");
    let e = check(&scenario("c", &twice)).unwrap_err().to_string();
    assert!(e.starts_with("s.toml:14: `controller.i_a`:") && e.contains("connected twice"), "{e}");
    let e = check(&scenario("c", &connection("plant.i_a", "controller.enable", ""))).unwrap_err().to_string();
    assert!(e.contains("is Real and `controller.enable` is Boolean: connect variables of the same type"), "{e}");
    let e = check(&scenario("c", &connection("plant.i_a", "controller.i_a", "factor = nan"))).unwrap_err().to_string();
    assert!(e.contains("factor = NaN must be a finite number"), "{e}");
    let e = check(&scenario("c", &connection("plant.i_a", "controller.i_x", ""))).unwrap_err().to_string();
    assert!(e.contains("has no variable `i_x`") || e.contains("i_x"), "{e}");
    assert!(check(&scenario("c", &connection("plant.i_a", "controller.i_a", "factor = 2.0\noffset = 0.1"))).is_ok());
    let top = |keys: &str| scenario("j", "").replacen("stop_time", &format!("{keys}\nstop_time"), 1);
    let e = check(&top("record_after = \"plant\"\nalgorithm = \"jacobi\"")).unwrap_err().to_string();
    assert!(e.contains("with algorithm = \"jacobi\" every trace row is read before the steps"), "{e}");
    let e = check(&top("algorithm = \"jacobian\"")).unwrap_err().to_string();
    assert!(e.contains("gauss-seidel") && e.contains("jacobi"), "{e}");
}

#[test]
fn the_ssp_options_of_run_are_refused_where_they_do_not_apply() {
    let o = csifoc(&["run", "paper", "--step", "1e-3"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--step, --stop-time and --algorithm are for an SSP package"), "{}", stderr(&o));
    let o = csifoc(&["run", "some.ssp", "--fmu-dir", "elsewhere"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("some.ssp carries its own FMUs and runs with them; leave out --fmu-dir"),
        "{}",
        stderr(&o)
    );
    let o = csifoc(&["run", "missing.ssp"]);
    assert!(!o.status.success());
    assert!(stderr(&o).starts_with("error: missing.ssp: No such file"), "{}", stderr(&o));
}
