//! A fast `sin_cos` for joint angles, one at a time or for a whole slice.
//!
//! Why: every revolute joint needs `sin q` and `cos q` once per call of every algorithm, and
//! `f64::sin_cos` calls the C library's `sin` and `cos` separately, which costs more than the
//! rest of a planar joint's arithmetic in RNEA (docs/benchmarks.md). This one
//! computes both from one argument reduction, to within 1 ulp of the library's result for |x|
//! below 1e5 (its twin test compares the two on a dense grid and reports the largest error in
//! ulps); beyond that, or for non-finite input, it defers to the library. [`sin_cos_slice`]
//! runs the same kernel over all joint angles at once: without a branch or a table look-up in
//! its loop the compiler vectorises it (4 angles per block), which is what the algorithms call
//! before their passes. [`sin_cos_in_range`] does the same for a fixed number of angles held
//! in registers, with a last block padded with zeros written on `wide`'s vectors (which the
//! compiler would otherwise split into narrower copies of the kernel).
//!
//! 1. `k = round(x 2/pi)`, `r = x - k pi/2` with pi/2 split in three parts (Cody and Waite), so
//!    that `k * PIO2_1` and `k * PIO2_2` are exact for |k| < 2^20 and r keeps full precision;
//!    with fused multiply-adds, two parts (the first product is exact inside the fused step);
//! 2. `sin r = r + r^3 P(r^2)` and `cos r = 1 - r^2/2 + r^4 Q(r^2)` on |r| <= pi/4 from the
//!    Taylor series truncated after r^17 and r^18 (remainders below 1e-19); the tails P, Q by
//!    Estrin's scheme to shorten the dependency chain, added last to the exact leading terms
//!    so that their rounding errors stay a fraction of an ulp;
//! 3. rotate by the quadrant `k mod 4`: swap sine and cosine when k is odd and flip the signs
//!    by the bits of k (integer operations on the bit patterns, no branch and no table).

use super::{Real, fma};
use std::ops::{Add, BitAnd, BitXor, Mul, Neg, Shl, Sub};
use wide::{f64x2, f64x4, u64x2, u64x4};

const FRAC_2_PI: Real = std::f64::consts::FRAC_2_PI;
// pi/2 = PIO2_1 + PIO2_2 + PIO2_3: the first two with their low 33 bits zero.
const PIO2_1: Real = 1.570_796_326_734_125_6;
const PIO2_2: Real = 6.077_100_506_303_966e-11;
const PIO2_3: Real = 2.022_266_248_795_950_6e-21;
// pi/2 = PIO2_HI + PIO2_LO to about 1e-33: the double nearest pi/2 and the remainder.
const PIO2_HI: Real = std::f64::consts::FRAC_PI_2;
const PIO2_LO: Real = 6.123_233_995_736_766e-17;

// sin r / r = sum (-1)^n z^n / (2n+1)!,  cos r = sum (-1)^n z^n / (2n)!,  z = r^2
const S: [Real; 9] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];
const C: [Real; 10] = [
    1.0,
    -0.5,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
    -1.0 / 6_402_373_705_728_000.0,
];

/// Arguments below this magnitude take the fast path (|k| < 2^17, so the split of pi/2 is exact).
const LIMIT: Real = 1e5;

/// `(sin x, cos x)`.
#[inline(always)]
pub fn sin_cos(x: Real) -> (Real, Real) {
    if !(x.abs() < LIMIT) {
        return x.sin_cos();
    }
    kernel(x)
}

/// `sin[i], cos[i] = sin_cos(x[i])` for every element of `x` (`sin` and `cos` at least as long
/// as `x`; extra elements are left alone). The kernel runs branch-free over blocks of
/// [`LANES`] angles, so that it vectorises (with AVX the last block overlapping the one before
/// when `LANES` does not divide the length, and below `LANES` angles one by one; without, the
/// last two in one 2-lane block and a third alone); then the rare argument outside |x| < 1e5, or a
/// non-finite one, is redone by
/// the library: the results are those of [`sin_cos`], element by element.
#[inline]
pub fn sin_cos_slice(x: &[Real], sin: &mut [Real], cos: &mut [Real]) {
    let n = x.len();
    let (sin, cos) = (&mut sin[..n], &mut cos[..n]);
    let mut all_small = true;
    let mut xs = x.chunks_exact(LANES);
    let mut ss = sin.chunks_exact_mut(LANES);
    let mut cs = cos.chunks_exact_mut(LANES);
    for ((xb, sb), cb) in (&mut xs).zip(&mut ss).zip(&mut cs) {
        let mut xt = [0.0; LANES];
        xt.copy_from_slice(xb);
        let (st, ct, ok) = block(&xt);
        all_small &= ok;
        sb.copy_from_slice(&st);
        cb.copy_from_slice(&ct);
    }
    let rest = xs.remainder().len();
    if rest > 0 && n >= LANES && cfg!(target_feature = "avx") {
        // with AVX (a block of LANES angles in one register) the last few angles as one more
        // block over the last LANES angles, overlapping the block before (those angles get the
        // same values again): cheaper than two or three scalar kernels, and a zero-padded copy
        // would be a store and a wider reload. Without AVX a block is two 2-lane halves and
        // the overlap measured slower than a 2-lane block (docs/benchmarks.md, "Measured choices")
        if let (Some(xb), Some(sb), Some(cb)) =
            (x.last_chunk::<LANES>(), sin.last_chunk_mut::<LANES>(), cos.last_chunk_mut::<LANES>())
        {
            let (st, ct, ok) = block(xb);
            all_small &= ok;
            (*sb, *cb) = (st, ct);
        }
    } else if rest > 1 && !cfg!(target_feature = "avx") {
        // without AVX the first two of the last two or three angles in one register (constant
        // lengths, so that the copies fold away), a third alone
        let (xr, sr, cr) = (xs.remainder(), ss.into_remainder(), cs.into_remainder());
        if let (Some(&[x0, x1]), Some(sp), Some(cp)) =
            (xr.first_chunk::<2>(), sr.first_chunk_mut::<2>(), cr.first_chunk_mut::<2>())
        {
            let (st, ct, ok) = pair_block(&[x0, x1, 0.0, 0.0]);
            all_small &= ok;
            *sp = [st[0], st[1]];
            *cp = [ct[0], ct[1]];
        }
        if let (&[_, _, x2], [_, _, s2], [_, _, c2]) = (xr, sr, cr) {
            (*s2, *c2) = kernel(x2);
            all_small &= x2.abs() < LIMIT;
        }
    } else {
        // fewer than LANES angles with AVX, or one: one by one
        for ((&xi, si), ci) in xs.remainder().iter().zip(ss.into_remainder()).zip(cs.into_remainder()) {
            (*si, *ci) = kernel(xi);
            all_small &= xi.abs() < LIMIT;
        }
    }
    if !all_small {
        for ((&xi, si), ci) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
            if !(xi.abs() < LIMIT) {
                (*si, *ci) = xi.sin_cos();
            }
        }
    }
}

/// `(sin x_i, cos x_i)` for a fixed number of angles, returned by value, when every angle is
/// in the kernel's range (|x| < 1e5, so finite); `None` otherwise, for the caller to take
/// another way (the check is the kernel's own, so it costs nothing more). The angles go in
/// blocks of [`LANES`], the last padded with zeros: for a caller whose angles are still in
/// registers (sums it has just formed, say) three angles cost one block, where
/// [`sin_cos_slice`] takes them one by one (without AVX a last one or two angles take one
/// 2-lane block).
#[inline(always)]
pub fn sin_cos_in_range<const N: usize>(x: &[Real; N]) -> Option<([Real; N], [Real; N])> {
    let (mut sin, mut cos) = ([0.0; N], [0.0; N]);
    let mut ok = true;
    if !cfg!(target_feature = "avx") && N <= 8 {
        // without AVX, up to 8 angles two at a time (one register each; measured faster there
        // than 4-lane blocks of two halves), a last three in one padded block; the lengths are
        // constants, so the copies fold away
        let pairs = if N % 4 == 3 { N - 3 } else { N };
        for start in (0..pairs).step_by(2) {
            let m = 2.min(pairs - start);
            let mut xt = [0.0; LANES];
            xt[..m].copy_from_slice(&x[start..start + m]);
            let (st, ct, in_range) = pair_block(&xt);
            ok &= in_range;
            sin[start..start + m].copy_from_slice(&st[..m]);
            cos[start..start + m].copy_from_slice(&ct[..m]);
        }
        if pairs < N {
            let mut xt = [0.0; LANES];
            xt[..3].copy_from_slice(&x[pairs..]);
            let (st, ct, in_range) = vector_block(&xt);
            ok &= in_range;
            sin[pairs..].copy_from_slice(&st[..3]);
            cos[pairs..].copy_from_slice(&ct[..3]);
        }
        return ok.then_some((sin, cos));
    }
    for start in (0..N).step_by(LANES) {
        let m = LANES.min(N - start);
        let mut xt = [0.0; LANES];
        xt[..m].copy_from_slice(&x[start..start + m]);
        let (st, ct, in_range) = match m {
            LANES => block(&xt),
            // without AVX a last one or two angles in one register
            1 | 2 if !cfg!(target_feature = "avx") => pair_block(&xt),
            _ => vector_block(&xt),
        };
        ok &= in_range;
        sin[start..start + m].copy_from_slice(&st[..m]);
        cos[start..start + m].copy_from_slice(&ct[..m]);
    }
    ok.then_some((sin, cos))
}

/// Angles per block of [`sin_cos_slice`]: one AVX2 register (with AVX-512 the compiler would
/// otherwise choose 8 lanes, and every mechanism below 8 joints would run scalar); without AVX
/// two 2-lane halves.
pub const LANES: usize = 4;

/// One block of the kernel: with AVX the compiler's loop on local arrays (loads before
/// stores, so that it vectorises without proving that the caller's slices do not overlap),
/// without it [`vector_block`] (SSE2 has no 64-bit compare, and the compiler's loop keeps
/// part of the kernel scalar and spills the rest); also whether every angle was in range.
#[inline(always)]
fn block(x: &[Real; LANES]) -> ([Real; LANES], [Real; LANES], bool) {
    if !cfg!(target_feature = "avx") {
        return vector_block(x);
    }
    let (mut st, mut ct) = ([0.0; LANES], [0.0; LANES]);
    let mut ok = true;
    for t in 0..LANES {
        (st[t], ct[t]) = kernel(x[t]);
        ok &= x[t].abs() < LIMIT;
    }
    (st, ct, ok)
}

/// [`kernel`] on `wide`'s 4-lane vectors (the same operations in the same order, so the same
/// results, bit for bit: the test `array_matches_scalar`), and whether every angle was in
/// range: for a block padded with zeros, and for every block without AVX (where a vector is
/// two 2-lane halves whose operations interleave).
///
/// Why not [`block`] with AVX: for a block whose last lanes are padding the compiler drops the
/// unused lanes and splits the rest into a 2-lane and a 1-lane copy of the kernel, twice the
/// arithmetic of one 4-lane block; on full blocks, which it keeps whole, its own code is the
/// faster one (both measured in docs/benchmarks.md, "Measured choices").
#[inline(always)]
fn vector_block(x: &[Real; LANES]) -> ([Real; LANES], [Real; LANES], bool) {
    let v = f64x4::from(*x);
    let (sin, cos) = kernel(v);
    (sin.to_array(), cos.to_array(), v.abs().simd_lt(f64x4::splat(LIMIT)).all())
}

/// [`vector_block`] on the first two angles of the block only, in one 2-lane vector (the
/// others come back zero): without AVX one register instead of two.
#[inline(always)]
fn pair_block(x: &[Real; LANES]) -> ([Real; LANES], [Real; LANES], bool) {
    let v = f64x2::from([x[0], x[1]]);
    let (s, c) = kernel(v);
    let ([s0, s1], [c0, c1]) = (s.to_array(), c.to_array());
    ([s0, s1, 0.0, 0.0], [c0, c1, 0.0, 0.0], v.abs().simd_lt(f64x2::splat(LIMIT)).all())
}

/// What [`kernel`] needs of its numbers: one angle (`Real`, also what the compiler vectorises
/// in [`block`]) or several in a vector (`f64x4`, [`vector_block`]; `f64x2`).
trait Lanes: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self> {
    /// The bit patterns: `u64`, `u64x4`, `u64x2`.
    type Bits: Copy
        + BitAnd<Output = Self::Bits>
        + BitXor<Output = Self::Bits>
        + Shl<u32, Output = Self::Bits>;
    fn splat(x: Real) -> Self;
    fn splat_bits(b: u64) -> Self::Bits;
    /// `self * b + c` as [`fma`] does it: fused where the target has FMA.
    fn mul_add(self, b: Self, c: Self) -> Self;
    fn to_bits(self) -> Self::Bits;
    fn from_bits(b: Self::Bits) -> Self;
    /// `(c, s)` where bit 0 of `q` is set, `(s, c)` where it is not (lane by lane).
    fn swap_if_odd(q: Self::Bits, s: Self, c: Self) -> (Self, Self);
    /// `q + 1`, wrapping.
    fn next(q: Self::Bits) -> Self::Bits;
}

impl Lanes for Real {
    type Bits = u64;
    #[inline(always)]
    fn splat(x: Real) -> Self {
        x
    }
    #[inline(always)]
    fn splat_bits(b: u64) -> u64 {
        b
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        fma(self, b, c)
    }
    #[inline(always)]
    fn to_bits(self) -> u64 {
        Real::to_bits(self)
    }
    #[inline(always)]
    fn from_bits(b: u64) -> Self {
        Real::from_bits(b)
    }
    #[inline(always)]
    fn swap_if_odd(q: u64, s: Self, c: Self) -> (Self, Self) {
        // a select, which vectorises with AVX (the quadrant is unpredictable)
        if q & 1 != 0 { (c, s) } else { (s, c) }
    }
    #[inline(always)]
    fn next(q: u64) -> u64 {
        q.wrapping_add(1)
    }
}

/// [`Lanes`] for one of `wide`'s vector types and its bit-pattern type.
macro_rules! vector_lanes {
    ($v:ident, $bits:ident) => {
        impl Lanes for $v {
            type Bits = $bits;
            #[inline(always)]
            fn splat(x: Real) -> Self {
                $v::splat(x)
            }
            #[inline(always)]
            fn splat_bits(b: u64) -> $bits {
                $bits::splat(b)
            }
            #[inline(always)]
            fn mul_add(self, b: Self, c: Self) -> Self {
                // fused with AVX and FMA, `self * b + c` otherwise, as `fma`
                $v::mul_add(self, b, c)
            }
            #[inline(always)]
            fn to_bits(self) -> $bits {
                $v::to_bits(self)
            }
            #[inline(always)]
            fn from_bits(b: $bits) -> Self {
                $v::from_bits(b)
            }
            #[inline(always)]
            fn swap_if_odd(q: $bits, s: Self, c: Self) -> (Self, Self) {
                let odd = $v::from_bits($bits::ZERO - (q & $bits::splat(1)));
                (odd.bitselect(c, s), odd.bitselect(s, c))
            }
            #[inline(always)]
            fn next(q: $bits) -> $bits {
                q + $bits::splat(1)
            }
        }
    };
}
vector_lanes!(f64x4, u64x4);
vector_lanes!(f64x2, u64x2);

/// The branch-free kernel, valid for |x| < [`LIMIT`] (garbage, but no trap, beyond), on one
/// angle or on a vector of them.
#[inline(always)]
fn kernel<T: Lanes>(x: T) -> (T, T) {
    let k1 = T::splat;
    // round to nearest by the 1.5 * 2^52 trick: the C library's `round` is a call on baseline
    // x86-64, and the integer quadrant falls out of the low bits of the mantissa
    let shifted = x.mul_add(k1(FRAC_2_PI), k1(ROUND_MAGIC));
    let quadrant = shifted.to_bits();
    let k = shifted - k1(ROUND_MAGIC);
    let nk = -k;
    let r = if cfg!(target_feature = "fma") {
        // fused: x - k pi/2 with pi/2 in two parts, the first to full precision; the first
        // step is exact before its one rounding (a relative 2^-53 of r), the second part's
        // product is 1e-16 of the first's (one step shorter than the three below)
        nk.mul_add(k1(PIO2_LO), nk.mul_add(k1(PIO2_HI), x))
    } else {
        // k PIO2_1 and k PIO2_2 are exact, so these steps round only in their sums
        nk.mul_add(k1(PIO2_3), nk.mul_add(k1(PIO2_2), nk.mul_add(k1(PIO2_1), x)))
    };
    let z = r * r;
    let z2 = z * z;
    let z4 = z2 * z2;
    // the tails after the leading terms, by Estrin's scheme (a short dependency chain)
    let pair = |a: Real, b: Real| k1(a).mul_add(z, k1(b));
    let ps = z4.mul_add(
        z2.mul_add(pair(S[8], S[7]), pair(S[6], S[5])),
        z2.mul_add(pair(S[4], S[3]), pair(S[2], S[1])),
    );
    let pc = z4.mul_add(
        z2.mul_add(pair(C[9], C[8]), pair(C[7], C[6])),
        z2.mul_add(pair(C[5], C[4]), pair(C[3], C[2])),
    );
    // sin r = r + r^3 P(z): the leading term exact, the rounding of the tail a fraction of it
    let s = (r * z).mul_add(ps, r);
    // cos r = 1 - z/2 + z^2 Q(z) with `w = 1 - z/2` and its rounding error added back
    // (`(1 - w) - z/2` is exact), so that the large leading part carries no rounding
    let hz = k1(0.5) * z;
    let w = k1(1.0) - hz;
    let c = w + z2.mul_add(pc, (k1(1.0) - w) - hz);
    // (sin, cos)(r + k pi/2) for k mod 4 = 0, 1, 2, 3: (s, c), (c, -s), (-s, -c), (-c, s);
    // a swap by bit 0 of k and two sign flips by bit 1 of k and of k + 1 (integer operations
    // on the bit patterns, no branch and no table)
    let (a, b) = T::swap_if_odd(quadrant, s, c);
    let two = T::splat_bits(2);
    let sin_sign = (quadrant & two) << 62;
    let cos_sign = (T::next(quadrant) & two) << 62;
    (T::from_bits(a.to_bits() ^ sin_sign), T::from_bits(b.to_bits() ^ cos_sign))
}

const ROUND_MAGIC: Real = 6_755_399_441_055_744.0;

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place of `b` (0 when equal, both signs of zero alike).
    fn ulps(a: Real, b: Real) -> Real {
        if a == b {
            return 0.0;
        }
        let ulp =
            if b == 0.0 { Real::from_bits(1) } else { (Real::from_bits(b.abs().to_bits() + 1)) - b.abs() };
        (a - b).abs() / ulp
    }

    /// The twin test: the fast kernel against the C library on a dense grid and at the
    /// quadrant boundaries, in absolute terms (what the dynamics sees) and in ulps of the
    /// library's value where it is above 0.1 in magnitude (near the zeros the reduction's
    /// absolute error dominates). Measured: 1.1e-16 absolute and 1 ulp at most.
    #[test]
    fn matches_the_library() {
        let mut worst: Real = 0.0;
        let mut worst_ulps: Real = 0.0;
        let mut check = |x: Real| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
            // relative measure where the value is not near a zero of the function (there the
            // reduction's absolute error dominates and the absolute bound above applies)
            if s0.abs() > 0.1 {
                worst_ulps = worst_ulps.max(ulps(s, s0));
            }
            if c0.abs() > 0.1 {
                worst_ulps = worst_ulps.max(ulps(c, c0));
            }
        };
        for i in -2_000_000..=2_000_000 {
            check(i as Real * 1e-5 * 3.7);
        }
        for k in -1000..=1000 {
            let b = k as Real * std::f64::consts::FRAC_PI_2;
            for d in [-1e-9, -1e-15, 0.0, 1e-15, 1e-9] {
                check(b + d);
            }
        }
        for x in [1e-300, -1e-300, 0.0, -0.0, 99_999.0, 12_345.678] {
            check(x);
        }
        assert!(worst <= 2.3e-16, "worst absolute difference {worst:e}");
        eprintln!("sin_cos against the library: {worst:e} absolute, {worst_ulps} ulps");
        assert!(worst_ulps <= 1.0, "worst difference {worst_ulps} ulps");
        assert!(sin_cos(Real::NAN).0.is_nan());
        assert_eq!(sin_cos(1e6), 1e6f64.sin_cos());
    }

    /// The fixed-size version gives exactly the scalar results, and `None` for an angle out of
    /// range anywhere among them.
    #[test]
    fn array_matches_scalar() {
        fn check<const N: usize>() {
            let x: [Real; N] = std::array::from_fn(|i| 0.9 * i as Real - 2.3);
            let (s, c) = sin_cos_in_range(&x).expect("in range");
            for i in 0..N {
                let (s0, c0) = sin_cos(x[i]);
                assert_eq!(
                    (s[i].to_bits(), c[i].to_bits()),
                    (s0.to_bits(), c0.to_bits()),
                    "N {N}, angle {i}"
                );
            }
            for bad in [Real::NAN, Real::INFINITY, -Real::INFINITY, 2e5] {
                let mut y = x;
                y[N - 1] = bad;
                assert!(sin_cos_in_range(&y).is_none(), "N {N}: {bad} taken as in range");
            }
        }
        check::<1>();
        check::<2>();
        check::<3>();
        check::<4>();
        check::<5>();
        check::<6>();
        check::<7>();
        check::<8>();
        check::<9>();
        check::<11>();
    }

    /// The slice version gives exactly the scalar results, including the library fallback
    /// for large and non-finite arguments in the middle of a slice.
    #[test]
    fn slice_matches_scalar() {
        let mut x: Vec<Real> = (0..1000).map(|i| (i as Real - 500.0) * 0.0137).collect();
        x[17] = 3e7;
        x[400] = Real::NAN;
        x[401] = Real::INFINITY;
        x[999] = -1e5;
        let mut s = vec![0.0; x.len() + 3];
        let mut c = vec![7.0; x.len() + 3];
        sin_cos_slice(&x, &mut s, &mut c);
        for (i, &xi) in x.iter().enumerate() {
            let (s0, c0) = sin_cos(xi);
            assert!(s[i].to_bits() == s0.to_bits() || (s0.is_nan() && s[i].is_nan()), "sin at {i}");
            assert!(c[i].to_bits() == c0.to_bits() || (c0.is_nan() && c[i].is_nan()), "cos at {i}");
        }
        assert_eq!(c[x.len()], 7.0, "elements past x are left alone");
        // every length around the block width: the scalar tail below LANES angles, the
        // overlapping last block above, and a fallback angle inside the overlap
        for n in 1..3 * LANES {
            let mut x: Vec<Real> = (0..n).map(|i| 0.7 * i as Real - 2.0).collect();
            if n > LANES {
                x[n - 2] = 4e5;
            }
            let (mut s, mut c) = (vec![9.0; n + 1], vec![9.0; n + 1]);
            sin_cos_slice(&x, &mut s, &mut c);
            for (i, &xi) in x.iter().enumerate() {
                let (s0, c0) = sin_cos(xi);
                assert_eq!(
                    (s[i].to_bits(), c[i].to_bits()),
                    (s0.to_bits(), c0.to_bits()),
                    "n {n}, angle {i}"
                );
            }
            assert_eq!((s[n], c[n]), (9.0, 9.0), "n {n}: elements past x are left alone");
        }
    }
}
