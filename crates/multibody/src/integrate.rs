//! Explicit fixed-step integrators of the second-order system `qdd = f(t, q, qd)`, shared by
//! every simulator of the workspace ([`crate::Simulator`], [`crate::loops::LoopSimulator`] and
//! the balance crate's experiments), so that the integrator arithmetic exists once.
//!
//! Semi-implicit (symplectic) Euler, first order (E. Hairer, C. Lubich, G. Wanner, "Geometric
//! Numerical Integration", 2006, section I.1.2):
//!
//! ```text
//! qdd = f(t, q, qd);   qd <- qd + h qdd;   q <- q + h qd
//! ```
//!
//! Classical fourth-order Runge-Kutta on the first-order state `x = (q, qd)`, `x dot = (qd, f)`
//! (the same book, section II.1.1), with the nodes `c = (0, 1/2, 1/2, 1)`:
//!
//! ```text
//! x_0 = x,                 k_0 = (qd_0, f(t,         q_0, qd_0))
//! x_s = x + c_s h k_{s-1}, k_s = (qd_s, f(t + c_s h, q_s, qd_s))    s = 1, 2, 3
//! x  <- x + h / 6 (k_0 + 2 k_1 + 2 k_2 + k_3)
//! ```
//!
//! 1. stage `s`: form the stage state (stage 0 is the start state itself, not copied); the
//!    caller's derivative `f(s, t_s, q_s, qd_s, qdd)` writes the accelerations; keep `k_s`;
//! 2. after the last stage, update `(q, qd)` in place.
//!
//! The derivative is told the stage index, so that a controller can run at every stage
//! (continuous control) or only at stage 0 (a zero-order hold), and a recorder can read the
//! start state with its accelerations at stage 0. An error of the derivative stops the step and
//! leaves `(q, qd)` as they were.
//!
//! Cost: O(n) per stage besides the derivative: four derivative calls per RK4 step, one per Euler
//! step. Nothing is allocated after `new`.

use crate::error::Error;
use crate::spatial::Real;

/// The integration scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Semi-implicit (symplectic) Euler, first order.
    SemiImplicitEuler,
    /// Classical fourth-order Runge-Kutta.
    #[default]
    Rk4,
}

/// The fraction of the step at which each RK4 stage is evaluated.
pub const RK4_NODES: [Real; 4] = [0.0, 0.5, 0.5, 1.0];

/// `Err(SizeMismatch)` unless `q` and `qd` have the integrator's length `n`.
fn check_len(n: usize, q: &[Real], qd: &[Real]) -> Result<(), Error> {
    for (what, v) in [("q", q), ("qd", qd)] {
        if v.len() != n {
            return Err(Error::SizeMismatch { what, expected: n, got: v.len() });
        }
    }
    Ok(())
}

/// The buffers of classical RK4 for `n` coordinates: the four stages' derivatives (stage 0's
/// velocities are the start state's, so `k_q` holds stages 1-3's) and the stage positions.
#[derive(Clone, Debug, Default)]
pub struct Rk4 {
    k_q: [Vec<Real>; 3],
    k_qd: [Vec<Real>; 4],
    q_s: Vec<Real>,
}

impl Rk4 {
    /// Buffers for `n` coordinates.
    pub fn new(n: usize) -> Self {
        let z = || vec![0.0; n];
        Rk4 { k_q: [z(), z(), z()], k_qd: [z(), z(), z(), z()], q_s: z() }
    }

    /// The number of coordinates.
    pub fn len(&self) -> usize {
        self.q_s.len()
    }

    /// Whether it is made for no coordinate.
    pub fn is_empty(&self) -> bool {
        self.q_s.is_empty()
    }

    /// The accelerations of stage `s` (0 to 3) of the last step.
    pub fn qdd(&self, s: usize) -> &[Real] {
        &self.k_qd[s]
    }

    /// Advances `(q, qd)` from `t` by `h`. `f(s, t_s, q_s, qd_s, qdd)` writes the accelerations
    /// at stage `s`. Errors if `q` or `qd` is not of the length given to [`Rk4::new`], and with
    /// the first error of `f` (then `(q, qd)` are unchanged).
    pub fn step<E, F>(&mut self, t: Real, h: Real, q: &mut [Real], qd: &mut [Real], mut f: F) -> Result<(), E>
    where
        E: From<Error>,
        F: FnMut(usize, Real, &[Real], &[Real], &mut [Real]) -> Result<(), E>,
    {
        let n = self.len();
        check_len(n, q, qd)?;
        f(0, t, q, qd, &mut self.k_qd[0])?;
        // the stage velocities are kept where the stages read them (`k_q[s - 1]`, stage 0's
        // being the start's `qd` itself): nothing is copied
        for s in 1..4 {
            let ch = RK4_NODES[s] * h;
            let (before, rest) = self.k_q.split_at_mut(s - 1);
            let kq_prev: &[Real] = if s == 1 { qd } else { &before[s - 2] };
            let (kq_prev, kqd_prev) = (&kq_prev[..n], &self.k_qd[s - 1][..n]);
            let (q_s, qd_s) = (&mut self.q_s[..n], &mut rest[0][..n]);
            for k in 0..n {
                q_s[k] = q[k] + ch * kq_prev[k];
                qd_s[k] = qd[k] + ch * kqd_prev[k];
            }
            f(s, t + ch, q_s, qd_s, &mut self.k_qd[s])?;
        }
        let [kq1, kq2, kq3] = &self.k_q;
        let [kqd0, kqd1, kqd2, kqd3] = &self.k_qd;
        let (kq1, kq2, kq3) = (&kq1[..n], &kq2[..n], &kq3[..n]);
        let (kqd0, kqd1, kqd2, kqd3) = (&kqd0[..n], &kqd1[..n], &kqd2[..n], &kqd3[..n]);
        for k in 0..n {
            // q first: its sum takes the start's qd
            q[k] += h / 6.0 * (qd[k] + 2.0 * kq1[k] + 2.0 * kq2[k] + kq3[k]);
            qd[k] += h / 6.0 * (kqd0[k] + 2.0 * kqd1[k] + 2.0 * kqd2[k] + kqd3[k]);
        }
        Ok(())
    }
}

/// The buffer of semi-implicit Euler for `n` coordinates: the accelerations of the last step.
#[derive(Clone, Debug, Default)]
pub struct SemiImplicitEuler {
    qdd: Vec<Real>,
}

impl SemiImplicitEuler {
    /// The buffer for `n` coordinates.
    pub fn new(n: usize) -> Self {
        SemiImplicitEuler { qdd: vec![0.0; n] }
    }

    /// The accelerations of the last step.
    pub fn qdd(&self) -> &[Real] {
        &self.qdd
    }

    /// Advances `(q, qd)` from `t` by `h`: `f(0, t, q, qd, qdd)` writes the accelerations, then
    /// `qd += h qdd`, `q += h qd`. Errors like [`Rk4::step`].
    pub fn step<E, F>(&mut self, t: Real, h: Real, q: &mut [Real], qd: &mut [Real], mut f: F) -> Result<(), E>
    where
        E: From<Error>,
        F: FnMut(usize, Real, &[Real], &[Real], &mut [Real]) -> Result<(), E>,
    {
        check_len(self.qdd.len(), q, qd)?;
        f(0, t, q, qd, &mut self.qdd)?;
        for k in 0..q.len() {
            qd[k] += h * self.qdd[k];
            q[k] += h * qd[k];
        }
        Ok(())
    }
}

/// The buffers of both schemes, for a simulator whose [`Integrator`] is an option that may
/// change between steps.
#[derive(Clone, Debug, Default)]
pub struct Stepper {
    /// RK4's buffers.
    pub rk4: Rk4,
    /// Semi-implicit Euler's buffer.
    pub euler: SemiImplicitEuler,
}

impl Stepper {
    /// Buffers for `n` coordinates.
    pub fn new(n: usize) -> Self {
        Stepper { rk4: Rk4::new(n), euler: SemiImplicitEuler::new(n) }
    }

    /// One step of `scheme` ([`Rk4::step`] or [`SemiImplicitEuler::step`]).
    #[inline]
    pub fn step<E, F>(
        &mut self,
        scheme: Integrator,
        t: Real,
        h: Real,
        q: &mut [Real],
        qd: &mut [Real],
        f: F,
    ) -> Result<(), E>
    where
        E: From<Error>,
        F: FnMut(usize, Real, &[Real], &[Real], &mut [Real]) -> Result<(), E>,
    {
        match scheme {
            Integrator::SemiImplicitEuler => self.euler.step(t, h, q, qd, f),
            Integrator::Rk4 => self.rk4.step(t, h, q, qd, f),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The harmonic oscillator `qdd = -q` from `(1, 0)`: the exact solution is `(cos t, -sin t)`.
    fn oscillator(_: usize, _: Real, q: &[Real], _: &[Real], qdd: &mut [Real]) -> Result<(), Error> {
        qdd[0] = -q[0];
        Ok(())
    }

    #[test]
    fn rk4_is_fourth_order_on_the_oscillator() {
        let err = |steps: usize| {
            let (mut q, mut qd) = ([1.0], [0.0]);
            let h = 1.0 / steps as Real;
            let mut rk = Rk4::new(1);
            for k in 0..steps {
                rk.step(k as Real * h, h, &mut q, &mut qd, oscillator).unwrap();
            }
            (q[0] - 1.0_f64.cos()).abs().max((qd[0] + 1.0_f64.sin()).abs())
        };
        // halving the step divides the error by 2^4
        let ratio = err(20) / err(40);
        assert!((ratio - 16.0).abs() < 0.5, "ratio {ratio}");
        assert!(err(100) < 1e-9);
    }

    /// One step on a coupled nonlinear system against the textbook tableau written out on
    /// copies (stage states, four slopes, the weighted sum), to the last bit.
    #[test]
    fn rk4_step_is_the_textbook_tableau() {
        let f = |q: &[Real], qd: &[Real]| [-q[0].sin() - 0.3 * qd[1], q[0] * q[1] - 0.2 * qd[0] * qd[0]];
        let (q0, qd0) = ([0.7, -0.4], [0.9, 0.25]);
        let (t, h) = (0.3, 0.05);
        let mut x = [q0[0], q0[1], qd0[0], qd0[1]];
        let deriv = |x: &[Real; 4]| {
            let a = f(&x[..2], &x[2..]);
            [x[2], x[3], a[0], a[1]]
        };
        let mut k = [[0.0; 4]; 4];
        k[0] = deriv(&x);
        for s in 1..4 {
            let c = RK4_NODES[s] * h;
            let xs: [Real; 4] = std::array::from_fn(|i| x[i] + c * k[s - 1][i]);
            k[s] = deriv(&xs);
        }
        for i in 0..4 {
            x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        }
        let (mut q, mut qd) = (q0, qd0);
        let mut rk = Rk4::new(2);
        let mut times = Vec::new();
        rk.step::<Error, _>(t, h, &mut q, &mut qd, |s, ts, qs, qds, qdd| {
            times.push(ts);
            assert_eq!(qs.len() + qds.len(), 4, "stage {s}");
            qdd.copy_from_slice(&f(qs, qds));
            Ok(())
        })
        .unwrap();
        assert_eq!([q[0], q[1], qd[0], qd[1]], x);
        assert_eq!(rk.qdd(3), &k[3][2..]);
        assert_eq!(times, [t, t + 0.5 * h, t + 0.5 * h, t + h]);
    }

    #[test]
    fn rk4_stages_are_at_the_nodes() {
        let mut times = Vec::new();
        let mut rk = Rk4::new(1);
        rk.step::<Error, _>(2.0, 0.5, &mut [0.0], &mut [0.0], |s, t, _, _, qdd| {
            times.push((s, t));
            qdd[0] = 1.0;
            Ok(())
        })
        .unwrap();
        assert_eq!(times, [(0, 2.0), (1, 2.25), (2, 2.25), (3, 2.5)]);
        assert_eq!(rk.qdd(3), &[1.0]);
    }

    #[test]
    fn euler_is_symplectic_on_the_oscillator() {
        // semi-implicit Euler keeps the modified energy q^2 + qd^2 + h q qd exactly bounded
        let (mut q, mut qd) = ([1.0], [0.0]);
        let h = 0.01;
        let mut e = SemiImplicitEuler::new(1);
        let mut worst: Real = 0.0;
        for k in 0..100_000 {
            e.step(k as Real * h, h, &mut q, &mut qd, oscillator).unwrap();
            worst = worst.max((q[0] * q[0] + qd[0] * qd[0] - 1.0).abs());
        }
        assert!(worst < 1.1 * h, "energy drift {worst}");
    }

    #[test]
    fn a_failed_stage_leaves_the_state_and_sizes_are_checked() {
        let (mut q, mut qd) = ([1.0, 2.0], [3.0, 4.0]);
        let mut rk = Rk4::new(2);
        let r: Result<(), Error> = rk.step(0.0, 0.5, &mut q, &mut qd, |s, t, _, _, _| {
            if s == 2 { Err(Error::Diverged { t, what: "test" }) } else { Ok(()) }
        });
        assert!(matches!(r, Err(Error::Diverged { t, .. }) if t == 0.25));
        assert_eq!((q, qd), ([1.0, 2.0], [3.0, 4.0]));
        let r = rk.step(0.0, 0.1, &mut q[..1], &mut qd, oscillator);
        assert!(matches!(r, Err(Error::SizeMismatch { what: "q", expected: 2, got: 1 })));
        let r =
            Stepper::new(2).step(Integrator::SemiImplicitEuler, 0.0, 0.1, &mut q, &mut qd[..1], oscillator);
        assert!(matches!(r, Err(Error::SizeMismatch { what: "qd", .. })));
    }
}
