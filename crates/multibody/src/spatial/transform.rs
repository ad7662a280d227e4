//! Planar coordinate transforms (RBDA's `plnr`).

use super::{Force, Motion, Real, fma};
use nalgebra::Matrix3;

/// A planar coordinate transform `b_x_a` from frame A to frame B, where B is rotated by `theta`
/// relative to A and B's origin sits at `r` in A coordinates (RBDA's `plnr(theta, r)`).
///
/// Stored as `c = cos(theta)`, `s = sin(theta)` and `r = [x, y]`. `apply_motion` maps a motion
/// vector from A to B coordinates; `apply_force` does the same for forces (the dual transform
/// `b_xstar_a`); the `inv_` variants go back from B to A (for forces that is `X^T`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// cos(theta).
    pub c: Real,
    /// sin(theta).
    pub s: Real,
    /// Position of B's origin in A coordinates.
    pub r: [Real; 2],
}

impl Default for Transform {
    fn default() -> Self {
        Transform::IDENTITY
    }
}

impl Transform {
    /// The identity transform.
    pub const IDENTITY: Transform = Transform { c: 1.0, s: 0.0, r: [0.0, 0.0] };

    /// `plnr(theta, r)`: B rotated by `theta` with its origin at `r` in A coordinates.
    #[inline]
    pub fn new(theta: Real, r: [Real; 2]) -> Self {
        let (s, c) = super::trig::sin_cos(theta);
        Transform { c, s, r }
    }

    /// A pure rotation by `theta`.
    #[inline]
    pub fn rotation(theta: Real) -> Self {
        Transform::new(theta, [0.0, 0.0])
    }

    /// A pure translation to `r`.
    #[inline]
    pub fn translation(r: [Real; 2]) -> Self {
        Transform { c: 1.0, s: 0.0, r }
    }

    /// The rotation angle in (-pi, pi].
    pub fn angle(&self) -> Real {
        self.s.atan2(self.c)
    }

    /// Motion vector from A to B coordinates.
    #[inline(always)]
    pub fn apply_motion(&self, m: &Motion) -> Motion {
        let (c, s) = (self.c, self.s);
        // velocity of the body point at B's origin, still in A axes
        let vx = fma(-m.w, self.r[1], m.vx);
        let vy = fma(m.w, self.r[0], m.vy);
        Motion { w: m.w, vx: fma(c, vx, s * vy), vy: fma(c, vy, -s * vx) }
    }

    /// Motion vector from B back to A coordinates (`a_x_b m`).
    #[inline(always)]
    pub fn inv_apply_motion(&self, m: &Motion) -> Motion {
        let (c, s) = (self.c, self.s);
        let vx = fma(c, m.vx, -s * m.vy);
        let vy = fma(s, m.vx, c * m.vy);
        Motion { w: m.w, vx: fma(m.w, self.r[1], vx), vy: fma(-m.w, self.r[0], vy) }
    }

    /// Force vector from A to B coordinates (`b_xstar_a f`).
    #[inline(always)]
    pub fn apply_force(&self, f: &Force) -> Force {
        let (c, s) = (self.c, self.s);
        let n = f.n - fma(self.r[0], f.fy, -self.r[1] * f.fx);
        Force { n, fx: fma(c, f.fx, s * f.fy), fy: fma(c, f.fy, -s * f.fx) }
    }

    /// Force vector from B back to A coordinates (`a_xstar_b f = (b_x_a)^T f`).
    #[inline(always)]
    pub fn inv_apply_force(&self, f: &Force) -> Force {
        let (c, s) = (self.c, self.s);
        let fx = fma(c, f.fx, -s * f.fy);
        let fy = fma(s, f.fx, c * f.fy);
        Force { n: fma(self.r[0], fy, fma(-self.r[1], fx, f.n)), fx, fy }
    }

    /// A point given in B coordinates, in A coordinates.
    #[inline(always)]
    pub fn inv_apply_point(&self, p: [Real; 2]) -> [Real; 2] {
        [fma(self.c, p[0], fma(-self.s, p[1], self.r[0])), fma(self.s, p[0], fma(self.c, p[1], self.r[1]))]
    }

    /// A point given in A coordinates, in B coordinates.
    #[inline(always)]
    pub fn apply_point(&self, p: [Real; 2]) -> [Real; 2] {
        let dx = p[0] - self.r[0];
        let dy = p[1] - self.r[1];
        [fma(self.c, dx, self.s * dy), fma(self.c, dy, -self.s * dx)]
    }

    /// A free vector (direction) given in B coordinates, in A coordinates.
    #[inline(always)]
    pub fn inv_rotate(&self, v: [Real; 2]) -> [Real; 2] {
        [fma(self.c, v[0], -self.s * v[1]), fma(self.s, v[0], self.c * v[1])]
    }

    /// A free vector given in A coordinates, in B coordinates.
    #[inline(always)]
    pub fn rotate(&self, v: [Real; 2]) -> [Real; 2] {
        [fma(self.c, v[0], self.s * v[1]), fma(self.c, v[1], -self.s * v[0])]
    }

    /// Composition: with `self = c_x_b` and `rhs = b_x_a`, returns `c_x_a = c_x_b * b_x_a`.
    #[inline(always)]
    pub fn compose(&self, b_x_a: &Transform) -> Transform {
        let r = b_x_a.inv_apply_point(self.r);
        Transform { c: fma(self.c, b_x_a.c, -self.s * b_x_a.s), s: fma(self.s, b_x_a.c, self.c * b_x_a.s), r }
    }

    /// The inverse transform `a_x_b`.
    #[inline]
    pub fn inverse(&self) -> Transform {
        let (c, s) = (self.c, self.s);
        Transform { c, s: -s, r: [-(c * self.r[0] + s * self.r[1]), s * self.r[0] - c * self.r[1]] }
    }

    /// The dense 3x3 motion transform matrix.
    pub fn to_matrix(&self) -> Matrix3<Real> {
        let (c, s, x, y) = (self.c, self.s, self.r[0], self.r[1]);
        Matrix3::new(1.0, 0.0, 0.0, s * x - c * y, c, s, c * x + s * y, -s, c)
    }

    /// Whether all entries are finite.
    pub fn is_finite(&self) -> bool {
        self.c.is_finite() && self.s.is_finite() && self.r[0].is_finite() && self.r[1].is_finite()
    }
}
