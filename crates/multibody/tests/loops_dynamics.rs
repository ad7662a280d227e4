//! Constrained dynamics: projection equals KKT, statics of a four-bar against hand-derived
//! equilibrium, inverse dynamics (square, under-, over-actuated, loop motors), couplings
//! against a closed-form pendulum pair.

use planar_multibody::loops::mechanisms::{
    FourBar, bar, five_bar, four_bar, four_bar_builder, four_bar_closed_form, four_bar_ladder,
    four_bar_ladder_configuration, slider_crank,
};
use planar_multibody::loops::{
    Actuation, AssemblyOptions, Independent, LoopData, assemble, assemble_velocities, forward_dynamics,
    forward_dynamics_kkt, inverse_dynamics, solve_looped_dynamics,
};
use planar_multibody::*;

fn consistent(model: &Model, ld: &mut LoopData, mut q: Vec<f64>, qd_guess: &[f64]) -> (Vec<f64>, Vec<f64>) {
    assemble(model, ld, &mut q, &AssemblyOptions::default()).unwrap();
    let mut qd = qd_guess.to_vec();
    assemble_velocities(model, ld, &q, &mut qd).unwrap();
    (q, qd)
}

fn five_bar_guess() -> Vec<f64> {
    // s = 0.4, l1 = 0.3, l2 = 0.4: elbows out, end effector above the base
    vec![1.9, -1.2, 1.2, 1.2]
}

#[test]
fn projection_equals_kkt() {
    let p = FourBar::default();
    let cases: Vec<(Model, Vec<f64>)> = vec![
        (four_bar(&p).unwrap(), four_bar_closed_form(&p, 0.9, true).unwrap().to_vec()),
        (four_bar_ladder(4, &p).unwrap(), four_bar_ladder_configuration(4, &p, 0.7, false).unwrap()),
        (slider_crank(0.3, 1.0, 0.1).unwrap(), vec![0.6, -0.8, 1.2]),
        (five_bar(0.4, 0.3, 0.4).unwrap(), five_bar_guess()),
    ];
    let mut worst: f64 = 0.0;
    for (model, q0) in cases {
        let n = model.nv();
        let mut ld = LoopData::new(&model);
        let qd0: Vec<f64> = (0..n).map(|i| 0.8 - 0.35 * i as f64).collect();
        let (q, qd) = consistent(&model, &mut ld, q0, &qd0);
        let tau: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 + 1.0).cos()).collect();
        let a = forward_dynamics(&model, &mut ld, &q, &qd, &tau, &[]).unwrap().clone();
        let lam_a = ld.lambda.clone();
        let b = forward_dynamics_kkt(&model, &mut ld, &q, &qd, &tau, &[]).unwrap().clone();
        let lam_b = ld.lambda.clone();
        let scale = 1.0 + a.amax();
        worst = worst.max((&a - &b).amax() / scale);
        assert!((&a - &b).amax() < 1e-9 * scale, "projection {a} vs KKT {b}");
        assert!((&lam_a - &lam_b).amax() < 1e-8 * (1.0 + lam_a.amax()), "{lam_a} vs {lam_b}");
        // the result satisfies K qdd = k and the tree's equation with the constraint forces
        assert!((&ld.k_mat * &a - &ld.k_vec).amax() < 1e-9 * scale);
        let lhs = {
            let mut data = Data::new(&model);
            rnea(&model, &mut data, &q, &qd, a.as_slice(), ExternalForces::None).unwrap().clone()
        };
        let rhs = nalgebra::DVector::from_column_slice(&tau) + ld.k_mat.transpose() * &lam_a;
        assert!((&lhs - &rhs).amax() < 1e-9 * (1.0 + lhs.amax()));
    }
    eprintln!("projection vs KKT: max |qdd_proj - qdd_kkt| / (1 + |qdd|) = {worst:e}");
}

#[test]
fn four_bar_statics_match_hand_equilibrium() {
    // hold the four-bar still against gravity with the crank motor; the loop force must make
    // the coupler and the rocker each balance about their own pivots, and the crank torque
    // must balance the crank + coupler about the ground pivot
    let p = FourBar::default();
    let model = four_bar(&p).unwrap();
    let g = 9.81;
    let mut ld = LoopData::with_independent(&model, Independent::named(&model, &["crank"]).unwrap()).unwrap();
    let mut act = Actuation::new(&model, &["crank"], &[]).unwrap();
    for &t2 in &[0.3, 1.4, 2.5, -2.0] {
        let q = four_bar_closed_form(&p, t2, true).unwrap();
        let qd = [0.0; 3];
        let res = inverse_dynamics(&model, &mut ld, &mut act, &q, &qd, &[0.0]).unwrap().clone();
        assert!(res.feasible && res.rank == 1);
        // independent statics with the closed-form geometry
        let t3 = q[0] + q[1];
        let t4 = q[2];
        let (ma, mb, mc) = (p.a * p.density, p.b * p.density, p.c * p.density);
        let pa = [p.a * t2.cos(), p.a * t2.sin()]; // crank tip = coupler pivot
        let pb = [p.d + p.c * t4.cos(), p.c * t4.sin()]; // rocker tip = loop point
        // unknown loop force F on the coupler at pb (the rocker gets -F)
        // coupler about pa: (pb - pa) x F - mb g (x_cb - pa_x) = 0
        // rocker about (d, 0): (pb - o4) x (-F) - mc g (x_cc - d) = 0
        let r1 = [pb[0] - pa[0], pb[1] - pa[1]];
        let r2 = [pb[0] - p.d, pb[1]];
        let m1 = mb * g * (0.5 * p.b * t3.cos());
        let m2 = -mc * g * (0.5 * p.c * t4.cos());
        // r1 x F = m1 ; r2 x F = m2  (x = cross2)
        let det = r1[0] * r2[1] - r1[1] * r2[0];
        // r x F = r0 F1 - r1 F0  -> rows [-r1y, r1x] . F = m1, [-r2y, r2x] . F = m2
        let f0 = (m1 * r2[0] - r1[0] * m2) / det;
        let f1 = (-r1[1] * m2 + r2[1] * m1) / det;
        let f = ld.loop_forces[0];
        assert!((f.fx - f0).abs() < 1e-9 && (f.fy - f1).abs() < 1e-9, "{f:?} vs [{f0}, {f1}]");
        assert_eq!(f.n, 0.0);
        // crank + coupler about the origin: tau + pb x F - g (ma x_ca + mb x_cb) = 0
        let x_ca = 0.5 * p.a * t2.cos();
        let x_cb = pa[0] + 0.5 * p.b * t3.cos();
        let tau = -(pb[0] * f1 - pb[1] * f0) + g * (ma * x_ca + mb * x_cb);
        assert!((res.u[0] - tau).abs() < 1e-9, "{} vs {tau}", res.u[0]);
        // and forward dynamics with that torque keeps it still
        let qdd = forward_dynamics(&model, &mut ld, &q, &qd, &[res.u[0], 0.0, 0.0], &[]).unwrap();
        assert!(qdd.amax() < 1e-10);
    }
}

#[test]
fn inverse_dynamics_square_under_and_over_actuated() {
    let model = five_bar(0.4, 0.3, 0.4).unwrap();
    let mut ld = LoopData::with_independent(
        &model,
        Independent::named(&model, &["motor_left", "motor_right"]).unwrap(),
    )
    .unwrap();
    let (q, qd) = consistent(&model, &mut ld, five_bar_guess(), &[0.5, 0.0, -0.7, 0.0]);
    let ydd = [1.5, -0.8];
    // square: both motors
    let mut act = Actuation::new(&model, &["motor_left", "motor_right"], &[]).unwrap();
    let r = inverse_dynamics(&model, &mut ld, &mut act, &q, &qd, &ydd).unwrap().clone();
    assert!(r.feasible && r.rank == 2 && r.residual < 1e-9);
    let tau = [r.u[0], 0.0, r.u[1], 0.0];
    let qdd = forward_dynamics(&model, &mut ld, &q, &qd, &tau, &[]).unwrap().clone();
    assert!((qdd[0] - ydd[0]).abs() < 1e-9 && (qdd[2] - ydd[1]).abs() < 1e-9);
    // over-actuated: both motors and the left elbow; minimum norm, still exact
    let mut act3 = Actuation::new(&model, &["motor_left", "motor_right", "elbow_left"], &[]).unwrap();
    let r3 = inverse_dynamics(&model, &mut ld, &mut act3, &q, &qd, &ydd).unwrap().clone();
    assert!(r3.feasible);
    let n3: f64 = r3.u.iter().map(|x| x * x).sum::<f64>().sqrt();
    let n2: f64 = r.u.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(n3 <= n2 + 1e-12, "minimum norm {n3} > square solution {n2}");
    let tau = [r3.u[0], 0.0, r3.u[1], 0.0];
    let mut tau = tau;
    tau[1] = r3.u[2];
    let qdd = forward_dynamics(&model, &mut ld, &q, &qd, &tau, &[]).unwrap().clone();
    assert!((qdd[0] - ydd[0]).abs() < 1e-9 && (qdd[2] - ydd[1]).abs() < 1e-9);
    // under-actuated: only the left motor; infeasible in general, least squares is optimal
    let mut act1 = Actuation::new(&model, &["motor_left"], &[]).unwrap();
    let r1 = inverse_dynamics(&model, &mut ld, &mut act1, &q, &qd, &ydd).unwrap().clone();
    assert!(!r1.feasible && r1.residual > 1e-3);
    // optimality of the least-squares effort: any other effort of the single motor leaves a
    // larger projected force residual |G^T (B u - tau_req)|
    let mut act_p = Actuation::new(&model, &["motor_left"], &[]).unwrap();
    inverse_dynamics(&model, &mut ld, &mut act_p, &q, &qd, &ydd).unwrap();
    let (g_mat, qdd_des) = (ld.g_mat.clone(), nalgebra::DVector::from_column_slice(&r1.qdd));
    let mut data = Data::new(&model);
    let tau_req = rnea(&model, &mut data, &q, &qd, qdd_des.as_slice(), ExternalForces::None).unwrap().clone();
    let proj = |u: f64| {
        let bu = nalgebra::DVector::from_column_slice(&[u, 0.0, 0.0, 0.0]);
        (g_mat.transpose() * (bu - &tau_req)).norm()
    };
    assert!((proj(r1.u[0]) - r1.residual).abs() < 1e-9);
    for du in [-1e-2, 1e-2, -1.0, 1.0] {
        assert!(proj(r1.u[0] + du) > r1.residual);
    }
}

#[test]
fn loop_joint_motor_drives_a_four_bar() {
    // the motor sits in the closing joint (coupler-rocker); the crank is passive
    let p = FourBar::default();
    let mut b = four_bar_builder(&p).unwrap();
    b.set_loop_joint_actuated("loop", true, 100.0).unwrap();
    let model = b.build().unwrap();
    let mut ld = LoopData::with_independent(&model, Independent::named(&model, &["crank"]).unwrap()).unwrap();
    let q = four_bar_closed_form(&p, 1.1, true).unwrap();
    let mut qd = [0.7, 0.0, 0.0];
    assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
    let mut act = Actuation::new(&model, &[], &["loop"]).unwrap();
    let r = inverse_dynamics(&model, &mut ld, &mut act, &q, &qd, &[2.0]).unwrap().clone();
    assert!(r.feasible, "{r:?}");
    let qdd = forward_dynamics(&model, &mut ld, &q, &qd, &[0.0; 3], &[r.u[0]]).unwrap();
    assert!((qdd[0] - 2.0).abs() < 1e-9);
    // an effort on a passive loop joint is refused
    let passive = four_bar(&p).unwrap();
    let mut ldp = LoopData::new(&passive);
    assert!(matches!(
        forward_dynamics(&passive, &mut ldp, &q, &qd, &[0.0; 3], &[1.0]),
        Err(Error::InvalidJoint { .. })
    ));
}

#[test]
fn coupling_makes_two_pendulums_one() {
    // two pendulums on the base, q2 = q1 (mimic, multiplier 1): one pendulum with the summed
    // inertia and gravity moment; the coupling force is what pendulum 2 needs
    let (m1, l1, m2, l2, g) = (1.2, 0.8, 0.7, 0.5, 9.81);
    let mut b = ModelBuilder::new();
    b.add_body("p1", "world", JointSpec::revolute("j1"), Inertia::point_mass(m1, [0.0, -l1])).unwrap();
    b.add_body("p2", "world", JointSpec::revolute("j2").at(1.0, 0.0), Inertia::point_mass(m2, [0.0, -l2]))
        .unwrap();
    b.add_coupling("j2", "j1", 1.0, 0.0).unwrap();
    let model = b.build().unwrap();
    assert_eq!(model.constraint_rows(), 1);
    let mut ld = LoopData::with_independent(&model, Independent::named(&model, &["j1"]).unwrap()).unwrap();
    for &q1 in &[0.3, -1.1, 2.0] {
        let mut q = [q1, 0.0];
        assemble(&model, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
        assert!((q[1] - q1).abs() < 1e-14);
        let qd = [0.4, 0.4];
        let qdd = forward_dynamics(&model, &mut ld, &q, &qd, &[0.0, 0.0], &[]).unwrap().clone();
        let exact = -g * (m1 * l1 + m2 * l2) * q1.sin() / (m1 * l1 * l1 + m2 * l2 * l2);
        assert!((qdd[0] - exact).abs() < 1e-12 && (qdd[1] - exact).abs() < 1e-12);
        // pendulum 2: m2 l2^2 qdd + m2 g l2 sin q = lambda
        let lam = ld.coupling_forces[0];
        assert!((lam - (m2 * l2 * l2 * exact + m2 * g * l2 * q1.sin())).abs() < 1e-12);
    }
    // a mimic with multiplier and offset: q2 = -0.5 q1 + 0.2
    let mut b = ModelBuilder::new();
    b.add_body("p1", "world", JointSpec::revolute("j1"), Inertia::point_mass(m1, [0.0, -l1])).unwrap();
    b.add_body("p2", "p1", JointSpec::revolute("j2").at(0.0, -l1), Inertia::point_mass(m2, [0.0, -l2]))
        .unwrap();
    b.add_coupling("j2", "j1", -0.5, 0.2).unwrap();
    let model = b.build().unwrap();
    let out = solve_looped_dynamics(&model, &[0.6, 0.0], &[1.0, 0.0], &[0.0, 0.0], true, 1e-9).unwrap();
    assert!(out.assembled);
    // the smallest change of q satisfying phi = q2 + 0.5 q1 - 0.2 = 0 is along K^T = [0.5, 1]:
    // phi(0.6, 0) = 0.1, dq = -K^T 0.1 / |K|^2 (exact in one step: the constraint is linear)
    assert!(
        (out.q[0] - (0.6 - 0.05 / 1.25)).abs() < 1e-13 && (out.q[1] + 0.1 / 1.25).abs() < 1e-13,
        "{:?}",
        out.q
    );
    assert!(
        out.constraint_residual < 1e-13 && out.velocity_residual < 1e-13 && out.acceleration_residual < 1e-12
    );
    // K qd = 0.5 at qd = (1, 0): qd -= K^T 0.5 / 1.25
    assert!((out.qd[0] - (1.0 - 0.25 / 1.25)).abs() < 1e-13 && (out.qd[1] + 0.5 / 1.25).abs() < 1e-13);
    assert!((out.qdd[1] + 0.5 * out.qdd[0]).abs() < 1e-12);
    assert_eq!(out.coupling_forces.len(), 1);
    // without assembly the inconsistent state is an error naming the coupling
    match solve_looped_dynamics(&model, &[0.6, 0.0], &[1.0, 0.0], &[0.0, 0.0], false, 1e-9) {
        Err(Error::ConstraintViolated { what: "position", loop_joint, .. }) => {
            assert_eq!(loop_joint, "coupling j2")
        }
        other => panic!("{other:?}"),
    }
    // builder errors
    let mut b = ModelBuilder::new();
    b.add_body("p1", "world", JointSpec::revolute("j1"), Inertia::point_mass(m1, [0.0, -l1])).unwrap();
    assert!(matches!(b.add_coupling("j1", "j1", 1.0, 0.0), Err(Error::InvalidJoint { .. })));
    assert!(matches!(b.add_coupling("j1", "nope", 1.0, 0.0), Err(Error::UnknownName { .. })));
}

/// An inverted slider-crank: the rod slides through a collar pivoted on the ground (a
/// prismatic loop joint between the collar and the rod).
fn inverted_slider_crank() -> (Model, Vec<f64>) {
    let (r, l, d) = (0.3, 1.2, 0.8);
    let mut b = ModelBuilder::new();
    b.add_body("crank", "world", JointSpec::revolute("crank"), bar(r, r)).unwrap();
    b.add_body("rod", "crank", JointSpec::revolute("rod").at(r, 0.0), bar(l, l)).unwrap();
    b.add_body(
        "collar",
        "world",
        JointSpec::revolute("collar").at(d, 0.0),
        Inertia::new(0.3, [0.0, 0.0], 0.002),
    )
    .unwrap();
    b.add_loop_joint(
        "sleeve",
        LoopJointType::Prismatic { axis: [1.0, 0.0] },
        "collar",
        Transform::IDENTITY,
        "rod",
        Transform::IDENTITY,
    )
    .unwrap();
    let model = b.build().unwrap();
    let t: f64 = 0.7;
    let p = [r * t.cos(), r * t.sin()];
    let phi = (0.0 - p[1]).atan2(d - p[0]);
    (model, vec![t, phi - t, phi])
}

#[test]
fn prismatic_loop_joint_dynamics() {
    let (model, q0) = inverted_slider_crank();
    let mut ld = LoopData::new(&model);
    assert!(planar_multibody::loops::constraint_residual(&model, &mut ld, &q0).unwrap() < 1e-15);
    let (mut q, mut qd) = consistent(&model, &mut ld, q0, &[4.0, 0.0, 0.0]);
    let tau = [0.0; 3];
    let a = forward_dynamics(&model, &mut ld, &q, &qd, &tau, &[]).unwrap().clone();
    let f = ld.loop_forces[0];
    let b = forward_dynamics_kkt(&model, &mut ld, &q, &qd, &tau, &[]).unwrap().clone();
    assert!((&a - &b).amax() < 1e-9 * (1.0 + a.amax()));
    // the sleeve pushes only across the rod: no force along the sliding axis
    let u = ld.frame_a_world[0].inv_rotate([1.0, 0.0]);
    assert!((f.fx * u[0] + f.fy * u[1]).abs() < 1e-12);
    // passive, energy conserved over 2 s
    let mut data = Data::new(&model);
    let e0 = total_energy(&model, &mut data, &q, &qd).unwrap();
    let mut sim = planar_multibody::loops::LoopSimulator::new(&model, Default::default());
    let mut passive = |_: f64, _: &[f64], _: &[f64], _: &mut [f64], _: &mut [f64]| {};
    for k in 0..2000 {
        sim.step(&model, k as f64 * 1e-3, &mut q, &mut qd, &mut passive).unwrap();
        assert!(sim.residual() < 1e-9);
    }
    let e1 = total_energy(&model, &mut data, &q, &qd).unwrap();
    assert!(((e1 - e0) / e0.abs()).abs() < 1e-7, "{e0} -> {e1}");
}

#[test]
fn prismatic_loop_motor_row_is_the_rate_of_the_joint_variable() {
    use planar_multibody::loops::constraints::loop_joint_variable;
    let (model, q0) = inverted_slider_crank();
    // motorise the sleeve (a linear actuator pushing the rod through the collar)
    let mut b = ModelBuilder::new();
    let (r, l, d) = (0.3, 1.2, 0.8);
    b.add_body("crank", "world", JointSpec::revolute("crank"), bar(r, r)).unwrap();
    b.add_body("rod", "crank", JointSpec::revolute("rod").at(r, 0.0), bar(l, l)).unwrap();
    b.add_body(
        "collar",
        "world",
        JointSpec::revolute("collar").at(d, 0.0),
        Inertia::new(0.3, [0.0, 0.0], 0.002),
    )
    .unwrap();
    let sleeve = &model.loop_joints()[0];
    b.add_loop_joint("sleeve", sleeve.kind, "collar", sleeve.frame_a, "rod", sleeve.frame_b).unwrap();
    b.set_loop_joint_actuated("sleeve", true, f64::INFINITY).unwrap();
    let model = b.build().unwrap();
    let mut ld = LoopData::with_independent(&model, Independent::named(&model, &["crank"]).unwrap()).unwrap();
    let (q, qd) = consistent(&model, &mut ld, q0, &[1.5, 0.0, 0.0]);
    planar_multibody::loops::evaluate_constraints(&model, &mut ld, &q, &qd).unwrap();
    let rate: f64 = (0..3).map(|j| ld.act_rows[(0, j)] * qd[j]).sum();
    let h = 1e-6;
    let var_at = |ld: &mut LoopData, s: f64| {
        let qs: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * b).collect();
        planar_multibody::loops::constraint_residual(&model, ld, &qs).unwrap();
        loop_joint_variable(&model, ld, 0)
    };
    let fd = (var_at(&mut ld, h) - var_at(&mut ld, -h)) / (2.0 * h);
    assert!((fd - rate).abs() < 1e-7, "{fd} vs {rate}");
    assert!(rate.abs() > 0.1);
    // the sleeve motor alone drives the crank to a desired acceleration
    let mut act = Actuation::new(&model, &[], &["sleeve"]).unwrap();
    let res = inverse_dynamics(&model, &mut ld, &mut act, &q, &qd, &[-3.0]).unwrap().clone();
    assert!(res.feasible);
    let qdd = forward_dynamics(&model, &mut ld, &q, &qd, &[0.0; 3], &[res.u[0]]).unwrap();
    assert!((qdd[0] + 3.0).abs() < 1e-9);
}
