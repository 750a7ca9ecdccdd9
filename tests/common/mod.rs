//! Helpers shared by the integration tests that load the built FMUs back with libloading,
//! as an importer would: locate and open the archive, bring an instance to StepComplete,
//! look at what the FMU logged, read and drive the plant's variables.
#![allow(dead_code)] // each test binary uses a different subset

use std::path::{Path, PathBuf};

use csifoc::fmi2::Status;
use csifoc::fmi2_import::{Fmu2Instance, LogLine};
use csifoc::master::Fmu;

/// File name of the plant FMU archive.
pub const PLANT_FMU: &str = "CsiPmsmPlant.fmu";

/// stopTime that [`ready`] passes to fmi2SetupExperiment.
pub const STOP_TIME: f64 = 10.0;

/// The real outputs of the plant, in modelDescription order.
pub const REAL_OUTPUTS: [&str; 13] =
    ["i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc", "theta_e", "speed", "torque", "i_d", "i_q", "v_dc"];

/// File name of the controller FMU archive.
pub const CONTROLLER_FMU: &str = "CsiFocController.fmu";

/// The folder of the FMU archives: `$CSIFOC_FMU_DIR`, taken as it is; else `fmu/` of the
/// cargo target directory (`$CARGO_TARGET_DIR`, else this checkout's `target/`).
pub fn fmu_dir() -> PathBuf {
    match std::env::var_os("CSIFOC_FMU_DIR") {
        Some(d) => PathBuf::from(d),
        None => std::env::var_os("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target"))
            .join("fmu"),
    }
}

/// What the FMU binaries are built from: the FMU crates and the crates they depend on
/// (`cargo tree -e normal -p csi-pmsm-plant-fmu`), and the archive's template.
const FMU_SOURCES: [&str; 7] =
    ["fmus", "src/fmi2", "src/models", "src/plant", "src/controller", "src/math", "fmu-template"];

/// The newest file of [`FMU_SOURCES`] and its modification time.
fn newest_fmu_source() -> Option<(std::time::SystemTime, PathBuf)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut newest: Option<(std::time::SystemTime, PathBuf)> = None;
    let mut stack: Vec<PathBuf> = FMU_SOURCES.iter().map(|p| root.join(p)).collect();
    while let Some(p) = stack.pop() {
        let Ok(meta) = std::fs::metadata(&p) else { continue };
        if meta.is_dir() {
            stack.extend(std::fs::read_dir(&p).into_iter().flatten().flatten().map(|e| e.path()));
        } else if let Ok(m) = meta.modified()
            && newest.as_ref().is_none_or(|(t, _)| m > *t)
        {
            newest = Some((m, p));
        }
    }
    newest
}

/// Where an FMU archive is: `<fmu_dir()>/<file>` ([`fmu_dir`]). Panics when it is missing
/// or, in the default folder, older than a source it is built from (the message says what
/// to run).
pub fn fmu_path(file: &str) -> PathBuf {
    let path = fmu_dir().join(file);
    assert!(
        path.is_file(),
        "{file} not found: run `cargo run --release -- build` first (looked for {})",
        path.display()
    );
    if std::env::var_os("CSIFOC_FMU_DIR").is_none() {
        let built = std::fs::metadata(&path).and_then(|m| m.modified()).ok();
        if let (Some(built), Some((newest, source))) = (built, newest_fmu_source()) {
            assert!(
                built >= newest,
                "{} is older than {}, a source it is built from: run `cargo run --release -- build` (or set \
                 CSIFOC_FMU_DIR to test the FMUs of a folder as they are)",
                path.display(),
                source.display()
            );
        }
    }
    path
}

/// Where the plant FMU is (see [`fmu_path`]).
pub fn plant_fmu_path() -> PathBuf {
    fmu_path(PLANT_FMU)
}

/// Unpack and load an FMU (every call gets its own directory).
pub fn open(file: &str) -> Fmu {
    let path = fmu_path(file);
    Fmu::open(&path).unwrap_or_else(|e| panic!("cannot open {}: {e}", path.display()))
}

/// Unpack and load the plant FMU (once per test: every call gets its own directory).
pub fn open_plant() -> Fmu {
    open(PLANT_FMU)
}

/// Whether the tests echo every FMU log line to stderr (`CSIFOC_ECHO_LOG=1`).
pub fn echo_log() -> bool {
    std::env::var_os("CSIFOC_ECHO_LOG").is_some()
}

/// fmi2Instantiate with the FMU's GUID and resource URI, loggingOn = false.
pub fn instantiate(fmu: &Fmu, name: &str) -> Fmu2Instance {
    fmu.instantiate(name, false, echo_log()).unwrap_or_else(|e| panic!("{e}"))
}

/// Assert a call returned fmi2OK, showing the FMU's log otherwise.
pub fn assert_ok(inst: &Fmu2Instance, status: Status, what: &str) {
    assert_eq!(status, Status::Ok, "{what} returned {status:?}; the FMU logged:\n{}", inst.log().text());
}

/// Instantiate + fmi2SetupExperiment(start 0, stop [`STOP_TIME`]) + initialization: an
/// instance in StepComplete at t = 0 with the default parameters.
pub fn ready(fmu: &Fmu) -> Fmu2Instance {
    ready_named(fmu, "plant")
}

/// [`ready`] with an instance name.
pub fn ready_named(fmu: &Fmu, name: &str) -> Fmu2Instance {
    let mut s = instantiate(fmu, name);
    initialize(&mut s);
    s
}

/// [`ready_named`] with real parameters set (by name) before initialization.
pub fn ready_with(fmu: &Fmu, name: &str, params: &[(&str, f64)]) -> Fmu2Instance {
    let mut s = instantiate(fmu, name);
    for (p, v) in params {
        let vr = fmu.variable(p).unwrap_or_else(|e| panic!("{e}")).vr;
        let st = s.set_real(&[vr], &[*v]);
        assert_ok(&s, st, &format!("fmi2SetReal({p} = {v})"));
    }
    initialize(&mut s);
    s
}

/// fmi2SetupExperiment(start 0, stop [`STOP_TIME`]), Enter- and ExitInitializationMode.
pub fn initialize(s: &mut Fmu2Instance) {
    let st = s.setup_experiment(None, 0.0, Some(STOP_TIME));
    assert_ok(s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    assert_ok(s, st, "fmi2EnterInitializationMode");
    let st = s.exit_initialization_mode();
    assert_ok(s, st, "fmi2ExitInitializationMode");
}

/// Whether any line the FMU logged so far contains `text`.
pub fn log_contains(inst: &Fmu2Instance, text: &str) -> bool {
    inst.log().lines().iter().any(|l| l.message.contains(text))
}

/// Assert `status` is fmi2Error and that a line logged since the last [`take_log`] (or
/// `expect_error`) contains every one of `needles`; consumes those lines.
pub fn expect_error(inst: &Fmu2Instance, status: Status, needles: &[&str], what: &str) {
    let lines = inst.log().take();
    assert_eq!(status, Status::Error, "{what}: expected fmi2Error, got {status:?}; log:\n{}", render(&lines));
    assert!(
        lines.iter().any(|l| needles.iter().all(|n| l.message.contains(n))),
        "{what}: no log line contains all of {needles:?}; log:\n{}",
        render(&lines)
    );
}

/// Drop the lines logged so far and return them.
pub fn take_log(inst: &Fmu2Instance) -> Vec<LogLine> {
    inst.log().take()
}

/// Lines as text, for assertion messages.
pub fn render(lines: &[LogLine]) -> String {
    if lines.is_empty() {
        return "(nothing logged)".into();
    }
    lines.iter().map(|l| format!("  [{} status {}] {}", l.category, l.status, l.message)).collect::<Vec<_>>().join("\n")
}

/// Value reference by name.
pub fn vr(fmu: &Fmu, name: &str) -> u32 {
    fmu.vr(name).unwrap_or_else(|e| panic!("{e}"))
}

/// Value references of [`REAL_OUTPUTS`].
pub fn output_vrs(fmu: &Fmu) -> Vec<u32> {
    REAL_OUTPUTS.iter().map(|n| vr(fmu, n)).collect()
}

/// One real value.
pub fn get_real(inst: &mut Fmu2Instance, vr: u32) -> f64 {
    let mut v = [f64::NAN];
    let st = inst.get_real(&[vr], &mut v);
    assert_ok(inst, st, "fmi2GetReal");
    v[0]
}

/// One integer value.
pub fn get_integer(inst: &mut Fmu2Instance, vr: u32) -> i32 {
    let mut v = [i32::MIN];
    let st = inst.get_integer(&[vr], &mut v);
    assert_ok(inst, st, "fmi2GetInteger");
    v[0]
}

/// Several real values.
pub fn get_reals(inst: &mut Fmu2Instance, vrs: &[u32]) -> Vec<f64> {
    let mut v = vec![f64::NAN; vrs.len()];
    let st = inst.get_real(vrs, &mut v);
    assert_ok(inst, st, "fmi2GetReal");
    v
}

/// Set real values, asserting fmi2OK.
pub fn set_reals(inst: &mut Fmu2Instance, vrs: &[u32], values: &[f64]) {
    let st = inst.set_real(vrs, values);
    assert_ok(inst, st, "fmi2SetReal");
}

/// Value references of the plant's inputs.
#[derive(Clone, Copy, Debug)]
pub struct Inputs {
    /// m_a, m_b, m_c.
    pub m: [u32; 3],
    /// duty_dc.
    pub duty_dc: u32,
    /// load_torque.
    pub load_torque: u32,
}

impl Inputs {
    /// Look the inputs up in the modelDescription.
    pub fn of(fmu: &Fmu) -> Inputs {
        Inputs {
            m: [vr(fmu, "m_a"), vr(fmu, "m_b"), vr(fmu, "m_c")],
            duty_dc: vr(fmu, "duty_dc"),
            load_torque: vr(fmu, "load_torque"),
        }
    }

    /// Set the modulation vector and the duty.
    pub fn set(&self, inst: &mut Fmu2Instance, m: [f64; 3], duty: f64) {
        set_reals(inst, &[self.m[0], self.m[1], self.m[2], self.duty_dc], &[m[0], m[1], m[2], duty]);
    }
}

/// A balanced three-phase modulation vector of amplitude `amp` (|m_αβ| = amp with the
/// amplitude-invariant Clarke transform) at `f_e` Hz electrical, at time `t`.
pub fn rotating_m(t: f64, amp: f64, f_e: f64) -> [f64; 3] {
    use std::f64::consts::{PI, TAU};
    let a = TAU * f_e * t;
    [amp * a.cos(), amp * (a - 2.0 * PI / 3.0).cos(), amp * (a + 2.0 * PI / 3.0).cos()]
}

/// Step `n` times by `h` from `t`, calling `before(inst, t)` ahead of each step (to set
/// inputs) and `after(inst, t_new)` after it; returns the time reached. Asserts fmi2OK.
pub fn run(
    inst: &mut Fmu2Instance,
    mut t: f64,
    h: f64,
    n: usize,
    mut before: impl FnMut(&mut Fmu2Instance, f64),
    mut after: impl FnMut(&mut Fmu2Instance, f64),
) -> f64 {
    for _ in 0..n {
        before(inst, t);
        let st = inst.do_step(t, h);
        assert_ok(inst, st, &format!("fmi2DoStep(t = {t}, h = {h})"));
        t += h;
        after(inst, t);
    }
    t
}

/// Bit patterns of values, for bit-identical comparisons (NaN-safe, −0 ≠ +0).
pub fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// Genuine serialized state bytes are still accepted after refused ones: deserialize, set
/// and free the state, each fmi2OK.
pub fn genuine_state_bytes_still_work(s: &mut Fmu2Instance, bytes: &[u8]) {
    let good = s.deserialize_state(bytes).unwrap();
    let st = s.set_state(&good);
    assert_ok(s, st, "fmi2SetFMUstate");
    let st = s.free_state(good);
    assert_ok(s, st, "fmi2FreeFMUstate");
}

/// Headless Chromium (Debian's `chromium`, which tools/install-toolchains.sh installs), for
/// the tests that look at an HTML report as a browser shows it. Panics when there is none.
pub fn chromium() -> PathBuf {
    for c in ["chromium", "chromium-browser", "google-chrome"] {
        if let Ok(o) = std::process::Command::new("which").arg(c).output()
            && o.status.success()
        {
            return PathBuf::from(String::from_utf8_lossy(&o.stdout).trim());
        }
    }
    panic!(
        "headless Chromium is needed to check the report: `apt-get install chromium` (tools/install-toolchains.sh does)"
    );
}

/// `browser` headless, with its own profile in `profile` (no network, no GPU, no sandbox: as root).
pub fn headless(browser: &Path, profile: &Path) -> std::process::Command {
    let mut c = std::process::Command::new(browser);
    c.args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--virtual-time-budget=5000"])
        .args(["--disable-background-networking", "--disable-component-update", "--no-first-run"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .env("HOME", profile);
    c
}
