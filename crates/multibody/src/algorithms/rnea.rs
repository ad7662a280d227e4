//! Inverse dynamics by the recursive Newton-Euler algorithm: `tau = ID(q, qd, qdd, f_ext)`.
//!
//! Source: RBDA table 5.1 with planar vectors (RBDA section 2.16). Gravity enters as a
//! fictitious acceleration of the base, `a_0 = -[0, g_x, g_y]`.
//!
//! 1. outward, i = 1..n: `x_up[i] = X_J(q_i) x_tree[i]` and `x_world[i]` (the poses, fused
//!    into this pass, with the sines and cosines of all joints taken first in one vectorised
//!    pass), `v_i = x_up[i] v_p + S_i qd_i`, `a_i = x_up[i] a_p + S_i qdd_i + v_i x S_i qd_i`,
//!    `f_i = I_i a_i + v_i x* I_i v_i - f_ext_i`;
//! 2. inward, i = n..1 (`f_i` is complete when i is reached): `tau_i = S_i^T f_i +
//!    armature_i qdd_i`, `f_p += x_up[i]^T f_i`.
//!
//! Cost: O(n). The bias vector `C(q, qd, f_ext)` is the same with `qdd = 0`; gravity torques
//! with `qd = qdd = 0` and no external force.

use crate::algorithms::kinematics::{joint_sin_cos, x_up_from};
use crate::data::{Data, Poses};
use crate::error::{Error, Location, Result, check_vec};
use crate::model::Model;
use crate::spatial::{Force, Motion, Real};
use nalgebra::DVector;

/// External forces on the moving bodies, one entry per body `1..=n` (index `i - 1`).
#[derive(Clone, Copy, Debug, Default)]
pub enum ExternalForces<'a> {
    /// No external force.
    #[default]
    None,
    /// Forces in world coordinates, about the world origin.
    World(&'a [Force]),
    /// Forces in each body's coordinates, about the body's origin.
    Body(&'a [Force]),
}

impl ExternalForces<'_> {
    pub(crate) fn check(&self, nv: usize) -> Result<()> {
        let f = match self {
            ExternalForces::None => return Ok(()),
            ExternalForces::World(f) | ExternalForces::Body(f) => f,
        };
        if f.len() != nv {
            return Err(Error::SizeMismatch { what: "external forces", expected: nv, got: f.len() });
        }
        if let Some(i) = f.iter().position(|x| !x.is_finite()) {
            return Err(Error::NonFinite { what: "external force", at: Location::Index(i) });
        }
        Ok(())
    }
}

/// Both passes of the RNEA, leaving the total joint forces in `data.f` and their projections
/// `S_i^T f_i (+ armature_i qdd_i)` in `out`. With `q` given the poses are formed in the
/// outward pass (they must not be stale in `data` otherwise).
#[inline(always)]
pub(crate) fn rnea_passes(
    model: &Model,
    data: &mut Data,
    q: Option<&[Real]>,
    qd: Option<&[Real]>,
    qdd: Option<&[Real]>,
    f_ext: ExternalForces,
    gravity: bool,
    out: &mut [Real],
) {
    let g = if gravity { model.gravity } else { [0.0, 0.0] };
    if let Some(q) = q {
        joint_sin_cos(model, data, q);
    }
    let nb = model.nb;
    // local slices of the disjoint fields: their pointers and lengths stay in registers through
    // the loops instead of being reloaded from `data` after every store
    let (x_up, x_world, v_all, a_all, f_all) = (
        &mut data.x_up[..nb],
        &mut data.x_world[..nb],
        &mut data.v[..nb],
        &mut data.a[..nb],
        &mut data.f[..nb],
    );
    let (sin_q, cos_q) = (&data.sin_q[..nb - 1], &data.cos_q[..nb - 1]);
    let (parent, joint, inertia_all, x_tree) =
        (&model.parent[..nb], &model.joint_type[..nb], &model.inertia[..nb], &model.x_tree[..nb]);
    v_all[0] = Motion::ZERO;
    a_all[0] = Motion::new(0.0, -g[0], -g[1]);
    // the parent's pose, velocity and acceleration from registers when it is the body just
    // done (along every chain segment: no wait on a store and its reload per body)
    let (mut xw_prev, mut v_prev, mut a_prev) = (x_world[0], v_all[0], a_all[0]);
    for i in 1..nb {
        let p = parent[i];
        let jt = joint[i];
        let (xw_p, v_p, a_p) =
            if p == i - 1 { (xw_prev, v_prev, a_prev) } else { (x_world[p], v_all[p], a_all[p]) };
        let x = match q {
            Some(q) => {
                let x = x_up_from(jt, q[i - 1], sin_q[i - 1], cos_q[i - 1], &x_tree[i]);
                x_up[i] = x;
                xw_prev = x.compose(&xw_p);
                x_world[i] = xw_prev;
                x
            }
            None => x_up[i],
        };
        let mut a = x.apply_motion(&a_p);
        if let Some(qdd) = qdd {
            jt.add_s(&mut a, qdd[i - 1]);
        }
        let inertia = &inertia_all[i];
        let f = match qd {
            Some(qd) => {
                let mut v = x.apply_motion(&v_p);
                jt.add_s(&mut v, qd[i - 1]);
                a += jt.v_cross_s(&v, qd[i - 1]);
                v_all[i] = v;
                v_prev = v;
                inertia.mul_motion(&a) + v.cross_force(&inertia.mul_motion(&v))
            }
            None => {
                v_all[i] = Motion::ZERO;
                v_prev = Motion::ZERO;
                inertia.mul_motion(&a)
            }
        };
        a_all[i] = a;
        a_prev = a;
        f_all[i] = match f_ext {
            ExternalForces::None => f,
            ExternalForces::World(fe) => f - x_world[i].apply_force(&fe[i - 1]),
            ExternalForces::Body(fe) => f - fe[i - 1],
        };
    }
    let out = &mut out[..nb - 1];
    let armature = &model.armature[..nb];
    // a child's force goes to its parent in registers when the parent is the next body of
    // the pass, through memory otherwise
    let mut carry = Force::ZERO;
    for i in (1..nb).rev() {
        let f = f_all[i] + carry;
        f_all[i] = f;
        let mut t = joint[i].s_dot(&f);
        if let Some(qdd) = qdd {
            t += armature[i] * qdd[i - 1];
        }
        out[i - 1] = t;
        let p = parent[i];
        carry = Force::ZERO;
        if p != 0 {
            let up = x_up[i].inv_apply_force(&f);
            if p == i - 1 {
                carry = up;
            } else {
                f_all[p] += up;
            }
        }
    }
}

/// Inverse dynamics: the generalized forces that give `qdd` at `(q, qd)` under gravity and
/// `f_ext`. Result in `data.tau`.
pub fn rnea<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[Real],
    qd: &[Real],
    qdd: &[Real],
    f_ext: ExternalForces,
) -> Result<&'a DVector<Real>> {
    let n = model.nv();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_vec("qdd", qdd, n)?;
    f_ext.check(n)?;
    let mut out = std::mem::take(&mut data.tau);
    rnea_passes(model, data, Some(q), Some(qd), Some(qdd), f_ext, true, out.as_mut_slice());
    data.tau = out;
    Ok(&data.tau)
}

/// [`rnea`] at the poses of the token `poses` (from [`crate::forward_kinematics`] or
/// [`crate::forward_kinematics_vel`] at the intended `q`): for a caller that wants several
/// inverse dynamics at one configuration, as the balance controller does (RBDL's
/// `update_kinematics = false`). Skips the joint sines and cosines and the poses, much of an
/// RNEA at small n. A stale token (the poses computed again since, or another `Data`'s) is
/// refused ([`Error::StalePoses`](crate::Error::StalePoses)). Result in `data.tau`.
pub fn rnea_at_poses<'a>(
    model: &Model,
    data: &'a mut Data,
    poses: Poses,
    qd: &[Real],
    qdd: &[Real],
    f_ext: ExternalForces,
) -> Result<&'a DVector<Real>> {
    data.check_poses(poses, "rnea_at_poses")?;
    let n = model.nv();
    check_vec("qd", qd, n)?;
    check_vec("qdd", qdd, n)?;
    f_ext.check(n)?;
    let mut out = std::mem::take(&mut data.tau);
    rnea_passes(model, data, None, Some(qd), Some(qdd), f_ext, true, out.as_mut_slice());
    data.tau = out;
    Ok(&data.tau)
}

/// The bias vector `C(q, qd, f_ext)` (Coriolis, centrifugal, gravity and external forces), so
/// that `H qdd + C = tau`. Result in `data.c`.
pub fn bias_forces<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[Real],
    qd: &[Real],
    f_ext: ExternalForces,
) -> Result<&'a DVector<Real>> {
    let n = model.nv();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    f_ext.check(n)?;
    let mut out = std::mem::take(&mut data.c);
    rnea_passes(model, data, Some(q), Some(qd), None, f_ext, true, out.as_mut_slice());
    data.c = out;
    Ok(&data.c)
}

/// `C` into `data.c` with poses already computed.
#[inline]
pub(crate) fn bias_unchecked(model: &Model, data: &mut Data, qd: &[Real], f_ext: ExternalForces) {
    let mut out = std::mem::take(&mut data.c);
    rnea_passes(model, data, None, Some(qd), None, f_ext, true, out.as_mut_slice());
    data.c = out;
}

/// Gravity torques `G(q)`: the generalized forces that hold the model still at `q`.
/// Result in `data.g`.
pub fn gravity_torques<'a>(model: &Model, data: &'a mut Data, q: &[Real]) -> Result<&'a DVector<Real>> {
    check_vec("q", q, model.nv())?;
    let mut out = std::mem::take(&mut data.g);
    rnea_passes(model, data, Some(q), None, None, ExternalForces::None, true, out.as_mut_slice());
    data.g = out;
    Ok(&data.g)
}
