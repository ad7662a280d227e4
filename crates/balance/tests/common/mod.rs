//! Seeded random robots and states, and the paper's balanced pose, for the balance tests.
#![allow(dead_code)]

use planar_multibody::{Data, Inertia, JointSpec, Model, ModelBuilder, Real, center_of_mass};

/// The shared seeded generator of the tests (SplitMix64).
pub use planar_testkit::SplitMix64 as Rng;

/// A random upright tree of `n` bodies standing on the revolute support `s` (body 1): random
/// parents, joint placements, masses, centres of mass and rotational inertias; joints are
/// revolute, with an occasional prismatic one (never the support).
pub fn random_robot(rng: &mut Rng, n: usize, allow_prismatic: bool) -> Model {
    let mut b = ModelBuilder::new();
    let inertia = |rng: &mut Rng| {
        Inertia::new(
            rng.uniform(0.2, 2.0),
            [rng.uniform(-0.05, 0.05), rng.uniform(0.05, 0.3)],
            rng.uniform(0.0, 0.02),
        )
    };
    let i0 = inertia(rng);
    b.add_body("b1", "world", JointSpec::revolute("s"), i0).unwrap();
    for k in 2..=n {
        let parent = if k == 2 { 1 } else { 1 + rng.below(k - 1) };
        let spec_name = format!("j{k}");
        let joint = if allow_prismatic && k > 2 && rng.uniform(0.0, 1.0) < 0.2 {
            let a = rng.uniform(-1.0, 1.0);
            JointSpec::prismatic(&spec_name, [a, 1.0])
        } else {
            JointSpec::revolute(&spec_name)
        };
        let joint = joint.at_pose(rng.uniform(-0.05, 0.05), rng.uniform(0.1, 0.35), rng.uniform(-0.3, 0.3));
        b.add_body(&format!("b{k}"), &format!("b{parent}"), joint, inertia(rng)).unwrap();
    }
    b.build().unwrap()
}

/// A random state near upright.
pub fn random_state(rng: &mut Rng, n: usize) -> (Vec<Real>, Vec<Real>) {
    let q = (0..n).map(|_| rng.uniform(-0.5, 0.5)).collect();
    let qd = (0..n).map(|_| rng.uniform(-1.5, 1.5)).collect();
    (q, qd)
}

/// A random well-conditioned G (identity plus a random perturbation).
pub fn random_g(rng: &mut Rng, n: usize) -> nalgebra::DMatrix<Real> {
    nalgebra::DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 } + rng.uniform(-0.4, 0.4))
}

/// Relative closeness.
pub fn close(a: Real, b: Real, rel: Real) -> bool {
    (a - b).abs() <= rel * (1.0 + a.abs().max(b.abs()))
}

/// A sign change of `f` in `[a, b]` narrowed by `steps` bisections: the end kept on `a`'s side.
pub fn bisect(mut f: impl FnMut(Real) -> Real, (mut a, mut b): (Real, Real), steps: usize) -> Real {
    for _ in 0..steps {
        let m = 0.5 * (a + b);
        if f(m).signum() == f(a).signum() {
            a = m;
        } else {
            b = m;
        }
    }
    a
}

/// The `q1` in [-1, 1] at which the 3-joint `model` with `q2`, `q3` held is balanced (its centre
/// of mass above the support: c_x = 0), by 100 bisection steps.
pub fn balanced_q1(model: &Model, q2: Real, q3: Real) -> Real {
    let mut data = Data::new(model);
    let mut cx = |q1: Real| center_of_mass(model, &mut data, &[q1, q2, q3]).unwrap()[0];
    assert!(cx(-1.0).signum() != cx(1.0).signum(), "c_x keeps its sign on [-1, 1]");
    bisect(cx, (-1.0, 1.0), 100)
}
