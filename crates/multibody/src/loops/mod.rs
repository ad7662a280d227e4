//! Kinematic loops by constraint projection (RBDA chapter 8, planar).
//!
//! A looped mechanism is a spanning tree (the [`Model`]) plus loop joints that close it
//! ([`Model::loop_joints`], [`crate::ModelBuilder::add_loop_joint`]) and coupling constraints
//! `q_j = a q_i + b` ([`Model::couplings`], [`crate::ModelBuilder::add_coupling`]). Together
//! they give `m` constraint rows `phi(q) = 0`: 2 per revolute or prismatic loop joint, 3 per
//! weld, 1 per coupling. Differentiating,
//!
//! ```text
//! K(q) qd = 0,        K(q) qdd = k(q, qd) = -Kdot qd
//! ```
//!
//! With independent coordinates `y` (a subset of q; the user's choice or the engine's, from a
//! column-pivoted QR of K) and the dependent rest `z`, `K = [K_y K_z]` with `K_z` square and
//! invertible away from singular configurations, so
//!
//! ```text
//! qd  = G yd,            G = P [I; -K_z^-1 K_y]
//! qdd = G ydd + g,       g = P [0;  K_z^-1 k]
//! (G^T H G) ydd = G^T (tau - C - H g)
//! ```
//!
//! and the constraint forces `lambda` follow from `H qdd + C = tau + K^T lambda`.
//!
//! Modules:
//! - [`joints`]: the geometry of one loop joint (its frames in the world, its residual rows);
//! - [`constraints`]: `phi`, `K`, `k` and the loop joints' motion rows (for motors);
//! - [`projection`](mod@projection): independent coordinates, `G`, `g`, redundancy and singularity detection;
//! - [`assembly`]: position (Newton / Gauss-Newton) and velocity assembly;
//! - [`dynamics`]: forward dynamics by projection and by KKT, constraint forces, inverse
//!   dynamics with an actuation map;
//! - [`derivatives`](mod@derivatives): the partial derivatives of the projected forward dynamics and of
//!   the constraint forces with respect to y, yd and tau;
//! - [`simulate`]: stepping with Baumgarte stabilisation and projection.
//!
//! Every buffer lives in [`LoopData`], allocated once per model; evaluating the constraints,
//! projecting and the forward dynamics allocate nothing after that.

pub(crate) mod dense;

pub mod assembly;
pub mod constraints;
pub mod derivatives;
pub mod dynamics;
pub mod joints;
pub mod mechanisms;
pub mod projection;
pub mod simulate;

pub use assembly::{AssemblyOptions, assemble, assemble_velocities, project_positions, project_velocities};
pub use constraints::{constraint_residual, evaluate_constraints};
pub use derivatives::{LoopDerivatives, forward_dynamics_derivatives};
pub use dynamics::{
    Actuation, InverseDynamicsResult, LoopDynamics, forward_dynamics, forward_dynamics_kkt, inverse_dynamics,
    solve_looped_dynamics,
};
pub use projection::{projection, update_partition};
pub use simulate::{Baumgarte, LoopSimOptions, LoopSimulator, simulate_looped};

use crate::data::Data;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::spatial::{Force, Motion, Real, Transform};
use faer::dyn_stack::MemBuffer;
use nalgebra::{DMatrix, DVector};

/// How the independent coordinates `y` are chosen.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Independent {
    /// The engine chooses them from a column-pivoted QR of K (faer) and chooses again when the
    /// dependent block becomes ill-conditioned (near a singular configuration of the current
    /// choice).
    #[default]
    Auto,
    /// The user's choice: these q indices (as many as the mechanism has degrees of freedom).
    Joints(Vec<usize>),
}

impl Independent {
    /// Independent coordinates from joint names.
    pub fn named(model: &Model, names: &[&str]) -> Result<Self> {
        let mut v = Vec::with_capacity(names.len());
        for n in names {
            v.push(model.joint_index(n)?);
        }
        Ok(Independent::Joints(v))
    }
}

/// Tolerances and policies of the projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopSettings {
    /// Relative tolerance on the diagonal of the pivoted QR below which K loses rank.
    pub rank_tol: Real,
    /// With [`Independent::Auto`]: the relative pivot of `K_z` below which the engine chooses
    /// new independent coordinates.
    pub repartition_tol: Real,
    /// The relative pivot of `K_z` below which the configuration is singular for the user's
    /// independent coordinates.
    pub singular_tol: Real,
    /// Drop dependent (redundant) constraint rows instead of returning
    /// [`Error::RedundantConstraints`] (the projection then uses an independent subset).
    pub allow_redundant: bool,
}

impl Default for LoopSettings {
    fn default() -> Self {
        LoopSettings { rank_tol: 1e-9, repartition_tol: 1e-3, singular_tol: 1e-9, allow_redundant: false }
    }
}

/// Every buffer of the loop algorithms for one model, allocated once by [`LoopData::new`].
#[derive(Debug)]
#[allow(dead_code)]
pub struct LoopData {
    /// The tree's dynamics buffers (H, C, poses, velocities, ...).
    pub tree: Data,
    /// The independent-coordinate policy.
    pub independent: Independent,
    /// Tolerances and policies.
    pub settings: LoopSettings,
    /// Number of constraint rows `m`.
    pub rows: usize,
    /// `phi(q)`, the position residual (length m).
    pub residual: DVector<Real>,
    /// `K(q)` (m x nv), the constraint Jacobian `d phi / d q`.
    pub k_mat: DMatrix<Real>,
    /// `k(q, qd)` (length m), with `K qdd = k`.
    pub k_vec: DVector<Real>,
    /// The constraint each row belongs to: loop joint index, or `loop_joints.len() + c` for
    /// coupling c.
    pub row_owner: Vec<usize>,
    /// First row of each loop joint (then of each coupling).
    pub row_start: Vec<usize>,
    /// Motion rows of the loop joints (one per loop joint, nv long): the relative joint rate
    /// is `act_rows.row(l) * qd`, and a motor effort `u_l` gives the generalized force
    /// `act_rows.row(l)^T u_l`. Zero for welds.
    pub act_rows: DMatrix<Real>,
    /// World pose (`frame_x_world`) of each loop joint's frame on body A.
    pub frame_a_world: Vec<Transform>,
    /// World pose of each loop joint's frame on body B.
    pub frame_b_world: Vec<Transform>,
    /// The independent coordinates (q indices, sorted).
    pub y_idx: Vec<usize>,
    /// The dependent coordinates (q indices, sorted).
    pub z_idx: Vec<usize>,
    /// The constraint rows the projection uses (all rows unless redundant rows were dropped).
    pub rows_used: Vec<usize>,
    /// Numerical rank of K at the last partition.
    pub rank: usize,
    /// Whether `y_idx`, `z_idx`, `rows_used` are set.
    pub partition_valid: bool,
    /// How many times the partition was chosen (a diagnostic: with [`Independent::Auto`] it
    /// grows when the mechanism moves near a singular configuration of the current choice).
    pub partitions: usize,
    /// `G` (nv x dof): `qd = G yd`.
    pub g_mat: DMatrix<Real>,
    /// `g` (length nv): `qdd = G ydd + g`.
    pub g_vec: DVector<Real>,
    /// Lagrange multipliers of the last dynamics call (length m): `H qdd + C = tau + K^T lambda`.
    pub lambda: DVector<Real>,
    /// Constraint force of each loop joint on body B (the reaction acts on A), world axes,
    /// about the joint's origin on B; see [`dynamics`].
    pub loop_forces: Vec<Force>,
    /// Generalized force of each coupling on its driven joint (`lambda` of its row).
    pub coupling_forces: Vec<Real>,
    /// `qdd` of the last dynamics call.
    pub qdd: DVector<Real>,
    /// `ydd` of the last projected dynamics call.
    pub ydd: DVector<Real>,
    // ---- work buffers ----
    pub(crate) s_world: Vec<Motion>,
    pub(crate) kz_lu: DMatrix<Real>,
    pub(crate) perm: Vec<usize>,
    pub(crate) tmp_m: Vec<Real>,
    pub(crate) tmp_m2: Vec<Real>,
    pub(crate) tmp_n: Vec<Real>,
    pub(crate) tmp_n2: Vec<Real>,
    pub(crate) tau_eff: Vec<Real>,
    pub(crate) hg: DMatrix<Real>,
    pub(crate) m_y: DMatrix<Real>,
    pub(crate) kkt_y: DMatrix<Real>,
    pub(crate) kkt_a: DMatrix<Real>,
    pub(crate) q_save: Vec<Real>,
    pub(crate) jtj: DMatrix<Real>,
    pub(crate) qr_a: Vec<Real>,
    pub(crate) qr_h: Vec<Real>,
    pub(crate) col_perm: Vec<usize>,
    pub(crate) col_perm_inv: Vec<usize>,
    pub(crate) mem: Scratch,
}

/// faer's work memory for the pivoted QR (allocated once).
pub(crate) struct Scratch(pub(crate) MemBuffer);

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Scratch")
    }
}

/// Cloning gives fresh buffers with the same independent-coordinate policy and settings (the
/// partition is chosen again on first use).
impl Clone for LoopData {
    fn clone(&self) -> Self {
        let mut d =
            LoopData::with_tree(self.tree.clone(), self.rows, self.act_rows.nrows(), self.couplings_len());
        d.independent = self.independent.clone();
        d.settings = self.settings;
        d
    }
}

impl LoopData {
    /// Allocates every buffer for `model`, with [`Independent::Auto`].
    pub fn new(model: &Model) -> Self {
        Self::with_tree(
            Data::new(model),
            model.constraint_rows(),
            model.loop_joints.len(),
            model.couplings.len(),
        )
    }

    /// Allocates every buffer for `model`, with the user's independent coordinates.
    pub fn with_independent(model: &Model, independent: Independent) -> Result<Self> {
        if let Independent::Joints(ref v) = independent {
            for &j in v {
                if j >= model.nv() {
                    return Err(Error::IndexOutOfRange {
                        what: "independent coordinate",
                        index: j,
                        len: model.nv(),
                    });
                }
            }
        }
        let mut d = Self::new(model);
        d.independent = independent;
        Ok(d)
    }

    fn couplings_len(&self) -> usize {
        self.coupling_forces.len()
    }

    fn with_tree(tree: Data, m: usize, nl: usize, nc: usize) -> Self {
        let n = tree.qdd.len();
        let qr_rows = n.max(m);
        let qr_req = faer::linalg::qr::col_pivoting::factor::qr_in_place_scratch::<usize, Real>(
            qr_rows,
            qr_rows,
            1,
            faer::Par::Seq,
            Default::default(),
        );
        let dof = n.saturating_sub(m);
        LoopData {
            independent: Independent::Auto,
            settings: LoopSettings::default(),
            rows: m,
            residual: DVector::zeros(m),
            k_mat: DMatrix::zeros(m, n),
            k_vec: DVector::zeros(m),
            row_owner: vec![0; m],
            row_start: vec![0; nl + nc],
            act_rows: DMatrix::zeros(nl, n),
            frame_a_world: vec![Transform::IDENTITY; nl],
            frame_b_world: vec![Transform::IDENTITY; nl],
            y_idx: Vec::with_capacity(n),
            z_idx: Vec::with_capacity(n),
            rows_used: Vec::with_capacity(m),
            rank: 0,
            partition_valid: false,
            partitions: 0,
            g_mat: DMatrix::zeros(n, dof),
            g_vec: DVector::zeros(n),
            lambda: DVector::zeros(m),
            loop_forces: vec![Force::ZERO; nl],
            coupling_forces: vec![0.0; nc],
            qdd: DVector::zeros(n),
            ydd: DVector::zeros(dof),
            s_world: vec![Motion::ZERO; n + 1],
            kz_lu: DMatrix::zeros(m, m),
            perm: vec![0; m.max(n)],
            tmp_m: vec![0.0; m.max(n)],
            tmp_m2: vec![0.0; m.max(n)],
            tmp_n: vec![0.0; n.max(m)],
            tmp_n2: vec![0.0; n.max(m)],
            tau_eff: vec![0.0; n],
            hg: DMatrix::zeros(n, dof),
            m_y: DMatrix::zeros(dof, dof),
            kkt_y: DMatrix::zeros(n, m),
            kkt_a: DMatrix::zeros(m, m),
            q_save: vec![0.0; n],
            jtj: DMatrix::zeros(m.max(1), m.max(1)),
            qr_a: vec![0.0; qr_rows * qr_rows],
            qr_h: vec![0.0; qr_rows],
            col_perm: vec![0; qr_rows],
            col_perm_inv: vec![0; qr_rows],
            mem: Scratch(MemBuffer::new(qr_req)),
            tree,
        }
    }

    /// Degrees of freedom of the mechanism at the current partition (`nv - rank`).
    pub fn dof(&self) -> usize {
        self.g_mat.ncols()
    }

    /// The name of the constraint that owns row `row`: the loop joint's name, or
    /// `coupling <joint>` for a coupling.
    pub fn row_name(&self, model: &Model, row: usize) -> String {
        constraint_name(model, self.row_owner[row])
    }
}

/// The name of constraint `c` (a loop joint index, or `loop_joints.len() + coupling index`).
pub(crate) fn constraint_name(model: &Model, c: usize) -> String {
    let nl = model.loop_joints.len();
    if c < nl {
        model.loop_joints[c].name.clone()
    } else {
        format!("coupling {}", model.joint_names[model.couplings[c - nl].joint + 1])
    }
}

/// The code blocks of `docs/linkages.md` run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../../docs/linkages.md")]
pub struct LinkagesGuide;
