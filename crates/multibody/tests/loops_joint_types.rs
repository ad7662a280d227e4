//! Every loop-joint type against an independent reference: the same physical mechanism built
//! on two different spanning trees must move the same way. A four-bar closed at the fixed
//! base by a revolute loop joint (with a motor in it), by a weld to a rotated base frame, and
//! by a weld between two moving bodies; a slider-crank whose slider is guided on a tilted line
//! by a prismatic loop joint to the base (the direction given by the axis, and by a rotated
//! frame, with a motor in it). The reference is the tree of `mechanisms::four_bar` or a tree
//! prismatic joint; projection and KKT must both agree with it, and the loop force at the
//! ground pivot must satisfy Newton's law for the rocker of the reference.

use planar_multibody::loops::mechanisms::{
    FourBar, bar, four_bar_builder, four_bar_closed_form, slider_crank_closed_form, slider_crank_on, wrap,
};
use planar_multibody::loops::{
    AssemblyOptions, Independent, LoopData, LoopSimOptions, LoopSimulator, assemble, assemble_velocities,
    constraint_residual, forward_dynamics, forward_dynamics_kkt,
};
use planar_multibody::*;
use std::f64::consts::PI;

/// Both constrained forward dynamics of `model` at a consistent state; asserts that they agree
/// and that the state really is consistent.
fn both(model: &Model, q: &[f64], qd: &[f64], tau: &[f64], tau_loop: &[f64]) -> (Vec<f64>, LoopData) {
    let mut ld = LoopData::new(model);
    let r = constraint_residual(model, &mut ld, q).unwrap();
    assert!(r < 1e-12, "the mapped state is not on the constraints: {r:e}");
    let kqd = &ld.k_mat * nalgebra::DVector::from_column_slice(qd);
    assert!(kqd.amax() < 1e-12, "the mapped velocities violate K qd = 0: {kqd}");
    let a = forward_dynamics(model, &mut ld, q, qd, tau, tau_loop).unwrap().clone();
    let lam = ld.lambda.clone();
    let b = forward_dynamics_kkt(model, &mut ld, q, qd, tau, tau_loop).unwrap().clone();
    assert!((&a - &b).amax() < 1e-10 * (1.0 + a.amax()), "projection {a} vs KKT {b}");
    assert!((&lam - &ld.lambda).amax() < 1e-9 * (1.0 + lam.amax()), "{lam} vs {}", ld.lambda);
    (a.as_slice().to_vec(), ld)
}

/// The reference four-bar (`mechanisms::four_bar`: crank, coupler, rocker on the base at
/// `(d, 0)`) with `extra` welded to the rocker (in the rocker's frame: origin at the pivot, x
/// towards the tip), which adds it to the rocker's inertia.
fn reference_four_bar(p: &FourBar, extra: Option<Inertia>) -> Model {
    let mut b = four_bar_builder(p).unwrap();
    if let Some(e) = extra {
        b.add_body("rocker_extra", "rocker", JointSpec::fixed("rocker_extra"), e).unwrap();
    }
    b.build().unwrap()
}

/// Crank, coupler and the rocker as one serial chain from the base: the rocker hangs from the
/// coupler's tip with its x axis towards the ground pivot `(d, 0)` (the same uniform bar).
fn serial_chain(p: &FourBar) -> ModelBuilder {
    let mut b = ModelBuilder::new();
    b.add_body("crank", "world", JointSpec::revolute("crank"), bar(p.density * p.a, p.a)).unwrap();
    b.add_body("coupler", "crank", JointSpec::revolute("coupler").at(p.a, 0.0), bar(p.density * p.b, p.b))
        .unwrap();
    b.add_body(
        "rocker",
        "coupler",
        JointSpec::revolute("rocker_pin").at(p.b, 0.0),
        bar(p.density * p.c, p.c),
    )
    .unwrap();
    b
}

/// A consistent state of the reference four-bar at crank angle `t2` on the open branch.
fn reference_state(p: &FourBar, t2: f64, crank_rate: f64) -> (Model, Vec<f64>, Vec<f64>) {
    let model = reference_four_bar(p, None);
    let q = four_bar_closed_form(p, t2, true).unwrap().to_vec();
    let mut qd = vec![crank_rate, 0.0, 0.0];
    let mut ld = LoopData::with_independent(&model, Independent::named(&model, &["crank"]).unwrap()).unwrap();
    assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
    (model, q, qd)
}

/// The chain coordinates of a reference state: crank and coupler as they are, the rocker pin
/// `t4 + pi - t3`.
fn chain_of(q: &[f64], qd: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let t3 = q[0] + q[1];
    (vec![q[0], q[1], wrap(q[2] + PI - t3)], vec![qd[0], qd[1], qd[2] - qd[0] - qd[1]])
}

#[test]
fn revolute_loop_joint_to_the_base_with_a_motor_equals_the_tree_four_bar() {
    let p = FourBar::default();
    // the base on either side: A = the base, B = the rocker (the joint rate is the rocker's
    // absolute rate), or the reverse (the rate and the motor's sign flip, the force on B is
    // the reaction on the base)
    for base_is_a in [true, false] {
        let mut b = serial_chain(&p);
        let (fw, fr) = (Transform::translation([p.d, 0.0]), Transform::translation([p.c, 0.0]));
        if base_is_a {
            b.add_loop_joint("ground_pivot", LoopJointType::Revolute, "world", fw, "rocker", fr).unwrap();
        } else {
            b.add_loop_joint("ground_pivot", LoopJointType::Revolute, "rocker", fr, "world", fw).unwrap();
        }
        b.set_loop_joint_actuated("ground_pivot", true, f64::INFINITY).unwrap();
        let chain = b.build().unwrap();
        let lj = &chain.loop_joints()[0];
        assert_eq!(if base_is_a { lj.body_a } else { lj.body_b }, 0);
        assert_eq!(chain.constraint_rows(), 2);
        let sign = if base_is_a { 1.0 } else { -1.0 };
        for (t2, w) in [(0.4, 1.5), (2.2, -0.8), (-1.9, 2.5)] {
            let (reference, q, qd) = reference_state(&p, t2, w);
            // the reference's rocker torque (against the base) is the chain's loop motor
            let tau_ref = [0.7, -0.2, 0.4];
            let (a_ref, ld_ref) = both(&reference, &q, &qd, &tau_ref, &[]);
            let (qc, qdc) = chain_of(&q, &qd);
            let (a, ld) = both(&chain, &qc, &qdc, &[0.7, -0.2, 0.0], &[sign * 0.4]);
            let scale = 1.0 + a_ref.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert!((a[0] - a_ref[0]).abs() < 1e-10 * scale, "{a:?} vs {a_ref:?}");
            assert!((a[1] - a_ref[1]).abs() < 1e-10 * scale);
            assert!((a[2] - (a_ref[2] - a_ref[0] - a_ref[1])).abs() < 1e-10 * scale);
            // Newton for the reference's rocker: m a_com = F_ground - F_pin + m g, with F_pin
            // the reference loop force on the coupler (the rocker feels -F_pin) and F_ground
            // the chain's loop force on its rocker at the ground pivot (on B: the rocker, or
            // the base, which feels -F_ground)
            let m_c = p.density * p.c;
            let (t4, t4d, t4dd) = (q[2], qd[2], a_ref[2]);
            let h = 0.5 * p.c;
            let a_com =
                [h * (-t4.sin() * t4dd - t4.cos() * t4d * t4d), h * (t4.cos() * t4dd - t4.sin() * t4d * t4d)];
            let f_pin = ld_ref.loop_forces[0];
            let f_ground = ld.loop_forces[0];
            let g = reference.gravity();
            let expected = [m_c * a_com[0] + f_pin.fx - m_c * g[0], m_c * a_com[1] + f_pin.fy - m_c * g[1]];
            assert!((sign * f_ground.fx - expected[0]).abs() < 1e-9 * scale, "{f_ground:?} vs {expected:?}");
            assert!((sign * f_ground.fy - expected[1]).abs() < 1e-9 * scale);
        }
    }
}

#[test]
fn weld_to_a_rotated_base_frame_equals_the_tree_four_bar() {
    // the rocker carries a stub on a pin at its far end; the stub is welded to the base at
    // (d, 0) at 0.4 rad, so the pin becomes the ground pivot (3 rows, 4 joints, 1 DoF)
    let p = FourBar::default();
    let mut b = serial_chain(&p);
    b.add_body(
        "stub",
        "rocker",
        JointSpec::revolute("stub_pin").at(p.c, 0.0),
        Inertia::new(0.4, [0.1, 0.05], 0.003),
    )
    .unwrap();
    let stub_angle = 0.4;
    b.add_loop_joint(
        "bolted",
        LoopJointType::Weld,
        "world",
        Transform::new(stub_angle, [p.d, 0.0]),
        "stub",
        Transform::IDENTITY,
    )
    .unwrap();
    let chain = b.build().unwrap();
    assert_eq!(chain.constraint_rows(), 3);
    for (t2, w) in [(0.9, 1.0), (-2.6, -1.7)] {
        let (reference, q, qd) = reference_state(&p, t2, w);
        // a torque s on the stub pin turns the rocker by -s against the fixed stub
        let (a_ref, _) = both(&reference, &q, &qd, &[0.3, 0.1, 0.25], &[]);
        let (mut qc, mut qdc) = chain_of(&q, &qd);
        let rocker_abs = q[2] + PI;
        qc.push(wrap(stub_angle - rocker_abs));
        qdc.push(-qd[2]);
        let (a, _) = both(&chain, &qc, &qdc, &[0.3, 0.1, 0.0, -0.25], &[]);
        let scale = 1.0 + a_ref.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!((a[0] - a_ref[0]).abs() < 1e-10 * scale, "{a:?} vs {a_ref:?}");
        assert!((a[1] - a_ref[1]).abs() < 1e-10 * scale);
        assert!((a[2] - (a_ref[2] - a_ref[0] - a_ref[1])).abs() < 1e-10 * scale);
        // the stub does not turn
        assert!((a[0] + a[1] + a[2] + a[3]).abs() < 1e-10 * scale);
    }
    // a passive run keeps the weld closed and the energy constant
    let (_, q, qd) = reference_state(&p, 0.9, 2.0);
    let (mut qc, mut qdc) = chain_of(&q, &qd);
    qc.push(wrap(stub_angle - q[2] - PI));
    qdc.push(-qd[2]);
    let mut data = Data::new(&chain);
    let e0 = total_energy(&chain, &mut data, &qc, &qdc).unwrap();
    let mut sim = LoopSimulator::new(&chain, LoopSimOptions::default());
    let mut passive = |_: f64, _: &[f64], _: &[f64], _: &mut [f64], _: &mut [f64]| {};
    for k in 0..2000 {
        sim.step(&chain, k as f64 * 1e-3, &mut qc, &mut qdc, &mut passive).unwrap();
        assert!(sim.residual() < 1e-9);
    }
    let e1 = total_energy(&chain, &mut data, &qc, &qdc).unwrap();
    assert!(((e1 - e0) / e0).abs() < 1e-7, "{e0} -> {e1}");
    assert!((wrap(qc.iter().sum::<f64>() - stub_angle)).abs() < 1e-9, "the stub stays at its angle");
}

#[test]
fn weld_between_two_moving_bodies_equals_a_heavier_rocker() {
    // a post on its own pivot at (d, 0), welded to the chain's rocker: the two move as the
    // reference's rocker with the post's inertia added
    let p = FourBar::default();
    let post = Inertia::new(0.6, [0.9, -0.2], 0.05);
    let mut b = serial_chain(&p);
    b.add_body("post", "world", JointSpec::revolute("post").at(p.d, 0.0), post).unwrap();
    // the weld frame on the rocker: at its far end, x reversed (pointing from the pivot to
    // the coupler's tip, like the post's x axis)
    b.add_loop_joint(
        "weld",
        LoopJointType::Weld,
        "rocker",
        Transform::new(PI, [p.c, 0.0]),
        "post",
        Transform::IDENTITY,
    )
    .unwrap();
    let chain = b.build().unwrap();
    assert!(chain.loop_joints()[0].body_a != 0 && chain.loop_joints()[0].body_b != 0);
    let reference = reference_four_bar(&p, Some(post));
    for (t2, w) in [(0.2, 1.2), (1.7, -2.0), (-0.9, 0.6)] {
        let q = four_bar_closed_form(&p, t2, false).unwrap().to_vec();
        let mut qd = vec![w, 0.0, 0.0];
        let mut ld =
            LoopData::with_independent(&reference, Independent::named(&reference, &["crank"]).unwrap())
                .unwrap();
        assemble_velocities(&reference, &mut ld, &q, &mut qd).unwrap();
        let (a_ref, _) = both(&reference, &q, &qd, &[-0.4, 0.2, 0.6], &[]);
        let (mut qc, mut qdc) = chain_of(&q, &qd);
        qc.push(q[2]);
        qdc.push(qd[2]);
        let (a, _) = both(&chain, &qc, &qdc, &[-0.4, 0.2, 0.0, 0.6], &[]);
        let scale = 1.0 + a_ref.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!((a[0] - a_ref[0]).abs() < 1e-10 * scale, "{a:?} vs {a_ref:?}");
        assert!((a[1] - a_ref[1]).abs() < 1e-10 * scale);
        assert!((a[2] - (a_ref[2] - a_ref[0] - a_ref[1])).abs() < 1e-10 * scale);
        assert!((a[3] - a_ref[2]).abs() < 1e-10 * scale);
    }
}

#[test]
fn prismatic_loop_joint_to_the_base_on_a_tilted_line_equals_a_tree_slider() {
    let (r, l) = (0.3, 1.0);
    let p0 = [0.2, -0.15];
    let alpha: f64 = 0.6;
    let u = [alpha.cos(), alpha.sin()];
    let slider = Inertia::new(0.5, [0.04, -0.02], 0.01);
    // the reference: the slider on a tree prismatic joint along `u` through `p0`, the rod
    // pinned to it by a revolute loop joint
    let reference = slider_crank_on(r, l, p0, u, slider).unwrap();
    // the chain: the slider hangs from the rod's tip on a pin; the guide is a prismatic loop
    // joint between the base and the slider, the direction given once by the axis and once by
    // a rotated frame on the base (and the same rotation on the slider's side)
    let chains: Vec<Model> = [
        (Transform::translation(p0), [u[0], u[1]], Transform::IDENTITY),
        (Transform::new(alpha, p0), [1.0, 0.0], Transform::new(alpha, [0.0, 0.0])),
        // a non-unit axis is normalised
        (Transform::translation(p0), [3.0 * u[0], 3.0 * u[1]], Transform::IDENTITY),
    ]
    .into_iter()
    .map(|(fa, axis, fb)| {
        let mut b = ModelBuilder::new();
        b.add_body("crank", "world", JointSpec::revolute("crank"), bar(r, r)).unwrap();
        b.add_body("rod", "crank", JointSpec::revolute("rod").at(r, 0.0), bar(l, l)).unwrap();
        b.add_body("slider", "rod", JointSpec::revolute("pin").at(l, 0.0), slider).unwrap();
        b.add_loop_joint("guide", LoopJointType::Prismatic { axis }, "world", fa, "slider", fb).unwrap();
        b.set_loop_joint_actuated("guide", true, f64::INFINITY).unwrap();
        b.build().unwrap()
    })
    .collect();
    let mut ld_ref =
        LoopData::with_independent(&reference, Independent::named(&reference, &["crank"]).unwrap()).unwrap();
    for (theta, w) in [(0.3, 2.0), (2.0, -1.0), (-2.4, 3.0)] {
        // closed form of the reference: the rod's tip on the line p0 + s u at distance l from
        // the crank tip, the root with the slider ahead of the crank
        let (s, rod_abs) = slider_crank_closed_form(r, l, p0, u, theta).unwrap();
        let mut q = vec![theta, wrap(rod_abs - theta), s + 0.05];
        assemble(&reference, &mut ld_ref, &mut q, &AssemblyOptions::default()).unwrap();
        assert!((q[2] - s).abs() < 1e-10, "the reference closes at the closed form: {} vs {s}", q[2]);
        let mut qd = vec![w, 0.0, 0.0];
        assemble_velocities(&reference, &mut ld_ref, &q, &mut qd).unwrap();
        // the reference's slide force is the chain's guide motor (rate u . v_slider)
        let (a_ref, ld_fd) = both(&reference, &q, &qd, &[0.5, -0.3, 1.5], &[]);
        let scale = 1.0 + a_ref.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        // Newton-Euler for the slider (it translates: a_com = sdd u): the guide's force F_g,
        // the motor's 1.5 u, the pin force of the rod (minus the reference's wrist-pin force
        // on the rod) and gravity, all at the slider's origin except gravity at the com
        let (m_s, com) = (0.5, [0.04, -0.02]);
        let g = reference.gravity();
        let a_com = [a_ref[2] * u[0], a_ref[2] * u[1]];
        let f_w = ld_fd.loop_forces[0];
        let f_g_expected =
            [m_s * (a_com[0] - g[0]) - 1.5 * u[0] + f_w.fx, m_s * (a_com[1] - g[1]) - 1.5 * u[1] + f_w.fy];
        // moments about the origin: n_g + com x m g = com x m a_com
        let n_g_expected = m_s * (com[0] * (a_com[1] - g[1]) - com[1] * (a_com[0] - g[0]));
        for chain in &chains {
            let qc = [q[0], q[1], wrap(-q[0] - q[1])];
            let qdc = [qd[0], qd[1], -qd[0] - qd[1]];
            let (a, ld) = both(chain, &qc, &qdc, &[0.5, -0.3, 0.0], &[1.5]);
            assert!((a[0] - a_ref[0]).abs() < 1e-10 * scale, "{a:?} vs {a_ref:?}");
            assert!((a[1] - a_ref[1]).abs() < 1e-10 * scale);
            assert!((a[2] + a[0] + a[1]).abs() < 1e-10 * scale, "the slider does not turn");
            // the guide's motion row is the slide rate
            let rate: f64 = (0..3).map(|j| ld.act_rows[(0, j)] * qdc[j]).sum();
            assert!((rate - qd[2]).abs() < 1e-12, "{rate} vs {}", qd[2]);
            let f = ld.loop_forces[0];
            assert!(
                (f.fx - f_g_expected[0]).abs() < 1e-9 * scale
                    && (f.fy - f_g_expected[1]).abs() < 1e-9 * scale,
                "{f:?} vs {f_g_expected:?}"
            );
            assert!((f.n - n_g_expected).abs() < 1e-9 * scale, "{} vs {n_g_expected}", f.n);
        }
    }
}
