//! A small dense solver of the continuous-time algebraic Riccati equation (CARE) of the
//! linear-quadratic regulator,
//!
//! ```text
//! A^T P + P A - P B R^-1 B^T P + Q = 0,     K = R^-1 B^T P,     u = -K x,
//! ```
//!
//! for the stabilising solution `P = P^T >= 0` (the one that makes `A - B K` stable).
//!
//! Method: the matrix sign function of the Hamiltonian (J. D. Roberts, Int. J. Control 32, 1980;
//! with the determinant scaling of R. Byers, Linear Algebra Appl. 85, 1987), then Newton-Kleinman
//! refinement (D. L. Kleinman, IEEE TAC 13, 1968). It needs no ordered Schur form (which
//! nalgebra lacks) and no stabilising gain to start from:
//!
//! 1. `Z = [[A, -B R^-1 B^T], [-Q, -A^T]]` (the Hamiltonian, 2n x 2n);
//! 2. `Z <- (Z / c + c Z^-1) / 2` with `c = |det Z|^(1/2n)` until it stops changing: `W =
//!    sign(Z)`. The stable invariant subspace `[I; P]` is the null space of `W + I`, so
//! 3. `[W12; W22 + I] P = -[W11 + I; W21]`, solved in the least-squares sense (SVD); a
//!    rank-deficient left side means the stable subspace is not a graph over the states;
//! 4. up to [`NEWTON_STEPS`] Newton-Kleinman steps, each a Lyapunov equation
//!    `(A - B K)^T P' + P' (A - B K) = -(Q + K^T R K)` solved through its Kronecker form
//!    (`n^2` unknowns; meant for the tens of states of a planar robot), kept while the residual
//!    falls;
//! 5. checks: the relative residual below [`RESIDUAL_TOL`] and every eigenvalue of `A - B K` in
//!    the open left half plane.
//!
//! Failure modes, as typed errors: a Hamiltonian with an eigenvalue on (or numerically near) the
//! imaginary axis makes `Z` singular or the iteration stall; an unstabilisable pair `(A, B)` (an
//! unstable mode that no input reaches) or an undetectable `(Q, A)` leaves step 3 rank deficient
//! or the closed loop unstable: [`Error::NotStabilisable`]; no convergence within
//! [`MAX_SIGN_ITERATIONS`], or a final residual above the tolerance: [`Error::RiccatiNotConverged`].
//!
//! Cost: O(n^3) per sign iteration (typically 10 to 30 of them), O(n^6) per Newton step through
//! the Kronecker form; it runs once per linearisation, never per control step.

use crate::error::{Error, Result};
use nalgebra::DMatrix;
use planar_multibody::Real;

/// Most sign-function iterations before giving up.
pub const MAX_SIGN_ITERATIONS: usize = 100;
/// Most Newton-Kleinman refinement steps.
pub const NEWTON_STEPS: usize = 4;
/// The largest accepted relative residual `|A^T P + P A - P G P + Q| / (|A^T P| + |P A| + |P G
/// P| + |Q|)` (Frobenius norms).
pub const RESIDUAL_TOL: Real = 1e-9;

/// The stabilising solution of the CARE and its gain.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// `P` (symmetric, n x n).
    pub p: DMatrix<Real>,
    /// `K = R^-1 B^T P` (m x n).
    pub k: DMatrix<Real>,
    /// The relative residual of the equation at `P` (see [`RESIDUAL_TOL`]).
    pub residual: Real,
    /// The largest real part among the eigenvalues of `A - B K` (negative).
    pub max_closed_loop_real: Real,
    /// Sign-function iterations used.
    pub sign_iterations: usize,
}

/// The stabilising solution of `A^T P + P A - P B R^-1 B^T P + Q = 0` (module documentation).
pub fn care(a: &DMatrix<Real>, b: &DMatrix<Real>, q: &DMatrix<Real>, r: &DMatrix<Real>) -> Result<Solution> {
    let n = a.nrows();
    let m = b.ncols();
    let bad = |what, reason: String| Err(Error::RiccatiInput { what, reason });
    if n == 0 || a.ncols() != n {
        return bad("A", format!("must be square and non-empty, got {} x {}", a.nrows(), a.ncols()));
    }
    if b.nrows() != n || m == 0 {
        return bad("B", format!("must be {n} x m with m >= 1, got {} x {}", b.nrows(), b.ncols()));
    }
    if q.shape() != (n, n) {
        return bad("Q", format!("must be {n} x {n}, got {} x {}", q.nrows(), q.ncols()));
    }
    if r.shape() != (m, m) {
        return bad("R", format!("must be {m} x {m}, got {} x {}", r.nrows(), r.ncols()));
    }
    for (what, x) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
        if x.iter().any(|v| !v.is_finite()) {
            return bad(what, "non-finite entry".into());
        }
    }
    for (what, x) in [("Q", q), ("R", r)] {
        let asym = (x - x.transpose()).amax();
        if asym > 1e-12 * x.amax().max(1.0) {
            return bad(what, format!("must be symmetric (asymmetry {asym:e})"));
        }
    }
    let Some(r_chol) = r.clone().cholesky() else {
        return bad("R", "must be positive definite".into());
    };
    let r_inv = r_chol.inverse();
    let g = b * &r_inv * b.transpose();
    // 1. the Hamiltonian
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    // 2. the sign function with determinant scaling
    let mut iterations = 0;
    let mut change = Real::INFINITY;
    while iterations < MAX_SIGN_ITERATIONS {
        iterations += 1;
        let lu = z.clone().lu();
        let det = lu.determinant();
        let Some(z_inv) = lu.try_inverse().filter(|_| det.is_finite() && det != 0.0) else {
            return Err(Error::NotStabilisable {
                reason: "the Hamiltonian is singular: it has an eigenvalue on the imaginary axis".into(),
            });
        };
        let c = det.abs().powf(1.0 / (2 * n) as Real);
        let next = (&z / c + &z_inv * c) * 0.5;
        change = (&next - &z).norm() / next.norm();
        z = next;
        if !change.is_finite() {
            break;
        }
        if change < 1e-13 {
            break;
        }
    }
    if !(change < 1e-8) {
        // an eigenvalue near the imaginary axis makes the iteration stall or blow up
        return Err(Error::RiccatiNotConverged { iterations, residual: change });
    }
    // 3. the stable invariant subspace [I; P]
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(z.view((n, n), (n, n)) + DMatrix::identity(n, n)));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(z.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-z.view((n, 0), (n, n))));
    let svd = lhs.svd(true, true);
    let (s_max, s_min) = (svd.singular_values.max(), svd.singular_values.min());
    if !(s_min > 1e-10 * s_max) {
        return Err(Error::NotStabilisable {
            reason: format!(
                "the stable invariant subspace of the Hamiltonian is not a graph over the states \
                 (singular value ratio {:e}): an unstable mode is not reachable by the inputs",
                s_min / s_max
            ),
        });
    }
    let mut p = svd.solve(&rhs, 0.0).map_err(|e| Error::NotStabilisable { reason: e.to_string() })?;
    p = (&p + p.transpose()) * 0.5;
    // 4. Newton-Kleinman refinement while it helps
    let mut res = residual(a, &g, q, &p);
    for _ in 0..NEWTON_STEPS {
        if res < 1e-14 {
            break;
        }
        let k = &r_inv * b.transpose() * &p;
        let a_cl = a - b * &k;
        let rhs = -(q + k.transpose() * r * &k);
        let Some(next) = lyapunov(&a_cl, &rhs) else { break };
        let next = (&next + next.transpose()) * 0.5;
        let res_next = residual(a, &g, q, &next);
        if !(res_next < res) {
            break;
        }
        p = next;
        res = res_next;
    }
    // 5. checks
    if !(res <= RESIDUAL_TOL) {
        return Err(Error::RiccatiNotConverged { iterations, residual: res });
    }
    let k = &r_inv * b.transpose() * &p;
    let a_cl = a - b * &k;
    let max_re = a_cl.complex_eigenvalues().iter().map(|z| z.re).fold(Real::NEG_INFINITY, Real::max);
    if !(max_re < 0.0) {
        return Err(Error::NotStabilisable {
            reason: format!("the closed loop A - B K has an eigenvalue with real part {max_re:e} >= 0"),
        });
    }
    Ok(Solution { p, k, residual: res, max_closed_loop_real: max_re, sign_iterations: iterations })
}

/// The relative residual of the CARE at `p` (Frobenius norms; see [`RESIDUAL_TOL`]).
pub fn residual(a: &DMatrix<Real>, g: &DMatrix<Real>, q: &DMatrix<Real>, p: &DMatrix<Real>) -> Real {
    let atp = a.transpose() * p;
    let pa = p * a;
    let pgp = p * g * p;
    let r = &atp + &pa - &pgp + q;
    let scale = atp.norm() + pa.norm() + pgp.norm() + q.norm();
    if scale > 0.0 { r.norm() / scale } else { r.norm() }
}

/// The solution `X` of `F^T X + X F = M` through the Kronecker form
/// `(I (x) F^T + F^T (x) I) vec X = vec M` (None if that matrix is singular).
fn lyapunov(f: &DMatrix<Real>, m: &DMatrix<Real>) -> Option<DMatrix<Real>> {
    let n = f.nrows();
    let mut big = DMatrix::zeros(n * n, n * n);
    // column-major vec: X[(i, j)] is unknown i + n j
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            // (F^T X)[(i, j)] = sum_k F[(k, i)] X[(k, j)]
            for k in 0..n {
                big[(row, k + n * j)] += f[(k, i)];
            }
            // (X F)[(i, j)] = sum_k X[(i, k)] F[(k, j)]
            for k in 0..n {
                big[(row, i + n * k)] += f[(k, j)];
            }
        }
    }
    let vec_m = DMatrix::from_column_slice(n * n, 1, m.as_slice());
    let x = big.lu().solve(&vec_m)?;
    Some(DMatrix::from_column_slice(n, n, x.as_slice()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(rows: usize, cols: usize, v: &[Real]) -> DMatrix<Real> {
        DMatrix::from_row_slice(rows, cols, v)
    }

    #[test]
    fn scalar_closed_form() {
        // a p + p a - p^2 b^2 / r + q = 0: p = r (a + sqrt(a^2 + b^2 q / r)) / b^2
        for (a, b, q, r) in [(1.0, 1.0, 1.0, 1.0), (-2.0, 0.5, 3.0, 0.1), (5.0, 2.0, 0.01, 4.0)] {
            let s = care(&m(1, 1, &[a]), &m(1, 1, &[b]), &m(1, 1, &[q]), &m(1, 1, &[r])).unwrap();
            let p = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
            assert!((s.p[(0, 0)] - p).abs() < 1e-12 * p, "a {a}: {} vs {p}", s.p[(0, 0)]);
            assert!((s.k[(0, 0)] - b * p / r).abs() < 1e-12 * p * b / r);
            // closed loop a - b k = -sqrt(a^2 + b^2 q / r)
            assert!((s.max_closed_loop_real + (a * a + b * b * q / r).sqrt()).abs() < 1e-10);
        }
    }

    #[test]
    fn double_integrator_closed_form() {
        // x'' = u, Q = I, R = 1: P = [[sqrt 3, 1], [1, sqrt 3]], K = [1, sqrt 3]
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let s = care(&a, &b, &DMatrix::identity(2, 2), &m(1, 1, &[1.0])).unwrap();
        let r3 = (3.0 as Real).sqrt();
        let p = m(2, 2, &[r3, 1.0, 1.0, r3]);
        assert!((&s.p - &p).amax() < 1e-12, "{}", s.p);
        assert!((s.k[(0, 0)] - 1.0).abs() < 1e-12 && (s.k[(0, 1)] - r3).abs() < 1e-12);
        // the closed loop lambda^2 + sqrt 3 lambda + 1: real part -sqrt(3)/2
        assert!((s.max_closed_loop_real + r3 / 2.0).abs() < 1e-12);
    }

    #[test]
    fn unstable_coupled_system_residual_and_stability() {
        // a 4-state unstable system, two inputs, non-diagonal weights
        let a =
            m(4, 4, &[0.0, 1.0, 0.0, 0.0, 9.0, 0.0, -2.0, 0.1, 0.0, 0.0, 0.0, 1.0, -3.0, 0.5, 12.0, -0.2]);
        let b = m(4, 2, &[0.0, 0.0, 1.0, 0.3, 0.0, 0.0, -0.5, 2.0]);
        let q = m(4, 4, &[10.0, 1.0, 0.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        let r = m(2, 2, &[1.0, 0.2, 0.2, 0.5]);
        let s = care(&a, &b, &q, &r).unwrap();
        let g = &b * r.clone().try_inverse().unwrap() * b.transpose();
        let abs = (a.transpose() * &s.p + &s.p * &a - &s.p * &g * &s.p + &q).amax();
        assert!(abs < 1e-10 * s.p.amax(), "absolute residual {abs:e}");
        assert!(s.residual < 1e-12, "relative residual {:e}", s.residual);
        assert!((&s.p - s.p.transpose()).amax() == 0.0, "symmetric");
        assert!(s.p.clone().cholesky().is_some(), "positive definite");
        let a_cl = &a - &b * &s.k;
        assert!(a_cl.complex_eigenvalues().iter().all(|z| z.re < 0.0));
        assert!(s.max_closed_loop_real < 0.0);
    }

    #[test]
    fn unreachable_unstable_mode_is_not_stabilisable() {
        // the mode x1' = x1 sees no input
        let a = m(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let e = care(&a, &b, &DMatrix::identity(2, 2), &m(1, 1, &[1.0])).unwrap_err();
        assert!(matches!(e, Error::NotStabilisable { .. }), "{e}");
    }

    #[test]
    fn imaginary_axis_eigenvalue_is_an_error() {
        // an undamped oscillator that neither the input nor the cost sees
        let a = m(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        let b = m(2, 1, &[0.0, 0.0]);
        let e = care(&a, &b, &DMatrix::zeros(2, 2), &m(1, 1, &[1.0])).unwrap_err();
        assert!(matches!(e, Error::NotStabilisable { .. } | Error::RiccatiNotConverged { .. }), "{e}");
    }

    #[test]
    fn bad_input_names_the_matrix() {
        let a = DMatrix::identity(2, 2);
        let b = m(2, 1, &[0.0, 1.0]);
        let e = care(&a, &b, &DMatrix::identity(3, 3), &m(1, 1, &[1.0])).unwrap_err();
        assert!(matches!(e, Error::RiccatiInput { what: "Q", .. }), "{e}");
        let e = care(&a, &b, &DMatrix::identity(2, 2), &m(1, 1, &[-1.0])).unwrap_err();
        assert!(matches!(e, Error::RiccatiInput { what: "R", .. }), "{e}");
        let e =
            care(&a, &m(2, 1, &[Real::NAN, 1.0]), &DMatrix::identity(2, 2), &m(1, 1, &[1.0])).unwrap_err();
        assert!(matches!(e, Error::RiccatiInput { what: "B", .. }), "{e}");
    }
}
