//! [`CountingAlloc`]: the system allocator counting each thread's allocations, for the
//! tests and benchmarks that prove a hot path allocates nothing. No part of an FMU.
//!
//! Owns: the allocator and its thread-local counter. Must not touch: anything of the FMI
//! calls.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    /// Heap allocations made by this thread through [`CountingAlloc`].
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// The system allocator, counting the allocations (alloc, alloc_zeroed, realloc) of each
/// thread: for tests and benchmarks that prove a hot path does not allocate. It is no
/// part of an FMU: a program (or a test binary) installs it with
/// `#[global_allocator] static A: CountingAlloc = CountingAlloc;` and reads
/// [`counted_allocations`].
pub struct CountingAlloc;

fn count_allocation() {
    // `try_with`: the slot may be gone while the thread exits
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

// SAFETY: every call is forwarded unchanged to `System`; the counter is a const-initialized
// thread-local `Cell<u64>` without destructor, whose access never allocates.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_allocation();
        // SAFETY: forwarded contract.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_allocation();
        // SAFETY: forwarded contract.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded contract.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_allocation();
        // SAFETY: forwarded contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations the calling thread made through [`CountingAlloc`] so far (0 when it is not
/// the global allocator).
pub fn counted_allocations() -> u64 {
    ALLOCATIONS.try_with(Cell::get).unwrap_or(0)
}
