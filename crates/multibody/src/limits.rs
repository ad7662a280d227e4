//! Joint limits as hard stops: inelastic impacts at the position limits and a cap on the joint
//! speeds, applied to the state at the end of every step.
//!
//! A stop is a unilateral constraint on one joint variable, `lower_i <= q_i <= upper_i`, and a
//! velocity limit the box `|qd_i| <= velocity_i` (infinite bounds are never active). After the
//! integrator's step (and, for loops, after the projection onto the constraints) the state is
//! corrected in two phases, both projections in the kinetic-energy metric of the mechanism:
//!
//! ```text
//! positions:  q+  = q + M E_A xi,     q+_A  = the limits reached
//! momentum:   qd' = M(q+) H(q) qd     (only when q moved)
//! velocities: qd+ = qd' + M E_A p,    qd+_A = 0 at a stop, +-velocity_A   (p pushes, never pulls)
//! M = H^-1 (a tree),   M = G (G^T H G)^-1 G^T (loops: qd = G yd, so K M = 0)
//! ```
//!
//! `E_A` holds the unit columns of the active joints. The velocity phase is the inelastic
//! (restitution 0) impact law of Moreau ("Unilateral contact and dry friction in finite freedom
//! dynamics", 1988): `qd+` is the point of the admissible set of velocities nearest to `qd` in
//! the metric `H`, i.e. it minimises `(qd+ - qd)^T H (qd+ - qd) / 2` subject to the bounds
//! (and `K qd+ = 0`), which is the impulsive equation of motion `H (qd+ - qd) = E_A p
//! (+ K^T mu)` of RBDA chapter 11 with complementarity: at a lower bound `p_i >= 0`, at an
//! upper one `p_i <= 0`, and a joint whose impulse would pull is released. Because the impulse
//! acts along joint directions only, an internal stop leaves the total momentum of a
//! free-floating mechanism unchanged, and the other joints' velocities change as the
//! mechanism's inertia dictates.
//!
//! The position phase uses the same metric: a stop reached inside the step at time `t_c`
//! would have changed the velocity by `M E p` there, hence the positions at the end of the step
//! by `M E p (t - t_c)`; with `xi = p (t - t_c)` fixed by `q+_A = limit` this is the first-order
//! exact correction, and it keeps the centre of mass of a free-floating system where the
//! unstopped step put it (a plain clamp of `q_i` would make it jump). The velocity then moves
//! to the new positions with its generalized momentum `H qd` held (in the canonical variables
//! `(q, H qd)` a stop changes only the momenta of the stopped joints): the momenta of a
//! floating base's prismatic x and y joints are the linear momentum, which the correction so
//! leaves unchanged. For loops the linear step leaves the constraint manifold to second order,
//! so it alternates with the assembly ([`crate::loops::assemble`], independent coordinates
//! held), the joints that reached a stop held at it: Newton's method on `phi(q) = 0,
//! q_A = limit_A`, its step halved while it does not reduce the largest violation.
//!
//! Both phases are the same small box-constrained problem (a linear complementarity problem
//! with the symmetric positive definite matrix `W = E^T M E`), solved exactly by principal
//! pivoting with the least-index rule (K. G. Murty, "Note on a Bard-type scheme for solving
//! the complementarity problem", Opsearch 11, 1974; finite for a positive definite matrix, and
//! bounded here by a pivot count past which the stop is an error):
//!
//! 1. detection, O(n) comparisons: a joint at or beyond a position limit moving outward, beyond
//!    a position limit at all, or faster than its velocity limit; none: return (no other work);
//! 2. the metric at q: H by CRBA and its tree-sparse factor (RBDA 6.5), or for loops `phi`,
//!    `K`, `G`, H and the Cholesky factor of `G^T H G`;
//! 3. positions: while a joint is beyond a position limit, solve the box problem for `xi`, step
//!    `q += M E xi`; loops: assemble and repeat with the stopped joints held at their limits;
//! 4. velocities: after a position change, the momentum `H qd` taken at the old positions
//!    gives `qd <- M H qd` at the new ones (a tree: one LTDL solve; loops:
//!    `G (G^T H G)^-1 G^T H qd`, which is also on `K qd = 0`); the bounds (`0` on the outward
//!    side of a joint at a stop, `+-velocity` otherwise); solve the box problem for `p`,
//!    `qd += M E p`;
//! 5. record one [`LimitEvent`] per stop and per velocity limit that acted.
//!
//! The box problem: start with the joints outside their bounds active; repeat: take the
//! lowest-indexed joint that violates its condition (a free one outside its bounds becomes active at that bound, an
//! active one whose impulse pulls becomes free), solve `W_AA p_A = bound_A - x_A` by Cholesky
//! (with a tiny diagonal shift if two active joints of a loop are dependent) and update
//! `x = x0 + M E_A p_A`.
//!
//! Cost: step 1 O(n) (the only cost without a contact); with a contact, per metric (one, or
//! two when the positions move) O(n d) for H and O(n d^2) for the tree's factor (loops: also
//! O(m d) for K and O(n^2 (n - m)) for `G^T H G`), O(n d) per active joint for its column of
//! M, O(k^3) per pivot for k active joints, and for loops one assembly per position pass.
//! Nothing is allocated after [`LimitStops::new`].
//!
//! Accuracy and scope: the contact is resolved at the end of the step, so the trajectory is
//! first-order accurate in time around an impact (the integrator's order holds between
//! contacts); no restitution; no friction at the stop; a joint resting on a stop is stopped
//! again at every step (one event per step, whose impulse divided by the step is the stop's
//! holding effort). See `docs/joint-limits.md`.

use crate::algorithms::crba::{crba, crba_unchecked};
use crate::algorithms::kinematics::poses;
use crate::algorithms::ltdl::{ltdl_factor, solve_unchecked as ltdl_solve};
use crate::data::Data;
use crate::error::{Error, Result, check_vec};
use crate::loops::LoopData;
use crate::loops::assembly::{AssemblyOptions, assemble};
use crate::loops::constraints::positions_unchecked;
use crate::loops::dense::{chol_factor_in, chol_solve_in};
use crate::loops::projection::{build_g, factor_kz};
use crate::model::Model;
use crate::spatial::Real;
use nalgebra::DMatrix;

/// Which joint limits the simulators enforce.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LimitMode {
    /// Position limits as inelastic stops and velocity limits as a cap on `|qd_i|`.
    #[default]
    Enforce,
    /// Position limits only; velocity limits are ignored.
    PositionOnly,
    /// No limit is enforced (the trajectory of a model without limits).
    Ignore,
}

/// Which limit acted in a [`LimitEvent`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitKind {
    /// The lower position limit.
    Lower,
    /// The upper position limit.
    Upper,
    /// The velocity limit (the sign of [`LimitEvent::value`] says which side).
    Velocity,
}

/// One contact of a joint with one of its limits during a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitEvent {
    /// The joint's index in q.
    pub joint: usize,
    /// The time of the corrected state (the end of the step).
    pub t: Real,
    /// Which limit.
    pub kind: LimitKind,
    /// The joint's value before the correction: `q_i` for a position limit (beyond it by the
    /// penetration of the step, or on it), `qd_i` for a velocity limit.
    pub value: Real,
    /// The joint's velocity `qd_i` before the correction (the impact speed at a stop).
    pub qd_before: Real,
    /// The generalized impulse of the limit on the joint (N m s or N s): positive at a lower
    /// stop, negative at an upper one, 0 when only the position was corrected. At a stop that
    /// holds a joint against a steady load, impulse / dt is the stop's effort.
    pub impulse: Real,
}

/// The state of a joint in a box problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    /// Inside its bounds, no impulse.
    Free,
    /// Held at its lower bound (impulse >= 0).
    Lo,
    /// Held at its upper bound (impulse <= 0).
    Hi,
}

/// Largest number of position passes (linear step and assembly) for a looped mechanism.
const MAX_PASSES: usize = 8;

/// The relative tolerance of a box problem's impulse signs and velocity bounds.
const REL_TOL: Real = 1e-12;

/// The inverse inertia `M` seen by the joints: the tree's factor of H, or for loops G and the
/// Cholesky factor of `G^T H G`.
enum Inverse<'a> {
    Tree { model: &'a Model, l: &'a DMatrix<Real> },
    Loops { g: &'a DMatrix<Real>, chol: &'a [Real], d: usize },
}

impl Inverse<'_> {
    /// Column j of M into `out` (length n); `tmp` is work space of length >= d.
    fn column(&self, j: usize, out: &mut [Real], tmp: &mut [Real]) {
        match self {
            Inverse::Tree { model, l } => {
                out.iter_mut().for_each(|x| *x = 0.0);
                out[j] = 1.0;
                ltdl_solve(model, l, out);
            }
            Inverse::Loops { g, chol, d } => {
                let d = *d;
                for c in 0..d {
                    tmp[c] = g[(j, c)];
                }
                chol_solve_in(chol, d, d, &mut tmp[..d]);
                g_times(g, d, &tmp[..d], out);
            }
        }
    }
}

/// `out = G u` for the first d columns of G.
fn g_times(g: &DMatrix<Real>, d: usize, u: &[Real], out: &mut [Real]) {
    out.iter_mut().for_each(|x| *x = 0.0);
    for c in 0..d {
        let uc = u[c];
        for (o, &gi) in out.iter_mut().zip(g.column(c).iter()) {
            *o += gi * uc;
        }
    }
}

/// The box-constrained problem `x = x0 + M E_A p`, `lo <= x <= hi` with complementary impulse
/// signs, and its buffers (all of length n or n x n).
#[derive(Clone, Debug)]
struct BoxProblem {
    n: usize,
    lo: Vec<Real>,
    hi: Vec<Real>,
    side: Vec<Side>,
    /// The impulse of each joint (0 for a free one).
    p: Vec<Real>,
    /// The result `x0 + M E_A p_A`.
    x: Vec<Real>,
    /// Columns of M (column j at `j n .. (j + 1) n`), computed when joint j first becomes active.
    cols: Vec<Real>,
    have: Vec<bool>,
    active: Vec<usize>,
    /// `W_AA` (leading dimension k) and its factor.
    w: Vec<Real>,
    rhs: Vec<Real>,
    tmp: Vec<Real>,
}

impl BoxProblem {
    fn new(n: usize) -> Self {
        let z = || vec![0.0; n];
        BoxProblem {
            n,
            lo: z(),
            hi: z(),
            side: vec![Side::Free; n],
            p: z(),
            x: z(),
            cols: vec![0.0; n * n],
            have: vec![false; n],
            active: Vec::with_capacity(n),
            w: vec![0.0; n * n],
            rhs: z(),
            tmp: z(),
        }
    }

    /// Solves the problem from `x0` with the bounds in `lo`, `hi` (set by the caller); a free
    /// joint violates its bound when it is beyond it by more than `eps`. The result is in
    /// `x`, `p` and `side`. Murty's least-index rule terminates from any starting set for a
    /// positive definite W; the pivot count bounds it anyway.
    fn solve(&mut self, model: &Model, x0: &[Real], inv: &Inverse, eps: Real) -> Result<()> {
        let n = self.n;
        self.side.fill(Side::Free);
        self.have.fill(false);
        self.p.fill(0.0);
        self.x.copy_from_slice(x0);
        // start from every joint outside its bounds (usually the solution), then pivot
        let mut any = false;
        for j in 0..n {
            let s = if x0[j] < self.lo[j] - eps {
                Side::Lo
            } else if x0[j] > self.hi[j] + eps {
                Side::Hi
            } else {
                continue;
            };
            self.side[j] = s;
            inv.column(j, &mut self.cols[j * n..(j + 1) * n], &mut self.tmp);
            self.have[j] = true;
            any = true;
        }
        if any {
            self.solve_active(x0, model)?;
        }
        let max_pivots = 10 * n + 10;
        let mut last = 0;
        for _ in 0..max_pivots {
            let p_tol = REL_TOL * self.p.iter().fold(0.0, |m: Real, x| m.max(x.abs()));
            let mut flip = None;
            for j in 0..n {
                let s = match self.side[j] {
                    Side::Free if self.x[j] < self.lo[j] - eps => Side::Lo,
                    Side::Free if self.x[j] > self.hi[j] + eps => Side::Hi,
                    Side::Lo if self.p[j] < -p_tol => Side::Free,
                    Side::Hi if self.p[j] > p_tol => Side::Free,
                    _ => continue,
                };
                flip = Some((j, s));
                break;
            }
            let Some((j, s)) = flip else { return Ok(()) };
            last = j;
            self.side[j] = s;
            if s != Side::Free && !self.have[j] {
                inv.column(j, &mut self.cols[j * n..(j + 1) * n], &mut self.tmp);
                self.have[j] = true;
            }
            self.solve_active(x0, model)?;
        }
        Err(Error::LimitStop {
            joint: model.joint_names[last + 1].clone(),
            reason: format!("the active set did not settle in {max_pivots} pivots"),
        })
    }

    /// `p_A` from `W_AA p_A = bound_A - x0_A`, then `x = x0 + M E_A p_A`.
    fn solve_active(&mut self, x0: &[Real], model: &Model) -> Result<()> {
        let n = self.n;
        self.active.clear();
        for j in 0..n {
            if self.side[j] != Side::Free {
                self.active.push(j);
            }
        }
        let k = self.active.len();
        self.p.fill(0.0);
        if k > 0 {
            let mut shift = 0.0;
            loop {
                for (a, &ja) in self.active.iter().enumerate() {
                    for (b, &jb) in self.active.iter().enumerate() {
                        self.w[a + b * k] = self.cols[jb * n + ja];
                    }
                    self.w[a + a * k] += shift;
                }
                if chol_factor_in(&mut self.w, k, k, 1e-13).is_ok() {
                    break;
                }
                // two active joints of a loop that move together: a diagonal shift far below
                // the entries keeps the factor, and the pivoting releases the joint it need not hold
                let dmax =
                    (0..k).map(|a| self.cols[self.active[a] * n + self.active[a]]).fold(0.0, Real::max);
                if shift > 0.0 || !(dmax > 0.0) {
                    return Err(Error::LimitStop {
                        joint: model.joint_names[self.active[k - 1] + 1].clone(),
                        reason: "the stopped joints cannot move independently".into(),
                    });
                }
                shift = 1e-10 * dmax;
            }
            for (a, &ja) in self.active.iter().enumerate() {
                let bound = if self.side[ja] == Side::Lo { self.lo[ja] } else { self.hi[ja] };
                self.rhs[a] = bound - x0[ja];
            }
            chol_solve_in(&self.w, k, k, &mut self.rhs[..k]);
            for (a, &ja) in self.active.iter().enumerate() {
                self.p[ja] = self.rhs[a];
            }
        }
        self.x.copy_from_slice(x0);
        for &jb in &self.active {
            let pb = self.p[jb];
            for (x, &c) in self.x.iter_mut().zip(&self.cols[jb * n..(jb + 1) * n]) {
                *x += c * pb;
            }
        }
        // an active joint is on its bound; the sum above leaves it there up to round-off
        for &ja in &self.active {
            self.x[ja] = if self.side[ja] == Side::Lo { self.lo[ja] } else { self.hi[ja] };
        }
        Ok(())
    }
}

/// The metric of a looped mechanism: `H G` and the Cholesky factor of `G^T H G`.
#[derive(Clone, Debug)]
struct LoopMetric {
    hg: Vec<Real>,
    chol: Vec<Real>,
    d: usize,
    tmp: Vec<Real>,
}

impl LoopMetric {
    /// `H G` and the factor of `G^T H G` from `ld.tree.h` and `ld.g_mat`.
    fn build(&mut self, ld: &LoopData) -> Result<()> {
        let (h, g) = (&ld.tree.h, &ld.g_mat);
        let n = h.nrows();
        let d = g.ncols();
        self.d = d;
        for c in 0..d {
            for i in 0..n {
                let mut s = 0.0;
                for j in 0..n {
                    s += h[(i, j)] * g[(j, c)];
                }
                self.hg[i + c * n] = s;
            }
        }
        for a in 0..d {
            for b in 0..=a {
                let s: Real = (0..n).map(|i| g[(i, a)] * self.hg[i + b * n]).sum();
                self.chol[a + b * d] = s;
                self.chol[b + a * d] = s;
            }
        }
        chol_factor_in(&mut self.chol, d, d, 1e-14)
            .map_err(|(a, pivot)| Error::SingularInertia { index: ld.y_idx[a], pivot })
    }

    /// `qd = G (G^T H G)^-1 G^T mom`: the velocity on the constraints whose generalized
    /// momentum is `mom` up to constraint impulses `K^T mu` (which G^T removes).
    fn velocity_from_momentum(&mut self, g: &DMatrix<Real>, mom: &[Real], qd: &mut [Real]) {
        let (n, d) = (qd.len(), self.d);
        for c in 0..d {
            self.tmp[c] = (0..n).map(|i| g[(i, c)] * mom[i]).sum();
        }
        chol_solve_in(&self.chol, d, d, &mut self.tmp[..d]);
        g_times(g, d, &self.tmp[..d], qd);
    }
}

/// The dynamics buffers a correction works in.
enum Target<'a> {
    Tree(&'a mut Data),
    Loops(&'a mut LoopData),
}

/// Joint limits as hard stops on the state of a tree or a looped mechanism, with the buffers
/// to apply them without allocating.
///
/// Call [`LimitStops::apply`] (a tree: the same [`Data`] as the dynamics) or
/// [`LimitStops::apply_looped`] (a mechanism with loop joints or couplings: its
/// [`LoopData`], after the state was projected onto the constraints) at the end of every
/// integration step, with the time of the new state:
///
/// ```
/// use planar_multibody::{Data, ExternalForces, LimitStops, ModelBuilder, aba, models};
/// let mut b = ModelBuilder::from_model(&models::double_pendulum());
/// b.update_joint_limits("q2", |l| l.upper = 0.2).unwrap(); // joint q2 stops at 0.2 rad
/// let model = b.build().unwrap();
/// let mut data = Data::new(&model);
/// let mut stops = LimitStops::new(&model);
/// let (mut q, mut qd) = (vec![0.1, 0.19], vec![0.0, 3.0]);
/// let h = 0.01;
/// for k in 0..10 {
///     // any integrator step; here explicit Euler on ABA
///     let qdd = aba(&model, &mut data, &q, &qd, &[0.0, 0.0], ExternalForces::None).unwrap().clone();
///     for i in 0..2 {
///         q[i] += h * qd[i];
///         qd[i] += h * qdd[i];
///     }
///     for e in stops.apply(&model, &mut data, (k + 1) as f64 * h, &mut q, &mut qd).unwrap() {
///         assert_eq!(e.joint, 1);
///     }
///     assert!(q[1] <= 0.2);
/// }
/// ```
#[derive(Clone, Debug)]
pub struct LimitStops {
    /// Which limits are enforced (default [`LimitMode::Enforce`]).
    pub mode: LimitMode,
    /// A joint within this distance of a position limit is at it (rad or m, non-negative);
    /// also the accuracy of a looped mechanism's position correction.
    pub position_tol: Real,
    /// The assembly of a looped mechanism's position correction.
    pub assembly: AssemblyOptions,
    n: usize,
    events: Vec<LimitEvent>,
    q0: Vec<Real>,
    qd0: Vec<Real>,
    q_try: Vec<Real>,
    momentum: Vec<Real>,
    pos_side: Vec<Side>,
    problem: BoxProblem,
    metric: LoopMetric,
}

impl LimitStops {
    /// Buffers for `model`, enforcing position and velocity limits.
    pub fn new(model: &Model) -> Self {
        Self::with_mode(model, LimitMode::Enforce)
    }

    /// Buffers for `model` with the given mode.
    pub fn with_mode(model: &Model, mode: LimitMode) -> Self {
        let n = model.nv();
        LimitStops {
            mode,
            position_tol: 1e-12,
            assembly: AssemblyOptions { tol: 1e-13, max_iterations: 20 },
            n,
            events: Vec::with_capacity(2 * n),
            q0: vec![0.0; n],
            qd0: vec![0.0; n],
            q_try: vec![0.0; n],
            momentum: vec![0.0; n],
            pos_side: vec![Side::Free; n],
            problem: BoxProblem::new(n),
            metric: LoopMetric { hg: vec![0.0; n * n], chol: vec![0.0; n * n], d: 0, tmp: vec![0.0; n] },
        }
    }

    /// The events of the last correction, in joint order (at most two per joint: a stop and a
    /// velocity limit).
    pub fn events(&self) -> &[LimitEvent] {
        &self.events
    }

    /// Corrects the state `(q, qd)` of a kinematic tree at time `t` (the end of a step) and
    /// returns the events. `data` holds the tree's dynamics buffers (H and its factor are
    /// written only when a limit acts). Errors on wrong sizes, a non-finite state, a model with
    /// loop joints or couplings (use [`LimitStops::apply_looped`]) and a singular inertia.
    pub fn apply(
        &mut self,
        model: &Model,
        data: &mut Data,
        t: Real,
        q: &mut [Real],
        qd: &mut [Real],
    ) -> Result<&[LimitEvent]> {
        self.check(model, q, qd)?;
        if model.constraint_rows() != 0 {
            return Err(Error::SizeMismatch {
                what: "constraint rows (a looped model needs LimitStops::apply_looped)",
                expected: 0,
                got: model.constraint_rows(),
            });
        }
        if data.h.nrows() != self.n || data.x_up.len() != model.nb {
            return Err(Error::SizeMismatch {
                what: "dynamics buffers (made for another model)",
                expected: self.n,
                got: data.h.nrows(),
            });
        }
        self.run(model, Target::Tree(data), t, q, qd)?;
        Ok(&self.events)
    }

    /// Corrects the state `(q, qd)` of a looped mechanism at time `t` (the end of a step, after
    /// the projection onto the constraints) and returns the events. The corrected state
    /// satisfies the constraints again (positions to `assembly.tol`, `K qd = 0` to round-off),
    /// and `ld` holds `phi`, K and G at it. Errors like [`LimitStops::apply`], and with the
    /// assembly's and the projection's errors.
    pub fn apply_looped(
        &mut self,
        model: &Model,
        ld: &mut LoopData,
        t: Real,
        q: &mut [Real],
        qd: &mut [Real],
    ) -> Result<&[LimitEvent]> {
        self.check(model, q, qd)?;
        crate::loops::constraints::check_model(model, ld)?;
        self.run(model, Target::Loops(ld), t, q, qd)?;
        Ok(&self.events)
    }

    fn check(&self, model: &Model, q: &[Real], qd: &[Real]) -> Result<()> {
        if self.n != model.nv() {
            return Err(Error::SizeMismatch {
                what: "limit stops (made for another model)",
                expected: model.nv(),
                got: self.n,
            });
        }
        check_vec("q", q, self.n)?;
        check_vec("qd", qd, self.n)
    }

    /// [`LimitStops::apply`] for a simulator that checked the sizes and the state.
    #[inline(always)]
    pub(crate) fn apply_tree_unchecked(
        &mut self,
        model: &Model,
        data: &mut Data,
        t: Real,
        q: &mut [Real],
        qd: &mut [Real],
    ) -> Result<()> {
        self.run(model, Target::Tree(data), t, q, qd)
    }

    /// [`LimitStops::apply_looped`] for a simulator that checked the sizes and the state.
    #[inline]
    pub(crate) fn apply_looped_unchecked(
        &mut self,
        model: &Model,
        ld: &mut LoopData,
        t: Real,
        q: &mut [Real],
        qd: &mut [Real],
    ) -> Result<()> {
        self.run(model, Target::Loops(ld), t, q, qd)
    }

    /// Empties the events (a step with the limits ignored).
    pub(crate) fn clear_events(&mut self) {
        self.events.clear();
    }

    /// The velocity limit in force for joint j.
    #[inline(always)]
    fn speed_limit(&self, model: &Model, j: usize) -> Real {
        if self.mode == LimitMode::Enforce { model.limits[j + 1].velocity } else { Real::INFINITY }
    }

    /// Step 1: whether any limit acts on `(q, qd)`. A joint near a position limit or faster
    /// than its velocity limit (three comparisons, the only work without a contact) goes on to
    /// the exact test: beyond a position limit, at one and moving outward, or (with
    /// [`LimitMode::Enforce`]) faster than its velocity limit.
    #[inline(always)]
    fn touches(&self, model: &Model, q: &[Real], qd: &[Real]) -> bool {
        let tol = self.position_tol;
        let n = q.len().min(qd.len());
        let limits = &model.limits[1..=n];
        let mut near = false;
        for j in 0..n {
            let (l, x, v) = (&limits[j], q[j], qd[j]);
            near |= (x - l.lower <= tol) | (l.upper - x <= tol) | (v.abs() > l.velocity);
        }
        near && self.touches_exactly(model, q, qd)
    }

    /// Step 1's exact test, on the rare step with a joint near a limit.
    #[cold]
    fn touches_exactly(&self, model: &Model, q: &[Real], qd: &[Real]) -> bool {
        let tol = self.position_tol;
        let speed = self.mode == LimitMode::Enforce;
        model.limits[1..].iter().zip(q.iter().zip(qd)).any(|(l, (&x, &v))| {
            let beyond = x < l.lower || x > l.upper;
            let outward = (x - l.lower <= tol && v < 0.0) || (l.upper - x <= tol && v > 0.0);
            beyond || outward || (speed && v.abs() > l.velocity)
        })
    }

    /// Step 2: the metric at `q`.
    fn prepare(&mut self, model: &Model, target: &mut Target, q: &[Real]) -> Result<()> {
        match target {
            Target::Tree(data) => {
                crba(model, data, q)?;
                data.l.copy_from(&data.h);
                ltdl_factor(model, &mut data.l)
            }
            Target::Loops(ld) => {
                poses(model, &mut ld.tree, q);
                positions_unchecked(model, ld, q);
                factor_kz(model, ld)?;
                build_g(ld);
                crba_unchecked(model, &mut ld.tree);
                self.metric.build(ld)
            }
        }
    }

    /// The bounds of the position problem (a joint that reached a stop is held at it while the
    /// loops close again) into the problem; returns the largest violation and its joint.
    fn set_position_bounds(&mut self, model: &Model, q: &[Real]) -> (Real, usize) {
        let mut worst = (0.0, 0);
        for (j, l) in model.limits[1..].iter().enumerate() {
            let (lo, hi) = match self.pos_side[j] {
                Side::Free => (l.lower, l.upper),
                Side::Lo => (l.lower, l.lower),
                Side::Hi => (l.upper, l.upper),
            };
            self.problem.lo[j] = lo;
            self.problem.hi[j] = hi;
            let v = (lo - q[j]).max(q[j] - hi);
            if v > worst.0 {
                worst = (v, j);
            }
        }
        worst
    }

    /// A looped mechanism's step 3 after the box problem: `q` along the linear correction in
    /// `problem.x` and back onto the constraints, halving the step while it does not reduce the
    /// largest violation (far from the solution the linear step can overshoot).
    fn loop_position_step(&mut self, model: &Model, ld: &mut LoopData, q: &mut [Real]) -> Result<()> {
        self.q_try.copy_from_slice(q);
        let (before, _) = self.set_position_bounds(model, q);
        let mut alpha = 1.0;
        loop {
            for j in 0..self.n {
                q[j] = self.q_try[j] + alpha * (self.problem.x[j] - self.q_try[j]);
            }
            let closed = match assemble(model, ld, q, &self.assembly) {
                Ok(_) => true,
                // at the round-off floor Newton may stall just above a tight tolerance
                Err(Error::LoopNotClosed { residual, .. }) if residual < 1e3 * self.assembly.tol => true,
                Err(Error::LoopNotClosed { .. }) if alpha > 1.0 / 64.0 => false,
                Err(e) => return Err(e),
            };
            if closed && (self.set_position_bounds(model, q).0 < before || alpha <= 1.0 / 64.0) {
                return Ok(());
            }
            alpha *= 0.5;
        }
    }

    /// Step 1, then steps 2-5 if a limit acts.
    #[inline(always)]
    fn run(&mut self, model: &Model, target: Target, t: Real, q: &mut [Real], qd: &mut [Real]) -> Result<()> {
        self.events.clear();
        if self.mode == LimitMode::Ignore || !self.touches(model, q, qd) {
            return Ok(());
        }
        self.correct(model, target, t, q, qd)
    }

    /// Steps 2-5, out of line: the step without a contact is only the test in [`Self::run`].
    #[inline(never)]
    fn correct(
        &mut self,
        model: &Model,
        target: Target,
        t: Real,
        q: &mut [Real],
        qd: &mut [Real],
    ) -> Result<()> {
        // a looped model's LoopData without constraint rows is a tree
        let mut target = match target {
            Target::Loops(ld) if ld.rows == 0 => Target::Tree(&mut ld.tree),
            t => t,
        };
        let n = self.n;
        let tol = self.position_tol;
        self.q0.copy_from_slice(q);
        self.qd0.copy_from_slice(qd);
        self.pos_side.fill(Side::Free);
        // 3. positions: the pass after the last correction leaves the metric at the final q
        let mut moved = false;
        for pass in 0.. {
            self.prepare(model, &mut target, q)?;
            let (worst, j) = self.set_position_bounds(model, q);
            if worst <= tol {
                break;
            }
            if pass == MAX_PASSES {
                let l = &model.limits[j + 1];
                return Err(Error::LimitStop {
                    joint: model.joint_names[j + 1].clone(),
                    reason: format!(
                        "q = {} stays beyond [{}, {}] after {MAX_PASSES} assemblies",
                        q[j], l.lower, l.upper
                    ),
                });
            }
            if pass == 0 {
                // the generalized momentum H qd, which the velocities keep at the new positions
                let h = match &target {
                    Target::Tree(data) => &data.h,
                    Target::Loops(ld) => &ld.tree.h,
                };
                for i in 0..n {
                    self.momentum[i] = (0..n).map(|k| h[(i, k)] * qd[k]).sum();
                }
            }
            let inv = match &target {
                Target::Tree(data) => Inverse::Tree { model, l: &data.l },
                Target::Loops(ld) => {
                    Inverse::Loops { g: &ld.g_mat, chol: &self.metric.chol, d: self.metric.d }
                }
            };
            self.problem.solve(model, q, &inv, tol)?;
            for j in 0..n {
                if self.pos_side[j] == Side::Free {
                    self.pos_side[j] = self.problem.side[j];
                }
            }
            moved = true;
            match &mut target {
                // the linear step is exact for a tree (round-off is clamped below)
                Target::Tree(_) => q.copy_from_slice(&self.problem.x),
                Target::Loops(ld) => self.loop_position_step(model, ld, q)?,
            }
        }
        match &mut target {
            Target::Tree(data) => {
                for (x, l) in q.iter_mut().zip(&model.limits[1..]) {
                    *x = x.clamp(l.lower, l.upper);
                }
                if moved {
                    qd.copy_from_slice(&self.momentum);
                    ltdl_solve(model, &data.l, qd);
                }
            }
            // 4. velocities: the same momentum at the new positions, on the constraints
            Target::Loops(ld) => {
                if moved {
                    self.metric.velocity_from_momentum(&ld.g_mat, &self.momentum, qd);
                }
            }
        }
        let mut scale: Real = 1.0;
        for j in 0..n {
            let l = &model.limits[j + 1];
            let v = self.speed_limit(model, j);
            let (mut lo, mut hi) = (-v, v);
            if self.pos_side[j] == Side::Lo || q[j] - l.lower <= tol {
                lo = lo.max(0.0);
            }
            if self.pos_side[j] == Side::Hi || l.upper - q[j] <= tol {
                hi = hi.min(0.0);
            }
            self.problem.lo[j] = lo;
            self.problem.hi[j] = hi;
            scale = scale.max(qd[j].abs());
        }
        let inv = match &target {
            Target::Tree(data) => Inverse::Tree { model, l: &data.l },
            Target::Loops(ld) => Inverse::Loops { g: &ld.g_mat, chol: &self.metric.chol, d: self.metric.d },
        };
        self.problem.solve(model, qd, &inv, REL_TOL * scale)?;
        qd.copy_from_slice(&self.problem.x);
        if let Target::Tree(_) = target {
            for j in 0..n {
                qd[j] = qd[j].clamp(self.problem.lo[j], self.problem.hi[j]);
            }
        }
        // 5. events
        for j in 0..n {
            let l = &model.limits[j + 1];
            let side = self.problem.side[j];
            let p = self.problem.p[j];
            // which of the active velocity bounds is a stop (0 on the outward side)
            let stop_lo = side == Side::Lo && (self.pos_side[j] == Side::Lo || q[j] - l.lower <= tol);
            let stop_hi = side == Side::Hi && (self.pos_side[j] == Side::Hi || l.upper - q[j] <= tol);
            let stop = if self.pos_side[j] != Side::Free {
                Some(self.pos_side[j])
            } else if stop_lo {
                Some(Side::Lo)
            } else if stop_hi {
                Some(Side::Hi)
            } else {
                None
            };
            let (q0, qd0) = (self.q0[j], self.qd0[j]);
            if let Some(s) = stop {
                let kind = if s == Side::Lo { LimitKind::Lower } else { LimitKind::Upper };
                let impulse = if stop_lo || stop_hi { p } else { 0.0 };
                self.events.push(LimitEvent { joint: j, t, kind, value: q0, qd_before: qd0, impulse });
            }
            if side != Side::Free && !stop_lo && !stop_hi {
                self.events.push(LimitEvent {
                    joint: j,
                    t,
                    kind: LimitKind::Velocity,
                    value: qd0,
                    qd_before: qd0,
                    impulse: p,
                });
            }
        }
        Ok(())
    }

    /// Checks that `(q, qd)` lies within the limits that `mode` enforces (a simulation's initial
    /// state): [`Error::OutsideLimits`] otherwise.
    pub fn check_inside(model: &Model, mode: LimitMode, q: &[Real], qd: &[Real]) -> Result<()> {
        if mode == LimitMode::Ignore {
            return Ok(());
        }
        for (j, l) in model.limits[1..].iter().enumerate() {
            let name = || model.joint_names[j + 1].clone();
            if let Some(&x) = q.get(j)
                && !(x >= l.lower && x <= l.upper)
            {
                return Err(Error::OutsideLimits {
                    joint: name(),
                    what: "position",
                    value: x,
                    lower: l.lower,
                    upper: l.upper,
                });
            }
            if mode == LimitMode::Enforce
                && let Some(&v) = qd.get(j)
                && !(v.abs() <= l.velocity)
            {
                return Err(Error::OutsideLimits {
                    joint: name(),
                    what: "velocity",
                    value: v,
                    lower: -l.velocity,
                    upper: l.velocity,
                });
            }
        }
        Ok(())
    }
}

/// The code blocks of `docs/joint-limits.md` run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../docs/joint-limits.md")]
pub struct JointLimitsGuide;
