//! The plant gains at a state (q, qd): the paper's new model of balancing.
//!
//! Source: the paper, eqs. 2, 5, 8-12, 16-25 (double pendulum) and 34-40 (general robot), with
//! `H` the inertia matrix of the augmented model (joint 0 the fictitious prismatic x joint,
//! joint 1 the support) in the coordinates `[q0, q1, y2, y3]`, `[qd_a] = G [yd2; yd3]`:
//!
//! 1. poses and velocities of the augmented model; rows 0 and 1 of H from the composite
//!    inertias in world coordinates ([`planar_multibody::crba_rows`]: `H_0j = s_0 . I^c_j s_j`,
//!    `H_1j = s_1 . I^c_j s_j`), then mapped to y: `[H02 H03] = [H0a] G`, `[H12 H13] = [H1a] G`;
//! 2. `m`, centre of mass `c` relative to the support point; `L = H1 . qd` (eq. 35, the
//!    appendix's `p_1 = s_1^T h`), `p0 = H0 . qd = m c_x dot` (eq. 36), `L dot = -m g c_x`
//!    (eq. 2), `L ddot = -g p0` (eq. 8);
//! 3. `D = H12 H01 - H11 H02` (eq. 12), `E = H13 H01 - H11 H03` (eq. 40), `Y1 = H01 / D`,
//!    `Y2 = H11 / (g D)` (eq. 11), `Y3 = E / D` (eq. 39);
//! 4. `Tc^2 = -H11 / (g H01) = I / (m g c_y)` (eqs. 16, 18), `Gv = -D / (m H11)` (eq. 23) and the
//!    same for each actuated joint alone;
//! 5. for the controller's second inverse dynamics by linearity: `H e` for y2's accelerations
//!    alone, `e = [0, 0, M e_1]`, from the composites (`H_jk = S_k . F_j` for k an ancestor of
//!    j, `S_j . F_k` for k in j's subtree), and the force across joint 0 it adds (its first
//!    inverse dynamics comes from the composites and the rates of step 6, kept per body);
//! 6. `dY1/dt` along the motion: with `d/dt (I_k)_world = {0, m_k c_k dot, 2 m_k c_k . c_k dot}`
//!    summed over subtrees and `s_j dot = v_j x s_j`, `H_ij dot = s_i . (I^c_j dot s_j +
//!    I^c_j s_j dot)` (`s_0`, `s_1` are fixed), then the quotient rule on `Y1 = H01 / D`.
//!
//! The gains are a function of the system and the state, [`plant_gains`]`(&system, &mut
//! workspace, q, qd)`, which writes into a [`Workspace`] (the buffers of one evaluation: the
//! augmented model's `Data`, the rows, their derivatives, the loop projection at the state) and
//! returns a borrow of the result, as the multibody algorithms do with `(&Model, &mut Data)`.
//! A tree whose augmented model is a short chain takes steps 1-6 on fixed-size arrays
//! (the `chain` module), and so does the controller's inverse dynamics.
//!
//! Cost: O(n) for the model quantities (no full H is formed), plus O(n_a^2) for the mapping.
//! Nothing is allocated after [`Workspace::new`] (for loops, the projection's own buffers are
//! in the workspace too).

use crate::error::{Error, Result};
use crate::system::BalanceSystem;
pub use crate::system::Tolerances;
use nalgebra::DMatrix;
use planar_multibody::check::vector as check_vec;
use planar_multibody::loops::{LoopData, projection};
use planar_multibody::{
    Data, Force, Inertia, Motion, Poses, Real, composites_at_poses, forward_kinematics,
    forward_kinematics_vel,
};

mod chain;

/// The natural time constant of toppling, `Tc^2 = I / (m g c_y)` (eq. 16).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeConstant {
    /// `c_y > 0`: an unstable (balancing) equilibrium with real `Tc` (s).
    Real(Real),
    /// `c_y < 0`: the centre of mass is below the support, the equilibrium is stable and `Tc`
    /// is imaginary, `Tc = i T`; the value is `T = sqrt(I / (m g |c_y|))` (s), the inverse of the
    /// pendulum's natural frequency.
    Imaginary(Real),
    /// `c_y` is (near) zero: the boundary between stable and unstable, `Tc` is unbounded.
    Unbounded,
}

impl TimeConstant {
    /// The real time constant, if the equilibrium is unstable.
    pub fn real(&self) -> Option<Real> {
        match *self {
            TimeConstant::Real(t) => Some(t),
            _ => None,
        }
    }
}

/// The plant model at one state (SI units; angles in rad). Row quantities have one entry per
/// y3 coordinate (n_a - 1), joint quantities one per actuated joint (n_a, model order).
#[derive(Clone, Debug, PartialEq)]
pub struct PlantGains {
    /// Total mass m.
    pub mass: Real,
    /// World position of the support point.
    pub support: [Real; 2],
    /// Centre of mass relative to the support point, `[c_x, c_y]`.
    pub com: [Real; 2],
    /// Velocity of the centre of mass.
    pub com_vel: [Real; 2],
    /// Angular momentum about the support point (eqs. 5, 35).
    pub l: Real,
    /// `L dot = -m g c_x` (eq. 2).
    pub l_dot: Real,
    /// `L ddot = -g p0` (eqs. 8, 36).
    pub l_ddot: Real,
    /// `p0 = m c_x dot` (eq. 8), the horizontal momentum.
    pub p0: Real,
    /// `H01 = -m c_y` (eq. 17).
    pub h01: Real,
    /// `H11 = I`, the rotational inertia about the support (eq. 17).
    pub h11: Real,
    /// `H02` (y2 column).
    pub h02: Real,
    /// `H12` (y2 column).
    pub h12: Real,
    /// Row `H03` (y3 columns).
    pub h03: Vec<Real>,
    /// Row `H13` (y3 columns).
    pub h13: Vec<Real>,
    /// `D = H12 H01 - H11 H02` (eq. 12).
    pub d: Real,
    /// Row `E = H13 H01 - H11 H03` (eq. 40).
    pub e: Vec<Real>,
    /// `Y1 = H01 / D` (eq. 11).
    pub y1: Real,
    /// `Y2 = H11 / (g D)` (eq. 11).
    pub y2: Real,
    /// Row `Y3 = E / D` (eq. 39).
    pub y3: Vec<Real>,
    /// The scalar disturbance signal `Y3 . y3 dot` (fig. 4).
    pub y3_y3dot: Real,
    /// Natural time constant of toppling (eqs. 16, 18, 19).
    pub tc: TimeConstant,
    /// Velocity gain of y2, `Gv = -D / (m H11)` (eq. 23), in m per rad.
    pub gv: Real,
    /// Velocity gain of each actuated joint alone (eq. 23 with y2 = that joint).
    pub gv_joints: Vec<Real>,
    /// `dY1/dt` along the motion (exact; for eq. 32).
    pub y1_dot: Real,
    /// `y = G^-1 q_a`: `[y2, y3...]`.
    pub y: Vec<Real>,
    /// `y dot = G^-1 qd_a`.
    pub yd: Vec<Real>,
    /// `|Gv|` is below the warning threshold ([`Tolerances::gv_warn`]).
    pub low_velocity_gain: bool,
    /// `|c_y|` is below the warning threshold ([`Tolerances::cy_warn`]): Y1 is small.
    pub low_y1: bool,
}

impl PlantGains {
    /// All zero, sized for `n_a` actuated joints.
    pub fn zeros(n_a: usize) -> Self {
        let r = vec![0.0; n_a.saturating_sub(1)];
        PlantGains {
            mass: 0.0,
            support: [0.0; 2],
            com: [0.0; 2],
            com_vel: [0.0; 2],
            l: 0.0,
            l_dot: 0.0,
            l_ddot: 0.0,
            p0: 0.0,
            h01: 0.0,
            h11: 0.0,
            h02: 0.0,
            h12: 0.0,
            h03: r.clone(),
            h13: r.clone(),
            d: 0.0,
            e: r.clone(),
            y1: 0.0,
            y2: 0.0,
            y3: r,
            y3_y3dot: 0.0,
            tc: TimeConstant::Unbounded,
            gv: 0.0,
            gv_joints: vec![0.0; n_a],
            y1_dot: 0.0,
            y: vec![0.0; n_a],
            yd: vec![0.0; n_a],
            low_velocity_gain: false,
            low_y1: false,
        }
    }

    /// The radius of gyration about the support, `sqrt(H11 / m)`: the length scale of the
    /// diagnostics.
    pub fn gyration_radius(&self) -> Real {
        (self.h11 / self.mass).sqrt()
    }

    /// The suggested range of the pole magnitude p (the paper: 1.2 to 1.5 times 1 / Tc), when
    /// Tc is real.
    pub fn suggested_p(&self) -> Option<(Real, Real)> {
        self.tc.real().map(|t| (1.2 / t, 1.5 / t))
    }
}

/// The buffers of the plant model's evaluation at a state for one [`BalanceSystem`], and its
/// last result: [`Workspace::new`] once, then [`plant_gains`] at every state.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// The augmented model's buffers.
    pub(crate) data: Data,
    /// The token of the poses of the last evaluation, which the controller's RNEAs reuse.
    pub(crate) poses: Option<Poses>,
    pub(crate) q_aug: Vec<Real>,
    pub(crate) qd_aug: Vec<Real>,
    /// The controller's augmented accelerations.
    pub(crate) qdd_aug: Vec<Real>,
    /// Rows 0 and 1 of the augmented H.
    pub(crate) rows: DMatrix<Real>,
    /// Per augmented body, whether it is in the subtree of body 1 (the carriage) and of body 2
    /// (the support): where rows 0 and 1 of H have entries.
    below: [Vec<bool>; 2],
    /// The augmented accelerations of y2 alone, `e = [0, 0, M e_1]`, seen per body: the sum of
    /// `S^w_k e_k` over the body's ancestors and itself, and of `F_k e_k` over its strict subtree.
    acc_y2: Vec<Motion>,
    f_sub_y2: Vec<Force>,
    /// `H e` (augmented q index; entries 0 and 1 unused), for the controller's second inverse
    /// dynamics by linearity.
    pub(crate) h_y2: Vec<Real>,
    /// `sum_k F_k e_k` and the support body's `F = I^c S^w` (world): how the force across joint
    /// 0 changes with y2's and the support's accelerations.
    pub(crate) f_y2: Force,
    pub(crate) f_support: Force,
    /// The controller's torques at the tree joints after the support (augmented index 2..).
    pub(crate) tau_tree: Vec<Real>,
    /// Per augmented body, world coordinates about the origin: the joint axis `S`, `F = I^c S`,
    /// the velocity `V`, and the rates `S dot = V x S`, `F dot = I^c dot S + I^c S dot`.
    s_w: Vec<Motion>,
    f_w: Vec<Force>,
    vel_w: Vec<Motion>,
    s_dot_w: Vec<Motion>,
    f_dot_w: Vec<Force>,
    /// The composite inertias `I^c` per augmented body (world coordinates about the origin).
    i_c_w: Vec<Inertia>,
    /// Scratch of [`Workspace::inverse_dynamics`]: accelerations and subtree sums per body.
    acc_id: Vec<Motion>,
    f_id: Vec<Force>,
    /// The augmented inverse dynamics of [`Workspace::inverse_dynamics`].
    pub(crate) tau_aug: Vec<Real>,
    /// Time derivatives of the rows 0 and 1 (by augmented q index).
    hdot0: Vec<Real>,
    hdot1: Vec<Real>,
    /// Subtree sums of the time derivative of the world-frame inertia (first moment, i_o).
    dh: Vec<[Real; 2]>,
    di: Vec<Real>,
    pub(crate) gains: PlantGains,
    /// Scratch: the independent actuated coordinates `z_a`, and generalized forces on them.
    za: Vec<Real>,
    pub(crate) uz: Vec<Real>,
    /// The loop projection at the state of a looped mechanism.
    pub(crate) loops: Option<Box<LoopWork>>,
}

/// The loop projection at one state (section 4).
#[derive(Clone, Debug)]
pub(crate) struct LoopWork {
    ld: LoopData,
    /// `P` ((n - 1) x n_a): `qd[1..] = P zd_a`, `G_loop` without its support row and column.
    pub(crate) p_mat: DMatrix<Real>,
    /// `M = P G`: `qd[1..] = M yd`, `qdd[1..] = M ydd + g_loop[1..]`.
    m_mat: DMatrix<Real>,
    /// `g_loop` (length n).
    g_loop: Vec<Real>,
    /// `(dP/dt) G e_1` (length n - 1).
    dm0: Vec<Real>,
    q_fd: Vec<Real>,
}

impl Workspace {
    /// The buffers for evaluations of `system`.
    pub fn new(system: &BalanceSystem) -> Self {
        let aug = system.augmented_model();
        let (n, na, nb) = (system.nv(), system.n_actuated(), aug.nb());
        let loops = system.loop_part().map(|lp| {
            Box::new(LoopWork {
                ld: lp.ld.clone(),
                p_mat: DMatrix::zeros(n - 1, na),
                m_mat: DMatrix::zeros(n - 1, na),
                g_loop: vec![0.0; n],
                dm0: vec![0.0; n - 1],
                q_fd: vec![0.0; n],
            })
        });
        Workspace {
            data: Data::new(aug),
            poses: None,
            q_aug: vec![0.0; n + 1],
            qd_aug: vec![0.0; n + 1],
            qdd_aug: vec![0.0; n + 1],
            rows: DMatrix::zeros(2, n + 1),
            below: [1, 2].map(|root| {
                let mut inside = vec![false; nb];
                for b in root..nb {
                    inside[b] = b == root || inside[aug.parents()[b]];
                }
                inside
            }),
            acc_y2: vec![Motion::ZERO; nb],
            f_sub_y2: vec![Force::ZERO; nb],
            h_y2: vec![0.0; n + 1],
            f_y2: Force::ZERO,
            f_support: Force::ZERO,
            tau_tree: vec![0.0; n.saturating_sub(1)],
            s_w: vec![Motion::ZERO; nb],
            f_w: vec![Force::ZERO; nb],
            vel_w: vec![Motion::ZERO; nb],
            s_dot_w: vec![Motion::ZERO; nb],
            f_dot_w: vec![Force::ZERO; nb],
            i_c_w: vec![Inertia::ZERO; nb],
            acc_id: vec![Motion::ZERO; nb],
            f_id: vec![Force::ZERO; nb],
            tau_aug: vec![0.0; n + 1],
            hdot0: vec![0.0; n + 1],
            hdot1: vec![0.0; n + 1],
            dh: vec![[0.0; 2]; nb],
            di: vec![0.0; nb],
            gains: PlantGains::zeros(na),
            za: vec![0.0; na],
            uz: vec![0.0; na],
            loops,
        }
    }

    /// The plant gains of the last [`plant_gains`] (zero before the first).
    pub fn gains(&self) -> &PlantGains {
        &self.gains
    }

    /// The augmented model's buffers after an evaluation: the poses, and the body velocities
    /// unless the short-chain kernel evaluated it (it forms them in world coordinates; the
    /// controller's inverse dynamics come from the evaluation and write nothing here).
    pub fn augmented_data(&self) -> &Data {
        &self.data
    }

    /// The augmented model's inverse dynamics at the state of the last [`plant_gains`] (which
    /// succeeded) and the accelerations `qdd_aug`, into `tau_aug`; returns the force across
    /// joint 0 (world axes, about the origin). From that evaluation's composites and their
    /// rates instead of an RNEA's passes: the force across the joint of body b is the rate of
    /// change of its subtree's momentum `I^c_b V_b + sum_(strict subtree) F_k qd_k` plus the
    /// subtree's weight,
    /// `f_b = I^c_b dot V_b + I^c_b (A_b - a_g) + sum_(strict subtree) (F_k dot qd_k + F_k qdd_k)`
    /// with `A_b = sum_(b and its ancestors) (S_k qdd_k + S_k dot qd_k)` the rate of `V_b`, and
    /// `tau_b = S_b . f_b + armature_b qdd_b`.
    pub(crate) fn inverse_dynamics(&mut self, system: &BalanceSystem) -> Force {
        match chain::inverse_dynamics(system, self) {
            Some(f1) => f1,
            None => self.inverse_dynamics_general(system),
        }
    }

    /// [`Workspace::inverse_dynamics`] by the general passes, whatever the topology.
    pub(crate) fn inverse_dynamics_general(&mut self, system: &BalanceSystem) -> Force {
        let aug = system.augmented_model();
        let nb = aug.nb();
        let (parents, armature) = (&aug.parents()[..nb], &aug.armature()[..nb]);
        let i_c = &self.i_c_w[..nb];
        let (qd, qdd, tau) = (&self.qd_aug[..nb - 1], &self.qdd_aug[..nb - 1], &mut self.tau_aug[..nb - 1]);
        let (s_w, f_w, vel_w) = (&self.s_w[..nb], &self.f_w[..nb], &self.vel_w[..nb]);
        let (s_dot_w, f_dot_w) = (&self.s_dot_w[..nb], &self.f_dot_w[..nb]);
        let (dh, di) = (&self.dh[..nb], &self.di[..nb]);
        let (acc, f_sub) = (&mut self.acc_id[..nb], &mut self.f_id[..nb]);
        let g = aug.gravity();
        acc[0] = Motion::new(0.0, -g[0], -g[1]);
        f_sub[0] = Force::ZERO;
        for b in 1..nb {
            acc[b] = acc[parents[b]] + s_w[b] * qdd[b - 1] + s_dot_w[b] * qd[b - 1];
            f_sub[b] = Force::ZERO;
        }
        let mut f1 = Force::ZERO;
        for b in (1..nb).rev() {
            let below = f_sub[b];
            let ic_dot = Inertia { m: 0.0, h: dh[b], i_o: di[b] };
            let f = ic_dot.mul_motion(&vel_w[b]) + i_c[b].mul_motion(&acc[b]) + below;
            tau[b - 1] = s_w[b].dot(&f) + armature[b] * qdd[b - 1];
            f_sub[parents[b]] += below + f_dot_w[b] * qd[b - 1] + f_w[b] * qdd[b - 1];
            if b == 1 {
                f1 = f;
            }
        }
        f1
    }

    /// `qdd_aug[2..] = M ydd + g_loop[1..]`: the accelerations of the non-support joints from
    /// `ydd` (`M = G` for a tree).
    pub(crate) fn rest_acc_from_y(&mut self, system: &BalanceSystem, ydd: &[Real]) {
        let out = &mut self.qdd_aug[2..];
        let (m, g_loop) = match &self.loops {
            None if system.mapping().is_identity() => {
                out.copy_from_slice(ydd);
                return;
            }
            None => (system.mapping().g(), None),
            Some(lw) => (&lw.m_mat, Some(&lw.g_loop)),
        };
        for i in 0..m.nrows() {
            let mut s = g_loop.map_or(0.0, |g| g[i + 1]);
            for k in 0..m.ncols() {
                s += m[(i, k)] * ydd[k];
            }
            out[i] = s;
        }
    }
}

/// Evaluates the plant model of `system` at the user state `(q, qd)` (support joint first) in
/// `ws` and returns the gains. Errors on bad input, on a workspace made for another system, and
/// when D is near zero ([`Error::NoVelocityGain`]); then the fields that do not depend on D are
/// still filled, and Y1, Y2, Y3, dY1/dt are left at zero.
pub fn plant_gains<'w>(
    system: &BalanceSystem,
    ws: &'w mut Workspace,
    q: &[Real],
    qd: &[Real],
) -> Result<&'w PlantGains> {
    evaluate(system, ws, q, qd, true)
}

/// [`plant_gains`], by the short-chain kernel ([`chain`]) where it applies if `kernel`, else
/// by the general steps whatever the topology (the tests compare the two).
#[inline(always)]
pub(crate) fn evaluate<'w>(
    system: &BalanceSystem,
    ws: &'w mut Workspace,
    q: &[Real],
    qd: &[Real],
    kernel: bool,
) -> Result<&'w PlantGains> {
    let n = system.nv();
    let na = system.n_actuated();
    if ws.q_aug.len() != n + 1 || ws.gains.y.len() != na || ws.loops.is_some() != system.has_loops() {
        return Err(planar_multibody::Error::SizeMismatch {
            what: "balance workspace (made for another system)",
            expected: n + 1,
            got: ws.q_aug.len(),
        }
        .into());
    }
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    ws.poses = None;
    if let Some(lw) = &mut ws.loops {
        project_loops(system, lw, q, qd)?;
    }
    let sign = system.support_sign();
    ws.q_aug[0] = 0.0;
    ws.qd_aug[0] = 0.0;
    ws.q_aug[1..].copy_from_slice(q);
    ws.qd_aug[1..].copy_from_slice(qd);
    ws.q_aug[1] *= sign;
    ws.qd_aug[1] *= sign;
    let aug = system.augmented_model();
    // the short-chain kernel forms the velocities itself, from the poses
    if kernel && chain::takes(system) {
        ws.poses = Some(forward_kinematics(aug, &mut ws.data, &ws.q_aug)?);
        if let Some(r) = chain::plant_gains(system, ws, q, qd) {
            return r.map(|()| &ws.gains);
        }
    }
    // the poses and velocities of forward_kinematics_vel serve the composites, the rates of
    // step 6 and through them the controller's inverse dynamics
    let poses = forward_kinematics_vel(aug, &mut ws.data, &ws.q_aug, &ws.qd_aug)?;
    ws.poses = Some(poses);
    let Workspace {
        data,
        rows,
        qd_aug,
        hdot0,
        hdot1,
        dh,
        di,
        gains: gk,
        za,
        uz,
        loops,
        acc_y2,
        f_sub_y2,
        h_y2,
        f_y2,
        f_support,
        below,
        s_w,
        f_w,
        vel_w,
        s_dot_w,
        f_dot_w,
        i_c_w,
        ..
    } = ws;
    // rows 0 and 1 from the composites of the inward pass (H_bc = S_b . F_c for c in the
    // subtree of b, plus the armature on the diagonal; H_10 = S_1 . F_2): two dot products per
    // entry instead of the general row extraction's ancestor walks and subtree flags
    let composites = composites_at_poses(aug, data, poses)?;
    let data = composites.data();
    {
        let (s_carriage, s_support) = (composites.axis_world(1), composites.axis_world(2));
        let armature = aug.armature();
        let nb = aug.nb();
        // column-major: the column of body c holds H_0(c-1) and H_1(c-1)
        let columns = rows.as_mut_slice().chunks_exact_mut(2);
        let inside = below[0][1..nb].iter().zip(&below[1][1..nb]);
        for (c, (col, (&in_0, &in_1))) in columns.zip(inside).enumerate() {
            let f = composites.force_world(c + 1);
            s_w[c + 1] = composites.axis_world(c + 1);
            f_w[c + 1] = f;
            col[0] = if in_0 { s_carriage.dot(&f) } else { 0.0 };
            col[1] = if in_1 { s_support.dot(&f) } else { 0.0 };
        }
        rows[(0, 0)] += armature[1];
        rows[(1, 1)] += armature[2];
        rows[(1, 0)] = rows[(0, 1)];
    }
    let rows = &*rows;
    let loops = loops.as_deref();
    let g = system.gravity();
    let tol = system.tolerances();
    let mapping = system.mapping();
    let n1 = n - 1;

    // 2. mass, centre of mass, momenta
    let whole = composites.composite_world(2);
    let m = whole.m;
    let support = data.x_world()[2].r;
    gk.mass = m;
    gk.support = support;
    gk.com = [whole.h[0] / m - support[0], whole.h[1] / m - support[1]];
    let (mut l, mut p0, mut py) = (0.0, 0.0, 0.0);
    // column-major: the column of q index j holds H_0j and H_1j
    let columns = rows.as_slice().chunks_exact(2);
    for (j, (h, &qdj)) in columns.zip(&qd_aug[..=n]).enumerate() {
        l += h[1] * qdj;
        p0 += h[0] * qdj;
        // the vertical momentum: s = [0, 0, 1] against I^c_j s_j
        if j >= 1 {
            py += f_w[j + 1].fy * qdj;
        }
    }
    gk.com_vel = [p0 / m, py / m];
    gk.l = l;
    gk.p0 = p0;
    gk.l_dot = -m * g * gk.com[0];
    gk.l_ddot = -g * p0;

    // 1. rows in y coordinates: [H02 H03] = [H0a] M with M = P G (M = G for a tree)
    let mm = match loops {
        None => mapping.g(),
        Some(lw) => &lw.m_mat,
    };
    gk.h01 = rows[(0, 1)];
    gk.h11 = rows[(1, 1)];
    // a tree with G = I: M = I, the products are the rows themselves (O(n) in all)
    let fast = loops.is_none() && mapping.is_identity();
    // on the column-major storages: H_r(i+2) at 2 (i + 2) + r, M_ik at k rows(M) + i
    let (h_rows, m_cols, m_rows) = (rows.as_slice(), mm.as_slice(), mm.nrows());
    let col = |r: usize, k: usize| -> Real {
        if fast {
            h_rows[2 * (k + 2) + r]
        } else {
            (0..n1).map(|i| h_rows[2 * (i + 2) + r] * m_cols[k * m_rows + i]).sum()
        }
    };
    gk.h02 = col(0, 0);
    gk.h12 = col(1, 0);
    for k in 1..na {
        gk.h03[k - 1] = col(0, k);
        gk.h13[k - 1] = col(1, k);
    }
    *f_y2 = response_to_y2(aug, s_w, f_w, mm, acc_y2, f_sub_y2, h_y2);
    *f_support = f_w[2];
    match system.loop_part() {
        None => {
            mapping.y_from_qa(&q[1..], &mut gk.y);
            mapping.y_from_qa(&qd[1..], &mut gk.yd);
        }
        Some(lp) => {
            for (k, &i) in lp.za_idx.iter().enumerate() {
                za[k] = q[i];
                uz[k] = qd[i];
            }
            mapping.y_from_qa(za, &mut gk.y);
            mapping.y_from_qa(uz, &mut gk.yd);
        }
    }

    // 3-4. D, E, velocity gains, Tc
    let per_joint = |a: usize| -> (Real, Real) {
        match loops {
            // P = I
            None => (rows[(0, a + 2)], rows[(1, a + 2)]),
            Some(lw) => {
                let (mut h0a, mut h1a) = (0.0, 0.0);
                for i in 0..n1 {
                    h0a += rows[(0, i + 2)] * lw.p_mat[(i, a)];
                    h1a += rows[(1, i + 2)] * lw.p_mat[(i, a)];
                }
                (h0a, h1a)
            }
        }
    };
    balance_gains(gk, na, g, tol, per_joint)?;
    let (h01, h11, d) = (gk.h01, gk.h11, gk.d);

    // 6. dY1/dt: derivatives of the world-frame inertias, summed over subtrees
    // the buffers cut to the bodies once: no bounds check per entry in the loops below
    let nb = aug.nb();
    let (inertias, parents) = (&aug.inertias()[..nb], &aug.parents()[..nb]);
    let (x_world, v_body, i_c) = (&data.x_world()[..nb], &data.v()[..nb], &data.i_c_world()[..nb]);
    let (dh, di, s_w) = (&mut dh[..nb], &mut di[..nb], &s_w[..nb]);
    let (vel_w, s_dot_w, f_dot_w) = (&mut vel_w[..nb], &mut s_dot_w[..nb], &mut f_dot_w[..nb]);
    let (hdot0, hdot1, i_c_w) = (&mut hdot0[..nb - 1], &mut hdot1[..nb - 1], &mut i_c_w[..nb]);
    for k in 1..nb {
        let inertia = &inertias[k];
        if inertia.m > 0.0 {
            let c_local = inertia.com();
            let x = &x_world[k];
            let c_w = x.inv_apply_point(c_local);
            // the centre of mass's world velocity (`body_point_velocity`)
            let v = v_body[k];
            let cd_w = x.inv_rotate([v.vx - v.w * c_local[1], v.vy + v.w * c_local[0]]);
            dh[k] = [inertia.m * cd_w[0], inertia.m * cd_w[1]];
            di[k] = 2.0 * inertia.m * (c_w[0] * cd_w[0] + c_w[1] * cd_w[1]);
        } else {
            dh[k] = [0.0; 2];
            di[k] = 0.0;
        }
    }
    for k in (2..nb).rev() {
        let p = parents[k];
        let (dhk, dik) = (dh[k], di[k]);
        dh[p][0] += dhk[0];
        dh[p][1] += dhk[1];
        di[p] += dik;
    }
    let s0 = s_w[1];
    let s1 = s_w[2];
    for b in 1..nb {
        let s = s_w[b];
        let v_w = x_world[b].inv_apply_motion(&v_body[b]);
        let s_dot = v_w.cross_motion(&s);
        let ic_w = i_c[b];
        i_c_w[b] = ic_w;
        let ic_dot = Inertia { m: 0.0, h: dh[b], i_o: di[b] };
        let f_dot = ic_dot.mul_motion(&s) + ic_w.mul_motion(&s_dot);
        vel_w[b] = v_w;
        s_dot_w[b] = s_dot;
        f_dot_w[b] = f_dot;
        hdot0[b - 1] = s0.dot(&f_dot);
        hdot1[b - 1] = s1.dot(&f_dot);
    }
    let h01_dot = hdot0[1];
    let h11_dot = hdot1[1];
    let mut h02_dot = 0.0;
    let mut h12_dot = 0.0;
    if fast {
        h02_dot = hdot0[2];
        h12_dot = hdot1[2];
    } else {
        for i in 0..n1 {
            h02_dot += hdot0[i + 2] * mm[(i, 0)];
            h12_dot += hdot1[i + 2] * mm[(i, 0)];
        }
    }
    if let Some(lw) = loops {
        // the loop projection changes along the motion too: H0 (dP/dt) G e_1
        for i in 0..n1 {
            h02_dot += rows[(0, i + 2)] * lw.dm0[i];
            h12_dot += rows[(1, i + 2)] * lw.dm0[i];
        }
    }
    let d_dot = h12_dot * h01 + gk.h12 * h01_dot - h11_dot * gk.h02 - h11 * h02_dot;
    gk.y1_dot = (h01_dot * d - h01 * d_dot) / (d * d);
    Ok(gk)
}

/// Steps 3 and 4 of the module's listing from the rows in y coordinates (`h01`, `h11`, `h02`,
/// `h12`, `h03`, `h13`), the mass, the centre of mass and `yd` in `gk`; `per_joint(a)` gives
/// `(H0a, H1a)` of actuated joint `a`. Errors when D is near zero, with Y1, Y2, Y3 and dY1/dt
/// left at zero.
#[inline(always)]
fn balance_gains(
    gk: &mut PlantGains,
    na: usize,
    g: Real,
    tol: &Tolerances,
    per_joint: impl Fn(usize) -> (Real, Real),
) -> Result<()> {
    let (h01, h11, m) = (gk.h01, gk.h11, gk.mass);
    gk.d = gk.h12 * h01 - h11 * gk.h02;
    for k in 0..na.saturating_sub(1) {
        gk.e[k] = gk.h13[k] * h01 - h11 * gk.h03[k];
    }
    for a in 0..na {
        let (h0a, h1a) = per_joint(a);
        let da = h1a * h01 - h11 * h0a;
        gk.gv_joints[a] = -da / (m * h11);
    }
    gk.gv = -gk.d / (m * h11);
    let ell = (h11 / m).sqrt();
    let cy = gk.com[1];
    gk.tc = if cy.abs() <= tol.cy_error * ell {
        TimeConstant::Unbounded
    } else if cy > 0.0 {
        TimeConstant::Real((-h11 / (g * h01)).sqrt())
    } else {
        TimeConstant::Imaginary((h11 / (g * h01)).sqrt())
    };
    gk.low_y1 = cy.abs() < tol.cy_warn * ell;
    gk.low_velocity_gain = gk.gv.abs() < tol.gv_warn * ell;
    if gk.gv.abs() <= tol.gv_error * ell || !gk.gv.is_finite() {
        gk.y1 = 0.0;
        gk.y2 = 0.0;
        gk.y3.fill(0.0);
        gk.y3_y3dot = 0.0;
        gk.y1_dot = 0.0;
        return Err(Error::NoVelocityGain { d: gk.d, gv: gk.gv });
    }
    let d = gk.d;
    gk.y1 = h01 / d;
    gk.y2 = h11 / (g * d);
    let mut s = 0.0;
    for k in 0..na - 1 {
        gk.y3[k] = gk.e[k] / d;
        s += gk.y3[k] * gk.yd[k + 1];
    }
    gk.y3_y3dot = s;
    Ok(())
}

/// The response of the augmented model to y2's acceleration alone, `e = [0, 0, M e_1]`, by the
/// composites (`H_jk = S^w_k . F_j` for k an ancestor of j, `S^w_j . F_k` for k in j's subtree):
/// `(H e)_j = (sum_(ancestors and j) S^w_k e_k) . F_j + S^w_j . sum_(strict subtree) F_k e_k`
/// into `h_y2` (index j), and the force across joint 0 it adds, `sum_k F_k e_k`.
#[inline(never)]
fn response_to_y2(
    aug: &planar_multibody::Model,
    s_w: &[Motion],
    f_w: &[Force],
    mm: &DMatrix<Real>,
    acc: &mut [Motion],
    f_sub: &mut [Force],
    h_y2: &mut [Real],
) -> Force {
    let nb = aug.nb();
    let (parents, armature) = (&aug.parents()[..nb], &aug.armature()[..nb]);
    let (acc, f_sub, h_y2) = (&mut acc[..nb], &mut f_sub[..nb], &mut h_y2[..nb - 1]);
    let e_col = &mm.as_slice()[..nb - 3];
    acc[..3].fill(Motion::ZERO);
    f_sub[..3].fill(Force::ZERO);
    for b in 3..nb {
        acc[b] = acc[parents[b]] + s_w[b] * e_col[b - 3];
        f_sub[b] = Force::ZERO;
    }
    for b in (3..nb).rev() {
        let e = e_col[b - 3];
        let (sb, fb) = (s_w[b], f_w[b]);
        let below = f_sub[b];
        h_y2[b - 1] = acc[b].dot(&fb) + sb.dot(&below) + armature[b] * e;
        f_sub[parents[b]] += below + fb * e;
    }
    f_sub[2]
}

/// The loop projection at `(q, qd)`: `P` (G_loop without the support's row and column),
/// `M = P G`, `g_loop`, and `(dP/dt) G e_1` by a central difference of `G_loop` along `qd`.
fn project_loops(system: &BalanceSystem, lw: &mut LoopWork, q: &[Real], qd: &[Real]) -> Result<()> {
    let user = system.model();
    let n = user.nv();
    let na = system.n_actuated();
    let gm = system.mapping().g();
    let speed = qd.iter().fold(0.0 as Real, |a, x| a.max(x.abs()));
    let h = 1e-6 / (1.0 + speed);
    lw.dm0.fill(0.0);
    for sgn in [1.0, -1.0] {
        for i in 0..n {
            lw.q_fd[i] = q[i] + sgn * h * qd[i];
        }
        let (gl, _) = projection(user, &mut lw.ld, &lw.q_fd, qd)?;
        for i in 0..n - 1 {
            let mut s = 0.0;
            for k in 0..na {
                s += gl[(i + 1, k + 1)] * gm[(k, 0)];
            }
            lw.dm0[i] += sgn * s / (2.0 * h);
        }
    }
    projection(user, &mut lw.ld, q, qd)?;
    let (gl, gv) = (&lw.ld.g_mat, &lw.ld.g_vec);
    // the support must be the first independent coordinate and move nothing else (exactly on
    // the constraint manifold; off it, e.g. at an integrator's intermediate stage, the
    // support's column of G_loop is of the size of the loop residual)
    let dof = gl.ncols();
    let support_free = lw.ld.y_idx.first() == Some(&0) && (1..n).all(|i| gl[(i, 0)].abs() < 1e-4);
    if dof != na + 1 {
        let za_idx = system.loop_part().map_or(&[][..], |lp| &lp.za_idx);
        return Err(Error::BadIndependent {
            names: za_idx.iter().map(|&i| user.joint_names()[i + 1].clone()).collect(),
            reason: format!(
                "the mechanism has {dof} degrees of freedom at this state: {} independent actuated \
                 joints besides the support are needed, {na} are named",
                dof.saturating_sub(1)
            ),
        });
    }
    if !support_free {
        return Err(Error::SupportInLoop {
            joint: system.support_joint().to_string(),
            constraint: "the loop projection: the support's rate moves other joints".to_string(),
        });
    }
    for i in 0..n - 1 {
        for k in 0..na {
            lw.p_mat[(i, k)] = gl[(i + 1, k + 1)];
        }
    }
    lw.g_loop.copy_from_slice(gv.as_slice());
    lw.m_mat.gemm(1.0, &lw.p_mat, gm, 0.0);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::Mapping;
    use planar_multibody::{ExternalForces, JointSpec, ModelBuilder, models, rnea_at_poses};

    /// A tree on a revolute support: a chain of two with a prismatic branch on the first link.
    fn tree() -> planar_multibody::Model {
        let mut b = ModelBuilder::new();
        let i = |m: Real| Inertia::new(m, [0.03, 0.2], 0.01);
        b.add_body("b1", "world", JointSpec::revolute("s"), i(1.2)).unwrap();
        b.add_body("b2", "b1", JointSpec::revolute("j2").at_pose(0.02, 0.3, 0.1), i(0.8)).unwrap();
        b.add_body("b3", "b1", JointSpec::prismatic("j3", [0.3, 1.0]).at(-0.05, 0.2), i(0.5)).unwrap();
        b.add_body("b4", "b2", JointSpec::revolute_cw("j4").at(0.0, 0.25), i(0.4)).unwrap();
        b.build().unwrap()
    }

    /// The inverse dynamics from the plant's composites and rates, and the response to y2,
    /// against the RNEA at the evaluation's poses (the triple pendulum and a tree, several states
    /// and accelerations, identity and other G): to 1e-12 of the torques' scale.
    #[test]
    fn inverse_dynamics_matches_the_rnea() {
        for model in [models::triple_pendulum(), tree()] {
            let n = model.nv();
            let support = model.joint_names_in_order()[0].clone();
            for (k, g) in
                [
                    DMatrix::identity(n - 1, n - 1),
                    DMatrix::from_fn(n - 1, n - 1, |i, j| {
                        if i == j { 1.0 } else { 0.3 - 0.2 * (i + 2 * j) as Real }
                    }),
                ]
                .into_iter()
                .enumerate()
            {
                let system = BalanceSystem::new(&model, &support, Mapping::new(g.clone()).unwrap()).unwrap();
                let mut ws = Workspace::new(&system);
                for s in 0..4 {
                    let x = |j: usize, a: Real| a * ((1 + j + 3 * s + k) as Real * 0.7).sin();
                    let q: Vec<Real> = (0..n).map(|j| x(j, 0.4)).collect();
                    let qd: Vec<Real> = (0..n).map(|j| x(j + 5, 1.5)).collect();
                    plant_gains(&system, &mut ws, &q, &qd).unwrap();
                    for j in 0..=n {
                        ws.qdd_aug[j] = if j == 0 { 0.0 } else { x(j + 11, 3.0) };
                    }
                    let f1 = ws.inverse_dynamics(&system);
                    let (poses, aug) = (ws.poses.unwrap(), system.augmented_model());
                    let rnea = |ws: &mut Workspace| {
                        rnea_at_poses(aug, &mut ws.data, poses, &ws.qd_aug, &ws.qdd_aug, ExternalForces::None)
                            .unwrap()
                            .clone()
                    };
                    let r = rnea(&mut ws);
                    let scale = 1.0 + r.amax();
                    for j in 0..=n {
                        assert!(
                            (r[j] - ws.tau_aug[j]).abs() < 1e-12 * scale,
                            "tau[{j}] {} vs {}",
                            r[j],
                            ws.tau_aug[j]
                        );
                    }
                    let f = ws.data.x_world()[1].inv_apply_force(&ws.data.f()[1]);
                    let e = (f.n - f1.n).abs().max((f.fx - f1.fx).abs()).max((f.fy - f1.fy).abs());
                    assert!(e < 1e-12 * scale, "{f:?} vs {f1:?}");
                    // H e for y2's accelerations alone: the RNEA's difference with and without them
                    let h_y2: Vec<Real> = ws.h_y2.clone();
                    let base = r.clone();
                    for i in 0..n - 1 {
                        ws.qdd_aug[i + 2] += g[(i, 0)];
                    }
                    let r2 = rnea(&mut ws);
                    for j in 2..=n {
                        let want = r2[j] - base[j];
                        assert!((want - h_y2[j]).abs() < 1e-12 * scale, "H e [{j}] {want} vs {}", h_y2[j]);
                    }
                }
            }
        }
    }
}
