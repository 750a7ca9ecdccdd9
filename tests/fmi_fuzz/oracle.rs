//! What the oracle knows: its picture of an instance or of an FMU state ([`Meta`]: phase,
//! time, every settable variable's value, whether it can still follow it), the live
//! instances ([`Inst`]), the FMU states they hold ([`Held`]) and serialized states
//! ([`Blob`]).
//!
//! Owns: these records and a fresh instance's picture. Must not touch: any FMI call (the
//! world model makes them and updates these); it uses `state_table` and `fmus`.

use csifoc::fmi2::VarDecl;
use csifoc::fmi2_import::Fmu2Instance;

use crate::fmus::{Which, settable};
use crate::state_table::Fsm;

/// The oracle's picture of an instance or of an FMU state.
#[derive(Clone, Debug)]
pub(super) struct Meta {
    pub(super) fsm: Fsm,
    pub(super) has_model: bool,
    pub(super) time: f64,
    pub(super) start: f64,
    pub(super) stop: Option<f64>,
    /// Every settable variable's value by value reference (computed ones: NaN, unknown).
    pub(super) values: Vec<f64>,
    /// False after a forged state was accepted whose content the oracle cannot follow
    /// (until fmi2Reset or fmi2SetFMUstate of a known state).
    pub(super) certain: bool,
}

impl Meta {
    pub(super) fn fresh(table: &[VarDecl]) -> Meta {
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

pub(super) struct Inst {
    pub(super) id: usize,
    pub(super) which: Which,
    pub(super) instance: Fmu2Instance,
    pub(super) m: Meta,
    /// Whether logStatusError is on (then every fmi2Error must log a reason).
    pub(super) err_log: bool,
}

pub(super) struct Held {
    pub(super) handle: usize,
    /// The component that made it: fmi2FreeInstance of that component frees it too.
    pub(super) owner: usize,
    pub(super) which: Which,
    pub(super) meta: Meta,
    /// All variables when the state was taken (when fmi2Get* was legal then).
    pub(super) vars: Option<Vec<u64>>,
}

pub(super) struct Blob {
    pub(super) which: Which,
    pub(super) bytes: Vec<u8>,
    pub(super) meta: Meta,
}
