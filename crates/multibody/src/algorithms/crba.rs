//! The joint-space inertia matrix `H(q)` by the composite-rigid-body algorithm.
//!
//! Source: RBDA table 6.2 (and the paper's eq. 46) with planar vectors. RBDA forms the
//! composites in body coordinates and carries `F = I^c_i S_i` up the tree through force
//! transforms; here every quantity is taken to world coordinates once per body, which gives
//! the same numbers (`S_j^T (j_X_i)^* I^c_i S_i = (world S_j) . (world I^c_i S_i)`) with the
//! transform chain replaced by independent 3-term dot products:
//!
//! 1. inward, i = n..1: `I^c_i = (i_X_0)^T I_i i_X_0 + sum of I^c over the children of i`
//!    (body inertia and composites in world coordinates);
//! 2. in the same pass: `S^w_i = 0_X_i S_i`, `F_i = I^c_i S^w_i`, stored as
//!    structure-of-arrays (one array per component);
//! 3. `H_ii = S^w_i . F_i + armature_i`; for every ancestor j of i: `H_ji = H_ij = S^w_j . F_i`.
//!
//! Two kernels, chosen by the model's [`crate::Topology`]:
//!
//! - **any tree** ([`crba_unchecked`]): the poses of [`poses`], one inward pass ([`inward`]:
//!   a composite goes to its parent in registers along every chain segment), and the entries:
//!   a branched tree walks each body's ancestors (a body and its child numbered next in one walk,
//!   which gives both columns) and writes only the entries between a body and its ancestors (the
//!   others are zero from `Data::new`); a serial chain, whose ancestors of i
//!   are 1..i-1 and descendants i+1..n, writes column i as two contiguous loops that vectorise
//!   ([`chain_entries`]: above the diagonal `S^w_j . F_i`, below it `S^w_i . F_k`), which holds
//!   the long chains at their speed.
//! - **a short chain of revolute joints on placements without rotation** (the usual planar
//!   linkage, up to [`SHORT_CHAIN`] joints; [`short_chain`]): the same steps on fixed-size
//!   arrays, with the poses from the summed joint angles
//!   ([`crate::algorithms::kinematics::summed_chain_poses`]); it stays because at these sizes
//!   the passes' set-up (slice bounds, calls, loop control) costs as much as their arithmetic.
//!
//! [`crba_rows`] shares the inward pass and gives selected rows in O(n) each (what the balance
//! model needs: rows 0 and 1). Cost: O(n d) for a tree of depth d (O(n^2) for a chain).

use crate::algorithms::kinematics::{poses, summed_chain_poses};
use crate::data::{Data, Poses};
use crate::error::{Error, Result, check_vec};
use crate::model::Model;
use crate::spatial::{Force, Inertia, Motion, Real, Transform, fma};
use nalgebra::DMatrix;

/// `H(q)` into `data.h` (full symmetric matrix); also leaves the poses (`x_up`, `x_world`) and
/// the composite inertias in world coordinates (`data.i_c_world`).
pub fn crba<'a>(model: &Model, data: &'a mut Data, q: &[Real]) -> Result<&'a DMatrix<Real>> {
    let n = model.nv();
    // a short unrotated revolute chain with a finite q of the right length: the fixed-size
    // kernel, which checks q itself (cheaper than the general checks); anything else, bad input
    // included, goes on to them
    if short_chain_crba(model, data, Some(q)) {
        return Ok(&data.h);
    }
    check_vec("q", q, n)?;
    poses(model, data, q);
    crba_unchecked(model, data);
    Ok(&data.h)
}

/// [`short_chain`] when the topology and the length of `q` call for it: `true` when it wrote
/// the poses (from `q`; with `None`, it takes the current poses in `data`), composites and H,
/// `false` (nothing written but the poses' stamp) otherwise.
#[inline]
pub(crate) fn short_chain_crba(model: &Model, data: &mut Data, q: Option<&[Real]>) -> bool {
    let (t, n) = (&model.topology, model.nv());
    t.chain && t.unrotated_revolute && (1..=SHORT_CHAIN).contains(&n) && SHORT[n - 1](model, data, q)
}

/// The longest chain that [`crba`] gives to [`short_chain`]: the fixed-size kernel up to here,
/// where the passes' set-up outweighs their arithmetic (docs/benchmarks.md, "Measured choices").
pub(crate) const SHORT_CHAIN: usize = 15;

/// One [`short_chain`] instance per length (index N - 1).
type ShortFn = fn(&Model, &mut Data, Option<&[Real]>) -> bool;
const SHORT: [ShortFn; SHORT_CHAIN] = [
    short_chain::<1>,
    short_chain::<2>,
    short_chain::<3>,
    short_chain::<4>,
    short_chain::<5>,
    short_chain::<6>,
    short_chain::<7>,
    short_chain::<8>,
    short_chain::<9>,
    short_chain::<10>,
    short_chain::<11>,
    short_chain::<12>,
    short_chain::<13>,
    short_chain::<14>,
    short_chain::<15>,
];

/// CRBA of a chain of N revolute joints (either sense) on placements without rotation, on
/// fixed-size arrays: the same results as the passes (to rounding), written into `data` (poses,
/// world composites, H). The poses come from `q` by the summed angles, or with `None` from
/// `data` (computed there by the caller, as the CRBA forward dynamics's RNEA does). `false`,
/// and nothing written but the poses' stamp, when `q` has not N entries or a summed angle is
/// not finite or out of the sine kernel's range: the general path takes (and reports) it.
///
/// With the axis through the body origin `p`, `S^w = sigma [1, p_y, -p_x]`, so `F = I^c S^w`
/// is four multiply-adds on the composite (mass, first moment, inertia about the world origin)
/// and `H_rc = S^w_r . F_c` two: computed with every sigma = 1 (the matrix of the same chain
/// with counterclockwise joints), then rows and columns of clockwise joints negated,
/// `H = D H+ D` with `D = diag(sigma)`.
#[inline(never)]
fn short_chain<const N: usize>(model: &Model, data: &mut Data, q: Option<&[Real]>) -> bool {
    fn tail<T, const N: usize>(v: &[T]) -> Option<&[T; N]> {
        v.get(1..).and_then(|v| v.first_chunk::<N>())
    }
    let (Some(x_tree), Some(inertia), Some(arm), Some(sign)) = (
        tail::<_, N>(&model.x_tree),
        tail::<_, N>(&model.inertia),
        tail::<_, N>(&model.armature),
        model.topology.signs.first_chunk::<N>(),
    ) else {
        return false;
    };
    let mut xw = [Transform::IDENTITY; N];
    match q.map(<&[Real; N]>::try_from) {
        Some(Ok(q)) => {
            if summed_chain_poses(data, None, sign, q, x_tree, &mut xw).is_none() {
                return false;
            }
        }
        Some(Err(_)) => return false,
        None => match tail::<_, N>(&data.x_world) {
            Some(x) => xw = *x,
            None => return false,
        },
    }
    let c = chain_composites(inertia, &xw);
    let [f0, f1, f2] = &c.f;
    if let Some((first, rest)) = data.i_c_world.split_first_mut()
        && let Some(out) = rest.first_chunk_mut::<N>()
    {
        (*first, *out) = (Inertia::ZERO, c.composite);
    }
    let Some(h) = data.h.as_mut_slice().as_chunks_mut::<N>().0.first_chunk_mut::<N>() else {
        return false;
    };
    let clockwise = sign.iter().any(|&s| s < 0.0);
    // S+_r . F+_c with S+_r = [1, y_r, -x_r]
    let entry = |r: usize, c: usize| {
        let [x, y] = xw[r].r;
        fma(y, f1[c], fma(-x, f2[c], f0[c]))
    };
    for c in 0..N {
        for r in 0..c {
            let mut v = entry(r, c);
            if clockwise {
                v *= sign[r] * sign[c];
            }
            h[c][r] = v;
            h[r][c] = v;
        }
        h[c][c] = entry(c, c) + arm[c];
    }
    true
}

/// What the inward pass of a short unrotated revolute chain gives, in world coordinates about
/// the world origin (index `i - 1` for body i): the bodies' inertias, the composites, and the
/// components of `F+_i = I^c_i [1, y_i, -x_i]` (the joint axis with sigma = 1).
pub(crate) struct ChainComposites<const N: usize> {
    pub(crate) world: [Inertia; N],
    pub(crate) composite: [Inertia; N],
    pub(crate) f: [[Real; N]; 3],
}

/// The inward pass of the short-chain kernels at the world poses `xw` (bodies 1..=N).
#[inline(always)]
pub(crate) fn chain_composites<const N: usize>(
    inertia: &[Inertia; N],
    xw: &[Transform; N],
) -> ChainComposites<N> {
    let mut c =
        ChainComposites { world: [Inertia::ZERO; N], composite: [Inertia::ZERO; N], f: [[0.0; N]; 3] };
    let mut acc = Inertia::ZERO;
    for k in (0..N).rev() {
        let iw = inertia[k].transform_to_parent(&xw[k]);
        c.world[k] = iw;
        acc += iw;
        c.composite[k] = acc;
        let [x, y] = xw[k].r;
        c.f[0][k] = fma(-acc.h[0], x, fma(-acc.h[1], y, acc.i_o));
        c.f[1][k] = fma(acc.m, y, -acc.h[1]);
        c.f[2][k] = fma(-acc.m, x, acc.h[0]);
    }
    c
}

/// CRBA with poses already computed (see the module documentation).
#[inline]
pub(crate) fn crba_unchecked(model: &Model, data: &mut Data) {
    inward(model, data);
    let n = model.nv();
    let [s0, s1, s2] = &data.crba_s;
    let [f0, f1, f2] = &data.crba_f;
    let (s0, s1, s2, f0, f1, f2) = (&s0[..n], &s1[..n], &s2[..n], &f0[..n], &f1[..n], &f2[..n]);
    let h = data.h.as_mut_slice();
    if model.topology.chain {
        chain_entries(h, s0, s1, s2, f0, f1, f2, &model.armature[1..]);
        return;
    }
    // entries between bodies on different branches are structurally zero: they are zero from
    // `Data::new` and no algorithm writes them, so they are not written here (as Pinocchio's
    // CRBA leaves `Data::M`'s)
    debug_assert!(
        structural_zeros_kept(model, h),
        "data.h has a nonzero entry between bodies on different branches: H's structural zeros \
         are set by Data::new and not rewritten by crba, so write into a copy of data.h"
    );
    let (parent, armature) = (&model.parent[..model.nb], &model.armature[..model.nb]);
    // a body whose child is numbered next shares its walk with that child (the child's ancestors
    // are the body's and the body itself): one walk gives both columns, the mirrored entries of
    // both land side by side in each ancestor's column
    let mut i = 1;
    while i < model.nb {
        let c = i - 1;
        let (before, rest) = h.split_at_mut(c * n);
        let (fa, fb, fc) = (f0[c], f1[c], f2[c]);
        let d = fma(s0[c], fa, fma(s1[c], fb, s2[c] * fc)) + armature[i];
        if i + 1 < model.nb && parent[i + 1] == i {
            let (col, next) = rest[..2 * n].split_at_mut(n);
            let (ga, gb, gc) = (f0[i], f1[i], f2[i]);
            col[c] = d;
            next[i] = fma(s0[i], ga, fma(s1[i], gb, s2[i] * gc)) + armature[i + 1];
            let e = fma(s0[c], ga, fma(s1[c], gb, s2[c] * gc));
            next[c] = e;
            col[i] = e;
            let mut j = parent[i];
            while j != 0 {
                let r = j - 1;
                let (a, b, z) = (s0[r], s1[r], s2[r]);
                let v = fma(a, fa, fma(b, fb, z * fc));
                let w = fma(a, ga, fma(b, gb, z * gc));
                col[r] = v;
                next[r] = w;
                let row = &mut before[c + r * n..][..2];
                row[0] = v;
                row[1] = w;
                j = parent[j];
            }
            i += 2;
        } else {
            let col = &mut rest[..n];
            col[c] = d;
            let mut j = parent[i];
            while j != 0 {
                let r = j - 1;
                let v = fma(s0[r], fa, fma(s1[r], fb, s2[r] * fc));
                col[r] = v;
                before[c + r * n] = v;
                j = parent[j];
            }
            i += 1;
        }
    }
}

/// The entries of H for a serial chain, column by column, all of them (no mirroring pass):
/// column c holds `S^w_j . F_c` for the ancestors j < c and `S^w_c . F_k` for the descendants
/// k > c, two contiguous 3-term loops that vectorise, where a tree walks the parent array.
///
/// Not inlined, and every slice its own argument, on purpose: as arguments the slices are known
/// not to overlap, so these loops vectorise without alias checks; inlined into
/// `crba_unchecked`, where all of them are borrowed from `Data`, the compiler cannot prove that
/// and emits alias checks and a scalar fallback.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn chain_entries(
    h: &mut [Real],
    s0: &[Real],
    s1: &[Real],
    s2: &[Real],
    f0: &[Real],
    f1: &[Real],
    f2: &[Real],
    armature: &[Real],
) {
    let n = s0.len();
    if n == 0 {
        // a model without moving bodies: H is 0 x 0 (and `chunks_exact_mut(0)` would panic)
        return;
    }
    let (s1, s2, f0, f1, f2, armature) = (&s1[..n], &s2[..n], &f0[..n], &f1[..n], &f2[..n], &armature[..n]);
    for (c, col) in h.chunks_exact_mut(n).enumerate() {
        let (above, rest) = col.split_at_mut(c);
        let (diag, below) = rest.split_at_mut(1);
        let (fa, fb, fc) = (f0[c], f1[c], f2[c]);
        let (sa, sb, sc) = (s0[c], s1[c], s2[c]);
        // rows j < c (the ancestors of c): S^w_j . F_c
        for (((o, a), b), d) in above.iter_mut().zip(&s0[..c]).zip(&s1[..c]).zip(&s2[..c]) {
            *o = fma(*a, fa, fma(*b, fb, d * fc));
        }
        diag[0] = fma(sa, fa, fma(sb, fb, sc * fc)) + armature[c];
        // rows k > c (the descendants of c): S^w_c . F_k
        for (((o, a), b), d) in below.iter_mut().zip(&f0[c + 1..]).zip(&f1[c + 1..]).zip(&f2[c + 1..]) {
            *o = fma(sa, *a, fma(sb, *b, sc * d));
        }
    }
}

/// Steps 1 and 2 of the module documentation at the current poses: `data.i_c_world`, and the
/// axes `S^w_i` and `F_i` in `data.crba_s`, `data.crba_f` (index `i - 1`).
#[inline]
pub(crate) fn inward(model: &Model, data: &mut Data) {
    let nb = model.nb;
    // local slices of the disjoint fields: their pointers stay in registers through the loop
    let icw = &mut data.i_c_world[..nb];
    let x_world = &data.x_world[..nb];
    let (parent, inertia, joint) = (&model.parent[..nb], &model.inertia[..nb], &model.joint_type[..nb]);
    let [s0, s1, s2] = &mut data.crba_s;
    let [f0, f1, f2] = &mut data.crba_f;
    let n1 = nb - 1;
    let (s0, s1, s2, f0, f1, f2) =
        (&mut s0[..n1], &mut s1[..n1], &mut s2[..n1], &mut f0[..n1], &mut f1[..n1], &mut f2[..n1]);
    // a composite goes to its parent in registers when the parent is the next body of the pass
    // (along a chain and every chain segment of a tree), through memory otherwise, so that a
    // chain does not wait on a store and its reload per body
    icw.fill(Inertia::ZERO);
    let mut carry = Inertia::ZERO;
    for i in (1..nb).rev() {
        let x = &x_world[i];
        let ic = icw[i] + carry + inertia[i].transform_to_parent(x);
        icw[i] = ic;
        let p = parent[i];
        carry = Inertia::ZERO;
        if p == i - 1 {
            carry = ic;
        } else if p != 0 {
            icw[p] += ic;
        }
        let s: Motion = joint[i].world_s(x);
        let f: Force = ic.mul_motion(&s);
        (s0[i - 1], s1[i - 1], s2[i - 1]) = (s.w, s.vx, s.vy);
        (f0[i - 1], f1[i - 1], f2[i - 1]) = (f.n, f.fx, f.fy);
    }
}

/// Whether every entry of `h` between two bodies on different branches (neither an ancestor of
/// the other) is zero (the debug check of [`crba_unchecked`] on trees).
fn structural_zeros_kept(model: &Model, h: &[Real]) -> bool {
    let n = model.nv();
    (1..model.nb).all(|c| {
        (1..model.nb)
            .all(|r| h[(r - 1) + (c - 1) * n] == 0.0 || model.is_ancestor(r, c) || model.is_ancestor(c, r))
    })
}

/// Selected rows of `H(q)` without forming the rest: `out` (rows.len() x nv) gets row `rows[k]`
/// (a q index) in its row k. Each row costs O(n) after the O(n) inward pass of [`crba`].
/// Returns what the rows are made of ([`Composites`]: per body, in world coordinates, the joint
/// axis, the composite inertia and their product), with the poses it computed.
pub fn crba_rows<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[Real],
    rows: &[usize],
    out: &mut DMatrix<Real>,
) -> Result<Composites<'a>> {
    let n = model.nv();
    check_vec("q", q, n)?;
    check_rows(n, rows, out)?;
    poses(model, data, q);
    rows_unchecked(model, data, rows, out);
    Ok(Composites { data })
}

/// [`crba_rows`] at the poses of the token `poses` (from [`crate::forward_kinematics`] or
/// [`crate::forward_kinematics_vel`] at the intended `q`): skips the joint sines and cosines and
/// the poses. A stale token is refused ([`Error::StalePoses`]).
pub fn crba_rows_at_poses<'a>(
    model: &Model,
    data: &'a mut Data,
    poses: Poses,
    rows: &[usize],
    out: &mut DMatrix<Real>,
) -> Result<Composites<'a>> {
    data.check_poses(poses, "crba_rows_at_poses")?;
    let n = model.nv();
    check_rows(n, rows, out)?;
    rows_unchecked(model, data, rows, out);
    Ok(Composites { data })
}

/// The [`Composites`] alone (CRBA's O(n) inward pass, no row of H) at the poses of the token
/// `poses`, for a caller that forms the entries it needs from them. A stale token is refused
/// ([`Error::StalePoses`]).
pub fn composites_at_poses<'a>(model: &Model, data: &'a mut Data, poses: Poses) -> Result<Composites<'a>> {
    data.check_poses(poses, "composites_at_poses")?;
    inward(model, data);
    Ok(Composites { data })
}

/// What the rows of [`crba_rows`] are made of, per body `i`, in world coordinates: the joint
/// axis `S^w_i`, the composite inertia `I^c_i` of the subtree at `i`, and `F_i = I^c_i S^w_i`
/// (so that `H_ij = S^w_i . F_j` for `i` an ancestor of `j`); with the `Data` they were computed
/// in, whose poses (and velocities, after [`crate::forward_kinematics_vel`]) they are at.
#[derive(Debug)]
pub struct Composites<'a> {
    data: &'a Data,
}

impl<'a> Composites<'a> {
    /// The joint axis of body `i` (1..nb) in world coordinates.
    #[inline]
    pub fn axis_world(&self, i: usize) -> Motion {
        let [s0, s1, s2] = &self.data.crba_s;
        Motion::new(s0[i - 1], s1[i - 1], s2[i - 1])
    }

    /// `F_i = I^c_i S^w_i` of body `i` (1..nb), world coordinates.
    #[inline]
    pub fn force_world(&self, i: usize) -> Force {
        let [f0, f1, f2] = &self.data.crba_f;
        Force::new(f0[i - 1], f1[i - 1], f2[i - 1])
    }

    /// The composite inertia of the subtree at body `i`, world coordinates.
    #[inline]
    pub fn composite_world(&self, i: usize) -> Inertia {
        self.data.i_c_world[i]
    }

    /// The `Data` the rows were computed in.
    #[inline]
    pub fn data(&self) -> &'a Data {
        self.data
    }
}

/// The output's size and the row indices of [`crba_rows`].
fn check_rows(n: usize, rows: &[usize], out: &DMatrix<Real>) -> Result<()> {
    if out.nrows() != rows.len() || out.ncols() != n {
        return Err(Error::SizeMismatch {
            what: "crba_rows output",
            expected: rows.len() * n,
            got: out.len(),
        });
    }
    if let Some(&r) = rows.iter().find(|&&r| r >= n) {
        return Err(Error::IndexOutOfRange { what: "crba_rows row", index: r, len: n });
    }
    Ok(())
}

/// The inward pass, then each row from its ancestors and its subtree.
fn rows_unchecked(model: &Model, data: &mut Data, rows: &[usize], out: &mut DMatrix<Real>) {
    inward(model, data);
    let ([s0, s1, s2], [f0, f1, f2]) = (&data.crba_s, &data.crba_f);
    let axis = |i: usize| Motion::new(s0[i - 1], s1[i - 1], s2[i - 1]);
    let force = |i: usize| Force::new(f0[i - 1], f1[i - 1], f2[i - 1]);
    let in_subtree = &mut data.in_subtree;
    for (k, &r) in rows.iter().enumerate() {
        let b = r + 1;
        let (sb, fb) = (axis(b), force(b));
        out.row_mut(k).fill(0.0);
        out[(k, r)] = sb.dot(&fb) + model.armature[b];
        let mut j = model.parent[b];
        while j != 0 {
            out[(k, j - 1)] = axis(j).dot(&fb);
            j = model.parent[j];
        }
        // the subtree of b: the bodies after it whose parent is in it
        in_subtree[..b].fill(false);
        in_subtree[b] = true;
        for j in b + 1..model.nb {
            let inside = in_subtree[model.parent[j]];
            in_subtree[j] = inside;
            if inside {
                out[(k, j - 1)] = sb.dot(&force(j));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builder::{JointSpec, ModelBuilder};

    /// A chain of `n` bodies on the joints `joint(k)`, with armature.
    fn chain(n: usize, joint: impl Fn(usize) -> JointSpec) -> Model {
        let mut b = ModelBuilder::new();
        let mut parent = "world".to_string();
        for k in 0..n {
            let name = format!("b{k}");
            let joint = JointSpec { armature: 0.01 * k as Real, ..joint(k) };
            let inertia = Inertia::new(1.0 + 0.3 * k as Real, [0.1, 0.02 * k as Real], 0.02);
            b.add_body(&name, &parent, joint, inertia).expect("valid");
            parent = name;
        }
        b.build().expect("valid chain")
    }

    /// A chain of `n` joints of every kind, on rotated placements and with armature.
    fn mixed_chain(n: usize) -> Model {
        chain(n, |k| {
            let joint = match k % 3 {
                0 => JointSpec::revolute(&format!("j{k}")),
                1 => JointSpec::prismatic(&format!("j{k}"), [0.6, 0.8]),
                _ => JointSpec::revolute_cw(&format!("j{k}")),
            };
            joint.at_pose(0.2 + 0.1 * k as Real, -0.05 * k as Real, 0.3 * k as Real - 0.4)
        })
    }

    /// A chain of `n` revolute joints of both senses on placements without rotation, with
    /// armature: the chains whose bodies' angles [`crba_chain_fixed`] takes as sums.
    fn revolute_chain(n: usize) -> Model {
        chain(n, |k| {
            let joint = if k % 2 == 0 {
                JointSpec::revolute(&format!("j{k}"))
            } else {
                JointSpec::revolute_cw(&format!("j{k}"))
            };
            joint.at(0.3 + 0.1 * k as Real, 0.05 * k as Real - 0.02)
        })
    }

    /// The short-chain kernel against the tree kernel it stands in for: the same H, poses and
    /// composites. The bodies' rotations come from the summed angles (one more rounding of the
    /// angle), so to 1e-15; a chain with a prismatic joint or a rotated placement
    /// (`mixed_chain`) is not given to it.
    #[test]
    fn short_chain_matches_the_tree_kernel() {
        let mut worst_h: Real = 0.0;
        for n in 1..=SHORT_CHAIN {
            assert!(!mixed_chain(n).topology().is_unrotated_revolute(), "n {n}: mixed");
            let model = revolute_chain(n);
            assert!(model.topology().is_unrotated_revolute(), "n {n}: revolute");
            let (mut short, mut passes) = (Data::new(&model), Data::new(&model));
            for t in 0..20 {
                let q: Vec<Real> = (0..n).map(|k| (1.7 * t as Real + 0.9 * k as Real).sin() * 2.5).collect();
                assert!(SHORT[n - 1](&model, &mut short, Some(&q)), "n {n}: taken");
                poses(&model, &mut passes, &q);
                crba_unchecked(&model, &mut passes);
                // the poses and composites within 16 roundings of their scale (the summed
                // angles, up to 15 bodies deep); H within 8 roundings of its largest entry (its
                // small entries are differences)
                let tol = 16.0 * Real::EPSILON;
                let h_max = passes.h.iter().fold(0.0, |m: Real, x| m.max(x.abs()));
                for (a, b) in short.h.iter().zip(passes.h.iter()) {
                    worst_h = worst_h.max((a - b).abs() / h_max);
                    assert!((a - b).abs() <= 8.0 * Real::EPSILON * h_max, "n {n}: H {a} against {b}");
                }
                for i in 0..model.nb {
                    let (xa, xb) = (short.x_up[i], passes.x_up[i]);
                    let (wa, wb) = (short.x_world[i], passes.x_world[i]);
                    let (ia, ib) = (short.i_c_world[i], passes.i_c_world[i]);
                    // each quantity against the scale of its own kind (a pose's rotation and
                    // origin, a composite's largest component)
                    let ic_scale = ib.m.max(ib.h[0].abs()).max(ib.h[1].abs()).max(ib.i_o.abs());
                    let r_scale = |x: &Transform| 1.0 + x.r[0].abs().max(x.r[1].abs());
                    for (a, b, scale) in [
                        (xa.c, xb.c, 1.0),
                        (xa.s, xb.s, 1.0),
                        (xa.r[0], xb.r[0], r_scale(&xb)),
                        (xa.r[1], xb.r[1], r_scale(&xb)),
                        (wa.c, wb.c, 1.0),
                        (wa.s, wb.s, 1.0),
                        (wa.r[0], wb.r[0], r_scale(&wb)),
                        (wa.r[1], wb.r[1], r_scale(&wb)),
                        (ia.m, ib.m, ic_scale),
                        (ia.h[0], ib.h[0], ic_scale),
                        (ia.h[1], ib.h[1], ic_scale),
                        (ia.i_o, ib.i_o, ic_scale),
                    ] {
                        assert!((a - b).abs() <= tol * scale, "n {n}, body {i}: {a} against {b}");
                    }
                }
            }
        }
        eprintln!("short-chain CRBA against the tree kernel: H within {worst_h:.1e} of its largest entry");
    }

    /// The short-chain kernel at poses already in `data` (the CRBA forward dynamics's way): the
    /// tree kernel's H at the same poses, within 8 roundings of its largest entry.
    #[test]
    fn short_chain_at_poses_matches_the_tree_kernel() {
        for n in 1..=SHORT_CHAIN {
            let model = revolute_chain(n);
            let (mut short, mut passes) = (Data::new(&model), Data::new(&model));
            for t in 0..10 {
                let q: Vec<Real> = (0..n).map(|k| (0.9 * t as Real - 0.4 * k as Real).cos() * 3.0).collect();
                poses(&model, &mut short, &q);
                assert!(SHORT[n - 1](&model, &mut short, None), "n {n}: taken");
                poses(&model, &mut passes, &q);
                crba_unchecked(&model, &mut passes);
                assert_eq!(short.x_world, passes.x_world, "n {n}: the poses are the caller's");
                let h_max = passes.h.amax();
                assert!((&short.h - &passes.h).amax() <= 8.0 * Real::EPSILON * h_max, "n {n}: H");
            }
        }
    }

    /// Bad input to the short-chain kernel is the general path's: a wrong length or a
    /// non-finite angle anywhere is a typed error naming it; an angle beyond the sine kernel's
    /// range is no error, and gives the tree kernel's H.
    #[test]
    fn short_chain_refuses_what_the_passes_refuse() {
        for n in 1..=SHORT_CHAIN {
            for model in [mixed_chain(n), revolute_chain(n)] {
                let mut data = Data::new(&model);
                let q: Vec<Real> = (0..n).map(|k| 0.3 * k as Real - 0.5).collect();
                let short = &q[..n - 1];
                assert!(matches!(crba(&model, &mut data, short), Err(Error::SizeMismatch { what: "q", .. })));
                for k in 0..n {
                    for bad in [Real::NAN, Real::INFINITY, -Real::INFINITY] {
                        let mut q = q.clone();
                        q[k] = bad;
                        let e = crba(&model, &mut data, &q).unwrap_err();
                        assert!(
                            matches!(&e, Error::NonFinite { what: "q", at: crate::Location::Index(i) } if *i == k),
                            "n {n}: {e}"
                        );
                    }
                    let mut q = q.clone();
                    q[k] = 3e5 + 0.25;
                    let h = crba(&model, &mut data, &q).expect("a large angle").clone();
                    let mut passes = Data::new(&model);
                    poses(&model, &mut passes, &q);
                    crba_unchecked(&model, &mut passes);
                    assert!((h - &passes.h).amax() <= 1e-12, "n {n}: the large angle at {k}");
                }
            }
        }
    }

    /// A tree of `nb - 1` bodies on the parents `parent(i) < i`, with joints of every kind on
    /// rotated placements, and armature.
    fn tree(nb: usize, parent: impl Fn(usize) -> usize) -> Model {
        let mut b = ModelBuilder::new();
        for i in 1..nb {
            let p = parent(i);
            let x = i as Real;
            let joint = match i % 3 {
                0 => JointSpec::revolute(&format!("j{i}")),
                1 => JointSpec::prismatic(&format!("j{i}"), [(0.3 * x).cos(), (0.3 * x).sin()]),
                _ => JointSpec::revolute_cw(&format!("j{i}")),
            };
            let joint = JointSpec {
                armature: 0.01 * x,
                ..joint.at_pose(0.2 + 0.05 * x, 0.1 * (2.0 * x).sin(), 0.7 * x)
            };
            let inertia = Inertia::new(1.0 + 0.2 * (x).sin(), [0.1 * x.cos(), 0.05], 0.02 + 0.01 * x);
            let name = format!("b{i}");
            let parent = if p == 0 { "world".to_string() } else { format!("b{p}") };
            b.add_body(&name, &parent, joint, inertia).expect("valid");
        }
        b.build().expect("valid tree")
    }

    /// The tree kernel against H taken column by column from the inverse dynamics
    /// (`H e_j = rnea(q, 0, e_j) - rnea(q, 0, 0)`), on a chain of every joint kind (its
    /// contiguous columns) and on trees in depth-first and other numberings (the parent walk),
    /// with the structural zeros zero.
    #[test]
    fn tree_kernel_matches_the_inverse_dynamics() {
        type Shape = (&'static str, usize, fn(usize) -> usize);
        let shapes: [Shape; 5] = [
            ("chain", 20, |i| i - 1),
            ("two branches, depth-first", 13, |i| if i == 7 { 1 } else { i - 1 }),
            ("binary, breadth-first", 16, |i| i / 2),
            ("branches on the base", 9, |i| if i % 3 == 1 { 0 } else { i - 1 }),
            ("star", 7, |_| 0),
        ];
        for (name, nb, parent) in shapes {
            let model = tree(nb, parent);
            let n = model.nv();
            let mut data = Data::new(&model);
            let mut rd = Data::new(&model);
            for t in 0..5 {
                let q: Vec<Real> = (0..n).map(|k| (0.7 * t as Real + 1.3 * k as Real).sin() * 2.0).collect();
                let h = crba(&model, &mut data, &q).expect("crba").clone();
                let zero = vec![0.0; n];
                let c: Vec<Real> =
                    crate::rnea(&model, &mut rd, &q, &zero, &zero, crate::ExternalForces::None)
                        .expect("rnea")
                        .iter()
                        .copied()
                        .collect();
                for j in 0..n {
                    let mut e = zero.clone();
                    e[j] = 1.0;
                    let tau = crate::rnea(&model, &mut rd, &q, &zero, &e, crate::ExternalForces::None)
                        .expect("rnea");
                    for i in 0..n {
                        let want = tau[i] - c[i];
                        assert!(
                            (h[(i, j)] - want).abs() <= 1e-12 * (1.0 + want.abs()),
                            "{name}: H[{i}, {j}] {} against {want}",
                            h[(i, j)]
                        );
                        if !model.is_ancestor(i + 1, j + 1) && !model.is_ancestor(j + 1, i + 1) {
                            assert_eq!(h[(i, j)], 0.0, "{name}: a structural zero at ({i}, {j})");
                        }
                    }
                }
            }
        }
    }

    /// H's structural zeros on a tree are left to `Data::new`: a caller's write into one of them
    /// is caught by the debug check (and the same entries, left alone, stay zero through calls).
    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "structural zeros")]
    fn a_write_into_a_structural_zero_is_caught() {
        let model = crate::models::sagittal_biped();
        let mut data = Data::new(&model);
        let n = model.nv();
        let q: Vec<Real> = (0..n).map(|k| 0.1 * k as Real).collect();
        crba(&model, &mut data, &q).expect("crba");
        // the left and the right foot: on different branches
        let (l, r) = (model.body_id("left_foot").unwrap(), model.body_id("right_foot").unwrap());
        assert_eq!(data.h[(l - 1, r - 1)], 0.0);
        data.h[(l - 1, r - 1)] = 1.0;
        let _ = crba(&model, &mut data, &q);
    }
}
