//! Planar rigid-body and articulated-body inertias.

use super::{Force, Motion, Real, Transform, fma};
use nalgebra::Matrix3;
use std::ops::{Add, AddAssign};

/// A planar rigid-body inertia, stored about the origin of its coordinate frame:
/// mass `m`, first moment `h = m c` (c the centre of mass) and rotational inertia `i_o` about
/// the origin. As a matrix (RBDA eq. 2.76, paper eq. 17):
///
/// ```text
/// [ i_o  -h_y  h_x ]
/// [ -h_y   m    0  ]
/// [  h_x   0    m  ]
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inertia {
    /// Mass.
    pub m: Real,
    /// First moment of mass `m c` about the origin.
    pub h: [Real; 2],
    /// Rotational inertia about the frame origin.
    pub i_o: Real,
}

impl Inertia {
    /// The zero inertia.
    pub const ZERO: Inertia = Inertia { m: 0.0, h: [0.0, 0.0], i_o: 0.0 };

    /// From mass, centre of mass and rotational inertia about the centre of mass.
    pub fn new(mass: Real, com: [Real; 2], i_com: Real) -> Self {
        Inertia {
            m: mass,
            h: [mass * com[0], mass * com[1]],
            i_o: i_com + mass * (com[0] * com[0] + com[1] * com[1]),
        }
    }

    /// A point mass at `p`.
    pub fn point_mass(mass: Real, p: [Real; 2]) -> Self {
        Inertia::new(mass, p, 0.0)
    }

    /// A uniform rod of the given mass from `a` to `b`.
    pub fn rod(mass: Real, a: [Real; 2], b: [Real; 2]) -> Self {
        let l2 = (b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2);
        Inertia::new(mass, [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])], mass * l2 / 12.0)
    }

    /// The centre of mass (undefined for zero mass: returns the origin).
    pub fn com(&self) -> [Real; 2] {
        if self.m > 0.0 { [self.h[0] / self.m, self.h[1] / self.m] } else { [0.0, 0.0] }
    }

    /// Rotational inertia about the centre of mass.
    pub fn i_com(&self) -> Real {
        if self.m > 0.0 {
            self.i_o - (self.h[0] * self.h[0] + self.h[1] * self.h[1]) / self.m
        } else {
            self.i_o
        }
    }

    /// Inertia times motion: the momentum of a body with this inertia moving with `v`.
    #[inline(always)]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        Force {
            n: fma(self.i_o, v.w, fma(-self.h[1], v.vx, self.h[0] * v.vy)),
            fx: fma(-self.h[1], v.w, self.m * v.vx),
            fy: fma(self.h[0], v.w, self.m * v.vy),
        }
    }

    /// With `b_x_a` mapping A to B coordinates and `self` in B coordinates, the same inertia in
    /// A coordinates: `(b_x_a)^T I b_x_a`.
    #[inline(always)]
    pub fn transform_to_parent(&self, b_x_a: &Transform) -> Inertia {
        let h = b_x_a.inv_rotate(self.h);
        let r = b_x_a.r;
        Inertia {
            m: self.m,
            h: [fma(self.m, r[0], h[0]), fma(self.m, r[1], h[1])],
            i_o: fma(self.m, fma(r[0], r[0], r[1] * r[1]), fma(2.0, fma(r[0], h[0], r[1] * h[1]), self.i_o)),
        }
    }

    /// With `b_x_a` mapping A to B coordinates and `self` in A coordinates, the same inertia in
    /// B coordinates: `(a_x_b)^T I a_x_b`.
    #[inline]
    pub fn transform_to_child(&self, b_x_a: &Transform) -> Inertia {
        self.transform_to_parent(&b_x_a.inverse())
    }

    /// The dense 3x3 matrix.
    pub fn to_matrix(&self) -> Matrix3<Real> {
        Matrix3::new(self.i_o, -self.h[1], self.h[0], -self.h[1], self.m, 0.0, self.h[0], 0.0, self.m)
    }

    /// Kinetic energy `v . I v / 2`.
    #[inline]
    pub fn kinetic_energy(&self, v: &Motion) -> Real {
        0.5 * v.dot(&self.mul_motion(v))
    }

    /// Whether all entries are finite.
    pub fn is_finite(&self) -> bool {
        self.m.is_finite() && self.h[0].is_finite() && self.h[1].is_finite() && self.i_o.is_finite()
    }
}

impl Add for Inertia {
    type Output = Inertia;
    #[inline(always)]
    fn add(self, o: Inertia) -> Inertia {
        Inertia { m: self.m + o.m, h: [self.h[0] + o.h[0], self.h[1] + o.h[1]], i_o: self.i_o + o.i_o }
    }
}

impl AddAssign for Inertia {
    #[inline(always)]
    fn add_assign(&mut self, o: Inertia) {
        self.m += o.m;
        self.h[0] += o.h[0];
        self.h[1] += o.h[1];
        self.i_o += o.i_o;
    }
}

/// A planar articulated-body inertia: a symmetric positive semi-definite 3x3 matrix, stored as
/// its upper triangle `[a00, a01, a02, a11, a12, a22]` (RBDA section 7.1).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArticulatedInertia {
    /// Upper triangle, row by row.
    pub a: [Real; 6],
}

impl From<Inertia> for ArticulatedInertia {
    #[inline(always)]
    fn from(i: Inertia) -> Self {
        ArticulatedInertia { a: [i.i_o, -i.h[1], i.h[0], i.m, 0.0, i.m] }
    }
}

impl ArticulatedInertia {
    /// Matrix times motion.
    #[inline(always)]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        let a = &self.a;
        Force {
            n: a[0] * v.w + a[1] * v.vx + a[2] * v.vy,
            fx: a[1] * v.w + a[3] * v.vx + a[4] * v.vy,
            fy: a[2] * v.w + a[4] * v.vx + a[5] * v.vy,
        }
    }

    /// `self - u u^T / d` for a force-like column `u`.
    #[inline(always)]
    pub fn sub_outer(&self, u: &Force, d_inv: Real) -> ArticulatedInertia {
        let a = &self.a;
        let (x, y, z) = (u.n, u.fx, u.fy);
        ArticulatedInertia {
            a: [
                a[0] - x * x * d_inv,
                a[1] - x * y * d_inv,
                a[2] - x * z * d_inv,
                a[3] - y * y * d_inv,
                a[4] - y * z * d_inv,
                a[5] - z * z * d_inv,
            ],
        }
    }

    /// Adds another articulated inertia.
    #[inline(always)]
    pub fn add_assign(&mut self, o: &ArticulatedInertia) {
        for k in 0..6 {
            self.a[k] += o.a[k];
        }
    }

    /// With `b_x_a` mapping A to B coordinates and `self` in B coordinates, the same inertia in
    /// A coordinates: `(b_x_a)^T A b_x_a`.
    ///
    /// Written as `X^T A X` with `X = [[1,0,0],[p,c,s],[q,-s,c]]`: first `B = A X` column by
    /// column, then `X^T B` on the upper triangle only (33 multiplications instead of 54).
    #[inline(always)]
    pub fn transform_to_parent(&self, b_x_a: &Transform) -> ArticulatedInertia {
        let (c, s, x, y) = (b_x_a.c, b_x_a.s, b_x_a.r[0], b_x_a.r[1]);
        let p = s * x - c * y;
        let q = c * x + s * y;
        let a = &self.a;
        // rows of A
        let (a00, a01, a02, a11, a12, a22) = (a[0], a[1], a[2], a[3], a[4], a[5]);
        // B = A X, columns: X col0 = [1,p,q], col1 = [0,c,-s], col2 = [0,s,c]
        let b00 = a00 + a01 * p + a02 * q;
        let b10 = a01 + a11 * p + a12 * q;
        let b20 = a02 + a12 * p + a22 * q;
        let b11 = a11 * c - a12 * s;
        let b21 = a12 * c - a22 * s;
        let b12 = a11 * s + a12 * c;
        let b22 = a12 * s + a22 * c;
        // X^T rows: row0 = [1,p,q], row1 = [0,c,-s], row2 = [0,s,c]
        ArticulatedInertia {
            a: [
                b00 + p * b10 + q * b20,
                c * b10 - s * b20,
                s * b10 + c * b20,
                c * b11 - s * b21,
                c * b12 - s * b22,
                s * b12 + c * b22,
            ],
        }
    }

    /// The dense 3x3 matrix.
    pub fn to_matrix(&self) -> Matrix3<Real> {
        let a = &self.a;
        Matrix3::new(a[0], a[1], a[2], a[1], a[3], a[4], a[2], a[4], a[5])
    }
}
