//! FMU states: fmi2GetFMUstate, fmi2SetFMUstate, fmi2FreeFMUstate, serializing, and
//! deserializing valid, stale and forged bytes ([`World::forge`]) with the oracle's
//! prediction of what each is accepted as.
//!
//! Owns: the held and serialized states of a sequence. Must not touch: steps, values or the
//! life cycle calls (it uses only `observe`).

use std::ffi::{c_char, c_void};
use std::fmt::Write as _;
use std::ptr;

use csifoc::fmi2::{Causality, VarType};
use rand::Rng;

use super::World;
use crate::fmus::{Which, fits_type, in_range, settable};
use crate::oracle::{Blob, Held, Meta};
use crate::random::{payload_at, pick, reseal, wild_int, wild_real};
use crate::state_table::{ERROR, FSM_ALL, Fsm, Group, OK, legal};

/// Marks a forged parameter value in a state that has a model (see [`World::forge`]).
const PARAM_TAG: &str = "a parameter edited in a state with a model in";

impl World<'_> {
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

    pub(super) fn get_state(&mut self, k: usize) {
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

    pub(super) fn set_state(&mut self, k: usize) {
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

    pub(super) fn free_state(&mut self, k: usize) {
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

    pub(super) fn serialize(&mut self, k: usize) {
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

    pub(super) fn deserialize(&mut self, k: usize) {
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
}
