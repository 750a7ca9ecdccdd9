//! The SSP package writer (`csifoc_master::ssp`, docs/exchange.md) on the shipped
//! scenarios: what the description declares and binds, and its refusals. The packages
//! are run in libcosim and fmpy by tests/python/test_ssp.py.

mod common;

use common::{CONTROLLER_FMU, PLANT_FMU, open};
use csifoc::master::Fmu;
use csifoc::master::scenario::Scenario;
use csifoc::master::ssp::{SspError, ssp_package};
use csifoc::shipped;

fn entries(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    (0..z.len())
        .map(|i| {
            let mut f = z.by_index(i).unwrap();
            let mut data = Vec::new();
            std::io::Read::read_to_end(&mut f, &mut data).unwrap();
            (f.name().unwrap().to_string(), data)
        })
        .collect()
}

fn package(name: &str, ctrl: &Fmu, plant: &Fmu) -> Vec<(String, Vec<u8>)> {
    let sc: Scenario = shipped::find(name).unwrap().scenario().unwrap();
    let refs = [("controller".to_string(), ctrl), ("plant".to_string(), plant)];
    entries(&ssp_package(&sc, &refs).unwrap())
}

fn text<'a>(e: &'a [(String, Vec<u8>)], name: &str) -> &'a str {
    std::str::from_utf8(&e.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("no {name}")).1).unwrap()
}

#[test]
fn a_package_binds_the_scenarios_set_and_writes_a_variant_ssd_per_variant_binding_its_set_alone() {
    let (ctrl, plant) = (open(CONTROLLER_FMU), open(PLANT_FMU));
    let e = package("switched", &ctrl, &plant);
    let ssd = text(&e, "SystemStructure.ssd");
    // the 11 signals between the FMUs, nothing else
    assert_eq!(ssd.matches("<ssd:Connection ").count(), 11, "{ssd}");
    // SSP 1.0.1 §5.2.3: every binding of a component applies, so each SSD binds one set
    let bound = |ssd: &str| -> Vec<String> {
        ssd.lines()
            .filter(|l| l.contains("<ssd:ParameterBinding "))
            .map(|l| l.split("source=\"resources/").nth(1).unwrap().split('"').next().unwrap().to_string())
            .collect()
    };
    assert_eq!(bound(ssd), ["method/controller.ssv", "method/plant.ssv"]);
    let ssds: Vec<&str> = e.iter().map(|(n, _)| n.as_str()).filter(|n| n.ends_with(".ssd")).collect();
    assert_eq!(ssds, ["SystemStructure.ssd", "baseline.ssd", "estimator_off.ssd", "identification_off.ssd"]);
    for v in ["baseline", "estimator_off", "identification_off"] {
        let vs = text(&e, &format!("{v}.ssd"));
        assert_eq!(bound(vs), [format!("{v}/controller.ssv"), format!("{v}/plant.ssv")]);
        assert!(vs.contains(&format!(r#"name="switched (variant {v})""#)), "{vs}");
        // the same system otherwise
        let body = |s: &str| s.split("<ssd:Connections>").nth(1).unwrap().to_string();
        assert_eq!(body(vs), body(ssd), "{v}.ssd");
    }
    // csifoc's annotation: what `csifoc run X.ssp` needs beyond SSP 1.0
    assert!(ssd.contains(r#"<ssc:Annotation type="com.csifoc.scenario">"#), "{ssd}");
    assert!(ssd.contains(r#"<csifoc:Metrics nRef="300.0" until="5.0"/>"#), "{ssd}");
    assert!(
        ssd.contains(
            r#"<csifoc:Event time="6.0" set="plant.R_c" value="15.288" until="36.0" from="11.76" every="0.01"/>"#
        ),
        "{ssd}"
    );
    // the variant carries the scenario's values and its own
    let off = text(&e, "resources/estimator_off.ssv");
    for want in [
        r#"<ssv:Parameter name="plant.inverter_model"><ssv:Integer value="1"/></ssv:Parameter>"#,
        r#"<ssv:Parameter name="controller.estimator"><ssv:Boolean value="false"/></ssv:Parameter>"#,
        r#"<ssv:Parameter name="plant.noise_i"><ssv:Real value="0.25"/></ssv:Parameter>"#,
    ] {
        assert!(off.contains(want), "{want} not in\n{off}");
    }
    assert!(!text(&e, "resources/method/controller.ssv").contains("estimator"), "the main set has no variant value");
    // unconnected inputs are not connectors (an importer would hold them at 0)
    for unconnected in ["speed_ref", "enable", "load_torque"] {
        assert!(!ssd.contains(&format!("<ssd:Connector name=\"{unconnected}\"")), "{unconnected} declared");
    }
    assert!(ssd.contains(r#"<osp:FixedStepAlgorithm baseStepSize="0.0001"/>"#) && ssd.contains(r#"stopTime="36.0""#));
    // the ramp of R_c cannot be carried, and the documentation says so
    assert!(
        text(&e, "documentation/index.html")
            .contains("<code>plant.R_c</code> ramps from 11.76 at 6.0 s to 15.288 at 36.0 s")
    );
}

#[test]
fn the_package_carries_the_fmu_archives_byte_for_byte() {
    let (ctrl, plant) = (open(CONTROLLER_FMU), open(PLANT_FMU));
    let e = package("paper", &ctrl, &plant);
    for f in [&ctrl, &plant] {
        let name = format!("resources/{}.fmu", f.md.model_identifier);
        let inside = &e.iter().find(|(n, _)| *n == name).unwrap().1;
        assert_eq!(inside, &std::fs::read(&f.path).unwrap(), "{name}");
    }
}

#[test]
fn a_package_without_an_fmu_for_an_instance_is_refused_naming_it() {
    let plant = open(PLANT_FMU);
    let sc = shipped::find("paper").unwrap().scenario().unwrap();
    let err = ssp_package(&sc, &[("plant".to_string(), &plant)]).unwrap_err();
    assert!(matches!(err, SspError::MissingFmu(ref i) if i == "controller"), "{err}");
    assert_eq!(err.to_string(), "no FMU is open for the instance `controller` of [fmus]");
}
