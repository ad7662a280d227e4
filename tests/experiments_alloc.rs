//! The closed-loop step allocates nothing after setup (a counting global allocator), across the
//! whole section-5 schedule including the G switch at 13.5 s, and for the looped robot (the
//! four-bar knee leg of `scenarios/four_bar_knee.toml`), and under the LQR baseline.

use planar::balance::experiment::{ControlMode, Experiment, ExperimentSpec, SensorNoise};
use planar_testkit::count;

#[global_allocator]
static GLOBAL: planar_testkit::Counting = planar_testkit::Counting;

fn steps_allocate(spec: ExperimentSpec) -> usize {
    let mut e = Experiment::new(spec).unwrap();
    let before = count();
    let mut n = 0;
    while e.step() {
        n += 1;
    }
    let after = count();
    assert!(e.fall().is_none());
    assert!(n > 1000);
    after - before
}

#[test]
fn experiment_steps_do_not_allocate() {
    let mut spec = ExperimentSpec::paper_section5();
    spec.compare_without_feedforward = false;
    let mut no_switch = spec.clone();
    no_switch.schedule.clear();
    assert_eq!(steps_allocate(no_switch), 0, "continuous control, the whole schedule without the G switch");
    // the G switch at 13.5 s (`Mapping::set` inverts the new G in place)
    assert_eq!(steps_allocate(spec.clone()), 0, "continuous control with the G switch");
    spec.duration = 3.0;
    spec.control = ControlMode::ZeroOrderHold { rate: 500.0 };
    spec.noise = Some(SensorNoise { seed: 3, q_std: 1e-5, qd_std: 1e-4 });
    assert_eq!(steps_allocate(spec), 0, "zero-order hold with noise");
}

#[test]
fn steps_at_the_joint_limits_do_not_allocate() {
    // section 5 with q3 limited to +-0.5 rad: the y3 ramp to 1.5 rad (10.5-12.5 s) drives q3
    // into its stop, where it rests; the stops and the contacts' record allocate nothing
    let mut spec = ExperimentSpec::paper_section5();
    spec.compare_without_feedforward = false;
    spec.duration = 13.0;
    let mut b = planar::multibody::ModelBuilder::from_model(&spec.model);
    b.update_joint_limits("q3", |l| (l.lower, l.upper) = (-0.5, 0.5)).unwrap();
    spec.model = b.build().unwrap();
    let mut e = Experiment::new(spec).unwrap();
    let before = count();
    while e.step() {}
    let after = count();
    assert_eq!(after - before, 0);
    let r = e.finish();
    assert!(r.summary.limit_contacts >= 1, "q3 touched its stop");
}

#[test]
fn looped_experiment_steps_do_not_allocate() {
    // the leg with a four-bar knee: projected constrained dynamics at every stage, the
    // projection back onto the loop after every step, the reaction with the closure forces
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/four_bar_knee.toml");
    let mut spec = planar::scenario::Scenario::from_file(std::path::Path::new(path)).unwrap().spec;
    spec.compare_without_feedforward = false;
    spec.duration = 4.0;
    assert_eq!(steps_allocate(spec.clone()), 0, "looped plant, continuous control");
    spec.control = ControlMode::ZeroOrderHold { rate: 500.0 };
    spec.noise = Some(SensorNoise { seed: 5, q_std: 1e-6, qd_std: 1e-5 });
    assert_eq!(steps_allocate(spec), 0, "looped plant, zero-order hold with noise");
}

#[test]
fn lqr_experiment_steps_do_not_allocate() {
    // the LQR baseline with the start's gain on Bolt (a real robot, zero-order hold at 1 kHz)
    // and on the first 11 s of section 5 (before it falls with that gain)
    for (file, duration) in [("bolt_point_foot_lqr.toml", 6.0), ("section5_lqr.toml", 11.0)] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(file);
        let mut spec = planar::scenario::Scenario::from_file(&path).unwrap().spec;
        if let planar::balance::experiment::ControlLaw::Lqr(w) = &mut spec.law {
            w.relinearize = None;
        }
        spec.duration = duration;
        assert_eq!(steps_allocate(spec), 0, "{file}");
    }
}
