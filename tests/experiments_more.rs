//! More experiments: the looped robot of the balance plugin (a leg with a
//! crossed four-bar knee) balancing under smooth commands, through the experiment runner and
//! its scenario file (`scenarios/four_bar_knee.toml`), checked against a closed loop written out
//! by hand around `multibody::loops::LoopSimulator` (Baumgarte stabilisation and projection, an
//! independent stepping code) and against the momentum balance of the whole robot.

use planar::balance::Error;
use planar::balance::commands::{Command, Segment, Shape, Smoothness};
use planar::balance::experiment::{Experiment, ExperimentSpec, ModelError, run};
use planar::balance::robots::four_bar_knee;
use planar::balance::{
    BalanceSystem, Controller, Mapping, Poles, Reference, Settings, Workspace, plant_gains,
};
use planar::multibody::loops::{Independent, LoopData, LoopSimOptions, LoopSimulator, constraint_residual};
use planar::multibody::{Data, center_of_mass};
use planar::scenario::Scenario;

/// The hand-written closed loop: returns the final state, the balance pole 1.35 / Tc, the
/// smallest vertical ground force the controller predicted and the largest loop residual.
fn hand_written_run() -> (Vec<f64>, f64, f64, f64) {
    let model = four_bar_knee().unwrap();
    let (mut q, mut qd) = (vec![0.0; model.nv()], vec![0.0; model.nv()]);
    let names = ["knee", "hip"];
    // y2 = the knee (the larger velocity gain at the upright pose), y3 = the hip
    let probe = BalanceSystem::with_loops(&model, "ankle", Mapping::identity(2).unwrap(), &names).unwrap();
    let mut ws = Workspace::new(&probe);
    let gv = plant_gains(&probe, &mut ws, &q, &qd).unwrap().gv_joints.clone();
    let k = if gv[0].abs() >= gv[1].abs() { 0 } else { 1 };
    assert_eq!(k, 0, "the knee has the larger velocity gain: {gv:?}");
    let tc = ws.gains().tc.real().expect("upright");
    let p = 1.35 / tc;
    eprintln!("upright: Tc = {tc} s, p = 1.35 / Tc = {p} rad/s");
    let sys =
        BalanceSystem::with_loops(&model, "ankle", Mapping::single_joint(2, k).unwrap(), &names).unwrap();
    let settings = Settings { poles: Poles::Repeated(p), ..Default::default() };
    let mut ctrl = Controller::new(sys, settings).unwrap();
    let y2c = Command::new(
        0.0,
        vec![Segment::new(3.0, 4.0, Shape::Smooth { from: 0.0, to: 0.05, smoothness: Smoothness::Septic })],
    )
    .unwrap();
    let y3c = Command::new(
        0.0,
        vec![Segment::new(0.5, 2.5, Shape::Smooth { from: 0.0, to: 0.3, smoothness: Smoothness::Quintic })],
    )
    .unwrap();
    let mut r = Reference::zero(2);
    let ld =
        LoopData::with_independent(&model, Independent::named(&model, &["ankle", "knee", "hip"]).unwrap())
            .unwrap();
    let opts = LoopSimOptions::default();
    let mut sim = LoopSimulator::with_data(&model, ld, opts);
    let (mut min_fy, mut max_residual) = (f64::INFINITY, 0.0f64);
    for s in 0..7000 {
        let t = s as f64 * opts.dt;
        let mut control = |t: f64, q: &[f64], qd: &[f64], tau: &mut [f64], _: &mut [f64]| {
            let a = y2c.eval(t);
            r.y2 = [a.pos, a.vel, a.acc, a.jerk];
            let b = y3c.eval(t);
            r.y3[0] = [b.pos, b.vel, b.acc];
            ctrl.control(t, q, qd, &r, tau).expect("the controller works along the run");
        };
        sim.step(&model, t, &mut q, &mut qd, &mut control).unwrap();
        min_fy = min_fy.min(ctrl.output().ground.fy);
        max_residual = max_residual.max(sim.residual());
    }
    (q, p, min_fy, max_residual)
}

#[test]
fn four_bar_knee_leg_balances_under_commands() {
    let model = four_bar_knee().unwrap();
    let (q, _, min_fy, max_residual) = hand_written_run();
    let sys =
        BalanceSystem::with_loops(&model, "ankle", Mapping::single_joint(2, 0).unwrap(), &["knee", "hip"])
            .unwrap();
    let mut y = vec![0.0; 2];
    sys.y_from_q(&q, &mut y).unwrap();
    assert!((y[0] - 0.05).abs() < 1e-3, "y2 {} (command 0.05)", y[0]);
    assert!((y[1] - 0.3).abs() < 1e-3, "y3 {} (command 0.3)", y[1]);
    let c = center_of_mass(&model, &mut Data::new(&model), &q).unwrap();
    assert!(c[0].abs() < 1e-4, "balanced at the end: c_x {}", c[0]);
    assert!(min_fy > 0.0, "the foot stays down");
    assert!(max_residual < 1e-9, "the loop stays closed: {max_residual:e}");
}

fn four_bar_scenario() -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/four_bar_knee.toml");
    Scenario::from_file(std::path::Path::new(path)).unwrap()
}

#[test]
fn four_bar_knee_scenario_balances_through_the_runner() {
    let sc = four_bar_scenario();
    let model = sc.spec.model.clone();
    assert_eq!(sc.spec.independent, ["knee", "hip"]);
    let start = std::time::Instant::now();
    let rec = run(sc.spec.clone()).unwrap();
    eprintln!("four-bar knee scenario (with the y2o run): {:.3} s", start.elapsed().as_secs_f64());
    let s = &rec.summary;
    assert!(!s.fallen, "{:?}", s.fall);
    assert!(s.comparison_fall.is_none(), "without feed-forward too: {:?}", s.comparison_fall);
    assert!(s.loop_residual < 1e-9, "the loop stays closed: {:e}", s.loop_residual);
    let tr = &rec.trace;
    let col = |n: &str| tr.column(n).unwrap_or_else(|| panic!("column {n}: {:?}", tr.names));
    // one angle column per tree joint, torques and velocity gains for the actuated ones only
    for j in ["ankle", "knee", "knee_follow", "knee_rear", "hip", "tau_knee", "tau_hip", "Gv_knee", "Gv_hip"]
    {
        col(j);
    }
    for j in ["tau_ankle", "tau_knee_follow", "tau_knee_rear", "Gv_knee_follow"] {
        assert!(tr.column(j).is_none(), "no column {j}");
    }
    // y2 is the knee, y3 the hip (G = I over (knee, hip))
    let (y2, y3, hip, knee) = (col("y2"), col("y3"), col("hip"), col("knee"));
    assert!(y2.iter().zip(knee).chain(y3.iter().zip(hip)).all(|(a, b)| a == b));
    // commands tracked at the end, balanced
    let last = tr.len() - 1;
    assert!((y2[last] - col("y2c")[last]).abs() < 1e-3, "y2 {} vs 0.05", y2[last]);
    assert!((y3[last] - col("y3c")[last]).abs() < 1e-3, "y3 {} vs 0.3", y3[last]);
    assert!((col("y2c")[last] - 0.05).abs() < 1e-15 && (col("y3c")[last] - 0.3).abs() < 1e-15);
    let q_end: Vec<f64> =
        ["ankle", "knee", "knee_follow", "knee_rear", "hip"].iter().map(|j| col(j)[last]).collect();
    let c = center_of_mass(&model, &mut Data::new(&model), &q_end).unwrap();
    assert!(c[0].abs() < 1e-4 && s.final_cx.abs() < 1e-4, "balanced: c_x {} ({})", c[0], s.final_cx);
    assert!(s.min_reaction_y > 0.0, "the foot stays down");
    // the recorded dependent angles close the loop (an independent evaluation of phi)
    let mut ld = LoopData::new(&model);
    let joints = ["ankle", "knee", "knee_follow", "knee_rear", "hip"];
    let q_at = |k: usize| -> Vec<f64> { joints.iter().map(|j| col(j)[k]).collect() };
    for k in (0..tr.len()).step_by(500) {
        let r = constraint_residual(&model, &mut ld, &q_at(k)).unwrap();
        assert!(r < 1e-9, "phi at row {k}: {r:e}");
    }
    // the support reaction is the momentum balance m c_ddot = f + m g (c_ddot by central
    // differences of the recorded motion, 1 ms apart; away from the commands' segment ends,
    // where the jerk of c jumps and the difference quotient is off by (jump) h / 6)
    let m: f64 = model.inertias().iter().map(|i| i.m).sum();
    let g = model.gravity();
    let t = col("t");
    let (rx, ry) = (col("reaction_x"), col("reaction_y"));
    let mut data = Data::new(&model);
    let (mut worst, mut dynamic, mut at) = (0.0f64, 0.0f64, 0.0);
    for k in 1..tr.len() - 1 {
        if !((0.51..=2.49).contains(&t[k]) || (3.01..=3.99).contains(&t[k])) {
            continue;
        }
        let h = t[k + 1] - t[k];
        let cm = center_of_mass(&model, &mut data, &q_at(k - 1)).unwrap();
        let c0 = center_of_mass(&model, &mut data, &q_at(k)).unwrap();
        let cp = center_of_mass(&model, &mut data, &q_at(k + 1)).unwrap();
        for a in 0..2 {
            let c_ddot = (cp[a] - 2.0 * c0[a] + cm[a]) / (h * h);
            let f = [rx[k], ry[k]][a];
            let e = (m * c_ddot - (f + m * g[a])).abs();
            if e > worst {
                worst = e;
                at = t[k];
            }
            dynamic = dynamic.max((f + m * g[a]).abs());
        }
    }
    eprintln!(
        "momentum balance: largest |m c_ddot - (f + m g)| {worst:.3e} N (t = {at:.3} s), dynamic part up to {dynamic:.3} N"
    );
    assert!(dynamic > 0.5, "the motion is vigorous enough to test: {dynamic} N");
    assert!(worst < 1e-4 * dynamic, "momentum balance off by {worst:e} N at t = {at}");
}

#[test]
fn runner_matches_the_hand_written_loop() {
    let (q_hand, p, _, _) = hand_written_run();
    let mut spec = four_bar_scenario().spec;
    spec.compare_without_feedforward = false;
    spec.settings.poles = Poles::Repeated(p);
    let mut e = Experiment::new(spec).unwrap();
    e.run();
    assert!(e.plant().has_loops() && e.plant().residual() < 1e-12, "on the loop: {:e}", e.plant().residual());
    let (q, _) = e.state();
    let diff = q.iter().zip(&q_hand).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    eprintln!("runner against the hand-written loop: largest difference of the final q {diff:.2e}");
    assert!(diff < 1e-8, "runner {q:?} vs hand-written {q_hand:?} (max difference {diff:e})");
}

#[test]
fn four_bar_knee_balances_with_a_model_error() {
    // the controller's model: 5% heavier, 2% longer (the loop joints' frames scale too, so its
    // loop closes at the same angles)
    let mut spec = four_bar_scenario().spec;
    spec.compare_without_feedforward = false;
    spec.model_error = Some(ModelError { mass_scale: vec![1.05], length_scale: 1.02 });
    let rec = run(spec).unwrap();
    let s = &rec.summary;
    assert!(!s.fallen, "{:?}", s.fall);
    let tr = &rec.trace;
    let last = tr.len() - 1;
    let err = |a: &str, b: &str| (tr.column(a).unwrap()[last] - tr.column(b).unwrap()[last]).abs();
    // the controller balances its own model, so y2 settles off its command by what the real
    // robot needs to stand (the knee compensates the error); the hip still tracks
    eprintln!(
        "model error: final |y2 - y2c| {:.3e}, |y3 - y3c| {:.3e}, c_x {:.3e}",
        err("y2", "y2c"),
        err("y3", "y3c"),
        s.final_cx
    );
    assert!(err("y2", "y2c") < 0.05 && err("y3", "y3c") < 5e-3, "{} {}", err("y2", "y2c"), err("y3", "y3c"));
    let model = four_bar_knee().unwrap();
    let q: Vec<f64> = model.joint_names_in_order().iter().map(|j| tr.column(j).unwrap()[last]).collect();
    let c = center_of_mass(&model, &mut Data::new(&model), &q).unwrap();
    assert!(c[0].abs() < 1e-3, "the real robot stands balanced: c_x {}", c[0]);
    assert!(s.loop_residual < 1e-9);
}

#[test]
fn looped_spec_needs_its_independent_joints() {
    let mut spec = four_bar_scenario().spec;
    for (list, needle) in [
        (vec![], "name its 2 independent"),
        (vec!["knee"], "name its 2 independent"),
        (vec!["knee", "elbow"], "no joint `elbow`"),
        (vec!["ankle", "hip"], "support"),
        (vec!["hip", "hip"], "twice"),
    ] {
        spec.independent = list.iter().map(|s| s.to_string()).collect();
        match Experiment::new(spec.clone()) {
            Err(Error::ExperimentSetting { what: "independent", reason }) => {
                assert!(reason.contains(needle), "{list:?}: {reason}")
            }
            Err(e) => panic!("{list:?}: {e}"),
            Ok(_) => panic!("{list:?} accepted"),
        }
    }
    let mut tree = ExperimentSpec::paper_section5();
    tree.independent = vec!["q2".into(), "q3".into()];
    assert!(matches!(Experiment::new(tree), Err(Error::ExperimentSetting { what: "independent", .. })));
    // the order does not matter: G's rows follow the model order
    let mut swapped = four_bar_scenario().spec;
    swapped.independent = vec!["hip".into(), "knee".into()];
    swapped.duration = 0.5;
    swapped.compare_without_feedforward = false;
    let a = run(swapped.clone()).unwrap();
    swapped.independent = vec!["knee".into(), "hip".into()];
    let b = run(swapped).unwrap();
    assert_eq!(a.trace.columns, b.trace.columns);
}

#[test]
fn urdf_triple_pendulum_reproduces_the_built_in() {
    use planar::balance::experiment::run;
    use planar::scenario::Scenario;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/urdf_triple_pendulum.toml");
    let mut urdf = Scenario::from_file(std::path::Path::new(path)).unwrap();
    urdf.spec.compare_without_feedforward = false;
    let mut builtin = Scenario::paper_section5();
    builtin.spec.compare_without_feedforward = false;
    let (a, b) = (run(urdf.spec).unwrap(), run(builtin.spec).unwrap());
    assert!(!a.summary.fallen, "{:?}", a.summary.fall);
    // the URDF's axes point along +y (into the page of the x-z plane): the mirror image of the
    // built-in robot, with the same Tc and Y1 of opposite sign (Y1 = c_y / (I Gv), Gv flips)
    assert!((a.summary.tc_min - b.summary.tc_min).abs() < 1e-9);
    assert!((a.summary.tc_max - b.summary.tc_max).abs() < 1e-9);
    for (x, y) in a.summary.segments.iter().zip(&b.summary.segments) {
        for (u, v) in [(x.y1_min, -y.y1_max), (x.y1_max, -y.y1_min), (x.y1_start, -y.y1_start)] {
            assert!((u - v).abs() < 1e-6 * v.abs(), "Y1 {u} vs {v}");
        }
    }
    let (qa, qb) = (a.trace.column("q1").unwrap(), b.trace.column("q1").unwrap());
    assert!(
        qa.iter().zip(qb).all(|(x, y)| (x - y).abs() < 1e-6),
        "q1 equal (commands in the URDF's own sense)"
    );
}
