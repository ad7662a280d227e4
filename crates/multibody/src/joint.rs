//! Joint types and their kernels (RBDA's `jcalc` and the products with the motion subspace),
//! and the limits a joint carries.
//!
//! A planar joint has one degree of freedom: a rotation about z (either sense) or a translation
//! along an in-plane axis. Every kernel is a `match` on [`JointType`] written out per type, so
//! that a revolute joint's `S`, which picks one component, costs no multiplication by zero.

use crate::spatial::{ArticulatedInertia, Force, Inertia, Motion, Real, Transform};

/// The type of a one-degree-of-freedom joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointType {
    /// Rotation about z. `S = [1, 0, 0]`.
    Revolute,
    /// Rotation about -z (clockwise positive), `S = [-1, 0, 0]`: a revolute joint whose
    /// described axis points into the page (a URDF axis opposite to the plane normal), so that
    /// its variable keeps the sign of the description.
    RevoluteCw,
    /// Translation along a unit in-plane direction given in the joint frame.
    /// `S = [0, ux, uy]`.
    Prismatic {
        /// Unit axis in the joint frame.
        axis: [Real; 2],
    },
}

impl JointType {
    /// The motion subspace `S` in the successor body's coordinates.
    #[inline(always)]
    pub fn s(&self) -> Motion {
        match *self {
            JointType::Revolute => Motion::new(1.0, 0.0, 0.0),
            JointType::RevoluteCw => Motion::new(-1.0, 0.0, 0.0),
            JointType::Prismatic { axis } => Motion::new(0.0, axis[0], axis[1]),
        }
    }

    /// `S` in world coordinates for a successor body at `x_world` (`0_X_i S`), written out per
    /// joint type: a revolute joint's axis through the body origin `r` is `[1, r_y, -r_x]`.
    #[inline(always)]
    pub fn world_s(&self, x_world: &Transform) -> Motion {
        let r = x_world.r;
        match *self {
            JointType::Revolute => Motion::new(1.0, r[1], -r[0]),
            JointType::RevoluteCw => Motion::new(-1.0, -r[1], r[0]),
            JointType::Prismatic { axis } => {
                let u = x_world.inv_rotate(axis);
                Motion::new(0.0, u[0], u[1])
            }
        }
    }

    /// The joint transform `X_J(q)` from the joint frame on the parent to the successor body.
    #[inline(always)]
    pub fn jcalc(&self, q: Real) -> Transform {
        match *self {
            JointType::Revolute => Transform::rotation(q),
            JointType::RevoluteCw => Transform::rotation(-q),
            JointType::Prismatic { axis } => Transform::translation([q * axis[0], q * axis[1]]),
        }
    }

    /// `x_up = X_J(q) x_tree`, written out per joint type: a revolute joint only rotates
    /// `x_tree` (4 multiplications), a prismatic joint only shifts it.
    #[inline(always)]
    pub fn x_up(&self, q: Real, x_tree: &Transform) -> Transform {
        let (ct, st) = (x_tree.c, x_tree.s);
        match *self {
            JointType::Revolute | JointType::RevoluteCw => {
                let (sq, cq) = crate::spatial::trig::sin_cos(q);
                let sq = if matches!(self, JointType::RevoluteCw) { -sq } else { sq };
                Transform { c: cq * ct - sq * st, s: sq * ct + cq * st, r: x_tree.r }
            }
            JointType::Prismatic { axis } => {
                Transform { c: ct, s: st, r: x_tree.inv_apply_point([q * axis[0], q * axis[1]]) }
            }
        }
    }

    /// `S^T f`: for a revolute joint just the moment `f.n` (no multiplications by zero, which
    /// the compiler may not remove under IEEE rules).
    #[inline(always)]
    pub fn s_dot(&self, f: &Force) -> Real {
        match *self {
            JointType::Revolute => f.n,
            JointType::RevoluteCw => -f.n,
            JointType::Prismatic { axis } => axis[0] * f.fx + axis[1] * f.fy,
        }
    }

    /// `m += S x`.
    #[inline(always)]
    pub fn add_s(&self, m: &mut Motion, x: Real) {
        match *self {
            JointType::Revolute => m.w += x,
            JointType::RevoluteCw => m.w -= x,
            JointType::Prismatic { axis } => {
                m.vx += axis[0] * x;
                m.vy += axis[1] * x;
            }
        }
    }

    /// `v x (S qd)`, the velocity-product acceleration of the joint.
    #[inline(always)]
    pub fn v_cross_s(&self, v: &Motion, qd: Real) -> Motion {
        match *self {
            JointType::Revolute => Motion { w: 0.0, vx: v.vy * qd, vy: -v.vx * qd },
            JointType::RevoluteCw => Motion { w: 0.0, vx: -v.vy * qd, vy: v.vx * qd },
            JointType::Prismatic { axis } => {
                let w = v.w * qd;
                Motion { w: 0.0, vx: -w * axis[1], vy: w * axis[0] }
            }
        }
    }

    /// `I S` for a rigid-body inertia.
    #[inline(always)]
    pub fn inertia_s(&self, i: &Inertia) -> Force {
        match *self {
            JointType::Revolute => Force { n: i.i_o, fx: -i.h[1], fy: i.h[0] },
            JointType::RevoluteCw => Force { n: -i.i_o, fx: i.h[1], fy: -i.h[0] },
            JointType::Prismatic { axis } => i.mul_motion(&Motion::new(0.0, axis[0], axis[1])),
        }
    }

    /// `I^A S` for an articulated inertia.
    #[inline(always)]
    pub fn articulated_s(&self, ia: &ArticulatedInertia) -> Force {
        match *self {
            JointType::Revolute => Force { n: ia.a[0], fx: ia.a[1], fy: ia.a[2] },
            JointType::RevoluteCw => Force { n: -ia.a[0], fx: -ia.a[1], fy: -ia.a[2] },
            JointType::Prismatic { axis } => ia.mul_motion(&Motion::new(0.0, axis[0], axis[1])),
        }
    }

    /// Whether the joint is revolute (either sense of rotation).
    pub fn is_revolute(&self) -> bool {
        matches!(self, JointType::Revolute | JointType::RevoluteCw)
    }
}

/// Position, velocity and effort limits of one joint (infinite when absent).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit.
    pub lower: Real,
    /// Upper position limit.
    pub upper: Real,
    /// Largest speed magnitude.
    pub velocity: Real,
    /// Largest force or torque magnitude.
    pub effort: Real,
}

impl Default for JointLimits {
    fn default() -> Self {
        JointLimits {
            lower: Real::NEG_INFINITY,
            upper: Real::INFINITY,
            velocity: Real::INFINITY,
            effort: Real::INFINITY,
        }
    }
}
