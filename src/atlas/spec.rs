//! Atlas spec files: which robot, which poses and which designs an atlas maps, in TOML.
//!
//! Errors are those of scenario files ([`ScenarioError`]): a structural error (unknown key,
//! wrong type, bad syntax) with the parser's line, a value that parses but makes no sense with
//! its key path and line.
//!
//! ```toml
//! name = "triple pendulum"
//! [robot]
//! model = "triple-pendulum"     # or "double-pendulum", [robot.chain], robot.urdf
//! [sample]
//! kind = "grid"                 # or "halton" with count and seed
//! [[sample.axis]]
//! joint = "q2"
//! lo = -2.0
//! hi = 2.0
//! count = 81
//! [[design]]                    # any number; none: the robot as given
//! name = "light tip"
//! mass_scale = [1.0, 1.0, 0.5]
//! ```
//!
//! See `scenarios/triple_pendulum_atlas.toml` and `docs/atlas.md` for every key.

use crate::balance::atlas::{Atlas, Axis, Design, Sampling, design_model};
use crate::balance::{BalanceSystem, Mapping};
use crate::multibody::geometry::RobotGeometry;
use crate::multibody::{Model, Real, models};
use crate::scenario::{
    Ctx, MAX_SCENARIO_BYTES, RawReduction, ScenarioError, load_options, parse_error, read_capped,
};
use nalgebra::DMatrix;
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct Raw {
    name: Option<String>,
    robot: RawRobot,
    #[serde(default)]
    mapping: RawMapping,
    sample: RawSample,
    #[serde(default)]
    flags: RawFlags,
    #[serde(default)]
    design: Vec<RawDesign>,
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
    q0: Option<Vec<Real>>,
    reduction: Option<RawReduction>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawChain {
    lengths: Vec<Real>,
    masses: Vec<Real>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawMapping {
    g: Option<Vec<Vec<Real>>>,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum RawKind {
    Grid,
    Halton,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSample {
    kind: RawKind,
    count: Option<usize>,
    seed: Option<u64>,
    axis: Vec<RawAxis>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawAxis {
    joint: String,
    lo: Real,
    hi: Real,
    count: Option<usize>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawFlags {
    #[serde(default = "default_bad_gv")]
    bad_gv: Real,
}

fn default_bad_gv() -> Real {
    0.01
}

impl Default for RawFlags {
    fn default() -> Self {
        RawFlags { bad_gv: default_bad_gv() }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawDesign {
    name: Option<String>,
    mass_scale: Option<Vec<Real>>,
    inertia_scale: Option<Vec<Real>>,
    length_scale: Option<Real>,
    g: Option<Vec<Vec<Real>>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    dir: Option<PathBuf>,
    #[serde(default = "yes")]
    plots: bool,
    #[serde(default = "yes")]
    progress: bool,
}

fn yes() -> bool {
    true
}

impl Default for RawOutput {
    fn default() -> Self {
        RawOutput { dir: None, plots: true, progress: true }
    }
}

/// The largest grid axis count (a 2-D slice of 4096 x 4096 cells is already a large image).
pub const MAX_AXIS_COUNT: usize = 1 << 20;

/// A parsed, checked atlas spec.
#[derive(Clone, Debug)]
pub struct AtlasSpec {
    /// Its name.
    pub name: String,
    /// The atlas (designs and poses).
    pub atlas: Atlas,
    /// Output directory (relative paths are relative to the working directory).
    pub dir: Option<PathBuf>,
    /// Write the heat maps.
    pub plots: bool,
    /// Show a progress bar on a terminal.
    pub progress: bool,
    /// The spec's text, which the shards of one run share (their summaries carry its hash).
    pub text: String,
}

/// A spec file of at most [`MAX_SCENARIO_BYTES`]: its text, its name for errors and its
/// directory (where its relative paths start).
pub(crate) fn read_spec(path: &Path) -> Result<(String, String, PathBuf), ScenarioError> {
    let text = read_capped(path, MAX_SCENARIO_BYTES)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Ok((text, path.display().to_string(), base))
}

impl AtlasSpec {
    /// Reads a spec file of at most [`MAX_SCENARIO_BYTES`]; a `robot.urdf` path is relative to
    /// the file's directory.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let (text, file, base) = read_spec(path)?;
        Self::parse(&text, &file, &base)
    }

    /// Parses a spec from TOML text; `file` names it in errors, relative paths are relative to
    /// `dir`.
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<Self, ScenarioError> {
        let raw: Raw = toml::from_str(text).map_err(|e| parse_error(text, file, &e))?;
        let cx = Ctx { text, file, base: dir };
        build(raw, &cx, text)
    }
}

fn robot(r: &RawRobot, cx: &Ctx) -> Result<(Model, Option<String>, Option<RobotGeometry>), ScenarioError> {
    let sources = [r.model.is_some(), r.chain.is_some(), r.urdf.is_some()].iter().filter(|x| **x).count();
    if sources != 1 {
        return Err(cx.invalid("robot", "give one of robot.model, robot.chain, robot.urdf"));
    }
    if r.stance.is_some() != r.contact.is_some() || (r.stance.is_some() && r.urdf.is_none()) {
        return Err(cx.invalid("robot.stance", "robot.stance and robot.contact go together, with robot.urdf"));
    }
    if r.reduction.is_some() && r.urdf.is_none() {
        return Err(cx.invalid("robot.reduction", "robot.reduction goes with robot.urdf"));
    }
    if let Some(u) = &r.urdf {
        let path = cx.base.join(u);
        let options = load_options(r.reduction.as_ref(), cx)?;
        let (m, report) = crate::multibody::urdf::load(&path.to_string_lossy(), &options)
            .map_err(|e| cx.invalid("robot.urdf", format!("{}: {e}", path.display())))?;
        return Ok(match (&r.stance, r.contact) {
            (Some(link), Some(c)) => {
                let rr = crate::multibody::reroot::reroot(&m, link, c, &Default::default())
                    .map_err(|e| cx.invalid("robot.stance", e.to_string()))?;
                let support = rr.model.joint_names()[1].clone();
                let geometry = report.geometry.rerooted(&rr.old_body, &rr.new_x_old);
                (rr.model, Some(support), Some(geometry))
            }
            _ => (m, None, Some(report.geometry)),
        });
    }
    if let Some(m) = &r.model {
        let model = match m.as_str() {
            "triple-pendulum" => models::triple_pendulum(),
            "double-pendulum" => models::double_pendulum(),
            other => {
                return Err(cx.invalid(
                    "robot.model",
                    format!("unknown model `{other}` (expected `triple-pendulum` or `double-pendulum`)"),
                ));
            }
        };
        return Ok((model, None, None));
    }
    let c = r.chain.as_ref().expect("one source");
    if c.lengths.len() != c.masses.len() || c.lengths.len() < 2 {
        return Err(cx.invalid("robot.chain", "lengths and masses need the same length, at least 2"));
    }
    if c.lengths.iter().chain(&c.masses).any(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(cx.invalid("robot.chain", "lengths and masses must be positive"));
    }
    let model =
        models::upright_chain(&c.lengths, &c.masses).map_err(|e| cx.invalid("robot.chain", e.to_string()))?;
    Ok((model, None, None))
}

fn matrix(key: &str, rows: &[Vec<Real>], na: usize, cx: &Ctx) -> Result<Mapping, ScenarioError> {
    if rows.len() != na || rows.iter().any(|r| r.len() != na) {
        return Err(cx.invalid(key, format!("G must be {na} x {na} (rows over the actuated joints)")));
    }
    if rows.iter().flatten().any(|x| !x.is_finite()) {
        return Err(cx.invalid(key, "non-finite entry"));
    }
    let flat: Vec<Real> = rows.iter().flatten().copied().collect();
    Mapping::new(DMatrix::from_row_slice(na, na, &flat)).map_err(|e| cx.invalid(key, e.to_string()))
}

fn build(raw: Raw, cx: &Ctx, text: &str) -> Result<AtlasSpec, ScenarioError> {
    let r = &raw.robot;
    let (model, rerooted_support, geometry) = robot(r, cx)?;
    let n = model.nv();
    if n < 2 {
        return Err(cx.invalid("robot", "the robot needs a support joint and at least one actuated joint"));
    }
    if model.constraint_rows() > 0 {
        return Err(cx.invalid("robot", "mechanisms with kinematic loops are not mapped yet"));
    }
    let support = match &r.support {
        Some(s) => {
            if model.joint_index(s).is_err() {
                return Err(cx.invalid("robot.support", format!("no joint `{s}` in the model")));
            }
            s.clone()
        }
        None => rerooted_support.unwrap_or_else(|| model.joint_names_in_order()[0].clone()),
    };
    let joints = model.joint_names_in_order();
    let q0 = match &r.q0 {
        None => vec![0.0; n],
        Some(v) if v.len() == n && v.iter().all(|x| x.is_finite()) => v.clone(),
        Some(v) => {
            return Err(cx.invalid(
                "robot.q0",
                format!("expected {n} finite values, one per joint ({}), got {}", joints.join(", "), v.len()),
            ));
        }
    };
    let na = n - 1;
    let base_g = match &raw.mapping.g {
        Some(rows) => matrix("mapping.g", rows, na, cx)?,
        None => Mapping::identity(na).map_err(|e| cx.invalid("mapping.g", e.to_string()))?,
    };
    // the system checks the support (a revolute joint on the base, an ancestor of every body)
    let check = BalanceSystem::new(&model, &support, base_g.clone());
    let key = if r.support.is_some() { "robot.support" } else { "robot" };
    let sys0 = check.map_err(|e| cx.invalid(key, e.to_string()))?;
    // sampling
    let s = &raw.sample;
    if s.axis.is_empty() {
        return Err(cx.invalid("sample.axis", "name at least one joint to sample"));
    }
    let mut axes = Vec::new();
    for (k, a) in s.axis.iter().enumerate() {
        let key = format!("sample.axis[{k}]");
        let index = model.joint_index(&a.joint).map_err(|_| {
            cx.invalid(
                &format!("{key}.joint"),
                format!("no joint `{}` (joints: {})", a.joint, joints.join(", ")),
            )
        })?;
        if a.joint == support {
            return Err(cx.invalid(
                &format!("{key}.joint"),
                format!("`{}` is the support joint, whose angle the atlas solves", a.joint),
            ));
        }
        if axes.iter().any(|b: &Axis| b.index == index) {
            return Err(cx.invalid(&format!("{key}.joint"), format!("`{}` is sampled twice", a.joint)));
        }
        if !(a.lo.is_finite() && a.hi.is_finite() && a.lo <= a.hi && (a.hi - a.lo).is_finite()) {
            return Err(cx.invalid(&format!("{key}.hi"), "the bounds must be finite with lo <= hi"));
        }
        let count = match (s.kind, a.count) {
            (RawKind::Grid, Some(c)) if (1..=MAX_AXIS_COUNT).contains(&c) => c,
            (RawKind::Grid, Some(_)) => {
                return Err(cx.invalid(&format!("{key}.count"), format!("must be in 1..={MAX_AXIS_COUNT}")));
            }
            (RawKind::Grid, None) => return Err(cx.invalid(&key, "a grid axis needs a count")),
            (RawKind::Halton, Some(_)) => {
                return Err(cx.invalid(&format!("{key}.count"), "Halton sampling takes one sample.count"));
            }
            (RawKind::Halton, None) => 1,
        };
        axes.push(Axis { joint: a.joint.clone(), index, lo: a.lo, hi: a.hi, count });
    }
    let sampling = match s.kind {
        RawKind::Grid => {
            if s.count.is_some() || s.seed.is_some() {
                let key = if s.count.is_some() { "sample.count" } else { "sample.seed" };
                return Err(
                    cx.invalid(key, "a grid takes the counts of its axes (count and seed are for halton)")
                );
            }
            Sampling::Grid { axes }
        }
        RawKind::Halton => {
            let Some(count) = s.count else {
                return Err(cx.invalid("sample", "Halton sampling needs sample.count"));
            };
            Sampling::Halton { axes, count, seed: s.seed.unwrap_or(0) }
        }
    };
    sampling.check().map_err(|e| cx.invalid("sample", e.to_string()))?;
    if !(raw.flags.bad_gv.is_finite() && raw.flags.bad_gv >= 0.0) {
        return Err(cx.invalid("flags.bad_gv", "must be a non-negative velocity gain (m/rad)"));
    }
    // designs
    let make = |name: &str, sys: BalanceSystem| match &geometry {
        // links without shapes take part through their skeleton
        Some(g) => Design::with_geometry(name, sys, &g.for_contact(&model, 0.0)),
        None => Design::new(name, sys),
    };
    let mut designs = Vec::new();
    if raw.design.is_empty() {
        designs.push(make("base", sys0));
    }
    for (k, d) in raw.design.iter().enumerate() {
        let key = format!("design[{k}]");
        let name = d.name.clone().unwrap_or_else(|| format!("design{k}"));
        if designs.iter().any(|x: &Design| x.name == name) {
            return Err(cx.invalid(&format!("{key}.name"), format!("design `{name}` is named twice")));
        }
        let ms = d.mass_scale.as_deref().unwrap_or(&[1.0]);
        let is = d.inertia_scale.as_deref().unwrap_or(&[1.0]);
        let ls = d.length_scale.unwrap_or(1.0);
        let m = design_model(&model, ms, is, ls).map_err(|e| {
            let field = match e.to_string() {
                s if s.contains("inertia_scale") => "inertia_scale",
                s if s.contains("mass_scale") => "mass_scale",
                _ => "length_scale",
            };
            cx.invalid(&format!("{key}.{field}"), e.to_string())
        })?;
        let g = match &d.g {
            Some(rows) => matrix(&format!("{key}.g"), rows, na, cx)?,
            None => base_g.clone(),
        };
        let sys = BalanceSystem::new(&m, &support, g).map_err(|e| cx.invalid(&key, e.to_string()))?;
        designs.push(make(&name, sys));
    }
    let atlas = Atlas::new(designs, sampling, q0, raw.flags.bad_gv)
        .map_err(|e| cx.invalid("sample", e.to_string()))?;
    Ok(AtlasSpec {
        name: raw.name.unwrap_or_else(|| "atlas".into()),
        atlas,
        dir: raw.output.dir,
        plots: raw.output.plots,
        progress: raw.output.progress,
        text: text.to_string(),
    })
}
