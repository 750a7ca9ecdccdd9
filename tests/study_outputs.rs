//! What a user gets from `run`: the figures (PNG and SVG at one and two paper columns,
//! deterministic), metrics.json (units, definitions, provenance, n/a where a figure does
//! not apply, step figures), the printed table and report.html, which must be one
//! self-contained page whose figures a browser (headless Chromium) actually shows.
//! Needs the FMUs from `cargo run --release -- build` (or CSIFOC_FMU_DIR).

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use csifoc::master::scenario::Scenario;
use csifoc::packager;
use csifoc::study;

fn fmu_dir() -> PathBuf {
    let dir = std::env::var_os("CSIFOC_FMU_DIR").map(PathBuf::from).unwrap_or_else(packager::fmu_dir);
    assert!(
        dir.join("CsiFocController.fmu").is_file() && dir.join("CsiPmsmPlant.fmu").is_file(),
        "the FMUs are not in {}: run `cargo run --release -- build` first",
        dir.display()
    );
    dir
}

struct Study {
    dir: tempfile::TempDir,
    runs: Vec<study::RunResult>,
    scenario: Scenario,
}

impl Study {
    fn out(&self) -> &Path {
        self.dir.path()
    }
}

fn run_scenario(scenario: Scenario) -> Study {
    let runs = study::run(&scenario, &fmu_dir(), &mut |_, _| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    study::write_outputs(&scenario, &runs, dir.path()).unwrap();
    Study { dir, runs, scenario }
}

fn shipped(name: &str) -> Scenario {
    Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml"))).unwrap()
}

fn paper() -> &'static Study {
    static S: OnceLock<Study> = OnceLock::new();
    S.get_or_init(|| run_scenario(shipped("paper")))
}

fn speed_steps() -> &'static Study {
    static S: OnceLock<Study> = OnceLock::new();
    S.get_or_init(|| run_scenario(shipped("speed-steps")))
}

fn plant_only() -> &'static Study {
    static S: OnceLock<Study> = OnceLock::new();
    S.get_or_init(|| {
        let text = "name = \"plant-only\"\nstop_time = 0.5\n[fmus]\nplant = \"CsiPmsmPlant.fmu\"\n";
        run_scenario(Scenario::parse(text, "plant-only.toml").unwrap())
    })
}

const FIGURES: [&str; 5] = ["speed", "angles", "transition", "currents", "tracking"];

/// Width, height and pixels per metre of a PNG (IHDR and pHYs).
fn png_info(path: &Path) -> (u32, u32, u32) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let r = dec.read_info().unwrap();
    let info = r.info();
    let ppm = info.pixel_dims.map_or(0, |d| d.xppu);
    (info.width, info.height, ppm)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn every_figure_is_written_as_png_and_svg_at_one_and_two_paper_columns_at_300_dpi() {
    let s = paper();
    for f in FIGURES {
        // 516 pt (7.17 in, two columns) and 252 pt (3.5 in, one column)
        for (stem, points) in [(f.to_string(), 516.0), (format!("{f}-1col"), 252.0)] {
            let inches: f64 = points / 72.0;
            let png = s.out().join(format!("{stem}.png"));
            let (w, h, ppm) = png_info(&png);
            assert_eq!(w, (inches * 300.0f64).round() as u32, "{}", png.display());
            assert!(h > w / 3, "{} is {w}x{h}", png.display());
            assert_eq!(ppm, 11811, "{}: 300 dpi", png.display());
            let svg = std::fs::read_to_string(s.out().join(format!("{stem}.svg"))).unwrap();
            assert!(svg.starts_with(&format!("<svg width=\"{inches:.3}in\"")), "{stem}.svg: {}", &svg[..80]);
            // every text is at least 8 pt: font-size is in user units of 1/300 in
            for fs in svg.split("font-size=\"").skip(1) {
                let v: f64 = fs[..fs.find('"').unwrap()].parse().unwrap();
                assert!(v / (300.0 / 72.0) >= 7.99, "{stem}.svg has a {} pt text", v / (300.0 / 72.0));
            }
        }
    }
}

#[test]
fn the_figures_of_the_same_run_are_byte_identical() {
    let s = paper();
    let again = tempfile::tempdir().unwrap();
    study::write_outputs(&s.scenario, &s.runs, again.path()).unwrap();
    let fresh = run_scenario(shipped("paper"));
    for f in FIGURES {
        for ext in ["png", "svg"] {
            let name = format!("{f}.{ext}");
            let a = std::fs::read(s.out().join(&name)).unwrap();
            assert_eq!(a, std::fs::read(again.path().join(&name)).unwrap(), "{name} differs when written again");
            assert_eq!(a, std::fs::read(fresh.out().join(&name)).unwrap(), "{name} differs on a second run");
        }
    }
}

#[test]
fn metrics_json_has_units_definitions_provenance_and_n_a_for_the_baseline_convergence_time() {
    let s = paper();
    let j = json(&s.out().join("metrics.json"));
    let defs = j["definitions"].as_array().unwrap();
    for key in ["dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err_deg", "rise_time", "dip_rpm"] {
        let d = defs.iter().find(|d| d["key"] == key).unwrap_or_else(|| panic!("no definition of {key}"));
        assert!(d["unit"].as_str().is_some_and(|u| !u.is_empty()) && d["definition"].as_str().unwrap().len() > 20);
    }
    let runs = j["runs"].as_array().unwrap();
    let (method, baseline) = (&runs[0], &runs[1]);
    assert_eq!(method["startup"]["t_conv"]["status"], "value");
    assert_eq!(method["startup"]["t_conv"]["unit"], "s");
    assert_eq!(baseline["name"], "baseline");
    assert_eq!(baseline["startup"]["t_conv"]["status"], "n/a");
    assert!(baseline["startup"]["t_conv"]["value"].is_null());
    assert_eq!(baseline["parameters"]["controller.transition"], 1.0);
    assert_eq!(baseline["parameters_in_effect"]["controller.transition"], 1.0);
    assert_eq!(method["parameters_in_effect"]["controller.transition"], 0.0);
    assert!(method["parameters_in_effect"]["controller.t_terminal2"].is_number());
    // the raw figures stay as they were (tests/python compares them with metrics.py)
    assert!(method["metrics"]["dn_t23"].is_number());
    let fmus = j["provenance"]["fmus"].as_array().unwrap();
    let controller = fmus.iter().find(|f| f["model_name"] == "CsiFocController").unwrap();
    let md = csifoc::master::fmu::read_model_description(&fmu_dir().join("CsiFocController.fmu")).unwrap();
    assert_eq!(controller["guid"], md.guid.as_str());
    assert_eq!(controller["version"], env!("CARGO_PKG_VERSION"));
    assert!(j["provenance"]["tool"].as_str().unwrap().starts_with("csifoc "));
    assert!(!j["provenance"]["commit"].as_str().unwrap().is_empty());
    assert_eq!(j["paper"]["dn_t23"], 11.0);
}

#[test]
fn the_table_writes_small_values_in_scientific_notation_and_n_a_where_a_figure_does_not_apply() {
    let s = paper();
    let t = study::table(&s.runs, 5.0);
    println!("{t}");
    let baseline = t.lines().find(|l| l.starts_with("baseline")).unwrap();
    assert!(baseline.contains("n/a"), "{baseline}");
    let method = t.lines().find(|l| l.starts_with("method")).unwrap();
    let di_osc = method.split_whitespace().nth(4).unwrap();
    assert!(di_osc.contains("e-"), "di_osc printed as {di_osc}");
    assert!(t.lines().any(|l| l.starts_with("paper")), "the paper scenario has the paper's row");
}

#[test]
fn only_the_paper_scenario_gets_the_papers_reference_row() {
    let s = speed_steps();
    let t = study::table(&s.runs, 12.0);
    assert!(!t.lines().any(|l| l.starts_with("paper")), "{t}");
    assert!(json(&s.out().join("metrics.json")).get("paper").is_none());
}

#[test]
fn speed_and_load_steps_get_rise_time_overshoot_settling_and_the_load_dip() {
    let s = speed_steps();
    let steps = &s.runs[0].steps;
    assert_eq!(steps.len(), 3, "{steps:?}");
    use csifoc::metrics::StepKind;
    let kinds: Vec<StepKind> = steps.iter().map(|m| m.step.kind).collect();
    assert_eq!(kinds, [StepKind::SpeedRef, StepKind::LoadTorque, StepKind::SpeedRef]);
    let up = &steps[0];
    assert_eq!((up.step.from, up.step.to, up.step.time, up.step.until), (300.0, 600.0, 5.5, 8.0));
    assert!(up.rise_time.is_some_and(|t| t > 0.0 && t < 2.5), "{up:?}");
    assert!(up.overshoot_pct.is_some_and(|o| (0.0..20.0).contains(&o)), "{up:?}");
    assert!(up.settling_time.is_some_and(|t| t > up.rise_time.unwrap()), "{up:?}");
    assert_eq!(up.dip_rpm, None);
    let load = &steps[1];
    assert_eq!(load.step.n_ref, 600.0);
    assert!(load.dip_rpm.is_some_and(|d| d > 0.5 && d < 60.0), "{load:?}");
    assert!(load.recovery_time.is_some(), "{load:?}");
    assert_eq!((load.rise_time, load.overshoot_pct), (None, None));
    let j = json(&s.out().join("metrics.json"));
    let js = &j["runs"][0]["steps"][1];
    assert_eq!(js["kind"], "load_torque");
    assert_eq!(js["figures"]["rise_time"]["status"], "n/a");
    assert_eq!(js["figures"]["dip_rpm"]["unit"], "rpm");
}

#[test]
fn a_plant_only_scenario_draws_what_the_plant_gives_and_no_controller_figure() {
    let s = plant_only();
    for f in ["speed", "currents", "tracking"] {
        assert!(s.out().join(format!("{f}.png")).is_file(), "{f}.png missing");
    }
    for f in ["angles", "transition"] {
        assert!(!s.out().join(format!("{f}.png")).exists(), "{f}.png drawn without a controller");
    }
    let svg = std::fs::read_to_string(s.out().join("speed.svg")).unwrap();
    // a constant signal gets a readable axis (not every tick `0.0`) and says it is constant
    assert!(svg.contains("(constant 0)"), "the constant speed is not labelled");
    assert!(svg.contains(">\n-1.0\n<") || svg.contains(">\n-0.5\n<"), "no spread of tick labels");
    let t = study::table(&s.runs, 0.5);
    assert!(!t.contains("dn_t12") && !t.lines().any(|l| l.starts_with("paper")), "{t}");
}

/// The report's `<img>` sources.
fn img_sources(html: &str) -> Vec<&str> {
    html.split("<img ").skip(1).map(|s| s.split("src=\"").nth(1).unwrap().split('"').next().unwrap()).collect()
}

#[test]
fn the_report_is_one_self_contained_page_with_figures_metrics_scenario_and_provenance() {
    let s = paper();
    let html = std::fs::read_to_string(s.out().join("report.html")).unwrap();
    let srcs = img_sources(&html);
    assert_eq!(srcs.len(), FIGURES.len(), "one embedded image per figure");
    for src in &srcs {
        assert!(src.starts_with("data:image/png;base64,iVBORw0KGgo"), "an image is not embedded PNG data");
    }
    for external in ["href=", "http://", "https://", "<link", "<script"] {
        assert!(!html.contains(external), "the report refers to something outside it: {external}");
    }
    for guid in s.runs[0].fmus.iter().map(|f| f.guid.as_str()) {
        assert!(html.contains(guid), "GUID {guid} missing");
    }
    // the file's text itself, comments included
    let text =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml")).unwrap();
    let comment = text.lines().find(|l| l.starts_with('#')).expect("paper.toml opens with a comment");
    assert!(html.contains(&comment.replace('"', "&quot;").replace('\'', "&#39;")), "scenario text missing");
    assert!(html.contains("<p>scenarios/paper.toml</p>"), "the scenario file is not named");
    for d in csifoc::metrics::DEFINITIONS.iter().take(6) {
        assert!(html.contains(d.key), "{} missing", d.key);
    }
    assert!(html.contains("n/a") && html.contains("commit") && html.contains("wall time"));
}

#[test]
fn a_browser_shows_every_figure_of_the_report() {
    let browser = common::chromium();
    let s = paper();
    let html = std::fs::read_to_string(s.out().join("report.html")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    // a copy that marks, after loading, how many images decoded with a size
    let probe = html.replace(
        "</body>",
        "<script>window.addEventListener('load',()=>{const i=[...document.images];\
         document.body.setAttribute('data-shown',i.filter(x=>x.complete&&x.naturalWidth>0).length+'/'+i.length);});\
         </script></body>",
    );
    let page = dir.path().join("probe.html");
    std::fs::write(&page, probe).unwrap();
    let out = common::headless(&browser, dir.path()).arg("--dump-dom").arg(&page).output().unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    let n = FIGURES.len();
    assert!(
        dom.contains(&format!("data-shown=\"{n}/{n}\"")),
        "not every figure decoded in Chromium: {}",
        dom.split("data-shown").nth(1).map_or("no mark", |s| &s[..12.min(s.len())])
    );
    // and a screenshot of the real report shows the figures' colours
    let shot = dir.path().join("report.png");
    let st = common::headless(&browser, dir.path())
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--window-size=1200,2600")
        .arg(s.out().join("report.html"))
        .output()
        .unwrap();
    assert!(shot.is_file(), "no screenshot: {}", String::from_utf8_lossy(&st.stderr));
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    let near = |p: &[u8], c: [u8; 3]| p.iter().zip(c).all(|(&a, b)| (i32::from(a) - i32::from(b)).abs() < 40);
    let count = |c: [u8; 3]| buf[..info.buffer_size()].chunks(px).filter(|p| near(p, c)).count();
    let (method, baseline) = (count([31, 92, 180]), count([222, 110, 20]));
    std::fs::copy(&shot, std::env::temp_dir().join("csifoc-report-screenshot.png")).ok();
    assert!(
        method > 2000 && baseline > 2000,
        "the screenshot shows no figure: {method} method, {baseline} baseline pixels"
    );
}
