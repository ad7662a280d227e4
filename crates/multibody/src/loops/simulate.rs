//! Simulation of looped mechanisms: constrained forward dynamics by projection with Baumgarte
//! stabilisation, and projection of `q` and `qd` back onto the constraint manifold after every
//! step (constraint stabilisation, RBDA chapter 8; Baumgarte 1972).
//!
//! Baumgarte replaces `K qdd = k` by `phi_dd + 2 alpha phi_d + beta^2 phi = 0`, i.e.
//!
//! ```text
//! k_stab = k - 2 alpha K qd - beta^2 phi
//! ```
//!
//! so that a constraint error decays like a damped oscillator. The default gains
//! `alpha = beta = 10 / s` make it critically damped with a 0.1 s time constant: fast against
//! a mechanism's motion, slow against the 1 ms default step (`alpha dt = 0.01`, well inside
//! the stability limit of RK4 and semi-implicit Euler). After each step the position assembly
//! of [`super::assembly`] (Newton, independent coordinates held, typically 1-2 iterations)
//! and the velocity projection `qd <- G qd_y` put the state back on the manifold to round-off,
//! so the Baumgarte term only has to absorb the error within one step.
//!
//! 1. per stage: control efforts, saturated and damped ([`crate::actuation`]); `phi`, `K`, `k`;
//!    `k_stab`; `G`, `g`; projected forward dynamics ([`super::dynamics`]);
//! 2. RK4 (or semi-implicit Euler) update of `(q, qd)` ([`crate::integrate`]);
//! 3. assemble `q`, project `qd`;
//! 4. the joint limits of [`LoopSimOptions::limits`] ([`crate::limits`]): a joint at or
//!    beyond a position limit and moving outward stops in an inelastic impact that keeps
//!    `K qd = 0` (`qd+ = qd + G (G^T H G)^-1 G^T E_A p`), its position held at the limit while
//!    the loops are assembled again; a joint faster than its velocity limit is brought back to
//!    it. Each contact is a [`LimitEvent`].
//!
//! Cost: per step 4 (RK4) projected forward dynamics plus one assembly, and O(n) comparisons
//! for the limits when none acts. [`LoopSimulator::step`] allocates nothing, with or without
//! contacts; [`simulate_looped`] records a [`Trace`].

use super::LoopData;
use super::assembly::{AssemblyOptions, assemble, assemble_velocities};
use super::constraints::evaluate_constraints;
use super::dynamics::{effective_tau, projected_unchecked};
use super::projection::{build_g, factor_kz};
use crate::actuation::{Actuation, joint_efforts};
use crate::error::{Error, Result};
use crate::integrate::{Integrator, Stepper};
use crate::limits::{LimitEvent, LimitMode, LimitStops};
use crate::model::Model;
use crate::simulate::{Recording, Trace};
use crate::spatial::Real;

/// Baumgarte gains: `k_stab = k - 2 alpha K qd - beta^2 phi` (both in 1/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Baumgarte {
    /// Velocity gain (1/s).
    pub alpha: Real,
    /// Position gain (1/s).
    pub beta: Real,
}

impl Default for Baumgarte {
    /// Critically damped, 0.1 s time constant: `alpha = beta = 10 / s`.
    fn default() -> Self {
        Baumgarte { alpha: 10.0, beta: 10.0 }
    }
}

/// Settings of [`LoopSimulator`]; [`LoopSimOptions::default`] gives the value named in each
/// field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopSimOptions {
    /// Time step (s; default `1e-3`).
    pub dt: Real,
    /// Integration scheme (default [`Integrator::Rk4`]).
    pub integrator: Integrator,
    /// Baumgarte stabilisation (None: plain `K qdd = k`; default
    /// [`Baumgarte::default`], `alpha = beta = 10 / s`).
    pub baumgarte: Option<Baumgarte>,
    /// Project `q` and `qd` onto the constraints after each step (default true).
    pub project: bool,
    /// Settings of the position projection (default `tol = 1e-13`, `max_iterations = 20`).
    pub assembly: AssemblyOptions,
    /// Apply the tree joints' viscous damping (default true).
    pub damping: bool,
    /// Clamp the tree joints' and loop motors' efforts to their effort limits (default true).
    pub saturate: bool,
    /// Record every k-th step in [`simulate_looped`]'s trace (default 1: every step).
    pub record_every: usize,
    /// Which joint limits act at the end of each step (default [`LimitMode::Enforce`]: position
    /// and velocity limits). A position correction assembles the loops even with
    /// `project = false`.
    pub limits: LimitMode,
}

impl Default for LoopSimOptions {
    fn default() -> Self {
        LoopSimOptions {
            dt: 1e-3,
            integrator: Integrator::Rk4,
            baumgarte: Some(Baumgarte::default()),
            project: true,
            assembly: AssemblyOptions { tol: 1e-13, max_iterations: 20 },
            damping: true,
            saturate: true,
            record_every: 1,
            limits: LimitMode::Enforce,
        }
    }
}

/// Buffers for stepping a looped mechanism without allocating.
#[derive(Debug)]
pub struct LoopSimulator {
    /// The loop and tree buffers (after a step: the residual, K, G at the new state).
    pub ld: LoopData,
    /// Options.
    pub options: LoopSimOptions,
    /// The tree joints' efforts of the last controller call.
    pub tau: Vec<Real>,
    /// The loop joints' motor efforts of the last controller call.
    pub tau_loop: Vec<Real>,
    /// The tree joints' efforts at the start of the last step.
    pub tau_start: Vec<Real>,
    stepper: Stepper,
    tau_d: Vec<Real>,
    stops: LimitStops,
}

impl LoopSimulator {
    /// Buffers for `model` with [`super::Independent::Auto`] coordinates.
    pub fn new(model: &Model, options: LoopSimOptions) -> Self {
        Self::with_data(model, LoopData::new(model), options)
    }

    /// Buffers for `model` around an existing [`LoopData`] (e.g. with the user's independent
    /// coordinates).
    pub fn with_data(model: &Model, ld: LoopData, options: LoopSimOptions) -> Self {
        let n = model.nv();
        let z = || vec![0.0; n];
        LoopSimulator {
            ld,
            options,
            tau: z(),
            tau_loop: vec![0.0; model.loop_joints.len()],
            tau_start: z(),
            stepper: Stepper::new(n),
            tau_d: z(),
            stops: LimitStops::with_mode(model, options.limits),
        }
    }

    /// The limit contacts of the last step (empty when no limit acted).
    pub fn events(&self) -> &[LimitEvent] {
        self.stops.events()
    }

    /// `qdd` at stage `s` into `qdd`, calling the controller; records the applied effort.
    fn stage<F>(
        &mut self,
        model: &Model,
        t: Real,
        q: &[Real],
        qd: &[Real],
        control: &mut F,
        s: usize,
        qdd: &mut [Real],
    ) -> Result<()>
    where
        F: FnMut(Real, &[Real], &[Real], &mut [Real], &mut [Real]),
    {
        self.tau.iter_mut().for_each(|x| *x = 0.0);
        self.tau_loop.iter_mut().for_each(|x| *x = 0.0);
        control(t, q, qd, &mut self.tau, &mut self.tau_loop);
        for (l, u) in self.tau_loop.iter_mut().enumerate() {
            if !u.is_finite() {
                return Err(Error::Diverged { t, what: "loop motor effort" });
            }
            if self.options.saturate {
                let e = model.loop_joints[l].effort;
                *u = u.clamp(-e, e);
            }
            let u = *u;
            if u != 0.0 && !model.loop_joints[l].actuated {
                return Err(Error::InvalidJoint {
                    joint: model.loop_joints[l].name.clone(),
                    reason: format!("effort {u} on a passive loop joint"),
                });
            }
        }
        let actuation = Actuation { saturate: self.options.saturate, damping: self.options.damping };
        joint_efforts(model, actuation, t, qd, &mut self.tau, &mut self.tau_d)?;
        if s == 0 {
            self.tau_start.copy_from_slice(&self.tau);
        }
        let ld = &mut self.ld;
        evaluate_constraints(model, ld, q, qd)?;
        if let Some(b) = self.options.baumgarte {
            for i in 0..ld.rows {
                let mut kqd = 0.0;
                for j in 0..q.len() {
                    kqd += ld.k_mat[(i, j)] * qd[j];
                }
                ld.k_vec[i] -= 2.0 * b.alpha * kqd + b.beta * b.beta * ld.residual[i];
            }
        }
        factor_kz(model, ld)?;
        build_g(ld);
        effective_tau(ld, &self.tau_d, &self.tau_loop);
        projected_unchecked(model, ld, qd)?;
        qdd.copy_from_slice(ld.qdd.as_slice());
        Ok(())
    }

    /// Advances `(q, qd)` from `t` by one step; `control(t, q, qd, tau, tau_loop)` writes the
    /// tree joints' efforts and the loop motors' efforts; then the joint limits of
    /// `options.limits` act on the new state (the contacts are in [`LoopSimulator::events`]).
    /// Afterwards `ld.residual` holds `phi` at the new `q`.
    pub fn step<F>(
        &mut self,
        model: &Model,
        t: Real,
        q: &mut [Real],
        qd: &mut [Real],
        control: &mut F,
    ) -> Result<()>
    where
        F: FnMut(Real, &[Real], &[Real], &mut [Real], &mut [Real]),
    {
        let n = model.nv();
        crate::error::check_vec("q", q, n)?;
        crate::error::check_vec("qd", qd, n)?;
        let h = self.options.dt;
        // the stages write these buffers while the integrator's are read: lend them out
        let mut stepper = std::mem::take(&mut self.stepper);
        let r = stepper.step(self.options.integrator, t, h, q, qd, |s, ts, q, qd, qdd| {
            self.stage(model, ts, q, qd, control, s, qdd)
        });
        self.stepper = stepper;
        r?;
        if q.iter().chain(qd.iter()).any(|x| !x.is_finite()) {
            return Err(Error::Diverged { t: t + h, what: "state" });
        }
        if self.options.project {
            match assemble(model, &mut self.ld, q, &self.options.assembly) {
                // at the round-off floor of a large mechanism Newton may stall just above a
                // tight tolerance; that state is as good as it gets
                Err(Error::LoopNotClosed { residual, .. }) if residual < 1e3 * self.options.assembly.tol => {}
                r => {
                    r?;
                }
            }
            assemble_velocities(model, &mut self.ld, q, qd)?;
        } else {
            super::constraints::constraint_residual(model, &mut self.ld, q)?;
        }
        match self.options.limits {
            LimitMode::Ignore => self.stops.clear_events(),
            mode => {
                self.stops.mode = mode;
                self.stops.assembly = self.options.assembly;
                self.stops.apply_looped_unchecked(model, &mut self.ld, t + h, q, qd)?;
            }
        }
        Ok(())
    }

    /// The largest absolute loop-closure residual at the state of the last step.
    pub fn residual(&self) -> Real {
        self.ld.residual.amax()
    }
}

/// Simulates a looped mechanism for `steps` steps from `(q0, qd0)` at `t = 0` and records a
/// [`Trace`] (the tree efforts in its `tau` columns, every limit contact in its `events`). The
/// initial state must satisfy the constraints within `1e-9` (assemble it first with
/// [`super::assemble`] or [`super::project_positions`]); otherwise
/// [`Error::ConstraintViolated`]. With the limits enforced it must lie within them; otherwise
/// [`Error::OutsideLimits`].
pub fn simulate_looped<F>(
    model: &Model,
    q0: &[Real],
    qd0: &[Real],
    steps: usize,
    options: LoopSimOptions,
    mut control: F,
) -> Result<Trace>
where
    F: FnMut(Real, &[Real], &[Real], &mut [Real], &mut [Real]),
{
    let n = model.nv();
    crate::error::check_vec("q0", q0, n)?;
    crate::error::check_vec("qd0", qd0, n)?;
    if !(options.dt > 0.0 && options.dt.is_finite()) {
        return Err(Error::NonPositiveStep { what: "time step", value: options.dt });
    }
    LimitStops::check_inside(model, options.limits, q0, qd0)?;
    let mut sim = LoopSimulator::new(model, options);
    let tol = 1e-9;
    let r = super::constraints::constraint_residual(model, &mut sim.ld, q0)?;
    let kqd = (0..sim.ld.rows)
        .map(|i| (0..n).map(|j| sim.ld.k_mat[(i, j)] * qd0[j]).sum::<Real>().abs())
        .fold(0.0, Real::max);
    for (what, v) in [("position", r), ("velocity", kqd)] {
        if v > tol {
            let row = (0..sim.ld.rows)
                .max_by(|&a, &b| sim.ld.residual[a].abs().total_cmp(&sim.ld.residual[b].abs()))
                .unwrap_or(0);
            return Err(Error::ConstraintViolated {
                what,
                loop_joint: sim.ld.row_name(model, row),
                residual: v,
                tolerance: tol,
            });
        }
    }
    let mut rec = Recording::new(model, q0, qd0, options.record_every);
    for k in 0..steps {
        let t = k as Real * options.dt;
        rec.start_step();
        sim.step(model, t, &mut rec.q, &mut rec.qd, &mut control)?;
        rec.end_step(k, t, sim.events(), &sim.tau_start);
    }
    let t_end = steps as Real * options.dt;
    let mut tau = vec![0.0; n];
    let mut tau_loop = vec![0.0; model.loop_joints.len()];
    control(t_end, &rec.q, &rec.qd, &mut tau, &mut tau_loop);
    Ok(rec.finish(t_end, &tau))
}
