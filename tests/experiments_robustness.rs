//! Robustness of the closed loop: a long balanced hold, model error,
//! effort limits, noise and zero-order hold, a velocity gain driven to zero, the double pendulum.

use planar::balance::Y1Dot;
use planar::balance::commands::{Command, Segment, Shape};
use planar::balance::experiment::{
    ControlMode, ExperimentSpec, FallKind, ModelError, SensorNoise, run, window,
};
use planar::scenario::Scenario;

fn paper_spec() -> ExperimentSpec {
    let mut s = Scenario::paper_section5().spec;
    s.settings.y1_dot = Y1Dot::Neglect;
    s.compare_without_feedforward = false;
    s
}

#[test]
fn holds_a_balanced_pose_for_60_s() {
    // start off balance (c_x != 0), command y2 = 0.3, y3 = -0.4 held: the controller must find
    // the balanced q1 and keep the centre of mass over the support
    let mut spec = paper_spec();
    spec.schedule.clear();
    spec.q0 = vec![0.05, -0.1, 0.2];
    spec.y2c = Command::hold(0.3);
    spec.y3c = vec![Command::hold(-0.4)];
    spec.duration = 60.0;
    spec.record_every = 100;
    let r = run(spec).unwrap();
    let s = &r.summary;
    assert!(!s.fallen, "{:?}", s.fall);
    assert!(s.final_cx.abs() < 1e-9, "c_x at 60 s: {:e} m", s.final_cx);
    let y2 = *r.trace.column("y2").unwrap().last().unwrap();
    let y3 = *r.trace.column("y3").unwrap().last().unwrap();
    assert!((y2 - 0.3).abs() < 1e-9 && (y3 + 0.4).abs() < 1e-9, "y2 {y2}, y3 {y3}");
    // at rest the support carries the weight: reaction (0, m g)
    let ry = *r.trace.column("reaction_y").unwrap().last().unwrap();
    let rx = *r.trace.column("reaction_x").unwrap().last().unwrap();
    assert!((ry - 1.5 * 9.81).abs() < 1e-6 && rx.abs() < 1e-6, "reaction ({rx}, {ry})");
}

/// The schedule before the redefinition of y2 at 13.5 s (the well-conditioned part).
fn first_part() -> ExperimentSpec {
    let mut spec = paper_spec();
    spec.schedule.clear();
    spec.duration = 13.4;
    spec
}

#[test]
fn balances_with_five_percent_mass_error() {
    // per-link errors of 5% over the first 13.4 s (step, ramp, sine, y3 ramp)
    for scale in [vec![1.05, 0.95, 1.05], vec![0.95, 1.05, 0.95]] {
        let mut spec = first_part();
        spec.model_error = Some(ModelError { mass_scale: scale.clone(), length_scale: 1.0 });
        let s = run(spec).unwrap().summary;
        assert!(!s.fallen, "mass error {scale:?}: {:?}", s.fall);
        assert!(s.min_reaction_y > 0.0);
    }
    // the whole schedule with a uniform 5% error, either way
    for scale in [1.05, 0.95] {
        let mut spec = paper_spec();
        spec.model_error = Some(ModelError { mass_scale: vec![scale], length_scale: 1.0 });
        let r = run(spec).unwrap();
        assert!(!r.summary.fallen, "mass error {scale}: {:?}", r.summary.fall);
        let y2 = *r.trace.column("y2").unwrap().last().unwrap();
        // no integral action: a model error leaves a small steady offset (about 0.06 rad here)
        assert!((y2 - 1.5).abs() < 0.1, "mass error {scale}: y2 {y2}");
    }
    // a 5% length error over the first part
    let mut spec = first_part();
    spec.model_error = Some(ModelError { mass_scale: vec![1.0], length_scale: 1.05 });
    let s = run(spec).unwrap().summary;
    assert!(!s.fallen, "length error: {:?}", s.fall);
}

#[test]
fn per_link_mass_error_fails_at_the_bad_y2_and_says_so() {
    // without integral action a model error leaves a steady y2 offset; redefining y2 as the
    // motion (1, -1), whose velocity gain is near zero, turns it into a fall at the switch
    let mut spec = paper_spec();
    spec.model_error = Some(ModelError { mass_scale: vec![1.05, 0.95, 1.05], length_scale: 1.0 });
    let s = run(spec).unwrap().summary;
    let fall = s.fall.expect("falls after the switch");
    assert!(fall.t >= 13.5 && fall.t < 14.0, "fall at {}", fall.t);
    assert!(fall.gv_y2.abs() < 0.01, "reported with the small velocity gain {}", fall.gv_y2);
}

#[test]
fn balances_under_effort_limits_and_reports_margins() {
    let free = run(first_part()).unwrap().summary;
    let mut spec = first_part();
    // 90% and 95% of the unconstrained peaks of joints 2 and 3: the limits are hit and the robot
    // still balances
    let limits: Vec<f64> = free.peak_torque_joint.iter().zip([0.9, 0.95]).map(|(p, f)| f * p).collect();
    spec.effort_limits = Some(limits.clone());
    let s = run(spec).unwrap().summary;
    assert!(!s.fallen, "limits {limits:?}: {:?}", s.fall);
    for k in 0..2 {
        assert!(s.peak_torque_joint[k] <= limits[k] + 1e-12, "applied torque within the limit");
        assert!(s.torque_margin[k].abs() < 1e-9, "joint {k} saturates: margin {}", s.torque_margin[k]);
        assert!(s.peak_requested_torque[k] > limits[k], "the controller asked for more");
    }
    assert!(s.saturated_fraction.iter().all(|f| *f > 0.0 && *f < 0.05), "{:?}", s.saturated_fraction);
    // at 80% of joint 2's peak the saturated balance controller loses the robot, and says when
    let mut spec = first_part();
    spec.effort_limits = Some(vec![0.8 * free.peak_torque_joint[0], 10.0]);
    let s = run(spec).unwrap().summary;
    let fall = s.fall.expect("falls with 80% of the torque it needs");
    assert!(fall.t > 0.5 && fall.t < 13.4, "fall at {}", fall.t);
    // the whole schedule with limits above its peaks: positive margins reported
    let full = run(paper_spec()).unwrap().summary;
    let mut spec = paper_spec();
    spec.effort_limits = Some(vec![5.0, 5.0]);
    let s = run(spec).unwrap().summary;
    assert!(!s.fallen);
    for k in 0..2 {
        let expect = 1.0 - full.peak_torque_joint[k] / 5.0;
        assert!(
            expect > 0.0 && (s.torque_margin[k] - expect).abs() < 1e-12,
            "margin {} vs {expect}",
            s.torque_margin[k]
        );
    }
    assert_eq!(s.saturated_fraction, vec![0.0, 0.0]);
}

#[test]
fn zero_order_hold_and_seeded_noise() {
    let mut spec = paper_spec();
    spec.duration = 6.0;
    spec.control = ControlMode::ZeroOrderHold { rate: 500.0 };
    spec.noise = Some(SensorNoise { seed: 42, q_std: 1e-4, qd_std: 1e-3 });
    let a = run(spec.clone()).unwrap();
    assert!(!a.summary.fallen, "{:?}", a.summary.fall);
    let b = run(spec.clone()).unwrap();
    assert_eq!(a.trace.column("q1"), b.trace.column("q1"), "same seed, same run");
    spec.noise = Some(SensorNoise { seed: 43, q_std: 1e-4, qd_std: 1e-3 });
    let c = run(spec.clone()).unwrap();
    assert_ne!(a.trace.column("q1"), c.trace.column("q1"), "another seed, another run");
    // the torque is held between control samples (every 2 steps at 500 Hz with dt = 1 ms)
    let tau = a.trace.column("tau_q2").unwrap();
    for k in (1000..1100).step_by(2) {
        assert_eq!(tau[k], tau[k + 1], "held over the control period at step {k}");
    }
    // a control period that is not a whole number of steps is an error
    spec.control = ControlMode::ZeroOrderHold { rate: 300.0 };
    assert!(run(spec).is_err());
}

#[test]
fn velocity_gain_near_zero_is_reported_not_nan() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/gv_near_zero.toml");
    let sc = Scenario::from_file(std::path::Path::new(path)).unwrap();
    let r = run(sc.spec).unwrap();
    let s = &r.summary;
    let fall = s.fall.as_ref().expect("driving Gv(y2) to zero makes the robot fall");
    assert!(fall.t > 1.0 && fall.t < 6.0, "fall at {}", fall.t);
    assert!(fall.gv_y2.abs() < 0.005, "the fall is reported with its velocity gain {}", fall.gv_y2);
    // Gv(y2) fell from 0.0126 (upright) towards zero before the fall
    let gv = r.trace.column("Gv_y2").unwrap();
    assert!((gv[0] - 0.0126).abs() < 1e-3);
    assert!(s.gv_min_abs < 0.4 * gv[0]);
    for (name, col) in r.trace.names.iter().zip(&r.trace.columns) {
        assert!(col.iter().all(|x| x.is_finite()), "column {name} has a non-finite value");
    }
    assert!(s.peak_torque.is_finite() && s.tc_min.is_finite());
    assert!(!matches!(fall.kind, FallKind::Diverged));
}

#[test]
fn double_pendulum_step_and_ramp() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/double_pendulum_step_ramp.toml");
    let sc = Scenario::from_file(std::path::Path::new(path)).unwrap();
    let r = run(sc.spec).unwrap();
    let s = &r.summary;
    assert!(!s.fallen, "{:?}", s.fall);
    // the step is reached, then the ramp's end
    let y2_at = |t: f64| window(&r.trace, "y2", t, t + 1e-6).next().unwrap();
    assert!((y2_at(2.9) - 0.5).abs() < 0.01, "after the step: {}", y2_at(2.9));
    assert!((y2_at(8.0) + 0.5).abs() < 0.01, "after the ramp: {}", y2_at(8.0));
    // during the ramp, eq. 31 makes the tracking error small next to the run without it
    let err = |col: &str| {
        let y: Vec<f64> = window(&r.trace, col, 4.0, 5.0).collect();
        let c: Vec<f64> = window(&r.trace, "y2c", 4.0, 5.0).collect();
        y.iter().zip(&c).fold(0.0_f64, |a, (y, c)| a.max((y - c).abs()))
    };
    assert!(err("y2o") > 3.0 * err("y2"), "ramp error {} vs {} without feed-forward", err("y2"), err("y2o"));
    // no y3 for the double pendulum: the y3 columns are zero
    assert!(r.trace.column("y3").unwrap().iter().all(|x| *x == 0.0));
    assert!(s.final_cx.abs() < 1e-6);
}

#[test]
fn a_y3_command_far_from_balance_null_space_still_balances() {
    // a smooth y3 excursion with the paper's Y3 compensation (eq. 41)
    let mut spec = paper_spec();
    spec.schedule.clear();
    spec.duration = 5.0;
    spec.y2c = Command::hold(0.0);
    spec.y3c = vec![
        Command::new(
            0.0,
            vec![Segment::new(
                0.5,
                2.5,
                Shape::Smooth {
                    from: 0.0,
                    to: 1.0,
                    smoothness: planar::balance::commands::Smoothness::Septic,
                },
            )],
        )
        .unwrap(),
    ];
    let r = run(spec).unwrap();
    assert!(!r.summary.fallen);
    let y3: Vec<f64> = window(&r.trace, "y3", 0.0, 5.0).collect();
    let y3c: Vec<f64> = window(&r.trace, "y3c", 0.0, 5.0).collect();
    let e = y3.iter().zip(&y3c).fold(0.0, |a: f64, (y, c)| a.max((y - c).abs()));
    assert!(e < 1e-3, "the y3 PD law with exact inverse dynamics tracks a smooth command: {e}");
}
