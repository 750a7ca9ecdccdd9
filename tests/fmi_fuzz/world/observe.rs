//! Observation: reading all variables (checked against the oracle) and the serialized bytes of
//! the present state, and the check that a refused call changed neither.
//!
//! Owns: these reads. Must not touch: the oracle's picture (it only compares with it).

use std::ffi::{c_char, c_int, c_void};
use std::ptr;

use csifoc::fmi2::VarType;
use rand::Rng;

use super::World;
use crate::fmus::settable;
use crate::random::Observation;
use crate::state_table::{ERROR, Fsm, Group, OK, legal};

impl World<'_> {
    // -------------------------------------------------------------- observation

    /// All variables (as bits) when fmi2Get* is legal; checks the settable ones against the
    /// oracle and the computed ones for finiteness outside the Error state.
    pub(super) fn read_vars(&mut self, k: usize) -> Option<Vec<u64>> {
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
    pub(super) fn state_bytes(&mut self, k: usize) -> Vec<u8> {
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

    pub(super) fn serialize_handle(&mut self, k: usize, h: usize, why: &str) -> Vec<u8> {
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

    pub(super) fn unchanged(&mut self, k: usize, before: &Observation, vars_only: bool, what: &str) {
        let after = self.observe(k);
        if before.0 != after.0 {
            self.fail(&format!("{what} was refused but changed the values of the variables"));
        }
        if !vars_only && before.1 != after.1 {
            self.fail(&format!("{what} was refused but changed the instance's state (serialized bytes differ)"));
        }
    }

    pub(super) fn maybe_observe(&mut self, k: usize, p: f64) -> Option<Observation> {
        if self.insts[k].m.certain && self.rng.random_bool(p) { Some(self.observe(k)) } else { None }
    }

    /// Every computed variable is finite (after an OK step).
    pub(super) fn outputs_finite(&mut self, k: usize, what: &str) {
        let def = self.def(self.insts[k].which);
        let Some(vars) = self.read_vars(k) else { return };
        for (i, d) in def.table.iter().enumerate() {
            let v = if d.ty == VarType::Real { f64::from_bits(vars[i]) } else { 0.0 };
            if !settable(d) && !v.is_finite() {
                self.fail(&format!("after {what}: output `{}` = {v} is not finite", d.name));
            }
        }
    }
}
