//! The LQR baseline through scenarios and the experiment runner: its keys are checked with key
//! and line, its closed loop returns to the balanced pose, it tracks a command, and the CLI runs
//! it (exit 2 on a bad kind).

use planar::balance::experiment::{ControlLaw, run};
use planar::balance::lqr::LqrWeights;
use planar::scenario::{Scenario, ScenarioError};

const HEAD: &str = "[robot]\nmodel = \"triple-pendulum\"\n";

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_str_named(text, "test.toml")
}

fn invalid(text: &str) -> (String, usize, String) {
    match parse(text) {
        Err(ScenarioError::Invalid { key, line, reason, .. }) => (key, line, reason),
        other => panic!("expected an invalid value, got {other:?}"),
    }
}

#[test]
fn lqr_keys_parse_into_the_spec() {
    let s = parse(&format!(
        "{HEAD}[controller]\nkind = \"lqr\"\n[controller.lqr]\nq_position = [10.0, 20.0, 30.0]\nr = 0.5\n"
    ))
    .unwrap();
    let w = LqrWeights {
        q_position: vec![10.0, 20.0, 30.0],
        q_velocity: vec![1.0],
        r: vec![0.5],
        relinearize: None,
    };
    assert_eq!(s.spec.law, ControlLaw::Lqr(w));
    // the comparison without feed-forward belongs to the featherstone controller
    assert!(!s.spec.compare_without_feedforward);
    let s = parse(&format!("{HEAD}[controller]\nkind = \"featherstone\"\n")).unwrap();
    assert_eq!(s.spec.law, ControlLaw::Featherstone);
    assert!(s.spec.compare_without_feedforward);
    assert_eq!(parse(HEAD).unwrap().spec.law, ControlLaw::Featherstone);
}

#[test]
fn bad_lqr_keys_name_key_and_line() {
    let (key, line, reason) = invalid(&format!("{HEAD}[controller]\nkind = \"pid\"\n"));
    assert_eq!((key.as_str(), line), ("controller.kind", 4), "{reason}");
    assert!(reason.contains("pid"), "{reason}");
    let (key, line, _) = invalid(&format!("{HEAD}[controller]\nkind = \"lqr\"\np = 7.0\n"));
    assert_eq!((key.as_str(), line), ("controller.p", 5));
    let (key, line, reason) =
        invalid(&format!("{HEAD}[controller]\nkind = \"lqr\"\n[controller.lqr]\nq_position = [1.0, 2.0]\n"));
    assert_eq!((key.as_str(), line), ("controller.lqr.q_position", 6), "{reason}");
    let (key, line, _) = invalid(&format!("{HEAD}[controller]\nkind = \"lqr\"\n[controller.lqr]\nr = 0.0\n"));
    assert_eq!((key.as_str(), line), ("controller.lqr.r", 6));
    let (key, line, _) = invalid(&format!("{HEAD}[controller.lqr]\nr = 1.0\n"));
    assert_eq!((key.as_str(), line), ("controller.lqr", 3));
    let (key, _, _) = invalid(&format!(
        "{HEAD}[controller]\nkind = \"lqr\"\n[simulation]\ncompare_without_feedforward = true\n"
    ));
    assert_eq!(key, "simulation.compare_without_feedforward");
    match parse(&format!("{HEAD}[controller]\nkind = \"lqr\"\n[controller.lqr]\nqq = 1.0\n")) {
        Err(ScenarioError::Parse { line, message, .. }) => {
            assert_eq!(line, 6, "{message}");
            assert!(message.contains("qq"), "{message}");
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn lqr_returns_to_the_balanced_pose_after_a_push() {
    // started at rest with the support turned 0.05 rad from balance: the regulator brings the
    // whole state back to the balanced pose of q_a = 0 (the support upright)
    let mut s = parse(&format!(
        "{HEAD}q0 = [0.05, 0.0, 0.0]\n[controller]\nkind = \"lqr\"\n[simulation]\nduration = 4.0\n"
    ))
    .unwrap();
    s.spec.record_every = 10;
    let rec = run(s.spec).unwrap();
    assert!(!rec.summary.fallen, "{:?}", rec.summary.fall);
    let last = rec.trace.len() - 1;
    for name in ["q1", "q2", "q3"] {
        let v = rec.trace.column(name).unwrap()[last];
        assert!(v.abs() < 1e-4, "{name} = {v}");
    }
    assert!(rec.summary.final_cx.abs() < 1e-5, "c_x = {}", rec.summary.final_cx);
}

#[test]
fn lqr_tracks_a_slow_ramp_of_y2() {
    let mut s = parse(&format!(
        "{HEAD}[[commands.y2.segment]]\nkind = \"smooth\"\nstart = 0.5\nend = 2.5\nfrom = 0.0\nto = 0.3\n\
         [controller]\nkind = \"lqr\"\n[simulation]\nduration = 5.0\n"
    ))
    .unwrap();
    s.spec.record_every = 10;
    let rec = run(s.spec).unwrap();
    assert!(!rec.summary.fallen, "{:?}", rec.summary.fall);
    let (y2, y2c) = (rec.trace.column("y2").unwrap(), rec.trace.column("y2c").unwrap());
    let last = y2.len() - 1;
    assert!((y2c[last] - 0.3).abs() < 1e-12);
    assert!((y2[last] - 0.3).abs() < 1e-3, "settles at the command: {}", y2[last]);
    // the centre of mass ends over the support: the reference's support angle is balanced
    assert!(rec.summary.final_cx.abs() < 1e-4, "c_x = {}", rec.summary.final_cx);
}

#[test]
fn cli_runs_the_lqr_scenario_and_refuses_an_unknown_kind() {
    let dir = std::env::temp_dir().join(format!("planar-lqr-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("lqr.toml");
    std::fs::write(
        &good,
        format!("{HEAD}q0 = [0.02, 0.0, 0.0]\n[controller]\nkind = \"lqr\"\n[simulation]\nduration = 0.5\n[output]\nplots = false\ngif = false\n"),
    )
    .unwrap();
    let out = dir.join("out");
    let res = std::process::Command::new(env!("CARGO_BIN_EXE_planar"))
        .args(["simulate", good.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(res.status.success(), "{}", String::from_utf8_lossy(&res.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["fallen"], serde_json::Value::Bool(false), "{summary}");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, format!("{HEAD}[controller]\nkind = \"lq\"\n")).unwrap();
    let res = std::process::Command::new(env!("CARGO_BIN_EXE_planar"))
        .args(["simulate", bad.to_str().unwrap(), "--out", dir.join("out2").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(res.status.code(), Some(2));
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(err.contains("controller.kind") && err.contains("line 4"), "{err}");
    assert!(!dir.join("out2").exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gain_scheduling_follows_a_large_y3_motion() {
    // y3 = q3 folds the top link by 1.5 rad, far from the start's linearisation; with a gain
    // scheduled every 0.1 rad the robot stays up and ends balanced at the command
    let text = format!(
        "{HEAD}[[commands.y3]]\ninitial = 0.0\n[[commands.y3.segment]]\nkind = \"ramp\"\nstart = 0.5\nend = 2.5\nfrom = 0.0\nto = 1.5\n\
         [controller]\nkind = \"lqr\"\n[controller.lqr]\nrelinearize = 0.1\n[simulation]\nduration = 5.0\n"
    );
    let mut s = parse(&text).unwrap();
    assert!(matches!(&s.spec.law, ControlLaw::Lqr(w) if w.relinearize == Some(0.1)));
    s.spec.record_every = 10;
    let mut e = planar::balance::experiment::Experiment::new(s.spec).unwrap();
    e.run();
    let k = e.controller().lqr().unwrap().relinearizations();
    assert!(k >= 10, "1.5 rad in steps of 0.1 rad: {k} gains");
    let rec = e.finish();
    assert!(!rec.summary.fallen, "{:?}", rec.summary.fall);
    let y3 = rec.trace.column("y3").unwrap();
    assert!((y3[y3.len() - 1] - 1.5).abs() < 1e-3, "y3 = {}", y3[y3.len() - 1]);
    assert!(rec.summary.final_cx.abs() < 1e-4, "c_x = {}", rec.summary.final_cx);
    let (key, _, _) =
        invalid(&format!("{HEAD}[controller]\nkind = \"lqr\"\n[controller.lqr]\nrelinearize = -1.0\n"));
    assert_eq!(key, "controller.lqr.relinearize");
}
