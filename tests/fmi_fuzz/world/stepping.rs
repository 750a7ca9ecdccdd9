//! Stepping: the work bound of a step (the generator's own bound [`GENERATED_COST`], or the
//! FMUs' with `CSIFOC_FUZZ_HEAVY=1`), fmi2DoStep with its predicted status, random and
//! advancing steps (bringing an instance on to stepComplete and stepping it with valid
//! inputs).
//!
//! Owns: the step's cost and time. Must not touch: what the other calls predict (it makes
//! the life cycle, value and state calls through their modules).

use std::ffi::c_int;
use std::sync::OnceLock;

use rand::Rng;

use super::World;
use crate::fmus::{Which, type_index};
use crate::random::{pick, valid_value, wild_h, wild_real};
use crate::state_table::{DISCARD, ERROR, Fsm, Group, OK, WARNING, legal};

/// `csifoc_fmi2::MAX_STEP_COST`: a step that would take more internal steps is discarded.
const MAX_STEP_COST: f64 = csifoc::fmi2::MAX_STEP_COST;
/// Legal steps the generator makes cost at most this many internal steps: the FMUs' own
/// bound ([`MAX_STEP_COST`]) admits calls of many seconds (see docs/fuzzing.md).
const GENERATED_COST: f64 = 2e4;

/// The cost bound of generated legal steps: [`GENERATED_COST`], or the FMUs' own bound
/// with `CSIFOC_FUZZ_HEAVY=1` (then the hang limit judges the work bound itself).
pub(super) fn generated_cost() -> f64 {
    static HEAVY: OnceLock<bool> = OnceLock::new();
    if *HEAVY.get_or_init(|| std::env::var_os("CSIFOC_FUZZ_HEAVY").is_some()) { MAX_STEP_COST } else { GENERATED_COST }
}

impl World<'_> {
    // -------------------------------------------------------------- stepping

    /// The work of a step as the FMU counts it (`Model::step_cost` of each model).
    pub(super) fn step_cost(&self, k: usize, h: f64) -> f64 {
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

    pub(super) fn do_step(&mut self, k: usize, t: f64, h: f64) -> c_int {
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

    pub(super) fn random_step(&mut self, k: usize) {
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
    pub(super) fn advance(&mut self, k: usize) {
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
}
