//! Kinetic and potential energy.
//!
//! Source: RBDA chapter 2: `T = sum_i v_i . I_i v_i / 2`; `V = -sum_i m_i g . c_i` with
//! `c_i` the world centre of mass of body i (zero at the world origin).
//!
//! 1. poses and velocities; 2. sum over bodies. Cost: O(n).

use crate::algorithms::kinematics::{poses_of, velocities};
use crate::algorithms::momentum::com_unchecked;
use crate::data::Data;
use crate::error::{Result, check_vec};
use crate::model::Model;
use crate::spatial::Real;

/// Kinetic energy at `(q, qd)` (armature rotors included: `armature_i qd_i^2 / 2`).
pub fn kinetic_energy(model: &Model, data: &mut Data, q: &[Real], qd: &[Real]) -> Result<Real> {
    check_vec("q", q, model.nv())?;
    check_vec("qd", qd, model.nv())?;
    poses_of(model, data, q);
    velocities(model, data, qd);
    let mut t = 0.0;
    for i in 1..model.nb {
        t += model.inertia[i].kinetic_energy(&data.v[i]) + 0.5 * model.armature[i] * qd[i - 1] * qd[i - 1];
    }
    Ok(t)
}

/// Potential energy in the model's gravity field, zero with the centre of mass at the origin.
pub fn potential_energy(model: &Model, data: &mut Data, q: &[Real]) -> Result<Real> {
    check_vec("q", q, model.nv())?;
    poses_of(model, data, q);
    com_unchecked(model, data);
    let g = model.gravity;
    Ok(-data.mass * (g[0] * data.com[0] + g[1] * data.com[1]))
}

/// Kinetic plus potential energy.
pub fn total_energy(model: &Model, data: &mut Data, q: &[Real], qd: &[Real]) -> Result<Real> {
    Ok(kinetic_energy(model, data, q, qd)? + potential_energy(model, data, q)?)
}
