//! The checks over several calls: a replay from a state gives the same bits, fmi2Reset
//! equals a fresh instance, an invalid or freed component is refused without a change, and
//! an instance replaced by a new one.
//!
//! Owns: these checks. Must not touch: the single calls' predictions (it makes the calls
//! through their modules).

use std::ffi::{c_char, c_int, c_void};
use std::ptr;

use rand::Rng;

use super::World;
use super::stepping::generated_cost;
use crate::fmus::type_index;
use crate::oracle::Held;
use crate::random::{pick, valid_value};
use crate::state_table::{ERROR, Fsm, OK};

impl World<'_> {
    // -------------------------------------------------------------- macro checks

    /// GetFMUstate, a few steps, SetFMUstate (or of its serialized round trip), the same
    /// steps again: statuses and all variables bit-identical.
    pub(super) fn replay(&mut self, k: usize) {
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
    pub(super) fn reset_equals_fresh(&mut self, k: usize) {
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
    pub(super) fn bad_component(&mut self, k: usize) {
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
    pub(super) fn replace_instance(&mut self, k: usize) {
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
}
