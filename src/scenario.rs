//! Scenario files: a balance experiment described in TOML.
//!
//! A scenario names the robot (built-in or an upright point-mass chain) and its support joint,
//! the mapping G and its switches, the commands for y2 and each y3, the controller, the
//! simulation, the fall criteria and the outputs. Every table denies unknown keys; a
//! structural error (unknown key, wrong type, bad syntax) comes from the TOML parser with its
//! line and column, and a value that parses but makes no sense (a negative time step, a G of
//! the wrong size, overlapping segments) is reported with its key path and line.
//!
//! ```toml
//! name = "double pendulum, step and ramp"
//! [robot]
//! model = "double-pendulum"          # or "triple-pendulum", "four-bar-knee" (loops: needs
//!                                    # robot.independent), or [robot.chain]
//! [[commands.y2.segment]]
//! kind = "step"
//! at = 0.5
//! value = 0.5
//! [simulation]
//! duration = 6.0
//! ```
//!
//! See `scenarios/section5.toml` for every key.

use crate::balance::commands::{Command, Segment, Shape, Smoothness};
use crate::balance::experiment::{
    ControlLaw, ControlMode, ExperimentSpec, FallCriteria, MappingSwitch, ModelError, SensorNoise,
};
use crate::balance::lqr::LqrWeights;
use crate::balance::{FeedForward, LowPass, Poles, Settings, Y1Dot};
use crate::multibody::{LimitMode, Model, Real, models};
use nalgebra::{Complex, DMatrix};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a scenario could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The system's message.
        message: String,
    },
    /// The TOML is malformed, has an unknown key or a value of the wrong type.
    #[error("{file}: line {line}: {message}")]
    Parse {
        /// The file (or `<string>`).
        file: String,
        /// The line (1-based; 0 when unknown).
        line: usize,
        /// The parser's message.
        message: String,
    },
    /// A value that parses but is invalid.
    #[error("{file}: line {line}: key `{key}`: {reason}")]
    Invalid {
        /// The file (or `<string>`).
        file: String,
        /// The key path (`simulation.dt`, `commands.y2.segment[1].end`).
        key: String,
        /// The line of the key (1-based; 0 when unknown).
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

impl ScenarioError {
    /// The line the error refers to (0 when unknown).
    pub fn line(&self) -> usize {
        match self {
            ScenarioError::Io { .. } => 0,
            ScenarioError::Parse { line, .. } | ScenarioError::Invalid { line, .. } => *line,
        }
    }
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct Raw {
    name: Option<String>,
    robot: RawRobot,
    #[serde(default)]
    mapping: RawMapping,
    #[serde(default)]
    commands: RawCommands,
    #[serde(default)]
    controller: RawController,
    #[serde(default)]
    simulation: RawSimulation,
    #[serde(default)]
    falls: RawFalls,
    #[serde(default)]
    output: RawOutput,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    model: Option<String>,
    chain: Option<RawChain>,
    urdf: Option<PathBuf>,
    stance: Option<String>,
    contact: Option<[Real; 2]>,
    support: Option<String>,
    q0: Option<RawState>,
    qd0: Option<RawState>,
    #[serde(default)]
    balanced_start: bool,
    reduction: Option<RawReduction>,
    effort_limits: Option<Vec<Real>>,
    model_error: Option<RawModelError>,
    independent: Option<Vec<String>>,
}

/// A joint vector: every joint in model order (support first), or some joints by name (the
/// others 0).
#[derive(Deserialize, Debug)]
#[serde(untagged)]
enum RawState {
    List(Vec<Real>),
    Named(std::collections::BTreeMap<String, Real>),
}

/// How a URDF is reduced to its plane (`multibody::urdf::LoadOptions`).
#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawReduction {
    plane: Option<String>,
    #[serde(default)]
    lock_nonplanar: bool,
    #[serde(default)]
    floating_base: bool,
    #[serde(default)]
    locks: std::collections::BTreeMap<String, Real>,
    tolerance: Option<Real>,
    density: Option<Real>,
    #[serde(default)]
    mesh_dirs: Vec<PathBuf>,
    #[serde(default)]
    repair_inertia: bool,
    #[serde(default)]
    lock_massless: bool,
    max_depth: Option<usize>,
    max_file_size: Option<u64>,
    max_mesh_size: Option<u64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawChain {
    lengths: Vec<Real>,
    masses: Vec<Real>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawModelError {
    #[serde(default = "one_vec")]
    mass_scale: Vec<Real>,
    #[serde(default = "one")]
    length_scale: Real,
}

fn one() -> Real {
    1.0
}
fn one_vec() -> Vec<Real> {
    vec![1.0]
}
fn yes() -> bool {
    true
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawMapping {
    g: Option<Vec<Vec<Real>>>,
    #[serde(default)]
    switch: Vec<RawSwitch>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSwitch {
    t: Real,
    g: Vec<Vec<Real>>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawCommands {
    #[serde(default)]
    y2: RawCommand,
    #[serde(default)]
    y3: Vec<RawCommand>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawCommand {
    #[serde(default)]
    initial: Real,
    #[serde(default)]
    segment: Vec<RawSegment>,
}

#[derive(Deserialize, Debug)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum RawSegment {
    Hold {
        start: Real,
        end: Real,
        value: Real,
    },
    Step {
        at: Real,
        value: Real,
    },
    Ramp {
        start: Real,
        end: Real,
        from: Real,
        to: Real,
    },
    Sine {
        start: Real,
        end: Real,
        #[serde(default)]
        offset: Real,
        amplitude: Real,
        period: Real,
        #[serde(default)]
        phase: Real,
    },
    Smooth {
        start: Real,
        end: Real,
        from: Real,
        to: Real,
        #[serde(default)]
        order: RawSmoothness,
    },
    Polynomial {
        start: Real,
        end: Real,
        coefficients: Vec<Real>,
    },
}

#[derive(Deserialize, Debug, Default, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum RawSmoothness {
    Cubic,
    #[default]
    Quintic,
    Septic,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawController {
    kind: Option<String>,
    lqr: Option<RawLqr>,
    p: Option<Real>,
    poles: Option<Vec<[Real; 2]>>,
    feedforward: Option<RawFeedForward>,
    y1dot: Option<RawY1Dot>,
    y3_poles: Option<[Real; 2]>,
    y3_filter: Option<Real>,
}

/// `[controller.lqr]`: the diagonal weights of the LQR controller.
#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawLqr {
    q_position: Option<RawWeights>,
    q_velocity: Option<RawWeights>,
    r: Option<RawWeights>,
    relinearize: Option<Real>,
}

/// One weight for every joint, or one per joint.
#[derive(Deserialize, Debug, Clone)]
#[serde(untagged)]
enum RawWeights {
    One(Real),
    Each(Vec<Real>),
}

impl RawWeights {
    fn to_vec(&self) -> Vec<Real> {
        match self {
            RawWeights::One(x) => vec![*x],
            RawWeights::Each(v) => v.clone(),
        }
    }
}

#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum RawFeedForward {
    None,
    Ramp,
    Parabola,
    Paper,
}

#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum RawY1Dot {
    Exact,
    Neglect,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSimulation {
    #[serde(default = "default_dt")]
    dt: Real,
    #[serde(default = "default_duration")]
    duration: Real,
    control_rate: Option<Real>,
    noise: Option<RawNoise>,
    #[serde(default = "one_usize")]
    record_every: usize,
    compare_without_feedforward: Option<bool>,
    #[serde(default)]
    joint_limits: RawLimits,
}

/// `simulation.joint_limits`: which of the robot's joint limits the plant enforces.
#[derive(Deserialize, Debug, Default, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum RawLimits {
    #[default]
    Enforce,
    Position,
    Ignore,
}

fn default_dt() -> Real {
    1e-3
}
fn default_duration() -> Real {
    10.0
}
fn one_usize() -> usize {
    1
}

impl Default for RawSimulation {
    fn default() -> Self {
        RawSimulation {
            dt: default_dt(),
            duration: default_duration(),
            control_rate: None,
            noise: None,
            record_every: 1,
            compare_without_feedforward: None,
            joint_limits: RawLimits::Enforce,
        }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawNoise {
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    q_std: Real,
    #[serde(default)]
    qd_std: Real,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawFalls {
    friction: Option<Real>,
    #[serde(default = "yes")]
    ground_contact: bool,
    #[serde(default = "yes")]
    stop: bool,
}

impl Default for RawFalls {
    fn default() -> Self {
        RawFalls { friction: None, ground_contact: true, stop: true }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    dir: Option<PathBuf>,
    #[serde(default = "yes")]
    plots: bool,
    #[serde(default = "yes")]
    gif: bool,
    #[serde(default)]
    paper_table: bool,
    #[serde(default = "default_max_trace_mb")]
    max_trace_mb: Real,
}

fn default_max_trace_mb() -> Real {
    1000.0
}

impl Default for RawOutput {
    fn default() -> Self {
        RawOutput {
            dir: None,
            plots: true,
            gif: true,
            paper_table: false,
            max_trace_mb: default_max_trace_mb(),
        }
    }
}

/// What to write after a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Outputs {
    /// Output directory (relative paths are relative to the working directory).
    pub dir: Option<PathBuf>,
    /// Write the PNG plots of figure 5 (a)-(e).
    pub plots: bool,
    /// Write the animated GIF.
    pub gif: bool,
    /// Print the table against the paper's section 5 (and run the other dY1/dt reading).
    pub paper_table: bool,
    /// The largest `trace.csv` a run may write (MB); a run whose trace could be larger is
    /// refused before it starts.
    pub max_trace_mb: Real,
}

/// A parsed, checked scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Its name.
    pub name: String,
    /// The experiment.
    pub spec: ExperimentSpec,
    /// The outputs.
    pub outputs: Outputs,
}

impl Scenario {
    /// The built-in default: the paper's section 5 with the neglected-dY1/dt reading of eq. 32,
    /// which is the one that reproduces the paper's Y1 figures (see `docs/experiments.md`).
    pub fn paper_section5() -> Self {
        let mut spec = ExperimentSpec::paper_section5();
        spec.settings.y1_dot = Y1Dot::Neglect;
        Scenario {
            name: "paper section 5 (triple pendulum)".into(),
            spec,
            outputs: Outputs {
                dir: Some(PathBuf::from("results/section5")),
                plots: true,
                gif: true,
                paper_table: true,
                max_trace_mb: default_max_trace_mb(),
            },
        }
    }

    /// Reads a scenario file of at most [`MAX_SCENARIO_BYTES`].
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = read_capped(path, MAX_SCENARIO_BYTES)?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::parse(&text, &path.display().to_string(), &base)
    }

    /// Parses a scenario from TOML text; `file` names it in errors. A `robot.urdf` path is taken
    /// relative to the working directory.
    pub fn from_str_named(text: &str, file: &str) -> Result<Self, ScenarioError> {
        Self::parse(text, file, Path::new(""))
    }

    /// Parses a scenario from TOML text as if it were a file in `dir` (relative paths in it are
    /// taken relative to `dir`); `file` names it in errors.
    pub fn from_str_in(text: &str, file: &str, dir: &Path) -> Result<Self, ScenarioError> {
        Self::parse(text, file, dir)
    }

    fn parse(text: &str, file: &str, base: &Path) -> Result<Self, ScenarioError> {
        let raw: Raw = toml::from_str(text).map_err(|e| parse_error(text, file, &e))?;
        let cx = Ctx { text, file, base };
        build(raw, &cx)
    }
}

/// The TOML parser's error as a [`ScenarioError::Parse`] at the line of the offending key.
pub(crate) fn parse_error(text: &str, file: &str, e: &toml::de::Error) -> ScenarioError {
    let message = e.message().trim().to_string();
    let mut line = e.span().map_or(0, |s| line_of_offset(text, s.start));
    // the parser's span of an unknown key in a table of an array of tables is the table's
    // header; point at the key itself
    if let Some(name) = message.strip_prefix("unknown field `").and_then(|m| m.split('`').next())
        && let Some(k) = text.lines().enumerate().skip(line.saturating_sub(1)).find_map(|(k, l)| {
            let rest = l.trim_start().strip_prefix(name)?;
            rest.trim_start().starts_with('=').then_some(k + 1)
        })
    {
        line = k;
    }
    ScenarioError::Parse { file: file.to_string(), line, message }
}

/// The largest scenario file read (a scenario is a few kilobytes; an endless source such as
/// `/dev/zero` is refused once it has given this many bytes).
pub const MAX_SCENARIO_BYTES: u64 = 16 << 20;

/// Reads a UTF-8 file through `take(cap + 1)`, so that an endless source stops at the cap.
pub(crate) fn read_capped(path: &Path, cap: u64) -> Result<String, ScenarioError> {
    use std::io::Read;
    let io =
        |e: std::io::Error| ScenarioError::Io { path: path.display().to_string(), message: e.to_string() };
    let f = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    f.take(cap + 1).read_to_end(&mut bytes).map_err(io)?;
    let line =
        |bytes: &[u8], at: usize| bytes[..at.min(bytes.len())].iter().filter(|b| **b == b'\n').count() + 1;
    if bytes.len() as u64 > cap {
        return Err(ScenarioError::Parse {
            file: path.display().to_string(),
            line: line(&bytes, cap as usize),
            message: format!(
                "the file is larger than {cap} bytes (read stopped there); a scenario is a few kilobytes"
            ),
        });
    }
    String::from_utf8(bytes).map_err(|e| ScenarioError::Parse {
        file: path.display().to_string(),
        line: line(e.as_bytes(), e.utf8_error().valid_up_to()),
        message: "the file is not UTF-8 text".into(),
    })
}

pub(crate) struct Ctx<'a> {
    pub(crate) text: &'a str,
    pub(crate) file: &'a str,
    pub(crate) base: &'a Path,
}

impl Ctx<'_> {
    pub(crate) fn invalid(&self, key: &str, reason: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid {
            file: self.file.to_string(),
            key: key.to_string(),
            line: line_of_key(self.text, key),
            reason: reason.into(),
        }
    }
}

/// The 1-based line of a byte offset.
fn line_of_offset(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())].iter().filter(|b| **b == b'\n').count() + 1
}

/// The line of a key path like `commands.y2.segment[1].end` (or of the nearest existing
/// ancestor), from the TOML parser's spans; 0 if nothing matches.
fn line_of_key(text: &str, key: &str) -> usize {
    use toml::de::{DeTable, DeValue};
    let Ok(root) = DeTable::parse(text) else { return 0 };
    let mut best = 0;
    let mut table: Option<&DeTable> = Some(root.get_ref());
    let mut value: Option<&DeValue> = None;
    for part in key.split('.') {
        let (name, index) = match part.find('[') {
            Some(b) => (&part[..b], part[b + 1..part.len() - 1].parse::<usize>().ok()),
            None => (part, None),
        };
        let Some(t) = table.or_else(|| value.and_then(|v| v.as_table())) else { break };
        let Some((k, v)) = t.get_key_value(name) else { break };
        best = line_of_offset(text, k.span().start);
        let mut v = v;
        if let Some(i) = index {
            let Some(item) = v.get_ref().as_array().and_then(|a| a.get(i)) else { break };
            best = line_of_offset(text, item.span().start);
            v = item;
        }
        table = None;
        value = Some(v.get_ref());
    }
    best
}

fn build(raw: Raw, cx: &Ctx) -> Result<Scenario, ScenarioError> {
    // robot
    let r = &raw.robot;
    let sources = [r.model.is_some(), r.chain.is_some(), r.urdf.is_some()].iter().filter(|x| **x).count();
    if sources > 1 {
        return Err(cx.invalid("robot", "give one of robot.model, robot.chain, robot.urdf"));
    }
    if r.stance.is_some() != r.contact.is_some() || (r.stance.is_some() && r.urdf.is_none()) {
        return Err(cx.invalid("robot.stance", "robot.stance and robot.contact go together, with robot.urdf"));
    }
    if r.reduction.is_some() && r.urdf.is_none() {
        return Err(cx.invalid("robot.reduction", "robot.reduction goes with robot.urdf"));
    }
    let mut urdf_support = None;
    let mut geometry = None;
    let model: Model = match (&r.model, &r.chain) {
        _ if r.urdf.is_some() => {
            let path = cx.base.join(r.urdf.as_ref().expect("checked"));
            let options = load_options(r.reduction.as_ref(), cx)?;
            let (m, report) = crate::multibody::urdf::load(&path.to_string_lossy(), &options)
                .map_err(|e| cx.invalid("robot.urdf", format!("{}: {e}", path.display())))?;
            match (&r.stance, r.contact) {
                (Some(link), Some(c)) => {
                    let rr = crate::multibody::reroot::reroot(&m, link, c, &Default::default())
                        .map_err(|e| cx.invalid("robot.stance", e.to_string()))?;
                    urdf_support = Some(rr.model.joint_names()[1].clone());
                    geometry = Some(report.geometry.rerooted(&rr.old_body, &rr.new_x_old));
                    rr.model
                }
                _ => {
                    geometry = Some(report.geometry);
                    m
                }
            }
        }
        (Some(_), Some(_)) => return Err(cx.invalid("robot.chain", "give either robot.model or robot.chain")),
        (Some(m), None) => match m.as_str() {
            "triple-pendulum" => models::triple_pendulum(),
            "double-pendulum" => models::double_pendulum(),
            "four-bar-knee" => crate::balance::robots::four_bar_knee()
                .map_err(|e| cx.invalid("robot.model", e.to_string()))?,
            other => {
                return Err(cx.invalid(
                    "robot.model",
                    format!(
                        "unknown model `{other}` (expected `triple-pendulum`, `double-pendulum` or `four-bar-knee`)"
                    ),
                ));
            }
        },
        (None, Some(c)) => {
            if c.lengths.len() != c.masses.len() || c.lengths.len() < 2 {
                return Err(cx.invalid("robot.chain", "lengths and masses need the same length, at least 2"));
            }
            if c.lengths.iter().chain(&c.masses).any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(cx.invalid("robot.chain", "lengths and masses must be positive"));
            }
            models::upright_chain(&c.lengths, &c.masses)
                .map_err(|e| cx.invalid("robot.chain", e.to_string()))?
        }
        (None, None) => return Err(cx.invalid("robot", "give robot.model, robot.chain or robot.urdf")),
    };
    let n = model.nv();
    if n < 2 {
        return Err(cx.invalid("robot", "the robot needs a support joint and at least one actuated joint"));
    }
    let support = match &r.support {
        Some(s) => {
            if model.joint_index(s).is_err() {
                return Err(cx.invalid("robot.support", format!("no joint `{s}` in the model")));
            }
            s.clone()
        }
        None => urdf_support.unwrap_or_else(|| model.joint_names_in_order()[0].clone()),
    };
    let independent = independent_joints(&model, &support, r.independent.as_deref(), cx)?;
    // the actuated joints: every joint but the support of a tree, the independent ones of a
    // mechanism with loops
    let na = if independent.is_empty() { n - 1 } else { independent.len() };
    let state = |key: &str, v: &Option<RawState>| -> Result<Vec<Real>, ScenarioError> {
        match v {
            None => Ok(vec![0.0; n]),
            Some(RawState::List(v)) if v.len() == n && v.iter().all(|x| x.is_finite()) => Ok(v.clone()),
            Some(RawState::List(v)) => Err(cx.invalid(
                key,
                format!(
                    "expected {n} finite values, one per joint ({}), got {}",
                    model.joint_names_in_order().join(", "),
                    v.len()
                ),
            )),
            Some(RawState::Named(map)) => {
                let mut out = vec![0.0; n];
                for (name, x) in map {
                    let k = model.joint_index(name).map_err(|_| {
                        cx.invalid(
                            &format!("{key}.{name}"),
                            format!(
                                "no joint `{name}` (joints: {})",
                                model.joint_names_in_order().join(", ")
                            ),
                        )
                    })?;
                    if !x.is_finite() {
                        return Err(cx.invalid(&format!("{key}.{name}"), "must be finite"));
                    }
                    out[k] = *x;
                }
                Ok(out)
            }
        }
    };
    let mut q0 = state("robot.q0", &r.q0)?;
    let qd0 = state("robot.qd0", &r.qd0)?;
    if r.balanced_start {
        crate::balance::experiment::balance_support_angle(&model, &support, &mut q0)
            .map_err(|e| cx.invalid("robot.balanced_start", e.to_string()))?;
    }
    if let Some(l) = &r.effort_limits
        && (l.len() != na || l.iter().any(|x| x.is_nan() || *x <= 0.0))
    {
        return Err(cx.invalid(
            "robot.effort_limits",
            format!("expected {na} positive values, one per actuated joint"),
        ));
    }
    let model_error = match &r.model_error {
        None => None,
        Some(e) => {
            if !(e.mass_scale.len() == 1 || e.mass_scale.len() == n) {
                return Err(cx.invalid(
                    "robot.model_error.mass_scale",
                    format!("expected 1 or {n} factors, got {}", e.mass_scale.len()),
                ));
            }
            if e.mass_scale.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(cx.invalid("robot.model_error.mass_scale", "factors must be positive"));
            }
            if !(e.length_scale.is_finite() && e.length_scale > 0.0) {
                return Err(cx.invalid("robot.model_error.length_scale", "must be positive"));
            }
            Some(ModelError { mass_scale: e.mass_scale.clone(), length_scale: e.length_scale })
        }
    };
    // mapping
    let matrix = |key: &str, rows: &Vec<Vec<Real>>| -> Result<DMatrix<Real>, ScenarioError> {
        if rows.len() != na || rows.iter().any(|r| r.len() != na) {
            return Err(cx.invalid(key, format!("G must be {na} x {na} (rows over the actuated joints)")));
        }
        if rows.iter().flatten().any(|x| !x.is_finite()) {
            return Err(cx.invalid(key, "non-finite entry"));
        }
        let flat: Vec<Real> = rows.iter().flatten().copied().collect();
        let g = DMatrix::from_row_slice(na, na, &flat);
        // the controller's own test: a reciprocal condition number, which does not depend on
        // G's scale (G = 1e-7 I is as regular as I)
        crate::balance::Mapping::new(g.clone()).map_err(|e| cx.invalid(key, e.to_string()))?;
        Ok(g)
    };
    let g = match &raw.mapping.g {
        Some(rows) => matrix("mapping.g", rows)?,
        None => DMatrix::identity(na, na),
    };
    let mut schedule = Vec::new();
    let mut last = Real::NEG_INFINITY;
    for (k, s) in raw.mapping.switch.iter().enumerate() {
        let key = format!("mapping.switch[{k}]");
        if !(s.t.is_finite() && s.t >= 0.0 && s.t >= last) {
            return Err(cx.invalid(&format!("{key}.t"), "switch times must be non-negative and increasing"));
        }
        last = s.t;
        schedule.push(MappingSwitch { t: s.t, g: matrix(&format!("{key}.g"), &s.g)? });
    }
    // commands
    let y2c = command(&raw.commands.y2, "commands.y2", cx)?;
    if raw.commands.y3.len() > na - 1 {
        return Err(cx.invalid("commands.y3", format!("the robot has {} y3 coordinate(s)", na - 1)));
    }
    let mut y3c = Vec::new();
    for k in 0..na - 1 {
        y3c.push(match raw.commands.y3.get(k) {
            Some(c) => command(c, &format!("commands.y3[{k}]"), cx)?,
            None => Command::hold(0.0),
        });
    }
    // controller
    let c = &raw.controller;
    let mut settings = Settings::default();
    let law = match c.kind.as_deref() {
        None | Some("featherstone") => {
            if c.lqr.is_some() {
                return Err(cx.invalid("controller.lqr", "the LQR weights go with controller.kind = \"lqr\""));
            }
            ControlLaw::Featherstone
        }
        Some("lqr") => {
            let featherstone_keys = [
                ("p", c.p.is_some()),
                ("poles", c.poles.is_some()),
                ("feedforward", c.feedforward.is_some()),
                ("y1dot", c.y1dot.is_some()),
                ("y3_poles", c.y3_poles.is_some()),
                ("y3_filter", c.y3_filter.is_some()),
            ];
            if let Some((key, _)) = featherstone_keys.iter().find(|(_, set)| *set) {
                return Err(cx.invalid(
                    &format!("controller.{key}"),
                    "a setting of the featherstone controller; the LQR takes controller.lqr.q_position, q_velocity, r",
                ));
            }
            let l = c.lqr.as_ref();
            let mut w = LqrWeights::default();
            let n = model.nv();
            for (key, raw_w, len, slot) in [
                ("q_position", l.and_then(|l| l.q_position.as_ref()), n, &mut w.q_position),
                ("q_velocity", l.and_then(|l| l.q_velocity.as_ref()), n, &mut w.q_velocity),
                ("r", l.and_then(|l| l.r.as_ref()), na, &mut w.r),
            ] {
                let Some(raw_w) = raw_w else { continue };
                let v = raw_w.to_vec();
                let what = if key == "r" { "actuated joint" } else { "joint, support first" };
                if !(v.len() == 1 || v.len() == len) {
                    return Err(cx.invalid(
                        &format!("controller.lqr.{key}"),
                        format!("expected one weight or {len} (one per {what}), got {}", v.len()),
                    ));
                }
                let positive = key == "r";
                if v.iter().any(|x| !(x.is_finite() && (*x > 0.0 || (!positive && *x == 0.0)))) {
                    let need = if positive { "positive" } else { "non-negative" };
                    return Err(
                        cx.invalid(&format!("controller.lqr.{key}"), format!("weights must be {need}"))
                    );
                }
                *slot = v;
            }
            if let Some(d) = l.and_then(|l| l.relinearize) {
                if !(d.is_finite() && d > 0.0) {
                    return Err(cx.invalid(
                        "controller.lqr.relinearize",
                        format!("must be a positive distance, got {d}"),
                    ));
                }
                w.relinearize = Some(d);
            }
            if raw.simulation.compare_without_feedforward == Some(true) {
                return Err(cx.invalid(
                    "simulation.compare_without_feedforward",
                    "the run without feed-forward is a comparison for the featherstone controller",
                ));
            }
            if raw.output.paper_table {
                return Err(cx.invalid(
                    "output.paper_table",
                    "the paper's table compares readings of the featherstone controller's eq. 32",
                ));
            }
            if model.constraint_rows() > 0 {
                return Err(cx.invalid("controller.kind", "the LQR controller supports kinematic trees only"));
            }
            ControlLaw::Lqr(w)
        }
        Some(other) => {
            return Err(cx.invalid(
                "controller.kind",
                format!("unknown controller kind `{other}`: expected \"featherstone\" or \"lqr\""),
            ));
        }
    };
    let lqr = matches!(law, ControlLaw::Lqr(_));
    match (c.p, &c.poles) {
        (Some(_), Some(_)) => {
            return Err(cx.invalid("controller.poles", "give either controller.p or controller.poles"));
        }
        (Some(p), None) => {
            if !(p.is_finite() && p > 0.0) {
                return Err(cx.invalid("controller.p", format!("must be positive, got {p}")));
            }
            settings.poles = Poles::Repeated(p);
        }
        (None, Some(poles)) => {
            if poles.len() != 4 {
                return Err(cx.invalid("controller.poles", "expected four poles [re, im]"));
            }
            let z: Vec<Complex<Real>> = poles.iter().map(|p| Complex::new(p[0], p[1])).collect();
            let poles = Poles::Four([z[0], z[1], z[2], z[3]]);
            poles.polynomial().map_err(|e| cx.invalid("controller.poles", e.to_string()))?;
            settings.poles = poles;
        }
        (None, None) => {}
    }
    if let Some(f) = c.feedforward {
        settings.feedforward = match f {
            RawFeedForward::None => FeedForward::None,
            RawFeedForward::Ramp => FeedForward::Ramp,
            RawFeedForward::Parabola => FeedForward::Parabola,
            RawFeedForward::Paper => FeedForward::Paper,
        };
    }
    if let Some(y) = c.y1dot {
        settings.y1_dot = match y {
            RawY1Dot::Exact => Y1Dot::Exact,
            RawY1Dot::Neglect => Y1Dot::Neglect,
        };
    }
    if let Some(p) = c.y3_poles {
        if p.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(cx.invalid("controller.y3_poles", "must be positive"));
        }
        settings.y3_poles = p;
    }
    let s = &raw.simulation;
    if let Some(tf) = c.y3_filter {
        if !(tf.is_finite() && tf > 0.0) {
            return Err(cx.invalid("controller.y3_filter", "the time constant must be positive"));
        }
        settings.y3_filter = Some(LowPass { time_constant: tf, sample_period: s.dt });
    }
    // simulation
    if !(s.dt.is_finite() && s.dt > 0.0 && s.dt <= 0.1) {
        return Err(cx.invalid("simulation.dt", format!("must be in (0, 0.1] s, got {}", s.dt)));
    }
    if !(s.duration.is_finite() && s.duration > 0.0 && s.duration / s.dt <= 1e8) {
        return Err(cx.invalid(
            "simulation.duration",
            format!("must be positive and at most 1e8 steps, got {}", s.duration),
        ));
    }
    let control = match s.control_rate {
        None => ControlMode::Continuous,
        Some(rate) => {
            let k = 1.0 / (rate * s.dt);
            if !(rate.is_finite() && rate > 0.0) || (k - k.round()).abs() > 1e-6 * k || k.round() < 1.0 {
                return Err(cx.invalid(
                    "simulation.control_rate",
                    format!(
                        "the control period must be a whole number of steps of {} s, got {rate} Hz",
                        s.dt
                    ),
                ));
            }
            ControlMode::ZeroOrderHold { rate }
        }
    };
    let noise = match &s.noise {
        None => None,
        Some(nz) => {
            if !(nz.q_std.is_finite() && nz.q_std >= 0.0 && nz.qd_std.is_finite() && nz.qd_std >= 0.0) {
                return Err(cx.invalid("simulation.noise", "standard deviations must be non-negative"));
            }
            Some(SensorNoise { seed: nz.seed, q_std: nz.q_std, qd_std: nz.qd_std })
        }
    };
    if s.record_every == 0 {
        return Err(cx.invalid("simulation.record_every", "must be at least 1"));
    }
    let f = &raw.falls;
    if let Some(mu) = f.friction
        && !(mu.is_finite() && mu >= 0.0)
    {
        return Err(cx.invalid("falls.friction", "must be non-negative"));
    }
    let spec = ExperimentSpec {
        model,
        support,
        g,
        schedule,
        y2c,
        y3c,
        settings,
        law,
        dt: s.dt,
        duration: s.duration,
        control,
        effort_limits: r.effort_limits.clone(),
        noise,
        model_error,
        falls: FallCriteria {
            friction: f.friction,
            ground_contact: f.ground_contact,
            stop: f.stop,
            ..Default::default()
        },
        q0,
        qd0,
        record_every: s.record_every,
        compare_without_feedforward: s.compare_without_feedforward.unwrap_or(!lqr),
        geometry,
        independent,
        limits: match s.joint_limits {
            RawLimits::Enforce => LimitMode::Enforce,
            RawLimits::Position => LimitMode::PositionOnly,
            RawLimits::Ignore => LimitMode::Ignore,
        },
    };
    let o = &raw.output;
    if !(o.max_trace_mb.is_finite() && o.max_trace_mb > 0.0) {
        return Err(cx.invalid(
            "output.max_trace_mb",
            format!("must be a positive number of MB, got {}", o.max_trace_mb),
        ));
    }
    Ok(Scenario {
        name: raw.name.unwrap_or_else(|| "scenario".into()),
        spec,
        outputs: Outputs {
            dir: o.dir.clone(),
            plots: o.plots,
            gif: o.gif,
            paper_table: o.paper_table,
            max_trace_mb: o.max_trace_mb,
        },
    })
}

pub(crate) fn load_options(
    raw: Option<&RawReduction>,
    cx: &Ctx,
) -> Result<crate::multibody::urdf::LoadOptions, ScenarioError> {
    let mut o = crate::multibody::urdf::LoadOptions::default();
    let Some(r) = raw else { return Ok(o) };
    if let Some(p) = &r.plane {
        o.plane = p.parse().map_err(|e: String| cx.invalid("robot.reduction.plane", e))?;
    }
    o.lock_nonplanar = r.lock_nonplanar;
    o.floating_base = r.floating_base;
    for (name, v) in &r.locks {
        if !v.is_finite() {
            return Err(cx.invalid(&format!("robot.reduction.locks.{name}"), "must be finite"));
        }
        o.locks.push((name.clone(), *v));
    }
    if let Some(t) = r.tolerance {
        if !(t > 0.0 && t <= 0.1) {
            return Err(cx.invalid("robot.reduction.tolerance", "must be in (0, 0.1] (the sine of an angle)"));
        }
        o.tolerance = t;
    }
    o.repair_inertia = r.repair_inertia;
    o.lock_massless = r.lock_massless;
    for (key, value) in [
        ("max_depth", r.max_depth.map(|v| v as u64)),
        ("max_file_size", r.max_file_size),
        ("max_mesh_size", r.max_mesh_size),
    ] {
        if value == Some(0) {
            return Err(cx.invalid(&format!("robot.reduction.{key}"), "must be positive"));
        }
    }
    if let Some(v) = r.max_depth {
        o.max_depth = v;
    }
    if let Some(v) = r.max_file_size {
        o.max_file_size = v;
    }
    if let Some(v) = r.max_mesh_size {
        o.max_mesh_size = v;
    }
    if let Some(d) = r.density {
        if !(d.is_finite() && d > 0.0) {
            return Err(cx.invalid("robot.reduction.density", "must be positive"));
        }
        o.density = Some(d);
    }
    o.mesh_dirs = r.mesh_dirs.iter().map(|d| cx.base.join(d)).collect();
    Ok(o)
}

/// `robot.independent`: required for a model with loop joints or couplings (as many tree joints
/// as its degrees of freedom minus the support's, not the support, no repeats), an error for a
/// tree.
fn independent_joints(
    model: &Model,
    support: &str,
    list: Option<&[String]>,
    cx: &Ctx,
) -> Result<Vec<String>, ScenarioError> {
    const KEY: &str = "robot.independent";
    let (n, rows) = (model.nv(), model.constraint_rows());
    let Some(list) = list else {
        if rows > 0 {
            return Err(cx.invalid(
                KEY,
                format!(
                    "the robot has loop joints ({rows} constraint rows): name its {} independent actuated joint(s) in robot.independent",
                    n.saturating_sub(rows + 1)
                ),
            ));
        }
        return Ok(Vec::new());
    };
    if rows == 0 {
        return Err(cx.invalid(KEY, "only for a robot with loop joints; this one is a kinematic tree"));
    }
    let expected = n.saturating_sub(rows + 1);
    if list.len() != expected || expected == 0 {
        return Err(cx.invalid(
            KEY,
            format!(
                "expected {expected} joint(s) ({n} joints, {rows} constraint rows, minus the support), got {}",
                list.len()
            ),
        ));
    }
    for (k, name) in list.iter().enumerate() {
        if model.joint_index(name).is_err() {
            return Err(cx.invalid(KEY, format!("no joint `{name}` in the model")));
        }
        if name == support {
            return Err(cx.invalid(KEY, format!("`{name}` is the passive support joint")));
        }
        if list[..k].contains(name) {
            return Err(cx.invalid(KEY, format!("`{name}` is named twice")));
        }
    }
    Ok(list.to_vec())
}

fn command(raw: &RawCommand, key: &str, cx: &Ctx) -> Result<Command, ScenarioError> {
    if !raw.initial.is_finite() {
        return Err(cx.invalid(&format!("{key}.initial"), "must be finite"));
    }
    let segments: Vec<Segment> = raw
        .segment
        .iter()
        .map(|s| match s {
            RawSegment::Hold { start, end, value } => {
                Segment::new(*start, *end, Shape::Hold { value: *value })
            }
            RawSegment::Step { at, value } => Segment::new(*at, *at, Shape::Step { value: *value }),
            RawSegment::Ramp { start, end, from, to } => {
                Segment::new(*start, *end, Shape::Ramp { from: *from, to: *to })
            }
            RawSegment::Sine { start, end, offset, amplitude, period, phase } => Segment::new(
                *start,
                *end,
                Shape::Sine { offset: *offset, amplitude: *amplitude, period: *period, phase: *phase },
            ),
            RawSegment::Smooth { start, end, from, to, order } => Segment::new(
                *start,
                *end,
                Shape::Smooth {
                    from: *from,
                    to: *to,
                    smoothness: match order {
                        RawSmoothness::Cubic => Smoothness::Cubic,
                        RawSmoothness::Quintic => Smoothness::Quintic,
                        RawSmoothness::Septic => Smoothness::Septic,
                    },
                },
            ),
            RawSegment::Polynomial { start, end, coefficients } => {
                Segment::new(*start, *end, Shape::Polynomial { coefficients: coefficients.clone() })
            }
        })
        .collect();
    Command::new(raw.initial, segments).map_err(|e| {
        let index = e.command_segment().unwrap_or(0);
        cx.invalid(&format!("{key}.segment[{index}]"), e.to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_of_nested_key() {
        let text = "a = 1\n[simulation]\ndt = -1.0\n[[commands.y2.segment]]\nkind = \"step\"\nat = 1\nvalue = 2\n[[commands.y2.segment]]\nkind = \"step\"\nat = 0\nvalue = 2\n";
        assert_eq!(line_of_key(text, "simulation.dt"), 3);
        assert_eq!(line_of_key(text, "commands.y2.segment[1]"), 8, "the table header");
        assert_eq!(line_of_key(text, "commands.y2.segment[0]"), 4);
        assert_eq!(line_of_key(text, "nothing.here"), 0);
    }
}
