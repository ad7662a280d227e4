//! Every buffer an algorithm writes, allocated once per model by [`Data::new`].

use crate::model::Model;
use crate::spatial::{ArticulatedInertia, Force, Inertia, Motion, Real, Transform};
use nalgebra::{DMatrix, DVector};

/// Work and result buffers for one [`Model`]. Algorithms take `&mut Data`, write into it and
/// return borrows of their results; after `Data::new` they allocate nothing.
#[derive(Clone, Debug)]
pub struct Data {
    /// `x_up[i]`: from parent coordinates to body `i` coordinates (`i_x_lambda(i)`).
    pub x_up: Vec<Transform>,
    /// `x_world[i]`: from world coordinates to body `i` coordinates (`i_x_0`); its `r` is the
    /// body origin in the world and its angle the body's orientation.
    pub x_world: Vec<Transform>,
    /// Body velocities in body coordinates.
    pub v: Vec<Motion>,
    /// Body accelerations in body coordinates (gravity enters as a base acceleration in RNEA
    /// and ABA, so after `forward_kinematics_acc` these are the true accelerations).
    pub a: Vec<Motion>,
    /// Body forces (RNEA) in body coordinates.
    pub f: Vec<Force>,
    /// Composite rigid-body inertias in body coordinates (row extraction, `crba_rows`; `crba`
    /// leaves them in world coordinates in `i_c_world`).
    pub i_c: Vec<Inertia>,
    /// Articulated-body inertias (ABA).
    pub i_a: Vec<ArticulatedInertia>,
    /// Articulated bias forces (ABA).
    pub p_a: Vec<Force>,
    /// `U_i = I_i^A S_i` (ABA).
    pub u_vec: Vec<Force>,
    /// `D_i = S_i^T U_i + armature` (ABA), stored inverted.
    pub d_inv: Vec<Real>,
    /// `u_i = tau_i - S_i^T p_i` (ABA).
    pub u: Vec<Real>,
    /// Velocity-product accelerations `c_i = v_i x S_i qd_i` (ABA).
    pub c_acc: Vec<Motion>,
    /// Joint axes in world coordinates (row extraction, Jacobians).
    pub s_world: Vec<Motion>,
    /// `I^c_i S_i` in world coordinates (row extraction).
    pub f_world: Vec<Force>,
    /// Subtree-membership flags (row extraction).
    pub in_subtree: Vec<bool>,
    /// Workspace of the poses: `sin q_j` of every joint variable (index `j = i - 1`). Not a
    /// result (`crba` of a short chain takes its rotations without it).
    pub(crate) sin_q: Vec<Real>,
    /// Workspace of the poses: `cos q_j`, as `sin_q`.
    pub(crate) cos_q: Vec<Real>,
    /// Composite rigid-body inertias in world coordinates (CRBA).
    pub i_c_world: Vec<Inertia>,
    /// CRBA's workspace on trees and on the chains its fused pass does not take: the joint axes `S_i` in
    /// world coordinates, one array per component (`[omega, vx, vy]`, index `i - 1`), so that
    /// the entries of H vectorise. Not a result: the fused pass of short chains keeps them in
    /// registers and does not write them.
    pub(crate) crba_s: [Vec<Real>; 3],
    /// CRBA's workspace with `crba_s`: `I^c_i S_i` in world coordinates (`[n, fx, fy]`).
    pub(crate) crba_f: [Vec<Real>; 3],
    /// Joint-space inertia matrix H (CRBA). On a branched tree the entries between bodies on
    /// different branches are zero from `Data::new`, and CRBA does not write them again (as
    /// Pinocchio's CRBA does not rewrite its `Data::M`): read `h`, or change a copy of it, but
    /// do not write into it (debug builds check this on every CRBA of a tree).
    pub h: DMatrix<Real>,
    /// Tree-sparse factor of H (LTDL, RBDA 6.5): D on the diagonal, L transposed above it.
    pub l: DMatrix<Real>,
    /// Generalized forces (RNEA result).
    pub tau: DVector<Real>,
    /// Bias forces C(q, qd, f_ext) (RNEA with qdd = 0).
    pub c: DVector<Real>,
    /// Gravity torques.
    pub g: DVector<Real>,
    /// Joint accelerations (forward dynamics result).
    pub qdd: DVector<Real>,
    /// Scratch vector of length nv.
    pub tmp: DVector<Real>,
    /// A 3 x nv Jacobian (rows omega, vx, vy in world coordinates).
    pub jacobian: DMatrix<Real>,
    /// Centre of mass in world coordinates.
    pub com: [Real; 2],
    /// Centre-of-mass velocity in world coordinates.
    pub com_vel: [Real; 2],
    /// Total mass.
    pub mass: Real,
}

impl Data {
    /// Allocates every buffer for `model`.
    pub fn new(model: &Model) -> Self {
        let nb = model.nb;
        let n = model.nv();
        Data {
            x_up: vec![Transform::IDENTITY; nb],
            x_world: vec![Transform::IDENTITY; nb],
            v: vec![Motion::ZERO; nb],
            a: vec![Motion::ZERO; nb],
            f: vec![Force::ZERO; nb],
            i_c: vec![Inertia::ZERO; nb],
            i_a: vec![ArticulatedInertia::default(); nb],
            p_a: vec![Force::ZERO; nb],
            u_vec: vec![Force::ZERO; nb],
            d_inv: vec![0.0; nb],
            u: vec![0.0; nb],
            c_acc: vec![Motion::ZERO; nb],
            s_world: vec![Motion::ZERO; nb],
            f_world: vec![Force::ZERO; nb],
            in_subtree: vec![false; nb],
            sin_q: vec![0.0; n],
            cos_q: vec![1.0; n],
            i_c_world: vec![Inertia::ZERO; nb],
            crba_s: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            crba_f: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            h: DMatrix::zeros(n, n),
            l: DMatrix::zeros(n, n),
            tau: DVector::zeros(n),
            c: DVector::zeros(n),
            g: DVector::zeros(n),
            qdd: DVector::zeros(n),
            tmp: DVector::zeros(n),
            jacobian: DMatrix::zeros(3, n),
            com: [0.0; 2],
            com_vel: [0.0; 2],
            mass: 0.0,
        }
    }
}
