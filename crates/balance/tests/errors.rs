//! Every error of the balance crate, from the input that causes it.

mod common;

use nalgebra::DMatrix;
use planar_balance::{
    BalanceSystem, Controller, Error, LowPass, Mapping, Poles, Reference, Settings, TimeConstant, Workspace,
    plant_gains,
};
use planar_multibody::{Inertia, JointSpec, ModelBuilder, Real, models};

fn pendulum_pair() -> ModelBuilder {
    let mut b = ModelBuilder::new();
    b.add_body("l1", "world", JointSpec::revolute("q1"), Inertia::point_mass(1.0, [0.0, 0.3])).unwrap();
    b.add_body("l2", "l1", JointSpec::revolute("q2").at(0.0, 0.3), Inertia::point_mass(1.0, [0.0, 0.3]))
        .unwrap();
    b
}

#[test]
fn support_joint_errors() {
    let model = pendulum_pair().build().unwrap();
    // unknown name
    assert!(matches!(BalanceSystem::with_identity(&model, "nope"), Err(Error::Model(_))));
    // not on the base
    assert!(matches!(
        BalanceSystem::new(&model, "q2", Mapping::identity(1).unwrap()),
        Err(Error::SupportNotOnBase { joint, parent }) if joint == "q2" && parent == "l1"
    ));
    // prismatic support
    let mut b = ModelBuilder::new();
    b.add_body("cart", "world", JointSpec::prismatic("x", [1.0, 0.0]), Inertia::point_mass(1.0, [0.0, 0.0]))
        .unwrap();
    b.add_body("pole", "cart", JointSpec::revolute("th"), Inertia::point_mass(1.0, [0.0, 0.5])).unwrap();
    let m = b.build().unwrap();
    assert!(
        matches!(BalanceSystem::with_identity(&m, "x"), Err(Error::SupportNotRevolute { joint }) if joint == "x")
    );
    // a second body on the base: the support is not an ancestor of everything
    let mut b = pendulum_pair();
    b.add_body("other", "world", JointSpec::revolute("q3"), Inertia::point_mass(1.0, [0.0, 0.3])).unwrap();
    let m = b.build().unwrap();
    assert!(matches!(
        BalanceSystem::new(&m, "q1", Mapping::identity(2).unwrap()),
        Err(Error::SupportNotAncestor { body, .. }) if body == "other"
    ));
    // nothing to balance with
    let mut b = ModelBuilder::new();
    b.add_body("l1", "world", JointSpec::revolute("q1"), Inertia::point_mass(1.0, [0.0, 0.3])).unwrap();
    let m = b.build().unwrap();
    assert!(matches!(BalanceSystem::with_identity(&m, "q1"), Err(Error::NoActuatedJoints { .. })));
    // gravity not along -y
    let mut b = pendulum_pair();
    b.gravity([1.0, -9.81]);
    assert!(matches!(
        BalanceSystem::with_identity(&b.build().unwrap(), "q1"),
        Err(Error::GravityNotVertical { .. })
    ));
}

#[test]
fn mapping_errors() {
    let model = models::triple_pendulum();
    assert!(matches!(
        BalanceSystem::new(&model, "q1", Mapping::identity(3).unwrap()),
        Err(Error::MappingSize { expected: 2, .. })
    ));
    assert!(matches!(
        Mapping::from_rows(&[vec![1.0, 1.0], vec![2.0, 2.0]]),
        Err(Error::SingularMapping { .. })
    ));
    assert!(matches!(Mapping::from_rows(&[vec![1.0, 1.0], vec![2.0]]), Err(Error::MappingSize { .. })));
    assert!(matches!(
        Mapping::single_joint(2, 2),
        Err(Error::Model(planar_multibody::Error::IndexOutOfRange { index: 2, len: 2, .. }))
    ));
    let mut sys = BalanceSystem::with_identity(&model, "q1").unwrap();
    let singular = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 1e-17]);
    assert!(matches!(sys.set_mapping(&singular), Err(Error::SingularMapping { .. })));
    assert_eq!(sys.mapping().g(), &DMatrix::<Real>::identity(2, 2));
    assert!(matches!(sys.set_mapping(&DMatrix::identity(3, 3)), Err(Error::MappingSize { .. })));
}

#[test]
fn state_errors() {
    let model = models::triple_pendulum();
    let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
    let mut ws = Workspace::new(&sys);
    assert!(matches!(plant_gains(&sys, &mut ws, &[0.0; 2], &[0.0; 3]), Err(Error::Model(_))));
    assert!(matches!(plant_gains(&sys, &mut ws, &[0.0, Real::NAN, 0.0], &[0.0; 3]), Err(Error::Model(_))));
    let mut ctrl = Controller::new(sys, Settings::default()).unwrap();
    assert!(matches!(
        ctrl.step(0.0, &[0.0; 3], &[0.0; 3], &Reference::zero(3)),
        Err(Error::Model(planar_multibody::Error::SizeMismatch { .. }))
    ));
    let mut r = Reference::zero(2);
    r.y2[3] = Real::INFINITY;
    assert!(matches!(
        ctrl.step(0.0, &[0.0; 3], &[0.0; 3], &r),
        Err(Error::Model(planar_multibody::Error::NonFinite { .. }))
    ));
    let mut tau = [0.0; 2];
    assert!(matches!(
        ctrl.control(0.0, &[0.0; 3], &[0.0; 3], &Reference::zero(2), &mut tau),
        Err(Error::Model(planar_multibody::Error::SizeMismatch { .. }))
    ));
}

#[test]
fn d_near_zero_is_no_velocity_gain() {
    // the triple pendulum balancing with y2 along (1, -1), the paper's bad choice: scan q3 for a
    // sign change of D, then bisect to its root
    let model = models::triple_pendulum();
    let sys = BalanceSystem::new(&model, "q1", Mapping::balance_direction(&[1.0, -1.0]).unwrap()).unwrap();
    let mut ws = Workspace::new(&sys);
    let mut d = |q3: Real| match plant_gains(&sys, &mut ws, &[0.0, 0.0, q3], &[0.0; 3]) {
        Ok(g) => g.d,
        Err(Error::NoVelocityGain { d, .. }) => d,
        Err(e) => panic!("{e}"),
    };
    let grid: Vec<Real> = (0..=300).map(|k| k as Real * 0.01).collect();
    let k = (0..300).find(|&k| d(grid[k]).signum() != d(grid[k + 1]).signum()).expect("D changes sign");
    let a = common::bisect(&mut d, (grid[k], grid[k + 1]), 200);
    let err = plant_gains(&sys, &mut ws, &[0.0, 0.0, a], &[0.0; 3]).unwrap_err();
    assert!(matches!(err, Error::NoVelocityGain { gv, .. } if gv.abs() < 1e-9));
    let g = ws.gains();
    assert!(g.y1 == 0.0 && g.y2 == 0.0 && g.mass > 0.0 && g.h11.is_finite());
    let mut ctrl = Controller::new(sys, Settings::default()).unwrap();
    let r = Reference::zero(2);
    assert!(matches!(ctrl.step(0.0, &[0.0, 0.0, a], &[0.0; 3], &r), Err(Error::NoVelocityGain { .. })));
    // near (not at) the root: a warning, finite numbers
    let out = ctrl.step(0.0, &[0.0, 0.0, a + 1e-3], &[0.0; 3], &r).unwrap();
    assert!(out.diagnostics.low_velocity_gain && out.tau.iter().all(|t| t.is_finite()));
}

#[test]
fn level_centre_of_mass_is_zero_y1() {
    // bent over until the centre of mass is level with the support: c_y = 0, Tc unbounded
    let model = models::double_pendulum();
    let sys = BalanceSystem::with_identity(&model, "q1").unwrap();
    let mut ws = Workspace::new(&sys);
    let mut cy = |q2: Real| plant_gains(&sys, &mut ws, &[-1.2, q2], &[0.0; 2]).unwrap().com[1];
    let (mut a, mut b) = (-2.5, 0.0);
    assert!(cy(a) < 0.0 && cy(b) > 0.0);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if cy(m) < 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    let q = [-1.2, b];
    let g = plant_gains(&sys, &mut ws, &q, &[0.0; 2]).unwrap();
    assert_eq!(g.tc, TimeConstant::Unbounded);
    assert!(g.low_y1 && g.y1.abs() < 1e-12);
    let mut ctrl = Controller::new(sys, Settings::default()).unwrap();
    assert!(matches!(ctrl.step(0.0, &q, &[0.0; 2], &Reference::zero(1)), Err(Error::ZeroY1 { .. })));
}

#[test]
fn setting_errors() {
    let sys = || BalanceSystem::with_identity(&models::double_pendulum(), "q1").unwrap();
    let with = |s: Settings| Controller::new(sys(), s).map(|_| ());
    assert!(matches!(
        with(Settings { poles: Poles::Repeated(-1.0), ..Default::default() }),
        Err(Error::InvalidSetting { what: "p", .. })
    ));
    assert!(matches!(
        with(Settings { poles: Poles::Repeated(Real::NAN), ..Default::default() }),
        Err(Error::InvalidSetting { .. })
    ));
    let z = |re, im| nalgebra::Complex::new(re, im);
    let unpaired = Poles::Four([z(-1.0, 1.0), z(-1.0, 2.0), z(-2.0, 0.0), z(-3.0, 0.0)]);
    assert!(matches!(
        with(Settings { poles: unpaired, ..Default::default() }),
        Err(Error::InvalidPoles { .. })
    ));
    assert!(matches!(
        with(Settings { poles: Poles::Polynomial([1.0, Real::NAN, 0.0, 1.0]), ..Default::default() }),
        Err(Error::InvalidPoles { .. })
    ));
    assert!(matches!(
        with(Settings { y3_poles: [14.0, 0.0], ..Default::default() }),
        Err(Error::InvalidSetting { .. })
    ));
    let lp = LowPass { time_constant: 0.0, sample_period: 1e-3 };
    assert!(matches!(
        with(Settings { y3_filter: Some(lp), ..Default::default() }),
        Err(Error::InvalidSetting { .. })
    ));
    assert!(matches!(
        with(Settings { friction: Some(-0.1), ..Default::default() }),
        Err(Error::InvalidSetting { .. })
    ));
    // the gains alone: Y1 = 0 means c_y = 0; a non-finite plant gain is named, never a NaN result
    use planar_balance::Gains;
    let e = Gains::repeated_pole(7.0, 0.0, -1.4).unwrap_err();
    assert!(matches!(e, Error::ZeroY1 { y1, cy } if y1 == 0.0 && cy == 0.0), "{e}");
    assert!(!e.to_string().contains("NaN"), "{e}");
    assert!(matches!(
        Gains::repeated_pole(7.0, Real::NAN, -1.4),
        Err(Error::Model(planar_multibody::Error::NonFinite { .. }))
    ));
    assert!(matches!(
        Gains::from_polynomial([1.0, 2.0, Real::INFINITY, 1.0], 26.0, -1.4),
        Err(Error::InvalidPoles { .. })
    ));
    // messages name what and where
    let e = BalanceSystem::with_identity(&models::double_pendulum(), "q2").unwrap_err();
    assert!(e.to_string().contains("q2"));
}
