//! The oracle's rules: the FMI 2.0 Co-Simulation state table transcribed from the standard
//! (§4.2.4, [`STANDARD_TABLE`]), the phases of these FMUs and how they map onto the
//! standard's states ([`Fsm::standard`]), the function groups the generator calls and the
//! statuses a call may return.
//!
//! Owns: the table and the tests that it is the standard's. Must not touch: the FMUs or
//! any other module of the fuzzer (it is the first in their order, see the crate root).

use std::ffi::c_int;

pub(super) const OK: u8 = 1;
pub(super) const WARNING: u8 = 2;
pub(super) const DISCARD: u8 = 4;
pub(super) const ERROR: u8 = 8;
pub(super) const ANY_STATUS: u8 = OK | WARNING | DISCARD | ERROR;

pub(super) fn status_bit(s: c_int) -> u8 {
    match s {
        0 => OK,
        1 => WARNING,
        2 => DISCARD,
        3 => ERROR,
        _ => 0, // fmi2Fatal, fmi2Pending or garbage: never allowed
    }
}

pub(super) fn allowed_text(a: u8) -> String {
    let names = [(OK, "OK"), (WARNING, "Warning"), (DISCARD, "Discard"), (ERROR, "Error")];
    names.iter().filter(|(b, _)| a & b != 0).map(|(_, n)| *n).collect::<Vec<_>>().join("|")
}

/// The phases an instance of these FMUs can be in, numbered as the FMU serializes them
/// (`csifoc_fmi2::Phase`, the first payload byte of a serialized state). They are the
/// standard's Co-Simulation states the FMUs enter; how they map onto the standard's is
/// [`Fsm::standard`], and docs/robustness.md states the rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Fsm {
    Instantiated = 0,
    Init = 1,
    StepComplete = 2,
    Terminated = 3,
    Error = 4,
}

pub(super) const FSM_ALL: [Fsm; 5] = [Fsm::Instantiated, Fsm::Init, Fsm::StepComplete, Fsm::Terminated, Fsm::Error];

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
pub(super) enum Group {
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
pub(super) fn legal(g: Group, s: Fsm) -> bool {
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
