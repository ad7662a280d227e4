//! The checks of inputs that every crate of the workspace makes the same way: a vector of the
//! model's length with finite entries, a finite number, a positive time step.

use crate::error::{Error, Location, Result};
use crate::spatial::Real;

/// `v` has `expected` entries, all finite; else [`Error::SizeMismatch`] or [`Error::NonFinite`]
/// naming `what` and the first bad index.
#[inline]
pub fn vector(what: &'static str, v: &[Real], expected: usize) -> Result<()> {
    if v.len() != expected {
        return Err(Error::SizeMismatch { what, expected, got: v.len() });
    }
    // the test without the index, which only the error needs
    if all_finite(v) {
        return Ok(());
    }
    let i = v.iter().position(|x| !x.is_finite()).unwrap_or_default();
    Err(Error::NonFinite { what, at: Location::Index(i) })
}

/// Whether every entry of `v` is finite, tested without an early exit so that it vectorises (a
/// compare and an AND per pair of entries instead of a branch each).
#[inline]
pub fn all_finite(v: &[Real]) -> bool {
    v.iter().fold(true, |ok, x| ok & x.is_finite())
}

/// `x` is finite; else [`Error::NonFinite`] naming `what` at `at`.
#[inline]
pub fn finite(what: &'static str, x: Real, at: impl FnOnce() -> Location) -> Result<()> {
    if x.is_finite() { Ok(()) } else { Err(Error::NonFinite { what, at: at() }) }
}

/// `h` is a positive, finite time step; else [`Error::NonPositiveStep`] naming `what`.
#[inline]
pub fn step(what: &'static str, h: Real) -> Result<()> {
    if h > 0.0 && h.is_finite() { Ok(()) } else { Err(Error::NonPositiveStep { what, value: h }) }
}

/// `index < len`; else [`Error::IndexOutOfRange`] naming `what`.
#[inline]
pub fn index(what: &'static str, index: usize, len: usize) -> Result<()> {
    if index < len { Ok(()) } else { Err(Error::IndexOutOfRange { what, index, len }) }
}
