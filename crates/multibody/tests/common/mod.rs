//! Shared helpers of the multibody integration tests: random trees and states, and models with
//! changed limits.
#![allow(dead_code)]

use planar_multibody::*;

/// The shared seeded generator of the tests, so failures reproduce from the seed.
pub use planar_testkit::SplitMix64 as Rng;

/// A random tree of `n` moving bodies with mixed revolute and prismatic joints, random joint
/// placements, inertias, armatures and some welded links.
pub fn random_tree(seed: u64, n: usize) -> Model {
    let mut rng = Rng(seed);
    let mut b = ModelBuilder::new();
    let mut links = vec!["world".to_string()];
    for k in 0..n {
        let parent = links[rng.below(links.len())].clone();
        let name = format!("b{k}");
        let origin = (rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-3.0, 3.0));
        let pick = rng.uniform(0.0, 1.0);
        let joint = if pick < 0.5 {
            JointSpec::revolute(&format!("j{k}"))
        } else if pick < 0.7 {
            JointSpec::revolute_cw(&format!("j{k}"))
        } else {
            let a = rng.uniform(-3.0, 3.0);
            JointSpec::prismatic(&format!("j{k}"), [a.cos(), a.sin()])
        };
        let joint = joint.at_pose(origin.0, origin.1, origin.2).armature(if rng.below(3) == 0 {
            rng.uniform(0.0, 0.1)
        } else {
            0.0
        });
        let inertia = Inertia::new(
            rng.uniform(0.1, 2.0),
            [rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)],
            rng.uniform(0.001, 0.05),
        );
        b.add_body(&name, &parent, joint, inertia).unwrap();
        links.push(name.clone());
        if rng.below(5) == 0 {
            // a welded link hanging on this body
            let w = format!("w{k}");
            b.add_body(
                &w,
                &name,
                JointSpec::fixed(&format!("f{k}")).at_pose(
                    rng.uniform(-0.2, 0.2),
                    0.1,
                    rng.uniform(-1.0, 1.0),
                ),
                Inertia::new(rng.uniform(0.1, 1.0), [0.05, 0.02], 0.003),
            )
            .unwrap();
            links.push(w);
        }
    }
    b.build().unwrap()
}

/// `model` with the limits of joint `i` (the joint of body `i`) changed by `f`, built again.
pub fn with_limits(model: &Model, i: usize, f: impl FnOnce(&mut JointLimits)) -> Model {
    let mut b = ModelBuilder::from_model(model);
    b.update_joint_limits(&model.joint_names()[i], f).expect("valid limits");
    b.build().expect("a valid model")
}

/// `model` with gravity `g`, built again.
pub fn with_gravity(model: &Model, g: [f64; 2]) -> Model {
    ModelBuilder::from_model(model).gravity(g).build().expect("a valid model")
}
