//! Steps 7 to 10 of the loader: the planar links, the `ModelBuilder` calls, and the report.
//!
//! 7. the planar frame of every link: its origin projected onto the plane and the angle of its
//!    x axis there (the root at the planar identity); the inertial rotated into world axes
//!    (`R I R^T`), mass, planar centre of mass, and `n^T I n` about the centre of mass;
//! 8. the link shapes projected onto the plane (`geometry.rs`; collision shapes, else visual
//!    ones; meshes found below the file's directory or `mesh_dirs`), and mass properties from
//!    them where a link has no inertial and a density is given;
//! 9. the builder: gravity projected onto the plane, the root on the base (welded, floating, or
//!    the base itself when it is `world`), then depth first every joint with its limits and
//!    dynamics: fixed and locked joints weld (the child stays a frame), revolute and prismatic
//!    joints move, planar and floating root joints give three joints x, y, theta;
//! 10. mimic joints become couplings `q_j = a q_i + b` and `<loop_joint>` elements loop joints
//!     (`ModelBuilder::add_coupling`, `ModelBuilder::add_loop_joint`), then the model is built;
//!
//! and the report: every joint's role, every link's body and mass properties, the shapes on
//! their bodies.
//!
//! Cost: O(links + shapes + mesh vertices log vertices).

use super::classify::{Classes, Kind};
use super::plane::Plane;
use super::read::{Robot, iso, iso_parts};
use super::{
    JointInfo, JointRole, LinkInfo, LoadOptions, LoopJointKind, PlanarLoopJoint, RawLoopJoint, Report, fmt3,
    joint_error, limits,
};
use crate::builder::{BASE, JointSpec, ModelBuilder};
use crate::error::{Error, Result};
use crate::geometry::{self, LinkShape, PlanarShape, Projector, RobotGeometry};
use crate::joint::JointLimits;
use crate::model::{LoopJointType, Model};
use crate::spatial::{Inertia, Real, Transform};
use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Steps 7 and 8 for every link, in file order.
pub(super) struct Links {
    /// The planar frame of every link in the world.
    pub frames: Vec<Transform>,
    /// The planar mass properties in the link's planar frame.
    pub inertias: Vec<Inertia>,
    /// The planar shapes in the link's planar frame, each with `collision` or `visual`.
    pub shapes: Vec<Vec<(PlanarShape, &'static str)>>,
    /// Where the mass properties came from: `inertial`, `geometry` or `none`.
    pub sources: Vec<&'static str>,
}

/// Steps 7 and 8: planar frames, inertias and shapes of every link.
pub(super) fn links(
    robot: &Robot<'_>,
    plane: &Plane,
    base_dir: Option<&Path>,
    options: &LoadOptions,
    warnings: &mut Vec<String>,
) -> Links {
    let mut frames: Vec<Transform> = robot
        .pose_w
        .iter()
        .map(|p| {
            let o = plane.project(p.translation.vector.into());
            Transform::new(plane.angle_of(&p.rotation.to_rotation_matrix()), o)
        })
        .collect();
    // the root sits on the builder's base (or floating base) at the planar identity, whatever
    // angle its 3-D axes project to
    frames[robot.root] = Transform::IDENTITY;
    let mut inertias: Vec<Inertia> = Vec::with_capacity(robot.links.len());
    for (l, link) in robot.links.iter().enumerate() {
        inertias.push(match &link.inertial {
            Some(i) => planar_inertia(plane, &robot.pose_w[l], &frames[l], i),
            None => Inertia::ZERO,
        });
    }
    let mut shapes: Vec<Vec<(PlanarShape, &'static str)>> = Vec::with_capacity(robot.links.len());
    for (l, link) in robot.links.iter().enumerate() {
        let (list, source) = if !link.collision.is_empty() {
            (&link.collision, "collision")
        } else {
            (&link.visual, "visual")
        };
        let mut out = Vec::new();
        for (origin, g) in list {
            let shape_w = robot.pose_w[l] * origin;
            if let Some(s) =
                planar_shape(plane, &shape_w, &frames[l], g, base_dir, options, &link.name, warnings)
            {
                out.push((s, source));
            }
        }
        shapes.push(out);
    }
    let sources = mass_from_geometry(robot, &shapes, options.density, &mut inertias);
    Links { frames, inertias, shapes, sources }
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

/// Step 8: the mass properties of every link without an inertial from its shapes at areal
/// density `density`; the source of every link's mass properties.
fn mass_from_geometry(
    robot: &Robot<'_>,
    shapes: &[Vec<(PlanarShape, &'static str)>],
    density: Option<Real>,
    inertias: &mut [Inertia],
) -> Vec<&'static str> {
    let mut sources = vec!["inertial"; robot.links.len()];
    for (l, link) in robot.links.iter().enumerate() {
        if link.inertial.is_none() {
            sources[l] = "none";
            if let Some(rho) = density {
                let list: Vec<(Transform, parry2d_f64::shape::SharedShape)> =
                    shapes[l].iter().map(|(s, _)| (s.pose, s.shape.clone())).collect();
                if !list.is_empty() && rho.is_finite() && rho > 0.0 {
                    inertias[l] = geometry::mass_from_shapes(&list, rho);
                    sources[l] = "geometry";
                }
            }
        }
    }
    sources
}

/// Step 8 for one URDF geometry whose frame is `shape_w` in the world: its planar shape in the
/// link's planar frame `frame`, or `None` (a shape without area, or a mesh that cannot be
/// read, with a warning naming the link).
fn planar_shape(
    plane: &Plane,
    shape_w: &Isometry3<Real>,
    frame: &Transform,
    g: &urdf_rs::Geometry,
    base_dir: Option<&Path>,
    options: &LoadOptions,
    link: &str,
    warnings: &mut Vec<String>,
) -> Option<PlanarShape> {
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
            let s = scale.map(|s| s.0).unwrap_or([1.0; 3]);
            let scaled = |p: &[Real; 3]| project([p[0] * s[0], p[1] * s[1], p[2] * s[2]]);
            mesh_shape(filename, &scaled, base_dir, options, link, warnings)
        }
    }
}

/// Step 8 for a mesh: the convex hull of its vertices, each mapped by `project` into the link's
/// planar frame; `None` with a warning when it is missing, over the size cap, unreadable, empty
/// or without area.
fn mesh_shape(
    filename: &str,
    project: &dyn Fn(&[Real; 3]) -> [Real; 2],
    base_dir: Option<&Path>,
    options: &LoadOptions,
    link: &str,
    warnings: &mut Vec<String>,
) -> Option<PlanarShape> {
    let Some(path) = resolve_mesh(filename, base_dir, &options.mesh_dirs) else {
        warnings.push(format!("link `{link}`: mesh `{filename}` not found; its shape is skipped"));
        return None;
    };
    let read = limits::read_mesh_capped(&path, options.max_mesh_size).and_then(|(bytes, size)| {
        match size > options.max_mesh_size {
            true => Err(format!(
                "mesh `{filename}` ({}) is {size} bytes, over the cap of {} bytes (--max-mesh-size, LoadOptions::max_mesh_size)",
                path.display(),
                options.max_mesh_size
            )),
            false => geometry::mesh_vertices(&path, &bytes),
        }
    });
    match read {
        Ok(v) if v.is_empty() => {
            warnings.push(format!("link `{link}`: mesh `{filename}` has no vertices; skipped"));
            None
        }
        Ok(v) => {
            let pts: Vec<[Real; 2]> = v.iter().map(project).collect();
            let shape = geometry::hull_shape(&pts);
            if shape.is_none() {
                warnings.push(format!("link `{link}`: mesh `{filename}` projects to no area; skipped"));
            }
            shape
        }
        Err(e) => {
            warnings.push(format!("link `{link}`: {e}; its shape is skipped"));
            None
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

/// Where steps 9 and 10 put the robot: what the report needs beside the model and the builder.
pub(super) struct Placement {
    /// Planar gravity (model coordinates).
    pub gravity: [Real; 2],
    /// Whether the root has a planar floating base.
    pub floating_root: bool,
    /// The body of every moving joint (by joint index).
    pub body_of_joint: HashMap<usize, usize>,
    /// The q indices of x, y, theta of every planar joint (by joint index).
    pub planar_roles: HashMap<usize, [usize; 3]>,
    /// The loop joints reduced to the plane.
    pub loop_joints: Vec<PlanarLoopJoint>,
}

/// What one joint added to the builder.
enum Added {
    /// A weld: no joint variable.
    Weld,
    /// One moving joint on this body.
    Body(usize),
    /// Three joints x, y, theta with these q indices.
    Planar([usize; 3]),
}

/// Steps 9 and 10: the builder's calls, then the model.
pub(super) fn model(
    robot: &Robot<'_>,
    plane: &Plane,
    classes: &Classes,
    links: &Links,
    options: &LoadOptions,
    warnings: &mut Vec<String>,
) -> Result<(Model, ModelBuilder, Placement)> {
    let mut b = ModelBuilder::new();
    let gravity = planar_gravity(plane, options.gravity, warnings);
    b.gravity(gravity);
    let floating_root = add_root(&mut b, robot, classes.floating_root, links.inertias[robot.root], warnings)?;
    let mut planar_roles: HashMap<usize, [usize; 3]> = HashMap::new();
    let mut body_of_joint: HashMap<usize, usize> = HashMap::new();
    for &l in &robot.order {
        let Some(j) = robot.parent_joint[l] else { continue };
        match add_joint(&mut b, robot, plane, links, j, l, classes.kinds[j], warnings)? {
            Added::Weld => {}
            Added::Body(body) => {
                body_of_joint.insert(j, body);
            }
            Added::Planar(indices) => {
                planar_roles.insert(j, indices);
            }
        }
    }
    // mimic joints -> couplings, <loop_joint> -> loop joints (closed by the loop projection)
    for m in &classes.mimics {
        b.add_coupling(&m.joint, &m.leader, m.multiplier, m.offset)
            .map_err(|e| joint_error(robot.file, &m.joint, format!("mimic: {e}")))?;
    }
    let loop_joints = add_loop_joints(&mut b, robot, plane, &links.frames, options.tolerance)?;
    let model = b.build()?;
    Ok((model, b, Placement { gravity, floating_root, body_of_joint, planar_roles, loop_joints }))
}

/// The name of a link in the builder: a root link named `world` is the fixed base itself.
fn builder_name<'n>(robot: &Robot<'_>, link: &'n str) -> &'n str {
    let root = robot.urdf.links[robot.root].name.as_str();
    if link == root && root == BASE { BASE } else { link }
}

/// Step 9, gravity: its projection onto the plane, with a warning for the part the plane drops.
fn planar_gravity(plane: &Plane, gravity: [Real; 3], warnings: &mut Vec<String>) -> [Real; 2] {
    let gv = Vector3::from(gravity);
    let planar = plane.project(gv.into());
    let out_of_plane = gv.dot(&plane.n()).abs();
    if out_of_plane > 1e-9 * (1.0 + gv.norm()) {
        let kept = planar[0].hypot(planar[1]);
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
    planar
}

/// Step 9, the root: a link `world` is the base (its mass and `floating_root` ignored with
/// warnings), any other root floats or is welded to the base. Returns whether it floats.
fn add_root(
    b: &mut ModelBuilder,
    robot: &Robot<'_>,
    floating_root: bool,
    inertia: Inertia,
    warnings: &mut Vec<String>,
) -> Result<bool> {
    let root_name = &robot.urdf.links[robot.root].name;
    if root_name == BASE {
        if inertia.m > 0.0 {
            warnings.push("link `world` has mass; it is the fixed base and its mass is ignored".into());
        }
        if floating_root {
            warnings.push("the root link is `world`: the floating-base option is ignored".into());
        }
        return Ok(false);
    }
    if floating_root {
        b.add_floating_base(root_name, BASE, inertia)?;
    } else {
        b.add_body(root_name, BASE, JointSpec::fixed(&format!("{root_name}__world")), inertia)?;
    }
    Ok(floating_root)
}

/// Step 9 for joint `j` whose child is link `l`: the child's body (or frame) on its parent, at
/// the child's planar frame relative to the parent's.
fn add_joint(
    b: &mut ModelBuilder,
    robot: &Robot<'_>,
    plane: &Plane,
    links: &Links,
    j: usize,
    l: usize,
    kind: Kind,
    warnings: &mut Vec<String>,
) -> Result<Added> {
    let joint = &robot.urdf.joints[j];
    let p = robot.link_index[joint.parent.link.as_str()];
    // the child's planar frame in the parent's, as plnr(angle, origin)
    let rel = {
        let fp = links.frames[p];
        let fc = links.frames[l];
        let origin = fp.apply_point(fc.r);
        Transform::new(fc.angle() - fp.angle(), origin)
    };
    let spec_at = |spec: JointSpec| spec.at_pose(rel.r[0], rel.r[1], rel.angle());
    let parent_name = builder_name(robot, &joint.parent.link);
    let lim = joint_limits(robot, joint, kind, warnings);
    let with_props = |mut spec: JointSpec| -> JointSpec {
        spec.limits = lim;
        if let Some(d) = &joint.dynamics {
            spec = spec.damping(d.damping).friction(d.friction);
        }
        spec
    };
    let child = &joint.child.link;
    let inertia = links.inertias[l];
    Ok(match kind {
        Kind::Weld | Kind::Locked { .. } => {
            b.add_body(child, parent_name, spec_at(JointSpec::fixed(&joint.name)), inertia)?;
            Added::Weld
        }
        Kind::Revolute { cw } => {
            let spec =
                if cw { JointSpec::revolute_cw(&joint.name) } else { JointSpec::revolute(&joint.name) };
            Added::Body(b.add_body(child, parent_name, with_props(spec_at(spec)), inertia)?)
        }
        Kind::Prismatic { axis } => {
            let spec = JointSpec::prismatic(&joint.name, axis);
            Added::Body(b.add_body(child, parent_name, with_props(spec_at(spec)), inertia)?)
        }
        Kind::Planar3 => {
            Added::Planar(add_planar3(b, robot, plane, j, parent_name, rel, links.frames[l], inertia)?)
        }
    })
}

/// Step 9 for a joint's `<limit>`: the position, effort and velocity limits the model keeps; a
/// zero effort or velocity and equal position limits are exporters' placeholders for none (a
/// warning lists them, unless the joint is welded).
fn joint_limits(
    robot: &Robot<'_>,
    joint: &urdf_rs::Joint,
    kind: Kind,
    warnings: &mut Vec<String>,
) -> JointLimits {
    let mut placeholders = Vec::new();
    let mut lim = JointLimits::default();
    if robot.pre.joints_with_limit.contains(&joint.name) {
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
    if !placeholders.is_empty() && !matches!(kind, Kind::Weld | Kind::Locked { .. }) {
        warnings.push(format!(
            "joint `{}`: {} read as placeholders (no limit)",
            joint.name,
            placeholders.join(", ")
        ));
    }
    lim
}

/// Step 9 for planar or floating joint `j` at `rel` on its parent: prismatic x and y along the
/// world plane's axes (expressed in the joint frame, whose world angle is that of the child's
/// planar frame), then revolute theta carrying the child. Returns the three q indices.
fn add_planar3(
    b: &mut ModelBuilder,
    robot: &Robot<'_>,
    plane: &Plane,
    j: usize,
    parent_name: &str,
    rel: Transform,
    child_frame: Transform,
    inertia: Inertia,
) -> Result<[usize; 3]> {
    let joint = &robot.urdf.joints[j];
    let name = &joint.name;
    // the two massless bodies between x, y and theta take names no link has
    let mut bx = format!("{name}_x");
    let mut by = format!("{name}_y");
    while b.has_link(&bx) || robot.link_index.contains_key(bx.as_str()) {
        bx.push('_');
    }
    while b.has_link(&by) || robot.link_index.contains_key(by.as_str()) {
        by.push('_');
    }
    // translations along the world-plane axes, expressed in the joint frame
    let (s, c) = child_frame.angle().sin_cos();
    let ux = [c, -s];
    let uy = [s, c];
    let x_spec = JointSpec::prismatic(&format!("{name}_x"), ux).at_pose(rel.r[0], rel.r[1], rel.angle());
    let i0 = b.add_body(&bx, parent_name, x_spec, Inertia::ZERO)?;
    b.add_body(&by, &bx, JointSpec::prismatic(&format!("{name}_y"), uy), Inertia::ZERO)?;
    let spec = JointSpec::revolute(&format!("{name}_theta"));
    let cw = robot.axis_w(j).dot(&plane.n()) < 0.0 && joint.joint_type == urdf_rs::JointType::Planar;
    let spec = if cw { JointSpec::revolute_cw(&format!("{name}_theta")) } else { spec };
    b.add_body(&joint.child.link, &by, spec, inertia)?;
    Ok([i0 - 1, i0, i0 + 1])
}

/// Step 10: every `<loop_joint>` reduced to the plane and added to the builder.
fn add_loop_joints(
    b: &mut ModelBuilder,
    robot: &Robot<'_>,
    plane: &Plane,
    frames: &[Transform],
    tol: Real,
) -> Result<Vec<PlanarLoopJoint>> {
    let mut loop_joints = Vec::new();
    for raw in &robot.pre.loop_joints {
        let lj = planar_loop_joint(robot, raw, plane, frames, tol)?;
        let kind = match raw.kind {
            LoopJointKind::Revolute => LoopJointType::Revolute,
            LoopJointKind::Prismatic => LoopJointType::Prismatic { axis: lj.axis },
            LoopJointKind::Fixed => LoopJointType::Weld,
        };
        b.add_loop_joint(
            &raw.name,
            kind,
            builder_name(robot, &raw.parent),
            lj.frame_in_parent,
            builder_name(robot, &raw.child),
            lj.frame_in_child,
        )
        .map_err(|e| joint_error(robot.file, &raw.name, format!("loop joint: {e}")))?;
        loop_joints.push(lj);
    }
    Ok(loop_joints)
}

/// Step 10 for one `<loop_joint>`: its frame on each link in the links' planar frames, and a
/// revolute axis along the normal or a prismatic axis in the plane (else not planar).
fn planar_loop_joint(
    robot: &Robot<'_>,
    raw: &RawLoopJoint,
    plane: &Plane,
    frames: &[Transform],
    tol: Real,
) -> Result<PlanarLoopJoint> {
    let bad = |reason: String| joint_error(robot.file, &raw.name, reason);
    let a = *robot
        .link_index
        .get(raw.parent.as_str())
        .ok_or_else(|| bad(format!("parent link `{}` does not exist", raw.parent)))?;
    let bl = *robot
        .link_index
        .get(raw.child.as_str())
        .ok_or_else(|| bad(format!("child link `{}` does not exist", raw.child)))?;
    if a == bl {
        return Err(bad("a loop joint needs two different links".into()));
    }
    let to_planar = |link: usize, xyz: [Real; 3], rpy: [Real; 3]| -> (Transform, Isometry3<Real>) {
        let w = robot.pose_w[link] * iso_parts(xyz, rpy);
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

/// The report: every joint's role and every link's body, mass properties and shapes.
pub(super) fn report(
    robot: &Robot<'_>,
    plane: Plane,
    classes: Classes,
    links: &Links,
    b: &ModelBuilder,
    placement: Placement,
    warnings: Vec<String>,
) -> Report {
    let (link_infos, geometry) = link_infos(robot, links, b);
    Report {
        robot: robot.urdf.name.clone(),
        file: robot.file.to_string(),
        plane,
        gravity: placement.gravity,
        joints: joint_infos(robot, &classes.kinds, &placement),
        links: link_infos,
        root: robot.urdf.links[robot.root].name.clone(),
        floating_base: placement.floating_root,
        mimics: classes.mimics,
        loop_joints: placement.loop_joints,
        geometry,
        warnings,
    }
}

/// Every URDF joint, in file order, and what it became.
fn joint_infos(robot: &Robot<'_>, kinds: &[Kind], placement: &Placement) -> Vec<JointInfo> {
    let mut joints = Vec::with_capacity(robot.urdf.joints.len());
    for (j, joint) in robot.urdf.joints.iter().enumerate() {
        let role = match kinds[j] {
            Kind::Weld => JointRole::Fixed,
            Kind::Locked { value, nonplanar } => JointRole::Locked { value, nonplanar },
            Kind::Revolute { .. } | Kind::Prismatic { .. } => {
                JointRole::Moving { index: placement.body_of_joint[&j] - 1 }
            }
            Kind::Planar3 => JointRole::Planar { indices: placement.planar_roles[&j] },
        };
        joints.push(JointInfo {
            name: joint.name.clone(),
            urdf_type: type_name(&joint.joint_type).to_string(),
            parent: joint.parent.link.clone(),
            child: joint.child.link.clone(),
            axis_world: robot.axis_w(j).into(),
            role,
        });
    }
    joints
}

/// Every URDF link, in file order, on its body; and every link shape on its body.
fn link_infos(robot: &Robot<'_>, links: &Links, b: &ModelBuilder) -> (Vec<LinkInfo>, RobotGeometry) {
    let mut infos = Vec::with_capacity(robot.links.len());
    let mut geometry = RobotGeometry::default();
    for (l, link) in robot.links.iter().enumerate() {
        let (body, link_x_body) =
            b.link_placement(builder_name(robot, &link.name)).unwrap_or((0, Transform::IDENTITY));
        let fr = links.frames[l];
        let inertia = links.inertias[l];
        infos.push(LinkInfo {
            name: link.name.clone(),
            body,
            pose_world: [fr.r[0], fr.r[1], fr.angle()],
            mass: inertia.m,
            com: inertia.com(),
            i_com: inertia.i_com(),
            inertia_source: links.sources[l],
        });
        for (s, source) in &links.shapes[l] {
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
    (infos, geometry)
}

/// The URDF name of a joint type.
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
