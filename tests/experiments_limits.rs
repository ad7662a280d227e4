//! Joint limits in the balance experiment: the plant stops a joint at its limit (the multibody
//! simulators' inelastic stops), every contact is reported with its joint, time and value, and
//! the outcome says so; `simulation.joint_limits = "ignore"` keeps the old behaviour.

mod common;

use planar::balance::experiment::{Experiment, run};
use planar::multibody::{LimitKind, LimitMode};
use planar::scenario::Scenario;

/// The triple pendulum of `tests/data/triple_pendulum_pos_y.urdf` with position limits of
/// +-0.5 rad on every joint (revolute instead of continuous).
fn limited_urdf(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(common::data("triple_pendulum_pos_y.urdf")).unwrap();
    let text = text.replace(
        "type=\"continuous\">",
        "type=\"revolute\">\n    <limit lower=\"-0.5\" upper=\"0.5\" effort=\"100\" velocity=\"20\"/>",
    );
    let p = dir.join("limited.urdf");
    std::fs::write(&p, text).unwrap();
    p
}

/// Balancing with y2 = q2, y3 = q3, and y3 ramped to 1.5 rad, beyond q3's limit.
fn scenario(urdf: &std::path::Path, limits: &str) -> String {
    format!(
        "name = \"ramp past the stop\"\n[robot]\nurdf = \"{}\"\nsupport = \"q1\"\n\
         [[commands.y3]]\n[[commands.y3.segment]]\nkind = \"ramp\"\nstart = 0.5\nend = 2.5\nfrom = 0.0\nto = 1.5\n\
         [controller]\np = 7.0\n[simulation]\nduration = 4.0\njoint_limits = \"{limits}\"\ncompare_without_feedforward = false\n\
         [output]\nplots = false\ngif = false\n",
        urdf.display()
    )
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("planar-limits-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_joint_ramped_past_its_limit_stops_there_and_the_contact_is_reported() {
    let d = scratch("lib");
    let urdf = limited_urdf(&d);
    let s = Scenario::from_str_named(&scenario(&urdf, "enforce"), "limited.toml").unwrap();
    assert_eq!(s.spec.limits, LimitMode::Enforce);
    let r = run(s.spec.clone()).unwrap();
    let q3 = r.trace.column("q3").unwrap();
    let max = q3.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    // the stop holds q3 at 0.5 rad (to round-off), where without limits it reaches 1.5
    assert!(max <= 0.5 + 1e-9, "q3 reached {max}");
    assert!((max - 0.5).abs() < 1e-9, "q3 rests on its stop: {max}");
    let first = r.summary.limit_events.iter().find(|c| c.joint == "q3").expect("a contact of q3");
    assert_eq!(first.kind, LimitKind::Upper);
    assert_eq!(first.value, 0.5);
    // the ramp passes 0.5 rad at t = 0.5 + 2 * 0.5 / 1.5 = 1.17 s; the contact comes with it
    assert!(first.t > 0.9 && first.t < 1.5, "contact at {}", first.t);
    assert!(r.summary.limit_contacts >= 1);
    assert_eq!(r.summary.limit_contacts, r.summary.limit_events.len());
    // without limits, the old behaviour: q3 follows the ramp past 0.5
    let mut spec = s.spec;
    spec.limits = LimitMode::Ignore;
    let free = run(spec).unwrap();
    let max_free = free.trace.column("q3").unwrap().iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    assert!(max_free > 1.4, "{max_free}");
    assert_eq!(free.summary.limit_contacts, 0);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_cli_says_the_joints_touched_their_limits() {
    let d = scratch("cli");
    let urdf = limited_urdf(&d);
    let toml = d.join("limited.toml");
    std::fs::write(&toml, scenario(&urdf, "enforce")).unwrap();
    let out = d.join("out");
    let (code, stdout, err) =
        common::run(&["simulate", toml.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(!stdout.contains("balanced throughout"), "{stdout}");
    assert!(stdout.contains("touched their limits") && stdout.contains("q3 upper 0.5000"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let events = json["limit_events"].as_array().unwrap();
    let e = events.iter().find(|e| e["joint"] == "q3").unwrap();
    assert_eq!(e["limit"], "upper");
    assert_eq!(e["value"], 0.5);
    assert!(e["t"].as_f64().unwrap() > 0.9);
    if json["fallen"] == false {
        assert_eq!(json["outcome"], "balanced_at_limits");
    }
    // ignored: the old outcome
    std::fs::write(&toml, scenario(&urdf, "ignore")).unwrap();
    let (code, stdout, err) =
        common::run(&["simulate", toml.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("balanced throughout") && !stdout.contains("joint-limit contact"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["limit_contacts"], 0);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_start_outside_the_limits_is_refused() {
    let d = scratch("start");
    let urdf = limited_urdf(&d);
    let text =
        scenario(&urdf, "enforce").replace("support = \"q1\"\n", "support = \"q1\"\nq0 = { q2 = 0.8 }\n");
    let s = Scenario::from_str_named(&text, "limited.toml").unwrap();
    let e = Experiment::new(s.spec.clone()).err().expect("outside the limits");
    assert!(e.to_string().contains("q2") && e.to_string().contains("0.8"), "{e}");
    let mut spec = s.spec;
    spec.limits = LimitMode::Ignore;
    assert!(Experiment::new(spec).is_ok());
    let _ = std::fs::remove_dir_all(&d);
}
