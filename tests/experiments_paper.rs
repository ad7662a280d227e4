//! The paper's section 5 reproduced: Tc, Y1 and no fall, both readings of
//! dY1/dt in eq. 32, the feed-forward comparison, and the scenario file against the built-in.

use planar::balance::Y1Dot;
use planar::balance::experiment::{Record, Summary, run, window};
use planar::scenario::Scenario;

fn within(ours: f64, paper: f64, tol: f64) -> bool {
    ((ours - paper) / paper).abs() <= tol
}

fn paper_run(y1_dot: Y1Dot, compare: bool) -> Record {
    let mut s = Scenario::paper_section5();
    s.spec.settings.y1_dot = y1_dot;
    s.spec.compare_without_feedforward = compare;
    run(s.spec).expect("the paper's scenario is valid")
}

fn y1_figures(s: &Summary) -> [f64; 5] {
    let (a, b) = (&s.segments[0], &s.segments[1]);
    [a.y1_min, a.y1_max, b.y1_start, b.y1_max, b.y1_min]
}

const PAPER_Y1: [f64; 5] = [26.0, 33.0, 282.0, 311.0, 88.0];

#[test]
fn default_scenario_reproduces_the_paper() {
    let r = paper_run(Y1Dot::Neglect, true);
    let s = &r.summary;
    assert!(!s.fallen, "fell: {:?}", s.fall);
    assert!(s.comparison_fall.is_none(), "the run without feed-forward fell: {:?}", s.comparison_fall);
    assert!(within(s.tc_min, 0.21, 0.02), "Tc min {}", s.tc_min);
    assert!(within(s.tc_max, 0.233, 0.02), "Tc max {}", s.tc_max);
    assert_eq!(s.segments.len(), 2, "one G switch at 13.5 s");
    assert!((s.segments[1].t_start - 13.5).abs() < 1e-9);
    for (ours, paper) in y1_figures(s).into_iter().zip(PAPER_Y1) {
        assert!(within(ours, paper, 0.05), "Y1 figure {ours} vs the paper's {paper}");
    }
    // the trace has the columns that docs/experiments.md lists
    for c in [
        "t",
        "y2c",
        "y2",
        "y2o",
        "y3c",
        "y3",
        "q1",
        "q2",
        "q3",
        "Tc",
        "Y1",
        "Gv_y2",
        "Gv_q2",
        "Gv_q3",
        "tau_q2",
        "tau_q3",
        "reaction_x",
        "reaction_y",
    ] {
        let col = r.trace.column(c).unwrap_or_else(|| panic!("column {c}"));
        assert_eq!(col.len(), 18001, "{c}");
        assert!(col.iter().all(|x| x.is_finite()), "{c} has a non-finite value");
    }
    // the foot stays down: the vertical reaction is positive
    assert!(s.min_reaction_y > 0.0);
    // G switch: Gv(y2) = Gv(q2) - Gv(q3) afterwards, = Gv(q2) before (section 5)
    let (t, gv, g2, g3) = (
        r.trace.column("t").unwrap(),
        r.trace.column("Gv_y2").unwrap(),
        r.trace.column("Gv_q2").unwrap(),
        r.trace.column("Gv_q3").unwrap(),
    );
    for k in (0..t.len()).step_by(97) {
        let expect = if t[k] < 13.5 { g2[k] } else { g2[k] - g3[k] };
        assert!((gv[k] - expect).abs() < 1e-9 * (1.0 + expect.abs()), "Gv_y2 at {}", t[k]);
    }
    // y3 = q2 + q3 is held at 1.5 over the final ramp, which moves q2 0 -> 1.5 and q3 1.5 -> 0
    let y3_final: Vec<f64> = window(&r.trace, "y3", 14.0, 18.0).collect();
    assert!(y3_final.iter().all(|y| (y - 1.5).abs() < 0.02), "y3 held at 1.5");
    let q2_end = *r.trace.column("q2").unwrap().last().unwrap();
    let q3_end = *r.trace.column("q3").unwrap().last().unwrap();
    assert!((q2_end - 1.5).abs() < 0.01 && q3_end.abs() < 0.01, "q2 {q2_end}, q3 {q3_end}");
}

#[test]
fn exact_dy1dt_reading_runs_and_is_the_worse_match() {
    let exact = paper_run(Y1Dot::Exact, false);
    let neglect = paper_run(Y1Dot::Neglect, false);
    let (e, n) = (&exact.summary, &neglect.summary);
    assert!(!e.fallen, "{:?}", e.fall);
    assert!(within(e.tc_min, 0.21, 0.02) && within(e.tc_max, 0.233, 0.02));
    // before the switch both readings agree with the paper
    for (k, paper) in PAPER_Y1.iter().enumerate().take(3) {
        assert!(within(y1_figures(e)[k], *paper, 0.05), "exact reading, Y1 figure {k}");
    }
    // the readings differ visibly after the switch, and the neglected one is the paper's:
    // the total deviation from the paper's five figures is smaller
    let dev =
        |s: &Summary| -> f64 { y1_figures(s).iter().zip(PAPER_Y1).map(|(o, p)| ((o - p) / p).abs()).sum() };
    assert!(dev(n) < dev(e), "neglected {} vs exact {}", dev(n), dev(e));
    let low = |s: &Summary| s.segments[1].y1_min;
    assert!((low(e) - low(n)).abs() > 0.05 * 88.0, "Y1 low: exact {} neglected {}", low(e), low(n));
}

#[test]
fn feedforward_improves_ramp_tracking() {
    let r = paper_run(Y1Dot::Neglect, true);
    let err = |col: &str, t0: f64, t1: f64| -> f64 {
        let y: Vec<f64> = window(&r.trace, col, t0, t1).collect();
        let c: Vec<f64> = window(&r.trace, "y2c", t0, t1).collect();
        y.iter().zip(&c).fold(0.0_f64, |a, (y, c)| a.max((y - c).abs()))
    };
    // the middle of the first ramp (2.5-4.5 s): with eq. 31 the steady ramp is tracked, without
    // it y2o lags by about |y2c-dot| times the loop's lag
    let with = err("y2", 3.5, 4.5);
    let without = err("y2o", 3.5, 4.5);
    assert!(without > 3.0 * with, "ramp error with feed-forward {with}, without {without}");
    // the sine (5.5-9.5 s) and the final ramp too
    assert!(err("y2o", 6.0, 9.5) > err("y2", 6.0, 9.5));
    let s = &r.summary.segments[1];
    assert!(s.max_tracking_error_without_feedforward.unwrap() > s.max_tracking_error);
}

#[test]
fn scenario_file_matches_the_built_in() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/section5.toml");
    let mut file = Scenario::from_file(std::path::Path::new(path)).expect("scenarios/section5.toml parses");
    let mut builtin = Scenario::paper_section5();
    file.spec.compare_without_feedforward = false;
    builtin.spec.compare_without_feedforward = false;
    let a = run(file.spec).unwrap().summary;
    let b = run(builtin.spec).unwrap().summary;
    assert_eq!(a.tc_min, b.tc_min);
    assert_eq!(a.tc_max, b.tc_max);
    assert_eq!(a.segments, b.segments);
    assert_eq!(a.peak_torque, b.peak_torque);
}
