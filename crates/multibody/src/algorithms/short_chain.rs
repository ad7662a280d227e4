//! Forward dynamics of a short chain of revolute joints on placements without rotation (the
//! usual planar linkage, up to [`SHORT_FD`] joints) on fixed-size arrays, in world coordinates.
//!
//! [`crate::aba`] hands such a chain here: at these sizes the ABA's set-up and its 3x3
//! articulated inertias cost more than forming H and factoring it. With the summed-angle poses
//! of [`summed_chain_poses`] (one block of sines and cosines) and every vector about the world
//! origin (`S^w_i = sigma_i [1, y_i, -x_i]` for the joint at `(x_i, y_i)`):
//!
//! 1. inward: the bodies' world inertias `I^w_i`, the composites `I^c_i` and `F_i = I^c_i S^w_i`
//!    ([`crate::algorithms::crba::chain_composites`], CRBA's short-chain kernel), and
//!    `H_rc = S^w_r . F_c`;
//! 2. outward, the bias (the joint accelerations zero): the body rates `w_i = w_(i-1) +
//!    sigma_i qd_i`, the joint points' accelerations `a_(i+1) = a_i - w_i^2 (p_(i+1) - p_i)`
//!    from `a_1 = -a_g`, and each body's force from its world first moment `h_i` (every point
//!    r of body i accelerates at `a_i - w_i^2 (r - p_i)`): `f_i = m_i a_i - w_i^2 (h_i - m_i p_i)`,
//!    its moment `h_i x a_i - w_i^2 (p_i x h_i)`, less `f^ext_i`;
//! 3. inward: `C_i = S^w_i . sum_(k >= i) f_k`, then `H qdd = tau - C` by `ltdl`'s fixed-size
//!    factorisation from the tip (RBDA 6.5; its pivots are the ABA's `D_i`);
//! 4. the force across joint 1, `f_1 = sum_k f_k + sum_j F_j qdd_j` (every body's
//!    `I^w_k a_k` split into its bias part and the joint accelerations' part `I^w_k sum_(j <= k)
//!    S^w_j qdd_j`, summed over k by the composites).
//!
//! Every sign is taken out as `H = D H+ D` with `D = diag(sigma)`: the solve runs on `H+` with
//! `D (tau - C)` and multiplies the result by `D`.

use crate::algorithms::crba::chain_composites;
use crate::algorithms::kinematics::summed_chain_poses;
use crate::algorithms::ltdl::{factor_fixed, solve_fixed};
use crate::algorithms::rnea::ExternalForces;
use crate::check::all_finite;
use crate::data::Data;
use crate::error::Result;
use crate::model::Model;
use crate::spatial::{Force, Inertia, Motion, Real, Transform, fma};

/// The longest chain that [`crate::aba`] gives to this kernel: beyond it the O(n^3)
/// factorisation outgrows the ABA's O(n) passes (docs/benchmarks.md, "Measured choices").
pub(crate) const SHORT_FD: usize = 8;

/// One [`forward_dynamics`] instance per length (index N - 1).
type FdFn = fn(&Model, &mut Data, &[Real], &[Real], &[Real], ExternalForces, bool) -> Option<Result<Force>>;
const FD: [FdFn; SHORT_FD] = [
    forward_dynamics::<1>,
    forward_dynamics::<2>,
    forward_dynamics::<3>,
    forward_dynamics::<4>,
    forward_dynamics::<5>,
    forward_dynamics::<6>,
    forward_dynamics::<7>,
    forward_dynamics::<8>,
];

/// The kernel when the topology and the length of `q` call for it, with the force across joint 1
/// (world coordinates, about the world origin): `None` (nothing written but the poses' stamp)
/// when it does not apply, so that the ABA's passes take the input. With `keep_factor` it also
/// leaves H's factor `L^T D L` in `data.l`, as [`crate::ltdl_factor`] would (D on the diagonal,
/// `L_ki` at `(i, k)`; the strict lower triangle is not written), for the derivatives' solves.
#[inline]
pub(crate) fn short_chain_fd(
    model: &Model,
    data: &mut Data,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
    f_ext: ExternalForces,
    keep_factor: bool,
) -> Option<Result<Force>> {
    if short_chain_applies(model) {
        FD[model.nv() - 1](model, data, q, qd, tau, f_ext, keep_factor)
    } else {
        None
    }
}

/// Whether `model` is a chain this kernel takes (its inputs may still send it to the passes).
#[inline]
pub(crate) fn short_chain_applies(model: &Model) -> bool {
    let t = &model.topology;
    t.chain && t.unrotated_revolute && (1..=SHORT_FD).contains(&model.nv())
}

/// The steps of the module documentation for a chain of N joints: `data.qdd`, the poses and the
/// body velocities `data.v` (body coordinates, as the ABA leaves them); returns the force across
/// joint 1. `None` (nothing written) when an input fails [`crate::aba`]'s checks (an input
/// without N entries or with a non-finite one), so that the caller's checks report it, and
/// `None` (nothing written but the poses' stamp) when a summed angle is out of the sine kernel's
/// range. With `keep_factor`, H's factor goes into `data.l` too.
#[inline(never)]
fn forward_dynamics<const N: usize>(
    model: &Model,
    data: &mut Data,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
    f_ext: ExternalForces,
    keep_factor: bool,
) -> Option<Result<Force>> {
    let x_tree: &[Transform; N] = model.x_tree.get(1..)?.first_chunk()?;
    let inertia: &[Inertia; N] = model.inertia.get(1..)?.first_chunk()?;
    let arm: &[Real; N] = model.armature.get(1..)?.first_chunk()?;
    let sign: &[Real; N] = model.topology.signs.first_chunk()?;
    let (q, qd, tau): (&[Real; N], &[Real; N], &[Real; N]) =
        (q.try_into().ok()?, qd.try_into().ok()?, tau.try_into().ok()?);
    // the checks of `aba` on the fixed-size arrays: one compare and AND per entry, unrolled
    if !(all_finite(q) & all_finite(qd) & all_finite(tau)) || f_ext.check(N).is_err() {
        return None;
    }
    let mut xw = [Transform::IDENTITY; N];
    summed_chain_poses(data, None, sign, q, x_tree, &mut xw)?;
    let c = chain_composites(inertia, &xw);
    // H+ (every sigma = 1), as `ltdl`'s fixed-size factorisation reads it: h[k][r] = H+_kr
    // for r <= k
    let mut h = [[0.0; N]; N];
    for r in 0..N {
        let [x, y] = xw[r].r;
        for k in r..N {
            h[k][r] = fma(y, c.f[1][k], fma(-x, c.f[2][k], c.f[0][k]));
        }
        h[r][r] += arm[r];
    }
    // the bias forces outward, in world coordinates about the world origin, from the joint
    // points' accelerations: with the joint accelerations zero every body only spins at its
    // rate w_i about its joint p_i, so a point r of it accelerates at a_p - w_i^2 (r - p_i), and
    // the body's force (gravity included) is f = m (a_p - g) - w_i^2 (h - m p_i), its moment
    // h x (a_p - g) - w_i^2 (p_i x h) for its world first moment h (no gyroscopic term in the
    // plane)
    let g = model.gravity;
    let (mut w, mut ap, mut pd) = (0.0, [-g[0], -g[1]], [0.0, 0.0]);
    let mut f = [Force::ZERO; N];
    let v_body = data.v.get_mut(1..)?.first_chunk_mut::<N>()?;
    for i in 0..N {
        let (p, rot) = (xw[i].r, (xw[i].c, xw[i].s));
        w = fma(sign[i], qd[i], w);
        // the body's velocity in its own coordinates: its rate and its origin's velocity
        v_body[i] = Motion::new(w, fma(rot.0, pd[0], rot.1 * pd[1]), fma(rot.0, pd[1], -rot.1 * pd[0]));
        let iw = &c.world[i];
        let w2 = w * w;
        let e = [fma(-iw.m, p[0], iw.h[0]), fma(-iw.m, p[1], iw.h[1])];
        let p_x_h = fma(p[0], iw.h[1], -p[1] * iw.h[0]);
        let fi = Force::new(
            fma(-w2, p_x_h, fma(iw.h[0], ap[1], -iw.h[1] * ap[0])),
            fma(iw.m, ap[0], -w2 * e[0]),
            fma(iw.m, ap[1], -w2 * e[1]),
        );
        f[i] = match f_ext {
            ExternalForces::None => fi,
            ExternalForces::World(fe) => fi - *fe.get(i)?,
            ExternalForces::Body(fe) => fi - xw[i].inv_apply_force(fe.get(i)?),
        };
        // on to the next joint point, d = p_(i+1) - p_i along this body
        if let Some(next) = xw.get(i + 1) {
            let d = [next.r[0] - p[0], next.r[1] - p[1]];
            ap = [fma(-w2, d[0], ap[0]), fma(-w2, d[1], ap[1])];
            pd = [fma(-w, d[1], pd[0]), fma(w, d[0], pd[1])];
        }
    }
    // D (tau - C): S+_i . (the subtree's force)
    let mut rhs = [0.0; N];
    let mut fc = Force::ZERO;
    for i in (0..N).rev() {
        fc += f[i];
        let [x, y] = xw[i].r;
        rhs[i] = fma(sign[i], tau[i], -fma(y, fc.fx, fma(-x, fc.fy, fc.n)));
    }
    // H+ = L^T D L from the tip (its pivots are the ABA's D_i), then the two triangular solves
    if let Err(e) = factor_fixed::<N>(h.as_flattened_mut()) {
        return Some(Err(e));
    }
    solve_fixed::<N>(h.as_flattened(), &mut rhs);
    if keep_factor {
        // H = D H+ D factors as (D L+ D)^T D+ (D L+ D): L_ki = sigma_k sigma_i L+_ki, same pivots
        let l = data.l.as_mut_slice().get_mut(..N * N)?;
        for (k, (col, hk)) in l.chunks_exact_mut(N).zip(&h).enumerate() {
            for i in 0..=k {
                col[i] = sign[k] * sign[i] * hk[i];
            }
        }
    }
    let qdd = &mut data.qdd.as_mut_slice()[..N];
    // F^w_j qdd_j = F+_j (sigma_j qdd_j), and sigma_j qdd_j is the solve's result
    let mut f1 = fc;
    for i in 0..N {
        qdd[i] = sign[i] * rhs[i];
        f1.n = fma(c.f[0][i], rhs[i], f1.n);
        f1.fx = fma(c.f[1][i], rhs[i], f1.fx);
        f1.fy = fma(c.f[2][i], rhs[i], f1.fy);
    }
    Some(Ok(f1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::aba::aba_articulated;
    use crate::builder::{JointSpec, ModelBuilder};
    use crate::{aba, aba_with_base_force, models, rnea};

    /// A chain of n revolute joints of mixed senses on unrotated placements, with armature and
    /// unequal links, and a generator of states in [-2, 2].
    fn chain(n: usize) -> Model {
        let mut b = ModelBuilder::new();
        let mut parent = "world".to_string();
        for k in 0..n {
            let name = format!("b{k}");
            let spec = if k % 3 == 1 {
                JointSpec::revolute_cw(&format!("j{k}"))
            } else {
                JointSpec::revolute(&format!("j{k}"))
            };
            let len = 0.2 + 0.05 * k as Real;
            let spec =
                spec.at(if k == 0 { 0.1 } else { len }, 0.02 * k as Real).armature(0.01 * (k % 2) as Real);
            b.add_body(
                &name,
                &parent,
                spec,
                Inertia::new(0.5 + 0.3 * k as Real, [0.1, -0.03], 0.004 + 0.001 * k as Real),
            )
            .unwrap();
            parent = name;
        }
        b.build().unwrap()
    }

    fn values(n: usize, seed: u64) -> Vec<Real> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                4.0 * ((s >> 11) as Real / (1u64 << 53) as Real) - 2.0
            })
            .collect()
    }

    /// The kernel against the ABA's passes on every length it takes, with and without external
    /// forces: accelerations to 1e-12 of their scale, poses and body velocities to 1e-14.
    #[test]
    fn kernel_matches_the_passes() {
        for n in 1..=SHORT_FD {
            let m = chain(n);
            let (mut dk, mut dp) = (Data::new(&m), Data::new(&m));
            for seed in 0..6 {
                let (q, qd, tau) = (values(n, seed), values(n, seed + 100), values(n, seed + 200));
                let fv = values(3 * n, seed + 300);
                let f: Vec<Force> = fv.chunks(3).map(|c| Force::new(c[0], c[1], c[2])).collect();
                for f_ext in [ExternalForces::None, ExternalForces::World(&f), ExternalForces::Body(&f)] {
                    let qdd = aba(&m, &mut dk, &q, &qd, &tau, f_ext).unwrap().clone();
                    assert!(
                        short_chain_fd(&m, &mut dk, &q, &qd, &tau, f_ext, false).is_some(),
                        "n = {n}: the kernel applies"
                    );
                    aba_articulated(&m, &mut dp, &q, &qd, &tau, f_ext).unwrap();
                    let scale = dp.qdd.amax().max(1.0);
                    assert!((&qdd - &dp.qdd).amax() < 1e-12 * scale, "n = {n}: {qdd} vs {}", dp.qdd);
                    for i in 1..=n {
                        let (xk, xp) = (dk.x_world[i], dp.x_world[i]);
                        assert!((xk.c - xp.c).abs() + (xk.s - xp.s).abs() < 1e-14, "n = {n}, body {i}");
                        assert!(
                            (xk.r[0] - xp.r[0]).abs() + (xk.r[1] - xp.r[1]).abs() < 1e-14,
                            "n = {n}, body {i}"
                        );
                        let (vk, vp) = (dk.v[i], dp.v[i]);
                        let dv = (vk.w - vp.w).abs() + (vk.vx - vp.vx).abs() + (vk.vy - vp.vy).abs();
                        assert!(dv < 1e-13, "n = {n}, body {i}: {vk:?} vs {vp:?}");
                    }
                }
            }
        }
    }

    /// The factor that the kernel leaves for the derivatives against `ltdl_factor` of CRBA's H
    /// at the same state, on every length (the upper triangle and the diagonal, to 1e-12 of
    /// their scale), with the same accelerations as without it.
    #[test]
    fn kept_factor_matches_ltdl_of_crba() {
        use crate::{crba, ltdl_factor};
        for n in 1..=SHORT_FD {
            let m = chain(n);
            let (mut dk, mut dc) = (Data::new(&m), Data::new(&m));
            for seed in 0..4 {
                let (q, qd, tau) = (values(n, seed), values(n, seed + 100), values(n, seed + 200));
                let plain = aba(&m, &mut dc, &q, &qd, &tau, ExternalForces::None).unwrap().clone();
                short_chain_fd(&m, &mut dk, &q, &qd, &tau, ExternalForces::None, true).unwrap().unwrap();
                assert_eq!(dk.qdd, plain, "n = {n}: the same accelerations");
                let mut l = crba(&m, &mut dc, &q).unwrap().clone();
                ltdl_factor(&m, &mut l).unwrap();
                let scale = l.amax().max(1.0);
                for k in 0..n {
                    for i in 0..=k {
                        let (a, b) = (dk.l[(i, k)], l[(i, k)]);
                        assert!((a - b).abs() < 1e-12 * scale, "n = {n}, ({i}, {k}): {a} vs {b}");
                    }
                }
            }
        }
    }

    /// The force across joint 1 that the forward dynamics gives (the kernel's on every length,
    /// the passes' on a longer chain, a rotated placement and a branched tree) against the RNEA's
    /// at the resulting accelerations, to 1e-12 of its scale.
    #[test]
    fn base_force_matches_the_rnea() {
        let mut rotated = ModelBuilder::new();
        rotated
            .add_body(
                "a",
                "world",
                JointSpec::revolute("j1").at_pose(0.1, 0.0, 0.3),
                Inertia::new(1.0, [0.1, 0.0], 0.01),
            )
            .unwrap();
        rotated
            .add_body("b", "a", JointSpec::revolute("j2").at(0.3, 0.0), Inertia::new(0.7, [0.05, 0.02], 0.02))
            .unwrap();
        let mut models: Vec<Model> = (1..=SHORT_FD).map(chain).collect();
        models.extend([chain(SHORT_FD + 2), rotated.build().unwrap(), models::sagittal_biped()]);
        for m in &models {
            let n = m.nv();
            let (mut da, mut dr) = (Data::new(m), Data::new(m));
            for seed in 0..5 {
                let (q, qd, tau) = (values(n, seed), values(n, seed + 100), values(n, seed + 200));
                let fv = values(3 * n, seed + 300);
                let f: Vec<Force> = fv.chunks(3).map(|c| Force::new(c[0], c[1], c[2])).collect();
                for f_ext in [ExternalForces::None, ExternalForces::World(&f), ExternalForces::Body(&f)] {
                    let (qdd, f1) = aba_with_base_force(m, &mut da, &q, &qd, &tau, f_ext).unwrap();
                    let qdd: Vec<Real> = qdd.iter().copied().collect();
                    rnea(m, &mut dr, &q, &qd, &qdd, f_ext).unwrap();
                    let r = dr.x_world[1].inv_apply_force(&dr.f[1]);
                    let scale = r.n.abs().max(r.fx.abs()).max(r.fy.abs()).max(1.0);
                    let e = (f1.n - r.n).abs().max((f1.fx - r.fx).abs()).max((f1.fy - r.fy).abs());
                    assert!(e < 1e-12 * scale, "n = {n}, seed {seed}: {f1:?} vs {r:?}");
                }
            }
        }
    }

    /// A bad input to a chain the kernel takes gets the general checks' typed error (the first
    /// failing vector and its first bad index, or the size mismatch) from `aba` and
    /// `aba_with_base_force`, and the kernel declines it without writing the accelerations.
    #[test]
    fn kernel_declines_bad_input_with_the_checks_errors() {
        use crate::error::{Error, Location};
        let m = chain(3);
        let mut d = Data::new(&m);
        let good = [0.1, -0.2, 0.3];
        let f = [Force::new(0.1, 0.2, 0.3); 3];
        aba(&m, &mut d, &good, &good, &good, ExternalForces::None).unwrap();
        let before = d.qdd.clone();
        let nan_at = |k: usize| {
            let mut v = good;
            v[k] = if k == 1 { Real::INFINITY } else { Real::NAN };
            v
        };
        let cases = [
            (nan_at(2), good, good, Error::NonFinite { what: "q", at: Location::Index(2) }),
            (good, nan_at(1), nan_at(0), Error::NonFinite { what: "qd", at: Location::Index(1) }),
            (good, good, nan_at(0), Error::NonFinite { what: "tau", at: Location::Index(0) }),
        ];
        for (q, qd, tau, want) in cases {
            assert!(short_chain_fd(&m, &mut d, &q, &qd, &tau, ExternalForces::None, false).is_none());
            assert_eq!(aba(&m, &mut d, &q, &qd, &tau, ExternalForces::None).unwrap_err(), want);
            assert_eq!(
                aba_with_base_force(&m, &mut d, &q, &qd, &tau, ExternalForces::None).unwrap_err(),
                want
            );
            assert_eq!(d.qdd, before);
        }
        let short = [0.1, 0.2];
        let e = aba(&m, &mut d, &good, &short, &good, ExternalForces::None).unwrap_err();
        assert_eq!(e, Error::SizeMismatch { what: "qd", expected: 3, got: 2 });
        let long = [Force::ZERO; 4];
        for fe in [ExternalForces::World(&long), ExternalForces::Body(&f[..2])] {
            assert!(short_chain_fd(&m, &mut d, &good, &good, &good, fe, false).is_none());
            let e = aba_with_base_force(&m, &mut d, &good, &good, &good, fe).unwrap_err();
            assert!(matches!(e, Error::SizeMismatch { what: "external forces", expected: 3, .. }), "{e}");
        }
        let mut bad = f;
        bad[1].fy = Real::NAN;
        let e = aba(&m, &mut d, &good, &good, &good, ExternalForces::World(&bad)).unwrap_err();
        assert_eq!(e, Error::NonFinite { what: "external force", at: Location::Index(1) });
        assert_eq!(d.qdd, before);
    }

    /// A chain the kernel does not take (longer, or with a rotated placement) goes by the passes.
    #[test]
    fn kernel_scope() {
        let long = models::revolute_chain(SHORT_FD + 1);
        let z = vec![0.1; SHORT_FD + 1];
        assert!(
            short_chain_fd(&long, &mut Data::new(&long), &z, &z, &z, ExternalForces::None, false).is_none()
        );
        let mut b = ModelBuilder::new();
        b.add_body(
            "a",
            "world",
            JointSpec::revolute("j1").at_pose(0.0, 0.0, 0.3),
            Inertia::new(1.0, [0.1, 0.0], 0.01),
        )
        .unwrap();
        let rotated = b.build().unwrap();
        assert!(
            short_chain_fd(
                &rotated,
                &mut Data::new(&rotated),
                &[0.1],
                &[0.0],
                &[0.0],
                ExternalForces::None,
                false
            )
            .is_none()
        );
    }
}
