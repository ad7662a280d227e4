//! Tree-sparse factorisation `H = L^T D L` and forward dynamics by CRBA + factor + solve.
//!
//! Source: RBDA section 6.5, table 6.3 (LTDL) with `lambda(i) = parent(i)`. L is unit lower
//! triangular with non-zeros only where H has them (`L_ki != 0` only if i is an ancestor of k),
//! so the factorisation fills nothing in:
//!
//! 1. for k = n..1: for each ancestor i of k: `a = H_ki / H_kk`; for each ancestor j of i
//!    (inclusive): `H_ij -= a H_kj`; `H_ki = a`;
//! 2. solve `L^T D L x = b`: for k = n..1, for each ancestor i of k, `b_i -= L_ki b_k`;
//!    `b /= D`; for k = 1..n, for each ancestor i of k, `b_k -= L_ki b_i`.
//!
//! Cost: O(n d^2) to factor and O(n d) to solve (d the depth); for a chain this is the dense
//! O(n^3 / 6) and O(n^2), for a branched tree much less.

use crate::algorithms::crba::{crba_unchecked, short_chain_crba};
use crate::algorithms::rnea::{ExternalForces, rnea_passes};
use crate::data::Data;
use crate::error::{Error, Result, check_vec};
use crate::model::Model;
use crate::spatial::{Real, fma};
use nalgebra::{DMatrix, DVector};
use wide::f64x4;

/// Factorises `h` in place with the model's tree structure: on return its diagonal holds D and
/// its strict upper triangle holds L transposed (`L_ki` at `(i, k)`, i < k); the strict lower
/// triangle is left as it was. Errors on a non-positive pivot.
///
/// The upper triangle is used because nalgebra stores columns contiguously: row k of L is then
/// one contiguous column, and for a serial chain every update is a contiguous `axpy`.
pub fn ltdl_factor(model: &Model, h: &mut DMatrix<Real>) -> Result<()> {
    let n = model.nv();
    if h.nrows() != n || h.ncols() != n {
        return Err(Error::SizeMismatch { what: "H", expected: n * n, got: h.len() });
    }
    let chain = model.topology.chain;
    let h = h.as_mut_slice();
    if chain {
        return match n {
            1 => factor_fixed::<1>(h),
            2 => factor_fixed::<2>(h),
            3 => factor_fixed::<3>(h),
            4 => factor_fixed::<4>(h),
            5 => factor_fixed::<5>(h),
            6 => factor_fixed::<6>(h),
            7 => factor_fixed::<7>(h),
            _ => factor_chain(h, n),
        };
    }
    for k in (0..n).rev() {
        let hkk = h[k + k * n];
        if !(hkk > 0.0) {
            return Err(Error::SingularInertia { index: k, pivot: hkk });
        }
        {
            let mut i = model.parent[k + 1];
            while i != 0 {
                let ii = i - 1;
                let a = h[ii + k * n] / hkk;
                let mut j = i;
                while j != 0 {
                    let jj = j - 1;
                    h[jj + ii * n] -= a * h[jj + k * n];
                    j = model.parent[j];
                }
                h[ii + k * n] = a;
                i = model.parent[i];
            }
        }
    }
    Ok(())
}

/// The columns of a dense N x N matrix stored column-major (None if `h` is too short).
#[inline(always)]
fn columns<const N: usize>(h: &[Real]) -> Option<&[[Real; N]; N]> {
    h.as_chunks::<N>().0.first_chunk::<N>()
}

/// [`columns`], mutable.
#[inline(always)]
fn columns_mut<const N: usize>(h: &mut [Real]) -> Option<&mut [[Real; N]; N]> {
    h.as_chunks_mut::<N>().0.first_chunk_mut::<N>()
}

/// The one-pivot loop of [`ltdl_factor`] for a chain of N < 8 joints, on a fixed-size array:
/// with every bound known at compile time the loops unroll into straight-line code with no
/// bounds checks and no vector prologues, a fraction of the loops' instructions at small N
/// (docs/benchmarks.md). Same arithmetic as the tree path, so the test below
/// (its twin) covers it too.
#[inline(never)]
pub(crate) fn factor_fixed<const N: usize>(h: &mut [Real]) -> Result<()> {
    let Some(c) = columns_mut::<N>(h) else {
        return Err(Error::SizeMismatch { what: "H", expected: N * N, got: h.len() });
    };
    for k in (0..N).rev() {
        let hkk = c[k][k];
        if !(hkk > 0.0) {
            return Err(Error::SingularInertia { index: k, pivot: hkk });
        }
        let inv = 1.0 / hkk;
        for i in (0..k).rev() {
            let a = c[k][i] * inv;
            for j in 0..=i {
                c[i][j] = fma(-a, c[k][j], c[i][j]);
            }
            c[k][i] = a;
        }
    }
    Ok(())
}

/// [`ltdl_solve`] for a chain of N < 8 joints on a fixed-size array (unrolled, as
/// [`factor_fixed`]; its twin is the general chain loop, compared in the test below).
#[inline(never)]
pub(crate) fn solve_fixed<const N: usize>(l: &[Real], b: &mut [Real]) {
    let (Some(c), Some(b)) = (columns::<N>(l), b.first_chunk_mut::<N>()) else {
        return;
    };
    for k in (1..N).rev() {
        let bk = b[k];
        for i in 0..k {
            b[i] = fma(-c[k][i], bk, b[i]);
        }
    }
    for k in 0..N {
        b[k] /= c[k][k];
    }
    for k in 1..N {
        let mut acc = b[k];
        for i in 0..k {
            acc = fma(-c[k][i], b[i], acc);
        }
        b[k] = acc;
    }
}

/// [`solve_fixed`] for four right-hand sides at once, one in each lane of `b` (the same
/// operations, lane by lane), for a chain of `n` < 8 joints; `b` holds at least `n` entries.
pub(crate) fn solve_chain_lanes(l: &[Real], n: usize, b: &mut [f64x4]) {
    match n {
        1 => solve_fixed_lanes::<1>(l, b),
        2 => solve_fixed_lanes::<2>(l, b),
        3 => solve_fixed_lanes::<3>(l, b),
        4 => solve_fixed_lanes::<4>(l, b),
        5 => solve_fixed_lanes::<5>(l, b),
        6 => solve_fixed_lanes::<6>(l, b),
        7 => solve_fixed_lanes::<7>(l, b),
        _ => {}
    }
}

/// [`solve_chain_lanes`] for one size.
fn solve_fixed_lanes<const N: usize>(l: &[Real], b: &mut [f64x4]) {
    let (Some(c), Some(b)) = (columns::<N>(l), b.first_chunk_mut::<N>()) else {
        return;
    };
    let splat = f64x4::splat;
    for k in (1..N).rev() {
        let bk = b[k];
        for i in 0..k {
            b[i] = splat(c[k][i]).mul_neg_add(bk, b[i]);
        }
    }
    for k in 0..N {
        b[k] /= splat(c[k][k]);
    }
    for k in 1..N {
        let mut acc = b[k];
        for i in 0..k {
            acc = splat(c[k][i]).mul_neg_add(b[i], acc);
        }
        b[k] = acc;
    }
}

/// [`ltdl_factor`] for a serial chain, where H is dense: the same rank-1 updates (step 1 of
/// the module listing with every `i < k` an ancestor of k), applied four pivots at a time (then
/// two, then one). The block's pivots first update the block's own columns, highest first (so
/// that each pivot is ready when its turn comes), then every column `i` left of the block takes
/// the four updates in one pass, `x -= a1 y1 + a2 y2 + a3 y3 + a4 y4`: a quarter of the passes
/// over the columns, four times the arithmetic per load and store of `x`, and one division per
/// pivot instead of one per entry. Its twin is the one-pivot-at-a-time loop of the tree path,
/// which the test below runs on a chain's H. Not inlined: at 8 joints and more its work dwarfs
/// a call, and inlined it changed the code of the small fixed-size paths around it.
#[inline(never)]
fn factor_chain(h: &mut [Real], n: usize) -> Result<()> {
    let pivot = |d: Real, index: usize| {
        if d > 0.0 { Ok(1.0 / d) } else { Err(Error::SingularInertia { index, pivot: d }) }
    };
    let mut k = n;
    while k >= 4 {
        let k4 = k - 4;
        // columns k4..k and the columns left of them are disjoint slices
        let (left, right) = h.split_at_mut(k4 * n);
        let (col4, right) = right.split_at_mut(n);
        let (col3, right) = right.split_at_mut(n);
        let (col2, col1) = right.split_at_mut(n);
        // the block's pivots on the block's columns, rows 0..=column
        let inv1 = pivot(col1[k4 + 3], k4 + 3)?;
        for (col, j) in [(&mut *col2, k4 + 2), (&mut *col3, k4 + 1), (&mut *col4, k4)] {
            let a = col1[j] * inv1;
            axpy_neg(&mut col[..=j], a, &col1[..=j]);
            col1[j] = a;
        }
        let inv2 = pivot(col2[k4 + 2], k4 + 2)?;
        for (col, j) in [(&mut *col3, k4 + 1), (&mut *col4, k4)] {
            let a = col2[j] * inv2;
            axpy_neg(&mut col[..=j], a, &col2[..=j]);
            col2[j] = a;
        }
        let inv3 = pivot(col3[k4 + 1], k4 + 1)?;
        let a = col3[k4] * inv3;
        axpy_neg(&mut col4[..=k4], a, &col3[..=k4]);
        col3[k4] = a;
        let inv4 = pivot(col4[k4], k4)?;
        // then every column left of the block, all four updates in one pass
        for i in (0..k4).rev() {
            let a = [col1[i] * inv1, col2[i] * inv2, col3[i] * inv3, col4[i] * inv4];
            axpy4_neg(
                &mut left[i * n..i * n + i + 1],
                a,
                [&col1[..=i], &col2[..=i], &col3[..=i], &col4[..=i]],
            );
            (col1[i], col2[i], col3[i], col4[i]) = (a[0], a[1], a[2], a[3]);
        }
        k = k4;
    }
    while k >= 2 {
        let (k1, k2) = (k - 1, k - 2);
        // columns k2 and k1 and the columns left of them are disjoint slices
        let (left, right) = h.split_at_mut(k1 * n);
        let (col1, rest) = right.split_at_mut(k1);
        let hkk = rest[0];
        let (left, mid) = left.split_at_mut(k2 * n);
        let col2 = &mut mid[..k1];
        let inv1 = pivot(hkk, k1)?;
        // pivot k1 on column k2 (rows 0..=k2)
        let a = col1[k2] * inv1;
        axpy_neg(col2, a, &col1[..=k2]);
        col1[k2] = a;
        let inv2 = pivot(col2[k2], k2)?;
        for i in (0..k2).rev() {
            let a = col1[i] * inv1;
            let b = col2[i] * inv2;
            axpy2_neg(&mut left[i * n..i * n + i + 1], a, &col1[..=i], b, &col2[..=i]);
            col1[i] = a;
            col2[i] = b;
        }
        k -= 2;
    }
    if k == 1 {
        pivot(h[0], 0)?;
    }
    Ok(())
}

/// `x -= a[0] y[0] + a[1] y[1] + a[2] y[2] + a[3] y[3]` over equal-length slices (see
/// [`axpy_neg`]).
#[inline(always)]
fn axpy4_neg(x: &mut [Real], a: [Real; 4], y: [&[Real]; 4]) {
    let len = x.len().min(y[0].len()).min(y[1].len()).min(y[2].len()).min(y[3].len());
    let (x, y0, y1, y2, y3) = (&mut x[..len], &y[0][..len], &y[1][..len], &y[2][..len], &y[3][..len]);
    for t in 0..len {
        x[t] = fma(-a[3], y3[t], fma(-a[2], y2[t], fma(-a[1], y1[t], fma(-a[0], y0[t], x[t]))));
    }
}

/// `x -= a y + b z` over equal-length slices (see [`axpy_neg`]).
#[inline(always)]
fn axpy2_neg(x: &mut [Real], a: Real, y: &[Real], b: Real, z: &[Real]) {
    let len = x.len().min(y.len()).min(z.len());
    let (x, y, z) = (&mut x[..len], &y[..len], &z[..len]);
    for t in 0..len {
        x[t] = fma(-b, z[t], fma(-a, y[t], x[t]));
    }
}

/// `x -= a y` over equal-length slices (a plain indexed loop over re-sliced inputs, which the
/// compiler vectorises without bounds checks; fused multiply-adds where the target has them).
#[inline(always)]
fn axpy_neg(x: &mut [Real], a: Real, y: &[Real]) {
    let len = x.len().min(y.len());
    let (x, y) = (&mut x[..len], &y[..len]);
    for t in 0..len {
        x[t] = fma(-a, y[t], x[t]);
    }
}

/// Solves `H x = b` in place given the factor from [`ltdl_factor`]. Errors if `l` is not
/// `nv x nv` or `b` is not `nv` long.
pub fn ltdl_solve(model: &Model, l: &DMatrix<Real>, b: &mut [Real]) -> Result<()> {
    let n = model.nv();
    if l.nrows() != n || l.ncols() != n {
        return Err(Error::SizeMismatch { what: "L", expected: n * n, got: l.len() });
    }
    check_vec("b", b, n)?;
    solve_unchecked(model, l, b);
    Ok(())
}

/// [`ltdl_solve`] for sizes the caller has checked.
pub(crate) fn solve_unchecked(model: &Model, l: &DMatrix<Real>, b: &mut [Real]) {
    let n = model.nv();
    let chain = model.topology.chain;
    let l = l.as_slice();
    if chain && n < 8 {
        match n {
            0 => {}
            1 => solve_fixed::<1>(l, b),
            2 => solve_fixed::<2>(l, b),
            3 => solve_fixed::<3>(l, b),
            4 => solve_fixed::<4>(l, b),
            5 => solve_fixed::<5>(l, b),
            6 => solve_fixed::<6>(l, b),
            _ => solve_fixed::<7>(l, b),
        }
        return;
    }
    solve_general(model, chain, l, b);
}

/// [`ltdl_solve`] for any tree (and for chains of 8 or more joints).
fn solve_general(model: &Model, chain: bool, l: &[Real], b: &mut [Real]) {
    let n = model.nv();
    // L^T y = b
    for k in (0..n).rev() {
        let bk = b[k];
        let col = &l[k * n..k * n + k];
        if chain {
            axpy_neg(&mut b[..k], bk, col);
        } else {
            let mut i = model.parent[k + 1];
            while i != 0 {
                b[i - 1] -= col[i - 1] * bk;
                i = model.parent[i];
            }
        }
    }
    for k in 0..n {
        b[k] /= l[k + k * n];
    }
    // L x = z
    for k in 0..n {
        let col = &l[k * n..k * n + k];
        let acc = if chain {
            col.iter().zip(&b[..k]).map(|(x, y)| x * y).sum::<Real>()
        } else {
            let mut acc = 0.0;
            let mut i = model.parent[k + 1];
            while i != 0 {
                acc += col[i - 1] * b[i - 1];
                i = model.parent[i];
            }
            acc
        };
        b[k] -= acc;
    }
}

/// Forward dynamics by `H = CRBA(q)`, `C = RNEA(q, qd, 0)`, LTDL factor and solve of
/// `H qdd = tau - C`. Result in `data.qdd`; `data.h` keeps H and `data.l` the factor
/// (D on the diagonal, L transposed above it).
pub fn forward_dynamics_crba<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[Real],
    qd: &[Real],
    tau: &[Real],
    f_ext: ExternalForces,
) -> Result<&'a DVector<Real>> {
    let n = model.nv();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_vec("tau", tau, n)?;
    f_ext.check(n)?;
    // the bias forces with the poses formed in their outward pass, then H from those poses (a
    // short unrotated revolute chain: by CRBA's fixed-size kernel)
    let mut c = std::mem::take(&mut data.c);
    rnea_passes(model, data, Some(q), Some(qd), None, f_ext, true, c.as_mut_slice());
    data.c = c;
    if !short_chain_crba(model, data, None) {
        crba_unchecked(model, data);
    }
    data.l.copy_from(&data.h);
    ltdl_factor(model, &mut data.l)?;
    for k in 0..n {
        data.qdd[k] = tau[k] - data.c[k];
    }
    solve_unchecked(model, &data.l, data.qdd.as_mut_slice());
    Ok(&data.qdd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models;

    /// Wrong sizes are typed errors, not panics.
    #[test]
    fn solve_checks_its_sizes() {
        let model = models::revolute_chain(3);
        let l = DMatrix::<Real>::identity(3, 3);
        let mut short = [1.0; 2];
        assert!(matches!(
            ltdl_solve(&model, &l, &mut short),
            Err(Error::SizeMismatch { what: "b", expected: 3, got: 2 })
        ));
        let mut b = [1.0; 3];
        let wrong = DMatrix::<Real>::identity(2, 2);
        assert!(matches!(ltdl_solve(&model, &wrong, &mut b), Err(Error::SizeMismatch { what: "L", .. })));
        ltdl_solve(&model, &l, &mut b).unwrap();
        assert_eq!(b, [1.0; 3]);
    }

    /// The fixed-size solve of short chains against the general chain loop.
    #[test]
    fn fixed_solve_matches_the_general_loop() {
        for n in 1..8 {
            let model = models::revolute_chain(n);
            let mut data = Data::new(&model);
            let q: Vec<Real> = (0..n).map(|i| 0.4 * i as Real - 0.5).collect();
            let mut l = crate::crba(&model, &mut data, &q).unwrap().clone();
            ltdl_factor(&model, &mut l).unwrap();
            let b: Vec<Real> = (0..n).map(|i| (i as Real * 0.9).cos()).collect();
            let mut fast = b.clone();
            ltdl_solve(&model, &l, &mut fast).unwrap();
            let mut slow = b.clone();
            solve_general(&model, true, l.as_slice(), &mut slow);
            for (f, s) in fast.iter().zip(&slow) {
                assert!((f - s).abs() <= 1e-12 * (1.0 + s.abs()), "n {n}: {f} vs {s}");
            }
        }
    }

    /// The chain's two-pivot factorisation against the one-pivot loop of the tree path (run on
    /// the same H by hiding that the model is a chain), for odd and even sizes.
    #[test]
    fn chain_factor_matches_the_one_pivot_loop() {
        for n in 1..24 {
            let model = models::revolute_chain(n);
            let mut data = Data::new(&model);
            let q: Vec<Real> = (0..n).map(|i| 0.3 * i as Real - 0.7).collect();
            let h = crate::crba(&model, &mut data, &q).unwrap().clone();
            let mut fast = h.clone();
            ltdl_factor(&model, &mut fast).unwrap();
            // the one-pivot loop, written out for a dense H
            let mut slow = h.clone();
            for k in (0..n).rev() {
                for i in (0..k).rev() {
                    let a = slow[(i, k)] / slow[(k, k)];
                    for j in 0..=i {
                        slow[(j, i)] -= a * slow[(j, k)];
                    }
                    slow[(i, k)] = a;
                }
            }
            for c in 0..n {
                for r in 0..=c {
                    let (f, s) = (fast[(r, c)], slow[(r, c)]);
                    assert!((f - s).abs() <= 1e-12 * (1.0 + s.abs()), "n {n} ({r}, {c}): {f} vs {s}");
                }
            }
        }
    }
}
