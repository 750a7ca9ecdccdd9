//! The reporting of a fuzz run: its options from the environment ([`Opts`]: live trace,
//! hang limit, tolerated finding classes) and what it counts ([`Stats`]: calls, statuses,
//! calls by state, the slowest call, notes), which the test prints at the end.
//!
//! Owns: these records. Must not touch: the FMUs or the oracle; it uses no other module.

use std::collections::BTreeMap;
use std::time::Duration;

#[derive(Default)]
pub(super) struct Stats {
    pub(super) sequences: u64,
    pub(super) calls: u64,
    pub(super) statuses: [u64; 4],
    pub(super) by_state: [u64; 5],
    pub(super) max_call: Duration,
    pub(super) max_call_what: String,
    pub(super) step_errors: u64,
    pub(super) forged_accepted: u64,
    pub(super) replays: u64,
    pub(super) resets_checked: u64,
    pub(super) notes: Vec<(String, String)>,
    pub(super) note_counts: BTreeMap<String, u64>,
}

pub(super) struct Opts {
    pub(super) live_trace: bool,
    pub(super) limit: Duration,
    pub(super) tolerate: Vec<String>,
}
