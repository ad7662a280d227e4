//! The constraint quantities of the loop joints and couplings: the residual `phi(q)`, the
//! Jacobian `K(q) = d phi / d q`, and the bias `k(q, qd)` with `K qdd = k` (RBDA chapter 8).
//!
//! `K` is the exact derivative of the residual rows of [`super::joints`], built from the joint
//! axes in world coordinates `s_j` (motion vectors about the world origin): the world velocity
//! of a point P of body X is `sum_{j in path(X)} linear_at(s_j, P) qd_j` and its angular
//! velocity `sum_{j in path(X)} s_j.w qd_j`. `k = -Kdot qd` is minus the second time derivative
//! of `phi` with `qdd = 0`, from the velocity-product accelerations of the bodies.
//!
//! 1. poses; `s_j` for every joint;
//! 2. per loop joint: its frames in the world, the residual rows, the rows of K by walking
//!    from A and from B to the root, the motion row (motors);
//! 3. per coupling `q_j = a q_i + b`: `phi = q_j - a q_i - b`, `K = e_j - a e_i`, `k = 0`;
//! 4. (with qd) velocities and velocity-product accelerations; `k` row by row:
//!    revolute/weld position rows `k = -(a_B(p_B) - a_A(p_A))`, angle rows
//!    `k = -(alpha_B - alpha_A)`, the prismatic normal row
//!    `k = -(ndd . d + 2 nd . dd + n . ddd)` with `nd = -omega_A u`,
//!    `ndd = -alpha_A u - omega_A^2 n`.
//!
//! Cost: O(m d) for K (m rows, d the tree depth) plus O(n) for the accelerations. Allocates
//! nothing.

use super::LoopData;
use super::joints::{
    frame_world, linear_at, point_acceleration_world, point_velocity_world, relative_angle, residual_rows,
};
use crate::algorithms::kinematics::{poses, velocities};
use crate::error::{Result, check_vec};
use crate::model::{LoopJointType, Model};
use crate::spatial::{Motion, Real, cross2};

/// Checks sizes once (the loop data belongs to this model).
pub(crate) fn check_model(model: &Model, ld: &LoopData) -> Result<()> {
    let m = model.constraint_rows();
    if ld.rows != m || ld.k_mat.ncols() != model.nv() {
        return Err(crate::error::Error::SizeMismatch { what: "loop data rows", expected: m, got: ld.rows });
    }
    Ok(())
}

/// The position residual `phi(q)` into `ld.residual`, and `K(q)` into `ld.k_mat`. Returns the
/// largest absolute residual.
pub fn constraint_residual(model: &Model, ld: &mut LoopData, q: &[Real]) -> Result<Real> {
    check_vec("q", q, model.nv())?;
    check_model(model, ld)?;
    poses(model, &mut ld.tree, q);
    Ok(positions_unchecked(model, ld, q))
}

/// `phi(q)`, `K(q)` and `k(q, qd)` into `ld.residual`, `ld.k_mat`, `ld.k_vec` (and the loop
/// joints' motion rows into `ld.act_rows`). Leaves the poses and velocities in `ld.tree`.
pub fn evaluate_constraints(model: &Model, ld: &mut LoopData, q: &[Real], qd: &[Real]) -> Result<Real> {
    check_vec("q", q, model.nv())?;
    check_vec("qd", qd, model.nv())?;
    check_model(model, ld)?;
    poses(model, &mut ld.tree, q);
    let r = positions_unchecked(model, ld, q);
    bias_unchecked(model, ld, qd);
    Ok(r)
}

/// Residual, K and motion rows with poses done.
pub(crate) fn positions_unchecked(model: &Model, ld: &mut LoopData, q: &[Real]) -> Real {
    let tree = &ld.tree;
    for j in 1..model.nb {
        ld.s_world[j] = model.joint_type[j].world_s(&tree.x_world[j]);
    }
    ld.k_mat.fill(0.0);
    ld.act_rows.fill(0.0);
    let mut o = 0;
    let nl = model.loop_joints.len();
    let mut rmax: Real = 0.0;
    for (l, lj) in model.loop_joints.iter().enumerate() {
        let fa = frame_world(tree, lj.body_a, &lj.frame_a);
        let fb = frame_world(tree, lj.body_b, &lj.frame_b);
        ld.frame_a_world[l] = fa;
        ld.frame_b_world[l] = fb;
        let nr = lj.kind.rows();
        ld.row_start[l] = o;
        let mut rows = [0.0; 3];
        residual_rows(lj, &fa, &fb, &mut rows);
        for r in 0..nr {
            ld.residual[o + r] = rows[r];
            ld.row_owner[o + r] = l;
            rmax = rmax.max(rows[r].abs());
        }
        let (pa, pb) = (fa.r, fb.r);
        // contributions of body X's path with sign sg
        for (body, sg) in [(lj.body_b, 1.0), (lj.body_a, -1.0)] {
            let mut j = body;
            while j != 0 {
                let s = ld.s_world[j];
                let c = j - 1;
                let p_own = if sg > 0.0 { pb } else { pa };
                match lj.kind {
                    LoopJointType::Revolute => {
                        let v = linear_at(&s, p_own);
                        ld.k_mat[(o, c)] += sg * v[0];
                        ld.k_mat[(o + 1, c)] += sg * v[1];
                        ld.act_rows[(l, c)] += sg * s.w;
                    }
                    LoopJointType::Weld => {
                        let v = linear_at(&s, p_own);
                        ld.k_mat[(o, c)] += sg * s.w;
                        ld.k_mat[(o + 1, c)] += sg * v[0];
                        ld.k_mat[(o + 2, c)] += sg * v[1];
                    }
                    LoopJointType::Prismatic { axis } => {
                        let u = fa.inv_rotate(axis);
                        let d = [pb[0] - pa[0], pb[1] - pa[1]];
                        let v = linear_at(&s, p_own);
                        let mut nrow = cross2(u, v);
                        if sg < 0.0 {
                            // d/dt of n (rotating with A) contributes -(u . d) omega_A
                            nrow += (u[0] * d[0] + u[1] * d[1]) * s.w;
                        }
                        ld.k_mat[(o, c)] += sg * s.w;
                        ld.k_mat[(o + 1, c)] += sg * nrow;
                        // motor: relative velocity along u of the coincident points at p_B
                        let vb = linear_at(&s, pb);
                        ld.act_rows[(l, c)] += sg * (u[0] * vb[0] + u[1] * vb[1]);
                    }
                }
                j = model.parent[j];
            }
        }
        o += nr;
    }
    for (ci, c) in model.couplings.iter().enumerate() {
        ld.row_start[nl + ci] = o;
        ld.row_owner[o] = nl + ci;
        let r = q[c.joint] - c.multiplier * q[c.source] - c.offset;
        ld.residual[o] = r;
        rmax = rmax.max(r.abs());
        ld.k_mat[(o, c.joint)] += 1.0;
        ld.k_mat[(o, c.source)] -= c.multiplier;
        o += 1;
    }
    rmax
}

/// `k = -Kdot qd` into `ld.k_vec` (poses and `positions_unchecked` done). Leaves the body
/// velocities and velocity-product accelerations in `ld.tree.v`, `ld.tree.a`.
pub(crate) fn bias_unchecked(model: &Model, ld: &mut LoopData, qd: &[Real]) {
    let tree = &mut ld.tree;
    velocities(model, tree, qd);
    tree.a[0] = Motion::ZERO;
    for i in 1..model.nb {
        let p = model.parent[i];
        let vj = model.joint_type[i].s() * qd[i - 1];
        tree.a[i] = tree.x_up[i].apply_motion(&tree.a[p]) + tree.v[i].cross_motion(&vj);
    }
    let tree = &ld.tree;
    for (l, lj) in model.loop_joints.iter().enumerate() {
        let o = ld.row_start[l];
        let (fa, fb) = (ld.frame_a_world[l], ld.frame_b_world[l]);
        let (ra, rb) = (lj.frame_a.r, lj.frame_b.r);
        let aa = point_acceleration_world(tree, lj.body_a, ra);
        let ab = point_acceleration_world(tree, lj.body_b, rb);
        let alpha = tree.a[lj.body_b].w - tree.a[lj.body_a].w;
        match lj.kind {
            LoopJointType::Revolute => {
                ld.k_vec[o] = -(ab[0] - aa[0]);
                ld.k_vec[o + 1] = -(ab[1] - aa[1]);
            }
            LoopJointType::Weld => {
                ld.k_vec[o] = -alpha;
                ld.k_vec[o + 1] = -(ab[0] - aa[0]);
                ld.k_vec[o + 2] = -(ab[1] - aa[1]);
            }
            LoopJointType::Prismatic { axis } => {
                let u = fa.inv_rotate(axis);
                let n = [-u[1], u[0]];
                let d = [fb.r[0] - fa.r[0], fb.r[1] - fa.r[1]];
                let va = point_velocity_world(tree, lj.body_a, ra);
                let vb = point_velocity_world(tree, lj.body_b, rb);
                let dd = [vb[0] - va[0], vb[1] - va[1]];
                let ddd = [ab[0] - aa[0], ab[1] - aa[1]];
                let w_a = tree.v[lj.body_a].w;
                let al_a = tree.a[lj.body_a].w;
                let nd = [-w_a * u[0], -w_a * u[1]];
                let ndd = [-al_a * u[0] - w_a * w_a * n[0], -al_a * u[1] - w_a * w_a * n[1]];
                let phidd = ndd[0] * d[0]
                    + ndd[1] * d[1]
                    + 2.0 * (nd[0] * dd[0] + nd[1] * dd[1])
                    + n[0] * ddd[0]
                    + n[1] * ddd[1];
                ld.k_vec[o] = -alpha;
                ld.k_vec[o + 1] = -phidd;
            }
        }
    }
    let nl = model.loop_joints.len();
    for ci in 0..model.couplings.len() {
        ld.k_vec[ld.row_start[nl + ci]] = 0.0;
    }
}

/// The relative joint variables of the loop joints (angle for revolute, displacement for
/// prismatic, 0 for welds) after [`constraint_residual`] or [`evaluate_constraints`].
pub fn loop_joint_variable(model: &Model, ld: &LoopData, l: usize) -> Real {
    let (fa, fb) = (&ld.frame_a_world[l], &ld.frame_b_world[l]);
    match model.loop_joints[l].kind {
        LoopJointType::Revolute => relative_angle(fa, fb),
        _ => super::joints::joint_variable(&model.loop_joints[l], fa, fb),
    }
}
