//! Test helpers of the `planar` workspace (a dev-dependency only): a counting allocator, a
//! seeded random generator ([`SplitMix64`]) and text mutations for fuzzing ([`fuzz`]).
//!
//! [`Counting`] is a global allocator that forwards to the system allocator and counts, per
//! thread, the allocations and reallocations made and the bytes they asked for: the proof that a
//! hot path allocates nothing, and the size of a structure's heap.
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
    static BYTES: Cell<usize> = const { Cell::new(0) };
}

fn bump(bytes: usize) {
    // `try_with`: the allocator may be called while the thread-locals are being torn down
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
    let _ = BYTES.try_with(|c| c.set(c.get() + bytes));
}

/// The counting global allocator (install it with `#[global_allocator]`).
pub struct Counting;

// SAFETY: every method forwards to `System` with the caller's arguments, so `System`'s
// guarantees hold; the only addition is a thread-local counter that does not allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump(layout.size());
        // SAFETY: the caller's contract is `System.alloc`'s.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` through this allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump(new_size);
        // SAFETY: as for `dealloc`, and the caller's contract on `new_size`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations (and reallocations) made by this thread so far, when [`Counting`] is installed.
pub fn count() -> usize {
    ALLOCS.with(|c| c.get())
}

/// Bytes asked for by this thread's allocations and reallocations so far (a reallocation counts
/// its new size), when [`Counting`] is installed.
pub fn bytes() -> usize {
    BYTES.with(|c| c.get())
}

/// Runs `f` and returns how many allocations it made on this thread, with its result.
pub fn allocations<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = count();
    let r = f();
    (count() - before, r)
}

/// SplitMix64 (G. L. Steele, D. Lea, C. H. Flood, "Fast splittable pseudorandom number
/// generators", OOPSLA 2014): the seeded generator of the tests and benches, so that a failure
/// reproduces from its seed.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)` (53 random bits).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// `n` values uniform in `[lo, hi)`.
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_reference_values() {
        // the first outputs for seed 1234567 of the generator's published reference code
        let mut r = SplitMix64(1234567);
        assert_eq!(r.next_u64(), 6457827717110365317);
        assert_eq!(r.next_u64(), 3203168211198807973);
        let x = r.uniform(-2.0, 3.0);
        assert!((-2.0..3.0).contains(&x));
        assert!(r.below(7) < 7);
    }
}
