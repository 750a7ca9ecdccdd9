//! A stateful fuzzer of both FMUs through the C ABI: random call sequences checked against
//! an oracle built from the FMI 2.0 Co-Simulation state table (transcribed from the
//! standard, §4.2.4: [`STANDARD_TABLE`]), the calling-sequence rule of docs/robustness.md
//! and the FMUs' variable tables. See docs/fuzzing.md.
//!
//! Environment: `CSIFOC_FUZZ_SEED` (default [`DEFAULT_SEED`]), `CSIFOC_FUZZ_SEQUENCES`
//! (default [`DEFAULT_SEQUENCES`]), `CSIFOC_FUZZ_SECONDS` (run until that many seconds have
//! passed), `CSIFOC_FUZZ_ONLY` (replay one sequence index), `CSIFOC_FUZZ_TRACE=1` (print every
//! call before it is made, to find the call of a crash), `CSIFOC_FUZZ_CALL_LIMIT_MS` (hang
//! limit per call, default 2000), `CSIFOC_FUZZ_TOLERATE` (finding classes to count instead of
//! failing on, comma-separated), `CSIFOC_FUZZ_HEAVY=1` (legal steps up to the FMUs' own work
//! bound).

// A test of the FMUs through their C ABI: it calls the raw `fmi2*` functions (with bad
// arguments on purpose), which is `unsafe` by nature; each block says what it passes.
#![allow(unsafe_code)]

mod common;

use std::collections::BTreeMap;
use std::ffi::{c_char, c_int, c_void};
use std::fmt::Write as _;
use std::ptr;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use common::{CONTROLLER_FMU, PLANT_FMU, fmu_path};
use csifoc::fmi2::{Causality, VarDecl, VarType, Variability};
use csifoc::fmi2_import::{Fmu2Instance, Functions, status_name};
use csifoc::master::Fmu;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use sha2::{Digest, Sha256};

const DEFAULT_SEED: u64 = 0x00c5_1f0c_f022_2026;
const DEFAULT_SEQUENCES: u64 = 20_000;
/// `csifoc_fmi2::MAX_STEP_COST`: a step that would take more internal steps is discarded.
const MAX_STEP_COST: f64 = csifoc::fmi2::MAX_STEP_COST;
/// Legal steps the generator makes cost at most this many internal steps: the FMUs' own
/// bound ([`MAX_STEP_COST`]) admits calls of many seconds (see docs/fuzzing.md).
const GENERATED_COST: f64 = 2e4;

/// The cost bound of generated legal steps: [`GENERATED_COST`], or the FMUs' own bound
/// with `CSIFOC_FUZZ_HEAVY=1` (then the hang limit judges the work bound itself).
fn generated_cost() -> f64 {
    static HEAVY: OnceLock<bool> = OnceLock::new();
    if *HEAVY.get_or_init(|| std::env::var_os("CSIFOC_FUZZ_HEAVY").is_some()) { MAX_STEP_COST } else { GENERATED_COST }
}

/// Marks a forged parameter value in a state that has a model (see [`World::forge`]).
const PARAM_TAG: &str = "a parameter edited in a state with a model in";

const OK: u8 = 1;
const WARNING: u8 = 2;
const DISCARD: u8 = 4;
const ERROR: u8 = 8;
const ANY_STATUS: u8 = OK | WARNING | DISCARD | ERROR;

fn status_bit(s: c_int) -> u8 {
    match s {
        0 => OK,
        1 => WARNING,
        2 => DISCARD,
        3 => ERROR,
        _ => 0, // fmi2Fatal, fmi2Pending or garbage: never allowed
    }
}

fn allowed_text(a: u8) -> String {
    let names = [(OK, "OK"), (WARNING, "Warning"), (DISCARD, "Discard"), (ERROR, "Error")];
    names.iter().filter(|(b, _)| a & b != 0).map(|(_, n)| *n).collect::<Vec<_>>().join("|")
}

// ------------------------------------------------------------------ the state table

/// The phases an instance of these FMUs can be in, numbered as the FMU serializes them
/// (`csifoc_fmi2::Phase`, the first payload byte of a serialized state). They are the
/// standard's Co-Simulation states the FMUs enter; how they map onto the standard's is
/// [`Fsm::standard`], and docs/robustness.md states the rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fsm {
    Instantiated = 0,
    Init = 1,
    StepComplete = 2,
    Terminated = 3,
    Error = 4,
}

const FSM_ALL: [Fsm; 5] = [Fsm::Instantiated, Fsm::Init, Fsm::StepComplete, Fsm::Terminated, Fsm::Error];

/// The states of the FMI 2.0 Co-Simulation state machine, the columns of the standard's
/// table in its order (fatal, from which nothing may be called, left out).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(dead_code)] // the states these FMUs never enter are columns all the same
enum Standard {
    Instantiated = 0,
    InitializationMode = 1,
    StepComplete = 2,
    StepInProgress = 3,
    StepFailed = 4,
    StepCanceled = 5,
    Terminated = 6,
    Error = 7,
}

impl Fsm {
    /// The standard's state this phase is. The rule of docs/robustness.md: a step discarded
    /// by the work bound (fmi2Discard, nothing computed) leaves the FMU in stepComplete
    /// rather than stepFailed — legal because stepFailed allows a subset of stepComplete's
    /// calls ([`discard_staying_in_step_complete_only_allows_more`]); there are no
    /// asynchronous steps (no stepInProgress, stepCanceled); a refused call changes no
    /// state; a failed computation is the standard's error.
    fn standard(self) -> Standard {
        match self {
            Fsm::Instantiated => Standard::Instantiated,
            Fsm::Init => Standard::InitializationMode,
            Fsm::StepComplete => Standard::StepComplete,
            Fsm::Terminated => Standard::Terminated,
            Fsm::Error => Standard::Error,
        }
    }
}

const X: bool = true;
const O: bool = false;

/// FMI 2.0 (document version 2.0.4), §4.2.4 "State Machine of Calling Sequence from
/// Master to Slave": the table of which Co-Simulation function may be called in which state
/// (`X`), transcribed from the standard for this oracle — deliberately not derived from the
/// FMU's own table (`csifoc_fmi2`'s `Call::allowed`), so that a misreading of the standard
/// in the FMU shows as a finding. The footnotes restrict some cells to some variables
/// (fmi2Set*: in instantiated only variables with initial exact/approx, in initialization
/// mode also inputs, in stepComplete only tunable parameters and inputs; fmi2Get* in
/// initialization mode only outputs and the like, values in stepCanceled and error "for
/// debugging only"); the FMUs' variable tables decide those, and the oracle predicts them
/// from the tables (`World::set_values`).
#[rustfmt::skip]
const STANDARD_TABLE: [(&str, [bool; 8]); 34] = [
    //                                inst init cmpl prog fail canc term err
    ("fmi2GetTypesPlatform",         [X,   X,   X,   X,   X,   X,   X,   X]),
    ("fmi2GetVersion",               [X,   X,   X,   X,   X,   X,   X,   X]),
    ("fmi2SetDebugLogging",          [X,   X,   X,   X,   X,   X,   X,   X]),
    ("fmi2Instantiate",              [O,   O,   O,   O,   O,   O,   O,   O]), // from the start state only
    ("fmi2FreeInstance",             [X,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2SetupExperiment",          [X,   O,   O,   O,   O,   O,   O,   O]),
    ("fmi2EnterInitializationMode",  [X,   O,   O,   O,   O,   O,   O,   O]),
    ("fmi2ExitInitializationMode",   [O,   X,   O,   O,   O,   O,   O,   O]),
    ("fmi2Terminate",                [O,   O,   X,   O,   X,   O,   O,   O]),
    ("fmi2Reset",                    [X,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2GetReal",                  [O,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2GetInteger",               [O,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2GetBoolean",               [O,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2GetString",                [O,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2SetReal",                  [X,   X,   X,   O,   O,   O,   O,   O]),
    ("fmi2SetInteger",               [X,   X,   X,   O,   O,   O,   O,   O]),
    ("fmi2SetBoolean",               [X,   X,   X,   O,   O,   O,   O,   O]),
    ("fmi2SetString",                [X,   X,   X,   O,   O,   O,   O,   O]),
    ("fmi2GetFMUstate",              [X,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2SetFMUstate",              [X,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2FreeFMUstate",             [X,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2SerializedFMUstateSize",   [X,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2SerializeFMUstate",        [X,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2DeSerializeFMUstate",      [X,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2GetDirectionalDerivative", [O,   X,   X,   O,   X,   X,   X,   X]),
    ("fmi2SetRealInputDerivatives",  [X,   X,   X,   O,   O,   O,   O,   O]),
    ("fmi2GetRealOutputDerivatives", [O,   O,   X,   O,   X,   X,   X,   X]),
    ("fmi2DoStep",                   [O,   O,   X,   O,   O,   O,   O,   O]),
    ("fmi2CancelStep",               [O,   O,   O,   X,   O,   O,   O,   O]),
    ("fmi2GetStatus",                [O,   O,   X,   X,   X,   O,   X,   O]),
    ("fmi2GetRealStatus",            [O,   O,   X,   X,   X,   O,   X,   O]),
    ("fmi2GetIntegerStatus",         [O,   O,   X,   X,   X,   O,   X,   O]),
    ("fmi2GetBooleanStatus",         [O,   O,   X,   X,   X,   O,   X,   O]),
    ("fmi2GetStringStatus",          [O,   O,   X,   X,   X,   O,   X,   O]),
];

/// Whether the standard allows `function` in state `s` ([`STANDARD_TABLE`]).
fn allowed_by_standard(function: &str, s: Standard) -> bool {
    let row = STANDARD_TABLE.iter().find(|(f, _)| *f == function);
    row.unwrap_or_else(|| panic!("{function} is not in the table")).1[s as usize]
}

/// Function groups the generator calls, each by the function of the table it stands for.
#[derive(Clone, Copy, Debug)]
enum Group {
    DebugLogging,
    Setup,
    Enter,
    Exit,
    Terminate,
    Reset,
    Get,
    Set,
    State,
    DoStep,
    Cancel,
    Status,
}

impl Group {
    /// The functions of the group (their rows agree; checked by a test).
    fn functions(self) -> &'static [&'static str] {
        match self {
            Group::DebugLogging => &["fmi2SetDebugLogging"],
            Group::Setup => &["fmi2SetupExperiment"],
            Group::Enter => &["fmi2EnterInitializationMode"],
            Group::Exit => &["fmi2ExitInitializationMode"],
            Group::Terminate => &["fmi2Terminate"],
            Group::Reset => &["fmi2Reset"],
            Group::Get => &["fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString"],
            Group::Set => &["fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString"],
            Group::State => &[
                "fmi2GetFMUstate",
                "fmi2SetFMUstate",
                "fmi2FreeFMUstate",
                "fmi2SerializedFMUstateSize",
                "fmi2SerializeFMUstate",
                "fmi2DeSerializeFMUstate",
            ],
            Group::DoStep => &["fmi2DoStep"],
            Group::Cancel => &["fmi2CancelStep"],
            Group::Status => &[
                "fmi2GetStatus",
                "fmi2GetRealStatus",
                "fmi2GetIntegerStatus",
                "fmi2GetBooleanStatus",
                "fmi2GetStringStatus",
            ],
        }
    }
}

const GROUPS: [Group; 12] = [
    Group::DebugLogging,
    Group::Setup,
    Group::Enter,
    Group::Exit,
    Group::Terminate,
    Group::Reset,
    Group::Get,
    Group::Set,
    Group::State,
    Group::DoStep,
    Group::Cancel,
    Group::Status,
];

/// Whether a function of group `g` may be called in phase `s`: the standard's table.
fn legal(g: Group, s: Fsm) -> bool {
    allowed_by_standard(g.functions()[0], s.standard())
}

#[test]
fn the_oracle_table_is_the_standards_table_of_fmi2_4_2_4() {
    // each function once, in the standard's order of the API
    let mut names: Vec<&str> = STANDARD_TABLE.iter().map(|r| r.0).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), 34, "the 34 Co-Simulation functions, each once");
    // the functions of a group share their row, so one stands for all
    for g in GROUPS {
        let first = STANDARD_TABLE.iter().find(|r| r.0 == g.functions()[0]).unwrap().1;
        for f in g.functions() {
            assert_eq!(STANDARD_TABLE.iter().find(|r| r.0 == *f).unwrap().1, first, "{f} vs {g:?}");
        }
    }
    // cells the standard's text states outright (§4.2.4)
    use Standard as S;
    assert!(allowed_by_standard("fmi2DoStep", S::StepComplete));
    assert!(!allowed_by_standard("fmi2DoStep", S::StepFailed), "a failed step is not stepped again");
    assert!(allowed_by_standard("fmi2CancelStep", S::StepInProgress));
    assert!(allowed_by_standard("fmi2Reset", S::Error), "fmi2Error: reset or free the instance");
    assert!(allowed_by_standard("fmi2SetFMUstate", S::Error), "fmi2Error: restore a formerly stored state");
    assert!(!allowed_by_standard("fmi2Terminate", S::Error));
    assert!(!allowed_by_standard("fmi2GetReal", S::Instantiated), "nothing is computed before initialization");
}

#[test]
fn discard_staying_in_step_complete_only_allows_more() {
    // The FMU answers a discarded step (nothing computed) by staying in stepComplete instead
    // of entering stepFailed: every call the standard allows in stepFailed must be allowed
    // in stepComplete, so a master that follows the standard's stepFailed branch works.
    for (f, row) in STANDARD_TABLE {
        if row[Standard::StepFailed as usize] {
            assert!(row[Standard::StepComplete as usize], "{f} is allowed in stepFailed but not in stepComplete");
        }
    }
}

// ------------------------------------------------------------------ the FMUs

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Which {
    Plant = 0,
    Controller = 1,
}

struct Def {
    fmu: Fmu,
    table: &'static [VarDecl],
    by_type: [Vec<u32>; 3],
    inputs: Vec<u32>,
    /// Value reference of the parameter the step cost divides by (h_max, Ts).
    cost_vr: usize,
}

fn type_index(t: VarType) -> usize {
    match t {
        VarType::Real => 0,
        VarType::Integer => 1,
        VarType::Boolean => 2,
    }
}

impl Def {
    fn load(which: Which) -> Def {
        let (file, table, cost_var) = match which {
            Which::Plant => (PLANT_FMU, csifoc::models::plant::PlantVar::TABLE, "h_max"),
            Which::Controller => (CONTROLLER_FMU, csifoc::models::controller::ControllerVar::TABLE, "Ts"),
        };
        let path = fmu_path(file);
        let fmu = Fmu::open(&path).unwrap_or_else(|e| panic!("cannot open {}: {e}", path.display()));
        assert_eq!(
            fmu.md.variables.len(),
            table.len(),
            "{file}: the built FMU does not have the tree's variable table"
        );
        for v in &fmu.md.variables {
            assert_eq!(table[v.vr as usize].name, v.name, "{file}: value reference {} differs from the table", v.vr);
        }
        let mut by_type: [Vec<u32>; 3] = Default::default();
        for (i, d) in table.iter().enumerate() {
            by_type[type_index(d.ty)].push(i as u32);
        }
        let inputs = (0..table.len() as u32).filter(|&i| table[i as usize].causality == Causality::Input).collect();
        let cost_vr = fmu.vr(cost_var).unwrap_or_else(|e| panic!("{e}")) as usize;
        Def { fmu, table, by_type, inputs, cost_vr }
    }

    fn f(&self) -> &Functions {
        self.fmu.library().functions()
    }
}

fn settable(d: &VarDecl) -> bool {
    matches!(d.causality, Causality::Parameter | Causality::Input)
}

fn in_range(d: &VarDecl, v: f64) -> bool {
    d.min.is_none_or(|m| v >= m) && d.max.is_none_or(|m| v <= m)
}

fn fits_type(d: &VarDecl, v: f64) -> bool {
    match d.ty {
        VarType::Real => true,
        VarType::Integer => v.fract() == 0.0 && v >= f64::from(i32::MIN) && v <= f64::from(i32::MAX),
        VarType::Boolean => v == 0.0 || v == 1.0,
    }
}

// ------------------------------------------------------------------ what the oracle knows

/// The oracle's picture of an instance or of an FMU state.
#[derive(Clone, Debug)]
struct Meta {
    fsm: Fsm,
    has_model: bool,
    time: f64,
    start: f64,
    stop: Option<f64>,
    /// Every settable variable's value by value reference (computed ones: NaN, unknown).
    values: Vec<f64>,
    /// False after a forged state was accepted whose content the oracle cannot follow
    /// (until fmi2Reset or fmi2SetFMUstate of a known state).
    certain: bool,
}

impl Meta {
    fn fresh(table: &[VarDecl]) -> Meta {
        Meta {
            fsm: Fsm::Instantiated,
            has_model: false,
            time: 0.0,
            start: 0.0,
            stop: None,
            values: table.iter().map(|d| if settable(d) { d.start.unwrap_or(f64::NAN) } else { f64::NAN }).collect(),
            certain: true,
        }
    }
}

struct Inst {
    id: usize,
    which: Which,
    instance: Fmu2Instance,
    m: Meta,
    /// Whether logStatusError is on (then every fmi2Error must log a reason).
    err_log: bool,
}

struct Held {
    handle: usize,
    /// The component that made it: fmi2FreeInstance of that component frees it too.
    owner: usize,
    which: Which,
    meta: Meta,
    /// All variables when the state was taken (when fmi2Get* was legal then).
    vars: Option<Vec<u64>>,
}

struct Blob {
    which: Which,
    bytes: Vec<u8>,
    meta: Meta,
}

#[derive(Default)]
struct Stats {
    sequences: u64,
    calls: u64,
    statuses: [u64; 4],
    by_state: [u64; 5],
    max_call: Duration,
    max_call_what: String,
    step_errors: u64,
    forged_accepted: u64,
    replays: u64,
    resets_checked: u64,
    notes: Vec<(String, String)>,
    note_counts: BTreeMap<String, u64>,
}

struct Opts {
    live_trace: bool,
    limit: Duration,
    tolerate: Vec<String>,
}

// ------------------------------------------------------------------ random values

fn pick<T: Copy>(rng: &mut StdRng, xs: &[T]) -> T {
    xs[rng.random_range(0..xs.len())]
}

fn sign(rng: &mut StdRng) -> f64 {
    if rng.random_bool(0.5) { 1.0 } else { -1.0 }
}

/// A valid value for a settable variable (finite, in range, of its type).
fn valid_value(rng: &mut StdRng, d: &VarDecl) -> f64 {
    let start = d.start.unwrap_or(0.0);
    if rng.random_bool(0.4) {
        return start;
    }
    let s = 2.0 * start.abs() + 10.0;
    let lo = d.min.unwrap_or(f64::MIN).max(start - s);
    let hi = d.max.unwrap_or(f64::MAX).min(start + s);
    match d.ty {
        VarType::Real => lo + (hi - lo) * rng.random::<f64>(),
        VarType::Integer => (lo.ceil() + ((hi.floor() - lo.ceil()) * rng.random::<f64>()).round()).clamp(lo, hi),
        VarType::Boolean => f64::from(u8::from(rng.random_bool(0.5))),
    }
}

/// A Real value that is often degenerate: NaN, ±Inf, subnormal, ±MAX, just outside the range.
fn wild_real(rng: &mut StdRng, d: Option<&VarDecl>) -> f64 {
    let min = d.and_then(|d| d.min).unwrap_or(-1.0);
    let max = d.and_then(|d| d.max).unwrap_or(1.0);
    match rng.random_range(0..20) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => sign(rng) * 5e-324,
        4 => sign(rng) * f64::MIN_POSITIVE,
        5 => sign(rng) * f64::MAX,
        6 => sign(rng) * 1e300,
        7 => sign(rng) * 1e-300,
        8 => -0.0,
        9 => 0.0,
        10 => min,
        11 => max,
        12 => min.next_down(),
        13 => max.next_up(),
        14 => sign(rng) * 10f64.powi(rng.random_range(-20..20)),
        15 => f64::from_bits(rng.random::<u64>()),
        _ => match d {
            Some(d) => valid_value(rng, d),
            None => rng.random::<f64>(),
        },
    }
}

fn wild_int(rng: &mut StdRng, d: &VarDecl) -> i32 {
    let min = d.min.unwrap_or(0.0) as i32;
    let max = d.max.unwrap_or(1.0) as i32;
    match rng.random_range(0..12) {
        0 => i32::MIN,
        1 => i32::MAX,
        2 => 0,
        3 => -1,
        4 => 1,
        5 => min.saturating_sub(1),
        6 => max.saturating_add(1),
        7 => min,
        8 => max,
        9 => rng.random::<i32>(),
        10 => 2,
        _ => valid_value(rng, d) as i32,
    }
}

fn wild_bool(rng: &mut StdRng) -> i32 {
    pick(rng, &[0, 1, 1, 0, 2, -1, i32::MIN, i32::MAX])
}

/// A communication step size: mostly sensible, often degenerate.
fn wild_h(rng: &mut StdRng) -> f64 {
    match rng.random_range(0..100) {
        0..=44 => 1e-4,
        45..=59 => 10f64.powf(rng.random_range(-6.0..-3.0)),
        60..=66 => 10f64.powf(rng.random_range(-3.0..-1.5)),
        67..=71 => 10f64.powf(rng.random_range(-12.0..-7.0)),
        72 => 0.0,
        73 => -0.0,
        74 => -1e-4,
        75 => f64::NAN,
        76 => f64::INFINITY,
        77 => f64::NEG_INFINITY,
        78 => 5e-324,
        79 => f64::MIN_POSITIVE,
        80 => 1e-300,
        81 => f64::MAX,
        82 => 1e300,
        83 => 1e9,
        84..=86 => 10f64.powf(rng.random_range(3.0..300.0)),
        87 => -f64::MAX,
        88 => f64::from_bits(rng.random::<u64>()),
        89 | 90 => 10f64.powf(rng.random_range(0.0..3.0)), // near the FMUs' work bound
        _ => 1e-4 * f64::from(rng.random_range(1..20)),
    }
}

/// Per-sequence seed: any sequence can be replayed alone from (seed, index).
fn sequence_seed(seed: u64, index: u64) -> u64 {
    let mut x = seed ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Recompute the SHA-256 after editing serialized state bytes (layout of src/fmi2/state.rs).
fn reseal(bytes: &mut Vec<u8>) {
    let body = bytes.len() - 32;
    let digest = Sha256::digest(&bytes[..body]);
    bytes.truncate(body);
    bytes.extend_from_slice(&digest);
}

/// Offset of the postcard payload in serialized state bytes: magic, version, GUID length,
/// GUID, payload length.
fn payload_at(bytes: &[u8]) -> usize {
    let guid_len = u16::from_le_bytes([bytes[12], bytes[13]]) as usize;
    8 + 4 + 2 + guid_len + 8
}

type Observation = (Option<Vec<u64>>, Vec<u8>);

// ------------------------------------------------------------------ one sequence

struct World<'a> {
    defs: &'a [Def; 2],
    opts: &'a Opts,
    insts: Vec<Inst>,
    held: Vec<Held>,
    blobs: Vec<Blob>,
    stale_states: Vec<(Which, usize)>,
    stale_comps: Vec<(Which, usize)>,
    rng: StdRng,
    trace: Vec<String>,
    seed: u64,
    index: u64,
    stats: &'a mut Stats,
    next_id: usize,
}

impl<'a> World<'a> {
    fn new(defs: &'a [Def; 2], opts: &'a Opts, seed: u64, index: u64, stats: &'a mut Stats) -> Self {
        World {
            defs,
            opts,
            insts: Vec::new(),
            held: Vec::new(),
            blobs: Vec::new(),
            stale_states: Vec::new(),
            stale_comps: Vec::new(),
            rng: StdRng::seed_from_u64(sequence_seed(seed, index)),
            trace: Vec::new(),
            seed,
            index,
            stats,
            next_id: 0,
        }
    }

    #[track_caller]
    fn fail(&self, msg: &str) -> ! {
        let mut text = String::new();
        let _ = writeln!(text, "FMI fuzzer: oracle violation: {msg}");
        let _ = writeln!(
            text,
            "replay: CSIFOC_FUZZ_SEED={} CSIFOC_FUZZ_ONLY={} cargo test --release --test fmi_fuzz -- --nocapture",
            self.seed, self.index
        );
        let _ = writeln!(text, "call sequence ({} calls):", self.trace.len());
        for (i, l) in self.trace.iter().enumerate() {
            let _ = writeln!(text, "  {i:5} {l}");
        }
        panic!("{text}");
    }

    /// A finding: an oracle violation, unless its class is listed in `CSIFOC_FUZZ_TOLERATE`
    /// (then it is counted, so a long run goes on past findings already reported).
    #[track_caller]
    fn finding(&mut self, class: &str, msg: String) {
        if self.opts.tolerate.iter().any(|t| t == class) {
            self.note(class, msg);
        } else {
            self.fail(&format!("[finding {class}] {msg}"));
        }
    }

    fn note(&mut self, kind: &str, msg: String) {
        let n = self.stats.note_counts.entry(kind.to_string()).or_default();
        *n += 1;
        if *n <= 3 {
            let at = format!("seed {} sequence {} call {}", self.seed, self.index, self.trace.len());
            self.stats.notes.push((kind.to_string(), format!("{msg} ({at})")));
        }
    }

    fn def(&self, w: Which) -> &'a Def {
        &self.defs[w as usize]
    }

    /// Run one FMI call: traced, timed against the hang limit.
    fn timed<R>(&mut self, what: String, f: impl FnOnce(&mut Self) -> R) -> R {
        if self.opts.live_trace {
            eprintln!("[fuzz {}:{}] {what}", self.index, self.trace.len());
        }
        self.trace.push(what);
        let t0 = Instant::now();
        let r = f(self);
        let dt = t0.elapsed();
        self.stats.calls += 1;
        if dt > self.stats.max_call {
            self.stats.max_call = dt;
            self.stats.max_call_what = self.trace.last().cloned().unwrap_or_default();
        }
        if dt > self.opts.limit {
            let limit = self.opts.limit;
            self.finding("slow-call", format!("the last call took {dt:?}, more than the hang limit {limit:?}"));
        }
        r
    }

    /// Check a status returned by instance `k` (or by no instance, `k = None`): one the
    /// state table allows, log lines with valid statuses, a logged reason for fmi2Error.
    #[track_caller]
    fn check(&mut self, k: Option<usize>, got: c_int, allowed: u8, what: &str) {
        if let Some(l) = self.trace.last_mut() {
            let _ = write!(l, " -> {}", status_name(got));
        }
        if let Some(b) = [0usize, 1, 2, 3].get(got as usize) {
            self.stats.statuses[*b] += 1;
        }
        if let Some(k) = k {
            self.stats.by_state[self.insts[k].m.fsm as usize] += 1;
        }
        let allowed = match k {
            Some(k) if !self.insts[k].m.certain => ANY_STATUS,
            _ => allowed,
        };
        if status_bit(got) & allowed == 0 {
            let state = k.map(|k| format!(" in state {:?}", self.insts[k].m.fsm)).unwrap_or_default();
            let log = k.map(|k| common::render(&self.insts[k].instance.log().lines())).unwrap_or_default();
            self.fail(&format!(
                "{what}{state} returned fmi2{} but the state table allows {}; the FMU logged:\n{log}",
                status_name(got),
                allowed_text(allowed)
            ));
        }
        if let Some(k) = k {
            let lines = self.insts[k].instance.log().take();
            if let Some(bad) = lines.iter().find(|l| !(0..=4).contains(&l.status)) {
                self.fail(&format!("{what}: a log line with status {}: {}", bad.status, bad.message));
            }
            if got == 3 && self.insts[k].err_log && !lines.iter().any(|l| l.status == 3) {
                self.fail(&format!("{what} returned fmi2Error without logging a reason (logStatusError is on)"));
            }
        }
    }

    // -------------------------------------------------------------- instances

    fn add_instance(&mut self, w: Which) -> usize {
        let id = self.next_id;
        self.next_id += 1;
        let name = format!("{}{id}", if w == Which::Plant { "p" } else { "c" });
        let def = self.def(w);
        let logging = self.rng.random_bool(0.1);
        let instance = self.timed(format!("#{id} fmi2Instantiate({name}, loggingOn={logging})"), |_| {
            def.fmu.instantiate(&name, logging, false)
        });
        let instance = instance.unwrap_or_else(|e| self.fail(&format!("fmi2Instantiate failed: {e}")));
        self.insts.push(Inst { id, which: w, instance, m: Meta::fresh(def.table), err_log: true });
        self.insts.len() - 1
    }

    fn comp(&self, k: usize) -> *mut c_void {
        self.insts[k].instance.component()
    }

    fn tag(&self, k: usize) -> String {
        format!("#{}", self.insts[k].id)
    }

    // -------------------------------------------------------------- observation

    /// All variables (as bits) when fmi2Get* is legal; checks the settable ones against the
    /// oracle and the computed ones for finiteness outside the Error state.
    fn read_vars(&mut self, k: usize) -> Option<Vec<u64>> {
        let m = self.insts[k].m.clone();
        if !legal(Group::Get, m.fsm) {
            return None;
        }
        let def = self.def(self.insts[k].which);
        let mut out = vec![0u64; def.table.len()];
        let tag = self.tag(k);
        for ti in 0..3 {
            let vrs = &def.by_type[ti];
            if vrs.is_empty() {
                continue;
            }
            let mut vals = vec![0f64; vrs.len()];
            let st = match ti {
                0 => self.timed(format!("{tag} fmi2GetReal(all {} Reals)", vrs.len()), |me| {
                    me.insts[k].instance.get_real(vrs, &mut vals) as c_int
                }),
                1 => {
                    let mut iv = vec![0i32; vrs.len()];
                    let st = self.timed(format!("{tag} fmi2GetInteger(all)"), |me| {
                        me.insts[k].instance.get_integer(vrs, &mut iv) as c_int
                    });
                    vals = iv.iter().map(|&x| f64::from(x)).collect();
                    st
                }
                _ => {
                    let mut bv = vec![false; vrs.len()];
                    let st = self.timed(format!("{tag} fmi2GetBoolean(all)"), |me| {
                        me.insts[k].instance.get_boolean(vrs, &mut bv) as c_int
                    });
                    vals = bv.iter().map(|&b| f64::from(u8::from(b))).collect();
                    st
                }
            };
            // in initialization mode the outputs are computed from the parameters, which may
            // not fit together yet (fmi2ExitInitializationMode would refuse them)
            let allowed = if m.fsm == Fsm::Init { OK | ERROR } else { OK };
            self.check(Some(k), st, allowed, "fmi2Get* of all variables");
            if st != 0 {
                return None;
            }
            for (j, &vr) in vrs.iter().enumerate() {
                let d = &def.table[vr as usize];
                let v = vals[j];
                out[vr as usize] = if ti == 0 { v.to_bits() } else { v as i64 as u64 };
                if !m.certain {
                    continue;
                }
                if settable(d) {
                    let want = m.values[vr as usize];
                    let same = if ti == 0 { v.to_bits() == want.to_bits() } else { v == want };
                    if !same {
                        self.fail(&format!("`{}` reads {v:e} but the last accepted value was {want:e}", d.name));
                    }
                } else if m.fsm != Fsm::Error && !v.is_finite() {
                    self.fail(&format!("`{}` = {v} is not finite in state {:?}", d.name, m.fsm));
                }
            }
        }
        Some(out)
    }

    /// The serialized bytes of the instance's present state (GetFMUstate, size, serialize, free).
    fn state_bytes(&mut self, k: usize) -> Vec<u8> {
        let f = self.def(self.insts[k].which).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let mut s: *mut c_void = ptr::null_mut();
        // SAFETY: a live component and a writable NULL slot.
        let st = self.timed(format!("{tag} fmi2GetFMUstate(new) [probe]"), |_| unsafe { f.get_fmu_state(c, &mut s) });
        self.check(Some(k), st, OK, "fmi2GetFMUstate [probe]");
        let bytes = self.serialize_handle(k, s as usize, "[probe]");
        // SAFETY: the state was just made by this instance and is freed once.
        let st = self.timed(format!("{tag} fmi2FreeFMUstate [probe]"), |_| unsafe { f.free_fmu_state(c, &mut s) });
        self.check(Some(k), st, OK, "fmi2FreeFMUstate [probe]");
        bytes
    }

    fn serialize_handle(&mut self, k: usize, h: usize, why: &str) -> Vec<u8> {
        let f = self.def(self.insts[k].which).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let mut size = 0usize;
        // SAFETY: a live component; `h` is a live state of this FMU; `size` is writable.
        let st = self.timed(format!("{tag} fmi2SerializedFMUstateSize({h:#x}) {why}"), |_| unsafe {
            f.serialized_fmu_state_size(c, h as *mut c_void, &mut size)
        });
        self.check(Some(k), st, OK, "fmi2SerializedFMUstateSize");
        let mut buf = vec![0u8; size];
        // SAFETY: `buf` holds `size` bytes.
        let st = self.timed(format!("{tag} fmi2SerializeFMUstate({h:#x}, {size}) {why}"), |_| unsafe {
            f.serialize_fmu_state(c, h as *mut c_void, buf.as_mut_ptr() as *mut c_char, size)
        });
        self.check(Some(k), st, OK, "fmi2SerializeFMUstate");
        buf
    }

    /// What a refused call must not change: all variables (when readable) and the state bytes.
    fn observe(&mut self, k: usize) -> Observation {
        let vars = self.read_vars(k);
        (vars, self.state_bytes(k))
    }

    fn unchanged(&mut self, k: usize, before: &Observation, vars_only: bool, what: &str) {
        let after = self.observe(k);
        if before.0 != after.0 {
            self.fail(&format!("{what} was refused but changed the values of the variables"));
        }
        if !vars_only && before.1 != after.1 {
            self.fail(&format!("{what} was refused but changed the instance's state (serialized bytes differ)"));
        }
    }

    fn maybe_observe(&mut self, k: usize, p: f64) -> Option<Observation> {
        if self.insts[k].m.certain && self.rng.random_bool(p) { Some(self.observe(k)) } else { None }
    }

    /// Every computed variable is finite (after an OK step).
    fn outputs_finite(&mut self, k: usize, what: &str) {
        let def = self.def(self.insts[k].which);
        let Some(vars) = self.read_vars(k) else { return };
        for (i, d) in def.table.iter().enumerate() {
            let v = if d.ty == VarType::Real { f64::from_bits(vars[i]) } else { 0.0 };
            if !settable(d) && !v.is_finite() {
                self.fail(&format!("after {what}: output `{}` = {v} is not finite", d.name));
            }
        }
    }

    // -------------------------------------------------------------- life cycle calls

    fn setup(&mut self, k: usize, valid: bool) {
        let m = self.insts[k].m.clone();
        let (tol, start, stop) = if valid {
            let start = pick(&mut self.rng, &[0.0, 0.0, 0.0, 1.5, 1e6, 1.7e9]);
            let stop = if self.rng.random_bool(0.5) { None } else { Some(start + pick(&mut self.rng, &[10.0, 1e-3])) };
            (None, start, stop)
        } else {
            let tol = self.rng.random_bool(0.5).then(|| wild_real(&mut self.rng, None));
            let start = wild_real(&mut self.rng, None);
            let stop = self.rng.random_bool(0.6).then(|| {
                if self.rng.random_bool(0.5) { start + wild_h(&mut self.rng) } else { wild_real(&mut self.rng, None) }
            });
            (tol, start, stop)
        };
        let tag = self.tag(k);
        let st = self.timed(format!("{tag} fmi2SetupExperiment(tol={tol:?}, start={start:e}, stop={stop:?})"), |me| {
            me.insts[k].instance.setup_experiment(tol, start, stop) as c_int
        });
        let ok = legal(Group::Setup, m.fsm) && start.is_finite() && stop.is_none_or(|s| s.is_finite() && s >= start);
        self.check(Some(k), st, if ok { OK } else { ERROR }, "fmi2SetupExperiment");
        if st == 0 && m.certain {
            let m = &mut self.insts[k].m;
            (m.start, m.time, m.stop) = (start, start, stop);
        }
    }

    fn enter(&mut self, k: usize) {
        let fsm = self.insts[k].m.fsm;
        let tag = self.tag(k);
        let st = self.timed(format!("{tag} fmi2EnterInitializationMode"), |me| {
            me.insts[k].instance.enter_initialization_mode() as c_int
        });
        self.check(Some(k), st, if legal(Group::Enter, fsm) { OK } else { ERROR }, "fmi2EnterInitializationMode");
        if st == 0 {
            self.insts[k].m.fsm = Fsm::Init;
        }
    }

    fn exit(&mut self, k: usize) {
        let fsm = self.insts[k].m.fsm;
        let tag = self.tag(k);
        let st = self.timed(format!("{tag} fmi2ExitInitializationMode"), |me| {
            me.insts[k].instance.exit_initialization_mode() as c_int
        });
        let ok = legal(Group::Exit, fsm);
        self.check(Some(k), st, if ok { OK | WARNING | ERROR } else { ERROR }, "fmi2ExitInitializationMode");
        let m = &mut self.insts[k].m;
        if ok && st <= 1 {
            (m.fsm, m.has_model, m.time) = (Fsm::StepComplete, true, m.start);
        } else if ok && st == 3 {
            m.fsm = Fsm::Error; // the parameters do not fit together: an error of the computation
        }
    }

    fn terminate(&mut self, k: usize) {
        let fsm = self.insts[k].m.fsm;
        let tag = self.tag(k);
        let st = self.timed(format!("{tag} fmi2Terminate"), |me| me.insts[k].instance.terminate() as c_int);
        self.check(Some(k), st, if legal(Group::Terminate, fsm) { OK } else { ERROR }, "fmi2Terminate");
        if st == 0 {
            self.insts[k].m.fsm = Fsm::Terminated;
        }
    }

    fn reset(&mut self, k: usize) {
        let fsm = self.insts[k].m.fsm;
        let tag = self.tag(k);
        let st = self.timed(format!("{tag} fmi2Reset"), |me| me.insts[k].instance.reset() as c_int);
        self.check(Some(k), st, if legal(Group::Reset, fsm) { OK } else { ERROR }, "fmi2Reset");
        let table = self.def(self.insts[k].which).table;
        self.insts[k].m = Meta::fresh(table);
    }

    fn debug_logging(&mut self, k: usize) {
        const CATS: [&str; 6] = ["logEvents", "logStatusWarning", "logStatusError", "logCalls", "logAll", ""];
        let on = self.rng.random_bool(0.5);
        let n = self.rng.random_range(0..4);
        let upto = if self.rng.random_bool(0.8) { 4 } else { 6 };
        let cats: Vec<&str> = (0..n).map(|_| pick(&mut self.rng, &CATS[..upto])).collect();
        let tag = self.tag(k);
        if self.rng.random_bool(0.05) {
            let f = self.def(self.insts[k].which).f();
            let c = self.comp(k);
            let n = pick(&mut self.rng, &[2usize, 1 << 40]);
            // SAFETY: bad arguments on purpose: NULL categories with n > 0 (must not be read).
            let st = self.timed(format!("{tag} fmi2SetDebugLogging(categories=NULL, n={n})"), |_| unsafe {
                f.set_debug_logging(c, 1, n, ptr::null())
            });
            self.check(Some(k), st, ERROR, "fmi2SetDebugLogging(NULL, n > 0)");
            return;
        }
        let st = self.timed(format!("{tag} fmi2SetDebugLogging(on={on}, {cats:?})"), |me| {
            me.insts[k].instance.set_debug_logging(on, &cats) as c_int
        });
        let known = cats.iter().all(|c| CATS[..4].contains(c));
        let ok = known && legal(Group::DebugLogging, self.insts[k].m.fsm);
        self.check(Some(k), st, if ok { OK } else { ERROR }, "fmi2SetDebugLogging");
        if st == 0 && (cats.is_empty() || cats.contains(&"logStatusError")) {
            self.insts[k].err_log = on;
        }
    }

    // -------------------------------------------------------------- values

    /// Value references for a call of type `ty`: mostly of that type, sometimes of another
    /// type or unknown.
    fn random_vrs(&mut self, k: usize, ty: usize) -> Vec<u32> {
        let def = self.def(self.insts[k].which);
        let n = pick(&mut self.rng, &[0usize, 1, 1, 1, 2, 3, 5, 8]);
        let len = def.table.len() as u32;
        (0..n)
            .map(|_| match self.rng.random_range(0..20) {
                0 => pick(&mut self.rng, &[len, len + 1, 1000, u32::MAX, u32::MAX - 1]),
                1 => self.rng.random_range(0..len),
                2..=6 if ty == 0 => pick(&mut self.rng, &def.inputs),
                _ => pick(&mut self.rng, &def.by_type[ty]),
            })
            .collect()
    }

    fn get(&mut self, k: usize) {
        let ty = self.rng.random_range(0..3);
        let vrs = self.random_vrs(k, ty);
        let def = self.def(self.insts[k].which);
        let m = self.insts[k].m.clone();
        let tag = self.tag(k);
        let names = ["fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean"];
        let raw = self.rng.random_bool(0.05);
        let st = if raw {
            let f = def.f();
            let c = self.comp(k);
            let n = pick(&mut self.rng, &[1usize, 3, 1 << 40, usize::MAX]);
            let one = [0u32];
            let mut out = [0f64; 1];
            let null = self.rng.random_bool(0.5) || n < 1000;
            // SAFETY: bad arguments on purpose: NULL arrays with nvr > 0, or a huge nvr with
            // one-element arrays; the FMU must refuse them before reading or writing.
            self.timed(format!("{tag} fmi2GetReal(NULL arrays? {null}, nvr={n})"), |_| {
                let (vr, v) = if null { (ptr::null(), ptr::null_mut()) } else { (one.as_ptr(), out.as_mut_ptr()) };
                // SAFETY: as said above.
                unsafe { f.get_real(c, vr, n, v) }
            })
        } else {
            let mut vals = vec![0f64; vrs.len()];
            let mut iv = vec![0i32; vrs.len()];
            let mut bv = vec![false; vrs.len()];
            let st = self.timed(format!("{tag} {}(vr={vrs:?})", names[ty]), |me| match ty {
                0 => me.insts[k].instance.get_real(&vrs, &mut vals) as c_int,
                1 => me.insts[k].instance.get_integer(&vrs, &mut iv) as c_int,
                _ => me.insts[k].instance.get_boolean(&vrs, &mut bv) as c_int,
            });
            if st == 0 && m.certain {
                for (j, &vr) in vrs.iter().enumerate() {
                    let d = &def.table[vr as usize];
                    let v = [vals[j], f64::from(iv[j]), f64::from(u8::from(bv[j]))][ty];
                    let want = m.values[vr as usize];
                    if settable(d) && !(if ty == 0 { v.to_bits() == want.to_bits() } else { v == want }) {
                        self.fail(&format!("`{}` reads {v:e} but the last accepted value was {want:e}", d.name));
                    }
                }
            }
            st
        };
        let expected = if !legal(Group::Get, m.fsm) || raw {
            ERROR
        } else {
            let known = vrs.iter().all(|&v| def.table.get(v as usize).is_some_and(|d| type_index(d.ty) == ty));
            if !known {
                ERROR
            } else if m.fsm == Fsm::Init && vrs.iter().any(|&v| !settable(&def.table[v as usize])) {
                OK | ERROR
            } else {
                OK
            }
        };
        self.check(Some(k), st, expected, names[ty]);
    }

    fn set(&mut self, k: usize) {
        let ty = self.rng.random_range(0..3);
        let vrs = self.random_vrs(k, ty);
        let def = self.def(self.insts[k].which);
        let valid = self.rng.random_bool(0.4);
        let values: Vec<f64> = vrs
            .iter()
            .map(|&vr| {
                let d = def.table.get(vr as usize);
                match (ty, d) {
                    (_, Some(d)) if valid && settable(d) && type_index(d.ty) == ty => valid_value(&mut self.rng, d),
                    (0, d) => wild_real(&mut self.rng, d),
                    (1, Some(d)) => f64::from(wild_int(&mut self.rng, d)),
                    (1, None) => f64::from(self.rng.random::<i32>()),
                    _ => f64::from(wild_bool(&mut self.rng)),
                }
            })
            .collect();
        self.set_values(k, ty, &vrs, &values);
    }

    /// Set values of one type (Integer and Boolean values hold `i32`s); checks the status
    /// against the table, the stored value, and that a refused set changes nothing.
    fn set_values(&mut self, k: usize, ty: usize, vrs: &[u32], values: &[f64]) -> c_int {
        let w = self.insts[k].which;
        let def = self.def(w);
        let m = self.insts[k].m.clone();
        // the oracle: is any element refused (all are checked before any is stored)?
        let mut refused = !legal(Group::Set, m.fsm);
        let mut poison = false;
        if !refused {
            for (&vr, &v) in vrs.iter().zip(values) {
                let Some(d) = def.table.get(vr as usize).filter(|d| type_index(d.ty) == ty) else {
                    refused = true;
                    break;
                };
                let fixed_now = m.fsm == Fsm::StepComplete
                    && d.causality == Causality::Parameter
                    && d.variability != Variability::Tunable;
                if !settable(d) || fixed_now || !v.is_finite() || !in_range(d, v) {
                    refused = true;
                    // a controller that goes to its safe state on a non-finite measurement
                    // (Model::on_invalid_input): documented, observable at its next sample
                    poison = w == Which::Controller
                        && m.has_model
                        && d.causality == Causality::Input
                        && !fixed_now
                        && !v.is_finite();
                    break;
                }
            }
        }
        // a tunable parameter set during the run: the model checks the whole set again
        // (Model::retune) and refuses one that breaks a cross-check
        let retune = !refused
            && m.fsm == Fsm::StepComplete
            && m.has_model
            && vrs.iter().any(|&vr| {
                def.table
                    .get(vr as usize)
                    .is_some_and(|d| d.causality == Causality::Parameter && d.variability == Variability::Tunable)
            });
        if retune && m.certain {
            let mut v = csifoc::fmi2::Values::from_table(def.table);
            for (i, x) in m.values.iter().enumerate() {
                v.set(i, *x);
            }
            for (&vr, &x) in vrs.iter().zip(values) {
                v.set(vr as usize, if ty == 2 && x != 0.0 { 1.0 } else { x });
            }
            refused = match w {
                Which::Plant => csifoc::models::plant::check_parameters(&v).is_err(),
                Which::Controller => csifoc::models::controller::check_parameters(&v).is_err(),
            };
        }
        let before = if refused { self.maybe_observe(k, 0.3) } else { None };
        let tag = self.tag(k);
        let names = ["fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean"];
        let shown: Vec<String> = values.iter().map(|v| format!("{v:e}")).collect();
        let f = def.f();
        let st = self.timed(format!("{tag} {}(vr={vrs:?}, value=[{}])", names[ty], shown.join(", ")), |me| {
            let s = &mut me.insts[k].instance;
            match ty {
                0 => s.set_real(vrs, values) as c_int,
                1 => s.set_integer(vrs, &values.iter().map(|&v| v as i32).collect::<Vec<_>>()) as c_int,
                _ => {
                    // raw ints (2, -1, ...), to test that fmi2Boolean values are normalized
                    let raw: Vec<c_int> = values.iter().map(|&v| v as c_int).collect();
                    // SAFETY: `vrs` and `raw` hold vrs.len() elements; a live component.
                    unsafe { f.set_boolean(s.component(), vrs.as_ptr(), vrs.len(), raw.as_ptr()) }
                }
            }
        });
        self.check(Some(k), st, if refused { ERROR } else { OK }, names[ty]);
        if st == 0 && m.certain {
            for (&vr, &v) in vrs.iter().zip(values) {
                self.insts[k].m.values[vr as usize] = if ty == 2 && v != 0.0 { 1.0 } else { v };
            }
        }
        if let Some(b) = before {
            if poison {
                self.note("controller-poisoned-by-refused-set", format!("{} refused a non-finite input", names[ty]));
            }
            self.unchanged(k, &b, poison, names[ty]);
        }
        st
    }

    // -------------------------------------------------------------- stepping

    /// The work of a step as the FMU counts it (`Model::step_cost` of each model).
    fn step_cost(&self, k: usize, h: f64) -> f64 {
        let def = self.def(self.insts[k].which);
        let per = self.insts[k].m.values[def.cost_vr];
        match self.insts[k].which {
            Which::Plant => {
                // as the plant counts them (its step bound, switched pieces, a pending R_c)
                let mut v = csifoc::fmi2::Values::from_table(def.table);
                for (i, x) in self.insts[k].m.values.iter().enumerate() {
                    v.set(i, *x);
                }
                csifoc::models::plant::internal_steps(&v, h).map_or((h / per).ceil(), |n| n as f64)
            }
            Which::Controller => (h / per).ceil() + 1.0,
        }
    }

    fn do_step(&mut self, k: usize, t: f64, h: f64) -> c_int {
        let m = self.insts[k].m.clone();
        let now = m.time;
        let tol = csifoc::fmi2::instance::communication_point_tolerance(now, h);
        let cost = self.step_cost(k, h);
        let bad_args = !(h.is_finite() && h > 0.0 && t.is_finite())
            || (t - now).abs() > tol
            || m.stop.is_some_and(|s| t + h > s + 1e-9 * s.abs().max(1.0));
        let expected = if !legal(Group::DoStep, m.fsm) || bad_args {
            ERROR
        } else if cost.is_nan() || cost > MAX_STEP_COST {
            DISCARD
        } else {
            OK | WARNING | ERROR
        };
        let refused = expected == ERROR || expected == DISCARD;
        let before = if refused { self.maybe_observe(k, 0.3) } else { None };
        let no_prior = self.rng.random_range(0..3);
        let f = self.def(self.insts[k].which).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let what = format!("{tag} fmi2DoStep(t={t:e}, h={h:e}, noSetPrior={no_prior}) [now {now:e}]");
        // SAFETY: plain values on a live component.
        let st = self.timed(what, |_| unsafe { f.do_step(c, t, h, no_prior) });
        if st == 3 && expected & OK != 0 && m.certain {
            let lines = self.insts[k].instance.log().lines();
            let why = lines.iter().rev().find(|l| l.status == 3).map(|l| l.message.clone());
            self.note("step-computation-error", why.unwrap_or_else(|| "(logging off)".into()));
        }
        self.check(Some(k), st, expected, "fmi2DoStep");
        if let Some(b) = before {
            self.unchanged(k, &b, false, "fmi2DoStep");
        }
        if expected & OK != 0 {
            match st {
                0 | 1 => {
                    let off = t - now;
                    if (off.abs() > h && off.abs() > 1e-6) || t + h < m.start {
                        self.finding(
                            "step-moves-time",
                            format!(
                                "fmi2DoStep accepted currentCommunicationPoint = {t:e} while the last communication \
                                 point is {now:e} (off by {off:e} s; h = {h:e}; start time {:e}): the instance's time \
                                 jumps to {:e}",
                                m.start,
                                t + h
                            ),
                        );
                    }
                    self.insts[k].m.time = t + h;
                    if self.insts[k].m.certain || self.rng.random_bool(0.3) {
                        self.outputs_finite(k, "an fmi2OK fmi2DoStep");
                    }
                }
                3 => {
                    self.stats.step_errors += u64::from(m.certain);
                    self.insts[k].m.fsm = Fsm::Error;
                }
                _ => {}
            }
        }
        st
    }

    fn random_step(&mut self, k: usize) {
        let now = self.insts[k].m.time;
        let tol = 1e-9 * now.abs().max(1.0);
        let mut h = wild_h(&mut self.rng);
        // legal steps stay quick (see GENERATED_COST); refused ones may be anything
        let cost = self.step_cost(k, h);
        if h.is_finite() && h > 0.0 && cost <= MAX_STEP_COST && cost > generated_cost() {
            h = 1e-4;
        }
        let t = match self.rng.random_range(0..20) {
            0 => now + 0.5 * tol,
            1 => now - 0.5 * tol,
            2 => now + 3.0 * tol,
            3 => now - 1e-4,
            4 => f64::NAN,
            5 => f64::INFINITY,
            6 => wild_real(&mut self.rng, None),
            _ => now,
        };
        self.do_step(k, t, h);
    }

    /// A legal step with valid random inputs (what a master does).
    fn advance_step(&mut self, k: usize) {
        self.set_valid_inputs(k);
        let now = self.insts[k].m.time;
        let h = pick(&mut self.rng, &[1e-4, 1e-4, 1e-4, 5e-5, 2e-4, 1e-3]);
        let h = if self.step_cost(k, h) > generated_cost() { 1e-6 } else { h };
        self.do_step(k, now, h);
    }

    fn set_valid_inputs(&mut self, k: usize) {
        let def = self.def(self.insts[k].which);
        for ty in [0usize, 2] {
            let vrs: Vec<u32> =
                def.inputs.iter().copied().filter(|&v| type_index(def.table[v as usize].ty) == ty).collect();
            if vrs.is_empty() || self.rng.random_bool(0.3) {
                continue;
            }
            let values: Vec<f64> = vrs.iter().map(|&v| valid_value(&mut self.rng, &def.table[v as usize])).collect();
            self.set_values(k, ty, &vrs, &values);
        }
    }

    /// The next step of a legal life cycle.
    fn advance(&mut self, k: usize) {
        match self.insts[k].m.fsm {
            Fsm::Instantiated => {
                if self.rng.random_bool(0.5) {
                    self.setup(k, true)
                } else {
                    self.enter(k)
                }
            }
            Fsm::Init => {
                if self.rng.random_bool(0.8) {
                    self.exit(k)
                } else {
                    self.set_valid_inputs(k)
                }
            }
            Fsm::StepComplete => self.advance_step(k),
            _ => {
                if self.rng.random_bool(0.5) {
                    self.reset(k)
                } else {
                    self.set_state(k)
                }
            }
        }
    }

    // -------------------------------------------------------------- status functions

    fn status_call(&mut self, k: usize) {
        let fsm = self.insts[k].m.fsm;
        let time = self.insts[k].m.time;
        let f = self.def(self.insts[k].which).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let kind: c_int = if self.rng.random_bool(0.9) {
            self.rng.random_range(0..4)
        } else {
            pick(&mut self.rng, &[-1, 4, 99, c_int::MIN])
        };
        let legal_now = legal(Group::Status, fsm);
        let which = self.rng.random_range(0..5);
        let null = self.rng.random_bool(0.05);
        let mut real = f64::NAN;
        let mut int: c_int = -7;
        let mut s: *const c_char = ptr::null();
        let names = [
            "fmi2GetStatus",
            "fmi2GetRealStatus",
            "fmi2GetIntegerStatus",
            "fmi2GetBooleanStatus",
            "fmi2GetStringStatus",
        ];
        // valid out-pointers, or NULL on purpose (refused, or not written when the
        // kind is not available).
        let st = self.timed(format!("{tag} {}(kind={kind}, value NULL? {null})", names[which]), |_| match which {
            // SAFETY: a valid out-pointer, or NULL on purpose.
            0 => unsafe { f.get_status(c, kind, if null { ptr::null_mut() } else { &mut int }) },
            // SAFETY: a valid out-pointer, or NULL on purpose.
            1 => unsafe { f.get_real_status(c, kind, if null { ptr::null_mut() } else { &mut real }) },
            // SAFETY: a valid out-pointer, or NULL on purpose.
            2 => unsafe { f.get_integer_status(c, kind, if null { ptr::null_mut() } else { &mut int }) },
            // SAFETY: a valid out-pointer, or NULL on purpose.
            3 => unsafe { f.get_boolean_status(c, kind, if null { ptr::null_mut() } else { &mut int }) },
            // SAFETY: a valid out-pointer, or NULL on purpose.
            _ => unsafe { f.get_string_status(c, kind, if null { ptr::null_mut() } else { &mut s }) },
        });
        // fmi2DoStepStatus and fmi2PendingStatus exist only after fmi2Pending (never here):
        // fmi2Error; a kind not defined for the function: fmi2Discard (in the legal states)
        let expected = match (which, kind) {
            (0, 0) | (4, 1) => ERROR,
            (1, 2) | (3, 3) if null => ERROR,
            (1, 2) | (3, 3) if legal_now => OK,
            _ if legal_now => DISCARD,
            _ => ERROR,
        };
        self.check(Some(k), st, expected, names[which]);
        if st == 0 && self.insts[k].m.certain {
            if which == 1 && real.to_bits() != time.to_bits() {
                self.fail(&format!("fmi2LastSuccessfulTime = {real:e} but the last communication point is {time:e}"));
            }
            if which == 3 && int != 0 {
                self.fail(&format!("fmi2Terminated = {int}; these FMUs never ask to terminate"));
            }
        }
    }

    fn unsupported(&mut self, k: usize) {
        let f = self.def(self.insts[k].which).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let which = self.rng.random_range(0..4);
        let vr = [0u32];
        let order = [1 as c_int];
        let mut out = [0f64];
        let names = [
            "fmi2CancelStep",
            "fmi2GetDirectionalDerivative",
            "fmi2SetRealInputDerivatives",
            "fmi2GetRealOutputDerivatives",
        ];
        // one-element arrays with n = 1.
        let st = self.timed(format!("{tag} {}", names[which]), |_| match which {
            // SAFETY: one-element arrays with n = 1.
            0 => unsafe { f.cancel_step(c) },
            // SAFETY: one-element arrays with n = 1.
            1 => unsafe {
                f.get_directional_derivative(c, vr.as_ptr(), 1, vr.as_ptr(), 1, out.as_ptr(), out.as_mut_ptr())
            },
            // SAFETY: one-element arrays with n = 1.
            2 => unsafe { f.set_real_input_derivatives(c, vr.as_ptr(), 1, order.as_ptr(), out.as_ptr()) },
            // SAFETY: one-element arrays with n = 1.
            _ => unsafe { f.get_real_output_derivatives(c, vr.as_ptr(), 1, order.as_ptr(), out.as_mut_ptr()) },
        });
        // fmi2CancelStep is legal in no state of these FMUs; the derivative functions belong
        // to capabilities they do not declare
        let ok = which == 0 && legal(Group::Cancel, self.insts[k].m.fsm);
        self.check(Some(k), st, if ok { OK } else { ERROR }, names[which]);
    }

    // -------------------------------------------------------------- FMU states

    /// A state handle to pass: (token, index into `held` if a live state of this FMU, what).
    /// A state handle to pass to instance `k`: a live state it made (`Some(index)` in
    /// `held`), or one it must refuse — a live state of another instance of the same FMU
    /// (states belong to the instance that made them), a freed one, another FMU's, a
    /// component, garbage.
    fn pick_state(&mut self, k: usize) -> (usize, Option<usize>, &'static str) {
        let w = self.insts[k].which;
        let me = self.comp(k) as usize;
        let own: Vec<usize> =
            (0..self.held.len()).filter(|&i| self.held[i].which == w && self.held[i].owner == me).collect();
        let sibling: Vec<usize> =
            (0..self.held.len()).filter(|&i| self.held[i].which == w && self.held[i].owner != me).collect();
        let foreign: Vec<usize> = (0..self.held.len()).filter(|&i| self.held[i].which != w).collect();
        let stale: Vec<usize> = self.stale_states.iter().filter(|s| s.0 == w).map(|s| s.1).collect();
        let r = self.rng.random_range(0..22);
        if r < 14 && !own.is_empty() {
            let i = pick(&mut self.rng, &own);
            return (self.held[i].handle, Some(i), "live");
        }
        if r < 16 && !sibling.is_empty() {
            let i = pick(&mut self.rng, &sibling);
            return (self.held[i].handle, None, "another instance's");
        }
        if r < 18 && !stale.is_empty() {
            return (pick(&mut self.rng, &stale), None, "freed");
        }
        if r < 20 && !foreign.is_empty() {
            let i = pick(&mut self.rng, &foreign);
            return (self.held[i].handle, None, "other FMU's");
        }
        if r == 20 && !self.insts.is_empty() {
            let j = self.rng.random_range(0..self.insts.len());
            return (self.comp(j) as usize, None, "a component");
        }
        (pick(&mut self.rng, &[0usize, 0x1234_5678, usize::MAX]), None, "garbage")
    }

    fn get_state(&mut self, k: usize) {
        let w = self.insts[k].which;
        let f = self.def(w).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let m = self.insts[k].m.clone();
        if self.rng.random_bool(0.03) {
            // SAFETY: the FMUstate pointer itself NULL, on purpose; the FMU must refuse it.
            let st = self.timed(format!("{tag} fmi2GetFMUstate(FMUstate=NULL)"), |_| unsafe {
                f.get_fmu_state(c, ptr::null_mut())
            });
            self.check(Some(k), st, ERROR, "fmi2GetFMUstate(NULL)");
            return;
        }
        let (slot, target, what) = if self.rng.random_bool(0.6) { (0usize, None, "NULL") } else { self.pick_state(k) };
        let vars = self.read_vars(k);
        let mut s = slot as *mut c_void;
        // SAFETY: a writable slot holding NULL or a handle to overwrite (invalid on purpose
        // at times: the FMU's registry refuses it without dereferencing it).
        let st = self
            .timed(format!("{tag} fmi2GetFMUstate(*slot={slot:#x} {what})"), |_| unsafe { f.get_fmu_state(c, &mut s) });
        let valid = (slot == 0 || target.is_some()) && legal(Group::State, m.fsm);
        self.check(Some(k), st, if valid { OK } else { ERROR }, "fmi2GetFMUstate");
        if st != 0 {
            return;
        }
        match target {
            Some(i) => {
                if s as usize != slot {
                    self.fail("fmi2GetFMUstate on an existing state replaced the handle");
                }
                self.held[i].meta = m;
                self.held[i].vars = vars;
            }
            None => {
                let owner = self.comp(k) as usize;
                self.held.push(Held { handle: s as usize, owner, which: w, meta: m, vars })
            }
        }
    }

    fn set_state(&mut self, k: usize) {
        let w = self.insts[k].which;
        let f = self.def(w).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let (h, target, what) = self.pick_state(k);
        let before = if target.is_none() { self.maybe_observe(k, 0.3) } else { None };
        // SAFETY: `h` is a live state of this FMU or an invalid handle on purpose (refused by
        // the FMU's registry without being dereferenced).
        let st = self.timed(format!("{tag} fmi2SetFMUstate({h:#x} {what})"), |_| unsafe {
            f.set_fmu_state(c, h as *mut c_void)
        });
        self.check(Some(k), st, if target.is_some() { OK } else { ERROR }, "fmi2SetFMUstate");
        if let Some(b) = before {
            self.unchanged(k, &b, false, "fmi2SetFMUstate");
        }
        let Some(i) = target else { return };
        if st != 0 {
            return;
        }
        self.insts[k].m = self.held[i].meta.clone();
        if !self.insts[k].m.certain {
            return;
        }
        // restored exactly: the variables as they were, and the same state bytes
        let recorded = self.held[i].vars.clone();
        if recorded.is_some() && self.rng.random_bool(0.5) {
            let now = self.read_vars(k);
            if now != recorded {
                self.fail("after fmi2SetFMUstate the variables differ from those when the state was taken");
            }
        }
        if self.rng.random_bool(0.3) {
            let a = self.state_bytes(k);
            let b = self.serialize_handle(k, h, "[the state set]");
            if a != b {
                self.fail("after fmi2SetFMUstate the instance's state differs from the state set");
            }
        }
    }

    fn free_state(&mut self, k: usize) {
        let w = self.insts[k].which;
        let f = self.def(w).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        if self.rng.random_bool(0.05) {
            // SAFETY: a NULL pointer on purpose; the FMU must refuse it.
            let st = self
                .timed(format!("{tag} fmi2FreeFMUstate(NULL)"), |_| unsafe { f.free_fmu_state(c, ptr::null_mut()) });
            self.check(Some(k), st, ERROR, "fmi2FreeFMUstate(NULL)");
            return;
        }
        let (h, target, what) = if self.rng.random_bool(0.1) { (0, None, "NULL") } else { self.pick_state(k) };
        let mut s = h as *mut c_void;
        // SAFETY: a writable slot with a live state, NULL, or an invalid handle on purpose.
        let st = self
            .timed(format!("{tag} fmi2FreeFMUstate(*slot={h:#x} {what})"), |_| unsafe { f.free_fmu_state(c, &mut s) });
        let ok = target.is_some() || h == 0;
        self.check(Some(k), st, if ok { OK } else { ERROR }, "fmi2FreeFMUstate");
        if let Some(i) = target
            && st == 0
        {
            if !s.is_null() {
                self.fail("fmi2FreeFMUstate did not set *FMUstate to NULL");
            }
            self.held.swap_remove(i);
            self.stale_states.push((w, h));
        }
    }

    fn serialize(&mut self, k: usize) {
        let w = self.insts[k].which;
        let f = self.def(w).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let (h, target, what) = self.pick_state(k);
        let mut size = 0usize;
        // SAFETY: a writable size; `h` live or invalid on purpose.
        let st = self.timed(format!("{tag} fmi2SerializedFMUstateSize({h:#x} {what})"), |_| unsafe {
            f.serialized_fmu_state_size(c, h as *mut c_void, &mut size)
        });
        self.check(Some(k), st, if target.is_some() { OK } else { ERROR }, "fmi2SerializedFMUstateSize");
        let Some(i) = target else { return };
        let mode = self.rng.random_range(0..10);
        let cap = match mode {
            0 => size.saturating_sub(1 + self.rng.random_range(0..size.max(1))),
            1 => size + 16,
            _ => size,
        };
        let null = mode == 2 && self.rng.random_bool(0.5);
        let mut buf = vec![0xa5u8; cap];
        // SAFETY: `buf` holds `cap` bytes (or NULL on purpose, which the FMU must refuse).
        let st = self.timed(format!("{tag} fmi2SerializeFMUstate({h:#x}, size={cap}, NULL? {null})"), |_| unsafe {
            let p = if null { ptr::null_mut() } else { buf.as_mut_ptr() as *mut c_char };
            f.serialize_fmu_state(c, h as *mut c_void, p, cap)
        });
        self.check(Some(k), st, if cap >= size && !null { OK } else { ERROR }, "fmi2SerializeFMUstate");
        if st == 0 {
            if buf[size..].iter().any(|&b| b != 0xa5) {
                self.fail("fmi2SerializeFMUstate wrote beyond the size it reported");
            }
            buf.truncate(size);
            let again = self.serialize_handle(k, h, "[twice]");
            if again != buf {
                self.fail("two serializations of the same state differ");
            }
            let meta = self.held[i].meta.clone();
            if self.blobs.len() >= 12 {
                let j = self.rng.random_range(0..self.blobs.len());
                self.blobs.swap_remove(j);
            }
            self.blobs.push(Blob { which: w, bytes: buf, meta });
        } else if buf.iter().any(|&b| b != 0xa5) {
            self.fail("a refused fmi2SerializeFMUstate wrote into the buffer");
        }
    }

    /// Bytes for fmi2DeSerializeFMUstate, from a blob of this FMU, and the oracle's verdict:
    /// `Some(meta)` = accepted with that content, `None` = refused; `either` = the oracle
    /// cannot tell (then an accepted state is followed no further: uncertain).
    fn forge(&mut self, w: Which) -> (Vec<u8>, Option<Meta>, bool, String) {
        let own: Vec<usize> = (0..self.blobs.len()).filter(|&i| self.blobs[i].which == w).collect();
        let other: Vec<usize> = (0..self.blobs.len()).filter(|&i| self.blobs[i].which != w).collect();
        if own.is_empty() || self.rng.random_bool(0.05) {
            let n = self.rng.random_range(0..200);
            let mut b: Vec<u8> = (0..n).map(|_| self.rng.random()).collect();
            if self.rng.random_bool(0.5) && n >= 8 {
                b[..8].copy_from_slice(b"CSIFOCST");
            }
            return (b, None, false, format!("{n} random bytes"));
        }
        let i = pick(&mut self.rng, &own);
        let (orig, meta) = (self.blobs[i].bytes.clone(), self.blobs[i].meta.clone());
        let def = self.def(w);
        let p = payload_at(&orig);
        let mut b = orig.clone();
        match self.rng.random_range(0..14) {
            0 | 1 => (b, Some(meta), false, "genuine bytes".into()),
            2 => {
                let n = self.rng.random_range(0..orig.len());
                b.truncate(n);
                (b, None, false, format!("truncated to {n} bytes"))
            }
            3 => {
                b.extend((0..self.rng.random_range(1..9)).map(|_| self.rng.random::<u8>()));
                (b, None, false, "trailing bytes".into())
            }
            4 | 5 => {
                let at = self.rng.random_range(0..b.len());
                b[at] ^= 1 << self.rng.random_range(0..8);
                (b, None, false, format!("bit flipped at byte {at}, not resealed"))
            }
            6 => {
                let at = self.rng.random_range(14..p - 8);
                b[at] ^= 1 << self.rng.random_range(0..8);
                reseal(&mut b);
                (b, None, false, format!("GUID byte {at} flipped, resealed"))
            }
            7 => {
                b[8] = b[8].wrapping_add(1);
                reseal(&mut b);
                (b, None, false, "format version + 1, resealed".into())
            }
            8 if !other.is_empty() => {
                let j = pick(&mut self.rng, &other);
                (self.blobs[j].bytes.clone(), None, false, "a state of the other FMU".into())
            }
            9 => {
                // the FSM state: the first payload byte (postcard enum index)
                let v = self.rng.random_range(0..8u8);
                b[p] = v;
                reseal(&mut b);
                let what = format!("FSM state byte set to {v}, resealed");
                let Some(&fsm) = FSM_ALL.get(v as usize) else { return (b, None, false, what) };
                let consistent = match fsm {
                    Fsm::StepComplete | Fsm::Terminated => meta.has_model,
                    Fsm::Instantiated | Fsm::Init => !meta.has_model,
                    Fsm::Error => true,
                };
                // out of Error, the computed values must be finite and the model valid again
                let either = meta.fsm == Fsm::Error && fsm != Fsm::Error;
                let out = consistent.then(|| Meta { fsm, ..meta.clone() });
                (b, out, either || !meta.certain, what)
            }
            10..=12 => {
                // one variable's stored value (postcard: FSM byte, length byte, f64 each)
                let vr = self.rng.random_range(0..def.table.len());
                let d = &def.table[vr];
                let at = p + 2 + 8 * vr;
                let old = f64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"));
                let new = match (self.rng.random_range(0..3), d.ty) {
                    (0, _) => f64::from_bits(old.to_bits() ^ (1 << self.rng.random_range(0..64))),
                    (_, VarType::Real) => wild_real(&mut self.rng, Some(d)),
                    (_, VarType::Integer) => {
                        f64::from(wild_int(&mut self.rng, d)) + pick(&mut self.rng, &[0.0, 0.0, 0.5])
                    }
                    (_, VarType::Boolean) => pick(&mut self.rng, &[0.0, 1.0, 2.0, -1.0, 0.5]),
                };
                b[at..at + 8].copy_from_slice(&new.to_le_bytes());
                reseal(&mut b);
                let err = meta.fsm == Fsm::Error;
                let mut either = !meta.certain;
                let mut tagged = false;
                let accepted = if settable(d) {
                    // as fmi2Set* checks them
                    let ok = new.is_finite() && in_range(d, new) && fits_type(d, new);
                    if ok && meta.has_model && !err && d.causality == Causality::Parameter && new != old {
                        either = true; // the model's own copy of the parameters decides
                        tagged = true;
                    }
                    if ok && meta.has_model && !err && d.causality == Causality::Input {
                        either = true; // the model is re-initialized from the values
                    }
                    ok
                } else {
                    // computed values: finite outside the Error state, and of their type
                    (err || new.is_finite()) && (!new.is_finite() || fits_type(d, new))
                };
                let out = accepted.then(|| {
                    let mut m = meta.clone();
                    if settable(d) {
                        m.values[vr] = new;
                    }
                    m
                });
                let mut what = format!("`{}` = {new:e} (was {old:e}) in the values, resealed", d.name);
                if tagged {
                    let _ = write!(what, " [{PARAM_TAG} {:?}]", meta.fsm);
                }
                (b, out, either, what)
            }
            _ => {
                let n = self.rng.random_range(1..4);
                let mut at = Vec::new();
                for _ in 0..n {
                    let j = self.rng.random_range(p..b.len() - 32);
                    b[j] ^= 1 << self.rng.random_range(0..8);
                    at.push(j - p);
                }
                reseal(&mut b);
                let out = Meta { certain: false, ..meta.clone() };
                (b, Some(out), true, format!("payload bits flipped at {at:?}, resealed"))
            }
        }
    }

    fn deserialize(&mut self, k: usize) {
        let w = self.insts[k].which;
        let f = self.def(w).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let (bytes, verdict, either, what) = self.forge(w);
        let (slot, target, slot_what) =
            if self.rng.random_bool(0.7) { (0usize, None, "NULL") } else { self.pick_state(k) };
        let null_bytes = self.rng.random_bool(0.03);
        let slot_ok = slot == 0 || target.is_some();
        let before = self.maybe_observe(k, 0.2);
        let target_before = match target {
            Some(i) if self.rng.random_bool(0.5) => Some(self.serialize_handle(k, self.held[i].handle, "[before]")),
            _ => None,
        };
        let mut s = slot as *mut c_void;
        let call = format!("{tag} fmi2DeSerializeFMUstate({what}; {} bytes; *slot={slot:#x} {slot_what})", bytes.len());
        // SAFETY: `bytes` is readable for its length (or NULL on purpose); a writable slot.
        let st = self.timed(call, |_| unsafe {
            let p = if null_bytes { ptr::null() } else { bytes.as_ptr() as *const c_char };
            f.deserialize_fmu_state(c, p, bytes.len(), &mut s)
        });
        let expected = if (null_bytes && !bytes.is_empty()) || !slot_ok {
            ERROR
        } else if either {
            OK | ERROR
        } else if verdict.is_some() {
            OK
        } else {
            ERROR
        };
        // a state whose time went before its start time (finding step-moves-time) is refused
        // whatever was edited in it
        let broken = verdict.as_ref().is_some_and(|m| m.certain && (m.time < m.start || m.time.is_nan()));
        let genuine = (what == "genuine bytes" || broken) && expected & OK != 0;
        self.check(
            Some(k),
            st,
            if genuine { OK | ERROR } else { expected },
            &format!("fmi2DeSerializeFMUstate({what})"),
        );
        if genuine && st != 0 {
            self.finding(
                "own-state-refused",
                format!(
                    "fmi2DeSerializeFMUstate refused bytes that fmi2SerializeFMUstate made ({what}) of a state \
                     reached by a legal call sequence"
                ),
            );
        }
        if let Some(b) = before {
            self.unchanged(k, &b, false, "fmi2DeSerializeFMUstate");
        }
        if st != 0 {
            if let (Some(i), Some(tb)) = (target, target_before) {
                let now = self.serialize_handle(k, self.held[i].handle, "[after]");
                if now != tb {
                    self.fail("a refused fmi2DeSerializeFMUstate changed the state it was to overwrite");
                }
            }
            return;
        }
        let mut meta = verdict.unwrap_or_else(|| Meta { certain: false, ..self.insts[k].m.clone() });
        if either {
            meta.certain = false; // accepted where the oracle could not tell: followed no further
        }
        if what.contains("flipped") || what.contains("FSM") || what.contains("values") {
            self.stats.forged_accepted += 1;
        }
        let h = match target {
            Some(i) => {
                self.held[i].meta = meta;
                self.held[i].vars = None;
                self.held[i].handle
            }
            None => {
                let owner = self.comp(k) as usize;
                self.held.push(Held { handle: s as usize, owner, which: w, meta, vars: None });
                s as usize
            }
        };
        // accepted bytes come back the same when serialized again
        let again = self.serialize_handle(k, h, "[round trip]");
        if again != bytes {
            self.finding(
                "accepted-state-does-not-round-trip",
                format!(
                    "fmi2DeSerializeFMUstate accepted {what} ({} bytes) but serializes it back to {} bytes, first \
                     difference at payload byte {:?}",
                    bytes.len(),
                    again.len(),
                    bytes.iter().zip(&again).position(|(a, b)| a != b).map(|i| i as i64 - payload_at(&bytes) as i64)
                ),
            );
            if let Some(i) = self.held.iter().position(|x| x.handle == h) {
                self.held[i].meta.certain = false;
            }
        }
        if what.contains(PARAM_TAG) {
            self.note("forged-parameter-accepted", format!("accepted {what}"));
        }
    }

    // -------------------------------------------------------------- macro checks

    /// GetFMUstate, a few steps, SetFMUstate (or of its serialized round trip), the same
    /// steps again: statuses and all variables bit-identical.
    fn replay(&mut self, k: usize) {
        if self.insts[k].m.fsm != Fsm::StepComplete || !self.insts[k].m.certain {
            return;
        }
        self.stats.replays += 1;
        let w = self.insts[k].which;
        let def = self.def(w);
        let f = def.f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let mut s: *mut c_void = ptr::null_mut();
        // SAFETY: a live component, a NULL slot.
        let st = self.timed(format!("{tag} fmi2GetFMUstate(new) [replay]"), |_| unsafe { f.get_fmu_state(c, &mut s) });
        self.check(Some(k), st, OK, "fmi2GetFMUstate [replay]");
        let meta0 = self.insts[k].m.clone();
        let n = self.rng.random_range(1..6);
        let plan: Vec<(Vec<f64>, f64)> = (0..n)
            .map(|_| {
                let vals = def.inputs.iter().map(|&v| valid_value(&mut self.rng, &def.table[v as usize])).collect();
                (vals, pick(&mut self.rng, &[1e-4, 1e-4, 3e-5, 2e-4]))
            })
            .collect();
        let run = |me: &mut World<'_>| -> Vec<(c_int, Option<Vec<u64>>)> {
            let mut out = Vec::new();
            for (vals, h) in &plan {
                for (j, &vr) in def.inputs.iter().enumerate() {
                    let ty = type_index(def.table[vr as usize].ty);
                    me.set_values(k, ty, &[vr], &[vals[j]]);
                }
                if me.insts[k].m.fsm != Fsm::StepComplete {
                    break;
                }
                let t = me.insts[k].m.time;
                let h = if me.step_cost(k, *h) > generated_cost() { 1e-6 } else { *h };
                let st = me.do_step(k, t, h);
                out.push((st, me.read_vars(k)));
            }
            out
        };
        let first = run(self);
        let meta1 = self.insts[k].m.clone();
        let via_bytes = self.rng.random_bool(0.4);
        let mut s2: *mut c_void = ptr::null_mut();
        let h = if via_bytes {
            let bytes = self.serialize_handle(k, s as usize, "[replay]");
            // SAFETY: the bytes just serialized; a NULL slot.
            let st = self.timed(format!("{tag} fmi2DeSerializeFMUstate(genuine bytes) [replay]"), |_| unsafe {
                f.deserialize_fmu_state(c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s2)
            });
            self.check(Some(k), st, OK | ERROR, "fmi2DeSerializeFMUstate [replay]");
            if st != 0 {
                self.finding(
                    "own-state-refused",
                    "fmi2DeSerializeFMUstate refused the bytes fmi2SerializeFMUstate just made of a state reached by \
                     a legal call sequence"
                        .into(),
                );
                s
            } else {
                s2
            }
        } else {
            s
        };
        // SAFETY: a live state of this FMU.
        let st = self.timed(format!("{tag} fmi2SetFMUstate [replay]"), |_| unsafe { f.set_fmu_state(c, h) });
        self.check(Some(k), st, OK, "fmi2SetFMUstate [replay]");
        self.insts[k].m = meta0;
        let second = run(self);
        if first != second {
            self.fail(&format!(
                "after fmi2SetFMUstate{} the same {n} steps gave other results:\nfirst:  {first:?}\nsecond: {second:?}",
                if via_bytes { " of the deserialized state" } else { "" }
            ));
        }
        if self.insts[k].m.time.to_bits() != meta1.time.to_bits() {
            self.fail("after the replay the time differs");
        }
        for mut p in [s, s2] {
            if !p.is_null() {
                // SAFETY: states made above, each freed once.
                let st =
                    self.timed(format!("{tag} fmi2FreeFMUstate [replay]"), |_| unsafe { f.free_fmu_state(c, &mut p) });
                self.check(Some(k), st, OK, "fmi2FreeFMUstate [replay]");
            }
        }
    }

    /// fmi2Reset, then the instance equals a fresh one: the same state bytes, and the same
    /// short run gives the same variables after every call.
    fn reset_equals_fresh(&mut self, k: usize) {
        self.reset(k);
        self.stats.resets_checked += 1;
        let w = self.insts[k].which;
        let fresh = self.add_instance(w);
        let a = self.state_bytes(k);
        let b = self.state_bytes(fresh);
        if a != b {
            self.fail("after fmi2Reset the instance's state differs from a fresh instance's");
        }
        let def = self.def(w);
        let start = pick(&mut self.rng, &[0.0, 2.5]);
        let inputs: Vec<(usize, u32, f64)> = def
            .inputs
            .iter()
            .map(|&v| (type_index(def.table[v as usize].ty), v, valid_value(&mut self.rng, &def.table[v as usize])))
            .collect();
        let n = self.rng.random_range(1..5);
        let mut outs: [Vec<Option<Vec<u64>>>; 2] = [Vec::new(), Vec::new()];
        for (slot, j) in [k, fresh].into_iter().enumerate() {
            let tag = self.tag(j);
            let st = self.timed(format!("{tag} fmi2SetupExperiment(start={start}) [reset check]"), |me| {
                me.insts[j].instance.setup_experiment(None, start, None) as c_int
            });
            self.check(Some(j), st, OK, "fmi2SetupExperiment [reset check]");
            (self.insts[j].m.start, self.insts[j].m.time) = (start, start);
            self.enter(j);
            let v = self.read_vars(j);
            outs[slot].push(v);
            self.exit(j);
            let v = self.read_vars(j);
            outs[slot].push(v);
            for _ in 0..n {
                for &(ty, vr, x) in &inputs {
                    self.set_values(j, ty, &[vr], &[x]);
                }
                if self.insts[j].m.fsm != Fsm::StepComplete {
                    break;
                }
                let t = self.insts[j].m.time;
                self.do_step(j, t, 1e-4);
                let v = self.read_vars(j);
                outs[slot].push(v);
            }
        }
        if outs[0] != outs[1] {
            self.fail("after fmi2Reset the same calls gave other results than on a fresh instance");
        }
        let gone = self.insts.remove(fresh);
        self.stale_comps.push((w, gone.instance.component() as usize));
        drop(gone);
    }

    /// Calls with components that are NULL, freed, of the other FMU, garbage, or a state:
    /// all refused; the live instance is unharmed.
    fn bad_component(&mut self, k: usize) {
        let w = self.insts[k].which;
        let f = self.def(w).f();
        let mut cands: Vec<(usize, &str)> = vec![(0, "NULL"), (0x1234_5678, "garbage"), (usize::MAX, "garbage")];
        cands.extend(self.stale_comps.iter().filter(|s| s.0 == w).map(|s| (s.1, "freed component")));
        cands.extend(
            self.insts
                .iter()
                .filter(|i| i.which != w)
                .map(|i| (i.instance.component() as usize, "other FMU's component")),
        );
        cands.extend(self.held.iter().map(|h| (h.handle, "a state")));
        let (c, what) = pick(&mut self.rng, &cands);
        let before = self.maybe_observe(k, 0.5);
        let which = self.rng.random_range(0..8);
        let mut v = [0f64];
        let vr = [0u32];
        let mut s: *mut c_void = ptr::null_mut();
        let cp = c as *mut c_void;
        // the component handle is invalid on purpose; the FMU's registry refuses it
        // without dereferencing it; all other arguments are valid.
        let st = self.timed(format!("function {which} with component {c:#x} ({what})"), |_| match which {
            // SAFETY: the component is invalid on purpose (refused without being dereferenced).
            0 => unsafe { f.do_step(cp, 0.0, 1e-4, 1) },
            // SAFETY: the component is invalid on purpose (refused without being dereferenced).
            1 => unsafe { f.reset(cp) },
            // SAFETY: the component is invalid on purpose (refused without being dereferenced).
            2 => unsafe { f.get_real(cp, vr.as_ptr(), 1, v.as_mut_ptr()) },
            // SAFETY: the component is invalid on purpose (refused without being dereferenced).
            3 => unsafe { f.set_real(cp, vr.as_ptr(), 1, v.as_ptr()) },
            // SAFETY: the component is invalid on purpose (refused without being dereferenced).
            4 => unsafe { f.get_fmu_state(cp, &mut s) },
            // SAFETY: the component is invalid on purpose (refused without being dereferenced).
            5 => unsafe { f.terminate(cp) },
            // SAFETY: the component is invalid on purpose (refused without being dereferenced).
            6 => unsafe { f.setup_experiment(cp, 0, 0.0, 0.0, 0, 0.0) },
            // SAFETY: the component is invalid on purpose (refused without being dereferenced).
            _ => unsafe {
                f.free_instance(cp); // must be ignored
                3
            },
        });
        self.check(None, st, ERROR, "a call with an invalid component");
        if !s.is_null() {
            self.fail("fmi2GetFMUstate on an invalid component returned a state");
        }
        if let Some(b) = before {
            self.unchanged(k, &b, false, "a call with an invalid component");
        }
    }

    /// fmi2FreeInstance of one instance and a new one in its place (the freed component is
    /// tried later by [`World::bad_component`]).
    fn replace_instance(&mut self, k: usize) {
        let w = self.insts[k].which;
        let inst = self.insts.remove(k);
        let c = inst.instance.component() as usize;
        self.timed(format!("#{} fmi2FreeInstance", inst.id), |_| drop(inst));
        self.stale_comps.push((w, c));
        // the instance's FMU states are freed with it
        let (gone, kept): (Vec<Held>, Vec<Held>) =
            std::mem::take(&mut self.held).into_iter().partition(|h| h.owner == c);
        self.held = kept;
        self.stale_states.extend(gone.iter().map(|h| (h.which, h.handle)));
        self.add_instance(w);
    }

    fn action(&mut self) {
        let k = self.rng.random_range(0..self.insts.len());
        match self.rng.random_range(0..1000) {
            0..=279 => self.advance(k),
            280..=299 => self.setup(k, false),
            300..=314 => self.enter(k),
            315..=329 => self.exit(k),
            330..=409 => self.get(k),
            410..=509 => self.set(k),
            510..=599 => self.random_step(k),
            600..=614 => self.terminate(k),
            615..=634 => self.reset(k),
            635..=649 => self.debug_logging(k),
            650..=689 => self.get_state(k),
            690..=729 => self.set_state(k),
            730..=749 => self.free_state(k),
            750..=789 => self.serialize(k),
            790..=849 => self.deserialize(k),
            850..=879 => self.status_call(k),
            880..=894 => self.unsupported(k),
            895..=909 => self.bad_component(k),
            910..=949 => self.replay(k),
            950..=964 => self.reset_equals_fresh(k),
            965..=969 => self.replace_instance(k),
            _ => {
                let _ = self.read_vars(k);
            }
        }
    }

    fn run(&mut self) {
        // every 16th sequence: several instances of both FMUs, interleaved
        let multi = self.index % 16 == 15;
        if multi {
            for _ in 0..self.rng.random_range(2..4) {
                self.add_instance(Which::Plant);
                self.add_instance(Which::Controller);
            }
        } else {
            self.add_instance(if self.index.is_multiple_of(2) { Which::Plant } else { Which::Controller });
        }
        let n = self.rng.random_range(20..if multi { 300 } else { 120 });
        for _ in 0..n {
            self.action();
        }
        // free every live state through the instance that made it, then the instances
        while let Some(h) = self.held.pop() {
            let Some(k) = (0..self.insts.len()).find(|&k| self.comp(k) as usize == h.owner) else {
                self.fail(&format!("the state {:#x} outlived the instance that made it", h.handle));
            };
            let f = self.def(h.which).f();
            let c = self.comp(k);
            let mut s = h.handle as *mut c_void;
            // SAFETY: a live state of this instance, freed once.
            let st = self.timed(format!("{} fmi2FreeFMUstate({:#x}) [end]", self.tag(k), h.handle), |_| unsafe {
                f.free_fmu_state(c, &mut s)
            });
            self.check(Some(k), st, OK, "fmi2FreeFMUstate [end]");
        }
        self.insts.clear();
    }
}

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().map(|v| {
        let v = v.trim();
        let parsed = match v.strip_prefix("0x") {
            Some(hex) => u64::from_str_radix(hex, 16),
            None => v.parse(),
        };
        parsed.unwrap_or_else(|_| panic!("{name} = {v:?} is not a number"))
    })
}

#[test]
fn random_call_sequences_follow_the_fmi2_state_table() {
    let seed = env_u64("CSIFOC_FUZZ_SEED").unwrap_or(DEFAULT_SEED);
    let seconds = env_u64("CSIFOC_FUZZ_SECONDS");
    let sequences =
        env_u64("CSIFOC_FUZZ_SEQUENCES").unwrap_or(if seconds.is_some() { u64::MAX } else { DEFAULT_SEQUENCES });
    let only = env_u64("CSIFOC_FUZZ_ONLY");
    let tolerate = std::env::var("CSIFOC_FUZZ_TOLERATE")
        .unwrap_or_default()
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    let opts = Opts {
        live_trace: std::env::var_os("CSIFOC_FUZZ_TRACE").is_some(),
        limit: Duration::from_millis(env_u64("CSIFOC_FUZZ_CALL_LIMIT_MS").unwrap_or(2000)),
        tolerate,
    };
    let defs = [Def::load(Which::Plant), Def::load(Which::Controller)];
    let mut stats = Stats::default();
    let started = Instant::now();
    let deadline = seconds.map(|s| started + Duration::from_secs(s));
    let range = match only {
        Some(i) => i..i + 1,
        None => 0..sequences,
    };
    let what = match (only, seconds) {
        (Some(i), _) => format!("sequence {i} only"),
        (None, Some(s)) => format!("for {s} s"),
        (None, None) => format!("{sequences} sequences"),
    };
    eprintln!("FMI fuzzer: seed {seed} ({seed:#x}), {what}");
    let mut last_report = Instant::now();
    for index in range {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        World::new(&defs, &opts, seed, index, &mut stats).run();
        stats.sequences += 1;
        if last_report.elapsed() > Duration::from_secs(60) {
            last_report = Instant::now();
            let s = started.elapsed().as_secs_f64();
            eprintln!("FMI fuzzer: {} sequences, {} calls, {s:.0} s", stats.sequences, stats.calls);
        }
    }
    let secs = started.elapsed().as_secs_f64();
    eprintln!(
        "FMI fuzzer: seed {seed}: {} sequences, {} calls in {secs:.1} s ({:.0} calls/s); statuses OK {} / Warning {} \
         / Discard {} / Error {}; {} steps failed in the model; {} forged states accepted; {} replays; {} resets \
         compared; slowest call {:?}: {}",
        stats.sequences,
        stats.calls,
        stats.calls as f64 / secs,
        stats.statuses[0],
        stats.statuses[1],
        stats.statuses[2],
        stats.statuses[3],
        stats.step_errors,
        stats.forged_accepted,
        stats.replays,
        stats.resets_checked,
        stats.max_call,
        stats.max_call_what
    );
    eprintln!("FMI fuzzer: checked calls by state {FSM_ALL:?}: {:?}", stats.by_state);
    for (kind, n) in &stats.note_counts {
        eprintln!("FMI fuzzer: note {kind}: {n} times");
    }
    for (kind, msg) in &stats.notes {
        eprintln!("  {kind}: {msg}");
    }
}
