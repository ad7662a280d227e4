//! URDF -> [`ModelBuilder`]: the reduction of a 3-D robot description to its plane.
//!
//! A URDF robot moves in a plane with unit normal `n` when, at the reference configuration
//! (every moving joint at 0, every locked joint at its lock value), every revolute axis is
//! parallel to `n` and every prismatic axis is perpendicular to it: rotations about `n` keep
//! both properties, so they hold at every configuration. The planar frame follows DESIGN.md:
//! unit vectors `e_x`, `e_y` in the plane with `e_x x e_y = n`, `e_y` the projection of the
//! world's up direction (+z, against URDF gravity) when it has one. A joint whose world axis is
//! `-n` turns clockwise in that frame and becomes
//! [`JointType::RevoluteCw`](crate::JointType::RevoluteCw), so that q in the model is q in the URDF.
//!
//! The loader follows these steps, each in the module named after it:
//!
//! 1. read the text (`read.rs`): the size and depth caps (`limits.rs`); refuse xacro; pre-pass
//!    over the XML (`xml.rs`) for named errors, the presence of `<limit>` / `<inertial>` and the
//!    `<loop_joint>` elements; urdf-rs on the pre-pass's sanitised copy for the rest;
//! 2. check the tree (`read.rs`): every joint's parent and child exist, no link has two parents,
//!    exactly one root, every link reachable from it (else a cycle);
//! 3. check every inertial (finite, non-negative mass, symmetric positive semi-definite tensor,
//!    repaired on request by `repair.rs`), every joint (axis, limits, dynamics, mimic) and every
//!    lock (`read.rs`);
//! 4. world poses of every link at the reference configuration, depth first (`read.rs`,
//!    O(links));
//! 5. the plane (`plane.rs`): forced, or detected as the direction shared by the most revolute
//!    axes (ties: sagittal x-z first, then y-z, then x-y), or from the prismatic axes;
//! 6. classify every joint (`classify.rs`): moving in the plane, welded (fixed or locked),
//!    floating base, or not planar (an error naming the joint, unless `lock_nonplanar`); drop
//!    the mimics of joints that do not move;
//! 7. the planar frame of every link (`build.rs`): its origin projected onto the plane and the
//!    angle of its x axis there; the inertial rotated into world axes (`R I R^T`), mass, planar
//!    centre of mass, and `n^T I n` about the centre of mass;
//! 8. the link shapes (`build.rs` with `geometry.rs`), mass properties from them where a link has
//!    no inertial and a density is given; then every moving joint whose subtree has no mass is
//!    refused (`classify.rs`), or with `lock_massless` locked and the robot loaded again;
//! 9. the builder (`build.rs`), depth first from the root: fixed joints weld (the child stays a
//!    frame), planar and floating root joints give three joints x, y, theta;
//! 10. mimic joints become couplings `q_j = a q_i + b` and `<loop_joint>` elements loop joints
//!     (`build.rs`: `ModelBuilder::add_coupling`, `ModelBuilder::add_loop_joint`), both closed by
//!     the loop projection of [`crate::loops`]; last the [`Report`] (`build.rs`).
//!
//! Cost: O(size of the file + links log links).

mod build;
mod classify;
mod limits;
mod plane;
mod read;
mod repair;
pub mod xml;

use crate::builder::ModelBuilder;
use crate::error::{Error, Result};
use crate::geometry::RobotGeometry;
use crate::model::Model;
use crate::spatial::{Real, Transform};
use nalgebra::Vector3;
pub use plane::{Plane, PlaneChoice};
use std::collections::HashMap;
use std::path::PathBuf;
pub use xml::{LoopJointKind, RawLoopJoint};

/// Options of [`load`].
#[derive(Clone, Debug)]
pub struct LoadOptions {
    /// The plane (default: detected).
    pub plane: PlaneChoice,
    /// Joints locked at the given values (radians or metres); they become fixed.
    pub locks: Vec<(String, Real)>,
    /// Lock every joint that does not move in the plane at 0 instead of failing.
    pub lock_nonplanar: bool,
    /// Give the root link a 3-DoF planar floating base even when the file welds it to the world.
    pub floating_base: bool,
    /// Gravity in URDF world coordinates (default `[0, 0, -9.81]`).
    pub gravity: [Real; 3],
    /// Areal density (kg/m^2) for the mass properties of links without `<inertial>`.
    pub density: Option<Real>,
    /// Tolerance on the alignment of joint axes with the plane (sine of the angle).
    pub tolerance: Real,
    /// Extra directories in which to look for meshes.
    pub mesh_dirs: Vec<PathBuf>,
    /// Whether to read mesh files at all.
    pub read_meshes: bool,
    /// The deepest nesting of XML elements accepted (`--max-depth`; a URDF nests 5 or 6 deep).
    pub max_depth: usize,
    /// The largest URDF file or text accepted, in bytes (`--max-file-size`).
    pub max_file_size: u64,
    /// The largest mesh file read, in bytes (`--max-mesh-size`); a larger mesh is skipped
    /// with a warning naming the link, the file, its size and the cap.
    pub max_mesh_size: u64,
    /// Repair an inertia tensor that is slightly not positive semi-definite (its negative
    /// principal moments clipped to zero, with a warning) instead of failing.
    pub repair_inertia: bool,
    /// Weld every moving joint whose subtree has no mass (with a warning listing them) instead
    /// of failing.
    pub lock_massless: bool,
}

/// The default nesting-depth cap.
pub const DEFAULT_MAX_DEPTH: usize = 100;
/// The default URDF size cap (64 MiB).
pub const DEFAULT_MAX_FILE_SIZE: u64 = 64 << 20;
/// The default mesh size cap (128 MiB).
pub const DEFAULT_MAX_MESH_SIZE: u64 = 128 << 20;

impl LoadOptions {
    /// Checks every option: a finite positive density, a tolerance in (0, 0.1] (the sine of
    /// the largest misalignment of a joint axis), finite gravity, finite lock values and no
    /// joint locked twice, a finite non-zero plane normal, positive caps. [`load`] calls it, so
    /// every entry point gets it.
    pub fn validate(&self) -> Result<()> {
        let bad = |option: &str, reason: String| Err(Error::InvalidOption { option: option.into(), reason });
        if let PlaneChoice::Normal(n) = &self.plane
            && (n.iter().any(|x| !x.is_finite()) || n.iter().all(|x| *x == 0.0))
        {
            return bad("plane", format!("the normal {n:?} must be finite and non-zero"));
        }
        let mut seen: HashMap<&str, Real> = HashMap::new();
        for (name, v) in &self.locks {
            if !v.is_finite() {
                return bad("locks", format!("joint `{name}`: lock value {v} is not finite"));
            }
            if let Some(first) = seen.insert(name.as_str(), *v) {
                return bad("locks", format!("joint `{name}` is locked twice (at {first} and at {v})"));
            }
        }
        if let Some(g) = self.gravity.iter().find(|g| !g.is_finite()) {
            return bad("gravity", format!("{g} in {:?} is not finite", self.gravity));
        }
        if let Some(d) = self.density
            && !(d.is_finite() && d > 0.0)
        {
            return bad("density", format!("{d} kg/m^2: an areal density must be finite and positive"));
        }
        if !(self.tolerance > 0.0 && self.tolerance <= 0.1) {
            return bad(
                "tolerance",
                format!(
                    "{}: the sine of an angle between a joint axis and the plane, in (0, 0.1]",
                    self.tolerance
                ),
            );
        }
        for (option, v) in [
            ("max_depth", self.max_depth as u64),
            ("max_file_size", self.max_file_size),
            ("max_mesh_size", self.max_mesh_size),
        ] {
            if v == 0 {
                return bad(option, "a cap must be positive".into());
            }
        }
        Ok(())
    }
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            plane: PlaneChoice::Auto,
            locks: Vec::new(),
            lock_nonplanar: false,
            floating_base: false,
            gravity: [0.0, 0.0, -9.81],
            density: None,
            tolerance: 1e-5,
            mesh_dirs: Vec::new(),
            read_meshes: true,
            max_depth: DEFAULT_MAX_DEPTH,
            max_file_size: DEFAULT_MAX_FILE_SIZE,
            max_mesh_size: DEFAULT_MAX_MESH_SIZE,
            repair_inertia: false,
            lock_massless: false,
        }
    }
}

/// What a URDF joint became in the planar model.
#[derive(Clone, Debug, PartialEq)]
pub enum JointRole {
    /// A one-degree-of-freedom joint with this index in q.
    Moving {
        /// Index in q.
        index: usize,
    },
    /// A fixed joint: the child link is welded to its parent.
    Fixed,
    /// A moving joint locked at a value (welded there).
    Locked {
        /// The value (rad or m).
        value: Real,
        /// Whether it was locked because it does not move in the plane.
        nonplanar: bool,
    },
    /// A planar or floating joint: three joints x, y, theta with these indices in q.
    Planar {
        /// Indices in q of x, y, theta.
        indices: [usize; 3],
    },
}

/// One URDF joint and what it became.
#[derive(Clone, Debug, PartialEq)]
pub struct JointInfo {
    /// Name.
    pub name: String,
    /// URDF type (`revolute`, `continuous`, ...).
    pub urdf_type: String,
    /// Parent link.
    pub parent: String,
    /// Child link.
    pub child: String,
    /// Its axis in URDF world coordinates at the reference configuration (unit).
    pub axis_world: [Real; 3],
    /// What it became.
    pub role: JointRole,
}

/// One URDF link and its planar mass properties.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkInfo {
    /// Name.
    pub name: String,
    /// The body of the model it belongs to (0 = fixed base).
    pub body: usize,
    /// Its planar frame in the world at the reference configuration: `[x, y, angle]`.
    pub pose_world: [Real; 3],
    /// Mass.
    pub mass: Real,
    /// Centre of mass in the link's planar frame.
    pub com: [Real; 2],
    /// Rotational inertia about the plane normal through the centre of mass.
    pub i_com: Real,
    /// Where the mass properties came from: `inertial`, `geometry` or `none`.
    pub inertia_source: &'static str,
}

/// A mimic joint: `q[joint] = multiplier * q[leader] + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct MimicSpec {
    /// The follower.
    pub joint: String,
    /// The joint it follows.
    pub leader: String,
    /// Multiplier.
    pub multiplier: Real,
    /// Offset.
    pub offset: Real,
}

/// A `<loop_joint>` reduced to the plane.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarLoopJoint {
    /// The element as written.
    pub raw: RawLoopJoint,
    /// The joint frame in the parent link's planar frame (`Transform::new(angle, origin)`).
    pub frame_in_parent: Transform,
    /// The joint frame in the child link's planar frame.
    pub frame_in_child: Transform,
    /// For a prismatic loop joint: the unit axis in the joint frame (planar).
    pub axis: [Real; 2],
}

/// What the loader did: the plane, every joint and link, mimics, loops, shapes and warnings.
#[derive(Clone, Debug)]
pub struct Report {
    /// The robot's name.
    pub robot: String,
    /// The source (`<string>` when loaded from text).
    pub file: String,
    /// The plane.
    pub plane: Plane,
    /// Planar gravity (model coordinates).
    pub gravity: [Real; 2],
    /// Every URDF joint, in file order.
    pub joints: Vec<JointInfo>,
    /// Every URDF link, in file order.
    pub links: Vec<LinkInfo>,
    /// The root link.
    pub root: String,
    /// Whether the root has a planar floating base.
    pub floating_base: bool,
    /// Mimic joints (coordinate couplings).
    pub mimics: Vec<MimicSpec>,
    /// Loop joints.
    pub loop_joints: Vec<PlanarLoopJoint>,
    /// The planar link shapes.
    pub geometry: RobotGeometry,
    /// Everything that was odd but not fatal (missing meshes, dropped mimics, ...).
    pub warnings: Vec<String>,
}

/// Loads a URDF file (a path) or URDF text (a string that starts with `<`) and reduces it.
pub fn load(path_or_string: &str, options: &LoadOptions) -> Result<(Model, Report)> {
    let (model, report, _) = load_builder(path_or_string, options)?;
    Ok((model, report))
}

/// Like [`load`], but also returns the builder (to add frames or loop joints before building
/// again).
pub fn load_builder(path_or_string: &str, options: &LoadOptions) -> Result<(Model, Report, ModelBuilder)> {
    options.validate()?;
    let source = read::source(path_or_string, options)?;
    match reduce(&source, options) {
        // lock_massless: lock the joints the error lists and reduce again, exactly as if the
        // `--lock` arguments of the error had been given
        Err(Error::UrdfMasslessSubtrees { joints, .. }) if options.lock_massless => {
            let mut o = options.clone();
            o.lock_massless = false;
            o.locks.extend(joints.iter().cloned());
            let (model, mut report, b) = reduce(&source, &o)?;
            let names: Vec<&str> = joints.iter().map(|(j, _)| j.as_str()).collect();
            report.warnings.push(format!(
                "--lock-massless welded {} joint(s) whose subtrees have no mass: {} (as `{}`)",
                names.len(),
                names.join(", "),
                repair::lock_arguments(&joints)
            ));
            Ok((model, report, b))
        }
        other => other,
    }
}

/// Steps 1 to 10 on the text of one source.
fn reduce(source: &read::Source<'_>, options: &LoadOptions) -> Result<(Model, Report, ModelBuilder)> {
    let mut warnings = Vec::new();
    let doc = read::parse(source, &mut warnings)?; // 1
    let robot = read::check(&doc, &source.file, options, &mut warnings)?; // 2 to 4
    let plane = plane::choose(&robot, &options.plane, options.gravity, options.tolerance)?; // 5
    let classes = classify::joints(&robot, &plane, options, &mut warnings)?; // 6
    let links = build::links(&robot, &plane, source.base_dir, options, &mut warnings); // 7, 8
    classify::refuse_massless(&robot, &classes.kinds, &links.inertias)?; // 8
    let (model, b, placed) = build::model(&robot, &plane, &classes, &links, options, &mut warnings)?; // 9, 10
    let report = build::report(&robot, plane, classes, &links, &b, placed, warnings);
    Ok((model, report, b))
}

/// A vector with four decimals, for messages.
fn fmt3(v: &Vector3<Real>) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

/// An error about a joint of the file.
fn joint_error(file: &str, joint: &str, reason: String) -> Error {
    Error::UrdfJoint { file: file.to_string(), joint: joint.to_string(), reason }
}

/// An error about a link of the file.
fn link_error(file: &str, link: &str, reason: String) -> Error {
    Error::UrdfLink { file: file.to_string(), link: link.to_string(), reason }
}
