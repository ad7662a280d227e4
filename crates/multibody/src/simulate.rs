//! Fixed-step simulation over forward dynamics.
//!
//! The state is `(q, qd)`. Each step asks the control callback for `tau = f(t, q, qd)`, passes
//! it through the joints' own laws ([`crate::actuation`]: saturation at the effort limits, then
//! viscous damping `d_i qd_i`), adds the external forces and integrates `qdd = FD(q, qd, tau)`
//! with one of the schemes of [`crate::integrate`]:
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
//! 1. per stage: the controller's efforts, [`joint_efforts`], ABA (or CRBA + LTDL);
//! 2. the integrator's update;
//! 3. the limit stops.
//!
//! Cost: per step one (Euler) or four (RK4) forward dynamics, O(n) each with ABA, and O(n)
//! comparisons for the limits when none acts. [`Simulator::step`] allocates nothing, with or
//! without contacts; a [`Simulation`] (or [`simulate`], its passive case) records a [`Trace`].

use crate::actuation::{Actuation, joint_efforts, saturate};
use crate::algorithms::aba::aba_unchecked;
use crate::algorithms::ltdl::forward_dynamics_crba;
use crate::algorithms::rnea::ExternalForces;
use crate::data::Data;
use crate::error::{Error, Result, check_vec};
pub use crate::integrate::Integrator;
use crate::integrate::Stepper;
use crate::limits::{LimitEvent, LimitMode, LimitStops};
use crate::model::Model;
use crate::spatial::Real;
use std::io::Write;

/// Which forward-dynamics algorithm the simulator calls.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Solver {
    /// Articulated-body algorithm, O(n).
    #[default]
    Aba,
    /// CRBA + tree-sparse LTDL + solve.
    Crba,
}

/// Simulation settings; [`SimOptions::default`] gives the value named in each field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// Time step (s; default `1e-3`).
    pub dt: Real,
    /// Integration scheme (default [`Integrator::Rk4`]).
    pub integrator: Integrator,
    /// Forward-dynamics algorithm (default [`Solver::Aba`]).
    pub solver: Solver,
    /// Clamp the commanded efforts to the joints' effort limits (default true).
    pub saturate: bool,
    /// Apply the joints' viscous damping (default true).
    pub damping: bool,
    /// Record every k-th step in the trace (default 1: every step).
    pub record_every: usize,
    /// Which joint limits act at the end of each step (default [`LimitMode::Enforce`]: position
    /// and velocity limits).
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

impl SimOptions {
    /// The joint laws these options ask for.
    pub fn actuation(&self) -> Actuation {
        Actuation { saturate: self.saturate, damping: self.damping }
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
    stepper: Stepper,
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
            stepper: Stepper::new(n),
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
        f_ext: ExternalForces,
        s: usize,
        qdd: &mut [Real],
    ) -> Result<()>
    where
        F: FnMut(Real, &[Real], &[Real], &mut [Real]),
    {
        self.tau.iter_mut().for_each(|x| *x = 0.0);
        control(t, q, qd, &mut self.tau);
        joint_efforts(model, self.options.actuation(), t, qd, &mut self.tau, &mut self.tau_eff)?;
        if s == 0 {
            self.tau_start.copy_from_slice(&self.tau);
        }
        match self.options.solver {
            Solver::Aba => {
                aba_unchecked(model, &mut self.data, q, qd, &self.tau_eff, f_ext)?;
            }
            Solver::Crba => {
                forward_dynamics_crba(model, &mut self.data, q, qd, &self.tau_eff, f_ext)?;
            }
        }
        qdd.copy_from_slice(self.data.qdd.as_slice());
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
        f_ext: ExternalForces,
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
        f_ext.check(n)?;
        let h = self.options.dt;
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::NonPositiveStep { what: "time step", value: h });
        }
        // the stages write these buffers while the integrator's are read: lend them out
        let mut stepper = std::mem::take(&mut self.stepper);
        let r = stepper.step(self.options.integrator, t, h, q, qd, |s, ts, q, qd, qdd| {
            self.stage(model, ts, q, qd, control, f_ext, s, qdd)
        });
        self.stepper = stepper;
        r?;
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

    /// Appends one sample.
    pub(crate) fn record(&mut self, t: Real, q: &[Real], qd: &[Real], tau: &[Real]) {
        self.t.push(t);
        self.q.extend_from_slice(q);
        self.qd.extend_from_slice(qd);
        self.tau.extend_from_slice(tau);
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

/// A passive controller: every effort zero.
fn passive(_: Real, _: &[Real], _: &[Real], _: &mut [Real]) {}

/// A recorded simulation of a kinematic tree, set up by named settings and run from an initial
/// state:
///
/// ```
/// use planar_multibody::{ExternalForces, Simulation, models};
/// let model = models::double_pendulum();
/// let trace = Simulation::new(&model)
///     .dt(1e-3)
///     .steps(500)
///     .control(|_t, q, _qd, tau| tau[1] = -2.0 * q[1])
///     .external_forces(ExternalForces::None)
///     .run(&[0.3, 0.0], &[0.0, 0.0])
///     .unwrap();
/// assert_eq!(trace.len(), 501);
/// ```
///
/// Defaults: [`SimOptions::default`], 0 steps (only the initial state is recorded), every
/// effort zero, no external force.
#[derive(Clone, Debug)]
pub struct Simulation<'a, F = fn(Real, &[Real], &[Real], &mut [Real])> {
    model: &'a Model,
    options: SimOptions,
    steps: usize,
    control: F,
    f_ext: ExternalForces<'a>,
}

impl<'a> Simulation<'a> {
    /// A passive simulation of `model` with the default settings.
    pub fn new(model: &'a Model) -> Self {
        Simulation {
            model,
            options: SimOptions::default(),
            steps: 0,
            control: passive,
            f_ext: ExternalForces::None,
        }
    }
}

impl<'a, F> Simulation<'a, F>
where
    F: FnMut(Real, &[Real], &[Real], &mut [Real]),
{
    /// All the options at once.
    pub fn options(mut self, options: SimOptions) -> Self {
        self.options = options;
        self
    }

    /// The time step (s).
    pub fn dt(mut self, dt: Real) -> Self {
        self.options.dt = dt;
        self
    }

    /// The integration scheme.
    pub fn integrator(mut self, integrator: Integrator) -> Self {
        self.options.integrator = integrator;
        self
    }

    /// Record every k-th step (and the final state).
    pub fn record_every(mut self, k: usize) -> Self {
        self.options.record_every = k;
        self
    }

    /// Which joint limits act.
    pub fn limits(mut self, limits: LimitMode) -> Self {
        self.options.limits = limits;
        self
    }

    /// The number of steps.
    pub fn steps(mut self, steps: usize) -> Self {
        self.steps = steps;
        self
    }

    /// The controller `control(t, q, qd, tau)`, which writes the commanded efforts (`tau` is
    /// zeroed before each call).
    pub fn control<G>(self, control: G) -> Simulation<'a, G>
    where
        G: FnMut(Real, &[Real], &[Real], &mut [Real]),
    {
        let Simulation { model, options, steps, f_ext, .. } = self;
        Simulation { model, options, steps, control, f_ext }
    }

    /// Constant external forces on the bodies, one per moving body.
    pub fn external_forces(mut self, f_ext: ExternalForces<'a>) -> Self {
        self.f_ext = f_ext;
        self
    }

    /// Simulates the steps from `(q0, qd0)` at `t = 0` and records a trace with every limit
    /// contact: the state and the applied efforts at the start of every recorded step, and the
    /// final state with the (saturated) efforts the controller asks for there. With the limits
    /// enforced the initial state must lie within them (a position in `[lower, upper]`, and with
    /// [`LimitMode::Enforce`] a speed within the velocity limit); otherwise
    /// [`Error::OutsideLimits`].
    pub fn run(self, q0: &[Real], qd0: &[Real]) -> Result<Trace> {
        let Simulation { model, options, steps, mut control, f_ext } = self;
        let n = model.nv();
        check_vec("q0", q0, n)?;
        check_vec("qd0", qd0, n)?;
        if !(options.dt > 0.0 && options.dt.is_finite()) {
            return Err(Error::NonPositiveStep { what: "time step", value: options.dt });
        }
        f_ext.check(n)?;
        LimitStops::check_inside(model, options.limits, q0, qd0)?;
        let mut sim = Simulator::new(model, options);
        let mut rec = Recording::new(model, q0, qd0, options.record_every);
        for k in 0..steps {
            let t = k as Real * options.dt;
            rec.start_step();
            sim.step(model, t, &mut rec.q, &mut rec.qd, &mut control, f_ext)?;
            rec.end_step(k, t, sim.events(), &sim.tau_start);
        }
        // the final state, with the effort the controller asks for there
        let t_end = steps as Real * options.dt;
        let mut tau = vec![0.0; n];
        control(t_end, &rec.q, &rec.qd, &mut tau);
        if options.saturate {
            saturate(model, &mut tau);
        }
        Ok(rec.finish(t_end, &tau))
    }
}

/// The recording of a simulation run, shared by [`Simulation::run`] and
/// [`crate::loops::simulate_looped`]: the state, its value at the start of the step, and the
/// trace.
pub(crate) struct Recording {
    pub(crate) q: Vec<Real>,
    pub(crate) qd: Vec<Real>,
    q_before: Vec<Real>,
    qd_before: Vec<Real>,
    every: usize,
    trace: Trace,
}

impl Recording {
    /// From `(q0, qd0)` of `model`, recording every `every`-th step.
    pub(crate) fn new(model: &Model, q0: &[Real], qd0: &[Real], every: usize) -> Self {
        Recording {
            q: q0.to_vec(),
            qd: qd0.to_vec(),
            q_before: q0.to_vec(),
            qd_before: qd0.to_vec(),
            every: every.max(1),
            trace: Trace { joint_names: model.joint_names_in_order().to_vec(), ..Default::default() },
        }
    }

    /// Keeps the state at the start of the step.
    pub(crate) fn start_step(&mut self) {
        self.q_before.copy_from_slice(&self.q);
        self.qd_before.copy_from_slice(&self.qd);
    }

    /// After step `k` from `t`: its limit contacts, and (every `every`-th step) its start with
    /// the efforts applied there.
    pub(crate) fn end_step(&mut self, k: usize, t: Real, events: &[LimitEvent], tau_start: &[Real]) {
        self.trace.events.extend_from_slice(events);
        if k.is_multiple_of(self.every) {
            self.trace.record(t, &self.q_before, &self.qd_before, tau_start);
        }
    }

    /// The trace, with the final state at `t_end` and its efforts `tau`.
    pub(crate) fn finish(mut self, t_end: Real, tau: &[Real]) -> Trace {
        let (q, qd) = (std::mem::take(&mut self.q), std::mem::take(&mut self.qd));
        self.trace.record(t_end, &q, &qd, tau);
        self.trace
    }
}

/// The passive case of [`Simulation`]: `steps` steps from `(q0, qd0)` with `options`, no effort
/// and no external force.
pub fn simulate(
    model: &Model,
    q0: &[Real],
    qd0: &[Real],
    steps: usize,
    options: SimOptions,
) -> Result<Trace> {
    Simulation::new(model).options(options).steps(steps).run(q0, qd0)
}
