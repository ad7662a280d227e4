//! Steps 1 to 4 of the loader: URDF text -> the checked robot at its reference configuration.
//!
//! 1. the source: URDF text (a string that starts with `<`) or a file, measured against the
//!    size and depth caps (`limits.rs`) before any parser runs; a `.xacro` file is refused;
//!    the pre-pass over the XML (`xml.rs`), then urdf-rs on the pre-pass's sanitised copy;
//! 2. the tree: every joint's parent and child exist, no link has two parents, exactly one
//!    root, every link reachable from it (else a cycle);
//! 3. every inertial (finite, non-negative mass, symmetric positive semi-definite tensor,
//!    repaired on request by `repair.rs`) and every joint (axis, origin, limits, dynamics,
//!    mimic); then the locks (the joint exists, the value fits its type and limits);
//! 4. the world pose of every link and joint frame at the reference configuration (every
//!    moving joint at 0, every locked joint at its lock value), depth first.
//!
//! Cost: O(size of the file + links).

use super::{LoadOptions, MimicSpec, fmt3, joint_error, limits, link_error, repair, xml};
use crate::error::{Error, Result};
use crate::spatial::Real;
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::borrow::Cow;
use std::collections::HashMap;
use std::path::Path;

/// The URDF text, the name errors give it, and the directory its meshes are looked up from.
pub(super) struct Source<'a> {
    /// The text, without a leading byte-order mark.
    pub text: Cow<'a, str>,
    /// The file name, or `<string>`.
    pub file: String,
    /// The directory of the file (`None` for text).
    pub base_dir: Option<&'a Path>,
}

/// Step 1, the caps: URDF text or a file's contents, within the size and depth caps.
pub(super) fn source<'a>(path_or_string: &'a str, options: &LoadOptions) -> Result<Source<'a>> {
    let text = path_or_string.trim_start_matches('\u{feff}');
    if text.trim_start().starts_with('<') {
        limits::check_size(text, "<string>", options.max_file_size)?;
        limits::check_depth(text, "<string>", options.max_depth)?;
        return Ok(Source { text: Cow::Borrowed(text), file: "<string>".into(), base_dir: None });
    }
    let path = Path::new(path_or_string);
    let file = path_or_string.to_string();
    if path.extension().and_then(|e| e.to_str()) == Some("xacro") {
        return Err(Error::UrdfXacro { file, reason: "the file name ends in .xacro".into() });
    }
    let mut text = limits::read_capped(path, &file, options.max_file_size)?;
    // the byte-order marks are cut in place, so that a large file is not copied
    let marks = text.len() - text.trim_start_matches('\u{feff}').len();
    text.drain(..marks);
    limits::check_depth(&text, &file, options.max_depth)?;
    Ok(Source { text: Cow::Owned(text), file, base_dir: path.parent() })
}

/// The parsed text: urdf-rs's robot and what the pre-pass learned beside it.
pub(super) struct Document {
    /// The robot as urdf-rs reads the sanitised copy of the text.
    pub urdf: urdf_rs::Robot,
    /// The pre-pass's findings (limits and inertials present, loop joints).
    pub pre: xml::PrePass,
}

/// Step 1, the parsers: the pre-pass (its warnings into `warnings`), then urdf-rs.
pub(super) fn parse(source: &Source<'_>, warnings: &mut Vec<String>) -> Result<Document> {
    let mut pre = xml::pre_pass(&source.file, &source.text)?;
    warnings.append(&mut pre.warnings);
    let urdf = urdf_rs::read_from_string(&pre.urdf_rs_text)
        .map_err(|e| Error::UrdfSyntax { file: source.file.clone(), reason: e.to_string() })?;
    Ok(Document { urdf, pre })
}

/// A link with its checked inertial (`None` when the file gives none) and its shapes.
pub(super) struct Link3 {
    /// Name.
    pub name: String,
    /// The inertial, repaired when `repair_inertia` asked for it.
    pub inertial: Option<urdf_rs::Inertial>,
    /// The visual shapes in the link frame.
    pub visual: Vec<(Isometry3<Real>, urdf_rs::Geometry)>,
    /// The collision shapes in the link frame.
    pub collision: Vec<(Isometry3<Real>, urdf_rs::Geometry)>,
}

impl Link3 {
    /// Whether the link carries no mass (no inertial, or a zero mass).
    pub fn is_massless(&self) -> bool {
        self.inertial.as_ref().is_none_or(|i| i.mass.value == 0.0)
    }
}

/// The checked robot at its reference configuration, which every later step reads.
pub(super) struct Robot<'a> {
    /// The robot as urdf-rs read it.
    pub urdf: &'a urdf_rs::Robot,
    /// The pre-pass's findings.
    pub pre: &'a xml::PrePass,
    /// The file name, or `<string>`.
    pub file: &'a str,
    /// Link name -> index in `urdf.links`.
    pub link_index: HashMap<&'a str, usize>,
    /// Joint name -> index in `urdf.joints`.
    pub joint_by_name: HashMap<&'a str, usize>,
    /// The joint whose child each link is (`None` for the root).
    pub parent_joint: Vec<Option<usize>>,
    /// The links in depth-first order from the root.
    pub order: Vec<usize>,
    /// The root link.
    pub root: usize,
    /// Every link, in file order.
    pub links: Vec<Link3>,
    /// The mimic joints, in file order.
    pub mimics: Vec<MimicSpec>,
    /// The locked joints and their values.
    pub locks: HashMap<String, Real>,
    /// The world pose of every link.
    pub pose_w: Vec<Isometry3<Real>>,
    /// The world pose of every joint frame.
    pub joint_frame_w: Vec<Isometry3<Real>>,
}

impl Robot<'_> {
    /// Joint `j`'s unit axis in world coordinates at the reference configuration.
    pub fn axis_w(&self, j: usize) -> Vector3<Real> {
        let a = Vector3::from(self.urdf.joints[j].axis.xyz.0);
        let a = if a.norm() > 0.0 { a.normalize() } else { a };
        self.joint_frame_w[j].rotation * a
    }

    /// Whether joint `j` is not locked.
    pub fn is_free(&self, j: usize) -> bool {
        !self.locks.contains_key(&self.urdf.joints[j].name)
    }
}

/// Steps 2 to 4: the tree, the inertials, the joints and the locks, then the world poses.
pub(super) fn check<'a>(
    doc: &'a Document,
    file: &'a str,
    options: &LoadOptions,
    warnings: &mut Vec<String>,
) -> Result<Robot<'a>> {
    let robot = &doc.urdf;
    let Tree { link_index, parent_joint, order, root } = tree(file, robot)?;
    let mut links = Vec::with_capacity(robot.links.len());
    for l in &robot.links {
        links.push(link(file, l, &doc.pre, options.repair_inertia, warnings)?);
    }
    let joint_by_name: HashMap<&str, usize> =
        robot.joints.iter().enumerate().map(|(i, j)| (j.name.as_str(), i)).collect();
    let mut mimics = Vec::new();
    for joint in &robot.joints {
        mimics.extend(check_joint(file, joint, &doc.pre, &joint_by_name)?);
    }
    let locks = locks(file, robot, &doc.pre, &joint_by_name, options, warnings)?;
    let (pose_w, joint_frame_w) = poses(robot, &link_index, &parent_joint, &order, &locks);
    Ok(Robot {
        urdf: robot,
        pre: &doc.pre,
        file,
        link_index,
        joint_by_name,
        parent_joint,
        order,
        root,
        links,
        mimics,
        locks,
        pose_w,
        joint_frame_w,
    })
}

/// A URDF pose as an isometry (rpy as fixed-axis roll, pitch, yaw).
pub(super) fn iso(p: &urdf_rs::Pose) -> Isometry3<Real> {
    let t = Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]);
    let r = UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]);
    Isometry3::from_parts(t, r)
}

/// An xyz and an rpy as an isometry.
pub(super) fn iso_parts(xyz: [Real; 3], rpy: [Real; 3]) -> Isometry3<Real> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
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
    let jerr = |joint: &str, reason: String| joint_error(file, joint, reason);
    let lerr = |link: &str, reason: String| link_error(file, link, reason);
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

/// Step 3 for one link: its inertial checked (when the file gives one) and its shapes' poses.
fn link(
    file: &str,
    l: &urdf_rs::Link,
    pre: &xml::PrePass,
    repair_inertia: bool,
    warnings: &mut Vec<String>,
) -> Result<Link3> {
    let mut inertial =
        if pre.links_with_inertial.contains(&l.name) { Some(l.inertial.clone()) } else { None };
    if let Some(i) = &mut inertial {
        check_inertial(&l.name, i, repair_inertia, warnings).map_err(|r| link_error(file, &l.name, r))?;
    }
    Ok(Link3 {
        name: l.name.clone(),
        inertial,
        visual: l.visual.iter().map(|v| (iso(&v.origin), v.geometry.clone())).collect(),
        collision: l.collision.iter().map(|v| (iso(&v.origin), v.geometry.clone())).collect(),
    })
}

/// Step 3 for one inertial: a finite non-negative mass and a finite symmetric positive
/// semi-definite tensor (within rounding, or repaired when `repair` is set), a warning when its
/// principal moments violate the triangle inequality.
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
        eig = repair_tensor(name, i, &mat, &eig, repair, warnings)?;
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

/// A tensor that is not positive semi-definite: an error, or with `repair` the nearest positive
/// semi-definite tensor written into `i` (with a warning) and its principal moments returned.
fn repair_tensor(
    name: &str,
    i: &mut urdf_rs::Inertial,
    mat: &Matrix3<Real>,
    eig: &Vector3<Real>,
    repair: bool,
    warnings: &mut Vec<String>,
) -> std::result::Result<Vector3<Real>, String> {
    let found = format!(
        "inertia tensor is not positive semi-definite (eigenvalues {:.4e}, {:.4e}, {:.4e})",
        eig[0], eig[1], eig[2]
    );
    let half = repair::REPAIRABLE;
    let Some((fixed, moments)) = repair::clip_to_psd(mat) else {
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
    Ok(Vector3::from(moments))
}

/// Step 3 for one joint: a non-zero finite axis, a finite origin, ordered non-negative limits,
/// non-negative dynamics, and a mimic of another existing joint (returned).
fn check_joint(
    file: &str,
    joint: &urdf_rs::Joint,
    pre: &xml::PrePass,
    joint_by_name: &HashMap<&str, usize>,
) -> Result<Option<MimicSpec>> {
    let jerr = |reason: String| joint_error(file, &joint.name, reason);
    let moving = !matches!(joint.joint_type, urdf_rs::JointType::Fixed);
    let a = Vector3::from(joint.axis.xyz.0);
    if moving && (a.norm().is_nan() || a.norm() <= 1e-12) {
        return Err(jerr(format!("zero-length axis {}", fmt3(&a))));
    }
    if !a.iter().all(|x| x.is_finite())
        || !iso(&joint.origin).translation.vector.iter().all(|x| x.is_finite())
    {
        return Err(jerr("non-finite origin or axis".into()));
    }
    if pre.joints_with_limit.contains(&joint.name) {
        let l = &joint.limit;
        if matches!(joint.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic)
            && l.lower > l.upper
        {
            return Err(jerr(format!("lower limit {} above upper limit {}", l.lower, l.upper)));
        }
        if l.effort < 0.0 || l.velocity < 0.0 {
            return Err(jerr("negative effort or velocity limit".into()));
        }
    }
    if let Some(d) = &joint.dynamics
        && (d.damping < 0.0 || d.friction < 0.0)
    {
        return Err(jerr("negative damping or friction".into()));
    }
    let Some(m) = &joint.mimic else { return Ok(None) };
    if !joint_by_name.contains_key(m.joint.as_str()) {
        return Err(jerr(format!("mimics joint `{}`, which does not exist", m.joint)));
    }
    if m.joint == joint.name {
        return Err(jerr("mimics itself".into()));
    }
    Ok(Some(MimicSpec {
        joint: joint.name.clone(),
        leader: m.joint.clone(),
        multiplier: m.multiplier.unwrap_or(1.0),
        offset: m.offset.unwrap_or(0.0),
    }))
}

/// Step 3, the locks: each names a joint; a fixed joint's lock is ignored (with a warning), a
/// multi-DoF joint locks only at 0, a limited joint only inside its limits.
fn locks(
    file: &str,
    robot: &urdf_rs::Robot,
    pre: &xml::PrePass,
    joint_by_name: &HashMap<&str, usize>,
    options: &LoadOptions,
    warnings: &mut Vec<String>,
) -> Result<HashMap<String, Real>> {
    let mut lock_values: HashMap<String, Real> = HashMap::new();
    for (name, v) in &options.locks {
        let jerr = |reason: String| joint_error(file, name, reason);
        let j = *joint_by_name
            .get(name.as_str())
            .ok_or_else(|| jerr("cannot be locked: no such joint".into()))?;
        if !v.is_finite() {
            return Err(jerr(format!("lock value {v} is not finite")));
        }
        match robot.joints[j].joint_type {
            urdf_rs::JointType::Fixed => {
                warnings.push(format!("joint `{name}` is fixed already; the lock is ignored"))
            }
            urdf_rs::JointType::Floating | urdf_rs::JointType::Planar | urdf_rs::JointType::Spherical
                if *v != 0.0 =>
            {
                return Err(jerr("a multi-DoF joint can only be locked at 0 (its identity pose)".into()));
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic => {
                let l = &robot.joints[j].limit;
                // equal limits are exporters' placeholders for none (see `build::joint_limits`)
                if pre.joints_with_limit.contains(name)
                    && l.lower < l.upper
                    && !(l.lower..=l.upper).contains(v)
                {
                    return Err(jerr(format!(
                        "locked at {v}, outside its position limits [{}, {}]",
                        l.lower, l.upper
                    )));
                }
            }
            _ => {}
        }
        lock_values.insert(name.clone(), *v);
    }
    Ok(lock_values)
}

/// Step 4: the world poses of every link and every joint frame at the reference configuration,
/// depth first (O(links)).
fn poses(
    robot: &urdf_rs::Robot,
    link_index: &HashMap<&str, usize>,
    parent_joint: &[Option<usize>],
    order: &[usize],
    locks: &HashMap<String, Real>,
) -> (Vec<Isometry3<Real>>, Vec<Isometry3<Real>>) {
    let mut pose_w: Vec<Isometry3<Real>> = vec![Isometry3::identity(); robot.links.len()];
    let mut joint_frame_w: Vec<Isometry3<Real>> = vec![Isometry3::identity(); robot.joints.len()];
    for &l in order {
        if let Some(j) = parent_joint[l] {
            let joint = &robot.joints[j];
            let p = link_index[joint.parent.link.as_str()];
            let jf = pose_w[p] * iso(&joint.origin);
            joint_frame_w[j] = jf;
            let a = Vector3::from(joint.axis.xyz.0);
            let motion = match (locks.get(&joint.name), &joint.joint_type) {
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
    (pose_w, joint_frame_w)
}
