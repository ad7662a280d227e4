//! Falls: what counts as one ([`FallCriteria`]), what happened ([`FallKind`], [`Fall`]), and
//! the check at every recorded sample of a run.
//!
//! At a sample with the support reaction `f` (the force across the support joint, world axes)
//! and the poses of the state:
//!
//! 1. a link in the ground: the lowest point of every link shape but the stance link's against
//!    the ground half-space `y <= y_support` ([`geometry::nearest_to_ground`], prepared once as a
//!    [`geometry::GroundQuery`]; a capsule's or a disc's in closed form); a shape deeper than
//!    the tolerance is a fall (checked first: the
//!    lift-off or slip it causes is its consequence);
//! 2. the foot lifts: `f_y < 0` (or not a number);
//! 3. the foot slips: `|f_x| / f_y` beyond the friction coefficient, when one is given.
//!
//! The runner adds the falls that are not a sample's: a controller error (D or Y1 near zero), a
//! non-finite state or recorded quantity.
//!
//! Cost: O(shapes) contact queries per sample (none without `ground_contact`), O(1) otherwise.

use planar_multibody::geometry::{self, Ground, RobotGeometry};
use planar_multibody::{Data, Model, Real};

/// The criteria of a fall; [`FallCriteria::default`] gives the value named in each field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallCriteria {
    /// Friction coefficient at the support (None: slipping is not checked; the default).
    pub friction: Option<Real>,
    /// Check that no body point goes below the support's height (default true).
    pub ground_contact: bool,
    /// A point counts as touching when it is this far below the support (m; default `1e-6`).
    pub ground_tolerance: Real,
    /// Stop the simulation at the first fall (default true).
    pub stop: bool,
}

impl Default for FallCriteria {
    fn default() -> Self {
        FallCriteria { friction: None, ground_contact: true, ground_tolerance: 1e-6, stop: true }
    }
}

/// Why the robot fell (or the run stopped).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum FallKind {
    /// The vertical support reaction went below zero: the foot lifts.
    LiftOff {
        /// The vertical reaction (N).
        reaction_y: Real,
    },
    /// The needed friction coefficient exceeded the available one: the foot slips.
    Slip {
        /// `|f_x| / f_y`.
        needed: Real,
        /// The coefficient available.
        available: Real,
    },
    /// A body point other than the support went below the support's height.
    GroundContact {
        /// The link (body name, or the URDF link of the shape).
        body: String,
        /// The lowest point's height relative to the support (m; negative: below it).
        height: Real,
    },
    /// The controller failed (D or Y1 near zero: no balancing is possible there).
    Controller {
        /// Its message.
        message: String,
    },
    /// The state stopped being finite.
    Diverged,
    /// A recorded quantity stopped being finite (the row is not recorded).
    NonFinite {
        /// The trace column.
        quantity: String,
    },
}

impl std::fmt::Display for FallKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FallKind::LiftOff { reaction_y } => {
                write!(f, "the foot lifts off (vertical reaction {reaction_y:.4} N)")
            }
            FallKind::Slip { needed, available } => {
                write!(f, "the foot slips (friction needed {needed:.4} > available {available})")
            }
            FallKind::GroundContact { body, height } => {
                write!(f, "body `{body}` touches the ground ({height:.4} m below the support)")
            }
            FallKind::Controller { message } => write!(f, "controller failure: {message}"),
            FallKind::Diverged => write!(f, "the simulation diverged"),
            FallKind::NonFinite { quantity } => {
                write!(f, "the simulation diverged: `{quantity}` is not finite")
            }
        }
    }
}

/// A fall with its time.
#[derive(Clone, Debug, PartialEq)]
pub struct Fall {
    /// Time (s).
    pub t: Real,
    /// What happened.
    pub kind: FallKind,
    /// The velocity gain of y2 at the last controller evaluation before the fall (m/rad): a
    /// value near zero says why (eq. 23).
    pub gv_y2: Real,
}

/// The ground-contact check of a run: the link shapes and the support's height at the start.
#[derive(Clone, Debug)]
pub(crate) struct GroundCheck {
    shapes: RobotGeometry,
    /// The query over the shapes but the stance link's, prepared once.
    query: geometry::GroundQuery,
    support_y: Real,
}

impl GroundCheck {
    /// The shapes of `geometry` (a URDF's collision shapes, say), or the model's skeleton, and
    /// the ground at the support's height `support_y`.
    pub(crate) fn new(model: &Model, geometry: Option<&RobotGeometry>, support_y: Real) -> Self {
        let shapes = match geometry {
            Some(g) => g.for_contact(model, 0.0),
            None => geometry::skeleton(model, 0.0),
        };
        let query = geometry::GroundQuery::new(&shapes, &[1]);
        GroundCheck { shapes, query, support_y }
    }

    /// The link shape deepest below the support's height, as a fall when it is deeper than
    /// `tolerance` (`data` holds the poses of the state).
    fn contact(&self, data: &Data, tolerance: Real) -> Option<FallKind> {
        let ground = Ground { height: self.support_y };
        let (k, d) = self.query.nearest(data, &ground)?;
        (d < -tolerance)
            .then(|| FallKind::GroundContact { body: self.shapes.shapes[k].link.clone(), height: d })
    }
}

/// The fall at a sample, if any (the module's listing): `reaction_y` is the vertical support
/// reaction, `friction` the needed coefficient, `data` holds the poses of the state.
pub(crate) fn detect(
    criteria: &FallCriteria,
    ground: &GroundCheck,
    data: &Data,
    reaction_y: Real,
    friction: Real,
) -> Option<FallKind> {
    if let Some(k) =
        criteria.ground_contact.then(|| ground.contact(data, criteria.ground_tolerance)).flatten()
    {
        Some(k)
    } else if reaction_y.is_nan() || reaction_y < 0.0 {
        Some(FallKind::LiftOff { reaction_y })
    } else {
        criteria
            .friction
            .filter(|mu| friction.is_nan() || friction > *mu)
            .map(|mu| FallKind::Slip { needed: friction, available: mu })
    }
}
