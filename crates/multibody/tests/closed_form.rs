//! Closed-form checks: single and double pendulum H, C, gravity torques, and the spatial kernels.

use planar_multibody::*;

fn pendulum(m: f64, l: f64, i_com: f64) -> Model {
    let mut b = ModelBuilder::new();
    // hanging along -y at q = 0
    b.add_body("link", "world", JointSpec::revolute("j"), Inertia::new(m, [0.0, -l], i_com)).unwrap();
    b.build().unwrap()
}

#[test]
fn single_pendulum_closed_form() {
    let (m, l, ic, g) = (1.3, 0.7, 0.02, 9.81);
    let model = pendulum(m, l, ic);
    let mut data = Data::new(&model);
    for &q in &[0.0, 0.4, -1.2, 2.5] {
        let qd = 0.9;
        let h = crba(&model, &mut data, &[q]).unwrap()[(0, 0)];
        assert!((h - (ic + m * l * l)).abs() < 1e-12);
        // V = -m g l cos q  => G = m g l sin q
        let gq = gravity_torques(&model, &mut data, &[q]).unwrap()[0];
        assert!((gq - m * g * l * q.sin()).abs() < 1e-12, "{gq}");
        let c = bias_forces(&model, &mut data, &[q], &[qd], ExternalForces::None).unwrap()[0];
        assert!((c - m * g * l * q.sin()).abs() < 1e-12);
        let qdd = aba(&model, &mut data, &[q], &[qd], &[0.3], ExternalForces::None).unwrap()[0];
        assert!((qdd - (0.3 - m * g * l * q.sin()) / (ic + m * l * l)).abs() < 1e-12);
    }
}

#[test]
fn double_pendulum_closed_form() {
    // point masses m1 at l1, m2 at l1 + l2 along the links, links hanging along +x at q = 0,
    // gravity along -y: the textbook formulas with angles from the x axis.
    let (m1, m2, l1, l2, g) = (0.7, 0.5, 0.4, 0.3, 9.81);
    let mut b = ModelBuilder::new();
    b.add_body("a", "world", JointSpec::revolute("j1"), Inertia::point_mass(m1, [l1, 0.0])).unwrap();
    b.add_body("b", "a", JointSpec::revolute("j2").at(l1, 0.0), Inertia::point_mass(m2, [l2, 0.0])).unwrap();
    let model = b.build().unwrap();
    let mut data = Data::new(&model);
    let (q1, q2, qd1, qd2) = (0.3, -0.8, 1.1, -0.4);
    let q = [q1, q2];
    let qd = [qd1, qd2];
    let h = crba(&model, &mut data, &q).unwrap().clone();
    let c2 = q2.cos();
    let h11 = m1 * l1 * l1 + m2 * (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * c2);
    let h12 = m2 * (l2 * l2 + l1 * l2 * c2);
    let h22 = m2 * l2 * l2;
    assert!((h[(0, 0)] - h11).abs() < 1e-12);
    assert!((h[(0, 1)] - h12).abs() < 1e-12);
    assert!((h[(1, 0)] - h12).abs() < 1e-12);
    assert!((h[(1, 1)] - h22).abs() < 1e-12);
    let s2 = q2.sin();
    let hh = m2 * l1 * l2 * s2;
    let g1 = (m1 + m2) * g * l1 * q1.cos() + m2 * g * l2 * (q1 + q2).cos();
    let g2 = m2 * g * l2 * (q1 + q2).cos();
    let c1 = -hh * (2.0 * qd1 * qd2 + qd2 * qd2) + g1;
    let c2v = hh * qd1 * qd1 + g2;
    let c = bias_forces(&model, &mut data, &q, &qd, ExternalForces::None).unwrap();
    assert!((c[0] - c1).abs() < 1e-12, "{} {}", c[0], c1);
    assert!((c[1] - c2v).abs() < 1e-12, "{} {}", c[1], c2v);
}

#[test]
fn transform_kernels_match_matrices() {
    let x = Transform::new(0.7, [0.3, -1.2]);
    let y = Transform::new(-1.9, [2.0, 0.5]);
    let m = Motion::new(0.4, -1.0, 2.5);
    let f = Force::new(-0.3, 1.5, 0.8);
    let xm = x.to_matrix();
    assert!((x.apply_motion(&m).to_vector() - xm * m.to_vector()).norm() < 1e-14);
    let xf = xm.try_inverse().unwrap().transpose();
    assert!((x.apply_force(&f).to_vector() - xf * f.to_vector()).norm() < 1e-14);
    assert!((x.inv_apply_force(&f).to_vector() - xm.transpose() * f.to_vector()).norm() < 1e-14);
    assert!((x.inv_apply_motion(&m).to_vector() - xm.try_inverse().unwrap() * m.to_vector()).norm() < 1e-14);
    assert!((x.inverse().to_matrix() - xm.try_inverse().unwrap()).norm() < 1e-14);
    assert!((y.compose(&x).to_matrix() - y.to_matrix() * xm).norm() < 1e-14);
    // power is invariant
    assert!((x.apply_motion(&m).dot(&x.apply_force(&f)) - m.dot(&f)).abs() < 1e-14);
    // crm and crf
    let v = Motion::new(0.9, 0.2, -0.7);
    let crm = nalgebra::Matrix3::new(0.0, 0.0, 0.0, v.vy, 0.0, -v.w, -v.vx, v.w, 0.0);
    assert!((v.cross_motion(&m).to_vector() - crm * m.to_vector()).norm() < 1e-14);
    assert!((v.cross_force(&f).to_vector() + crm.transpose() * f.to_vector()).norm() < 1e-14);
    // inertia transform
    let i = Inertia::new(2.0, [0.3, -0.1], 0.05);
    let ip = i.transform_to_parent(&x);
    assert!((ip.to_matrix() - xm.transpose() * i.to_matrix() * xm).norm() < 1e-13);
    let ia = ArticulatedInertia::from(i);
    assert!((ia.transform_to_parent(&x).to_matrix() - xm.transpose() * i.to_matrix() * xm).norm() < 1e-13);
    assert!((i.mul_motion(&m).to_vector() - i.to_matrix() * m.to_vector()).norm() < 1e-14);
}

/// The per-joint-type kernels equal their generic forms (`X_J(q) x_tree`, `S^T f`, ...).
#[test]
fn joint_kernels_match_generic_forms() {
    let x_tree = Transform::new(0.4, [0.3, -0.2]);
    let f = Force::new(0.7, -1.1, 0.4);
    let v = Motion::new(0.3, -0.8, 1.9);
    let i = Inertia::new(1.5, [0.2, 0.1], 0.03);
    let ia = ArticulatedInertia { a: [0.9, 0.1, -0.2, 1.3, 0.05, 1.1] };
    for jt in [JointType::Revolute, JointType::RevoluteCw, JointType::Prismatic { axis: [0.6, 0.8] }] {
        for q in [-2.3, 0.0, 0.9] {
            let generic = jt.jcalc(q).compose(&x_tree);
            let fast = jt.x_up(q, &x_tree);
            assert!((generic.to_matrix() - fast.to_matrix()).norm() < 1e-14);
        }
        let s = jt.s();
        assert!((jt.s_dot(&f) - s.dot(&f)).abs() < 1e-15);
        let mut m = v;
        jt.add_s(&mut m, 0.7);
        assert!(((m - v) - s * 0.7).to_vector().norm() < 1e-15);
        assert!((jt.v_cross_s(&v, 0.7) - v.cross_motion(&(s * 0.7))).to_vector().norm() < 1e-15);
        assert!((jt.inertia_s(&i) - i.mul_motion(&s)).to_vector().norm() < 1e-15);
        assert!((jt.articulated_s(&ia) - ia.mul_motion(&s)).to_vector().norm() < 1e-15);
    }
}

/// The remaining kernels against their definitions: the inertia's construction (parallel-axis
/// theorem), centre of mass and rotational inertia back, transform to the child, the
/// articulated inertia's product and rank-1 update, points and forces at points.
#[test]
fn spatial_kernels_against_definitions() {
    let (m, c, ic) = (2.5, [0.4, -0.3], 0.07);
    let i = Inertia::new(m, c, ic);
    assert!((i.i_o - (ic + m * 0.25)).abs() < 1e-15 && i.h == [m * c[0], m * c[1]]);
    assert!((i.com()[0] - c[0]).abs() < 1e-15 && (i.com()[1] - c[1]).abs() < 1e-15);
    assert!((i.i_com() - ic).abs() < 1e-15);
    // the inertia about the centre of mass is diag(ic, m, m) after a translation to c
    let at_com = i.transform_to_child(&Transform::translation(c));
    assert!(
        (at_com.to_matrix() - nalgebra::Matrix3::new(ic, 0.0, 0.0, 0.0, m, 0.0, 0.0, 0.0, m)).norm() < 1e-14
    );
    // a rod of length L about its centre: m L^2 / 12
    let rod = Inertia::rod(1.2, [0.0, 0.0], [0.0, -0.5]);
    assert!((rod.i_com() - 1.2 * 0.25 / 12.0).abs() < 1e-15 && (rod.com()[1] + 0.25).abs() < 1e-15);
    // transform to the child undoes transform to the parent
    let x = Transform::new(-0.6, [0.2, 0.9]);
    let back = i.transform_to_parent(&x).transform_to_child(&x);
    assert!((back.to_matrix() - i.to_matrix()).norm() < 1e-14);
    // kinetic energy v . I v / 2
    let v = Motion::new(0.3, -1.1, 0.6);
    let e = 0.5 * v.to_vector().dot(&(i.to_matrix() * v.to_vector()));
    assert!((i.kinetic_energy(&v) - e).abs() < 1e-15);
    // articulated inertia: product, rank-1 update, sum
    let ia = ArticulatedInertia { a: [0.9, 0.1, -0.2, 1.3, 0.05, 1.1] };
    assert!((ia.mul_motion(&v).to_vector() - ia.to_matrix() * v.to_vector()).norm() < 1e-15);
    let u = Force::new(0.4, -0.2, 0.7);
    let upd = ia.sub_outer(&u, 1.0 / 2.0);
    let want = ia.to_matrix() - u.to_vector() * u.to_vector().transpose() / 2.0;
    assert!((upd.to_matrix() - want).norm() < 1e-15);
    let mut sum = ia;
    sum.add_assign(&ArticulatedInertia::from(i));
    assert!((sum.to_matrix() - ia.to_matrix() - i.to_matrix()).norm() < 1e-15);
    // points: B coordinates -> A coordinates is the inverse of A -> B, and rotations alike
    let p = [0.7, -0.4];
    let pa = x.inv_apply_point(p);
    let pb = x.apply_point(pa);
    assert!((pb[0] - p[0]).abs() < 1e-15 && (pb[1] - p[1]).abs() < 1e-15);
    let r = x.rotate(x.inv_rotate(p));
    assert!((r[0] - p[0]).abs() < 1e-15 && (r[1] - p[1]).abs() < 1e-15);
    assert!((x.angle() + 0.6).abs() < 1e-15);
    // the velocity of a body point from a motion vector agrees with the point map: the
    // motion vector mapped to a frame at the point has the point's velocity as linear part
    let at_p = Transform::translation(p).apply_motion(&v);
    assert!((at_p.vx - (v.vx - v.w * p[1])).abs() < 1e-15 && (at_p.vy - (v.vy + v.w * p[0])).abs() < 1e-15);
    // a force at a point: moment about the origin p x f, about the point itself zero
    let f = Force::at_point(p, [1.5, -0.5]);
    assert!((f.n - (p[0] * -0.5 - p[1] * 1.5)).abs() < 1e-15 && f.moment_about(p).abs() < 1e-15);
    // mapping a force to a frame at q gives its moment about q
    let q = [-0.3, 0.8];
    let fq = Transform::translation(q).apply_force(&f);
    assert!((fq.n - f.moment_about(q)).abs() < 1e-15);
}

/// A slider along an oblique in-plane axis in a rotated joint frame: H = m, C = G =
/// -m g . u_world (no velocity terms without rotation), ABA and RNEA invert each other.
#[test]
fn oblique_prismatic_closed_form() {
    let (m, beta) = (1.7, 0.4f64);
    let axis = [2.0, 1.0];
    let n = (5.0f64).sqrt();
    let u = [axis[0] / n, axis[1] / n];
    let (sb, cb) = beta.sin_cos();
    let u_world = [cb * u[0] - sb * u[1], sb * u[0] + cb * u[1]];
    let g = [1.5, -9.81];
    let mut b = ModelBuilder::new();
    b.gravity(g);
    b.add_body(
        "slider",
        "world",
        JointSpec::prismatic("s", axis).at_pose(0.3, -0.2, beta),
        Inertia::new(m, [0.1, 0.2], 0.03),
    )
    .unwrap();
    let model = b.build().unwrap();
    let mut data = Data::new(&model);
    let g_dot_u = g[0] * u_world[0] + g[1] * u_world[1];
    for (q, qd, tau) in [(0.0, 0.0, 0.0), (0.8, -1.3, 2.0), (-2.1, 0.4, -0.7)] {
        assert!((crba(&model, &mut data, &[q]).unwrap()[(0, 0)] - m).abs() < 1e-14);
        assert!((gravity_torques(&model, &mut data, &[q]).unwrap()[0] + m * g_dot_u).abs() < 1e-13);
        assert!(
            (bias_forces(&model, &mut data, &[q], &[qd], ExternalForces::None).unwrap()[0] + m * g_dot_u)
                .abs()
                < 1e-13
        );
        let qdd = aba(&model, &mut data, &[q], &[qd], &[tau], ExternalForces::None).unwrap()[0];
        assert!((qdd - (tau / m + g_dot_u)).abs() < 1e-13, "{qdd}");
        // the body moved along the world axis
        forward_kinematics(&model, &mut data, &[q]).unwrap();
        let o = data.x_world()[1].r;
        assert!(
            (o[0] - (0.3 + q * u_world[0])).abs() < 1e-15 && (o[1] - (-0.2 + q * u_world[1])).abs() < 1e-15
        );
        assert!((data.x_world()[1].angle() - beta).abs() < 1e-15);
    }
}

/// A revolute joint carrying a radial slider (polar coordinates theta, r = r0 + q2) with a
/// point mass m at the slider's origin and rotational inertias i1, ic: the Lagrangian gives
/// `H = diag(i1 + ic + m r^2, m)`, `C = [2 m r rd thd + m g r cos th, -m r thd^2 + m g sin th]`.
#[test]
fn revolute_prismatic_polar_closed_form() {
    let (i1, m, ic, r0, g) = (0.05, 1.3, 0.02, 0.4, 9.81);
    let mut b = ModelBuilder::new();
    b.add_body("arm", "world", JointSpec::revolute("th"), Inertia::new(0.0, [0.0, 0.0], i1)).unwrap();
    b.add_body(
        "slider",
        "arm",
        JointSpec::prismatic("r", [1.0, 0.0]).at(r0, 0.0),
        Inertia::new(m, [0.0, 0.0], ic),
    )
    .unwrap();
    let model = b.build().unwrap();
    let mut data = Data::new(&model);
    for (th, q2, thd, rd) in [(0.3, 0.1, 1.2, -0.7), (-2.0, -0.25, -0.4, 1.5), (1.1, 0.6, 2.0, 0.3)] {
        let r = r0 + q2;
        let h = crba(&model, &mut data, &[th, q2]).unwrap().clone();
        assert!((h[(0, 0)] - (i1 + ic + m * r * r)).abs() < 1e-14);
        assert!(h[(0, 1)].abs() < 1e-14 && h[(1, 0)].abs() < 1e-14);
        assert!((h[(1, 1)] - m).abs() < 1e-14);
        let c = bias_forces(&model, &mut data, &[th, q2], &[thd, rd], ExternalForces::None).unwrap();
        let c1 = 2.0 * m * r * rd * thd + m * g * r * th.cos();
        let c2 = -m * r * thd * thd + m * g * th.sin();
        assert!((c[0] - c1).abs() < 1e-13 && (c[1] - c2).abs() < 1e-13, "{c} vs [{c1}, {c2}]");
    }
}

/// Armature adds to H's diagonal, to RNEA's `tau` and ABA's `D`, and to the kinetic energy.
#[test]
fn armature_closed_form() {
    let (m, l, ic, arm, g) = (0.9, 0.5, 0.01, 0.04, 9.81);
    let mut b = ModelBuilder::new();
    b.add_body("link", "world", JointSpec::revolute("j").armature(arm), Inertia::new(m, [0.0, -l], ic))
        .unwrap();
    let model = b.build().unwrap();
    let mut data = Data::new(&model);
    let hh = ic + m * l * l + arm;
    for (q, qd, qdd) in [(0.2, 1.0, -0.5), (2.4, -0.3, 1.7)] {
        assert!((crba(&model, &mut data, &[q]).unwrap()[(0, 0)] - hh).abs() < 1e-14);
        let tau = rnea(&model, &mut data, &[q], &[qd], &[qdd], ExternalForces::None).unwrap()[0];
        assert!((tau - (hh * qdd + m * g * l * q.sin())).abs() < 1e-13);
        let a = aba(&model, &mut data, &[q], &[qd], &[tau], ExternalForces::None).unwrap()[0];
        assert!((a - qdd).abs() < 1e-13);
        let t = kinetic_energy(&model, &mut data, &[q], &[qd]).unwrap();
        assert!((t - 0.5 * hh * qd * qd).abs() < 1e-15);
    }
}

/// External forces on the double pendulum in world and in body coordinates: a force `F` at the
/// tip (world point p) and a pure moment `n` on body 2 contribute `-(J^T [n + p x F ...])`
/// to the inverse dynamics, with the lever arms from each joint written out by hand.
#[test]
fn external_forces_world_and_body_closed_form() {
    let (m1, m2, l1, l2) = (0.7, 0.5, 0.4, 0.3);
    let mut b = ModelBuilder::new();
    b.add_body("a", "world", JointSpec::revolute("j1"), Inertia::point_mass(m1, [l1, 0.0])).unwrap();
    b.add_body("b", "a", JointSpec::revolute("j2").at(l1, 0.0), Inertia::point_mass(m2, [l2, 0.0])).unwrap();
    let model = b.build().unwrap();
    let mut data = Data::new(&model);
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    let (fw, n) = ([1.3, -0.6], 0.25);
    for (q1, q2) in [(0.3, -0.8), (2.0, 1.1), (-1.4, 0.2)] {
        let (q, qd, qdd) = ([q1, q2], [0.4, -1.2], [0.9, 0.3]);
        let free = rnea(&model, &mut data, &q, &qd, &qdd, ExternalForces::None).unwrap().clone();
        let j2 = [l1 * q1.cos(), l1 * q1.sin()];
        let p = [j2[0] + l2 * (q1 + q2).cos(), j2[1] + l2 * (q1 + q2).sin()];
        let want = [free[0] - n - cross(p, fw), free[1] - n - cross([p[0] - j2[0], p[1] - j2[1]], fw)];
        // world coordinates: the force about the world origin
        let mut f = Force::at_point(p, fw);
        f.n += n;
        let world = [Force::ZERO, f];
        let tw = rnea(&model, &mut data, &q, &qd, &qdd, ExternalForces::World(&world)).unwrap().clone();
        // body coordinates: body 2's frame sits at joint 2, rotated by q1 + q2; the tip is at (l2, 0)
        let (s, c) = (q1 + q2).sin_cos();
        let f_local = [c * fw[0] + s * fw[1], -s * fw[0] + c * fw[1]];
        let mut fb = Force::at_point([l2, 0.0], f_local);
        fb.n += n;
        let body = [Force::ZERO, fb];
        let tb = rnea(&model, &mut data, &q, &qd, &qdd, ExternalForces::Body(&body)).unwrap().clone();
        for k in 0..2 {
            assert!((tw[k] - want[k]).abs() < 1e-13, "world {k}: {} vs {}", tw[k], want[k]);
            assert!((tb[k] - want[k]).abs() < 1e-13, "body {k}: {} vs {}", tb[k], want[k]);
        }
        // the bias vector and ABA see the same forces
        let cw = bias_forces(&model, &mut data, &q, &qd, ExternalForces::World(&world)).unwrap().clone();
        let h = crba(&model, &mut data, &q).unwrap().clone();
        let hq = &h * nalgebra::DVector::from_column_slice(&qdd);
        for k in 0..2 {
            assert!((cw[k] + hq[k] - want[k]).abs() < 1e-13);
        }
        for ext in [ExternalForces::World(&world), ExternalForces::Body(&body)] {
            let a = aba(&model, &mut data, &q, &qd, &want, ext).unwrap();
            assert!((a[0] - qdd[0]).abs() < 1e-12 && (a[1] - qdd[1]).abs() < 1e-12, "{a}");
        }
    }
}

/// The paper's triple pendulum (section 5): point masses 0.7, 0.5, 0.3 kg at heights 0.2,
/// 0.45, 0.8 m when upright at q = 0; its H(0) is `H_ij = sum_{k >= max(i, j)} m_k (y_k -
/// y_(i-1)) (y_k - y_(j-1))` for the collinear upright chain; the upright toppling time
/// constant `sqrt(H_11 / (m g c_y))` is the paper's 0.233 s (the top of its range 0.21-0.233 s).
#[test]
fn triple_pendulum_is_the_papers() {
    let model = models::triple_pendulum();
    let mut data = Data::new(&model);
    let (m, y_joint, y_mass) = ([0.7, 0.5, 0.3], [0.0, 0.2, 0.45], [0.2, 0.45, 0.8]);
    assert_eq!(model.nv(), 3);
    assert_eq!(model.joint_names_in_order(), ["q1", "q2", "q3"]);
    forward_kinematics(&model, &mut data, &[0.0; 3]).unwrap();
    for k in 0..3 {
        let i = k + 1;
        assert!((model.inertias()[i].m - m[k]).abs() < 1e-15 && model.inertias()[i].i_com().abs() < 1e-15);
        let p = body_point_world(&data, i, model.inertias()[i].com());
        assert!(p[0].abs() < 1e-15 && (p[1] - y_mass[k]).abs() < 1e-15, "mass {k} at {p:?}");
        assert!((data.x_world()[i].r[1] - y_joint[k]).abs() < 1e-15, "joint {k}");
    }
    let (tip, _) = frame_pose(&model, &data, model.frame_id("tip").unwrap());
    assert!(tip[0].abs() < 1e-15 && (tip[1] - 0.8).abs() < 1e-15);
    let h = crba(&model, &mut data, &[0.0; 3]).unwrap().clone();
    for i in 0..3 {
        for j in 0..3 {
            let want: f64 =
                (i.max(j)..3).map(|k| m[k] * (y_mass[k] - y_joint[i]) * (y_mass[k] - y_joint[j])).sum();
            assert!((h[(i, j)] - want).abs() < 1e-15, "H({i}, {j}) = {} vs {want}", h[(i, j)]);
        }
    }
    let c = center_of_mass(&model, &mut data, &[0.0; 3]).unwrap();
    let mass = model.total_mass();
    assert!((mass - 1.5).abs() < 1e-15 && (c[1] - 0.605 / 1.5).abs() < 1e-15);
    let tc = (h[(0, 0)] / (mass * 9.81 * c[1])).sqrt();
    assert!((tc - 0.233).abs() < 5e-4, "Tc = {tc}");
    // potential energy: V = sum m_k g y_k upright, and hanging (q1 = pi) its negative
    let v_up: f64 = (0..3).map(|k| m[k] * 9.81 * y_mass[k]).sum();
    assert!((potential_energy(&model, &mut data, &[0.0; 3]).unwrap() - v_up).abs() < 1e-13);
    let v_down = potential_energy(&model, &mut data, &[std::f64::consts::PI, 0.0, 0.0]).unwrap();
    assert!((v_down + v_up).abs() < 1e-13);
}

/// The spatial types are `Copy`, the model and data can cross threads (`Send + Sync`).
#[test]
fn types_are_copy_and_thread_safe() {
    fn copy<T: Copy>() {}
    fn send_sync<T: Send + Sync>() {}
    copy::<Motion>();
    copy::<Force>();
    copy::<Transform>();
    copy::<Inertia>();
    copy::<ArticulatedInertia>();
    copy::<JointType>();
    send_sync::<Model>();
    send_sync::<Data>();
    let model = models::triple_pendulum();
    let h = std::thread::scope(|s| {
        s.spawn(|| {
            let mut data = Data::new(&model);
            crba(&model, &mut data, &[0.0; 3]).unwrap()[(0, 0)]
        })
        .join()
        .unwrap()
    });
    assert!((h - (0.7 * 0.2 * 0.2 + 0.5 * 0.45 * 0.45 + 0.3 * 0.8 * 0.8)).abs() < 1e-15);
}

/// The 3-DoF planar floating base (x, y, theta on two massless bodies): H is
/// `[[m, 0, -m c_y], [0, m, m c_x], [-m c_y, m c_x, i_com + m |c|^2]]` with `c` the centre of
/// mass's offset from the body origin in world axes; a free spinning body's centre of mass
/// falls with g while its spin stays constant, so the origin accelerates with `g + w^2 c`.
#[test]
fn floating_base_closed_form() {
    let (m, com, ic) = (2.0, [0.3, -0.1], 0.05);
    let g = [0.5, -9.81];
    let mut b = ModelBuilder::new();
    b.gravity(g);
    let body = b.add_floating_base("torso", "world", Inertia::new(m, com, ic)).unwrap();
    let model = b.build().unwrap();
    assert_eq!((model.nv(), body), (3, 3));
    assert_eq!(model.joint_names_in_order(), ["torso_x", "torso_y", "torso_theta"]);
    let mut data = Data::new(&model);
    for (q, qd) in [([0.4, -1.0, 0.7f64], [0.2, 0.1, 1.5f64]), ([-2.0, 3.0, -2.5], [0.0, -1.0, -0.8])] {
        let (s, c) = q[2].sin_cos();
        let cw = [c * com[0] - s * com[1], s * com[0] + c * com[1]];
        let h = crba(&model, &mut data, &q).unwrap().clone();
        let want = nalgebra::Matrix3::new(
            m,
            0.0,
            -m * cw[1],
            0.0,
            m,
            m * cw[0],
            -m * cw[1],
            m * cw[0],
            ic + m * (cw[0] * cw[0] + cw[1] * cw[1]),
        );
        assert!((&h - want).amax() < 1e-14, "{h}");
        // with tau = 0 the centre of mass falls with g and the spin stays constant
        let qdd = aba(&model, &mut data, &q, &qd, &[0.0; 3], ExternalForces::None).unwrap().clone();
        assert!(qdd[2].abs() < 1e-13);
        // the origin's acceleration: c_ddot = g, c = origin + cw, so origin_ddot = g + w^2 cw
        let w2 = qd[2] * qd[2];
        assert!((qdd[0] - (g[0] + w2 * cw[0])).abs() < 1e-13 && (qdd[1] - (g[1] + w2 * cw[1])).abs() < 1e-13);
        let qdd2 =
            forward_dynamics_crba(&model, &mut data, &q, &qd, &[0.0; 3], ExternalForces::None).unwrap();
        assert!((qdd2 - &qdd).amax() < 1e-12);
    }
}
