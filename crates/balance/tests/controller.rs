//! The controller: closed-loop eigenvalues (eqs. 27-30), the torques of eqs. 42-43 against the
//! plant's forward dynamics and against a dense solve of eq. 42, tracking in simulation, the
//! run-time switch of G and the y3 filter.

mod common;
use common::{Rng, close, random_g, random_robot, random_state};
use nalgebra::{Complex, DMatrix, DVector};
use planar_balance::{
    BalanceSystem, Controller, FeedForward, Gains, LowPass, Mapping, Poles, Reference, Settings, Workspace,
    Y1Dot, closed_loop_matrix, plant_gains,
};
use planar_multibody::{
    Data, ExternalForces, Model, Real, SimOptions, Simulation, aba, bias_forces, center_of_mass, crba,
    forward_kinematics_acc, models,
};

#[test]
fn pole_placement_puts_the_eigenvalues_where_asked() {
    let (y1, y2) = (26.1, -1.41);
    // eq. 30 in closed form
    let p = 7.0;
    let k = Gains::repeated_pole(p, y1, y2).unwrap();
    assert!(close(k.kdd, -4.0 * p, 1e-15) && close(k.kl, -4.0 * p.powi(3), 1e-15));
    assert!(close(k.kd, -6.0 * p * p + p.powi(4) * y2 / y1, 1e-15) && close(k.kq, -p.powi(4) / y1, 1e-15));
    // a fourfold root is ill-conditioned (error ~ eps^(1/4)); check it loosely, then distinct
    // poles tightly
    let ev = closed_loop_matrix(&k, y1, y2).complex_eigenvalues();
    for z in ev.iter() {
        assert!((z - Complex::new(-p, 0.0)).norm() < 1e-2 * p, "eigenvalue {z}");
    }
    let poles =
        [Complex::new(-3.0, 0.0), Complex::new(-5.0, 0.0), Complex::new(-2.0, 1.5), Complex::new(-2.0, -1.5)];
    for (y1, y2) in [(26.1, -1.41), (282.0, -15.0), (-4.0, 0.3)] {
        let k = Gains::from_polynomial(Poles::Four(poles).polynomial().unwrap(), y1, y2).unwrap();
        let ev = closed_loop_matrix(&k, y1, y2).complex_eigenvalues();
        for want in poles {
            let best = ev.iter().map(|z| (z - want).norm()).fold(Real::INFINITY, Real::min);
            assert!(best < 1e-8, "pole {want} missing from {ev:?}");
        }
    }
    // an arbitrary polynomial, eq. 28 term by term
    let c = [10.0, 40.0, 70.0, 50.0];
    let k = Gains::from_polynomial(c, y1, y2).unwrap();
    assert!(close(-k.kdd, c[0], 1e-15) && close(-(k.kd + k.kq * y2), c[1], 1e-12));
    assert!(close(-k.kl, c[2], 1e-15) && close(-k.kq * y1, c[3], 1e-12));
}

/// The acceleration of the centre of mass from the bodies' accelerations.
fn com_acceleration(model: &Model, data: &mut Data, q: &[Real], qd: &[Real], qdd: &[Real]) -> [Real; 2] {
    forward_kinematics_acc(model, data, q, qd, qdd).unwrap();
    let (mut m, mut f) = (0.0, [0.0; 2]);
    for k in 1..model.nb() {
        let i = model.inertias()[k];
        let c = i.com();
        let (a, v) = (data.a()[k], data.v()[k]);
        // classical acceleration of the body point c, in body coordinates
        let vp = [v.vx - v.w * c[1], v.vy + v.w * c[0]];
        let ap = [a.vx - a.w * c[1] - v.w * vp[1], a.vy + a.w * c[0] + v.w * vp[0]];
        let aw = data.x_world()[k].inv_rotate(ap);
        f[0] += i.m * aw[0];
        f[1] += i.m * aw[1];
        m += i.m;
    }
    [f[0] / m, f[1] / m]
}

/// The controller's torques and ground reaction, which it takes by linearity from one inverse
/// dynamics pass, against the RNEA of the user's model at its accelerations: the passive
/// support's torque is zero and the rest agree to 1e-12 of their scale (random trees with
/// prismatic joints, random G, identity G).
#[test]
fn torques_and_ground_reaction_match_the_rnea() {
    let mut rng = Rng(4242);
    for case in 0..30 {
        let n = 2 + rng.below(6);
        let model = random_robot(&mut rng, n, case % 2 == 0);
        let g = if case % 3 == 0 { DMatrix::identity(n - 1, n - 1) } else { random_g(&mut rng, n - 1) };
        let sys = BalanceSystem::new(&model, "s", Mapping::new(g).unwrap()).unwrap();
        let mut ctrl = Controller::new(sys, Settings::default()).unwrap();
        let (q, qd) = random_state(&mut rng, n);
        let mut r = Reference::zero(n - 1);
        r.y2 = [rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0), 0.0];
        for y in r.y3.iter_mut() {
            *y = [rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0)];
        }
        let out = ctrl.step(0.0, &q, &qd, &r).unwrap().clone();
        let mut data = Data::new(&model);
        let tau = planar_multibody::rnea(&model, &mut data, &q, &qd, &out.qdd, ExternalForces::None)
            .unwrap()
            .clone();
        let scale = 1.0 + tau.amax();
        assert!(tau[0].abs() < 1e-12 * scale, "case {case}: support torque {}", tau[0]);
        for i in 1..n {
            assert!(
                (tau[i] - out.tau[i]).abs() < 1e-12 * scale,
                "case {case}, tau[{i}] {} vs {}",
                tau[i],
                out.tau[i]
            );
        }
        let f = data.x_world()[1].inv_apply_force(&data.f()[1]);
        let fs = 1.0 + f.fx.abs().max(f.fy.abs());
        assert!((f.fx - out.ground.fx).abs() < 1e-12 * fs, "case {case}: fx {} vs {}", f.fx, out.ground.fx);
        assert!((f.fy - out.ground.fy).abs() < 1e-12 * fs, "case {case}: fy {} vs {}", f.fy, out.ground.fy);
    }
}

/// The controller's torques applied to the plant's forward dynamics (ABA) reproduce the commanded
/// accelerations, L triple-dot and y3 ddot.
#[test]
fn torques_reproduce_the_commanded_motion() {
    let mut rng = Rng(31337);
    for case in 0..40 {
        let n = 2 + rng.below(6);
        let model = random_robot(&mut rng, n, case % 2 == 0);
        let g = random_g(&mut rng, n - 1);
        let sys = BalanceSystem::new(&model, "s", Mapping::new(g.clone()).unwrap()).unwrap();
        let ff = [FeedForward::None, FeedForward::Ramp, FeedForward::Parabola, FeedForward::Paper][case % 4];
        let mut ctrl = Controller::new(sys, Settings { feedforward: ff, ..Default::default() }).unwrap();
        let (q, qd) = random_state(&mut rng, n);
        let mut r = Reference::zero(n - 1);
        r.y2 =
            [rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0), rng.uniform(-5.0, 5.0)];
        for y in r.y3.iter_mut() {
            *y = [rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0)];
        }
        let out = ctrl.step(0.0, &q, &qd, &r).unwrap().clone();
        let mut data = Data::new(&model);
        let qdd = aba(&model, &mut data, &q, &qd, &out.tau, ExternalForces::None).unwrap().clone();
        for i in 0..n {
            assert!(close(qdd[i], out.qdd[i], 1e-9), "qdd[{i}] {} vs {}", qdd[i], out.qdd[i]);
        }
        // ydd = G^-1 qdd_a: ydd3 is the PD command, ydd2 what eq. 42 chose
        let ginv = g.clone().try_inverse().unwrap();
        let ydd = &ginv * DVector::from_column_slice(&qdd.as_slice()[1..]);
        let pg = ctrl.plant_gains().clone();
        for j in 1..n - 1 {
            let want =
                r.y3[j - 1][2] + 28.0 * (r.y3[j - 1][1] - pg.yd[j]) + 196.0 * (r.y3[j - 1][0] - pg.y[j]);
            assert!(close(ydd[j], want, 1e-9), "ydd3 {} vs {want}", ydd[j]);
        }
        assert!(close(ydd[0], out.ydd[0], 1e-9));
        // L ddd = -m g c_x ddot (eq. 4), with c ddot summed from the bodies' classical
        // accelerations (forward kinematics at the ABA accelerations)
        let cdd = com_acceleration(&model, &mut data, &q, &qd, qdd.as_slice());
        let lddd = -pg.mass * 9.81 * cdd[0];
        assert!(close(lddd, out.l_ddd, 1e-9), "Lddd {lddd} vs {}", out.l_ddd);
        // the ground reaction: horizontal tau_0, vertical m (c_y ddot + g), no moment at a pin
        assert!(close(out.ground.fx, out.tau0, 1e-9));
        assert!(close(out.ground.fx, pg.mass * cdd[0], 1e-9));
        assert!(close(out.ground.fy, pg.mass * (cdd[1] + 9.81), 1e-9));
        assert!(out.ground.moment.abs() < 1e-9 * (1.0 + out.tau.iter().map(|t| t.abs()).sum::<Real>()));
        assert_eq!(out.tau[0], 0.0);
    }
}

/// Eq. 42 assembled densely from the full inertia matrix and bias vector in y coordinates and
/// solved by LU gives the same u, qdd1 and ydd2 (and eq. 33 for the double pendulum).
#[test]
fn matches_a_dense_solve_of_eq_42() {
    let mut rng = Rng(5);
    for _ in 0..30 {
        let n = 2 + rng.below(5);
        let model = random_robot(&mut rng, n, true);
        let g = random_g(&mut rng, n - 1);
        let sys = BalanceSystem::new(&model, "s", Mapping::new(g.clone()).unwrap()).unwrap();
        let aug = sys.augmented_model().clone();
        let mut ctrl = Controller::new(sys, Settings::default()).unwrap();
        let (q, qd) = random_state(&mut rng, n);
        let mut r = Reference::zero(n - 1);
        r.y2 = [0.2, 0.1, -0.3, 1.0];
        for y in r.y3.iter_mut() {
            *y = [0.1, -0.2, 0.3];
        }
        let out = ctrl.step(0.0, &q, &qd, &r).unwrap().clone();
        let mut data = Data::new(&aug);
        let mut qa = vec![0.0];
        qa.extend_from_slice(&q);
        let mut qda = vec![0.0];
        qda.extend_from_slice(&qd);
        let h = crba(&aug, &mut data, &qa).unwrap().clone();
        let c = bias_forces(&aug, &mut data, &qa, &qda, ExternalForces::None).unwrap().clone();
        let na = n - 1;
        let mut t = DMatrix::zeros(n + 1, n + 1);
        t[(0, 0)] = 1.0;
        t[(1, 1)] = 1.0;
        t.view_mut((2, 2), (na, na)).copy_from(&g);
        let hy = t.transpose() * &h * &t;
        let cy = t.transpose() * &c;
        // unknowns [u2, u3 (na-1), qdd1, ydd2]; rows 0..=n
        let mut a = DMatrix::zeros(n + 1, n + 1);
        let mut b = DVector::zeros(n + 1);
        let ydd3: Vec<Real> = out.ydd[1..].to_vec();
        for row in 0..=n {
            if row >= 2 {
                a[(row, row - 2)] = -1.0;
            }
            a[(row, na)] = hy[(row, 1)];
            a[(row, na + 1)] = hy[(row, 2)];
            let mut rhs = -cy[row];
            for (k, y) in ydd3.iter().enumerate() {
                rhs -= hy[(row, 3 + k)] * y;
            }
            if row == 0 {
                rhs -= out.l_ddd / 9.81;
            }
            b[row] = rhs;
        }
        let x = a.lu().solve(&b).unwrap();
        for k in 0..na {
            assert!(close(x[k], out.u[k], 1e-9), "u[{k}] {} vs {}", x[k], out.u[k]);
        }
        assert!(close(x[na], out.qdd[0], 1e-9) && close(x[na + 1], out.ydd[0], 1e-9));
    }
}

/// Simulated with the plant, the controller tracks a ramp exactly in steady state with eq. 31
/// and lags without feed-forward (section 3).
#[test]
fn ramp_tracking_with_and_without_feedforward() {
    let model = models::double_pendulum();
    let speed = 0.2;
    let run = |ff: FeedForward| {
        let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
        let mut ctrl = Controller::new(sys, Settings { feedforward: ff, ..Default::default() }).unwrap();
        let mut r = Reference::zero(1);
        let opts = SimOptions { dt: 2e-3, saturate: false, ..Default::default() };
        let steps = 2500;
        let trace = Simulation::new(&model)
            .options(opts)
            .steps(steps)
            .control(|t, q, qd, tau| {
                r.y2 = [speed * t, speed, 0.0, 0.0];
                ctrl.control(t, q, qd, &r, tau).unwrap();
            })
            .run(&[0.0, 0.0], &[0.0, 0.0])
            .unwrap();
        let k = trace.len() - 1;
        let t = trace.t[k];
        trace.q_at(k)[1] - speed * t
    };
    let err_ramp = run(FeedForward::Ramp);
    let err_parabola = run(FeedForward::Parabola);
    let err_none = run(FeedForward::None);
    eprintln!(
        "ramp 0.2 rad/s after 5 s: error {err_none:.3e} rad (none), {err_ramp:.1e} (eq. 31), {err_parabola:.1e} (eqs. 31, 32)"
    );
    // the lag without feed-forward is the ramp's speed times the loop's velocity-error time
    assert!(err_none.abs() > 0.05, "ramp error without feed-forward: {err_none}");
    // eq. 31 is exact for a constant Y1; Y1 drifts as q2 moves by 1 rad, which eq. 32's
    // dY1/dt term accounts for
    assert!(err_ramp.abs() < 0.01 * err_none.abs(), "ramp error with eq. 31: {err_ramp}");
    assert!(err_parabola.abs() < 0.2 * err_ramp.abs(), "ramp error with eqs. 31, 32: {err_parabola}");
}

/// The paper's section 5 in brief: the triple pendulum steps y2 by 0.3 rad while y3 is held,
/// then G is redefined; it stays balanced and converges.
#[test]
fn step_then_switch_g_keeps_balance() {
    let model = models::triple_pendulum();
    let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
    let mut ctrl = Controller::new(sys, Settings::default()).unwrap();
    let mut r = Reference::zero(2);
    let opts = SimOptions { dt: 1e-3, saturate: false, ..Default::default() };
    let g_new = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0, 1.0]);
    let mut switched = false;
    let trace = Simulation::new(&model)
        .options(opts)
        .steps(6000)
        .control(|t, q, qd, tau| {
            if t >= 3.0 && !switched {
                ctrl.set_mapping(&g_new).unwrap();
                switched = true;
            }
            r.y2 = [0.3, 0.0, 0.0, 0.0];
            // before the switch y3 = q3 = 0; after it y3 = q2 + q3, held at 0.3
            r.y3[0] = [if switched { 0.3 } else { 0.0 }, 0.0, 0.0];
            ctrl.control(t, q, qd, &r, tau).unwrap();
        })
        .run(&[0.0; 3], &[0.0; 3])
        .unwrap();
    let k3 = trace.t.iter().position(|&t| t >= 2.999).unwrap();
    let q = trace.q_at(k3);
    assert!((q[1] - 0.3).abs() < 1e-3 && q[2].abs() < 1e-3, "at 3 s: {q:?}");
    let q = trace.q_at(trace.len() - 1);
    // after the switch: y2 = q2 -> 0.3 and y3 = q2 + q3 -> 0.3, i.e. q3 -> 0; balanced
    assert!((q[1] - 0.3).abs() < 1e-3 && q[2].abs() < 1e-3, "at 6 s: {q:?}");
    let mut data = Data::new(&model);
    assert!(center_of_mass(&model, &mut data, q).unwrap()[0].abs() < 1e-4);
}

#[test]
fn filter_holds_within_a_sample_and_advances_exactly() {
    let model = models::triple_pendulum();
    let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
    let lp = LowPass { time_constant: 0.05, sample_period: 0.01 };
    let mut ctrl = Controller::new(sys, Settings { y3_filter: Some(lp), ..Default::default() }).unwrap();
    let r = Reference::zero(2);
    let q = [0.05, 0.1, -0.2];
    let qd0 = [0.0, 0.0, 0.0];
    let qd1 = [0.1, -0.3, 0.8];
    let s0 = ctrl.step(0.0, &q, &qd0, &r).unwrap().y3_signal;
    assert_eq!(s0, 0.0);
    // same sample: held, whatever the state of an intermediate integrator stage
    let s_mid = ctrl.step(0.005, &q, &qd1, &r).unwrap().y3_signal;
    assert_eq!(s_mid, s0);
    let raw = ctrl.plant_gains().y3_y3dot;
    assert!(raw.abs() > 1e-3);
    let s1 = ctrl.step(0.01, &q, &qd1, &r).unwrap().y3_signal;
    let want = (1.0 - (-0.01f64 / 0.05).exp()) * raw;
    assert!(close(s1, want, 1e-12));
    let s1b = ctrl.step(0.015, &q, &qd1, &r).unwrap().y3_signal;
    assert_eq!(s1b, s1);
}

#[test]
fn diagnostics_report_effort_limits_and_lift_off() {
    // a double pendulum whose joint 2 can give 0.01 N m only
    let mut b = planar_multibody::ModelBuilder::new();
    b.add_body(
        "link1",
        "world",
        planar_multibody::JointSpec::revolute("q1"),
        planar_multibody::Inertia::point_mass(0.7, [0.0, 0.2]),
    )
    .unwrap();
    b.add_body(
        "link2",
        "link1",
        planar_multibody::JointSpec::revolute("q2").at(0.0, 0.2).effort_limit(0.01),
        planar_multibody::Inertia::point_mass(0.8, [0.0, 0.25]),
    )
    .unwrap();
    let model = b.build().unwrap();
    let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
    let mut ctrl = Controller::new(sys, Settings { friction: Some(0.01), ..Default::default() }).unwrap();
    let out = ctrl.step(0.0, &[0.01, 0.0], &[0.0, 0.0], &Reference::zero(1)).unwrap();
    assert!(out.diagnostics.effort_exceeded[1] && !out.diagnostics.effort_exceeded[0]);
    assert!(!out.diagnostics.lifts_off && out.ground.fy > 0.0);
    assert!(close(out.ground.friction_needed, out.ground.fx.abs() / out.ground.fy, 1e-14));
    assert!(out.diagnostics.slips == (out.ground.friction_needed > 0.01));
    // started off balance with a zero command, the recovery pulls the support off the ground
    let out = ctrl.step(0.0, &[0.1, 0.2], &[0.0, 0.0], &Reference::zero(1)).unwrap();
    assert!(out.diagnostics.lifts_off && out.ground.fy < 0.0);
    // whipped around fast at the top, the pendulum pulls itself off the ground
    let out = ctrl.step(0.0, &[0.0, 0.0], &[12.0, 0.0], &Reference::zero(1)).unwrap();
    assert!(out.diagnostics.lifts_off && out.ground.fy < 0.0 && out.ground.friction_needed.is_infinite());
    assert!(out.diagnostics.any());
}

/// The coefficients `[a3, a2, a1, a0]` of `det(lambda I - A)` by the Faddeev-LeVerrier
/// recursion (independent of eq. 28's algebra and of any eigenvalue solver).
fn characteristic_polynomial(a: &nalgebra::Matrix4<Real>) -> [Real; 4] {
    let id = nalgebra::Matrix4::<Real>::identity();
    let mut m = nalgebra::Matrix4::<Real>::zeros();
    let mut c = [0.0; 5];
    c[0] = 1.0;
    for k in 1..=4 {
        m = a * m + id * c[k - 1];
        c[k] = -(a * m).trace() / k as Real;
    }
    [c[1], c[2], c[3], c[4]]
}

/// Eq. 30 makes the closed-loop matrix of eq. 27 have exactly the characteristic polynomial
/// `(lambda + p)^4` (eq. 29), for plants with the paper's Y1, Y2 and at random states of random
/// robots; and the eigenvalues of the matrix sit at the placed poles.
#[test]
fn closed_loop_polynomial_is_the_placed_one() {
    let mut rng = Rng(2718);
    let mut worst_coeff: Real = 0.0;
    let mut worst_distinct: Real = 0.0;
    let mut worst_repeated: Real = 0.0;
    for case in 0..40 {
        let n = 2 + rng.below(6);
        let model = random_robot(&mut rng, n, case % 2 == 0);
        let sys = BalanceSystem::new(&model, "s", Mapping::new(random_g(&mut rng, n - 1)).unwrap()).unwrap();
        let mut ws = Workspace::new(&sys);
        let (q, qd) = random_state(&mut rng, n);
        let pg = plant_gains(&sys, &mut ws, &q, &qd).unwrap().clone();
        let p = rng.uniform(2.0, 12.0);
        let k = Gains::repeated_pole(p, pg.y1, pg.y2).unwrap();
        let a = closed_loop_matrix(&k, pg.y1, pg.y2);
        let c = characteristic_polynomial(&a);
        let want = [4.0 * p, 6.0 * p * p, 4.0 * p.powi(3), p.powi(4)];
        for i in 0..4 {
            let err = (c[i] - want[i]).abs() / want[i];
            worst_coeff = worst_coeff.max(err);
            assert!(err < 1e-10, "coefficient {i}: {} vs {}", c[i], want[i]);
        }
        for z in a.complex_eigenvalues().iter() {
            worst_repeated = worst_repeated.max((z - Complex::new(-p, 0.0)).norm() / p);
        }
        // four distinct poles, a complex pair among them
        let (re, im) = (rng.uniform(1.0, 6.0), rng.uniform(0.5, 4.0));
        let poles = [
            Complex::new(-rng.uniform(1.0, 4.0), 0.0),
            Complex::new(-rng.uniform(5.0, 9.0), 0.0),
            Complex::new(-re, im),
            Complex::new(-re, -im),
        ];
        let k = Gains::from_polynomial(Poles::Four(poles).polynomial().unwrap(), pg.y1, pg.y2).unwrap();
        let ev = closed_loop_matrix(&k, pg.y1, pg.y2).complex_eigenvalues();
        for want in poles {
            let best = ev.iter().map(|z| (z - want).norm()).fold(Real::INFINITY, Real::min);
            worst_distinct = worst_distinct.max(best / want.norm());
            assert!(best < 1e-8 * want.norm(), "pole {want} missing from {ev:?}");
        }
    }
    // a fourfold root moves by eps^(1/4) under rounding: the eigenvalues are near, not at, -p
    assert!(worst_repeated < 1e-3, "fourfold pole off by {worst_repeated:e} p");
    eprintln!(
        "eq. 27: polynomial coefficients within {worst_coeff:.1e} (relative); eigenvalues within \
         {worst_distinct:.1e} (distinct poles), {worst_repeated:.1e} p (fourfold pole)"
    );
}

/// The feed-forward options (eqs. 31, 32, 41 and section 5's `Lc ddot`), `dY1/dt` exact or
/// neglected, and user-chosen y3 poles, each as it enters eq. 26 and the y3 law.
#[test]
fn feedforward_options_and_y3_poles() {
    let mut rng = Rng(1618);
    for case in 0..24 {
        let n = 3 + rng.below(4);
        let model = random_robot(&mut rng, n, false);
        let g = random_g(&mut rng, n - 1);
        let (q, qd) = random_state(&mut rng, n);
        let mut r = Reference::zero(n - 1);
        r.y2 =
            [rng.uniform(-0.3, 0.3), rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0), rng.uniform(-5.0, 5.0)];
        for y in r.y3.iter_mut() {
            *y = [rng.uniform(-0.3, 0.3), rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0)];
        }
        let y3_poles = [rng.uniform(5.0, 20.0), rng.uniform(5.0, 20.0)];
        let y1_dot = if case % 2 == 0 { Y1Dot::Exact } else { Y1Dot::Neglect };
        let mut outs = Vec::new();
        for ff in [FeedForward::None, FeedForward::Ramp, FeedForward::Parabola, FeedForward::Paper] {
            let sys = BalanceSystem::new(&model, "s", Mapping::new(g.clone()).unwrap()).unwrap();
            let settings = Settings { feedforward: ff, y1_dot, y3_poles, ..Default::default() };
            let mut ctrl = Controller::new(sys, settings).unwrap();
            let out = ctrl.step(0.0, &q, &qd, &r).unwrap().clone();
            let pg = ctrl.plant_gains().clone();
            let y1 = pg.y1;
            let y1d = if y1_dot == Y1Dot::Exact { pg.y1_dot } else { 0.0 };
            let [_, v, a, j] = r.y2;
            let want = match ff {
                FeedForward::None => [0.0; 3],
                FeedForward::Ramp => [v / y1, 0.0, 0.0],
                FeedForward::Parabola => [v / y1, a / y1 - y1d / y1 * (v / y1), 0.0],
                FeedForward::Paper => {
                    let lc = (v + pg.y3_y3dot) / y1;
                    [lc, a / y1 - y1d / y1 * lc, j / y1]
                }
            };
            for i in 0..3 {
                assert!(
                    close(out.l_ref[i], want[i], 1e-12),
                    "{ff:?} Lc[{i}] {} vs {}",
                    out.l_ref[i],
                    want[i]
                );
            }
            // eq. 26 with these references
            let k = out.gains;
            let lddd = k.kdd * (pg.l_ddot - want[2])
                + k.kd * (pg.l_dot - want[1])
                + k.kl * (pg.l - want[0])
                + k.kq * (pg.y[0] - r.y2[0]);
            assert!(close(out.l_ddd, lddd, 1e-12));
            // the y3 law with the user's poles, through the forward dynamics
            let qdd =
                aba(&model, &mut Data::new(&model), &q, &qd, &out.tau, ExternalForces::None).unwrap().clone();
            let ginv = g.clone().try_inverse().unwrap();
            let ydd = &ginv * DVector::from_column_slice(&qdd.as_slice()[1..]);
            let (kv, kp) = (y3_poles[0] + y3_poles[1], y3_poles[0] * y3_poles[1]);
            for jj in 1..n - 1 {
                let y = r.y3[jj - 1];
                let want = y[2] + kv * (y[1] - pg.yd[jj]) + kp * (y[0] - pg.y[jj]);
                assert!(close(ydd[jj], want, 1e-9), "ydd3 {} vs {want}", ydd[jj]);
            }
            outs.push(out);
        }
        // the options differ where they should: dY1/dt only through eq. 32, Y3 only through eq. 41
        assert!(outs[0].l_ddd != outs[1].l_ddd && outs[1].l_ddd != outs[2].l_ddd);
        assert!(outs[2].l_ref[0] != outs[3].l_ref[0]);
    }
    // with a constant commanded velocity and dY1/dt neglected, eq. 32 adds nothing to eq. 31
    let model = models::triple_pendulum();
    let mut r = Reference::zero(2);
    r.y2 = [0.1, 0.4, 0.0, 0.0];
    let run = |ff: FeedForward, y1_dot: Y1Dot| {
        let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
        let mut ctrl =
            Controller::new(sys, Settings { feedforward: ff, y1_dot, ..Default::default() }).unwrap();
        ctrl.step(0.0, &[0.05, 0.2, -0.3], &[0.1, 0.5, -0.2], &r).unwrap().clone()
    };
    let ramp = run(FeedForward::Ramp, Y1Dot::Exact);
    assert_eq!(run(FeedForward::Parabola, Y1Dot::Neglect).tau, ramp.tau);
    assert!(run(FeedForward::Parabola, Y1Dot::Exact).tau != ramp.tau);
}

/// Section 4 and fig. 5: a ramp of y3 disturbs y2 through `Y3 yd3` only; eq. 41 compensates it,
/// so that in the middle of the ramp y2 stays near its command, where eqs. 31-32 alone let it
/// drift to a steady offset.
#[test]
fn y3_ramp_is_compensated_by_eq_41() {
    let model = models::triple_pendulum();
    let run = |ff: FeedForward| {
        let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
        let mut ctrl = Controller::new(sys, Settings { feedforward: ff, ..Default::default() }).unwrap();
        let mut r = Reference::zero(2);
        let opts = SimOptions { dt: 1e-3, saturate: false, ..Default::default() };
        let trace = Simulation::new(&model)
            .options(opts)
            .steps(3000)
            .control(|t, q, qd, tau| {
                // y3 = q3 ramps 0 -> 1 over 0.5-2.5 s, y2 = q2 is held at 0
                let (p, v) = if t < 0.5 {
                    (0.0, 0.0)
                } else if t < 2.5 {
                    (0.5 * (t - 0.5), 0.5)
                } else {
                    (1.0, 0.0)
                };
                r.y3[0] = [p, v, 0.0];
                ctrl.control(t, q, qd, &r, tau).unwrap();
            })
            .run(&[0.0; 3], &[0.0; 3])
            .unwrap();
        // the largest |y2| over the middle of the ramp
        (0..trace.len())
            .filter(|&k| trace.t[k] >= 1.5 && trace.t[k] <= 2.4)
            .map(|k| trace.q_at(k)[1].abs())
            .fold(0.0, Real::max)
    };
    let compensated = run(FeedForward::Paper);
    let uncompensated = run(FeedForward::Parabola);
    eprintln!("y3 ramp: mid-ramp |y2| {compensated:.2e} rad with eq. 41, {uncompensated:.2e} rad without");
    assert!(uncompensated > 1e-3, "the ramp of y3 hardly disturbs y2: {uncompensated}");
    assert!(compensated < 0.1 * uncompensated, "eq. 41: {compensated} vs {uncompensated}");
}

/// The worked example of docs/balance.md runs as printed: the double pendulum, started 0.05 rad
/// off balance, follows a ramp of q2 to 0.3 rad over 3 s and ends balanced.
#[test]
fn docs_worked_example_balances() {
    let model = models::double_pendulum();
    let system = BalanceSystem::with_identity(&model, "q1").unwrap();
    let mut ctrl = Controller::new(system, Settings::default()).unwrap();
    let mut r = Reference::zero(1);
    let trace = Simulation::new(&model)
        .options(SimOptions::default())
        .steps(3000)
        .control(|t, q, qd, tau| {
            r.y2 = [0.3 * (t / 3.0).min(1.0), if t < 3.0 { 0.1 } else { 0.0 }, 0.0, 0.0];
            ctrl.control(t, q, qd, &r, tau).expect("balanceable");
        })
        .run(&[0.05, 0.0], &[0.0; 2])
        .unwrap();
    let k = trace.len() - 1;
    let (t, q) = (trace.t[k], trace.q_at(k));
    assert!((q[1] - 0.1 * t).abs() < 1e-3, "q2 = {} at t = {t} (command {})", q[1], 0.1 * t);
    // at the end of the ramp, balanced: the centre of mass over the support
    let c = center_of_mass(&model, &mut Data::new(&model), q).unwrap();
    eprintln!("docs example at t = {t} s: q2 = {:.6} rad, c_x = {:.1e} m", q[1], c[0]);
    assert!(c[0].abs() < 1e-4, "c_x = {}", c[0]);
}

/// Switching G while running (section 5 at 13.5 s): the command re-expressed in the new
/// coordinates (`Reference::remapped`) is the same joint motion; at a balanced rest state held by
/// its command the controller asks for the same torques (no motion) before and after the switch;
/// a rejected G changes nothing; the Y3 filter restarts in the new coordinates.
#[test]
fn switching_g_keeps_commands_and_state_consistent() {
    let mut rng = Rng(1357);
    for _ in 0..20 {
        let n = 2 + rng.below(5);
        let from = Mapping::new(random_g(&mut rng, n)).unwrap();
        let to = Mapping::new(random_g(&mut rng, n)).unwrap();
        let mut r = Reference::zero(n);
        r.y2 =
            [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        for y in r.y3.iter_mut() {
            *y = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        }
        let r2 = r.remapped(&from, &to).unwrap();
        for d in 0..3 {
            let y = DVector::from_fn(n, |j, _| if j == 0 { r.y2[d] } else { r.y3[j - 1][d] });
            let y2 = DVector::from_fn(n, |j, _| if j == 0 { r2.y2[d] } else { r2.y3[j - 1][d] });
            let (qa, qa2) = (from.g() * y, to.g() * y2);
            assert!((qa - qa2).norm() < 1e-12, "derivative {d}");
        }
        assert!(r.remapped(&from, &Mapping::identity(n + 1).unwrap()).is_err());
    }
    // the paper's pose at 13.5 s: q2 = 0, q3 = 1.5, balanced at rest
    let model = models::triple_pendulum();
    let mut data = Data::new(&model);
    let q = [common::balanced_q1(&model, 0.0, 1.5), 0.0, 1.5];
    let zero = [0.0; 3];
    let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
    let old = sys.mapping().clone();
    let mut y = vec![0.0; 2];
    sys.y_from_q(&q, &mut y).unwrap();
    let mut ctrl = Controller::new(sys, Settings::default()).unwrap();
    let r = Reference::hold(&y);
    let before = ctrl.step(0.0, &q, &zero, &r).unwrap().clone();
    // the torques hold the pose against gravity: qdd = 0
    let hold =
        planar_multibody::rnea(&model, &mut data, &q, &zero, &zero, ExternalForces::None).unwrap().clone();
    for i in 0..3 {
        assert!(
            before.qdd[i].abs() < 1e-9 && (before.tau[i] - if i == 0 { 0.0 } else { hold[i] }).abs() < 1e-9
        );
    }
    // a singular G is refused and nothing changes
    assert!(ctrl.set_mapping(&DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0])).is_err());
    assert_eq!(ctrl.step(0.0, &q, &zero, &r).unwrap().tau, before.tau);
    // the switch, the command re-expressed: y2 = q2 = 0, y3 = q2 + q3 = 1.5
    let g_new = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0, 1.0]);
    ctrl.set_mapping(&g_new).unwrap();
    let r_new = r.remapped(&old, ctrl.mapping()).unwrap();
    let mut y_new = vec![0.0; 2];
    ctrl.system().y_from_q(&q, &mut y_new).unwrap();
    assert!((y_new[0] - 0.0).abs() < 1e-15 && (y_new[1] - 1.5).abs() < 1e-15);
    assert_eq!(r_new, Reference::hold(&y_new));
    let after = ctrl.step(0.001, &q, &zero, &r_new).unwrap().clone();
    for i in 0..3 {
        assert!(after.qdd[i].abs() < 1e-9 && (after.tau[i] - before.tau[i]).abs() < 1e-9);
    }
    // the plant gains are those of the new y2 (Y1 jumps from about 30 to about 280)
    let pg = ctrl.plant_gains();
    assert!(pg.y1 > 200.0 && (pg.gv - (pg.gv_joints[0] - pg.gv_joints[1])).abs() < 1e-12);
    // the Y3 filter restarts from the first value in the new coordinates
    let lp = LowPass { time_constant: 0.05, sample_period: 0.01 };
    let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
    let mut ctrl = Controller::new(sys, Settings { y3_filter: Some(lp), ..Default::default() }).unwrap();
    let qd = [0.1, -0.3, 0.8];
    ctrl.step(0.0, &q, &qd, &Reference::hold(&y)).unwrap();
    ctrl.set_mapping(&g_new).unwrap();
    let s = ctrl.step(0.005, &q, &qd, &r_new).unwrap().y3_signal;
    let raw = ctrl.plant_gains().y3_y3dot;
    assert!(raw.abs() > 1e-3 && s == raw);
}
