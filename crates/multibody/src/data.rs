//! Every buffer an algorithm writes, allocated once per model by [`Data::new`]: the results,
//! read through accessors, and the algorithms' private workspace.
//!
//! A result that depends on an earlier pass is taken with proof that the pass ran: every
//! computation of the poses gives `Data` a new stamp, [`crate::forward_kinematics`] returns it
//! as a [`Poses`] token, and the functions that reuse the poses ([`crate::rnea_at_poses`],
//! [`crate::crba_rows_at_poses`]) refuse a token of an earlier stamp or of another `Data`.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::spatial::{ArticulatedInertia, Force, Inertia, Motion, Real, Transform};
use nalgebra::{DMatrix, DVector};

/// Work and result buffers for one [`Model`]. Algorithms take `&mut Data`, write into it and
/// return borrows of their results; after `Data::new` they allocate nothing.
#[derive(Clone, Debug)]
pub struct Data {
    /// Which `Data` this is (a clone is another one), for the [`Poses`] tokens.
    pub(crate) id: DataId,
    /// How many times the poses were computed (the stamp of the current ones).
    pub(crate) stamp: u64,
    /// `x_up[i]`: from parent coordinates to body `i` coordinates (`i_x_lambda(i)`).
    pub(crate) x_up: Vec<Transform>,
    /// `x_world[i]`: from world coordinates to body `i` coordinates (`i_x_0`); its `r` is the
    /// body origin in the world and its angle the body's orientation.
    pub(crate) x_world: Vec<Transform>,
    /// Body velocities in body coordinates.
    pub(crate) v: Vec<Motion>,
    /// Body accelerations in body coordinates (gravity enters as a base acceleration in RNEA
    /// and ABA, so after `forward_kinematics_acc` these are the true accelerations).
    pub(crate) a: Vec<Motion>,
    /// Body forces (RNEA) in body coordinates.
    pub(crate) f: Vec<Force>,
    /// Articulated-body inertias (ABA).
    pub(crate) i_a: Vec<ArticulatedInertia>,
    /// Articulated bias forces (ABA).
    pub(crate) p_a: Vec<Force>,
    /// `U_i = I_i^A S_i` (ABA).
    pub(crate) u_vec: Vec<Force>,
    /// `D_i = S_i^T U_i + armature` (ABA), stored inverted.
    pub(crate) d_inv: Vec<Real>,
    /// `u_i = tau_i - S_i^T p_i` (ABA).
    pub(crate) u: Vec<Real>,
    /// Velocity-product accelerations `c_i = v_i x S_i qd_i` (ABA).
    pub(crate) c_acc: Vec<Motion>,
    /// Subtree-membership flags (row extraction).
    pub(crate) in_subtree: Vec<bool>,
    /// Workspace of the poses: `sin q_j` of every joint variable (index `j = i - 1`). Not a
    /// result (`crba` of a short chain takes its rotations without it).
    pub(crate) sin_q: Vec<Real>,
    /// Workspace of the poses: `cos q_j`, as `sin_q`.
    pub(crate) cos_q: Vec<Real>,
    /// Composite rigid-body inertias in world coordinates (CRBA).
    pub(crate) i_c_world: Vec<Inertia>,
    /// CRBA's inward pass (`crba_rows`, and `crba` outside its short-chain kernel, which keeps
    /// them in registers): the joint axes `S_i` in world coordinates, one array per component
    /// (`[omega, vx, vy]`, index `i - 1`), so that the entries of H vectorise.
    pub(crate) crba_s: [Vec<Real>; 3],
    /// CRBA's workspace with `crba_s`: `I^c_i S_i` in world coordinates (`[n, fx, fy]`).
    pub(crate) crba_f: [Vec<Real>; 3],
    /// Joint-space inertia matrix H (CRBA). On a branched tree the entries between bodies on
    /// different branches are zero from `Data::new`, and CRBA does not write them again (as
    /// Pinocchio's CRBA does not rewrite its `Data::M`): read `h`, or change a copy of it, but
    /// do not write into it (debug builds check this on every CRBA of a tree).
    pub(crate) h: DMatrix<Real>,
    /// Tree-sparse factor of H (LTDL, RBDA 6.5): D on the diagonal, L transposed above it.
    pub(crate) l: DMatrix<Real>,
    /// Generalized forces (RNEA result).
    pub(crate) tau: DVector<Real>,
    /// Bias forces C(q, qd, f_ext) (RNEA with qdd = 0).
    pub(crate) c: DVector<Real>,
    /// Gravity torques.
    pub(crate) g: DVector<Real>,
    /// Joint accelerations (forward dynamics result).
    pub(crate) qdd: DVector<Real>,
    /// A 3 x nv Jacobian (rows omega, vx, vy in world coordinates).
    pub(crate) jacobian: DMatrix<Real>,
    /// Centre of mass in world coordinates.
    pub(crate) com: [Real; 2],
    /// Centre-of-mass velocity in world coordinates.
    pub(crate) com_vel: [Real; 2],
    /// Total mass.
    pub(crate) mass: Real,
}

impl Data {
    /// Allocates every buffer for `model`.
    pub fn new(model: &Model) -> Self {
        let nb = model.nb;
        let n = model.nv();
        Data {
            id: DataId::fresh(),
            stamp: 0,
            x_up: vec![Transform::IDENTITY; nb],
            x_world: vec![Transform::IDENTITY; nb],
            v: vec![Motion::ZERO; nb],
            a: vec![Motion::ZERO; nb],
            f: vec![Force::ZERO; nb],
            i_a: vec![ArticulatedInertia::default(); nb],
            p_a: vec![Force::ZERO; nb],
            u_vec: vec![Force::ZERO; nb],
            d_inv: vec![0.0; nb],
            u: vec![0.0; nb],
            c_acc: vec![Motion::ZERO; nb],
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
            jacobian: DMatrix::zeros(3, n),
            com: [0.0; 2],
            com_vel: [0.0; 2],
            mass: 0.0,
        }
    }
}

/// The identity of a [`Data`] for the [`Poses`] tokens: every `Data`, clones included, has its
/// own.
#[derive(Debug, PartialEq, Eq)]
pub(crate) struct DataId(u64);

static NEXT_DATA: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl DataId {
    fn fresh() -> Self {
        DataId(NEXT_DATA.fetch_add(1, std::sync::atomic::Ordering::Relaxed))
    }
}

impl Clone for DataId {
    /// A clone of a `Data` is another `Data`: its poses will diverge from the original's.
    fn clone(&self) -> Self {
        DataId::fresh()
    }
}

/// Proof that a [`Data`]'s poses (and, from [`crate::forward_kinematics_vel`], velocities) are
/// those of one configuration: returned by the forward kinematics, taken by the functions that
/// reuse the poses. Any later computation of the poses in that `Data` (another forward
/// kinematics, a CRBA, an RNEA, an ABA at some q) makes it stale, and a stale token or one of
/// another `Data` is refused with [`Error::StalePoses`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Poses {
    data: u64,
    stamp: u64,
}

impl Data {
    /// Marks new poses (every function that computes them calls it) and returns their token.
    #[inline(always)]
    pub(crate) fn new_poses(&mut self) -> Poses {
        self.stamp = self.stamp.wrapping_add(1);
        Poses { data: self.id.0, stamp: self.stamp }
    }

    /// The token of the current poses, for the functions that computed them.
    #[inline(always)]
    pub(crate) fn current_poses(&self) -> Poses {
        Poses { data: self.id.0, stamp: self.stamp }
    }

    /// `Ok` when `poses` are the current poses of this `Data`.
    #[inline]
    pub(crate) fn check_poses(&self, poses: Poses, what: &'static str) -> Result<()> {
        if poses.data == self.id.0 && poses.stamp == self.stamp {
            Ok(())
        } else {
            Err(Error::StalePoses { what })
        }
    }

    /// `x_up[i]`: from the parent's coordinates to body `i`'s (after any pass that computes the
    /// poses).
    #[inline]
    pub fn x_up(&self) -> &[Transform] {
        &self.x_up
    }

    /// `x_world[i]`: from world coordinates to body `i`'s; its `r` is the body origin in the
    /// world and its angle the body's orientation.
    #[inline]
    pub fn x_world(&self) -> &[Transform] {
        &self.x_world
    }

    /// Body velocities in body coordinates (after the forward kinematics with velocities, an
    /// RNEA or an ABA).
    #[inline]
    pub fn v(&self) -> &[Motion] {
        &self.v
    }

    /// Body accelerations in body coordinates (after [`crate::forward_kinematics_acc`]:
    /// without gravity; after an RNEA: with gravity as a base acceleration).
    #[inline]
    pub fn a(&self) -> &[Motion] {
        &self.a
    }

    /// Body forces in body coordinates (after an RNEA): the force from the parent across each
    /// joint.
    #[inline]
    pub fn f(&self) -> &[Force] {
        &self.f
    }

    /// Composite rigid-body inertias in world coordinates (after [`crate::crba`]).
    #[inline]
    pub fn i_c_world(&self) -> &[Inertia] {
        &self.i_c_world
    }

    /// The joint-space inertia matrix H (after [`crate::crba`]).
    #[inline]
    pub fn h(&self) -> &DMatrix<Real> {
        &self.h
    }

    /// The tree-sparse factor of H (after [`crate::forward_dynamics_crba`]): D on the
    /// diagonal, L transposed above it (RBDA 6.5).
    #[inline]
    pub fn l(&self) -> &DMatrix<Real> {
        &self.l
    }

    /// Generalized forces (after an RNEA).
    #[inline]
    pub fn tau(&self) -> &DVector<Real> {
        &self.tau
    }

    /// Bias forces `C(q, qd, f_ext)` (after [`crate::bias_forces`]).
    #[inline]
    pub fn c(&self) -> &DVector<Real> {
        &self.c
    }

    /// Gravity torques (after [`crate::gravity_torques`]).
    #[inline]
    pub fn g(&self) -> &DVector<Real> {
        &self.g
    }

    /// Joint accelerations (after a forward dynamics).
    #[inline]
    pub fn qdd(&self) -> &DVector<Real> {
        &self.qdd
    }

    /// The last frame Jacobian (3 x nv, rows omega, vx, vy in world coordinates).
    #[inline]
    pub fn jacobian(&self) -> &DMatrix<Real> {
        &self.jacobian
    }

    /// Centre of mass in world coordinates (after [`crate::center_of_mass`]).
    #[inline]
    pub fn com(&self) -> [Real; 2] {
        self.com
    }

    /// Centre-of-mass velocity in world coordinates (after [`crate::center_of_mass_velocity`]).
    #[inline]
    pub fn com_vel(&self) -> [Real; 2] {
        self.com_vel
    }

    /// Total mass (after [`crate::center_of_mass`]).
    #[inline]
    pub fn mass(&self) -> Real {
        self.mass
    }
}
