//! The model: an immutable description of a planar kinematic tree in regular numbering.
//!
//! Body 0 is the fixed base; every moving body `i` (1..=n) hangs on a one-degree-of-freedom
//! joint whose variable is `q[i - 1]`, and `parent[i] < i`. Fixed joints do not appear in the
//! model: the builder welds the child's inertia into its parent and keeps the child as a named
//! *link* and *frame* on that body. A 3-DoF planar floating base is three 1-DoF joints (x, y,
//! theta) with two massless intermediate bodies.

use crate::error::{Error, Result};
pub use crate::joint::{JointLimits, JointType};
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

/// An immutable planar kinematic tree. Build one with [`ModelBuilder`].
#[derive(Clone, Debug)]
pub struct Model {
    /// Number of bodies including the fixed base (`n + 1`).
    pub nb: usize,
    /// `parent[i] < i`; `parent[0] = 0` is unused.
    pub parent: Vec<usize>,
    /// Joint type of body `i` (slot 0 unused).
    pub joint_type: Vec<JointType>,
    /// `x_tree[i]`: from the parent body's coordinates to joint `i`'s frame.
    pub x_tree: Vec<Transform>,
    /// Rigid-body inertia of body `i` in its own coordinates (welded links included).
    pub inertia: Vec<Inertia>,
    /// Body names (`body_names[0]` is the base).
    pub body_names: Vec<String>,
    /// Joint names (`joint_names[0]` is empty).
    pub joint_names: Vec<String>,
    /// Limits of joint `i` (slot 0 unused).
    pub limits: Vec<JointLimits>,
    /// Viscous damping coefficient of joint `i` (N m s / rad or N s / m).
    pub damping: Vec<Real>,
    /// Coulomb friction of joint `i` (kept from descriptions; not used by the algorithms).
    pub friction: Vec<Real>,
    /// Rotor inertia added to joint `i`'s diagonal of H.
    pub armature: Vec<Real>,
    /// Named frames, welded links included.
    pub frames: Vec<Frame>,
    /// Gravity acceleration in world coordinates.
    pub gravity: [Real; 2],
    /// `children[i]`: the bodies whose parent is `i`.
    pub children: Vec<Vec<usize>>,
    /// Loop joints closing kinematic loops over the tree (RBDA chapter 8); see
    /// [`crate::loops`]. Empty for a tree.
    pub loop_joints: Vec<LoopJoint>,
    /// Coupling constraints `q_joint = multiplier * q_source + offset` (URDF mimic joints),
    /// handled by the same projection machinery as the loop joints (one row each).
    pub couplings: Vec<Coupling>,
}

impl Model {
    /// Whether the tree is a serial chain (every body hangs on the one before it,
    /// `parent(i) = i - 1`): the algorithms take their chain loops then.
    #[inline]
    pub fn is_chain(&self) -> bool {
        (1..self.nb).all(|i| self.parent[i] == i - 1)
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

    /// The joint names in the order of q.
    pub fn joint_names_in_order(&self) -> &[String] {
        &self.joint_names[1..]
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

    /// Whether the model has loop joints or couplings.
    pub fn has_loops(&self) -> bool {
        !self.loop_joints.is_empty() || !self.couplings.is_empty()
    }

    /// Mass of the subtree rooted at body `i`.
    pub fn subtree_mass(&self, i: usize) -> Real {
        (i..self.nb).filter(|&j| self.is_ancestor(i, j)).map(|j| self.inertia[j].m).sum()
    }
}
