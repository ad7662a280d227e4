//! Closed-loop balance experiments: the real robot under forward dynamics with the balance
//! controller and the y3 controller in the loop (the paper's section 5).
//!
//! The plant is the user's model without the fictitious joint 0 (the support joint is a passive
//! revolute joint on the base); its accelerations come from the articulated-body algorithm
//! (RBDA table 7.1), or for a mechanism with loop joints from the projected constrained
//! dynamics of RBDA chapter 8 with the state projected back onto the constraints after every
//! step ([`crate::plant`]). The controller ([`crate::Controller`], eqs. 26, 30-32, 41-43) sees a
//! *measured* state, optionally with seeded Gaussian noise, and may be built on a model whose
//! masses and lengths differ from the plant's (model error).
//!
//! The modules, in the order of a run:
//!
//! 1. [`spec`]: what defines a run ([`ExperimentSpec`] and its parts, with their defaults), a
//!    balanced start and the perturbed model of a model error;
//! 2. [`run`](mod@run): the stepping ([`Experiment`]: classical RK4 of
//!    [`planar_multibody::integrate`] with the controller at every stage or at the samples of a
//!    zero-order hold, the effort limits of [`planar_multibody::actuation`], the plant's
//!    projection and limit stops, the comparison run without feed-forward in lockstep);
//! 3. [`trace`]: the recorded rows, how many a run keeps, and the summary accumulated row by
//!    row;
//! 4. [`falls`]: the fall criteria and their check at every recorded row.
//!
//! Cost per step: 4 controller calls (continuous; O(n) each) or `h * rate` of them and 4 ABA passes
//! (O(n); a tree's first one gives the support reaction; a looped plant's reaction is one RNEA),
//! twice with the comparison. After [`Experiment::new`] nothing is
//! allocated per step.

pub mod falls;
pub mod run;
pub mod spec;
pub mod trace;

pub use falls::{Fall, FallCriteria, FallKind};
pub use run::{Experiment, run};
pub use spec::{
    ControlLaw, ControlMode, ExperimentSpec, MappingSwitch, ModelError, SensorNoise, balance_support_angle,
    perturbed_model,
};
pub use trace::{
    LimitContact, MAX_LIMIT_CONTACTS, Record, SegmentSummary, Summary, Trace, TraceStore, Warning, window,
};
