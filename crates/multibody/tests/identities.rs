//! Identities of the dynamics algorithms on random trees of up to 30 bodies with mixed joints.

mod common;
use common::{Rng, random_tree};
use nalgebra::{DMatrix, DVector};
use planar_multibody::*;
use proptest::prelude::*;

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// RNEA(q, qd, ABA(q, qd, tau)) == tau, and ABA == CRBA + LTDL solve.
    #[test]
    fn rnea_inverts_aba(seed in any::<u64>(), n in 1usize..=30) {
        let model = random_tree(seed, n);
        let nv = model.nv();
        let mut rng = Rng(seed ^ 0xABCD);
        let q = rng.vec(nv, -3.0, 3.0);
        let qd = rng.vec(nv, -2.0, 2.0);
        let tau = rng.vec(nv, -5.0, 5.0);
        let fext: Vec<Force> = (0..nv).map(|_| Force::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0))).collect();
        for ext in [ExternalForces::None, ExternalForces::World(&fext), ExternalForces::Body(&fext)] {
            let mut data = Data::new(&model);
            let qdd = aba(&model, &mut data, &q, &qd, &tau, ext).unwrap().clone();
            let tau2 = rnea(&model, &mut data, &q, &qd, qdd.as_slice(), ext).unwrap().clone();
            let scale = 1.0 + max_abs(&tau);
            let err: Vec<f64> = (0..nv).map(|k| tau2[k] - tau[k]).collect();
            prop_assert!(max_abs(&err) < 1e-9 * scale, "rnea(aba) error {}", max_abs(&err));
            let qdd2 = forward_dynamics_crba(&model, &mut data, &q, &qd, &tau, ext).unwrap().clone();
            let diff: Vec<f64> = (0..nv).map(|k| qdd2[k] - qdd[k]).collect();
            prop_assert!(max_abs(&diff) < 1e-8 * (1.0 + max_abs(qdd.as_slice())), "aba vs crba {}", max_abs(&diff));
        }
    }

    /// H is symmetric positive definite and its columns are RNEA(q, 0, e_j) - RNEA(q, 0, 0).
    #[test]
    fn crba_matches_rnea_columns(seed in any::<u64>(), n in 1usize..=30) {
        let model = random_tree(seed, n);
        let nv = model.nv();
        let mut rng = Rng(seed ^ 0x1234);
        let q = rng.vec(nv, -3.0, 3.0);
        let zero = vec![0.0; nv];
        let mut data = Data::new(&model);
        let h = crba(&model, &mut data, &q).unwrap().clone();
        prop_assert!((&h - h.transpose()).amax() < 1e-12);
        let eig = h.clone().symmetric_eigen();
        prop_assert!(eig.eigenvalues.min() > 0.0);
        let g = gravity_torques(&model, &mut data, &q).unwrap().clone();
        for j in 0..nv {
            let mut e = zero.clone();
            e[j] = 1.0;
            let col = rnea(&model, &mut data, &q, &zero, &e, ExternalForces::None).unwrap().clone() - &g;
            prop_assert!((col - h.column(j)).amax() < 1e-10);
        }
        // selected rows without the rest
        let rows = [0usize, nv / 2, nv - 1];
        let mut out = DMatrix::zeros(3, nv);
        crba_rows(&model, &mut data, &q, &rows, &mut out).unwrap();
        for (k, &r) in rows.iter().enumerate() {
            prop_assert!((out.row(k) - h.row(r)).amax() < 1e-11);
        }
    }

    /// The paper's appendix: (H qd)_i = s_i^T h_nu(i), the momentum of the subtree rooted at
    /// body i along joint i's axis; checked in world coordinates.
    #[test]
    fn appendix_momentum_identity(seed in any::<u64>(), n in 1usize..=30) {
        let model = random_tree(seed, n);
        let nv = model.nv();
        let mut rng = Rng(seed ^ 0x5678);
        let q = rng.vec(nv, -3.0, 3.0);
        let qd = rng.vec(nv, -2.0, 2.0);
        let mut data = Data::new(&model);
        let h = crba(&model, &mut data, &q).unwrap().clone();
        let p = &h * DVector::from_column_slice(&qd);
        forward_kinematics_vel(&model, &mut data, &q, &qd).unwrap();
        for i in 1..model.nb() {
            let mut h_sub = Force::ZERO;
            for k in i..model.nb() {
                if model.is_ancestor(i, k) {
                    let hk = model.inertias()[k].mul_motion(&data.v()[k]);
                    h_sub += data.x_world()[k].inv_apply_force(&hk);
                }
            }
            let s_w = data.x_world()[i].inv_apply_motion(&model.joint_types()[i].s());
            let pi = s_w.dot(&h_sub) + model.armature()[i] * qd[i - 1];
            prop_assert!((pi - p[i - 1]).abs() < 1e-10 * (1.0 + p[i - 1].abs()), "{} vs {}", pi, p[i - 1]);
        }
    }
}

/// `model` with a prismatic-x joint added at the root (the paper's joint 0, eq. 7) carrying
/// the whole tree on a massless slider.
fn with_prismatic_x_root(inner: &Model) -> Model {
    let mut b = ModelBuilder::new();
    b.add_body("slider", "world", JointSpec::prismatic("x", [1.0, 0.0]), Inertia::ZERO).unwrap();
    for i in 1..inner.nb() {
        let parent = if inner.parents()[i] == 0 {
            "slider".to_string()
        } else {
            inner.body_names()[inner.parents()[i]].clone()
        };
        let mut spec = match inner.joint_types()[i] {
            JointType::Revolute => JointSpec::revolute(&inner.joint_names()[i]),
            JointType::RevoluteCw => JointSpec::revolute_cw(&inner.joint_names()[i]),
            JointType::Prismatic { axis } => JointSpec::prismatic(&inner.joint_names()[i], axis),
        };
        // x_tree is joint_x_parent, which is what a JointSpec's origin holds
        spec.origin = inner.x_tree()[i];
        spec.armature = inner.armature()[i];
        b.add_body(&inner.body_names()[i], &parent, spec, inner.inertias()[i]).unwrap();
    }
    b.build().unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// With a prismatic-x joint at the root, (H qd)_0 = m d(c_x)/dt (the paper's eq. 8), with
    /// d(c_x)/dt from a central difference of the centre of mass along qd (independent of the
    /// momentum code), at any slider position and speed.
    #[test]
    fn prismatic_root_row_is_linear_momentum(seed in any::<u64>(), n in 1usize..=30) {
        let model = with_prismatic_x_root(&random_tree(seed, n));
        let nv = model.nv();
        let mut rng = Rng(seed ^ 0x9ABC);
        let q = rng.vec(nv, -2.0, 2.0);
        let qd = rng.vec(nv, -1.0, 1.0);
        let mut data = Data::new(&model);
        let h = crba(&model, &mut data, &q).unwrap().clone();
        let p0 = (h.row(0) * DVector::from_column_slice(&qd))[0];
        let eps = 1e-6;
        let shifted = |k: f64| -> Vec<f64> { q.iter().zip(&qd).map(|(a, b)| a + k * eps * b).collect() };
        let cp = center_of_mass(&model, &mut data, &shifted(1.0)).unwrap()[0];
        let cm = center_of_mass(&model, &mut data, &shifted(-1.0)).unwrap()[0];
        let m = model.total_mass();
        let fd = m * (cp - cm) / (2.0 * eps);
        prop_assert!((p0 - fd).abs() < 1e-7 * (1.0 + p0.abs()), "{} vs {}", p0, fd);
        // and to rounding against the momentum's linear part
        let hm = momentum(&model, &mut data, &q, &qd).unwrap();
        prop_assert!((p0 - hm.fx).abs() < 1e-11 * (1.0 + p0.abs()), "{} vs {}", p0, hm.fx);
    }
}

/// Centre-of-mass velocity equals the finite difference of the centre of mass, and the frame
/// Jacobian times qd equals the frame velocity and the finite difference of its position.
#[test]
fn com_and_frame_kinematics_match_finite_differences() {
    for seed in 0..10u64 {
        let tree = random_tree(seed, 12);
        let body = tree.nb() - 1;
        let mut b = ModelBuilder::from_model(&tree);
        b.add_frame("probe", &tree.body_names()[body], Transform::new(0.3, [0.2, -0.1])).unwrap();
        let model = b.build().unwrap();
        let f = model.frame_id("probe").unwrap();
        let nv = model.nv();
        let mut rng = Rng(seed + 99);
        let q = rng.vec(nv, -2.0, 2.0);
        let qd = rng.vec(nv, -1.0, 1.0);
        let eps = 1e-6;
        let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + eps * b).collect();
        let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - eps * b).collect();
        let mut data = Data::new(&model);
        let cp = center_of_mass(&model, &mut data, &qp).unwrap();
        let cm = center_of_mass(&model, &mut data, &qm).unwrap();
        forward_kinematics(&model, &mut data, &qp).unwrap();
        let (pp, ap) = frame_pose(&model, &data, f);
        forward_kinematics(&model, &mut data, &qm).unwrap();
        let (pm, am) = frame_pose(&model, &data, f);
        let (_, vc) = center_of_mass_velocity(&model, &mut data, &q, &qd).unwrap();
        for k in 0..2 {
            assert!((vc[k] - (cp[k] - cm[k]) / (2.0 * eps)).abs() < 1e-6);
        }
        forward_kinematics_vel(&model, &mut data, &q, &qd).unwrap();
        let (vf, wf) = frame_velocity(&model, &data, f);
        let jac = frame_jacobian(&model, &mut data, f).clone();
        let jv = &jac * DVector::from_column_slice(&qd);
        assert!((jv[0] - wf).abs() < 1e-12 && (jv[1] - vf[0]).abs() < 1e-12 && (jv[2] - vf[1]).abs() < 1e-12);
        assert!((wf - (am - ap).sin().asin() / (-2.0 * eps)).abs() < 1e-6);
        for k in 0..2 {
            assert!((vf[k] - (pp[k] - pm[k]) / (2.0 * eps)).abs() < 1e-6);
        }
    }
}

/// Momentum against an independent sum over the bodies: with `c_i` the world centre of mass
/// of body i and `th_i` its world angle, both differentiated by central differences along qd,
/// the linear momentum is `sum m_i c_i'`, the angular momentum about any point P is
/// `sum (i_com_i th_i' + m_i (c_i - P) x c_i')`; the kinetic energy is `qd^T H qd / 2`.
#[test]
fn momentum_and_energy_against_independent_sums() {
    for seed in 0..10u64 {
        let model = random_tree(seed, 15);
        let nv = model.nv();
        let mut rng = Rng(seed + 7);
        let q = rng.vec(nv, -2.0, 2.0);
        let qd = rng.vec(nv, -1.0, 1.0);
        let mut data = Data::new(&model);
        let eps = 1e-6;
        // per body: world centre of mass and angle at q + k eps qd
        let mut at = |k: f64| -> Vec<([f64; 2], f64)> {
            let qk: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + k * eps * b).collect();
            forward_kinematics(&model, &mut data, &qk).unwrap();
            (1..model.nb())
                .map(|i| (body_point_world(&data, i, model.inertias()[i].com()), data.x_world()[i].angle()))
                .collect()
        };
        let (plus, zero, minus) = (at(1.0), at(0.0), at(-1.0));
        let mut data = Data::new(&model);
        let h = momentum(&model, &mut data, &q, &qd).unwrap();
        for p in [[0.0, 0.0], [0.3, -0.7], [-2.0, 1.5]] {
            let (mut lin, mut ang) = ([0.0f64; 2], 0.0);
            for (k, i) in (1..model.nb()).enumerate() {
                let inertia = &model.inertias()[i];
                let cd = [
                    (plus[k].0[0] - minus[k].0[0]) / (2.0 * eps),
                    (plus[k].0[1] - minus[k].0[1]) / (2.0 * eps),
                ];
                let thd = (plus[k].1 - minus[k].1).sin().asin() / (2.0 * eps);
                let c = zero[k].0;
                lin[0] += inertia.m * cd[0];
                lin[1] += inertia.m * cd[1];
                ang += inertia.i_com() * thd + inertia.m * ((c[0] - p[0]) * cd[1] - (c[1] - p[1]) * cd[0]);
            }
            assert!((h.fx - lin[0]).abs() < 1e-7 && (h.fy - lin[1]).abs() < 1e-7, "seed {seed}");
            let l = angular_momentum_about(&h, p);
            assert!((l - ang).abs() < 1e-7 * (1.0 + ang.abs()), "seed {seed}, P {p:?}: {l} vs {ang}");
            if p == [0.0, 0.0] {
                assert!((h.n - ang).abs() < 1e-7 * (1.0 + ang.abs()));
            }
        }
        let (_, vc) = center_of_mass_velocity(&model, &mut data, &q, &qd).unwrap();
        let m = model.total_mass();
        assert!((m * vc[0] - h.fx).abs() < 1e-12 && (m * vc[1] - h.fy).abs() < 1e-12);
        let hmat = crba(&model, &mut data, &q).unwrap().clone();
        let v = DVector::from_column_slice(&qd);
        let t = kinetic_energy(&model, &mut data, &q, &qd).unwrap();
        assert!((t - 0.5 * v.dot(&(&hmat * &v))).abs() < 1e-11 * (1.0 + t));
        // the whole system's inertia in world coordinates: its mass and first moment give the
        // centre of mass
        let sys = system_inertia_world(&model, &mut data, &q).unwrap();
        let c = center_of_mass(&model, &mut data, &q).unwrap();
        assert!(
            (sys.m - m).abs() < 1e-12
                && (sys.com()[0] - c[0]).abs() < 1e-12
                && (sys.com()[1] - c[1]).abs() < 1e-12
        );
    }
}

/// Body accelerations from `forward_kinematics_acc` are the time derivatives of the body
/// velocities (in body coordinates, `a_i = d v_i / dt`, since `v x v = 0`), by central
/// differences along the trajectory `q + t qd + t^2 qdd / 2`.
#[test]
fn accelerations_are_derivatives_of_velocities() {
    for seed in 0..10u64 {
        let model = random_tree(seed, 14);
        let nv = model.nv();
        let mut rng = Rng(seed + 31);
        let (q, qd, qdd) = (rng.vec(nv, -2.0, 2.0), rng.vec(nv, -1.0, 1.0), rng.vec(nv, -2.0, 2.0));
        let eps = 1e-5;
        let mut data = Data::new(&model);
        let mut vel = |t: f64| -> Vec<Motion> {
            let qt: Vec<f64> = (0..nv).map(|k| q[k] + t * qd[k] + 0.5 * t * t * qdd[k]).collect();
            let qdt: Vec<f64> = (0..nv).map(|k| qd[k] + t * qdd[k]).collect();
            forward_kinematics_vel(&model, &mut data, &qt, &qdt).unwrap();
            data.v().to_vec()
        };
        let (vp, vm) = (vel(eps), vel(-eps));
        let mut data = Data::new(&model);
        forward_kinematics_acc(&model, &mut data, &q, &qd, &qdd).unwrap();
        for i in 1..model.nb() {
            let fd = (vp[i] - vm[i]) * (1.0 / (2.0 * eps));
            let err = (data.a()[i] - fd).to_vector().amax();
            assert!(err < 1e-7 * (1.0 + fd.to_vector().amax()), "seed {seed} body {i}: {err:e}");
        }
    }
}

/// A world-coordinate external force and the same force mapped to body coordinates
/// (`f_body = i_X_0^* f_world`) give the same inverse and forward dynamics.
#[test]
fn external_forces_world_equals_body() {
    for seed in 0..20u64 {
        let model = random_tree(seed, 3 + seed as usize);
        let nv = model.nv();
        let mut rng = Rng(seed + 3);
        let (q, qd, qdd) = (rng.vec(nv, -2.0, 2.0), rng.vec(nv, -1.0, 1.0), rng.vec(nv, -2.0, 2.0));
        let world: Vec<Force> = (0..nv)
            .map(|_| Force::new(rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)))
            .collect();
        let mut data = Data::new(&model);
        forward_kinematics(&model, &mut data, &q).unwrap();
        let body: Vec<Force> = (0..nv).map(|k| data.x_world()[k + 1].apply_force(&world[k])).collect();
        let tw = rnea(&model, &mut data, &q, &qd, &qdd, ExternalForces::World(&world)).unwrap().clone();
        let tb = rnea(&model, &mut data, &q, &qd, &qdd, ExternalForces::Body(&body)).unwrap().clone();
        let t0 = rnea(&model, &mut data, &q, &qd, &qdd, ExternalForces::None).unwrap().clone();
        assert!((&tw - &tb).amax() < 1e-12 * (1.0 + tw.amax()), "seed {seed}");
        assert!((&tw - &t0).amax() > 1e-3, "the forces matter");
        let aw =
            aba(&model, &mut data, &q, &qd, t0.as_slice(), ExternalForces::World(&world)).unwrap().clone();
        let ab = aba(&model, &mut data, &q, &qd, t0.as_slice(), ExternalForces::Body(&body)).unwrap().clone();
        assert!((&aw - &ab).amax() < 1e-10 * (1.0 + aw.amax()), "seed {seed}");
    }
}

/// The LTDL solve equals a dense Cholesky solve of the same H, on chains (the dense path) and
/// on the biped (the tree path), and ABA agrees.
#[test]
fn ltdl_matches_dense_cholesky() {
    let mut all: Vec<Model> = [1, 2, 3, 7, 24, 48].iter().map(|&n| models::revolute_chain(n)).collect();
    all.push(models::sagittal_biped());
    all.push(models::triple_pendulum());
    for model in all {
        let nv = model.nv();
        let mut rng = Rng(nv as u64);
        let q = rng.vec(nv, -3.0, 3.0);
        let qd = rng.vec(nv, -1.0, 1.0);
        let tau = rng.vec(nv, -4.0, 4.0);
        let mut data = Data::new(&model);
        let qdd =
            forward_dynamics_crba(&model, &mut data, &q, &qd, &tau, ExternalForces::None).unwrap().clone();
        let h = data.h().clone();
        let rhs = DVector::from_column_slice(&tau) - data.c();
        let dense = h.cholesky().unwrap().solve(&rhs);
        assert!((&qdd - &dense).amax() < 1e-9 * (1.0 + dense.amax()), "n = {nv}");
        let qdd_aba = aba(&model, &mut data, &q, &qd, &tau, ExternalForces::None).unwrap().clone();
        assert!((&qdd - &qdd_aba).amax() < 1e-8 * (1.0 + dense.amax()), "n = {nv}");
    }
}

/// The `_at_poses` variants give what the full algorithms give once the poses of the same `q`
/// are in `data`, and the inverse dynamics of the poses there (not of a `q` never passed).
#[test]
fn at_poses_variants_match_the_full_algorithms() {
    for seed in 0..20u64 {
        let model = random_tree(seed, 2 + (seed as usize % 9));
        let nv = model.nv();
        let mut rng = Rng(seed + 100);
        let (q, qd, qdd) = (rng.vec(nv, -2.0, 2.0), rng.vec(nv, -1.0, 1.0), rng.vec(nv, -3.0, 3.0));
        let mut data = Data::new(&model);
        let tau = rnea(&model, &mut data, &q, &qd, &qdd, ExternalForces::None).unwrap().clone();
        let mut rows = DMatrix::zeros(2.min(nv), nv);
        let pick: Vec<usize> = (0..2.min(nv)).map(|k| (k * 7 + seed as usize) % nv).collect();
        let f_rows: Vec<_> = {
            let c = crba_rows(&model, &mut data, &q, &pick, &mut rows).unwrap();
            (1..model.nb()).map(|i| c.force_world(i)).collect()
        };
        let mut other = Data::new(&model);
        let poses = forward_kinematics_vel(&model, &mut other, &q, &qd).unwrap();
        let mut rows2 = DMatrix::zeros(pick.len(), nv);
        crba_rows_at_poses(&model, &mut other, poses, &pick, &mut rows2).unwrap();
        assert_eq!(rows, rows2, "seed {seed}");
        // the composites alone, at the same poses: those the rows were made of
        let c = composites_at_poses(&model, &mut other, poses).unwrap();
        assert!((1..model.nb()).all(|i| c.force_world(i) == f_rows[i - 1]), "seed {seed}");
        let tau2 = rnea_at_poses(&model, &mut other, poses, &qd, &qdd, ExternalForces::None).unwrap();
        assert!(max_abs((&tau - tau2).as_slice()) < 1e-12, "seed {seed}");
        // poses of another configuration: the old token is stale, the new one gives that
        // configuration's answer
        let q_other = rng.vec(nv, -2.0, 2.0);
        let new = forward_kinematics(&model, &mut other, &q_other).unwrap();
        let stale = rnea_at_poses(&model, &mut other, poses, &qd, &qdd, ExternalForces::None);
        assert!(matches!(stale, Err(Error::StalePoses { what: "rnea_at_poses" })), "seed {seed}");
        assert!(matches!(
            crba_rows_at_poses(&model, &mut other, poses, &pick, &mut rows2),
            Err(Error::StalePoses { .. })
        ));
        assert!(matches!(composites_at_poses(&model, &mut other, poses), Err(Error::StalePoses { .. })));
        let tau3 = rnea_at_poses(&model, &mut other, new, &qd, &qdd, ExternalForces::None).unwrap().clone();
        let tau_other = rnea(&model, &mut data, &q_other, &qd, &qdd, ExternalForces::None).unwrap();
        assert!(max_abs((&tau3 - tau_other).as_slice()) < 1e-12);
        // every computation of the poses stales the token: here an RNEA at some q
        rnea(&model, &mut other, &q_other, &qd, &qdd, ExternalForces::None).unwrap();
        assert!(rnea_at_poses(&model, &mut other, new, &qd, &qdd, ExternalForces::None).is_err());
        // a token of another Data (a clone too) is refused
        let again = forward_kinematics(&model, &mut other, &q_other).unwrap();
        let mut copy = other.clone();
        assert!(rnea_at_poses(&model, &mut copy, again, &qd, &qdd, ExternalForces::None).is_err());
        assert!(rnea_at_poses(&model, &mut other, again, &qd[1..], &qdd, ExternalForces::None).is_err());
    }
}

/// The tree-sparse LTDL (RBDA 6.5) on random branched trees: `L^T D L` rebuilds H, and L has
/// no fill-in, i.e. `L_ki = 0` unless joint i is an ancestor of joint k (the entries outside
/// the ancestor pattern are never touched, so they keep H's structural zeros).
#[test]
fn ltdl_has_no_fill_in_on_branched_trees() {
    for seed in 0..30u64 {
        let model = random_tree(seed, 4 + seed as usize % 27);
        let nv = model.nv();
        let mut rng = Rng(seed + 11);
        let q = rng.vec(nv, -3.0, 3.0);
        let mut data = Data::new(&model);
        let h = crba(&model, &mut data, &q).unwrap().clone();
        let mut f = h.clone();
        ltdl_factor(&model, &mut f).unwrap();
        let mut l = DMatrix::<f64>::identity(nv, nv);
        let mut d = DMatrix::<f64>::zeros(nv, nv);
        let mut zeros_kept = 0;
        for k in 0..nv {
            d[(k, k)] = f[(k, k)];
            for i in 0..k {
                if model.is_ancestor(i + 1, k + 1) {
                    l[(k, i)] = f[(i, k)];
                } else {
                    assert_eq!(f[(i, k)], 0.0, "seed {seed}: fill-in at L({k}, {i})");
                    zeros_kept += 1;
                }
            }
        }
        let rebuilt = l.transpose() * &d * &l;
        assert!((&rebuilt - &h).amax() < 1e-12 * (1.0 + h.amax()), "seed {seed}");
        if model.parents().iter().skip(1).enumerate().any(|(k, &p)| p != k) {
            assert!(zeros_kept > 0, "seed {seed}: a branched tree has structural zeros");
        }
    }
}

/// The composite inertias stay in `Data`: after `crba`, `i_c_world[i]` is the sum over body
/// i's subtree of the body inertias in world coordinates; after `crba_rows`, `i_c[i]` is the
/// same composite in body i's coordinates. Bad row requests are errors.
#[test]
fn composite_inertias_are_kept_in_data() {
    for seed in 0..15u64 {
        let model = random_tree(seed, 2 + seed as usize);
        let nv = model.nv();
        let mut rng = Rng(seed + 21);
        let q = rng.vec(nv, -3.0, 3.0);
        let mut data = Data::new(&model);
        crba(&model, &mut data, &q).unwrap();
        let world = data.i_c_world().to_vec();
        let mut rows = DMatrix::zeros(1, nv);
        let composites = crba_rows(&model, &mut data, &q, &[0], &mut rows).unwrap();
        let x_world = composites.data().x_world();
        for i in 1..model.nb() {
            let mut sum = Inertia::ZERO;
            for k in i..model.nb() {
                if model.is_ancestor(i, k) {
                    sum += model.inertias()[k].transform_to_parent(&x_world[k]);
                }
            }
            let body = composites.composite_world(i);
            for got in [world[i], body] {
                assert!((got.to_matrix() - sum.to_matrix()).amax() < 1e-12, "seed {seed} body {i}");
            }
        }
        let mut wrong = DMatrix::zeros(2, nv);
        assert!(matches!(
            crba_rows(&model, &mut data, &q, &[0], &mut wrong),
            Err(Error::SizeMismatch { .. })
        ));
        assert!(matches!(
            crba_rows(&model, &mut data, &q, &[nv], &mut rows),
            Err(Error::IndexOutOfRange { what: "crba_rows row", index, len }) if index == nv && len == nv
        ));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// The analytic derivatives of the RNEA and the ABA on random trees (any numbering, mixed
    /// joints, world and body external forces) against central differences (step 1e-6), to 1e-6
    /// of each matrix's scale; and d qdd / d tau H = I.
    #[test]
    fn derivatives_match_central_differences(seed in any::<u64>(), n in 1usize..=12) {
        let model = random_tree(seed, n);
        let nv = model.nv();
        let mut rng = Rng(seed ^ 0xD1FF);
        let (q, qd, u) = (rng.vec(nv, -3.0, 3.0), rng.vec(nv, -2.0, 2.0), rng.vec(nv, -5.0, 5.0));
        let fext: Vec<Force> = (0..nv).map(|_| Force::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0))).collect();
        let (mut data, mut fd) = (Data::new(&model), Data::new(&model));
        let mut rd = RneaDerivatives::new(&model);
        let mut ad = AbaDerivatives::new(&model);
        let h = 1e-6;
        for ext in [ExternalForces::None, ExternalForces::World(&fext), ExternalForces::Body(&fext)] {
            rnea_derivatives(&model, &mut data, &mut rd, &q, &qd, &u, ext).unwrap();
            aba_derivatives(&model, &mut data, &mut ad, &q, &qd, &u, ext).unwrap();
            // f(which, x): RNEA (u as qdd) or ABA (u as tau) with variable `which` replaced by x
            let mut central = |aba_side: bool, which: usize| {
                let mut out = DMatrix::zeros(nv, nv);
                for j in 0..nv {
                    let mut col = [DVector::zeros(nv), DVector::zeros(nv)];
                    for (k, sign) in [1.0, -1.0].into_iter().enumerate() {
                        let mut args = [q.clone(), qd.clone(), u.clone()];
                        args[which][j] += sign * h;
                        col[k] = if aba_side {
                            aba(&model, &mut fd, &args[0], &args[1], &args[2], ext).unwrap().clone()
                        } else {
                            rnea(&model, &mut fd, &args[0], &args[1], &args[2], ext).unwrap().clone()
                        };
                    }
                    out.set_column(j, &((&col[0] - &col[1]) / (2.0 * h)));
                }
                out
            };
            for (name, got, want) in [
                ("d tau / d q", rd.dtau_dq().clone(), central(false, 0)),
                ("d tau / d qd", rd.dtau_dqd().clone(), central(false, 1)),
                ("d qdd / d q", ad.dqdd_dq().clone_owned(), central(true, 0)),
                ("d qdd / d qd", ad.dqdd_dqd().clone_owned(), central(true, 1)),
                ("d qdd / d tau", ad.dqdd_dtau().clone_owned(), central(true, 2)),
            ] {
                let scale = want.amax().max(1.0);
                let err = (&got - &want).amax();
                prop_assert!(err <= 1e-6 * scale, "n {n}, {name}: {err:.2e} of {scale:.2e}");
            }
            let hm = crba(&model, &mut fd, &q).unwrap().clone();
            let eye = ad.dqdd_dtau() * &hm;
            prop_assert!((eye - DMatrix::identity(nv, nv)).amax() <= 1e-9, "H^-1 H");
        }
    }
}
