//! Centre of mass, its velocity, and the spatial momentum of the whole system.
//!
//! Source: RBDA chapter 2 (momentum `h_i = I_i v_i`) and the paper's eq. 5 and appendix:
//! the total momentum about the world origin is `h = sum_i i_x_0^T I_i v_i`; its angular part
//! about a point P is `n_P = n_0 - P x f`; its linear part is `m c_dot`.
//!
//! 1. poses (and velocities);
//! 2. sum the first moments `m_i c_i` (world coordinates) and the body momenta mapped to world
//!    coordinates.
//!
//! Cost: O(n).

use crate::algorithms::kinematics::{poses_of, velocities};
use crate::data::Data;
use crate::error::{Result, check_vec};
use crate::model::Model;
use crate::spatial::{Force, Inertia, Real};

/// Total mass and centre of mass in world coordinates (into `data.mass`, `data.com`).
pub fn center_of_mass(model: &Model, data: &mut Data, q: &[Real]) -> Result<[Real; 2]> {
    check_vec("q", q, model.nv())?;
    poses_of(model, data, q);
    com_unchecked(model, data);
    Ok(data.com)
}

#[inline]
pub(crate) fn com_unchecked(model: &Model, data: &mut Data) {
    let mut m = 0.0;
    let mut h = [0.0, 0.0];
    for i in 1..model.nb {
        let inertia = &model.inertia[i];
        let x = &data.x_world[i];
        // first moment in world axes: m r + E^T h
        let hw = x.inv_rotate(inertia.h);
        h[0] += inertia.m * x.r[0] + hw[0];
        h[1] += inertia.m * x.r[1] + hw[1];
        m += inertia.m;
    }
    data.mass = m;
    // a model without moving mass (only the fixed base) has no centre of mass to speak of:
    // report the origin rather than 0 / 0
    data.com = if m > 0.0 { [h[0] / m, h[1] / m] } else { [0.0, 0.0] };
}

/// Centre of mass and its velocity in world coordinates (into `data.com`, `data.com_vel`).
pub fn center_of_mass_velocity(
    model: &Model,
    data: &mut Data,
    q: &[Real],
    qd: &[Real],
) -> Result<([Real; 2], [Real; 2])> {
    let h = momentum(model, data, q, qd)?;
    let m = data.mass;
    data.com_vel = if m > 0.0 { [h.fx / m, h.fy / m] } else { [0.0, 0.0] };
    Ok((data.com, data.com_vel))
}

/// The spatial momentum of the whole system about the world origin in world coordinates
/// `[L_0, p_x, p_y]`. Also leaves the centre of mass and the body velocities in `data`.
pub fn momentum(model: &Model, data: &mut Data, q: &[Real], qd: &[Real]) -> Result<Force> {
    check_vec("q", q, model.nv())?;
    check_vec("qd", qd, model.nv())?;
    poses_of(model, data, q);
    velocities(model, data, qd);
    com_unchecked(model, data);
    Ok(momentum_unchecked(model, data))
}

#[inline]
pub(crate) fn momentum_unchecked(model: &Model, data: &Data) -> Force {
    let mut h = Force::ZERO;
    for i in 1..model.nb {
        let hi = model.inertia[i].mul_motion(&data.v[i]);
        h += data.x_world[i].inv_apply_force(&hi);
    }
    h
}

/// The angular momentum about the world point `p` (after [`momentum`] gave `h`).
#[inline]
pub fn angular_momentum_about(h: &Force, p: [Real; 2]) -> Real {
    h.moment_about(p)
}

/// Composite inertia of the whole system in world coordinates about the world origin.
pub fn system_inertia_world(model: &Model, data: &mut Data, q: &[Real]) -> Result<Inertia> {
    check_vec("q", q, model.nv())?;
    poses_of(model, data, q);
    let mut total = Inertia::ZERO;
    for i in 1..model.nb {
        total += model.inertia[i].transform_to_parent(&data.x_world[i]);
    }
    Ok(total)
}
