//! The controller step allocates nothing after construction (a counting global allocator,
//! `planar_testkit::Counting`).

use planar_balance::{BalanceSystem, Controller, LowPass, Mapping, Reference, Settings};
use planar_multibody::models;
use planar_testkit::count;

#[global_allocator]
static GLOBAL: planar_testkit::Counting = planar_testkit::Counting;

#[test]
fn controller_step_allocates_nothing() {
    let model = models::triple_pendulum();
    let sys = BalanceSystem::new(&model, "q1", Mapping::balance_direction(&[1.0, -1.0]).unwrap()).unwrap();
    let settings = Settings {
        y3_filter: Some(LowPass { time_constant: 0.05, sample_period: 1e-3 }),
        ..Default::default()
    };
    let mut ctrl = Controller::new(sys, settings).unwrap();
    let mut r = Reference::zero(2);
    let mut tau = vec![0.0; 3];
    let g2 = nalgebra::DMatrix::identity(2, 2);
    let q = [0.05, 0.2, -0.3];
    let qd = [0.1, -0.4, 0.6];
    ctrl.control(0.0, &q, &qd, &r, &mut tau).unwrap();
    let before = count();
    for k in 0..100 {
        r.y2 = [0.01 * k as f64, 0.1, 0.0, 0.0];
        ctrl.control(k as f64 * 1e-3, &q, &qd, &r, &mut tau).unwrap();
        if k == 50 {
            // a run-time redefinition of G allocates nothing either
            ctrl.set_mapping(&g2).unwrap();
        }
    }
    let after = count();
    assert_eq!(after - before, 0, "the controller step allocated {} times", after - before);
    assert!(tau.iter().all(|t| t.is_finite()));
}

#[test]
fn looped_controller_step_allocates_nothing() {
    let model = planar_balance::robots::four_bar_knee().unwrap();
    let sys =
        BalanceSystem::with_loops(&model, "ankle", Mapping::identity(2).unwrap(), &["knee", "hip"]).unwrap();
    let mut ctrl = Controller::new(sys, Settings::default()).unwrap();
    let r = Reference::zero(2);
    let mut tau = vec![0.0; 5];
    let q = [0.01, 0.0, 0.0, 0.0, 0.02];
    let qd = [0.1, 0.2, -0.2, 0.0, 0.0];
    ctrl.control(0.0, &q, &qd, &r, &mut tau).unwrap();
    let before = count();
    for k in 0..50 {
        ctrl.control(k as f64 * 1e-3, &q, &qd, &r, &mut tau).unwrap();
    }
    let after = count();
    assert_eq!(after - before, 0, "the looped controller step allocated {} times", after - before);
}

#[test]
fn atlas_sample_allocates_nothing() {
    use planar_balance::atlas::{Atlas, AtlasWorkspace, Axis, Design, Sampling, design_model};
    let model = models::triple_pendulum();
    let heavy = design_model(&model, &[0.5, 1.0, 2.0], &[1.0], 1.2).unwrap();
    let designs = vec![
        Design::new("identity", BalanceSystem::with_identity(&model, "q1").unwrap()),
        Design::new(
            "heavy",
            BalanceSystem::new(&heavy, "q1", Mapping::balance_direction(&[1.0, -1.0]).unwrap()).unwrap(),
        ),
    ];
    let axes = vec![
        Axis { joint: "q2".into(), index: 1, lo: -2.0, hi: 2.0, count: 7 },
        Axis { joint: "q3".into(), index: 2, lo: -2.0, hi: 2.0, count: 5 },
    ];
    for sampling in [Sampling::Grid { axes: axes.clone() }, Sampling::Halton { axes, count: 40, seed: 9 }] {
        let atlas = Atlas::new(designs.clone(), sampling, vec![0.0; 3], 0.01).unwrap();
        let mut ws = AtlasWorkspace::new(&atlas);
        let mut row = vec![0.0; atlas.layout().width()];
        atlas.evaluate(&mut ws, 0, &mut row);
        let before = count();
        for i in 0..atlas.len() {
            atlas.evaluate(&mut ws, i, &mut row);
        }
        let after = count();
        assert_eq!(after - before, 0, "atlas samples allocated {} times", after - before);
        assert!(row.iter().all(|x| x.is_finite()));
    }
}
