//! The plant gains and the controller's inverse dynamics of a tree whose augmented model is a
//! short chain (the carriage, the support and up to [`SHORT`] - 2 more joints), on fixed-size
//! arrays: the steps of [`super`] with the parent of body `b` known to be `b - 1`, so that the
//! composites, the rows, the response to y2 and the rates go from body to body in registers,
//! unrolled, with no parent look-up and one bounds check per buffer instead of one per entry.
//! The velocities come from the poses alone, in world coordinates, `V_i = V_(i-1) + S^w_i qd_i`,
//! instead of a kinematics pass in body coordinates and a transform per body.
//!
//! Every other sum is taken in the order of the general steps (a subtree's sum starts from zero
//! and adds the child's, as the general passes add into a zeroed buffer), so both agree to
//! rounding; the tests check them against each other.
//!
//! Cost: O(n) as the general steps, plus O(n_a^2) for the mapping.

use super::{Workspace, balance_gains};
use crate::error::Result;
use crate::system::BalanceSystem;
use planar_multibody::{Force, Inertia, JointType, Motion, Real, Transform};

/// The longest augmented chain (joints, the carriage's included) that the kernels take.
pub(crate) const SHORT: usize = 9;

/// One instance per length B (index B - 3) of the evaluation and of the inverse dynamics.
type GainsFn = fn(&BalanceSystem, &mut Workspace, &[Real], &[Real]) -> Option<Result<()>>;
const GAINS: [GainsFn; SHORT - 2] =
    [gains::<3>, gains::<4>, gains::<5>, gains::<6>, gains::<7>, gains::<8>, gains::<9>];
type IdFn = fn(&BalanceSystem, &mut Workspace) -> Option<Force>;
const ID: [IdFn; SHORT - 2] = [
    inverse_dynamics_of::<3>,
    inverse_dynamics_of::<4>,
    inverse_dynamics_of::<5>,
    inverse_dynamics_of::<6>,
    inverse_dynamics_of::<7>,
    inverse_dynamics_of::<8>,
    inverse_dynamics_of::<9>,
];

/// The number of augmented joints when the kernels take `system`: a tree whose augmented model
/// is a chain of 3 to [`SHORT`] joints.
#[inline]
fn length(system: &BalanceSystem) -> Option<usize> {
    let aug = system.augmented_model();
    let b = aug.nv();
    (!system.has_loops() && aug.is_chain() && (3..=SHORT).contains(&b)).then_some(b)
}

/// Whether the kernels take `system`.
#[inline]
pub(super) fn takes(system: &BalanceSystem) -> bool {
    length(system).is_some()
}

/// Steps 1-6 of [`super`] after the poses (which `ws.data` holds at the state `(q, qd)`,
/// `ws.qd_aug` the augmented rates); `None` (nothing written) when the kernel does not apply.
#[inline]
pub(super) fn plant_gains(
    system: &BalanceSystem,
    ws: &mut Workspace,
    q: &[Real],
    qd: &[Real],
) -> Option<Result<()>> {
    GAINS[length(system)? - 3](system, ws, q, qd)
}

/// [`Workspace::inverse_dynamics`] on the chain; `None` (nothing written) when the kernel does
/// not apply.
#[inline]
pub(super) fn inverse_dynamics(system: &BalanceSystem, ws: &mut Workspace) -> Option<Force> {
    ID[length(system)? - 3](system, ws)
}

/// The evaluation on a chain of B augmented joints (array index i is body i + 1: 0 the
/// carriage, 1 the support).
#[inline(never)]
fn gains<const B: usize>(
    system: &BalanceSystem,
    ws: &mut Workspace,
    q: &[Real],
    qd: &[Real],
) -> Option<Result<()>> {
    let aug = system.augmented_model();
    let Workspace {
        data,
        rows,
        qd_aug,
        dh: dh_out,
        di: di_out,
        gains: gk,
        h_y2,
        f_y2,
        f_support,
        s_w,
        f_w,
        vel_w,
        s_dot_w,
        f_dot_w,
        i_c_w,
        ..
    } = ws;
    let x_world: &[Transform; B] = data.x_world().get(1..)?.first_chunk()?;
    let inertia: &[Inertia; B] = aug.inertias().get(1..)?.first_chunk()?;
    let joint: &[JointType; B] = aug.joint_types().get(1..)?.first_chunk()?;
    let arm: &[Real; B] = aug.armature().get(1..)?.first_chunk()?;
    let qd_aug: &[Real; B] = qd_aug.first_chunk()?;
    let h_y2: &mut [Real; B] = h_y2.first_chunk_mut()?;
    let mapping = system.mapping();
    let na = B - 2;
    let g_cols = mapping.g().as_slice().get(..na * na)?;
    let (g, tol) = (system.gravity(), system.tolerances());

    // 1. the composites from the tip, the axes and F = I^c S in world coordinates
    let (mut ic, mut s, mut f) = ([Inertia::ZERO; B], [Motion::ZERO; B], [Force::ZERO; B]);
    let mut carry = Inertia::ZERO;
    for i in (0..B).rev() {
        let c = Inertia::ZERO + carry + inertia[i].transform_to_parent(&x_world[i]);
        ic[i] = c;
        carry = c;
        s[i] = joint[i].world_s(&x_world[i]);
        f[i] = c.mul_motion(&s[i]);
    }
    // rows 0 and 1: every body is below the carriage, all but the carriage below the support
    let (mut h0, mut h1) = ([0.0; B], [0.0; B]);
    for i in 0..B {
        h0[i] = s[0].dot(&f[i]);
        h1[i] = if i >= 1 { s[1].dot(&f[i]) } else { 0.0 };
    }
    h0[0] += arm[0];
    h1[1] += arm[1];
    h1[0] = h0[1];
    for (col, (&a, &b)) in rows.as_mut_slice().chunks_exact_mut(2).zip(h0.iter().zip(&h1)) {
        col[0] = a;
        col[1] = b;
    }
    s_w.get_mut(1..)?.first_chunk_mut::<B>()?.copy_from_slice(&s);
    f_w.get_mut(1..)?.first_chunk_mut::<B>()?.copy_from_slice(&f);

    // 2. mass, centre of mass, momenta
    let whole = ic[1];
    let m = whole.m;
    let support = x_world[1].r;
    gk.mass = m;
    gk.support = support;
    gk.com = [whole.h[0] / m - support[0], whole.h[1] / m - support[1]];
    let (mut l, mut p0, mut py) = (0.0, 0.0, 0.0);
    for j in 0..B {
        l += h1[j] * qd_aug[j];
        p0 += h0[j] * qd_aug[j];
        if j >= 1 {
            py += f[j].fy * qd_aug[j];
        }
    }
    gk.com_vel = [p0 / m, py / m];
    gk.l = l;
    gk.p0 = p0;
    gk.l_dot = -m * g * gk.com[0];
    gk.l_ddot = -g * p0;

    // the rows in y coordinates: [H02 H03] = [H0a] G
    let fast = mapping.is_identity();
    let col = |h: &[Real; B], k: usize| -> Real {
        if fast { h[k + 2] } else { (0..na).map(|i| h[i + 2] * g_cols[k * na + i]).sum() }
    };
    gk.h01 = h0[1];
    gk.h11 = h1[1];
    gk.h02 = col(&h0, 0);
    gk.h12 = col(&h1, 0);
    for k in 1..na {
        gk.h03[k - 1] = col(&h0, k);
        gk.h13[k - 1] = col(&h1, k);
    }
    // the response to y2's accelerations alone (`response_to_y2`): the sum over the ancestors
    // outward, the subtree's forces inward
    let e = &g_cols[..na];
    let mut acc = [Motion::ZERO; B];
    for i in 2..B {
        acc[i] = acc[i - 1] + s[i] * e[i - 2];
    }
    let mut below = Force::ZERO;
    for i in (2..B).rev() {
        let ei = e[i - 2];
        h_y2[i] = acc[i].dot(&f[i]) + s[i].dot(&below) + arm[i] * ei;
        below = Force::ZERO + (below + f[i] * ei);
    }
    *f_y2 = below;
    *f_support = f[1];
    mapping.y_from_qa(&q[1..], &mut gk.y);
    mapping.y_from_qa(&qd[1..], &mut gk.yd);

    // 3-4. D, E, velocity gains, Tc
    if let Err(e) = balance_gains(gk, na, g, tol, |a| (h0[a + 2], h1[a + 2])) {
        return Some(Err(e));
    }
    let (h01, h11, d) = (gk.h01, gk.h11, gk.d);

    // 6. dY1/dt: the rates of the world-frame inertias, summed over subtrees, from the world
    // velocities and the centres of mass's
    let mut vel = [Motion::ZERO; B];
    let mut v_w = Motion::ZERO;
    for i in 0..B {
        v_w += s[i] * qd_aug[i];
        vel[i] = v_w;
    }
    let (mut dh, mut di) = ([[0.0; 2]; B], [0.0; B]);
    for k in 0..B {
        let inertia = &inertia[k];
        if inertia.m > 0.0 {
            let c_w = x_world[k].inv_apply_point(inertia.com());
            let v = vel[k];
            let cd_w = [v.vx - v.w * c_w[1], v.vy + v.w * c_w[0]];
            dh[k] = [inertia.m * cd_w[0], inertia.m * cd_w[1]];
            di[k] = 2.0 * inertia.m * (c_w[0] * cd_w[0] + c_w[1] * cd_w[1]);
        }
    }
    for k in (1..B).rev() {
        let (dhk, dik) = (dh[k], di[k]);
        dh[k - 1][0] += dhk[0];
        dh[k - 1][1] += dhk[1];
        di[k - 1] += dik;
    }
    let (s0, s1) = (s[0], s[1]);
    let (mut s_dot, mut f_dot) = ([Motion::ZERO; B], [Force::ZERO; B]);
    let (mut hd0, mut hd1) = ([0.0; B], [0.0; B]);
    for i in 0..B {
        let sd = vel[i].cross_motion(&s[i]);
        let ic_dot = Inertia { m: 0.0, h: dh[i], i_o: di[i] };
        let fd = ic_dot.mul_motion(&s[i]) + ic[i].mul_motion(&sd);
        s_dot[i] = sd;
        f_dot[i] = fd;
        hd0[i] = s0.dot(&fd);
        hd1[i] = s1.dot(&fd);
    }
    let (h01_dot, h11_dot) = (hd0[1], hd1[1]);
    let (mut h02_dot, mut h12_dot) = (0.0, 0.0);
    if fast {
        h02_dot = hd0[2];
        h12_dot = hd1[2];
    } else {
        for i in 0..na {
            h02_dot += hd0[i + 2] * g_cols[i];
            h12_dot += hd1[i + 2] * g_cols[i];
        }
    }
    let d_dot = h12_dot * h01 + gk.h12 * h01_dot - h11_dot * gk.h02 - h11 * h02_dot;
    gk.y1_dot = (h01_dot * d - h01 * d_dot) / (d * d);
    // what the inverse dynamics reads
    vel_w.get_mut(1..)?.first_chunk_mut::<B>()?.copy_from_slice(&vel);
    s_dot_w.get_mut(1..)?.first_chunk_mut::<B>()?.copy_from_slice(&s_dot);
    f_dot_w.get_mut(1..)?.first_chunk_mut::<B>()?.copy_from_slice(&f_dot);
    dh_out.get_mut(1..)?.first_chunk_mut::<B>()?.copy_from_slice(&dh);
    di_out.get_mut(1..)?.first_chunk_mut::<B>()?.copy_from_slice(&di);
    i_c_w.get_mut(1..)?.first_chunk_mut::<B>()?.copy_from_slice(&ic);
    Some(Ok(()))
}

/// [`Workspace::inverse_dynamics`] on a chain of B augmented joints: the accelerations outward
/// and the subtree forces inward in registers.
#[inline(never)]
fn inverse_dynamics_of<const B: usize>(system: &BalanceSystem, ws: &mut Workspace) -> Option<Force> {
    let aug = system.augmented_model();
    let arm: &[Real; B] = aug.armature().get(1..)?.first_chunk()?;
    let (qd, qdd): (&[Real; B], &[Real; B]) = (ws.qd_aug.first_chunk()?, ws.qdd_aug.first_chunk()?);
    let s_w: &[Motion; B] = ws.s_w.get(1..)?.first_chunk()?;
    let f_w: &[Force; B] = ws.f_w.get(1..)?.first_chunk()?;
    let vel_w: &[Motion; B] = ws.vel_w.get(1..)?.first_chunk()?;
    let s_dot_w: &[Motion; B] = ws.s_dot_w.get(1..)?.first_chunk()?;
    let f_dot_w: &[Force; B] = ws.f_dot_w.get(1..)?.first_chunk()?;
    let dh: &[[Real; 2]; B] = ws.dh.get(1..)?.first_chunk()?;
    let di: &[Real; B] = ws.di.get(1..)?.first_chunk()?;
    let i_c: &[Inertia; B] = ws.i_c_w.get(1..)?.first_chunk()?;
    let tau: &mut [Real; B] = ws.tau_aug.first_chunk_mut()?;
    let g = aug.gravity();
    let mut acc = [Motion::ZERO; B];
    let mut prev = Motion::new(0.0, -g[0], -g[1]);
    for i in 0..B {
        prev = prev + s_w[i] * qdd[i] + s_dot_w[i] * qd[i];
        acc[i] = prev;
    }
    let (mut below, mut f1) = (Force::ZERO, Force::ZERO);
    for i in (0..B).rev() {
        let ic_dot = Inertia { m: 0.0, h: dh[i], i_o: di[i] };
        let f = ic_dot.mul_motion(&vel_w[i]) + i_c[i].mul_motion(&acc[i]) + below;
        tau[i] = s_w[i].dot(&f) + arm[i] * qdd[i];
        below = Force::ZERO + (below + f_dot_w[i] * qd[i] + f_w[i] * qdd[i]);
        f1 = f;
    }
    Some(f1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gains::{PlantGains, TimeConstant, evaluate};
    use crate::mapping::Mapping;
    use nalgebra::DMatrix;
    use planar_multibody::{JointSpec, Model, ModelBuilder, models};

    /// A chain with every joint type the kernel meets: a clockwise joint, a prismatic one, a
    /// rotated placement, armature and a massless link.
    fn mixed_chain() -> Model {
        let mut b = ModelBuilder::new();
        let i = |m: Real| Inertia::new(m, [0.03, 0.2], 0.01);
        b.add_body("b1", "world", JointSpec::revolute("s"), i(1.2)).unwrap();
        b.add_body("b2", "b1", JointSpec::revolute_cw("j2").at_pose(0.02, 0.3, 0.1).armature(0.02), i(0.8))
            .unwrap();
        b.add_body("b3", "b2", JointSpec::prismatic("j3", [0.3, 1.0]).at(-0.05, 0.2), i(0.5)).unwrap();
        b.add_body("b4", "b3", JointSpec::revolute("j4").at(0.0, 0.25), Inertia::ZERO).unwrap();
        b.add_body("b5", "b4", JointSpec::revolute("j5").at(0.1, 0.2), i(0.3)).unwrap();
        b.build().unwrap()
    }

    /// An upright chain of `n` links.
    fn upright(n: usize) -> Model {
        let lengths: Vec<Real> = (0..n).map(|k| 0.3 - 0.1 * k as Real / n as Real).collect();
        let masses: Vec<Real> = (0..n).map(|k| 1.0 - 0.4 * k as Real / n as Real).collect();
        models::upright_chain(&lengths, &masses).unwrap()
    }

    /// Every number of the gains, in a fixed order.
    fn numbers(g: &PlantGains) -> Vec<Real> {
        let tc = match g.tc {
            TimeConstant::Real(t) => t,
            TimeConstant::Imaginary(t) => -t,
            TimeConstant::Unbounded => 0.0,
        };
        let mut v = vec![
            g.mass,
            g.support[0],
            g.support[1],
            g.com[0],
            g.com[1],
            g.com_vel[0],
            g.com_vel[1],
            g.l,
            g.l_dot,
            g.l_ddot,
            g.p0,
            g.h01,
            g.h11,
            g.h02,
            g.h12,
            g.d,
            g.y1,
            g.y2,
            g.y3_y3dot,
            tc,
            g.gv,
            g.y1_dot,
        ];
        for r in [&g.h03, &g.h13, &g.e, &g.y3, &g.gv_joints, &g.y, &g.yd] {
            v.extend_from_slice(r);
        }
        v
    }

    fn close(what: &str, a: &[Real], b: &[Real]) {
        assert_eq!(a.len(), b.len(), "{what}");
        let scale = 1.0 + a.iter().fold(0.0 as Real, |m, x| m.max(x.abs()));
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= 1e-12 * scale, "{what}[{k}]: {x} vs {y}");
        }
    }

    fn force(f: Force) -> [Real; 3] {
        [f.n, f.fx, f.fy]
    }

    /// The kernel against the general steps on chains of every length it takes (and several
    /// joint types), at several states, with G the identity and a full G: every gain, the rows,
    /// the response to y2, the inverse dynamics and the ground force to 1e-12.
    #[test]
    fn kernel_matches_the_general_steps() {
        let mut robots = vec![models::double_pendulum(), models::triple_pendulum(), mixed_chain()];
        robots.extend((4..SHORT).map(upright));
        for model in robots {
            let n = model.nv();
            let support = model.joint_names_in_order()[0].clone();
            let full =
                DMatrix::from_fn(
                    n - 1,
                    n - 1,
                    |i, j| if i == j { 1.0 } else { 0.3 - 0.2 * (i + 2 * j) as Real },
                );
            for g in [DMatrix::identity(n - 1, n - 1), full] {
                let system = BalanceSystem::new(&model, &support, Mapping::new(g).unwrap()).unwrap();
                assert_eq!(length(&system), Some(n + 1));
                let (mut wk, mut wg) = (Workspace::new(&system), Workspace::new(&system));
                for s in 0..4 {
                    let x = |j: usize, a: Real| a * ((1 + j + 3 * s) as Real * 0.7).sin();
                    let mut q: Vec<Real> = (0..n).map(|j| x(j, 0.4)).collect();
                    q[0] += 0.05;
                    let qd: Vec<Real> = (0..n).map(|j| x(j + 5, 1.5)).collect();
                    evaluate(&system, &mut wk, &q, &qd, true).unwrap();
                    evaluate(&system, &mut wg, &q, &qd, false).unwrap();
                    close("gains", &numbers(&wk.gains), &numbers(&wg.gains));
                    assert_eq!(wk.gains.low_y1, wg.gains.low_y1);
                    assert_eq!(wk.gains.low_velocity_gain, wg.gains.low_velocity_gain);
                    close("rows", wk.rows.as_slice(), wg.rows.as_slice());
                    close("H e", &wk.h_y2[2..], &wg.h_y2[2..]);
                    close("f_y2", &force(wk.f_y2), &force(wg.f_y2));
                    close("f_support", &force(wk.f_support), &force(wg.f_support));
                    for ws in [&mut wk, &mut wg] {
                        for j in 0..=n {
                            ws.qdd_aug[j] = if j == 0 { 0.0 } else { x(j + 11, 3.0) };
                        }
                    }
                    let fk = wk.inverse_dynamics(&system);
                    let fg = wg.inverse_dynamics_general(&system);
                    close("tau", &wk.tau_aug, &wg.tau_aug);
                    close("f1", &force(fk), &force(fg));
                }
            }
        }
    }

    /// A branched tree, a chain longer than the kernels take and a looped mechanism go by the
    /// general steps.
    #[test]
    fn kernel_scope() {
        let long = upright(SHORT);
        let mut b = ModelBuilder::new();
        let i = |m: Real| Inertia::new(m, [0.03, 0.2], 0.01);
        b.add_body("b1", "world", JointSpec::revolute("s"), i(1.2)).unwrap();
        b.add_body("b2", "b1", JointSpec::revolute("j2").at(0.0, 0.3), i(0.8)).unwrap();
        b.add_body("b3", "b1", JointSpec::revolute("j3").at(0.1, 0.3), i(0.5)).unwrap();
        let tree = b.build().unwrap();
        for model in [long, tree] {
            let n = model.nv();
            let support = model.joint_names_in_order()[0].clone();
            let system = BalanceSystem::new(&model, &support, Mapping::identity(n - 1).unwrap()).unwrap();
            assert_eq!(length(&system), None);
            let mut ws = Workspace::new(&system);
            assert!(plant_gains(&system, &mut ws, &vec![0.1; n], &vec![0.0; n]).is_none());
            assert!(inverse_dynamics(&system, &mut ws).is_none());
        }
        let knee = crate::robots::four_bar_knee().unwrap();
        let support = knee.joint_names_in_order()[0].clone();
        let system =
            BalanceSystem::with_loops(&knee, &support, Mapping::identity(2).unwrap(), &["knee", "hip"])
                .unwrap();
        assert_eq!(length(&system), None);
    }
}
