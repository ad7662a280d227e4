//! What the joints receive of the commanded efforts: the actuator saturates at its effort limit,
//! and the joint's viscous damping opposes its motion. Every simulator of the workspace
//! ([`crate::Simulator`], [`crate::loops::LoopSimulator`], the balance crate's experiments) goes
//! through [`joint_efforts`], so the two laws exist once.
//!
//! ```text
//! tau_i     <- clamp(tau_i, -effort_i, effort_i)      (saturation: what the actuator delivers)
//! tau_eff_i  = tau_i - damping_i qd_i                 (viscous damping: what the dynamics see)
//! ```
//!
//! with `effort_i` and `damping_i` the joint's [`crate::JointLimits::effort`] (infinite when
//! absent) and [`crate::Model::damping`] (RBDA section 1.6 counts both in the joint force).
//!
//! 1. reject a non-finite commanded effort ([`Error::Diverged`]);
//! 2. when [`Actuation::saturate`], clamp it and write the clamped value back;
//! 3. when [`Actuation::damping`], subtract the damping force.
//!
//! Cost: O(n). Allocates nothing.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::spatial::Real;

/// Which of the two laws apply (both by default).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Actuation {
    /// Clamp the commanded efforts to the joints' effort limits (default true).
    pub saturate: bool,
    /// Subtract the joints' viscous damping `d_i qd_i` (default true).
    pub damping: bool,
}

impl Default for Actuation {
    fn default() -> Self {
        Actuation { saturate: true, damping: true }
    }
}

/// `tau_i <- clamp(tau_i, -effort_i, effort_i)` for every joint (the joints' effort limits).
pub fn saturate(model: &Model, tau: &mut [Real]) {
    for (u, lim) in tau.iter_mut().zip(&model.limits[1..]) {
        *u = u.clamp(-lim.effort, lim.effort);
    }
}

/// The efforts at joint rates `qd` under the commanded `tau` at time `t`: `tau` clamped in place
/// (with [`Actuation::saturate`]) and `tau_eff = tau - d qd` (with [`Actuation::damping`]; else
/// `tau_eff = tau`). Errors on wrong lengths and with [`Error::Diverged`] at `t` on a non-finite
/// commanded effort.
#[inline]
pub fn joint_efforts(
    model: &Model,
    actuation: Actuation,
    t: Real,
    qd: &[Real],
    tau: &mut [Real],
    tau_eff: &mut [Real],
) -> Result<()> {
    let n = model.nv();
    for (what, len) in [("qd", qd.len()), ("tau", tau.len()), ("effective tau", tau_eff.len())] {
        if len != n {
            return Err(Error::SizeMismatch { what, expected: n, got: len });
        }
    }
    for k in 0..n {
        let mut u = tau[k];
        if !u.is_finite() {
            return Err(Error::Diverged { t, what: "control effort" });
        }
        if actuation.saturate {
            let e = model.limits[k + 1].effort;
            u = u.clamp(-e, e);
            tau[k] = u;
        }
        if actuation.damping {
            u -= model.damping[k + 1] * qd[k];
        }
        tau_eff[k] = u;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Inertia, JointSpec, ModelBuilder};

    fn two_joints() -> Model {
        let mut b = ModelBuilder::new();
        let i = Inertia::new(1.0, [0.0, -0.5], 0.01);
        b.add_body("a", "world", JointSpec::revolute("j1").effort_limit(2.0).damping(0.5), i).unwrap();
        b.add_body("b", "a", JointSpec::revolute("j2").at(0.0, -1.0), i).unwrap();
        b.build().unwrap()
    }

    #[test]
    fn saturation_then_damping() {
        let model = two_joints();
        let (mut tau, mut eff) = ([3.0, -7.0], [0.0; 2]);
        joint_efforts(&model, Actuation::default(), 0.0, &[4.0, 1.0], &mut tau, &mut eff).unwrap();
        // j1: clamped to 2, minus 0.5 * 4; j2: no limit and no damping
        assert_eq!(tau, [2.0, -7.0]);
        assert_eq!(eff, [0.0, -7.0]);
        let mut tau = [3.0, -7.0];
        let off = Actuation { saturate: false, damping: false };
        joint_efforts(&model, off, 0.0, &[4.0, 1.0], &mut tau, &mut eff).unwrap();
        assert_eq!((tau, eff), ([3.0, -7.0], [3.0, -7.0]));
        let mut tau = [-9.0, 1.0];
        saturate(&model, &mut tau);
        assert_eq!(tau, [-2.0, 1.0]);
    }

    #[test]
    fn bad_input_is_an_error() {
        let model = two_joints();
        let mut eff = [0.0; 2];
        let r = joint_efforts(&model, Actuation::default(), 1.5, &[0.0; 2], &mut [Real::NAN, 0.0], &mut eff);
        assert!(matches!(r, Err(Error::Diverged { t, what: "control effort" }) if t == 1.5));
        let r = joint_efforts(&model, Actuation::default(), 0.0, &[0.0], &mut [0.0; 2], &mut eff);
        assert!(matches!(r, Err(Error::SizeMismatch { what: "qd", .. })));
    }
}
