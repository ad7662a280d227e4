//! Forward kinematics: body poses, velocities and accelerations; frame poses, velocities and
//! point Jacobians.
//!
//! Source: RBDA chapter 4 and the outward pass of the RNEA (RBDA table 5.1), with the planar
//! vectors of RBDA section 2.16:
//!
//! 1. `sin q`, `cos q` for all joints at once (one vectorised pass, `spatial::trig`);
//!    `x_up[i] = X_J(q_i) x_tree[i]`, `x_world[i] = x_up[i] x_world[parent(i)]`; on a chain of
//!    up to 8 joints on placements without rotation the world rotations come from the sines
//!    and cosines of the summed angles instead ([`summed_chain_poses`]), and `x_up` from the
//!    rotations of two neighbours;
//! 2. `v_i = x_up[i] v_parent + S_i qd_i`;
//! 3. `a_i = x_up[i] a_parent + S_i qdd_i + v_i x S_i qd_i`.
//!
//! Cost: O(n) for poses, velocities and accelerations; O(depth) for one frame's Jacobian.

use crate::data::{Data, Poses};
use crate::error::{Result, check_vec};
use crate::joint::JointType;
use crate::model::Model;
use crate::spatial::{Motion, Real, Transform, fma, trig};
use nalgebra::DMatrix;

/// Poses only: writes `x_up` and `x_world`; returns their token, for the functions that reuse
/// them ([`crate::rnea_at_poses`], [`crate::crba_rows_at_poses`]).
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[Real]) -> Result<Poses> {
    check_vec("q", q, model.nv())?;
    poses_of(model, data, q);
    Ok(data.current_poses())
}

/// The poses of the public entry points that start from q: a short chain on placements without
/// rotation from its summed angles ([`summed_chain_poses`]; a balance controller's augmented
/// chain, whose carriage is prismatic, at every control step), any other tree by [`poses`].
#[inline]
pub(crate) fn poses_of(model: &Model, data: &mut Data, q: &[Real]) {
    let t = &model.topology;
    let n = model.nv();
    let summed =
        t.chain && t.unrotated && (1..=SHORT_POSES).contains(&n) && SHORT[n - 1](model, data, q).is_some();
    if !summed {
        poses(model, data, q);
    }
}

/// Poses and velocities: writes `x_up`, `x_world`, `v`.
pub fn forward_kinematics_vel(model: &Model, data: &mut Data, q: &[Real], qd: &[Real]) -> Result<Poses> {
    check_vec("q", q, model.nv())?;
    check_vec("qd", qd, model.nv())?;
    poses_of(model, data, q);
    velocities(model, data, qd);
    Ok(data.current_poses())
}

/// Poses, velocities and accelerations (without gravity): writes `x_up`, `x_world`, `v`, `a`.
pub fn forward_kinematics_acc(
    model: &Model,
    data: &mut Data,
    q: &[Real],
    qd: &[Real],
    qdd: &[Real],
) -> Result<Poses> {
    check_vec("q", q, model.nv())?;
    check_vec("qd", qd, model.nv())?;
    check_vec("qdd", qdd, model.nv())?;
    poses_of(model, data, q);
    data.v[0] = Motion::ZERO;
    data.a[0] = Motion::ZERO;
    for i in 1..model.nb {
        let p = model.parent[i];
        let s = model.joint_type[i].s();
        let vj = s * qd[i - 1];
        let v = data.x_up[i].apply_motion(&data.v[p]) + vj;
        data.a[i] = data.x_up[i].apply_motion(&data.a[p]) + s * qdd[i - 1] + v.cross_motion(&vj);
        data.v[i] = v;
    }
    Ok(data.current_poses())
}

#[inline]
pub(crate) fn poses(model: &Model, data: &mut Data, q: &[Real]) {
    joint_sin_cos(model, data, q);
    let nb = model.nb;
    // the parent's pose from registers when it is the body just done (along a chain and along
    // every chain segment of a tree: no wait on a store and its reload per body), from memory
    // otherwise; every slice cut to the loop's length, so that only the parent index is checked
    let (x_up, x_world) = (&mut data.x_up[..nb], &mut data.x_world[..nb]);
    let (joint, x_tree, parent) = (&model.joint_type[..nb], &model.x_tree[..nb], &model.parent[..nb]);
    let n = nb - 1;
    let (q, sq, cq) = (&q[..n], &data.sin_q[..n], &data.cos_q[..n]);
    let mut prev = x_world[0];
    for i in 1..nb {
        let x = x_up_from(joint[i], q[i - 1], sq[i - 1], cq[i - 1], &x_tree[i]);
        let p = parent[i];
        let xp = if p == i - 1 { prev } else { x_world[p] };
        prev = x.compose(&xp);
        x_up[i] = x;
        x_world[i] = prev;
    }
}

/// The poses of a chain of N joints (senses `sign`) on placements without rotation, from the
/// summed joint angles: body i's angle is `theta_i = sum of sign_j q_j` up to i (a prismatic
/// joint's sense is 0: it keeps its parent's angle), so the rotations come from one block of
/// sines and cosines and no body waits for its parent's rotation product. `slides` gives the
/// joint types when some joints may be prismatic (`None`: all revolute, and no test per body).
/// Writes `x_up`, `x_world` (bodies 1..=N) with a new stamp, and the world poses into `xw` too
/// (the caller's registers or stack, not a reload from `data`); `None` (nothing written but the
/// stamp) when an angle is not finite or out of the sine kernel's range. The short-chain
/// kernels of CRBA and of the forward dynamics and [`forward_kinematics`] on short chains form
/// their poses here.
#[inline(always)]
pub(crate) fn summed_chain_poses<const N: usize>(
    data: &mut Data,
    slides: Option<&[JointType; N]>,
    sign: &[Real; N],
    q: &[Real; N],
    x_tree: &[Transform; N],
    xw: &mut [Transform; N],
) -> Option<()> {
    debug_assert_eq!(data.x_world[0], Transform::IDENTITY, "the base's pose is the world's");
    let _ = data.new_poses();
    let (mut theta, mut a) = ([0.0; N], 0.0);
    for i in 0..N {
        a += sign[i] * q[i];
        theta[i] = a;
    }
    let (sw, cw) = trig::sin_cos_in_range(&theta)?;
    let x_up = data.x_up.get_mut(1..)?.first_chunk_mut::<N>()?;
    let mut prev = Transform::IDENTITY;
    for i in 0..N {
        // a prismatic joint shifts its placement along its axis and keeps the parent's rotation
        let axis = match slides.map(|j| j[i]) {
            Some(JointType::Prismatic { axis }) => Some(axis),
            _ => None,
        };
        let r = match axis {
            Some(e) => [fma(q[i], e[0], x_tree[i].r[0]), fma(q[i], e[1], x_tree[i].r[1])],
            None => x_tree[i].r,
        };
        // the parent's origin added last: each body waits for one addition on its parent
        let t = prev.inv_rotate(r);
        let x = Transform { c: cw[i], s: sw[i], r: [prev.r[0] + t[0], prev.r[1] + t[1]] };
        // the joint's own rotation (by theta_i - theta_(i-1)) from the two bodies'
        x_up[i] = match axis {
            Some(_) => Transform { c: 1.0, s: 0.0, r },
            None => Transform { c: fma(x.c, prev.c, x.s * prev.s), s: fma(x.s, prev.c, -(x.c * prev.s)), r },
        };
        xw[i] = x;
        prev = x;
    }
    *data.x_world.get_mut(1..)?.first_chunk_mut::<N>()? = *xw;
    Some(())
}

/// The longest chain whose poses [`forward_kinematics`] takes from the summed angles.
const SHORT_POSES: usize = 8;

type PosesFn = fn(&Model, &mut Data, &[Real]) -> Option<()>;
/// One instance per length N (index N - 1) of [`short_chain_poses`].
const SHORT: [PosesFn; SHORT_POSES] = [
    short_chain_poses::<1>,
    short_chain_poses::<2>,
    short_chain_poses::<3>,
    short_chain_poses::<4>,
    short_chain_poses::<5>,
    short_chain_poses::<6>,
    short_chain_poses::<7>,
    short_chain_poses::<8>,
];

/// The poses of a short chain on placements without rotation (any joint types) by
/// [`summed_chain_poses`]; `None` when an angle is out of the sine kernel's range.
#[inline(never)]
fn short_chain_poses<const N: usize>(model: &Model, data: &mut Data, q: &[Real]) -> Option<()> {
    let joint: &[JointType; N] = model.joint_type.get(1..)?.first_chunk()?;
    let x_tree: &[Transform; N] = model.x_tree.get(1..)?.first_chunk()?;
    let sign: &[Real; N] = model.topology.signs.first_chunk()?;
    let mut xw = [Transform::IDENTITY; N];
    summed_chain_poses(data, Some(joint), sign, q.first_chunk()?, x_tree, &mut xw)
}

/// `data.sin_q`, `data.cos_q` for the joint variables from the model's first revolute one (the
/// leading prismatic joints use neither), in one vectorised pass.
#[inline(always)]
pub(crate) fn joint_sin_cos(model: &Model, data: &mut Data, q: &[Real]) {
    // every computation of the poses from q starts here: the poses get a new stamp
    let _ = data.new_poses();
    let k = model.topology.trig_from.min(q.len());
    trig::sin_cos_slice(&q[k..], &mut data.sin_q[k..], &mut data.cos_q[k..]);
}

/// `x_up[i] = X_J(q_i) x_tree[i]` from the joint's type, variable, and the sine and cosine of
/// [`joint_sin_cos`]: a revolute joint only rotates `x_tree` (4 multiplications), a prismatic
/// joint only shifts it.
#[inline(always)]
pub(crate) fn x_up_from(jt: JointType, q: Real, sq: Real, cq: Real, x_tree: &Transform) -> Transform {
    let (ct, st) = (x_tree.c, x_tree.s);
    match jt {
        JointType::Revolute => Transform { c: cq * ct - sq * st, s: sq * ct + cq * st, r: x_tree.r },
        JointType::RevoluteCw => Transform { c: cq * ct + sq * st, s: cq * st - sq * ct, r: x_tree.r },
        JointType::Prismatic { .. } => jt.x_up(q, x_tree),
    }
}

#[inline]
pub(crate) fn velocities(model: &Model, data: &mut Data, qd: &[Real]) {
    // as in `poses`: the parent's velocity from registers when it is the body just done, every
    // slice cut to the loop's length
    let nb = model.nb;
    let (v_all, x_up) = (&mut data.v[..nb], &data.x_up[..nb]);
    let (joint, parent, qd) = (&model.joint_type[..nb], &model.parent[..nb], &qd[..nb - 1]);
    v_all[0] = Motion::ZERO;
    let mut prev = Motion::ZERO;
    for i in 1..nb {
        let p = parent[i];
        let vp = if p == i - 1 { prev } else { v_all[p] };
        let mut v = x_up[i].apply_motion(&vp);
        joint[i].add_s(&mut v, qd[i - 1]);
        v_all[i] = v;
        prev = v;
    }
}

/// The pose of frame `frame` in world coordinates after [`forward_kinematics`]:
/// `(origin [x, y], angle)`. `frame` is an index from [`Model::frame_id`] (an index past
/// `model.frames` panics, as every frame function here does).
pub fn frame_pose(model: &Model, data: &Data, frame: usize) -> ([Real; 2], Real) {
    let f = &model.frames[frame];
    let x = f.frame_x_body.compose(&data.x_world[f.body]);
    (x.r, x.angle())
}

/// World position of a point given in body coordinates (after [`forward_kinematics`]).
#[inline]
pub fn body_point_world(data: &Data, body: usize, p: [Real; 2]) -> [Real; 2] {
    data.x_world[body].inv_apply_point(p)
}

/// Velocity in world coordinates of a point given in body coordinates, and the body's angular
/// velocity (after [`forward_kinematics_vel`]).
pub fn body_point_velocity(data: &Data, body: usize, p: [Real; 2]) -> ([Real; 2], Real) {
    let v = data.v[body];
    let local = [v.vx - v.w * p[1], v.vy + v.w * p[0]];
    (data.x_world[body].inv_rotate(local), v.w)
}

/// Velocity of frame `frame`'s origin in world coordinates and its angular velocity
/// (after [`forward_kinematics_vel`]).
pub fn frame_velocity(model: &Model, data: &Data, frame: usize) -> ([Real; 2], Real) {
    let f = &model.frames[frame];
    let p = f.frame_x_body.r;
    body_point_velocity(data, f.body, p)
}

/// The Jacobian of a point on a body, rows `[omega, vx, vy]` in world coordinates, written into
/// `out` (3 x nv; columns of joints that do not move the body are zero). Needs
/// [`forward_kinematics`] first.
///
/// # Panics
///
/// If `body` is not a body of the model or `out` has fewer than 3 rows or nv columns (use
/// `Data::jacobian`, or [`frame_jacobian`], for the right size).
pub fn body_point_jacobian(model: &Model, data: &Data, body: usize, p: [Real; 2], out: &mut DMatrix<Real>) {
    out.fill(0.0);
    let pw = data.x_world[body].inv_apply_point(p);
    let mut j = body;
    while j != 0 {
        // joint axis in world coordinates, as a motion vector about the world origin
        let s = model.joint_type[j].world_s(&data.x_world[j]);
        out[(0, j - 1)] = s.w;
        out[(1, j - 1)] = s.vx - s.w * pw[1];
        out[(2, j - 1)] = s.vy + s.w * pw[0];
        j = model.parent[j];
    }
}

/// The Jacobian of frame `frame`'s origin (see [`body_point_jacobian`]) into `data.jacobian`.
pub fn frame_jacobian<'a>(model: &Model, data: &'a mut Data, frame: usize) -> &'a DMatrix<Real> {
    let f = &model.frames[frame];
    let p = f.frame_x_body.r;
    let mut jac = std::mem::take(&mut data.jacobian);
    body_point_jacobian(model, data, f.body, p, &mut jac);
    data.jacobian = jac;
    &data.jacobian
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builder::{JointSpec, ModelBuilder};
    use crate::spatial::Inertia;

    /// A chain of `n` joints, prismatic (`slides`), counterclockwise and clockwise in turn, on
    /// placements without rotation, or each turned by 0.3 rad with `turned`.
    fn chain(n: usize, turned: bool) -> Model {
        let mut b = ModelBuilder::new();
        let mut parent = "world".to_string();
        for k in 0..n {
            let name = format!("b{k}");
            let jn = format!("j{k}");
            let joint = match k % 3 {
                0 => JointSpec::prismatic(&jn, [0.6, -0.8]),
                1 => JointSpec::revolute(&jn),
                _ => JointSpec::revolute_cw(&jn),
            };
            let (x, y) = (0.2 + 0.1 * k as Real, 0.03 * k as Real - 0.05);
            let joint = if turned { joint.at_pose(x, y, 0.3) } else { joint.at(x, y) };
            b.add_body(&name, &parent, joint, Inertia::new(1.0, [0.1, 0.0], 0.02)).expect("valid");
            parent = name;
        }
        b.build().expect("valid chain")
    }

    /// The poses of `forward_kinematics` against the composed poses of `poses`: up to
    /// `SHORT_POSES` joints of an unrotated chain (prismatic joints included) they come from the
    /// summed angles (one more rounding of an angle, so to 1e-14); a longer chain, a turned one
    /// and an angle out of the sine kernel's range take `poses` itself (bit for bit); relative to
    /// each entry's size, as a far prismatic joint shifts its body by 1e5.
    #[test]
    fn summed_poses_match_the_composed_poses() {
        for n in 1..=SHORT_POSES + 1 {
            for turned in [false, true] {
                let model = chain(n, turned);
                assert_eq!(model.topology().unrotated, !turned);
                for far in [false, true] {
                    let q: Vec<Real> = (0..n)
                        .map(|k| {
                            if far && k == n - 1 {
                                2e5
                            } else {
                                0.7 * (k as Real + 1.0).sin() + 0.1 * k as Real
                            }
                        })
                        .collect();
                    let (mut fast, mut composed) = (Data::new(&model), Data::new(&model));
                    forward_kinematics(&model, &mut fast, &q).expect("valid q");
                    poses(&model, &mut composed, &q);
                    // the far angle is out of the kernel's range unless the last joint is prismatic
                    let summed = !turned && n <= SHORT_POSES && !(far && n % 3 != 1);
                    let tol = if summed { 1e-14 } else { 0.0 };
                    for i in 1..=n {
                        for (what, a, b) in [
                            ("x_world", fast.x_world[i], composed.x_world[i]),
                            ("x_up", fast.x_up[i], composed.x_up[i]),
                        ] {
                            // relative to the entry (a far prismatic joint's shift is 1e5)
                            let d = [(a.c, b.c), (a.s, b.s), (a.r[0], b.r[0]), (a.r[1], b.r[1])];
                            let err =
                                d.iter().fold(0.0, |m: Real, (x, y)| m.max((x - y).abs() / y.abs().max(1.0)));
                            assert!(err <= tol, "n {n} turned {turned} far {far} body {i} {what}: {err:e}");
                        }
                    }
                }
            }
        }
    }
}
