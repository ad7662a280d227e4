//! Fixed-step simulation over forward dynamics.
//!
//! The state is `(q, qd)`. Each step asks the control callback for `tau = f(t, q, qd)`,
//! saturates it at the joints' effort limits (if asked), subtracts viscous joint damping
//! `d_i qd_i`, adds the external forces and integrates `qdd = FD(q, qd, tau)`:
//!
//! - semi-implicit (symplectic) Euler: `qd += h qdd; q += h qd`;
//! - classical RK4 on `(q, qd)`, with the controller evaluated at every stage.
//!
//! At the end of the step the joint limits act on the new state ([`crate::limits`], chosen by
//! [`SimOptions::limits`]): a joint at or beyond a position limit and moving outward stops in
//! an inelastic impact (`q_i` at the limit, `qd+ = qd + H^-1 E_A p` with the outward velocity
//! 0), and a joint faster than its velocity limit is brought back to it the same way. Each
//! contact is a [`LimitEvent`] ([`Simulator::events`], [`Trace::events`]).
//!
//! [`Simulator::step`] allocates nothing, with or without contacts; [`simulate`] records a
//! [`Trace`].

use crate::algorithms::aba::aba_unchecked;
use crate::algorithms::kinematics::poses;
use crate::algorithms::ltdl::forward_dynamics_crba;
use crate::algorithms::rnea::ExternalForces;
use crate::data::Data;
use crate::error::{Error, Result, check_vec};
use crate::limits::{LimitEvent, LimitMode, LimitStops};
use crate::model::Model;
use crate::spatial::{Force, Real};
use std::io::Write;

/// The integration scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Semi-implicit (symplectic) Euler, first order.
    SemiImplicitEuler,
    /// Classical fourth-order Runge-Kutta.
    #[default]
    Rk4,
}

/// Which forward-dynamics algorithm the simulator calls.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Solver {
    /// Articulated-body algorithm, O(n).
    #[default]
    Aba,
    /// CRBA + tree-sparse LTDL + solve.
    Crba,
}

/// Simulation settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// Time step (s).
    pub dt: Real,
    /// Integration scheme.
    pub integrator: Integrator,
    /// Forward-dynamics algorithm.
    pub solver: Solver,
    /// Clamp the commanded efforts to the joints' effort limits.
    pub saturate: bool,
    /// Apply the joints' viscous damping.
    pub damping: bool,
    /// Record every k-th step in the trace (1 = every step).
    pub record_every: usize,
    /// Which joint limits act at the end of each step (default: position and velocity limits).
    pub limits: LimitMode,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            dt: 1e-3,
            integrator: Integrator::Rk4,
            solver: Solver::Aba,
            saturate: true,
            damping: true,
            record_every: 1,
            limits: LimitMode::Enforce,
        }
    }
}

/// The stage derivatives and intermediate states of one explicit step, shared by
/// [`Simulator`] and the looped simulator so that the integrator arithmetic exists once.
#[derive(Clone, Debug)]
pub(crate) struct StageBuffers {
    /// `k_q[s]`: qd at stage s.
    pub k_q: [Vec<Real>; 4],
    /// `k_qd[s]`: qdd at stage s.
    pub k_qd: [Vec<Real>; 4],
    /// The state at which the next stage is evaluated.
    pub q_s: Vec<Real>,
    /// Its velocity.
    pub qd_s: Vec<Real>,
}

/// RK4's stages after the first: (stage, fraction of the step).
pub(crate) const RK4_STAGES: [(usize, Real); 3] = [(1, 0.5), (2, 0.5), (3, 1.0)];

impl StageBuffers {
    pub(crate) fn new(n: usize) -> Self {
        let z = || vec![0.0; n];
        StageBuffers { k_q: [z(), z(), z(), z()], k_qd: [z(), z(), z(), z()], q_s: z(), qd_s: z() }
    }

    /// Stores stage `s`'s derivatives.
    #[inline]
    pub(crate) fn record(&mut self, s: usize, qd: &[Real], qdd: &[Real]) {
        self.k_q[s].copy_from_slice(qd);
        self.k_qd[s].copy_from_slice(qdd);
    }

    /// `(q_s, qd_s) = (q, qd) + c h k[s - 1]`, the state of RK4 stage `s`.
    #[inline]
    pub(crate) fn stage_state(&mut self, s: usize, ch: Real, q: &[Real], qd: &[Real]) {
        for k in 0..q.len() {
            self.q_s[k] = q[k] + ch * self.k_q[s - 1][k];
            self.qd_s[k] = qd[k] + ch * self.k_qd[s - 1][k];
        }
    }

    /// The RK4 update from the four stages.
    #[inline]
    pub(crate) fn rk4_finish(&self, h: Real, q: &mut [Real], qd: &mut [Real]) {
        let (kq, kqd) = (&self.k_q, &self.k_qd);
        for k in 0..q.len() {
            q[k] += h / 6.0 * (kq[0][k] + 2.0 * kq[1][k] + 2.0 * kq[2][k] + kq[3][k]);
            qd[k] += h / 6.0 * (kqd[0][k] + 2.0 * kqd[1][k] + 2.0 * kqd[2][k] + kqd[3][k]);
        }
    }

    /// The semi-implicit Euler update from stage 0.
    #[inline]
    pub(crate) fn euler_finish(&self, h: Real, q: &mut [Real], qd: &mut [Real]) {
        for k in 0..q.len() {
            qd[k] += h * self.k_qd[0][k];
            q[k] += h * qd[k];
        }
    }
}

/// Buffers for stepping one model without allocating.
#[derive(Clone, Debug)]
pub struct Simulator {
    /// The dynamics buffers.
    pub data: Data,
    /// Options.
    pub options: SimOptions,
    /// The efforts of the last controller call (after saturation, before damping).
    pub tau: Vec<Real>,
    /// The efforts applied at the start of the last step (after saturation, before damping).
    pub tau_start: Vec<Real>,
    tau_eff: Vec<Real>,
    rk: StageBuffers,
    stops: LimitStops,
}

impl Simulator {
    /// Buffers for `model`.
    pub fn new(model: &Model, options: SimOptions) -> Self {
        let n = model.nv();
        let z = || vec![0.0; n];
        Simulator {
            data: Data::new(model),
            options,
            tau: z(),
            tau_start: z(),
            tau_eff: z(),
            rk: StageBuffers::new(n),
            stops: LimitStops::with_mode(model, options.limits),
        }
    }

    /// The limit contacts of the last step (empty when no limit acted).
    pub fn events(&self) -> &[LimitEvent] {
        self.stops.events()
    }

    /// `qdd` at one stage into `qdd_out`, calling the controller; records the applied effort.
    fn stage<F>(
        &mut self,
        model: &Model,
        t: Real,
        q: &[Real],
        qd: &[Real],
        control: &mut F,
        f_ext: Option<&[Force]>,
        stage: usize,
    ) -> Result<()>
    where
        F: FnMut(Real, &[Real], &[Real], &mut [Real]),
    {
        let n = model.nv();
        self.tau.iter_mut().for_each(|x| *x = 0.0);
        control(t, q, qd, &mut self.tau);
        for k in 0..n {
            let mut u = self.tau[k];
            if !u.is_finite() {
                return Err(Error::Diverged { t, what: "control effort" });
            }
            if self.options.saturate {
                let e = model.limits[k + 1].effort;
                u = u.clamp(-e, e);
                self.tau[k] = u;
            }
            if self.options.damping {
                u -= model.damping[k + 1] * qd[k];
            }
            self.tau_eff[k] = u;
        }
        let fe = match f_ext {
            Some(f) => ExternalForces::World(f),
            None => ExternalForces::None,
        };
        match self.options.solver {
            Solver::Aba => {
                poses(model, &mut self.data, q);
                aba_unchecked(model, &mut self.data, qd, &self.tau_eff, fe)?;
            }
            Solver::Crba => {
                forward_dynamics_crba(model, &mut self.data, q, qd, &self.tau_eff, fe)?;
            }
        }
        self.rk.record(stage, qd, self.data.qdd.as_slice());
        Ok(())
    }

    /// Advances `(q, qd)` from `t` by one step, then applies the joint limits of
    /// `options.limits` to the new state (the contacts are in [`Simulator::events`]). Errors if
    /// `q`, `qd` or `f_ext` have the wrong length or a non-finite entry, if the simulator was
    /// made for another model, and if the state or the effort stops being finite.
    pub fn step<F>(
        &mut self,
        model: &Model,
        t: Real,
        q: &mut [Real],
        qd: &mut [Real],
        control: &mut F,
        f_ext: Option<&[Force]>,
    ) -> Result<()>
    where
        F: FnMut(Real, &[Real], &[Real], &mut [Real]),
    {
        let n = model.nv();
        if self.data.x_up.len() != model.nb || self.tau.len() != n {
            return Err(Error::SizeMismatch {
                what: "simulator buffers (made for another model)",
                expected: n,
                got: self.tau.len(),
            });
        }
        check_vec("q", q, n)?;
        check_vec("qd", qd, n)?;
        if let Some(f) = f_ext {
            ExternalForces::World(f).check(n)?;
        }
        let h = self.options.dt;
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::NonPositiveStep { what: "time step", value: h });
        }
        match self.options.integrator {
            Integrator::SemiImplicitEuler => {
                self.stage(model, t, q, qd, control, f_ext, 0)?;
                self.tau_start.copy_from_slice(&self.tau);
                self.rk.euler_finish(h, q, qd);
            }
            Integrator::Rk4 => {
                self.stage(model, t, q, qd, control, f_ext, 0)?;
                self.tau_start.copy_from_slice(&self.tau);
                for (stage, c) in RK4_STAGES {
                    self.rk.stage_state(stage, c * h, q, qd);
                    // the stage state is read while the buffers are written: lend it out
                    let (q_s, qd_s) = (std::mem::take(&mut self.rk.q_s), std::mem::take(&mut self.rk.qd_s));
                    let r = self.stage(model, t + c * h, &q_s, &qd_s, control, f_ext, stage);
                    self.rk.q_s = q_s;
                    self.rk.qd_s = qd_s;
                    r?;
                }
                self.rk.rk4_finish(h, q, qd);
            }
        }
        if q.iter().chain(qd.iter()).any(|x| !x.is_finite()) {
            return Err(Error::Diverged { t: t + h, what: "state" });
        }
        match self.options.limits {
            LimitMode::Ignore => self.stops.clear_events(),
            mode => {
                self.stops.mode = mode;
                self.stops.apply_tree_unchecked(model, &mut self.data, t + h, q, qd)?;
            }
        }
        Ok(())
    }
}

/// A recorded simulation: one row per recorded sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Joint names (the order of q).
    pub joint_names: Vec<String>,
    /// Sample times.
    pub t: Vec<Real>,
    /// Joint positions, `nv` per sample, row after row.
    pub q: Vec<Real>,
    /// Joint velocities, `nv` per sample.
    pub qd: Vec<Real>,
    /// Applied efforts (after saturation) at the sample, `nv` per sample.
    pub tau: Vec<Real>,
    /// Every limit contact of the run (of every step, recorded or not), in time order.
    pub events: Vec<LimitEvent>,
}

impl Trace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the trace has no sample.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    fn nv(&self) -> usize {
        self.joint_names.len()
    }

    /// q at sample k.
    pub fn q_at(&self, k: usize) -> &[Real] {
        &self.q[k * self.nv()..(k + 1) * self.nv()]
    }

    /// qd at sample k.
    pub fn qd_at(&self, k: usize) -> &[Real] {
        &self.qd[k * self.nv()..(k + 1) * self.nv()]
    }

    /// tau at sample k.
    pub fn tau_at(&self, k: usize) -> &[Real] {
        &self.tau[k * self.nv()..(k + 1) * self.nv()]
    }

    /// Writes CSV: `t`, then `q_<joint>`, `qd_<joint>`, `tau_<joint>` columns.
    pub fn write_csv<W: Write>(&self, mut w: W) -> std::io::Result<()> {
        let mut header = vec!["t".to_string()];
        for p in ["q", "qd", "tau"] {
            header.extend(self.joint_names.iter().map(|j| format!("{p}_{j}")));
        }
        writeln!(w, "{}", header.join(","))?;
        for k in 0..self.len() {
            write!(w, "{}", self.t[k])?;
            for col in [self.q_at(k), self.qd_at(k), self.tau_at(k)] {
                for x in col {
                    write!(w, ",{x}")?;
                }
            }
            writeln!(w)?;
        }
        Ok(())
    }

    /// Writes the CSV file at `path`.
    pub fn save_csv(&self, path: &std::path::Path) -> Result<()> {
        let io = |e: std::io::Error| Error::io(path.display(), e);
        let f = std::fs::File::create(path).map_err(io)?;
        self.write_csv(std::io::BufWriter::new(f)).map_err(io)
    }
}

/// Simulates `steps` steps from `(q0, qd0)` at `t = 0` and records a trace with every limit
/// contact. With the limits enforced the initial state must lie within them (a position in
/// `[lower, upper]`, and with [`LimitMode::Enforce`] a speed within the velocity limit);
/// otherwise [`Error::OutsideLimits`].
pub fn simulate<F>(
    model: &Model,
    q0: &[Real],
    qd0: &[Real],
    steps: usize,
    options: SimOptions,
    mut control: F,
    f_ext: Option<&[Force]>,
) -> Result<Trace>
where
    F: FnMut(Real, &[Real], &[Real], &mut [Real]),
{
    let n = model.nv();
    check_vec("q0", q0, n)?;
    check_vec("qd0", qd0, n)?;
    if !(options.dt > 0.0 && options.dt.is_finite()) {
        return Err(Error::NonPositiveStep { what: "time step", value: options.dt });
    }
    if let Some(f) = f_ext {
        ExternalForces::World(f).check(n)?;
    }
    LimitStops::check_inside(model, options.limits, q0, qd0)?;
    let mut sim = Simulator::new(model, options);
    let mut q = q0.to_vec();
    let mut qd = qd0.to_vec();
    let every = options.record_every.max(1);
    let mut trace = Trace { joint_names: model.joint_names_in_order().to_vec(), ..Default::default() };
    let record = |trace: &mut Trace, t: Real, q: &[Real], qd: &[Real], tau: &[Real]| {
        trace.t.push(t);
        trace.q.extend_from_slice(q);
        trace.qd.extend_from_slice(qd);
        trace.tau.extend_from_slice(tau);
    };
    for k in 0..steps {
        let t = k as Real * options.dt;
        let (q_before, qd_before) = (q.clone(), qd.clone());
        sim.step(model, t, &mut q, &mut qd, &mut control, f_ext)?;
        trace.events.extend_from_slice(sim.events());
        if k % every == 0 {
            record(&mut trace, t, &q_before, &qd_before, &sim.tau_start);
        }
    }
    // the final state, with the effort the controller asks for there
    let t_end = steps as Real * options.dt;
    let mut tau = vec![0.0; n];
    control(t_end, &q, &qd, &mut tau);
    if options.saturate {
        for k in 0..n {
            let e = model.limits[k + 1].effort;
            tau[k] = tau[k].clamp(-e, e);
        }
    }
    record(&mut trace, t_end, &q, &qd, &tau);
    Ok(trace)
}
