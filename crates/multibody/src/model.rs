//! The model: an immutable description of a planar kinematic tree in regular numbering.
//!
//! Body 0 is the fixed base; every moving body `i` (1..=n) hangs on a one-degree-of-freedom
//! joint whose variable is `q[i - 1]`, and `parent[i] < i`. Fixed joints do not appear in the
//! model: the builder welds the child's inertia into its parent and keeps the child as a named
//! *link* and *frame* on that body. A 3-DoF planar floating base is three 1-DoF joints (x, y,
//! theta) with two massless intermediate bodies.

use crate::error::{Error, Result};
use crate::joint::{JointLimits, JointType};
use crate::spatial::{Inertia, Real, Transform};
/// A named frame rigidly attached to a body (end effector, foot, sensor, welded link).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Name.
    pub name: String,
    /// The body it is attached to (0 = fixed base).
    pub body: usize,
    /// `frame_x_body`: the frame's pose in body coordinates (`Transform::new(angle, origin)`).
    pub frame_x_body: Transform,
}

/// The type of a loop joint: the relative motion it allows between its two frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LoopJointType {
    /// Rotation about z: the frame origins coincide (2 constraint rows).
    Revolute,
    /// Translation along a unit in-plane axis given in the frame on body A: the frames keep
    /// their relative orientation and B's origin stays on A's axis line (2 constraint rows).
    Prismatic {
        /// Unit axis in the coordinates of the frame on body A.
        axis: [Real; 2],
    },
    /// No relative motion (3 constraint rows).
    Weld,
}

impl LoopJointType {
    /// Number of constraint rows this joint contributes in the plane (2, 2 or 3).
    #[inline]
    pub fn rows(&self) -> usize {
        match self {
            LoopJointType::Revolute | LoopJointType::Prismatic { .. } => 2,
            LoopJointType::Weld => 3,
        }
    }
}

/// A loop joint between a frame on body A (the predecessor) and a frame on body B (the
/// successor). When the loop is closed both frames coincide up to the joint's free motion.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopJoint {
    /// Name (unique among tree joints and loop joints).
    pub name: String,
    /// Revolute, prismatic or weld.
    pub kind: LoopJointType,
    /// Body A (0 = fixed base).
    pub body_a: usize,
    /// `frame_x_body` of the joint frame on body A (`Transform::new(angle, origin)` in A's
    /// body coordinates).
    pub frame_a: Transform,
    /// Body B (0 = fixed base).
    pub body_b: usize,
    /// `frame_x_body` of the joint frame on body B.
    pub frame_b: Transform,
    /// Whether a motor acts in this joint (torque for revolute, force for prismatic).
    pub actuated: bool,
    /// Effort limit of the motor (infinite when absent).
    pub effort: Real,
}

/// A coupling constraint `q[joint] = multiplier * q[source] + offset` (a URDF mimic joint).
#[derive(Clone, Debug, PartialEq)]
pub struct Coupling {
    /// The q index of the driven joint.
    pub joint: usize,
    /// The q index of the source joint.
    pub source: usize,
    /// The multiplier `a`.
    pub multiplier: Real,
    /// The offset `b`.
    pub offset: Real,
}

/// What the algorithms need to know about the shape of a tree, decided once when the model is
/// built: whether it is a serial chain, whether every placement is without rotation and whether
/// every joint is revolute too (a chain of such joints takes each body's angle as the sum of the
/// joint angles),
/// the joints' senses, each body's depth, where the bodies of a subtree are numbered
/// consecutively (depth-first numbering, as the URDF loader gives) its range, and from which
/// joint the poses need sines and cosines.
#[derive(Clone, Debug, PartialEq)]
pub struct Topology {
    pub(crate) chain: bool,
    pub(crate) unrotated_revolute: bool,
    /// Whether every placement is without rotation (any joint types).
    pub(crate) unrotated: bool,
    pub(crate) signs: Vec<Real>,
    pub(crate) depth: Vec<usize>,
    pub(crate) subtree_end: Vec<usize>,
    pub(crate) subtree_contiguous: Vec<bool>,
    /// The first joint variable whose sine and cosine the poses use: the leading prismatic
    /// joints (a floating base's x and y) need none.
    pub(crate) trig_from: usize,
}

impl Topology {
    /// The topology of the tree `parent` (regular numbering), with the joints' types and
    /// placements (slot 0 the base's).
    pub(crate) fn of(parent: &[usize], joint_type: &[JointType], x_tree: &[Transform]) -> Self {
        let nb = parent.len();
        let chain = (1..nb).all(|i| parent[i] == i - 1);
        // no rotation: cos 1 and sin +0 exactly (a sine of -0 takes the general way)
        let unrotated = |x: &Transform| x.c.to_bits() == 1.0f64.to_bits() && x.s.to_bits() == 0;
        let unrotated_revolute = (1..nb).all(|i| joint_type[i].is_revolute() && unrotated(&x_tree[i]));
        // the poses from the summed angles read no placement's rotation, so a sine of either
        // zero takes them (a model and its description's round trip, which may turn -0 into +0,
        // get the same poses)
        let all_unrotated = (1..nb).all(|i| x_tree[i].c == 1.0 && x_tree[i].s == 0.0);
        let signs = (1..nb)
            .map(|i| match joint_type[i] {
                JointType::Revolute => 1.0,
                JointType::RevoluteCw => -1.0,
                JointType::Prismatic { .. } => 0.0,
            })
            .collect();
        let mut depth = vec![0; nb];
        for i in 1..nb {
            depth[i] = depth[parent[i]] + 1;
        }
        // one past the last descendant, and the subtree's size, leaves first
        let mut subtree_end: Vec<usize> = (0..nb).map(|i| i + 1).collect();
        let mut size = vec![1usize; nb];
        for i in (1..nb).rev() {
            let p = parent[i];
            subtree_end[p] = subtree_end[p].max(subtree_end[i]);
            size[p] += size[i];
        }
        let subtree_contiguous = (0..nb).map(|i| subtree_end[i] - i == size[i]).collect();
        let trig_from = (1..nb).take_while(|&i| matches!(joint_type[i], JointType::Prismatic { .. })).count();
        Topology {
            chain,
            unrotated_revolute,
            unrotated: all_unrotated,
            signs,
            depth,
            subtree_end,
            subtree_contiguous,
            trig_from,
        }
    }

    /// Whether every body hangs on the one before it (`parent(i) = i - 1`).
    #[inline]
    pub fn is_chain(&self) -> bool {
        self.chain
    }

    /// Whether every joint is revolute (either sense) on a placement without rotation.
    #[inline]
    pub fn is_unrotated_revolute(&self) -> bool {
        self.unrotated_revolute
    }

    /// The sense of each joint in the order of q: +1 for a rotation about z, -1 about -z, 0 for
    /// a prismatic joint.
    #[inline]
    pub fn signs(&self) -> &[Real] {
        &self.signs
    }

    /// The depth of body `i` (0 for the base, 1 for a body on the base).
    #[inline]
    pub fn depth(&self, i: usize) -> usize {
        self.depth[i]
    }

    /// The largest depth of the tree.
    pub fn max_depth(&self) -> usize {
        self.depth.iter().copied().max().unwrap_or(0)
    }

    /// The bodies of the subtree rooted at body `i`, when they are numbered consecutively
    /// (`i..end`); `None` when other bodies are numbered between them.
    #[inline]
    pub fn subtree(&self, i: usize) -> Option<std::ops::Range<usize>> {
        self.subtree_contiguous[i].then(|| i..self.subtree_end[i])
    }
}

/// An immutable planar kinematic tree in regular numbering, built by [`ModelBuilder`] (or
/// [`crate::urdf::load`], which uses it) and read through accessors.
///
/// Per-body slices have one entry per body, the fixed base first (`parents()[i]`,
/// `inertias()[i]`, `body_names()[i]`); per-joint slices are indexed the same way, joint `i`
/// being the joint that moves body `i`, with slot 0 unused (`joint_types()[i]`, `limits()[i]`,
/// `joint_names()[i]`): joint `i` has the variable `q[i - 1]`.
///
/// [`ModelBuilder`]: crate::ModelBuilder
#[derive(Clone, Debug)]
pub struct Model {
    /// Number of bodies including the fixed base (`n + 1`).
    pub(crate) nb: usize,
    /// `parent[i] < i`; `parent[0] = 0` is unused.
    pub(crate) parent: Vec<usize>,
    /// Joint type of body `i` (slot 0 unused).
    pub(crate) joint_type: Vec<JointType>,
    /// `x_tree[i]`: from the parent body's coordinates to joint `i`'s frame.
    pub(crate) x_tree: Vec<Transform>,
    /// Rigid-body inertia of body `i` in its own coordinates (welded links included).
    pub(crate) inertia: Vec<Inertia>,
    /// Body names (`body_names[0]` is the base).
    pub(crate) body_names: Vec<String>,
    /// Joint names (`joint_names[0]` is empty).
    pub(crate) joint_names: Vec<String>,
    /// Limits of joint `i` (slot 0 unused).
    pub(crate) limits: Vec<JointLimits>,
    /// Viscous damping coefficient of joint `i` (N m s / rad or N s / m).
    pub(crate) damping: Vec<Real>,
    /// Coulomb friction of joint `i` (kept from descriptions; not used by the algorithms).
    pub(crate) friction: Vec<Real>,
    /// Rotor inertia added to joint `i`'s diagonal of H.
    pub(crate) armature: Vec<Real>,
    /// Named frames, welded links included.
    pub(crate) frames: Vec<Frame>,
    /// Gravity acceleration in world coordinates.
    pub(crate) gravity: [Real; 2],
    /// `children[i]`: the bodies whose parent is `i`.
    pub(crate) children: Vec<Vec<usize>>,
    /// Loop joints closing kinematic loops over the tree (RBDA chapter 8).
    pub(crate) loop_joints: Vec<LoopJoint>,
    /// Coupling constraints `q_joint = multiplier * q_source + offset` (URDF mimic joints),
    /// handled by the same projection machinery as the loop joints (one row each).
    pub(crate) couplings: Vec<Coupling>,
    /// Decided at build from the fields above.
    pub(crate) topology: Topology,
}

impl Model {
    /// Number of bodies including the fixed base (`nv() + 1`).
    #[inline]
    pub fn nb(&self) -> usize {
        self.nb
    }

    /// Number of degrees of freedom (`q.len()`).
    #[inline]
    pub fn nv(&self) -> usize {
        self.nb - 1
    }

    /// Same as [`Model::nv`]: every joint has one variable.
    #[inline]
    pub fn nq(&self) -> usize {
        self.nb - 1
    }

    /// The tree's shape, decided at build.
    #[inline]
    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    /// Whether the tree is a serial chain (`parent(i) = i - 1` for every body).
    #[inline]
    pub fn is_chain(&self) -> bool {
        self.topology.chain
    }

    /// Each body's parent (`parents()[i] < i`; slot 0, the base's, is 0).
    #[inline]
    pub fn parents(&self) -> &[usize] {
        &self.parent
    }

    /// Body `i`'s parent.
    #[inline]
    pub fn parent(&self, i: usize) -> usize {
        self.parent[i]
    }

    /// The bodies whose parent is body `i`, per body.
    #[inline]
    pub fn children(&self) -> &[Vec<usize>] {
        &self.children
    }

    /// Each joint's type (slot 0 unused).
    #[inline]
    pub fn joint_types(&self) -> &[JointType] {
        &self.joint_type
    }

    /// Joint `i`'s type.
    #[inline]
    pub fn joint_type(&self, i: usize) -> JointType {
        self.joint_type[i]
    }

    /// `x_tree[i]`: from the parent body's coordinates to joint `i`'s frame (slot 0 unused).
    #[inline]
    pub fn x_tree(&self) -> &[Transform] {
        &self.x_tree
    }

    /// Each body's rigid-body inertia in its own coordinates, welded links included (slot 0,
    /// the base's, is not used by the algorithms).
    #[inline]
    pub fn inertias(&self) -> &[Inertia] {
        &self.inertia
    }

    /// Body `i`'s inertia.
    #[inline]
    pub fn inertia(&self, i: usize) -> &Inertia {
        &self.inertia[i]
    }

    /// Body names (`body_names()[0]` is the base, `world`).
    #[inline]
    pub fn body_names(&self) -> &[String] {
        &self.body_names
    }

    /// Joint names by joint index (`joint_names()[0]` is empty); [`Model::joint_names_in_order`]
    /// gives them in the order of q.
    #[inline]
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// The joint names in the order of q.
    #[inline]
    pub fn joint_names_in_order(&self) -> &[String] {
        &self.joint_names[1..]
    }

    /// Each joint's position, velocity and effort limits (slot 0 unused; infinite when absent).
    #[inline]
    pub fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// Each joint's viscous damping (N m s / rad or N s / m; slot 0 unused).
    #[inline]
    pub fn damping(&self) -> &[Real] {
        &self.damping
    }

    /// Each joint's Coulomb friction (kept from descriptions, not simulated; slot 0 unused).
    #[inline]
    pub fn friction(&self) -> &[Real] {
        &self.friction
    }

    /// Each joint's rotor inertia, added to its diagonal entry of H (slot 0 unused).
    #[inline]
    pub fn armature(&self) -> &[Real] {
        &self.armature
    }

    /// The named frames, welded links included.
    #[inline]
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Gravity acceleration in world coordinates.
    #[inline]
    pub fn gravity(&self) -> [Real; 2] {
        self.gravity
    }

    /// The loop joints closing kinematic loops over the tree (empty for a tree).
    #[inline]
    pub fn loop_joints(&self) -> &[LoopJoint] {
        &self.loop_joints
    }

    /// The coupling constraints (URDF mimic joints).
    #[inline]
    pub fn couplings(&self) -> &[Coupling] {
        &self.couplings
    }

    /// The body index of a named body (0 = base).
    pub fn body_id(&self, name: &str) -> Result<usize> {
        self.body_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| Error::UnknownName { kind: "body", name: name.to_string() })
    }

    /// The body index (= q index + 1) of a named joint.
    pub fn joint_body(&self, name: &str) -> Result<usize> {
        self.joint_names
            .iter()
            .skip(1)
            .position(|n| n == name)
            .map(|p| p + 1)
            .ok_or_else(|| Error::UnknownName { kind: "joint", name: name.to_string() })
    }

    /// The index in q of a named joint.
    pub fn joint_index(&self, name: &str) -> Result<usize> {
        self.joint_body(name).map(|b| b - 1)
    }

    /// The index of a named frame.
    pub fn frame_id(&self, name: &str) -> Result<usize> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .ok_or_else(|| Error::UnknownName { kind: "frame", name: name.to_string() })
    }

    /// Whether body `a` is an ancestor of body `b` (inclusive: a body is its own ancestor).
    pub fn is_ancestor(&self, a: usize, b: usize) -> bool {
        if let Some(r) = self.topology.subtree(a) {
            return r.contains(&b);
        }
        let mut j = b;
        while j > a {
            j = self.parent[j];
        }
        j == a
    }

    /// Total mass of the moving bodies (welded links included; the base excluded).
    pub fn total_mass(&self) -> Real {
        self.inertia.iter().skip(1).map(|i| i.m).sum()
    }

    /// The index in `loop_joints` of a named loop joint.
    pub fn loop_joint_id(&self, name: &str) -> Result<usize> {
        self.loop_joints
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| Error::UnknownName { kind: "loop joint", name: name.to_string() })
    }

    /// Number of constraint rows of the loop joints and couplings (2 per revolute or prismatic
    /// loop joint, 3 per weld, 1 per coupling).
    pub fn constraint_rows(&self) -> usize {
        self.loop_joints.iter().map(|l| l.kind.rows()).sum::<usize>() + self.couplings.len()
    }

    /// The same tree without its loop joints and couplings: the spanning tree of RBDA chapter 8.
    pub fn spanning_tree(&self) -> Model {
        let mut m = self.clone();
        m.loop_joints.clear();
        m.couplings.clear();
        m
    }

    /// Whether the model has loop joints or couplings.
    pub fn has_loops(&self) -> bool {
        !self.loop_joints.is_empty() || !self.couplings.is_empty()
    }

    /// Mass of the subtree rooted at body `i`.
    pub fn subtree_mass(&self, i: usize) -> Real {
        match self.topology.subtree(i) {
            Some(r) => self.inertia[r].iter().map(|x| x.m).sum(),
            None => (i..self.nb).filter(|&j| self.is_ancestor(i, j)).map(|j| self.inertia[j].m).sum(),
        }
    }

    /// The topology decided again from the fields (after a change to the tree's shape).
    pub(crate) fn refresh_topology(&mut self) {
        self.topology = Topology::of(&self.parent, &self.joint_type, &self.x_tree);
    }
}
