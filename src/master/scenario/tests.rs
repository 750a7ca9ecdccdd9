//! The unit tests of the scenario format: parsing, the rules that need no FMU, the checks
//! against the golden modelDescriptions, the ramps and `--set`.
//!
//! Owns: these tests only. Must not touch: anything but the public items of [`super`] and
//! the helpers it re-exports (it reads the golden files of `modelDescription/`).

use std::path::Path;

use super::*;
use crate::cosim::Value;
use crate::fmu::ModelDescription;

const OK: &str = r#"
name = "t"
stop_time = 1.0
[fmus]
controller = "CsiFocController.fmu"
plant = "CsiPmsmPlant.fmu"
[parameters.plant]
k_pump = 0.0165
[[events]]
time = 0.5
set = "controller.speed_ref"
value = 600
[variants.baseline]
"controller.transition" = 1
"#;

#[test]
fn a_valid_scenario_keeps_instance_order_and_variants() {
    let s = Scenario::parse(OK, "t.toml").unwrap();
    let names: Vec<_> = s.fmu_files(Path::new("/x")).into_iter().map(|(n, _)| n).collect();
    assert_eq!(names, ["controller", "plant"]);
    assert_eq!(s.run_names(), ["method", "baseline"]);
    let c = s.config(Some("baseline"), vec![], vec![]);
    assert_eq!(c.record_after.as_deref(), Some("controller"));
    assert!(c.start_values.iter().any(|(r, v)| r.variable == "transition" && *v == Value::Integer(1)));
}

#[test]
fn an_unknown_key_fails_with_its_line_and_name() {
    let bad = OK.replace("stop_time = 1.0", "stop_time = 1.0\nstop_tme = 2.0");
    let e = Scenario::parse(&bad, "t.toml").unwrap_err().to_string();
    assert!(e.starts_with("t.toml:4:"), "{e}");
    assert!(e.contains("stop_tme") && e.contains("did you mean `stop_time`?"), "{e}");
    let bad = OK.replace("value = 600", "value = 600\nutil = 0.9");
    let e = Scenario::parse(&bad, "t.toml").unwrap_err().to_string();
    assert!(e.starts_with("t.toml:13:") && e.contains("did you mean `until`?"), "{e}");
}

#[test]
fn a_wrong_type_fails_with_its_line() {
    let bad = OK.replace("stop_time = 1.0", "stop_time = \"long\"");
    let e = Scenario::parse(&bad, "t.toml").unwrap_err().to_string();
    assert!(e.starts_with("t.toml:3:"), "{e}");
}

#[test]
fn an_event_on_an_unknown_instance_fails_naming_the_key() {
    let bad = OK.replace("set = \"controller.speed_ref\"", "set = \"ctrl.speed_ref\"");
    let e = Scenario::parse(&bad, "t.toml").unwrap_err().to_string();
    assert!(e.contains("t.toml:11:") && e.contains("ctrl"), "{e}");
}

#[test]
fn a_ramp_event_expands_into_linear_sets_every_interval_and_ends_at_its_value() {
    let ramp = OK.replace(
        "time = 0.5\nset = \"controller.speed_ref\"\nvalue = 600",
        "time = 0.5\nuntil = 0.9\nset = \"plant.R_c\"\nfrom = 10.0\nvalue = 14.0\nevery = 0.1",
    );
    let s = Scenario::parse(&ramp, "t.toml").unwrap();
    let sets: Vec<(f64, Value)> =
        s.config(None, vec![], vec![]).events.into_iter().map(|e| (e.time, e.value)).collect();
    assert_eq!(sets.len(), 5, "{sets:?}");
    for (k, (t, v)) in sets.iter().enumerate() {
        assert!((t - (0.5 + 0.1 * k as f64)).abs() < 1e-12, "{sets:?}");
        assert_eq!(*v, Value::Real(10.0 + k as f64));
    }
}

#[test]
fn a_ramp_without_all_of_until_from_and_every_is_refused_naming_the_key() {
    let half = OK.replace("value = 600", "value = 600\nuntil = 0.9");
    let e = Scenario::parse(&half, "t.toml").unwrap_err().to_string();
    assert!(e.contains("until, from and every") && e.contains("speed_ref"), "{e}");
}

#[test]
fn an_output_interval_not_a_multiple_of_the_step_is_refused() {
    let bad = OK.replace("stop_time = 1.0", "stop_time = 1.0\noutput_interval = 1.5e-4");
    let e = Scenario::parse(&bad, "t.toml").unwrap_err().to_string();
    assert!(e.contains("output_interval") && e.contains(":4:"), "{e}");
}

fn golden(id: &str) -> ModelDescription {
    let text =
        std::fs::read_to_string(format!("{}/../../modelDescription/{id}.xml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    ModelDescription::parse(&text).unwrap()
}

fn check(text: &str) -> Result<(), ScenarioError> {
    let (c, p) = (golden("CsiFocController"), golden("CsiPmsmPlant"));
    Scenario::parse(text, "t.toml")?.check_models(&[("controller", &c), ("plant", &p)])
}

#[test]
fn the_shipped_test_scenario_passes_the_model_check() {
    check(OK).unwrap();
}

#[test]
fn a_misspelt_parameter_fails_with_its_line_and_the_closest_name() {
    let e = check(&OK.replace("k_pump = 0.0165", "k_pum = 0.0165")).unwrap_err().to_string();
    assert!(e.starts_with("t.toml:8: `plant.k_pum`:"), "{e}");
    assert!(e.contains("did you mean `k_pump`?"), "{e}");
}

#[test]
fn the_second_of_two_events_on_one_variable_is_reported_at_its_own_line() {
    let two = OK
        .replace("value = 600\n", "value = 600\n[[events]]\ntime = 0.6\nset = \"controller.speed_ref\"\nvalue = 1e9\n");
    let e = check(&two).unwrap_err().to_string();
    assert!(e.starts_with("t.toml:16:") && e.contains("outside the range"), "{e}");
}

#[test]
fn values_of_the_wrong_type_are_refused_naming_the_type() {
    let e =
        check(&OK.replace("\"controller.transition\" = 1", "\"controller.transition\" = 0.5")).unwrap_err().to_string();
    assert!(e.starts_with("t.toml:14:") && e.contains("Integer"), "{e}");
    let e = check(&OK.replace("k_pump = 0.0165", "k_pump = true")).unwrap_err().to_string();
    assert!(e.contains("Real"), "{e}");
}

#[test]
fn closest_name_finds_typos_and_case_but_not_unrelated_names() {
    let names = ["speed_ref", "R_c", "k_pump", "transition"];
    assert_eq!(closest_name("speed_rf", names), Some("speed_ref"));
    assert_eq!(closest_name("r_c", names), Some("R_c"));
    assert_eq!(closest_name("Rc", names), Some("R_c"));
    assert_eq!(closest_name("frobnicate", names), None);
}

#[test]
fn names_that_are_not_plain_folder_names_are_refused() {
    for bad in ["../x", "a/b", "..", ".hidden", "", "a\\b", "C:x"] {
        let e = Scenario::parse(&OK.replace("name = \"t\"", &format!("name = {bad:?}")), "t.toml").unwrap_err();
        assert!(e.to_string().starts_with("t.toml:2: `name`:"), "{bad}: {e}");
    }
    let e = Scenario::parse(&OK.replace("[variants.baseline]", "[variants.\"../b\"]"), "t.toml").unwrap_err();
    assert!(e.to_string().contains("t.toml:13:"), "{e}");
}

#[test]
fn an_override_replaces_the_value_in_every_run_and_names_the_option_when_wrong() {
    let mut s = Scenario::parse(OK, "t.toml").unwrap();
    s.set_override("controller.transition=0").unwrap();
    s.set_override("plant.k_pump = 0.02").unwrap();
    for run in [None, Some("baseline")] {
        let c = s.config(run, vec![], vec![]);
        assert!(c.start_values.iter().any(|(r, v)| r.variable == "transition" && *v == Value::Integer(0)));
        assert!(c.start_values.iter().any(|(r, v)| r.variable == "k_pump" && *v == Value::Real(0.02)));
    }
    let e = s.set_override("plant.k_pump").unwrap_err().to_string();
    assert!(e.starts_with("option `--set plant.k_pump`:"), "{e}");
    let e = s.set_override("plnt.k_pump=1").unwrap_err().to_string();
    assert!(e.contains("did you mean `plant`?"), "{e}");
    let e = s.set_override("plant.k_pump=much").unwrap_err().to_string();
    assert!(e.contains("not a value"), "{e}");
}
