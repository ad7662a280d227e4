//! Where an atlas samples the joint space: a grid with bounds and counts per axis, or a seeded
//! Halton sequence. Sample `k` is a pure function of the sampling and `k` (no generator state),
//! so any subset of the samples can be computed anywhere, in any order.
//!
//! 1. grid: `k` is split into one index per axis, the first axis fastest
//!    (`k_0 = k mod n_0`, `k_1 = (k / n_0) mod n_1`, ...), and axis `a` takes
//!    `lo + (hi - lo) k_a / (n_a - 1)` (`lo` when `n_a = 1`);
//! 2. Halton: axis `a` takes `lo + (hi - lo) phi_b(k + 1 + seed)` with `phi_b` the radical
//!    inverse in the `a`-th prime base `b` (the van der Corput sequence of that base).
//!
//! Cost: O(axes) per sample for the grid, O(axes log k) for Halton.

use crate::error::{Error, Result};
use planar_multibody::Real;

/// The first primes: the Halton bases of up to this many axes.
const PRIMES: [u64; 16] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53];

/// The largest number of axes of a Halton sampling.
pub const MAX_HALTON_AXES: usize = PRIMES.len();

/// One sampled coordinate: a joint (its q index) and its range.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The joint's name.
    pub joint: String,
    /// The joint's q index in the model.
    pub index: usize,
    /// Lower bound (rad or m).
    pub lo: Real,
    /// Upper bound (rad or m), `hi >= lo`.
    pub hi: Real,
    /// Number of grid values (ignored by Halton sampling).
    pub count: usize,
}

/// How the poses are chosen.
#[derive(Clone, Debug, PartialEq)]
pub enum Sampling {
    /// Every combination of the axes' grid values.
    Grid {
        /// The axes, the first one varying fastest.
        axes: Vec<Axis>,
    },
    /// `count` points of the Halton sequence, starting after `seed` points.
    Halton {
        /// The axes.
        axes: Vec<Axis>,
        /// Number of samples.
        count: usize,
        /// How many points of the sequence are skipped (different seeds, disjoint point sets).
        seed: u64,
    },
}

impl Sampling {
    /// Checks bounds and counts: finite bounds with `lo <= hi`, positive counts, at least one
    /// axis, a total count that fits an index, and at most [`MAX_HALTON_AXES`] Halton axes.
    pub fn check(&self) -> Result<()> {
        let bad = |reason: String| Err(Error::ExperimentSetting { what: "atlas sampling", reason });
        let axes = self.axes();
        if axes.is_empty() {
            return bad("no axes: name at least one joint to sample".into());
        }
        for a in axes {
            if !(a.lo.is_finite() && a.hi.is_finite() && a.lo <= a.hi && (a.hi - a.lo).is_finite()) {
                return bad(format!("axis `{}`: bounds must be finite with lo <= hi", a.joint));
            }
        }
        match self {
            Sampling::Grid { axes } => {
                let mut total: u64 = 1;
                for a in axes {
                    if a.count == 0 {
                        return bad(format!("axis `{}`: the count must be positive", a.joint));
                    }
                    total = total.saturating_mul(a.count as u64);
                }
                if total > MAX_SAMPLES {
                    return bad(format!("{total} grid points; at most {MAX_SAMPLES}"));
                }
            }
            Sampling::Halton { axes, count, seed } => {
                if axes.len() > MAX_HALTON_AXES {
                    return bad(format!("at most {MAX_HALTON_AXES} Halton axes, got {}", axes.len()));
                }
                if *count == 0 || *count as u64 > MAX_SAMPLES {
                    return bad(format!("the count must be in 1..={MAX_SAMPLES}, got {count}"));
                }
                if seed.checked_add(*count as u64 + 1).is_none() {
                    return bad("the seed is too large".into());
                }
            }
        }
        Ok(())
    }

    /// The axes.
    pub fn axes(&self) -> &[Axis] {
        match self {
            Sampling::Grid { axes } | Sampling::Halton { axes, .. } => axes,
        }
    }

    /// The number of poses.
    pub fn len(&self) -> usize {
        match self {
            Sampling::Grid { axes } => axes.iter().map(|a| a.count).product(),
            Sampling::Halton { count, .. } => *count,
        }
    }

    /// Whether there is no pose (never, after [`Sampling::check`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes the axis values of pose `k` into `out` (one per axis).
    pub fn point(&self, k: usize, out: &mut [Real]) {
        match self {
            Sampling::Grid { axes } => {
                let mut rest = k;
                for (a, o) in axes.iter().zip(out.iter_mut()) {
                    let j = rest % a.count;
                    rest /= a.count;
                    *o = grid_value(a, j);
                }
            }
            Sampling::Halton { axes, seed, .. } => {
                let n = k as u64 + 1 + seed;
                for ((a, o), &b) in axes.iter().zip(out.iter_mut()).zip(PRIMES.iter()) {
                    *o = a.lo + (a.hi - a.lo) * radical_inverse(n, b);
                }
            }
        }
    }
}

/// The largest number of samples of an atlas (poses times designs), which keeps every index
/// exact in an f64 column.
pub const MAX_SAMPLES: u64 = 1 << 40;

/// The `j`-th grid value of an axis.
pub fn grid_value(a: &Axis, j: usize) -> Real {
    if a.count <= 1 { a.lo } else { a.lo + (a.hi - a.lo) * (j as Real / (a.count - 1) as Real) }
}

/// The radical inverse of `n` in base `b`: the digits of `n` mirrored about the point, in [0, 1).
pub fn radical_inverse(n: u64, b: u64) -> Real {
    // a constant base turns the divisions into multiplications; base 2 is a bit reversal
    match b {
        2 => (n.reverse_bits() >> 11) as Real * (1.0 / (1u64 << 53) as Real),
        3 => radical_inverse_in::<3>(n),
        5 => radical_inverse_in::<5>(n),
        7 => radical_inverse_in::<7>(n),
        11 => radical_inverse_in::<11>(n),
        13 => radical_inverse_in::<13>(n),
        _ => radical_inverse_general(n, b),
    }
}

fn radical_inverse_in<const B: u64>(n: u64) -> Real {
    radical_inverse_general(n, B)
}

#[inline(always)]
fn radical_inverse_general(mut n: u64, b: u64) -> Real {
    let inv = 1.0 / b as Real;
    let mut f = inv;
    let mut r = 0.0;
    while n > 0 {
        r += (n % b) as Real * f;
        n /= b;
        f *= inv;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(lo: Real, hi: Real, count: usize) -> Axis {
        Axis { joint: "q".into(), index: 1, lo, hi, count }
    }

    #[test]
    fn radical_inverse_of_small_numbers() {
        // base 2: 1 -> 0.1b, 2 -> 0.01b, 3 -> 0.11b, 6 = 110b -> 0.011b
        assert_eq!(radical_inverse(1, 2), 0.5);
        assert_eq!(radical_inverse(2, 2), 0.25);
        assert_eq!(radical_inverse(3, 2), 0.75);
        assert_eq!(radical_inverse(6, 2), 0.375);
        // base 3: 5 = 12 (base 3) -> 0.21 (base 3) = 2/3 + 1/9
        assert!((radical_inverse(5, 3) - (2.0 / 3.0 + 1.0 / 9.0)).abs() < 1e-15);
        // the bit reversal of base 2 and the digit loop agree on the first 2^53 points
        for n in [1u64, 2, 3, 1000, 123_456_789, (1 << 53) - 1] {
            assert_eq!(radical_inverse(n, 2), radical_inverse_general(n, 2), "{n}");
        }
        for b in [3, 5, 7, 11, 13, 17] {
            assert_eq!(radical_inverse(98_765, b), radical_inverse_general(98_765, b));
        }
    }

    #[test]
    fn grid_first_axis_fastest_with_end_points() {
        let s = Sampling::Grid { axes: vec![axis(-1.0, 1.0, 3), axis(0.0, 2.0, 2)] };
        s.check().unwrap();
        assert_eq!(s.len(), 6);
        let mut p = [0.0; 2];
        let pts: Vec<[Real; 2]> = (0..6)
            .map(|k| {
                s.point(k, &mut p);
                p
            })
            .collect();
        assert_eq!(pts, vec![[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0], [-1.0, 2.0], [0.0, 2.0], [1.0, 2.0]]);
    }

    #[test]
    fn bad_samplings_are_errors() {
        assert!(Sampling::Grid { axes: vec![] }.check().is_err());
        assert!(Sampling::Grid { axes: vec![axis(1.0, 0.0, 2)] }.check().is_err());
        assert!(Sampling::Grid { axes: vec![axis(0.0, Real::NAN, 2)] }.check().is_err());
        assert!(Sampling::Grid { axes: vec![axis(0.0, 1.0, 0)] }.check().is_err());
        assert!(Sampling::Halton { axes: vec![axis(0.0, 1.0, 0)], count: 0, seed: 0 }.check().is_err());
        let many = vec![axis(0.0, 1.0, 1); 17];
        assert!(Sampling::Halton { axes: many, count: 4, seed: 0 }.check().is_err());
    }
}
