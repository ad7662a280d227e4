//! The derivatives of the projected forward dynamics of looped mechanisms against central
//! differences of the dynamics themselves (re-assembling q for every perturbed y, qd from yd
//! through G), with a step study; the identities of the effort derivatives; the closed-form
//! constraint terms against differences of K and k; a property test over the four-bar.

use planar_multibody::loops::mechanisms::{
    FourBar, bar, five_bar, four_bar, four_bar_closed_form, slider_crank, wrap,
};
use planar_multibody::loops::{
    AssemblyOptions, Independent, LoopData, LoopDerivatives, assemble, assemble_velocities,
    evaluate_constraints, forward_dynamics, forward_dynamics_derivatives, projection,
};
use planar_multibody::nalgebra::{DMatrix, DVector};
use planar_multibody::*;
use proptest::prelude::*;

/// A mechanism at a consistent state with its efforts.
struct Case {
    name: String,
    model: Model,
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Vec<f64>,
}

fn tight() -> AssemblyOptions {
    AssemblyOptions { tol: 1e-14, max_iterations: 100 }
}

/// Assembles `q0` and the rates `qd0` (independent ones held) with the engine's own partition.
fn case(name: &str, model: Model, q0: Vec<f64>, qd0: &[f64], tau: Vec<f64>) -> Case {
    let mut ld = LoopData::new(&model);
    let mut q = q0;
    assemble(&model, &mut ld, &mut q, &tight()).unwrap();
    let mut qd = qd0.to_vec();
    assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
    Case { name: name.into(), model, q, qd, tau }
}

/// A four-bar variant whose loop is closed by a prismatic loop joint between two moving
/// bodies: the rocker carries a guide along its x axis, and a slider block pinned to the
/// coupler's tip runs on it (two loops' worth of turning normals).
fn guided_four_bar() -> Model {
    let p = FourBar::default();
    let mut b = ModelBuilder::new();
    b.add_body("crank", "world", JointSpec::revolute("crank"), bar(p.a, p.a)).unwrap();
    b.add_body("coupler", "crank", JointSpec::revolute("coupler").at(p.a, 0.0), bar(p.b, p.b)).unwrap();
    b.add_body(
        "block",
        "coupler",
        JointSpec::revolute("pin").at(p.b, 0.0),
        Inertia::new(0.3, [0.05, 0.02], 0.01),
    )
    .unwrap();
    b.add_body("rocker", "world", JointSpec::revolute("rocker").at(p.d, 0.0), bar(p.c, p.c)).unwrap();
    b.add_loop_joint(
        "guide",
        LoopJointType::Prismatic { axis: [1.0, 0.0] },
        "rocker",
        Transform::IDENTITY,
        "block",
        Transform::new(0.0, [0.1, 0.0]),
    )
    .unwrap();
    b.build().unwrap()
}

/// The four-bar as a serial chain (crank, coupler, rocker hanging from the coupler's tip) whose
/// rocker's far end is welded to a post on its own pivot at `(d, 0)`: a weld between two moving
/// bodies.
fn welded_four_bar() -> Model {
    let p = FourBar::default();
    let mut b = ModelBuilder::new();
    b.add_body("crank", "world", JointSpec::revolute("crank"), bar(p.a, p.a)).unwrap();
    b.add_body("coupler", "crank", JointSpec::revolute("coupler").at(p.a, 0.0), bar(p.b, p.b)).unwrap();
    b.add_body("rocker", "coupler", JointSpec::revolute("rocker").at(p.b, 0.0), bar(p.c, p.c)).unwrap();
    let post = Inertia::new(0.6, [0.9, -0.2], 0.05);
    b.add_body("post", "world", JointSpec::revolute("post").at(p.d, 0.0), post).unwrap();
    let far_end = Transform::new(std::f64::consts::PI, [p.c, 0.0]);
    b.add_loop_joint("weld", LoopJointType::Weld, "rocker", far_end, "post", Transform::IDENTITY).unwrap();
    b.build().unwrap()
}

/// A consistent guess of [`guided_four_bar`] (block along the rocker) at crank angle `t2`.
fn guided_guess(t2: f64) -> Vec<f64> {
    let q = four_bar_closed_form(&FourBar::default(), t2, true).unwrap();
    let t3 = q[0] + q[1];
    vec![q[0], q[1], wrap(q[2] - t3), q[2]]
}

/// A consistent guess of [`welded_four_bar`] at crank angle `t2`.
fn welded_guess(t2: f64) -> Vec<f64> {
    let q = four_bar_closed_form(&FourBar::default(), t2, true).unwrap();
    let t3 = q[0] + q[1];
    vec![q[0], q[1], wrap(q[2] + std::f64::consts::PI - t3), q[2]]
}

/// The prismatic and weld variants at a state each.
fn variants() -> Vec<Case> {
    vec![
        case(
            "guided four-bar",
            guided_four_bar(),
            guided_guess(0.9),
            &[1.1, 0.4, -0.3, 0.2],
            vec![0.3, -0.2, 0.1, 0.4],
        ),
        case(
            "welded four-bar",
            welded_four_bar(),
            welded_guess(-0.8),
            &[-0.9, 0.3, 0.2, 0.1],
            vec![0.3, 0.0, 0.2, -0.5],
        ),
    ]
}

/// The assembled states of the three mechanisms the derivatives are tested on.
fn cases() -> Vec<Case> {
    let p = FourBar::default();
    let mut out = Vec::new();
    for (k, &(t2, open)) in [(0.4, true), (1.7, false), (-2.3, true)].iter().enumerate() {
        let q = four_bar_closed_form(&p, t2, open).unwrap().to_vec();
        let qd = [1.3 - k as f64, 0.8, -0.6 + k as f64];
        let tau = vec![0.7 - 0.4 * k as f64, -0.3, 0.5];
        out.push(case(&format!("four-bar at {t2}"), four_bar(&p).unwrap(), q, &qd, tau));
    }
    for (k, &t) in [0.6, 2.4, -1.1].iter().enumerate() {
        let model = slider_crank(0.3, 1.0, 0.1).unwrap();
        let q = vec![t, -t, 1.1];
        let qd = [2.0 - k as f64, -1.0, 0.7];
        out.push(case(&format!("slider-crank at {t}"), model, q, &qd, vec![0.4, 0.1, -0.6 + 0.3 * k as f64]));
    }
    for (k, q) in [vec![1.9, -1.2, 1.2, 1.2], vec![1.6, -0.9, 1.4, 1.0], vec![2.2, -1.5, 0.9, 1.5]]
        .into_iter()
        .enumerate()
    {
        let model = five_bar(0.4, 0.3, 0.4).unwrap();
        let qd = [0.8, 0.5, -1.1 + 0.5 * k as f64, 0.3];
        out.push(case(&format!("five-bar {k}"), model, q, &qd, vec![0.05, -0.02, 0.03 * k as f64, 0.01]));
    }
    out
}

/// The projected forward dynamics as a function of (y, yd, tau) for a fixed choice of y:
/// q re-assembled from the last consistent q with y held, qd from yd through G.
struct Projected<'a> {
    model: &'a Model,
    ld: LoopData,
    y_idx: Vec<usize>,
    q_ref: Vec<f64>,
}

impl<'a> Projected<'a> {
    fn new(model: &'a Model, y_idx: &[usize], q: &[f64]) -> Self {
        let ld = LoopData::with_independent(model, Independent::Joints(y_idx.to_vec())).unwrap();
        Projected { model, ld, y_idx: y_idx.to_vec(), q_ref: q.to_vec() }
    }

    /// `(ydd, lambda, qdd, qd)` at (y, yd, tau).
    fn eval(
        &mut self,
        y: &[f64],
        yd: &[f64],
        tau: &[f64],
    ) -> (DVector<f64>, DVector<f64>, DVector<f64>, DVector<f64>) {
        let n = self.model.nv();
        let mut q = self.q_ref.clone();
        let y_idx = self.y_idx.clone();
        for (a, &j) in y_idx.iter().enumerate() {
            q[j] = y[a];
        }
        assemble(self.model, &mut self.ld, &mut q, &tight()).unwrap();
        let mut qd = vec![0.0; n];
        for (a, &j) in y_idx.iter().enumerate() {
            qd[j] = yd[a];
        }
        assemble_velocities(self.model, &mut self.ld, &q, &mut qd).unwrap();
        forward_dynamics(self.model, &mut self.ld, &q, &qd, tau, &[]).unwrap();
        (self.ld.ydd.clone(), self.ld.lambda.clone(), self.ld.qdd.clone(), DVector::from_vec(qd))
    }
}

/// Central differences of ydd, lambda, qdd and qd with respect to y, yd and tau (which: 0, 1,
/// 2) at step h.
fn central(
    model: &Model,
    y_idx: &[usize],
    c: &Case,
    which: usize,
    h: f64,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut f = Projected::new(model, y_idx, &c.q);
    let y: Vec<f64> = y_idx.iter().map(|&j| c.q[j]).collect();
    let yd: Vec<f64> = y_idx.iter().map(|&j| c.qd[j]).collect();
    let cols = if which == 2 { model.nv() } else { y.len() };
    let (n, m, dof) = (model.nv(), model.constraint_rows(), y.len());
    let (mut dy, mut dl, mut dq, mut dv) = (
        DMatrix::zeros(dof, cols),
        DMatrix::zeros(m, cols),
        DMatrix::zeros(n, cols),
        DMatrix::zeros(n, cols),
    );
    for k in 0..cols {
        let mut args = [y.clone(), yd.clone(), c.tau.clone()];
        args[which][k] += h;
        let plus = f.eval(&args[0], &args[1], &args[2]);
        args[which][k] -= 2.0 * h;
        let minus = f.eval(&args[0], &args[1], &args[2]);
        dy.set_column(k, &((&plus.0 - &minus.0) / (2.0 * h)));
        dl.set_column(k, &((&plus.1 - &minus.1) / (2.0 * h)));
        dq.set_column(k, &((&plus.2 - &minus.2) / (2.0 * h)));
        dv.set_column(k, &((&plus.3 - &minus.3) / (2.0 * h)));
    }
    (dy, dl, dq, dv)
}

/// `|a - b|_max / |b|_max` (with a floor on the scale).
fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1e-8)
}

/// The analytic derivatives at a case, with the independent coordinates they are taken in.
fn analytic(c: &Case) -> (LoopDerivatives, Vec<usize>) {
    let mut ld = LoopData::new(&c.model);
    let mut out = LoopDerivatives::new(&c.model);
    forward_dynamics_derivatives(&c.model, &mut ld, &mut out, &c.q, &c.qd, &c.tau).unwrap();
    (out, ld.y_idx.clone())
}

/// Every derivative against central differences on three states of each mechanism (and the
/// prismatic and weld variants): to 1e-8 of each matrix's largest entry. The steps: 1e-5 for y
/// (the best of the step study below), 1e-3 for yd and tau, in which the dynamics are
/// quadratic and linear, so that central differences have no truncation error and a larger
/// step only lowers the rounding error.
#[test]
fn derivatives_match_central_differences() {
    let mut all = cases();
    all.extend(variants());
    let (mut worst, mut at): (f64, String) = (0.0, String::new());
    for c in &all {
        let (out, y_idx) = analytic(c);
        for which in 0..3 {
            let (dy, dl, dq, dv) = central(&c.model, &y_idx, c, which, [1e-5, 1e-3, 1e-3][which]);
            let (got_y, got_l, got_q) = match which {
                0 => (out.dydd_dy(), out.dlambda_dy(), out.dqdd_dy()),
                1 => (out.dydd_dyd(), out.dlambda_dyd(), out.dqdd_dyd()),
                _ => (out.dydd_dtau(), out.dlambda_dtau(), out.dqdd_dtau()),
            };
            let errs = [rel(got_y, &dy), rel(got_l, &dl), rel(got_q, &dq)];
            for (e, what) in errs.iter().zip(["ydd", "lambda", "qdd"]) {
                assert!(*e < 1e-8, "{}: d {what} / d {which}: {e:.2e}\n{got_y}{dy}\n{got_l}{dl}", c.name);
                if *e > worst {
                    worst = *e;
                    at = format!("{}, d {what} / d {}", c.name, ["y", "yd", "tau"][which]);
                }
            }
            if which == 0 {
                let e = rel(out.dqd_dy(), &dv);
                assert!(e < 1e-8, "{}: d qd / d y: {e:.2e}", c.name);
            }
        }
    }
    eprintln!(
        "worst relative error against central differences (h = 1e-5 for y, 1e-3 for yd and tau): {worst:.2e} ({at})"
    );
}

/// The five-bar with its two motors as the independent coordinates (the user's choice, as a
/// controller would command them): the derivatives are taken in those coordinates and match
/// central differences in them to 1e-8.
#[test]
fn five_bar_in_its_motor_coordinates() {
    let model = five_bar(0.4, 0.3, 0.4).unwrap();
    let motors = Independent::named(&model, &["motor_left", "motor_right"]).unwrap();
    let mut ld = LoopData::with_independent(&model, motors).unwrap();
    let mut q = vec![1.9, -1.2, 1.2, 1.2];
    assemble(&model, &mut ld, &mut q, &tight()).unwrap();
    let mut qd = vec![0.7, 0.0, -0.4, 0.0];
    assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
    let c = Case { name: "five-bar (motors)".into(), model, q, qd, tau: vec![0.05, 0.0, -0.03, 0.0] };
    let mut out = LoopDerivatives::new(&c.model);
    forward_dynamics_derivatives(&c.model, &mut ld, &mut out, &c.q, &c.qd, &c.tau).unwrap();
    assert_eq!(ld.y_idx, vec![0, 2]);
    for (which, got, h) in [(0, out.dydd_dy(), 1e-5), (1, out.dydd_dyd(), 1e-3), (2, out.dydd_dtau(), 1e-3)] {
        let (dy, dl, _, _) = central(&c.model, &ld.y_idx, &c, which, h);
        assert!(rel(got, &dy) < 1e-8, "ydd {which}: {:.2e}", rel(got, &dy));
        let got_l = [out.dlambda_dy(), out.dlambda_dyd(), out.dlambda_dtau()][which];
        assert!(rel(got_l, &dl) < 1e-8, "lambda {which}: {:.2e}", rel(got_l, &dl));
    }
}

/// The error of the central differences against the analytic derivatives over steps 1e-2 ..
/// 1e-9. With respect to y: truncation (h^2) on the large side, rounding (1/h) on the small
/// side, the smallest at 1e-5 or 1e-6 and there below 1e-7 (ydd and lambda). With respect to
/// yd the dynamics are quadratic, so central differences have no truncation error: below 1e-9
/// even at h = 1e-2.
#[test]
fn step_study_has_its_minimum_near_1e_5() {
    let steps = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9];
    for c in cases().iter().step_by(2) {
        let (out, y_idx) = analytic(c);
        for which in 0..2 {
            let (want_y, want_l) = if which == 0 {
                (out.dydd_dy(), out.dlambda_dy())
            } else {
                (out.dydd_dyd(), out.dlambda_dyd())
            };
            assert!(want_y.amax() > 1e-3 && want_l.amax() > 1e-3, "{}: a trivial derivative", c.name);
            let errs: Vec<[f64; 2]> = steps
                .iter()
                .map(|&h| {
                    let (dy, dl, _, _) = central(&c.model, &y_idx, c, which, h);
                    [rel(want_y, &dy), rel(want_l, &dl)]
                })
                .collect();
            let line: Vec<String> =
                steps.iter().zip(&errs).map(|(h, e)| format!("{h:.0e}: {:.1e}/{:.1e}", e[0], e[1])).collect();
            eprintln!("{} d/d{} (ydd/lambda): {}", c.name, ["y", "yd"][which], line.join("  "));
            for k in 0..2 {
                let e: Vec<f64> = errs.iter().map(|e| e[k]).collect();
                let best = (0..e.len()).min_by(|&a, &b| e[a].total_cmp(&e[b])).unwrap();
                if which == 0 {
                    assert!(e[best] < 1e-7, "{}: best error {:.2e}", c.name, e[best]);
                    assert!((3..=4).contains(&best), "{}: best step {:e} ({e:?})", c.name, steps[best]);
                    assert!(e[0] > 100.0 * e[best] && e[7] > 10.0 * e[best], "{}: no U shape {e:?}", c.name);
                } else {
                    assert!(e[0] < 1e-9, "{}: not quadratic in yd {e:?}", c.name);
                }
            }
        }
    }
}

/// `(G^T H G) d ydd / d tau = G^T`, `d qdd / d tau = G d ydd / d tau` is symmetric with
/// `K d qdd / d tau = 0`, and `K^T d lambda / d tau = H d qdd / d tau - I` (the effort enters
/// the tree's equation once), with G and H from the engine's projection and CRBA.
#[test]
fn effort_derivatives_satisfy_the_projected_equations() {
    for c in cases() {
        let (n, model) = (c.model.nv(), &c.model);
        let mut ld = LoopData::new(model);
        let mut out = LoopDerivatives::new(model);
        forward_dynamics_derivatives(model, &mut ld, &mut out, &c.q, &c.qd, &c.tau).unwrap();
        let (g, _) = projection(model, &mut ld, &c.q, &c.qd).unwrap();
        let g = g.clone();
        let k = ld.k_mat.clone();
        let h = crba(model, &mut Data::new(model), &c.q).unwrap().clone();
        let m_y = g.transpose() * &h * &g;
        let e1 = (&m_y * out.dydd_dtau() - g.transpose()).amax();
        assert!(e1 < 1e-10 * (1.0 + g.amax()), "{}: M_y dydd/dtau - G^T {e1:.2e}", c.name);
        let e2 = (out.dqdd_dtau() - &g * out.dydd_dtau()).amax();
        let e3 = (out.dqdd_dtau() - out.dqdd_dtau().transpose()).amax();
        let e4 = (&k * out.dqdd_dtau()).amax();
        let e5 =
            (k.transpose() * out.dlambda_dtau() - (&h * out.dqdd_dtau() - DMatrix::identity(n, n))).amax();
        for (e, what) in
            [(e2, "G dydd/dtau"), (e3, "symmetry"), (e4, "K dqdd/dtau"), (e5, "K^T dlambda/dtau")]
        {
            assert!(e < 1e-10, "{}: {what} {e:.2e}", c.name);
        }
        // ydd = qdd[y]: the independent rows of the full derivatives
        for (a, &j) in ld.y_idx.iter().enumerate() {
            assert_eq!(out.dydd_dy().row(a), out.dqdd_dy().row(j));
        }
    }
}

/// The closed-form constraint terms against central differences of the engine's K and k in
/// every direction of q (off the manifold too): `Kdot qd = -k`, `Kdot = sum_k dK/dq_k qd_k`,
/// `d a_rel / d q` with `a_rel = K qdd - k(q, qd)`, and `Q_lambda = d (K^T lambda) / d q`
/// (symmetric), on the three mechanisms and the prismatic and weld variants.
#[test]
fn constraint_terms_match_differences_of_k() {
    let mut models: Vec<Case> = cases().into_iter().step_by(3).collect();
    models.extend(variants());
    for c in &models {
        let (model, n) = (&c.model, c.model.nv());
        let (out, _) = analytic(c);
        let mut ld = LoopData::new(model);
        forward_dynamics(model, &mut ld, &c.q, &c.qd, &c.tau, &[]).unwrap();
        let (qdd, lambda) = (ld.qdd.clone(), ld.lambda.clone());
        let qd = DVector::from_column_slice(&c.qd);
        let kdot_qd = out.kdot() * &qd;
        assert!((&kdot_qd + &ld.k_vec).amax() < 1e-12 * (1.0 + ld.k_vec.amax()), "{}: Kdot qd = -k", c.name);
        let mut kk = |q: &[f64]| {
            evaluate_constraints(model, &mut ld, q, &c.qd).unwrap();
            (ld.k_mat.clone(), ld.k_vec.clone())
        };
        let h = 1e-6;
        let (mut a_q, mut q_l) = (DMatrix::zeros(model.constraint_rows(), n), DMatrix::zeros(n, n));
        let mut kdot = DMatrix::zeros(model.constraint_rows(), n);
        for j in 0..n {
            let (mut qp, mut qm) = (c.q.clone(), c.q.clone());
            qp[j] += h;
            qm[j] -= h;
            let ((kp, kvp), (km, kvm)) = (kk(&qp), kk(&qm));
            let arel = |k: &DMatrix<f64>, kv: &DVector<f64>| k * &qdd - kv;
            a_q.set_column(j, &((arel(&kp, &kvp) - arel(&km, &kvm)) / (2.0 * h)));
            q_l.set_column(j, &((kp.transpose() * &lambda - km.transpose() * &lambda) / (2.0 * h)));
            kdot += (&kp - &km) / (2.0 * h) * c.qd[j];
        }
        for (got, want, what) in [
            (out.da_rel_dq(), &a_q, "d a_rel/dq"),
            (out.q_lambda(), &q_l, "Q_lambda"),
            (out.kdot(), &kdot, "Kdot"),
        ] {
            let e = (got - want).amax() / want.amax().max(1.0);
            assert!(e < 1e-7, "{}: {what} {e:.2e}\n{got}{want}", c.name);
        }
        let asym = (out.q_lambda() - out.q_lambda().transpose()).amax();
        assert!(asym < 1e-12 * (1.0 + out.q_lambda().amax()), "{}: Q_lambda symmetric {asym:.2e}", c.name);
    }
}

/// Bad sizes, non-finite input, a state off the constraints and a workspace of another model
/// are typed errors.
#[test]
fn bad_input_is_an_error() {
    let c = &cases()[0];
    let model = &c.model;
    let mut ld = LoopData::new(model);
    let mut out = LoopDerivatives::new(model);
    let short = forward_dynamics_derivatives(model, &mut ld, &mut out, &c.q[..2], &c.qd, &c.tau);
    assert!(matches!(short, Err(Error::SizeMismatch { what: "q", .. })), "{short:?}");
    let mut nan = c.tau.clone();
    nan[1] = f64::NAN;
    let r = forward_dynamics_derivatives(model, &mut ld, &mut out, &c.q, &c.qd, &nan);
    assert!(matches!(r, Err(Error::NonFinite { what: "tau", .. })), "{r:?}");
    let mut off = c.q.clone();
    off[1] += 1e-3;
    let r = forward_dynamics_derivatives(model, &mut ld, &mut out, &off, &c.qd, &c.tau);
    assert!(matches!(r, Err(Error::ConstraintViolated { what: "position", .. })), "{r:?}");
    let mut fast = c.qd.clone();
    fast[2] += 0.1;
    let r = forward_dynamics_derivatives(model, &mut ld, &mut out, &c.q, &fast, &c.tau);
    assert!(matches!(r, Err(Error::ConstraintViolated { what: "velocity", .. })), "{r:?}");
    let other = five_bar(0.4, 0.3, 0.4).unwrap();
    let mut wrong = LoopDerivatives::new(&other);
    let r = forward_dynamics_derivatives(model, &mut ld, &mut wrong, &c.q, &c.qd, &c.tau);
    assert!(matches!(r, Err(Error::SizeMismatch { .. })), "{r:?}");
    // and the good call still works after the failures
    forward_dynamics_derivatives(model, &mut ld, &mut out, &c.q, &c.qd, &c.tau).unwrap();
    assert!(out.dydd_dy().iter().all(|x| x.is_finite()));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Over random consistent states of the four-bar (any crank angle, either branch, any
    /// crank rate and efforts, the engine's or the crank as independent coordinate): the
    /// derivatives of ydd and lambda against central differences (1e-6 of the largest entry)
    /// and `(G^T H G) d ydd / d tau = G^T`.
    #[test]
    fn four_bar_derivatives_at_random_states(
        theta in -3.1f64..3.1,
        open in any::<bool>(),
        rate in -4.0f64..4.0,
        tau in proptest::collection::vec(-2.0f64..2.0, 3),
        crank in any::<bool>(),
    ) {
        let p = FourBar::default();
        let model = four_bar(&p).unwrap();
        let q = four_bar_closed_form(&p, theta, open).unwrap().to_vec();
        let independent = if crank { Independent::Joints(vec![0]) } else { Independent::Auto };
        let mut ld = LoopData::with_independent(&model, independent).unwrap();
        // the independent coordinate (the crank or the engine's choice) keeps the rate
        let mut qd = vec![rate; 3];
        assemble_velocities(&model, &mut ld, &q, &mut qd).unwrap();
        let c = Case { name: format!("theta {theta}"), model, q, qd, tau };
        let mut out = LoopDerivatives::new(&c.model);
        forward_dynamics_derivatives(&c.model, &mut ld, &mut out, &c.q, &c.qd, &c.tau).unwrap();
        let y_idx = ld.y_idx.clone();
        for which in 0..3 {
            let (dy, dl, _, _) = central(&c.model, &y_idx, &c, which, 1e-6);
            let (got_y, got_l) = match which {
                0 => (out.dydd_dy(), out.dlambda_dy()),
                1 => (out.dydd_dyd(), out.dlambda_dyd()),
                _ => (out.dydd_dtau(), out.dlambda_dtau()),
            };
            // of the largest entry, or of 1 where the derivative is near zero
            let (ey, el) = ((got_y - &dy).amax() / dy.amax().max(1.0), (got_l - &dl).amax() / dl.amax().max(1.0));
            prop_assert!(ey < 1e-7, "ydd {which}: {ey:.2e}");
            prop_assert!(el < 1e-7, "lambda {which}: {el:.2e}");
        }
        let (g, _) = projection(&c.model, &mut ld, &c.q, &c.qd).unwrap();
        let g = g.clone();
        let h = crba(&c.model, &mut Data::new(&c.model), &c.q).unwrap().clone();
        let e = ((g.transpose() * &h * &g) * out.dydd_dtau() - g.transpose()).amax();
        prop_assert!(e < 1e-10, "{e:.2e}");
    }
}
