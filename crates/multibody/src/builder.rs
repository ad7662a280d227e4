//! [`ModelBuilder`]: composing a planar kinematic tree in code, and the validation that makes a
//! [`Model`] of it.
//!
//! Every `add_*` call checks its own arguments (names, finite and physical values, rigid
//! placements) and fails with an error naming the body, joint or frame; [`ModelBuilder::build`]
//! then checks the tree as a whole (every joint moves some mass and inertia that its
//! descendants do not already move) and computes the model's [`Topology`](crate::model::Topology).
//! The builder sits above the model and below nothing: it uses no algorithm.

use crate::error::{Error, Location, Result};
use crate::joint::{JointLimits, JointType};
use crate::model::{Coupling, Frame, LoopJoint, LoopJointType, Model, Topology};
use crate::spatial::{ArticulatedInertia, Inertia, Real, Transform};
use std::collections::{HashMap, HashSet};

/// The description of one joint for [`ModelBuilder::add_body`].
#[derive(Clone, Debug, PartialEq)]
pub struct JointSpec {
    /// Joint name (unique).
    pub name: String,
    /// Revolute, prismatic, or `None` for a fixed (welded) joint.
    pub kind: Option<JointType>,
    /// `joint_x_parent`: the joint frame's pose in the parent link's coordinates.
    pub origin: Transform,
    /// Limits.
    pub limits: JointLimits,
    /// Viscous damping.
    pub damping: Real,
    /// Coulomb friction (kept, not simulated).
    pub friction: Real,
    /// Rotor inertia.
    pub armature: Real,
}

impl JointSpec {
    fn with(name: &str, kind: Option<JointType>) -> Self {
        JointSpec {
            name: name.to_string(),
            kind,
            origin: Transform::IDENTITY,
            limits: JointLimits::default(),
            damping: 0.0,
            friction: 0.0,
            armature: 0.0,
        }
    }

    /// A revolute joint.
    pub fn revolute(name: &str) -> Self {
        Self::with(name, Some(JointType::Revolute))
    }

    /// A revolute joint turning clockwise for positive q (axis along -z).
    pub fn revolute_cw(name: &str) -> Self {
        Self::with(name, Some(JointType::RevoluteCw))
    }

    /// A prismatic joint along `axis` (normalised; given in the joint frame).
    pub fn prismatic(name: &str, axis: [Real; 2]) -> Self {
        Self::with(name, Some(JointType::Prismatic { axis }))
    }

    /// A fixed joint: the child is welded to the parent.
    pub fn fixed(name: &str) -> Self {
        Self::with(name, None)
    }

    /// Places the joint frame at `(x, y)` in the parent link's coordinates.
    pub fn at(mut self, x: Real, y: Real) -> Self {
        self.origin = Transform { r: [x, y], ..self.origin };
        self
    }

    /// Places the joint frame at `(x, y)` rotated by `theta` in the parent link's coordinates.
    pub fn at_pose(mut self, x: Real, y: Real, theta: Real) -> Self {
        self.origin = Transform::new(theta, [x, y]);
        self
    }

    /// Position limits.
    pub fn position_limits(mut self, lower: Real, upper: Real) -> Self {
        self.limits.lower = lower;
        self.limits.upper = upper;
        self
    }

    /// Effort limit (largest torque or force magnitude).
    pub fn effort_limit(mut self, effort: Real) -> Self {
        self.limits.effort = effort;
        self
    }

    /// Velocity limit.
    pub fn velocity_limit(mut self, velocity: Real) -> Self {
        self.limits.velocity = velocity;
        self
    }

    /// Viscous damping.
    pub fn damping(mut self, d: Real) -> Self {
        self.damping = d;
        self
    }

    /// Coulomb friction (kept on the model, not simulated).
    pub fn friction(mut self, f: Real) -> Self {
        self.friction = f;
        self
    }

    /// Rotor inertia (armature).
    pub fn armature(mut self, a: Real) -> Self {
        self.armature = a;
        self
    }
}

/// A link known to the builder: a moving body or a body welded to one.
#[derive(Clone, Debug)]
struct Link {
    body: usize,
    /// `link_x_body`.
    link_x_body: Transform,
}

/// Composes a planar kinematic tree in code.
///
/// ```
/// use planar_multibody::{ModelBuilder, JointSpec, Inertia};
/// let mut b = ModelBuilder::new();
/// b.add_body("upper", "world", JointSpec::revolute("shoulder"), Inertia::point_mass(1.0, [0.0, -0.5]))?;
/// b.add_body("lower", "upper", JointSpec::revolute("elbow").at(0.0, -0.5), Inertia::point_mass(1.0, [0.0, -0.5]))?;
/// let model = b.build()?;
/// assert_eq!(model.nv(), 2);
/// # Ok::<(), planar_multibody::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct ModelBuilder {
    model: Model,
    links: Vec<Link>,
    /// Link name -> index in `links` (every lookup by name is a hash look-up, so that building
    /// stays linear in the number of links).
    link_index: HashMap<String, usize>,
    /// Moving joint name -> q index.
    joint_index: HashMap<String, usize>,
    /// Frame names (welded links included).
    frame_names: HashSet<String>,
    /// Loop joint name -> index in `Model::loop_joints`.
    loop_index: HashMap<String, usize>,
    /// q indices of the joints driven by a coupling.
    coupled: HashSet<usize>,
}

impl Default for ModelBuilder {
    fn default() -> Self {
        Self::new()
    }
}

/// The name of the fixed base link in every builder.
pub const BASE: &str = "world";

impl ModelBuilder {
    /// An empty tree with the fixed base named `world` and gravity `[0, -9.81]`.
    pub fn new() -> Self {
        ModelBuilder {
            model: Model {
                nb: 1,
                parent: vec![0],
                joint_type: vec![JointType::Revolute],
                x_tree: vec![Transform::IDENTITY],
                inertia: vec![Inertia::ZERO],
                body_names: vec![BASE.to_string()],
                joint_names: vec![String::new()],
                limits: vec![JointLimits::default()],
                damping: vec![0.0],
                friction: vec![0.0],
                armature: vec![0.0],
                frames: Vec::new(),
                gravity: [0.0, -9.81],
                children: vec![Vec::new()],
                loop_joints: Vec::new(),
                couplings: Vec::new(),
                topology: Topology::of(&[0], &[JointType::Revolute], &[Transform::IDENTITY]),
            },
            links: vec![Link { body: 0, link_x_body: Transform::IDENTITY }],
            link_index: HashMap::from([(BASE.to_string(), 0)]),
            joint_index: HashMap::new(),
            frame_names: HashSet::new(),
            loop_index: HashMap::new(),
            coupled: HashSet::new(),
        }
    }

    /// Sets the gravity acceleration vector (world coordinates).
    pub fn gravity(&mut self, g: [Real; 2]) -> &mut Self {
        self.model.gravity = g;
        self
    }

    fn link(&self, name: &str) -> Option<&Link> {
        self.link_index.get(name).map(|&k| &self.links[k])
    }

    fn push_link(&mut self, name: &str, body: usize, link_x_body: Transform) {
        self.link_index.insert(name.to_string(), self.links.len());
        self.links.push(Link { body, link_x_body });
    }

    fn push_frame(&mut self, frame: Frame) {
        self.frame_names.insert(frame.name.clone());
        self.model.frames.push(frame);
    }

    /// Whether a link (moving or welded) of that name exists.
    pub fn has_link(&self, name: &str) -> bool {
        self.link(name).is_some()
    }

    /// The body index that link `name` belongs to, and `link_x_body`.
    pub fn link_placement(&self, name: &str) -> Option<(usize, Transform)> {
        self.link(name).map(|l| (l.body, l.link_x_body))
    }

    /// Adds link `name` on `joint` to the link `parent`, with `inertia` given in the new link's
    /// coordinates. A fixed joint welds the link to the parent's body. Returns the body index
    /// (for a welded link, the body it was welded to).
    pub fn add_body(
        &mut self,
        name: &str,
        parent: &str,
        joint: JointSpec,
        inertia: Inertia,
    ) -> Result<usize> {
        let p = self
            .link(parent)
            .cloned()
            .ok_or_else(|| Error::UnknownParent { body: name.to_string(), parent: parent.to_string() })?;
        if self.link(name).is_some() {
            return Err(Error::DuplicateName { kind: "body", name: name.to_string() });
        }
        if self.joint_index.contains_key(&joint.name) {
            return Err(Error::DuplicateName { kind: "joint", name: joint.name.clone() });
        }
        // a welded link becomes a frame of its own name
        if joint.kind.is_none() && self.frame_names.contains(name) {
            return Err(Error::DuplicateName { kind: "frame", name: name.to_string() });
        }
        check_inertia(name, &inertia)?;
        let mut joint = joint;
        check_joint(&mut joint)?;
        // x_tree = joint_x_parentlink * parentlink_x_body
        let j_x_body = joint.origin.compose(&p.link_x_body);
        match joint.kind {
            None => {
                // weld: inertia of the link into the parent body's coordinates
                let i_body = inertia.transform_to_parent(&j_x_body);
                self.model.inertia[p.body] += i_body;
                self.push_link(name, p.body, j_x_body);
                self.push_frame(Frame { name: name.to_string(), body: p.body, frame_x_body: j_x_body });
                Ok(p.body)
            }
            Some(kind) => {
                let m = &mut self.model;
                let i = m.nb;
                m.nb += 1;
                m.parent.push(p.body);
                m.joint_type.push(kind);
                m.x_tree.push(j_x_body);
                m.inertia.push(inertia);
                m.body_names.push(name.to_string());
                m.joint_names.push(joint.name.clone());
                m.limits.push(joint.limits);
                m.damping.push(joint.damping);
                m.friction.push(joint.friction);
                m.armature.push(joint.armature);
                m.children.push(Vec::new());
                m.children[p.body].push(i);
                self.joint_index.insert(joint.name.clone(), i - 1);
                self.push_link(name, i, Transform::IDENTITY);
                Ok(i)
            }
        }
    }

    /// Adds a 3-DoF planar floating base: prismatic x, prismatic y (two massless intermediate
    /// bodies `{name}_x`, `{name}_y`) and a revolute joint to body `name`, whose joints are named
    /// `{name}_x`, `{name}_y` and `{name}_theta`. Returns the body index of `name`.
    pub fn add_floating_base(&mut self, name: &str, parent: &str, inertia: Inertia) -> Result<usize> {
        let bx = format!("{name}_x");
        let by = format!("{name}_y");
        // all three bodies or none: on an error (a name taken, a bad inertia) the builder is
        // left as it was, not with the first bodies of the base added
        let before = self.clone();
        let added = self
            .add_body(&bx, parent, JointSpec::prismatic(&bx, [1.0, 0.0]), Inertia::ZERO)
            .and_then(|_| self.add_body(&by, &bx, JointSpec::prismatic(&by, [0.0, 1.0]), Inertia::ZERO))
            .and_then(|_| self.add_body(name, &by, JointSpec::revolute(&format!("{name}_theta")), inertia));
        if added.is_err() {
            *self = before;
        }
        added
    }

    /// Adds a named frame on link `link` with pose `frame_x_link`
    /// (`Transform::new(angle, origin)` in the link's coordinates).
    pub fn add_frame(&mut self, name: &str, link: &str, frame_x_link: Transform) -> Result<usize> {
        let l = self
            .link(link)
            .cloned()
            .ok_or_else(|| Error::UnknownName { kind: "link", name: link.to_string() })?;
        if self.frame_names.contains(name) {
            return Err(Error::DuplicateName { kind: "frame", name: name.to_string() });
        }
        if !frame_x_link.is_finite() {
            return Err(Error::NonFinite { what: "frame placement", at: Location::Frame(name.to_string()) });
        }
        if let Some(norm) = not_a_rotation(&frame_x_link) {
            return Err(Error::InvalidFrame {
                frame: name.to_string(),
                reason: format!("placement is not a rigid transform (c^2 + s^2 = {norm}, not 1)"),
            });
        }
        self.push_frame(Frame {
            name: name.to_string(),
            body: l.body,
            frame_x_body: frame_x_link.compose(&l.link_x_body),
        });
        Ok(self.model.frames.len() - 1)
    }

    /// Adds a loop joint named `name` of type `kind` between link `link_a` (predecessor) and link
    /// `link_b` (successor), with the joint frame at `frame_a` in link A's coordinates and at
    /// `frame_b` in link B's coordinates (`Transform::new(angle, origin)`). Either link may be
    /// the fixed base `world` or a welded link. The joint is passive; see
    /// [`ModelBuilder::set_loop_joint_actuated`]. Returns the loop joint's index in
    /// `Model::loop_joints`.
    ///
    /// A revolute or prismatic loop joint contributes 2 constraint rows, a weld 3.
    pub fn add_loop_joint(
        &mut self,
        name: &str,
        kind: LoopJointType,
        link_a: &str,
        frame_a: Transform,
        link_b: &str,
        frame_b: Transform,
    ) -> Result<usize> {
        let la = self
            .link(link_a)
            .cloned()
            .ok_or_else(|| Error::UnknownName { kind: "link", name: link_a.to_string() })?;
        let lb = self
            .link(link_b)
            .cloned()
            .ok_or_else(|| Error::UnknownName { kind: "link", name: link_b.to_string() })?;
        if self.joint_index.contains_key(name) || self.loop_index.contains_key(name) {
            return Err(Error::DuplicateName { kind: "loop joint", name: name.to_string() });
        }
        if !frame_a.is_finite() || !frame_b.is_finite() {
            return Err(Error::NonFinite {
                what: "loop joint frame",
                at: Location::LoopJoint(name.to_string()),
            });
        }
        let bad =
            |reason: &str| Err(Error::InvalidJoint { joint: name.to_string(), reason: reason.to_string() });
        if la.body == lb.body {
            return bad("both sides of the loop joint are on the same body");
        }
        let kind = match kind {
            LoopJointType::Prismatic { axis } => {
                let n = (axis[0] * axis[0] + axis[1] * axis[1]).sqrt();
                if !n.is_finite() {
                    return Err(Error::NonFinite {
                        what: "loop joint axis",
                        at: Location::LoopJoint(name.to_string()),
                    });
                }
                if n < 1e-12 {
                    return bad("zero-length prismatic axis");
                }
                LoopJointType::Prismatic { axis: [axis[0] / n, axis[1] / n] }
            }
            k => k,
        };
        self.loop_index.insert(name.to_string(), self.model.loop_joints.len());
        self.model.loop_joints.push(LoopJoint {
            name: name.to_string(),
            kind,
            body_a: la.body,
            frame_a: frame_a.compose(&la.link_x_body),
            body_b: lb.body,
            frame_b: frame_b.compose(&lb.link_x_body),
            actuated: false,
            effort: Real::INFINITY,
        });
        Ok(self.model.loop_joints.len() - 1)
    }

    /// Puts a motor (or removes it) in loop joint `name`, with effort limit `effort`
    /// (`Real::INFINITY` for none). A weld cannot be actuated.
    pub fn set_loop_joint_actuated(&mut self, name: &str, actuated: bool, effort: Real) -> Result<()> {
        let k = *self
            .loop_index
            .get(name)
            .ok_or_else(|| Error::UnknownName { kind: "loop joint", name: name.to_string() })?;
        let l = &mut self.model.loop_joints[k];
        if actuated && l.kind == LoopJointType::Weld {
            return Err(Error::InvalidJoint {
                joint: name.to_string(),
                reason: "a weld cannot be actuated".into(),
            });
        }
        if effort.is_nan() || effort < 0.0 {
            return Err(Error::InvalidJoint {
                joint: name.to_string(),
                reason: format!("invalid effort limit {effort}"),
            });
        }
        l.actuated = actuated;
        l.effort = effort;
        Ok(())
    }

    /// Adds the coupling constraint `q[joint] = multiplier * q[source_joint] + offset` (a URDF
    /// mimic joint) between two tree joints given by name. It adds one constraint row, handled
    /// by the loop projection ([`crate::loops`]). Returns the coupling's index in
    /// `Model::couplings`.
    pub fn add_coupling(
        &mut self,
        joint: &str,
        source_joint: &str,
        multiplier: Real,
        offset: Real,
    ) -> Result<usize> {
        let find = |n: &str| {
            self.joint_index
                .get(n)
                .copied()
                .ok_or_else(|| Error::UnknownName { kind: "joint", name: n.to_string() })
        };
        let j = find(joint)?;
        let s = find(source_joint)?;
        if j == s {
            return Err(Error::InvalidJoint {
                joint: joint.to_string(),
                reason: "a joint cannot mimic itself".into(),
            });
        }
        if !multiplier.is_finite() || !offset.is_finite() {
            return Err(Error::NonFinite { what: "coupling", at: Location::Joint(joint.to_string()) });
        }
        if !self.coupled.insert(j) {
            return Err(Error::DuplicateName { kind: "coupling", name: joint.to_string() });
        }
        self.model.couplings.push(Coupling { joint: j, source: s, multiplier, offset });
        Ok(self.model.couplings.len() - 1)
    }

    /// A builder holding `model`, to change it and build it again (validated again): every body
    /// and every frame is a link that new bodies, frames and loop joints may attach to.
    pub fn from_model(model: &Model) -> Self {
        let mut b = ModelBuilder {
            model: model.clone(),
            links: Vec::with_capacity(model.nb + model.frames.len()),
            link_index: HashMap::with_capacity(model.nb + model.frames.len()),
            joint_index: HashMap::with_capacity(model.nb),
            frame_names: HashSet::with_capacity(model.frames.len()),
            loop_index: HashMap::with_capacity(model.loop_joints.len()),
            coupled: model.couplings.iter().map(|c| c.joint).collect(),
        };
        for i in 0..model.nb {
            b.push_link(&model.body_names[i], i, Transform::IDENTITY);
            if i > 0 {
                b.joint_index.insert(model.joint_names[i].clone(), i - 1);
            }
        }
        for f in &model.frames {
            b.frame_names.insert(f.name.clone());
            if !b.link_index.contains_key(&f.name) {
                b.push_link(&f.name, f.body, f.frame_x_body);
            }
        }
        for (k, l) in model.loop_joints.iter().enumerate() {
            b.loop_index.insert(l.name.clone(), k);
        }
        b
    }

    /// The body of a moving joint named `joint`.
    fn joint_body(&self, joint: &str) -> Result<usize> {
        self.joint_index
            .get(joint)
            .map(|&k| k + 1)
            .ok_or_else(|| Error::UnknownName { kind: "joint", name: joint.to_string() })
    }

    /// The body of a moving (not welded) link named `body`.
    fn moving_body(&self, body: &str) -> Result<usize> {
        match self.link(body) {
            Some(l) if l.body != 0 && self.model.body_names[l.body] == body => Ok(l.body),
            _ => Err(Error::UnknownName { kind: "body", name: body.to_string() }),
        }
    }

    /// Replaces the limits of joint `joint` (checked as [`ModelBuilder::add_body`] checks them).
    pub fn set_joint_limits(&mut self, joint: &str, limits: JointLimits) -> Result<&mut Self> {
        let i = self.joint_body(joint)?;
        let mut spec = JointSpec::with(joint, Some(self.model.joint_type[i]));
        spec.limits = limits;
        check_joint(&mut spec)?;
        self.model.limits[i] = limits;
        Ok(self)
    }

    /// Changes the limits of joint `joint` by `f` (checked as [`ModelBuilder::set_joint_limits`]
    /// checks them).
    pub fn update_joint_limits(
        &mut self,
        joint: &str,
        f: impl FnOnce(&mut JointLimits),
    ) -> Result<&mut Self> {
        let i = self.joint_body(joint)?;
        let mut limits = self.model.limits[i];
        f(&mut limits);
        self.set_joint_limits(joint, limits)
    }

    /// Replaces the type of joint `joint` (a revolute joint's sense, say; a prismatic axis is
    /// normalised).
    pub fn set_joint_type(&mut self, joint: &str, kind: JointType) -> Result<&mut Self> {
        let i = self.joint_body(joint)?;
        let mut spec = JointSpec::with(joint, Some(kind));
        check_joint(&mut spec)?;
        self.model.joint_type[i] = spec.kind.expect("a moving joint");
        Ok(self)
    }

    /// Replaces the inertia of the moving body `body` (in its own coordinates; the links welded
    /// to it keep theirs in it only through this value, so give the whole body's).
    pub fn set_inertia(&mut self, body: &str, inertia: Inertia) -> Result<&mut Self> {
        let i = self.moving_body(body)?;
        check_inertia(body, &inertia)?;
        self.model.inertia[i] = inertia;
        Ok(self)
    }

    /// Scales every length by `factor` (a positive, finite number): joint placements, frames,
    /// loop-joint frames, and the bodies' inertias (first moments by `factor`, rotational
    /// inertias by `factor^2`), as a uniformly larger or smaller robot of the same masses.
    pub fn scale_lengths(&mut self, factor: Real) -> Result<&mut Self> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(Error::InvalidOption {
                option: "length scale".into(),
                reason: format!("must be positive and finite, got {factor}"),
            });
        }
        let m = &mut self.model;
        for x in m.x_tree.iter_mut() {
            x.r = [x.r[0] * factor, x.r[1] * factor];
        }
        for i in m.inertia.iter_mut() {
            *i = Inertia { m: i.m, h: [i.h[0] * factor, i.h[1] * factor], i_o: i.i_o * factor * factor };
        }
        for f in m.frames.iter_mut() {
            f.frame_x_body.r = [f.frame_x_body.r[0] * factor, f.frame_x_body.r[1] * factor];
        }
        for lj in m.loop_joints.iter_mut() {
            for x in [&mut lj.frame_a, &mut lj.frame_b] {
                x.r = [x.r[0] * factor, x.r[1] * factor];
            }
        }
        for l in self.links.iter_mut() {
            l.link_x_body.r = [l.link_x_body.r[0] * factor, l.link_x_body.r[1] * factor];
        }
        Ok(self)
    }

    /// Puts a new massless body `body` on joint `joint` between the fixed base and everything
    /// that hung on it (a carriage under the whole robot): it becomes body 1 and joint 1 (q
    /// index 0), and every other body and joint moves one index up. The joint's placement is
    /// its origin on the base; the bodies on the base keep their placements, now on the new
    /// body.
    pub fn insert_base_joint(&mut self, body: &str, joint: JointSpec) -> Result<&mut Self> {
        if self.link(body).is_some() {
            return Err(Error::DuplicateName { kind: "body", name: body.to_string() });
        }
        if self.joint_index.contains_key(&joint.name) {
            return Err(Error::DuplicateName { kind: "joint", name: joint.name.clone() });
        }
        let mut joint = joint;
        check_joint(&mut joint)?;
        let Some(kind) = joint.kind else {
            return Err(Error::InvalidJoint {
                joint: joint.name.clone(),
                reason: "a base joint must move (revolute or prismatic)".into(),
            });
        };
        let m = &mut self.model;
        m.nb += 1;
        let mut parent = vec![0, 0];
        parent.extend(m.parent.iter().skip(1).map(|&p| p + 1));
        m.parent = parent;
        m.joint_type.insert(1, kind);
        m.x_tree.insert(1, joint.origin);
        m.inertia.insert(1, Inertia::ZERO);
        m.body_names.insert(1, body.to_string());
        m.joint_names.insert(1, joint.name.clone());
        m.limits.insert(1, joint.limits);
        m.damping.insert(1, joint.damping);
        m.friction.insert(1, joint.friction);
        m.armature.insert(1, joint.armature);
        let up = |b: &mut usize| {
            if *b != 0 {
                *b += 1;
            }
        };
        for f in m.frames.iter_mut() {
            up(&mut f.body);
        }
        for lj in m.loop_joints.iter_mut() {
            up(&mut lj.body_a);
            up(&mut lj.body_b);
        }
        for c in m.couplings.iter_mut() {
            c.joint += 1;
            c.source += 1;
        }
        m.children = vec![Vec::new(); m.nb];
        for i in 1..m.nb {
            let p = m.parent[i];
            m.children[p].push(i);
        }
        for l in self.links.iter_mut() {
            up(&mut l.body);
        }
        for k in self.joint_index.values_mut() {
            *k += 1;
        }
        self.coupled = self.coupled.iter().map(|k| k + 1).collect();
        self.joint_index.insert(joint.name.clone(), 0);
        self.push_link(body, 1, Transform::IDENTITY);
        Ok(self)
    }

    /// Validates the whole tree and returns the immutable model. Cost: O(n).
    pub fn build(&self) -> Result<Model> {
        let mut m = self.model.clone();
        m.refresh_topology();
        if !(m.gravity[0].is_finite() && m.gravity[1].is_finite()) {
            return Err(Error::NonFinite { what: "gravity", at: Location::Model });
        }
        check_subtree_masses(&m)?;
        check_independent_motions(&m)?;
        Ok(m)
    }
}

/// Every joint must move some mass, and a revolute joint some rotational inertia about its
/// axis (or carry an armature); every offending joint is reported in one error, the massless
/// subtrees at the joint nearest the root. Both tests are relative: a subtree mass against the
/// total mass, a rotational inertia about the joint against the same sum taken with absolute
/// values (`m |r|^2 + 2 |r| |h| + i_o` per transform), which is what its rounding error scales
/// with, so that a robot of 1e-6 kg links passes like one of 1 kg links.
fn check_subtree_masses(m: &Model) -> Result<()> {
    // composite inertias at q = 0 (every joint transform is the identity there)
    let mut ic = m.inertia.clone();
    let mut magnitude: Vec<Real> = m.inertia.iter().map(|i| i.i_o.abs()).collect();
    for i in (1..m.nb).rev() {
        let p = m.parent[i];
        if p != 0 {
            let x = &m.x_tree[i];
            let up = ic[i].transform_to_parent(x);
            let r2 = x.r[0] * x.r[0] + x.r[1] * x.r[1];
            let h = ic[i].h[0].hypot(ic[i].h[1]);
            magnitude[p] += ic[i].m * r2 + 2.0 * r2.sqrt() * h + magnitude[i];
            ic[p] += up;
        }
    }
    let total = m.total_mass();
    let massless = |i: usize| !(ic[i].m > 1e-12 * total);
    let mut mass = Vec::new();
    let mut rotational = Vec::new();
    for i in 1..m.nb {
        let p = m.parent[i];
        if massless(i) {
            if p == 0 || !massless(p) {
                mass.push(m.joint_names[i].clone());
            }
        } else if m.joint_type[i].is_revolute() && !(ic[i].i_o + m.armature[i] > 1e-12 * magnitude[i]) {
            rotational.push(m.joint_names[i].clone());
        }
    }
    match (mass.len(), rotational.len()) {
        (0, 0) => Ok(()),
        (1, 0) => Err(Error::ZeroMassSubtree { joint: mass.remove(0), what: "mass" }),
        (0, 1) => Err(Error::ZeroMassSubtree { joint: rotational.remove(0), what: "rotational inertia" }),
        _ => Err(Error::ZeroMassSubtrees { mass, rotational }),
    }
}

/// Every joint must move some inertia that its descendants' joints cannot move. Pivot `D_k` of
/// a leaves-first `L^T D L` factorisation of H (RBDA 6.5) is ABA's `S_k^T I^A_k S_k`, the
/// inertia joint k still sees once all its descendants move freely (RBDA 7.3), so one
/// articulated-body pass gives every pivot in O(n) without forming H. A pivot that vanishes
/// means that the joint's motion is a combination of its descendants' motions for the mass it
/// carries (two prismatic joints along one axis in a row, two revolute joints on one point with
/// no inertia between them, a point mass on a 3-DoF floating base): H is then singular
/// everywhere, and forward dynamics would return garbage (qdd of order 1e16) instead of an
/// error. The cancellation happens where the children's projections `U_c U_c^T / D_c` are
/// subtracted, so `D_k` is compared with the same quantity before they are, `S_k^T (I_k + sum_c
/// X_c^T I^A_c X_c) S_k` (plus the armature): a local scale, which neither grows with the
/// length of the chain (as `H_kk` does, like n^3 on a uniform chain) nor depends on the units.
/// The test runs at two generic configurations and rejects the model only when both are
/// singular, so that a model singular at isolated configurations (a prismatic joint that brings
/// two revolute axes together at q = 0) still builds.
fn check_independent_motions(m: &Model) -> Result<()> {
    // Rounding leaves a few ulps (1e-16 to 1e-15) of the local scale where the cancellation is
    // exact, whatever the chain's length or units, while a real body keeps a fraction of order
    // the mass ratio of neighbouring links: 1e-12 separates both with three orders of margin.
    const RELATIVE_PIVOT: Real = 1e-12;
    if m.nv() == 0 {
        return Ok(());
    }
    let mut x_up = vec![Transform::IDENTITY; m.nb];
    let mut i_a = vec![ArticulatedInertia::default(); m.nb];
    let mut local = vec![ArticulatedInertia::default(); m.nb];
    let mut vanishing = None;
    for config in 0..2 {
        for i in 1..m.nb {
            let k = (i - 1) as Real;
            let q = if config == 0 { (1.3 * (k + 1.0)).sin() } else { (0.7 + 2.9 * k).cos() };
            x_up[i] = m.joint_type[i].x_up(q, &m.x_tree[i]);
            i_a[i] = ArticulatedInertia::from(m.inertia[i]);
            local[i] = i_a[i];
        }
        let mut failed = None;
        for i in (1..m.nb).rev() {
            let jt = m.joint_type[i];
            let u = jt.articulated_s(&i_a[i]);
            let d = jt.s_dot(&u) + m.armature[i];
            let scale = jt.s_dot(&jt.articulated_s(&local[i])) + m.armature[i];
            if !(d > RELATIVE_PIVOT * scale) {
                failed = Some((i, d, scale));
                break;
            }
            let p = m.parent[i];
            if p != 0 {
                let projected = i_a[i].sub_outer(&u, 1.0 / d).transform_to_parent(&x_up[i]);
                local[p].add_assign(&i_a[i].transform_to_parent(&x_up[i]));
                i_a[p].add_assign(&projected);
            }
        }
        match failed {
            None => return Ok(()),
            Some(f) => {
                vanishing.get_or_insert(f);
            }
        }
    }
    let (i, d, scale) = vanishing.expect("both configurations were singular");
    Err(Error::InvalidJoint {
        joint: m.joint_names[i].clone(),
        reason: format!(
            "its motion is a combination of its descendants' motions for the inertia it carries \
             (articulated pivot {d:e} against its local scale {scale:e}), so the inertia matrix \
             is singular at every configuration: e.g. two prismatic joints along one axis in a \
             row, two revolute joints on one point with no inertia between them, or a point mass \
             on a floating base"
        ),
    })
}

fn check_inertia(body: &str, i: &Inertia) -> Result<()> {
    let bad =
        |reason: &str| Err(Error::InvalidInertia { body: body.to_string(), reason: reason.to_string() });
    if !i.is_finite() {
        return Err(Error::NonFinite { what: "inertia", at: Location::Body(body.to_string()) });
    }
    if i.m < 0.0 {
        return bad(&format!("negative mass {}", i.m));
    }
    let i_com = i.i_com();
    if i_com < -1e-12 * (1.0 + i.i_o.abs()) {
        return bad(&format!("negative rotational inertia {i_com} about the centre of mass"));
    }
    if i.m == 0.0 && (i.h[0] != 0.0 || i.h[1] != 0.0) {
        return bad("zero mass with a non-zero first moment");
    }
    Ok(())
}

/// `Some(c^2 + s^2)` when a hand-made transform's rotation part is not a rotation (a
/// `Transform` literal with `c`, `s` off the unit circle scales every vector it maps).
fn not_a_rotation(x: &Transform) -> Option<Real> {
    let norm = x.c * x.c + x.s * x.s;
    ((norm - 1.0).abs() > 1e-9).then_some(norm)
}

fn check_joint(j: &mut JointSpec) -> Result<()> {
    let bad = |reason: String| Err(Error::InvalidJoint { joint: j.name.clone(), reason });
    if !j.origin.is_finite() {
        return Err(Error::NonFinite { what: "joint origin", at: Location::Joint(j.name.clone()) });
    }
    if let Some(norm) = not_a_rotation(&j.origin) {
        return bad(format!("origin is not a rigid transform (c^2 + s^2 = {norm}, not 1)"));
    }
    if let Some(JointType::Prismatic { axis }) = j.kind {
        let n = (axis[0] * axis[0] + axis[1] * axis[1]).sqrt();
        if !n.is_finite() {
            return Err(Error::NonFinite { what: "joint axis", at: Location::Joint(j.name.clone()) });
        }
        if n < 1e-12 {
            return bad("zero-length prismatic axis".into());
        }
        j.kind = Some(JointType::Prismatic { axis: [axis[0] / n, axis[1] / n] });
    }
    let l = j.limits;
    if l.lower.is_nan() || l.upper.is_nan() || l.velocity.is_nan() || l.effort.is_nan() {
        return Err(Error::NonFinite { what: "joint limits", at: Location::Joint(j.name.clone()) });
    }
    if l.lower > l.upper {
        return bad(format!("lower limit {} above upper limit {}", l.lower, l.upper));
    }
    if l.lower == Real::INFINITY || l.upper == Real::NEG_INFINITY {
        return bad(format!("position limits [{}, {}] leave no position", l.lower, l.upper));
    }
    if l.effort < 0.0 || l.velocity < 0.0 {
        return bad("negative effort or velocity limit".into());
    }
    for (what, v) in [("damping", j.damping), ("armature", j.armature), ("friction", j.friction)] {
        if !v.is_finite() {
            return Err(Error::NonFinite { what, at: Location::Joint(j.name.clone()) });
        }
        if v < 0.0 {
            return bad(format!("negative {what} {v}"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Data, ExternalForces, aba, crba, ltdl_factor};

    /// A floating base that cannot be added (here: a negative mass on its last body) leaves the
    /// builder as it was, without the two intermediate bodies it had added first.
    #[test]
    fn failed_floating_base_adds_nothing() {
        let mut b = ModelBuilder::new();
        b.add_body("a", "world", JointSpec::revolute("j1"), Inertia::new(1.0, [0.3, 0.1], 0.02)).unwrap();
        let err = b.add_floating_base("torso", "world", Inertia::new(-1.0, [0.0, 0.0], 0.1)).unwrap_err();
        assert!(matches!(err, Error::InvalidInertia { ref body, .. } if body == "torso"), "{err}");
        assert!(!b.has_link("torso_x") && !b.has_link("torso_y") && !b.has_link("torso"));
        assert_eq!(b.build().unwrap().nv(), 1);
        // and the same name then goes in whole
        b.add_floating_base("torso", "world", Inertia::new(2.0, [0.0, 0.0], 0.1)).unwrap();
        assert_eq!(b.build().unwrap().joint_names_in_order()[1..], ["torso_x", "torso_y", "torso_theta"]);
    }

    /// The identity the singularity test rests on: ABA's pivots `D_i = S_i^T I^A_i S_i` are the
    /// pivots of the leaves-first LTDL factorisation of H, on a branched tree with prismatic joints.
    #[test]
    fn articulated_pivots_are_the_ltdl_pivots() {
        let mut b = ModelBuilder::new();
        b.add_body("a", "world", JointSpec::revolute("j1").at(0.1, 0.2), Inertia::new(1.0, [0.3, 0.1], 0.02))
            .unwrap();
        b.add_body(
            "s",
            "a",
            JointSpec::prismatic("j2", [0.6, 0.8]).at(0.5, 0.0),
            Inertia::new(0.7, [0.0, 0.2], 0.01),
        )
        .unwrap();
        b.add_body("c", "s", JointSpec::revolute_cw("j3").at(0.0, 0.4), Inertia::new(0.4, [0.2, 0.0], 0.005))
            .unwrap();
        b.add_body("d", "a", JointSpec::revolute("j4").at(-0.3, 0.1), Inertia::new(0.9, [0.0, -0.3], 0.03))
            .unwrap();
        let m = b.build().unwrap();
        let mut d = Data::new(&m);
        let q = [0.4, -0.2, 1.1, 2.0];
        aba(&m, &mut d, &q, &[0.0; 4], &[0.0; 4], ExternalForces::None).unwrap();
        let pivots: Vec<f64> = (1..m.nb).map(|i| 1.0 / d.d_inv[i]).collect();
        let mut h = crba(&m, &mut d, &q).unwrap().clone();
        ltdl_factor(&m, &mut h).unwrap();
        for k in 0..4 {
            assert!((h[(k, k)] - pivots[k]).abs() < 1e-13 * h[(k, k)], "{k}: {} vs {}", h[(k, k)], pivots[k]);
        }
    }
}
