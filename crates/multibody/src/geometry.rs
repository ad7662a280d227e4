//! Link shapes in the plane, their mass properties, and contact with the ground (parry2d-f64).
//!
//! A 3-D robot's link shapes are reduced to the plane by orthogonal projection along the plane
//! normal `n` (the silhouette seen along `n`), which keeps the extent of every shape in the
//! plane exactly, so the lowest point of a link above the ground is the lowest point of its
//! planar shape:
//!
//! 1. sphere -> disc of the same radius;
//! 2. box -> rectangle when one of its edges is parallel to `n` (the central cut), else the
//!    convex hull of its eight projected corners;
//! 3. cylinder -> disc when its axis is parallel to `n`, rectangle (length x diameter) when the
//!    axis lies in the plane, else the convex hull of its two projected end circles (sampled);
//! 4. capsule -> capsule on the projected segment (exact for every orientation), a disc when
//!    the segment projects to a point;
//! 5. mesh (STL, binary or ASCII, Wavefront OBJ and COLLADA, read by mesh-loader) -> convex
//!    hull of its projected vertices (Andrew's monotone chain, O(v log v)); other formats,
//!    unreadable files and files over the size cap are skipped with a warning.
//!
//! These reductions and the mesh readers belong to the URDF loader and need the `urdf` feature.
//!
//! Mass properties from geometry (`mass_from_shapes`) integrate a uniform areal density over
//! the planar shapes (parry's `mass_properties`), with the parallel-axis theorem to combine
//! them (RBDA eq. 2.63 in the plane). The ground is the half-space `y <= height`;
//! `ground_contacts` runs parry's `contact` query of every link shape against it: O(number of
//! shapes) after forward kinematics.

use crate::algorithms::kinematics::body_point_world;
use crate::data::Data;
use crate::model::Model;
use crate::spatial::{Inertia, Real, Transform};
use parry2d_f64::math::{Pose, Rotation, Vector};
use parry2d_f64::shape::{Ball, Capsule, HalfSpace, SharedShape};
#[cfg(feature = "urdf")]
use parry2d_f64::shape::{ConvexPolygon, Cuboid};
#[cfg(feature = "urdf")]
use std::path::Path;

/// What a planar link shape is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapeKind {
    /// A disc (sphere, or cylinder seen along its axis).
    Disc,
    /// A rectangle (box, or cylinder seen from its side).
    Rectangle,
    /// A capsule.
    Capsule,
    /// The convex hull of projected points (mesh, tilted box or cylinder).
    ConvexHull,
}

impl ShapeKind {
    /// A short lower-case name.
    pub fn name(&self) -> &'static str {
        match self {
            ShapeKind::Disc => "disc",
            ShapeKind::Rectangle => "rectangle",
            ShapeKind::Capsule => "capsule",
            ShapeKind::ConvexHull => "convex hull",
        }
    }
}

/// One planar shape of a link.
#[derive(Clone, Debug)]
pub struct LinkShape {
    /// The link (URDF name) the shape belongs to.
    pub link: String,
    /// The body of the model the link is on (0 = fixed base).
    pub body: usize,
    /// `shape_x_body`: the shape's frame in body coordinates (`Transform::new(angle, origin)`).
    pub shape_x_body: Transform,
    /// The shape in its own frame.
    pub shape: SharedShape,
    /// What it is.
    pub kind: ShapeKind,
    /// `"collision"` or `"visual"`: which URDF element it came from.
    pub source: &'static str,
}

impl LinkShape {
    /// The shape's pose in the world from the body poses in `data` (after forward kinematics).
    pub fn world_pose(&self, data: &Data) -> Pose {
        let o = body_point_world(data, self.body, self.shape_x_body.r);
        // the world angle is the body's plus the shape's: its cosine and sine by the sum
        // formulas (no atan2 on a hot path)
        let (b, e) = (&data.x_world[self.body], &self.shape_x_body);
        let (c, s) = (b.c * e.c - b.s * e.s, b.s * e.c + b.c * e.s);
        Pose::from_parts(Vector::new(o[0], o[1]), Rotation::from_cos_sin_unchecked(c, s))
    }

    /// Signed height of the shape's lowest point above the ground (negative: below it). Every
    /// shape is convex, so its lowest point is the bottom of its tight bounding box: the signed
    /// distance to the half-space `y <= height` that parry's contact query gives (tested). A
    /// capsule's and a disc's in closed form: the lower end point of the segment, or the centre,
    /// less the radius (the same box, without forming the pose and the box).
    pub fn height_above(&self, data: &Data, ground: &Ground) -> Real {
        match ClosedForm::of(self) {
            Some(lowest) => lowest.height(&data.x_world[self.body], ground),
            None => self.box_height(data, ground),
        }
    }

    /// The signed height of the bottom of the shape's bounding box at its world pose.
    fn box_height(&self, data: &Data, ground: &Ground) -> Real {
        self.shape.compute_aabb(&self.world_pose(data)).mins.y - ground.height
    }
}

/// The closed form of a capsule's or a disc's lowest point, with its points in body coordinates,
/// shared by [`LinkShape::height_above`] and [`GroundQuery`] so that both give the same numbers.
#[derive(Clone, Copy, Debug)]
enum ClosedForm {
    /// A capsule: the end points of its segment, and its radius.
    Segment([Real; 2], [Real; 2], Real),
    /// A disc: its centre, and its radius.
    Disc([Real; 2], Real),
}

impl ClosedForm {
    /// The closed form of `s`, `None` when it is neither a capsule nor a disc.
    fn of(s: &LinkShape) -> Option<Self> {
        let in_body = |p: [Real; 2]| s.shape_x_body.inv_apply_point(p);
        if let Some(c) = s.shape.as_capsule() {
            let (a, b) = (c.segment.a, c.segment.b);
            Some(ClosedForm::Segment(in_body([a.x, a.y]), in_body([b.x, b.y]), c.radius))
        } else {
            s.shape.as_ball().map(|b| ClosedForm::Disc(s.shape_x_body.r, b.radius))
        }
    }

    /// The signed height above `ground` on a body whose world transform is `x` (`data.x_world`).
    #[inline(always)]
    fn height(&self, x: &Transform, ground: &Ground) -> Real {
        let world_y = |p: [Real; 2]| x.inv_apply_point(p)[1];
        match *self {
            ClosedForm::Segment(a, b, r) => world_y(a).min(world_y(b)) - r - ground.height,
            ClosedForm::Disc(c, r) => world_y(c) - r - ground.height,
        }
    }
}

/// Every planar shape of a robot.
#[derive(Clone, Debug, Default)]
pub struct RobotGeometry {
    /// The shapes, in the order of the links.
    pub shapes: Vec<LinkShape>,
}

/// The ground: the half-space `y <= height` in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    /// Height of the ground surface.
    pub height: Real,
}

impl Default for Ground {
    fn default() -> Self {
        Ground { height: 0.0 }
    }
}

/// A link shape that touches or penetrates the ground.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundContact {
    /// The link.
    pub link: String,
    /// Its body.
    pub body: usize,
    /// Signed distance to the ground surface: negative when penetrating.
    pub distance: Real,
    /// Penetration depth `max(0, -distance)`.
    pub penetration: Real,
    /// The deepest (or closest) point of the shape, world coordinates.
    pub point: [Real; 2],
}

/// Which link shapes are within `margin` of the ground (touching: `distance <= margin`), with
/// their signed distances. `data` must hold the body poses (`forward_kinematics`).
pub fn ground_contacts(
    geometry: &RobotGeometry,
    data: &Data,
    ground: &Ground,
    margin: Real,
) -> Vec<GroundContact> {
    let half = HalfSpace::new(Vector::new(0.0, 1.0));
    let ground_pose = Pose::new(Vector::new(0.0, ground.height), 0.0);
    let mut out = Vec::new();
    for s in &geometry.shapes {
        let pose = s.world_pose(data);
        if let Ok(Some(c)) =
            parry2d_f64::query::contact(&ground_pose, &half, &pose, s.shape.as_ref(), margin.max(0.0))
            && c.dist <= margin
        {
            out.push(GroundContact {
                link: s.link.clone(),
                body: s.body,
                distance: c.dist,
                penetration: (-c.dist).max(0.0),
                point: [c.point2.x, c.point2.y],
            });
        }
    }
    out
}

/// The lowest point of every shape above the ground as `(link, signed distance)`: the same
/// query without a margin, for a fall detector that wants all distances.
pub fn ground_distances(geometry: &RobotGeometry, data: &Data, ground: &Ground) -> Vec<(String, Real)> {
    geometry.shapes.iter().map(|s| (s.link.clone(), s.height_above(data, ground))).collect()
}

/// A skeleton of a model for contact queries where no link shapes are known: on every body
/// `i >= 1`, one capsule of radius `radius` from the body's origin (its joint) to each child's
/// joint origin, to each of its frames and to its centre of mass; a lone disc at the origin for a
/// body with none of these. The lowest point of a capsule is one of its end points (less the
/// radius), so with `radius = 0` the ground query finds the lowest joint, frame or centre of
/// mass of each link.
pub fn skeleton(model: &Model, radius: Real) -> RobotGeometry {
    let r = radius.max(0.0);
    let mut shapes = Vec::new();
    for i in 1..model.nb {
        let mut ends: Vec<[Real; 2]> = model.children[i].iter().map(|&c| model.x_tree[c].r).collect();
        ends.extend(model.frames.iter().filter(|f| f.body == i).map(|f| f.frame_x_body.r));
        if model.inertia[i].m > 0.0 {
            ends.push(model.inertia[i].com());
        }
        let mut any = false;
        for e in ends {
            if e[0].hypot(e[1]) > 1e-12 {
                any = true;
                shapes.push(LinkShape {
                    link: model.body_names[i].clone(),
                    body: i,
                    shape_x_body: Transform::IDENTITY,
                    shape: SharedShape::new(Capsule::new(Vector::new(0.0, 0.0), Vector::new(e[0], e[1]), r)),
                    kind: ShapeKind::Capsule,
                    source: "skeleton",
                });
            }
        }
        if !any {
            shapes.push(LinkShape {
                link: model.body_names[i].clone(),
                body: i,
                shape_x_body: Transform::IDENTITY,
                shape: SharedShape::new(Ball::new(r)),
                kind: ShapeKind::Disc,
                source: "skeleton",
            });
        }
    }
    RobotGeometry { shapes }
}

impl RobotGeometry {
    /// The shapes for contact: a link's `collision` shapes where it has any, else its `visual`
    /// ones; then, for every body of `model` with no shape at all, its [`skeleton`] capsules
    /// (radius `radius`), so that every moving body takes part in the ground query.
    pub fn for_contact(&self, model: &Model, radius: Real) -> RobotGeometry {
        let mut shapes: Vec<LinkShape> = Vec::new();
        for s in &self.shapes {
            let has_collision = self.shapes.iter().any(|o| o.link == s.link && o.source == "collision");
            if s.source == "collision" || !has_collision {
                shapes.push(s.clone());
            }
        }
        let covered: Vec<bool> = (0..model.nb).map(|b| shapes.iter().any(|s| s.body == b)).collect();
        shapes.extend(skeleton(model, radius).shapes.into_iter().filter(|s| !covered[s.body]));
        RobotGeometry { shapes }
    }

    /// The same shapes on the bodies of a re-rooted model: `old_body[b]` is the old body of new
    /// body `b` and `new_x_old[b]` the change of coordinates ([`crate::reroot::Rerooted`]).
    /// Shapes on bodies the new model does not have (the dropped base joints' bodies) are left out.
    pub fn rerooted(&self, old_body: &[usize], new_x_old: &[Transform]) -> RobotGeometry {
        let mut shapes = Vec::new();
        for s in &self.shapes {
            if let Some(b) = old_body.iter().position(|&o| o == s.body) {
                let mut t = s.clone();
                t.body = b;
                t.shape_x_body = s.shape_x_body.compose(&new_x_old[b].inverse());
                shapes.push(t);
            }
        }
        RobotGeometry { shapes }
    }
}

/// The shape nearest to (or deepest into) the ground among those not on the bodies `skip`
/// (e.g. the stance link, whose contact with the ground is the support): `(shape index, signed
/// distance)`, negative when penetrating; `None` when no shape is left. `data` must hold the body
/// poses. Allocates nothing: one parry bounding box per shape.
pub fn nearest_to_ground(
    geometry: &RobotGeometry,
    data: &Data,
    ground: &Ground,
    skip: &[usize],
) -> Option<(usize, Real)> {
    let taken = geometry.shapes.iter().enumerate().filter(|(_, s)| !skip.contains(&s.body));
    first_lowest(taken.map(|(k, s)| (k, s.height_above(data, ground))))
}

/// The first `(index, height)` of the least height, `None` for none: the one search of
/// [`nearest_to_ground`] and [`GroundQuery::nearest`].
#[inline(always)]
fn first_lowest(heights: impl Iterator<Item = (usize, Real)>) -> Option<(usize, Real)> {
    let mut best: Option<(usize, Real)> = None;
    for (k, d) in heights {
        if best.is_none_or(|(_, b)| d < b) {
            best = Some((k, d));
        }
    }
    best
}

/// [`nearest_to_ground`] for repeated queries on one geometry (a run's fall check at every
/// sample): the shapes on the skipped bodies left out, and the closed forms of
/// [`LinkShape::height_above`] prepared once (a capsule's end points and a disc's centre in
/// body coordinates), so that a query is two or three multiply-adds per point and no shape
/// look-up.
#[derive(Clone, Debug, Default)]
pub struct GroundQuery {
    /// Per shape taken: its index in the geometry, its body and its lowest point's form.
    shapes: Vec<(usize, usize, Lowest)>,
}

/// The lowest point of a shape, in the form that [`GroundQuery`] evaluates.
#[derive(Clone, Debug)]
enum Lowest {
    /// A capsule or a disc, in closed form.
    Closed(ClosedForm),
    /// Any other shape, by its bounding box.
    Box(LinkShape),
}

impl GroundQuery {
    /// The query over the shapes of `geometry` not on the bodies `skip`.
    pub fn new(geometry: &RobotGeometry, skip: &[usize]) -> Self {
        let shapes = geometry
            .shapes
            .iter()
            .enumerate()
            .filter(|(_, s)| !skip.contains(&s.body))
            .map(|(k, s)| {
                (k, s.body, ClosedForm::of(s).map_or_else(|| Lowest::Box(s.clone()), Lowest::Closed))
            })
            .collect();
        GroundQuery { shapes }
    }

    /// What [`nearest_to_ground`] gives for the geometry and the skipped bodies of
    /// [`GroundQuery::new`], the same numbers: `(shape index, signed distance)`, `None` when no
    /// shape is left. `data` must hold the body poses. Allocates nothing.
    pub fn nearest(&self, data: &Data, ground: &Ground) -> Option<(usize, Real)> {
        first_lowest(self.shapes.iter().map(|(k, body, form)| {
            let d = match form {
                Lowest::Closed(p) => p.height(&data.x_world[*body], ground),
                Lowest::Box(s) => s.box_height(data, ground),
            };
            (*k, d)
        }))
    }
}

/// Mass properties of uniform planar shapes given in one frame (`(pose, shape)` pairs), with
/// areal density `density` (kg/m^2).
pub fn mass_from_shapes(shapes: &[(Transform, SharedShape)], density: Real) -> Inertia {
    let mut total = Inertia::ZERO;
    for (pose, shape) in shapes {
        let mp = shape.mass_properties(density);
        let m = mp.mass();
        if !(m.is_finite() && m > 0.0) {
            continue;
        }
        let c = pose.inv_apply_point([mp.local_com.x, mp.local_com.y]);
        total += Inertia::new(m, c, mp.principal_inertia());
    }
    total
}

/// A planar shape in link coordinates, before it is placed on a body.
#[derive(Clone, Debug)]
pub struct PlanarShape {
    /// `shape_x_link`.
    pub pose: Transform,
    /// The shape.
    pub shape: SharedShape,
    /// What it is.
    pub kind: ShapeKind,
}

/// The projection of a 3-D URDF shape onto the plane. Points are given to `project` in the
/// shape's own 3-D frame and come back in the link's planar coordinates; `axis_dot_n` tells how
/// a local 3-D direction lies against the plane normal (`|d . n|` for a unit `d`).
#[cfg(feature = "urdf")]
pub(crate) struct Projector<'a> {
    /// Local 3-D point -> link planar coordinates.
    pub project: &'a dyn Fn([Real; 3]) -> [Real; 2],
    /// Local 3-D direction -> its component along the plane normal.
    pub normal_component: &'a dyn Fn([Real; 3]) -> Real,
}

#[cfg(feature = "urdf")]
const ALIGN_TOL: Real = 1e-9;

#[cfg(feature = "urdf")]
fn sub(a: [Real; 2], b: [Real; 2]) -> [Real; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

#[cfg(feature = "urdf")]
fn norm(a: [Real; 2]) -> Real {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}

/// Disc of radius `r` at the projected local origin.
#[cfg(feature = "urdf")]
pub(crate) fn disc(p: &Projector<'_>, r: Real) -> Option<PlanarShape> {
    if !(r.is_finite() && r > 0.0) {
        return None;
    }
    let c = (p.project)([0.0; 3]);
    Some(PlanarShape {
        pose: Transform::translation(c),
        shape: SharedShape::new(Ball::new(r)),
        kind: ShapeKind::Disc,
    })
}

/// Box of full sizes `size` centred on the local origin.
#[cfg(feature = "urdf")]
pub(crate) fn rectangle_or_hull(p: &Projector<'_>, size: [Real; 3]) -> Option<PlanarShape> {
    if size.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return None;
    }
    let h = [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0];
    let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for k in 0..3 {
        if ((p.normal_component)(axes[k]).abs() - 1.0).abs() < ALIGN_TOL {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let c = (p.project)([0.0; 3]);
            let mut ai = [0.0; 3];
            ai[i] = 1.0;
            let di = sub((p.project)(ai), c);
            let angle = di[1].atan2(di[0]);
            return Some(PlanarShape {
                pose: Transform::new(angle, c),
                shape: SharedShape::new(Cuboid::new(Vector::new(h[i], h[j]))),
                kind: ShapeKind::Rectangle,
            });
        }
    }
    let mut pts = Vec::with_capacity(8);
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                pts.push((p.project)([sx * h[0], sy * h[1], sz * h[2]]));
            }
        }
    }
    hull_shape(&pts)
}

/// Cylinder of radius `r` and length `l` along the local z axis.
#[cfg(feature = "urdf")]
pub(crate) fn cylinder(p: &Projector<'_>, r: Real, l: Real) -> Option<PlanarShape> {
    if !(r.is_finite() && r > 0.0 && l.is_finite() && l > 0.0) {
        return None;
    }
    let nz = (p.normal_component)([0.0, 0.0, 1.0]).abs();
    if (nz - 1.0).abs() < ALIGN_TOL {
        return disc(p, r);
    }
    let c = (p.project)([0.0; 3]);
    if nz < ALIGN_TOL {
        let d = sub((p.project)([0.0, 0.0, 1.0]), c);
        let angle = d[1].atan2(d[0]);
        return Some(PlanarShape {
            pose: Transform::new(angle, c),
            shape: SharedShape::new(Cuboid::new(Vector::new(l / 2.0, r))),
            kind: ShapeKind::Rectangle,
        });
    }
    let n = 48;
    let mut pts = Vec::with_capacity(2 * n);
    for k in 0..n {
        let t = 2.0 * std::f64::consts::PI * k as Real / n as Real;
        for z in [-l / 2.0, l / 2.0] {
            pts.push((p.project)([r * t.cos(), r * t.sin(), z]));
        }
    }
    hull_shape(&pts)
}

/// Capsule of radius `r` and cylinder length `l` along the local z axis.
#[cfg(feature = "urdf")]
pub(crate) fn capsule(p: &Projector<'_>, r: Real, l: Real) -> Option<PlanarShape> {
    if !(r.is_finite() && r > 0.0 && l.is_finite() && l >= 0.0) {
        return None;
    }
    let a = (p.project)([0.0, 0.0, -l / 2.0]);
    let b = (p.project)([0.0, 0.0, l / 2.0]);
    if norm(sub(a, b)) < 1e-12 {
        return disc(p, r);
    }
    Some(PlanarShape {
        pose: Transform::IDENTITY,
        shape: SharedShape::new(Capsule::new(Vector::new(a[0], a[1]), Vector::new(b[0], b[1]), r)),
        kind: ShapeKind::Capsule,
    })
}

/// Convex hull of planar points (already in link coordinates); `None` when they span no area.
#[cfg(feature = "urdf")]
pub(crate) fn hull_shape(points: &[[Real; 2]]) -> Option<PlanarShape> {
    let hull = convex_hull(points);
    if hull.len() < 3 {
        return None;
    }
    let verts: Vec<Vector> = hull.iter().map(|p| Vector::new(p[0], p[1])).collect();
    let poly = ConvexPolygon::from_convex_polyline(verts)?;
    Some(PlanarShape {
        pose: Transform::IDENTITY,
        shape: SharedShape::new(poly),
        kind: ShapeKind::ConvexHull,
    })
}

/// Andrew's monotone chain: the convex hull in counter-clockwise order, collinear points
/// dropped, non-finite points ignored. Fewer than 3 points back means no area.
pub fn convex_hull(points: &[[Real; 2]]) -> Vec<[Real; 2]> {
    let mut p: Vec<[Real; 2]> =
        points.iter().copied().filter(|q| q[0].is_finite() && q[1].is_finite()).collect();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let scale = p.iter().fold(0.0_f64, |m, q| m.max(q[0].abs()).max(q[1].abs())).max(1e-300);
    let eps = 1e-12 * scale * scale;
    let cross = |o: [Real; 2], a: [Real; 2], b: [Real; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[Real; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[Real; 2]>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= eps {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// Reads the vertices of a mesh file (STL, binary or ASCII; Wavefront OBJ; COLLADA).
#[cfg(feature = "urdf")]
pub fn read_mesh_vertices(path: &Path) -> Result<Vec<[Real; 3]>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    mesh_vertices(path, &bytes)
}

/// COLLADA's `<asset><unit meter>` scales the whole scene, node translations included, which
/// mesh-loader applies to the vertices only: the scale and a copy of the text with the unit set
/// to 1, whose vertices are then scaled here (`(1, None)` when the text has no unit to change).
#[cfg(feature = "urdf")]
fn collada_with_unit_one(bytes: &[u8]) -> (Real, Option<Vec<u8>>) {
    let Ok(text) = std::str::from_utf8(bytes) else { return (1.0, None) };
    let Ok(doc) = roxmltree::Document::parse(text) else { return (1.0, None) };
    let unit = doc
        .root_element()
        .children()
        .filter(|c| c.tag_name().name() == "asset")
        .flat_map(|a| a.children())
        .find(|c| c.tag_name().name() == "unit")
        .and_then(|u| u.attribute_node("meter"));
    match unit {
        Some(a) => match a.value().trim().parse::<Real>() {
            Ok(m) if m.is_finite() && m > 0.0 && m != 1.0 => {
                let r = a.range_value();
                (m, Some([&bytes[..r.start], b"1", &bytes[r.end..]].concat()))
            }
            _ => (1.0, None),
        },
        None => (1.0, None),
    }
}

/// Whether STL bytes have the binary layout (84 + 50 bytes per triangle, the count at byte 80)
/// and yet a header that starts with `solid`, as some exporters write.
#[cfg(feature = "urdf")]
fn binary_stl_named_solid(bytes: &[u8]) -> bool {
    if bytes.len() < 84 || !bytes.trim_ascii_start().starts_with(b"solid") {
        return false;
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    n.checked_mul(50).and_then(|b| b.checked_add(84)) == Some(bytes.len())
}

/// The vertices of a mesh given as the bytes of the file at `path` (whose extension names the
/// format: `.stl`, `.obj` or `.dae`, any case), read by mesh-loader: every mesh of the file
/// merged, COLLADA node transforms and `<unit>` applied (its `up_axis` is ignored, as ROS tools
/// do). OBJ material libraries are not read: the shape needs the vertices only.
#[cfg(feature = "urdf")]
pub fn mesh_vertices(path: &Path, bytes: &[u8]) -> Result<Vec<[Real; 3]>, String> {
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).unwrap_or_default();
    let loader = mesh_loader::Loader::default()
        .merge_meshes(true)
        .custom_reader(|_| Err(std::io::Error::other("material libraries are not read")));
    let scene = match ext.as_str() {
        "stl" => match binary_stl_named_solid(bytes) {
            // a binary STL whose 80-byte header starts with `solid` reads as ASCII: blank it
            true => loader.load_stl_from_slice(&[&[b' '; 80][..], &bytes[80..]].concat(), path),
            false => loader.load_stl_from_slice(bytes, path),
        },
        "obj" => loader.load_obj_from_slice(bytes, path),
        "dae" => {
            let (unit, text) = collada_with_unit_one(bytes);
            return loader
                .load_collada_from_slice(text.as_deref().unwrap_or(bytes), path)
                .map(|scene| {
                    let v = scene.meshes.iter().flat_map(|m| m.vertices.iter());
                    v.map(|p| p.map(|x| unit * Real::from(x))).collect()
                })
                .map_err(|e| format!("{}: not a readable DAE file ({e})", path.display()));
        }
        other => {
            return Err(format!(
                "{}: mesh format `.{other}` is not supported (STL, OBJ and COLLADA are)",
                path.display()
            ));
        }
    }
    .map_err(|e| format!("{}: not a readable {} file ({e})", path.display(), ext.to_ascii_uppercase()))?;
    Ok(scene.meshes.iter().flat_map(|m| m.vertices.iter()).map(|v| v.map(Real::from)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry2d_f64::shape::Cuboid;

    /// The ground query against heights written by hand: a capsule and a disc on the first body
    /// of a two-link arm, a rotated rectangle and a rotated capsule on the second, at several
    /// poses, with and without skipped bodies, to 1e-12; `nearest_to_ground` picks the same.
    #[test]
    fn ground_query_gives_closed_form_heights() {
        use crate::builder::{JointSpec, ModelBuilder};
        use crate::forward_kinematics;
        let mut b = ModelBuilder::new();
        let inertia = Inertia::new(1.0, [0.5, 0.0], 0.1);
        b.add_body("l1", "world", JointSpec::revolute("j1"), inertia).unwrap();
        b.add_body("l2", "l1", JointSpec::revolute("j2").at_pose(1.0, 0.0, 0.0), inertia).unwrap();
        let arm = b.build().unwrap();
        let placed = |body: usize, x: Transform, shape: SharedShape, kind: ShapeKind| LinkShape {
            link: format!("shape{body}"),
            body,
            shape_x_body: x,
            shape,
            kind,
            source: "collision",
        };
        let (phi, psi) = (0.4, -0.7);
        let geometry = RobotGeometry {
            shapes: vec![
                placed(
                    1,
                    Transform::IDENTITY,
                    SharedShape::new(Capsule::new(Vector::new(0.0, 0.0), Vector::new(1.0, 0.0), 0.05)),
                    ShapeKind::Capsule,
                ),
                placed(1, Transform::new(0.3, [0.5, 0.2]), SharedShape::new(Ball::new(0.1)), ShapeKind::Disc),
                placed(
                    2,
                    Transform::new(phi, [0.3, 0.0]),
                    SharedShape::new(Cuboid::new(Vector::new(0.2, 0.05))),
                    ShapeKind::Rectangle,
                ),
                placed(
                    2,
                    Transform::new(psi, [0.1, 0.1]),
                    SharedShape::new(Capsule::new(Vector::new(-0.1, 0.0), Vector::new(0.1, 0.0), 0.02)),
                    ShapeKind::Capsule,
                ),
            ],
        };
        let h = -0.03;
        let ground = Ground { height: h };
        // the lowest height of each shape at joint angles (t1, t2), from the angles alone
        let expected = |t1: Real, t2: Real| -> [Real; 4] {
            let (t12, elbow_y) = (t1 + t2, t1.sin());
            let disc_y = 0.5 * t1.sin() + 0.2 * t1.cos();
            let box_y =
                elbow_y + 0.3 * t12.sin() - 0.2 * (t12 + phi).sin().abs() - 0.05 * (t12 + phi).cos().abs();
            let centre_y = elbow_y + 0.1 * t12.sin() + 0.1 * t12.cos();
            let half_y = 0.1 * (t12 + psi).sin().abs();
            [0.0_f64.min(t1.sin()) - 0.05 - h, disc_y - 0.1 - h, box_y - h, centre_y - half_y - 0.02 - h]
        };
        let mut data = Data::new(&arm);
        let poses = [(0.0, 0.0), (-0.5, 0.3), (0.8, -2.0), (-2.4, 1.1), (3.0, 2.5), (-1.3, -1.9), (1.9, 0.4)];
        let mut closer = [0; 4];
        for (t1, t2) in poses {
            forward_kinematics(&arm, &mut data, &[t1, t2]).unwrap();
            let want = expected(t1, t2);
            for (s, w) in geometry.shapes.iter().zip(want) {
                let got = s.height_above(&data, &ground);
                assert!((got - w).abs() < 1e-12, "pose ({t1}, {t2}), {}: {got} vs {w}", s.kind.name());
            }
            for (skip, from) in [(&[][..], 0), (&[1][..], 2)] {
                let (k, d) = GroundQuery::new(&geometry, skip).nearest(&data, &ground).unwrap();
                let best = want[from..].iter().copied().fold(Real::INFINITY, Real::min);
                assert!((d - best).abs() < 1e-12, "pose ({t1}, {t2}), skip {skip:?}: {d} vs {best}");
                assert!(
                    (want[k] - best).abs() < 1e-12 && k >= from,
                    "pose ({t1}, {t2}), skip {skip:?}: shape {k}"
                );
                assert_eq!(nearest_to_ground(&geometry, &data, &ground, skip).map(|(i, _)| i), Some(k));
                if skip.is_empty() {
                    closer[k] += 1;
                }
            }
            assert!(GroundQuery::new(&geometry, &[1, 2]).nearest(&data, &ground).is_none());
            assert!(nearest_to_ground(&geometry, &data, &ground, &[1, 2]).is_none());
        }
        assert!(closer.iter().filter(|&&c| c > 0).count() >= 3, "several shapes are the lowest: {closer:?}");
    }

    /// The closed forms of `height_above` (capsules, discs) against parry's bounding boxes, to
    /// 1e-14: a URDF biped's contact shapes (rectangles, capsules and discs on offset, rotated
    /// frames) and skeletons with and without a radius, at many poses.
    #[cfg(feature = "urdf")]
    #[test]
    fn closed_form_heights_match_parry() {
        use crate::urdf::{LoadOptions, load};
        use crate::{forward_kinematics, models};
        let p = format!("{}/../../tests/data/biped.urdf", env!("CARGO_MANIFEST_DIR"));
        let (biped, report) =
            load(&p, &LoadOptions { lock_nonplanar: true, ..LoadOptions::default() }).unwrap();
        let pendulum = models::triple_pendulum();
        let cases = [
            (biped.clone(), report.geometry.for_contact(&biped, 0.0)),
            (biped.clone(), skeleton(&biped, 0.0)),
            (pendulum.clone(), skeleton(&pendulum, 0.03)),
            (pendulum.clone(), skeleton(&pendulum, 0.0)),
        ];
        let ground = Ground { height: 0.05 };
        let mut closed = 0;
        for (model, shapes) in &cases {
            closed += shapes
                .shapes
                .iter()
                .filter(|s| s.shape.as_capsule().is_some() || s.shape.as_ball().is_some())
                .count();
            let mut d = Data::new(model);
            for s in 0..20 {
                let q: Vec<Real> =
                    (0..model.nv()).map(|j| 2.5 * ((1 + 3 * j + 7 * s) as Real * 0.37).sin()).collect();
                forward_kinematics(model, &mut d, &q).unwrap();
                for shape in &shapes.shapes {
                    let want = shape.shape.compute_aabb(&shape.world_pose(&d)).mins.y - ground.height;
                    let got = shape.height_above(&d, &ground);
                    assert!((got - want).abs() < 1e-14, "state {s}, {}: {got} vs {want}", shape.link);
                }
            }
        }
        assert!(closed >= 8, "the closed forms are exercised ({closed})");
    }

    #[test]
    fn hull_of_square_with_interior_points() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [0.5, 0.0]];
        let h = convex_hull(&pts);
        assert_eq!(h.len(), 4);
        // counter-clockwise: positive signed area 1
        let a: Real = (0..h.len())
            .map(|i| {
                let (p, q) = (h[i], h[(i + 1) % h.len()]);
                p[0] * q[1] - p[1] * q[0]
            })
            .sum::<Real>()
            / 2.0;
        assert!((a - 1.0).abs() < 1e-15);
    }

    #[cfg(feature = "urdf")]
    #[test]
    fn collinear_points_have_no_hull() {
        assert!(hull_shape(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).is_none());
    }

    #[cfg(feature = "urdf")]
    #[test]
    fn mesh_readers() {
        let dir = std::env::temp_dir().join(format!("planar-mesh-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // the vertices as a sorted set (a reader may repeat a vertex per face corner)
        let read = |name: &str| -> Vec<[Real; 3]> {
            let mut v = read_mesh_vertices(&dir.join(name)).unwrap();
            v.sort_by(|a, b| a.partial_cmp(b).unwrap());
            v.dedup();
            v
        };
        let ascii = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 2 0\n\
                     endloop\nendfacet\nendsolid t\n";
        std::fs::write(dir.join("a.stl"), ascii).unwrap();
        assert_eq!(read("a.stl"), vec![[0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [1.0, 0.0, 0.0]]);
        // binary: 80-byte header, count 1, normal, three vertices, attribute
        let mut b = vec![0u8; 80];
        b.extend_from_slice(&1u32.to_le_bytes());
        for f in [0.0f32, 0.0, 1.0, 0.5, 0.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 2.5] {
            b.extend_from_slice(&f.to_le_bytes());
        }
        b.extend_from_slice(&[0, 0]);
        std::fs::write(dir.join("b.STL"), &b).unwrap();
        assert_eq!(read("b.STL"), vec![[0.0, 0.0, 2.5], [0.0, 1.5, 0.0], [0.5, 0.0, 0.0]]);
        // the same binary file with a header that starts with `solid`, as some exporters write
        b[..11].copy_from_slice(b"solid part ");
        std::fs::write(dir.join("g.stl"), &b).unwrap();
        assert_eq!(read("g.stl"), vec![[0.0, 0.0, 2.5], [0.0, 1.5, 0.0], [0.5, 0.0, 0.0]]);
        // OBJ: the vertices of the faces (normals and a material library are ignored)
        std::fs::write(
            dir.join("c.obj"),
            "# corner\nmtllib none.mtl\nv 1 2 3\nvn 0 0 1\nv -1 0.5 2\nv 0 0 0\nf 1 2 3\n",
        )
        .unwrap();
        assert_eq!(read("c.obj"), vec![[-1.0, 0.5, 2.0], [0.0, 0.0, 0.0], [1.0, 2.0, 3.0]]);
        std::fs::write(dir.join("d.ply"), "ply").unwrap();
        assert!(read_mesh_vertices(&dir.join("d.ply")).unwrap_err().contains("not supported"));
        std::fs::write(dir.join("e.stl"), [1u8, 2, 3]).unwrap();
        assert!(read_mesh_vertices(&dir.join("e.stl")).is_err());
        std::fs::write(dir.join("f.dae"), "<COLLADA><broken").unwrap();
        assert!(read_mesh_vertices(&dir.join("f.dae")).unwrap_err().contains("DAE"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn rectangle_mass_properties() {
        // 0.2 x 0.4 rectangle, density 10 kg/m^2, centred at (1, 2)
        let s = SharedShape::new(Cuboid::new(Vector::new(0.1, 0.2)));
        let i = mass_from_shapes(&[(Transform::translation([1.0, 2.0]), s)], 10.0);
        let m = 10.0 * 0.2 * 0.4;
        assert!((i.m - m).abs() < 1e-12);
        assert!((i.com()[0] - 1.0).abs() < 1e-12 && (i.com()[1] - 2.0).abs() < 1e-12);
        assert!((i.i_com() - m * (0.04 + 0.16) / 12.0).abs() < 1e-12);
    }
}
