//! Small dense kernels on preallocated buffers (no allocation): LU with partial pivoting and
//! Cholesky, on the leading `n x n` block of a column-major nalgebra matrix.
//!
//! These are the systems of the loop projection (K_z, of size = number of constraint rows, and
//! G^T H G, of size = degrees of freedom): a few to a few dozen rows, where a hand-written
//! O(n^3 / 3) elimination is faster than a general library call.

use crate::spatial::Real;
use nalgebra::DMatrix;

/// LU factorisation with partial pivoting of the leading `n x n` block of `a`, in place:
/// `P A = L U`, L unit lower, `perm[i]` the original row in position i. Returns the smallest
/// `|u_ii|` divided by the largest absolute entry of the block (0 for an exactly singular
/// matrix) and the column where it occurred.
pub(crate) fn lu_factor(a: &mut DMatrix<Real>, n: usize, perm: &mut [usize]) -> (Real, usize) {
    let mut scale: Real = 0.0;
    for j in 0..n {
        for i in 0..n {
            scale = scale.max(a[(i, j)].abs());
        }
    }
    for (i, p) in perm.iter_mut().enumerate().take(n) {
        *p = i;
    }
    if scale == 0.0 || !scale.is_finite() {
        return (0.0, 0);
    }
    let mut min_piv = Real::INFINITY;
    let mut min_col = 0;
    for k in 0..n {
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for i in k + 1..n {
            let v = a[(i, k)].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if best / scale < min_piv {
            min_piv = best / scale;
            min_col = k;
        }
        if best == 0.0 {
            return (0.0, k);
        }
        if p != k {
            perm.swap(p, k);
            for j in 0..n {
                let t = a[(k, j)];
                a[(k, j)] = a[(p, j)];
                a[(p, j)] = t;
            }
        }
        let inv = 1.0 / a[(k, k)];
        let lda = a.nrows();
        let data = a.as_mut_slice();
        for i in k + 1..n {
            data[i + k * lda] *= inv;
        }
        // column-oriented update: column j -= a_kj * (column k below the diagonal)
        let (left, right) = data.split_at_mut((k + 1) * lda);
        let col_k = &left[k * lda + k + 1..k * lda + n];
        for j in k + 1..n {
            let col_j = &mut right[(j - k - 1) * lda..(j - k - 1) * lda + n];
            let akj = col_j[k];
            if akj != 0.0 {
                for (x, &l) in col_j[k + 1..n].iter_mut().zip(col_k) {
                    *x -= l * akj;
                }
            }
        }
    }
    (min_piv, min_col)
}

/// Solves `A x = b` in place with the factor of [`lu_factor`]; `tmp` has length >= n.
pub(crate) fn lu_solve(a: &DMatrix<Real>, n: usize, perm: &[usize], b: &mut [Real], tmp: &mut [Real]) {
    let lda = a.nrows();
    let data = a.as_slice();
    for i in 0..n {
        tmp[i] = b[perm[i]];
    }
    // L y = P b, column by column
    for j in 0..n {
        let t = tmp[j];
        if t != 0.0 {
            let col = &data[j * lda + j + 1..j * lda + n];
            for (x, &l) in tmp[j + 1..n].iter_mut().zip(col) {
                *x -= l * t;
            }
        }
    }
    // U x = y, column by column
    for j in (0..n).rev() {
        let t = tmp[j] / data[j * lda + j];
        tmp[j] = t;
        if t != 0.0 {
            let col = &data[j * lda..j * lda + j];
            for (x, &u) in tmp[..j].iter_mut().zip(col) {
                *x -= u * t;
            }
        }
    }
    b[..n].copy_from_slice(&tmp[..n]);
}

/// Solves `A^T x = b` in place with the factor of [`lu_factor`]; `tmp` has length >= n.
pub(crate) fn lu_solve_transpose(
    a: &DMatrix<Real>,
    n: usize,
    perm: &[usize],
    b: &mut [Real],
    tmp: &mut [Real],
) {
    // A^T = U^T L^T P: solve U^T w = b, L^T v = w, x = P^T v
    for i in 0..n {
        let mut s = b[i];
        for j in 0..i {
            s -= a[(j, i)] * tmp[j];
        }
        tmp[i] = s / a[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = tmp[i];
        for j in i + 1..n {
            s -= a[(j, i)] * tmp[j];
        }
        tmp[i] = s;
    }
    for i in 0..n {
        b[perm[i]] = tmp[i];
    }
}

/// Cholesky factorisation `A = L L^T` of the leading `n x n` block (lower triangle used and
/// overwritten). Errors with the index and value of the first non-positive pivot, measured
/// relative to the largest diagonal entry (`rel_tol`).
pub(crate) fn chol_factor(a: &mut DMatrix<Real>, n: usize, rel_tol: Real) -> Result<(), (usize, Real)> {
    let ld = a.nrows();
    chol_factor_in(a.as_mut_slice(), ld, n, rel_tol)
}

/// Solves `A x = b` in place with the factor of [`chol_factor`].
pub(crate) fn chol_solve(a: &DMatrix<Real>, n: usize, b: &mut [Real]) {
    chol_solve_in(a.as_slice(), a.nrows(), n, b)
}

/// [`chol_factor`] on the leading `n x n` block of a column-major array with leading
/// dimension `ld` (entry `(i, j)` at `i + j ld`).
pub(crate) fn chol_factor_in(
    a: &mut [Real],
    ld: usize,
    n: usize,
    rel_tol: Real,
) -> Result<(), (usize, Real)> {
    let mut dmax: Real = 0.0;
    for i in 0..n {
        dmax = dmax.max(a[i + i * ld].abs());
    }
    for j in 0..n {
        let mut d = a[j + j * ld];
        for k in 0..j {
            d -= a[j + k * ld] * a[j + k * ld];
        }
        // `!(d > x)` also catches NaN
        if !(d > rel_tol * dmax) {
            return Err((j, d / dmax.max(Real::MIN_POSITIVE)));
        }
        let l = d.sqrt();
        a[j + j * ld] = l;
        let inv = 1.0 / l;
        for i in j + 1..n {
            let mut s = a[i + j * ld];
            for k in 0..j {
                s -= a[i + k * ld] * a[j + k * ld];
            }
            a[i + j * ld] = s * inv;
        }
    }
    Ok(())
}

/// [`chol_solve`] with the factor of [`chol_factor_in`].
pub(crate) fn chol_solve_in(a: &[Real], ld: usize, n: usize, b: &mut [Real]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i + k * ld] * b[k];
        }
        b[i] = s / a[i + i * ld];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k + i * ld] * b[k];
        }
        b[i] = s / a[i + i * ld];
    }
}

/// `C = A B` for column-major matrices (sizes taken from the operands; C must be
/// `A.nrows() x B.ncols()`), column by column as contiguous axpys. Unlike a packed gemm it
/// needs no scratch memory, so it never allocates.
pub(crate) fn mat_mul(c: &mut DMatrix<Real>, a: &DMatrix<Real>, b: &DMatrix<Real>) {
    let (m, k) = (a.nrows(), a.ncols());
    let a_s = a.as_slice();
    let b_s = b.as_slice();
    let c_s = c.as_mut_slice();
    for (j, c_col) in c_s.chunks_exact_mut(m.max(1)).enumerate().take(b.ncols()) {
        c_col.iter_mut().for_each(|x| *x = 0.0);
        let b_col = &b_s[j * k..(j + 1) * k];
        for (p, &bpj) in b_col.iter().enumerate() {
            if bpj != 0.0 {
                let a_col = &a_s[p * m..(p + 1) * m];
                for (ci, &ai) in c_col.iter_mut().zip(a_col) {
                    *ci += ai * bpj;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_and_cholesky_solve_known_systems() {
        let a0 = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0]);
        let x = [1.0, -2.0, 0.5];
        let b: Vec<Real> = (0..3).map(|i| (0..3).map(|j| a0[(i, j)] * x[j]).sum()).collect();
        let mut a = a0.clone();
        let mut perm = [0; 3];
        let mut tmp = [0.0; 3];
        let (piv, _) = lu_factor(&mut a, 3, &mut perm);
        assert!(piv > 0.1);
        let mut y = b.clone();
        lu_solve(&a, 3, &perm, &mut y, &mut tmp);
        for i in 0..3 {
            assert!((y[i] - x[i]).abs() < 1e-14);
        }
        let bt: Vec<Real> = (0..3).map(|i| (0..3).map(|j| a0[(j, i)] * x[j]).sum()).collect();
        let mut y = bt.clone();
        lu_solve_transpose(&a, 3, &perm, &mut y, &mut tmp);
        for i in 0..3 {
            assert!((y[i] - x[i]).abs() < 1e-14);
        }
        let s0 = &a0.transpose() * &a0;
        let bs: Vec<Real> = (0..3).map(|i| (0..3).map(|j| s0[(i, j)] * x[j]).sum()).collect();
        let mut s = s0.clone();
        chol_factor(&mut s, 3, 1e-14).unwrap();
        let mut y = bs.clone();
        chol_solve(&s, 3, &mut y);
        for i in 0..3 {
            assert!((y[i] - x[i]).abs() < 1e-12);
        }
        let mut c = DMatrix::zeros(3, 3);
        mat_mul(&mut c, &a0, &s0);
        assert!((c - &a0 * &s0).amax() < 1e-14);
        let mut sing = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert!(chol_factor(&mut sing, 2, 1e-12).is_err());
    }
}
