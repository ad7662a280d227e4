//! Partial derivatives of the constrained forward dynamics of a looped mechanism: of the
//! independent accelerations `ydd(y, yd, tau)` and of the constraint forces `lambda(y, yd, tau)`
//! at a consistent state (RBDA chapter 8 differentiated; the tree's part is
//! [`rnea_derivatives`]).
//!
//! The dynamics solve the KKT system `H qdd + C = tau + K^T lambda`, `a_rel = 0` with the
//! constraint acceleration `a_rel(q, qd, qdd) = K qdd + Kdot qd` (the second time derivative of
//! `phi`). Differentiating along a change `(dq, dqd, dtau)`:
//!
//! ```text
//! [H  -K^T] [dqdd   ]   [dtau - (R_q - Q_lambda) dq - R_qd dqd]
//! [K    0 ] [dlambda] = [-(A_q dq + A_qd dqd)                 ]
//! ```
//!
//! with `R_q`, `R_qd` the inverse dynamics' derivatives at the current `qdd`,
//! `Q_lambda = sum_r lambda_r d^2 phi_r / dq^2` (the derivative of `K^T lambda`, symmetric),
//! `A_q = d a_rel / d q = Hess(phi)[qdd, .] + d^3 phi[qd, qd, .]` and
//! `A_qd = d a_rel / d qd = 2 Kdot`. On the manifold `q = q(y)`, `qd = G yd`: for `y_m`,
//! `dq = G_m` and `dqd = xi_m` with `K xi_m = -Kdot G_m` and `xi_m` zero on y (yd is held); for
//! `yd_m`, `dq = 0`, `dqd = G_m`; for `tau_i`, `dtau = e_i`. Each system is solved with the
//! factors the projection left: `dqdd = G x + Z r2` (`Z r2` the dependent coordinates'
//! `K_z^-1 r2`, zero on y), `(G^T H G) x = G^T (r1 - H Z r2)`, `K_z^T dlambda = (H dqdd - r1)_z`,
//! and `dydd = x` (y is a subset of q).
//!
//! The constraint terms are closed forms. For a body-fixed point `p` of body X with world joint
//! axes `S_j` (angular part `w_j`: +-1 revolute, 0 prismatic) and Jacobian columns
//! `c_j = linear_at(S_j, p)` on X's path, a change of `q_k` moves the subtree of k rigidly, so
//!
//! ```text
//! d^2 p / dq_j dq_k         = w_a z x c_b                 (a the joint nearer the root, b the other)
//! d^3 p / dq_j dq_k dq_l    = -w_a w_b c_c                (a, b, c: the three from the root out)
//! ```
//!
//! which gives, in O(depth) per point with sums along the path,
//! `Hess[u, e_k] = w_k z x V_u(>= k) + W_u(< k) z x c_k` (`V_u` the velocity of p from the joints
//! at or below k, `W_u` the angular rate of the joints above k) and
//! `d^3 p[qd, qd, e_k] = -(w_k sum_{e >= k} beta_e c_e + c_k sum_{e < k} beta_e w_e)` with
//! `beta_e = qd_e (W(<= e) + W(< e))`. Angles are linear in q (no second derivatives);
//! couplings are linear; a prismatic loop joint's normal row `n . d` adds the terms of its
//! normal `n` turning with body A (`dn = -w_A u`).
//!
//! 1. forward dynamics by projection (`qdd`, `lambda`, G, the factors of `K_z` and `G^T H G`);
//! 2. `R_q`, `R_qd` at `qdd` ([`rnea_derivatives`]);
//! 3. per loop joint: the point terms of both frames' origins; `Kdot`, `A_q` rows, `Q_lambda`;
//! 4. `2 dof + n` right-hand sides, each solved as above.
//!
//! Cost: O(n d) for step 2, O(m d + l d^2) for step 3 (l loop joints, d the depth),
//! O((2 dof + n) (n^2 + m^2)) for step 4. Allocation-free after [`LoopDerivatives::new`]
//! (unless the number of degrees of freedom changes, as in the projection).

use super::LoopData;
use super::dense::{chol_solve, lu_solve, lu_solve_transpose};
use super::dynamics::forward_dynamics;
use crate::algorithms::derivatives::{RneaDerivatives, rnea_derivatives};
use crate::algorithms::rnea::ExternalForces;
use crate::error::{Error, Result};
use crate::model::{LoopJointType, Model};
use crate::spatial::{Motion, Real, cross2};
use nalgebra::DMatrix;

/// The workspace and results of [`forward_dynamics_derivatives`], allocated once per model.
#[derive(Clone, Debug)]
pub struct LoopDerivatives {
    /// Largest `max |phi(q)|` (and `max |K qd| / (1 + max |qd|)`) accepted as a consistent state.
    pub tolerance: Real,
    rnea: RneaDerivatives,
    kdot: DMatrix<Real>,
    a_q: DMatrix<Real>,
    q_lambda: DMatrix<Real>,
    dqd_dy: DMatrix<Real>,
    dqdd_dy: DMatrix<Real>,
    dqdd_dyd: DMatrix<Real>,
    dqdd_dtau: DMatrix<Real>,
    dydd_dy: DMatrix<Real>,
    dydd_dyd: DMatrix<Real>,
    dydd_dtau: DMatrix<Real>,
    dlambda_dy: DMatrix<Real>,
    dlambda_dyd: DMatrix<Real>,
    dlambda_dtau: DMatrix<Real>,
    /// Per q index: the point terms of one loop joint (B's minus A's).
    rows: Vec<PointRow>,
    /// The right-hand sides (n, m), `Z r2`, a column of G, `xi`, the solution (n each), the
    /// multipliers (m) and a column of scratch.
    r1: Vec<Real>,
    r2: Vec<Real>,
    zr2: Vec<Real>,
    gcol: Vec<Real>,
    xi: Vec<Real>,
    x: Vec<Real>,
    dlam: Vec<Real>,
    col: Vec<Real>,
}

/// The derivatives of one body-fixed point's world position, per q index k (world axes).
#[derive(Clone, Copy, Debug, Default)]
struct PointRow {
    /// `d p / d q_k`.
    c: [Real; 2],
    /// `d^2 p [qd, e_k]`.
    d2_qd: [Real; 2],
    /// `d^2 p [qdd, e_k]`.
    d2_qdd: [Real; 2],
    /// `d^3 p [qd, qd, e_k]`.
    d3: [Real; 2],
}

impl LoopDerivatives {
    /// The buffers for `model` (its degrees of freedom taken as `nv - constraint rows`).
    pub fn new(model: &Model) -> Self {
        let (n, m) = (model.nv(), model.constraint_rows());
        let dof = n.saturating_sub(m);
        LoopDerivatives {
            tolerance: 1e-9,
            rnea: RneaDerivatives::new(model),
            kdot: DMatrix::zeros(m, n),
            a_q: DMatrix::zeros(m, n),
            q_lambda: DMatrix::zeros(n, n),
            dqd_dy: DMatrix::zeros(n, dof),
            dqdd_dy: DMatrix::zeros(n, dof),
            dqdd_dyd: DMatrix::zeros(n, dof),
            dqdd_dtau: DMatrix::zeros(n, n),
            dydd_dy: DMatrix::zeros(dof, dof),
            dydd_dyd: DMatrix::zeros(dof, dof),
            dydd_dtau: DMatrix::zeros(dof, n),
            dlambda_dy: DMatrix::zeros(m, dof),
            dlambda_dyd: DMatrix::zeros(m, dof),
            dlambda_dtau: DMatrix::zeros(m, n),
            rows: vec![PointRow::default(); n],
            r1: vec![0.0; n],
            r2: vec![0.0; m],
            zr2: vec![0.0; n],
            gcol: vec![0.0; n],
            xi: vec![0.0; n],
            x: vec![0.0; n],
            dlam: vec![0.0; m],
            col: vec![0.0; n.max(m)],
        }
    }

    /// Resizes the `dof`-wide results when the partition's degrees of freedom differ (with
    /// redundant rows dropped); allocates only then.
    fn fit_dof(&mut self, dof: usize) {
        if self.dydd_dy.nrows() == dof {
            return;
        }
        let (n, m) = (self.q_lambda.nrows(), self.kdot.nrows());
        for mat in [&mut self.dqd_dy, &mut self.dqdd_dy, &mut self.dqdd_dyd] {
            *mat = DMatrix::zeros(n, dof);
        }
        self.dydd_dy = DMatrix::zeros(dof, dof);
        self.dydd_dyd = DMatrix::zeros(dof, dof);
        self.dydd_dtau = DMatrix::zeros(dof, n);
        self.dlambda_dy = DMatrix::zeros(m, dof);
        self.dlambda_dyd = DMatrix::zeros(m, dof);
    }

    /// `d ydd / d y` (dof x dof; rows and columns in the order of `LoopData::y_idx`).
    pub fn dydd_dy(&self) -> &DMatrix<Real> {
        &self.dydd_dy
    }

    /// `d ydd / d yd` (dof x dof).
    pub fn dydd_dyd(&self) -> &DMatrix<Real> {
        &self.dydd_dyd
    }

    /// `d ydd / d tau` (dof x nv): `(G^T H G)^-1 G^T`.
    pub fn dydd_dtau(&self) -> &DMatrix<Real> {
        &self.dydd_dtau
    }

    /// `d lambda / d y` (m x dof; rows dropped as redundant stay zero).
    pub fn dlambda_dy(&self) -> &DMatrix<Real> {
        &self.dlambda_dy
    }

    /// `d lambda / d yd` (m x dof).
    pub fn dlambda_dyd(&self) -> &DMatrix<Real> {
        &self.dlambda_dyd
    }

    /// `d lambda / d tau` (m x nv).
    pub fn dlambda_dtau(&self) -> &DMatrix<Real> {
        &self.dlambda_dtau
    }

    /// `d qdd / d y` (nv x dof): the full accelerations' derivative along the manifold, with q
    /// moving by `G` and qd by [`Self::dqd_dy`].
    pub fn dqdd_dy(&self) -> &DMatrix<Real> {
        &self.dqdd_dy
    }

    /// `d qdd / d yd` (nv x dof).
    pub fn dqdd_dyd(&self) -> &DMatrix<Real> {
        &self.dqdd_dyd
    }

    /// `d qdd / d tau` (nv x nv): `G (G^T H G)^-1 G^T`, the constrained inverse inertia.
    pub fn dqdd_dtau(&self) -> &DMatrix<Real> {
        &self.dqdd_dtau
    }

    /// `d qd / d y` at fixed yd (nv x dof): `(dG / d y_m) yd`, zero on the rows of y.
    pub fn dqd_dy(&self) -> &DMatrix<Real> {
        &self.dqd_dy
    }

    /// `Kdot` (m x nv), with `Kdot qd = -k`; `2 Kdot` is `d a_rel / d qd`.
    pub fn kdot(&self) -> &DMatrix<Real> {
        &self.kdot
    }

    /// `d a_rel / d q` (m x nv) at fixed qd and qdd, with `a_rel = K qdd + Kdot qd`.
    pub fn da_rel_dq(&self) -> &DMatrix<Real> {
        &self.a_q
    }

    /// `d (K^T lambda) / d q` (nv x nv, symmetric): the q-Hessian of `lambda^T phi`.
    pub fn q_lambda(&self) -> &DMatrix<Real> {
        &self.q_lambda
    }

    /// The tree's inverse dynamics derivatives at the constrained `qdd`.
    pub fn rnea(&self) -> &RneaDerivatives {
        &self.rnea
    }
}

/// The derivatives of the projected forward dynamics (`ydd`, `qdd` along the manifold) and of
/// the constraint forces `lambda` with respect to the independent coordinates y, their rates yd
/// and the tree efforts tau, at a consistent state (`phi(q) = 0`, `K qd = 0`) under gravity, into
/// `out` (module documentation). The forward dynamics' own results are left in `ld` as by
/// [`forward_dynamics`] (with no loop motor efforts). Errors on bad sizes, non-finite input, a
/// state off the constraints (beyond [`LoopDerivatives::tolerance`]) and singular
/// configurations.
pub fn forward_dynamics_derivatives(
    model: &Model,
    ld: &mut LoopData,
    out: &mut LoopDerivatives,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
) -> Result<()> {
    let (n, m) = (model.nv(), model.constraint_rows());
    if out.q_lambda.nrows() != n || out.kdot.nrows() != m {
        return Err(Error::SizeMismatch {
            what: "LoopDerivatives (made for another model)",
            expected: n,
            got: out.q_lambda.nrows(),
        });
    }
    forward_dynamics(model, ld, q, qd, tau, &[])?;
    check_consistent(model, ld, qd, out.tolerance)?;
    let dof = ld.dof();
    out.fit_dof(dof);
    rnea_derivatives(model, &mut ld.tree, &mut out.rnea, q, qd, ld.qdd.as_slice(), ExternalForces::None)?;
    constraint_terms(model, ld, out, qd);
    state_columns(ld, out);
    for i in 0..n {
        out.r1.fill(0.0);
        out.r1[i] = 1.0;
        out.r2.fill(0.0);
        solve_column(ld, out);
        copy_column(ld, out, Column::Tau(i));
    }
    Ok(())
}

/// `phi(q) = 0` and `K qd = 0` within `tol` (after the forward dynamics evaluated them).
fn check_consistent(model: &Model, ld: &LoopData, qd: &[Real], tol: Real) -> Result<()> {
    let (mut row, mut worst) = (0, 0.0);
    for r in 0..ld.rows {
        if ld.residual[r].abs() > worst {
            (row, worst) = (r, ld.residual[r].abs());
        }
    }
    if worst > tol {
        let (what, loop_joint) = ("position", ld.row_name(model, row));
        return Err(Error::ConstraintViolated { what, loop_joint, residual: worst, tolerance: tol });
    }
    let scale = 1.0 + qd.iter().fold(0.0, |a: Real, x| a.max(x.abs()));
    let (mut row, mut worst) = (0, 0.0);
    for r in 0..ld.rows {
        let v = ld.k_mat.row(r).iter().zip(qd).map(|(k, v)| k * v).sum::<Real>().abs();
        if v > worst {
            (row, worst) = (r, v);
        }
    }
    if worst > tol * scale {
        let (what, loop_joint) = ("velocity", ld.row_name(model, row));
        return Err(Error::ConstraintViolated { what, loop_joint, residual: worst, tolerance: tol * scale });
    }
    Ok(())
}

/// Adds `sg` times the point terms of the world point `p` of `body` to `rows` (three walks
/// along the path: the totals, `sum beta_e w_e`, then the rows with sums from below).
fn add_point_rows(
    model: &Model,
    s_world: &[Motion],
    body: usize,
    p: [Real; 2],
    qd: &[Real],
    qdd: &[Real],
    sg: Real,
    rows: &mut [PointRow],
) {
    let (mut w_qd, mut w_qdd) = (0.0, 0.0);
    let mut j = body;
    while j != 0 {
        w_qd += s_world[j].w * qd[j - 1];
        w_qdd += s_world[j].w * qdd[j - 1];
        j = model.parent[j];
    }
    // beta_e = qd_e (W(<= e) + W(< e)); sum of beta_e w_e over the path
    let (mut below, mut bw_tot) = (0.0, 0.0);
    let mut j = body;
    while j != 0 {
        let we = s_world[j].w;
        below += we * qd[j - 1];
        let above = w_qd - below;
        bw_tot += qd[j - 1] * (2.0 * above + we * qd[j - 1]) * we;
        j = model.parent[j];
    }
    let (mut v_qd, mut v_qdd, mut bc) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    let (mut s_qd, mut s_qdd, mut bw) = (0.0, 0.0, 0.0);
    let zx = |a: [Real; 2]| [-a[1], a[0]];
    // from the body to the root: the sums over the joints at or below k grow as k moves up
    let mut j = body;
    while j != 0 {
        let k = j - 1;
        let s = s_world[j];
        let wk = s.w;
        let c = super::joints::linear_at(&s, p);
        s_qd += wk * qd[k];
        s_qdd += wk * qdd[k];
        let (a_qd, a_qdd) = (w_qd - s_qd, w_qdd - s_qdd);
        let beta = qd[k] * (2.0 * a_qd + wk * qd[k]);
        for i in 0..2 {
            v_qd[i] += qd[k] * c[i];
            v_qdd[i] += qdd[k] * c[i];
            bc[i] += beta * c[i];
        }
        bw += beta * wk;
        let bw_above = bw_tot - bw;
        let (zv_qd, zv_qdd, zc) = (zx(v_qd), zx(v_qdd), zx(c));
        let r = &mut rows[k];
        for i in 0..2 {
            r.c[i] += sg * c[i];
            r.d2_qd[i] += sg * (wk * zv_qd[i] + a_qd * zc[i]);
            r.d2_qdd[i] += sg * (wk * zv_qdd[i] + a_qdd * zc[i]);
            r.d3[i] -= sg * (wk * bc[i] + bw_above * c[i]);
        }
        j = model.parent[j];
    }
}

/// Adds `f . d^2 p / dq_a dq_e` (the world point `p` of `body`, a world vector `f`) to `q_mat`.
fn add_point_hessian(
    model: &Model,
    s_world: &[Motion],
    body: usize,
    p: [Real; 2],
    f: [Real; 2],
    q_mat: &mut DMatrix<Real>,
) {
    let mut e = body;
    while e != 0 {
        let base = cross2(super::joints::linear_at(&s_world[e], p), f);
        let mut a = e;
        while a != 0 {
            let v = s_world[a].w * base;
            if v != 0.0 {
                q_mat[(a - 1, e - 1)] += v;
                if a != e {
                    q_mat[(e - 1, a - 1)] += v;
                }
            }
            a = model.parent[a];
        }
        e = model.parent[e];
    }
}

/// Step 3 of the module listing: `Kdot`, `A_q` and `Q_lambda` from the loop joints (couplings
/// and angle rows are linear in q and add nothing).
fn constraint_terms(model: &Model, ld: &LoopData, out: &mut LoopDerivatives, qd: &[Real]) {
    let n = model.nv();
    let qdd = ld.qdd.as_slice();
    let s_world = &ld.s_world;
    out.kdot.fill(0.0);
    out.a_q.fill(0.0);
    out.q_lambda.fill(0.0);
    for (l, lj) in model.loop_joints.iter().enumerate() {
        let o = ld.row_start[l];
        let (fa, fb) = (ld.frame_a_world[l], ld.frame_b_world[l]);
        out.rows.iter_mut().for_each(|r| *r = PointRow::default());
        add_point_rows(model, s_world, lj.body_b, fb.r, qd, qdd, 1.0, &mut out.rows);
        add_point_rows(model, s_world, lj.body_a, fa.r, qd, qdd, -1.0, &mut out.rows);
        // the point rows' first constraint row (none for the prismatic normal row, which
        // mixes them with its turning normal) and the force on B that weights their Hessians
        let lam = &ld.lambda;
        let (first, f) = match lj.kind {
            LoopJointType::Revolute => (Some(o), [lam[o], lam[o + 1]]),
            LoopJointType::Weld => (Some(o + 1), [lam[o + 1], lam[o + 2]]),
            LoopJointType::Prismatic { axis } => {
                let u = fa.inv_rotate(axis);
                prismatic_terms(model, ld, out, l, u, qd);
                (None, [-u[1] * lam[o + 1], u[0] * lam[o + 1]])
            }
        };
        if let Some(first) = first {
            for k in 0..n {
                let r = out.rows[k];
                for i in 0..2 {
                    out.kdot[(first + i, k)] = r.d2_qd[i];
                    out.a_q[(first + i, k)] = r.d2_qdd[i] + r.d3[i];
                }
            }
        }
        add_point_hessian(model, s_world, lj.body_b, fb.r, f, &mut out.q_lambda);
        add_point_hessian(model, s_world, lj.body_a, fa.r, [-f[0], -f[1]], &mut out.q_lambda);
    }
}

/// The normal row `phi = n . d` of prismatic loop joint `l` (axis `u` in the world, `n = z x u`
/// turning with body A): its `Kdot` and `A_q` rows and the terms of `Q_lambda` from the turning
/// normal (those from `d^2 d` are the point Hessians).
fn prismatic_terms(
    model: &Model,
    ld: &LoopData,
    out: &mut LoopDerivatives,
    l: usize,
    u: [Real; 2],
    qd: &[Real],
) {
    let n = model.nv();
    let lj = &model.loop_joints[l];
    let row = ld.row_start[l] + 1;
    let (fa, fb) = (ld.frame_a_world[l], ld.frame_b_world[l]);
    let nv = [-u[1], u[0]];
    let d = [fb.r[0] - fa.r[0], fb.r[1] - fa.r[1]];
    let dot = |a: [Real; 2], b: [Real; 2]| a[0] * b[0] + a[1] * b[1];
    let (nd, ud) = (dot(nv, d), dot(u, d));
    // body A's angular rate per joint (w_k on A's path) and for qd, qdd
    let col = &mut out.col;
    col.fill(0.0);
    let mut j = lj.body_a;
    while j != 0 {
        col[j - 1] = ld.s_world[j].w;
        j = model.parent[j];
    }
    let (mut om, mut om_dd) = (0.0, 0.0);
    let (mut dd_qd, mut dd_qdd, mut d2_qdqd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    for k in 0..n {
        om += col[k] * qd[k];
        om_dd += col[k] * ld.qdd[k];
        let r = &out.rows[k];
        for i in 0..2 {
            dd_qd[i] += r.c[i] * qd[k];
            dd_qdd[i] += r.c[i] * ld.qdd[k];
            d2_qdqd[i] += r.d2_qd[i] * qd[k];
        }
    }
    let lam = ld.lambda[row];
    for k in 0..n {
        let (wk, r) = (col[k], out.rows[k]);
        // Hess[u, e_k] = -W(u) w_k (n . d) - W(u) u . dd[e_k] - w_k u . dd[u] + n . d2d[u, e_k]
        let hess = |w_u: Real, dd_u: [Real; 2], d2: [Real; 2]| {
            -w_u * wk * nd - w_u * dot(u, r.c) - wk * dot(u, dd_u) + dot(nv, d2)
        };
        out.kdot[(row, k)] = hess(om, dd_qd, r.d2_qd);
        // d^3 (n . d)[qd, qd, e_k] by Leibniz, with dn = -W u, d^2 n = -W W' n, d^3 n = W W' W'' u
        let d3 = om * om * wk * ud
            - om * om * dot(nv, r.c)
            - 2.0 * om * wk * dot(nv, dd_qd)
            - 2.0 * om * dot(u, r.d2_qd)
            - wk * dot(u, d2_qdqd)
            + dot(nv, r.d3);
        out.a_q[(row, k)] = hess(om_dd, dd_qdd, r.d2_qdd) + d3;
        // lambda (-w_j w_k (n . d) - w_j u . dd[e_k] - w_k u . dd[e_j])
        if lam != 0.0 {
            for jj in 0..n {
                let wj = col[jj];
                let v = -wj * wk * nd - wj * dot(u, r.c) - wk * dot(u, out.rows[jj].c);
                out.q_lambda[(jj, k)] += lam * v;
            }
        }
    }
}

/// Which derivative a solved column belongs to.
#[derive(Clone, Copy)]
enum Column {
    Y(usize),
    Yd(usize),
    Tau(usize),
}

/// `sum_j a_rj v_j`.
fn row_dot(a: &DMatrix<Real>, r: usize, v: &[Real]) -> Real {
    v.iter().enumerate().map(|(j, x)| a[(r, j)] * x).sum()
}

/// The `2 dof` columns of the state: `y_m` (q along `G_m`, qd along `xi_m`) and `yd_m`.
fn state_columns(ld: &mut LoopData, out: &mut LoopDerivatives) {
    let (n, m) = (ld.g_mat.nrows(), ld.rows);
    for c in 0..ld.dof() {
        out.gcol.copy_from_slice(ld.g_mat.column(c).as_slice());
        // xi = -Z (Kdot G_m)
        for r in 0..m {
            out.r2[r] = row_dot(&out.kdot, r, &out.gcol);
        }
        z_solve(ld, &out.r2, &mut out.xi);
        out.xi.iter_mut().for_each(|x| *x = -*x);
        for i in 0..n {
            out.dqd_dy[(i, c)] = out.xi[i];
            out.r1[i] = row_dot(&out.q_lambda, i, &out.gcol)
                - row_dot(out.rnea.dtau_dq(), i, &out.gcol)
                - row_dot(out.rnea.dtau_dqd(), i, &out.xi);
        }
        for r in 0..m {
            out.r2[r] = -row_dot(&out.a_q, r, &out.gcol) - 2.0 * row_dot(&out.kdot, r, &out.xi);
        }
        solve_column(ld, out);
        copy_column(ld, out, Column::Y(c));
        for i in 0..n {
            out.r1[i] = -row_dot(out.rnea.dtau_dqd(), i, &out.gcol);
        }
        for r in 0..m {
            out.r2[r] = -2.0 * row_dot(&out.kdot, r, &out.gcol);
        }
        solve_column(ld, out);
        copy_column(ld, out, Column::Yd(c));
    }
}

/// `out = Z r` (length n): the dependent coordinates' `K_z^-1 r` on the rows used, zero on y.
fn z_solve(ld: &mut LoopData, r: &[Real], out: &mut [Real]) {
    for (i, &row) in ld.rows_used.iter().enumerate() {
        ld.tmp_m[i] = r[row];
    }
    lu_solve(&ld.kz_lu, ld.rank, &ld.perm, &mut ld.tmp_m, &mut ld.tmp_m2);
    out.fill(0.0);
    for (i, &z) in ld.z_idx.iter().enumerate() {
        out[z] = ld.tmp_m[i];
    }
}

/// Solves the differentiated KKT system for `out.r1`, `out.r2` with the projection's factors:
/// the accelerations into `out.x` (`dqdd`, length n), the multipliers into `out.dlam`.
fn solve_column(ld: &mut LoopData, out: &mut LoopDerivatives) {
    let n = ld.g_mat.nrows();
    let dof = ld.dof();
    z_solve(ld, &out.r2, &mut out.zr2);
    // H is symmetric: its columns are its rows, contiguous
    let h = &ld.tree.h;
    let dot = |a: &[Real], b: &[Real]| a.iter().zip(b).map(|(x, y)| x * y).sum::<Real>();
    // col = r1 - H Z r2; the independent part x = (G^T H G)^-1 G^T col
    for i in 0..n {
        out.col[i] = out.r1[i] - dot(h.column(i).as_slice(), &out.zr2);
    }
    for c in 0..dof {
        ld.tmp_n2[c] = dot(ld.g_mat.column(c).as_slice(), &out.col[..n]);
    }
    chol_solve(&ld.m_y, dof, &mut ld.tmp_n2[..dof]);
    for i in 0..n {
        let mut s = out.zr2[i];
        for c in 0..dof {
            s += ld.g_mat[(i, c)] * ld.tmp_n2[c];
        }
        out.x[i] = s;
    }
    // K_z^T dlambda = (H dqdd - r1)_z
    for (i, &z) in ld.z_idx.iter().enumerate() {
        ld.tmp_m[i] = dot(h.column(z).as_slice(), &out.x) - out.r1[z];
    }
    lu_solve_transpose(&ld.kz_lu, ld.rank, &ld.perm, &mut ld.tmp_m, &mut ld.tmp_m2);
    out.dlam.fill(0.0);
    for (i, &row) in ld.rows_used.iter().enumerate() {
        out.dlam[row] = ld.tmp_m[i];
    }
}

/// Stores the last solve (`out.x`, `out.dlam`) as column `which` of the results.
fn copy_column(ld: &LoopData, out: &mut LoopDerivatives, which: Column) {
    let (full, ind, lam, c) = match which {
        Column::Y(c) => (&mut out.dqdd_dy, &mut out.dydd_dy, &mut out.dlambda_dy, c),
        Column::Yd(c) => (&mut out.dqdd_dyd, &mut out.dydd_dyd, &mut out.dlambda_dyd, c),
        Column::Tau(c) => (&mut out.dqdd_dtau, &mut out.dydd_dtau, &mut out.dlambda_dtau, c),
    };
    for (i, &x) in out.x.iter().enumerate() {
        full[(i, c)] = x;
    }
    for (a, &y) in ld.y_idx.iter().enumerate() {
        ind[(a, c)] = out.x[y];
    }
    for (r, &v) in out.dlam.iter().enumerate() {
        lam[(r, c)] = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::kinematics::poses;
    use crate::builder::{JointSpec, ModelBuilder};
    use crate::data::Data;
    use crate::spatial::Inertia;

    /// The point terms of a chain of revolute joints of both senses against the closed forms
    /// `d^2 p / dq_j dq_k = -s_j s_k (p - o_deeper)` and
    /// `d^3 p / dq_j^2 dq_k = -s_a s_b s_c z x (p - o_deepest)` (s the joints' senses, o their
    /// world origins), written from the geometry alone.
    #[test]
    fn point_terms_of_a_revolute_chain_match_the_closed_forms() {
        let mut b = ModelBuilder::new();
        let joints = [JointSpec::revolute("j0"), JointSpec::revolute_cw("j1"), JointSpec::revolute("j2")];
        let mut parent = "world".to_string();
        for (i, j) in joints.into_iter().enumerate() {
            let name = format!("b{i}");
            b.add_body(
                &name,
                &parent,
                j.at_pose(0.7, 0.2 * i as Real, 0.3),
                Inertia::new(1.0, [0.2, 0.0], 0.01),
            )
            .expect("valid");
            parent = name;
        }
        let model = b.build().expect("valid");
        let mut data = Data::new(&model);
        let q = [0.4, -1.1, 0.8];
        poses(&model, &mut data, &q);
        let s_world: Vec<Motion> = (0..model.nb)
            .map(|i| if i == 0 { Motion::ZERO } else { model.joint_type[i].world_s(&data.x_world[i]) })
            .collect();
        let sense = [1.0, -1.0, 1.0];
        let origin = |i: usize| data.x_world[i + 1].r;
        let p = data.x_world[3].inv_apply_point([0.5, -0.2]);
        let zx = |a: [Real; 2]| [-a[1], a[0]];
        for j in 0..3 {
            let mut e = [0.0; 3];
            e[j] = 1.0;
            let mut rows = vec![PointRow::default(); 3];
            add_point_rows(&model, &s_world, 3, p, &e, &e, 1.0, &mut rows);
            for k in 0..3 {
                let o = origin(j.max(k));
                let d2 = [-sense[j] * sense[k] * (p[0] - o[0]), -sense[j] * sense[k] * (p[1] - o[1])];
                let deepest = origin(j.max(k));
                let d3 = zx([p[0] - deepest[0], p[1] - deepest[1]]);
                let s3 = -sense[j] * sense[j] * sense[k];
                for i in 0..2 {
                    assert!((rows[k].d2_qd[i] - d2[i]).abs() < 1e-14, "d2 p / dq{j} dq{k}");
                    assert!((rows[k].d2_qdd[i] - d2[i]).abs() < 1e-14);
                    assert!((rows[k].d3[i] - s3 * d3[i]).abs() < 1e-14, "d3 p / dq{j}^2 dq{k}");
                }
            }
        }
    }
}
