//! The world model: one call sequence over live instances of both FMUs ([`World`]), with
//! its trace, its failure report (the replay command and the call sequence), the hang
//! limit of every call, the check of every returned status against the state table, and
//! the instances.
//!
//! Owns: the state of one sequence. Must not touch: the test's options and summary (the
//! crate root) nor the state table itself; it uses the modules before it at the crate root
//! (`state_table`, `fmus`, `oracle`, `stats`, `random`, `common`).
//!
//! Its calls are in its modules, one family each, in this order: `observe` (reading all
//! variables and the state bytes), `lifecycle`, `status` (status functions and unsupported
//! calls), `values` (fmi2Get*/fmi2Set*), `states` (FMU states, serialized and forged),
//! `stepping`, `macro_checks` (replay, reset, bad components) and `generator` (the mix of
//! calls and one sequence from start to end). Each uses this module's core and only the
//! modules before it in that order; this module uses none of them.

use std::ffi::{c_int, c_void};
use std::fmt::Write as _;
use std::time::Instant;

use csifoc::fmi2_import::status_name;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::common;
use crate::fmus::{Def, Which};
use crate::oracle::{Blob, Held, Inst, Meta};
use crate::random::sequence_seed;
use crate::state_table::{ANY_STATUS, allowed_text, status_bit};
use crate::stats::{Opts, Stats};

mod generator;
mod lifecycle;
mod macro_checks;
mod observe;
mod states;
mod status;
mod stepping;
mod values;

pub(super) struct World<'a> {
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
    pub(super) fn new(defs: &'a [Def; 2], opts: &'a Opts, seed: u64, index: u64, stats: &'a mut Stats) -> Self {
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
}
