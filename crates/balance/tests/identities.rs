//! The paper's identities at random states of random robots (eqs. 2, 5, 8, 11, 12, 16-25,
//! 35-40), each against an independent computation by the multibody engine.

mod common;
use common::{Rng, close, random_g, random_robot, random_state};
use nalgebra::DMatrix;
use planar_balance::{BalanceSystem, Mapping, TimeConstant, Workspace, plant_gains};
use planar_multibody::{
    Data, Real, center_of_mass, center_of_mass_velocity, crba, models, momentum, system_inertia_world,
};

const CASES: usize = 60;

/// Rotational inertia about the support, centre of mass and total mass, by the engine's
/// whole-system inertia (independent of the balance crate's row extraction).
fn inertia_about_support(model: &planar_multibody::Model, q: &[Real]) -> (Real, [Real; 2], Real) {
    let mut data = Data::new(model);
    let total = system_inertia_world(model, &mut data, q).unwrap();
    let p = model.x_tree()[1].r;
    let i_p =
        total.i_o - 2.0 * (p[0] * total.h[0] + p[1] * total.h[1]) + total.m * (p[0] * p[0] + p[1] * p[1]);
    let c = center_of_mass(model, &mut data, q).unwrap();
    (i_p, [c[0] - p[0], c[1] - p[1]], total.m)
}

#[test]
fn time_constant_and_plant_gains_identities() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut checked_real = 0;
    for _ in 0..CASES {
        let n = 3 + rng.below(5);
        let model = random_robot(&mut rng, n, true);
        let g = random_g(&mut rng, n - 1);
        let sys = BalanceSystem::new(&model, "s", Mapping::new(g).unwrap()).unwrap();
        let mut ws = Workspace::new(&sys);
        let (q, qd) = random_state(&mut rng, n);
        let pg = plant_gains(&sys, &mut ws, &q, &qd).unwrap().clone();
        let grav = 9.81;
        let (i_p, c, m) = inertia_about_support(&model, &q);
        // eq. 17: H01 = -m c_y, H11 = I
        assert!(close(pg.h01, -m * c[1], 1e-12), "H01 {} vs {}", pg.h01, -m * c[1]);
        assert!(close(pg.h11, i_p, 1e-12));
        assert!(close(pg.mass, m, 1e-14));
        assert!(close(pg.com[0], c[0], 1e-12) && close(pg.com[1], c[1], 1e-12));
        // eqs. 16, 18, 19
        if let TimeConstant::Real(tc) = pg.tc {
            checked_real += 1;
            let tc2 = tc * tc;
            assert!(close(tc2, -pg.y2 / pg.y1, 1e-10));
            assert!(close(tc2, i_p / (m * grav * c[1]), 1e-10));
            // eq. 24 with Tc
            assert!(close(pg.y1, 1.0 / (m * grav * tc2 * pg.gv), 1e-9));
        } else {
            assert!(c[1] <= 0.0);
        }
        // eq. 23, 24, 25
        assert!(close(pg.gv, -pg.d / (m * pg.h11), 1e-12));
        assert!(close(pg.y2, -1.0 / (m * grav * pg.gv), 1e-10));
        assert!(close(pg.y1, c[1] / (i_p * pg.gv), 1e-9));
        // eq. 11, 12, 39, 40 against the full augmented H mapped by G
        let aug = sys.augmented_model().clone();
        let mut data = Data::new(&aug);
        let mut qa = vec![0.0];
        qa.extend_from_slice(&q);
        let h = crba(&aug, &mut data, &qa).unwrap().clone();
        let na = n - 1;
        let mut t = DMatrix::zeros(n + 1, n + 1);
        t[(0, 0)] = 1.0;
        t[(1, 1)] = 1.0;
        t.view_mut((2, 2), (na, na)).copy_from(sys.mapping().g());
        let hy = t.transpose() * &h * &t;
        assert!(close(pg.h01, hy[(0, 1)], 1e-12) && close(pg.h11, hy[(1, 1)], 1e-12));
        assert!(close(pg.h02, hy[(0, 2)], 1e-12) && close(pg.h12, hy[(1, 2)], 1e-12));
        for k in 0..na - 1 {
            assert!(close(pg.h03[k], hy[(0, 3 + k)], 1e-12) && close(pg.h13[k], hy[(1, 3 + k)], 1e-12));
            let e = hy[(1, 3 + k)] * hy[(0, 1)] - hy[(1, 1)] * hy[(0, 3 + k)];
            assert!(close(pg.e[k], e, 1e-12));
            assert!(close(pg.y3[k], e / pg.d, 1e-10));
        }
        let d = hy[(1, 2)] * hy[(0, 1)] - hy[(1, 1)] * hy[(0, 2)];
        assert!(close(pg.d, d, 1e-12));
        assert!(close(pg.y1, hy[(0, 1)] / d, 1e-10));
        assert!(close(pg.y2, hy[(1, 1)] / (grav * d), 1e-10));
    }
    assert!(checked_real > CASES / 2, "too few upright cases: {checked_real}");
}

#[test]
fn momenta_and_their_derivatives() {
    let mut rng = Rng(42);
    for _ in 0..CASES {
        let n = 2 + rng.below(6);
        let model = random_robot(&mut rng, n, true);
        let sys = BalanceSystem::with_identity(&model, "s").unwrap();
        let mut ws = Workspace::new(&sys);
        let (q, qd) = random_state(&mut rng, n);
        let pg = plant_gains(&sys, &mut ws, &q, &qd).unwrap().clone();
        let mut data = Data::new(&model);
        let h = momentum(&model, &mut data, &q, &qd).unwrap();
        let p = model.x_tree()[1].r;
        // eqs. 5, 35: L = p1 is the angular momentum about the support (the appendix)
        assert!(close(pg.l, h.moment_about(p), 1e-12), "L {} vs {}", pg.l, h.moment_about(p));
        // eq. 8: p0 = m c_x dot, L ddot = -g p0; eq. 2: L dot = -m g c_x
        let (c, cd) = center_of_mass_velocity(&model, &mut data, &q, &qd).unwrap();
        assert!(close(pg.p0, h.fx, 1e-12));
        assert!(close(pg.p0, pg.mass * cd[0], 1e-12));
        assert!(close(pg.com_vel[1], cd[1], 1e-12));
        assert!(close(pg.l_ddot, -9.81 * pg.mass * cd[0], 1e-12));
        assert!(close(pg.l_dot, -pg.mass * 9.81 * (c[0] - p[0]), 1e-12));
        // eq. 2 itself: dL/dt along the free motion equals -m g c_x, checked by integrating the
        // unactuated robot for a short time (the support is a frictionless pin)
        let tau = vec![0.0; n];
        let qdd =
            planar_multibody::aba(&model, &mut data, &q, &qd, &tau, Default::default()).unwrap().clone();
        let hstep = 1e-6;
        let l_at = |s: Real, data: &mut Data| {
            let qs: Vec<Real> = (0..n).map(|i| q[i] + s * qd[i] + 0.5 * s * s * qdd[i]).collect();
            let qds: Vec<Real> = (0..n).map(|i| qd[i] + s * qdd[i]).collect();
            momentum(&model, data, &qs, &qds).unwrap().moment_about(p)
        };
        let ldot_fd = (l_at(hstep, &mut data) - l_at(-hstep, &mut data)) / (2.0 * hstep);
        assert!(close(ldot_fd, pg.l_dot, 1e-6), "dL/dt {ldot_fd} vs {}", pg.l_dot);
    }
}

#[test]
fn velocity_gain_is_the_impulse_response_of_the_com() {
    // eq. 20-23: with y3 held, a unit yd2 and the support velocity that keeps L = 0 (an impulse
    // on y2 alone) move the centre of mass at Gv.
    let mut rng = Rng(7);
    for _ in 0..CASES {
        let n = 2 + rng.below(6);
        let model = random_robot(&mut rng, n, false);
        let g = random_g(&mut rng, n - 1);
        let sys = BalanceSystem::new(&model, "s", Mapping::new(g.clone()).unwrap()).unwrap();
        let mut ws = Workspace::new(&sys);
        let (q, _) = random_state(&mut rng, n);
        let zero = vec![0.0; n];
        let gv = plant_gains(&sys, &mut ws, &q, &zero).unwrap().gv;
        let mut data = Data::new(&model);
        let p = model.x_tree()[1].r;
        let velocity = |qd1: Real| {
            let mut qd = vec![qd1];
            qd.extend(g.column(0).iter());
            qd
        };
        let l =
            |qd1: Real, data: &mut Data| momentum(&model, data, &q, &velocity(qd1)).unwrap().moment_about(p);
        let (l0, l1) = (l(0.0, &mut data), l(1.0, &mut data));
        let qd1 = -l0 / (l1 - l0);
        let (_, cd) = center_of_mass_velocity(&model, &mut data, &q, &velocity(qd1)).unwrap();
        assert!(close(cd[0], gv, 1e-10), "Gv {gv} vs {}", cd[0]);
    }
}

#[test]
fn velocity_gain_of_a_combination_is_the_difference() {
    // section 5: with G's first column (1, -1), Gv(y2) = Gv(q2) - Gv(q3)
    let mut rng = Rng(99);
    for _ in 0..CASES {
        let n = 3 + rng.below(4);
        let model = random_robot(&mut rng, n, false);
        let mut dir = vec![0.0; n - 1];
        dir[0] = 1.0;
        dir[1] = -1.0;
        let sys = BalanceSystem::new(&model, "s", Mapping::balance_direction(&dir).unwrap()).unwrap();
        let mut ws = Workspace::new(&sys);
        let (q, qd) = random_state(&mut rng, n);
        let pg = plant_gains(&sys, &mut ws, &q, &qd).unwrap();
        assert!(close(pg.gv, pg.gv_joints[0] - pg.gv_joints[1], 1e-12));
    }
}

#[test]
fn y1_dot_is_the_derivative_along_the_motion() {
    let mut rng = Rng(2024);
    for _ in 0..CASES {
        let n = 2 + rng.below(6);
        let model = random_robot(&mut rng, n, true);
        let g = random_g(&mut rng, n - 1);
        let sys = BalanceSystem::new(&model, "s", Mapping::new(g).unwrap()).unwrap();
        let mut ws = Workspace::new(&sys);
        let (q, qd) = random_state(&mut rng, n);
        let pg = plant_gains(&sys, &mut ws, &q, &qd).unwrap().clone();
        let h = 1e-5;
        let y1_at = |s: Real, ws: &mut Workspace| {
            let qs: Vec<Real> = (0..n).map(|i| q[i] + s * qd[i]).collect();
            plant_gains(&sys, ws, &qs, &qd).unwrap().y1
        };
        let fd = (y1_at(h, &mut ws) - y1_at(-h, &mut ws)) / (2.0 * h);
        assert!((fd - pg.y1_dot).abs() <= 1e-5 * (1.0 + fd.abs()), "dY1/dt {} vs {fd}", pg.y1_dot);
    }
}

#[test]
fn upright_triple_pendulum_time_constant() {
    let model = models::triple_pendulum();
    let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
    let mut ws = Workspace::new(&sys);
    let pg = plant_gains(&sys, &mut ws, &[0.0; 3], &[0.0; 3]).unwrap();
    // closed form: I = sum m_i h_i^2, m c_y = sum m_i h_i with heights 0.2, 0.45, 0.8 m
    let i = 0.7 * 0.2f64.powi(2) + 0.5 * 0.45f64.powi(2) + 0.3 * 0.8f64.powi(2);
    let mcy = 0.7 * 0.2 + 0.5 * 0.45 + 0.3 * 0.8;
    let tc = pg.tc.real().unwrap();
    assert!((tc - (i / (mcy * 9.81)).sqrt()).abs() < 1e-12);
    // the paper (section 5): Tc varies from about 0.21 s to 0.233 s, the largest upright
    assert!((tc - 0.233).abs() < 0.001, "Tc = {tc}");
    // Y1 with y2 = q2, y3 = q3 lies in the paper's range 26..33 (fig. 5d) upright
    assert!(pg.y1 > 26.0 && pg.y1 < 33.0, "Y1 = {}", pg.y1);
    // the suggested p is 1.2 to 1.5 times 1 / Tc (the paper's p = 7 rad/s is 1.63 / Tc)
    let (lo, hi) = pg.suggested_p().unwrap();
    assert!((lo * tc - 1.2).abs() < 1e-12 && (hi * tc - 1.5).abs() < 1e-12);
    eprintln!(
        "upright triple pendulum: Tc = {tc:.6} s, Y1 = {:.4}, Y2 = {:.6}, Gv = {:.6} m",
        pg.y1, pg.y2, pg.gv
    );
}

#[test]
fn triple_pendulum_after_the_redefinition_of_y2() {
    // section 5: at 13.5 s, y2 is redefined with G = [[1, 0], [-1, 1]] while y2 = 0, y3 = 1.5,
    // i.e. q2 = 0, q3 = 1.5, balanced (c_x = 0); Y1 jumps to about 282.
    let model = models::triple_pendulum();
    let sys = BalanceSystem::new(&model, "q1", Mapping::balance_direction(&[1.0, -1.0]).unwrap()).unwrap();
    let mut ws = Workspace::new(&sys);
    let a = common::balanced_q1(&model, 0.0, 1.5);
    let pg = plant_gains(&sys, &mut ws, &[a, 0.0, 1.5], &[0.0; 3]).unwrap();
    assert!((pg.y[0] - 0.0).abs() < 1e-12 && (pg.y[1] - 1.5).abs() < 1e-12);
    assert!((pg.y1 - 282.0).abs() < 10.0, "Y1 = {}", pg.y1);
    eprintln!(
        "after the redefinition: q1 = {a:.6}, Y1 = {:.3}, Gv = {:.6}, Gv(q2) = {:.6}",
        pg.y1, pg.gv, pg.gv_joints[0]
    );
    assert!(pg.gv.abs() < 0.3 * pg.gv_joints[0].abs(), "Gv(y2) {} is small", pg.gv);
}

#[test]
fn hanging_robot_has_an_imaginary_time_constant() {
    let model = models::double_pendulum();
    let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
    let mut ws = Workspace::new(&sys);
    let pg = plant_gains(&sys, &mut ws, &[std::f64::consts::PI, 0.0], &[0.0; 2]).unwrap();
    match pg.tc {
        TimeConstant::Imaginary(t) => {
            // a compound pendulum: T^2 = I / (m g |c_y|)
            let i = 0.7 * 0.04 + 0.8 * 0.45f64.powi(2);
            let mcy = 0.7 * 0.2 + 0.8 * 0.45;
            assert!((t - (i / (mcy * 9.81)).sqrt()).abs() < 1e-12);
        }
        other => panic!("expected an imaginary Tc, got {other:?}"),
    }
}

/// The paper's identities at random states of random robots with random G, as worst relative
/// errors (printed for the record), and each joint's velocity gain against a system that
/// balances with that joint alone (`Mapping::single_joint`).
#[test]
fn worst_identity_errors() {
    let mut rng = Rng(0xfeed_beef);
    let grav = 9.81;
    let rel = |a: Real, b: Real| (a - b).abs() / (1.0 + a.abs().max(b.abs()));
    // Tc^2 = -Y2/Y1, Tc^2 = I/(m g c_y), Gv = -D/(m H11), Y1 = 1/(m g Tc^2 Gv), Y2 = -1/(m g Gv),
    // Y1 = c_y/(I Gv), L = summed angular momentum, Gv_joints against single-joint systems
    let mut worst = [0.0 as Real; 8];
    for _ in 0..200 {
        let n = 2 + rng.below(7);
        let model = random_robot(&mut rng, n, true);
        let g = random_g(&mut rng, n - 1);
        let sys = BalanceSystem::new(&model, "s", Mapping::new(g).unwrap()).unwrap();
        let mut ws = Workspace::new(&sys);
        let (q, qd) = random_state(&mut rng, n);
        let pg = plant_gains(&sys, &mut ws, &q, &qd).unwrap().clone();
        let (i_p, c, m) = inertia_about_support(&model, &q);
        if let TimeConstant::Real(tc) = pg.tc {
            let tc2 = tc * tc;
            worst[0] = worst[0].max(rel(tc2, -pg.y2 / pg.y1));
            worst[1] = worst[1].max(rel(tc2, i_p / (m * grav * c[1])));
            worst[3] = worst[3].max(rel(pg.y1, 1.0 / (m * grav * tc2 * pg.gv)));
        }
        worst[2] = worst[2].max(rel(pg.gv, -pg.d / (m * i_p)));
        worst[4] = worst[4].max(rel(pg.y2, -1.0 / (m * grav * pg.gv)));
        worst[5] = worst[5].max(rel(pg.y1, c[1] / (i_p * pg.gv)));
        let l = momentum(&model, &mut Data::new(&model), &q, &qd).unwrap().moment_about(model.x_tree()[1].r);
        worst[6] = worst[6].max(rel(pg.l, l));
        for a in 0..n - 1 {
            let single = BalanceSystem::new(&model, "s", Mapping::single_joint(n - 1, a).unwrap()).unwrap();
            let mut ws_single = Workspace::new(&single);
            let gv = plant_gains(&single, &mut ws_single, &q, &qd).unwrap().gv;
            worst[7] = worst[7].max(rel(pg.gv_joints[a], gv));
        }
    }
    eprintln!(
        "worst relative errors over 200 random robots: Tc^2 = -Y2/Y1 {:.1e}, Tc^2 = I/(m g c_y) {:.1e}, \
         Gv = -D/(m I) {:.1e}, Y1 = 1/(m g Tc^2 Gv) {:.1e}, Y2 = -1/(m g Gv) {:.1e}, Y1 = c_y/(I Gv) {:.1e}, \
         L {:.1e}, Gv per joint {:.1e}",
        worst[0], worst[1], worst[2], worst[3], worst[4], worst[5], worst[6], worst[7]
    );
    for (k, w) in worst.iter().enumerate() {
        assert!(*w < 1e-10, "identity {k}: {w:e}");
    }
}
