//! # planar
//!
//! Facade of the workspace: the planar multibody engine ([`multibody`]) and Featherstone's
//! balance model and controller ([`balance`]).
#![warn(missing_docs)]

// the command-line modules name this crate `planar`, as the binary does
extern crate self as planar;

pub use planar_balance as balance;
pub use planar_multibody as multibody;

/// Everything most programs use from both crates, for one glob import:
/// `use planar::prelude::*;` (without `Error` and `Result`).
pub mod prelude {
    pub use planar_balance::prelude::*;
    pub use planar_multibody::prelude::*;
}

pub mod atlas;
pub mod cli;
pub mod output;
pub mod report;
pub mod scenario;

/// The README's code runs as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
