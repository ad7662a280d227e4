//! Partial derivatives of the inverse dynamics: `d tau / d q` and `d tau / d qd` (and
//! `d tau / d qdd = H`, from [`crate::crba`]).
//!
//! Source: the RNEA (RBDA table 5.1) differentiated analytically in world coordinates, in the
//! manner of Carpentier and Mansard (RSS 2018) with planar vectors. A change of `q_j` turns the
//! subtree of j about the joint's axis `S_j`: every world quantity attached to it changes by
//! `S_j x` (`S_j x*` for forces), so that the derivatives reduce to composites over subtrees and
//! a few dot products per pair of a body and an ancestor. With `w = v_p`, `alpha = a_p` (the
//! parent's world velocity and acceleration, gravity included), `psi_j = S_j x w`,
//! `gamma_j = S_j x alpha - psi_j x w` (both without an angular part), and per body the map
//! `B_k psi = I_k (psi x v_k) + psi x* (I_k v_k) + v_k x* (I_k psi)`, which in the plane is
//! `psi_w beta_k` with `beta_k = 2 [c_k . v_k, -p_y, p_x]` (`c_k` the first moment of mass,
//! `p` the linear momentum, all in world coordinates; the other two columns cancel), so that
//! `B_k psi_j = 0`:
//!
//! 1. outward: world axes `S_i`, velocities, accelerations, inertias, joint forces `F_i`;
//! 2. inward: the composites `I^c_i`, `beta^c_i` and the world external forces `F^ext_i` of
//!    each subtree; per body `F^s_i = I^c_i S_i`, `b_i = beta^c_i . S_i`, `e_i = S_i x* F^ext_i`,
//!    `Phi_j = S_j x* (F_j + F^ext_j) - I^c_j gamma_j` and
//!    `Omega_j = (S_j)_w beta^c_j - 2 I^c_j psi_j`;
//! 3. for i in the subtree of j: `d tau_i / d q_j = -S_j . e_i - F^s_i . gamma_j`,
//!    `d tau_i / d qd_j = b_i (S_j)_w - 2 F^s_i . psi_j`; for i a proper ancestor of j:
//!    `d tau_i / d q_j = S_i . Phi_j`, `d tau_i / d qd_j = S_i . Omega_j`; every other entry is
//!    zero.
//!
//! External forces given in body coordinates turn with their bodies, so only world ones give
//! `F^ext` terms. Cost: O(n) for the passes and O(n d) dot products for a tree of depth d.
//!
//! The forward dynamics' derivatives follow by the chain rule through `tau(q, qd, qdd(q, qd,
//! tau)) = tau`: `d qdd / d q = -H^-1 d tau / d q`, `d qdd / d qd = -H^-1 d tau / d qd`,
//! `d qdd / d tau = H^-1`, with the inverse dynamics' derivatives at the ABA's `qdd`; each of the
//! 3n columns is one solve with H by the ABA's inward and outward passes on the articulated
//! inertias it left (RBDA table 7.1 with no velocity, gravity or external force), O(n) each,
//! four side by side in vector lanes, so O(n^2) in all ([`aba_derivatives`]). A chain of fewer
//! than 8 joints that `aba` gives to its fixed-size kernel solves with H's LTDL factor instead
//! (O(n^2) per column, cheaper than the passes at those sizes).
//!
//! Allocation-free after [`RneaDerivatives::new`] and [`AbaDerivatives::new`].

use crate::algorithms::aba::{aba, aba_articulated};
use crate::algorithms::crba::{crba_unchecked, short_chain_crba};
use crate::algorithms::ltdl::{ltdl_factor, solve_unchecked};
use crate::algorithms::rnea::{ExternalForces, rnea_passes};
use crate::algorithms::short_chain::short_chain_applies;
use crate::data::Data;
use crate::error::{Result, check_vec};
use crate::model::Model;
use crate::spatial::{Force, Inertia, Motion, Real};
use nalgebra::DMatrix;
use wide::f64x4;

/// The workspace and results of [`rnea_derivatives`]: `d tau / d q` and `d tau / d qd`, each
/// `nv x nv` (row i: `tau_i`, column j: the variable `q_j` or `qd_j`).
#[derive(Clone, Debug)]
pub struct RneaDerivatives {
    dtau_dq: DMatrix<Real>,
    dtau_dqd: DMatrix<Real>,
    /// Per body, world coordinates: the joint axis, velocity and acceleration.
    s: Vec<Motion>,
    v: Vec<Motion>,
    a: Vec<Motion>,
    /// Per subtree, world coordinates: the composite inertia, `beta^c` and the external forces.
    i_c: Vec<Inertia>,
    beta_c: Vec<Force>,
    f_ext_c: Vec<Force>,
    /// Per body: `F^s`, `b`, `e`, `Phi`, `Omega`, `psi`, `gamma` of the module documentation.
    f_s: Vec<Force>,
    b: Vec<Real>,
    e: Vec<Force>,
    phi: Vec<Force>,
    omega: Vec<Force>,
    psi: Vec<Motion>,
    gamma: Vec<Motion>,
}

impl RneaDerivatives {
    /// The buffers for `model` (all that [`rnea_derivatives`] writes).
    pub fn new(model: &Model) -> Self {
        let (n, nb) = (model.nv(), model.nb);
        RneaDerivatives {
            dtau_dq: DMatrix::zeros(n, n),
            dtau_dqd: DMatrix::zeros(n, n),
            s: vec![Motion::ZERO; nb],
            v: vec![Motion::ZERO; nb],
            a: vec![Motion::ZERO; nb],
            i_c: vec![Inertia::ZERO; nb],
            beta_c: vec![Force::ZERO; nb],
            f_ext_c: vec![Force::ZERO; nb],
            f_s: vec![Force::ZERO; nb],
            b: vec![0.0; nb],
            e: vec![Force::ZERO; nb],
            phi: vec![Force::ZERO; nb],
            omega: vec![Force::ZERO; nb],
            psi: vec![Motion::ZERO; nb],
            gamma: vec![Motion::ZERO; nb],
        }
    }

    /// `d tau / d q` of the last [`rnea_derivatives`].
    pub fn dtau_dq(&self) -> &DMatrix<Real> {
        &self.dtau_dq
    }

    /// `d tau / d qd` of the last [`rnea_derivatives`].
    pub fn dtau_dqd(&self) -> &DMatrix<Real> {
        &self.dtau_dqd
    }
}

/// `d tau / d q` and `d tau / d qd` of the inverse dynamics at `(q, qd, qdd)` under gravity and
/// `f_ext` into `out`; also leaves the RNEA's `tau` in `data.tau` (and its poses, velocities,
/// accelerations and joint forces in `data`).
pub fn rnea_derivatives(
    model: &Model,
    data: &mut Data,
    out: &mut RneaDerivatives,
    q: &[Real],
    qd: &[Real],
    qdd: &[Real],
    f_ext: ExternalForces,
) -> Result<()> {
    let n = model.nv();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_vec("qdd", qdd, n)?;
    f_ext.check(n)?;
    if out.dtau_dq.nrows() != n || out.s.len() != model.nb {
        return Err(crate::Error::SizeMismatch {
            what: "RneaDerivatives (made for another model)",
            expected: n,
            got: out.dtau_dq.nrows(),
        });
    }
    derivatives_unchecked(model, data, out, Some(q), qd, qdd, f_ext);
    Ok(())
}

/// [`rnea_derivatives`] after its checks; with `q` `None` at the poses already in `data` (the
/// ABA's, in [`aba_derivatives`]: its sines, cosines and poses are not formed twice).
fn derivatives_unchecked(
    model: &Model,
    data: &mut Data,
    out: &mut RneaDerivatives,
    q: Option<&[Real]>,
    qd: &[Real],
    qdd: &[Real],
    f_ext: ExternalForces,
) {
    let mut tau = std::mem::take(&mut data.tau);
    rnea_passes(model, data, q, Some(qd), Some(qdd), f_ext, true, tau.as_mut_slice());
    data.tau = tau;
    world_passes(model, data, out, f_ext);
    entries(model, out);
}

/// `beta = 2 [c . v, -p_y, p_x]` of a body of inertia `inertia` moving with `v` (world
/// coordinates): the one column of the module documentation's `B` that does not cancel.
#[inline(always)]
fn beta(inertia: &Inertia, v: &Motion) -> Force {
    let p = inertia.mul_motion(v);
    let c = inertia.h;
    Force::new(2.0 * (c[0] * v.vx + c[1] * v.vy), -2.0 * p.fy, 2.0 * p.fx)
}

/// Steps 1 and 2 of the module documentation, after the RNEA's passes (body coordinates).
fn world_passes(model: &Model, data: &Data, out: &mut RneaDerivatives, f_ext: ExternalForces) {
    let g = model.gravity;
    let base_a = Motion::new(0.0, -g[0], -g[1]);
    for i in 1..model.nb {
        let x = &data.x_world[i];
        let v = x.inv_apply_motion(&data.v[i]);
        let inertia = model.inertia[i].transform_to_parent(x);
        out.s[i] = model.joint_type[i].world_s(x);
        out.v[i] = v;
        out.a[i] = x.inv_apply_motion(&data.a[i]);
        out.i_c[i] = inertia;
        out.beta_c[i] = beta(&inertia, &v);
        out.f_ext_c[i] = match f_ext {
            ExternalForces::World(fe) => fe[i - 1],
            ExternalForces::None | ExternalForces::Body(_) => Force::ZERO,
        };
    }
    for i in (1..model.nb).rev() {
        let p = model.parent[i];
        let (s, ic, bc, fe) = (out.s[i], out.i_c[i], out.beta_c[i], out.f_ext_c[i]);
        let (w, alpha) = if p == 0 { (Motion::ZERO, base_a) } else { (out.v[p], out.a[p]) };
        let psi = s.cross_motion(&w);
        let gamma = s.cross_motion(&alpha) - psi.cross_motion(&w);
        let f = data.x_world[i].inv_apply_force(&data.f[i]);
        out.f_s[i] = ic.mul_motion(&s);
        out.b[i] = s.dot(&bc);
        out.e[i] = s.cross_force(&fe);
        out.phi[i] = s.cross_force(&(f + fe)) - ic.mul_motion(&gamma);
        out.omega[i] = bc * s.w - ic.mul_motion(&psi) * 2.0;
        out.psi[i] = psi;
        out.gamma[i] = gamma;
        if p != 0 {
            out.i_c[p] += ic;
            out.beta_c[p] += bc;
            out.f_ext_c[p] += fe;
        }
    }
}

/// Step 3 of the module documentation: each body i with itself and its ancestors j (local
/// slices: the stores into the matrices cannot alias the per-body vectors they read).
fn entries(model: &Model, out: &mut RneaDerivatives) {
    let (n, nb) = (model.nv(), model.nb);
    let (dq, dqd) = (out.dtau_dq.as_mut_slice(), out.dtau_dqd.as_mut_slice());
    dq.fill(0.0);
    dqd.fill(0.0);
    let (s, psi, gamma, parent) = (&out.s[..nb], &out.psi[..nb], &out.gamma[..nb], &model.parent[..nb]);
    let (f_s, b, e, phi, omega) =
        (&out.f_s[..nb], &out.b[..nb], &out.e[..nb], &out.phi[..nb], &out.omega[..nb]);
    for i in 1..nb {
        let (f_s, b, e, phi, omega) = (f_s[i], b[i], e[i], phi[i], omega[i]);
        let r = i - 1;
        // j = i: the diagonal
        let (sj, pj, gj) = (s[i], psi[i], gamma[i]);
        dq[r * n + r] = -sj.dot(&e) - gj.dot(&f_s);
        dqd[r * n + r] = b * sj.w - 2.0 * pj.dot(&f_s);
        let mut j = parent[i];
        while j != 0 {
            let (sj, pj, gj) = (s[j], psi[j], gamma[j]);
            let c = j - 1;
            // row i, column j (i in the subtree of j), and row j, column i (j above i)
            dq[c * n + r] = -sj.dot(&e) - gj.dot(&f_s);
            dqd[c * n + r] = b * sj.w - 2.0 * pj.dot(&f_s);
            dq[r * n + c] = sj.dot(&phi);
            dqd[r * n + c] = sj.dot(&omega);
            j = parent[j];
        }
    }
}

/// The workspace and results of [`aba_derivatives`]: `d qdd / d q`, `d qdd / d qd` and
/// `d qdd / d tau = H^-1`, each `nv x nv`, with the inverse dynamics' derivatives they come from.
#[derive(Clone, Debug)]
pub struct AbaDerivatives {
    rnea: RneaDerivatives,
    dqdd_dq: DMatrix<Real>,
    dqdd_dqd: DMatrix<Real>,
    dqdd_dtau: DMatrix<Real>,
    qdd: Vec<Real>,
    /// The solves' right-hand sides (per joint variable), articulated forces, joint forces and
    /// accelerations (per body), [`LANES`] solves at a time.
    rhs: Vec<[Real; LANES]>,
    p: Vec<Lanes3>,
    u: Vec<f64x4>,
    acc: Vec<Lanes3>,
}

/// A 3-vector (motion or force) for each of [`LANES`] solves, component by component.
type Lanes3 = [f64x4; 3];

/// How many solves [`articulated_solve`] runs side by side: independent chains of dependent
/// operations that the processor overlaps, where one solve waits on each body's parent.
const LANES: usize = 4;

impl AbaDerivatives {
    /// The buffers for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.nv();
        AbaDerivatives {
            rnea: RneaDerivatives::new(model),
            dqdd_dq: DMatrix::zeros(n, n),
            dqdd_dqd: DMatrix::zeros(n, n),
            dqdd_dtau: DMatrix::zeros(n, n),
            qdd: vec![0.0; n],
            rhs: vec![[0.0; LANES]; n],
            p: vec![[f64x4::ZERO; 3]; model.nb],
            u: vec![f64x4::ZERO; model.nb],
            acc: vec![[f64x4::ZERO; 3]; model.nb],
        }
    }

    /// `d qdd / d q` of the last [`aba_derivatives`].
    pub fn dqdd_dq(&self) -> &DMatrix<Real> {
        &self.dqdd_dq
    }

    /// `d qdd / d qd` of the last [`aba_derivatives`].
    pub fn dqdd_dqd(&self) -> &DMatrix<Real> {
        &self.dqdd_dqd
    }

    /// `d qdd / d tau = H^-1` of the last [`aba_derivatives`].
    pub fn dqdd_dtau(&self) -> &DMatrix<Real> {
        &self.dqdd_dtau
    }

    /// The accelerations the derivatives were taken at.
    pub fn qdd(&self) -> &[Real] {
        &self.qdd
    }

    /// The inverse dynamics' derivatives at `(q, qd, qdd)`.
    pub fn rnea(&self) -> &RneaDerivatives {
        &self.rnea
    }
}

/// `d qdd / d q`, `d qdd / d qd` and `d qdd / d tau` of the forward dynamics at `(q, qd, tau)`
/// under gravity and `f_ext` into `out` (see the module documentation); `qdd` itself is
/// `out.qdd()`.
pub fn aba_derivatives(
    model: &Model,
    data: &mut Data,
    out: &mut AbaDerivatives,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
    f_ext: ExternalForces,
) -> Result<()> {
    let n = model.nv();
    check_vec("tau", tau, n)?;
    if out.qdd.len() != n {
        return Err(crate::Error::SizeMismatch {
            what: "AbaDerivatives (made for another model)",
            expected: n,
            got: out.qdd.len(),
        });
    }
    // a short chain below 8 joints (where `ltdl` factors and solves on fixed-size arrays): the
    // forward dynamics by its fixed-size kernel and the solves with H's factor, cheaper than
    // the passes there (docs/benchmarks.md, "Measured choices"); otherwise the ABA's passes,
    // whose articulated inertias the solves reuse
    let dense = short_chain_applies(model) && n < 8;
    if dense {
        aba(model, data, q, qd, tau, f_ext)?;
    } else {
        aba_articulated(model, data, q, qd, tau, f_ext)?;
    }
    out.qdd.copy_from_slice(data.qdd.as_slice());
    if out.rnea.dtau_dq.nrows() != n || out.rnea.s.len() != model.nb {
        return Err(crate::Error::SizeMismatch {
            what: "AbaDerivatives (made for another model)",
            expected: n,
            got: out.rnea.dtau_dq.nrows(),
        });
    }
    check_vec("qdd", &out.qdd, n)?;
    // at the forward dynamics' poses; the RNEA's passes leave the ABA's articulated inertias in
    // `data` as they were
    derivatives_unchecked(model, data, &mut out.rnea, None, qd, &out.qdd, f_ext);
    if dense {
        // H at the same poses, its factor, and the 3n columns solved in place
        if !short_chain_crba(model, data, None) {
            crba_unchecked(model, data);
        }
        data.l.copy_from(&data.h);
        ltdl_factor(model, &mut data.l)?;
        for c in 0..n {
            for (dst, src) in [(&mut out.dqdd_dq, &out.rnea.dtau_dq), (&mut out.dqdd_dqd, &out.rnea.dtau_dqd)]
            {
                let col = &mut dst.as_mut_slice()[c * n..(c + 1) * n];
                for (d, s) in col.iter_mut().zip(&src.as_slice()[c * n..(c + 1) * n]) {
                    *d = -s;
                }
                solve_unchecked(model, &data.l, col);
            }
            let col = &mut out.dqdd_dtau.as_mut_slice()[c * n..(c + 1) * n];
            col.fill(0.0);
            col[c] = 1.0;
            solve_unchecked(model, &data.l, col);
        }
        return Ok(());
    }
    // the 3n solves, LANES at a time: column c of [-d tau / d q, -d tau / d qd, I]
    for first in (0..3 * n).step_by(LANES) {
        for lane in 0..LANES {
            let c = first + lane;
            let src = match c / n {
                0 => out.rnea.dtau_dq.column(c % n),
                1 => out.rnea.dtau_dqd.column(c % n),
                _ => {
                    for (k, rhs) in out.rhs.iter_mut().enumerate() {
                        rhs[lane] = Real::from(u8::from(c == 2 * n + k));
                    }
                    continue;
                }
            };
            for (rhs, s) in out.rhs.iter_mut().zip(src.as_slice()) {
                rhs[lane] = -s;
            }
        }
        articulated_solve(model, data, &mut out.p, &mut out.u, &mut out.acc, &mut out.rhs);
        for lane in 0..LANES {
            let c = first + lane;
            let dst = match c / n {
                0 => &mut out.dqdd_dq,
                1 => &mut out.dqdd_dqd,
                2 => &mut out.dqdd_dtau,
                _ => continue,
            };
            for (d, rhs) in dst.column_mut(c % n).as_mut_slice().iter_mut().zip(&out.rhs) {
                *d = rhs[lane];
            }
        }
    }
    Ok(())
}

/// `b <- H^-1 b` for [`LANES`] right-hand sides (`b[k]`: joint variable k's entries) by the
/// ABA's inward and outward passes with no velocity, gravity or external force, on the
/// articulated inertias (`U_i`, `1 / D_i`) and poses that the last ABA left in `data`:
/// `u_i = b_i - S_i^T p_i`, `p_p += x_up[i]^T (p_i + U_i u_i / D_i)`; then `a' = x_up[i] a_p`,
/// `x_i = (u_i - U_i^T a') / D_i`, `a_i = a' + S_i x_i`. O(n). The vectors are stored by
/// component, each a row of the lanes, so that every step is one vector operation over them.
fn articulated_solve(
    model: &Model,
    data: &Data,
    p: &mut [Lanes3],
    u: &mut [f64x4],
    acc: &mut [Lanes3],
    b: &mut [[Real; LANES]],
) {
    let nb = model.nb;
    let (parent, joint) = (&model.parent[..nb], &model.joint_type[..nb]);
    let (x_up, u_vec, d_inv) = (&data.x_up[..nb], &data.u_vec[..nb], &data.d_inv[..nb]);
    let (p, u, acc, b) = (&mut p[..nb], &mut u[..nb], &mut acc[..nb], &mut b[..nb - 1]);
    let splat = f64x4::splat;
    for i in (1..nb).rev() {
        let (s, x, uv, up) = (joint[i].s(), x_up[i], u_vec[i], parent[i]);
        // taken, so that every p is zero again for the next solve (as `new` made them)
        let [pn, px, py] = std::mem::replace(&mut p[i], [f64x4::ZERO; 3]);
        let ui = f64x4::from(b[i - 1]) - (splat(s.w) * pn + splat(s.vx) * px + splat(s.vy) * py);
        u[i] = ui;
        if up != 0 {
            let k = ui * splat(d_inv[i]);
            let (f_n, fx, fy) = (pn + splat(uv.n) * k, px + splat(uv.fx) * k, py + splat(uv.fy) * k);
            // x_up^T f: rotated back, then the moment of the shifted force
            let (c, sn) = (splat(x.c), splat(x.s));
            let (gx, gy) = (c * fx - sn * fy, sn * fx + c * fy);
            let q = &mut p[up];
            q[0] += f_n + splat(x.r[0]) * gy - splat(x.r[1]) * gx;
            q[1] += gx;
            q[2] += gy;
        }
    }
    acc[0] = [f64x4::ZERO; 3];
    for i in 1..nb {
        let (s, x, uv) = (joint[i].s(), x_up[i], u_vec[i]);
        let [an, ax, ay] = acc[parent[i]];
        // x_up a_p: the velocity of the point at the body's origin, then rotated
        let (vx, vy) = (ax - an * splat(x.r[1]), ay + an * splat(x.r[0]));
        let (c, sn) = (splat(x.c), splat(x.s));
        let (wx, wy) = (c * vx + sn * vy, c * vy - sn * vx);
        let xi = (u[i] - (splat(uv.n) * an + splat(uv.fx) * wx + splat(uv.fy) * wy)) * splat(d_inv[i]);
        b[i - 1] = xi.to_array();
        acc[i] = [an + splat(s.w) * xi, wx + splat(s.vx) * xi, wy + splat(s.vy) * xi];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builder::{JointSpec, ModelBuilder};
    use crate::spatial::Inertia;
    use crate::{crba, models, rnea};

    /// A tree of every joint kind on rotated placements, in a numbering that is not
    /// depth-first (body 4 hangs on body 1 after body 3 on body 2).
    fn mixed_tree() -> Model {
        let mut b = ModelBuilder::new();
        let parents = ["world", "b1", "b2", "b1", "b4", "world", "b6"];
        for (i, p) in parents.iter().enumerate() {
            let x = i as Real;
            let joint = match i % 3 {
                0 => JointSpec::revolute(&format!("j{i}")),
                1 => JointSpec::prismatic(&format!("j{i}"), [(0.5 * x).cos(), (0.5 * x).sin()]),
                _ => JointSpec::revolute_cw(&format!("j{i}")),
            };
            let joint =
                JointSpec { armature: 0.02 * x, ..joint.at_pose(0.3 + 0.1 * x, -0.2 * x.sin(), 0.4 * x) };
            let inertia = Inertia::new(0.8 + 0.3 * x.cos(), [0.1 * x, -0.05], 0.03 + 0.01 * x);
            b.add_body(&format!("b{}", i + 1), p, joint, inertia).expect("valid");
        }
        b.build().expect("valid tree")
    }

    /// Central differences of the RNEA, step `h`, column by column.
    fn numeric(
        model: &Model,
        q: &[Real],
        qd: &[Real],
        qdd: &[Real],
        f_ext: ExternalForces,
        h: Real,
    ) -> (DMatrix<Real>, DMatrix<Real>) {
        let n = model.nv();
        let mut data = Data::new(model);
        let mut tau =
            |q: &[Real], qd: &[Real]| rnea(model, &mut data, q, qd, qdd, f_ext).expect("rnea").clone();
        let (mut dq, mut dqd) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        for j in 0..n {
            let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
            qp[j] += h;
            qm[j] -= h;
            dq.set_column(j, &((tau(&qp, qd) - tau(&qm, qd)) / (2.0 * h)));
            let (mut vp, mut vm) = (qd.to_vec(), qd.to_vec());
            vp[j] += h;
            vm[j] -= h;
            dqd.set_column(j, &((tau(q, &vp) - tau(q, &vm)) / (2.0 * h)));
        }
        (dq, dqd)
    }

    /// Against central differences (step 1e-6, where their truncation and rounding errors are
    /// both near 1e-9 of the scale) on a chain, the biped, the triple pendulum and a tree of
    /// every joint kind in a numbering that is not depth-first, with no, world and body
    /// external forces: to 1e-7 of each matrix's largest entry.
    #[test]
    fn matches_central_differences() {
        let tree = mixed_tree();
        let models = [models::revolute_chain(7), models::sagittal_biped(), models::triple_pendulum(), tree];
        for model in &models {
            let n = model.nv();
            let mut data = Data::new(model);
            let mut out = RneaDerivatives::new(model);
            let wave = |k: usize, s: Real| ((k as Real + 1.0) * s).sin();
            let (q, qd, qdd): (Vec<Real>, Vec<Real>, Vec<Real>) = (
                (0..n).map(|k| 1.3 * wave(k, 0.7)).collect(),
                (0..n).map(|k| wave(k, 1.9)).collect(),
                (0..n).map(|k| wave(k, 2.3)).collect(),
            );
            let fe: Vec<Force> =
                (0..n).map(|k| Force::new(0.3 * wave(k, 0.4), wave(k, 1.1), -0.5 * wave(k, 3.0))).collect();
            for f_ext in [ExternalForces::None, ExternalForces::World(&fe), ExternalForces::Body(&fe)] {
                rnea_derivatives(model, &mut data, &mut out, &q, &qd, &qdd, f_ext).expect("derivatives");
                let (dq, dqd) = numeric(model, &q, &qd, &qdd, f_ext, 1e-6);
                for (name, got, want) in
                    [("d tau/d q", out.dtau_dq(), &dq), ("d tau/d qd", out.dtau_dqd(), &dqd)]
                {
                    let scale = want.amax().max(1.0);
                    let err = (got - want).amax();
                    assert!(err <= 1e-7 * scale, "n {n}, {name}: {err:.2e} of {scale:.2e}\n{got}\n{want}");
                }
            }
        }
    }

    /// Under gravity alone (qd = qdd = 0): d tau / d qd is zero (tau is quadratic in qd), and
    /// d tau / d q is the derivative of the gravity torques, the Hessian of the potential
    /// energy, so symmetric.
    #[test]
    fn gravity_only_is_the_potential_hessian() {
        let model = models::sagittal_biped();
        let n = model.nv();
        let mut data = Data::new(&model);
        let mut out = RneaDerivatives::new(&model);
        let q: Vec<Real> = (0..n).map(|k| 0.4 * (k as Real * 1.7).sin()).collect();
        let zero = vec![0.0; n];
        rnea_derivatives(&model, &mut data, &mut out, &q, &zero, &zero, ExternalForces::None)
            .expect("derivatives");
        assert!(out.dtau_dqd().amax() == 0.0, "no velocity: no velocity derivative");
        let h = out.dtau_dq();
        let asym = (h - h.transpose()).amax();
        assert!(asym <= 1e-12 * h.amax(), "the gravity Hessian is symmetric: {asym:.2e}");
    }

    /// The forward dynamics' derivatives against central differences of the ABA (to 1e-6 of
    /// each matrix's largest entry: two solves deep) and `d qdd / d tau H = I` to 1e-12.
    #[test]
    fn aba_derivatives_match_central_differences() {
        let models = [models::revolute_chain(5), models::sagittal_biped(), mixed_tree()];
        for model in &models {
            let n = model.nv();
            let (mut data, mut fd) = (Data::new(model), Data::new(model));
            let mut out = AbaDerivatives::new(model);
            let wave = |k: usize, s: Real| ((k as Real + 1.0) * s).sin();
            let q: Vec<Real> = (0..n).map(|k| 1.1 * wave(k, 0.9)).collect();
            let qd: Vec<Real> = (0..n).map(|k| wave(k, 1.7)).collect();
            let tau: Vec<Real> = (0..n).map(|k| 2.0 * wave(k, 2.9)).collect();
            let fe: Vec<Force> =
                (0..n).map(|k| Force::new(0.2 * wave(k, 0.3), wave(k, 1.3), 0.4 * wave(k, 2.0))).collect();
            for f_ext in [ExternalForces::None, ExternalForces::World(&fe)] {
                aba_derivatives(model, &mut data, &mut out, &q, &qd, &tau, f_ext).expect("derivatives");
                let h = crba(model, &mut fd, &q).expect("crba").clone();
                let eye = out.dqdd_dtau() * &h;
                assert!((eye - DMatrix::identity(n, n)).amax() <= 1e-12, "n {n}: H^-1 H");
                let step = 1e-6;
                let mut qdd = |q: &[Real], qd: &[Real], tau: &[Real]| {
                    aba(model, &mut fd, q, qd, tau, f_ext).expect("aba").clone()
                };
                for (which, got) in
                    [(0, out.dqdd_dq().clone()), (1, out.dqdd_dqd().clone()), (2, out.dqdd_dtau().clone())]
                {
                    let mut want = DMatrix::zeros(n, n);
                    for j in 0..n {
                        let mut args = [q.clone(), qd.clone(), tau.clone()];
                        args[which][j] += step;
                        let plus = qdd(&args[0], &args[1], &args[2]);
                        args[which][j] -= 2.0 * step;
                        let minus = qdd(&args[0], &args[1], &args[2]);
                        want.set_column(j, &((plus - minus) / (2.0 * step)));
                    }
                    let scale = want.amax().max(1.0);
                    let err = (&got - &want).amax();
                    assert!(err <= 1e-6 * scale, "n {n}, variable {which}: {err:.2e} of {scale:.2e}");
                }
            }
        }
    }
}
