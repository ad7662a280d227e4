//! Step 6 of the loader: what each URDF joint becomes in the plane, and which mimics and
//! subtrees the model can keep.
//!
//! 1. a locked joint is welded at its value; an unlocked one is classified against the plane
//!    (`classify`): fixed -> weld; revolute or continuous with its axis along +-n -> revolute
//!    (clockwise along -n); prismatic with its axis in the plane -> prismatic along the axis in
//!    the child's planar frame; planar in the plane, or floating on a massless root -> three
//!    joints x, y, theta; anything else is not planar (an error naming the joint, or welded at 0
//!    with `lock_nonplanar`);
//! 2. a root joint of the file that is planar or floating gives the base its own three joints,
//!    so the `floating_base` option adds none;
//! 3. a mimic whose follower or leader does not move in the model is dropped with a warning;
//! 4. after the mass properties (`build.rs`): every moving joint whose subtree has no mass is
//!    refused at once, with the values at which `lock_massless` welds them.
//!
//! Cost: O(joints + links).

use super::plane::Plane;
use super::read::Robot;
use super::{LoadOptions, MimicSpec, fmt3, repair};
use crate::error::{Error, Result};
use crate::spatial::{Inertia, Real};
use nalgebra::{Rotation3, Vector3};

/// The classification of a joint before building.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Kind {
    /// Revolute, clockwise when its axis is along -n.
    Revolute { cw: bool },
    /// Prismatic along `axis` in the child's planar frame.
    Prismatic { axis: [Real; 2] },
    /// Fixed in the file.
    Weld,
    /// Locked at `value` (by the user, or because it does not move in the plane).
    Locked { value: Real, nonplanar: bool },
    /// Three joints x, y, theta (a planar joint, or a floating root).
    Planar3,
}

impl Kind {
    /// Whether the joint is one moving joint of the model (which a mimic can couple).
    fn is_single_dof(&self) -> bool {
        matches!(self, Kind::Revolute { .. } | Kind::Prismatic { .. })
    }
}

/// What step 6 decided for the whole robot.
pub(super) struct Classes {
    /// Every joint's kind, in file order.
    pub kinds: Vec<Kind>,
    /// Whether the root gets a planar floating base from the builder.
    pub floating_root: bool,
    /// The mimics kept as couplings.
    pub mimics: Vec<MimicSpec>,
}

/// Steps 1 to 3: every joint's kind, whether the root floats, and the mimics kept.
pub(super) fn joints(
    robot: &Robot<'_>,
    plane: &Plane,
    options: &LoadOptions,
    warnings: &mut Vec<String>,
) -> Result<Classes> {
    let mut kinds: Vec<Kind> = Vec::with_capacity(robot.urdf.joints.len());
    let mut floating_root = options.floating_base;
    let root = robot.root;
    for (j, joint) in robot.urdf.joints.iter().enumerate() {
        let a = robot.axis_w(j);
        if let Some(&v) = robot.locks.get(&joint.name) {
            kinds.push(Kind::Locked { value: v, nonplanar: false });
            continue;
        }
        let parent_is_root = robot.link_index[joint.parent.link.as_str()] == root;
        let child_rot =
            robot.pose_w[robot.link_index[joint.child.link.as_str()]].rotation.to_rotation_matrix();
        let floating_ok = parent_is_root && robot.links[root].is_massless();
        let kind =
            classify(joint, &a, plane, options.tolerance, options.lock_nonplanar, floating_ok, &child_rot)?;
        if kind == Kind::Planar3 && parent_is_root {
            floating_root = false; // the file gives the base its own planar joint
        }
        kinds.push(kind);
    }
    let mimics = couplings(robot, &kinds, warnings);
    Ok(Classes { kinds, floating_root, mimics })
}

/// Step 3: the mimics whose follower and leader both move in the model; a warning for each
/// other one.
fn couplings(robot: &Robot<'_>, kinds: &[Kind], warnings: &mut Vec<String>) -> Vec<MimicSpec> {
    let mut kept = Vec::with_capacity(robot.mimics.len());
    for m in &robot.mimics {
        let follower = kinds[robot.joint_by_name[m.joint.as_str()]];
        let leader = kinds[robot.joint_by_name[m.leader.as_str()]];
        if follower.is_single_dof() && leader.is_single_dof() {
            kept.push(m.clone());
        } else {
            warnings.push(format!(
                "mimic `{}` follows `{}`, but one of them does not move in the model; the coupling is dropped",
                m.joint, m.leader
            ));
        }
    }
    kept
}

/// Step 1 for one unlocked joint: what it becomes in the plane with normal `n`, given its world
/// axis `a` at the reference configuration and the world rotation of its child link.
fn classify(
    joint: &urdf_rs::Joint,
    a: &Vector3<Real>,
    plane: &Plane,
    tol: Real,
    lock_nonplanar: bool,
    floating_ok: bool,
    child_rot: &Rotation3<Real>,
) -> Result<Kind> {
    let n = plane.n();
    let a = *a;
    let nonplanar = |reason: String| -> Result<Kind> {
        if lock_nonplanar {
            Ok(Kind::Locked { value: 0.0, nonplanar: true })
        } else {
            Err(Error::NotPlanar { joint: joint.name.clone(), reason })
        }
    };
    Ok(match joint.joint_type {
        urdf_rs::JointType::Fixed => Kind::Weld,
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
            let c = a.dot(&n);
            if a.cross(&n).norm() <= tol {
                Kind::Revolute { cw: c < 0.0 }
            } else {
                nonplanar(format!(
                    "its axis {} (world) is not parallel to the normal {} of the {} plane; lock it or choose another plane",
                    fmt3(&a),
                    fmt3(&n),
                    plane.name
                ))?
            }
        }
        urdf_rs::JointType::Prismatic => {
            if a.dot(&n).abs() <= tol {
                // in the child's planar frame (angle of the child link frame)
                let phi = plane.angle_of(child_rot);
                let d = plane.project(a.into());
                let (s, c) = phi.sin_cos();
                Kind::Prismatic { axis: [c * d[0] + s * d[1], -s * d[0] + c * d[1]] }
            } else {
                nonplanar(format!(
                    "its axis {} (world) leaves the {} plane (normal {}); lock it or choose another plane",
                    fmt3(&a),
                    plane.name,
                    fmt3(&n)
                ))?
            }
        }
        urdf_rs::JointType::Planar => {
            if a.cross(&n).norm() <= tol {
                Kind::Planar3
            } else {
                nonplanar(format!(
                    "it moves in the plane with normal {}, not in the {} plane (normal {})",
                    fmt3(&a),
                    plane.name,
                    fmt3(&n)
                ))?
            }
        }
        urdf_rs::JointType::Floating => {
            if floating_ok {
                Kind::Planar3
            } else {
                nonplanar(
                    "a floating joint below the root has 6 degrees of freedom; lock it (at 0) or make it the root joint"
                        .into(),
                )?
            }
        }
        urdf_rs::JointType::Spherical => {
            nonplanar("a spherical joint has 3 rotational degrees of freedom; lock it (at 0)".into())?
        }
    })
}

/// Step 4: refuses the moving joints whose subtrees have no mass, all at once.
pub(super) fn refuse_massless(robot: &Robot<'_>, kinds: &[Kind], inertias: &[Inertia]) -> Result<()> {
    let massless = massless_joints(robot, kinds, inertias);
    if massless.is_empty() {
        Ok(())
    } else {
        Err(Error::UrdfMasslessSubtrees { file: robot.file.to_string(), joints: massless })
    }
}

/// The moving joints whose child's subtree has no mass (relative to the robot's total, as the
/// builder's test), in file order, each with the value `lock_massless` welds it at.
fn massless_joints(robot: &Robot<'_>, kinds: &[Kind], inertias: &[Inertia]) -> Vec<(String, Real)> {
    let (urdf, link_index) = (robot.urdf, &robot.link_index);
    let mut subtree: Vec<Real> = inertias.iter().map(|i| i.m).collect();
    for &l in robot.order.iter().rev() {
        if let Some(j) = robot.parent_joint[l] {
            subtree[link_index[urdf.joints[j].parent.link.as_str()]] += subtree[l];
        }
    }
    let total: Real = inertias.iter().map(|i| i.m).sum();
    let mut out = Vec::new();
    for (j, joint) in urdf.joints.iter().enumerate() {
        let moving = matches!(kinds[j], Kind::Revolute { .. } | Kind::Prismatic { .. } | Kind::Planar3);
        if moving && !(subtree[link_index[joint.child.link.as_str()]] > 1e-12 * total) {
            let limited = robot.pre.joints_with_limit.contains(&joint.name)
                && matches!(joint.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic)
                && joint.limit.lower < joint.limit.upper;
            let value = if limited { repair::lock_value(joint.limit.lower, joint.limit.upper) } else { 0.0 };
            out.push((joint.name.clone(), value));
        }
    }
    out
}
