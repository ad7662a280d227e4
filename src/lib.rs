//! # planar
//!
//! Facade of the workspace: the planar multibody engine ([`multibody`]) and Featherstone's
//! balance model and controller ([`balance`]).
#![warn(missing_docs)]

pub use planar_balance as balance;
pub use planar_multibody as multibody;

pub mod output;
pub mod report;
pub mod scenario;
