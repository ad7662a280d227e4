//! Re-rooting a model at a stance link: the robot stands on a passive revolute pin at a contact
//! point instead of hanging from its old root (a fixed pelvis, or a floating base).
//!
//! Source: RBDA section 4.1.2 (regular numbering) with the joint-reversal identity
//! `X_J(q)^-1 = X_J(-q)` of revolute and prismatic joints; it is how a URDF robot, rooted at its
//! pelvis, becomes the paper's mechanism on one point of support (joint 1 of eq. 1).
//!
//! 1. find the stance body S (a body or a welded link) and the contact point in S's
//!    coordinates; walk from S up to the base; the joints between the base and the robot's
//!    first massive (or branching) body R are dropped (a floating base's x, y, theta joints or a
//!    fixed root joint): the contact replaces them;
//! 2. new body frames: S's frame moves to the contact point (same axes); a body b on the path
//!    from S up to R, the parent of the path body c, takes the old joint frame of c as its frame
//!    (`F_b_x_b = x_tree[c]`); every other body keeps its frame;
//! 3. a joint off the path keeps its type, variable and direction, with
//!    `x_tree' = x_tree * E_p^-1` (E = new-from-old frame of the parent); a joint on the path is
//!    reversed: parent and child swap, `x_tree' = E_c^-1` and `q' = -q` (limits negated and
//!    swapped); the support joint is revolute on the base at `support_point`, its variable the
//!    world angle of S's axes;
//! 4. number the new tree in depth-first preorder from S (regular numbering), move inertias
//!    (`I' = E^-T I E^-1`) and frames with their bodies.
//!
//! The same physical motion has the same kinetic and potential energy in both models, so the
//! dynamics agree: with the old robot freed of its root and pinned at the contact, the torques
//! map by the joints' signs and the old root takes a pure force through the contact (tested).
//!
//! Cost: O(n).

use crate::error::{Error, Location, Result};
use crate::joint::{JointLimits, JointType};
use crate::model::{Frame, Model};

use crate::spatial::{Inertia, Real, Transform};

/// Options of [`reroot`].
#[derive(Clone, Debug, PartialEq)]
pub struct RerootOptions {
    /// Name of the new passive support joint.
    pub support_joint: String,
    /// World position of the support point.
    pub support_point: [Real; 2],
}

impl Default for RerootOptions {
    fn default() -> Self {
        RerootOptions { support_joint: "support".to_string(), support_point: [0.0, 0.0] }
    }
}

/// Where a joint of the re-rooted model comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointOrigin {
    /// The new support joint (its variable is the world angle of the stance link's axes).
    Support,
    /// Old joint `old` (q index in the old model); `q_new = sign * q_old`, the same for velocities,
    /// accelerations and forces; `sign = -1` for a reversed joint.
    Joint {
        /// q index in the old model.
        old: usize,
        /// +1 or -1.
        sign: Real,
    },
}

/// A re-rooted model and how it relates to the old one.
#[derive(Clone, Debug)]
pub struct Rerooted {
    /// The new model: body 1 is the stance link on the support joint.
    pub model: Model,
    /// For each new q index, where the joint comes from.
    pub joints: Vec<JointOrigin>,
    /// For each new body (index 0 the base), the old body index.
    pub old_body: Vec<usize>,
    /// For each new body, `new_x_old`: from the old body coordinates to the new ones.
    pub new_x_old: Vec<Transform>,
    /// Names of the old joints that were dropped (between the base and the robot).
    pub dropped: Vec<String>,
}

/// Re-roots `model` at the link `stance` (a body or a welded link), standing on a passive
/// revolute support joint at `contact` (in the link's coordinates).
pub fn reroot(model: &Model, stance: &str, contact: [Real; 2], options: &RerootOptions) -> Result<Rerooted> {
    if !(contact[0].is_finite() && contact[1].is_finite()) {
        return Err(Error::NonFinite { what: "contact point", at: Location::Link(stance.to_string()) });
    }
    let sp = options.support_point;
    if !(sp[0].is_finite() && sp[1].is_finite()) {
        return Err(Error::NonFinite { what: "support point", at: Location::Argument("reroot options") });
    }
    // 1. the stance body and the contact in its coordinates
    let (s, link_x_body) = match model.body_id(stance) {
        Ok(b) => (b, Transform::IDENTITY),
        Err(_) => {
            let f = model
                .frames
                .iter()
                .find(|f| f.name == stance)
                .ok_or_else(|| Error::UnknownName { kind: "link", name: stance.to_string() })?;
            (f.body, f.frame_x_body)
        }
    };
    if s == 0 {
        return Err(Error::InvalidJoint {
            joint: options.support_joint.clone(),
            reason: format!("stance link `{stance}` is the fixed base"),
        });
    }
    if model.constraint_rows() > 0 {
        return Err(Error::InvalidJoint {
            joint: options.support_joint.clone(),
            reason: format!(
                "re-rooting a model with {} loop-constraint rows is not supported",
                model.constraint_rows()
            ),
        });
    }
    let p_s = link_x_body.inv_apply_point(contact);
    // the robot's root: below the base, skip massless single-child bodies (floating base)
    if model.children[0].len() != 1 {
        return Err(Error::InvalidJoint {
            joint: options.support_joint.clone(),
            reason: format!(
                "the base carries {} separate trees; re-rooting needs one robot",
                model.children[0].len()
            ),
        });
    }
    let mut r = model.children[0][0];
    let mut dropped = vec![model.joint_names[r].clone()];
    while model.inertia[r].m == 0.0 && model.children[r].len() == 1 {
        r = model.children[r][0];
        dropped.push(model.joint_names[r].clone());
    }
    if !model.is_ancestor(r, s) {
        return Err(Error::InvalidJoint {
            joint: options.support_joint.clone(),
            reason: format!("stance link `{stance}` is part of the dropped root joints {dropped:?}"),
        });
    }
    if model.joint_names.contains(&options.support_joint) && !dropped.contains(&options.support_joint) {
        return Err(Error::DuplicateName { kind: "joint", name: options.support_joint.clone() });
    }
    // the path S -> R; on_path[b] = the path child of b (the body below it on the path)
    let nb_old = model.nb;
    let mut path_child = vec![usize::MAX; nb_old];
    let mut on_path = vec![false; nb_old];
    let mut b = s;
    on_path[s] = true;
    while b != r {
        let p = model.parent[b];
        path_child[p] = b;
        on_path[p] = true;
        b = p;
    }
    // 2. new frames E_b = F_b_x_b
    let mut e = vec![Transform::IDENTITY; nb_old];
    e[s] = Transform::translation(p_s);
    for b in 0..nb_old {
        if on_path[b] && b != s {
            e[b] = model.x_tree[path_child[b]];
        }
    }
    // the new tree: neighbours of each robot body; new parent of each body
    let in_robot: Vec<bool> = (0..nb_old).map(|b| b != 0 && model.is_ancestor(r, b)).collect();
    let mut new_parent_old = vec![usize::MAX; nb_old];
    for c in 1..nb_old {
        if !in_robot[c] || c == r {
            continue;
        }
        let p = model.parent[c];
        if on_path[c] {
            new_parent_old[p] = c; // reversed
        } else {
            new_parent_old[c] = p;
        }
    }
    let mut kids: Vec<Vec<usize>> = vec![Vec::new(); nb_old];
    for b in 1..nb_old {
        if in_robot[b] && b != s {
            kids[new_parent_old[b]].push(b);
        }
    }
    // 4. depth-first preorder from S
    let mut order = vec![0usize];
    let mut stack = vec![s];
    while let Some(b) = stack.pop() {
        order.push(b);
        for &k in kids[b].iter().rev() {
            stack.push(k);
        }
    }
    let nb = order.len();
    let mut new_index = vec![usize::MAX; nb_old];
    for (i, &b) in order.iter().enumerate() {
        new_index[b] = i;
    }
    // a clone keeps any other field of the model; every per-body field is rebuilt below
    let mut m = model.clone();
    m.nb = nb;
    m.parent = vec![0; nb];
    m.joint_type = vec![JointType::Revolute; nb];
    m.x_tree = vec![Transform::IDENTITY; nb];
    m.inertia = vec![model.inertia[0]; nb];
    m.body_names = vec![model.body_names[0].clone(); nb];
    m.joint_names = vec![String::new(); nb];
    m.limits = vec![JointLimits::default(); nb];
    m.damping = vec![0.0; nb];
    m.friction = vec![0.0; nb];
    m.armature = vec![0.0; nb];
    m.frames = Vec::new();
    m.children = vec![Vec::new(); nb];
    let mut joints = vec![JointOrigin::Support; nb - 1];
    let mut new_x_old = vec![Transform::IDENTITY; nb];
    for i in 1..nb {
        let b = order[i];
        new_x_old[i] = e[b];
        m.body_names[i] = model.body_names[b].clone();
        m.inertia[i] = transform_inertia(&model.inertia[b], &e[b]);
        if i == 1 {
            m.parent[1] = 0;
            m.joint_type[1] = JointType::Revolute;
            m.x_tree[1] = Transform::translation(sp);
            m.joint_names[1] = options.support_joint.clone();
            continue;
        }
        let p_old = new_parent_old[b];
        m.parent[i] = new_index[p_old];
        if model.parent[b] == p_old {
            // kept direction: joint of b
            m.joint_type[i] = model.joint_type[b];
            m.x_tree[i] = model.x_tree[b].compose(&e[p_old].inverse());
            m.joint_names[i] = model.joint_names[b].clone();
            m.limits[i] = model.limits[b];
            m.damping[i] = model.damping[b];
            m.friction[i] = model.friction[b];
            m.armature[i] = model.armature[b];
            joints[i - 1] = JointOrigin::Joint { old: b - 1, sign: 1.0 };
        } else {
            // reversed: the joint of p_old (a path body), whose old parent is b
            let j = p_old;
            m.joint_type[i] = model.joint_type[j];
            m.x_tree[i] = e[j].inverse();
            m.joint_names[i] = model.joint_names[j].clone();
            let l = model.limits[j];
            m.limits[i] = JointLimits { lower: -l.upper, upper: -l.lower, ..l };
            m.damping[i] = model.damping[j];
            m.friction[i] = model.friction[j];
            m.armature[i] = model.armature[j];
            joints[i - 1] = JointOrigin::Joint { old: j - 1, sign: -1.0 };
        }
    }
    for i in 1..nb {
        let p = m.parent[i];
        m.children[p].push(i);
    }
    for f in &model.frames {
        if f.body == 0 {
            m.frames.push(f.clone());
        } else if in_robot[f.body] {
            m.frames.push(Frame {
                name: f.name.clone(),
                body: new_index[f.body],
                frame_x_body: f.frame_x_body.compose(&e[f.body].inverse()),
            });
        }
    }
    m.refresh_topology();
    let old_body = order.clone();
    Ok(Rerooted { model: m, joints, old_body, new_x_old, dropped })
}

/// An inertia given in A coordinates, in B coordinates, for `b_x_a`.
fn transform_inertia(i: &Inertia, b_x_a: &Transform) -> Inertia {
    i.transform_to_child(b_x_a)
}

impl Rerooted {
    /// The new q (velocities, accelerations and forces alike) from the old model's robot joints,
    /// given the support angle; the dropped joints' entries of `old` are ignored.
    pub fn q_from_old(&self, old: &[Real], support_angle: Real, new: &mut [Real]) {
        for (k, j) in self.joints.iter().enumerate() {
            new[k] = match *j {
                JointOrigin::Support => support_angle,
                JointOrigin::Joint { old: o, sign } => sign * old[o],
            };
        }
    }
}
