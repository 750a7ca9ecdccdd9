//! The call generator: the mix of calls of one step of a sequence ([`World::action`]) and
//! one sequence from its instances to freeing every state and instance ([`World::run`]).
//!
//! Owns: the weights of the calls and the length of a sequence. Must not touch: what each
//! call predicts (the other modules of the world).

use std::ffi::c_void;

use rand::Rng;

use super::World;
use crate::fmus::Which;
use crate::state_table::OK;

impl World<'_> {
    fn action(&mut self) {
        let k = self.rng.random_range(0..self.insts.len());
        match self.rng.random_range(0..1000) {
            0..=279 => self.advance(k),
            280..=299 => self.setup(k, false),
            300..=314 => self.enter(k),
            315..=329 => self.exit(k),
            330..=409 => self.get(k),
            410..=509 => self.set(k),
            510..=599 => self.random_step(k),
            600..=614 => self.terminate(k),
            615..=634 => self.reset(k),
            635..=649 => self.debug_logging(k),
            650..=689 => self.get_state(k),
            690..=729 => self.set_state(k),
            730..=749 => self.free_state(k),
            750..=789 => self.serialize(k),
            790..=849 => self.deserialize(k),
            850..=879 => self.status_call(k),
            880..=894 => self.unsupported(k),
            895..=909 => self.bad_component(k),
            910..=949 => self.replay(k),
            950..=964 => self.reset_equals_fresh(k),
            965..=969 => self.replace_instance(k),
            _ => {
                let _ = self.read_vars(k);
            }
        }
    }

    pub(crate) fn run(&mut self) {
        // every 16th sequence: several instances of both FMUs, interleaved
        let multi = self.index % 16 == 15;
        if multi {
            for _ in 0..self.rng.random_range(2..4) {
                self.add_instance(Which::Plant);
                self.add_instance(Which::Controller);
            }
        } else {
            self.add_instance(if self.index.is_multiple_of(2) { Which::Plant } else { Which::Controller });
        }
        let n = self.rng.random_range(20..if multi { 300 } else { 120 });
        for _ in 0..n {
            self.action();
        }
        // free every live state through the instance that made it, then the instances
        while let Some(h) = self.held.pop() {
            let Some(k) = (0..self.insts.len()).find(|&k| self.comp(k) as usize == h.owner) else {
                self.fail(&format!("the state {:#x} outlived the instance that made it", h.handle));
            };
            let f = self.def(h.which).f();
            let c = self.comp(k);
            let mut s = h.handle as *mut c_void;
            // SAFETY: a live state of this instance, freed once.
            let st = self.timed(format!("{} fmi2FreeFMUstate({:#x}) [end]", self.tag(k), h.handle), |_| unsafe {
                f.free_fmu_state(c, &mut s)
            });
            self.check(Some(k), st, OK, "fmi2FreeFMUstate [end]");
        }
        self.insts.clear();
    }
}
