//! Statistics of an atlas per design, from its rows: min, median and max of Tc and |Gv(y2)|
//! over the balanced poses, the fractions of bad poses, how often each actuated joint is the
//! best balance joint, and the Pareto set of the designs.
//!
//! The statistics read the rows in index order and sort copies of them, so they are the same
//! numbers whether the rows came from one run or from merged shards. Cost: O(p log p) per design
//! of p poses.

use super::eval::{Layout, Status};
use planar_multibody::Real;

/// Min, median and max of a set of values (all zero for an empty set).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Spread {
    /// Smallest value.
    pub min: Real,
    /// Median (the mean of the two middle values for an even count).
    pub median: Real,
    /// Largest value.
    pub max: Real,
}

impl Spread {
    /// The spread of `v` (sorted in place).
    pub fn of(v: &mut [Real]) -> Spread {
        if v.is_empty() {
            return Spread::default();
        }
        v.sort_by(Real::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 { v[n / 2] } else { 0.5 * v[n / 2 - 1] + 0.5 * v[n / 2] };
        Spread { min: v[0], median, max: v[n - 1] }
    }
}

/// One design's statistics over its poses.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignStats {
    /// Design index.
    pub design: usize,
    /// Number of poses.
    pub poses: usize,
    /// Number of poses per [`Status`] (in the order of [`Status::ALL`]).
    pub status_counts: [usize; 4],
    /// Tc over the balanced poses with a real Tc (s).
    pub tc: Spread,
    /// |Gv(y2)| over the balanced poses (m/rad).
    pub gv_y2: Spread,
    /// Fraction of all poses with |Gv(y2)| below the threshold or without a value.
    pub bad_y2_fraction: Real,
    /// Fraction of all poses with a link below the support.
    pub ground_fraction: Real,
    /// Fraction of all poses that are bad for either reason or have no balanced value.
    pub bad_fraction: Real,
    /// How many poses have each actuated joint as the best balance joint (largest |Gv|).
    pub best_joint_counts: Vec<usize>,
}

/// The statistics of every design from the rows of the whole atlas (`rows` holds `designs *
/// poses` rows of `layout.width()` values in index order).
pub fn design_stats(layout: Layout, rows: &[Real], designs: usize, poses: usize) -> Vec<DesignStats> {
    let w = layout.width();
    debug_assert_eq!(rows.len(), designs * poses * w);
    let mut tc = Vec::with_capacity(poses);
    let mut gv = Vec::with_capacity(poses);
    (0..designs)
        .map(|d| {
            tc.clear();
            gv.clear();
            let mut counts = [0usize; 4];
            let mut best = vec![0usize; layout.na];
            let (mut bad_y2, mut ground, mut bad) = (0usize, 0usize, 0usize);
            for r in rows[d * poses * w..(d + 1) * poses * w].chunks(w) {
                let status = Status::from_code(r[Layout::STATUS]).unwrap_or(Status::Failed);
                counts[Status::ALL.iter().position(|s| *s == status).unwrap_or(3)] += 1;
                let has = matches!(status, Status::Ok | Status::NoVelocityGain);
                let is_bad_y2 = !has || r[layout.bad_y2()] != 0.0;
                let is_ground = has && r[layout.ground()] != 0.0;
                bad_y2 += is_bad_y2 as usize;
                ground += is_ground as usize;
                bad += (is_bad_y2 || is_ground) as usize;
                if has {
                    if r[layout.tc()] > 0.0 {
                        tc.push(r[layout.tc()]);
                    }
                    gv.push(r[layout.gv()].abs());
                    let b = r[layout.best_joint()] as usize;
                    if b < best.len() {
                        best[b] += 1;
                    }
                }
            }
            let frac = |k: usize| if poses == 0 { 0.0 } else { k as Real / poses as Real };
            DesignStats {
                design: d,
                poses,
                status_counts: counts,
                tc: Spread::of(&mut tc),
                gv_y2: Spread::of(&mut gv),
                bad_y2_fraction: frac(bad_y2),
                ground_fraction: frac(ground),
                bad_fraction: frac(bad),
                best_joint_counts: best,
            }
        })
        .collect()
}

/// The designs that no other design beats on every objective (larger is better for each):
/// `objectives[d]` are design d's values; returns the indices of the Pareto set in order.
pub fn pareto_front(objectives: &[Vec<Real>]) -> Vec<usize> {
    let dominates =
        |a: &[Real], b: &[Real]| a.iter().zip(b).all(|(x, y)| x >= y) && a.iter().zip(b).any(|(x, y)| x > y);
    (0..objectives.len())
        .filter(|&i| !(0..objectives.len()).any(|j| j != i && dominates(&objectives[j], &objectives[i])))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_of_odd_and_even_sets() {
        assert_eq!(Spread::of(&mut [3.0, 1.0, 2.0]), Spread { min: 1.0, median: 2.0, max: 3.0 });
        assert_eq!(Spread::of(&mut [4.0, 1.0, 2.0, 3.0]), Spread { min: 1.0, median: 2.5, max: 4.0 });
        assert_eq!(Spread::of(&mut []), Spread::default());
    }

    #[test]
    fn pareto_front_keeps_the_non_dominated() {
        let objectives = vec![vec![1.0, 1.0], vec![2.0, 0.5], vec![0.5, 0.5], vec![1.0, 1.0], vec![0.9, 2.0]];
        // 2 is beaten by 0; 0 and 3 tie (neither dominates the other)
        assert_eq!(pareto_front(&objectives), vec![0, 1, 3, 4]);
    }
}
