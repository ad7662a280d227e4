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
//! `F^ext` terms. Cost: O(n) for the passes and O(n d) dot products for a tree of depth d; in a
//! deep tree numbered depth-first, per body j the entries of its subtree's bodies side by side
//! in vector lanes (column j's contiguous rows, and row j's entries).
//!
//! The forward dynamics' derivatives follow by the chain rule through `tau(q, qd, qdd(q, qd,
//! tau)) = tau`: `d qdd / d q = -H^-1 d tau / d q`, `d qdd / d qd = -H^-1 d tau / d qd`,
//! `d qdd / d tau = H^-1`, with the inverse dynamics' derivatives at the ABA's `qdd` (the joint
//! forces from the ABA's own velocities and accelerations). The entries of `[-d tau / d q,
//! -d tau / d qd, I]` are written straight into rows, one per joint variable with its entries of
//! every column in vector lanes, and the 3n columns are solved with H by the ABA's inward and
//! outward passes on the articulated inertias it left (RBDA table 7.1 with no velocity, gravity
//! or external force), in world coordinates, where nothing is transformed between bodies: O(n)
//! per column, O(n^2) in all ([`aba_derivatives`]). Three groups of four columns at a time run
//! over all bodies, with their forces and accelerations in registers from a body to the next one
//! numbered (through memory at a tree's other branches); in a chain the identity's columns skip
//! the bodies numbered above their own in the inward pass, where they are zero. Of the first 2n
//! columns, the blocks of twelve go straight into `[d qdd / d q, d qdd / d qd]` and the rest are
//! transposed back into it four by four; H^-1, symmetric, is read from the rows as they are. A
//! chain of fewer than 8 joints that `aba` gives to its fixed-size kernel solves with the LTDL factor
//! of H that the kernel formed for the accelerations instead, four columns at a time in lanes
//! (O(n^2) per column, cheaper than the passes at those sizes), with the world velocities and
//! accelerations formed outward from the rates.
//!
//! Allocation-free after [`RneaDerivatives::new`] and [`AbaDerivatives::new`].

use crate::algorithms::aba::aba_articulated;
use crate::algorithms::ltdl::solve_chain_lanes;
use crate::algorithms::rnea::{ExternalForces, rnea_passes};
use crate::algorithms::short_chain::{short_chain_applies, short_chain_fd};
use crate::data::Data;
use crate::error::{Result, check_vec};
use crate::model::Model;
use crate::spatial::{Force, Inertia, Motion, Real, fma};
use nalgebra::{DMatrix, DMatrixView, Dyn, U1};
use wide::f64x4;

/// The workspace and results of [`rnea_derivatives`]: `d tau / d q` and `d tau / d qd`, each
/// `nv x nv` (row i: `tau_i`, column j: the variable `q_j` or `qd_j`).
#[derive(Clone, Debug)]
pub struct RneaDerivatives {
    dtau_dq: DMatrix<Real>,
    dtau_dqd: DMatrix<Real>,
    passes: Passes,
}

/// The per-body quantities of the module documentation's steps 1 and 2, which step 3 reads.
#[derive(Clone, Debug)]
struct Passes {
    /// Per body, world coordinates: the joint axis, velocity and acceleration.
    s: Vec<Motion>,
    v: Vec<Motion>,
    a: Vec<Motion>,
    /// Per subtree, world coordinates: the composite inertia, `beta^c` and the external forces.
    i_c: Vec<Inertia>,
    beta_c: Vec<Force>,
    f_ext_c: Vec<Force>,
    /// Per body: `F^s`, `b`, `e`, `Phi`, `Omega` (for the ancestor walk), `psi`, `gamma` of the
    /// module documentation.
    f_s: Vec<Force>,
    b: Vec<Real>,
    e: Vec<Force>,
    phi: Vec<Force>,
    omega: Vec<Force>,
    psi: Vec<Motion>,
    gamma: Vec<Motion>,
    /// Per body, world coordinates: the joint force `F_i` (summed over the subtree).
    f_joint: Vec<Force>,
    /// `e`, `F^s`, `b`, `Phi` and `Omega` by component instead (`ROWS` rows of `nb`, in that
    /// order), for the entries' vector loops over a subtree's bodies.
    rows: Vec<Real>,
}

/// The components of [`Passes::rows`]: `e` (3), `F^s` (3), `b`, `Phi` (3), `Omega` (3).
const ROWS: usize = 13;

impl Passes {
    fn new(model: &Model) -> Self {
        let nb = model.nb;
        Passes {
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
            f_joint: vec![Force::ZERO; nb],
            rows: vec![0.0; ROWS * nb],
        }
    }
}

impl RneaDerivatives {
    /// The buffers for `model` (all that [`rnea_derivatives`] writes).
    pub fn new(model: &Model) -> Self {
        let n = model.nv();
        RneaDerivatives {
            dtau_dq: DMatrix::zeros(n, n),
            dtau_dqd: DMatrix::zeros(n, n),
            passes: Passes::new(model),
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

/// Where [`entries`] writes `d tau / d q` and `d tau / d qd`: entry `(r, c)` of both (row r:
/// `tau_r`, column c: `q_c` or `qd_c`), four rows of a column, or four columns of a row.
trait Sink {
    /// Zero every entry (a tree's pairs of bodies neither above the other stay so).
    fn clear(&mut self);
    fn put(&mut self, r: usize, c: usize, q: Real, qd: Real);
    /// Rows `r..r + 4` of column c.
    fn put_column4(&mut self, r: usize, c: usize, q: f64x4, qd: f64x4);
    /// Columns `c..c + 4` of row r.
    fn put_row4(&mut self, r: usize, c: usize, q: f64x4, qd: f64x4);
}

/// The two `n x n` matrices of [`RneaDerivatives`], column-major.
struct Columns<'a> {
    dq: &'a mut [Real],
    dqd: &'a mut [Real],
    n: usize,
}

impl Sink for Columns<'_> {
    fn clear(&mut self) {
        self.dq.fill(0.0);
        self.dqd.fill(0.0);
    }

    #[inline(always)]
    fn put(&mut self, r: usize, c: usize, q: Real, qd: Real) {
        self.dq[c * self.n + r] = q;
        self.dqd[c * self.n + r] = qd;
    }

    #[inline(always)]
    fn put_column4(&mut self, r: usize, c: usize, q: f64x4, qd: f64x4) {
        let at = c * self.n + r;
        self.dq[at..at + 4].copy_from_slice(q.as_array());
        self.dqd[at..at + 4].copy_from_slice(qd.as_array());
    }

    #[inline(always)]
    fn put_row4(&mut self, r: usize, c: usize, q: f64x4, qd: f64x4) {
        let (n, at) = (self.n, c * self.n + r);
        let (dq, dqd) = (&mut self.dq[at..at + 3 * n + 1], &mut self.dqd[at..at + 3 * n + 1]);
        let (q, qd) = (q.as_array(), qd.as_array());
        (dq[0], dq[n], dq[2 * n], dq[3 * n]) = (q[0], q[1], q[2], q[3]);
        (dqd[0], dqd[n], dqd[2 * n], dqd[3 * n]) = (qd[0], qd[1], qd[2], qd[3]);
    }
}

/// The right-hand sides of [`aba_derivatives`]' solves, row-major: row r (from `r stride`)
/// holds `-d tau_r / d q` in its first n entries and `-d tau_r / d qd` in the next n.
struct Rows<'a> {
    flat: &'a mut [Real],
    stride: usize,
    n: usize,
}

impl Sink for Rows<'_> {
    fn clear(&mut self) {
        for row in self.flat.chunks_exact_mut(self.stride) {
            row[..2 * self.n].fill(0.0);
        }
    }

    #[inline(always)]
    fn put(&mut self, r: usize, c: usize, q: Real, qd: Real) {
        // one range check for both entries (c < n)
        let (n, at) = (self.n, r * self.stride + c);
        let cut = &mut self.flat[at..at + n + 1];
        (cut[0], cut[n]) = (-q, -qd);
    }

    #[inline(always)]
    fn put_column4(&mut self, r: usize, c: usize, q: f64x4, qd: f64x4) {
        let (s, n) = (self.stride, self.n);
        let at = r * s + c;
        let cut = &mut self.flat[at..at + 3 * s + n + 1];
        let (q, qd) = ((-q).to_array(), (-qd).to_array());
        (cut[0], cut[s], cut[2 * s], cut[3 * s]) = (q[0], q[1], q[2], q[3]);
        (cut[n], cut[s + n], cut[2 * s + n], cut[3 * s + n]) = (qd[0], qd[1], qd[2], qd[3]);
    }

    #[inline(always)]
    fn put_row4(&mut self, r: usize, c: usize, q: f64x4, qd: f64x4) {
        let row = &mut self.flat[r * self.stride..][..2 * self.n];
        row[c..c + 4].copy_from_slice((-q).as_array());
        row[self.n + c..self.n + c + 4].copy_from_slice((-qd).as_array());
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
    if out.dtau_dq.nrows() != n || out.passes.s.len() != model.nb {
        return Err(crate::Error::SizeMismatch {
            what: "RneaDerivatives (made for another model)",
            expected: n,
            got: out.dtau_dq.nrows(),
        });
    }
    let sink = Columns { dq: out.dtau_dq.as_mut_slice(), dqd: out.dtau_dqd.as_mut_slice(), n };
    derivatives_unchecked(model, data, &mut out.passes, sink, Some(q), true, qd, qdd, f_ext);
    Ok(())
}

/// [`rnea_derivatives`] after its checks, into `sink`; with `q` `None` at the poses already in
/// `data` (the ABA's, in [`aba_derivatives`]: its sines, cosines and poses are not formed
/// twice, and no pass of inverse dynamics runs), and with `body_motion` at the velocities and
/// accelerations that the ABA's passes left there too; with `q` after the RNEA's passes (which
/// leave its tau, poses, velocities and accelerations in `data`).
#[allow(clippy::too_many_arguments)]
fn derivatives_unchecked(
    model: &Model,
    data: &mut Data,
    out: &mut Passes,
    sink: impl Sink,
    q: Option<&[Real]>,
    body_motion: bool,
    qd: &[Real],
    qdd: &[Real],
    f_ext: ExternalForces,
) {
    if q.is_some() {
        let mut tau = std::mem::take(&mut data.tau);
        rnea_passes(model, data, q, Some(qd), Some(qdd), f_ext, true, tau.as_mut_slice());
        data.tau = tau;
    }
    // the entries by subtrees where they are long enough for the vector loops to pay (more than
    // five bodies in a body's chain of ancestors on average; docs/benchmarks.md, "Measured
    // choices") and numbered consecutively
    let (n, nb) = (model.nv(), model.nb);
    let depth: usize = model.topology.depth[1..nb].iter().sum();
    let by_subtree = depth > 5 * n && (1..nb).all(|j| model.topology.subtree_contiguous[j]);
    // world external forces or not decided once here: without them `F^ext` and `e` are zero
    let motion = (body_motion, qd, qdd);
    if let ExternalForces::World(_) = f_ext {
        world_passes::<true>(model, data, out, motion, f_ext, by_subtree);
        entries::<true>(model, out, sink, by_subtree);
    } else {
        world_passes::<false>(model, data, out, motion, f_ext, by_subtree);
        entries::<false>(model, out, sink, by_subtree);
    }
}

/// `I m` for a motion `m` without angular part (`psi`, `gamma`): the products with its zero
/// skipped.
#[inline(always)]
fn mul_linear(inertia: &Inertia, m: &Motion) -> Force {
    Force::new(fma(-inertia.h[1], m.vx, inertia.h[0] * m.vy), inertia.m * m.vx, inertia.m * m.vy)
}

/// `m . f` for a motion `m` without angular part.
#[inline(always)]
fn dot_linear(m: &Motion, f: &Force) -> Real {
    m.vx * f.fx + m.vy * f.fy
}

/// `beta = 2 [c . v, -p_y, p_x]` of a body of inertia `inertia` moving with `v` (world
/// coordinates): the one column of the module documentation's `B` that does not cancel.
#[inline(always)]
fn beta(inertia: &Inertia, v: &Motion) -> Force {
    let p = inertia.mul_motion(v);
    let c = inertia.h;
    Force::new(2.0 * (c[0] * v.vx + c[1] * v.vy), -2.0 * p.fy, 2.0 * p.fx)
}

/// Steps 1 and 2 of the module documentation, from the poses in `data`: the world velocities
/// and accelerations (with `body_motion` those in `data`, turned; otherwise outward from the
/// rates `qd`, `qdd`: `v_i = v_p + S_i qd_i`, `a_i = a_p + S_i qdd_i + v_p x S_i qd_i`, gravity
/// as the base's acceleration), and the joint forces `F_i` summed in world coordinates over each
/// subtree, `I_k a_k + v_k x* I_k v_k` less the external force per body. `WORLD` says whether
/// `f_ext` is given in world coordinates; otherwise `F^ext` and `e` are zero, and neither is
/// formed nor stored.
fn world_passes<const WORLD: bool>(
    model: &Model,
    data: &Data,
    out: &mut Passes,
    (body_motion, qd, qdd): (bool, &[Real], &[Real]),
    f_ext: ExternalForces,
    by_subtree: bool,
) {
    let (n, nb) = (model.nv(), model.nb);
    let g = model.gravity;
    let base_a = Motion::new(0.0, -g[0], -g[1]);
    // local slices cut to the loops' length: no bounds checks, and the stores cannot alias them
    let (x_world, qd, qdd) = (&data.x_world[..nb], &qd[..n], &qdd[..n]);
    let (v_body, a_body) = (&data.v[..nb], &data.a[..nb]);
    let (parent, joint, inertia) = (&model.parent[..nb], &model.joint_type[..nb], &model.inertia[..nb]);
    let (s_all, v_all, a_all) = (&mut out.s[..nb], &mut out.v[..nb], &mut out.a[..nb]);
    let (i_c, beta_c, f_ext_c) = (&mut out.i_c[..nb], &mut out.beta_c[..nb], &mut out.f_ext_c[..nb]);
    let f_joint = &mut out.f_joint[..nb];
    for i in 1..nb {
        let (x, p) = (&x_world[i], parent[i]);
        let s = joint[i].world_s(x);
        let (v, a) = if body_motion {
            (x.inv_apply_motion(&v_body[i]), x.inv_apply_motion(&a_body[i]))
        } else {
            let (vp, ap) = if p == 0 { (Motion::ZERO, base_a) } else { (v_all[p], a_all[p]) };
            let s_qd = s * qd[i - 1];
            (vp + s_qd, ap + s * qdd[i - 1] + vp.cross_motion(&s_qd))
        };
        let ic = inertia[i].transform_to_parent(x);
        s_all[i] = s;
        v_all[i] = v;
        a_all[i] = a;
        i_c[i] = ic;
        beta_c[i] = beta(&ic, &v);
        let f = ic.mul_motion(&a) + v.cross_force(&ic.mul_motion(&v));
        f_joint[i] = match f_ext {
            ExternalForces::World(fe) => {
                f_ext_c[i] = fe[i - 1];
                f - fe[i - 1]
            }
            ExternalForces::Body(fe) => f - x.inv_apply_force(&fe[i - 1]),
            ExternalForces::None => f,
        };
    }
    let (f_s_all, b_all, e_all) = (&mut out.f_s[..nb], &mut out.b[..nb], &mut out.e[..nb]);
    let (phi_all, omega_all) = (&mut out.phi[..nb], &mut out.omega[..nb]);
    let (psi_all, gamma_all) = (&mut out.psi[..nb], &mut out.gamma[..nb]);
    // the component rows cut apart, each of length nb (no bounds checks in the loop)
    let mut rest = &mut out.rows[..ROWS * nb];
    let rows: [&mut [Real]; ROWS] = std::array::from_fn(|_| {
        let (row, tail) = std::mem::take(&mut rest).split_at_mut(nb);
        rest = tail;
        row
    });
    for i in (1..nb).rev() {
        let p = parent[i];
        let (s, ic, bc) = (s_all[i], i_c[i], beta_c[i]);
        let (w, alpha) = if p == 0 { (Motion::ZERO, base_a) } else { (v_all[p], a_all[p]) };
        let psi = s.cross_motion(&w);
        // psi x w, psi having no angular part
        let gamma = s.cross_motion(&alpha) - Motion::new(0.0, psi.vy * w.w, -psi.vx * w.w);
        let f = f_joint[i];
        let (f_s, b) = (ic.mul_motion(&s), s.dot(&bc));
        let (e, f_all) = if WORLD {
            let fe = f_ext_c[i];
            if p != 0 {
                f_ext_c[p] += fe;
            }
            (s.cross_force(&fe), f + fe)
        } else {
            (Force::ZERO, f)
        };
        let phi = s.cross_force(&f_all) - mul_linear(&ic, &gamma);
        let omega = bc * s.w - mul_linear(&ic, &psi) * 2.0;
        (psi_all[i], gamma_all[i]) = (psi, gamma);
        // per body for the ancestor walk, or by component for the subtree loops
        if by_subtree {
            let comps = [
                e.n, e.fx, e.fy, f_s.n, f_s.fx, f_s.fy, b, phi.n, phi.fx, phi.fy, omega.n, omega.fx, omega.fy,
            ];
            for k in if WORLD { 0 } else { 3 }..ROWS {
                rows[k][i] = comps[k];
            }
        } else {
            (f_s_all[i], b_all[i], phi_all[i], omega_all[i]) = (f_s, b, phi, omega);
            if WORLD {
                e_all[i] = e;
            }
        }
        if p != 0 {
            i_c[p] += ic;
            beta_c[p] += bc;
            f_joint[p] += f;
        }
    }
}

/// Step 3 of the module documentation into `sink`: each body i with itself and its ancestors j
/// (local slices: the per-body vectors are read without bounds checks); by subtrees in vector
/// lanes when every subtree is numbered consecutively and they are deep; `WORLD` as in
/// [`world_passes`] (without it the `e` terms are zero and not read).
fn entries<const WORLD: bool>(model: &Model, out: &Passes, mut sink: impl Sink, by_subtree: bool) {
    let nb = model.nb;
    // a chain writes every entry; a tree leaves zeros where neither body is above the other
    if !model.is_chain() {
        sink.clear();
    }
    if by_subtree {
        entries_by_subtree::<WORLD>(model, out, sink);
        return;
    }
    let (s, psi, gamma, parent) = (&out.s[..nb], &out.psi[..nb], &out.gamma[..nb], &model.parent[..nb]);
    let (f_s, b, e, phi, omega) =
        (&out.f_s[..nb], &out.b[..nb], &out.e[..nb], &out.phi[..nb], &out.omega[..nb]);
    for i in 1..nb {
        let (f_s, b, phi, omega) = (f_s[i], b[i], phi[i], omega[i]);
        let e = if WORLD { e[i] } else { Force::ZERO };
        let tau_q = |sj: Motion, gj: Motion| {
            if WORLD { -sj.dot(&e) - dot_linear(&gj, &f_s) } else { -dot_linear(&gj, &f_s) }
        };
        let r = i - 1;
        // j = i: the diagonal
        let (sj, pj, gj) = (s[i], psi[i], gamma[i]);
        sink.put(r, r, tau_q(sj, gj), b * sj.w - 2.0 * dot_linear(&pj, &f_s));
        let mut j = parent[i];
        while j != 0 {
            let (sj, pj, gj) = (s[j], psi[j], gamma[j]);
            let c = j - 1;
            // row i, column j (i in the subtree of j), and row j, column i (j above i)
            sink.put(r, c, tau_q(sj, gj), b * sj.w - 2.0 * dot_linear(&pj, &f_s));
            sink.put(c, r, sj.dot(&phi), sj.dot(&omega));
            j = parent[j];
        }
    }
}

/// [`entries`] for a tree whose every subtree `j..end` is numbered consecutively: per body j,
/// column j's entries of its subtree's rows (`i >= j`) and row j's entries of its proper
/// descendants' columns, four bodies at a time in vector lanes.
fn entries_by_subtree<const WORLD: bool>(model: &Model, out: &Passes, mut sink: impl Sink) {
    let nb = model.nb;
    let (s, psi, gamma) = (&out.s[..nb], &out.psi[..nb], &out.gamma[..nb]);
    let row = |k: usize| &out.rows[k * nb..(k + 1) * nb];
    let (e, f_s, b, phi, omega) = (
        [row(0), row(1), row(2)],
        [row(3), row(4), row(5)],
        row(6),
        [row(7), row(8), row(9)],
        [row(10), row(11), row(12)],
    );
    let dot1 = |m: Motion, a: &[&[Real]; 3], k: usize| fma(m.vy, a[2][k], fma(m.vx, a[1][k], m.w * a[0][k]));
    let dot_lin1 = |m: Motion, a: &[&[Real]; 3], k: usize| fma(m.vy, a[2][k], m.vx * a[1][k]);
    let splat3 = |m: Motion| [f64x4::splat(m.w), f64x4::splat(m.vx), f64x4::splat(m.vy)];
    // a component's bodies from..end in fours, cut to `quads` (every bound then known)
    fn fours(a: &[Real], from: usize, end: usize, quads: usize) -> &[[Real; 4]] {
        &a[from..end].as_chunks::<4>().0[..quads]
    }
    for j in 1..nb {
        let (c, end) = (j - 1, model.topology.subtree_end[j]);
        let (sj, pj, gj) = (s[j], psi[j], gamma[j]);
        // psi_j and gamma_j have no angular part
        let ([sw, sx, sy], [_, px, py], [_, gx, gy]) = (splat3(sj), splat3(pj), splat3(gj));
        // i in the subtree of j: row i, column j
        let quads = (end - j) / 4;
        let [e0, e1, e2] = e.map(|a| fours(a, j, end, quads));
        let [_, f1, f2] = f_s.map(|a| fours(a, j, end, quads));
        let b4 = fours(b, j, end, quads);
        for k in 0..quads {
            let v = f64x4::from;
            let (f1, f2) = (v(f1[k]), v(f2[k]));
            let q = if WORLD {
                let se = sy.mul_add(v(e2[k]), sx.mul_add(v(e1[k]), sw * v(e0[k])));
                -gy.mul_add(f2, gx.mul_add(f1, se))
            } else {
                -gy.mul_add(f2, gx * f1)
            };
            let pf = py.mul_add(f2, px * f1);
            let qd = sw.mul_add(v(b4[k]), f64x4::splat(-2.0) * pf);
            sink.put_column4(j - 1 + 4 * k, c, q, qd);
        }
        for i in j + 4 * quads..end {
            let q = if WORLD { -(dot1(sj, &e, i) + dot_lin1(gj, &f_s, i)) } else { -dot_lin1(gj, &f_s, i) };
            sink.put(i - 1, c, q, fma(sj.w, b[i], -2.0 * dot_lin1(pj, &f_s, i)));
        }
        // j a proper ancestor of i: row j, column i
        let quads = (end - j - 1) / 4;
        let [h0, h1, h2] = phi.map(|a| fours(a, j + 1, end, quads));
        let [o0, o1, o2] = omega.map(|a| fours(a, j + 1, end, quads));
        for k in 0..quads {
            let v = f64x4::from;
            let q = sy.mul_add(v(h2[k]), sx.mul_add(v(h1[k]), sw * v(h0[k])));
            let qd = sy.mul_add(v(o2[k]), sx.mul_add(v(o1[k]), sw * v(o0[k])));
            sink.put_row4(c, j + 4 * k, q, qd);
        }
        for i in j + 1 + 4 * quads..end {
            sink.put(c, i - 1, dot1(sj, &phi, i), dot1(sj, &omega, i));
        }
    }
}

/// The workspace and results of [`aba_derivatives`]: `d qdd / d q`, `d qdd / d qd` and
/// `d qdd / d tau = H^-1`, each `nv x nv`.
#[derive(Clone, Debug)]
pub struct AbaDerivatives {
    passes: Passes,
    /// `[d qdd / d q, d qdd / d qd]`, `nv x 2 nv`.
    dqdd: DMatrix<Real>,
    qdd: Vec<Real>,
    /// The 3n solves' right-hand sides and results: per joint variable k, `width` vectors of
    /// four lanes holding row k of `[-d tau / d q, -d tau / d qd, I]` before the solves and of
    /// `[d qdd / d q, d qdd / d qd, H^-1]` after them, padded with zeros.
    rows: Vec<f64x4>,
    /// Per body of a tree, nine vectors (three groups of lanes, three components): the
    /// articulated forces of the solves' inward pass, then the accelerations of their outward
    /// pass, where they pass between bodies through memory (unused in a chain; sized for any
    /// tree of the model's size, so that the workspace depends only on the sizes it checks).
    work: Vec<f64x4>,
    /// Per body, its data for [`articulated_solve`].
    lanes: Vec<Lanes>,
    /// Per body of a tree, how its articulated forces and accelerations pass ([`tree_flags`]),
    /// formed from the model of each call (O(nb), a few instructions per body).
    tree_flags: Vec<u8>,
    /// Vectors per row: the 3n columns in lanes of 4, rounded up.
    width: usize,
}

impl AbaDerivatives {
    /// The buffers for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.nv();
        let width = (3 * n).div_ceil(4);
        AbaDerivatives {
            passes: Passes::new(model),
            dqdd: DMatrix::zeros(n, 2 * n),
            qdd: vec![0.0; n],
            rows: vec![f64x4::ZERO; n * width],
            work: vec![f64x4::ZERO; 9 * model.nb],
            lanes: vec![Lanes::ZERO; model.nb],
            tree_flags: vec![0; model.nb],
            width,
        }
    }

    /// `d qdd / d q` of the last [`aba_derivatives`].
    pub fn dqdd_dq(&self) -> DMatrixView<'_, Real> {
        self.dqdd.columns(0, self.qdd.len())
    }

    /// `d qdd / d qd` of the last [`aba_derivatives`].
    pub fn dqdd_dqd(&self) -> DMatrixView<'_, Real> {
        self.dqdd.columns(self.qdd.len(), self.qdd.len())
    }

    /// `d qdd / d tau = H^-1` of the last [`aba_derivatives`]: its rows as they were solved
    /// (row k in joint k's row of the solves) read as columns, H^-1 being symmetric.
    pub fn dqdd_dtau(&self) -> DMatrixView<'_, Real> {
        let n = self.qdd.len();
        let flat: &[Real] = bytemuck::cast_slice(&self.rows);
        DMatrixView::from_slice_with_strides_generic(&flat[2 * n..], Dyn(n), Dyn(n), U1, Dyn(4 * self.width))
    }

    /// The accelerations the derivatives were taken at.
    pub fn qdd(&self) -> &[Real] {
        &self.qdd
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
    if out.qdd.len() != n || out.passes.s.len() != model.nb {
        return Err(crate::Error::SizeMismatch {
            what: "AbaDerivatives (made for another model)",
            expected: n,
            got: out.qdd.len(),
        });
    }
    // a short chain below 8 joints (where `ltdl` factors and solves on fixed-size arrays): the
    // forward dynamics by its fixed-size kernel, which keeps its factor of H for the solves,
    // cheaper than the passes there (docs/benchmarks.md, "Measured choices"); otherwise, or
    // when the kernel declines the input, the ABA's passes, whose articulated inertias the
    // solves reuse (and whose checks report a bad input)
    let factored = short_chain_applies(model)
        && n < 8
        && short_chain_fd(model, data, q, qd, tau, f_ext, true).transpose()?.is_some();
    if !factored {
        aba_articulated(model, data, q, qd, tau, f_ext)?;
    }
    out.qdd.copy_from_slice(data.qdd.as_slice());
    check_vec("qdd", &out.qdd, n)?;
    // the right-hand sides `[-d tau / d q, -d tau / d qd, I]` straight into the rows, at the
    // forward dynamics' poses and accelerations (after the passes at their velocities and
    // accelerations; the short-chain kernel leaves none, and they are formed from the rates)
    let w = out.width;
    let stride = 4 * w;
    let flat: &mut [Real] = bytemuck::cast_slice_mut(&mut out.rows[..n * w]);
    let sink = Rows { flat: &mut *flat, stride, n };
    derivatives_unchecked(model, data, &mut out.passes, sink, None, !factored, qd, &out.qdd, f_ext);
    for (k, row) in flat.chunks_exact_mut(stride).enumerate() {
        let eye = &mut row[2 * n..3 * n];
        eye.fill(0.0);
        eye[k] = 1.0;
    }
    // the groups of columns that the solves wrote into `[d qdd / d q, d qdd / d qd]` themselves
    let mut done = 0;
    if factored {
        // the 3n columns solved with the kernel's factor of H, four at a time in lanes
        let mut b = [f64x4::ZERO; 7];
        for v in 0..w {
            for (k, bk) in b.iter_mut().enumerate().take(n) {
                *bk = out.rows[k * w + v];
            }
            solve_chain_lanes(data.l.as_slice(), n, &mut b);
            for (k, bk) in b.iter().enumerate().take(n) {
                out.rows[k * w + v] = *bk;
            }
        }
    } else {
        // chain or tree decided once here: a chain's solves keep each group's forces and
        // accelerations in registers, a tree's pass some of them through the work rows
        let (s, rows, lanes) = (&out.passes.s, &mut out.rows, &mut out.lanes);
        let dst = &mut out.dqdd.as_mut_slice()[..2 * n * n];
        let chain = model.is_chain();
        if !chain {
            tree_flags(model, &mut out.tree_flags);
        }
        let tree = Tree { flags: &out.tree_flags, parent: &model.parent, work: &mut out.work };
        done = if chain {
            articulated_solve::<false>(model, data, s, w, rows, lanes, dst, tree)
        } else {
            articulated_solve::<true>(model, data, s, w, rows, lanes, dst, tree)
        };
    }
    // the rest of the first 2n columns transposed back into `[d qdd / d q, d qdd / d qd]`
    transpose_back(&out.rows[..n * w], w, n, &mut out.dqdd.as_mut_slice()[4 * done * n..2 * n * n], done);
    Ok(())
}

/// The groups of lanes `from..` of the first 2n columns in the solved rows `rows` (`w` vectors
/// each) transposed back into `dst`, their columns of `[d qdd / d q, d qdd / d qd]`
/// (column-major, n rows), four columns and four rows at a time (each group of lanes is four
/// consecutive columns there).
fn transpose_back(rows: &[f64x4], w: usize, n: usize, dst: &mut [Real], from: usize) {
    let quads = n / 4;
    for (v, cols) in (from..).zip(dst.chunks_mut(4 * n)) {
        if cols.len() < 4 * n {
            // a last group of two columns (2n not a multiple of four)
            let (c0, c1) = cols.split_at_mut(n);
            for ((row, x0), x1) in rows.chunks_exact(w).zip(c0).zip(c1) {
                let x = row[v].as_array();
                (*x0, *x1) = (x[0], x[1]);
            }
            continue;
        }
        let (c0, rest) = cols.split_at_mut(n);
        let (c1, rest) = rest.split_at_mut(n);
        let (c2, c3) = rest.split_at_mut(n);
        let [c0, c1, c2, c3] = [c0, c1, c2, c3].map(|c| &mut c.as_chunks_mut::<4>().0[..quads]);
        for (kq, block) in rows.chunks_exact(4 * w).take(quads).enumerate() {
            let t = f64x4::transpose([block[v], block[w + v], block[2 * w + v], block[3 * w + v]]);
            (c0[kq], c1[kq], c2[kq], c3[kq]) =
                (t[0].to_array(), t[1].to_array(), t[2].to_array(), t[3].to_array());
        }
        for k in 4 * quads..n {
            let x = rows[k * w + v].as_array();
            (cols[k], cols[n + k], cols[2 * n + k], cols[3 * n + k]) = (x[0], x[1], x[2], x[3]);
        }
    }
}

/// `B <- H^-1 B` for the rows `b` (row k: joint variable k's entries of every right-hand side,
/// `width` vectors of four lanes) by the ABA's inward and outward passes with no velocity,
/// gravity or external force, on the articulated inertias (`U_i`, `1 / D_i`) that the last ABA
/// left in `data`, all in world coordinates (`s_world`: the joint axes there), where a force or
/// an acceleration passes between bodies unchanged: `k_i = (b_i - S_i^T p_i) / D_i`,
/// `p_p += p_i + U_i k_i`; then `x_i = k_i - (U_i / D_i)^T a_p`, `a_i = a_p + S_i x_i`. O(n) per
/// right-hand side. Three groups of lanes at a time run over all bodies, with their `p` and `a`
/// in registers from a body to the next one numbered (a chain's every step; `TREE` passes the
/// rest through `tree`'s memory), and each body's row holds `k_i` between the passes.
///
/// The right-hand sides are those of [`aba_derivatives`]: the last n columns, the identity's,
/// have a zero `p_i` and `k_i` at every body numbered above the column's own (a parent's number
/// is below its child's), so in a chain their groups start the inward pass at the highest body
/// with a nonzero entry. `lanes` receives each body's joint data, splat into lanes once. The
/// blocks of groups that hold only columns of the first 2n write their results straight into
/// `dst` (`[d qdd / d q, d qdd / d qd]`, column-major) instead of the rows; returns how many
/// groups these are.
fn articulated_solve<const TREE: bool>(
    model: &Model,
    data: &Data,
    s_world: &[Motion],
    width: usize,
    b: &mut [f64x4],
    lanes: &mut [Lanes],
    dst: &mut [Real],
    mut tree: Tree,
) -> usize {
    let (nb, w) = (model.nb, width);
    let n = nb - 1;
    let (x_world, u_vec, d_inv, s_world) =
        (&data.x_world[..nb], &data.u_vec[..nb], &data.d_inv[..nb], &s_world[..nb]);
    let (b, lanes) = (&mut b[..n * w], &mut lanes[..nb]);
    for i in 1..nb {
        let u = x_world[i].inv_apply_force(&u_vec[i]);
        lanes[i] = Lanes::of(&s_world[i], &u, d_inv[i]);
    }
    // the highest body with a nonzero entry in the groups from v on (identity columns only
    // from `dense` on: column 2n + k is zero below row k)
    let dense = (2 * n).div_ceil(4);
    let top = |v: usize, last: usize| if v < dense { n } else { (4 * last + 4 - 2 * n).min(n) };
    // a tree's inward pass runs over every body (a branch point's first writer assigns)
    let top = |v: usize, last: usize| if TREE { n } else { top(v, last) };
    let t = &mut tree;
    let mut v = 0;
    while v + 3 <= n / 2 {
        let cols = &mut dst[4 * v * n..][..12 * n];
        if TREE {
            tree_groups::<3, true>(lanes, b, w, v, cols, t);
        } else {
            chain_groups::<3, true>(lanes, b, w, v, n, cols);
        }
        v += 3;
    }
    let done = v;
    while v + 3 <= w {
        if TREE {
            tree_groups::<3, false>(lanes, b, w, v, &mut [], t);
        } else {
            chain_groups::<3, false>(lanes, b, w, v, top(v, v + 2), &mut []);
        }
        v += 3;
    }
    match (w - v, TREE) {
        (2, false) => chain_groups::<2, false>(lanes, b, w, v, top(v, v + 1), &mut []),
        (1, false) => chain_groups::<1, false>(lanes, b, w, v, top(v, v), &mut []),
        (2, true) => tree_groups::<2, false>(lanes, b, w, v, &mut [], t),
        (1, true) => tree_groups::<1, false>(lanes, b, w, v, &mut [], t),
        _ => {}
    }
    done
}

/// A tree's topology for [`tree_groups`] (unused in a chain): the flags of [`tree_flags`], the
/// parents, and per body nine vectors (three groups of `p` or `a`) for what passes between
/// bodies through memory.
struct Tree<'a> {
    flags: &'a [u8],
    parent: &'a [usize],
    work: &'a mut [f64x4],
}

/// [`tree_flags`]: the parent is the body numbered just below (the forces and accelerations
/// pass in registers).
const FROM_PREV: u8 = 1;
/// The body's articulated force goes to its parent through memory (the parent is not the body
/// numbered just below, nor the base).
const TO_MEM: u8 = 2;
/// The highest-numbered of the parent's children that go through memory (it assigns).
const FIRST: u8 = 4;
/// A child goes through memory: the body reads its `p` there, and stores its `a` there.
const MEM_IN: u8 = 8;
/// The body numbered just above is a child (its force comes in registers).
const REG_IN: u8 = 16;

/// Per body (slot 0 unused), how [`tree_groups`] passes its forces and accelerations, into
/// `flags` (`nb` entries).
fn tree_flags(model: &Model, flags: &mut [u8]) {
    let (nb, parent) = (model.nb, model.parents());
    let flags = &mut flags[..nb];
    flags.fill(0);
    for i in (1..nb).rev() {
        let p = parent[i];
        if p + 1 == i {
            flags[i] |= FROM_PREV;
            flags[p] |= REG_IN;
        } else if p != 0 {
            if flags[p] & MEM_IN == 0 {
                flags[i] |= FIRST;
            }
            flags[i] |= TO_MEM;
            flags[p] |= MEM_IN;
        }
    }
}

/// [`chain_groups`] on a tree: a body's `p` comes in registers from the body numbered just
/// above when that is its child, and through its memory slot from its other children (the
/// highest-numbered assigns); its `a` goes on in registers to the body numbered just above, and
/// through its memory slot to its other children.
fn tree_groups<const G: usize, const OUT: bool>(
    lanes: &[Lanes],
    b: &mut [f64x4],
    w: usize,
    v: usize,
    cols: &mut [Real],
    tree: &mut Tree,
) {
    let nb = lanes.len();
    let (flags, parent, work) = (&tree.flags[..nb], &tree.parent[..nb], &mut tree.work[..9 * nb]);
    let zero = [[f64x4::ZERO; 3]; G];
    let mut regs = zero;
    for i in (1..nb).rev() {
        let (l, fl) = (&lanes[i], flags[i]);
        let mut p = if fl & REG_IN != 0 { regs } else { zero };
        if fl & MEM_IN != 0 {
            let m = &work[9 * i..][..9];
            for (g, pg) in p.iter_mut().enumerate() {
                for (c, x) in pg.iter_mut().enumerate() {
                    *x += m[3 * g + c];
                }
            }
        }
        let bi = &mut b[(i - 1) * w + v..][..G];
        inward_step(l, bi, &mut p);
        if fl & TO_MEM != 0 {
            let m = &mut work[9 * parent[i]..][..9];
            for (g, pg) in p.iter().enumerate() {
                for (c, x) in pg.iter().enumerate() {
                    m[3 * g + c] = if fl & FIRST != 0 { *x } else { m[3 * g + c] + *x };
                }
            }
        }
        regs = p;
    }
    let mut cols = split_columns::<G>(cols, if OUT { nb - 1 } else { 0 });
    let mut a = zero;
    for i in 1..nb {
        let (l, fl) = (&lanes[i], flags[i]);
        if fl & FROM_PREV == 0 {
            a = zero;
            if parent[i] != 0 {
                let m = &work[9 * parent[i]..][..9];
                for (g, ag) in a.iter_mut().enumerate() {
                    for (c, x) in ag.iter_mut().enumerate() {
                        *x = m[3 * g + c];
                    }
                }
            }
        }
        let bi = &mut b[(i - 1) * w + v..][..G];
        outward_step::<G, OUT>(l, bi, &mut a, &mut cols, i - 1);
        if fl & MEM_IN != 0 {
            let m = &mut work[9 * i..][..9];
            for (g, ag) in a.iter().enumerate() {
                for (c, x) in ag.iter().enumerate() {
                    m[3 * g + c] = *x;
                }
            }
        }
    }
}

/// [`articulated_solve`] on the groups `v..v + G` of every row, whose entries are zero above body
/// `top`: inward `k_i = (b_i - S_i^T p_i) / D_i`, `p_{i-1} = p_i + U_i k_i`, then outward
/// `x_i = k_i - (U_i / D_i)^T a_{i-1}`, `a_i = a_{i-1} + S_i x_i`; with `OUT` the `x_i` go into
/// `cols` (the groups' 4 G columns of n entries, consecutive) instead of the rows.
fn chain_groups<const G: usize, const OUT: bool>(
    lanes: &[Lanes],
    b: &mut [f64x4],
    w: usize,
    v: usize,
    top: usize,
    cols: &mut [Real],
) {
    let lanes_in = &lanes[..=top];
    let mut p = [[f64x4::ZERO; 3]; G];
    for i in (1..=top).rev() {
        let l = &lanes_in[i];
        let bi = &mut b[(i - 1) * w + v..][..G];
        inward_step(l, bi, &mut p);
    }
    let mut cols = split_columns::<G>(cols, if OUT { lanes.len() - 1 } else { 0 });
    let mut a = [[f64x4::ZERO; 3]; G];
    for (i, l) in lanes.iter().enumerate().skip(1) {
        let bi = &mut b[(i - 1) * w + v..][..G];
        outward_step::<G, OUT>(l, bi, &mut a, &mut cols, i - 1);
    }
}

/// The inward step of [`chain_groups`] and [`tree_groups`] at one body over its G groups `bi`:
/// `k = (b - S^T p) / D` into `bi`, and `p += U k`.
#[inline(always)]
fn inward_step<const G: usize>(l: &Lanes, bi: &mut [f64x4], p: &mut [[f64x4; 3]; G]) {
    for (bg, [pn, px, py]) in bi.iter_mut().zip(p) {
        let k = l.sd[2].mul_neg_add(*py, l.sd[1].mul_neg_add(*px, l.sd[0].mul_neg_add(*pn, *bg * l.d_inv)));
        *bg = k;
        (*pn, *px, *py) = (l.u[0].mul_add(k, *pn), l.u[1].mul_add(k, *px), l.u[2].mul_add(k, *py));
    }
}

/// The outward step of [`chain_groups`] and [`tree_groups`] at the body of joint `r`:
/// `x = k - (U / D)^T a` into `bi` (with `OUT` into row r of the columns `cols` instead), and
/// `a += S x`.
#[inline(always)]
fn outward_step<const G: usize, const OUT: bool>(
    l: &Lanes,
    bi: &mut [f64x4],
    a: &mut [[f64x4; 3]; G],
    cols: &mut [[&mut [Real]; 4]; G],
    r: usize,
) {
    for ((bg, [an, ax, ay]), cg) in bi.iter_mut().zip(a).zip(cols) {
        let x = l.ud[2].mul_neg_add(*ay, l.ud[1].mul_neg_add(*ax, l.ud[0].mul_neg_add(*an, *bg)));
        if OUT {
            let x = x.as_array();
            (cg[0][r], cg[1][r], cg[2][r], cg[3][r]) = (x[0], x[1], x[2], x[3]);
        } else {
            *bg = x;
        }
        (*an, *ax, *ay) = (l.s[0].mul_add(x, *an), l.s[1].mul_add(x, *ax), l.s[2].mul_add(x, *ay));
    }
}

/// The 4 G consecutive columns of `n` entries in `cols` cut apart (the outward steps' stores
/// then carry no bounds checks); `n = 0` when they are not written.
#[inline(always)]
fn split_columns<const G: usize>(cols: &mut [Real], n: usize) -> [[&mut [Real]; 4]; G] {
    let mut rest = cols;
    std::array::from_fn(|_| {
        std::array::from_fn(|_| {
            let (col, tail) = std::mem::take(&mut rest).split_at_mut(n);
            rest = tail;
            col
        })
    })
}

/// One body's data for [`articulated_solve`] in world coordinates, each in all four lanes: `S`,
/// `S / D`, `U`, `U / D` and `1 / D`.
#[derive(Clone, Copy, Debug)]
struct Lanes {
    s: [f64x4; 3],
    sd: [f64x4; 3],
    u: [f64x4; 3],
    ud: [f64x4; 3],
    d_inv: f64x4,
}

impl Lanes {
    const ZERO: Lanes = Lanes {
        s: [f64x4::ZERO; 3],
        sd: [f64x4::ZERO; 3],
        u: [f64x4::ZERO; 3],
        ud: [f64x4::ZERO; 3],
        d_inv: f64x4::ZERO,
    };

    #[inline(always)]
    fn of(s: &Motion, u: &Force, d_inv: Real) -> Self {
        let splat = f64x4::splat;
        Lanes {
            s: [splat(s.w), splat(s.vx), splat(s.vy)],
            sd: [splat(s.w * d_inv), splat(s.vx * d_inv), splat(s.vy * d_inv)],
            u: [splat(u.n), splat(u.fx), splat(u.fy)],
            ud: [splat(u.n * d_inv), splat(u.fx * d_inv), splat(u.fy * d_inv)],
            d_inv: splat(d_inv),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builder::{JointSpec, ModelBuilder};
    use crate::spatial::Inertia;
    use crate::{aba, crba, models, rnea};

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

    /// A deep tree numbered depth-first (every subtree consecutive: the entries by subtrees):
    /// a chain of 10 with a branch of 3 on its fifth body, every joint kind.
    fn deep_tree() -> Model {
        let mut b = ModelBuilder::new();
        for i in 0..13 {
            let x = i as Real;
            let parent = match i {
                0 => "world".to_string(),
                10 => "b5".to_string(),
                _ => format!("b{i}"),
            };
            let joint = match i % 4 {
                1 => JointSpec::prismatic(&format!("j{i}"), [(0.7 * x).cos(), (0.7 * x).sin()]),
                3 => JointSpec::revolute_cw(&format!("j{i}")),
                _ => JointSpec::revolute(&format!("j{i}")),
            };
            let inertia = Inertia::new(0.6 + 0.2 * x.sin().abs(), [0.05 * x, 0.02], 0.02 + 0.005 * x);
            b.add_body(
                &format!("b{}", i + 1),
                &parent,
                joint.at_pose(0.25, 0.05 * x.cos(), 0.2 * x),
                inertia,
            )
            .expect("valid");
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
    /// both near 1e-9 of the scale) on a short and a long chain, the biped, the triple pendulum,
    /// a tree of every joint kind in a numbering that is not depth-first and a deep one numbered
    /// depth-first (the entries by ancestors and by subtrees), with no, world and body
    /// external forces: to 1e-7 of each matrix's largest entry.
    #[test]
    fn matches_central_differences() {
        let tree = mixed_tree();
        let models = [
            models::revolute_chain(7),
            models::revolute_chain(14),
            models::sagittal_biped(),
            models::triple_pendulum(),
            tree,
            deep_tree(),
        ];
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
        let models = [
            models::revolute_chain(5),
            models::revolute_chain(12),
            models::sagittal_biped(),
            mixed_tree(),
            deep_tree(),
        ];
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
                for (which, got) in [
                    (0, out.dqdd_dq().clone_owned()),
                    (1, out.dqdd_dqd().clone_owned()),
                    (2, out.dqdd_dtau().clone_owned()),
                ] {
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

    /// The solves clear nothing between calls (a body's first child overwrites its articulated
    /// forces): a workspace used at another state first gives exactly what a fresh one gives.
    #[test]
    fn aba_derivatives_do_not_depend_on_the_previous_call() {
        for model in [models::revolute_chain(9), models::sagittal_biped(), mixed_tree(), deep_tree()] {
            let n = model.nv();
            let state = |s: Real| -> Vec<Real> { (0..n).map(|k| (s * (k as Real + 1.0)).sin()).collect() };
            let (q, qd, tau) = (state(0.8), state(1.3), state(2.1));
            let (mut data, mut used) = (Data::new(&model), AbaDerivatives::new(&model));
            let (q0, qd0, tau0) = (state(3.7), state(-2.9), state(5.3));
            aba_derivatives(&model, &mut data, &mut used, &q0, &qd0, &tau0, ExternalForces::None)
                .expect("first");
            aba_derivatives(&model, &mut data, &mut used, &q, &qd, &tau, ExternalForces::None)
                .expect("second");
            let (mut fresh_data, mut fresh) = (Data::new(&model), AbaDerivatives::new(&model));
            aba_derivatives(&model, &mut fresh_data, &mut fresh, &q, &qd, &tau, ExternalForces::None)
                .expect("fresh");
            assert_eq!(used.dqdd_dq(), fresh.dqdd_dq(), "n {n}");
            assert_eq!(used.dqdd_dqd(), fresh.dqdd_dqd(), "n {n}");
            assert_eq!(used.dqdd_dtau(), fresh.dqdd_dtau(), "n {n}");
            assert!(fresh.dqdd_dq().amax() > 0.0 && fresh.dqdd_dtau().amax() > 0.0);
        }
    }

    /// A workspace depends only on the sizes it checks: one made for a chain, a tree or another
    /// tree of 13 joints gives the same results bit for bit as a fresh one (a chain's workspace
    /// once had no room for a tree's work rows, and a tree's kept its own topology).
    #[test]
    fn aba_derivatives_take_a_workspace_of_another_model_of_the_size() {
        let models = [models::revolute_chain(13), models::sagittal_biped(), deep_tree()];
        for made_for in &models {
            for model in &models {
                let n = model.nv();
                assert_eq!((n, made_for.nv(), made_for.nb), (13, 13, model.nb));
                let state =
                    |s: Real| -> Vec<Real> { (0..n).map(|k| (s * (k as Real + 1.0)).sin()).collect() };
                let (q, qd, tau) = (state(0.8), state(1.3), state(2.1));
                let (mut data, mut other) = (Data::new(model), AbaDerivatives::new(made_for));
                aba_derivatives(model, &mut data, &mut other, &q, &qd, &tau, ExternalForces::None)
                    .expect("a workspace of the same sizes");
                let mut fresh = AbaDerivatives::new(model);
                aba_derivatives(model, &mut data, &mut fresh, &q, &qd, &tau, ExternalForces::None)
                    .expect("fresh");
                assert_eq!(other.dqdd_dq(), fresh.dqdd_dq());
                assert_eq!(other.dqdd_dqd(), fresh.dqdd_dqd());
                assert_eq!(other.dqdd_dtau(), fresh.dqdd_dtau());
            }
        }
    }

    /// A short chain's input that its kernel declines goes by the ABA's passes: a non-finite
    /// entry gets the checks' typed error, and a summed angle out of the sine kernel's range
    /// still gives `d qdd / d tau` with `H d qdd / d tau = I` (1e-10) and the derivatives of the
    /// same state shifted by whole turns into range (1e-6 of their scale).
    #[test]
    fn aba_derivatives_of_a_declined_input() {
        use crate::error::{Error, Location};
        let model = models::revolute_chain(3);
        let (mut data, mut out) = (Data::new(&model), AbaDerivatives::new(&model));
        let (qd, tau) = ([0.3, -0.2, 0.5], [0.1, 0.4, -0.3]);
        let bad = [0.2, Real::NAN, 0.1];
        let e =
            aba_derivatives(&model, &mut data, &mut out, &[0.1, 0.2, 0.3], &bad, &tau, ExternalForces::None)
                .unwrap_err();
        assert_eq!(e, Error::NonFinite { what: "qd", at: Location::Index(1) });
        let turns = 2.0 * std::f64::consts::PI * 20_000.0;
        let (far, near) = ([0.4 + turns, -0.7, 1.1], [0.4, -0.7, 1.1]);
        aba_derivatives(&model, &mut data, &mut out, &far, &qd, &tau, ExternalForces::None).unwrap();
        let h = crba(&model, &mut Data::new(&model), &far).unwrap().clone();
        let eye = &h * out.dqdd_dtau();
        assert!((eye - DMatrix::<Real>::identity(3, 3)).amax() < 1e-10);
        let (mut near_data, mut near_out) = (Data::new(&model), AbaDerivatives::new(&model));
        aba_derivatives(&model, &mut near_data, &mut near_out, &near, &qd, &tau, ExternalForces::None)
            .unwrap();
        for (got, want) in [(out.dqdd_dq(), near_out.dqdd_dq()), (out.dqdd_dqd(), near_out.dqdd_dqd())] {
            let scale = want.amax().max(1.0);
            assert!((got - want).amax() < 1e-6 * scale, "{got} vs {want}");
        }
    }
}
