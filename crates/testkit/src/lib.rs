//! Test helpers of the `planar` workspace (a dev-dependency only): a counting allocator, and
//! text mutations for fuzzing ([`fuzz`]).
//!
//! [`Counting`] is a global allocator that forwards to the system allocator and counts, per
//! thread, the allocations and reallocations made: the proof that a hot path allocates nothing.
//! A test binary installs it with
//!
//! ```text
//! #[global_allocator]
//! static GLOBAL: planar_testkit::Counting = planar_testkit::Counting;
//! ```
//!
//! and measures a closure with [`allocations`]. The count is per thread, so tests running beside
//! each other (and the test harness itself) do not count in one another's measurements.
// A global allocator is an unsafe trait: this crate is the one place of the workspace that
// implements it, for tests.
#![allow(unsafe_code)]

pub mod fuzz;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    // `try_with`: the allocator may be called while the thread-local is being torn down
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

/// The counting global allocator (install it with `#[global_allocator]`).
pub struct Counting;

// SAFETY: every method forwards to `System` with the caller's arguments, so `System`'s
// guarantees hold; the only addition is a thread-local counter that does not allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: the caller's contract is `System.alloc`'s.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` through this allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: as for `dealloc`, and the caller's contract on `new_size`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations (and reallocations) made by this thread so far, when [`Counting`] is installed.
pub fn count() -> usize {
    ALLOCS.with(|c| c.get())
}

/// Runs `f` and returns how many allocations it made on this thread, with its result.
pub fn allocations<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = count();
    let r = f();
    (count() - before, r)
}
