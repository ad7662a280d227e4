//! A real URDF robot balancing on a point foot: ODRI's Bolt from
//! example-robot-data, reduced to its sagittal plane and re-rooted at its right foot
//! (`scenarios/bolt_point_foot.toml`); and the ground-contact fall, found by the parry query on
//! the link shapes.

use planar::balance::experiment::{ExperimentSpec, FallKind, balance_support_angle, run};
use planar::multibody::{Data, center_of_mass, forward_kinematics};
use planar::scenario::Scenario;

fn bolt() -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/bolt_point_foot.toml");
    Scenario::from_file(std::path::Path::new(path)).unwrap()
}

#[test]
fn bolt_balances_on_a_point_foot_while_moving_its_other_joints() {
    let s = bolt();
    let m = &s.spec.model;
    let names = m.joint_names_in_order();
    assert_eq!(names, ["support", "FR_KFE", "FR_HFE", "FL_HFE", "FL_KFE"]);
    // the whole robot's mass is kept (the locked abduction joints weld the shoulders)
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/robots/bolt/bolt.urdf"))
            .unwrap();
    let file_mass: f64 = text
        .split("<mass value=\"")
        .skip(1)
        .map(|t| t.split('"').next().unwrap().parse::<f64>().unwrap())
        .sum();
    assert!((m.total_mass() - file_mass).abs() < 1e-12, "{} vs {file_mass}", m.total_mass());
    // the balanced start: centre of mass straight above the foot
    let c = center_of_mass(m, &mut Data::new(m), &s.spec.q0).unwrap();
    assert!(c[0].abs() < 1e-12 && c[1] > 0.3, "{c:?}");
    let mut spec = s.spec.clone();
    spec.compare_without_feedforward = false;
    let r = run(spec).unwrap();
    let sum = &r.summary;
    assert!(!sum.fallen, "{:?}", sum.fall);
    assert!(sum.min_reaction_y > 5.0, "the foot stays loaded: {}", sum.min_reaction_y);
    assert!(sum.peak_friction < 0.3, "{}", sum.peak_friction);
    assert!(sum.final_cx.abs() < 1e-4, "balanced at the end: {}", sum.final_cx);
    // the trunk and swing-leg commands (y3) are tracked closely, the balancing y2 within 0.15 rad
    let col = |n: &str| r.trace.column(n).unwrap();
    let err = |a: &str, b: &str| col(a).iter().zip(col(b)).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    for (c, y) in [("y3c", "y3"), ("y3c_2", "y3_2"), ("y3c_3", "y3_3")] {
        assert!(err(c, y) < 5e-3, "{y}: {}", err(c, y));
    }
    assert!(err("y2c", "y2") < 0.15, "y2: {}", err("y2c", "y2"));
    // the swing hip really moved (0.2 to 1.0 rad) and the robot ends where it was told
    let fl = col("FL_HFE");
    assert!(fl.iter().cloned().fold(0.0, f64::max) > 0.95 && fl.iter().cloned().fold(9.0, f64::min) < 0.25);
    let last = r.trace.len() - 1;
    assert!((col("y2")[last] - 0.3).abs() < 1e-3 && col("y3")[last].abs() < 1e-3);
    assert!(sum.tc_min > 0.2 && sum.tc_max < 0.22, "{} {}", sum.tc_min, sum.tc_max);
}

#[test]
fn a_link_below_the_ground_is_a_fall_naming_the_link() {
    // the triple pendulum with its second link folded down: the far end of link 2 (the joint of
    // link 3) is below the support at t = 0
    let mut spec = ExperimentSpec::paper_section5();
    spec.compare_without_feedforward = false;
    spec.q0 = vec![0.0, 2.6, 0.0];
    spec.duration = 0.01;
    let mut d = Data::new(&spec.model);
    forward_kinematics(&spec.model, &mut d, &spec.q0).unwrap();
    let lowest = (2..spec.model.nb())
        .flat_map(|i| {
            let m = &spec.model;
            [
                d.x_world()[i].inv_apply_point([0.0, 0.0])[1],
                d.x_world()[i].inv_apply_point(m.inertias()[i].com())[1],
            ]
        })
        .fold(f64::INFINITY, f64::min);
    assert!(lowest < -0.05);
    let r = run(spec.clone()).unwrap();
    let fall = r.summary.fall.expect("a fall");
    assert_eq!(fall.t, 0.0);
    match fall.kind {
        FallKind::GroundContact { body, height } => {
            assert_eq!(body, "link3");
            assert!((height - lowest).abs() < 1e-12, "{height} vs {lowest}");
        }
        other => panic!("{other:?}"),
    }
    // with the ground check off, what is left is the lift-off this folded start causes
    spec.falls.ground_contact = false;
    let r = run(spec).unwrap();
    assert!(matches!(r.summary.fall.map(|f| f.kind), Some(FallKind::LiftOff { .. })));
}

#[test]
fn balanced_start_errors() {
    let mut spec = ExperimentSpec::paper_section5();
    let mut q = vec![0.0, 0.4, -0.2];
    let support = spec.support.clone();
    let delta = balance_support_angle(&spec.model, &support, &mut q).unwrap();
    assert!((q[0] - delta).abs() < 1e-15);
    let c = center_of_mass(&spec.model, &mut Data::new(&spec.model), &q).unwrap();
    assert!(c[0].abs() < 1e-12);
    // a joint that is not on the base, and no such joint
    let second = spec.model.joint_names_in_order()[1].clone();
    assert!(balance_support_angle(&spec.model, &second, &mut q).is_err());
    assert!(balance_support_angle(&spec.model, "nope", &mut q).is_err());
    spec.q0 = vec![0.0; 2];
    assert!(balance_support_angle(&spec.model, &support, &mut spec.q0).is_err(), "wrong length");
}

#[test]
fn urdf_reduction_and_named_state_errors_name_the_key() {
    use planar::scenario::ScenarioError;
    let bad = |text: &str, key: &str, line: usize| match Scenario::from_str_named(text, "t.toml") {
        Err(ScenarioError::Invalid { key: k, line: l, .. }) => {
            assert_eq!((k.as_str(), l), (key, line), "{text}")
        }
        other => panic!("{other:?}"),
    };
    bad(
        "[robot]\nmodel = \"triple-pendulum\"\nreduction = { lock_nonplanar = true }\n",
        "robot.reduction",
        3,
    );
    bad("[robot]\nmodel = \"triple-pendulum\"\nq0 = { q2 = 0.1, knee = 0.2 }\n", "robot.q0.knee", 3);
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/robots/bolt/bolt.urdf");
    bad(
        &format!("[robot]\nurdf = \"{urdf}\"\nreduction = {{ plane = \"xq\" }}\n"),
        "robot.reduction.plane",
        3,
    );
    // Bolt's hip abduction joints do not move in the sagittal plane: without the lock it is an
    // error from the loader, named under robot.urdf
    bad(&format!("[robot]\nurdf = \"{urdf}\"\n"), "robot.urdf", 2);
    // the named state sets just those joints
    let s = Scenario::from_str_named("[robot]\nmodel = \"triple-pendulum\"\nq0 = { q3 = -0.4 }\n", "t.toml")
        .unwrap();
    assert_eq!(s.spec.q0, vec![0.0, 0.0, -0.4]);
}
