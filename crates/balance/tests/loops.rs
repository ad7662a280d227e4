//! Balancing a mechanism with a kinematic loop (section 4): the four-bar knee leg. The plant
//! identities hold with `H` projected by `G_loop`, and the torques reproduce the commanded
//! motion under the looped forward dynamics.

mod common;
use common::{Rng, close};
use planar_balance::robots::four_bar_knee;
use planar_balance::{
    BalanceSystem, Controller, Error, Mapping, Reference, Settings, Workspace, plant_gains,
};
use planar_multibody::loops::{
    AssemblyOptions, Independent, LoopData, assemble, assemble_velocities, forward_dynamics, projection,
};
use planar_multibody::{Data, Model, Real, center_of_mass_velocity, momentum, system_inertia_world};

/// A closed state: the independent joints (ankle, knee, hip) at random, the rest assembled.
fn state(model: &Model, rng: &mut Rng) -> (Vec<Real>, Vec<Real>) {
    let ind = Independent::named(model, &["ankle", "knee", "hip"]).unwrap();
    let mut ld = LoopData::with_independent(model, ind).unwrap();
    let knee = rng.uniform(-0.3, 0.3);
    let mut q = vec![rng.uniform(-0.2, 0.2), knee, -knee, 0.0, rng.uniform(-0.5, 0.5)];
    assemble(model, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
    let mut qd = vec![rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 0.0, 0.0, rng.uniform(-1.0, 1.0)];
    assemble_velocities(model, &mut ld, &q, &mut qd).unwrap();
    (q, qd)
}

#[test]
fn plant_identities_with_a_four_bar_knee() {
    let model = four_bar_knee().unwrap();
    assert!(matches!(BalanceSystem::with_identity(&model, "ankle"), Err(Error::HasLoops { rows: 2 })));
    let mut rng = Rng(77);
    for case in 0..20 {
        let g = if case % 2 == 0 { Mapping::identity(2) } else { Mapping::balance_direction(&[1.0, 0.5]) }
            .unwrap();
        let gm = g.g().clone();
        let sys = BalanceSystem::with_loops(&model, "ankle", g, &["knee", "hip"]).unwrap();
        let mut ws = Workspace::new(&sys);
        assert_eq!(sys.actuated_indices(), vec![1, 4]);
        let (q, qd) = state(&model, &mut rng);
        let pg = plant_gains(&sys, &mut ws, &q, &qd).unwrap().clone();
        let mut data = Data::new(&model);
        // eq. 5 / appendix: the support is in no loop, so p_1 = L still holds
        let h = momentum(&model, &mut data, &q, &qd).unwrap();
        assert!(close(pg.l, h.moment_about([0.0, 0.0]), 1e-12));
        assert!(close(pg.p0, h.fx, 1e-12));
        // eqs. 16-19 and 23-25
        let total = system_inertia_world(&model, &mut data, &q).unwrap();
        let cy = total.h[1] / total.m;
        let tc = pg.tc.real().unwrap();
        assert!(close(tc * tc, total.i_o / (total.m * 9.81 * cy), 1e-10));
        assert!(close(tc * tc, -pg.y2 / pg.y1, 1e-10));
        assert!(close(pg.y1, cy / (total.i_o * pg.gv), 1e-9));
        // eq. 23 as an impulse response: a unit yd2 with y3 held, the support rate making L = 0,
        // mapped through the loop projection, moves the centre of mass at Gv
        let mut ld = LoopData::with_independent(
            &model,
            Independent::named(&model, &["ankle", "knee", "hip"]).unwrap(),
        )
        .unwrap();
        let (gl, _) = projection(&model, &mut ld, &q, &qd).unwrap();
        let gl = gl.clone();
        let velocity = |qd1: Real| {
            let z = nalgebra::DVector::from_vec(vec![qd1, gm[(0, 0)], gm[(1, 0)]]);
            (&gl * z).as_slice().to_vec()
        };
        let l = |qd1: Real, data: &mut Data| {
            momentum(&model, data, &q, &velocity(qd1)).unwrap().moment_about([0.0, 0.0])
        };
        let (l0, l1) = (l(0.0, &mut data), l(1.0, &mut data));
        let (_, cd) = center_of_mass_velocity(&model, &mut data, &q, &velocity(-l0 / (l1 - l0))).unwrap();
        assert!(close(cd[0], pg.gv, 1e-9), "Gv {} vs {}", pg.gv, cd[0]);
        // dY1/dt along the motion
        let hs = 1e-5;
        let y1_at = |s: Real, ws: &mut Workspace| {
            let qs: Vec<Real> = (0..5).map(|i| q[i] + s * qd[i]).collect();
            plant_gains(&sys, ws, &qs, &qd).unwrap().y1
        };
        let fd = (y1_at(hs, &mut ws) - y1_at(-hs, &mut ws)) / (2.0 * hs);
        assert!((fd - pg.y1_dot).abs() < 1e-4 * (1.0 + fd.abs()), "dY1/dt {} vs {fd}", pg.y1_dot);
    }
}

#[test]
fn looped_torques_reproduce_the_commanded_motion() {
    let model = four_bar_knee().unwrap();
    let mut rng = Rng(4242);
    for _ in 0..20 {
        let sys = BalanceSystem::with_loops(&model, "ankle", Mapping::identity(2).unwrap(), &["knee", "hip"])
            .unwrap();
        let mut ctrl = Controller::new(sys, Settings::default()).unwrap();
        let (q, qd) = state(&model, &mut rng);
        let mut r = Reference::zero(2);
        r.y2 = [0.1, 0.2, -0.5, 1.0];
        r.y3[0] = [rng.uniform(-0.3, 0.3), 0.1, 0.0];
        let out = ctrl.step(0.0, &q, &qd, &r).unwrap().clone();
        // only the independent actuated joints carry torque
        assert!(out.tau[0] == 0.0 && out.tau[2] == 0.0 && out.tau[3] == 0.0);
        let mut ld = LoopData::new(&model);
        let qdd = forward_dynamics(&model, &mut ld, &q, &qd, &out.tau, &[]).unwrap().clone();
        for i in 0..5 {
            assert!(close(qdd[i], out.qdd[i], 1e-8), "qdd[{i}] {} vs {}", qdd[i], out.qdd[i]);
        }
        let pg = ctrl.plant_gains();
        let want = r.y3[0][2] + 28.0 * (r.y3[0][1] - pg.yd[1]) + 196.0 * (r.y3[0][0] - pg.y[1]);
        assert!(close(qdd[4], want, 1e-8));
        // L ddd = -g tau_0 and the ground's horizontal force m c_x ddot
        assert!(close(out.ground.fx, out.tau0, 1e-9));
    }
}

#[test]
fn support_in_a_loop_is_an_error() {
    let mut b = planar_multibody::ModelBuilder::new();
    b.add_body(
        "l1",
        "world",
        planar_multibody::JointSpec::revolute("q1"),
        planar_multibody::Inertia::point_mass(1.0, [0.0, 0.3]),
    )
    .unwrap();
    b.add_body(
        "l2",
        "l1",
        planar_multibody::JointSpec::revolute("q2").at(0.0, 0.3),
        planar_multibody::Inertia::point_mass(1.0, [0.3, 0.0]),
    )
    .unwrap();
    b.add_body(
        "l3",
        "world",
        planar_multibody::JointSpec::revolute("q3").at(0.3, 0.0),
        planar_multibody::Inertia::point_mass(1.0, [0.0, 0.3]),
    )
    .unwrap();
    b.add_loop_joint(
        "close",
        planar_multibody::LoopJointType::Revolute,
        "l2",
        planar_multibody::Transform::translation([0.3, 0.0]),
        "l3",
        planar_multibody::Transform::translation([0.0, 0.3]),
    )
    .unwrap();
    let m = b.build().unwrap();
    // l3 hangs on the base: a second support (this also fails the ancestor test on the tree)
    let e = BalanceSystem::with_loops(&m, "q1", Mapping::identity(1).unwrap(), &["q2"]).unwrap_err();
    assert!(matches!(e, Error::SupportNotAncestor { .. } | Error::SupportInLoop { .. }), "{e}");
    // a loop joint to the world on an otherwise valid tree
    let mut b = planar_multibody::ModelBuilder::new();
    b.add_body(
        "l1",
        "world",
        planar_multibody::JointSpec::revolute("q1"),
        planar_multibody::Inertia::point_mass(1.0, [0.0, 0.3]),
    )
    .unwrap();
    b.add_body(
        "l2",
        "l1",
        planar_multibody::JointSpec::revolute("q2").at(0.0, 0.3),
        planar_multibody::Inertia::point_mass(1.0, [0.3, 0.0]),
    )
    .unwrap();
    b.add_body(
        "l3",
        "l2",
        planar_multibody::JointSpec::revolute("q3").at(0.3, 0.0),
        planar_multibody::Inertia::point_mass(1.0, [0.0, -0.3]),
    )
    .unwrap();
    b.add_loop_joint(
        "ground",
        planar_multibody::LoopJointType::Revolute,
        "l3",
        planar_multibody::Transform::translation([0.0, -0.3]),
        "world",
        planar_multibody::Transform::translation([0.3, 0.0]),
    )
    .unwrap();
    let m = b.build().unwrap();
    let e = BalanceSystem::with_loops(&m, "q1", Mapping::identity(1).unwrap(), &["q2"]).unwrap_err();
    assert!(matches!(e, Error::SupportInLoop { ref constraint, .. } if constraint == "ground"), "{e}");
}

#[test]
fn four_bar_knee_balances_a_step_in_simulation() {
    use planar_multibody::loops::{LoopSimOptions, LoopSimulator};
    let model = four_bar_knee().unwrap();
    let sys =
        BalanceSystem::with_loops(&model, "ankle", Mapping::identity(2).unwrap(), &["knee", "hip"]).unwrap();
    let mut ctrl =
        Controller::new(sys, Settings { poles: planar_balance::Poles::Repeated(4.0), ..Default::default() })
            .unwrap();
    let ld =
        LoopData::with_independent(&model, Independent::named(&model, &["ankle", "knee", "hip"]).unwrap())
            .unwrap();
    let opts = LoopSimOptions { dt: 2e-3, ..Default::default() };
    let mut sim = LoopSimulator::with_data(&model, ld, opts);
    let (mut q, mut qd) = (vec![0.0; 5], vec![0.0; 5]);
    let mut r = Reference::zero(2);
    r.y2[0] = 0.05;
    r.y3[0][0] = 0.1;
    for s in 0..2500 {
        let mut control = |t: Real, q: &[Real], qd: &[Real], tau: &mut [Real], _: &mut [Real]| {
            ctrl.control(t, q, qd, &r, tau).unwrap();
        };
        sim.step(&model, s as Real * opts.dt, &mut q, &mut qd, &mut control).unwrap();
    }
    let mut y = vec![0.0; 2];
    ctrl.system().y_from_q(&q, &mut y).unwrap();
    assert!((y[0] - 0.05).abs() < 1e-3 && (y[1] - 0.1).abs() < 1e-6, "y = {y:?}");
    let c = planar_multibody::center_of_mass(&model, &mut Data::new(&model), &q).unwrap();
    assert!(c[0].abs() < 1e-3, "balanced: c_x = {}", c[0]);
}

#[test]
fn independent_joints_must_be_coordinates() {
    let model = four_bar_knee().unwrap();
    let build = |ind: &[&str]| {
        let na = ind.len().max(1);
        BalanceSystem::with_loops(&model, "ankle", Mapping::identity(na).unwrap(), ind).map(|_| ())
    };
    // the leg has 3 degrees of freedom (5 joints, 2 loop rows): the support and two actuated joints
    let e = build(&["knee"]).unwrap_err();
    assert!(matches!(e, Error::BadIndependent { ref names, .. } if names == &["knee"]), "{e}");
    assert!(e.to_string().contains("name 2 independent actuated joints"), "{e}");
    assert!(matches!(build(&[]), Err(Error::BadIndependent { .. })));
    let e = build(&["knee", "knee"]).unwrap_err();
    assert!(
        matches!(e, Error::BadIndependent { ref reason, .. } if reason.contains("`knee` is named twice")),
        "{e}"
    );
    let e = build(&["ankle", "hip"]).unwrap_err();
    assert!(
        matches!(e, Error::BadIndependent { ref reason, .. } if reason.contains("support joint `ankle`")),
        "{e}"
    );
    assert!(matches!(build(&["knee", "nope"]), Err(Error::Model(_))));
    // the dependent knee joints can be the independent ones instead (the thigh's joint and the hip)
    let sys =
        BalanceSystem::with_loops(&model, "ankle", Mapping::identity(2).unwrap(), &["knee_follow", "hip"])
            .unwrap();
    let mut ws = Workspace::new(&sys);
    assert!(plant_gains(&sys, &mut ws, &[0.0; 5], &[0.0; 5]).unwrap().gv.abs() > 0.01);
    // one too many: the projection finds 3 degrees of freedom at the state
    let sys = BalanceSystem::with_loops(
        &model,
        "ankle",
        Mapping::identity(3).unwrap(),
        &["knee", "hip", "knee_rear"],
    )
    .unwrap();
    let mut ws = Workspace::new(&sys);
    let e = plant_gains(&sys, &mut ws, &[0.0; 5], &[0.0; 5]).unwrap_err();
    assert!(matches!(e, Error::Model(_) | Error::BadIndependent { .. }), "{e}");
}
