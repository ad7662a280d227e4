//! Partial derivatives of the inverse dynamics: `d tau / d q` and `d tau / d qd` (and
//! `d tau / d qdd = H`, from [`crate::crba`]).
//!
//! Source: the RNEA (RBDA table 5.1) differentiated in forward mode, one joint variable at a
//! time, with RBDA's identity for a one-degree-of-freedom joint, `d(i_X_p)/dq_i = -(S_i x) i_X_p`
//! (eq. 3.40 in planar form), so that for `q_j`:
//!
//! 1. body j: `dv_j = v_j x S_j`, `da_j = (i_X_p a_p) x S_j + (dv_j x S_j) qd_j`; for `qd_j`:
//!    `dv_j = S_j`, `da_j = v_j x S_j`;
//! 2. the bodies k below j: `dv_k = k_X_p dv_p`, `da_k = k_X_p da_p + (dv_k x S_k) qd_k`; every
//!    other body's motion does not depend on `q_j` or `qd_j`;
//! 3. their forces `df_k = I_k da_k + dv_k x* I_k v_k + v_k x* I_k dv_k`, minus the change of a
//!    world external force seen in the turning frame (`-(S_j in k) x* f_ext`);
//! 4. inward over the subtree, then along the ancestors of j only, with the force transform's
//!    own derivative at j, `d(X^T F_j)/dq_j = X^T (dF_j + S_j x* F_j)`; `d tau_i = S_i . dF_i`.
//!
//! Cost: O(n d) for a tree of depth d (each variable touches its subtree and its ancestors).
//!
//! The forward dynamics' derivatives follow by the chain rule through `tau(q, qd, qdd(q, qd,
//! tau)) = tau`: `d qdd / d q = -H^-1 d tau / d q`, `d qdd / d qd = -H^-1 d tau / d qd`,
//! `d qdd / d tau = H^-1`, with the inverse dynamics' derivatives at the ABA's `qdd` and H's
//! tree-sparse LTDL factor ([`aba_derivatives`]; O(n^2 d)).
//!
//! Allocation-free after [`RneaDerivatives::new`] and [`AbaDerivatives::new`].

use crate::algorithms::aba::aba;
use crate::algorithms::crba::crba;
use crate::algorithms::ltdl::{ltdl_factor, ltdl_solve};
use crate::algorithms::rnea::{ExternalForces, rnea_passes};
use crate::data::Data;
use crate::error::{Result, check_vec};
use crate::model::Model;
use crate::spatial::{Force, Motion, Real};
use nalgebra::DMatrix;

/// The workspace and results of [`rnea_derivatives`]: `d tau / d q` and `d tau / d qd`, each
/// `nv x nv` (row i: `tau_i`, column j: the variable `q_j` or `qd_j`).
#[derive(Clone, Debug)]
pub struct RneaDerivatives {
    dtau_dq: DMatrix<Real>,
    dtau_dqd: DMatrix<Real>,
    dv: Vec<Motion>,
    da: Vec<Motion>,
    df: Vec<Force>,
    /// The differentiated joint's axis in each body's coordinates (for world external forces).
    axis: Vec<Motion>,
    in_subtree: Vec<bool>,
    /// The world external forces in body coordinates.
    f_ext_body: Vec<Force>,
}

impl RneaDerivatives {
    /// The buffers for `model` (all that [`rnea_derivatives`] writes).
    pub fn new(model: &Model) -> Self {
        let (n, nb) = (model.nv(), model.nb);
        RneaDerivatives {
            dtau_dq: DMatrix::zeros(n, n),
            dtau_dqd: DMatrix::zeros(n, n),
            dv: vec![Motion::ZERO; nb],
            da: vec![Motion::ZERO; nb],
            df: vec![Force::ZERO; nb],
            axis: vec![Motion::ZERO; nb],
            in_subtree: vec![false; nb],
            f_ext_body: vec![Force::ZERO; nb],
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
    if out.dtau_dq.nrows() != n || out.dv.len() != model.nb {
        return Err(crate::Error::SizeMismatch {
            what: "RneaDerivatives (made for another model)",
            expected: n,
            got: out.dtau_dq.nrows(),
        });
    }
    let mut tau = std::mem::take(&mut data.tau);
    rnea_passes(model, data, Some(q), Some(qd), Some(qdd), f_ext, true, tau.as_mut_slice());
    data.tau = tau;
    let world = match f_ext {
        ExternalForces::World(fe) => {
            for i in 1..model.nb {
                out.f_ext_body[i] = data.x_world[i].apply_force(&fe[i - 1]);
            }
            true
        }
        _ => false,
    };
    for j in 1..model.nb {
        column(model, data, out, qd, j, Variable::Position, world);
        column(model, data, out, qd, j, Variable::Velocity, false);
    }
    Ok(())
}

/// Which variable of joint j a column differentiates by.
#[derive(Clone, Copy, PartialEq)]
enum Variable {
    Position,
    Velocity,
}

/// Column `j - 1` of `d tau / d q` or `d tau / d qd` (steps 1-4 of the module documentation).
fn column(
    model: &Model,
    data: &Data,
    out: &mut RneaDerivatives,
    qd: &[Real],
    j: usize,
    var: Variable,
    world: bool,
) {
    let nb = model.nb;
    let (parent, joint, inertia) = (&model.parent, &model.joint_type, &model.inertia);
    let (x_up, v, a, f) = (&data.x_up, &data.v, &data.a, &data.f);
    let s = joint[j].s();
    // 1. the joint's own body
    let (dv, da) = match var {
        Variable::Position => {
            let dv = v[j].cross_motion(&s);
            let ap = x_up[j].apply_motion(&a[parent[j]]);
            (dv, ap.cross_motion(&s) + joint[j].v_cross_s(&dv, qd[j - 1]))
        }
        Variable::Velocity => (s, v[j].cross_motion(&s)),
    };
    out.dv[j] = dv;
    out.da[j] = da;
    out.axis[j] = s;
    // 2. the subtree below j, parents first: the consecutive range of a depth-first numbering,
    // or the bodies after j whose parent is in the subtree
    let end = model.topology.subtree(j).map_or(nb, |r| r.end);
    let contiguous = model.topology.subtree(j).is_some();
    out.in_subtree[j] = true;
    for k in j + 1..end {
        let p = parent[k];
        let inside = contiguous || out.in_subtree[p];
        out.in_subtree[k] = inside;
        if !inside {
            continue;
        }
        let dv = x_up[k].apply_motion(&out.dv[p]);
        out.dv[k] = dv;
        out.da[k] = x_up[k].apply_motion(&out.da[p]) + joint[k].v_cross_s(&dv, qd[k - 1]);
        if world {
            out.axis[k] = x_up[k].apply_motion(&out.axis[p]);
        }
    }
    // 3. the forces of the subtree
    for k in j..end {
        if !out.in_subtree[k] {
            continue;
        }
        let ik = &inertia[k];
        let (dv, da) = (out.dv[k], out.da[k]);
        let mut df = ik.mul_motion(&da)
            + dv.cross_force(&ik.mul_motion(&v[k]))
            + v[k].cross_force(&ik.mul_motion(&dv));
        if world {
            df += out.axis[k].cross_force(&out.f_ext_body[k]);
        }
        out.df[k] = df;
    }
    // 4. inward over the subtree, then up the ancestors
    let col = match var {
        Variable::Position => &mut out.dtau_dq,
        Variable::Velocity => &mut out.dtau_dqd,
    };
    let c = j - 1;
    for r in 0..model.nv() {
        col[(r, c)] = 0.0;
    }
    for k in (j..end).rev() {
        if !out.in_subtree[k] {
            continue;
        }
        out.in_subtree[k] = false;
        let dfk = out.df[k];
        col[(k - 1, c)] = joint[k].s_dot(&dfk);
        if k != j {
            let up = x_up[k].inv_apply_force(&dfk);
            out.df[parent[k]] += up;
        }
    }
    let mut g = match var {
        Variable::Position => out.df[j] + s.cross_force(&f[j]),
        Variable::Velocity => out.df[j],
    };
    let mut i = j;
    while parent[i] != 0 {
        g = x_up[i].inv_apply_force(&g);
        i = parent[i];
        col[(i - 1, c)] = joint[i].s_dot(&g);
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
    l: DMatrix<Real>,
    qdd: Vec<Real>,
}

impl AbaDerivatives {
    /// The buffers for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.nv();
        AbaDerivatives {
            rnea: RneaDerivatives::new(model),
            dqdd_dq: DMatrix::zeros(n, n),
            dqdd_dqd: DMatrix::zeros(n, n),
            dqdd_dtau: DMatrix::zeros(n, n),
            l: DMatrix::zeros(n, n),
            qdd: vec![0.0; n],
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
/// `out.qdd()`, and `data` keeps H.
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
    let qdd = aba(model, data, q, qd, tau, f_ext)?;
    out.qdd.copy_from_slice(qdd.as_slice());
    rnea_derivatives(model, data, &mut out.rnea, q, qd, &out.qdd, f_ext)?;
    out.l.copy_from(crba(model, data, q)?);
    ltdl_factor(model, &mut out.l)?;
    for j in 0..n {
        for (dst, src) in [(&mut out.dqdd_dq, &out.rnea.dtau_dq), (&mut out.dqdd_dqd, &out.rnea.dtau_dqd)] {
            let mut col = dst.column_mut(j);
            for (d, s) in col.iter_mut().zip(src.column(j).iter()) {
                *d = -s;
            }
            ltdl_solve(model, &out.l, col.as_mut_slice())?;
        }
        let mut col = out.dqdd_dtau.column_mut(j);
        col.fill(0.0);
        col[j] = 1.0;
        ltdl_solve(model, &out.l, col.as_mut_slice())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builder::{JointSpec, ModelBuilder};
    use crate::spatial::Inertia;
    use crate::{models, rnea};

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
