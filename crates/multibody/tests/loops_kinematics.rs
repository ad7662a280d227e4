//! Loop kinematics: Freudenstein closed-form positions of a Grashof four-bar on both branches,
//! K G = 0, g consistent with k (and with finite differences of K qd), exactness of K.

use planar_multibody::loops::mechanisms::{
    FourBar, four_bar, four_bar_closed_form, four_bar_ladder, four_bar_ladder_configuration, slider_crank,
    wrap,
};
use planar_multibody::loops::{
    AssemblyOptions, Independent, LoopData, assemble, assemble_velocities, constraint_residual,
    evaluate_constraints, projection,
};
use planar_multibody::*;

#[test]
fn freudenstein_positions_both_branches() {
    let p = FourBar::default();
    let model = four_bar(&p).unwrap();
    assert_eq!(model.constraint_rows(), 2);
    let mut ld = LoopData::with_independent(&model, Independent::named(&model, &["crank"]).unwrap()).unwrap();
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for k in 0..12 {
        let t2 = -3.0 + 0.5 * k as f64;
        for open in [true, false] {
            let exact =
                four_bar_closed_form(&p, t2, open).expect("Grashof crank-rocker closes at every crank angle");
            // a guess 0.15 rad off on the dependent joints picks the same branch
            let mut q = [t2, exact[1] + 0.15, exact[2] - 0.15];
            let its = assemble(&model, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
            assert!(its < 20, "{its} iterations");
            assert_eq!(q[0], t2, "the independent crank angle is held");
            worst = worst.max(wrap(q[1] - exact[1]).abs()).max(wrap(q[2] - exact[2]).abs());
            assert!(wrap(q[1] - exact[1]).abs() < 1e-10, "t2 {t2} open {open}: {:?} vs {:?}", q, exact);
            assert!(wrap(q[2] - exact[2]).abs() < 1e-10, "t2 {t2} open {open}: {:?} vs {:?}", q, exact);
            let r = constraint_residual(&model, &mut ld, &q).unwrap();
            assert!(r < 1e-12);
            checked += 1;
        }
    }
    assert_eq!(checked, 24);
    eprintln!("Freudenstein: 12 crank angles x 2 branches, max |q - closed form| = {worst:e} rad");
    // the Freudenstein helper agrees with a circle intersection: the rocker tip lies on the
    // circle of radius b about the crank tip and of radius c about the rocker pivot
    for k in 0..12 {
        let t2 = -3.0 + 0.5 * k as f64;
        let pa = [p.a * t2.cos(), p.a * t2.sin()];
        let o4 = [p.d, 0.0];
        let (dx, dy) = (o4[0] - pa[0], o4[1] - pa[1]);
        let dist = (dx * dx + dy * dy).sqrt();
        let along = (p.b * p.b - p.c * p.c + dist * dist) / (2.0 * dist);
        let h = (p.b * p.b - along * along).sqrt();
        let mid = [pa[0] + along * dx / dist, pa[1] + along * dy / dist];
        let tips = [
            [mid[0] - h * dy / dist, mid[1] + h * dx / dist],
            [mid[0] + h * dy / dist, mid[1] - h * dx / dist],
        ];
        let mut found = [false; 2];
        for open in [true, false] {
            let q = four_bar_closed_form(&p, t2, open).unwrap();
            let tip = [p.d + p.c * q[2].cos(), p.c * q[2].sin()];
            for (ti, t) in tips.iter().enumerate() {
                if (t[0] - tip[0]).hypot(t[1] - tip[1]) < 1e-12 {
                    found[ti] = true;
                }
            }
            // the coupler angle points from the crank tip to the rocker tip
            let t3 = q[0] + q[1];
            assert!(
                (pa[0] + p.b * t3.cos() - tip[0]).abs() < 1e-12
                    && (pa[1] + p.b * t3.sin() - tip[1]).abs() < 1e-12
            );
        }
        assert_eq!(found, [true, true], "both intersection points are branches at t2 = {t2}");
    }
    // the two branches really differ
    let o = four_bar_closed_form(&p, 0.7, true).unwrap();
    let c = four_bar_closed_form(&p, 0.7, false).unwrap();
    assert!(wrap(o[2] - c[2]).abs() > 0.5);
}

/// Finite-difference check that K is the exact Jacobian of phi.
fn check_k_exact(model: &Model, q: &[f64]) {
    let n = model.nv();
    let mut ld = LoopData::new(model);
    constraint_residual(model, &mut ld, q).unwrap();
    let k = ld.k_mat.clone();
    let h = 1e-6;
    for j in 0..n {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[j] += h;
        qm[j] -= h;
        constraint_residual(model, &mut ld, &qp).unwrap();
        let rp = ld.residual.clone();
        constraint_residual(model, &mut ld, &qm).unwrap();
        let rm = ld.residual.clone();
        for i in 0..k.nrows() {
            let fd = (rp[i] - rm[i]) / (2.0 * h);
            assert!((fd - k[(i, j)]).abs() < 1e-7, "K[{i},{j}] = {} vs fd {fd}", k[(i, j)]);
        }
    }
}

fn prismatic_weld_model() -> Model {
    // a 4-link chain whose tip slides along a tilted prismatic loop joint on a link of a second
    // branch, plus a weld closing a third branch: exercises every loop-joint type off the
    // manifold (the residuals are not zero at the test configurations)
    let mut b = ModelBuilder::new();
    let bar = planar_multibody::loops::mechanisms::bar;
    b.add_body("a1", "world", JointSpec::revolute("j1"), bar(1.0, 1.0)).unwrap();
    b.add_body("a2", "a1", JointSpec::revolute("j2").at(1.0, 0.0), bar(1.0, 1.0)).unwrap();
    b.add_body("a3", "a2", JointSpec::prismatic("j3", [0.6, 0.8]).at(1.0, 0.0), bar(0.5, 0.5)).unwrap();
    b.add_body("b1", "world", JointSpec::revolute("k1").at(2.0, 0.3), bar(1.0, 1.5)).unwrap();
    b.add_body("b2", "b1", JointSpec::revolute("k2").at(1.5, 0.0), bar(1.0, 1.0)).unwrap();
    b.add_body("c1", "a1", JointSpec::revolute("m1").at(0.5, 0.0), bar(1.0, 0.7)).unwrap();
    b.add_loop_joint(
        "slide",
        LoopJointType::Prismatic { axis: [0.3, -1.0] },
        "b2",
        Transform::new(0.4, [0.7, 0.1]),
        "a3",
        Transform::new(-0.2, [0.5, 0.0]),
    )
    .unwrap();
    b.add_loop_joint(
        "weld",
        LoopJointType::Weld,
        "c1",
        Transform::new(0.3, [0.7, 0.0]),
        "b1",
        Transform::new(1.1, [0.2, 0.05]),
    )
    .unwrap();
    b.add_coupling("m1", "j2", -0.5, 0.2).unwrap();
    b.build().unwrap()
}

#[test]
fn k_is_the_exact_jacobian_of_the_residual() {
    let model = prismatic_weld_model();
    assert_eq!(model.constraint_rows(), 2 + 3 + 1);
    check_k_exact(&model, &[0.3, -0.7, 0.2, 1.1, -0.4, 0.25]);
    check_k_exact(&model, &[-1.3, 0.9, -0.3, 2.1, 0.8, -0.6]);
    let fb = four_bar(&FourBar::default()).unwrap();
    check_k_exact(&fb, &[0.4, 1.0, 2.0]);
    let sc = slider_crank(0.3, 1.0, 0.1).unwrap();
    check_k_exact(&sc, &[0.4, -0.5, 1.2]);
}

#[test]
fn k_bias_is_minus_kdot_qd() {
    // d/dt (K qd) along q(t) = q + t qd with constant qd equals Kdot qd = -k
    let model = prismatic_weld_model();
    let q = [0.3, -0.7, 0.2, 1.1, -0.4, 0.25];
    let qd = [0.9, -0.4, 0.7, -1.2, 0.5, 0.8];
    let mut ld = LoopData::new(&model);
    evaluate_constraints(&model, &mut ld, &q, &qd).unwrap();
    let k = ld.k_vec.clone();
    let h = 1e-5;
    let kqd = |ld: &mut LoopData, t: f64| {
        let qt: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + t * b).collect();
        constraint_residual(&model, ld, &qt).unwrap();
        &ld.k_mat * nalgebra::DVector::from_column_slice(&qd)
    };
    let kp = kqd(&mut ld, h);
    let km = kqd(&mut ld, -h);
    for i in 0..k.len() {
        let fd = (kp[i] - km[i]) / (2.0 * h);
        assert!((fd + k[i]).abs() < 1e-6, "row {i}: k = {} but -d(K qd)/dt = {}", k[i], -fd);
    }
}

#[test]
fn k_g_vanishes_and_g_satisfies_k() {
    for (model, ind) in [
        (four_bar(&FourBar::default()).unwrap(), Independent::Auto),
        (four_bar_ladder(4, &FourBar::default()).unwrap(), Independent::Auto),
        (slider_crank(0.3, 1.0, 0.1).unwrap(), Independent::Joints(vec![0])),
    ] {
        let n = model.nv();
        let mut ld = LoopData::with_independent(&model, ind).unwrap();
        // a guess near the closed branch
        let mut q = match n {
            3 if model.loop_joints()[0].name == "loop" => {
                four_bar_closed_form(&FourBar::default(), 0.5, true).unwrap().to_vec()
            }
            3 => vec![0.5, -0.6, 1.0],
            _ => four_bar_ladder_configuration(n / 3, &FourBar::default(), 0.5, true).unwrap(),
        };
        for (i, x) in q.iter_mut().enumerate().skip(1) {
            *x += 0.05 * (i as f64).sin();
        }
        assemble(&model, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
        let mut qd: Vec<f64> = (0..n).map(|i| 1.0 - 0.3 * i as f64).collect();
        assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
        let (g_mat, g_vec) = projection(&model, &mut ld, &q, &qd).unwrap();
        let (g_mat, g_vec) = (g_mat.clone(), g_vec.clone());
        assert_eq!(g_mat.ncols(), n - model.constraint_rows());
        let kg = &ld.k_mat * &g_mat;
        assert!(kg.amax() < 1e-12, "K G = {kg}");
        let kg_vec = &ld.k_mat * &g_vec;
        for i in 0..ld.rows {
            assert!((kg_vec[i] - ld.k_vec[i]).abs() < 1e-11);
        }
        // velocities are consistent
        let kqd = &ld.k_mat * nalgebra::DVector::from_column_slice(&qd);
        assert!(kqd.amax() < 1e-12);
        // G has the identity on the independent rows
        for (c, &y) in ld.y_idx.iter().enumerate() {
            for (c2, _) in ld.y_idx.iter().enumerate() {
                assert_eq!(g_mat[(y, c2)], if c == c2 { 1.0 } else { 0.0 });
            }
        }
    }
}

#[test]
fn a_tree_without_loops_is_its_own_projection() {
    let model = models::triple_pendulum();
    let mut ld = LoopData::new(&model);
    let q = [0.3, -0.4, 0.9];
    let qd = [0.5, 0.1, -0.7];
    let tau = [0.2, -0.1, 0.05];
    let a = planar_multibody::loops::forward_dynamics(&model, &mut ld, &q, &qd, &tau, &[]).unwrap().clone();
    assert_eq!(ld.dof(), 3);
    let mut data = Data::new(&model);
    let b = aba(&model, &mut data, &q, &qd, &tau, ExternalForces::None).unwrap();
    assert!((a - b).amax() < 1e-12);
    let c = planar_multibody::loops::forward_dynamics_kkt(&model, &mut ld, &q, &qd, &tau, &[]).unwrap();
    assert!((c - b).amax() < 1e-12);
}

#[test]
fn automatic_partition_is_stable_on_a_ladder() {
    // repeated projections at one state choose the independent coordinates once
    let p = FourBar::default();
    for n in [1usize, 4, 16] {
        let model = four_bar_ladder(n, &p).unwrap();
        let mut ld = LoopData::new(&model);
        let mut q = four_bar_ladder_configuration(n, &p, 0.7, true).unwrap();
        assemble(&model, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
        let qd = vec![0.1; 3 * n];
        for _ in 0..5 {
            projection(&model, &mut ld, &q, &qd).unwrap();
        }
        assert_eq!(ld.partitions, 1, "ladder of {n}: {} partitions", ld.partitions);
        assert_eq!(ld.dof(), n);
    }
}

#[test]
fn minimal_change_projection_moves_orthogonally_to_the_manifold() {
    use planar_multibody::loops::{project_positions, project_velocities};
    let p = FourBar::default();
    let model = four_bar(&p).unwrap();
    let exact = four_bar_closed_form(&p, 0.9, true).unwrap();
    let q0 = [exact[0] + 2e-4, exact[1] - 3e-4, exact[2] + 1e-4];
    let mut q = q0;
    let mut ld = LoopData::new(&model);
    project_positions(&model, &mut ld, &mut q, &AssemblyOptions::default()).unwrap();
    assert!(constraint_residual(&model, &mut ld, &q).unwrap() < 1e-12);
    // the change is normal to the manifold: orthogonal to its tangent G (to second order)
    let (g_mat, _) = projection(&model, &mut ld, &q, &[0.0; 3]).unwrap();
    let dq = nalgebra::DVector::from_iterator(3, (0..3).map(|i| q[i] - q0[i]));
    let tangential = (g_mat.transpose() * &dq).norm() / g_mat.norm();
    assert!(tangential < 1e-7 * dq.norm().max(1e-12) + 1e-9, "{tangential} vs {}", dq.norm());
    // velocities: the orthogonal projection leaves K qd = 0 and changes qd only along K^T
    let mut qd = [1.0, -0.5, 0.3];
    let qd0 = qd;
    project_velocities(&model, &mut ld, &q, &mut qd).unwrap();
    let kqd = &ld.k_mat * nalgebra::DVector::from_column_slice(&qd);
    assert!(kqd.amax() < 1e-13);
    let (g_mat, _) = projection(&model, &mut ld, &q, &qd).unwrap();
    let dqd = nalgebra::DVector::from_iterator(3, (0..3).map(|i| qd[i] - qd0[i]));
    assert!((g_mat.transpose() * dqd).amax() < 1e-13);
}
