//! Falls: what counts as one ([`FallCriteria`]), what happened ([`FallKind`], [`Fall`]), and
//! the check at every recorded sample of a run.
//!
//! At a sample with the support reaction `f` (the force across the support joint, world axes)
//! and the poses of the state:
//!
//! 1. a link in the ground: the lowest point of every link shape but the stance link's against
//!    the ground half-space `y <= y_support` ([`geometry::nearest_to_ground`]; a capsule's or a
//!    disc's in closed form, the lower of its end points or its centre less the radius, as
//!    parry's bounding box gives it); a shape deeper than the tolerance is a fall (checked
//!    first: the lift-off or slip it causes is its consequence);
//! 2. the foot lifts: `f_y < 0` (or not a number);
//! 3. the foot slips: `|f_x| / f_y` beyond the friction coefficient, when one is given.
//!
//! The runner adds the falls that are not a sample's: a controller error (D or Y1 near zero), a
//! non-finite state or recorded quantity.
//!
//! Cost: O(shapes) contact queries per sample (none without `ground_contact`), O(1) otherwise.

use planar_multibody::geometry::{self, Ground, LinkShape, RobotGeometry};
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

/// The body the stance link is on, whose contact with the ground is the support.
const STANCE: usize = 1;

/// How a shape's lowest point is found: in closed form from at most two points in body
/// coordinates (a capsule's end points, a disc's centre) less a radius, or by parry's bounding
/// box for any other shape.
#[derive(Clone, Copy, Debug)]
enum Lowest {
    Points { body: usize, ends: [[Real; 2]; 2], radius: Real },
    Parry,
}

impl Lowest {
    fn of(s: &LinkShape) -> Self {
        let at = |p: [Real; 2]| s.shape_x_body.inv_apply_point(p);
        if let Some(c) = s.shape.as_capsule() {
            let (a, b) = (c.segment.a, c.segment.b);
            Lowest::Points { body: s.body, ends: [at([a.x, a.y]), at([b.x, b.y])], radius: c.radius }
        } else if let Some(b) = s.shape.as_ball() {
            let o = s.shape_x_body.r;
            Lowest::Points { body: s.body, ends: [o, o], radius: b.radius }
        } else {
            Lowest::Parry
        }
    }
}

/// The ground-contact check of a run: the link shapes, their closed forms, and the support's
/// height at the start.
#[derive(Clone, Debug)]
pub(crate) struct GroundCheck {
    shapes: RobotGeometry,
    lowest: Vec<Lowest>,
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
        let lowest = shapes.shapes.iter().map(Lowest::of).collect();
        GroundCheck { shapes, lowest, support_y }
    }

    /// [`geometry::nearest_to_ground`] of the shapes off the stance link, with the closed forms:
    /// the first shape of least signed height above `ground` and that height.
    fn nearest(&self, data: &Data, ground: &Ground) -> Option<(usize, Real)> {
        let mut best: Option<(usize, Real)> = None;
        let poses = data.x_world();
        for (k, (s, low)) in self.shapes.shapes.iter().zip(&self.lowest).enumerate() {
            if s.body == STANCE {
                continue;
            }
            let d = match *low {
                Lowest::Points { body, ends: [a, b], radius } => {
                    let x = &poses[body];
                    let (ya, yb) = (x.inv_apply_point(a)[1], x.inv_apply_point(b)[1]);
                    ya.min(yb) - radius - ground.height
                }
                Lowest::Parry => s.height_above(data, ground),
            };
            if best.is_none_or(|(_, b)| d < b) {
                best = Some((k, d));
            }
        }
        best
    }

    /// The link shape deepest below the support's height, as a fall when it is deeper than
    /// `tolerance` (`data` holds the poses of the state).
    fn contact(&self, data: &Data, tolerance: Real) -> Option<FallKind> {
        let ground = Ground { height: self.support_y };
        let (k, d) = self.nearest(data, &ground)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use planar_multibody::urdf::{self, LoadOptions};
    use planar_multibody::{forward_kinematics, models};

    /// The closed forms against parry's bounding boxes ([`geometry::nearest_to_ground`]): the
    /// same shape and its height to 1e-14, on a URDF biped's collision shapes (rectangles,
    /// capsules and discs on offset, rotated frames) and on skeletons with and without a radius,
    /// at many poses.
    #[test]
    fn closed_forms_match_parry() {
        let p = format!("{}/../../tests/data/biped.urdf", env!("CARGO_MANIFEST_DIR"));
        let (biped, report) =
            urdf::load(&p, &LoadOptions { lock_nonplanar: true, ..LoadOptions::default() }).unwrap();
        let pendulum = models::triple_pendulum();
        let cases = [
            (biped.clone(), Some(report.geometry.clone())),
            (biped, None),
            (pendulum.clone(), Some(geometry::skeleton(&pendulum, 0.03))),
            (pendulum, None),
        ];
        let mut closed = 0;
        for (model, shapes) in &cases {
            let check = GroundCheck::new(model, shapes.as_ref(), 0.05);
            closed += check.lowest.iter().filter(|l| matches!(l, Lowest::Points { .. })).count();
            let mut d = Data::new(model);
            for s in 0..20 {
                let q: Vec<Real> =
                    (0..model.nv()).map(|j| 2.5 * ((1 + 3 * j + 7 * s) as Real * 0.37).sin()).collect();
                forward_kinematics(model, &mut d, &q).unwrap();
                let ground = Ground { height: check.support_y };
                let want = geometry::nearest_to_ground(&check.shapes, &d, &ground, &[STANCE]).unwrap();
                let got = check.nearest(&d, &ground).unwrap();
                assert_eq!(got.0, want.0, "state {s}: {got:?} vs {want:?}");
                assert!((got.1 - want.1).abs() < 1e-14, "state {s}: {got:?} vs {want:?}");
            }
        }
        assert!(closed >= 8, "the closed forms are exercised ({closed})");
    }
}
