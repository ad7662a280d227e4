//! The actuation mapping G of eq. 43: `qd_a = G [yd2; yd3]`, `tau_a = G^-T [u2; u3]`.
//!
//! Source: the paper's section 4. `q_a` are the actuated joints (every joint but the support,
//! in model order). The first column of G is the balancing motion y2 (a direction in the
//! actuated joint space), the other columns are the motions y3. Since G is constant,
//! `y = G^-1 q_a` are coordinates in their own right, and `ydd = G^-1 qdd_a`.
//!
//! 1. check the shape and the entries; 2. invert G by Gauss-Jordan elimination with partial
//!    pivoting into preallocated buffers; 3. estimate `rcond = 1 / (|G|_1 |G^-1|_1)` and reject
//!    a (numerically) singular G.
//!
//! Cost: O(n_a^3) when G is set (no allocation after the first one of that size); O(n_a^2) per
//! use.

use crate::error::{Error, Result};
use nalgebra::DMatrix;
use planar_multibody::{Location, Real};

/// Smallest accepted reciprocal condition number of G.
pub const MIN_RCOND: Real = 1e-12;

/// An invertible n_a x n_a mapping from `[yd2; yd3]` to the actuated joint velocities, with its
/// inverse.
#[derive(Clone, Debug, PartialEq)]
pub struct Mapping {
    g: DMatrix<Real>,
    g_inv: DMatrix<Real>,
    work: DMatrix<Real>,
    rcond: Real,
    identity: bool,
}

impl Mapping {
    /// From the matrix G (rows: actuated joints in model order; columns: y2, then y3).
    pub fn new(g: DMatrix<Real>) -> Result<Self> {
        let n = g.nrows();
        let mut m = Mapping {
            g: DMatrix::zeros(n, n),
            g_inv: DMatrix::zeros(n, n),
            work: DMatrix::zeros(n, n),
            rcond: 0.0,
            identity: false,
        };
        m.set(&g)?;
        Ok(m)
    }

    /// From rows of G (`rows[i]` is the row of actuated joint i), e.g. `[[1, 0], [-1, 1]]`.
    pub fn from_rows(rows: &[Vec<Real>]) -> Result<Self> {
        let n = rows.len();
        if let Some(r) = rows.iter().find(|r| r.len() != n) {
            return Err(Error::MappingSize { expected: n, rows: n, cols: r.len() });
        }
        Self::new(DMatrix::from_fn(n, n, |i, j| rows[i][j]))
    }

    /// The identity: y2 is the first actuated joint, y3 the others as they are.
    pub fn identity(n_a: usize) -> Result<Self> {
        Self::new(DMatrix::identity(n_a, n_a))
    }

    /// y2 is actuated joint `k` (0-based among the actuated joints); y3 are the others in model
    /// order.
    pub fn single_joint(n_a: usize, k: usize) -> Result<Self> {
        if k >= n_a {
            return Err(planar_multibody::Error::IndexOutOfRange {
                what: "balancing joint",
                index: k,
                len: n_a,
            }
            .into());
        }
        let mut g = DMatrix::zeros(n_a, n_a);
        g[(k, 0)] = 1.0;
        for (col, i) in (1..).zip((0..n_a).filter(|&i| i != k)) {
            g[(i, col)] = 1.0;
        }
        Self::new(g)
    }

    /// y2 moves the actuated joints along `direction` (the first column of G); y3 are the unit
    /// motions of the other joints, leaving out the joint with the largest |direction| entry
    /// (the first such one). For `direction = [1, -1]` this is the paper's `G = [[1, 0], [-1, 1]]`
    /// of section 5 (after 13.5 s).
    pub fn balance_direction(direction: &[Real]) -> Result<Self> {
        let n = direction.len();
        let mut pivot = 0;
        for (i, d) in direction.iter().enumerate() {
            if d.abs() > direction[pivot].abs() {
                pivot = i;
            }
        }
        let mut g = DMatrix::zeros(n, n);
        for i in 0..n {
            g[(i, 0)] = direction[i];
        }
        for (col, i) in (1..).zip((0..n).filter(|&i| i != pivot)) {
            g[(i, col)] = 1.0;
        }
        Self::new(g)
    }

    /// Replaces G in place (same size), for a redefinition of y2 at run time. On error the
    /// previous G is kept.
    pub fn set(&mut self, g: &DMatrix<Real>) -> Result<()> {
        let n = self.g.nrows();
        if g.nrows() != n || g.ncols() != n {
            return Err(Error::MappingSize { expected: n, rows: g.nrows(), cols: g.ncols() });
        }
        if let Some(k) = g.iter().position(|x| !x.is_finite()) {
            return Err(planar_multibody::Error::NonFinite {
                what: "G",
                at: Location::Entry { row: k % n, col: k / n },
            }
            .into());
        }
        if n == 0 {
            return Err(Error::MappingSize { expected: 1, rows: 0, cols: 0 });
        }
        self.work.copy_from(g);
        let mut inv = std::mem::replace(&mut self.g_inv, DMatrix::zeros(0, 0));
        let ok = gauss_jordan(&mut self.work, &mut inv);
        let rcond = if ok { 1.0 / (norm1(g) * norm1(&inv)) } else { 0.0 };
        if rcond.is_nan() || rcond <= MIN_RCOND {
            // restore the previous inverse
            self.work.copy_from(&self.g);
            gauss_jordan(&mut self.work, &mut inv);
            self.g_inv = inv;
            return Err(Error::SingularMapping { rcond: if rcond.is_finite() { rcond } else { 0.0 } });
        }
        self.g.copy_from(g);
        self.g_inv = inv;
        self.rcond = rcond;
        self.identity = (0..n).all(|i| (0..n).all(|j| g[(i, j)] == if i == j { 1.0 } else { 0.0 }));
        Ok(())
    }

    /// Number of actuated joints.
    pub fn n(&self) -> usize {
        self.g.nrows()
    }

    /// G.
    pub fn g(&self) -> &DMatrix<Real> {
        &self.g
    }

    /// G^-1.
    pub fn g_inv(&self) -> &DMatrix<Real> {
        &self.g_inv
    }

    /// Whether G is exactly the identity (y = q_a; the products are then skipped).
    pub fn is_identity(&self) -> bool {
        self.identity
    }

    /// Estimate of G's reciprocal condition number in the 1-norm.
    pub fn rcond(&self) -> Real {
        self.rcond
    }

    /// `y = G^-1 q_a` (also for velocities and accelerations).
    pub fn y_from_qa(&self, qa: &[Real], y: &mut [Real]) {
        if self.identity {
            y.copy_from_slice(qa);
            return;
        }
        mul(&self.g_inv, qa, y);
    }

    /// `q_a = G y`.
    pub fn qa_from_y(&self, y: &[Real], qa: &mut [Real]) {
        mul(&self.g, y, qa);
    }

    /// `u = G^T tau_a` (the generalized forces of y from the actuated joint forces; the inverse
    /// of eq. 43).
    pub fn u_from_tau(&self, tau_a: &[Real], u: &mut [Real]) {
        if self.identity {
            u.copy_from_slice(tau_a);
            return;
        }
        mul_transposed(&self.g, tau_a, u);
    }

    /// `tau_a = G^-T u` (eq. 43).
    pub fn tau_from_u(&self, u: &[Real], tau_a: &mut [Real]) {
        mul_transposed(&self.g_inv, u, tau_a);
    }
}

/// `out = a x`, each entry summed in column order, on the column-major storage cut to its
/// shape (one bounds check per vector instead of one per entry).
fn mul(a: &DMatrix<Real>, x: &[Real], out: &mut [Real]) {
    let (r, c) = a.shape();
    let (a, x, out) = (&a.as_slice()[..r * c], &x[..c], &mut out[..r]);
    for i in 0..r {
        let mut s = 0.0;
        for j in 0..c {
            s += a[j * r + i] * x[j];
        }
        out[i] = s;
    }
}

/// `out = a^T x` for a square `a`, each entry the dot product of a column with `x` in row order.
fn mul_transposed(a: &DMatrix<Real>, x: &[Real], out: &mut [Real]) {
    let n = a.nrows();
    let (x, out) = (&x[..n], &mut out[..n]);
    for (o, col) in out.iter_mut().zip(a.as_slice().chunks_exact(n)) {
        let mut s = 0.0;
        for i in 0..n {
            s += col[i] * x[i];
        }
        *o = s;
    }
}

fn norm1(a: &DMatrix<Real>) -> Real {
    (0..a.ncols()).map(|j| a.column(j).iter().map(|x| x.abs()).sum::<Real>()).fold(0.0, Real::max)
}

/// Inverts `a` (destroyed) into `inv` by Gauss-Jordan elimination with partial pivoting.
/// Returns false on a zero pivot.
fn gauss_jordan(a: &mut DMatrix<Real>, inv: &mut DMatrix<Real>) -> bool {
    let n = a.nrows();
    if inv.nrows() != n || inv.ncols() != n {
        *inv = DMatrix::zeros(n, n);
    }
    inv.fill_with_identity();
    let scale = a.iter().fold(0.0 as Real, |m, x| m.max(x.abs()));
    for c in 0..n {
        let mut p = c;
        for r in c + 1..n {
            if a[(r, c)].abs() > a[(p, c)].abs() {
                p = r;
            }
        }
        let piv = a[(p, c)];
        if piv.is_nan() || piv.abs() <= Real::EPSILON * scale * 1e-3 {
            return false;
        }
        if p != c {
            a.swap_rows(p, c);
            inv.swap_rows(p, c);
        }
        for j in 0..n {
            a[(c, j)] /= piv;
            inv[(c, j)] /= piv;
        }
        for r in 0..n {
            if r != c {
                let f = a[(r, c)];
                if f != 0.0 {
                    for j in 0..n {
                        a[(r, j)] -= f * a[(c, j)];
                        inv[(r, j)] -= f * inv[(c, j)];
                    }
                }
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_mapping_and_inverse() {
        let m = Mapping::balance_direction(&[1.0, -1.0]).unwrap();
        assert_eq!(m.g(), &DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0, 1.0]));
        let prod = m.g() * m.g_inv();
        assert!((prod - DMatrix::<Real>::identity(2, 2)).norm() < 1e-15);
        // y = G^-1 q_a: y2 = q2, y3 = q2 + q3
        let mut y = [0.0; 2];
        m.y_from_qa(&[0.3, 0.5], &mut y);
        assert!((y[0] - 0.3).abs() < 1e-15 && (y[1] - 0.8).abs() < 1e-15);
    }

    #[test]
    fn singular_rejected_and_previous_kept() {
        let mut m = Mapping::identity(2).unwrap();
        let bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert!(matches!(m.set(&bad), Err(Error::SingularMapping { .. })));
        assert_eq!(m.g(), &DMatrix::<Real>::identity(2, 2));
        assert_eq!(m.g_inv(), &DMatrix::<Real>::identity(2, 2));
        assert!(matches!(Mapping::new(DMatrix::zeros(2, 3)), Err(Error::MappingSize { .. })));
        let mut nan = DMatrix::<Real>::identity(2, 2);
        nan[(1, 0)] = Real::NAN;
        assert!(matches!(Mapping::new(nan), Err(Error::Model(planar_multibody::Error::NonFinite { .. }))));
    }

    #[test]
    fn single_joint_is_a_permutation() {
        let m = Mapping::single_joint(3, 1).unwrap();
        let mut qa = [0.0; 3];
        m.qa_from_y(&[1.0, 2.0, 3.0], &mut qa);
        assert_eq!(qa, [2.0, 1.0, 3.0]);
    }
}
