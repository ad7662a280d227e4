//! Assembly: bring a guess `q` onto the constraint manifold `phi(q) = 0`, and `qd` onto
//! `K qd = 0`, holding the independent coordinates (RBDA chapter 8).
//!
//! Position assembly solves `phi(y, z) = 0` for the dependent coordinates z with y fixed, by
//! Newton's method on `K_z dz = -phi`; with redundant rows (more rows than z) it is
//! Gauss-Newton on `min |phi|^2`, `(K_z^T K_z) dz = -K_z^T phi`. A Levenberg-Marquardt damping
//! `mu` is added only when a full step does not reduce `|phi|`, so that near a solution the
//! convergence is quadratic and the guess selects the branch (elbow up or down) that Newton
//! reaches from it.
//!
//! 1. `phi`, `K` at the guess; choose the partition if none (the guess's best z);
//! 2. while `max |phi| > tol`: form `A = K_z^T K_z + mu diag`, `b = -K_z^T phi`; Cholesky
//!    solve; try `z + dz`; accept if `|phi|` decreased (then `mu /= 4`), else undo and
//!    `mu = max(4 mu, 1e-9)` (relative to the diagonal); the minimum-norm projection below runs
//!    the same loop with its own step;
//! 3. stop with [`Error::LoopNotClosed`] (naming the loop joint with the largest residual)
//!    after `max_iterations` or when `mu` grows past `1e10`.
//!
//! Velocity assembly: `qd <- G qd_y` (the independent rates held, the dependent ones solved).
//!
//! Minimal-change projection ([`project_positions`], [`project_velocities`]), for a state that
//! should move as little as possible rather than hold chosen coordinates (what a command line
//! `--assemble` means): Gauss-Newton with minimum-norm steps
//! `dq = -K^T (K K^T + mu I)^-1 phi` (all coordinates move), and the orthogonal projection
//! `qd <- qd - K^T (K K^T)^-1 K qd` onto the null space of K.
//!
//! Cost: O(iterations (m d + m r^2 + r^3)) (minimum norm: O(iterations (m^2 n + m^3))).
//! Allocates nothing.

use super::constraints::{check_model, positions_unchecked};
use super::dense::{chol_factor, chol_solve};
use super::projection::{build_g, factor_kz, partition_impl};
use super::{LoopData, constraint_name};
use crate::algorithms::kinematics::poses;
use crate::error::{Error, Result, check_vec};
use crate::model::Model;
use crate::spatial::Real;

/// Settings of position assembly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AssemblyOptions {
    /// Convergence tolerance on the largest absolute residual (m or rad).
    pub tol: Real,
    /// Largest number of Newton iterations.
    pub max_iterations: usize,
}

impl Default for AssemblyOptions {
    fn default() -> Self {
        AssemblyOptions { tol: 1e-12, max_iterations: 100 }
    }
}

fn sq_norm(v: &nalgebra::DVector<Real>) -> Real {
    v.iter().map(|x| x * x).sum()
}

fn max_abs_row(ld: &LoopData) -> (Real, usize) {
    let mut best = (0.0, 0);
    for (i, x) in ld.residual.iter().enumerate() {
        if x.is_nan() || x.abs() > best.0 {
            best = (x.abs(), i);
        }
    }
    best
}

/// Moves the dependent coordinates of `q` (in place) until `max |phi(q)| <= tol`, holding the
/// independent ones. Returns the number of iterations. Errors with the final residual and the
/// loop joint's name when the loop cannot be closed from this guess.
pub fn assemble(
    model: &Model,
    ld: &mut LoopData,
    q: &mut [Real],
    options: &AssemblyOptions,
) -> Result<usize> {
    check_vec("q", q, model.nv())?;
    check_model(model, ld)?;
    if ld.rows == 0 {
        return Ok(0);
    }
    poses(model, &mut ld.tree, q);
    positions_unchecked(model, ld, q);
    if !ld.partition_valid {
        // redundant rows are fine here (Gauss-Newton); the projection reports them later
        let allow = ld.settings.allow_redundant;
        partition_impl(model, ld, true)?;
        if ld.rank < ld.rows && !allow {
            ld.partition_valid = false;
            return assemble_with_current(model, ld, q, options, true);
        }
    }
    assemble_with_current(model, ld, q, options, false)
}

fn assemble_with_current(
    model: &Model,
    ld: &mut LoopData,
    q: &mut [Real],
    options: &AssemblyOptions,
    temporary_partition: bool,
) -> Result<usize> {
    // when the partition was made only for this call, it is dropped at the end: re-partitioning
    // inside the loop would otherwise change z
    let r = levenberg_marquardt(model, ld, q, options, Step::Held);
    if temporary_partition {
        ld.partition_valid = false;
    }
    r
}

/// The two Gauss-Newton steps of position assembly.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Step {
    /// The dependent coordinates z only, the independent ones held:
    /// `(K_z^T K_z + mu D) dz = -K_z^T phi` (size `nz`).
    Held,
    /// All coordinates, the minimum-norm step `dq = -K^T (K K^T + mu D)^-1 phi` (size `m`);
    /// a small floor on the damping keeps redundant rows (singular `K K^T`) solvable.
    MinimumNorm,
}

/// Levenberg-Marquardt on `phi(q) = 0` with the step `step`, from the residual and K at `q`
/// (in `ld`): the loop of the module's listing, steps 2 and 3.
fn levenberg_marquardt(
    model: &Model,
    ld: &mut LoopData,
    q: &mut [Real],
    options: &AssemblyOptions,
    step: Step,
) -> Result<usize> {
    let m = ld.rows;
    let n = model.nv();
    let size = match step {
        Step::Held => ld.z_idx.len(),
        Step::MinimumNorm => m,
    };
    if ld.jtj.nrows() < size {
        ld.jtj = nalgebra::DMatrix::zeros(size, size);
    }
    let mut err2 = sq_norm(&ld.residual);
    let mut mu: Real = 0.0;
    let mut it = 0;
    loop {
        let (rmax, row) = max_abs_row(ld);
        if rmax <= options.tol {
            return Ok(it);
        }
        if it >= options.max_iterations || mu > 1e10 || !rmax.is_finite() {
            return Err(Error::LoopNotClosed {
                loop_joint: constraint_name(model, ld.row_owner[row]),
                residual: rmax,
                iterations: it,
            });
        }
        it += 1;
        normal_equations(ld, step, n);
        let scale = (0..size).map(|a| ld.jtj[(a, a)]).fold(0.0, Real::max);
        let pivot_tol = match step {
            Step::Held => {
                for a in 0..size {
                    ld.jtj[(a, a)] += mu * ld.jtj[(a, a)].max(1e-12 * scale);
                }
                1e-15
            }
            Step::MinimumNorm => {
                let floor = if mu > 0.0 { mu } else { 1e-14 };
                for a in 0..size {
                    ld.jtj[(a, a)] += floor * ld.jtj[(a, a)].max(1e-12 * scale).max(Real::MIN_POSITIVE);
                }
                1e-300
            }
        };
        if chol_factor(&mut ld.jtj, size, pivot_tol).is_ok() {
            ld.q_save.copy_from_slice(q);
            match step {
                Step::Held => {
                    chol_solve(&ld.jtj, size, &mut ld.tmp_n);
                    for a in 0..size {
                        q[ld.z_idx[a]] += ld.tmp_n[a];
                    }
                }
                Step::MinimumNorm => {
                    chol_solve(&ld.jtj, size, &mut ld.tmp_m[..m]);
                    sub_kt_tmp_m(ld, q);
                }
            }
            poses(model, &mut ld.tree, q);
            positions_unchecked(model, ld, q);
            let e2 = sq_norm(&ld.residual);
            if e2 < err2 {
                err2 = e2;
                mu *= 0.25;
                continue;
            }
            q.copy_from_slice(&ld.q_save);
            poses(model, &mut ld.tree, q);
            positions_unchecked(model, ld, q);
        }
        mu = (4.0 * mu).max(1e-9);
    }
}

/// The undamped normal equations of `step` into `ld.jtj` and its right side (`ld.tmp_n` for
/// [`Step::Held`]: `-K_z^T phi`; `ld.tmp_m` for [`Step::MinimumNorm`]: `phi`).
fn normal_equations(ld: &mut LoopData, step: Step, n: usize) {
    let m = ld.rows;
    match step {
        Step::Held => {
            let nz = ld.z_idx.len();
            for a in 0..nz {
                let za = ld.z_idx[a];
                let mut b = 0.0;
                for i in 0..m {
                    b -= ld.k_mat[(i, za)] * ld.residual[i];
                }
                ld.tmp_n[a] = b;
                for c in 0..=a {
                    let zc = ld.z_idx[c];
                    let mut s = 0.0;
                    for i in 0..m {
                        s += ld.k_mat[(i, za)] * ld.k_mat[(i, zc)];
                    }
                    ld.jtj[(a, c)] = s;
                    ld.jtj[(c, a)] = s;
                }
            }
        }
        Step::MinimumNorm => {
            for a in 0..m {
                ld.tmp_m[a] = ld.residual[a];
            }
            k_kt(ld, n);
        }
    }
}

/// Projects `qd` (in place) onto `K(q) qd = 0` holding the independent rates:
/// `qd <- G qd_y`. Needs `q` on the manifold (see [`assemble`]).
pub fn assemble_velocities(model: &Model, ld: &mut LoopData, q: &[Real], qd: &mut [Real]) -> Result<()> {
    check_vec("q", q, model.nv())?;
    check_vec("qd", qd, model.nv())?;
    check_model(model, ld)?;
    if ld.rows == 0 {
        return Ok(());
    }
    poses(model, &mut ld.tree, q);
    positions_unchecked(model, ld, q);
    factor_kz(model, ld)?;
    build_g(ld);
    project_velocities_unchecked(ld, qd);
    Ok(())
}

/// `qd <- G qd_y` with G current.
pub(crate) fn project_velocities_unchecked(ld: &mut LoopData, qd: &mut [Real]) {
    let n = qd.len();
    for (c, &y) in ld.y_idx.iter().enumerate() {
        ld.tmp_n2[c] = qd[y];
    }
    for i in 0..n {
        let mut s = 0.0;
        for c in 0..ld.y_idx.len() {
            s += ld.g_mat[(i, c)] * ld.tmp_n2[c];
        }
        qd[i] = s;
    }
}

/// Moves `q` (in place, all coordinates) onto `phi(q) = 0` by Gauss-Newton with minimum-norm
/// steps, i.e. to a nearby consistent configuration with the smallest change in the Euclidean
/// norm of q. Returns the number of iterations; errors like [`assemble`].
pub fn project_positions(
    model: &Model,
    ld: &mut LoopData,
    q: &mut [Real],
    options: &AssemblyOptions,
) -> Result<usize> {
    check_vec("q", q, model.nv())?;
    check_model(model, ld)?;
    if ld.rows == 0 {
        return Ok(0);
    }
    poses(model, &mut ld.tree, q);
    positions_unchecked(model, ld, q);
    levenberg_marquardt(model, ld, q, options, Step::MinimumNorm)
}

/// Projects `qd` (in place) orthogonally onto `K(q) qd = 0`: `qd <- qd - K^T (K K^T)^-1 K qd`
/// (the smallest change of qd). Redundant rows are handled by a tiny regularisation.
pub fn project_velocities(model: &Model, ld: &mut LoopData, q: &[Real], qd: &mut [Real]) -> Result<()> {
    check_vec("q", q, model.nv())?;
    check_vec("qd", qd, model.nv())?;
    check_model(model, ld)?;
    let m = ld.rows;
    let n = model.nv();
    if m == 0 {
        return Ok(());
    }
    if ld.jtj.nrows() < m {
        ld.jtj = nalgebra::DMatrix::zeros(m, m);
    }
    poses(model, &mut ld.tree, q);
    positions_unchecked(model, ld, q);
    for a in 0..m {
        let mut v = 0.0;
        for j in 0..n {
            v += ld.k_mat[(a, j)] * qd[j];
        }
        ld.tmp_m[a] = v;
    }
    k_kt(ld, n);
    let scale = (0..m).map(|a| ld.jtj[(a, a)]).fold(0.0, Real::max);
    for a in 0..m {
        ld.jtj[(a, a)] += 1e-14 * scale.max(Real::MIN_POSITIVE);
    }
    if let Err((index, pivot)) = chol_factor(&mut ld.jtj, m, 1e-300) {
        return Err(Error::SingularConfiguration { joint: ld.row_name(model, index), pivot });
    }
    chol_solve(&ld.jtj, m, &mut ld.tmp_m[..m]);
    sub_kt_tmp_m(ld, qd);
    Ok(())
}

/// `ld.jtj = K K^T` (its leading `m x m` block; `K` has `n` columns).
fn k_kt(ld: &mut LoopData, n: usize) {
    for a in 0..ld.rows {
        for c in 0..=a {
            let mut s = 0.0;
            for j in 0..n {
                s += ld.k_mat[(a, j)] * ld.k_mat[(c, j)];
            }
            ld.jtj[(a, c)] = s;
            ld.jtj[(c, a)] = s;
        }
    }
}

/// `v -= K^T x` with `x` the first `m` entries of `ld.tmp_m` (a minimum-norm correction).
fn sub_kt_tmp_m(ld: &LoopData, v: &mut [Real]) {
    for j in 0..v.len() {
        let mut s = 0.0;
        for a in 0..ld.rows {
            s += ld.k_mat[(a, j)] * ld.tmp_m[a];
        }
        v[j] -= s;
    }
}
