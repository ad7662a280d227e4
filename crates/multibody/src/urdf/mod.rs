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
//! The loader follows these steps:
//!
//! 1. read the text; refuse xacro; pre-pass over the XML (`xml.rs`) for named errors, the
//!    presence of `<limit>` / `<inertial>` and the `<loop_joint>` elements; urdf-rs for the rest;
//! 2. check the tree: every joint's parent and child exist, no link has two parents, exactly
//!    one root, every link reachable from it (else a cycle);
//! 3. check every inertial (finite, non-negative mass, symmetric positive semi-definite tensor)
//!    and every joint (axis, limits, dynamics, mimic);
//! 4. world poses of every link at the reference configuration, depth first (O(links));
//! 5. the plane: forced, or detected as the direction shared by the most revolute axes
//!    (ties: sagittal x-z first, then y-z, then x-y), or from the prismatic axes;
//! 6. classify every joint: moving in the plane, welded (fixed or locked), floating base, or
//!    not planar (an error naming the joint, unless `lock_nonplanar`);
//! 7. the planar frame of every link: its origin projected onto the plane and the angle of its
//!    x axis there; the inertial rotated into world axes (`R I R^T`), mass, planar centre of
//!    mass, and `n^T I n` about the centre of mass;
//! 8. the link shapes (`geometry.rs`), mass properties from them where a link has no inertial
//!    and a density is given;
//! 9. the builder, depth first from the root: fixed joints weld (the child stays a frame),
//!    planar and floating root joints give three joints x, y, theta;
//! 10. mimic joints become couplings `q_j = a q_i + b` and `<loop_joint>` elements loop joints
//!     (`ModelBuilder::add_coupling`, `ModelBuilder::add_loop_joint`), both closed by the loop
//!     projection of [`crate::loops`].
//!
//! Cost: O(size of the file + links log links).

mod limits;
pub(crate) mod repair;
pub mod xml;

use crate::builder::{BASE, JointSpec, ModelBuilder};
use crate::error::{Error, Result};
use crate::geometry::{self, LinkShape, PlanarShape, Projector, RobotGeometry};
use crate::joint::JointLimits;
use crate::model::{LoopJointType, Model};
use crate::spatial::{Inertia, Real, Transform};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
pub use xml::{LoopJointKind, RawLoopJoint};

/// Which plane the robot moves in.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum PlaneChoice {
    /// Detected from the joint axes.
    #[default]
    Auto,
    /// The world x-z plane (sagittal for a ROS robot: x forward, z up); normal -y.
    Xz,
    /// The world x-y plane (horizontal); normal +z, no gravity in the plane.
    Xy,
    /// The world y-z plane (frontal); normal +x.
    Yz,
    /// A plane through the origin with this normal (world coordinates).
    Normal([Real; 3]),
}

impl std::str::FromStr for PlaneChoice {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(PlaneChoice::Auto),
            "xz" | "zx" => Ok(PlaneChoice::Xz),
            "xy" | "yx" => Ok(PlaneChoice::Xy),
            "yz" | "zy" => Ok(PlaneChoice::Yz),
            other => {
                let v: Vec<Real> = other
                    .split(',')
                    .map(|p| p.trim().parse::<Real>())
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|_| format!("plane `{s}`: expected xz, xy, yz, auto or a normal `nx,ny,nz`"))?;
                if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
                    return Err(format!("plane `{s}`: a normal needs three finite numbers"));
                }
                if (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() < 1e-12 {
                    return Err(format!("plane `{s}`: zero normal"));
                }
                Ok(PlaneChoice::Normal([v[0], v[1], v[2]]))
            }
        }
    }
}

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

/// The plane a robot was reduced to, in URDF world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    /// `xz`, `xy`, `yz` or `normal`.
    pub name: String,
    /// Unit normal `n` (out of the page).
    pub normal: [Real; 3],
    /// `e_x` (right).
    pub x_axis: [Real; 3],
    /// `e_y` (up).
    pub y_axis: [Real; 3],
    /// Whether it was detected (else forced by the user).
    pub detected: bool,
}

impl Plane {
    fn from_normal(n: Vector3<Real>, detected: bool) -> Plane {
        let n = n.normalize();
        let close = |v: Vector3<Real>| (n - v).norm() < 1e-12;
        let (name, ex, ey) = if close(-Vector3::y()) {
            ("xz", Vector3::x(), Vector3::z())
        } else if close(Vector3::x()) {
            ("yz", Vector3::y(), Vector3::z())
        } else if close(Vector3::z()) {
            ("xy", Vector3::x(), Vector3::y())
        } else {
            let up = Vector3::z() - n * n.z;
            if up.norm() > 1e-9 {
                let ey = up.normalize();
                ("normal", ey.cross(&n), ey)
            } else {
                let xs = Vector3::x() - n * n.x;
                let ex = if xs.norm() > 1e-9 { xs.normalize() } else { (Vector3::y() - n * n.y).normalize() };
                ("normal", ex, n.cross(&ex))
            }
        };
        // `+ 0.0` turns the negative zeros of `-y` into positive ones for printing
        let clean = |v: Vector3<Real>| -> [Real; 3] { [v.x + 0.0, v.y + 0.0, v.z + 0.0] };
        Plane { name: name.into(), normal: clean(n), x_axis: clean(ex), y_axis: clean(ey), detected }
    }

    fn n(&self) -> Vector3<Real> {
        Vector3::from(self.normal)
    }

    /// Planar coordinates `[v . e_x, v . e_y]` of a world vector or point.
    pub fn project(&self, v: [Real; 3]) -> [Real; 2] {
        let v = Vector3::from(v);
        [v.dot(&Vector3::from(self.x_axis)), v.dot(&Vector3::from(self.y_axis))]
    }

    /// The planar angle of a 3-D frame: the direction of its projected x axis (its y axis turned
    /// by -90 degrees when x is along the normal).
    fn angle_of(&self, r: &Rotation3<Real>) -> Real {
        let x = self.project((r * Vector3::x()).into());
        if x[0].hypot(x[1]) > 1e-6 {
            x[1].atan2(x[0])
        } else {
            let y = self.project((r * Vector3::y()).into());
            y[1].atan2(y[0]) - std::f64::consts::FRAC_PI_2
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
    let text = path_or_string.trim_start_matches('\u{feff}');
    if text.trim_start().starts_with('<') {
        limits::check_size(text, "<string>", options.max_file_size)?;
        limits::check_depth(text, "<string>", options.max_depth)?;
        load_welding_massless(text, "<string>", None, options)
    } else {
        let path = Path::new(path_or_string);
        let file = path_or_string.to_string();
        if path.extension().and_then(|e| e.to_str()) == Some("xacro") {
            return Err(Error::UrdfXacro { file, reason: "the file name ends in .xacro".into() });
        }
        let text = limits::read_capped(path, &file, options.max_file_size)?;
        let text = text.trim_start_matches('\u{feff}');
        limits::check_depth(text, &file, options.max_depth)?;
        load_welding_massless(text, &file, path.parent(), options)
    }
}

/// [`load_text`], and with `lock_massless` once more with every massless subtree's joint
/// locked, exactly as if the `--lock` arguments of the error had been given.
fn load_welding_massless(
    text: &str,
    file: &str,
    base_dir: Option<&Path>,
    options: &LoadOptions,
) -> Result<(Model, Report, ModelBuilder)> {
    match load_text(text, file, base_dir, options) {
        Err(Error::UrdfMasslessSubtrees { joints, .. }) if options.lock_massless => {
            let mut o = options.clone();
            o.lock_massless = false;
            o.locks.extend(joints.iter().cloned());
            let (model, mut report, b) = load_text(text, file, base_dir, &o)?;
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

struct Link3 {
    name: String,
    inertial: Option<urdf_rs::Inertial>,
    visual: Vec<(Isometry3<Real>, urdf_rs::Geometry)>,
    collision: Vec<(Isometry3<Real>, urdf_rs::Geometry)>,
}

fn iso(p: &urdf_rs::Pose) -> Isometry3<Real> {
    let t = Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]);
    let r = UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]);
    Isometry3::from_parts(t, r)
}

fn iso_parts(xyz: [Real; 3], rpy: [Real; 3]) -> Isometry3<Real> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

fn type_name(t: &urdf_rs::JointType) -> &'static str {
    match t {
        urdf_rs::JointType::Revolute => "revolute",
        urdf_rs::JointType::Continuous => "continuous",
        urdf_rs::JointType::Prismatic => "prismatic",
        urdf_rs::JointType::Fixed => "fixed",
        urdf_rs::JointType::Floating => "floating",
        urdf_rs::JointType::Planar => "planar",
        urdf_rs::JointType::Spherical => "spherical",
    }
}

fn fmt3(v: &Vector3<Real>) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

/// The classification of a joint before building.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Revolute { cw: bool },
    Prismatic { axis: [Real; 2] },
    Weld,
    Locked { value: Real, nonplanar: bool },
    Planar3,
}

fn load_text(
    text: &str,
    file: &str,
    base_dir: Option<&Path>,
    options: &LoadOptions,
) -> Result<(Model, Report, ModelBuilder)> {
    let f = file.to_string();
    let jerr =
        |joint: &str, reason: String| Error::UrdfJoint { file: f.clone(), joint: joint.to_string(), reason };
    let lerr =
        |link: &str, reason: String| Error::UrdfLink { file: f.clone(), link: link.to_string(), reason };
    let mut warnings = Vec::new();

    // 1. read
    let mut pre = xml::pre_pass(file, text)?;
    warnings.append(&mut pre.warnings);
    let robot = urdf_rs::read_from_string(&pre.urdf_rs_text)
        .map_err(|e| Error::UrdfSyntax { file: f.clone(), reason: e.to_string() })?;

    // 2. the tree
    let Tree { link_index, parent_joint, order, root } = tree(file, &robot)?;

    // 3. inertials and joints
    let mut links3 = Vec::with_capacity(robot.links.len());
    for l in &robot.links {
        let mut inertial =
            if pre.links_with_inertial.contains(&l.name) { Some(l.inertial.clone()) } else { None };
        if let Some(i) = &mut inertial {
            check_inertial(&l.name, i, options.repair_inertia, &mut warnings)
                .map_err(|r| lerr(&l.name, r))?;
        }
        links3.push(Link3 {
            name: l.name.clone(),
            inertial,
            visual: l.visual.iter().map(|v| (iso(&v.origin), v.geometry.clone())).collect(),
            collision: l.collision.iter().map(|v| (iso(&v.origin), v.geometry.clone())).collect(),
        });
    }
    let joint_by_name: HashMap<&str, usize> =
        robot.joints.iter().enumerate().map(|(i, j)| (j.name.as_str(), i)).collect();
    let mut mimics = Vec::new();
    for joint in &robot.joints {
        let moving = !matches!(joint.joint_type, urdf_rs::JointType::Fixed);
        let a = Vector3::from(joint.axis.xyz.0);
        if moving && (a.norm().is_nan() || a.norm() <= 1e-12) {
            return Err(jerr(&joint.name, format!("zero-length axis {}", fmt3(&a))));
        }
        if !a.iter().all(|x| x.is_finite())
            || !iso(&joint.origin).translation.vector.iter().all(|x| x.is_finite())
        {
            return Err(jerr(&joint.name, "non-finite origin or axis".into()));
        }
        if pre.joints_with_limit.contains(&joint.name) {
            let l = &joint.limit;
            if matches!(joint.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic)
                && l.lower > l.upper
            {
                return Err(jerr(
                    &joint.name,
                    format!("lower limit {} above upper limit {}", l.lower, l.upper),
                ));
            }
            if l.effort < 0.0 || l.velocity < 0.0 {
                return Err(jerr(&joint.name, "negative effort or velocity limit".into()));
            }
        }
        if let Some(d) = &joint.dynamics
            && (d.damping < 0.0 || d.friction < 0.0)
        {
            return Err(jerr(&joint.name, "negative damping or friction".into()));
        }
        if let Some(m) = &joint.mimic {
            if !joint_by_name.contains_key(m.joint.as_str()) {
                return Err(jerr(&joint.name, format!("mimics joint `{}`, which does not exist", m.joint)));
            }
            if m.joint == joint.name {
                return Err(jerr(&joint.name, "mimics itself".into()));
            }
            mimics.push(MimicSpec {
                joint: joint.name.clone(),
                leader: m.joint.clone(),
                multiplier: m.multiplier.unwrap_or(1.0),
                offset: m.offset.unwrap_or(0.0),
            });
        }
    }
    let mut lock_values: HashMap<String, Real> = HashMap::new();
    for (name, v) in &options.locks {
        let j = *joint_by_name
            .get(name.as_str())
            .ok_or_else(|| jerr(name, "cannot be locked: no such joint".into()))?;
        if !v.is_finite() {
            return Err(jerr(name, format!("lock value {v} is not finite")));
        }
        match robot.joints[j].joint_type {
            urdf_rs::JointType::Fixed => {
                warnings.push(format!("joint `{name}` is fixed already; the lock is ignored"))
            }
            urdf_rs::JointType::Floating | urdf_rs::JointType::Planar | urdf_rs::JointType::Spherical
                if *v != 0.0 =>
            {
                return Err(jerr(
                    name,
                    "a multi-DoF joint can only be locked at 0 (its identity pose)".into(),
                ));
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic => {
                let l = &robot.joints[j].limit;
                // equal limits are exporters' placeholders for none (see step 9)
                if pre.joints_with_limit.contains(name)
                    && l.lower < l.upper
                    && !(l.lower..=l.upper).contains(v)
                {
                    return Err(jerr(
                        name,
                        format!("locked at {v}, outside its position limits [{}, {}]", l.lower, l.upper),
                    ));
                }
            }
            _ => {}
        }
        lock_values.insert(name.clone(), *v);
    }

    // 4. world poses at the reference configuration
    let mut pose_w: Vec<Isometry3<Real>> = vec![Isometry3::identity(); robot.links.len()];
    let mut joint_frame_w: Vec<Isometry3<Real>> = vec![Isometry3::identity(); robot.joints.len()];
    for &l in &order {
        if let Some(j) = parent_joint[l] {
            let joint = &robot.joints[j];
            let p = link_index[joint.parent.link.as_str()];
            let jf = pose_w[p] * iso(&joint.origin);
            joint_frame_w[j] = jf;
            let a = Vector3::from(joint.axis.xyz.0);
            let motion = match (lock_values.get(&joint.name), &joint.joint_type) {
                (Some(&v), urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous) => {
                    Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&Unit::new_normalize(a), v),
                    )
                }
                (Some(&v), urdf_rs::JointType::Prismatic) => {
                    Isometry3::from_parts(Translation3::from(a.normalize() * v), UnitQuaternion::identity())
                }
                _ => Isometry3::identity(),
            };
            pose_w[l] = jf * motion;
        }
    }
    let axis_w = |j: usize| -> Vector3<Real> {
        let a = Vector3::from(robot.joints[j].axis.xyz.0);
        let a = if a.norm() > 0.0 { a.normalize() } else { a };
        joint_frame_w[j].rotation * a
    };

    // 5. the plane
    let is_free = |j: usize| !lock_values.contains_key(&robot.joints[j].name);
    let plane = match &options.plane {
        PlaneChoice::Xz => Plane::from_normal(-Vector3::y(), false),
        PlaneChoice::Xy => Plane::from_normal(Vector3::z(), false),
        PlaneChoice::Yz => Plane::from_normal(Vector3::x(), false),
        PlaneChoice::Normal(n) => Plane::from_normal(Vector3::from(*n), false),
        PlaneChoice::Auto => {
            let axes: Vec<Vector3<Real>> = (0..robot.joints.len())
                .filter(|&j| is_free(j))
                .filter(|&j| {
                    matches!(
                        robot.joints[j].joint_type,
                        urdf_rs::JointType::Revolute
                            | urdf_rs::JointType::Continuous
                            | urdf_rs::JointType::Planar
                    )
                })
                .map(axis_w)
                .collect();
            let prismatic: Vec<Vector3<Real>> = (0..robot.joints.len())
                .filter(|&j| is_free(j) && robot.joints[j].joint_type == urdf_rs::JointType::Prismatic)
                .map(axis_w)
                .collect();
            let n = detect_normal(&axes, &prismatic, Vector3::from(options.gravity), options.tolerance)
                .map_err(|reason| Error::UrdfTree { file: f.clone(), reason })?;
            Plane::from_normal(n, true)
        }
    };
    let n = plane.n();
    let tol = options.tolerance;

    // 6. classify
    let mut kinds: Vec<Kind> = Vec::with_capacity(robot.joints.len());
    let mut floating_root = options.floating_base;
    for (j, joint) in robot.joints.iter().enumerate() {
        let a = axis_w(j);
        if let Some(&v) = lock_values.get(&joint.name) {
            kinds.push(Kind::Locked { value: v, nonplanar: false });
            continue;
        }
        let parent_is_root = link_index[joint.parent.link.as_str()] == root;
        let child_rot = pose_w[link_index[joint.child.link.as_str()]].rotation.to_rotation_matrix();
        let floating_ok = parent_is_root && link_is_massless(&links3[root]);
        let kind = classify(joint, &a, &plane, tol, options.lock_nonplanar, floating_ok, &child_rot)?;
        if kind == Kind::Planar3 && parent_is_root {
            floating_root = false; // the file gives the base its own planar joint
        }
        kinds.push(kind);
    }
    for m in &mimics {
        let jf = joint_by_name[m.joint.as_str()];
        let jl = joint_by_name[m.leader.as_str()];
        let moving = |k: &Kind| matches!(k, Kind::Revolute { .. } | Kind::Prismatic { .. });
        if !moving(&kinds[jf]) || !moving(&kinds[jl]) {
            warnings.push(format!(
                "mimic `{}` follows `{}`, but one of them does not move in the model; the coupling is dropped",
                m.joint, m.leader
            ));
        }
    }
    mimics.retain(|m| {
        let moving = |k: &Kind| matches!(k, Kind::Revolute { .. } | Kind::Prismatic { .. });
        moving(&kinds[joint_by_name[m.joint.as_str()]]) && moving(&kinds[joint_by_name[m.leader.as_str()]])
    });

    // 7. planar frames and inertias
    let frames: Vec<Transform> = pose_w
        .iter()
        .map(|p| {
            let o = plane.project(p.translation.vector.into());
            Transform::new(plane.angle_of(&p.rotation.to_rotation_matrix()), o)
        })
        .collect();
    // the root sits on the builder's base (or floating base) at the planar identity, whatever
    // angle its 3-D axes project to
    let mut frames = frames;
    frames[root] = Transform::IDENTITY;
    let mut inertias: Vec<Inertia> = Vec::with_capacity(links3.len());
    for (l, link) in links3.iter().enumerate() {
        inertias.push(match &link.inertial {
            Some(i) => planar_inertia(&plane, &pose_w[l], &frames[l], i),
            None => Inertia::ZERO,
        });
    }

    // 8. shapes
    let mut shapes: Vec<Vec<(PlanarShape, &'static str)>> = Vec::with_capacity(links3.len());
    for (l, link) in links3.iter().enumerate() {
        let (list, source) = if !link.collision.is_empty() {
            (&link.collision, "collision")
        } else {
            (&link.visual, "visual")
        };
        let mut out = Vec::new();
        for (origin, g) in list {
            if let Some(s) = planar_shape(
                &plane,
                &pose_w[l],
                &frames[l],
                origin,
                g,
                base_dir,
                options,
                &link.name,
                &mut warnings,
            ) {
                out.push((s, source));
            }
        }
        shapes.push(out);
    }
    let mut sources = vec!["inertial"; links3.len()];
    for (l, link) in links3.iter().enumerate() {
        if link.inertial.is_none() {
            sources[l] = "none";
            if let Some(rho) = options.density {
                let list: Vec<(Transform, parry2d_f64::shape::SharedShape)> =
                    shapes[l].iter().map(|(s, _)| (s.pose, s.shape.clone())).collect();
                if !list.is_empty() && rho.is_finite() && rho > 0.0 {
                    inertias[l] = geometry::mass_from_shapes(&list, rho);
                    sources[l] = "geometry";
                }
            }
        }
    }

    let massless = massless_joints(&robot, &parent_joint, &order, &link_index, &kinds, &inertias, &pre);
    if !massless.is_empty() {
        return Err(Error::UrdfMasslessSubtrees { file: f.clone(), joints: massless });
    }

    // 9. build
    let mut b = ModelBuilder::new();
    let gv = Vector3::from(options.gravity);
    let gravity = plane.project(gv.into());
    b.gravity(gravity);
    let out_of_plane = gv.dot(&n).abs();
    if out_of_plane > 1e-9 * (1.0 + gv.norm()) {
        let kept = gravity[0].hypot(gravity[1]);
        warnings.push(if kept <= 1e-9 * (1.0 + gv.norm()) {
            format!("gravity is normal to the {} plane: the planar model has no gravity", plane.name)
        } else {
            format!(
                "gravity has a component of {out_of_plane:.4} m/s^2 normal to the {} plane, which the planar model drops (it keeps {kept:.4} of {:.4} m/s^2)",
                plane.name,
                gv.norm()
            )
        });
    }
    let root_name = robot.links[root].name.clone();
    let root_is_world = root_name == BASE;
    if root_is_world {
        if inertias[root].m > 0.0 {
            warnings.push("link `world` has mass; it is the fixed base and its mass is ignored".into());
        }
        if floating_root {
            warnings.push("the root link is `world`: the floating-base option is ignored".into());
            floating_root = false;
        }
    } else if floating_root {
        b.add_floating_base(&root_name, BASE, inertias[root])?;
    } else {
        b.add_body(&root_name, BASE, JointSpec::fixed(&format!("{root_name}__world")), inertias[root])?;
    }
    let mut planar_roles: HashMap<usize, [usize; 3]> = HashMap::new();
    let mut body_of_joint: HashMap<usize, usize> = HashMap::new();
    for &l in &order {
        let Some(j) = parent_joint[l] else { continue };
        let joint = &robot.joints[j];
        let p = link_index[joint.parent.link.as_str()];
        // the child's planar frame in the parent's, as plnr(angle, origin)
        let rel = {
            let fp = frames[p];
            let fc = frames[l];
            let origin = fp.apply_point(fc.r);
            Transform::new(fc.angle() - fp.angle(), origin)
        };
        let spec_at = |spec: JointSpec| spec.at_pose(rel.r[0], rel.r[1], rel.angle());
        let parent_name =
            if p == root && root_is_world { BASE.to_string() } else { joint.parent.link.clone() };
        let mut placeholders = Vec::new();
        let mut lim = JointLimits::default();
        if pre.joints_with_limit.contains(&joint.name) {
            let l = &joint.limit;
            if joint.joint_type != urdf_rs::JointType::Continuous {
                if l.lower == l.upper {
                    placeholders.push(format!("position limits [{}, {}]", l.lower, l.upper));
                } else {
                    lim.lower = l.lower;
                    lim.upper = l.upper;
                }
            }
            if l.effort == 0.0 {
                placeholders.push("effort 0".to_string());
            } else {
                lim.effort = l.effort;
            }
            if l.velocity == 0.0 {
                placeholders.push("velocity 0".to_string());
            } else {
                lim.velocity = l.velocity;
            }
        }
        if !placeholders.is_empty() && !matches!(kinds[j], Kind::Weld | Kind::Locked { .. }) {
            warnings.push(format!(
                "joint `{}`: {} read as placeholders (no limit)",
                joint.name,
                placeholders.join(", ")
            ));
        }
        let with_props = |mut spec: JointSpec| -> JointSpec {
            spec.limits = lim;
            if let Some(d) = &joint.dynamics {
                spec = spec.damping(d.damping).friction(d.friction);
            }
            spec
        };
        match kinds[j] {
            Kind::Weld | Kind::Locked { .. } => {
                b.add_body(
                    &joint.child.link,
                    &parent_name,
                    spec_at(JointSpec::fixed(&joint.name)),
                    inertias[l],
                )?;
            }
            Kind::Revolute { cw } => {
                let spec =
                    if cw { JointSpec::revolute_cw(&joint.name) } else { JointSpec::revolute(&joint.name) };
                let body =
                    b.add_body(&joint.child.link, &parent_name, with_props(spec_at(spec)), inertias[l])?;
                body_of_joint.insert(j, body);
            }
            Kind::Prismatic { axis } => {
                let spec = JointSpec::prismatic(&joint.name, axis);
                let body =
                    b.add_body(&joint.child.link, &parent_name, with_props(spec_at(spec)), inertias[l])?;
                body_of_joint.insert(j, body);
            }
            Kind::Planar3 => {
                let name = &joint.name;
                let mut bx = format!("{name}_x");
                let mut by = format!("{name}_y");
                while b.has_link(&bx) || link_index.contains_key(bx.as_str()) {
                    bx.push('_');
                }
                while b.has_link(&by) || link_index.contains_key(by.as_str()) {
                    by.push('_');
                }
                // translations along the world-plane axes, expressed in the joint frame
                let (s, c) = frames[l].angle().sin_cos();
                let ux = [c, -s];
                let uy = [s, c];
                let i0 = b.add_body(
                    &bx,
                    &parent_name,
                    spec_at(JointSpec::prismatic(&format!("{name}_x"), ux)),
                    Inertia::ZERO,
                )?;
                b.add_body(&by, &bx, JointSpec::prismatic(&format!("{name}_y"), uy), Inertia::ZERO)?;
                let spec = JointSpec::revolute(&format!("{name}_theta"));
                let cw = axis_w(j).dot(&n) < 0.0 && joint.joint_type == urdf_rs::JointType::Planar;
                let spec = if cw { JointSpec::revolute_cw(&format!("{name}_theta")) } else { spec };
                b.add_body(&joint.child.link, &by, spec, inertias[l])?;
                planar_roles.insert(j, [i0 - 1, i0, i0 + 1]);
            }
        }
    }
    // mimic joints -> couplings, <loop_joint> -> loop joints (closed by the loop projection)
    for m in &mimics {
        b.add_coupling(&m.joint, &m.leader, m.multiplier, m.offset)
            .map_err(|e| jerr(&m.joint, format!("mimic: {e}")))?;
    }
    let mut loop_joints = Vec::new();
    for raw in &pre.loop_joints {
        let lj = planar_loop_joint(&f, raw, &plane, &link_index, &pose_w, &frames, tol)?;
        let kind = match raw.kind {
            LoopJointKind::Revolute => LoopJointType::Revolute,
            LoopJointKind::Prismatic => LoopJointType::Prismatic { axis: lj.axis },
            LoopJointKind::Fixed => LoopJointType::Weld,
        };
        let name_of =
            |l: &str| if l == root_name && root_is_world { BASE.to_string() } else { l.to_string() };
        b.add_loop_joint(
            &raw.name,
            kind,
            &name_of(&raw.parent),
            lj.frame_in_parent,
            &name_of(&raw.child),
            lj.frame_in_child,
        )
        .map_err(|e| jerr(&raw.name, format!("loop joint: {e}")))?;
        loop_joints.push(lj);
    }
    let model = b.build()?;

    // report
    let mut joints = Vec::with_capacity(robot.joints.len());
    for (j, joint) in robot.joints.iter().enumerate() {
        let role = match kinds[j] {
            Kind::Weld => JointRole::Fixed,
            Kind::Locked { value, nonplanar } => JointRole::Locked { value, nonplanar },
            Kind::Revolute { .. } | Kind::Prismatic { .. } => {
                JointRole::Moving { index: body_of_joint[&j] - 1 }
            }
            Kind::Planar3 => JointRole::Planar { indices: planar_roles[&j] },
        };
        joints.push(JointInfo {
            name: joint.name.clone(),
            urdf_type: type_name(&joint.joint_type).to_string(),
            parent: joint.parent.link.clone(),
            child: joint.child.link.clone(),
            axis_world: axis_w(j).into(),
            role,
        });
    }
    let mut links = Vec::with_capacity(links3.len());
    let mut geometry = RobotGeometry::default();
    for (l, link) in links3.iter().enumerate() {
        let name = if l == root && root_is_world { BASE } else { link.name.as_str() };
        let (body, link_x_body) = b.link_placement(name).unwrap_or((0, Transform::IDENTITY));
        let fr = frames[l];
        links.push(LinkInfo {
            name: link.name.clone(),
            body,
            pose_world: [fr.r[0], fr.r[1], fr.angle()],
            mass: inertias[l].m,
            com: inertias[l].com(),
            i_com: inertias[l].i_com(),
            inertia_source: sources[l],
        });
        for (s, source) in &shapes[l] {
            geometry.shapes.push(LinkShape {
                link: link.name.clone(),
                body,
                shape_x_body: s.pose.compose(&link_x_body),
                shape: s.shape.clone(),
                kind: s.kind,
                source,
            });
        }
    }
    let report = Report {
        robot: robot.name.clone(),
        file: f,
        plane,
        gravity,
        joints,
        links,
        root: root_name,
        floating_base: floating_root,
        mimics,
        loop_joints,
        geometry,
        warnings,
    };
    Ok((model, report, b))
}

/// Step 6 for one unlocked joint: what it becomes in the plane with normal `n`, given its world
/// axis `a` at the reference configuration and the world rotation of its child link.
fn classify(
    joint: &urdf_rs::Joint,
    a: &Vector3<Real>,
    plane: &Plane,
    tol: Real,
    lock_nonplanar: bool,
    floating_ok: bool,
    child_rot: &Rotation3<Real>,
) -> Result<Kind> {
    let n = plane.n();
    let a = *a;
    let nonplanar = |reason: String| -> Result<Kind> {
        if lock_nonplanar {
            Ok(Kind::Locked { value: 0.0, nonplanar: true })
        } else {
            Err(Error::NotPlanar { joint: joint.name.clone(), reason })
        }
    };
    Ok(match joint.joint_type {
        urdf_rs::JointType::Fixed => Kind::Weld,
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
            let c = a.dot(&n);
            if a.cross(&n).norm() <= tol {
                Kind::Revolute { cw: c < 0.0 }
            } else {
                nonplanar(format!(
                    "its axis {} (world) is not parallel to the normal {} of the {} plane; lock it or choose another plane",
                    fmt3(&a),
                    fmt3(&n),
                    plane.name
                ))?
            }
        }
        urdf_rs::JointType::Prismatic => {
            if a.dot(&n).abs() <= tol {
                // in the child's planar frame (angle of the child link frame)
                let phi = plane.angle_of(child_rot);
                let d = plane.project(a.into());
                let (s, c) = phi.sin_cos();
                Kind::Prismatic { axis: [c * d[0] + s * d[1], -s * d[0] + c * d[1]] }
            } else {
                nonplanar(format!(
                    "its axis {} (world) leaves the {} plane (normal {}); lock it or choose another plane",
                    fmt3(&a),
                    plane.name,
                    fmt3(&n)
                ))?
            }
        }
        urdf_rs::JointType::Planar => {
            if a.cross(&n).norm() <= tol {
                Kind::Planar3
            } else {
                nonplanar(format!(
                    "it moves in the plane with normal {}, not in the {} plane (normal {})",
                    fmt3(&a),
                    plane.name,
                    fmt3(&n)
                ))?
            }
        }
        urdf_rs::JointType::Floating => {
            if floating_ok {
                Kind::Planar3
            } else {
                nonplanar(
                    "a floating joint below the root has 6 degrees of freedom; lock it (at 0) or make it the root joint"
                        .into(),
                )?
            }
        }
        urdf_rs::JointType::Spherical => {
            nonplanar("a spherical joint has 3 rotational degrees of freedom; lock it (at 0)".into())?
        }
    })
}

/// The link tree of a URDF robot (step 2).
struct Tree<'a> {
    /// Link name -> index in `robot.links`.
    link_index: HashMap<&'a str, usize>,
    /// The joint whose child each link is (`None` for the root).
    parent_joint: Vec<Option<usize>>,
    /// The links in depth-first order from the root.
    order: Vec<usize>,
    /// The root link.
    root: usize,
}

/// Step 2: every joint's parent and child exist, no link has two parents, exactly one root,
/// every link reachable from it (else a cycle).
fn tree<'a>(file: &str, robot: &'a urdf_rs::Robot) -> Result<Tree<'a>> {
    let jerr = |joint: &str, reason: String| Error::UrdfJoint {
        file: file.to_string(),
        joint: joint.to_string(),
        reason,
    };
    let lerr = |link: &str, reason: String| Error::UrdfLink {
        file: file.to_string(),
        link: link.to_string(),
        reason,
    };
    if robot.links.is_empty() {
        return Err(Error::UrdfTree { file: file.to_string(), reason: "the robot has no links".into() });
    }
    let link_index: HashMap<&str, usize> =
        robot.links.iter().enumerate().map(|(i, l)| (l.name.as_str(), i)).collect();
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (j, joint) in robot.joints.iter().enumerate() {
        let p = *link_index.get(joint.parent.link.as_str()).ok_or_else(|| {
            jerr(&joint.name, format!("parent link `{}` does not exist", joint.parent.link))
        })?;
        let c = *link_index
            .get(joint.child.link.as_str())
            .ok_or_else(|| jerr(&joint.name, format!("child link `{}` does not exist", joint.child.link)))?;
        if p == c {
            return Err(lerr(
                &joint.child.link,
                format!("joint `{}` connects the link to itself (a cycle)", joint.name),
            ));
        }
        if let Some(other) = parent_joint[c] {
            return Err(lerr(
                &joint.child.link,
                format!(
                    "has two parents: joints `{}` and `{}` (URDF describes trees; use <loop_joint> to close a chain)",
                    robot.joints[other].name, joint.name
                ),
            ));
        }
        parent_joint[c] = Some(j);
        children[p].push(j);
    }
    let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| parent_joint[l].is_none()).collect();
    if roots.is_empty() {
        let l = &robot.links[0].name;
        return Err(lerr(
            l,
            "is part of a kinematic cycle: every link has a parent, so there is no root".into(),
        ));
    }
    // depth-first order from each root; links not reached are on a cycle
    let mut order = Vec::with_capacity(robot.links.len());
    let mut seen = vec![false; robot.links.len()];
    let traverse = |root: usize, order: &mut Vec<usize>, seen: &mut Vec<bool>| {
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            if seen[l] {
                continue;
            }
            seen[l] = true;
            order.push(l);
            for &j in children[l].iter().rev() {
                stack.push(link_index[robot.joints[j].child.link.as_str()]);
            }
        }
    };
    for &r in &roots {
        traverse(r, &mut order, &mut seen);
    }
    if let Some(l) = (0..robot.links.len()).find(|&l| !seen[l]) {
        return Err(lerr(
            &robot.links[l].name,
            "is part of a kinematic cycle (no path from the root reaches it); use <loop_joint> to close a chain"
                .into(),
        ));
    }
    if roots.len() > 1 {
        let names: Vec<&str> = roots.iter().map(|&r| robot.links[r].name.as_str()).collect();
        return Err(Error::UrdfTree {
            file: file.to_string(),
            reason: format!("several root links ({}): the links do not form one tree", names.join(", ")),
        });
    }
    Ok(Tree { link_index, parent_joint, order, root: roots[0] })
}

fn link_is_massless(l: &Link3) -> bool {
    l.inertial.as_ref().is_none_or(|i| i.mass.value == 0.0)
}

/// Step 5 with `--plane auto`: the plane normal shared by the most revolute axes (up to sign)
/// among the normals perpendicular to gravity, so that the plane contains gravity and none of it
/// is dropped (ties: the x-z normal, then y-z, then the first axis); else from the prismatic
/// axes. With zero gravity every normal is a candidate (the x-y normal last). An error says why
/// when no plane that contains gravity fits: every revolute axis, or the plane of the prismatic
/// axes, is off the vertical (a robot that moves in the horizontal plane), which needs an
/// explicit plane.
///
/// Cost: O(axes): the axes are grouped by direction in a hash map and only the most populated
/// few directions are counted against every axis.
fn detect_normal(
    revolute: &[Vector3<Real>],
    prismatic: &[Vector3<Real>],
    gravity: Vector3<Real>,
    tol: Real,
) -> std::result::Result<Vector3<Real>, String> {
    const CLUSTERS: usize = 8;
    let canonical = [-Vector3::y(), Vector3::x(), Vector3::z()];
    let orient = |v: Vector3<Real>| -> Vector3<Real> {
        // the sign that matches the canonical normal of the dominant component
        let k = v.iamax();
        let c = canonical.iter().find(|c| c[k] != 0.0).expect("three canonical normals");
        if v.dot(c) < 0.0 { -v } else { v }
    };
    let g = gravity.try_normalize(0.0);
    let contains_gravity = |c: &Vector3<Real>| g.is_none_or(|g| c.dot(&g).abs() <= tol);
    // the oriented axes grouped by direction (rounded to 1e-9), the most populated first
    let mut groups: HashMap<[i64; 3], (usize, usize)> = HashMap::new();
    for (k, a) in revolute.iter().enumerate() {
        let o = orient(*a);
        let key = [o.x, o.y, o.z].map(|x| (x * 1e9).round() as i64);
        groups.entry(key).or_insert((0, k)).0 += 1;
    }
    let mut groups: Vec<(usize, usize)> = groups.into_values().collect();
    groups.sort_by_key(|&(count, first)| (std::cmp::Reverse(count), first));
    let mut candidates: Vec<Vector3<Real>> = canonical.to_vec();
    candidates.extend(groups.iter().take(CLUSTERS).map(|&(_, k)| orient(revolute[k])));
    let mut best: Option<(usize, Vector3<Real>)> = None;
    for c in candidates.into_iter().filter(|c| contains_gravity(c)) {
        let count = revolute.iter().filter(|a| a.cross(&c).norm() <= tol).count();
        if count > 0 && best.is_none_or(|(n, _)| count > n) {
            best = Some((count, c));
        }
    }
    if let Some((_, c)) = best {
        return Ok(c);
    }
    let horizontal = "the robot moves in a plane that does not contain gravity; choose the plane \
                      with --plane (xy for a robot that moves in the horizontal plane, where gravity \
                      has no component), or lock the joints that do not move in a vertical plane";
    if let Some(a) = revolute.first() {
        return Err(format!(
            "plane auto: no revolute axis is perpendicular to gravity (e.g. {}): {horizontal}",
            fmt3(a)
        ));
    }
    if let Some(a) = prismatic.first() {
        if let Some(c) = prismatic.iter().map(|b| a.cross(b)).find(|c| c.norm() > 1e-6) {
            let c = orient(c.normalize());
            if contains_gravity(&c) {
                return Ok(c);
            }
            return Err(format!(
                "plane auto: the prismatic axes span the plane with normal {}, which does not contain gravity: {horizontal}",
                fmt3(&c)
            ));
        }
        // one prismatic direction: a plane that contains it and gravity
        let along_gravity = g.map(|g| a.cross(&g)).filter(|c| c.norm() > 1e-6).map(|c| orient(c.normalize()));
        let found = canonical
            .iter()
            .copied()
            .chain(along_gravity)
            .find(|c| a.dot(c).abs() <= tol && contains_gravity(c));
        return Ok(found.unwrap_or(-Vector3::y()));
    }
    // nothing moves: the sagittal plane, or with another gravity a plane that contains it
    Ok(canonical.iter().copied().find(|c| contains_gravity(c)).unwrap_or_else(|| {
        let g = g.expect("a non-zero gravity");
        orient(
            g.cross(&Vector3::x()).try_normalize(1e-9).unwrap_or_else(|| g.cross(&Vector3::y()).normalize()),
        )
    }))
}

fn check_inertial(
    name: &str,
    i: &mut urdf_rs::Inertial,
    repair: bool,
    warnings: &mut Vec<String>,
) -> std::result::Result<(), String> {
    let m = i.mass.value;
    if !m.is_finite() {
        return Err(format!("non-finite mass {m}"));
    }
    if m < 0.0 {
        return Err(format!("negative mass {m}"));
    }
    let t = &i.inertia;
    let vals = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if vals.iter().any(|v| !v.is_finite()) {
        return Err("non-finite inertia".into());
    }
    let scale = t.ixx.abs() + t.iyy.abs() + t.izz.abs();
    // a negative moment below 1e-9 of the link's rotational inertia about its own frame (the
    // trace plus m |c|^2) is rounding in the file, as exporters leave on point masses (a zero
    // tensor with a product of 1e-35, or ixx = -5e-20)
    let c = Vector3::from(i.origin.xyz.0);
    let rounding = 1e-9 * (scale + m * c.norm_squared()).max(1e-300);
    for (k, v) in [("ixx", t.ixx), ("iyy", t.iyy), ("izz", t.izz)] {
        if v < -rounding {
            return Err(format!("negative inertia {k} = {v}"));
        }
    }
    let mat = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    let mut eig = mat.symmetric_eigenvalues();
    if eig.min() < -rounding {
        let found = format!(
            "inertia tensor is not positive semi-definite (eigenvalues {:.4e}, {:.4e}, {:.4e})",
            eig[0], eig[1], eig[2]
        );
        let half = repair::REPAIRABLE;
        let Some((fixed, moments)) = repair::clip_to_psd(&mat) else {
            return Err(format!(
                "{found}: its negative principal moment is more than {half} of its largest, too far from a physical body to be repaired (fix the file)"
            ));
        };
        if !repair {
            return Err(format!(
                "{found}; --repair-inertia (LoadOptions::repair_inertia) replaces it by the nearest positive semi-definite tensor"
            ));
        }
        let t = &mut i.inertia;
        [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz] =
            [fixed[(0, 0)], fixed[(0, 1)], fixed[(0, 2)], fixed[(1, 1)], fixed[(1, 2)], fixed[(2, 2)]];
        warnings.push(format!(
            "link `{name}`: {found} repaired to the nearest positive semi-definite tensor (eigenvalues {:.4e}, {:.4e}, {:.4e}; ixx {:.4e} ixy {:.4e} ixz {:.4e} iyy {:.4e} iyz {:.4e} izz {:.4e})",
            moments[0], moments[1], moments[2], t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz
        ));
        eig = nalgebra::Vector3::from(moments);
    }
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let slack = 1e3 * rounding;
    if a + b + slack < c || a + c + slack < b || b + c + slack < a {
        warnings.push(format!(
            "link `{name}`: principal inertias {a:.4e}, {b:.4e}, {c:.4e} violate the triangle inequality (not a physical body)"
        ));
    }
    if let Some(o) = [i.origin.xyz.0, i.origin.rpy.0].iter().flatten().find(|v| !v.is_finite()) {
        return Err(format!("non-finite inertial origin {o}"));
    }
    Ok(())
}

/// The moving joints whose child's subtree has no mass (relative to the robot's total, as the
/// builder's test), in file order, each with the value `lock_massless` welds it at.
fn massless_joints(
    robot: &urdf_rs::Robot,
    parent_joint: &[Option<usize>],
    order: &[usize],
    link_index: &HashMap<&str, usize>,
    kinds: &[Kind],
    inertias: &[Inertia],
    pre: &xml::PrePass,
) -> Vec<(String, Real)> {
    let mut subtree: Vec<Real> = inertias.iter().map(|i| i.m).collect();
    for &l in order.iter().rev() {
        if let Some(j) = parent_joint[l] {
            subtree[link_index[robot.joints[j].parent.link.as_str()]] += subtree[l];
        }
    }
    let total: Real = inertias.iter().map(|i| i.m).sum();
    let mut out = Vec::new();
    for (j, joint) in robot.joints.iter().enumerate() {
        let moving = matches!(kinds[j], Kind::Revolute { .. } | Kind::Prismatic { .. } | Kind::Planar3);
        if moving && !(subtree[link_index[joint.child.link.as_str()]] > 1e-12 * total) {
            let limited = pre.joints_with_limit.contains(&joint.name)
                && matches!(joint.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic)
                && joint.limit.lower < joint.limit.upper;
            let value = if limited { repair::lock_value(joint.limit.lower, joint.limit.upper) } else { 0.0 };
            out.push((joint.name.clone(), value));
        }
    }
    out
}

/// Step 7: mass, planar centre of mass (in the link's planar frame) and `n^T I n`.
fn planar_inertia(
    plane: &Plane,
    pose_w: &Isometry3<Real>,
    frame: &Transform,
    i: &urdf_rs::Inertial,
) -> Inertia {
    let m = i.mass.value;
    let o = iso(&i.origin);
    let com_w = pose_w * Point3::from(o.translation.vector);
    let r = (pose_w.rotation * o.rotation).to_rotation_matrix();
    let t = &i.inertia;
    let tensor = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    let world = r.matrix() * tensor * r.matrix().transpose();
    let n = plane.n();
    let i_n = (n.transpose() * world * n)[(0, 0)];
    let c = frame.apply_point(plane.project(com_w.coords.into()));
    Inertia::new(m, c, i_n.max(0.0))
}

#[allow(clippy::too_many_arguments)]
fn planar_shape(
    plane: &Plane,
    pose_w: &Isometry3<Real>,
    frame: &Transform,
    origin: &Isometry3<Real>,
    g: &urdf_rs::Geometry,
    base_dir: Option<&Path>,
    options: &LoadOptions,
    link: &str,
    warnings: &mut Vec<String>,
) -> Option<PlanarShape> {
    let shape_w = pose_w * origin;
    let n = plane.n();
    let project = |p: [Real; 3]| -> [Real; 2] {
        let w = shape_w * Point3::from(p);
        frame.apply_point(plane.project(w.coords.into()))
    };
    let normal_component = |d: [Real; 3]| -> Real { (shape_w.rotation * Vector3::from(d)).dot(&n) };
    let pr = Projector { project: &project, normal_component: &normal_component };
    match g {
        urdf_rs::Geometry::Sphere { radius } => geometry::disc(&pr, *radius),
        urdf_rs::Geometry::Box { size } => geometry::rectangle_or_hull(&pr, size.0),
        urdf_rs::Geometry::Cylinder { radius, length } => geometry::cylinder(&pr, *radius, *length),
        urdf_rs::Geometry::Capsule { radius, length } => geometry::capsule(&pr, *radius, *length),
        urdf_rs::Geometry::Mesh { filename, scale } => {
            if !options.read_meshes {
                return None;
            }
            let Some(path) = resolve_mesh(filename, base_dir, &options.mesh_dirs) else {
                warnings.push(format!("link `{link}`: mesh `{filename}` not found; its shape is skipped"));
                return None;
            };
            let read = limits::read_mesh_capped(&path, options.max_mesh_size)
                .and_then(|(bytes, size)| match size > options.max_mesh_size {
                    true => Err(format!(
                        "mesh `{filename}` ({}) is {size} bytes, over the cap of {} bytes (--max-mesh-size, LoadOptions::max_mesh_size)",
                        path.display(),
                        options.max_mesh_size
                    )),
                    false => geometry::mesh_vertices(&path, &bytes),
                });
            match read {
                Ok(v) if v.is_empty() => {
                    warnings.push(format!("link `{link}`: mesh `{filename}` has no vertices; skipped"));
                    None
                }
                Ok(v) => {
                    let s = scale.map(|s| s.0).unwrap_or([1.0; 3]);
                    let pts: Vec<[Real; 2]> =
                        v.iter().map(|p| project([p[0] * s[0], p[1] * s[1], p[2] * s[2]])).collect();
                    let shape = geometry::hull_shape(&pts);
                    if shape.is_none() {
                        warnings
                            .push(format!("link `{link}`: mesh `{filename}` projects to no area; skipped"));
                    }
                    shape
                }
                Err(e) => {
                    warnings.push(format!("link `{link}`: {e}; its shape is skipped"));
                    None
                }
            }
        }
    }
}

/// Finds a mesh: an absolute or relative path, or `package://pkg/rest` resolved by trying every
/// suffix of `pkg/rest` below the URDF's directory, its two parents and the extra directories.
fn resolve_mesh(filename: &str, base_dir: Option<&Path>, extra: &[PathBuf]) -> Option<PathBuf> {
    // `package:///pkg/rest` (an empty package name) is `package://pkg/rest`
    let stripped = match filename.strip_prefix("package://") {
        Some(rest) => rest.trim_start_matches('/'),
        None => filename.strip_prefix("file://").unwrap_or(filename),
    };
    let p = Path::new(stripped);
    if p.is_absolute() {
        return p.is_file().then(|| p.to_path_buf());
    }
    let mut dirs: Vec<PathBuf> = Vec::new();
    if let Some(b) = base_dir {
        let mut d = Some(b);
        for _ in 0..3 {
            if let Some(x) = d {
                dirs.push(if x.as_os_str().is_empty() { PathBuf::from(".") } else { x.to_path_buf() });
                d = x.parent();
            }
        }
    }
    dirs.extend(extra.iter().cloned());
    let parts: Vec<&str> = stripped.split('/').filter(|s| !s.is_empty()).collect();
    for d in &dirs {
        for k in 0..parts.len() {
            let cand = parts[k..].iter().fold(d.clone(), |acc, s| acc.join(s));
            if cand.is_file() {
                return Some(cand);
            }
        }
    }
    None
}

fn planar_loop_joint(
    file: &str,
    raw: &RawLoopJoint,
    plane: &Plane,
    link_index: &HashMap<&str, usize>,
    pose_w: &[Isometry3<Real>],
    frames: &[Transform],
    tol: Real,
) -> Result<PlanarLoopJoint> {
    let bad = |reason: String| Error::UrdfJoint { file: file.to_string(), joint: raw.name.clone(), reason };
    let a = *link_index
        .get(raw.parent.as_str())
        .ok_or_else(|| bad(format!("parent link `{}` does not exist", raw.parent)))?;
    let bl = *link_index
        .get(raw.child.as_str())
        .ok_or_else(|| bad(format!("child link `{}` does not exist", raw.child)))?;
    if a == bl {
        return Err(bad("a loop joint needs two different links".into()));
    }
    let to_planar = |link: usize, xyz: [Real; 3], rpy: [Real; 3]| -> (Transform, Isometry3<Real>) {
        let w = pose_w[link] * iso_parts(xyz, rpy);
        let o = frames[link].apply_point(plane.project(w.translation.vector.into()));
        let ang = plane.angle_of(&w.rotation.to_rotation_matrix()) - frames[link].angle();
        (Transform::new(ang, o), w)
    };
    let (fa, wa) = to_planar(a, raw.origin_xyz, raw.origin_rpy);
    let (fb, _) = to_planar(bl, raw.child_origin_xyz, raw.child_origin_rpy);
    let n = plane.n();
    let axis_w = wa.rotation * Vector3::from(raw.axis).normalize();
    let mut axis = [1.0, 0.0];
    match raw.kind {
        LoopJointKind::Revolute => {
            if axis_w.cross(&n).norm() > tol {
                return Err(Error::NotPlanar {
                    joint: raw.name.clone(),
                    reason: format!(
                        "loop joint axis {} is not parallel to the plane normal {}",
                        fmt3(&axis_w),
                        fmt3(&n)
                    ),
                });
            }
        }
        LoopJointKind::Prismatic => {
            if axis_w.dot(&n).abs() > tol {
                return Err(Error::NotPlanar {
                    joint: raw.name.clone(),
                    reason: format!("loop joint axis {} leaves the plane", fmt3(&axis_w)),
                });
            }
            let d = plane.project(axis_w.into());
            let ang = plane.angle_of(&wa.rotation.to_rotation_matrix());
            let (s, c) = ang.sin_cos();
            let v = [c * d[0] + s * d[1], -s * d[0] + c * d[1]];
            let nv = v[0].hypot(v[1]);
            axis = [v[0] / nv, v[1] / nv];
        }
        LoopJointKind::Fixed => {}
    }
    Ok(PlanarLoopJoint { raw: raw.clone(), frame_in_parent: fa, frame_in_child: fb, axis })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(a: [Real; 3]) -> Vector3<Real> {
        Vector3::from(a)
    }

    #[test]
    fn urdf_plane_frames_are_right_handed_with_y_up() {
        // the named planes of the table in docs/urdf.md
        let cases = [
            (-Vector3::y(), "xz", [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            (Vector3::x(), "yz", [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
            (Vector3::z(), "xy", [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ];
        for (n, name, ex, ey) in cases {
            let p = Plane::from_normal(n, true);
            assert_eq!((p.name.as_str(), p.x_axis, p.y_axis), (name, ex, ey));
        }
        // any other normal: e_x x e_y = n, unit and orthogonal, e_y the projection of +z
        for n in [[1.0, 1.0, 0.0], [0.3, -0.8, 0.5], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]] {
            let p = Plane::from_normal(v(n), false);
            let (ex, ey, nn) = (v(p.x_axis), v(p.y_axis), v(p.normal));
            assert_eq!(p.name, "normal");
            assert!((nn - v(n).normalize()).norm() < 1e-15);
            assert!((ex.cross(&ey) - nn).norm() < 1e-15, "{n:?}");
            assert!((ex.norm() - 1.0).abs() < 1e-15 && (ey.norm() - 1.0).abs() < 1e-15);
            if v(n).cross(&Vector3::z()).norm() > 1e-9 {
                let up = (Vector3::z() - nn * nn.z).normalize();
                assert!((ey - up).norm() < 1e-15, "{n:?}");
            }
            // planar coordinates of a world vector are its components along e_x and e_y
            let px = p.project(p.x_axis);
            let py = p.project(p.y_axis);
            assert!((px[0] - 1.0).abs() < 1e-15 && px[1].abs() < 1e-15 && py[0].abs() < 1e-15);
        }
    }

    #[test]
    fn urdf_plane_choice_parses_names_and_normals() {
        assert_eq!("xz".parse::<PlaneChoice>(), Ok(PlaneChoice::Xz));
        assert_eq!(" ZX ".parse::<PlaneChoice>(), Ok(PlaneChoice::Xz));
        assert_eq!("xy".parse::<PlaneChoice>(), Ok(PlaneChoice::Xy));
        assert_eq!("yz".parse::<PlaneChoice>(), Ok(PlaneChoice::Yz));
        assert_eq!("auto".parse::<PlaneChoice>(), Ok(PlaneChoice::Auto));
        assert_eq!("0.6, -0.8, 0".parse::<PlaneChoice>(), Ok(PlaneChoice::Normal([0.6, -0.8, 0.0])));
        for bad in ["0,0,0", "1,0", "1,0,0,0", "nan,0,1", "inf,0,0", "side", ""] {
            let e = bad.parse::<PlaneChoice>().unwrap_err();
            assert!(e.contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn urdf_detection_takes_the_most_common_axis_then_the_canonical_order() {
        let tol = 1e-9;
        let down = -Vector3::z() * 9.81;
        let detect = |r: &[Vector3<Real>], p: &[Vector3<Real>], g: Vector3<Real>| detect_normal(r, p, g, tol);
        // two axes along +-y, one along x: the sagittal normal -y, whatever the signs
        let n = detect(&[Vector3::y(), -Vector3::y(), Vector3::x()], &[], down).unwrap();
        assert_eq!(n, -Vector3::y());
        // a tie between x and z: the x-y plane does not contain gravity, y-z (normal +x) wins;
        // without gravity the order x-z, y-z, x-y puts y-z first as well
        assert_eq!(detect(&[-Vector3::x(), Vector3::z()], &[], down).unwrap(), Vector3::x());
        assert_eq!(detect(&[-Vector3::x(), Vector3::z()], &[], Vector3::zeros()).unwrap(), Vector3::x());
        // more vertical axes than horizontal ones: still the vertical plane of the horizontal axes
        let z = Vector3::z();
        assert_eq!(detect(&[z, z, z, Vector3::y()], &[], down).unwrap(), -Vector3::y());
        // ... and the x-y plane only without gravity
        assert_eq!(detect(&[z, z, z, Vector3::y()], &[], Vector3::zeros()).unwrap(), z);
        // only vertical axes: no plane that contains gravity, an error that asks for --plane
        let e = detect(&[z, -z], &[], down).unwrap_err();
        assert!(e.contains("--plane") && e.contains("perpendicular to gravity"), "{e}");
        // an oblique horizontal common axis, oriented like the canonical normal of its largest
        // component; an oblique axis off the vertical planes is not a candidate
        let a = Vector3::new(0.6, 0.8, 0.0);
        let n = detect(&[a, a], &[Vector3::z()], down).unwrap();
        assert!((n + a).norm() < 1e-15, "{n}");
        let tilted = Vector3::new(0.0, 0.8, 0.6);
        assert_eq!(detect(&[tilted, tilted, Vector3::x()], &[], down).unwrap(), Vector3::x());
        // prismatic axes only: their cross product (x and z span the sagittal plane); x and y
        // span the horizontal plane, which does not contain gravity
        assert_eq!(detect(&[], &[Vector3::x(), Vector3::z()], down).unwrap(), -Vector3::y());
        assert!(detect(&[], &[Vector3::x(), Vector3::y()], down).unwrap_err().contains("--plane"));
        // one prismatic axis out of the sagittal plane: a vertical plane that contains it
        let n = detect(&[], &[Vector3::y()], down).unwrap();
        assert!(n.dot(&Vector3::y()).abs() < 1e-15 && n.z.abs() < 1e-15, "{n}");
        // nothing moves: the sagittal plane
        assert_eq!(detect(&[], &[], down).unwrap(), -Vector3::y());
        // many axes in many directions: linear time, and the most common direction wins
        let mut many: Vec<Vector3<Real>> =
            (0..5000).map(|k| Vector3::new((k as Real).cos(), (k as Real).sin(), 0.0)).collect();
        many.extend(std::iter::repeat_n(Vector3::x(), 10));
        assert_eq!(detect(&many, &[], down).unwrap(), Vector3::x());
    }
}
