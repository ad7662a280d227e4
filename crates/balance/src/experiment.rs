//! Closed-loop balance experiments: the real robot under forward dynamics with the balance
//! controller and the y3 controller in the loop (the paper's section 5).
//!
//! The plant is the user's model without the fictitious joint 0 (the support joint is a passive
//! revolute joint on the base); its accelerations come from the articulated-body algorithm
//! (RBDA table 7.1), or for a mechanism with loop joints from the projected constrained
//! dynamics of RBDA chapter 8 with the state projected back onto the constraints after every
//! step ([`crate::plant`]). The controller ([`Controller`], eqs. 26, 30-32, 41-43) sees a *measured*
//! state, optionally with seeded Gaussian noise, and may be built on a model whose masses and
//! lengths differ from the plant's (model error). Per step of length `h`:
//!
//! 1. apply the G switches that are due (`Controller::set_mapping`; commands after a switch are
//!    in the new coordinates `y = G^-1 q_a`);
//! 2. draw the sensor noise of this step (held over its RK4 stages);
//! 3. classical RK4 on `(q, qd)`; at every stage (continuous control) or at the samples of a
//!    fixed control rate (zero-order hold) the controller maps the measured state and the
//!    commands `y2c(t)`, `y3c(t)` to joint torques, which are clamped to the effort limits;
//!    `qdd = ABA(q, qd, tau)` (loops: [`Plant::accelerations`]); after the step a looped
//!    plant's state is projected back onto the constraints ([`Plant::correct`]), and the
//!    joints' limits act as stops ([`Plant::stop_at_limits`]: the inelastic stops and speed
//!    caps of the multibody simulators; a contact's start is recorded);
//! 4. at the step's first stage record the trace row: commands, `y = G^-1 q_a`, joint angles,
//!    Tc, Y1, the velocity gains, the torques applied, and the plant's true support reaction
//!    (the force across the support joint, one RNEA pass at the stage-0 accelerations);
//! 5. fall detection on that row: a link shape below the support's height (another link
//!    touches the ground: parry's contact query of every shape but the stance link's against
//!    the ground half-space; the shapes are the URDF's collision shapes, or the model's skeleton
//!    of segments between joints, frames and centres of mass), the vertical reaction below zero
//!    (the foot lifts), the needed friction `|f_x| / f_y` beyond the coefficient (the foot
//!    slips), a controller error (D or Y1 near zero), or a non-finite state. The run stops at a
//!    fall.
//!
//! The comparison run without feed-forward (column `y2o`) steps in lockstep with the main run,
//! one step of it before each step of the main run, so that both rows of a sample are at hand
//! together. The summary is accumulated row by row as the rows are recorded, so it never needs
//! the whole trace: how much of the trace a run keeps in memory is the caller's choice
//! ([`TraceStore`]: every row, a bounded and evenly thinned set of rows for plots, or none), and
//! [`Experiment::last_row`] hands out each row as it is recorded (the CLI streams them to disk).
//!
//! Cost per step: 4 controller calls (continuous; O(n) each) or `h * rate` of them, 4 ABA passes
//! (O(n)) and one RNEA (O(n)), twice with the comparison. After [`Experiment::new`] nothing is
//! allocated per step: the stored trace columns are reserved up front (for the whole run with
//! [`TraceStore::Full`], for the bound with [`TraceStore::Decimated`]) and the reference buffers
//! are reused (a G switch and the first occurrence of a warning are the only exceptions, both rare
//! events).

use crate::commands::Command;
use crate::controller::{Controller, FeedForward, Reference, Settings};
use crate::error::{Error, Result};
use crate::mapping::Mapping;
use crate::plant::Plant;
use crate::system::BalanceSystem;
use nalgebra::DMatrix;
use planar_multibody::geometry::{self, Ground, RobotGeometry};
use planar_multibody::{Data, Force, Inertia, LimitKind, LimitMode, LimitStops, Model, ModelBuilder, Real};

/// When the controller runs.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum ControlMode {
    /// Evaluated at every integrator stage (a continuous-time controller).
    #[default]
    Continuous,
    /// Evaluated at a fixed rate (Hz) and held in between; the period must be a whole number of
    /// integration steps.
    ZeroOrderHold {
        /// Control rate (Hz).
        rate: Real,
    },
}

/// How much of the recorded trace a run keeps in memory (the summary always sees every row).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TraceStore {
    /// Every recorded row: memory grows with the run (rows x columns x 8 bytes), reserved up
    /// front.
    #[default]
    Full,
    /// At most `max_rows` rows (at least 2), evenly spaced over the run: when the store is full,
    /// every other row is dropped and the spacing doubles. The last row of the run is always
    /// kept. For plots and animations of runs of any length.
    Decimated {
        /// The largest number of rows kept.
        max_rows: usize,
    },
    /// No rows: the caller takes each one from [`Experiment::last_row`] as it is recorded.
    None,
}

/// Seeded Gaussian noise on the measured joint positions and velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorNoise {
    /// Seed of the generator (runs with the same seed are identical).
    pub seed: u64,
    /// Standard deviation of the position noise (rad or m).
    pub q_std: Real,
    /// Standard deviation of the velocity noise (rad/s or m/s).
    pub qd_std: Real,
}

/// A controller model that differs from the plant: body masses scaled per body, all lengths
/// scaled by one factor.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    /// Mass factor per moving body (length 1: the same for all; else one per joint).
    pub mass_scale: Vec<Real>,
    /// Length factor for every joint placement, centre of mass and frame.
    pub length_scale: Real,
}

/// The criteria of a fall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallCriteria {
    /// Friction coefficient at the support (None: slipping is not checked).
    pub friction: Option<Real>,
    /// Check that no body point goes below the support's height.
    pub ground_contact: bool,
    /// A point counts as touching when it is this far below the support (m).
    pub ground_tolerance: Real,
    /// Stop the simulation at the first fall.
    pub stop: bool,
}

impl Default for FallCriteria {
    fn default() -> Self {
        FallCriteria { friction: None, ground_contact: true, ground_tolerance: 1e-6, stop: true }
    }
}

/// A redefinition of y2 and y3 at a given time (the paper switches at 13.5 s).
#[derive(Clone, Debug, PartialEq)]
pub struct MappingSwitch {
    /// When (s).
    pub t: Real,
    /// The new G (n_a x n_a).
    pub g: DMatrix<Real>,
}

/// Everything that defines one closed-loop run.
#[derive(Clone, Debug)]
pub struct ExperimentSpec {
    /// The plant (the robot, support joint first).
    pub model: Model,
    /// Name of the passive support joint.
    pub support: String,
    /// The mapping G at t = 0.
    pub g: DMatrix<Real>,
    /// Later redefinitions of G, in time order.
    pub schedule: Vec<MappingSwitch>,
    /// Command for y2.
    pub y2c: Command,
    /// Commands for y3 (n_a - 1 of them).
    pub y3c: Vec<Command>,
    /// Controller settings (poles, feed-forward, dY1/dt, y3 poles, filter).
    pub settings: Settings,
    /// Integration step (s).
    pub dt: Real,
    /// Duration (s).
    pub duration: Real,
    /// Control timing.
    pub control: ControlMode,
    /// Effort limits per actuated joint (None: the model's limits, infinite by default).
    pub effort_limits: Option<Vec<Real>>,
    /// Sensor noise.
    pub noise: Option<SensorNoise>,
    /// Controller model error.
    pub model_error: Option<ModelError>,
    /// Fall criteria.
    pub falls: FallCriteria,
    /// Initial joint positions (support first).
    pub q0: Vec<Real>,
    /// Initial joint velocities.
    pub qd0: Vec<Real>,
    /// Record every k-th step.
    pub record_every: usize,
    /// Also run the comparison without feed-forward (`Lc = Lc dot = Lc ddot = 0`) and record
    /// its y2 as the `y2o` column.
    pub compare_without_feedforward: bool,
    /// The link shapes for the ground-contact check (a URDF's collision shapes, say); `None`:
    /// the model's [`skeleton`](planar_multibody::geometry::skeleton) (joints, frames and
    /// centres of mass joined by segments). Bodies without a shape get their skeleton too.
    pub geometry: Option<RobotGeometry>,
    /// For a model with loop joints or couplings: the independent actuated joints (as many as
    /// the mechanism's degrees of freedom minus the support's; the controller's `q_a`, in model
    /// order whatever the order here, so G's rows follow the model order). Empty for a tree.
    /// `q0` is then a guess that the runner assembles with these joints held, and `qd0` is
    /// made consistent from their rates.
    pub independent: Vec<String>,
    /// Which joint limits the plant enforces (the multibody simulators' inelastic stops and
    /// speed caps, [`LimitStops`]); every contact is reported in [`Summary::limit_events`].
    /// [`LimitMode::Ignore`] simulates the robot as if it had no limits.
    pub limits: LimitMode,
}

impl ExperimentSpec {
    /// The paper's section 5 (our reconstruction of its schedule): the triple pendulum,
    /// p = 7 rad/s, y3 poles at 14 rad/s, feed-forward eqs. 41, 32 and `Lc ddot = y2c jerk / Y1`,
    /// `y2 = q2`, `y3 = q3` until 13.5 s, then G's first column `(1, -1)`; 18 s at 1 kHz, RK4,
    /// continuous control.
    pub fn paper_section5() -> Self {
        let model = planar_multibody::models::triple_pendulum();
        ExperimentSpec {
            support: model.joint_names_in_order()[0].clone(),
            g: DMatrix::identity(2, 2),
            schedule: vec![MappingSwitch {
                t: 13.5,
                g: DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0, 1.0]),
            }],
            y2c: Command::paper_y2(),
            y3c: vec![Command::paper_y3()],
            settings: Settings::default(),
            dt: 1e-3,
            duration: 18.0,
            control: ControlMode::Continuous,
            effort_limits: None,
            noise: None,
            model_error: None,
            falls: FallCriteria::default(),
            q0: vec![0.0; 3],
            qd0: vec![0.0; 3],
            record_every: 1,
            compare_without_feedforward: true,
            geometry: None,
            independent: Vec::new(),
            limits: LimitMode::Enforce,
            model,
        }
    }
}

/// Why the robot fell (or the run stopped).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum FallKind {
    /// The vertical support reaction went below zero: the foot lifts.
    LiftOff {
        /// The vertical reaction (N).
        reaction_y: Real,
    },
    /// The needed friction coefficient exceeded the available one: the foot slips.
    Slip {
        /// `|f_x| / f_y`.
        needed: Real,
        /// The coefficient available.
        available: Real,
    },
    /// A body point other than the support went below the support's height.
    GroundContact {
        /// The link (body name, or the URDF link of the shape).
        body: String,
        /// The lowest point's height relative to the support (m; negative: below it).
        height: Real,
    },
    /// The controller failed (D or Y1 near zero: no balancing is possible there).
    Controller {
        /// Its message.
        message: String,
    },
    /// The state stopped being finite.
    Diverged,
    /// A recorded quantity stopped being finite (the row is not recorded).
    NonFinite {
        /// The trace column.
        quantity: String,
    },
}

impl std::fmt::Display for FallKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FallKind::LiftOff { reaction_y } => {
                write!(f, "the foot lifts off (vertical reaction {reaction_y:.4} N)")
            }
            FallKind::Slip { needed, available } => {
                write!(f, "the foot slips (friction needed {needed:.4} > available {available})")
            }
            FallKind::GroundContact { body, height } => {
                write!(f, "body `{body}` touches the ground ({height:.4} m below the support)")
            }
            FallKind::Controller { message } => write!(f, "controller failure: {message}"),
            FallKind::Diverged => write!(f, "the simulation diverged"),
            FallKind::NonFinite { quantity } => {
                write!(f, "the simulation diverged: `{quantity}` is not finite")
            }
        }
    }
}

/// A fall with its time.
#[derive(Clone, Debug, PartialEq)]
pub struct Fall {
    /// Time (s).
    pub t: Real,
    /// What happened.
    pub kind: FallKind,
    /// The velocity gain of y2 at the last controller evaluation before the fall (m/rad): a
    /// value near zero says why (eq. 23).
    pub gv_y2: Real,
}

/// A warning raised during the run (first occurrence of each kind).
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    /// Time of the first occurrence (s).
    pub t: Real,
    /// The message.
    pub message: String,
}

/// The start of a contact of a joint with one of its limits (a joint that rests on a stop
/// for many steps makes one contact).
#[derive(Clone, Debug, PartialEq)]
pub struct LimitContact {
    /// The joint.
    pub joint: String,
    /// When the contact began (the end of the step that reached the limit, s).
    pub t: Real,
    /// Which limit.
    pub kind: LimitKind,
    /// The limit's value there: the position limit (rad or m), or the speed limit with the sign
    /// of the motion.
    pub value: Real,
}

/// The most limit contacts a summary lists one by one (all are counted).
pub const MAX_LIMIT_CONTACTS: usize = 1000;

/// The recorded columns of a run. Column names: `t`, `y2c`, `y2`, `y2o` (with the comparison),
/// `y3c`, `y3` (the first y3; further ones `y3c_2`, `y3_2`, ...; zero when there is no y3),
/// one column per joint angle named after the joint, `Tc`, `Y1`, `Y1dot`, `Gv_y2`,
/// `Gv_<joint>` and `tau_<joint>` per actuated joint, `reaction_x`, `reaction_y`, `friction`
/// (needed coefficient), `c_x` (centre of mass relative to the support), `L`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Column names.
    pub names: Vec<String>,
    /// Column data, one vector per name.
    pub columns: Vec<Vec<Real>>,
}

impl Trace {
    /// The column of that name.
    pub fn column(&self, name: &str) -> Option<&[Real]> {
        self.names.iter().position(|n| n == name).map(|k| self.columns[k].as_slice())
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, |c| c.len())
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Statistics of one interval between G switches.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentSummary {
    /// Start (s).
    pub t_start: Real,
    /// End (s).
    pub t_end: Real,
    /// Smallest Y1.
    pub y1_min: Real,
    /// Largest Y1.
    pub y1_max: Real,
    /// Y1 at the interval's first sample.
    pub y1_start: Real,
    /// Largest `|y2 - y2c|`.
    pub max_tracking_error: Real,
    /// Largest `|y2o - y2c|` (the run without feed-forward), when it was run.
    pub max_tracking_error_without_feedforward: Option<Real>,
    /// Smallest `|Gv_y2|`.
    pub gv_min_abs: Real,
}

/// The numbers of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// The actuated joints, in the order of the per-joint vectors below.
    pub actuated_joints: Vec<String>,
    /// Smallest real Tc (s).
    pub tc_min: Real,
    /// Largest real Tc (s).
    pub tc_max: Real,
    /// Whether the robot fell.
    pub fallen: bool,
    /// The fall, if any.
    pub fall: Option<Fall>,
    /// The fall of the comparison run without feed-forward, if any.
    pub comparison_fall: Option<Fall>,
    /// Largest torque magnitude over the actuated joints (N m).
    pub peak_torque: Real,
    /// Largest applied torque magnitude per actuated joint (after the effort limits).
    pub peak_torque_joint: Vec<Real>,
    /// Largest torque magnitude the controller asked for per actuated joint (before the limits).
    pub peak_requested_torque: Vec<Real>,
    /// Fraction of the recorded samples at which each actuated joint was saturated.
    pub saturated_fraction: Vec<Real>,
    /// Effort limit per actuated joint (infinite when none).
    pub effort_limit: Vec<Real>,
    /// `1 - peak / limit` per actuated joint (1 with no limit).
    pub torque_margin: Vec<Real>,
    /// Largest needed friction coefficient `|f_x| / f_y`.
    pub peak_friction: Real,
    /// Smallest vertical support reaction (N).
    pub min_reaction_y: Real,
    /// Friction margin `mu - peak_friction` when a coefficient was given.
    pub friction_margin: Option<Real>,
    /// Smallest `|Gv_y2|` over the run.
    pub gv_min_abs: Real,
    /// `c_x` at the last sample (m).
    pub final_cx: Real,
    /// Statistics per interval between G switches.
    pub segments: Vec<SegmentSummary>,
    /// Warnings (first occurrence of each kind).
    pub warnings: Vec<Warning>,
    /// Simulated duration (s).
    pub duration: Real,
    /// Largest loop-closure residual `max |phi(q)|` after the plant's projections (0 for a
    /// tree).
    pub loop_residual: Real,
    /// The first [`MAX_LIMIT_CONTACTS`] contacts of the joints with their limits, in time order.
    pub limit_events: Vec<LimitContact>,
    /// How many contacts with the limits there were in all.
    pub limit_contacts: usize,
    /// Number of recorded rows (samples) of the run, whether or not the trace kept them.
    pub rows: usize,
    /// Whether the run was stopped early by [`Experiment::interrupt`] (the numbers cover the
    /// part that ran).
    pub interrupted: bool,
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct Record {
    /// The trace.
    pub trace: Trace,
    /// Its numbers.
    pub summary: Summary,
    /// Times of the G switches applied.
    pub switch_times: Vec<Real>,
}

/// A small seeded generator (SplitMix64) with Box-Muller normals, so that noisy runs are
/// reproducible without a dependency.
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

/// Sets the angle of the support joint (q index `support`) so that the centre of mass stands
/// straight above the support point, the other joints as given: a balanced start at rest
/// (`L = 0` and `c_x` over the support). The support joint turns the whole robot about the
/// support point, so the angle is `atan2(d_x, d_y)` away from the given one, with `d` the centre
/// of mass relative to the support; returns the change. Fails when the robot's centre of mass
/// is at the support point or the joint is not a revolute on the base.
pub fn balance_support_angle(model: &Model, support: usize, q: &mut [Real]) -> Result<Real> {
    let invalid = |reason: String| Error::ExperimentSetting { what: "balanced start", reason };
    if q.len() != model.nv() || support >= model.nv() {
        return Err(invalid(format!("q needs {} entries", model.nv())));
    }
    let body = support + 1;
    if model.parents()[body] != 0 || !model.joint_types()[body].is_revolute() {
        return Err(invalid(format!(
            "the support joint `{}` must be a revolute joint on the base",
            model.joint_names()[body]
        )));
    }
    let mut data = Data::new(model);
    let offset = |q: &[Real], data: &mut Data| -> Result<[Real; 2]> {
        let c = planar_multibody::center_of_mass(model, data, q)?;
        let p = data.x_world()[body].inv_apply_point([0.0, 0.0]);
        Ok([c[0] - p[0], c[1] - p[1]])
    };
    let d = offset(q, &mut data)?;
    let r = d[0].hypot(d[1]);
    if !(r > 1e-9) {
        return Err(invalid("the centre of mass is at the support point".into()));
    }
    let delta = d[0].atan2(d[1]);
    let q_old = q[support];
    // the joint's positive sense may be either way round: take the one that brings c_x over
    for sign in [1.0, -1.0] {
        q[support] = q_old + sign * delta;
        let e = offset(q, &mut data)?;
        if e[0].abs() <= 1e-9 * r && e[1] > 0.0 {
            return Ok(sign * delta);
        }
    }
    q[support] = q_old;
    Err(invalid("could not bring the centre of mass over the support".into()))
}

/// The controller's model under a model error: masses scaled per body, lengths by one factor.
pub fn perturbed_model(model: &Model, error: &ModelError) -> Result<Model> {
    let n = model.nv();
    let ms = &error.mass_scale;
    if !(ms.len() == 1 || ms.len() == n) {
        return Err(Error::ExperimentSetting {
            what: "model_error.mass_scale",
            reason: format!("expected 1 or {n} factors, got {}", ms.len()),
        });
    }
    let ls = error.length_scale;
    if !(ls.is_finite() && ls > 0.0) || ms.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(Error::ExperimentSetting {
            what: "model_error",
            reason: "scale factors must be positive and finite".into(),
        });
    }
    let mut b = ModelBuilder::from_model(model);
    for i in 1..model.nb() {
        let s = if ms.len() == 1 { ms[0] } else { ms[i - 1] };
        let inertia = model.inertia(i);
        let scaled =
            Inertia { m: inertia.m * s, h: [inertia.h[0] * s, inertia.h[1] * s], i_o: inertia.i_o * s };
        b.set_inertia(&model.body_names()[i], scaled)?;
    }
    b.scale_lengths(ls)?;
    Ok(b.build()?)
}

/// Indices of the fixed trace columns.
#[derive(Clone, Copy, Debug)]
struct Cols {
    t: usize,
    y2c: usize,
    y2: usize,
    y2o: Option<usize>,
    y3c: usize,
    y3: usize,
    q: usize,
    tc: usize,
    y1: usize,
    y1dot: usize,
    gv_y2: usize,
    gv: usize,
    tau: usize,
    rx: usize,
    ry: usize,
    friction: usize,
    cx: usize,
    l: usize,
}

/// The summary's numbers, accumulated row by row (so a run of any length needs none of its
/// trace for them).
#[derive(Clone, Debug)]
struct Stats {
    rows: usize,
    tc_min: Real,
    tc_max: Real,
    peak_tau: Vec<Real>,
    peak_friction: Real,
    min_reaction_y: Real,
    gv_min_abs: Real,
    last_t: Real,
    final_cx: Real,
    /// Per interval between G switches: the number of switches applied before it, and its
    /// numbers (`t_end` is filled in at the end).
    segments: Vec<(usize, SegmentSummary)>,
}

impl Stats {
    fn new(na: usize, switches: usize) -> Self {
        Stats {
            rows: 0,
            tc_min: Real::INFINITY,
            tc_max: 0.0,
            peak_tau: vec![0.0; na],
            peak_friction: 0.0,
            min_reaction_y: Real::INFINITY,
            gv_min_abs: Real::INFINITY,
            last_t: 0.0,
            final_cx: 0.0,
            segments: Vec::with_capacity(switches + 1),
        }
    }

    /// Takes in one recorded row; `switched` is the number of G switches applied so far.
    fn add(&mut self, row: &[Real], c: &Cols, na: usize, switched: usize) {
        self.rows += 1;
        let t = row[c.t];
        let tc = row[c.tc];
        if tc > 0.0 {
            self.tc_min = self.tc_min.min(tc);
            self.tc_max = self.tc_max.max(tc);
        }
        for k in 0..na {
            self.peak_tau[k] = self.peak_tau[k].max(row[c.tau + k].abs());
        }
        self.peak_friction = self.peak_friction.max(row[c.friction]);
        self.min_reaction_y = self.min_reaction_y.min(row[c.ry]);
        let gv = row[c.gv_y2].abs();
        self.gv_min_abs = self.gv_min_abs.min(gv);
        self.last_t = t;
        self.final_cx = row[c.cx];
        let (y1, err) = (row[c.y1], (row[c.y2] - row[c.y2c]).abs());
        let err_o = c.y2o.map(|k| (row[k] - row[c.y2c]).abs());
        match self.segments.last_mut() {
            Some((s, g)) if *s == switched => {
                g.y1_min = g.y1_min.min(y1);
                g.y1_max = g.y1_max.max(y1);
                g.max_tracking_error = g.max_tracking_error.max(err);
                if let (Some(m), Some(e)) = (&mut g.max_tracking_error_without_feedforward, err_o) {
                    *m = m.max(e);
                }
                g.gv_min_abs = g.gv_min_abs.min(gv);
            }
            _ => self.segments.push((
                switched,
                SegmentSummary {
                    t_start: t,
                    t_end: t,
                    y1_min: y1,
                    y1_max: y1,
                    y1_start: y1,
                    max_tracking_error: err,
                    max_tracking_error_without_feedforward: err_o,
                    gv_min_abs: gv,
                },
            )),
        }
    }

    /// The summary of the rows taken in, with the run's other numbers.
    fn summary(&self, switch_times: &[Real], limits: &[Real], friction: Option<Real>) -> Summary {
        let finite_or_zero = |x: Real| if x.is_finite() { x } else { 0.0 };
        let segments = self
            .segments
            .iter()
            .map(|(s, g)| {
                // an interval ends at the next switch, or with the run
                let end = switch_times.get(*s).copied().filter(|e| *e <= self.last_t).unwrap_or(self.last_t);
                SegmentSummary { t_end: end, ..g.clone() }
            })
            .collect();
        let peak_torque = self.peak_tau.iter().fold(0.0, |a: Real, x| a.max(*x));
        Summary {
            actuated_joints: Vec::new(),
            tc_min: finite_or_zero(self.tc_min),
            tc_max: self.tc_max,
            fallen: false,
            fall: None,
            comparison_fall: None,
            peak_torque,
            peak_torque_joint: self.peak_tau.clone(),
            peak_requested_torque: Vec::new(),
            saturated_fraction: Vec::new(),
            effort_limit: limits.to_vec(),
            torque_margin: self
                .peak_tau
                .iter()
                .zip(limits)
                .map(|(p, l)| if l.is_finite() { 1.0 - p / l } else { 1.0 })
                .collect(),
            peak_friction: self.peak_friction,
            min_reaction_y: finite_or_zero(self.min_reaction_y),
            friction_margin: friction.map(|mu| mu - self.peak_friction),
            gv_min_abs: finite_or_zero(self.gv_min_abs),
            final_cx: self.final_cx,
            segments,
            warnings: Vec::new(),
            duration: self.last_t,
            loop_residual: 0.0,
            limit_events: Vec::new(),
            limit_contacts: 0,
            rows: self.rows,
            interrupted: false,
        }
    }
}

/// A closed-loop run in progress: [`Experiment::new`], then [`Experiment::step`] until it returns
/// false (or [`Experiment::run`]), then [`Experiment::finish`].
pub struct Experiment {
    spec: ExperimentSpec,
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
    limits: Vec<Real>,
    reference: Reference,
    k_q: [Vec<Real>; 4],
    k_qd: [Vec<Real>; 4],
    q_s: Vec<Real>,
    qd_s: Vec<Real>,
    y_tmp: Vec<Real>,
    qa_tmp: Vec<Real>,
    rng: Option<Rng>,
    hold_every: usize,
    step_index: usize,
    steps: usize,
    next_switch: usize,
    switch_times: Vec<Real>,
    trace: Trace,
    store: TraceStore,
    /// Of the recorded rows, every `stride`-th is stored ([`TraceStore::Decimated`]).
    stride: usize,
    /// The row being recorded, and whether the last step (or [`Experiment::record_final`])
    /// recorded one.
    row: Vec<Real>,
    row_ready: bool,
    /// The step index at which the final sample was recorded.
    final_at: Option<usize>,
    stats: Stats,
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
    cols: Cols,
    fall: Option<Fall>,
    warnings: Vec<Warning>,
    warned: [bool; 4],
    support_y: Real,
    contact_shapes: RobotGeometry,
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
        let controller = Controller::new(system, settings)?;
        let steps = (spec.duration / spec.dt - 1e-9).ceil().max(0.0) as usize;
        let every = spec.record_every.max(1);
        let rows = match store {
            TraceStore::Full => steps / every + 2,
            TraceStore::Decimated { max_rows } => {
                if max_rows < 2 {
                    return invalid("trace store", format!("keep at least 2 rows, not {max_rows}"));
                }
                max_rows + 1
            }
            TraceStore::None => 0,
        };
        let comparison = if spec.compare_without_feedforward {
            let mut c = spec.clone();
            c.compare_without_feedforward = false;
            c.settings.feedforward = FeedForward::None;
            Some(Box::new(Experiment::with_store(c, TraceStore::None)?))
        } else {
            None
        };

        let mut names: Vec<String> = Vec::new();
        fn add(names: &mut Vec<String>, s: &str) -> usize {
            names.push(s.to_string());
            names.len() - 1
        }
        let t = add(&mut names, "t");
        let y2c = add(&mut names, "y2c");
        let y2 = add(&mut names, "y2");
        let y2o = comparison.is_some().then(|| add(&mut names, "y2o"));
        let y3c = add(&mut names, "y3c");
        let y3 = add(&mut names, "y3");
        for k in 2..na {
            names.push(format!("y3c_{k}"));
            names.push(format!("y3_{k}"));
        }
        let joints = model.joint_names_in_order();
        let q = names.len();
        for j in joints {
            names.push(j.clone());
        }
        let tc = add(&mut names, "Tc");
        let y1 = add(&mut names, "Y1");
        let y1dot = add(&mut names, "Y1dot");
        let gv_y2 = add(&mut names, "Gv_y2");
        let gv = names.len();
        for &i in &act {
            names.push(format!("Gv_{}", joints[i]));
        }
        let tau = names.len();
        for &i in &act {
            names.push(format!("tau_{}", joints[i]));
        }
        let rx = add(&mut names, "reaction_x");
        let ry = add(&mut names, "reaction_y");
        let friction = add(&mut names, "friction");
        let cx = add(&mut names, "c_x");
        let l = add(&mut names, "L");
        let cols =
            Cols { t, y2c, y2, y2o, y3c, y3, q, tc, y1, y1dot, gv_y2, gv, tau, rx, ry, friction, cx, l };
        let mut columns: Vec<Vec<Real>> = Vec::with_capacity(names.len());
        for _ in &names {
            let mut c = Vec::new();
            // a whole run's rows may not fit in memory: say so instead of aborting
            c.try_reserve_exact(rows).map_err(|_| Error::ExperimentSetting {
                what: "trace",
                reason: format!(
                    "keeping all {rows} rows of {} columns in memory needs {:.1} GB; record fewer rows (record_every) or keep a decimated trace",
                    names.len(),
                    (rows * names.len() * 8) as Real / 1e9
                ),
            })?;
            columns.push(c);
        }
        let row = vec![0.0; names.len()];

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
            limits,
            reference: Reference::zero(na),
            k_q: [z(), z(), z(), z()],
            k_qd: [z(), z(), z(), z()],
            q_s: z(),
            qd_s: z(),
            y_tmp: vec![0.0; na],
            qa_tmp: vec![0.0; na],
            rng: spec.noise.map(|s| Rng(s.seed)),
            hold_every,
            step_index: 0,
            steps,
            next_switch: 0,
            switch_times: Vec::with_capacity(spec.schedule.len()),
            trace: Trace { names, columns },
            store,
            stride: 1,
            row,
            row_ready: false,
            final_at: None,
            stats: Stats::new(na, spec.schedule.len()),
            comparison,
            stops: LimitStops::with_mode(model, spec.limits),
            in_contact: vec![false; n],
            contacts: Vec::with_capacity(MAX_LIMIT_CONTACTS),
            contact_count: 0,
            last_y2: 0.0,
            interrupted: false,
            cols,
            fall: None,
            warnings: Vec::new(),
            warned: [false; 4],
            support_y,
            contact_shapes: match &spec.geometry {
                Some(g) => g.for_contact(model, 0.0),
                None => geometry::skeleton(model, 0.0),
            },
            peak_requested: vec![0.0; na],
            saturated: vec![0; na],
            samples: 0,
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

    fn reference_at(&mut self, t: Real) {
        let c = self.spec.y2c.eval(t);
        self.reference.y2 = [c.pos, c.vel, c.acc, c.jerk];
        for (r, cmd) in self.reference.y3.iter_mut().zip(&self.spec.y3c) {
            let c = cmd.eval(t);
            *r = [c.pos, c.vel, c.acc];
        }
    }

    /// Measured state at a stage, the controller, saturation; `Err(message)` if the controller
    /// fails.
    fn control(&mut self, t: Real, q: &[Real], qd: &[Real]) -> Result<(), String> {
        for k in 0..q.len() {
            self.qm[k] = q[k] + self.noise_q[k];
            self.qdm[k] = qd[k] + self.noise_qd[k];
        }
        self.reference_at(t);
        let out = self.controller.step(t, &self.qm, &self.qdm, &self.reference).map_err(|e| e.to_string())?;
        self.tau.fill(0.0);
        for (k, &i) in self.act.iter().enumerate() {
            let e = self.limits[k];
            self.tau[i] = out.tau[i].clamp(-e, e);
        }
        Ok(())
    }

    fn stage(&mut self, stage: usize, t: Real, use_s: bool, evaluate: bool) -> Result<(), String> {
        let (q, qd) = if use_s {
            (std::mem::take(&mut self.q_s), std::mem::take(&mut self.qd_s))
        } else {
            (std::mem::take(&mut self.q), std::mem::take(&mut self.qd))
        };
        let r = (|| {
            if evaluate {
                self.control(t, &q, &qd)?;
            }
            let qdd =
                self.plant.accelerations(&self.spec.model, &q, &qd, &self.tau).map_err(|e| e.to_string())?;
            self.k_q[stage].copy_from_slice(&qd);
            self.k_qd[stage].copy_from_slice(qdd);
            Ok(())
        })();
        if use_s {
            self.q_s = q;
            self.qd_s = qd;
        } else {
            self.q = q;
            self.qd = qd;
        }
        r
    }

    fn warn(&mut self, k: usize, t: Real, message: &str) {
        if !self.warned[k] {
            self.warned[k] = true;
            self.warnings.push(Warning { t, message: message.to_string() });
        }
    }

    /// Records the row at the start of a step (after stage 0) and checks for a fall; `last`:
    /// the run's final sample.
    fn record(&mut self, t: Real, record: bool, last: bool) {
        let model = &self.spec.model;
        let n = model.nv();
        // the plant's support reaction: the force across the support joint at the stage-0
        // accelerations, in world axes
        // (with the closure forces of a looped plant's stage 0)
        let reaction = self
            .plant
            .reaction(model, &mut self.data_rx, &self.q, &self.qd, &self.k_qd[0])
            .unwrap_or(Force::ZERO);
        let (rx, ry) = (reaction.fx, reaction.fy);
        let friction = if ry > 0.0 { rx.abs() / ry } else { Real::INFINITY };
        // fall detection
        if self.fall.is_none() {
            // a link in the ground first: the lift-off or slip it causes is its consequence
            let kind =
                if let Some(k) = self.spec.falls.ground_contact.then(|| self.ground_contact()).flatten() {
                    Some(k)
                } else if ry.is_nan() || ry < 0.0 {
                    Some(FallKind::LiftOff { reaction_y: ry })
                } else {
                    self.spec
                        .falls
                        .friction
                        .filter(|mu| friction.is_nan() || friction > *mu)
                        .map(|mu| FallKind::Slip { needed: friction, available: mu })
                };
            if let Some(kind) = kind {
                self.fall = Some(Fall { t, kind, gv_y2: self.controller.plant_gains().gv });
            }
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
        let c = self.cols;
        let row = &mut self.row;
        row[c.t] = t;
        row[c.y2c] = self.reference.y2[0];
        for (k, &i) in self.act.iter().enumerate() {
            self.qa_tmp[k] = self.q[i];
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
        row[c.q..c.q + n].copy_from_slice(&self.q);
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
        if let Some(k) = row.iter().position(|x| !x.is_finite()) {
            if self.fall.is_none() {
                let quantity = self.trace.names[k].clone();
                self.fall = Some(Fall { t, kind: FallKind::NonFinite { quantity }, gv_y2: pg.gv });
            }
            return;
        }
        self.commit_row(last);
    }

    /// Takes the row just recorded into the summary and the stored trace. `last`: the run's
    /// final row, which a decimated store keeps whatever the spacing.
    fn commit_row(&mut self, last: bool) {
        self.stats.add(&self.row, &self.cols, self.act.len(), self.switch_times.len());
        let seen = self.stats.rows - 1;
        self.row_ready = true;
        let columns = &mut self.trace.columns;
        let push = |columns: &mut Vec<Vec<Real>>, row: &[Real]| {
            for (col, x) in columns.iter_mut().zip(row) {
                col.push(*x);
            }
        };
        match self.store {
            TraceStore::None => {}
            TraceStore::Full => push(columns, &self.row),
            TraceStore::Decimated { max_rows } => {
                if !(last || seen.is_multiple_of(self.stride)) {
                    return;
                }
                if columns[0].len() >= max_rows {
                    // keep the rows at even positions: the spacing doubles
                    for col in columns.iter_mut() {
                        let mut k = 0;
                        col.retain(|_| {
                            k += 1;
                            (k - 1) % 2 == 0
                        });
                    }
                    self.stride *= 2;
                    if !(last || seen.is_multiple_of(self.stride)) {
                        return;
                    }
                }
                push(columns, &self.row);
            }
        }
    }

    /// The link shape deepest below the support's height (parry's contact query on every shape
    /// but the stance link's, against the ground half-space `y <= support height`), as a fall.
    fn ground_contact(&self) -> Option<FallKind> {
        let data = &self.data_rx; // poses at self.q from the reaction's RNEA
        let ground = Ground { height: self.support_y };
        let (k, d) = geometry::nearest_to_ground(&self.contact_shapes, data, &ground, &[1])?;
        (d < -self.spec.falls.ground_tolerance)
            .then(|| FallKind::GroundContact { body: self.contact_shapes.shapes[k].link.clone(), height: d })
    }

    /// The limit stops at the end of a step. A joint that touches a limit after a step in which
    /// it touched none begins a contact; one with no event this step has left its limits.
    fn stop_at_limits(&mut self) -> Result<()> {
        let t = self.t();
        let model = &self.spec.model;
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
                self.fall = Some(Fall {
                    t,
                    kind: FallKind::Controller { message: e.to_string() },
                    gv_y2: self.controller.plant_gains().gv,
                });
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
        // 3. RK4
        let continuous = self.hold_every == 0;
        let eval0 = continuous || self.step_index.is_multiple_of(self.hold_every);
        let every = self.spec.record_every.max(1);
        if let Err(message) = self.stage(0, t, false, eval0) {
            self.fall = Some(Fall {
                t,
                kind: FallKind::Controller { message },
                gv_y2: self.controller.plant_gains().gv,
            });
            return false;
        }
        self.record(t, self.step_index.is_multiple_of(every), false);
        let n = self.q.len();
        for (stage, c) in [(1usize, 0.5), (2, 0.5), (3, 1.0)] {
            for k in 0..n {
                self.q_s[k] = self.q[k] + c * h * self.k_q[stage - 1][k];
                self.qd_s[k] = self.qd[k] + c * h * self.k_qd[stage - 1][k];
            }
            if let Err(message) = self.stage(stage, t + c * h, true, continuous) {
                self.fall = Some(Fall {
                    t: t + c * h,
                    kind: FallKind::Controller { message },
                    gv_y2: self.controller.plant_gains().gv,
                });
                return false;
            }
        }
        for k in 0..n {
            self.q[k] +=
                h / 6.0 * (self.k_q[0][k] + 2.0 * self.k_q[1][k] + 2.0 * self.k_q[2][k] + self.k_q[3][k]);
            self.qd[k] +=
                h / 6.0 * (self.k_qd[0][k] + 2.0 * self.k_qd[1][k] + 2.0 * self.k_qd[2][k] + self.k_qd[3][k]);
        }
        self.step_index += 1;
        if self.q.iter().chain(&self.qd).any(|x| !x.is_finite()) {
            self.fall =
                Some(Fall { t: self.t(), kind: FallKind::Diverged, gv_y2: self.controller.plant_gains().gv });
            return false;
        }
        // 4. a looped plant back onto its constraints, then the joints' limit stops
        if let Err(e) = self.plant.correct(&self.spec.model, &mut self.q, &mut self.qd) {
            self.fall = Some(Fall {
                t: self.t(),
                kind: FallKind::Controller { message: format!("plant: {e}") },
                gv_y2: self.controller.plant_gains().gv,
            });
            return false;
        }
        if let Err(e) = self.stop_at_limits() {
            self.fall = Some(Fall {
                t: self.t(),
                kind: FallKind::Controller { message: format!("joint limits: {e}") },
                gv_y2: self.controller.plant_gains().gv,
            });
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
        &self.trace.names
    }

    /// The row recorded by the last [`Experiment::step`] or [`Experiment::record_final`], if it
    /// recorded one (every `record_every` steps, and the final sample). The step that returns
    /// false (the run's last) may have recorded one too: read it before leaving the loop.
    pub fn last_row(&self) -> Option<&[Real]> {
        self.row_ready.then_some(self.row.as_slice())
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
            if self.stage(0, t, false, true).is_ok() && self.step_index.is_multiple_of(every) {
                self.record(t, true, true);
            }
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
        let mut summary = self.stats.summary(&self.switch_times, &self.limits, self.spec.falls.friction);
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
        Record { trace: self.trace, summary, switch_times: self.switch_times }
    }
}

/// The q indices of the actuated joints (model order): every joint but the support for a tree,
/// the spec's independent actuated joints for a mechanism with loop joints or couplings.
fn actuated_joints(spec: &ExperimentSpec) -> Result<Vec<usize>> {
    let model = &spec.model;
    let n = model.nv();
    let invalid = |reason: String| Err(Error::ExperimentSetting { what: "independent", reason });
    let rows = model.constraint_rows();
    if rows == 0 {
        if !spec.independent.is_empty() {
            return invalid(
                "the model has no loop joints or couplings: every joint but the support is actuated".into(),
            );
        }
        return Ok((1..n).collect());
    }
    let expected = n.saturating_sub(rows + 1);
    if spec.independent.len() != expected || expected == 0 {
        return invalid(format!(
            "the model has loop joints: name its {expected} independent actuated joint(s) ({n} joints, {rows} constraint rows, the support), got {}",
            spec.independent.len()
        ));
    }
    let mut act = Vec::with_capacity(expected);
    for name in &spec.independent {
        let Ok(k) = model.joint_index(name) else {
            return invalid(format!("no joint `{name}` in the model"));
        };
        if k == 0 || *name == spec.support {
            return invalid(format!("`{name}` is the passive support joint"));
        }
        if act.contains(&k) {
            return invalid(format!("`{name}` is named twice"));
        }
        act.push(k);
    }
    act.sort_unstable();
    Ok(act)
}

/// Runs a whole experiment.
pub fn run(spec: ExperimentSpec) -> Result<Record> {
    let mut e = Experiment::new(spec)?;
    e.run();
    Ok(e.finish())
}

/// The column of a trace restricted to `t in [t0, t1]`.
pub fn window<'a>(trace: &'a Trace, name: &str, t0: Real, t1: Real) -> impl Iterator<Item = Real> + 'a {
    let t = trace.column("t").unwrap_or(&[]);
    let c = trace.column(name).unwrap_or(&[]);
    t.iter().zip(c).filter(move |(t, _)| **t >= t0 && **t <= t1).map(|(_, x)| *x)
}
