//! Repairs the loader may make on request: a slightly indefinite inertia tensor
//! (`repair_inertia`), and the moving joints whose subtrees carry no mass (`lock_massless`).
//!
//! 1. An inertia tensor `I = V diag(l) V^T` with a negative principal moment `l_min` is
//!    repaired, when `-l_min <= l_max / 2`, to the nearest positive semi-definite tensor in the
//!    Frobenius norm, `V diag(max(l, 0)) V^T` (Higham 1988); a tensor further from that cone is
//!    not a rounding or export slip but a wrong description, and stays an error.
//! 2. Every moving joint whose child's subtree has zero mass (relative to the robot's, as the
//!    builder's own test) is listed with a lock value: 0, or the nearest position limit when 0
//!    is outside the limits.
//!
//! Cost: O(1) per tensor, O(links) for the subtree masses.

use crate::spatial::Real;
use nalgebra::Matrix3;

/// A negative principal moment up to this fraction of the largest one can be repaired.
pub(crate) const REPAIRABLE: Real = 0.5;

/// The nearest positive semi-definite tensor and its principal moments, or `None` when the
/// tensor is too far from one (`-l_min > REPAIRABLE * l_max`).
pub(crate) fn clip_to_psd(tensor: &Matrix3<Real>) -> Option<(Matrix3<Real>, [Real; 3])> {
    let eig = tensor.symmetric_eigen();
    let (min, max) = (eig.eigenvalues.min(), eig.eigenvalues.max());
    if -min > REPAIRABLE * max.max(0.0) {
        return None;
    }
    let clipped = eig.eigenvalues.map(|l| l.max(0.0));
    let v = eig.eigenvectors;
    let repaired = v * Matrix3::from_diagonal(&clipped) * v.transpose();
    // symmetric by construction up to rounding: average the two triangles
    let repaired = (repaired + repaired.transpose()) * 0.5;
    Some((repaired, [clipped[0], clipped[1], clipped[2]]))
}

/// The value at which `lock_massless` welds a joint: 0, clamped into its position limits.
pub(crate) fn lock_value(lower: Real, upper: Real) -> Real {
    if lower <= upper { 0.0_f64.clamp(lower, upper) } else { 0.0 }
}

// it lives beside the error whose message needs it, which exists without the `urdf` feature
pub(crate) use crate::error::lock_arguments;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_the_eigenvectors_and_zeroes_the_negative_moment() {
        // diag(3, 2, -1) rotated by 0.4 about x
        let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), 0.4);
        let t = r.matrix()
            * Matrix3::from_diagonal(&nalgebra::Vector3::new(3.0, 2.0, -1.0))
            * r.matrix().transpose();
        let (fixed, moments) = clip_to_psd(&t).unwrap();
        let want = r.matrix()
            * Matrix3::from_diagonal(&nalgebra::Vector3::new(3.0, 2.0, 0.0))
            * r.matrix().transpose();
        assert!((fixed - want).norm() < 1e-14, "{fixed} vs {want}");
        let mut m = moments;
        m.sort_by(Real::total_cmp);
        assert!((m[0]).abs() < 1e-15 && (m[1] - 2.0).abs() < 1e-14 && (m[2] - 3.0).abs() < 1e-14);
        // -2 against 3: more than half the largest, not repaired
        assert!(clip_to_psd(&Matrix3::from_diagonal(&nalgebra::Vector3::new(3.0, 1.0, -2.0))).is_none());
    }

    #[test]
    fn lock_values_stay_inside_the_limits() {
        assert_eq!(lock_value(-1.0, 1.0), 0.0);
        assert_eq!(lock_value(0.2, 1.0), 0.2);
        assert_eq!(lock_value(-1.0, -0.5), -0.5);
        assert_eq!(lock_value(Real::NEG_INFINITY, Real::INFINITY), 0.0);
        assert_eq!(lock_arguments(&[("a".into(), 0.0), ("b".into(), 0.2)]), "--lock a=0 --lock b=0.2");
    }
}
