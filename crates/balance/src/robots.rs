//! Example robots for balancing: a leg with a four-bar knee (a kinematic loop, the paper's section 4).

use planar_multibody::error::Result;
use planar_multibody::loops::mechanisms::bar;
use planar_multibody::{Inertia, JointSpec, LoopJointType, Model, ModelBuilder, Real, Transform};

/// Half the spacing of the four-bar knee's pivots (m).
pub const KNEE_HALF_WIDTH: Real = 0.025;
/// Height of the thigh's pivots above the shank's at the straight knee (m).
pub const KNEE_HEIGHT: Real = 0.04;

/// A leg standing on a pin at its ankle, with a crossed four-bar knee (like the human cruciate
/// ligaments) and a torso on a hip joint. Upright at `q = 0` with the loop closed.
///
/// Tree joints in order: `ankle` (the passive support), `knee` (front bar on the shank, an
/// actuated independent joint), `knee_follow` (thigh on the front bar, dependent), `knee_rear`
/// (rear bar on the shank, dependent), `hip` (actuated, independent); the loop joint `knee_loop`
/// pins the rear bar's end to the thigh. Shank 0.45 m, 3 kg; bars 0.05 kg; thigh 0.42 m, 4 kg;
/// torso 8 kg with its centre of mass 0.3 m above the hip.
pub fn four_bar_knee() -> Result<Model> {
    let (a, h) = (KNEE_HALF_WIDTH, KNEE_HEIGHT);
    let len = ((2.0 * a).powi(2) + h * h).sqrt();
    let front = h.atan2(2.0 * a);
    let rear = h.atan2(-2.0 * a);
    let mut b = ModelBuilder::new();
    b.add_body("shank", "world", JointSpec::revolute("ankle"), Inertia::new(3.0, [0.0, 0.22], 0.04))?;
    b.add_body("front_bar", "shank", JointSpec::revolute("knee").at_pose(-a, 0.45, front), bar(0.05, len))?;
    // the thigh's frame is at its front pivot, axes upright at q = 0
    b.add_body(
        "thigh",
        "front_bar",
        JointSpec::revolute("knee_follow").at_pose(len, 0.0, -front),
        Inertia::new(4.0, [-a, 0.2], 0.05),
    )?;
    b.add_body("rear_bar", "shank", JointSpec::revolute("knee_rear").at_pose(a, 0.45, rear), bar(0.05, len))?;
    b.add_loop_joint(
        "knee_loop",
        LoopJointType::Revolute,
        "rear_bar",
        Transform::translation([len, 0.0]),
        "thigh",
        Transform::translation([-2.0 * a, 0.0]),
    )?;
    b.add_body(
        "torso",
        "thigh",
        JointSpec::revolute("hip").at(-a, 0.42),
        Inertia::new(8.0, [0.0, 0.3], 0.3),
    )?;
    b.build()
}
