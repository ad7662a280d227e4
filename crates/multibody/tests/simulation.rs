//! Simulation: energy conservation of the passive triple pendulum under RK4 and its fourth
//! order, semi-implicit Euler's first order and exact discrete solution, the control callback
//! at every stage, external forces, damping and saturation against closed forms, both
//! solvers, the CSV trace and its limit events, input checks.

mod common;

use planar_multibody::*;

/// Largest |E(t) - E(0)| over every sample of a passive RK4 run of the triple pendulum.
fn rk4_energy_error(q0: [f64; 3], qd0: [f64; 3], dt: f64, seconds: f64, solver: Solver) -> (f64, f64, Trace) {
    let model = models::triple_pendulum();
    let mut data = Data::new(&model);
    let e0 = total_energy(&model, &mut data, &q0, &qd0).unwrap();
    let opts = SimOptions { dt, integrator: Integrator::Rk4, solver, ..Default::default() };
    let steps = (seconds / dt).round() as usize;
    let trace = simulate(&model, &q0, &qd0, steps, opts).unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..trace.len() {
        let e = total_energy(&model, &mut data, trace.q_at(k), trace.qd_at(k)).unwrap();
        worst = worst.max((e - e0).abs());
    }
    (e0, worst, trace)
}

/// The swinging state of the energy tests: released from 0.8 rad off the hanging equilibrium
/// with the middle joint bent and moving.
const SWING: ([f64; 3], [f64; 3]) = ([std::f64::consts::PI - 0.8, 0.3, -0.2], [0.0, 0.5, 0.0]);

/// The passive triple pendulum under RK4 at 1 kHz for 10 s keeps its energy to a relative
/// drift below 1e-8 of |E(0)| at every sample, with either forward-dynamics solver (measured:
/// 7.7e-11).
#[test]
fn passive_triple_pendulum_conserves_energy() {
    for solver in [Solver::Aba, Solver::Crba] {
        let (e0, worst, trace) = rk4_energy_error(SWING.0, SWING.1, 1e-3, 10.0, solver);
        let k = trace.len() - 1;
        assert_eq!(trace.len(), 10_001);
        assert!((trace.t[k] - 10.0).abs() < 1e-9);
        let rel = worst / e0.abs();
        eprintln!("{solver:?}: relative energy drift over 10 s at 1 kHz: {rel:e}");
        assert!(rel < 1e-8, "{solver:?}: relative energy drift {rel:e}");
        // and it really moved: the middle joint swings, the first passes through large angles
        let spread = (0..trace.len()).map(|k| trace.q_at(k)[1]).fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(spread > 0.5, "{spread}");
    }
}

/// RK4 is fourth order: halving the step divides the energy error by about 2^4 (measured
/// 14.6 from 2 ms to 1 ms), far from the factor 2 of a first-order method.
#[test]
fn rk4_energy_error_is_fourth_order() {
    let (_, e2, _) = rk4_energy_error(SWING.0, SWING.1, 2e-3, 4.0, Solver::Aba);
    let (_, e1, _) = rk4_energy_error(SWING.0, SWING.1, 1e-3, 4.0, Solver::Aba);
    let ratio = e2 / e1;
    assert!(ratio > 10.0 && ratio < 40.0, "{e2:e} / {e1:e} = {ratio}");
}

/// Semi-implicit Euler on a harmonic (small-angle) pendulum: bounded energy error of order dt.
#[test]
fn semi_implicit_euler_is_first_order_and_bounded() {
    let model = models::triple_pendulum();
    let q0 = [std::f64::consts::PI - 0.1, 0.0, 0.0];
    let mut data = Data::new(&model);
    let e0 = total_energy(&model, &mut data, &q0, &[0.0; 3]).unwrap();
    let mut errs = Vec::new();
    for dt in [1e-3, 5e-4] {
        let opts = SimOptions { dt, integrator: Integrator::SemiImplicitEuler, ..Default::default() };
        let steps = (2.0 / dt) as usize;
        let tr = simulate(&model, &q0, &[0.0; 3], steps, opts).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..tr.len() {
            worst = worst.max((total_energy(&model, &mut data, tr.q_at(k), tr.qd_at(k)).unwrap() - e0).abs());
        }
        errs.push(worst);
    }
    // halving dt roughly halves the error
    let ratio = errs[0] / errs[1];
    assert!(ratio > 1.6 && ratio < 2.5, "{errs:?}");
}

/// A damped pendulum loses energy at the rate d * qd^2; saturation clamps the effort.
#[test]
fn damping_and_saturation() {
    let mut b = ModelBuilder::new();
    b.add_body(
        "l",
        "world",
        JointSpec::revolute("j").damping(0.2).effort_limit(0.5),
        Inertia::new(1.0, [0.0, -0.5], 0.01),
    )
    .unwrap();
    let model = b.build().unwrap();
    let opts = SimOptions { dt: 1e-3, ..Default::default() };
    let tr = Simulation::new(&model)
        .options(opts)
        .steps(5000)
        .control(|_, _, _, tau| tau[0] = 3.0)
        .run(&[1.0], &[0.0])
        .unwrap();
    assert!(tr.tau.iter().all(|&t| (t - 0.5).abs() < 1e-15));
    // with damping and no effort, the energy decreases monotonically
    let tr = simulate(&model, &[1.0], &[0.0], 5000, opts).unwrap();
    let mut data = Data::new(&model);
    let mut last = f64::INFINITY;
    for k in (0..tr.len()).step_by(10) {
        let e = total_energy(&model, &mut data, tr.q_at(k), tr.qd_at(k)).unwrap();
        assert!(e <= last + 1e-12);
        last = e;
    }
    // energy balance: E(0) - E(T) = integral of d qd^2 dt (trapezoid)
    let e0 = total_energy(&model, &mut data, tr.q_at(0), tr.qd_at(0)).unwrap();
    let n = tr.len() - 1;
    let e1 = total_energy(&model, &mut data, tr.q_at(n), tr.qd_at(n)).unwrap();
    let mut dissipated = 0.0;
    for k in 0..n {
        let a = tr.qd_at(k)[0];
        let b = tr.qd_at(k + 1)[0];
        dissipated += 0.2 * 0.5 * (a * a + b * b) * (tr.t[k + 1] - tr.t[k]);
    }
    assert!(((e0 - e1) - dissipated).abs() < 1e-4 * dissipated, "{} vs {dissipated}", e0 - e1);
}

/// A horizontal world-frame force at the tip whose moment about the support cancels gravity's
/// leaves joint 1 with no torque to supply (the other joints still hold their links).
#[test]
fn external_force_balances_gravity() {
    let model = models::triple_pendulum();
    let q = [0.3, 0.0, 0.0];
    let mut data = Data::new(&model);
    forward_kinematics(&model, &mut data, &q).unwrap();
    let g = gravity_torques(&model, &mut data, &q).unwrap().clone();
    let tip = model.frame_id("tip").unwrap();
    let (p, _) = frame_pose(&model, &data, tip);
    // the moment of (f, 0) at p about the support is -p_y f; it must supply g[0]
    let f_tip = Force::at_point(p, [-g[0] / p[1], 0.0]);
    let mut fext = vec![Force::ZERO; 3];
    fext[2] = f_tip;
    let tau = rnea(&model, &mut data, &q, &[0.0; 3], &[0.0; 3], ExternalForces::World(&fext)).unwrap();
    assert!(tau[0].abs() < 1e-12, "{}", tau[0]);
}

#[test]
fn trace_writes_csv_with_header() {
    let model = models::triple_pendulum();
    let tr = simulate(&model, &[0.1, 0.0, 0.0], &[0.0; 3], 10, SimOptions::default()).unwrap();
    let mut buf = Vec::new();
    tr.write_csv(&mut buf).unwrap();
    let s = String::from_utf8(buf).unwrap();
    let mut lines = s.lines();
    assert_eq!(lines.next().unwrap(), "t,q_q1,q_q2,q_q3,qd_q1,qd_q2,qd_q3,tau_q1,tau_q2,tau_q3");
    assert_eq!(lines.count(), 11);
}

#[test]
fn nan_state_is_an_error_not_a_nan() {
    let model = models::triple_pendulum();
    let mut data = Data::new(&model);
    let e = aba(&model, &mut data, &[f64::NAN, 0.0, 0.0], &[0.0; 3], &[0.0; 3], ExternalForces::None)
        .unwrap_err();
    assert!(matches!(e, Error::NonFinite { what: "q", .. }), "{e}");
    let e = rnea(&model, &mut data, &[0.0; 2], &[0.0; 3], &[0.0; 3], ExternalForces::None).unwrap_err();
    assert_eq!(e, Error::SizeMismatch { what: "q", expected: 3, got: 2 });
    let r = Simulation::new(&model)
        .options(SimOptions::default())
        .steps(10)
        .control(|_, _, _, t| t[0] = f64::NAN)
        .run(&[0.0; 3], &[0.0; 3]);
    assert!(matches!(r, Err(Error::Diverged { what: "control effort", .. })));
}

/// A point mass on a horizontal slider (gravity is along -y, so it does not act on x): the
/// closed forms of the tests below.
fn slider(m: f64, damping: f64, effort: f64) -> Model {
    let mut b = ModelBuilder::new();
    b.add_body(
        "cart",
        "world",
        JointSpec::prismatic("x", [1.0, 0.0]).damping(damping).effort_limit(effort),
        Inertia::new(m, [0.0, 0.1], 0.01),
    )
    .unwrap();
    b.build().unwrap()
}

/// The control callback gets every RK4 stage's time and state: `tau = sin t` gives
/// `x = (t - sin t) / m` (a callback that saw the step's start time at every stage would be
/// off by O(dt)), and `tau = -k x` gives `x = x0 cos(w t)`.
#[test]
fn control_callback_at_every_stage() {
    let m = 2.0;
    let model = slider(m, 0.0, f64::INFINITY);
    let dt = 1e-3;
    let opts = SimOptions { dt, integrator: Integrator::Rk4, ..Default::default() };
    let tr = Simulation::new(&model)
        .options(opts)
        .steps(3000)
        .control(|t, _, _, u| u[0] = t.sin())
        .run(&[0.0], &[0.0])
        .unwrap();
    for k in 0..tr.len() {
        let t = tr.t[k];
        assert!((tr.q_at(k)[0] - (t - t.sin()) / m).abs() < 1e-13, "t = {t}");
        assert!((tr.qd_at(k)[0] - (1.0 - t.cos()) / m).abs() < 1e-13, "t = {t}");
        assert!((tr.tau_at(k)[0] - t.sin()).abs() < 1e-15);
    }
    let k_spring = 8.0;
    let w = (k_spring / m).sqrt();
    let tr = Simulation::new(&model)
        .options(opts)
        .steps(3000)
        .control(|_, q, _, u| u[0] = -k_spring * q[0])
        .run(&[0.3], &[0.0])
        .unwrap();
    for k in 0..tr.len() {
        let t = tr.t[k];
        assert!((tr.q_at(k)[0] - 0.3 * (w * t).cos()).abs() < 1e-11, "t = {t}");
        assert!((tr.tau_at(k)[0] + k_spring * tr.q_at(k)[0]).abs() < 1e-12);
    }
}

/// Semi-implicit Euler under a constant external force `F` (world coordinates): `v_k = k h a`,
/// `x_k = h^2 a k (k + 1) / 2` exactly (explicit Euler would give `k (k - 1) / 2`); RK4 is
/// exact for the parabola `a t^2 / 2`. The force is given at a point off the slider's origin,
/// so it also carries a moment, which the slider's constraint absorbs.
#[test]
fn external_force_with_both_integrators() {
    let m = 1.5;
    let model = slider(m, 0.0, f64::INFINITY);
    let f = [Force::at_point([0.4, 0.7], [0.9, -0.2])];
    let a = 0.9 / m;
    let h = 1e-3;
    for integrator in [Integrator::SemiImplicitEuler, Integrator::Rk4] {
        let opts = SimOptions { dt: h, integrator, ..Default::default() };
        let tr = Simulation::new(&model)
            .options(opts)
            .steps(500)
            .external_forces(ExternalForces::World(&f))
            .run(&[0.0], &[0.0])
            .unwrap();
        for k in 0..tr.len() {
            let kf = k as f64;
            let (x, v) = match integrator {
                Integrator::SemiImplicitEuler => (h * h * a * kf * (kf + 1.0) / 2.0, kf * h * a),
                Integrator::Rk4 => (a * tr.t[k] * tr.t[k] / 2.0, a * tr.t[k]),
            };
            assert!((tr.q_at(k)[0] - x).abs() < 1e-14, "{integrator:?} step {k}");
            assert!((tr.qd_at(k)[0] - v).abs() < 1e-13, "{integrator:?} step {k}");
        }
    }
}

/// Viscous damping `c` on the free slider: `v = v0 exp(-c t / m)`,
/// `x = v0 m / c (1 - exp(-c t / m))`; with damping switched off in the options it coasts.
#[test]
fn damping_closed_form() {
    let (m, c, v0) = (0.8, 0.5, 1.2);
    let model = slider(m, c, f64::INFINITY);
    let opts = SimOptions { dt: 1e-3, ..Default::default() };
    let tr = simulate(&model, &[0.0], &[v0], 4000, opts).unwrap();
    for k in 0..tr.len() {
        let e = (-c * tr.t[k] / m).exp();
        assert!((tr.qd_at(k)[0] - v0 * e).abs() < 1e-12);
        assert!((tr.q_at(k)[0] - v0 * m / c * (1.0 - e)).abs() < 1e-12);
    }
    let tr = simulate(&model, &[0.0], &[v0], 100, SimOptions { damping: false, ..opts }).unwrap();
    assert!((tr.qd_at(100)[0] - v0).abs() < 1e-15);
}

/// Saturation clamps the effort that drives the dynamics, not only the recorded one: a
/// controller asking for 3 N against a 0.5 N limit moves the slider exactly like one asking
/// for 0.5 N; without saturation the 3 N act.
#[test]
fn saturation_acts_on_the_dynamics() {
    let m = 1.0;
    let model = slider(m, 0.0, 0.5);
    let opts = SimOptions { dt: 1e-3, ..Default::default() };
    let big = Simulation::new(&model)
        .options(opts)
        .steps(1000)
        .control(|_, _, _, u| u[0] = -3.0)
        .run(&[0.0], &[0.0])
        .unwrap();
    let lim = Simulation::new(&model)
        .options(opts)
        .steps(1000)
        .control(|_, _, _, u| u[0] = -0.5)
        .run(&[0.0], &[0.0])
        .unwrap();
    assert_eq!(big.q, lim.q);
    assert!(big.tau.iter().all(|&t| t == -0.5));
    assert!((big.q_at(1000)[0] + 0.5 * 0.5 / m).abs() < 1e-12);
    let free = Simulation::new(&model)
        .options(SimOptions { saturate: false, ..opts })
        .steps(1000)
        .control(|_, _, _, u| u[0] = -3.0)
        .run(&[0.0], &[0.0])
        .unwrap();
    assert!((free.q_at(1000)[0] + 0.5 * 3.0 / m).abs() < 1e-12);
    assert!(free.tau.iter().all(|&t| t == -3.0));
}

/// ABA and CRBA + LTDL give the same trajectory of the damped, driven biped (a branched
/// tree with a floating base) under both integrators.
#[test]
fn solvers_agree_in_simulation() {
    let model = models::sagittal_biped();
    let n = model.nv();
    let q0: Vec<f64> = (0..n).map(|k| 0.05 * k as f64).collect();
    let ctrl = |t: f64, q: &[f64], qd: &[f64], u: &mut [f64]| {
        for k in 3..u.len() {
            u[k] = -20.0 * q[k] - 1.0 * qd[k] + (t + k as f64).sin();
        }
    };
    for integrator in [Integrator::SemiImplicitEuler, Integrator::Rk4] {
        let opts = SimOptions { dt: 1e-3, integrator, ..Default::default() };
        let a =
            Simulation::new(&model).options(opts).steps(500).control(ctrl).run(&q0, &vec![0.0; n]).unwrap();
        let b = Simulation::new(&model)
            .options(SimOptions { solver: Solver::Crba, ..opts })
            .steps(500)
            .control(ctrl)
            .run(&q0, &vec![0.0; n])
            .unwrap();
        let diff = a.q.iter().zip(&b.q).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(diff < 1e-9, "{integrator:?}: {diff:e}");
        // it fell: the floating base's y dropped by about g t^2 / 2
        let y_end = a.q_at(a.len() - 1)[1];
        assert!((y_end - (q0[1] - 0.5 * 9.81 * 0.25)).abs() < 0.05, "{y_end}");
    }
}

/// The CSV holds the trace's numbers (parsed back exactly), `record_every` thins the rows,
/// and `save_csv` writes the same text to a file.
#[test]
fn csv_round_trip_and_record_every() {
    let model = models::triple_pendulum();
    let opts = SimOptions { record_every: 4, ..Default::default() };
    let tr = Simulation::new(&model)
        .options(opts)
        .steps(20)
        .control(|_, q, _, u| u[2] = -q[2])
        .run(&[0.1, -0.2, 0.3], &[0.0, 0.5, 0.0])
        .unwrap();
    // samples at steps 0, 4, 8, 12, 16 and the final state at step 20
    assert_eq!(tr.len(), 6);
    assert!((tr.t[5] - 0.02).abs() < 1e-15 && (tr.t[1] - 0.004).abs() < 1e-15);
    let mut buf = Vec::new();
    tr.write_csv(&mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    for (k, line) in text.lines().skip(1).enumerate() {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), 10);
        assert_eq!(v[0], tr.t[k]);
        assert_eq!(&v[1..4], tr.q_at(k));
        assert_eq!(&v[4..7], tr.qd_at(k));
        assert_eq!(&v[7..10], tr.tau_at(k));
    }
    let path = std::env::temp_dir().join(format!("planar_trace_{}.csv", std::process::id()));
    tr.save_csv(&path).unwrap();
    let saved = std::fs::read_to_string(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(saved, text);
    let bad = std::path::Path::new("/nonexistent-dir/trace.csv");
    assert!(matches!(tr.save_csv(bad), Err(Error::Io { .. })));
}

/// `Simulator::step` checks its inputs: lengths, finiteness, the time step, the model.
#[test]
fn step_checks_its_inputs() {
    let model = models::triple_pendulum();
    let mut sim = Simulator::new(&model, SimOptions::default());
    let mut ctrl = |_: f64, _: &[f64], _: &[f64], _: &mut [f64]| {};
    let (mut q, mut qd) = (vec![0.1; 3], vec![0.0; 3]);
    let e = sim.step(&model, 0.0, &mut q[..2], &mut qd, &mut ctrl, ExternalForces::None).unwrap_err();
    assert_eq!(e, Error::SizeMismatch { what: "q", expected: 3, got: 2 });
    qd[1] = f64::NAN;
    let e = sim.step(&model, 0.0, &mut q, &mut qd, &mut ctrl, ExternalForces::None).unwrap_err();
    assert_eq!(e, Error::NonFinite { what: "qd", at: Location::Index(1) });
    qd[1] = 0.0;
    let f = [Force::ZERO; 2];
    let e = sim.step(&model, 0.0, &mut q, &mut qd, &mut ctrl, ExternalForces::World(&f)).unwrap_err();
    assert_eq!(e, Error::SizeMismatch { what: "external forces", expected: 3, got: 2 });
    let other = models::double_pendulum();
    let e = sim.step(&other, 0.0, &mut q[..2], &mut qd[..2], &mut ctrl, ExternalForces::None).unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { .. }), "{e}");
    sim.options.dt = f64::NAN;
    let e = sim.step(&model, 0.0, &mut q, &mut qd, &mut ctrl, ExternalForces::None).unwrap_err();
    assert!(matches!(e, Error::NonPositiveStep { what: "time step", .. }), "{e}");
    sim.options.dt = 1e-3;
    sim.step(&model, 0.0, &mut q, &mut qd, &mut ctrl, ExternalForces::None).unwrap();
    assert!(q != [0.1; 3] && qd.iter().all(|x| x.abs() > 0.0), "the tilted pendulum starts to fall: {q:?}");
}

/// The trace holds the limit events of every step, the steps that `record_every` skips
/// included, in time order: those of the same run stepped by hand.
#[test]
fn trace_events_are_every_steps_events() {
    let mut model = models::double_pendulum();
    model = common::with_limits(&model, 2, |l| l.lower = -0.3);
    model = common::with_limits(&model, 2, |l| l.upper = 0.3);
    let opts = SimOptions { record_every: 7, ..Default::default() };
    let (q0, qd0) = ([0.05, 0.0], [0.0, -2.0]);
    let trace = simulate(&model, &q0, &qd0, 700, opts).unwrap();
    let mut sim = Simulator::new(&model, opts);
    let (mut q, mut qd) = (q0.to_vec(), qd0.to_vec());
    let mut events = Vec::new();
    for k in 0..700 {
        sim.step(&model, k as f64 * opts.dt, &mut q, &mut qd, &mut |_, _, _, _| {}, ExternalForces::None)
            .unwrap();
        events.extend_from_slice(sim.events());
        assert!(sim.events().iter().all(|e| (e.t - (k + 1) as f64 * opts.dt).abs() < 1e-12));
    }
    assert!(events.len() > 10, "{}", events.len());
    assert_eq!(trace.events, events);
    assert_eq!(trace.q_at(trace.len() - 1), &q[..]);
}
