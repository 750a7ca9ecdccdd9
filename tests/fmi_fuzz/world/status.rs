//! The status functions (fmi2Get*Status) and the calls these FMUs do not support
//! (fmi2CancelStep, directional derivatives, input and output derivatives).
//!
//! Owns: these calls. Must not touch: steps or FMU states.

use std::ffi::{c_char, c_int};
use std::ptr;

use rand::Rng;

use super::World;
use crate::random::pick;
use crate::state_table::{DISCARD, ERROR, Group, OK, legal};

impl World<'_> {
    // -------------------------------------------------------------- status functions

    pub(super) fn status_call(&mut self, k: usize) {
        let fsm = self.insts[k].m.fsm;
        let time = self.insts[k].m.time;
        let f = self.def(self.insts[k].which).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let kind: c_int = if self.rng.random_bool(0.9) {
            self.rng.random_range(0..4)
        } else {
            pick(&mut self.rng, &[-1, 4, 99, c_int::MIN])
        };
        let legal_now = legal(Group::Status, fsm);
        let which = self.rng.random_range(0..5);
        let null = self.rng.random_bool(0.05);
        let mut real = f64::NAN;
        let mut int: c_int = -7;
        let mut s: *const c_char = ptr::null();
        let names = [
            "fmi2GetStatus",
            "fmi2GetRealStatus",
            "fmi2GetIntegerStatus",
            "fmi2GetBooleanStatus",
            "fmi2GetStringStatus",
        ];
        // valid out-pointers, or NULL on purpose (refused, or not written when the
        // kind is not available).
        let st = self.timed(format!("{tag} {}(kind={kind}, value NULL? {null})", names[which]), |_| match which {
            // SAFETY: a valid out-pointer, or NULL on purpose.
            0 => unsafe { f.get_status(c, kind, if null { ptr::null_mut() } else { &mut int }) },
            // SAFETY: a valid out-pointer, or NULL on purpose.
            1 => unsafe { f.get_real_status(c, kind, if null { ptr::null_mut() } else { &mut real }) },
            // SAFETY: a valid out-pointer, or NULL on purpose.
            2 => unsafe { f.get_integer_status(c, kind, if null { ptr::null_mut() } else { &mut int }) },
            // SAFETY: a valid out-pointer, or NULL on purpose.
            3 => unsafe { f.get_boolean_status(c, kind, if null { ptr::null_mut() } else { &mut int }) },
            // SAFETY: a valid out-pointer, or NULL on purpose.
            _ => unsafe { f.get_string_status(c, kind, if null { ptr::null_mut() } else { &mut s }) },
        });
        // fmi2DoStepStatus and fmi2PendingStatus exist only after fmi2Pending (never here):
        // fmi2Error; a kind not defined for the function: fmi2Discard (in the legal states)
        let expected = match (which, kind) {
            (0, 0) | (4, 1) => ERROR,
            (1, 2) | (3, 3) if null => ERROR,
            (1, 2) | (3, 3) if legal_now => OK,
            _ if legal_now => DISCARD,
            _ => ERROR,
        };
        self.check(Some(k), st, expected, names[which]);
        if st == 0 && self.insts[k].m.certain {
            if which == 1 && real.to_bits() != time.to_bits() {
                self.fail(&format!("fmi2LastSuccessfulTime = {real:e} but the last communication point is {time:e}"));
            }
            if which == 3 && int != 0 {
                self.fail(&format!("fmi2Terminated = {int}; these FMUs never ask to terminate"));
            }
        }
    }

    pub(super) fn unsupported(&mut self, k: usize) {
        let f = self.def(self.insts[k].which).f();
        let c = self.comp(k);
        let tag = self.tag(k);
        let which = self.rng.random_range(0..4);
        let vr = [0u32];
        let order = [1 as c_int];
        let mut out = [0f64];
        let names = [
            "fmi2CancelStep",
            "fmi2GetDirectionalDerivative",
            "fmi2SetRealInputDerivatives",
            "fmi2GetRealOutputDerivatives",
        ];
        // one-element arrays with n = 1.
        let st = self.timed(format!("{tag} {}", names[which]), |_| match which {
            // SAFETY: one-element arrays with n = 1.
            0 => unsafe { f.cancel_step(c) },
            // SAFETY: one-element arrays with n = 1.
            1 => unsafe {
                f.get_directional_derivative(c, vr.as_ptr(), 1, vr.as_ptr(), 1, out.as_ptr(), out.as_mut_ptr())
            },
            // SAFETY: one-element arrays with n = 1.
            2 => unsafe { f.set_real_input_derivatives(c, vr.as_ptr(), 1, order.as_ptr(), out.as_ptr()) },
            // SAFETY: one-element arrays with n = 1.
            _ => unsafe { f.get_real_output_derivatives(c, vr.as_ptr(), 1, order.as_ptr(), out.as_mut_ptr()) },
        });
        // fmi2CancelStep is legal in no state of these FMUs; the derivative functions belong
        // to capabilities they do not declare
        let ok = which == 0 && legal(Group::Cancel, self.insts[k].m.fsm);
        self.check(Some(k), st, if ok { OK } else { ERROR }, names[which]);
    }
}
