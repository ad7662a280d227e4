//! The one error type of the multibody crate.

use crate::spatial::Real;

/// Everything that can go wrong when building, loading, checking inputs or factorising.
///
/// Every variant names what went wrong and where (the body, joint, frame, file or quantity).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A body was attached to a parent that does not exist.
    #[error("body `{body}`: unknown parent `{parent}`")]
    UnknownParent {
        /// The body being added.
        body: String,
        /// The parent it named.
        parent: String,
    },
    /// A body, joint or frame name was used twice.
    #[error("duplicate {kind} name `{name}`")]
    DuplicateName {
        /// "body", "joint", "frame" or "loop joint".
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A name that was looked up does not exist.
    #[error("unknown {kind} `{name}`")]
    UnknownName {
        /// "body", "joint", "frame", ...
        kind: &'static str,
        /// The name looked up.
        name: String,
    },
    /// Negative, non-finite or otherwise impossible mass properties.
    #[error("body `{body}`: invalid inertia: {reason}")]
    InvalidInertia {
        /// The body.
        body: String,
        /// What is wrong.
        reason: String,
    },
    /// A joint whose whole subtree has no mass (or no rotational inertia about a revolute axis),
    /// which makes the inertia matrix singular.
    #[error("joint `{joint}`: the subtree it moves has zero {what}, so the inertia matrix is singular")]
    ZeroMassSubtree {
        /// The joint.
        joint: String,
        /// "mass" or "rotational inertia".
        what: &'static str,
    },
    /// A NaN or infinite value in a model parameter or an input.
    #[error("non-finite value in {what} at {at}")]
    NonFinite {
        /// The quantity ("q", "joint origin", "gravity", ...).
        what: &'static str,
        /// Where.
        at: Location,
    },
    /// An index past the end of what it indexes (a row of H, a frame, a body).
    #[error("{what}: index {index} is out of range (there are {len})")]
    IndexOutOfRange {
        /// What is indexed.
        what: &'static str,
        /// The index given.
        index: usize,
        /// How many there are.
        len: usize,
    },
    /// A time step that is not a positive, finite number of seconds.
    #[error("{what}: the time step must be positive and finite, got {value}")]
    NonPositiveStep {
        /// Whose step.
        what: &'static str,
        /// The value given.
        value: Real,
    },
    /// A vector or matrix of the wrong size.
    #[error("{what}: expected length {expected}, got {got}")]
    SizeMismatch {
        /// The argument.
        what: &'static str,
        /// The length the model needs.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A joint parameter that makes no sense (zero-length axis, lower limit above upper, ...).
    #[error("joint `{joint}`: {reason}")]
    InvalidJoint {
        /// The joint.
        joint: String,
        /// What is wrong.
        reason: String,
    },
    /// A frame whose placement makes no sense (a rotation part off the unit circle).
    #[error("frame `{frame}`: {reason}")]
    InvalidFrame {
        /// The frame.
        frame: String,
        /// What is wrong.
        reason: String,
    },
    /// A joint (or a whole file) that does not move in the plane.
    #[error("joint `{joint}` is not planar: {reason}")]
    NotPlanar {
        /// The joint.
        joint: String,
        /// Why.
        reason: String,
    },
    /// A factorisation met a non-positive pivot: the inertia matrix is not positive definite.
    #[error("inertia matrix is singular or indefinite at joint {index} (pivot {pivot:e})")]
    SingularInertia {
        /// The joint index (0-based in q).
        index: usize,
        /// The offending pivot.
        pivot: Real,
    },
    /// The state became non-finite during a simulation.
    #[error("simulation diverged at t = {t}: non-finite {what}")]
    Diverged {
        /// Time of the failure.
        t: Real,
        /// Which quantity.
        what: &'static str,
    },
    /// A URDF file that cannot be read as XML or as URDF (syntax, missing attributes, bad numbers).
    #[error("{file}: malformed URDF: {reason}")]
    UrdfSyntax {
        /// The file (or `<string>`).
        file: String,
        /// The parser's message.
        reason: String,
    },
    /// A xacro file: xacro macros must be expanded first (out of scope).
    #[error(
        "{file}: xacro is out of scope ({reason}); expand it first: `xacro robot.urdf.xacro > robot.urdf`"
    )]
    UrdfXacro {
        /// The file.
        file: String,
        /// What gave it away.
        reason: String,
    },
    /// A URDF link that is malformed (bad inertial, two parents, part of a cycle, duplicate).
    #[error("{file}: link `{link}`: {reason}")]
    UrdfLink {
        /// The file.
        file: String,
        /// The link.
        link: String,
        /// What is wrong.
        reason: String,
    },
    /// A URDF joint that is malformed (unknown parent or child, zero-length axis, bad type, ...).
    #[error("{file}: joint `{joint}`: {reason}")]
    UrdfJoint {
        /// The file.
        file: String,
        /// The joint.
        joint: String,
        /// What is wrong.
        reason: String,
    },
    /// A URDF file whose tree as a whole is malformed (no root, several roots, no links).
    #[error("{file}: {reason}")]
    UrdfTree {
        /// The file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// Assembly could not close a kinematic loop (or satisfy a coupling): Newton's method
    /// stopped with the residual still above the tolerance.
    #[error(
        "loop joint `{loop_joint}` cannot be closed: residual {residual:e} after {iterations} iterations"
    )]
    LoopNotClosed {
        /// The loop joint (or `coupling <joint>`) with the largest final residual.
        loop_joint: String,
        /// The final residual (max norm over all constraint rows).
        residual: Real,
        /// Newton iterations taken.
        iterations: usize,
    },
    /// The constraint rows are linearly dependent at this configuration (rank < rows): a
    /// redundant loop joint, or a configuration where the mechanism itself is singular.
    #[error(
        "redundant constraints: rank {rank} < {rows} rows at loop joint `{loop_joint}` (row {row} depends on the others)"
    )]
    RedundantConstraints {
        /// The loop joint (or `coupling <joint>`) owning the first dependent row.
        loop_joint: String,
        /// That row's index in the constraint vector.
        row: usize,
        /// Numerical rank of K.
        rank: usize,
        /// Number of rows of K.
        rows: usize,
    },
    /// The chosen independent coordinates cannot parametrise the mechanism here (the
    /// dependent block of K is singular, e.g. a four-bar's crank at a toggle position).
    #[error("singular configuration for the independent coordinates at joint `{joint}` (pivot {pivot:e})")]
    SingularConfiguration {
        /// The dependent joint whose pivot vanished.
        joint: String,
        /// The relative pivot.
        pivot: Real,
    },
    /// A state given to a looped model violates its constraints by more than the tolerance.
    #[error("{what} constraint violated at loop joint `{loop_joint}`: residual {residual:e} > {tolerance:e}")]
    ConstraintViolated {
        /// "position" or "velocity".
        what: &'static str,
        /// The loop joint (or `coupling <joint>`) with the largest residual.
        loop_joint: String,
        /// The residual (max norm).
        residual: Real,
        /// The tolerance.
        tolerance: Real,
    },
    /// An I/O failure while writing or reading a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The system's error.
        #[source]
        source: IoSource,
    },
    /// Several joints whose subtrees have no mass (or no rotational inertia about a revolute
    /// axis), all reported at once; [`Error::ZeroMassSubtree`] is the same for a single joint.
    #[error("{}", zero_mass_message(mass, rotational))]
    ZeroMassSubtrees {
        /// Joints whose whole subtree has zero mass (nearest the root first).
        mass: Vec<String>,
        /// Revolute joints whose subtree has mass but zero rotational inertia about the axis.
        rotational: Vec<String>,
    },
    /// A URDF input over one of the loader's caps (nesting depth, file size).
    #[error("{file}: line {line}: {what} is over the limit of {limit}; raise it with {option}")]
    UrdfLimit {
        /// The file (or `<string>`).
        file: String,
        /// The line where the limit was reached (1-based).
        line: u64,
        /// What exceeded the cap (the nesting depth reached, or the file size).
        what: String,
        /// The cap.
        limit: u64,
        /// How to raise it (the `LoadOptions` field and the command-line flag).
        option: &'static str,
    },
    /// A loader option out of its range (NaN density, tolerance above 0.1, a zero cap, a joint
    /// locked twice, ...).
    #[error("invalid option {option}: {reason}")]
    InvalidOption {
        /// The option (`density`, `tolerance`, `locks`, ...).
        option: String,
        /// What is wrong.
        reason: String,
    },
    /// URDF joints that move subtrees without mass, all reported at once with the `--lock`
    /// arguments that weld them.
    #[error("{file}: {}", massless_message(joints))]
    UrdfMasslessSubtrees {
        /// The file.
        file: String,
        /// Every moving joint whose subtree has zero mass, in file order, with the value it can
        /// be locked at (0, or its nearest position limit).
        joints: Vec<(String, Real)>,
    },
    /// A state outside a joint's limits where one inside them is needed (the initial state of a
    /// simulation that enforces the limits).
    #[error("joint `{joint}`: {what} {value} outside its limits [{lower}, {upper}]")]
    OutsideLimits {
        /// The joint.
        joint: String,
        /// "position" or "velocity".
        what: &'static str,
        /// The value given.
        value: Real,
        /// The lower limit (`-velocity` for a velocity).
        lower: Real,
        /// The upper limit.
        upper: Real,
    },
    /// A function that reuses the poses in a `Data` was given the token of other poses (an
    /// earlier computation, or another `Data`).
    #[error(
        "{what}: the poses in this Data are not those of the token (computed again since, or another Data's)"
    )]
    StalePoses {
        /// The function.
        what: &'static str,
    },
    /// The joint-limit stops found no state within the limits (limits that the mechanism's
    /// kinematics cannot satisfy together).
    #[error("joint `{joint}`: the limit stop cannot be resolved: {reason}")]
    LimitStop {
        /// The joint.
        joint: String,
        /// Why.
        reason: String,
    },
}

fn massless_message(joints: &[(String, Real)]) -> String {
    let names: Vec<&str> = joints.iter().map(|(j, _)| j.as_str()).collect();
    format!(
        "{} `{}` move{} subtrees with zero mass (the inertia matrix would be singular); weld them with `{}` or with --lock-massless (LoadOptions::lock_massless)",
        if names.len() == 1 { "joint" } else { "joints" },
        names.join("`, `"),
        if names.len() == 1 { "s" } else { "" },
        lock_arguments(joints)
    )
}

/// The `--lock` arguments that weld the given joints at the given values.
pub(crate) fn lock_arguments(joints: &[(String, Real)]) -> String {
    joints.iter().map(|(j, v)| format!("--lock {j}={v}")).collect::<Vec<_>>().join(" ")
}

fn zero_mass_message(mass: &[String], rotational: &[String]) -> String {
    let list = |v: &[String]| format!("`{}`", v.join("`, `"));
    let mut parts = Vec::new();
    if !mass.is_empty() {
        parts.push(format!("joints {} move subtrees with zero mass", list(mass)));
    }
    if !rotational.is_empty() {
        parts.push(format!(
            "revolute joints {} move subtrees with zero rotational inertia about their axes",
            list(rotational)
        ));
    }
    format!("{}, so the inertia matrix is singular", parts.join("; "))
}

/// Where a bad value is: an entry of an argument, or a named part of the model.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Location {
    /// Entry `i` of a vector argument (for a vector over the joints, the q index).
    Index(usize),
    /// Entry `(row, col)` of a matrix argument.
    Entry {
        /// The row.
        row: usize,
        /// The column.
        col: usize,
    },
    /// A joint, by name.
    Joint(String),
    /// A body, by name.
    Body(String),
    /// A link (a body or a link welded to one), by name.
    Link(String),
    /// A frame, by name.
    Frame(String),
    /// A loop joint, by name.
    LoopJoint(String),
    /// The model as a whole (its gravity, say).
    Model,
    /// An argument of a function, by name.
    Argument(&'static str),
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::Index(i) => write!(f, "index {i}"),
            Location::Entry { row, col } => write!(f, "row {row}, column {col}"),
            Location::Joint(n) => write!(f, "joint `{n}`"),
            Location::Body(n) => write!(f, "body `{n}`"),
            Location::Link(n) => write!(f, "link `{n}`"),
            Location::Frame(n) => write!(f, "frame `{n}`"),
            Location::LoopJoint(n) => write!(f, "loop joint `{n}`"),
            Location::Model => write!(f, "the model"),
            Location::Argument(n) => write!(f, "argument `{n}`"),
        }
    }
}

/// The system's error behind [`Error::Io`], shared so that the error stays `Clone`; two are
/// equal when their kinds and messages are.
#[derive(Debug, Clone)]
pub struct IoSource(pub std::sync::Arc<std::io::Error>);

impl From<std::io::Error> for IoSource {
    fn from(e: std::io::Error) -> Self {
        IoSource(std::sync::Arc::new(e))
    }
}

impl PartialEq for IoSource {
    fn eq(&self, other: &Self) -> bool {
        self.0.kind() == other.0.kind() && self.0.to_string() == other.0.to_string()
    }
}

impl std::fmt::Display for IoSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for IoSource {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&*self.0)
    }
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl std::fmt::Display, source: std::io::Error) -> Self {
        Error::Io { path: path.to_string(), source: source.into() }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) use crate::check::vector as check_vec;
