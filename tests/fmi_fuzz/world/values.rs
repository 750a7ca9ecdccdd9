//! The value calls: fmi2Get* and fmi2Set* of random value references and values, the
//! statuses the variable tables predict, and the oracle's record of every accepted value.
//!
//! Owns: these calls. Must not touch: steps or FMU states.

use std::ffi::c_int;
use std::ptr;

use csifoc::fmi2::{Causality, Variability};
use rand::Rng;

use super::World;
use crate::fmus::{Which, in_range, settable, type_index};
use crate::random::{pick, valid_value, wild_bool, wild_int, wild_real};
use crate::state_table::{ERROR, Fsm, Group, OK, legal};

impl World<'_> {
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

    pub(super) fn get(&mut self, k: usize) {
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

    pub(super) fn set(&mut self, k: usize) {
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
    pub(super) fn set_values(&mut self, k: usize, ty: usize, vrs: &[u32], values: &[f64]) -> c_int {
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
}
