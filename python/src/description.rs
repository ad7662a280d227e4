//! A model's full description as plain Python data, and the model made again from it: how a
//! model composed with `ModelBuilder` (or a ready-made linkage) pickles, since no recipe of a
//! few arguments describes it.
//!
//! The description lists what the engine's `Model` holds, in its own numbering: gravity, one
//! tuple per moving body, the named frames, the loop joints and the couplings. Transforms are
//! stored as `(c, s, x, y)` and inertias as `(m, h_x, h_y, i_o)`, the engine's own fields, so
//! that the model built again from them has the same numbers, not the same numbers up to a
//! rounding of `sin(atan2(s, c))`.

use crate::errors::ModelError;
use planar_multibody::{
    Inertia, JointLimits, JointSpec, JointType, LoopJointType, Model, ModelBuilder, Transform,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// One moving body: name, parent body, joint name, joint type, prismatic axis, `x_tree`,
/// inertia, limits (lower, upper, velocity, effort), damping, friction, armature.
type Body = (String, usize, String, String, [f64; 2], [f64; 4], [f64; 4], [f64; 4], f64, f64, f64);

/// One frame: name, body, `frame_x_body`.
type FrameRow = (String, usize, [f64; 4]);

/// One loop joint: name, type, prismatic axis, body A, frame on A, body B, frame on B,
/// actuated, effort limit.
type LoopRow = (String, String, [f64; 2], usize, [f64; 4], usize, [f64; 4], bool, f64);

/// One coupling: driven joint, source joint (q indices), multiplier, offset.
type CouplingRow = (usize, usize, f64, f64);

fn transform(x: &Transform) -> [f64; 4] {
    [x.c, x.s, x.r[0], x.r[1]]
}

fn from_transform(t: [f64; 4]) -> Transform {
    Transform { c: t[0], s: t[1], r: [t[2], t[3]] }
}

/// Writes the description of `model` into `d` (beside the keys the caller sets).
pub(crate) fn write(model: &Model, d: &Bound<'_, PyDict>) -> PyResult<()> {
    let py = d.py();
    d.set_item("gravity", model.gravity().to_vec())?;
    let bodies = PyList::empty(py);
    for i in 1..model.nb() {
        let (kind, axis) = match model.joint_type(i) {
            JointType::Revolute => ("revolute", [0.0, 0.0]),
            JointType::RevoluteCw => ("revolute_cw", [0.0, 0.0]),
            JointType::Prismatic { axis } => ("prismatic", axis),
        };
        let inertia = model.inertia(i);
        let l = model.limits()[i];
        let body: Body = (
            model.body_names()[i].clone(),
            model.parent(i),
            model.joint_names()[i].clone(),
            kind.to_string(),
            axis,
            transform(&model.x_tree()[i]),
            [inertia.m, inertia.h[0], inertia.h[1], inertia.i_o],
            [l.lower, l.upper, l.velocity, l.effort],
            model.damping()[i],
            model.friction()[i],
            model.armature()[i],
        );
        bodies.append(body)?;
    }
    d.set_item("bodies", bodies)?;
    let frames: Vec<FrameRow> =
        model.frames().iter().map(|f| (f.name.clone(), f.body, transform(&f.frame_x_body))).collect();
    d.set_item("frames", frames)?;
    let loops: Vec<LoopRow> = model
        .loop_joints()
        .iter()
        .map(|l| {
            let (kind, axis) = match l.kind {
                LoopJointType::Revolute => ("revolute", [0.0, 0.0]),
                LoopJointType::Prismatic { axis } => ("prismatic", axis),
                LoopJointType::Weld => ("weld", [0.0, 0.0]),
            };
            (
                l.name.clone(),
                kind.to_string(),
                axis,
                l.body_a,
                transform(&l.frame_a),
                l.body_b,
                transform(&l.frame_b),
                l.actuated,
                l.effort,
            )
        })
        .collect();
    d.set_item("loop_joints", loops)?;
    let couplings: Vec<CouplingRow> =
        model.couplings().iter().map(|c| (c.joint, c.source, c.multiplier, c.offset)).collect();
    d.set_item("couplings", couplings)?;
    Ok(())
}

/// The error of an unreadable description.
fn bad(what: String) -> PyErr {
    ModelError::new_err(format!("cannot restore a Model from this description: {what}"))
}

/// Entry `key` of the state as a `T`, or an error naming it.
fn field<'py, T: FromPyObjectOwned<'py>>(state: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    let value = state.get_item(key)?.ok_or_else(|| bad(format!("no `{key}`")))?;
    value.extract().map_err(|_| bad(format!("`{key}` has the wrong type")))
}

/// The model of a description written by [`write`], built (and so validated) again.
pub(crate) fn read(state: &Bound<'_, PyDict>) -> PyResult<Model> {
    let gravity: [f64; 2] = field(state, "gravity")?;
    let bodies: Vec<Body> = field(state, "bodies")?;
    let frames: Vec<FrameRow> = field(state, "frames")?;
    let loops: Vec<LoopRow> = field(state, "loop_joints")?;
    let couplings: Vec<CouplingRow> = field(state, "couplings")?;
    let engine = |e: planar_multibody::Error| bad(e.to_string());

    let mut b = ModelBuilder::new();
    b.gravity(gravity);
    // body names by index, the base first: parents, frames and loop joints refer to indices
    let mut names = vec![planar_multibody::BASE.to_string()];
    let mut joints = Vec::with_capacity(bodies.len());
    for (k, body) in bodies.into_iter().enumerate() {
        let (name, parent, joint, kind, axis, origin, inertia, limits, damping, friction, armature) = body;
        let kind = match kind.as_str() {
            "revolute" => JointType::Revolute,
            "revolute_cw" => JointType::RevoluteCw,
            "prismatic" => JointType::Prismatic { axis },
            other => return Err(bad(format!("body {}: unknown joint type `{other}`", k + 1))),
        };
        let parent_name = names
            .get(parent)
            .filter(|_| parent <= k)
            .ok_or_else(|| bad(format!("body {}: parent {parent} is not an earlier body", k + 1)))?;
        let spec = JointSpec {
            name: joint.clone(),
            kind: Some(kind),
            origin: from_transform(origin),
            limits: JointLimits {
                lower: limits[0],
                upper: limits[1],
                velocity: limits[2],
                effort: limits[3],
            },
            damping,
            friction,
            armature,
        };
        let inertia = Inertia { m: inertia[0], h: [inertia[1], inertia[2]], i_o: inertia[3] };
        b.add_body(&name, parent_name, spec, inertia).map_err(engine)?;
        names.push(name);
        joints.push(joint);
    }
    let body_name = |i: usize, what: &str| {
        names.get(i).cloned().ok_or_else(|| bad(format!("{what}: body {i} does not exist")))
    };
    for (name, body, pose) in frames {
        b.add_frame(&name, &body_name(body, &name)?, from_transform(pose)).map_err(engine)?;
    }
    for (name, kind, axis, body_a, frame_a, body_b, frame_b, actuated, effort) in loops {
        let kind = match kind.as_str() {
            "revolute" => LoopJointType::Revolute,
            "prismatic" => LoopJointType::Prismatic { axis },
            "weld" => LoopJointType::Weld,
            other => return Err(bad(format!("loop joint `{name}`: unknown type `{other}`"))),
        };
        let (a, b_name) = (body_name(body_a, &name)?, body_name(body_b, &name)?);
        b.add_loop_joint(&name, kind, &a, from_transform(frame_a), &b_name, from_transform(frame_b))
            .map_err(engine)?;
        if actuated || effort != f64::INFINITY {
            b.set_loop_joint_actuated(&name, actuated, effort).map_err(engine)?;
        }
    }
    let joint_name =
        |j: usize| joints.get(j).cloned().ok_or_else(|| bad(format!("coupling: joint {j} does not exist")));
    for (joint, source, multiplier, offset) in couplings {
        b.add_coupling(&joint_name(joint)?, &joint_name(source)?, multiplier, offset).map_err(engine)?;
    }
    b.build().map_err(engine)
}
