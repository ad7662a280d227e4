//! What defines a closed-loop balance experiment ([`ExperimentSpec`] and its parts), its checks
//! that need the model (the actuated joints of a looped mechanism), and two helpers that prepare
//! one: a balanced start ([`balance_support_angle`]) and the controller's model under a model
//! error ([`perturbed_model`]).
//!
//! The balanced start turns the whole robot about the support point by the support joint's
//! angle `delta = atan2(d_x, d_y)`, with `d` the centre of mass relative to the support point,
//! so that `c_x` stands over the support:
//!
//! 1. `d` at the given q (forward kinematics and the centre of mass, O(n));
//! 2. `q_support += sign delta`, for the sign of the joint's sense that brings `c_x` over the
//!    support (checked by a second evaluation).
//!
//! The perturbed model scales every body's mass, first moment and rotational inertia by its
//! factor and every length of the model by one factor ([`ModelBuilder::scale_lengths`]). Cost:
//! O(n) each.

use crate::commands::Command;
use crate::controller::Settings;
use crate::error::{Error, Result};
use crate::experiment::falls::FallCriteria;
use crate::lqr::LqrWeights;
use nalgebra::DMatrix;
use planar_multibody::geometry::RobotGeometry;
use planar_multibody::{Data, Inertia, LimitMode, Model, ModelBuilder, Real};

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

/// Which control law drives the robot.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum ControlLaw {
    /// The paper's controller (eqs. 26-43) with the spec's [`Settings`] (the default).
    #[default]
    Featherstone,
    /// The LQR baseline of [`crate::lqr`] with these weights, its gain computed at the
    /// balanced pose of `q0`.
    Lqr(LqrWeights),
}

/// A redefinition of y2 and y3 at a given time (the paper switches at 13.5 s).
#[derive(Clone, Debug, PartialEq)]
pub struct MappingSwitch {
    /// When (s).
    pub t: Real,
    /// The new G (n_a x n_a).
    pub g: DMatrix<Real>,
}

/// Everything that defines one closed-loop run. [`ExperimentSpec::new`] gives a run of a model
/// with the defaults named in each field; [`ExperimentSpec::paper_section5`] the paper's run.
#[derive(Clone, Debug)]
pub struct ExperimentSpec {
    /// The plant (the robot, support joint first).
    pub model: Model,
    /// Name of the passive support joint.
    pub support: String,
    /// The mapping G at t = 0 (default: the identity, y2 the first actuated joint).
    pub g: DMatrix<Real>,
    /// Later redefinitions of G, in time order (default none).
    pub schedule: Vec<MappingSwitch>,
    /// Command for y2 (default: hold 0).
    pub y2c: Command,
    /// Commands for y3 (n_a - 1 of them; default: each holds 0).
    pub y3c: Vec<Command>,
    /// Controller settings (poles, feed-forward, dY1/dt, y3 poles, filter; default
    /// [`Settings::default`]).
    pub settings: Settings,
    /// The control law (default [`ControlLaw::Featherstone`]; the LQR uses only the friction
    /// of `settings`).
    pub law: ControlLaw,
    /// Integration step (s; default `1e-3`).
    pub dt: Real,
    /// Duration (s; default 10).
    pub duration: Real,
    /// Control timing (default [`ControlMode::Continuous`]).
    pub control: ControlMode,
    /// Effort limits per actuated joint, which the plant's actuators saturate at (default None:
    /// the model's limits, infinite when the model has none).
    pub effort_limits: Option<Vec<Real>>,
    /// Sensor noise (default None).
    pub noise: Option<SensorNoise>,
    /// Controller model error (default None: the controller knows the plant).
    pub model_error: Option<ModelError>,
    /// Fall criteria (default [`FallCriteria::default`]).
    pub falls: FallCriteria,
    /// Initial joint positions (support first; default all 0).
    pub q0: Vec<Real>,
    /// Initial joint velocities (default all 0).
    pub qd0: Vec<Real>,
    /// Record every k-th step (default 1).
    pub record_every: usize,
    /// Also run the comparison without feed-forward (`Lc = Lc dot = Lc ddot = 0`) and record
    /// its y2 as the `y2o` column (default false).
    pub compare_without_feedforward: bool,
    /// The link shapes for the ground-contact check (a URDF's collision shapes, say); `None`:
    /// the model's [`skeleton`](planar_multibody::geometry::skeleton) (joints, frames and
    /// centres of mass joined by segments; the default). Bodies without a shape get their skeleton
    /// too.
    pub geometry: Option<RobotGeometry>,
    /// For a model with loop joints or couplings: the independent actuated joints (as many as
    /// the mechanism's degrees of freedom minus the support's; the controller's `q_a`, in model
    /// order whatever the order here, so G's rows follow the model order). Empty for a tree.
    /// `q0` is then a guess that the runner assembles with these joints held, and `qd0` is
    /// made consistent from their rates. Default empty.
    pub independent: Vec<String>,
    /// Which joint limits the plant enforces (the multibody simulators' inelastic stops and
    /// speed caps, [`planar_multibody::LimitStops`]); every contact is reported in
    /// [`crate::experiment::Summary::limit_events`].
    /// [`LimitMode::Ignore`] simulates the robot as if it had no limits. Default
    /// [`LimitMode::Enforce`].
    pub limits: LimitMode,
}

impl ExperimentSpec {
    /// A run of `model` (a tree, or with loops once `g` and `independent` are set) standing on
    /// the joint `support`, with the default of each field: G = I, every command holding 0,
    /// the default settings, 10 s in steps of 1 ms with continuous control, the model's effort
    /// limits, no noise and no model error, the default fall criteria, a start at rest at
    /// `q = 0`, every step recorded, no comparison run, the skeleton for the ground contact,
    /// the limits enforced. [`crate::experiment::Experiment::new`] checks it.
    pub fn new(model: Model, support: &str) -> Self {
        let n = model.nv();
        let na = n.saturating_sub(1);
        ExperimentSpec {
            support: support.to_string(),
            g: DMatrix::identity(na, na),
            schedule: Vec::new(),
            y2c: Command::hold(0.0),
            y3c: vec![Command::hold(0.0); na.saturating_sub(1)],
            settings: Settings::default(),
            law: ControlLaw::Featherstone,
            dt: 1e-3,
            duration: 10.0,
            control: ControlMode::Continuous,
            effort_limits: None,
            noise: None,
            model_error: None,
            falls: FallCriteria::default(),
            q0: vec![0.0; n],
            qd0: vec![0.0; n],
            record_every: 1,
            compare_without_feedforward: false,
            geometry: None,
            independent: Vec::new(),
            limits: LimitMode::Enforce,
            model,
        }
    }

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
            law: ControlLaw::Featherstone,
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

/// Sets the angle of the support joint (named `support`) so that the centre of mass stands
/// straight above the support point, the other joints as given: a balanced start at rest
/// (`L = 0` and `c_x` over the support). The support joint turns the whole robot about the
/// support point, so the angle is `atan2(d_x, d_y)` away from the given one, with `d` the centre
/// of mass relative to the support; returns the change. Fails when the robot's centre of mass
/// is at the support point or the joint is not a revolute on the base.
pub fn balance_support_angle(model: &Model, support: &str, q: &mut [Real]) -> Result<Real> {
    let invalid = |reason: String| Error::ExperimentSetting { what: "balanced start", reason };
    let support = model.joint_index(support)?;
    if q.len() != model.nv() {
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

/// The q indices of the actuated joints (model order): every joint but the support for a tree,
/// the spec's independent actuated joints for a mechanism with loop joints or couplings.
pub(crate) fn actuated_joints(spec: &ExperimentSpec) -> Result<Vec<usize>> {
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

/// The built-in default run: the paper's section 5 ([`ExperimentSpec::paper_section5`]), which
/// `cargo run --release` runs.
impl Default for ExperimentSpec {
    fn default() -> Self {
        Self::paper_section5()
    }
}
