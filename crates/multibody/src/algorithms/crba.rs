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
//!    For a serial chain (`parent(i) = i - 1`) the ancestors of i are 1..i-1 and the
//!    descendants i+1..n, so column i of H is two contiguous loops over the arrays
//!    (`S^w_j . F_i` above the diagonal, `S^w_i . F_k` below it) that vectorise, with no
//!    mirroring pass; a branched tree walks the parent array and writes only the entries
//!    between a body and its ancestors (the others are zero from `Data::new`).
//!
//! A short chain runs the poses and all three steps in one function on fixed-size arrays
//! (`crba_chain_fixed`), where the separate passes would spend as much on their set-up as on
//! the arithmetic: up to 8 joints when they are all revolute on unrotated placements, which
//! takes each body's angle as the sum of the joint angles, with the axes and `F_i` written out
//! for revolute joints (`revolute_chain_fixed`); up to 4 joints otherwise.
//!
//! Cost: O(n d) for a tree of depth d (O(n^2) for a chain). [`crba_rows`] gives selected rows
//! in O(n) each from world-frame composites (what the balance model needs: rows 0 and 1).

use crate::algorithms::kinematics::{poses, x_up_from};
use crate::data::{Data, Poses};
use crate::error::{Error, Result, check_vec};
use crate::joint::JointType;
use crate::model::Model;
use crate::spatial::{Force, Inertia, Motion, Real, Transform, fma, trig};
use nalgebra::DMatrix;

/// Composite inertias `data.i_c` (body coordinates) for poses already computed.
#[inline]
pub(crate) fn composites(model: &Model, data: &mut Data) {
    data.i_c[..model.nb].copy_from_slice(&model.inertia);
    for i in (1..model.nb).rev() {
        let p = model.parent[i];
        if p != 0 {
            let up = data.i_c[i].transform_to_parent(&data.x_up[i]);
            data.i_c[p] += up;
        }
    }
}

/// `H(q)` into `data.h` (full symmetric matrix); also leaves the poses (`x_up`, `x_world`) and
/// the composite inertias in world coordinates (`data.i_c_world`).
pub fn crba<'a>(model: &Model, data: &'a mut Data, q: &[Real]) -> Result<&'a DMatrix<Real>> {
    let n = model.nv();
    // a short chain (the topology says so) with a finite q of the right length: the fused
    // pass, which checks q itself on its fixed-size arrays (cheaper than the general checks);
    // anything else, bad input included, goes on to them
    if model.topology.chain && (1..SMALL_FUSED).contains(&n) && FUSED[n - 1](model, data, q) {
        return Ok(&data.h);
    }
    check_vec("q", q, n)?;
    poses(model, data, q);
    crba_unchecked(model, data);
    Ok(&data.h)
}

/// Below this many joints a chain's [`crba`] runs [`crba_chain_fixed`], which on revolute chains
/// measured faster than the separate passes up to 8 joints and slower from 10 (docs/benchmarks.md).
const SMALL_FUSED: usize = 9;

/// Below this many joints a chain that is not all revolute on unrotated placements runs the
/// passes' arithmetic in [`crba_chain_fixed`], which measured faster than the separate passes up
/// to 4 joints, even at 5 and slower at 6 (docs/benchmarks.md).
const SMALL_COMPOSED: usize = 5;

/// One [`crba_chain_fixed`] instance per size below [`SMALL_FUSED`] (index N - 1).
type FusedFn = fn(&Model, &mut Data, &[Real]) -> bool;
const FUSED: [FusedFn; SMALL_FUSED - 1] = [
    crba_chain_fixed::<1>,
    crba_chain_fixed::<2>,
    crba_chain_fixed::<3>,
    crba_chain_fixed::<4>,
    crba_chain_fixed::<5>,
    crba_chain_fixed::<6>,
    crba_chain_fixed::<7>,
    crba_chain_fixed::<8>,
];

/// The whole CRBA of a chain of N < [`SMALL_FUSED`] joints in one function on fixed-size
/// arrays: the poses, the inward pass and the entries of [`poses`] and [`crba_unchecked`], with
/// every intermediate in local arrays and every bound known at compile time, and the same
/// results written into `data` (poses, world composites, H; the axes and `F_i` stay in
/// registers). A chain whose joints are all revolute on placements without rotation (the
/// usual planar linkage) takes [`revolute_chain_fixed`]; any other chain below
/// [`SMALL_COMPOSED`] joints the same arithmetic as the passes, in the same order.
///
/// It also makes the checks of `crba` on its arrays: `false` (and nothing written) when the
/// model is not a chain, `q` has not N entries or an angle is not finite (or out of the sine
/// kernel's range), or the chain is not revolute from [`SMALL_COMPOSED`] joints up, for the
/// general path to take (and report) it.
///
/// Why: at such sizes the separate passes spend as much on their set-up (slice bounds, calls,
/// loop control) as on the arithmetic, and the general checks (the length and finiteness of
/// `q`, whether the model is a chain) weigh on a short CRBA (measured in docs/benchmarks.md). Its
/// twins are the tests `fused_chain_matches_the_passes` and
/// `fused_chain_refuses_what_the_passes_refuse` below.
#[inline(never)]
fn crba_chain_fixed<const N: usize>(model: &Model, data: &mut Data, q: &[Real]) -> bool {
    fn tail<T, const N: usize>(v: &[T]) -> Option<&[T; N]> {
        v.get(1..).and_then(|v| v.first_chunk::<N>())
    }
    fn tail_mut<T, const N: usize>(v: &mut [T]) -> Option<&mut [T; N]> {
        v.get_mut(1..).and_then(|v| v.first_chunk_mut::<N>())
    }
    let (Ok(q), Some(joint), Some(x_tree), Some(inertia), Some(arm)) = (
        <&[Real; N]>::try_from(q),
        tail::<_, N>(&model.joint_type),
        tail::<_, N>(&model.x_tree),
        tail::<_, N>(&model.inertia),
        tail::<_, N>(&model.armature),
    ) else {
        return false;
    };
    debug_assert_eq!(data.x_world[0], Transform::IDENTITY, "the base's pose is the world's");
    // new poses from here (a refusal below leaves stale tokens stale: harmless)
    let _ = data.new_poses();
    let (Some(x_up), Some(x_world)) = (tail_mut::<_, N>(&mut data.x_up), tail_mut::<_, N>(&mut data.x_world))
    else {
        return false;
    };
    if model.topology.unrotated_revolute
        && let Some(&sign) = model.topology.signs.first_chunk::<N>()
    {
        return revolute_chain_fixed(
            sign,
            q,
            x_tree,
            inertia,
            arm,
            x_up,
            x_world,
            &mut data.i_c_world,
            &mut data.h,
        );
    }
    // other chains: the passes' arithmetic, fused only where that was measured faster
    if N >= SMALL_COMPOSED || !q.iter().all(|x| x.is_finite()) {
        return false;
    }
    let (mut sq, mut cq) = ([0.0; N], [0.0; N]);
    trig::sin_cos_slice(q, &mut sq, &mut cq);
    let mut xw = [Transform::IDENTITY; N];
    let mut prev = Transform::IDENTITY;
    for i in 0..N {
        let x = x_up_from(joint[i], q[i], sq[i], cq[i], &x_tree[i]);
        prev = x.compose(&prev);
        x_up[i] = x;
        xw[i] = prev;
    }
    *x_world = xw;
    let ([mut s0, mut s1, mut s2], [mut f0, mut f1, mut f2]) = ([[0.0; N]; 3], [[0.0; N]; 3]);
    let mut icw = [Inertia::ZERO; N];
    let mut acc = Inertia::ZERO;
    for k in (0..N).rev() {
        let (s, f) = chain_inward_step(&mut acc, &inertia[k], joint[k], &xw[k]);
        icw[k] = acc;
        (s0[k], s1[k], s2[k]) = (s.w, s.vx, s.vy);
        (f0[k], f1[k], f2[k]) = (f.n, f.fx, f.fy);
    }
    if let Some(out) = tail_mut::<_, N>(&mut data.i_c_world) {
        *out = icw;
    }
    data.i_c_world[0] = Inertia::ZERO;
    entries_fixed::<N>(data.h.as_mut_slice(), [&s0, &s1, &s2], [&f0, &f1, &f2], arm);
    true
}

/// [`crba_chain_fixed`] when every joint is revolute on a placement without rotation: the
/// same results (to rounding) by arithmetic written for that case.
///
/// 1. Body i's angle is the sum of the joint angles up to i (signed by the joints' senses),
///    so the rotations come from one block of sines and cosines of those sums, and no body
///    waits for the product of its parent's rotation;
/// 2. with the axis through the body origin `p`, `S^w = sigma [1, p_y, -p_x]`, so
///    `F = I^c S^w` is four multiply-adds on the composite (mass, first moment, inertia about
///    the world origin), and `H_rc = S^w_r . F_c` two: computed with every sigma = 1 (the
///    matrix of the same chain with counterclockwise joints), then rows and columns of
///    clockwise joints negated, `H = D H+ D` with `D = diag(sigma)`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn revolute_chain_fixed<const N: usize>(
    sign: [Real; N],
    q: &[Real; N],
    x_tree: &[Transform; N],
    inertia: &[Inertia; N],
    arm: &[Real; N],
    x_up: &mut [Transform; N],
    x_world: &mut [Transform; N],
    i_c_world: &mut [Inertia],
    h: &mut DMatrix<Real>,
) -> bool {
    let (mut theta, mut a) = ([0.0; N], 0.0);
    for i in 0..N {
        a += sign[i] * q[i];
        theta[i] = a;
    }
    // an angle out of the kernel's range (or not finite: a non-finite q_i makes theta_i so):
    // nothing written, the general path takes it
    let Some((sw, cw)) = trig::sin_cos_in_range(&theta) else {
        return false;
    };
    let mut xw = [Transform::IDENTITY; N];
    let mut prev = Transform::IDENTITY;
    for i in 0..N {
        // the parent's origin added last: each body waits for one addition on its parent
        let t = prev.inv_rotate(x_tree[i].r);
        let x = Transform { c: cw[i], s: sw[i], r: [prev.r[0] + t[0], prev.r[1] + t[1]] };
        // the joint's own rotation (by theta_i - theta_(i-1)) from the two bodies'
        x_up[i] = Transform {
            c: fma(x.c, prev.c, x.s * prev.s),
            s: fma(x.s, prev.c, -(x.c * prev.s)),
            r: x_tree[i].r,
        };
        xw[i] = x;
        prev = x;
    }
    *x_world = xw;
    let (mut f0, mut f1, mut f2) = ([0.0; N], [0.0; N], [0.0; N]);
    let mut icw = [Inertia::ZERO; N];
    let mut acc = Inertia::ZERO;
    for k in (0..N).rev() {
        acc += inertia[k].transform_to_parent(&xw[k]);
        icw[k] = acc;
        let [x, y] = xw[k].r;
        // F+ = I^c [1, y, -x]
        f0[k] = fma(-acc.h[0], x, fma(-acc.h[1], y, acc.i_o));
        f1[k] = fma(acc.m, y, -acc.h[1]);
        f2[k] = fma(-acc.m, x, acc.h[0]);
    }
    if let Some((first, rest)) = i_c_world.split_first_mut()
        && let Some(out) = rest.first_chunk_mut::<N>()
    {
        (*first, *out) = (Inertia::ZERO, icw);
    }
    let Some(h) = h.as_mut_slice().as_chunks_mut::<N>().0.first_chunk_mut::<N>() else {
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

/// One body of a chain's inward pass (steps 1 and 2 of the module documentation): the
/// composite `acc` of the bodies below gains this body's inertia in world coordinates (`x` its
/// world pose); returns the joint axis `S^w` and `F = I^c S^w`.
#[inline(always)]
fn chain_inward_step(
    acc: &mut Inertia,
    inertia: &Inertia,
    joint: JointType,
    x: &Transform,
) -> (Motion, Force) {
    *acc += inertia.transform_to_parent(x);
    let s = joint.world_s(x);
    (s, acc.mul_motion(&s))
}

/// CRBA with poses already computed (see the module documentation).
#[inline]
pub(crate) fn crba_unchecked(model: &Model, data: &mut Data) {
    let nb = model.nb;
    let n = model.nv();
    let chain = model.is_chain();
    // 1 and 2 in one inward pass: `i_c_world[i]` first collects the children's composites,
    // then gets body i's own inertia in world coordinates (no transform left in the sum)
    // local slices of the disjoint fields: their pointers stay in registers through the loop
    let icw = &mut data.i_c_world[..nb];
    let x_world = &data.x_world[..nb];
    let (parent, inertia, joint) = (&model.parent[..nb], &model.inertia[..nb], &model.joint_type[..nb]);
    let [s0, s1, s2] = &mut data.crba_s;
    let [f0, f1, f2] = &mut data.crba_f;
    let n1 = nb - 1;
    let (s0, s1, s2, f0, f1, f2) =
        (&mut s0[..n1], &mut s1[..n1], &mut s2[..n1], &mut f0[..n1], &mut f1[..n1], &mut f2[..n1]);
    if chain {
        // a chain: the composite of the body below in registers, every slice cut to the
        // loop's length. The tree loop below does the same for chains, but with the parent
        // array, its bounds checks and the composites' reset, which measured slower on chains.
        icw[0] = Inertia::ZERO;
        let (icw, x_world, inertia, joint) = (&mut icw[1..], &x_world[1..], &inertia[1..], &joint[1..]);
        let mut acc = Inertia::ZERO;
        for k in (0..n1).rev() {
            let (s, f) = chain_inward_step(&mut acc, &inertia[k], joint[k], &x_world[k]);
            icw[k] = acc;
            (s0[k], s1[k], s2[k]) = (s.w, s.vx, s.vy);
            (f0[k], f1[k], f2[k]) = (f.n, f.fx, f.fy);
        }
    } else {
        // a tree: a composite goes to its parent in registers when the parent is the next
        // body of the pass (along every chain segment of the tree), through memory otherwise,
        // so that the chains do not wait on a store and its reload per body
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
    // 3. the entries
    let [s0, s1, s2] = &data.crba_s;
    let [f0, f1, f2] = &data.crba_f;
    let (s0, s1, s2, f0, f1, f2) = (&s0[..n], &s1[..n], &s2[..n], &f0[..n], &f1[..n], &f2[..n]);
    let h = data.h.as_mut_slice();
    if chain {
        chain_entries(h, s0, s1, s2, f0, f1, f2, &model.armature[1..]);
    } else {
        // entries between bodies on different branches are structurally zero: they are zero
        // from `Data::new` and no algorithm writes them, so they are not written here (as
        // Pinocchio's CRBA leaves `Data::M`'s): zeroing them every call measured slower on the biped.
        debug_assert!(
            structural_zeros_kept(model, h),
            "data.h has a nonzero entry between bodies on different branches: H's structural zeros \
             are set by Data::new and not rewritten by crba, so write into a copy of data.h"
        );
        let (parent, armature) = (&model.parent[..nb], &model.armature[..nb]);
        for i in 1..nb {
            let c = i - 1;
            let (fa, fb, fc) = (f0[c], f1[c], f2[c]);
            // column c (as long as the axes, so one bounds check serves both) and, before it,
            // the columns of the ancestors, whose row c gets the same entries
            let (before, rest) = h.split_at_mut(c * n);
            let col = &mut rest[..n];
            col[c] = fma(s0[c], fa, fma(s1[c], fb, s2[c] * fc)) + armature[i];
            let mut j = parent[i];
            while j != 0 {
                let r = j - 1;
                let v = fma(s0[r], fa, fma(s1[r], fb, s2[r] * fc));
                col[r] = v;
                before[c + r * n] = v;
                j = parent[j];
            }
        }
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

/// Below this many joints [`chain_entries`] takes the straight-line code of [`entries_fixed`]:
/// up to here the columns are too short for the vector loops (4 lanes, unrolled twice) to
/// leave their scalar remainders, and their set-up per column costs more than the entries
/// (instruction counts in docs/benchmarks.md).
const SMALL: usize = 16;

/// One [`entries_fixed`] instance per size below [`SMALL`] (index N - 1).
type EntriesFn = fn(&mut [Real], [&[Real]; 3], [&[Real]; 3], &[Real]);
const FIXED: [EntriesFn; SMALL - 1] = [
    entries_fixed::<1>,
    entries_fixed::<2>,
    entries_fixed::<3>,
    entries_fixed::<4>,
    entries_fixed::<5>,
    entries_fixed::<6>,
    entries_fixed::<7>,
    entries_fixed::<8>,
    entries_fixed::<9>,
    entries_fixed::<10>,
    entries_fixed::<11>,
    entries_fixed::<12>,
    entries_fixed::<13>,
    entries_fixed::<14>,
    entries_fixed::<15>,
];

/// The entries of H for a serial chain, column by column, all of them (no mirroring pass):
/// column c holds `S^w_j . F_c` for the ancestors j < c and `S^w_c . F_k` for the
/// descendants k > c, two contiguous 3-term loops over the structure-of-arrays.
///
/// Not inlined on purpose: as arguments the slices are known not to overlap, so these loops
/// vectorise; inlined into `crba_unchecked`, where all of them are borrowed from `Data`, the
/// compiler cannot prove that and emits alias checks and a scalar fallback around
/// bounds-checked blocks (docs/benchmarks.md). The twin of this kernel is the
/// plain definition in the test below.
#[inline(never)]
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
    if n < SMALL {
        // a few entries: straight-line code beats setting up vector loops per column
        FIXED[n - 1](h, [s0, s1, s2], [f0, f1, f2], armature);
        return;
    }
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

/// [`chain_entries`] for a chain of N < [`SMALL`] joints on fixed-size arrays: every bound is known at
/// compile time, so the loops unroll into straight-line code without bounds checks (fewer
/// instructions than the same loops over slices). Each entry above the diagonal is
/// computed once and stored on both sides.
#[inline(always)]
fn entries_fixed<const N: usize>(h: &mut [Real], s: [&[Real]; 3], f: [&[Real]; 3], armature: &[Real]) {
    fn arrays<const N: usize>(v: [&[Real]; 3]) -> [Option<&[Real; N]>; 3] {
        v.map(|x| x.first_chunk::<N>())
    }
    let (Some(h), [Some(s0), Some(s1), Some(s2)], [Some(f0), Some(f1), Some(f2)], Some(arm)) = (
        h.as_chunks_mut::<N>().0.first_chunk_mut::<N>(),
        arrays::<N>(s),
        arrays::<N>(f),
        armature.first_chunk::<N>(),
    ) else {
        return;
    };
    for c in 0..N {
        for r in 0..c {
            let v = fma(s0[r], f0[c], fma(s1[r], f1[c], s2[r] * f2[c]));
            h[c][r] = v;
            h[r][c] = v;
        }
        h[c][c] = fma(s0[c], f0[c], fma(s1[c], f1[c], s2[c] * f2[c])) + arm[c];
    }
}

/// Selected rows of `H(q)` without forming the rest: `out` (rows.len() x nv) gets row `rows[k]`
/// (a q index) in its row k. Each row costs O(n) after one O(n) pass for the composite inertias.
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

/// What the rows of [`crba_rows`] are made of, per body `i`, in world coordinates: the joint
/// axis `S^w_i`, the composite inertia `I^c_i` of the subtree at `i`, and `F_i = I^c_i S^w_i`
/// (so that `H_ij = S^w_i . F_j` for `i` an ancestor of `j`); with the `Data` they were computed
/// in, whose poses (and velocities, after [`crate::forward_kinematics_vel`]) they are at.
#[derive(Debug)]
pub struct Composites<'a> {
    data: &'a Data,
}

impl<'a> Composites<'a> {
    /// The joint axis of body `i` in world coordinates.
    #[inline]
    pub fn axis_world(&self, i: usize) -> Motion {
        self.data.s_world[i]
    }

    /// `F_i = I^c_i S^w_i`, world coordinates.
    #[inline]
    pub fn force_world(&self, i: usize) -> Force {
        self.data.f_world[i]
    }

    /// The composite inertia of the subtree at body `i`, world coordinates.
    #[inline]
    pub fn composite_world(&self, i: usize) -> Inertia {
        self.data.i_c[i].transform_to_parent(&self.data.x_world[i])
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

fn rows_unchecked(model: &Model, data: &mut Data, rows: &[usize], out: &mut DMatrix<Real>) {
    composites(model, data);
    world_axes(model, data);
    for (k, &r) in rows.iter().enumerate() {
        row_unchecked(model, data, r + 1, out, k);
    }
}

/// `s_world` and `f_world` from poses and composites.
#[inline]
pub(crate) fn world_axes(model: &Model, data: &mut Data) {
    for i in 1..model.nb {
        let jt = model.joint_type[i];
        let x = data.x_world[i];
        data.s_world[i] = jt.world_s(&x);
        data.f_world[i] = x.inv_apply_force(&jt.inertia_s(&data.i_c[i]));
    }
}

/// Row of body `b` into row `k` of `out`, from `s_world`/`f_world`.
#[inline]
pub(crate) fn row_unchecked(model: &Model, data: &mut Data, b: usize, out: &mut DMatrix<Real>, k: usize) {
    for j in 1..b {
        out[(k, j - 1)] = 0.0;
        data.in_subtree[j] = false;
    }
    data.in_subtree[b] = true;
    out[(k, b - 1)] = data.s_world[b].dot(&data.f_world[b]) + model.armature[b];
    for j in b + 1..model.nb {
        let inside = data.in_subtree[model.parent[j]];
        data.in_subtree[j] = inside;
        out[(k, j - 1)] = if inside { data.s_world[b].dot(&data.f_world[j]) } else { 0.0 };
    }
    let mut j = model.parent[b];
    while j != 0 {
        out[(k, j - 1)] = data.s_world[j].dot(&data.f_world[b]);
        j = model.parent[j];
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

    /// The fused small-chain CRBA against the separate passes it replaces: the same H, poses
    /// and composites. With a prismatic joint or a rotated placement (`mixed_chain`) it is the
    /// same arithmetic, so to the last bit for the poses; on a revolute chain the bodies'
    /// rotations come from the summed angles, one more rounding of the angle, so to 1e-15.
    #[test]
    fn fused_chain_matches_the_passes() {
        let mut worst_h: Real = 0.0;
        for n in 1..SMALL_FUSED {
            for (model, summed) in [(mixed_chain(n), false), (revolute_chain(n), true)] {
                assert_eq!(model.topology().is_unrotated_revolute(), summed, "n {n}: which poses");
                let (mut fused, mut passes) = (Data::new(&model), Data::new(&model));
                for t in 0..20 {
                    let q: Vec<Real> =
                        (0..n).map(|k| (1.7 * t as Real + 0.9 * k as Real).sin() * 2.5).collect();
                    crba(&model, &mut fused, &q).expect("crba");
                    poses(&model, &mut passes, &q);
                    crba_unchecked(&model, &mut passes);
                    // the poses and composites: the same bits (the passes' arithmetic), or
                    // within 16 roundings of their scale (the summed angles, up to 8 bodies
                    // deep); H: within 8 roundings of its largest entry (its small entries are
                    // differences)
                    let tol: Real = if summed { 16.0 * Real::EPSILON } else { 0.0 };
                    let h_max = passes.h.iter().fold(0.0, |m: Real, x| m.max(x.abs()));
                    for (a, b) in fused.h.iter().zip(passes.h.iter()) {
                        worst_h = worst_h.max((a - b).abs() / h_max);
                        assert!((a - b).abs() <= 8.0 * Real::EPSILON * h_max, "n {n}: H {a} against {b}");
                    }
                    for i in 0..model.nb {
                        let (xa, xb) = (fused.x_up[i], passes.x_up[i]);
                        let (wa, wb) = (fused.x_world[i], passes.x_world[i]);
                        let (ia, ib) = (fused.i_c_world[i], passes.i_c_world[i]);
                        // each quantity against the scale of its own kind (a pose's rotation
                        // and origin, a composite's largest component)
                        let ic_scale = ib.m.max(ib.h[0].abs()).max(ib.h[1].abs()).max(ib.i_o.abs());
                        for (a, b, scale) in [
                            (xa.c, xb.c, 1.0),
                            (xa.s, xb.s, 1.0),
                            (xa.r[0], xb.r[0], 1.0 + xb.r[0].abs().max(xb.r[1].abs())),
                            (xa.r[1], xb.r[1], 1.0 + xb.r[0].abs().max(xb.r[1].abs())),
                            (wa.c, wb.c, 1.0),
                            (wa.s, wb.s, 1.0),
                            (wa.r[0], wb.r[0], 1.0 + wb.r[0].abs().max(wb.r[1].abs())),
                            (wa.r[1], wb.r[1], 1.0 + wb.r[0].abs().max(wb.r[1].abs())),
                            (ia.m, ib.m, ic_scale),
                            (ia.h[0], ib.h[0], ic_scale),
                            (ia.h[1], ib.h[1], ic_scale),
                            (ia.i_o, ib.i_o, ic_scale),
                        ] {
                            assert!(
                                (a - b).abs() <= tol * scale,
                                "n {n}, body {i}: {a} against {b} (summed {summed})"
                            );
                        }
                    }
                }
            }
        }
        eprintln!("fused CRBA against the passes: H within {worst_h:.1e} of its largest entry");
    }

    /// Bad input to the fused pass is the general path's: a wrong length or a non-finite angle
    /// anywhere is a typed error naming it; an angle beyond the sine kernel's range is no
    /// error, and gives the separate passes' H.
    #[test]
    fn fused_chain_refuses_what_the_passes_refuse() {
        for n in 1..SMALL_FUSED {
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

    /// The chain kernel against the definition `H_ij = S^w_min(i,j) . F_max(i,j)` (+ armature
    /// on the diagonal), for sizes around the vector widths.
    #[test]
    fn chain_entries_match_the_definition() {
        for n in 1..19 {
            let v = |k: usize, s: Real| (k as Real * 0.37 + s).sin();
            let s: Vec<Vec<Real>> = (0..3).map(|t| (0..n).map(|k| v(k, t as Real)).collect()).collect();
            let f: Vec<Vec<Real>> = (0..3).map(|t| (0..n).map(|k| v(k, 5.0 + t as Real)).collect()).collect();
            let arm: Vec<Real> = (0..n).map(|k| 0.1 * k as Real).collect();
            let mut h = vec![Real::NAN; n * n];
            chain_entries(&mut h, &s[0], &s[1], &s[2], &f[0], &f[1], &f[2], &arm);
            for c in 0..n {
                for r in 0..n {
                    let (a, d) = (r.min(c), r.max(c));
                    let mut want = s[0][a] * f[0][d] + s[1][a] * f[1][d] + s[2][a] * f[2][d];
                    if r == c {
                        want += arm[c];
                    }
                    let got = h[r + c * n];
                    assert!((got - want).abs() <= 1e-15 * (1.0 + want.abs()), "n {n} ({r}, {c})");
                }
            }
        }
    }
}
