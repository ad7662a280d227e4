//! The one error type of the balance crate.

use planar_multibody::Real;

/// Everything that can go wrong when building a balance system, choosing its mapping and
/// gains, or evaluating the plant model and the controller.
///
/// Every variant names what went wrong and where (the joint, the quantity, the value found).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An error of the multibody engine, and the input checks both crates share (a vector of the
    /// wrong size, a non-finite value, an index out of range: [`planar_multibody::check`]).
    #[error(transparent)]
    Model(#[from] planar_multibody::Error),
    /// The support joint (the paper's joint 1) is not a revolute joint.
    #[error("support joint `{joint}` is not revolute: the point of support must be a pin")]
    SupportNotRevolute {
        /// The joint named as the support.
        joint: String,
    },
    /// The support joint is not attached to the fixed base.
    #[error("support joint `{joint}` is not on the fixed base (its parent is body `{parent}`)")]
    SupportNotOnBase {
        /// The joint named as the support.
        joint: String,
        /// The body it hangs on.
        parent: String,
    },
    /// A body does not descend from the support joint, so the robot does not stand on it alone.
    #[error("support joint `{joint}` is not an ancestor of body `{body}`")]
    SupportNotAncestor {
        /// The joint named as the support.
        joint: String,
        /// A body outside its subtree.
        body: String,
    },
    /// The model has kinematic loops or couplings: build it with [`crate::BalanceSystem::with_loops`].
    #[error(
        "model has {rows} loop-constraint rows: use BalanceSystem::with_loops and name the independent joints"
    )]
    HasLoops {
        /// Number of constraint rows.
        rows: usize,
    },
    /// The support joint is part of a kinematic loop (the appendix: `p_1 = L` needs a joint in no
    /// loop), or is not an independent coordinate.
    #[error("support joint `{joint}` is in a kinematic loop or constraint (`{constraint}`)")]
    SupportInLoop {
        /// The support joint.
        joint: String,
        /// The loop joint or coupling that involves it.
        constraint: String,
    },
    /// The independent actuated joints named for a mechanism with kinematic loops
    /// ([`crate::BalanceSystem::with_loops`]) are not a set of coordinates for it: one is named
    /// twice, the support is among them, or they are fewer (or, at a state, other) than its
    /// degrees of freedom less one.
    #[error("independent actuated joints {names:?}: {reason}")]
    BadIndependent {
        /// The names given.
        names: Vec<String>,
        /// What is wrong.
        reason: String,
    },
    /// The model has no joint besides the support: nothing can balance it.
    #[error("model has no actuated joint besides the support joint `{joint}`")]
    NoActuatedJoints {
        /// The support joint.
        joint: String,
    },
    /// Gravity is not along -y: the paper's eqs. 2, 17 and 18 hold only in that frame.
    #[error("gravity {gravity:?} is not along -y (eqs. 2, 17, 18 need g = [0, -g] with g > 0)")]
    GravityNotVertical {
        /// The model's gravity vector.
        gravity: [Real; 2],
    },
    /// The mapping G has the wrong shape for the model's actuated joints.
    #[error("mapping G: expected {expected} x {expected} (actuated joints), got {rows} x {cols}")]
    MappingSize {
        /// Number of actuated joints.
        expected: usize,
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
    },
    /// The mapping G is singular (or numerically so): [y2; y3] would not be coordinates.
    #[error("mapping G is singular: reciprocal condition number {rcond:e}")]
    SingularMapping {
        /// Estimate of 1 / cond_1(G) (0 for an exactly singular G).
        rcond: Real,
    },
    /// D (eq. 12) is zero: the balancing motion y2 has no velocity gain (eq. 23), so it cannot
    /// move the centre of mass horizontally and the robot cannot balance in this configuration.
    #[error(
        "D = {d:e} is near zero (velocity gain Gv = {gv:e} m): y2 cannot move the centre of mass, \
         the robot cannot balance in this configuration (eqs. 12, 23)"
    )]
    NoVelocityGain {
        /// D of eq. 12.
        d: Real,
        /// Gv of eq. 23.
        gv: Real,
    },
    /// Y1 (eq. 11) is zero, i.e. the centre of mass is level with the support (c_y = 0): the
    /// characteristic polynomial (eq. 28) has a root at 0 whatever the gains.
    #[error("Y1 = {y1:e} is near zero (c_y = {cy:e} m): no gains can place the poles (eqs. 28, 30)")]
    ZeroY1 {
        /// Y1 of eq. 11.
        y1: Real,
        /// Height of the centre of mass above the support.
        cy: Real,
    },
    /// The requested poles or polynomial do not describe a real fourth-order polynomial.
    #[error("invalid poles: {reason}")]
    InvalidPoles {
        /// What is wrong.
        reason: String,
    },
    /// A controller setting outside its domain (a non-positive time constant, ...).
    #[error("invalid setting {what} = {value}: {reason}")]
    InvalidSetting {
        /// The setting.
        what: &'static str,
        /// The value given.
        value: Real,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A command segment with a non-finite time or parameter (`index` 0 with `what` "initial
    /// value" for the command's initial value).
    #[error("command segment {index}: non-finite {what}")]
    CommandNonFinite {
        /// Segment index (0-based).
        index: usize,
        /// Which parameter.
        what: &'static str,
    },
    /// A command segment that ends before it starts.
    #[error("command segment {index}: end {end} is before start {start}")]
    CommandReversed {
        /// Segment index.
        index: usize,
        /// Its start.
        start: Real,
        /// Its end.
        end: Real,
    },
    /// Command segments that overlap or are out of order.
    #[error("command segment {index} starts at {start}, before the previous segment ends at {previous_end}")]
    CommandOverlap {
        /// Segment index.
        index: usize,
        /// Its start.
        start: Real,
        /// The end of the segment before it.
        previous_end: Real,
    },
    /// A sine with a non-positive period, or a ramp or smooth segment of zero length.
    #[error("command segment {index}: {reason}")]
    CommandInvalid {
        /// Segment index.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// An invalid setting of an experiment (its spec, its balanced start, its model error).
    #[error("experiment setting `{what}`: {reason}")]
    ExperimentSetting {
        /// The setting.
        what: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// A matrix given to the Riccati solver ([`crate::riccati::care`]) has the wrong size, is not
    /// finite, or `Q` or `R` is not symmetric, or `R` is not positive definite.
    #[error("Riccati input `{what}`: {reason}")]
    RiccatiInput {
        /// Which matrix (`A`, `B`, `Q`, `R`).
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The Riccati equation has no stabilising solution: an unstable mode that the inputs do
    /// not reach, or one that the cost does not see, or a Hamiltonian eigenvalue on the
    /// imaginary axis.
    #[error("the linearised system is not stabilisable with these weights: {reason}")]
    NotStabilisable {
        /// What the solver found.
        reason: String,
    },
    /// The Riccati iteration did not converge, or its answer does not satisfy the equation well
    /// enough.
    #[error(
        "the Riccati solver did not converge after {iterations} iterations (relative residual {residual:e})"
    )]
    RiccatiNotConverged {
        /// Iterations done.
        iterations: usize,
        /// The relative residual (or the last relative change of the iteration) reached.
        residual: Real,
    },
}

impl Error {
    /// The segment index of a command error (`None` for every other error).
    pub fn command_segment(&self) -> Option<usize> {
        match self {
            Error::CommandNonFinite { index, .. }
            | Error::CommandReversed { index, .. }
            | Error::CommandOverlap { index, .. }
            | Error::CommandInvalid { index, .. } => Some(*index),
            _ => None,
        }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
