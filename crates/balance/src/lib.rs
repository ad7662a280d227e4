//! # planar-balance
//!
//! Featherstone's planar balance model and four-term controller ("A New Simple Model of
//! Balancing in the Plane", ISRR 2015), for any planar robot standing on one passive revolute
//! support joint, with any user-chosen actuation mapping G.
//!
//! - [`BalanceSystem`] wraps a [`planar_multibody::Model`], the support joint and G, and adds
//!   the fictitious prismatic joint 0 of eq. 7 internally;
//! - [`gains::plant_gains`] gives the [`PlantGains`] (eqs. 5, 8-12, 16-25, 35-40) in O(n), from
//!   the system, a [`Workspace`] of buffers and the state;
//! - [`Controller`] is eq. 26 with pole placement (eqs. 28-30), the feed-forward of eqs. 31, 32,
//!   41, a PD law for the other motions y3, and the torques of eqs. 42-43;
//! - [`BalanceSystem::with_loops`] composes the loop projection of a mechanism with kinematic
//!   loops with G (section 4); [`robots::four_bar_knee`] is an example;
//! - [`lqr`] is a baseline beside the paper's controller: the plant linearised about a balanced
//!   pose, the gain from the Riccati equation ([`riccati::care`]), a tracking law of the
//!   commanded joints ([`Controller::with_lqr`]).
//!
//! See `docs/balance.md` for the model in this crate's words and a worked example.
#![warn(missing_docs)]

pub mod atlas;
pub mod commands;
pub mod controller;
pub mod error;
pub mod experiment;
pub mod gains;
pub mod lqr;
pub mod mapping;
pub mod plant;
pub mod riccati;
pub mod robots;
pub mod system;

pub use controller::{
    Controller, Diagnostics, FeedForward, Gains, GroundReaction, LowPass, Output, Poles, Reference, Settings,
    Y1Dot, closed_loop_matrix,
};
pub use error::{Error, Result};
pub use gains::{PlantGains, TimeConstant, Tolerances, Workspace, plant_gains};
pub use mapping::Mapping;
pub use system::BalanceSystem;

/// The names most programs use, for one glob import: `use planar_balance::prelude::*;` (the
/// balance system, the controller and its settings, the commands, the experiment), without
/// `Error` and `Result`, which would shadow the standard library's.
pub mod prelude {
    pub use crate::commands::{Command, Segment, Shape};
    pub use crate::experiment::{Experiment, ExperimentSpec, Record, Summary, TraceStore};
    pub use crate::{
        BalanceSystem, Controller, FeedForward, Mapping, PlantGains, Poles, Reference, Settings,
        TimeConstant, Y1Dot,
    };
}
