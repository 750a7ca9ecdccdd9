//! The Rust FMI master as an importer: it refuses broken FMUs with a clear error, never
//! crashes on an FMU that returns fmi2Error, runs the shipped scenarios, and is
//! deterministic. Needs the FMUs from `cargo run --release -- build`.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use csifoc::master::cosim::{CoSim, CoSimConfig, TimedSet, Value, VarRef};
use csifoc::master::scenario::Scenario;
use csifoc::master::{Fmu, FmuError};
use csifoc::packager;
use csifoc::study;

fn fmu_path(name: &str) -> PathBuf {
    let dir = std::env::var_os("CSIFOC_FMU_DIR").map(PathBuf::from).unwrap_or_else(packager::fmu_dir);
    let p = dir.join(name);
    assert!(p.is_file(), "{name} not found in {}: run `cargo run --release -- build` first", dir.display());
    p
}

/// Copy an FMU archive, dropping entries for which `keep` is false and rewriting
/// modelDescription.xml with `edit`.
fn doctored(src: &Path, dst: &Path, keep: impl Fn(&str) -> bool, edit: impl Fn(String) -> String) {
    let mut zin = zip::ZipArchive::new(std::fs::File::open(src).unwrap()).unwrap();
    let mut zout = zip::ZipWriter::new(std::fs::File::create(dst).unwrap());
    for i in 0..zin.len() {
        let mut f = zin.by_index(i).unwrap();
        let name = f.name().expect("entry name").to_string();
        if !keep(&name) {
            continue;
        }
        let mut data = Vec::new();
        f.read_to_end(&mut data).unwrap();
        if name == "modelDescription.xml" {
            data = edit(String::from_utf8(data).unwrap()).into_bytes();
        }
        zout.start_file(name, zip::write::SimpleFileOptions::default()).unwrap();
        zout.write_all(&data).unwrap();
    }
    zout.finish().unwrap();
}

fn open_err(p: &Path) -> String {
    match Fmu::open(p) {
        Ok(_) => panic!("{} opened but should have been refused", p.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn master_refuses_an_fmu_without_a_binary_for_this_platform() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("NoBinary.fmu");
    doctored(&fmu_path("CsiPmsmPlant.fmu"), &bad, |n| !n.starts_with("binaries/"), |s| s);
    let e = open_err(&bad);
    assert!(e.contains("no binary for this platform") && e.contains("binaries/linux64/CsiPmsmPlant.so"), "{e}");
}

#[test]
fn master_refuses_malformed_xml_and_a_missing_description() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("Malformed.fmu");
    doctored(&fmu_path("CsiPmsmPlant.fmu"), &bad, |_| true, |s| s[..s.len() / 2].to_string());
    let e = open_err(&bad);
    assert!(e.contains("modelDescription.xml") && e.contains("malformed"), "{e}");

    let none = dir.path().join("NoDescription.fmu");
    doctored(&fmu_path("CsiPmsmPlant.fmu"), &none, |n| n != "modelDescription.xml", |s| s);
    assert!(open_err(&none).contains("no modelDescription.xml"));

    let not_zip = dir.path().join("NotZip.fmu");
    std::fs::write(&not_zip, b"this is not an archive").unwrap();
    assert!(open_err(&not_zip).contains("not a zip archive"));
}

#[test]
fn master_reports_a_guid_mismatch_with_the_fmus_own_log() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("Guid.fmu");
    doctored(
        &fmu_path("CsiPmsmPlant.fmu"),
        &bad,
        |_| true,
        |s| {
            let i = s.find("guid=\"{").unwrap() + 7;
            format!("{}00000000{}", &s[..i], &s[i + 8..])
        },
    );
    let fmu = Fmu::open(&bad).expect("the archive itself is fine");
    let e = fmu.instantiate("p", false, false).err().expect("instantiate must fail").to_string();
    assert!(e.contains("fmi2Instantiate") && e.contains("GUID mismatch"), "{e}");
}

fn plant_only(stop: f64, start_values: Vec<(VarRef, Value)>, events: Vec<TimedSet>) -> CoSimConfig {
    CoSimConfig {
        start_time: 0.0,
        stop_time: stop,
        step: 1e-4,
        output_interval: 1e-3,
        start_values,
        connections: vec![],
        algorithm: Default::default(),
        events,
        record: vec![VarRef::parse("plant.speed").unwrap()],
        record_after: None,
        debug_log: false,
    }
}

#[test]
fn master_returns_an_error_with_the_log_when_initialization_fails() {
    let fmu = Fmu::open(&fmu_path("CsiPmsmPlant.fmu")).unwrap();
    let cfg = plant_only(0.01, vec![(VarRef::parse("plant.J").unwrap(), Value::Real(0.0))], vec![]);
    let e = CoSim::new(&[("plant", &fmu)], cfg).unwrap().run(&mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("fmi2ExitInitializationMode returned fmi2Error") && e.contains("J = 0"), "{e}");
}

#[test]
fn master_returns_an_error_with_the_log_when_a_set_is_refused_mid_run() {
    let fmu = Fmu::open(&fmu_path("CsiPmsmPlant.fmu")).unwrap();
    let ev = TimedSet { time: 0.005, target: VarRef::parse("plant.duty_dc").unwrap(), value: Value::Real(3.0) };
    let cfg = plant_only(0.01, vec![], vec![ev]);
    let e = CoSim::new(&[("plant", &fmu)], cfg).unwrap().run(&mut |_| {}).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, FmuError::Call { .. }), "{text}");
    assert!(text.contains("plant.duty_dc") && text.contains("above its maximum"), "{text}");
}

#[test]
fn master_names_an_unknown_variable_before_running() {
    let fmu = Fmu::open(&fmu_path("CsiPmsmPlant.fmu")).unwrap();
    let cfg = plant_only(0.01, vec![(VarRef::parse("plant.Rs").unwrap(), Value::Real(1.0))], vec![]);
    let e = CoSim::new(&[("plant", &fmu)], cfg).unwrap().run(&mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("no variable named `Rs`"), "{e}");
}

#[test]
fn shipped_scenarios_load() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut names = Vec::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let s = Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"));
            names.push(s.name);
        }
    }
    names.sort();
    assert_eq!(names, ["heavy-load", "monte-carlo", "monte-carlo-demanding", "paper", "speed-steps", "switched"]);
}

/// scenarios/switched.toml through the FMU master: the startup on the switched, noisy plant
/// reaches the paper's figures, and the drive stays sensorless at 300 rpm while
/// R_c drifts +30 % from 6 s to 36 s (docs/demanding-plant.md).
#[test]
fn switched_scenario_through_the_master_reaches_the_paper_and_rides_through_the_r_c_drift() {
    let sc = Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/switched.toml")).unwrap();
    let runs = study::run(&sc, &packager::fmu_dir(), &mut |_, _| {}).unwrap();
    println!("{}", study::table(&runs, sc.stop_time));
    let m = runs[0].metrics.expect("method metrics");
    assert!(m.dn_t23 <= 2.0, "dn_t23 = {}", m.dn_t23);
    assert!(m.di_osc <= 0.09, "di_osc = {}", m.di_osc);
    assert!(m.t_conv.is_some_and(|t| t <= 0.7), "t_conv = {:?}", m.t_conv);
    assert!(m.angle_err_deg <= 0.5, "angle_err = {}", m.angle_err_deg);
    let off = runs.iter().find(|r| r.name == "estimator_off").expect("variant estimator_off");
    assert!(off.metrics.expect("metrics").di_osc > 5.0 * m.di_osc, "without the estimator the current ripples more");
    let tr = &runs[0].trace;
    let col = |n: &str| tr.column(n).unwrap_or_else(|| panic!("trace lacks {n}"));
    let (time, speed, mode, fault) = (col("time"), col("plant.speed"), col("controller.mode"), col("controller.fault"));
    assert!(*time.last().unwrap() > 35.9);
    for k in 0..time.len() {
        if time[k] >= 6.0 {
            assert_eq!(mode[k], 6.0, "mode {} at t = {} s", mode[k], time[k]);
            assert!((speed[k] - 300.0).abs() < 5.0, "speed {} rpm at t = {} s", speed[k], time[k]);
        }
        assert_eq!(fault[k], 0.0, "fault at t = {} s", time[k]);
    }
    let r = col("controller.R_identified");
    assert!((r.last().unwrap() / 13.92 - 1.0).abs() < 1e-2, "R_identified = {}", r.last().unwrap());
}

#[test]
fn paper_scenario_through_the_master_beats_the_paper_and_the_baseline() {
    let sc = Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml")).unwrap();
    let runs = study::run(&sc, &packager::fmu_dir(), &mut |_, _| {}).unwrap();
    println!("{}", study::table(&runs, sc.stop_time));
    let m = runs[0].metrics.expect("method metrics");
    let b = runs[1].metrics.expect("baseline metrics");
    assert_eq!(runs[1].name, "baseline");
    assert!(m.dn_t23 <= 11.0, "dn_t23 = {}", m.dn_t23);
    assert!(m.di_osc <= 0.09, "di_osc = {}", m.di_osc);
    assert!(m.t_conv.is_some_and(|t| t <= 0.7), "t_conv = {:?}", m.t_conv);
    assert!(b.dn_switch > m.dn_switch, "baseline {} vs method {}", b.dn_switch, m.dn_switch);
    let mode = runs[0].trace.column("controller.mode").unwrap();
    assert_eq!(*mode.last().unwrap(), 6.0, "the method ends in sensorless mode");
}

#[test]
fn the_same_run_gives_the_same_trace() {
    let mut sc =
        Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml")).unwrap();
    sc.variants.clear();
    sc.stop_time = 1.0;
    let a = study::run(&sc, &packager::fmu_dir(), &mut |_, _| {}).unwrap();
    let b = study::run(&sc, &packager::fmu_dir(), &mut |_, _| {}).unwrap();
    assert_eq!(a[0].trace, b[0].trace);
}

/// The every-step recording, read with the connections' calls (`share_reads`), holds bit for
/// bit what the trace's own calls read at the same communication points.
#[test]
fn the_every_step_recording_reads_what_the_trace_reads() {
    let mut sc =
        Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml")).unwrap();
    sc.variants.clear();
    sc.stop_time = 0.2;
    let run = &study::run(&sc, &packager::fmu_dir(), &mut |_, _| {}).unwrap()[0];
    let (trace, dense) = (&run.trace, &run.every_step);
    let every = dense.len() / trace.len();
    assert!(every > 1 && trace.len() > 100, "{} trace rows, {} every-step rows", trace.len(), dense.len());
    for (c, name) in dense.names.iter().enumerate() {
        let Some(t) = trace.column_index(name) else { continue };
        for k in 0..trace.len() {
            assert_eq!(dense.row(k * every)[c].to_bits(), trace.row(k)[t].to_bits(), "{name} at row {k}");
        }
    }
}

#[test]
fn identical_sources_give_byte_identical_fmu_archives() {
    use packager::Platform;
    let dir = tempfile::tempdir().unwrap();
    for spec in packager::fmus() {
        let id = spec.info.model_identifier;
        let shipped = fmu_path(&format!("{id}.fmu"));
        // The platforms the shipped archive was built for: those whose freshly built binary
        // is the one in the archive (host and linux64 share a folder).
        let mut zip = zip::ZipArchive::new(std::fs::File::open(&shipped).unwrap()).unwrap();
        let mut binaries = Vec::new();
        for p in [Platform::Host, Platform::Linux64, Platform::Win64] {
            let lib = p.built_library(id);
            let Ok(mut entry) = zip.by_name(&format!("binaries/{}/{}", p.fmi_dir(), p.archived_name(id))) else {
                continue;
            };
            let mut inside = Vec::new();
            entry.read_to_end(&mut inside).unwrap();
            if std::fs::read(&lib).ok().as_deref() == Some(inside.as_slice()) {
                binaries.push((p, lib));
            }
        }
        assert!(!binaries.is_empty(), "{}: no built binary matches the archive; it is stale", shipped.display());
        let (a, b) = (dir.path().join("a.fmu"), dir.path().join("b.fmu"));
        packager::write_archive(&spec, &binaries, &a).unwrap();
        packager::write_archive(&spec, &binaries, &b).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "{id}");
        assert_eq!(
            std::fs::read(&a).unwrap(),
            std::fs::read(&shipped).unwrap(),
            "{} is stale or not deterministic",
            shipped.display()
        );
    }
}

/// A controller gain retuned by a scenario event: the speed PI's gain set at 4 s (in
/// sensorless) leaves the trace as it was before 4 s, changes the torque current after,
/// and the drive stays sensorless without a fault.
#[test]
fn a_scenario_event_retunes_a_controller_gain_mid_run() {
    let dir = tempfile::tempdir().unwrap();
    let text = |event: &str| {
        format!(
            "name = \"retune\"\nstop_time = 5.0\nstep = 1e-4\noutput_interval = 1e-3\n\n[fmus]\n\
             controller = \"CsiFocController.fmu\"\nplant = \"CsiPmsmPlant.fmu\"\n{event}"
        )
    };
    let load = |name: &str, event: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text(event)).unwrap();
        Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"))
    };
    let plain = load("plain.toml", "");
    let tuned = load("tuned.toml", "\n[[events]]\ntime = 4.0\nset = \"controller.speed_kp\"\nvalue = 0.02\n");
    let a = study::run(&plain, &packager::fmu_dir(), &mut |_, _| {}).unwrap();
    let b = study::run(&tuned, &packager::fmu_dir(), &mut |_, _| {}).unwrap();
    let col = |r: &study::RunResult, n: &str| r.trace.column(n).unwrap_or_else(|| panic!("trace lacks {n}")).to_vec();
    let (time, iq_a, iq_b) = (col(&a[0], "time"), col(&a[0], "controller.iq_ref"), col(&b[0], "controller.iq_ref"));
    let mut parted = false;
    for k in 0..time.len() {
        if time[k] < 4.0 {
            assert_eq!(iq_a[k].to_bits(), iq_b[k].to_bits(), "before the event, t = {} s", time[k]);
        } else if iq_a[k] != iq_b[k] {
            parted = true;
        }
    }
    assert!(parted, "the retuned gain must change iq_ref after 4 s");
    let (mode, fault) = (col(&b[0], "controller.mode"), col(&b[0], "controller.fault"));
    assert_eq!(*mode.last().unwrap(), 6.0);
    assert!(fault.iter().all(|&f| f == 0.0));
}

/// 0.1 s of the paper's closed loop (calibration, then the align current) wired by name, with `change` applied to the
/// connections, recording `record` at every step before any instance steps.
fn closed_loop_rows(
    algorithm: csifoc::master::cosim::Algorithm,
    change: impl Fn(&mut Vec<csifoc::master::cosim::Connection>),
    record: &[&str],
) -> Vec<Vec<f64>> {
    let (c, p) =
        (Fmu::open(&fmu_path("CsiFocController.fmu")).unwrap(), Fmu::open(&fmu_path("CsiPmsmPlant.fmu")).unwrap());
    let named = [("controller".to_string(), &c), ("plant".to_string(), &p)];
    let mut connections = csifoc::master::cosim::connect_by_name(&named);
    change(&mut connections);
    let cfg = CoSimConfig {
        start_time: 0.0,
        stop_time: 0.1,
        step: 1e-4,
        output_interval: 1e-4,
        start_values: vec![],
        connections,
        algorithm,
        events: vec![],
        record: record.iter().map(|r| VarRef::parse(r).unwrap()).collect(),
        record_after: None,
        debug_log: false,
    };
    let trace = CoSim::new(&[("controller", &c), ("plant", &p)], cfg).unwrap().run(&mut |_| {}).unwrap();
    trace.rows().map(<[f64]>::to_vec).collect()
}

#[test]
fn a_linear_transformation_scales_and_offsets_the_value_an_input_receives() {
    use csifoc::master::cosim::Algorithm;
    let rows = closed_loop_rows(
        Algorithm::GaussSeidel,
        |cs| {
            let c = cs.iter_mut().find(|c| c.to.variable == "i_a").unwrap();
            (c.factor, c.offset) = (2.0, 0.5);
        },
        &["plant.i_a", "controller.i_a"],
    );
    // the controller steps first: at t it is given the plant's output of t
    for k in 1..rows.len() {
        let (sent, got) = (rows[k - 1][1], rows[k][2]);
        assert_eq!(got, 2.0 * sent + 0.5, "row {k}: plant.i_a = {sent}, controller.i_a = {got}");
    }
    assert!(rows.iter().any(|r| r[1] != 0.0), "the align current flows in the first 100 ms");
}

#[test]
fn jacobi_gives_the_plant_the_controllers_outputs_of_the_step_before_gauss_seidel_those_of_the_same_step() {
    use csifoc::master::cosim::Algorithm;
    let names = ["controller.m_a", "plant.m_a"];
    let gs = closed_loop_rows(Algorithm::GaussSeidel, |_| {}, &names);
    let jacobi = closed_loop_rows(Algorithm::Jacobi, |_| {}, &names);
    let moving = (1..gs.len()).filter(|&k| gs[k][1] != gs[k - 1][1]).count();
    assert!(moving > 10, "m_a changes in {moving} steps only");
    for k in 1..gs.len() {
        // a row is read before the steps of t_k: the plant's input is what it stepped with from t_(k-1)
        assert_eq!(gs[k][2], gs[k][1], "Gauss–Seidel, row {k}: the controller's m_a of its step from t_(k-1)");
        assert_eq!(jacobi[k][2], jacobi[k - 1][1], "Jacobi, row {k}: the controller's m_a at t_(k-1)");
    }
}
