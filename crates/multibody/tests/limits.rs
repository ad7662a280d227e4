//! Joint limits as hard stops: a pendulum falling onto a stop (closed-form impact speed,
//! impulse, energy loss and holding torque), the inelastic impact of a free-floating chain
//! (momentum conservation, the dense KKT solution), two simultaneous contacts, a pulling
//! impulse released, velocity limits, the looped simulator with a stop on a four-bar, the
//! `Ignore` mode bit for bit against a hand-written RK4, and bad inputs.

mod common;

use nalgebra::{DMatrix, DVector};
use planar_multibody::loops::mechanisms::{FourBar, four_bar, four_bar_closed_form};
use planar_multibody::loops::{
    Independent, LoopData, LoopSimOptions, LoopSimulator, assemble_velocities, constraint_residual,
    evaluate_constraints, simulate_looped,
};
use planar_multibody::*;

const G: f64 = 9.81;

/// The inelastic impact by an independent dense solve: `qd+` and the multipliers of
/// `[H -A^T; A 0] [qd+; lambda] = [H qd; b]`, where the rows of A are the constraint rows
/// (unit rows of the stopped joints, and K for loops) and b their targets.
fn kkt_impact(h: &DMatrix<f64>, qd: &[f64], a: &DMatrix<f64>, b: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (n, m) = (h.nrows(), a.nrows());
    let mut k = DMatrix::zeros(n + m, n + m);
    k.view_mut((0, 0), (n, n)).copy_from(h);
    k.view_mut((0, n), (n, m)).copy_from(&(-a.transpose()));
    k.view_mut((n, 0), (m, n)).copy_from(a);
    let mut rhs = DVector::zeros(n + m);
    rhs.rows_mut(0, n).copy_from(&(h * DVector::from_column_slice(qd)));
    rhs.rows_mut(n, m).copy_from(&DVector::from_column_slice(b));
    let x = k.lu().solve(&rhs).expect("the KKT matrix is regular");
    (x.rows(0, n).iter().copied().collect(), x.rows(n, m).iter().copied().collect())
}

/// Unit rows `e_j^T` for the joints `js`.
fn unit_rows(n: usize, js: &[usize]) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(js.len(), n);
    for (r, &j) in js.iter().enumerate() {
        a[(r, j)] = 1.0;
    }
    a
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// A pendulum: a point mass `m` at distance `l` from a revolute joint, horizontal at q = 0,
/// falling clockwise (q decreasing) under gravity onto a stop at `lower`.
fn pendulum(m: f64, l: f64, lower: f64) -> Model {
    let mut b = ModelBuilder::new();
    b.add_body(
        "bob",
        "world",
        JointSpec::revolute("j").position_limits(lower, 1.0),
        Inertia::point_mass(m, [l, 0.0]),
    )
    .unwrap();
    b.build().unwrap()
}

/// Released from rest at the horizontal, the pendulum reaches the stop at -0.5 rad with the
/// closed-form speed `sqrt(2 g sin(-q) / l)`, stops dead (the impulse is `-I qd`, the kinetic
/// energy is lost), never passes the stop, and then rests on it: q and qd exactly at the
/// stop at every later step, one event per step whose impulse / dt is the holding torque
/// `m g l cos(0.5)`.
#[test]
fn pendulum_falls_onto_a_stop_and_rests_there() {
    let (m, l, stop) = (0.8, 0.6, -0.5);
    let model = pendulum(m, l, stop);
    let dt = 1e-3;
    let opts = SimOptions { dt, ..Default::default() };
    let trace = simulate(&model, &[0.0], &[0.0], 2000, opts).unwrap();
    let min_q = trace.q.iter().fold(f64::INFINITY, |a, &x| a.min(x));
    assert!(min_q >= stop, "passed the stop: {min_q}");
    let first = trace.events[0];
    assert_eq!((first.joint, first.kind), (0, LimitKind::Lower));
    assert!(first.value < stop && first.value > stop - 0.01, "penetration of one step: {}", first.value);
    // the impact speed from energy conservation at the penetrated angle (RK4 before the impact)
    let i = m * l * l;
    let speed = (2.0 * m * G * l * (-first.value).sin() / i).sqrt();
    assert!((first.qd_before + speed).abs() < 1e-9 * speed, "{} vs {speed}", first.qd_before);
    assert!((first.impulse - i * speed).abs() < 1e-9 * i * speed, "impulse {}", first.impulse);
    // the impact step: energy m g l sin(0.5) of kinetic energy is lost, the rest is potential
    let k = trace.t.iter().position(|&t| (t - first.t).abs() < 1e-12).unwrap();
    let mut data = Data::new(&model);
    let e_before = total_energy(&model, &mut data, trace.q_at(k - 1), trace.qd_at(k - 1)).unwrap();
    let e_after = total_energy(&model, &mut data, trace.q_at(k), trace.qd_at(k)).unwrap();
    assert!(e_before.abs() < 1e-9, "E(0) = 0 conserved until the impact: {e_before}");
    let v_stop = potential_energy(&model, &mut data, &[stop]).unwrap();
    assert!((e_after - v_stop).abs() < 1e-12, "{e_after} vs {v_stop}");
    assert!(e_before - e_after > 0.99 * m * G * l * 0.5_f64.sin());
    // resting: exactly on the stop, and one event per step with the holding torque
    for s in k..trace.len() {
        assert_eq!((trace.q_at(s)[0], trace.qd_at(s)[0]), (stop, 0.0), "sample {s}");
    }
    let later: Vec<_> = trace.events.iter().filter(|e| e.t > first.t + 0.5).collect();
    assert_eq!(later.len(), ((2.0 - first.t - 0.5) / dt).round() as usize);
    let hold = m * G * l * stop.cos();
    for e in later {
        assert_eq!(e.kind, LimitKind::Lower);
        assert!((e.impulse / dt - hold).abs() < 1e-3 * hold, "{} vs {hold}", e.impulse / dt);
    }
}

/// A 3-DoF floating base (x, y, theta) with two limited internal joints, gravity off.
fn floating_chain() -> Model {
    let mut b = ModelBuilder::new();
    b.gravity([0.0, 0.0]);
    b.add_floating_base("base", "world", Inertia::new(2.0, [0.1, 0.0], 0.05)).unwrap();
    b.add_body(
        "arm",
        "base",
        JointSpec::revolute("elbow").at(0.3, 0.0).position_limits(-0.4, 0.4),
        Inertia::new(1.0, [0.25, 0.05], 0.02),
    )
    .unwrap();
    b.add_body(
        "hand",
        "arm",
        JointSpec::revolute("wrist").at(0.5, 0.0).position_limits(-0.6, 0.3),
        Inertia::new(0.4, [0.1, 0.0], 0.004),
    )
    .unwrap();
    b.build().unwrap()
}

/// The inelastic impact of an internal stop: the outward velocity becomes 0, the post-impact
/// velocity is the dense KKT solution, the kinetic energy decreases, and the total linear and
/// angular momentum of the free-floating chain are unchanged.
#[test]
fn internal_stop_of_a_floating_chain_conserves_momentum() {
    let model = floating_chain();
    let mut data = Data::new(&model);
    let mut stops = LimitStops::new(&model);
    // the elbow at its upper stop moving outward, the rest moving freely
    let mut q = vec![0.2, -0.1, 0.7, 0.4, -0.2];
    let qd0 = vec![0.3, -0.5, 1.1, 2.5, -0.7];
    let mut qd = qd0.clone();
    let h0 = momentum(&model, &mut data, &q, &qd0).unwrap();
    let t0 = kinetic_energy(&model, &mut data, &q, &qd0).unwrap();
    let hm = crba(&model, &mut data, &q).unwrap().clone();
    let events = stops.apply(&model, &mut data, 0.5, &mut q, &mut qd).unwrap().to_vec();
    assert_eq!(events.len(), 1);
    let e = events[0];
    assert_eq!((e.joint, e.kind, e.t, e.value, e.qd_before), (3, LimitKind::Upper, 0.5, 0.4, 2.5));
    assert!(e.impulse < 0.0, "an upper stop pushes down: {}", e.impulse);
    assert_eq!(qd[3], 0.0);
    assert_eq!(q, [0.2, -0.1, 0.7, 0.4, -0.2], "at the stop already: no position change");
    let (want, lambda) = kkt_impact(&hm, &qd0, &unit_rows(5, &[3]), &[0.0]);
    assert!(max_diff(&qd, &want) < 1e-12, "{qd:?} vs {want:?}");
    assert!((e.impulse - lambda[0]).abs() < 1e-12 * lambda[0].abs());
    let h1 = momentum(&model, &mut data, &q, &qd).unwrap();
    for (a, b) in [(h0.fx, h1.fx), (h0.fy, h1.fy), (h0.n, h1.n)] {
        assert!((a - b).abs() < 1e-13 * (1.0 + a.abs()), "momentum {a} -> {b}");
    }
    let t1 = kinetic_energy(&model, &mut data, &q, &qd).unwrap();
    assert!(t1 < t0, "the inelastic impact loses energy: {t0} -> {t1}");
    // the energy lost is the impulse's: p^2 / (2 (H^-1)_jj)
    let hinv = hm.clone().try_inverse().unwrap();
    assert!(((t0 - t1) - lambda[0] * lambda[0] * hinv[(3, 3)] / 2.0).abs() < 1e-12 * t0);
}

/// The same chain driven into its stops by internal motors, gravity off: the simulation keeps
/// the joints within their limits, reports the contacts, and the centre of mass moves in a
/// straight line at constant velocity (internal stops, like internal torques, exert no net
/// force; the position correction keeps the centre of mass where the unstopped step put it).
#[test]
fn floating_chain_driven_into_its_stops_keeps_its_centre_of_mass_line() {
    let model = floating_chain();
    let q0 = [0.0, 0.0, 0.3, 0.0, 0.0];
    let qd0 = [0.2, -0.1, 0.5, 0.0, 0.0];
    let ctrl = |t: f64, _: &[f64], _: &[f64], u: &mut [f64]| {
        u[3] = if t < 0.6 { 3.0 } else { -3.0 };
        u[4] = -1.0;
    };
    let dt = 1e-3;
    let trace = Simulation::new(&model)
        .options(SimOptions { dt, ..Default::default() })
        .steps(1500)
        .control(ctrl)
        .run(&q0, &qd0)
        .unwrap();
    assert!(trace.events.iter().any(|e| e.joint == 3 && e.kind == LimitKind::Upper));
    assert!(trace.events.iter().any(|e| e.joint == 3 && e.kind == LimitKind::Lower));
    assert!(trace.events.iter().any(|e| e.joint == 4 && e.kind == LimitKind::Lower));
    let fastest = trace.events.iter().fold(0.0f64, |a, e| a.max(e.qd_before.abs()));
    assert!(fastest > 10.0, "hard impacts: {fastest} rad/s");
    let mut data = Data::new(&model);
    let (c0, v0) = center_of_mass_velocity(&model, &mut data, &q0, &qd0).unwrap();
    let (mut off_c, mut off_v): (f64, f64) = (0.0, 0.0);
    for k in 0..trace.len() {
        let (q, qd) = (trace.q_at(k), trace.qd_at(k));
        assert!((-0.4..=0.4).contains(&q[3]) && (-0.6..=0.3).contains(&q[4]), "sample {k}: {q:?}");
        let (c, v) = center_of_mass_velocity(&model, &mut data, q, qd).unwrap();
        let t = trace.t[k];
        for a in 0..2 {
            off_c = off_c.max((c[a] - c0[a] - v0[a] * t).abs());
            off_v = off_v.max((v[a] - v0[a]).abs());
        }
    }
    eprintln!("centre of mass off its line by {off_c:e} m, its velocity by {off_v:e} m/s");
    // the velocity to the integrator's accuracy; the position to second order in the largest
    // penetration of a step (12 mrad at 13 rad/s: ~1e-4 times the lever arms), where a plain
    // clamp of the joint would move it to first order (~1e-3 m)
    assert!(off_v < 1e-8, "{off_v:e}");
    assert!(off_c < 1e-5, "{off_c:e}");
}

/// The triple pendulum with every joint's position limited to +-0.5 rad.
fn triple_within_half_a_radian() -> Model {
    let mut model = models::triple_pendulum();
    for b in 1..=3 {
        model = common::with_limits(&model, b, |l| l.lower = -0.5);
        model = common::with_limits(&model, b, |l| l.upper = 0.5);
    }
    model
}

/// Two joints of the triple pendulum at their stops moving outward at once: both stop, and the
/// result is the two-constraint KKT solution with both impulses pushing.
#[test]
fn two_simultaneous_contacts() {
    let model = triple_within_half_a_radian();
    let mut data = Data::new(&model);
    let mut stops = LimitStops::new(&model);
    let mut q = vec![0.5, 0.5, 0.2];
    let qd0 = vec![1.5, 2.0, 0.3];
    let mut qd = qd0.clone();
    let hm = crba(&model, &mut data, &q).unwrap().clone();
    let events = stops.apply(&model, &mut data, 0.0, &mut q, &mut qd).unwrap().to_vec();
    let (want, lambda) = kkt_impact(&hm, &qd0, &unit_rows(3, &[0, 1]), &[0.0, 0.0]);
    assert!(lambda[0] < 0.0 && lambda[1] < 0.0, "the fixture's impulses both push: {lambda:?}");
    assert_eq!(events.len(), 2);
    assert_eq!((events[0].joint, events[0].kind), (0, LimitKind::Upper));
    assert_eq!((events[1].joint, events[1].kind), (1, LimitKind::Upper));
    assert_eq!((qd[0], qd[1]), (0.0, 0.0));
    assert!(max_diff(&qd, &want) < 1e-12, "{qd:?} vs {want:?}");
    assert!((events[0].impulse - lambda[0]).abs() < 1e-12 * lambda[0].abs());
    assert!((events[1].impulse - lambda[1]).abs() < 1e-12 * lambda[1].abs());
}

/// Two joints at their stops, both moving outward, where stopping both would need a pulling
/// impulse at the second: that joint is released (it moves inward after the impact of the
/// first) and the result is the one-constraint KKT solution.
#[test]
fn an_impulse_that_would_pull_is_dropped() {
    let model = triple_within_half_a_radian();
    let mut data = Data::new(&model);
    let mut stops = LimitStops::new(&model);
    // joint 0 fast against its upper stop, joint 1 barely moving against its lower stop
    let mut q = vec![0.5, -0.5, 0.0];
    let qd0 = vec![3.0, -0.05, 0.0];
    let mut qd = qd0.clone();
    let hm = crba(&model, &mut data, &q).unwrap().clone();
    let (_, both) = kkt_impact(&hm, &qd0, &unit_rows(3, &[0, 1]), &[0.0, 0.0]);
    assert!(both[1] < 0.0, "the fixture: holding joint 1 at its lower stop would pull: {both:?}");
    let (want, lambda) = kkt_impact(&hm, &qd0, &unit_rows(3, &[0]), &[0.0]);
    assert!(want[1] > 0.0, "joint 1 moves inward once joint 0 stops: {want:?}");
    let events = stops.apply(&model, &mut data, 0.0, &mut q, &mut qd).unwrap().to_vec();
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!((events[0].joint, events[0].kind), (0, LimitKind::Upper));
    assert!(max_diff(&qd, &want) < 1e-12, "{qd:?} vs {want:?}");
    assert!((events[0].impulse - lambda[0]).abs() < 1e-12 * lambda[0].abs());
}

/// A slider pushed by a constant force with a velocity limit: it accelerates at `F / m` until
/// the limit, then moves at exactly that speed, each step reporting a velocity event whose
/// impulse takes the step's gained momentum `F dt` back; with positions only enforced (or
/// ignored) it keeps accelerating.
#[test]
fn velocity_limits_cap_the_speed() {
    let (m, f, vmax) = (2.0, 4.0, 0.5);
    let mut b = ModelBuilder::new();
    b.add_body(
        "cart",
        "world",
        JointSpec::prismatic("x", [1.0, 0.0]).velocity_limit(vmax),
        Inertia::new(m, [0.0, 0.0], 0.01),
    )
    .unwrap();
    let model = b.build().unwrap();
    let dt = 1e-3;
    let opts = SimOptions { dt, ..Default::default() };
    let trace = Simulation::new(&model)
        .options(opts)
        .steps(1000)
        .control(|_, _, _, u| u[0] = f)
        .run(&[0.0], &[0.0])
        .unwrap();
    let t_reach = vmax * m / f;
    for k in 0..trace.len() {
        let (t, x, v) = (trace.t[k], trace.q_at(k)[0], trace.qd_at(k)[0]);
        assert!(v <= vmax, "{v}");
        if t <= t_reach - dt {
            assert!((v - f / m * t).abs() < 1e-12 && (x - f / m * t * t / 2.0).abs() < 1e-12, "t = {t}");
        } else if t > t_reach + dt {
            assert_eq!(v, vmax, "t = {t}");
        }
    }
    let last = trace.events.last().unwrap();
    assert_eq!((last.kind, last.joint), (LimitKind::Velocity, 0));
    assert!((last.value - (vmax + f / m * dt)).abs() < 1e-12, "{}", last.value);
    assert!((last.impulse + f * dt).abs() < 1e-12, "{}", last.impulse);
    // after the limit each RK4 step moves `vmax dt + a dt^2 / 2` (the speed is capped at the
    // end of the step): first order, `a dt / 2` per second ahead of the continuous solution
    let a = f / m;
    let k0 = trace.t.iter().position(|&t| t > t_reach + dt).unwrap();
    let (t_end, x_end) = (trace.t[1000], trace.q_at(1000)[0]);
    let stepped = trace.q_at(k0)[0] + (1000 - k0) as f64 * (vmax * dt + a * dt * dt / 2.0);
    assert!((x_end - stepped).abs() < 1e-12, "{x_end} vs {stepped}");
    let continuous = vmax * t_end - vmax * t_reach / 2.0;
    assert!((x_end - continuous - a * dt / 2.0 * (t_end - t_reach)).abs() < 2.0 * vmax * dt, "{x_end}");
    for mode in [LimitMode::PositionOnly, LimitMode::Ignore] {
        let tr = Simulation::new(&model)
            .options(SimOptions { limits: mode, ..opts })
            .steps(1000)
            .control(|_, _, _, u| u[0] = f)
            .run(&[0.0], &[0.0])
            .unwrap();
        assert!(tr.events.is_empty());
        assert!((tr.qd_at(1000)[0] - f / m * 1.0).abs() < 1e-12, "{mode:?}");
    }
}

/// A velocity limit on one joint of a chain caps that joint alone; the impulse changes the
/// other joints' velocities as the inertia dictates (the KKT solution with the target
/// `qd_i = velocity_i`).
#[test]
fn velocity_limit_on_a_chain_matches_the_kkt_solution() {
    let mut model = models::triple_pendulum();
    model = common::with_limits(&model, 2, |l| l.velocity = 1.0);
    let mut data = Data::new(&model);
    let mut stops = LimitStops::new(&model);
    let mut q = vec![0.1, 0.2, -0.3];
    let qd0 = vec![0.5, -1.8, 0.7];
    let mut qd = qd0.clone();
    let hm = crba(&model, &mut data, &q).unwrap().clone();
    let events = stops.apply(&model, &mut data, 0.0, &mut q, &mut qd).unwrap().to_vec();
    let (want, lambda) = kkt_impact(&hm, &qd0, &unit_rows(3, &[1]), &[-1.0]);
    assert_eq!(events.len(), 1);
    assert_eq!((events[0].kind, events[0].joint, events[0].value), (LimitKind::Velocity, 1, -1.8));
    assert_eq!(qd[1], -1.0);
    assert!(max_diff(&qd, &want) < 1e-12, "{qd:?} vs {want:?}");
    assert!((events[0].impulse - lambda[0]).abs() < 1e-12 * lambda[0].abs());
    assert!(events[0].impulse > 0.0);
}

/// The triple pendulum with stops at +-0.5 rad, driven by a PD controller whose reference
/// ramps to 1.5 rad: with the limits ignored it goes far past them; enforced, every joint
/// stays within them at every sample and rests on its upper stop at the end.
#[test]
fn driven_triple_pendulum_stays_within_its_stops() {
    let model = triple_within_half_a_radian();
    let ctrl = |t: f64, q: &[f64], qd: &[f64], u: &mut [f64]| {
        let r = 1.5 * (t / 1.0).min(1.0);
        for k in 0..3 {
            u[k] = 40.0 * (r - q[k]) - 4.0 * qd[k];
        }
    };
    let opts = SimOptions::default();
    let free = Simulation::new(&model)
        .options(SimOptions { limits: LimitMode::Ignore, ..opts })
        .steps(2000)
        .control(ctrl)
        .run(&[0.0; 3], &[0.0; 3])
        .unwrap();
    let worst_free = free.q.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(worst_free > 1.0, "{worst_free}");
    let held =
        Simulation::new(&model).options(opts).steps(2000).control(ctrl).run(&[0.0; 3], &[0.0; 3]).unwrap();
    let worst = held.q.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(worst <= 0.5, "{worst}");
    assert!(!held.events.is_empty());
    assert_eq!(held.q_at(held.len() - 1), [0.5, 0.5, 0.5]);
    eprintln!("ignored: max |q| = {worst_free}; enforced: {worst}, {} events", held.events.len());
}

/// `LimitMode::Ignore` is the integrator alone, bit for bit: the same trajectory as a model
/// without limits under the default mode, and as a hand-written RK4 on ABA, even where the
/// limits would act.
#[test]
fn ignore_reproduces_the_unlimited_trajectory_bit_for_bit() {
    let plain = models::triple_pendulum();
    let mut model = plain.clone();
    for b in 1..=3 {
        model = common::with_limits(&model, b, |l| l.lower = -0.5);
        model = common::with_limits(&model, b, |l| l.upper = 0.5);
        model = common::with_limits(&model, b, |l| l.velocity = 1.0);
    }
    let ctrl = |t: f64, q: &[f64], qd: &[f64], u: &mut [f64]| {
        for k in 0..3 {
            u[k] = 40.0 * (1.5 * t.min(1.0) - q[k]) - 4.0 * qd[k];
        }
    };
    let dt = 1e-3;
    let steps = 1500;
    let opts = SimOptions { dt, limits: LimitMode::Ignore, ..Default::default() };
    let ignored =
        Simulation::new(&model).options(opts).steps(steps).control(ctrl).run(&[0.0; 3], &[0.0; 3]).unwrap();
    let unlimited = Simulation::new(&plain)
        .options(SimOptions { dt, ..Default::default() })
        .steps(steps)
        .control(ctrl)
        .run(&[0.0; 3], &[0.0; 3])
        .unwrap();
    assert_eq!(ignored, unlimited);
    assert!(ignored.events.is_empty());
    assert!(ignored.q.iter().any(|x| x.abs() > 0.5), "the limits would have acted");
    // classical RK4 on ABA, written out
    let mut data = Data::new(&model);
    let (mut q, mut qd) = (vec![0.0; 3], vec![0.0; 3]);
    let mut f = |t: f64, q: &[f64], qd: &[f64]| {
        let mut u = [0.0; 3];
        ctrl(t, q, qd, &mut u);
        aba(&model, &mut data, q, qd, &u, ExternalForces::None).unwrap().as_slice().to_vec()
    };
    for k in 0..steps {
        assert_eq!((ignored.q_at(k), ignored.qd_at(k)), (&q[..], &qd[..]), "step {k}");
        let t = k as f64 * dt;
        let k1 = (qd.clone(), f(t, &q, &qd));
        let stage = |c: f64, kk: &(Vec<f64>, Vec<f64>)| -> (Vec<f64>, Vec<f64>) {
            ((0..3).map(|i| q[i] + c * kk.0[i]).collect(), (0..3).map(|i| qd[i] + c * kk.1[i]).collect())
        };
        let s2 = stage(0.5 * dt, &k1);
        let k2 = (s2.1.clone(), f(t + 0.5 * dt, &s2.0, &s2.1));
        let s3 = stage(0.5 * dt, &k2);
        let k3 = (s3.1.clone(), f(t + 0.5 * dt, &s3.0, &s3.1));
        let s4 = stage(dt, &k3);
        let k4 = (s4.1.clone(), f(t + dt, &s4.0, &s4.1));
        for i in 0..3 {
            q[i] += dt / 6.0 * (k1.0[i] + 2.0 * k2.0[i] + 2.0 * k3.0[i] + k4.0[i]);
            qd[i] += dt / 6.0 * (k1.1[i] + 2.0 * k2.1[i] + 2.0 * k3.1[i] + k4.1[i]);
        }
    }
    assert_eq!((ignored.q_at(steps), ignored.qd_at(steps)), (&q[..], &qd[..]));
}

/// The four-bar (crank-rocker) turning with a stop on the rocker: the rocker never passes its
/// stop, the loop stays closed to round-off (`phi` and `K qd`), and the one-degree-of-freedom
/// mechanism stops dead at the impact (every joint rate 0), as the KKT solution with H and K
/// says.
#[test]
fn looped_four_bar_respects_a_stop_on_the_rocker() {
    let p = FourBar::default();
    let mut model = four_bar(&p).unwrap();
    model = common::with_gravity(&model, [0.0, 0.0]);
    // mid-swing: the rocker moves at about half the crank's rate
    let q0 = four_bar_closed_form(&p, 2.0, true).unwrap();
    let rocker = model.joint_index("rocker").unwrap();
    let mut ld = LoopData::with_independent(&model, Independent::Joints(vec![0])).unwrap();
    let mut qd0 = vec![3.0, 0.0, 0.0];
    assemble_velocities(&model, &mut ld, &q0, &mut qd0).unwrap();
    // the stop a little ahead of the rocker's motion
    let dir = qd0[rocker].signum();
    let stop = q0[rocker] + dir * 0.15;
    if dir > 0.0 {
        model = common::with_limits(&model, rocker + 1, |l| l.upper = stop);
    } else {
        model = common::with_limits(&model, rocker + 1, |l| l.lower = stop);
    }
    let trace =
        simulate_looped(&model, &q0, &qd0, 500, LoopSimOptions::default(), |_, _, _, _, _| {}).unwrap();
    assert!(!trace.events.is_empty());
    let first = trace.events[0];
    assert_eq!(first.joint, rocker);
    let mut ld = LoopData::new(&model);
    for k in 0..trace.len() {
        let (q, qd) = (trace.q_at(k), trace.qd_at(k));
        assert!(dir * (q[rocker] - stop) <= 1e-12, "sample {k}: {} beyond {stop}", q[rocker]);
        let r = evaluate_constraints(&model, &mut ld, q, qd).unwrap();
        let kqd = (&ld.k_mat * DVector::from_column_slice(qd)).amax();
        assert!(r < 1e-12 && kqd < 1e-12, "sample {k}: phi {r:e}, K qd {kqd:e}");
        if trace.t[k] >= first.t - 1e-12 {
            assert!(qd.iter().all(|v| v.abs() < 1e-12), "stopped: {qd:?}");
            assert!((q[rocker] - stop).abs() < 1e-12, "{} at {stop}", q[rocker]);
        }
    }
}

/// The four-bar under gravity with its crank motor pushing the rocker onto a stop: the
/// mechanism comes to rest there, the loop stays closed, and the stop's impulse per step is
/// the static holding force, `-G^T (tau - g) / G_rocker` from the equilibrium
/// `G^T (tau - g + e_rocker f) = 0` (G with the crank independent, g the gravity torques).
#[test]
fn looped_stop_holds_the_motor_with_the_static_force() {
    let p = FourBar::default();
    let mut model = four_bar(&p).unwrap();
    let q0 = four_bar_closed_form(&p, 2.0, true).unwrap();
    let rocker = model.joint_index("rocker").unwrap();
    let stop = q0[rocker] + 0.1;
    model = common::with_limits(&model, rocker + 1, |l| l.upper = stop);
    let tau = 20.0;
    let dt = 1e-3;
    let opts = LoopSimOptions { dt, ..Default::default() };
    let trace = simulate_looped(&model, &q0, &[0.0; 3], 3000, opts, |_, _, _, u, _| u[0] = tau).unwrap();
    let mut ld = LoopData::with_independent(&model, Independent::Joints(vec![0])).unwrap();
    for k in 0..trace.len() {
        let q = trace.q_at(k);
        assert!(q[rocker] <= stop + 1e-12, "sample {k}: {}", q[rocker]);
        assert!(constraint_residual(&model, &mut ld, q).unwrap() < 1e-12, "sample {k}");
    }
    let end = trace.len() - 1;
    let q = trace.q_at(end);
    assert!((q[rocker] - stop).abs() < 1e-12 && trace.qd_at(end).iter().all(|v| v.abs() < 1e-12));
    let mut data = Data::new(&model);
    let g = gravity_torques(&model, &mut data, q).unwrap().clone();
    let (gm, _) = planar_multibody::loops::projection(&model, &mut ld, q, &[0.0; 3]).unwrap();
    let push: f64 = (0..3).map(|i| gm[(i, 0)] * ([tau, 0.0, 0.0][i] - g[i])).sum();
    let hold = -push / gm[(rocker, 0)];
    let last = trace.events.last().unwrap();
    assert_eq!((last.joint, last.kind), (rocker, LimitKind::Upper));
    assert!(
        hold < 0.0 && (last.impulse / dt - hold).abs() < 1e-3 * hold.abs(),
        "{} vs {hold}",
        last.impulse / dt
    );
}

/// Limits that the kinematics cannot satisfy together (the crank locked by its limits, the
/// rocker beyond its stop there) end in a typed error, not a hang or a NaN.
#[test]
fn inconsistent_looped_limits_are_an_error() {
    let p = FourBar::default();
    let mut model = four_bar(&p).unwrap();
    let q0 = four_bar_closed_form(&p, 2.0, true).unwrap().to_vec();
    let rocker = model.joint_index("rocker").unwrap();
    model = common::with_limits(&model, 1, |l| l.lower = q0[0]);
    model = common::with_limits(&model, 1, |l| l.upper = q0[0]);
    model = common::with_limits(&model, rocker + 1, |l| l.upper = q0[rocker] - 0.01);
    let mut ld = LoopData::new(&model);
    let (mut q, mut qd) = (q0.clone(), vec![0.0; 3]);
    let e = LimitStops::new(&model).apply_looped(&model, &mut ld, 0.0, &mut q, &mut qd).unwrap_err();
    assert!(matches!(e, Error::LimitStop { .. }), "{e}");
    assert!(q.iter().chain(&qd).all(|x| x.is_finite()));
}

/// One looped impact against the dense KKT system with H, K and the stopped joint's row, with
/// the stopped joint dependent (the engine's choice) and independent (the user's): the same
/// post-impact velocity, `K qd+ = 0`, and the stopped joint's outward rate 0. Then a second
/// stop: released when it would pull, joined when the first impulse pushes its joint past it.
/// Gravity off and a mechanism with two degrees of freedom (a four-bar whose crank carries a
/// free pendulum) so that one impact does not stop everything.
#[test]
fn looped_impact_is_the_kkt_solution_with_h_and_k() {
    let p = FourBar::default();
    let mut b = planar_multibody::loops::mechanisms::four_bar_builder(&p).unwrap();
    b.gravity([0.0, 0.0]);
    b.add_body(
        "bob",
        "crank",
        JointSpec::revolute("swing").at(0.5, 0.0),
        Inertia::new(0.7, [0.4, 0.0], 0.01),
    )
    .unwrap();
    let mut model = b.build().unwrap();
    let q0 = four_bar_closed_form(&p, 2.0, true).unwrap();
    let rocker = model.joint_index("rocker").unwrap();
    let swing = model.joint_index("swing").unwrap();
    let mut q = vec![0.0; 4];
    q[..3].copy_from_slice(&q0);
    q[swing] = 0.3;
    let mut qd_in = vec![2.0, 0.0, 0.0, -1.0];
    let mut ld = LoopData::with_independent(&model, Independent::Joints(vec![0, swing])).unwrap();
    assemble_velocities(&model, &mut ld, &q, &mut qd_in).unwrap();
    // the rocker exactly at a stop on the side it moves to
    let up = qd_in[rocker] > 0.0;
    if up {
        model = common::with_limits(&model, rocker + 1, |l| l.upper = q[rocker]);
    } else {
        model = common::with_limits(&model, rocker + 1, |l| l.lower = q[rocker]);
    }
    let mut data = Data::new(&model);
    let hm = crba(&model, &mut data, &q).unwrap().clone();
    constraint_residual(&model, &mut ld, &q).unwrap();
    let mut a = DMatrix::zeros(3, 4);
    a.view_mut((0, 0), (2, 4)).copy_from(&ld.k_mat);
    a[(2, rocker)] = 1.0;
    let (want, _) = kkt_impact(&hm, &qd_in, &a, &[0.0, 0.0, 0.0]);
    assert!(want[swing].abs() > 0.1, "the pendulum keeps swinging: {want:?}");
    for independent in [Independent::Auto, Independent::Joints(vec![rocker, swing])] {
        let mut ld = LoopData::with_independent(&model, independent.clone()).unwrap();
        let mut stops = LimitStops::new(&model);
        let (mut qs, mut qds) = (q.clone(), qd_in.clone());
        let events = stops.apply_looped(&model, &mut ld, 0.0, &mut qs, &mut qds).unwrap().to_vec();
        assert_eq!(events.len(), 1, "{independent:?}");
        assert_eq!(events[0].kind, if up { LimitKind::Upper } else { LimitKind::Lower });
        assert!(max_diff(&qds, &want) < 1e-12, "{independent:?}: {qds:?} vs {want:?}");
        let kqd = (&ld.k_mat * DVector::from_column_slice(&qds)).amax();
        assert!(kqd < 1e-13 && qds[rocker].abs() < 1e-13, "{kqd:e}, {}", qds[rocker]);
        assert_eq!(qs, q, "at the stop already: no position change");
    }
    // the swing joint at a stop too. The rocker's impulse reverses the swing (the fixture),
    // so a stop on the side the swing moves to before the impact would have to pull: it is
    // released and the result is the one-contact solution; a stop on the other side is
    // passed by the rocker's impulse alone, so it joins and both stop.
    assert!(want[swing] * qd_in[swing] < 0.0, "the fixture: {} then {}", qd_in[swing], want[swing]);
    let one = want.clone();
    for toward_before in [true, false] {
        let mut model = model.clone();
        let upper = (qd_in[swing] > 0.0) == toward_before;
        if upper {
            model = common::with_limits(&model, swing + 1, |l| l.upper = q[swing]);
        } else {
            model = common::with_limits(&model, swing + 1, |l| l.lower = q[swing]);
        }
        let mut a2 = DMatrix::zeros(4, 4);
        a2.view_mut((0, 0), (3, 4)).copy_from(&a);
        a2[(3, swing)] = 1.0;
        let (both, lambda) = kkt_impact(&hm, &qd_in, &a2, &[0.0; 4]);
        let pushes = |l: f64, upper: bool| if upper { l < 0.0 } else { l > 0.0 };
        assert_eq!(pushes(lambda[3], upper), !toward_before, "the fixture: {lambda:?}");
        let mut ld = LoopData::new(&model);
        let (mut qs, mut qds) = (q.clone(), qd_in.clone());
        let events =
            LimitStops::new(&model).apply_looped(&model, &mut ld, 0.0, &mut qs, &mut qds).unwrap().to_vec();
        let joints: Vec<usize> = events.iter().map(|e| e.joint).collect();
        if toward_before {
            assert_eq!(joints, [rocker], "the pulling stop is released");
            assert!(max_diff(&qds, &one) < 1e-12, "{qds:?} vs {one:?}");
        } else {
            assert_eq!(joints, [rocker, swing], "the swing joins");
            assert!(max_diff(&qds, &both) < 1e-12 && qds.iter().all(|v| v.abs() < 1e-12), "{qds:?}");
            assert!(pushes(lambda[2], up));
            for (e, l) in events.iter().zip(&lambda[2..]) {
                assert!((e.impulse - l).abs() < 1e-9 * l.abs(), "{} vs {l}", e.impulse);
            }
        }
    }
}

/// A looped mechanism's position correction: the rocker given beyond its stop (as after a
/// step) comes back onto it with the loop closed, whichever joints are independent.
#[test]
fn looped_position_correction_closes_the_loop_at_the_stop() {
    let p = FourBar::default();
    let mut model = four_bar(&p).unwrap();
    let rocker = model.joint_index("rocker").unwrap();
    let q_in = four_bar_closed_form(&p, 2.0, true).unwrap().to_vec();
    let stop = q_in[rocker] - 0.01;
    model = common::with_limits(&model, rocker + 1, |l| l.upper = stop);
    let crank = model.joint_index("crank").unwrap();
    for independent in
        [Independent::Auto, Independent::Joints(vec![crank]), Independent::Joints(vec![rocker])]
    {
        let mut ld = LoopData::with_independent(&model, independent.clone()).unwrap();
        let mut stops = LimitStops::new(&model);
        let mut q = q_in.clone();
        let mut qd = vec![1.0, 0.0, 0.0];
        let mut by_crank = LoopData::with_independent(&model, Independent::Joints(vec![crank])).unwrap();
        assemble_velocities(&model, &mut by_crank, &q, &mut qd).unwrap();
        let events = stops.apply_looped(&model, &mut ld, 0.0, &mut q, &mut qd).unwrap().to_vec();
        assert_eq!(events[0].kind, LimitKind::Upper);
        assert_eq!(events[0].value, q_in[rocker]);
        assert!((q[rocker] - stop).abs() < 1e-12, "{independent:?}: {} vs {stop}", q[rocker]);
        let r = evaluate_constraints(&model, &mut ld, &q, &qd).unwrap();
        let kqd = (&ld.k_mat * DVector::from_column_slice(&qd)).amax();
        assert!(r < 1e-12 && kqd < 1e-12, "{independent:?}: phi {r:e}, K qd {kqd:e}");
        assert!(qd[rocker] <= 1e-12, "not moving outward: {}", qd[rocker]);
    }
}

/// The looped simulator with the limits ignored is the looped simulator without limits, bit
/// for bit, and its `Trace` has no event.
#[test]
fn looped_ignore_is_bit_for_bit_the_unlimited_run() {
    let p = FourBar::default();
    let plain = four_bar(&p).unwrap();
    let mut model = plain.clone();
    let rocker = model.joint_index("rocker").unwrap();
    let q0 = four_bar_closed_form(&p, 2.0, true).unwrap();
    model = common::with_limits(&model, rocker + 1, |l| l.lower = q0[rocker] - 0.05);
    model = common::with_limits(&model, rocker + 1, |l| l.upper = q0[rocker] + 0.05);
    let mut ld = LoopData::with_independent(&model, Independent::Joints(vec![0])).unwrap();
    let mut qd0 = vec![3.0, 0.0, 0.0];
    assemble_velocities(&model, &mut ld, &q0, &mut qd0).unwrap();
    let opts = LoopSimOptions { limits: LimitMode::Ignore, ..Default::default() };
    let ignored = simulate_looped(&model, &q0, &qd0, 400, opts, |_, _, _, _, _| {}).unwrap();
    let unlimited =
        simulate_looped(&plain, &q0, &qd0, 400, LoopSimOptions::default(), |_, _, _, _, _| {}).unwrap();
    assert_eq!(ignored, unlimited);
    let limited =
        simulate_looped(&model, &q0, &qd0, 400, LoopSimOptions::default(), |_, _, _, _, _| {}).unwrap();
    assert!(!limited.events.is_empty() && limited.q != unlimited.q);
}

/// Bad input gets a typed error: a non-finite or mis-sized state, buffers made for another
/// model, a looped model on the tree path, and initial states outside the limits.
#[test]
fn bad_inputs_give_typed_errors() {
    let model = pendulum(1.0, 0.5, -0.5);
    let mut data = Data::new(&model);
    let mut stops = LimitStops::new(&model);
    let e = stops.apply(&model, &mut data, 0.0, &mut [f64::NAN], &mut [0.0]).unwrap_err();
    assert_eq!(e, Error::NonFinite { what: "q", at: Location::Index(0) });
    let e = stops.apply(&model, &mut data, 0.0, &mut [0.0], &mut [f64::INFINITY]).unwrap_err();
    assert_eq!(e, Error::NonFinite { what: "qd", at: Location::Index(0) });
    let e = stops.apply(&model, &mut data, 0.0, &mut [0.0, 1.0], &mut [0.0]).unwrap_err();
    assert_eq!(e, Error::SizeMismatch { what: "q", expected: 1, got: 2 });
    let other = models::double_pendulum();
    let e = stops.apply(&other, &mut Data::new(&other), 0.0, &mut [0.0; 2], &mut [0.0; 2]).unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { what: "limit stops (made for another model)", .. }), "{e}");
    let e = LimitStops::new(&other).apply(&other, &mut data, 0.0, &mut [0.0; 2], &mut [0.0; 2]).unwrap_err();
    assert!(
        matches!(e, Error::SizeMismatch { what: "dynamics buffers (made for another model)", .. }),
        "{e}"
    );
    let looped = four_bar(&FourBar::default()).unwrap();
    let e = LimitStops::new(&looped)
        .apply(&looped, &mut Data::new(&looped), 0.0, &mut [0.0; 3], &mut [0.0; 3])
        .unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { expected: 0, got: 2, .. }), "{e}");
    let mut ld = LoopData::new(&looped);
    let mut looped_stops = LimitStops::new(&looped);
    let e = looped_stops
        .apply_looped(&looped, &mut ld, 0.0, &mut [0.0, f64::NAN, 0.0], &mut [0.0; 3])
        .unwrap_err();
    assert!(matches!(e, Error::NonFinite { what: "q", .. }), "{e}");
    // initial states outside the limits
    let opts = SimOptions::default();
    let e = simulate(&model, &[-0.6], &[0.0], 10, opts).unwrap_err();
    assert_eq!(
        e,
        Error::OutsideLimits { joint: "j".into(), what: "position", value: -0.6, lower: -0.5, upper: 1.0 }
    );
    let mut fast = model.clone();
    fast = common::with_limits(&fast, 1, |l| l.velocity = 2.0);
    let e = simulate(&fast, &[0.0], &[-3.0], 10, opts).unwrap_err();
    assert!(matches!(e, Error::OutsideLimits { what: "velocity", value: -3.0, .. }), "{e}");
    simulate(&fast, &[0.0], &[-3.0], 10, SimOptions { limits: LimitMode::PositionOnly, ..opts }).unwrap();
    simulate(&fast, &[-0.6], &[-3.0], 10, SimOptions { limits: LimitMode::Ignore, ..opts }).unwrap();
    let e = simulate(&model, &[f64::NAN], &[0.0], 10, opts).unwrap_err();
    assert!(matches!(e, Error::NonFinite { what: "q0", .. }), "{e}");
    // the simulator corrects a state given beyond a stop in the middle of a run
    let mut sim = Simulator::new(&model, opts);
    let (mut q, mut qd) = (vec![-0.7], vec![-1.0]);
    sim.step(&model, 0.0, &mut q, &mut qd, &mut |_, _, _, _| {}, ExternalForces::None).unwrap();
    assert_eq!((q[0], qd[0]), (-0.5, 0.0));
    assert_eq!(sim.events()[0].kind, LimitKind::Lower);
    let mut lsim = LoopSimulator::new(&looped, LoopSimOptions::default());
    let e = lsim.step(&looped, 0.0, &mut [0.0; 2], &mut [0.0; 3], &mut |_, _, _, _, _| {}).unwrap_err();
    assert_eq!(e, Error::SizeMismatch { what: "q", expected: 3, got: 2 });
}
