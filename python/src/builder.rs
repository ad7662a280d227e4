//! `planar.JointSpec` and `planar.ModelBuilder`: composing a planar kinematic tree in code, as
//! the engine's `ModelBuilder` does.
//!
//! A `JointSpec` is an immutable value (its `at` and `at_pose` return a new one); every method
//! of `ModelBuilder` that changes it returns the builder itself, so that calls chain, and
//! `build()` returns the `Model`. Inertias are given as a mass, a centre of mass and the
//! rotational inertia about that centre, in the new link's coordinates. The engine checks every
//! argument (names, finite and physical values) and every failure raises `ModelError` naming
//! the body, joint or frame.

use crate::errors::building;
use crate::model::PyModel;
use planar_multibody::{Inertia, JointLimits, JointSpec, JointType, LoopJointType, ModelBuilder, Transform};
use pyo3::prelude::*;

const INF: f64 = f64::INFINITY;

/// Adds the classes to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyJointSpec>()?;
    m.add_class::<PyModelBuilder>()
}

/// The engine's error of a builder call, always a `ModelError`.
fn err(e: planar_multibody::Error) -> PyErr {
    building(e, false)
}

/// The joint of a new body: its type, its placement on the parent link and its limits and
/// losses. Make one with `JointSpec.revolute`, `revolute_cw`, `prismatic` or `fixed`;
/// `at(x, y)` and `at_pose(x, y, theta)` return a copy placed elsewhere.
#[pyclass(module = "planar", name = "JointSpec", frozen, eq)]
#[derive(Clone, PartialEq)]
pub(crate) struct PyJointSpec {
    pub(crate) inner: JointSpec,
}

/// The placement at `at` rotated by `theta`; an unrotated one is an exact translation.
pub(crate) fn pose(at: [f64; 2], theta: f64) -> Transform {
    if theta == 0.0 { Transform::translation(at) } else { Transform::new(theta, at) }
}

/// A joint spec with the keyword arguments of the constructors.
fn spec(
    mut s: JointSpec,
    at: [f64; 2],
    theta: f64,
    lower: f64,
    upper: f64,
    effort: f64,
    velocity: f64,
    damping: f64,
    friction: f64,
    armature: f64,
) -> PyJointSpec {
    s.origin = pose(at, theta);
    s.limits = JointLimits { lower, upper, velocity, effort };
    s.damping = damping;
    s.friction = friction;
    s.armature = armature;
    PyJointSpec { inner: s }
}

#[pymethods]
impl PyJointSpec {
    /// A revolute joint (counter-clockwise positive), its frame at `at` rotated by `theta` in
    /// the parent link's coordinates; position limits `lower`/`upper` (rad), `effort` (N m) and
    /// `velocity` (rad/s) limits, viscous `damping`, Coulomb `friction` (kept, not simulated) and
    /// rotor `armature`.
    #[staticmethod]
    #[pyo3(signature = (name, *, at = [0.0, 0.0], theta = 0.0, lower = -INF, upper = INF, effort = INF,
                        velocity = INF, damping = 0.0, friction = 0.0, armature = 0.0))]
    fn revolute(
        name: &str,
        at: [f64; 2],
        theta: f64,
        lower: f64,
        upper: f64,
        effort: f64,
        velocity: f64,
        damping: f64,
        friction: f64,
        armature: f64,
    ) -> PyJointSpec {
        spec(
            JointSpec::revolute(name),
            at,
            theta,
            lower,
            upper,
            effort,
            velocity,
            damping,
            friction,
            armature,
        )
    }

    /// A revolute joint turning clockwise for positive q (axis along -z); the arguments of
    /// `revolute`.
    #[staticmethod]
    #[pyo3(signature = (name, *, at = [0.0, 0.0], theta = 0.0, lower = -INF, upper = INF, effort = INF,
                        velocity = INF, damping = 0.0, friction = 0.0, armature = 0.0))]
    fn revolute_cw(
        name: &str,
        at: [f64; 2],
        theta: f64,
        lower: f64,
        upper: f64,
        effort: f64,
        velocity: f64,
        damping: f64,
        friction: f64,
        armature: f64,
    ) -> PyJointSpec {
        spec(
            JointSpec::revolute_cw(name),
            at,
            theta,
            lower,
            upper,
            effort,
            velocity,
            damping,
            friction,
            armature,
        )
    }

    /// A prismatic joint along `axis` (in the joint frame; normalised when the body is added);
    /// the other arguments of `revolute`, lengths in m.
    #[staticmethod]
    #[pyo3(signature = (name, axis, *, at = [0.0, 0.0], theta = 0.0, lower = -INF, upper = INF, effort = INF,
                        velocity = INF, damping = 0.0, friction = 0.0, armature = 0.0))]
    fn prismatic(
        name: &str,
        axis: [f64; 2],
        at: [f64; 2],
        theta: f64,
        lower: f64,
        upper: f64,
        effort: f64,
        velocity: f64,
        damping: f64,
        friction: f64,
        armature: f64,
    ) -> PyJointSpec {
        spec(
            JointSpec::prismatic(name, axis),
            at,
            theta,
            lower,
            upper,
            effort,
            velocity,
            damping,
            friction,
            armature,
        )
    }

    /// A fixed joint: the new link is welded to its parent (its inertia joins the parent body's
    /// and its name becomes a frame).
    #[staticmethod]
    #[pyo3(signature = (name, *, at = [0.0, 0.0], theta = 0.0))]
    fn fixed(name: &str, at: [f64; 2], theta: f64) -> PyJointSpec {
        let mut inner = JointSpec::fixed(name);
        inner.origin = pose(at, theta);
        PyJointSpec { inner }
    }

    /// A copy with the joint frame moved to `(x, y)` in the parent link's coordinates, its
    /// rotation kept.
    fn at(&self, x: f64, y: f64) -> PyJointSpec {
        PyJointSpec { inner: self.inner.clone().at(x, y) }
    }

    /// A copy with the joint frame at `(x, y)` rotated by `theta` in the parent link's coordinates.
    fn at_pose(&self, x: f64, y: f64, theta: f64) -> PyJointSpec {
        let mut inner = self.inner.clone();
        inner.origin = pose([x, y], theta);
        PyJointSpec { inner }
    }

    /// The joint name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// "revolute", "revolute_cw", "prismatic" or "fixed".
    #[getter]
    fn kind(&self) -> &'static str {
        kind_name(self.inner.kind)
    }

    /// The prismatic axis as given, or None for another type.
    #[getter]
    fn axis(&self) -> Option<[f64; 2]> {
        match self.inner.kind {
            Some(JointType::Prismatic { axis }) => Some(axis),
            _ => None,
        }
    }

    /// The joint frame on the parent link: (x, y, theta).
    #[getter]
    fn origin(&self) -> (f64, f64, f64) {
        let o = &self.inner.origin;
        (o.r[0], o.r[1], o.angle())
    }

    /// Lower position limit.
    #[getter]
    fn lower(&self) -> f64 {
        self.inner.limits.lower
    }

    /// Upper position limit.
    #[getter]
    fn upper(&self) -> f64 {
        self.inner.limits.upper
    }

    /// Effort limit.
    #[getter]
    fn effort(&self) -> f64 {
        self.inner.limits.effort
    }

    /// Velocity limit.
    #[getter]
    fn velocity(&self) -> f64 {
        self.inner.limits.velocity
    }

    /// Viscous damping.
    #[getter]
    fn damping(&self) -> f64 {
        self.inner.damping
    }

    /// Coulomb friction.
    #[getter]
    fn friction(&self) -> f64 {
        self.inner.friction
    }

    /// Rotor inertia.
    #[getter]
    fn armature(&self) -> f64 {
        self.inner.armature
    }

    fn __repr__(&self) -> String {
        let (x, y, theta) = self.origin();
        let axis = self.axis().map(|a| format!(", axis=({}, {})", a[0], a[1])).unwrap_or_default();
        format!("JointSpec.{}({:?}{axis}, at=({x}, {y}), theta={theta})", self.kind(), self.inner.name)
    }
}

/// The Python name of a joint type.
fn kind_name(kind: Option<JointType>) -> &'static str {
    match kind {
        Some(JointType::Revolute) => "revolute",
        Some(JointType::RevoluteCw) => "revolute_cw",
        Some(JointType::Prismatic { .. }) => "prismatic",
        None => "fixed",
    }
}

/// The inertia of the keyword arguments: mass, centre of mass, rotational inertia about it.
fn inertia(mass: f64, com: [f64; 2], inertia: f64) -> Inertia {
    Inertia::new(mass, com, inertia)
}

/// A loop joint type from its name and axis.
fn loop_kind(name: &str, kind: &str, axis: Option<[f64; 2]>) -> PyResult<LoopJointType> {
    let invalid =
        |reason: String| err(planar_multibody::Error::InvalidJoint { joint: name.to_string(), reason });
    match (kind, axis) {
        ("revolute", None) => Ok(LoopJointType::Revolute),
        ("weld", None) => Ok(LoopJointType::Weld),
        ("prismatic", Some(axis)) => Ok(LoopJointType::Prismatic { axis }),
        ("prismatic", None) => Err(invalid("a prismatic loop joint needs an axis".into())),
        ("revolute" | "weld", Some(_)) => Err(invalid(format!("a {kind} loop joint takes no axis"))),
        _ => Err(invalid(format!(
            "unknown loop joint type {kind:?} (expected \"revolute\", \"prismatic\" or \"weld\")"
        ))),
    }
}

/// Composes a planar kinematic tree in code: bodies on joints from the fixed base "world",
/// frames, loop joints and couplings; `build()` validates the whole and returns the Model.
/// `ModelBuilder.from_model(model)` starts from an existing model to change it. Every method
/// that changes the builder returns it, so that calls chain.
#[pyclass(module = "planar", name = "ModelBuilder")]
pub(crate) struct PyModelBuilder {
    inner: ModelBuilder,
    /// The gravity given, which the engine's builder keeps but does not expose.
    gravity: [f64; 2],
}

#[pymethods]
impl PyModelBuilder {
    /// An empty tree with the fixed base "world" and gravity (gx, gy) in m/s^2.
    #[new]
    #[pyo3(signature = (gravity = [0.0, -9.81]))]
    fn new(gravity: [f64; 2]) -> Self {
        let mut inner = ModelBuilder::new();
        inner.gravity(gravity);
        PyModelBuilder { inner, gravity }
    }

    /// A builder holding `model`, to change it and build it again: every body and frame is a
    /// link that new bodies, frames and loop joints may attach to.
    #[staticmethod]
    fn from_model(model: &Bound<'_, PyModel>) -> Self {
        let model = &model.get().inner;
        PyModelBuilder { inner: ModelBuilder::from_model(model), gravity: model.gravity() }
    }

    /// Gravity (gx, gy) in world coordinates (m/s^2); `build()` checks that it is finite.
    #[getter]
    fn get_gravity(&self) -> [f64; 2] {
        self.gravity
    }

    #[setter]
    fn set_gravity(&mut self, gravity: [f64; 2]) {
        self.inner.gravity(gravity);
        self.gravity = gravity;
    }

    /// Adds link `name` on `joint` (a JointSpec) to the link `parent`, with `mass` (kg), its
    /// centre of mass `com` and its rotational `inertia` about that centre (kg m^2), all in the
    /// new link's coordinates. A fixed joint welds the link to the parent's body.
    #[pyo3(signature = (name, parent, joint, *, mass = 0.0, com = [0.0, 0.0], inertia = 0.0))]
    fn add_body<'py>(
        mut slf: PyRefMut<'py, Self>,
        name: &str,
        parent: &str,
        joint: &PyJointSpec,
        mass: f64,
        com: [f64; 2],
        inertia: f64,
    ) -> PyResult<PyRefMut<'py, Self>> {
        slf.inner
            .add_body(name, parent, joint.inner.clone(), self::inertia(mass, com, inertia))
            .map_err(err)?;
        Ok(slf)
    }

    /// Adds a 3-DoF planar floating base on `parent`: joints `{name}_x`, `{name}_y` (prismatic,
    /// through two massless bodies) and `{name}_theta` (revolute) to body `name`, with the mass
    /// properties of `add_body`.
    #[pyo3(signature = (name, parent = "world", *, mass = 0.0, com = [0.0, 0.0], inertia = 0.0))]
    fn add_floating_base<'py>(
        mut slf: PyRefMut<'py, Self>,
        name: &str,
        parent: &str,
        mass: f64,
        com: [f64; 2],
        inertia: f64,
    ) -> PyResult<PyRefMut<'py, Self>> {
        slf.inner.add_floating_base(name, parent, self::inertia(mass, com, inertia)).map_err(err)?;
        Ok(slf)
    }

    /// Adds the named frame `name` on link `link`, at `at` rotated by `theta` in the link's
    /// coordinates.
    #[pyo3(signature = (name, link, *, at = [0.0, 0.0], theta = 0.0))]
    fn add_frame<'py>(
        mut slf: PyRefMut<'py, Self>,
        name: &str,
        link: &str,
        at: [f64; 2],
        theta: f64,
    ) -> PyResult<PyRefMut<'py, Self>> {
        slf.inner.add_frame(name, link, pose(at, theta)).map_err(err)?;
        Ok(slf)
    }

    /// Adds the loop joint `name` of type `kind` ("revolute", "prismatic" with an `axis` in the
    /// frame on A, or "weld") between link `link_a` and link `link_b`: its frame sits at `at_a`
    /// rotated by `theta_a` on A and at `at_b` rotated by `theta_b` on B. Either link may be
    /// "world" or a welded link. The joint is passive (see `set_loop_joint_actuated`).
    #[pyo3(signature = (name, kind, link_a, link_b, *, at_a = [0.0, 0.0], theta_a = 0.0, at_b = [0.0, 0.0],
                        theta_b = 0.0, axis = None))]
    fn add_loop_joint<'py>(
        mut slf: PyRefMut<'py, Self>,
        name: &str,
        kind: &str,
        link_a: &str,
        link_b: &str,
        at_a: [f64; 2],
        theta_a: f64,
        at_b: [f64; 2],
        theta_b: f64,
        axis: Option<[f64; 2]>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        let kind = loop_kind(name, kind, axis)?;
        slf.inner
            .add_loop_joint(name, kind, link_a, pose(at_a, theta_a), link_b, pose(at_b, theta_b))
            .map_err(err)?;
        Ok(slf)
    }

    /// Puts a motor in the loop joint `name` (or removes it, `actuated=False`), with the effort
    /// limit `effort`; a weld cannot be actuated.
    #[pyo3(signature = (name, actuated = true, *, effort = INF))]
    fn set_loop_joint_actuated<'py>(
        mut slf: PyRefMut<'py, Self>,
        name: &str,
        actuated: bool,
        effort: f64,
    ) -> PyResult<PyRefMut<'py, Self>> {
        slf.inner.set_loop_joint_actuated(name, actuated, effort).map_err(err)?;
        Ok(slf)
    }

    /// Adds the coupling `q[joint] = multiplier * q[source] + offset` (a mimic joint): one
    /// constraint row, handled like a loop joint.
    #[pyo3(signature = (joint, source, multiplier = 1.0, offset = 0.0))]
    fn add_coupling<'py>(
        mut slf: PyRefMut<'py, Self>,
        joint: &str,
        source: &str,
        multiplier: f64,
        offset: f64,
    ) -> PyResult<PyRefMut<'py, Self>> {
        slf.inner.add_coupling(joint, source, multiplier, offset).map_err(err)?;
        Ok(slf)
    }

    /// Changes the limits of joint `joint`: each limit given replaces the current one, those
    /// left None stay.
    #[pyo3(signature = (joint, *, lower = None, upper = None, velocity = None, effort = None))]
    fn set_joint_limits<'py>(
        mut slf: PyRefMut<'py, Self>,
        joint: &str,
        lower: Option<f64>,
        upper: Option<f64>,
        velocity: Option<f64>,
        effort: Option<f64>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        slf.inner
            .update_joint_limits(joint, |l| {
                l.lower = lower.unwrap_or(l.lower);
                l.upper = upper.unwrap_or(l.upper);
                l.velocity = velocity.unwrap_or(l.velocity);
                l.effort = effort.unwrap_or(l.effort);
            })
            .map_err(err)?;
        Ok(slf)
    }

    /// Replaces the type of joint `joint`: "revolute", "revolute_cw" or "prismatic" (with `axis`).
    #[pyo3(signature = (joint, kind, axis = None))]
    fn set_joint_type<'py>(
        mut slf: PyRefMut<'py, Self>,
        joint: &str,
        kind: &str,
        axis: Option<[f64; 2]>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        let invalid =
            |reason: String| err(planar_multibody::Error::InvalidJoint { joint: joint.to_string(), reason });
        let kind = match (kind, axis) {
            ("revolute", None) => JointType::Revolute,
            ("revolute_cw", None) => JointType::RevoluteCw,
            ("prismatic", Some(axis)) => JointType::Prismatic { axis },
            ("prismatic", None) => return Err(invalid("a prismatic joint needs an axis".into())),
            ("revolute" | "revolute_cw", Some(_)) => {
                return Err(invalid(format!("a {kind} joint takes no axis")));
            }
            _ => {
                return Err(invalid(format!(
                    "unknown joint type {kind:?} (expected \"revolute\", \"revolute_cw\" or \"prismatic\")"
                )));
            }
        };
        slf.inner.set_joint_type(joint, kind).map_err(err)?;
        Ok(slf)
    }

    /// Replaces the mass properties of the moving body `body` (its whole inertia, welded links
    /// included), as in `add_body`.
    #[pyo3(signature = (body, *, mass, com = [0.0, 0.0], inertia = 0.0))]
    fn set_inertia<'py>(
        mut slf: PyRefMut<'py, Self>,
        body: &str,
        mass: f64,
        com: [f64; 2],
        inertia: f64,
    ) -> PyResult<PyRefMut<'py, Self>> {
        slf.inner.set_inertia(body, self::inertia(mass, com, inertia)).map_err(err)?;
        Ok(slf)
    }

    /// Scales every length by `factor` > 0 (placements, frames, centres of mass; rotational
    /// inertias by factor^2): a uniformly larger or smaller robot of the same masses.
    fn scale_lengths<'py>(mut slf: PyRefMut<'py, Self>, factor: f64) -> PyResult<PyRefMut<'py, Self>> {
        slf.inner.scale_lengths(factor).map_err(err)?;
        Ok(slf)
    }

    /// Puts the new massless body `body` on `joint` (a moving JointSpec) between the fixed base
    /// and everything on it: it becomes joint 0 of q and every other joint moves one index up.
    fn insert_base_joint<'py>(
        mut slf: PyRefMut<'py, Self>,
        body: &str,
        joint: &PyJointSpec,
    ) -> PyResult<PyRefMut<'py, Self>> {
        slf.inner.insert_base_joint(body, joint.inner.clone()).map_err(err)?;
        Ok(slf)
    }

    /// Whether a link of this name exists: a body, a welded link or, after `from_model`, a frame.
    fn has_link(&self, name: &str) -> bool {
        self.inner.has_link(name)
    }

    /// An independent copy of the builder.
    fn copy(&self) -> Self {
        PyModelBuilder { inner: self.inner.clone(), gravity: self.gravity }
    }

    /// Validates the whole tree and returns the Model (the builder stays usable); raises
    /// ModelError (a massless subtree, a joint whose motion its descendants already make, a
    /// non-finite gravity).
    fn build(&self) -> PyResult<PyModel> {
        Ok(PyModel::built(self.inner.build().map_err(err)?))
    }
}
