//! The SSP reader (`csifoc_master::ssp::read`, `csifoc run SYSTEM.ssp`): our own packages
//! run as their scenario files do, a variant SSD runs alone after `#`, bindings apply in
//! the order SSP 1.0.1 §5.2.3 gives them, and every unsupported or broken element is
//! refused with the file, line, element and reason. A package nobody here wrote (libcosim's
//! demo) is run against libcosim by tests/python/test_ssp.py.

mod common;

use std::io::Write as _;

use common::{CONTROLLER_FMU, PLANT_FMU, fmu_dir, open};
use csifoc::master::Fmu;
use csifoc::master::cosim::Algorithm;
use csifoc::master::scenario::ScalarValue;
use csifoc::master::ssp::{SspOptions, SspSystem, ssp_package};
use csifoc::shipped;
use csifoc::study;

/// An archive of `entries` (name, bytes) at `dir/name`.
fn archive(dir: &std::path::Path, name: &str, entries: &[(&str, Vec<u8>)]) -> String {
    let path = dir.join(name);
    let mut z = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    for (n, b) in entries {
        z.start_file(*n, zip::write::SimpleFileOptions::default()).unwrap();
        z.write_all(b).unwrap();
    }
    z.finish().unwrap();
    path.display().to_string()
}

/// A package of both FMUs under `resources/` and `ssd` as its SystemStructure.ssd.
fn package_with(dir: &std::path::Path, ssd: &str) -> String {
    let read = |f: &str| std::fs::read(fmu_dir().join(f)).unwrap();
    archive(
        dir,
        "s.ssp",
        &[
            ("SystemStructure.ssd", ssd.as_bytes().to_vec()),
            ("resources/CsiFocController.fmu", read(CONTROLLER_FMU)),
            ("resources/CsiPmsmPlant.fmu", read(PLANT_FMU)),
        ],
    )
}

/// An SSD of the two FMUs: `inside` goes into the system after its elements (connections,
/// bindings), `plant` into the plant's component, `experiment` after the system.
fn ssd(plant: &str, inside: &str, experiment: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="t"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="t">
    <ssd:Elements>
      <ssd:Component name="controller" source="resources/CsiFocController.fmu"/>
      <ssd:Component name="plant" source="resources/CsiPmsmPlant.fmu">{plant}</ssd:Component>
    </ssd:Elements>
    {inside}
  </ssd:System>
  {experiment}
</ssd:SystemStructureDescription>
"#
    )
}

const EXPERIMENT: &str = r#"<ssd:DefaultExperiment startTime="0" stopTime="0.01"><ssd:Annotations>
    <ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="1e-4"/>
    </osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>"#;

/// One inline `ssd:ParameterBinding` of `values` (with `prefix`, e.g. ` prefix="plant."`).
fn binding(values: &str, prefix: &str) -> String {
    format!(
        r#"<ssd:ParameterBinding{prefix}><ssd:ParameterValues>
        <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>{values}</ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding>"#
    )
}

/// `ssd:ParameterBindings` of one inline binding.
fn inline(values: &str, prefix: &str) -> String {
    format!("<ssd:ParameterBindings>{}</ssd:ParameterBindings>", binding(values, prefix))
}

fn real(name: &str, v: &str) -> String {
    format!(r#"<ssv:Parameter name="{name}"><ssv:Real value="{v}"/></ssv:Parameter>"#)
}

fn open_err(path: &str) -> String {
    SspSystem::open(path, &SspOptions::default()).err().expect("the package is refused").to_string()
}

#[test]
fn our_package_runs_in_csifoc_as_the_scenario_file_with_every_variant() {
    let (ctrl, plant) = (open(CONTROLLER_FMU), open(PLANT_FMU));
    let sc = shipped::find("paper").unwrap().scenario().unwrap();
    let refs: [(String, &Fmu); 2] = [("controller".into(), &ctrl), ("plant".into(), &plant)];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("paper.ssp");
    std::fs::write(&path, ssp_package(&sc, &refs).unwrap()).unwrap();
    let pkg = SspSystem::open(path.to_str().unwrap(), &SspOptions::default()).unwrap();
    let from_ssp = pkg.scenario();
    assert_eq!(from_ssp.name, "paper");
    assert_eq!(from_ssp.run_names(), ["method", "baseline"]);
    assert_eq!(from_ssp.metrics, sc.metrics, "csifoc's annotation carries [metrics]");
    assert_eq!(from_ssp.connections.as_ref().map(Vec::len), Some(11));
    assert!(pkg.not_run.is_empty(), "{:?}", pkg.not_run);
    let want = study::run(&sc, &fmu_dir(), &mut |_, _| {}).unwrap();
    let got = study::run(from_ssp, &fmu_dir(), &mut |_, _| {}).unwrap();
    for (w, g) in want.iter().zip(&got) {
        assert_eq!(w.name, g.name);
        assert!(w.trace == g.trace && w.every_step == g.every_step, "run {}: the traces differ", w.name);
        assert_eq!(w.metrics.as_ref().map(|m| m.dn_t23), g.metrics.as_ref().map(|m| m.dn_t23));
    }
    // a variant SSD alone, named after `#`: the baseline's set is its only binding
    let one = SspSystem::open(&format!("{}#baseline.ssd", path.display()), &SspOptions::default()).unwrap();
    let one = one.scenario();
    assert_eq!((one.name.as_str(), one.run_names()), ("paper-baseline", vec!["method".to_string()]));
    assert_eq!(one.parameters["controller"]["transition"], ScalarValue::Int(1));
}

#[test]
fn every_binding_applies_the_later_over_the_earlier_and_the_systems_over_the_components() {
    let dir = tempfile::tempdir().unwrap();
    let system = inline(&real("R_c", "3.0"), r#" prefix="plant.""#);
    let comp = format!(
        "<ssd:ParameterBindings>{}{}</ssd:ParameterBindings>",
        binding(&(real("R_c", "1.0") + &real("L_c", "0.02") + &real("C_c", "1e-7")), ""),
        binding(&(real("R_c", "2.0") + &real("L_c", "0.03")), "")
    );
    let conns = r#"<ssd:Connections><ssd:Connection startElement="plant" startConnector="i_a" endElement="controller"
        endConnector="i_a"><ssc:LinearTransformation factor="2" offset="0.5"/></ssd:Connection></ssd:Connections>"#;
    let p = package_with(dir.path(), &ssd(&comp, &format!("{conns}{system}"), EXPERIMENT));
    let opts = SspOptions { algorithm: Algorithm::Jacobi, ..Default::default() };
    let pkg = SspSystem::open(&p, &opts).unwrap();
    let sc = pkg.scenario();
    assert_eq!(sc.parameters["plant"]["R_c"], ScalarValue::Float(3.0), "the system's binding wins");
    assert_eq!(sc.parameters["plant"]["L_c"], ScalarValue::Float(0.03), "the later binding wins");
    assert_eq!(sc.parameters["plant"]["C_c"], ScalarValue::Float(1e-7), "what the later one leaves stays");
    let c = &sc.connections.as_ref().unwrap()[0];
    assert_eq!(
        (c.from.as_str(), c.to.as_str(), c.factor, c.offset),
        ("plant.i_a", "controller.i_a", Some(2.0), Some(0.5))
    );
    assert_eq!((sc.algorithm, sc.stop_time, sc.step, sc.output_interval), (Algorithm::Jacobi, 0.01, 1e-4, 1e-3));
    // and it runs
    let runs = study::run(sc, &fmu_dir(), &mut |_, _| {}).unwrap();
    assert_eq!(runs[0].trace.len(), 11, "rows at 0, 1, ..., 10 ms");
}

#[test]
fn what_the_reader_does_not_support_is_refused_with_file_line_element_and_reason() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(String, &str)> = vec![
        (
            ssd("", "", EXPERIMENT).replace(r#"version="1.0" name="t""#, r#"version="2.0" name="t""#),
            "s.ssp!SystemStructure.ssd:2: <ssd:SystemStructureDescription>: version=\"2.0\": only SSP 1.0 packages are read",
        ),
        (
            ssd("", "", EXPERIMENT).replace("</ssd:Elements>", "<ssd:System name=\"inner\"/></ssd:Elements>"),
            ":11: <ssd:System>: a nested system is not supported",
        ),
        (
            ssd(
                "",
                r#"<ssd:Connections><ssd:Connection startConnector="x" endElement="plant" endConnector="m_a"/></ssd:Connections>"#,
                EXPERIMENT,
            ),
            ":12: <ssd:Connection>: a connection to the system's own connectors is not supported",
        ),
        (
            ssd(
                "",
                r#"<ssd:Connections><ssd:Connection startElement="controller" startConnector="enable" endElement="plant" endConnector="m_a">
            <ssc:BooleanMappingTransformation/></ssd:Connection></ssd:Connections>"#,
                EXPERIMENT,
            ),
            ":13: <ssc:BooleanMappingTransformation>: only linear transformations",
        ),
        (
            ssd(
                r#"<ssd:ParameterBindings><ssd:ParameterBinding source="x.ssv"><ssd:ParameterMapping/></ssd:ParameterBinding></ssd:ParameterBindings>"#,
                "",
                EXPERIMENT,
            ),
            ": <ssd:ParameterMapping>: parameter mappings are not supported",
        ),
        (
            ssd(&inline(r#"<ssv:Parameter name="n"><ssv:String value="x"/></ssv:Parameter>"#, ""), "", EXPERIMENT),
            "<ssv:String>: a String parameter is not supported",
        ),
        (
            ssd(
                r#"<ssd:ParameterBindings><ssd:ParameterBinding source="resources/missing.ssv"/></ssd:ParameterBindings>"#,
                "",
                EXPERIMENT,
            ),
            "the archive has no entry `resources/missing.ssv`",
        ),
        (ssd("", "", EXPERIMENT).replace("name=\"controller\"", "name=\"a.b\""), "a component name with `.`"),
        (
            ssd("", "", EXPERIMENT).replace("resources/CsiPmsmPlant.fmu", "../CsiPmsmPlant.fmu"),
            "source=\"../CsiPmsmPlant.fmu\" leaves the archive",
        ),
        (
            ssd("", "", EXPERIMENT).replace(r#" stopTime="0.01""#, ""),
            "its ssd:DefaultExperiment gives no stopTime: give one (`--stop-time SECONDS`)",
        ),
        (
            ssd("", "", EXPERIMENT).replace(r#"<osp:FixedStepAlgorithm baseStepSize="1e-4"/>"#, ""),
            "give one (`--step SECONDS`)",
        ),
        (ssd(&inline(&real("R_c", "-5"), ""), "", EXPERIMENT), "`plant.R_c`: -5 is outside the range of `R_c`"),
        (ssd(&inline(&real("R_cc", "5"), ""), "", EXPERIMENT), "has no variable `R_cc`"),
        (
            ssd(
                &inline(r#"<ssv:Parameter name="R_c"><ssv:Real value="5" unit="mOhm"/></ssv:Parameter>"#, ""),
                "",
                EXPERIMENT,
            ),
            ":11: <ssv:Real>: unit=\"mOhm\": the FMU of `plant` declares `R_c` in `Ohm`; no unit is converted",
        ),
        (
            ssd(
                "",
                r#"<ssd:Connections><ssd:Connection startElement="plant" startConnector="i_a" endElement="controller"
            endConnector="speed_ref"/></ssd:Connections>"#,
                EXPERIMENT,
            ),
            "the connection plant.i_a -> controller.speed_ref joins `A` to `rpm`, and no unit is converted here: set suppressUnitConversion",
        ),
        (ssd("", "", EXPERIMENT).replace("</ssd:System>", "</ssd:Sys>"), ":13: <?xml>: not well-formed XML"),
        (
            ssd("", "", EXPERIMENT).replacen("?>", "?><!DOCTYPE x [<!ENTITY a \"b\">]>", 1),
            "a DOCTYPE (entity declarations) is not accepted",
        ),
        (ssd("", &("<a>".repeat(70) + &"</a>".repeat(70)), EXPERIMENT), "elements nested deeper than 64"),
    ];
    for (text, want) in cases {
        let p = package_with(dir.path(), &text);
        let e = open_err(&p);
        assert!(e.contains(want), "want `{want}` in:\n{e}");
    }
    let e = open_err(&archive(dir.path(), "empty.ssp", &[("x", vec![])]));
    assert!(e.ends_with("empty.ssp: the archive has no entry `SystemStructure.ssd`"), "{e}");
    std::fs::write(dir.path().join("junk.ssp"), b"not a zip").unwrap();
    let e = open_err(&dir.path().join("junk.ssp").display().to_string());
    assert!(e.contains("junk.ssp: not an SSP archive (ZIP)"), "{e}");
}

#[test]
fn a_variant_ssd_that_changes_the_structure_is_not_run_beside_the_default_and_says_how_to_run_it() {
    let dir = tempfile::tempdir().unwrap();
    let read = |f: &str| std::fs::read(fmu_dir().join(f)).unwrap();
    let main = ssd("", "", EXPERIMENT);
    let other = main.replace(r#"stopTime="0.01""#, r#"stopTime="0.02""#);
    let p = archive(
        dir.path(),
        "v.ssp",
        &[
            ("SystemStructure.ssd", main.into_bytes()),
            ("Longer.ssd", other.into_bytes()),
            ("resources/CsiFocController.fmu", read(CONTROLLER_FMU)),
            ("resources/CsiPmsmPlant.fmu", read(PLANT_FMU)),
        ],
    );
    let pkg = SspSystem::open(&p, &SspOptions::default()).unwrap();
    assert_eq!(pkg.scenario().run_names(), ["method"]);
    assert_eq!(pkg.not_run.len(), 1);
    assert!(
        pkg.not_run[0].0 == "Longer.ssd" && pkg.not_run[0].1.contains("`ARCHIVE.ssp#NAME.ssd`"),
        "{:?}",
        pkg.not_run
    );
    let alone = SspSystem::open(&format!("{p}#Longer.ssd"), &SspOptions::default()).unwrap();
    assert_eq!((alone.scenario().stop_time, alone.scenario().name.as_str()), (0.02, "v-Longer"));
}

#[test]
fn a_value_in_the_fmus_unit_and_a_connection_that_suppresses_unit_conversion_are_taken() {
    let dir = tempfile::tempdir().unwrap();
    let values = inline(r#"<ssv:Parameter name="R_c"><ssv:Real value="5" unit="Ohm"/></ssv:Parameter>"#, "");
    let conns = r#"<ssd:Connections><ssd:Connection startElement="plant" startConnector="speed" endElement="controller"
        endConnector="speed_ref" suppressUnitConversion="true"><ssc:LinearTransformation factor="2"/></ssd:Connection>
        <ssd:Connection startElement="plant" startConnector="i_a" endElement="controller" endConnector="i_a"
        suppressUnitConversion="true"/></ssd:Connections>"#;
    let p = package_with(dir.path(), &ssd(&values, conns, EXPERIMENT));
    let pkg = SspSystem::open(&p, &SspOptions::default()).unwrap();
    assert_eq!(pkg.scenario().parameters["plant"]["R_c"], ScalarValue::Float(5.0));
    assert_eq!(pkg.scenario().connections.as_ref().map(Vec::len), Some(2));
}
