//! What `fmi2Instantiate` and initialization-mode gets no longer compute on every call:
//! the GUID is a constant computed at build time from the same declarations as the
//! modelDescription.xml (and equal to the GUID in it), and the initial outputs are computed
//! once per set of parameters — any fmi2Set*, a restored FMU state or fmi2Reset makes the
//! next get compute them anew.

mod common;

use std::borrow::Cow;

use common::*;
use csifoc::fmi2::description::{guid, model_description};
use csifoc::fmi2::{Model, Status};
use csifoc::models::controller::ControllerModel;
use csifoc::models::plant::PlantModel;

fn guid_attribute(xml: &str) -> &str {
    let at = xml.find(" guid=\"").expect("a guid attribute") + 7;
    &xml[at..at + xml[at..].find('"').expect("closing quote")]
}

fn check<M: Model>(constant: &str, file: &str) {
    assert!(matches!(M::guid(), Cow::Borrowed(_)), "{file}: the model does not return its build-time constant");
    assert_eq!(M::guid(), constant);
    assert_eq!(constant, guid::<M>(), "{file}: the build-time GUID differs from the rendered description's");
    let xml = model_description::<M>().unwrap();
    assert_eq!(guid_attribute(&xml), constant, "{file}: the generated modelDescription.xml");
    let golden = std::fs::read_to_string(format!("{}/modelDescription/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    assert_eq!(guid_attribute(&golden), constant, "{file}: the golden modelDescription");
}

#[test]
fn the_build_time_guid_is_the_guid_of_the_rendered_model_description() {
    check::<PlantModel>(csifoc::models::plant::GUID, "CsiPmsmPlant.xml");
    check::<ControllerModel>(csifoc::models::controller::GUID, "CsiFocController.xml");
    // and the built FMUs carry it in their archive's modelDescription
    assert_eq!(open_plant().md.guid, csifoc::models::plant::GUID);
    assert_eq!(open(CONTROLLER_FMU).md.guid, csifoc::models::controller::GUID);
}

#[test]
fn init_mode_gets_after_a_set_return_the_updated_value() {
    let fmu = open_plant();
    let (theta0, theta_e) = (fmu.vr("theta0").unwrap(), fmu.vr("theta_e").unwrap());
    let mut s = instantiate(&fmu, "init-gets");
    {
        let st = s.setup_experiment(None, 0.0, Some(STOP_TIME));
        assert_ok(&s, st, "fmi2SetupExperiment");
    }
    {
        let st = s.enter_initialization_mode();
        assert_ok(&s, st, "fmi2EnterInitializationMode");
    }
    let read = |s: &mut csifoc::fmi2_import::Fmu2Instance| {
        let mut y = [f64::NAN];
        assert_eq!(s.get_real(&[theta_e], &mut y), Status::Ok, "{}", s.log().text());
        y[0]
    };
    assert_eq!(read(&mut s), 0.3, "the default theta0");
    assert_eq!(read(&mut s), 0.3, "a second get (cached)");
    for v in [1.0, -2.5, 1.0] {
        {
            let st = s.set_real(&[theta0], &[v]);
            assert_ok(&s, st, "fmi2SetReal(theta0)");
        }
        assert_eq!(read(&mut s), v, "the get after fmi2SetReal(theta0 = {v})");
    }
    // a refused set changes nothing, and the outputs stay right
    assert_eq!(s.set_real(&[theta0], &[f64::NAN]), Status::Error);
    assert_eq!(read(&mut s), 1.0);
    // a restored state brings its own parameters back
    let saved = s.get_state().unwrap();
    {
        let st = s.set_real(&[theta0], &[2.0]);
        assert_ok(&s, st, "fmi2SetReal(theta0)");
    }
    assert_eq!(read(&mut s), 2.0);
    {
        let st = s.set_state(&saved);
        assert_ok(&s, st, "fmi2SetFMUstate");
    }
    assert_eq!(read(&mut s), 1.0, "the get after fmi2SetFMUstate");
    {
        let st = s.free_state(saved);
        assert_ok(&s, st, "fmi2FreeFMUstate");
    }
    // fmi2Reset: the start values again
    {
        let st = s.reset();
        assert_ok(&s, st, "fmi2Reset");
    }
    {
        let st = s.setup_experiment(None, 0.0, Some(STOP_TIME));
        assert_ok(&s, st, "fmi2SetupExperiment");
    }
    {
        let st = s.enter_initialization_mode();
        assert_ok(&s, st, "fmi2EnterInitializationMode");
    }
    assert_eq!(read(&mut s), 0.3, "the get after fmi2Reset");
    // and the instance initializes from what was set last
    {
        let st = s.set_real(&[theta0], &[-1.0]);
        assert_ok(&s, st, "fmi2SetReal(theta0)");
    }
    assert_eq!(read(&mut s), -1.0);
    {
        let st = s.exit_initialization_mode();
        assert_ok(&s, st, "fmi2ExitInitializationMode");
    }
    assert_eq!(read(&mut s), -1.0, "theta_e after initialization");
}
