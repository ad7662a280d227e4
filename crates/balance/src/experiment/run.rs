//! The stepping of a closed-loop experiment. Per step of length `h`:
//!
//! 1. apply the G switches that are due (`Controller::set_mapping`; commands after a switch are
//!    in the new coordinates `y = G^-1 q_a`);
//! 2. draw the sensor noise of this step (held over its RK4 stages);
//! 3. classical RK4 on `(q, qd)` ([`Rk4`]); at every stage (continuous control) or at the
//!    samples of a fixed control rate (zero-order hold: stage 0 of every k-th step) the
//!    controller maps the measured state and the commands `y2c(t)`, `y3c(t)`
//!    ([`Reference::set_commands`]) to joint torques, which the actuators saturate at the effort
//!    limits ([`joint_efforts`]; the plant's joints have no viscous damping, as in the paper);
//!    `qdd = ABA(q, qd, tau)` (loops: [`Plant::accelerations`]);
//! 4. at the step's first stage record the trace row: commands, `y = G^-1 q_a`, joint angles,
//!    Tc, Y1, the velocity gains, the torques applied, and the plant's true support reaction
//!    (the force across the support joint at the stage-0 accelerations: a tree's from that
//!    stage's forward dynamics, [`Plant::accelerations_and_reaction`]; a looped plant's by one
//!    RNEA pass), and check it for a fall ([`crate::experiment::falls`]);
//! 5. after the step a looped plant's state is projected back onto the constraints
//!    ([`Plant::correct`]), and the joints' limits act as stops ([`Plant::stop_at_limits`]: the
//!    inelastic stops and speed caps of the multibody simulators; a contact's start is
//!    recorded). A controller error, a non-finite state or a fall stops the run.
//!
//! The comparison run without feed-forward (column `y2o`) steps in lockstep with the main run,
//! one step of it before each step of the main run, so that both rows of a sample are at hand
//! together. How much of the trace a run keeps in memory is the caller's choice
//! ([`TraceStore`]), and [`Experiment::last_row`] hands out each row as it is recorded (the CLI
//! streams them to disk).
//!
//! Cost per step: 4 controller calls (continuous; O(n) each) or `h * rate` of them and 4 ABA passes
//! (O(n); a tree's first one gives the support reaction; a looped plant's reaction is one RNEA),
//! twice with the comparison. After [`Experiment::new`] nothing is
//! allocated per step: the stored trace columns are reserved up front (for the whole run with
//! [`TraceStore::Full`], for the bound with [`TraceStore::Decimated`]) and the reference buffers
//! are reused (a G switch and the first occurrence of a warning are the only exceptions, both rare
//! events).

use crate::controller::{Controller, FeedForward, Reference};
use crate::error::{Error, Result};
use crate::experiment::falls::{Fall, FallKind, GroundCheck, detect};
use crate::experiment::spec::{ControlLaw, ControlMode, ExperimentSpec, actuated_joints, perturbed_model};
use crate::experiment::trace::{LimitContact, MAX_LIMIT_CONTACTS, Record, Recorder, TraceStore, Warning};
use crate::mapping::Mapping;
use crate::plant::Plant;
use crate::system::BalanceSystem;
use planar_multibody::{
    Actuation, Data, Force, LimitKind, LimitStops, Model, ModelBuilder, Real, Rk4, joint_efforts,
};

/// The sensor noise's seeded generator (SplitMix64; G. L. Steele, D. Lea, C. H. Flood, OOPSLA
/// 2014) with Box-Muller normals, so that noisy runs are reproducible without a dependency.
#[derive(Clone, Debug)]
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1].
    fn uniform(&mut self) -> Real {
        ((self.next_u64() >> 11) as Real + 1.0) / (1u64 << 53) as Real
    }
    fn normal(&mut self) -> Real {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A stage that failed: when, and the controller's or the plant's message.
#[derive(Debug)]
struct StageFailure {
    t: Option<Real>,
    message: String,
}

impl From<planar_multibody::Error> for StageFailure {
    fn from(e: planar_multibody::Error) -> Self {
        StageFailure { t: None, message: e.to_string() }
    }
}

/// A closed-loop run in progress: [`Experiment::new`], then [`Experiment::step`] until it returns
/// false (or [`Experiment::run`]), then [`Experiment::finish`].
pub struct Experiment {
    spec: ExperimentSpec,
    /// The plant's model: the spec's, with its effort limits where the spec sets them.
    model: Model,
    controller: Controller,
    plant: Plant,
    /// q indices of the actuated joints (all but the support for a tree; the independent
    /// actuated joints of a looped mechanism), model order.
    act: Vec<usize>,
    data_rx: Data,
    q: Vec<Real>,
    qd: Vec<Real>,
    qm: Vec<Real>,
    qdm: Vec<Real>,
    noise_q: Vec<Real>,
    noise_qd: Vec<Real>,
    tau: Vec<Real>,
    tau_eff: Vec<Real>,
    /// Effort limit per actuated joint.
    limits: Vec<Real>,
    reference: Reference,
    /// The integrator's buffers, boxed so that a step lends them out by moving a pointer.
    rk4: Option<Box<Rk4>>,
    /// The accelerations of the final sample.
    qdd_final: Vec<Real>,
    /// The support reaction of the last stage that asked for it, when the forward dynamics gave
    /// it (a tree; taken by the row recorded at that stage).
    stage_reaction: Option<Force>,
    y_tmp: Vec<Real>,
    qa_tmp: Vec<Real>,
    rng: Option<Rng>,
    hold_every: usize,
    step_index: usize,
    steps: usize,
    next_switch: usize,
    switch_times: Vec<Real>,
    recorder: Recorder,
    /// Whether the last step (or [`Experiment::record_final`]) recorded a row.
    row_ready: bool,
    /// The step index at which the final sample was recorded.
    final_at: Option<usize>,
    /// The run without feed-forward, stepped in lockstep (column `y2o`).
    comparison: Option<Box<Experiment>>,
    /// The joints' limit stops, and per joint whether it touched a limit in the last step.
    stops: LimitStops,
    in_contact: Vec<bool>,
    /// Contacts: (joint index, t, kind, value), at most [`MAX_LIMIT_CONTACTS`], and their count.
    contacts: Vec<(usize, Real, LimitKind, Real)>,
    contact_count: usize,
    /// y2 of the last recorded row (what the comparison hands to the main run).
    last_y2: Real,
    interrupted: bool,
    fall: Option<Fall>,
    warnings: Vec<Warning>,
    warned: [bool; 4],
    ground: GroundCheck,
    peak_requested: Vec<Real>,
    saturated: Vec<usize>,
    samples: usize,
}

impl Experiment {
    /// Checks the spec and allocates every buffer of the run, keeping every recorded row in
    /// memory ([`TraceStore::Full`]).
    pub fn new(spec: ExperimentSpec) -> Result<Self> {
        Self::with_store(spec, TraceStore::Full)
    }

    /// Like [`Experiment::new`], keeping as much of the trace in memory as `store` says.
    pub fn with_store(spec: ExperimentSpec, store: TraceStore) -> Result<Self> {
        let model = &spec.model;
        let n = model.nv();
        let invalid = |what, reason: String| Err(Error::ExperimentSetting { what, reason });
        if !(spec.dt > 0.0 && spec.dt.is_finite()) {
            return invalid("dt", format!("must be positive and finite, got {}", spec.dt));
        }
        if !(spec.duration >= 0.0 && spec.duration.is_finite()) {
            return invalid("duration", format!("must be non-negative and finite, got {}", spec.duration));
        }
        if spec.q0.len() != n || spec.qd0.len() != n {
            return invalid("initial state", format!("q0 and qd0 need {n} entries (support joint first)"));
        }
        if spec.q0.iter().chain(&spec.qd0).any(|x| !x.is_finite()) {
            return invalid("initial state", "non-finite entry".into());
        }
        if n < 2 {
            return invalid("model", "needs a support joint and at least one actuated joint".into());
        }
        let act = actuated_joints(&spec)?;
        let na = act.len();
        if spec.y3c.len() != na - 1 {
            return invalid("y3 commands", format!("expected {} (n_a - 1), got {}", na - 1, spec.y3c.len()));
        }
        let mut last = Real::NEG_INFINITY;
        for s in &spec.schedule {
            if !(s.t.is_finite() && s.t >= last) {
                return invalid(
                    "schedule",
                    format!("switch times must be finite and increasing (at {})", s.t),
                );
            }
            last = s.t;
        }
        let hold_every = match spec.control {
            ControlMode::Continuous => 0,
            ControlMode::ZeroOrderHold { rate } => {
                if !(rate > 0.0 && rate.is_finite()) {
                    return invalid("control rate", format!("must be positive, got {rate}"));
                }
                let k = 1.0 / (rate * spec.dt);
                let kr = k.round();
                if kr < 1.0 || (k - kr).abs() > 1e-6 * k {
                    return invalid(
                        "control rate",
                        format!("the period 1/{rate} s must be a whole number of steps of {} s", spec.dt),
                    );
                }
                kr as usize
            }
        };
        let limits: Vec<Real> = match &spec.effort_limits {
            Some(l) => {
                if l.len() != na {
                    return invalid(
                        "effort limits",
                        format!("expected {na} (one per actuated joint), got {}", l.len()),
                    );
                }
                if l.iter().any(|x| x.is_nan() || *x <= 0.0) {
                    return invalid("effort limits", "must be positive".into());
                }
                l.clone()
            }
            None => act.iter().map(|&i| model.limits()[i + 1].effort).collect(),
        };
        if let Some(mu) = spec.falls.friction
            && (mu.is_nan() || mu < 0.0)
        {
            return invalid("friction", format!("must be non-negative, got {mu}"));
        }
        if let Some(noise) = &spec.noise
            && !(noise.q_std >= 0.0
                && noise.qd_std >= 0.0
                && noise.q_std.is_finite()
                && noise.qd_std.is_finite())
        {
            return invalid("noise", "standard deviations must be non-negative and finite".into());
        }
        let controller_model = match &spec.model_error {
            Some(e) => perturbed_model(model, e)?,
            None => model.clone(),
        };
        let mut settings = spec.settings;
        if let Some(mu) = spec.falls.friction {
            settings.friction = Some(mu);
        }
        let mapping = Mapping::new(spec.g.clone())?;
        let system = if model.constraint_rows() > 0 {
            let names: Vec<&str> = spec.independent.iter().map(String::as_str).collect();
            BalanceSystem::with_loops(&controller_model, &spec.support, mapping, &names)?
        } else {
            BalanceSystem::new(&controller_model, &spec.support, mapping)?
        };
        if spec.compare_without_feedforward && spec.law != ControlLaw::Featherstone {
            return invalid(
                "compare_without_feedforward",
                "the run without feed-forward is a comparison for the featherstone controller; the LQR has no feed-forward"
                    .into(),
            );
        }
        let controller = match &spec.law {
            ControlLaw::Featherstone => Controller::new(system, settings)?,
            ControlLaw::Lqr(weights) => Controller::with_lqr(system, settings, weights, &spec.q0)?,
        };
        let steps = (spec.duration / spec.dt - 1e-9).ceil().max(0.0) as usize;
        let every = spec.record_every.max(1);
        let recorder = Recorder::new(
            model,
            &act,
            spec.compare_without_feedforward,
            steps,
            every,
            store,
            spec.schedule.len(),
        )?;
        let comparison = if spec.compare_without_feedforward {
            let mut c = spec.clone();
            c.compare_without_feedforward = false;
            c.settings.feedforward = FeedForward::None;
            Some(Box::new(Experiment::with_store(c, TraceStore::None)?))
        } else {
            None
        };
        // the plant's actuators saturate at the run's effort limits
        let plant_model = match &spec.effort_limits {
            None => model.clone(),
            Some(_) => {
                let mut b = ModelBuilder::from_model(model);
                for (k, &i) in act.iter().enumerate() {
                    b.update_joint_limits(&model.joint_names_in_order()[i], |lim| lim.effort = limits[k])?;
                }
                b.build()?
            }
        };

        let z = || vec![0.0; n];
        // the plant; a looped mechanism's initial state assembled onto its constraints
        let mut plant = Plant::new(model, &act)?;
        let (mut q0, mut qd0) = (spec.q0.clone(), spec.qd0.clone());
        plant.assemble(model, &mut q0, &mut qd0).map_err(|e| Error::ExperimentSetting {
            what: "initial state",
            reason: format!("the loops do not close from q0 with the independent joints held: {e}"),
        })?;
        LimitStops::check_inside(model, spec.limits, &q0, &qd0).map_err(|e| Error::ExperimentSetting {
            what: "initial state",
            reason: format!("{e} (or simulate without limits: LimitMode::Ignore)"),
        })?;
        let mut data_rx = Data::new(model);
        planar_multibody::forward_kinematics(model, &mut data_rx, &q0)?;
        let support_y = data_rx.x_world()[1].r[1];
        Ok(Experiment {
            controller,
            plant,
            act,
            data_rx,
            q: q0,
            qd: qd0,
            qm: z(),
            qdm: z(),
            noise_q: z(),
            noise_qd: z(),
            tau: z(),
            tau_eff: z(),
            limits,
            reference: Reference::zero(na),
            rk4: Some(Box::new(Rk4::new(n))),
            qdd_final: z(),
            stage_reaction: None,
            y_tmp: vec![0.0; na],
            qa_tmp: vec![0.0; na],
            rng: spec.noise.map(|s| Rng(s.seed)),
            hold_every,
            step_index: 0,
            steps,
            next_switch: 0,
            switch_times: Vec::with_capacity(spec.schedule.len()),
            recorder,
            row_ready: false,
            final_at: None,
            comparison,
            stops: LimitStops::with_mode(model, spec.limits),
            in_contact: vec![false; n],
            contacts: Vec::with_capacity(MAX_LIMIT_CONTACTS),
            contact_count: 0,
            last_y2: 0.0,
            interrupted: false,
            fall: None,
            warnings: Vec::new(),
            warned: [false; 4],
            ground: GroundCheck::new(model, spec.geometry.as_ref(), support_y),
            peak_requested: vec![0.0; na],
            saturated: vec![0; na],
            samples: 0,
            model: plant_model,
            spec,
        })
    }

    /// The current time.
    pub fn t(&self) -> Real {
        self.step_index as Real * self.spec.dt
    }

    /// Number of steps of the whole run.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Steps done.
    pub fn steps_done(&self) -> usize {
        self.step_index
    }

    /// The current plant state `(q, qd)`.
    pub fn state(&self) -> (&[Real], &[Real]) {
        (&self.q, &self.qd)
    }

    /// The fall, if one happened.
    pub fn fall(&self) -> Option<&Fall> {
        self.fall.as_ref()
    }

    /// The controller (its plant gains are those of the last evaluation).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The plant (for a looped mechanism: its loop buffers and residual).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The fall of the controller's failure `message` at `t`.
    fn controller_fall(&self, t: Real, message: String) -> Fall {
        Fall { t, kind: FallKind::Controller { message }, gv_y2: self.controller.plant_gains().gv }
    }

    /// Measured state at a stage, the controller, saturation; `Err(message)` if the controller
    /// fails.
    fn control(&mut self, t: Real, q: &[Real], qd: &[Real]) -> Result<(), String> {
        for k in 0..q.len() {
            self.qm[k] = q[k] + self.noise_q[k];
            self.qdm[k] = qd[k] + self.noise_qd[k];
        }
        self.reference.set_commands(&self.spec.y2c, &self.spec.y3c, t).map_err(|e| e.to_string())?;
        let out = self.controller.step(t, &self.qm, &self.qdm, &self.reference).map_err(|e| e.to_string())?;
        // the controller's torques are zero at the passive joints
        self.tau.copy_from_slice(&out.tau);
        let saturate_only = Actuation { saturate: true, damping: false };
        joint_efforts(&self.model, saturate_only, t, qd, &mut self.tau, &mut self.tau_eff)
            .map_err(|e| e.to_string())
    }

    /// The accelerations at a stage into `qdd`, the controller evaluated first if `evaluate`
    /// (else its torques are held); with `reaction` the support reaction for the row recorded
    /// at this stage too.
    fn stage(
        &mut self,
        t: Real,
        q: &[Real],
        qd: &[Real],
        evaluate: bool,
        reaction: bool,
        qdd: &mut [Real],
    ) -> Result<(), String> {
        if evaluate {
            self.control(t, q, qd)?;
        }
        if reaction {
            let (a, f) = self
                .plant
                .accelerations_and_reaction(&self.model, q, qd, &self.tau_eff)
                .map_err(|e| e.to_string())?;
            qdd.copy_from_slice(a);
            self.stage_reaction = f;
        } else {
            let a = self.plant.accelerations(&self.model, q, qd, &self.tau_eff).map_err(|e| e.to_string())?;
            qdd.copy_from_slice(a);
        }
        Ok(())
    }

    fn warn(&mut self, k: usize, t: Real, message: &str) {
        if !self.warned[k] {
            self.warned[k] = true;
            self.warnings.push(Warning { t, message: message.to_string() });
        }
    }

    /// Records the row of the state `(q, qd)` at the start of a step, with its accelerations
    /// `qdd` (after stage 0, which asked for the reaction), and checks for a fall; `last`: the
    /// run's final sample.
    fn record(&mut self, t: Real, q: &[Real], qd: &[Real], qdd: &[Real], record: bool, last: bool) {
        let n = self.model.nv();
        // the plant's support reaction: the force across the support joint at the stage-0
        // accelerations, in world axes (a tree's from its forward dynamics, whose buffers then
        // hold the poses at q; a looped plant's by RNEA with the closure forces of its stage 0)
        let (reaction, poses) = match (self.stage_reaction.take(), self.plant.tree_data()) {
            (Some(f), Some(data)) => (f, data),
            _ => {
                let f =
                    self.plant.reaction(&self.model, &mut self.data_rx, q, qd, qdd).unwrap_or(Force::ZERO);
                (f, &self.data_rx)
            }
        };
        let (rx, ry) = (reaction.fx, reaction.fy);
        let friction = if ry > 0.0 { rx.abs() / ry } else { Real::INFINITY };
        // fall detection, on the poses at q
        if self.fall.is_none()
            && let Some(kind) = detect(&self.spec.falls, &self.ground, poses, ry, friction)
        {
            self.fall = Some(Fall { t, kind, gv_y2: self.controller.plant_gains().gv });
        }
        let pg = self.controller.plant_gains();
        let (lvg, ly1) = (pg.low_velocity_gain, pg.low_y1);
        if lvg {
            self.warn(
                0,
                t,
                "the velocity gain of y2 is near zero: the robot can hardly balance with this y2",
            );
        }
        if ly1 {
            self.warn(1, t, "Y1 is near zero (c_y near 0): the balance gains are very large");
        }
        let requested = &self.controller.output().tau;
        self.samples += 1;
        for (k, &i) in self.act.iter().enumerate() {
            let r = requested[i].abs();
            self.peak_requested[k] = self.peak_requested[k].max(r);
            if r > self.limits[k] {
                self.saturated[k] += 1;
            }
        }
        if !record {
            return;
        }
        let pg = self.controller.plant_gains();
        let na = self.act.len();
        let c = self.recorder.cols;
        let row = &mut self.recorder.row;
        row[c.t] = t;
        row[c.y2c] = self.reference.y2[0];
        for (k, &i) in self.act.iter().enumerate() {
            self.qa_tmp[k] = q[i];
        }
        self.controller.mapping().y_from_qa(&self.qa_tmp, &mut self.y_tmp);
        row[c.y2] = self.y_tmp[0];
        self.last_y2 = self.y_tmp[0];
        if let (Some(k), Some(o)) = (c.y2o, &self.comparison) {
            row[k] = o.last_y2;
        }
        if na >= 2 {
            row[c.y3c] = self.reference.y3[0][0];
            row[c.y3] = self.y_tmp[1];
            for k in 2..na {
                row[c.y3 + 2 * (k - 1) - 1] = self.reference.y3[k - 1][0];
                row[c.y3 + 2 * (k - 1)] = self.y_tmp[k];
            }
        } else {
            row[c.y3c] = 0.0;
            row[c.y3] = 0.0;
        }
        row[c.q..c.q + n].copy_from_slice(q);
        row[c.tc] = pg.tc.real().unwrap_or(0.0);
        row[c.y1] = pg.y1;
        row[c.y1dot] = pg.y1_dot;
        row[c.gv_y2] = pg.gv;
        for k in 0..na {
            row[c.gv + k] = pg.gv_joints[k];
            row[c.tau + k] = self.tau[self.act[k]];
        }
        row[c.rx] = rx;
        row[c.ry] = ry;
        row[c.friction] = if friction.is_finite() { friction } else { 0.0 };
        row[c.cx] = pg.com[0] - pg.support[0];
        row[c.l] = pg.l;
        // a trace never holds a non-finite number: the run ends there instead
        // the test without the index first, the index only for the fall
        if !planar_multibody::check::all_finite(row)
            && let Some(k) = row.iter().position(|x| !x.is_finite())
        {
            if self.fall.is_none() {
                let quantity = self.recorder.trace.names[k].clone();
                self.fall = Some(Fall { t, kind: FallKind::NonFinite { quantity }, gv_y2: pg.gv });
            }
            return;
        }
        self.row_ready = true;
        self.recorder.commit(last, na, self.switch_times.len());
    }

    /// The limit stops at the end of a step. A joint that touches a limit after a step in which
    /// it touched none begins a contact; one with no event this step has left its limits.
    fn stop_at_limits(&mut self) -> Result<()> {
        let t = self.t();
        let model = &self.model;
        let events = self.plant.stop_at_limits(model, &mut self.stops, t, &mut self.q, &mut self.qd)?;
        for e in events {
            if self.in_contact[e.joint] {
                continue;
            }
            self.in_contact[e.joint] = true;
            self.contact_count += 1;
            if self.contacts.len() < MAX_LIMIT_CONTACTS {
                let lim = &model.limits()[e.joint + 1];
                let value = match e.kind {
                    LimitKind::Lower => lim.lower,
                    LimitKind::Upper => lim.upper,
                    LimitKind::Velocity => lim.velocity.copysign(e.value),
                };
                self.contacts.push((e.joint, t, e.kind, value));
            }
        }
        for (j, c) in self.in_contact.iter_mut().enumerate() {
            if *c && !events.iter().any(|e| e.joint == j) {
                *c = false;
            }
        }
        Ok(())
    }

    /// One integration step. Returns false when the run is over (its end or a fall).
    pub fn step(&mut self) -> bool {
        self.row_ready = false;
        if self.interrupted || self.step_index >= self.steps || (self.fall.is_some() && self.spec.falls.stop)
        {
            return false;
        }
        // the comparison first: its row at this time is then the one it hands over
        if let Some(c) = &mut self.comparison {
            c.step();
        }
        let h = self.spec.dt;
        let t = self.t();
        // 1. G switches
        while self.next_switch < self.spec.schedule.len()
            && self.spec.schedule[self.next_switch].t <= t + 1e-9 * h
        {
            let sw = &self.spec.schedule[self.next_switch];
            if let Err(e) = self.controller.set_mapping(&sw.g) {
                self.fall = Some(self.controller_fall(t, e.to_string()));
                return false;
            }
            self.switch_times.push(sw.t);
            self.next_switch += 1;
        }
        // 2. noise for this step
        if let (Some(rng), Some(noise)) = (&mut self.rng, &self.spec.noise) {
            for k in 0..self.q.len() {
                self.noise_q[k] = noise.q_std * rng.normal();
                self.noise_qd[k] = noise.qd_std * rng.normal();
            }
        }
        // 3-4. RK4, the row recorded at stage 0; the state and the integrator are lent out
        // while the stages use the rest of the run
        let continuous = self.hold_every == 0;
        let eval0 = continuous || self.step_index.is_multiple_of(self.hold_every);
        let record_row = self.step_index.is_multiple_of(self.spec.record_every.max(1));
        let Some(mut rk4) = self.rk4.take() else {
            unreachable!("the integrator is lent out only within a step")
        };
        let (mut q, mut qd) = (std::mem::take(&mut self.q), std::mem::take(&mut self.qd));
        let r = rk4.step(t, h, &mut q, &mut qd, |s, ts, qs, qds, qdd| {
            let evaluate = if s == 0 { eval0 } else { continuous };
            self.stage(ts, qs, qds, evaluate, s == 0, qdd)
                .map_err(|message| StageFailure { t: Some(ts), message })?;
            if s == 0 {
                self.record(t, qs, qds, qdd, record_row, false);
            }
            Ok::<(), StageFailure>(())
        });
        self.rk4 = Some(rk4);
        self.q = q;
        self.qd = qd;
        if let Err(f) = r {
            self.fall = Some(self.controller_fall(f.t.unwrap_or(t), f.message));
            return false;
        }
        self.step_index += 1;
        if self.q.iter().chain(&self.qd).any(|x| !x.is_finite()) {
            self.fall =
                Some(Fall { t: self.t(), kind: FallKind::Diverged, gv_y2: self.controller.plant_gains().gv });
            return false;
        }
        // 5. a looped plant back onto its constraints, then the joints' limit stops
        if let Err(e) = self.plant.correct(&self.model, &mut self.q, &mut self.qd) {
            self.fall = Some(self.controller_fall(self.t(), format!("plant: {e}")));
            return false;
        }
        if let Err(e) = self.stop_at_limits() {
            self.fall = Some(self.controller_fall(self.t(), format!("joint limits: {e}")));
            return false;
        }
        !(self.fall.is_some() && self.spec.falls.stop) && self.step_index < self.steps
    }

    /// Runs to the end (or the fall, or an [`Experiment::interrupt`]).
    pub fn run(&mut self) {
        while self.step() {}
    }

    /// Stops the run early: [`Experiment::step`] returns false from now on, and the summary
    /// says the run was interrupted. The comparison run stops there too.
    pub fn interrupt(&mut self) {
        self.interrupted = true;
    }

    /// The column names of the trace (the order of [`Experiment::last_row`]).
    pub fn names(&self) -> &[String] {
        &self.recorder.trace.names
    }

    /// The row recorded by the last [`Experiment::step`] or [`Experiment::record_final`], if it
    /// recorded one (every `record_every` steps, and the final sample). The step that returns
    /// false (the run's last) may have recorded one too: read it before leaving the loop.
    pub fn last_row(&self) -> Option<&[Real]> {
        self.row_ready.then_some(self.recorder.row.as_slice())
    }

    /// Records the final sample (the state where the run stopped, with the controller evaluated
    /// there), unless the robot fell; again only after further steps. [`Experiment::finish`]
    /// calls it.
    pub fn record_final(&mut self) {
        self.row_ready = false;
        if self.final_at == Some(self.step_index) {
            return;
        }
        self.final_at = Some(self.step_index);
        if let Some(c) = &mut self.comparison
            && c.step_index == self.step_index
        {
            c.record_final();
        }
        if self.fall.is_none() || !self.spec.falls.stop {
            let t = self.t();
            let every = self.spec.record_every.max(1);
            let (q, qd, mut qdd) = (
                std::mem::take(&mut self.q),
                std::mem::take(&mut self.qd),
                std::mem::take(&mut self.qdd_final),
            );
            if self.stage(t, &q, &qd, true, true, &mut qdd).is_ok() && self.step_index.is_multiple_of(every) {
                self.record(t, &q, &qd, &qdd, true, true);
            }
            self.q = q;
            self.qd = qd;
            self.qdd_final = qdd;
        }
    }

    /// Records the final sample and computes the summary. A comparison run without feed-forward
    /// that the main run's fall cut short is run to its own end first (for its fall), unless the
    /// run was interrupted.
    pub fn finish(mut self) -> Record {
        self.record_final();
        let comparison_fall = self.comparison.take().and_then(|mut c| {
            if !self.interrupted {
                c.run();
                c.record_final();
            }
            c.fall
        });
        let samples = self.samples.max(1) as Real;
        let stats = &self.recorder.stats;
        let mut summary = stats.summary(&self.switch_times, &self.limits, self.spec.falls.friction);
        summary.fallen = self.fall.is_some();
        summary.fall = self.fall.clone();
        summary.comparison_fall = comparison_fall;
        summary.warnings = std::mem::take(&mut self.warnings);
        summary.peak_requested_torque = self.peak_requested.clone();
        summary.loop_residual = self.plant.max_residual();
        summary.saturated_fraction = self.saturated.iter().map(|&k| k as Real / samples).collect();
        summary.interrupted = self.interrupted;
        let joints = self.spec.model.joint_names_in_order();
        summary.limit_events = self
            .contacts
            .iter()
            .map(|&(j, t, kind, value)| LimitContact { joint: joints[j].clone(), t, kind, value })
            .collect();
        summary.limit_contacts = self.contact_count;
        summary.actuated_joints = self.act.iter().map(|&i| joints[i].clone()).collect();
        Record { trace: self.recorder.trace, summary, switch_times: self.switch_times }
    }
}

/// Runs a whole experiment.
pub fn run(spec: ExperimentSpec) -> Result<Record> {
    let mut e = Experiment::new(spec)?;
    e.run();
    Ok(e.finish())
}
