//! The life cycle calls: fmi2SetupExperiment, fmi2EnterInitializationMode,
//! fmi2ExitInitializationMode, fmi2Terminate, fmi2Reset and fmi2SetDebugLogging.
//!
//! Owns: their predicted statuses and phase changes. Must not touch: values, steps or FMU
//! states (their own modules).

use std::ffi::c_int;
use std::ptr;

use rand::Rng;

use super::World;
use crate::oracle::Meta;
use crate::random::{pick, wild_h, wild_real};
use crate::state_table::{ERROR, Fsm, Group, OK, WARNING, legal};

impl World<'_> {
    // -------------------------------------------------------------- life cycle calls

    pub(super) fn setup(&mut self, k: usize, valid: bool) {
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

    pub(super) fn enter(&mut self, k: usize) {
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

    pub(super) fn exit(&mut self, k: usize) {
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

    pub(super) fn terminate(&mut self, k: usize) {
        let fsm = self.insts[k].m.fsm;
        let tag = self.tag(k);
        let st = self.timed(format!("{tag} fmi2Terminate"), |me| me.insts[k].instance.terminate() as c_int);
        self.check(Some(k), st, if legal(Group::Terminate, fsm) { OK } else { ERROR }, "fmi2Terminate");
        if st == 0 {
            self.insts[k].m.fsm = Fsm::Terminated;
        }
    }

    pub(super) fn reset(&mut self, k: usize) {
        let fsm = self.insts[k].m.fsm;
        let tag = self.tag(k);
        let st = self.timed(format!("{tag} fmi2Reset"), |me| me.insts[k].instance.reset() as c_int);
        self.check(Some(k), st, if legal(Group::Reset, fsm) { OK } else { ERROR }, "fmi2Reset");
        let table = self.def(self.insts[k].which).table;
        self.insts[k].m = Meta::fresh(table);
    }

    pub(super) fn debug_logging(&mut self, k: usize) {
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
}
