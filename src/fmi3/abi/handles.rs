//! The registry of live handles: which `fmi3Instance` and `fmi3FMUState` tokens this
//! library handed out, and the box behind each (the 2.0 layer's registry, with tags of its
//! own: an FMI 2.0 handle of the same model is never a live FMI 3.0 handle).
//!
//! A token is 64 bits: the model's tag (16 bits of a hash of `fmi3:` and its model identifier, so two
//! FMUs of this layer loaded in one process hand out different tokens), the kind
//! (component or state, 1 bit), the slot's generation (27 bits) and the slot index
//! (20 bits: at most [`CAPACITY`] live handles). A slot holds the token it was last given,
//! the box's address, the model's key and, for a state, the component that made it (its
//! owner: a state is found only together with its owner, [`lookup_state`]).
//!
//! Lookups — every `fmi3*` call makes one — take no lock: they read the slot the index
//! names and accept the handle only when the slot holds exactly this token, read again
//! after the address (a seqlock), so a freed handle, one of another FMU, kind or model, or
//! garbage is refused without anything being dereferenced. Registering and freeing, rare,
//! take a mutex. A freed slot is reused last-in-last-out with its generation advanced, so a
//! stale token matches again only after 2²⁷ reuses of its slot, each after every other
//! free slot was reused.
//!
//! Owns: the slot table, the token layout. Must not touch: the boxes (the caller makes and
//! frees them, `component.rs`, `states.rs`); no `unsafe` here.

use std::any::TypeId;
use std::collections::VecDeque;
use std::hash::{Hash, Hasher};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock, PoisonError};

use csifoc_fmi_model::Model;

/// What a handle stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    Component = 0,
    State = 1,
}

const INDEX_BITS: u32 = 20;
const GENERATION_BITS: u32 = 27;
const KIND_SHIFT: u32 = INDEX_BITS + GENERATION_BITS;
const TAG_SHIFT: u32 = KIND_SHIFT + 1;
const TAG_BITS: u32 = 64 - TAG_SHIFT;
const INDEX_MASK: u64 = (1 << INDEX_BITS) - 1;
const GENERATION_MASK: u64 = (1 << GENERATION_BITS) - 1;

/// Slots of the first segment; segment s holds `FIRST_SEGMENT << s`.
const FIRST_SEGMENT: usize = 1024;
/// Segments: together just under 2²⁰ slots, what the index bits address.
const SEGMENTS: usize = 10;
/// Most handles live at once (components and states together).
pub(super) const CAPACITY: usize = FIRST_SEGMENT * ((1 << SEGMENTS) - 1);

const _: () = assert!(usize::BITS == 64, "handles are 64-bit tokens");
const _: () = assert!(CAPACITY as u64 <= INDEX_MASK + 1);

/// One handle's place. Every field is atomic so a lookup may read it while another thread
/// frees or reuses the slot; writers hold [`Table::free`]'s mutex.
#[derive(Default)]
struct Slot {
    /// The live token, 0 when free.
    token: AtomicU64,
    addr: AtomicUsize,
    /// [`model_key`] of the model the box belongs to.
    model: AtomicU64,
    /// For a state: the token of the component that made it (fmi3FreeInstance frees it).
    owner: AtomicU64,
    /// Generation of the slot's next token (only touched under the mutex).
    generation: AtomicU64,
}

/// Slot indices not in use, and how many slots were ever used.
struct FreeList {
    reusable: VecDeque<u32>,
    fresh: usize,
}

struct Table {
    segments: [OnceLock<Box<[Slot]>>; SEGMENTS],
    free: Mutex<FreeList>,
}

static TABLE: Table = Table {
    segments: [const { OnceLock::new() }; SEGMENTS],
    free: Mutex::new(FreeList { reusable: VecDeque::new(), fresh: 0 }),
};

/// (segment, offset) of slot `index`: segment s starts at FIRST_SEGMENT (2ˢ − 1).
fn position(index: usize) -> (usize, usize) {
    let q = index / FIRST_SEGMENT + 1;
    let s = (usize::BITS - 1 - q.leading_zeros()) as usize;
    (s, index - FIRST_SEGMENT * ((1 << s) - 1))
}

/// The slot `index` names, if its segment exists.
fn slot(index: usize) -> Option<&'static Slot> {
    let (s, off) = position(index);
    TABLE.segments.get(s)?.get()?.get(off)
}

/// The slot `index` names, making its segment (registration only, under the mutex).
fn slot_or_make(index: usize) -> &'static Slot {
    let (s, off) = position(index);
    let seg = TABLE.segments[s].get_or_init(|| (0..FIRST_SEGMENT << s).map(|_| Slot::default()).collect());
    &seg[off]
}

/// Multiply-shift hasher for [`model_key`]: `TypeId` hashes as one `u64`, which needs no
/// DoS resistance (it is not chosen by the importer) and folds to a constant.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(b)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        }
    }

    fn write_u64(&mut self, n: u64) {
        let x = (self.0 ^ n).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        self.0 = x ^ (x >> 29);
    }
}

/// The key of model `M` (a hash of its `TypeId`): tells models compiled into one library
/// apart (the tests' models; an FMU's library has one).
#[inline]
fn model_key<M: Model>() -> u64 {
    let mut h = KeyHasher::default();
    TypeId::of::<M>().hash(&mut h);
    h.finish()
}

/// The model's tag: the top bits of the FNV-1a hash of `fmi3:` and its model identifier.
pub(super) fn model_tag<M: Model>() -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in b"fmi3:".iter().copied().chain(M::info().model_identifier.bytes()) {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    (h ^ (h >> 32)) & ((1 << TAG_BITS) - 1)
}

/// Register a box; its new token (never 0), or `None` when [`CAPACITY`] handles are live.
pub(super) fn register<M: Model>(kind: Kind, addr: usize, owner: u64) -> Option<u64> {
    let mut free = TABLE.free.lock().unwrap_or_else(PoisonError::into_inner);
    let index = match free.reusable.pop_front() {
        Some(i) => i as usize,
        None if free.fresh < CAPACITY => {
            free.fresh += 1;
            free.fresh - 1
        }
        None => return None,
    };
    let slot = slot_or_make(index);
    // generation 0 is skipped so that no token is 0 (tag, kind and index may all be 0)
    let generation = (slot.generation.load(Ordering::Relaxed) % GENERATION_MASK) + 1;
    slot.generation.store(generation, Ordering::Relaxed);
    let token =
        (model_tag::<M>() << TAG_SHIFT) | ((kind as u64) << KIND_SHIFT) | (generation << INDEX_BITS) | index as u64;
    slot.addr.store(addr, Ordering::Relaxed);
    slot.model.store(model_key::<M>(), Ordering::Relaxed);
    slot.owner.store(owner, Ordering::Relaxed);
    slot.token.store(token, Ordering::Release); // publishes the fields above
    Some(token)
}

/// The address behind a live token of model `M` and this kind (nothing is dereferenced).
#[inline]
pub(super) fn lookup<M: Model>(token: u64, kind: Kind) -> Option<usize> {
    // 0 (NULL) is what a free slot holds: never a live token
    if token == 0 || (token >> KIND_SHIFT) & 1 != kind as u64 {
        return None;
    }
    let slot = slot((token & INDEX_MASK) as usize)?;
    if slot.token.load(Ordering::Acquire) != token {
        return None;
    }
    let addr = slot.addr.load(Ordering::Acquire);
    let model = slot.model.load(Ordering::Acquire);
    // still the same token: the fields read belong to it
    (slot.token.load(Ordering::Relaxed) == token && model == model_key::<M>()).then_some(addr)
}

/// Why a state handle was not found for the calling component.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum StateLookup {
    /// Not a live state of this model (NULL, freed, another FMU's, a component, garbage).
    NotLive,
    /// A live state of this model that another component made.
    Foreign,
}

/// The address behind a live state token of model `M` that the component `owner` made
/// (nothing is dereferenced).
#[inline]
pub(super) fn lookup_state<M: Model>(token: u64, owner: u64) -> Result<usize, StateLookup> {
    if token == 0 || (token >> KIND_SHIFT) & 1 != Kind::State as u64 {
        return Err(StateLookup::NotLive);
    }
    let slot = slot((token & INDEX_MASK) as usize).ok_or(StateLookup::NotLive)?;
    if slot.token.load(Ordering::Acquire) != token {
        return Err(StateLookup::NotLive);
    }
    let addr = slot.addr.load(Ordering::Acquire);
    let model = slot.model.load(Ordering::Acquire);
    let made_by = slot.owner.load(Ordering::Acquire);
    // still the same token: the fields read belong to it
    if slot.token.load(Ordering::Relaxed) != token || model != model_key::<M>() {
        return Err(StateLookup::NotLive);
    }
    if made_by != owner {
        return Err(StateLookup::Foreign);
    }
    Ok(addr)
}

/// Remove a live state token of model `M` that the component `owner` made; its address,
/// to be freed once.
pub(super) fn unregister_state<M: Model>(token: u64, owner: u64) -> Result<usize, StateLookup> {
    let mut free = TABLE.free.lock().unwrap_or_else(PoisonError::into_inner);
    let addr = lookup_state::<M>(token, owner)?;
    release(&mut free, (token & INDEX_MASK) as usize);
    Ok(addr)
}

/// Remove a live token of model `M` and this kind; its address, to be freed once.
pub(super) fn unregister<M: Model>(token: u64, kind: Kind) -> Option<usize> {
    let mut free = TABLE.free.lock().unwrap_or_else(PoisonError::into_inner);
    let addr = lookup::<M>(token, kind)?;
    let index = (token & INDEX_MASK) as usize;
    release(&mut free, index);
    Some(addr)
}

fn release(free: &mut FreeList, index: usize) {
    if let Some(slot) = slot(index) {
        slot.token.store(0, Ordering::Release);
        free.reusable.push_back(index as u32);
    }
}

/// Remove every live state of model `M` made by the component `owner`; their addresses,
/// to be freed once.
pub(super) fn unregister_states_of<M: Model>(owner: u64) -> Vec<usize> {
    let mut free = TABLE.free.lock().unwrap_or_else(PoisonError::into_inner);
    let mut found = Vec::new();
    for index in 0..free.fresh {
        let Some(slot) = slot(index) else { continue };
        let token = slot.token.load(Ordering::Acquire);
        if token != 0 && slot.owner.load(Ordering::Relaxed) == owner && lookup::<M>(token, Kind::State).is_some() {
            found.push(slot.addr.load(Ordering::Relaxed));
            release(&mut free, index);
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slot_positions_cover_every_index_once() {
        assert_eq!(position(0), (0, 0));
        assert_eq!(position(FIRST_SEGMENT - 1), (0, FIRST_SEGMENT - 1));
        assert_eq!(position(FIRST_SEGMENT), (1, 0));
        assert_eq!(position(3 * FIRST_SEGMENT - 1), (1, 2 * FIRST_SEGMENT - 1));
        assert_eq!(position(3 * FIRST_SEGMENT), (2, 0));
        assert_eq!(position(CAPACITY - 1), (SEGMENTS - 1, (FIRST_SEGMENT << (SEGMENTS - 1)) - 1));
        assert_eq!(position(CAPACITY).0, SEGMENTS, "one past the table is outside every segment");
    }
}
