//! Ready-made mechanisms: the paper's triple pendulum, pendulums and serial chains for tests,
//! and the sagittal biped of the benches.

use crate::builder::{JointSpec, ModelBuilder};
use crate::error::Result;
use crate::model::Model;
use crate::spatial::{Inertia, Real};

/// The triple pendulum of the paper's section 5: a 3R chain in the vertical plane, upright at
/// `q = 0`, link lengths 0.2, 0.25 and 0.35 m, point masses 0.7, 0.5 and 0.3 kg at the far end
/// of each link. Joints `q1` (the passive support), `q2`, `q3`; frames `tip`.
pub fn triple_pendulum() -> Model {
    upright_chain(&[0.2, 0.25, 0.35], &[0.7, 0.5, 0.3]).expect("the triple pendulum is valid")
}

/// The double pendulum of the paper's sections 2-3, with the first two links of the triple
/// pendulum (0.2 m, 0.7 kg; 0.25 m, 0.5 kg + 0.3 kg so that the total mass is the same).
pub fn double_pendulum() -> Model {
    upright_chain(&[0.2, 0.25], &[0.7, 0.8]).expect("the double pendulum is valid")
}

/// An upright chain of revolute joints on the fixed base, link i of length `lengths[i]` with a
/// point mass `masses[i]` at its far end; links along +y at q = 0. Joints `q1`, `q2`, ...,
/// bodies `link1`, `link2`, ..., frame `tip` at the end of the last link.
pub fn upright_chain(lengths: &[Real], masses: &[Real]) -> Result<Model> {
    let mut b = ModelBuilder::new();
    let mut parent = "world".to_string();
    let mut prev_len = 0.0;
    for (k, (&l, &m)) in lengths.iter().zip(masses).enumerate() {
        let name = format!("link{}", k + 1);
        b.add_body(
            &name,
            &parent,
            JointSpec::revolute(&format!("q{}", k + 1)).at(0.0, prev_len),
            Inertia::point_mass(m, [0.0, l]),
        )?;
        parent = name;
        prev_len = l;
    }
    b.add_frame("tip", &parent, crate::spatial::Transform::translation([0.0, prev_len]))?;
    b.build()
}

/// A chain of `n` revolute-z joints with links of length 0.3 m along x at q = 0, 1 kg each with
/// the centre of mass mid-link and 0.01 kg m^2 about it (the benchmark chain, the same as the
/// Pinocchio comparison's). Joints `j1..jn`.
pub fn revolute_chain(n: usize) -> Model {
    let mut b = ModelBuilder::new();
    let mut parent = "world".to_string();
    for k in 0..n {
        let name = format!("b{}", k + 1);
        let x = if k == 0 { 0.0 } else { 0.3 };
        b.add_body(
            &name,
            &parent,
            JointSpec::revolute(&format!("j{}", k + 1)).at(x, 0.0),
            Inertia::new(1.0, [0.15, 0.0], 0.01),
        )
        .expect("valid chain");
        parent = name;
    }
    b.build().expect("valid chain")
}

/// A sagittal biped: a 3-DoF planar floating torso, two legs of three links (hip, knee, ankle)
/// and two arms of two links (shoulder, elbow); 13 degrees of freedom.
pub fn sagittal_biped() -> Model {
    let mut b = ModelBuilder::new();
    b.add_floating_base("torso", "world", Inertia::new(10.0, [0.0, 0.25], 0.3)).expect("valid");
    for side in ["left", "right"] {
        let thigh = format!("{side}_thigh");
        let shank = format!("{side}_shank");
        let foot = format!("{side}_foot");
        b.add_body(
            &thigh,
            "torso",
            JointSpec::revolute(&format!("{side}_hip")),
            Inertia::new(3.0, [0.0, -0.2], 0.04),
        )
        .expect("valid");
        b.add_body(
            &shank,
            &thigh,
            JointSpec::revolute(&format!("{side}_knee")).at(0.0, -0.4),
            Inertia::new(2.0, [0.0, -0.2], 0.03),
        )
        .expect("valid");
        b.add_body(
            &foot,
            &shank,
            JointSpec::revolute(&format!("{side}_ankle")).at(0.0, -0.4),
            Inertia::new(0.8, [0.05, -0.03], 0.004),
        )
        .expect("valid");
        let upper = format!("{side}_upper_arm");
        let fore = format!("{side}_forearm");
        b.add_body(
            &upper,
            "torso",
            JointSpec::revolute(&format!("{side}_shoulder")).at(0.0, 0.5),
            Inertia::new(1.5, [0.0, -0.15], 0.01),
        )
        .expect("valid");
        b.add_body(
            &fore,
            &upper,
            JointSpec::revolute(&format!("{side}_elbow")).at(0.0, -0.3),
            Inertia::new(1.0, [0.0, -0.15], 0.008),
        )
        .expect("valid");
    }
    b.build().expect("valid biped")
}
