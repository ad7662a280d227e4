//! The pre-pass over the raw XML (roxmltree), beside urdf-rs.
//!
//! urdf-rs parses the standard elements but its errors do not say which joint or link they
//! concern nor on which line, it ignores unknown elements, it cannot tell an absent `<limit>`
//! or `<inertial>` from a zero one, and it refuses harmless oddities that play no role in
//! dynamics (an empty `<texture/>` in a `<material>`). This pass
//!
//! 1. checks that the document is well-formed XML with a `<robot>` root (a roxmltree error
//!    names its line and column);
//! 2. detects xacro sources (`<xacro:...>` elements, `${...}` expressions);
//! 3. checks every attribute that urdf-rs requires and every number the loader uses (origins,
//!    axes, limits, dynamics, mimics, masses, inertias, shape sizes, mesh file names), and that
//!    single elements are single, naming the link or joint, the element and the line;
//! 4. records which joints carry `<limit>`, which links carry `<inertial>`, and the line of
//!    every kept shape;
//! 5. reads the `<loop_joint>` elements (our extension for closed chains);
//! 6. writes the text that urdf-rs reads: the `<robot>` element with only the elements the
//!    loader uses (links with their inertial, visual and collision origins and geometries;
//!    joints with their origin, parent, child, axis, limit, dynamics and mimic), everything else
//!    (materials, transmissions, gazebo tags, calibration, safety controllers, shapes of zero
//!    size) cut out with roxmltree's node ranges and replaced by its line breaks, so that line
//!    numbers stay those of the file.
//!
//! Cost: one pass over the document, O(size of the file).

use crate::error::{Error, Result};
use crate::spatial::Real;
use std::collections::{HashMap, HashSet};
use std::ops::Range;

/// The kind of a `<loop_joint>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoopJointKind {
    /// A revolute closing joint (2 constraint rows in the plane).
    Revolute,
    /// A prismatic closing joint (2 constraint rows in the plane).
    Prismatic,
    /// A weld (3 constraint rows).
    Fixed,
}

/// A `<loop_joint>` as written in the file (3-D quantities, URDF conventions).
#[derive(Clone, Debug, PartialEq)]
pub struct RawLoopJoint {
    /// Name.
    pub name: String,
    /// Kind.
    pub kind: LoopJointKind,
    /// Link A.
    pub parent: String,
    /// Link B.
    pub child: String,
    /// The joint frame in A's frame: xyz.
    pub origin_xyz: [Real; 3],
    /// The joint frame in A's frame: rpy.
    pub origin_rpy: [Real; 3],
    /// The same frame in B's frame: xyz.
    pub child_origin_xyz: [Real; 3],
    /// The same frame in B's frame: rpy.
    pub child_origin_rpy: [Real; 3],
    /// The joint axis in the joint frame.
    pub axis: [Real; 3],
}

/// What the pre-pass learned.
#[derive(Clone, Debug, Default)]
pub(crate) struct PrePass {
    /// Joints that have a `<limit>` element.
    pub joints_with_limit: HashSet<String>,
    /// Links that have an `<inertial>` element.
    pub links_with_inertial: HashSet<String>,
    /// `<loop_joint>` elements.
    pub loop_joints: Vec<RawLoopJoint>,
    /// Per link, the lines of the shape elements of its kept `<visual>` and `<collision>`
    /// elements, in the order urdf-rs lists them.
    pub shape_lines: HashMap<String, (Vec<u32>, Vec<u32>)>,
    /// The document as urdf-rs reads it (see the module documentation, step 6).
    pub urdf_rs_text: String,
    /// Oddities that are not errors (shapes of zero size, cut out).
    pub warnings: Vec<String>,
}

/// Whether a parsed document uses xacro: an element written `<xacro:...>` or an attribute with
/// a `${...}` expression (comments do not count).
fn xacro_in(text: &str, doc: &roxmltree::Document<'_>) -> Option<String> {
    for node in doc.descendants().filter(|n| n.is_element()) {
        let r = node.range();
        if text.get(r.start..).is_some_and(|t| t.starts_with("<xacro:")) {
            return Some(format!(
                "line {}: a <xacro:{}> element",
                line_of(doc, node),
                node.tag_name().name()
            ));
        }
        if let Some(a) = node.attributes().find(|a| a.value().contains("${")) {
            return Some(format!("line {}: the xacro expression `{}`", line_of(doc, node), a.value()));
        }
    }
    None
}

/// The line of a node on an error path (roxmltree counts from the start of the text).
fn line_of(doc: &roxmltree::Document<'_>, node: roxmltree::Node<'_, '_>) -> u32 {
    doc.text_pos_at(node.range().start).row
}

/// The offsets of the line breaks of a text, for the line of a byte by binary search (the
/// lines recorded for every shape would cost O(n^2) through `text_pos_at`).
struct LineIndex(Vec<usize>);

impl LineIndex {
    fn new(text: &str) -> Self {
        LineIndex(text.bytes().enumerate().filter(|&(_, c)| c == b'\n').map(|(k, _)| k).collect())
    }

    fn line(&self, node: Node<'_, '_>) -> u32 {
        1 + self.0.partition_point(|&k| k < node.range().start) as u32
    }
}

type Node<'a, 'i> = roxmltree::Node<'a, 'i>;
type Reason = std::result::Result<(), String>;

/// `line N: <tag attr="value">`, how an error points at an attribute.
fn at(node: Node<'_, '_>, attr: &str) -> String {
    let line = line_of(node.document(), node);
    match node.attribute(attr) {
        Some(v) => format!("line {line}: <{} {attr}=\"{v}\">", node.tag_name().name()),
        None => format!("line {line}: <{}>", node.tag_name().name()),
    }
}

fn parse_floats(s: &str, n: usize) -> std::result::Result<Vec<Real>, String> {
    let parts: Vec<&str> = s.split_whitespace().collect();
    if parts.len() != n {
        return Err(format!("expected {n} numbers, found {} in \"{s}\"", parts.len()));
    }
    parts.iter().map(|p| p.parse::<Real>().map_err(|_| format!("`{p}` is not a number"))).collect()
}

fn floats_attr(node: Node<'_, '_>, attr: &str, n: usize) -> std::result::Result<Option<Vec<Real>>, String> {
    match node.attribute(attr) {
        None => Ok(None),
        Some(s) => {
            let v = parse_floats(s, n).map_err(|e| format!("{}: {e}", at(node, attr)))?;
            if v.iter().any(|x| !x.is_finite()) {
                return Err(format!("{}: non-finite value", at(node, attr)));
            }
            Ok(Some(v))
        }
    }
}

fn vec3_attr(node: Node<'_, '_>, attr: &str) -> std::result::Result<Option<[Real; 3]>, String> {
    Ok(floats_attr(node, attr, 3)?.map(|v| [v[0], v[1], v[2]]))
}

fn float_attr(node: Node<'_, '_>, attr: &str) -> std::result::Result<Option<Real>, String> {
    match node.attribute(attr) {
        None => Ok(None),
        Some(s) => {
            s.trim().parse::<Real>().map(Some).map_err(|_| format!("{}: not a number", at(node, attr)))
        }
    }
}

/// A required attribute that must parse as one finite number.
fn finite_attr(node: Node<'_, '_>, attr: &str) -> std::result::Result<Real, String> {
    let v = float_attr(node, attr)?.ok_or_else(|| format!("{}: no {attr} attribute", at(node, attr)))?;
    if v.is_finite() { Ok(v) } else { Err(format!("{}: non-finite {attr}", at(node, attr))) }
}

fn children<'a, 'i>(node: Node<'a, 'i>, name: &'a str) -> impl Iterator<Item = Node<'a, 'i>> + 'a {
    node.children().filter(move |c| c.is_element() && c.tag_name().name() == name)
}

fn child<'a, 'i>(node: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    node.children().find(|c| c.is_element() && c.tag_name().name() == name)
}

/// At most one `<name>` child (urdf-rs refuses two, without saying where).
fn single<'a, 'i>(node: Node<'a, 'i>, name: &'a str) -> std::result::Result<Option<Node<'a, 'i>>, String> {
    let mut it = children(node, name);
    let first = it.next();
    if let Some(second) = it.next() {
        return Err(format!("{}: a second <{name}> in one <{}>", at(second, ""), node.tag_name().name()));
    }
    Ok(first)
}

/// Exactly one `<name>` child.
fn required<'a, 'i>(node: Node<'a, 'i>, name: &'a str) -> std::result::Result<Node<'a, 'i>, String> {
    single(node, name)?.ok_or_else(|| format!("{}: no <{name}> element", at(node, "")))
}

/// `<origin xyz rpy>` (and URDF 1.1's `quat_xyzw`), each optional, finite.
fn check_origin(node: Node<'_, '_>, version: (u32, u32)) -> Reason {
    if let Some(o) = single(node, "origin")? {
        vec3_attr(o, "xyz")?;
        vec3_attr(o, "rpy")?;
        if version >= (1, 1) && floats_attr(o, "quat_xyzw", 4)?.is_some() && o.attribute("rpy").is_some() {
            return Err(format!("{}: both rpy and quat_xyzw", at(o, "quat_xyzw")));
        }
    }
    Ok(())
}

/// A `<visual>` or `<collision>`: its origin and its one shape. `Ok(Some(line))` for a shape to
/// keep, `Ok(None)` for one of zero size (a warning says so and it is cut out).
fn check_shape_element(
    node: Node<'_, '_>,
    version: (u32, u32),
    lines: &LineIndex,
) -> std::result::Result<Option<u32>, String> {
    check_origin(node, version)?;
    let g = required(node, "geometry")?;
    let mut shapes = g.children().filter(|c| c.is_element());
    let shape = shapes.next().ok_or_else(|| format!("{}: no shape in it", at(g, "")))?;
    if let Some(extra) = shapes.next() {
        return Err(format!("{}: a second shape in one <geometry>", at(extra, "")));
    }
    let sizes: Vec<(&str, Real)> = match shape.tag_name().name() {
        "box" => {
            let v = floats_attr(shape, "size", 3)?
                .ok_or_else(|| format!("{}: no size attribute", at(shape, "")))?;
            v.into_iter().map(|x| ("size", x)).collect()
        }
        "sphere" => vec![("radius", finite_attr(shape, "radius")?)],
        "cylinder" | "capsule" => {
            vec![("radius", finite_attr(shape, "radius")?), ("length", finite_attr(shape, "length")?)]
        }
        "mesh" => {
            if shape.attribute("filename").is_none() {
                return Err(format!("{}: no filename attribute", at(shape, "")));
            }
            // a negative scale mirrors the mesh (common in published robots); zero flattens it
            floats_attr(shape, "scale", 3)?;
            return Ok(Some(lines.line(shape)));
        }
        other => {
            return Err(format!(
                "{}: unknown shape <{other}> (expected box, cylinder, capsule, sphere or mesh)",
                at(shape, "")
            ));
        }
    };
    if let Some((attr, v)) = sizes.iter().find(|(_, v)| *v < 0.0) {
        return Err(format!("{}: negative {attr} {v}", at(shape, attr)));
    }
    let zero = sizes
        .iter()
        .any(|(attr, v)| *v == 0.0 && !(shape.tag_name().name() == "capsule" && *attr == "length"));
    Ok((!zero).then(|| lines.line(shape)))
}

/// The `<inertial>` of a link: one origin, one mass with a finite non-negative value, one
/// inertia with six finite entries.
fn check_inertial_element(inertial: Node<'_, '_>, version: (u32, u32)) -> Reason {
    check_origin(inertial, version)?;
    let mass = required(inertial, "mass")?;
    let m = float_attr(mass, "value")?.ok_or_else(|| format!("{}: <mass> without a value", at(mass, "")))?;
    if !m.is_finite() {
        return Err(format!("non-finite mass {m} ({})", at(mass, "value")));
    }
    if m < 0.0 {
        return Err(format!("negative mass {m} ({})", at(mass, "value")));
    }
    let inertia = required(inertial, "inertia")?;
    for a in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"] {
        let v =
            float_attr(inertia, a)?.ok_or_else(|| format!("{}: <inertia> without {a}", at(inertia, "")))?;
        if !v.is_finite() {
            return Err(format!("non-finite inertia {a} = {v} ({})", at(inertia, a)));
        }
    }
    Ok(())
}

/// Everything a `<joint>` element must satisfy before urdf-rs reads it.
fn check_joint_element(node: Node<'_, '_>, ty: &str, version: (u32, u32)) -> Reason {
    for role in ["parent", "child"] {
        let e =
            single(node, role)?.ok_or_else(|| format!("{}: missing <{role} link=\"...\"/>", at(node, "")))?;
        if e.attribute("link").is_none() {
            return Err(format!("{}: <{role}> without a link attribute", at(e, "")));
        }
    }
    check_origin(node, version)?;
    if let Some(axis) = single(node, "axis")? {
        let a = vec3_attr(axis, "xyz")?.ok_or_else(|| format!("{}: <axis> without xyz", at(axis, "")))?;
        if ty != "fixed" && (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt() < 1e-12 {
            return Err(format!("zero-length axis ({} {} {}) ({})", a[0], a[1], a[2], at(axis, "xyz")));
        }
    }
    if let Some(limit) = single(node, "limit")? {
        let mut v = [None; 4];
        for (k, a) in ["lower", "upper", "effort", "velocity"].into_iter().enumerate() {
            v[k] = float_attr(limit, a)?;
            if v[k].is_some_and(Real::is_nan) {
                return Err(format!("limit {a} is NaN ({})", at(limit, a)));
            }
        }
        if version < (1, 2) && v[3].is_none() {
            return Err(format!("<limit> without the required velocity attribute ({})", at(limit, "")));
        }
        if let (Some(lo), Some(hi)) = (v[0], v[1])
            && lo > hi
            && (matches!(ty, "revolute" | "prismatic") || version >= (1, 2))
        {
            return Err(format!("lower limit {lo} above upper limit {hi} ({})", at(limit, "")));
        }
        if v[2].is_some_and(|x| x < 0.0) || v[3].is_some_and(|x| x < 0.0) {
            return Err(format!("negative effort or velocity limit ({})", at(limit, "")));
        }
    }
    if let Some(d) = single(node, "dynamics")? {
        for a in ["damping", "friction"] {
            if let Some(v) = float_attr(d, a)?
                && !v.is_finite()
            {
                return Err(format!("non-finite {a} {v} ({})", at(d, a)));
            }
        }
    }
    if let Some(m) = single(node, "mimic")? {
        if m.attribute("joint").is_none() {
            return Err(format!("<mimic> without a joint attribute ({})", at(m, "")));
        }
        for a in ["multiplier", "offset"] {
            if let Some(v) = float_attr(m, a)?
                && !v.is_finite()
            {
                return Err(format!("non-finite mimic {a} {v} ({})", at(m, a)));
            }
        }
    }
    Ok(())
}

/// The children of `<link>` and `<joint>` that urdf-rs reads (everything else is cut out of its
/// copy of the text).
fn used_children(tag: &str) -> &'static [&'static str] {
    match tag {
        "link" => &["inertial", "visual", "collision"],
        "inertial" => &["origin", "mass", "inertia"],
        "visual" | "collision" => &["origin", "geometry"],
        "joint" => &["origin", "parent", "child", "axis", "limit", "dynamics", "mimic"],
        _ => &[],
    }
}

/// The ranges of every element below `node` that urdf-rs does not need to see.
fn unused_ranges(node: Node<'_, '_>, cut_shapes: &HashSet<Range<usize>>, out: &mut Vec<Range<usize>>) {
    let keep = used_children(node.tag_name().name());
    for c in node.children().filter(|c| c.is_element()) {
        if !keep.contains(&c.tag_name().name()) || cut_shapes.contains(&c.range()) {
            out.push(c.range());
        } else if c.tag_name().name() != "geometry" {
            unused_ranges(c, cut_shapes, out);
        }
    }
}

/// The text with the given (sorted, disjoint) ranges replaced by their line breaks.
fn cut(text: &str, ranges: &[Range<usize>]) -> String {
    let mut out = String::with_capacity(text.len());
    let mut from = 0;
    for r in ranges {
        out.push_str(&text[from..r.start]);
        out.extend(text[r.clone()].chars().filter(|&c| c == '\n'));
        from = r.end;
    }
    out.push_str(&text[from..]);
    out
}

/// Runs the pre-pass. `file` names the source in errors.
pub(crate) fn pre_pass(file: &str, text: &str) -> Result<PrePass> {
    let syntax = |reason: String| Error::UrdfSyntax { file: file.to_string(), reason };
    let doc = match roxmltree::Document::parse(text) {
        Ok(d) => d,
        Err(e) => {
            if text.contains("<xacro:") {
                return Err(Error::UrdfXacro {
                    file: file.to_string(),
                    reason: format!("it uses <xacro:...> elements ({e})"),
                });
            }
            let pos = e.pos();
            return Err(syntax(format!("XML error at line {}, column {}: {e}", pos.row, pos.col)));
        }
    };
    if let Some(reason) = xacro_in(text, &doc) {
        return Err(Error::UrdfXacro { file: file.to_string(), reason });
    }
    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(syntax(format!("the root element is <{}>, not <robot>", robot.tag_name().name())));
    }
    // URDF 1.1 added quat_xyzw, 1.2 made the limit attributes optional (urdf-rs fills them in)
    let version = robot
        .attribute("version")
        .and_then(|v| v.trim().split_once('.'))
        .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
        .unwrap_or((1, 0));
    let mut out = PrePass::default();
    let mut link_names = HashSet::new();
    let mut joint_names = HashSet::new();
    let mut cut_shapes = HashSet::new();
    let mut unused = Vec::new();
    let lines = LineIndex::new(text);
    for node in robot.children().filter(|n| n.is_element()) {
        let line = lines.line(node);
        match node.tag_name().name() {
            "link" => {
                let name = node
                    .attribute("name")
                    .ok_or_else(|| syntax(format!("line {line}: a <link> without a name")))?
                    .to_string();
                let bad =
                    |reason: String| Error::UrdfLink { file: file.to_string(), link: name.clone(), reason };
                if !link_names.insert(name.clone()) {
                    return Err(bad(format!("defined twice (line {line})")));
                }
                if let Some(inertial) = single(node, "inertial").map_err(&bad)? {
                    out.links_with_inertial.insert(name.clone());
                    check_inertial_element(inertial, version).map_err(|e| bad(format!("inertial: {e}")))?;
                }
                let mut kept = (Vec::new(), Vec::new());
                for tag in ["visual", "collision"] {
                    for g in children(node, tag) {
                        match check_shape_element(g, version, &lines)
                            .map_err(|e| bad(format!("{tag}: {e}")))?
                        {
                            Some(l) => {
                                if tag == "visual" {
                                    kept.0.push(l)
                                } else {
                                    kept.1.push(l)
                                }
                            }
                            None => {
                                out.warnings.push(format!(
                                    "link `{name}`: {tag} at line {}: a shape of zero size has no area; it is skipped",
                                    lines.line(g)
                                ));
                                cut_shapes.insert(g.range());
                            }
                        }
                    }
                }
                out.shape_lines.insert(name.clone(), kept);
                unused_ranges(node, &cut_shapes, &mut unused);
            }
            "joint" => {
                let name = node
                    .attribute("name")
                    .ok_or_else(|| syntax(format!("line {line}: a <joint> without a name")))?
                    .to_string();
                let bad =
                    |reason: String| Error::UrdfJoint { file: file.to_string(), joint: name.clone(), reason };
                if !joint_names.insert(name.clone()) {
                    return Err(bad(format!("defined twice (line {line})")));
                }
                let ty =
                    node.attribute("type").ok_or_else(|| bad(format!("no type attribute (line {line})")))?;
                if !matches!(
                    ty,
                    "revolute" | "continuous" | "prismatic" | "fixed" | "floating" | "planar" | "spherical"
                ) {
                    return Err(bad(format!("unknown joint type `{ty}` (line {line})")));
                }
                check_joint_element(node, ty, version).map_err(&bad)?;
                if child(node, "limit").is_some() {
                    out.joints_with_limit.insert(name.clone());
                }
                unused_ranges(node, &cut_shapes, &mut unused);
            }
            other => {
                if other == "loop_joint" {
                    out.loop_joints.push(loop_joint(file, node, line)?);
                }
                unused.push(node.range());
            }
        }
    }
    unused.sort_by_key(|r| r.start);
    out.urdf_rs_text = cut(text, &unused);
    Ok(out)
}

fn loop_joint(file: &str, node: roxmltree::Node<'_, '_>, line: u32) -> Result<RawLoopJoint> {
    let name = node
        .attribute("name")
        .ok_or_else(|| Error::UrdfSyntax {
            file: file.to_string(),
            reason: format!("line {line}: a <loop_joint> without a name"),
        })?
        .to_string();
    let bad = |reason: String| Error::UrdfJoint { file: file.to_string(), joint: name.clone(), reason };
    let kind = match node.attribute("type") {
        Some("revolute") | Some("continuous") => LoopJointKind::Revolute,
        Some("prismatic") => LoopJointKind::Prismatic,
        Some("fixed") => LoopJointKind::Fixed,
        Some(t) => return Err(bad(format!("loop joint type `{t}` (expected revolute, prismatic or fixed)"))),
        None => return Err(bad("loop joint without a type attribute".into())),
    };
    let link = |role: &str| -> Result<String> {
        child(node, role)
            .and_then(|e| e.attribute("link"))
            .map(str::to_string)
            .ok_or_else(|| bad(format!("missing <{role} link=\"...\"/>")))
    };
    let parent = link("parent")?;
    let child_link = link("child")?;
    let pose = |tag: &str| -> Result<([Real; 3], [Real; 3])> {
        match child(node, tag) {
            None => Ok(([0.0; 3], [0.0; 3])),
            Some(o) => Ok((
                vec3_attr(o, "xyz").map_err(&bad)?.unwrap_or([0.0; 3]),
                vec3_attr(o, "rpy").map_err(&bad)?.unwrap_or([0.0; 3]),
            )),
        }
    };
    let (origin_xyz, origin_rpy) = pose("origin")?;
    let (child_origin_xyz, child_origin_rpy) = pose("child_origin")?;
    let axis = match child(node, "axis") {
        None => [1.0, 0.0, 0.0],
        Some(a) => vec3_attr(a, "xyz").map_err(&bad)?.unwrap_or([1.0, 0.0, 0.0]),
    };
    if kind != LoopJointKind::Fixed
        && (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt() < 1e-12
    {
        return Err(bad("zero-length axis".into()));
    }
    Ok(RawLoopJoint {
        name,
        kind,
        parent,
        child: child_link,
        origin_xyz,
        origin_rpy,
        child_origin_xyz,
        child_origin_rpy,
        axis,
    })
}
