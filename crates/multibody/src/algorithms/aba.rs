//! Forward dynamics by the articulated-body algorithm: `qdd = FD(q, qd, tau, f_ext)`.
//!
//! Source: RBDA table 7.1 with planar vectors (3x3 articulated inertias):
//!
//! 1. outward (with the poses `x_up[i]`, `x_world[i]` fused in, after the sines and cosines
//!    of all joints in one vectorised pass): `v_i = x_up[i] v_p + S_i qd_i`, `c_i = v_i x S_i qd_i`, `I^A_i = I_i`,
//!    `p^A_i = v_i x* I_i v_i - f_ext_i`;
//! 2. inward, i = n..1: `U_i = I^A_i S_i`, `D_i = S_i^T U_i + armature_i`,
//!    `u_i = tau_i - S_i^T p^A_i`; if the parent is not the base:
//!    `I^a = I^A_i - U_i U_i^T / D_i`, `p^a = p^A_i + I^a c_i + U_i u_i / D_i`,
//!    `I^A_p += x_up[i]^T I^a x_up[i]`, `p^A_p += x_up[i]^T p^a`;
//! 3. outward: `a_0 = -a_g`, `a' = x_up[i] a_p + c_i`, `qdd_i = (u_i - U_i^T a') / D_i`,
//!    `a_i = a' + S_i qdd_i`.
//!
//! Cost: O(n). A non-positive `D_i` (a massless subtree, or a NaN reaching it) is reported as
//! [`Error::SingularInertia`] instead of dividing by it.

use crate::algorithms::kinematics::{joint_sin_cos, x_up_from};
use crate::algorithms::rnea::ExternalForces;
use crate::algorithms::short_chain::short_chain_fd;
use crate::data::Data;
use crate::error::{Error, Result, check_vec};
use crate::model::Model;
use crate::spatial::{ArticulatedInertia, Force, Motion, Real};
use nalgebra::DVector;

/// Forward dynamics by ABA; result in `data.qdd`. A short chain of revolute joints on
/// placements without rotation takes the fixed-size kernel of
/// [`short_chain`](crate::algorithms::short_chain) instead (the same accelerations to rounding).
pub fn aba<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
    f_ext: ExternalForces,
) -> Result<&'a DVector<Real>> {
    // the kernel makes the same checks on its fixed-size arrays and declines a bad input,
    // which the general checks then report
    if let Some(r) = short_chain_fd(model, data, q, qd, tau, f_ext, false) {
        r?;
        return Ok(&data.qdd);
    }
    check_inputs(model, q, qd, tau, f_ext)?;
    aba_passes(model, data, q, qd, tau, f_ext)?;
    Ok(&data.qdd)
}

/// [`aba`] after its checks: for the simulator's stages, whose state may stop being finite
/// within a step (the simulator reports that after the step).
pub(crate) fn aba_unchecked(
    model: &Model,
    data: &mut Data,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
    f_ext: ExternalForces,
) -> Result<()> {
    match short_chain_fd(model, data, q, qd, tau, f_ext, false) {
        Some(r) => r.map(|_| ()),
        None => aba_passes(model, data, q, qd, tau, f_ext),
    }
}

/// [`aba`] and the force that the base transmits to body 1 across joint 1, in world coordinates
/// about the world origin (the support reaction of a robot standing on joint 1; what
/// [`crate::rnea`] at the resulting accelerations leaves in `data.f()[1]`, in body
/// coordinates), without a pass of inverse dynamics: `f_1 = I^A_1 a_1 + p^A_1` after the ABA's
/// passes, the bias forces and the composites' part in the short-chain kernel.
pub fn aba_with_base_force<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
    f_ext: ExternalForces,
) -> Result<(&'a DVector<Real>, Force)> {
    // the kernel checks its inputs as `check_inputs` does (see `aba`)
    let f1 = match short_chain_fd(model, data, q, qd, tau, f_ext, false) {
        Some(r) => r?,
        None => {
            check_inputs(model, q, qd, tau, f_ext)?;
            aba_passes(model, data, q, qd, tau, f_ext)?;
            if model.nb < 2 {
                return Ok((&data.qdd, Force::ZERO));
            }
            let f_body = data.i_a[1].mul_motion(&data.a[1]) + data.p_a[1];
            data.x_world[1].inv_apply_force(&f_body)
        }
    };
    Ok((&data.qdd, f1))
}

/// [`aba`] by its three passes whatever the topology, for a caller that goes on to use the
/// articulated inertias they leave in `data` (`U_i`, `1 / D_i`: the forward dynamics'
/// derivatives).
pub(crate) fn aba_articulated(
    model: &Model,
    data: &mut Data,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
    f_ext: ExternalForces,
) -> Result<()> {
    check_inputs(model, q, qd, tau, f_ext)?;
    aba_passes(model, data, q, qd, tau, f_ext)
}

/// The inputs of a forward dynamics: each vector of the model's length with finite entries.
fn check_inputs(model: &Model, q: &[Real], qd: &[Real], tau: &[Real], f_ext: ExternalForces) -> Result<()> {
    let n = model.nv();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_vec("tau", tau, n)?;
    f_ext.check(n)
}

/// The three passes, the poses formed in the first.
#[inline(always)]
fn aba_passes(
    model: &Model,
    data: &mut Data,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
    f_ext: ExternalForces,
) -> Result<()> {
    joint_sin_cos(model, data, q);
    let nb = model.nb;
    // local slices of the disjoint fields, cut to the loops' length: their pointers stay in
    // registers through the loops instead of being reloaded from `data` after every store
    let (x_up, x_world, v_all, a_all) =
        (&mut data.x_up[..nb], &mut data.x_world[..nb], &mut data.v[..nb], &mut data.a[..nb]);
    let (c_acc, i_a, p_a) = (&mut data.c_acc[..nb], &mut data.i_a[..nb], &mut data.p_a[..nb]);
    let (u_vec, d_inv, u_all) = (&mut data.u_vec[..nb], &mut data.d_inv[..nb], &mut data.u[..nb]);
    let (sin_q, cos_q) = (&data.sin_q[..nb - 1], &data.cos_q[..nb - 1]);
    let (parent, joint, inertia_all, x_tree, armature) = (
        &model.parent[..nb],
        &model.joint_type[..nb],
        &model.inertia[..nb],
        &model.x_tree[..nb],
        &model.armature[..nb],
    );
    let (q, qd, tau) = (&q[..nb - 1], &qd[..nb - 1], &tau[..nb - 1]);
    v_all[0] = Motion::ZERO;
    for i in 1..nb {
        let p = parent[i];
        let jt = joint[i];
        let x = x_up_from(jt, q[i - 1], sin_q[i - 1], cos_q[i - 1], &x_tree[i]);
        x_up[i] = x;
        x_world[i] = x.compose(&x_world[p]);
        let mut v = x.apply_motion(&v_all[p]);
        jt.add_s(&mut v, qd[i - 1]);
        v_all[i] = v;
        c_acc[i] = jt.v_cross_s(&v, qd[i - 1]);
        let inertia = &inertia_all[i];
        i_a[i] = ArticulatedInertia::from(*inertia);
        let pa = v.cross_force(&inertia.mul_motion(&v));
        p_a[i] = match f_ext {
            ExternalForces::None => pa,
            ExternalForces::World(fe) => pa - x_world[i].apply_force(&fe[i - 1]),
            ExternalForces::Body(fe) => pa - fe[i - 1],
        };
    }
    for i in (1..nb).rev() {
        let jt = joint[i];
        let uv = jt.articulated_s(&i_a[i]);
        let d = jt.s_dot(&uv) + armature[i];
        // `!(d > 0)` also catches NaN
        if !(d > 1e-300) {
            return Err(Error::SingularInertia { index: i - 1, pivot: d });
        }
        let di = 1.0 / d;
        let u = tau[i - 1] - jt.s_dot(&p_a[i]);
        u_vec[i] = uv;
        d_inv[i] = di;
        u_all[i] = u;
        let p = parent[i];
        if p != 0 {
            let ia = i_a[i].sub_outer(&uv, di);
            let pa = p_a[i] + ia.mul_motion(&c_acc[i]) + uv * (u * di);
            let x = x_up[i];
            let ia_p = ia.transform_to_parent(&x);
            i_a[p].add_assign(&ia_p);
            let pa_p = x.inv_apply_force(&pa);
            p_a[p] += pa_p;
        }
    }
    let g = model.gravity;
    let qdd_out = &mut data.qdd.as_mut_slice()[..nb - 1];
    a_all[0] = Motion::new(0.0, -g[0], -g[1]);
    for i in 1..nb {
        let a = x_up[i].apply_motion(&a_all[parent[i]]) + c_acc[i];
        let uv = &u_vec[i];
        let qdd = (u_all[i] - uv.n * a.w - uv.fx * a.vx - uv.fy * a.vy) * d_inv[i];
        qdd_out[i - 1] = qdd;
        let mut a = a;
        joint[i].add_s(&mut a, qdd);
        a_all[i] = a;
    }
    Ok(())
}
