//! The balance controller: the four-term law of eq. 26 around the plant of eq. 38, a PD law with
//! exact inverse dynamics for the other motions y3, and the generalized forces of eqs. 42, 43.
//!
//! Source: the paper's sections 3 and 4. At each call, with `(q, qd)` and a [`Reference`]:
//!
//! 1. the plant gains (eqs. 5, 8-12, 35-40; [`crate::gains`]);
//! 2. the gains `kdd, kd, kL, kq` matching eq. 28 to the chosen characteristic polynomial
//!    (eq. 30 for `(lambda + p)^4`);
//! 3. the feed-forward `Lc, Lc dot, Lc ddot`: none; `Lc = yd2c / Y1` (eq. 31); plus
//!    `Lc dot = ydd2c / Y1 - (Y1 dot / Y1) Lc` (eq. 32); or section 5's choice: `Lc` of eq. 41
//!    (with `Y3 . yd3`, optionally low-pass filtered), eq. 32 and `Lc ddot = yddd2c / Y1`;
//! 4. `L ddd = kdd (L ddot - Lc ddot) + kd (L dot - Lc dot) + kL (L - Lc) + kq (y2 - y2c)`
//!    (eq. 26), `tau_0 = -L ddd / g` (eq. 4: `L ddd = -m g c_x ddot = -g tau_0`);
//! 5. `ydd3 = ydd3c + kv (yd3c - yd3) + kp (y3c - y3)` with `kv = a + b`, `kp = a b` for the
//!    poles `-a, -b`;
//! 6. eq. 42: rows 0 and 1, `[H01 H02; H11 H12] [qdd1; ydd2] = [tau_0 - C0 - H03 ydd3;
//!    -C1 - H13 ydd3]`, whose determinant is D; the right side is the inverse dynamics with
//!    `qdd1 = ydd2 = 0`, taken from the plant's evaluation (each joint's force is the rate of its
//!    subtree's momentum plus its weight, from the composites and their rates; no RNEA pass);
//! 7. rows 2 and 3 of eq. 42 with eq. 43: `tau_a = G^-T [u2; u3]` are the actuated components of
//!    the inverse dynamics at the full `qdd = [qdd1, G ydd]`, which also gives the ground
//!    reaction (the force across joints 0 and 1): by linearity, the inverse dynamics of step 6 plus
//!    `H e_1 qdd1 + H e_y2 ydd2` (`H e_1` is row 1 by symmetry, `H e_y2` and the forces'
//!    parts come from the plant's composites).
//!
//! Cost: O(n) model work (the plant's evaluation, two O(n) sweeps) plus O(n_a^2) for G; nothing is
//! allocated after construction. The controller keeps no state between calls except the
//! optional low-pass filter (sampled, see [`LowPass`]), so it can be called at every stage of
//! an integrator.

use crate::commands::{Command, CommandSample};
use crate::error::{Error, Result};
use crate::gains::{PlantGains, Workspace, plant_gains};
use crate::lqr::{LqrLaw, LqrWeights};
use crate::mapping::Mapping;
use crate::system::BalanceSystem;
use nalgebra::{Complex, DMatrix, Matrix4};
use planar_multibody::check::{all_finite, vector as check_vec};
use planar_multibody::{Data, Error as MbError, ExternalForces, Force, Location, Real, aba, rnea};

/// The commanded motion, in y coordinates (`y = G^-1 q_a`).
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// The balancing coordinate's command `[y2c, y2c dot, y2c ddot, y2c dddot]` (the jerk is
    /// needed by section 5's `Lc ddot = yddd2c / Y1`).
    pub y2: [Real; 4],
    /// One `[position, velocity, acceleration]` per y3 coordinate (n_a - 1 of them).
    pub y3: Vec<[Real; 3]>,
}

impl Reference {
    /// Hold everything at zero, for `n_a` actuated joints.
    pub fn zero(n_a: usize) -> Self {
        Reference { y2: [0.0; 4], y3: vec![[0.0; 3]; n_a.saturating_sub(1)] }
    }

    /// Hold the positions `y` (`[y2, y3...]`) still.
    pub fn hold(y: &[Real]) -> Self {
        Reference { y2: [y[0], 0.0, 0.0, 0.0], y3: y[1..].iter().map(|&p| [p, 0.0, 0.0]).collect() }
    }

    /// The commands `y2c` and `y3c` (one per y3 coordinate) at time `t`: y2's value, velocity,
    /// acceleration and jerk, each y3's value, velocity and acceleration. Allocates the y3 rows;
    /// [`Reference::set_commands`] fills an existing reference.
    pub fn from_commands(y2: &Command, y3: &[Command], t: Real) -> Self {
        let mut r = Reference::zero(y3.len() + 1);
        r.fill(y2, y3, t);
        r
    }

    /// [`Reference::from_commands`] in place, allocating nothing. Errors unless `y3` has one
    /// command per y3 coordinate of this reference (then nothing is written).
    pub fn set_commands(&mut self, y2: &Command, y3: &[Command], t: Real) -> Result<()> {
        if y3.len() != self.y3.len() {
            return Err(MbError::SizeMismatch {
                what: "y3 commands",
                expected: self.y3.len(),
                got: y3.len(),
            }
            .into());
        }
        self.fill(y2, y3, t);
        Ok(())
    }

    /// Writes the commands at `t` (`y3` as long as `self.y3`).
    fn fill(&mut self, y2: &Command, y3: &[Command], t: Real) {
        let c = y2.eval(t);
        self.y2 = [c.pos, c.vel, c.acc, c.jerk];
        for (r, cmd) in self.y3.iter_mut().zip(y3) {
            let c = cmd.eval(t);
            *r = [c.pos, c.vel, c.acc];
        }
    }

    /// The y2 command as a sample (`pos`, `vel`, `acc`, `jerk` of `y2`).
    pub fn y2_sample(&self) -> CommandSample {
        let [pos, vel, acc, jerk] = self.y2;
        CommandSample { pos, vel, acc, jerk }
    }

    /// The command of y3 coordinate `k` (0-based) as a sample (its jerk is not used: 0).
    pub fn y3_sample(&self, k: usize) -> Option<CommandSample> {
        self.y3.get(k).map(|&[pos, vel, acc]| CommandSample { pos, vel, acc, jerk: 0.0 })
    }

    /// The same commanded joint motion in the coordinates of another mapping, for a switch of G
    /// while running ([`Controller::set_mapping`]): `q_a = G_from y = G_to y'`, so
    /// `y' = G_to^-1 G_from y` for the positions, velocities and accelerations. The jerk of the
    /// new y2 comes from the jerk of the old y2 alone (the y3 commands carry no jerk).
    /// Allocates.
    pub fn remapped(&self, from: &Mapping, to: &Mapping) -> Result<Reference> {
        let n = from.n();
        if to.n() != n {
            return Err(Error::MappingSize { expected: n, rows: to.n(), cols: to.n() });
        }
        if self.y3.len() + 1 != n {
            return Err(
                MbError::SizeMismatch { what: "reference y3", expected: n - 1, got: self.y3.len() }.into()
            );
        }
        let t = to.g_inv() * from.g();
        let old = |j: usize, d: usize| if j == 0 { self.y2[d] } else { self.y3[j - 1][d] };
        let new = |i: usize, d: usize| (0..n).map(|j| t[(i, j)] * old(j, d)).sum::<Real>();
        let mut r = Reference::zero(n);
        r.y2 = [new(0, 0), new(0, 1), new(0, 2), t[(0, 0)] * self.y2[3]];
        for (i, y) in r.y3.iter_mut().enumerate() {
            *y = [new(i + 1, 0), new(i + 1, 1), new(i + 1, 2)];
        }
        Ok(r)
    }
}

/// The four gains of eq. 26.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Gain on `L ddot - Lc ddot`.
    pub kdd: Real,
    /// Gain on `L dot - Lc dot`.
    pub kd: Real,
    /// Gain on `L - Lc`.
    pub kl: Real,
    /// Gain on `y2 - y2c`.
    pub kq: Real,
}

impl Gains {
    /// The gains that make eq. 28 equal `lambda^4 + a3 lambda^3 + a2 lambda^2 + a1 lambda + a0`
    /// (`coeffs = [a3, a2, a1, a0]`): `kdd = -a3`, `kL = -a1`, `kq = -a0 / Y1`,
    /// `kd = -a2 - kq Y2`. Errors when Y1 is zero (then `c_y = 0`: eq. 28 has the root 0
    /// whatever the gains), when Y1 or Y2 is not finite, or on a non-finite coefficient.
    pub fn from_polynomial(coeffs: [Real; 4], y1: Real, y2: Real) -> Result<Self> {
        if !(y1.is_finite() && y2.is_finite()) {
            return Err(
                MbError::NonFinite { what: "plant gains Y1, Y2", at: Location::Argument("state") }.into()
            );
        }
        if y1 == 0.0 {
            // Y1 = -m c_y / D vanishes exactly when c_y does
            return Err(Error::ZeroY1 { y1, cy: 0.0 });
        }
        if coeffs.iter().any(|c| !c.is_finite()) {
            return Err(Error::InvalidPoles { reason: format!("non-finite coefficient in {coeffs:?}") });
        }
        let [a3, a2, a1, a0] = coeffs;
        let kq = -a0 / y1;
        Ok(Gains { kdd: -a3, kd: -a2 - kq * y2, kl: -a1, kq })
    }

    /// Eq. 30: all four poles at `-p`.
    pub fn repeated_pole(p: Real, y1: Real, y2: Real) -> Result<Self> {
        Self::from_polynomial(Poles::Repeated(p).polynomial()?, y1, y2)
    }
}

/// The closed-loop coefficient matrix of eq. 27 on the state `[L ddot, L dot, L, y2]`.
pub fn closed_loop_matrix(k: &Gains, y1: Real, y2: Real) -> Matrix4<Real> {
    Matrix4::new(k.kdd, k.kd, k.kl, k.kq, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, y2, 0.0, y1, 0.0)
}

/// The closed-loop dynamics of the balance controller, as poles or a polynomial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Poles {
    /// All four poles at `-p`, `p > 0` (eq. 29).
    Repeated(Real),
    /// Any four poles; complex ones in conjugate pairs.
    Four([Complex<Real>; 4]),
    /// The monic characteristic polynomial `[a3, a2, a1, a0]` (eq. 28's right side).
    Polynomial([Real; 4]),
}

impl Default for Poles {
    fn default() -> Self {
        Poles::Repeated(7.0)
    }
}

impl Poles {
    /// The coefficients `[a3, a2, a1, a0]` of the monic polynomial with these roots.
    pub fn polynomial(&self) -> Result<[Real; 4]> {
        match *self {
            Poles::Repeated(p) => {
                if !(p.is_finite() && p > 0.0) {
                    return Err(Error::InvalidSetting {
                        what: "p",
                        value: p,
                        reason: "must be positive and finite",
                    });
                }
                Ok([4.0 * p, 6.0 * p * p, 4.0 * p * p * p, p.powi(4)])
            }
            Poles::Polynomial(c) => {
                if c.iter().any(|x| !x.is_finite()) {
                    return Err(Error::InvalidPoles { reason: format!("non-finite coefficient in {c:?}") });
                }
                Ok(c)
            }
            Poles::Four(r) => {
                if r.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
                    return Err(Error::InvalidPoles { reason: "non-finite pole".into() });
                }
                // conjugate-closed: every complex pole has its conjugate among the others
                let mut used = [false; 4];
                for i in 0..4 {
                    if used[i] {
                        continue;
                    }
                    let z = r[i];
                    let tol = 1e-9 * (1.0 + z.norm());
                    if z.im.abs() <= tol {
                        used[i] = true;
                        continue;
                    }
                    let j = (0..4).find(|&j| j != i && !used[j] && (r[j] - z.conj()).norm() <= tol);
                    match j {
                        Some(j) => {
                            used[i] = true;
                            used[j] = true;
                        }
                        None => {
                            return Err(Error::InvalidPoles {
                                reason: format!("complex pole {z} has no conjugate partner"),
                            });
                        }
                    }
                }
                // expand (lambda - r0)(lambda - r1)(lambda - r2)(lambda - r3)
                let mut c = [
                    Complex::new(1.0, 0.0),
                    Complex::new(0.0, 0.0),
                    Complex::new(0.0, 0.0),
                    Complex::new(0.0, 0.0),
                    Complex::new(0.0, 0.0),
                ];
                for (k, z) in r.iter().enumerate() {
                    for i in (1..=k + 1).rev() {
                        c[i] -= *z * c[i - 1];
                    }
                }
                Ok([c[1].re, c[2].re, c[3].re, c[4].re])
            }
        }
    }
}

/// The feed-forward terms `Lc, Lc dot, Lc ddot` of eq. 26.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FeedForward {
    /// `Lc = Lc dot = Lc ddot = 0`: exact for constant commands only.
    None,
    /// Eq. 31, `Lc = yd2c / Y1`: exact tracking of ramps.
    Ramp,
    /// Eqs. 31 and 32, `Lc dot = ydd2c / Y1 - (Y1 dot / Y1) Lc`: exact tracking of parabolas.
    Parabola,
    /// Section 5: `Lc` of eq. 41 (`(yd2c + Y3 . yd3) / Y1`), `Lc dot` of eq. 32,
    /// `Lc ddot = yddd2c / Y1`.
    #[default]
    Paper,
}

/// How `dY1/dt` enters eq. 32.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Y1Dot {
    /// The exact derivative along the motion.
    #[default]
    Exact,
    /// Neglected (taken as zero).
    Neglect,
}

/// A first-order low-pass filter on the signal `Y3 . yd3` of eq. 41, sampled like a digital
/// controller: the filter state advances at the first call at least `sample_period` after the
/// last update (by the exact discretisation `x += (1 - exp(-dt / T)) (u - x)`), and holds in
/// between, so the calls at the stages of one integrator step see the same value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowPass {
    /// Time constant T (s).
    pub time_constant: Real,
    /// Sample period (s); use the integrator's step.
    pub sample_period: Real,
}

/// The settings of a [`Controller`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The balance controller's closed-loop poles (default: all at -7 rad/s, as in section 5).
    pub poles: Poles,
    /// Feed-forward (default: [`FeedForward::Paper`]).
    pub feedforward: FeedForward,
    /// `dY1/dt` in eq. 32 (default exact).
    pub y1_dot: Y1Dot,
    /// The two poles `-a, -b` of the y3 PD law (default 14, 14 rad/s as in section 5).
    pub y3_poles: [Real; 2],
    /// Optional low-pass filter on `Y3 . yd3` in eq. 41.
    pub y3_filter: Option<LowPass>,
    /// The friction coefficient available at the support, for the slip warning (None: only
    /// report the one needed).
    pub friction: Option<Real>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            poles: Poles::default(),
            feedforward: FeedForward::default(),
            y1_dot: Y1Dot::default(),
            y3_poles: [14.0, 14.0],
            y3_filter: None,
            friction: None,
        }
    }
}

/// The force of the ground on the robot at the support point.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct GroundReaction {
    /// Horizontal force (= tau_0 of eq. 7, `m c_x ddot`).
    pub fx: Real,
    /// Vertical force (`m (c_y ddot + g)`); must stay positive or the foot lifts.
    pub fy: Real,
    /// Moment about the support point (zero for a passive pin, up to rounding).
    pub moment: Real,
    /// The friction coefficient needed not to slip, `|fx| / fy` (infinite if `fy <= 0`).
    pub friction_needed: Real,
}

/// Warnings of one controller step (they do not stop it).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Diagnostics {
    /// `|Gv|` is small: y2 hardly moves the centre of mass.
    pub low_velocity_gain: bool,
    /// `|c_y|` is small: Y1 is near zero and the gains are large.
    pub low_y1: bool,
    /// The vertical ground reaction is not positive: the foot would lift off.
    pub lifts_off: bool,
    /// The friction needed exceeds [`Settings::friction`]: the foot would slip.
    pub slips: bool,
    /// Per joint (model order; the support's entry is always false): the torque exceeds the
    /// joint's effort limit.
    pub effort_exceeded: Vec<bool>,
}

impl Diagnostics {
    /// Whether any warning is set.
    pub fn any(&self) -> bool {
        self.low_velocity_gain
            || self.low_y1
            || self.lifts_off
            || self.slips
            || self.effort_exceeded.iter().any(|&e| e)
    }

    /// The warnings as sentences (allocates; for reports).
    pub fn messages(&self, model: &planar_multibody::Model) -> Vec<String> {
        let mut v = Vec::new();
        if self.low_velocity_gain {
            v.push("velocity gain Gv is small: y2 hardly moves the centre of mass (eq. 23)".to_string());
        }
        if self.low_y1 {
            v.push("Y1 is small: the centre of mass is nearly level with the support (eq. 25)".to_string());
        }
        if self.lifts_off {
            v.push("vertical ground reaction is not positive: the support would lift off".to_string());
        }
        if self.slips {
            v.push(
                "needed friction coefficient exceeds the available one: the support would slip".to_string(),
            );
        }
        for (i, &e) in self.effort_exceeded.iter().enumerate() {
            if e {
                v.push(format!("joint `{}`: torque exceeds its effort limit", model.joint_names()[i + 1]));
            }
        }
        v
    }
}

/// The result of one controller step.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// The gains of eq. 26 at this state.
    pub gains: Gains,
    /// The coefficients `[a3, a2, a1, a0]` of the closed-loop polynomial.
    pub polynomial: [Real; 4],
    /// `[Lc, Lc dot, Lc ddot]`.
    pub l_ref: [Real; 3],
    /// `Y3 . yd3` as used in eq. 41 (after the filter, if any).
    pub y3_signal: Real,
    /// `L ddd` (eq. 26).
    pub l_ddd: Real,
    /// `tau_0 = -L ddd / g`, the horizontal ground force commanded.
    pub tau0: Real,
    /// The commanded `ydd = [ydd2, ydd3...]`.
    pub ydd: Vec<Real>,
    /// `[u2; u3]` of eq. 42.
    pub u: Vec<Real>,
    /// Joint accelerations (model order; the support's first), for an acceleration-controlled
    /// robot.
    pub qdd: Vec<Real>,
    /// Joint torques (model order; the support's entry is 0), eq. 43.
    pub tau: Vec<Real>,
    /// The ground reaction these torques cause.
    pub ground: GroundReaction,
    /// Warnings.
    pub diagnostics: Diagnostics,
}

/// The balance controller of eqs. 26, 30-33, 41-43 around a [`BalanceSystem`].
#[derive(Clone, Debug)]
pub struct Controller {
    system: BalanceSystem,
    /// The plant model's buffers; after a step its gains and inverse dynamics.
    ws: Workspace,
    settings: Settings,
    polynomial: [Real; 4],
    out: Output,
    ydd3: Vec<Real>,
    filter: Option<(Real, Real)>,
    /// The LQR law that replaces eqs. 26-42 when set ([`Controller::with_lqr`]).
    lqr: Option<Box<LqrLaw>>,
    /// The commanded `[y2, y3...]` positions and velocities (LQR buffers).
    y_pos: Vec<Real>,
    y_vel: Vec<Real>,
    /// The user model's buffers for the LQR's predicted accelerations and ground reaction.
    lqr_data: Option<Box<Data>>,
}

impl Controller {
    /// A controller for `system` with `settings`.
    pub fn new(system: BalanceSystem, settings: Settings) -> Result<Self> {
        let polynomial = settings.poles.polynomial()?;
        for (what, v) in [("y3 pole a", settings.y3_poles[0]), ("y3 pole b", settings.y3_poles[1])] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidSetting { what, value: v, reason: "must be positive and finite" });
            }
        }
        if let Some(f) = settings.y3_filter {
            for (what, v) in
                [("filter time constant", f.time_constant), ("filter sample period", f.sample_period)]
            {
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::InvalidSetting {
                        what,
                        value: v,
                        reason: "must be positive and finite",
                    });
                }
            }
        }
        if let Some(mu) = settings.friction
            && (mu.is_nan() || mu < 0.0)
        {
            return Err(Error::InvalidSetting {
                what: "friction",
                value: mu,
                reason: "must be non-negative",
            });
        }
        let n = system.nv();
        let na = system.n_actuated();
        let out = Output {
            gains: Gains { kdd: 0.0, kd: 0.0, kl: 0.0, kq: 0.0 },
            polynomial,
            l_ref: [0.0; 3],
            y3_signal: 0.0,
            l_ddd: 0.0,
            tau0: 0.0,
            ydd: vec![0.0; na],
            u: vec![0.0; na],
            qdd: vec![0.0; n],
            tau: vec![0.0; n],
            ground: GroundReaction::default(),
            diagnostics: Diagnostics { effort_exceeded: vec![false; n], ..Default::default() },
        };
        let ws = Workspace::new(&system);
        Ok(Controller {
            system,
            ws,
            settings,
            polynomial,
            out,
            ydd3: vec![0.0; na],
            filter: None,
            lqr: None,
            y_pos: vec![0.0; na],
            y_vel: vec![0.0; na],
            lqr_data: None,
        })
    }

    /// A controller for `system` whose law is the LQR baseline ([`crate::lqr`]) with the gain
    /// computed at the balanced pose of `q_start`, instead of eqs. 26-42. Of `settings` only
    /// the friction coefficient (for the slip warning) is used. The plant gains are still
    /// evaluated at each step, for the record.
    pub fn with_lqr(
        system: BalanceSystem,
        settings: Settings,
        weights: &LqrWeights,
        q_start: &[Real],
    ) -> Result<Self> {
        let law = LqrLaw::new(&system, weights, q_start)?;
        let data = Data::new(system.model());
        let mut c = Self::new(system, settings)?;
        c.lqr = Some(Box::new(law));
        c.lqr_data = Some(Box::new(data));
        Ok(c)
    }

    /// The LQR law, if this controller uses it.
    pub fn lqr(&self) -> Option<&LqrLaw> {
        self.lqr.as_deref()
    }

    /// The balance system.
    pub fn system(&self) -> &BalanceSystem {
        &self.system
    }

    /// The plant gains of the last step (zero before the first).
    pub fn plant_gains(&self) -> &PlantGains {
        self.ws.gains()
    }

    /// The plant model's buffers (after a step: the gains, and the poses of the augmented model
    /// in [`Workspace::augmented_data`]).
    pub fn workspace(&self) -> &Workspace {
        &self.ws
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The output of the last step.
    pub fn output(&self) -> &Output {
        &self.out
    }

    /// Redefines y2 and y3 by a new G while running (the paper does it at 13.5 s). The commands
    /// must then be given in the new coordinates (`y = G^-1 q_a`; see
    /// [`BalanceSystem::y_from_q`], and [`Reference::remapped`] for the command of the moment);
    /// the Y3 filter restarts from the next value. The controller keeps no other state, so the
    /// next step evaluates the plant and its gains afresh in the new coordinates. On error the
    /// previous G is kept.
    pub fn set_mapping(&mut self, g: &DMatrix<Real>) -> Result<()> {
        self.system.set_mapping(g)?;
        self.filter = None;
        Ok(())
    }

    /// The mapping G.
    pub fn mapping(&self) -> &Mapping {
        self.system.mapping()
    }

    /// One controller step at time `t` and user state `(q, qd)` (support joint first), tracking
    /// `reference`. Allocates nothing (except to build an error).
    pub fn step(&mut self, t: Real, q: &[Real], qd: &[Real], reference: &Reference) -> Result<&Output> {
        let na = self.system.n_actuated();
        if reference.y3.len() != na - 1 {
            return Err(MbError::SizeMismatch {
                what: "reference y3",
                expected: na - 1,
                got: reference.y3.len(),
            }
            .into());
        }
        if !(all_finite(&reference.y2) & all_finite(reference.y3.as_flattened())) {
            return Err(MbError::NonFinite {
                what: "reference (y2 or y3)",
                at: Location::Argument("reference"),
            }
            .into());
        }
        if !t.is_finite() {
            return Err(MbError::NonFinite { what: "time", at: Location::Argument("t") }.into());
        }
        if self.lqr.is_some() {
            return self.step_lqr(q, qd, reference);
        }
        // 1. plant
        let sys = &self.system;
        let ws = &mut self.ws;
        plant_gains(sys, ws, q, qd)?;
        let pg: &PlantGains = &ws.gains;
        let g = sys.gravity();
        // 2. gains
        let ell = pg.gyration_radius();
        if pg.com[1].abs() <= sys.tolerances().cy_error * ell {
            return Err(Error::ZeroY1 { y1: pg.y1, cy: pg.com[1] });
        }
        let k = Gains::from_polynomial(self.polynomial, pg.y1, pg.y2)
            .map_err(|_| Error::ZeroY1 { y1: pg.y1, cy: pg.com[1] })?;
        // 3. feed-forward
        let y3_raw = pg.y3_y3dot;
        let y3_signal = match self.settings.y3_filter {
            None => y3_raw,
            Some(f) => match self.filter {
                Some((t_last, x)) if t >= t_last => {
                    if t - t_last >= f.sample_period * (1.0 - 1e-9) {
                        let x = x + (1.0 - (-(t - t_last) / f.time_constant).exp()) * (y3_raw - x);
                        self.filter = Some((t, x));
                        x
                    } else {
                        x
                    }
                }
                _ => {
                    self.filter = Some((t, y3_raw));
                    y3_raw
                }
            },
        };
        let y1 = pg.y1;
        let y1_dot = match self.settings.y1_dot {
            Y1Dot::Exact => pg.y1_dot,
            Y1Dot::Neglect => 0.0,
        };
        let [_, yc_d, yc_dd, yc_ddd] = reference.y2;
        let l_ref = match self.settings.feedforward {
            FeedForward::None => [0.0; 3],
            FeedForward::Ramp => [yc_d / y1, 0.0, 0.0],
            FeedForward::Parabola => {
                let lc = yc_d / y1;
                [lc, yc_dd / y1 - y1_dot / y1 * lc, 0.0]
            }
            FeedForward::Paper => {
                let lc = (yc_d + y3_signal) / y1;
                [lc, yc_dd / y1 - y1_dot / y1 * lc, yc_ddd / y1]
            }
        };
        // 4. eq. 26
        let l_ddd = k.kdd * (pg.l_ddot - l_ref[2])
            + k.kd * (pg.l_dot - l_ref[1])
            + k.kl * (pg.l - l_ref[0])
            + k.kq * (pg.y[0] - reference.y2[0]);
        let tau0 = -l_ddd / g;
        // 5. y3 PD law
        let [pa, pb] = self.settings.y3_poles;
        let (kv, kp) = (pa + pb, pa * pb);
        self.ydd3[0] = 0.0;
        for (j, r) in reference.y3.iter().enumerate() {
            self.ydd3[j + 1] = r[2] + kv * (r[1] - pg.yd[j + 1]) + kp * (r[0] - pg.y[j + 1]);
        }
        // 6. eq. 42 rows 0 and 1: the inverse dynamics with qdd1 = ydd2 = 0, from the plant's
        // evaluation at this state (its composites and their rates)
        let (h01, h11, h02, h12, d) = (pg.h01, pg.h11, pg.h02, pg.h12, pg.d);
        let support = pg.support;
        let (low_velocity_gain, low_y1) = (pg.low_velocity_gain, pg.low_y1);
        ws.qdd_aug[0] = 0.0;
        ws.qdd_aug[1] = 0.0;
        ws.rest_acc_from_y(sys, &self.ydd3);
        // the evaluation's token: plant_gains reached the poses of this state
        if ws.poses.is_none() {
            return Err(
                planar_multibody::Error::StalePoses { what: "the controller's inverse dynamics" }.into()
            );
        }
        let f_partial = ws.inverse_dynamics(sys);
        let r = &ws.tau_aug;
        let b0 = tau0 - r[0];
        let b1 = -r[1];
        // [h01 h02; h11 h12] [qdd1; ydd2] = [b0; b1], determinant h01 h12 - h02 h11 = D
        let qdd1 = (b0 * h12 - h02 * b1) / d;
        let ydd2 = (h01 * b1 - h11 * b0) / d;
        self.ydd3[0] = ydd2;
        // 7. the full accelerations and eqs. 42 (rows 2, 3) and 43: their inverse dynamics by
        // linearity from the one above, which lacks only qdd1 (H's column 1 is its row 1) and
        // ydd2 (the plant's H e for y2's accelerations alone)
        ws.qdd_aug[1] = qdd1;
        ws.rest_acc_from_y(sys, &self.ydd3);
        // the full accelerations (which carry any non-finite part of the first ones) are checked
        // as an inverse dynamics checks its input: a state beyond double precision is reported
        // here instead of as non-finite torques
        check_vec("qdd", &ws.qdd_aug, ws.qdd_aug.len())?;
        let r = &ws.tau_aug;
        for (k, t) in ws.tau_tree.iter_mut().enumerate() {
            *t = r[k + 2] + ws.rows[(1, k + 2)] * qdd1 + ws.h_y2[k + 2] * ydd2;
        }
        let out = &mut self.out;
        out.gains = k;
        out.polynomial = self.polynomial;
        out.l_ref = l_ref;
        out.y3_signal = y3_signal;
        out.l_ddd = l_ddd;
        out.tau0 = tau0;
        out.ydd.copy_from_slice(&self.ydd3);
        out.qdd.copy_from_slice(&ws.qdd_aug[1..]);
        out.qdd[0] *= sys.support_sign();
        out.tau[0] = 0.0;
        let tau_tree = &ws.tau_tree;
        match (sys.loop_part(), &ws.loops) {
            (Some(lp), Some(lw)) => {
                // projected onto the independent coordinates: u_z = P^T tau_tree; the actuators
                // sit at the independent joints, the dependent joints are passive
                out.tau.fill(0.0);
                for (k, &i) in lp.za_idx.iter().enumerate() {
                    let mut s = 0.0;
                    for (j, t) in tau_tree.iter().enumerate() {
                        s += lw.p_mat[(j, k)] * t;
                    }
                    ws.uz[k] = s;
                    out.tau[i] = s;
                }
                sys.mapping().u_from_tau(&ws.uz, &mut out.u);
            }
            _ => {
                out.tau[1..].copy_from_slice(tau_tree);
                sys.mapping().u_from_tau(&out.tau[1..], &mut out.u);
            }
        }
        // ground reaction: the force across joint 0, from the carriage (at the world origin,
        // axes of the world) to the robot, with the parts of qdd1 and ydd2
        let f: Force = f_partial + ws.f_support * qdd1 + ws.f_y2 * ydd2;
        ground_and_diagnostics(out, &f, support, (low_velocity_gain, low_y1), self.settings.friction, sys);
        Ok(&self.out)
    }

    /// The LQR step: the plant gains (for the record), the torques of [`LqrLaw::torques`], and
    /// the accelerations and ground reaction they cause (ABA and RNEA of the user's model).
    fn step_lqr(&mut self, q: &[Real], qd: &[Real], reference: &Reference) -> Result<&Output> {
        let sys = &self.system;
        plant_gains(sys, &mut self.ws, q, qd)?;
        let pg = &self.ws.gains;
        let (low_velocity_gain, low_y1, support) = (pg.low_velocity_gain, pg.low_y1, pg.support);
        self.y_pos[0] = reference.y2[0];
        self.y_vel[0] = reference.y2[1];
        for (k, r) in reference.y3.iter().enumerate() {
            self.y_pos[k + 1] = r[0];
            self.y_vel[k + 1] = r[1];
        }
        let (Some(law), Some(data)) = (self.lqr.as_deref_mut(), self.lqr_data.as_deref_mut()) else {
            unreachable!("step_lqr runs only with the LQR law set");
        };
        let out = &mut self.out;
        law.torques(sys, sys.mapping(), q, qd, &self.y_pos, &self.y_vel, &mut out.tau)?;
        let model = sys.model();
        let n = sys.nv();
        let qdd = aba(model, data, q, qd, &out.tau, ExternalForces::None)?;
        out.qdd.copy_from_slice(qdd.as_slice());
        for k in 0..n - 1 {
            self.ydd3[k] = out.qdd[k + 1];
        }
        sys.mapping().y_from_qa(&self.ydd3, &mut out.ydd);
        sys.mapping().u_from_tau(&out.tau[1..], &mut out.u);
        rnea(model, data, q, qd, &out.qdd, ExternalForces::None)?;
        let f: Force = data.x_world()[1].inv_apply_force(&data.f()[1]);
        out.tau0 = f.fx;
        ground_and_diagnostics(out, &f, support, (low_velocity_gain, low_y1), self.settings.friction, sys);
        Ok(&self.out)
    }

    /// [`Controller::step`] writing the torques into `tau` (model order, the support's 0), for a
    /// simulation callback.
    pub fn control(
        &mut self,
        t: Real,
        q: &[Real],
        qd: &[Real],
        reference: &Reference,
        tau: &mut [Real],
    ) -> Result<()> {
        let n = self.system.nv();
        if tau.len() != n {
            return Err(MbError::SizeMismatch { what: "tau", expected: n, got: tau.len() }.into());
        }
        self.step(t, q, qd, reference)?;
        tau.copy_from_slice(&self.out.tau);
        Ok(())
    }
}

/// The ground reaction `f` (the force across joint 0, world axes) and the step's diagnostics:
/// the plant's low-gain flags, lift-off, slip against `friction`, and each torque against its
/// joint's effort limit.
fn ground_and_diagnostics(
    out: &mut Output,
    f: &Force,
    support: [Real; 2],
    (low_velocity_gain, low_y1): (bool, bool),
    friction: Option<Real>,
    sys: &BalanceSystem,
) {
    let fy = f.fy;
    let friction_needed = if fy > 0.0 { f.fx.abs() / fy } else { Real::INFINITY };
    out.ground = GroundReaction { fx: f.fx, fy, moment: f.moment_about(support), friction_needed };
    let dg = &mut out.diagnostics;
    dg.low_velocity_gain = low_velocity_gain;
    dg.low_y1 = low_y1;
    dg.lifts_off = fy.is_nan() || fy <= 0.0;
    dg.slips = match friction {
        Some(mu) => friction_needed.is_nan() || friction_needed > mu,
        None => false,
    };
    dg.effort_exceeded[0] = false;
    let limits = sys.model().limits();
    for i in 1..sys.nv() {
        dg.effort_exceeded[i] = out.tau[i].abs() > limits[i + 1].effort;
    }
}
